"""What every env of the package shares: seeding, the fault API, episode guards, rendering.

Subclasses set ``self.injector`` (a :class:`~pz_faultyrobots.faults.FaultInjector`),
``self.physics`` (with ``model`` and ``data``), ``observation_spaces``/``action_spaces`` dicts,
``possible_agents`` and ``self._t`` (steps taken in the episode), and call
:meth:`_init_common` from ``__init__``.
"""

from __future__ import annotations

import copy
import os
import sys

import gymnasium
import mujoco
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from pz_faultyrobots.arguments import MAX_COUNT, MAX_PIXELS, check_int, shown


def model_parts(model: mujoco.MjModel, joints) -> dict:
    """What the physical perturbations change for a target moving ``joints`` (joint names of
    ``model``): its ``bodies`` (each joint's body and every body below it), their ``geoms``, and
    the joints' ``dofs`` — the keyword arguments of a :class:`~pz_faultyrobots.faults.FaultTarget`."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in joints]
    if min(ids, default=0) < 0:
        raise ValueError(f"unknown joints among {list(joints)}")
    roots = {int(model.jnt_bodyid[j]) for j in ids}
    below = np.zeros(model.nbody, dtype=bool)
    for body in range(1, model.nbody):  # a parent's index is below its children's
        below[body] = body in roots or below[model.body_parentid[body]]
    bodies = np.flatnonzero(below)
    geoms = np.flatnonzero(below[model.geom_bodyid])
    dofs = np.unique(np.concatenate([np.arange(model.jnt_dofadr[j], model.jnt_dofadr[j] + _JOINT_DOFS[model.jnt_type[j]])
                                     for j in ids])) if ids else np.zeros(0, dtype=np.intp)
    return {"bodies": bodies.astype(np.intp), "geoms": geoms.astype(np.intp), "dofs": dofs.astype(np.intp)}


def copy_data(dst: mujoco.MjData, model: mujoco.MjModel, src: mujoco.MjData) -> None:
    """Copy ``src`` into ``dst`` in place (``mj_copyData``; MuJoCo's bindings before 3.2 lack it:
    there every array of the data and its time are copied, which is what the next step reads)."""
    if hasattr(mujoco, "mj_copyData"):
        mujoco.mj_copyData(dst, model, src)
        return
    for name in dir(src):
        if name.startswith("_"):
            continue
        value = getattr(src, name)
        if isinstance(value, np.ndarray) and value.size:
            target = getattr(dst, name)
            if isinstance(target, np.ndarray) and target.shape == value.shape and target.flags.writeable:
                target[...] = value
    dst.time = src.time


#: degrees of freedom of each MuJoCo joint type (free, ball, slide, hinge)
_JOINT_DOFS = {0: 6, 1: 3, 2: 1, 3: 1}


#: The observation dtypes an env can give (``observation_dtype``).
OBSERVATION_DTYPES = ("float32", "float64")


def observation_dtype(value) -> np.dtype:
    """``value`` ("float32", "float64" or the NumPy types) as a dtype; a ``ValueError`` naming the
    choices otherwise (a ``TypeError`` for a value that is no str, type or dtype at all)."""
    if not isinstance(value, (str, type, np.dtype)):
        raise TypeError(f"observation_dtype must be a str or NumPy type; valid: {', '.join(OBSERVATION_DTYPES)}; "
                        f"got {shown(value)} ({type(value).__name__})")
    try:
        dtype = np.dtype(value)
    except (TypeError, ValueError):
        dtype = None
    if dtype is None or dtype.name not in OBSERVATION_DTYPES:
        raise ValueError(f"Unknown observation_dtype {shown(value)}; valid: {', '.join(OBSERVATION_DTYPES)}")
    return dtype


def check_frame_size(width, height) -> tuple[int, int]:
    """``width`` and ``height`` of ``rgb_array`` frames: ints in [1, :data:`MAX_PIXELS`]."""
    return check_int("width", width, 1, MAX_PIXELS), check_int("height", height, 1, MAX_PIXELS)


def agent_groups_of(keys: dict) -> dict[str, list[str]]:
    """Agents grouped by ``keys[agent] = (name, spec)``: agents with the same name and spec share a
    group named ``name`` (``name_2``, ... when one name has several specs)."""
    groups: dict[str, list[str]] = {}
    names: dict = {}
    for agent, (name, spec) in keys.items():
        key = (name, spec)
        if key not in names:
            taken = sum(1 for n, _ in names if n == name)
            names[key] = name if not taken else f"{name}_{taken + 1}"
        groups.setdefault(names[key], []).append(agent)
    return groups


class FaultyParallelEnv(ParallelEnv, EzPickle):
    """Base of the package's ``ParallelEnv``s (the subclass's docstring documents the env)."""

    def _init_common(self, max_cycles: int, render_mode: str | None, width: int, height: int) -> None:
        """Check and set what every env takes (before the subclass builds anything)."""
        if render_mode is not None and not isinstance(render_mode, str):
            raise TypeError(
                f"render_mode must be None or a str, one of {', '.join(self.metadata['render_modes'])}; "
                f"got {shown(render_mode)} ({type(render_mode).__name__})"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"Unknown render_mode {shown(render_mode)}; valid: None, "
                + ", ".join(repr(m) for m in self.metadata["render_modes"])
            )
        self.render_mode = render_mode
        self.max_cycles = max_cycles  # validated by the property setter
        self.agents = []
        self.end_reason: str | None = None
        self._t = 0
        self._np_random: np.random.Generator | None = None
        self._np_random_seed: int | None = None
        self._width, self._height = check_frame_size(width, height)
        self._renderer = None
        self._viewer = None

    # -- spaces ----------------------------------------------------------------------------
    def observation_space(self, agent):
        """The observation space of ``agent`` (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent):
        """The action space of ``agent`` (the same object on every call)."""
        return self.action_spaces[agent]

    @property
    def max_cycles(self) -> int:
        """Steps per episode before truncation: an int in [1, 2**63-1]."""
        return self._max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self._max_cycles = check_int("max_cycles", value, 1, MAX_COUNT)

    # -- seeding ---------------------------------------------------------------------------
    @property
    def np_random(self) -> np.random.Generator:
        """The generator of the env's own randomness (initial states), as Gymnasium's."""
        if self._np_random is None:
            self._seed(None)
        return self._np_random

    def _seed(self, seed: int | None) -> None:
        self._np_random, self._np_random_seed = seeding.np_random(seed)
        # Faults draw from a stream of their own: adding a fault leaves the initial states alone.
        self.injector.seed(np.random.default_rng([self._np_random_seed, 0xFA]))

    def _begin_episode(self, seed: int | None) -> None:
        """Seed if asked (or on first use), start the fault schedule's next episode."""
        if seed is not None or self._np_random is None:
            self._seed(seed)
        self._at_reset = self._random_state()
        self.injector.begin_episode()
        self.injector.apply_physics(0)
        self._t = 0
        self.agents = self.possible_agents[:]
        self.end_reason = None

    def _random_state(self) -> dict:
        return {"np_random": copy.deepcopy(self._np_random.bit_generator.state),
                "np_random_seed": self._np_random_seed,
                "faults": copy.deepcopy(self.injector.rng.bit_generator.state), "episode": self.injector.episode}

    def get_resume_state(self) -> dict:
        """What the next unseeded ``reset()`` draws from: the random streams and the episode count.

        Taken at the start of an episode (no step yet), it is the state *before* that episode's
        reset, so :meth:`set_resume_state` followed by ``reset()`` replays the same episode; taken
        later in an episode, the next ``reset()`` starts the episode that would have come next.
        Training runs save it with their checkpoints to resume exactly.
        """
        if self._np_random is None:
            return {}
        return copy.deepcopy(self._at_reset if self._t == 0 and self.agents else self._random_state())

    def set_resume_state(self, state: dict) -> None:
        """Restore :meth:`get_resume_state`'s streams and episode count for the next ``reset()``."""
        if not state:
            return
        self._np_random, self._np_random_seed = seeding.np_random(0)
        self._np_random.bit_generator.state = copy.deepcopy(state["np_random"])
        self._np_random_seed = state["np_random_seed"]
        rng = np.random.default_rng()
        rng.bit_generator.state = copy.deepcopy(state["faults"])
        self.injector.seed(rng)
        self.injector.episode = int(state["episode"])
        self.agents = []

    def _check_running(self) -> None:
        if not self.agents:
            raise RuntimeError(
                "step() needs a running episode: call reset() first (the last one has ended)"
                if self.end_reason else "step() called before reset()"
            )

    def _check_actions(self, actions) -> list:
        """The actions of every agent, in ``possible_agents`` order, or a clear error."""
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        try:
            parts = [actions[agent] for agent in self.possible_agents]
        except KeyError:
            missing = [a for a in self.possible_agents if a not in actions]
            raise ValueError(f"actions is missing agents {missing}; every agent acts each step") from None
        if len(actions) != len(parts):
            extra = [a for a in actions if a not in self.possible_agents]
            raise ValueError(f"actions has unknown agents {extra}; agents: {self.possible_agents}")
        return parts

    @staticmethod
    def _real_array(agent: str, action, kinds: str = "iuf") -> np.ndarray:
        """``action`` as an array of real numbers (NumPy arrays, lists, tensors), or a ``TypeError``
        naming the dtype: no strings, bools, objects or complex numbers (``kinds``: the dtype kinds
        accepted, ``"iu"`` for integer choices)."""
        try:
            array = np.asarray(action)
        except (TypeError, ValueError, RuntimeError):
            raise TypeError(f"action of {agent} must be an array of real numbers, got {type(action).__name__}") from None
        if array.dtype.kind not in kinds:
            wanted = "integers" if kinds == "iu" else "real numbers (integers or floats)"
            raise TypeError(f"action of {agent} must be {wanted}, got dtype {array.dtype} ({action!r})")
        return array

    # -- faults ----------------------------------------------------------------------------
    def set_faults(self, faults) -> None:
        """Replace the fault schedule; it applies from the next step (redrawn for this episode, unless
        the faults whose window holds this episode are unchanged: then its draws stay).

        All or nothing: a schedule that fails validation raises and leaves the env as it was."""
        self.injector.set_schedule(faults)
        self.injector.apply_physics(self._t)

    @property
    def faults(self):
        """The fault schedule (a tuple of ``Fault``)."""
        return self.injector.schedule

    @property
    def active_faults(self):
        """The faults acting now (at the current step), each with its drawn target."""
        return self.injector.active(self._t)

    @property
    def episode_faults(self):
        """The faults drawn for the current episode, active now or later in it."""
        return self.injector.episode_faults()

    @property
    def episode(self) -> int:
        """Number of the current episode (0 for the first ``reset()``; -1 before it)."""
        return self.injector.episode

    @property
    def step_count(self) -> int:
        """Steps taken in the current episode."""
        return self._t

    def _fault_mask(self) -> np.ndarray:
        """Per actuator, 1 where a fault acts on it or its readings now."""
        if self.injector.has_episode_faults:
            return self.injector.mask_and_health(self._t)[0]
        return np.zeros(self.physics.model.nu)

    # -- simulator access (as Gymnasium's MujocoEnv) ---------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        """The ``MjModel``."""
        return self.physics.model

    @property
    def data(self) -> mujoco.MjData:
        """The ``MjData`` (``data.ctrl`` holds the applied control)."""
        return self.physics.data

    @property
    def dt(self) -> float:
        """Simulated seconds per env step."""
        return self.physics.dt

    # -- rendering -------------------------------------------------------------------------
    def _render_camera(self):
        """The camera id or ``MjvCamera`` that ``rgb_array`` frames are taken from."""
        raise NotImplementedError

    def render(self):
        """``rgb_array``: an ``(height, width, 3)`` uint8 frame; ``human``: update the viewer."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self.render_mode == "human":
            self._render_human()
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self._height, width=self._width)
        self._renderer.update_scene(self.data, camera=self._render_camera(), scene_option=self._scene_option())
        self._highlight_faults(self._renderer.scene)
        return self._renderer.render()

    #: the colour of the parts a fault acts on, in rendered frames
    FAULT_RGBA = (0.9, 0.1, 0.1, 1.0)

    def _scene_option(self):
        """The ``MjvOption`` frames are drawn with (``None``: MuJoCo's default)."""
        return None

    def _highlight_faults(self, scene) -> None:
        """Colour the geoms of every part an active fault acts on (a player's, for one of its drives)."""
        active = self.injector.active(self._t) if self.injector.has_episode_faults else ()
        if not active:
            return
        targets = self.injector.targets
        geoms = set()
        for fault in active:
            part = targets[fault.target]
            if not len(part.geoms) and "." in fault.target:  # a soccer drive: its player
                part = targets.get(fault.target.split(".")[0], part)
            geoms.update(part.geoms.tolist())
        kind = mujoco.mjtObj.mjOBJ_GEOM
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == kind and g.objid in geoms:
                g.rgba[:] = self.FAULT_RGBA

    def _render_human(self) -> None:
        if self._viewer is None:
            if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                raise RuntimeError(
                    "render_mode='human' needs a display (DISPLAY is not set); on a headless machine "
                    "use render_mode='rgb_array' (with MUJOCO_GL=egl or osmesa)"
                )
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
        self._viewer.sync()

    def close(self):
        """Free the renderer and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # -- copies (pickle, deepcopy) -------------------------------------------------------------
    #: Attributes that change while the env runs, besides the MuJoCo data and the fault injector;
    #: subclasses add their own (:meth:`__getstate__` carries them).
    _RUNTIME_ATTRS = ("_t", "agents", "end_reason", "_np_random", "_np_random_seed", "_at_reset")

    def __getstate__(self):
        """A pickle (or ``copy.deepcopy``) of the env is the env as it is now: the constructor's
        arguments with the current fault schedule and ``max_cycles``, and, once the env has been
        used, its whole running state — the MuJoCo data, episode and step counters, random
        streams and the fault injector's draws, histories and frozen values — so the copy
        continues exactly as the original would (the same observations, rewards and faults).
        Renderers and viewers are not copied; a copy opens its own."""
        state = EzPickle.__getstate__(self)
        state["_ezpickle_kwargs"] = {
            **state["_ezpickle_kwargs"],
            "faults": self.injector.schedule,
            "max_cycles": self._max_cycles,
        }
        if self._np_random is not None:
            injector = self.injector
            state["_runtime"] = {
                "attrs": {name: getattr(self, name) for name in self._RUNTIME_ATTRS},
                "data": self.physics.data,
                "blew_up_seen": self.physics.blew_up._seen,
                "injector": {"episode": injector.episode, "rng": injector.rng, "history": injector._history,
                             "last_ctrl": injector._last_ctrl, "drawn": injector._drawn},
            }
        return state

    def __setstate__(self, state):
        runtime = state.pop("_runtime", None)
        EzPickle.__setstate__(self, state)
        if runtime is None:
            return
        for name, value in runtime["attrs"].items():
            setattr(self, name, value)
        physics = self.physics
        copy_data(physics.data, physics.model, runtime["data"])  # into the data the env's views read
        physics.blew_up._seen = runtime["blew_up_seen"]
        saved, injector = runtime["injector"], self.injector
        injector.episode, injector.rng = saved["episode"], saved["rng"]
        injector._history, injector._last_ctrl = saved["history"], saved["last_ctrl"]
        injector._set_drawn(saved["drawn"])
        injector.apply_physics(self._t)  # the fresh model takes the physical faults in force
