"""Figures of the paper's section V from training logs and policy files (PNG, matplotlib Agg).

    python -m et_core.plots curves --run event=runs/pushing-event-s0,runs/pushing-event-s1 \
        --run high=runs/pushing-high-s0 --out docs/img/pushing --title "Cooperative pushing"
    python -m et_core.plots trajectories policies/transport-high policies/transport-event \
        --out docs/img/transport-trajectories.png
    python -m et_core.plots topology policies/pushing-event --out docs/img/pushing-topology.png

``curves`` draws E and C (and the success rate, when logged) against episodes for several
groups of runs (Figs. 3, 5, 7): the mean over a group's seeds with a min-max band, of the
smoothed training curve (exploration noise on) and of the periodic deterministic evaluations.
``trajectories`` draws the payload paths of seeded evaluation episodes, one panel per policy
(Fig. 4). ``topology`` draws who received which field from whom over one episode, every 2.5 s,
with the payload's distance to the goal and the robots' inputs (Fig. 8).

Nothing here touches pyplot's global state: every figure is a ``matplotlib.figure.Figure``
rendered by the Agg canvas, so the functions are safe to call from tests and scripts.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import textwrap
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from et_core.config import TaskConfig, config_from_dict, load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import METADATA_FILE, PolicyError, load_policy
from et_core.rollout import Policy, run_episodes
from et_core.tasks import heuristic_for, make_env
from et_core.tasks.base import TaskEnv
from et_core.tasks.pushing.env import PushingEnv

DPI = 120
MODE_COLORS = {
    "event": "tab:red",
    "high": "tab:blue",
    "low": "tab:orange",
    "none": "tab:gray",
    "heuristic": "tab:green",
}
"""Colour of each communication mode, the same in every figure (other labels cycle)."""
_CYCLE = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "black")
FIELD_SYMBOLS = {
    "position": r"$x$",
    "velocity": r"$v$",
    "yaw": r"$\theta$",
    "angular_velocity": r"$\omega$",
    "u_v": r"$u_v$",
    "u_omega": r"$u_\omega$",
    "force": r"$f$",
}
"""Short axis labels of the communicated fields (the paper's symbols)."""
METRICS = {
    "performance": "E (eq. 9)",
    "comm_cost": "C (eq. 10): received fields per episode",
    "success": "success rate",
}


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _label_color(label: str, index: int) -> str:
    for mode, color in MODE_COLORS.items():
        if label == mode or label.endswith(f"-{mode}") or label.startswith(f"{mode} "):
            return color
    return _CYCLE[index % len(_CYCLE)]


# ---- learning curves (Figs. 3, 5, 7) -------------------------------------------------------
def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a run's ``log.csv`` (a run directory or the file) as float arrays, NaN where
    empty. A resumed run appends to the log from its checkpoint's episode count, which may
    repeat episodes already logged; the later rows replace the earlier ones."""
    path = Path(path)
    if path.is_dir():
        path = path / "log.csv"
    with path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    if not rows:
        raise ValueError(f"{path}: no rows")
    kept: list[dict[str, str]] = []
    for row in rows:
        episodes = float(row["episodes"])
        while kept and float(kept[-1]["episodes"]) >= episodes:
            kept.pop()
        kept.append(row)

    def number(text: str | None) -> float:
        try:
            return float(text) if text not in (None, "") else math.nan
        except ValueError:
            return math.nan

    return {key: np.array([number(r.get(key)) for r in kept]) for key in rows[0]}


def _smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over ``window`` rows, ignoring NaNs; shorter at the ends."""
    if window <= 1 or len(y) < 2:
        return y.copy()
    valid = np.isfinite(y)
    kernel = np.ones(window)
    total = np.convolve(np.where(valid, y, 0.0), kernel, mode="same")
    count = np.convolve(valid.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def _band(
    curves: list[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean, min and max over runs on their x values where every run has data (each run
    interpolated inside its own range). A run that ended early (``--stop-at-success``) would
    otherwise leave the mean to the slower seeds alone; past the common range the caller
    draws the longer runs one by one (``_beyond``)."""
    start = max(float(x[0]) for x, _ in curves)
    end = min(float(x[-1]) for x, _ in curves)
    grid = np.unique(np.concatenate([x for x, _ in curves]))
    grid = grid[(grid >= start) & (grid <= end)]
    stack = np.full((len(curves), len(grid)), np.nan)
    for row, (x, y) in enumerate(curves):
        inside = (grid >= x[0]) & (grid <= x[-1])
        stack[row, inside] = np.interp(grid[inside], x, y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns cannot occur
        return grid, np.nanmean(stack, 0), np.nanmin(stack, 0), np.nanmax(stack, 0)


def _beyond(curves: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The parts of the runs past the range every run covers (from its end on)."""
    end = min(float(x[-1]) for x, _ in curves)
    return [(x[x >= end], y[x >= end]) for x, y in curves if float(x[-1]) > end]


def plot_learning_curves(
    runs: Mapping[str, Sequence[str | Path]],
    out_prefix: str | Path,
    title: str | None = None,
    smooth_episodes: float | None = None,
    comm_scale: str = "symlog",
    metrics: Sequence[str] = ("performance", "comm_cost", "success"),
) -> list[Path]:
    """One PNG per metric, ``<out_prefix>-<metric>.png``: for each label (e.g. ``event``), the
    mean over its runs (seeds) with a min-max band of the smoothed training curve, and of the
    periodic evaluations (dashed), over the episodes every run covers; runs that go on past the
    shortest one (which stopped at its success target) are drawn on from there one by one. ``smooth_episodes``: width of the moving average in
    episodes (default 2% of the longest run). ``comm_scale``: ``symlog`` (linear below 1, so C
    = 0 shows), ``log`` or ``linear``. The success plot is skipped when nothing logged it.
    Returns the written paths."""
    if not runs:
        raise ValueError("no runs given")
    for metric in metrics:
        if metric not in METRICS:
            raise ValueError(f"unknown metric {metric!r} (known: {', '.join(METRICS)})")
    logs = {label: [read_log(p) for p in paths] for label, paths in runs.items() if paths}
    if not logs:
        raise ValueError("every run group is empty")
    longest = max(log["episodes"][-1] for group in logs.values() for log in group)
    if smooth_episodes is None:
        smooth_episodes = 0.02 * longest
    prefix = Path(out_prefix)
    written = []
    for metric in metrics:
        has_train = any(
            np.isfinite(log.get(f"train_{metric}", np.array([np.nan]))).any()
            for group in logs.values()
            for log in group
        )
        has_eval = any(
            np.isfinite(log.get(f"eval_{metric}", np.array([np.nan]))).any()
            for group in logs.values()
            for log in group
        )
        if not (has_train or has_eval):
            continue
        fig = Figure(figsize=(7.5, 4.5), layout="constrained")
        ax = fig.add_subplot()
        for index, (label, group) in enumerate(logs.items()):
            color = _label_color(label, index)
            seeds = len(group)
            train, evals = [], []
            for log in group:
                x = log["episodes"]
                if f"train_{metric}" in log:
                    step = float(np.median(np.diff(x))) if len(x) > 1 else 1.0
                    window = max(1, round(smooth_episodes / max(step, 1e-9)))
                    y = _smooth(log[f"train_{metric}"], window)
                    ok = np.isfinite(y)
                    if ok.any():
                        train.append((x[ok], y[ok]))
                if f"eval_{metric}" in log:
                    y = log[f"eval_{metric}"]
                    ok = np.isfinite(y)
                    if ok.any():
                        evals.append((x[ok], y[ok]))
            runs_text = f"{seeds} run{'s' if seeds > 1 else ''}"
            if train:
                grid, mean, low, high = _band(train)
                ax.plot(grid, mean, color=color, lw=1.6, label=f"{label}: train ({runs_text})")
                if seeds > 1:
                    ax.fill_between(grid, low, high, color=color, alpha=0.2, lw=0)
                for number, (x, y) in enumerate(_beyond(train)):
                    more = {"label": f"{label}: a seed still training"} if number == 0 else {}
                    ax.plot(x, y, color=color, lw=0.8, alpha=0.7, **more)
            if evals:
                grid, mean, low, high = _band(evals)
                ax.plot(
                    grid,
                    mean,
                    color=color,
                    lw=1.2,
                    ls="--",
                    marker="o",
                    ms=3,
                    label=f"{label}: evaluation",
                )
                if seeds > 1:
                    ax.fill_between(grid, low, high, color=color, alpha=0.12, lw=0)
                for x, y in _beyond(evals):
                    ax.plot(x, y, color=color, lw=0.6, ls="--", marker="o", ms=2, alpha=0.7)
        ax.set_xlabel("training episodes")
        ax.set_ylabel(METRICS[metric])
        if metric == "comm_cost":
            if comm_scale == "symlog":
                ax.set_yscale("symlog", linthresh=1.0)
                ax.set_ylim(bottom=0)
            elif comm_scale == "log":
                ax.set_yscale("log")
            elif comm_scale != "linear":
                raise ValueError(f"comm_scale must be symlog, log or linear, got {comm_scale!r}")
        if metric == "success":
            ax.set_ylim(-0.03, 1.03)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        name = {"performance": "transport performance E", "comm_cost": "communication cost C"}
        heading = name.get(metric, METRICS[metric])
        ax.set_title(f"{title}: {heading}" if title else heading.capitalize())
        fig.supxlabel(
            f"train: with exploration noise, moving average over {smooth_episodes:.0f} episodes;"
            " evaluation: deterministic policy on seeded episodes\n"
            "lines: mean over seeds, shaded bands: min-max over seeds, where every seed ran;"
            " thin lines: the seeds still training after the shortest run ended",
            fontsize=7,
            color="0.35",
        )
        written.append(_save(fig, f"{prefix}-{metric}.png"))
    return written


# ---- policies and their episodes -------------------------------------------------------------
def policy_task_config(policy_dir: str | Path) -> TaskConfig:
    """The task config a policy was trained on: the ``task_config`` recorded in policy.json,
    else its task's YAML with the recorded ``task_overrides``."""
    meta_path = Path(policy_dir) / METADATA_FILE
    try:
        metadata = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise PolicyError(f"{meta_path}: cannot read ({error})") from None
    if not isinstance(metadata, dict) or "task" not in metadata:
        raise PolicyError(f"{meta_path}: not a policy description (no 'task')")
    if isinstance(metadata.get("task_config"), dict):
        return config_from_dict(metadata["task_config"])
    overrides = (metadata.get("train_config") or {}).get("task_overrides") or {}
    return load_task_config(metadata["task"], overrides)


def resolve_policy(
    spec: str | Path, task_config: TaskConfig | None = None
) -> tuple[Policy, TaskConfig, str, str]:
    """``(policy, config, comm_mode, label)`` of a policy directory, or of
    ``heuristic:<task>`` (the scripted controller, comm mode ``none``). Without
    ``task_config`` a directory is run on the config it was trained on."""
    text = str(spec)
    if text.startswith("heuristic:"):
        config = task_config or load_task_config(text.split(":", 1)[1])
        return heuristic_for(make_env(config, 1, "none")), config, "none", "heuristic"
    config = task_config or policy_task_config(spec)
    policy = load_policy(spec, config)
    path = Path(spec).resolve()
    label = path.parent.name if path.name == "policy" else path.name  # runs/<name>/policy
    return policy, config, policy.comm_mode, label


def plot_trajectories(
    policies: Sequence[str | Path],
    out_path: str | Path,
    labels: Sequence[str] | None = None,
    episodes: int = 10,
    seed_base: int = EVAL_SEED_BASE,
    task_config: TaskConfig | None = None,
    title: str | None = None,
) -> list[Path]:
    """Payload paths of ``episodes`` seeded episodes (seeds ``seed_base + k``, the first
    evaluation episodes) under each policy, one panel per policy, with start, end and goal
    markers and the success radius (Fig. 4). ``policies``: directories or
    ``heuristic:<task>``. ``task_config`` (optional) replaces every policy's recorded config.
    Returns ``[out_path]``."""
    if not policies:
        raise ValueError("no policies given")
    if labels is not None and len(labels) != len(policies):
        raise ValueError(f"{len(labels)} labels for {len(policies)} policies")
    seeds = list(range(seed_base, seed_base + episodes))
    panels = []
    for index, spec in enumerate(policies):
        policy, config, mode, label = resolve_policy(spec, task_config)
        env = make_env(config, episodes, comm_mode=mode)
        batch = run_episodes(env, policy, seeds, record=True)
        panels.append(
            {
                "label": labels[index] if labels else label,
                "mode": mode,
                "path": batch.payload_path.double().numpy(),
                "goal": env.goal().double().numpy(),
                "success": batch.success.numpy(),
                "E": batch.performance.double().mean().item(),
                "C": batch.comm_cost.double().mean().item(),
                "radius": config.success_radius_m,
                "side": config.payload.side_m,
            }
        )
    count = len(panels)
    columns = min(count, 3)
    rows = math.ceil(count / columns)
    fig = Figure(figsize=(max(6.0, 4.0 * columns), 4.0 * rows + 0.8), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    colors = [f"C{k % 10}" for k in range(episodes)]
    # Common limits around the starts and goals, so panels compare at a glance; a panel
    # whose payload leaves that box gets its own, larger limits.
    margin = max(p["radius"] for p in panels) + 0.5 * max(p["side"] for p in panels)
    anchors = np.concatenate([np.concatenate([p["path"][:, 0], p["goal"]]) for p in panels])
    box_lo, box_hi = anchors.min(0) - margin, anchors.max(0) + margin
    for ax, panel in zip(axes, panels):
        points = panel["path"].reshape(-1, 2)
        lo = np.minimum(box_lo, points.min(0) - margin)
        hi = np.maximum(box_hi, points.max(0) + margin)
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2  # square limits: equal aspect
        for k in range(episodes):
            path, goal = panel["path"][k], panel["goal"][k]
            ax.plot(path[:, 0], path[:, 1], color=colors[k], lw=1.3, alpha=0.9)
            ax.plot(*path[0], "o", color=colors[k], ms=5, mec="black", mew=0.5)
            ax.plot(*path[-1], "s", color=colors[k], ms=4, mec="black", mew=0.5)
            ax.plot(*goal, "*", color=colors[k], ms=11, mec="black", mew=0.5)
            ax.add_patch(Circle(goal, panel["radius"], fill=False, ls=":", lw=0.8, color=colors[k]))
        wins = int(panel["success"].sum())
        ax.set_title(
            f"{panel['label']}\nsuccess {wins}/{episodes}, mean E {panel['E']:.1f}, "
            f"mean C {panel['C']:.0f}",
            fontsize=10,
        )
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        if ((hi - lo) > 1.25 * (box_hi - box_lo)).any():
            ax.text(
                0.02,
                0.98,
                "zoomed out",
                transform=ax.transAxes,
                va="top",
                fontsize=8,
                color="0.4",
            )
    for ax in axes[count:]:
        ax.set_visible(False)
    for ax in axes[:count]:
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    handles = [
        axes[0].plot([], [], "o", color="0.6", mec="black", mew=0.5, label="start")[0],
        axes[0].plot([], [], "s", color="0.6", mec="black", mew=0.5, label="end")[0],
        axes[0].plot([], [], "*", color="0.6", mec="black", mew=0.5, ms=11, label="goal")[0],
        axes[0].plot([], [], ":", color="0.4", label="success radius")[0],
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=9)
    heading = title or f"Payload trajectories, seeds {seed_base} + 0..{episodes - 1}"
    fig.suptitle(textwrap.fill(heading, width=int(18 * max(6.0, 4.0 * columns))), fontsize=11)
    return [_save(fig, out_path)]


def _record_episode(
    policy: Policy, config: TaskConfig, comm_mode: str, seed: int
) -> tuple[TaskEnv, Any, np.ndarray, np.ndarray]:
    """One recorded episode: the env (at its end), the batch, and per step the commanded
    and applied inputs ``(T, N, 2)`` in SI units."""
    env = make_env(config, 1, comm_mode=comm_mode)
    commanded, applied = [], []

    def recording(obs: torch.Tensor, e: TaskEnv) -> torch.Tensor:
        actions = policy(obs, e)
        u = e.clamp_control(actions[..., : e.control_dim].to(e.dtype))
        commanded.append(u[0].double().numpy())
        # Called before e.step: applied_input sees the step about to be taken.
        applied.append(e.applied_input(u)[0].double().numpy())
        return actions

    batch = run_episodes(env, recording, [seed], record=True)
    return env, batch, np.stack(commanded), np.stack(applied)


def plot_topology(
    policy_dir: str | Path,
    out_path: str | Path,
    seed: int = EVAL_SEED_BASE,
    every_s: float = 2.5,
    mode: str = "window",
    task_config: TaskConfig | None = None,
    title: str | None = None,
) -> list[Path]:
    """Who received which field from whom during one seeded episode (Fig. 8).

    One small heatmap per receiving agent i (rows) and time t = 0, every_s, 2 every_s, ...
    (columns): source agent j (its rows) by field l (its columns). ``mode="window"`` colours a
    cell by the fraction of the control steps in [t, t + every_s) at which i received field l
    of j; ``mode="snapshot"`` shows only the step at t (the paper's cross sections). Below: the
    payload's distance to the goal, each robot's applied input (u_v for pushing, |f| for
    transport) and the fields received per step. The actuator failure is marked in red.
    Returns ``[out_path]``."""
    if mode not in ("window", "snapshot"):
        raise ValueError(f"mode must be window or snapshot, got {mode!r}")
    policy, config, comm_mode, label = resolve_policy(policy_dir, task_config)
    env, batch, commanded, applied = _record_episode(policy, config, comm_mode, seed)
    names = env.field_layout.names
    n, num_fields = env.num_agents, env.num_fields
    dt = config.timing.control_period_s
    steps = config.timing.episode_steps
    every = max(1, round(every_s / dt))
    masks = torch.stack([m[0] for m in batch.masks]).numpy()  # (T, N, N, L): [k, i, j, l]
    starts = list(range(0, steps, every))
    failure_s = None
    failed_robot = None
    if isinstance(env, PushingEnv) and env.failure_step is not None:
        failure_s = env.failure_step * dt
        failed_robot = config.failure.robot

    columns = len(starts)
    cell_w, cell_h = 0.13, 0.16
    panel_w = max(0.75, num_fields * cell_w + 0.12)
    panel_h = n * cell_h + 0.1
    fig_w = max(10.0, columns * panel_w + 1.6)
    grid_h = n * panel_h + 0.9
    state_h = 2.3
    fig = Figure(figsize=(fig_w, grid_h + state_h + 0.7), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[grid_h, state_h])
    axes = top.subplots(n, columns, squeeze=False, sharex=True, sharey=True)
    if mode == "window":
        cmap = "Blues"
    else:
        cmap = ListedColormap(["#f4f4f4", "#1f5fa8"])
    image = None
    for col, k in enumerate(starts):
        window = masks[k : k + every] if mode == "window" else masks[k : k + 1]
        values = window.astype(float).mean(axis=0)  # (N, N, L)
        fails_here = failure_s is not None and k * dt <= failure_s < (k + every) * dt
        for i in range(n):
            ax = axes[i, col]
            image = ax.imshow(
                values[i], cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto", interpolation="nearest"
            )
            ax.set_xticks(range(num_fields))
            ax.set_yticks(range(n))
            ax.set_yticklabels([str(j + 1) for j in range(n)], fontsize=7)
            ax.set_xticklabels([FIELD_SYMBOLS.get(f, f) for f in names], fontsize=7)
            ax.add_patch(
                Rectangle((-0.5, i - 0.5), num_fields, 1, fill=False, ec="0.45", ls=":", lw=0.8)
            )
            ax.tick_params(length=0, pad=1.5)
            ax.set_xticks(np.arange(-0.5, num_fields), minor=True)
            ax.set_yticks(np.arange(-0.5, n), minor=True)
            ax.grid(which="minor", color="white", lw=0.6)
            ax.tick_params(which="minor", length=0)
            edge = "red" if fails_here else "0.6"
            for spine in ax.spines.values():
                spine.set_edgecolor(edge)
                spine.set_linewidth(1.6 if fails_here else 0.6)
            if col == 0:
                ax.set_ylabel(f"agent {i + 1}\nfrom j", fontsize=8)
        axes[0, col].set_title(f"{k * dt:g} s", fontsize=8, color="red" if fails_here else "black")
    if image is not None:
        colorbar = top.colorbar(image, ax=axes, shrink=0.8, pad=0.01, aspect=25)
        colorbar.set_label(
            "fraction of steps received" if mode == "window" else "received", fontsize=8
        )
        colorbar.ax.tick_params(labelsize=7)
        if mode == "snapshot":
            colorbar.set_ticks([0.25, 0.75], labels=["no", "yes"])
    what = (
        f"fraction of the {every} steps in [t, t + {every * dt:g} s)"
        if mode == "window"
        else "the step at t"
    )
    failure_text = (
        f"; robot {failed_robot + 1} fails at t = {failure_s:g} s (red)"
        if failure_s is not None
        else ""
    )
    success = bool(batch.success[0])
    top.suptitle(
        (title or f"{label}: communication topology")
        + f" (seed {seed}, C = {int(batch.comm_cost[0])}, "
        + ("success" if success else "no success")
        + ")\n"
        + f"cell (j, l) of agent i's panel: i received field l of agent j, {what}; "
        + "dotted: own fields (j = i, counted in C)"
        + failure_text,
        fontsize=9,
    )

    # State panel.
    time_path = np.arange(steps + 1) * dt
    time_steps = np.arange(steps) * dt
    goal = env.goal()[0].double().numpy()
    distance = np.linalg.norm(batch.payload_path[0].double().numpy() - goal, axis=-1)
    ax_d, ax_u, ax_c = bottom.subplots(1, 3)
    ax_d.plot(time_path, distance, color="black", lw=1.4)
    ax_d.axhline(config.success_radius_m, color="0.5", ls=":", lw=1, label="success radius")
    ax_d.set_ylabel("payload distance to goal [m]", fontsize=8)
    ax_d.set_ylim(bottom=0)
    ax_d.legend(fontsize=7, loc="upper right")
    if isinstance(env, PushingEnv):
        inputs, input_label = applied[..., 0], "applied u_v [m/s]"
    else:
        inputs, input_label = np.linalg.norm(applied, axis=-1), "applied |f| [N]"
    for j in range(n):
        ax_u.step(time_steps, inputs[:, j], where="post", lw=1.2, label=f"agent {j + 1}")
    if failed_robot is not None:
        ax_u.step(
            time_steps,
            commanded[:, failed_robot, 0],
            where="post",
            lw=0.8,
            ls="--",
            color="0.4",
            label=f"agent {failed_robot + 1} commanded",
        )
    ax_u.set_ylabel(input_label, fontsize=8)
    ax_u.legend(fontsize=7, ncols=2)
    per_step = masks.reshape(steps, -1).sum(axis=1)
    ax_c.bar(time_steps, per_step, width=dt, align="edge", color="tab:blue", lw=0)
    ax_c.set_ylabel("fields received per step", fontsize=8)
    ax_c.set_ylim(0, max(1, int(per_step.max())) * 1.05)
    for ax in (ax_d, ax_u, ax_c):
        ax.set_xlabel("t [s]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlim(0, steps * dt)
        for k in starts:
            ax.axvline(k * dt, color="0.85", lw=0.6, zorder=0)
        if failure_s is not None:
            ax.axvline(failure_s, color="red", ls="--", lw=1.2)
        ax.grid(True, axis="y", alpha=0.3)
    return [_save(fig, out_path)]


# ---- command line ---------------------------------------------------------------------------
def _parse_runs(values: Sequence[str]) -> dict[str, list[str]]:
    runs: dict[str, list[str]] = {}
    for value in values:
        label, sep, paths = value.partition("=")
        if not sep or not label or not paths:
            raise argparse.ArgumentTypeError(f"--run wants LABEL=DIR[,DIR...], got {value!r}")
        runs.setdefault(label, []).extend(p for p in paths.split(",") if p)
    return runs


def _override_config(policy: str, overrides: str) -> TaskConfig | None:
    if not overrides:
        return None
    if policy.startswith("heuristic:"):
        task = policy.split(":", 1)[1]
    else:
        task = json.loads((Path(policy) / METADATA_FILE).read_text())["task"]
    return load_task_config(task, json.loads(overrides))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    sub = parser.add_subparsers(dest="command", required=True)

    curves = sub.add_parser("curves", help="learning curves of E and C (Figs. 3, 5, 7)")
    curves.add_argument("--run", action="append", required=True, metavar="LABEL=DIR[,DIR...]")
    curves.add_argument("--out", required=True, help="prefix: writes PREFIX-<metric>.png")
    curves.add_argument("--title", default=None)
    curves.add_argument("--smooth", type=float, default=None, help="moving average [episodes]")
    curves.add_argument("--comm-scale", default="symlog", choices=("symlog", "log", "linear"))

    overrides_help = "JSON task overrides replacing the recorded config, e.g. "
    overrides_help += "'{\"timing.episode_steps\": 30}'"
    traj = sub.add_parser("trajectories", help="payload trajectories (Fig. 4)")
    traj.add_argument("policies", nargs="+", help="policy directories or heuristic:<task>")
    traj.add_argument("--out", required=True)
    traj.add_argument("--labels", default=None, help="comma-separated panel titles")
    traj.add_argument("--episodes", type=int, default=10)
    traj.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    traj.add_argument("--task-overrides", default="", help=overrides_help)
    traj.add_argument("--title", default=None)

    topo = sub.add_parser("topology", help="communication topology of one episode (Fig. 8)")
    topo.add_argument("policy", help="an event-mode policy directory")
    topo.add_argument("--out", required=True)
    topo.add_argument("--seed", type=int, default=EVAL_SEED_BASE)
    topo.add_argument("--every-s", type=float, default=2.5)
    topo.add_argument("--mode", default="window", choices=("window", "snapshot"))
    topo.add_argument("--task-overrides", default="", help=overrides_help)
    topo.add_argument("--title", default=None)

    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    if args.command == "curves":
        paths = plot_learning_curves(
            _parse_runs(args.run),
            args.out,
            title=args.title,
            smooth_episodes=args.smooth,
            comm_scale=args.comm_scale,
        )
    elif args.command == "trajectories":
        config = _override_config(args.policies[0], args.task_overrides)
        paths = plot_trajectories(
            args.policies,
            args.out,
            labels=args.labels.split(",") if args.labels else None,
            episodes=args.episodes,
            seed_base=args.seed_base,
            task_config=config,
            title=args.title,
        )
    else:
        paths = plot_topology(
            args.policy,
            args.out,
            seed=args.seed,
            every_s=args.every_s,
            mode=args.mode,
            task_config=_override_config(args.policy, args.task_overrides),
            title=args.title,
        )
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
