"""Physical perturbations (``mass``, ``friction``, ``damping``) against MuJoCo itself.

The reference is Gymnasium's Ant-v5 (which the healthy faulty ant equals bit for bit,
``test_ant_equivalence``) with its ``MjModel`` changed by hand at the same steps: the leg's bodies
found by name from the joints, ``body_subtreemass`` from ``mj_setConst`` on a copy, the healthy
values written back when the window ends. The faulty ant must then give the same states, and its
model the same fields, as an untouched env once the window is over.
"""

from __future__ import annotations

import copy
import pickle

import gymnasium
import mujoco
import numpy as np
import pytest
from conftest import random_actions

import pz_faultyrobots
from pz_faultyrobots.env_common import copy_data
from pz_faultyrobots.faults import MAX_FACTOR, MIN_FACTOR, Fault
from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv

FIELDS = ("body_mass", "body_inertia", "body_subtreemass", "dof_M0", "geom_friction", "geom_priority", "dof_damping")


def fields(model) -> dict:
    return {name: getattr(model, name).copy() for name in FIELDS}


def assert_fields_equal(model, expected: dict, what=""):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(model, name), expected[name], err_msg=f"{name} {what}")


def leg_bodies(model, joints) -> list[int]:
    """The bodies the joints move, by name: each joint's body and the bodies below it."""
    roots = [model.joint(j).bodyid[0] for j in joints]
    out = []
    for body in range(model.nbody):
        b = body
        while b > 0 and b not in roots:
            b = model.body(b).parentid[0]
        if b in roots:
            out.append(body)
    return out


def perturbed(model, healthy: dict, faults) -> dict:
    """The fields of ``model`` under ``faults`` (``(kind, joints, factor)``), changed by hand."""
    out = {name: value.copy() for name, value in healthy.items()}
    for kind, joints, factor in faults:
        bodies = leg_bodies(model, joints)
        if kind == "mass":
            out["body_mass"][bodies] *= factor
            out["body_inertia"][bodies] *= factor
        elif kind == "friction":
            geoms = [g for g in range(model.ngeom) if model.geom(g).bodyid[0] in bodies]
            out["geom_friction"][geoms] *= factor
            out["geom_priority"][geoms] = healthy["geom_priority"].max() + 1
        else:
            out["dof_damping"][[model.joint(j).dofadr[0] for j in joints]] *= factor
    if any(kind == "mass" for kind, _, _ in faults):  # what mj_setConst derives from the masses
        scratch = copy.deepcopy(model)
        scratch.body_mass[:], scratch.body_inertia[:] = out["body_mass"], out["body_inertia"]
        mujoco.mj_setConst(scratch, mujoco.MjData(scratch))
        out["body_subtreemass"], out["dof_M0"] = scratch.body_subtreemass.copy(), scratch.dof_M0.copy()
    return out


def global_action(env, actions):
    """The Ant-v5 action (``data.ctrl`` order) of the per-agent actions."""
    ctrl = np.zeros(env.model.nu)
    for agent, names in env.agent_actuators.items():
        ctrl[[env.layout.actuator_of_joint[name] for name in names]] = actions[agent]
    return ctrl


LEG_1 = ("hip_1", "ankle_1")


@pytest.mark.parametrize("schedule, by_hand", [
    (["mass(leg_1, magnitude=3)"], [("mass", LEG_1, 3.0)]),
    (["damping(hip_2, magnitude=8)"], [("damping", ("hip_2",), 8.0)]),
    (["mass(hip_4, magnitude=2.5)"], [("mass", ("hip_4",), 2.5)]),  # a hip moves the ankle below it too
    (["friction(leg_1, magnitude=0.3)"], [("friction", LEG_1, 0.3)]),
    (["mass(ankle_3, magnitude=0.2)", "mass(leg_3, magnitude=4)", "damping(agent_1)"],  # 4x2's agent_1: leg 2
     [("mass", ("ankle_3",), 0.2), ("mass", ("hip_3", "ankle_3"), 4.0), ("damping", ("hip_2", "ankle_2"), 5.0)]),
])
def test_matches_ant_v5_with_its_model_changed_by_hand(schedule, by_hand, rng):
    check_against_ant_v5(schedule, by_hand, rng)


