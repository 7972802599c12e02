"""Training-time machinery shared by the baselines: trainer faults, the monitor callback, evaluation.

* :class:`TrainerFault` — "at global episode N (or env step N), add these faults to every env
  copy": the report's "break the leg at episode 30,000" is ``TrainerFault.parse("episode=30000:dead(leg_1)")``.
* :class:`TrainingMonitor` — an SB3 callback that counts episodes across copies, writes
  ``episodes.csv`` and ``charts/*`` to TensorBoard, shows a progress bar (steps/s, recent return),
  fires trainer faults, evaluates and checkpoints periodically.
* :func:`evaluate` — deterministic episodes of a model under given fault conditions.

Counting: ``global_step`` is SB3's ``num_timesteps`` (one per slot per env step, so 4 copies of
a 4-agent env advance it by 16 per step); ``episode`` counts finished episodes of env copies
(all agents of a copy end together in this package's envs).
"""

from __future__ import annotations

import collections
import dataclasses
import time

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from baselines.common.run import EPISODE_COLUMNS, EVAL_COLUMNS, CsvLog, save_checkpoint
from pz_faultyrobots.faults import Fault, parse_faults

TRIGGERS = ("episode", "step")


@dataclasses.dataclass(frozen=True)
class TrainerFault:
    """Faults added to every env copy once the global ``trigger`` counter reaches ``at``."""

    trigger: str
    at: int
    faults: tuple[Fault, ...]

    def __post_init__(self):
        if self.trigger not in TRIGGERS:
            raise ValueError(f"Unknown trainer fault trigger {self.trigger!r}; valid: {', '.join(TRIGGERS)}")
        if self.at < 0:
            raise ValueError(f"trainer fault count must be >= 0, got {self.at}")
        object.__setattr__(self, "faults", parse_faults(self.faults))
        if not self.faults:
            raise ValueError("a trainer fault needs at least one fault")

    @classmethod
    def parse(cls, text: str) -> TrainerFault:
        """``'episode=30000:dead(leg_1)'`` or ``'step=100000:weak(leg_2, magnitude=0.5);dead(leg_3)'``."""
        head, sep, body = text.partition(":")
        trigger, eq, count = head.partition("=")
        if not sep or not eq:
            raise ValueError(f"Cannot parse trainer fault {text!r}; expected 'episode=N:FAULT[;FAULT]' or 'step=N:...'")
        try:
            at = int(count)
        except ValueError:
            raise ValueError(f"trainer fault {text!r}: {count!r} is not a whole number") from None
        return cls(trigger.strip(), at, tuple(f for f in body.split(";") if f.strip()))

    def __str__(self) -> str:
        return f"{self.trigger}={self.at}:" + ";".join(str(f) for f in self.faults)

    def due(self, step: int, episode: int) -> bool:
        return (step if self.trigger == "step" else episode) >= self.at


def parse_conditions(texts) -> list[tuple[str, tuple[Fault, ...]]]:
    """Evaluation conditions: each text a ';'-separated fault list, or 'none' (healthy)."""
    conditions = []
    for text in texts or []:
        faults = () if text.strip().lower() == "none" else parse_faults([f for f in text.split(";") if f.strip()])
        conditions.append((text.strip(), faults))
    return conditions


def evaluate(model, make_venv, conditions, episodes: int, seed: int) -> list[dict]:
    """Mean and spread of the per-episode return (mean over slots) under each fault condition.

    ``make_venv(faults)`` builds a one-copy ``PettingZooVecEnv`` with those faults; actions are
    deterministic. Returns one dict per condition.
    """
    results = []
    for name, faults in conditions:
        venv = make_venv(faults)
        venv.seed(seed)
        obs = venv.reset()
        returns, current = [], np.zeros(venv.num_envs)
        while len(returns) < episodes:
            actions, _ = model.predict(obs, deterministic=True)
            obs, rewards, dones, _ = venv.step(actions)
            current += rewards
            if dones.all():
                returns.append(float(current.mean()))
                current[:] = 0.0
        venv.close()
        results.append({"condition": name, "mean_return": float(np.mean(returns)),
                        "std_return": float(np.std(returns)), "episodes": len(returns)})
    return results


