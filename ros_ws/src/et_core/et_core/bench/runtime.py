"""The policy runtimes on a robot: per-decision time, start-up, installed size.

The measurement code behind ``scripts/bench_policy_runtime.py`` (which prints the tables).
"""

from __future__ import annotations

import statistics
import subprocess
import time
from pathlib import Path

STARTUP = {
    "torch (et_core.policy)": (
        "import numpy as np\n"
        "from et_core.policy import load_policy\n"
        "p = load_policy({policy!r})\n"
        "p.act_agent(0, np.zeros(p.metadata['obs_dim']))\n"
    ),
    "numpy (et_core.runtime)": (
        "import numpy as np\n"
        "from et_core.runtime import load_runtime\n"
        "p = load_runtime({policy!r})\n"
        "p.act_agent(0, np.zeros(p.metadata['obs_dim']))\n"
    ),
}


def recorded_observations(policy_dir: str, count: int):
    import torch

    from et_core.config import load_task_config
    from et_core.evaluate import EVAL_SEED_BASE
    from et_core.policy import load_policy
    from et_core.tasks import make_env

    policy = load_policy(policy_dir)
    config = load_task_config(policy.metadata["task"])
    env = make_env(config, 1, comm_mode=policy.comm_mode, dtype=torch.float64)
    obs = env.reset([EVAL_SEED_BASE])
    seen = []
    while len(seen) < count:
        seen.append(obs[0, 0].numpy().copy())
        obs = env.step(policy(obs, env)).obs
    return seen


def per_decision_us(act, observations) -> float:
    times = []
    for o in observations:
        start = time.perf_counter()
        act(0, o)
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e6


def du_mb(path: Path) -> float | None:
    if not path.exists():
        return None
    out = subprocess.run(["du", "-sm", str(path)], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])
