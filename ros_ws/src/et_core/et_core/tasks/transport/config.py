"""The transport task's config schema (``transport.yaml`` in this folder is its paper setting).

The shared sections (timing, payload, comm, mocap) and the strict loader are :mod:`et_core.config`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

from et_core.config import (
    CommConfig,
    MocapConfig,
    PayloadConfig,
    TimingConfig,
    non_negative,
    positive,
    require,
)


@dataclass(frozen=True)
class TransportAgentsConfig:
    """Point agents rigidly attached to the payload's edges (paper V-A)."""

    count: int
    """Number of agents N, placed evenly around the edge starting at the +x edge midpoint
    (N = 4 puts one at each edge midpoint)."""
    force_bound_n: float
    """Bound on each world-frame force component: |f_x|, |f_y| <= force_bound_n [N]."""

    def validate(self, key: str) -> None:
        require(
            isinstance(self.count, int) and self.count >= 1,
            f"{key}.count",
            f"must be an integer >= 1, got {self.count!r}",
        )
        positive(self.force_bound_n, f"{key}.force_bound_n")


@dataclass(frozen=True)
class TransportGoalConfig:
    """Per-episode initial state and goal distribution for transport."""

    goal_half_width_m: float
    """The goal x* is uniform in the square [-w, w]^2 around the payload's start (the origin)."""
    initial_yaw_half_range_rad: float
    """The payload's initial yaw is uniform in [-a, a]."""

    def validate(self, key: str) -> None:
        positive(self.goal_half_width_m, f"{key}.goal_half_width_m")
        non_negative(self.initial_yaw_half_range_rad, f"{key}.initial_yaw_half_range_rad")


@dataclass(frozen=True)
class TransportConfig:
    """Cooperative transport with agents rigidly attached to the payload (paper V-A, Table I)."""

    task: str
    """Task name, always ``transport``."""
    timing: TimingConfig
    payload: PayloadConfig
    agents: TransportAgentsConfig
    episode: TransportGoalConfig
    comm: CommConfig
    success_radius_m: float
    """An episode succeeds when the final payload position is within this distance of x* [m]."""
    gravity_mps2: float = 9.81
    """Gravitational acceleration [m/s^2] (for mu * m * g)."""
    mocap: MocapConfig = MocapConfig()  # noqa: RUF009 - frozen (et_core.config), so shared safely
    """Plausibility of the graph's mocap poses (the server's checks; training never sees it)."""

    @property
    def num_agents(self) -> int:
        return self.agents.count

    def validate(self) -> None:
        require(self.task == "transport", "task", f"must be 'transport', got {self.task!r}")
        self.timing.validate("timing")
        self.payload.validate("payload")
        self.agents.validate("agents")
        self.episode.validate("episode")
        self.comm.validate("comm")
        positive(self.success_radius_m, "success_radius_m")
        positive(self.gravity_mps2, "gravity_mps2")
        self.mocap.validate("mocap")


__all__ = ["TransportAgentsConfig", "TransportConfig", "TransportGoalConfig"]
