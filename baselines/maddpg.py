"""MADDPG (Lowe et al. 2017): one centralized critic per agent on the global state (the env's
``state()``, as FACMAC's MaMuJoCo critics) or on all observations (the original paper), plus the
joint action. Continuous actions: deterministic tanh actors with Gaussian exploration. Discrete actions
(``Discrete``/``MultiDiscrete``, e.g. soccer twos): actors output logits per action branch and act
with straight-through Gumbel-softmax samples (one-hot forward, relaxed gradients; temperature 1)
— the hard variant of EPyMARL's MADDPG (Papoudakis et al. 2021). The official MADDPG code for
its discrete particle worlds feeds the relaxed (soft) sample to the critic instead; from it we
keep the small ``1e-3 · logits²`` penalty on the actor.

Reads top to bottom: networks (every agent's actor and critic evaluated as one batched network,
:class:`~baselines.common.nets.BatchedMLP`), the update, the training loop; the config,
:class:`~baselines.common.config.MADDPGConfig`, is defined with the other configs. Defaults
follow FACMAC's MaMuJoCo configuration (Peng et al. 2021): Adam 1e-3 for actors and critics,
gamma 0.99, batch 100, Gaussian noise annealed from 0.2 to 0.05, gradient clipping 0.5, soft
target updates.

Transitions are stored jointly (:class:`~baselines.common.buffers.JointReplayBuffer`): a sampled
row holds every agent's part of the same env step. The env copies come from
:class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` (a slot per copy and agent), whose slot
arrays are reshaped to ``(copies, agents, ...)``.

With ``critic_input="state"`` every critic reads ``state_dim + n_agents * act_dim`` numbers, the
same for 2 or 8 agents; on all observations (``"obs"``) it reads ``n_agents * (obs_dim +
act_dim)``, so ``n`` critics cost about ``n²``. ``"auto"`` (the default) takes the state when the
env provides one (both of this package's envs do).
"""

from __future__ import annotations

import copy
import sys

import numpy as np
import torch

# MADDPGConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import CRITIC_INPUTS, MADDPGConfig  # noqa: F401 (CRITIC_INPUTS: as before)
from baselines.common.nets import BatchedMLP, adam, gumbel_softmax_st, polyak_update
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.offpolicy import OffPolicyLearner


