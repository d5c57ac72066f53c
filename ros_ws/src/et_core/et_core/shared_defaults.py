"""Defaults that two nodes' parameter contracts share, written once (``et_core.contract``)."""

from __future__ import annotations

RESEND_AFTER_S = 0.2
"""How long a node waits before it sends the current step's messages again [s]: the
simulator (lockstep) its poses and tick, the server its broadcast. One value for both: they
used to differ (0.25 and 0.2 s), and 0.2 s is the one that fits inside a real-time control
period (0.25 s), where a re-send at 0.25 s would meet the next step's broadcast instead."""
