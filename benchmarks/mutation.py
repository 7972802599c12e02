"""Mutation testing: plausible one-line bugs, one at a time, each against the tests that cover it.

The mutations are declared, not generated: every file ``benchmarks/mutations/<area>.py`` holds a
list ``MUTATIONS`` of :class:`Mutant` entries, each a bug a reviewer would believe (a sign, an
argument order, a detach, an optimiser that misses a network, a target never updated, a verdict
read from the wrong number), the exact text it replaces in one file (found there exactly once, so
a stale entry fails loudly), and the tests that should catch it. A mutant that no test can tell
from the original is declared ``equivalent`` with a one-line reason and is not run.

For each mutant the harness copies the package into a scratch tree of its worker, applies the one
change there, and runs ``pytest -x`` on the mutant's tests with that tree first on the path; a
failing (or timed-out, or crashing) run *kills* the mutant, a passing run lets it *survive*. The
unmutated tree is run on every test first: a test that fails without a mutation would kill
everything and prove nothing, so the harness stops there.

Writes ``benchmarks/results/mutation.json`` (rendered into ``docs/results.md`` by
``render_results.py``): every mutant with its status, the test that killed it and its time, and
killed / total per learner and area.

Usage: ``python benchmarks/mutation.py [--area AREA ...] [--only ID ...] [--jobs 2] [--list]``
(``make mutation``: every area, two workers; about 20 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from results import write_result  # noqa: E402

MUTATIONS_DIR = os.path.join(HERE, "mutations")
#: what a worker's scratch tree holds (the package, the baselines, the tests and what they read)
TREE = ("pz_faultyrobots", "baselines", "tests", "benchmarks", "examples", "docs", "setup.cfg", "pyproject.toml",
        "README.md", "Makefile", "CHANGELOG.md")
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "runs", "*.egg-info")
#: the committed archives a mutant's tests read (the others are large, and no mutant's test needs them)
TEST_ARCHIVES = ("experiments_maddpg_600k.tar.gz",)


def IGNORE(folder: str, names: list[str]) -> set[str]:
    """What the scratch tree leaves out: caches, runs, and the archives no test reads."""
    ignored = set(_IGNORE(folder, names))
    if os.path.basename(folder) == "archives":
        ignored |= {n for n in names if n not in TEST_ARCHIVES}
    return ignored


@dataclasses.dataclass(frozen=True)
class Mutant:
    """One plausible one-line bug.

    ``id``: unique name; ``learner``: what it breaks (``happo``, ``qmix``, ``report``...), the
    row it counts in; ``file``: relative to the repository; ``old``: text found exactly once in
    ``file``; ``new``: what replaces it; ``tests``: pytest node ids or files that should kill it;
    ``equivalent``: for a mutant that cannot change any result, why (it is then not run).
    """

    id: str
    learner: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]
    equivalent: str = ""

    def apply(self, root: str) -> None:
        path = os.path.join(root, self.file)
        with open(path) as f:
            text = f.read()
        count = text.count(self.old)
        if count != 1:
            raise ValueError(f"mutant {self.id}: {self.old!r} occurs {count} times in {self.file} (must be once)")
        with open(path, "w") as f:
            f.write(text.replace(self.old, self.new))

    def line(self) -> int:
        with open(os.path.join(REPO, self.file)) as f:
            return f.read().split(self.old)[0].count("\n") + 1


def load_mutants(areas: list[str] | None = None) -> dict[str, list[Mutant]]:
    """Every area's mutants (``benchmarks/mutations/<area>.py``), checked against the tree."""
    found = {}
    for name in sorted(os.listdir(MUTATIONS_DIR)):
        area, ext = os.path.splitext(name)
        if ext != ".py" or area.startswith("_") or (areas and area not in areas):
            continue
        spec = importlib.util.spec_from_file_location(f"mutations_{area}", os.path.join(MUTATIONS_DIR, name))
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        found[area] = list(module.MUTATIONS)
    if areas and set(areas) - set(found):
        raise SystemExit(f"mutation.py: no area {', '.join(sorted(set(areas) - set(found)))} "
                         f"(areas: {', '.join(sorted(found)) or 'none'})")
    ids = [m.id for mutants in found.values() for m in mutants]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise SystemExit(f"mutation.py: duplicate mutant ids {', '.join(duplicates)}")
    for mutants in found.values():
        for m in mutants:
            with open(os.path.join(REPO, m.file)) as f:
                count = f.read().count(m.old)
            if count != 1:
                raise SystemExit(f"mutation.py: mutant {m.id}: its text occurs {count} times in {m.file} (must be once)")
            if m.old == m.new:
                raise SystemExit(f"mutation.py: mutant {m.id} changes nothing")
    return found


def make_tree(parent: str) -> str:
    root = os.path.join(parent, "tree")
    os.makedirs(root)
    for name in TREE:
        source = os.path.join(REPO, name)
        if os.path.isdir(source):
            shutil.copytree(source, os.path.join(root, name), ignore=IGNORE)
        elif os.path.exists(source):
            shutil.copy2(source, os.path.join(root, name))
    return root


