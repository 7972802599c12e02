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
  is either an *opponent* or has a policy in ``others={agent: callable(observation) -> action}``
  (scripted players, frozen teammates; called once per agent and copy with the env's raw
  observation). ``others`` may also be a factory ``others(env) -> {agent: policy}``, called once
  for each copy with that copy's env (in its worker with ``processes=True``): for players that
  read their own copy, such as soccer's scripted heuristics.
* **Opponents** (self-play): ``opponents=[...]`` with ``opponent_policy=callable(observations)
  -> actions`` are agents driven by one batched policy, typically a snapshot of the slots' own
  policy. Their observations are formatted exactly like slot observations (same padding and
  ``obs_size``; with ``agent_indicator`` the opponent at position ``i`` of ``opponents`` gets the
  one-hot of slot position ``i``: with ``agents=[blue_striker, blue_goalie]`` and
  ``opponents=[purple_striker, purple_goalie]``, ``purple_striker`` sees ``blue_striker``'s
  indicator, so a policy trained on the slots can play the other side).
  ``opponent_policy`` is called once per step with all of them, an array
  ``(n_copies * n_opponents, obs_size)`` ordered copy-major like the slots, and returns one
  slot-shaped action per row (Box actions are cut to each opponent's size as for slots). The
  current rows are ``venv.opponent_observations``. An opponent that has left its episode early
  gets a zero row and its action is ignored. Works in-process and with ``processes=True`` (the
  workers send the opponents' rows with every result; the policy runs in this process).
  With ``scripted_opponents=factory(env) -> {opponent: player}`` (built once per copy, with that
  copy's env, like an ``others`` factory), a step on which ``opponent_policy`` returns ``None``
  lets every copy's opponents act with their own players instead (players that read their copy's
  env, such as soccer's scripted team: a self-play pool that draws it as the opponent).
* **Processes**: ``processes=True`` runs each copy in its own worker process (the env factories
  and ``others`` are sent with cloudpickle), otherwise all copies step in this process.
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

__all__ = ["BatchedVecEnv", "PettingZooVecEnv", "SlotInfos", "SlotLayout", "WorkerError"]


class SlotLayout:
    """How one ParallelEnv's agents map to padded slot observations and actions.

    ``opponents`` are laid out like slots (same padding and ``obs_size``; with the indicator,
    opponent ``j`` gets slot ``j``'s one-hot) in rows of their own.
    """

    def __init__(self, env, agents: Sequence[str] | None, agent_indicator: bool, opponents: Sequence[str] = ()):
        possible = list(env.possible_agents)
        self.agents = list(possible if agents is None else agents)
        self.opponents = list(opponents)
        if not self.agents:
            raise ValueError("agents must name at least one agent")
        unknown = [a for a in self.agents + self.opponents if a not in possible]
        if unknown:
            raise ValueError(f"Unknown agents {unknown}; the env's agents: {possible}")
        repeated = [a for i, a in enumerate(self.opponents) if a in self.agents or a in self.opponents[:i]]
        if repeated:
            raise ValueError(f"agents and opponents must name each agent once; repeated: {repeated}")
        obs_spaces = [env.observation_space(a) for a in self.agents]
        act_spaces = [env.action_space(a) for a in self.agents]
        for agent in self.agents + self.opponents:
            space = env.observation_space(agent)
            if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
                raise TypeError(f"{agent}'s observation space must be a 1-D Box, got {space}")
        self.obs_sizes = [s.shape[0] for s in obs_spaces]
        self.indicator = bool(agent_indicator)
        n = len(self.agents)
        width = max(self.obs_sizes)
        self.obs_size = width + (n if self.indicator else 0)
        dtype = np.result_type(*[s.dtype for s in obs_spaces])
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (self.obs_size,), dtype=dtype)
        first = act_spaces[0]
        if isinstance(first, gymnasium.spaces.Box):
            for agent, space in zip(self.agents, act_spaces):
                if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
                    raise TypeError(f"{agent}'s action space must be a 1-D Box like {self.agents[0]}'s, got {space}")
            size = max(s.shape[0] for s in act_spaces)
            low, high = np.full(size, np.inf, dtype=np.float32), np.full(size, -np.inf, dtype=np.float32)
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
            self.template[np.arange(n), width + np.arange(n)] = 1.0
        self._check_opponents(env, width)
        self.opponent_obs_sizes = [env.observation_space(a).shape[0] for a in self.opponents]
        self.opponent_act_sizes = (
            None if self.act_sizes is None else [env.action_space(a).shape[0] for a in self.opponents]
        )
        # Opponent j's row looks like slot j's: the same template row.
        self.opponent_template = self.template[: len(self.opponents)].copy()

    def _check_opponents(self, env, width: int) -> None:
        if self.indicator and len(self.opponents) > len(self.agents):
            raise ValueError(
                f"with agent_indicator, each opponent takes a slot's one-hot: {len(self.opponents)} opponents "
                f"need at least as many slots, got {len(self.agents)}"
            )
        slot_space = self.action_space
        for agent in self.opponents:
            obs_space, act_space = env.observation_space(agent), env.action_space(agent)
            if obs_space.shape[0] > width:
                raise ValueError(f"opponent {agent}'s observation ({obs_space.shape[0]}) is wider than the slots' "
                                 f"({width})")
            if self.act_sizes is None:
                fits = act_space == slot_space
            else:
                fits = isinstance(act_space, gymnasium.spaces.Box) and len(act_space.shape) == 1 \
                    and act_space.shape[0] <= slot_space.shape[0]
            if not fits:
                raise TypeError(f"opponent {agent}'s action space {act_space} does not fit the slots' {slot_space}")

    @staticmethod
    def _rows(template, agents, sizes, obs: Mapping[str, np.ndarray], alive: Sequence[bool]) -> np.ndarray:
        out = template.copy()
        for i, agent in enumerate(agents):
            if alive[i] and agent in obs:
                out[i, : sizes[i]] = obs[agent]
            else:  # gone: the indicator goes too
                out[i] = 0.0
        return out

    def observations(self, obs: Mapping[str, np.ndarray], alive: Sequence[bool]) -> np.ndarray:
        """(n_agents, obs_size) padded observations; dead agents' rows stay zero."""
        return self._rows(self.template, self.agents, self.obs_sizes, obs, alive)

    def opponent_observations(self, obs: Mapping[str, np.ndarray], alive: Sequence[bool]) -> np.ndarray:
        """(n_opponents, obs_size) observations formatted like slots'; gone opponents' rows are zero."""
        return self._rows(self.opponent_template, self.opponents, self.opponent_obs_sizes, obs, alive)

    def action(self, i: int, action):
        """The action to send to agent ``i`` from its slot's (possibly padded) action."""
        if self.act_sizes is None:
            return action
        return np.asarray(action)[: self.act_sizes[i]]

    def opponent_action(self, j: int, action):
        """The action to send to opponent ``j`` from its slot-shaped action."""
        if self.opponent_act_sizes is None:
            return action
        return np.asarray(action)[: self.opponent_act_sizes[j]]


class _CopyRunner:
    """Steps one ParallelEnv copy on behalf of its slots (in-process or inside a worker).

    ``reset`` and ``step`` return the slots' results and the opponents' formatted observations.
    """

    def __init__(self, env, layout: SlotLayout, others, state: bool = False, scripted=None):
        self.env = env
        self.layout = layout
        self.others = dict(others(env) if callable(others) else others)
        #: the opponents' own players, for steps without opponent actions (``scripted_opponents``)
        self.scripted = dict(scripted(env)) if scripted is not None else {}
        if scripted is not None and sorted(self.scripted) != sorted(layout.opponents):
            raise ValueError(f"scripted_opponents must give a player for each opponent {layout.opponents}, "
                             f"got {sorted(self.scripted)}")
        self.state = bool(state)
        driven = [a for a in self.others if a in layout.agents or a in layout.opponents]
        if driven:
            raise ValueError(f"agents {driven} are slots or opponents and cannot also have a policy in `others`")
        driven_here = set(layout.agents) | set(layout.opponents) | set(self.others)
        missing = [a for a in env.possible_agents if a not in driven_here]
        if missing:
            raise ValueError(f"agents {missing} are neither slots nor given a policy in `others` or as `opponents`")
        self.alive = [True] * len(layout.agents)
        self.opponent_alive = [True] * len(layout.opponents)
        self.last_obs: dict = {}

    def reset(self, seed=None, options=None) -> tuple[np.ndarray, list[dict], np.ndarray]:
        obs, infos = self.env.reset(seed=seed, options=options)
        self.last_obs = obs
        self.alive = [agent in obs for agent in self.layout.agents]
        self.opponent_alive = [agent in obs for agent in self.layout.opponents]
        slot_infos = [dict(infos.get(a, {})) for a in self.layout.agents]
        if self.state:
            state = np.asarray(self.env.state())
            for info in slot_infos:
                info["state"] = state
        return (
            self.layout.observations(obs, self.alive),
            slot_infos,
            self.layout.opponent_observations(obs, self.opponent_alive),
        )

    def step(self, actions: np.ndarray, opponent_actions: np.ndarray | None = None):
        layout, env = self.layout, self.env
        live = set(env.agents)
        joint = {a: layout.action(i, actions[i]) for i, a in enumerate(layout.agents) if a in live}
        if opponent_actions is None:  # the copy's own (scripted) opponents act
            for agent, player in self.scripted.items():
                if agent in live:
                    joint[agent] = player(self.last_obs[agent])
        else:
            for j, agent in enumerate(layout.opponents):
                if agent in live:
                    joint[agent] = layout.opponent_action(j, opponent_actions[j])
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
        for j, agent in enumerate(layout.opponents):
            if terminations.get(agent) or truncations.get(agent):
                self.opponent_alive[j] = False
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
            padded, reset_infos, opponent_obs = self.reset()
            for info, reset_info in zip(out_infos, reset_infos):
                info["reset_info"] = reset_info
                if self.state:
                    info["terminal_state"] = info["state"]
                    info["state"] = reset_info.pop("state")
        else:
            if ended:
                padded = layout.observations(obs, self.alive)
            opponent_obs = layout.opponent_observations(obs, self.opponent_alive)
        return padded, out_rewards, dones, out_infos, opponent_obs

    def call(self, kind: str, name: str, args=(), kwargs=None):
        target = self.env
        if kind == "get_attr":
            return getattr(target, name)
        if kind == "set_attr":
            setattr(target, name, args)
            return None
        return getattr(target, name)(*args, **(kwargs or {}))


def _worker(remote, parent_remote, payload: CloudpickleWrapper) -> None:
    """A worker process: builds its copy, says so, then answers commands until ``close``.

    Every answer is ``("ok", result)`` or ``("error", (exception type, message, traceback))``:
    an exception inside the worker reaches the parent with its text, and the worker goes on
    serving (the envs' changes are all-or-nothing, so the copy is as it was before the call).
    """
    import traceback

    parent_remote.close()

    def failure(error: BaseException):
        return "error", (type(error).__name__, str(error), traceback.format_exc())

    env = None
    try:
        env_fn, agents, opponents, indicator, others, state, scripted = payload.var
        env = env_fn()
        runner = _CopyRunner(env, SlotLayout(env, agents, indicator, opponents), others, state, scripted)
        remote.send(("ok", None))
    except Exception as error:  # noqa: BLE001 - reported to the parent, which raises it
        remote.send(failure(error))
        remote.close()
        return
    try:
        while True:
            command, data = remote.recv()
            if command == "close":
                env.close()
                remote.send(("ok", None))
                remote.close()
                break
            try:
                if command == "step":
                    answer = ("ok", runner.step(*data))
                elif command == "reset":
                    answer = ("ok", runner.reset(*data))
                elif command == "call":
                    answer = ("ok", runner.call(*data))
                elif command == "render":
                    answer = ("ok", env.render())
                else:
                    raise ValueError(f"unknown worker command {command!r}")
            except Exception as error:  # noqa: BLE001 - reported to the parent, which raises it
                answer = failure(error)
            remote.send(answer)
    except (KeyboardInterrupt, EOFError, BrokenPipeError, ConnectionResetError):
        env.close()


class WorkerError(RuntimeError):
    """A worker process of :class:`PettingZooVecEnv` died, hung or cannot be reached."""


#: Seconds a worker may take to answer before :class:`PettingZooVecEnv` gives up on it.
DEFAULT_TIMEOUT = 120.0
#: Seconds a new worker at least gets to start (imports) and build its copy.
STARTUP_TIMEOUT = 60.0


class PettingZooVecEnv(VecEnv):
    """SB3 ``VecEnv`` over (copy, agent) slots of ParallelEnv copies; see the module docstring.

    :param env_fns: one factory per env copy, each returning a new ``ParallelEnv``.
    :param agents: the agents that become slots (default: all ``possible_agents``).
    :param others: per-agent policies for agents that are neither slots nor opponents,
        ``{agent: raw env observation -> action}``, called once per agent and copy; or a factory
        ``env -> {agent: policy}`` called once per copy with its env.
    :param opponents: agents driven by ``opponent_policy`` (e.g. self-play's other team). Their
        observations are formatted like slot observations; with ``agent_indicator`` opponent
        ``i`` gets slot ``i``'s one-hot.
    :param opponent_policy: ``(n_copies * n_opponents, obs_size)`` observations (copy-major)
        -> as many slot-shaped actions; called once per step. May be replaced between steps
        (the attribute of the same name). It may return ``None`` where ``scripted_opponents``
        is given: the copies' own opponent players act on that step.
    :param scripted_opponents: a factory ``env -> {opponent: player(observation) -> action}``
        called once per copy with its env (in its worker with ``processes=True``), whose players
        act for the opponents on steps where ``opponent_policy`` returns ``None`` (actions in the
        env's own form; e.g. :func:`pz_faultyrobots.soccer.scripted.scripted_team`).
    :param agent_indicator: append a one-hot agent id to every observation.
    :param processes: run each copy in a worker process. A script that uses them must start
        its work under ``if __name__ == "__main__":``: the workers' start methods (forkserver,
        spawn) import the main module again in every worker.
    :param start_method: multiprocessing start method for the workers: ``"forkserver"`` (the
        default where available) or ``"spawn"``. ``"fork"`` is refused: a process that holds
        torch's or OpenMP's threads can deadlock in a forked child.
    :param timeout: seconds to wait for a worker's answer (a step, a call; its start gets at
        least :data:`STARTUP_TIMEOUT`) before raising :class:`WorkerError` (``None``: wait forever). A worker that dies raises
        :class:`WorkerError` naming its copy, pid and exit code; an exception inside a worker is
        raised here with its type (for built-in types) and text. After a worker failed, the
        VecEnv can only be closed.
    :param state: put each copy's global ``state()`` in the slot infos (``True``), only when the
        env has a ``state_space`` (``"auto"``), or not (``False``, the default).
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], Any]],
        agents: Sequence[str] | None = None,
        others: Mapping[str, Callable] | Callable[[Any], Mapping[str, Callable]] | None = None,
        opponents: Sequence[str] | None = None,
        opponent_policy: Callable[[np.ndarray], np.ndarray] | None = None,
        scripted_opponents: Callable[[Any], Mapping[str, Callable]] | None = None,
        agent_indicator: bool = False,
        processes: bool = False,
        start_method: str | None = None,
        state: bool | str = False,
        timeout: float | None = DEFAULT_TIMEOUT,
    ):
        if callable(env_fns):
            raise TypeError("env_fns must be a list of env factories (one per copy), e.g. [make_env] * 4")
        env_fns = list(env_fns)
        if not env_fns:
            raise ValueError("env_fns must hold at least one env factory")
        others = others if callable(others) else dict(others or {})
        opponents = list(opponents or ())
        if bool(opponents) != (opponent_policy is not None):
            raise ValueError("opponents and opponent_policy go together: give both or neither")
        if scripted_opponents is not None:
            if not callable(scripted_opponents):
                raise TypeError("scripted_opponents must be a factory env -> {opponent: player}, "
                                f"not {type(scripted_opponents).__name__}")
            if not opponents:
                raise ValueError("scripted_opponents act for opponents: give opponents and opponent_policy too")
        self.scripted_opponents = scripted_opponents
        probe = env_fns[0]()
        self.layout = SlotLayout(probe, agents, agent_indicator, opponents)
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
        self.n_opponents = len(opponents)
        #: Acts for all opponents of all copies at once; see the class docstring.
        self.opponent_policy = opponent_policy
        #: The opponents' current observations, ``(n_copies * n_opponents, obs_size)``, copy-major.
        self.opponent_observations = np.zeros((self.n_copies * self.n_opponents, self.layout.obs_size),
                                              dtype=self.layout.observation_space.dtype)
        self.processes = bool(processes)
        if timeout is not None and (isinstance(timeout, bool) or not isinstance(timeout, (int, float))
                                    or not timeout > 0):
            raise ValueError(f"timeout must be a number of seconds > 0 or None, got {timeout!r}")
        self.timeout = timeout
        self.closed = False
        self._broken = ""  # why the workers can no longer be used
        self.remotes, self.workers, self.runners = (), [], None
        if self.processes:
            probe.close()
            methods = [m for m in ("forkserver", "spawn") if m in mp.get_all_start_methods()]
            method = start_method or methods[0]
            if method not in methods:
                raise ValueError(f"start_method {method!r} is not supported; valid: {', '.join(methods)} ('fork' can "
                                 "deadlock a child of a process that runs torch or OpenMP threads)")
            ctx = mp.get_context(method)
            pipes = [ctx.Pipe() for _ in env_fns]
            self.remotes = tuple(remote for remote, _ in pipes)
            try:
                for (remote, work_remote), fn in zip(pipes, env_fns):
                    payload = CloudpickleWrapper((fn, self.layout.agents, opponents, agent_indicator, others,
                                                  self.state, scripted_opponents))
                    worker = ctx.Process(target=_worker, args=(work_remote, remote, payload), daemon=True)
                    worker.start()
                    self.workers.append(worker)
                    work_remote.close()
                for c in range(len(self.workers)):  # each worker says it built its copy, or why not
                    self._recv(c, None if timeout is None else max(timeout, STARTUP_TIMEOUT))
            except BaseException:
                self.close()
                raise
            self.runners = None
        else:
            envs = [probe] + [fn() for fn in env_fns[1:]]
            if len({id(e) for e in envs}) != len(envs):
                raise ValueError("each env factory must return a new env instance (not the same object)")
            self.runners = [
                _CopyRunner(e, SlotLayout(e, self.layout.agents, agent_indicator, opponents), others, self.state,
                            scripted_opponents)
                for e in envs
            ]
        super().__init__(self.n_copies * self.n_agents, self.layout.observation_space, self.layout.action_space)
        self._actions = None
        self._opponent_actions = None

    # -- workers ---------------------------------------------------------------------------
    def _usable(self) -> None:
        if self.closed:
            raise RuntimeError("this PettingZooVecEnv is closed; make a new one")
        if self._broken:
            raise WorkerError(f"this PettingZooVecEnv is unusable: {self._broken}; close() it and make a new one")

    def _describe(self, c: int) -> str:
        worker = self.workers[c]
        return f"the env worker of copy {c} (pid {worker.pid})"

    def _died(self, c: int) -> WorkerError:
        worker = self.workers[c]
        worker.join(timeout=1.0)
        code = worker.exitcode
        if code is None:
            how = "closed its connection"
        elif code < 0:
            import signal

            try:
                how = f"was killed by signal {signal.Signals(-code).name} (exit code {code})"
            except ValueError:
                how = f"died with exit code {code}"
        else:
            how = f"exited with exit code {code}"
        self._broken = f"{self._describe(c)} {how}"
        return WorkerError(self._broken)

    def _send(self, c: int, message) -> None:
        try:
            self.remotes[c].send(message)
        except (BrokenPipeError, ConnectionResetError, EOFError, OSError):
            raise self._died(c) from None

    def _recv(self, c: int, timeout: float | None | str = "default"):
        """Worker ``c``'s answer: its result, or the error it reports, died of, or timed out in."""
        remote = self.remotes[c]
        timeout = self.timeout if timeout == "default" else timeout
        try:
            if not remote.poll(timeout):
                self._broken = f"{self._describe(c)} sent no answer in {timeout:g} s (stopped or hung)"
                raise WorkerError(self._broken + "; a longer PettingZooVecEnv(timeout=...) waits longer")
            status, payload = remote.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
            raise self._died(c) from None
        if status == "ok":
            return payload
        import builtins

        name, message, trace = payload
        kind = getattr(builtins, name, None)
        text = f"in {self._describe(c)}: {message}"
        if isinstance(kind, type) and issubclass(kind, Exception) and kind.__module__ == "builtins":
            try:
                error = kind(text)
            except Exception:  # noqa: BLE001 - an exception type with another signature
                error = WorkerError(f"{name} {text}")
        else:
            error = WorkerError(f"{name} {text}")
        error.worker_traceback = trace
        raise error

    def _gather_from_workers(self, copies=None) -> list:
        """The answers of the workers of ``copies`` (default: all), in that order. Every answer
        is read before the first worker error is raised, so no stale one is left in a pipe."""
        results, first_error = [], None
        for c in range(self.n_copies) if copies is None else copies:
            try:
                results.append(self._recv(c))
            except WorkerError:
                raise
            except Exception as error:  # noqa: BLE001 - the first worker error is raised below
                first_error = first_error or error
        if first_error is not None:
            raise first_error
        return results

    # -- slots <-> copies ------------------------------------------------------------------
    def _copies_of(self, indices) -> list[int]:
        return sorted({i // self.n_agents for i in self._get_indices(indices)})

    def _gather(self, results):
        obs = np.concatenate([r[0] for r in results])
        rewards = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        self.opponent_observations = np.concatenate([r[4] for r in results])
        return obs, rewards, dones, infos

    # -- VecEnv API ------------------------------------------------------------------------
    def reset(self):
        self._usable()
        results = []
        for c in range(self.n_copies):
            seed = self._seeds[c * self.n_agents]
            options = self._options[c * self.n_agents] or None
            if self.processes:
                self._send(c, ("reset", (seed, options)))
            else:
                results.append(self.runners[c].reset(seed, options))
        if self.processes:
            results = self._gather_from_workers()
        self.reset_infos = [info for _, infos, _ in results for info in infos]
        self.opponent_observations = np.concatenate([opponent_obs for _, _, opponent_obs in results])
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([obs for obs, _, _ in results])

    def step_async(self, actions: np.ndarray) -> None:
        self._usable()
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"expected actions for {self.num_envs} slots, got {len(actions)}")
        self._actions = actions
        self._opponent_actions = self._act_for_opponents()
        if self.processes:
            n = self.n_agents
            for c in range(self.n_copies):
                self._send(c, ("step", (actions[c * n:(c + 1) * n], self._opponent_rows(c))))

    def _opponent_rows(self, c: int) -> np.ndarray | None:
        """Copy ``c``'s opponents' actions (``None``: its scripted opponents act)."""
        m, actions = self.n_opponents, self._opponent_actions
        return None if actions is None else actions[c * m:(c + 1) * m]

    def _act_for_opponents(self) -> np.ndarray | None:
        """All opponents' actions from one call of ``opponent_policy`` (empty without opponents;
        ``None`` when it hands this step to the scripted opponents)."""
        if not self.n_opponents:
            return np.empty((0,))
        actions = self.opponent_policy(self.opponent_observations)
        if actions is None:
            if self.scripted_opponents is None:
                raise ValueError("opponent_policy returned None, which needs scripted_opponents to act instead")
            return None
        actions = np.asarray(actions)
        if len(actions) != len(self.opponent_observations):
            expected = len(self.opponent_observations)
            raise ValueError(f"opponent_policy returned {len(actions)} actions for {expected} opponents")
        return actions

    def step_wait(self):
        self._usable()
        if self.processes:
            results = self._gather_from_workers()
        else:
            n, actions = self.n_agents, self._actions
            results = [runner.step(actions[c * n:(c + 1) * n], self._opponent_rows(c))
                       for c, runner in enumerate(self.runners)]
        return self._gather(results)

    def close(self) -> None:
        """Close every copy; with workers, reap every one of them, alive, dead or hung.
        Idempotent, and it does not raise for a worker that is already gone."""
        if self.closed:
            return
        self.closed = True
        if self.processes or self.workers:
            for c, remote in enumerate(self.remotes):
                try:
                    if c < len(self.workers) and self.workers[c].is_alive():
                        remote.send(("close", None))
                except (BrokenPipeError, ConnectionResetError, EOFError, OSError):
                    pass
            grace = 5.0 if self.timeout is None else min(5.0, self.timeout)
            for worker in self.workers:
                worker.join(timeout=grace)
                if worker.is_alive():  # hung or stopped: terminate, then kill
                    worker.terminate()
                    worker.join(timeout=1.0)
                    if worker.is_alive():
                        worker.kill()
                        worker.join(timeout=1.0)
            for remote in self.remotes:
                remote.close()
        elif self.runners is not None:
            for runner in self.runners:
                runner.env.close()

    def _call(self, kind: str, name: str, args=(), kwargs=None, indices=None) -> list:
        self._usable()
        copies = self._copies_of(indices)
        if self.processes:
            for c in copies:
                self._send(c, ("call", (kind, name, args, kwargs)))
            by_copy = dict(zip(copies, self._gather_from_workers(copies)))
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
        self._usable()
        if self.processes:
            for c in range(self.n_copies):
                self._send(c, ("render", None))
            return self._gather_from_workers()
        return [runner.env.render() for runner in self.runners]


class SlotInfos(Sequence):
    """The slot infos of one :class:`BatchedVecEnv` step: a sequence of one dict per slot, each
    the dict :class:`PettingZooVecEnv` gives, built when it is first read (most steps nobody
    reads most of them); and the step's arrays, for readers that take them whole:

    * ``ended``: the copies whose episode ended in this step (they have already reset);
    * ``states``: ``(copies, state)`` the copies' states after the step (after a reset);
      ``terminal_state(c)`` the state copy ``c`` ended in;
    * ``values(key)``: ``(copies, slots of a copy)`` info values of ``key`` as the slot dicts hold
      them (the last step's for the ended copies), or ``None`` where the env has no such key.
    """

    def __init__(self, venv, infos: dict, terminations, truncations, states):
        self.venv, self.infos = venv, infos
        self.terminations, self.truncations = terminations, truncations
        self.states = states
        self.ended = np.flatnonzero(infos["_final"])
        self._dicts: list[dict | None] = [None] * venv.num_envs

    def __len__(self) -> int:
        return len(self._dicts)

    def __iter__(self):
        return iter(self[:])

    def __getitem__(self, index):
        if isinstance(index, slice):
            chosen = range(*index.indices(len(self)))
            if len(chosen) > 1:  # many at once (VecMonitor, SB3's callbacks): one pass over the arrays
                self.venv._slot_infos_into(self, chosen)
            return [self[i] for i in chosen]
        i = int(index)
        if i < 0:
            i += len(self)
        info = self._dicts[i]
        if info is None:
            info = self._dicts[i] = self.venv._slot_info(self, i)
        return info

    def terminal_state(self, c: int) -> np.ndarray:
        return self.infos["final_info"]["state"][c]

    def values(self, key: str) -> np.ndarray | None:
        value = self.infos.get(key)
        if value is None or key.startswith("_") or key in ("final_obs", "final_info"):
            return None
        value = value[:, self.venv._agent_index]
        if len(self.ended):
            value[self.ended] = self.infos["final_info"][key][self.ended][:, self.venv._agent_index]
        return value


class BatchedVecEnv(VecEnv):
    """SB3 ``VecEnv`` over a batched env (:func:`pz_faultyrobots.make_batched`): one slot per
    (copy, agent), laid out, seeded and reported exactly as :class:`PettingZooVecEnv` lays out the
    same copies (slot ``c * n_agents + i``; ``seed(s)`` seeds copy ``c`` with ``s + c * n_agents``;
    ``terminal_observation``, ``TimeLimit.truncated``, ``reset_info``, ``state`` and
    ``terminal_state`` in the slot infos), so a learner gets the same numbers from either; but all
    copies step in one call of the batched env (its threads stepping the physics) instead of one
    Python call per copy.

    ``agents`` (default: all) are the slots; the other agents are ``opponents`` acting through
    ``opponent_policy`` (one call per step with every copy's opponent rows, formatted like slot
    rows, as :class:`PettingZooVecEnv` does: self-play). Scripted players and ``others`` need
    :class:`PettingZooVecEnv`. ``env_method``/``get_attr``/``set_attr`` reach each copy as an
    ordinary env (``batched.env_at(c)``), except ``set_faults``, ``get_resume_state`` and
    ``set_resume_state``, which go through the batched env so that it keeps its copies' state.

    :param batched: the batched env (its copies are this VecEnv's copies).
    :param agents: the agents that are slots (default: every agent).
    :param opponents: the other agents, driven by ``opponent_policy``.
    :param opponent_policy: ``(n_copies * n_opponents, obs_size)`` rows -> as many slot-shaped
        actions (the attribute may be replaced between steps).
    :param agent_indicator: append a one-hot agent id to every observation.
    :param state: the copies' global states in the slot infos (``True``, ``"auto"`` or ``False``).
    """

    def __init__(self, batched, agents=None, opponents=None, opponent_policy=None, agent_indicator: bool = False,
                 state: bool | str = False):
        if state not in (True, False, "auto"):
            raise ValueError(f"state must be True, False or 'auto', got {state!r}")
        opponents = list(opponents or ())
        if bool(opponents) != (opponent_policy is not None):
            raise ValueError("opponents and opponent_policy go together: give both or neither")
        self.batched = batched
        probe = batched.env_at(0)
        self.layout = SlotLayout(probe, agents, agent_indicator, opponents)
        possible = list(batched.possible_agents)
        missing = [a for a in possible if a not in self.layout.agents and a not in opponents]
        if missing:
            raise ValueError(f"agents {missing} are neither slots nor opponents; a batched env's agents are all "
                             "driven here (scripted players or `others` need PettingZooVecEnv)")
        space = getattr(batched, "state_space", None)
        if state is True and space is None:
            raise ValueError(f"state=True needs an env with a state_space; {type(probe).__name__} has none")
        self.state = bool(state) and space is not None
        self.state_space = space if self.state else None
        self.n_copies = batched.num_envs
        self.n_agents = len(self.layout.agents)
        self.n_opponents = len(opponents)
        self.opponent_policy = opponent_policy
        self.processes = False
        self.closed = False
        self._agent_index = np.array([possible.index(a) for a in self.layout.agents], dtype=np.intp)
        self._opponent_index = np.array([possible.index(a) for a in opponents], dtype=np.intp)
        self._width = max(self.layout.obs_sizes)
        self._template = np.repeat(self.layout.template[None], self.n_copies, axis=0)  # indicator preset
        self._opponent_template = np.repeat(self.layout.opponent_template[None], self.n_copies, axis=0)
        self.opponent_observations = np.zeros((self.n_copies * self.n_opponents, self.layout.obs_size),
                                              dtype=self.layout.observation_space.dtype)
        space = self.layout.action_space
        self._continuous = self.layout.act_sizes is not None
        self._full_actions = np.zeros((self.n_copies, len(possible), *((batched.act_size,) if self._continuous
                                                                        else space.shape)),
                                      dtype=np.float64 if self._continuous else np.int64)  # the env computes in float64
        super().__init__(self.n_copies * self.n_agents, self.layout.observation_space, space)
        self._actions = None

    def _slots(self, observations: np.ndarray) -> np.ndarray:
        out = self._template.copy()
        out[:, :, :self._width] = observations[:, self._agent_index, :self._width]
        return out.reshape(self.n_copies * self.n_agents, -1)

    def _opponent_rows(self, observations: np.ndarray) -> np.ndarray:
        if not self.n_opponents:
            return self.opponent_observations
        out = self._opponent_template.copy()
        out[:, :, :self._width] = observations[:, self._opponent_index, :self._width]
        return out.reshape(self.n_copies * self.n_opponents, -1)

    @staticmethod
    def _info(infos: dict, c: int, i: int) -> dict:
        """Agent ``i`` of copy ``c``'s info dict from the batched env's info arrays."""
        info = {}
        for key, value in infos.items():
            if key in ("_final", "final_obs", "final_info"):
                continue
            info[key] = value[c, i].item() if value.ndim == 2 else value[c, i]
        return info

    def _slot_infos_into(self, step: SlotInfos, slots) -> None:
        """Build the dicts of ``slots`` not built yet, each value read once per key for all of
        them (the copies that ended go through :meth:`_slot_info`)."""
        infos, dicts, n = step.infos, step._dicts, self.n_agents
        todo = [i for i in slots if dicts[i] is None]
        if not todo:
            return
        index = self._agent_index
        keys = [k for k in infos if k not in ("_final", "final_obs", "final_info")]
        scalars = {k: infos[k][:, index].tolist() for k in keys if infos[k].ndim == 2}
        final = infos["_final"]
        for slot in todo:
            c, position = divmod(slot, n)
            if final[c]:
                dicts[slot] = self._slot_info(step, slot)
                continue
            info = {}
            for key in keys:
                info[key] = scalars[key][c][position] if key in scalars else infos[key][c, index[position]]
            if self.state:
                info["state"] = step.states[c]
            dicts[slot] = info

    def _slot_info(self, step: SlotInfos, slot: int) -> dict:
        """Slot ``slot``'s info of ``step``, as :class:`PettingZooVecEnv` gives it."""
        c, position = divmod(slot, self.n_agents)
        i = int(self._agent_index[position])
        infos = step.infos
        if not infos["_final"][c]:
            info = self._info(infos, c, i)
            if self.state:
                info["state"] = step.states[c]
            return info
        info = self._info(infos["final_info"], c, i)
        info.pop("state", None)
        terminated, truncated = step.terminations[c, position], step.truncations[c, position]
        info["TimeLimit.truncated"] = bool(truncated and not terminated)
        info["terminal_observation"] = self._slots(infos["final_obs"])[slot].copy()
        info["reset_info"] = self._info(infos, c, i)
        if self.state:
            info["terminal_state"] = infos["final_info"]["state"][c]
            info["state"] = step.states[c]
        return info

    # -- VecEnv API ------------------------------------------------------------------------
    def _usable(self) -> None:
        if self.closed:
            raise RuntimeError("this BatchedVecEnv is closed; make a new one")

    def reset(self):
        self._usable()
        n = self.n_agents
        seeds = [self._seeds[c * n] for c in range(self.n_copies)]
        options = [self._options[c * n] for c in range(self.n_copies)]
        if any(options):
            raise ValueError("reset options are not supported by a batched env")
        observations, infos = self.batched.reset(seed=seeds)
        states = self.batched.state() if self.state else None
        self.reset_infos = []
        for c in range(self.n_copies):
            for i in self._agent_index.tolist():
                info = self._info(infos, c, i)
                if self.state:
                    info["state"] = states[c]
                self.reset_infos.append(info)
        self._reset_seeds()
        self._reset_options()
        self.opponent_observations = self._opponent_rows(observations)
        return self._slots(observations)

    def step_async(self, actions: np.ndarray) -> None:
        self._usable()
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"expected actions for {self.num_envs} slots, got {len(actions)}")
        full = self._full_actions
        rows = actions.reshape(self.n_copies, self.n_agents, *actions.shape[1:])
        if self._continuous:
            full[:, self._agent_index, :rows.shape[-1]] = rows
        else:
            full[:, self._agent_index] = rows
        if self.n_opponents:
            played = self.opponent_policy(self.opponent_observations)
            if played is None:
                raise ValueError("opponent_policy returned None, which needs scripted_opponents to act instead "
                                 "(PettingZooVecEnv)")
            played = np.asarray(played)
            if len(played) != len(self.opponent_observations):
                raise ValueError(f"opponent_policy returned {len(played)} actions for "
                                 f"{len(self.opponent_observations)} opponents")
            played = played.reshape(self.n_copies, self.n_opponents, *played.shape[1:])
            if self._continuous:
                full[:, self._opponent_index, :played.shape[-1]] = played
            else:
                full[:, self._opponent_index] = played
        self._actions = full

    def step_wait(self):
        """The slots' observations, rewards, dones and infos; the infos are a :class:`SlotInfos`
        (a sequence of the slots' dicts, each built when it is first read, with the step's arrays
        beside them for the package's own loop)."""
        self._usable()
        observations, rewards, terminations, truncations, infos = self.batched.step(self._actions)
        states = self.batched.state() if self.state else None
        index = self._agent_index
        step = SlotInfos(self, infos, terminations[:, index], truncations[:, index], states)
        self.opponent_observations = self._opponent_rows(observations)
        return (self._slots(observations), rewards[:, index].reshape(-1).astype(np.float32),
                (terminations[:, index] | truncations[:, index]).reshape(-1), step)

    def close(self) -> None:
        """Close the batched env. Idempotent."""
        if not self.closed:
            self.closed = True
            self.batched.close()

    def _copy_indices(self, indices) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list:
        """An attribute of the env copy behind each slot."""
        self._usable()
        return [getattr(self.batched.env_at(c), attr_name) for c in self._copy_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        """Set an attribute on the env copies behind the slots."""
        self._usable()
        for c in sorted(set(self._copy_indices(indices))):
            setattr(self.batched.env_at(c), attr_name, value)
        self.batched._attributes_changed()

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        """Call a method of the env copy behind each slot (``set_faults`` and the resume states
        through the batched env)."""
        self._usable()
        slots = self._copy_indices(indices)
        copies = sorted(set(slots))
        if method_name == "set_faults":
            self.batched.set_faults(*method_args, copies=copies, **method_kwargs)
            by_copy = dict.fromkeys(copies)
        elif method_name in ("get_resume_state", "set_resume_state"):
            method = getattr(self.batched, method_name)
            by_copy = {c: method(*method_args, copy=c, **method_kwargs) for c in copies}
        else:
            by_copy = {c: getattr(self.batched.env_at(c), method_name)(*method_args, **method_kwargs)
                       for c in copies}
        return [by_copy[c] for c in slots]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """Slots are not Gymnasium envs, so none is wrapped by a Gymnasium wrapper."""
        return [False] * len(self._get_indices(indices))

    def get_images(self):
        """Batched envs do not render (render one copy made with a render mode)."""
        raise NotImplementedError("a batched env does not render; make one copy with render_mode='rgb_array'")
