"""How long the robustness benchmark's standard suite takes on one policy, and that it is
deterministic: ``python -m baselines robustness``'s engine on ``pretrained:mappo-ant-4x2``, every
condition of the suite plus healthy, 10 episodes each, run twice (the second run must give the
same returns). Target (issue 34): at most 10 minutes on 2 cores.

Usage: ``python benchmarks/robustness_speed.py [--threads 2] [--episodes 10]``
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
from results import write_result  # noqa: E402

TARGET_SECONDS = 600.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", default="pretrained:mappo-ant-4x2")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args(argv)
    from baselines import robustness

    runs = []
    for _ in range(2):
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            result = robustness.run([args.policy], split="all", episodes=args.episodes, threads=args.threads, out=out,
                                    log=lambda *_: None)
            runs.append((time.perf_counter() - started, result["policies"][0]))
    (first_s, first), (second_s, second) = runs
    same = first["conditions"] == second["conditions"] and first["healthy"] == second["healthy"]
    data = {"policy": args.policy, "threads": args.threads, "episodes": args.episodes,
            "conditions": len(first["conditions"]) + 1, "episodes_played": args.episodes * (len(first["conditions"]) + 1),
            "seconds": [round(first_s, 1), round(second_s, 1)], "target_seconds": TARGET_SECONDS,
            "ratio_to_target": round(min(first_s, second_s) / TARGET_SECONDS, 3), "deterministic": same,
            "score": first["score"], "load_average": os.getloadavg()[0]}
    path = write_result("robustness_speed", data)
    print(f"standard suite on {args.policy}: {min(first_s, second_s):.1f} s ({data['ratio_to_target']:.2f} of the "
          f"10-minute target), deterministic: {same}; wrote {path}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
