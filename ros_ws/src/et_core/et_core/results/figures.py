"""The page's figures: learning curves, payload trajectories and communication topologies."""

from __future__ import annotations

from pathlib import Path

from et_core import plots
from et_core.config import TaskConfig
from et_core.evaluate import EVAL_SEED_BASE
from et_core.results.collect import NAMES, PUSHING_MODES, TASKS, Log, Paths, Shipped, curve_logs


def make_figures(
    paths: Paths,
    usable: dict[str, Shipped],
    configs: dict[str, TaskConfig],
    trajectory_episodes: int,
    log: Log,
) -> tuple[dict[str, list[Path]], dict[str, tuple[list[Path], str]]]:
    """Draw every figure there are inputs for, under ``paths.img``; returns the PNGs by figure
    key (``<task>-curves``, ``<task>-trajectories``, ``<name>-topology``) and the curve logs
    by policy name (the logs and ``runs`` or ``shipped``)."""
    img = paths.img
    figures: dict[str, list[Path]] = {}
    curve_sources: dict[str, tuple[list[Path], str]] = {}
    for task in TASKS:
        groups = {}
        for name in NAMES:
            if not name.startswith(task + "-"):
                continue
            logs, source = curve_logs(paths.runs, paths.policies, name)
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
                episodes=trajectory_episodes,
                task_config=configs[task],
                title=f"Payload trajectories at the end of training ({task}, seeds "
                f"{EVAL_SEED_BASE} + 0..{trajectory_episodes - 1})",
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
    return figures, curve_sources
