"""The on-policy updates recomputed by hand, each on a tiny batch in plain torch (a reference
that shares nothing with the learners' update code but the networks it differentiates):

* MAPPO: every optimiser step's gradient (after the clipping) and the final parameters against
  PPO's clipped surrogate against the *behaviour* policy (after the first epoch the ratio is no
  longer 1 and the clip bites), ``ppo_epochs`` steps, the entropy bonus; one shared actor's
  gradient is that of the mean loss over all agents' samples, own actors each their own mean;
* HAPPO: the agents one after another in the update's order, agent ``i_m``'s loss
  ``M · min(r A, clip(r) A)`` with ``M`` the product of the earlier agents' ratios (outside the
  clip), ``ppo_epochs`` steps each, only the agent's own parameters moving;
* HATRPO: the advantages each agent is handed are ``M · A``; one trust-region step's gradient,
  length ``sqrt(2δ / xᵀ(F + λI)x)`` (``F`` the Hessian of the KL by autograd) and line search
  (KL below δ, improvement, accept ratio) by hand, including steps the KL or the accept ratio
  turns down;
* the core: GAE with truncation and termination, ``ValueNorm``'s debiased running statistics,
  the critic's clipped Huber loss on targets normalised once, what ``update`` hands the actors
  (advantages normalised over all agents) and the critic (denormalised returns, normalised old
  values), log-probabilities, entropies and KLs against ``torch.distributions``, the rollout's
  saved state.
"""

import copy
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from torch.distributions import Categorical, Normal, kl_divergence  # noqa: E402

from baselines import hatrpo  # noqa: E402
from by_hand import member_forward, record_steps  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402
from baselines.common.rollout import RolloutStorage, ValueNorm, gae  # noqa: E402
from baselines.happo import HAPPO, HAPPOConfig  # noqa: E402
from baselines.hatrpo import HATRPO, HATRPOConfig  # noqa: E402
from baselines.mappo import MAPPO, MAPPOConfig  # noqa: E402

N, OBS, ACT, STATE, B = 3, 3, 2, 4, 12


def spec(branches=None):
    if branches:
        return LearnerSpec(N, OBS, 0, branches=tuple(branches), state_dim=STATE)
    return LearnerSpec(N, OBS, ACT, state_dim=STATE, action_low=(-1.0,) * ACT, action_high=(1.0,) * ACT)


def batch(seed=0):
    """Observations ``(agents, B, obs)``, actions ``(agents, B, act)`` and advantages ``(agents, B)``."""
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(N, B, OBS, generator=g)
    actions = 0.4 * torch.randn(N, B, ACT, generator=g)
    advantages = torch.randn(N, B, generator=g)
    return obs, actions, advantages


def sharpen(learner, scale=30.0):
    """Scale the actors' output layers up (HARL's gain 0.01 makes every mean ~0 and every
    categorical ~uniform): the policies then differ from sample to sample."""
    with torch.no_grad():
        for member in learner.actor.net.members:
            member.linears[-1].weight.mul_(scale)
            member.linears[-1].bias.normal_(0.0, 0.3)


def policy(actor, m, obs, config):
    """Member ``m``'s Gaussian policy on ``obs`` ``(B, obs)``: the mean from its network, the std
    ``sigmoid(θ / std_x_coef) · std_y_coef`` (HARL's DiagGaussian)."""
    mean = actor.net.forward_member(m, obs)
    std = torch.sigmoid(actor.log_std[m] / config.std_x_coef) * config.std_y_coef
    return Normal(mean, std.expand_as(mean))


def log_prob(actor, m, obs, actions, config):
    return policy(actor, m, obs, config).log_prob(actions).sum(-1)


def entropy(actor, m, obs, config):
    return policy(actor, m, obs, config).entropy().sum(-1)


def clip_by_hand(grads, max_norm):
    """``torch.nn.utils.clip_grad_norm_`` written out: scale by ``max_norm / (norm + 1e-6)`` if below 1."""
    norm = torch.sqrt(sum((g ** 2).sum() for g in grads))
    scale = min(1.0, max_norm / (norm.item() + 1e-6))
    return [g * scale for g in grads]


def member_slices(learner, m):
    """Indices into ``list(learner.actor.parameters())`` of member ``m``'s parameters."""
    ids = {id(p) for p in learner.member_parameters(m)}
    return [k for k, p in enumerate(learner.actor.parameters()) if id(p) in ids]


def assert_close(actual, expected, what, rtol=2e-4, atol=1e-6):
    np.testing.assert_allclose(actual.detach().numpy(), expected.detach().numpy(), rtol=rtol, atol=atol, err_msg=what)


