"""The one-command reproduction through Ray Tune, at toy budgets: two seeds of two policies (one
warm-started from the other) trained as Ray trials in a loopback-only namespace, the better seed
on validation shipped, every seed reported; a stopped reproduction resumes its trials; the
order Tune starts them in."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DONE = "trial-done.json"  # et_core.reproduce.DONE_FILE
TINY_TRAINING = (
    "--episodes 8 --num-envs 4 --learning-starts 40 --batch-size 32 --buffer-size 2000 "
    "--hidden 16 --layers 2 --eval-every 4 --eval-episodes 4 --checkpoint-every 4 "
    "--max-wall-s 0 --task-overrides '{\"timing.episode_steps\": 10}'"
)


def listening_sockets() -> set[str]:
    """Local addresses of the TCP sockets listening in this (the host's) network namespace."""
    out = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
    return {line.split()[3] for line in out.splitlines() if line.strip()}


def test_reproduce_trains_ships_and_stays_on_loopback(tmp_path):
    before = listening_sockets()
    command = [
        sys.executable,
        str(ROOT / "scripts" / "reproduce.py"),
        "--policies",
        "pushing-event",
        "pushing-high",
        "--seeds",
        "0",
        "1",
        "--runs",
        str(tmp_path / "runs"),
        "--policies-dir",
        str(tmp_path / "policies"),
        "--episodes",
        "20",
        "--no-results",
        "--train-args",
        TINY_TRAINING,
    ]
    # Into a file, not a pipe: Tune's progress tables would fill a pipe nobody reads until the end.
    log = tmp_path / "reproduce.log"
    with log.open("w") as stream:
        process = subprocess.Popen(
            command, stdout=stream, stderr=subprocess.STDOUT, text=True, env=os.environ
        )
        appeared: set[str] = set()
        while process.poll() is None:  # Ray's servers would show here if they bound the host's
            appeared |= listening_sockets() - before
            time.sleep(1.0)
    output = log.read_text()
    assert process.returncode == 0, output[-3000:]
    assert not appeared, f"listening on the host during the run: {sorted(appeared)}"

    runs = [tmp_path / "runs" / f"pushing-high-s{seed}" for seed in (0, 1)]
    for run in runs:
        rows = (run / "log.csv").read_text().splitlines()
        assert len(rows) == 3, run  # header + 2 batches of 4 episodes
    shipped = tmp_path / "policies" / "pushing-high"
    metadata = json.loads((shipped / "policy.json").read_text())
    validation = {
        run.name: json.loads((run / "policy-best" / "policy.json").read_text())["validation"]
        for run in runs
    }
    best = max(
        validation, key=lambda n: (validation[n]["success_rate"], validation[n]["mean_performance"])
    )
    assert metadata["shipped_from"].endswith(f"{best}/policy-best")
    assert metadata["evaluation"]["episodes"] == 20
    seeds = json.loads((shipped / "seeds.json").read_text())
    assert sorted(row["seed"] for row in seeds) == [0, 1]
    for row in seeds:  # how each seed's run ended, for the results page
        final = json.loads((runs[row["seed"]] / "policy" / "policy.json").read_text())
        assert row["training_updates"] == final["updates"] > 0
        assert row["ended"] in ("episode budget", "validation success >= 0.98"), row
    record = json.loads((tmp_path / "policies" / "reproduce.json").read_text())
    assert record["trials"] == 4 and record["train_wall_s"] > 0 and record["invocations"] == 1
    assert sorted(record["runs"]) == [
        f"{name}-s{seed}" for name in ("pushing-event", "pushing-high") for seed in (0, 1)
    ]
    # One experiment, no barrier: each warm-started run started once its own source had ended,
    # from that source's checkpoint.
    for seed in (0, 1):
        source = json.loads((tmp_path / "runs" / f"pushing-high-s{seed}" / DONE).read_text())
        event_run = tmp_path / "runs" / f"pushing-event-s{seed}"
        warm = json.loads((event_run / DONE).read_text())
        assert not source["failed"] and not warm["failed"]
        assert warm["invocation"] == source["invocation"]
        assert warm["started_unix_s"] >= source["ended_unix_s"]
        train_config = json.loads((event_run / "policy" / "policy.json").read_text())
        assert train_config["train_config"]["init_from"] == str(
            tmp_path / "runs" / f"pushing-high-s{seed}" / "checkpoint.pt"
        )

    # Run again: every trial finds its finished checkpoint and resumes to the same budget, so
    # nothing is trained twice (the logs keep their two rows).
    again = subprocess.run(
        [*command, "--no-ship"], capture_output=True, text=True, env=os.environ, check=False
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    for run in runs:
        assert len((run / "log.csv").read_text().splitlines()) == 3
    progress = json.loads((tmp_path / "runs" / "reproduce-progress.json").read_text())
    assert progress["invocations"] == 2 and progress["train_wall_s"] > record["train_wall_s"]

    # --ship-only ships what is trained, without Ray, and says so.
    shipped_only = subprocess.run(
        [*command, "--ship-only"], capture_output=True, text=True, env=os.environ, check=False
    )
    assert shipped_only.returncode == 0, shipped_only.stdout[-3000:] + shipped_only.stderr[-3000:]
    record = json.loads((tmp_path / "policies" / "reproduce.json").read_text())
    assert record["ship_only"] and record["train_wall_s"] is None and record["trials"] == 4


def test_schedule_starts_sources_first_and_longest_budgets_first():
    """The chains' sources first, then the light independent runs (transport), then the
    warm-started runs, then the other independent runs (the 64-episode fixed schedules, side by
    side at the end), each with the longest --max-wall-s first; --seeds order kept within a key."""
    from et_core.recipes import RECIPES, warm_start_source
    from et_core.reproduce import expected_wall_s, is_light_neighbour, schedule

    names = ["transport-high", "pushing-event-dr", "pushing-none", "pushing-event",
             "pushing-high", "pushing-high-dr-source", "pushing-high-dr", "pushing-low"]  # fmt: skip
    trials = [{"name": n, "seed": s, "after": warm_start_source(n)} for n in names for s in (1, 0)]
    order = [(t["name"], t["seed"]) for t in schedule(trials)]
    assert order == [
        ("pushing-high", 1), ("pushing-high", 0),
        ("pushing-high-dr-source", 1), ("pushing-high-dr-source", 0),
        ("transport-high", 1), ("transport-high", 0),
        ("pushing-event-dr", 1), ("pushing-event-dr", 0), ("pushing-event", 1),
        ("pushing-event", 0),
        ("pushing-none", 1), ("pushing-none", 0), ("pushing-high-dr", 1), ("pushing-high-dr", 0),
        ("pushing-low", 1), ("pushing-low", 0),
    ]  # fmt: skip
    assert expected_wall_s("pushing-none") > expected_wall_s("transport-high") > 0
    assert [n for n in RECIPES if is_light_neighbour(n)] == ["transport-event", "transport-high"]


def test_a_killed_reproduction_keeps_its_training_time(tmp_path):
    """The training time of a trial set is written while it trains, so a run of the command
    that is killed (SIGKILL, as at a machine's shutdown) keeps it up to the last write, and the next
    run on the same trials adds to it; another trial set starts from zero."""
    import signal

    from et_core.reproduce import PROGRESS_FILE, TrainingClock

    script = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from et_core.reproduce import TrainingClock\n"
        "with TrainingClock(Path(sys.argv[1]), [{'out': 'a'}, {'out': 'b'}], every_s=0.1):\n"
        "    print('training', flush=True)\n"
        "    time.sleep(60)\n"
    )
    process = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert process.stdout.readline() == "training\n"
        time.sleep(1.5)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    killed = json.loads((tmp_path / PROGRESS_FILE).read_text())
    assert killed["invocations"] == 1 and 1.0 <= killed["train_wall_s"] <= 5.0
    with TrainingClock(tmp_path, [{"out": "b"}, {"out": "a"}]) as clock:
        time.sleep(0.2)
    again = json.loads((tmp_path / PROGRESS_FILE).read_text())
    assert again["invocations"] == clock.invocations == 2
    assert again["train_wall_s"] == round(clock.total_s, 1) >= killed["train_wall_s"] + 0.2
    with TrainingClock(tmp_path, [{"out": "c"}]) as other:
        pass
    assert other.invocations == 1 and other.total_s < 1.0


def test_trials_that_did_not_end_well_in_this_invocation_are_unfinished(tmp_path):
    """What keeps an interrupted reproduction from shipping: a trial is finished only with a
    done file of this invocation that says it did not fail."""
    from et_core.reproduce import DONE_FILE, unfinished

    def trial(name: str, record: dict | None) -> dict:
        out = tmp_path / name
        out.mkdir()
        if record is not None:
            (out / DONE_FILE).write_text(json.dumps(record))
        return {"out": str(out), "invocation": "now"}

    trials = [
        trial("done", {"invocation": "now", "failed": False}),
        trial("interrupted", None),
        trial("failed", {"invocation": "now", "failed": True}),
        trial("done-before", {"invocation": "earlier", "failed": False}),
    ]
    assert [Path(t["out"]).name for t in unfinished(trials)] == [
        "interrupted",
        "failed",
        "done-before",
    ]


def test_a_signal_to_the_reproduction_is_passed_on_and_ends_it_without_a_traceback():
    """SIGINT to ``reproduce.py`` (the process outside the loopback namespace) reaches the run
    inside once; the outer process waits for it and exits with its code, without a traceback
    (2026-12-18: a SIGINT left one and the Ray processes behind)."""
    inner = (
        "import signal, sys, time\n"
        "got = []\n"
        "signal.signal(signal.SIGINT, lambda *a: got.append(1))\n"
        "print('ready', flush=True)\n"
        "deadline = time.monotonic() + 20\n"
        "while not got and time.monotonic() < deadline:\n"
        "    time.sleep(0.05)\n"
        "time.sleep(0.5)\n"  # a second SIGINT would be counted here
        "sys.exit(10 + len(got))\n"
    )
    outer = (
        "import sys\n"
        "from et_core.reproduce import in_loopback_namespace\n"
        f"sys.exit(in_loopback_namespace(['-c', {inner!r}], [sys.executable]))\n"
    )
    process = subprocess.Popen(
        [sys.executable, "-c", outer], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert process.stdout.readline().strip() == "ready"
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 11, (process.returncode, err)  # the child's: one SIGINT
    assert "Traceback" not in err, err


def test_a_reproduction_of_part_of_the_set_keeps_the_record_of_the_whole(tmp_path):
    """Re-training one policy must not replace the one-command total of the whole set."""
    from et_core.reproduce import write_record

    path = tmp_path / "reproduce.json"
    whole = {"policies": ["pushing-high", "pushing-none"], "train_wall_s": 9051.2}
    assert write_record(path, whole)
    assert not write_record(path, {"policies": ["pushing-none"], "train_wall_s": 2900.0})
    assert json.loads(path.read_text()) == whole
    again = {"policies": ["pushing-high", "pushing-none"], "train_wall_s": 8000.0}
    assert write_record(path, again) and json.loads(path.read_text()) == again


def test_a_warm_start_source_is_trained_but_never_shipped(tmp_path):
    """pushing-high-dr-source is a checkpoint for pushing-event-dr, not a policy: shipping what
    is trained leaves it out (no policies/pushing-high-dr-source) and records no policy."""
    run = tmp_path / "runs" / "pushing-high-dr-source-s0" / "policy-best"
    run.mkdir(parents=True)
    (run / "policy.json").write_text("{}")  # a trained run's marker; never read when skipped
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "reproduce.py"), "--ship-only",
         "--policies", "pushing-high-dr-source", "--seeds", "0",
         "--runs", str(tmp_path / "runs"), "--policies-dir", str(tmp_path / "policies"),
         "--no-results"],
        capture_output=True, text=True, env=os.environ, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert not (tmp_path / "policies" / "pushing-high-dr-source").exists()
    record = json.loads((tmp_path / "policies" / "reproduce.json").read_text())
    assert record["policies"] == [] and record["trials"] == 1
