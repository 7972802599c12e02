"""What the off-policy learners (MADDPG, MQF, MAAC) share: their config, the learner protocol, and the
collection loop.

**The learner protocol** — what the run driver (:mod:`baselines.common.driver`) and the loop below
call, in the shape ``(copies, agents, ...)`` from env to buffer to network:

* ``act(obs, noise) -> actions`` — actions in the learner's own form (continuous actions in
  [-1, 1]; discrete ones as per-branch one-hots), exploring with ``noise`` > 0;
  ``random_actions((copies, agents))`` — uniformly random actions in the same form;
  ``env_actions(actions)`` — what the env takes (rescaled to its box, or choice indices);
* ``observe(obs, actions, rewards, next_obs, terminated, state, next_state)`` — store the copies'
  joint transitions (rewards multiplied by ``reward_scale``);
* ``update() -> dict`` — one gradient step; returns its losses under ``train/`` tags;
* ``save(path, buffer=True)`` / ``load(path, device)`` — networks, optimisers, config, random
  streams, counters and (by default) the replay buffer, so a run resumes exactly;
* ``get_state()`` / ``set_state()`` — the random streams and counters alone (evaluation saves
  and restores them, so evaluating never changes what training does next).

A learner is built from a :class:`LearnerSpec` (sizes of the agents' observations and actions,
read from the env once) and its config.
"""

from __future__ import annotations

import dataclasses
import io
import zipfile

import numpy as np
import torch

from baselines.common.buffers import JointReplayBuffer
from baselines.common.config import option, parse_sizes, validate
from baselines.common.nets import resolve_device

#: The learner's entry in its zip (beside which run checkpoints put their metadata).
LEARNER_ENTRY = "learner.pt"


@dataclasses.dataclass
class OffPolicyBase:
    """Hyperparameters every off-policy learner has (each learner's config adds its own and may
    set other defaults)."""

    learning_starts: int = option(1_000, "env steps (of each copy) of uniformly random actions before learning", low=0)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    tau: float = option(0.005, "soft target update rate", low=0.0, high=1.0, low_open=True)
    batch_size: int = option(256, "joint transitions per update", low=1)
    buffer_size: int = option(1_000_000, "joint transitions kept", low=1)
    hidden: str = option("64,64", "hidden layer sizes of the networks")
    grad_clip: float = option(10.0, "gradient norm clipping", low=0.0, low_open=True)
    updates_per_step: int = option(1, "gradient updates per env step (of all copies together)", low=1)
    reward_scale: float = option(1.0, "rewards are multiplied by this before they are stored (logged returns are not)",
                                 low=0.0, low_open=True)

    #: Fields the networks' shapes depend on: a resumed run cannot change them.
    STRUCTURE = ("hidden", "buffer_size")

    def __post_init__(self):
        validate(self)
        parse_sizes("hidden", self.hidden)


@dataclasses.dataclass
class OffPolicyConfig(OffPolicyBase):
    """The off-policy hyperparameters of learners with deterministic greedy actions and Gaussian
    exploration noise (MADDPG, MQF)."""

    noise_start: float = option(0.2, "exploration noise std at the start (actions in [-1, 1])", low=0.0)
    noise_end: float = option(0.05, "exploration noise std after annealing", low=0.0)
    noise_anneal_steps: int = option(100_000, "env steps over which the noise std is annealed linearly", low=1)


