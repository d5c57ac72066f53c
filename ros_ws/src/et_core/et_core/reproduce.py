"""Reproduce the shipped policies: every recipe x seed trained by Ray Tune, the best seed on
validation shipped, the results page regenerated.

    source scripts/env.sh
    python scripts/reproduce.py                                   # 6 policies x seeds 0 1 2
    python scripts/reproduce.py --policies pushing-high pushing-event --seeds 0 1 2
    python scripts/reproduce.py --search '{"actor_lr": [1e-4, 3e-4]}' --no-ship   # a grid
    python scripts/reproduce.py --address HOST:6379               # an existing Ray cluster

Each trial is ``et_core.train --recipe NAME --seed S`` (plus the search point's flags) in its own
Ray worker with one CPU, writing ``runs/<name>-s<seed>[-<point>]/``; a trial whose checkpoint
exists resumes it, so an interrupted reproduction continues where it stopped (one interrupted by
SIGINT ships nothing: every trial must have ended well in this run, ``unfinished``). All trials run in
one Tune experiment, in an order (``schedule``) where the source runs start first, the
warm-started runs that need them last, and the longest budgets first in between; a warm-started
trial waits only for its own source run to finish (no barrier between waves). Locally Ray starts
in a network namespace of its own that has nothing but a loopback interface (``unshare -rn``; Ray's
servers bind every interface, and there the only one is 127.0.0.1), with no dashboard and no usage
reporting, ``--max-concurrent`` trainings at a time.
Then, per policy, the seed whose best checkpoint scored highest on the validation seeds (never
the evaluation seeds) is shipped with ``scripts/ship_policy.py`` (1000 evaluation episodes, every
seed reported in ``seeds.json``), and ``scripts/make_results.py`` regenerates docs/results.md.
The wall times go to ``policies/reproduce.json`` (shown on the results page); a reproduction run
again after a stop adds its time to the same total (``runs/reproduce-progress.json``).
``main`` is the command line (``scripts/reproduce.py``; ``python -m et_core.reproduce`` runs it
with the current directory as the repository).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Self

from et_core.recipes import RECIPES, SOURCE_RECIPES, warm_start_source

NETNS_ENV = "ET_REPRODUCE_NETNS"
"""Set (to 1) in the re-executed process that runs inside the loopback-only namespace."""


def bring_up_loopback() -> None:
    """``ip link set lo up`` without iproute2: a new network namespace starts with lo down."""
    import fcntl
    import socket
    import struct

    siocgifflags, siocsifflags, iff_up = 0x8913, 0x8914, 0x1
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        request = struct.pack("16sh", b"lo", 0)
        flags = struct.unpack("16sh", fcntl.ioctl(sock, siocgifflags, request))[1]
        fcntl.ioctl(sock, siocsifflags, struct.pack("16sh", b"lo", flags | iff_up))


def in_loopback_namespace(argv: list[str], command: list[str]) -> int:
    """Re-run this command line (``command``: how to start it, e.g. ``[python, script]``) with
    ``argv`` inside a new user + network namespace (loopback only); its rc."""
    command = ["unshare", "--map-root-user", "--net", *command, *argv]
    try:
        # Its own process group: a Ctrl-C at the terminal reaches only this process, which
        # passes it on once (Tune takes a second SIGINT as "kill the trials now").
        child = subprocess.Popen(command, env={**os.environ, NETNS_ENV: "1"}, process_group=0)
    except FileNotFoundError:
        print(
            "reproduce: `unshare` (util-linux) is needed to keep the local Ray cluster on "
            "loopback; install it or pass --address of a cluster",
            file=sys.stderr,
        )
        return 2
    # A SIGINT or SIGTERM to this process goes to the run inside (Tune stops its trials, which
    # keep their checkpoints); this one waits for it and exits with its code, not a traceback.
    previous = {
        signum: signal.signal(signum, lambda signum, frame: child.send_signal(signum))
        for signum in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        return child.wait()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def trial_dir(runs: Path, name: str, seed: int, point: dict[str, Any]) -> Path:
    """``runs/<name>-s<seed>`` (plus ``-<key>=<value>`` per search key)."""
    tag = "".join(f"-{key}={value}" for key, value in sorted(point.items()))
    return runs / f"{name}-s{seed}{tag}"


def source_checkpoint(runs: Path, name: str, seed: int, point: dict[str, Any]) -> Path | None:
    """The checkpoint recipe ``name`` starts from when it is warm-started (its recipe names
    ``runs/<source>-s{seed}``; here the source run is its trial directory under ``runs``)."""
    source = warm_start_source(name)
    return None if source is None else trial_dir(runs, source, seed, point) / "checkpoint.pt"


def warm_start_args(runs: Path, name: str, seed: int, point: dict[str, Any]) -> list[str]:
    """``--init-from`` the source run's checkpoint when recipe ``name`` is warm-started."""
    checkpoint = source_checkpoint(runs, name, seed, point)
    return [] if checkpoint is None else ["--init-from", str(checkpoint)]


