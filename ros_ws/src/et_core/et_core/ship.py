"""Ship a trained policy: copy it under policies/<name>/ with its log and measured results.

    python scripts/ship_policy.py runs/pushing-event-s0 pushing-event [--episodes 1000]
    python scripts/ship_policy.py policies/pushing-event pushing-event   # re-evaluate in place

Copies the run's best-validated weights (``policy-best/``, chosen by the trainer's periodic
evaluations on the validation seeds; ``policy/``, the final weights, with ``--final`` or when a run
has no ``policy-best/``) and ``log.csv``, evaluates the policy on
``--episodes`` seeded episodes (the offline evaluation's seeds) and on the first
``REGRESSION_EPISODES`` of them, and writes both into ``policy.json`` (``evaluation`` and
``regression``). The regression block is what CI reproduces. Further training seeds
(``--seed-runs``) are evaluated into ``seeds.json``. ``ship`` does it; ``main`` is the command
line (``scripts/ship_policy.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
import sys
from pathlib import Path
from typing import Any

import torch

from et_core.config import config_from_dict
from et_core.evaluate import EvalResult, evaluate
from et_core.policy import layout_metadata, load_policy
from et_core.runtime import export_runtime
from et_core.tasks import make_env

REGRESSION_EPISODES = 200


def policy_source(run: Path, final: bool) -> Path:
    """The policy directory to ship from a run (or a policy directory itself)."""
    if (run / "policy.json").exists():
        return run
    if not final and (run / "policy-best" / "policy.json").exists():
        return run / "policy-best"
    return run / "policy"


def repository_path(path: Path) -> str:
    """``path`` relative to the current directory (the repository, where a shipment runs) when
    it lies inside it, else as given: a shipped policy.json names no machine's directories."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def exact_control_bounds(metadata: dict) -> None:
    """Trainers before 2026-12-15 wrote the control bounds rounded to float32 (0.2000000030 for
    0.2); write the task's exact bounds, which load_policy checks for equality."""
    env = make_env(config_from_dict(metadata["task_config"]), 1, comm_mode=metadata["comm_mode"])
    exact = layout_metadata(env, metadata["comm_mode"])
    for key in ("control_low", "control_high"):
        if not all(math.isclose(a, b, rel_tol=1e-7) for a, b in zip(metadata[key], exact[key])):
            raise ValueError(f"{key} {metadata[key]} is not the task's {exact[key]}")
        metadata[key] = exact[key]


def exact_control_bounds_file(directory: Path) -> None:
    """``exact_control_bounds`` on ``directory/policy.json``, in place."""
    path = directory / "policy.json"
    metadata = json.loads(path.read_text())
    exact_control_bounds(metadata)
    path.write_text(json.dumps(metadata, indent=2) + "\n")


def source_run_record(train_config: dict[str, Any]) -> dict[str, Any]:
    """How the run that a warm-started run started from (``--init-from``) was trained, from
    that run's final ``policy/policy.json`` beside the checkpoint: ``{"run", "updates",
    "wall_time_s"}`` (its time is not in the warm-started run's clock, but it is part of what
    the policy cost); {} for a run trained from scratch or a source not on this machine."""
    init_from = train_config.get("init_from")
    if not init_from:
        return {}
    path = Path(init_from).parent / "policy" / "policy.json"
    if not path.exists():
        return {}
    meta = json.loads(path.read_text())
    return {"run": Path(init_from).parent.name, "updates": meta["updates"],
            "wall_time_s": meta["wall_time_s"]}  # fmt: skip


def how_it_ended(run: Path) -> dict[str, Any]:
    """How training run ``run`` ended, from its final ``policy/policy.json``: its updates, its
    trainer's wall time and why it stopped; {} where there is none (a policy re-evaluated in
    place, or a run trained before the reason was recorded)."""
    path = run / "policy" / "policy.json"
    if not path.exists():
        return {}
    meta = json.loads(path.read_text())
    train = meta.get("train_config", {})
    if "gave_up" not in meta:
        return {}
    if meta["gave_up"]:
        above = train.get("give_up_below", 0.0)
        ended = (
            f"gave up: no validation success{f' above {above:g}' if above else ''} "
            f"by {train['give_up_updates']} updates"
        )
    elif meta.get("stopped_at_success"):
        ended = f"validation success >= {train['stop_at_success']:g}"
        if train.get("validate_graph_setting"):
            ended += " in the task's and the graph's settings"
        if train.get("stop_at_comm_cost"):
            ended += f" and C <= {train['stop_at_comm_cost']:g}"
    elif meta["episodes"] >= train["total_episodes"]:
        ended = "episode budget"
    else:
        ended = "wall-time budget"
    source = source_run_record(train)
    return {
        "training_updates": meta["updates"],
        "training_wall_s": meta["wall_time_s"],
        "ended": ended,
        **({"source_updates": source["updates"], "source_wall_s": source["wall_time_s"]}
           if source else {}),
    }  # fmt: skip


