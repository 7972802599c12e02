"""Where one training run's time goes, and the fastest it could go (issue 32's profile).

Each profiled run is the command ``training_throughput.py`` times — ``python -m baselines train
--algo A`` on faulty ant 4x2 ``PAPER_R2``, 4 copies, one core (``taskset -c 0``, one torch and
OpenMP thread) — run in a child process with wall-clock timers around the parts of the loop:

* **physics**: ``BatchedEnv._step_physics`` (``mj_step`` of every copy);
* **env arithmetic**: the rest of the env step (``BatchedVecEnv.step_wait``: Ant-v5's rewards,
  observations, faults, resets, the slot arrays);
* **act**, **observe** and **update**: the learner's methods;
* **driver**: the run driver's ``on_step`` (episode records, TensorBoard, checkpoints);
* **loop**: the rest of the training loop's wall time (``summary.txt``'s, which the rate is).

A second, short run of the same command profiles a few of the learner's updates with
``torch.profiler``: the seconds an update spends in its **matrix products** (``mm``, ``addmm``,
``bmm``, ``baddbmm``) and its **layer norms** (forward and backward), kernels large enough that
the profiler's cost per op is small beside them. Times the first run's updates, they split its
update time into those two and **the rest** (the optimiser, the elementwise ops, Python).

**The floor**: the physics and the update's matrix products and layer norms are arithmetic that
no rewrite keeping the same arithmetic removes (the same networks on the same batches, the same
products; the physics at the raw ``mj_step`` rate). The run's rate if everything else cost nothing,
``steps / (physics + matrix products + layer norms)``, bounds what any speed-up of the code that
keeps it can reach on one core; computing the same quantities with fewer products lowers the floor
itself (HATRPO's Fisher products as ``Jᵀ M J v`` in place of a second back-propagation). The same split bounds a run on **two cores**: were the physics and those
kernels halved by two threads and the rest (Python, dispatch, small ops: serial under the GIL) not,
the run would take ``rest + floor / 2`` (Amdahl's law). With ``--base DIR`` (a worktree of the code before the work) the base's rate
is measured in the same invocation, round by round, so that the floor and this tree's rate are
ratios against "today" measured, not remembered.

Usage: ``python benchmarks/training_profile.py [--algos happo maddpg] [--steps 16000]
[--off-policy-steps 4000] [--base /tmp/base] [--rounds 2]`` (writes
``benchmarks/results/training_profile.json``).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from results import REPO, write_result
from training_throughput import OFF_POLICY, RATE, TARGETS, commit_of, run_once, summary_of, train_args

ALGOS = ("happo", "mappo", "hatrpo", "maddpg", "mqf", "maac")
PHASES = ("physics", "env arithmetic", "act", "observe", "update", "driver", "loop")
#: torch.profiler event names of the update's matrix products and layer norms
MATRIX = ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")
NORMS = ("aten::native_layer_norm", "aten::native_layer_norm_backward")


def learner_class(algo: str):
    """The learner class the CLI trains ``algo`` with."""
    from baselines.__main__ import _module
    from baselines.common.learner import Learner

    module, _ = _module(algo)
    classes = [v for v in vars(module).values()
               if isinstance(v, type) and issubclass(v, Learner) and v.__module__ == module.__name__]
    if len(classes) != 1:
        raise RuntimeError(f"{algo}: expected one learner class in {module.__name__}, found {classes}")
    return classes[0]


def timed(totals: dict, calls: dict, name: str, fn):
    """``fn`` with its wall time added to ``totals[name]``, and its calls counted in
    ``calls[name]``, at every call."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start
            calls[name] = calls.get(name, 0) + 1
    return wrapper


