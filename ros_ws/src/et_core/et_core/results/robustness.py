"""The robustness section (issue 9): the shipped pushing policies over the robustness suite,
the ``-dr`` policies on their own training distribution, and Fig. 8 with robot 2 failing."""

from __future__ import annotations

import json
from pathlib import Path

from et_core import plots
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import METADATA_FILE, PolicyError
from et_core.results.collect import DR_NAMES, ROBUSTNESS_NAMES, Log, evaluate_dir, read_seeds_json
from et_core.results.format import fmt_cost, fmt_rate, rel, table
from et_core.robustness import (
    CASES,
    FAILURE_CASES,
    case_config,
    failure_response,
    format_failure_responses,
    run_suite,
)
from et_core.tasks.pushing.randomization import world_randomization_only


def robustness_section(
    policies_dir: Path, img: Path, base: Path, episodes: int, log: Log
) -> list[str]:
    """Issue 9: every shipped pushing policy over the robustness suite, the -dr policies on
    their own training distribution and per seed, and Fig. 8 for a failure of robot 2."""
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
            log(f"evaluating {name} in the graph's setting")
            graph = evaluate_dir(
                policies_dir / name, world_randomization_only(dr_config), max(episodes, 1000)
            )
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
                    f"{fmt_rate(graph)}, C {graph.mean_comm_cost:.0f}",
                    training_time(wall, meta),
                    seed_text,
                ]
            )
        lines += [
            (
                f"On their own training distribution (`pushing-dr`, {max(episodes, 1000)} episodes). "
                "The graph's setting is what the ROS graph simulates from the same seeds: the "
                "world's randomization only, with the nominal goal, exact and immediate poses and "
                "no lost answers (`python -m et_core.evaluate POLICY --graph-setting`; lockstep "
                "graph episodes equal these):"
            ),
            "",
            *table(
                [
                    "policy",
                    "success",
                    "mean E",
                    "mean C",
                    "graph's setting",
                    "training time",
                    "every seed",
                ],
                rows,
            ),
            "",
        ]
    event_names = [n for n in ("pushing-event", "pushing-event-dr") if n in results]
    if event_names:
        lines += [
            (
                "Does a failure make the team ask? `python -m et_core.robustness "
                f"policies/<name> --failure-response --episodes {episodes}`: the fields "
                "received in the 2.5 s after each case's failure, against the same seeds with no "
                "robot failing (the two runs are identical up to the failure, so the difference "
                "is the failure's doing, not the episode's clock)."
            ),
            "",
        ]
        for name in event_names:
            log(f"failure response of {name} ({episodes} episodes per case)")
            responses = [
                failure_response(str(policies_dir / name), c, episodes) for c in FAILURE_CASES
            ]
            table_lines = format_failure_responses(f"`{name}`", responses).splitlines()
            lines += [table_lines[0].replace("### ", "- "), "", *table_lines[2:], ""]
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


def training_time(wall_s: object, meta: dict) -> str:
    """The trainer's wall time, and what a warm start cost before it (``--init-from``: the
    source run's own time is not in this run's clock)."""
    if not isinstance(wall_s, (int, float)):
        return ""
    text = f"{wall_s / 60:.1f} min"
    recorded = meta.get("warm_start_source")
    if recorded:  # recorded at shipping (et_core.ship.source_run_record)
        total_min = (wall_s + recorded["wall_time_s"]) / 60
        return (
            f"{text} + {recorded['wall_time_s'] / 60:.1f} min of the run it starts from "
            f"(`{recorded['run']}`, {recorded['updates']:,} updates) = {total_min:.1f} min"
        )
    source = (meta.get("train_config") or {}).get("init_from")
    return f"{text} + the run it starts from (`{source}`)" if source else text
