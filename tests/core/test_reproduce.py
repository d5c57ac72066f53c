"""The one-command reproduction through Ray Tune, at toy budgets: two seeds of one policy trained
as Ray trials in a loopback-only namespace, the better one on validation shipped, every seed
reported; a stopped reproduction resumes its trials."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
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
        "transport-event",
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
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ
    )
    appeared: set[str] = set()
    while process.poll() is None:  # Ray's servers would show here if they bound the host's
        appeared |= listening_sockets() - before
        time.sleep(1.0)
    output = process.stdout.read()
    assert process.returncode == 0, output[-3000:]
    assert not appeared, f"listening on the host during the run: {sorted(appeared)}"

    runs = [tmp_path / "runs" / f"transport-event-s{seed}" for seed in (0, 1)]
    for run in runs:
        rows = (run / "log.csv").read_text().splitlines()
        assert len(rows) == 3, run  # header + 2 batches of 4 episodes
    shipped = tmp_path / "policies" / "transport-event"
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
    record = json.loads((tmp_path / "policies" / "reproduce.json").read_text())
    assert record["trials"] == 2 and record["train_wall_s"] > 0
    assert sorted(record["runs"]) == ["transport-event-s0", "transport-event-s1"]

    # Run again: every trial finds its finished checkpoint and resumes to the same budget, so
    # nothing is trained twice (the logs keep their two rows).
    again = subprocess.run(
        [*command, "--no-ship"], capture_output=True, text=True, env=os.environ, check=False
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    for run in runs:
        assert len((run / "log.csv").read_text().splitlines()) == 3

    # --ship-only ships what is trained, without Ray, and says so.
    shipped_only = subprocess.run(
        [*command, "--ship-only"], capture_output=True, text=True, env=os.environ, check=False
    )
    assert shipped_only.returncode == 0, shipped_only.stdout[-3000:] + shipped_only.stderr[-3000:]
    record = json.loads((tmp_path / "policies" / "reproduce.json").read_text())
    assert record["ship_only"] and record["train_wall_s"] is None and record["trials"] == 2
