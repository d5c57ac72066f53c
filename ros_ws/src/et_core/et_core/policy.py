"""Trained policies as files: the actor's weights plus a JSON sidecar, loadable without the trainer.

A policy directory holds ``actor.pt`` (a ``state_dict`` of :class:`et_core.networks.Actor`) and
``policy.json`` (format version, task, team size, observation and action layout, bounds,
communication mode, provenance and evaluation results, and the SHA-256 of ``actor.pt``). The
agent node loads it with :func:`load_policy`, which refuses a file of another task, team size or
layout, or one whose weights do not match the recorded hash, with a message naming the problem.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from et_core import modes
from et_core.config import TaskConfig
from et_core.layout import PolicyError, agent_decision
from et_core.networks import Actor, scale_control
from et_core.runtime import file_sha256, write_runtime_of_actor
from et_core.tasks import make_env
from et_core.tasks.base import TaskEnv

POLICY_FORMAT_VERSION = 1
ACTOR_FILE = "actor.pt"
METADATA_FILE = "policy.json"


def policy_action_dim(env: TaskEnv, comm_mode: str) -> int:
    """Actor output size: u (2) plus c (N) and d (L) when the policy chooses its communication."""
    return env.action_dim if modes.comm_mode(comm_mode).learned else env.control_dim


# A loaded policy acts in float64. In float32 the same observation gives outputs that differ by
# up to 1e-4 between a batch of 1 (the agent node) and a batch of B (the offline evaluation):
# different GEMM kernels round differently, and an event-triggered policy sitting near its
# thresholds c, d = 0 then requests other fields, so the two runs diverge. In float64 they
# agree to 1e-13. Training keeps float32; the weights are the same, only the arithmetic is exact.
INFERENCE_DTYPE = torch.float64


def to_env_actions(policy_actions: torch.Tensor, env: TaskEnv) -> torch.Tensor:
    """``(B, N, Ap)`` actor outputs in [-1, 1] -> ``(B, N, A)`` env actions (u in SI units).

    Fixed-schedule policies output only u; their communication inputs are ignored by the env
    and filled with -1.
    """
    u = scale_control(policy_actions[..., : env.control_dim], env._u_low, env._u_high)
    if policy_actions.shape[-1] == env.action_dim:
        comm = policy_actions[..., env.control_dim :]
    else:
        comm = -torch.ones(
            *policy_actions.shape[:-1],
            env.num_agents + env.num_fields,
            dtype=policy_actions.dtype,
            device=policy_actions.device,
        )
    return torch.cat([u, comm], dim=-1)


def layout_metadata(env: TaskEnv, comm_mode: str) -> dict[str, Any]:
    """The observation/action layout a policy was trained with (checked again at load time)."""
    low, high = env.control_bounds()
    return {
        "task": env.config.task,
        "num_agents": env.num_agents,
        "comm_mode": comm_mode,
        "obs_dim": env.obs_dim,
        "action_dim": policy_action_dim(env, comm_mode),
        "broadcast": list(env.broadcast_labels),
        "fields": list(env.field_layout.names),
        "field_sizes": list(env.field_layout.sizes),
        "observation_layout": "[b, own fields (D), O_i (N x D, -1 where not received)]",
        "action_layout": (
            "[u (2), c (N), d (L)]" if modes.comm_mode(comm_mode).learned else "[u (2)]"
        ),
        "control_low": low.tolist(),
        "control_high": high.tolist(),
    }


def save_policy(
    directory: str | Path,
    actor: Actor,
    env: TaskEnv,
    comm_mode: str,
    hidden: int,
    layers: int,
    extra: dict[str, Any],
) -> Path:
    """Write ``actor.pt`` and ``policy.json`` into ``directory``; returns the directory."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    actor_path = directory / ACTOR_FILE
    torch.save({k: v.detach().cpu() for k, v in actor.state_dict().items()}, actor_path)
    metadata = {
        "format_version": POLICY_FORMAT_VERSION,
        **layout_metadata(env, comm_mode),
        "network": {
            "hidden": hidden,
            "layers": layers,
            "activation": "relu",
            "output": "tanh",
            "never_request_self": actor.never_request_self,
        },
        "actor_sha256": file_sha256(actor_path),
        **extra,
    }
    (directory / METADATA_FILE).write_text(json.dumps(metadata, indent=2, sort_keys=False) + "\n")
    # The torch-free runtime a robot loads (et_core.runtime), from the same weights.
    write_runtime_of_actor(directory, actor, metadata)
    return directory


