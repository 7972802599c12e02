"""One training run on a device env: the faulty ant on MuJoCo Warp (``train --backend warp
--device cuda``) with an on-policy learner (MAPPO, HAPPO, HATRPO), through the run driver.

The copies and the learner share the device (:func:`~baselines.common.device_loop.run_on_device`:
no host synchronisation per step); the run driver keeps what every run keeps — the run
directory, ``config.json``, ``episodes.csv`` (written once per rollout, from the one read-back of
that rollout's ended episodes), TensorBoard scalars, periodic and final evaluations under the
fault conditions (on C MuJoCo copies: the policy is the same network), checkpoints and
``summary.txt``. Trainer faults fire as in a C run: a ``step=`` trigger at its env step, an
``episode=`` trigger at the end of the rollout in which its episode came (episodes are counted on
the host once per rollout). ``--resume`` continues a checkpoint of a device run (the learner, its
rollout, the device generator and the copies' episode counts: the episodes running at the
checkpoint start over, as in a C run) or of a C run (its copies' streams then start anew). What
this path does not do yet is refused before anything is built, in one line: fault-aware training
(``--fault-pool``), self-play, worker processes, agent indicators, and the other learners.
"""

from __future__ import annotations

import time

import numpy as np

from baselines.common.checkpoint import write_checkpoint
from baselines.common.config import configure_torch, resolve_device
from baselines.common.driver import RunDriver, global_rng_state, space_shapes
from baselines.common.device_loop import run_on_device, spec_of

#: the learners that train on a device env
DEVICE_LEARNERS = ("mappo", "happo", "hatrpo")


class _Layout:
    def __init__(self, agents):
        self.agents = list(agents)


class _DeviceVenv:
    """What the run driver reads of a VecEnv, for a batched device env (its faults set on every
    copy at once)."""

    def __init__(self, envs):
        import types

        self.envs = envs
        self.layout = _Layout(envs.possible_agents)
        self.n_copies, self.n_agents = envs.num_envs, len(envs.possible_agents)
        # a slot's padded row and widest action: what checkpoints record and check (space_shapes)
        self.observation_space = types.SimpleNamespace(shape=(int(envs.obs_size),))
        self.action_space = types.SimpleNamespace(shape=(int(envs.act_size),))

    def env_method(self, name: str, *args, indices=None):
        if name != "set_faults" or indices is not None:
            raise NotImplementedError(f"a device run calls set_faults on every copy, not {name}")
        self.envs.set_faults(*args)


class DeviceRunDriver(RunDriver):
    """The run driver of a device run: counts steps and fires trainer faults per step
    (:meth:`on_device_step`), writes episodes per rollout (:meth:`on_rollout`); a checkpoint's env
    resume state is the device env's (its generator and the copies' episode counts)."""

    def start(self, checkpointer) -> None:
        from baselines.common.checkpoint import read_resume
        from baselines.common.driver import set_global_rng_state

        self.checkpointer = checkpointer
        #: the seed of the copies' first reset: the run's, or none where a device run's streams are restored
        self.reset_seed = self.run_cfg.seed
        resume = read_resume(self.resumed) if self.resumed else {}
        if resume:
            set_global_rng_state(resume["global"])
            checkpointer.set_rng_state(resume.get("learner", {}))
            states = resume.get("envs") or []
            if states and isinstance(states[0], dict) and states[0].get("backend") == "warp":
                self.venv.envs.set_resume_state(states[0])
                self.reset_seed = None
            else:  # a C run continued on the device: the copies' streams start from the run's seed
                self.notes.append("resumed from a C MuJoCo run: the device copies' random streams start from the "
                                  "run's seed")
        self._fire_due()
        self._start_time = time.time()
        self._next_eval = self._next_after(self.run_cfg.eval_every)
        self._next_checkpoint = self._next_after(self.run_cfg.checkpoint_every)
        self._accounted = self.env_step  # the env steps whose episodes are in episodes.csv

    def on_device_step(self) -> None:
        """One loop step of every copy: the counters, and the trainer faults due at this env step
        (an ``episode=`` trigger counts the episodes read back so far: it fires at the end of
        the rollout in which its episode came)."""
        self.stepped = True
        self.env_step += self.n_copies
        self.slot_step += self.n_copies * self.n_agents
        self._fire_due()

    def on_rollout(self, steps: int, returns, lengths, faulty, losses) -> None:
        """Write the episodes that ended in the last ``steps`` loop steps; log, evaluate and
        checkpoint what is due."""
        for t in range(steps):
            env_step = self._accounted + (t + 1) * self.n_copies
            trainer_faults = "|".join(str(f) for f, at, _ in self.fired if at <= env_step)
            for c in np.flatnonzero(~np.isnan(returns[t])).tolist():
                self.episode += 1
                row = dict(env_step=env_step, slot_step=env_step * self.n_agents, episode=self.episode, copy=c,
                           length=int(lengths[t, c]), fault_active=int(faulty[t, c]), trainer_faults=trainer_faults,
                           time=round(time.time() - self._start_time, 3), **{"return": float(returns[t, c])})
                self.episodes_csv.write(**row)
                self.writer.add_scalar("charts/episodic_return", row["return"], env_step)
                self.writer.add_scalar("charts/episodic_length", row["length"], env_step)
                self._recent.append(row["return"])
        self._accounted += steps * self.n_copies
        self._fire_due()  # episode triggers
        self.writer.add_scalar("charts/SPS", self.sps, self.env_step)
        for key, value in (losses or {}).items():
            self.writer.add_scalar(key, float(value), self.env_step)
        self._evaluate_and_checkpoint_due()

    def checkpoint(self, name: str) -> str:
        import os

        envs = self.venv.envs
        meta = {"algo": self.algo, "configs": self.configs, "agents": self.agents, "counters": self.counters,
                "spaces": space_shapes(self.venv)}
        resume = {"global": global_rng_state(), "learner": self.checkpointer.rng_state(),
                  "envs": [envs.get_resume_state()]}
        path = write_checkpoint(os.path.join(self.run_dir, "checkpoints", f"{name}.zip"), self.checkpointer.save,
                                meta, resume)
        self.checkpointed = True
        return path


