"""Training end to end at toy budgets: the CLI, checkpoints, determinism, policy files, plots.

Every run here is tiny (10-step episodes, 4 parallel envs, 16-unit networks), so each test takes
a second or two; none of them checks that anything is learned.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from et_core import plots, results
from et_core.config import load_task_config
from et_core.maddpg import MADDPGConfig
from et_core.policy import PolicyError, load_policy
from et_core.rollout import run_episodes
from et_core.ship import how_it_ended
from et_core.train import LOG_COLUMNS, TrainConfig, Trainer

ROOT = Path(__file__).resolve().parents[2]
TINY = {"timing.episode_steps": 10}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def tiny_config(**changes) -> TrainConfig:
    """4 envs x 10 steps = 40 transitions a batch; updates start after the first batch."""
    base = TrainConfig(
        task="transport",
        comm_mode="event",
        seed=0,
        num_envs=4,
        total_episodes=8,
        learning_starts=40,
        eval_every_episodes=8,
        eval_episodes=4,
        checkpoint_every_episodes=8,
        threads=1,
        task_overrides=dict(TINY),
        maddpg=MADDPGConfig(batch_size=32, buffer_size=2000, hidden=16, layers=2),
    )
    return dataclasses.replace(base, **changes)


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as stream:
        return list(csv.DictReader(stream))


def assert_same(a, b, where: str = "state") -> None:
    """Exact equality of nested state dicts (tensors, numbers, lists, dicts)."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor), where
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert torch.equal(a, b), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for index, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{index}]")
    else:
        assert a == b, where


def parameters(trainer: Trainer) -> dict[str, torch.Tensor]:
    learner = trainer.learner
    return {
        **{f"actor.{k}": v for k, v in learner.actor.state_dict().items()},
        **{f"critic.{k}": v for k, v in learner.critic.state_dict().items()},
    }


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory) -> dict[str, Path]:
    """Run directories of a few toy trainings, shared by the policy-file and plot tests."""
    root = tmp_path_factory.mktemp("runs")
    torch.set_num_threads(1)
    specs = {
        "transport-event-s0": tiny_config(total_episodes=16),
        "transport-event-s1": tiny_config(total_episodes=16, seed=1),
        "transport-high-s0": tiny_config(total_episodes=16, comm_mode="high"),
        # 30 steps of 0.25 s: the failure at t = 5 s (step 20) happens inside the episode.
        "pushing-event-s0": tiny_config(
            task="pushing",
            total_episodes=4,
            learning_starts=10**6,
            eval_every_episodes=0,
            task_overrides={"timing.episode_steps": 30},
        ),
    }
    for name, config in specs.items():
        Trainer(config, root / name).train(progress=False)
    return {name: root / name for name in specs}


def test_shipping_another_seed_replaces_the_seed_logs(tiny_runs, tmp_path):
    """Shipped again with another seed as the best, a policy keeps no log of the earlier
    shipment's seeds: log.csv is the shipped seed's, log-s<seed>.csv the others'."""
    from et_core.ship import ship

    target = tmp_path / "policies" / "transport-event"
    zero, one = tiny_runs["transport-event-s0"], tiny_runs["transport-event-s1"]
    ship(zero, target, episodes=4, seed_runs=[one])
    assert sorted(p.name for p in target.glob("log*.csv")) == ["log-s1.csv", "log.csv"]
    _, seeds = ship(one, target, episodes=4, seed_runs=[zero])
    assert sorted(p.name for p in target.glob("log*.csv")) == ["log-s0.csv", "log.csv"]
    assert (target / "log.csv").read_bytes() == (one / "log.csv").read_bytes()
    assert [row["seed"] for row in seeds] == [1, 0]
    ship(zero, target, episodes=4)  # one seed: no seeds.json left from before
    assert not (target / "seeds.json").exists() and not list(target.glob("log-s*.csv"))


def test_a_shipment_names_its_run_relative_to_the_repository(tiny_runs, tmp_path, monkeypatch):
    """shipped_from is relative to where the shipment runs (the repository) when the run lies
    inside it, so a committed policy.json names no machine's directories; a run elsewhere keeps
    its path."""
    from et_core.ship import ship

    run = tiny_runs["transport-event-s0"]
    monkeypatch.chdir(run.parent.parent)
    ship(run, tmp_path / "inside", episodes=4)
    meta = json.loads((tmp_path / "inside" / "policy.json").read_text())
    assert meta["shipped_from"] == f"{run.parent.name}/transport-event-s0/policy-best"
    monkeypatch.chdir(tmp_path)
    ship(run, tmp_path / "outside", episodes=4)
    meta = json.loads((tmp_path / "outside" / "policy.json").read_text())
    assert meta["shipped_from"] == str(run / "policy-best")