@dataclass
class LoadedPolicy:
    """A policy ready to act: ``policy(obs, env) -> env actions``."""

    actor: Actor
    metadata: dict[str, Any]

    @property
    def comm_mode(self) -> str:
        return self.metadata["comm_mode"]

    @torch.no_grad()
    def __call__(self, obs: torch.Tensor, env: TaskEnv) -> torch.Tensor:
        # A loaded policy is float64; the trainer's live actor (validation) stays float32.
        actions = self.actor(obs.to(self.actor.body.weights[0].dtype))
        return to_env_actions(actions.to(env.dtype), env)

    @torch.no_grad()
    def act_agent(self, agent: int, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One agent's decision from its own ``(obs_dim,)`` observation (the agent node's call).

        Returns ``u`` (2, SI units, within the trained bounds), ``c`` (N) and ``d`` (L); a
        fixed-schedule policy chooses no communication and returns -1 for c and d.
        """
        meta = self.metadata
        if obs.shape != (meta["obs_dim"],):
            raise ValueError(f"observation must have shape ({meta['obs_dim']},), got {obs.shape}")
        out = self.actor.forward_agent(agent, torch.as_tensor(obs, dtype=INFERENCE_DTYPE)[None])[0]
        return agent_decision(out.numpy(), meta)


def load_policy(directory: str | Path, task_config: TaskConfig | None = None) -> LoadedPolicy:
    """Load and validate a policy directory; with ``task_config``, also check it fits that task."""
    directory = Path(directory)
    meta_path, actor_path = directory / METADATA_FILE, directory / ACTOR_FILE
    if not meta_path.is_file() or not actor_path.is_file():
        raise PolicyError(f"{directory}: needs {METADATA_FILE} and {ACTOR_FILE}")
    try:
        metadata = json.loads(meta_path.read_text())
    except json.JSONDecodeError as error:
        raise PolicyError(f"{meta_path}: not valid JSON ({error})") from None
    if not isinstance(metadata, dict):
        raise PolicyError(f"{meta_path}: must hold a JSON object, got {type(metadata).__name__}")
    version = metadata.get("format_version")
    if version != POLICY_FORMAT_VERSION:
        raise PolicyError(
            f"{meta_path}: format_version {version!r}, this code reads {POLICY_FORMAT_VERSION}"
        )
    for key in ("task", "num_agents", "comm_mode", "obs_dim", "action_dim", "network"):
        if key not in metadata:
            raise PolicyError(f"{meta_path}: missing key {key!r}")
    if file_sha256(actor_path) != metadata.get("actor_sha256"):
        raise PolicyError(f"{actor_path}: SHA-256 differs from policy.json (corrupted or replaced)")
    if task_config is not None:
        env = make_env(task_config, 1, comm_mode=metadata["comm_mode"])
        expected = layout_metadata(env, metadata["comm_mode"])
        for key, value in expected.items():
            if metadata.get(key) != value:
                raise PolicyError(
                    f"{directory.name}: {key} is {metadata.get(key)!r} but the task "
                    f"'{task_config.task}' (N = {task_config.num_agents}) needs {value!r}"
                )
    network = metadata["network"]
    if not (
        isinstance(network, dict)
        and isinstance(network.get("hidden"), int)
        and isinstance(network.get("layers"), int)
    ):
        raise PolicyError(f"{meta_path}: 'network' needs integer 'hidden' and 'layers'")
    actor = Actor(
        metadata["num_agents"],
        metadata["obs_dim"],
        metadata["action_dim"],
        network["hidden"],
        network["layers"],
        never_request_self=bool(network.get("never_request_self", False)),
    )
    try:
        state = torch.load(actor_path, map_location="cpu", weights_only=True)
        actor.load_state_dict(state)
    except Exception as error:  # noqa: BLE001 - any unpickling/shape error means a bad file
        raise PolicyError(f"{actor_path}: cannot load actor weights ({error})") from None
    actor.eval()
    return LoadedPolicy(actor=actor.to(INFERENCE_DTYPE), metadata=metadata)
