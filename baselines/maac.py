"""MAAC — Actor-Attention-Critic (Iqbal & Sha 2019, "Actor-Attention-Critic for Multi-Agent
Reinforcement Learning", ICML), discrete as the paper, and continuous.

**Critics.** Every agent ``i`` has an encoder ``e_i = g_i(o_i, a_i)`` of its observation and action
and a state encoder ``s_i = h_i(o_i)`` (one linear layer and a leaky ReLU each, inputs normalised
as ``BatchNorm1d(affine=False)``). Attention heads whose key, query and value maps are **shared by
all agents** let agent ``i`` attend over the others, never itself::

    x_i = Σ_{j≠i} α_ij v_j,   α_ij = softmax_j(q_i · k_j / √d),
    q_i = W_q s_i,  k_j = W_k e_j,  v_j = LeakyReLU(W_v e_j + b_v),

``d`` the key size (``critic_hidden / attend_heads``), heads concatenated. Agent ``i``'s critic
head ``f_i`` (two layers) reads ``(s_i, x_i)`` and, for discrete actions, outputs ``Q_i(o, (a,
a_\\i))`` for **every** action ``a`` of agent ``i`` at once (the official code's
``return_all_q``): ``a_i`` enters only through which output is read. For continuous actions it
reads ``(e_i, x_i)`` and outputs one value: ``a_i`` enters through ``e_i``.

**Soft actor-critic.** The critics regress, all together on the summed loss,
``y_i = r_i + γ (1 − d) (Q̄_i(o', a') − α log π̄_i(a'_i | o'_i))`` with ``a' ~ π̄`` (target
policies) and target critics ``Q̄``; ``d`` is 1 only for terminations (truncated episodes
bootstrap). As the official code: the attention logits are penalised (``1e-3 · mean(logit²)``
per agent and head), the gradients of the shared part (key, query and value maps and the
encoders, which every agent's loss reaches) are divided by the number of agents, the critics'
gradient norm is clipped at ``10 · n_agents``, Adam has weight decay ``1e-3``, and actors and
critics have Polyak targets. One change: the targets normalise their inputs by running
statistics (Polyak-averaged like their weights), where the official code's targets normalise each
batch of next observations by that batch's own statistics, which misreads them whenever next
observations are distributed unlike observations (a batch of episode ends: the two-step task of
the tests is not learned that way).

**Policies.** Each agent's actor is trained with the **multi-agent counterfactual baseline**::

    ∇ J_i = E[∇ log π_i(a_i | o_i) (Q_i(o, a) − b_i(o, a_\\i) − α log π_i(a_i | o_i))],
    b_i(o, a_\\i) = Σ_{a'_i} π_i(a'_i | o_i) Q_i(o, (a'_i, a_\\i)),

with every agent's action sampled from its current policy, and ``1e-3 · mean(logits²)`` as the
official code (discrete). Actors' gradients are clipped at 0.5 per agent. The values and
baselines of this step are computed with the critic's inputs normalised by its running
statistics (the official code uses the batch's).

**Discrete actions** (``Discrete``, or ``MultiDiscrete`` such as soccer twos' ``[3, 3, 3]``): one
categorical over the joint choices of all branches (27 for soccer), so the critic's one pass
gives ``Q`` for every action of the agent and the baseline above is exact, as in the paper; a
per-branch factoring would make the baseline a sum over one branch with the others held, and
lose the correlation between branches (turning while moving forward). Up to ``MAX_JOINT``
joint actions are allowed.

**Continuous actions** (no official version; what differs from the paper): tanh-squashed
Gaussian actors (log-probabilities with the tanh correction; log std clamped to [−20, 2]), ``a_i``
in the critic's encoder, and the baseline estimated from ``baseline_samples`` (K) samples of
``π_i``: ``b_i ≈ (1/K) Σ_k Q_i(o, (a^k_i, a_\\i))``, cheap because ``x_i`` does not depend on
``a_i`` (only the action's share of ``f_i(g_i(o_i, a^k_i), x_i)`` is computed per sample; K = 4).
The gradient is the paper's likelihood-ratio form above (not SAC's reparameterised one), so the
baseline matters. The temperature ``α`` is fixed.

**Defaults**, from the official code (``shariqiqbal2810/MAAC``, ``main.py`` and
``algorithms/attention_sac.py``): Adam 1e-3 for actors and critics, tau 0.001, gamma 0.99,
batch 1024, hidden 128 (actors: two layers of 128; critics 128 with 4 heads), 4 updates every
100 env steps, buffer 10⁶, and the temperature ``α = 1 / reward_scale`` with their
``reward_scale`` 100, i.e. ``alpha = 0.01`` here (this package's ``reward_scale`` multiplies the
stored rewards instead and is 1). The official code subtracts ``α log π̄`` outside the
``γ (1 − d)`` factor; here it is inside, as in SAC. The official code acts with its policies from
the first step and learns once the buffer holds a batch; here the first ``learning_starts`` (256)
steps of each copy are uniformly random, as for the other off-policy learners.

Every agent's encoders, critic heads and actors are batched per-agent networks
(:class:`~baselines.common.nets.BatchedLinear`, :class:`~baselines.common.nets.BatchedMLP`):
an update has no Python loop over agents. Transitions are joint
(:class:`~baselines.common.buffers.JointReplayBuffer`), collected by the shared loop.
"""

