"""MQF — Mixed Q-Functionals (Findik & Ahmadzadeh 2024) over Q-functionals (Lobel et al. 2023).

Each agent's network maps its observation to the coefficients of ``Q_i(o_i, ·)`` over an action
basis (:mod:`baselines.common.basis`): ``Q_i(o_i, a_i) = c_i(o_i) · φ(a_i)``. The greedy action is
the best of ``n_samples`` uniformly sampled actions, scored in one matrix product against their
basis table. The agents' values are mixed into the joint ``Q_tot`` trained on the team reward:
by a VDN sum ``Q_tot = Σ_i Q_i`` (Sunehag et al. 2018; the default), or by QMIX's monotonic
mixing network on the env's global state (``mixer="qmix"``, Rashid et al. 2018:
:class:`~baselines.common.mixers.QMixer`, with a Polyak target of its own) — QMIX over
Q-functionals, for continuous actions: the greedy joint action is still every agent's greedy
action, since ``Q_tot`` grows with every ``Q_i``. ``mixer="none"`` gives independent
Q-functionals (IQF), each agent trained on its own reward.

Every agent's coefficient network is one :class:`~baselines.common.nets.BatchedMLP`; transitions
are joint (:class:`~baselines.common.buffers.JointReplayBuffer`): the mixer sums the agents'
values of the same transition. Defaults: Legendre basis (the papers' default family), Adam 1e-3,
batch 256, soft target updates (tau 0.005), Gaussian exploration around the greedy action, and,
from the official MQF code (Findik's ``Mixed_Q-Functionals``, ``hyper_parameters/global.hyper``),
coefficient scaling with exponent 2 (each coefficient divided by the squared norm of its
multi-index). Greedy choices score 1000 actions drawn from a table of 100,000 uniform actions
whose basis values are computed once (the official code's ``use_precomputed_basis``). When acting,
each (copy, agent) draws its own 1000, as the official code draws per state. For the bootstrap
targets of a batch (256 states × agents rows) a draw per row costs about 40× the whole rest of the
update on CPU (measured: 124 ms against 3 ms for 1024 rows, 1000 samples, 10 basis terms), so
``target_sample_sets`` (8) independent draws are shared by equal shares of the rows instead of
one draw for the whole batch.

The bootstrap is double Q-learning (van Hasselt et al. 2016) as PyMARL's learner does it
(``oxwhirl/pymarl``, ``src/learners/q_learner.py`` with ``double_q: True``, which
``src/config/algs/qmix.yaml``, ``vdn.yaml`` and ``iql.yaml`` all set): each agent's next action is
the one its online Q-functional scores best among the sampled actions, and its value is the
target Q-functional's at that action (then mixed by the target mixer, or summed). ``double_q``
(default True, for every mixer) off takes the target's own best sampled value instead, as
checkpoints saved before the option existed were trained (``MQF.LEGACY``).
"""

from __future__ import annotations

import copy
import sys

import numpy as np
import torch

from baselines.common.basis import ActionBasis, greedy_from_samples
# MQFConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import MIXERS, MQFConfig  # noqa: F401 (MIXERS: as before)
from baselines.common.mixers import QMixer
from baselines.common.nets import BatchedMLP, adam, polyak_update
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.offpolicy import OffPolicyLearner


