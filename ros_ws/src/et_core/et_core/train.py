"""Train event-triggered communication and control with MADDPG.

    python -m et_core.train --task pushing --comm-mode event --seed 0 --out runs/pushing-event-s0

B episodes run in parallel in lockstep; every env step adds B transitions and runs
``updates_per_step`` MADDPG updates on average (a fraction runs one update every few steps), so
the replay ratio (minibatch x updates / new transitions) is ``batch_size * updates_per_step / B``.
A run writes ``log.csv`` (one row per batch of episodes, with env-steps/s, updates/s and the
replay ratio), ``checkpoint.pt`` (the replay buffer included: ``--resume`` continues the run
exactly as if it had not stopped) and, at the end, a policy directory ``policy/``.
Everything random comes from ``--seed``: network initialisation (torch's global generator,
seeded once), exploration noise, replay sampling and the update's own draws (their own
generators), and the episodes (seeds ``seed * TRAIN_SEED_STRIDE + episode index``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from et_core.cli import add_dataclass_flags, options_from_args
from et_core.config import COMM_MODES, config_to_dict, load_task_config
from et_core.evaluate import TRAIN_SEED_STRIDE, VALIDATION_SEED_BASE, EvalResult, evaluate
from et_core.maddpg import MADDPG, MADDPGConfig, ReplayBuffer
from et_core.modes import comm_mode
from et_core.policy import LoadedPolicy, policy_action_dim, save_policy, to_env_actions
from et_core.provenance import git_commit
from et_core.tasks import make_env, task_named
from et_core.tasks.pushing.randomization import world_randomization_only

UPDATE_SEED_OFFSET = 1_000_003
"""The update generator's seed is this plus the run seed."""

LOG_COLUMNS = (
    "episodes",
    "env_steps",
    "updates",
    "wall_s",
    "train_performance",
    "train_comm_cost",
    "train_success",
    "eval_performance",
    "eval_comm_cost",
    "eval_success",
    "eval_graph_success",
    "critic_loss",
    "actor_loss",
    "env_steps_per_s",
    "updates_per_s",
    "replay_ratio",
)


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    task: str = "pushing"
    """Task name or YAML path."""
    comm_mode: str = field(default="event", metadata={"choices": COMM_MODES})
    """event (learned c, d), or a fixed schedule: high, low, none."""
    seed: int = 0
    """The one seed of the run."""
    num_envs: int = 64
    """Episodes run in parallel (B)."""
    total_episodes: int = field(default=20_000, metadata={"flag": "episodes"})
    """Training budget in episodes."""
    max_wall_s: float = 0.0
    """Stop after this many seconds of training (0: no limit)."""
    updates_per_step: float = 1.0
    """MADDPG updates per parallel env step on average (each step adds num_envs transitions;
    0.5 = one update every other step)."""
    learning_starts: int = 20_000
    """Transitions collected with random actions before the first update."""
    eval_every_episodes: int = field(default=2_000, metadata={"flag": "eval_every"})
    """Evaluate the deterministic policy this often (0: never)."""
    eval_episodes: int = 200
    """Episodes per periodic evaluation (seeded, disjoint from training)."""
    checkpoint_every_episodes: int = field(default=2_000, metadata={"flag": "checkpoint_every"})
    """Write checkpoint.pt this often."""
    stop_at_success: float = 0.0
    """Stop early once a periodic evaluation reaches this success rate (0: never)."""
    stop_at_comm_cost: float = 0.0
    """With ``stop_at_success``: the stop also needs that evaluation's mean C (eq. 10) at or
    below this, so an event-triggered run ends once it is both good and cheap (0: no
    condition on C). Both are checked on the best validated weights, the ones shipped."""
    give_up_updates: int = 0
    """End the run as one that did not learn once it has made this many updates while no
    periodic evaluation (validation seeds) has yet had a single success (0: never). It keeps
    its weights and is reported with the other seeds; it only stops spending the minutes."""
    give_up_below: float = 0.0
    """With ``give_up_updates``: a run gives up there unless some periodic evaluation's success
    rate has exceeded this (0: a single success anywhere keeps it going)."""
    penalty_warmup_episodes: int = 0
    """Event mode: eq. (5)'s lambda in the training reward rises linearly from 0 to the task's
    value over this many episodes (0: the task's value from the start), so the agents first
    learn what communication buys, then what it costs. Validation and evaluation always use
    the task's lambda. (With ``exact_request_cost`` the learner's known cost follows the same
    ramp; transitions stored earlier carry their own lambda: a small bias while it rises.)"""
    validate_graph_setting: bool = False
    """Randomized pushing: every validation also runs ``eval_episodes`` in the ROS graph's
    setting (``world_randomization_only``: the world drawn as in training, but the nominal
    goal and exact, immediate, lossless measurement), and counts the lower of the two success
    rates (E, C and the return: the mean over both). So the stop and the kept best weights hold
    where the policy is deployed too, not only where it was trained (logged as
    ``eval_graph_success``). Validation seeds in both; the evaluation seeds stay unseen."""
    select_by: str = field(default="performance", metadata={"choices": ("performance", "return")})
    """Which validated weights ``policy-best/`` keeps among those of the highest success:
    ``performance`` (the best E, eq. 9; the shipped recipes') or ``return`` (the best eq. (5)
    return, which also weighs the requests' cost, so a cheaper policy wins a tie on success)."""
    init_from: str = ""
    """A ``checkpoint.pt`` of a run on the same task, any communication mode: this run starts
    from its actors and critics (``MADDPG.warm_start``; a curriculum from full communication
    to event-triggered requests). ``{seed}`` in it is replaced by the run's seed, so a recipe
    can name its source run ``runs/<name>-s{seed}/checkpoint.pt``. Empty: fresh networks."""
    warm_start_acts: bool = False
    """With ``init_from``: the first ``learning_starts`` transitions come from the warm-started
    policy with its exploration noise instead of uniform random actions, so the critics' first
    minibatches show the behaviour they start from rather than a random one."""
    threads: int = 2
    """torch intra-op threads."""
    compile_env: bool = False
    """torch.compile the pushing dynamics (faster at large num_envs; about a minute to compile)."""
    task_overrides: dict[str, Any] = field(default_factory=dict)
    """Dotted-key overrides of the task YAML (e.g. a shorter episode for smoke tests)."""
    maddpg: MADDPGConfig = field(default_factory=MADDPGConfig)
    """Learning hyper-parameters."""


