"""PettingZoo ``ParallelEnv`` -> Stable-Baselines3 ``VecEnv``, one slot per (copy, agent).

SuperSuit's recipe (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``), written here
because SuperSuit is not installable everywhere: every agent of every env copy becomes one slot
of a single SB3 ``VecEnv``, so one SB3 model (a *shared* policy) acts for all of them::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    import pz_faultyrobots
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = VecMonitor(PettingZooVecEnv([lambda: pz_faultyrobots.make("faulty_ant-v0")] * 4))
    PPO("MlpPolicy", venv).learn(10_000)   # 4 copies x 4 agents = 16 slots

Slots are ordered copy-major: slot ``c * n_agents + i`` is agent ``agents[i]`` of copy ``c``.

* **Heterogeneous agents** (``8x1`` has hips and ankles with different observation sizes):
  observations are zero-padded to the largest size; Box actions are padded too (an agent uses
  the first entries of its slot's action). ``agent_indicator=True`` appends a one-hot of the
  agent to each observation so a shared policy can tell the agents apart.
* **Episode ends**: when an agent's episode ends, its slot reports ``done`` with
  ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` (SB3's convention for
  bootstrapping). A copy is reset automatically once all its agents are done; an agent that
  leaves before the others gets zero observations and rewards (``info["dead"] = True``) until
  its copy resets.
* **Other agents**: ``agents=[...]`` exposes only some agents as slots; every other agent then
  needs a policy in ``others={agent: callable(observation) -> action}`` (self-play opponents,
  scripted players, frozen teammates).
* **Processes**: ``processes=True`` runs each copy in its own worker process (the env factories
  are sent with cloudpickle), otherwise all copies step in this process.
* ``seed(s)`` seeds copy ``c`` with ``s + c * n_agents`` at the next reset.
* **Global state** (``state=True``, or ``"auto"``: when the env has a ``state_space``): every
  slot's info carries its copy's ``state()`` after the step (after the automatic reset when the
  copy has just ended) as ``info["state"]``, and the state it ended in as
  ``info["terminal_state"]``; ``reset_infos`` carry the first states. Centralized critics (MADDPG)
  read them; ``state_space`` is the env's.

Stable-Baselines3 (and so torch) is imported only by this module, not by ``pz_faultyrobots``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnv

__all__ = ["PettingZooVecEnv", "SlotLayout"]


class SlotLayout:
    """How one ParallelEnv's agents map to padded slot observations and actions."""

    def __init__(self, env, agents: Sequence[str] | None, agent_indicator: bool):
        possible = list(env.possible_agents)
        self.agents = list(possible if agents is None else agents)
        if not self.agents:
            raise ValueError("agents must name at least one agent")
        unknown = [a for a in self.agents if a not in possible]
        if unknown:
            raise ValueError(f"Unknown agents {unknown}; the env's agents: {possible}")
        obs_spaces = [env.observation_space(a) for a in self.agents]
        act_spaces = [env.action_space(a) for a in self.agents]
        for agent, space in zip(self.agents, obs_spaces):
            if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
                raise TypeError(f"{agent}'s observation space must be a 1-D Box, got {space}")
        self.obs_sizes = [s.shape[0] for s in obs_spaces]
        self.indicator = bool(agent_indicator)
        n = len(self.agents)
        self.obs_size = max(self.obs_sizes) + (n if self.indicator else 0)
        dtype = np.result_type(*[s.dtype for s in obs_spaces])
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (self.obs_size,), dtype=dtype)
        first = act_spaces[0]
        if isinstance(first, gymnasium.spaces.Box):
            for agent, space in zip(self.agents, act_spaces):
                if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
                    raise TypeError(f"{agent}'s action space must be a 1-D Box like {self.agents[0]}'s, got {space}")
            size = max(s.shape[0] for s in act_spaces)
            low, high = np.full(size, -1.0, dtype=np.float32), np.full(size, 1.0, dtype=np.float32)
            for space in act_spaces:  # the widest bounds of any agent at each position
                k = space.shape[0]
                low[:k] = np.minimum(low[:k], space.low)
                high[:k] = np.maximum(high[:k], space.high)
            self.action_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
            self.act_sizes = [s.shape[0] for s in act_spaces]
        else:
            for agent, space in zip(self.agents, act_spaces):
                if space != first:
                    raise TypeError(
                        f"Non-Box action spaces must be equal across slots; {agent} has {space}, "
                        f"{self.agents[0]} has {first}"
                    )
            self.action_space = first
            self.act_sizes = None
        # Observation buffer template: zeros, with the indicator preset.
        self.template = np.zeros((n, self.obs_size), dtype=dtype)
        if self.indicator:
            self.template[np.arange(n), max(self.obs_sizes) + np.arange(n)] = 1.0

    def observations(self, obs: Mapping[str, np.ndarray], alive: Sequence[bool]) -> np.ndarray:
        """(n_agents, obs_size) padded observations; dead agents' rows stay zero."""
        out = self.template.copy()
        for i, agent in enumerate(self.agents):
            if alive[i] and agent in obs:
                out[i, : self.obs_sizes[i]] = obs[agent]
            elif not alive[i] and self.indicator:
                out[i] = 0.0
        return out

    def action(self, i: int, action):
        """The action to send to agent ``i`` from its slot's (possibly padded) action."""
        if self.act_sizes is None:
            return action
        return np.asarray(action)[: self.act_sizes[i]]


