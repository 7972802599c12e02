"""Every argument of ``make`` (both envs) and of ``Fault`` is bounded (issue 30).

A wrong type raises ``TypeError``, a value out of range ``ValueError``, before anything is built
(before MuJoCo compiles a model), with a message that names the argument and what it accepts;
the boundary values themselves are accepted and kept as given.
"""

import math

import mujoco
import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots import Fault
from pz_faultyrobots.arguments import shown

ANT, SOCCER = "faulty_ant-v0", "soccer_twos-v0"
COUNT = r"\[0, 2\*\*63-1\]"
INF, NAN = math.inf, math.nan

# (env, kwargs, exception, pattern the message must match: the argument and its range/choices)
MAKE_CASES = [
    # the reviewer's cases
    (ANT, dict(xml_file=3.0), TypeError, r"xml_file must be a str"),
    (ANT, dict(width=INF), TypeError, r"width must be an int in \[1, 8192\]"),
    (ANT, dict(frame_skip=2**63), ValueError, r"frame_skip must be an int in \[1, 1000\]"),
    (ANT, dict(frame_skip=10**6), ValueError, r"frame_skip must be an int in \[1, 1000\]"),
    (ANT, dict(reset_noise_scale=-1), ValueError, r"reset_noise_scale must be a finite number in \[0, 10\]"),
    (ANT, dict(reset_noise_scale=1e308), ValueError, r"reset_noise_scale must be a finite number in \[0, 10\]"),
    (ANT, dict(obsk=10**6), ValueError, r"obsk must be an int in \[0, 3\]"),
    (SOCCER, dict(frame_stack=10**9), ValueError, r"frame_stack must be an int in \[1, 100\]"),
    (ANT, dict(max_cycles=-1), ValueError, r"max_cycles must be an int in \[1, 2\*\*63-1\]"),
    (SOCCER, dict(max_cycles=-1), ValueError, r"max_cycles must be an int in \[1, 2\*\*63-1\]"),
    # one (or more) per argument of the faulty ant
    (ANT, dict(partition=3), TypeError, r"partition must be one of 2x4, 2x4d, 4x2, 8x1 or a list of lists"),
    (ANT, dict(partition=["hip_1", "ankle_1"]), TypeError, r"partition must be one of .*each agent's list"),
    (ANT, dict(partition="3x3"), ValueError, r"partition '3x3'; valid partitions: 2x4, 2x4d, 4x2, 8x1"),
    (ANT, dict(obsk=1.0), TypeError, r"obsk must be an int in \[0, 3\]"),
    (ANT, dict(obsk=4), ValueError, r"obsk must be an int in \[0, 3\]"),
    (ANT, dict(local_categories=3), TypeError, r"local_categories must be a list of obsk \+ 1 lists"),
    (ANT, dict(local_categories=[[1], [2]]), TypeError, r"local_categories must be a list .*qpos, qvel, cfrc_ext"),
    (ANT, dict(global_categories=3), TypeError, r"global_categories must be a list or tuple .*qpos, qvel"),
    (ANT, dict(global_categories=["qacc"]), ValueError, r"global_categories; valid: qpos, qvel"),
    (ANT, dict(faults=3), TypeError, r"faults must be None, a Fault, a fault string or a list"),
    (ANT, dict(faults="dead(leg_9)"), ValueError, r"fault target 'leg_9'.*valid targets: leg_1"),
    (ANT, dict(faults=[f"dead(leg_1, end_episode={'9' * 5000})"]), ValueError, r"end_episode must be an int in " + COUNT),
    (ANT, dict(fault_observation="yes"), TypeError, r"fault_observation must be True or False"),
    (ANT, dict(pad_observations=1), TypeError, r"pad_observations must be True or False"),
    (ANT, dict(observation_dtype=None), TypeError, r"observation_dtype .*valid: float32, float64"),
    (ANT, dict(observation_dtype="float16"), ValueError, r"observation_dtype 'float16'; valid: float32, float64"),
    (ANT, dict(max_cycles=1.5), TypeError, r"max_cycles must be an int in \[1, 2\*\*63-1\]"),
    (ANT, dict(max_cycles=2**63), ValueError, r"max_cycles must be an int in \[1, 2\*\*63-1\]"),
    (ANT, dict(render_mode=3), TypeError, r"render_mode must be None or a str, one of human, rgb_array"),
    (ANT, dict(xml_file="/dev/zero"), ValueError, r"xml_file '/dev/zero' is not a regular file"),
    (ANT, dict(xml_file=""), ValueError, r"xml_file must name an MJCF file"),
    (ANT, dict(frame_skip=True), TypeError, r"frame_skip must be an int in \[1, 1000\]"),
    (ANT, dict(forward_reward_weight=INF), ValueError, r"forward_reward_weight must be a finite number in \[-1e6, 1e6\]"),
    (ANT, dict(ctrl_cost_weight="0.5"), TypeError, r"ctrl_cost_weight must be a number in \[-1e6, 1e6\]"),
    (ANT, dict(contact_cost_weight=1e7), ValueError, r"contact_cost_weight must be a finite number in \[-1e6, 1e6\]"),
    (ANT, dict(healthy_reward=NAN), ValueError, r"healthy_reward must be a finite number in \[-1e6, 1e6\]"),
    (ANT, dict(main_body=1.5), TypeError, r"main_body must be a body name \(str\) or an int body index in \[0, nbody\)"),
    (ANT, dict(terminate_when_unhealthy="False"), TypeError, r"terminate_when_unhealthy must be True or False"),
    (ANT, dict(healthy_z_range="ab"), TypeError, r"healthy_z_range must be \(low, high\).*low <= high"),
    (ANT, dict(healthy_z_range=(1.0, 0.2)), ValueError, r"healthy_z_range must be \(low, high\).*low <= high"),
    (ANT, dict(contact_force_range=(NAN, 1.0)), ValueError, r"contact_force_range must be \(low, high\).*no NaN"),
    (ANT, dict(contact_force_range=(-1.0, 0.0, 1.0)), ValueError, r"contact_force_range must be \(low, high\)"),
    (ANT, dict(reset_noise_scale=NAN), ValueError, r"reset_noise_scale must be a finite number in \[0, 10\]"),
    (ANT, dict(exclude_current_positions_from_observation=1), TypeError,
     r"exclude_current_positions_from_observation must be True or False"),
    (ANT, dict(include_cfrc_ext_in_observation=None), TypeError, r"include_cfrc_ext_in_observation must be True or False"),
    (ANT, dict(width=0), ValueError, r"width must be an int in \[1, 8192\]"),
    (ANT, dict(width=480.7), TypeError, r"width must be an int in \[1, 8192\]"),
    (ANT, dict(height=8193), ValueError, r"height must be an int in \[1, 8192\]"),
    (ANT, dict(camera_id=0.5), TypeError, r"camera_id must be None or an int in \[-1, ncam\)"),
    (ANT, dict(camera_name=3), TypeError, r"camera_name must be None or a str"),
    (ANT, dict(camera_id=0, camera_name="track"), ValueError, r"camera_id or camera_name, not both"),
    (ANT, dict(default_camera_config=[]), TypeError, r"default_camera_config must be None or a dict"),
    (ANT, dict(default_camera_config={"zoom": 2}), ValueError, r"default_camera_config keys \['zoom'\]; valid: "),
    (ANT, dict(default_camera_config={"distance": NAN}), ValueError,
     r"default_camera_config\['distance'\] must be a finite number in \(0, 1000\]"),
    (ANT, dict(default_camera_config={"elevation": "up"}), TypeError,
     r"default_camera_config\['elevation'\] must be a number in \[-360, 360\]"),
    (ANT, dict(default_camera_config={"lookat": [1, 2]}), ValueError,
     r"default_camera_config\['lookat'\] must be 3 finite numbers"),
    (ANT, dict(default_camera_config={"trackbodyid": 1.5}), TypeError,
     r"default_camera_config\['trackbodyid'\] must be an int body index in \[0, nbody\)"),
    (ANT, dict(bogus=1), TypeError, r"takes no argument 'bogus'; valid: partition, obsk"),
    # one (or more) per argument of soccer twos
    (SOCCER, dict(action_type=3), TypeError, r"action_type must be a str, one of: discrete, discrete_flat, continuous"),
    (SOCCER, dict(obs_type=[]), TypeError, r"obs_type must be a str, one of: rays, vector"),
    (SOCCER, dict(reward_mode="sparse"), ValueError, r"reward_mode 'sparse'; valid: roles, team"),
    (SOCCER, dict(frame_stack=2.0), TypeError, r"frame_stack must be an int in \[1, 100\]"),
    (SOCCER, dict(frame_stack=101), ValueError, r"frame_stack must be an int in \[1, 100\]"),
    (SOCCER, dict(shaping=3), TypeError, r"shaping must be a shaping term or a list/tuple .*valid: ball_seen"),
    (SOCCER, dict(shaping=None), TypeError, r"shaping must be a shaping term"),
    (SOCCER, dict(shaping_roles=[3]), TypeError, r"shaping_roles holds roles \(str; valid: striker, goalie\)"),
    (SOCCER, dict(shaping_weights=[]), TypeError, r"shaping_weights must be None or a dict"),
    (SOCCER, dict(shaping_weights={"ball_to_goal": 1e7}), ValueError,
     r"shaping_weights\['ball_to_goal'\].*must be a finite number in \[-1e6, 1e6\]"),
    (SOCCER, dict(shaping_weights={"guard_goal": {"goalie": True}}), TypeError,
     r"shaping_weights\['guard_goal'\]\['goalie'\].*must be a number in \[-1e6, 1e6\]"),
    (SOCCER, dict(terminate_on_goal=1), TypeError, r"terminate_on_goal must be True or False"),
    (SOCCER, dict(kickoff_jitter=2.5), ValueError, r"kickoff_jitter must be a finite number in \[0, 2\]"),
    (SOCCER, dict(kickoff_jitter=True), TypeError, r"kickoff_jitter must be a number in \[0, 2\]"),
    (SOCCER, dict(kick_speed=101), ValueError, r"kick_speed must be a finite number in \[0, 100\] m/s"),
    (SOCCER, dict(kick_speed=10**5000), ValueError, r"kick_speed must be a finite number in \[0, 100\] m/s, got an integer"),
    (SOCCER, dict(ray_length=0.05), ValueError, r"ray_length must be a finite number in \[0.1, 100\] m"),
    (SOCCER, dict(ray_length="20"), TypeError, r"ray_length must be a number in \[0.1, 100\] m"),
    (SOCCER, dict(faults=["dead(blue_keeper)"]), ValueError, r"fault target 'blue_keeper'.*valid targets: blue_striker"),
    (SOCCER, dict(faults={"dead(blue)": 1}), TypeError, r"faults must be None, a Fault, a fault string or a list"),
    (SOCCER, dict(fault_observation="no"), TypeError, r"fault_observation must be True or False"),
    (SOCCER, dict(observation_dtype=3), TypeError, r"observation_dtype .*valid: float32, float64"),
    (SOCCER, dict(vector_scale=1), TypeError, r"vector_scale must be True or False"),
    (SOCCER, dict(render_mode="ansi"), ValueError, r"render_mode 'ansi'; valid: None, 'human', 'rgb_array'"),
    (SOCCER, dict(width=INF), TypeError, r"width must be an int in \[1, 8192\]"),
    (SOCCER, dict(height=-1), ValueError, r"height must be an int in \[1, 8192\]"),
    (SOCCER, dict(camera=None), TypeError, r"camera must be a str, one of: broadcast, top"),
    (SOCCER, dict(camera="drone"), ValueError, r"camera 'drone'; valid: broadcast, top"),
]

