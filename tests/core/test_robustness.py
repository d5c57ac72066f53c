"""The robustness suite: its cases are the paper's setting with one named thing changed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from et_core import robustness
from et_core.config import config_to_dict, load_task_config

POLICIES = Path(__file__).resolve().parents[2] / "policies"
HIGH = str(POLICIES / "pushing-high")


def _flatten(data, prefix=""):
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out |= _flatten(value, f"{name}.")
        else:
            out[name] = value
    return out


def test_the_suite_covers_the_issues_cases():
    names = {case.name for case in robustness.CASES}
    for wanted in (
        "paper", "robot 2 fails", "robot 3 fails", "failure early", "failure late", "no failure",
        "mass +25%", "mass -25%", "friction +25%", "friction -25%", "drive -20%", "goal moved",
        "pose noise", "lost answers",
    ):  # fmt: skip
        assert wanted in names


def test_each_case_changes_only_what_it_names():
    base = _flatten(config_to_dict(load_task_config("pushing")))
    for case in robustness.CASES:
        changed = _flatten(config_to_dict(robustness.case_config(case)))
        differs = {key for key in base if base[key] != changed[key]}
        assert differs == set(case.overrides), case.name
    mass = next(c for c in robustness.CASES if c.name == "mass +25%")
    assert robustness.case_config(mass).payload.mass_kg == pytest.approx(4.8 * 1.25)


def test_suite_runs_a_shipped_policy_and_writes_json(tmp_path, capsys):
    out = tmp_path / "suite.json"
    rc = robustness.main(
        [HIGH, "--episodes", "20", "--cases", "paper,robot 2 fails",
         "--json", str(out)]
    )  # fmt: skip
    assert rc == 0
    printed = capsys.readouterr().out
    assert "| paper |" in printed and "| robot 2 fails |" in printed
    results = json.loads(out.read_text())["results"][HIGH]
    assert set(results) == {"paper", "robot 2 fails"}
    assert results["paper"]["episodes"] == 20
    # high communicates everything every step: 150 x 3 x 3 x 6 fields whatever fails.
    assert results["robot 2 fails"]["mean_comm_cost"] == 8100


def test_bad_input_is_one_clear_line(capsys):
    assert robustness.main([HIGH, "--cases", "meteor strike"]) == 2
    assert "unknown case 'meteor strike'" in capsys.readouterr().err
    assert (
        robustness.main([str(POLICIES / "transport-event"), "--episodes", "2", "--cases", "paper"])
        == 2
    )
    assert "transport-event" in capsys.readouterr().err


def test_comm_timeline_counts_the_fields_received_per_window():
    """The windows add up to the episode's C (eq. 10): high receives all N * N * L = 54
    fields every step, so each 2.5 s window (10 steps) holds 540 and the episode 8100."""
    case = next(c for c in robustness.CASES if c.name == "paper")
    windows = robustness.comm_timeline(HIGH, case, episodes=4)
    config = robustness.case_config(case)
    assert len(windows) == config.timing.episode_steps // 10
    assert windows == [pytest.approx(10 * 54.0)] * len(windows)
    assert sum(windows) == pytest.approx(8100.0)


def test_timeline_flag_prints_one_row_per_case(capsys):
    rc = robustness.main([HIGH, "--timeline", "--episodes", "2", "--cases", "paper,no failure"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(lines) == 3
    assert lines[1].startswith("paper") and lines[2].startswith("no failure")


def test_failure_response_pairs_each_failure_with_the_same_seeds_without_it():
    """The two runs share every receive mask up to the failure, so the difference is the
    failure's doing; high asks for all 54 fields every step whether or not a robot fails."""
    case = next(c for c in robustness.CASES if c.name == "robot 2 fails")
    r = robustness.failure_response(HIGH, case, episodes=3)
    assert r.identical_before
    assert (r.failed_robot, r.failure_time_s, r.window_s) == (1, 5.0, 2.5)
    assert r.fields_with_failure == pytest.approx(10 * 54.0)
    assert r.fields_without_failure == pytest.approx(10 * 54.0)
    assert r.difference == 0.0 and r.difference_ci95 == (0.0, 0.0)
    # Robots 1 and 3 each receive robot 2's 6 fields on each of the 10 steps.
    assert r.about_failed_with == pytest.approx(2 * 6 * 10.0)


def test_failure_response_of_an_event_policy_counts_what_changed(capsys):
    event = str(POLICIES / "pushing-event")
    case = next(c for c in robustness.CASES if c.name == "failure early")
    r = robustness.failure_response(event, case, episodes=6)
    assert r.identical_before
    lo, hi = r.difference_ci95
    assert lo <= r.difference <= hi
    assert 0.0 <= r.fields_with_failure <= 10 * 54 and 0.0 <= r.about_failed_with <= 120
    rc = robustness.main([event, "--failure-response", "--episodes", "2", "--cases", "paper"])
    out = capsys.readouterr().out
    assert rc == 0 and "| paper (robot 1 at 5 s) |" in out
    rc = robustness.main([event, "--failure-response", "--cases", "no failure"])
    assert rc == 2 and "needs a case with a failure" in capsys.readouterr().err
