"""The robot safety layer: every stop condition can stop the robot, and clamping holds."""

from __future__ import annotations

import numpy as np
import pytest
from et_agent.safety import SafetyConfig, SafetyLayer


def live_layer(**kwargs) -> SafetyLayer:
    config = SafetyConfig(control_low=(-0.2, -0.5), control_high=(0.2, 0.5), **kwargs)
    layer = SafetyLayer(config)
    for feed in (layer.on_broadcast, layer.on_answer):
        feed(10.0)
    layer.on_pose(10.0, 0.0, 0.0)
    layer.on_estop(10.0, engaged=False)
    return layer


def test_clamps_to_trained_and_stricter_bounds():
    layer = live_layer(max_speed_mps=0.1)
    u, reasons = layer.filter(10.1, np.array([0.5, -2.0]))
    assert reasons == [] and u.tolist() == [0.1, -0.5]


@pytest.mark.parametrize("stale", ["pose", "broadcast", "answer"])
def test_watchdog_stops_on_stale_inputs(stale):
    layer = live_layer()
    layer.on_broadcast(10.4)
    layer.on_answer(10.4)
    layer.on_pose(10.4, 0.0, 0.0)
    layer.on_estop(10.4, engaged=False)
    getattr(layer, f"on_{stale}")(*((9.0,) if stale != "pose" else (9.0, 0.0, 0.0)))
    u, reasons = layer.filter(10.45, np.array([0.2, 0.0]))
    assert u.tolist() == [0.0, 0.0] and any("stale" in r for r in reasons)


def test_estop_is_latched_until_a_deliberate_reset_and_needs_a_heartbeat():
    layer = live_layer()
    layer.on_estop(10.1, engaged=True)
    assert layer.filter(10.2, np.array([0.2, 0.0]))[1] == ["e-stop engaged (latched until reset)"]
    # A "released" heartbeat (another publisher, or the same) never releases it.
    for t in (10.3, 10.4, 10.9):
        layer.on_estop(t, engaged=False)
        for feed in (layer.on_broadcast, layer.on_answer):
            feed(t)
        layer.on_pose(t, 0.0, 0.0)
    assert layer.filter(10.95, np.array([0.2, 0.0]))[0].tolist() == [0.0, 0.0]
    # A reset is refused while a source still asserts stop (a stop message within the timeout).
    layer.on_estop(11.0, engaged=True)
    layer.on_estop(11.05, engaged=False)
    done, why = layer.reset_estop(11.1)
    assert not done and "refused" in why
    assert layer.filter(11.1, np.array([0.2, 0.0]))[1] == ["e-stop engaged (latched until reset)"]
    # Once the stop source has gone quiet for the timeout, the deliberate reset releases it.
    for t in (11.3, 11.6):
        layer.on_estop(t, engaged=False)
        for feed in (layer.on_broadcast, layer.on_answer):
            feed(t)
        layer.on_pose(t, 0.0, 0.0)
    assert layer.reset_estop(11.6) == (True, "e-stop reset")
    assert layer.filter(11.65, np.array([0.2, 0.0]))[1] == []
    # The heartbeat stops: the robots stop too.
    u, reasons = layer.filter(12.2, np.array([0.2, 0.0]))
    assert u.tolist() == [0.0, 0.0] and any("e-stop heartbeat lost" in r for r in reasons)


def _feed(layer: SafetyLayer, t: float) -> None:
    layer.on_estop(t, engaged=False)
    for feed in (layer.on_broadcast, layer.on_answer):
        feed(t)
    layer.on_pose(t, 0.0, 0.0)


def test_a_lost_heartbeat_latches_until_a_deliberate_reset():
    """Issue 35: a heartbeat that returns does not drive the robots again by itself."""
    layer = live_layer()
    _feed(layer, 10.3)
    assert layer.filter(10.35, np.array([0.2, 0.0]))[1] == []
    reasons = layer.filter(10.9, np.array([0.2, 0.0]))[1]  # 0.6 s without a heartbeat
    assert any("heartbeat lost" in r for r in reasons)
    _feed(layer, 11.0)  # it returns ...
    u, reasons = layer.filter(11.05, np.array([0.2, 0.0]))
    assert u.tolist() == [0.0, 0.0]  # ... and the robot stays stopped
    assert reasons == ["e-stop heartbeat was lost (latched until reset)"]
    assert layer.reset_estop(11.1) == (True, "e-stop reset")
    assert layer.filter(11.15, np.array([0.2, 0.0]))[1] == []
    # No reset without a live heartbeat: the reset must not arm a robot nobody can stop.
    assert layer.filter(12.0, np.array([0.2, 0.0]))[0].tolist() == [0.0, 0.0]
    assert layer.reset_estop(12.0) == (False, "refused: no live e-stop heartbeat")


def test_the_old_unlatched_heartbeat_is_a_choice():
    layer = live_layer(latch_on_heartbeat_loss=False)
    assert layer.filter(10.9, np.array([0.2, 0.0]))[0].tolist() == [0.0, 0.0]
    _feed(layer, 11.0)
    assert layer.filter(11.05, np.array([0.2, 0.0]))[1] == []


def test_geofence():
    layer = live_layer(workspace=(-1.0, -1.0, 3.0, 1.0))
    assert layer.filter(10.1, np.array([0.2, 0.0]))[1] == []
    layer.on_pose(10.1, 3.2, 0.0)
    u, reasons = layer.filter(10.2, np.array([0.2, 0.0]))
    assert u.tolist() == [0.0, 0.0] and "outside the geofence" in reasons[0]


def test_nothing_received_yet_means_stop():
    layer = SafetyLayer(SafetyConfig(control_low=(-0.2, -0.5), control_high=(0.2, 0.5)))
    u, reasons = layer.filter(0.0, np.array([0.1, 0.1]))
    assert u.tolist() == [0.0, 0.0] and "no mocap pose yet" in reasons


def test_non_finite_command_is_zeroed():
    layer = live_layer()
    assert layer.filter(10.1, np.array([np.nan, 0.0]))[0].tolist() == [0.0, 0.0]


def test_rig_file_loads_and_rejects_unknown_keys(tmp_path):
    from pathlib import Path

    import yaml
    from et_core.config import ConfigError
    from et_graph.rig import load_rig

    example = Path(__file__).resolve().parents[2] / "docs" / "rig.example.yaml"
    rig = load_rig(example)
    assert len(rig.robots) == 3 and rig.discovery == "localhost" and rig.dry_run
    data = yaml.safe_load(example.read_text())
    data["robots"][1]["pose_topik"] = "/x"
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"robots\[1\]\.pose_topik: unknown key"):
        load_rig(tmp_path / "bad.yaml")
