"""Training-time pieces the run driver uses: trainer faults, evaluation conditions, evaluation.

* :class:`~baselines.common.faultspec.TrainerFault` and
  :func:`~baselines.common.faultspec.parse_conditions` — the schedules and conditions as the
  configs write them (:mod:`baselines.common.faultspec`);
* :func:`check_faults`, :func:`check_run` — a run's faults and sizes resolved against its env
  (targets it has, memory the machine has) before any work or any directory.
* :func:`evaluate` — deterministic episodes of a policy under given fault conditions.
"""

from __future__ import annotations

import numpy as np

from baselines.common.faultspec import TRIGGERS, TrainerFault, parse_conditions  # noqa: F401
from pz_faultyrobots.faults import parse_faults

#: In team envs (soccer twos) the learner's team; its players' slots are the ones logged and evaluated.
LEARNER_TEAM = "blue"


def learner_slots(agents) -> list[int] | None:
    """The slots of the learner team's players, or ``None`` when the agents are not in teams."""
    mine = [i for i, a in enumerate(agents) if str(a).startswith(LEARNER_TEAM + "_")]
    return mine or None


def check_faults(env, base=(), trainer_faults=(), conditions=()) -> None:
    """Resolve fault texts against ``env`` (a built env with ``set_faults``) before any work: the
    env's own ``base`` faults, each trainer fault on top of them and of those before it (as they
    fire), and each evaluation condition (a ';'-separated list or 'none'). Raises ``ValueError``
    naming the fault and the env's valid targets; ``env``'s schedule is left as it was."""
    before = tuple(env.faults) if hasattr(env, "faults") else ()
    base = tuple(parse_faults(base))
    try:
        in_force = base
        for text in trainer_faults:
            fault = text if isinstance(text, TrainerFault) else TrainerFault.parse(text)
            in_force = in_force + fault.faults
            try:
                env.set_faults(list(in_force))
            except ValueError as error:
                raise ValueError(f"trainer fault {str(text)!r}: {error}") from None
        for name, faults in parse_conditions(conditions):
            try:
                env.set_faults(list(faults))
            except ValueError as error:
                raise ValueError(f"fault condition {name!r}: {error}") from None
    finally:
        env.set_faults(list(before))


def check_run(algo_cfg, env_cfg, run_cfg, selfplay=None) -> None:
    """What a training run's configs must satisfy against their env, checked before any work or
    any directory: the env builds with its options and faults, every trainer fault and evaluation
    condition names targets the env has, and the sizes the algorithm would allocate (networks,
    replay buffer, batches, rollouts: the config's ``memory(dims)``) fit this machine's memory;
    ``algo_cfg.check(dims)`` for an algorithm's rules on them. Raises ``ValueError``/``TypeError``."""
    import pz_faultyrobots
    from baselines.common.config import WORKER_BYTES, EnvDims, check_memory

    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    try:
        check_faults(env, env_cfg.make_kwargs().get("faults", ()), run_cfg.trainer_faults, run_cfg.eval_faults)
        agents = None
        if selfplay is not None and selfplay.self_play:
            agents = learner_slots(env.possible_agents)
            agents = None if agents is None else [env.possible_agents[i] for i in agents]
        dims = EnvDims.of(env, env_cfg, run_cfg, agents)
    finally:
        env.close()
    items = []
    if env_cfg.processes:
        items.append((f"n_envs {env_cfg.n_envs} with processes ({env_cfg.n_envs} worker processes of at least "
                      f"{WORKER_BYTES // 10**6} MB each)", env_cfg.n_envs * WORKER_BYTES))
    if algo_cfg is not None:
        if hasattr(algo_cfg, "check"):
            algo_cfg.check(dims)
        items += algo_cfg.memory(dims) if hasattr(algo_cfg, "memory") else []
    check_memory(items)


def evaluate(policy, make_venv, conditions, episodes: int, seed: int) -> list[dict]:
    """Mean and spread of the per-episode return under each fault condition.

    ``make_venv(faults)`` builds a ``PettingZooVecEnv`` with those faults, seeded with ``seed``
    for every condition; ``policy.predict(slot_obs, deterministic=True)`` acts. A copy's episode
    ends when its last agent is done (agents may leave earlier). The return is the mean over
    the slots — for soccer twos over the blue team's, with its wins, draws, losses and goals.
    A policy with an ``evaluation(seed)`` context (our learners) draws its own randomness from
    ``seed`` inside it, so a condition's result does not depend on what was evaluated before.
    Returns one dict per condition.
    """
    import contextlib

    results = []
    for name, faults in conditions:
        venv = make_venv(faults)
        venv.seed(seed)
        obs = venv.reset()
        n, copies = venv.n_agents, venv.n_copies
        agents = list(venv.layout.agents)
        team = learner_slots(agents) is not None
        mine = learner_slots(agents) if team else list(range(n))
        returns, outcomes, current = [], [], np.zeros((copies, n))
        context = policy.evaluation(seed) if hasattr(policy, "evaluation") else contextlib.nullcontext()
        with context:
            while len(returns) < episodes:
                actions, _ = policy.predict(obs, deterministic=True)
                obs, rewards, dones, infos = venv.step(actions)
                current += np.asarray(rewards).reshape(copies, n)
                for c in range(copies):
                    if "reset_info" not in infos[c * n] or len(returns) >= episodes:
                        continue
                    returns.append(float(current[c, mine].mean()))
                    current[c] = 0.0
                    if team:
                        last = infos[c * n + mine[0]]
                        outcomes.append((float(last["score_own"]), float(last["score_opponent"])))
        venv.close()
        result = {"condition": name, "mean_return": float(np.mean(returns)),
                  "std_return": float(np.std(returns)), "episodes": len(returns), "returns": returns}
        if team:
            goals = np.array(outcomes)
            wins, losses = int((goals[:, 0] > goals[:, 1]).sum()), int((goals[:, 0] < goals[:, 1]).sum())
            result.update(wins=wins, draws=len(goals) - wins - losses, losses=losses,
                          win_rate=wins / len(goals), goals_for=float(goals[:, 0].sum()),
                          goals_against=float(goals[:, 1].sum()))
        results.append(result)
    return results


#: stable-baselines3's learners, and the package's own (the modules ``baselines.<name>``)
SB3_LEARNERS = ("ppo", "a2c")
OWN_LEARNERS = ("maddpg", "mqf", "maac", "mappo", "happo", "hatrpo")
