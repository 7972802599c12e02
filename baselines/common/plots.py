"""Plots of runs: learning curves over seeds with the malfunction marked."""

from __future__ import annotations

import os

import numpy as np

from baselines.common.run import read_csv


def _curve(run_dir: str):
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    steps = np.array([float(r["global_step"]) for r in rows])
    returns = np.array([float(r["return"]) for r in rows])
    faulted = [float(r["global_step"]) for r in rows if r["trainer_faults"]]
    return steps, returns, (faulted[0] if faulted else None)


def learning_curve(run_dirs: list[str], path: str, title: str = "", bins: int = 50) -> str:
    """Mean ± spread (min–max over runs) of the binned episode return against env steps.

    Each run's episodes are averaged in ``bins`` equal windows of env steps; the first step at
    which a trainer fault was in force is marked with a vertical line.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [c for c in (_curve(d) for d in run_dirs) if len(c[0])]
    if not curves:
        raise ValueError(f"no finished episodes in {run_dirs}")
    end = max(c[0].max() for c in curves)
    edges = np.linspace(0.0, end, bins + 1)
    centers = (edges[:-1] + edges[1:]) / 2
    binned = []
    for steps, returns, _ in curves:
        index = np.clip(np.digitize(steps, edges) - 1, 0, bins - 1)
        sums = np.bincount(index, returns, minlength=bins)
        counts = np.bincount(index, minlength=bins)
        with np.errstate(invalid="ignore"):
            means = sums / counts
        binned.append(means)
    binned = np.array(binned)
    valid = ~np.isnan(binned).all(axis=0)
    fig, ax = plt.subplots(figsize=(7, 4))
    mean = np.nanmean(binned[:, valid], axis=0)
    ax.plot(centers[valid], mean, label=f"mean of {len(curves)} run(s)")
    if len(curves) > 1:
        ax.fill_between(centers[valid], np.nanmin(binned[:, valid], axis=0), np.nanmax(binned[:, valid], axis=0),
                        alpha=0.25, label="min-max over runs")
    onsets = [c[2] for c in curves if c[2] is not None]
    if onsets:
        ax.axvline(min(onsets), color="red", lw=1)
        ax.text(min(onsets), ax.get_ylim()[1], " fault", color="red", va="top")
    ax.set_xlabel("env steps (all slots)")
    ax.set_ylabel("episode return (mean over agents)")
    ax.set_title(title or os.path.basename(os.path.normpath(run_dirs[0])))
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
