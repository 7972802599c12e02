"""Bootstrapping in the off-policy learners (MADDPG, MQF) and their collection loop.

The other learning tests use one-step terminated episodes, where ``γ (1 − d) Q'`` is always
multiplied by zero. Here:

* the TD targets are computed by hand from the target networks, member by member, and compared
  with ``td_target`` (and the target networks, not the online ones, must be what they read);
* a two-step task (:class:`toy_envs.InvestOrCash`) whose optimum needs the bootstrap, with
  episodes cut by a time limit right before their payoff, is learned by MADDPG and MQF;
* ``run_learner`` over ``PettingZooVecEnv`` must store ``terminated = 1`` for terminations
  only and the true last observation (and state) at every episode end.
"""

import functools

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from toy_envs import EpisodeSchedule, InvestOrCash, invest_or_cash_return  # noqa: E402

from baselines import maddpg, mqf  # noqa: E402
from baselines.common.buffers import JointBatch  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402
from baselines.common.loop import run_learner  # noqa: E402
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv  # noqa: E402

GAMMA = 0.8  # not the default: a target that ignores the config's gamma shows
N_AGENTS, OBS_DIM, STATE_DIM, BATCH = 3, 4, 5, 6
TERMINATED = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])  # d of the batch's rows


# -- helpers ------------------------------------------------------------------------------
def member(net, i, x, output=None):
    """Member ``i`` of a ``BatchedMLP`` evaluated on its own, in float64 numpy: ``x (B, in)``."""
    h = np.asarray(x, dtype=np.float64)
    for k, layer in enumerate(net.layers):
        h = h @ layer.weight[i].detach().double().numpy() + layer.bias[i, 0].detach().double().numpy()
        if k < len(net.layers) - 1:
            h = np.maximum(h, 0.0)  # relu between layers
    return np.tanh(h) if output == "tanh" else h


@torch.no_grad()
def perturb(net, seed, scale=0.3):
    """Add Gaussian noise to every parameter of ``net`` (so it differs from its twin)."""
    g = torch.Generator().manual_seed(seed)
    for p in net.parameters():
        p.add_(scale * torch.randn(p.shape, generator=g))


def batch(rng, act_dim, state=False):
    """A hand-made batch: random observations and rewards, terminations ``TERMINATED``."""
    return JointBatch(
        obs=rng.normal(size=(BATCH, N_AGENTS, OBS_DIM)).astype(np.float32),
        actions=rng.uniform(-1, 1, (BATCH, N_AGENTS, act_dim)).astype(np.float32),
        rewards=rng.normal(size=(BATCH, N_AGENTS)).astype(np.float32),
        next_obs=rng.normal(size=(BATCH, N_AGENTS, OBS_DIM)).astype(np.float32),
        terminated=TERMINATED.astype(np.float32),
        state=rng.normal(size=(BATCH, STATE_DIM)).astype(np.float32) if state else None,
        next_state=rng.normal(size=(BATCH, STATE_DIM)).astype(np.float32) if state else None,
    )


def target_of(learner, b, generator_state):
    """``td_target(b)`` with the learner's torch generator at ``generator_state`` (the draws of
    discrete MADDPG's Gumbel samples and MQF's sampled actions), as numpy."""
    learner.generator.set_state(generator_state)
    return learner.td_target(b).numpy()


def make_maddpg(critic_input, branches):
    spec = LearnerSpec(N_AGENTS, OBS_DIM, 0 if branches else 2, branches,
                       state_dim=STATE_DIM if critic_input == "state" else 0)
    config = maddpg.MADDPGConfig(gamma=GAMMA, hidden="16,16", critic_input=critic_input, buffer_size=10)
    learner = maddpg.MADDPG(config, spec, seed=1)
    perturb(learner.actor_target, seed=11)  # the targets differ from the online networks
    perturb(learner.critic_target, seed=12)
    return learner


