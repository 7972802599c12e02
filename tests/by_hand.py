"""Pieces the by-hand tests of the learners share: the optimiser's inputs recorded, and a batched
network member written out in plain torch (the reference the learner's own network is checked
against)."""

import torch


def record_steps(optimiser, params):
    """Wrap ``optimiser.step``: each call records the gradients of ``params`` it is handed."""
    records, real = [], optimiser.step

    def step(*args, **kwargs):
        records.append([None if p.grad is None else p.grad.detach().clone() for p in params])
        return real(*args, **kwargs)

    optimiser.step = step
    return records


def member_forward(params: dict, x: torch.Tensor) -> torch.Tensor:
    """An :class:`~baselines.common.nets.AgentMLP` member written out: input LayerNorm, then
    Linear -> ReLU -> LayerNorm per hidden layer, then the output Linear."""
    ln = torch.nn.functional.layer_norm
    h = ln(x, x.shape[-1:], params["input.weight"], params["input.bias"])
    hidden = len([k for k in params if k.startswith("norms.") and k.endswith(".weight")])
    for k in range(hidden + 1):
        h = h @ params[f"linears.{k}.weight"].T + params[f"linears.{k}.bias"]
        if k < hidden:
            h = ln(torch.relu(h), h.shape[-1:], params[f"norms.{k}.weight"], params[f"norms.{k}.bias"])
    return h
