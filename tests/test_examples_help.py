"""Every example answers ``--help`` before importing the learning libraries, and shows its defaults."""

import os
import subprocess
import sys

import pytest

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples")
HEAVY = ("torch", "stable_baselines3", "ray", "torchrl", "benchmarl", "supersuit")
PROBE = """
import os, runpy, sys
sys.argv = [{path!r}, "--help"]
sys.path.insert(0, os.path.dirname({path!r}))  # as `python examples/NAME.py` does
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
    assert "--tiny" in done.stdout, f"{name} has no --tiny run"


def _tiny():
    sys.path.insert(0, EXAMPLES)
    import _tiny

    return _tiny


def test_tiny_sets_its_defaults_and_options_given_still_apply():
    import argparse

    tiny = _tiny()
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360))
    parser.add_argument("--no-video", action="store_true")
    tiny.add_tiny(parser, steps=512, size=(96, 72), no_video=True)
    assert parser.tiny_settings == {"steps": 512, "size": (96, 72), "no_video": True}
    args = tiny.parse(parser, ["--tiny", "--steps", "7"])
    assert (args.steps, args.copies, tuple(args.size), args.no_video) == (7, 4, (96, 72), True)
    plain = tiny.parse(parser, [])  # the parser is left as it was
    assert (plain.tiny, plain.steps, tuple(plain.size), plain.no_video) == (False, 100_000, (480, 360), False)
    help_text = " ".join(parser.format_help().split())
    assert "--steps 512 --size 96 72 --no-video" in help_text


def test_tiny_refuses_a_setting_the_parser_lacks():
    import argparse

    tiny = _tiny()
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=1)
    with pytest.raises(ValueError, match="lacks: \\['frames'\\]"):
        tiny.add_tiny(parser, frames=10)


def test_an_example_runs_its_tiny_settings():
    sys.path.insert(0, EXAMPLES)
    import ippo_faulty_ant

    args = ippo_faulty_ant.parse_args(["--tiny", "--copies", "3"])
    assert (args.total_steps, args.copies, args.rollout, args.epochs) == (2048, 3, 128, 1)
    assert ippo_faulty_ant.parse_args([]).total_steps == 100_000
