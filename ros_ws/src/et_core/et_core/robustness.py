"""The robustness suite: pushing policies evaluated over named departures from the paper's setting.

    python -m et_core.robustness policies/pushing-event policies/pushing-event-dr --episodes 300

Every case is the paper's pushing task (``tasks/pushing/pushing.yaml``: robot 1 fails at 5 s)
with one thing changed, so a policy trained there and one trained with domain randomization
(``pushing-dr``) are measured on the same episodes (evaluation seeds, never used in training or
model selection). Prints one table per policy: success with its 95% Wilson interval, mean E
(eq. 9) and mean C (eq. 10) per case; ``--json`` writes the numbers for the results page.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from et_core.config import ConfigError, load_task_config
from et_core.evaluate import EVAL_SEED_BASE, EvalResult, evaluate
from et_core.tasks.pushing.config import PushingConfig

BASE_CONFIG = "pushing"
"""Every case departs from the paper's setting."""


@dataclass(frozen=True)
class Case:
    """One named departure from the paper's setting."""

    name: str
    """Short label, as printed."""
    description: str
    """What differs from the paper's setting."""
    overrides: Mapping[str, Any]
    """Dotted-key overrides of ``tasks/pushing/pushing.yaml`` (nominal values scaled here)."""


def _cases() -> tuple[Case, ...]:
    nominal = load_task_config(BASE_CONFIG)
    assert isinstance(nominal, PushingConfig)
    payload, robots = nominal.payload, nominal.robots

    def mass(scale: float) -> dict[str, float]:
        return {
            "payload.mass_kg": payload.mass_kg * scale,
            "payload.inertia_kgm2": payload.inertia_kgm2 * scale,
        }

    def friction(scale: float) -> dict[str, float]:
        return {
            "payload.friction_coefficient": payload.friction_coefficient * scale,
            "payload.rotational_friction_nms": payload.rotational_friction_nms * scale,
        }

    return (
        Case("paper", "robot 1 fails at 5 s (the paper's setting)", {}),
        Case("robot 2 fails", "robot 2 instead of robot 1", {"failure.robot": 1}),
        Case("robot 3 fails", "robot 3 instead of robot 1", {"failure.robot": 2}),
        Case("failure early", "robot 1 fails at 2 s", {"failure.time_s": 2.0}),
        Case("failure late", "robot 1 fails at 15 s", {"failure.time_s": 15.0}),
        Case("no failure", "no robot fails", {"failure.enabled": False}),
        Case("mass +25%", "payload mass and inertia x1.25", mass(1.25)),
        Case("mass -25%", "payload mass and inertia x0.75", mass(0.75)),
        Case("friction +25%", "both floor friction coefficients x1.25", friction(1.25)),
        Case("friction -25%", "both floor friction coefficients x0.75", friction(0.75)),
        Case(
            "drive -20%",
            "every robot's wheel force and torque limits x0.8",
            {
                "robots.drive_force_n": robots.drive_force_n * 0.8,
                "robots.drive_torque_nm": robots.drive_torque_nm * 0.8,
            },
        ),
        Case(
            "goal moved", "goal at (2.2, 0.4) m instead of (2.5, 0)", {"episode.goal_m": [2.2, 0.4]}
        ),
        Case(
            "pose noise",
            "mocap noise 5 mm and 0.01 rad on every pose, each step",
            {"randomization.pose_noise_m": 0.005, "randomization.pose_noise_rad": 0.01},
        ),
        Case(
            "pose latency",
            "every measurement one control period (0.25 s) old",
            {"randomization.pose_latency_steps": [1, 1]},
        ),
        Case(
            "lost answers",
            "each received field lost with probability 0.1",
            {"randomization.answer_loss_probability": 0.1},
        ),
    )


CASES: tuple[Case, ...] = _cases()
"""The suite, in the order it is printed."""


def case_config(case: Case) -> PushingConfig:
    """The task config of ``case``."""
    config = load_task_config(BASE_CONFIG, dict(case.overrides))
    assert isinstance(config, PushingConfig)
    return config


