"""Per-agent actor and critic MLPs, evaluated for all agents in one batched call.

Every agent has its own parameters (as in the paper); stacking them as ``(N, in, out)`` weight
tensors lets one ``baddbmm`` evaluate all N networks at once. Tensors are agent-first inside
the networks: ``(N, B, features)``.
"""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn


class BatchedMLP(nn.Module):
    """N independent MLPs with the same shape: ``(N, B, in) -> (N, B, out)``."""

    def __init__(
        self, num_nets: int, in_dim: int, out_dim: int, hidden: int = 64, layers: int = 4
    ) -> None:
        super().__init__()
        dims = [in_dim] + [hidden] * layers + [out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(dims):
            # PyTorch's nn.Linear default initialisation, per agent.
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(
                nn.Parameter(torch.empty(num_nets, fan_in, fan_out).uniform_(-bound, bound))
            )
            self.biases.append(
                nn.Parameter(torch.empty(num_nets, 1, fan_out).uniform_(-bound, bound))
            )

    def forward(self, x: torch.Tensor, nets: int | None = None) -> torch.Tensor:
        """``x (K, B, in) -> (K, B, out)`` through the first ``K = nets`` networks (all by
        default); a twin critic's actor step evaluates only its first head this way."""
        last = len(self.weights) - 1
        for index, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            if nets is not None:
                weight, bias = weight[:nets], bias[:nets]
            x = torch.baddbmm(bias, x, weight)
            if index < last:
                x = torch.relu(x)
        return x


class Actor(nn.Module):
    """Joint policy (eq. 6) of every agent: ``O_i -> a_i = [u_i, c_i, d_i]`` in [-1, 1].

    4 hidden layers x 64 ReLU units and a tanh output (Table I). ``u_i`` is returned normalised;
    :func:`scale_control` maps it to the task's input bounds.
    """

    def __init__(
        self, num_agents: int, obs_dim: int, action_dim: int, hidden: int = 64, layers: int = 4
    ) -> None:
        super().__init__()
        self.num_agents, self.obs_dim, self.action_dim = num_agents, obs_dim, action_dim
        self.body = BatchedMLP(num_agents, obs_dim, action_dim, hidden, layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """``obs (B, N, obs_dim) -> actions (B, N, action_dim)`` in [-1, 1]."""
        return torch.tanh(self.logits(obs))

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """``obs (B, N, obs_dim) -> (B, N, action_dim)`` before the tanh. A communication
        output requests (``> 0``) exactly when its logit is positive; the trainer's binary gate
        samples requests from these logits (P(request) = sigmoid(logit))."""
        return self.body(obs.transpose(0, 1)).transpose(0, 1)

    def forward_agent(self, agent: int, obs: torch.Tensor) -> torch.Tensor:
        """Agent ``agent``'s network alone: ``obs (B, obs_dim) -> (B, action_dim)`` (on a robot)."""
        x = obs
        last = len(self.body.weights) - 1
        for index, (weight, bias) in enumerate(zip(self.body.weights, self.body.biases)):
            x = torch.addmm(bias[agent], x, weight[agent])
            if index < last:
                x = torch.relu(x)
        return torch.tanh(x)


class Critic(nn.Module):
    """Centralised critics: ``heads`` per agent (2 for clipped double Q, as in TD3/MATD3), each
    ``(state, all actions) -> Q_i`` with a linear output. Net ``h * N + i`` is head h of agent i."""

    def __init__(
        self,
        num_agents: int,
        state_dim: int,
        joint_action_dim: int,
        hidden: int = 64,
        layers: int = 4,
        heads: int = 1,
    ) -> None:
        super().__init__()
        self.num_agents, self.heads = num_agents, heads
        self.body = BatchedMLP(heads * num_agents, state_dim + joint_action_dim, 1, hidden, layers)

    def forward(
        self, state: torch.Tensor, joint_actions: torch.Tensor, heads: int | None = None
    ) -> torch.Tensor:
        """``state (N, B, S)``, ``joint_actions (N, B, N*A)`` (critic i's own view of the joint
        action) ``-> Q (H, N, B)`` for the first ``H = heads`` heads (all by default)."""
        heads = self.heads if heads is None else heads
        x = torch.cat([state, joint_actions], dim=-1)
        if heads > 1:
            x = x.repeat(heads, 1, 1)
        q = self.body(x, nets=heads * self.num_agents).squeeze(-1)
        return q.view(heads, self.num_agents, -1)


def scale_control(
    u_normalised: torch.Tensor, low: torch.Tensor, high: torch.Tensor
) -> torch.Tensor:
    """Map ``u`` in [-1, 1] to ``[low, high]`` (elementwise over the last axis)."""
    return low + (u_normalised + 1.0) * 0.5 * (high - low)
