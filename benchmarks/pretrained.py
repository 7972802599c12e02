"""Build the pretrained policies (:mod:`baselines.pretrained`) and record their evaluations.

Trains each policy with the ``python -m baselines train`` command its entry names, exports the
checkpoint policy-only into ``baselines/pretrained/`` (``index.json`` beside it), evaluates it
deterministically (healthy and with ``dead(leg_1)``), and plays a uniformly random policy on the
same env (as many episodes, from seed 1000) as the peer. Writes ``benchmarks/results/pretrained.json``, which
``render_results.py`` renders into the README.

Usage: ``python benchmarks/pretrained.py [NAME ...] [--episodes 20] [--runs-dir runs/pretrained]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines import pretrained
from learning import random_returns
from results import write_result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help=f"default: all ({', '.join(pretrained.PRETRAINED)})")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--runs-dir", default="runs/pretrained")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in pretrained.PRETRAINED]
    if unknown:
        parser.error(f"unknown pretrained policy {unknown[0]!r}; valid: {', '.join(pretrained.PRETRAINED)}")
    start = time.time()
    index = pretrained.build(args.names or list(pretrained.PRETRAINED), args.runs_dir, args.episodes)
    random = random_returns([1000], args.episodes, "4x2")
    path = write_result("pretrained", {
        "settings": {"episodes": args.episodes, "evaluation_seed": 1000, "env": "faulty_ant-v0 4x2 PAPER_R2"},
        "policies": index, "random": {"mean": float(np.mean(random)), "std": float(np.std(random))},
        "wall_s": time.time() - start,
    })
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
