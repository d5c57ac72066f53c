"""Observation and field layout, free of torch: what a robot needs to build ``O_i`` (eq. 4).

The batched simulator (``et_core.tasks``), the graph's nodes and the torch-free policy runtime
(``et_core.runtime``) all use these, so the layout is written once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from et_core.modes import comm_mode

MASKED_VALUE = -1.0
"""Value of every dimension of a field that was not received (eq. 4)."""


class PolicyError(ValueError):
    """A policy file is missing, corrupted, or does not fit the task it is used for."""


@dataclass(frozen=True)
class FieldLayout:
    """Names and sizes of the L communicated fields of one agent."""

    names: tuple[str, ...]
    """Field names, e.g. ``("position", "velocity", "force")``."""
    sizes: tuple[int, ...]
    """Scalar dimensions of each field, e.g. ``(2, 2, 2)``."""

    @property
    def num_fields(self) -> int:
        """L."""
        return len(self.names)

    @property
    def num_dims(self) -> int:
        """D, the sum of the field sizes."""
        return sum(self.sizes)

    def dim_index(self) -> tuple[int, ...]:
        """``(D,)`` the field each scalar dimension belongs to."""
        return tuple(f for f, size in enumerate(self.sizes) for _ in range(size))


def agent_decision(out: np.ndarray, metadata: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One agent's actor output in [-1, 1] -> ``(u (2,) in SI units within the trained bounds,
    c (N,), d (L,))``; a fixed-schedule policy chooses no communication: c, d = -1."""
    low = np.asarray(metadata["control_low"], dtype=np.float64)
    high = np.asarray(metadata["control_high"], dtype=np.float64)
    u = low + (out[:2] + 1.0) * 0.5 * (high - low)  # as et_core.networks.scale_control
    n, num_fields = metadata["num_agents"], len(metadata["fields"])
    if comm_mode(metadata["comm_mode"]).learned:
        return u, out[2 : 2 + n], out[2 + n : 2 + n + num_fields]
    return u, np.full(n, MASKED_VALUE), np.full(num_fields, MASKED_VALUE)


def low_period_steps(config) -> int:
    """Control steps between two exchanges of the ``low`` schedule (the config's period)."""
    return max(1, round(config.comm.low_rate_period_s / config.timing.control_period_s))


def schedule_on(mode: str, step: int, period_steps: int) -> bool:
    """Whether a fixed schedule exchanges everything at control ``step``: ``high`` every step,
    ``low`` at the steps whose start is a multiple of its period (t = 0 included), ``none`` (and
    ``event``, whose requests are learned) never. The one rule the simulator, the agent nodes
    and the results page use (:mod:`et_core.modes`)."""
    return comm_mode(mode).exchanges_at(step, period_steps)


def assemble_observation(
    broadcast: np.ndarray,
    own_fields: np.ndarray,
    others: np.ndarray,
    received: np.ndarray,
    layout: FieldLayout,
) -> np.ndarray:
    """``O_i`` as ``TaskEnv.observe`` lays it out: ``[b, own fields, held (N x D)]``.

    Args:
        broadcast: ``(len(b),)``; own_fields: ``(D,)``; others: ``(N, D)`` values as served
            (anything where not received); received: ``(N, L)`` bool.
    """
    dim_mask = np.asarray(received, dtype=bool)[:, list(layout.dim_index())]
    held = np.where(dim_mask, others, MASKED_VALUE)
    return np.concatenate([broadcast, own_fields, held.reshape(-1)]).astype(np.float64)