# Checked against the compiled model (its bodies and cameras), still at construction.
MODEL_CASES = [
    (ANT, dict(main_body=14), ValueError, r"main_body index must be in \[0, 14\)"),
    (ANT, dict(main_body="head"), ValueError, r"Unknown main_body 'head'; bodies: "),
    (ANT, dict(camera_id=99), ValueError, r"camera_id must be None or an int in \[-1, \d+\)"),
    (ANT, dict(camera_name="nope"), ValueError, r"Unknown camera_name 'nope'; cameras: "),
    (ANT, dict(default_camera_config={"trackbodyid": -1}), ValueError,
     r"default_camera_config\['trackbodyid'\] must be an int in \[0, 14\)"),
    (ANT, dict(xml_file="/etc/hostname"), ValueError, r"xml_file '/etc/hostname' is not a MuJoCo model"),
    (ANT, dict(xml_file="humanoid.xml"), ValueError, r"xml_file: the MuJoCo model has no body named"),
]


def _id(case):
    env, kwargs, _, _ = case
    text = ", ".join(f"{k}={shown(v, 40)}" for k, v in kwargs.items())
    return f"{env.split('_')[0]}-{text}"


@pytest.fixture
def no_compiling(monkeypatch):
    """Compiling a MuJoCo model fails the test: the checks must come before it."""

    def compile_(*args, **kwargs):
        raise AssertionError("a MuJoCo model was compiled before the arguments were checked")

    monkeypatch.setattr(mujoco.MjModel, "from_xml_path", staticmethod(compile_))
    monkeypatch.setattr(mujoco.MjModel, "from_xml_string", staticmethod(compile_))


