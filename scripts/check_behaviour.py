"""Behaviour fingerprint of every shipped policy, to show a refactor changed nothing.

    python scripts/check_behaviour.py --write before.json      # at the old commit
    python scripts/check_behaviour.py --compare before.json    # at the new one: exit 1 on a change

Evaluates each ``policies/*/`` policy on its recorded task config over the first ``--episodes``
evaluation seeds in float64 and records the total C (compared exactly), mean E and the number
of successes (E compared within ``--tolerance``, 1e-9 by default).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
from et_core.config import config_from_dict
from et_core.evaluate import evaluate
from et_core.policy import load_policy

ROOT = Path(__file__).resolve().parents[1]


def fingerprint(policies: Path, episodes: int) -> dict[str, dict[str, float]]:
    """Policy name -> ``{"C_total", "E_mean", "successes"}``."""
    out = {}
    for meta in sorted(policies.glob("*/policy.json")):
        directory = meta.parent
        config = config_from_dict(json.loads(meta.read_text())["task_config"])
        policy = load_policy(directory, config)
        r = evaluate(policy, config, policy.comm_mode, episodes, batch_size=episodes)
        out[directory.name] = {
            "C_total": round(r.mean_comm_cost * episodes),
            "E_mean": r.mean_performance,
            "successes": round(r.success_rate * episodes),
        }
        print(f"{directory.name:20s} {out[directory.name]}", file=sys.stderr)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", type=Path, default=ROOT / "policies")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--tolerance", type=float, default=1e-9)
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path)
    group.add_argument("--compare", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    now = fingerprint(args.policies, args.episodes)
    if args.write:
        args.write.write_text(json.dumps(now, indent=2) + "\n")
        return 0
    before = json.loads(args.compare.read_text())
    changed = 0
    for name, old in before.items():
        new = now.get(name)
        if new is None:
            print(f"{name}: missing now")
            changed += 1
            continue
        same = (
            new["C_total"] == old["C_total"]
            and new["successes"] == old["successes"]
            and abs(new["E_mean"] - old["E_mean"]) <= args.tolerance
        )
        print(f"{name:20s} {'same' if same else 'CHANGED'}: before {old}, now {new}")
        changed += not same
    return 1 if changed else 0


if __name__ == "__main__":
    raise SystemExit(main())