def test_a_run_without_a_policy_is_refused_before_the_shipment_changes(tiny_runs, tmp_path, capsys):
    """An unfinished run among the seeds (an interrupted reproduction once shipped one): one
    line naming the missing file, exit 2, and the shipped policy's files untouched."""
    from et_core.ship import main

    policies = tmp_path / "policies"
    zero, one = tiny_runs["transport-event-s0"], tiny_runs["transport-event-s1"]
    assert main([str(zero), "transport-event", "--episodes", "4", "--policies-dir",
                 str(policies), "--seed-runs", str(one)]) == 0  # fmt: skip
    before = {p.name: p.read_bytes() for p in (policies / "transport-event").iterdir()}
    capsys.readouterr()
    unfinished = tmp_path / "runs" / "transport-event-s2"
    unfinished.mkdir(parents=True)
    assert main([str(zero), "transport-event", "--episodes", "4", "--policies-dir",
                 str(policies), "--seed-runs", str(one), str(unfinished)]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "transport-event-s2 has no trained policy to ship" in err[0]
    after = {p.name: p.read_bytes() for p in (policies / "transport-event").iterdir()}
    assert after == before


# ---- the CLI ---------------------------------------------------------------------------------
def test_train_cli_end_to_end(tmp_path):
    out = tmp_path / "run"
    command = [
        sys.executable,
        "-m",
        "et_core.train",
        "--task",
        "transport",
        "--comm-mode",
        "event",
        "--seed",
        "3",
        "--out",
        str(out),
        "--num-envs",
        "4",
        "--episodes",
        "16",
        "--learning-starts",
        "40",
        "--eval-every",
        "8",
        "--eval-episodes",
        "4",
        "--checkpoint-every",
        "8",
        "--threads",
        "1",
        "--batch-size",
        "32",
        "--buffer-size",
        "2000",
        "--task-overrides",
        json.dumps(TINY),
        "--no-progress",
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    assert "policy written to" in result.stdout

    with (out / "log.csv").open(newline="") as stream:
        assert next(csv.reader(stream)) == list(LOG_COLUMNS)
    rows = read_rows(out / "log.csv")
    assert [int(r["episodes"]) for r in rows] == [4, 8, 12, 16]
    assert [int(r["env_steps"]) for r in rows] == [40, 80, 120, 160]
    assert [r["eval_success"] != "" for r in rows] == [False, True, False, True]
    assert int(rows[-1]["updates"]) > 0
    assert (out / "checkpoint.pt").is_file()
    assert (out / "policy" / "policy.json").is_file()
    assert (out / "policy" / "actor.pt").is_file()

    config = load_task_config("transport", TINY)
    policy = load_policy(out / "policy", config)
    meta = policy.metadata
    assert (meta["task"], meta["comm_mode"], meta["seed"]) == ("transport", "event", 3)
    assert meta["episodes"] == 16 and meta["env_steps"] == 160
    assert meta["train_config"]["task_overrides"] == TINY
    assert meta["validation"]["episodes"] == 4  # on the validation seeds
    # The best validated weights are kept aside, with the best logged evaluation.
    best = load_policy(out / "policy-best", config).metadata["validation"]
    logged = [
        (float(r["eval_success"]), float(r["eval_performance"])) for r in rows if r["eval_success"]
    ]
    assert (best["success_rate"], best["mean_performance"]) == pytest.approx(max(logged))
    from et_core.tasks import make_env

    batch = run_episodes(make_env(config, 2, comm_mode="event"), policy, [0, 1])
    assert torch.isfinite(batch.performance).all()


# ---- checkpoints ---------------------------------------------------------------------------
def test_checkpoint_reload_resume(tmp_path):
    first = Trainer(tiny_config(total_episodes=8), tmp_path)
    first.train(progress=False)
    assert first.episodes == 8 and first.env_steps == 80 and first.learner.updates > 0

    second = Trainer(tiny_config(total_episodes=16), tmp_path)
    second.load_checkpoint(tmp_path / "checkpoint.pt")
    assert_same(second.learner.state_dict(), first.learner.state_dict(), "learner")
    assert (second.episodes, second.env_steps, second.wall_s) == (
        first.episodes,
        first.env_steps,
        first.wall_s,
    )
    assert_same(second.noise_generator.get_state(), first.noise_generator.get_state())
    assert_same(second.sample_generator.get_state(), first.sample_generator.get_state())

    updates_before = second.learner.updates
    second.train(progress=False)
    assert second.episodes == 16 and second.env_steps == 160
    assert second.learner.updates > updates_before
    rows = read_rows(tmp_path / "log.csv")
    assert [int(r["episodes"]) for r in rows] == [4, 8, 12, 16]  # appended, not restarted
    assert json.loads((tmp_path / "policy" / "policy.json").read_text())["episodes"] == 16


def test_checkpoint_from_before_a_new_learning_option_resumes(tmp_path):
    """An option added to MADDPGConfig later (at its default) does not lock out older runs."""
    Trainer(tiny_config(total_episodes=4), tmp_path).train(progress=False)
    path = tmp_path / "checkpoint.pt"
    state = torch.load(path, weights_only=False)
    del state["train_config"]["maddpg"]["never_request_self"]  # as written before it existed
    torch.save(state, path)
    resumed = Trainer(tiny_config(total_episodes=8), tmp_path)
    resumed.load_checkpoint(path)
    assert resumed.episodes == 4
    changed = Trainer(
        tiny_config(
            total_episodes=8,
            maddpg=dataclasses.replace(resumed.config.maddpg, never_request_self=True),
        ),
        tmp_path / "other",
    )
    with pytest.raises(ValueError, match="maddpg"):
        changed.load_checkpoint(path)


def test_a_warm_start_applies_to_a_fresh_run_only(tmp_path):
    """A fresh run starts from ``init_from`` (the source's weights); a resumed run is its own
    checkpoint, so it resumes even when the source run is gone; a missing source is named."""
    source_dir, run_dir = tmp_path / "source", tmp_path / "run"
    Trainer(tiny_config(total_episodes=4), source_dir).train(progress=False)
    source = torch.load(source_dir / "checkpoint.pt", weights_only=False)["learner"]
    config = tiny_config(total_episodes=4, seed=1, init_from=str(source_dir / "checkpoint.pt"))
    fresh = Trainer(config, run_dir)
    fresh.warm_start()
    actor = fresh.learner.state_dict()["actor"]
    assert torch.equal(actor["body.weights.0"], source["actor"]["body.weights.0"])
    fresh.train(progress=False)
    (source_dir / "checkpoint.pt").unlink()
    resumed = Trainer(dataclasses.replace(config, total_episodes=8), run_dir)
    resumed.load_checkpoint(run_dir / "checkpoint.pt")
    assert resumed.episodes == 4
    with pytest.raises(FileNotFoundError, match="init-from .*source"):
        Trainer(config, tmp_path / "again").warm_start()


def test_a_shipped_warm_started_policy_records_what_its_source_run_cost(tmp_path):
    """The source run's updates and minutes are not in a warm-started run's clock; shipping
    records them (policy.json ``warm_start_source``, seeds.json ``source_*``) and the results
    page adds them up; a run trained from scratch records none."""
    from et_core.results.robustness import training_time
    from et_core.ship import ship

    source_dir, run_dir = tmp_path / "source", tmp_path / "run"
    Trainer(tiny_config(total_episodes=8), source_dir).train(progress=False)
    config = tiny_config(total_episodes=4, seed=1, init_from=str(source_dir / "checkpoint.pt"))
    Trainer(config, run_dir).train(progress=False)
    source_meta = json.loads((source_dir / "policy" / "policy.json").read_text())
    assert source_meta["updates"] > 0
    _, seeds = ship(run_dir, tmp_path / "policies" / "warm", episodes=4, seed_runs=[source_dir])
    shipped = json.loads((tmp_path / "policies" / "warm" / "policy.json").read_text())
    assert shipped["warm_start_source"] == {
        "run": "source", "updates": source_meta["updates"],
        "wall_time_s": source_meta["wall_time_s"],
    }  # fmt: skip
    assert seeds[0]["source_updates"] == source_meta["updates"]
    assert "source_updates" not in seeds[1]  # the source itself was trained from scratch
    text = training_time(120.0, {**shipped, "warm_start_source": {**shipped["warm_start_source"],
                                                                  "wall_time_s": 60.0}})  # fmt: skip
    assert text.startswith("2.0 min + 1.0 min of the run it starts from (`source`, ")
    assert text.endswith(" = 3.0 min")


def test_checkpoint_of_another_run_is_refused(tmp_path):
    Trainer(tiny_config(total_episodes=4), tmp_path).train(progress=False)
    other = Trainer(tiny_config(seed=1), tmp_path / "other")
    with pytest.raises(ValueError, match="seed"):
        other.load_checkpoint(tmp_path / "checkpoint.pt")


# ---- determinism ---------------------------------------------------------------------------
def _train(tmp: Path, seed: int) -> tuple[Trainer, list[dict[str, str]]]:
    trainer = Trainer(tiny_config(seed=seed, eval_every_episodes=0), tmp)
    trainer.train(progress=False)
    return trainer, read_rows(tmp / "log.csv")


def test_same_seed_same_run_and_other_seed_differs(tmp_path):
    keys = ("episodes", "updates", "train_performance", "train_comm_cost", "critic_loss")
    keys += ("actor_loss",)
    a, log_a = _train(tmp_path / "a", seed=5)
    b, log_b = _train(tmp_path / "b", seed=5)
    c, log_c = _train(tmp_path / "c", seed=6)
    assert a.learner.updates > 0
    assert [[r[k] for k in keys] for r in log_a] == [[r[k] for k in keys] for r in log_b]
    assert_same(parameters(a), parameters(b), "parameters")
    assert_same(a.learner.state_dict(), b.learner.state_dict(), "learner")
    assert [r["critic_loss"] for r in log_a] != [r["critic_loss"] for r in log_c]
    pa, pc = parameters(a), parameters(c)
    assert any(not torch.equal(pa[k], pc[k]) for k in pa)


# ---- policy files --------------------------------------------------------------------------
@pytest.fixture
def policy_copy(tiny_runs, tmp_path) -> Path:
    """A private copy of a tiny transport event policy, free to corrupt."""
    target = tmp_path / "policy"
    shutil.copytree(tiny_runs["transport-event-s0"] / "policy", target)
    return target


def _edit_metadata(directory: Path, edit) -> None:
    path = directory / "policy.json"
    metadata = json.loads(path.read_text())
    edit(metadata)
    path.write_text(json.dumps(metadata))


def test_policy_loads_against_its_task(policy_copy):
    policy = load_policy(policy_copy, load_task_config("transport", TINY))
    assert policy.comm_mode == "event"


def test_policy_of_another_task_is_refused(policy_copy):
    with pytest.raises(PolicyError, match=r"task is 'transport' but the task 'pushing'"):
        load_policy(policy_copy, load_task_config("pushing"))


def test_policy_of_another_team_size_is_refused(policy_copy):
    config = load_task_config("transport", {**TINY, "agents.count": 3})
    with pytest.raises(PolicyError, match=r"num_agents is 4 .*\(N = 3\) needs 3"):
        load_policy(policy_copy, config)


def test_corrupted_weights_are_refused(policy_copy):
    actor = policy_copy / "actor.pt"
    data = bytearray(actor.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 8] = bytes(b ^ 0xFF for b in data[middle : middle + 8])
    actor.write_bytes(bytes(data))
    with pytest.raises(PolicyError, match="SHA-256 differs from policy.json"):
        load_policy(policy_copy)


def test_unloadable_weights_with_matching_hash_are_refused(policy_copy):
    import hashlib

    actor = policy_copy / "actor.pt"
    actor.write_bytes(actor.read_bytes()[:100])  # truncated, then re-hashed
    digest = hashlib.sha256(actor.read_bytes()).hexdigest()
    _edit_metadata(policy_copy, lambda m: m.update(actor_sha256=digest))
    with pytest.raises(PolicyError, match="cannot load actor weights"):
        load_policy(policy_copy)


def test_malformed_policy_json_is_refused(policy_copy):
    (policy_copy / "policy.json").write_text('{"format_version": 1, "task": ')
    with pytest.raises(PolicyError, match="policy.json: not valid JSON"):
        load_policy(policy_copy)


def test_wrong_format_version_is_refused(policy_copy):
    _edit_metadata(policy_copy, lambda m: m.update(format_version=2))
    with pytest.raises(PolicyError, match="format_version 2, this code reads 1"):
        load_policy(policy_copy)


def test_missing_metadata_key_and_missing_files_are_refused(policy_copy, tmp_path):
    _edit_metadata(policy_copy, lambda m: m.pop("obs_dim"))
    with pytest.raises(PolicyError, match="missing key 'obs_dim'"):
        load_policy(policy_copy)
    (tmp_path / "empty").mkdir()
    with pytest.raises(PolicyError, match="needs policy.json and actor.pt"):
        load_policy(tmp_path / "empty")


def test_policy_json_that_is_not_an_object_is_refused(policy_copy):
    (policy_copy / "policy.json").write_text("[1, 2, 3]")
    with pytest.raises(PolicyError, match="must hold a JSON object"):
        load_policy(policy_copy)


# ---- plots ---------------------------------------------------------------------------------
def assert_png(path: Path, min_bytes: int = 10_000) -> None:
    assert path.is_file(), path
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert len(data) > min_bytes, f"{path}: only {len(data)} bytes"


def test_learning_curve_pngs(tiny_runs, tmp_path):
    paths = plots.plot_learning_curves(
        {
            "event": [tiny_runs["transport-event-s0"], tiny_runs["transport-event-s1"]],
            "high": [tiny_runs["transport-high-s0"] / "log.csv"],
        },
        tmp_path / "img" / "transport",
        title="Transport",
    )
    names = sorted(p.name for p in paths)
    assert names == [
        "transport-comm_cost.png",
        "transport-performance.png",
        "transport-success.png",
    ]
    for path in paths:
        assert_png(path, min_bytes=20_000)


def test_the_band_covers_what_every_seed_ran_and_longer_seeds_go_on_alone():
    """A seed stopped at its success target (here at x = 2) does not leave the mean to the
    others: the band ends where the shortest run ends, and the rest is each longer run's own."""
    import numpy as np

    stopped = (np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.5, 1.0]))
    longer = (np.array([0.0, 1.0, 2.0, 3.0, 4.0]), np.array([0.0, 0.0, 0.0, 0.2, 1.0]))
    grid, mean, low, high = plots._band([stopped, longer])
    assert grid.tolist() == [0.0, 1.0, 2.0]
    assert mean.tolist() == [0.0, 0.25, 0.5] and low.tolist() == [0.0, 0.0, 0.0]
    assert high.tolist() == [0.0, 0.5, 1.0]
    (tail_x, tail_y), *rest = plots._beyond([stopped, longer])
    assert not rest and tail_x.tolist() == [2.0, 3.0, 4.0] and tail_y.tolist() == [0.0, 0.2, 1.0]


