"""Shared off-policy machinery: joint buffer, batched networks, Polyak, Gumbel, action bases.

References are independent: ``numpy.polynomial`` for the Legendre and power bases, the closed
form for Fourier, plain ``torch.nn.Linear`` stacks for the batched MLP, a brute-force argmax.
"""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.common.basis import ActionBasis, greedy_from_samples, multi_indices, row_max  # noqa: E402
from baselines.common.buffers import JointReplayBuffer  # noqa: E402
from baselines.common.nets import BatchedMLP, gumbel_softmax_st, polyak_update  # noqa: E402


def test_joint_buffer_keeps_transitions_aligned():
    buffer = JointReplayBuffer(capacity=50, n_agents=3, obs_dim=2, act_dim=1, state_dim=4)
    for t in range(30):  # two env copies per add; every field encodes (t, copy, agent)
        tag = np.array([t * 10 + c for c in range(2)], dtype=np.float32)
        per_agent = tag[:, None] * 100 + np.arange(3)
        buffer.add(
            obs=np.repeat(per_agent[..., None], 2, axis=2), actions=per_agent[..., None] + 0.5,
            rewards=per_agent + 0.25, next_obs=np.repeat(per_agent[..., None] + 1, 2, axis=2),
            terminated=tag % 2, state=np.repeat(tag[:, None], 4, axis=1), next_state=np.repeat(tag[:, None] + 1, 4, axis=1),
        )
    assert len(buffer) == 50  # 60 added, ring of 50
    batch = buffer.sample(256, np.random.default_rng(0))
    tag = batch.state[:, 0]
    expected = tag[:, None] * 100 + np.arange(3)
    np.testing.assert_array_equal(batch.obs[..., 0], expected)
    np.testing.assert_array_equal(batch.actions[..., 0], expected + 0.5)
    np.testing.assert_array_equal(batch.rewards, expected + 0.25)
    np.testing.assert_array_equal(batch.next_obs[..., 1], expected + 1)
    np.testing.assert_array_equal(batch.terminated, tag % 2)
    np.testing.assert_array_equal(batch.next_state[:, 0], tag + 1)
    assert tag.min() >= 50  # the 10 oldest transitions (t < 5) were overwritten
    with pytest.raises(ValueError, match="state"):
        buffer.add(obs=np.zeros((1, 3, 2)), actions=np.zeros((1, 3, 1)), rewards=np.zeros((1, 3)),
                   next_obs=np.zeros((1, 3, 2)), terminated=np.zeros(1))


def test_batched_mlp_equals_separate_mlps():
    torch.manual_seed(0)
    net = BatchedMLP(4, 5, 3, hidden=(8, 6), activation="tanh", output_activation="tanh")
    x = torch.randn(4, 7, 5)
    out = net(x)
    for member in range(4):
        layers = []
        for layer in net.layers:
            linear = torch.nn.Linear(layer.weight.shape[1], layer.weight.shape[2])
            with torch.no_grad():
                linear.weight.copy_(layer.weight[member].T)
                linear.bias.copy_(layer.bias[member, 0])
            layers.append(linear)
        h = x[member]
        for linear in layers:
            h = torch.tanh(linear(h))
        torch.testing.assert_close(out[member], h)
    # Members are independent: a gradient on one member's output touches only its weights.
    out[2].sum().backward()
    grads = net.layers[0].weight.grad
    assert grads[2].abs().sum() > 0 and grads[[0, 1, 3]].abs().sum() == 0


def test_polyak_update():
    torch.manual_seed(0)
    source, target = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    before = [p.detach().clone() for p in target.parameters()]
    polyak_update(target, source, tau=0.1)
    for old, new, src in zip(before, target.parameters(), source.parameters()):
        torch.testing.assert_close(new, 0.9 * old + 0.1 * src)
    polyak_update(target, source, tau=1.0)
    for new, src in zip(target.parameters(), source.parameters()):
        torch.testing.assert_close(new, src)
    with pytest.raises(ValueError):
        polyak_update(target, source, tau=1.5)


