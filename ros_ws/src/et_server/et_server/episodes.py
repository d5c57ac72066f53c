"""The server's episode bookkeeping, free of ROS: the timer trigger's step clock and the
state file a restarted server resumes its episode (and ledger) from.

The node (``et_server.server_node``) passes its clock's time in; ``log`` is its rclpy logger.
"""

from __future__ import annotations

import os
from typing import Any

from et_core.config import TaskConfig

from et_server.server_logic import ObservationServer, ServerState, StateWriter


class EpisodeKeeper:
    """Which episode and step the server is at, and what survives a restart."""

    def __init__(
        self, logic: ObservationServer, config: TaskConfig, state_file: str, log: Any
    ) -> None:
        self.logic, self.config, self.log = logic, config, log
        self.state_file = state_file
        """Where the running episode's cost ledger is kept (written at every charge), so that
        a server restarted mid-episode resumes it instead of starting C from zero ("": off)."""
        self.writer = StateWriter(state_file) if state_file else None
        self.was_reset = False
        self.timer_step: int | None = None
        """Timer trigger: the next step to freeze (None: no episode runs)."""
        self.timer_started_s: float | None = None

    def save(self) -> None:
        """The episode, its ledger, goal and pose history, for a restart (atomically)."""
        if self.writer is not None:
            self.writer.submit(ServerState.of(self.logic, self.timer_started_s).to_json())

    def saved(self) -> ServerState | None:
        """The state file's content, or None when there is none (or it cannot be read, which
        is logged): what a restarted server resumes from."""
        if not self.state_file or not os.path.exists(self.state_file):
            return None
        try:
            return ServerState.load(self.state_file)
        except ValueError as error:
            self.log.error(str(error))
            return None

    def resume(self, state: ServerState, step: int) -> None:
        """Take up ``state``'s episode at ``step`` with its ledger and goal."""
        state.restore(self.logic)
        self.was_reset = True
        self.log.warning(
            f"resumed episode {state.episode} at step {step} with its ledger "
            f"(C = {state.ledger.episode_cost} so far) from {self.state_file}"
        )

    def resume_timer_episode(self, now_s: float) -> None:
        """Timer trigger, at start-up: a server restarted during a running episode takes it
        up at the step the team is at, with its ledger (nothing to do if none runs)."""
        state = self.saved()
        if state is None or state.started_s is None:
            return
        step = state.step_at(now_s, self.config.timing.control_period_s)
        if step >= self.config.timing.episode_steps:
            return
        self.resume(state, step)
        self.timer_step, self.timer_started_s = step, state.started_s

    def resume_episode(self, episode: int, step: int) -> bool:
        """A server (re)started mid-episode: take the running episode from the simulator's
        tick, and its ledger from the state file when it holds that episode. False if there
        is nothing to resume (then the tick is not ours)."""
        state = None if self.was_reset else self.saved()
        if state is None or state.episode != episode:
            return False
        self.resume(state, step)
        return True

    def reset(self, episode: int, seed: int, timer: bool) -> None:
        self.logic.reset(episode, seed)
        self.was_reset = True
        if timer:
            # Keep the robots' last poses: a real mocap stream does not restart with an episode.
            self.timer_step, self.timer_started_s = 0, None

    def next_timer_step(self, now_s: float) -> int | None:
        """Timer trigger, once a control period: the step to freeze now (None: none runs)."""
        step = self.timer_step
        if step is None:
            return None
        if step >= self.config.timing.episode_steps:
            self.log.info(f"episode {self.logic.episode} over")
            self.timer_step = None
            return None
        if step == 0:
            self.timer_started_s = now_s
            self.save()
        self.timer_step = step + 1
        return step
