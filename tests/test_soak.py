"""The soak benchmark, small: both envs under random, changing faults, nothing goes wrong."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import soak  # noqa: E402


def test_a_short_soak_of_every_env_finds_nothing(capsys):
    assert soak.main(["--steps", "600", "--change-every", "100", "--results-dir", ""]) == 0
    out = capsys.readouterr().out
    for name in soak.ENVS:
        assert name in out
    assert "exceptions 0  non-finite 0" in out and "FAILED" not in out


def test_the_soak_counts_what_goes_wrong(monkeypatch, capsys):
    """It can fail: an env whose step raises is counted and fails the soak."""
    import pz_faultyrobots.ant.faulty_ant as faulty_ant

    real = faulty_ant.FaultyAntEnv.step

    def flaky(self, actions):
        if self.step_count == 7:
            raise IndexError("boom")
        return real(self, actions)

    monkeypatch.setattr(faulty_ant.FaultyAntEnv, "step", flaky)
    assert soak.main(["--steps", "200", "--envs", "faulty ant 2x4", "--results-dir", ""]) == 1
    out = capsys.readouterr().out
    assert "first error: IndexError: boom" in out and "FAILED: faulty ant 2x4" in out
