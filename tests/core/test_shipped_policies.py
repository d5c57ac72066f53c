"""Every shipped policy loads, matches its metadata and reproduces its recorded evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from et_core.config import config_from_dict, load_task_config
from et_core.evaluate import evaluate
from et_core.policy import layout_metadata, load_policy
from et_core.tasks import make_env

POLICIES = Path(__file__).resolve().parents[2] / "policies"
SHIPPED = sorted(p.parent for p in POLICIES.glob("*/policy.json"))
REQUIRED = (
    "task",
    "num_agents",
    "comm_mode",
    "obs_dim",
    "action_dim",
    "seed",
    "env_steps",
    "wall_time_s",
    "commit",
    "evaluation",
    "regression",
    "format_version",
)


@pytest.mark.parametrize("directory", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_policy_reproduces_its_recorded_results(directory):
    metadata = json.loads((directory / "policy.json").read_text())
    for key in REQUIRED:
        assert key in metadata, f"{directory.name}: policy.json lacks {key}"
    # <task>-<mode>, or <task>-<mode>-<variant> for a config variant (pushing-event-dr: the
    # config pushing-dr).
    task, mode, *variant = directory.name.split("-")
    config_name = "-".join([task, *variant])
    assert metadata["task"] == task and metadata["comm_mode"] == mode
    assert metadata["train_config"]["task"] == config_name
    config = config_from_dict(metadata["task_config"])
    # A recipe may price a received field differently (eq. 5's lambda, which the paper too set
    # by trial and error: et_core.recipes.EVENT_PENALTY_LAMBDA); nothing else of the task may
    # differ from its shipped config, and the difference is recorded.
    overrides = metadata["train_config"].get("task_overrides") or {}
    assert set(overrides) <= {"comm.penalty_lambda"}, overrides
    assert config == load_task_config(config_name, overrides), (
        "shipped policies are trained on a shipped config"
    )
    policy = load_policy(directory, config)
    assert layout_metadata(make_env(config, 1, comm_mode=mode), mode).items() <= metadata.items()
    recorded = metadata["regression"]
    result = evaluate(policy, config, mode, recorded["episodes"], batch_size=recorded["episodes"])
    # Same seeds, same code: the same numbers (float32 sums in another batch order aside).
    assert result.success_rate == pytest.approx(recorded["success_rate"], abs=0.01)
    assert result.mean_comm_cost == pytest.approx(recorded["mean_comm_cost"], rel=0.01, abs=0.5)
    assert result.mean_performance == pytest.approx(recorded["mean_performance"], rel=0.01)


def test_the_main_policies_are_shipped():
    from et_core.results.collect import DR_NAMES, NAMES

    assert {*NAMES, *DR_NAMES} <= {p.name for p in SHIPPED}


def test_the_agent_nodes_decision_equals_the_batched_evaluations():
    """One agent's call (batch of 1, as on the robot) gives what the batched evaluation gives:
    in float32 the two differed by up to 1e-4 and flipped event-triggered requests."""
    import torch

    config = load_task_config("pushing")
    policy = load_policy(POLICIES / "pushing-event", config)
    env = make_env(config, 64, comm_mode="event", dtype=torch.float64)
    obs = env.reset(list(range(64)))
    for _ in range(20):  # observations from a real rollout, with received and missing fields
        obs = env.step(policy(obs, env)).obs
    batched = policy(obs, env)
    for b in range(64):
        for i in range(config.num_agents):
            u, c, d = policy.act_agent(i, obs[b, i].numpy())
            single = torch.from_numpy(np.concatenate([u, c, d]))
            assert torch.allclose(single, batched[b, i], rtol=0, atol=1e-12)