# -- MAPPO ---------------------------------------------------------------------------------
@pytest.mark.parametrize("share_actor", [False, True])
@pytest.mark.parametrize("max_grad_norm", [100.0, 0.3])
def test_mappo_update_by_hand(share_actor, max_grad_norm):
    """Each epoch: ``ratio = π_θ / π_behaviour`` (the rollout's policy, fixed for all epochs), the
    loss ``−mean min(r A, clip(r, 1 ± ε) A) − c_H · mean entropy`` (per agent, summed over agents;
    a shared actor's the mean over all samples), each agent's gradient clipped on its own, one Adam
    step; ``ppo_epochs`` steps in all."""
    config = MAPPOConfig(hidden="5", lr=0.05, ppo_epochs=3, clip_param=0.1, entropy_coef=0.1,
                         max_grad_norm=max_grad_norm, share_actor=share_actor)
    learner = MAPPO(config, spec(), seed=1)
    sharpen(learner)
    obs, actions, advantages = batch(1)
    ref = copy.deepcopy(learner.actor)
    members = 1 if share_actor else N
    member_of = (lambda i: 0) if share_actor else (lambda i: i)
    with torch.no_grad():
        behaviour = [log_prob(ref, member_of(i), obs[i], actions[i], config) for i in range(N)]
    params = list(learner.actor.parameters())
    records = record_steps(learner.actor_opt, params)
    learner.update_actors(obs, actions, advantages)

    assert len(records) == config.ppo_epochs
    ref_params = list(ref.parameters())
    ref_opt = torch.optim.Adam(ref_params, lr=config.lr, eps=config.opti_eps)
    outside_clip = False
    for epoch in range(config.ppo_epochs):
        losses = []
        for i in range(N):
            ratio = torch.exp(log_prob(ref, member_of(i), obs[i], actions[i], config) - behaviour[i])
            outside_clip |= bool(((ratio - 1).abs() > config.clip_param).any())
            clipped = torch.min(ratio * advantages[i], ratio.clamp(0.9, 1.1) * advantages[i])
            losses.append(-(clipped.mean() + config.entropy_coef * entropy(ref, member_of(i), obs[i], config).mean()))
        loss = torch.stack(losses).mean() if share_actor else torch.stack(losses).sum()
        ref_opt.zero_grad(set_to_none=True)
        loss.backward()
        for m in range(members):
            index = member_slices(learner, m)
            clipped_grads = clip_by_hand([ref_params[k].grad for k in index], max_grad_norm)
            for k, g in zip(index, clipped_grads):
                ref_params[k].grad = g
                assert_close(records[epoch][k], g, f"epoch {epoch}, parameter {k}")
        ref_opt.step()
    assert outside_clip, "the ratio never left the clip range: the clip is untested"
    for k, (p, q) in enumerate(zip(params, ref_params)):
        assert_close(p, q, f"parameter {k} after the update", rtol=1e-3, atol=1e-5)


def test_mappo_shared_actor_gradient_is_the_mean_over_all_samples():
    """One shared network (HARL's shared-parameter MAPPO): the gradient of the first step is that
    of ``−mean over all agents' samples of r A`` (``r = 1`` there, so the clip is inactive),
    not ``n`` times it (the sum of the agents' means)."""
    config = MAPPOConfig(hidden="5", ppo_epochs=1, share_actor=True, max_grad_norm=1e6)
    learner = MAPPO(config, spec(), seed=2)
    sharpen(learner)
    obs, actions, advantages = batch(2)
    ref = copy.deepcopy(learner.actor)
    params = list(learner.actor.parameters())
    records = record_steps(learner.actor_opt, params)
    learner.update_actors(obs, actions, advantages)
    all_obs, all_actions = obs.reshape(N * B, OBS), actions.reshape(N * B, ACT)
    lp = log_prob(ref, 0, all_obs, all_actions, config)
    loss = -(torch.exp(lp - lp.detach()) * advantages.reshape(N * B)).mean()
    expected = torch.autograd.grad(loss, list(ref.parameters()))
    assert len(records) == 1
    for k, (g, e) in enumerate(zip(records[0], expected)):
        assert_close(g, e, f"parameter {k}")