def test_learning_curves_cli(tiny_runs, tmp_path, capsys):
    event = f"{tiny_runs['transport-event-s0']},{tiny_runs['transport-event-s1']}"
    code = plots.main(
        ["curves", "--run", f"event={event}", "--out", str(tmp_path / "c"), "--comm-scale", "log"]
    )
    assert code == 0
    printed = capsys.readouterr().out.split()
    assert str(tmp_path / "c-performance.png") in printed
    assert_png(tmp_path / "c-comm_cost.png")


def test_read_log_keeps_the_rows_written_after_a_resume(tmp_path):
    lines = ["episodes,train_performance,eval_success"]
    lines += ["4,-1,", "8,-2,0.5", "12,-3,", "8,-20,0.25", "12,-30,", "16,-40,1"]
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    log = plots.read_log(tmp_path)
    assert log["episodes"].tolist() == [4, 8, 12, 16]
    assert log["train_performance"].tolist() == [-1, -20, -30, -40]
    assert log["eval_success"][[1, 3]].tolist() == [0.25, 1.0]


def test_trajectory_png(tiny_runs, tmp_path):
    paths = plots.plot_trajectories(
        [tiny_runs["transport-event-s0"] / "policy", "heuristic:transport"],
        tmp_path / "trajectories.png",
        labels=["tiny event", "heuristic"],
        episodes=4,
        task_config=load_task_config("transport", TINY),
    )
    assert paths == [tmp_path / "trajectories.png"]
    assert_png(paths[0], min_bytes=20_000)


def test_topology_png_on_pushing_with_failure(tiny_runs, tmp_path):
    # No task_config: the 30-step config recorded in policy.json is used.
    for mode in ("window", "snapshot"):
        paths = plots.plot_topology(
            tiny_runs["pushing-event-s0"] / "policy", tmp_path / f"topology-{mode}.png", mode=mode
        )
        assert paths == [tmp_path / f"topology-{mode}.png"]
        assert_png(paths[0], min_bytes=30_000)


