"""MAAC: the attention critic, the counterfactual baseline, the soft target, and learning."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import torch

from baselines import maac
from baselines.common.buffers import JointBatch
from baselines.common.learner import LearnerSpec
from toy_envs import CoordinationGame, InvestOrCash, InvestOrCashDiscrete, invest_or_cash_return


def learner(n_agents=3, continuous=False, branches=(3,), **kwargs):
    config = maac.MAACConfig(critic_hidden=16, attend_heads=2, hidden="16", **kwargs)
    spec = (LearnerSpec(n_agents, 5, act_dim=2, action_low=(-1.0,) * 2, action_high=(1.0,) * 2) if continuous
            else LearnerSpec(n_agents, 5, branches=tuple(branches)))
    return maac.MAAC(config, spec, seed=0)


def batch_of(lrn, size=6, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(size, lrn.n_agents, lrn.obs_dim)).astype(np.float32)
    if lrn.continuous:
        actions = rng.uniform(-0.9, 0.9, (size, lrn.n_agents, lrn.act_dim)).astype(np.float32)
    else:
        actions = np.eye(lrn.n_actions, dtype=np.float32)[rng.integers(0, lrn.n_actions, (size, lrn.n_agents))]
    return torch.as_tensor(obs).transpose(0, 1), torch.as_tensor(actions).transpose(0, 1)


# -- attention ---------------------------------------------------------------------------------
def test_attention_weights_sum_to_one_over_the_others_and_skip_the_agent_itself():
    lrn = learner(n_agents=4)
    obs, actions = batch_of(lrn)
    w = lrn.critic.attention_weights(obs, actions)  # (batch, heads, agents, agents)
    assert w.shape == (6, 2, 4, 4)
    torch.testing.assert_close(w.sum(-1), torch.ones(6, 2, 4))
    assert (w.diagonal(dim1=2, dim2=3) == 0).all()
    assert (w.masked_select(~torch.eye(4, dtype=torch.bool)) > 0).all()


@pytest.mark.parametrize("continuous", [False, True])
def test_permuting_two_other_agents_leaves_an_agents_value_unchanged(continuous):
    """Agent 0's Q reads the others through an attention-weighted sum: swapping what agents 1 and
    2 see and do, together with their encoders (an agent's encoder is its own), permutes nothing."""
    lrn = learner(n_agents=3, continuous=continuous)
    lrn.critic.eval()  # running statistics: no batch statistics mixing the rows
    obs, actions = batch_of(lrn)
    out, _, _ = lrn.critic(obs, actions)
    swapped = lrn.critic
    for module in (swapped.encoder, swapped.encoder_norm):
        for tensor in list(module.parameters()) + list(module.buffers()):
            tensor.data[[1, 2]] = tensor.data[[2, 1]].clone()
    perm = [0, 2, 1]
    out_swapped, _, _ = swapped(obs[perm], actions[perm])
    torch.testing.assert_close(out_swapped[0], out[0])


def test_the_attention_maps_are_shared_by_all_agents():
    """Every agent's logits come from one query map and one key map: recomputed by hand."""
    lrn = learner(n_agents=3)
    critic = lrn.critic
    critic.eval()
    obs, actions = batch_of(lrn)
    with torch.no_grad():
        _, _, logits = critic(obs, actions)
        e = torch.nn.functional.leaky_relu(critic.encoder(critic.encoder_norm(torch.cat((obs, actions), -1))))
        s = torch.nn.functional.leaky_relu(critic.state_encoder(critic.state_norm(obs)))
        wq, wk = critic.queries.weight, critic.keys.weight  # (hidden, hidden): no agent axis
        assert wq.dim() == 2 and wk.dim() == 2
        for i in range(3):
            for j in range(3):
                for h in range(2):
                    q = (s[i] @ wq.T)[:, h * 8:(h + 1) * 8]
                    k = (e[j] @ wk.T)[:, h * 8:(h + 1) * 8]
                    torch.testing.assert_close(logits[:, h, i, j], (q * k).sum(-1))


# -- the counterfactual baseline ------------------------------------------------------------------
def test_the_discrete_baseline_is_the_expectation_over_the_agents_own_actions():
    """b_i = Σ_a π_i(a) Q_i(o, (a, a_\\i)): by hand, one critic pass per action of agent i with the
    others' actions held, against the learner's one pass over every action's value."""
    lrn = learner(n_agents=3, branches=(2, 2))
    critic = lrn.critic
    critic.eval()
    obs, actions = batch_of(lrn)
    with torch.no_grad():
        policy_out = lrn.actor(obs)
        q, baseline = lrn.counterfactual(obs, policy_out, actions)
        probs = torch.softmax(policy_out, -1)
        for i in range(3):
            by_hand = torch.zeros(obs.shape[1])
            for a in range(lrn.n_actions):
                replaced = actions.clone()
                replaced[i] = torch.nn.functional.one_hot(torch.tensor(a), lrn.n_actions).float()
                by_hand += probs[i, :, a] * (critic(obs, replaced)[0][i] * replaced[i]).sum(-1)
            torch.testing.assert_close(baseline[i, :, 0], by_hand)
            taken = (critic(obs, actions)[0][i] * actions[i]).sum(-1)
            torch.testing.assert_close(q[i, :, 0], taken)


def test_the_continuous_baseline_samples_the_agents_own_action_with_the_others_held(monkeypatch):
    """b_i ≈ (1/K) Σ_k Q_i(o, (a^k_i, a_\\i)): by hand, a full critic pass per sample with agent
    i's action replaced, against the learner's estimate from the same samples."""
    lrn = learner(n_agents=3, continuous=True, baseline_samples=4)
    critic = lrn.critic
    critic.eval()
    obs, actions = batch_of(lrn)
    own = torch.rand(3, 4, obs.shape[1], 2) * 1.8 - 0.9  # K = 4 own actions per agent and row
    monkeypatch.setattr(lrn, "_sample", lambda out, k=None: (own, None))
    with torch.no_grad():
        _, baseline = lrn.counterfactual(obs, lrn.actor(obs), actions)
        for i in range(3):
            by_hand = sum(critic(obs, torch.cat((actions[:i], own[i, k][None], actions[i + 1:])))[0][i]
                          for k in range(4)) / 4
            torch.testing.assert_close(baseline[i], by_hand)


# -- the soft target ----------------------------------------------------------------------------------
@pytest.mark.parametrize("continuous", [False, True])
def test_the_soft_target_by_hand_with_terminations_and_truncations(continuous, monkeypatch):
    """y_i = r_i + γ (1 − d) (Q̄_i(o', a') − α log π̄_i(a'_i|o'_i)), with a' and log π̄ fixed, Q̄ the
    target critic (not the online one), d = 1 for the terminated row only (the truncated row
    bootstraps)."""
    lrn = learner(n_agents=2, continuous=continuous, gamma=0.9, alpha=0.2)
    torch.nn.init.normal_(lrn.critic.head.layers[-1].weight, std=1.0)  # online and target differ
    n, size = 2, 4
    next_obs, next_actions = batch_of(lrn, size, seed=1)
    log_pi = -torch.rand(n, size, 1) - 0.5
    monkeypatch.setattr(lrn, "_sample", lambda out, k=None: (next_actions, log_pi))
    rewards = np.arange(size * n, dtype=np.float32).reshape(size, n)
    terminated = np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32)  # row 1 stands for a truncation
    batch = JointBatch(obs=np.zeros((size, n, 5), np.float32), actions=np.zeros((size, n, lrn.act_dim), np.float32),
                       rewards=rewards, next_obs=next_obs.transpose(0, 1).numpy(), terminated=terminated)
    y = lrn.td_target(batch)
    with torch.no_grad():
        out, _, _ = lrn.critic_target(next_obs, next_actions)
        q_next = out if continuous else (out * next_actions).sum(-1, keepdim=True)
    for i in range(n):
        for row in range(size):
            expected = rewards[row, i]
            if not terminated[row]:
                expected += 0.9 * (float(q_next[i, row, 0]) - 0.2 * float(log_pi[i, row, 0]))
            assert float(y[i, row, 0]) == pytest.approx(expected, rel=1e-5, abs=1e-5)
    assert float(y[0, 0, 0]) == rewards[0, 0]  # terminated: the reward alone