def test_a_window_changes_the_steps_taken_inside_it(rng):
    """Active at time t: the step taken from t (as an actuator fault); healthy again from ``end_step``."""
    check_against_ant_v5(["mass(leg_2, magnitude=6, start_step=3, end_step=7)",
                          "damping(leg_2, magnitude=9, start_step=5, end_step=11)"],
                         [("mass", ("hip_2", "ankle_2"), 6.0, 3, 7), ("damping", ("hip_2", "ankle_2"), 9.0, 5, 11)],
                         rng)


def check_against_ant_v5(schedule, by_hand, rng):
    """The faulty ant under ``schedule`` against Ant-v5 whose model ``by_hand`` changes before
    each step: ``(kind, joints, factor[, start_step, end_step])``."""
    by_hand = [(*f, 0, None) if len(f) == 3 else f for f in by_hand]
    env = pz_faultyrobots.make("faulty_ant-v0", partition="4x2", max_cycles=60, faults=schedule)
    reference = gymnasium.make("Ant-v5", max_episode_steps=60)
    model = reference.unwrapped.model
    healthy = fields(model)

    def set_fields(t):
        target = perturbed(model, healthy, [f[:3] for f in by_hand if f[3] <= t and (f[4] is None or t < f[4])])
        for name, value in target.items():
            getattr(model, name)[:] = value
        return target

    target = set_fields(0)
    ref_obs, _ = reference.reset(seed=3)
    env.reset(seed=3)
    assert_fields_equal(env.model, target, "at reset")
    np.testing.assert_array_equal(env.state(), ref_obs)
    t_episode, marked = 0, 0.0
    for t in range(120):  # across a reset: the next episode is perturbed too
        actions = random_actions(env, rng)
        assert_fields_equal(env.model, set_fields(t_episode), f"before step {t}")
        ref_obs, ref_reward, ref_term, ref_trunc, _ = reference.step(global_action(env, actions))
        t_episode += 1
        _, rewards, _, _, infos = env.step(actions)
        np.testing.assert_array_equal(env.state(), ref_obs, err_msg=f"step {t}")
        if ref_term or ref_trunc:
            assert env.agents == []
            t_episode = 0
            set_fields(0)
            reference.reset()
            env.reset()
        marked += sum(info["fault_mask"].sum() for info in infos.values())
    assert marked > 0  # a physical fault marks its target in the fault mask


def test_a_slipperier_foot_slips_on_the_floor():
    """MuJoCo gives a contact the larger friction of its two geoms; the fault's foot contacts
    must take the foot's own (scaled) friction, below the floor's."""
    env = pz_faultyrobots.make("faulty_ant-v0", faults=["friction(leg_1, magnitude=0.2)"])
    model = env.model
    floor = model.geom("floor").id
    foot = model.geom("left_ankle_geom").id
    env.reset(seed=0)
    seen = []
    for _ in range(40):
        env.step({a: np.zeros(env.action_space(a).shape) for a in env.agents})
        data = env.data
        for i in range(data.ncon):
            pair = {data.contact[i].geom1, data.contact[i].geom2}
            if pair == {floor, foot}:
                seen.append(data.contact[i].friction.copy())
    assert seen, "the front-left foot never touched the floor"
    healthy_foot = pz_faultyrobots.make("faulty_ant-v0").model.geom_friction[foot]
    np.testing.assert_array_equal(healthy_foot, [1.0, 0.5, 0.5])  # Ant-v5's default geom friction
    for friction in seen:  # sliding, torsional, rolling (twice): the foot's, scaled
        np.testing.assert_allclose(friction[[0, 2, 3]], 0.2 * healthy_foot)
    assert seen[0][0] < model.geom_friction[floor][0]


