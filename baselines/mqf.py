"""MQF — Mixed Q-Functionals (Findik & Ahmadzadeh 2024) over Q-functionals (Lobel et al. 2023).

Each agent's network maps its observation to the coefficients of ``Q_i(o_i, ·)`` over an action
basis (:mod:`baselines.common.basis`): ``Q_i(o_i, a_i) = c_i(o_i) · φ(a_i)``. The greedy action is
the best of ``n_samples`` uniformly sampled actions, scored in one matrix product against their
basis table. The agents' values are mixed by a VDN sum (Sunehag et al. 2018) into the joint
``Q_tot = Σ_i Q_i`` trained on the team reward; ``mixer="none"`` gives independent
Q-functionals (IQF), each agent trained on its own reward.

Every agent's coefficient network is one :class:`~baselines.common.nets.BatchedMLP`; transitions
are joint (:class:`~baselines.common.buffers.JointReplayBuffer`): the mixer sums the agents'
values of the same transition. Defaults: Legendre basis (the papers' default family), Adam 1e-3,
batch 256, soft target updates (tau 0.005), Gaussian exploration around the greedy action, and,
from the official MQF code (Findik's ``Mixed_Q-Functionals``, ``hyper_parameters/global.hyper``),
coefficient scaling with exponent 2 (each coefficient divided by the squared norm of its
multi-index). Greedy choices score 1000 actions drawn from a table of 100,000 uniform actions
whose basis values are computed once (the official code's ``use_precomputed_basis``).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import torch

from baselines.common.basis import ActionBasis, greedy_from_samples
from baselines.common.buffers import JointReplayBuffer
from baselines.common.config import option
from baselines.common.nets import BatchedMLP, polyak_update
from baselines.common.offpolicy import OffPolicyConfig, OffPolicyLearner, run_off_policy

MIXERS = ("vdn", "none")


@dataclasses.dataclass
class MQFConfig(OffPolicyConfig):
    """MQF / IQF hyperparameters (the shared off-policy ones and its own)."""

    basis: str = option("legendre", "action basis: legendre, polynomial or fourier")
    rank: int = option(3, "total degree of the basis")
    n_samples: int = option(1000, "uniformly sampled actions scored for each greedy choice")
    precomputed: int = option(100_000, "uniform actions whose basis values are computed once; each greedy choice "
                              "scores n_samples of them drawn at random (0: fresh actions every time)")
    coefficient_scaling: float = option(2.0, "the coefficient of basis term alpha is divided by |alpha|^this "
                                        "(0: no scaling)")
    mixer: str = option("vdn", "'vdn': sum the agents' Q into the team's; 'none': independent (IQF)")
    lr: float = option(1e-3, "Adam step size")

    def __post_init__(self):
        if self.mixer not in MIXERS:
            raise ValueError(f"Unknown mixer {self.mixer!r}; valid: {', '.join(MIXERS)}")
        if self.precomputed and self.precomputed < self.n_samples:
            raise ValueError(f"precomputed ({self.precomputed}) must be 0 or at least n_samples ({self.n_samples})")


class MQF(OffPolicyLearner):
    """The learner: coefficient networks, their targets, the basis and the joint buffer."""

    CONFIG = MQFConfig
    STATE = ("net", "target", "optimizer")
    LEGACY = {"coefficient_scaling": 0.0, "precomputed": 0}  # checkpoints from before both existed

    def __init__(self, config: MQFConfig, n_agents: int, obs_dim: int, act_dim: int):
        self.config = config
        self.n_agents, self.obs_dim, self.act_dim = n_agents, obs_dim, act_dim
        torch.manual_seed(config.seed)
        self.basis = ActionBasis(config.basis, act_dim, config.rank)
        hidden = tuple(int(h) for h in config.hidden.split(","))
        self.net = BatchedMLP(n_agents, obs_dim, self.basis.n_features, hidden, "relu")
        self.target = copy.deepcopy(self.net)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.lr)
        self.buffer = JointReplayBuffer(config.buffer_size, n_agents, obs_dim, act_dim)
        self.rng = np.random.default_rng([config.seed, 0x51])
        self.generator = torch.Generator().manual_seed(config.seed)
        # Coefficient scaling (the official code's coefficient_scaling_exponent): term alpha's
        # coefficient is divided by |alpha|^p, so high-order terms start small; |0| counts as 1.
        norms = torch.as_tensor(np.linalg.norm(self.basis.alpha, axis=1), dtype=torch.float32).clamp_min(1.0)
        self._coefficient_scale = norms.pow(-config.coefficient_scaling)
        if config.precomputed:
            self._table_actions = self._uniform_actions(config.precomputed)
            self._table = self.basis(self._table_actions)
        self.updates = 0

    def _uniform_actions(self, n: int) -> torch.Tensor:
        return torch.rand(n, self.act_dim, generator=self.generator) * 2 - 1

    def _samples(self):
        """``n_samples`` uniform actions and their basis values: drawn from the precomputed
        table, or fresh."""
        n = self.config.n_samples
        if self.config.precomputed:
            index = torch.randint(self.config.precomputed, (n,), generator=self.generator)
            return self._table_actions[index], self._table[index]
        samples = self._uniform_actions(n)
        return samples, self.basis(samples)

    def coefficients(self, net, obs: torch.Tensor) -> torch.Tensor:
        """Every agent's basis coefficients, scaled: ``obs (B, agents, obs_dim)`` -> ``(agents, B, K)``."""
        return net(obs.transpose(0, 1)) * self._coefficient_scale

    def q_values(self, net, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``Q_i(o_i, a_i)`` for ``obs (B, agents, obs_dim)``, ``actions (B, agents, act_dim)`` -> ``(B, agents)``."""
        features = self.basis(actions.transpose(0, 1))  # (agents, B, K)
        return (self.coefficients(net, obs) * features).sum(-1).T

    def greedy(self, net, obs: torch.Tensor):
        """Greedy actions and values of every agent: ``(B, agents, act_dim)``, ``(B, agents)``."""
        samples, table = self._samples()
        coefficients = self.coefficients(net, obs)  # (agents, B, K)
        actions, values = greedy_from_samples(coefficients.reshape(-1, coefficients.shape[-1]), table, samples)
        batch = obs.shape[0]
        return (actions.reshape(self.n_agents, batch, -1).transpose(0, 1),
                values.reshape(self.n_agents, batch).T)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        actions, _ = self.greedy(self.net, torch.as_tensor(obs, dtype=torch.float32))
        actions = actions.numpy()
        if noise > 0:
            actions = actions + self.rng.normal(0.0, noise, actions.shape)
        return np.clip(actions, -1.0, 1.0)

    def random_actions(self, shape) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))

    def to_env(self, actions):
        return None  # continuous actions in [-1, 1]: the loop rescales them

    def update(self) -> dict:
        c = self.config
        b = self.buffer.sample(c.batch_size, self.rng)
        obs, actions = torch.as_tensor(b.obs), torch.as_tensor(b.actions)
        next_obs, rewards = torch.as_tensor(b.next_obs), torch.as_tensor(b.rewards)
        not_done = 1.0 - torch.as_tensor(b.terminated)
        with torch.no_grad():
            _, next_values = self.greedy(self.target, next_obs)  # max over sampled actions, per agent
        q = self.q_values(self.net, obs, actions)  # (B, agents)
        if c.mixer == "vdn":
            # One TD error per joint transition: Σ_i Q_i against the team reward + Σ_i max Q'_i.
            target = rewards.mean(dim=1) + c.gamma * not_done * next_values.sum(dim=1)
            loss = torch.nn.functional.mse_loss(q.sum(dim=1), target)
        else:
            target = rewards + c.gamma * not_done[:, None] * next_values
            loss = torch.nn.functional.mse_loss(q, target)
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), c.grad_clip)
        self.optimizer.step()
        polyak_update(self.target, self.net, c.tau)
        self.updates += 1
        return {"losses/td": loss.item()}


def venv_state(config: MQFConfig) -> bool:
    """The ``state=`` argument of the training VecEnv: MQF's agents read only their observations."""
    return False


def make_learner(config: MQFConfig, venv) -> MQF:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv`` with Box actions)."""
    if venv.action_space.dtype.kind != "f":
        raise TypeError(f"MQF is for Box actions; the env's action space is {venv.action_space}")
    return MQF(config, venv.n_agents, venv.observation_space.shape[0], venv.action_space.shape[0])


def load_learner(path: str) -> MQF:
    """A learner saved by :meth:`MQF.save` (a run's checkpoint)."""
    return MQF.load(path)


def train(config: MQFConfig, env_fns) -> tuple[MQF, list[float]]:
    """Train on the env copies made by ``env_fns``; returns the learner and the episode returns."""
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = PettingZooVecEnv(env_fns)
    learner = make_learner(config, venv)
    returns = run_off_policy(learner, venv, config.total_steps, config.learning_starts, config.updates_per_step,
                             config.seed)
    return learner, returns
