"""The on-policy learners (MAPPO, HAPPO, HATRPO), each check able to fail:

* GAE through the collection loop, by hand, over episodes that end by termination, truncation,
  both, or a mix (a truncated episode bootstraps from its last state, no advantage crosses an
  episode's end);
* HAPPO's factors ``M`` by hand from the log-probabilities before and after each agent's update,
  in the update's random order (the first agent has ``M = 1``);
* HATRPO: accepted steps keep the KL within δ; the conjugate-gradient step equals a direct solve
  of the damped Fisher system (the Hessian of the KL by autograd on a hand-written network); the
  line search rejects steps that lower the surrogate;
* learning: a two-step task that needs the bootstrap across truncations, and heterogeneous agents
  (the same observation, opposite targets) where one shared policy is measurably worse.
"""

import functools
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from by_hand import member_forward  # noqa: E402
from torch.distributions import Normal, kl_divergence  # noqa: E402
from toy_envs import (EpisodeSchedule, InvestOrCashDiscreteState, InvestOrCashState, OppositeTargets,  # noqa: E402
                      greedy_return, invest_or_cash_return)

from baselines import happo, hatrpo, mappo  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402
from baselines.common.loop import run_learner  # noqa: E402
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv  # noqa: E402

MODULES = {"mappo": mappo, "happo": happo, "hatrpo": hatrpo}
CONFIGS = {"mappo": mappo.MAPPOConfig, "happo": happo.HAPPOConfig, "hatrpo": hatrpo.HATRPOConfig}
LEARNERS = {"mappo": mappo.MAPPO, "happo": happo.HAPPO, "hatrpo": hatrpo.HATRPO}
GAMMA, LAM = 0.9, 0.7


# -- GAE through the loop ---------------------------------------------------------------------
SCHEDULES = [
    ((3, "term"), (2, "trunc"), (1, "trunc"), (2, "both"), (3, "mixed")),
    ((2, "trunc"), (1, "term"), (3, "both"), (2, "mixed"), (1, "trunc"), (2, "term")),
]
STEPS = 14


def value_of(state):
    """The stand-in critic: ``V(s) = 1 + 0.5 s_0 - 0.25 s_1`` for both agents."""
    return 1.0 + 0.5 * state[0] - 0.25 * state[1]


def rows_of(schedule, steps):
    """One copy's steps of :class:`EpisodeSchedule`: state, next state, reward, termination, end."""
    rows, episode, t = [], 0, 0
    for _ in range(steps):
        length, end = schedule[episode % len(schedule)]
        last = t + 1 == length
        rows.append({"state": (-episode, -t), "next_state": (-episode, -(t + 1)), "reward": 10 * episode + t + 1,
                     "terminated": float(last and end != "trunc"), "ended": float(last)})
        episode, t = (episode + 1, 0) if last else (episode, t + 1)
    return rows


def gae_by_hand(rows):
    advantages, running = [0.0] * len(rows), 0.0
    for t in range(len(rows) - 1, -1, -1):
        row = rows[t]
        delta = row["reward"] + GAMMA * (1 - row["terminated"]) * value_of(row["next_state"]) - value_of(row["state"])
        running = delta + GAMMA * LAM * (1 - row["ended"]) * running
        advantages[t] = running
    return advantages


@pytest.mark.parametrize("name", ["mappo", "happo"])
def test_gae_through_the_loop_by_hand(name):
    module = MODULES[name]
    venv = PettingZooVecEnv([functools.partial(EpisodeSchedule, s) for s in SCHEDULES], state=True)
    config = CONFIGS[name](n_steps=STEPS + 1, gamma=GAMMA, gae_lambda=LAM, value_norm=False, hidden="8")
    learner = module.make_learner(config, venv)
    run_learner(learner, venv, STEPS, seed=0)  # one step short of a full rollout: no update
    venv.close()
    assert len(learner.buffer) == STEPS
    learner.values = lambda states: value_of(states.unbind(-1)).unsqueeze(-1).expand(*states.shape[:-1], 2)
    data = {k: torch.as_tensor(v[:STEPS]) for k, v in learner.buffer.arrays.items()}
    advantages, returns, values = learner.advantages(data)
    for c, schedule in enumerate(SCHEDULES):
        rows = rows_of(schedule, STEPS)
        np.testing.assert_array_equal(data["terminated"][:, c], [r["terminated"] for r in rows])
        np.testing.assert_array_equal(data["ended"][:, c], [r["ended"] for r in rows])
        np.testing.assert_array_equal(data["next_state"][:, c], [r["next_state"] for r in rows])
        expected = gae_by_hand(rows)
        for i in range(2):
            np.testing.assert_allclose(advantages[:, c, i], expected, rtol=1e-5, atol=1e-5)
            np.testing.assert_allclose(returns[:, c, i] - advantages[:, c, i],
                                       [value_of(r["state"]) for r in rows], rtol=1e-5, atol=1e-5)