DONE_FILE = "trial-done.json"
"""Written into a trial's run directory when its trial ends: ``{"invocation", "failed",
"started_unix_s", "ended_unix_s"}``; a warm-started trial of the same invocation waits for its
source's."""


def recipe_flags(name: str) -> argparse.Namespace:
    """Recipe ``name``'s training flags resolved as its trial resolves them
    (``et_core.train.parse_args``: later flags win, unset ones take the dataclass defaults)."""
    from et_core import train

    return train.parse_args(["--recipe", name, "--out", ""])


def expected_wall_s(name: str) -> float:
    """Recipe ``name``'s wall budget (its ``--max-wall-s``; 0 if it has none)."""
    return float(recipe_flags(name).max_wall_s)


LIGHT_NEIGHBOUR_MAX_ENVS = 16
"""A recipe with at most this many parallel episodes (the transport ones) is a light neighbour:
beside it a 64-episode pushing training keeps its pace (97 updates/s, as alone). Beside a
256-episode pushing training (pushing-high) the same training drops to 73, beside pushing-low
to 74 and beside another pushing-none to 79-84: two pushing updates on the two cores slow each
other, a transport one does not (2026-12-20, docs/benchmarks.md)."""


def is_light_neighbour(name: str) -> bool:
    """Whether recipe ``name`` trains few enough parallel episodes to leave its neighbour's
    pace alone (:data:`LIGHT_NEIGHBOUR_MAX_ENVS`)."""
    return recipe_flags(name).num_envs <= LIGHT_NEIGHBOUR_MAX_ENVS


