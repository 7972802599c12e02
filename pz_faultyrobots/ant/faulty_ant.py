# noqa: D212, D415
"""
# Faulty Ant

| Creation             | `pz_faultyrobots.make("faulty_ant-v0", partition="4x2")`              |
|----------------------|------------------------------------------------------------------------|
| Also                 | `pettingzoo.make("parallel", "faultyrobots/faulty_ant-v0")`, `faulty_ant_v0.parallel_env()` / `.env()` |
| Actions              | Continuous                                                             |
| Parallel API         | Yes (AEC through `faulty_ant_v0.env()`)                                |
| Agents               | `agent_0` … `agent_{n-1}`: 2 (`2x4`, `2x4d`), 4 (`4x2`), 8 (`8x1`), or one per group of a custom partition |
| Action Shape         | `(actuators of the agent,)`: 4, 2 or 1                                 |
| Action Values        | [-1, 1] (finite values outside are clipped; NaN/inf raise `ValueError`) |
| Observation Shape    | per agent, see the table below (42 for `4x2`, `obsk=1`)               |
| Observation Values   | (-inf, inf), float64 (or float32: `observation_dtype`)                 |
| State Shape          | (105,): the Ant-v5 observation (27 without contact forces)             |

Gymnasium's MuJoCo **Ant** (`Ant-v5`: same `ant.xml`, `frame_skip` 5, same reward terms and
keyword arguments) split into cooperating agents that control disjoint sets of its 8 hinge
motors, as in MaMuJoCo, and exposed to a **fault model**: motors that die, stick, weaken, get
noisy, delayed or inverted, and sensors that get noisy, go dark or freeze, on a schedule. With no
faults, the same seed and actions give exactly the numbers of `gymnasium.make("Ant-v5", ...)`.

### Partitions

| partition | agents | actuators per agent (in action order)                                        |
|-----------|--------|------------------------------------------------------------------------------|
| `"2x4"`   | 2      | `[hip_1, ankle_1, hip_2, ankle_2]`, `[hip_3, ankle_3, hip_4, ankle_4]` (legs 1+2 and 3+4, MaMuJoCo) |
| `"2x4d"`  | 2      | `[hip_1, ankle_1, hip_4, ankle_4]`, `[hip_2, ankle_2, hip_3, ankle_3]` (diagonal pairs, MaMuJoCo) |
| `"4x2"`   | 4      | `[hip_i, ankle_i]` for leg i = 1..4 (one agent per leg, MaMuJoCo)            |
| `"8x1"`   | 8      | `hip_1`, `ankle_1`, `hip_2`, …, `ankle_4` (one joint per agent)              |
| custom    | any    | a list of lists of actuator names using each of the 8 exactly once           |

### Legs: which is where

The reward pays for motion along **+x** (forward); +y is left. The XML body names predate that
convention, so they do not say where a leg is. Faults can name a leg by any of its names:

| leg     | XML body          | actuators            | position (x, y) of the hip | relative to forward |
|---------|-------------------|----------------------|----------------------------|---------------------|
| `leg_1` | `front_left_leg`  | `hip_1`, `ankle_1`   | (+0.2, +0.2)               | **front left**      |
| `leg_2` | `front_right_leg` | `hip_2`, `ankle_2`   | (−0.2, +0.2)               | **back left**       |
| `leg_3` | `back_leg`        | `hip_3`, `ankle_3`   | (−0.2, −0.2)               | **back right**      |
| `leg_4` | `right_back_leg`  | `hip_4`, `ankle_4`   | (+0.2, −0.2)               | **front right**     |

In `4x2`, `agent_i` is `leg_{i+1}`. MaMuJoCo's source comments call leg 2 "front right" and
leg 3 "back left" (the XML names); the table above is the geometry.

### Observations

Each agent sees, exactly as MaMuJoCo (`mamujoco_v1.parallel_env("Ant", partition,
agent_obsk=obsk)`): for its own joints (depth 0, sorted by label: ankles before hips) each
joint's `qpos`, `qvel` and the clipped `cfrc_ext` of the bodies MaMuJoCo attaches to it (each
body once); for joints within `obsk` hops (hip–ankle of a leg, hip–hip through the torso) their
`qpos`; then the torso's height and orientation quaternion (5) and its linear and angular
velocity (6). The vector is gathered from the Ant-v5 observation with one index table
(`env.agent_obs_index[agent]` gives it). With `include_cfrc_ext_in_observation=False` the
contact-force entries are dropped (equal to MaMuJoCo with
`local_categories=[["qpos", "qvel"], ["qpos"]]`); `local_categories`/`global_categories`
choose other layouts as in MaMuJoCo. With `fault_observation=True` each agent's vector ends with
one health value per own actuator (1 healthy, 0 faulty, `magnitude` for `weak`).

| partition | obsk=0 | obsk=1 | obsk=2 | obsk=1, no `cfrc_ext` |
|-----------|--------|--------|--------|-----------------------|
| `2x4`     | 61     | 63     | 65     | 21                    |
| `2x4d`    | 61     | 63     | 65     | 21                    |
| `4x2`     | 39     | 42     | 45     | 18                    |
| `8x1`     | hip 25, ankle 31 | hip 29, ankle 32 | hip 32, ankle 35 | hip 17, ankle 14 |

Layout of `agent_0` in `4x2`, `obsk=1` (the report's setting with contact forces):

| Index | Description |
|-------|-------------|
| 0, 1  | `ankle_1` angle, angular velocity |
| 2–19  | `cfrc_ext` of `front_left_leg`, `aux_1`, the lower leg (6 each, clipped) |
| 20, 21 | `hip_1` angle, angular velocity |
| 22–27 | `cfrc_ext` of the torso |
| 28–30 | `hip_2`, `hip_3`, `hip_4` angles |
| 31–35 | torso z, orientation quaternion (w, x, y, z) |
| 36–41 | torso linear velocity (x, y, z), angular velocity |

### Rewards

Shared by all agents, Ant-v5's: `reward = forward + healthy − ctrl_cost − contact_cost` with
`forward = forward_reward_weight · Δx/dt` of `main_body`, `healthy = healthy_reward` while
healthy, `ctrl_cost = ctrl_cost_weight · Σ applied²` (the control the motors actually got,
after clipping and faults) and `contact_cost = contact_cost_weight · Σ clip(cfrc_ext)²`.
`info[agent]` itemises them as `reward_forward`, `reward_survive`, `reward_ctrl`,
`reward_contact` (signed; they sum to the reward), beside Ant-v5's `x_position`, `y_position`,
`distance_from_origin`, `x_velocity`, `y_velocity`, and `fault_mask` (one 0/1 per own actuator:
1 where a fault acts on the motor or its readings) and `physics_unstable` (0/1). Every key is
present at `reset` and at every step, and every value is a number or a numeric array.

Presets for the report's two reward settings (`env = make("faulty_ant-v0", **PAPER_R2)`):
`PAPER_R1` = contact forces observed and charged (Ant-v4's `use_contact_forces=True`);
`PAPER_R2` = no contact forces, `contact_cost_weight=0`, `healthy_reward=0.1`. Both set
`ctrl_cost_weight=0`, `terminate_when_unhealthy=False`, `max_cycles=100`.

### Termination and truncation

All agents end together. Terminated when unhealthy (torso z outside `healthy_z_range` or a
non-finite state) if `terminate_when_unhealthy`, or when the physics blows up (a MuJoCo
divergence warning, a non-finite value, or an implausible velocity, the torso's measured speed
included: `pz_faultyrobots.stability`; `info["physics_unstable"]` is 1, the step's reward and its
`reward_*` terms are 0, non-finite entries are returned as 0 rather than NaN). Truncated after `max_cycles` steps. `env.end_reason`
says why the last episode ended. Stepping before `reset()` or after the end raises.

### Faults

`faults=[...]` (or `env.set_faults([...])` at run time) takes `pz_faultyrobots.faults.Fault`
objects or their one-line strings, e.g. `"dead(leg_1, start_episode=30000)"`,
`"weak(hip_2|hip_3, magnitude=0.3, probability=0.5)"`, `"sensor_noise(agent_1, magnitude=0.05,
start_step=50)"`. Targets: `leg_1`..`leg_4`, the XML leg names, actuators `hip_1`..`ankle_4`,
agent ids. Actuator kinds act on the applied control (`env.data.ctrl`). Sensor kinds act on the
readings of the targeted joints (their `qpos`, `qvel` and the contact forces of the bodies they
move) in every agent that observes them; `state()` always stays the true simulator state.
Physical kinds (`mass`, `friction`, `damping`) change `env.model` for the bodies, geoms and joints
the target moves (a leg: its hip and ankle bodies and joints; a hip: the hip's body and everything
below it) while active, and restore it exactly after.
Episodes are counted per env instance across resets. `env.active_faults` lists what acts now,
`env.episode_faults` what was drawn for the episode. Fault randomness (probability draws,
candidate draws, noise) comes from `reset(seed=...)` on its own stream, so adding faults does not
change the initial states of a seeded run.

`env.agent_groups` names the agents of one kind (the same actuator kinds and spaces): one group
for 2x4, 2x4d and 4x2, `hip` and `ankle` for 8x1 — the group maps TorchRL and BenchMARL ask for.

### Arguments

```python
faulty_ant_v0.parallel_env(
    partition="4x2", obsk=1, local_categories=None, global_categories=("qpos", "qvel"),
    faults=None, fault_observation=False, pad_observations=False, observation_dtype="float64",
    max_cycles=1000, render_mode=None,
    xml_file="ant.xml", frame_skip=5, forward_reward_weight=1.0, ctrl_cost_weight=0.5,
    contact_cost_weight=5e-4, healthy_reward=1.0, main_body=1, terminate_when_unhealthy=True,
    healthy_z_range=(0.2, 1.0), contact_force_range=(-1.0, 1.0), reset_noise_scale=0.1,
    exclude_current_positions_from_observation=True, include_cfrc_ext_in_observation=True,
    width=480, height=480, camera_id=None, camera_name=None, default_camera_config=None,
)
```

Every argument is checked before anything is built: a value of the wrong type raises
`TypeError`, one outside its range `ValueError`, each naming the argument and what it accepts
(`bool` arguments take `True`/`False` only; a number is never taken for a `bool`, nor `True`
for a number). The bounds keep every env one that runs at its usual speed and memory. The
Ant-v5 arguments (`xml_file` … `include_cfrc_ext_in_observation`) mean what they mean in
`gymnasium.make("Ant-v5", ...)`.

| Parameter | Type | Default | Accepted values and description |
|-----------|------|---------|-------------|
| `partition` | str or list of lists of str | `"4x2"` | `"2x4"`, `"2x4d"`, `"4x2"`, `"8x1"` or actuator-name groups using each of the 8 actuators once |
| `obsk` | int | `1` | in [0, 3]: observation depth (MaMuJoCo's `agent_obsk`); 3 is the joint graph's diameter (ankle–hip–hip–ankle), so depth 3 already sees every joint |
| `local_categories` | list of lists of str | MaMuJoCo's | `obsk + 1` lists (one per depth) of `qpos`, `qvel`, `cfrc_ext` |
| `global_categories` | tuple of str | `("qpos", "qvel")` | torso readings appended to every agent's vector: `qpos`, `qvel` (a list, tuple or one name) |
| `faults` | list of `Fault`/str | `None` | the fault schedule (`Fault`s or fault strings; bounds in `pz_faultyrobots.faults`), targets checked against this env |
| `fault_observation` | bool | `False` | append one health value per own actuator to each observation |
| `pad_observations` | bool | `False` | zero-pad every observation to the largest agent's size (as SuperSuit's `pad_observations_v0`; 8x1's hips see 29 values, its ankles 32) |
| `observation_dtype` | str | `"float64"` | `"float64"` or `"float32"` (or the NumPy types; for torch clients) |
| `max_cycles` | int | `1000` | in [1, 2**63-1]: steps before truncation (Ant-v5's `max_episode_steps`) |
| `render_mode` | str | `None` | `None`, `"rgb_array"` (frames from `render()`) or `"human"` (a viewer; needs a display) |
| `xml_file` | str or path | `"ant.xml"` | a regular MJCF file of at most 64 MiB with Gymnasium's Ant names; a bare name is one of Gymnasium's assets |
| `frame_skip` | int | `5` | in [1, 1000]: physics steps per env step |
| `forward_reward_weight`, `ctrl_cost_weight`, `contact_cost_weight`, `healthy_reward` | float | Ant-v5's | finite numbers in [-1e6, 1e6] |
| `main_body` | int or str | `1` | a body name, or a body index in [0, nbody) (14 bodies in `ant.xml`) |
| `terminate_when_unhealthy`, `exclude_current_positions_from_observation`, `include_cfrc_ext_in_observation` | bool | Ant-v5's | `True` or `False` |
| `healthy_z_range`, `contact_force_range` | (float, float) | Ant-v5's | `(low, high)`: two numbers, ±inf allowed, no NaN, `low <= high` |
| `reset_noise_scale` | float | `0.1` | in [0, 10] |
| `width`, `height` | int | `480` | in [1, 8192]: frame size for `rgb_array` |
| `camera_id`, `camera_name` | int, str | `None` | render from a camera of the model (`camera_id` in [-1, ncam), -1 the tracking camera; or its name, e.g. `camera_name="track"`), not both; default: a camera tracking the torso |
| `default_camera_config` | dict | `None` | overrides of the tracking camera: `distance` in (0, 1000] (default 4), `elevation` and `azimuth` in [-360, 360] degrees (-20, 90), `lookat` 3 numbers in [-1e6, 1e6], `trackbodyid` an int in [0, nbody) |

### Version History

* v0: first release (pz_faultyrobots 0.1.0).
"""

