"""MADDPG (Lowe et al. 2017): one centralized critic per agent on the global state (the env's
``state()``, as FACMAC's MaMuJoCo critics) or on all observations (the original paper), plus the
joint action. Continuous actions: deterministic tanh actors with Gaussian exploration. Discrete actions
(``Discrete``/``MultiDiscrete``, e.g. soccer twos): actors output logits per action branch and act
with straight-through Gumbel-softmax samples (one-hot forward, relaxed gradients), as the
official MADDPG code does for its discrete particle worlds (temperature 1, plus its small
``1e-3 · logits²`` penalty on the actor).

Reads top to bottom: config, networks (every agent's actor and critic evaluated as one batched
network, :class:`~baselines.common.nets.BatchedMLP`), the update, the training loop. Defaults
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
import dataclasses

import numpy as np
import torch

from baselines.common.buffers import JointReplayBuffer
from baselines.common.config import option
from baselines.common.nets import BatchedMLP, gumbel_softmax_st, polyak_update
from baselines.common.offpolicy import OffPolicyConfig, OffPolicyLearner, run_off_policy


@dataclasses.dataclass
class MADDPGConfig(OffPolicyConfig):
    """MADDPG hyperparameters (the shared off-policy ones, with FACMAC's defaults, and its own)."""

    actor_lr: float = option(1e-3, "Adam step size of the actors")
    critic_lr: float = option(1e-3, "Adam step size of the critics")
    tau: float = option(0.001, "soft target update rate")
    batch_size: int = option(100, "joint transitions per update")
    grad_clip: float = option(0.5, "gradient norm clipping")
    critic_input: str = option("auto", "what the critics see besides the joint action: state, obs, or auto "
                               "(state when the env has one)")

    def __post_init__(self):
        if self.critic_input not in CRITIC_INPUTS:
            raise ValueError(f"Unknown critic_input {self.critic_input!r}; valid: {', '.join(CRITIC_INPUTS)}")


CRITIC_INPUTS = ("auto", "state", "obs")


class MADDPG(OffPolicyLearner):
    """The learner: actors, critics, targets, optimisers and the joint buffer."""

    CONFIG = MADDPGConfig
    STATE = ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")

    def __init__(self, config: MADDPGConfig, n_agents: int, obs_dim: int, act_dim: int, branches=None,
                 scalar_choice: bool = False, state_dim: int = 0):
        """``branches``: choices per discrete action branch (``None``: ``act_dim`` continuous
        actions); ``scalar_choice``: the env takes one integer (a ``Discrete`` space);
        ``state_dim > 0``: the critics read the global state instead of all observations."""
        self.config = config
        self.branches = None if branches is None else [int(b) for b in branches]
        self.scalar_choice = bool(scalar_choice)
        if self.branches is not None:
            act_dim = sum(self.branches)  # one-hot per branch, concatenated
            self._splits = np.cumsum(self.branches)[:-1].tolist()
        self.n_agents, self.obs_dim, self.act_dim = n_agents, obs_dim, act_dim
        torch.manual_seed(config.seed)
        hidden = tuple(int(h) for h in config.hidden.split(","))
        self.state_dim = int(state_dim)
        critic_in = (self.state_dim or n_agents * obs_dim) + n_agents * act_dim
        output = "tanh" if self.branches is None else "identity"  # continuous actions or logits
        self.actor = BatchedMLP(n_agents, obs_dim, act_dim, hidden, "relu", output)
        self.critic = BatchedMLP(n_agents, critic_in, 1, hidden, "relu")
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self.buffer = JointReplayBuffer(config.buffer_size, n_agents, obs_dim, act_dim, state_dim=self.state_dim)
        self.rng = np.random.default_rng([config.seed, 0x4D])  # its own stream, not the envs'
        self.updates = 0

    # -- acting ----------------------------------------------------------------------------
    def _policy(self, actor, obs: torch.Tensor, explore: bool = True) -> torch.Tensor:
        """Actions in critic form: tanh outputs, or per-branch one-hots (Gumbel ST samples)."""
        out = actor(obs)
        if self.branches is None:
            return out
        parts = torch.split(out, self.branches, dim=-1)
        if explore:
            return torch.cat([gumbel_softmax_st(p) for p in parts], dim=-1)
        return torch.cat([torch.nn.functional.one_hot(p.argmax(-1), p.shape[-1]).to(out.dtype) for p in parts], -1)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Actions for ``obs`` of shape ``(copies, agents, obs_dim)``.

        Continuous: the actor's output plus Gaussian noise of std ``noise``, clipped. Discrete: a
        Gumbel-softmax sample when ``noise > 0`` (exploring), the argmax otherwise.
        """
        x = torch.as_tensor(obs, dtype=torch.float32).transpose(0, 1)  # (agents, copies, obs)
        actions = self._policy(self.actor, x, explore=noise > 0).transpose(0, 1).numpy()
        if self.branches is not None:
            return actions
        if noise > 0:
            actions = actions + self.rng.normal(0.0, noise, actions.shape)
        return np.clip(actions, -1.0, 1.0)

    def random_actions(self, shape) -> np.ndarray:
        """Uniformly random actions in the learner's action form, ``shape = (copies, agents)``."""
        if self.branches is None:
            return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))
        parts = [np.eye(n)[self.rng.integers(0, n, shape)] for n in self.branches]
        return np.concatenate(parts, axis=-1)

    def to_env(self, actions: np.ndarray):
        """Discrete: per-branch one-hots -> choice indices (None for continuous: rescaled by the loop)."""
        if self.branches is None:
            return None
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

    def update(self) -> dict:
        """One gradient step of every critic and every actor; then the soft target update."""
        c = self.config
        b = self.buffer.sample(c.batch_size, self.rng)
        obs = torch.as_tensor(b.obs)
        actions = torch.as_tensor(b.actions)
        rewards = torch.as_tensor(b.rewards).T.unsqueeze(-1)  # (agents, B, 1)
        next_obs = torch.as_tensor(b.next_obs)
        not_done = 1.0 - torch.as_tensor(b.terminated).view(1, -1, 1)
        state = None if b.state is None else torch.as_tensor(b.state)
        next_state = None if b.next_state is None else torch.as_tensor(b.next_state)
        context, next_context = self._context(obs, state), self._context(next_obs, next_state)

        # Critics: y_i = r_i + gamma * Q'_i(x', mu'_1(o'_1), ..., mu'_N(o'_N)).
        with torch.no_grad():
            next_actions = self._policy(self.actor_target, next_obs.transpose(0, 1)).transpose(0, 1)
            target_q = self.critic_target(self._critic_input(next_context, next_actions))
            y = rewards + c.gamma * not_done * target_q
        q = self.critic(self._critic_input(context, actions))
        critic_loss = torch.nn.functional.mse_loss(q, y)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.grad_clip)
        self.critic_opt.step()

        # Actors: each agent i ascends Q_i with its own action from its actor and the others'
        # actions as stored (only mu_i's parameters get agent i's gradient).
        logits = self.actor(obs.transpose(0, 1))  # (agents, B, act): actions, or logits
        if self.branches is None:
            mine = logits
        else:
            parts = torch.split(logits, self.branches, dim=-1)
            mine = torch.cat([gumbel_softmax_st(p) for p in parts], dim=-1)
        eye = torch.eye(self.n_agents).view(self.n_agents, 1, self.n_agents, 1)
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
        self.actor_opt.zero_grad()
        actor_loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), c.grad_clip)
        self.actor_opt.step()

        polyak_update(self.critic_target, self.critic, c.tau)
        polyak_update(self.actor_target, self.actor, c.tau)
        self.updates += 1
        return {"losses/critic": critic_loss.item(), "losses/actor": actor_loss.item()}

    def _extra_state(self) -> dict:
        return {"branches": self.branches, "scalar_choice": self.scalar_choice, "state_dim": self.state_dim}