def test_policy_task_config_is_the_recorded_one(tiny_runs):
    config = plots.policy_task_config(tiny_runs["pushing-event-s0"] / "policy")
    assert config == load_task_config("pushing", {"timing.episode_steps": 30})


# ---- the results page ----------------------------------------------------------------------
def test_make_results_smoke(tiny_runs, tmp_path):
    policies = tmp_path / "policies"
    shutil.copytree(tiny_runs["transport-event-s0"] / "policy", policies / "transport-event")
    shutil.copy(tiny_runs["transport-event-s0"] / "log.csv", policies / "transport-event")
    out = tmp_path / "docs" / "results.md"
    argv = ["--episodes", "4", "--trajectory-episodes", "3", "--policies", str(policies)]
    argv += ["--runs", str(tmp_path / "no-runs"), "--out", str(out)]
    assert results.main(argv, root=ROOT) == 0
    page = out.read_text()
    assert "| 0.99 | 0.87 | 0.84 | 0.99 |" in page  # the paper's Table III
    assert "`transport-high`, `pushing-event`" in page  # missing ones are listed
    assert "(shipped log)" in page
    for name in ("transport-curves-performance.png", "transport-trajectories.png"):
        assert_png(out.parent / "img" / name)
        assert f"(img/{name})" in page


# ---- the learner's additions: binary gate, twin critics, exact resume --------------------------
LEARNING = MADDPGConfig(
    batch_size=32,
    buffer_size=2000,
    hidden=16,
    layers=2,
    comm_gate="binary",
    twin_critics=True,
    target_noise=0.2,
    policy_delay=2,
)
THROUGHPUT_COLUMNS = ("wall_s", "env_steps_per_s", "updates_per_s")


def test_resumed_run_equals_uninterrupted_run(tmp_path):
    """Stopped after 8 episodes and resumed to 16, a run ends where the uninterrupted one does:
    same weights, optimisers, generators, replay buffer and log (the replay buffer and the
    fractional update credit are part of the checkpoint)."""
    config = tiny_config(total_episodes=16, updates_per_step=0.5, maddpg=LEARNING)
    straight = Trainer(config, tmp_path / "straight")
    straight.train(progress=False)

    Trainer(dataclasses.replace(config, total_episodes=8), tmp_path / "resumed").train(
        progress=False
    )
    resumed = Trainer(config, tmp_path / "resumed")
    resumed.load_checkpoint(tmp_path / "resumed" / "checkpoint.pt")
    # Updates start once 40 transitions are stored (the 10th step): 11 steps x 0.5 by episode 8.
    assert resumed.buffer.size == 80 and resumed.learner.updates == 5
    resumed.train(progress=False)

    assert straight.learner.updates == 15  # 31 steps with updates x 0.5, rounded down
    assert_same(resumed.learner.state_dict(), straight.learner.state_dict(), "learner")
    assert_same(resumed.buffer.state_dict(), straight.buffer.state_dict(), "buffer")
    for name in ("noise_generator", "sample_generator", "update_generator"):
        assert_same(getattr(resumed, name).get_state(), getattr(straight, name).get_state(), name)

    def comparable(rows):
        return [{k: v for k, v in r.items() if k not in THROUGHPUT_COLUMNS} for r in rows]

    log_straight = read_rows(tmp_path / "straight" / "log.csv")
    log_resumed = read_rows(tmp_path / "resumed" / "log.csv")
    assert len(log_straight) == 4
    assert comparable(log_resumed) == comparable(log_straight)


def test_a_run_stopped_at_its_success_target_stays_stopped_when_resumed(tmp_path):
    """``--stop-at-success`` ends the run at the first evaluation that reaches it (here every
    episode succeeds: a 100 m success radius), and a resume of that run trains no further
    (reproduce resumes every finished trial)."""
    config = tiny_config(
        total_episodes=40,
        eval_every_episodes=4,
        stop_at_success=0.5,
        task_overrides={**TINY, "success_radius_m": 100.0},
    )
    Trainer(config, tmp_path / "run").train(progress=False)
    rows = read_rows(tmp_path / "run" / "log.csv")
    assert [r["episodes"] for r in rows] == ["4"] and float(rows[0]["eval_success"]) == 1.0
    resumed = Trainer(config, tmp_path / "run")
    resumed.load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert resumed.stopped_at_success and resumed.episodes == 4
    resumed.train(progress=False)
    assert len(read_rows(tmp_path / "run" / "log.csv")) == 1 and resumed.episodes == 4
    # Resumed with a stricter target (a C no validation reaches), the run trains on.
    stricter = Trainer(dataclasses.replace(config, stop_at_comm_cost=1e-6), tmp_path / "run")
    stricter.load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert not stricter.stopped_at_success
    stricter.train(progress=False)
    assert stricter.episodes == 40 and len(read_rows(tmp_path / "run" / "log.csv")) == 10
    # Without the target, the same run goes on to its episode budget.
    Trainer(dataclasses.replace(config, stop_at_success=0.0), tmp_path / "on").train(progress=False)
    assert len(read_rows(tmp_path / "on" / "log.csv")) == 10


def test_a_stop_on_success_and_communication_needs_both_on_the_best_weights(tmp_path):
    """``--stop-at-comm-cost`` adds a ceiling on the validated C to ``--stop-at-success``: an
    event run whose every episode succeeds stops at its first evaluation when that
    evaluation's C is under the ceiling, and runs on to its budget when it is not; the
    kept best weights are the ones checked, and their C survives a resume."""
    config = tiny_config(
        total_episodes=16,
        eval_every_episodes=4,
        stop_at_success=0.5,
        task_overrides={**TINY, "success_radius_m": 100.0},
    )
    cheap = Trainer(dataclasses.replace(config, stop_at_comm_cost=1e9), tmp_path / "cheap")
    cheap.train(progress=False)
    first = read_rows(tmp_path / "cheap" / "log.csv")
    assert [r["episodes"] for r in first] == ["4"] and cheap.stopped_at_success
    first_c = float(first[0]["eval_comm_cost"])
    assert first_c > 0 and cheap.best_comm_cost == pytest.approx(first_c)

    # A ceiling below every validated C: never stopped, to the episode budget.
    strict = Trainer(dataclasses.replace(config, stop_at_comm_cost=1e-6), tmp_path / "strict")
    strict.train(progress=False)
    rows = read_rows(tmp_path / "strict" / "log.csv")
    assert len(rows) == 4 and not strict.stopped_at_success
    assert min(float(r["eval_comm_cost"]) for r in rows) > 1e-6
    resumed = Trainer(strict.config, tmp_path / "strict")
    resumed.load_checkpoint(tmp_path / "strict" / "checkpoint.pt")
    assert resumed.best_comm_cost == strict.best_comm_cost is not None
    meta = json.loads((tmp_path / "cheap" / "policy" / "policy.json").read_text())
    assert how_it_ended(tmp_path / "cheap")["ended"] == "validation success >= 0.5 and C <= 1e+09"
    assert meta["train_config"]["stop_at_comm_cost"] == 1e9


