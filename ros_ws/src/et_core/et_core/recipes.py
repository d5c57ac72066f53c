"""Training recipes: the exact training flags behind each shipped policy, by name.

    python -m et_core.train --recipe pushing-event --seed 0 --out runs/pushing-event-s0

A recipe is the list of ``et_core.train`` flags for one policy name (``<task>-<comm mode>``,
or ``<task>-<comm mode>-<variant>`` for a config variant), or for a warm-start source that is
never shipped (``<policy>-source``, ``SOURCE_RECIPES``); flags given after it on the command
line override it. ``scripts/train_policies.sh`` and
``scripts/reproduce.py`` (Ray Tune) both train from here, so there is one source per recipe.
Every value not named here is the dataclass default (``TrainConfig``, ``MADDPGConfig``) or the
task's (``train.task_defaults``).
"""

from __future__ import annotations

import json
import re

# Pushing (Table II): 256 parallel episodes, four updates of 256 samples per parallel step
# (replay ratio 4: each stored transition is sampled 4 times on average; minibatch 256 runs
# 3x the updates per second of 1024), 3-step returns, clipped double Q with delayed actors,
# binary request gates, the target actor validated and shipped. 38,400 episodes: ~15 min of
# one core with two trainings side by side. See docs/experiments.md for the evidence.
_PUSHING = [
    "--num-envs", "256",
    "--updates-per-step", "4",
    "--batch-size", "256",
    "--buffer-size", "1000000",
    "--learning-starts", "51200",
    "--eval-every", "1280",
    "--eval-episodes", "200",
    "--checkpoint-every", "5120",
    "--threads", "1",
    "--twin-critics",
    "--target-noise", "0.2",
    "--policy-delay", "2",
    "--n-step", "3",
    "--actor-lr", "1e-3",
    "--critic-lr", "1e-3",
    "--comm-gate", "binary",
    "--ship-target-actor",
    "--episodes", "38400",
    "--max-wall-s", "1800",
]  # fmt: skip

# Pushing, fixed schedules low and none: the fast recipe with a quarter of the parallel episodes
# (64), so the same four updates per step replay each transition 16 times instead of 4. With
# no or rare communication the agents see each other only through the payload's motion, and
# at replay ratio 4 neither mode learned in 38,400 episodes (best seeds 0.23 and 0.00); at 16
# pushing-none reached validation success 1.0 after 9,000 episodes (docs/experiments.md).
# 19,200 episodes, at most 30 minutes of one core.
_PUSHING_FIXED = [*_PUSHING, "--num-envs", "64", "--episodes", "19200"]

# Transport (Table I): the recipe of the shipped transport policies (batch 256), 16 parallel
# episodes, 2 updates per step, 10 minutes of one core.
_TRANSPORT = [
    "--num-envs", "16",
    "--updates-per-step", "2",
    "--episodes", "100000",
    "--max-wall-s", "600",
    "--learning-starts", "5000",
    "--eval-every", "800",
    "--eval-episodes", "200",
    "--checkpoint-every", "800",
    "--threads", "1",
]  # fmt: skip

# Pushing with domain randomization (issue 9, config pushing-dr): the fixed-schedule recipe
# (64 parallel episodes, replay ratio 16, at most 30 minutes of one core). The shipped
# pushing-high-dr is this recipe's full run.
_PUSHING_DR = [*_PUSHING_FIXED, "--max-wall-s", "1800"]

# The event policy does not start from that full run but from a shorter one of its own,
# pushing-high-dr-source (a warm-start source: a checkpoint, never a shipped policy): the same
# recipe with bfloat16 products (``--bf16-autocast``, 1.09x the updates/s in training),
# validated every 640 episodes and ended at its first validation success >= 0.45 (seed 0 got
# there at 74.8k updates, 8,320 episodes). Trained from scratch the event policy settled for
# two robots pushing and one idle (success 0.65 on pushing-dr); warm-started it learns to find
# out who failed (2026-12-15), from a 0.75 source as well as from a 0.91 one (2026-12-20), and
# from a 0.45 one in fewer updates still: seed 0's event phase then needed 56.8k updates
# instead of 80.8k (131.6k for the chain instead of 173.6k) and asks more when a teammate
# fails (2026-12-21, commit a438b79; docs/experiments.md).
_HIGH_DR_SOURCE = [
    *_PUSHING_DR, "--bf16-autocast", "--eval-every", "640", "--stop-at-success", "0.45",
]  # fmt: skip