def schedule(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The trials in the order Tune starts them (first in, first out), in four groups, each
    with the longest wall budget first (so the short runs fill the ends):

    1. the source runs of the warm-start chains;
    2. the independent runs that are light neighbours (:func:`is_light_neighbour`): they run
       beside the sources and then beside the warm-started runs;
    3. the warm-started runs (the shallower in a chain first);
    4. the other independent runs, which end the set side by side. These are the 64-episode
       fixed schedules, whose time to target is the tightest: in the 2026-12-18 reproduction
       they started right after the sources and ran beside pushing-high at 65-72 updates/s;
       beside each other they run at about 80.

    A warm-started trial's source has then been started before it and before the light runs,
    so a slot rarely sits waiting for one (2026-12-18: pushing-event seed 2 held a core idle
    for 5 minutes when the warm-started runs came right after the sources); and since every
    source comes before the runs that start from it, waiting cannot deadlock with any number
    of concurrent slots."""
    sources = {t["after"] for t in trials if t["after"]}

    def depth(name: str) -> int:
        source = warm_start_source(name)
        return 0 if source is None else 1 + depth(source)

    def key(trial: dict[str, Any]) -> tuple[int, int, float]:
        name = trial["name"]
        if trial["after"] is not None:
            group = 2
        elif name in sources:
            group = 0
        else:
            group = 1 if is_light_neighbour(name) else 3
        return (group, depth(name), -expected_wall_s(name))

    return sorted(trials, key=key)  # stable: --policies and --seeds order within a key


def ended_in(run: Path, invocation: str) -> dict[str, Any] | None:
    """The ``DONE_FILE`` record of ``run`` if its trial ended in ``invocation``, else None."""
    done = run / DONE_FILE
    if not done.exists():
        return None
    record = json.loads(done.read_text())
    return record if record["invocation"] == invocation else None


def wait_for_source(config: dict[str, Any], poll_s: float = 5.0) -> None:
    """Block until the source run of a warm-started trial has ended in this invocation; a
    RuntimeError if it failed."""
    if not config["after"]:
        return
    source = Path(config["source_checkpoint"]).parent
    while (record := ended_in(source, config["invocation"])) is None:
        time.sleep(poll_s)
    if record["failed"]:
        raise RuntimeError(f"source run {source} failed")


def unfinished(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The trials that did not end well in their invocation: no ``DONE_FILE`` of it, or a
    failed one. (Tune, interrupted by SIGINT, stops its trials and returns without an error.)"""
    records = [ended_in(Path(t["out"]), t["invocation"]) for t in trials]
    return [t for t, record in zip(trials, records) if record is None or record["failed"]]


def train_trial(param: dict[str, Any]) -> None:
    """One Ray Tune trial (``param["trial"]``: name, seed, point, out, extra, after,
    source_checkpoint, invocation): wait for the source run if it is warm-started, train a
    recipe at a seed, reporting every log row to Tune, and write ``DONE_FILE``."""
    import torch
    from ray import tune

    from et_core import train

    config = param["trial"]
    torch.set_num_threads(1)
    out = Path(config["out"])
    wait_for_source(config)
    started = time.time()
    argv = ["--recipe", config["name"], "--seed", str(config["seed"]), "--out", str(out)]
    for key, value in config["point"].items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    argv += list(config["extra"]) + ["--no-progress"]
    if (out / "checkpoint.pt").exists():
        argv.append("--resume")
    args = train.parse_args(argv)

    def report(row: dict[str, Any]) -> None:
        tune.report({k: v for k, v in row.items() if isinstance(v, (int, float))})

    def mark(failed: bool) -> None:
        out.mkdir(parents=True, exist_ok=True)
        record = {
            "invocation": config["invocation"],
            "failed": failed,
            "started_unix_s": started,  # after the wait for the source run
            "ended_unix_s": time.time(),
        }
        (out / DONE_FILE).write_text(json.dumps(record) + "\n")

    try:
        train.run(args, on_row=report)
    except BaseException:
        mark(failed=True)
        raise
    mark(failed=False)


PROGRESS_FILE = "reproduce-progress.json"
"""In ``--runs``: the trial set of the last reproduction, how often the command ran on it and
the training wall time those runs have spent on it so far (``TrainingClock``)."""


class TrainingClock:
    """The training wall time of a trial set over every run of the command, kept in
    ``runs/PROGRESS_FILE``: a reproduction stopped (its machine shut down) and run again resumes its
    trials, so its wall time is the sum over its runs. The file is written when a run starts,
    every ``every_s`` while it trains (a thread), and when it ends, so a run that is killed
    keeps the time it spent up to the last write. A different trial set starts from zero.

        with TrainingClock(runs, trials) as clock:
            ...  # train
        clock.elapsed_s, clock.total_s, clock.invocations
    """

    def __init__(self, runs: Path, trials: list[dict[str, Any]], every_s: float = 30.0) -> None:
        self.path = runs / PROGRESS_FILE
        key = sorted(t["out"] for t in trials)
        record = json.loads(self.path.read_text()) if self.path.exists() else {}
        if record.get("trials") != key:
            record = {"trials": key, "train_wall_s": 0.0, "invocations": 0}
        record["invocations"] += 1
        self.record = record
        self.before_s = float(record["train_wall_s"])
        self.every_s = every_s
        self.start = time.perf_counter()
        self.end: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, daemon=True)

    @property
    def elapsed_s(self) -> float:
        """This run's training time so far [s]."""
        return (self.end if self.end is not None else time.perf_counter()) - self.start

    @property
    def total_s(self) -> float:
        """The trial set's training time over all runs of the command [s]."""
        return self.before_s + self.elapsed_s

    @property
    def invocations(self) -> int:
        return int(self.record["invocations"])

    def write(self) -> None:
        self.record["train_wall_s"] = round(self.total_s, 1)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.record, indent=2) + "\n")
        tmp.replace(self.path)  # a kill mid-write leaves the previous total

    def _tick(self) -> None:
        while not self._stop.wait(self.every_s):
            self.write()

    def __enter__(self) -> Self:
        self.start = time.perf_counter()
        self.write()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.end = time.perf_counter()
        self.write()


