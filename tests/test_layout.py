"""The package's wings import downwards only (README, "Code layout"): cli -> realtime -> studies ->
envs -> sim -> controllers -> model, with analysis beside and the foundations under all. Read from
every module's import statements, those inside functions included."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "nnsmc"
FOUNDATIONS = {"errors", "_atomic", "_archive", "_engine_output", "_jit", "_validation", "schema", "sampling",
               "_plugins", "_extras", "interrupts", "_gym_registration"}
BELOW = {   # what each wing may import besides itself and the foundations
    "model": set(),
    "controllers": {"model"},
    "analysis": set(),
    "sim": {"controllers", "model", "analysis"},
    "envs": {"sim", "model", "analysis"},
    "studies": {"envs", "sim", "controllers", "model", "analysis"},
    "realtime": {"_click_types", "studies", "sim", "controllers", "model", "analysis"},
    "_click_types": {"sim", "model"},
    "cli": {"_click_types", "realtime", "studies", "envs", "sim", "controllers", "model", "analysis"},
}


def _wing(module: str) -> str:
    """'nnsmc.sim.plant' -> 'sim'; a foundation -> 'foundations'."""
    first = module.split(".")[1] if "." in module else ""
    return "foundations" if first in FOUNDATIONS else first


def _module_path(module: str) -> Path | None:
    """The file of the nnsmc module or package `module`, or None if it names none (an attribute)."""
    path = PACKAGE.parent.joinpath(*module.split("."))
    return next((p for p in (path.with_suffix(".py"), path / "__init__.py") if p.is_file()), None)


def _module_name(path: Path) -> str:
    """src/nnsmc/sim/plant.py -> 'nnsmc.sim.plant' (a package's __init__.py keeps its '__init__')."""
    return ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)


def _import_statements(path: Path):
    """(node, module) of each of a file's import statements from nnsmc: `module` the absolute name
    of what a `from` statement imports from, None for an `import` statement."""
    package = _module_name(path).split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            yield node, ".".join(base + ([node.module] if node.module else []))
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("nnsmc"):
            yield node, node.module
        elif isinstance(node, ast.Import) and any(a.name.startswith("nnsmc") for a in node.names):
            yield node, None


def _imports(path: Path) -> set[str]:
    """Every nnsmc module or package a file imports, as dotted names (`from package import module`
    names the module too)."""
    found = set()
    for node, target in _import_statements(path):
        if target is None:
            found |= {a.name for a in node.names if a.name.startswith("nnsmc")}
            continue
        found |= {f"{target}.{a.name}" for a in node.names} if node.level and node.module is None else {target}
        found |= {f"{target}.{a.name}" for a in node.names if _module_path(f"{target}.{a.name}")}
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py")
                 if p.parent != PACKAGE or p.stem not in {"__init__", "__main__"})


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


def _private_to(name: str) -> str | None:
    """The wing that keeps the dotted nnsmc `name` to itself, or None if it is public. Its first part
    with a single leading underscore makes it private: a module (sim/_mujoco_loop.py) to the wing whose
    folder holds it, any other name (sim.simulation._command) to the wing of its module. The
    package's top-level modules (_jit, _validation, _click_types) are held by the package's folder:
    private to the package (not its users' interface) and shared by its wings, as diffrax's are."""
    parts = name.split(".")
    for i, part in enumerate(parts[1:], start=2):
        if part.startswith("_") and not part.startswith("__"):
            head = ".".join(parts[:i])
            if _module_path(head) is None:
                return _wing(".".join(parts[:i - 1]))
            if i > 2:
                return _wing(head)
    return None


def _used_names(path: Path) -> set[str]:
    """Every nnsmc name a file imports (`from module import name`: module.name) and every attribute
    it reads of a module it imports (`module.name`, `package.module.name`), as dotted names."""
    found, bound = set(), {}
    for node, target in _import_statements(path):
        for a in node.names:
            if target is None and a.name.startswith("nnsmc"):       # `import nnsmc.x [as y]`
                found.add(a.name)
                bound[a.asname or "nnsmc"] = a.name if a.asname else "nnsmc"
            elif target is not None:
                found.add(f"{target}.{a.name}")
                if _module_path(f"{target}.{a.name}"):
                    bound[a.asname or a.name] = f"{target}.{a.name}"
    for node in ast.walk(ast.parse(path.read_text())):
        attributes = []
        while isinstance(node, ast.Attribute):
            attributes.insert(0, node.attr)
            node = node.value
        if attributes and isinstance(node, ast.Name) and node.id in bound:
            found.add(".".join([bound[node.id], *attributes]))
    return found


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: p.relative_to(PACKAGE).as_posix())
def test_no_module_uses_another_wings_private_names(path):
    """The leading underscore means one thing: private to its wing. Not "a compiled kernel": a
    kernel that another wing calls is public, and says in its docstring that it is compiled."""
    own = _wing(_module_name(path))
    against = sorted(name for name in _used_names(path) if _private_to(name) not in (None, own))
    assert not against, f"{path.relative_to(PACKAGE)} ({own}) uses {against}"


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
