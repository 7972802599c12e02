"""Plots of runs: learning curves of several runs, grouped by algorithm, trainer faults marked.

What a run directory gives the plot:

* ``config.json``: ``algo``, ``EnvConfig`` (``env_id``, ``env_kwargs``, ``preset``) and
  ``RunConfig`` (``mode``) — the group a run belongs to and the title;
* ``episodes.csv``: one row per finished episode, at ``env_step`` (env steps of all copies
  together when it ended: one per copy per step, all agents acting in it); team envs add
  ``goals_for``, ``goals_against`` and ``result`` (+1 win, 0 draw, -1 loss for the learner team);
* ``trainer_faults.csv``: one row per trainer fault fired, at the ``env_step`` it fired.

Runs written before ``env_step`` existed log ``global_step`` (slot steps: one per agent per copy
per step) and have no ``trainer_faults.csv``; they are plotted against their slot steps, with a
fault marked at the first episode logged with it in force.

:func:`curve_data` computes what is drawn, :func:`draw` draws it, :func:`learning_curve` saves it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os

import numpy as np

#: metric -> axis label
METRICS = {
    "return": "episode return (mean over agents)",
    "goal_difference": "goal difference (goals for − goals against)",
    "win_rate": "win rate (share of episodes won)",
    "length": "episode length (env steps)",
}
SOCCER_COLUMNS = ("goals_for", "goals_against", "result")
ENV_STEPS = "env steps (one per env copy per step)"
#: The file types a figure can be saved as (matplotlib's Agg backend and its vector formats).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp", ".pgf",
                   ".raw", ".rgba")
SLOT_STEPS = "slot steps (one per agent per env copy per step)"


@dataclasses.dataclass
class Run:
    """One run directory, read: its group, its episodes and the trainer faults it fired."""

    path: str
    algo: str
    mode: str
    setting: str  # env id, partition and preset, e.g. "faulty_ant-v0 4x2 PAPER_R2"
    episodes: list[dict]
    steps: np.ndarray  # x of every episode: env steps, or slot steps for an old run
    old_format: bool
    faults: list[tuple[float, str]]  # (step it fired, fault text)

    def label(self, with_setting: bool) -> str:
        label = self.algo if self.mode == "shared" else f"{self.algo} {self.mode}"
        return f"{label}, {self.setting}" if with_setting else label

    def metrics(self) -> list[str]:
        columns = set(self.episodes[0]) if self.episodes else set()
        return [m for m in METRICS if m not in ("goal_difference", "win_rate") or set(SOCCER_COLUMNS) <= columns]

    def values(self, metric: str) -> np.ndarray:
        """The metric of every episode (one per episode; a win counts 1, a draw or loss 0)."""
        def column(name):
            return np.array([float(row[name]) for row in self.episodes])

        if metric == "goal_difference":
            return column("goals_for") - column("goals_against")
        if metric == "win_rate":
            return (column("result") == 1).astype(float)
        return column(metric)


@dataclasses.dataclass
class Curve:
    """One group's curve: the mean over its runs of their binned metric, and the min–max band."""

    label: str
    n_runs: int
    x: np.ndarray  # bin centres holding at least one episode of the group
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray

    @property
    def legend(self) -> str:
        return f"{self.label} ({self.n_runs} run{'s' if self.n_runs > 1 else ''})"


@dataclasses.dataclass
class CurveData:
    """Everything a learning-curve plot shows."""

    curves: list[Curve]
    faults: list[tuple[float, str]]  # every distinct (step, fault text) fired, by step
    title: str
    xlabel: str
    ylabel: str
    fired_by: dict = dataclasses.field(default_factory=dict)  # (step, fault) -> the group labels whose runs fired it


def _read_csv(path: str) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_run(run_dir: str) -> Run:
    """Read a run directory's config, episodes and trainer faults (either format)."""
    with open(os.path.join(run_dir, "config.json")) as f:
        config = json.load(f)
    env = config.get("EnvConfig", {})
    partition = env.get("env_kwargs", {}).get("partition", "")
    setting = " ".join(str(part) for part in (env.get("env_id", "?"), partition, env.get("preset", "")) if part)
    episodes = _read_csv(os.path.join(run_dir, "episodes.csv"))
    old_format = bool(episodes) and "env_step" not in episodes[0]
    steps = np.array([float(row["global_step" if old_format else "env_step"]) for row in episodes])
    faults_csv = os.path.join(run_dir, "trainer_faults.csv")
    if os.path.exists(faults_csv):
        faults = [(float(row["env_step"]), row["fault"]) for row in _read_csv(faults_csv)]
    else:
        faults = _first_logged_faults(episodes, steps)
    return Run(run_dir, config.get("algo", "?"), config.get("RunConfig", {}).get("mode", "shared"), setting,
               episodes, steps, old_format, faults)


def _first_logged_faults(episodes: list[dict], steps: np.ndarray) -> list[tuple[float, str]]:
    """Without ``trainer_faults.csv``: each fault at the first episode that ended with it in force."""
    first: dict[str, float] = {}
    for row, step in zip(episodes, steps):
        for fault in filter(None, row.get("trainer_faults", "").split("|")):
            first.setdefault(fault, float(step))
    return [(step, fault) for fault, step in first.items()]


