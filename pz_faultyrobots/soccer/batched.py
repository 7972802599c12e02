"""Soccer twos, batched: N games stepped in one call (``pz_faultyrobots.make_batched("soccer_twos-v0")``).

See :mod:`pz_faultyrobots.batched` for the arrays in and out: observations ``(copies, 4,
obs_size)`` (players in ``PLAYERS`` order), actions ``(copies, 4, 3)`` (``"discrete"``: choices in
{0, 1, 2}; ``"continuous"``: floats) or ``(copies, 4)`` (``"discrete_flat"``: choices in [0, 27)),
rewards, terminations and truncations ``(copies, 4)``, infos a dict of ``(copies, 4)`` arrays (the
single env's keys) and ``fault_mask`` ``(copies, 4, 3)``.

Per step, the copies' MuJoCo work runs in the thread pool (per copy: set ``ctrl``, ``mj_step`` ×
5, turn the ray fans to the players' headings and cast them, one ``mj_multiRay`` per player, and
copy the state's rows into stacked arrays); then, for all copies at once, what
:class:`~pz_faultyrobots.soccer.soccer_twos.SoccerTwosEnv` does per copy: goals, the blow-up
checks, the rays' tags and distances, the vector observations, the frame stack (one array, shifted
by a frame per step), shaping and rewards, infos. The operations and their order are the single
env's, so the numbers are the same bits. Per-copy Python is left for the copies that need it:
kicks (a player driving into the ball: the vectorised test finds them, the single env's
``_kick`` kicks), copies with faults drawn for their episode (their own
:class:`~pz_faultyrobots.faults.FaultInjector`), goal rewards and kickoffs, resets (the copy's own
``reset``), and the dense shaping terms' distances (``math.hypot``, whose bits NumPy's ``hypot``
does not promise).

Automatic resets use each copy's ``default_reset_options`` (``envs.env_at(c).default_reset_options
= {...}``, as a curriculum sets it); ``envs.default_reset_options = {...}`` sets every copy's.
"""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np

from pz_faultyrobots.arguments import shown
from pz_faultyrobots.batched import BatchedEnv, check_seeds
from pz_faultyrobots.soccer.arena import PLAYERS
from pz_faultyrobots.soccer.soccer_base import CENTRE_RAY, RAY_TAGS, SHAPING_REWARD, VALUES_PER_RAY
from pz_faultyrobots.soccer.soccer_twos import _DISTANCE_OF, _FLAT_LEVELS, _LEVELS, SoccerTwosEnv
from pz_faultyrobots.stability import _WARNINGS

__all__ = ["BatchedSoccerTwos"]

#: The single env's info keys, in its order (``fault_mask`` comes last, ``(copies, 4, 3)``).
_INFO_KEYS = ("reward_goal", "reward_existential", "reward_ball_seen", "reward_face_ball",
              "reward_ball_to_goal", "reward_approach_ball", "reward_behind_ball", "reward_guard_goal",
              "score_own", "score_opponent", "goal", "winner", "physics_unstable")
_COLUMN = {key: j for j, key in enumerate(_INFO_KEYS)}
_BALL = RAY_TAGS.index("ball")
_TEAM = np.array([0, 0, 1, 1])  # PLAYERS order: blue, blue, purple, purple
_SIDE = np.array([1.0, 1.0, -1.0, -1.0])  # a team's view of blue's numbers
#: Relative margin to the blow-up bounds within which a copy is checked as the single env checks
#: it (``ndarray.dot``, whose rounding the stacked arithmetic does not promise).
_NEAR = 1e-6


