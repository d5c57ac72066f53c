"""The robot profile: agents, server and recorder on Jazzy's Python 3.12 without torch
(scripts/bootstrap_robot.sh), in a lockstep episode with the simulator of the development
profile (3.11)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import Graph, GraphOptions, read_recording

ROOT = Path(__file__).resolve().parents[2]

ROBOT_ENV = ROOT / "scripts" / "robot_env.sh"
ROBOT_INSTALL = ROOT / "ros_ws" / "install-robot"

SEED = EVAL_SEED_BASE + 3


@pytest.mark.skipif(
    not (ROBOT_INSTALL / "setup.bash").exists(),
    reason="robot profile not built (bash scripts/bootstrap_robot.sh; needs a Python 3.12)",
)
def test_the_robot_side_on_python_3_12_without_torch_plays_the_offline_episode(
    tmp_path, tiny_pushing_policy
):
    graph = Graph(
        GraphOptions(
            policy=str(tiny_pushing_policy),
            log_dir=str(tmp_path / "logs"),
            pose_reliability="reliable",
            robot_env_script=str(ROBOT_ENV),
            record=str(tmp_path / "run.mcap"),
        )
    )
    graph.start()
    try:
        graph.wait_ready()
        report = graph.run_episode(0, SEED)
    finally:
        codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    for i in range(3):
        log = graph.logs[f"agent_{i}"].read_text()
        assert "numpy runtime), Python 3.12" in log, log[:500]
    for name in ("server", "recorder"):  # started from the 3.12 install, without torch
        assert graph.commands[name][0].startswith(str(ROBOT_INSTALL)), graph.commands[name]
    assert read_recording(tmp_path / "run.mcap")["counts"]["/et/episode_result"] == 1
    config = load_task_config("pushing")
    env = make_env(config, 1, comm_mode="event", dtype=torch.float64)
    offline = run_episodes(env, load_policy(tiny_pushing_policy, config), [SEED])
    assert report.performance == pytest.approx(offline.performance.item(), abs=1e-3)
    assert report.comm_cost == int(offline.comm_cost.item())
    assert report.lost_agents == []
