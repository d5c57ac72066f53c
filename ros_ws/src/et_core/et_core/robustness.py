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
from typing import TYPE_CHECKING, Any

from et_core.config import ConfigError, load_task_config
from et_core.evaluate import EVAL_SEED_BASE, EvalResult, evaluate
from et_core.tasks.pushing.config import PushingConfig

if TYPE_CHECKING:
    import torch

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

FAILURE_CASES: tuple[Case, ...] = tuple(
    case
    for case in CASES
    if case.name in ("paper", "robot 2 fails", "robot 3 fails", "failure early", "failure late")
)
"""The cases that move the failure: ``--failure-response``'s default."""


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


def received_masks(
    policy_dir: str, config: PushingConfig, episodes: int, seed_base: int = EVAL_SEED_BASE
) -> torch.Tensor:
    """``(B, T, N, N, L)`` bool: what each agent received from whom at every step (receiver,
    source, field) in ``episodes`` seeded float64 episodes of ``config``."""
    import torch

    from et_core.policy import load_policy
    from et_core.rollout import run_episodes
    from et_core.tasks import make_env

    policy = load_policy(policy_dir, config)
    env = make_env(config, episodes, comm_mode=policy.comm_mode, dtype=torch.float64)
    batch = run_episodes(env, policy, [seed_base + k for k in range(episodes)], record=True)
    return torch.stack(batch.masks, dim=1)


def comm_timeline(
    policy_dir: str,
    case: Case,
    episodes: int = 200,
    window_s: float = 2.5,
    seed_base: int = EVAL_SEED_BASE,
) -> list[float]:
    """Fields received per ``window_s`` of the episode, mean over ``episodes`` seeded episodes
    of ``case`` (does the communication rise after a failure? Fig. 8)."""
    config = case_config(case)
    masks = received_masks(policy_dir, config, episodes, seed_base)
    per_step = masks.flatten(2).sum(2).double().mean(0).tolist()
    steps = max(1, round(window_s / config.timing.control_period_s))
    return [sum(per_step[i : i + steps]) for i in range(0, len(per_step), steps)]


@dataclass(frozen=True)
class FailureResponse:
    """Does a failure make the team ask more? One failure case against the same seeds with no
    robot failing: the episodes are identical up to the failure, so what differs after it is
    the failure's doing (Fig. 8's claim, measured without the clock as a confounder)."""

    case: str
    failed_robot: int
    """Index of the failing robot (0 is the paper's robot 1)."""
    failure_time_s: float
    window_s: float
    """Length of the window that starts at the failure [s]."""
    episodes: int
    fields_with_failure: float
    """Fields received in the window, mean per episode, with the failure."""
    fields_without_failure: float
    """The same, same seeds and window, with no robot failing."""
    difference_ci95: tuple[float, float]
    """95% interval of the mean per-episode difference (with - without; normal approximation)."""
    about_failed_with: float
    """Fields about the failing robot received by its teammates in the window, per episode."""
    about_failed_without: float
    identical_before: bool
    """Whether every receive mask up to the failure's step matched in the two runs."""

    @property
    def difference(self) -> float:
        return self.fields_with_failure - self.fields_without_failure


def failure_response(
    policy_dir: str,
    case: Case,
    episodes: int = 200,
    window_s: float = 2.5,
    seed_base: int = EVAL_SEED_BASE,
) -> FailureResponse:
    """Fields received in the ``window_s`` after ``case``'s failure, against the same seeds of
    ``case`` with ``failure.enabled`` off; a ValueError if ``case`` has no failure."""
    import torch

    from et_core.tasks.pushing.randomization import failure_step_of

    config = case_config(case)
    if not config.failure.enabled or config.randomization.failure_probabilities:
        raise ValueError(f"case {case.name!r} has no fixed failure to respond to")
    healthy = load_task_config(BASE_CONFIG, {**case.overrides, "failure.enabled": False})
    period = config.timing.control_period_s
    first = failure_step_of(config.failure.time_s, period)
    last = min(first + max(1, round(window_s / period)), config.timing.episode_steps)
    broken, fine = (received_masks(policy_dir, c, episodes, seed_base) for c in (config, healthy))
    robot = config.failure.robot
    teammates = [i for i in range(broken.shape[2]) if i != robot]

    def in_window(mask: torch.Tensor) -> torch.Tensor:
        return mask[:, first:last].flatten(2).sum(2).sum(1).double()  # (B,)

    def about_failed(mask: torch.Tensor) -> float:
        return float(mask[:, first:last, teammates, robot].sum() / episodes)

    with_failure, without = in_window(broken), in_window(fine)
    diff = with_failure - without
    half = 1.96 * float(diff.std()) / episodes**0.5 if episodes > 1 else float("nan")
    return FailureResponse(
        case=case.name,
        failed_robot=robot,
        failure_time_s=config.failure.time_s,
        window_s=(last - first) * period,
        episodes=episodes,
        fields_with_failure=float(with_failure.mean()),
        fields_without_failure=float(without.mean()),
        difference_ci95=(float(diff.mean()) - half, float(diff.mean()) + half),
        about_failed_with=about_failed(broken),
        about_failed_without=about_failed(fine),
        identical_before=bool(torch.equal(broken[:, : first + 1], fine[:, : first + 1])),
    )


def format_failure_responses(policy_dir: str, responses: list[FailureResponse]) -> str:
    """A Markdown table of one policy's failure responses."""
    window = responses[0].window_s if responses else 0.0
    lines = [
        f"### {policy_dir}: fields received in the {window:g} s after the failure, per episode",
        "",
        (
            "| case | with the failure | same seeds, no failure | difference [95% CI] "
            "| about the failing robot: with / without |"
        ),
        "|---|---:|---:|---|---|",
    ]
    for r in responses:
        lo, hi = r.difference_ci95
        lines.append(
            f"| {r.case} (robot {r.failed_robot + 1} at {r.failure_time_s:g} s) "
            f"| {r.fields_with_failure:.1f} | {r.fields_without_failure:.1f} "
            f"| {r.difference:+.1f} [{lo:+.1f}, {hi:+.1f}] "
            f"| {r.about_failed_with:.1f} / {r.about_failed_without:.1f} |"
            + ("" if r.identical_before else " (the runs differed before the failure)")
        )
    return "\n".join(lines)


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
    parser.add_argument(
        "--failure-response",
        action="store_true",
        help="instead: fields received in the 2.5 s after each failure case's failure, against "
        "the same seeds with no failure (does a failure make the team ask?)",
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
    if args.failure_response:
        if not args.cases:
            cases = FAILURE_CASES
        failing = [c for c in cases if case_config(c).failure.enabled]
        if not failing:
            print(
                "et_core.robustness: --failure-response needs a case with a failure",
                file=sys.stderr,
            )
            return 2
        for policy_dir in args.policies:
            try:
                responses = [failure_response(policy_dir, c, args.episodes) for c in failing]
            except (ConfigError, FileNotFoundError, ValueError) as error:
                print(f"et_core.robustness: {policy_dir}: {error}", file=sys.stderr)
                return 2
            print(format_failure_responses(policy_dir, responses), flush=True)
            print()
        return 0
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
