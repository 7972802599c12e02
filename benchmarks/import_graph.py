"""The import graph of ``baselines/``: its loops and the imports that run from a lower layer up.

Every ``import`` of a ``baselines`` module counts, at module level or inside a function (an import
deferred into a function is still a dependency; it only hides the loop from Python), and so does a
module named by ``importlib.import_module(f"baselines.{...}")``, which depends on every algorithm.

The layers are those of ``DESIGN.md`` §7, from the bottom (:data:`LAYERS`); a module may import
its own layer and the layers below it. A loop is a strongly connected set of two or more modules.

Usage: ``python benchmarks/import_graph.py [--root DIR] [--json]``; ``tests/test_layers.py``
asserts that there are no loops and no upward imports.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: layer -> the modules in it (``DESIGN.md`` §7)
LAYERS = {
    1: ("baselines", "baselines.common", "baselines.common.config", "baselines.common.checkpoint",
        "baselines.common.run", "baselines.common.zoo", "baselines.common.faultspec"),
    2: ("baselines.common.nets", "baselines.common.buffers", "baselines.common.basis", "baselines.common.mixers",
        "baselines.common.rollout", "baselines.stats", "baselines.claims", "baselines.counterfactual"),
    3: ("baselines.common.training", "baselines.common.curriculum", "baselines.common.selfplay",
        "baselines.common.demonstrations", "baselines.common.plots", "baselines.common.video"),
    4: ("baselines.common.learner", "baselines.common.offpolicy", "baselines.common.onpolicy"),
    5: ("baselines.common.loop", "baselines.common.venvs", "baselines.common.independent",
        "baselines.common.device_loop"),
    6: ("baselines.common.driver", "baselines.common.off_runner", "baselines.common.sb3_runner",
        "baselines.common.device_runner"),
    7: ("baselines.maddpg", "baselines.mqf", "baselines.maac", "baselines.mappo", "baselines.happo",
        "baselines.hatrpo", "baselines.ppo", "baselines.a2c"),
    8: ("baselines.__main__", "baselines.experiment", "baselines.report", "baselines.tournament",
        "baselines.pretrained", "baselines.policies", "baselines.robustness", "baselines.robustness_render",
        "baselines.marl_eval"),
}
LAYER_NAMES = {1: "formats and configs", 2: "building blocks", 3: "training pieces", 4: "the learner protocol",
               5: "the loop and the SB3 glue", 6: "the run driver", 7: "algorithms", 8: "commands"}
LAYER_OF = {module: layer for layer, modules in LAYERS.items() for module in modules}
#: modules that must not import each other at all (siblings of one layer)
SIBLINGS = (("baselines.common.offpolicy", "baselines.common.onpolicy"),)


def modules(root: str) -> dict[str, str]:
    """``module name -> file`` of every module under ``root/baselines``."""
    found = {}
    for folder, _, files in os.walk(os.path.join(root, "baselines")):
        for name in files:
            if not name.endswith(".py"):
                continue
            path = os.path.join(folder, name)
            parts = os.path.relpath(path, root)[:-3].split(os.sep)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def imports(path: str, module: str, known: set[str]) -> set[str]:
    """The ``baselines`` modules ``path`` imports (anywhere in it)."""
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
    out = set()

    def add(name: str) -> None:
        while name and name not in known:  # ``from baselines.common.x import y``: the module x
            name = name.rpartition(".")[0]
        if name and name != module:
            out.add(name)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parent + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                add(full if full in known else base)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant) \
                    and str(arg.values[0].value).startswith("baselines."):
                out.update(m for m in LAYERS[7] if m in known)  # a learner by name: every algorithm
    return out


def graph(root: str = REPO) -> dict[str, set[str]]:
    found = modules(root)
    known = set(found)
    return {m: imports(p, m, known) for m, p in sorted(found.items())}


def loops(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected sets of two or more modules (Tarjan's algorithm)."""
    index, low, stack, on_stack, out, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(max(1000, 10 * len(edges)))

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return sorted(out)


def upward(edges: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Imports from a module to one of a higher layer, or between declared siblings."""
    out = []
    for a, targets in edges.items():
        for b in sorted(targets):
            if a in LAYER_OF and b in LAYER_OF and LAYER_OF[b] > LAYER_OF[a]:
                out.append((a, b))
            elif (a, b) in SIBLINGS or (b, a) in SIBLINGS:
                out.append((a, b))
    return out


def unplaced(edges: dict[str, set[str]]) -> list[str]:
    """Modules that belong to no layer (every module must have one)."""
    return [m for m in edges if m not in LAYER_OF and not m.startswith("baselines.pretrained.")]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default=REPO, help="the repository to read (default: this one)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    edges = graph(args.root)
    found_loops, found_up, found_unplaced = loops(edges), upward(edges), unplaced(edges)
    if args.json:
        print(json.dumps({"modules": len(edges), "imports": sum(map(len, edges.values())),
                          "loops": found_loops, "upward": found_up, "unplaced": found_unplaced}, indent=2))
    else:
        print(f"{len(edges)} modules, {sum(map(len, edges.values()))} imports between them")
        print(f"{len(found_loops)} loops" + "".join(f"\n  loop of {len(c)}: {' -> '.join(c)}" for c in found_loops))
        print(f"{len(found_up)} upward imports" + "".join(
            f"\n  {a} (layer {LAYER_OF.get(a, '?')}) -> {b} (layer {LAYER_OF.get(b, '?')})" for a, b in found_up))
        if found_unplaced:
            print("modules in no layer: " + ", ".join(found_unplaced))
    return 1 if found_loops or found_up or found_unplaced else 0


if __name__ == "__main__":
    sys.exit(main())
