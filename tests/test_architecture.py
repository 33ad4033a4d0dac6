"""The package's dependency arrows point one way, and importing it has no side effects.

(a) No import cycles among detachwave's modules, counting imports deferred inside functions: the
    source of every module under src/detachwave is walked (``ast``), relative imports resolved, and
    ``from pkg import name`` counted as an edge to ``pkg.name`` when that is a module, else to
    ``pkg`` (whose ``__init__`` then counts: a package ``__init__`` importing its submodules is an
    edge too); a string constant that is the full name of one of its submodules is an edge too
    (what ``importlib.import_module`` and the CLI's table of command modules import). Names
    computed at run time (f-strings) are not seen. The strongly connected components of that graph
    with more than one module are the cycles; the failure message lists each.
(b) Importing ``detachwave`` and ``detachwave.cli``, and the modules that draw figures (in a fresh
    interpreter), changes no environment variable, imports no pyplot and selects no matplotlib
    backend.
"""
from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import detachwave

ROOT = Path(detachwave.__file__).resolve().parent


def _modules(root: Path) -> dict[str, Path]:
    """{dotted module name: source file} of every module of the package in folder ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute name of ``from <level dots><target> import ...`` written in ``module``."""
    if level == 0:
        return target or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """{module: modules of the package it imports anywhere in its source (top level or deferred)}."""
    package = root.name
    modules = _modules(root)
    graph: dict[str, set[str]] = {name: set() for name in modules}

    def owner(name: str) -> str | None:
        """``name`` if it is a module of the package, else its nearest enclosing one."""
        while name:
            if name in modules:
                return name
            name = name.rpartition(".")[0]
        return None

    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_package, node.level, node.module)
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    targets.append(full if full in modules else base)
            if (isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in modules
                    and node.value != package):     # (the bare word "detachwave" is mostly the program's name)
                targets = [node.value]      # a submodule named by a string (importlib.import_module, cli's table)
            for target in targets:
                if target == package or target.startswith(package + "."):
                    found = owner(target)
                    if found is not None and found != name:
                        graph[name].add(found)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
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
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def _describe(component: list[str], graph: dict[str, set[str]]) -> str:
    edges = [f"{a} -> {b}" for a in component for b in sorted(graph[a]) if b in component]
    return "{" + ", ".join(component) + "}: " + "; ".join(edges)


# ---------------------------------------------------------------------------------------------
# the cycle finder itself, on graphs whose cycles are known


def test_cycle_finder_on_known_graphs():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"f"}, "f": {"e"}, "g": set()}
    assert cycles(graph) == [["a", "b", "c"], ["e", "f"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_relative_imports_resolve():
    assert _resolve("detachwave.video.readers", False, 1, "tiff") == "detachwave.video.tiff"
    assert _resolve("detachwave.video", True, 1, "tiff") == "detachwave.video.tiff"
    assert _resolve("detachwave.video.readers", False, 2, "run") == "detachwave.run"
    assert _resolve("detachwave.video.readers", False, 1, None) == "detachwave.video"


def test_graph_sees_deferred_and_package_imports():
    graph = import_graph()
    # detachwave/__init__.py imports detachwave.config.load inside __getattr__ (deferred)
    assert "detachwave.config.load" in graph["detachwave"]
    # readers.py imports the format modules it registers (an __init__-free module: plain edges)
    assert "detachwave.video.tiff" in graph["detachwave.video.readers"]
    # the CLI imports its command modules by name (importlib)
    assert "detachwave.video.commands" in graph["detachwave.cli"]


def test_graph_finds_a_deferred_cycle(tmp_path):
    """A package whose modules import each other, one of them inside a function, and whose
    ``__init__`` imports a submodule that imports the package."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("def __getattr__(name):\n    from pkg import c\n    return c\n")
    (pkg / "a.py").write_text("import os\n\ndef f():\n    from pkg.sub import b\n    return b\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from .. import a\n")
    (pkg / "c.py").write_text("from pkg import __doc__\nNAME = 'pkg.a'\n")
    graph = import_graph(pkg)
    assert graph["pkg.a"] == {"pkg.sub.b"} and graph["pkg.sub.b"] == {"pkg.a"}
    assert graph["pkg.c"] == {"pkg", "pkg.a"}                  # the package, and a module named by a string
    assert cycles(graph) == [["pkg", "pkg.c"], ["pkg.a", "pkg.sub.b"]]


# ---------------------------------------------------------------------------------------------
# (a) no import cycles


def test_no_import_cycles():
    graph = import_graph()
    found = cycles(graph)
    assert not found, ("import cycles in the package (deferred imports count):\n  "
                       + "\n  ".join(_describe(c, graph) for c in found))


# ---------------------------------------------------------------------------------------------
# (b) importing the package has no side effects

_PROBE = """
import importlib, json, os, sys
import matplotlib
backend_before = str(dict.__getitem__(matplotlib.rcParams, "backend"))
environ_before = dict(os.environ)
for name in sys.argv[1:]:
    importlib.import_module(name)
environ_after = dict(os.environ)
changed = sorted(k for k in set(environ_before) | set(environ_after)
                 if environ_before.get(k) != environ_after.get(k))
print(json.dumps({"changed": changed, "pyplot": "matplotlib.pyplot" in sys.modules,
                  "backend_before": backend_before,
                  "backend_after": str(dict.__getitem__(matplotlib.rcParams, "backend"))}))
"""

#: the package and its entry point, then the modules that draw figures (which once selected Agg
#: on import)
IMPORTED = (("detachwave", "detachwave.cli"),
            ("detachwave.plot.figures", "detachwave.plot.report", "detachwave.video.figures",
             "detachwave.run.quicklook", "detachwave.analysis.outputs", "detachwave.sweep.converge",
             "detachwave.sound.figures"))


@pytest.mark.parametrize("modules", IMPORTED, ids=["package_and_cli", "figure_modules"])
def test_import_has_no_side_effects(modules):
    """In a fresh interpreter: the raw rcParams entry is read (not ``rcParams["backend"]``, which
    would resolve, and so select, a backend itself); MPLBACKEND is removed so that the probe sees
    what a user's session sees."""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", _PROBE, *modules], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    probe = json.loads(out.stdout.strip().splitlines()[-1])
    what = " and ".join(modules)
    assert probe["changed"] == [], f"importing {what} changed os.environ: {probe['changed']}"
    assert not probe["pyplot"], f"importing {what} imports matplotlib.pyplot"
    assert probe["backend_after"] == probe["backend_before"], (
        f"importing {what} selected the matplotlib backend {probe['backend_after']!r}")
