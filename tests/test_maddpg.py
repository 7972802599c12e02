"""MADDPG (continuous) learns a coordination task with a known optimum."""

import numpy as np
import pytest

pytest.importorskip("torch")

from toy_envs import JointTarget  # noqa: E402

from baselines import maddpg  # noqa: E402
import pz_faultyrobots  # noqa: E402


def evaluate(learner, episodes=200, seed=123):
    env = JointTarget()
    env.reset(seed=seed)
    total = 0.0
    for _ in range(episodes):
        obs, _ = env.reset()
        joint = np.stack([obs[a] for a in env.possible_agents])[None]
        actions = learner.act(joint)[0]
        _, rewards, _, _, _ = env.step({a: actions[i] for i, a in enumerate(env.possible_agents)})
        total += rewards["agent_0"]
    return total / episodes


def test_random_actions_are_far_from_the_optimum():
    env = JointTarget()
    env.reset(seed=0)
    rng = np.random.default_rng(1)  # not the env's stream: actions must not track the targets
    total = 0.0
    for _ in range(2000):
        env.reset()
        _, rewards, _, _, _ = env.step({a: rng.uniform(-1, 1, 1) for a in env.possible_agents})
        total += rewards["agent_0"]
    assert total / 2000 < 0.3


def test_maddpg_reaches_90_percent_of_the_optimum():
    config = maddpg.MADDPGConfig(total_steps=2500, learning_starts=250, batch_size=64, tau=0.01,
                                 noise_start=0.3, noise_end=0.05, noise_anneal_steps=1500, seed=0)
    learner, returns = maddpg.train(config, [JointTarget] * 4)
    assert len(returns) == 4 * 2500  # one-step episodes in 4 copies
    assert np.mean(returns[:500]) < 0.5  # it started far from the optimum...
    assert evaluate(learner) >= 0.9  # ...and ends within 10% of it (optimum: 1.0 per episode)


def test_maddpg_runs_on_the_faulty_ant():
    config = maddpg.MADDPGConfig(total_steps=120, learning_starts=40, batch_size=32, seed=1)
    learner, returns = maddpg.train(
        config, [lambda: pz_faultyrobots.make("faulty_ant-v0", partition="8x1", max_cycles=50,
                                              terminate_when_unhealthy=False)] * 2)
    assert learner.updates == 80 and len(returns) == 2 * (120 // 50)
    assert learner.actor.n_members == 8