def check_device_run(algo_name: str, env_cfg, run_cfg, selfplay=None) -> None:
    """Refuse, in one line, what a device run does not do (module docstring)."""
    reasons = []
    if algo_name not in DEVICE_LEARNERS:
        reasons.append(f"--algo {algo_name} (the device path trains {', '.join(DEVICE_LEARNERS)})")
    if "faulty_ant" not in env_cfg.env_id:
        reasons.append(f"{env_cfg.env_id} (only the faulty ant has a MuJoCo Warp backend)")
    for given, what in ((run_cfg.fault_pool, "--fault-pool"), (env_cfg.processes, "--processes"),
                        (env_cfg.agent_indicator, "--agent-indicator"),
                        (selfplay is not None and selfplay.self_play, "--self-play"),
                        (env_cfg.env_threads != 1, "--env-threads")):
        if given:
            reasons.append(what)
    if reasons:
        raise ValueError(f"--backend warp does not take {'; '.join(reasons)} yet; leave them out or use "
                         "--backend mujoco")


def train_on_device(algo_name: str, module, algo_cfg, env_cfg, run_cfg, given=None, selfplay=None) -> str:
    """Train ``module``'s on-policy learner on the faulty ant's MuJoCo Warp copies on
    ``run_cfg.device``; return the run directory."""
    import pz_faultyrobots
    from baselines.common.off_runner import LearnerCheckpointer

    from baselines.common.checkpoint import check_spaces, resume

    check_device_run(algo_name, env_cfg, run_cfg, selfplay)
    meta = None
    if run_cfg.resume:
        (algo_cfg, env_cfg, run_cfg), meta = resume(algo_name, [algo_cfg, env_cfg, run_cfg], given)
        check_device_run(algo_name, env_cfg, run_cfg, selfplay)
    configure_torch(run_cfg.torch_threads)
    device = resolve_device(run_cfg.device)
    envs = pz_faultyrobots.make_batched(env_cfg.env_id, num_envs=env_cfg.n_envs, backend="warp", device=str(device),
                                        **env_cfg.make_kwargs())
    venv = _DeviceVenv(envs)
    try:
        if meta is not None:
            check_spaces(meta, venv)
            learner = module.load_learner(run_cfg.resume, device=str(device))
            learner.apply_config(algo_cfg)
        else:
            cls = {"mappo": "MAPPO", "happo": "HAPPO", "hatrpo": "HATRPO"}[algo_name]
            learner = getattr(module, cls)(algo_cfg, spec_of(envs), seed=run_cfg.seed, device=str(device))
        loop_steps = -(-run_cfg.total_timesteps // envs.num_envs)
        driver = DeviceRunDriver(algo_name, [algo_cfg, env_cfg, run_cfg], env_cfg, run_cfg, venv,
                                 loop_steps * envs.num_envs, resumed=run_cfg.resume)
        driver.notes.append(f"backend: MuJoCo Warp on {device} ({envs.num_envs} copies; evaluations on C MuJoCo)")
    except BaseException:
        envs.close()
        raise
    try:
        driver.start(LearnerCheckpointer(learner, run_cfg.save_buffer))
        run_on_device(learner, envs, loop_steps, seed=driver.reset_seed, on_rollout=driver.on_rollout,
                      on_step=driver.on_device_step)
        return driver.finish(updates=learner.updates)
    except BaseException as error:
        driver.fail(error)
        raise
    finally:
        envs.close()