from __future__ import annotations

import copy
import sys
import math

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

# MAACConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import MAACConfig
from baselines.common.nets import (BatchedInputNorm, BatchedLinear, BatchedMLP, adam, clip_grad_norm_per_member,
                                   polyak_update)
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.offpolicy import OffPolicyLearner

#: Most joint discrete actions (the product of a MultiDiscrete's branches) one categorical holds.
MAX_JOINT = 4096
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


def _leaky(x: torch.Tensor) -> torch.Tensor:
    return F.leaky_relu(x)


class AttentionCritic(nn.Module):
    """Every agent's attention critic (see the module docstring), evaluated for all agents at once.

    Inputs are ``(agents, batch, ...)``. ``forward`` returns the heads' outputs ``(agents, batch,
    n_out)`` (every action's value, or one value), the shared attention's context ``x`` and its
    raw logits ``(batch, heads, agents, agents)`` (the diagonal, an agent on itself, unused).
    """

    def __init__(self, n_agents: int, obs_dim: int, act_dim: int, hidden: int, heads: int, n_out: int,
                 continuous: bool, norm_inputs: bool):
        super().__init__()
        self.n_agents, self.hidden, self.heads, self.continuous = n_agents, hidden, heads, continuous
        self.encoder_norm = BatchedInputNorm(n_agents, obs_dim + act_dim) if norm_inputs else nn.Identity()
        self.state_norm = BatchedInputNorm(n_agents, obs_dim) if norm_inputs else nn.Identity()
        self.encoder = BatchedLinear(n_agents, obs_dim + act_dim, hidden)  # g_i(o_i, a_i)
        self.state_encoder = BatchedLinear(n_agents, obs_dim, hidden)  # h_i(o_i)
        # Shared by all agents: every head's map in one matrix (heads x key size = hidden).
        self.keys = nn.Linear(hidden, hidden, bias=False)
        self.queries = nn.Linear(hidden, hidden, bias=False)
        self.values = nn.Linear(hidden, hidden)
        self.head = BatchedMLP(n_agents, 2 * hidden, n_out, (hidden,), "leaky_relu")  # f_i
        self.register_buffer("others", 1.0 - torch.eye(n_agents))

    def shared_parameters(self):
        """What every agent's loss reaches (the official ``shared_modules``): the attention maps and
        the encoders, whose gradients the update divides by the number of agents."""
        for module in (self.keys, self.queries, self.values, self.encoder):
            yield from module.parameters()

    def encode(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return _leaky(self.encoder(self.encoder_norm(torch.cat((obs, actions), dim=-1))))

    def encode_state(self, obs: torch.Tensor) -> torch.Tensor:
        return _leaky(self.state_encoder(self.state_norm(obs)))

    def _weights(self, logits: torch.Tensor) -> torch.Tensor:
        """``α_ij = softmax_j(logit_ij / √d)`` over the others (``j ≠ i``)."""
        d = self.hidden // self.heads
        scaled = logits * (1.0 / math.sqrt(d)) + self.others.log()  # -inf: an agent never attends to itself
        # torch.softmax over a last axis this short (the agents) is several times slower on CPU
        weights = (scaled - scaled.detach().amax(dim=-1, keepdim=True)).exp()
        return weights / weights.sum(dim=-1, keepdim=True)

    def attend(self, s: torch.Tensor, e: torch.Tensor):
        """``x_i = Σ_{j≠i} α_ij v_j`` for every agent and head; also the logits ``q_i · k_j``."""
        n, batch, hidden = e.shape
        h, d = self.heads, hidden // self.heads
        q = self.queries(s).view(n, batch, h, d)
        k = self.keys(e).view(n, batch, h, d)
        v = _leaky(self.values(e)).view(n, batch, h, d)
        logits = torch.einsum("ibhd,jbhd->bhij", q, k)
        if n == 1:  # nobody to attend to
            return torch.zeros_like(e), logits
        x = torch.einsum("bhij,jbhd->ibhd", self._weights(logits), v).reshape(n, batch, hidden)
        return x, logits

    def forward(self, obs: torch.Tensor, actions: torch.Tensor):
        e, s = self.encode(obs, actions), self.encode_state(obs)
        x, logits = self.attend(s, e)
        own = e if self.continuous else s
        return self.head(torch.cat((own, x), dim=-1)), x, logits

    def own_values(self, obs: torch.Tensor, own_actions: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Continuous: ``Q_i`` with agent ``i``'s action replaced by ``own_actions`` (``(agents, K,
        batch, act)``), the others' (through ``x``) as they were: ``(agents, K, batch, 1)``.

        Inputs are normalised by the running statistics (as in eval mode). The parts that do not
        depend on the sampled actions (the observation's share of the encoder, the context's share
        of the head's first layer) are computed once, not K times."""
        n, k, batch, act = own_actions.shape
        obs_dim = obs.shape[-1]
        norm = self.encoder_norm
        parts = (norm.normalise_part(obs, 0), norm.normalise_part(own_actions.reshape(n, k * batch, act), obs_dim)) \
            if isinstance(norm, BatchedInputNorm) else (obs, own_actions.reshape(n, k * batch, act))
        weight = self.encoder.weight  # (agents, obs + act, hidden)
        from_obs = torch.baddbmm(self.encoder.bias, parts[0], weight[:, :obs_dim])  # (agents, B, hidden)
        # in place where it can be: these tensors are K times the batch (no gradient flows here)
        e = torch.bmm(parts[1], weight[:, obs_dim:]).view(n, k, batch, -1)
        e = F.leaky_relu_(e.add_(from_obs.unsqueeze(1)))  # (agents, K, B, hidden)
        first, last = self.head.layers
        h = self.hidden
        from_x = torch.baddbmm(first.bias, x, first.weight[:, h:])  # (agents, B, hidden)
        hidden = torch.bmm(e.view(n, k * batch, h), first.weight[:, :h]).view(n, k, batch, -1)
        hidden = F.leaky_relu_(hidden.add_(from_x.unsqueeze(1))).view(n, k * batch, -1)
        return last(hidden).view(n, k, batch, -1)

    def attention_weights(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``α`` of every head: ``(batch, heads, agents, agents)``, zero on the diagonal."""
        _, logits = self.attend(self.encode_state(obs), self.encode(obs, actions))
        return self._weights(logits)


class Actor(nn.Module):
    """Every agent's policy network (batched): logits of the joint choices, or a Gaussian's mean and
    log std, from the agent's (normalised) observation."""

    def __init__(self, n_agents: int, obs_dim: int, n_out: int, hidden, norm_inputs: bool):
        super().__init__()
        self.norm = BatchedInputNorm(n_agents, obs_dim) if norm_inputs else nn.Identity()
        self.net = BatchedMLP(n_agents, obs_dim, n_out, hidden, "leaky_relu")

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(obs))


class MAAC(OffPolicyLearner):
    """The learner: actors, the attention critic, their targets, optimisers and the joint buffer."""

    CONFIG = MAACConfig
    STATE = ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")

    def __init__(self, config: MAACConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        self._setup(config, spec, seed, device, stream=0x4AAC)
        self.continuous = spec.branches is None
        n = self.n_agents
        if self.continuous:
            self.act_dim = spec.act_dim
            n_policy, n_critic = 2 * spec.act_dim, 1
        else:
            self.branches = list(spec.branches)
            self.n_actions = int(np.prod(self.branches))
            if self.n_actions > MAX_JOINT:
                raise ValueError(f"MAAC's categorical covers the joint choices of all branches: {self.branches} make "
                                 f"{self.n_actions}, more than {MAX_JOINT}")
            self.act_dim = n_policy = n_critic = self.n_actions
        self.scalar_choice = spec.scalar_choice
        self.actor = Actor(n, self.obs_dim, n_policy, self.hidden, config.norm_inputs).to(self.device)
        self.critic = AttentionCritic(n, self.obs_dim, self.act_dim, config.critic_hidden, config.attend_heads,
                                      n_critic, self.continuous, config.norm_inputs).to(self.device)
        # Targets normalise their inputs by running statistics (eval mode), Polyak-averaged like
        # their weights: see _soft_update.
        self.actor_target = copy.deepcopy(self.actor).eval()
        self.critic_target = copy.deepcopy(self.critic).eval()
        self.actor_opt = adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = adam(self.critic.parameters(), lr=config.critic_lr,
                               weight_decay=config.critic_weight_decay)
        self._make_buffer(self.act_dim)

    def _set_learning_rates(self) -> None:
        for opt, lr in ((self.actor_opt, self.config.actor_lr), (self.critic_opt, self.config.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr

    def updates_due(self, step: int, n_copies: int) -> int:
        """``updates_per_step`` updates each time the env steps of all copies pass a multiple of
        ``update_every`` (the official code: 4 updates every 100 steps)."""
        every = self.config.update_every
        rounds = ((step + 1) * n_copies) // every - (step * n_copies) // every
        return rounds * self.config.updates_per_step

    # -- policies --------------------------------------------------------------------------
    def _distribution(self, out: torch.Tensor):
        """Discrete: log-probabilities of the joint choices. Continuous: (mean, log std)."""
        if not self.continuous:
            return torch.log_softmax(out, dim=-1)
        mean, log_std = out.chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def _sample(self, out: torch.Tensor, k: int | None = None):
        """A sample of every agent's policy and its log-probability ``(..., 1)``: one-hot choices, or
        tanh-squashed Gaussian actions; ``k`` samples per row (a new leading axis after agents)."""
        if not self.continuous:
            log_probs = self._distribution(out)
            if k is not None:
                log_probs = log_probs.unsqueeze(1).expand(-1, k, -1, -1)
            flat = log_probs.reshape(-1, log_probs.shape[-1])
            index = torch.multinomial(flat.exp(), 1, generator=self.generator).view(*log_probs.shape[:-1], 1)
            one_hot = torch.zeros_like(log_probs).scatter_(-1, index, 1.0)
            return one_hot, log_probs.gather(-1, index)
        mean, log_std = self._distribution(out)
        if k is not None:
            mean, log_std = (t.unsqueeze(1).expand(-1, k, -1, -1) for t in (mean, log_std))
        noise = torch.randn(mean.shape, generator=self.generator, device=mean.device, dtype=mean.dtype)
        raw = mean + log_std.exp() * noise
        action = torch.tanh(raw)
        # log N(raw; mean, std) - log(1 - tanh(raw)^2), the latter as 2 (log 2 - raw - softplus(-2 raw))
        log_prob = (-0.5 * noise.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1, keepdim=True)
        log_prob = log_prob - (2 * (math.log(2.0) - raw - F.softplus(-2.0 * raw))).sum(-1, keepdim=True)
        return action, log_prob

    def log_prob(self, out: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``log π_i(a_i | o_i)`` of given actions (one-hots, or squashed actions in (−1, 1))."""
        if not self.continuous:
            return (self._distribution(out) * actions).sum(-1, keepdim=True)
        mean, log_std = self._distribution(out)
        clipped = actions.clamp(-1 + 1e-6, 1 - 1e-6)
        raw = torch.atanh(clipped)
        z = (raw - mean) / log_std.exp()
        log_prob = (-0.5 * z.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1, keepdim=True)
        return log_prob - torch.log1p(-clipped.square()).sum(-1, keepdim=True)

    def demo_log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``(agents, batch)`` log-likelihoods of the env actions ``actions`` (each branch's choice,
        or the env's box) under every agent's policy, for behaviour cloning
        (:mod:`baselines.common.demonstrations`); the input normalisation learns the demonstrations'
        statistics on the way (training mode)."""
        out = self.actor(obs)
        if self.continuous:
            low, high = (torch.as_tensor(b, dtype=out.dtype, device=out.device)
                         for b in (self.spec.action_low, self.spec.action_high))
            squashed = (actions.to(out.dtype) - low) / (high - low) * 2.0 - 1.0
            return self.log_prob(out, squashed).squeeze(-1)
        choices = actions.long().reshape(*actions.shape[:2], -1)
        index = torch.zeros(choices.shape[:2], dtype=torch.long, device=out.device)
        for k, n in enumerate(self.branches):  # row-major joint index, as env_actions' unravel_index
            index = index * n + choices[..., k]
        return self._distribution(out).gather(-1, index.unsqueeze(-1)).squeeze(-1)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Actions for ``obs`` ``(copies, agents, obs_dim)``: a sample of every policy when
        ``noise > 0`` (MAAC explores by its policies' entropy; the value is not used), the most
        likely choice or the squashed mean otherwise. Inputs are normalised by running statistics."""
        training = self.actor.training
        self.actor.eval()
        try:
            out = self.actor(self._tensor(obs).transpose(0, 1))
        finally:
            self.actor.train(training)
        if noise > 0:
            actions = self._sample(out)[0]
        elif self.continuous:
            actions = torch.tanh(out.chunk(2, dim=-1)[0])
        else:
            actions = F.one_hot(out.argmax(-1), self.n_actions).to(out.dtype)
        return actions.transpose(0, 1).cpu().numpy()

    def noise(self, step: int) -> float:
        """MAAC's policies are stochastic: exploring means sampling them (always 1)."""
        return 1.0

    def random_actions(self, shape) -> np.ndarray:
        """Uniformly random actions in the learner's form, ``shape = (copies, agents)``."""
        if self.continuous:
            return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))
        return np.eye(self.n_actions)[self.rng.integers(0, self.n_actions, shape)]

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Continuous: rescaled to the env's box. Discrete: joint one-hot -> each branch's choice."""
        if self.continuous:
            return super().env_actions(actions)
        index = actions.argmax(-1)
        if self.scalar_choice:
            return index
        return np.stack(np.unravel_index(index, self.branches), axis=-1)

    # -- learning --------------------------------------------------------------------------
    def _q_taken(self, out: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The critic heads' value of the actions given: read from every action's value (discrete)."""
        return out if self.continuous else (out * actions).sum(-1, keepdim=True)

    def td_target(self, batch) -> torch.Tensor:
        """``y_i = r_i + γ (1 − d) (Q̄_i(o', a') − α log π̄_i(a'_i | o'_i))``, ``a' ~ π̄``:
        ``(agents, B, 1)``; ``d`` is 1 only for terminations."""
        rewards = self._tensor(batch.rewards).T.unsqueeze(-1)
        not_done = 1.0 - self._tensor(batch.terminated).view(1, -1, 1)
        next_obs = self._tensor(batch.next_obs).transpose(0, 1)
        with torch.no_grad():
            next_actions, next_log_pi = self._sample(self.actor_target(next_obs))
            out, _, _ = self.critic_target(next_obs, next_actions)
            next_q = self._q_taken(out, next_actions)
            return rewards + self.config.gamma * not_done * (next_q - self.config.alpha * next_log_pi)

    def update(self, actors: bool = True) -> dict:
        """One step of the critics (summed loss), then (``actors``) of every actor; then the soft
        targets. ``actors=False`` trains the critics alone (a warm-started run's first steps)."""
        c, n = self.config, self.n_agents
        b = self.buffer.sample(c.batch_size, self.rng)
        obs = self._tensor(b.obs).transpose(0, 1)  # (agents, B, obs)
        actions = self._tensor(b.actions).transpose(0, 1)

        # Critics: all agents' squared errors summed, plus the attention logits' penalty.
        y = self.td_target(b)
        out, _, logits = self.critic(obs, actions)
        q = self._q_taken(out, actions)
        value_loss = ((q - y) ** 2).mean(dim=(1, 2)).sum()
        off_diagonal = logits.masked_select(self.critic.others.bool().expand_as(logits)) if n > 1 else logits
        penalty = c.attention_penalty * n * c.attend_heads * off_diagonal.square().mean()
        critic_loss = value_loss + penalty
        self.critic_opt.zero_grad()
        critic_loss.backward()
        with torch.no_grad():
            for p in self.critic.shared_parameters():  # every agent's loss reached them
                p.grad.mul_(1.0 / n)
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.critic_grad_clip * n)
        self.critic_opt.step()
        if not actors:
            self._soft_update(actor=False)
            self.updates += 1
            return {"train/critic_loss": value_loss.item(), "train/attention_penalty": penalty.item()}

        # Actors: every agent's action sampled from its current policy, the critic's values
        # of them and the counterfactual baseline; likelihood-ratio gradient.
        policy_out = self.actor(obs)
        sampled, log_pi = self._sample(policy_out)
        if self.continuous:  # the score function at the sampled action, held fixed (not reparameterised)
            log_pi = self.log_prob(policy_out, sampled.detach())
        q, baseline = self.counterfactual(obs, policy_out.detach(), sampled.detach())
        advantage = q - baseline
        actor_loss = (log_pi * (c.alpha * log_pi.detach() - advantage)).mean(dim=(1, 2)).sum()
        if not self.continuous:
            actor_loss = actor_loss + c.logit_penalty * policy_out.square().mean(dim=(1, 2)).sum()
        demo = self.demo_loss()  # a warm start's demonstrations, kept (None without)
        if demo is not None:
            actor_loss = actor_loss + n * demo  # per agent as in MADDPG: this actor loss sums over agents
        self.actor_opt.zero_grad()
        actor_loss.backward()
        clip_grad_norm_per_member(list(self.actor.parameters()), c.grad_clip, n)
        self.actor_opt.step()

        self._soft_update()
        self.updates += 1
        return {"train/critic_loss": value_loss.item(), "train/attention_penalty": penalty.item(),
                "train/actor_loss": actor_loss.item(), "train/entropy": -log_pi.mean().item()}


    @torch.no_grad()
    def counterfactual(self, obs: torch.Tensor, policy_out: torch.Tensor, actions: torch.Tensor):
        """``Q_i(o, a)`` and the counterfactual baseline ``b_i(o, a_\\i)`` of every agent,
        ``(agents, B, 1)`` each: the expectation of ``Q_i`` over agent ``i``'s own policy with the
        others' actions held — exact from one critic pass (discrete), or the mean over
        ``baseline_samples`` samples of ``π_i`` (continuous)."""
        training = self.critic.training
        self.critic.eval()  # running statistics for q and every baseline sample alike
        try:
            out, x, _ = self.critic(obs, actions)
        finally:
            self.critic.train(training)
        q = self._q_taken(out, actions)
        if self.continuous:
            own, _ = self._sample(policy_out, k=self.config.baseline_samples)  # (agents, K, B, act)
            return q, self.critic.own_values(obs, own, x).mean(dim=1)
        return q, (self._distribution(policy_out).exp() * out).sum(-1, keepdim=True)

    @torch.no_grad()
    def _soft_update(self, actor: bool = True) -> None:
        """Polyak targets: weights, and the input normalisation's running statistics too (the
        actor's target only with ``actor``)."""
        pairs = ((self.critic_target, self.critic),) + (((self.actor_target, self.actor),) if actor else ())
        for target, source in pairs:
            polyak_update(target, source, self.config.tau)
            for t, b in zip(target.buffers(), source.buffers()):
                t.lerp_(b, self.config.tau)


#: Self-play can play snapshots of this learner's ``actor``.
HAS_ACTOR = True


def venv_state(config: MAACConfig):
    """MAAC's critics read the agents' own observations: no global state."""
    return False


def make_learner(config: MAACConfig, venv, seed: int = 0, device: str = "cpu") -> MAAC:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv``): continuous or discrete actions."""
    return MAAC(config, LearnerSpec.from_venv(venv), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> MAAC:
    """A learner saved by :meth:`MAAC.save` (a run's checkpoint)."""
    return MAAC.load(path, device=device)


def train(config: MAACConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu") -> tuple[MAAC, list[float]]:
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
