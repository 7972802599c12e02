"""Batched envs: N copies of an env in one process, stepped in one call (``make_batched``).

::

    import numpy as np
    import pz_faultyrobots

    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=16, threads=2, partition="4x2")
    observations, infos = envs.reset(seed=0)              # (16, 4, 42): copies, agents, values
    actions = np.zeros((16, 4, 2), dtype=np.float32)       # copies, agents, actuators
    observations, rewards, terminations, truncations, infos = envs.step(actions)

The copies' ``MjData`` are stepped by a pool of ``threads`` threads (MuJoCo releases the GIL while
it simulates, so two threads on two cores step nearly twice as many copies), and everything else
(observations, rewards, terminations, faults) is computed for all copies and agents at once, as
array operations over the copies' stacked states with index tables computed once.

**The same numbers as single envs.** Copy ``c`` is an ordinary env of the package
(``envs.env_at(c)``) built from the same keyword arguments, whose state the batched env keeps:
with ``reset(seed=s)`` copy ``c`` is seeded with ``s + c`` (or ``seed=[s_0, ..., s_{N-1}]``), and
it then gives, bit for bit, what ``pz_faultyrobots.make(env_id, **kwargs)`` reset with that seed
gives for the same actions, faults included, across its episodes (the tests step both side by
side).

**Arrays.** Observations are ``(copies, agents, obs_size)``, actions ``(copies, agents,
act_size)``; agents of different sizes (the ant's ``8x1``: hips see 29 values, ankles 32) are
zero-padded to the widest, an agent using the first entries of its action row
(``envs.obs_sizes``, ``envs.act_sizes`` give each agent's own size). Rewards, terminations and
truncations are ``(copies, agents)``; ``infos`` is one dict of arrays, each ``(copies, agents,
...)`` (the env's ``info`` keys: reward terms, ``fault_mask``, ``physics_unstable``, ...).

**Copies reset themselves.** A copy whose episode ends (terminated or truncated) starts its next
episode within the same ``step`` (its own random streams, as an unseeded ``reset()``): the
observations returned for it are the new episode's first, and ``infos["_final"]`` (``(copies,)``
bool) marks it, with its last observation in ``infos["final_obs"]``, its last ``info`` values in
``infos["final_info"]`` and its last global state in ``infos["final_info"]["state"]``; ``infos``
itself then holds the new episode's reset values for that copy (Gymnasium's ``same-step``
autoreset).

**Faults.** ``faults=`` gives every copy the same schedule; ``set_faults(faults, copies=[...])``
gives some copies another (validated once, then installed in every named copy, all or nothing).
Each copy counts its own episodes and draws its own faults, as a single env does.

Faces: :func:`pz_faultyrobots.wrappers.sb3.BatchedVecEnv` (an SB3 ``VecEnv``, one slot per (copy,
agent)) and ``gymnasium.make_vec("faultyrobots/FaultyAnt-v0", num_envs=N,
vectorization_mode="vector_entry_point")``.
"""

from __future__ import annotations

import concurrent.futures

import numpy as np
from gymnasium.utils import seeding

from pz_faultyrobots.arguments import check_int, is_int, shown

__all__ = ["BACKENDS", "BATCHED", "BatchedEnv", "MAX_COPIES", "WARP", "has_batched", "make_batched"]

#: Most copies of one batched env (each copy of the ant holds about 1.2 MB).
MAX_COPIES = 65536


#: The envs with a batched version (full ids) -> the module and class that batch them.
BATCHED = {
    "faultyrobots/faulty_ant-v0": ("pz_faultyrobots.ant.batched", "BatchedFaultyAnt"),
    "faultyrobots/soccer_twos-v0": ("pz_faultyrobots.soccer.batched", "BatchedSoccerTwos"),
}


def has_batched(env_id: str) -> bool:
    """Whether ``env_id`` (any form ``make`` takes) has a batched version that is installed."""
    import importlib.util

    from pz_faultyrobots.registration import full_id

    try:
        entry = BATCHED.get(full_id(env_id))
    except (TypeError, ValueError):
        return False
    return entry is not None and importlib.util.find_spec(entry[0]) is not None


