"""A trained actor without torch: the numpy runtime a robot runs (``policy_runtime.*``).

    python -m et_core.runtime export policies/pushing-event ...   # for existing policy dirs

Why numpy and not ONNX: the actor is five dense layers (ReLU, tanh output) per agent; numpy is
already a dependency of every node, has cp312 wheels, and evaluates it in float64, the precision
the torch policy acts in (so the two agree to ~1e-15, and the learned thresholds c, d > 0 flip
on no rounding difference); onnxruntime would add ~50 MB and compute in float32.

Files, next to ``actor.pt`` and ``policy.json`` (written by :func:`et_core.policy.save_policy`):

- ``policy_runtime.npz``: ``w0..wK`` ``(N, in, out)`` and ``b0..bK`` ``(N, 1, out)`` float64, the
  stacked per-agent weights of :class:`et_core.networks.Actor`;
- ``policy_runtime.json``: format name and version, the npz's SHA-256, the network and the
  layout the policy needs (task, N, observation and action layout, field names and sizes,
  broadcast labels, control bounds).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from et_core.layout import FieldLayout, PolicyError, agent_decision

RUNTIME_FORMAT = "et-transport numpy actor"
RUNTIME_VERSION = 1
RUNTIME_WEIGHTS = "policy_runtime.npz"
RUNTIME_METADATA = "policy_runtime.json"
LAYOUT_KEYS = (
    "task",
    "num_agents",
    "comm_mode",
    "obs_dim",
    "action_dim",
    "broadcast",
    "fields",
    "field_sizes",
    "observation_layout",
    "action_layout",
    "control_low",
    "control_high",
)
"""The layout keys of ``policy.json`` the runtime carries (see ``et_core.policy``)."""


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file (the checksums of policy files)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_runtime(
    directory: str | Path,
    weights: list[np.ndarray],
    biases: list[np.ndarray],
    metadata: dict[str, Any],
) -> Path:
    """Write the runtime files of one policy into ``directory`` (``metadata``: its policy.json)."""
    directory = Path(directory)
    arrays = {f"w{k}": np.asarray(w, dtype=np.float64) for k, w in enumerate(weights)}
    arrays |= {f"b{k}": np.asarray(b, dtype=np.float64) for k, b in enumerate(biases)}
    weights_path = directory / RUNTIME_WEIGHTS
    with weights_path.open("wb") as stream:  # np.savez adds no timestamp: same bytes each time
        np.savez(stream, **arrays)
    runtime = {
        "format": RUNTIME_FORMAT,
        "version": RUNTIME_VERSION,
        "weights_sha256": file_sha256(weights_path),
        "layers": len(weights),
        "activation": "relu",
        "output": "tanh",
        **{key: metadata[key] for key in LAYOUT_KEYS},
    }
    (directory / RUNTIME_METADATA).write_text(json.dumps(runtime, indent=2) + "\n")
    return directory


def write_runtime_of_actor(directory: str | Path, actor, metadata: dict[str, Any]) -> Path:
    """:func:`write_runtime` from an ``et_core.networks.Actor`` (its stacked per-agent weights,
    in float64); needs no torch import here, only the actor's tensors."""
    weights, biases = actor.folded_parameters()
    return write_runtime(
        directory,
        [w.double().cpu().numpy() for w in weights],
        [b.double().cpu().numpy() for b in biases],
        metadata,
    )


