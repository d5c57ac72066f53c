"""How to reproduce the page: the last ``scripts/reproduce.py`` run, the explicit training
command of each shipped policy (from its ``policy.json``), and the commands that regenerate
the page and its figures."""

from __future__ import annotations

import json
import re
import shlex
from collections.abc import Iterable
from pathlib import Path

from et_core.results.collect import NAMES, Shipped
from et_core.train import maddpg_cli_args

_RUN_CHECKPOINT = re.compile(r"(?:.*/)?(?P<run>[\w.-]+-s\d+)/(?P<file>[\w.-]+\.pt)")


def portable_init_from(path: str) -> str:
    """A warm start's checkpoint as the printed commands write it: a run trained by
    ``reproduce.py`` (``<runs>/<recipe>-s<seed>/checkpoint.pt``, often an absolute path on the
    machine that trained it) becomes ``runs/<recipe>-s<seed>/checkpoint.pt``, where the printed
    command of that source run puts it; any other path is kept as recorded."""
    match = _RUN_CHECKPOINT.fullmatch(path)
    return f"runs/{match['run']}/{match['file']}" if match else path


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
    if train.get("stop_at_comm_cost"):
        args += ["--stop-at-comm-cost", str(train["stop_at_comm_cost"])]
    if train.get("give_up_updates"):
        args += ["--give-up-updates", str(train["give_up_updates"])]
    if train.get("give_up_below"):
        args += ["--give-up-below", str(train["give_up_below"])]
    if train.get("compile_env"):
        args.append("--compile-env")
    if train.get("penalty_warmup_episodes"):
        args += ["--penalty-warmup-episodes", str(train["penalty_warmup_episodes"])]
    if train.get("select_by", "performance") != "performance":
        args += ["--select-by", str(train["select_by"])]
    if train.get("task_overrides"):
        args += ["--task-overrides", json.dumps(train["task_overrides"])]
    if train.get("init_from"):
        init_from = portable_init_from(str(train["init_from"]))
        args += ["--init-from", init_from]
        recorded = (
            "" if init_from == train["init_from"] else f" (trained from `{train['init_from']}`)"
        )
        notes.append(
            f"it starts from `{init_from}`, the final checkpoint of another run{recorded} "
            "(`--init-from`, a warm start): train that run first"
        )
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
        notes.append(
            "`--stop-at-success` ends the run at the first evaluation reaching it"
            + (" with C at most `--stop-at-comm-cost`" if train.get("stop_at_comm_cost") else "")
        )
    if meta.get("gave_up"):
        notes.append(
            "`--give-up-updates` ended this run: no validation success by "
            f"{train['give_up_updates']} updates"
        )
    if meta.get("commit"):
        notes.append(
            f"trained at commit `{meta['commit']}`: check it out to reproduce the run bit for "
            "bit (a later change of the simulator's float32 arithmetic changes the curve)"
        )
    return shlex.join(args), notes


def reproduce_line(policies: Path) -> list[str]:
    """The wall time of the last ``scripts/reproduce.py`` run, if it recorded one."""
    path = policies / "reproduce.json"
    if not path.exists():
        return [
            (
                "Every policy was trained by its recipe (`python -m et_core.train --recipe "
                "<name> --seed <s>`, two at a time) and shipped with `scripts/ship_policy.py`. "
                "`python scripts/reproduce.py` trains, ships and evaluates them all in one "
                "command (Ray Tune); no run of it has shipped the current set, so it has no "
                "wall time here yet."
            )
        ]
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
            f"{record['train_wall_s'] / 60:.1f} min of training"
            + (
                f" (over {record['invocations']} runs of the command: it resumes its trials)"
                if record.get("invocations", 1) > 1
                else ""
            )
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
            f"{record.get('ship_wall_s', 0) / 60:.1f} min.{rest}{reshipped_since(policies, record)}"
        ),
        "",
    ]


def reshipped_since(policies: Path, record: dict) -> str:
    """A sentence naming the reproduction's policies shipped since from runs of another
    directory (a later recipe), or "": the page must not credit the reproduction with them."""
    sources = {}
    root = policies.resolve().parent  # the repository: absolute run paths are shown from it
    for name in record.get("policies", []):
        path = policies / name / "policy.json"
        if path.exists():
            shipped_from = json.loads(path.read_text()).get("shipped_from", "")
            run_dir = Path(shipped_from).parent.parent
            if run_dir.is_absolute() and run_dir.is_relative_to(root):
                run_dir = run_dir.relative_to(root)
            sources[name] = str(run_dir) if shipped_from else ""
    if not sources:
        return ""
    usual = max(set(sources.values()), key=list(sources.values()).count)
    later = {name: source for name, source in sources.items() if source != usual}
    if not later:
        return ""
    listed = ", ".join(f"`{name}` (from `{source}`)" for name, source in sorted(later.items()))
    return (
        f" Shipped since from other runs, so not timed above: {listed}; their seeds' minutes "
        "are in the seed tables below."
    )


def reproduce(shipped: Iterable[Shipped], episodes: int) -> list[str]:
    """The Reproduce section: bootstrap, train, ship, evaluate, regenerate; then every shipped
    policy's training command and the figure commands."""
    lines = [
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
    commands = [(item, *train_command(item)) for item in shipped if item.metadata]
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
    return lines
