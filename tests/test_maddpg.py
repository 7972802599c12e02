"""MADDPG (continuous) learns a coordination task with a known optimum."""

import numpy as np
import pytest

pytest.importorskip("torch")

from toy_envs import JointTarget, mean_greedy_return, mean_random_return  # noqa: E402

from baselines import maddpg  # noqa: E402
import pz_faultyrobots  # noqa: E402


def evaluate(learner):
    return mean_greedy_return(JointTarget, learner, seed=123)


def test_random_actions_are_far_from_the_optimum():
    assert mean_random_return(JointTarget) < 0.3


def test_maddpg_reaches_90_percent_of_the_optimum():
    config = maddpg.MADDPGConfig(learning_starts=250, batch_size=64, tau=0.01,
                                 noise_start=0.3, noise_end=0.05, noise_anneal_steps=1500)
    learner, returns = maddpg.train(config, [JointTarget] * 4, 2500, seed=0)
    assert len(returns) == 4 * 2500  # one-step episodes in 4 copies
    assert np.mean(returns[:500]) < 0.5  # it started far from the optimum...
    assert evaluate(learner) >= 0.9  # ...and ends within 10% of it (optimum: 1.0 per episode)


@pytest.mark.parametrize("env_cls, reaches", [("JointTargetState", True), ("JointTargetNoiseState", False)])
def test_maddpg_with_state_critics(env_cls, reaches):
    """Critics on ``state()``: the target in the state is enough to learn the task; noise is not
    (so the critics do read the state, aligned with each transition)."""
    import toy_envs

    config = maddpg.MADDPGConfig(learning_starts=250, batch_size=64, tau=0.01,
                                 noise_start=0.3, noise_end=0.05, noise_anneal_steps=1500,
                                 critic_input="state")
    learner, _ = maddpg.train(config, [getattr(toy_envs, env_cls)] * 4, 2500, seed=0)
    assert learner.state_dim == 1 and learner.critic.layers[0].weight.shape[1] == 1 + 2 * 1
    assert (evaluate(learner) >= 0.9) == reaches


def test_critic_input_choices():
    with pytest.raises(ValueError, match="critic_input"):
        maddpg.MADDPGConfig(critic_input="joint")
    with pytest.raises(ValueError, match="state"):  # JointTarget has no state()
        maddpg.train(maddpg.MADDPGConfig(critic_input="state"), [JointTarget], 5)
    learner, _ = maddpg.train(maddpg.MADDPGConfig(learning_starts=5), [JointTarget], 5)
    assert learner.state_dim == 0  # auto: all observations when the env has no state


def test_maddpg_runs_on_the_faulty_ant():
    config = maddpg.MADDPGConfig(learning_starts=40, batch_size=32)
    learner, returns = maddpg.train(
        config, [lambda: pz_faultyrobots.make("faulty_ant-v0", partition="8x1", max_cycles=50,
                                              terminate_when_unhealthy=False)] * 2, 120, seed=1)
    assert learner.updates == 80 and len(returns) == 2 * (120 // 50)
    assert learner.actor.n_members == 8
    # auto: critics on the ant's state (105 numbers) and the 8 one-dimensional actions
    assert learner.state_dim == 105 and learner.critic.layers[0].weight.shape[1] == 105 + 8


def test_discrete_maddpg_finds_the_best_joint_action():
    from toy_envs import CoordinationGame

    config = maddpg.MADDPGConfig(learning_starts=200, batch_size=64, tau=0.01,
                                 actor_lr=3e-3, critic_lr=3e-3)
    learner, returns = maddpg.train(config, [CoordinationGame] * 4, 1500, seed=0)
    assert learner.branches == [3]
    greedy = learner.env_actions(learner.act(np.ones((1, 2, 1)), noise=0.0))
    np.testing.assert_array_equal(greedy, [[0, 0]])  # both pick action 0: payoff 1, the optimum
    assert np.mean(returns[-400:]) > np.mean(returns[:400])


def test_discrete_maddpg_runs_on_soccer():
    config = maddpg.MADDPGConfig(learning_starts=10, batch_size=16)
    learner, _ = maddpg.train(config, [lambda: pz_faultyrobots.make("soccer_twos-v0", obs_type="vector")], 40, seed=0)
    assert learner.branches == [3, 3, 3] and learner.act_dim == 9 and learner.updates == 30
    state_dim = pz_faultyrobots.make("soccer_twos-v0").state_space.shape[0]
    assert learner.state_dim == state_dim and learner.critic.layers[0].weight.shape[1] == state_dim + 4 * 9
    actions = learner.env_actions(learner.act(np.zeros((2, 4, 81)), noise=0.0))
    assert actions.shape == (2, 4, 3) and set(np.unique(actions)) <= {0, 1, 2}
