"""One training run of an SB3 algorithm on one of the package's envs.

The env copies become one :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` (a slot per
(copy, agent)). In ``shared`` mode one SB3 model, on the whole VecEnv (with SB3's
``VecMonitor``), is the policy of every agent; in ``independent`` mode each agent has its own
model, trained side by side on its own slots (:mod:`baselines.common.independent`). The run
directory, counters, trainer faults, evaluation and checkpoints come from :mod:`baselines.common`.
"""

from __future__ import annotations

import dataclasses
import os
import time

import pz_faultyrobots
from baselines.common.config import EnvConfig, RunConfig, to_dict
from baselines.common.plots import learning_curve
from baselines.common.run import load_counters, make_run_dir, save_checkpoint, write_json
from baselines.common.training import TrainerFault, TrainingMonitor, evaluate, parse_conditions
from pz_faultyrobots.faults import parse_faults


MODES = ("shared", "independent")


def make_venv(env_cfg: EnvConfig, faults=None, n_envs: int | None = None, processes: bool | None = None,
              monitor: bool = True, agents=None, others=None, state=False):
    """The (monitored) slot VecEnv of ``env_cfg``, optionally with other faults or copy count;
    ``state``: the global state in the slot infos (see ``PettingZooVecEnv``)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    kwargs = env_cfg.make_kwargs()
    if faults is not None:
        kwargs["faults"] = [str(f) for f in faults]
    env_id = env_cfg.env_id

    def make():
        return pz_faultyrobots.make(env_id, **kwargs)

    copies = env_cfg.n_envs if n_envs is None else n_envs
    venv = PettingZooVecEnv(
        [make] * copies,
        agents=agents,
        others=others,
        agent_indicator=env_cfg.agent_indicator,
        processes=env_cfg.processes if processes is None else processes,
        state=state,
    )
    return VecMonitor(venv) if monitor else venv


def train_sb3(algo_cls, algo_name: str, algo_cfg, env_cfg: EnvConfig, run_cfg: RunConfig, policy_kwargs: dict,
              selfplay=None) -> str:
    """Train, evaluate, checkpoint and plot; return the run directory."""
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure

    from baselines.common.selfplay import OpponentPlayer, OpponentPool, SelfPlayCallback, SelfPlayConfig, split_teams

    selfplay = selfplay or SelfPlayConfig()
    from stable_baselines3.common.utils import set_random_seed

    if run_cfg.mode not in MODES:
        raise ValueError(f"Unknown mode {run_cfg.mode!r}; valid: {', '.join(MODES)}")
    if selfplay.self_play and (run_cfg.mode != "shared" or env_cfg.processes):
        raise ValueError("self-play runs in mode 'shared' with processes=False (opponents act in this process)")
    trainer_faults = [TrainerFault.parse(t) for t in run_cfg.trainer_faults]
    conditions = [("current", None)] + parse_conditions(run_cfg.eval_faults)
    counters = load_counters(run_cfg.resume) if run_cfg.resume else {}
    if run_cfg.resume and not os.path.exists(run_cfg.resume):
        raise ValueError(f"checkpoint {run_cfg.resume!r} does not exist")
    run_dir = make_run_dir(run_cfg.runs_dir, env_cfg.env_id, algo_name, run_cfg.seed, run_cfg.run_name)
    write_json(os.path.join(run_dir, "config.json"), {
        "algo": algo_name, **to_dict(algo_cfg, env_cfg, run_cfg, selfplay), "resumed_counters": counters,
    })

    set_random_seed(run_cfg.seed)
    formats = ["tensorboard"] if _has_tensorboard() else []
    formats += [] if run_cfg.progress else ["stdout"]
    kwargs = dict(device=run_cfg.device, verbose=0, policy_kwargs=policy_kwargs, **_algo_kwargs(algo_cfg))
    base_faults = parse_faults(env_cfg.make_kwargs().get("faults"))
    already = {str(t) for t in trainer_faults} & set(counters.get("trainer_faults", []))

    def evaluator(policy, current_faults):
        named = [(name, current_faults if faults is None else faults) for name, faults in conditions]
        return evaluate(policy, lambda f: make_venv(env_cfg, f, n_envs=1, processes=False, monitor=False),
                        named, run_cfg.eval_episodes, run_cfg.seed + 10_000)

    def monitor_for(n_agents, step_scale=1, team=None, joint_infos=None):
        monitor = TrainingMonitor(
            run_dir, n_agents, base_faults, [t for t in trainer_faults if str(t) not in already],
            evaluator=evaluator, eval_every=run_cfg.eval_every, checkpoint_every=run_cfg.checkpoint_every,
            progress=run_cfg.progress, start_episode=int(counters.get("episode", 0)), step_scale=step_scale, team=team,
            joint_infos=joint_infos,
        )
        monitor.fired = [t for t in trainer_faults if str(t) in already]
        return monitor

    start = time.time()
    pool = None
    if run_cfg.mode == "shared":
        if selfplay.self_play:
            agents = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs()).possible_agents
            learners, opponents = split_teams(agents)
            pool = OpponentPool(selfplay, run_cfg.seed)
            venv = make_venv(env_cfg, agents=learners, others={a: OpponentPlayer(pool) for a in opponents})
        else:
            venv = make_venv(env_cfg)
        venv.seed(run_cfg.seed)
        if run_cfg.resume:
            model = algo_cls.load(run_cfg.resume, env=venv, device=run_cfg.device)
        else:
            model = algo_cls("MlpPolicy", venv, seed=run_cfg.seed, **kwargs)
        model.set_logger(configure(run_dir, formats))
        monitor = monitor_for(venv.venv.n_agents)
        callback = monitor
        if pool is not None:
            pool.attach(model)
            callback = CallbackList([monitor, SelfPlayCallback(pool)])
        model.learn(total_timesteps=run_cfg.total_timesteps, callback=callback,
                    reset_num_timesteps=not run_cfg.resume)
        trained, steps = model, model.num_timesteps
    else:
        from stable_baselines3.common.vec_env import VecMonitor

        from baselines.common.independent import AgentView, Lockstep, Team, learn_side_by_side

        venv = make_venv(env_cfg, monitor=False)
        venv.seed(run_cfg.seed)
        lockstep = Lockstep(venv)
        n = venv.n_agents
        views = [VecMonitor(AgentView(lockstep, i)) for i in range(n)]
        if run_cfg.resume:
            team = Team.load(algo_cls, run_cfg.resume, envs=views, device=run_cfg.device)
        else:
            team = Team([algo_cls("MlpPolicy", views[i], seed=run_cfg.seed + 1000 * i, **kwargs) for i in range(n)])
        for i, model in enumerate(team.models):
            model.set_logger(configure(os.path.join(run_dir, f"agent_{i}"), formats))
        # The episode return logged is agent 0's (its model's monitor); faults are read from all.
        monitor = monitor_for(1, step_scale=n, team=team, joint_infos=lambda: (lockstep.result[3], n))
        callbacks = [monitor] + [None] * (n - 1)
        learn_side_by_side(team.models, lockstep, -(-run_cfg.total_timesteps // n), callbacks,
                           reset_num_timesteps=not run_cfg.resume)
        trained, steps = team, team.num_timesteps
    elapsed = time.time() - start
    final = save_checkpoint(trained, run_dir, monitor.counters, "final")
    results = monitor.run_evaluation()
    venv.close()
    plot = learning_curve([run_dir], os.path.join(run_dir, "learning_curve.png"),
                          title=f"{env_cfg.env_id} {algo_name} seed {run_cfg.seed}")
    lines = [
        f"run: {run_dir}",
        f"algo: {algo_name} ({run_cfg.mode}), env: {env_cfg.env_id} {env_cfg.make_kwargs()}",
        f"env steps: {steps}, episodes: {monitor.episode}, wall time: {elapsed:.1f} s, "
        f"steps/s: {(steps - counters.get('global_step', 0)) / max(elapsed, 1e-9):.0f}",
        f"trainer faults fired: {', '.join(str(f) for f in monitor.fired) or 'none'}",
    ] + ([f"self-play: pool of {len(pool.snapshots)} snapshot(s) (window {selfplay.window}), "
          f"{pool.draws} opponent draw(s)"] if pool is not None else []) + [f"eval [{r['condition']}]: {r['mean_return']:.3f} ± {r['std_return']:.3f} over {r['episodes']} episodes"
         for r in results] + [f"checkpoint: {final}", f"learning curve: {plot}"]
    with open(os.path.join(run_dir, "summary.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return run_dir


def _algo_kwargs(algo_cfg) -> dict:
    data = dataclasses.asdict(algo_cfg)
    data.pop("net_arch", None)
    return data


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def net_arch(text: str) -> list[int]:
    """``"64,64"`` -> ``[64, 64]``."""
    try:
        sizes = [int(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"net_arch must be comma-separated layer sizes like '64,64', got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise ValueError(f"net_arch needs at least one positive layer size, got {text!r}")
    return sizes
