"""The package's wings import downwards only (README, "Code layout"): cli -> realtime -> studies ->
envs -> sim -> controllers -> model, with analysis beside and the foundations under all. Read from
every module's import statements, those inside functions included."""

import ast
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


def _imports(path: Path) -> set[str]:
    """Every nnsmc module or package a file imports, as dotted names."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    package = parts[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(package[: len(package) - node.level + 1])
            target = ".".join(base + ([node.module] if node.module else []))
            found |= {f"{target}.{a.name}" for a in node.names} if node.module is None else {target}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("nnsmc"):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("nnsmc")}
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
