"""HATRPO — heterogeneous-agent trust region policy optimisation (Kuba et al. 2022, "Trust Region
Policy Optimisation in Multi-Agent Reinforcement Learning", ICLR; the HARL code,
``harl/algorithms/actors/hatrpo.py`` and ``harl/utils/trpo_util.py``).

The agents are updated one after another in a fresh random permutation, as HAPPO
(:mod:`baselines.happo`), each on the advantage weighted by the earlier agents' ratio product
``M``; agent ``i_m`` takes one natural-gradient step on the surrogate
``L(θ) = E[M · r_θ · A]`` (``r_θ`` its policy ratio to the rollout's policy) under the trust
region ``KL(π_old ‖ π_θ) ≤ δ`` (TRPO, Schulman et al. 2015):

1. ``g = ∇L``; the step direction ``x ≈ (F + λI)⁻¹ g`` by ``cg_iterations`` conjugate-gradient
   iterations, ``F`` the Fisher matrix, the Hessian of the mean KL at the current parameters
   (its products as ``Jᵀ M J v``: :meth:`HATRPO.fisher_operator`), damping ``λ`` = 0.1 as HARL;
2. the full step ``x · sqrt(2δ / xᵀ(F + λI)x)`` (the KL's quadratic model reaches δ);
3. a backtracking line search: fractions ``1, β, β², …`` (``ls_steps`` tries, β =
   ``backtrack_coeff``) until the step keeps the sampled mean KL below δ, improves the
   surrogate, and improves it by at least ``accept_ratio`` of the linear model's expectation;
   if no fraction passes, the agent's policy stays as it was.

**KL** (the Fisher matrix's and the line search's): the exact ``KL(π_old ‖ π_θ)`` for both
action kinds, the Gaussians' closed form and, for discrete actions, the categorical
``Σ_k p_old,k (log p_old,k − log p_θ,k)`` summed over ``MultiDiscrete`` branches. This deviates from
HARL for discrete actions: ``kl_divergence`` of ``harl/utils/trpo_util.py`` takes the closed form
for Gaussians but for a categorical ``kl_approx(old_logits, new_logits)``, i.e.
``Σ_k [exp(x_k) − 1 − x_k]`` with ``x_k = log p_θ,k − log p_old,k`` over all choices, each choice
weighted alike instead of by its probability ``p_old,k``. That is not the KL: its Hessian at
``θ_old`` is ``Σ_k ∇x_k ∇x_kᵀ`` where the Fisher matrix is ``Σ_k p_old,k ∇x_k ∇x_kᵀ``, so it
overstates the curvature along unlikely choices and its δ bounds another quantity. The exact KL
costs the same here (every choice's log-probability is at hand), its Hessian is the Fisher matrix
the natural-gradient step assumes, and δ then bounds what the trust region says (the mean KL);
HARL's measure, never below the KL to second order, gives shorter steps where a policy is
confident.

Defaults: HARL's ``tuned_configs/mamujoco/Ant-v2-4x2/hatrpo/config.json`` (δ = 0.005, 10 line
search steps, β = 0.8, accept ratio 0.5; conjugate gradient with 10 iterations and residual
tolerance 1e-10 from ``trpo_util.py``). ``factors``, ``order`` and ``steps`` keep the last
update's ``M``, permutation and accepted step fractions (0 for a rejected step).
"""

from __future__ import annotations

import sys

import torch
from torch.nn.utils import parameters_to_vector, vector_to_parameters

# HATRPOConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import HATRPOConfig
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.onpolicy import OnPolicyLearner, spec_of, venv_state  # noqa: F401


def conjugate_gradient(matvec, b: torch.Tensor, iterations: int, residual_tol: float = 1e-10) -> torch.Tensor:
    """``x`` with ``A x ≈ b`` for a symmetric positive-definite ``A`` given as ``matvec``."""
    x = torch.zeros_like(b)
    r, p = b.clone(), b.clone()
    rr = r @ r
    for _ in range(iterations):
        ap = matvec(p)
        alpha = rr / (p @ ap)
        x += alpha * p
        r -= alpha * ap
        new_rr = r @ r
        if new_rr < residual_tol:
            break
        p = r + (new_rr / rr) * p
        rr = new_rr
    return x


