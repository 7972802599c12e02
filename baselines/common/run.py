"""The run directory: ``runs/<env>__<algo>__<seed>__<time>/`` and everything written into it.

* ``config.json`` — the resolved configuration (written once, at the start);
* ``episodes.csv`` — one row per finished episode of an env copy (global step and episode,
  return, length, whether a fault was active, the trainer faults in force);
* ``evaluations.csv`` — one row per evaluation and fault condition;
* TensorBoard event files (SB3's logger: ``rollout/``, ``train/`` and our ``charts/``);
* ``checkpoints/`` — models saved atomically (written to a temporary file, then renamed), with a
  JSON of the counters beside each;
* ``learning_curve.png`` and ``summary.txt`` at the end.

Nothing is overwritten: a name that exists gets a numbered suffix.
"""

from __future__ import annotations

import csv
import json
import os
import time

EPISODE_COLUMNS = ("global_step", "episode", "copy", "return", "length", "fault_active", "trainer_faults", "time")
EVAL_COLUMNS = ("global_step", "episode", "condition", "mean_return", "std_return", "episodes")


def make_run_dir(runs_dir: str, env_id: str, algo: str, seed: int, name: str = "") -> str:
    """Create and return a new run directory (with a numbered suffix if the name exists)."""
    base = name or f"{env_id.replace('/', '_')}__{algo}__{seed}__{time.strftime('%Y%m%d-%H%M%S')}"
    path, suffix = os.path.join(runs_dir, base), 1
    while os.path.exists(path):
        path, suffix = os.path.join(runs_dir, f"{base}_{suffix}"), suffix + 1
    os.makedirs(os.path.join(path, "checkpoints"))
    return path


def write_json(path: str, data) -> None:
    """Write JSON atomically."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, default=str)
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


def save_checkpoint(model, run_dir: str, counters: dict, name: str) -> str:
    """Save ``model`` and its counters under ``checkpoints/``, atomically; return the zip path."""
    folder = os.path.join(run_dir, "checkpoints")
    final = os.path.join(folder, f"{name}.zip")
    tmp = os.path.join(folder, f".{name}.tmp.zip")
    model.save(tmp)
    os.replace(tmp, final)
    write_json(os.path.join(folder, f"{name}.json"), counters)
    return final


def load_counters(checkpoint: str) -> dict:
    """The counters saved beside a checkpoint (``{}`` if there are none)."""
    sidecar = os.path.splitext(checkpoint)[0] + ".json"
    if not os.path.exists(sidecar):
        return {}
    with open(sidecar) as f:
        return json.load(f)