class MQF(OffPolicyLearner):
    """The learner: coefficient networks, their targets, the basis and the joint buffer."""

    CONFIG = MQFConfig
    STATE = ("net", "target", "mixer", "mixer_target", "optimizer")
    LEGACY = {"coefficient_scaling": 0.0, "precomputed": 0, "double_q": False}  # checkpoints from before these existed

    def __init__(self, config: MQFConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        self._setup(config, spec, seed, device, stream=0x51)
        if spec.branches is not None or spec.act_dim < 1:
            raise TypeError("MQF is for continuous (Box) actions")
        self.act_dim = spec.act_dim
        self.basis = ActionBasis(config.basis, self.act_dim, config.rank)
        self.net = BatchedMLP(self.n_agents, self.obs_dim, self.basis.n_features, self.hidden, "relu").to(self.device)
        self.target = copy.deepcopy(self.net)
        if config.mixer == "qmix":
            if not self.state_dim:
                raise ValueError("mixer='qmix' mixes on the env's global state: make the VecEnv with state=True")
            self.mixer = QMixer(self.n_agents, self.state_dim, config.mixing_embed, config.hypernet_embed).to(self.device)
        else:
            self.mixer = torch.nn.Module()  # nothing to mix with (kept so checkpoints have one layout)
        self.mixer_target = copy.deepcopy(self.mixer)
        self.optimizer = adam([*self.net.parameters(), *self.mixer.parameters()], lr=config.lr)
        self._make_buffer(self.act_dim)
        # Coefficient scaling (the official code's coefficient_scaling_exponent): term alpha's
        # coefficient is divided by |alpha|^p, so high-order terms start small; |0| counts as 1.
        norms = torch.as_tensor(np.linalg.norm(self.basis.alpha, axis=1), dtype=torch.float32).clamp_min(1.0)
        self._coefficient_scale = norms.pow(-config.coefficient_scaling).to(self.device)
        if config.precomputed:
            self._table_actions = self._uniform_actions(config.precomputed)
            self._table = self.basis(self._table_actions)

    def _set_learning_rates(self) -> None:
        for group in self.optimizer.param_groups:
            group["lr"] = self.config.lr

    def _uniform_actions(self, *shape: int) -> torch.Tensor:
        return torch.rand(*shape, self.act_dim, generator=self.generator, device=self.device) * 2 - 1

    def _samples(self, sets: int = 1):
        """``sets`` independent draws of ``n_samples`` uniform actions and their basis values:
        ``(sets, n, act_dim)``, ``(sets, n, K)``; rows of the precomputed table, or fresh."""
        n = self.config.n_samples
        if self.config.precomputed:
            index = torch.randint(self.config.precomputed, (sets, n), generator=self.generator, device=self.device)
            # index_select gathers the same rows as table[index], 3-5x faster on CPU (its own kernel
            # against advanced indexing's): act scores 1,000 rows for each (copy, agent) every step
            rows = index.view(-1)
            return (self._table_actions.index_select(0, rows).view(sets, n, -1),
                    self._table.index_select(0, rows).view(sets, n, -1))
        samples = self._uniform_actions(sets, n)
        return samples, self.basis(samples)

    def coefficients(self, net, obs: torch.Tensor) -> torch.Tensor:
        """Every agent's basis coefficients, scaled: ``obs (B, agents, obs_dim)`` -> ``(agents, B, K)``."""
        return net(obs.transpose(0, 1)) * self._coefficient_scale

    def q_values(self, net, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``Q_i(o_i, a_i)`` for ``obs (B, agents, obs_dim)``, ``actions (B, agents, act_dim)`` -> ``(B, agents)``."""
        features = self.basis(actions.transpose(0, 1))  # (agents, B, K)
        return (self.coefficients(net, obs) * features).sum(-1).T

    def greedy(self, net, obs: torch.Tensor, sets: int | None = None):
        """Greedy actions and values of every agent: ``(B, agents, act_dim)``, ``(B, agents)``.

        Each of the ``B × agents`` (state, agent) rows scores ``n_samples`` uniform actions;
        ``sets`` independent draws are spread over the rows (``None``: one draw per row, as the
        official code). Rows beyond a multiple of ``sets`` are scored as zero-padded rows.
        """
        coefficients = self.coefficients(net, obs)  # (agents, B, K)
        n_agents, batch, k = coefficients.shape
        rows = n_agents * batch
        sets = rows if sets is None else min(sets, rows)
        per_set = -(-rows // sets)
        flat = coefficients.reshape(rows, k)
        if per_set * sets != rows:
            flat = torch.cat((flat, flat.new_zeros(per_set * sets - rows, k)))
        samples, table = self._samples(sets)  # (sets, n, d), (sets, n, K)
        actions, values = greedy_from_samples(flat.view(sets, per_set, k), table, samples)
        actions, values = actions.reshape(-1, self.act_dim)[:rows], values.reshape(-1)[:rows]
        return (actions.reshape(n_agents, batch, -1).transpose(0, 1), values.reshape(n_agents, batch).T)

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Greedy actions (each (copy, agent) scoring its own draw of samples), plus Gaussian
        noise of std ``noise``, clipped to [-1, 1]."""
        actions, _ = self.greedy(self.net, self._tensor(obs))
        actions = actions.cpu().numpy()
        if noise > 0:
            actions = actions + self.rng.normal(0.0, noise, actions.shape)
        return np.clip(actions, -1.0, 1.0)

    def random_actions(self, shape) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, (*shape, self.act_dim))

    def td_target(self, batch) -> torch.Tensor:
        """The bootstrap target. VDN: ``y = r̄ + γ (1 − d) Σ_i max_a Q'_i(o'_i, a)`` per joint
        transition ``(B,)``, with ``r̄`` the mean of the agents' rewards (the team reward, which
        every agent of this package's cooperative envs gets); QMIX: ``y = r̄ + γ (1 − d)
        Q̄_tot(max_a Q'_1, …, max_a Q'_n, s')`` with the target mixer; independent: ``y_i = r_i +
        γ (1 − d) max_a Q'_i(o'_i, a)``, ``(B, agents)``. The max is over sampled actions (by
        monotonicity also QMIX's joint max); ``d`` is 1 only for terminations. With ``double_q``
        (the default) every ``max_a Q'_i(o'_i, a)`` is ``Q'_i(o'_i, â_i)`` with ``â_i`` the online
        ``Q_i``'s best of the same sampled actions."""
        c = self.config
        rewards, not_done = self._tensor(batch.rewards), 1.0 - self._tensor(batch.terminated)
        with torch.no_grad():
            next_obs = self._tensor(batch.next_obs)
            if c.double_q:  # the online agents choose the next action, the target agents value it
                next_actions, _ = self.greedy(self.net, next_obs, sets=c.target_sample_sets)
                next_values = self.q_values(self.target, next_obs, next_actions)
            else:
                _, next_values = self.greedy(self.target, next_obs, sets=c.target_sample_sets)
            if c.mixer == "qmix":
                next_total = self.mixer_target(next_values, self._tensor(batch.next_state))
        if c.mixer == "vdn":
            return rewards.mean(dim=1) + c.gamma * not_done * next_values.sum(dim=1)
        if c.mixer == "qmix":
            return rewards.mean(dim=1) + c.gamma * not_done * next_total
        return rewards + c.gamma * not_done[:, None] * next_values

    def update(self) -> dict:
        c = self.config
        b = self.buffer.sample(c.batch_size, self.rng)
        y = self.td_target(b)
        q = self.q_values(self.net, self._tensor(b.obs), self._tensor(b.actions))  # (B, agents)
        # VDN and QMIX: one TD error per joint transition, Q_tot against y; independent: one per agent.
        if c.mixer == "vdn":
            q = q.sum(dim=1)
        elif c.mixer == "qmix":
            q = self.mixer(q, self._tensor(b.state))
        loss = torch.nn.functional.mse_loss(q, y)
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_([*self.net.parameters(), *self.mixer.parameters()], c.grad_clip)
        self.optimizer.step()
        polyak_update(self.target, self.net, c.tau)
        polyak_update(self.mixer_target, self.mixer, c.tau)
        self.updates += 1
        return {"train/td_loss": loss.item()}


def venv_state(config: MQFConfig) -> bool:
    """The ``state=`` argument of the training VecEnv: MQF's agents read only their observations;
    QMIX's mixer reads the global state."""
    return config.mixer == "qmix"


def make_learner(config: MQFConfig, venv, seed: int = 0, device: str = "cpu") -> MQF:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv`` with Box actions)."""
    if venv.action_space.dtype.kind != "f":
        raise TypeError(f"MQF is for Box actions; the env's action space is {venv.action_space}")
    state_dim = 0
    if config.mixer == "qmix":
        state_space = getattr(venv.unwrapped, "state_space", None)
        if state_space is None:
            raise ValueError("mixer='qmix' needs a VecEnv made with state=True over an env with state()")
        state_dim = int(np.prod(state_space.shape))
    return MQF(config, LearnerSpec.from_venv(venv, state_dim), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> MQF:
    """A learner saved by :meth:`MQF.save` (a run's checkpoint)."""
    return MQF.load(path, device=device)


def train(config: MQFConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu") -> tuple[MQF, list[float]]:
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
