"""The soccer-twos arena as MJCF, generated in code (walls, two goals, a ball, four players).

Geometry follows Unity ML-Agents' SoccerTwos in proportion: a 32 m × 16 m pitch along x, walls
all round, an 8 m goal mouth in the middle of each end wall with a 2 m deep goal box behind it.
Blue defends the goal at −x and attacks +x; purple the reverse.

Each player is a round body (a cylinder) on three joints — slide x, slide y, hinge about z — so
it moves in the plane only; three motors act at a site on the body, in the **body frame**:
forward force, lateral (leftward) force and a yaw torque. Joint damping turns the forces into
top speeds (``gear / damping``), reached with a time constant of ``mass / damping``.

Collision bits: the floor touches only the ball; players and walls touch players and the ball.
Geom groups: 0 = what rays see (ball, players, walls, goals), 1 = floor, 2 = decoration.
"""

from __future__ import annotations

import dataclasses

PLAYERS = ("blue_striker", "blue_goalie", "purple_striker", "purple_goalie")
TEAMS = ("blue", "purple")
DRIVES = ("forward", "lateral", "rotate")


@dataclasses.dataclass(frozen=True)
class ArenaSpec:
    """Sizes (metres, kilograms, seconds) of the arena and its bodies."""

    length: float = 32.0  # along x, goal line to goal line
    width: float = 16.0  # along y, wall to wall
    goal_width: float = 8.0  # the goal mouth
    goal_depth: float = 2.0
    wall_height: float = 1.0
    wall_thickness: float = 0.25
    ball_radius: float = 0.25
    ball_mass: float = 0.45
    ball_rolling_friction: float = 0.04  # m: a rolling ball decelerates by about 1.1 m/s^2
    player_radius: float = 0.4
    player_half_height: float = 0.3
    player_mass: float = 8.0
    player_damping: float = 32.0  # N s/m on the slides: time constant 0.25 s
    forward_force: float = 96.0  # N: top forward speed 3 m/s
    lateral_force: float = 64.0  # N: top sideways speed 2 m/s
    yaw_damping: float = 2.56  # N m s/rad
    yaw_torque: float = 7.68  # N m: top turn rate 3 rad/s
    timestep: float = 0.02  # 50 Hz physics, as Unity's fixed update; 5 substeps per 0.1 s decision

    @property
    def half_length(self) -> float:
        return self.length / 2

    @property
    def half_width(self) -> float:
        return self.width / 2

    @property
    def goal_half_width(self) -> float:
        return self.goal_width / 2


#: Kickoff positions (x, y, yaw) of each player, blue on the −x half facing +x.
KICKOFF = {
    "blue_striker": (-4.0, 0.0, 0.0),
    "blue_goalie": (-13.5, 0.0, 0.0),
    "purple_striker": (4.0, 0.0, 3.141592653589793),
    "purple_goalie": (13.5, 0.0, 3.141592653589793),
}

_COLORS = {"blue": "0.15 0.35 0.9 1", "purple": "0.6 0.2 0.75 1"}


def _box(name: str, center, half_size, rgba: str, extra: str = "") -> str:
    cx, cy, cz = center
    sx, sy, sz = half_size
    return (
        f'<geom name="{name}" type="box" pos="{cx:g} {cy:g} {cz:g}" size="{sx:g} {sy:g} {sz:g}" '
        f'rgba="{rgba}" {extra}/>'
    )


