"""The torch-free policy runtime (et_core.runtime): same actions as the torch actor, no torch."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.layout import PolicyError
from et_core.policy import load_policy
from et_core.runtime import RUNTIME_METADATA, RUNTIME_WEIGHTS, load_runtime
from et_core.tasks import make_env

POLICIES = Path(__file__).resolve().parents[2] / "policies"


@pytest.mark.parametrize("name", ["pushing-event", "pushing-high", "transport-event"])
def test_runtime_acts_as_the_torch_actor_on_recorded_observations(name):
    """Every agent's (u, c, d) on the observations of real episodes: equal to 1e-6 (in fact
    to rounding), and the same requests c, d > 0."""
    torch_policy = load_policy(POLICIES / name)
    runtime = load_runtime(POLICIES / name)
    config = load_task_config(torch_policy.metadata["task"])
    env = make_env(config, 4, comm_mode=torch_policy.comm_mode, dtype=torch.float64)
    obs = env.reset([EVAL_SEED_BASE + k for k in range(4)])
    worst, compared = 0.0, 0
    for _ in range(config.timing.episode_steps // 3):
        for b in range(4):
            for i in range(env.num_agents):
                o = obs[b, i].numpy()
                expected, got = torch_policy.act_agent(i, o), runtime.act_agent(i, o)
                for e, g in zip(expected, got):
                    worst = max(worst, float(np.max(np.abs(e - g))))
                    assert np.array_equal(e > 0, g > 0)
                compared += 1
        obs = env.step(torch_policy(obs, env)).obs
    assert compared > 100 and worst <= 1e-6, worst


def test_runtime_loads_without_torch():
    code = (
        "import sys, numpy as np\n"
        "from et_core.runtime import load_runtime\n"
        f"p = load_runtime({str(POLICIES / 'pushing-event')!r})\n"
        "u, c, d = p.act_agent(1, np.zeros(p.metadata['obs_dim']))\n"
        "assert u.shape == (2,) and c.shape == (3,) and d.shape == (len(p.layout.names),)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
        "import et_agent.agent_node, et_agent.agent_group\n"
        "assert 'torch' not in sys.modules, 'the agent node imports torch'\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr


@pytest.fixture
def runtime_copy(tmp_path):
    target = tmp_path / "policy"
    shutil.copytree(POLICIES / "pushing-event", target)
    return target


def test_bad_runtime_files_are_refused_by_name(runtime_copy):
    weights, meta = runtime_copy / RUNTIME_WEIGHTS, runtime_copy / RUNTIME_METADATA
    data = bytearray(weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(PolicyError, match="SHA-256 differs"):
        load_runtime(runtime_copy)
    described = json.loads(meta.read_text())
    meta.write_text(json.dumps({**described, "version": 9}))
    with pytest.raises(PolicyError, match="version 9, this code reads 1"):
        load_runtime(runtime_copy)
    weights.unlink()
    with pytest.raises(PolicyError, match="python -m et_core.runtime export"):
        load_runtime(runtime_copy)
    runtime = load_runtime(POLICIES / "pushing-event")
    with pytest.raises(PolicyError, match="not 'transport' with N = 4"):
        runtime.check_task("transport", 4)
