"""Soccer-twos physics, ray perception and rules on one MjModel. No PettingZoo here.

Everything per player is an array over the four players in :data:`~.arena.PLAYERS` order, so a
decision step is a handful of NumPy operations, four ``mj_multiRay`` calls and one ``mj_step``
call of ``substeps`` physics steps.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from pz_faultyrobots.soccer.arena import KICKOFF, PLAYERS, TEAMS, ArenaSpec, arena_xml

#: Ray tags, team-relative: what a ray hit, from the observing player's side.
RAY_TAGS = ("ball", "own_goal", "opponent_goal", "wall", "teammate", "opponent")
VALUES_PER_RAY = len(RAY_TAGS) + 2  # one-hot tag, no-hit flag, distance / length
#: Ray directions relative to the heading, in degrees (+ is to the left): 11 over the front
#: 120 degrees from left to right (the centre ray, index 5, looks straight ahead), 3 over the
#: rear 90 degrees from rear-left to rear-right (as Unity's SoccerTwos' two ray sensors).
RAY_ANGLES_DEG = tuple(np.linspace(60.0, -60.0, 11)) + (135.0, 180.0, 225.0)
CENTRE_RAY = 5
VECTOR_SIZE = 27

#: Per-role rewards of report 002: (goal scored by own team, goal conceded, per step).
ROLE_REWARDS = {"striker": (1.0, -0.1, -0.001), "goalie": (0.1, -1.0, 0.001)}
SHAPING_REWARD = 0.0002  # report 002's ball_seen / face_ball: + when seen, - when not


class SoccerPhysics:
    """The simulated match: positions, drives, kicks, rays, goals."""

    def __init__(
        self,
        spec: ArenaSpec = ArenaSpec(),
        substeps: int = 5,
        ray_length: float = 20.0,
        kick_speed: float = 6.0,
    ):
        self.spec = spec
        self.model = mujoco.MjModel.from_xml_string(arena_xml(spec))
        self.data = mujoco.MjData(self.model)
        self.substeps = int(substeps)
        self.dt = self.model.opt.timestep * self.substeps
        self.ray_length = float(ray_length)
        self.kick_speed = float(kick_speed)
        model = self.model

        def ident(kind, name):
            return mujoco.mj_name2id(model, kind, name)

        self.player_body = np.array([ident(mujoco.mjtObj.mjOBJ_BODY, p) for p in PLAYERS])
        self.player_qpos = np.array(
            [[model.jnt_qposadr[ident(mujoco.mjtObj.mjOBJ_JOINT, f"{p}_{j}")] for j in ("x", "y", "yaw")] for p in PLAYERS]
        )
        self.player_qvel = np.array(
            [[model.jnt_dofadr[ident(mujoco.mjtObj.mjOBJ_JOINT, f"{p}_{j}")] for j in ("x", "y", "yaw")] for p in PLAYERS]
        )
        ball_joint = ident(mujoco.mjtObj.mjOBJ_JOINT, "ball")
        self.ball_qpos = int(model.jnt_qposadr[ball_joint])
        self.ball_qvel = int(model.jnt_dofadr[ball_joint])
        self.team = np.array([0, 0, 1, 1])  # PLAYERS order: blue, blue, purple, purple
        self.teammate = np.array([1, 0, 3, 2])
        self.opponents = np.array([[2, 3], [2, 3], [0, 1], [0, 1]])  # striker first
        # Team-relative frame: blue attacks +x, purple attacks -x (a half-turn of the pitch).
        self.attack_sign = np.where(self.team == 0, 1.0, -1.0)

        # Geom -> tag index, per observing team (-1: rays never report it).
        tags = np.full((2, model.ngeom), -1, dtype=np.intp)
        for g in range(model.ngeom):
            name = model.geom(g).name
            for t, team in enumerate(TEAMS):
                if name == "ball":
                    tags[t, g] = RAY_TAGS.index("ball")
                elif name.startswith("wall_"):
                    tags[t, g] = RAY_TAGS.index("wall")
                elif name.startswith("goal_"):
                    tags[t, g] = RAY_TAGS.index("own_goal" if name.startswith(f"goal_{team}") else "opponent_goal")
                elif name.endswith("_body"):
                    tags[t, g] = RAY_TAGS.index("teammate" if name.startswith(team) else "opponent")
        self._tags = tags
        self._ray_angles = np.deg2rad(np.array(RAY_ANGLES_DEG))
        self.n_rays = len(self._ray_angles)
        self._geomgroup = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # rays see group 0 only
        self._geomid = np.zeros(self.n_rays, dtype=np.int32)
        self._dist = np.zeros(self.n_rays)
        self._ray_vec = np.zeros((self.n_rays, 3))
        self._ray_origin = np.zeros(3)
        self._contact_reach = spec.player_radius + spec.ball_radius + 0.1
        self._kick_cone = math.cos(math.radians(60.0))
        self._kickoff = np.array([KICKOFF[p] for p in PLAYERS])

    # -- reading the state -----------------------------------------------------------------
    def players(self) -> np.ndarray:
        """(4, 3): x, y, yaw of every player."""
        return self.data.qpos[self.player_qpos]

    def player_velocities(self) -> np.ndarray:
        """(4, 3): world-frame vx, vy and yaw rate of every player."""
        return self.data.qvel[self.player_qvel]

    def ball(self) -> np.ndarray:
        """(4,): ball x, y, vx, vy."""
        q, v = self.data.qpos, self.data.qvel
        b, bv = self.ball_qpos, self.ball_qvel
        return np.array([q[b], q[b + 1], v[bv], v[bv + 1]])

    def state(self) -> np.ndarray:
        """Positions and velocities of everything (qpos then qvel), world frame."""
        return np.concatenate((self.data.qpos, self.data.qvel))

    # -- reset -------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, jitter: float, ball=None, players=None) -> None:
        """Kickoff positions plus uniform jitter; ``ball``/``players`` place bodies exactly.

        Jitter (scaled by ``jitter``): ball ±2.5 m in x and y, players ±1 m in x, ±2.5 m in y,
        ±10 degrees of heading. Draws that overlap bodies are redrawn.
        """
        model, data = self.model, self.data
        mujoco.mj_resetDataKeyframe(model, data, 0)
        players = players or {}
        for _attempt in range(100):
            ball_xy = rng.uniform(-2.5, 2.5, 2) * jitter
            spread = np.array([1.0, 2.5, math.radians(10.0)]) * jitter
            pose = self._kickoff + rng.uniform(-1.0, 1.0, (4, 3)) * spread
            if ball is not None:
                ball_xy = np.asarray(ball[:2], dtype=np.float64)
            for i, name in enumerate(PLAYERS):
                if name in players:
                    pose[i] = np.asarray(players[name][:3], dtype=np.float64)
            if not self._overlapping(ball_xy, pose[:, :2]) or (ball is not None and len(players) == 4):
                break
        q = data.qpos
        q[self.ball_qpos:self.ball_qpos + 2] = ball_xy
        q[self.player_qpos] = pose
        if ball is not None and len(ball) >= 4:
            data.qvel[self.ball_qvel:self.ball_qvel + 2] = ball[2:4]
        for i, name in enumerate(PLAYERS):
            if name in players and len(players[name]) >= 6:
                data.qvel[self.player_qvel[i]] = players[name][3:6]
        mujoco.mj_forward(model, data)

    def _overlapping(self, ball_xy: np.ndarray, players_xy: np.ndarray) -> bool:
        s = self.spec
        if (np.linalg.norm(players_xy - ball_xy, axis=1) < s.player_radius + s.ball_radius + 0.05).any():
            return True
        gaps = np.linalg.norm(players_xy[:, None] - players_xy[None], axis=2)[np.triu_indices(4, 1)]
        return bool((gaps < 2 * s.player_radius + 0.05).any())

    # -- dynamics ----------------------------------------------------------------------------
    def step(self, applied: np.ndarray) -> int:
        """Kick, then drive with ``applied`` (12 controls in [-1, 1]) for ``substeps`` steps.

        Returns +1 if blue scored during the step, -1 if purple did, 0 otherwise.
        """
        if self.kick_speed > 0:
            self._kick(applied[0::3])
        self.data.ctrl[:] = applied
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        return self.goal()

    def _kick(self, forward: np.ndarray) -> None:
        """A player driving forward into the ball kicks it (Unity SoccerTwos' kick on contact)."""
        pushing = forward > 0
        if not pushing.any():
            return
        q, v = self.data.qpos, self.data.qvel
        b, bv = self.ball_qpos, self.ball_qvel
        pose = q[self.player_qpos]
        offset = np.array([q[b], q[b + 1]]) - pose[:, :2]
        distance = np.sqrt((offset**2).sum(axis=1))
        heading = np.stack((np.cos(pose[:, 2]), np.sin(pose[:, 2])), axis=1)
        direction = offset / np.maximum(distance, 1e-9)[:, None]
        kicking = pushing & (distance < self._contact_reach) & ((direction * heading).sum(axis=1) > self._kick_cone)
        kicked = False
        for i in np.flatnonzero(kicking):
            along = v[bv] * direction[i, 0] + v[bv + 1] * direction[i, 1]
            boost = self.kick_speed * forward[i] - along
            if boost > 0:
                v[bv] += boost * direction[i, 0]
                v[bv + 1] += boost * direction[i, 1]
                kicked = True
        if kicked:
            # Start it rolling (not sliding, which would turn 2/7 of the speed into spin): world
            # angular velocity (-vy, vx, 0) / r, given to the free joint in the ball's own frame.
            spin = np.array([-v[bv + 1], v[bv], 0.0]) / self.spec.ball_radius
            inverse = np.empty(4)
            mujoco.mju_negQuat(inverse, q[b + 3:b + 7])
            local = np.empty(3)
            mujoco.mju_rotVecQuat(local, spin, inverse)
            v[bv + 3:bv + 6] = local

    def goal(self) -> int:
        """+1 when the ball is wholly past the +x goal line inside the mouth, -1 at -x, else 0."""
        q = self.data.qpos
        x, y = q[self.ball_qpos], q[self.ball_qpos + 1]
        s = self.spec
        if abs(y) < s.goal_half_width:
            if x > s.half_length + s.ball_radius:
                return 1
            if x < -s.half_length - s.ball_radius:
                return -1
        return 0

    # -- perception --------------------------------------------------------------------------
    def rays(self) -> np.ndarray:
        """(4, n_rays, 8) float32: per ray a team-relative one-hot tag, a no-hit flag, dist/length."""
        model, data = self.model, self.data
        pose = data.qpos[self.player_qpos]
        angles = pose[:, 2:3] + self._ray_angles  # (4, n_rays)
        cos, sin = np.cos(angles), np.sin(angles)
        geomid = np.empty((4, self.n_rays), dtype=np.intp)
        dist = np.empty((4, self.n_rays))
        vec, origin = self._ray_vec, self._ray_origin
        origin[2] = self.spec.ball_radius  # rays run at the height of the ball's centre
        for i in range(4):
            origin[0], origin[1] = pose[i, 0], pose[i, 1]
            vec[:, 0], vec[:, 1] = cos[i], sin[i]
            mujoco.mj_multiRay(
                model, data, origin, vec.reshape(-1), self._geomgroup, 1, int(self.player_body[i]),
                self._geomid, self._dist, None, self.n_rays, self.ray_length,
            )
            geomid[i] = self._geomid
            dist[i] = self._dist
        tag = self._tags[self.team[:, None], np.maximum(geomid, 0)]
        hit = (geomid >= 0) & (tag >= 0) & (dist >= 0) & (dist <= self.ray_length)
        frames = np.zeros((4, self.n_rays, VALUES_PER_RAY), dtype=np.float32)
        rows, cols = np.nonzero(hit)
        frames[rows, cols, tag[rows, cols]] = 1.0
        frames[..., len(RAY_TAGS)] = ~hit
        frames[..., len(RAY_TAGS) + 1] = np.where(hit, dist / self.ray_length, 1.0)
        return frames

    def vector_observations(self) -> np.ndarray:
        """(4, 27) float32 ego-centric, team-relative observations (see the env docs)."""
        pose = self.players()
        vel = self.player_velocities()
        ball = self.ball()
        yaw = pose[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)

        def local(vectors):  # (4, k, 2) world vectors -> each player's frame
            x, y = vectors[..., 0], vectors[..., 1]
            return np.stack((c[:, None] * x + s[:, None] * y, -s[:, None] * x + c[:, None] * y), axis=-1)

        me = pose[:, None, :2]
        goals_x = self.spec.half_length * np.stack((-self.attack_sign, self.attack_sign), axis=1)  # own, opponent
        goal_points = np.stack((goals_x, np.zeros_like(goals_x)), axis=-1)
        others = np.concatenate((self.teammate[:, None], self.opponents), axis=1)  # (4, 3)
        positions = np.concatenate((ball[None, None, :2].repeat(4, 0), pose[others, :2], goal_points), axis=1)
        velocities = np.concatenate((ball[None, None, 2:].repeat(4, 0), vel[others, :2]), axis=1)
        rel_pos = local(positions - me)  # ball, teammate, 2 opponents, own goal, opponent goal
        rel_vel = local(velocities)  # ball, teammate, 2 opponents
        own_vel = local(vel[:, None, :2])[:, 0]
        sign = self.attack_sign
        field = np.stack((sign * pose[:, 0], sign * pose[:, 1]), axis=1)
        team_yaw = yaw + np.where(sign > 0, 0.0, math.pi)
        out = np.concatenate(
            (
                rel_pos[:, 0], rel_vel[:, 0], rel_pos[:, 1], rel_vel[:, 1],
                rel_pos[:, 2], rel_vel[:, 2], rel_pos[:, 3], rel_vel[:, 3],
                rel_pos[:, 4], rel_pos[:, 5], own_vel, vel[:, 2:3], field,
                np.cos(team_yaw)[:, None], np.sin(team_yaw)[:, None],
            ),
            axis=1,
        )
        return out.astype(np.float32)
