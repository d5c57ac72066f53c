"""Regenerate docs/results.md and its figures (docs/img/) from the shipped policies.

    source scripts/env.sh
    python scripts/make_results.py                  # 1000 evaluation episodes per policy
    python scripts/make_results.py --episodes 200   # quicker

Reads ``policies/<name>/`` (``policy.json`` + ``actor.pt``; optional ``log.csv``, ``log-s<seed>.csv``
and ``seeds.json``) for the names in ``NAMES``, and the run directories ``runs/<name>-s<seed>/``
when they exist (their ``log.csv`` for the learning curves, their ``policy/`` for the per-seed
spread). Every number of ours on the page is computed here, from those files; the only constants
are the paper's values (``PAPER_*``). Missing policies are skipped and listed on the page.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import torch
from et_core import plots
from et_core.config import TaskConfig, load_task_config
from et_core.envs import make_env
from et_core.evaluate import EVAL_SEED_BASE, EvalResult, evaluate
from et_core.heuristics import heuristic_for
from et_core.layout import low_period_steps, schedule_on
from et_core.modes import comm_mode
from et_core.policy import METADATA_FILE, PolicyError, load_policy
from et_core.train import maddpg_cli_args

ROOT = Path(__file__).resolve().parents[1]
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
# The paper's values (Shibata et al., section V). Nothing else on the page is a constant.
PAPER_SUCCESS = {"high": 0.99, "low": 0.87, "none": 0.84, "event": 0.99}  # Table III
PAPER_COMM_COST = {"high": 8.1e3, "low": 4.1e2, "event": 1.3e2}  # Table IV
PAPER_TRANSPORT = {
    "event": "E converges to almost the same value as high (Fig. 3); C almost 0 (Fig. 5)",
    "high": "reference: every field of every agent at every step",
}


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


# ---- formatting ----------------------------------------------------------------------------
def fmt_rate(result: EvalResult) -> str:
    lo, hi = result.success_ci95
    return f"{result.success_rate:.3f} [{lo:.3f}, {hi:.3f}]"


def fmt_sci(value: float) -> str:
    """``8.1×10^3`` (the paper's style) from 100 up, plain below."""
    if value == 0:
        return "0"
    if abs(value) >= 100:
        mantissa, exponent = f"{value:.1e}".split("e")
        return f"{mantissa}×10^{int(exponent)}"
    return f"{value:.3g}"


def fmt_cost(value: float) -> str:
    return f"{fmt_sci(value)} ({value:.1f})" if abs(value) >= 100 else fmt_sci(value)


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def rel(path: Path, start: Path) -> str:
    try:
        return str(path.resolve().relative_to(start.resolve()))
    except ValueError:
        return str(path)


def git_commit() -> str:
    out = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    commit = out.stdout.strip() or "unknown"
    return commit + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


# ---- inputs --------------------------------------------------------------------------------
def find_shipped(policies_dir: Path) -> tuple[list[Shipped], list[str]]:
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


def read_seeds_json(path: Path) -> tuple[list[dict[str, float]] | None, str | None]:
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


# ---- computations --------------------------------------------------------------------------
def evaluate_dir(directory: Path, config: TaskConfig, episodes: int) -> EvalResult:
    policy = load_policy(directory, config)
    return evaluate(policy, config, policy.comm_mode, episodes)


def schedule_cost(config: TaskConfig, mode: str) -> int:
    """C of a fixed schedule, from the config alone (every agent receives every field)."""
    env = make_env(config, 1, comm_mode="none")
    steps = config.timing.episode_steps
    per_step = env.num_agents * env.num_agents * env.num_fields
    if comm_mode(mode).learned:
        return 0  # learned, not a schedule
    return sum(schedule_on(mode, k, low_period_steps(config)) for k in range(steps)) * per_step


def train_command(shipped: Shipped) -> tuple[str, list[str]]:
    """The explicit ``et_core.train`` command that retrains a shipped policy, from the
    provenance in its policy.json, and notes on what it cannot pin down."""
    meta = shipped.metadata
    train = meta.get("train_config") or {}
    maddpg = meta.get("maddpg") or {}
    notes = []
    if not train:
        return "", ["policy.json records no train_config"]
    seed = train.get("seed", meta.get("seed", 0))
    args = [
        "python",
        "-m",
        "et_core.train",
        "--task",
        str(train["task"]),
        "--comm-mode",
        str(train["comm_mode"]),
        "--seed",
        str(seed),
        "--out",
        f"runs/{shipped.name}-s{seed}",
        "--num-envs",
        str(train["num_envs"]),
        # The episode count actually trained: reproduces a run that --max-wall-s stopped.
        "--episodes",
        str(meta.get("episodes", train["total_episodes"])),
        "--updates-per-step",
        str(train["updates_per_step"]),
        "--learning-starts",
        str(train["learning_starts"]),
        "--eval-every",
        str(train["eval_every_episodes"]),
        "--eval-episodes",
        str(train["eval_episodes"]),
        "--checkpoint-every",
        str(train["checkpoint_every_episodes"]),
        "--threads",
        str(train["threads"]),
    ]
    if train.get("stop_at_success"):
        args += ["--stop-at-success", str(train["stop_at_success"])]
    if train.get("compile_env"):
        args.append("--compile-env")
    if train.get("penalty_warmup_episodes"):
        args += ["--penalty-warmup-episodes", str(train["penalty_warmup_episodes"])]
    if train.get("select_by", "performance") != "performance":
        args += ["--select-by", str(train["select_by"])]
    if train.get("task_overrides"):
        args += ["--task-overrides", json.dumps(train["task_overrides"])]
    args += maddpg_cli_args(maddpg)
    args.append("--no-progress")
    stopped_by_clock = meta.get("episodes") != train.get("total_episodes")
    if str(meta.get("shipped_from", "")).endswith("policy-best"):
        notes.append(
            f"the weights are the run's best validation checkpoint, at episode "
            f"{meta.get('episodes')}; the command above runs to that episode, whose "
            "`policy-best/` is that checkpoint"
        )
    elif train.get("max_wall_s") and stopped_by_clock:
        notes.append(
            f"trained with `--max-wall-s {train['max_wall_s']:g}`, which stopped it at "
            f"{meta.get('episodes')} episodes; the command above fixes that count instead"
        )
    if train.get("stop_at_success"):
        notes.append("`--stop-at-success` ends the run at the first evaluation reaching it")
    if meta.get("commit"):
        notes.append(
            f"trained at commit `{meta['commit']}`: check it out to reproduce the run bit for "
            "bit (a later change of the simulator's float32 arithmetic changes the curve)"
        )
    return shlex.join(args), notes


def cost_by_requester(shipped: Shipped, config: TaskConfig, episodes: int = 200) -> list[str]:
    """Who pays the event-triggered C: received fields per episode by requesting agent."""
    from et_core.rollout import run_episodes

    policy = load_policy(shipped.directory, config)
    env = make_env(config, episodes, comm_mode="event", dtype=torch.float64)
    seeds = range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes)
    actions: list[torch.Tensor] = []

    def recording(obs: torch.Tensor, env_) -> torch.Tensor:
        actions.append(policy(obs, env_))
        return actions[-1]

    masks = torch.stack(run_episodes(env, recording, seeds, record=True).masks)  # (T, B, N, N, L)
    comm = torch.stack(actions)[..., env.control_dim :]  # (T, B, N, N + L) in [-1, 1]
    saturated = (comm.abs() > 0.9).double().mean().item()
    maddpg = json.loads((shipped.directory / "policy.json").read_text())["maddpg"]
    noise = maddpg["comm_noise"]
    flip = 0.5 * math.erfc(0.9 / (noise * math.sqrt(2)))  # P(noise < -0.9) at a +-0.9 output
    # Binary gate: P(request) = sigmoid(logit), logit = atanh(a); how many decisions the
    # training-time sample still flips at least 5% of the time.
    logits = torch.atanh(comm.clamp(-1 + 1e-12, 1 - 1e-12))
    undecided = (torch.sigmoid(-logits.abs()) > 0.05).double().mean().item()
    n = config.num_agents
    total = masks.sum(dim=(0, 3, 4)).double().mean(dim=0)  # (N,) by requester
    own = torch.stack([masks[:, :, i, i].sum(dim=(0, -1)) for i in range(n)], -1).double()
    failed = config.failure.robot if config.failure.enabled else None
    fail_step = math.ceil(config.failure.time_s / config.timing.control_period_s - 1e-9)
    after = masks[fail_step:].sum(dim=(0, 3, 4)).double().mean(dim=0)
    rows = [
        [
            f"agent {i + 1}"
            + (f" (fails at t = {config.failure.time_s:g} s)" if i == failed else ""),
            f"{total[i]:.0f}",
            f"{own.mean(dim=0)[i]:.0f}",
            f"{total[i] - own.mean(dim=0)[i]:.0f}",
            f"{after[i]:.0f}",
        ]
        for i in range(n)
    ]
    return [
        (
            f"Who pays it (`{shipped.name}`, {episodes} evaluation episodes, fields received "
            "per episode by the requesting agent):"
        ),
        "",
        *table(
            [
                "requester",
                "C",
                "own fields (j = i)",
                "other agents' fields",
                f"from t = {config.failure.time_s:g} s on",
            ],
            rows,
        ),
        "",
        *(
            [
                (
                    f"The failed robot pays {after[failed] / max(after.sum(), 1e-9):.0%} of the "
                    "fields received after its actuator stops, though its requests no longer "
                    "change the outcome: the penalty (lambda = 0.01 per requested agent or "
                    "field) has not taught it to stop within our training budget."
                ),
                "",
            ]
            if failed is not None and after[failed] > 0.5 * after.sum()
            else []
        ),
        (
            (
                f"How decided the learned requests are: with the binary gate (training samples "
                f"each request with P = sigmoid(logit)), {undecided:.0%} of the decisions over "
                "these episodes would still be flipped at least 5% of the time in training; at "
                "run time each is the deterministic [logit > 0] of eqs. (2)-(3)."
            )
            if maddpg.get("comm_gate") == "binary"
            else (
                f"Why it is slow to learn: {saturated:.0%} of the communication inputs c, d the "
                "actor outputs over these episodes have |a| > 0.9, where tanh's slope is below "
                f"0.19, and exploration noise of std {noise:g} moves such an output across 0 "
                f"with probability {flip:.1%} at most, so the critic rarely sees what dropping "
                "a request would save."
            )
        ),
        "",
    ]


