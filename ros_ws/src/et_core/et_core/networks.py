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
                # In place: baddbmm's backward needs its inputs, not its output, so the ReLU
                # may overwrite it (one allocation and one pass less per layer; same values).
                x = x.relu_()
        return x


SELF_REQUEST_LOGIT = -30.0
"""The constant logit of a request an actor never makes: tanh gives exactly -1, and the
binary gate's logistic noise is clamped below 13.9, so no sample ever requests."""


class Actor(nn.Module):
    """Joint policy (eq. 6) of every agent: ``O_i -> a_i = [u_i, c_i, d_i]`` in [-1, 1].

    4 hidden layers x 64 ReLU units and a tanh output (Table I). ``u_i`` is returned normalised;
    :func:`scale_control` maps it to the task's input bounds.
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        action_dim: int,
        hidden: int = 64,
        layers: int = 4,
        never_request_self: bool = False,
        control_dim: int = 2,
    ) -> None:
        """``never_request_self``: agent i's ``c_ii`` logit is the constant
        :data:`SELF_REQUEST_LOGIT`, so it never asks for its own fields (it observes them
        anyway, eq. 6's ``O_i`` carries them beside the received ones): a policy of the
        paper's form, ``w_ii = 0``, that spends nothing on requests without information."""
        super().__init__()
        self.num_agents, self.obs_dim, self.action_dim = num_agents, obs_dim, action_dim
        self.never_request_self = never_request_self
        self.body = BatchedMLP(num_agents, obs_dim, action_dim, hidden, layers)
        mask = torch.zeros(num_agents, action_dim, dtype=torch.bool)
        if never_request_self:
            if action_dim < control_dim + num_agents:
                raise ValueError("never_request_self needs the event mode's request outputs c")
            mask[torch.arange(num_agents), control_dim + torch.arange(num_agents)] = True
        # A buffer (saved with the weights, moved with .to()), one row per agent.
        self.register_buffer("self_request_mask", mask, persistent=False)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """``obs (B, N, obs_dim) -> actions (B, N, action_dim)`` in [-1, 1]."""
        return torch.tanh(self.logits(obs))

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """``obs (B, N, obs_dim) -> (B, N, action_dim)`` before the tanh. A communication
        output requests (``> 0``) exactly when its logit is positive; the trainer's binary gate
        samples requests from these logits (P(request) = sigmoid(logit))."""
        logits = self.body(obs.transpose(0, 1)).transpose(0, 1)
        if self.never_request_self:
            logits = logits.masked_fill(self.self_request_mask, SELF_REQUEST_LOGIT)
        return logits

    def forward_agent(self, agent: int, obs: torch.Tensor) -> torch.Tensor:
        """Agent ``agent``'s network alone: ``obs (B, obs_dim) -> (B, action_dim)`` (on a robot)."""
        x = obs
        last = len(self.body.weights) - 1
        for index, (weight, bias) in enumerate(zip(self.body.weights, self.body.biases)):
            x = torch.addmm(bias[agent], x, weight[agent])
            if index < last:
                x = torch.relu(x)
        if self.never_request_self:
            x = x.masked_fill(self.self_request_mask[agent], SELF_REQUEST_LOGIT)
        return torch.tanh(x)

    def folded_parameters(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """``(weights, biases)`` of the body with ``never_request_self`` folded into the last
        layer (zero weights and bias :data:`SELF_REQUEST_LOGIT` for each ``c_ii``), so a plain
        MLP evaluator (the numpy runtime) computes exactly this actor."""
        weights = [w.detach().clone() for w in self.body.weights]
        biases = [b.detach().clone() for b in self.body.biases]
        if self.never_request_self:
            mask = self.self_request_mask
            weights[-1] = weights[-1].masked_fill(mask.unsqueeze(1), 0.0)
            biases[-1] = biases[-1].masked_fill(mask.view(biases[-1].shape), SELF_REQUEST_LOGIT)
        return weights, biases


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