# -- HAPPO ---------------------------------------------------------------------------------
@pytest.mark.parametrize("max_grad_norm", [100.0, 0.3])
def test_happo_update_by_hand(max_grad_norm):
    """The agents in ``learner.order``; agent ``i_m``: ``ppo_epochs`` Adam steps on
    ``−mean(M · min(r A, clip(r) A)) − c_H · mean entropy`` with ``r`` against the behaviour
    policy and ``M = Π_{k<m} π_new / π_old`` of the agents already updated; its own gradient
    clipped, every other agent's parameters untouched."""
    config = HAPPOConfig(hidden="5", lr=0.05, ppo_epochs=3, clip_param=0.1, entropy_coef=0.1,
                         max_grad_norm=max_grad_norm)
    learner = HAPPO(config, spec(), seed=3)
    sharpen(learner)
    obs, actions, advantages = batch(3)
    ref = copy.deepcopy(learner.actor)
    with torch.no_grad():
        behaviour = [log_prob(ref, i, obs[i], actions[i], config) for i in range(N)]
    params = list(learner.actor.parameters())
    records = record_steps(learner.actor_opt, params)
    learner.update_actors(obs, actions, advantages)
    order = learner.order
    assert sorted(order) == list(range(N))
    assert len(records) == N * config.ppo_epochs

    ref_params = list(ref.parameters())
    ref_opt = torch.optim.Adam(ref_params, lr=config.lr, eps=config.opti_eps)
    factor, step, outside_clip = torch.ones(B), 0, False
    for i in order:
        np.testing.assert_allclose(learner.factors[i], factor, rtol=1e-4, err_msg=f"M of agent {i}")
        index = member_slices(learner, i)
        for _ in range(config.ppo_epochs):
            ratio = torch.exp(log_prob(ref, i, obs[i], actions[i], config) - behaviour[i])
            outside_clip |= bool(((ratio - 1).abs() > config.clip_param).any())
            clipped = torch.min(ratio * advantages[i], ratio.clamp(0.9, 1.1) * advantages[i])
            loss = -((factor * clipped).mean() + config.entropy_coef * entropy(ref, i, obs[i], config).mean())
            grads = clip_by_hand(torch.autograd.grad(loss, [ref_params[k] for k in index]), max_grad_norm)
            ref_opt.zero_grad(set_to_none=True)
            for k, g in zip(index, grads):
                ref_params[k].grad = g
                assert_close(records[step][k], g, f"agent {i}, step {step}, parameter {k}")
            ref_opt.step()
            step += 1
        with torch.no_grad():
            factor = factor * torch.exp(log_prob(ref, i, obs[i], actions[i], config) - behaviour[i])
    assert outside_clip, "the ratio never left the clip range: the clip is untested"
    assert (learner.factors[order[-1]] - 1).abs().max() > 0.05, "M stayed ~1: the factors are untested"
    for k, (p, q) in enumerate(zip(params, ref_params)):
        assert_close(p, q, f"parameter {k} after the update", rtol=1e-3, atol=1e-5)


# -- HATRPO --------------------------------------------------------------------------------
def test_hatrpo_weights_each_agent_by_the_earlier_agents_ratios():
    """Agent ``i_m``'s trust-region step is handed ``M · A``, ``M`` the product of the ratios of
    the agents before it (their policies after their steps over the rollout's)."""
    config = HATRPOConfig(hidden="5", kl_threshold=0.05)
    learner = HATRPO(config, spec(), seed=4)
    sharpen(learner)
    obs, actions, advantages = batch(4)
    with torch.no_grad():
        before = [log_prob(learner.actor, i, obs[i], actions[i], config) for i in range(N)]
    handed, real = {}, learner.trust_region_step

    def spy(agent, obs_i, actions_i, old_log_prob, weighted):
        handed[agent] = weighted.detach().clone()
        return real(agent, obs_i, actions_i, old_log_prob, weighted)

    learner.trust_region_step = spy
    learner.update_actors(obs, actions, advantages)
    with torch.no_grad():
        after = [log_prob(learner.actor, i, obs[i], actions[i], config) for i in range(N)]
    factor = torch.ones(B)
    for i in learner.order:
        assert_close(handed[i], factor * advantages[i], f"agent {i}'s weighted advantages", rtol=1e-4)
        factor = factor * torch.exp(after[i] - before[i])
    assert learner.steps[learner.order[0]] > 0 and (factor - 1).abs().max() > 0.05, "M stayed 1: untested"


class HandPolicy:
    """Member 0's policy as a function of its flattened parameters (network and std), in float64
    with the network written out: the surrogate, the KL and its Hessian by autograd."""

    def __init__(self, learner, obs, actions, old_log_prob, weighted):
        self.learner, self.obs, self.actions = learner, obs.double(), actions.double()
        self.old_log_prob, self.weighted = old_log_prob.double(), weighted.double()
        self.names = [name for name, _ in learner.actor.net.members[0].named_parameters()]
        tensors = [p.detach().double() for p in learner.member_parameters(0)]
        self.shapes = [t.shape for t in tensors]
        self.theta0 = torch.cat([t.flatten() for t in tensors])
        self.old = self.dist(self.theta0)
        self.old = Normal(self.old.loc.detach(), self.old.scale.detach())

    def dist(self, theta):
        parts = [chunk.view(shape) for chunk, shape in zip(theta.split([math.prod(s) for s in self.shapes]),
                                                          self.shapes)]
        net, log_std = dict(zip(self.names, parts[:-1])), parts[-1]
        x = member_forward(net, self.obs)
        c = self.learner.config
        std = torch.sigmoid(log_std / c.std_x_coef) * c.std_y_coef
        return Normal(x, std.expand_as(x))

    def surrogate(self, theta):
        ratio = torch.exp(self.dist(theta).log_prob(self.actions).sum(-1) - self.old_log_prob)
        return (ratio * self.weighted).mean()

    def kl(self, theta):
        return kl_divergence(self.old, self.dist(theta)).sum(-1).mean()

    def line_search(self, full_step, expected, c):
        """The first fraction ``β^j`` whose step keeps the KL below δ, improves the surrogate, and by
        at least ``accept_ratio`` of ``β^j · expected``; with the reasons the earlier ones failed."""
        start, fraction, failed = self.surrogate(self.theta0).item(), 1.0, []
        for _ in range(c.ls_steps):
            theta = self.theta0 + fraction * full_step
            improvement, kl = self.surrogate(theta).item() - start, self.kl(theta).item()
            reasons = {"kl": kl >= c.kl_threshold, "worse": improvement <= 0,
                       "ratio": improvement / (expected * fraction) <= c.accept_ratio}
            if not any(reasons.values()):
                return fraction, theta, kl, improvement, failed
            failed.append(reasons)
            fraction *= c.backtrack_coeff
        return 0.0, self.theta0, 0.0, 0.0, failed


