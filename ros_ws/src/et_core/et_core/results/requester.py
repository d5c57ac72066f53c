"""Table IV's follow-up: who pays the event-triggered communication cost, and why the learned
requests are slow to change (evaluated here, on the pushing-event policy)."""

from __future__ import annotations

import json
import math

import torch

from et_core.config import TaskConfig
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.results.collect import Shipped
from et_core.results.format import table
from et_core.rollout import run_episodes
from et_core.tasks import make_env


def cost_by_requester(shipped: Shipped, config: TaskConfig, episodes: int = 200) -> list[str]:
    """Who pays the event-triggered C: received fields per episode by requesting agent, and how
    decided (or saturated) the learned requests are."""
    policy = load_policy(shipped.directory, config)
    env = make_env(config, episodes, comm_mode="event", dtype=torch.float64)
    seeds = range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes)
    actions: list[torch.Tensor] = []

    def recording(obs: torch.Tensor, env_) -> torch.Tensor:
        actions.append(policy(obs, env_))
        return actions[-1]

    masks = torch.stack(run_episodes(env, recording, seeds, record=True).masks)  # (T, B, N, N, L)
    comm = torch.stack(actions)[..., env.control_dim :]  # (T, B, N, N + L) in [-1, 1]
    saturated = (comm.abs() > 0.9).double().mean().item()
    maddpg = json.loads((shipped.directory / "policy.json").read_text())["maddpg"]
    noise = maddpg["comm_noise"]
    flip = 0.5 * math.erfc(0.9 / (noise * math.sqrt(2)))  # P(noise < -0.9) at a +-0.9 output
    # Binary gate: P(request) = sigmoid(logit), logit = atanh(a); how many decisions the
    # training-time sample still flips at least 5% of the time.
    logits = torch.atanh(comm.clamp(-1 + 1e-12, 1 - 1e-12))
    undecided = (torch.sigmoid(-logits.abs()) > 0.05).double().mean().item()
    n = config.num_agents
    total = masks.sum(dim=(0, 3, 4)).double().mean(dim=0)  # (N,) by requester
    own = torch.stack([masks[:, :, i, i].sum(dim=(0, -1)) for i in range(n)], -1).double()
    failed = config.failure.robot if config.failure.enabled else None
    fail_step = math.ceil(config.failure.time_s / config.timing.control_period_s - 1e-9)
    after = masks[fail_step:].sum(dim=(0, 3, 4)).double().mean(dim=0)
    rows = [
        [
            f"agent {i + 1}"
            + (f" (fails at t = {config.failure.time_s:g} s)" if i == failed else ""),
            f"{total[i]:.0f}",
            f"{own.mean(dim=0)[i]:.0f}",
            f"{total[i] - own.mean(dim=0)[i]:.0f}",
            f"{after[i]:.0f}",
        ]
        for i in range(n)
    ]
    # The price the policy was trained at (a recipe may override the YAML's, eq. 5).
    trained_lambda = shipped.metadata["task_config"]["comm"]["penalty_lambda"]
    return [
        (
            f"Who pays it (`{shipped.name}`, {episodes} evaluation episodes, fields received "
            "per episode by the requesting agent):"
        ),
        "",
        *table(
            [
                "requester",
                "C",
                "own fields (j = i)",
                "other agents' fields",
                f"from t = {config.failure.time_s:g} s on",
            ],
            rows,
        ),
        "",
        *(
            [
                (
                    f"The failed robot pays {after[failed] / max(after.sum(), 1e-9):.0%} of the "
                    "fields received after its actuator stops, though its requests no longer "
                    f"change the outcome: the penalty (lambda = {trained_lambda:g} "
                    "per requested agent or field) has not taught it to stop within our "
                    "training budget."
                ),
                "",
            ]
            # Only where there is something to pay: a share of a fraction of a field is noise.
            if failed is not None and after.sum() >= 1.0 and after[failed] > 0.5 * after.sum()
            else []
        ),
        (
            (
                f"How decided the learned requests are: with the binary gate (training samples "
                f"each request with P = sigmoid(logit)), {undecided:.0%} of the decisions over "
                "these episodes would still be flipped at least 5% of the time in training; at "
                "run time each is the deterministic [logit > 0] of eqs. (2)-(3)."
            )
            if maddpg.get("comm_gate") == "binary"
            else (
                f"Why it is slow to learn: {saturated:.0%} of the communication inputs c, d the "
                "actor outputs over these episodes have |a| > 0.9, where tanh's slope is below "
                f"0.19, and exploration noise of std {noise:g} moves such an output across 0 "
                f"with probability {flip:.1%} at most, so the critic rarely sees what dropping "
                "a request would save."
            )
        ),
        "",
    ]
