"""Fault schedules and conditions as the configs write them (the bottom layer: the run config
validates its texts with these before any work).

* :class:`TrainerFault` — "at global episode N (or env step N), add these faults to every env
  copy": the report's "break the leg at episode 30,000" is ``TrainerFault.parse("episode=30000:dead(leg_1)")``.
  Steps are env steps of all copies together (one per copy per step); episodes are finished
  episodes of all copies.
* :func:`parse_conditions` — evaluation conditions from their one-line form.
* :class:`FaultPool` — fault-aware training: each episode one condition of a robustness suite split.
"""

from __future__ import annotations

import dataclasses

import numpy as np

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
        if not isinstance(text, str):
            raise TypeError(f"a fault condition is a ';'-separated fault list or 'none', got {text!r}")
        if not text.strip(" ;"):
            raise ValueError(f"an empty fault condition {text!r}: give 'none' for healthy, or faults like "
                             "'dead(leg_1)'")
        faults = () if text.strip().lower() == "none" else parse_faults([f for f in text.split(";") if f.strip()])
        conditions.append((text.strip(), faults))
    return conditions


class FaultPool:
    """Fault-aware training: every episode of every env copy draws one condition of a robustness
    suite's split (``"standard:train"``, ``"standard@1:train"``; :mod:`pz_faultyrobots.suite`),
    uniformly. The draw of copy ``c``'s episode ``e`` is a pure function of (seed, c, e), so a
    resumed run draws what the run would have. It reaches the env as a schedule of episode
    windows — this episode's condition for this episode only, the next one's for the next — so
    that a copy that resets inside a step starts its next episode already under its condition
    (the first observation included); after each reset the schedule moves on by one episode."""

    def __init__(self, text: str, seed: int):
        from pz_faultyrobots.suite import suite

        self.text, self.seed = text, int(seed)
        name, _, split = text.partition(":")
        name, _, version = name.partition("@")
        if not split:
            raise ValueError(f"a fault pool is 'SUITE[@VERSION]:SPLIT', e.g. 'standard:train'; got {text!r}")
        self.conditions = [c.faults for c in suite(name, version or None, split)]
        self._parsed = [tuple(Fault.parse(f) for f in faults) for faults in self.conditions]  # parsed once

    def _draw(self, copy: int, episode: int) -> int:
        return int(np.random.default_rng([self.seed, 0x9F, copy, episode]).integers(len(self.conditions)))

    def condition(self, copy: int, episode: int) -> tuple[str, ...]:
        """The condition (fault strings) drawn for ``episode`` of ``copy``."""
        return self.conditions[self._draw(copy, episode)]

    def schedule(self, copy: int, episode: int) -> list[str]:
        """The faults of ``copy``'s episodes ``episode`` and ``episode + 1``, each in its window."""
        return [str(dataclasses.replace(f, start_episode=e, end_episode=e + 1))
                for e in (episode, episode + 1) for f in self._parsed[self._draw(copy, e)]]