def trust_region_by_hand(monkeypatch, seed=5, **overrides):
    """One ``trust_region_step`` of agent 0 and the same step by hand: ``(learner result, hand
    fraction, hand parameters, hand kl, hand improvement, the failed fractions' reasons, the
    learner's parameters after)``; the gradient handed to the conjugate gradient is checked
    against the hand gradient of ``mean(r · M A)``."""
    config = HATRPOConfig(**{"hidden": "4", **overrides})
    learner = HATRPO(config, spec(), seed=seed)
    sharpen(learner, 10.0)
    obs, actions, advantages = batch(seed)
    weighted = advantages[0] * torch.linspace(0.5, 1.5, B)  # an M that is not 1
    with torch.no_grad():
        old = log_prob(learner.actor, 0, obs[0], actions[0], config)
    hand = HandPolicy(learner, obs[0], actions[0], old, weighted)
    solved, real = {}, hatrpo.conjugate_gradient

    def spy(matvec, b, iterations, *args, **kwargs):
        solved["b"], solved["x"] = b.detach().clone(), real(matvec, b, iterations, *args, **kwargs)
        return solved["x"]

    monkeypatch.setattr(hatrpo, "conjugate_gradient", spy)
    result = learner.trust_region_step(0, obs[0], actions[0], old, weighted)
    after = torch.cat([p.detach().flatten() for p in learner.member_parameters(0)]).double()

    theta0 = hand.theta0.clone().requires_grad_(True)
    grad = torch.autograd.grad(hand.surrogate(theta0), theta0)[0]
    np.testing.assert_allclose(solved["b"].double(), grad, rtol=1e-3, atol=1e-6, err_msg="the gradient")
    fisher = torch.autograd.functional.hessian(hand.kl, hand.theta0)
    damped = fisher + config.cg_damping * torch.eye(len(hand.theta0), dtype=torch.float64)
    x = solved["x"].double()
    full_step = x * math.sqrt(2 * config.kl_threshold / (x @ damped @ x).item())
    fraction, theta, kl, improvement, failed = hand.line_search(full_step, (grad @ full_step).item(), config)
    return result, fraction, theta, kl, improvement, failed, after


def test_hatrpo_step_length_and_line_search_by_hand(monkeypatch):
    """The step: ``x · sqrt(2δ / xᵀ(F + λI)x)`` (``F`` the Hessian of the mean KL, by autograd)
    times the first accepted fraction; the reported KL is ``KL(π_old ‖ π_new)``."""
    result, fraction, theta, kl, improvement, _, after = trust_region_by_hand(monkeypatch, kl_threshold=0.05)
    assert fraction > 0, "no step accepted by hand: nothing is tested"
    assert result["fraction"] == pytest.approx(fraction)
    assert result["kl"] == pytest.approx(kl, rel=1e-3)
    assert result["improvement"] == pytest.approx(improvement, rel=1e-3)
    np.testing.assert_allclose(after, theta, rtol=1e-3, atol=1e-5)


def test_hatrpo_line_search_rejects_a_step_beyond_the_trust_region(monkeypatch):
    """A large trust region without damping: the quadratic model underestimates the KL, so the
    first fractions improve the surrogate enough but leave the trust region, and are turned down
    until ``β^j`` brings the KL below δ."""
    result, fraction, theta, kl, _, failed, after = trust_region_by_hand(
        monkeypatch, kl_threshold=0.5, cg_damping=0.0, accept_ratio=0.0)
    assert any(r["kl"] and not r["worse"] and not r["ratio"] for r in failed), \
        f"no fraction was turned down by the KL alone: {failed}"
    assert 0 < fraction < 1 and kl < 0.5
    assert result["fraction"] == pytest.approx(fraction)
    np.testing.assert_allclose(after, theta, rtol=1e-3, atol=1e-5)


