"""The layering of ``baselines/`` (DESIGN.md §7): no import loops, nothing importing upward, and the
two learner families as siblings. The checker itself is tested on small made-up trees, so that a
checker that finds nothing cannot pass for a clean graph."""

import os
import sys
import textwrap

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
import import_graph  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_baselines_has_no_import_loops_and_nothing_imports_upward():
    edges = import_graph.graph(REPO)
    assert import_graph.loops(edges) == []
    assert import_graph.upward(edges) == []
    assert import_graph.unplaced(edges) == []  # every module has a layer


def test_common_imports_no_algorithm_and_no_command():
    """``baselines/common/`` reads no algorithm module and no command (``pretrained:`` resolves
    in the bottom layer, the tournament and the policy loader sit above ``common/``)."""
    edges = import_graph.graph(REPO)
    above = set(import_graph.LAYERS[7]) | set(import_graph.LAYERS[8])
    for module, targets in edges.items():
        if module.startswith("baselines.common"):
            assert not targets & above, (module, sorted(targets & above))


def test_the_learner_families_are_siblings():
    from baselines.common.learner import Learner
    from baselines.common.offpolicy import OffPolicyLearner
    from baselines.common.onpolicy import OnPolicyLearner
    from baselines.happo import HAPPO
    from baselines.maddpg import MADDPG

    assert not issubclass(OnPolicyLearner, OffPolicyLearner) and not issubclass(OffPolicyLearner, OnPolicyLearner)
    assert issubclass(OnPolicyLearner, Learner) and issubclass(OffPolicyLearner, Learner)
    assert OffPolicyLearner not in HAPPO.__mro__ and OnPolicyLearner not in MADDPG.__mro__


def _tree(tmp_path, files: dict[str, str]) -> str:
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return str(tmp_path)


def test_the_checker_finds_a_loop_hidden_in_a_function_and_an_upward_import(tmp_path):
    root = _tree(tmp_path, {
        "baselines/__init__.py": "",
        "baselines/common/__init__.py": "",
        # config (layer 1) -> checkpoint (layer 1) at module level, checkpoint -> config inside a function
        "baselines/common/config.py": "from baselines.common.checkpoint import read\n",
        "baselines/common/checkpoint.py": "def read():\n    from baselines.common import config\n",
        # training (layer 3) -> driver (layer 6): upward; and a relative import of nets (layer 2): fine
        "baselines/common/training.py": "from .nets import x\n\ndef f():\n    import baselines.common.driver\n",
        "baselines/common/nets.py": "x = 1\n",
        "baselines/common/driver.py": "",
    })
    edges = import_graph.graph(root)
    assert edges["baselines.common.training"] == {"baselines.common.nets", "baselines.common.driver"}
    assert import_graph.loops(edges) == [["baselines.common.checkpoint", "baselines.common.config"]]
    assert import_graph.upward(edges) == [("baselines.common.training", "baselines.common.driver")]


def test_the_checker_counts_a_learner_loaded_by_name_and_sibling_imports(tmp_path):
    root = _tree(tmp_path, {
        "baselines/__init__.py": "",
        "baselines/common/__init__.py": "",
        "baselines/common/training.py": "import importlib\n\ndef load(a):\n"
                                        "    return importlib.import_module(f'baselines.{a}')\n",
        "baselines/happo.py": "",
        "baselines/common/offpolicy.py": "",
        "baselines/common/onpolicy.py": "from baselines.common.offpolicy import OffPolicyLearner\n",
        "baselines/common/mystery.py": "",
    })
    edges = import_graph.graph(root)
    assert ("baselines.common.training", "baselines.happo") in import_graph.upward(edges)
    assert ("baselines.common.onpolicy", "baselines.common.offpolicy") in import_graph.upward(edges)
    assert import_graph.unplaced(edges) == ["baselines.common.mystery"]


@pytest.mark.parametrize("module", ["baselines.happo", "baselines.mappo", "baselines.hatrpo"])
def test_an_on_policy_algorithm_reads_without_the_off_policy_family(module):
    """HAPPO, MAPPO and HATRPO import the protocol, the on-policy family and the loop, never the
    off-policy family."""
    edges = import_graph.graph(REPO)
    assert "baselines.common.offpolicy" not in edges[module]
    assert "baselines.common.onpolicy" in edges[module]