# ---- the page ------------------------------------------------------------------------------
def robustness_section(policies_dir: Path, img: Path, base: Path, episodes: int, log) -> list[str]:
    """Issue 9: every shipped pushing policy over the robustness suite, the -dr policies on
    their own training distribution and per seed, and Fig. 8 for a failure of robot 2."""
    from et_core.robustness import CASES, case_config, run_suite

    present = [n for n in ROBUSTNESS_NAMES if (policies_dir / n / METADATA_FILE).is_file()]
    lines = ["## Robustness: any robot may fail, domain randomization (issue 9)", ""]
    if episodes <= 0 or not present:
        return [*lines, "Not evaluated (`--robustness-episodes 0` or no pushing policy).", ""]
    results = {}
    for name in present:
        log(f"robustness suite of {name} ({episodes} episodes per case)")
        try:
            results[name] = run_suite(str(policies_dir / name), CASES, episodes)
        except PolicyError as error:
            lines.append(f"- `{name}`: not evaluated ({error})")
    lines += [
        (
            f"`python -m et_core.robustness policies/<name> --episodes {episodes}`: each case is "
            "the paper's setting (`pushing.yaml`) with one thing changed, on the evaluation "
            "seeds; a cell is success [95% CI] and mean C. The `-dr` policies were trained on "
            "`pushing-dr` (ranges in docs/tasks.md), the others on the paper's setting only."
        ),
        "",
    ]
    header = ["case", *[f"`{n}`" for n in results]]
    rows = []
    for case in CASES:
        row = [f"{case.name} ({case.description})"]
        for name in results:
            r = results[name][case.name]
            row.append(f"{fmt_rate(r)}, C {r.mean_comm_cost:.0f}")
        rows.append(row)
    worst = ["worst case"]
    for by_case in results.values():
        case, r = min(by_case.items(), key=lambda item: item[1].success_rate)
        worst.append(f"{r.success_rate:.3f} ({case})")
    rows.append(worst)
    lines += [*table(header, rows), ""]
    dr_present = [n for n in DR_NAMES if n in results]
    if dr_present:
        dr_config = load_task_config("pushing-dr")
        rows = []
        for name in dr_present:
            log(f"evaluating {name} on pushing-dr")
            own = evaluate_dir(policies_dir / name, dr_config, max(episodes, 1000))
            meta = json.loads((policies_dir / name / METADATA_FILE).read_text())
            wall = meta.get("wall_time_s")
            seeds, _ = read_seeds_json(policies_dir / name / "seeds.json")
            seed_text = ", ".join(
                f"s{r['seed']} {float(r['success_rate']):.3f} (C {float(r['mean_comm_cost']):.0f})"
                for r in sorted(seeds or [], key=lambda r: r["seed"])
            )
            rows.append(
                [
                    f"`{name}`",
                    f"{fmt_rate(own)}",
                    f"{own.mean_performance:.1f}",
                    fmt_cost(own.mean_comm_cost),
                    f"{wall / 60:.1f} min" if isinstance(wall, (int, float)) else "",
                    seed_text,
                ]
            )
        lines += [
            f"On their own training distribution (`pushing-dr`, {max(episodes, 1000)} episodes):",
            "",
            *table(["policy", "success", "mean E", "mean C", "training time", "every seed"], rows),
            "",
        ]
    if "pushing-event-dr" in results:
        robot_2 = next(c for c in CASES if c.name == "robot 2 fails")
        log("topology of pushing-event-dr with robot 2 failing")
        for path in plots.plot_topology(
            policies_dir / "pushing-event-dr",
            img / "pushing-event-dr-robot2-topology.png",
            seed=EVAL_SEED_BASE,
            every_s=2.5,
            task_config=case_config(robot_2),
        ):
            lines += [
                (
                    "Fig. 8 with robot 2 failing (`pushing-event-dr`, first evaluation seed): "
                    "who requests what from whom, before and after the failure."
                ),
                "",
                f"![{path.stem}]({rel(path, base)})",
                "",
            ]
    return lines