def test_hatrpo_line_search_accept_ratio_by_hand(monkeypatch):
    """A demanding accept ratio: the first fractions improve the surrogate within the trust region
    but by less than ``accept_ratio`` of the linear model's ``β^j g·s``; the first one that
    reaches it is taken."""
    result, fraction, theta, _, _, failed, after = trust_region_by_hand(monkeypatch, kl_threshold=0.05,
                                                                      accept_ratio=0.9)
    assert any(r["ratio"] and not r["kl"] and not r["worse"] for r in failed), \
        f"no fraction was turned down by the accept ratio alone: {failed}"
    assert 0 < fraction < 1
    assert result["fraction"] == pytest.approx(fraction)
    np.testing.assert_allclose(after, theta, rtol=1e-3, atol=1e-5)


# -- GAE -----------------------------------------------------------------------------------
def test_gae_by_hand_with_truncation_and_termination():
    """``δ_t = r_t + γ (1 − d_t) V(s'_t) − V(s_t)``, ``A_t = δ_t + γλ (1 − e_t) A_{t+1}``: a
    truncation (``e`` without ``d``) still bootstraps from ``V(s')`` but stops the trace, a
    termination does neither; returns ``A + V(s)``. Two copies, two agents, one loop in floats."""
    T, gamma, lam = 6, 0.9, 0.8
    g = torch.Generator().manual_seed(0)
    rewards, values, next_values = (torch.randn(T, 2, 2, generator=g) for _ in range(3))
    terminated = torch.tensor([[0, 0], [1, 0], [0, 0], [0, 1], [0, 0], [0, 0]], dtype=torch.float32)
    ended = torch.tensor([[0, 1], [1, 0], [0, 0], [1, 1], [0, 0], [0, 1]], dtype=torch.float32)
    advantages, returns = gae(rewards, values, next_values, terminated, ended, gamma, lam)
    for c in range(2):
        for i in range(2):
            running = 0.0
            for t in reversed(range(T)):
                bootstrap = 0.0 if terminated[t, c] else gamma * next_values[t, c, i].item()
                delta = rewards[t, c, i].item() + bootstrap - values[t, c, i].item()
                running = delta + (0.0 if ended[t, c] else gamma * lam * running)
                assert advantages[t, c, i].item() == pytest.approx(running, rel=1e-5, abs=1e-6), (t, c, i)
                assert returns[t, c, i].item() == pytest.approx(running + values[t, c, i].item(), rel=1e-5, abs=1e-6)


# -- value normalisation and the critic ----------------------------------------------------------
class HandValueNorm:
    """HARL's ValueNorm in floats: ``m ← βm + (1−β) mean x``, ``m2 ← βm2 + (1−β) mean x²``,
    ``d ← βd + (1−β)``; ``μ = m / d``, ``σ² = max(m2 / d − μ², 0.01)``, per agent."""

    def __init__(self, n, beta):
        self.beta, self.m, self.m2, self.d = beta, np.zeros(n), np.zeros(n), 0.0

    def update(self, x):
        x = np.asarray(x, dtype=np.float64)
        self.m = self.beta * self.m + (1 - self.beta) * x.mean(0)
        self.m2 = self.beta * self.m2 + (1 - self.beta) * (x ** 2).mean(0)
        self.d = self.beta * self.d + (1 - self.beta)

    def stats(self):
        mean = self.m / self.d
        return mean, np.maximum(self.m2 / self.d - mean ** 2, 1e-2)


def test_value_norm_by_hand():
    """Three updates of two agents' targets (one agent's nearly constant: its variance is floored at
    0.01), with a small β so the weighting shows, and HARL's default β = 0.99999; normalise and
    denormalise by the debiased statistics."""
    rng = np.random.default_rng(0)
    for beta in (0.6, None):
        norm = ValueNorm(2) if beta is None else ValueNorm(2, beta=beta)
        hand = HandValueNorm(2, 0.99999 if beta is None else beta)
        for k in range(3):
            x = np.stack([rng.normal(3.0 * k, 2.0, 8), 5.0 + 0.01 * rng.normal(size=8)], axis=1)
            norm.update(torch.as_tensor(x, dtype=torch.float32))
            hand.update(x)
            mean, var = hand.stats()
            got_mean, got_var = norm.stats()
            np.testing.assert_allclose(got_mean, mean, rtol=1e-4)
            np.testing.assert_allclose(got_var, var, rtol=1e-3)
            y = rng.normal(size=(5, 2))
            np.testing.assert_allclose(norm.normalize(torch.as_tensor(y, dtype=torch.float32)),
                                       (y - mean) / np.sqrt(var), rtol=1e-3, atol=1e-4)
            np.testing.assert_allclose(norm.denormalize(torch.as_tensor(y, dtype=torch.float32)),
                                       y * np.sqrt(var) + mean, rtol=1e-3, atol=1e-4)
        assert var[1] == 1e-2  # the nearly constant agent's floor


