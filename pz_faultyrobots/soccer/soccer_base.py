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
from pz_faultyrobots.stability import BlowUpDetector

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
#: Default weights (reward per metre) of the potential-based dense terms (Ng et al. 1999):
#: ``ball_to_goal`` pays the decrease of the ball's distance to the opponent goal's centre,
#: ``approach_ball`` the decrease of the player's distance to the ball, ``behind_ball`` the decrease
#: of the player's distance to the point behind the ball on its line to the opponent goal,
#: ``guard_goal`` the decrease of the player's distance to its own goal's guard point.
DENSE_SHAPING = {"ball_to_goal": 0.01, "approach_ball": 0.01, "behind_ball": 0.01, "guard_goal": 0.01}
#: how far behind the ball's centre the ``behind_ball`` point lies, beyond player and ball touching
BEHIND_GAP = 0.3
#: the guard point of a goalkeeper (the scripted one's, and the ``guard_goal`` term's): this many
#: metres in front of its own goal line, across at this fraction of the ball's y, kept inside the
#: goal mouth (by a player's radius)
GUARD_DEPTH = 1.2
GUARD_TRACK = 0.8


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
        self._signs = self.attack_sign.tolist()

        # Geom -> tag index, per observing team; column 0 stands for "no geom" (id -1).
        tags = np.full((2, model.ngeom + 1), len(RAY_TAGS), dtype=np.intp)
        for g in range(model.ngeom):
            name = model.geom(g).name
            for t, team in enumerate(TEAMS):
                if name == "ball":
                    tags[t, g + 1] = RAY_TAGS.index("ball")
                elif name.startswith("wall_"):
                    tags[t, g + 1] = RAY_TAGS.index("wall")
                elif name.startswith("goal_"):
                    tags[t, g + 1] = RAY_TAGS.index("own_goal" if name.startswith(f"goal_{team}") else "opponent_goal")
                elif name.endswith("_body"):
                    tags[t, g + 1] = RAY_TAGS.index("teammate" if name.startswith(team) else "opponent")
        self._tags_by_player = tags[self.team]  # (4, ngeom + 1)
        self._ray_angles = np.deg2rad(np.array(RAY_ANGLES_DEG))
        self.n_rays = len(self._ray_angles)
        self._geomgroup = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # rays see group 0 only
        # Preallocated, C-contiguous buffers: each player's rows are passed to mj_multiRay as views.
        self._geomid = np.zeros((4, self.n_rays), dtype=np.int32)
        self._dist = np.zeros((4, self.n_rays))
        self._ray_vec = np.zeros((4, self.n_rays, 3))
        # The rays' (x, y) as complex numbers over the same memory: turning every player's fan is
        # one complex product. Directions are ray_length long, so mj_multiRay reports distances
        # as fractions of the length (0..1) and a miss as -1.
        self._ray_xy = np.ndarray(
            (4, self.n_rays), dtype=np.complex128, buffer=self._ray_vec, strides=(self.n_rays * 24, 24)
        )
        self._ray_fan = self.ray_length * np.exp(1j * self._ray_angles)  # relative to the heading
        self._heading = np.zeros(4, dtype=np.complex128)
        # Rays start at each player's "eye" site, at the height of the ball's centre, and are cast
        # in the kinematics MuJoCo computed for the last substep, as every other geom is: origin
        # and heading (cos - i sin: the site frame's first row) are views of the site's pose.
        eyes = np.array([ident(mujoco.mjtObj.mjOBJ_SITE, f"{p}_eye") for p in PLAYERS])
        site_xmat = self.data.site_xmat
        spacing = int(eyes[1] - eyes[0])
        if spacing > 0 and (np.diff(eyes) == spacing).all():
            self._eye_conj_heading = np.ndarray(
                (4,), dtype=np.complex128, buffer=site_xmat, offset=int(eyes[0]) * 72, strides=(spacing * 72,)
            )
        else:  # not evenly spaced: gather the rows each step
            self._eye_conj_heading = None
        self._eyes = eyes
        self._exclude = [int(b) for b in self.player_body]
        # Per player: (origin, directions, geom ids out, distances out), views made once.
        self._ray_calls = [
            (self.data.site_xpos[eyes[i]], self._ray_vec[i].reshape(-1), self._geomid[i], self._dist[i], self._exclude[i])
            for i in range(4)
        ]
        self._player_qpos_list = [tuple(int(i) for i in row) for row in self.player_qpos]
        # MuJoCo 3.5 added mj_multiRay's `normal` output (before the ray count); older versions
        # take the same call without it.
        self._multiray_normal = _multiray_takes_normal(self.model, self.data)
        # Ray rows by (player, geom): the team-relative one-hot tag, or the no-hit flag for
        # "no geom" (id -1); the distance column is filled in per step.
        codes = np.eye(len(RAY_TAGS) + 1, VALUES_PER_RAY, dtype=np.float32)
        self._ray_rows = codes[self._tags_by_player.ravel()]  # (4 * (ngeom + 1), 8)
        self._row_offsets = np.repeat(np.arange(4) * (model.ngeom + 1) + 1, self.n_rays)
        self._row_index = np.zeros(4 * self.n_rays, dtype=np.intp)
        self._far = np.zeros((4, self.n_rays), dtype=bool)
        self._contact_reach = spec.player_radius + spec.ball_radius + 0.1
        self._kick_cone = math.cos(math.radians(60.0))
        self._kickoff = np.array([KICKOFF[p] for p in PLAYERS])
        # Vector observations: ball, teammate, opponents' striker and goalie, own and opponent
        # goal centres (positions); ball, teammate, opponents, self (velocities).
        self._others = np.concatenate((self.teammate[:, None], self.opponents), axis=1)  # (4, 3)
        own_goal_x = -self.attack_sign * spec.half_length
        self._goal_points = np.stack(
            (np.stack((own_goal_x, np.zeros(4)), axis=1), np.stack((-own_goal_x, np.zeros(4)), axis=1)), axis=1
        )  # (4, 2, 2)
        self._vec_points = np.zeros((4, 6, 2))
        self._vec_moves = np.zeros((4, 5, 2))
        self._vec_out = np.zeros((4, VECTOR_SIZE))
        self._pos_cols = (np.array([0, 4, 8, 12, 16, 18]), np.array([1, 5, 9, 13, 17, 19]))
        self._vel_cols = (np.array([2, 6, 10, 14, 20]), np.array([3, 7, 11, 15, 21]))
        # Blow-ups: MuJoCo's divergence warnings, a non-finite or implausibly fast state, or a body
        # (ball or player, x and y) ten pitch lengths away, where no wall would have let it go.
        planar = np.concatenate(([self.ball_qpos, self.ball_qpos + 1], self.player_qpos[:, :2].ravel()))
        self.blew_up = BlowUpDetector(self.model, self.data, positions=planar,
                                      max_position=20.0 * max(spec.half_length, spec.half_width))
        self._yaw_offset = np.where(self.attack_sign > 0, 0.0, math.pi)

    # -- reading the state -----------------------------------------------------------------
    def players(self) -> np.ndarray:
        """(4, 3): x, y, yaw of every player."""
        return self.data.qpos[self.player_qpos]

    def ball(self) -> np.ndarray:
        """(4,): ball x, y, vx, vy."""
        q, v = self.data.qpos, self.data.qvel
        b, bv = self.ball_qpos, self.ball_qvel
        return np.array([q[b], q[b + 1], v[bv], v[bv + 1]])

    def distances(self) -> np.ndarray:
        """(4, 4): per row, for each player, its distance to the ball; the ball's distance to that
        player's opponent goal centre; the player's distance to the point behind the ball on that
        line, ``player_radius + ball_radius + BEHIND_GAP`` from the ball's centre (where a striker
        stands to push the ball at the goal); and its distance to its own goal's guard point
        (:data:`GUARD_DEPTH`, :data:`GUARD_TRACK`; where a goalkeeper stands). Metres, in the
        plane; plain floats per player (four players: cheaper than array arithmetic)."""
        q = self.data.qpos
        b = self.ball_qpos
        bx, by = float(q[b]), float(q[b + 1])
        s = self.spec
        hl = s.half_length
        reach = s.player_radius + s.ball_radius + BEHIND_GAP
        limit = s.goal_half_width - s.player_radius
        guard_y = min(max(GUARD_TRACK * by, -limit), limit)
        hypot = math.hypot
        to_ball, to_goal, to_behind, to_guard = [], [], [], []
        for (x, y, _), sign in zip(q[self.player_qpos].tolist(), self._signs):
            gx = sign * hl - bx  # ball -> the player's opponent goal
            goal = hypot(gx, by)
            back = reach / max(goal, 1e-9)
            to_ball.append(hypot(x - bx, y - by))
            to_goal.append(goal)
            to_behind.append(hypot(x - (bx - gx * back), y - (by + by * back)))
            to_guard.append(hypot(x - sign * (GUARD_DEPTH - hl), y - guard_y))
        return np.array((to_ball, to_goal, to_behind, to_guard))

    def state(self) -> np.ndarray:
        """Positions and velocities of everything (qpos then qvel), world frame."""
        return np.concatenate((self.data.qpos, self.data.qvel))

    # -- reset -------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, jitter: float, ball=None, players=None, ball_advance: float = 0.0,
              striker_advance: float = 0.0) -> None:
        """Kickoff positions plus uniform jitter; ``ball``/``players`` place bodies exactly.

        Jitter (scaled by ``jitter``): ball ±2.5 m in x and y, players ±1 m in x, ±2.5 m in y,
        ±10 degrees of heading. ``ball_advance`` moves the jittered ball that many metres along
        +x (towards purple's goal; negative: towards blue's), kept 1 m inside the goal lines;
        ``striker_advance`` moves blue's jittered striker the same way. Draws that overlap bodies
        are redrawn.
        """
        model, data = self.model, self.data
        mujoco.mj_resetDataKeyframe(model, data, 0)
        players = players or {}
        for _attempt in range(100):
            ball_xy = rng.uniform(-2.5, 2.5, 2) * jitter
            if ball_advance:
                limit = self.spec.half_length - 1.0
                ball_xy[0] = min(max(ball_xy[0] + ball_advance, -limit), limit)
            spread = np.array([1.0, 2.5, math.radians(10.0)]) * jitter
            pose = self._kickoff + rng.uniform(-1.0, 1.0, (4, 3)) * spread
            if striker_advance:
                limit = self.spec.half_length - 1.0
                pose[0, 0] = min(max(pose[0, 0] + striker_advance, -limit), limit)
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
        self.blew_up.reset()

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
        forward = forward.tolist()
        if max(forward) <= 0.0:
            return
        q = self.data.qpos.tolist()  # plain floats: 4 players are cheaper in Python than NumPy
        b = self.ball_qpos
        bx, by = q[b], q[b + 1]
        reach_sq = self._contact_reach**2
        v = self.data.qvel
        bv = self.ball_qvel
        kicked = False
        for i, (ix, iy, iyaw) in enumerate(self._player_qpos_list):
            push = forward[i]
            if push <= 0.0:
                continue
            dx, dy = bx - q[ix], by - q[iy]
            distance_sq = dx * dx + dy * dy
            if distance_sq >= reach_sq or distance_sq < 1e-18:
                continue
            distance = math.sqrt(distance_sq)
            ux, uy = dx / distance, dy / distance
            if ux * math.cos(q[iyaw]) + uy * math.sin(q[iyaw]) <= self._kick_cone:
                continue  # touching the ball, but not with its front
            boost = self.kick_speed * push - (v[bv] * ux + v[bv + 1] * uy)
            if boost > 0.0:
                v[bv] += boost * ux
                v[bv + 1] += boost * uy
                kicked = True
        if kicked:
            # Start it rolling (not sliding, which would turn 2/7 of the speed into spin): world
            # angular velocity (-vy, vx, 0) / r, given to the free joint in the ball's own frame.
            spin = np.array([-v[bv + 1], v[bv], 0.0]) / self.spec.ball_radius
            inverse = np.empty(4)
            mujoco.mju_negQuat(inverse, self.data.qpos[b + 3:b + 7])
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
        heading = self._heading
        if self._eye_conj_heading is not None:
            np.conjugate(self._eye_conj_heading, out=heading)
        else:
            rows = data.site_xmat[self._eyes]
            heading[:] = rows[:, 0] + 1j * rows[:, 3]
        np.multiply(heading[:, None], self._ray_fan, out=self._ray_xy)
        group, n, length = self._geomgroup, self.n_rays, self.ray_length
        if self._multiray_normal:
            for point, directions, hit_geom, hit_dist, exclude in self._ray_calls:
                mujoco.mj_multiRay(model, data, point, directions, group, 1, exclude, hit_geom, hit_dist, None, n, length)
        else:  # MuJoCo < 3.5
            for point, directions, hit_geom, hit_dist, exclude in self._ray_calls:
                mujoco.mj_multiRay(model, data, point, directions, group, 1, exclude, hit_geom, hit_dist, n, length)
        dist, geomid = self._dist, self._geomid
        # mj_multiRay's cutoff only culls by bounding sphere: hits past the length are no hits
        # (there are some at almost every step: the far walls).
        far = np.greater(dist, 1.0, out=self._far)
        np.putmask(geomid, far, -1)
        np.putmask(dist, far, -1.0)
        index = np.add(geomid.ravel(), self._row_offsets, out=self._row_index)
        frames = self._ray_rows.take(index, axis=0)  # (4 * n_rays, 8)
        np.abs(dist.ravel(), out=frames[:, VALUES_PER_RAY - 1])  # a hit's fraction; 1 for no hit
        return frames.reshape(4, n, VALUES_PER_RAY)

    def vector_observations(self) -> np.ndarray:
        """(4, 27) float32 ego-centric, team-relative observations (see the env docs)."""
        q, v = self.data.qpos, self.data.qvel
        pose, vel = q[self.player_qpos], v[self.player_qvel]
        b, bv = self.ball_qpos, self.ball_qvel
        points, moves = self._vec_points, self._vec_moves
        points[:, 0] = (q[b], q[b + 1])
        points[:, 1:4] = pose[self._others, :2]
        points -= pose[:, None, :2]
        points[:, 4:6] += self._goal_points  # the goals' rows held zeros before the subtraction
        moves[:, 0] = (v[bv], v[bv + 1])
        moves[:, 1:4] = vel[self._others, :2]
        moves[:, 4] = vel[:, :2]
        c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
        out = self._vec_out
        out[:, self._pos_cols[0]] = c * points[..., 0] + s * points[..., 1]
        out[:, self._pos_cols[1]] = c * points[..., 1] - s * points[..., 0]
        out[:, self._vel_cols[0]] = c * moves[..., 0] + s * moves[..., 1]
        out[:, self._vel_cols[1]] = c * moves[..., 1] - s * moves[..., 0]
        out[:, 22] = vel[:, 2]
        out[:, 23] = self.attack_sign * pose[:, 0]
        out[:, 24] = self.attack_sign * pose[:, 1]
        team_yaw = pose[:, 2] + self._yaw_offset
        out[:, 25] = np.cos(team_yaw)
        out[:, 26] = np.sin(team_yaw)
        points[:, 4:6] = 0.0
        return out.astype(np.float32)


def _multiray_takes_normal(model, data) -> bool:
    """Whether this MuJoCo's ``mj_multiRay`` has the ``normal`` argument (3.5 and later)."""
    geomid, dist = np.zeros(1, dtype=np.int32), np.zeros(1)
    point, direction = np.zeros(3), np.array([1.0, 0.0, 0.0])
    try:
        mujoco.mj_multiRay(model, data, point, direction, None, 1, -1, geomid, dist, None, 1, 1.0)
    except TypeError:
        return False
    return True