@pytest.mark.parametrize("case", MAKE_CASES, ids=_id)
def test_bad_make_arguments_raise_before_any_work(case, no_compiling):
    env_id, kwargs, error, pattern = case
    with pytest.raises(error, match=pattern):
        pz_faultyrobots.make(env_id, **kwargs)


@pytest.mark.parametrize("case", MODEL_CASES, ids=_id)
def test_bad_model_dependent_arguments(case):
    env_id, kwargs, error, pattern = case
    with pytest.raises(error, match=pattern):
        pz_faultyrobots.make(env_id, **kwargs)


def test_the_other_constructors_check_the_same():
    """The module shims and PettingZoo's registry build the same env, with the same checks."""
    import pettingzoo

    from pz_faultyrobots import faulty_ant_v0, soccer_twos_v0

    with pytest.raises(ValueError, match=r"obsk must be an int in \[0, 3\]"):
        faulty_ant_v0.parallel_env(obsk=10**6)
    with pytest.raises(ValueError, match=r"frame_stack must be an int in \[1, 100\]"):
        soccer_twos_v0.env(frame_stack=10**9)
    with pytest.raises(ValueError, match=r"reset_noise_scale must be a finite number in \[0, 10\]"):
        pettingzoo.make("parallel", "faultyrobots/faulty_ant-v0", reset_noise_scale=-1)


