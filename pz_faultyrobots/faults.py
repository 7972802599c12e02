"""Env-agnostic fault model: what breaks, how, and when.

A :class:`Fault` is a frozen, validated specification of one malfunction:

* **what** — ``target``: one name (a leg, an actuator, an agent id; the env decides which
  names exist) or a tuple of candidate names, one of which is drawn per episode;
* **how** — ``kind`` and ``magnitude``:

  ==================  =========================================================  ==============
  kind                effect on each targeted actuator / reading                 magnitude
  ==================  =========================================================  ==============
  ``dead``            applied control 0                                          none
  ``stuck``           applied control frozen at its value when the fault began   none
  ``weak``            applied control × magnitude                                in [0, 1], 0.5
  ``noisy``           applied control + N(0, magnitude²), clipped to its range   (0, 100], 0.1
  ``delay``           applied control is the command from ``magnitude`` steps    int in
                      earlier (0 before the episode had that many steps)         [1, 1000], 5
  ``inverted``        applied control × −1 (a wiring fault)                      none
  ``sensor_noise``    readings + N(0, magnitude²)                                (0, 100], 0.1
  ``sensor_dropout``  readings read 0                                            none
  ``sensor_stuck``    readings frozen at their value when the fault began        none
  ``mass``            the target's bodies' mass and inertia × magnitude          in [0.1, 10],
                      (a denser part of the same shape)                          2.0
  ``friction``        the target's geoms' friction × magnitude, and their        in [0.1, 10],
                      contacts take it (see below)                               0.5
  ``damping``         the target's joints' damping × magnitude                   in [0.1, 10],
                                                                                 5.0
  ==================  =========================================================  ==============

The last three are *physical perturbations* (:data:`PHYSICAL_KINDS`): they change the env's
``MjModel`` — ``body_mass``, ``body_inertia`` (and with them ``body_subtreemass`` and ``dof_M0``,
the constant mass matrix of MuJoCo's "simple" bodies, as ``mj_setConst`` derives them),
``geom_friction``, ``geom_priority`` and ``dof_damping`` — while the fault is active, and write
the healthy values back, exactly, when its window ends or its episode does. Every value is
computed from the healthy model (faults on the same part multiply), never from the last one.
MuJoCo gives a contact the larger of its two geoms' frictions, so a slipperier foot would not slip
on a floor of friction 1: a ``friction`` fault also raises its geoms' ``geom_priority`` above every
other geom's, so that their contacts take their own (scaled) friction. The other constants that
``mj_setConst`` derives from the masses (``dof_invweight0`` and the like: the regularisation of
soft contacts) keep their healthy values, as when a domain-randomisation tool writes
``body_mass``. A physical fault marks its target in the fault mask and leaves the health values
at 1 (the motors work; the leg is heavier, slipperier or stiffer).

* **when** — ``start_episode``/``end_episode`` (episodes are numbered from 0 by each
  ``reset()`` of an env instance, across its whole life), ``start_step``/``end_step`` (time
  inside the episode: the number of env steps taken so far; an actuator fault active at time
  ``t`` changes the control of the step taken from ``t``, a sensor fault active at time ``t``
  changes the observation returned once ``t`` steps are taken, ``t = 0`` being the reset
  observation), and ``probability`` (drawn once per episode from the env's seeded RNG). All
  windows are half-open: ``start <= x < end``; ``None`` means no end. Episode and step numbers
  are ints in [0, 2**63-1] (:data:`~pz_faultyrobots.arguments.MAX_COUNT`, the largest int64);
  ``probability`` is a number in [0, 1].

The bounds on magnitudes (:data:`MAX_DELAY`, :data:`MAX_STD`) keep every fault one that an env
can simulate at its usual speed: a delay of a million steps would hold a million-row history.
A value of the wrong type (a ``bool`` or a string for a number, a float for a step count)
raises ``TypeError``, a value out of its range ``ValueError``; both name the field and its range.
A ``Fault`` knows no env: its target names are checked only when the schedule is set on an env
(``faults=`` or ``env.set_faults``), which raises ``ValueError`` naming the env's valid targets
and leaves the env exactly as it was.

A fault prints as one line that parses back to the same fault::

    >>> f = Fault.parse("weak(leg_1|leg_4, magnitude=0.3, start_episode=30000)")
    >>> str(f)
    'weak(leg_1|leg_4, magnitude=0.3, start_episode=30000)'
    >>> Fault.parse(str(f)) == f
    True

Envs apply faults through :class:`FaultInjector`, which knows only index tables (which
actuators and which entries of the sensor-reading vector each target name covers); the
physics of each env stays its own.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from pz_faultyrobots.arguments import MAX_COUNT, check_real, count_text, is_int, is_real, shown

__all__ = [
    "ACTUATOR_KINDS",
    "FAULT_KINDS",
    "MAX_DELAY",
    "MAX_FACTOR",
    "MAX_STD",
    "MIN_FACTOR",
    "PHYSICAL_KINDS",
    "PHYSICAL_PARTS",
    "SENSOR_KINDS",
    "Fault",
    "FaultInjector",
    "FaultTarget",
    "parse_faults",
]

ACTUATOR_KINDS = ("dead", "stuck", "weak", "noisy", "delay", "inverted")
SENSOR_KINDS = ("sensor_noise", "sensor_dropout", "sensor_stuck")
PHYSICAL_KINDS = ("mass", "friction", "damping")
FAULT_KINDS = ACTUATOR_KINDS + SENSOR_KINDS + PHYSICAL_KINDS

#: Default magnitude of the kinds that take one; the other kinds take none.
DEFAULT_MAGNITUDE = {"weak": 0.5, "noisy": 0.1, "delay": 5, "sensor_noise": 0.1,
                     "mass": 2.0, "friction": 0.5, "damping": 5.0}
#: The range of a physical perturbation's factor: a tenth to ten times the healthy value (a leg
#: ten times lighter or heavier, a foot on ice or on rubber, a joint free or seized).
MIN_FACTOR, MAX_FACTOR = 0.1, 10.0
#: What part of the model each physical kind needs its target to cover (a :class:`FaultTarget` field).
PHYSICAL_PARTS = {"mass": "bodies", "friction": "geoms", "damping": "dofs"}
_ACTUATOR_SET = frozenset(ACTUATOR_KINDS)
_PHYSICAL_FIELDS = ("body_mass", "body_inertia", "body_subtreemass", "dof_M0", "geom_friction", "geom_priority",
                    "dof_damping")
#: Longest ``delay``, in env steps (longer than an Ant-v5 episode: every delay that can matter).
MAX_DELAY = 1000
#: Largest standard deviation of ``noisy`` and ``sensor_noise`` (100 control ranges: beyond it
#: a noisy control is a coin flip between its bounds anyway).
MAX_STD = 100.0

_WINDOW_FIELDS = ("start_episode", "end_episode", "start_step", "end_step")
_NAME = re.compile(r"[A-Za-z_][\w.\-]*")  # used with fullmatch: no trailing newline slips through


@dataclasses.dataclass(frozen=True, repr=False)
class Fault:
    """One malfunction: what, how, when. See the module docstring for the semantics.

    :param target: a target name (an identifier: letters, digits, ``_``, ``.``, ``-``, not starting
        with a digit), or a list/tuple of distinct candidate names (one drawn per episode).
    :param kind: one of :data:`FAULT_KINDS` (a str).
    :param magnitude: the kind's parameter (see the table for each kind's range); ``None`` takes
        its default; the kinds without a parameter take only ``None``.
    :param start_episode: first episode (0-based) in which the fault can be active; an int in
        [0, 2**63-1].
    :param end_episode: first episode in which it no longer is (``None``: never ends); an int in
        (start_episode, 2**63-1].
    :param start_step: first time step inside an episode at which it is active; an int in
        [0, 2**63-1].
    :param end_step: first time step at which it no longer is (``None``: end of episode); an int in
        (start_step, 2**63-1].
    :param probability: chance that the fault happens in an episode of its window; a number in
        [0, 1].
    """

    target: str | tuple[str, ...]
    kind: str = "dead"
    magnitude: float | int | None = None
    start_episode: int = 0
    end_episode: int | None = None
    start_step: int = 0
    end_step: int | None = None
    probability: float = 1.0

    def __post_init__(self):
        target = self.target
        if isinstance(target, str):
            names = (target,)
        elif isinstance(target, Sequence) and not isinstance(target, bytes):
            names = tuple(target)
            if len(names) == 1:
                target = names[0]
            else:
                target = names
        else:
            raise TypeError(f"Fault target must be a str or a tuple of str, got {shown(target)}")
        if not names:
            raise ValueError("Fault target: at least one target name is needed")
        for name in names:
            if not isinstance(name, str):
                raise TypeError(f"Fault target names must be str identifiers, got {shown(name)} "
                                f"({type(name).__name__})")
            if not _NAME.fullmatch(name):
                raise ValueError(f"Fault target names must be identifiers (letters, digits, _ . -, not starting "
                                 f"with a digit), got {shown(name)}")
        if len(set(names)) != len(names):
            raise ValueError(f"Fault target candidates repeat a name: {names}")
        object.__setattr__(self, "target", target)

        if not isinstance(self.kind, str):
            raise TypeError(f"Fault kind must be a str, one of: {', '.join(FAULT_KINDS)}; got {shown(self.kind)}")
        if self.kind not in FAULT_KINDS:
            raise ValueError(
                f"Unknown fault kind {shown(self.kind)}; valid kinds: {', '.join(FAULT_KINDS)}"
            )
        object.__setattr__(self, "magnitude", _check_magnitude(self.kind, self.magnitude))

        for name in _WINDOW_FIELDS:
            value = getattr(self, name)
            if value is None and name.startswith("end"):
                continue
            if not is_int(value):
                raise TypeError(f"Fault {name} must be an int in [0, {count_text(MAX_COUNT)}]"
                                f"{' or None' if name.startswith('end') else ''}, got {shown(value)} "
                                f"({type(value).__name__})")
            if not 0 <= value <= MAX_COUNT:
                raise ValueError(f"Fault {name} must be an int in [0, {count_text(MAX_COUNT)}], got {shown(value)}")
            object.__setattr__(self, name, int(value))
        for start, end in (("start_episode", "end_episode"), ("start_step", "end_step")):
            if getattr(self, end) is not None and getattr(self, end) <= getattr(self, start):
                raise ValueError(
                    f"Fault {end} ({getattr(self, end)}) must be > {start} ({getattr(self, start)})"
                )
        p = check_real("Fault probability", self.probability, 0.0, 1.0) + 0.0  # -0.0 prints as 0
        object.__setattr__(self, "probability", p)

    # -- views ---------------------------------------------------------------------------
    @property
    def candidates(self) -> tuple[str, ...]:
        """The target names as a tuple (one name when the target is fixed)."""
        return (self.target,) if isinstance(self.target, str) else self.target

    @property
    def is_sensor(self) -> bool:
        """Whether the fault corrupts readings (observations) rather than controls."""
        return self.kind in SENSOR_KINDS

    @property
    def is_physical(self) -> bool:
        """Whether the fault changes the model (mass, friction, damping) rather than a signal."""
        return self.kind in PHYSICAL_KINDS

    def in_episode_window(self, episode: int) -> bool:
        """Whether episode number ``episode`` lies in ``[start_episode, end_episode)``."""
        return self.start_episode <= episode and (
            self.end_episode is None or episode < self.end_episode
        )

    def in_step_window(self, t: int) -> bool:
        """Whether time step ``t`` lies in ``[start_step, end_step)``."""
        return self.start_step <= t and (self.end_step is None or t < self.end_step)

    # -- one-line string form ------------------------------------------------------------
    def __str__(self) -> str:
        parts = ["|".join(self.candidates)]
        if self.magnitude is not None:
            parts.append(f"magnitude={self.magnitude!r}")
        defaults = {"start_episode": 0, "end_episode": None, "start_step": 0, "end_step": None}
        for name in _WINDOW_FIELDS:
            if getattr(self, name) != defaults[name]:
                parts.append(f"{name}={getattr(self, name)}")
        if self.probability != 1.0:
            parts.append(f"probability={self.probability!r}")
        return f"{self.kind}({', '.join(parts)})"

    def __repr__(self) -> str:
        return f"Fault.parse({str(self)!r})"

    @classmethod
    def parse(cls, text: str) -> Fault:
        """Parse the one-line form ``kind(target[|target...][, key=value]...)``.

        Keys are the field names (``magnitude``, ``start_episode``, ``end_episode``,
        ``start_step``, ``end_step``, ``probability``); spaces are free.
        """
        if not isinstance(text, str):
            raise TypeError(f"Fault.parse takes a str, got {type(text).__name__}")
        match = re.fullmatch(r"\s*([A-Za-z_]+)\s*\((.*)\)\s*", text)
        if not match:
            raise ValueError(
                f"Cannot parse fault {text!r}; expected 'kind(target[|target...][, key=value]...)',"
                f" e.g. 'dead(leg_1, start_episode=100)'"
            )
        kind, body = match.group(1), match.group(2)
        items = [item.strip() for item in body.split(",")]
        if not items[0] or "=" in items[0]:
            raise ValueError(f"Fault {text!r} names no target")
        targets = tuple(name.strip() for name in items[0].split("|"))
        kwargs: dict[str, object] = {}
        for item in items[1:]:
            key, sep, value = (s.strip() for s in item.partition("="))
            if not sep or not key or not value:
                raise ValueError(f"Fault {text!r}: expected key=value, got {item!r}")
            if key not in ("magnitude", "probability", *_WINDOW_FIELDS):
                raise ValueError(
                    f"Fault {text!r}: unknown key {key!r}; valid keys: magnitude, probability, "
                    + ", ".join(_WINDOW_FIELDS)
                )
            if key in kwargs:
                raise ValueError(f"Fault {text!r}: {key} given twice")
            kwargs[key] = _parse_number(value, key, text)
        return cls(target=targets, kind=kind, **kwargs)


_INT_TEXT = re.compile(r"[+-]?[0-9](?:_?[0-9])*")


def _parse_number(value: str, key: str, text: str):
    """The number ``value`` of ``key=value`` in the fault string ``text``: an int for the episode
    and step numbers, a float otherwise (``Fault`` checks its range)."""
    if key in _WINDOW_FIELDS:
        if not _INT_TEXT.fullmatch(value):
            try:
                float(value)
                what = "is not an int"
            except ValueError:
                what = "is not a number"
            raise ValueError(f"Fault {shown(text)}: {key}={shown(value)} {what}; {key} is an int in "
                             f"[0, {count_text(MAX_COUNT)}]")
        if len(value) > 40:  # far beyond 2**63-1 (and Python's limit on converting long digit strings)
            raise ValueError(f"Fault {shown(text)}: {key} must be an int in [0, {count_text(MAX_COUNT)}], "
                             f"got a number of {len(value)} characters")
        return int(value)
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"Fault {shown(text)}: {key}={shown(value)} is not a number") from None


def _as_float(value, what: str) -> float:
    """``value`` as a finite float, or a ``ValueError`` (ints too large for a float included)."""
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ValueError(f"Fault {what} must be a finite number, got {shown(value)}")
    return number


def _check_magnitude(kind: str, magnitude):
    if kind not in DEFAULT_MAGNITUDE:
        if magnitude is not None:
            raise ValueError(f"Fault kind {kind!r} takes no magnitude (only None), got {shown(magnitude)}")
        return None
    if magnitude is None:
        return DEFAULT_MAGNITUDE[kind]
    ranges = {"delay": f"a whole number of steps in [1, {MAX_DELAY}]", "weak": "a gain in [0, 1]",
              **dict.fromkeys(PHYSICAL_KINDS, f"a factor in [{MIN_FACTOR:g}, {MAX_FACTOR:g}]")}
    wanted = ranges.get(kind, f"a standard deviation in (0, {MAX_STD:g}]")
    if not is_real(magnitude):
        raise TypeError(f"Fault magnitude of {kind!r} must be a number, {wanted}; got {shown(magnitude)} "
                        f"({type(magnitude).__name__})")
    value = _as_float(magnitude, f"magnitude of {kind!r} ({wanted})")
    if kind == "delay":
        if int(value) != value or not 1 <= value <= MAX_DELAY:
            raise ValueError(f"Fault magnitude of 'delay' is {wanted}, got {shown(magnitude)}")
        return int(value)
    if kind == "weak":
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"Fault magnitude of 'weak' is {wanted}, got {shown(magnitude)}")
        value += 0.0  # -0.0 is 0 (and prints so)
    elif kind in PHYSICAL_KINDS:
        if not MIN_FACTOR <= value <= MAX_FACTOR:
            raise ValueError(f"Fault magnitude of {kind!r} is {wanted}, got {shown(magnitude)}")
    elif not 0.0 < value <= MAX_STD:
        raise ValueError(f"Fault magnitude of {kind!r} is {wanted}, got {shown(magnitude)}")
    return value


def parse_faults(faults) -> tuple[Fault, ...]:
    """Normalise a fault schedule: ``None``, a :class:`Fault`, a string, or an iterable of those."""
    if faults is None:
        return ()
    if isinstance(faults, (Fault, str)):
        faults = [faults]
    if isinstance(faults, (bytes, Mapping)) or not isinstance(faults, Iterable):
        raise TypeError(f"faults must be None, a Fault, a fault string or a list of them, got {shown(faults)} "
                        f"({type(faults).__name__})")
    out = []
    for fault in faults:
        if isinstance(fault, str):
            fault = Fault.parse(fault)
        elif not isinstance(fault, Fault):
            raise TypeError(f"faults must hold Fault objects or fault strings, got {shown(fault)} "
                            f"({type(fault).__name__})")
        out.append(fault)
    return tuple(out)


def check_targets(schedule: tuple[Fault, ...], valid: Iterable[str] | Mapping[str, FaultTarget]) -> None:
    """Raise ``ValueError`` naming the valid targets when a fault of ``schedule`` names another;
    given the env's table of :class:`FaultTarget`, also when a physical fault names a target
    without the part it changes (a soccer player's single drive has no body of its own)."""
    table = valid if isinstance(valid, Mapping) else None
    valid = list(valid)
    names = set(valid)
    for fault in schedule:
        for name in fault.candidates:
            if name not in names:
                raise ValueError(
                    f"Unknown fault target {name!r} in {fault} for this env (a Fault is checked against "
                    "an env's targets when it is set on one); valid targets: " + ", ".join(valid)
                )
            if table is not None and fault.is_physical:
                part = PHYSICAL_PARTS[fault.kind]
                if not len(getattr(table[name], part)):
                    having = [n for n in valid if len(getattr(table[n], part))]
                    raise ValueError(f"Fault {fault}: target {name!r} has no {part} for a {fault.kind!r} fault to "
                                     f"change; targets that have: {', '.join(having) or 'none in this env'}")


def _no_index() -> np.ndarray:
    return np.zeros(0, dtype=np.intp)


@dataclasses.dataclass(frozen=True)
class FaultTarget:
    """What one target name covers in an env: actuator indices and sensor-reading indices, and
    for the physical perturbations the model's bodies, geoms and degrees of freedom (empty where
    the target has none)."""

    actuators: np.ndarray
    readings: np.ndarray
    bodies: np.ndarray = dataclasses.field(default_factory=_no_index)
    geoms: np.ndarray = dataclasses.field(default_factory=_no_index)
    dofs: np.ndarray = dataclasses.field(default_factory=_no_index)


class _EpisodeFault:
    """A fault drawn for the current episode, with its target resolved to index arrays."""

    __slots__ = ("fault", "name", "actuators", "readings", "target", "frozen", "started")

    def __init__(self, fault: Fault, name: str, target: FaultTarget):
        self.fault = fault
        self.name = name
        self.actuators = target.actuators
        self.readings = target.readings
        self.target = target
        self.frozen: np.ndarray | None = None
        self.started = False


class FaultInjector:
    """Applies a fault schedule to an env's control vector and sensor-reading vector.

    The env gives a table from each valid target name to a :class:`FaultTarget`, the control
    range, and calls, in this order: :meth:`begin_episode` at every reset (after it has drawn
    its own initial state), :meth:`apply_controls` on the clipped command of every step,
    :meth:`apply_readings` on every observation's reading vector. An env with physical
    perturbations also gives its model once (:meth:`bind_model`) and calls
    :meth:`apply_physics` whenever its step count changes or its faults do (after a reset, a step,
    a new schedule): the model then holds the fields of the step about to be taken. Randomness (which episodes a
    probabilistic fault hits, which candidate is drawn, the noise) comes from the generator the
    env passes to :meth:`seed`, so one seed reproduces everything.
    """

    def __init__(
        self,
        targets: Mapping[str, FaultTarget],
        ctrl_low: np.ndarray,
        ctrl_high: np.ndarray,
        faults=None,
    ):
        self.targets = dict(targets)
        self.ctrl_low = np.asarray(ctrl_low, dtype=np.float64)
        self.ctrl_high = np.asarray(ctrl_high, dtype=np.float64)
        self.n_actuators = len(self.ctrl_low)
        self.rng = np.random.default_rng()
        self.episode = -1
        self._history = np.zeros((1, self.n_actuators))
        self._last_ctrl = np.zeros(self.n_actuators)
        self._model = None
        self._physics_on: tuple[_EpisodeFault, ...] = ()  # the physical faults the model holds now
        self._set_drawn([])
        self.schedule: tuple[Fault, ...] = ()
        self.set_schedule(faults)

    def bind_model(self, model) -> None:
        """Let the physical perturbations act on ``model`` (the env's ``MjModel``, healthy now):
        its healthy fields are kept, and every change is computed from them."""
        self._model = model
        self._healthy = {name: getattr(model, name).copy() for name in _PHYSICAL_FIELDS}
        self._top_priority = int(model.geom_priority.max()) + 1
        self._scratch = None  # a copy of the model for mj_setConst, made on the first mass fault
        self._physics_on = ()

    def _mass_constants(self, mass: np.ndarray, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``body_subtreemass`` and ``dof_M0`` of the model with these masses, from ``mj_setConst``
        on a scratch copy: MuJoCo takes a "simple" body's (slide joints and the like, a soccer
        player) mass matrix from ``dof_M0``, not from ``body_mass``."""
        import copy

        import mujoco

        if self._scratch is None:
            self._scratch = copy.deepcopy(self._model)
            self._scratch_data = mujoco.MjData(self._scratch)
        scratch = self._scratch
        scratch.body_mass[:], scratch.body_inertia[:] = mass, inertia
        mujoco.mj_setConst(scratch, self._scratch_data)
        return scratch.body_subtreemass.copy(), scratch.dof_M0.copy()

    # -- schedule ------------------------------------------------------------------------
    def set_schedule(self, faults) -> None:
        """Validate and install a new schedule; if an episode is running, redraw it now — unless
        the faults whose episode window holds the running episode are the same as before (a
        schedule that only changes later episodes, as fault-aware training's does after every
        reset), which keeps the episode's draws, frozen values and random stream as they are.

        All or nothing: on any error (an unparsable fault, a target this env does not have) the
        injector is exactly as before. A running episode's command history is kept (as far as the
        new longest ``delay`` reaches), so a delay fault keeps its past commands.
        """
        schedule = parse_faults(faults)
        check_targets(schedule, self.targets)
        depth = max((f.magnitude for f in schedule if f.kind == "delay"), default=0)
        history = self._history
        if history.shape[0] != depth + 1:
            history = np.zeros((depth + 1, self.n_actuators))
            kept = min(len(history), len(self._history))
            history[:kept] = self._history[:kept]
        episode = self.episode
        unchanged = episode >= 0 and ([f for f in schedule if f.in_episode_window(episode)]
                                      == [f for f in self.schedule if f.in_episode_window(episode)])
        if episode >= 0 and not unchanged:
            rng_state = self.rng.bit_generator.state
            try:
                drawn = self._drawn_for(schedule)
            except BaseException:
                self.rng.bit_generator.state = rng_state
                raise
            self._set_drawn(drawn)
        self.schedule = schedule
        self._history = history

    def seed(self, rng: np.random.Generator) -> None:
        """Use ``rng`` for every fault draw and every noise sample from now on."""
        self.rng = rng

    def begin_episode(self) -> None:
        """Start the next episode: count it, clear histories, draw its faults."""
        self.episode += 1
        self._history[:] = 0.0
        self._last_ctrl[:] = 0.0
        self._draw()

    def _draw(self) -> None:
        self._set_drawn(self._drawn_for(self.schedule))

    def _drawn_for(self, schedule) -> list[_EpisodeFault]:
        """The faults of ``schedule`` that hit this episode, drawn from the injector's RNG."""
        drawn = []
        for fault in schedule:
            # Draw for every fault in every episode so that the random stream, and with it
            # every later episode, does not depend on which windows are open.
            happens = self.rng.random() < fault.probability
            pick = int(self.rng.integers(len(fault.candidates))) if len(fault.candidates) > 1 else 0
            if happens and fault.in_episode_window(self.episode):
                name = fault.candidates[pick]
                drawn.append(_EpisodeFault(fault, name, self.targets[name]))
        return drawn

    def _set_drawn(self, drawn: list[_EpisodeFault]) -> None:
        self._drawn = drawn
        self._actuator_drawn = [d for d in drawn if d.fault.kind in _ACTUATOR_SET]
        self._sensor_drawn = [d for d in drawn if d.fault.is_sensor]
        self._physical_drawn = [d for d in drawn if d.fault.is_physical]

    # -- queries -------------------------------------------------------------------------
    @property
    def has_episode_faults(self) -> bool:
        """Whether any fault was drawn for this episode (active now or later in it)."""
        return bool(self._drawn)

    def episode_faults(self) -> list[Fault]:
        """The faults drawn for this episode, each with its drawn target."""
        return [dataclasses.replace(d.fault, target=d.name) for d in self._drawn]

    def active(self, t: int) -> list[Fault]:
        """The faults active at time step ``t`` of this episode, each with its drawn target."""
        return [
            dataclasses.replace(d.fault, target=d.name)
            for d in self._drawn
            if d.fault.in_step_window(t)
        ]

    def mask_and_health(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Per actuator: 1 where a fault acts on it or its readings at ``t``; health in [0, 1].

        Health is the product over active faults of ``magnitude`` for ``weak`` and 0 for
        every other kind (a sensor fault makes the actuator's readings untrustworthy).
        """
        mask = np.zeros(self.n_actuators)
        health = np.ones(self.n_actuators)
        for d in self._drawn:
            if d.fault.in_step_window(t):
                idx = d.actuators
                mask[idx] = 1.0
                if not d.fault.is_physical:
                    health[idx] *= d.fault.magnitude if d.fault.kind == "weak" else 0.0
        return mask, health

    # -- physical perturbations -----------------------------------------------------------
    @property
    def physics_changed(self) -> bool:
        """Whether the model may need writing: a physical fault is drawn, or the model holds one."""
        return bool(self._physical_drawn or self._physics_on)

    def apply_physics(self, t: int) -> None:
        """Make the bound model's physical fields those of time step ``t``: the healthy values
        times the factors of the physical faults active at ``t``. Writes only when the set of
        active faults changed (nothing at all in an episode without physical faults)."""
        if not (self._physical_drawn or self._physics_on):
            return
        on = tuple(d for d in self._physical_drawn if d.fault.in_step_window(t))
        held = self._physics_on
        if len(on) == len(held) and all(a is b for a, b in zip(on, held)):
            return
        if self._model is None:
            raise RuntimeError("a physical fault is drawn but no model is bound (FaultInjector.bind_model)")
        model, healthy = self._model, self._healthy
        if not on:
            for name, value in healthy.items():
                getattr(model, name)[:] = value
            self._physics_on = ()
            return
        mass, inertia = healthy["body_mass"].copy(), healthy["body_inertia"].copy()
        friction, priority = healthy["geom_friction"].copy(), healthy["geom_priority"].copy()
        damping = healthy["dof_damping"].copy()
        for d in on:
            factor, kind, target = d.fault.magnitude, d.fault.kind, d.target
            if kind == "mass":
                mass[target.bodies] *= factor
                inertia[target.bodies] *= factor
            elif kind == "friction":
                friction[target.geoms] *= factor
                priority[target.geoms] = self._top_priority
            else:  # damping
                damping[target.dofs] *= factor
        if any(d.fault.kind == "mass" for d in on):
            subtree, m0 = self._mass_constants(mass, inertia)
        else:
            subtree, m0 = healthy["body_subtreemass"], healthy["dof_M0"]
        model.body_mass[:], model.body_inertia[:], model.body_subtreemass[:] = mass, inertia, subtree
        model.dof_M0[:] = m0
        model.geom_friction[:], model.geom_priority[:], model.dof_damping[:] = friction, priority, damping
        self._physics_on = on

    # -- injection -----------------------------------------------------------------------
    def apply_controls(self, command: np.ndarray, t: int) -> np.ndarray:
        """Return the applied control for the clipped ``command`` of the step taken at ``t``."""
        history = self._history
        if history.shape[0] > 1:
            history[1:] = history[:-1]
            history[0] = command
        applied = command
        if self._actuator_drawn:
            applied = command.copy()
            for d in self._actuator_drawn:
                fault = d.fault
                if not fault.in_step_window(t):
                    continue
                idx = d.actuators
                kind = fault.kind
                if kind == "dead":
                    applied[idx] = 0.0
                elif kind == "stuck":
                    if d.frozen is None:
                        d.frozen = self._last_ctrl[idx].copy()
                    applied[idx] = d.frozen
                elif kind == "weak":
                    applied[idx] *= fault.magnitude
                elif kind == "noisy":
                    noisy = applied[idx] + self.rng.normal(0.0, fault.magnitude, len(idx))
                    applied[idx] = np.clip(noisy, self.ctrl_low[idx], self.ctrl_high[idx])
                elif kind == "delay":
                    applied[idx] = history[fault.magnitude, idx]
                else:  # inverted
                    applied[idx] *= -1.0
        self._last_ctrl[:] = applied
        return applied

    def apply_readings(self, readings: np.ndarray, t: int) -> np.ndarray:
        """Return the readings the agents see at ``t`` (a corrupted copy, or ``readings``)."""
        if not self._sensor_drawn:
            return readings
        seen = None
        for d in self._sensor_drawn:
            fault = d.fault
            if not fault.in_step_window(t):
                continue
            if seen is None:
                seen = readings.copy()
            idx = d.readings
            kind = fault.kind
            if kind == "sensor_noise":
                seen[idx] += self.rng.normal(0.0, fault.magnitude, len(idx))
            elif kind == "sensor_dropout":
                seen[idx] = 0.0
            else:  # sensor_stuck
                if d.frozen is None:
                    d.frozen = readings[idx].copy()
                seen[idx] = d.frozen
        return readings if seen is None else seen