def test_validating_in_the_graph_setting_counts_the_worse_of_the_two(tmp_path):
    """``validate_graph_setting``: each validation also runs the graph's setting (the world
    drawn, the measurement exact) on the same validation seeds; the success that ranks and
    stops is the lower of the two, E/C/return the mean over both, and the graph's half is in
    the log and the policy files. Only randomized pushing has that setting."""
    from et_core.evaluate import VALIDATION_SEED_BASE, evaluate
    from et_core.tasks.pushing.randomization import world_randomization_only

    config = tiny_config(
        task="pushing-dr",
        validate_graph_setting=True,
        total_episodes=4,
        eval_every_episodes=4,
        checkpoint_every_episodes=4,
        learning_starts=1000,  # no update: the weights validated are the initial ones
        # A radius the nominal goal (2.5 m away) is inside and the drawn goals mostly not.
        task_overrides={**TINY, "success_radius_m": 2.6},
        maddpg=MADDPGConfig(batch_size=32, buffer_size=2000, hidden=16, layers=2),
    )
    trainer = Trainer(config, tmp_path)
    trainer.train(progress=False)
    task = trainer.evaluate(4)
    graph = evaluate(
        trainer.policy(),
        world_randomization_only(trainer.task_config),
        "event",
        4,
        seed_base=VALIDATION_SEED_BASE,
        dtype=torch.float32,
    )
    assert graph.success_rate != task.success_rate  # the two settings differ here
    row = read_rows(tmp_path / "log.csv")[-1]
    assert float(row["eval_success"]) == min(task.success_rate, graph.success_rate)
    assert float(row["eval_graph_success"]) == graph.success_rate
    assert float(row["eval_comm_cost"]) == pytest.approx(
        (task.mean_comm_cost + graph.mean_comm_cost) / 2
    )
    meta = json.loads((tmp_path / "policy" / "policy.json").read_text())
    assert meta["validation"]["episodes"] == 8
    assert meta["validation_graph_setting"]["success_rate"] == graph.success_rate
    assert meta["train_config"]["validate_graph_setting"] is True
    # Without it nothing changes: one setting, no graph column, no graph validation.
    plain = Trainer(dataclasses.replace(config, validate_graph_setting=False), tmp_path / "p")
    plain.train(progress=False)
    assert read_rows(tmp_path / "p" / "log.csv")[-1]["eval_graph_success"] == ""
    assert "validation_graph_setting" not in json.loads(
        (tmp_path / "p" / "policy" / "policy.json").read_text()
    )
    with pytest.raises(ValueError, match="validate_graph_setting: only for pushing"):
        Trainer(tiny_config(validate_graph_setting=True), tmp_path / "t")


def test_checkpoint_without_replay_buffer_is_refused(tmp_path):
    trainer = Trainer(tiny_config(total_episodes=4), tmp_path)
    trainer.train(progress=False)
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    del state["buffer"]
    torch.save(state, tmp_path / "old.pt")
    with pytest.raises(ValueError, match="no replay buffer"):
        Trainer(tiny_config(total_episodes=8), tmp_path).load_checkpoint(tmp_path / "old.pt")


def test_log_reports_throughput_and_replay_ratio(tmp_path):
    config = tiny_config(total_episodes=12, updates_per_step=2.0)
    trainer = Trainer(config, tmp_path)
    trainer.train(progress=False)
    rows = read_rows(tmp_path / "log.csv")
    assert all(float(r["env_steps_per_s"]) > 0 for r in rows)
    assert float(rows[0]["updates_per_s"]) > 0  # updates start within the first batch
    # Updates from the 10th of 30 steps (40 transitions stored), 2 per step: 42 updates of 32
    # samples over 120 transitions.
    assert trainer.learner.updates == 42
    assert float(rows[-1]["replay_ratio"]) == pytest.approx(32 * 42 / 120, abs=1e-3)


def test_replay_buffer_rebuilds_the_observations_exactly():
    from et_core.maddpg import ReplayBuffer
    from et_core.tasks import make_env

    config = load_task_config("pushing", {"timing.episode_steps": 30})
    env = make_env(config, 3, comm_mode="event")
    buffer = ReplayBuffer(
        200, 3, env.state_dim, env.action_dim, env.held_mask_shape, env.observation_from_state
    )
    generator = torch.Generator().manual_seed(0)
    obs = env.reset([0, 1, 2])
    seen = []
    for _ in range(30):
        actions = torch.rand(3, 3, env.action_dim, generator=generator) * 2 - 1
        state, mask = env.full_state(), env.held_mask
        result = env.step(actions)
        assert torch.equal(result.state, env.full_state())  # what the trainer stores
        buffer.add(state, mask, actions, result.reward, env.full_state(), env.held_mask, 0.99)
        seen.append((obs, result.obs))
        obs = result.obs
    assert bool((torch.stack([m for _, m in seen]) == -1).any())  # some fields masked
    everything = {k: t[:90] for k, t in buffer.tensors.items()}
    rebuilt = env.observation_from_state(everything["state"], everything["mask"])
    rebuilt_next = env.observation_from_state(everything["next_state"], everything["next_mask"])
    assert torch.equal(rebuilt, torch.cat([o for o, _ in seen]))
    assert torch.equal(rebuilt_next, torch.cat([n for _, n in seen]))


def test_binary_gate_samples_requests_with_the_logits_probability():
    from et_core.maddpg import sample_gate

    logits = torch.tensor([-3.0, 0.0, 2.0]).repeat(20_000, 1).requires_grad_()
    sample = sample_gate(logits, torch.Generator().manual_seed(1))
    assert set(sample.detach().unique().tolist()) == {-1.0, 1.0}
    rate = (sample > 0).float().mean(dim=0)
    assert torch.allclose(rate, torch.sigmoid(logits[0].detach()), atol=0.01)
    sample.sum().backward()  # straight-through: the relaxed sample's gradient reaches the logits
    assert bool((logits.grad > 0).all())


def test_binary_gate_leaves_the_run_time_policy_eqs_2_to_4():
    """Trained with sampled requests, the deterministic policy requests exactly where its logit
    is positive: w = [c > 0], z = [d > 0] of eqs. (2)-(3), masking as eq. (4)."""
    from et_core.comm import receive_mask
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 64, comm_mode="event")
    torch.manual_seed(0)
    learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, LEARNING)
    obs = env.reset(list(range(64)))
    logits = learner.actor.logits(obs).detach()
    actions = learner.act(obs, explore=False)
    c, d = env.split_comm(actions)
    expected = receive_mask(logits[..., 2:5], logits[..., 5:])
    assert torch.equal(receive_mask(c, d), expected)
    assert 0 < int(expected.sum()) < expected.numel()  # both decisions occur
    explored = learner.act(obs, torch.Generator().manual_seed(0), explore=True)
    assert set(explored[..., 2:].unique().tolist()) == {-1.0, 1.0}  # sampled, binary
    env.step(to_env(actions, env))
    assert torch.equal(env.held_mask, expected)