def huber(error, delta):
    if delta == 0:
        return 0.5 * error ** 2
    small = error.abs() <= delta
    return torch.where(small, 0.5 * error ** 2, delta * (error.abs() - 0.5 * delta))


@pytest.mark.parametrize("huber_delta, max_grad_norm", [(0.5, 100.0), (0.0, 100.0), (0.5, 0.05)])
def test_critic_update_by_hand(huber_delta, max_grad_norm):
    """HARL's VCritic: each epoch the ValueNorm is updated with the (raw) returns, which it then
    normalises; the loss ``c_v · mean max(ℓ(y − V), ℓ(y − V_clip))``, ``V_clip = V_old +
    clip(V − V_old, ±ε)``, ``ℓ`` the Huber loss (δ) or half the squared error; the gradient norm
    clipped; ``critic_epochs`` Adam steps."""
    config = HAPPOConfig(hidden="5", critic_lr=0.05, critic_epochs=3, clip_param=0.1, huber_delta=huber_delta,
                         value_loss_coef=0.5, max_grad_norm=max_grad_norm)
    learner = HAPPO(config, spec(), seed=6)
    g = torch.Generator().manual_seed(6)
    states = torch.randn(B, STATE, generator=g)
    returns = 3.0 + 2.0 * torch.randn(B, N, generator=g)
    ref = copy.deepcopy(learner.critic)
    with torch.no_grad():
        old_values = ref(states.unsqueeze(0))[0] + 0.3 * torch.randn(B, N, generator=g)
    params = list(learner.critic.parameters())
    records = record_steps(learner.critic_opt, params)
    learner.update_critic(states, returns, old_values)

    assert len(records) == config.critic_epochs
    hand_norm = HandValueNorm(N, 0.99999)
    ref_params = list(ref.parameters())
    ref_opt = torch.optim.Adam(ref_params, lr=config.critic_lr, eps=config.opti_eps)
    for epoch in range(config.critic_epochs):
        hand_norm.update(returns.numpy())
        mean, var = hand_norm.stats()
        target = (returns - torch.as_tensor(mean, dtype=torch.float32)) / torch.as_tensor(np.sqrt(var),
                                                                                        dtype=torch.float32)
        values = ref(states.unsqueeze(0))[0]
        clipped = old_values + (values - old_values).clamp(-0.1, 0.1)
        loss = 0.5 * torch.max(huber(target - values, huber_delta), huber(target - clipped, huber_delta)).mean()
        grads = clip_by_hand(torch.autograd.grad(loss, ref_params), max_grad_norm)
        for k, (r, e) in enumerate(zip(records[epoch], grads)):
            assert_close(r, e, f"epoch {epoch}, parameter {k}")
            ref_params[k].grad = e
        ref_opt.step()
    for k, (p, q) in enumerate(zip(params, ref_params)):
        assert_close(p, q, f"parameter {k} after the update", rtol=1e-3, atol=1e-5)
    got_mean, got_var = learner.value_normalizer.stats()
    np.testing.assert_allclose(got_mean, mean, rtol=1e-4)
    np.testing.assert_allclose(got_var, var, rtol=1e-3)