def best_on_validation(run_dirs: list[Path]) -> Path:
    """The run whose best checkpoint (``policy-best/``) scored highest on validation: success,
    then E (the trainer's own ranking)."""

    def score(run: Path) -> tuple[float, float]:
        path = run / "policy-best" / "policy.json"
        if not path.exists():
            return (-1.0, -float("inf"))
        validation = json.loads(path.read_text())["validation"]
        return (validation["success_rate"], validation["mean_performance"])

    return max(run_dirs, key=score)


def write_record(path: Path, record: dict[str, Any]) -> bool:
    """Write this reproduction's ``record`` (its wall times) to ``path`` unless ``path`` holds
    the record of a reproduction that covered policies this one did not: re-training part of
    the set must not replace the set's one-command total (the results page then names the
    re-shipped policies, and their minutes are in their seeds.json). Returns whether written."""
    if path.exists():
        previous = json.loads(path.read_text())
        left_out = sorted(set(previous.get("policies", [])) - set(record["policies"]))
        if left_out:
            print(
                f"reproduce: {path} keeps the record of the reproduction that also trained "
                f"{', '.join(left_out)}; this one's minutes are in each policy's seeds.json",
                file=sys.stderr,
            )
            return False
    path.parent.mkdir(parents=True, exist_ok=True)  # nothing shipped yet: only sources trained
    path.write_text(json.dumps(record, indent=2) + "\n")
    return True


def ship_all(
    args: argparse.Namespace,
    trials: list[dict[str, Any]],
    runs: Path,
    record: dict[str, Any],
    root: Path,
) -> None:
    """Ship every policy from its trained seeds (best on validation) with the repository
    ``root``'s ``scripts/ship_policy.py``, write ``reproduce.json`` and regenerate the results
    page (``scripts/make_results.py``)."""
    ship_start = time.perf_counter()
    # A warm-start source (pushing-high-dr-source) is a checkpoint for another run, not a policy.
    names = [
        n for n in args.policies if n not in SOURCE_RECIPES and any(t["name"] == n for t in trials)
    ]
    for name in names:
        run_dirs = [Path(t["out"]) for t in trials if t["name"] == name]
        best = best_on_validation(run_dirs)
        others = [str(r) for r in run_dirs if r != best]
        ship = [sys.executable, str(root / "scripts" / "ship_policy.py"), str(best), name]
        ship += ["--episodes", str(args.episodes), "--policies-dir", args.policies_dir]
        subprocess.run([*ship, "--seed-runs", *others], check=True)
    record["ship_wall_s"] = round(time.perf_counter() - ship_start, 1)
    record["policies"] = names
    record["seeds"] = args.seeds
    # Each training's own wall time [s] (its trainer's clock).
    record["runs"] = {
        t["out"].rsplit("/", 1)[-1]: json.loads(
            (Path(t["out"]) / "policy" / "policy.json").read_text()
        )["wall_time_s"]
        for t in trials
        if (Path(t["out"]) / "policy" / "policy.json").exists()
    }
    write_record(Path(args.policies_dir) / "reproduce.json", record)
    if not args.no_results:
        results = [sys.executable, str(root / "scripts" / "make_results.py")]
        results += ["--policies", args.policies_dir, "--runs", str(runs)]
        subprocess.run([*results, "--episodes", str(args.episodes)], check=True)