def seed_summary(
    entry: tuple[str, list[dict[str, float]]] | None, key: str = "success_rate"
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


def reproduce_line(policies: Path) -> list[str]:
    """The wall time of the last ``scripts/reproduce.py`` run, if it recorded one."""
    path = policies / "reproduce.json"
    if not path.exists():
        return []
    record = json.loads(path.read_text())
    names = ", ".join(f"`{n}`" for n in record.get("policies", []))
    seeds = " ".join(str(s) for s in record.get("seeds", []))
    walls = sorted(record.get("runs", {}).values())
    per_run = (
        f"; each training {walls[0] / 60:.1f}-{walls[-1] / 60:.1f} min of its trainer's clock "
        f"(median {walls[len(walls) // 2] / 60:.1f})"
        if walls
        else ""
    )
    if record.get("train_wall_s") is None:
        how = (
            f"{record['trials']} trainings ({names}; seeds {seeds}) by `python scripts/reproduce.py` "
            "(Ray Tune, two at a time on this 2-core machine), shipped with `--ship-only`"
        )
    else:
        how = (
            f"{record['trials']} trainings ({names}; seeds {seeds}) by `python scripts/reproduce.py` "
            f"(Ray Tune, two at a time on this 2-core machine) in "
            f"{record['train_wall_s'] / 60:.1f} min"
        )
    others = sorted(
        d.name
        for d in policies.iterdir()
        if (d / "policy.json").exists() and d.name not in record.get("policies", [])
    )
    rest = (
        f" The other policies ({', '.join(f'`{n}`' for n in others)}) were trained by their "
        "recipes with `python -m et_core.train --recipe <name> --seed <s>` (two at a time) and "
        "shipped with `scripts/ship_policy.py`."
        if others
        else ""
    )
    return [
        (
            f"Reproduced: {how}{per_run}; shipping (1000-episode evaluation of every seed) "
            f"{record.get('ship_wall_s', 0) / 60:.1f} min.{rest}"
        ),
        "",
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="evaluation episodes")
    parser.add_argument(
        "--seed-episodes",
        type=int,
        default=200,
        help="episodes per run when the per-seed spread is evaluated from runs/ (0: skip)",
    )
    parser.add_argument("--trajectory-episodes", type=int, default=10)
    parser.add_argument("--policies", type=Path, default=ROOT / "policies")
    parser.add_argument("--runs", type=Path, default=ROOT / "runs")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    parser.add_argument("--img", type=Path, default=None, help="default: <out dir>/img")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--robustness-episodes",
        type=int,
        default=300,
        help="episodes per robustness case and policy (0: skip the section)",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    out: Path = args.out
    img: Path = args.img or out.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    episodes = args.episodes

    def log(message: str) -> None:
        print(f"[make_results] {message}", file=sys.stderr, flush=True)

    configs = {task: load_task_config(task) for task in ("transport", "pushing")}
    shipped, missing = find_shipped(args.policies)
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
    usable = {n: s for n, s in by_name.items() if s.result is not None}

    log("evaluating the scripted heuristics")
    heuristics: dict[str, EvalResult] = {}
    for task, config in configs.items():
        heuristics[task] = evaluate(
            heuristic_for(make_env(config, 1, "none")), config, "none", episodes
        )
    no_failure = load_task_config("pushing", {"failure.enabled": False})
    heuristics["pushing-no-failure"] = evaluate(
        heuristic_for(make_env(no_failure, 1, "none")), no_failure, "none", episodes
    )

    # Per-seed spread: seeds.json if shipped, else every runs/<name>-s<seed>/policy/.
    spread: dict[str, tuple[str, list[dict[str, float]]]] = {}
    spread_notes: list[str] = []
    for name in NAMES:
        rows, problem = read_seeds_json(args.policies / name / "seeds.json")
        if problem:
            spread_notes.append(problem)
        if rows is not None:
            spread[name] = (f"`{rel(args.policies / name / 'seeds.json', ROOT)}`", rows)
            continue
        policy_runs = [d for d in run_dirs(args.runs, name) if (d / "policy").is_dir()]
        if len(policy_runs) < 2 or args.seed_episodes <= 0:
            continue
        rows = []
        for run in policy_runs:
            log(f"evaluating {run}/policy ({args.seed_episodes} episodes)")
            try:
                result = evaluate_dir(
                    run / "policy", configs[name.split("-")[0]], args.seed_episodes
                )
            except PolicyError as error:
                spread_notes.append(f"{run}/policy: {error}")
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
            spread[name] = (f"runs/{name}-s*/policy, {args.seed_episodes} episodes each", rows)

    # Figures.
    figures: dict[str, list[Path]] = {}
    curve_sources: dict[str, tuple[list[Path], str]] = {}
    for task in ("transport", "pushing"):
        groups = {}
        for name in NAMES:
            if not name.startswith(task + "-"):
                continue
            logs, source = curve_logs(args.runs, args.policies, name)
            if logs:
                groups[name.split("-", 1)[1]] = logs
                curve_sources[name] = (logs, source)
        if groups:
            log(f"learning curves of {task}")
            title = {"transport": "Transport", "pushing": "Pushing with actuator failure"}[task]
            figures[f"{task}-curves"] = plots.plot_learning_curves(
                groups, img / f"{task}-curves", title=title
            )
        order = ("high", "event") if task == "transport" else PUSHING_MODES
        names = [f"{task}-{m}" for m in order if f"{task}-{m}" in usable]
        if names:
            log(f"trajectories of {task}")
            figures[f"{task}-trajectories"] = plots.plot_trajectories(
                [usable[n].directory for n in names],
                img / f"{task}-trajectories.png",
                labels=names,
                episodes=args.trajectory_episodes,
                task_config=configs[task],
                title=f"Payload trajectories at the end of training ({task}, seeds "
                f"{EVAL_SEED_BASE} + 0..{args.trajectory_episodes - 1})",
            )
    for name, every in (("pushing-event", 2.5), ("transport-event", 0.5)):
        if name in usable:
            log(f"topology of {name}")
            figures[f"{name}-topology"] = plots.plot_topology(
                usable[name].directory,
                img / f"{name}-topology.png",
                seed=EVAL_SEED_BASE,
                every_s=every,
                task_config=configs[name.split("-")[0]],
            )

    # ---- write ---------------------------------------------------------------------------
    base = out.parent
    lines = [
        "# Results",
        "",
        "<!-- Generated by scripts/make_results.py; edit that script, not this file. -->",
        "",
        (
            f"Generated by `python scripts/make_results.py --episodes {episodes}` at commit "
            f"{git_commit()}. Every policy is evaluated on {episodes} seeded episodes (seeds "
            f"{EVAL_SEED_BASE} + k, disjoint from training) of the full task configuration "
            "(`et_core/configs/<task>.yaml`) in float64, the precision the ROS graph runs in "
            "(docs/graph.md, parity); success rates carry 95% Wilson intervals. "
            "Paper values are from Shibata et al., section V."
        ),
        "",
    ]
    lines += ["## Policies", ""]
    rows = []
    for name in NAMES:
        item = by_name.get(name)
        if item is None:
            rows.append([f"`{name}`", "missing", "", "", "", ""])
            continue
        meta = item.metadata
        status = "ok" if item.result else f"not used: {item.error}"
        overrides = (meta.get("train_config") or {}).get("task_overrides")
        if item.result and overrides:
            status += f" (trained with task overrides {json.dumps(overrides)})"
        wall = meta.get("wall_time_s")
        rows.append(
            [
                f"`{rel(item.directory, ROOT)}`",
                status,
                str(meta.get("seed", "")),
                f"{meta['episodes']:,}" if isinstance(meta.get("episodes"), int) else "",
                f"{wall / 60:.1f} min" if isinstance(wall, (int, float)) else "",
                str(meta.get("commit", "")),
            ]
        )
    lines += table(["policy", "status", "seed", "episodes", "training time", "commit"], rows)
    lines += [
        "",
        (
            "Training time is the trainer's own wall time on this 2-core CPU machine (one core "
            "per training, two side by side); the recipes behind each policy are in "
            "`et_core/recipes.py` (the commands are at the end of this page). Shipped weights "
            "are the trainer's best on its validation seeds (1.5e9 + k; `policy-best/`), except "
            "transport, where every seed ships its final weights. The evaluations below use yet "
            "other seeds."
        ),
    ]
    lines += ["", *reproduce_line(args.policies)]
    if missing:
        lines += [
            "Missing (skipped, no `policy.json` + `actor.pt`): "
            + ", ".join(f"`{m}`" for m in missing)
            + ".",
            "",
        ]

    # Table III.
    pushing = configs["pushing"]
    lines += [
        "## Pushing with actuator failure: success rate (Table III)",
        "",
        (
            f"Success: final payload position within {pushing.success_radius_m:g} m of the goal; "
            f"robot {pushing.failure.robot + 1} fails at t = {pushing.failure.time_s:g} s."
        ),
        "",
    ]
    header = ["", *[m for m in PUSHING_MODES]]
    ours = ["ours"] + [
        fmt_rate(usable[f"pushing-{m}"].result) if f"pushing-{m}" in usable else "n/a"
        for m in PUSHING_MODES
    ]
    paper = ["paper"] + [f"{PAPER_SUCCESS[m]:.2f}" for m in PUSHING_MODES]
    mean_e = ["ours, mean E"] + [
        f"{usable[f'pushing-{m}'].result.mean_performance:.1f}" if f"pushing-{m}" in usable else ""
        for m in PUSHING_MODES
    ]
    seed_stats = {m: seed_summary(spread.get(f"pushing-{m}")) for m in PUSHING_MODES}
    median = ["ours, median of seeds"] + [
        f"{seed_stats[m][0]:.3f}" if seed_stats[m] else "" for m in PUSHING_MODES
    ]
    worst = ["ours, worst seed"] + [
        f"{seed_stats[m][1]:.3f}" if seed_stats[m] else "" for m in PUSHING_MODES
    ]
    lines += table(header, [paper, ours, median, worst, mean_e])
    lines += [
        "",
        (
            '"ours" is the shipped seed (the best of its seeds on the validation seeds), on '
            "the evaluation seeds with its 95% Wilson interval; median and worst are over every "
            "training seed of the mode (`seeds.json`, the same evaluation episodes; all seeds "
            'are listed under "Spread over training seeds").'
        ),
        "",
    ]
    h, hn = heuristics["pushing"], heuristics["pushing-no-failure"]
    lines += [
        (
            f"Scripted heuristic (privileged state, no communication, not adapting to the failure): "
            f"success {fmt_rate(h)}, mean E {h.mean_performance:.1f}; without the failure "
            f"(`failure.enabled: false`): success {fmt_rate(hn)}, mean E {hn.mean_performance:.1f}."
        ),
        "",
    ]

    # Table IV.
    lines += ["## Pushing: communication cost (Table IV)", ""]
    cost_modes = ("high", "low", "event", "none")
    lines += table(
        ["", *cost_modes],
        [
            ["paper"]
            + [fmt_sci(PAPER_COMM_COST[m]) if m in PAPER_COMM_COST else "" for m in cost_modes],
            ["ours, mean C"]
            + [
                fmt_cost(usable[f"pushing-{m}"].result.mean_comm_cost)
                if f"pushing-{m}" in usable
                else "n/a"
                for m in cost_modes
            ],
            ["ours, median C of seeds"]
            + [
                fmt_cost(seed_summary(spread.get(f"pushing-{m}"), "mean_comm_cost")[0])
                if spread.get(f"pushing-{m}")
                else ""
                for m in cost_modes
            ],
            ["schedule (from the config)"]
            + [
                "learned" if comm_mode(m).learned else str(schedule_cost(pushing, m))
                for m in cost_modes
            ],
        ],
    )
    lines += [
        (
            "C (eq. 10) counts every received field per episode, own fields (j = i) included. The "
            "schedule row is what the fixed schedules must give by construction "
            f"(T = {pushing.timing.episode_steps} steps, N = {pushing.num_agents}, "
            f"L = {make_env(pushing, 1, 'none').num_fields})."
        ),
        "",
    ]
    if "pushing-event" in usable:
        lines += cost_by_requester(usable["pushing-event"], pushing)

    # Transport.
    transport = configs["transport"]
    lines += ["## Transport with rigidly attached agents (Figs. 3-5)", ""]
    rows = []
    for mode in ("event", "high"):
        name = f"transport-{mode}"
        if name in usable:
            r = usable[name].result
            rows.append(
                [
                    mode,
                    f"{r.mean_performance:.2f}",
                    fmt_cost(r.mean_comm_cost),
                    fmt_rate(r),
                    f"{r.mean_final_distance_m:.3f}",
                    PAPER_TRANSPORT[mode],
                ]
            )
        else:
            rows.append([mode, "n/a", "n/a", "n/a", "n/a", PAPER_TRANSPORT[mode]])
    h = heuristics["transport"]
    rows.append(
        [
            "heuristic",
            f"{h.mean_performance:.2f}",
            fmt_cost(h.mean_comm_cost),
            fmt_rate(h),
            f"{h.mean_final_distance_m:.3f}",
            "scripted PD controller, privileged state, no communication",
        ]
    )
    lines += table(["mode", "mean E", "mean C", "success", "final distance [m]", "paper"], rows)
    lines += [
        (
            f"Success (ours, the paper reports E only): final distance within "
            f"{transport.success_radius_m:g} m. The high fixed rate gives C = "
            f"{schedule_cost(transport, 'high')} by construction."
        ),
        "",
    ]

    lines += robustness_section(args.policies, img, base, args.robustness_episodes, log)

    # Seed spread.
    lines += ["## Spread over training seeds", ""]
    if spread:
        for name, (source, seed_rows) in spread.items():
            seed_rows = sorted(seed_rows, key=lambda r: r["seed"])
            rates = [float(r["success_rate"]) for r in seed_rows]
            mean = sum(rates) / len(rates)
            std = math.sqrt(sum((x - mean) ** 2 for x in rates) / max(1, len(rates) - 1))
            lines += [f"`{name}` ({source}):", ""]
            lines += table(
                ["seed", "success", "mean E", "mean C"],
                [
                    [
                        str(r["seed"]),
                        f"{float(r['success_rate']):.3f}",
                        f"{float(r['mean_performance']):.2f}",
                        fmt_cost(float(r["mean_comm_cost"])),
                    ]
                    for r in seed_rows
                ],
            )
            lines += [
                (
                    f"Success over {len(rates)} seeds: mean {mean:.3f}, std {std:.3f}, "
                    f"min {min(rates):.3f}, max {max(rates):.3f}."
                ),
                "",
            ]
    else:
        lines += [
            (
                "No policy has several training seeds yet (`policies/<name>/seeds.json` or "
                "`runs/<name>-s<seed>/policy/` for two or more seeds)."
            ),
            "",
        ]
    lines += [f"- {note}" for note in spread_notes] + ([""] if spread_notes else [])

    # Figures.
    lines += ["## Figures", ""]
    captions = {
        "transport-curves": "Transport: learning curves (paper Figs. 3 and 5)",
        "transport-trajectories": "Transport: payload trajectories at the end of training (Fig. 4)",
        "transport-event-topology": "Transport, event-triggered: who receives what (C ≈ 0 expected)",
        "pushing-curves": "Pushing with actuator failure: learning curves (Fig. 7)",
        "pushing-trajectories": "Pushing: payload trajectories of each communication mode",
        "pushing-event-topology": "Pushing, event-triggered: communication topology and states (Fig. 8)",
    }
    if not figures:
        lines += ["No figures: no shipped policy and no run log was found.", ""]
    for key, caption in captions.items():
        if key not in figures:
            continue
        lines += [f"### {caption}", ""]
        if key.endswith("-curves"):
            task = key.split("-")[0]
            sources = [
                f"`{name.split('-', 1)[1]}`: "
                + ", ".join(f"`{rel(p, ROOT)}`" for p in logs)
                + (" (shipped log)" if source == "shipped" else "")
                for name, (logs, source) in curve_sources.items()
                if name.startswith(task + "-")
            ]
            lines += ["Logs: " + "; ".join(sources) + ".", ""]
            budgets = [
                f"`{name.split('-', 1)[1]}` "
                + "/".join(f"{int(plots.read_log(p)['episodes'][-1]):,}" for p in logs)
                for name, (logs, _) in curve_sources.items()
                if name.startswith(task + "-")
            ]
            lines += [
                (
                    "Training budgets (episodes per seed): " + "; ".join(budgets) + ". Modes "
                    "trained with different recipes (`et_core/recipes.py`) have different "
                    "budgets: compare them at equal episodes, not at the end of each curve."
                ),
                "",
            ]
        for path in figures[key]:
            lines += [f"![{path.stem}]({rel(path, base)})", ""]

    # Reproduce.
    lines += [
        "## Reproduce",
        "",
        "```bash",
        "bash scripts/bootstrap.sh && source scripts/env.sh",
        "# train one policy (writes runs/<name>-s<seed>/: log.csv, checkpoint.pt, policy/)",
        "bash scripts/train_policies.sh pushing-event 0",
        "# ship it: the best-validated weights (policy-best/), its log, its evaluation",
        "python scripts/ship_policy.py runs/pushing-event-s0 pushing-event",
        "# evaluate and regenerate this page",
        "python -m et_core.evaluate "
        + " ".join(f"policies/{n}" for n in NAMES)
        + f" --episodes {episodes}",
        f"python scripts/make_results.py --episodes {episodes}",
        "```",
        "",
    ]
    commands = [(item, *train_command(item)) for item in by_name.values() if item.metadata]
    if commands:
        lines += [
            "The explicit training command of each shipped policy, from its `policy.json`:",
            "",
        ]
        for item, command, notes in commands:
            lines += [f"`{item.name}`:", "", "```bash", command, "```", ""]
            lines += [f"- {note}" for note in notes] + ([""] if notes else [])
    lines += [
        "The figures alone:",
        "",
        "```bash",
        (
            "python -m et_core.plots curves --run event=runs/pushing-event-s0 "
            "--run high=runs/pushing-high-s0 --out docs/img/pushing-curves"
        ),
        (
            "python -m et_core.plots trajectories policies/pushing-high policies/pushing-event "
            "--out docs/img/pushing-trajectories.png"
        ),
        (
            "python -m et_core.plots topology policies/pushing-event "
            "--out docs/img/pushing-event-topology.png"
        ),
        "```",
        "",
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    log(f"wrote {out} and {sum(len(v) for v in figures.values())} figures under {img}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
