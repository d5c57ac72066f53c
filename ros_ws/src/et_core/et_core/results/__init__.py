"""Regenerate docs/results.md and its figures (docs/img/) from the shipped policies.

Reads ``policies/<name>/`` (``policy.json`` + ``actor.pt``; optional ``log.csv``,
``log-s<seed>.csv`` and ``seeds.json``) for the names in ``collect.NAMES``, and the run
directories ``runs/<name>-s<seed>/`` when they exist (their ``log.csv`` for the learning curves,
their ``policy/`` for the per-seed spread). Every number of ours on the page is computed from
those files; the only constants are the paper's values (``sections.PAPER_*``). Missing policies
are skipped and listed on the page. ``scripts/make_results.py`` is the command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import torch

from et_core.cli import add_dataclass_flags, options_from_args
from et_core.results import commands, sections
from et_core.results.collect import Collected, Log, Paths, collect
from et_core.results.figures import make_figures
from et_core.results.requester import cost_by_requester
from et_core.results.robustness import robustness_section


@dataclasses.dataclass(frozen=True)
class ResultsOptions:
    """The command line of the results page (one ``--flag`` per field, see ``make_parser``)."""

    episodes: int = 1000
    """Evaluation episodes per shipped policy and per scripted heuristic."""
    seed_episodes: int = 200
    """Episodes per run when the per-seed spread is evaluated from runs/ (0: skip)."""
    trajectory_episodes: int = 10
    """Evaluation episodes drawn in each payload-trajectory figure."""
    policies: Path | None = None
    """The shipped policies, <name>/policy.json + actor.pt (default: <repo>/policies)."""
    runs: Path | None = None
    """Run directories <name>-s<seed>/, for the learning curves and the per-seed spread
    (default: <repo>/runs)."""
    out: Path | None = None
    """The page to write (default: <repo>/docs/results.md)."""
    img: Path | None = None
    """Where the figures go (default: <out dir>/img)."""
    threads: int = 1
    """Torch CPU threads."""
    robustness_episodes: int = 300
    """Episodes per robustness case and policy (0: skip the section)."""


def make_parser() -> argparse.ArgumentParser:
    """The CLI, generated from ``ResultsOptions``: its defaults and docstrings exist once."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_dataclass_flags(parser, ResultsOptions, defaults_from_dataclass=True)
    return parser


def parse_args(argv: list[str] | None = None) -> ResultsOptions:
    """The options of a command line (argparse exits 2 on a bad one)."""
    return options_from_args(ResultsOptions, make_parser().parse_args(argv))


def resolve_paths(options: ResultsOptions, root: Path) -> Paths:
    """The options' paths, the unset ones under the repository ``root``."""
    out = root / "docs" / "results.md" if options.out is None else options.out
    return Paths(
        root=root,
        policies=root / "policies" if options.policies is None else options.policies,
        runs=root / "runs" if options.runs is None else options.runs,
        out=out,
        img=out.parent / "img" if options.img is None else options.img,
    )


def build_page(data: Collected, options: ResultsOptions, paths: Paths, log: Log) -> str:
    """The page's markdown, section by section; who pays C and the robustness suite are
    evaluated here, on the way."""
    pushing_event = data.usable.get("pushing-event")
    lines = [
        *sections.header(options.episodes, paths),
        *sections.policies(data, paths),
        *sections.table_iii(data),
        *sections.table_iv(data),
        *(cost_by_requester(pushing_event, data.configs["pushing"]) if pushing_event else []),
        *sections.transport(data),
        *robustness_section(
            paths.policies, paths.img, paths.base, options.robustness_episodes, log
        ),
        *sections.seed_spread(data),
        *sections.figures(data, paths),
        *commands.reproduce(data.by_name.values(), options.episodes),
    ]
    return "\n".join(lines)


def log(message: str) -> None:
    """Progress on stderr (evaluations take minutes)."""
    print(f"[make_results] {message}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None, *, root: Path | None = None) -> int:
    """Evaluate, draw and write the page. ``root`` is the repository (default: the current
    directory): the default paths are under it and the page shows paths relative to it."""
    options = parse_args(argv)
    torch.set_num_threads(options.threads)
    paths = resolve_paths(options, Path.cwd() if root is None else root)
    paths.img.mkdir(parents=True, exist_ok=True)
    data = collect(paths, options.episodes, options.seed_episodes, log)
    data.figures, data.curve_sources = make_figures(
        paths, data.usable, data.configs, options.trajectory_episodes, log
    )
    page = build_page(data, options, paths, log)
    paths.out.parent.mkdir(parents=True, exist_ok=True)
    paths.out.write_text(page)
    count = sum(len(v) for v in data.figures.values())
    log(f"wrote {paths.out} and {count} figures under {paths.img}")
    return 0
