"""Recovery demo: a trained policy, healthy; then its front-left leg dead; then after training on.

Plays the package's two pretrained faulty-ant policies (MAPPO on 4x2, ``PAPER_R2``):
``pretrained:mappo-ant-4x2``, trained 300k env steps healthy, and
``pretrained:mappo-ant-4x2-leg1-dead``, the same run trained 300k env steps more with the
front-left leg (``leg_1``) dead. Each plays deterministic episodes on the same state seeds
(:func:`baselines.robustness.play`): the healthy policy healthy, the healthy policy with the leg
dead (the malfunction before any adaptation), and the adapted policy with the leg dead (its
recovery in training). Writes ``recovery.png`` (the three returns with their spread) and
``recovery.txt`` into a new run directory, and prints the numbers.

Usage::

    python examples/recovery_demo.py [--episodes 20] [--seed 0] [--out runs]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LEG = "leg_1"


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per condition (at least 1)")
    parser.add_argument("--seed", type=int, default=0, help="the first episode's state seed")
    parser.add_argument("--out", default="runs", help="parent folder of the run directory")
    add_tiny(parser, episodes=4)
    args = parse(parser, argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    from baselines import robustness

    healthy = robustness.load("pretrained:mappo-ant-4x2")
    adapted = robustness.load("pretrained:mappo-ant-4x2-leg1-dead")
    fault = (f"dead({LEG})",)
    before = robustness.play(healthy, [(), fault], args.episodes, args.seed)
    after = robustness.play(adapted, [fault], args.episodes, args.seed)[0]
    rows = [("healthy", before[0]), (f"{LEG} dead, before adapting", before[1]),
            (f"{LEG} dead, after 300k steps of training with it", after)]
    reference = float(np.mean(before[0]))
    lines = [f"MAPPO on faulty ant 4x2 (PAPER_R2), {args.episodes} deterministic episodes of 100 steps per row "
             f"(state seeds {args.seed}..{args.seed + args.episodes - 1}):"]
    for name, returns in rows:
        mean = float(np.mean(returns))
        lines.append(f"  {name:<48} return {mean:7.1f} ± {np.std(returns):5.1f}  ({mean / reference:4.0%} of healthy)")
    text = "\n".join(lines)
    print(text)
    run_dir = os.path.join(args.out, f"recovery_demo__{time.strftime('%Y%m%d-%H%M%S')}")
    os.makedirs(run_dir, exist_ok=False)
    with open(os.path.join(run_dir, "recovery.txt"), "w") as f:
        f.write(text + "\n")
    figure = plot(rows, os.path.join(run_dir, "recovery.png"))
    print(f"wrote {figure}")
    return {"run_dir": run_dir, "returns": {name: returns for name, returns in rows}}


def plot(rows, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    means = [np.mean(r) for _, r in rows]
    ax.bar(range(len(rows)), means, yerr=[np.std(r) for _, r in rows], capsize=4,
           color=["tab:green", "tab:red", "tab:blue"])
    for i, m in enumerate(means):
        ax.text(i, m, f"{m:.0f}", ha="center", va="bottom", fontsize=9)
    ax.set_xticks(range(len(rows)), [name.replace(", ", ",\n") for name, _ in rows], fontsize=8)
    ax.set_ylabel("episode return (100 steps)")
    ax.set_title("A malfunction and the recovery: MAPPO, faulty ant 4x2", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
