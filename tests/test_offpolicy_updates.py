"""One update of each off-policy learner recomputed by hand, on a tiny batch, and the parts they share.

For MADDPG, MQF (VDN, independent, QMIX; with and without double Q) and MAAC: the TD target (the
target networks, the next observation and state, terminations, gamma), the losses, the gradient
every optimiser is handed (after clipping, which the settings here make active), the optimiser's
first Adam step on every parameter (so every network is in an optimiser, at its step size), and the
Polyak step of every target network by exactly tau. The references are plain torch from the
networks' weights, member by member (never the learners' own forward code); the learners' random
draws are replayed from their generator or recorded. Then: the replay buffer, per-member gradient
clipping, the batched MLP's output and initialisation, QMIX's mixer, and behaviour cloning (which
networks receive the clone, and each slot's model fitted on its own slot's rows).
"""

import copy
import dataclasses
import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from torch.nn import functional as F  # noqa: E402

from baselines import maac, maddpg, mqf  # noqa: E402
from by_hand import record_steps  # noqa: E402
from baselines.common import demonstrations  # noqa: E402
from baselines.common.buffers import JointBatch, JointReplayBuffer  # noqa: E402
from baselines.common.mixers import QMixer  # noqa: E402
from baselines.common.nets import BatchedLinear, BatchedMLP, clip_grad_norm_per_member  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402

GAMMA, TAU, ADAM_EPS = 0.8, 0.3, 1e-8  # not the defaults: a rule that ignores the config's shows
N, OBS, STATE, BATCH = 3, 4, 5, 6
TERMINATED = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0], dtype=np.float32)
GRAD = {"rtol": 1e-4, "atol": 1e-7}  # float32 sums in another order


# -- helpers --------------------------------------------------------------------------------------
@torch.no_grad()
def perturb(module, seed, scale=0.3):
    """Gaussian noise on every parameter (a target that differs from its online network)."""
    g = torch.Generator().manual_seed(seed)
    for p in module.parameters():
        p.add_(scale * torch.randn(p.shape, generator=g))


def member(net, i, x, act=torch.relu, out=None):
    """Member ``i`` of a ``BatchedMLP`` by hand: ``x @ W_i + b_i`` per layer, ``act`` between."""
    for k, layer in enumerate(net.layers):
        x = x @ layer.weight[i] + layer.bias[i, 0]
        if k < len(net.layers) - 1:
            x = act(x)
    return torch.tanh(x) if out == "tanh" else x


def linear(layer, x):
    return x @ layer.weight.T + layer.bias


def make_batch(seed, act_dim, state=False, n=N):
    rng = np.random.default_rng(seed)
    f = np.float32
    return JointBatch(obs=rng.normal(size=(BATCH, n, OBS)).astype(f), actions=rng.uniform(-1, 1, (BATCH, n, act_dim)).astype(f),
                      rewards=rng.normal(size=(BATCH, n)).astype(f), next_obs=rng.normal(size=(BATCH, n, OBS)).astype(f),
                      terminated=TERMINATED.copy(),
                      state=rng.normal(size=(BATCH, STATE)).astype(f) if state else None,
                      next_state=rng.normal(size=(BATCH, STATE)).astype(f) if state else None)


def with_batch(learner, batch):
    """Every update of ``learner`` samples ``batch`` (the buffer is tested on its own below)."""
    learner.buffer.sample = lambda size, rng: batch
    return batch


def clip_by_hand(grads, max_norm):
    """``clip_grad_norm_``: every gradient times ``min(1, max_norm / (‖all‖ + 1e-6))``."""
    norm = torch.sqrt(sum(g.square().sum() for g in grads))
    assert norm > max_norm, "the test's clipping must be active"
    return [g * (max_norm / (norm + 1e-6)) for g in grads]


def assert_grads(handed, expected):
    assert len(handed) == len(expected)
    for got, want in zip(handed, expected):
        assert got is not None, "a parameter got no gradient"
        torch.testing.assert_close(got, want, **GRAD)


def assert_adam_first_step(before, after, handed, lr, weight_decay=0.0):
    """Adam's first step moves every parameter by ``lr · g / (|g| + eps)`` (``g`` with the L2 term)."""
    for p0, p1, g in zip(before, after, handed):
        g = g + weight_decay * p0
        torch.testing.assert_close(p1.detach(), p0.detach() - lr * g / (g.abs() + ADAM_EPS), rtol=1e-5, atol=1e-6)


def assert_polyak(target_before, target_after, online_after, tau=TAU):
    for t0, t1, s in zip(target_before.parameters(), target_after.parameters(), online_after.parameters()):
        torch.testing.assert_close(t1.detach(), (1 - tau) * t0.detach() + tau * s.detach(), rtol=1e-5, atol=1e-6)


def scalar(x):
    return float(x.detach())


def params(module):
    return list(module.parameters())


# -- MADDPG ---------------------------------------------------------------------------------------
LOW, HIGH = (-2.0, 0.0), (2.0, 4.0)  # the env's box: demonstrations are rescaled from it


def maddpg_learner(critic_input):
    config = maddpg.MADDPGConfig(gamma=GAMMA, tau=TAU, hidden="8,8", batch_size=BATCH, buffer_size=10, grad_clip=0.02,
                                 actor_lr=1e-3, critic_lr=2e-3, critic_input=critic_input)
    spec = LearnerSpec(N, OBS, 2, state_dim=STATE if critic_input == "state" else 0, action_low=LOW, action_high=HIGH)
    learner = maddpg.MADDPG(config, spec, seed=1)
    perturb(learner.actor_target, 11)
    perturb(learner.critic_target, 12)
    return learner