def test_update_hands_the_learners_what_they_need():
    """``update``: GAE on the critic's values *denormalised* (of ``s`` and ``s'``), the actors get the
    advantages normalised once over all agents' samples together (mean, population std + 1e-5;
    HARL's EP normalisation), the critic the raw returns ``A + V(s)`` (it normalises them itself)
    and the values in the critic's normalised scale (for the value clip)."""
    T, copies, gamma, lam = 4, 2, 0.9, 0.8
    config = HAPPOConfig(n_steps=T, hidden="5", gamma=gamma, gae_lambda=lam)
    learner = HAPPO(config, spec(), seed=7)
    rng = np.random.default_rng(7)
    steps = []
    for t in range(T):
        step = {"obs": rng.normal(size=(copies, N, OBS)), "actions": rng.normal(size=(copies, N, ACT)),
                "rewards": rng.normal(size=(copies, N)), "terminated": np.array([t == 1, 0.0]),
                "ended": np.array([t == 1, t == 2]), "state": rng.normal(size=(copies, STATE)),
                "next_state": rng.normal(size=(copies, STATE))}
        steps.append(step)
        learner.observe(step["obs"], step["actions"], step["rewards"], None, step["terminated"], step["state"],
                        step["next_state"], ended=step["ended"])
    with torch.no_grad():  # a value normaliser far from the identity
        learner.value_normalizer.mean.copy_(torch.tensor([2.0, -1.0, 0.5]))
        learner.value_normalizer.mean_sq.copy_(torch.tensor([8.0, 2.0, 0.5]))
        learner.value_normalizer.debias.fill_(1.0)
    mu, sigma = np.array([2.0, -1.0, 0.5]), np.sqrt([4.0, 1.0, 0.25])
    weights = rng.normal(size=(STATE, N))
    learner.values = lambda s: s @ torch.as_tensor(weights, dtype=torch.float32)  # normalised V_i(s)
    got = {}
    learner.update_actors = lambda obs, actions, advantages: got.update(obs=obs, actions=actions, adv=advantages) or {}
    learner.update_critic = lambda states, returns, values: got.update(states=states, returns=returns,
                                                                       values=values) or {}
    learner.update()

    v = lambda s: np.asarray(s) @ weights  # noqa: E731
    advantages, returns, olds = np.zeros((T, copies, N)), np.zeros((T, copies, N)), np.zeros((T, copies, N))
    for c in range(copies):
        running = np.zeros(N)
        for t in reversed(range(T)):
            s = steps[t]
            value = v(s["state"][c]) * sigma + mu
            bootstrap = 0.0 if s["terminated"][c] else gamma * (v(s["next_state"][c]) * sigma + mu)
            running = s["rewards"][c] + bootstrap - value + (0.0 if s["ended"][c] else gamma * lam * running)
            advantages[t, c], returns[t, c], olds[t, c] = running, running + value, v(s["state"][c])
    flat = advantages.reshape(T * copies, N)
    normalised = (flat - flat.mean()) / (flat.std() + 1e-5)
    np.testing.assert_allclose(got["adv"], normalised.T, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got["returns"], returns.reshape(T * copies, N), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got["values"], olds.reshape(T * copies, N), rtol=1e-4, atol=1e-5)
    obs = np.stack([s["obs"] for s in steps]).reshape(T * copies, N, OBS)
    np.testing.assert_allclose(got["obs"], obs.transpose(1, 0, 2), rtol=1e-6)
    np.testing.assert_allclose(got["states"], np.stack([s["state"] for s in steps]).reshape(T * copies, STATE),
                               rtol=1e-6)
    assert len(learner.buffer) == 0 and learner.updates == 1


# -- policies ------------------------------------------------------------------------------
def test_log_probs_entropies_and_kls_match_torch_distributions():
    """Gaussians (std ``sigmoid(θ / x) · y`` with x = 2, y = 0.7) and ``MultiDiscrete`` categoricals
    (branches 3 and 2, each block normalised on its own): log-probabilities and entropies summed
    over dimensions or branches, ``KL(old ‖ new)``, against ``torch.distributions``."""
    obs, actions, _ = batch(8)
    config = HAPPOConfig(hidden="5", std_x_coef=2.0, std_y_coef=0.7)
    learner = HAPPO(config, spec(), seed=8)
    sharpen(learner)
    with torch.no_grad():
        for p in learner.actor.log_std:
            p.normal_(0.0, 1.5)
        mean, std = learner.distribution(obs)
        other = (mean + 0.3 * torch.randn_like(mean), std * torch.exp(0.4 * torch.randn_like(std)))
        lp, ent = learner.log_prob_entropy((mean, std), actions)
        kl = learner.kl((mean, std), other)
    for i in range(N):
        with torch.no_grad():
            expected = Normal(learner.actor.net.forward_member(i, obs[i]),
                              (torch.sigmoid(learner.actor.log_std[i] / 2.0) * 0.7).expand(B, ACT))
        assert_close(mean[i], expected.loc, "mean")
        assert_close(std[i], expected.scale, "std")
        assert_close(lp[i], expected.log_prob(actions[i]).sum(-1), "log-prob", rtol=1e-4, atol=1e-5)
        assert_close(ent[i], expected.entropy().sum(-1), "entropy", rtol=1e-4, atol=1e-5)
        assert_close(kl[i], kl_divergence(expected, Normal(other[0][i], other[1][i])).sum(-1), "kl", rtol=1e-3,
                     atol=1e-6)

    branches = (3, 2)
    learner = HAPPO(HAPPOConfig(hidden="5"), spec(branches), seed=9)
    sharpen(learner)
    choices = torch.stack([torch.randint(0, b, (N, B), generator=torch.Generator().manual_seed(b)) for b in branches],
                          dim=-1).float()
    with torch.no_grad():
        dist = learner.distribution(obs)
        lp, ent = learner.log_prob_entropy(dist, choices)
        perturbed = torch.cat([torch.log_softmax(block + torch.randn_like(block), dim=-1)
                               for block in dist.split(branches, dim=-1)], dim=-1)
        kl = learner.kl(dist, perturbed)
        logits = torch.stack([learner.actor.net.forward_member(i, obs[i]) for i in range(N)])
    old = [Categorical(logits=logits[..., :3]), Categorical(logits=logits[..., 3:])]
    new = [Categorical(logits=perturbed[..., :3]), Categorical(logits=perturbed[..., 3:])]
    assert_close(lp, old[0].log_prob(choices[..., 0]) + old[1].log_prob(choices[..., 1]), "log-prob", rtol=1e-4,
                 atol=1e-5)
    assert_close(ent, old[0].entropy() + old[1].entropy(), "entropy", rtol=1e-4, atol=1e-5)
    assert_close(kl, kl_divergence(old[0], new[0]) + kl_divergence(old[1], new[1]), "kl", rtol=1e-3, atol=1e-6)


