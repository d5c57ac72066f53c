"""The results page's command line is generated from ``ResultsOptions`` (et_core.cli), so each
option's default and help exist once; the training CLI's MADDPG flags come from the same code."""

from __future__ import annotations

import argparse
import dataclasses
import runpy
import sys
from pathlib import Path

import pytest
from et_core.cli import add_dataclass_flags, field_docs, flag_type
from et_core.maddpg import MADDPGConfig
from et_core.results import ResultsOptions, make_parser, parse_args, resolve_paths

ROOT = Path(__file__).resolve().parents[2]


def actions_by_dest(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {a.dest: a for a in parser._actions if a.option_strings and a.dest != "help"}


def test_every_option_has_a_flag_with_help_and_the_dataclass_default():
    actions = actions_by_dest(make_parser())
    fields = dataclasses.fields(ResultsOptions)
    assert sorted(actions) == sorted(f.name for f in fields)
    docs = field_docs(ResultsOptions)
    for f in fields:
        action = actions[f.name]
        assert action.option_strings == ["--" + f.name.replace("_", "-")]
        assert action.default == f.default, f.name
        assert docs[f.name] and docs[f.name] in action.help, f.name
    assert parse_args([]) == ResultsOptions()


def test_flags_parse_to_their_field_types():
    options = parse_args(["--episodes", "7", "--out", "page/results.md", "--threads", "2"])
    assert options == ResultsOptions(episodes=7, out=Path("page/results.md"), threads=2)
    paths = resolve_paths(options, ROOT)
    assert paths.img == Path("page/img") and paths.base == Path("page")
    assert paths.policies == ROOT / "policies" and paths.runs == ROOT / "runs"


@pytest.mark.parametrize(
    "flags", [["--episodes", "many"], ["--threads", "1.5"], ["--no-such-flag"]]
)
def test_a_bad_flag_exits_2(flags, capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_args(flags)
    assert exit_info.value.code == 2
    assert "error:" in capsys.readouterr().err


def test_the_script_is_the_package_cli(monkeypatch, capsys):
    script = ROOT / "scripts" / "make_results.py"
    assert len(script.read_text().splitlines()) < 80
    monkeypatch.setattr(sys, "argv", [str(script), "--episodes", "many"])
    with pytest.raises(SystemExit) as exit_info:
        runpy.run_path(str(script), run_name="__main__")
    assert exit_info.value.code == 2
    assert "--episodes: invalid int value" in capsys.readouterr().err


@dataclasses.dataclass
class Example:
    flag: bool = False
    """A switch."""
    path: Path | None = None
    """Somewhere, 100% optional."""
    rate: float = 0.5
    """A number."""


def test_generated_flags_bools_optionals_and_unset_defaults():
    parser = argparse.ArgumentParser()
    add_dataclass_flags(parser, Example, defaults_from_dataclass=False)
    assert vars(parser.parse_args([])) == {"flag": None, "path": None, "rate": None}
    args = parser.parse_args(["--flag", "--path", "x", "--rate", "2"])
    assert vars(args) == {"flag": True, "path": Path("x"), "rate": 2.0}
    assert parser.parse_args(["--no-flag"]).flag is False
    assert "100% optional" in parser.format_help()  # a % in a docstring is not a format
    with pytest.raises(TypeError):
        flag_type(list[int])


def test_training_cli_has_every_maddpg_field_unset_by_default():
    from et_core.train import parse_args as train_args

    args = train_args(["--out", "unused"])
    for f in dataclasses.fields(MADDPGConfig):
        assert getattr(args, f.name) is None, f.name
    assert train_args(["--out", "unused", "--twin-critics", "--hidden", "8"]).hidden == 8


def test_training_flags_are_generated_from_train_config():
    """Every TrainConfig field is one flag (renamed ones keep their old names), its default
    the dataclass's: no flag given is the dataclass with the task's learning defaults."""
    import dataclasses

    from et_core.maddpg import MADDPGConfig
    from et_core.train import TrainConfig, build_config, parse_args, task_defaults

    config = build_config(parse_args(["--out", "o"]))
    assert config == TrainConfig(maddpg=MADDPGConfig(**task_defaults("pushing")))
    given = build_config(
        parse_args(["--out", "o", "--episodes", "7", "--eval-every", "3", "--compile-env"])
    )
    assert (given.total_episodes, given.eval_every_episodes, given.compile_env) == (7, 3, True)
    names = {f.name for f in dataclasses.fields(TrainConfig)} - {"task_overrides", "maddpg"}
    assert names <= set(vars(parse_args(["--out", "o"])))
    with pytest.raises(SystemExit):
        parse_args(["--out", "o", "--comm-mode", "sometimes"])


def test_the_reproduction_line_names_the_policies_shipped_since_from_other_runs(tmp_path):
    """A policy re-shipped from another run directory after a reproduction is not credited to
    it: the results page names it and where it came from."""
    import json

    from et_core.results.commands import reshipped_since

    policies = tmp_path / "policies"
    # Ray trials ship from absolute paths: shown from the repository (the policies' parent).
    for name, runs in (("a", "runs/r1"), ("b", "runs/r2"), ("c", f"{tmp_path}/runs/r1")):
        (policies / name).mkdir(parents=True)
        meta = {"shipped_from": f"{runs}/{name}-s0/policy-best"}
        (policies / name / "policy.json").write_text(json.dumps(meta))
    record = {"policies": ["a", "b", "c"]}
    assert reshipped_since(policies, record) == (
        " Shipped since from other runs, so not timed above: `b` (from `runs/r2`); their "
        "seeds' minutes are in the seed tables below."
    )
    assert reshipped_since(policies, {"policies": ["a", "c"]}) == ""


def test_a_warm_start_prints_where_the_source_commands_write_its_checkpoint():
    """Ray trials record absolute paths: the printed command names the source run's own
    ``--out`` (runs/<recipe>-s<seed>), so the two printed commands chain on any checkout."""
    from et_core.results.commands import portable_init_from

    assert (
        portable_init_from("/work/main/runs/s16/pushing-high-s0/checkpoint.pt")
        == "runs/pushing-high-s0/checkpoint.pt"
    )
    assert portable_init_from("runs/pushing-high-dr-s2/checkpoint.pt") == (
        "runs/pushing-high-dr-s2/checkpoint.pt"
    )
    assert portable_init_from("/data/my_weights.pt") == "/data/my_weights.pt"