class MADDPG(OffPolicyLearner):
    """The learner: actors, critics, targets, optimisers and the joint buffer."""

    CONFIG = MADDPGConfig
    STATE = ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")

    def __init__(self, config: MADDPGConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        """``spec.branches``: choices per discrete action branch (``None``: ``spec.act_dim``
        continuous actions); ``spec.state_dim > 0``: the critics read the global state instead
        of all observations."""
        self._setup(config, spec, seed, device, stream=0x4D)
        self.branches = None if spec.branches is None else list(spec.branches)
        self.scalar_choice = spec.scalar_choice
        act_dim = spec.act_dim
        if self.branches is not None:
            act_dim = sum(self.branches)  # one-hot per branch, concatenated
            self._splits = np.cumsum(self.branches)[:-1].tolist()
        self.act_dim = act_dim
        n_agents = self.n_agents
        critic_in = (self.state_dim or n_agents * self.obs_dim) + n_agents * act_dim
        output = "tanh" if self.branches is None else "identity"  # continuous actions or logits
        self.actor = BatchedMLP(n_agents, self.obs_dim, act_dim, self.hidden, "relu", output).to(self.device)
        self.critic = BatchedMLP(n_agents, critic_in, 1, self.hidden, "relu").to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_opt = adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = adam(self.critic.parameters(), lr=config.critic_lr)
        self._make_buffer(act_dim)

    def _set_learning_rates(self) -> None:
        for opt, lr in ((self.actor_opt, self.config.actor_lr), (self.critic_opt, self.config.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr

    # -- acting ----------------------------------------------------------------------------
    def _sample(self, logits: torch.Tensor) -> torch.Tensor:
        """Straight-through Gumbel-softmax samples, one per action branch, concatenated."""
        parts = torch.split(logits, self.branches, dim=-1)
        return torch.cat([gumbel_softmax_st(p, generator=self.generator) for p in parts], dim=-1)

    def _policy(self, actor, obs: torch.Tensor, explore: bool = True) -> torch.Tensor:
        """Actions in critic form: tanh outputs, or per-branch one-hots (Gumbel ST samples)."""
        out = actor(obs)
        if self.branches is None:
            return out
        if explore:
            return self._sample(out)
        parts = torch.split(out, self.branches, dim=-1)
        return torch.cat([torch.nn.functional.one_hot(p.argmax(-1), p.shape[-1]).to(out.dtype) for p in parts], -1)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Actions for ``obs`` of shape ``(copies, agents, obs_dim)``.

        Continuous: the actor's output plus Gaussian noise of std ``noise``, clipped. Discrete: a
        Gumbel-softmax sample when ``noise > 0`` (exploring), the argmax otherwise.
        """
        x = self._tensor(obs).transpose(0, 1)  # (agents, copies, obs)
        actions = self._policy(self.actor, x, explore=noise > 0).transpose(0, 1).cpu().numpy()
        if self.branches is not None:
            return actions
        if noise > 0:
            actions = actions + self.rng.normal(0.0, noise, actions.shape)
        return np.clip(actions, -1.0, 1.0)

    def demo_log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``(agents, batch)`` log-likelihoods of the env actions ``actions`` (``(agents, batch,
        branches)`` choices) under each actor's per-branch softmax, for behaviour cloning
        (:mod:`baselines.common.demonstrations`). Continuous actors are deterministic: the negative
        squared error of the tanh output from the action rescaled to [-1, 1] stands in."""
        out = self.actor(obs)
        if self.branches is None:
            low, high = (torch.as_tensor(b, dtype=out.dtype, device=out.device)
                         for b in (self.spec.action_low, self.spec.action_high))
            target = (actions.to(out.dtype) - low) / (high - low) * 2.0 - 1.0
            return -(out - target).square().sum(-1)
        choices = actions.long().reshape(*actions.shape[:2], -1)
        parts = torch.split(out, self.branches, dim=-1)
        return sum(torch.log_softmax(p, -1).gather(-1, choices[..., k:k + 1]).squeeze(-1) for k, p in enumerate(parts))

    def random_actions(self, shape) -> np.ndarray:
        """Uniformly random actions in the learner's action form, ``shape = (copies, agents)``."""
        if self.branches is None:
            return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))
        parts = [np.eye(n)[self.rng.integers(0, n, shape)] for n in self.branches]
        return np.concatenate(parts, axis=-1)

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Continuous: rescaled to the env's box. Discrete: per-branch one-hots -> choice indices."""
        if self.branches is None:
            return super().env_actions(actions)
        choices = np.stack([p.argmax(-1) for p in np.split(actions, self._splits, axis=-1)], axis=-1)
        return choices[..., 0] if self.scalar_choice else choices

    # -- learning --------------------------------------------------------------------------
    @staticmethod
    def _context(obs: torch.Tensor, state: torch.Tensor | None) -> torch.Tensor:
        """What the critics see besides the actions: the state, or all observations: (B, in)."""
        return obs.reshape(obs.shape[0], -1) if state is None else state

    def _critic_input(self, context: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Context and joint action, flattened, given to every agent's critic: (agents, B, in)."""
        batch = context.shape[0]
        joint = torch.cat((context, actions.reshape(batch, -1)), dim=1)
        return joint.unsqueeze(0).expand(self.n_agents, -1, -1)

    def td_target(self, batch) -> torch.Tensor:
        """The critics' target ``y_i = r_i + γ (1 − d) Q'_i(x', μ'_1(o'_1), …, μ'_N(o'_N))``:
        ``(agents, B, 1)``. ``d`` is 1 only for terminations (truncated episodes bootstrap)."""
        rewards = self._tensor(batch.rewards).T.unsqueeze(-1)  # (agents, B, 1)
        not_done = 1.0 - self._tensor(batch.terminated).view(1, -1, 1)
        next_obs = self._tensor(batch.next_obs)
        next_state = None if batch.next_state is None else self._tensor(batch.next_state)
        with torch.no_grad():
            next_actions = self._policy(self.actor_target, next_obs.transpose(0, 1)).transpose(0, 1)
            target_q = self.critic_target(self._critic_input(self._context(next_obs, next_state), next_actions))
            return rewards + self.config.gamma * not_done * target_q

    def update(self, actors: bool = True) -> dict:
        """One gradient step of every critic and (``actors``) every actor; then the soft target
        update. ``actors=False`` trains the critics alone (a warm-started run's first steps)."""
        c = self.config
        b = self.buffer.sample(c.batch_size, self.rng)
        obs, actions = self._tensor(b.obs), self._tensor(b.actions)
        state = None if b.state is None else self._tensor(b.state)
        context = self._context(obs, state)

        # Critics: regress Q_i(x, a_1, ..., a_N) on y_i (one summed loss, all critics together).
        y = self.td_target(b)
        q = self.critic(self._critic_input(context, actions))
        critic_loss = torch.nn.functional.mse_loss(q, y)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.grad_clip)
        self.critic_opt.step()
        if not actors:
            polyak_update(self.critic_target, self.critic, c.tau)
            self.updates += 1
            return {"train/critic_loss": critic_loss.item()}

        # Actors: each agent i ascends Q_i with its own action from its actor and the others'
        # actions as stored (only mu_i's parameters get agent i's gradient).
        logits = self.actor(obs.transpose(0, 1))  # (agents, B, act): actions, or logits
        mine = logits if self.branches is None else self._sample(logits)
        eye = torch.eye(self.n_agents, device=self.device).view(self.n_agents, 1, self.n_agents, 1)
        stored = actions.unsqueeze(0).expand(self.n_agents, -1, -1, -1)  # (agents, B, agents, act)
        own = mine.unsqueeze(2).expand(-1, -1, self.n_agents, -1)
        joint = eye * own + (1.0 - eye) * stored  # member i: agent i's action replaced by mu_i(o_i)
        batch = obs.shape[0]
        critic_in = torch.cat((context.unsqueeze(0).expand(self.n_agents, -1, -1),
                               joint.reshape(self.n_agents, batch, -1)), dim=2)
        self.critic.requires_grad_(False)  # the actors' gradient flows through the critics' inputs
        actor_loss = -self.critic(critic_in).mean()  # only: no work on the critics' weight gradients
        self.critic.requires_grad_(True)
        if self.branches is not None:
            actor_loss = actor_loss + 1e-3 * (logits**2).mean()  # the official code's logit penalty
        demo = self.demo_loss()  # a warm start's demonstrations, kept (None without)
        if demo is not None:
            actor_loss = actor_loss + demo
        self.actor_opt.zero_grad()
        actor_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), c.grad_clip)
        self.actor_opt.step()

        polyak_update(self.critic_target, self.critic, c.tau)
        polyak_update(self.actor_target, self.actor, c.tau)
        self.updates += 1
        return {"train/critic_loss": critic_loss.item(), "train/actor_loss": actor_loss.item()}


#: Self-play can play snapshots of this learner's ``actor``.
HAS_ACTOR = True


def venv_state(config: MADDPGConfig):
    """The ``state=`` argument of the training VecEnv that ``config.critic_input`` needs."""
    return {"obs": False, "state": True, "auto": "auto"}[config.critic_input]


def make_learner(config: MADDPGConfig, venv, seed: int = 0, device: str = "cpu") -> MADDPG:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv``): continuous or discrete actions, with
    critics on the global state when ``config.critic_input`` asks for it (``"auto"``: when the
    VecEnv was made with ``state=True`` or ``"auto"`` over an env that has one)."""
    state_space = getattr(venv.unwrapped, "state_space", None)
    if config.critic_input == "state" and state_space is None:
        raise ValueError("critic_input='state' needs a VecEnv made with state=True over an env with state()")
    state_dim = 0 if config.critic_input == "obs" or state_space is None else int(np.prod(state_space.shape))
    return MADDPG(config, LearnerSpec.from_venv(venv, state_dim), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> MADDPG:
    """A learner saved by :meth:`MADDPG.save` (a run's checkpoint)."""
    return MADDPG.load(path, device=device)


def train(config: MADDPGConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu") -> tuple[MADDPG, list[float]]:
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