@pytest.mark.parametrize("critic_input", ["state", "obs"])
def test_maddpg_update_by_hand(critic_input):
    """Critics: ``y_i = r_i + γ (1 − d) Q'_i(x', μ'(o'))`` from the target networks and the next
    state (or all next observations), mean squared error over agents and rows, gradient clipped
    at ``grad_clip``. Actors (on the critics after their step): agent ``i`` ascends ``Q_i`` with
    its own action from ``μ_i`` and the others' as stored, plus the kept demonstrations' loss
    (``weight`` × squared error from the action rescaled to [-1, 1]), clipped. Then both targets
    move by tau."""
    learner = maddpg_learner(critic_input)
    b = with_batch(learner, make_batch(0, 2, state=critic_input == "state"))
    demo_obs = torch.randn(N, 9, OBS)
    demo_actions = torch.rand(N, 9, 2) * (torch.tensor(HIGH) - torch.tensor(LOW)) + torch.tensor(LOW)
    learner.keep_demonstrations(demo_obs, demo_actions, 0.7)
    actor0, critic0 = copy.deepcopy(learner.actor), copy.deepcopy(learner.critic)
    actor_t0, critic_t0 = copy.deepcopy(learner.actor_target), copy.deepcopy(learner.critic_target)
    generator = torch.Generator().manual_seed(0)
    generator.set_state(learner.generator.get_state())
    critic_steps = record_steps(learner.critic_opt, params(learner.critic))
    actor_steps = record_steps(learner.actor_opt, params(learner.actor))
    losses = learner.update()

    obs, actions, next_obs = (torch.as_tensor(a) for a in (b.obs, b.actions, b.next_obs))
    rewards, not_done = torch.as_tensor(b.rewards), 1.0 - torch.as_tensor(b.terminated)
    if critic_input == "state":
        context, next_context = torch.as_tensor(b.state), torch.as_tensor(b.next_state)
    else:
        context, next_context = obs.reshape(BATCH, -1), next_obs.reshape(BATCH, -1)
    with torch.no_grad():
        next_actions = [member(actor_t0, j, next_obs[:, j], out="tanh") for j in range(N)]
        x_next = torch.cat([next_context, *next_actions], dim=1)
        y = [rewards[:, i] + GAMMA * not_done * member(critic_t0, i, x_next)[:, 0] for i in range(N)]
    x = torch.cat([context, *actions.unbind(1)], dim=1)
    critic_loss = torch.stack([(member(critic0, i, x)[:, 0] - y[i]).square() for i in range(N)]).mean()
    assert losses["train/critic_loss"] == pytest.approx(scalar(critic_loss), rel=1e-5)
    grads = clip_by_hand(torch.autograd.grad(critic_loss, params(critic0)), 0.02)
    assert len(critic_steps) == 1
    assert_grads(critic_steps[0], grads)
    assert_adam_first_step(params(critic0), params(learner.critic), critic_steps[0], lr=2e-3)

    mu = [member(actor0, i, obs[:, i], out="tanh") for i in range(N)]
    values = []
    for i in range(N):
        joint = [mu[i] if j == i else actions[:, j] for j in range(N)]
        values.append(member(learner.critic, i, torch.cat([context, *joint], dim=1))[:, 0])  # the critics after their step
    index = torch.randint(9, (BATCH,), generator=generator)
    low, high = torch.tensor(LOW), torch.tensor(HIGH)
    target = (demo_actions[:, index] - low) / (high - low) * 2 - 1
    log_lik = torch.stack([-(member(actor0, i, demo_obs[i, index], out="tanh") - target[i]).square().sum(-1)
                           for i in range(N)])
    actor_loss = -torch.stack(values).mean() - 0.7 * log_lik.mean()
    assert losses["train/actor_loss"] == pytest.approx(scalar(actor_loss), rel=1e-5)
    grads = clip_by_hand(torch.autograd.grad(actor_loss, params(actor0)), 0.02)
    assert len(actor_steps) == 1
    assert_grads(actor_steps[0], grads)
    assert_adam_first_step(params(actor0), params(learner.actor), actor_steps[0], lr=1e-3)

    assert_polyak(critic_t0, learner.critic_target, learner.critic)
    assert_polyak(actor_t0, learner.actor_target, learner.actor)


def test_maddpg_critics_only_update_moves_the_critic_target_by_tau():
    """``update(actors=False)``: the critics' step and their target's Polyak step; the actors and
    their targets as they were."""
    learner = maddpg_learner("state")
    with_batch(learner, make_batch(1, 2, state=True))
    actor0, actor_t0, critic_t0 = (copy.deepcopy(m) for m in (learner.actor, learner.actor_target, learner.critic_target))
    learner.update(actors=False)
    assert_polyak(critic_t0, learner.critic_target, learner.critic)
    for a, b in itertools.chain(zip(params(actor0), params(learner.actor)), zip(params(actor_t0), params(learner.actor_target))):
        assert torch.equal(a, b)


def straight_through_argmax(logits, branches):
    """A deterministic stand-in for the Gumbel samples: per branch the argmax's one-hot, with
    the gradient of the softmax."""
    parts = []
    for p in torch.split(logits, branches, dim=-1):
        soft = torch.softmax(p, -1)
        parts.append(F.one_hot(p.argmax(-1), p.shape[-1]).to(p.dtype) - soft.detach() + soft)
    return torch.cat(parts, -1)


