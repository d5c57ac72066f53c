"""The inputs of the results page: the shipped policies, their evaluations, the heuristics' and
the per-seed spread. Every number of ours on the page is computed here or in a section, from
``policies/`` and ``runs/``."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from et_core.config import TaskConfig, load_task_config
from et_core.evaluate import EvalResult, evaluate
from et_core.layout import low_period_steps, schedule_on
from et_core.modes import comm_mode
from et_core.policy import METADATA_FILE, PolicyError, load_policy
from et_core.provenance import DIRTY_SUFFIX, git_commit
from et_core.results.format import rel
from et_core.tasks import heuristic_for, make_env

Log = Callable[[str], None]
"""Where progress messages go (stderr in ``main``)."""

NAMES = (
    "transport-event",
    "transport-high",
    "pushing-event",
    "pushing-high",
    "pushing-low",
    "pushing-none",
)
DR_NAMES = ("pushing-event-dr", "pushing-high-dr")
"""Policies trained with domain randomization (config ``pushing-dr``, issue 9)."""
ROBUSTNESS_NAMES = (
    "pushing-event",
    "pushing-high",
    "pushing-low",
    "pushing-none",
    *DR_NAMES,
)  # the robustness table's columns
PUSHING_MODES = ("high", "low", "none", "event")  # Table III's column order
TASKS = ("transport", "pushing")

SeedRows = list[dict[str, float]]
"""One ``{seed, success_rate, mean_performance, mean_comm_cost}`` per training seed."""


@dataclasses.dataclass(frozen=True)
class Paths:
    """Where the page reads from and writes to; ``root`` is the repository, which the page's
    paths are shown relative to."""

    root: Path
    policies: Path
    runs: Path
    out: Path
    img: Path

    @property
    def base(self) -> Path:
        """The page's directory: its image links are relative to it."""
        return self.out.parent


@dataclasses.dataclass
class Shipped:
    """One shipped policy and what we computed from it."""

    name: str
    directory: Path
    metadata: dict[str, Any]
    result: EvalResult | None = None
    error: str | None = None

    @property
    def task(self) -> str:
        return self.name.split("-", 1)[0]

    @property
    def mode(self) -> str:
        return self.name.split("-", 1)[1]


@dataclasses.dataclass
class Collected:
    """Everything the sections need that is computed before the page is written."""

    configs: dict[str, TaskConfig]
    by_name: dict[str, Shipped]
    missing: list[str]
    heuristics: dict[str, EvalResult]
    spread: dict[str, tuple[str, SeedRows]]
    """Per-seed results by policy name, with where they come from."""
    spread_notes: list[str]
    figures: dict[str, list[Path]] = dataclasses.field(default_factory=dict)
    curve_sources: dict[str, tuple[list[Path], str]] = dataclasses.field(default_factory=dict)
    """The learning-curve logs by policy name, and ``runs`` or ``shipped``."""

    @property
    def usable(self) -> dict[str, Shipped]:
        """The shipped policies that were evaluated."""
        return {n: s for n, s in self.by_name.items() if s.result is not None}


# ---- inputs --------------------------------------------------------------------------------
def find_shipped(policies_dir: Path) -> tuple[list[Shipped], list[str]]:
    """The policies of ``NAMES`` that are there (an unreadable ``policy.json`` is kept, with its
    error, so the page says why it is not used) and the names that are missing."""
    shipped, missing = [], []
    for name in NAMES:
        directory = policies_dir / name
        meta = directory / METADATA_FILE
        if not meta.is_file() or not (directory / "actor.pt").is_file():
            missing.append(name)
            continue
        try:
            metadata = json.loads(meta.read_text())
            if not isinstance(metadata, dict):
                raise TypeError("not a JSON object")
        except (OSError, ValueError, TypeError) as error:
            shipped.append(Shipped(name, directory, {}, error=f"unreadable policy.json: {error}"))
            continue
        shipped.append(Shipped(name, directory, metadata))
    return shipped, missing


def run_dirs(runs_dir: Path, name: str) -> list[Path]:
    """``runs/<name>-s<seed>/`` directories with a log.csv, by seed."""
    found = []
    for path in runs_dir.glob(f"{name}-s*"):
        seed = path.name[len(name) + 2 :]
        if path.is_dir() and seed.isdigit() and (path / "log.csv").is_file():
            found.append((int(seed), path))
    return [path for _, path in sorted(found)]


def curve_logs(runs_dir: Path, policies_dir: Path, name: str) -> tuple[list[Path], str]:
    """Learning-curve logs of a policy name: the run directories if any, else the logs
    shipped with the policy (``log.csv``, ``log-s<seed>.csv``)."""
    dirs = run_dirs(runs_dir, name)
    if dirs:
        return [d / "log.csv" for d in dirs], "runs"
    shipped = policies_dir / name
    logs = sorted(shipped.glob("log-s*.csv"))
    if (shipped / "log.csv").is_file():
        logs = [shipped / "log.csv", *logs]
    return logs, "shipped"


def read_seeds_json(path: Path) -> tuple[SeedRows | None, str | None]:
    """The rows of a ``seeds.json`` and None, or None and what is wrong with it."""
    if not path.is_file():
        return None, None
    try:
        rows = json.loads(path.read_text())
        keys = ("seed", "success_rate", "mean_performance", "mean_comm_cost")
        if not isinstance(rows, list) or not all(
            isinstance(r, dict) and all(k in r for k in keys) for r in rows
        ):
            raise ValueError(f"want a list of objects with keys {', '.join(keys)}")
        return rows, None
    except ValueError as error:
        return None, f"{path}: {error}"