def test_exact_request_cost_is_the_rewards_request_term_with_its_gradient():
    """``exact_request_cost``: the learner's own-request reward is exactly the eq. (5) term of
    the environment's reward for the sampled requests (times the reward scale), and its
    gradient lowers every request logit."""
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 32, comm_mode="event")
    config = dataclasses.replace(LEARNING, exact_request_cost=True)
    lam = env.config.comm.penalty_lambda
    learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config, request_cost=lam)
    obs = env.reset(list(range(32)))
    actions, logits = learner._training_actions(
        learner.actor, obs, torch.Generator().manual_seed(0)
    )
    own = learner._own_request_reward(actions)  # (N, B)
    reward = env.step(to_env(actions.detach(), env)).reward  # (B, N)
    moved = torch.linalg.vector_norm(env.goal() - env.payload_position(), dim=-1)
    request_term = reward + moved.unsqueeze(1)
    assert torch.allclose(own.t().detach(), request_term * config.reward_scale, atol=1e-6)
    assert float(request_term.min()) < float(request_term.max()) <= 0.0  # requests vary
    (grad,) = torch.autograd.grad(own.sum(), logits)
    assert bool((grad[..., 2:] < 0).all()) and bool((grad[..., :2] == 0).all())
    off = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, LEARNING, request_cost=lam)
    assert bool((off._own_request_reward(actions) == 0).all())  # flag off: the paper's critic
    with pytest.raises(ValueError, match="exact_request_cost needs comm_gate='binary'"):
        dataclasses.replace(LEARNING, comm_gate="gaussian", exact_request_cost=True)


def test_the_actor_step_leaves_the_critics_gradients_to_the_critic_step():
    """The actor step differentiates through the critics but computes none of their weight
    gradients (the next critic step would discard them): after an update with an actor step the
    critics' gradients are exactly those of one without, the critics still train, and the
    actors get a gradient."""
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 1, comm_mode="event")
    batch = random_batch(env, 64)
    learners = []
    for delay in (1, 2):  # the first update makes an actor step with delay 1, none with 2
        torch.manual_seed(0)
        config = dataclasses.replace(LEARNING, policy_delay=delay, batch_size=64)
        learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config)
        learner.update(batch, torch.Generator().manual_seed(0))
        learners.append(learner)
    with_actor, without = learners
    for p, q in zip(with_actor.critic.parameters(), without.critic.parameters(), strict=True):
        assert p.requires_grad and p.grad is not None and torch.equal(p.grad, q.grad)
    assert all(p.grad is not None for p in with_actor.actor.parameters())
    assert all(p.grad is None for p in without.actor.parameters())


def test_bf16_autocast_learns_in_float32_with_bfloat16_products():
    """``bf16_autocast``: the update's products run in bfloat16 (so its result differs from
    float32's, and slightly), while the parameters and optimiser state stay float32 and the
    losses finite."""
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 1, comm_mode="event")
    batch = random_batch(env, 64)
    learners = []
    for bf16 in (False, True):
        torch.manual_seed(0)
        config = dataclasses.replace(LEARNING, batch_size=64, policy_delay=1, bf16_autocast=bf16)
        learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config)
        before = [p.detach().clone() for p in learner.critic.parameters()]
        losses = learner.update(batch, torch.Generator().manual_seed(0))
        assert all(torch.isfinite(torch.tensor(v)) for v in losses.values() if v is not None)
        assert all(p.dtype == torch.float32 for p in learner.critic.parameters())
        assert all(p.dtype == torch.float32 for p in learner.actor.parameters())
        assert any(not torch.equal(p, b) for p, b in zip(learner.critic.parameters(), before))
        learners.append(learner)
    fp32, bf16 = learners
    deltas = [
        (p - q).abs().max().item()
        for p, q in zip(fp32.critic.parameters(), bf16.critic.parameters(), strict=True)
    ]
    assert 0 < max(deltas) < 1e-2


def random_batch(env, size: int) -> dict[str, torch.Tensor]:
    """A replay minibatch of the env's shapes with seeded random contents."""
    generator = torch.Generator().manual_seed(1)
    n, a = 3, env.action_dim
    state = torch.rand(size, env.state_dim, generator=generator)
    next_state = torch.rand(size, env.state_dim, generator=generator)
    return {
        "obs": torch.rand(size, n, env.obs_dim, generator=generator),
        "next_obs": torch.rand(size, n, env.obs_dim, generator=generator),
        "state": state,
        "next_state": next_state,
        "actions": torch.rand(size, n, a, generator=generator) * 2 - 1,
        "rewards": torch.rand(size, n, generator=generator),
        "discounts": torch.full((size,), 0.99),
    }


def to_env(policy_actions, env):
    from et_core.policy import to_env_actions

    return to_env_actions(policy_actions, env)


def test_n_step_returns_in_the_buffer(tmp_path):
    """3-step targets: the stored return of step t is r_t + g r_t+1 + g^2 r_t+2 with g^3 on the
    value of s_t+3, truncated (and not bootstrapped) where the 10-step episode ends."""
    random_only = {"learning_starts": 10**6, "eval_every_episodes": 0, "total_episodes": 4}
    one = Trainer(tiny_config(**random_only), tmp_path / "one")
    one.train(progress=False)
    three_step = dataclasses.replace(LEARNING, n_step=3, gamma=0.9)
    three = Trainer(tiny_config(**random_only, maddpg=three_step), tmp_path / "three")
    three.train(progress=False)
    b, steps = 4, 10
    r = one.buffer.tensors["rewards"][: b * steps].view(steps, b, -1)
    states = one.buffer.tensors["state"][: b * steps].view(steps, b, -1)
    final = one.buffer.tensors["next_state"][b * (steps - 1) : b * steps]
    states = torch.cat([states, final.unsqueeze(0)])  # s_0 .. s_10
    got = {k: t[: b * steps].view(steps, b, *t.shape[1:]) for k, t in three.buffer.tensors.items()}
    for t in range(steps):
        expected = sum(0.9**k * r[t + k] for k in range(min(3, steps - t)))
        assert torch.allclose(got["rewards"][t], expected, atol=1e-6), t
        bootstrap = t + 3 < steps  # s_t+3 is not the end of the episode
        assert got["discounts"][t].tolist() == [pytest.approx(0.9**3 if bootstrap else 0.0)] * b
        assert torch.equal(got["next_state"][t], states[min(t + 3, steps)]), t