def test_maddpg_discrete_actor_loss_by_hand():
    """Discrete actors: agent ``i``'s one-hot (straight-through sample of its logits) replaces
    its stored action in ``Q_i``, plus the official code's ``1e-3 · mean(logits²)``."""
    branches = [3, 2]
    config = maddpg.MADDPGConfig(gamma=GAMMA, tau=TAU, hidden="8", batch_size=BATCH, buffer_size=10, grad_clip=100.0,
                                 critic_input="obs")
    learner = maddpg.MADDPG(config, LearnerSpec(N, OBS, 0, tuple(branches)), seed=2)
    rng = np.random.default_rng(3)
    b = make_batch(3, 5)
    choices = [np.eye(n, dtype=np.float32)[rng.integers(0, n, (BATCH, N))] for n in branches]
    with_batch(learner, dataclasses.replace(b, actions=np.concatenate(choices, -1)))
    learner._sample = lambda logits: straight_through_argmax(logits, branches)
    actor0 = copy.deepcopy(learner.actor)
    steps = record_steps(learner.actor_opt, params(learner.actor))
    losses = learner.update()
    obs, actions = torch.as_tensor(b.obs), torch.as_tensor(np.concatenate(choices, -1))
    logits = [member(actor0, i, obs[:, i]) for i in range(N)]
    values = []
    for i in range(N):
        joint = [straight_through_argmax(logits[i], branches) if j == i else actions[:, j] for j in range(N)]
        values.append(member(learner.critic, i, torch.cat([obs.reshape(BATCH, -1), *joint], 1))[:, 0])
    loss = -torch.stack(values).mean() + 1e-3 * torch.stack(logits).square().mean()
    assert losses["train/actor_loss"] == pytest.approx(scalar(loss), rel=1e-5)
    assert_grads(steps[0], torch.autograd.grad(loss, params(actor0)))


# -- MQF: VDN, independent, QMIX ------------------------------------------------------------------
RANK = 2
ALPHA = np.array([a for a in itertools.product(range(RANK + 1), repeat=2) if sum(a) <= RANK])  # lexicographic
SCALE = torch.as_tensor(np.maximum(np.linalg.norm(ALPHA, axis=1), 1.0) ** -2.0, dtype=torch.float32)


def legendre_features(a):
    """``φ_α(a) = Π_j P_{α_j}(a_j)`` with P_0 = 1, P_1 = x, P_2 = (3x² − 1) / 2: ``(..., 2) -> (..., K)``."""
    table = torch.stack([torch.ones_like(a), a, (3 * a.square() - 1) / 2], dim=-1)  # (..., 2, 3)
    return torch.stack([table[..., 0, a0] * table[..., 1, a1] for a0, a1 in ALPHA], dim=-1)


def mix_by_hand(mixer, q, state):
    """QMIX: ``w2(s) · ELU(q · |W1(s)| + b1(s)) + V(s)``, hypernetworks of two layers."""
    two = [lambda x, s=seq: linear(s[2], torch.relu(linear(s[0], x))) for seq in (mixer.hyper_w1, mixer.hyper_w2, mixer.value)]
    w1 = two[0](state).abs().view(len(state), q.shape[1], -1)
    hidden = F.elu(torch.einsum("bi,bie->be", q, w1) + linear(mixer.hyper_b1, state))
    return (hidden * two[1](state).abs()).sum(1) + two[2](state)[:, 0]


def mqf_learner(mixer, double_q=True, sets=2):
    config = mqf.MQFConfig(gamma=GAMMA, tau=TAU, hidden="8", rank=RANK, n_samples=30, precomputed=0,
                           target_sample_sets=sets, batch_size=BATCH, buffer_size=10, grad_clip=0.02, lr=2e-3,
                           mixer=mixer, mixing_embed=4, hypernet_embed=6, double_q=double_q)
    learner = mqf.MQF(config, LearnerSpec(N, OBS, 2, state_dim=STATE if mixer == "qmix" else 0), seed=4)
    perturb(learner.target, 13)
    if mixer == "qmix":
        perturb(learner.mixer, 14, scale=1.0)  # non-trivial hypernetworks: far from the VDN sum
        learner.mixer_target.load_state_dict(learner.mixer.state_dict())
        perturb(learner.mixer_target, 15)
    return learner


def mqf_q(net, i, obs, actions):
    """``Q_i(o, a) = Σ_α c_α(o) φ_α(a) / max(1, |α|)²`` from member ``i`` of ``net``."""
    return ((member(net, i, obs) * SCALE) * legendre_features(actions)).sum(-1)


