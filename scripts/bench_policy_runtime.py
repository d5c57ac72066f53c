#!/usr/bin/env python3
"""The agent's policy on a robot: numpy runtime vs torch, side by side (prints a table).

    python scripts/bench_policy_runtime.py [--policy policies/pushing-event] [--repeats 5]

Per decision: one agent's ``act_agent`` on recorded observations (median over decisions, then
the median of ``--repeats`` runs). Start-up: a fresh interpreter that imports the loader, loads
the policy and makes one decision (median of ``--repeats`` processes): what an agent node adds
to its start. Also the installed size of the two profiles (.venv vs .venv-robot).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--decisions", type=int, default=100)
    args = parser.parse_args()
    import torch
    from et_core.policy import load_policy
    from et_core.runtime import load_runtime

    torch.set_num_threads(1)
    observations = recorded_observations(args.policy, args.decisions)
    torch_policy, runtime = load_policy(args.policy), load_runtime(args.policy)
    decision = {
        "torch (et_core.policy)": statistics.median(
            per_decision_us(torch_policy.act_agent, observations) for _ in range(args.repeats)
        ),
        "numpy (et_core.runtime)": statistics.median(
            per_decision_us(runtime.act_agent, observations) for _ in range(args.repeats)
        ),
    }
    startup = {}
    for name, code in STARTUP.items():
        runs = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", code.format(policy=args.policy)], check=True)
            runs.append(time.perf_counter() - start)
        startup[name] = statistics.median(runs)
    torch_name = "torch (et_core.policy)"
    print(f"policy {args.policy}; median of {args.repeats} runs\n")
    print("| runtime | per decision [us] | ratio | import + load + 1 decision [s] | ratio |")
    print("|---|---:|---:|---:|---:|")
    for name, per_decision in decision.items():
        print(
            f"| {name} | {per_decision:.1f} | {per_decision / decision[torch_name]:.2f} "
            f"| {startup[name]:.2f} | {startup[name] / startup[torch_name]:.2f} |"
        )
    full, robot = du_mb(ROOT / ".venv"), du_mb(ROOT / ".venv-robot")
    print("\n| profile | installed size [MB] |\n|---|---:|")
    print(f"| development (.venv, Python 3.11) | {full if full is not None else 'n/a'} |")
    print(f"| robot (.venv-robot, Python 3.12) | {robot if robot is not None else 'n/a'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