def venv_state(config: MADDPGConfig):
    """The ``state=`` argument of the training VecEnv that ``config.critic_input`` needs."""
    return {"obs": False, "state": True, "auto": "auto"}[config.critic_input]


def make_learner(config: MADDPGConfig, venv) -> MADDPG:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv``): continuous or discrete actions, with
    critics on the global state when ``config.critic_input`` asks for it (``"auto"``: when the
    VecEnv was made with ``state=True`` or ``"auto"`` over an env that has one)."""
    import gymnasium

    space = venv.action_space
    obs_dim = venv.observation_space.shape[0]
    state_space = getattr(venv.unwrapped, "state_space", None)
    if config.critic_input == "state" and state_space is None:
        raise ValueError("critic_input='state' needs a VecEnv made with state=True over an env with state()")
    state_dim = 0 if config.critic_input == "obs" or state_space is None else int(np.prod(state_space.shape))
    if isinstance(space, gymnasium.spaces.Box):
        return MADDPG(config, venv.n_agents, obs_dim, space.shape[0], state_dim=state_dim)
    if isinstance(space, (gymnasium.spaces.Discrete, gymnasium.spaces.MultiDiscrete)):
        branches = [int(space.n)] if isinstance(space, gymnasium.spaces.Discrete) else space.nvec.tolist()
        return MADDPG(config, venv.n_agents, obs_dim, 0, branches=branches,
                      scalar_choice=isinstance(space, gymnasium.spaces.Discrete), state_dim=state_dim)
    raise TypeError(f"MADDPG needs Box, Discrete or MultiDiscrete actions, got {space}")


def load_learner(path: str) -> MADDPG:
    """A learner saved by :meth:`MADDPG.save` (a run's checkpoint)."""
    return MADDPG.load(path)


def train(config: MADDPGConfig, env_fns) -> tuple[MADDPG, list[float]]:
    """Train on the env copies made by ``env_fns``; returns the learner and the episode returns."""
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = PettingZooVecEnv(env_fns, state=venv_state(config))
    learner = make_learner(config, venv)
    returns = run_off_policy(learner, venv, config.total_steps, config.learning_starts, config.updates_per_step,
                             config.seed)
    return learner, returns
