"""``robustness.json`` as figures and a page: a matrix heatmap (legs × fault kinds, the normalised
return at each kind's severe level; the pairs beside), return-vs-severity curves per kind, and the
leaderboard (one row per learner: robustness score with its interval, healthy return, worst case).
Everything drawn comes from the file (:func:`render`); nothing is computed but means over it."""

from __future__ import annotations

import os

import numpy as np

from pz_faultyrobots.suite import KINDS, LEGS, LEVELS


def _cells(records: list[dict]):
    """``{(kind, leg): normalised at the kind's most severe level}`` and the pairs' values, each
    the mean over ``records`` (one learner's policies)."""
    singles, pairs = {}, {}
    for record in records:
        for c in record["conditions"]:
            if c["normalised"] is None:
                continue
            if len(c["targets"]) == 1:
                singles.setdefault((c["kind"], c["targets"][0]), {}).setdefault(c["level"], []).append(c["normalised"])
            elif len(c["targets"]) == 2:
                pairs.setdefault((c["kind"], tuple(c["targets"])), []).append(c["normalised"])
    return ({k: float(np.mean(levels[max(levels)])) for k, levels in singles.items()},
            {k: float(np.mean(v)) for k, v in pairs.items()})


def heatmap(records: list[dict], title: str, path: str) -> str:
    """The legs × kinds matrix of one learner's policies (their mean), held-out cells starred."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    singles, _ = _cells(records)
    record = records[0]
    kinds = [k for k in KINDS if any((k, leg) in singles for leg in LEGS)]
    grid = np.full((len(LEGS), len(kinds)), np.nan)
    for i, leg in enumerate(LEGS):
        for j, kind in enumerate(kinds):
            grid[i, j] = singles.get((kind, leg), np.nan)
    test = {(c["kind"], c["targets"][0]) for c in record["conditions"] if c["split"] == "test" and len(c["targets"]) == 1}
    fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(kinds), 3.4))
    image = ax.imshow(grid, vmin=0.0, vmax=1.2, cmap="RdYlGn", aspect="auto")
    for i, leg in enumerate(LEGS):
        for j, kind in enumerate(kinds):
            if not np.isnan(grid[i, j]):
                mark = "*" if (kind, leg) in test else ""
                ax.text(j, i, f"{grid[i, j]:.2f}{mark}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(kinds)), kinds, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(LEGS)), LEGS, fontsize=8)
    ax.set_title(f"{title}: return / healthy at the severe level (* held out)", fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.03)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def severity_curves(records: list[dict], path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in KINDS if any(c["kind"] == k and c["level"] < 3 for r in records for c in r["conditions"])]
    cols = 4
    rows = max(1, -(-len(kinds) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.4 * rows), squeeze=False, sharey=True)
    for ax, kind in zip(axes.flat, kinds):
        for r in records:
            means = []
            for level in (1, 2, 3):
                values = [c["normalised"] for c in r["conditions"] if c["kind"] == kind and c["level"] == level
                          and c["normalised"] is not None]
                means.append(np.mean(values) if values else np.nan)
            ax.plot([0, 1, 2, 3], [1.0, *means], marker="o", label=r["policy"])
        ax.set_title(kind, fontsize=9)
        ax.set_xticks([0, 1, 2, 3], ["healthy", *LEVELS], fontsize=7)
        ax.axhline(1.0, color="grey", lw=0.5)
    for ax in list(axes.flat)[len(kinds):]:
        ax.axis("off")
    axes[0, 0].set_ylabel("return / healthy (mean over legs)", fontsize=8)
    axes[0, 0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _number(value, digits=2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def leaderboard(result: dict) -> list[str]:
    """The leaderboard table's lines (markdown)."""
    lines = ["| learner | policies | robustness score (IQM, test split) | 95% interval | healthy return | "
             "worst case (budget) | its return / healthy |", "|---|---|---|---|---|---|---|"]
    by_learner = {}
    for r in result["policies"]:
        by_learner.setdefault(r["learner"], []).append(r)
    rows = []
    for label, entry in result["learners"].items():
        mine = by_learner.get(label, [])
        healthy = np.mean([r["healthy"]["mean_return"] for r in mine]) if mine else None
        worst = [r["worst_case"] for r in mine if "worst_case" in r]
        worst_text = "; ".join(f"`{w['name']}` ({w['budget']:g})" for w in worst[:1]) or "—"
        worst_ratio = _number(worst[0]["normalised"]) if worst else "—"
        interval = "—" if entry["low"] is None else f"[{entry['low']:.2f}, {entry['high']:.2f}]"
        rows.append((entry["iqm"], f"| {label} | {len(entry['policies'])} | {entry['iqm']:.2f} | {interval} | "
                                   f"{_number(healthy, 1)} | {worst_text} | {worst_ratio} |"))
    return lines + [row for _, row in sorted(rows, key=lambda r: -r[0])]


def render(result: dict, out: str) -> str:
    """Figures and ``robustness.md`` of ``result`` in ``out``; returns the page's path."""
    suite = result["suite"]
    lines = [f"# Robustness: suite `{suite['name']}` v{suite['version']}", "",
             f"Played: the `{suite['split']}` conditions, {result['episodes']} deterministic episodes each (episode i "
             f"of every condition from state seed {result['seed']} + i), {result['date']}; "
             + ", ".join(f"{k} {v}" for k, v in result["versions"].items()) + ".", "",
             "The robustness score is the IQM over the held-out `test` split of return / healthy return (1: as "
             "healthy); its interval is rliable's stratified bootstrap over a learner's policies (its training seeds). "
             "It is a share of the policy's own healthy return: a policy that barely walks loses little to a fault, so "
             "read the score beside the healthy return.",
             "", *leaderboard(result), ""]
    by_learner = {}
    for r in result["policies"]:
        by_learner.setdefault(r["learner"], []).append(r)
    for label, records in by_learner.items():
        name = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in label)
        figure = heatmap(records, label, os.path.join(out, f"heatmap_{name}.png"))
        scores = ", ".join(f"{r['policy']} {_number(r['score'])}" for r in records)
        lines += [f"## {label}", "", f"{len(records)} {'policy' if len(records) == 1 else 'policies'}; healthy return "
                  f"{np.mean([r['healthy']['mean_return'] for r in records]):.1f} (mean); robustness scores: {scores}.", "",
                  f"![heatmap of {label}]({os.path.basename(figure)})", ""]
        _, pairs = _cells(records)
        if pairs:
            lines += ["| pair | legs | return / healthy |", "|---|---|---|"]
            lines += [f"| {kind} | {' + '.join(legs)} | {value:.2f} |" for (kind, legs), value in sorted(pairs.items())]
            lines.append("")
        for r in records:
            if "worst_case" not in r:
                continue
            w = r["worst_case"]
            lines += [f"Worst case of {r['policy']} within severity {w['budget']:g}: `{w['name']}` (severity "
                      f"{w['severity']:.2f}; found by {w['found_by']} after {w['evaluations']} candidates): return "
                      f"{w['mean_return']:.1f}, {_number(w['normalised'])} of healthy. Replay: `python -m baselines "
                      f"robustness {r['source']} --condition \"{w['name']}\" --episodes {w['episodes']} --seed "
                      f"{result['seed']}`.", ""]
    curves = severity_curves(result["policies"], os.path.join(out, "severity_curves.png"))
    lines += ["## Return against severity", "", f"![severity curves]({os.path.basename(curves)})", ""]
    path = os.path.join(out, "robustness.md")
    with open(path, "w") as f:
        f.write("\n".join(lines))
    return path
