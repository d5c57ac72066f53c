"""Transport's observation outside the batched env (the ROS graph): b and the agents' fields
from the payload's estimate, by the env's formulas (:mod:`et_core.tasks.transport.fields`, in
numpy). The agents are rigidly attached, so their positions and velocities follow from the
payload's pose and velocity and the attachment geometry, as the env computes them; their own
mocap poses are tracked (and sanity-checked) by the server but not needed here. The goal is the
episode's draw from its seed, as offline, unless an operator sets one."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from et_core.tasks.graph import BodyEstimate, SnapshotBuilder
from et_core.tasks.transport.config import TransportConfig
from et_core.tasks.transport.episode import attachment_points, draw_episode
from et_core.tasks.transport.fields import BROADCAST_LABELS, FIELD_LAYOUT, broadcast_of, fields_of


class TransportSnapshotBuilder(SnapshotBuilder):
    """Transport's b and fields from the payload's estimate."""

    layout = FIELD_LAYOUT
    broadcast_labels = BROADCAST_LABELS

    def __init__(self, config: TransportConfig) -> None:
        super().__init__(None)
        self.config = config
        self.attach = np.array(attachment_points(config.num_agents, config.payload.side_m))

    def episode_goal(self, seed: int) -> tuple[float, float]:
        return draw_episode(self.config, seed)[0]

    def broadcast(self, payload: BodyEstimate) -> np.ndarray:
        return broadcast_of(
            payload.xy,
            payload.velocity,
            np.asarray(payload.yaw, dtype=np.float64),
            np.asarray(payload.yaw_rate, dtype=np.float64),
            self.goal,
            np,
        )

    def fields(
        self,
        payload: BodyEstimate,
        robots: Sequence[BodyEstimate],
        applied_input: np.ndarray,
        indices: Sequence[int],
    ) -> np.ndarray:
        return fields_of(
            payload.xy,
            payload.velocity,
            np.asarray(payload.yaw, dtype=np.float64),
            np.asarray(payload.yaw_rate, dtype=np.float64),
            self.attach[list(indices)],
            np.asarray(applied_input, dtype=np.float64).reshape(-1, 2),
            np,
        )


__all__ = ["TransportSnapshotBuilder"]