def test_window_ends_and_the_model_is_healthy_again(rng):
    schedule = ["mass(leg_2, magnitude=5, start_step=3, end_step=9)", "friction(agent_0, start_step=4, end_step=9)",
                "damping(leg_4, magnitude=0.1, start_step=2, end_step=9)"]
    env = pz_faultyrobots.make("faulty_ant-v0", max_cycles=50, faults=schedule)
    untouched = pz_faultyrobots.make("faulty_ant-v0", max_cycles=50)
    healthy = fields(untouched.model)
    env.reset(seed=1)
    untouched.reset(seed=1)
    assert_fields_equal(env.model, healthy, "at reset (before the window)")
    for t in range(12):
        actions = random_actions(env, rng)
        if t == 5:  # inside every window: the fields differ
            assert env.model.body_mass[env.model.body("aux_2").id] == 5 * healthy["body_mass"][env.model.body("aux_2").id]
            assert (env.model.geom_priority > 0).any()
        env.step(actions)
    assert_fields_equal(env.model, healthy, "after the window")
    # the same state in the untouched env steps exactly as the faulted env from here on
    copy_data(untouched.data, untouched.model, env.data)
    untouched._t = env._t
    for _ in range(10):
        actions = random_actions(env, rng)
        env.step(actions)
        untouched.step(actions)
        np.testing.assert_array_equal(env.state(), untouched.state())


def test_episode_end_restores_and_the_next_episode_draws_again():
    env = pz_faultyrobots.make("faulty_ant-v0", max_cycles=5, faults=["mass(leg_1, end_episode=1)"])
    healthy = fields(pz_faultyrobots.make("faulty_ant-v0").model)
    env.reset(seed=0)
    assert not np.array_equal(env.model.body_mass, healthy["body_mass"])
    env.reset()
    assert_fields_equal(env.model, healthy, "episode 1")


def test_copies_and_pickles_carry_the_perturbed_model(rng):
    env = pz_faultyrobots.make("faulty_ant-v0", max_cycles=40, faults=["mass(leg_3, magnitude=4, start_step=2)",
                                                                        "friction(leg_1, end_step=6)"])
    env.reset(seed=2)
    for _ in range(4):
        env.step(random_actions(env, rng))
    for other in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        assert_fields_equal(other.model, fields(env.model), "copy")
        actions = [random_actions(env, rng) for _ in range(8)]
        original = copy.deepcopy(env)
        for a in actions:
            original.step(a)
            other.step(a)
            np.testing.assert_array_equal(original.state(), other.state())
        assert_fields_equal(other.model, fields(original.model), "copy, after the window")


def test_set_faults_takes_effect_now_and_a_refused_one_changes_nothing():
    env = pz_faultyrobots.make("faulty_ant-v0")
    healthy = fields(env.model)
    env.reset(seed=0)
    env.set_faults("damping(hip_1, magnitude=2)")
    assert env.model.dof_damping[env.model.joint("hip_1").dofadr[0]] == 2 * healthy["dof_damping"][6]
    before = fields(env.model)
    with pytest.raises(ValueError, match="Unknown fault target"):
        env.set_faults(["mass(leg_1)", "mass(leg_9)"])
    assert_fields_equal(env.model, before, "after a refused schedule")
    env.set_faults(None)
    assert_fields_equal(env.model, healthy, "after clearing")


def test_health_values_stay_one_under_a_physical_fault():
    env = pz_faultyrobots.make("faulty_ant-v0", faults=["mass(leg_1)"], fault_observation=True)
    observations, infos = env.reset(seed=0)
    assert infos["agent_0"]["fault_mask"].tolist() == [1.0, 1.0]
    assert observations["agent_0"][-2:].tolist() == [1.0, 1.0]  # the motors work


