"""Pages generated at build time from the code (``docs/_generated/``, not committed): each env's
page from its module docstring (the PettingZoo convention: the docstring is the documentation),
and the command line's ``--help`` texts."""

from __future__ import annotations

import os
import subprocess
import sys

ENVS = {"faulty_ant": "pz_faultyrobots.ant.faulty_ant", "soccer_twos": "pz_faultyrobots.soccer.soccer_twos"}
COMMANDS = ("train", "evaluate", "watch", "plot", "experiment", "report", "tournament", "robustness")


def _help(*args: str) -> str:
    out = subprocess.run([sys.executable, "-m", "baselines", *args, "--help"], capture_output=True, text=True,
                         env={**os.environ, "COLUMNS": "100"}, check=True)
    return out.stdout


def write_pages(app) -> None:
    import importlib

    folder = os.path.join(app.srcdir, "_generated")
    os.makedirs(folder, exist_ok=True)
    for name, module in ENVS.items():
        doc = importlib.import_module(module).__doc__
        with open(os.path.join(folder, f"{name}.md"), "w") as f:
            f.write(doc)
    lines = ["# The command line", "", "`python -m baselines COMMAND` (or `faultyrobots COMMAND`). The commands' "
             "`--help`, as the installed package prints it:", "", "```text", _help().rstrip(), "```", ""]
    for command in COMMANDS:
        lines += [f"## `{command}`", "", "```text", _help(command).rstrip(), "```", ""]
    with open(os.path.join(folder, "cli.md"), "w") as f:
        f.write("\n".join(lines))
    write_tutorials(os.path.join(os.path.dirname(app.srcdir), "examples"), folder)


def write_tutorials(examples: str, folder: str) -> None:
    """One section per example script: its docstring's first line and the script itself."""
    import ast

    lines = ["# Tutorials", "", "The example scripts, each runnable as it is (`python examples/NAME.py --help`); "
             "their docstrings say what they show and how to run them. Each takes `--tiny`, a run of seconds "
             "through every part of it (what the tests run; options given beside it still apply), from "
             "`examples/_tiny.py`.", ""]
    for name in sorted(f for f in os.listdir(examples) if f.endswith(".py") and not f.startswith("_")):
        with open(os.path.join(examples, name)) as f:
            doc = ast.get_docstring(ast.parse(f.read())) or ""
        lines += [f"## `{name}`", "", doc.split("\n\n")[0].replace("\n", " ").rstrip(".") + ".", "",
                  f"```{{literalinclude}} ../../examples/{name}", ":language: python", "```", ""]
    with open(os.path.join(folder, "tutorials.md"), "w") as f:
        f.write("\n".join(lines))


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "version": "1"}