@dataclasses.dataclass(frozen=True)
class LearnerSpec:
    """What a learner needs to know of the env: sizes and action form (read once from the VecEnv)."""

    n_agents: int
    obs_dim: int
    act_dim: int = 0  # continuous actions per agent (0 for discrete)
    branches: tuple[int, ...] | None = None  # choices per discrete action branch
    scalar_choice: bool = False  # the env takes one integer (a ``Discrete`` space)
    state_dim: int = 0  # > 0: the buffer stores the global state
    action_low: tuple[float, ...] | None = None  # the env's box (continuous), for env_actions
    action_high: tuple[float, ...] | None = None

    @classmethod
    def from_venv(cls, venv, state_dim: int = 0) -> LearnerSpec:
        """The spec of a ``PettingZooVecEnv``'s slots (continuous or discrete actions)."""
        import gymnasium

        space = venv.action_space
        obs_dim = int(venv.observation_space.shape[0])
        if isinstance(space, gymnasium.spaces.Box):
            return cls(venv.n_agents, obs_dim, int(space.shape[0]), state_dim=state_dim,
                       action_low=tuple(map(float, space.low)), action_high=tuple(map(float, space.high)))
        if isinstance(space, (gymnasium.spaces.Discrete, gymnasium.spaces.MultiDiscrete)):
            scalar = isinstance(space, gymnasium.spaces.Discrete)
            branches = (int(space.n),) if scalar else tuple(int(n) for n in space.nvec)
            return cls(venv.n_agents, obs_dim, 0, branches, scalar, state_dim)
        raise TypeError(f"off-policy learners need Box, Discrete or MultiDiscrete actions, got {space}")