class HATRPO(OnPolicyLearner):
    """Agents updated in a random order, each by a trust-region step on the ``M``-weighted surrogate."""

    CONFIG = HATRPOConfig

    def __init__(self, config: HATRPOConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        super().__init__(config, spec, seed, device)
        self.factors, self.order, self.steps = None, None, None

    def _detached(self, dist):
        return tuple(t.detach() for t in dist) if isinstance(dist, tuple) else dist.detach()

    def fisher_operator(self, agent: int, obs: torch.Tensor):
        """``v -> (F + λI) v`` for agent ``agent``'s policy on ``obs`` at its current parameters
        ``θ⁰``: ``F`` the Hessian of the mean ``KL(π_θ⁰ ‖ π_θ)`` at ``θ = θ⁰``.

        At ``θ⁰`` that Hessian is the Fisher matrix ``F = (1/B) Σ_b J_bᵀ M_b J_b`` (TRPO, Schulman
        et al. 2015, Appendix C): ``J_b`` the Jacobian of sample ``b``'s distribution parameters
        with respect to ``θ`` and ``M_b`` the KL's Hessian in those parameters — for a Gaussian,
        ``1/σ²`` on the mean and ``2/σ²`` on the standard deviation (no cross terms at ``θ⁰``); for
        each categorical branch over log-probabilities ``ℓ`` (``p = exp ℓ``), ``diag(p)``, since
        ``Jᵀ diag(p) J`` over ``ℓ`` equals ``Jᵀ (diag(p) − p pᵀ) J`` over the logits. Each product
        is then ``J v`` by the network's tangent pass (:meth:`~baselines.common.nets.AgentMLP.linearize_member`),
        ``M`` elementwise, and ``Jᵀ`` by one backward pass through the graph of one forward pass,
        built once for the whole conjugate-gradient solve: the same products as the double
        back-propagation of the KL's gradient that HARL does (``trpo_util.py``'s
        ``fisher_vector_product``), to float rounding, at about a third of its cost here (it never
        differentiates the ``LayerNorm``'s backward). The parameters must not change while the
        operator is used."""
        params = self.member_parameters(agent)
        member = self._member(agent)
        out, jvp = self.actor.net.linearize_member(member, obs)
        net_params = params[:-1] if self.continuous else params
        damping, batch = self.config.cg_damping, obs.shape[0]
        if self.continuous:
            c = self.config
            with torch.no_grad():
                sig = torch.sigmoid(self.actor.log_std[member] / c.std_x_coef)
                std = sig * c.std_y_coef
                metric_mean = 1.0 / (std * std * batch)  # 1/σ², averaged over the batch
                # σ = sigmoid(w / x) y is one parameter vector for every sample: (dσ/dw)² · 2/σ²
                std_diagonal = (c.std_y_coef * sig * (1 - sig) / c.std_x_coef) ** 2 * 2.0 / (std * std)
        else:
            with torch.no_grad():
                probs = torch.cat([torch.softmax(block, dim=-1) for block in out.detach().split(self.branches, dim=-1)],
                                  dim=-1)
        sizes = [p.numel() for p in params]

        def product(vector: torch.Tensor) -> torch.Tensor:
            tangents = [chunk.view_as(p) for chunk, p in zip(vector.split(sizes), params)]
            with torch.no_grad():
                d_out = jvp(tangents[:len(net_params)])
                if self.continuous:
                    weighted = d_out * metric_mean
                else:  # the log-probabilities' tangents, block by block, weighted by p
                    d_log = torch.cat([block - (p * block).sum(-1, keepdim=True) for block, p in
                                       zip(d_out.split(self.branches, dim=-1), probs.split(self.branches, dim=-1))],
                                      dim=-1)
                    weighted = probs * d_log / batch
            grads = torch.autograd.grad(out, net_params, grad_outputs=weighted, retain_graph=True)
            if self.continuous:
                grads = (*grads, std_diagonal * tangents[-1])
            return parameters_to_vector(grads).detach() + damping * vector

        return product

    def fisher_vector_product(self, agent: int, obs: torch.Tensor, vector: torch.Tensor) -> torch.Tensor:
        """``(F + λI) v`` (one product of :meth:`fisher_operator`)."""
        return self.fisher_operator(agent, obs)(vector)

    def trust_region_step(self, agent: int, obs, actions, old_log_prob, weighted_advantages) -> dict:
        """One HATRPO step of ``agent`` (module docstring); returns the accepted fraction (0 when
        the policy was kept), the step's mean KL and the surrogate's improvement."""
        c = self.config
        params = self.member_parameters(agent)

        def surrogate() -> torch.Tensor:
            log_prob, _ = self.log_prob_entropy(self.distribution(obs, agent=agent), actions)
            return (torch.exp(log_prob - old_log_prob) * weighted_advantages).mean()

        loss = surrogate()
        grad = parameters_to_vector(torch.autograd.grad(loss, params)).detach()
        with torch.no_grad():
            old_dist = self._detached(self.distribution(obs, agent=agent))
        fisher = self.fisher_operator(agent, obs)
        direction = conjugate_gradient(fisher, grad, c.cg_iterations)
        quadratic = direction @ fisher(direction)
        del fisher  # frees the KL's graph before the line search moves the parameters
        full_step = direction * torch.sqrt(2 * c.kl_threshold / quadratic.clamp_min(1e-12))
        start = parameters_to_vector(params).detach().clone()
        expected = (grad @ full_step).item()
        fraction = 1.0
        with torch.no_grad():
            for _ in range(c.ls_steps):
                vector_to_parameters(start + fraction * full_step, params)
                improvement = (surrogate() - loss).item()
                kl = self.kl(old_dist, self.distribution(obs, agent=agent)).mean().item()
                if kl < c.kl_threshold and improvement > 0 and improvement / max(expected * fraction, 1e-12) > \
                        c.accept_ratio:
                    return {"fraction": fraction, "kl": kl, "improvement": improvement}
                fraction *= c.backtrack_coeff
            vector_to_parameters(start, params)
        return {"fraction": 0.0, "kl": 0.0, "improvement": 0.0}

    def update_actors(self, obs, actions, advantages) -> dict:
        n, batch = self.n_agents, obs.shape[1]
        with torch.no_grad():
            old_log_prob, _ = self.log_prob_entropy(self.distribution(obs), actions)
        factor = torch.ones(batch, device=self.device)
        self.order, self.factors, self.steps = self._agent_order(), torch.ones(n, batch, device=self.device), {}
        kls, improvements = [], []
        for i in self.order:
            self.factors[i] = factor
            result = self.trust_region_step(i, obs[i], actions[i], old_log_prob[i], factor * advantages[i])
            self.steps[i] = result["fraction"]
            kls.append(result["kl"])
            improvements.append(result["improvement"])
            with torch.no_grad():
                new_log_prob, _ = self.log_prob_entropy(self.distribution(obs[i], agent=i), actions[i])
                factor = factor * torch.exp(new_log_prob - old_log_prob[i])
        return {"train/kl": sum(kls) / n, "train/surrogate_improvement": sum(improvements) / n,
                "train/accepted": sum(f > 0 for f in self.steps.values()) / n, "train/factor": factor.mean().item()}


def make_learner(config: HATRPOConfig, venv, seed: int = 0, device: str = "cpu") -> HATRPO:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv`` made with ``state=True``)."""
    return HATRPO(config, spec_of(venv), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> HATRPO:
    return HATRPO.load(path, device=device)


#: Self-play can play snapshots of this learner's ``actor``.
HAS_ACTOR = True


def train(config: HATRPOConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu"):
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