# -- the boundary values are accepted and kept ---------------------------------------------------
def _kept(env, name):
    physics = env.physics
    return {
        "width": env._width, "height": env._height, "frame_skip": getattr(physics, "frame_skip", None),
        "reset_noise_scale": getattr(physics, "reset_noise_scale", None),
        "forward_reward_weight": getattr(physics, "forward_reward_weight", None),
        "ctrl_cost_weight": getattr(physics, "ctrl_cost_weight", None),
        "healthy_z_range": getattr(physics, "healthy_z_range", None),
        "contact_force_range": getattr(physics, "contact_force_range", None),
        "main_body": getattr(physics, "main_body", None),
        "kick_speed": getattr(physics, "kick_speed", None), "ray_length": getattr(physics, "ray_length", None),
    }.get(name, getattr(env, name, None))


BOUNDARIES = [
    (ANT, "obsk", 0), (ANT, "obsk", 3), (ANT, "frame_skip", 1), (ANT, "frame_skip", 1000),
    (ANT, "max_cycles", 1), (ANT, "max_cycles", 2**63 - 1), (ANT, "width", 1), (ANT, "height", 8192),
    (ANT, "reset_noise_scale", 0.0), (ANT, "reset_noise_scale", 10.0), (ANT, "forward_reward_weight", -1e6),
    (ANT, "ctrl_cost_weight", 1e6), (ANT, "healthy_z_range", (-INF, INF)), (ANT, "contact_force_range", (-INF, INF)),
    (ANT, "main_body", 0), (ANT, "main_body", 13), (ANT, "fault_observation", np.bool_(True)),
    (SOCCER, "frame_stack", 1), (SOCCER, "frame_stack", 100), (SOCCER, "kickoff_jitter", 0.0),
    (SOCCER, "kickoff_jitter", 2.0), (SOCCER, "kick_speed", 0.0), (SOCCER, "kick_speed", 100.0),
    (SOCCER, "ray_length", 0.1), (SOCCER, "ray_length", 100.0), (SOCCER, "max_cycles", 2**63 - 1),
    (SOCCER, "width", 8192), (SOCCER, "height", 1),
]