def test_every_recipe_is_a_valid_training_and_later_flags_win():
    from et_core.recipes import RECIPES, SOURCE_RECIPES
    from et_core.train import build_config, parse_args

    for name in RECIPES:
        config = build_config(parse_args(["--recipe", name, "--out", "unused"]))
        # <task>-<mode>, or <task>-<mode>-<variant> for a config variant (pushing-dr), and
        # <that>-source for a warm-start source.
        task, *variant = config.task.split("-")
        policy = name.removesuffix("-source") if name in SOURCE_RECIPES else name
        assert "-".join([task, config.comm_mode, *variant]) == policy
    pushing = build_config(parse_args(["--recipe", "pushing-event", "--out", "x"]))
    assert pushing.maddpg.comm_gate == "binary" and pushing.maddpg.twin_critics
    assert pushing.num_envs != TrainConfig().num_envs  # the recipe's value, not the default
    changed = build_config(
        parse_args(
            [
                "--recipe",
                "pushing-event",
                "--out",
                "x",
                "--seed",
                "7",
                "--no-twin-critics",
                "--batch-size",
                "64",
            ]
        )
    )
    assert (changed.seed, changed.maddpg.twin_critics, changed.maddpg.batch_size) == (7, False, 64)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--recipe", "pushing-nope"], "unknown recipe 'pushing-nope'; known: transport-event"),
        (["--task-overrides", "{bad"], "--task-overrides is not JSON"),
        (["--task-overrides", '{"nope.x": 1}'], "nope"),
        (["--comm-gate", "sometimes"], "comm_gate must be one of"),
        (["--n-step", "0"], "n_step must be >= 1"),
    ],
)
def test_bad_training_flags_give_one_line_and_exit_2(tmp_path, flags, message):
    result = subprocess.run(
        [sys.executable, "-m", "et_core.train", "--out", str(tmp_path / "run"), *flags],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_never_request_self_fixes_own_requests_off_everywhere(tmp_path):
    """The actor's c_ii is constant: no sampled, deterministic, saved or exported policy ever
    requests its own fields, and the numpy runtime computes the same actions."""
    import numpy as np
    from et_core.maddpg import MADDPG, sample_gate
    from et_core.policy import save_policy
    from et_core.runtime import load_runtime
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 64, comm_mode="event")
    config = MADDPGConfig(comm_gate="binary", never_request_self=True, hidden=16, layers=2)
    learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config)
    generator = torch.Generator().manual_seed(0)
    obs = env.reset(list(range(64))) * 3.0
    own = torch.arange(3)
    for _ in range(20):
        actions = learner.act(obs, generator, explore=True)
        assert torch.all(actions[:, own, 2 + own] == -1.0)
        others = actions[:, 0, 3:5]
        assert (others > 0).any() and (others < 0).any()  # the other requests still vary
        obs = env.step(actions).obs
    logits = learner.actor.logits(obs)
    gate = sample_gate(logits[..., 2:], generator)
    assert torch.all(gate[:, own, own] == -1.0)
    directory = save_policy(tmp_path / "p", learner.actor, env, "event", 16, 2, {})
    policy = load_policy(directory, env.config)
    assert policy.actor.never_request_self
    runtime = load_runtime(directory)
    rng = np.random.default_rng(1)
    for agent in range(3):
        x = rng.uniform(-2, 2, env.obs_dim)
        torch_u, torch_c, torch_d = policy.act_agent(agent, x)
        rt_u, rt_c, rt_d = runtime.act_agent(agent, x)
        assert torch_c[agent] == -1.0 and rt_c[agent] == -1.0
        for a, b in ((torch_u, rt_u), (torch_c, rt_c), (torch_d, rt_d)):
            assert np.allclose(a, b, atol=1e-6)


def test_select_by_return_keeps_the_cheaper_of_equally_successful_weights(tmp_path):
    """policy-best: with select_by='return' a tie on success goes to the higher eq. (5) return
    (the cheaper policy), with the default to the higher E."""
    from et_core.evaluate import EvalResult

    def result(e: float, ret: float) -> EvalResult:
        return EvalResult(10, 1.0, (0.7, 1.0), e, 0.0, 0.1, ret)

    for select_by, kept in (("performance", -70.0), ("return", -80.0)):
        trainer = Trainer(tiny_config(select_by=select_by), tmp_path / select_by)
        trainer._keep_if_best(result(-80.0, -85.0))  # costs little: return close to E
        trainer._keep_if_best(result(-70.0, -95.0))  # transports better, pays more
        best = json.loads((tmp_path / select_by / "policy-best" / "policy.json").read_text())
        assert best["validation"]["mean_performance"] == kept
    with pytest.raises(ValueError, match="select_by"):
        Trainer(tiny_config(select_by="luck"), tmp_path / "bad")


def test_penalty_warmup_ramps_lambda_in_training_only(tmp_path):
    """--penalty-warmup-episodes: lambda in the training reward (and the exact-cost learner's)
    rises linearly from 0 to the task's; the task config, hence validation, keeps its value."""
    config = tiny_config(
        penalty_warmup_episodes=8,
        maddpg=dataclasses.replace(
            tiny_config().maddpg, comm_gate="binary", exact_request_cost=True
        ),
    )
    trainer = Trainer(config, tmp_path)
    full = trainer.task_config.comm.penalty_lambda
    seen = []
    for episodes in (0, 4, 8, 12):
        trainer.episodes = episodes
        trainer._set_penalty_lambda()
        seen.append((trainer.env.penalty_lambda, trainer.learner.request_cost))
    assert seen == [(0.0, 0.0), (full / 2, full / 2), (full, full), (full, full)]
    # The reward pays the ramped lambda: with lambda 0 an all-requesting step costs nothing.
    env = trainer.env
    env.penalty_lambda = 0.0
    env.reset(list(range(env.batch_size)))
    everything = torch.ones(env.batch_size, env.num_agents, env.action_dim)
    free = env.step(everything).reward
    env.penalty_lambda = full
    env.reset(list(range(env.batch_size)))
    paid = env.step(everything).reward
    requests = env.num_agents + env.num_fields
    assert torch.allclose(free - paid, torch.full_like(free, full * requests))
    assert trainer.task_config.comm.penalty_lambda == full


def test_warm_start_acts_collects_the_first_transitions_with_the_warm_started_policy(tmp_path):
    """``warm_start_acts``: a warm-started run's first transitions (before ``learning_starts``)
    are its policy's exploring actions, not uniform random ones; without the flag, or without
    ``init_from``, they stay uniform random."""
    source_dir = tmp_path / "source"
    Trainer(tiny_config(total_episodes=4), source_dir).train(progress=False)
    init = str(source_dir / "checkpoint.pt")
    first_actions = {}
    for name, changes in {
        "policy": {"init_from": init, "warm_start_acts": True},
        "random": {"init_from": init},
        "fresh": {"warm_start_acts": True},
    }.items():
        trainer = Trainer(tiny_config(learning_starts=10_000, **changes), tmp_path / name)
        trainer.warm_start()
        obs = trainer.env.reset(list(range(4)))  # seed 0: the first batch's episode seeds
        noise = torch.Generator()
        noise.set_state(trainer.noise_generator.get_state())  # the draws run_batch will make
        expected = trainer.learner.act(obs, noise, explore=True)
        trainer.run_batch()
        stored = trainer.buffer.tensors["actions"][:4]
        first_actions[name] = stored
        assert torch.equal(stored, expected) == (name == "policy"), name
    assert not torch.equal(first_actions["random"], first_actions["policy"])


def test_request_logit_init_starts_the_team_informed():
    """request_logit_init sets the initial bias of every c, d output (of the actor and its
    target): with 3.0 about sigmoid(3) = 95% of the requests are sampled on, with the default
    about half; the control outputs keep PyTorch's initialisation."""
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    env = make_env(load_task_config("pushing"), 256, comm_mode="event")
    obs = env.reset(list(range(256)))
    shares = {}
    for init in (0.0, 3.0):
        torch.manual_seed(0)
        config = MADDPGConfig(comm_gate="binary", request_logit_init=init)
        learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config)
        actions = learner.act(obs, torch.Generator().manual_seed(0), explore=True)
        shares[init] = (actions[..., 2:] > 0).float().mean().item()
        bias = learner.target_actor.body.biases[-1]
        if init:
            assert torch.all(bias[..., 2:] == init)
            assert torch.all(bias[..., :2].abs() < 1.0)
    assert 0.3 < shares[0.0] < 0.7
    assert shares[3.0] > 0.9
    from et_core.train import parse_args  # the flag is generated from the field

    assert parse_args(["--out", "o", "--request-logit-init", "3"]).request_logit_init == 3.0


