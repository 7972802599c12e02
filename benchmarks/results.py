"""Benchmark results as files: ``benchmarks/results/<name>.json``, the data and how it was got.

Every benchmark writes its measured rows through :func:`write_result`; ``render_results.py``
turns the files into ``docs/results.md`` and the README's tables, so no number there is typed.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import shlex
import sys

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS_DIR = os.path.join(REPO, "benchmarks", "results")


def cpu_model() -> str:
    """The CPU's model name (Linux), else what ``platform`` knows."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """The machine and the versions that the numbers depend on."""
    import mujoco  # here, not at import: pz_faultyrobots picks the headless GL backend before MuJoCo loads

    return {
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
    }


def command_line() -> str:
    """This process's command line, its script relative to the repository when inside it."""
    script = os.path.abspath(sys.argv[0])
    if script.startswith(REPO + os.sep):
        script = os.path.relpath(script, REPO)
    return shlex.join(["python", script, *sys.argv[1:]])


def paired_ratio(rounds: list[dict], name: str, reference: str) -> dict:
    """``name``'s rate over ``reference``'s, paired within each round: median, min and max.

    Rounds time every contender back to back; the machine's speed drifts between rounds, so
    two rates of the same round make the fairer pair.
    """
    ratios = [r[name] / r[reference] for r in rounds]
    return {"median": float(np.median(ratios)), "min": float(min(ratios)), "max": float(max(ratios))}


def write_result(name: str, data: dict, results_dir: str = RESULTS_DIR) -> str:
    """Write ``data`` with the date, machine and command line to ``<results_dir>/<name>.json``."""
    record = {
        "benchmark": name,
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "command": command_line(),
        "machine": machine(),
        "data": data,
    }
    os.makedirs(results_dir, exist_ok=True)
    path = os.path.join(results_dir, f"{name}.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(record, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)
    return path


def run_all(fn, tasks, jobs: int, report) -> None:
    """``fn(*task)`` for every task in ``tasks``: in this process with ``jobs == 1``, else ``jobs``
    at a time in spawned processes; ``report(task, result)`` as each one finishes."""
    if jobs == 1:
        for task in tasks:
            report(task, fn(*task))
        return
    if not tasks:
        return
    import concurrent.futures
    import multiprocessing

    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, *task): task for task in tasks}
        for future in concurrent.futures.as_completed(futures):
            report(futures[future], future.result())