def run_suite(
    policy_dir: str,
    cases: tuple[Case, ...] = CASES,
    episodes: int = 300,
    seed_base: int = EVAL_SEED_BASE,
) -> dict[str, EvalResult]:
    """Evaluate the policy at ``policy_dir`` on every case: case name -> result."""
    from et_core.policy import load_policy

    results = {}
    for case in cases:
        config = case_config(case)
        policy = load_policy(policy_dir, config)
        results[case.name] = evaluate(
            policy, config, policy.comm_mode, episodes=episodes, seed_base=seed_base
        )
    return results


def comm_timeline(
    policy_dir: str,
    case: Case,
    episodes: int = 200,
    window_s: float = 2.5,
    seed_base: int = EVAL_SEED_BASE,
) -> list[float]:
    """Fields received per ``window_s`` of the episode, mean over ``episodes`` seeded episodes
    of ``case`` (does the communication rise after a failure? Fig. 8)."""
    import torch

    from et_core.policy import load_policy
    from et_core.rollout import run_episodes
    from et_core.tasks import make_env

    config = case_config(case)
    policy = load_policy(policy_dir, config)
    env = make_env(config, episodes, comm_mode=policy.comm_mode, dtype=torch.float64)
    batch = run_episodes(env, policy, [seed_base + k for k in range(episodes)], record=True)
    per_step = [float(mask.flatten(1).sum(1).double().mean()) for mask in batch.masks]
    steps = max(1, round(window_s / config.timing.control_period_s))
    return [sum(per_step[i : i + steps]) for i in range(0, len(per_step), steps)]


def format_table(policy_dir: str, results: Mapping[str, EvalResult]) -> str:
    """A Markdown table of one policy's suite results."""
    lines = [
        f"### {policy_dir}",
        "",
        "| case | success [95% CI] | E | C |",
        "|---|---|---|---|",
    ]
    for name, r in results.items():
        lo, hi = r.success_ci95
        lines.append(
            f"| {name} | {r.success_rate:.3f} [{lo:.3f}, {hi:.3f}] | "
            f"{r.mean_performance:.1f} | {r.mean_comm_cost:.0f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", help="pushing policy directories")
    parser.add_argument("--episodes", type=int, default=300, help="episodes per case")
    parser.add_argument(
        "--cases", default="", help="comma-separated case names (default: all); see --list"
    )
    parser.add_argument("--list", action="store_true", help="print the cases and exit")
    parser.add_argument("--json", default=None, help="also write the results to this JSON file")
    parser.add_argument(
        "--timeline",
        action="store_true",
        help="instead: fields received per 2.5 s of the episode, per case (Fig. 8's question)",
    )
    args = parser.parse_args(argv)
    if args.list:
        for case in CASES:
            print(f"{case.name:16s} {case.description}")
        return 0
    cases = CASES
    if args.cases:
        by_name = {case.name: case for case in CASES}
        wanted = [name.strip() for name in args.cases.split(",")]
        unknown = [name for name in wanted if name not in by_name]
        if unknown:
            print(
                f"et_core.robustness: unknown case {unknown[0]!r}; known: {', '.join(by_name)}",
                file=sys.stderr,
            )
            return 2
        cases = tuple(by_name[name] for name in wanted)
    if args.episodes < 1:
        print("et_core.robustness: --episodes must be >= 1", file=sys.stderr)
        return 2
    if args.timeline:
        for policy_dir in args.policies:
            print(f"### {policy_dir}: fields received per 2.5 s ({args.episodes} episodes)")
            for case in cases:
                try:
                    windows = comm_timeline(policy_dir, case, args.episodes)
                except (ConfigError, FileNotFoundError, ValueError) as error:
                    print(f"et_core.robustness: {policy_dir}: {error}", file=sys.stderr)
                    return 2
                print(f"{case.name:16s} " + " ".join(f"{w:5.0f}" for w in windows))
        return 0
    everything = {}
    for policy_dir in args.policies:
        try:
            results = run_suite(policy_dir, cases, args.episodes)
        except (ConfigError, FileNotFoundError, ValueError) as error:
            print(f"et_core.robustness: {policy_dir}: {error}", file=sys.stderr)
            return 2
        print(format_table(policy_dir, results), flush=True)
        print()
        everything[policy_dir] = {name: asdict(r) for name, r in results.items()}
    if args.json:
        with open(args.json, "w") as stream:
            json.dump({"episodes": args.episodes, "results": everything}, stream, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