def make_mqf(mixer, precomputed=0, sets=1):
    config = mqf.MQFConfig(gamma=GAMMA, hidden="16,16", mixer=mixer, rank=2, n_samples=40,
                           precomputed=precomputed, target_sample_sets=sets, buffer_size=10, mixing_embed=8,
                           hypernet_embed=16, double_q=False)  # the reference below: the target's own max
    learner = mqf.MQF(config, LearnerSpec(N_AGENTS, OBS_DIM, 2, state_dim=STATE_DIM if mixer == "qmix" else 0), seed=1)
    perturb(learner.target, seed=13)
    perturb(learner.mixer_target, seed=14)
    return learner


def qmix_by_hand(mixer, q, state):
    """QMIX's mixing (Rashid et al. 2018) from ``mixer``'s weights, in float64 numpy:
    ``w2(s) · ELU(q · |W1(s)| + b1(s)) + V(s)``, the hypernetworks' weights made non-negative."""
    def linear(layer, x):
        return x @ layer.weight.detach().double().numpy().T + layer.bias.detach().double().numpy()

    def two(seq, x):
        return linear(seq[2], np.maximum(linear(seq[0], x), 0.0))

    s = np.asarray(state, dtype=np.float64)
    w1 = np.abs(two(mixer.hyper_w1, s)).reshape(len(s), q.shape[1], -1)
    pre = np.einsum("bi,bie->be", q, w1) + linear(mixer.hyper_b1, s)
    hidden = np.where(pre > 0, pre, np.expm1(np.minimum(pre, 0.0)))
    return (hidden * np.abs(two(mixer.hyper_w2, s))).sum(1) + two(mixer.value, s)[:, 0]


# -- 1. the targets by hand -----------------------------------------------------------------
def maddpg_reference(learner, b, generator_state):
    """y_i = r_i + γ (1 − d) Q'_i(x', μ'_1(o'_1), …, μ'_N(o'_N)) from the target networks,
    member by member; discrete actors' Gumbel samples replay the generator's draws (one
    ``(agents, B, choices)`` draw per branch, in branch order)."""
    logits = [member(learner.actor_target, j, b.next_obs[:, j], None if learner.branches else "tanh")
              for j in range(N_AGENTS)]
    if learner.branches:
        g = torch.Generator().manual_seed(0)
        g.set_state(generator_state)
        noise = [torch.rand((N_AGENTS, BATCH, n), generator=g).double().numpy() for n in learner.branches]
        starts = np.cumsum([0, *learner.branches])
        actions = []
        for j in range(N_AGENTS):
            one_hots = []
            for k, n in enumerate(learner.branches):
                gumbel = -np.log(-np.log(noise[k][j]))
                one_hots.append(np.eye(n)[np.argmax(logits[j][:, starts[k]:starts[k + 1]] + gumbel, axis=1)])
            actions.append(np.concatenate(one_hots, axis=1))
    else:
        actions = logits
    context = b.next_state if learner.state_dim else b.next_obs.reshape(BATCH, -1)  # agent-major
    x = np.concatenate([context, *actions], axis=1)  # the joint action agent-major
    y = [b.rewards[:, i] + GAMMA * (1.0 - b.terminated) * member(learner.critic_target, i, x)[:, 0]
         for i in range(N_AGENTS)]
    return np.stack(y)[:, :, None]  # (agents, B, 1)


@pytest.mark.parametrize("critic_input, branches", [("obs", None), ("state", None), ("obs", (3, 2)), ("state", (3, 2))])
def test_maddpg_td_target_by_hand(critic_input, branches):
    learner = make_maddpg(critic_input, branches)
    b = batch(np.random.default_rng(0), learner.act_dim, state=critic_input == "state")
    start = learner.generator.get_state()
    y = target_of(learner, b, start)
    assert y.shape == (N_AGENTS, BATCH, 1)
    np.testing.assert_allclose(y, maddpg_reference(learner, b, start), rtol=1e-5, atol=1e-5)
    done = TERMINATED == 1.0
    np.testing.assert_allclose(y[:, done, 0], b.rewards[done].T, rtol=1e-6)  # no bootstrap after a termination
    assert np.abs(y[:, ~done, 0] - b.rewards[~done].T).mean() > 0.1  # ...but everywhere else