def page_commit(root: Path) -> str:
    """The commit the page is generated at, so that a reader can tell a stale page."""
    commit = git_commit(root)
    return commit.removesuffix(DIRTY_SUFFIX) + (
        " (with uncommitted changes)" if commit.endswith(DIRTY_SUFFIX) else ""
    )


# ---- computations --------------------------------------------------------------------------
def evaluate_dir(directory: Path, config: TaskConfig, episodes: int) -> EvalResult:
    """A policy directory on the evaluation seeds of ``config``, in its own comm mode."""
    policy = load_policy(directory, config)
    return evaluate(policy, config, policy.comm_mode, episodes)


def evaluate_shipped(
    policies_dir: Path, configs: dict[str, TaskConfig], episodes: int, log: Log
) -> tuple[dict[str, Shipped], list[str]]:
    """Every shipped policy evaluated on its task (or the reason it is not), and the missing
    names."""
    shipped, missing = find_shipped(policies_dir)
    by_name: dict[str, Shipped] = {}
    for item in shipped:
        by_name[item.name] = item
        if item.error:
            continue
        if item.metadata.get("task") != item.task or item.metadata.get("comm_mode") != item.mode:
            item.error = (
                f"policy.json says task {item.metadata.get('task')!r}, comm_mode "
                f"{item.metadata.get('comm_mode')!r}; the directory name says {item.name!r}"
            )
            continue
        log(f"evaluating {item.name} ({episodes} episodes)")
        try:
            item.result = evaluate_dir(item.directory, configs[item.task], episodes)
        except PolicyError as error:
            item.error = str(error)
    return by_name, missing


def evaluate_heuristics(configs: dict[str, TaskConfig], episodes: int) -> dict[str, EvalResult]:
    """The scripted heuristic of each task, and of pushing without the failure: the baselines
    the learned policies are read against."""
    heuristics: dict[str, EvalResult] = {}
    for task, config in configs.items():
        heuristics[task] = evaluate(
            heuristic_for(make_env(config, 1, "none")), config, "none", episodes
        )
    no_failure = load_task_config("pushing", {"failure.enabled": False})
    heuristics["pushing-no-failure"] = evaluate(
        heuristic_for(make_env(no_failure, 1, "none")), no_failure, "none", episodes
    )
    return heuristics


def seed_spread(
    paths: Paths, configs: dict[str, TaskConfig], seed_episodes: int, log: Log
) -> tuple[dict[str, tuple[str, SeedRows]], list[str]]:
    """Per-seed results: ``seeds.json`` if shipped, else every ``runs/<name>-s<seed>/policy/``
    evaluated on ``seed_episodes`` (skipped at 0); and notes on what could not be read."""
    spread: dict[str, tuple[str, SeedRows]] = {}
    notes: list[str] = []
    for name in NAMES:
        rows, problem = read_seeds_json(paths.policies / name / "seeds.json")
        if problem:
            notes.append(problem)
        if rows is not None:
            spread[name] = (f"`{rel(paths.policies / name / 'seeds.json', paths.root)}`", rows)
            continue
        policy_runs = [d for d in run_dirs(paths.runs, name) if (d / "policy").is_dir()]
        if len(policy_runs) < 2 or seed_episodes <= 0:
            continue
        rows = []
        for run in policy_runs:
            log(f"evaluating {run}/policy ({seed_episodes} episodes)")
            try:
                result = evaluate_dir(run / "policy", configs[name.split("-")[0]], seed_episodes)
            except PolicyError as error:
                notes.append(f"{run}/policy: {error}")
                continue
            rows.append(
                {
                    "seed": int(run.name.rsplit("-s", 1)[1]),
                    "success_rate": result.success_rate,
                    "mean_performance": result.mean_performance,
                    "mean_comm_cost": result.mean_comm_cost,
                }
            )
        if len(rows) >= 2:
            spread[name] = (f"runs/{name}-s*/policy, {seed_episodes} episodes each", rows)
    return spread, notes


def seed_summary(
    entry: tuple[str, SeedRows] | None, key: str = "success_rate"
) -> tuple[float, float] | None:
    """(median, worst) of ``key`` over a policy's training seeds; worst is the minimum
    (success) or the maximum (cost)."""
    if not entry:
        return None
    values = sorted(float(row[key]) for row in entry[1])
    mid = len(values) // 2
    median = values[mid] if len(values) % 2 else (values[mid - 1] + values[mid]) / 2
    worst = values[-1] if key == "mean_comm_cost" else values[0]
    return median, worst


def schedule_cost(config: TaskConfig, mode: str) -> int:
    """C of a fixed schedule, from the config alone (every agent receives every field)."""
    env = make_env(config, 1, comm_mode="none")
    steps = config.timing.episode_steps
    per_step = env.num_agents * env.num_agents * env.num_fields
    if comm_mode(mode).learned:
        return 0  # learned, not a schedule
    return sum(schedule_on(mode, k, low_period_steps(config)) for k in range(steps)) * per_step


def collect(paths: Paths, episodes: int, seed_episodes: int, log: Log) -> Collected:
    """Evaluate the shipped policies, the heuristics and the seed spread, in that order."""
    configs = {task: load_task_config(task) for task in TASKS}
    by_name, missing = evaluate_shipped(paths.policies, configs, episodes, log)
    log("evaluating the scripted heuristics")
    heuristics = evaluate_heuristics(configs, episodes)
    spread, notes = seed_spread(paths, configs, seed_episodes, log)
    return Collected(configs, by_name, missing, heuristics, spread, notes)
