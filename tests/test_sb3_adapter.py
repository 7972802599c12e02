"""The PettingZoo -> SB3 VecEnv adapter: slot layout, auto-reset, padding, seeding, SB3 itself."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import A2C, PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.soccer.scripted import RandomPlayer  # noqa: E402
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv  # noqa: E402


def ant(**kwargs):
    return lambda: pz_faultyrobots.make("faulty_ant-v0", **{"terminate_when_unhealthy": False, **kwargs})


def test_slots_are_copy_major_and_match_the_env():
    venv = PettingZooVecEnv([ant(max_cycles=20)] * 3)
    assert venv.num_envs == 12 and venv.n_agents == 4
    venv.seed(7)
    obs = venv.reset()
    reference = ant(max_cycles=20)()
    for copy in range(3):
        expected, _ = reference.reset(seed=7 + copy * 4)
        for i, agent in enumerate(reference.possible_agents):
            np.testing.assert_allclose(obs[copy * 4 + i], expected[agent])
    # Slot actions land on the right agent's motors of the right copy.
    actions = np.zeros((12, 2), dtype=np.float32)
    actions[1 * 4 + 2] = [0.5, -0.5]  # copy 1, agent_2 (hip_3, ankle_3)
    venv.step(actions)
    ctrl = venv.get_attr("data", indices=[4])[0].ctrl
    env = venv.runners[1].env
    assert ctrl[env.layout.actuator_of_joint["hip_3"]] == 0.5
    assert ctrl[env.layout.actuator_of_joint["ankle_3"]] == -0.5
    assert np.count_nonzero(ctrl) == 2
    assert np.count_nonzero(venv.get_attr("data", indices=[0])[0].ctrl) == 0


def test_auto_reset_and_terminal_observation():
    venv = PettingZooVecEnv([ant(max_cycles=5)] * 2)
    venv.seed(0)
    obs = venv.reset()
    for step in range(5):
        last = obs
        obs, rewards, dones, infos = venv.step(np.zeros((8, 2), dtype=np.float32))
    assert dones.all()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (venv.observation_space.shape[0],)
        assert not np.array_equal(info["terminal_observation"], last[i])
    # The returned observation is the next episode's first one, and steps go on.
    assert not np.allclose(obs, np.stack([info["terminal_observation"] for info in infos]))
    assert venv.get_attr("step_count") == [0] * 8
    _, _, dones, _ = venv.step(np.zeros((8, 2), dtype=np.float32))
    assert not dones.any()


@pytest.mark.parametrize("processes", [False, True])
def test_global_state_in_the_infos(processes):
    """Each copy's state() after every step, the state it ended in, and the next episode's first
    one, checked against copies of the env stepped by hand with the same seeds and actions."""
    venv = PettingZooVecEnv([ant(max_cycles=3)] * 2, state=True, processes=processes)
    assert venv.state_space.shape == (105,)
    venv.seed(5)
    venv.reset()
    references = [ant(max_cycles=3)() for _ in range(2)]
    for c, env in enumerate(references):
        env.reset(seed=5 + c * 4)
        for i in range(4):
            np.testing.assert_array_equal(venv.reset_infos[c * 4 + i]["state"], env.state())
    rng = np.random.default_rng(0)
    for step in range(7):  # two episode ends (after steps 3 and 6)
        actions = rng.uniform(-1, 1, (8, 2)).astype(np.float32)
        _, _, dones, infos = venv.step(actions)
        for c, env in enumerate(references):
            env.step({a: actions[c * 4 + i] for i, a in enumerate(env.possible_agents)})
            ended = not env.agents
            if ended:
                terminal = env.state()
                env.reset()
            for i in range(4):
                info = infos[c * 4 + i]
                np.testing.assert_array_equal(info["state"], env.state())
                assert dones[c * 4 + i] == ended and ("terminal_state" in info) == ended
                if ended:
                    np.testing.assert_array_equal(info["terminal_state"], terminal)
                    assert not np.array_equal(info["terminal_state"], info["state"])
    venv.close()


def test_state_needs_an_env_with_state():
    from toy_envs import JointTarget

    with pytest.raises(ValueError, match="state_space"):
        PettingZooVecEnv([JointTarget], state=True)
    assert PettingZooVecEnv([JointTarget], state="auto").state_space is None
    with pytest.raises(ValueError, match="'auto'"):
        PettingZooVecEnv([JointTarget], state="yes")


def test_padding_and_agent_indicator_for_heterogeneous_agents():
    venv = PettingZooVecEnv([ant(partition="8x1", max_cycles=10)], agent_indicator=True)
    env = venv.runners[0].env
    sizes = [env.observation_space(a).shape[0] for a in env.possible_agents]
    assert sorted(set(sizes)) == [29, 32]
    assert venv.observation_space.shape == (32 + 8,)
    obs = venv.reset()
    for i, agent in enumerate(env.possible_agents):
        n = sizes[i]
        assert (obs[i, n:32] == 0).all()
        np.testing.assert_array_equal(obs[i, 32:], np.eye(8)[i])


def test_padded_box_actions_use_the_first_entries():
    partition = [["hip_1", "ankle_1", "hip_2"], ["ankle_2"], ["hip_3", "ankle_3", "hip_4", "ankle_4"]]
    venv = PettingZooVecEnv([ant(partition=partition)])
    assert venv.action_space.shape == (4,)
    venv.reset()
    actions = np.full((3, 4), 0.25, dtype=np.float32)
    actions[1] = [0.75, 0.9, 0.9, 0.9]  # agent_1 has one motor: only 0.75 is used
    venv.step(actions)
    env = venv.runners[0].env
    assert env.data.ctrl[env.layout.actuator_of_joint["ankle_2"]] == 0.75
    assert np.isclose(env.data.ctrl, 0.25).sum() == 7


def test_other_agents_follow_their_policies():
    def soccer():
        return pz_faultyrobots.make("soccer_twos-v0", max_cycles=8)

    probe = soccer()
    others = {a: RandomPlayer(probe, a, seed=1) for a in ("purple_striker", "purple_goalie")}
    venv = PettingZooVecEnv([soccer], agents=["blue_striker", "blue_goalie"], others=others)
    assert venv.num_envs == 2
    venv.reset()
    venv.step(np.zeros((2, 3), dtype=np.int64))
    ctrl = venv.runners[0].env.data.ctrl
    assert (ctrl[:6] == 0).all()
    with pytest.raises(ValueError, match="neither slots nor given a policy"):
        PettingZooVecEnv([soccer], agents=["blue_striker"])


def test_seeding_reproduces():
    def rollout():
        venv = PettingZooVecEnv([ant(max_cycles=30)] * 2)
        venv.seed(3)
        venv.reset()
        rng = np.random.default_rng(0)
        total = 0.0
        for _ in range(40):
            _, rewards, _, _ = venv.step(rng.uniform(-1, 1, (8, 2)).astype(np.float32))
            total += rewards.sum()
        return total

    assert rollout() == rollout()


def test_env_method_reaches_every_copy():
    venv = PettingZooVecEnv([ant()] * 2)
    venv.reset()
    venv.env_method("set_faults", ["dead(leg_1)"])
    assert [str(f) for f in venv.get_attr("faults", indices=[0])[0]] == ["dead(leg_1)"]
    assert len(venv.get_attr("faults")) == 8


def test_agents_leaving_early_get_zero_observations():
    """A generic PettingZoo env where agents end at different times (MPE-style), via a shim."""

    class Staggered(pz_faultyrobots.ant.FaultyAntEnv):
        def step(self, actions):
            gone = "agent_0" not in self.agents
            if gone:  # the physics still needs a command for agent_0's motors
                actions = {"agent_0": np.zeros(2), **actions}
                self.agents = list(self.possible_agents)
            obs, rewards, terms, truncs, infos = super().step(actions)
            if gone or self.step_count == 2:  # agent_0 ends at step 2, the others go on
                if gone:
                    for d in (obs, rewards, terms, truncs, infos):
                        d.pop("agent_0")
                else:
                    terms = {**terms, "agent_0": True}
                self.agents = [a for a in self.agents if a != "agent_0"]
            return obs, rewards, terms, truncs, infos

    venv = PettingZooVecEnv([lambda: Staggered(max_cycles=4)])
    venv.reset()
    seen = []
    for _ in range(4):
        obs, rewards, dones, infos = venv.step(np.zeros((4, 2), dtype=np.float32))
        seen.append((dones[0], infos[0].get("dead", False), rewards[0], np.abs(obs[0]).sum()))
    assert seen[1][0] and not seen[1][1]  # agent_0 done at its last step
    assert seen[2] == (False, True, 0.0, 0.0)  # then dead: zeros until the copy resets
    # The copy ends at max_cycles: the live agents' slots are done; the dead slot is not done
    # again, and like every slot it gets the first observation of the copy's next episode.
    assert dones[1:].all()
    assert seen[3][:3] == (False, True, 0.0) and seen[3][3] > 0


@pytest.mark.parametrize("processes", [False, True])
def test_sb3_learns_on_it(processes):
    venv = VecMonitor(PettingZooVecEnv([ant(partition="2x4", max_cycles=50)] * 2, processes=processes))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(300)
    assert model.num_timesteps >= 300
    venv.close()


def test_sb3_on_soccer_discrete():
    venv = VecMonitor(PettingZooVecEnv([lambda: pz_faultyrobots.make("soccer_twos-v0", max_cycles=20)] * 2))
    model = A2C("MlpPolicy", venv, n_steps=5, seed=0, device="cpu")
    model.learn(200)
    actions, _ = model.predict(venv.reset())
    assert actions.shape == (8, 3)
