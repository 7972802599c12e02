"""The run directory: ``runs/<env>__<algo>__<seed>__<time>/`` and everything written into it.

* ``config.json`` — the configuration in force (written once, at the start);
* ``episodes.csv`` — one row per finished episode of an env copy: env step and slot step at its
  end, episode number, copy, return (mean over the learner's slots), length, whether a fault was
  active, the trainer faults in force, wall time; for soccer twos also the blue (learner) team's
  per-role returns, the purple team's return (when its players are slots too), goals for and
  against and the result (+1 / 0 / −1) from blue's view;
* ``evaluations.csv`` — one row per evaluation and fault condition (soccer: with win rate and goals);
* ``trainer_faults.csv`` — one row per trainer fault fired, at the env step it fired;
* TensorBoard event files: ``charts/`` (every episode), ``eval/``, and the learner's ``train/``
  (and SB3's ``rollout/``, ``time/``), all against env steps;
* ``checkpoints/`` — checkpoints, each one self-contained zip (model, configs, counters, random
  states: :mod:`baselines.common.checkpoint`) written to a temporary file, then renamed;
* ``learning_curve.png`` and ``summary.txt`` at the end (the summary also when a run fails).

Nothing is overwritten: a name that exists gets a numbered suffix. A run that fails before its
first step (on its config, its env or its resume) leaves no directory.
"""

from __future__ import annotations

import csv
import json
import os
import re
import time

EPISODE_COLUMNS = ("env_step", "slot_step", "episode", "copy", "return", "length", "fault_active", "trainer_faults",
                   "time")
#: Soccer twos' reward terms (``info``), each an episode column: the mean over the learner's players.
REWARD_TERMS = ("reward_goal", "reward_existential", "reward_ball_seen", "reward_face_ball", "reward_ball_to_goal",
                "reward_approach_ball", "reward_behind_ball", "reward_guard_goal")
TEAM_COLUMNS = ("return_striker", "return_goalie", "return_purple", "goals_for", "goals_against", "result") + REWARD_TERMS
EVAL_COLUMNS = ("env_step", "episode", "condition", "mean_return", "std_return", "episodes")
FAULT_COLUMNS = ("env_step", "episode", "fault")


def make_run_dir(runs_dir: str, env_id: str, algo: str, seed: int, name: str = "") -> str:
    """Create and return a new run directory inside ``runs_dir``, with a numbered suffix if the
    name is taken — atomically: two runs started at once get two directories."""
    base = name or re.sub(r"[^A-Za-z0-9._\-]", "_", f"{env_id}__{algo}__{seed}__{time.strftime('%Y%m%d-%H%M%S')}")
    if os.path.basename(base) != base or base in (".", ".."):
        raise ValueError(f"run name must be one directory name inside runs_dir, got {base!r}")
    os.makedirs(runs_dir, exist_ok=True)
    path, suffix = os.path.join(runs_dir, base), 1
    while True:
        try:
            os.mkdir(path)  # fails if it exists: the check and the creation are one step
            break
        except FileExistsError:
            path, suffix = os.path.join(runs_dir, f"{base}_{suffix}"), suffix + 1
    os.mkdir(os.path.join(path, "checkpoints"))
    return path


def write_json(path: str, data) -> None:
    """Write JSON atomically."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, default=str)
    os.replace(tmp, path)


def write_tar(path: str, files) -> None:
    """Write the ``.tar.gz`` ``path`` atomically from ``(file, name in the archive)`` pairs; files
    that do not exist are left out."""
    import tarfile

    tmp = path + ".tmp"
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with tarfile.open(tmp, "w:gz") as archive:
        for file, name in files:
            if os.path.exists(file):
                archive.add(file, arcname=name)
    os.replace(tmp, path)


class CsvLog:
    """Append-only CSV with a fixed header; every row is appended and flushed on its own."""

    def __init__(self, path: str, columns: tuple[str, ...]):
        self.path = path
        self.columns = columns
        if not os.path.exists(path):
            with open(path, "w", newline="") as f:
                csv.DictWriter(f, fieldnames=columns).writeheader()

    def write(self, **row) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.columns).writerow(row)


def read_csv(path: str) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