def test_squashed_gaussian_log_probabilities_match_torch():
    lrn = learner(n_agents=2, continuous=True)
    out = torch.randn(2, 5, 4, dtype=torch.float64)  # float64: atanh of a float32 near ±1 is coarse
    action, log_pi = lrn._sample(out)
    mean, log_std = out.chunk(2, -1)
    raw = torch.atanh(action.clamp(-1 + 1e-6, 1 - 1e-6))
    expected = torch.distributions.Normal(mean, log_std.exp()).log_prob(raw).sum(-1, keepdim=True)
    expected = expected - torch.log(1 - action.square()).sum(-1, keepdim=True)
    torch.testing.assert_close(log_pi, expected, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(lrn.log_prob(out, action), log_pi, atol=1e-4, rtol=1e-4)


def test_joint_choices_map_back_to_branches():
    lrn = learner(n_agents=2, branches=(3, 3, 3))
    assert lrn.n_actions == 27
    actions = np.eye(27)[[[0, 26], [5, 13]]]
    np.testing.assert_array_equal(lrn.env_actions(actions), [[[0, 0, 0], [2, 2, 2]], [[0, 1, 2], [1, 1, 1]]])
    with pytest.raises(ValueError, match="more than 4096"):
        learner(branches=(10, 10, 10, 10))


def test_update_rounds_follow_update_every():
    lrn = learner(update_every=100, updates_per_step=4)
    assert sum(lrn.updates_due(step, 12) for step in range(100)) == 4 * 12  # 1200 env steps: 12 rounds
    assert [lrn.updates_due(s, 4) for s in range(24, 26)] == [4, 0]  # env steps 100 (after step 24)


def test_config_checks_the_heads():
    with pytest.raises(ValueError, match=r"critic_hidden \(10\) must be a multiple of attend_heads \(4\)"):
        maac.MAACConfig(critic_hidden=10, attend_heads=4)


# -- learning ----------------------------------------------------------------------------------------
FAST = dict(learning_starts=100, batch_size=64, tau=0.02, hidden="32,32", critic_hidden=32, attend_heads=2,
            actor_lr=3e-3, critic_lr=3e-3, update_every=4, updates_per_step=1, alpha=0.01, gamma=0.99)
INVEST = functools.partial(InvestOrCash, cash=0.6, payoff=1.0, truncate_prob=0.6)
INVEST_DISCRETE = functools.partial(InvestOrCashDiscrete, cash=0.6, payoff=1.0, truncate_prob=0.6)


@pytest.mark.parametrize("env_fn", [INVEST_DISCRETE, INVEST], ids=["discrete", "continuous"])
def test_maac_learns_to_invest_across_truncations(env_fn):
    """The optimum (1.0) needs the bootstrap across a step that is truncated 60% of the time;
    cashing out pays 0.6 (what a learner without the bootstrap, or one treating truncations as
    terminations, settles on)."""
    config = maac.MAACConfig(**FAST)
    lrn, returns = maac.train(config, [env_fn] * 4, 1200, seed=0)
    assert invest_or_cash_return(lrn) >= 0.9


def test_maac_coordinates_in_a_matrix_game():
    """Agent i's best action depends on j's: matching on 0 pays 1, on 2 0.8, on 1 0.5, anything
    else 0 (random play: 0.26). Every seed must end on one of the two best equilibria, matched;
    the policy gradient settles on the matched 2s in some seeds (neither agent gains by leaving
    that equilibrium alone: measured, seeds 0 and 2 of 0-3), so the optimum is asked of one."""
    payoffs = []
    for seed in (0, 1, 2):
        lrn, _ = maac.train(maac.MAACConfig(**{**FAST, "gamma": 0.0, "actor_lr": 1e-3}), [CoordinationGame] * 4, 800,
                            seed=seed)
        actions = lrn.env_actions(lrn.act(np.ones((1, 2, 1), dtype=np.float32)))[0]
        payoffs.append(float(CoordinationGame.PAYOFF[int(actions[0]), int(actions[1])]))
    assert min(payoffs) >= 0.8 and max(payoffs) == 1.0, payoffs


def test_save_and_load_keep_the_networks_and_the_normalisation(tmp_path):
    lrn = learner(n_agents=2, continuous=True)
    obs, actions = batch_of(lrn, size=32)
    lrn.critic(obs, actions)  # moves the running statistics
    path = str(tmp_path / "maac.zip")
    lrn.save(path)
    again = maac.load_learner(path)
    probe = np.random.default_rng(0).normal(size=(3, 2, 5)).astype(np.float32)
    np.testing.assert_array_equal(lrn.act(probe), again.act(probe))
    torch.testing.assert_close(again.critic.encoder_norm.running_mean, lrn.critic.encoder_norm.running_mean)
    assert math.isclose(again.config.alpha, lrn.config.alpha)


def test_self_play_opponents_act_with_the_drawn_snapshot_not_the_live_actor():
    from baselines.common.selfplay import OpponentPool, SelfPlayConfig

    lrn = learner(n_agents=2, branches=(3, 3, 3))
    pool = OpponentPool(SelfPlayConfig(self_play=True, play_latest_ratio=0.0), seed=0)
    pool.attach(lrn)  # snapshot 0: the initial actor
    with torch.no_grad():
        for p in lrn.actor.parameters():
            p.add_(torch.randn_like(p))  # the live actor moves on
    pool.draw()
    assert pool.current == 0
    rows = np.random.default_rng(0).normal(size=(6, 5)).astype(np.float32)  # 3 copies x 2 opponents
    frozen = maac.MAAC(lrn.config, lrn.spec, seed=0)  # the same initial weights as snapshot 0
    torch.manual_seed(0)
    lrn.generator.manual_seed(1)
    played = pool.act_batch(rows)
    frozen.generator.manual_seed(1)
    expected = frozen.env_actions(frozen.act(rows.reshape(3, 2, 5), noise=1.0)).reshape(6, 3)
    np.testing.assert_array_equal(played, expected)
    assert played.shape == (6, 3) and not any(p is q for p, q in zip(lrn.actor.parameters(),
                                                                     pool.frozen.actor.parameters()))
