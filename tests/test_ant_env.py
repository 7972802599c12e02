"""Creation, registry, boundaries and error messages of the faulty ant."""

import subprocess
import sys

import numpy as np
import pettingzoo
import pytest

import pz_faultyrobots
from pz_faultyrobots import faulty_ant_v0
from pz_faultyrobots.ant import PAPER_R1, PAPER_R2, FaultyAntEnv


def test_import_is_light():
    code = (
        "import sys, pz_faultyrobots; "
        "print(sorted(m for m in ('torch', 'stable_baselines3', 'mujoco') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_registered_in_pettingzoo():
    par = pettingzoo.make("parallel", "faultyrobots/faulty_ant-v0", partition="2x4")
    assert isinstance(par, FaultyAntEnv) and par.max_num_agents == 2
    aec = pettingzoo.make("aec", "faultyrobots/faulty_ant-v0", partition="8x1")
    assert len(aec.possible_agents) == 8
    assert isinstance(aec.unwrapped, FaultyAntEnv)


@pytest.mark.parametrize("env_id", ["faulty_ant-v0", "faulty_ant_v0", "faultyrobots/faulty_ant-v0"])
def test_make_accepts_short_and_full_ids(env_id):
    env = pz_faultyrobots.make(env_id, partition="4x2")
    assert env.possible_agents == ["agent_0", "agent_1", "agent_2", "agent_3"]


def test_make_unknown_id_lists_registered():
    with pytest.raises(ValueError, match="faultyrobots/faulty_ant-v0"):
        pz_faultyrobots.make("faulty_cheetah-v0")


def test_pprint_registry(capsys):
    pz_faultyrobots.pprint_registry()
    out = capsys.readouterr().out
    assert "faultyrobots/faulty_ant-v0" in out and "faultyrobots/soccer_twos-v0" in out


def test_metadata_and_simulator_access():
    env = faulty_ant_v0.parallel_env()
    assert env.metadata["name"] == "faulty_ant_v0"
    assert env.metadata["render_fps"] == 20
    assert env.metadata["is_parallelizable"]
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"}
    assert env.unwrapped is env
    assert env.model.nu == 8 and env.data.qpos.shape == (15,)
    assert env.state_space.shape == (105,)
    assert faulty_ant_v0.parallel_env(**PAPER_R2).state_space.shape == (27,)
    assert "front left" in faulty_ant_v0.__doc__


def test_paper_presets():
    assert dict(PAPER_R1) == dict(
        include_cfrc_ext_in_observation=True, contact_cost_weight=5e-4, healthy_reward=1.0,
        ctrl_cost_weight=0.0, terminate_when_unhealthy=False, max_cycles=100,
    )
    assert dict(PAPER_R2) == dict(
        include_cfrc_ext_in_observation=False, contact_cost_weight=0.0, healthy_reward=0.1,
        ctrl_cost_weight=0.0, terminate_when_unhealthy=False, max_cycles=100,
    )
    env = faulty_ant_v0.parallel_env(**PAPER_R2)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terms, truncs, _ = env.step({a: np.ones(2) for a in env.agents})
        steps += 1
    assert steps == 100 and truncs["agent_0"] and not terms["agent_0"]
    assert env.end_reason == "max_cycles"


def test_leg_table_matches_geometry():
    """The docstring's leg positions come from the model: forward is +x, left is +y."""
    env = faulty_ant_v0.parallel_env()
    env.reset(seed=0)
    env.data.qpos[:] = env.physics.init_qpos
    import mujoco

    mujoco.mj_forward(env.model, env.data)
    quadrant = {}
    for leg, root, hip, _ankle, where in pz_faultyrobots.ant.LEGS:
        x, y = env.data.body(f"aux_{leg[-1]}").xpos[:2]
        quadrant[leg] = ("front" if x > 0 else "back") + " " + ("left" if y > 0 else "right")
        assert quadrant[leg] == where, (leg, root)
    assert quadrant["leg_2"] == "back left"  # the XML calls it front_right_leg


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(partition="3x3"), ValueError, "valid partitions: 2x4, 2x4d, 4x2, 8x1"),
        (dict(partition=[["hip_1"], ["hip_1"]]), ValueError, "exactly once"),
        (dict(partition=[["knee_1"]]), ValueError, "valid actuators: hip_1"),
        (dict(partition=[["hip_1", "ankle_1"], []]), ValueError, "no actuator"),
        (dict(obsk=-1), ValueError, "obsk"),
        (dict(local_categories=[["qpos", "torque"], ["qpos"]]), ValueError, "valid: qpos, qvel, cfrc_ext"),
        (dict(local_categories=[["qpos"]]), ValueError, "one list per depth"),
        (dict(global_categories=("cinert",)), ValueError, "valid: qpos, qvel"),
        (dict(include_cfrc_ext_in_observation=False, local_categories=[["cfrc_ext"], ["qpos"]]), ValueError,
         "include_cfrc_ext_in_observation"),
        (dict(render_mode="ansi"), ValueError, "valid: None, 'human', 'rgb_array'"),
        (dict(max_cycles=0), ValueError, "max_cycles"),
        (dict(faults=["dead(leg_5)"]), ValueError, "valid targets"),
        (dict(faults=["melt(leg_1)"]), ValueError, "valid kinds"),
        (dict(faults=["weak(leg_1, magnitude=2)"]), ValueError, r"\[0, 1\]"),
        (dict(main_body="head"), ValueError, "Unknown main_body"),
        (dict(xml_file="no_such.xml"), ValueError, "not found"),
        (dict(camera_name="nope"), ValueError, "cameras"),
        (dict(camera_id=7), ValueError, "camera_id"),
        (dict(default_camera_config={"zoom": 2.0}), ValueError, "valid: "),
        (dict(frame_skip=0), ValueError, "frame_skip"),
        (dict(healthy_z_range=(1.0, 0.2)), ValueError, "low <= high"),
    ],
)
def test_bad_construction_arguments(kwargs, error, message):
    with pytest.raises(error, match=message):
        faulty_ant_v0.parallel_env(**kwargs)


