"""The faulty ant, batched: N copies stepped in one call (``pz_faultyrobots.make_batched("faulty_ant-v0")``).

See :mod:`pz_faultyrobots.batched` for the arrays in and out. Per step, the copies' physics runs in
the thread pool (per copy: set ``ctrl``, ``mj_step`` × ``frame_skip``, ``mj_rnePostConstraint``,
and the state's rows copied into stacked arrays); then, for all copies at once, the Ant-v5
arithmetic of :class:`~pz_faultyrobots.ant.faulty_ant_base.AntPhysics.step` (the same operations
in the same order, so the same bits), the health and blow-up checks, and the agents' observations
gathered from the stacked readings with the env's index table. Faults stay each copy's own: a copy
with an actuator fault drawn for its episode has its control passed through its own
:class:`~pz_faultyrobots.faults.FaultInjector` (only those copies, so a healthy batch pays
nothing for the fault model), and likewise for sensor faults and health values.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv
from pz_faultyrobots.batched import BatchedEnv, check_seeds
from pz_faultyrobots.stability import _WARNINGS

__all__ = ["BatchedFaultyAnt"]

#: The Ant-v5 info terms, in the single env's order.
TERMS = ("x_position", "y_position", "distance_from_origin", "x_velocity", "y_velocity",
         "reward_forward", "reward_ctrl", "reward_contact", "reward_survive")
_INFO_KEYS = TERMS + ("physics_unstable",)
_REWARD_COLUMNS = [j for j, term in enumerate(TERMS) if term.startswith("reward_")]


class BatchedFaultyAnt(BatchedEnv):
    """``num_envs`` faulty ants stepped together by ``threads`` threads (module docstrings).

    Every keyword of :class:`~pz_faultyrobots.ant.faulty_ant.FaultyAntEnv` applies (checked by
    it) except ``render_mode`` (render one copy: ``envs.env_at(c)``, made with a render mode, is an
    ordinary env). Partitions whose agents see different numbers of values (``8x1``) are padded
    as with ``pad_observations=True``."""

    metadata = FaultyAntEnv.metadata

    def __init__(self, num_envs: int = 8, threads: int = 1, **env_kwargs):
        self._refuse_render(env_kwargs, "faulty_ant-v0")
        self._init_batched(num_envs, threads)
        first = FaultyAntEnv(**env_kwargs)  # every argument checked here, before the copies
        if first._obs_slices is not None:  # agents of different sizes: pad them
            env_kwargs = {**env_kwargs, "pad_observations": True}
            first = FaultyAntEnv(**env_kwargs)
        self.env_kwargs = dict(env_kwargs)
        self._take_copies(first, lambda: FaultyAntEnv(**env_kwargs))
        n = self.num_envs
        #: each agent's own observation size (rows are zero-padded to ``obs_size``)
        self.obs_sizes = [len(first.agent_obs_index[a]) + (len(group) if first.fault_observation else 0)
                          for a, group in zip(self.possible_agents, first.partition)]
        self.act_sizes = list(first._act_sizes)
        n_agents, width = len(self.possible_agents), max(self.act_sizes)
        self.obs_size, self.act_size = first._obs_table.shape[1], width

        physics = first.physics
        model = physics.model
        self.dt = physics.dt
        self._frame_skip = physics.frame_skip
        self._main = physics.main_body
        self._qs = physics._qpos_start
        self._cfrc = physics.include_cfrc_ext
        self._weights = (physics.forward_reward_weight, physics.healthy_reward_weight,
                         physics.ctrl_cost_weight, physics.contact_cost_weight)
        self._z_range = physics.healthy_z_range
        self._force_range = physics.contact_force_range
        self._terminate = physics.terminate_when_unhealthy
        self._speed_sq, self._max_speed = physics.blew_up._speed_sq, physics.blew_up.max_speed
        self._ctrl_low, self._ctrl_high = physics.ctrl_low, physics.ctrl_high

        # -- index tables -----------------------------------------------------------------------
        # actions (copies, agents, width) flattened -> the command in data.ctrl order
        flat_of_joint = np.concatenate([i * width + np.arange(k) for i, k in enumerate(self.act_sizes)])
        command_take = np.empty_like(flat_of_joint)
        command_take[first._act_index] = flat_of_joint
        self._act_take = command_take
        self._obs_table = first._obs_table  # (agents, obs_size): one gather for every copy
        nu = model.nu
        self._n_readings = first.layout.obs_size
        self._fault_obs = first.fault_observation
        # readings | health values (fault_observation) | one zero (padding): the gather's source
        self._health_col = self._n_readings
        self._zero_col = self._n_readings + (nu if self._fault_obs else 0)
        self._source = np.zeros((n, self._zero_col + 1))
        if self._fault_obs:
            self._source[:, self._health_col:self._zero_col] = 1.0
        mask_table = np.full((n_agents, width), nu, dtype=np.intp)  # column nu: a zero, for padding
        for i, index in enumerate(first._mask_index):
            mask_table[i, :len(index)] = index
        self._mask_table = mask_table

        # -- stacked state ------------------------------------------------------------------------
        self._qpos = np.zeros((n, model.nq))
        self._qvel = np.zeros((n, model.nv))
        self._forces = np.zeros((n, model.nbody, 6))  # cfrc_ext as MuJoCo left it
        self._clipped = np.zeros((n, model.nbody, 6))
        self._xy = np.zeros((n, 2))  # the main body's x, y
        self._warnings = np.zeros((n, len(first.data.warning.number)), dtype=np.int64)
        self._seen = np.zeros(n, dtype=np.int64)  # divergence warnings counted up to the last check
        self._t = np.zeros(n, dtype=np.int64)
        self._state = np.zeros((n, self._n_readings))
        self._applied = np.zeros((n, nu))  # the last applied control (a stuck fault freezes it)
        self._mask = np.zeros((n, nu + 1))
        self._terms = np.zeros((n, len(_INFO_KEYS)))
        self.end_reasons: list[str | None] = [None] * n
        # per copy: the views of its MjData the threads read and write (MjData's arrays never move)
        self._views = [
            (env.physics.model, env.physics.data, env.physics.data.ctrl, env.physics.data.qpos, env.physics.data.qvel,
             env.physics.data.cfrc_ext, env.physics.data.xpos[self._main, :2], env.physics.data.warning.number)
            for env in self.envs
        ]
        self._attributes_changed()
        self._control_copies: list[int] = []
        self._sensor_copies: list[int] = []
        self._sensor_set: set[int] = set()
        self._drawn_copies: list[int] = []

    def _observe_readings(self) -> None:
        """Make each copy's one observation row its sensor readings in Ant-v5's order (then the
        health values): the one-agent Gymnasium face (``faulty_ant_gym``), whose single agent
        holds every actuator in ``data.ctrl`` order."""
        if len(self.possible_agents) != 1 or list(self._act_take) != list(range(len(self._ctrl_low))):
            raise ValueError("the readings are the observation of one agent holding every actuator in ctrl order")
        columns = np.arange(self._n_readings)
        if self._fault_obs:
            columns = np.concatenate((columns, self._health_col + np.arange(len(self._ctrl_low))))
        self._obs_table = columns[None]
        self.obs_size = self.obs_sizes[0] = len(columns)

    def _attributes_changed(self) -> None:
        self._max_cycles = np.array([env.max_cycles for env in self.envs], dtype=np.int64)

    # -- API ----------------------------------------------------------------------------------
    def reset(self, seed=None, options=None):
        """Start every copy's next episode; ``seed``: ``None``, an int (copy ``c`` gets
        ``seed + c``) or one seed per copy. Returns ``(observations, infos)``."""
        self._check_usable()
        seeds = check_seeds(seed, self.num_envs)
        for c in range(self.num_envs):
            self._reset_copy(c, seeds[c])
        self._started = True
        self._faults_changed()
        rows = np.arange(self.num_envs)
        observations = self._observe(self._state, rows)
        return observations, self._reset_infos(rows)

    def step(self, actions):
        """Apply ``actions`` (``(copies, agents, act_size)``) in every copy for one control step.

        Returns ``(observations, rewards, terminations, truncations, infos)``; copies that ended
        are already reset (``infos["_final"]``, ``infos["final_obs"]``, ``infos["final_info"]``)."""
        self._check_started()
        command = self._command(actions)
        self._applied = applied = self._apply_controls(command)
        before = self._xy.copy()
        self._step_physics()
        self._t += 1
        t = self._t
        if self._physical_copies:
            self._apply_physics()

        # -- Ant-v5's step, for every copy at once (faulty_ant_base.AntPhysics.step) ------------
        qpos, qvel, n = self._qpos, self._qvel, self.num_envs
        velocity = (self._xy - before) / self.dt  # (x, y) of the main body
        clipped = self._clipped
        np.maximum(self._forces, self._force_range[0], out=clipped)
        np.minimum(clipped, self._force_range[1], out=clipped)
        if self._cfrc:
            state = np.concatenate((qpos[:, self._qs:], qvel, clipped[:, 1:].reshape(n, -1)), axis=1)
        else:
            state = np.concatenate((qpos[:, self._qs:], qvel), axis=1)
        finite = np.isfinite(state).all(axis=1) & np.isfinite(qpos[:, :2]).all(axis=1)
        low, high = self._z_range
        z = qpos[:, 2]
        healthy = finite & (low <= z) & (z <= high)
        forward_weight, healthy_weight, ctrl_weight, contact_weight = self._weights
        terms = self._terms  # (copies, len(TERMS) + 1): the info terms, then physics_unstable
        planar = qpos[:, :2]
        terms[:, 0:2] = planar
        terms[:, 2] = np.sqrt(np.square(planar).sum(axis=1))
        terms[:, 3:5] = velocity
        forward_reward = np.multiply(velocity[:, 0], forward_weight, out=terms[:, 5])
        ctrl_cost = ctrl_weight * np.square(applied).sum(axis=1)
        contact_cost = contact_weight * np.square(clipped).reshape(n, -1).sum(axis=1)
        np.negative(ctrl_cost, out=terms[:, 6])
        np.negative(contact_cost, out=terms[:, 7])
        healthy_reward = np.multiply(healthy, healthy_weight, out=terms[:, 8])
        reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)

        # -- blow-ups (stability.BlowUpDetector, for every copy) -------------------------------
        warnings = self._warnings[:, _WARNINGS].sum(axis=1)
        new_warning = warnings != self._seen
        self._seen = warnings
        calm = ((np.einsum("ij,ij->i", qvel, qvel) <= self._speed_sq) & (np.einsum("ij,ij->i", qpos, qpos) < np.inf)
                & (np.abs(velocity) <= self._max_speed).all(axis=1))
        unstable = new_warning | ~calm | ~finite | ~np.isfinite(reward)
        terms[:, -1] = unstable
        if unstable.any():  # a blown-up state's reward means nothing: 0, as its terms
            state[unstable] = np.nan_to_num(state[unstable], nan=0.0, posinf=0.0, neginf=0.0)
            reward[unstable] = 0.0
            bad = terms[unstable]
            bad[:, _REWARD_COLUMNS] = 0.0
            bad[~np.isfinite(bad)] = 0.0
            terms[unstable] = bad
        self._state = state
        terminated = unstable | (~healthy & self._terminate)
        truncated = t >= self._max_cycles

        rows = np.arange(n)
        observations = self._observe(state, rows)
        infos = self._terms_infos(terms, rows)
        done = terminated | truncated
        if done.any():
            ended = np.flatnonzero(done)
            for c in ended.tolist():
                self.end_reasons[c] = ("physics_unstable" if unstable[c] else "unhealthy" if terminated[c]
                                       else "max_cycles")
            final_info = {key: value.copy() for key, value in infos.items()}
            final_info["state"] = state.astype(self.observation_dtype)
            infos["final_obs"] = observations.copy()
            infos["final_info"] = final_info
            for c in ended.tolist():
                self._reset_copy(c, None)
            self._faults_changed()
            observations[ended] = self._observe(self._state, ended)
            for key, value in self._reset_infos(ended).items():
                infos[key][ended] = value
        infos["_final"] = done
        agents = len(self.possible_agents)
        rewards = np.repeat(reward[:, None], agents, axis=1)
        terminations = np.repeat(terminated[:, None], agents, axis=1)
        truncations = np.repeat(truncated[:, None], agents, axis=1)
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """``(copies, state_size)``: each copy's true state (the Ant-v5 observation)."""
        return self._state.astype(self.observation_dtype)

    # -- pieces ---------------------------------------------------------------------------------
    def _advance(self, copies: list[int]) -> None:
        """Step the physics of ``copies`` (in a thread of the pool: MuJoCo releases the GIL)."""
        applied, nstep = self._applied, self._frame_skip
        qpos_out, qvel_out, forces_out, xy_out, warnings_out = (self._qpos, self._qvel, self._forces, self._xy,
                                                                self._warnings)
        step, post = mujoco.mj_step, mujoco.mj_rnePostConstraint
        for c in copies:
            model, data, ctrl, qpos, qvel, forces, xy, warnings = self._views[c]
            ctrl[:] = applied[c]
            step(model, data, nstep=nstep)
            post(model, data)
            qpos_out[c] = qpos
            qvel_out[c] = qvel
            forces_out[c] = forces
            xy_out[c] = xy
            warnings_out[c] = warnings

    def _command(self, actions) -> np.ndarray:
        """``(copies, agents, act_size)`` actions as ``(copies, nu)`` commands in ``data.ctrl``
        order, clipped to the control range; a clear error for a wrong shape, type or value."""
        if type(actions) is not np.ndarray:
            try:
                actions = np.asarray(actions)
            except (TypeError, ValueError, RuntimeError):
                raise TypeError(f"actions must be an array of real numbers, got {type(actions).__name__}") from None
        expected = (self.num_envs, len(self.possible_agents), self.act_size)
        if actions.dtype.kind not in "fiu":
            raise TypeError(f"actions must be real numbers (integers or floats), got dtype {actions.dtype}")
        if actions.shape != expected:
            raise ValueError(f"actions must have shape {expected} (copies, agents, actuators), got {actions.shape}")
        command = actions.reshape(self.num_envs, -1).take(self._act_take, axis=1).astype(np.float64)
        if not np.isfinite(command).all():
            bad = sorted(set(np.flatnonzero(~np.isfinite(command).all(axis=1)).tolist()))
            raise ValueError(f"actions of copies {bad} contain NaN or inf")
        np.minimum(command, self._ctrl_high, out=command)
        np.maximum(command, self._ctrl_low, out=command)
        return command

    def _observe(self, state: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """``(len(rows), agents, obs_size)`` observations of copies ``rows`` (their readings
        ``state[rows]``, sensor faults and health values applied); fills ``self._mask[rows]``."""
        source, t, envs = self._source, self._t, self.envs
        full = len(rows) == self.num_envs
        where = slice(None) if full else rows
        source[where, :self._n_readings] = state[where]
        self._mask[where] = 0.0
        if self._fault_obs:
            source[where, self._health_col:self._zero_col] = 1.0
        chosen = None if full else set(rows.tolist())
        for c in self._drawn_copies:
            if chosen is not None and c not in chosen:
                continue
            injector = envs[c].injector
            tc = int(t[c])
            if c in self._sensor_set:
                source[c, :self._n_readings] = injector.apply_readings(state[c], tc)
            mask, health = injector.mask_and_health(tc)
            self._mask[c, :-1] = mask
            if self._fault_obs:
                source[c, self._health_col:self._zero_col] = health
        gathered = (source if full else source[rows]).take(self._obs_table, axis=1)
        if gathered.dtype != self.observation_dtype:
            gathered = gathered.astype(self.observation_dtype)
        return gathered

    def _terms_infos(self, terms: np.ndarray, rows: np.ndarray) -> dict:
        """The info arrays ``(len(rows), agents, ...)`` of ``terms`` (``(len(rows), len(TERMS) + 1)``:
        the shared terms and ``physics_unstable``, repeated over the agents), and the fault masks."""
        repeated = np.repeat(terms[:, None, :], len(self.possible_agents), axis=1)
        infos = {key: repeated[:, :, j] for j, key in enumerate(_INFO_KEYS)}
        mask = self._mask if len(rows) == self.num_envs else self._mask[rows]
        infos["fault_mask"] = mask.take(self._mask_table, axis=1)
        return infos

    def _reset_infos(self, rows: np.ndarray) -> dict:
        """The info arrays at reset of copies ``rows`` (positions, everything else 0)."""
        terms = np.zeros((len(rows), len(_INFO_KEYS)))
        planar = self._qpos[rows, :2]
        terms[:, 0:2] = planar
        terms[:, 2] = np.sqrt(np.square(planar).sum(axis=1))
        return self._terms_infos(terms, rows)

    def _reset_copy(self, c: int, seed: int | None) -> None:
        """Start copy ``c``'s next episode exactly as ``env.reset(seed=seed)`` does."""
        env = self.envs[c]
        env._begin_episode(seed)
        physics = env.physics
        physics.reset(env._np_random)
        env._state = self._state[c] = physics.observation()
        _, data, _, qpos, qvel, forces, xy, warnings = self._views[c]
        self._qpos[c], self._qvel[c], self._forces[c], self._xy[c] = qpos, qvel, forces, xy
        self._warnings[c] = warnings
        self._seen[c] = physics.blew_up._seen
        self._t[c] = 0
        self._applied[c] = 0.0
        self.end_reasons[c] = None

    def _sync(self, c: int) -> None:
        env = self.envs[c]
        if not self._started:
            return
        env._t = int(self._t[c])
        env._state = self._state[c].copy()
        env.agents = env.possible_agents[:]
        env.end_reason = None
        env.physics.blew_up._seen = int(self._seen[c])
        if c not in self._control_copies:  # its injector did not see the last controls
            env.injector._last_ctrl[:] = self._applied[c]
