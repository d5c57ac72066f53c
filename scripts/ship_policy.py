"""Ship a trained policy: copy it under policies/<name>/ with its log and measured results.

    python scripts/ship_policy.py runs/pushing-event-s0 pushing-event [--episodes 1000]

Copies the run's best-validated weights (``policy-best/``, chosen by the trainer's periodic
evaluations on the validation seeds; ``policy/``, the final weights, with ``--final`` or when a run
has no ``policy-best/``) and ``log.csv``, evaluates the policy on
``--episodes`` seeded episodes (the offline evaluation's seeds) and on the first
``REGRESSION_EPISODES`` of them, and writes both into ``policy.json`` (``evaluation`` and
``regression``). The regression block is what CI reproduces.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
from pathlib import Path

import torch
from et_core.config import config_from_dict
from et_core.evaluate import evaluate
from et_core.policy import load_policy

REGRESSION_EPISODES = 200
ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("name")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--final", action="store_true", help="ship the final, not the best")
    parser.add_argument(
        "--seed-runs",
        nargs="*",
        default=[],
        help="further training seeds' run dirs: evaluated into seeds.json, "
        "their logs copied as log-s<seed>.csv",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    run = Path(args.run_dir)
    target = ROOT / "policies" / args.name
    target.mkdir(parents=True, exist_ok=True)
    source = run / "policy"
    if not args.final and (run / "policy-best" / "policy.json").exists():
        source = run / "policy-best"
    for name in ("actor.pt", "policy.json"):
        shutil.copy2(source / name, target / name)
    shutil.copy2(run / "log.csv", target / "log.csv")
    metadata = json.loads((target / "policy.json").read_text())
    config = config_from_dict(metadata["task_config"])
    policy = load_policy(target, config)
    full = evaluate(policy, config, policy.comm_mode, args.episodes)
    regression = evaluate(policy, config, policy.comm_mode, REGRESSION_EPISODES)
    metadata["evaluation"] = dataclasses.asdict(full)
    metadata["regression"] = dataclasses.asdict(regression)
    metadata["shipped_from"] = str(source)
    (target / "policy.json").write_text(json.dumps(metadata, indent=2) + "\n")
    seeds = []
    for seed_run in [run, *map(Path, args.seed_runs)]:
        chosen = seed_run / "policy"
        if not args.final and (seed_run / "policy-best" / "policy.json").exists():
            chosen = seed_run / "policy-best"
        seed_policy = load_policy(chosen, config)
        seed = seed_policy.metadata["seed"]
        result = (
            full
            if seed_run == run
            else evaluate(seed_policy, config, seed_policy.comm_mode, args.episodes)
        )
        seeds.append(
            {
                "seed": seed,
                "success_rate": result.success_rate,
                "mean_performance": result.mean_performance,
                "mean_comm_cost": result.mean_comm_cost,
                "episodes": args.episodes,
                "env_steps": seed_policy.metadata["env_steps"],
            }
        )
        if seed_run != run:
            shutil.copy2(seed_run / "log.csv", target / f"log-s{seed}.csv")
    if len(seeds) > 1:
        (target / "seeds.json").write_text(json.dumps(seeds, indent=2) + "\n")
        for row in seeds:
            print(
                f"  seed {row['seed']}: success {row['success_rate']:.3f}, "
                f"E {row['mean_performance']:.2f}, C {row['mean_comm_cost']:.1f}"
            )
    lo, hi = full.success_ci95
    print(
        f"{args.name}: success {full.success_rate:.3f} [{lo:.3f}, {hi:.3f}], "
        f"E {full.mean_performance:.2f}, C {full.mean_comm_cost:.1f} ({args.episodes} episodes)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
