"""QoS profiles the graph's nodes agree on."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
"""Deep history: reliable KEEP_LAST drops what a slow reader (the recorder) has not acked.
Subscriptions use it: volatile, so a restarted node gets no stale history."""

RELIABLE_PUBLISHED = QoSProfile(
    depth=RELIABLE.depth,
    reliability=RELIABLE.reliability,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""What the graph's reliable publishers offer: :data:`RELIABLE`, plus the last 1000 messages
kept for a subscriber that asks for them (transient local). The recorder asks: a writer can
publish before it has matched the recorder's reader (discovery reaches each process at its own
pace), and that message would otherwise never be recorded. Volatile subscribers are sent only
what is published after they match, as before."""

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""The last message is kept for late subscribers (the e-stop)."""
