"""A batched env of the package as one TorchRL env: ``BatchedTorchRLEnv(make_batched(...))``.

::

    import pz_faultyrobots
    from pz_faultyrobots.contrib.torchrl import BatchedTorchRLEnv

    env = BatchedTorchRLEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=16, partition="4x2"))
    rollout = env.rollout(100)          # batch_size [16]: every copy in one call of the batched env

TorchRL's ``PettingZooWrapper`` wraps one env; this wraps all copies of a batched env (the C
backend's NumPy arrays, or the MuJoCo Warp backend's tensors, which stay on their device) as one
``EnvBase`` of ``batch_size=[copies]``. Its specs follow ``PettingZooWrapper``'s multi-agent layout,
with the env's agent groups (``env.agent_groups``: 8x1's hips and ankles, 4x2's one group): per group
``(group, "observation")`` ``(copies, agents, obs)``, ``(group, "action")`` in the env's action box,
``(group, "reward")``, ``(group, "done")``, ``(group, "terminated")`` and ``(group, "truncated")``
``(copies, agents, 1)``; the env-level ``done``, ``terminated`` and ``truncated`` ``(copies, 1)``; and
the global ``state`` ``(copies, state)``. Agents of a group with different observation sizes are
not possible here (a group's agents share one space).

The batched env resets its copies itself within ``step``; TorchRL resets ended copies by a
``_reset`` mask. The step returns each ended copy's true last observation (``final_obs``) and
keeps its next episode's first observation for the ``_reset`` that TorchRL then asks for, so no
physics is run twice and what TorchRL sees is what a TorchRL env of single copies would give.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

__all__ = ["BatchedTorchRLEnv"]


class BatchedTorchRLEnv(EnvBase):
    """``batched`` (a ``make_batched`` env) as one TorchRL env (module docstring)."""

    def __init__(self, batched, device=None):
        on = getattr(batched, "device", None)  # the Warp backend's device, or the CPU
        device = torch.device(device if device is not None else (on if on is not None else "cpu"))
        n = batched.num_envs
        super().__init__(device=device, batch_size=torch.Size([n]))
        self.batched = batched
        agents = list(batched.possible_agents)
        self.group_map = {group: list(members) for group, members in batched.agent_groups.items()}
        self._index = {group: [agents.index(a) for a in members] for group, members in self.group_map.items()}
        self._obs_size, self._act_size = {}, {}
        observation, action, reward, done = {}, {}, {}, {}
        import gymnasium

        for group, members in self.group_map.items():
            k = len(members)
            act_space = batched.action_space(members[0])
            if not isinstance(act_space, gymnasium.spaces.Box):
                raise TypeError(f"BatchedTorchRLEnv takes continuous (Box) actions, as the faulty ant's; {group!r} "
                                f"acts in {act_space} (soccer twos: TorchRL's PettingZooWrapper, one env each)")
            # each agent's own observation size (the batched rows are padded to the widest agent's)
            sizes = {int(batched.obs_sizes[agents.index(a)]) for a in members}
            if len(sizes) != 1:
                raise ValueError(f"group {group!r} holds agents of different observation sizes {sorted(sizes)}")
            self._obs_size[group], self._act_size[group] = sizes.pop(), int(act_space.shape[0])
            observation[group] = Composite({"observation": Unbounded((n, k, self._obs_size[group]), device=device)},
                                           shape=(n, k))
            low = torch.as_tensor(np.broadcast_to(act_space.low, (n, k, act_space.shape[0])).copy())
            high = torch.as_tensor(np.broadcast_to(act_space.high, (n, k, act_space.shape[0])).copy())
            action[group] = Composite({"action": Bounded(low, high, (n, k, act_space.shape[0]), device=device)},
                                      shape=(n, k))
            reward[group] = Composite({"reward": Unbounded((n, k, 1), device=device)}, shape=(n, k))
            done[group] = Composite({key: Unbounded((n, k, 1), dtype=torch.bool, device=device)
                                     for key in ("done", "terminated", "truncated")}, shape=(n, k))
        state = Unbounded((n, int(batched.state_space.shape[0])), device=device)
        self.observation_spec = Composite({**observation, "state": state}, shape=(n,))
        self.action_spec = Composite(action, shape=(n,))
        self.reward_spec = Composite(reward, shape=(n,))
        self.done_spec = Composite({**done, **{key: Unbounded((n, 1), dtype=torch.bool, device=device)
                                               for key in ("done", "terminated", "truncated")}}, shape=(n,))
        self._next_first = None  # the observations of the episodes the last step started
        self._seed = None  # the seed of the next full reset (set_seed)

    def _tensor(self, value, dtype=torch.float32):
        return torch.as_tensor(np.asarray(value) if not isinstance(value, torch.Tensor) else value,
                               dtype=dtype).to(self.device)

    def _observations(self, observations, state) -> dict:
        out = {"state": self._tensor(state)}
        for group, index in self._index.items():
            obs = self._tensor(observations)[:, index, :self._obs_size[group]]
            out[group] = TensorDict({"observation": obs}, batch_size=obs.shape[:2], device=self.device)
        return out

    def _reset(self, tensordict=None, **kwargs):
        n = self.batched.num_envs
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or self._next_first is None:  # every copy: a real reset of the batched env
            observations, _ = self.batched.reset(seed=self._seed)  # copy c seeded with seed + c
            self._next_first, self._seed = None, None
            return TensorDict(self._observations(observations, self.batched.state()), batch_size=[n], device=self.device)
        # the ended copies were reset inside the last step: their first observations were kept
        observations, state = self._next_first
        return TensorDict(self._observations(observations, state), batch_size=[n], device=self.device)

    def _step(self, tensordict):
        n = self.batched.num_envs
        agents = len(self.batched.possible_agents)
        width = self.batched.act_size
        actions = torch.zeros(n, agents, width, device=self.device)
        for group, index in self._index.items():
            actions[:, index, :self._act_size[group]] = tensordict[group, "action"].to(actions.dtype)
        as_input = actions if getattr(self.batched, "device", None) is not None else actions.cpu().numpy()
        observations, rewards, terminations, truncations, infos = self.batched.step(as_input)
        final = self._tensor(infos["_final"], torch.bool)
        self._next_first = (observations, self.batched.state())
        seen, state = observations, self.batched.state()
        if bool(final.any()):  # the ended copies' true last observations and states
            seen = torch.where(final[:, None, None], self._tensor(infos["final_obs"]), self._tensor(observations))
            state = torch.where(final[:, None], self._tensor(infos["final_info"]["state"]), self._tensor(state))
        out = self._observations(seen, state)
        terminated, truncated = self._tensor(terminations, torch.bool), self._tensor(truncations, torch.bool)
        rewards = self._tensor(rewards)
        for group, index in self._index.items():
            out[group].update({"reward": rewards[:, index, None], "terminated": terminated[:, index, None],
                               "truncated": truncated[:, index, None],
                               "done": (terminated | truncated)[:, index, None]})
        any_terminated, any_truncated = terminated.any(dim=1, keepdim=True), truncated.any(dim=1, keepdim=True)
        out.update({"terminated": any_terminated, "truncated": any_truncated, "done": any_terminated | any_truncated})
        return TensorDict(out, batch_size=[n], device=self.device)

    def _set_seed(self, seed):
        """The next full reset seeds copy ``c`` with ``seed + c`` (the batched env's rule)."""
        self._seed = None if seed is None else int(seed)
        self._next_first = None
