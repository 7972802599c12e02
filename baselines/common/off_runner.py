"""One training run of an off-policy learner (MADDPG, MQF) with the same run directory, counters,
trainer faults, evaluation, checkpoints and plots as the SB3 baselines.

The learner steps every env copy of one :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv`
(under SB3's ``VecMonitor`` for episode statistics) through
:func:`~baselines.common.offpolicy.run_off_policy`; the SB3-side
:class:`~baselines.common.training.TrainingMonitor` watches it through
:class:`~baselines.common.offpolicy.OffPolicyModel`. ``total_timesteps`` counts slot steps, as for
the SB3 baselines: each loop step advances it by ``copies × agents``.
"""

from __future__ import annotations

import dataclasses
import os
import time

from baselines.common.config import EnvConfig, RunConfig, to_dict
from baselines.common.offpolicy import OffPolicyModel, run_off_policy
from baselines.common.plots import learning_curve
from baselines.common.run import load_counters, make_run_dir, save_checkpoint, write_json
from baselines.common.training import TrainerFault, TrainingMonitor, evaluate, parse_conditions
from pz_faultyrobots.faults import parse_faults


def train_off_policy(algo_name: str, module, algo_cfg, env_cfg: EnvConfig, run_cfg: RunConfig) -> str:
    """Train ``module``'s learner (``venv_state``, ``make_learner``, ``load_learner``); return the run directory."""
    from stable_baselines3.common.logger import configure

    from baselines.common.sb3_runner import _has_tensorboard, make_venv

    if run_cfg.mode != "shared":
        raise ValueError(f"{algo_name} trains all agents jointly; --mode {run_cfg.mode!r} does not apply")
    if run_cfg.resume and not os.path.exists(run_cfg.resume):
        raise ValueError(f"checkpoint {run_cfg.resume!r} does not exist")
    trainer_faults = [TrainerFault.parse(t) for t in run_cfg.trainer_faults]
    conditions = [("current", None)] + parse_conditions(run_cfg.eval_faults)
    counters = load_counters(run_cfg.resume) if run_cfg.resume else {}
    algo_cfg = dataclasses.replace(algo_cfg, seed=run_cfg.seed)
    run_dir = make_run_dir(run_cfg.runs_dir, env_cfg.env_id, algo_name, run_cfg.seed, run_cfg.run_name)
    write_json(os.path.join(run_dir, "config.json"), {
        "algo": algo_name, **to_dict(algo_cfg, env_cfg, run_cfg), "resumed_counters": counters,
    })

    # VecMonitor over the slot VecEnv, with the global state in the infos if the critic reads it.
    venv = make_venv(env_cfg, state=module.venv_state(algo_cfg))
    if run_cfg.resume:
        learner = module.load_learner(run_cfg.resume)
    else:
        learner = module.make_learner(algo_cfg, venv.venv)
    formats = (["tensorboard"] if _has_tensorboard() else []) + ([] if run_cfg.progress else ["stdout"])
    start_global = int(counters.get("global_step", 0))
    model = OffPolicyModel(learner, venv, configure(run_dir, formats),
                           total_timesteps=start_global + run_cfg.total_timesteps, num_timesteps=start_global)
    already = {str(t) for t in trainer_faults} & set(counters.get("trainer_faults", []))
    base_faults = parse_faults(env_cfg.make_kwargs().get("faults"))

    def evaluator(policy, current_faults):
        named = [(name, current_faults if faults is None else faults) for name, faults in conditions]
        return evaluate(policy, lambda f: make_venv(env_cfg, f, n_envs=1, processes=False, monitor=False),
                        named, run_cfg.eval_episodes, run_cfg.seed + 10_000)

    monitor = TrainingMonitor(
        run_dir, venv.venv.n_agents, base_faults, [t for t in trainer_faults if str(t) not in already],
        evaluator=evaluator, eval_every=run_cfg.eval_every, checkpoint_every=run_cfg.checkpoint_every,
        progress=run_cfg.progress, start_episode=int(counters.get("episode", 0)),
    )
    monitor.fired = [t for t in trainer_faults if str(t) in already]
    loop_steps = -(-run_cfg.total_timesteps // venv.num_envs)
    start = time.time()
    run_off_policy(learner, venv, loop_steps, algo_cfg.learning_starts, algo_cfg.updates_per_step, run_cfg.seed,
                   callback=monitor, model=model, start_step=start_global // venv.num_envs)
    elapsed = time.time() - start
    final = save_checkpoint(model, run_dir, monitor.counters, "final")
    results = monitor.run_evaluation()
    plot = learning_curve([run_dir], os.path.join(run_dir, "learning_curve.png"),
                          title=f"{env_cfg.env_id} {algo_name} seed {run_cfg.seed}")
    steps = model.num_timesteps
    lines = [
        f"run: {run_dir}",
        f"algo: {algo_name}, env: {env_cfg.env_id} {env_cfg.make_kwargs()}",
        f"env steps: {steps}, episodes: {monitor.episode}, gradient updates: {learner.updates}, "
        f"wall time: {elapsed:.1f} s, steps/s: {(steps - start_global) / max(elapsed, 1e-9):.0f}",
        f"trainer faults fired: {', '.join(str(f) for f in monitor.fired) or 'none'}",
    ] + [f"eval [{r['condition']}]: {r['mean_return']:.3f} ± {r['std_return']:.3f} over {r['episodes']} episodes"
         for r in results] + [f"checkpoint: {final}", f"learning curve: {plot}"]
    with open(os.path.join(run_dir, "summary.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return run_dir
