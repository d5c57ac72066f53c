"""Seeded evaluation of policies: success rate (95% Wilson interval), mean E and mean C.

Evaluation episodes use seeds ``EVAL_SEED_BASE + k``, disjoint from every training seed
(training uses ``run_seed * TRAIN_SEED_STRIDE + episode`` with fewer than 1e7 episodes a run).

    python -m et_core.evaluate policies/pushing-event policies/pushing-high --episodes 1000
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass

import torch

from et_core.config import TaskConfig, config_from_dict, load_task_config
from et_core.rollout import Policy, run_episodes
from et_core.tasks import heuristic_for, make_env

EVAL_SEED_BASE = 1_000_000_000
VALIDATION_SEED_BASE = 1_500_000_000
"""Seeds of the trainer's periodic evaluations (model selection), disjoint from both training
and the final evaluation."""
TRAIN_SEED_STRIDE = 10_000_000


@dataclass
class EvalResult:
    """Aggregate of N evaluation episodes."""

    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    mean_performance: float
    """Mean E (eq. 9)."""
    mean_comm_cost: float
    """Mean C (eq. 10) per episode."""
    mean_final_distance_m: float
    mean_return: float = 0.0
    """Mean undiscounted eq. (5) return per agent: E less lambda times the agent's requests
    (event mode); E itself for the fixed schedules."""


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def evaluate(
    policy: Policy,
    config: TaskConfig,
    comm_mode: str,
    episodes: int = 1000,
    batch_size: int = 500,
    seed_base: int = EVAL_SEED_BASE,
    dtype: torch.dtype = torch.float64,
) -> EvalResult:
    """Run ``episodes`` seeded episodes in batches and aggregate the paper's metrics."""
    success, performance, cost, distance, returns = [], [], [], [], []
    done = 0
    while done < episodes:
        b = min(batch_size, episodes - done)
        # float64, as the graph (pymunk) integrates: a policy near its thresholds makes
        # rounding-level differences visible, so the offline and graph numbers use one precision.
        env = make_env(config, b, comm_mode=comm_mode, dtype=dtype)
        batch = run_episodes(env, policy, range(seed_base + done, seed_base + done + b))
        success.append(batch.success)
        performance.append(batch.performance)
        cost.append(batch.comm_cost)
        distance.append(batch.final_distance)
        returns.append(batch.reward / env.num_agents)
        done += b
    s = torch.cat(success)
    wins = int(s.sum())
    return EvalResult(
        episodes=episodes,
        success_rate=wins / episodes,
        success_ci95=wilson_interval(wins, episodes),
        mean_performance=torch.cat(performance).mean().item(),
        mean_comm_cost=torch.cat(cost).double().mean().item(),
        mean_final_distance_m=torch.cat(distance).mean().item(),
        mean_return=torch.cat(returns).mean().item(),
    )


def main(argv: list[str] | None = None) -> int:
    from et_core.policy import load_policy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", help="policy directories (or 'heuristic:<task>')")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--comm-mode", default=None, help="heuristic only: event/high/low/none")
    parser.add_argument("--json", default=None, help="also write the results to this JSON file")
    parser.add_argument(
        "--graph-setting",
        action="store_true",
        help="evaluate what the ROS graph simulates (et_core.tasks.graph_setting; pushing: "
        "the task's world randomization only, nominal goal, exact and immediate poses, no lost "
        "answers): lockstep graph episodes equal these",
    )
    args = parser.parse_args(argv)

    def setting(config: TaskConfig) -> TaskConfig:
        if not args.graph_setting:
            return config
        from et_core.tasks import graph_setting

        return graph_setting(config)

    rows = {}
    for name in args.policies:
        if name.startswith("heuristic:"):
            config = setting(load_task_config(name.split(":", 1)[1]))
            mode = args.comm_mode or "none"
            env = make_env(config, 1, comm_mode=mode)
            result = evaluate(heuristic_for(env), config, mode, args.episodes)
        else:
            policy = load_policy(name)
            recorded = policy.metadata.get("task_config")
            # Evaluate on the task the policy was trained on (overrides included).
            config = setting(
                config_from_dict(recorded)
                if recorded
                else load_task_config(policy.metadata["task"])
            )
            policy = load_policy(name, config)
            result = evaluate(policy, config, policy.comm_mode, args.episodes)
        rows[name] = asdict(result)
        lo, hi = result.success_ci95
        print(
            f"{name:40s} success {result.success_rate:.3f} [{lo:.3f}, {hi:.3f}]  "
            f"E {result.mean_performance:9.2f}  C {result.mean_comm_cost:8.1f}"
        )
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(rows, stream, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