def child_timed(algo: str, steps: int) -> dict:
    """One run with timers on the loop's parts: seconds per part, the rate, the updates."""
    from baselines.__main__ import main
    from baselines.common.driver import RunDriver
    from pz_faultyrobots.batched import BatchedEnv
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv

    totals, calls = dict.fromkeys(("physics", "env", "act", "observe", "update", "driver"), 0.0), {"update": 0}
    cls = learner_class(algo)
    BatchedEnv._step_physics = timed(totals, calls, "physics", BatchedEnv._step_physics)
    BatchedVecEnv.step_wait = timed(totals, calls, "env", BatchedVecEnv.step_wait)
    for name in ("act", "observe", "update"):
        setattr(cls, name, timed(totals, calls, name, getattr(cls, name)))
    RunDriver.on_step = timed(totals, calls, "driver", RunDriver.on_step)
    with tempfile.TemporaryDirectory(prefix="profile_") as runs:
        main(train_args(algo, steps, runs))
        summary = summary_of(os.path.join(runs, "run"))
    rate = float(RATE.search(summary).group(1))
    wall = steps / rate
    parts = {"physics": totals["physics"], "env arithmetic": totals["env"] - totals["physics"],
             "act": totals["act"], "observe": totals["observe"], "update": totals["update"],
             "driver": totals["driver"]}
    parts["loop"] = wall - sum(parts.values())
    return {"rate": rate, "wall": wall, "seconds": parts, "updates": calls["update"]}


def child_kernels(algo: str, steps: int, first: int, count: int) -> dict:
    """A short run whose updates ``first … first + count − 1`` run under ``torch.profiler``: the
    seconds per update of its matrix products, its layer norms, and in all (wall)."""
    import torch

    from baselines.__main__ import main

    cls = learner_class(algo)
    update, seen, found = cls.update, [0], {"matrix": 0.0, "norms": 0.0, "wall": 0.0, "profiled": 0}

    def profiled(self, *args, **kwargs):
        seen[0] += 1
        if not first <= seen[0] < first + count:
            return update(self, *args, **kwargs)
        with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
            start = time.perf_counter()
            out = update(self, *args, **kwargs)
            found["wall"] += time.perf_counter() - start
        events = prof.key_averages()
        found["matrix"] += sum(e.self_cpu_time_total for e in events if e.key in MATRIX) / 1e6
        found["norms"] += sum(e.self_cpu_time_total for e in events if e.key in NORMS) / 1e6
        found["profiled"] += 1
        return out

    cls.update = profiled
    with tempfile.TemporaryDirectory(prefix="profile_") as runs:
        main(train_args(algo, steps, runs))
    if found["profiled"] != count:
        raise RuntimeError(f"{algo}: {found['profiled']} of {count} updates profiled; give the short run more steps")
    return {k: found[k] / count for k in ("matrix", "norms", "wall")}


def run_child(tree: str, *args) -> dict:
    """This script's child mode in a fresh process pinned to core 0 with one thread."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        command = [sys.executable, os.path.abspath(__file__), "--child", out.name, *map(str, args)]
        if shutil.which("taskset"):
            command = ["taskset", "-c", "0", *command]
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONPATH": tree}
        done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True, timeout=3600)
        if done.returncode != 0:
            raise RuntimeError(f"profile child {args} failed: {done.stderr.strip().splitlines()[-3:]}")
        with open(out.name) as f:
            return json.load(f)


def short_steps(algo: str) -> tuple[int, int, int]:
    """The short run's env steps and the updates it profiles: on-policy updates every 200 steps
    of the 4 copies (updates 2-3 of 3), off-policy ones at every step from the 100th (100-119 of 400;
    MAAC 4 every 100 env steps: 10-17 of 64)."""
    if algo == "maac":
        return 2_000, 10, 8
    return (2_000, 100, 20) if algo in OFF_POLICY else (2_400, 2, 2)


def profile(algo: str, steps: int) -> dict:
    """One algo: the timed run and the kernels' shares, the update split, the floor."""
    run = run_child(REPO, "timed", algo, steps)
    kernels = run_child(REPO, "kernels", algo, *short_steps(algo))
    seconds = dict(run["seconds"])
    update = seconds.pop("update")
    per_update = update / max(run["updates"], 1)
    # the profiled updates' kernel seconds (big kernels: the profiler's cost per op is small beside
    # them, while it inflates the many small ops, so its wall time is not the update's)
    matrix = min(update, kernels["matrix"] * run["updates"])
    norms = min(update - matrix, kernels["norms"] * run["updates"])
    seconds.update({"update: matrix products": matrix, "update: layer norms": norms,
                    "update: the rest": update - matrix - norms})
    floor = run["seconds"]["physics"] + matrix + norms
    # two cores: the physics (two threads) and the kernels (two torch threads) split in half at best;
    # the rest holds the GIL (Python, dispatch, small ops) and stays serial (Amdahl's law)
    two_cores = run["wall"] / (run["wall"] - floor + floor / 2)
    return {"algo": algo, "steps": steps, "rate": run["rate"], "wall": run["wall"], "updates": run["updates"],
            "seconds_per_update": per_update, "seconds": seconds,
            "shares": {k: v / run["wall"] for k, v in seconds.items()},
            "profiled_update": kernels, "floor_seconds": floor, "floor_rate": steps / floor,
            "two_cores_bound": two_cores}