EVENT_DR_PENALTY_LAMBDA = 0.03
"""eq. (5)'s lambda of the pushing-event-dr recipe (the task YAML keeps the paper's 0.01)."""
# The event policy learns its request cost exactly (``--exact-request-cost``), never asks for
# its own fields, and starts from its seed's source with every request on
# (``--request-logit-init 3``). Its first 51,200 transitions are collected by the warm-started
# policy (``--warm-start-acts``): collected with uniform random actions, as for a fresh run,
# they taught the critics a random team's values and validation success fell from the
# source's 0.78 to 0.01 within 3k updates, then took ~80k to come back (2026-12-20). lambda
# rises from 0 over the first 2,560 episodes (``--penalty-warmup-episodes``) to 0.03: at 0.01
# seed 0 needed as many updates to reach 0.95 and stayed at C 489; at 0.03 it reached
# validation 0.98 at C 125. The run ends at the best validated weights with success >= 0.95
# and C <= 400 (the issue's targets), shipped by eq. (5)'s return (``--select-by return``).
# Validation runs in the ROS graph's setting too (``--validate-graph-setting``: the world drawn,
# the poses exact), and the lower success counts: the seed 0 shipped in commit a438b79 stopped
# at 0.985 on pushing-dr but was 0.95 there (it leans on the pose noise) and went 18/20 in the
# graph; seed 1 was 0.96 and 1.00 (shipped instead, commit c69ff50). Needs
# runs/pushing-high-dr-source-s<seed>/ first.
_EVENT_DR_WARM_START = [
    "--exact-request-cost",
    "--never-request-self",
    "--request-logit-init", "3",
    "--init-from", "runs/pushing-high-dr-source-s{seed}/checkpoint.pt",
    "--warm-start-acts",
    "--bf16-autocast",
    "--eval-every", "640",
    "--select-by", "return",
    "--task-overrides", json.dumps({"comm.penalty_lambda": EVENT_DR_PENALTY_LAMBDA}),
    "--penalty-warmup-episodes", "2560",
    "--stop-at-success", "0.95", "--stop-at-comm-cost", "400",
    "--validate-graph-setting",
]  # fmt: skip

# Pushing, event-triggered (Tables III, IV): the fast recipe, warm-started from the high-rate
# run of its seed as the -dr policy is (every request on at first), the request cost known
# exactly, no requests for one's own fields, and the checkpoint of the best eq. (5) return
# shipped (C weighs in at equal success). From scratch the best seeds reached success 0.99-1.0
# at C 222-272 with E -77 to -94, and seeds disagreed (one never learned); warm-started, seeds
# reach 1.000 with E -74 to -76 (as pushing-high) but at C 248-341 with the paper's lambda =
# 0.01: in our simulator a field is worth less than the transport it buys there (2026-12-17).
# lambda is eq. (5)'s price, which the paper set "by trial and error"; at 0.06 (0.03 was less
# steady on validation) the learned gate keeps a handful of requests per episode (C about 6)
# at the same success and E (docs/experiments.md, 2026-12-17). lambda rises from 0 over the
# first 9,600 episodes (``--penalty-warmup-episodes``): the team first polishes its pushing with
# every field free, then learns what a field costs; from the stopped high source it reaches
# validation 0.98 at C <= 130 in 4.4-6.1 min (2026-12-17, commit dcaffe8). It ends there
# (``--stop-at-comm-cost`` beside ``--stop-at-success``: the best validated weights at success
# >= 0.98 with C <= 130, the target and the paper's C): in the 2026-12-18 reproduction
# (commit af07ab4) the full 38,400 episodes took 19-22 min a seed and their later checkpoints
# were better only in C (4-13 instead of 9-78) and E by 1-3%.
# Needs runs/pushing-high-s<seed>/ first: about 8 + 5 minutes of one core.
# Pushing, full communication: the fast recipe, ended at its first validation success >= 0.98
# (``--stop-at-success``; validation seeds, never the evaluation ones). The curve up to there is
# the full run's (training is deterministic), so the stop only drops the minutes after it:
# 7.6 / 8.8 / 17.2 min instead of 19-45 for seeds 0 / 1 / 2, and the event run starts from it
# just as well (2026-12-17; docs/experiments.md).
_HIGH_STOP = ["--stop-at-success", "0.98"]