from __future__ import annotations

import types

import gymnasium
import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from pz_faultyrobots.ant.faulty_ant_base import AntPhysics, check_ant_kwargs
from pz_faultyrobots.ant.layout import (
    LEGS,
    MAX_OBSK,
    AntLayout,
    default_local_categories,
    resolve_partition,
    validate_categories,
)
from pz_faultyrobots.arguments import check_bool, check_int, check_optional_str, check_real, is_int, shown
from pz_faultyrobots.env_common import FaultyParallelEnv, agent_groups_of, model_parts
from pz_faultyrobots.env_common import observation_dtype as observation_dtype_of
from pz_faultyrobots.faults import FaultInjector, FaultTarget, check_targets, parse_faults

__all__ = ["FaultyAntEnv", "PAPER_R1", "PAPER_R2"]

_COMMON_PAPER = {"ctrl_cost_weight": 0.0, "terminate_when_unhealthy": False, "max_cycles": 100}
#: Report 001's reward setting R1 (Ant-v4 ``use_contact_forces=True``) in v5 terms.
PAPER_R1 = types.MappingProxyType(
    {"include_cfrc_ext_in_observation": True, "contact_cost_weight": 5e-4, "healthy_reward": 1.0, **_COMMON_PAPER}
)
#: Report 001's reward setting R2 (no contact forces, ``healthy_reward=0.1``) in v5 terms.
PAPER_R2 = types.MappingProxyType(
    {"include_cfrc_ext_in_observation": False, "contact_cost_weight": 0.0, "healthy_reward": 0.1, **_COMMON_PAPER}
)

