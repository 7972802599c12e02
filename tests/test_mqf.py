"""MQF (and IQF) learn a two-agent task with a known optimum; MADDPG on the same task."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from toy_envs import JointPoint, JointPointState, mean_greedy_return, mean_random_return  # noqa: E402

from baselines import maddpg, mqf  # noqa: E402
from baselines.common.mixers import QMixer  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402
import pz_faultyrobots  # noqa: E402


def evaluate(learner):
    return mean_greedy_return(JointPoint, learner)


def test_random_actions_score_far_below_the_optimum():
    assert mean_random_return(JointPoint) < 0.1


@pytest.mark.parametrize("mixer", ["vdn", "none"])
def test_mqf_reaches_90_percent_of_the_optimum(mixer):
    config = mqf.MQFConfig(learning_starts=200, batch_size=64, n_samples=500, rank=2,
                           tau=0.01, noise_start=0.3, noise_end=0.05, noise_anneal_steps=1200, mixer=mixer)
    learner, returns = mqf.train(config, [JointPoint] * 4, 2000, seed=0)
    assert np.mean(returns[:400]) < 0.3
    assert evaluate(learner) >= 0.9


def test_maddpg_reaches_90_percent_on_the_same_task():
    config = maddpg.MADDPGConfig(learning_starts=200, batch_size=64, tau=0.01,
                                 noise_start=0.3, noise_end=0.05, noise_anneal_steps=1200)
    learner, _ = maddpg.train(config, [JointPoint] * 4, 2000, seed=0)
    assert evaluate(learner) >= 0.9


def test_mqf_runs_on_the_faulty_ant_and_soccer_continuous():
    config = mqf.MQFConfig(learning_starts=20, batch_size=16, n_samples=100)
    learner, _ = mqf.train(config, [lambda: pz_faultyrobots.make("faulty_ant-v0", partition="4x2")] * 2, 60, seed=1)
    assert learner.updates == 40 and learner.net.n_members == 4
    learner, _ = mqf.train(config, [lambda: pz_faultyrobots.make("soccer_twos-v0", action_type="continuous",
                                                                 obs_type="vector")], 60, seed=1)
    assert learner.basis.action_dim == 3 and learner.basis.n_features == 20  # rank 3 in 3 dimensions


def test_mqf_qmix_reaches_90_percent_of_the_optimum():
    config = mqf.MQFConfig(learning_starts=200, batch_size=64, n_samples=500, rank=2,
                           tau=0.01, noise_start=0.3, noise_end=0.05, noise_anneal_steps=1200, mixer="qmix")
    learner, returns = mqf.train(config, [JointPointState] * 4, 2000, seed=0)
    assert learner.state_dim == 1 and isinstance(learner.mixer, QMixer)
    assert np.mean(returns[:400]) < 0.3
    assert mean_greedy_return(JointPointState, learner) >= 0.9


def random_mixer(seed, n_agents=3, state_dim=4):
    torch.manual_seed(seed)
    mixer = QMixer(n_agents, state_dim, embed=8, hypernet_embed=16)
    with torch.no_grad():
        for p in mixer.parameters():
            p.add_(torch.randn_like(p))
    return mixer


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_qmix_is_monotonic_in_every_agents_value(seed):
    mixer = random_mixer(seed)
    g = torch.Generator().manual_seed(seed)
    q = (3 * torch.randn(256, 3, generator=g)).requires_grad_()
    total = mixer(q, torch.randn(256, 4, generator=g))
    grad, = torch.autograd.grad(total.sum(), q)
    assert (grad >= 0).all()
    assert (grad > 0).float().mean() > 0.5  # not trivially flat
    assert total.std() > 0.1


def test_qmix_with_constant_hypernetworks_is_the_vdn_sum():
    mixer, embed, shift = random_mixer(3), 8, 5.0
    with torch.no_grad():  # w1 = 1, b1 = shift, w2 = 1 / embed, V = -shift, whatever the state
        for layer, bias in ((mixer.hyper_w1[2], 1.0), (mixer.hyper_w2[2], 1.0 / embed), (mixer.value[2], -shift)):
            layer.weight.zero_()
            layer.bias.fill_(bias)
        mixer.hyper_b1.weight.zero_()
        mixer.hyper_b1.bias.fill_(shift)
    q = torch.rand(64, 3) * 2 - 1  # sums above -shift: the ELU is the identity there
    np.testing.assert_allclose(mixer(q, torch.randn(64, 4)).detach(), q.sum(1), rtol=1e-5, atol=1e-5)


def test_qmix_needs_the_global_state():
    with pytest.raises(ValueError, match="global state"):
        mqf.MQF(mqf.MQFConfig(mixer="qmix"), LearnerSpec(2, 3, 1))


def test_bad_mixer():
    with pytest.raises(ValueError, match="valid: vdn, qmix, none"):
        mqf.MQFConfig(mixer="qtran")


def test_save_load_round_trip(tmp_path):
    from toy_envs import CoordinationGame

    cases = [
        (mqf, mqf.MQFConfig(learning_starts=20, batch_size=16, n_samples=50), JointPoint),
        (maddpg, maddpg.MADDPGConfig(learning_starts=20, batch_size=16), JointPoint),
        (maddpg, maddpg.MADDPGConfig(learning_starts=20, batch_size=16), CoordinationGame),
    ]
    for module, config, env in cases:
        learner, _ = module.train(config, [env] * 2, 60, seed=2)
        path = str(tmp_path / f"{module.__name__}.pt")
        learner.save(path)
        again = type(learner).load(path)
        assert again.updates == learner.updates
        obs = np.random.default_rng(0).uniform(-1, 1, (5, 2, 1))
        if module is mqf:  # greedy from sampled actions: same samples for both
            again.generator.manual_seed(7)
            learner.generator.manual_seed(7)
        np.testing.assert_array_equal(again.act(obs), learner.act(obs))
        for a, b in zip(learner.__dict__.get("net", learner.__dict__.get("actor")).parameters(),
                        again.__dict__.get("net", again.__dict__.get("actor")).parameters()):
            assert torch.equal(a, b)


def test_coefficient_scaling_and_precomputed_table():
    """Q_i(o, a) = Σ_α c_α(o) φ_α(a) / |α|² (|0| counted as 1), and greedy choices score rows of a
    table of uniform actions whose basis values were computed once."""
    import torch

    from baselines.common.basis import ActionBasis

    config = mqf.MQFConfig(rank=2, n_samples=50, precomputed=500)
    learner = mqf.MQF(config, LearnerSpec(n_agents=2, obs_dim=3, act_dim=2), seed=3)
    obs = torch.randn(4, 2, 3)
    actions = torch.rand(4, 2, 2) * 2 - 1
    raw = learner.net(obs.transpose(0, 1))  # (agents, B, K), unscaled
    basis = ActionBasis("legendre", 2, 2)
    norms = np.maximum(np.linalg.norm(basis.alpha, axis=1), 1.0)  # alpha: (0,0) (0,1) (0,2) (1,0) (1,1) (2,0)
    np.testing.assert_allclose(norms ** 2, [1, 1, 4, 1, 2, 4])
    expected = (raw.detach().numpy() / norms**2 * basis(actions.transpose(0, 1)).numpy()).sum(-1).T
    np.testing.assert_allclose(learner.q_values(learner.net, obs, actions).detach().numpy(), expected, rtol=1e-5)
    samples, table = learner._samples()
    samples, table = samples[0], table[0]  # one set of draws
    assert samples.shape == (50, 2) and (samples.abs() <= 1).all()
    rows = [int(np.flatnonzero((learner._table_actions == s).all(dim=1))[0]) for s in samples]
    torch.testing.assert_close(table, learner._table[rows])
    torch.testing.assert_close(table, basis(samples))
    # several sets of draws: set s holds the table's rows at the s-th row of the drawn index, as
    # advanced indexing gathers them (the generator replayed for the reference)
    state = learner.generator.get_state()
    samples, table = learner._samples(3)
    learner.generator.set_state(state)
    index = torch.randint(500, (3, 50), generator=learner.generator)
    assert samples.shape == (3, 50, 2) and table.shape == (3, 50, 6)
    assert torch.equal(samples, learner._table_actions[index]) and torch.equal(table, learner._table[index])
    with pytest.raises(ValueError, match="precomputed"):
        mqf.MQFConfig(n_samples=1000, precomputed=10)


def test_checkpoints_from_before_coefficient_scaling_load_as_trained(tmp_path):
    import io
    import zipfile

    import torch

    learner = mqf.MQF(mqf.MQFConfig(n_samples=50), LearnerSpec(n_agents=2, obs_dim=3, act_dim=2))
    path = str(tmp_path / "old.pt")
    learner.save(path)
    with zipfile.ZipFile(path) as archive:
        data = torch.load(io.BytesIO(archive.read("learner.pt")), weights_only=False)
    for field in ("coefficient_scaling", "precomputed"):  # what an older checkpoint lacks
        del data["config"][field]
    torch.save(data, path)  # and older checkpoints were bare torch.save files
    old = mqf.MQF.load(path)
    assert old.config.coefficient_scaling == 0.0 and old.config.precomputed == 0
    assert (old._coefficient_scale == 1.0).all()
    assert mqf.MQF.load(str(tmp_path / "old.pt")).config.n_samples == 50


def test_checkpoints_of_version_0_1_load(tmp_path):
    """Version 0.1 saved dims/extra instead of a spec, and seed/total_steps in the config."""
    import dataclasses

    for module, config, spec, extra in [
        (mqf, mqf.MQFConfig(n_samples=50), LearnerSpec(2, 3, 2, action_low=(-1.0,) * 2, action_high=(1.0,) * 2), {}),
        (maddpg, maddpg.MADDPGConfig(), LearnerSpec(2, 3, 0, (3,), True, 5),
         {"branches": [3], "scalar_choice": True, "state_dim": 5}),
    ]:
        cls = mqf.MQF if module is mqf else maddpg.MADDPG
        learner = cls(config, spec, seed=4)
        old = {"config": {**dataclasses.asdict(config), "seed": 4, "total_steps": 100},
               "dims": (2, 3, 2 if module is mqf else 0), "extra": extra,
               "state": {k: getattr(learner, k).state_dict() for k in cls.STATE}, "updates": 7}
        path = str(tmp_path / f"{module.__name__}.pt")
        torch.save(old, path)
        loaded = cls.load(path)
        assert loaded.updates == 7 and loaded.spec == spec and loaded.seed == 4
        obs = np.random.default_rng(0).uniform(-1, 1, (3, 2, 3))
        loaded.generator.manual_seed(1)
        learner.generator.manual_seed(1)
        np.testing.assert_array_equal(loaded.act(obs), learner.act(obs))
