"""MADDPG (Lowe et al. 2017) for event-triggered communication and control.

Each agent i has an actor ``pi_i(O_i) -> a_i`` that sees only its own masked observation and a
centralised critic ``Q_i(s, a_1..a_N)`` that sees the full unmasked state and every action.
The update in :meth:`MADDPG.update` reads top to bottom: critic regression to the target
``r_i + gamma * Q_i'(s', pi'(O'))``, then the actor step through the critic, then Polyak averaging.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from et_core.networks import Actor, Critic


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
    """Polyak averaging factor of the target networks per update."""
    hidden: int = 64
    """Units per hidden layer (Table I)."""
    layers: int = 4
    """Hidden layers of actor and critic (Table I)."""
    control_noise: float = 0.1
    """Std of the Gaussian exploration noise on the normalised control input u."""
    comm_noise: float = 0.3
    """Std of the Gaussian exploration noise on the communication inputs c, d, so that the
    agents try receiving (and not receiving) fields."""
    action_l2: float = 1e-3
    """Weight of the squared-action penalty in the actor loss (as in the original MADDPG code),
    keeping tanh outputs away from saturation."""
    grad_clip: float = 1.0
    """Max global gradient norm per optimizer step."""
    reward_scale: float = 0.1
    """Rewards are multiplied by this before the critic sees them (Q stays O(10))."""


class ReplayBuffer:
    """Fixed-size ring buffer of transitions, stored as ``(capacity, ...)`` tensors."""

    def __init__(
        self,
        capacity: int,
        num_agents: int,
        obs_dim: int,
        state_dim: int,
        action_dim: int,
        device: torch.device | str = "cpu",
    ) -> None:
        self.capacity, self.size, self.cursor = capacity, 0, 0
        n = num_agents
        kw = {"device": device, "dtype": torch.float32}
        self.obs = torch.zeros(capacity, n, obs_dim, **kw)
        self.next_obs = torch.zeros(capacity, n, obs_dim, **kw)
        self.state = torch.zeros(capacity, state_dim, **kw)
        self.next_state = torch.zeros(capacity, state_dim, **kw)
        self.actions = torch.zeros(capacity, n, action_dim, **kw)
        self.rewards = torch.zeros(capacity, n, **kw)
        self.dones = torch.zeros(capacity, **kw)

    def add(
        self,
        obs: torch.Tensor,
        state: torch.Tensor,
        actions: torch.Tensor,
        rewards: torch.Tensor,
        next_obs: torch.Tensor,
        next_state: torch.Tensor,
        done: bool,
    ) -> None:
        """Append a batch of B transitions (``obs (B, N, O)``, ``state (B, S)``, ...)."""
        b = obs.shape[0]
        index = (torch.arange(b) + self.cursor) % self.capacity
        self.obs[index], self.next_obs[index] = obs, next_obs
        self.state[index], self.next_state[index] = state, next_state
        self.actions[index], self.rewards[index] = actions, rewards
        self.dones[index] = float(done)
        self.cursor = (self.cursor + b) % self.capacity
        self.size = min(self.size + b, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
        index = torch.randint(0, self.size, (batch_size,), generator=generator)
        return {
            "obs": self.obs[index],
            "next_obs": self.next_obs[index],
            "state": self.state[index],
            "next_state": self.next_state[index],
            "actions": self.actions[index],
            "rewards": self.rewards[index],
            "dones": self.dones[index],
        }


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
    ) -> None:
        self.config = config
        self.num_agents, self.action_dim, self.control_dim = num_agents, action_dim, control_dim
        n = num_agents
        self.actor = Actor(n, obs_dim, action_dim, config.hidden, config.layers)
        self.critic = Critic(n, state_dim, n * action_dim, config.hidden, config.layers)
        self.target_actor = Actor(n, obs_dim, action_dim, config.hidden, config.layers)
        self.target_critic = Critic(n, state_dim, n * action_dim, config.hidden, config.layers)
        self.target_actor.load_state_dict(self.actor.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self.updates = 0

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, generator: torch.Generator | None = None, explore: bool = False
    ) -> torch.Tensor:
        """``obs (B, N, O) -> actions (B, N, A)`` in [-1, 1], with exploration noise if asked."""
        actions = self.actor(obs)
        if explore:
            std = torch.full((self.action_dim,), self.config.comm_noise)
            std[: self.control_dim] = self.config.control_noise
            noise = torch.randn(actions.shape, generator=generator) * std
            actions = torch.clamp(actions + noise, -1.0, 1.0)
        return actions

    def _joint_views(self, actions: torch.Tensor) -> torch.Tensor:
        """``actions (B, N, A) -> (N, B, N*A)``: every critic's copy of the joint action."""
        joint = actions.flatten(1)
        return joint.unsqueeze(0).expand(self.num_agents, -1, -1)

    def update(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """One MADDPG update of all agents from a replay minibatch; returns the losses."""
        cfg, n = self.config, self.num_agents
        obs, next_obs = batch["obs"], batch["next_obs"]
        state = batch["state"].unsqueeze(0).expand(n, -1, -1)
        next_state = batch["next_state"].unsqueeze(0).expand(n, -1, -1)
        actions = batch["actions"]
        rewards = batch["rewards"].t() * cfg.reward_scale  # (N, B)
        not_done = 1.0 - batch["dones"].unsqueeze(0)  # (1, B)

        # 1. Critics: regress Q_i(s, a) onto r_i + gamma * Q_i'(s', pi'_1(O'_1), ..., pi'_N(O'_N)).
        with torch.no_grad():
            next_actions = self.target_actor(next_obs)
            target_q = self.target_critic(next_state, self._joint_views(next_actions))
            target = rewards + cfg.gamma * not_done * target_q
        q = self.critic(state, self._joint_views(actions))
        critic_loss = F.mse_loss(q, target, reduction="none").mean(dim=1).sum()
        self.critic_optim.zero_grad(set_to_none=True)
        critic_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), cfg.grad_clip)
        self.critic_optim.step()

        # 2. Actors: agent i ascends Q_i with its own action replaced by pi_i(O_i) and the
        #    others' actions taken from the buffer (MADDPG).
        policy_actions = self.actor(obs)  # (B, N, A)
        eye = torch.eye(n, dtype=torch.bool).view(n, 1, n, 1)  # critic i, batch, agent j, dim
        mixed = torch.where(eye, policy_actions.unsqueeze(0), actions.unsqueeze(0))  # (N, B, N, A)
        q_policy = self.critic(state, mixed.flatten(2))
        actor_loss = -q_policy.mean(dim=1).sum() + cfg.action_l2 * policy_actions.pow(2).mean() * n
        self.actor_optim.zero_grad(set_to_none=True)
        actor_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), cfg.grad_clip)
        self.actor_optim.step()

        # 3. Targets follow slowly.
        with torch.no_grad():
            for net, target_net in (
                (self.actor, self.target_actor),
                (self.critic, self.target_critic),
            ):
                for p, tp in zip(net.parameters(), target_net.parameters()):
                    tp.lerp_(p, cfg.tau)
        self.updates += 1
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q.mean().item(),
        }

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "target_actor": self.target_actor.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target_actor.load_state_dict(state["target_actor"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.updates = state["updates"]