def ship(
    run: Path,
    target: Path,
    episodes: int,
    final: bool = False,
    seed_runs: list[Path] | None = None,
) -> tuple[EvalResult, list[dict[str, Any]]]:
    """Ship ``run``'s policy to ``target`` (or re-evaluate ``target`` in place), evaluated on
    ``episodes`` episodes; the evaluation and one row per training seed (``run`` first, then
    ``seed_runs``; ``seeds.json`` is written when there are several)."""
    for seed_run in [run, *(seed_runs or [])]:  # before anything under target changes
        chosen = policy_source(seed_run, final)
        missing = [p for p in (chosen / "actor.pt", chosen / "policy.json") if not p.exists()]
        if chosen.resolve() != target.resolve() and not (seed_run / "log.csv").exists():
            missing.append(seed_run / "log.csv")
        if missing:
            raise ValueError(f"{seed_run} has no trained policy to ship: {missing[0]} is missing")
    target.mkdir(parents=True, exist_ok=True)
    source = policy_source(run, final)
    shipped_from = None
    if source.resolve() != target.resolve():  # else: re-evaluate a shipped policy in place
        # The seeds' logs and rows of an earlier shipment: another seed may be the best now.
        for stale in [*target.glob("log-s*.csv"), target / "seeds.json"]:
            stale.unlink(missing_ok=True)
        for name in ("actor.pt", "policy.json"):
            shutil.copy2(source / name, target / name)
        shutil.copy2(run / "log.csv", target / "log.csv")
        shipped_from = repository_path(source)
    exact_control_bounds_file(target)  # on disk: load_policy below reads the file
    metadata = json.loads((target / "policy.json").read_text())
    config = config_from_dict(metadata["task_config"])
    policy = load_policy(target, config)
    full = evaluate(policy, config, policy.comm_mode, episodes)
    regression = evaluate(policy, config, policy.comm_mode, REGRESSION_EPISODES)
    metadata["evaluation"] = dataclasses.asdict(full)
    metadata["regression"] = dataclasses.asdict(regression)
    if shipped_from is not None:
        metadata["shipped_from"] = shipped_from
    if source_run := source_run_record(metadata.get("train_config") or {}):
        metadata["warm_start_source"] = source_run
    (target / "policy.json").write_text(json.dumps(metadata, indent=2) + "\n")
    export_runtime(target)  # the torch-free runtime a robot loads, from the shipped weights
    seeds = []
    for seed_run in [run, *(seed_runs or [])]:
        chosen = policy_source(seed_run, final)
        if chosen != source:
            exact_control_bounds_file(chosen)
        seed_policy = load_policy(chosen, config)
        seed = seed_policy.metadata["seed"]
        result = (
            full
            if seed_run == run
            else evaluate(seed_policy, config, seed_policy.comm_mode, episodes)
        )
        seeds.append(
            {
                "seed": seed,
                "success_rate": result.success_rate,
                "mean_performance": result.mean_performance,
                "mean_comm_cost": result.mean_comm_cost,
                "episodes": episodes,
                "env_steps": seed_policy.metadata["env_steps"],
                **how_it_ended(seed_run),
            }
        )
        if seed_run != run:
            shutil.copy2(seed_run / "log.csv", target / f"log-s{seed}.csv")
    if len(seeds) > 1:
        (target / "seeds.json").write_text(json.dumps(seeds, indent=2) + "\n")
    return full, seeds


def main(argv: list[str] | None = None, *, root: Path | None = None) -> int:
    """The command line; prints each seed's and the shipped policy's results. ``root`` is the
    repository (default: the current directory): ``--policies-dir`` defaults to
    ``<root>/policies``."""
    root = Path.cwd() if root is None else root
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("name")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--final", action="store_true", help="ship the final, not the best")
    parser.add_argument("--policies-dir", default=str(root / "policies"), help="ship under here")
    parser.add_argument(
        "--seed-runs",
        nargs="*",
        default=[],
        help="further training seeds' run dirs: evaluated into seeds.json, "
        "their logs copied as log-s<seed>.csv",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    target = Path(args.policies_dir) / args.name
    try:
        full, seeds = ship(
            Path(args.run_dir), target, args.episodes, args.final, [Path(r) for r in args.seed_runs]
        )
    except ValueError as error:
        print(f"ship_policy: {error}", file=sys.stderr)
        return 2
    if len(seeds) > 1:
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
