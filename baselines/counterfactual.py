"""A fault run measured against its counterfactual: the healthy continuation of the same checkpoint.

A malfunction trial continues a healthy run's checkpoint at env step ``N`` with a fault; the
healthy run itself goes on from that checkpoint without it. Both are evaluated at the same global
env steps (a budget with ``eval_every``, :class:`baselines.experiment.Budget`): deterministic
episodes under the faults in force, and the healthy run also with each malfunction leg dead.
Comparing the two at equal env steps removes what the review of report 001's first results found
confounded (issue 33): learning that goes on after the fault counts for both runs alike.

Per seed, with ``F(s)`` the fault run's evaluation return at step ``s`` (under its fault),
``H(s)`` the healthy continuation's (healthy) and ``H_f(s)`` the healthy continuation's policy
evaluated with the same fault (what the fault costs a policy that never adapted to it):

* **shortfall** ``H(s) − F(s)``: the return the fault still costs at ``s`` against the run that
  never had it; **relative** ``F(s) / H(s)`` (where ``H(s) > 0``);
* **adaptation** ``F(s) − H_f(s)``: what training with the fault bought over not adapting;
* **immediate cost** ``H(N) − H_f(N)``: the healthy policy at the fault time, with the fault;
* **recovery**: the env steps after ``N`` until ``F(s) ≥ fraction · H(s)`` at a matched step
  (``None``: not within the run).

All are read at matched steps only: the steps both runs were evaluated at, after ``N``.
"""

from __future__ import annotations

import csv
import math

#: a fault run has recovered once its evaluation reaches this share of the healthy continuation's
RECOVERY_FRACTION = 0.9


def read_evaluations(path: str) -> dict[str, dict[int, float]]:
    """``evaluations.csv`` of a run (the run driver's): ``{condition: {env step: mean return}}``.
    The driver's last periodic evaluation and its final one can fall on one step: one is kept."""
    with open(path, newline="") as f:
        return evaluations_of_rows(csv.DictReader(f), path)


def evaluations_of_rows(rows, where: str) -> dict[str, dict[int, float]]:
    """:func:`read_evaluations` of rows of ``evaluations.csv`` (``where`` names them in an error)."""
    out: dict[str, dict[int, float]] = {}
    for row in rows:
        value = float(row["mean_return"])
        if not math.isfinite(value):
            raise ValueError(f"{where}: a non-finite evaluation return at env step {row['env_step']}")
        out.setdefault(row["condition"], {})[int(row["env_step"])] = value
    return out


def _curve(evaluations: dict, condition: str, what: str) -> dict[int, float]:
    if condition not in evaluations:
        raise ValueError(f"{what} has no evaluations under {condition!r}; it has: {', '.join(sorted(evaluations))}")
    return evaluations[condition]


def fault_effects(fault_run: dict, healthy_run: dict, fault_step: int, fault: str | None,
                  fraction: float = RECOVERY_FRACTION) -> dict:
    """The module docstring's measures of one seed's fault run against its healthy continuation.

    :param fault_run: :func:`read_evaluations` of the fault run (its ``"current"`` condition is
        under the fault).
    :param healthy_run: the healthy run's (``"current"``, and ``fault`` as a condition).
    :param fault_step: ``N``, the env step the fault run continued from.
    :param fault: the fault as the healthy run's evaluation condition names it (``"dead(leg_1)"``);
        ``None`` where the healthy run was not evaluated under it (``adaptation`` and
        ``immediate_cost`` are then ``None``).
    :returns: ``steps`` (matched, after ``N``), ``shortfall``, ``relative`` (``None`` where
        ``H(s) <= 0``) and ``adaptation`` per step, ``immediate_cost`` (``None`` when the healthy
        run has no evaluation at ``N``), ``recovery`` (env steps after ``N``, or ``None``) and
        ``recovered``."""
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    f = _curve(fault_run, "current", "the fault run")
    h = _curve(healthy_run, "current", "the healthy run")
    hf = _curve(healthy_run, fault, "the healthy run") if fault is not None else None
    steps = sorted(s for s in f if s > fault_step and s in h and (hf is None or s in hf))
    if not steps:
        raise ValueError(f"the fault run and its healthy continuation share no evaluation step after {fault_step}")
    shortfall = [h[s] - f[s] for s in steps]
    relative = [f[s] / h[s] if h[s] > 0 else None for s in steps]
    adaptation = [f[s] - hf[s] for s in steps] if hf is not None else None
    immediate = h[fault_step] - hf[fault_step] if hf is not None and fault_step in h and fault_step in hf else None
    recovery = next((s - fault_step for s in steps if f[s] >= fraction * h[s]), None)
    return {"steps": steps, "shortfall": shortfall, "relative": relative, "adaptation": adaptation,
            "immediate_cost": immediate, "recovery": recovery, "recovered": recovery is not None}


def at_step(effects: dict, key: str, step: int):
    """``effects[key]`` at matched step ``step`` (``None`` if that step was not matched)."""
    if key not in ("shortfall", "relative", "adaptation"):
        raise ValueError(f"Unknown measure {key!r}; valid: shortfall, relative, adaptation")
    if step not in effects["steps"] or effects[key] is None:
        return None
    return effects[key][effects["steps"].index(step)]