class TrainingMonitor(BaseCallback):
    """Counts, logs, fires trainer faults, evaluates and checkpoints during ``model.learn``."""

    def __init__(
        self,
        run_dir: str,
        n_agents: int,
        base_faults: tuple[Fault, ...],
        trainer_faults: list[TrainerFault],
        evaluator=None,
        eval_every: int = 0,
        checkpoint_every: int = 0,
        progress: bool = True,
        start_episode: int = 0,
        step_scale: int = 1,
        team=None,
        joint_infos=None,
    ):
        super().__init__()
        self.step_scale = step_scale  # slots per slot of this model (independent learners)
        self.team = team  # what is evaluated and checkpointed, if not the model itself
        # Independent learners: this model sees one agent's slots; faults are read from all of them.
        self.joint_infos = joint_infos
        self.run_dir = run_dir
        self.n_agents = n_agents
        self.base_faults = tuple(base_faults)
        self.pending = sorted(trainer_faults, key=lambda f: (f.trigger, f.at))
        self.fired: list[TrainerFault] = []
        self.evaluator = evaluator
        self.eval_every = eval_every
        self.checkpoint_every = checkpoint_every
        self.progress = progress
        self.episode = start_episode
        self.recent = collections.deque(maxlen=20)
        self._bar = None

    # -- counters --------------------------------------------------------------------------
    @property
    def global_step(self) -> int:
        """Env steps of every slot so far (SB3's ``num_timesteps`` of all models together)."""
        return int(self.num_timesteps) * self.step_scale

    @property
    def policy(self):
        return self.team if self.team is not None else self.model

    @property
    def counters(self) -> dict:
        return {"global_step": self.global_step, "episode": int(self.episode),
                "trainer_faults": [str(f) for f in self.fired]}

    def current_faults(self) -> tuple[Fault, ...]:
        """The env faults in force now: the env's own plus every trainer fault fired so far."""
        return self.base_faults + tuple(f for t in self.fired for f in t.faults)

    # -- SB3 hooks -------------------------------------------------------------------------
    def _on_training_start(self) -> None:
        import os

        self.episodes_csv = CsvLog(os.path.join(self.run_dir, "episodes.csv"), EPISODE_COLUMNS)
        self.eval_csv = CsvLog(os.path.join(self.run_dir, "evaluations.csv"), EVAL_COLUMNS)
        self.n_copies = self.training_env.num_envs // self.n_agents
        self._start_time, self._start_step = time.time(), self.global_step
        self._next_eval = self._next_after(self.eval_every)
        self._next_checkpoint = self._next_after(self.checkpoint_every)
        self._fire_due()
        if self.progress:
            from tqdm.auto import tqdm

            total = self.locals.get("total_timesteps", self.model._total_timesteps) * self.step_scale
            # mininterval: a terminal, not a log, is refreshed often; disable=None: off when not a TTY
            self._bar = tqdm(total=total, initial=self.global_step, unit="step", dynamic_ncols=True,
                             mininterval=0.5, disable=None)

    def _next_after(self, every: int) -> int | None:
        return None if not every else (self.global_step // every + 1) * every

    def _on_step(self) -> bool:
        dones, infos = self.locals["dones"], self.locals["infos"]
        n = self.n_agents
        for copy in range(self.n_copies):
            first = copy * n
            if not dones[first]:
                continue
            self.episode += 1
            slots = infos[first:first + n]
            returns = [i["episode"]["r"] for i in slots if "episode" in i]
            lengths = [i["episode"]["l"] for i in slots if "episode" in i]
            ep_return = float(np.mean(returns)) if returns else float("nan")
            if self.joint_infos is not None:
                infos_all, n_all = self.joint_infos()
                slots = infos_all[copy * n_all:(copy + 1) * n_all]
            fault_active = any(np.any(i.get("fault_mask", 0)) for i in slots)
            self.recent.append(ep_return)
            self.episodes_csv.write(
                global_step=self.global_step, episode=self.episode, copy=copy, **{"return": ep_return},
                length=int(max(lengths)) if lengths else 0, fault_active=int(fault_active),
                trainer_faults="|".join(str(f) for f in self.fired), time=round(time.time() - self._start_time, 3),
            )
            self.logger.record("charts/episodic_return", ep_return)
            self.logger.record("charts/episodes", self.episode)
            self.logger.record("charts/fault_active", int(fault_active))
        self._fire_due()
        if self._next_eval is not None and self.global_step >= self._next_eval:
            self.run_evaluation()
            self._next_eval = self._next_after(self.eval_every)
        if self._next_checkpoint is not None and self.global_step >= self._next_checkpoint:
            save_checkpoint(self.policy, self.run_dir, self.counters, f"step_{self.global_step}")
            self._next_checkpoint = self._next_after(self.checkpoint_every)
        if self._bar is not None:
            self._bar.n = self.global_step
            elapsed = max(time.time() - self._start_time, 1e-9)
            recent = np.nanmean(self.recent) if self.recent else float("nan")
            self._bar.set_postfix_str(
                f"steps/s {(self.global_step - self._start_step) / elapsed:,.0f}  return {recent:.2f}  ep {self.episode}",
                refresh=False,
            )
            self._bar.update(0)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()

    # -- actions -----------------------------------------------------------------------------
    def _fire_due(self) -> None:
        due = [f for f in self.pending if f.due(self.global_step, self.episode)]
        if not due:
            return
        for fault in due:
            self.pending.remove(fault)
            self.fired.append(fault)
        schedule = [str(f) for f in self.current_faults()]
        self.training_env.env_method("set_faults", schedule)
        self.logger.record("charts/trainer_faults", len(self.fired))

    def run_evaluation(self) -> list[dict]:
        """Evaluate now under the current faults and every listed condition; log and return."""
        if self.evaluator is None:
            return []
        results = self.evaluator(self.policy, self.current_faults())
        for result in results:
            self.eval_csv.write(global_step=self.global_step, episode=self.episode, **result)
            self.logger.record(f"eval/{result['condition']}", result["mean_return"])
        return results