# Pushing, fixed schedules low and none: ended at their first validation success >= 0.98 as
# pushing-high is. The runs shipped on 2026-12-15 (30 minutes each) first validated >= 0.98 at
# 20 / 12 / 10 min (low, seeds 0 / 1 / 2) and 15 / 16 / 16 min (none), and every one of those
# checkpoints is a prefix of the shipped run (2026-12-17; docs/experiments.md).
# Validated every 320 episodes (5 parallel batches, 3,000 updates: pushing-high's cadence in
# updates; training does not depend on it) rather than every 1,280, so the stop comes when the
# curve gets there, not up to 12,000 updates later. And a seed that has had no validation
# success by 80,000 updates ends there (``--give-up-updates``): in the 2026-12-18 reproduction
# the seeds that learned first succeeded on validation at 32-56k updates, the two that never
# did (low and none, seed 2) were still at 0.00 after 128-152k updates and 30 minutes each.
# "Success" is a validation success rate above 0.25 (``--give-up-below``): in a later run that
# day a dead seed (none, seed 2) once had 4 of 200 validation episodes succeed (0.02), which
# kept it going to the 30-minute cap; over the 12 low / none runs of 2026-12-18 the seeds that
# learned were all at 0.5 or more by 69k updates, the dead ones at most 0.02 by 80k.
_FIXED_STOP = [
    *_HIGH_STOP, "--eval-every", "320", "--give-up-updates", "80000", "--give-up-below", "0.25",
]  # fmt: skip

EVENT_PENALTY_LAMBDA = 0.06
"""eq. (5)'s lambda of the pushing-event recipe (the task YAML keeps the paper's 0.01)."""
_EVENT_WARM_START = [
    "--exact-request-cost",
    "--never-request-self",
    "--request-logit-init", "3",
    "--init-from", "runs/pushing-high-s{seed}/checkpoint.pt",
    "--select-by", "return",
    "--task-overrides", json.dumps({"comm.penalty_lambda": EVENT_PENALTY_LAMBDA}),
    "--penalty-warmup-episodes", "9600",
    *_HIGH_STOP, "--stop-at-comm-cost", "130",
]  # fmt: skip
RECIPES: dict[str, list[str]] = {
    f"{task}-{mode}": ["--task", task, "--comm-mode", mode, *flags]
    for task, modes, flags in (
        ("transport", ("event", "high"), _TRANSPORT),
        ("pushing", ("high",), [*_PUSHING, *_HIGH_STOP]),
        ("pushing", ("low", "none"), [*_PUSHING_FIXED, *_FIXED_STOP]),
    )
    for mode in modes
} | {
    "pushing-event": ["--task", "pushing", "--comm-mode", "event", *_PUSHING,
                      *_EVENT_WARM_START],
    "pushing-event-dr": ["--task", "pushing-dr", "--comm-mode", "event", *_PUSHING_DR,
                         *_EVENT_DR_WARM_START],
    "pushing-high-dr": ["--task", "pushing-dr", "--comm-mode", "high", *_PUSHING_DR],
    "pushing-high-dr-source": ["--task", "pushing-dr", "--comm-mode", "high", *_HIGH_DR_SOURCE],
}  # fmt: skip
"""Recipe name -> ``et_core.train`` flags: the shipped policies' names, and the warm-start
sources (``SOURCE_RECIPES``)."""

SOURCE_RECIPES = tuple(name for name in RECIPES if name.endswith("-source"))
"""Recipes that train only a warm-start source for another recipe (its checkpoint), never a
shipped policy: those named ``<policy>-source``."""


def recipe_args(name: str) -> list[str]:
    """The flags of recipe ``name``; a ValueError naming the known recipes otherwise."""
    if name not in RECIPES:
        raise ValueError(f"unknown recipe {name!r}; known: {', '.join(RECIPES)}")
    return list(RECIPES[name])


_WARM_START = re.compile(r"runs/(?P<source>[\w.-]+)-s\{seed\}/checkpoint\.pt")


def warm_start_source(name: str) -> str | None:
    """The recipe whose run of the same seed recipe ``name`` starts from (its ``--init-from
    runs/<source>-s{seed}/checkpoint.pt``), or None: that run must be trained first."""
    args = recipe_args(name)
    if "--init-from" not in args:
        return None
    path = args[args.index("--init-from") + 1]
    match = _WARM_START.fullmatch(path)
    if match is None:
        raise ValueError(f"recipe {name}: --init-from {path} is not runs/<recipe>-s{{seed}}/...")
    return match["source"]
