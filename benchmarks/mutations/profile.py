"""Mutants of issue 32's measuring tools: the training profile's split and floor
(``benchmarks/training_profile.py``), the bit-for-bit learning check
(``benchmarks/learning_identity.py``) and their renderings. Killed by
``tests/test_profile_benchmarks.py``."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

P = "benchmarks/training_profile.py"
I = "benchmarks/learning_identity.py"
R = "benchmarks/render_results.py"
T = ("tests/test_profile_benchmarks.py",)

MUTATIONS = [
    Mutant("profile-floor-without-norms", "profile", P,
           'floor = run["seconds"]["physics"] + matrix + norms', 'floor = run["seconds"]["physics"] + matrix', T),
    Mutant("profile-kernels-by-profiled-share", "profile", P,
           'matrix = min(update, kernels["matrix"] * run["updates"])',
           'matrix = min(update, update * kernels["matrix"] / kernels["wall"])', T),
    Mutant("profile-norms-uncapped", "profile", P,
           'norms = min(update - matrix, kernels["norms"] * run["updates"])',
           'norms = kernels["norms"] * run["updates"]', T),
    Mutant("profile-ratio-inverted", "profile", P,
           'row["now_over_base"] = statistics.median(f["rate"] / f["base_rate"] for f in rounds)',
           'row["now_over_base"] = statistics.median(f["base_rate"] / f["rate"] for f in rounds)', T),
    Mutant("profile-loop-not-the-remainder", "profile", P,
           'parts["loop"] = wall - sum(parts.values())', 'parts["loop"] = 0.0', T),
    Mutant("profile-env-includes-physics", "profile", P,
           '"env arithmetic": totals["env"] - totals["physics"]', '"env arithmetic": totals["env"]', T),
    Mutant("profile-short-run-too-short", "profile", P,
           "return (2_000, 100, 20) if algo in OFF_POLICY else (2_400, 2, 2)",
           "return (2_000, 100, 20) if algo in OFF_POLICY else (1_600, 2, 2)", T),
    Mutant("identity-ignores-the-evaluation", "profile", I,
           'identical = first is None and now["eval"] == base["eval"]', "identical = first is None", T),
    Mutant("identity-ignores-a-shorter-run", "profile", I,
           'if first is None and len(now["returns"]) != len(base["returns"]):', "if False:", T),
    Mutant("render-cut-inverted", "profile", R,
           'cut = 1 - (need - r["floor_seconds"]) / (r["wall"] - r["floor_seconds"])',
           'cut = (need - r["floor_seconds"]) / (r["wall"] - r["floor_seconds"])', T),
    Mutant("render-identity-any-for-all", "profile", R,
           'if len(same) == len(data["rows"]) else', "if same else", T),
    Mutant("profile-two-cores-halves-everything", "profile", P,
           'two_cores = run["wall"] / (run["wall"] - floor + floor / 2)', 'two_cores = 2.0', T),
    Mutant("relearned-one-sided-t", "profile", I,
           "half = stats.t.ppf(0.975, n - 1)", "half = stats.t.ppf(0.95, n - 1)", T),
    Mutant("relearned-interval-of-the-seeds-not-the-mean", "profile", I,
           "* statistics.stdev(values) / math.sqrt(n) if n > 1", "* statistics.stdev(values) if n > 1", T),
    Mutant("relearned-inside-below-only", "profile", I,
           '"inside": bool(lo <= mean <= hi)}', '"inside": bool(lo <= mean)}', T),
    Mutant("relearned-compares-the-identical-learners", "profile", I,
           'not any(r["algo"] == algo and not r["identical"] for r in rows)',
           'not any(r["algo"] == algo for r in rows)', T),
    Mutant("render-relearned-verdict-inverted", "profile", R,
           '"**inside**" if v["inside"] else "outside"]', '"outside" if v["inside"] else "**inside**"]', T),
    Mutant("selfplay-cli-equal-env-steps", "profile", "benchmarks/selfplay_cli.py",
           "found = run_once(options, args.slot_steps // SLOTS_PER_COPY[name], args.obs_type, args.python)",
           "found = run_once(options, args.slot_steps // 4, args.obs_type, args.python)", T),
]