#: The envs with a MuJoCo Warp backend (``backend="warp"``) -> the module and class.
WARP = {
    "faultyrobots/faulty_ant-v0": ("pz_faultyrobots.ant.warp_batched", "WarpFaultyAnt"),
}
BACKENDS = ("mujoco", "warp")


def make_batched(env_id: str, num_envs: int = 8, threads: int = 1, backend: str = "mujoco", device=None,
                 **env_kwargs):
    """``num_envs`` copies of the env registered as ``env_id``, stepped together.

    ``env_kwargs`` are the env's own keyword arguments (checked as ``pz_faultyrobots.make`` checks
    them). ``backend="mujoco"`` (default): C MuJoCo, the copies stepped by ``threads`` threads (an
    int in [1, 256]; more threads than copies are not used), NumPy arrays in and out (see
    :mod:`pz_faultyrobots.batched`). ``backend="warp"``: MuJoCo Warp on ``device`` (``"cuda"``,
    ``"cuda:N"`` or ``"cpu"``; default: CUDA where torch sees it), torch tensors in and out (see
    :mod:`pz_faultyrobots.ant.warp_batched`); the faulty ant only."""
    from pz_faultyrobots.registration import full_id

    import importlib

    name = full_id(env_id)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {shown(backend)}")
    if backend == "warp":
        if name not in WARP:
            raise ValueError(f"{name} has no MuJoCo Warp backend; backend='warp' takes: {', '.join(WARP)}")
        if threads != 1:
            raise ValueError("threads is the C backend's (its thread pool); backend='warp' steps every copy on its "
                             "device in one call: leave threads at 1")
        module, cls = WARP[name]
        return getattr(importlib.import_module(module), cls)(num_envs=num_envs, device=device, **env_kwargs)
    if device is not None:
        raise ValueError("device is the warp backend's; backend='mujoco' runs on the CPU (device=None)")
    if name not in BATCHED:
        raise ValueError(f"{name} has no batched version; batched: {', '.join(BATCHED)}")
    module, cls = BATCHED[name]
    return getattr(importlib.import_module(module), cls)(num_envs=num_envs, threads=threads, **env_kwargs)


def check_seeds(seed, n: int) -> list:
    """``seed`` (``None``, an int, or ``n`` ints) as one seed or ``None`` per copy."""
    if seed is None:
        return [None] * n
    if is_int(seed):
        if seed < 0:
            raise ValueError(f"seed must be an int >= 0 (copy c gets seed + c), a list of {n} of them, or None; "
                             f"got {shown(seed)}")
        return [int(seed) + c for c in range(n)]
    if isinstance(seed, (list, tuple, np.ndarray)) and len(seed) == n:
        seeds = list(seed)
        for s in seeds:
            if s is not None and not (is_int(s) and s >= 0):
                raise ValueError(f"seeds must be ints >= 0 or None, got {shown(s)}")
        return [None if s is None else int(s) for s in seeds]
    raise TypeError(f"seed must be None, an int >= 0 (copy c gets seed + c) or a list of {n} ints (one per copy), "
                    f"got {shown(seed)}")


def check_copies(copies, n: int) -> list[int]:
    """``copies`` (``None``: all ``n``; an int; or ints) as a list of copy indices, checked."""
    if copies is None:
        return list(range(n))
    if is_int(copies):
        copies = [copies]
    if not isinstance(copies, (list, tuple, range, np.ndarray)):
        raise TypeError(f"copies must be None, an int or a list of ints in [0, {n}), got {shown(copies)}")
    out = []
    for c in copies:
        if not is_int(c) or not 0 <= c < n:
            raise ValueError(f"copies must be ints in [0, {n}) (the copies of this batched env), got {shown(c)}")
        out.append(int(c))
    return out