def test_step_before_reset_and_after_end():
    env = faulty_ant_v0.parallel_env(max_cycles=2)
    actions = {a: np.zeros(2) for a in env.possible_agents}
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(actions)
    env.reset(seed=0)
    env.step(actions)
    env.step(actions)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(actions)


@pytest.mark.parametrize(
    "change, error, message",
    [
        (lambda a: a.pop("agent_2"), ValueError, r"missing agents \['agent_2'\]"),
        (lambda a: a.update(agent_9=np.zeros(2)), ValueError, "unknown agents"),
        (lambda a: a.update(agent_1=np.zeros(3)), ValueError, r"shape \(2,\)"),
        (lambda a: a.update(agent_1=np.zeros((2, 1))), ValueError, r"shape \(2,\)"),
        (lambda a: a.update(agent_0=np.array([np.nan, 0.0])), ValueError, "NaN or inf"),
        (lambda a: a.update(agent_3=np.array([0.0, np.inf])), ValueError, "NaN or inf"),
    ],
)
def test_bad_actions(change, error, message):
    env = faulty_ant_v0.parallel_env()
    env.reset(seed=0)
    actions = {a: np.zeros(2) for a in env.possible_agents}
    change(actions)
    with pytest.raises(error, match=message):
        env.step(actions)


def test_actions_must_be_a_dict():
    env = faulty_ant_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(TypeError, match="dict"):
        env.step(np.zeros(8))


def test_out_of_range_actions_are_clipped():
    env = faulty_ant_v0.parallel_env()
    env.reset(seed=0)
    env.step({"agent_0": np.array([5.0, -3.0]), "agent_1": np.array([0.5, 1.0]),
              "agent_2": np.array([-1.0, 0.0]), "agent_3": np.array([2.0, -0.25])})
    # data.ctrl is in the XML's actuator order: hip_4, ankle_4, hip_1, ankle_1, hip_2, ...
    np.testing.assert_array_equal(env.data.ctrl, [1.0, -0.25, 1.0, -1.0, 0.5, 1.0, -1.0, 0.0])


def test_physics_blow_up_ends_the_episode_with_a_flag():
    env = faulty_ant_v0.parallel_env(terminate_when_unhealthy=False)
    env.reset(seed=0)
    env.data.qvel[:] = 1e30
    obs, rewards, terms, _, infos = env.step({a: np.zeros(2) for a in env.possible_agents})
    assert all(terms.values())
    assert infos["agent_0"]["physics_unstable"] == 1.0
    assert env.end_reason == "physics_unstable"
    assert all(np.isfinite(o).all() for o in obs.values())
    assert all(np.isfinite(r) for r in rewards.values())
    assert np.isfinite(env.state()).all()


def test_unhealthy_termination_reason():
    env = faulty_ant_v0.parallel_env(healthy_z_range=(0.2, 0.3))
    env.reset(seed=0)
    _, _, terms, _, infos = env.step({a: np.zeros(2) for a in env.possible_agents})
    assert all(terms.values()) and env.end_reason == "unhealthy"
    assert infos["agent_0"]["physics_unstable"] == 0.0
    assert infos["agent_0"]["reward_survive"] == 0.0


@pytest.mark.parametrize("camera", [dict(camera_name="track"), dict(camera_id=0), dict(default_camera_config={"distance": 8.0})])
def test_render_cameras(camera):
    env = faulty_ant_v0.parallel_env(render_mode="rgb_array", width=80, height=60, **camera)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (60, 80, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
