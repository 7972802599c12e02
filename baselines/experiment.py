"""Report 001's experiments as one command each: ``python -m baselines experiment NAME``.

Each experiment is a grid of *trials* — one (algorithm, condition, seed) each, an ordinary run
directory of the run driver — run on **Ray Tune** (local by default, one CPU and one torch thread
per trial; a cluster with ``--address``; each trial handed out as soon as the trial it continues
is done), or with ``--backend warp`` on a GPU (each trial's MuJoCo Warp copies and learner on
``--device``). The experiments (faulty ant ``PAPER_R2``, 4x2 unless named; a budget gives ``T``
env steps, fault times ``N`` and a transfer length ``L``):

* ``malfunction`` — trained healthy, then ``dead(leg)`` from env step ``N`` on, to ``T``, for the
  front-left leg (``leg_1``) and the back-left leg (``leg_2``) and every ``N`` of the budget; beside
  it the healthy run itself and the same learner trained ``T`` steps with the leg dead from the
  start. The faulty phase continues from the healthy run's checkpoint at ``N`` (learner, replay
  buffer, random streams), so one healthy run serves every leg and fault time.
* ``rewards`` — the healthy run under ``PAPER_R1`` beside ``PAPER_R2`` (report §5.4.1).
* ``transfer`` — from the malfunction run (fault at the last ``N``) continue ``L`` steps with the
  adjacent leg dead and the first leg repaired (after front-left: front-right ``leg_4``; after
  back-left: back-right ``leg_3``), beside the same ``L`` steps from the healthy run's end and from
  scratch (report 001 §5.5).
* ``scaling`` — the healthy run on 2x4, 4x2 and 8x1.
* ``sensors`` (report 001's future work) — like ``malfunction`` at the last ``N``, with
  ``sensor_noise(leg_1)`` and ``sensor_dropout(leg_1)`` instead of a dead motor.

Trials are identified by what they train (learner and its config, env, faults, the trial they
continue from, steps), so experiments share them: the healthy 4x2 R2 run is the pre-training of
``malfunction``, ``transfer`` and ``sensors`` and a run of ``rewards`` and ``scaling``. Every trial
lives in ``<root>/trials/<trial id>/``; each experiment's plan (which trial plays which part) in
``<root>/<experiment>/plan.json``. A trial is done when its ``trial.json`` exists (written after
training and the trial's evaluation rollouts); an interrupted experiment, run again, skips done
trials and continues a killed one from its newest checkpoint (a partial directory is kept as
``<trial id>.part<k>`` and the continuation reads back into it).

``--archive FILE`` (a ``.tar.gz``) carries an experiment between machines or sittings whose disks
are not kept: it is rewritten after every finished trial with the small files of every done trial
(``trial.json``, configuration, CSVs, summary; no checkpoints or TensorBoard events) and the
plans, and read back into the root before anything runs. A trial that continues an archived one
needs its checkpoint, which the archive does not hold: that parent is trained again (seeded, so
exactly as before) before it. An archive holds regular files only, under names inside the root: a
symlink, hard link, device, fifo, absolute or ``..`` member, or a plan or trial record with a value
the command line would refuse (a seed that is not an integer >= 0, an unknown learner, a trial id
that is not one safe file name, a path leaving the root), refuses the whole archive in one line
before anything is unpacked; so does a file that is not a readable ``.tar.gz``.

A command that writes a root holds its lock (``<root>/.lock``, an ``flock`` the kernel drops when
the process ends, however it ends): a second command on the same root says in one line which
process uses it and exits with code 2, or with ``--wait`` waits for it. Each trial's worker holds
the trial's own lock (``<root>/.locks/<id>``) while it trains, and a trial directory is taken for
a killed attempt only by a process holding that lock: no process renames or deletes a trial
another live process runs. ``report`` reads a root without a lock, while an experiment writes it.

After training, every trial evaluates deterministic episodes (:func:`rollouts`) of its final
policy under the faults in force at its end — return, forward distance, control cost actually
applied, the torso's x–y path — and a trial that continues another also evaluates the policy it
started from, before (its parent's faults) and right after the new fault. ``python -m baselines
report <root>/<experiment>`` (:mod:`baselines.report`) turns it all into ``report.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import math
import os
import re
import shutil
import sys
import time

EXPERIMENTS = ("malfunction", "rewards", "transfer", "scaling", "sensors")
ALGOS = ("ppo", "a2c", "maddpg", "mqf", "mqf_qmix", "maac", "mappo", "happo", "hatrpo")
#: report 001's four learners
DEFAULT_ALGOS = ("happo", "hatrpo", "maddpg", "mqf")
#: ten seeds: the fewest on which a paired claim can be decided at all once Holm corrects an
#: experiment's claims (the sign-flip test's smallest p-value is 2 / 2^n: 0.0625 with 5 seeds)
DEFAULT_SEEDS = tuple(range(10))
#: report 001's legs: the malfunctioning one, and the adjacent one of the transfer experiment
MALFUNCTION_LEGS = ("leg_1", "leg_2")
ADJACENT = {"leg_1": "leg_4", "leg_2": "leg_3"}
LEG_NAMES = {"leg_1": "front-left", "leg_2": "back-left", "leg_3": "back-right", "leg_4": "front-right"}
SENSOR_FAULTS = ("sensor_noise", "sensor_dropout")
PARTITIONS = ("2x4", "4x2", "8x1")
#: what a trial record may name (archived plans and records are checked against these)
TRIAL_PARTITIONS = PARTITIONS + ("2x4d",)
PRESETS = ("PAPER_R1", "PAPER_R2")
LEGS = ("leg_1", "leg_2", "leg_3", "leg_4")
#: a trainer fault of a trial (``step=N:FAULT``) and a fault in force (``FAULT``)
_FAULT_TEXT = r"[A-Za-z][A-Za-z0-9_]*\([A-Za-z0-9_,.=+\- ]*\)"
FAULT_AT = re.compile(r"step=\d+:" + _FAULT_TEXT)
FAULT = re.compile(_FAULT_TEXT)
CHECKPOINT = re.compile(r"final|step_\d+")
N_ENVS = 4
EPISODE_STEPS = 100  # PAPER_R1/R2's max_cycles
#: fault times and lengths are whole episodes of all copies: multiples of this many env steps
STEP_UNIT = N_ENVS * EPISODE_STEPS
#: the physics a trial trains on: C MuJoCo (4 copies, one CPU) or MuJoCo Warp (``copies`` copies on
#: a device, ``--device``); the learners that train on the device (baselines.common.device_runner)
BACKENDS = ("mujoco", "warp")
DEVICE_ALGOS = ("mappo", "happo", "hatrpo")
#: the device learners' rollout (HARL's MaMuJoCo ``episode_length``; their configs' ``n_steps``)
DEVICE_ROLLOUT = 200
#: estimated seconds per 1,000 env steps on one core, faulty ant 4x2 (the learning benchmark's
#: runs, two at once on 2 cores); only for the ETA, which corrects itself from finished trials
COST = {"ppo": 1.0, "a2c": 0.9, "maddpg": 3.8, "mqf": 3.3, "mqf_qmix": 3.6, "maac": 5.7, "mappo": 1.0,
        "happo": 0.9, "hatrpo": 2.2}


def _nonnegative_int(value, what: str, low: int = 0) -> int:
    """``value`` if it is an integer (not a bool) of at least ``low``, else a one-line ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{what} must be an integer >= {low}, got {value!r}")
    return value


