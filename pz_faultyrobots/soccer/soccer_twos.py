# noqa: D212, D415
"""
# Soccer Twos

| Creation             | `pz_faultyrobots.make("soccer_twos-v0")`                                  |
|----------------------|----------------------------------------------------------------------------|
| Also                 | `pettingzoo.make("parallel", "faultyrobots/soccer_twos-v0")`, `soccer_twos_v0.parallel_env()` / `.env()` |
| Actions              | Discrete (`MultiDiscrete([3, 3, 3])`, or `Discrete(27)`) or continuous (`Box(-1, 1, (3,))`) |
| Parallel API         | Yes (AEC through `soccer_twos_v0.env()`)                                   |
| Agents               | `blue_striker`, `blue_goalie`, `purple_striker`, `purple_goalie`           |
| Observation Shape    | `rays`: (336,) = 3 frames × 14 rays × 8; `vector`: (81,) = 3 frames × 27   |
| Observation Values   | `rays`: [0, 1] float32; `vector`: (-inf, inf) float32                      |
| State Shape          | (37,): every joint position and velocity                                   |

A fast 2v2 soccer game on MuJoCo in the spirit of Unity ML-Agents' **SoccerTwos** (and report
002, which trained PPO, A2C, MADDPG and MAAC on it): each team has a striker and a goalie; the
ball is a free sphere; players are round bodies that slide and turn in the plane, driven in
their own frame. The arena (a 32 m × 16 m pitch with walls and an 8 m goal mouth at each end) is
an MJCF generated in code (`pz_faultyrobots.soccer.arena`); one decision is 0.1 s of simulated
time (5 physics steps of 0.02 s, as Unity's 50 Hz physics with a decision period of 5). Blue
defends the goal at −x, purple the one at +x; observations are **team-relative**, so one policy
can play either side (the pitch seen by purple is blue's turned by half a turn).

### Actions

`action_type="discrete"` (default): three branches of three choices, as Unity:
`[forward/back, left/right, rotate]` with `0` = none, `1` = forward / left / counter-clockwise,
`2` = back / right / clockwise. `action_type="discrete_flat"`: the same 27 combinations as one
`Discrete(27)` choice `9·a₀ + 3·a₁ + a₂` (for libraries whose discrete path expects one
categorical action, e.g. BenchMARL). `action_type="continuous"`: `[forward, left, ccw]` in [-1, 1]
(finite values outside are clipped). Full forward drives 3 m/s, full sideways 2 m/s, full turn
3 rad/s (top speeds, reached with a 0.25 s time constant).

**Kicking** follows from contact; in addition, as in Unity's SoccerTwos, a player that drives
forward while touching the ball with its front (within 60° of its heading) kicks it: the ball's
speed away from the player is raised to at least `kick_speed × forward` (default 6 m/s;
`kick_speed=0` turns kicks off).

### Observations

`obs_type="rays"` (default), Unity-style ray perception, cast once per decision with one
`mj_multiRay` per player from its "eye" site at the height of the ball's centre, in the scene of
the decision's last physics substep (MuJoCo's kinematics of that substep, for the observer as for
everything it sees): 11 rays over the front 120° (from
left, +60°, to right, −60°; index 5 looks straight ahead) and 3 over the rear 90° (rear-left,
back, rear-right), each `ray_length` = 20 m long. Per ray 8 values:

| Index | Meaning |
|-------|---------|
| 0–5   | one-hot of what the ray hit: ball, own goal, opponent goal, wall, teammate, opponent |
| 6     | 1 if the ray hit nothing within its length |
| 7     | distance to the hit / `ray_length` (1 when nothing was hit) |

A frame is 14 × 8 = 112 values (rays in the order above); the observation stacks the last
`frame_stack` frames, oldest first (at reset every slot holds the first frame).

`obs_type="vector"`: per frame 27 ego-centric values (metres, m/s, in the player's frame: x
forward, y left): ball position and velocity (0–3), teammate position and velocity (4–7), the
opponents' striker (8–11) and goalie (12–15), own goal centre (16, 17), opponent goal centre (18,
19), own velocity (20, 21), own yaw rate (22), own position on the pitch in the team's frame
(23, 24: x towards the opponent goal), cos and sin of the heading in that frame (25, 26).

`env.agent_groups` is `{"blue": [...], "purple": [...]}`, the teams.

With `fault_observation=True` each observation ends with 3 health values (forward, lateral,
rotate drive: 1 healthy, 0 faulty, `magnitude` for `weak`). `state()` is `qpos` then `qvel` of
the whole scene (ball free joint, then each player's x, y, yaw) in the world frame.

### Rewards

`reward_mode="roles"` (report 002):

| event | striker | goalie |
|-------|---------|--------|
| own team scores | +1 | +0.1 |
| own team concedes | −0.1 | −1 |
| every step | −0.001 | +0.001 |

`reward_mode="team"` (Unity SoccerTwos): the scoring team's players get `1 − t / max_cycles`
(`t` the steps taken), the conceding team's −1; nothing per step.

Optional shaping, any of `shaping=("ball_seen", "face_ball", "ball_to_goal", "approach_ball",
"behind_ball", "guard_goal")`,
for the roles in `shaping_roles` (strikers by default, as in the report): `ball_seen` +0.0002 when
any of the player's rays sees the ball, −0.0002 when none does; `face_ball` ±0.0002 when the
centre ray does / does not (report 002's two terms). Four dense terms, potential-based (Ng et
al. 1999: a step pays `w · (Φ(s) − Φ(s'))` of a distance Φ, so an episode's sum depends only on
where it starts and ends and the best policies stay the best): `ball_to_goal` pays the decrease
of the ball's distance to the player's opponent goal centre, `approach_ball` the decrease of the
player's distance to the ball, `behind_ball` the decrease of the player's distance to the point
behind the ball on its line to the opponent goal (0.3 m beyond touching it: where the scripted
striker lines up before it drives through the ball), `guard_goal` the decrease of the player's
distance to its own goal's guard point (1.2 m in front of the goal line, across at 0.8 of the
ball's y, inside the mouth: where the scripted goalkeeper stands); `w` is reward per metre, 0.01
for each unless `shaping_weights` (e.g. `{"ball_to_goal": 0.05}`) says otherwise; a weight may be
a dict of role -> weight (`{"guard_goal": {"goalie": 0.05}}`; roles left out get 0). A kickoff
after a goal (`terminate_on_goal=False`) restarts the potentials, without paying for the jump.
`info[agent]` itemises `reward_goal`, `reward_existential`, `reward_ball_seen`,
`reward_face_ball`, `reward_ball_to_goal`, `reward_approach_ball`, `reward_behind_ball`,
`reward_guard_goal` (they sum to the reward) and
holds `score_own`, `score_opponent`, `goal` (+1
when the player's team scored this step, −1 when it conceded), `winner` (at the end of the game:
+1 the player's team won, −1 lost, 0 drawn; 0 before), `physics_unstable` (0/1) and `fault_mask`
(3 drives). The same numeric keys are present at reset and at every step.

### Episodes

A goal is the ball wholly past the goal line inside the mouth (checked from its position, not
from contacts). With `terminate_on_goal=True` (default) a goal ends the episode for everyone;
with `False` play restarts from a fresh kickoff and goes on to `max_cycles` (truncation). Kickoff
places the ball at the centre and the players at their positions with uniform jitter scaled by
`kickoff_jitter` (ball ±2.5 m, players ±1 m along and ±2.5 m across the pitch, ±10° heading),
drawn from `reset(seed=...)`. `reset(options={...})` places bodies exactly (tests, curricula):
`{"ball": (x, y[, vx, vy]), "players": {name: (x, y, yaw[, vx, vy, yaw_rate])}}` in world
coordinates; bodies not named keep the jittered kickoff. `{"ball_advance": a}` moves the jittered
kickoff ball `a` metres towards purple's goal (blue's attack; negative: towards blue's goal,
|a| ≤ 13), kept 1 m inside the goal lines: a kickoff curriculum
(`baselines.common.curriculum.KickoffCurriculum`) starts the ball near the opponent goal and moves
it back. `{"striker_advance": s}` moves blue's jittered striker `s` metres the same way (the
curriculum's `striker=True`: the attack starts with the ball, not 15 m behind it). A reset
without `options` uses `env.default_reset_options` (None unless set, e.g. by `VecEnv.set_attr`
during training), so automatic resets follow a curriculum too. `env.score` and
`env.end_reason` describe the game.

A numerical blow-up (a MuJoCo divergence warning, a non-finite or implausibly fast state, a body
far outside the arena: `pz_faultyrobots.stability`) ends the episode for everyone as terminated,
with `info[agent]["physics_unstable"] = 1`, `env.end_reason == "physics_unstable"`, no goal
counted and finite observations.

### Faults

The package's fault model (`pz_faultyrobots.faults`). Targets: a player (`blue_striker`, ...:
its three drives, and its observation for sensor kinds), one drive (`blue_striker.forward`,
`.lateral`, `.rotate`), or a team (`blue`, `purple`). Actuator kinds act on the applied drive
commands (`env.data.ctrl`), sensor kinds on the player's perceived frames (ray readings stay
within [0, 1]: noise saturates). Physical kinds (`mass`, `friction`, `damping`) change `env.model`
for a player's body, geoms and three joints (a team: both players') while active, and restore it
exactly after; a single drive has no body of its own and takes none.

### Arguments

```python
soccer_twos_v0.parallel_env(
    action_type="discrete", obs_type="rays", frame_stack=3, reward_mode="roles", shaping=(),
    shaping_roles=("striker",), shaping_weights=None, terminate_on_goal=True, max_cycles=1000, kickoff_jitter=1.0,
    kick_speed=6.0, ray_length=20.0, faults=None, fault_observation=False, observation_dtype="float32",
    vector_scale=False, render_mode=None,
    width=640, height=480, camera="broadcast",
)
```

Every argument is checked before anything is built: a value of the wrong type raises
`TypeError`, one outside its range `ValueError`, each naming the argument and what it accepts
(`bool` arguments take `True`/`False` only; a number is never taken for a `bool`, nor `True`
for a number). The bounds keep every game one that runs at its usual speed and memory.

| Parameter | Type | Default | Accepted values and description |
|-----------|------|---------|-------------|
| `action_type` | str | `"discrete"` | `"discrete"`, `"discrete_flat"` or `"continuous"` |
| `observation_dtype` | str | `"float32"` | `"float32"` or `"float64"` (or the NumPy types) |
| `obs_type` | str | `"rays"` | `"rays"` or `"vector"` |
| `frame_stack` | int | `3` | in [1, 100]: frames per observation |
| `reward_mode` | str | `"roles"` | `"roles"` or `"team"` |
| `shaping` | tuple of str | `()` | any of `"ball_seen"`, `"face_ball"`, `"ball_to_goal"`, `"approach_ball"`, `"behind_ball"`, `"guard_goal"` (a list, tuple or one name) |
| `shaping_roles` | tuple of str | `("striker",)` | roles that get the shaping terms: `"striker"`, `"goalie"` (a list, tuple or one name) |
| `shaping_weights` | dict | `None` | reward per metre of the dense terms (default 0.01 each), or per role: `{term: {role: w}}`; each weight a finite number in [-1e6, 1e6] |
| `terminate_on_goal` | bool | `True` | end on a goal, or kick off again |
| `max_cycles` | int | `1000` | in [1, 2**63-1]: decisions (of 0.1 s) before truncation |
| `kickoff_jitter` | float | `1.0` | in [0, 2]: scale of the random kickoff placement (at 2 every body still starts on the pitch) |
| `kick_speed` | float | `6.0` | in [0, 100] m/s: speed of a kick (0: contact only) |
| `ray_length` | float | `20.0` | in [0.1, 100] metres |
| `faults`, `fault_observation` | | | as the faulty ant (targets checked against this env) |
| `vector_scale` | bool | `False` | `obs_type="vector"` in pitch units: positions / 16 m, velocities / 3 m/s, yaw rate / 3 rad/s |
| `render_mode` | str | `None` | `None`, `"rgb_array"` or `"human"` (needs a display) |
| `width`, `height` | int | `640`, `480` | in [1, 8192]: frame size |
| `camera` | str | `"broadcast"` | `"broadcast"` (the whole pitch), `"top"`, or `"follow"` (closer, tracking the ball) |

### Version History

* v0: first release (pz_faultyrobots 0.1.0).
"""

