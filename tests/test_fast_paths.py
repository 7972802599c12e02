"""The learners' fast paths give the numbers of the plain ones: the stacked actors kept between
optimiser steps, and training on the batched env's face against one env per copy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from baselines.common.nets import AgentMLP


def plain_forward(net: AgentMLP, x: torch.Tensor) -> torch.Tensor:
    """Every member on its own (``forward_member``), stacked: the reference of the fused forward."""
    return torch.stack([net.forward_member(i, x[i]) for i in range(net.n_members)])


def test_kept_stacks_follow_every_change_of_the_parameters():
    torch.manual_seed(0)
    net = AgentMLP(3, 5, 2, hidden=(8, 8))
    x = torch.randn(3, 4, 5)
    with torch.no_grad():
        torch.testing.assert_close(net(x), plain_forward(net, x), rtol=0, atol=1e-6)
        first = net(x)
    optimiser = torch.optim.Adam(net.parameters(), lr=0.1)
    net(x).square().sum().backward()  # with gradients: built anew, differentiable
    optimiser.step()
    with torch.no_grad():
        after_step = net(x)
        assert not torch.equal(after_step, first)
        torch.testing.assert_close(after_step, plain_forward(net, x), rtol=0, atol=1e-6)
        other = AgentMLP(3, 5, 2, hidden=(8, 8))
        net.load_state_dict(other.state_dict())
        torch.testing.assert_close(net(x), other(x), rtol=0, atol=0)
        net.members[1].linears[0].weight.mul_(2.0)  # an in-place change of one member
        torch.testing.assert_close(net(x), plain_forward(net, x), rtol=0, atol=1e-6)
    assert net(x).requires_grad


@pytest.mark.parametrize("activation, layer_norm, input_norm", [
    ("relu", True, True), ("tanh", True, False), ("leaky_relu", False, True), ("relu", False, False)])
def test_linearize_member_is_torchs_forward_mode_jvp(activation, layer_norm, input_norm):
    """``AgentMLP.linearize_member``: its output is ``forward_member``'s (with a graph), and its
    ``jvp`` is ``torch.func.jvp`` of the member's output in its parameters (forward-mode
    autodiff, an independent reference), in float64, for each activation, with and without
    the layer and input norms, with every parameter's tangent random (the norms' included)."""
    torch.manual_seed(0)
    net = AgentMLP(2, 6, 3, hidden=(9, 7), activation=activation, layer_norm=layer_norm,
                   input_norm=input_norm).double()
    with torch.no_grad():  # norms away from their (1, 0) start, so that γ and β matter
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
    x = torch.randn(11, 6, dtype=torch.float64)
    params = net.member_parameters(1)
    out, jvp = net.linearize_member(1, x)
    assert out.requires_grad
    torch.testing.assert_close(out, net.forward_member(1, x), rtol=0, atol=0)
    names = [name for name, _ in net.members[1].named_parameters()]

    class Member(torch.nn.Module):  # member 1 as a module of its own, for torch.func.functional_call
        def __init__(self):
            super().__init__()
            self.net = net

        def forward(self, inputs):
            return self.net.forward_member(1, inputs)

    def forward(*values):
        return torch.func.functional_call(Member(), {f"net.members.1.{n}": v for n, v in zip(names, values)}, (x,))

    for seed in (1, 2):
        generator = torch.Generator().manual_seed(seed)
        tangents = [torch.randn(p.shape, generator=generator, dtype=torch.float64) for p in params]
        _, reference = torch.func.jvp(forward, tuple(p.detach() for p in params), tuple(tangents))
        torch.testing.assert_close(jvp(tangents), reference, rtol=1e-10, atol=1e-10)


LEARNERS = {
    "happo": dict(n_steps=20, hidden="16,16"),
    "mappo": dict(n_steps=20, hidden="16,16"),
    "hatrpo": dict(n_steps=20, hidden="16,16"),
    "maddpg": dict(batch_size=16, hidden="16,16", learning_starts=30, buffer_size=500),
    "mqf": dict(batch_size=16, hidden="16,16", learning_starts=30, buffer_size=500),
    "maac": dict(batch_size=16, learning_starts=30, buffer_size=500),
}


@pytest.mark.parametrize("algo", sorted(LEARNERS))
def test_training_on_the_batched_env_is_training_on_one_env_per_copy(algo):
    """The same seeds give the same learner, bit for bit, on either face (the loop reads the
    batched step's arrays where it would read the slots' dicts)."""
    import importlib

    import pz_faultyrobots
    from baselines.common import config as configs
    from baselines.common.loop import run_learner
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv, PettingZooVecEnv

    module = importlib.import_module(f"baselines.{algo}")
    config_cls = {"happo": configs.HAPPOConfig, "mappo": configs.MAPPOConfig, "hatrpo": configs.HATRPOConfig,
                  "maddpg": configs.MADDPGConfig, "mqf": configs.MQFConfig, "maac": configs.MAACConfig}[algo]
    config = config_cls(**LEARNERS[algo])
    kwargs = dict(partition="4x2", max_cycles=15, faults=["dead(leg_1, start_episode=2)"])
    state = module.venv_state(config)
    trained = []
    for batched in (False, True):
        torch.manual_seed(0)
        if batched:
            venv = BatchedVecEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2, threads=2, **kwargs),
                                 state=state)
        else:
            venv = PettingZooVecEnv([lambda: pz_faultyrobots.make("faulty_ant-v0", **kwargs)] * 2, state=state)
        learner = module.make_learner(config, venv, seed=3)
        returns = run_learner(learner, venv, 70, seed=3)
        venv.close()
        trained.append((returns, learner))
    (returns_a, a), (returns_b, b) = trained
    assert returns_a == returns_b and len(returns_a) >= 8
    nets = [name for name, value in vars(a).items() if isinstance(value, torch.nn.Module)]
    assert nets
    for name in nets:
        assert_same_tree(getattr(a, name).state_dict(), getattr(b, name).state_dict(), name)
    assert_same_tree(a.get_state(), b.get_state())


def assert_same_tree(a, b, where="state"):
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for key in a:
            assert_same_tree(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_tree(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b, where
