"""Robot mode on the stand-in rig: success over K real-time episodes, each a fresh run.

    python scripts/bench_robot_mode.py --policy policies/pushing-event-dr --task pushing-dr

Each episode is what ``run_robots.py`` does on a real rig (pre-flight, the server on its 4 Hz
timer, one agent per robot with the safety layer, answers that may miss their 50 ms budget),
against the simulator node playing the mocap system and the robots (``et_graph.standin``).
With a randomized task the stand-in draws the failing robot, its failure time and the physics
from the episode's seed (the goal stays the operator's). Prints one row per episode and the
success rate with its 95% Wilson interval; writes ``OUT/robot_mode.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE, wilson_interval
from et_core.tasks.pushing.randomization import draw_episode
from et_graph.standin import run_standin_episode

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event-dr"))
    parser.add_argument("--task", default="pushing-dr", help="the policy's and the world's task")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    parser.add_argument("--out", default=str(ROOT / "runs" / "bench-robot-mode"))
    args = parser.parse_args()
    config = load_task_config(args.task)
    out = Path(args.out)
    rows = []
    print("| episode | seed | failing robot | at [s] | final distance [m] | success |")
    print("|---:|---:|---:|---:|---:|---|")
    for k in range(args.episodes):
        seed = args.seed_base + k
        draw = draw_episode(config, seed)
        episode = run_standin_episode(out / f"episode{k}", args.policy, args.task, seed)
        failing = "none" if draw.failed_robot < 0 else str(draw.failed_robot + 1)
        at = draw.failure_step * config.timing.control_period_s if draw.failed_robot >= 0 else 0
        note = f" (pre-flight: {'; '.join(episode.preflight)})" if episode.preflight else ""
        print(
            f"| {k} | {seed} | {failing} | {at:.2f} | {episode.final_distance_m:.3f} | "
            f"{'yes' if episode.success else 'no'}{note} |",
            flush=True,
        )
        rows.append(dataclasses.asdict(episode) | {"failed_robot": draw.failed_robot})
    wins = sum(r["success"] for r in rows)
    low, high = wilson_interval(wins, len(rows))
    print(f"\nsuccess {wins}/{len(rows)} = {wins / len(rows):.3f} [{low:.3f}, {high:.3f}]")
    (out / "robot_mode.json").write_text(
        json.dumps({"policy": args.policy, "task": args.task, "episodes": rows}, indent=1)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