def arena_xml(spec: ArenaSpec = ArenaSpec()) -> str:
    """The MJCF of the whole scene."""
    s = spec
    hl, hw, gh, t = s.half_length, s.half_width, s.goal_half_width, s.wall_thickness
    wh = s.wall_height / 2
    solid = 'contype="2" conaffinity="2" group="0"'
    walls = []
    # Side walls run the whole length (and past the goal boxes).
    for side, y in (("left", hw + t), ("right", -hw - t)):
        walls.append(_box(f"wall_{side}", (0, y, wh), (hl + t, t, wh), "0.55 0.55 0.55 1", solid))
    # End walls, either side of each goal mouth.
    segment = (hw - gh) / 2
    for end, x in (("purple_end", hl + t), ("blue_end", -hl - t)):
        for side, sign in (("left", 1), ("right", -1)):
            center = (x, sign * (gh + segment), wh)
            walls.append(_box(f"wall_{end}_{side}", center, (t, segment, wh), "0.55 0.55 0.55 1", solid))
    # Goal boxes: back net and two side nets, tagged by the team that defends them.
    goals = []
    for team, sign in (("blue", -1), ("purple", 1)):
        back_x = sign * (hl + s.goal_depth + t)
        rgba = _COLORS[team].rsplit(" ", 1)[0] + " 0.6"
        goals.append(_box(f"goal_{team}_back", (back_x, 0, wh), (t, gh + 2 * t, wh), rgba, solid))
        # The side nets start behind the end walls, so no net face lies in a wall's face (a ray
        # hitting both at once would get either tag).
        for side, ys in (("left", 1), ("right", -1)):
            center = (sign * (hl + t + s.goal_depth / 2), ys * (gh + t), wh)
            goals.append(_box(f"goal_{team}_{side}", center, (s.goal_depth / 2 - t, t, wh), rgba, solid))

    players = []
    for name in PLAYERS:
        team = name.split("_")[0]
        players.append(f"""
    <body name="{name}" pos="0 0 {s.player_half_height:g}">
      <joint name="{name}_x" type="slide" axis="1 0 0" damping="{s.player_damping:g}"/>
      <joint name="{name}_y" type="slide" axis="0 1 0" damping="{s.player_damping:g}"/>
      <joint name="{name}_yaw" type="hinge" axis="0 0 1" damping="{s.yaw_damping:g}"/>
      <geom name="{name}_body" type="cylinder" size="{s.player_radius:g} {s.player_half_height:g}"
            mass="{s.player_mass:g}" rgba="{_COLORS[team]}" contype="2" conaffinity="2" group="0"/>
      <geom name="{name}_nose" type="box" pos="{s.player_radius:g} 0 {s.player_half_height * 0.6:g}"
            size="0.12 0.08 0.06" rgba="1 1 1 1" contype="0" conaffinity="0" group="2" mass="0"/>
      <site name="{name}_drive" pos="0 0 0" size="0.05"/>
      <site name="{name}_eye" pos="0 0 {s.ball_radius - s.player_half_height:g}" size="0.05" group="5"/>
    </body>""")
    actuators = []
    for name in PLAYERS:
        actuators.append(
            f'<motor name="{name}_forward" site="{name}_drive" gear="{s.forward_force:g} 0 0 0 0 0" ctrlrange="-1 1"/>'
        )
        actuators.append(
            f'<motor name="{name}_lateral" site="{name}_drive" gear="0 {s.lateral_force:g} 0 0 0 0" ctrlrange="-1 1"/>'
        )
        actuators.append(
            f'<motor name="{name}_rotate" site="{name}_drive" gear="0 0 0 0 0 {s.yaw_torque:g}" ctrlrange="-1 1"/>'
        )
    lines = [
        f'<geom name="line_center" type="box" pos="0 0 0.001" size="0.05 {hw:g} 0.001" rgba="1 1 1 1" '
        'contype="0" conaffinity="0" group="2"/>',
    ]
    for team, sign in (("blue", -1), ("purple", 1)):
        lines.append(
            f'<geom name="line_goal_{team}" type="box" pos="{sign * hl:g} 0 0.001" size="0.05 {gh:g} 0.001" '
            'rgba="1 1 1 1" contype="0" conaffinity="0" group="2"/>'
        )
    kickoff_qpos = " ".join(
        [f"0 0 {s.ball_radius:g} 1 0 0 0"] + [" ".join(f"{v:g}" for v in KICKOFF[name]) for name in PLAYERS]
    )
    return f"""<mujoco model="soccer_twos">
  <option timestep="{s.timestep:g}" integrator="Euler"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grass" type="2d" builtin="checker" rgb1="0.2 0.55 0.25" rgb2="0.18 0.5 0.22"
             width="512" height="512"/>
    <material name="grass" texture="grass" texrepeat="8 4"/>
  </asset>
  <worldbody>
    <light pos="0 0 25" dir="0 0 -1" directional="true" diffuse="0.8 0.8 0.8"/>
    <camera name="top" pos="0 0 {1.2 * s.length:g}" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="broadcast" pos="0 {-2.0 * s.width:g} {1.5 * s.width:g}" xyaxes="1 0 0 0 0.6 0.8" fovy="45"/>
    <geom name="floor" type="plane" size="{hl + s.goal_depth + 2:g} {hw + 2:g} 0.1" material="grass"
          contype="1" conaffinity="1" group="1"/>
    {chr(10).join('    ' + w for w in walls + goals + lines).strip()}
    <body name="ball" pos="0 0 {s.ball_radius:g}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{s.ball_radius:g}" mass="{s.ball_mass:g}" rgba="0.95 0.95 0.95 1"
            contype="3" conaffinity="3" group="0" friction="0.7 0.005 {s.ball_rolling_friction:g}" condim="6"/>
    </body>
    {''.join(players).strip()}
  </worldbody>
  <actuator>
    {chr(10).join('    ' + a for a in actuators).strip()}
  </actuator>
  <keyframe>
    <key name="kickoff" qpos="{kickoff_qpos}"/>
  </keyframe>
</mujoco>
"""