def test_warm_start_from_a_high_rate_run_keeps_its_control_and_values(tmp_path):
    """An event learner warm-started from a high-rate learner acts as it (same u), requests
    every field at first (request_logit_init > 0), and its critics give the source's Q
    whatever the requests; a checkpoint of another task is refused by shape."""
    from et_core.maddpg import MADDPG
    from et_core.tasks import make_env

    config = load_task_config("pushing")
    high_env = make_env(config, 8, comm_mode="high")
    event_env = make_env(config, 8, comm_mode="event")
    maddpg = MADDPGConfig(comm_gate="binary", twin_critics=True, request_logit_init=3.0)
    torch.manual_seed(0)
    high = MADDPG(3, high_env.obs_dim, high_env.state_dim, 2, 2, maddpg)
    torch.manual_seed(1)
    event = MADDPG(3, event_env.obs_dim, event_env.state_dim, event_env.action_dim, 2, maddpg)
    event.warm_start(high.state_dict())
    obs = torch.randn(16, 3, event_env.obs_dim)
    for actor, source in ((event.actor, high.actor), (event.target_actor, high.target_actor)):
        actions = actor(obs)
        assert torch.allclose(actions[..., :2], source(obs), atol=1e-6)
        assert torch.all(actions[..., 2:] > 0.99)  # tanh(3): every request on
    state = torch.randn(3, 16, event_env.state_dim)
    control = torch.rand(16, 3, 2) * 2 - 1
    requests = torch.where(torch.rand(16, 3, event_env.action_dim - 2) > 0.5, 1.0, -1.0)
    joint = torch.cat([control, requests], dim=-1).flatten(1).expand(3, -1, -1)
    q_event = event.critic(state, joint)
    q_high = high.critic(state, control.flatten(1).expand(3, -1, -1))
    assert torch.allclose(q_event, q_high, atol=1e-5)
    transport = load_task_config("transport")
    t_env = make_env(transport, 2, comm_mode="high")
    other = MADDPG(t_env.num_agents, t_env.obs_dim, t_env.state_dim, t_env.action_dim, 2, maddpg)
    with pytest.raises(ValueError, match="shape|state"):
        event.warm_start(other.state_dict())


def test_a_recipe_names_its_warm_start_by_the_runs_seed():
    """``{seed}`` in --init-from is this run's seed (the source run of the same seed)."""
    from et_core.train import parse_args

    args = parse_args(["--out", "o", "--seed", "2", "--init-from", "runs/a-s{seed}/checkpoint.pt"])
    assert args.init_from == "runs/a-s2/checkpoint.pt"
    assert parse_args(["--out", "o"]).init_from == ""


def test_the_event_dr_recipe_starts_from_the_high_dr_source_run_of_its_seed(tmp_path):
    """pushing-event-dr is warm-started from runs/pushing-high-dr-source-s<seed>/ (the recipe
    names its source: the high-rate -dr recipe ended at validation 0.45, not the shipped
    pushing-high-dr); reproduce trains sources first, says so when one is missing, and never
    ships a source."""
    from et_core.recipes import SOURCE_RECIPES, warm_start_source
    from et_core.reproduce import warm_start_args
    from et_core.train import build_config, parse_args

    assert warm_start_source("pushing-event-dr") == "pushing-high-dr-source"
    assert warm_start_source("pushing-event") == "pushing-high"
    assert warm_start_source("pushing-high-dr") is None
    assert SOURCE_RECIPES == ("pushing-high-dr-source",)
    config = build_config(parse_args(["--recipe", "pushing-event-dr", "--seed", "1", "--out", "x"]))
    assert config.init_from == "runs/pushing-high-dr-source-s1/checkpoint.pt"
    assert config.maddpg.never_request_self and config.maddpg.request_logit_init == 3.0
    assert config.warm_start_acts and config.maddpg.bf16_autocast
    assert config.task_overrides == {"comm.penalty_lambda": 0.03}
    assert (config.stop_at_success, config.stop_at_comm_cost) == (0.95, 400.0)
    source = build_config(parse_args(["--recipe", "pushing-high-dr-source", "--out", "x"]))
    shipped = build_config(parse_args(["--recipe", "pushing-high-dr", "--out", "x"]))
    assert source.stop_at_success == 0.45 and source.maddpg.bf16_autocast
    assert shipped.stop_at_success == 0.0 and not shipped.maddpg.bf16_autocast
    # Apart from its stop, precision and validation cadence the source is the shipped recipe.
    assert dataclasses.replace(source.maddpg, bf16_autocast=False) == shipped.maddpg
    assert source.total_episodes == shipped.total_episodes and source.num_envs == shipped.num_envs
    args = warm_start_args(tmp_path, "pushing-event-dr", 2, {})
    assert args == ["--init-from", str(tmp_path / "pushing-high-dr-source-s2" / "checkpoint.pt")]
    assert warm_start_args(tmp_path, "pushing-high-dr", 2, {}) == []
    result = subprocess.run(
        [sys.executable, "-m", "et_core.reproduce", "--policies", "pushing-event-dr",
         "--seeds", "0", "--runs", str(tmp_path), "--address", "unused", "--no-results"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert "add pushing-high-dr-source to --policies" in result.stderr


def test_a_run_without_a_validation_success_gives_up_and_stays_ended_when_resumed(tmp_path):
    """``--give-up-updates`` ends a run that has not had one validation success by then (10
    steps are too short for the transport here), keeps its weights and log, and a resume trains
    no further; a run whose validation succeeds (a 100 m success radius) goes on to its budget."""
    config = tiny_config(total_episodes=40, eval_every_episodes=4, give_up_updates=25)
    Trainer(config, tmp_path / "run").train(progress=False)
    rows = read_rows(tmp_path / "run" / "log.csv")
    assert all(float(r["eval_success"]) == 0.0 for r in rows)
    updates = [int(r["updates"]) for r in rows]
    assert updates[-1] >= 25 and updates[-2] < 25 and int(rows[-1]["episodes"]) < 40
    meta = json.loads((tmp_path / "run" / "policy" / "policy.json").read_text())
    assert meta["gave_up"] is True and meta["updates"] == updates[-1]
    resumed = Trainer(config, tmp_path / "run")
    resumed.load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert resumed.gave_up
    resumed.train(progress=False)
    assert len(read_rows(tmp_path / "run" / "log.csv")) == len(rows)
    succeeding = dataclasses.replace(config, task_overrides={**TINY, "success_radius_m": 100.0})
    Trainer(succeeding, tmp_path / "on").train(progress=False)
    assert len(read_rows(tmp_path / "on" / "log.csv")) == 10
    # --give-up-below: successes at or below the bar do not keep a run going.
    barred = dataclasses.replace(succeeding, give_up_below=1.0)
    Trainer(barred, tmp_path / "barred").train(progress=False)
    barred_rows = read_rows(tmp_path / "barred" / "log.csv")
    assert float(barred_rows[0]["eval_success"]) == 1.0 and len(barred_rows) < 10
