"""The simulator node's parameter defaults that the orchestrator shares (``GraphOptions``):
written once here, free of rclpy, so both read the same value."""

from __future__ import annotations

from et_core.mocap import DEFAULT_POSE_RELIABILITY

SIM_DEFAULTS: dict[str, object] = {
    "task": "pushing",
    "mode": "lockstep",
    "speed": 1.0,
    "mocap_rate_hz": 120.0,
    "lockstep_timeout_s": 5.0,
    "failure": "config",
    "teams": 1,
    "team_spacing_m": 3.0,
    "pose_reliability": DEFAULT_POSE_RELIABILITY,
}
"""Parameter name -> default (descriptions and ranges: ``sim_node.PARAMETERS``)."""