def check_setup(backend, copies, rollout_steps) -> None:
    """What trains a trial: a backend of :data:`BACKENDS`; on C MuJoCo the experiments' 4 copies
    and the learner's own rollout; on a device 1 to 65,536 copies (``MAX_DEVICE_COPIES``) and a rollout
    of ``rollout_steps`` >= 0 (0: the learner's). A one-line ``ValueError`` otherwise."""
    from baselines.common.config import MAX_DEVICE_COPIES

    if backend not in BACKENDS:
        raise ValueError(f"Unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    _nonnegative_int(copies, "copies", 1)
    _nonnegative_int(rollout_steps, "rollout_steps")
    if backend == "mujoco" and (copies != N_ENVS or rollout_steps):
        raise ValueError(f"C MuJoCo trials train {N_ENVS} copies at the learner's own rollout: copies and "
                         "rollout_steps are the warp backend's")
    if copies > MAX_DEVICE_COPIES:
        raise ValueError(f"copies must be at most {MAX_DEVICE_COPIES}, got {copies}")


def setup_unit(backend: str, copies: int, rollout_steps: int) -> int:
    """The env steps a budget's step counts are multiples of (:class:`Budget`)."""
    return STEP_UNIT if backend == "mujoco" else copies * (rollout_steps or DEVICE_ROLLOUT)


def unit_text(backend: str, copies: int, rollout_steps: int) -> str:
    """What :func:`setup_unit` is, in words."""
    if backend == "mujoco":
        return f"whole episodes of the {N_ENVS} copies"
    return f"one rollout: {rollout_steps or DEVICE_ROLLOUT} steps of the {copies} copies"


@dataclasses.dataclass(frozen=True)
class Budget:
    """How long the trials train. ``steps`` (``T``): env steps of a run from the start, and the
    step a continued run ends at; ``fault_steps`` (``N``): when the malfunction begins;
    ``transfer_steps`` (``L``): the length of a transfer run; ``eval_episodes``: deterministic
    episodes of each evaluation rollout; ``eval_every``: env steps between the trials' matched
    evaluations (0: none, only the end's rollouts). With ``eval_every`` every trial evaluates its
    policy at the same global env steps (multiples of it), under the faults in force, and the
    healthy runs also under each of :data:`HEALTHY_EVAL_FAULTS`: a fault run and its healthy
    continuation from the same checkpoint are compared at equal env steps (issue 33).

    ``backend``, ``copies`` and ``rollout_steps`` say what spends the budget: ``"mujoco"`` (the
    default), the trials' 4 C MuJoCo copies on one CPU each; ``"warp"``, ``copies`` MuJoCo Warp
    copies and the on-policy learner on a device (:data:`DEVICE_ALGOS`), updating every
    ``rollout_steps`` steps of the copies (0: the learner's own ``n_steps``,
    :data:`DEVICE_ROLLOUT`). A device run checkpoints and evaluates at the end of a rollout, so
    there every step count of the budget is a multiple of one rollout of all copies
    (:attr:`unit`); on C MuJoCo it is whole episodes of the 4 copies (:data:`STEP_UNIT`)."""

    name: str
    steps: int
    fault_steps: tuple
    transfer_steps: int
    eval_episodes: int = 10
    eval_every: int = 0
    backend: str = "mujoco"
    copies: int = N_ENVS
    rollout_steps: int = 0

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise ValueError(f"a budget's name must be a string, got {self.name!r}")
        if not isinstance(self.fault_steps, (tuple, list)):
            raise ValueError(f"fault_steps must be a list of env steps, got {self.fault_steps!r}")
        object.__setattr__(self, "fault_steps", tuple(self.fault_steps))
        _nonnegative_int(self.eval_episodes, "eval_episodes", 1)
        _nonnegative_int(self.eval_every, "eval_every")
        check_setup(self.backend, self.copies, self.rollout_steps)
        unit, what = self.unit, self.unit_text
        if self.eval_every and self.eval_every % unit:
            raise ValueError(f"eval_every must be a multiple of {unit} env steps ({what}), got {self.eval_every}")
        for name, value in (("steps", self.steps), ("transfer_steps", self.transfer_steps),
                            *(("fault_steps", n) for n in self.fault_steps)):
            _nonnegative_int(value, name)
            if value < unit or value % unit:
                raise ValueError(f"{name} must be a positive multiple of {unit} env steps ({what}), got {value}")
        if not self.fault_steps or max(self.fault_steps) >= self.steps:
            raise ValueError(f"fault_steps must be non-empty and below steps ({self.steps}), got {self.fault_steps}")

    @property
    def unit(self) -> int:
        """The env steps every step count of the budget is a multiple of (the class docstring)."""
        return setup_unit(self.backend, self.copies, self.rollout_steps)

    @property
    def unit_text(self) -> str:
        return unit_text(self.backend, self.copies, self.rollout_steps)

    @property
    def setup(self) -> dict:
        """The trial fields of this budget's backend (none at the C defaults: their ids as before)."""
        if self.backend == "mujoco":
            return {}
        return {"backend": self.backend, "copies": self.copies, "rollout_steps": self.rollout_steps}

    @classmethod
    def scaled(cls, steps: int, eval_episodes: int = 10, name: str = "custom", eval_every: int = 0,
               backend: str = "mujoco", copies: int = N_ENVS, rollout_steps: int = 0) -> "Budget":
        """``T = steps`` with faults at T/3 and 2T/3 and transfer runs of T/3 (rounded to the
        :attr:`unit`: whole episodes of the copies, or rollouts of a device's copies), the shape of
        the ``cpu`` budget; ``eval_every`` and the backend as given."""
        check_setup(backend, copies, rollout_steps)
        unit = setup_unit(backend, copies, rollout_steps)
        if steps < 3 * unit:
            raise ValueError(f"steps must be at least {3 * unit} (three parts of {unit} env steps: "
                             f"{unit_text(backend, copies, rollout_steps)}), got {steps}")
        third = round(steps / 3 / unit) * unit
        return cls(name, 3 * third, (third, 2 * third), third, eval_episodes, eval_every, backend, copies, rollout_steps)

    @property
    def checkpoint_every(self) -> int:
        """Every trial checkpoints at multiples of the fault times' gcd (the continued trials
        start there; a killed trial continues from its newest one)."""
        return math.gcd(*self.fault_steps)


#: ``cpu``: the five experiments, 5 seeds, the default learners in a few sittings on 2 cores;
#: ``paper``: report 001's 3M env steps (30,000 episodes of 100 steps) before the (later) fault
BUDGETS = {
    "cpu": Budget("cpu", 60_000, (20_000, 40_000), 20_000, 10),
    "paper": Budget("paper", 4_500_000, (1_500_000, 3_000_000), 1_500_000, 20),
}


def learner_config(algo: str, maddpg_critic: str = "state"):
    """The learner config every experiment (and ``benchmarks/learning.py``) trains ``algo`` with:
    PPO 256 steps × 512 batch × 10 epochs; MADDPG and MQF one update per step of the copies,
    batch 256, 200k buffer; MAAC, MAPPO, HAPPO, HATRPO at their reference defaults (MAAC's official
    code, HARL's MaMuJoCo configs); ``mqf_qmix`` is MQF with the QMIX mixer."""
    from baselines import a2c, happo, hatrpo, maac, maddpg, mappo, mqf, ppo

    if algo not in ALGOS:
        raise ValueError(f"Unknown algo {algo!r}; valid: {', '.join(ALGOS)}")
    if algo == "ppo":
        return ppo.PPOConfig(n_steps=256, batch_size=512, n_epochs=10)
    if algo == "a2c":
        return a2c.A2CConfig()
    if algo == "maddpg":
        return maddpg.MADDPGConfig(batch_size=256, buffer_size=200_000, critic_input=maddpg_critic)
    if algo == "maac":
        return maac.MAACConfig(buffer_size=200_000)
    if algo in ("mappo", "happo", "hatrpo"):
        return {"mappo": mappo.MAPPOConfig, "happo": happo.HAPPOConfig, "hatrpo": hatrpo.HATRPOConfig}[algo]()
    return mqf.MQFConfig(batch_size=256, buffer_size=200_000, mixer="qmix" if algo == "mqf_qmix" else "vdn")


@dataclasses.dataclass(frozen=True)
class Trial:
    """One training run of an experiment.

    ``steps``: env steps this trial trains; ``faults``: trainer faults (``step=N:FAULT``) it fires;
    ``parent``/``parent_checkpoint``: the trial and checkpoint (``step_N`` or ``final``) it continues
    from (``""``: from scratch); ``repair``: the faults the parent ended with are repaired (else
    they stay). ``checkpoint_every``: env steps between checkpoints. ``eval_every``: env steps
    between the run driver's evaluations (``evaluations.csv``: ``eval_episodes`` deterministic
    episodes at every multiple of it, under the faults in force and under each of
    ``eval_faults``); 0: none. ``backend``, ``copies``, ``rollout_steps``: what trains it
    (:class:`Budget`): C MuJoCo's 4 copies, or ``copies`` MuJoCo Warp copies on a device whose
    learner updates every ``rollout_steps`` steps of the copies (0: its own ``n_steps``). These
    fields are left out of the id at their defaults, so that trials planned before they existed
    keep their ids.
    """

    algo: str
    seed: int
    steps: int
    partition: str = "4x2"
    preset: str = "PAPER_R2"
    faults: tuple = ()
    parent: str = ""
    parent_checkpoint: str = ""
    repair: bool = False
    checkpoint_every: int = 0
    eval_episodes: int = 10
    eval_every: int = 0
    eval_faults: tuple = ()
    backend: str = "mujoco"
    copies: int = N_ENVS
    rollout_steps: int = 0

    def __post_init__(self):
        from baselines.common.run import check_name

        if not isinstance(self.faults, (tuple, list)):
            raise ValueError(f"a trial's faults must be a list of step=N:FAULT strings, got {self.faults!r}")
        object.__setattr__(self, "faults", tuple(self.faults))
        if not isinstance(self.eval_faults, (tuple, list)):
            raise ValueError(f"a trial's eval_faults must be a list of faults, got {self.eval_faults!r}")
        object.__setattr__(self, "eval_faults", tuple(self.eval_faults))
        for fault in self.eval_faults:
            if not isinstance(fault, str) or not FAULT.fullmatch(fault):
                raise ValueError(f"a trial's evaluation fault must be KIND(TARGET, ...), got {fault!r}")
        if self.eval_faults and not self.eval_every:
            raise ValueError("a trial's eval_faults need eval_every > 0 (they are conditions of its evaluations)")
        if self.algo not in ALGOS:
            raise ValueError(f"Unknown algo {self.algo!r}; valid: {', '.join(ALGOS)}")
        check_setup(self.backend, self.copies, self.rollout_steps)
        if self.backend != "mujoco" and self.algo not in DEVICE_ALGOS:
            raise ValueError(f"--backend {self.backend} trains {', '.join(DEVICE_ALGOS)}, not {self.algo}")
        _nonnegative_int(self.seed, "seed")
        _nonnegative_int(self.steps, "steps", 1)
        _nonnegative_int(self.checkpoint_every, "checkpoint_every")
        _nonnegative_int(self.eval_episodes, "eval_episodes", 1)
        _nonnegative_int(self.eval_every, "eval_every")
        if self.partition not in TRIAL_PARTITIONS:
            raise ValueError(f"Unknown partition {self.partition!r}; valid: {', '.join(TRIAL_PARTITIONS)}")
        if self.preset not in PRESETS:
            raise ValueError(f"Unknown preset {self.preset!r}; valid: {', '.join(PRESETS)}")
        for fault in self.faults:
            if not isinstance(fault, str) or not FAULT_AT.fullmatch(fault):
                raise ValueError(f"a trial's fault must be step=N:KIND(TARGET, ...), got {fault!r}")
        if self.parent:
            check_name(self.parent, "a trial's parent")
        if not isinstance(self.parent, str) or not isinstance(self.parent_checkpoint, str) \
                or bool(self.parent) != bool(self.parent_checkpoint) \
                or (self.parent_checkpoint and not CHECKPOINT.fullmatch(self.parent_checkpoint)):
            raise ValueError("a continued trial names its parent and the checkpoint it starts from (final or "
                             f"step_N), one without either; got {self.parent!r} and {self.parent_checkpoint!r}")
        if not isinstance(self.repair, bool):
            raise ValueError(f"a trial's repair must be true or false, got {self.repair!r}")

    @property
    def id(self) -> str:
        """A readable name plus a hash of everything that makes the run what it is."""
        data = dataclasses.asdict(self)
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in ("eval_every", "eval_faults", "backend", "copies", "rollout_steps"):
            if data[name] == defaults[name]:  # new fields: at their defaults, the ids they had before
                del data[name]
        data["learner"] = dataclasses.asdict(self.learner_config())
        digest = hashlib.sha1(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:8]
        what = "+".join(f.split(":", 1)[1] for f in self.faults) or "healthy"
        what = what.replace("(", "-").replace(")", "").replace(", ", "-").replace("=", "")
        cont = "cont-" if self.parent else ""
        from baselines.common.run import check_name

        where = "" if self.backend == "mujoco" else f"_{self.backend}"
        return check_name(f"{self.algo}_{self.partition}_{self.preset}_{cont}{what}_s{self.seed}{where}_{digest}",
                          "a trial id")

    def learner_config(self):
        """The learner config it trains with: :func:`learner_config`, at ``rollout_steps``."""
        config = learner_config(self.algo)
        return dataclasses.replace(config, n_steps=self.rollout_steps) if self.rollout_steps else config

    @property
    def label(self) -> str:
        what = ", ".join(f.split(":", 1)[1] for f in self.faults) or "healthy"
        # a continuation names the checkpoint it starts from: the fault times differ by it
        start = self.parent_checkpoint
        start = f"env step {start[5:]}" if start.startswith("step_") else f"its parent's {start} checkpoint"
        cont = f" (continued from {start})" if self.parent else ""
        where = f" on {self.backend} ({self.copies} copies)" if self.backend != "mujoco" else ""
        return f"{self.algo} {self.partition} {self.preset} {what}{cont} seed {self.seed}{where}"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "Trial":
        """The trial of a record (``to_dict``), checked as a trial built here is: a field it lacks
        or does not know, or a value out of range, is a one-line ``ValueError``."""
        fields = {f.name for f in dataclasses.fields(cls)}
        if not isinstance(data, dict) or not set(data) <= fields or not {"algo", "seed", "steps"} <= set(data):
            raise ValueError(f"a trial record is an object with algo, seed, steps and some of "
                             f"{', '.join(sorted(fields - {'algo', 'seed', 'steps'}))}; got {str(data)[:200]}")
        return cls(**{k: (list(v) if k == "faults" and isinstance(v, (list, tuple)) else v) for k, v in data.items()})


# -- records read back: plans, trial records, run configs (of a root or an archive) ----------------
def _where(where: str, error: Exception) -> ValueError:
    return ValueError(f"{where}: {error}")


def _list_of(value, what: str, check) -> list:
    if not isinstance(value, list):
        raise ValueError(f"{what} must be a list, got {str(value)[:80]}")
    for item in value:
        check(item)
    return value


def _number(value, what: str, low: float | None = None, optional: bool = False):
    if optional and value is None:
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (low is not None and not value >= low):
        raise ValueError(f"{what} must be a number{f' >= {low}' if low is not None else ''}, got {value!r}")
    return value


def _fault_text(value, what: str = "a fault in force"):
    if not isinstance(value, str) or not FAULT.fullmatch(value):
        raise ValueError(f"{what} must be KIND(TARGET, ...), got {value!r}")


def validate_plan(data, where: str, name: str | None = None) -> dict:
    """Check an experiment's ``plan.json`` (read from a root or an archive) as the command line's
    values are checked: the experiment (``name``, its folder), a budget, learners among
    :data:`ALGOS`, seeds that are integers >= 0, trials whose ids are safe names and whose records
    are valid trials, parts that name them. A one-line ``ValueError`` (starting with ``where``)
    names the first bad value; else ``data``."""
    from baselines.common.run import check_name

    try:
        if not isinstance(data, dict):
            raise ValueError("a plan is a JSON object")
        if data.get("experiment") not in EXPERIMENTS or (name is not None and data["experiment"] != name):
            raise ValueError(f"experiment must be {name or 'one of ' + ', '.join(EXPERIMENTS)}, got "
                             f"{data.get('experiment')!r}")
        budget = data.get("budget")
        if not isinstance(budget, dict) or set(budget) - {f.name for f in dataclasses.fields(Budget)}:
            raise ValueError(f"budget must be an object of {', '.join(f.name for f in dataclasses.fields(Budget))}")
        try:
            Budget(**budget)
        except TypeError as error:
            raise ValueError(f"budget: {error}") from None
        _list_of(data.get("algos"), "algos", _algo)
        _list_of(data.get("seeds"), "seeds", lambda v: _nonnegative_int(v, "seeds"))
        trials = data.get("trials")
        if not isinstance(trials, dict):
            raise ValueError("trials must be an object of trial id: trial")
        for tid, record in trials.items():
            check_name(tid, "a trial id")
            try:
                Trial.from_dict(record)
            except ValueError as error:
                raise ValueError(f"trial {tid}: {error}") from None

        def part(p):
            if not isinstance(p, dict) or p.get("trial") not in trials:
                raise ValueError(f"each part names one of the plan's trials, got {str(p)[:120]}")
            if p.get("algo") not in ALGOS:
                raise ValueError(f"Unknown algo {p.get('algo')!r} in a part; valid: {', '.join(ALGOS)}")
            _nonnegative_int(p.get("seed"), "a part's seed")
            if not isinstance(p.get("arm", ""), str):
                raise ValueError(f"a part's arm must be a string, got {p.get('arm')!r}")
            for key in ("leg", "after"):
                if key in p and p[key] not in LEGS:
                    raise ValueError(f"a part's {key} must be one of {', '.join(LEGS)}, got {p[key]!r}")
            if "fault_step" in p:
                _nonnegative_int(p["fault_step"], "a part's fault_step")

        _list_of(data.get("parts"), "parts", part)
    except ValueError as error:
        raise _where(where, error) from None
    return data


def _algo(algo) -> None:
    if algo not in ALGOS:
        raise ValueError(f"Unknown algo {algo!r}; valid: {', '.join(ALGOS)}")


#: a run directory of a trial: ``<trial id>`` or a killed attempt of it, ``<trial id>.part<k>``
_RUN_DIR = re.compile(r"(?P<id>.+?)(?:\.part(?P<k>[1-9]\d*))?")


def trial_of_dir(name: str) -> str:
    """The trial id of run directory ``name`` (``<id>`` or ``<id>.part<k>``), checked."""
    from baselines.common.run import check_name

    check_name(name, "a trial directory")
    return check_name(_RUN_DIR.fullmatch(name).group("id"), "a trial id")


def _point(xy) -> None:
    if not isinstance(xy, list) or len(xy) != 2:
        raise ValueError(f"a path's points are [x, y], got {str(xy)[:40]}")
    for v in xy:
        _number(v, "a path's x and y")


def validate_trial_record(data, where: str, name: str) -> dict:
    """Check a trial's ``trial.json`` (of run directory ``name``): its id and paths (inside the root:
    ``trials/<id>``, attempts ``trials/<id>.part<k>``), its trial, faults, times and evaluations."""
    try:
        if not isinstance(data, dict):
            raise ValueError("a trial record is a JSON object")
        if data.get("id") != name:
            raise ValueError(f"id must be its directory's name {name!r}, got {data.get('id')!r}")
        Trial.from_dict(data.get("trial"))
        if data.get("run_dir") != f"trials/{name}":
            raise ValueError(f"run_dir must be trials/{name}, got {data.get('run_dir')!r}")

        def attempt(a):
            if not isinstance(a, str) or a.count("/") != 1 or not a.startswith("trials/") \
                    or trial_of_dir(a.split("/")[1]) != name or a == f"trials/{name}":
                raise ValueError(f"attempts must be trials/{name}.part<k>, got {a!r}")

        _list_of(data.get("attempts", []), "attempts", attempt)
        for key in ("end_faults", "parent_faults"):
            _list_of(data.get(key, []), key, _fault_text)
        _number(data.get("wall_s"), "wall_s", 0)
        for key in ("train_wall_s", "env_steps_per_s"):
            _number(data.get(key), key, 0, optional=True)
        evaluation = data.get("evaluation")
        if not isinstance(evaluation, dict) or "end" not in evaluation:
            raise ValueError("evaluation must be an object with its end rollouts")
        for label, rollout in evaluation.items():
            if not isinstance(rollout, dict) or not isinstance(rollout.get("returns"), list) or not rollout["returns"]:
                raise ValueError(f"evaluation {label!r} must hold its returns")
            for key in ("returns", "distances", "ctrl_costs"):
                _list_of(rollout.get(key, []), f"evaluation {label!r} {key}", lambda v, k=key: _number(v, k))
            _list_of(rollout.get("faults", []), f"evaluation {label!r} faults", _fault_text)
            _list_of(rollout.get("paths", []), f"evaluation {label!r} paths", lambda path: _list_of(path, "a path", _point))
    except ValueError as error:
        raise _where(where, error) from None
    return data


def validate_run_config(data, where: str) -> dict:
    """Check a trial run's ``config.json`` where what is read of it is used: the checkpoint it
    resumed from (``.../<trial directory>/checkpoints/<name>.zip``: only its trial directory's name
    is followed, under the root) and the env step it resumed at."""
    try:
        if not isinstance(data, dict):
            raise ValueError("a run's config is a JSON object")
        resumed = data.get("resumed_from")
        if resumed:
            if not isinstance(resumed, str) or not resumed.endswith(".zip") \
                    or os.path.basename(os.path.dirname(resumed)) != "checkpoints":
                raise ValueError(f"resumed_from must be a checkpoint .../<trial>/checkpoints/<name>.zip, got {resumed!r}")
            trial_of_dir(os.path.basename(os.path.dirname(os.path.dirname(resumed))))
        counters = data.get("resumed_counters", {})
        if not isinstance(counters, dict):
            raise ValueError(f"resumed_counters must be an object, got {counters!r}")
        if "env_step" in counters:
            _nonnegative_int(counters["env_step"], "resumed_counters.env_step")
    except ValueError as error:
        raise _where(where, error) from None
    return data


# -- the grids ---------------------------------------------------------------------------------
#: what a healthy run is also evaluated under, at every matched evaluation (a budget with
#: ``eval_every``): the faults its continuations train with (the malfunctions, the sensor
#: faults), so that each fault run can be set against the healthy continuation's policy under the
#: same fault (what the fault would cost without adapting to it). One list for every healthy run:
#: the 4x2 ``PAPER_R2`` one is shared by the experiments, and so must be one trial.
HEALTHY_EVAL_FAULTS = tuple(f"dead({leg})" for leg in MALFUNCTION_LEGS) + tuple(f"{k}(leg_1)" for k in SENSOR_FAULTS)


def _evaluated(b: Budget, healthy: bool = False) -> dict:
    """The evaluation and backend fields of a trial of budget ``b``."""
    if not b.eval_every:
        return {"eval_episodes": b.eval_episodes, **b.setup}
    return {"eval_episodes": b.eval_episodes, "eval_every": b.eval_every,
            "eval_faults": HEALTHY_EVAL_FAULTS if healthy else (), **b.setup}


def _healthy(algo, seed, b: Budget, partition="4x2", preset="PAPER_R2") -> Trial:
    return Trial(algo, seed, b.steps, partition, preset, checkpoint_every=b.checkpoint_every,
                 **_evaluated(b, healthy=True))


def _fault_at(parent: Trial, fault: str, at: int, b: Budget) -> Trial:
    """``parent`` continued from its checkpoint at env step ``at`` to ``T`` with ``fault``."""
    return Trial(parent.algo, parent.seed, b.steps - at, parent.partition, parent.preset, (f"step={at}:{fault}",),
                 parent.id, f"step_{at}", checkpoint_every=b.checkpoint_every, **_evaluated(b))


def _from_start(algo, seed, fault: str, steps: int, b: Budget) -> Trial:
    return Trial(algo, seed, steps, faults=(f"step=0:{fault}",), checkpoint_every=b.checkpoint_every,
                 **_evaluated(b))


def plan(name: str, budget: Budget, algos, seeds) -> dict:
    """The trials of experiment ``name``: ``{"trials": {id: Trial}, "parts": [{...}]}`` where each
    part names the role a trial plays (``arm``) and its coordinates (algo, seed, leg, fault step).
    Trials a part continues from are in ``trials`` too, listed before it."""
    if name not in EXPERIMENTS:
        raise ValueError(f"Unknown experiment {name!r}; valid: {', '.join(EXPERIMENTS)} (or all)")
    for algo in algos:
        if algo not in ALGOS:
            raise ValueError(f"Unknown algo {algo!r}; valid: {', '.join(ALGOS)}")
    b = budget
    trials: dict[str, Trial] = {}
    parts: list[dict] = []

    def add(trial: Trial, **part) -> Trial:
        trials.setdefault(trial.id, trial)
        if part:
            parts.append({"trial": trial.id, "algo": trial.algo, "seed": trial.seed, **part})
        return trial

    last = max(b.fault_steps)
    for algo in algos:
        for seed in seeds:
            healthy = _healthy(algo, seed, b)
            if name == "malfunction":
                add(healthy, arm="healthy")
                for leg in MALFUNCTION_LEGS:
                    for at in b.fault_steps:
                        add(_fault_at(healthy, f"dead({leg})", at, b), arm="malfunction", leg=leg, fault_step=at)
                    add(_from_start(algo, seed, f"dead({leg})", b.steps, b), arm="from_start", leg=leg)
            elif name == "rewards":
                add(healthy, arm="PAPER_R2")
                add(_healthy(algo, seed, b, preset="PAPER_R1"), arm="PAPER_R1")
            elif name == "scaling":
                for partition in PARTITIONS:
                    add(_healthy(algo, seed, b, partition=partition), arm=partition)
            elif name == "sensors":
                add(healthy, arm="healthy")
                for kind in SENSOR_FAULTS:
                    add(_fault_at(healthy, f"{kind}(leg_1)", last, b), arm=kind, leg="leg_1", fault_step=last)
            elif name == "transfer":
                add(healthy)
                for leg, adjacent in ADJACENT.items():
                    broken = add(_fault_at(healthy, f"dead({leg})", last, b))
                    common = dict(leg=adjacent, after=leg)
                    add(Trial(algo, seed, b.transfer_steps, faults=(f"step=0:dead({adjacent})",), parent=broken.id,
                              parent_checkpoint="final", repair=True, checkpoint_every=b.checkpoint_every,
                              **_evaluated(b)), arm="from_malfunction", **common)
                    add(Trial(algo, seed, b.transfer_steps, faults=(f"step=0:dead({adjacent})",), parent=healthy.id,
                              parent_checkpoint="final", checkpoint_every=b.checkpoint_every,
                              **_evaluated(b)), arm="from_healthy", **common)
                    add(_from_start(algo, seed, f"dead({adjacent})", b.transfer_steps, b), arm="scratch", **common)
    return {"trials": trials, "parts": parts}


def waves(trials: dict) -> list[list[Trial]]:
    """The trials in dependency order: each wave's trials continue only trials of earlier waves."""
    depth: dict[str, int] = {}

    def level(tid: str) -> int:
        if tid not in depth:
            parent = trials[tid].parent
            depth[tid] = 0 if not parent or parent not in trials else level(parent) + 1
        return depth[tid]

    out: dict[int, list[Trial]] = {}
    for tid in trials:
        out.setdefault(level(tid), []).append(trials[tid])
    return [out[k] for k in sorted(out)]


# -- one trial ---------------------------------------------------------------------------------
def trial_dir(root: str, trial_id: str) -> str:
    return os.path.join(root, "trials", trial_id)


def is_done(root: str, trial_id: str) -> bool:
    return os.path.exists(os.path.join(trial_dir(root, trial_id), "trial.json"))


def checkpoint_of(root: str, trial_id: str, name: str) -> str | None:
    """The path of checkpoint ``name`` (``step_N``, ``final``) of trial ``trial_id``: in its
    directory, or else in the killed attempt of it that holds it (``<id>.part<k>``, the newest
    first: a trial killed after its checkpoint at a fault time continues from that checkpoint in
    a new directory, which then lacks it); ``None`` where neither has it."""
    where = trial_dir(root, trial_id)
    k = 1
    while os.path.isdir(f"{where}.part{k}"):
        k += 1
    for folder in [where] + [f"{where}.part{j}" for j in range(k - 1, 0, -1)]:
        path = os.path.join(folder, "checkpoints", f"{name}.zip")
        if os.path.exists(path):
            return path
    return None


def trial_start(root: str, run_dir: str, trial_id: str) -> int:
    """The env step trial ``trial_id`` began at, read from one of its run directories: 0 from
    scratch, else the step of the checkpoint its first attempt continued (an attempt that continues
    a killed one, ``<id>.part<k>``, continues that attempt)."""
    while True:
        with open(os.path.join(run_dir, "config.json")) as f:
            config = json.load(f)
        if not config.get("resumed_from"):
            return 0
        # the run directory of the checkpoint it resumed, by name under this root (the experiment
        # may have moved since; nothing outside the root is followed)
        name = os.path.basename(os.path.dirname(os.path.dirname(config["resumed_from"])))
        trial_of_dir(name)
        if not name.startswith(trial_id + ".part"):
            return _nonnegative_int(config.get("resumed_counters", {}).get("env_step", 0), "resumed_counters.env_step")
        run_dir = os.path.join(root, "trials", name)


def _trained(run_dir: str) -> bool:
    """Whether the run in ``run_dir`` finished its training (final checkpoint and a summary that
    records no failure)."""
    try:
        summary = open(os.path.join(run_dir, "summary.txt")).read()
    except OSError:
        return False
    return os.path.exists(os.path.join(run_dir, "checkpoints", "final.zip")) and "FAILED:" not in summary


def lock_root(root: str, wait: bool = False, out=sys.stdout):
    """The exclusive lock of an experiment root (``<root>/.lock``, a ``flock`` the kernel drops
    when the process ends, however it ends), for a command that writes the root; the root must
    exist. Held by another process: a one-line :class:`~baselines.common.run.InUse` naming its
    pid, or with ``wait`` a line saying so, then the wait. ``report`` reads a root without it."""
    from baselines.common.run import file_lock

    def waiting(pid):
        by = f"process {pid}" if pid else "another process"
        print(f"--root {root} is in use by {by}; waiting for it to finish (--wait)", file=out, flush=True)

    return file_lock(os.path.join(root, ".lock"), f"--root {root}", wait, on_wait=waiting,
                     hint=" (an experiment runs there); run one command on a root at a time, or add --wait to wait "
                          "for it")


def trial_lock(root: str, trial_id: str, wait: bool = True):
    """The lock a process holds on trial ``trial_id`` while it trains or removes its directory
    (``<root>/.locks/<id>``): a directory whose lock is held is never taken for a killed attempt."""
    from baselines.common.run import check_name, file_lock, makedirs_inside

    os.makedirs(root, exist_ok=True)
    folder = makedirs_inside(root, [".locks"])
    return file_lock(os.path.join(folder, check_name(trial_id, "a trial id")), f"trial {trial_id}", wait,
                     hint=" (it trains it now)")


def train_trial(trial: Trial, root: str, parent_faults: list[str] | None = None, progress: bool = False,
                wait: bool = True, device: str = "cpu") -> dict:
    """Train ``trial`` into ``<root>/trials/<id>`` (continuing a killed attempt from its newest
    checkpoint), then evaluate it; write and return ``trial.json``. ``parent_faults``: the faults
    in force at the parent's end (its evaluation "before" condition). ``device``: where a
    ``warp`` trial's copies and learner train (``cpu``: Warp's CPU kernels; ``cuda``, ``cuda:1``);
    the evaluations run on C MuJoCo, as every trial's.

    The process holds the trial's lock (:func:`trial_lock`) throughout, so a directory left by an
    attempt is taken for a killed one (kept aside as ``.part<k>``) only when no live process
    trains it; another process training the trial is waited for (``wait``; then its record is
    returned if it finished) or, without ``wait``, refused in one line."""
    root = os.path.abspath(root)
    run_dir = trial_dir(root, trial.id)
    if is_done(root, trial.id):
        with open(os.path.join(run_dir, "trial.json")) as f:
            return json.load(f)
    with trial_lock(root, trial.id, wait):
        if is_done(root, trial.id):  # trained by the process waited for
            with open(os.path.join(run_dir, "trial.json")) as f:
                return json.load(f)
        return _train_trial(trial, root, parent_faults, progress, device)


def _train_trial(trial: Trial, root: str, parent_faults, progress: bool, device: str = "cpu") -> dict:
    from baselines.common.checkpoint import newest_checkpoint
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.off_runner import train_off_policy
    from baselines.common.run import write_json

    run_dir = trial_dir(root, trial.id)
    start = time.time()
    resume, attempts = "", []
    if trial.parent:
        resume = checkpoint_of(root, trial.parent, trial.parent_checkpoint)
        if resume is None:
            missing = os.path.join(trial_dir(root, trial.parent), "checkpoints", f"{trial.parent_checkpoint}.zip")
            raise FileNotFoundError(f"trial {trial.id} continues {trial.parent}, whose checkpoint {missing} is missing")
    steps = trial.steps
    trained = _trained(run_dir)
    if os.path.isdir(run_dir) and not trained:  # a killed attempt: continue the newest checkpoint of any attempt
        k = 1
        while os.path.exists(f"{run_dir}.part{k}"):
            k += 1
        os.rename(run_dir, f"{run_dir}.part{k}")
        newest = max((c for c in (newest_checkpoint(f"{run_dir}.part{j}") for j in range(1, k + 1)) if c),
                     key=lambda c: c[1], default=None)
        if not newest_checkpoint(f"{run_dir}.part{k}"):
            shutil.rmtree(f"{run_dir}.part{k}")  # it never saved: nothing of it is kept
        if newest is not None:
            resume, at = newest
            steps = trial.steps - (at - trial_start(root, os.path.dirname(os.path.dirname(resume)), trial.id))
            attempts.append(os.path.dirname(os.path.dirname(resume)))
    continuing_own = bool(attempts)
    env = EnvConfig(env_id="faulty_ant-v0", preset=trial.preset, env_kwargs={"partition": trial.partition},
                    n_envs=trial.copies, backend=trial.backend)
    run = RunConfig(total_timesteps=max(1, steps), seed=trial.seed, runs_dir=os.path.join(root, "trials"),
                    run_name=trial.id, progress=progress, trainer_faults=list(trial.faults),
                    keep_fired_faults=continuing_own or not trial.repair, checkpoint_every=trial.checkpoint_every,
                    resume=resume, eval_episodes=trial.eval_episodes, eval_every=trial.eval_every,
                    eval_faults=list(trial.eval_faults), device=device if trial.backend == "warp" else "cpu")
    config = trial.learner_config()
    trained_into = run_dir
    if trained:
        pass  # killed during its evaluation: the training is whole, evaluate it again
    elif trial.backend == "warp":  # the copies and the learner on the device (their checkpoints load on the CPU)
        from baselines.common.device_runner import train_on_device

        trained_into = train_on_device(trial.algo, importlib.import_module(f"baselines.{trial.algo}"), config, env, run)
    elif trial.algo in ("ppo", "a2c"):
        trained_into = importlib.import_module(f"baselines.{trial.algo}").train(config, env, run)
    else:
        base = trial.algo.split("_")[0]
        trained_into = train_off_policy(base, importlib.import_module(f"baselines.{base}"), config, env, run)
    if os.path.abspath(trained_into) != run_dir:  # the name was taken while it started: never adopt another's
        raise RuntimeError(f"trial {trial.id} trained into {trained_into}, not {run_dir}: another process "
                           "created its directory meanwhile")
    wall = time.time() - start
    final = os.path.join(run_dir, "checkpoints", "final.zip")
    end = _end_faults_list(trial, parent_faults)
    evaluation = {"end": rollouts(final, trial.preset, trial.partition, end, trial.eval_episodes, seed=10_000 + trial.seed)}
    if trial.parent:
        parent_ckpt = checkpoint_of(root, trial.parent, trial.parent_checkpoint)
        evaluation["before"] = rollouts(parent_ckpt, trial.preset, trial.partition, parent_faults or [],
                                        trial.eval_episodes, seed=10_000 + trial.seed)
        evaluation["after"] = rollouts(parent_ckpt, trial.preset, trial.partition, end, trial.eval_episodes,
                                       seed=10_000 + trial.seed)
    result = {"trial": trial.to_dict(), "id": trial.id, "run_dir": os.path.relpath(run_dir, root),
              "attempts": [os.path.relpath(a, root) for a in attempts], "end_faults": end,
              "parent_faults": parent_faults or [], "wall_s": wall, "train_wall_s": _summary_value(run_dir, "wall time"),
              "env_steps_per_s": _summary_value(run_dir, "env steps/s"), "evaluation": evaluation}
    write_json(os.path.join(run_dir, "trial.json"), result)
    if not _continued_at_fault_times(trial):
        _prune(run_dir)
    return result


#: the files of a done trial that an archive keeps: its record, what the report reads
ARCHIVED_FILES = ("trial.json", "config.json", "episodes.csv", "evaluations.csv", "summary.txt", "trainer_faults.csv")


def write_archive(root: str, path: str) -> int:
    """Rewrite ``path`` (``.tar.gz``) with every plan and the :data:`ARCHIVED_FILES` of every done
    trial under ``root``, and of the killed attempts (``<id>.part<k>``) done trials continue;
    the number of trials written. Regular files only (:func:`~baselines.common.run.write_tar`): a
    symlink or special file among them is refused in one line."""
    from baselines.common.run import SAFE_NAME, write_tar

    trials = os.path.join(root, "trials")
    names = sorted(n for n in os.listdir(trials) if SAFE_NAME.fullmatch(n)) if os.path.isdir(trials) else []
    done = {n for n in names if is_done(root, n) and not _RUN_DIR.fullmatch(n).group("k")}
    keep = done | {n for n in names if _RUN_DIR.fullmatch(n).group("id") in done}
    plans = [(os.path.join(root, n, "plan.json"), f"{n}/plan.json") for n in EXPERIMENTS]
    write_tar(path, plans + [(os.path.join(trials, name, file), f"trials/{name}/{file}")
                             for name in sorted(keep) for file in ARCHIVED_FILES], root=root)
    return len(done)


def _archive_contents(path: str):
    """Open archive ``path`` and check all of it before anything is unpacked: every member
    (:func:`~baselines.common.run.read_tar`: no symlink, hard link, device, fifo, absolute or
    ``..`` member) and every record that is read back (plans, trial records, run configs,
    validated as the command line's values are). ``(tarfile, plans, trials)``: ``{experiment:
    member}`` and ``{trial directory: [(file, member)]}``; the caller closes the tarfile."""
    from baselines.common.run import read_json_member, read_tar

    archive, files = read_tar(path)
    plans, trials = {}, {}
    try:
        for parts, member in files.items():
            where = f"{path}: member {member.name!r}"
            if len(parts) == 2 and parts[1] == "plan.json" and parts[0] in EXPERIMENTS:
                validate_plan(read_json_member(archive, member, path), where, parts[0])
                plans[parts[0]] = member
            elif len(parts) == 3 and parts[0] == "trials" and parts[2] in ARCHIVED_FILES:
                try:
                    tid = trial_of_dir(parts[1])
                except ValueError as error:
                    raise ValueError(f"{where}: {error}") from None
                if parts[2] == "trial.json":
                    if tid != parts[1]:
                        raise ValueError(f"{where}: a killed attempt ({parts[1]}) holds no trial record")
                    validate_trial_record(read_json_member(archive, member, path), where, tid)
                elif parts[2] == "config.json":
                    validate_run_config(read_json_member(archive, member, path), where)
                trials.setdefault(parts[1], []).append((parts[2], member))
            # anything else of safe name and kind is not this package's and is left in the archive
    except BaseException:
        archive.close()
        raise
    return archive, plans, trials


def _relocated(data: bytes, root: str) -> bytes:
    """An archived run config whose ``resumed_from`` (a path on the machine that wrote it) names
    the same trial directory and checkpoint under ``root``: nothing read back leads outside it."""
    config = json.loads(data)
    resumed = config.get("resumed_from")
    if not resumed:
        return data
    run = os.path.basename(os.path.dirname(os.path.dirname(resumed)))
    config["resumed_from"] = os.path.join(root, "trials", run, "checkpoints", os.path.basename(resumed))
    return json.dumps(config, indent=2, default=str).encode()


def check_archive(path: str) -> None:
    """Refuse archive ``path`` in one line if :func:`read_archive` would (before any work)."""
    archive, _, _ = _archive_contents(path)
    archive.close()


def read_archive(path: str, root: str) -> int:
    """Unpack into ``root`` the trials of archive ``path`` that it does not hold (and plans it
    lacks); the number of trials unpacked. The whole archive is checked first
    (:func:`_archive_contents`); files are written as regular files into real directories of the
    root, never through a symlink."""
    from baselines.common.run import read_member, write_file_inside

    archive, plans, trials = _archive_contents(path)
    with archive:
        for name, member in sorted(plans.items()):
            if not os.path.lexists(os.path.join(root, name, "plan.json")):
                write_file_inside(root, [name, "plan.json"], read_member(archive, member))
        added = []
        for name, members in sorted(trials.items()):
            if os.path.lexists(os.path.join(root, "trials", name)):
                continue  # what is there is kept
            for file, member in members:
                data = read_member(archive, member)
                if file == "config.json":
                    data = _relocated(data, root)
                write_file_inside(root, ["trials", name, file], data)
            added.append(name)
    return len([t for t in added if not _RUN_DIR.fullmatch(t).group("k")])


def _reopen_archived_parents(root: str, trials: dict) -> list[str]:
    """Trials done without the checkpoint a trial still to run continues (unpacked from an
    archive): their directories are removed so that they train again, first; their ids."""
    reopened = []
    changed = True
    while changed:
        changed = False
        for trial in trials.values():
            if not trial.parent or is_done(root, trial.id) or not is_done(root, trial.parent):
                continue
            if checkpoint_of(root, trial.parent, trial.parent_checkpoint) is None:
                with trial_lock(root, trial.parent, wait=False):  # never a directory a live process uses
                    shutil.rmtree(trial_dir(root, trial.parent))
                reopened.append(trial.parent)
                changed = True
    return reopened


def _continued_at_fault_times(trial: Trial) -> bool:
    """Whether the grids continue ``trial`` from its intermediate checkpoints: the healthy 4x2
    ``PAPER_R2`` run, at the fault times."""
    return not trial.faults and not trial.parent and trial.partition == "4x2" and trial.preset == "PAPER_R2"


def _prune(run_dir: str) -> None:
    """Delete a finished trial's intermediate checkpoints (``step_N``): they exist to continue a
    killed attempt. Only the healthy 4x2 run keeps them, which other trials continue from at the
    fault times; with replay buffers, an off-policy learner's checkpoint at 60k env steps is ~75 MB."""
    folder = os.path.join(run_dir, "checkpoints")
    for name in os.listdir(folder):
        if name.startswith("step_") and name.endswith(".zip"):
            os.remove(os.path.join(folder, name))


def _end_faults_list(trial: Trial, parent_faults) -> list[str]:
    own = [f.split(":", 1)[1] for f in trial.faults]
    if trial.parent and not trial.repair:
        return list(parent_faults or []) + own
    return own


def _summary_value(run_dir: str, key: str) -> float | None:
    import re

    try:
        text = open(os.path.join(run_dir, "summary.txt")).read()
    except OSError:
        return None
    match = re.search(re.escape(key) + r": ([\d.]+)", text)
    return float(match.group(1)) if match else None


def rollouts(checkpoint: str, preset: str, partition: str, faults, episodes: int, seed: int,
             paths: int = 1) -> dict:
    """Deterministic episodes of the policy in ``checkpoint`` on faulty ant ``partition`` under
    ``preset`` with ``faults``: per episode the return (under ``preset``'s reward), the forward
    distance (torso x at the end minus at the start), the control cost actually applied
    (``0.5 · Σ applied²``, Ant-v5's weighting, whatever the preset's), and for the first ``paths``
    episodes the torso's x–y path. The env runs with Ant-v5's control-cost weight so that its
    ``reward_ctrl`` term reports the applied control; the return takes the preset's weight back."""
    import contextlib

    import numpy as np

    from baselines.common.config import EnvConfig
    from baselines.common.venvs import make_venv
    from baselines.policies import load_policy
    from pz_faultyrobots.ant import faulty_ant

    weight = 0.5
    preset_weight = getattr(faulty_ant, preset).get("ctrl_cost_weight", weight)
    policy, _ = load_policy(checkpoint)
    env_cfg = EnvConfig(env_id="faulty_ant-v0", preset=preset,
                        env_kwargs={"partition": partition, "ctrl_cost_weight": weight}, n_envs=1)
    venv = make_venv(env_cfg, list(faults), n_envs=1, processes=False,
                     monitor=False)
    venv.seed(seed)
    obs = venv.reset()
    out = {"faults": list(faults), "returns": [], "distances": [], "ctrl_costs": [], "paths": []}
    ret = ctrl = 0.0
    first = venv.reset_infos[0]
    path = [[float(first["x_position"]), float(first["y_position"])]]
    context = policy.evaluation(seed) if hasattr(policy, "evaluation") else contextlib.nullcontext()
    with context:
        while len(out["returns"]) < episodes:
            actions, _ = policy.predict(obs, deterministic=True)
            obs, rewards, dones, infos = venv.step(actions)
            info = infos[0]  # every slot carries the copy's shared terms
            term_ctrl = float(info["reward_ctrl"])  # −weight · Σ applied²
            ret += float(np.mean(rewards)) - term_ctrl * (1.0 - preset_weight / weight)
            ctrl -= term_ctrl
            path.append([float(info["x_position"]), float(info["y_position"])])
            if "reset_info" in info:  # the copy's episode ended; the next one began in the same step
                out["returns"].append(ret)
                out["ctrl_costs"].append(ctrl)
                out["distances"].append(path[-1][0] - path[0][0])
                if len(out["paths"]) < paths:
                    out["paths"].append(path)
                nxt = info["reset_info"]
                ret = ctrl = 0.0
                path = [[float(nxt["x_position"]), float(nxt["y_position"])]]
    venv.close()
    return out


# -- the experiment: plans, Ray Tune, progress ---------------------------------------------------
def _parent_faults(root: str, trial: Trial) -> list[str]:
    if not trial.parent:
        return []
    with open(os.path.join(trial_dir(root, trial.parent), "trial.json")) as f:
        return json.load(f)["end_faults"]


def _tune_trial(config: dict) -> None:
    """The Ray Tune trainable: one trial, in a Ray worker (one CPU, one torch thread)."""
    from ray import tune

    trial = Trial.from_dict(config["trial"])
    result = train_trial(trial, config["root"], _parent_faults(config["root"], trial), device=config.get("device", "cpu"))
    end = result["evaluation"]["end"]
    tune.report({"eval_return": float(sum(end["returns"]) / len(end["returns"])), "wall_s": result["wall_s"],
                 "train_wall_s": result["train_wall_s"] or 0.0})


class Progress:
    """Trials done / running / left and an ETA, one line per start, end or failure.

    The ETA is the work left (env steps × :data:`COST` of each learner, × agents/4) over the rate
    of this invocation's finished trials (before the first finishes: :data:`COST` itself, on
    ``jobs`` trials at once)."""

    def __init__(self, trials: dict, done: set, jobs: int, out=sys.stdout):
        self.trials, self.done, self.jobs, self.out = trials, set(done), max(1, jobs), out
        self.running: set[str] = set()
        self.failed: set[str] = set()
        self.start = time.time()
        self.finished_cost = 0.0
        self.finished_time = 0.0
        self.on_done = None  # called after each trial that finishes

    @staticmethod
    def cost(trial: Trial) -> float:
        agents = {"2x4": 2, "2x4d": 2, "4x2": 4, "8x1": 8}[trial.partition]
        scale = 1.0 if trial.algo in ("ppo", "a2c") else 0.5 + 0.5 * agents / 4
        return trial.steps / 1000 * COST[trial.algo] * scale

    def eta(self) -> float:
        left = sum(self.cost(t) for i, t in self.trials.items() if i not in self.done and i not in self.failed)
        elapsed = time.time() - self.start
        if self.finished_cost > 0:
            return left / (self.finished_cost / elapsed)
        return left / self.jobs

    def line(self, what: str) -> str:
        left = len(self.trials) - len(self.done) - len(self.running) - len(self.failed)
        eta = time.strftime("%H:%M:%S", time.gmtime(self.eta()))
        failed = f", {len(self.failed)} failed" if self.failed else ""
        return (f"[{len(self.done)}/{len(self.trials)} done, {len(self.running)} running, {left} left{failed}; "
                f"ETA {eta}] {what}")

    def started(self, tid: str) -> None:
        self.running.add(tid)
        print(self.line(f"started {self.trials[tid].label}"), file=self.out, flush=True)

    def ended(self, tid: str, ok: bool, error: str = "") -> None:
        self.running.discard(tid)
        if ok:
            self.done.add(tid)
            self.finished_cost += self.cost(self.trials[tid])
            print(self.line(f"finished {self.trials[tid].label}"), file=self.out, flush=True)
            if self.on_done is not None:
                self.on_done()
        else:
            self.failed.add(tid)
            print(self.line(f"FAILED {self.trials[tid].label}: {error}"), file=self.out, flush=True)


def _callback(progress: Progress):
    from ray import tune

    def tid(trial) -> str:
        return Trial.from_dict(trial.config["trial"]).id

    class Callback(tune.Callback):
        def on_trial_start(self, iteration, trials, trial, **info):
            progress.started(tid(trial))

        def on_trial_complete(self, iteration, trials, trial, **info):
            progress.ended(tid(trial), True)

        def on_trial_error(self, iteration, trials, trial, **info):
            error = _last_error_line(trial)
            progress.ended(tid(trial), False, error)

    return Callback()


def _last_error_line(trial) -> str:
    """The last line of a failed Tune trial's error (its exception), or where to look."""
    path = getattr(trial, "error_file", None) or ""
    try:
        lines = [l for l in open(path).read().strip().splitlines() if l.strip()]
        return lines[-1].strip() if lines else path
    except OSError:
        return f"see {path}" if path else "see the trial's error file"


def experiment_plan(names, budget: Budget, algos, seeds) -> tuple[dict, dict]:
    """``(trials, plans)``: every trial of the named experiments (shared ones once) and each
    experiment's plan."""
    trials: dict[str, Trial] = {}
    plans = {}
    for name in names:
        p = plan(name, budget, algos, seeds)
        trials.update(p["trials"])
        plans[name] = p
    return trials, plans


def _check_root_and_archive(root: str, archive: str) -> None:
    """Refuse in one line, before anything is created: a ``--root`` that is not a directory (or a
    path to create one), an ``--archive`` that is not a file (or a path to create one), and an
    existing archive that :func:`read_archive` would refuse."""
    from baselines.common.config import check_output_dir
    from baselines.common.run import check_output_file

    check_output_dir("--root", root)
    if archive:
        check_output_file(archive, "--archive")
        if os.path.lexists(archive):
            check_archive(archive)


def _read_plan(path: str, name: str) -> dict:
    try:
        with open(path) as f:
            data = json.load(f)
    except ValueError as error:
        raise ValueError(f"{path} is not JSON ({error})") from None
    return validate_plan(data, path, name)


def run_experiments(names, budget: Budget, algos=DEFAULT_ALGOS, seeds=DEFAULT_SEEDS, root: str = "experiments",
                    address: str = "", jobs: int = 0, out=sys.stdout, archive: str = "", wait: bool = False,
                    device: str = "cpu", gpus_per_trial: float = 1.0) -> dict:
    """Run the named experiments' trials that are not done yet on Ray Tune; write each
    experiment's ``plan.json`` (with the learners and seeds of earlier runs of the same budget, so
    its report covers them all). Returns ``{"done": [...], "failed": [...], "skipped": [...]}``
    (skipped: trials whose parent failed). ``jobs``: trials at once on the local machine (0: its
    CPU count); with ``address``, the cluster's CPUs decide (the root must be a path every node
    sees). ``device``: where the trials of a ``warp`` budget train (:func:`train_trial`); on a
    GPU (``cuda``) each such trial also takes ``gpus_per_trial`` of Ray's GPUs (0.25: four share
    one).

    The root is locked (:func:`lock_root`) while this runs: another command on it is refused in
    one line (:class:`~baselines.common.run.InUse`), or with ``wait`` waits for it. A root or
    archive it cannot use, and an archived or earlier plan with a bad value, are refused in one
    line before any work."""
    root = os.path.abspath(root)
    _check_root_and_archive(root, archive)
    os.makedirs(root, exist_ok=True)
    with lock_root(root, wait, out):
        return _run_experiments(names, budget, algos, seeds, root, address, jobs, out, archive, device,
                                gpus_per_trial)


def _run_experiments(names, budget, algos, seeds, root, address, jobs, out, archive, device="cpu",
                     gpus_per_trial=1.0) -> dict:
    from baselines.common.run import write_json

    if archive and os.path.exists(archive):  # earlier sittings' plans and trials, before this one's plans
        print(f"{read_archive(archive, root)} trials unpacked from {archive}", file=out, flush=True)
    trials, _ = experiment_plan(names, budget, algos, seeds)
    earlier = {name: _read_plan(os.path.join(root, name, "plan.json"), name) for name in names
               if os.path.exists(os.path.join(root, name, "plan.json"))}  # all checked before any is written
    for name in names:
        # the plan (what the report covers) keeps the learners and seeds of earlier runs of this budget
        path, known_algos, known_seeds = os.path.join(root, name, "plan.json"), list(algos), list(seeds)
        if name in earlier:
            old = earlier[name]
            if Budget(**old["budget"]) == budget:  # (a plan written before a field existed: its default)
                known_algos = list(dict.fromkeys(old["algos"] + known_algos))
                known_seeds = list(dict.fromkeys(old["seeds"] + known_seeds))
            else:
                print(f"{name}: a plan of another budget ({old.get('budget', {}).get('name')}) is replaced; its trials "
                      "stay in trials/", file=out)
        p = plan(name, budget, known_algos, known_seeds)
        os.makedirs(os.path.join(root, name), exist_ok=True)
        write_json(path, {
            "experiment": name, "budget": dataclasses.asdict(budget), "algos": known_algos, "seeds": known_seeds,
            "trials": {tid: t.to_dict() for tid, t in p["trials"].items()}, "parts": p["parts"]})
    print(f"{len(trials)} trials ({', '.join(names)}; budget {budget.name}: T={budget.steps}, "
          f"N={list(budget.fault_steps)}, L={budget.transfer_steps}): ", end="", file=out)
    return run_trials(trials, root, address, jobs, out, archive, device=device, gpus_per_trial=gpus_per_trial)


def run_trials(trials: dict, root: str, address: str = "", jobs: int = 0, out=sys.stdout, archive: str = "",
               wait: bool = False, device: str = "cpu", gpus_per_trial: float = 1.0) -> dict:
    """Run the ``trials`` (``{id: Trial}``) not done yet under ``root`` on Ray Tune, each as soon
    as the trial it continues is done (:func:`_ready_searcher`), with the root locked; see
    :func:`run_experiments` (and the module for ``archive``)."""
    root = os.path.abspath(root)
    _check_root_and_archive(root, archive)
    os.makedirs(root, exist_ok=True)
    with lock_root(root, wait, out):
        return _run_trials(trials, root, address, jobs, out, archive, device, gpus_per_trial)


def _placement(config: dict, device: str, gpus_per_trial: float):
    """Tune's resource request for the trial of ``config`` (:func:`trial_resources`)."""
    from ray import tune

    resources = trial_resources(Trial.from_dict(config["trial"]), device, gpus_per_trial)
    return tune.PlacementGroupFactory([{key.upper(): value for key, value in resources.items()}])


def _ready_searcher(todo: dict, root: str, device: str, skipped: list, progress, out):
    """The Tune search algorithm that hands out ``todo``'s trials in dependency order, each as
    soon as the trial it continues is done, not a wave at a time: a continuation starts while
    unrelated trials still run, so no core waits for a wave's slowest trial; a ready continuation
    goes before a trial from scratch. A trial whose parent failed (or was skipped) is skipped,
    with a line, and appended to ``skipped``."""
    from ray.tune.search import Searcher

    order = [t for wave in waves(todo) for t in wave]

    class Ready(Searcher):
        def __init__(self):
            super().__init__()
            self.pending = list(order)
            self.failed: set[str] = set()
            self.given: dict[str, str] = {}  # Tune's trial id -> the trial's

        def suggest(self, trial_id):
            for t in list(self.pending):  # topological: a skipped parent is seen before its children
                if t.parent in self.failed or t.parent in skipped or (
                        t.parent and t.parent not in todo and not is_done(root, t.parent)):  # nothing will train it
                    self.pending.remove(t)
                    skipped.append(t.id)
                    progress.failed.add(t.id)
                    print(progress.line(f"skipped {t.label}: the trial it continues did not finish"), file=out,
                          flush=True)
            # continuations of done trials first: a chain finishes before new ones start, so a
            # sitting cut short leaves fewer parents whose checkpoints are still needed
            ready = [t for t in self.pending if t.parent and is_done(root, t.parent)] or \
                [t for t in self.pending if not t.parent]
            if ready:
                t = ready[0]
                self.pending.remove(t)
                self.given[trial_id] = t.id
                return {"trial": t.to_dict(), "root": root, "device": device}
            return Searcher.FINISHED if not self.pending else None

        def save(self, checkpoint_path):  # what is done is on disk (trial.json): nothing else to keep
            pass

        def restore(self, checkpoint_path):
            pass

        def on_trial_complete(self, trial_id, result=None, error=False):
            tid = self.given.get(trial_id)
            if tid is not None and (error or not is_done(root, tid)):
                self.failed.add(tid)

    return Ready()


def trial_resources(trial: Trial, device: str, gpus_per_trial: float) -> dict:
    """What Ray reserves for ``trial``: one CPU; a ``warp`` trial on a GPU also ``gpus_per_trial``."""
    if trial.backend == "warp" and device.startswith("cuda"):
        return {"cpu": 1, "gpu": gpus_per_trial}
    return {"cpu": 1}


def _run_trials(trials: dict, root: str, address: str, jobs: int, out, archive: str, device: str = "cpu",
                gpus_per_trial: float = 1.0) -> dict:
    import ray
    from ray import tune

    unpacked = read_archive(archive, root) if archive and os.path.exists(archive) else 0
    if unpacked:  # run_experiments unpacks first; a direct call unpacks here
        print(f"{unpacked} trials unpacked from {archive}", file=out, flush=True)
    reopened = _reopen_archived_parents(root, trials)
    if reopened:
        print(f"{len(reopened)} archived trials train again for the checkpoints their continuations need", file=out)
    done = {tid for tid in trials if is_done(root, tid)}
    todo = {tid: t for tid, t in trials.items() if tid not in done}
    jobs = jobs or os.cpu_count() or 1
    progress = Progress(trials, done, jobs, out)
    if archive:
        progress.on_done = lambda: write_archive(root, archive)
    print(f"{len(done)} done, {len(todo)} to run", file=out, flush=True)
    if not todo:
        return {"done": sorted(done), "failed": [], "skipped": []}
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False, configure_logging=False)
    skipped: list[str] = []
    ready = _ready_searcher(todo, root, device, skipped, progress, out)
    tuner = tune.Tuner(
        tune.with_resources(_tune_trial, lambda config: _placement(config, device, gpus_per_trial)),
        tune_config=tune.TuneConfig(search_alg=ready, num_samples=len(todo), reuse_actors=True,
                                    max_concurrent_trials=jobs if not address else None),
        run_config=tune.RunConfig(name=f"trials_{time.strftime('%Y%m%d-%H%M%S')}",
                                  storage_path=os.path.join(root, ".ray"), verbose=0,
                                  callbacks=[_callback(progress)],
                                  failure_config=tune.FailureConfig(max_failures=0)),
    )
    tuner.fit()
    failed = sorted(progress.failed - set(skipped))
    return {"done": sorted(progress.done), "failed": failed, "skipped": skipped}
