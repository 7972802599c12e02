"""Soak test: long runs of both envs under random faults, counting what goes wrong.

For each env (faulty ant in every partition, soccer twos with rays and vector observations,
discrete and continuous actions), steps ``--steps`` env steps of uniformly random actions with a
random fault schedule that changes (``env.set_faults``) every ``--change-every`` steps: one to
three faults of random kinds, targets, magnitudes (up to the bounds), step and episode windows
and probabilities. Every few changes it also tries a schedule that must be refused (an unknown
target, a delay beyond :data:`~pz_faultyrobots.faults.MAX_DELAY`) and checks that the env's
schedule did not change. Counted: env steps, episodes, schedule changes, refused schedules,
exceptions (anything the env raised that it should not), non-finite observations, rewards or
info values, ``physics_unstable`` flags, and the process's resident memory (RSS) at the start and
the end (after a warm-up of ``--steps / 20`` steps, so allocations of the first episodes are not
counted as growth).

Usage: ``python benchmarks/soak.py [--steps 200000] [--change-every 1000] [--seed 0]``; writes
``benchmarks/results/soak.json`` (``--results-dir ''`` to skip), which ``render_results.py``
renders into the README's reliability section. Exit status 1 if anything went wrong (an
exception, a non-finite value, a refused schedule that changed the env, memory growth above
``--max-rss-growth-mb``), so CI can run it with a small ``--steps``.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import traceback

import numpy as np

import pz_faultyrobots
from pz_faultyrobots.faults import FAULT_KINDS, MAX_DELAY, MAX_FACTOR, MAX_STD, MIN_FACTOR, PHYSICAL_KINDS, PHYSICAL_PARTS, Fault

ENVS = {  # name: (env id, kwargs)
    "faulty ant 2x4": ("faulty_ant-v0", {"partition": "2x4"}),
    "faulty ant 2x4d": ("faulty_ant-v0", {"partition": "2x4d"}),
    "faulty ant 4x2": ("faulty_ant-v0", {"partition": "4x2", "fault_observation": True}),
    "faulty ant 8x1": ("faulty_ant-v0", {"partition": "8x1"}),
    "soccer rays, discrete": ("soccer_twos-v0", {"obs_type": "rays", "shaping": ("ball_seen", "face_ball")}),
    "soccer vector, continuous": ("soccer_twos-v0", {"obs_type": "vector", "action_type": "continuous",
                                                     "terminate_on_goal": False, "fault_observation": True}),
}


def rss_mb() -> float:
    """This process's resident memory now (Linux ``/proc``; else the peak from ``getrusage``), MB."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize() / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def random_fault(rng: np.random.Generator, targets: list[str], max_cycles: int, table: dict | None = None) -> Fault:
    """One fault of a random kind, magnitude, target (or candidates), windows and probability; a
    physical kind only on the targets of ``table`` (the env's ``FaultTarget``s) that have its part."""
    kind = FAULT_KINDS[rng.integers(len(FAULT_KINDS))]
    magnitude = None
    if kind in PHYSICAL_KINDS:
        magnitude = float(np.exp(rng.uniform(np.log(MIN_FACTOR), np.log(MAX_FACTOR))))
        if table is not None:
            targets = [t for t in targets if len(getattr(table[t], PHYSICAL_PARTS[kind]))]
    elif kind == "weak":
        magnitude = float(rng.uniform(0, 1))
    elif kind in ("noisy", "sensor_noise"):
        magnitude = float(np.exp(rng.uniform(np.log(1e-3), np.log(MAX_STD))))
    elif kind == "delay":
        magnitude = int(rng.integers(1, MAX_DELAY + 1))
    k = int(rng.integers(1, 4))
    target = tuple(rng.choice(targets, size=min(k, len(targets)), replace=False).tolist())
    start_step = int(rng.integers(0, max_cycles)) if rng.random() < 0.5 else 0
    end_step = start_step + int(rng.integers(1, max_cycles)) if rng.random() < 0.3 else None
    start_episode = int(rng.integers(0, 5)) if rng.random() < 0.3 else 0
    probability = float(rng.uniform(0, 1)) if rng.random() < 0.3 else 1.0
    return Fault(target, kind, magnitude, start_episode=start_episode, start_step=start_step, end_step=end_step,
                 probability=probability)


def random_action(rng: np.random.Generator, space) -> np.ndarray:
    if hasattr(space, "nvec"):
        return rng.integers(0, space.nvec)
    return rng.uniform(space.low, space.high).astype(space.dtype)


