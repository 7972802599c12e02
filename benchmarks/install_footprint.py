"""What set-up costs on a fresh clone: the time and disk of ``make demo``'s install and of ``make
test``'s, each in a fresh virtual environment (as the Makefile makes them: ``torch`` pinned first,
then the package with its extra). Writes ``benchmarks/results/install_footprint.json``; the
README's install line renders it.

Usage: ``python benchmarks/install_footprint.py [--torch torch==2.13.0]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from results import write_result  # noqa: E402


def size_bytes(path: str) -> int:
    total = 0
    for folder, _, files in os.walk(path):
        for name in files:
            full = os.path.join(folder, name)
            if not os.path.islink(full):
                total += os.path.getsize(full)
    return total


def install(extra: str, torch: str) -> dict:
    """A fresh venv with ``torch`` then ``-e .[extra]``: seconds (wall, and CPU of the children) and size."""
    venv = tempfile.mkdtemp(prefix=f"footprint_{extra}_")
    try:
        python = os.path.join(venv, "bin", "python")
        started, cpu = time.perf_counter(), os.times()
        steps = [[sys.executable, "-m", "venv", venv], [python, "-m", "pip", "install", "-q", "--upgrade", "pip"],
                 [python, "-m", "pip", "install", "-q", torch],
                 [python, "-m", "pip", "install", "-q", torch, "-e", f".[{extra}]"]]
        for command in steps:
            subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        after = os.times()
        return {"extra": extra, "seconds": round(time.perf_counter() - started, 1),
                "cpu_seconds": round((after.children_user - cpu.children_user) + (after.children_system - cpu.children_system), 1),
                "bytes": size_bytes(venv)}
    finally:
        shutil.rmtree(venv, ignore_errors=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--torch", default="torch==2.13.0")
    parser.add_argument("--extras", nargs="+", default=["baselines", "test"])
    args = parser.parse_args(argv)
    rows = []
    for extra in args.extras:
        rows.append(install(extra, args.torch))
        print(f"[{extra}] {rows[-1]['seconds']:.0f} s, {rows[-1]['bytes'] / 2**30:.2f} GiB")
    path = write_result("install_footprint", {"torch": args.torch, "installs": rows, "load_average": os.getloadavg()[0],
                                              "settings": {"torch": args.torch}})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
