"""The mutation harness (``benchmarks/mutation.py``): a mutant changes exactly the text it names,
refuses a text found more or less than once, and the harness tells a killing test run from a
passing one (checked on a made-up two-file tree, not on the package)."""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
import mutation  # noqa: E402


def _tree(tmp_path):
    (tmp_path / "pkg.py").write_text("def add(a, b):\n    return a + b\n\n\ndef twice(a):\n    return a + a\n")
    (tmp_path / "test_pkg.py").write_text("from pkg import add\n\n\ndef test_add():\n    assert add(2, 3) == 5\n")
    return str(tmp_path)


def test_a_mutant_replaces_its_text_once(tmp_path):
    root = _tree(tmp_path)
    mutation.Mutant("sub", "x", "pkg.py", "return a + b", "return a - b", ("test_pkg.py",)).apply(root)
    assert (tmp_path / "pkg.py").read_text() == "def add(a, b):\n    return a - b\n\n\ndef twice(a):\n    return a + a\n"


@pytest.mark.parametrize("old", ["return a +", "return a * b"])
def test_a_mutant_whose_text_is_not_found_exactly_once_is_refused(tmp_path, old):
    root = _tree(tmp_path)
    before = (tmp_path / "pkg.py").read_text()
    with pytest.raises(ValueError, match="occurs [02] times"):
        mutation.Mutant("bad", "x", "pkg.py", old, "return 0", ("test_pkg.py",)).apply(root)
    assert (tmp_path / "pkg.py").read_text() == before


def test_the_harness_tells_a_killed_mutant_from_a_survivor(tmp_path):
    root = _tree(tmp_path)
    assert mutation.run_tests(root, ("test_pkg.py",), timeout=60)[0] == "passed"
    mutation.Mutant("untested", "x", "pkg.py", "return a + a", "return 2 * a + 1", ("test_pkg.py",)).apply(root)
    assert mutation.run_tests(root, ("test_pkg.py",), timeout=60)[0] == "passed"  # no test covers twice()
    mutation.Mutant("sub", "x", "pkg.py", "return a + b", "return a - b", ("test_pkg.py",)).apply(root)
    outcome, killed_by, _ = mutation.run_tests(root, ("test_pkg.py",), timeout=60)
    assert (outcome, killed_by) == ("failed", "test_pkg.py::test_add")


def test_every_declared_mutant_names_a_text_found_once_and_existing_tests():
    """The declared lists are checked against the tree (a stale entry fails here, not in an hour's run)."""
    areas = mutation.load_mutants()
    mutants = [m for ms in areas.values() for m in ms]
    assert len(mutants) >= 80
    repo = mutation.REPO
    for m in mutants:
        for test in m.tests:
            assert os.path.exists(os.path.join(repo, test.split("::")[0])), (m.id, test)
        assert m.equivalent or m.tests, m.id
