"""Every example answers ``--help`` before importing the learning libraries, and shows its defaults."""

import os
import subprocess
import sys

import pytest

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples")
HEAVY = ("torch", "stable_baselines3", "ray", "torchrl", "benchmarl", "supersuit")
PROBE = """
import runpy, sys
sys.argv = [{path!r}, "--help"]
try:
    runpy.run_path({path!r}, run_name="__main__")
except SystemExit as exit_:
    assert exit_.code in (0, None), exit_.code
print("HEAVY:", ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("name", sorted(f for f in os.listdir(EXAMPLES) if f.endswith(".py") and not f.startswith("_")))
def test_help_is_quick_and_shows_the_defaults(name):
    path = os.path.join(EXAMPLES, name)
    done = subprocess.run([sys.executable, "-c", PROBE.format(path=path, heavy=HEAVY)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "(default:" in done.stdout, done.stdout
    heavy = done.stdout.rsplit("HEAVY:", 1)[1].strip()
    assert heavy == "", f"{name} --help imported {heavy}"