def mqf_next_values(learner, net0, target0, next_obs, samples, double_q):
    """Every agent's bootstrap value ``(B, agents)``: over the sampled actions of its row's set
    (rows agent-major, equal contiguous shares), the target's best value, or (double Q) the
    target's value of the online network's best action."""
    sets = len(samples)
    per_set = -(-N * BATCH // sets)
    features = legendre_features(samples)  # (sets, n, K)
    values = torch.zeros(BATCH, N)
    for i in range(N):
        online, target = member(net0, i, next_obs[:, i]) * SCALE, member(target0, i, next_obs[:, i]) * SCALE
        for row in range(BATCH):
            table = features[(i * BATCH + row) // per_set]
            choose = table @ (online if double_q else target)[row]
            values[row, i] = (table @ target[row])[choose.argmax()]
    return values


@pytest.mark.parametrize("double_q", [True, False])
@pytest.mark.parametrize("mixer", ["vdn", "none", "qmix"])
def test_mqf_update_by_hand(mixer, double_q):
    """The TD target (VDN: ``mean_i r_i + γ (1 − d) Σ_i Q'_i``; independent: per agent; QMIX: the
    target mixer of the agents' values on the next state), the next action from the sampled
    actions (double Q: chosen by the online network, valued by the target), the online ``Q_tot``
    (the sum, each agent's own, or the online mixer on the state), the mean squared error, one
    gradient clipped over the agents' networks and the mixer together, Adam's first step on every
    parameter of both, and both targets moved by tau."""
    learner = mqf_learner(mixer, double_q)
    b = with_batch(learner, make_batch(5, 2, state=mixer == "qmix"))
    net0, target0, mixer0, mixer_t0 = (copy.deepcopy(m) for m in (learner.net, learner.target, learner.mixer,
                                                                    learner.mixer_target))
    generator = torch.Generator().manual_seed(0)
    generator.set_state(learner.generator.get_state())
    together = params(learner.net) + params(learner.mixer)
    steps = record_steps(learner.optimizer, together)
    losses = learner.update()

    obs, actions, next_obs = (torch.as_tensor(a) for a in (b.obs, b.actions, b.next_obs))
    rewards, not_done = torch.as_tensor(b.rewards), 1.0 - torch.as_tensor(b.terminated)
    samples = torch.rand((2, 30, 2), generator=generator) * 2 - 1  # the target's draw: 2 sets of 30
    with torch.no_grad():
        v = mqf_next_values(learner, net0, target0, next_obs, samples, double_q)
        if double_q:  # the online network's choice is not the target's (else the test proves nothing)
            assert (v != mqf_next_values(learner, net0, target0, next_obs, samples, False)).any()
    q = torch.stack([mqf_q(net0, i, obs[:, i], actions[:, i]) for i in range(N)], dim=1)  # (B, agents)
    if mixer == "vdn":
        y, q_tot = rewards.mean(1) + GAMMA * not_done * v.sum(1), q.sum(1)
    elif mixer == "none":
        y, q_tot = rewards + GAMMA * not_done[:, None] * v, q
    else:
        with torch.no_grad():
            y = rewards.mean(1) + GAMMA * not_done * mix_by_hand(mixer_t0, v, torch.as_tensor(b.next_state))
        q_tot = mix_by_hand(mixer0, q, torch.as_tensor(b.state))
        assert (q_tot - q.sum(1)).abs().min() > 0.1  # QMIX here is far from the VDN sum
    loss = (q_tot - y).square().mean()
    assert losses["train/td_loss"] == pytest.approx(scalar(loss), rel=1e-5)
    both = params(net0) + params(mixer0)
    grads = clip_by_hand(torch.autograd.grad(loss, both), 0.02)
    assert len(steps) == 1
    assert_grads(steps[0], grads)
    assert_adam_first_step(both, together, steps[0], lr=2e-3)
    assert_polyak(target0, learner.target, learner.net)
    assert_polyak(mixer_t0, learner.mixer_target, learner.mixer)


def test_every_parameter_of_the_qmix_mixer_is_in_the_optimiser():
    learner = mqf_learner("qmix")
    optimised = {id(p) for group in learner.optimizer.param_groups for p in group["params"]}
    assert {id(p) for p in learner.mixer.parameters()} <= optimised
    assert {id(p) for p in learner.net.parameters()} <= optimised
    assert not {id(p) for p in itertools.chain(learner.target.parameters(), learner.mixer_target.parameters())} & optimised


def test_double_q_is_the_default_and_older_checkpoints_load_without_it(tmp_path):
    """PyMARL's QMIX, VDN and IQL configs all set ``double_q: True``, and so does MQF for every
    mixer; a checkpoint saved before the option existed was trained without it."""
    import io
    import zipfile

    for mixer in mqf.MIXERS:
        assert mqf.MQFConfig(mixer=mixer).double_q is True
    learner = mqf.MQF(mqf.MQFConfig(n_samples=20), LearnerSpec(N, OBS, 2))
    path = str(tmp_path / "old.zip")
    learner.save(path)
    with zipfile.ZipFile(path) as archive:
        data = torch.load(io.BytesIO(archive.read("learner.pt")), weights_only=False)
    del data["config"]["double_q"]
    torch.save(data, path)
    assert mqf.MQF.load(path).config.double_q is False


def test_qmix_mixer_by_hand():
    """The mixer's forward against the formula, with hypernetworks far from constant."""
    torch.manual_seed(6)
    mixer = QMixer(N, STATE, embed=4, hypernet_embed=6)
    perturb(mixer, 16, scale=1.0)
    q, state = torch.randn(8, N) * 2, torch.randn(8, STATE)
    torch.testing.assert_close(mixer(q, state), mix_by_hand(mixer, q, state), rtol=1e-5, atol=1e-5)
    assert (mixer(q, state) - q.sum(1)).abs().min() > 0.1


def test_mqf_exploration_stays_in_the_box():
    learner = mqf.MQF(mqf.MQFConfig(n_samples=20), LearnerSpec(N, OBS, 2), seed=0)
    actions = learner.act(np.random.default_rng(0).normal(size=(50, N, OBS)), noise=3.0)
    assert np.abs(actions).max() <= 1.0 and (np.abs(actions) == 1.0).mean() > 0.3


# -- MAAC -----------------------------------------------------------------------------------------
def maac_learner(continuous=False, **kwargs):
    config = maac.MAACConfig(gamma=GAMMA, tau=TAU, hidden="8", critic_hidden=8, attend_heads=2, batch_size=BATCH,
                             buffer_size=10, alpha=0.2, grad_clip=0.05, critic_grad_clip=0.02, actor_lr=1e-3,
                             critic_lr=2e-3, attention_penalty=0.05, logit_penalty=0.01, baseline_samples=3,
                             **{"norm_inputs": False, **kwargs})
    spec = (LearnerSpec(N, OBS, 2, action_low=(-1.0, -1.0), action_high=(1.0, 1.0)) if continuous
            else LearnerSpec(N, OBS, branches=(2, 2)))
    learner = maac.MAAC(config, spec, seed=7)
    perturb(learner.actor_target, 17)
    perturb(learner.critic_target, 18)
    return learner


def leaky(x):
    return F.leaky_relu(x, 0.01)


def attention_by_hand(critic, obs, actions, continuous=False):
    """The attention critic (inputs not normalised): ``e_i = g_i(o_i, a_i)``, ``s_i = h_i(o_i)``,
    per head ``x_i = Σ_{j≠i} softmax_j(q_i·k_j / √d) v_j``, ``f_i(s_i or e_i, x_i)``. Returns every
    agent's head output ``(agents, B, out)`` and the logits ``{(i, j, head): (B,)}``."""
    n, hidden, heads = obs.shape[0], critic.hidden, critic.heads
    d = hidden // heads
    enc, st = critic.encoder, critic.state_encoder
    e = [leaky(torch.cat((obs[i], actions[i]), -1) @ enc.weight[i] + enc.bias[i, 0]) for i in range(n)]
    s = [leaky(obs[i] @ st.weight[i] + st.bias[i, 0]) for i in range(n)]
    keys = [e[j] @ critic.keys.weight.T for j in range(n)]
    values = [leaky(linear(critic.values, e[j])) for j in range(n)]
    logits, outs = {}, []
    for i in range(n):
        query = s[i] @ critic.queries.weight.T
        x = []
        for h in range(heads):
            part = slice(h * d, (h + 1) * d)
            others = [j for j in range(n) if j != i]
            for j in others:
                logits[i, j, h] = (query[:, part] * keys[j][:, part]).sum(-1)
            w = torch.softmax(torch.stack([logits[i, j, h] for j in others], -1) / math.sqrt(d), -1)
            x.append(sum(w[:, k:k + 1] * values[j][:, part] for k, j in enumerate(others)))
        outs.append(member(critic.head, i, torch.cat(((e if continuous else s)[i], torch.cat(x, -1)), -1), act=leaky))
    return torch.stack(outs), logits


def record_samples(learner):
    """Wrap ``learner._sample``: record each call's sampled actions and the generator's state after it."""
    calls, sample = [], learner._sample

    def recorded(out, k=None):
        actions, log_prob = sample(out, k)
        calls.append((actions.detach().clone(), learner.generator.get_state()))
        return actions, log_prob

    learner._sample = recorded
    return calls


def clip_per_member_by_hand(grads, max_norm, n):
    norms = torch.sqrt(sum(g.reshape(n, -1).square().sum(1) for g in grads))
    assert (norms > max_norm).any(), "the test's clipping must be active"
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    return [g * scale.view(n, *[1] * (g.dim() - 1)) for g in grads]


def test_maac_update_by_hand():
    """Critics: ``y_i = r_i + γ (1 − d) (Q̄_i(o', a') − α log π̄_i(a'_i))`` with ``a'`` the target
    actors' sample and the target critic, loss ``Σ_i mean (Q_i − y_i)²`` plus ``attention_penalty``
    × each agent's and head's mean squared logit; the shared part's gradient (attention maps and
    encoders) divided by the agents, the norm clipped at ``critic_grad_clip · n``, Adam with weight
    decay. Actors (on the critic after its step): ``Σ_i mean log π_i (α log π_i − (Q_i −
    b_i))`` with the counterfactual baseline ``b_i = Σ_a π_i(a) Q_i(o, (a, a_\\i))``, the logits'
    penalty and ``n`` × the kept demonstrations' loss; each agent's gradient clipped on its own.
    Then both targets move by tau."""
    learner = maac_learner()
    b = make_batch(8, 4)
    rng = np.random.default_rng(8)
    b = with_batch(learner, dataclasses.replace(b, actions=np.eye(4, dtype=np.float32)[rng.integers(0, 4, (BATCH, N))]))
    demo_obs, demo_actions = torch.randn(N, 9, OBS), torch.as_tensor(rng.integers(0, 2, (N, 9, 2)))
    learner.keep_demonstrations(demo_obs, demo_actions, 0.7)
    actor0, critic0 = copy.deepcopy(learner.actor), copy.deepcopy(learner.critic)
    actor_t0, critic_t0 = copy.deepcopy(learner.actor_target), copy.deepcopy(learner.critic_target)
    calls = record_samples(learner)
    critic_steps = record_steps(learner.critic_opt, params(learner.critic))
    actor_steps = record_steps(learner.actor_opt, params(learner.actor))
    losses = learner.update()
    assert len(calls) == 2  # the target actors' next actions, the actors' own

    obs, actions, next_obs = (torch.as_tensor(a).transpose(0, 1) for a in (b.obs, b.actions, b.next_obs))
    rewards, not_done = torch.as_tensor(b.rewards).T, 1.0 - torch.as_tensor(b.terminated)
    next_actions = calls[0][0]
    with torch.no_grad():
        next_log_pi = torch.stack([(torch.log_softmax(member(actor_t0.net, i, next_obs[i], act=leaky), -1)
                                    * next_actions[i]).sum(-1) for i in range(N)])
        out, _ = attention_by_hand(critic_t0, next_obs, next_actions)
        next_q = (out * next_actions).sum(-1)
        y = rewards + GAMMA * not_done * (next_q - 0.2 * next_log_pi)
    out, logits = attention_by_hand(critic0, obs, actions)
    value_loss = ((out * actions).sum(-1) - y).square().mean(1).sum()
    penalty = 0.05 * sum(torch.stack([logits[i, j, h] for j in range(N) if j != i]).square().mean()
                         for i in range(N) for h in range(2))
    assert losses["train/critic_loss"] == pytest.approx(scalar(value_loss), rel=1e-5)
    assert losses["train/attention_penalty"] == pytest.approx(scalar(penalty), rel=1e-5)
    grads = list(torch.autograd.grad(value_loss + penalty, params(critic0)))
    shared = {id(p) for m in (critic0.keys, critic0.queries, critic0.values, critic0.encoder) for p in m.parameters()}
    grads = clip_by_hand([g / N if id(p) in shared else g for p, g in zip(params(critic0), grads)], 0.02 * N)
    assert_grads(critic_steps[0], grads)
    assert_adam_first_step(params(critic0), params(learner.critic), critic_steps[0], lr=2e-3, weight_decay=1e-3)

    sampled, after_sample = calls[1]
    policy_out = [member(actor0.net, i, obs[i], act=leaky) for i in range(N)]
    log_pi = torch.stack([(torch.log_softmax(o, -1) * sampled[i]).sum(-1) for i, o in enumerate(policy_out)])
    with torch.no_grad():
        out, _ = attention_by_hand(learner.critic, obs, sampled)  # the critic after its step
        q = (out * sampled).sum(-1)
        baseline = torch.stack([(torch.softmax(o, -1) * out[i]).sum(-1) for i, o in enumerate(policy_out)])
    generator = torch.Generator().manual_seed(0)
    generator.set_state(after_sample)
    index = torch.randint(9, (BATCH,), generator=generator)
    joint = demo_actions[:, index, 0] * 2 + demo_actions[:, index, 1]  # row-major joint choice
    demo_log_lik = torch.stack([torch.log_softmax(member(actor0.net, i, demo_obs[i, index], act=leaky), -1)
                                .gather(-1, joint[i, :, None])[:, 0] for i in range(N)])
    actor_loss = ((log_pi * (0.2 * log_pi.detach() - (q - baseline))).mean(1).sum()
                  + 0.01 * sum(o.square().mean() for o in policy_out) + N * (-0.7 * demo_log_lik.mean()))
    assert losses["train/actor_loss"] == pytest.approx(scalar(actor_loss), rel=1e-5)
    grads = clip_per_member_by_hand(torch.autograd.grad(actor_loss, params(actor0)), 0.05, N)
    assert_grads(actor_steps[0], grads)
    assert_adam_first_step(params(actor0), params(learner.actor), actor_steps[0], lr=1e-3)

    assert_polyak(critic_t0, learner.critic_target, learner.critic)
    assert_polyak(actor_t0, learner.actor_target, learner.actor)


def test_maac_continuous_actor_gradient_by_hand():
    """Continuous: the likelihood-ratio gradient ``∇ log π_i(a_i)`` at the sampled action held
    fixed (the tanh-Gaussian's density with its correction), times ``α log π_i − (Q_i − b_i)``
    with ``b_i`` the mean of ``Q_i`` over the recorded samples of agent ``i``'s own policy, the
    others' actions held; each agent's gradient clipped on its own."""
    learner = maac_learner(continuous=True)
    with_batch(learner, b := make_batch(9, 2))
    actor0 = copy.deepcopy(learner.actor)
    calls = record_samples(learner)
    steps = record_steps(learner.actor_opt, params(learner.actor))
    learner.update()
    assert len(calls) == 3  # next actions, the actors' samples, the baseline's samples
    obs = torch.as_tensor(b.obs).transpose(0, 1)
    sampled, own = calls[1][0], calls[2][0]  # (agents, B, 2), (agents, K, B, 2)
    log_pi = []
    for i in range(N):
        mean, log_std = member(actor0.net, i, obs[i], act=leaky).chunk(2, -1)
        log_std = log_std.clamp(-20, 2)
        a = sampled[i].clamp(-1 + 1e-6, 1 - 1e-6)
        z = (torch.atanh(a) - mean) / log_std.exp()
        log_pi.append((-0.5 * z.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1) - torch.log1p(-a.square()).sum(-1))
    log_pi = torch.stack(log_pi)
    with torch.no_grad():
        out, _ = attention_by_hand(learner.critic, obs, sampled, continuous=True)
        q = out[..., 0]
        baseline = torch.stack([sum(attention_by_hand(learner.critic, obs, torch.cat((sampled[:i], own[i, k][None],
                                                                                      sampled[i + 1:])), True)[0][i, :, 0]
                                    for k in range(3)) / 3 for i in range(N)])
    loss = (log_pi * (0.2 * log_pi.detach() - (q - baseline))).mean(1).sum()
    assert_grads(steps[0], clip_per_member_by_hand(torch.autograd.grad(loss, params(actor0)), 0.05, N))


def test_maac_targets_and_their_input_statistics_follow_by_tau():
    """With input normalisation, a target's running statistics are Polyak-averaged like its
    weights; ``update(actors=False)`` leaves the actors' target."""
    learner = maac_learner(norm_inputs=True)
    rng = np.random.default_rng(10)
    for _ in range(4):
        learner.observe(rng.normal(2.0, 3.0, (2, N, OBS)), np.eye(4)[rng.integers(0, 4, (2, N))], rng.normal(size=(2, N)),
                        rng.normal(2.0, 3.0, (2, N, OBS)), np.zeros(2))
    for actors in (False, True):
        before = {k: copy.deepcopy(getattr(learner, k)) for k in ("actor_target", "critic_target")}
        learner.update(actors=actors)
        moved = {"critic_target": learner.critic} | ({"actor_target": learner.actor} if actors else {})
        for name, target in before.items():
            now = getattr(learner, name)
            if name not in moved:
                assert all(torch.equal(a, b) for a, b in zip(target.state_dict().values(), now.state_dict().values()))
                continue
            assert_polyak(target, now, moved[name])
            stats = [(t0, t1, s) for t0, t1, s in zip(target.buffers(), now.buffers(), moved[name].buffers())]
            assert len(stats) >= 2 and any(not torch.equal(t0, s) for t0, _, s in stats)
            for t0, t1, s in stats:
                torch.testing.assert_close(t1, (1 - TAU) * t0 + TAU * s)


# -- the replay buffer, clipping, the batched networks ----------------------------------------------
def test_replay_samples_only_what_was_stored():
    buffer = JointReplayBuffer(capacity=50, n_agents=2, obs_dim=1, act_dim=1)
    tags = np.arange(1, 6, dtype=np.float32)
    buffer.add(np.repeat(tags[:, None, None], 2, 1), np.zeros((5, 2, 1)), np.zeros((5, 2)), np.zeros((5, 2, 1)), np.zeros(5))
    batch = buffer.sample(400, np.random.default_rng(0))
    assert set(batch.obs[:, 0, 0].tolist()) == set(tags.tolist())  # every stored row, and nothing else


def test_replay_resumes_a_wrapped_ring_exactly():
    """A buffer saved after its ring wrapped, loaded and filled further, holds what the buffer
    that went on would hold."""
    def add(buffer, start, k):
        tag = np.arange(start, start + k, dtype=np.float32)
        buffer.add(np.repeat(tag[:, None, None], 2, 1), np.zeros((k, 2, 1)), np.repeat(tag[:, None], 2, 1),
                   np.zeros((k, 2, 1)), tag % 2, state=tag[:, None], next_state=tag[:, None] + 1)

    ring = JointReplayBuffer(capacity=7, n_agents=2, obs_dim=1, act_dim=1, state_dim=1)
    add(ring, 0, 6)
    add(ring, 6, 4)  # wrapped: position 3, size 7
    assert ring.position == 3
    resumed = JointReplayBuffer(capacity=7, n_agents=2, obs_dim=1, act_dim=1, state_dim=1)
    resumed.load_state_dict(copy.deepcopy(ring.state_dict()))
    for buffer in (ring, resumed):
        add(buffer, 10, 3)
    assert len(resumed) == len(ring) == 7
    for field in JointReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(resumed, field), getattr(ring, field))
    assert sorted(ring.obs[:, 0, 0].tolist()) == list(range(6, 13))  # the 7 newest


def test_clip_grad_norm_per_member_by_hand():
    weight = torch.nn.Parameter(torch.zeros(3, 4, 2))
    bias = torch.nn.Parameter(torch.zeros(3, 1, 2))
    size = torch.tensor([0.05, 1.0, 5.0]).view(3, 1, 1)  # members under, about at and over the norm
    g = torch.Generator().manual_seed(0)
    weight.grad, bias.grad = torch.randn(3, 4, 2, generator=g) * size, torch.randn(3, 1, 2, generator=g) * size
    grads = [weight.grad.clone(), bias.grad.clone()]
    norms = torch.sqrt(grads[0].square().sum((1, 2)) + grads[1].square().sum((1, 2)))
    returned = clip_grad_norm_per_member([weight, bias], 1.0, 3)
    torch.testing.assert_close(returned, norms)
    scale = torch.where(norms > 1.0, 1.0 / (norms + 1e-6), torch.ones(3))
    assert (norms < 1.0).any() and (norms > 1.0).any()
    torch.testing.assert_close(weight.grad, grads[0] * scale.view(3, 1, 1))
    torch.testing.assert_close(bias.grad, grads[1] * scale.view(3, 1, 1))


def test_gumbel_straight_through_forward_is_the_argmax_and_backward_the_relaxed_sample():
    """``gumbel_softmax_st``: the one-hot of ``argmax(logits + g)``, ``g = −log(−log u)`` from the
    generator's uniforms, with the gradient of ``softmax((logits + g) / T)`` (not its negative)."""
    from baselines.common.nets import gumbel_softmax_st

    logits = torch.randn(5, 4, requires_grad=True)
    weights = torch.randn(5, 4)
    generator = torch.Generator().manual_seed(3)
    sample = gumbel_softmax_st(logits, temperature=0.7, generator=generator)
    generator.manual_seed(3)
    gumbel = -torch.log(-torch.log(torch.rand((5, 4), generator=generator)))
    torch.testing.assert_close(sample.detach(), F.one_hot((logits + gumbel).argmax(-1), 4).float())
    got, = torch.autograd.grad((sample * weights).sum(), logits)
    expected, = torch.autograd.grad((torch.softmax((logits + gumbel) / 0.7, -1) * weights).sum(), logits)
    torch.testing.assert_close(got, expected)


def test_batched_mlp_output_activation_and_initialisation():
    """The output activation is the given one (identity: negative values pass), not the hidden
    layers'; every member's layer is initialised as ``torch.nn.Linear``: ``U(±1/√in)``."""
    torch.manual_seed(0)
    net = BatchedMLP(3, 5, 4, hidden=(6,), activation="relu", output_activation="identity")
    x = torch.randn(3, 50, 5)
    by_hand = torch.stack([torch.relu(x[i] @ net.layers[0].weight[i] + net.layers[0].bias[i, 0]) @ net.layers[1].weight[i]
                           + net.layers[1].bias[i, 0] for i in range(3)])
    torch.testing.assert_close(net(x), by_hand)
    assert (net(x) < 0).any()
    for n_in, n_out in ((100, 2), (2, 100)):
        layer = BatchedLinear(4, n_in, n_out)
        bound = 1 / math.sqrt(n_in)
        assert layer.bias.abs().max() <= bound
        assert bound >= layer.weight.abs().max() > 0.9 * bound  # 800 draws come near it


# -- demonstrations ---------------------------------------------------------------------------------
def demo_data(n_obs, branches, counts, seed=0):
    """Synthetic demonstrations: ``counts[i]`` rows of slot ``i``, interleaved."""
    rng = np.random.default_rng(seed)
    slot = rng.permutation(np.repeat(np.arange(len(counts)), counts))
    return {"obs": rng.normal(size=(len(slot), n_obs)).astype(np.float32),
            "actions": rng.integers(0, min(branches), (len(slot), len(branches))), "slot": slot,
            "reward": np.zeros(len(slot)), "track": np.zeros(len(slot), dtype=int), "games": 1}


@pytest.mark.parametrize("name", ["maddpg", "maac"])
def test_clone_learner_fits_the_actors_and_copies_them_into_the_target_actors(name):
    """Each agent's actor is fitted on its own slot's first ``n`` rows (``n`` the fewest any slot
    has), the clone is copied into the target actors, the critics and their targets are left."""
    cls = maddpg.MADDPG if name == "maddpg" else maac.MAAC
    learner = cls(cls.CONFIG(), LearnerSpec(2, 6, branches=(3, 3)), seed=0)
    data = demo_data(6, (3, 3), (14, 10))
    x, y, rows = demonstrations.learner_rows(learner, data)
    for i in range(2):
        mine = np.flatnonzero(data["slot"] == i)[:10]
        np.testing.assert_array_equal(rows[i], mine)
        np.testing.assert_array_equal(x[i].numpy(), data["obs"][mine])
    before = {k: copy.deepcopy(getattr(learner, k).state_dict()) for k in ("actor", "critic", "critic_target")}
    fits = demonstrations.clone_learner(learner, data, epochs=3, seed=0)
    actor = learner.actor.state_dict()
    assert any(not torch.equal(before["actor"][k], actor[k]) for k in actor)
    target = learner.actor_target.state_dict()
    assert all(torch.equal(actor[k], target[k]) for k in actor)
    for k in ("critic", "critic_target"):
        assert all(torch.equal(v, getattr(learner, k).state_dict()[key]) for key, v in before[k].items())
    if name == "maddpg":  # the fit's NLL by hand: a log-softmax per branch at the teacher's choice
        with torch.no_grad():
            for i in range(2):
                out = member(learner.actor, i, x[i])
                nll = -sum(torch.log_softmax(out[:, 3 * k:3 * k + 3], -1).gather(-1, y[i, :, k:k + 1])[:, 0]
                           for k in range(2))
                assert fits[i]["nll"] == pytest.approx(scalar(nll.mean()), rel=1e-5)


@pytest.mark.parametrize("shared", [False, True])
def test_warm_start_fits_each_slot_model_on_its_own_rows(monkeypatch, shared):
    """Per-slot SB3 models: model ``i`` is cloned on slot ``i``'s rows only; a shared model on all."""
    data = demo_data(6, (3, 3), (5, 8))
    monkeypatch.setattr(demonstrations, "collect", lambda *args, **kwargs: data)
    seen = []

    def clone(policy, obs, actions, epochs, seed, returns=None):
        seen.append((policy, obs, actions))
        return {"nll": 0.0, "samples": len(obs)}

    monkeypatch.setattr(demonstrations, "clone", clone)
    models = [SimpleNamespace(policy=f"policy {i}", gamma=0.9) for i in range(1 if shared else 2)]
    demonstrations.warm_start(models, shared, "soccer_twos-v0", {}, ["blue_striker", "blue_goalie"],
                              ["purple_striker", "purple_goalie"], False, games=1, noise=0.0, epochs=1, seed=0)
    assert [s[0] for s in seen] == [m.policy for m in models]
    for i, (_, obs, actions) in enumerate(seen):
        rows = slice(None) if shared else data["slot"] == i
        np.testing.assert_array_equal(obs, data["obs"][rows])
        np.testing.assert_array_equal(actions, data["actions"][rows])


def test_continuous_demonstrations_are_rescaled_to_the_actors_range():
    """Demonstrated env actions in the box ``[low, high]`` are compared in the actors' [-1, 1]:
    MADDPG's negative squared error from the tanh output; MAAC's tanh-Gaussian log-density."""
    low, high = torch.tensor(LOW), torch.tensor(HIGH)
    spec = LearnerSpec(N, OBS, 2, action_low=LOW, action_high=HIGH)
    obs = torch.randn(N, 7, OBS)
    env_actions = torch.rand(N, 7, 2) * 0.9 * (high - low) + low + 0.05 * (high - low)
    squashed = (env_actions - low) / (high - low) * 2 - 1
    learner = maddpg.MADDPG(maddpg.MADDPGConfig(hidden="8"), spec, seed=0)
    expected = torch.stack([-(member(learner.actor, i, obs[i], out="tanh") - squashed[i]).square().sum(-1) for i in range(N)])
    torch.testing.assert_close(learner.demo_log_prob(obs, env_actions), expected)
    learner = maac.MAAC(maac.MAACConfig(hidden="8", critic_hidden=8, attend_heads=2, norm_inputs=False), spec, seed=0)
    out = [member(learner.actor.net, i, obs[i], act=leaky) for i in range(N)]
    expected = []
    for i in range(N):
        mean, log_std = out[i].chunk(2, -1)
        normal = torch.distributions.Normal(mean, log_std.clamp(-20, 2).exp())
        expected.append(normal.log_prob(torch.atanh(squashed[i])).sum(-1) - torch.log(1 - squashed[i].square()).sum(-1))
    torch.testing.assert_close(learner.demo_log_prob(obs, env_actions), torch.stack(expected), rtol=1e-4, atol=1e-4)