def test_gumbel_straight_through_is_one_hot_with_gradients():
    logits = torch.tensor([[2.0, 0.5, -1.0], [0.0, 0.0, 3.0]], requires_grad=True)
    sample = gumbel_softmax_st(logits, temperature=0.5, generator=torch.Generator().manual_seed(0))
    assert torch.equal(sample.detach().sum(dim=-1), torch.ones(2))
    assert set(sample.detach().flatten().tolist()) <= {0.0, 1.0}
    (sample * torch.tensor([1.0, 2.0, 3.0])).sum().backward()
    assert logits.grad is not None and logits.grad.abs().sum() > 0
    # Over many draws the frequencies follow softmax(logits).
    draws = torch.stack([gumbel_softmax_st(logits.detach()[0], generator=torch.Generator().manual_seed(s))
                         for s in range(4000)])
    np.testing.assert_allclose(draws.mean(0).numpy(), torch.softmax(logits.detach()[0], 0).numpy(), atol=0.03)


def test_multi_indices_total_degree():
    alpha = multi_indices(2, 3)
    assert len(alpha) == 10 and (alpha.sum(axis=1) <= 3).all() and len({tuple(a) for a in alpha}) == 10
    assert len(multi_indices(4, 2)) == 15  # C(4 + 2, 2)


@pytest.mark.parametrize("kind", ["legendre", "polynomial", "fourier"])
def test_basis_values_against_references(kind):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(20, 3))
    basis = ActionBasis(kind, action_dim=3, rank=4)
    values = basis(torch.as_tensor(actions)).numpy()
    assert values.shape == (20, basis.n_features)
    for k, alpha in enumerate(basis.alpha):
        if kind == "legendre":
            ref = np.prod([np.polynomial.legendre.legval(actions[:, j], np.eye(5)[alpha[j]]) for j in range(3)], axis=0)
        elif kind == "polynomial":
            ref = np.prod([np.polynomial.polynomial.polyval(actions[:, j], np.eye(5)[alpha[j]]) for j in range(3)], axis=0)
        else:
            ref = np.cos(np.pi * ((actions + 1) / 2) @ alpha)
        np.testing.assert_allclose(values[:, k], ref, atol=1e-12)


def test_greedy_action_from_samples_is_the_brute_force_argmax():
    torch.manual_seed(0)
    basis = ActionBasis("legendre", action_dim=2, rank=3)
    samples = torch.rand(1000, 2, dtype=torch.float64) * 2 - 1
    table = basis(samples)
    coefficients = torch.randn(6, basis.n_features, dtype=torch.float64)
    actions, values = greedy_from_samples(coefficients, table, samples)
    for row in range(6):
        q = [float(coefficients[row] @ basis(samples[i])) for i in range(len(samples))]
        best = int(np.argmax(q))
        torch.testing.assert_close(actions[row], samples[best])
        assert float(values[row]) == pytest.approx(max(q))