_DEFAULT_CAMERA = {"distance": 4.0, "elevation": -20.0, "azimuth": 90.0}
#: ``default_camera_config`` keys -> (low, high) of their numbers (metres, degrees).
_CAMERA_BOUNDS = {"distance": (0.0, 1000.0), "elevation": (-360.0, 360.0), "azimuth": (-360.0, 360.0),
                  "lookat": (-1e6, 1e6)}


def _check_camera_config(config) -> dict:
    """``default_camera_config``: ``None`` or a dict of the tracking camera's settings, checked
    (``trackbodyid``'s range is checked against the model once it is compiled)."""
    if config is None:
        return {}
    valid = sorted((*_CAMERA_BOUNDS, "trackbodyid"))
    if not isinstance(config, dict):
        raise TypeError(f"default_camera_config must be None or a dict with keys among {valid}, got "
                        f"{shown(config)} ({type(config).__name__})")
    unknown = [key for key in config if key not in valid]
    if unknown:
        raise ValueError(f"Unknown default_camera_config keys {shown(unknown)}; valid: {valid}")
    checked = {}
    for key, value in config.items():
        name = f"default_camera_config[{key!r}]"
        if key == "trackbodyid":
            if not is_int(value):
                raise TypeError(f"{name} must be an int body index in [0, nbody), got {shown(value)}")
            checked[key] = int(value)
        elif key == "lookat":
            try:
                shape = None if isinstance(value, (str, bytes, dict)) else np.shape(value)
            except ValueError:  # ragged
                shape = None
            if shape != (3,):
                raise ValueError(f"{name} must be 3 finite numbers (x, y, z) in [-1e6, 1e6], got {shown(value)}")
            checked[key] = np.array([check_real(name, v, *_CAMERA_BOUNDS[key]) for v in value])
        else:
            low, high = _CAMERA_BOUNDS[key]
            checked[key] = check_real(name, value, low, high, low_open=key == "distance")
    return checked