def combine_validations(task: EvalResult, graph: EvalResult) -> EvalResult:
    """One validation from the task's and the graph setting's: the lower success rate (with its
    interval), and E, C, final distance and return averaged over all their episodes."""
    n = task.episodes + graph.episodes

    def mean(name: str) -> float:
        return (getattr(task, name) * task.episodes + getattr(graph, name) * graph.episodes) / n

    worst = min((task, graph), key=lambda r: r.success_rate)
    return EvalResult(
        episodes=n,
        success_rate=worst.success_rate,
        success_ci95=worst.success_ci95,
        mean_performance=mean("mean_performance"),
        mean_comm_cost=mean("mean_comm_cost"),
        mean_final_distance_m=mean("mean_final_distance_m"),
        mean_return=mean("mean_return"),
    )


def task_defaults(task: str) -> dict[str, Any]:
    """The paper's per-task batch and buffer sizes (Tables I-II) of task ``task`` (a config's
    ``task`` key: every variant of a task shares them), from the task registry."""
    return dict(task_named(task).trainer_defaults)


class Trainer:
    """Owns the env, the learner, the replay buffer and the bookkeeping of one run."""

    def __init__(self, config: TrainConfig, out_dir: str | Path) -> None:
        if config.select_by not in ("performance", "return"):
            raise ValueError(f"select_by must be performance or return, got {config.select_by!r}")
        if config.comm_mode not in COMM_MODES:
            raise ValueError(f"comm_mode must be one of {COMM_MODES}, got {config.comm_mode!r}")
        self.config = config
        # The code is imported now: its commit is this run's provenance, whatever HEAD is when a
        # policy is exported later (a run may outlive several commits).
        self.commit = git_commit()
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.task_config = load_task_config(config.task, config.task_overrides)
        self.graph_setting_config = None
        if config.validate_graph_setting:
            try:
                self.graph_setting_config = world_randomization_only(self.task_config)
            except ValueError as error:
                raise ValueError(f"validate_graph_setting: {error}") from None
        self.last_graph_eval: EvalResult | None = None
        """The graph-setting half of the last validation (``validate_graph_setting``)."""
        self.env = make_env(
            self.task_config,
            config.num_envs,
            comm_mode=config.comm_mode,
            compile=config.compile_env,
        )
        env = self.env
        self.action_dim = policy_action_dim(env, config.comm_mode)
        self.learner = MADDPG(
            env.num_agents,
            env.obs_dim,
            env.state_dim,
            self.action_dim,
            env.control_dim,
            config.maddpg,
            request_cost=self.task_config.comm.penalty_lambda
            if comm_mode(config.comm_mode).learned
            else 0.0,
        )
        self.buffer = ReplayBuffer(
            config.maddpg.buffer_size,
            env.num_agents,
            env.state_dim,
            self.action_dim,
            tuple(env.held_mask_shape),
            env.observation_from_state,
        )
        self.noise_generator = torch.Generator().manual_seed(config.seed * 2 + 1)
        self.sample_generator = torch.Generator().manual_seed(config.seed * 2 + 2)
        # Target smoothing noise and gate samples of the update; odd/even streams above, so this
        # one is offset far beyond any run's seed.
        self.update_generator = torch.Generator().manual_seed(UPDATE_SEED_OFFSET + config.seed)
        self.update_credit = 0.0
        """Fractional updates owed (``updates_per_step`` < 1 runs one every few steps)."""
        self.episodes = 0
        self.env_steps = 0
        self.wall_s = 0.0
        self.last_eval: EvalResult | None = None
        self.stopped_at_success = False
        """``stop_at_success`` was reached: the run is over (resumed, it trains no further
        unless resumed with a stricter target, which its kept weights do not meet)."""
        self.gave_up = False
        """``give_up_updates`` passed without a validation success: the run is over too."""
        self.best_score: tuple[float, float] | None = None
        self.best_comm_cost: float | None = None
        """Mean C of the validation behind ``best_score`` (the weights in ``policy-best/``)."""
        self.losses: dict[str, float] = {"critic_loss": float("nan"), "actor_loss": float("nan")}

    def penalty_lambda_now(self) -> float:
        """lambda of eq. (5) for the episodes about to run (the warm-up's ramp, then the task's)."""
        full = self.task_config.comm.penalty_lambda
        warmup = self.config.penalty_warmup_episodes
        return full if warmup <= 0 else full * min(1.0, self.episodes / warmup)

    def _set_penalty_lambda(self) -> None:
        lam = self.penalty_lambda_now()
        self.env.penalty_lambda = lam
        if self.config.maddpg.exact_request_cost and comm_mode(self.config.comm_mode).learned:
            self.learner.request_cost = lam

    # ---- one batch of episodes -----------------------------------------------------------
    def run_batch(self) -> dict[str, float]:
        """Run ``num_envs`` episodes to the end, learning as they go; returns their metrics."""
        cfg, env = self.config, self.env
        seeds = [cfg.seed * TRAIN_SEED_STRIDE + self.episodes + b for b in range(cfg.num_envs)]
        self._set_penalty_lambda()
        obs = env.reset(seeds)
        state, mask = env.full_state(), env.held_mask
        pending: deque = deque()  # the last n steps, not yet stored
        done = False
        while not done:
            if self.buffer.size < cfg.learning_starts and not (
                cfg.warm_start_acts and cfg.init_from
            ):
                actions = (
                    torch.rand(
                        env.batch_size,
                        env.num_agents,
                        self.action_dim,
                        generator=self.noise_generator,
                    )
                    * 2
                    - 1
                )
            else:
                actions = self.learner.act(obs, self.noise_generator, explore=True)
            result = env.step(to_env_actions(actions, env))
            next_state, next_mask = result.state, env.held_mask
            done = result.done
            pending.append((state, mask, actions, result.reward))
            self._store_returns(pending, next_state, next_mask, done)
            obs, state, mask = result.obs, next_state, next_mask
            self.env_steps += env.batch_size
            if self.buffer.size >= cfg.learning_starts:
                self.update_credit += cfg.updates_per_step
                while self.update_credit >= 1.0:
                    self.update_credit -= 1.0
                    batch = self.buffer.sample(cfg.maddpg.batch_size, self.sample_generator)
                    self.losses = self.learner.update(batch, self.update_generator)
        self.episodes += env.batch_size
        return {
            "train_performance": env.episode_performance.mean().item(),
            "train_comm_cost": env.episode_comm_cost.double().mean().item(),
            "train_success": env.success().float().mean().item(),
        }

    def _store_returns(
        self, pending: deque, next_state: torch.Tensor, next_mask: torch.Tensor, done: bool
    ) -> None:
        """Store the oldest pending step once its n-step return is known (all of them, with
        truncated returns, at the episode's end). ``pending`` holds ``(state, mask, actions,
        reward)`` of consecutive steps; ``next_state``/``next_mask`` follow the newest."""
        n, gamma = self.config.maddpg.n_step, self.config.maddpg.gamma
        while len(pending) == n or (done and pending):
            state, mask, actions, _ = pending[0]
            ret = sum(gamma**k * step[3] for k, step in enumerate(pending))
            discount = 0.0 if done else gamma ** len(pending)
            self.buffer.add(state, mask, actions, ret, next_state, next_mask, discount)
            pending.popleft()

    def replay_ratio(self) -> float:
        """Minibatch samples drawn per transition collected so far (each transition is replayed
        this many times on average)."""
        return self.config.maddpg.batch_size * self.learner.updates / max(self.env_steps, 1)

    def policy(self) -> LoadedPolicy:
        """The current deterministic policy (the online or the target actor, as configured)."""
        return LoadedPolicy(
            actor=self.learner.deployed_actor, metadata={"comm_mode": self.config.comm_mode}
        )

    def evaluate(
        self, episodes: int, seed_base: int = VALIDATION_SEED_BASE, task_config: Any = None
    ) -> EvalResult:
        """Deterministic policy on ``episodes`` seeded episodes (validation seeds by default) of
        the run's task, or of ``task_config`` where given."""
        return evaluate(
            self.policy(),
            self.task_config if task_config is None else task_config,
            self.config.comm_mode,
            episodes,
            batch_size=min(episodes, 500),
            seed_base=seed_base,
            dtype=torch.float32,  # validation only ranks checkpoints: the fast precision
        )

    def validate(self) -> EvalResult:
        """The periodic validation: ``eval_episodes`` validation episodes of the task, and with
        ``validate_graph_setting`` as many in the graph's setting, combined by
        ``combine_validations`` (that half is kept in ``last_graph_eval``)."""
        result = self.evaluate(self.config.eval_episodes)
        if self.graph_setting_config is None:
            return result
        self.last_graph_eval = self.evaluate(
            self.config.eval_episodes, task_config=self.graph_setting_config
        )
        return combine_validations(result, self.last_graph_eval)

    def _target_reached(self) -> bool:
        """``stop_at_success`` (and ``stop_at_comm_cost``) met by the best validated weights.

        Without a condition on C this is the first validation at the success target: the best
        weights rank by success first, so they are that validation's."""
        cfg = self.config
        if not cfg.stop_at_success or self.best_score is None:
            return False
        if self.best_score[0] < cfg.stop_at_success:
            return False
        return not cfg.stop_at_comm_cost or (
            self.best_comm_cost is not None and self.best_comm_cost <= cfg.stop_at_comm_cost
        )

    def _keep_if_best(self, result: EvalResult) -> None:
        """Export the weights to ``policy-best/`` when validation improves (success, then E).

        DDPG-style learners oscillate; the best validated weights are what we ship, and their
        reported numbers come from the separate evaluation seeds."""
        second = (
            result.mean_return if self.config.select_by == "return" else result.mean_performance
        )
        score = (result.success_rate, second)
        if self.best_score is None or score > self.best_score:
            self.best_score = score
            self.best_comm_cost = result.mean_comm_cost
            self.export_policy(result, directory="policy-best")

    # ---- persistence ---------------------------------------------------------------------
    def save_checkpoint(self) -> Path:
        path = self.out_dir / "checkpoint.pt"
        torch.save(
            {
                "train_config": dataclasses.asdict(self.config),
                "learner": self.learner.state_dict(),
                "episodes": self.episodes,
                "env_steps": self.env_steps,
                "wall_s": self.wall_s,
                "best_score": self.best_score,
                "best_comm_cost": self.best_comm_cost,
                "stopped_at_success": self.stopped_at_success,
                "gave_up": self.gave_up,
                "noise_generator": self.noise_generator.get_state(),
                "sample_generator": self.sample_generator.get_state(),
                "update_generator": self.update_generator.get_state(),
                "update_credit": self.update_credit,
                "losses": self.losses,
                "torch_rng": torch.get_rng_state(),
                "buffer": self.buffer.state_dict(),
            },
            path.with_suffix(".tmp"),
        )
        path.with_suffix(".tmp").replace(path)  # never leave a half-written checkpoint
        return path

    def warm_start(self) -> None:
        """Start a fresh run from ``config.init_from`` (a curriculum step). Not for a resumed
        run: its checkpoint already holds the warm-started and trained weights."""
        path = self.config.init_from
        if not path:
            return
        if not Path(path).is_file():
            raise FileNotFoundError(f"--init-from {path}: no such checkpoint")
        source = torch.load(path, map_location="cpu", weights_only=False)
        if not isinstance(source, dict) or "learner" not in source:
            raise ValueError(f"--init-from {path}: not a training checkpoint")
        self.learner.warm_start(source["learner"])

    def load_checkpoint(self, path: str | Path) -> None:
        """Restore parameters, optimisers, counters, generators and the replay buffer: the
        resumed run continues exactly as the uninterrupted one would have."""
        state = torch.load(path, map_location="cpu", weights_only=False)
        if "buffer" not in state:
            raise ValueError(
                f"checkpoint {path} has no replay buffer (written by an older trainer)"
            )
        saved = dict(state["train_config"])
        current = dataclasses.asdict(self.config)
        # A learning option added after the checkpoint was written was at its default then.
        defaults = dataclasses.asdict(MADDPGConfig())
        saved["maddpg"] = {
            **{k: v for k, v in defaults.items() if k not in saved["maddpg"]},
            **saved["maddpg"],
        }
        for key in (
            "task",
            "comm_mode",
            "seed",
            "num_envs",
            "updates_per_step",
            "learning_starts",
            "task_overrides",
            "maddpg",
        ):
            if saved[key] != current[key]:
                raise ValueError(
                    f"checkpoint {path}: {key} is {saved[key]!r}, run has "
                    f"{getattr(self.config, key)!r}"
                )
        self.learner.load_state_dict(state["learner"])
        self.episodes, self.env_steps = state["episodes"], state["env_steps"]
        self.wall_s = state["wall_s"]
        self.best_score = state.get("best_score")
        self.best_comm_cost = state.get("best_comm_cost")
        # Stopped means the kept weights meet this run's target: a resume with a stricter one
        # (a higher --stop-at-success, a lower --stop-at-comm-cost) trains on, the same does not.
        self.stopped_at_success = self._target_reached()
        self.gave_up = state.get("gave_up", False)
        self.noise_generator.set_state(state["noise_generator"])
        self.sample_generator.set_state(state["sample_generator"])
        torch.set_rng_state(state["torch_rng"])
        self.buffer.load_state_dict(state["buffer"])
        self.update_generator.set_state(state["update_generator"])
        self.update_credit = state["update_credit"]
        self.losses = state["losses"]

    def export_policy(self, eval_result: EvalResult | None, directory: str = "policy") -> Path:
        cfg = self.config
        extra = {
            "seed": cfg.seed,
            "env_steps": self.env_steps,
            "episodes": self.episodes,
            "updates": self.learner.updates,
            "wall_time_s": round(self.wall_s, 1),
            "stopped_at_success": self.stopped_at_success,
            "gave_up": self.gave_up,
            "commit": self.commit,
            "train_config": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "maddpg"},
            "maddpg": dataclasses.asdict(cfg.maddpg),
            "task_config": config_to_dict(self.task_config),
            "validation": dataclasses.asdict(eval_result) if eval_result else None,
        }
        if eval_result is not None and self.last_graph_eval is not None:
            extra["validation_graph_setting"] = dataclasses.asdict(self.last_graph_eval)
        return save_policy(
            self.out_dir / directory,
            self.learner.deployed_actor,
            self.env,
            cfg.comm_mode,
            cfg.maddpg.hidden,
            cfg.maddpg.layers,
            extra,
        )

    # ---- the loop ------------------------------------------------------------------------
    def train(
        self, progress: bool = True, on_row: Callable[[dict[str, Any]], None] | None = None
    ) -> Path:
        """Run to the budget; ``on_row`` gets every log row as it is written (e.g. Ray Tune's
        ``report``)."""
        cfg = self.config
        log_path = self.out_dir / "log.csv"
        new_log = not log_path.exists() or self.episodes == 0
        if not new_log:
            # Resuming: drop rows logged after the checkpoint (they will be run again).
            with log_path.open() as stream:
                rows = [r for r in csv.DictReader(stream) if int(r["episodes"]) <= self.episodes]
            with log_path.open("w", newline="") as stream:
                writer = csv.DictWriter(stream, fieldnames=LOG_COLUMNS)
                writer.writeheader()
                writer.writerows(rows)
        log_file = log_path.open("w" if new_log else "a", newline="")
        writer = csv.DictWriter(log_file, fieldnames=LOG_COLUMNS)
        if new_log:
            writer.writeheader()
        bar = tqdm(
            total=cfg.total_episodes,
            initial=self.episodes,
            disable=not progress,
            unit="ep",
            dynamic_ncols=True,
        )
        try:
            while (
                self.episodes < cfg.total_episodes
                and not self.stopped_at_success
                and not self.gave_up
            ):
                if cfg.max_wall_s and self.wall_s >= cfg.max_wall_s:
                    break
                start = time.perf_counter()
                steps_before, updates_before = self.env_steps, self.learner.updates
                metrics = self.run_batch()
                batch_wall_s = time.perf_counter() - start
                self.wall_s += batch_wall_s
                row = {
                    "episodes": self.episodes,
                    "env_steps": self.env_steps,
                    "updates": self.learner.updates,
                    "wall_s": round(self.wall_s, 2),
                    **metrics,
                    **{k: self.losses.get(k) for k in ("critic_loss", "actor_loss")},
                    "env_steps_per_s": round((self.env_steps - steps_before) / batch_wall_s, 1),
                    "updates_per_s": round(
                        (self.learner.updates - updates_before) / batch_wall_s, 2
                    ),
                    "replay_ratio": round(self.replay_ratio(), 3),
                }
                if (
                    cfg.eval_every_episodes
                    and self.episodes % cfg.eval_every_episodes < cfg.num_envs
                ):
                    self.last_eval = self.validate()
                    row.update(
                        eval_performance=self.last_eval.mean_performance,
                        eval_comm_cost=self.last_eval.mean_comm_cost,
                        eval_success=self.last_eval.success_rate,
                    )
                    if self.last_graph_eval is not None:
                        row["eval_graph_success"] = self.last_graph_eval.success_rate
                    self._keep_if_best(self.last_eval)
                writer.writerow(row)
                log_file.flush()
                if on_row is not None:
                    on_row(row)
                if cfg.checkpoint_every_episodes and (
                    self.episodes % cfg.checkpoint_every_episodes < cfg.num_envs
                ):
                    self.save_checkpoint()
                bar.update(cfg.num_envs)
                bar.set_postfix(
                    sps=f"{row['env_steps_per_s']:,.0f}",
                    ups=f"{row['updates_per_s']:.1f}",
                    rr=f"{row['replay_ratio']:.1f}",
                    succ=f"{metrics['train_success']:.2f}",
                    E=f"{metrics['train_performance']:.1f}",
                    C=f"{metrics['train_comm_cost']:.0f}",
                    eval=f"{self.last_eval.success_rate:.2f}" if self.last_eval else "-",
                )
                self.stopped_at_success = self._target_reached()
                self.gave_up = bool(
                    cfg.give_up_updates
                    and self.learner.updates >= cfg.give_up_updates
                    and (self.best_score is None or self.best_score[0] <= cfg.give_up_below)
                )
                if self.gave_up:
                    bar.write(
                        f"train: no validation success above {cfg.give_up_below:g} in "
                        f"{self.learner.updates} updates (--give-up-updates "
                        f"{cfg.give_up_updates}): the run ends here"
                    )
        finally:
            bar.close()
            log_file.close()
        self.save_checkpoint()
        # The recorded evaluation is of exactly the exported weights.
        final = self.validate() if cfg.eval_episodes else None
        return self.export_policy(final)