@pytest.mark.parametrize("text, error, match", [
    ("mass(leg_1, magnitude=0)", ValueError, r"factor in \[0.1, 10\]"),
    ("friction(leg_1, magnitude=10.5)", ValueError, r"factor in \[0.1, 10\]"),
    ("damping(leg_1, magnitude=-1)", ValueError, "factor"),
    ("mass(leg_1, magnitude=inf)", ValueError, "finite"),
])
def test_factors_are_bounded(text, error, match):
    with pytest.raises(error, match=match):
        Fault.parse(text)


def test_defaults_bounds_and_string_form():
    assert Fault("leg_1", "mass").magnitude == 2.0
    assert Fault("leg_1", "friction").magnitude == 0.5
    assert Fault("leg_1", "damping").magnitude == 5.0
    for value in (MIN_FACTOR, MAX_FACTOR):
        fault = Fault("leg_1", "mass", value)
        assert Fault.parse(str(fault)) == fault
    assert Fault.parse("friction(leg_2|leg_3, magnitude=0.3, start_step=4)").is_physical


def test_soccer_players_take_them_and_a_drive_has_no_body():
    env = SoccerTwosEnv(faults=["mass(blue_striker, magnitude=3)", "damping(purple, magnitude=2)"])
    healthy = fields(SoccerTwosEnv().model)
    env.reset(seed=0)
    model = env.model
    striker = model.body("blue_striker").id
    assert model.body_mass[striker] == 3 * healthy["body_mass"][striker]
    for player in ("purple_striker", "purple_goalie"):
        for axis in ("x", "y", "yaw"):
            dof = model.joint(f"{player}_{axis}").dofadr[0]
            assert model.dof_damping[dof] == 2 * healthy["dof_damping"][dof]
    others = [b for b in range(model.nbody) if b != striker]
    np.testing.assert_array_equal(model.body_mass[others], healthy["body_mass"][others])
    with pytest.raises(ValueError, match="no bodies"):
        SoccerTwosEnv(faults=["mass(blue_striker.forward)"])
    with pytest.raises(ValueError, match="no geoms"):
        env.set_faults("friction(purple_goalie.rotate)")
    assert model.body_mass[striker] == 3 * healthy["body_mass"][striker]  # as it was


def player_joints(player):
    return tuple(f"{player}_{axis}" for axis in ("x", "y", "yaw"))


def test_soccer_matches_its_model_changed_by_hand_and_mass_moves_players_differently():
    """A soccer player is one of MuJoCo's "simple" bodies, whose mass matrix is ``dof_M0``: a
    heavier goalie must accelerate slower than the healthy one, and exactly as by hand."""
    schedule = ["mass(blue_goalie, magnitude=4)", "damping(purple_striker, magnitude=3)",
                "friction(blue_striker, magnitude=0.2)"]
    by_hand = [("mass", player_joints("blue_goalie"), 4.0), ("damping", player_joints("purple_striker"), 3.0),
               ("friction", player_joints("blue_striker"), 0.2)]
    env = SoccerTwosEnv(faults=schedule, max_cycles=200, terminate_on_goal=False)
    reference = SoccerTwosEnv(max_cycles=200, terminate_on_goal=False)
    healthy = SoccerTwosEnv(max_cycles=200, terminate_on_goal=False)
    target = perturbed(reference.model, fields(reference.model), by_hand)
    for name, value in target.items():
        getattr(reference.model, name)[:] = value
    for e in (env, reference, healthy):
        e.reset(seed=4)
    assert_fields_equal(env.model, target, "at reset")
    rng = np.random.default_rng(0)
    goalie = env.model.joint("blue_goalie_x").dofadr[0]
    for t in range(60):
        actions = {a: rng.integers(0, 3, 3) for a in env.agents}
        for e in (env, reference, healthy):
            e.step(actions)
        np.testing.assert_array_equal(env.state(), reference.state(), err_msg=f"step {t}")
    assert abs(env.data.qvel[goalie] - healthy.data.qvel[goalie]) > 1e-3