class RuntimePolicy:
    """A policy loaded with numpy only; acts like ``et_core.policy.LoadedPolicy.act_agent``."""

    def __init__(
        self, metadata: dict[str, Any], weights: list[np.ndarray], biases: list[np.ndarray]
    ):
        self.metadata = metadata
        self.weights, self.biases = weights, biases
        self.layout = FieldLayout(tuple(metadata["fields"]), tuple(metadata["field_sizes"]))
        self.broadcast_labels = tuple(metadata["broadcast"])

    @property
    def comm_mode(self) -> str:
        return self.metadata["comm_mode"]

    def check_task(self, task: str, num_agents: int) -> None:
        """PolicyError unless the policy was trained for ``task`` with ``num_agents`` robots."""
        meta = self.metadata
        if meta["task"] != task or meta["num_agents"] != num_agents:
            raise PolicyError(
                f"the policy is for task '{meta['task']}' with N = {meta['num_agents']}, "
                f"not '{task}' with N = {num_agents}"
            )

    def act_agent(self, agent: int, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Agent ``agent``'s ``(u (2,) SI units, c (N,), d (L,))`` from its ``(obs_dim,)`` O_i."""
        meta = self.metadata
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape != (meta["obs_dim"],):
            raise ValueError(f"observation must have shape ({meta['obs_dim']},), got {obs.shape}")
        x = obs[None]
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w[agent] + b[agent]
            if k < last:
                x = np.maximum(x, 0.0)
        return agent_decision(np.tanh(x[0]), meta)


def load_runtime(directory: str | Path) -> RuntimePolicy:
    """Load and check ``policy_runtime.*`` of a policy directory (PolicyError naming the
    problem otherwise)."""
    directory = Path(directory)
    meta_path, weights_path = directory / RUNTIME_METADATA, directory / RUNTIME_WEIGHTS
    if not meta_path.is_file() or not weights_path.is_file():
        raise PolicyError(
            f"{directory}: no {RUNTIME_METADATA} / {RUNTIME_WEIGHTS} "
            f"(write them: python -m et_core.runtime export {directory})"
        )
    try:
        metadata = json.loads(meta_path.read_text())
    except json.JSONDecodeError as error:
        raise PolicyError(f"{meta_path}: not valid JSON ({error})") from None
    if not isinstance(metadata, dict) or metadata.get("format") != RUNTIME_FORMAT:
        raise PolicyError(f"{meta_path}: not a {RUNTIME_FORMAT!r} file")
    if metadata.get("version") != RUNTIME_VERSION:
        raise PolicyError(
            f"{meta_path}: version {metadata.get('version')}, this code reads {RUNTIME_VERSION}"
        )
    for key in (*LAYOUT_KEYS, "weights_sha256", "layers"):
        if key not in metadata:
            raise PolicyError(f"{meta_path}: missing key {key!r}")
    if file_sha256(weights_path) != metadata["weights_sha256"]:
        raise PolicyError(f"{weights_path}: SHA-256 differs from {RUNTIME_METADATA} (corrupted)")
    try:
        with np.load(weights_path, allow_pickle=False) as arrays:
            layers = int(metadata["layers"])
            weights = [arrays[f"w{k}"] for k in range(layers)]
            biases = [arrays[f"b{k}"] for k in range(layers)]
    except (KeyError, ValueError, OSError) as error:
        raise PolicyError(f"{weights_path}: cannot read the weights ({error})") from None
    n, obs_dim, action_dim = metadata["num_agents"], metadata["obs_dim"], metadata["action_dim"]
    dims = [obs_dim] + [w.shape[2] for w in weights]
    for k, (w, b) in enumerate(zip(weights, biases)):
        if w.shape != (n, dims[k], dims[k + 1]) or b.shape != (n, 1, dims[k + 1]):
            raise PolicyError(f"{weights_path}: layer {k} has shapes {w.shape}, {b.shape}")
    if dims[-1] != action_dim:
        raise PolicyError(f"{weights_path}: output size {dims[-1]}, expected {action_dim}")
    return RuntimePolicy(metadata, weights, biases)


def export_runtime(directory: str | Path) -> Path:
    """Write the runtime files of an existing policy directory from its torch actor."""
    from et_core.policy import load_policy  # torch: only for exporting

    loaded = load_policy(directory)
    return write_runtime_of_actor(directory, loaded.actor, loaded.metadata)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Export policies for the torch-free runtime.")
    parser.add_argument("command", choices=["export"])
    parser.add_argument("policies", nargs="+", type=Path)
    args = parser.parse_args(argv)
    for directory in args.policies:
        try:
            export_runtime(directory)
        except PolicyError as error:
            print(f"et_core.runtime: {error}", file=sys.stderr)
            return 2
        print(f"wrote {directory / RUNTIME_METADATA} and {directory / RUNTIME_WEIGHTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