def basis_by_hand(alpha, actions):
    """Legendre basis ``φ_α(a) = Π_j P_{α_j}(a_j)``: ``actions (..., d)`` -> ``(..., K)``."""
    actions = np.asarray(actions, dtype=np.float64)
    legendre = np.polynomial.legendre.legval
    return np.stack([np.prod([legendre(actions[..., j], np.eye(alpha.max() + 1)[a[j]]) for j in range(len(a))],
                             axis=0) for a in alpha], axis=-1)


def recording(learner):
    """Wrap ``learner._samples`` to record the sampled actions every greedy choice scores."""
    calls, original = [], learner._samples

    def samples(sets=1):
        out = original(sets)
        calls.append(out[0].detach().double().numpy())
        return out

    learner._samples = samples
    return calls


def mqf_reference(learner, b, samples):
    """VDN: y = mean_i r_i + γ (1 − d) Σ_i max_a Q'_i(o'_i, a); none: y_i = r_i + γ (1 − d)
    max_a Q'_i(o'_i, a): Q'_i(o, a) = c'_i(o) · φ(a) / max(1, |α|)^2 from the target network,
    the max over the sampled actions ``samples (sets, n, d)``, the (agent, row) pairs taking the
    sets in equal contiguous shares, agent-major."""
    alpha = learner.basis.alpha
    scale = np.maximum(np.linalg.norm(alpha, axis=1), 1.0) ** -learner.config.coefficient_scaling
    sets = len(samples)
    per_set = -(-N_AGENTS * BATCH // sets)
    best = np.zeros((BATCH, N_AGENTS))
    for i in range(N_AGENTS):
        c = member(learner.target, i, b.next_obs[:, i]) * scale  # (B, K)
        for row in range(BATCH):
            q = basis_by_hand(alpha, samples[(i * BATCH + row) // per_set]) @ c[row]
            best[row, i] = q.max()
    not_done = 1.0 - b.terminated
    if learner.config.mixer == "vdn":
        return b.rewards.mean(axis=1) + GAMMA * not_done * best.sum(axis=1)
    if learner.config.mixer == "qmix":  # the target mixer on the next state
        return b.rewards.mean(axis=1) + GAMMA * not_done * qmix_by_hand(learner.mixer_target, best, b.next_state)
    return b.rewards + GAMMA * not_done[:, None] * best


@pytest.mark.parametrize("mixer, precomputed, sets", [("vdn", 0, 1), ("vdn", 500, 1), ("vdn", 500, 3),
                                                      ("qmix", 0, 1), ("qmix", 500, 3),
                                                      ("none", 0, 1), ("none", 500, 3)])
def test_mqf_td_target_by_hand(mixer, precomputed, sets):
    learner = make_mqf(mixer, precomputed, sets)
    b = batch(np.random.default_rng(1), 2, state=mixer == "qmix")
    calls = recording(learner)
    y = target_of(learner, b, learner.generator.get_state())
    assert len(calls) == 1 and calls[0].shape == (sets, 40, 2)  # one draw of the sets for the whole batch
    joint = mixer in ("vdn", "qmix")
    assert y.shape == ((BATCH,) if joint else (BATCH, N_AGENTS))
    np.testing.assert_allclose(y, mqf_reference(learner, b, calls[0]), rtol=1e-5, atol=1e-5)
    done = TERMINATED == 1.0
    team = b.rewards.mean(axis=1) if joint else b.rewards
    np.testing.assert_allclose(y[done], team[done], rtol=1e-6)
    assert np.abs(y[~done] - team[~done]).mean() > 0.1


LEARNERS = {
    "maddpg": lambda: make_maddpg("obs", None),
    "maddpg-state": lambda: make_maddpg("state", None),
    "maddpg-discrete": lambda: make_maddpg("obs", (3, 2)),
    "mqf-vdn": lambda: make_mqf("vdn", 500, 3),
    "mqf-qmix": lambda: make_mqf("qmix", 500, 3),
    "mqf-none": lambda: make_mqf("none"),
}


@pytest.mark.parametrize("name", LEARNERS)
def test_targets_read_the_target_networks_not_the_online_ones(name):
    learner = LEARNERS[name]()
    b = batch(np.random.default_rng(2), learner.act_dim, state=learner.state_dim > 0)
    start = learner.generator.get_state()
    y = target_of(learner, b, start)
    qmix = isinstance(learner, mqf.MQF) and learner.config.mixer == "qmix"
    online = ("actor", "critic") if isinstance(learner, maddpg.MADDPG) else ("net", "mixer") if qmix else ("net",)
    targets = (("actor_target", "critic_target") if isinstance(learner, maddpg.MADDPG)
               else ("target", "mixer_target") if qmix else ("target",))
    for k, attr in enumerate(online):
        perturb(getattr(learner, attr), seed=20 + k, scale=1.0)
    np.testing.assert_array_equal(target_of(learner, b, start), y)  # the online networks play no part
    done = TERMINATED == 1.0
    for k, attr in enumerate(targets):
        before = target_of(learner, b, start)
        perturb(getattr(learner, attr), seed=30 + k, scale=1.0)
        after = target_of(learner, b, start)
        np.testing.assert_array_equal(after[..., done, :] if after.ndim == 3 else after[done],
                                      before[..., done, :] if before.ndim == 3 else before[done])
        changed = np.abs(after - before)
        changed = changed[:, ~done] if changed.ndim == 3 else changed[~done]
        assert np.count_nonzero(changed > 1e-4) >= changed.size // 2, f"{attr} hardly changes the bootstrapped targets"


# -- 2. a task whose optimum needs the bootstrap, with truncations -------------------------
# InvestOrCash: investing everything (a = +1) returns 1.0 per untruncated episode, cashing out
# (a = -1) 0.6. 60% of the training episodes are truncated right before their payoff: a learner
# that treats those as terminations values investing at 0.4 * 0.99 < 0.6 and cashes out, as does
# one without the bootstrap (checked: both end at about 0.6).
TRAIN_ENV = functools.partial(InvestOrCash, cash=0.6, payoff=1.0, truncate_prob=0.6)
START = np.zeros((1, 2, 3), dtype=np.float32)  # both agents' first observation


def check_training(learner, returns, steps):
    """The training run saw both kinds of episode end: phase-1 rows terminate, phase-0 rows do
    not (their episodes go on, or are truncated: about 60% of the episodes)."""
    n = len(learner.buffer)
    assert n == 4 * steps
    first = learner.buffer.obs[:n, 0, 0] == 0.0  # phase-0 rows
    terminated = learner.buffer.terminated[:n]
    assert (terminated[~first] == 1.0).all() and (terminated[first] == 0.0).all()
    truncated = len(returns) - np.count_nonzero(~first)  # episodes that ended without reaching phase 1
    assert 0.5 < truncated / len(returns) < 0.7


def test_maddpg_learns_to_invest_across_truncations():
    config = maddpg.MADDPGConfig(learning_starts=100, batch_size=64, tau=0.02, hidden="32,32", gamma=0.99,
                                 actor_lr=3e-3, critic_lr=3e-3, noise_start=0.3, noise_end=0.1,
                                 noise_anneal_steps=1000)
    learner, returns = maddpg.train(config, [TRAIN_ENV] * 4, 1000, seed=0)
    assert invest_or_cash_return(learner, episodes=1) >= 0.9  # optimum 1.0, cashing out 0.6
    # the critics' value of the start with the greedy actions: 0.99 (γ × payoff); without the
    # bootstrap or with truncations as terminations it is about 0.6 (cashing out)
    x = torch.cat((torch.zeros(1, 6), torch.as_tensor(learner.act(START), dtype=torch.float32).reshape(1, -1)), 1)
    value = learner.critic(x.expand(2, -1, -1)).detach().numpy().ravel()
    np.testing.assert_allclose(value, 0.99, atol=0.08)
    check_training(learner, returns, 1000)


def test_mqf_vdn_learns_to_invest_across_truncations():
    config = mqf.MQFConfig(learning_starts=100, batch_size=64, tau=0.02, hidden="32,32", gamma=0.99, n_samples=200,
                           rank=2, noise_start=0.3, noise_end=0.1, noise_anneal_steps=600, mixer="vdn")
    learner, returns = mqf.train(config, [TRAIN_ENV] * 4, 600, seed=0)
    assert invest_or_cash_return(learner) >= 0.9
    with torch.no_grad():
        _, values = learner.greedy(learner.net, torch.as_tensor(START))
    assert float(values.sum()) == pytest.approx(0.99, abs=0.08)  # Q_tot of the start: γ × payoff
    check_training(learner, returns, 600)


# -- 3. what the collection loop stores at episode ends ------------------------------------
SCHEDULES = [
    ((3, "term"), (2, "trunc"), (1, "trunc"), (2, "both"), (3, "mixed")),
    ((2, "trunc"), (1, "term"), (3, "both"), (2, "mixed"), (1, "trunc"), (2, "term")),
]
STEPS = 14  # both copies go through at least one whole schedule, ending at different steps


def expected_transitions(schedule, steps):
    """The rows one copy of :class:`EpisodeSchedule` must leave in the buffer, step by step."""
    rows, episode, t = [], 0, 0
    for _ in range(steps):
        length, end = schedule[episode % len(schedule)]
        last = t + 1 == length
        rows.append({
            "obs": [[episode, t, i] for i in range(2)],
            "next_obs": [[episode, t + 1, i] for i in range(2)],  # the true last one at an end
            "rewards": [10 * episode + t + 1] * 2,
            "terminated": float(last and end != "trunc"),  # "both" and "mixed" include a termination
            "state": [-episode, -t], "next_state": [-episode, -(t + 1)],
            "end": end if last else None,
        })
        episode, t = (episode + 1, 0) if last else (episode, t + 1)
    return rows


@pytest.mark.parametrize("critic_input", ["obs", "state"])
def test_loop_stores_terminations_truncations_and_true_last_observations(critic_input):
    fns = [functools.partial(EpisodeSchedule, s) for s in SCHEDULES]
    venv = PettingZooVecEnv(fns, state=critic_input == "state")
    config = maddpg.MADDPGConfig(learning_starts=10_000, critic_input=critic_input, hidden="8", buffer_size=100)
    learner = maddpg.make_learner(config, venv)
    assert learner.state_dim == (2 if critic_input == "state" else 0)
    returns = run_learner(learner, venv, STEPS, seed=0)
    venv.close()
    buf = learner.buffer
    assert len(buf) == STEPS * len(SCHEDULES)
    ends, expected_returns, running = set(), [], np.zeros(len(SCHEDULES))
    rows = [expected_transitions(schedule, STEPS) for schedule in SCHEDULES]
    for step in range(STEPS):
        for c in range(len(SCHEDULES)):
            row, k = rows[c][step], step * len(SCHEDULES) + c  # one step's transitions are stored together
            where = f"copy {c}, step {step} ({row['end'] or 'no end'})"
            np.testing.assert_array_equal(buf.obs[k], row["obs"], err_msg=where)
            np.testing.assert_array_equal(buf.next_obs[k], row["next_obs"], err_msg=where)
            np.testing.assert_array_equal(buf.rewards[k], row["rewards"], err_msg=where)
            assert buf.terminated[k] == row["terminated"], where
            if critic_input == "state":
                np.testing.assert_array_equal(buf.state[k], row["state"], err_msg=where)
                np.testing.assert_array_equal(buf.next_state[k], row["next_state"], err_msg=where)
            ends.add(row["end"])
            running[c] += row["rewards"][0]
            if row["end"]:
                expected_returns.append(running[c])
                running[c] = 0.0
    assert ends == {None, "term", "trunc", "both", "mixed"}  # every kind of end was checked
    assert returns == expected_returns