from __future__ import annotations

import collections
import warnings

import gymnasium
import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from pz_faultyrobots.arguments import (
    MAX_WEIGHT,
    check_bool,
    check_choice,
    check_int,
    check_names,
    check_real,
    shown,
)
from pz_faultyrobots.env_common import FaultyParallelEnv, model_parts
from pz_faultyrobots.env_common import observation_dtype as observation_dtype_of
from pz_faultyrobots.faults import FaultInjector, FaultTarget, check_targets, parse_faults
from pz_faultyrobots.soccer.arena import DRIVES, PLAYERS, TEAMS
from pz_faultyrobots.soccer.soccer_base import (
    CENTRE_RAY,
    DENSE_SHAPING,
    RAY_TAGS,
    ROLE_REWARDS,
    SHAPING_REWARD,
    VALUES_PER_RAY,
    VECTOR_SIZE,
    SoccerPhysics,
)

__all__ = ["SoccerTwosEnv"]

_CHOICES = {
    "action_type": ("discrete", "discrete_flat", "continuous"),
    "obs_type": ("rays", "vector"),
    "reward_mode": ("roles", "team"),
}
_SHAPING = ("ball_seen", "face_ball", "ball_to_goal", "approach_ball", "behind_ball", "guard_goal")
_DENSE = tuple(DENSE_SHAPING)
#: the index, in ``SoccerPhysics.distances()``, of each dense term's distance
_DISTANCE_OF = {"ball_to_goal": 1, "approach_ball": 0, "behind_ball": 2, "guard_goal": 3}
_RESET_OPTIONS = ("ball", "players", "ball_advance", "striker_advance")
_MAX_ADVANCE = 13.0
_ROLES = ("striker", "goalie")
_CAMERAS = ("broadcast", "top", "follow")
#: Most frames per observation (Unity's SoccerTwos stacks 3; 100 frames are 10 s of history).
MAX_FRAME_STACK = 100
#: Largest ``kickoff_jitter``: at 2 the goalies' ±2 m along the pitch keeps them in front of their
#: goal line (13.5 + 2 < 16 - 0.4 m) and the ball's and players' ±5 m across keeps them inside the
#: walls; beyond it bodies would start outside the pitch.
MAX_KICKOFF_JITTER = 2.0
#: Largest ``kick_speed`` (m/s): a professional's hardest shot is about 35 m/s.
MAX_KICK_SPEED = 100.0
#: ``ray_length`` bounds (m): the pitch's diagonal is 36 m; 0.1 m is a quarter of a player's radius.
MIN_RAY_LENGTH, MAX_RAY_LENGTH = 0.1, 100.0

