"""The random source of one episode, shared by every task (numpy only, no torch).

An episode's random draws depend only on its seed and a stream number, never on the batch it
runs in, its index there, or the process that simulates it. Each task numbers its own streams
(transport: 1, its goal and yaw; pushing: 2, its payload yaw, and 3-10 in
:mod:`et_core.tasks.pushing.randomization`).
"""

from __future__ import annotations

import numpy as np


def episode_generator(seed: int, stream: int) -> np.random.Generator:
    """The random source of one episode: depends only on its seed, never on the batch."""
    return np.random.default_rng([int(seed), stream])


__all__ = ["episode_generator"]