def main(argv=None):
    parser = argparse.ArgumentParser(description="Where one training run's time goes, and its floor.")
    parser.add_argument("--algos", nargs="+", default=["happo"], choices=ALGOS)
    parser.add_argument("--steps", type=int, default=16_000, help="env steps of an on-policy run")
    parser.add_argument("--off-policy-steps", type=int, default=4_000, help="env steps of an off-policy run")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--base", help="a worktree of the code before the work: its rate, round by round")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for algo in args.algos:
        steps = args.off_policy_steps if algo in OFF_POLICY else args.steps
        rounds = []
        for r in range(args.rounds):
            found = profile(algo, steps)
            if args.base:
                found["base_rate"] = run_once(os.path.abspath(args.base), algo, steps, 1, [], sys.executable)
            rounds.append(found)
            print(f"round {r + 1}: {algo} {found['rate']:.0f} env steps/s, floor {found['floor_rate']:.0f}"
                  + (f", base {found['base_rate']:.0f}" if args.base else ""), flush=True)
        best = sorted(rounds, key=lambda f: f["rate"])[len(rounds) // 2]  # the median round, shown whole
        row = {**best, "target": TARGETS[algo],
               "rounds": [{k: f[k] for k in ("rate", "floor_rate", "base_rate") if k in f} for f in rounds]}
        if args.base:
            row["now_over_base"] = statistics.median(f["rate"] / f["base_rate"] for f in rounds)
            row["floor_over_base"] = statistics.median(f["floor_rate"] / f["base_rate"] for f in rounds)
        rows.append(row)
        print(f"{algo}: " + ", ".join(f"{k} {v:.2f} s ({row['shares'][k]:.0%})" for k, v in row["seconds"].items()))
        if args.base:
            print(f"{algo}: now / base {row['now_over_base']:.2f}x, floor / base {row['floor_over_base']:.2f}x")
    if not args.no_write:
        print("wrote", write_result("training_profile", {
            "settings": {"steps": args.steps, "off_policy_steps": args.off_policy_steps, "rounds": args.rounds,
                         "base": args.base or "", "base_commit": commit_of(args.base) if args.base else "",
                         "commit": commit_of(REPO), "copies": 4, "cores": 1},
            "unit": "seconds of the training loop (summary.txt's wall time)", "rows": rows}))
    return rows


def child(argv) -> None:
    out, mode, algo, *numbers = argv
    from baselines.common.config import configure_torch

    configure_torch(1)
    numbers = [int(n) for n in numbers]
    found = child_timed(algo, *numbers) if mode == "timed" else child_kernels(algo, *numbers)
    with open(out, "w") as f:
        json.dump(found, f)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2:])
    else:
        main()
