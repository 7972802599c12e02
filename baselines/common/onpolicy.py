"""What the on-policy heterogeneous-agent learners (MAPPO, HAPPO, HATRPO) share: their config
(defined in :mod:`baselines.common.config`, exported here), the rollout storage with GAE over env
copies and agents, value normalisation, per-agent actors and the centralised critic ``V(s)``.

They follow the learner protocol (:mod:`baselines.common.learner`) as the off-policy family's
sibling, and run in the same loop (:mod:`baselines.common.loop`) under the run driver, so a run
has everything an off-policy run has (run directory, trainer faults, evaluation under faults,
exact resume, TensorBoard, progress, self-play):

* ``act(obs, noise)`` samples every agent's policy (``noise > 0``) or takes its mode;
* ``observe(...)`` appends the copies' step to the rollout (``ended`` marks the copies whose
  episode ended, by termination or truncation);
* ``updates_due`` is 1 when the rollout holds ``n_steps`` steps of every copy, and ``update()``
  then trains the actors (the learner's own rule) and the critic, and empties the rollout.

**Advantages** (Schulman et al. 2016, GAE), per agent, from the critic's values of the stored
global states ``s_t`` and of the true next states ``s'_t`` (the terminal state when a copy reset)::

    δ_t = r_t + γ (1 − d_t) V(s'_t) − V(s_t),   A_t = δ_t + γ λ (1 − e_t) A_{t+1},

``d_t`` 1 for a termination, ``e_t`` 1 when the episode ended either way: a truncated episode
bootstraps from the true last state ``s'_t`` (the collection loop keeps it although the copy
resets), the standard treatment of time limits (Pardo et al. 2018, "Time Limits in Reinforcement
Learning"), and no advantage crosses an episode boundary. Returns are ``A_t + V(s_t)``.

This is *not* what HARL's ``use_proper_time_limits`` does (``compute_returns`` of
``harl/common/buffers/on_policy_critic_buffer_ep.py``, with ``masks`` and ``bad_masks`` from
``insert`` of ``harl/runners/on_policy_base_runner.py``): HARL's env workers reset a finished
copy at once, so the state stored after an episode's last step is the next episode's first and
``V`` of the true last state is never computed. At every episode end (``masks`` 0) HARL's delta
has no bootstrap, ``δ_t = r_t − V(s_t)``; at a truncation (``bad_masks`` 0: MaMuJoCo's
``bad_transition``, the episode limit reached) it then zeroes that step's advantage
(``gae = bad_masks · gae``), so the truncated last step has ``A_t = 0`` and the return target
``V(s_t)`` (its own prediction): it is left out of the actors' and the critic's learning, and the
step before it gets ``A_{t−1} = δ_{t−1}`` with no trace from it. Ours keeps the last step with
``δ_t = r_t + γ V(s'_t) − V(s_t)`` and passes it down the trace as any other step. Terminations
are treated alike (``δ_t = r_t − V(s_t)``: the last step's return is ``r_t``).

**Critic**: one network on the env's ``state()`` (the adapter's ``state`` info) with one output
per agent (``V_i(s)``: soccer's roles have their own rewards; on the faulty ant all agents' rewards
agree and so do the outputs), trained as HARL's ``VCritic``: values normalised by a
:class:`ValueNorm` of the returns, the clipped value loss with a Huber loss, ``critic_epochs``
epochs of ``critic_minibatches`` minibatches, gradient norm clipped.

**Actors**: every agent its own network (:class:`~baselines.common.nets.AgentMLP`: separate
parameters, evaluated together), continuous actions as HARL's ``DiagGaussian`` (the mean from
the network, a state-independent std ``sigmoid(θ / std_x_coef) · std_y_coef``; the sampled action
is clipped to the box for the env, the unclipped one is what the log-probabilities score),
discrete ones as one categorical per ``MultiDiscrete`` branch (log-probabilities summed over
branches). One Adam over all actors: it skips parameters without a gradient, so stepping one
agent moves that agent alone.

**Defaults** are HARL's tuned MaMuJoCo configs (``tuned_configs/mamujoco/Ant-v2-4x2/
{happo,hatrpo,mappo}/config.json`` and ``harl/configs/algos_cfgs/*.yaml``): Adam 5e-4 (eps 1e-5)
for actors and critic, three hidden layers of 128 with ReLU and LayerNorm, the input
LayerNorm'd, orthogonal initialisation (gain 0.01 on the action mean), γ 0.99, λ 0.95, 5 critic
epochs of 1 minibatch, Huber δ 10, value loss coefficient 1, gradient norms clipped at 10,
value normalisation, ``std_x_coef`` 1 and ``std_y_coef`` 0.5, no entropy bonus. HARL collects
``episode_length`` 200 steps of each of its 20 rollout threads per iteration; here ``n_steps``
200 of each env copy.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch.nn import functional as F

from baselines.common.config import OnPolicyBase  # noqa: F401 (defined with the other configs)
from baselines.common.learner import Learner, LearnerSpec
from baselines.common.nets import AgentMLP, adam
from baselines.common.rollout import RolloutStorage, ValueNorm, gae


class OnPolicyLearner(Learner):
    """The on-policy learners' shared half: policies, critic, rollout and the update's frame.

    Subclasses set ``CONFIG`` and implement :meth:`update_actors` (the rule that tells MAPPO,
    HAPPO and HATRPO apart)."""

    STATE = ("actor", "critic", "value_normalizer", "actor_opt", "critic_opt")
    #: share one actor between the agents (MAPPO's option)
    share_actor = False

    def __init__(self, config, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        self._setup(config, spec, seed, device, stream=0x0A90)
        if not spec.state_dim:
            raise ValueError("the centralised critic reads the env's global state: make the VecEnv with state=True")
        self.continuous = spec.branches is None
        n = self.n_agents
        if self.continuous:
            self.act_dim = spec.act_dim
            n_out = spec.act_dim
        else:
            self.branches = list(spec.branches)
            self.act_dim = len(self.branches)
            n_out = sum(self.branches)
        self.scalar_choice = spec.scalar_choice
        members = 1 if self.share_actor else n
        self.actor = torch.nn.Module()
        self.actor.net = AgentMLP(members, self.obs_dim, n_out, self.hidden, input_norm=config.feature_norm,
                                  out_gain=0.01)
        if self.continuous:
            self.actor.log_std = torch.nn.ParameterList(
                torch.nn.Parameter(torch.full((spec.act_dim,), float(config.std_x_coef))) for _ in range(members))
        self.actor.to(self.device)
        self.critic = AgentMLP(1, self.state_dim, n, self.hidden, input_norm=config.feature_norm).to(self.device)
        self.value_normalizer = ValueNorm(n).to(self.device)
        self.actor_opt = adam(self.actor.parameters(), lr=config.lr, eps=config.opti_eps)
        self.critic_opt = adam(self.critic.parameters(), lr=config.critic_lr, eps=config.opti_eps)
        self.buffer = RolloutStorage(config.n_steps, n, self.obs_dim, self.act_dim, self.state_dim)

    def _set_learning_rates(self) -> None:
        for opt, lr in ((self.actor_opt, self.config.lr), (self.critic_opt, self.config.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr

    # -- policies --------------------------------------------------------------------------
    def _member(self, i: int) -> int:
        return 0 if self.share_actor else i

    def member_parameters(self, i: int) -> list[torch.nn.Parameter]:
        """The parameters of agent ``i``'s actor."""
        m = self._member(i)
        params = self.actor.net.member_parameters(m)
        return params + [self.actor.log_std[m]] if self.continuous else params

    def _std(self, member) -> torch.Tensor:
        c = self.config
        return torch.sigmoid(member / c.std_x_coef) * c.std_y_coef

    def distribution(self, obs: torch.Tensor, agent: int | None = None):
        """The distribution parameters of every agent (``obs`` ``(agents, B, obs)``), or of
        ``agent`` alone (``obs`` ``(B, obs)``): ``(mean, std)`` or per-branch log-probabilities
        ``(..., sum(branches))`` (each branch's block normalised)."""
        if agent is None:
            if self.share_actor:
                n, batch = obs.shape[:2]
                out = self.actor.net(obs.reshape(1, n * batch, -1)).view(n, batch, -1)
            else:
                out = self.actor.net(obs)
        else:
            out = self.actor.net.forward_member(self._member(agent), obs)
        if not self.continuous:
            return torch.cat([torch.log_softmax(block, dim=-1) for block in out.split(self.branches, dim=-1)], dim=-1)
        if agent is None:  # one sigmoid over the stacked parameters: the same numbers as one per agent
            members = self.actor.log_std
            std = (self._std(members[0]).expand(self.n_agents, -1) if self.share_actor
                   else self._std(torch.stack(list(members)))).unsqueeze(1)
        else:
            std = self._std(self.actor.log_std[self._member(agent)])
        return out, std.expand_as(out)

    def log_prob_entropy(self, dist, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``log π(a | o)`` and the entropy, summed over action dimensions or branches: ``(...)``."""
        if self.continuous:
            mean, std = dist
            log_prob = (-0.5 * ((actions - mean) / std) ** 2 - std.log() - 0.5 * math.log(2 * math.pi)).sum(-1)
            entropy = (0.5 + 0.5 * math.log(2 * math.pi) + std.log()).sum(-1)
            return log_prob, entropy
        log_probs, entropy = [], []
        for b, block in enumerate(dist.split(self.branches, dim=-1)):
            log_probs.append(block.gather(-1, actions[..., b:b + 1].long()).squeeze(-1))
            entropy.append(-(block.exp() * block).sum(-1))
        return torch.stack(log_probs).sum(0), torch.stack(entropy).sum(0)

    def kl(self, old, new) -> torch.Tensor:
        """``KL(old || new)`` per sample, summed over action dimensions or branches."""
        if self.continuous:
            (m0, s0), (m1, s1) = old, new
            return (torch.log(s1 / s0) + (s0 ** 2 + (m0 - m1) ** 2) / (2 * s1 ** 2) - 0.5).sum(-1)
        return (old.exp() * (old - new)).sum(-1)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Actions for ``obs`` ``(copies, agents, obs_dim)``: a sample of every policy when
        ``noise > 0``, the mean or each branch's most likely choice otherwise; continuous actions
        unclipped (``env_actions`` clips them), discrete ones as branch indices."""
        return self.act_tensor(obs, noise).cpu().numpy()

    @torch.no_grad()
    def act_tensor(self, obs, noise: float = 0.0) -> torch.Tensor:
        """:meth:`act`, left a tensor on the learner's device (for an env on that device)."""
        dist = self.distribution(self._tensor(obs).transpose(0, 1))
        if self.continuous:
            mean, std = dist
            actions = mean if noise <= 0 else mean + std * torch.randn(
                mean.shape, generator=self.generator, device=mean.device, dtype=mean.dtype)
        else:
            choices = []
            for block in dist.split(self.branches, dim=-1):
                if noise <= 0:
                    choices.append(block.argmax(-1))
                else:
                    flat = block.exp().reshape(-1, block.shape[-1])
                    choices.append(torch.multinomial(flat, 1, generator=self.generator).view(block.shape[:-1]))
            actions = torch.stack(choices, dim=-1).to(torch.float32)
        return actions.transpose(0, 1)

    def noise(self, step: int) -> float:
        """On-policy learners explore by sampling their policies (always 1)."""
        return 1.0

    def random_actions(self, shape) -> np.ndarray:
        if self.continuous:
            return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))
        return np.stack([self.rng.integers(0, b, shape) for b in self.branches], axis=-1).astype(np.float32)

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Continuous: clipped to [-1, 1] and rescaled to the env's box. Discrete: the choices."""
        if self.continuous:
            return super().env_actions(np.clip(actions, -1.0, 1.0))  # the protocol's box rescaling
        choices = np.asarray(actions).astype(np.int64)
        return choices[..., 0] if self.scalar_choice else choices

    def env_actions_tensor(self, actions: torch.Tensor) -> torch.Tensor:
        """:meth:`env_actions` for a tensor, on its device: clipped to [-1, 1] and rescaled to the
        env's box, or the choices."""
        if not self.continuous:
            choices = actions.long()
            return choices[..., 0] if self.scalar_choice else choices
        low = torch.as_tensor(self.spec.action_low, dtype=actions.dtype, device=actions.device)
        high = torch.as_tensor(self.spec.action_high, dtype=actions.dtype, device=actions.device)
        return low + (actions.clamp(-1.0, 1.0) + 1.0) * 0.5 * (high - low)

    def keep_rollout_on(self, device) -> None:
        """Keep the rollout as tensors on ``device`` (the env's): each step stays there; the steps
        it holds (a resumed run's) move with it."""
        held = self.buffer.state_dict()
        self.buffer = RolloutStorage(self.config.n_steps, self.n_agents, self.obs_dim, self.act_dim, self.state_dim,
                                     device=device)
        self.buffer.load_state_dict(held)

    # -- rollout ---------------------------------------------------------------------------
    def observe(self, obs, actions, rewards, next_obs, terminated, state=None, next_state=None, ended=None) -> None:
        """Append one step of every copy (``ended``: the copies whose episode ended)."""
        if ended is None:
            raise ValueError("on-policy learners need to know which copies' episodes ended (ended=...)")
        scale = self.config.reward_scale
        scaled = rewards * scale if isinstance(rewards, torch.Tensor) else scale * np.asarray(rewards)
        self.buffer.add(obs=obs, actions=actions, rewards=scaled,
                        terminated=terminated, ended=ended, state=state, next_state=next_state)

    def updates_due(self, step: int, n_copies: int) -> int:
        """One update when the rollout is full."""
        return int(self.buffer.full())

    # -- learning --------------------------------------------------------------------------
    def values(self, states: torch.Tensor) -> torch.Tensor:
        """The critic's (normalised) values ``(..., agents)`` of states ``(..., state)``."""
        shape = states.shape[:-1]
        return self.critic(states.reshape(1, -1, states.shape[-1]))[0].view(*shape, self.n_agents)

    def _denormalize(self, values: torch.Tensor) -> torch.Tensor:
        return self.value_normalizer.denormalize(values) if self.config.value_norm else values

    def advantages(self, data: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """GAE advantages and returns ``(T, copies, agents)`` of the rollout, and the critic's
        (normalised) values of its states."""
        with torch.no_grad():
            values = self.values(data["state"])
            next_values = self._denormalize(self.values(data["next_state"]))
            advantages, returns = gae(data["rewards"], self._denormalize(values), next_values, data["terminated"],
                                      data["ended"], self.config.gamma, self.config.gae_lambda)
        return advantages, returns, values

    def update(self) -> dict:
        """Train the actors (the learner's rule), then the critic, on the full rollout; empty it."""
        size = self.buffer.size
        data = {k: self._tensor(v[:size]) for k, v in self.buffer.arrays.items()}
        advantages, returns, values = self.advantages(data)
        batch = advantages.shape[0] * advantages.shape[1]
        flat = advantages.reshape(batch, self.n_agents)
        normalised = (flat - flat.mean()) / (flat.std(unbiased=False) + 1e-5)  # over all agents (HARL's EP)
        obs = data["obs"].reshape(batch, self.n_agents, -1).transpose(0, 1)  # (agents, B, obs)
        actions = data["actions"].reshape(batch, self.n_agents, -1).transpose(0, 1)
        losses = self.update_actors(obs, actions, normalised.T.contiguous())
        losses.update(self.update_critic(data["state"].reshape(batch, -1), returns.reshape(batch, -1),
                                         values.reshape(batch, -1)))
        self.buffer.clear()
        self.updates += 1
        return losses

    def update_actors(self, obs: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor) -> dict:
        """Train the actors on ``obs`` ``(agents, B, obs)``, ``actions`` ``(agents, B, act)`` and the
        normalised ``advantages`` ``(agents, B)``; return the losses under ``train/``."""
        raise NotImplementedError

    def _minibatches(self, size: int, count: int):
        order = torch.as_tensor(self.rng.permutation(size), device=self.device)
        return order.chunk(count)

    def _agent_order(self) -> list[int]:
        return list(range(self.n_agents)) if self.config.fixed_order else [int(i) for i in self.rng.permutation(self.n_agents)]

    def update_critic(self, states: torch.Tensor, returns: torch.Tensor, old_values: torch.Tensor) -> dict:
        """HARL's ``VCritic.train``: the clipped value loss (Huber) on normalised targets."""
        c = self.config
        total = 0.0
        for _ in range(c.critic_epochs):
            for index in self._minibatches(len(states), c.critic_minibatches):
                values = self.values(states[index])
                target = returns[index]
                if c.value_norm:
                    self.value_normalizer.update(target)
                    target = self.value_normalizer.normalize(target)
                loss = self._value_error(target - values)
                if c.clip_value_loss:
                    clipped = old_values[index] + (values - old_values[index]).clamp(-c.clip_param, c.clip_param)
                    loss = torch.max(loss, self._value_error(target - clipped))
                loss = c.value_loss_coef * loss.mean()
                self.critic_opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.max_grad_norm)
                self.critic_opt.step()
                total += loss.item()
        return {"train/value_loss": total / (c.critic_epochs * c.critic_minibatches)}

    def _value_error(self, error: torch.Tensor) -> torch.Tensor:
        delta = self.config.huber_delta
        if delta > 0:
            return F.huber_loss(error, torch.zeros_like(error), reduction="none", delta=delta)
        return 0.5 * error ** 2

    def ppo_surrogate(self, ratio: torch.Tensor, advantages: torch.Tensor) -> torch.Tensor:
        """PPO's clipped surrogate per sample (to be maximised)."""
        clip = self.config.clip_param
        return torch.min(ratio * advantages, ratio.clamp(1 - clip, 1 + clip) * advantages)


def spec_of(venv) -> LearnerSpec:
    """The learner spec of ``venv`` (a ``PettingZooVecEnv`` made with ``state=True``), with the
    size of the env's global state."""
    state_space = getattr(venv.unwrapped, "state_space", None)
    if state_space is None:
        raise ValueError("the centralised critic reads the env's global state: make the VecEnv with state=True "
                         "over an env with state()")
    return LearnerSpec.from_venv(venv, state_dim=int(np.prod(state_space.shape)))


def venv_state(config) -> bool:
    """The centralised critic reads the env's global state."""
    return True