#: Discrete choice -> drive command, per branch: 0 none, 1 positive, 2 negative.
_LEVELS = np.array([0.0, 1.0, -1.0])
_LEVEL_OF = dict(enumerate(_LEVELS.tolist()))
#: Discrete(27) choice -> the 3 drive commands of its (a0, a1, a2) = divmod choices.
_FLAT_CHOICES = np.array([[k // 9, k // 3 % 3, k % 3] for k in range(27)])
_FLAT_LEVELS = _LEVELS[_FLAT_CHOICES]
_ZEROS = [0.0, 0.0, 0.0, 0.0]
_BALL = RAY_TAGS.index("ball")


def _target_names() -> list[str]:
    """The fault target names, in the order of ``SoccerTwosEnv._fault_targets``."""
    names = [name for player in PLAYERS for name in (player, *(f"{player}.{drive}" for drive in DRIVES))]
    return names + list(TEAMS)


class SoccerTwosEnv(FaultyParallelEnv):
    """Soccer twos as a PettingZoo ``ParallelEnv``; the module docstring is its documentation."""

    metadata = {
        "name": "soccer_twos_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }
    # what a pickled copy carries
    _RUNTIME_ATTRS = FaultyParallelEnv._RUNTIME_ATTRS + ("score", "_frames", "_distances", "default_reset_options")

    def __init__(
        self,
        action_type: str = "discrete",
        obs_type: str = "rays",
        frame_stack: int = 3,
        reward_mode: str = "roles",
        shaping: tuple[str, ...] = (),
        shaping_roles: tuple[str, ...] = ("striker",),
        shaping_weights: dict | None = None,
        terminate_on_goal: bool = True,
        max_cycles: int = 1000,
        kickoff_jitter: float = 1.0,
        kick_speed: float = 6.0,
        ray_length: float = 20.0,
        faults=None,
        fault_observation: bool = False,
        observation_dtype="float32",
        vector_scale: bool = False,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "broadcast",
    ):
        EzPickle.__init__(
            self,
            action_type=action_type,
            obs_type=obs_type,
            frame_stack=frame_stack,
            reward_mode=reward_mode,
            shaping=shaping,
            shaping_roles=shaping_roles,
            shaping_weights=shaping_weights,
            terminate_on_goal=terminate_on_goal,
            max_cycles=max_cycles,
            kickoff_jitter=kickoff_jitter,
            kick_speed=kick_speed,
            ray_length=ray_length,
            faults=faults,
            fault_observation=fault_observation,
            observation_dtype=observation_dtype,
            vector_scale=vector_scale,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
        )
        # -- every argument is checked before anything is built (the bounds: module docstring)
        self._init_common(max_cycles, render_mode, width, height)
        for name, value in (("action_type", action_type), ("obs_type", obs_type), ("reward_mode", reward_mode)):
            check_choice(name, value, _CHOICES[name])
        shaping = check_names("shaping", shaping, _SHAPING, what="shaping term")
        shaping_roles = check_names("shaping_roles", shaping_roles, _ROLES, what="role")
        weights = dict(DENSE_SHAPING)
        if shaping_weights is not None:
            if not isinstance(shaping_weights, dict):
                raise TypeError(f"shaping_weights must be None or a dict of term -> weight, got {shown(shaping_weights)} "
                                f"({type(shaping_weights).__name__})")
            for term, weight in shaping_weights.items():
                if term not in _DENSE:
                    raise ValueError(f"Unknown dense shaping term {shown(term)} in shaping_weights; valid: {', '.join(_DENSE)}")
                per_role = weight if isinstance(weight, dict) else {None: weight}
                for role, value in per_role.items():
                    if role is not None and role not in _ROLES:
                        raise ValueError(f"Unknown role {shown(role)} in shaping_weights[{term!r}]; valid: {', '.join(_ROLES)}")
                    check_real(f"shaping_weights[{term!r}]" + (f"[{role!r}]" if role is not None else "")
                               + " (a number or a dict of role -> number)", value, -MAX_WEIGHT, MAX_WEIGHT)
                weights[term] = ({r: float(per_role.get(r, 0.0)) for r in _ROLES} if isinstance(weight, dict)
                                 else float(weight))
        frame_stack = check_int("frame_stack", frame_stack, 1, MAX_FRAME_STACK)
        terminate_on_goal = check_bool("terminate_on_goal", terminate_on_goal)
        kickoff_jitter = check_real("kickoff_jitter", kickoff_jitter, 0.0, MAX_KICKOFF_JITTER)
        kick_speed = check_real("kick_speed", kick_speed, 0.0, MAX_KICK_SPEED, unit="m/s")
        ray_length = check_real("ray_length", ray_length, MIN_RAY_LENGTH, MAX_RAY_LENGTH, unit="m")
        schedule = parse_faults(faults)
        check_targets(schedule, _target_names())
        fault_observation = check_bool("fault_observation", fault_observation)
        self.observation_dtype = observation_dtype_of(observation_dtype)
        vector_scale = check_bool("vector_scale", vector_scale)
        if vector_scale and obs_type != "vector":
            raise ValueError(f"vector_scale scales obs_type='vector'; obs_type is {obs_type!r}")
        check_choice("camera", camera, _CAMERAS)

        self.action_type, self.obs_type, self.reward_mode = action_type, obs_type, reward_mode
        self.frame_stack = frame_stack
        self.shaping = shaping
        self.shaping_weights = weights
        self._dense = [term for term in _DENSE if term in self.shaping]  # the dense terms on
        #: The options of a reset called without any (automatic resets, a curriculum's kickoffs).
        self.default_reset_options: dict | None = None
        self.terminate_on_goal = terminate_on_goal
        self.kickoff_jitter = kickoff_jitter
        self.fault_observation = fault_observation
        self.vector_scale = vector_scale
        self.physics = SoccerPhysics(ray_length=ray_length, kick_speed=kick_speed)
        physics = self.physics
        # Let the offscreen buffer hold the requested frame size (as the faulty ant).
        physics.model.vis.global_.offwidth = max(physics.model.vis.global_.offwidth, self._width)
        physics.model.vis.global_.offheight = max(physics.model.vis.global_.offheight, self._height)
        self._vector_scale = self._scales(physics) if self.vector_scale else None
        self._camera_id = mujoco.mj_name2id(physics.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) if camera != "follow" else None
        self._ball_body = mujoco.mj_name2id(physics.model, mujoco.mjtObj.mjOBJ_BODY, "ball")

        self.possible_agents = list(PLAYERS)
        roles = np.array([p.split("_")[1] for p in PLAYERS])
        table = np.array([ROLE_REWARDS[r] for r in roles])  # (4, 3): scored, conceded, per step
        blue = np.array([1.0, 1.0, 0.0, 0.0])
        # Per-player goal rewards when blue (+1) or purple (-1) scores, and the per-step term.
        self._role_goal = {
            1: (blue * table[:, 0] + (1 - blue) * table[:, 1]).tolist(),
            -1: ((1 - blue) * table[:, 0] + blue * table[:, 1]).tolist(),
        }
        self._existential = table[:, 2].tolist() if reward_mode == "roles" else [0.0] * 4
        self._shaped = np.isin(roles, shaping_roles)
        # per player: its role's weight of each dense term, 0 outside shaping_roles
        self._dense_weights = {
            term: np.where(self._shaped, [w[r] for r in roles] if isinstance(w, dict) else w, 0.0)
            for term, w in weights.items()
        }
        self._frame_size = physics.n_rays * VALUES_PER_RAY if obs_type == "rays" else VECTOR_SIZE
        size = self._frame_size * self.frame_stack + 3 * self.fault_observation
        high = 1.0 if obs_type == "rays" else np.inf
        self.observation_spaces = {
            p: gymnasium.spaces.Box(-high if obs_type == "vector" else 0.0, high, (size,), dtype=self.observation_dtype)
            for p in PLAYERS
        }
        self.agent_groups = {team: [p for p in PLAYERS if p.startswith(team + "_")] for team in TEAMS}
        if action_type == "discrete":
            self.action_spaces = {p: gymnasium.spaces.MultiDiscrete([3, 3, 3]) for p in PLAYERS}
        elif action_type == "discrete_flat":
            self.action_spaces = {p: gymnasium.spaces.Discrete(27) for p in PLAYERS}
        else:
            self.action_spaces = {p: gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32) for p in PLAYERS}
        n_state = physics.model.nq + physics.model.nv
        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, (n_state,), dtype=self.observation_dtype)

        self.injector = FaultInjector(self._fault_targets(), -np.ones(12), np.ones(12), schedule)
        self.injector.bind_model(physics.model)
        # The last frame_stack frames, oldest first: (4, frame) arrays made fresh each step and
        # never written to afterwards, so an observation is one concatenation.
        self._frames = collections.deque(maxlen=self.frame_stack)
        self.score = {"blue": 0, "purple": 0}
        self._distances = None  # SoccerPhysics.distances() of the last step, when dense terms are on

    @staticmethod
    def _scales(physics) -> np.ndarray:
        """Per value of the four players' vector frames: 1 / the pitch's half-length for positions,
        1 / the players' top forward speed for velocities, 1 / the top turn rate for the yaw rate."""
        spec = physics.spec
        row = np.ones(VECTOR_SIZE)
        row[np.concatenate(physics._pos_cols)] = 1.0 / spec.half_length
        row[[23, 24]] = 1.0 / spec.half_length  # the player's own place on the pitch
        row[np.concatenate(physics._vel_cols)] = spec.player_damping / spec.forward_force
        row[22] = spec.yaw_damping / spec.yaw_torque
        return np.tile(row, 4).astype(np.float32)

    def _fault_targets(self) -> dict[str, FaultTarget]:
        frame, model = self._frame_size, self.physics.model
        targets = {}
        for i, player in enumerate(PLAYERS):
            readings = np.arange(i * frame, (i + 1) * frame)
            parts = model_parts(model, [f"{player}_{axis}" for axis in ("x", "y", "yaw")])
            targets[player] = FaultTarget(np.arange(3 * i, 3 * i + 3), readings, **parts)
            for k, drive in enumerate(DRIVES):  # a drive is a force in the player's frame: no body of its own
                targets[f"{player}.{drive}"] = FaultTarget(np.array([3 * i + k]), np.array([], dtype=np.intp))
        for t, team in enumerate(TEAMS):
            members = [targets[p] for p in PLAYERS[2 * t:2 * t + 2]]
            targets[team] = FaultTarget(
                *(np.concatenate([getattr(m, field) for m in members])
                  for field in ("actuators", "readings", "bodies", "geoms", "dofs")))
        return targets

    # -- PettingZoo API --------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Kick off a new game. ``options`` may place the ball and players (see the docs)."""
        ball, players, advance, striker = self._placement(self.default_reset_options if options is None else options)
        self._begin_episode(seed)
        self.physics.reset(self._np_random, self.kickoff_jitter, ball, players, advance, striker)
        self._distances = self.physics.distances() if self._dense else None
        self.score = {"blue": 0, "purple": 0}
        frames, _ = self._perceive()
        self._frames.extend([frames] * self.frame_stack)
        observations = self._observe()
        infos = self._infos(_ZEROS, _ZEROS, _ZEROS, _ZEROS, {}, goal=0, over=False)
        if self.render_mode == "human":
            self.render()
        return observations, infos

    @staticmethod
    def _placement(options):
        if options is None:
            return None, None, 0.0, 0.0
        if not isinstance(options, dict):
            raise TypeError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = set(options) - set(_RESET_OPTIONS)
        if unknown:  # a warning, not an error: generic callers (PettingZoo's API test) pass others
            warnings.warn(f"Ignoring unknown reset options {sorted(unknown)}; valid: {', '.join(_RESET_OPTIONS)}",
                          stacklevel=3)
        advances = []
        for key in ("ball_advance", "striker_advance"):
            advance = options.get(key, 0.0)
            if isinstance(advance, bool) or not isinstance(advance, (int, float, np.number)) or not (
                    np.isfinite(advance) and abs(advance) <= _MAX_ADVANCE):
                raise ValueError(f"options[{key!r}] must be a number in [-{_MAX_ADVANCE:g}, {_MAX_ADVANCE:g}] "
                                 f"(metres towards purple's goal), got {advance!r}")
            advances.append(float(advance))
        ball = options.get("ball")
        if ball is not None:
            ball = np.asarray(ball, dtype=np.float64)
            if ball.shape not in ((2,), (4,)) or not np.isfinite(ball).all():
                raise ValueError(f"options['ball'] must be finite (x, y) or (x, y, vx, vy), got {ball!r}")
        players = options.get("players") or {}
        checked = {}
        for name, pose in players.items():
            if name not in PLAYERS:
                raise ValueError(f"Unknown player {name!r} in options['players']; valid: {', '.join(PLAYERS)}")
            pose = np.asarray(pose, dtype=np.float64)
            if pose.shape not in ((3,), (6,)) or not np.isfinite(pose).all():
                raise ValueError(f"options['players'][{name!r}] must be (x, y, yaw) or with 3 velocities")
            checked[name] = pose
        return ball, checked, *advances

    def step(self, actions: dict):
        """Apply every player's action for one decision (0.1 s)."""
        self._check_running()
        command = self._command(actions)
        t = self._t
        applied = self.injector.apply_controls(command, t)
        goal = self.physics.step(applied)
        unstable = self.physics.blew_up()
        if unstable:  # whatever the state says, nobody scored; observations stay finite
            goal = 0
        self._t = t = t + 1
        self.injector.apply_physics(t)
        frames, seen = self._perceive()
        if unstable:
            frames = np.nan_to_num(frames, nan=0.0, posinf=0.0, neginf=0.0)

        reward_goal = self._goal_rewards(goal, t)
        existential = self._existential
        ball_seen = face_ball = _ZEROS
        if "ball_seen" in self.shaping:
            ball_seen = np.where(self._shaped, np.where(seen.any(axis=1), SHAPING_REWARD, -SHAPING_REWARD), 0.0).tolist()
        if "face_ball" in self.shaping:
            face_ball = np.where(self._shaped, np.where(seen[:, CENTRE_RAY], SHAPING_REWARD, -SHAPING_REWARD), 0.0).tolist()
        dense = {}  # term -> per-player reward, for the dense terms that paid this step
        if self._distances is not None:  # potential-based: w * (distance before - distance after)
            before = self._distances
            self._distances = after = self.physics.distances()
            if not unstable:  # nothing is paid for a blown-up state
                for term in self._dense:
                    k = _DISTANCE_OF[term]
                    dense[term] = (self._dense_weights[term] * (before[k] - after[k])).tolist()
        if reward_goal is _ZEROS and ball_seen is _ZEROS and face_ball is _ZEROS and self._distances is None:
            rewards = dict(zip(PLAYERS, existential))  # the usual step: only the per-step term
        else:
            total = [g + e + s + f for g, e, s, f in zip(reward_goal, existential, ball_seen, face_ball)]
            for paid in dense.values():  # summed in the order of the info items
                total = [t + p for t, p in zip(total, paid)]
            rewards = dict(zip(PLAYERS, total))

        terminated = unstable
        if goal:
            self.score["blue" if goal > 0 else "purple"] += 1
            if self.terminate_on_goal:
                terminated = True
            else:  # kick off again; the perceived frames show the new kickoff
                _, _, advance, striker = self._placement(self.default_reset_options)
                self.physics.reset(self._np_random, self.kickoff_jitter, ball_advance=advance,
                                   striker_advance=striker)
                if self._distances is not None:  # the potentials restart at the kickoff
                    self._distances = self.physics.distances()
                frames, _ = self._perceive()
        truncated = t >= self._max_cycles
        over = terminated or truncated
        self._frames.append(frames)
        observations = self._observe()
        infos = self._infos(reward_goal, existential, ball_seen, face_ball, dense, goal=goal,
                            over=over, unstable=unstable)
        terminations = dict.fromkeys(PLAYERS, terminated)
        truncations = dict.fromkeys(PLAYERS, truncated)
        if over:
            self.end_reason = "physics_unstable" if unstable else "goal" if terminated else "max_cycles"
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _goal_rewards(self, goal: int, t: int) -> list:
        """Each player's goal term when ``goal`` (+1 blue scored, -1 purple, 0 none) at step ``t``."""
        if goal == 0:
            return _ZEROS
        if self.reward_mode == "roles":
            return self._role_goal[goal]
        win = 1.0 - t / self._max_cycles  # Unity SoccerTwos: 1 - time penalty for the scorers
        return [win, win, -1.0, -1.0] if goal > 0 else [-1.0, -1.0, win, win]

    def _command(self, actions) -> np.ndarray:
        """Validate the actions and lay them out as the 12 drive commands, in [-1, 1]."""
        parts = self._check_actions(actions)
        if self.action_type == "discrete_flat":
            return self._flat_command(parts)
        if self.action_type == "discrete":
            try:  # the usual case, integer arrays of 3 choices: plain Python is the quickest path
                levels = _LEVEL_OF
                command = [
                    levels[c] for p in parts if p.shape == (3,) and p.dtype.kind in "iu" for c in p.tolist()
                ]
                if len(command) == 12:
                    return np.array(command)
            except (AttributeError, KeyError):  # not arrays, or a choice outside {0, 1, 2}
                pass
        kinds = "iu" if self.action_type == "discrete" else "iuf"
        parts = [self._real_array(agent, part, kinds) for agent, part in zip(PLAYERS, parts)]
        try:
            joint = np.asarray(parts)
        except ValueError:  # ragged: some action has the wrong shape
            joint = np.empty(0)
        if self.action_type == "discrete":
            if joint.shape == (4, 3) and joint.dtype.kind in "iu":
                # Read as unsigned, negative choices become huge: one max() checks both ends.
                unsigned = joint.view(np.uint64) if joint.dtype == np.int64 else joint.astype(np.uint64)
                if unsigned.max() <= 2:
                    return _LEVELS.take(unsigned.ravel())
            for agent, part in zip(PLAYERS, parts):  # the error names the offending agent
                part = np.asarray(part)
                if part.shape != (3,) or part.dtype.kind not in "iu" or (part < 0).any() or (part > 2).any():
                    raise ValueError(
                        f"action of {agent} must be 3 integers in {{0, 1, 2}} (MultiDiscrete([3, 3, 3])), "
                        f"got {part!r}"
                    )
            raise ValueError(f"actions must be 3 integers in {{0, 1, 2}} per agent, got {parts!r}")
        if joint.shape != (4, 3) or joint.dtype.kind not in "iuf":
            for agent, part in zip(PLAYERS, parts):
                if np.shape(part) != (3,):
                    raise ValueError(f"action of {agent} must have shape (3,), got {np.shape(part)}")
            raise ValueError(f"actions must be numbers, got {parts!r}")
        command = joint.astype(np.float64).reshape(-1)
        if not np.isfinite(command).all():
            bad = [a for a, p in zip(PLAYERS, joint) if not np.isfinite(p).all()]
            raise ValueError(f"actions of {bad} contain NaN or inf")
        return np.clip(command, -1.0, 1.0)

    def _flat_command(self, parts) -> np.ndarray:
        """Discrete(27) choices (integers, or integer arrays of one element) as the 12 commands."""
        choices = []
        for agent, part in zip(PLAYERS, parts):
            choice = self._real_array(agent, part, "iu")
            if choice.size != 1 or not 0 <= int(choice.reshape(-1)[0]) < 27:
                raise ValueError(f"action of {agent} must be one integer in [0, 27) (Discrete(27)), got {part!r}")
            choices.append(int(choice.reshape(-1)[0]))
        return _FLAT_LEVELS[choices].reshape(-1)

    def _perceive(self) -> tuple[np.ndarray, np.ndarray]:
        """This step's frames as the players perceive them (faults applied), and ball sightings."""
        physics = self.physics
        rays = seen = None
        if self.obs_type == "rays" or self.shaping:
            rays = physics.rays()
            if self.shaping:
                seen = rays[..., _BALL] > 0  # (4, n_rays): true sightings, whatever the sensor faults
        frames = (rays if self.obs_type == "rays" else physics.vector_observations()).reshape(-1)
        perceived = self.injector.apply_readings(frames, self._t)
        if perceived is not frames and self.obs_type == "rays":
            np.clip(perceived, 0.0, 1.0, out=perceived)  # a ray reads within [0, 1], noisy or not
        if self._vector_scale is not None:  # after the faults: their noise is in metres and m/s
            perceived = perceived * self._vector_scale
        return perceived.reshape(4, -1), seen

    def _observe(self) -> dict:
        parts = self._frames
        if self.fault_observation:
            _, health = self.injector.mask_and_health(self._t)
            parts = [*parts, health.reshape(4, 3).astype(np.float32)]
        rows = np.concatenate(parts, axis=1, dtype=self.observation_dtype)
        return dict(zip(PLAYERS, rows))

    def _infos(self, reward_goal, existential, ball_seen, face_ball, dense: dict, goal: int,
               over: bool, unstable: bool = False) -> dict:
        mask = self._fault_mask().reshape(4, 3)
        blue, purple = float(self.score["blue"]), float(self.score["purple"])
        winner = float((blue > purple) - (blue < purple)) if over else 0.0  # blue's view
        goal = float(goal)
        views = ((blue, purple, 1.0), (purple, blue, -1.0))  # (own, opponent, sign) per team
        to_goal, to_ball, to_behind, to_guard = (dense.get(term, _ZEROS) for term in _DENSE)
        infos = {}
        for i, player in enumerate(PLAYERS):
            own, opponent, side = views[i >> 1]
            infos[player] = {
                "reward_goal": reward_goal[i],
                "reward_existential": existential[i],
                "reward_ball_seen": ball_seen[i],
                "reward_face_ball": face_ball[i],
                "reward_ball_to_goal": to_goal[i],
                "reward_approach_ball": to_ball[i],
                "reward_behind_ball": to_behind[i],
                "reward_guard_goal": to_guard[i],
                "score_own": own,
                "score_opponent": opponent,
                "goal": goal * side,
                "winner": winner * side,
                "physics_unstable": float(unstable),
                "fault_mask": mask[i],
            }
        return infos

    def state(self) -> np.ndarray:
        """Positions and velocities of the ball and every player (world frame), in
        ``observation_dtype``."""
        return self.physics.state().astype(self.observation_dtype, copy=False)

    def _render_camera(self):
        if self._camera_id is not None:
            return self._camera_id
        camera = mujoco.MjvCamera()  # "follow": a broadcast view that tracks the ball, a third of the pitch across
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = self._ball_body
        camera.distance, camera.elevation, camera.azimuth = 14.0, -40.0, 90.0
        return camera

    def _scene_option(self):
        """Frames name the players (MuJoCo's body labels)."""
        option = mujoco.MjvOption()
        option.label = mujoco.mjtLabel.mjLABEL_BODY
        return option
