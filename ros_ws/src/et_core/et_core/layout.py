"""Observation and field layout, free of torch: what a robot needs to build ``O_i`` (eq. 4).

The batched simulator (``et_core.envs``), the graph's nodes and the torch-free policy runtime
(``et_core.runtime``) all use these, so the layout is written once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