class OffPolicyLearner:
    """The protocol's shared half: exploration schedule, replay, random streams, save/load.

    Subclasses set ``CONFIG`` (their config dataclass) and ``STATE`` (names of the attributes with
    a ``state_dict``: networks and optimisers), call :meth:`_setup` first in ``__init__``, and
    implement ``act``, ``random_actions``, ``env_actions`` and ``update``.
    """

    CONFIG = None
    STATE: tuple[str, ...] = ()
    #: Config values for checkpoints saved before a field existed (when its default changes what
    #: a saved learner computes).
    LEGACY: dict = {}

    def _setup(self, config, spec: LearnerSpec, seed: int, device: str, stream: int) -> None:
        self.config, self.spec, self.seed = config, spec, int(seed)
        self.device = resolve_device(device)
        self.n_agents, self.obs_dim, self.state_dim = spec.n_agents, spec.obs_dim, spec.state_dim
        self.hidden = parse_sizes("hidden", config.hidden)
        torch.manual_seed(self.seed)  # the networks' initial weights
        self.rng = np.random.default_rng([self.seed, stream])  # replay sampling and noise: not the envs'
        self.generator = torch.Generator(device=self.device).manual_seed(self.seed)  # sampling inside torch
        self.updates = 0
        self.demonstrations = None  # (obs, actions, weight) of keep_demonstrations

    # -- demonstrations ----------------------------------------------------------------------
    def keep_demonstrations(self, obs: torch.Tensor, actions: torch.Tensor, weight: float) -> None:
        """Keep ``(agents, n, ...)`` demonstrations (:func:`baselines.common.demonstrations.learner_rows`)
        for :meth:`demo_loss`: the actors' loss gains ``weight`` × their negative log-likelihood."""
        self.demonstrations = (obs, actions, float(weight))

    def demo_loss(self) -> torch.Tensor | None:
        """``weight`` × the actors' mean negative log-likelihood of a minibatch (``batch_size``) of
        the kept demonstrations, or None without them: the demonstration-augmented actor loss of
        DAPG (Rajeswaran et al. 2018) and TD3+BC (Fujimoto & Gu 2021), which keeps a cloned actor
        near its teacher while the critics' gradient moves it."""
        if self.demonstrations is None or not self.demonstrations[2]:
            return None
        obs, actions, weight = self.demonstrations
        index = torch.randint(obs.shape[1], (self.config.batch_size,), generator=self.generator, device=self.device)
        return -weight * self.demo_log_prob(obs[:, index], actions[:, index]).mean()

    def _make_buffer(self, act_dim: int) -> None:
        self.buffer = JointReplayBuffer(self.config.buffer_size, self.n_agents, self.obs_dim, act_dim,
                                        state_dim=self.state_dim)

    # -- acting ----------------------------------------------------------------------------
    def noise(self, step: int) -> float:
        """Exploration noise std at env step ``step``: annealed linearly, then constant."""
        c = self.config
        fraction = min(1.0, step / max(1, c.noise_anneal_steps))
        return c.noise_start + fraction * (c.noise_end - c.noise_start)

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Continuous actions in [-1, 1] rescaled to the env's box (the default)."""
        low, high = np.asarray(self.spec.action_low), np.asarray(self.spec.action_high)
        return (low + (actions + 1.0) * 0.5 * (high - low)).astype(np.float32)

    def updates_due(self, step: int, n_copies: int) -> int:
        """Gradient updates after loop step ``step`` (an env step of each of ``n_copies`` copies):
        ``updates_per_step`` at every step by default."""
        return self.config.updates_per_step

    # -- replay ----------------------------------------------------------------------------
    def observe(self, obs, actions, rewards, next_obs, terminated, state=None, next_state=None, ended=None) -> None:
        """Store one joint transition per env copy; rewards are scaled by ``reward_scale``
        (``ended``, the copies whose episode ended either way, is for on-policy learners)."""
        rewards = self.config.reward_scale * np.asarray(rewards)
        if self.state_dim:
            self.buffer.add(obs, actions, rewards, next_obs, terminated, state, next_state)
        else:
            self.buffer.add(obs, actions, rewards, next_obs, terminated)

    def _tensor(self, array) -> torch.Tensor:
        return torch.as_tensor(array, dtype=torch.float32, device=self.device)

    # -- state -----------------------------------------------------------------------------
    def get_state(self) -> dict:
        """The random streams (numpy, torch's generator and global RNG) and the update count."""
        return {"rng": self.rng.bit_generator.state, "generator": self.generator.get_state(),
                "torch": torch.get_rng_state(), "updates": self.updates}

    def set_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch"])
        self.updates = int(state["updates"])

    def apply_config(self, config) -> None:
        """Continue with ``config`` (a resumed run's values); fields in ``STRUCTURE`` must not change."""
        changed = [f for f in type(config).STRUCTURE if getattr(config, f) != getattr(self.config, f)]
        if changed:
            raise ValueError("cannot resume with a different " + ", ".join(
                f"{f} ({getattr(self.config, f)!r} in the checkpoint, {getattr(config, f)!r} given)" for f in changed))
        self.config = config
        self._set_learning_rates()

    def _set_learning_rates(self) -> None:
        """Give the optimisers the config's step sizes (after :meth:`apply_config`)."""

    # -- save / load -----------------------------------------------------------------------
    def save(self, path: str, buffer: bool = True) -> None:
        """Networks, optimisers, config, spec, random streams, counters and (``buffer``) the
        replay buffer, as ``learner.pt`` (``torch.save``) in a zip, which run checkpoints add
        their metadata to (:mod:`baselines.common.checkpoint`)."""
        with zipfile.ZipFile(path, "w") as archive, archive.open(LEARNER_ENTRY, "w", force_zip64=True) as f:
            torch.save({
                "config": dataclasses.asdict(self.config), "spec": dataclasses.asdict(self.spec), "seed": self.seed,
                "state": {k: getattr(self, k).state_dict() for k in self.STATE}, "learner_state": self.get_state(),
                "buffer": self.buffer.state_dict() if buffer else None,
            }, f)

    @classmethod
    def load(cls, path: str, device: str = "cpu"):
        """The learner saved by :meth:`save` (or by an earlier version, as a bare ``torch.save``
        file), with its buffer when it was saved (check ``len(learner.buffer)``)."""
        from baselines.common.checkpoint import CheckpointError, load_data

        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
                if LEARNER_ENTRY in names:
                    data = load_data(io.BytesIO(archive.read(LEARNER_ENTRY)), f"checkpoint {path}'s {LEARNER_ENTRY}")
                elif any(n.endswith("/data.pkl") for n in names):  # version 0.1: a bare torch.save file
                    data = load_data(path, f"learner file {path}")
                else:
                    raise CheckpointError(f"checkpoint {path} holds no {LEARNER_ENTRY} (entries: "
                                          f"{', '.join(names[:8]) or 'none'}): not a {cls.__name__} checkpoint")
        else:
            data = load_data(path, f"learner file {path}")
        try:
            return cls._from_data(data, device)
        except CheckpointError:
            raise
        except (KeyError, TypeError, AttributeError, RuntimeError, AssertionError, IndexError, ValueError) as error:
            detail = str(error).splitlines()[0] if str(error) else ""
            raise CheckpointError(f"checkpoint {path} does not hold a whole {cls.__name__} learner "
                                  f"({type(error).__name__}{': ' + detail[:200] if detail else ''})") from None

    @classmethod
    def _from_data(cls, data: dict, device: str):
        """The learner :meth:`load` read as ``data``."""
        if not isinstance(data, dict):
            raise TypeError(f"learner.pt holds a {type(data).__name__}, not a dict")
        if "spec" in data:
            spec = LearnerSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in data["spec"].items()})
        else:  # a checkpoint of version 0.1 (before the spec): actions were in [-1, 1]
            n_agents, obs_dim, act_dim = data["dims"]
            extra = data.get("extra", {})
            branches = extra.get("branches")
            spec = LearnerSpec(n_agents, obs_dim, 0 if branches else act_dim,
                               None if branches is None else tuple(branches), bool(extra.get("scalar_choice")),
                               int(extra.get("state_dim", 0)), None if branches else (-1.0,) * act_dim,
                               None if branches else (1.0,) * act_dim)
        fields = {f.name for f in dataclasses.fields(cls.CONFIG)}
        config = cls.CONFIG(**{k: v for k, v in {**cls.LEGACY, **data["config"]}.items() if k in fields})
        learner = cls(config, spec, seed=data.get("seed", data["config"].get("seed", 0)), device=device)
        for key, value in data["state"].items():
            if key not in cls.STATE:
                raise KeyError(f"unknown part {key!r} (parts: {', '.join(cls.STATE)})")
            getattr(learner, key).load_state_dict(value)
        if "learner_state" in data:
            learner.set_state(data["learner_state"])
        else:
            learner.updates = data["updates"]
        if data.get("buffer") is not None:
            learner.buffer.load_state_dict(data["buffer"])
        return learner


