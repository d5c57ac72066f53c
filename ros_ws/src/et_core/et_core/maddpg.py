"""MADDPG (Lowe et al. 2017) for event-triggered communication and control.

Each agent i has an actor ``pi_i(O_i) -> a_i`` that sees only its own masked observation and a
centralised critic ``Q_i(s, a_1..a_N)`` that sees the full unmasked state and every action.
The update in :meth:`MADDPG.update` reads top to bottom: critic regression to the target
``r_i + gamma * Q_i'(s', pi'(O'))``, then the actor step through the critic, then Polyak averaging.

Two additions, both off-switchable in :class:`MADDPGConfig`:

- **A binary communication gate** (``comm_gate="binary"``). The communication outputs are
  logits; while training, each request ``w_ij``, ``z_il`` is a Bernoulli sample with
  P(request) = sigmoid(logit) (the binary case of the Gumbel-softmax that the original MADDPG code
  uses for discrete actions), the critic learns from the sampled +-1 decisions, and the actor's
  gradient passes through the relaxed sample (straight-through). So exploration of a request is as
  wide as the actor is unsure, and the critic sees what dropping it saves. At run time nothing
  changes: ``tanh(logit) > 0`` exactly when ``logit > 0``, so eqs. (2)-(4) are applied to the
  deterministic actor as before. ``comm_gate="gaussian"`` is the earlier scheme (Gaussian noise
  on tanh outputs).
- **Clipped double Q** (MATD3, after TD3): twin critic heads, the target takes their minimum,
  target-policy smoothing noise on the control input, and actor/target updates every
  ``policy_delay`` critic updates.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from et_core.networks import Actor, Critic

COMM_GATES = ("binary", "gaussian")
"""How the communication inputs explore and are trained (see the module docstring)."""


@dataclass(frozen=True)
class MADDPGConfig:
    """Learning hyper-parameters (defaults from the paper's Tables I-II where it gives them)."""

    gamma: float = 0.99
    """Discount factor (Table I)."""
    batch_size: int = 256
    """Minibatch size per update (Table I: 256 for transport; Table II: 4096 for pushing)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity in transitions (Table I: 1e6; Table II: 2e6)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actors."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critics."""
    tau: float = 0.01
    """Polyak averaging factor of the target networks per target update."""
    hidden: int = 64
    """Units per hidden layer (Table I)."""
    layers: int = 4
    """Hidden layers of actor and critic (Table I)."""
    control_noise: float = 0.1
    """Std of the Gaussian exploration noise on the normalised control input u."""
    comm_noise: float = 0.3
    """``gaussian`` gate only: std of the Gaussian exploration noise on the communication
    inputs c, d, so that the agents try receiving (and not receiving) fields."""
    action_l2: float = 1e-3
    """Weight of the squared-action penalty in the actor loss (as in the original MADDPG code):
    on the tanh outputs of u (and of c, d with the ``gaussian`` gate), on the logits of c, d
    with the ``binary`` gate, keeping them out of saturation."""
    grad_clip: float = 1.0
    """Max global gradient norm per optimizer step."""
    reward_scale: float = 0.1
    """Rewards are multiplied by this before the critic sees them (Q stays O(10))."""
    comm_gate: str = "gaussian"
    """``binary``: requests are Bernoulli samples of the logits while training, with a
    straight-through relaxed gradient; ``gaussian``: Gaussian noise on tanh outputs."""
    gate_temperature: float = 1.0
    """``binary`` gate: temperature of the relaxed (sigmoid) sample the actor's gradient uses."""
    twin_critics: bool = False
    """Clipped double Q (TD3/MATD3): two critic heads per agent, the target takes the minimum."""
    target_noise: float = 0.0
    """Std of the target-policy smoothing noise on the normalised control input (TD3: 0.2)."""
    target_noise_clip: float = 0.5
    """Clip of the target-policy smoothing noise."""
    policy_delay: int = 1
    """Actor and target updates every this many critic updates (TD3: 2)."""
    ship_target_actor: bool = False
    """Validate and export the target actor (the Polyak average of the recent actors, tau per
    actor update) instead of the online one: measured far steadier from one check to the next
    (docs/experiments.md)."""
    exact_request_cost: bool = False
    """Event mode: the critic learns Q minus the step's own request cost ``-lambda * (number of
    requests)`` of eq. (5), which is known exactly, and the actor gets that cost's gradient
    through the (binary, straight-through) gate directly instead of through the critic's
    estimate of a 0.01-per-request difference."""
    never_request_self: bool = False
    """Event mode: each agent's request of its own fields is fixed off (``w_ii = 0``; it
    observes its own fields anyway, so such a request costs lambda and tells it nothing). The
    policy keeps the paper's form; only the pointless outputs are constant."""
    request_logit_init: float = 0.0
    """Event mode: the initial bias of every request output c, d of the actors (0: PyTorch's
    default, about half the fields requested). A positive value starts the team informed
    (``sigmoid(3) = 0.95`` of the fields requested, as a high-rate team), so the pushing is
    learned with information before eq. (5)'s cost prunes the requests it does not need."""
    n_step: int = 1
    """Critic targets from n-step returns ``sum_k gamma^k r_{t+k} + gamma^n Q'(s_{t+n})``
    (truncated at the episode's end); 1 is the paper's one-step target."""
    bf16_autocast: bool = False
    """Run each update's matrix products under CPU autocast to bfloat16 (parameters, optimiser
    state, losses and the acting policy stay float32), at bfloat16's 8-bit mantissa in the
    networks' products during learning. Whether it is cheaper depends on the CPU: 1.39x at
    minibatch 256 on one host, 0.78-1.09x on another (docs/benchmarks.md)."""

    def __post_init__(self) -> None:
        if self.comm_gate not in COMM_GATES:
            raise ValueError(f"comm_gate must be one of {COMM_GATES}, got {self.comm_gate!r}")
        if self.n_step < 1:
            raise ValueError(f"n_step must be >= 1, got {self.n_step}")
        if self.policy_delay < 1:
            raise ValueError(f"policy_delay must be >= 1, got {self.policy_delay}")
        if self.exact_request_cost and self.comm_gate != "binary":
            raise ValueError("exact_request_cost needs comm_gate='binary' (a +-1 request sample)")
        if self.gate_temperature <= 0:
            raise ValueError(f"gate_temperature must be > 0, got {self.gate_temperature}")


def sample_gate(
    logits: torch.Tensor, generator: torch.Generator | None, temperature: float = 1.0
) -> torch.Tensor:
    """Binary requests from logits: +1 with probability sigmoid(logit), else -1.

    The value is the hard sample; its gradient is that of the relaxed sample
    ``2 sigmoid((logit + g) / temperature) - 1`` with logistic noise ``g`` (straight-through
    binary concrete). Shapes are kept."""
    u = torch.rand(logits.shape, generator=generator, dtype=logits.dtype).clamp_(1e-6, 1 - 1e-6)
    noisy = logits + torch.log(u) - torch.log1p(-u)
    hard = (noisy > 0).to(logits.dtype)
    soft = torch.sigmoid(noisy / temperature)
    # hard + (soft - soft.detach()): exactly the hard value, the relaxed gradient.
    return 2.0 * (hard + (soft - soft.detach())) - 1.0


class ReplayBuffer:
    """Fixed-size ring buffer of transitions, stored as ``(capacity, ...)`` tensors.

    Compact: an observation is a function of the critic's state and the receive mask
    (:meth:`et_core.tasks.base.TaskEnv.observation_from_state`), so the buffer keeps ``state``
    and the ``(N, N, L)`` bool mask and rebuilds ``obs``/``next_obs`` exactly when sampling:
    ~0.5 kB a pushing transition instead of ~1.4 kB, small enough to checkpoint."""

    def __init__(
        self,
        capacity: int,
        num_agents: int,
        state_dim: int,
        action_dim: int,
        mask_shape: tuple[int, ...],
        observe,
        device: torch.device | str = "cpu",
    ) -> None:
        """``observe(state (M, S), mask (M, N, N, L)) -> obs (M, N, O)``."""
        self.capacity, self.size, self.cursor = capacity, 0, 0
        self.observe = observe
        kw = {"device": device, "dtype": torch.float32}
        self.tensors = {
            "state": torch.zeros(capacity, state_dim, **kw),
            "next_state": torch.zeros(capacity, state_dim, **kw),
            "mask": torch.zeros(capacity, *mask_shape, device=device, dtype=torch.bool),
            "next_mask": torch.zeros(capacity, *mask_shape, device=device, dtype=torch.bool),
            "actions": torch.zeros(capacity, num_agents, action_dim, **kw),
            "rewards": torch.zeros(capacity, num_agents, **kw),
            "discounts": torch.zeros(capacity, **kw),
        }

    def add(
        self,
        state: torch.Tensor,
        mask: torch.Tensor,
        actions: torch.Tensor,
        rewards: torch.Tensor,
        next_state: torch.Tensor,
        next_mask: torch.Tensor,
        discount: float,
    ) -> None:
        """Append a batch of B transitions (``state (B, S)``, ``mask (B, N, N, L)``, ...).

        ``rewards (B, N)`` is the (n-step) return up to ``next_state``; ``discount`` the factor
        on the bootstrapped value there: ``gamma^n``, or 0 where the episode ended."""
        b = state.shape[0]
        index = (torch.arange(b) + self.cursor) % self.capacity
        values = {
            "state": state,
            "next_state": next_state,
            "mask": mask,
            "next_mask": next_mask,
            "actions": actions,
            "rewards": rewards,
            "discounts": float(discount),
        }
        for key, value in values.items():
            self.tensors[key][index] = value
        self.cursor = (self.cursor + b) % self.capacity
        self.size = min(self.size + b, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
        index = torch.randint(0, self.size, (batch_size,), generator=generator)
        batch = {key: tensor[index] for key, tensor in self.tensors.items()}
        batch["obs"] = self.observe(batch["state"], batch.pop("mask"))
        batch["next_obs"] = self.observe(batch["next_state"], batch.pop("next_mask"))
        return batch

    def state_dict(self) -> dict:
        """The filled part only (a resumed run replays exactly what it would have)."""
        return {
            "size": self.size,
            "cursor": self.cursor,
            **{key: tensor[: self.size].clone() for key, tensor in self.tensors.items()},
        }

    def load_state_dict(self, state: dict) -> None:
        if state["size"] > self.capacity:
            raise ValueError(f"buffer of {state['size']} transitions > capacity {self.capacity}")
        self.size, self.cursor = state["size"], state["cursor"]
        for key, tensor in self.tensors.items():
            tensor[: self.size] = state[key]


class MADDPG:
    """Actors, critics, their targets and optimisers for N agents."""

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        state_dim: int,
        action_dim: int,
        control_dim: int,
        config: MADDPGConfig,
        request_cost: float = 0.0,
    ) -> None:
        """``request_cost``: the reward lost per request (eq. 5's lambda in event mode, else 0);
        used only with ``config.exact_request_cost``."""
        self.config = config
        self.request_cost = request_cost if config.exact_request_cost else 0.0
        self.num_agents, self.action_dim, self.control_dim = num_agents, action_dim, control_dim
        n = num_agents
        heads = 2 if config.twin_critics else 1
        critic_shape = (n, state_dim, n * action_dim, config.hidden, config.layers, heads)
        never_self = config.never_request_self and action_dim > control_dim
        actor_shape = (
            n,
            obs_dim,
            action_dim,
            config.hidden,
            config.layers,
            never_self,
            control_dim,
        )
        self.actor = Actor(*actor_shape)
        if config.request_logit_init and action_dim > control_dim:
            with torch.no_grad():
                self.actor.body.biases[-1][..., control_dim:] = config.request_logit_init
        self.critic = Critic(*critic_shape)
        self.target_actor = Actor(*actor_shape)
        self.target_critic = Critic(*critic_shape)
        self.target_actor.load_state_dict(self.actor.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())
        # fused: one kernel for all parameters (measured 1.10x updates/s on one CPU core).
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(
            self.critic.parameters(), lr=config.critic_lr, fused=True
        )
        self.updates = 0
        self.last_actor_loss: float | None = None

    @property
    def deployed_actor(self) -> Actor:
        """The actor that is validated and exported (see ``ship_target_actor``)."""
        return self.target_actor if self.config.ship_target_actor else self.actor

    @property
    def binary_gate(self) -> bool:
        """True when the communication inputs are sampled binary requests while training."""
        return self.config.comm_gate == "binary" and self.action_dim > self.control_dim

    def _training_actions(
        self, actor: Actor, obs: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The actions a training actor takes: ``(actions (B, N, A), logits (B, N, A))``.

        u is ``tanh(logit)``; with the binary gate c, d are sampled +-1 requests (with a
        straight-through gradient), otherwise ``tanh(logit)`` as well."""
        logits = actor.logits(obs)
        actions = torch.tanh(logits)
        if self.binary_gate:
            k = self.control_dim
            gate = sample_gate(logits[..., k:], generator, self.config.gate_temperature)
            actions = torch.cat([actions[..., :k], gate], dim=-1)
        return actions, logits

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, generator: torch.Generator | None = None, explore: bool = False
    ) -> torch.Tensor:
        """``obs (B, N, O) -> actions (B, N, A)`` in [-1, 1], with exploration if asked."""
        if not explore:
            return self.actor(obs)
        actions, _ = self._training_actions(self.actor, obs, generator)
        std = torch.full((self.action_dim,), self.config.comm_noise)
        std[: self.control_dim] = self.config.control_noise
        if self.binary_gate:
            std[self.control_dim :] = 0.0  # the gate's own sample is its exploration
        noise = torch.randn(actions.shape, generator=generator) * std
        return torch.clamp(actions + noise, -1.0, 1.0)

    def _own_request_reward(self, actions: torch.Tensor) -> torch.Tensor:
        """``actions (B, N, A) -> (N, B)``: each agent's scaled reward for its own requests,
        ``-lambda * #(c, d > 0)`` (eq. 5), differentiable through the straight-through gate
        (``(a + 1) / 2`` is the request indicator of a +-1 sample). Zero when not in use."""
        if self.request_cost == 0.0:
            return torch.zeros(actions.shape[1], actions.shape[0], dtype=actions.dtype)
        requests = ((actions[..., self.control_dim :] + 1.0) * 0.5).sum(dim=-1)  # (B, N)
        return -(self.request_cost * self.config.reward_scale) * requests.t()

    def _joint_views(self, actions: torch.Tensor) -> torch.Tensor:
        """``actions (B, N, A) -> (N, B, N*A)``: every critic's copy of the joint action."""
        joint = actions.flatten(1)
        return joint.unsqueeze(0).expand(self.num_agents, -1, -1)

    def update(
        self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
    ) -> dict[str, float | None]:
        """One MADDPG update of all agents from a replay minibatch; returns the losses.

        ``generator`` draws the target-policy smoothing noise and the gate samples."""
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.config.bf16_autocast):
            return self._update(batch, generator)

    def _update(
        self, batch: dict[str, torch.Tensor], generator: torch.Generator | None
    ) -> dict[str, float | None]:
        cfg, n, k = self.config, self.num_agents, self.control_dim
        obs, next_obs = batch["obs"], batch["next_obs"]
        state = batch["state"].unsqueeze(0).expand(n, -1, -1)
        next_state = batch["next_state"].unsqueeze(0).expand(n, -1, -1)
        actions = batch["actions"]
        rewards = batch["rewards"].t() * cfg.reward_scale  # (N, B)
        discounts = batch["discounts"].unsqueeze(0)  # (1, B): gamma^n, 0 at the episode's end

        # 1. Critics: regress Q_i(s, a) onto r_i + gamma * Q_i'(s', pi'_1(O'_1), ..., pi'_N(O'_N))
        #    (n-step: r_i the n-step return, gamma^n; twin heads: the smaller target head).
        with torch.no_grad():
            next_actions, _ = self._training_actions(self.target_actor, next_obs, generator)
            if cfg.target_noise > 0:
                noise = torch.randn(next_actions[..., :k].shape, generator=generator)
                noise = (noise * cfg.target_noise).clamp(
                    -cfg.target_noise_clip, cfg.target_noise_clip
                )
                smoothed = (next_actions[..., :k] + noise).clamp(-1.0, 1.0)
                next_actions = torch.cat([smoothed, next_actions[..., k:]], dim=-1)
            target_q = self.target_critic(next_state, self._joint_views(next_actions))
            # exact_request_cost: Q = own request reward + critic, so the critic's target is the
            # return less this step's known request cost, plus the next step's.
            next_q = target_q.min(dim=0).values + self._own_request_reward(next_actions)
            target = rewards - self._own_request_reward(actions) + discounts * next_q
        q = self.critic(state, self._joint_views(actions))  # (H, N, B)
        critic_loss = F.mse_loss(q, target.expand_as(q), reduction="none").mean(dim=-1).sum()
        self.critic_optim.zero_grad(set_to_none=True)
        critic_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), cfg.grad_clip)
        self.critic_optim.step()
        self.updates += 1

        if self.updates % cfg.policy_delay == 0:
            self.last_actor_loss = self._actor_step(obs, state, actions, generator)
            # 3. Targets follow slowly.
            with torch.no_grad():
                for net, target_net in (
                    (self.actor, self.target_actor),
                    (self.critic, self.target_critic),
                ):
                    for p, tp in zip(net.parameters(), target_net.parameters()):
                        tp.lerp_(p, cfg.tau)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": self.last_actor_loss,
            "q_mean": q[0].mean().item(),
        }

    def _actor_step(
        self,
        obs: torch.Tensor,
        state: torch.Tensor,
        actions: torch.Tensor,
        generator: torch.Generator | None,
    ) -> float:
        """2. Actors: agent i ascends Q_i (its first head) with its own action replaced by
        pi_i(O_i) and the others' actions taken from the buffer (MADDPG)."""
        cfg, n, k = self.config, self.num_agents, self.control_dim
        policy_actions, logits = self._training_actions(self.actor, obs, generator)  # (B, N, A)
        eye = torch.eye(n, dtype=torch.bool).view(n, 1, n, 1)  # critic i, batch, agent j, dim
        mixed = torch.where(eye, policy_actions.unsqueeze(0), actions.unsqueeze(0))  # (N, B, N, A)
        # The critics only pass the gradient on to the actions here: without their own weight
        # gradients (which the next critic step would discard) the backward pass is cheaper.
        self.critic.requires_grad_(False)
        try:
            q_policy = self.critic(state, mixed.flatten(2), heads=1)[0]
        finally:
            self.critic.requires_grad_(True)
        q_policy = q_policy + self._own_request_reward(policy_actions)
        if self.binary_gate:
            penalty = torch.cat([policy_actions[..., :k], logits[..., k:]], dim=-1).pow(2)
        else:
            penalty = policy_actions.pow(2)
        actor_loss = -q_policy.mean(dim=1).sum() + cfg.action_l2 * penalty.mean() * n
        self.actor_optim.zero_grad(set_to_none=True)
        actor_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), cfg.grad_clip)
        self.actor_optim.step()
        return actor_loss.item()

    def warm_start(self, source: dict) -> None:
        """Start from another run's networks on the same task (``source``: its
        :meth:`state_dict`), e.g. a high-rate run (full communication) for an event-triggered
        one: the actors' hidden layers and control outputs and the critics' state and control
        inputs are copied, online and target alike. Request outputs start with zero weights
        and the bias ``request_logit_init`` (so the team first asks for what the source
        always had); the critics' request inputs start at zero weight, so at first Q is the
        source's. Optimisers start afresh."""
        k, n = self.control_dim, self.num_agents
        source_action_dim = source["actor"][f"body.biases.{self.config.layers}"].shape[-1]
        if source_action_dim < k:
            raise ValueError(f"the source actors output {source_action_dim} < {k} values")
        last = {f"body.weights.{self.config.layers}", f"body.biases.{self.config.layers}"}
        state_dim = self.critic.body.weights[0].shape[1] - n * self.action_dim

        def adapt(name: str, key: str, target: torch.Tensor, value: torch.Tensor) -> bool:
            """Fill ``target`` from ``value`` where the shapes differ by design; False: copy."""
            if "actor" in name and key in last:  # the output layer: control kept, requests new
                target[..., k:] = self.config.request_logit_init if "biases" in key else 0.0
                target[..., :k] = value[..., :k]
                return True
            if "critic" in name and key == "body.weights.0":  # state and control inputs kept
                if value.shape[1] != state_dim + n * source_action_dim:
                    raise ValueError(f"{name}: the source critics see another state")
                target.zero_()
                target[:, :state_dim] = value[:, :state_dim]
                for j in range(n):
                    to, frm = state_dim + j * self.action_dim, state_dim + j * source_action_dim
                    target[:, to : to + k] = value[:, frm : frm + k]
                return True
            return False

        for name in ("actor", "target_actor", "critic", "target_critic"):
            net = getattr(self, name)
            merged = net.state_dict()
            for key, value in source[name].items():
                if key not in merged or adapt(name, key, merged[key], value):
                    continue
                if merged[key].shape != value.shape:
                    raise ValueError(
                        f"{name}.{key}: shape {tuple(value.shape)}, "
                        f"expected {tuple(merged[key].shape)}"
                    )
                merged[key].copy_(value)
            net.load_state_dict(merged)

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "target_actor": self.target_actor.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "updates": self.updates,
            "last_actor_loss": self.last_actor_loss,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target_actor.load_state_dict(state["target_actor"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.updates = state["updates"]
        self.last_actor_loss = state.get("last_actor_loss")
