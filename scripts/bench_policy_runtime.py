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

from et_core.bench.runtime import STARTUP, du_mb, per_decision_us, recorded_observations

ROOT = Path(__file__).resolve().parents[1]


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
