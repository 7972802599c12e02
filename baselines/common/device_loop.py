"""The on-policy loop on one device: a learner and a batched env of the same device (the faulty
ant on MuJoCo Warp, ``make_batched(..., backend="warp", device=...)``), every step's tensors kept
there.

Per step, for all copies at once: the learner's actions (:meth:`OnPolicyLearner.act_tensor`, one
forward for every agent), the env's step, the transition into the learner's rollout (kept on the
device: :meth:`OnPolicyLearner.keep_rollout_on`), and an update when the rollout is full — GAE,
the actors' and the critic's updates on the device. The rules are :func:`baselines.common.loop.run_learner`'s:
a copy that ended is bootstrapped from its true last state (``final_info["state"]``: the
centralised critic's input) unless an agent's episode ended by termination; an episode's return is
the mean over agents of their summed rewards. Nothing returns to the host in a step but the
rollout's fill count (a Python int); the episodes' returns are gathered on the device and read
once at the end.
"""

from __future__ import annotations

import math

import torch


def spec_of(envs):
    """The :class:`~baselines.common.learner.LearnerSpec` of a batched env's agents (padded
    observation rows, the widest action row, the global state)."""
    from baselines.common.learner import LearnerSpec

    space = envs.action_space(envs.possible_agents[0])
    return LearnerSpec(len(envs.possible_agents), int(envs.obs_size), int(envs.act_size),
                       state_dim=int(envs.state_space.shape[0]), action_low=tuple(map(float, space.low)),
                       action_high=tuple(map(float, space.high)))


def run_on_device(learner, envs, total_steps: int, seed: int | None = 0, noise: float = 1.0,
                  on_rollout=None, on_step=None) -> dict:
    """Collect and learn for ``total_steps`` steps of every copy of ``envs``; return the episode
    returns (in the order the episodes ended), the number of updates and of env steps.

    ``on_rollout(steps, returns, lengths, faulty, losses)``, if given, is called after every
    update and at the end, with the loop steps since the last call and, for the episodes that
    ended in them, NumPy arrays ``(steps, copies)`` of their returns (NaN where none ended), their
    lengths and whether a fault acted at their last step — the one read back to the host per
    rollout — and the update's losses (``None`` at the end). ``on_step()``, if given, is called
    after every step (host work only: the run driver's step counters and trainer faults)."""
    if not hasattr(learner, "act_tensor"):
        raise TypeError(f"{type(learner).__name__} has no device loop: the on-policy learners (mappo, happo, "
                        "hatrpo) train on a device env")
    if learner.state_dim <= 0:
        raise ValueError("the learner's critic reads the global state: build it with the env's state size")
    device = envs.device
    if torch.device(learner.device) != torch.device(device):
        raise ValueError(f"the learner is on {learner.device} and the env on {device}: one device for both")
    learner.keep_rollout_on(device)
    obs, _ = envs.reset(seed=seed)
    state = envs.state()
    n = envs.num_envs
    running = torch.zeros(n, device=device)
    length = torch.zeros(n, dtype=torch.long, device=device)
    nan = torch.full((), math.nan, device=device)
    zero = torch.zeros((), device=device)
    chunk = {"returns": [], "lengths": [], "faulty": []}  # per step: of the copies that ended
    all_returns = []
    updates = 0

    def flush(losses):
        if not chunk["returns"]:
            return
        returns = torch.stack(chunk["returns"]).cpu().numpy()
        all_returns.append(returns)
        if on_rollout is not None:
            on_rollout(len(returns), returns, torch.stack(chunk["lengths"]).cpu().numpy(),
                       torch.stack(chunk["faulty"]).cpu().numpy(), losses)
        for values in chunk.values():
            values.clear()

    for _ in range(total_steps):
        actions = learner.act_tensor(obs, noise)
        next_obs, rewards, terminations, _, infos = envs.step(learner.env_actions_tensor(actions))
        done = infos["_final"]
        terminated = (terminations.any(dim=1) & done).float()
        next_state = torch.where(done[:, None], infos["final_info"]["state"], envs.state())
        # the on-policy rollout keeps no next observation (the critic bootstraps from next_state)
        learner.observe(obs, actions, rewards, None, terminated, state, next_state, ended=done.float())
        running = running + rewards.mean(dim=1)
        length = length + 1
        chunk["returns"].append(torch.where(done, running, nan))
        chunk["lengths"].append(torch.where(done, length, torch.zeros_like(length)))
        chunk["faulty"].append(done & (infos["final_info"]["fault_mask"] != 0).flatten(1).any(dim=1))
        running = torch.where(done, zero, running)
        length = torch.where(done, torch.zeros_like(length), length)
        obs, state = next_obs, envs.state()
        if on_step is not None:
            on_step()
        for _ in range(learner.updates_due(0, n)):
            losses = learner.update()
            updates += 1
            flush(losses)
    flush(None)
    import numpy as np

    flat = np.concatenate(all_returns).reshape(-1) if all_returns else np.zeros(0)
    return {"returns": flat[~np.isnan(flat)].tolist(), "updates": updates, "env_steps": total_steps * n}