@pytest.mark.parametrize("n", [1000, 1024, 997, 64])
def test_row_max_is_numpys_max_and_first_argmax(n):
    """``row_max`` against numpy's ``max`` and ``argmax`` (the first index of the maximum), on
    rows long enough for the blocked path (1000, 1024), one with no block (a prime length) and a
    short one; with ties: duplicated values in other blocks and in the same block, rows of one
    value, and the maximum in the first and in the last place."""
    rng = np.random.default_rng(n)
    rows = 160_000 // n + 1
    scores = rng.normal(size=(2, rows, n)).astype(np.float32)
    scores[0, 0, [3, n - 1]] = 9.0            # a tie between the first block and the last
    scores[0, 1, [n - 2, n - 1]] = 9.0        # a tie inside the last block
    scores[0, 2] = 0.0                        # every score equal: index 0
    scores[0, 3, n - 1] = 9.0                 # the last place
    scores[0, 4, 0] = 9.0                     # the first place
    scores[1, :, 7] = scores[1, :, n // 2] = scores[1].max(axis=1) + 1  # one tie in every row
    values, index = row_max(torch.as_tensor(scores))
    assert values.shape == index.shape == (2, rows)
    np.testing.assert_array_equal(values.numpy(), scores.max(axis=-1))
    np.testing.assert_array_equal(index.numpy(), scores.argmax(axis=-1))
    assert index[1].eq(7).all() and index[0, 0] == 3 and index[0, 1] == n - 2 and index[0, 2] == 0


def test_greedy_action_of_a_large_batch_is_numpys_argmax():
    """A batch as large as an MQF update's (sets of rows, each set its own samples): the greedy
    actions and values against numpy's argmax over the scores computed in float64."""
    torch.manual_seed(1)
    basis = ActionBasis("legendre", action_dim=2, rank=3)
    samples = torch.rand(4, 1000, 2) * 2 - 1
    table = basis(samples)
    coefficients = torch.randn(4, 64, basis.n_features)
    actions, values = greedy_from_samples(coefficients, table, samples)
    scores = np.einsum("sbk,snk->sbn", coefficients.double().numpy(), table.double().numpy())
    best = scores.argmax(axis=-1)
    np.testing.assert_array_equal(actions.numpy(), np.take_along_axis(samples.numpy(), best[..., None], axis=1))
    np.testing.assert_allclose(values.numpy(), scores.max(axis=-1), rtol=1e-5, atol=1e-5)


def test_reward_scale_scales_stored_rewards_not_returns():
    from toy_envs import JointTarget

    from baselines import maddpg

    returns = {}
    for scale in (1.0, 10.0):
        config = maddpg.MADDPGConfig(learning_starts=30, reward_scale=scale)
        learner, returns[scale] = maddpg.train(config, [JointTarget] * 2, 30, seed=0)
        stored = learner.buffer.rewards[:len(learner.buffer)].copy()
        if scale == 1.0:
            unscaled = stored
    np.testing.assert_allclose(stored, 10.0 * unscaled, rtol=1e-6)  # same seeded random actions
    assert returns[1.0] == returns[10.0]  # the logged returns are the env's


# -- a warm-started learner: its own actions from the first step, the critics alone at first ---------
def _schedule_venv():
    import functools

    from toy_envs import EpisodeSchedule
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    return PettingZooVecEnv([functools.partial(EpisodeSchedule)] * 2)


@pytest.mark.parametrize("warm", [False, True])
def test_the_loop_acts_randomly_then_learns_critics_alone_then_everything(warm):
    """Cold: uniformly random actions until ``learning_starts``, then the policy and full updates.
    Warm (a cloned actor): the policy acts from the first step and the updates before
    ``actors_from`` train the critics alone."""
    from baselines import maddpg
    from baselines.common.loop import run_learner

    venv = _schedule_venv()
    learner = maddpg.make_learner(maddpg.MADDPGConfig(learning_starts=3, hidden="8", batch_size=4), venv)
    calls = []
    act, random_actions, update = learner.act, learner.random_actions, learner.update
    learner.act = lambda *a, **k: calls.append("act") or act(*a, **k)
    learner.random_actions = lambda *a, **k: calls.append("random") or random_actions(*a, **k)
    learner.update = lambda actors=True: calls.append("update" if actors else "critics") or update(actors=actors)
    kwargs = {"random_until": 0, "actors_from": 6} if warm else {}
    run_learner(learner, venv, 9, seed=0, **kwargs)
    venv.close()
    steps, step = [], []
    for c in calls:  # one action call per loop step, then its updates
        if c in ("act", "random") and step:
            steps.append(step)
            step = []
        step.append(c)
    steps.append(step)
    if warm:
        assert steps == [["act"]] * 3 + [["act", "critics"]] * 3 + [["act", "update"]] * 3
    else:
        assert steps == [["random"]] * 3 + [["act", "update"]] * 6


@pytest.mark.parametrize("name", ["maddpg", "maac"])
def test_a_critics_only_update_leaves_the_actors_and_their_targets(name):
    import copy
    import importlib

    from baselines.common.loop import run_learner

    module = importlib.import_module(f"baselines.{name}")
    config = (module.MADDPGConfig if name == "maddpg" else module.MAACConfig)(learning_starts=100, batch_size=8)
    venv = _schedule_venv()
    learner = module.make_learner(config, venv)
    run_learner(learner, venv, 20, seed=0)  # fills the buffer, no update (learning_starts)
    venv.close()

    def snapshot():
        return {k: copy.deepcopy(getattr(learner, k).state_dict())
                for k in ("actor", "actor_target", "critic", "critic_target")}

    def changed(a, b):
        return any(not torch.equal(a[k], b[k]) for k in a if a[k].is_floating_point())

    before = snapshot()
    losses = learner.update(actors=False)
    after = snapshot()
    assert "train/critic_loss" in losses and "train/actor_loss" not in losses
    assert not changed(before["actor"], after["actor"]) and not changed(before["actor_target"], after["actor_target"])
    assert changed(before["critic"], after["critic"]) and changed(before["critic_target"], after["critic_target"])
    learner.update()
    assert changed(after["actor"], snapshot()["actor"])


def test_adam_steps_as_torchs_loop_adam():
    """``nets.adam`` (the multi-tensor step every learner uses) against torch's own Adam with its
    per-parameter loop, over batched agent-network shapes, weight decay and eps included: the
    same parameters bit for bit after 50 steps of the same gradients."""
    from baselines.common.nets import adam

    def make():
        torch.manual_seed(0)
        net = BatchedMLP(3, 7, 2, (16, 16), "tanh")
        return net, list(net.parameters())

    net, fast = make()
    _, slow = make()
    a = adam(fast, lr=3e-3, eps=1e-5, weight_decay=1e-3)
    b = torch.optim.Adam(slow, lr=3e-3, eps=1e-5, weight_decay=1e-3, foreach=False)
    assert all(g["foreach"] for g in a.param_groups)
    generator = torch.Generator().manual_seed(1)
    for _ in range(50):
        for p, q in zip(fast, slow):
            p.grad = torch.randn(p.shape, generator=generator)
            q.grad = p.grad.clone()
        a.step()
        b.step()
    for p, q in zip(fast, slow):
        assert torch.equal(p, q)


@pytest.mark.parametrize("algo", ["maddpg", "mqf", "maac", "happo"])
def test_a_loaded_learner_steps_with_foreach_adam_whatever_its_checkpoint_says(tmp_path, algo):
    """Checkpoints saved before ``nets.adam`` record ``foreach: None``: loading one keeps this
    code's multi-tensor step, and loading changes nothing else of the optimiser's groups."""
    import importlib

    from baselines.common.learner import LearnerSpec

    module = importlib.import_module(f"baselines.{algo}")
    cls = {"maddpg": "MADDPG", "mqf": "MQF", "maac": "MAAC", "happo": "HAPPO"}[algo]
    cls = getattr(module, cls)
    spec = LearnerSpec(2, 5, 2, state_dim=4, action_low=(-1.0, -1.0), action_high=(1.0, 1.0))
    learner = cls(cls.CONFIG(hidden="8,8"), spec, seed=0)

    def optimisers(of):
        return [getattr(of, k) for k in type(of).STATE if isinstance(getattr(of, k), torch.optim.Optimizer)]

    def groups(of):
        return [[{k: v for k, v in g.items() if k not in ("params", "foreach")} for g in opt.param_groups]
                for opt in optimisers(of)]

    assert optimisers(learner) and all(g["foreach"] is True for opt in optimisers(learner) for g in opt.param_groups)
    before = groups(learner)
    for opt in optimisers(learner):
        for g in opt.param_groups:
            g["foreach"] = None  # as a checkpoint of the loop's step records it
    learner.save(str(tmp_path / "learner.zip"))
    loaded = cls.load(str(tmp_path / "learner.zip"))
    assert all(g["foreach"] is True for opt in optimisers(loaded) for g in opt.param_groups)
    assert groups(loaded) == before
