"""The on-policy throughput benchmark runs end to end at a tiny budget (each contender trains,
updates included) and reports a ratio for every learner."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import pytest  # noqa: E402

pytest.importorskip("stable_baselines3")

import onpolicy_throughput  # noqa: E402


def test_every_contender_trains_and_is_compared_with_sb3_ppo(capsys):
    ratios = onpolicy_throughput.main(["--steps", "1000", "--warmup", "800", "--rounds", "1", "--results-dir", ""])
    assert set(ratios) == {"mappo", "happo", "hatrpo"}
    assert all(r["median"] > 0 for r in ratios.values())
    assert "(targets: happo >= 0.6x, mappo >= 0.8x)" in capsys.readouterr().out