def joint(venv, array) -> np.ndarray:
    """Slot array ``(copies * agents, ...)`` -> ``(copies, agents, ...)``."""
    return np.asarray(array).reshape(venv.n_copies, venv.n_agents, *np.shape(array)[1:])


def copy_states(venv, infos) -> np.ndarray:
    """``(copies, state_dim)``: each copy's ``info["state"]``, read from its first slot."""
    return np.stack([infos[c * venv.n_agents]["state"] for c in range(venv.n_copies)])


def ended_copies(venv, infos) -> np.ndarray:
    """Indices of the copies whose episode ended in this step (and which have reset themselves).

    A copy ends when its last agent is done; agents that left earlier are no longer ``done``, so
    the copy's end is read from the ``reset_info`` every slot of a reset copy carries.
    """
    n = venv.n_agents
    return np.array([c for c in range(venv.n_copies) if "reset_info" in infos[c * n]], dtype=int)


def slot_actions(venv, actions: np.ndarray) -> np.ndarray:
    """``(copies, agents, ...)`` -> ``(copies * agents, ...)``."""
    return actions.reshape(venv.num_envs, *actions.shape[2:])


def run_off_policy(learner, venv, total_steps: int, seed: int = 0, driver=None, start_step: int = 0,
                   learn_from: int | None = None, random_until: int | None = None,
                   actors_from: int = 0) -> list[float]:
    """Collect and learn for ``total_steps`` steps of every copy; return the episode returns.

    Until step ``learn_from`` (default: the config's ``learning_starts``) nothing is learned, and
    until ``random_until`` (default: ``learn_from``; 0 for a warm-started learner, whose own
    policy fills the buffer) the actions are uniformly random. Until step ``actors_from`` the
    updates train the critics alone (``learner.update(actors=False)``: a warm-started actor
    waits for a critic that knows its values). A transition's ``terminated`` is 1 only when an agent's episode
    ended by termination: a truncated episode (time limit) is bootstrapped from its true last
    observation (``terminal_observation``) and state. An episode's return is the mean over agents
    of their summed rewards. ``driver`` (the run driver) sees every step; without one the copies
    are seeded with ``seed``, with one the driver has seeded or restored them. ``start_step``
    continues the exploration schedule of a resumed run.
    """
    n_agents = venv.n_agents
    learn_from = learner.config.learning_starts if learn_from is None else learn_from
    random_until = learn_from if random_until is None else random_until
    if driver is None:
        venv.seed(seed)
    obs = joint(venv, venv.reset())
    with_state = learner.state_dim > 0
    if with_state:
        base = venv.unwrapped  # under SB3 wrappers (VecMonitor) the slot VecEnv holds the reset infos
        if not getattr(base, "state", False):
            raise ValueError("the learner's critic reads the global state: make the VecEnv with state=True")
        state = copy_states(venv, base.reset_infos)
    returns, running = [], np.zeros(venv.n_copies)
    for step in range(start_step, start_step + total_steps):
        if step < random_until:
            actions = learner.random_actions((venv.n_copies, n_agents))
        else:
            actions = learner.act(obs, learner.noise(step))
        next_slots, rewards, slot_dones, infos = venv.step(slot_actions(venv, learner.env_actions(actions)))
        rewards, dones = joint(venv, rewards), joint(venv, slot_dones)
        next_obs = joint(venv, next_slots).copy()
        terminated = np.zeros(venv.n_copies)
        ended = ended_copies(venv, infos)
        for c in ended:  # the copy reset itself: its true last observations are in the infos
            slots = infos[c * n_agents:(c + 1) * n_agents]
            for i, info in enumerate(slots):
                if dones[c, i]:
                    next_obs[c, i] = info["terminal_observation"]
            # no bootstrap only if an agent's episode ended by termination, not by the time limit
            terminated[c] = float(any(dones[c, i] and not info.get("TimeLimit.truncated", False)
                                      for i, info in enumerate(slots)))
        ended_mask = np.zeros(venv.n_copies)
        ended_mask[ended] = 1.0
        if with_state:
            next_state = copy_states(venv, infos)
            after_reset = next_state.copy()
            for c in ended:
                next_state[c] = infos[c * n_agents]["terminal_state"]
            learner.observe(obs, actions, rewards, next_obs, terminated, state, next_state, ended=ended_mask)
            state = after_reset
        else:
            learner.observe(obs, actions, rewards, next_obs, terminated, ended=ended_mask)
        running += rewards.mean(axis=1)
        for c in ended:
            returns.append(float(running[c]))
            running[c] = 0.0
        obs = joint(venv, next_slots)
        losses = None
        if step >= learn_from:
            for _ in range(learner.updates_due(step, venv.n_copies)):
                losses = learner.update() if step >= actors_from else learner.update(actors=False)
        if driver is not None:
            driver.on_step(rewards.reshape(-1), slot_dones, infos, losses)
    return returns


def train_learner(module, config, env_fns, total_steps: int, seed: int = 0, device: str = "cpu"):
    """``module``'s learner (``venv_state``, ``make_learner``) trained for ``total_steps`` steps of
    each env copy made by ``env_fns``; returns the learner and the episode returns (the library
    entry point of every off-policy learner; the CLI's runs use the run driver)."""
    from baselines.common.config import configure_torch
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    configure_torch(0)  # denormals flushed; the caller's threads
    venv = PettingZooVecEnv(env_fns, state=module.venv_state(config))
    learner = module.make_learner(config, venv, seed, device)
    try:
        returns = run_off_policy(learner, venv, total_steps, seed)
    finally:
        venv.close()
    return learner, returns