def default_metric(run_dirs: list[str]) -> str:
    """``"goal_difference"`` when every run logs goals (soccer twos), else ``"return"``."""
    runs = [r for r in map(read_run, run_dirs) if r.episodes]
    return "goal_difference" if runs and all("goal_difference" in r.metrics() for r in runs) else "return"


def _binned_means(steps: np.ndarray, values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Mean of ``values`` in each bin of ``steps`` (NaN where a bin holds no finite value)."""
    keep = np.isfinite(values)
    bins = len(edges) - 1
    index = np.clip(np.digitize(steps[keep], edges) - 1, 0, bins - 1)
    sums = np.bincount(index, values[keep], minlength=bins)
    counts = np.bincount(index, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts


def curve_data(run_dirs: list[str], title: str = "", metric: str = "return", bins: int = 50) -> CurveData:
    """What :func:`learning_curve` draws: one curve per group of runs, the faults, the labels.

    Runs are grouped by algorithm (and mode, when not ``shared``; and env id, partition and
    preset, when the runs do not all share them). Every run's episodes are averaged in ``bins``
    equal windows of steps, the same windows for every run; a group's curve is the mean of its
    runs' windows, its band their minimum and maximum.
    """
    runs = [read_run(d) for d in run_dirs]
    runs_with_episodes = [r for r in runs if len(r.episodes)]
    if not runs_with_episodes:
        raise ValueError(f"no finished episodes in any of {list(run_dirs)}: nothing to plot")
    valid = [m for m in METRICS if all(m in r.metrics() for r in runs_with_episodes)]
    if metric not in valid:
        raise ValueError(f"metric {metric!r} is not logged by every run; valid for these runs: {', '.join(valid)}")

    settings = list(dict.fromkeys(r.setting for r in runs))
    groups: dict[str, list[Run]] = {}
    for run in runs_with_episodes:
        groups.setdefault(run.label(with_setting=len(settings) > 1), []).append(run)
    end = max(float(r.steps.max()) for r in runs_with_episodes) or 1.0
    edges = np.linspace(0.0, end, bins + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    curves = []
    for label, members in groups.items():
        binned = np.array([_binned_means(r.steps, r.values(metric), edges) for r in members])
        filled = ~np.isnan(binned).all(axis=0)
        binned = binned[:, filled]
        curves.append(Curve(label, len(members), centres[filled], np.nanmean(binned, axis=0),
                            np.nanmin(binned, axis=0), np.nanmax(binned, axis=0)))

    ylabel = METRICS[metric]
    default_title = f"{settings[0]} — {ylabel}" if len(settings) == 1 else ylabel
    fired_by: dict = {}
    for label, members in groups.items():
        for run in members:
            for fault in run.faults:
                fired_by.setdefault(fault, [])
                if label not in fired_by[fault]:
                    fired_by[fault].append(label)
    return CurveData(
        curves=curves,
        faults=sorted({fault for r in runs for fault in r.faults}),
        fired_by=fired_by,
        title=title or default_title,
        xlabel=SLOT_STEPS if any(r.old_format for r in runs) else ENV_STEPS,
        ylabel=ylabel,
    )


def draw(data: CurveData):
    """A matplotlib figure of ``data``: a line and min–max band per group, a line per fault."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for curve in data.curves:
        (line,) = ax.plot(curve.x, curve.mean, label=curve.legend)
        if curve.n_runs > 1:
            ax.fill_between(curve.x, curve.low, curve.high, color=line.get_color(), alpha=0.2)
    colours = {curve.label: line.get_color() for curve, line in zip(data.curves, ax.get_lines())}
    labelled = set()
    for step, fault in data.faults:
        # beside other groups' curves, a fault line names the runs that fired it, in their colour
        groups = data.fired_by.get((step, fault), []) if len(data.curves) > 1 else []
        colour = colours.get(groups[0], "red") if len(groups) == 1 else "red"
        ax.axvline(step, color=colour, lw=1, ls="--" if groups else "-")
        text = f" {fault}" + (f" ({', '.join(groups)})" if groups else "")
        if text not in labelled:  # one label per fault, however many seeds fired it at other steps
            ax.text(step, 1.0, text, color=colour, va="top", fontsize=8, transform=ax.get_xaxis_transform())
            labelled.add(text)
    ax.set_xlabel(data.xlabel)
    ax.set_ylabel(data.ylabel)
    ax.set_title(data.title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def learning_curve(run_dirs: list[str], path: str, title: str = "", metric: str = "return", bins: int = 50) -> str:
    """Save the learning curves of ``run_dirs`` (see :func:`curve_data`) to ``path``; return it."""
    fig = draw(curve_data(run_dirs, title, metric, bins))
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def write_video(stem: str, frames: list, fps: float) -> str:
    """``frames`` (RGB arrays) to ``stem.mp4``, or ``stem.gif`` (every other frame) where
    imageio-ffmpeg is not installed; the path written."""
    import importlib.util

    import imageio.v2 as imageio

    os.makedirs(os.path.dirname(stem) or ".", exist_ok=True)
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        path = stem + ".mp4"
        imageio.mimwrite(path, frames, fps=fps, macro_block_size=8)
    else:
        path = stem + ".gif"
        imageio.mimwrite(path, frames[::2], duration=2 / fps)
    return path