def soak(name: str, env_id: str, kwargs: dict, steps: int, change_every: int, seed: int) -> dict:
    env = pz_faultyrobots.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    targets = list(env.injector.targets)
    counts = {"steps": 0, "episodes": 0, "schedule_changes": 0, "refused": 0, "refused_but_changed": 0,
              "exceptions": 0, "non_finite": 0, "physics_unstable": 0}
    first_error = ""
    env.reset(seed=seed)
    start = time.perf_counter()
    while counts["steps"] < steps:
        try:
            if counts["steps"] % change_every == 0:
                env.set_faults([random_fault(rng, targets, env.max_cycles, env.injector.targets)
                                for _ in range(int(rng.integers(1, 4)))])
                counts["schedule_changes"] += 1
                if counts["schedule_changes"] % 5 == 0:
                    before = env.faults
                    bad = ["dead(no_such_part)"] if rng.random() < 0.5 else [f"delay({targets[0]}, magnitude={MAX_DELAY + 1})"]
                    try:
                        env.set_faults([*map(str, before), *bad])
                    except ValueError:
                        counts["refused"] += 1
                    if env.faults != before:
                        counts["refused_but_changed"] += 1
            actions = {a: random_action(rng, env.action_space(a)) for a in env.agents}
            obs, rewards, terms, truncs, infos = env.step(actions)
            counts["steps"] += 1
            finite = all(np.isfinite(o).all() for o in obs.values()) and all(np.isfinite(r) for r in rewards.values())
            finite = finite and all(np.isfinite(v).all() for info in infos.values() for v in info.values()
                                    if isinstance(v, (float, np.ndarray)))
            counts["non_finite"] += not finite
            counts["physics_unstable"] += any(info.get("physics_unstable") for info in infos.values())
            if not env.agents:
                counts["episodes"] += 1
                env.reset()
        except Exception as error:  # noqa: BLE001 - counting what the env raises is the point
            counts["exceptions"] += 1
            first_error = first_error or "".join(traceback.format_exception_only(error)).strip()
            counts["steps"] += 1
            env.reset()
    counts["steps_per_s"] = counts["steps"] / (time.perf_counter() - start)
    counts["first_error"] = first_error
    env.close()
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Soak both envs under random, changing faults.")
    parser.add_argument("--steps", type=int, default=200_000, help="env steps per env configuration")
    parser.add_argument("--change-every", type=int, default=1000, help="env steps between two set_faults")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS), metavar="ENV",
                        help=f"env configurations (default: all of {', '.join(ENVS)})")
    parser.add_argument("--max-rss-growth-mb", type=float, default=50.0,
                        help="memory growth (after the warm-up) that fails the soak")
    parser.add_argument("--results-dir", default=None, help="where soak.json goes ('' to skip writing it)")
    args = parser.parse_args(argv)
    warmup = max(args.steps // 20, 1)
    for name in args.envs:  # warm-up: the first episodes' allocations are not growth
        soak(name, *ENVS[name], warmup, args.change_every, args.seed + 1)
    rss_start = rss_mb()
    rows = {}
    for name in args.envs:
        rows[name] = soak(name, *ENVS[name], args.steps, args.change_every, args.seed)
        r = rows[name]
        print(f"{name:<28} {r['steps']:>9} steps {r['episodes']:>6} episodes {r['schedule_changes']:>5} changes "
              f"{r['refused']:>4} refused  exceptions {r['exceptions']}  non-finite {r['non_finite']}  "
              f"unstable {r['physics_unstable']}  {r['steps_per_s']:,.0f} steps/s"
              + (f"  first error: {r['first_error']}" if r["first_error"] else ""), flush=True)
    rss_end = rss_mb()
    failed = [n for n, r in rows.items() if r["exceptions"] or r["non_finite"] or r["refused_but_changed"]]
    growth = rss_end - rss_start
    print(f"RSS {rss_start:.1f} MB at the start, {rss_end:.1f} MB at the end ({growth:+.1f} MB)")
    if args.results_dir != "":
        sys.path.insert(0, __import__("os").path.dirname(__file__))
        from results import RESULTS_DIR, write_result

        path = write_result("soak", {
            "settings": {"steps": args.steps, "change_every": args.change_every, "seed": args.seed,
                         "warmup_steps": warmup, "envs": {n: {"env_id": ENVS[n][0], "kwargs": ENVS[n][1]}
                                                          for n in args.envs}},
            "rows": rows, "rss_mb": {"start": rss_start, "end": rss_end, "growth": growth},
            "max_rss_growth_mb": args.max_rss_growth_mb,
        }, results_dir=args.results_dir or RESULTS_DIR)
        print(f"wrote {path}")
    if failed or growth > args.max_rss_growth_mb:
        print(f"FAILED: {', '.join(failed) or f'memory grew {growth:.1f} MB'}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