class BatchedSoccerTwos(BatchedEnv):
    """``num_envs`` soccer-twos games stepped together by ``threads`` threads (module docstrings).

    Every keyword of :class:`~pz_faultyrobots.soccer.soccer_twos.SoccerTwosEnv` applies (checked
    by it) except ``render_mode``: to watch a game, make a single env with a render mode."""

    metadata = SoccerTwosEnv.metadata

    def __init__(self, num_envs: int = 8, threads: int = 1, **env_kwargs):
        self._refuse_render(env_kwargs, "soccer_twos-v0")
        self._init_batched(num_envs, threads)
        first = SoccerTwosEnv(**env_kwargs)  # every argument checked here, before the copies
        self.env_kwargs = dict(env_kwargs)
        self._take_copies(first, lambda: SoccerTwosEnv(**env_kwargs))
        n = self.num_envs
        self.action_type, self.obs_type = first.action_type, first.obs_type
        self.obs_size = first.observation_spaces[PLAYERS[0]].shape[0]
        self.act_size = 1 if first.action_type == "discrete_flat" else 3
        self.obs_sizes = [self.obs_size] * 4
        self.act_sizes = [self.act_size] * 4

        physics = first.physics
        model = physics.model
        self.dt = physics.dt
        self._substeps = physics.substeps
        self._frame = first._frame_size
        self._frames_end = first._frame_size * first.frame_stack  # then 3 health values, if any
        self._fault_obs = first.fault_observation
        self._scale = None if first._vector_scale is None else first._vector_scale.reshape(4, -1)
        self._shaping = first.shaping
        self._dense = first._dense
        self._dense_weights = first._dense_weights
        self._shaped = first._shaped
        self._existential = np.array(first._existential)
        self._role_goal = {k: np.array(v) for k, v in first._role_goal.items()}
        self._team_mode = first.reward_mode == "team"
        #: rays are cast when observed or when shaping reads them (ball_seen, face_ball)
        self._cast = first.obs_type == "rays" or "ball_seen" in first.shaping or "face_ball" in first.shaping
        self._kicks = physics.kick_speed > 0
        self._ball_q, self._ball_v = physics.ball_qpos, physics.ball_qvel
        self._player_q, self._player_v = physics.player_qpos, physics.player_qvel
        spec = physics.spec
        self._goal_x = spec.half_length + spec.ball_radius
        self._goal_y = spec.goal_half_width
        self._reach_sq = physics._contact_reach**2
        detector = physics.blew_up
        self._speed_sq, self._watched, self._position_sq = detector._speed_sq, detector.positions, detector._position_sq
        # Per value of the state (qpos, qvel): a bound below which the blow-up checks' sums of squares
        # are surely within theirs, rounding included, so a copy inside every bound is calm.
        nq, nv = model.nq, model.nv
        calm = np.full(nq + nv, 1e150)  # qpos: a finite sum of squares
        calm[self._watched] = (1 - _NEAR) * math.sqrt(self._position_sq / len(self._watched))
        calm[nq:] = (1 - _NEAR) * math.sqrt(self._speed_sq / nv)
        self._calm_bound = calm
        # the kick test's columns of qpos: the ball's x, y, then each player's x, y
        self._kick_cols = np.concatenate(([physics.ball_qpos, physics.ball_qpos + 1], physics.player_qpos[:, :2].ravel()))

        # -- stacked state ------------------------------------------------------------------------
        self._state = np.zeros((n, nq + nv))  # each copy's qpos then qvel, after its last step
        self._qpos, self._qvel = self._state[:, :nq], self._state[:, nq:]
        self._score_rows = np.zeros((n, 2, 4))  # the infos' score_own, score_opponent
        self._warnings = np.zeros((n, len(first.data.warning.number)), dtype=np.int64)
        self._seen = np.zeros(n, dtype=np.int64)  # divergence warnings counted up to the last check
        self._t = np.zeros(n, dtype=np.int64)
        self._score = np.zeros((n, 2), dtype=np.int64)  # blue, purple
        self._distances = np.zeros((n, 4, 4))  # SoccerPhysics.distances() of each copy's last step
        self._applied = np.zeros((n, 12))
        self._mask = np.zeros((n, 12))
        self._health = np.ones((n, 12))
        #: the observations: per player its last frame_stack frames, oldest first, then health
        self._obs = np.zeros((n, 4, self.obs_size), dtype=self.observation_dtype)
        n_rays = physics.n_rays
        self._geomid = np.zeros((n, 4, n_rays), dtype=np.int32)  # mj_multiRay's outputs, per copy and player
        self._dist = np.zeros((n, 4, n_rays))
        self._ray_rows, self._row_offsets = physics._ray_rows, physics._row_offsets
        self.end_reasons: list[str | None] = [None] * n
        # per copy: the views its thread reads and writes (MjData's arrays never move)
        self._views = [self._copy_views(c, env.physics) for c, env in enumerate(self.envs)]
        self._touched: set[int] = set()  # copies handed out by env_at since the last step
        self._attributes_changed()
        self._control_copies: list[int] = []
        self._sensor_copies: list[int] = []
        self._drawn_copies: list[int] = []

    def _copy_views(self, c: int, physics) -> tuple:
        """What ``_advance`` uses of copy ``c`` (its physics), gathered once."""
        data = physics.data
        if physics._eye_conj_heading is not None:
            heading = (physics._eye_conj_heading, None)
        else:  # the eyes' frames are not evenly spaced in site_xmat: gathered per step
            heading = (None, physics._eyes)
        calls = [(point, directions, self._geomid[c, i], self._dist[c, i], exclude)
                 for i, (point, directions, _, _, exclude) in enumerate(physics._ray_calls)]
        return (physics.model, data, data.ctrl, data.qpos, data.qvel, data.warning.number, heading,
                physics._heading, physics._heading[:, None], physics._ray_xy, physics._ray_fan, calls,
                physics._geomgroup, physics._multiray_normal, physics.ray_length, physics.n_rays)

    # -- attributes -----------------------------------------------------------------------------
    @property
    def default_reset_options(self) -> dict | None:
        """The options of the copies' automatic resets (copy 0's; setting it sets every copy's,
        checked first; ``env_at(c).default_reset_options`` is copy ``c``'s own)."""
        return self.envs[0].default_reset_options

    @default_reset_options.setter
    def default_reset_options(self, options: dict | None) -> None:
        SoccerTwosEnv._placement(options)
        for env in self.envs:
            env.default_reset_options = options

    def _attributes_changed(self) -> None:
        self._max_cycles = np.array([env.max_cycles for env in self.envs], dtype=np.int64)
        self._terminate_on_goal = np.array([env.terminate_on_goal for env in self.envs])

    # -- API ----------------------------------------------------------------------------------
    def reset(self, seed=None, options=None):
        """Start every copy's next game; ``seed``: ``None``, an int (copy ``c`` gets ``seed + c``)
        or one seed per copy; ``options``: ``None`` (each copy's ``default_reset_options``), one
        dict for every copy, or one dict (or ``None``) per copy. Returns ``(observations, infos)``."""
        self._check_usable()
        seeds = check_seeds(seed, self.num_envs)
        chosen = self._check_options(options)
        for c in range(self.num_envs):
            self._reset_copy(c, seeds[c], chosen[c])
        self._started = True
        self._touched.clear()
        self._attributes_changed()
        self._faults_changed()
        rows = np.arange(self.num_envs)
        return self._obs.copy(), self._reset_infos(rows)

    def step(self, actions):
        """Apply ``actions`` in every copy for one decision (0.1 s).

        Returns ``(observations, rewards, terminations, truncations, infos)``; copies that ended
        are already reset (``infos["_final"]``, ``infos["final_obs"]``, ``infos["final_info"]``)."""
        self._check_started()
        command = self._command(actions)
        self._refresh()
        self._applied = applied = self._apply_controls(command)
        if self._kicks:
            self._kick(applied[:, 0::3])
        self._step_physics()
        self._t += 1
        if self._physical_copies:
            self._apply_physics()
        t, n, envs = self._t, self.num_envs, self.envs

        goal = self._goals()
        unstable = self._blew_up()
        goal[unstable] = 0  # whatever the state says, nobody scored
        frames, seen = self._perceive(unstable)

        # -- rewards (SoccerTwosEnv.step, for every copy at once) -----------------------------
        block = np.zeros((n, len(_INFO_KEYS), 4))  # the infos' numbers, a (copies, 4) row per key
        scored = np.flatnonzero(goal)
        for c in scored.tolist():
            block[c, 0] = self._goal_rewards(c, int(goal[c]))
        block[:, 1] = self._existential
        if "ball_seen" in self._shaping:
            block[:, 2] = np.where(self._shaped, np.where(seen.any(axis=2), SHAPING_REWARD, -SHAPING_REWARD), 0.0)
        if "face_ball" in self._shaping:
            block[:, 3] = np.where(self._shaped, np.where(seen[:, :, CENTRE_RAY], SHAPING_REWARD, -SHAPING_REWARD),
                                   0.0)
        reward = block[:, 0] + block[:, 1] + block[:, 2] + block[:, 3]
        if self._dense:  # potential-based: w * (distance before - distance after)
            before = self._distances
            self._distances = after = np.array([env.physics.distances() for env in envs])
            stable = ~unstable  # nothing is paid for a blown-up state
            for term in self._dense:  # summed in the order of the info items
                k = _DISTANCE_OF[term]
                j = _COLUMN[f"reward_{term}"]
                block[stable, j] = self._dense_weights[term] * (before[stable, k] - after[stable, k])
                reward = reward + block[:, j]

        terminated = unstable.copy()
        for c in scored.tolist():
            self._score[c, 0 if goal[c] > 0 else 1] += 1
            self._score_rows[c] = self._score[c, [_TEAM, 1 - _TEAM]]
            if self._terminate_on_goal[c]:
                terminated[c] = True
            else:
                frames[c] = self._kick_off(c)
        truncated = t >= self._max_cycles
        done = terminated | truncated

        # -- observations and infos ------------------------------------------------------------
        self._faults_now(None)
        self._push(frames, None)
        observations = self._obs.copy()
        self._score_infos(block, done, goal, unstable)
        infos = self._infos(block, self._mask)
        if done.any():
            ended = np.flatnonzero(done)
            for c in ended.tolist():
                self.end_reasons[c] = ("physics_unstable" if unstable[c] else "goal" if terminated[c]
                                       else "max_cycles")
            final_info = {key: value.copy() for key, value in infos.items()}
            final_info["state"] = self.state()
            infos["final_obs"] = observations.copy()
            infos["final_info"] = final_info
            for c in ended.tolist():
                self._reset_copy(c, None, None)
            self._faults_changed()
            observations[ended] = self._obs[ended]
            for key, value in self._reset_infos(ended).items():
                infos[key][ended] = value
        infos["_final"] = done
        return (observations, reward, np.repeat(terminated[:, None], 4, axis=1),
                np.repeat(truncated[:, None], 4, axis=1), infos)

    def state(self) -> np.ndarray:
        """``(copies, state_size)``: each copy's ``qpos`` then ``qvel`` (world frame), in
        ``observation_dtype``."""
        self._refresh()
        return self._state.astype(self.observation_dtype)

    # -- physics (in the pool's threads) --------------------------------------------------------
    def _advance(self, copies: list[int]) -> None:
        """Step the physics of ``copies`` and cast their rays (in a thread of the pool: MuJoCo
        releases the GIL): ``SoccerPhysics.step`` after the kick, then ``SoccerPhysics.rays`` up to
        ``mj_multiRay``, into this object's stacked arrays."""
        applied, nstep, cast = self._applied, self._substeps, self._cast
        qpos_out, qvel_out, counts_out = self._qpos, self._qvel, self._warnings
        step, multi_ray = mujoco.mj_step, mujoco.mj_multiRay
        conjugate, multiply = np.conjugate, np.multiply
        for c in copies:
            (model, data, ctrl, qpos, qvel, counts, (conj_heading, eyes), heading, heading_column, ray_xy, fan,
             calls, group, normal, length, n) = self._views[c]
            ctrl[:] = applied[c]
            step(model, data, nstep=nstep)
            if cast:
                if conj_heading is not None:
                    conjugate(conj_heading, out=heading)
                else:
                    rows = data.site_xmat[eyes]
                    heading[:] = rows[:, 0] + 1j * rows[:, 3]
                multiply(heading_column, fan, out=ray_xy)
                if normal:
                    for point, directions, hit_geom, hit_dist, exclude in calls:
                        multi_ray(model, data, point, directions, group, 1, exclude, hit_geom, hit_dist, None, n, length)
                else:  # MuJoCo < 3.5
                    for point, directions, hit_geom, hit_dist, exclude in calls:
                        multi_ray(model, data, point, directions, group, 1, exclude, hit_geom, hit_dist, n, length)
            qpos_out[c] = qpos
            qvel_out[c] = qvel
            counts_out[c] = counts

    # -- pieces ---------------------------------------------------------------------------------
    def _command(self, actions) -> np.ndarray:
        """The actions as ``(copies, 12)`` drive commands in [-1, 1] (``data.ctrl`` order); a clear
        error for a wrong shape, type or value, before anything moves."""
        if type(actions) is not np.ndarray:
            try:
                actions = np.asarray(actions)
            except (TypeError, ValueError, RuntimeError):
                raise TypeError(f"actions must be an array of numbers, got {type(actions).__name__}") from None
        n, kind = self.num_envs, self.action_type
        if kind == "continuous":
            if actions.dtype.kind not in "fiu":
                raise TypeError(f"actions must be real numbers (integers or floats), got dtype {actions.dtype}")
            if actions.shape != (n, 4, 3):
                raise ValueError(f"actions must have shape {(n, 4, 3)} (copies, agents, [forward, left, ccw]), "
                                 f"got {actions.shape}")
            command = actions.astype(np.float64).reshape(n, 12)
            finite = np.isfinite(command).all(axis=1)
            if not finite.all():
                raise ValueError(f"actions of copies {np.flatnonzero(~finite).tolist()} contain NaN or inf")
            return np.clip(command, -1.0, 1.0)
        flat = kind == "discrete_flat"
        what = "choices in [0, 27) (Discrete(27))" if flat else "choices in {0, 1, 2} (MultiDiscrete([3, 3, 3]))"
        if actions.dtype.kind not in "iu":
            raise TypeError(f"actions must be integers, {what}, got dtype {actions.dtype}")
        if flat and actions.shape == (n, 4, 1):
            actions = actions.reshape(n, 4)
        shape = (n, 4) if flat else (n, 4, 3)
        if actions.shape != shape:
            layout = "(copies, agents) or (copies, agents, 1)" if flat else "(copies, agents, branches)"
            raise ValueError(f"actions must have shape {shape} {layout}, got {actions.shape}")
        high = 26 if flat else 2
        if actions.min() < 0 or actions.max() > high:
            bad = ((actions < 0) | (actions > high)).reshape(n, -1).any(axis=1)
            c = int(np.flatnonzero(bad)[0])
            raise ValueError(f"actions must be {what}; copies {np.flatnonzero(bad).tolist()} have others, "
                             f"e.g. copy {c}: {shown(actions[c].tolist())}")
        if flat:
            return _FLAT_LEVELS[actions].reshape(n, 12)
        return _LEVELS.take(actions.reshape(n, 12))

    def _kick(self, forward: np.ndarray) -> None:
        """Kick where a player drives forward with the ball within reach: ``SoccerPhysics._kick``
        (the single env's arithmetic, in its order) for the copies where one does."""
        where = self._qpos.take(self._kick_cols, axis=1)  # ball x, y; players' x, y
        dx, dy = where[:, 0:1] - where[:, 2::2], where[:, 1:2] - where[:, 3::2]
        near = (forward > 0.0) & (dx * dx + dy * dy < self._reach_sq)  # _kick's first tests (NaN: no kick)
        if near.any():
            for c in np.flatnonzero(near.any(axis=1)).tolist():
                self.envs[c].physics._kick(forward[c])

    def _goals(self) -> np.ndarray:
        """(copies,) +1 where blue scored, -1 where purple did (``SoccerPhysics.goal``)."""
        x = self._qpos[:, self._ball_q]
        goal = np.zeros(self.num_envs, dtype=np.int64)
        past = np.abs(x) > self._goal_x
        if past.any():
            inside = past & (np.abs(self._qpos[:, self._ball_q + 1]) < self._goal_y)
            goal[inside] = np.where(x[inside] > 0, 1, -1)
        return goal

    def _blew_up(self) -> np.ndarray:
        """(copies,) whether the step blew up (``BlowUpDetector.__call__`` for every copy)."""
        counts = self._warnings[:, _WARNINGS].sum(axis=1)
        unstable = counts != self._seen  # a divergence warning during the step
        self._seen = counts
        outside = ~(np.abs(self._state) <= self._calm_bound)  # NaN is outside
        if outside.any():  # the copies not surely calm, checked as the single env checks them
            qpos, qvel = self._qpos, self._qvel
            for c in np.flatnonzero(outside.any(axis=1)).tolist():
                v, p, w = qvel[c], qpos[c], qpos[c, self._watched]
                unstable[c] |= not (v.dot(v) <= self._speed_sq and p.dot(p) < np.inf and w.dot(w) <= self._position_sq)
        return unstable

    def _perceive(self, unstable: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(copies, 4, frame)`` this step's frames as the players perceive them (sensor faults,
        ``vector_scale``, blown-up copies' frames made finite), and the rays' true ball sightings
        ``(copies, 4, n_rays)`` when shaping reads them (``SoccerTwosEnv._perceive``)."""
        n = self.num_envs
        rays = self._ray_frames() if self._cast else None
        seen = rays[..., _BALL] > 0 if self._shaping and rays is not None else None
        frames = rays.reshape(n, 4, -1) if self.obs_type == "rays" else self._vector_frames()
        t, envs, clip = self._t, self.envs, self.obs_type == "rays"
        for c in self._sensor_copies:
            readings = frames[c].reshape(-1)
            perceived = envs[c].injector.apply_readings(readings, int(t[c]))
            if perceived is not readings:
                if clip:
                    np.clip(perceived, 0.0, 1.0, out=perceived)  # a ray reads within [0, 1], noisy or not
                frames[c] = perceived.reshape(4, -1)
        if self._scale is not None:  # after the faults: their noise is in metres and m/s
            frames = frames * self._scale
        if unstable.any():
            frames[unstable] = np.nan_to_num(frames[unstable], nan=0.0, posinf=0.0, neginf=0.0)
        return frames, seen

    def _ray_frames(self) -> np.ndarray:
        """(copies, 4, n_rays, 8) float32 ray readings from the threads' hits (``SoccerPhysics.rays``
        after ``mj_multiRay``)."""
        n = self.num_envs
        dist, geomid = self._dist, self._geomid
        far = dist > 1.0  # mj_multiRay's cutoff only culls by bounding sphere: hits past the length miss
        np.putmask(geomid, far, -1)
        np.putmask(dist, far, -1.0)
        index = geomid.reshape(n, -1) + self._row_offsets
        frames = self._ray_rows.take(index, axis=0)  # (copies, 4 * n_rays, 8)
        frames[:, :, VALUES_PER_RAY - 1] = np.abs(dist.reshape(n, -1))  # a hit's fraction; 1 for no hit
        return frames.reshape(n, 4, -1, VALUES_PER_RAY)

    def _vector_frames(self) -> np.ndarray:
        """(copies, 4, 27) float32 ego-centric observations (``SoccerPhysics.vector_observations``
        for every copy, the same operations in the same order)."""
        physics, n = self.envs[0].physics, self.num_envs
        q, v = self._qpos, self._qvel
        pose, vel = q[:, self._player_q], v[:, self._player_v]  # (copies, 4, 3)
        b, bv, others = self._ball_q, self._ball_v, physics._others
        points = np.zeros((n, 4, 6, 2))
        moves = np.empty((n, 4, 5, 2))
        points[:, :, 0, 0] = q[:, b, None]
        points[:, :, 0, 1] = q[:, b + 1, None]
        points[:, :, 1:4] = pose[:, others, :2]
        points -= pose[:, :, None, :2]
        points[:, :, 4:6] += physics._goal_points  # the goals' rows held zeros before the subtraction
        moves[:, :, 0, 0] = v[:, bv, None]
        moves[:, :, 0, 1] = v[:, bv + 1, None]
        moves[:, :, 1:4] = vel[:, others, :2]
        moves[:, :, 4] = vel[:, :, :2]
        c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
        (x_pos, y_pos), (x_vel, y_vel) = physics._pos_cols, physics._vel_cols
        out = np.empty((n, 4, physics._vec_out.shape[1]))
        out[..., x_pos] = c * points[..., 0] + s * points[..., 1]
        out[..., y_pos] = c * points[..., 1] - s * points[..., 0]
        out[..., x_vel] = c * moves[..., 0] + s * moves[..., 1]
        out[..., y_vel] = c * moves[..., 1] - s * moves[..., 0]
        out[..., 22] = vel[..., 2]
        out[..., 23] = physics.attack_sign * pose[..., 0]
        out[..., 24] = physics.attack_sign * pose[..., 1]
        team_yaw = pose[..., 2] + physics._yaw_offset
        out[..., 25] = np.cos(team_yaw)
        out[..., 26] = np.sin(team_yaw)
        return out.astype(np.float32)

    def _goal_rewards(self, c: int, goal: int) -> np.ndarray:
        """Copy ``c``'s players' goal terms when ``goal`` (+1 blue scored, -1 purple)."""
        if not self._team_mode:
            return self._role_goal[goal]
        win = 1.0 - int(self._t[c]) / self.envs[c]._max_cycles  # Unity SoccerTwos: 1 - time penalty
        return np.array([win, win, -1.0, -1.0] if goal > 0 else [-1.0, -1.0, win, win])

    def _kick_off(self, c: int) -> np.ndarray:
        """Kick copy ``c`` off again after a goal (``terminate_on_goal=False``); its perceived frames."""
        env = self.envs[c]
        _, _, advance, striker = env._placement(env.default_reset_options)
        env.physics.reset(env._np_random, env.kickoff_jitter, ball_advance=advance, striker_advance=striker)
        if self._dense:  # the potentials restart at the kickoff
            self._distances[c] = env.physics.distances()
        env._t = int(self._t[c])
        self._read_physics(c)
        return env._perceive()[0]

    def _faults_now(self, rows: np.ndarray | None) -> None:
        """Fault masks and health values of copies ``rows`` (``None``: all) at their step counts."""
        where = slice(None) if rows is None else rows
        self._mask[where] = 0.0
        self._health[where] = 1.0
        chosen = None if rows is None else set(rows.tolist())
        t, envs = self._t, self.envs
        for c in self._drawn_copies:
            if chosen is None or c in chosen:
                self._mask[c], self._health[c] = envs[c].injector.mask_and_health(int(t[c]))

    def _push(self, frames: np.ndarray, rows: np.ndarray | None) -> None:
        """Append ``frames`` to the frame stacks of copies ``rows`` (``None``: all), the oldest
        frame dropped, and write their health values."""
        where = slice(None) if rows is None else rows
        end, size = self._frames_end, self._frame
        obs = self._obs
        if end > size:
            obs[where, :, :end - size] = obs[where, :, size:end]
        obs[where, :, end - size:end] = frames
        if self._fault_obs:
            obs[where, :, end:] = self._health[where].reshape(-1, 4, 3).astype(np.float32)

    def _score_infos(self, block: np.ndarray, over: np.ndarray, goal: np.ndarray, unstable: np.ndarray) -> None:
        """Fill ``block``'s score, goal, winner and ``physics_unstable`` rows (``SoccerTwosEnv._infos``;
        the rows of nothing that happened stay 0)."""
        block[:, _COLUMN["score_own"]:_COLUMN["score_opponent"] + 1] = self._score_rows
        if goal.any():
            block[:, _COLUMN["goal"]] = goal.astype(np.float64)[:, None] * _SIDE
        if over.any():
            scores = self._score.astype(np.float64)
            blue, purple = scores[:, 0], scores[:, 1]
            winner = np.where(over, (blue > purple).astype(np.float64) - (blue < purple), 0.0)  # blue's view
            block[:, _COLUMN["winner"]] = winner[:, None] * _SIDE
        if unstable.any():
            block[:, _COLUMN["physics_unstable"]] = unstable.astype(np.float64)[:, None]

    def _infos(self, block: np.ndarray, mask: np.ndarray) -> dict:
        """The info arrays: ``block``'s rows by key, and the fault masks ``(copies, 4, 3)``."""
        infos = {key: block[:, j] for j, key in enumerate(_INFO_KEYS)}
        infos["fault_mask"] = mask.reshape(-1, 4, 3).copy()
        return infos

    def _reset_infos(self, rows: np.ndarray) -> dict:
        """The info arrays at reset of copies ``rows`` (every number 0; the fault masks)."""
        self._faults_now(rows)
        return self._infos(np.zeros((len(rows), len(_INFO_KEYS), 4)), self._mask[rows])

    def _check_options(self, options) -> list:
        """``options`` (``None``, a dict, or one dict or ``None`` per copy) as one per copy, each
        checked as the single env checks it, before any copy resets."""
        n = self.num_envs
        if options is None or isinstance(options, dict):
            chosen = [options] * n
        elif isinstance(options, (list, tuple)) and len(options) == n:
            chosen = list(options)
        else:
            raise TypeError(f"reset options must be None, a dict (for every copy) or a list of {n} dicts or None "
                            f"(one per copy), got {shown(options)}")
        with warnings.catch_warnings():  # unknown keys are warned about once, by the copies' resets
            warnings.simplefilter("ignore")
            for c, option in enumerate(chosen):
                SoccerTwosEnv._placement(self.envs[c].default_reset_options if option is None else option)
        return chosen

    def _reset_copy(self, c: int, seed: int | None, options: dict | None) -> None:
        """Start copy ``c``'s next game: its own ``reset(seed=seed, options=options)``."""
        env = self.envs[c]
        observations, _ = env.reset(seed=seed, options=options)
        self._obs[c] = [observations[p] for p in PLAYERS]
        self._read_physics(c)
        if self._dense:
            self._distances[c] = env._distances
        self._t[c] = 0
        self._score[c] = 0
        self._score_rows[c] = 0.0
        self._applied[c] = 0.0
        self.end_reasons[c] = None

    def _read_physics(self, c: int) -> None:
        """Take copy ``c``'s state from its ``MjData`` (after a reset of it)."""
        _, _, _, qpos, qvel, counts = self._views[c][:6]
        self._qpos[c], self._qvel[c], self._warnings[c] = qpos, qvel, counts
        self._seen[c] = self.envs[c].physics.blew_up._seen

    def _refresh(self) -> None:
        """Re-read what callers may have changed on the copies handed out by ``env_at``: their
        ``MjData`` state (read by the kick test before the next step), ``max_cycles`` and
        ``terminate_on_goal``."""
        if not self._touched:
            return
        for c in self._touched:
            _, _, _, qpos, qvel = self._views[c][:5]
            self._qpos[c], self._qvel[c] = qpos, qvel
        self._touched.clear()
        self._attributes_changed()

    def _sync(self, c: int) -> None:
        env = self.envs[c]
        if not self._started:
            return
        self._touched.add(c)
        env._t = int(self._t[c])
        env.agents = env.possible_agents[:]
        env.end_reason = None
        env.score = {"blue": int(self._score[c, 0]), "purple": int(self._score[c, 1])}
        size, end = self._frame, self._frames_end
        env._frames.clear()
        env._frames.extend(self._obs[c, :, k:k + size].astype(np.float32) for k in range(0, end, size))
        env._distances = self._distances[c].copy() if self._dense else None
        env.physics.blew_up._seen = int(self._seen[c])
        if c not in self._control_copies:  # its injector did not see the last controls
            env.injector._last_ctrl[:] = self._applied[c]