def test_act_samples_the_policies_or_takes_their_modes():
    """``noise > 0``: a Gaussian sample around each agent's mean with its std (unclipped), a
    categorical sample per branch; ``noise = 0``: the mean, each branch's most likely choice.
    ``env_actions`` clips to [-1, 1], then maps to the env's box."""
    copies = 4000
    box = LearnerSpec(N, OBS, ACT, state_dim=STATE, action_low=(0.0, -2.0), action_high=(1.0, 2.0))
    learner = HAPPO(HAPPOConfig(hidden="5"), box, seed=11)
    sharpen(learner)
    obs = np.repeat(np.random.default_rng(11).normal(size=(1, N, OBS)), copies, axis=0)
    with torch.no_grad():
        dists = [policy(learner.actor, i, torch.as_tensor(obs[:1, i], dtype=torch.float32), learner.config)
                 for i in range(N)]
    mean = np.stack([d.loc[0].numpy() for d in dists])
    std = np.stack([d.scale[0].numpy() for d in dists])
    np.testing.assert_allclose(learner.act(obs[:1], noise=0.0)[0], mean, rtol=1e-5, atol=1e-6)
    samples = learner.act(obs, noise=1.0)
    np.testing.assert_allclose(samples.mean(0), mean, atol=5 * std.max() / math.sqrt(copies))
    np.testing.assert_allclose(samples.std(0), std, rtol=0.08)
    raw = np.array([[-3.0, 0.5], [0.2, 5.0], [0.0, -1.0]])
    np.testing.assert_allclose(learner.env_actions(raw), [[0.0, 1.0], [0.6, 2.0], [0.5, -2.0]], rtol=1e-6)

    learner = HAPPO(HAPPOConfig(hidden="5"), spec((3, 2)), seed=12)
    sharpen(learner, 3.0)
    with torch.no_grad():
        logits = torch.stack([learner.actor.net.forward_member(i, torch.as_tensor(obs[:1, i], dtype=torch.float32))[0]
                              for i in range(N)])
    probs = [torch.softmax(logits[:, :3], -1).numpy(), torch.softmax(logits[:, 3:], -1).numpy()]
    mode = learner.act(obs[:1], noise=0.0)[0]
    np.testing.assert_array_equal(mode, np.stack([p.argmax(-1) for p in probs], axis=-1))
    samples = learner.act(obs, noise=1.0)
    for b, p in enumerate(probs):
        frequencies = np.stack([(samples[:, :, b] == k).mean(0) for k in range(p.shape[-1])], axis=-1)
        np.testing.assert_allclose(frequencies, p, atol=0.04)


# -- the rollout -----------------------------------------------------------------------------
def test_rollout_state_round_trip():
    """``observe`` stores ``reward_scale`` × the rewards; the rollout's saved state is a copy (later
    steps do not change it) and loads into a fresh storage (3 steps of 2 copies)."""
    learner = HAPPO(HAPPOConfig(n_steps=5, hidden="5", reward_scale=2.5), spec(), seed=10)
    rng = np.random.default_rng(10)
    rewards = []
    for _ in range(3):
        rewards.append(rng.normal(size=(2, N)))
        learner.observe(rng.normal(size=(2, N, OBS)), rng.normal(size=(2, N, ACT)), rewards[-1], None, np.zeros(2),
                        rng.normal(size=(2, STATE)), rng.normal(size=(2, STATE)), ended=np.zeros(2))
    np.testing.assert_allclose(learner.buffer.arrays["rewards"][:3], 2.5 * np.stack(rewards), rtol=1e-6)
    saved = learner.buffer.state_dict()
    kept = {k: np.array(v, copy=True) for k, v in saved.items() if k != "size"}
    learner.buffer.clear()
    for _ in range(2):
        learner.observe(rng.normal(size=(2, N, OBS)), rng.normal(size=(2, N, ACT)), rng.normal(size=(2, N)), None,
                        np.ones(2), rng.normal(size=(2, STATE)), rng.normal(size=(2, STATE)), ended=np.ones(2))
    for key, value in kept.items():
        np.testing.assert_array_equal(saved[key], value, err_msg=f"{key} changed after the state was taken")
    fresh = RolloutStorage(5, N, OBS, ACT, STATE)
    fresh.load_state_dict(saved)
    assert len(fresh) == 3
    for key, value in kept.items():
        np.testing.assert_array_equal(fresh.arrays[key][:3], value)
