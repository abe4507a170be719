"""The package's wings import downwards only (README, "Code layout"): cli -> realtime -> studies ->
envs -> sim -> controllers -> model, with analysis beside and the foundations under all. Read from
every module's import statements, those inside functions included."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "nnsmc"
FOUNDATIONS = {"errors", "_atomic", "_archive", "_engine_output", "_jit", "_validation", "schema", "sampling", "_plugins", "_extras", "interrupts"}
BELOW = {   # what each wing may import besides itself and the foundations
    "model": set(),
    "controllers": {"model"},
    "analysis": set(),
    "sim": {"controllers", "model", "analysis"},
    "envs": {"sim", "model", "analysis"},
    "studies": {"envs", "sim", "controllers", "model", "analysis"},
    "realtime": {"_click_types", "studies", "sim", "controllers", "model", "analysis"},
    "_click_types": {"model"},
}


def _wing(module: str) -> str:
    """'nnsmc.sim.plant' -> 'sim'; a foundation -> 'foundations'."""
    first = module.split(".")[1] if "." in module else ""
    return "foundations" if first in FOUNDATIONS else first


def _module_path(module: str) -> Path | None:
    """The file of the nnsmc module or package `module`, or None if it names none (an attribute)."""
    path = PACKAGE.parent.joinpath(*module.split("."))
    return next((p for p in (path.with_suffix(".py"), path / "__init__.py") if p.is_file()), None)


def _imports(path: Path) -> set[str]:
    """Every nnsmc module or package a file imports, as dotted names (`from package import module`
    names the module too)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    package = parts[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(package[: len(package) - node.level + 1])
            target = ".".join(base + ([node.module] if node.module else []))
            found |= {f"{target}.{a.name}" for a in node.names} if node.module is None else {target}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("nnsmc"):
            target = node.module
            found.add(target)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("nnsmc")}
            continue
        else:
            continue
        found |= {f"{target}.{a.name}" for a in node.names if _module_path(f"{target}.{a.name}")}
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE or p.stem not in {"__init__", "__main__", "cli"})


def test_the_wings_are_the_documented_ones():
    """Every module belongs to a wing of BELOW or to the foundations: a new top-level module must
    be placed on purpose."""
    wings = {_wing(".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts)) for p in MODULES}
    assert wings == set(BELOW) | {"foundations"}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.relative_to(PACKAGE).as_posix())
def test_imports_run_downwards(path):
    own = _wing(".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts))
    allowed = {own, "foundations"} | BELOW.get(own, set())
    if own == "foundations":
        allowed = {"foundations"}
    against = sorted(m for m in _imports(path) if _wing(m) not in allowed and m != "nnsmc")
    assert not against, f"{path.relative_to(PACKAGE)} ({own}) imports {against}"


# The one import cycle kept on purpose: Result.plot imports plotting inside the method, so that
# matplotlib stays out of the numerical core (as python-control does), and plotting draws Results.
INTENDED_CYCLE = {"nnsmc.analysis.result", "nnsmc.analysis.plotting"}


def _import_graph() -> dict[str, set[str]]:
    """Module -> the nnsmc modules it imports (those inside functions included), over every file of
    the package; a package is its __init__.py, a `from module import name` of an attribute the module."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        graph[module] = set()
        for target in _imports(path):
            while _module_path(target) is None:         # `from .. import name` of a package attribute
                target = target.rpartition(".")[0]
            graph[module].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while v not in component:
                component.add(stack.pop())
            on_stack.difference_update(component)
            if len(component) > 1:
                found.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_but_the_intended_one():
    """No module imports, directly or through others, a module that imports it: each dependency points
    one way, so any module can be read (and loaded) after the ones it uses. Except INTENDED_CYCLE."""
    graph = _import_graph()
    cycles = _cycles(graph)
    assert INTENDED_CYCLE in cycles     # seen: the graph has the imports inside functions
    unintended = [sorted(c) for c in cycles if c != INTENDED_CYCLE]
    assert not unintended, f"import cycles: {unintended}"


def test_the_controller_process_does_not_import_matplotlib():
    """The process that runs beside a robot loads the builders it needs (studies/configuration.py),
    not the figures and report pages of the studies."""
    code = "import sys, nnsmc.realtime.controller_process; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False"]