class FaultyAntEnv(FaultyParallelEnv):
    """The faulty ant as a PettingZoo ``ParallelEnv``; the module docstring is its documentation."""

    metadata = {
        "name": "faulty_ant_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "is_parallelizable": True,
    }
    _RUNTIME_ATTRS = FaultyParallelEnv._RUNTIME_ATTRS + ("_state",)  # what a pickled copy carries

    def __init__(
        self,
        partition="4x2",
        obsk: int = 1,
        local_categories: list[list[str]] | None = None,
        global_categories: tuple[str, ...] = ("qpos", "qvel"),
        faults=None,
        fault_observation: bool = False,
        pad_observations: bool = False,
        observation_dtype="float64",
        max_cycles: int = 1000,
        render_mode: str | None = None,
        xml_file: str = "ant.xml",
        frame_skip: int = 5,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.5,
        contact_cost_weight: float = 5e-4,
        healthy_reward: float = 1.0,
        main_body: int | str = 1,
        terminate_when_unhealthy: bool = True,
        healthy_z_range: tuple[float, float] = (0.2, 1.0),
        contact_force_range: tuple[float, float] = (-1.0, 1.0),
        reset_noise_scale: float = 0.1,
        exclude_current_positions_from_observation: bool = True,
        include_cfrc_ext_in_observation: bool = True,
        width: int = 480,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict | None = None,
    ):
        ant_kwargs = dict(
            xml_file=xml_file,
            frame_skip=frame_skip,
            forward_reward_weight=forward_reward_weight,
            ctrl_cost_weight=ctrl_cost_weight,
            contact_cost_weight=contact_cost_weight,
            healthy_reward=healthy_reward,
            main_body=main_body,
            terminate_when_unhealthy=terminate_when_unhealthy,
            healthy_z_range=healthy_z_range,
            contact_force_range=contact_force_range,
            reset_noise_scale=reset_noise_scale,
            exclude_current_positions_from_observation=exclude_current_positions_from_observation,
            include_cfrc_ext_in_observation=include_cfrc_ext_in_observation,
        )
        EzPickle.__init__(
            self,
            partition=partition,
            obsk=obsk,
            local_categories=local_categories,
            global_categories=global_categories,
            faults=faults,
            fault_observation=fault_observation,
            pad_observations=pad_observations,
            observation_dtype=observation_dtype,
            max_cycles=max_cycles,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=default_camera_config,
            **ant_kwargs,
        )
        # -- every argument is checked before anything is built (the bounds: module docstring)
        self._init_common(max_cycles, render_mode, width, height)
        check_ant_kwargs(**ant_kwargs, width=width, height=height)
        self.obsk = check_int("obsk", obsk, 0, MAX_OBSK)
        if local_categories is None:
            local_categories = default_local_categories(self.obsk, include_cfrc_ext_in_observation)
        self.local_categories, self.global_categories = validate_categories(
            local_categories, global_categories, self.obsk, include_cfrc_ext_in_observation
        )
        self.fault_observation = check_bool("fault_observation", fault_observation)
        self.pad_observations = check_bool("pad_observations", pad_observations)
        self.observation_dtype = observation_dtype_of(observation_dtype)
        self.partition = resolve_partition(partition)
        self.possible_agents = [f"agent_{i}" for i in range(len(self.partition))]
        self.agent_actuators = dict(zip(self.possible_agents, self.partition))
        schedule = parse_faults(faults)
        check_targets(schedule, self._target_names())
        if camera_id is not None and not is_int(camera_id):
            raise TypeError(f"camera_id must be None or an int in [-1, ncam), got {shown(camera_id)} "
                            f"({type(camera_id).__name__})")
        check_optional_str("camera_name", camera_name)
        if camera_id is not None and camera_name is not None:
            raise ValueError("give camera_id or camera_name, not both")
        camera_config = _check_camera_config(default_camera_config)

        self.physics = AntPhysics(**ant_kwargs, width=width, height=height)
        physics = self.physics
        fps = int(np.round(1.0 / physics.dt))
        if fps != self.metadata["render_fps"]:
            self.metadata = {**self.metadata, "render_fps": fps}
        layout = AntLayout.from_model(
            physics.model, exclude_current_positions_from_observation, include_cfrc_ext_in_observation
        )
        self.layout = layout

        # -- agents, action and observation index tables (computed once) ------------------
        act_index = [
            np.array([layout.actuator_of_joint[j] for j in group], dtype=np.intp)
            for group in self.partition
        ]
        self._act_index = np.concatenate(act_index)  # agent-major action order -> ctrl index
        self._act_sizes = [len(group) for group in self.partition]
        n_readings = layout.obs_size
        self.agent_obs_index = {}
        tables = []
        for agent, group, ctrl_index in zip(self.possible_agents, self.partition, act_index):
            index = layout.agent_obs_index(group, self.obsk, self.local_categories, self.global_categories)
            self.agent_obs_index[agent] = index
            if self.fault_observation:  # health values live after the readings in the source
                index = np.concatenate((index, n_readings + ctrl_index))
            tables.append(index)
        self._pad_index = None
        if self.pad_observations:  # gather zeros from one slot past the readings (and health values)
            self._pad_index = n_readings + (len(physics.ctrl_low) if self.fault_observation else 0)
            width = max(len(t) for t in tables)
            tables = [np.concatenate((t, np.full(width - len(t), self._pad_index, dtype=np.intp))) for t in tables]
        sizes = {len(t) for t in tables}
        if len(sizes) == 1:  # homogeneous agents: one 2-D gather, rows are the observations
            self._obs_table = np.stack(tables)
            self._obs_slices = None
        else:
            self._obs_table = np.concatenate(tables)
            ends = np.cumsum([len(t) for t in tables])
            self._obs_slices = [slice(int(e - len(t)), int(e)) for t, e in zip(tables, ends)]
        self._mask_index = act_index

        self.observation_spaces = {
            agent: gymnasium.spaces.Box(-np.inf, np.inf, shape=(len(t),), dtype=self.observation_dtype)
            for agent, t in zip(self.possible_agents, tables)
        }
        #: Agents of the same kind (actuator kinds and spaces), e.g. 8x1's hips and ankles: the
        #: group maps of TorchRL and BenchMARL.
        self.agent_groups = agent_groups_of({
            agent: ("_".join(dict.fromkeys(name.split("_")[0] for name in group)),
                    (self.observation_spaces[agent].shape, len(group)))
            for agent, group in zip(self.possible_agents, self.partition)})
        low = physics.ctrl_low.astype(np.float32)
        high = physics.ctrl_high.astype(np.float32)
        self.action_spaces = {
            agent: gymnasium.spaces.Box(low[idx], high[idx], dtype=np.float32)
            for agent, idx in zip(self.possible_agents, act_index)
        }
        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(n_readings,), dtype=self.observation_dtype)

        # -- faults -------------------------------------------------------------------------
        self.injector = FaultInjector(
            self._fault_targets(act_index), physics.ctrl_low, physics.ctrl_high, schedule
        )
        self.injector.bind_model(physics.model)

        self._state = np.zeros(n_readings)
        model = physics.model
        if camera_name is not None:
            camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
            if camera_id < 0:
                names = [model.camera(i).name for i in range(model.ncam)]
                raise ValueError(f"Unknown camera_name {shown(camera_name)}; cameras: {names}")
        if camera_id is not None and not -1 <= camera_id < model.ncam:
            raise ValueError(f"camera_id must be None or an int in [-1, {model.ncam}) (the model's cameras; "
                             f"-1: the tracking camera), got {shown(camera_id)}")
        self._camera_id = None if camera_id is None or camera_id == -1 else int(camera_id)
        track = camera_config.get("trackbodyid")
        if track is not None and not 0 <= track < model.nbody:  # MuJoCo aborts the process on -1
            raise ValueError(f"default_camera_config['trackbodyid'] must be an int in [0, {model.nbody}) "
                             f"(a body of the model), got {shown(track)}")
        self._camera_config = {**_DEFAULT_CAMERA, **camera_config}

    # -- fault targets ---------------------------------------------------------------------
    def _target_names(self) -> list[str]:
        """The fault target names, in the order of :meth:`_fault_targets` (known before the model)."""
        names = [name for leg in LEGS for name in leg[:2]]
        names += [joint for leg in LEGS for joint in leg[2:4]]
        return names + list(self.agent_actuators)

    def _fault_targets(self, act_index) -> dict[str, FaultTarget]:
        layout, model = self.layout, self.physics.model

        def target(joints):
            actuators = np.array(sorted(layout.actuator_of_joint[j] for j in joints), dtype=np.intp)
            readings = np.unique(np.concatenate([layout.joint_readings(j) for j in joints]))
            return FaultTarget(actuators=actuators, readings=readings, **model_parts(model, joints))

        targets = {}
        for leg, xml_name, hip, ankle, _where in LEGS:
            targets[leg] = targets[xml_name] = target((hip, ankle))
        for leg in LEGS:
            for joint in leg[2:4]:
                targets[joint] = target((joint,))
        for agent, group in self.agent_actuators.items():
            targets[agent] = target(group)
        return targets

    # -- PettingZoo API --------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode. ``seed`` seeds physics noise and faults; ``options`` is unused."""
        self._begin_episode(seed)
        self.physics.reset(self._np_random)
        self._state = self.physics.observation()
        observations = self._observe(self._state)
        infos = self._infos(self.physics.reset_terms(), 0.0)
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(self, actions: dict):
        """Apply every agent's action for one control step (``frame_skip`` physics steps)."""
        self._check_running()
        command = self._command(actions)
        t = self._t
        applied = self.injector.apply_controls(command, t)
        state, reward, terms, unhealthy, unstable = self.physics.step(applied)
        self._t = t = t + 1
        self.injector.apply_physics(t)
        if unstable:  # a reward computed from a blown-up state means nothing: 0, as its terms
            state = np.nan_to_num(state, nan=0.0, posinf=0.0, neginf=0.0)
            reward = 0.0
            terms = {k: 0.0 if k.startswith("reward_") or not np.isfinite(v) else v for k, v in terms.items()}
        self._state = state
        terminated = unstable or (unhealthy and self.physics.terminate_when_unhealthy)
        truncated = t >= self._max_cycles
        observations = self._observe(state)
        infos = self._infos(terms, 1.0 if unstable else 0.0)
        agents = self.agents
        rewards = dict.fromkeys(agents, reward)
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        if terminated or truncated:
            self.end_reason = (
                "physics_unstable" if unstable else "unhealthy" if terminated else "max_cycles"
            )
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _command(self, actions) -> np.ndarray:
        """Validate the actions dict and lay it out in ``data.ctrl`` order, clipped."""
        parts = self._check_actions(actions)
        flat = []
        for agent, part, size in zip(self.possible_agents, parts, self._act_sizes):
            if type(part) is not np.ndarray or part.dtype.kind not in "fiu":  # real arrays: the usual case
                part = self._real_array(agent, part)
            if part.shape != (size,):
                raise ValueError(f"action of {agent} must have shape ({size},), got {part.shape}")
            flat.append(part)
        joint = np.concatenate(flat, dtype=np.float64)
        if not np.isfinite(joint).all():
            bad = [a for a, p in zip(self.possible_agents, flat) if not np.isfinite(p).all()]
            raise ValueError(f"actions of {bad} contain NaN or inf")
        command = np.empty_like(joint)
        command[self._act_index] = joint
        physics = self.physics
        np.minimum(command, physics.ctrl_high, out=command)
        np.maximum(command, physics.ctrl_low, out=command)
        return command

    def _observe(self, state: np.ndarray) -> dict:
        readings = self.injector.apply_readings(state, self._t)
        self._readings = readings  # what the sensors read (the one-agent Gymnasium env's observation)
        if self.fault_observation:
            _, health = self.injector.mask_and_health(self._t)
            readings = np.concatenate((readings, health))
        if self._pad_index is not None:
            readings = np.append(readings, 0.0)
        gathered = readings[self._obs_table]
        if self.observation_dtype != gathered.dtype:
            gathered = gathered.astype(self.observation_dtype)
        if self._obs_slices is None:
            return dict(zip(self.possible_agents, gathered))
        return {a: gathered[s] for a, s in zip(self.possible_agents, self._obs_slices)}

    def _infos(self, terms: dict, unstable: float) -> dict:
        mask = self._fault_mask()
        terms["physics_unstable"] = unstable
        return {
            agent: {**terms, "fault_mask": mask[index]}
            for agent, index in zip(self.possible_agents, self._mask_index)
        }

    def state(self) -> np.ndarray:
        """The true global state: the Ant-v5 observation, never touched by sensor faults (in
        ``observation_dtype``)."""
        return self._state.astype(self.observation_dtype)

    # -- rendering -------------------------------------------------------------------------
    def _render_camera(self):
        return self._camera_id if self._camera_id is not None else self._tracking_camera()

    def _tracking_camera(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = self.physics.main_body or 1
        for key, value in self._camera_config.items():
            if key == "lookat":
                camera.lookat[:] = value
            else:
                setattr(camera, key, value)
        return camera