@pytest.mark.parametrize("env_id, name, value", BOUNDARIES, ids=lambda v: shown(v, 20))
def test_boundary_values_are_accepted_and_kept(env_id, name, value):
    env = pz_faultyrobots.make(env_id, **{name: value})
    kept = _kept(env, name)
    if isinstance(value, tuple):
        assert tuple(kept) == value
    else:
        assert kept == value and isinstance(kept, bool) == isinstance(value, (bool, np.bool_))
    observations, _ = env.reset(seed=0)
    if name != "frame_skip":  # (1000 physics steps a step: the construction is the point)
        _, rewards, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert all(np.isfinite(r) for r in rewards.values())
    assert all(np.isfinite(o).all() for o in observations.values())


def test_boundary_camera_settings_render():
    env = pz_faultyrobots.make(ANT, render_mode="rgb_array", width=16, height=12,
                               default_camera_config={"distance": 1000.0, "elevation": -360, "azimuth": 360,
                                                      "trackbodyid": 13, "lookat": (1e6, -1e6, 0)})
    env.reset(seed=0)
    assert env.render().shape == (12, 16, 3)
    env = pz_faultyrobots.make(ANT, render_mode="rgb_array", width=16, height=12, camera_id=-1)
    env.reset(seed=0)
    assert env.render().shape == (12, 16, 3)
    soccer = pz_faultyrobots.make(SOCCER, render_mode="rgb_array", width=1500, height=4)  # past the XML's 1280
    soccer.reset(seed=0)
    assert soccer.render().shape == (4, 1500, 3)


def test_largest_kickoff_jitter_keeps_every_body_on_the_pitch():
    env = pz_faultyrobots.make(SOCCER, kickoff_jitter=2.0)
    for seed in range(10):
        env.reset(seed=seed)
        players, ball = env.physics.players(), env.physics.ball()
        assert (np.abs(players[:, 0]) < 16.0 - 0.4).all() and (np.abs(players[:, 1]) < 8.0 - 0.4).all()
        assert abs(ball[0]) < 16.0 and abs(ball[1]) < 8.0 - 0.25


def test_max_cycles_minus_one_is_refused_not_replaced():
    """``pettingzoo.make`` reads ``max_cycles=-1`` as "the default"; ``pz_faultyrobots.make``
    passes every keyword to the env, which refuses it."""
    with pytest.raises(ValueError, match="max_cycles"):
        pz_faultyrobots.make(ANT, max_cycles=-1)
    assert pz_faultyrobots.make(SOCCER, max_cycles=7).max_cycles == 7