MADDPG_CLI_FLAGS = tuple(f.name for f in dataclasses.fields(MADDPGConfig))
"""MADDPGConfig fields the training CLI sets with ``--<field-with-dashes>`` (all of them; the
flags are generated from the dataclass, so its defaults and docstrings exist once)."""


def maddpg_cli_args(maddpg: dict[str, Any]) -> list[str]:
    """The CLI flags that reproduce a recorded ``MADDPGConfig`` (as in ``policy.json``)."""
    args: list[str] = []
    for name in MADDPG_CLI_FLAGS:
        if name not in maddpg:
            continue
        flag = name.replace("_", "-")
        value = maddpg[name]
        if isinstance(value, bool):
            args.append(f"--{flag}" if value else f"--no-{flag}")
        else:
            args += [f"--{flag}", str(value)]
    return args


def build_config(args: argparse.Namespace) -> TrainConfig:
    maddpg_kwargs = task_defaults(load_task_config(args.task).task)
    for name in MADDPG_CLI_FLAGS:
        value = getattr(args, name)
        if value is not None:
            maddpg_kwargs[name] = value
    try:
        overrides = json.loads(args.task_overrides) if args.task_overrides else {}
    except json.JSONDecodeError as error:
        raise ValueError(f"--task-overrides is not JSON ({error}): {args.task_overrides}") from None
    if not isinstance(overrides, dict):
        raise ValueError(f"--task-overrides must be a JSON object, got {args.task_overrides}")  # noqa: TRY004 (a bad flag value)
    return options_from_args(
        TrainConfig, args, task_overrides=overrides, maddpg=MADDPGConfig(**maddpg_kwargs)
    )


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The training CLI: ``--recipe NAME`` first expands to that recipe's flags (later flags
    win); every default is the dataclasses' (``TrainConfig``, ``MADDPGConfig``).
    Raises ValueError for an unknown recipe."""
    from et_core.recipes import recipe_args

    recipe = argparse.ArgumentParser(add_help=False)
    recipe.add_argument("--recipe", default=None)
    known, rest = recipe.parse_known_args(argv)
    if known.recipe is not None:
        rest = recipe_args(known.recipe) + rest
    parser = argparse.ArgumentParser(description="Train MADDPG with event-triggered communication.")
    parser.add_argument(
        "--recipe",
        default=None,
        help="start from a shipped policy's training flags (et_core.recipes); later flags win",
    )
    parser.add_argument("--out", required=True, help="run directory")
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    # One flag per TrainConfig field (its docstring the help, its default the default).
    add_dataclass_flags(
        parser, TrainConfig, defaults_from_dataclass=True, exclude=("task_overrides", "maddpg")
    )
    parser.add_argument(
        "--task-overrides", default="", help='JSON, e.g. {"timing.episode_steps": 10}'
    )
    # One flag per MADDPGConfig field; unset flags (None) keep the task's default
    # (``task_defaults``) or the dataclass default, see build_config.
    add_dataclass_flags(
        parser.add_argument_group("learning (MADDPGConfig)"),
        MADDPGConfig,
        defaults_from_dataclass=False,
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(rest)
    # A recipe's warm start names the source run by this run's seed (runs/<name>-s{seed}/).
    args.init_from = args.init_from.replace("{seed}", str(args.seed))
    return args


def make_trainer(args: argparse.Namespace) -> Trainer:
    """The trainer the CLI arguments describe, restored from ``OUT/checkpoint.pt`` with
    ``--resume``. Raises ValueError/KeyError/FileNotFoundError naming a bad flag or file."""
    trainer = Trainer(build_config(args), args.out)
    if args.resume:
        trainer.load_checkpoint(Path(args.out) / "checkpoint.pt")
    else:
        trainer.warm_start()
    return trainer


def run(args: argparse.Namespace, on_row: Callable[[dict[str, Any]], None] | None = None) -> Path:
    """Train (resuming with ``--resume``); returns the policy dir."""
    return make_trainer(args).train(progress=not args.no_progress, on_row=on_row)


def main(argv: list[str] | None = None) -> int:
    import sys

    try:
        args = parse_args(list(sys.argv[1:] if argv is None else argv))
        trainer = make_trainer(args)
    except (ValueError, KeyError, FileNotFoundError) as error:
        print(f"et_core.train: {error}", file=sys.stderr)
        return 2
    print(f"policy written to {trainer.train(progress=not args.no_progress)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