# -- a learner with a rollout of random data ------------------------------------------------
N_AGENTS, OBS_DIM, ACT_DIM, STATE_DIM, COPIES, ROLLOUT = 3, 4, 2, 5, 2, 16


def filled(name, **overrides):
    """A learner of ``name`` whose rollout is full of random steps (its own sampled actions)."""
    spec = LearnerSpec(N_AGENTS, OBS_DIM, ACT_DIM, state_dim=STATE_DIM, action_low=(-1.0,) * ACT_DIM,
                       action_high=(1.0,) * ACT_DIM)
    config = CONFIGS[name](**{"n_steps": ROLLOUT, "hidden": "16,16", **overrides})
    learner = LEARNERS[name](config, spec, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(ROLLOUT):
        obs = rng.normal(size=(COPIES, N_AGENTS, OBS_DIM))
        learner.observe(obs, learner.act(obs, noise=1.0), rng.normal(size=(COPIES, N_AGENTS)), obs,
                        np.zeros(COPIES), rng.normal(size=(COPIES, STATE_DIM)), rng.normal(size=(COPIES, STATE_DIM)),
                        ended=(rng.random(COPIES) < 0.1).astype(float))
    return learner


def stored(learner):
    """The rollout's observations and actions as ``(agents, B, ...)``."""
    arrays = learner.buffer.arrays
    obs = torch.as_tensor(arrays["obs"]).reshape(-1, N_AGENTS, OBS_DIM).transpose(0, 1)
    actions = torch.as_tensor(arrays["actions"]).reshape(-1, N_AGENTS, ACT_DIM).transpose(0, 1)
    return obs, actions


@torch.no_grad()
def gaussians(learner, obs):
    """Every agent's policy on its observations, as torch.distributions Normals (mean from the
    agent's own network, std from its parameter as HARL's DiagGaussian)."""
    c = learner.config
    out = []
    for i in range(N_AGENTS):
        mean = learner.actor.net.forward_member(i, obs[i])
        std = torch.sigmoid(learner.actor.log_std[i] / c.std_x_coef) * c.std_y_coef
        out.append(Normal(mean, std.expand_as(mean)))
    return out


def test_happo_factors_by_hand_in_the_random_order():
    learner = filled("happo")
    obs, actions = stored(learner)
    old = [d.log_prob(actions[i]).sum(-1) for i, d in enumerate(gaussians(learner, obs))]
    learner.update()
    new = [d.log_prob(actions[i]).sum(-1) for i, d in enumerate(gaussians(learner, obs))]
    assert sorted(learner.order) == list(range(N_AGENTS))
    expected = torch.ones(obs.shape[1])
    for k, i in enumerate(learner.order):
        np.testing.assert_allclose(learner.factors[i], expected, rtol=2e-5)
        expected = expected * torch.exp(new[i] - old[i])  # what agent i's update changed
    first, last = learner.factors[learner.order[0]], learner.factors[learner.order[-1]]
    assert torch.equal(first, torch.ones_like(first))
    assert (last - 1).abs().max() > 1e-2  # the earlier agents' policies really moved


def test_happo_draws_a_new_order_each_update_unless_fixed():
    learner, orders = filled("happo", ppo_epochs=1), set()
    for _ in range(8):
        learner.update()
        orders.add(tuple(learner.order))
        for _ in range(ROLLOUT):  # the same rollout again
            learner.buffer.size += 1
    assert len(orders) > 1
    fixed = filled("happo", ppo_epochs=1, fixed_order=True)
    fixed.update()
    assert fixed.order == [0, 1, 2]


def test_happo_steps_one_agent_at_a_time():
    """While agent i is updated, the other agents' parameters stay as they are (Adam skips them)."""
    learner = filled("happo", ppo_epochs=2)
    snapshots = []
    real = learner.ppo_surrogate

    def spy(ratio, advantages):
        snapshots.append([torch.cat([p.detach().flatten() for p in learner.member_parameters(j)]).clone()
                          for j in range(N_AGENTS)])
        return real(ratio, advantages)

    learner.ppo_surrogate = spy
    learner.update()
    order = learner.order
    for k, i in enumerate(order):  # two steps of agent i: snapshots 2k and 2k + 1, then the next agent's
        before, after = snapshots[2 * k], snapshots[2 * k + 1]
        assert not torch.equal(before[i], after[i])
        assert all(torch.equal(before[j], after[j]) for j in range(N_AGENTS) if j != i)


def test_mappo_shared_actor_is_one_network():
    learner = filled("mappo", share_actor=True)
    assert len(learner.actor.net.members) == 1
    obs = np.repeat(np.random.default_rng(1).normal(size=(1, 1, OBS_DIM)), N_AGENTS, axis=1)
    actions = learner.act(obs, noise=0.0)
    np.testing.assert_allclose(actions[0], np.repeat(actions[0, :1], N_AGENTS, axis=0))
    learner.update()  # trains


# -- HATRPO ------------------------------------------------------------------------------------
def test_hatrpo_accepted_steps_keep_the_kl_within_the_trust_region():
    learner = filled("hatrpo", kl_threshold=0.01)
    obs, _ = stored(learner)
    before = gaussians(learner, obs)
    learner.update()
    after = gaussians(learner, obs)
    accepted = [i for i, fraction in learner.steps.items() if fraction > 0]
    assert accepted, "no step was accepted"
    for i in range(N_AGENTS):
        kl = kl_divergence(before[i], after[i]).sum(-1).mean().item()
        if i in accepted:
            assert 0 < kl <= 0.01
        else:
            assert kl == 0.0


def test_conjugate_gradient_solves_the_damped_fisher_system():
    learner = filled("hatrpo", hidden="4")
    obs, _ = stored(learner)
    obs0 = obs[0].double()
    member = learner.actor.net.members[0]
    names = [name for name, _ in member.named_parameters()] + ["log_std"]
    tensors = [p.detach().double() for p in learner.member_parameters(0)]
    shapes = [t.shape for t in tensors]
    theta0 = torch.cat([t.flatten() for t in tensors])
    c = learner.config

    def policy(theta):
        parts = dict(zip(names, [chunk.view(shape) for chunk, shape in
                                 zip(theta.split([math.prod(s) for s in shapes]), shapes)]))
        mean = member_forward(parts, obs0)
        std = torch.sigmoid(parts["log_std"] / c.std_x_coef) * c.std_y_coef
        return Normal(mean, std.expand_as(mean))

    old = policy(theta0)
    old = Normal(old.loc.detach(), old.scale.detach())
    fisher = torch.autograd.functional.hessian(lambda t: kl_divergence(old, policy(t)).sum(-1).mean(), theta0)
    damped = fisher + c.cg_damping * torch.eye(len(theta0), dtype=torch.float64)
    g = torch.as_tensor(np.random.default_rng(5).normal(size=len(theta0)))
    # the learner's Fisher-vector product is the Hessian's
    fvp = learner.fisher_vector_product(0, obs[0], g.float()).double()
    np.testing.assert_allclose(fvp, damped @ g, rtol=1e-3, atol=1e-4)
    direct = torch.linalg.solve(damped, g)
    solved = hatrpo.conjugate_gradient(lambda v: learner.fisher_vector_product(0, obs[0], v).detach(), g.float(),
                                       iterations=4 * len(theta0), residual_tol=1e-12).double()
    np.testing.assert_allclose(solved, direct, rtol=2e-2, atol=2e-3 * direct.abs().max().item())
    # and the few iterations HATRPO takes already point the same way
    few = hatrpo.conjugate_gradient(lambda v: learner.fisher_vector_product(0, obs[0], v).detach(), g.float(), 10)
    assert torch.nn.functional.cosine_similarity(few.double(), direct, dim=0) > 0.9
    # the operator the solve uses (one graph, many products) gives every product the Hessian's
    fisher = learner.fisher_operator(0, obs[0])
    for seed in (6, 7, 8):
        v = torch.as_tensor(np.random.default_rng(seed).normal(size=len(theta0)))
        np.testing.assert_allclose(fisher(v.float()).double(), damped @ v, rtol=1e-3, atol=1e-4)


def test_fisher_operator_of_discrete_actions_is_the_kl_hessian():
    """Discrete actions (two branches, 3 and 2 choices, each its own softmax): every product of
    the operator is the autograd Hessian of the mean categorical ``KL(π_θ⁰ ‖ π_θ)``, summed over
    the branches, at ``θ⁰`` (damped), in float64 (the operator builds ``Jᵀ diag(p) J`` over the
    log-probabilities instead)."""
    branches = (3, 2)
    spec = LearnerSpec(N_AGENTS, OBS_DIM, 0, branches=branches, state_dim=STATE_DIM)
    learner = hatrpo.HATRPO(hatrpo.HATRPOConfig(hidden="4"), spec, seed=3)
    with torch.no_grad():  # logits far from uniform, so that p matters
        for p in learner.member_parameters(1):
            p.add_(0.5 * torch.randn(p.shape, generator=torch.Generator().manual_seed(p.numel())))
    obs = torch.randn(40, OBS_DIM, generator=torch.Generator().manual_seed(4))
    member = learner.actor.net.members[1]
    names = [name for name, _ in member.named_parameters()]
    tensors = [p.detach().double() for p in learner.member_parameters(1)]
    shapes = [t.shape for t in tensors]
    theta0 = torch.cat([t.flatten() for t in tensors])

    def log_probs(theta):
        parts = dict(zip(names, [chunk.view(shape) for chunk, shape in
                                 zip(theta.split([math.prod(s) for s in shapes]), shapes)]))
        logits = member_forward(parts, obs.double())
        return torch.cat([torch.log_softmax(b, -1) for b in logits.split(branches, -1)], -1)

    old = log_probs(theta0).detach()
    fisher = torch.autograd.functional.hessian(lambda t: (old.exp() * (old - log_probs(t))).sum(-1).mean(), theta0)
    damped = fisher + learner.config.cg_damping * torch.eye(len(theta0), dtype=torch.float64)
    operator = learner.fisher_operator(1, obs)
    for seed in (6, 7):
        v = torch.as_tensor(np.random.default_rng(seed).normal(size=len(theta0)))
        np.testing.assert_allclose(operator(v.float()).double(), damped @ v, rtol=1e-3, atol=1e-4)
    assert (damped - learner.config.cg_damping * torch.eye(len(theta0), dtype=torch.float64)).abs().max() > 1e-2


def test_the_line_search_rejects_a_step_that_lowers_the_surrogate(monkeypatch):
    real = hatrpo.conjugate_gradient
    learner = filled("hatrpo")
    obs, actions = stored(learner)
    start = [p.detach().clone() for p in learner.member_parameters(0)]
    with torch.no_grad():
        old = learner.log_prob_entropy(learner.distribution(obs[0], agent=0), actions[0])[0]
    advantages = torch.as_tensor(np.random.default_rng(2).normal(size=obs.shape[1]), dtype=torch.float32)
    result = learner.trust_region_step(0, obs[0], actions[0], old, advantages)
    assert result["fraction"] > 0 and result["improvement"] > 0  # the true direction is taken
    for p, s in zip(learner.member_parameters(0), start):
        p.data.copy_(s)
    monkeypatch.setattr(hatrpo, "conjugate_gradient", lambda *args, **kwargs: -real(*args, **kwargs))
    result = learner.trust_region_step(0, obs[0], actions[0], old, advantages)
    assert result["fraction"] == 0.0
    assert all(torch.equal(p, s) for p, s in zip(learner.member_parameters(0), start))  # the policy is kept


# -- learning --------------------------------------------------------------------------------
INVEST = functools.partial(InvestOrCashState, cash=0.6, payoff=1.0, truncate_prob=0.6)


@pytest.mark.parametrize("name", ["mappo", "happo", "hatrpo"])
def test_learns_to_invest_across_truncations(name):
    """Investing pays 0.99 at the start (γ × payoff) against 0.6 for cashing out, but 60% of the
    episodes are truncated before the payoff: only the bootstrap from the truncated state finds it.
    (Without the input LayerNorm: it maps the states [0, 0, 0] and [1, 1, 1] to one point.)"""
    extra = {"kl_threshold": 0.02} if name == "hatrpo" else {"lr": 3e-3}
    config = CONFIGS[name](n_steps=25, hidden="32,32", critic_lr=3e-3, gamma=0.99, feature_norm=False, **extra)
    learner, returns = MODULES[name].train(config, [INVEST] * 4, 1500, seed=0)
    assert invest_or_cash_return(learner) >= 0.9  # optimum 1.0, cashing out 0.6


@pytest.mark.parametrize("name", ["happo", "hatrpo"])
def test_discrete_choices_learn_to_invest_across_truncations(name):
    """The same task with three choices (invest nothing, half or all): categorical actors."""
    env = functools.partial(InvestOrCashDiscreteState, cash=0.6, payoff=1.0, truncate_prob=0.6)
    extra = {"kl_threshold": 0.02} if name == "hatrpo" else {"lr": 3e-3}
    config = CONFIGS[name](n_steps=25, hidden="32,32", critic_lr=3e-3, gamma=0.99, feature_norm=False, **extra)
    learner, _ = MODULES[name].train(config, [env] * 4, 1500, seed=0)
    assert learner.branches == [3]
    assert invest_or_cash_return(learner) >= 0.9


def test_heterogeneous_agents_need_their_own_policies():
    """The same observation, opposite targets: HAPPO (an actor per agent) reaches the optimum;
    one shared policy (MAPPO with a shared actor: shared-parameter PPO) cannot."""
    def trained(name, **kwargs):
        config = CONFIGS[name](n_steps=20, hidden="32,32", lr=3e-3, critic_lr=3e-3, **kwargs)
        learner, _ = MODULES[name].train(config, [OppositeTargets] * 4, 1000, seed=0)
        return greedy_return(learner, OppositeTargets())

    own, shared = trained("happo"), trained("mappo", share_actor=True)
    assert own >= -0.25  # optimum 0 over the 5 steps
    assert shared <= -1.5  # at best -0.36 per step
    assert own - shared >= 1.2