class BatchedEnv:
    """What the batched envs share: copies, the thread pool, seeding, faults, per-copy views.

    A subclass builds ``self.envs`` (the copies, ordinary envs of the package whose state this
    object keeps) and implements :meth:`_advance` (steps the physics of some copies; run in the
    pool's threads), :meth:`reset` and :meth:`step`."""

    def _init_batched(self, num_envs: int, threads: int) -> None:
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_COPIES)
        self.threads = check_int("threads", threads, 1, 256)
        workers = min(self.threads, self.num_envs)
        #: contiguous chunks of copies, one per thread (the first is stepped by the caller's thread)
        self._chunks = [chunk for chunk in np.array_split(np.arange(self.num_envs), workers) if len(chunk)]
        self._chunks = [chunk.tolist() for chunk in self._chunks]
        self._pool = (concurrent.futures.ThreadPoolExecutor(len(self._chunks) - 1, thread_name_prefix="mj_step")
                      if len(self._chunks) > 1 else None)
        self._started = False
        self.closed = False

    @staticmethod
    def _refuse_render(env_kwargs: dict, env_id: str) -> None:
        """A batched env has no render mode: raise for one, drop ``render_mode=None``."""
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(f"a batched env does not render; make one copy with render_mode (e.g. "
                             f"pz_faultyrobots.make({env_id!r}, render_mode='rgb_array')) to watch it")
        env_kwargs.pop("render_mode", None)

    def _take_copies(self, first, make) -> None:
        """Copy 0 is ``first`` (built and checked by the caller), the others ``make()``; what the
        copies share is read from ``first``."""
        self.envs = [first] + [make() for _ in range(self.num_envs - 1)]
        self.possible_agents = list(first.possible_agents)
        self.agents = self.possible_agents
        self.observation_spaces, self.action_spaces = first.observation_spaces, first.action_spaces
        self.state_space, self.observation_dtype = first.state_space, first.observation_dtype
        self.agent_groups = first.agent_groups

    # -- stepping ------------------------------------------------------------------------------
    def _step_physics(self) -> None:
        """Advance every copy's physics by one env step, ``threads`` threads at once."""
        if self._pool is None:
            self._advance(self._chunks[0])
            return
        futures = [self._pool.submit(self._advance, chunk) for chunk in self._chunks[1:]]
        error = None
        try:
            self._advance(self._chunks[0])
        except BaseException as caught:  # wait for the threads before raising
            error = caught
        for future in futures:
            try:
                future.result()
            except BaseException as caught:  # noqa: BLE001 - the first error is raised below
                error = error or caught
        if error is not None:
            raise error

    def _advance(self, copies: list[int]) -> None:
        raise NotImplementedError

    def _apply_controls(self, command: np.ndarray) -> np.ndarray:
        """The applied controls: the commands, through their copy's faults where a copy has any."""
        if not self._control_copies:
            return command
        applied = command.copy()
        t, envs = self._t, self.envs
        for c in self._control_copies:
            applied[c] = envs[c].injector.apply_controls(command[c], int(t[c]))
        return applied

    def _check_usable(self) -> None:
        if self.closed:
            raise RuntimeError("this batched env is closed; make a new one")

    def _check_started(self) -> None:
        self._check_usable()
        if not self._started:
            raise RuntimeError("step() called before reset()")

    # -- seeding -------------------------------------------------------------------------------
    def _seed_copy(self, c: int, seed: int | None) -> None:
        """Seed copy ``c`` as ``reset(seed=seed)`` seeds a single env (its physics and faults)."""
        env = self.envs[c]
        if seed is not None or env._np_random is None:
            env._np_random, env._np_random_seed = seeding.np_random(seed)
            env.injector.seed(np.random.default_rng([env._np_random_seed, 0xFA]))

    # -- faults --------------------------------------------------------------------------------
    def _copies(self, copies) -> list[int]:
        """``copies`` (``None``: all; an int; or ints) as a list of copy indices, checked."""
        return check_copies(copies, self.num_envs)

    def set_faults(self, faults, copies=None) -> None:
        """Replace the fault schedule of ``copies`` (default: every copy) from the next step
        (redrawn for the running episodes, as ``env.set_faults``). All or nothing: the schedule is
        checked once against the env's targets before any copy changes."""
        from pz_faultyrobots.faults import check_targets, parse_faults

        self._check_usable()
        chosen = self._copies(copies)
        schedule = parse_faults(faults)
        check_targets(schedule, self.envs[0].injector.targets)
        for c in chosen:
            self._sync(c)
            self.envs[c].set_faults(schedule)
        self._faults_changed()

    def faults(self, copy: int = 0):
        """The fault schedule of copy ``copy`` (a tuple of ``Fault``)."""
        return self.envs[self._copies(copy)[0]].faults

    def active_faults(self, copy: int):
        """The faults acting now in copy ``copy``, each with its drawn target."""
        return self.env_at(copy).active_faults

    def episode_faults(self, copy: int):
        """The faults drawn for copy ``copy``'s current episode."""
        return self.env_at(copy).episode_faults

    @property
    def episodes(self) -> np.ndarray:
        """Each copy's episode number (0 for its first; -1 before ``reset()``)."""
        return np.array([env.injector.episode for env in self.envs])

    @property
    def step_counts(self) -> np.ndarray:
        """Steps taken in each copy's current episode."""
        return self._t.copy()

    def _faults_changed(self) -> None:
        """Recompute which copies need the per-copy fault code (after draws or new schedules): the
        copies whose controls go through their injector (an actuator fault drawn, or a ``delay``
        in the schedule, whose command history runs from the first step), those with sensor faults
        drawn, and those with any fault drawn (fault masks, health values)."""
        injectors = [env.injector for env in self.envs]
        self._control_copies = [c for c, inj in enumerate(injectors)
                                if inj._actuator_drawn or inj._history.shape[0] > 1]
        self._sensor_copies = [c for c, inj in enumerate(injectors) if inj._sensor_drawn]
        self._sensor_set = set(self._sensor_copies)
        self._drawn_copies = [c for c, inj in enumerate(injectors) if inj._drawn]
        self._physical_copies = [c for c, inj in enumerate(injectors) if inj.physics_changed]

    def _apply_physics(self) -> None:
        """After a step: the models of the copies with physical faults take the new step's fields."""
        t, envs = self._t, self.envs
        for c in self._physical_copies:
            envs[c].injector.apply_physics(int(t[c]))

    def _attributes_changed(self) -> None:
        """Re-read what the copies' attributes decide (after a caller set some on ``env_at(c)``)."""

    # -- spaces and attributes ------------------------------------------------------------------
    def observation_space(self, agent):
        """One copy's observation space of ``agent`` (unpadded; rows are padded to ``obs_size``)."""
        return self.observation_spaces[agent]

    def action_space(self, agent):
        """One copy's action space of ``agent``."""
        return self.action_spaces[agent]

    @property
    def max_cycles(self) -> int:
        """Steps per episode before truncation (copy 0's; setting it sets every copy's, checked first)."""
        return self.envs[0].max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.envs[0].max_cycles = value  # checked here first
        for env in self.envs[1:]:
            env.max_cycles = value
        self._attributes_changed()

    # -- copies --------------------------------------------------------------------------------
    def _sync(self, c: int) -> None:
        """Write what this object keeps for copy ``c`` into ``self.envs[c]``."""

    def env_at(self, c: int):
        """Copy ``c`` as an ordinary env of the package, brought up to date (its state, step
        count, faults, random streams): read it (``state()``, ``active_faults``, ``data``),
        copy or pickle it; stepping it directly leaves this batched env behind."""
        c = self._copies(c)[0]
        self._sync(c)
        return self.envs[c]

    def get_resume_state(self, copy: int) -> dict:
        """Copy ``copy``'s random streams and episode count (``env.get_resume_state``)."""
        return self.env_at(copy).get_resume_state()

    def set_resume_state(self, state: dict, copy: int) -> None:
        """Restore copy ``copy``'s streams for its next reset (``env.set_resume_state``); the
        batched env then needs a ``reset()`` before it steps again."""
        self.env_at(copy).set_resume_state(state)
        self._started = False

    def close(self) -> None:
        """Stop the threads and close every copy. Idempotent."""
        if self.closed:
            return
        self.closed = True
        if self._pool is not None:
            self._pool.shutdown(wait=True)
        for env in self.envs:
            env.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __len__(self) -> int:
        return self.num_envs