class _CopyRunner:
    """Steps one ParallelEnv copy on behalf of its slots (in-process or inside a worker)."""

    def __init__(self, env, layout: SlotLayout, others: Mapping[str, Callable], state: bool = False):
        self.env = env
        self.layout = layout
        self.others = dict(others)
        self.state = bool(state)
        missing = [a for a in env.possible_agents if a not in layout.agents and a not in self.others]
        if missing:
            raise ValueError(f"agents {missing} are neither slots nor given a policy in `others`")
        self.alive = [True] * len(layout.agents)
        self.last_obs: dict = {}

    def reset(self, seed=None, options=None) -> tuple[np.ndarray, list[dict]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        self.last_obs = obs
        self.alive = [agent in obs for agent in self.layout.agents]
        slot_infos = [dict(infos.get(a, {})) for a in self.layout.agents]
        if self.state:
            state = np.asarray(self.env.state())
            for info in slot_infos:
                info["state"] = state
        return self.layout.observations(obs, self.alive), slot_infos

    def step(self, actions: np.ndarray):
        layout, env = self.layout, self.env
        live = set(env.agents)
        joint = {a: layout.action(i, actions[i]) for i, a in enumerate(layout.agents) if a in live}
        for agent, policy in self.others.items():
            if agent in live:
                joint[agent] = policy(self.last_obs[agent])
        obs, rewards, terminations, truncations, infos = env.step(joint)
        n = len(layout.agents)
        out_rewards = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        out_infos: list[dict[str, Any]] = []
        ended = []
        for i, agent in enumerate(layout.agents):
            info = dict(infos.get(agent, {}))
            if not self.alive[i]:
                info["dead"] = True
            elif agent in rewards:
                out_rewards[i] = rewards[agent]
                terminated, truncated = bool(terminations.get(agent)), bool(truncations.get(agent))
                if terminated or truncated:
                    dones[i] = True
                    info["TimeLimit.truncated"] = truncated and not terminated
                    ended.append(i)
            out_infos.append(info)
        padded = layout.observations(obs, self.alive)
        for i in ended:
            out_infos[i]["terminal_observation"] = padded[i].copy()
            self.alive[i] = False
        self.last_obs = obs
        if self.state:
            state = np.asarray(env.state())
            for info in out_infos:
                info["state"] = state
        if not env.agents:  # the whole copy is over: start its next episode in the same step
            padded, reset_infos = self.reset()
            for info, reset_info in zip(out_infos, reset_infos):
                info["reset_info"] = reset_info
                if self.state:
                    info["terminal_state"] = info["state"]
                    info["state"] = reset_info.pop("state")
        else:
            padded = layout.observations(obs, self.alive)
        return padded, out_rewards, dones, out_infos

    def call(self, kind: str, name: str, args=(), kwargs=None):
        target = self.env
        if kind == "get_attr":
            return getattr(target, name)
        if kind == "set_attr":
            setattr(target, name, args)
            return None
        return getattr(target, name)(*args, **(kwargs or {}))


def _worker(remote, parent_remote, payload: CloudpickleWrapper) -> None:
    parent_remote.close()
    env_fn, agents, indicator, others, state = payload.var
    env = env_fn()
    runner = _CopyRunner(env, SlotLayout(env, agents, indicator), others, state)
    try:
        while True:
            command, data = remote.recv()
            if command == "step":
                remote.send(runner.step(data))
            elif command == "reset":
                remote.send(runner.reset(*data))
            elif command == "call":
                remote.send(runner.call(*data))
            elif command == "render":
                remote.send(env.render())
            elif command == "close":
                env.close()
                remote.close()
                break
    except (KeyboardInterrupt, EOFError):
        env.close()


class PettingZooVecEnv(VecEnv):
    """SB3 ``VecEnv`` over (copy, agent) slots of ParallelEnv copies; see the module docstring.

    :param env_fns: one factory per env copy, each returning a new ``ParallelEnv``.
    :param agents: the agents that become slots (default: all ``possible_agents``).
    :param others: policies for the agents that are not slots, ``{agent: obs -> action}``.
    :param agent_indicator: append a one-hot agent id to every observation.
    :param processes: run each copy in a worker process.
    :param start_method: multiprocessing start method for the workers (default: forkserver
        where available, else spawn).
    :param state: put each copy's global ``state()`` in the slot infos (``True``), only when the
        env has a ``state_space`` (``"auto"``), or not (``False``, the default).
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], Any]],
        agents: Sequence[str] | None = None,
        others: Mapping[str, Callable] | None = None,
        agent_indicator: bool = False,
        processes: bool = False,
        start_method: str | None = None,
        state: bool | str = False,
    ):
        if callable(env_fns):
            raise TypeError("env_fns must be a list of env factories (one per copy), e.g. [make_env] * 4")
        env_fns = list(env_fns)
        if not env_fns:
            raise ValueError("env_fns must hold at least one env factory")
        others = dict(others or {})
        probe = env_fns[0]()
        self.layout = SlotLayout(probe, agents, agent_indicator)
        space = getattr(probe, "state_space", None)
        if state not in (True, False, "auto"):
            raise ValueError(f"state must be True, False or 'auto', got {state!r}")
        if state is True and not isinstance(space, gymnasium.spaces.Space):
            raise ValueError(f"state=True needs an env with state() and a state_space; {type(probe).__name__} has none")
        self.state = bool(state) and isinstance(space, gymnasium.spaces.Space)
        #: The env's global state space when slot infos carry states, else None.
        self.state_space = space if self.state else None
        self.n_copies = len(env_fns)
        self.n_agents = len(self.layout.agents)
        self.processes = bool(processes)
        if self.processes:
            probe.close()
            method = start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
            ctx = mp.get_context(method)
            self.remotes, work_remotes = zip(*[ctx.Pipe() for _ in env_fns])
            self.workers = []
            for work_remote, remote, fn in zip(work_remotes, self.remotes, env_fns):
                payload = CloudpickleWrapper((fn, self.layout.agents, agent_indicator, others, self.state))
                worker = ctx.Process(target=_worker, args=(work_remote, remote, payload), daemon=True)
                worker.start()
                self.workers.append(worker)
                work_remote.close()
            self.runners = None
        else:
            envs = [probe] + [fn() for fn in env_fns[1:]]
            if len({id(e) for e in envs}) != len(envs):
                raise ValueError("each env factory must return a new env instance (not the same object)")
            self.runners = [
                _CopyRunner(e, SlotLayout(e, self.layout.agents, agent_indicator), others, self.state) for e in envs
            ]
        super().__init__(self.n_copies * self.n_agents, self.layout.observation_space, self.layout.action_space)
        self._actions = None
        self.closed = False

    # -- slots <-> copies ------------------------------------------------------------------
    def _copies_of(self, indices) -> list[int]:
        return sorted({i // self.n_agents for i in self._get_indices(indices)})

    def _gather(self, results):
        obs = np.concatenate([r[0] for r in results])
        rewards = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        return obs, rewards, dones, infos

    # -- VecEnv API ------------------------------------------------------------------------
    def reset(self):
        results = []
        for c in range(self.n_copies):
            seed = self._seeds[c * self.n_agents]
            options = self._options[c * self.n_agents] or None
            if self.processes:
                self.remotes[c].send(("reset", (seed, options)))
            else:
                results.append(self.runners[c].reset(seed, options))
        if self.processes:
            results = [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for _, infos in results for info in infos]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([obs for obs, _ in results])

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"expected actions for {self.num_envs} slots, got {len(actions)}")
        self._actions = actions
        if self.processes:
            for c, remote in enumerate(self.remotes):
                remote.send(("step", actions[c * self.n_agents:(c + 1) * self.n_agents]))

    def step_wait(self):
        if self.processes:
            results = [remote.recv() for remote in self.remotes]
        else:
            n = self.n_agents
            results = [runner.step(self._actions[c * n:(c + 1) * n]) for c, runner in enumerate(self.runners)]
        return self._gather(results)

    def close(self) -> None:
        if self.closed:
            return
        if self.processes:
            for remote in self.remotes:
                remote.send(("close", None))
            for worker in self.workers:
                worker.join(timeout=10)
        else:
            for runner in self.runners:
                runner.env.close()
        self.closed = True

    def _call(self, kind: str, name: str, args=(), kwargs=None, indices=None) -> list:
        copies = self._copies_of(indices)
        if self.processes:
            for c in copies:
                self.remotes[c].send(("call", (kind, name, args, kwargs)))
            by_copy = {c: self.remotes[c].recv() for c in copies}
        else:
            by_copy = {c: self.runners[c].call(kind, name, args, kwargs) for c in copies}
        return [by_copy[i // self.n_agents] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list:
        """An attribute of the env copy behind each slot (``env.unwrapped`` attributes work)."""
        return self._call("get_attr", attr_name, indices=indices)

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        """Set an attribute on the env copies behind the slots."""
        self._call("set_attr", attr_name, value, indices=indices)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        """Call a method of the env copy behind each slot (e.g. ``set_faults``)."""
        return self._call("method", method_name, method_args, method_kwargs, indices=indices)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """Slots are not Gymnasium envs, so none is wrapped by a Gymnasium wrapper."""
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per copy (``render_mode="rgb_array"`` envs)."""
        if self.processes:
            for remote in self.remotes:
                remote.send(("render", None))
            return [remote.recv() for remote in self.remotes]
        return [runner.env.render() for runner in self.runners]
