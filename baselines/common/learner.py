"""The learner protocol, which every learner of the package follows and which the run driver
(:mod:`baselines.common.driver`) and the loop (:mod:`baselines.common.loop`) call, in the shape
``(copies, agents, ...)`` from env to buffer to network:

* ``act(obs, noise) -> actions`` — actions in the learner's own form (continuous actions in
  [-1, 1]; discrete ones as per-branch one-hots), exploring with ``noise`` > 0;
  ``random_actions((copies, agents))`` — uniformly random actions in the same form;
  ``env_actions(actions)`` — what the env takes (rescaled to its box, or choice indices);
* ``noise(step)`` — the exploration ``noise`` the loop passes to ``act`` at env step ``step``;
* ``observe(obs, actions, rewards, next_obs, terminated, state, next_state, ended)`` — store the
  copies' joint step (rewards multiplied by ``reward_scale``; ``ended`` the copies whose episode
  ended either way);
* ``updates_due(step, n_copies)`` — how many updates the loop runs after this step;
* ``update() -> dict`` — one update; returns its losses under ``train/`` tags;
* ``save(path, buffer=True)`` / ``load(path, device)`` — networks, optimisers, config, random
  streams, counters and (by default) the replay buffer or rollout, so a run resumes exactly;
* ``get_state()`` / ``set_state()`` — the random streams and counters alone (evaluation saves
  and restores them, so evaluating never changes what training does next).

A learner is built from a :class:`LearnerSpec` (sizes of the agents' observations and actions,
read from the env once) and its config. The two families are siblings on :class:`Learner`:
:class:`~baselines.common.offpolicy.OffPolicyLearner` (MADDPG, MQF, MAAC: replay, exploration
noise, an update every step) and :class:`~baselines.common.onpolicy.OnPolicyLearner` (MAPPO,
HAPPO, HATRPO: a rollout, sampled policies, an update when it is full).
"""

from __future__ import annotations

import dataclasses
import io
import zipfile

import numpy as np
import torch

from baselines.common.config import parse_sizes, resolve_device

#: The learner's entry in its zip (beside which run checkpoints put their metadata).
LEARNER_ENTRY = "learner.pt"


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
        raise TypeError(f"the learners need Box, Discrete or MultiDiscrete actions, got {space}")


class Learner:
    """The learner protocol's shared half (module docstring): config, spec, random streams,
    counters, save and load.

    Subclasses set ``CONFIG`` (their config dataclass) and ``STATE`` (names of the attributes with
    a ``state_dict``: networks and optimisers), call :meth:`_setup` first in ``__init__``, and
    implement ``act``, ``random_actions``, ``noise``, ``observe``, ``updates_due`` and ``update``
    (the two families, :class:`~baselines.common.offpolicy.OffPolicyLearner` and
    :class:`~baselines.common.onpolicy.OnPolicyLearner`, implement the collection half).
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

    # -- acting ----------------------------------------------------------------------------
    def act(self, obs: np.ndarray, noise: float = 0.0) -> np.ndarray:
        """Actions ``(copies, agents, ...)`` in the learner's own form for ``obs`` ``(copies, agents,
        obs_dim)``, exploring with ``noise`` > 0."""
        raise NotImplementedError

    def random_actions(self, shape) -> np.ndarray:
        """Uniformly random actions of ``shape`` ``(copies, agents)``, in the learner's own form."""
        raise NotImplementedError

    def noise(self, step: int) -> float:
        """The exploration ``noise`` of :meth:`act` at env step ``step``."""
        raise NotImplementedError

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Continuous actions in [-1, 1] rescaled to the env's box (the default)."""
        low, high = np.asarray(self.spec.action_low), np.asarray(self.spec.action_high)
        return (low + (actions + 1.0) * 0.5 * (high - low)).astype(np.float32)

    # -- collecting and learning -------------------------------------------------------------
    def observe(self, obs, actions, rewards, next_obs, terminated, state=None, next_state=None, ended=None) -> None:
        """Store one step of every env copy (``ended``: the copies whose episode ended either way)."""
        raise NotImplementedError

    def updates_due(self, step: int, n_copies: int) -> int:
        """Gradient updates due after loop step ``step`` (an env step of each of ``n_copies`` copies)."""
        raise NotImplementedError

    def update(self) -> dict:
        """One update; returns its losses under ``train/`` tags."""
        raise NotImplementedError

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
        replay buffer or rollout, as ``learner.pt`` (``torch.save``) in a zip, which run checkpoints add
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
            part = getattr(learner, key)
            # an optimiser's step kind (foreach) is this code's choice, not the checkpoint's
            speed = [group.get("foreach") for group in getattr(part, "param_groups", ())]
            part.load_state_dict(value)
            for group, foreach in zip(getattr(part, "param_groups", ()), speed):
                group["foreach"] = foreach
        if "learner_state" in data:
            learner.set_state(data["learner_state"])
        else:
            learner.updates = data["updates"]
        if data.get("buffer") is not None:
            learner.buffer.load_state_dict(data["buffer"])
        return learner