def run_tests(root: str, tests: tuple[str, ...], timeout: float) -> tuple[str, str, float]:
    """``(outcome, first failing test or reason, seconds)``; outcome ``passed`` or ``failed``."""
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""),
               PYTHONDONTWRITEBYTECODE="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", MUJOCO_GL="egl")
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly",
               "--no-header", "-rf", *tests]
    start = time.perf_counter()
    try:
        done = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "failed", f"timed out after {timeout:.0f} s", time.perf_counter() - start
    seconds = time.perf_counter() - start
    if done.returncode == 0:
        return "passed", "", seconds
    failing = [line.split(" ", 1)[1].split(" - ")[0] for line in done.stdout.splitlines() if line.startswith("FAILED ")]
    if failing:
        return "failed", failing[0], seconds
    tail = (done.stdout + done.stderr).strip().splitlines()
    return "failed", (tail[-1] if tail else f"exit status {done.returncode}")[:200], seconds


def check_tree(root: str) -> None:
    """The scratch tree's package is the one the tests import (not the installed one)."""
    env = dict(os.environ, PYTHONPATH=root)
    out = subprocess.run([sys.executable, "-c", "import baselines, pz_faultyrobots; print(baselines.__file__); "
                          "print(pz_faultyrobots.__file__)"], cwd=root, env=env, capture_output=True, text=True)
    paths = out.stdout.split()
    if out.returncode or not paths or not all(p.startswith(root) for p in paths):
        raise SystemExit(f"mutation.py: the scratch tree's package is not the one imported ({out.stdout}{out.stderr})")


def worker(mutants: list[Mutant], timeout: float, progress) -> list[dict]:
    results = []
    with tempfile.TemporaryDirectory(prefix="mutation-") as scratch:
        root = make_tree(scratch)
        check_tree(root)
        for m in mutants:
            path = os.path.join(root, m.file)
            with open(path) as f:
                original = f.read()
            try:
                m.apply(root)
                outcome, detail, seconds = run_tests(root, m.tests, timeout)
            finally:
                with open(path, "w") as f:
                    f.write(original)
            status = "killed" if outcome == "failed" else "survived"
            results.append({"status": status, "killed_by": detail if status == "killed" else "",
                            "seconds": round(seconds, 1)})
            progress(m, status, detail, seconds)
    return results


def versions() -> dict:
    import importlib.metadata as metadata

    found = {}
    for name in ("torch", "numpy", "mujoco", "gymnasium", "pettingzoo", "stable-baselines3", "rliable", "pytest"):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--area", action="append", help="only these areas (files of benchmarks/mutations/)")
    parser.add_argument("--only", action="append", help="only the mutants with these ids")
    parser.add_argument("--jobs", type=int, default=2, help="workers, each with its own scratch tree (default 2)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds a mutant's tests may run (default 300)")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--no-write", action="store_true", help="do not write benchmarks/results/mutation.json")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    by_area = load_mutants(args.area)
    entries = [(area, m) for area, mutants in by_area.items() for m in mutants if not args.only or m.id in args.only]
    if args.only and set(args.only) - {m.id for _, m in entries}:
        parser.error(f"no mutant {', '.join(sorted(set(args.only) - {m.id for _, m in entries}))}")
    if args.list:
        for area, m in entries:
            print(f"{area:10} {m.learner:14} {m.id:40} {m.file}:{m.line()}{'  (equivalent)' if m.equivalent else ''}")
        print(f"{len(entries)} mutants")
        return 0
    to_run = [(area, m) for area, m in entries if not m.equivalent]
    start = time.perf_counter()

    # the unmutated tree must pass every test the mutants name
    tests = sorted({t for _, m in to_run for t in m.tests})
    with tempfile.TemporaryDirectory(prefix="mutation-") as scratch:
        root = make_tree(scratch)
        check_tree(root)
        outcome, detail, seconds = run_tests(root, tuple(tests), timeout=30 * args.timeout)
    print(f"unmutated tree: {outcome} ({len(tests)} test targets, {seconds:.0f} s)", flush=True)
    if outcome != "passed":
        print(f"mutation.py: the tests fail without a mutation ({detail}): fix them first", file=sys.stderr)
        return 1

    done = [0]

    def progress(m, status, detail, seconds):
        done[0] += 1
        print(f"[{done[0]:3}/{len(to_run)}] {status:8} {m.id:40} {seconds:5.1f} s  {detail}", flush=True)

    shares = [to_run[j::args.jobs] for j in range(args.jobs)]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(worker, [m for _, m in share], args.timeout, progress) for share in shares]
        outcomes = [f.result() for f in futures]
    by_id = {}
    for share, results in zip(shares, outcomes):
        for (_, m), result in zip(share, results):
            by_id[m.id] = result
    rows = []
    for area, m in entries:
        row = {"id": m.id, "area": area, "learner": m.learner, "file": m.file, "line": m.line(), "old": m.old,
               "new": m.new, "tests": list(m.tests)}
        row.update({"status": "equivalent", "reason": m.equivalent} if m.equivalent else by_id[m.id])
        rows.append(row)
    summary = {}
    for row in rows:
        s = summary.setdefault(row["learner"], {"killed": 0, "survived": 0, "equivalent": 0, "total": 0})
        s[row["status"]] += 1
        s["total"] += 1
    elapsed = time.perf_counter() - start
    survivors = [r["id"] for r in rows if r["status"] == "survived"]
    print(f"{sum(r['status'] == 'killed' for r in rows)} killed, {len(survivors)} survived, "
          f"{sum(r['status'] == 'equivalent' for r in rows)} equivalent of {len(rows)} in {elapsed / 60:.1f} min")
    for s in survivors:
        print(f"  survived: {s}")
    if not args.no_write and not args.only and not args.area:
        path = write_result("mutation", {"settings": {"jobs": args.jobs, "timeout_s": args.timeout},
                                         "versions": versions(), "seconds": round(elapsed, 1),
                                         "summary": summary, "mutants": rows})
        print(f"wrote {path}")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
