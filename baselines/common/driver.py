"""The run driver: what every training run has, whatever the learner.

One :class:`RunDriver` per run owns the run directory (:mod:`baselines.common.run`), the counters,
the trainer faults, evaluation under fault conditions, checkpoints that resume exactly, the
episode log (``episodes.csv`` and TensorBoard), the progress bar and the summary. Learners plug
in through two small pieces:

* a :class:`Checkpointer` — how to save the learner (``save(path)``), its random streams
  (``rng_state()``/``set_rng_state()``) and the policy evaluation acts with
  (``predict(slot_obs, deterministic)``);
* one call of :meth:`RunDriver.on_step` after every env step of all copies, with the slot
  rewards, dones and infos (and the learner's losses, if it made an update). Our learners'
  loop calls it directly (:func:`~baselines.common.loop.run_learner`); SB3 learners
  through :class:`DriverCallback`, an SB3 callback, and their own ``train/`` logs reach the same
  TensorBoard file through :class:`DriverOutput`.

**Counting.** ``env_step`` counts env steps of all copies together: one per copy per step, in
which every agent of the copy acts (4 copies stepping once make 4 env steps). ``slot_step``
counts (copy, agent) slots: SB3's ``num_timesteps`` in shared mode. Every CSV, TensorBoard tag,
trainer fault (``step=N``), evaluation and checkpoint interval uses env steps; ``episode`` counts
finished episodes of all copies.

**Episodes.** A copy's episode ends when its last agent is done (the slot VecEnv then resets it
and marks every slot's info with ``reset_info``); its return is the mean over the slots of their
summed rewards — for soccer twos, over the learner team's (blue) players, with per-role returns,
goals for and against and the result (+1 win, 0 draw, −1 loss) beside it, since the role rewards
cancel in a mean (striker −0.001, goalie +0.001 a step).

**Resume.** A checkpoint is one zip (:mod:`baselines.common.checkpoint`): the learner's file
with the run's configs, counters and fired trainer faults, and the resume state (torch, numpy and
Python random states, each env copy's random streams and episode count, the learner's own
streams) inside it, renamed into place once whole. Resuming restores all of them before the
first reset, so a run resumed from a checkpoint taken at an episode boundary of every copy (as
the final checkpoint of a run of whole episodes is) continues exactly as the run would have.
From a checkpoint in the middle of an episode, every copy starts a new episode.
"""

from __future__ import annotations

import collections
import os
import random
import time

import numpy as np
import torch

from baselines.common.checkpoint import read_checkpoint, read_resume, write_checkpoint
from baselines.common.config import to_dict
from baselines.common.run import EPISODE_COLUMNS, EVAL_COLUMNS, FAULT_COLUMNS, REWARD_TERMS, TEAM_COLUMNS, CsvLog, \
    make_run_dir, write_json
from baselines.common.training import (SB3_LEARNERS, TrainerFault, check_faults, evaluate, learner_slots,
                                       parse_conditions)
from pz_faultyrobots.faults import parse_faults

#: Env steps between two writes of the learners' averaged losses (``train/``) to TensorBoard.
LOSS_LOG_EVERY = 1_000
#: Errors of a run that stopped on its input after it began stepping: memory its sizes asked for
#: that the machine did not have (the up-front estimate is a lower bound). Before its first
#: checkpoint such a run leaves no directory; any other failure keeps its directory and its
#: FAILED summary (values are checked before the first step, so a later ValueError is no typing
#: mistake, and its logs are what finds the cause).
USER_ERRORS = (MemoryError,)


def _check_faults(env_cfg, trainer_faults, conditions, in_force) -> None:
    """The trainer faults still to fire and the evaluation conditions, resolved against a probe of
    the env before the run directory exists (a target the env lacks is refused now, not when the
    fault fires after hours of training)."""
    if not trainer_faults and not conditions:
        return
    import pz_faultyrobots

    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    try:
        check_faults(env, [str(f) for f in in_force], trainer_faults, conditions)
    finally:
        env.close()