def main(
    argv: list[str] | None = None,
    *,
    root: Path | None = None,
    command: list[str] | None = None,
) -> int:
    """The reproduction's command line. ``root`` is the repository (default: the current
    directory): ``--runs`` and ``--policies-dir`` default under it, and its scripts ship the
    policies and write the results page. ``command`` starts this command line again (inside the
    loopback-only namespace; default ``python -m et_core.reproduce``). 0: done; 1: a trial
    failed; 2: a bad ``--search`` or no ``unshare``."""

    root = Path.cwd() if root is None else root
    command = [sys.executable, "-m", "et_core.reproduce"] if command is None else command
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=list(RECIPES), choices=list(RECIPES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument(
        "--search",
        default="{}",
        help='JSON grid of MADDPG/train flags, e.g. {"actor_lr": [1e-4, 3e-4]}',
    )
    parser.add_argument("--address", default=None, help="Ray cluster address (default: local)")
    parser.add_argument("--max-concurrent", type=int, default=2, help="trainings at a time")
    parser.add_argument("--runs", default=str(root / "runs"), help="run directories go here")
    parser.add_argument("--policies-dir", default=str(root / "policies"))
    parser.add_argument("--no-ship", action="store_true", help="train only")
    parser.add_argument(
        "--ship-only",
        action="store_true",
        help="no training: ship from the trials' run directories that have a policy",
    )
    parser.add_argument(
        "--no-results", action="store_true", help="ship, but do not regenerate docs/results.md"
    )
    parser.add_argument("--episodes", type=int, default=1000, help="evaluation episodes")
    parser.add_argument(
        "--train-args",
        default="",
        help="extra et_core.train flags for every trial (after the recipe), e.g. for a smoke run",
    )
    raw_argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(raw_argv)
    if not args.address and not args.ship_only and os.environ.get(NETNS_ENV) != "1":
        return in_loopback_namespace(raw_argv, command)
    try:
        search = json.loads(args.search)
        if not isinstance(search, dict) or not all(isinstance(v, list) for v in search.values()):
            raise ValueError("want an object of lists")
    except ValueError as error:
        print(f"reproduce: --search is not a JSON grid ({error})", file=sys.stderr)
        return 2
    points = [dict(zip(search, values)) for values in itertools.product(*search.values())]
    runs = Path(args.runs).resolve()
    runs.mkdir(parents=True, exist_ok=True)

    invocation = f"{time.time_ns()}-{os.getpid()}"  # this command's trials, not a past one's
    trials = [
        {
            "name": name,
            "seed": seed,
            "point": point,
            "out": str(trial_dir(runs, name, seed, point)),
            "extra": shlex.split(args.train_args) + warm_start_args(runs, name, seed, point),
            # The source run this trial waits for: only one trained by this command (a
            # source outside --policies is already trained: its checkpoint is checked below).
            "after": warm_start_source(name) if warm_start_source(name) in args.policies else None,
            "source_checkpoint": str(source_checkpoint(runs, name, seed, point) or ""),
            "invocation": invocation,
        }
        for name in args.policies
        for seed in args.seeds
        for point in points
    ]
    for trial in trials:
        source, checkpoint = warm_start_source(trial["name"]), trial["source_checkpoint"]
        if source and source not in args.policies and not Path(checkpoint).exists():
            print(
                f"reproduce: {trial['name']} starts from {source}'s run of seed "
                f"{trial['seed']} ({checkpoint}): add {source} to --policies",
                file=sys.stderr,
            )
            return 2
    if args.ship_only:
        done = [t for t in trials if (Path(t["out"]) / "policy-best" / "policy.json").exists()]
        record = {"train_wall_s": None, "trials": len(done), "ship_only": True}
        ship_all(args, done, runs, record, root)
        return 0

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage reports leave the machine
    import ray
    from ray import tune

    if args.address:
        ray.init(address=args.address)
    else:
        bring_up_loopback()  # the namespace's only interface; the node's address is 127.0.0.1
        ray.init(
            num_cpus=args.max_concurrent,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            configure_logging=False,
            log_to_driver=False,
        )
    clock = TrainingClock(runs, trials)
    with clock:
        tuner = tune.Tuner(
            tune.with_resources(train_trial, {"cpu": 1}),
            param_space={"trial": tune.grid_search(schedule(trials))},
            tune_config=tune.TuneConfig(max_concurrent_trials=args.max_concurrent),
            run_config=tune.RunConfig(name="reproduce", storage_path=str(runs / "ray"), verbose=1),
        )
        failed = [r for r in tuner.fit() if r.error is not None]
    train_wall_s = clock.elapsed_s
    ray.shutdown()
    for result in failed:
        print(f"reproduce: trial failed: {result.error}", file=sys.stderr)
    left = unfinished(trials)
    if left and not failed:
        print(
            f"reproduce: {len(left)} of {len(trials)} trainings did not finish (interrupted): "
            "nothing shipped; the same command resumes them",
            file=sys.stderr,
        )
        return 1
    total_wall_s, invocations = clock.total_s, clock.invocations
    record: dict[str, Any] = {
        "train_wall_s": round(total_wall_s, 1),
        "invocations": invocations,
        "trials": len(trials),
    }
    if not args.no_ship and not failed:
        ship_all(args, trials, runs, record, root)
    print(
        f"reproduce: {len(trials)} trainings in {train_wall_s / 60:.1f} min"
        + (f" ({total_wall_s / 60:.1f} min over {invocations} runs)" if invocations > 1 else "")
        + (f", {len(failed)} failed" if failed else "")
    )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
