"""The slot VecEnv of a run's env config: the copies of one of the package's envs as one SB3
``VecEnv`` with a slot per (copy, agent), with the opponents, faults and copy count a run, an
evaluation or a tournament asks for; every runner and the run driver's evaluation build their
envs here. Where the env has a batched version, the copies are one batched env
(:class:`~pz_faultyrobots.wrappers.sb3.BatchedVecEnv`, ``env_cfg.env_threads`` threads stepping
their physics; self-play's opponents played by one batched policy); otherwise (scripted players
or ``others``, ``--processes``, ``--no-batched``, a render mode) one env per copy
(:class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv`). Both give the same numbers."""

from __future__ import annotations

import copy

import pz_faultyrobots
from baselines.common.config import EnvConfig


def make_venv(env_cfg: EnvConfig, faults=None, n_envs: int | None = None, processes: bool | None = None,
              monitor: bool = True, agents=None, others=None, state=False, opponents=None, opponent_policy=None,
              scripted_opponents=None):
    """The (monitored) slot VecEnv of ``env_cfg``, optionally with other faults or copy count.

    ``state``: the global state in the slot infos (see ``PettingZooVecEnv``); ``agents``: the
    agents that are slots, the others acting through ``others`` (per-agent callables) or
    ``opponent_policy`` (one batched call for all ``opponents``); ``opponents="random"``: the
    other agents play uniformly random actions (evaluating a self-play team); ``scripted_opponents``:
    the copies' own players for the opponents on steps where ``opponent_policy`` returns ``None``."""
    from stable_baselines3.common.vec_env import VecMonitor

    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    kwargs = env_cfg.make_kwargs()
    if faults is not None:
        kwargs["faults"] = [str(f) for f in faults]
    env_id = env_cfg.env_id

    def make():
        return pz_faultyrobots.make(env_id, **kwargs)

    if opponents == "random":
        probe = make()
        rest = [a for a in probe.possible_agents if a not in agents]
        others = {a: _RandomOpponent(probe.action_space(a), seed) for seed, a in enumerate(rest)}
        probe.close()
        opponents = None
    copies = env_cfg.n_envs if n_envs is None else n_envs
    in_processes = env_cfg.processes if processes is None else processes
    if (env_cfg.batched and not in_processes and scripted_opponents is None and not others
            and kwargs.get("render_mode") is None and pz_faultyrobots.batched.has_batched(env_id)):
        from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv

        batched = pz_faultyrobots.make_batched(env_id, num_envs=copies, threads=env_cfg.env_threads, **kwargs)
        venv = BatchedVecEnv(batched, agents=agents, opponents=opponents if opponent_policy is not None else None,
                             opponent_policy=opponent_policy, agent_indicator=env_cfg.agent_indicator, state=state)
        return VecMonitor(venv) if monitor else venv
    extra = {} if opponent_policy is None else {"opponents": opponents, "opponent_policy": opponent_policy,
                                                "scripted_opponents": scripted_opponents}
    venv = PettingZooVecEnv(
        [make] * copies,
        agents=agents,
        others=others,
        agent_indicator=env_cfg.agent_indicator,
        processes=in_processes,
        state=state,
        **extra,
    )
    return VecMonitor(venv) if monitor else venv


class _RandomOpponent:
    """Uniformly random actions from an agent's space (its own seeded stream)."""

    def __init__(self, space, seed: int):
        self.space = copy.deepcopy(space)
        self.space.seed(seed)

    def __call__(self, observation):
        return self.space.sample()