class Checkpointer:
    """How the driver saves, restores and evaluates one learner (see the module docstring)."""

    def save(self, path: str) -> None:
        raise NotImplementedError

    def rng_state(self) -> dict:
        return {}

    def set_rng_state(self, state: dict) -> None:
        """Restore :meth:`rng_state` (nothing by default)."""

    @property
    def policy(self):
        """What evaluation acts with: ``predict(slot_obs, deterministic=True) -> (actions, _)``."""
        raise NotImplementedError


def global_rng_state() -> dict:
    """torch's, numpy's global and Python's random states (SB3 draws from all three)."""
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_global_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


class RunDriver:
    """One training run: see the module docstring.

    :param algo: the algorithm's name (``ppo``, ``maddpg``...), for the run directory.
    :param configs: every config in force (algorithm, env, run, self-play), recorded in
        ``config.json``.
    :param venv: the slot ``PettingZooVecEnv`` the learner steps (for faults and resume states).
    :param planned_env_steps: env steps this run will take (whole rollouts), for the progress bar.
    :param resumed: the checkpoint this run continues from (``""``: a new run).
    """

    def __init__(self, algo: str, configs: list, env_cfg, run_cfg, venv, planned_env_steps: int,
                 resumed: str = ""):
        self.algo, self.env_cfg, self.run_cfg, self.venv = algo, env_cfg, run_cfg, venv
        self.agents = list(venv.layout.agents)
        self.n_copies, self.n_agents = venv.n_copies, venv.n_agents
        self.team = learner_slots(self.agents) is not None
        self.notes: list[str] = []  # extra summary lines (self-play pool, replay buffer)
        counters = read_checkpoint(resumed)["counters"] if resumed else {}
        self.configs = to_dict(*configs)
        self.resumed = resumed
        if "env_step" in counters:
            self.env_step = int(counters["env_step"])
        else:  # checkpoints of version 0.1 counted slot steps
            self.env_step = int(counters.get("global_step", 0)) // self.n_agents
        self.start_env_step = self.env_step
        self.slot_step = int(counters.get("slot_step", self.env_step * self.n_agents))
        self.start_episode = self.episode = int(counters.get("episode", 0))
        self.planned = int(planned_env_steps)

        # Trainer faults: those fired before a resume stay in force (unless the run config says
        # otherwise), whether or not the command line repeats them.
        in_force = [TrainerFault.parse(t) for t in run_cfg.trainer_faults]
        fired_texts = list(counters.get("trainer_faults", []))
        self.fired: list[tuple[TrainerFault, int, int]] = []
        if run_cfg.keep_fired_faults:
            for text, at_step, at_episode in counters.get("fired_at", [[t, 0, 0] for t in fired_texts]):
                self.fired.append((TrainerFault.parse(text), int(at_step), int(at_episode)))
        self.carried = [str(f) for f, _, _ in self.fired]
        # A fault that fired before the resume never fires again: it stays, or it was repaired.
        self.repaired = [t for t in fired_texts if t not in self.carried]
        self.pending = sorted((t for t in in_force if str(t) not in fired_texts), key=lambda f: (f.trigger, f.at))
        self.base_faults = parse_faults(env_cfg.make_kwargs().get("faults"))
        self.conditions = [("current", None)] + parse_conditions(run_cfg.eval_faults)
        _check_faults(env_cfg, [str(t) for t in self.pending], run_cfg.eval_faults, self.current_faults())

        self.run_dir = make_run_dir(run_cfg.runs_dir, env_cfg.env_id, algo, run_cfg.seed, run_cfg.run_name)
        self.stepped = False  # whether an env step was accounted: a run that never stepped leaves no directory
        self.checkpointed = False  # whether a checkpoint was written
        write_json(os.path.join(self.run_dir, "config.json"), {
            "algo": algo, **self.configs, "resumed_from": resumed, "resumed_counters": counters,
            "agents": self.agents, "n_copies": self.n_copies,
        })
        columns = EPISODE_COLUMNS + (TEAM_COLUMNS if self.team else ())
        self.episodes_csv = CsvLog(os.path.join(self.run_dir, "episodes.csv"), columns)
        self.eval_csv = CsvLog(os.path.join(self.run_dir, "evaluations.csv"),
                               EVAL_COLUMNS + (("win_rate", "goals_for", "goals_against") if self.team else ()))
        self.faults_csv = CsvLog(os.path.join(self.run_dir, "trainer_faults.csv"), FAULT_COLUMNS)
        for fault, at_step, at_episode in self.fired:
            self.faults_csv.write(env_step=at_step, episode=at_episode, fault=str(fault))
        self.writer = _summary_writer(self.run_dir)

        # Per-step bookkeeping: running returns per slot, lengths per copy.
        self._returns = np.zeros((self.n_copies, self.n_agents))
        self._lengths = np.zeros(self.n_copies, dtype=int)
        self._recent = collections.deque(maxlen=20)
        self._losses: dict[str, list[float]] = collections.defaultdict(list)
        self._next_loss_log = self.env_step + LOSS_LOG_EVERY
        self._roles = {}
        if self.team:
            self._learner_slots = learner_slots(self.agents)
            for role in ("striker", "goalie"):
                slots = [i for i in self._learner_slots if self.agents[i].endswith("_" + role)]
                if slots:
                    self._roles[role] = slots[0]
        else:
            self._learner_slots = list(range(self.n_agents))
        # Soccer: each reward term summed over the episode and the learner's players, per copy.
        self._terms = np.zeros((self.n_copies, len(REWARD_TERMS)))
        self.checkpointer: Checkpointer | None = None
        #: Called after every accounted step (e.g. self-play's snapshots and draws).
        self.step_hooks: list = []
        #: fault-aware training (``fault_pool``): each copy's episodes draw conditions of a suite split
        from baselines.common.faultspec import FaultPool

        self.pool = FaultPool(run_cfg.fault_pool, run_cfg.seed) if run_cfg.fault_pool else None
        self._pool_next = [0] * self.n_copies
        #: Called with each finished episode's row of ``episodes.csv`` (e.g. self-play's Elo).
        self.episode_hooks: list = []
        self.results: list[dict] = []
        self.final_checkpoint = ""
        self._bar = None

    # -- set-up ----------------------------------------------------------------------------
    def start(self, checkpointer: Checkpointer) -> None:
        """Apply the faults in force, seed the copies (or restore them), start the clock."""
        self.checkpointer = checkpointer
        self._apply_faults()
        resume = read_resume(self.resumed) if self.resumed else {}
        if resume:
            self.venv._reset_seeds()  # loading an SB3 model seeds the copies: the restored streams apply instead
            set_global_rng_state(resume["global"])
            checkpointer.set_rng_state(resume.get("learner", {}))
            for c, state in enumerate(resume.get("envs", [])[:self.n_copies]):
                self.venv.env_method("set_resume_state", state, indices=[c * self.n_agents])
        else:
            self.venv.seed(self.run_cfg.seed)
        if self.pool is not None:  # each copy's next reset starts the episode after the one it counts
            episodes = self.venv.get_attr("episode", indices=[c * self.n_agents for c in range(self.n_copies)])
            self._pool_next = [int(e) + 1 for e in episodes]
            self._apply_faults()
        self._fire_due()
        self._start_time = time.time()
        self._next_eval = self._next_after(self.run_cfg.eval_every)
        self._next_checkpoint = self._next_after(self.run_cfg.checkpoint_every)
        if self.run_cfg.progress:
            from tqdm.auto import tqdm

            # disable=None: off when not a TTY; mininterval: a terminal is refreshed often
            self._bar = tqdm(total=self.planned, unit="env step", dynamic_ncols=True, mininterval=0.5, disable=None)
            if self._bar.disable:
                self._bar = None

    def _next_after(self, every: int) -> int | None:
        return None if not every else (self.env_step // every + 1) * every

    # -- every step ------------------------------------------------------------------------
    def on_step(self, rewards, dones, infos, losses: dict | None = None) -> None:
        """Account one env step of every copy (slot arrays, copy-major) and act on what is due."""
        self.stepped = True
        self.env_step += self.n_copies
        self.slot_step += self.n_copies * self.n_agents
        self._returns += np.asarray(rewards, dtype=np.float64).reshape(self.n_copies, self.n_agents)
        self._lengths += 1
        n = self.n_agents
        batched = hasattr(infos, "values")  # a batched env's SlotInfos: arrays instead of dicts
        if self.team:  # one array of every copy's learner slots' terms
            slots = self._learner_slots
            if batched:
                zeros = np.zeros((self.n_copies, n))
                values = [infos.values(term) for term in REWARD_TERMS]
                parts = np.stack([zeros if v is None else v for v in values], axis=-1)[:, slots]
                self._terms += parts.sum(axis=1)
            else:
                parts = [[infos[c * n + i].get(term, 0.0) for term in REWARD_TERMS] for c in range(self.n_copies)
                         for i in slots]
                self._terms += np.reshape(parts, (self.n_copies, len(slots), len(REWARD_TERMS))).sum(axis=1)
        ended = infos.ended.tolist() if batched else [c for c in range(self.n_copies) if "reset_info" in infos[c * n]]
        for c in ended:
            self._end_episode(c, infos[c * n:(c + 1) * n])
            if self.pool is not None:  # the copy is in its next episode: the pool's window moves on
                self._pool_next[c] += 1
                self._pool_set(c)
        if losses:
            for key, value in losses.items():
                self._losses[key].append(value)
            if self.env_step >= self._next_loss_log:
                for key, values in self._losses.items():
                    self.writer.add_scalar(key, float(np.mean(values)), self.env_step)
                self._losses.clear()
                self._next_loss_log = self.env_step + LOSS_LOG_EVERY
        self._fire_due()
        for hook in self.step_hooks:
            hook()
        self._evaluate_and_checkpoint_due()
        if self._bar is not None:
            self._bar.n = min(self.env_step - self.start_env_step, self.planned)
            recent = np.mean(self._recent) if self._recent else float("nan")
            self._bar.set_postfix_str(f"env steps/s {self.sps:,.0f}  return {recent:.3f}  ep {self.episode}",
                                      refresh=False)
            self._bar.update(0)

    def _evaluate_and_checkpoint_due(self) -> None:
        """The periodic evaluation and checkpoint, when this env step reached them."""
        if self._next_eval is not None and self.env_step >= self._next_eval:
            self.run_evaluation()
            self._next_eval = self._next_after(self.run_cfg.eval_every)
        if self._next_checkpoint is not None and self.env_step >= self._next_checkpoint:
            self.checkpoint(f"step_{self.env_step}")
            self._next_checkpoint = self._next_after(self.run_cfg.checkpoint_every)

    @property
    def sps(self) -> float:
        """Env steps per second of this run so far."""
        return (self.env_step - self.start_env_step) / max(time.time() - self._start_time, 1e-9)

    def _end_episode(self, c: int, slots: list[dict]) -> None:
        self.episode += 1
        returns = self._returns[c]
        episode_return = float(returns[self._learner_slots].mean())
        fault_active = any(np.any(info.get("fault_mask", 0)) for info in slots)
        row = dict(env_step=self.env_step, slot_step=self.slot_step, episode=self.episode, copy=c,
                   length=int(self._lengths[c]), fault_active=int(fault_active),
                   trainer_faults="|".join(str(f) for f, _, _ in self.fired),
                   time=round(time.time() - self._start_time, 3), **{"return": episode_return})
        w, step = self.writer, self.env_step
        w.add_scalar("charts/episodic_return", episode_return, step)
        w.add_scalar("charts/episodic_length", row["length"], step)
        w.add_scalar("charts/episodes", self.episode, step)
        w.add_scalar("charts/fault_active", int(fault_active), step)
        w.add_scalar("charts/SPS", self.sps, step)
        if self.team:
            first = slots[self._learner_slots[0]]
            goals_for, goals_against = float(first.get("score_own", 0)), float(first.get("score_opponent", 0))
            result = int(np.sign(goals_for - goals_against))
            others = [i for i in range(self.n_agents) if i not in self._learner_slots]
            row.update(return_striker=float(returns[self._roles["striker"]]) if "striker" in self._roles else "",
                       return_goalie=float(returns[self._roles["goalie"]]) if "goalie" in self._roles else "",
                       return_purple=float(returns[others].mean()) if others else "",
                       goals_for=goals_for, goals_against=goals_against, result=result)
            for term, total in zip(REWARD_TERMS, self._terms[c] / len(self._learner_slots)):
                row[term] = float(total)
                w.add_scalar(f"charts/{term}", float(total), step)
            self._terms[c] = 0.0
            for role in self._roles:
                w.add_scalar(f"charts/return_{role}", row[f"return_{role}"], step)
            if others:
                w.add_scalar("charts/return_purple", row["return_purple"], step)
            w.add_scalar("charts/goals_for", goals_for, step)
            w.add_scalar("charts/goals_against", goals_against, step)
            w.add_scalar("charts/result", result, step)
        self.episodes_csv.write(**row)
        for hook in self.episode_hooks:
            hook(row)
        self._recent.append(episode_return)
        self._returns[c] = 0.0
        self._lengths[c] = 0

    # -- faults ----------------------------------------------------------------------------
    def track_elo(self, pool) -> None:
        """Rate every finished game against the self-play ``pool``'s opponent: ``self_play/elo``;
        games against the unrated built-in teams log their result (+1/0/−1) as
        ``self_play/result_vs_random`` and ``self_play/result_vs_scripted``."""
        from baselines.common.selfplay import BUILT_IN_OPPONENTS

        def rate(row):
            if pool.current in BUILT_IN_OPPONENTS:
                self.writer.add_scalar(f"self_play/result_vs_{pool.current}", row["result"], row["env_step"])
            self.writer.add_scalar("self_play/elo", pool.record(row["result"]), row["env_step"])

        self.episode_hooks.append(rate)

    def current_faults(self):
        """The env faults in force now: the env's own plus every trainer fault fired so far."""
        return self.base_faults + tuple(f for t, _, _ in self.fired for f in t.faults)

    def _apply_faults(self) -> None:
        faults = [str(f) for f in self.current_faults()]
        if self.pool is None:
            self.venv.env_method("set_faults", faults)
            return
        for c in range(self.n_copies):
            self._pool_set(c, faults)

    def _pool_set(self, c: int, faults: list | None = None) -> None:
        """Copy ``c``'s schedule: the faults in force and its fault pool's next two episodes."""
        faults = [str(f) for f in self.current_faults()] if faults is None else faults
        self.venv.env_method("set_faults", faults + self.pool.schedule(c, self._pool_next[c]),
                             indices=[c * self.n_agents])

    def _fire_due(self) -> None:
        due = [t for t in self.pending if t.due(self.env_step, self.episode)]
        if not due:
            return
        for fault in due:
            self.pending.remove(fault)
            self.fired.append((fault, self.env_step, self.episode))
            self.faults_csv.write(env_step=self.env_step, episode=self.episode, fault=str(fault))
        self._apply_faults()
        self.writer.add_scalar("charts/trainer_faults", len(self.fired), self.env_step)

    # -- evaluation and checkpoints --------------------------------------------------------
    def run_evaluation(self) -> list[dict]:
        """Evaluate now under the current faults and every listed condition; log and return."""
        from baselines.common.venvs import make_venv

        named = [(name, self.current_faults() if faults is None else faults) for name, faults in self.conditions]
        self.results = evaluate(
            self.checkpointer.policy, lambda f: make_venv(self.env_cfg, f, n_envs=1, processes=False, monitor=False,
                                                          agents=self.agents if self.team else None,
                                                          opponents=self._eval_opponents()),
            named, self.run_cfg.eval_episodes, self.run_cfg.seed + 10_000)
        for result in self.results:
            row = {k: result[k] for k in self.eval_csv.columns if k in result}
            if "returns" in row:  # each episode's return, space-separated (marl-eval's per-episode lists)
                row["returns"] = " ".join(repr(float(r)) for r in row["returns"])
            self.eval_csv.write(env_step=self.env_step, episode=self.episode, **row)
            self.writer.add_scalar(f"eval/{result['condition']}/mean_return", result["mean_return"], self.env_step)
            if "win_rate" in result:
                self.writer.add_scalar(f"eval/{result['condition']}/win_rate", result["win_rate"], self.env_step)
        return self.results

    def _eval_opponents(self):
        """Evaluation of a team that trained against others (self-play) plays the random team."""
        if not self.team or len(self.agents) == len(self.venv.get_attr("possible_agents", [0])[0]):
            return None
        return "random"

    @property
    def counters(self) -> dict:
        return {"env_step": self.env_step, "slot_step": self.slot_step, "episode": self.episode,
                "trainer_faults": [str(f) for f, _, _ in self.fired],
                "fired_at": [[str(f), s, e] for f, s, e in self.fired]}

    def checkpoint(self, name: str) -> str:
        """Save the learner with its configs, counters and everything a resume restores, as one
        file renamed into place once whole; return its path."""
        n = self.n_agents
        envs = self.venv.env_method("get_resume_state", indices=[c * n for c in range(self.n_copies)])
        resume = {"global": global_rng_state(), "learner": self.checkpointer.rng_state(), "envs": envs}
        meta = {"algo": self.algo, "configs": self.configs, "agents": self.agents, "counters": self.counters,
                "spaces": space_shapes(self.venv)}
        path = write_checkpoint(os.path.join(self.run_dir, "checkpoints", f"{name}.zip"), self.checkpointer.save,
                                meta, resume)
        self.checkpointed = True
        return path

    # -- the end ---------------------------------------------------------------------------
    def finish(self, updates: int | None = None) -> str:
        """Final checkpoint, final evaluation, learning curve and summary; return the run dir."""
        if self._bar is not None:
            self._bar.close()
        elapsed = time.time() - self._start_time
        self.final_checkpoint = self.checkpoint("final")
        self.run_evaluation()
        self._write_summary(elapsed, updates)
        return self.run_dir

    def fail(self, error: BaseException) -> None:
        """Write the summary of a run that stopped with ``error`` (the caller re-raises it); a run
        that never took a step (its config, its env or its resume failed) leaves no directory."""
        if self._bar is not None:
            self._bar.close()
        if not self.stepped or (not self.checkpointed and isinstance(error, USER_ERRORS)):
            self.discard()
            return
        self._write_summary(time.time() - getattr(self, "_start_time", time.time()), None,
                            failure=f"{type(error).__name__}: {error}")

    def discard(self) -> None:
        """Remove the run directory (a run that never started)."""
        import shutil

        self.writer.close()
        shutil.rmtree(self.run_dir, ignore_errors=True)

    def _write_summary(self, elapsed: float, updates: int | None, failure: str = "") -> None:
        from baselines.common.plots import default_metric, learning_curve

        self.writer.flush()
        plot = "none (no finished episode)"
        if self.episode > self.start_episode:
            try:
                plot = learning_curve([self.run_dir], os.path.join(self.run_dir, "learning_curve.png"),
                                      metric=default_metric([self.run_dir]))
            except ValueError as error:  # no episode in this run's CSV
                plot = f"none ({error})"
        steps = self.env_step - self.start_env_step
        lines = [f"run: {self.run_dir}"]
        if failure:
            lines.append(f"FAILED: {failure}")
        lines += [
            f"algo: {self.algo}{f' ({self.run_cfg.mode})' if self.algo in SB3_LEARNERS else ''}, "
            f"env: {self.env_cfg.env_id} {self.env_cfg.make_kwargs()}",
            f"env steps: {self.env_step} (this run: {steps}; slot steps: {self.slot_step}; "
            f"{self.n_copies} {'copy' if self.n_copies == 1 else 'copies'} x {self.n_agents} "
            f"{'slot' if self.n_agents == 1 else 'slots'}), episodes: {self.episode}, "
            f"wall time: {elapsed:.1f} s, env steps/s: {steps / max(elapsed, 1e-9):.0f}",
        ]
        if updates is not None:
            lines.append(f"gradient updates: {updates}")
        fired = ", ".join(f"{f} (env step {s}, episode {e})" for f, s, e in self.fired) or "none"
        lines.append(f"trainer faults fired: {fired}")
        if self.carried:
            lines.append(f"carried over from {self.resumed}: {', '.join(self.carried)}")
        if self.repaired:
            lines.append(f"repaired on resume (--no-keep-fired-faults): {', '.join(self.repaired)}")
        lines += self.notes
        for r in self.results:
            line = f"eval [{r['condition']}]: {r['mean_return']:.3f} ± {r['std_return']:.3f} over {r['episodes']} episodes"
            if "win_rate" in r:
                line += (f"; won {r['wins']}, drew {r['draws']}, lost {r['losses']}; "
                         f"goals {r['goals_for']:.0f}:{r['goals_against']:.0f}")
            lines.append(line)
        lines += [f"checkpoint: {self.final_checkpoint or 'none'}", f"learning curve: {plot}"]
        with open(os.path.join(self.run_dir, "summary.txt"), "w") as f:
            f.write("\n".join(lines) + "\n")
        self.writer.close()


def space_shapes(venv) -> dict:
    """The slots and their spaces' shapes, which a checkpoint must fit."""
    return {"agents": list(venv.layout.agents), "obs_shape": list(venv.observation_space.shape),
            "action_shape": list(venv.action_space.shape)}


def _summary_writer(run_dir: str):
    """TensorBoard's writer for the run directory (a no-op stand-in without tensorboard)."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return _NoWriter()
    return SummaryWriter(run_dir)


class _NoWriter:
    def add_scalar(self, *args, **kwargs):
        pass

    def flush(self):
        pass

    def close(self):
        pass


# -- SB3 learners ----------------------------------------------------------------------------
def sb3_callback(driver: RunDriver, joint_result=None):
    """An SB3 callback that hands every step to ``driver`` (``joint_result()``: the joint slot
    VecEnv's last ``(obs, rewards, dones, infos)``, for independent learners, whose own model
    sees only its agent's slots)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class DriverCallback(BaseCallback):
        def _on_step(self) -> bool:
            if joint_result is None:
                rewards, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
            else:
                _, rewards, dones, infos = joint_result()
            driver.on_step(rewards, dones, infos)
            return True

    return DriverCallback()


def sb3_logger(driver: RunDriver, agent: int | None = None):
    """An SB3 ``Logger`` whose records (``train/``, ``rollout/``, ``time/``) go to the driver's
    TensorBoard file at the driver's env step, so every learner's curves share one x axis
    (``agent``: an independent learner's model, whose tags become ``train/agent_<i>/...``)."""
    from stable_baselines3.common.logger import KVWriter, Logger

    class DriverOutput(KVWriter):
        def write(self, key_values, key_excluded, step=0):
            for key, value in key_values.items():
                excluded = key_excluded.get(key) or ()
                if "tensorboard" in excluded or isinstance(value, str):
                    continue
                if agent is not None and "/" in key:
                    group, name = key.split("/", 1)
                    key = f"{group}/agent_{agent}/{name}"
                if isinstance(value, (int, float, np.floating, np.integer)):
                    driver.writer.add_scalar(key, float(value), driver.env_step)

        def close(self):
            pass

    return Logger(folder=driver.run_dir, output_formats=[DriverOutput()])