# -- Fault and fault strings ------------------------------------------------------------------
FAULT_CASES = [
    (dict(target="leg_1", end_episode=10**5000), ValueError, r"end_episode must be an int in " + COUNT),
    (dict(target="leg_1", start_episode=2**63), ValueError, r"start_episode must be an int in " + COUNT),
    (dict(target="leg_1", start_step=-1), ValueError, r"start_step must be an int in " + COUNT),
    (dict(target="leg_1", end_step=1.5), TypeError, r"end_step must be an int in " + COUNT + " or None"),
    (dict(target="leg_1", start_episode=True), TypeError, r"start_episode must be an int in " + COUNT),
    (dict(target=3), TypeError, r"target must be a str or a tuple of str"),
    (dict(target=["leg_1", 3]), TypeError, r"target names must be str identifiers"),
    (dict(target="leg_1", kind=3), TypeError, r"kind must be a str, one of: dead, stuck, weak"),
    (dict(target="leg_1", kind="melt"), ValueError, r"valid kinds: dead, stuck, weak"),
    (dict(target="leg_1", kind="weak", magnitude=True), TypeError, r"magnitude of 'weak' must be a number, a gain in \[0, 1\]"),
    (dict(target="leg_1", kind="weak", magnitude=10**5000), ValueError, r"magnitude of 'weak' \(a gain in \[0, 1\]\)"),
    (dict(target="leg_1", kind="delay", magnitude=1001), ValueError, r"magnitude of 'delay' is a whole number of steps in \[1, 1000\]"),
    (dict(target="leg_1", kind="noisy", magnitude=1e308), ValueError, r"magnitude of 'noisy' is a standard deviation in \(0, 100\]"),
    (dict(target="leg_1", kind="sensor_noise", magnitude="0.1"), TypeError, r"magnitude of 'sensor_noise' must be a number"),
    (dict(target="leg_1", probability="1"), TypeError, r"probability must be a number in \[0, 1\]"),
    (dict(target="leg_1", probability=10**5000), ValueError, r"probability must be a finite number in \[0, 1\]"),
    (dict(target="leg_1", probability=NAN), ValueError, r"probability must be a finite number in \[0, 1\]"),
]


@pytest.mark.parametrize("kwargs, error, pattern", FAULT_CASES, ids=lambda v: shown(v, 50))
def test_fault_bounds(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        Fault(**kwargs)


FAULT_TEXTS = [
    (f"dead(leg_1, end_episode={'9' * 5000})", r"end_episode must be an int in " + COUNT),
    (f"dead(leg_1, start_step={2**63})", r"start_step must be an int in " + COUNT),
    ("dead(leg_1, start_step=1.5)", r"start_step='1.5' is not an int; start_step is an int in " + COUNT),
    ("dead(leg_1, start_step=soon)", r"start_step='soon' is not a number"),
    ("weak(leg_1, magnitude=1e999)", r"magnitude of 'weak' .*must be a finite number"),
    ("delay(leg_1, magnitude=2.5)", r"magnitude of 'delay' is a whole number of steps in \[1, 1000\]"),
    ("dead(leg_1, probability=nan)", r"probability must be a finite number in \[0, 1\]"),
]


@pytest.mark.parametrize("text, pattern", FAULT_TEXTS, ids=lambda v: v[:40])
def test_fault_string_bounds(text, pattern):
    with pytest.raises(ValueError, match=pattern):
        Fault.parse(text)


@pytest.mark.parametrize("fault", [
    Fault("leg_1", start_episode=2**63 - 2, end_episode=2**63 - 1, start_step=0, end_step=2**63 - 1),
    Fault(("leg_1", "leg_4"), "weak", magnitude=0.0, start_step=2**63 - 2, probability=5e-324),
    Fault("hip_2", "weak", magnitude=1.0, probability=0.0),
    Fault("leg_1", "delay", magnitude=1000, end_step=10**18),
    Fault("leg_1", "delay", magnitude=np.int64(1)),
    # not a subnormal: a process that has trained (torch.set_flush_denormal) reads 5e-324 as 0
    Fault("leg_1", "noisy", magnitude=1e-300, start_episode=np.uint64(2**63 - 1)),
    Fault("leg_1", "sensor_noise", magnitude=100.0, probability=np.float32(0.3)),
])
def test_large_valid_faults_print_and_parse_back(fault):
    text = str(fault)
    assert Fault.parse(text) == fault
    assert str(Fault.parse(text)) == text


def test_negative_zero_is_zero():
    assert str(Fault("leg_1", "weak", magnitude=-0.0, probability=-0.0)) == "weak(leg_1, magnitude=0.0, probability=0.0)"
    env = pz_faultyrobots.make(ANT, reset_noise_scale=-0.0)
    env.reset(seed=0)  # NumPy's uniform(-0.0, 0.0) would refuse -0.0's bounds
