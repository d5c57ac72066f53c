"""Parity: 50 lockstep episodes through the graph agree with the offline evaluation."""

from __future__ import annotations

from pathlib import Path

import pytest
from et_graph.parity import measure

POLICY = Path(__file__).resolve().parents[2] / "policies" / "pushing-event"


def test_graph_agrees_with_the_batched_simulator(tmp_path):
    if not (POLICY / "policy.json").exists():
        pytest.fail(f"{POLICY} is not shipped")
    parity = measure(str(POLICY), episodes=50, mocap_rate=40.0, log_dir=str(tmp_path / "logs"))
    # Against the batched simulator at the graph's precision (float64).
    assert abs(parity.graph_success - parity.offline_success) <= 0.05
    assert parity.cost_equals_fields_returned  # the server charges what it returned
    # Same world to 1e-15 m, same float64 policy: most episodes are the same episode. Chaos
    # (contacts) grows 1e-15 into a flipped threshold in a few (2-8% in our runs).
    assert parity.same_cost_share >= 0.8
    assert abs(parity.graph_mean_e - parity.offline_mean_e) < 0.5


def test_randomized_graph_episodes_are_the_offline_graph_setting(tmp_path):
    """pushing-dr through the lockstep graph: the world draws each seed's failure, physics and
    starts as the batched simulator does, and offline ``world_randomization_only`` is that
    setting (2026-12-21, commit 338ab3d: the same final distances to the millimetre on 20
    episodes)."""
    policy = POLICY.parent / "pushing-event-dr"
    if not (policy / "policy.json").exists():
        pytest.fail(f"{policy} is not shipped")
    parity = measure(
        str(policy), episodes=3, mocap_rate=40.0, log_dir=str(tmp_path / "logs"), task="pushing-dr"
    )
    assert parity.graph_success == parity.offline_success
    assert parity.cost_equals_fields_returned
    assert parity.same_cost_share >= 2 / 3
    assert parity.max_abs_e_diff < 0.5
