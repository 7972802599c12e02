"""The robustness benchmark's fault suites: fixed, versioned lists of fault conditions.

A policy's robustness is its return under each condition of a suite, against its healthy return
on the same episode seeds (``python -m baselines robustness POLICY --suite standard``:
:mod:`baselines.robustness`). The suites are data: a version names one list, and a version never
changes once published; a new list is a new version.

``standard`` (version 1) — the faulty ant, every partition — is:

* **every fault kind on every leg** (``leg_1``..``leg_4``), at three severities — mild,
  moderate, severe (:data:`SEVERITIES`) — for the kinds that take a magnitude, and at one (severe)
  for ``dead``, ``stuck``, ``inverted``, ``sensor_dropout`` and ``sensor_stuck``: the actuator
  faults, the sensor faults and the physical perturbations (``mass``, ``friction``, ``damping``),
  104 conditions;
* **pairs of faults on two legs**: both legs dead, and both legs weak at the severe gain, for each
  of the six pairs of legs, 12 conditions.

Each condition holds from the first step of every episode. The suite is split once, by a rule,
into a ``train`` set and a held-out ``test`` set, so that a method can train on one and report on
the other: kind ``k`` (in :data:`KINDS` order) is held out on leg ``k mod 4`` (every severity), so
every kind and every leg has held-out combinations and no held-out condition is a severity of a
training one; the diagonal pairs (legs 1 and 3, legs 2 and 4) are held out, the side and end pairs
are for training. 30 conditions are ``test``, 86 ``train``.

Every condition has a **severity score** in [0, 1] (:func:`severity`), the budget a worst-case
search spends: 1 is a lost leg (``dead``, ``stuck``, ``inverted``, a sensor gone) or a kind's
severe level; the milder levels lie below it (a gain's loss, a factor's logarithm against the
severe one). A pair's score is the sum of its faults'.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

from pz_faultyrobots.faults import ACTUATOR_KINDS, PHYSICAL_KINDS, SENSOR_KINDS, Fault

__all__ = ["KINDS", "LEGS", "SEVERITIES", "SUITES", "Condition", "severity", "suite"]

LEGS = ("leg_1", "leg_2", "leg_3", "leg_4")
KINDS = ACTUATOR_KINDS + SENSOR_KINDS + PHYSICAL_KINDS
#: the magnitude of each kind at the mild, moderate and severe levels (kinds without a magnitude:
#: one level, severe)
SEVERITIES = {
    "weak": (0.75, 0.5, 0.25),        # the gain left
    "noisy": (0.1, 0.3, 1.0),         # control noise's std (the controls span [-1, 1])
    "delay": (2, 5, 10),              # env steps
    "sensor_noise": (0.05, 0.2, 0.5), # readings' noise std
    "mass": (1.5, 2.5, 5.0),          # the leg's mass and inertia ×
    "friction": (0.5, 0.25, 0.1),     # the leg's friction ×
    "damping": (2.0, 5.0, 10.0),      # the leg's joints' damping ×
}
LEVELS = ("mild", "moderate", "severe")
#: the pairs of legs held out (diagonal), the rest are for training
HELD_OUT_PAIRS = (("leg_1", "leg_3"), ("leg_2", "leg_4"))
PAIR_KINDS = (("dead", None), ("weak", SEVERITIES["weak"][-1]))


@dataclasses.dataclass(frozen=True)
class Condition:
    """One condition of a suite: its faults (strings that parse), what and how hard.

    ``name``: the faults joined by ``"; "`` (what ``python -m baselines evaluate --faults`` takes,
    with ``;``); ``kind``: the fault kind, or ``"dead+dead"`` for a pair; ``targets``: the legs;
    ``level``: 1, 2, 3 (mild, moderate, severe); ``split``: ``"train"`` or ``"test"``."""

    faults: tuple[str, ...]
    kind: str
    targets: tuple[str, ...]
    level: int
    split: str

    @property
    def name(self) -> str:
        return "; ".join(self.faults)

    @property
    def severity(self) -> float:
        return sum(severity(Fault.parse(f)) for f in self.faults)

    def to_dict(self) -> dict:
        return {"name": self.name, "faults": list(self.faults), "kind": self.kind, "targets": list(self.targets),
                "level": self.level, "split": self.split, "severity": round(self.severity, 6)}


def severity(fault: Fault) -> float:
    """The fault's severity score in [0, 1] (module docstring): 1 for a kind without a magnitude,
    else how far its magnitude goes from healthy toward the kind's severe level (beyond it: 1)."""
    kind, m = fault.kind, fault.magnitude
    if kind not in SEVERITIES:
        return 1.0
    severe = SEVERITIES[kind][-1]
    if kind == "weak":
        s = (1.0 - m) / (1.0 - severe)
    elif kind in ("noisy", "delay", "sensor_noise"):
        s = m / severe
    else:  # factors: how far the logarithm goes, either way
        s = abs(math.log(m)) / abs(math.log(severe))
    return min(1.0, max(0.0, s))


def _fault(kind: str, leg: str, magnitude) -> str:
    return str(Fault(leg, kind, magnitude))


def _standard_v1() -> tuple[Condition, ...]:
    out = []
    for k, kind in enumerate(KINDS):
        held_out = LEGS[k % len(LEGS)]
        magnitudes = SEVERITIES.get(kind, (None,))
        for leg in LEGS:
            split = "test" if leg == held_out else "train"
            for level, magnitude in enumerate(magnitudes, start=1 if len(magnitudes) == 3 else 3):
                out.append(Condition((_fault(kind, leg, magnitude),), kind, (leg,), level, split))
    for kind, magnitude in PAIR_KINDS:
        for pair in itertools.combinations(LEGS, 2):
            split = "test" if pair in HELD_OUT_PAIRS else "train"
            out.append(Condition(tuple(_fault(kind, leg, magnitude) for leg in pair), f"{kind}+{kind}", pair, 3, split))
    return tuple(out)


#: suite name -> version -> its conditions
SUITES = {"standard": {"1": _standard_v1()}}
#: each suite's newest version (what a plain name means)
LATEST = {"standard": "1"}
SPLITS = ("train", "test", "all")


def suite(name: str = "standard", version: str | None = None, split: str = "all") -> tuple[Condition, ...]:
    """The conditions of suite ``name`` (its newest version unless ``version``), those of ``split``
    (``train``, ``test`` or ``all``). Unknown names raise ``ValueError`` naming the choices."""
    if name not in SUITES:
        raise ValueError(f"Unknown suite {name!r}; valid: {', '.join(SUITES)}")
    version = LATEST[name] if version is None else str(version)
    if version not in SUITES[name]:
        raise ValueError(f"Unknown version {version!r} of suite {name!r}; valid: {', '.join(SUITES[name])}")
    if split not in SPLITS:
        raise ValueError(f"Unknown split {split!r}; valid: {', '.join(SPLITS)}")
    conditions = SUITES[name][version]
    return conditions if split == "all" else tuple(c for c in conditions if c.split == split)
