"""Faulty-ant demo: a scripted gait walks on ``4x2``; a leg dies halfway; plot what changes.

Runs the decentralized :class:`~pz_faultyrobots.ant.gait.TrotGait` twice from the same seed,
once healthy and once with the fault, and writes into a new run directory:

* ``faulty_ant_demo.png`` — forward velocity over time (fault onset marked) and the torso's
  x–y trajectory before and after the fault, with the healthy run for reference;
* ``trajectory.csv`` — step, x, y, forward velocity, fault active, for both runs;
* ``summary.txt`` — mean forward speed before/after the fault.

Usage::

    python examples/faulty_ant_demo.py [--fault "dead(leg_1, start_step=500)"] [--steps 1000]
"""

from __future__ import annotations

import argparse
import csv
import os
import time

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)

import numpy as np

import pz_faultyrobots
from pz_faultyrobots.ant.gait import TrotGait
from pz_faultyrobots.faults import Fault
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2


def rollout(fault: Fault | None, steps: int, seed: int, partition: str) -> dict[str, np.ndarray]:
    """One episode of the gait; returns per-step torso x, y, forward velocity, fault flag."""
    kwargs = {**PAPER_R2, "max_cycles": steps}
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, faults=[fault] if fault else None, **kwargs)
    gait = TrotGait(env)
    observations, infos = env.reset(seed=seed)
    record = {"x": [], "y": [], "x_velocity": [], "fault_active": []}
    while env.agents:
        observations, _, _, _, infos = env.step(gait(observations))
        info = infos["agent_0"]
        record["x"].append(info["x_position"])
        record["y"].append(info["y_position"])
        record["x_velocity"].append(info["x_velocity"])
        record["fault_active"].append(float(any(i["fault_mask"].any() for i in infos.values())))
    env.close()
    return {k: np.asarray(v) for k, v in record.items()}


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    kernel = np.ones(window) / window
    return np.convolve(values, kernel, mode="valid")


def plot(healthy, faulty, onset: int, dt: float, fault: Fault, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_v, ax_xy) = plt.subplots(1, 2, figsize=(12, 4.5))
    window = 20
    for run, label, style in ((healthy, "healthy", "--"), (faulty, str(fault), "-")):
        v = smooth(run["x_velocity"], window)
        t = (np.arange(len(v)) + window) * dt
        ax_v.plot(t, v, style, label=label)
    ax_v.axvline(onset * dt, color="red", lw=1)
    ax_v.text(onset * dt, ax_v.get_ylim()[1], " fault", color="red", va="top")
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel(f"forward velocity [m/s] ({window}-step mean)")
    ax_v.legend(loc="lower left", fontsize=8)
    ax_v.set_title("Forward velocity")

    ax_xy.plot(healthy["x"], healthy["y"], "--", color="grey", label="healthy")
    ax_xy.plot(faulty["x"][:onset], faulty["y"][:onset], color="tab:blue", label="before fault")
    ax_xy.plot(faulty["x"][onset:], faulty["y"][onset:], color="tab:red", label="after fault")
    ax_xy.plot(faulty["x"][onset - 1], faulty["y"][onset - 1], "o", color="red")
    ax_xy.set_xlabel("x [m] (forward)")
    ax_xy.set_ylabel("y [m] (left)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.legend(fontsize=8)
    ax_xy.set_title("Torso trajectory")
    fig.suptitle("Faulty ant 4x2, scripted trot gait")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def new_run_dir(root: str, name: str) -> str:
    """A fresh directory under ``root`` (never reuses an existing one)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = os.path.join(root, f"{name}__{stamp}")
    suffix = 1
    while os.path.exists(path):
        path = os.path.join(root, f"{name}__{stamp}_{suffix}")
        suffix += 1
    os.makedirs(path)
    return path


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--fault", default=None, help="fault in one-line form (none: leg_1 dies halfway through --steps)")
    parser.add_argument("--steps", type=int, default=1000, help="episode length in env steps")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env (both runs start from its state)")
    parser.add_argument("--partition", default="4x2", help="the ant's agent partition")
    parser.add_argument("--out", default="runs", help="parent folder of the run directory")
    add_tiny(parser, steps=60)
    args = parse(parser, argv)
    if args.steps < 4:
        parser.error("--steps must be at least 4")
    fault = Fault.parse(args.fault) if args.fault else Fault("leg_1", "dead", start_step=args.steps // 2)
    onset = min(fault.start_step, args.steps - 1) or 1

    healthy = rollout(None, args.steps, args.seed, args.partition)
    faulty = rollout(fault, args.steps, args.seed, args.partition)
    dt = pz_faultyrobots.make("faulty_ant-v0").dt

    out = new_run_dir(args.out, "faulty_ant_demo")
    png = os.path.join(out, "faulty_ant_demo.png")
    plot(healthy, faulty, onset, dt, fault, png)
    with open(os.path.join(out, "trajectory.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["run", "step", "x", "y", "x_velocity", "fault_active"])
        for name, run in (("healthy", healthy), ("faulty", faulty)):
            for step in range(len(run["x"])):
                writer.writerow([name, step + 1, run["x"][step], run["y"][step], run["x_velocity"][step],
                                 run["fault_active"][step]])
    lines = [
        f"fault: {fault}",
        f"healthy: mean forward speed {healthy['x_velocity'].mean():.3f} m/s, final x {healthy['x'][-1]:.2f} m",
        f"faulty, before the fault: mean forward speed {faulty['x_velocity'][:onset].mean():.3f} m/s",
        f"faulty, after the fault:  mean forward speed {faulty['x_velocity'][onset:].mean():.3f} m/s, "
        f"final x {faulty['x'][-1]:.2f} m",
    ]
    with open(os.path.join(out, "summary.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {png}")
    return png


if __name__ == "__main__":
    main()
