"""The public API's docstrings follow one convention, NumPy's (numpydoc), and docs/API.md is their
rendering by docs/api.py: every name of `nnsmc.__all__` has a docstring documenting each of its
parameters (a class: its constructor's) with a description, and what it returns."""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path

import pytest
from numpydoc.validate import Validator, get_doc_object, validate

import nnsmc

ROOT = Path(__file__).resolve().parents[1]

# The numpydoc codes that fail a public docstring: no docstring, a parameter not documented, an
# unknown parameter documented, a parameter without description, no Returns section (a function that
# returns), a return without description.
CODES = ("GL08", "PR01", "PR02", "PR07", "RT01", "RT03")


def _api_script():
    spec = importlib.util.spec_from_file_location("api_page", ROOT / "docs" / "api.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class FunctionValidator(Validator):
    """numpydoc's Validator, but a module-level function's first parameter named cls (the registry
    decorators' register_controller(cls), register_plant(cls)) is a parameter to document: numpydoc
    drops a first `self` or `cls` as if every function were a method."""

    def __init__(self, obj_name: str) -> None:
        super().__init__(get_doc_object(Validator._load_obj(obj_name)))

    @property
    def signature_parameters(self):
        params = super().signature_parameters
        if inspect.isfunction(self.obj) and "." not in self.obj.__qualname__:
            first = next(iter(inspect.signature(self.obj).parameters), None)
            if first in ("self", "cls"):
                return (first, *params)
        return params


def problems(name: str) -> list[str]:
    """The failing numpydoc findings of nnsmc.NAME, each as 'CODE message'."""
    found = validate(f"nnsmc.{name}", validator_cls=FunctionValidator)["errors"]
    return [f"{code} {message}" for code, message in found if code in CODES]


@pytest.mark.parametrize("name", sorted(nnsmc.__all__))
def test_every_public_name_has_a_complete_numpy_docstring(name):
    found = problems(name)
    assert not found, f"nnsmc.{name}: " + "; ".join(found)


MASS_MATRIX = nnsmc.mass_matrix.__doc__


@pytest.mark.parametrize("code, mutate", [
    ("GL08", lambda doc: None),
    ("PR01", lambda doc: doc.replace("q : array_like", "q_unused : array_like")),
    ("PR02", lambda doc: doc.replace("    Returns\n", "    extra : float\n        Not a parameter.\n\n    Returns\n")),
    ("PR07", lambda doc: doc.replace("Joint values, rad (m for a prismatic joint).", "")),
    ("RT01", lambda doc: doc.split("    Returns\n")[0]),
    ("RT03", lambda doc: doc.split("    Returns\n")[0] + "    Returns\n    -------\n    ndarray\n"),
])
def test_a_mutated_docstring_fails_the_check(code, mutate, monkeypatch):
    """The check can fail: each mutant of mass_matrix's docstring is caught by its code."""
    assert not problems("mass_matrix")
    mutant = mutate(MASS_MATRIX)
    assert mutant != MASS_MATRIX
    monkeypatch.setattr(nnsmc.mass_matrix, "__doc__", mutant)
    assert any(p.startswith(code) for p in problems("mass_matrix")), problems("mass_matrix")


def test_a_class_constructor_parameter_left_out_fails_the_check(monkeypatch):
    doc = inspect.getdoc(nnsmc.Payload)
    assert not problems("Payload") and "mass_kg : " in doc
    monkeypatch.setattr(nnsmc.Payload, "__doc__", doc.replace("mass_kg : ", "mass : "))
    assert any(p.startswith("PR01") and "mass_kg" in p for p in problems("Payload"))


def test_a_decorators_undocumented_cls_fails_the_check(monkeypatch):
    doc = inspect.getdoc(nnsmc.register_controller)
    assert not problems("register_controller") and "cls : type" in doc
    monkeypatch.setattr(nnsmc.register_controller, "__doc__", doc.replace("cls : type", "klass : type"))
    assert any(p.startswith("PR01") and "cls" in p for p in problems("register_controller"))


def test_the_api_page_is_the_rendering_of_the_docstrings():
    page = (ROOT / "docs" / "API.md").read_text()
    assert page == _api_script().render(), "docs/API.md is stale: run `python docs/api.py`"


def test_the_api_page_has_every_public_name_once():
    page = (ROOT / "docs" / "API.md").read_text()
    for name in nnsmc.__all__:
        assert page.count(f"### `nnsmc.{name}`") == 1, name


def test_the_api_page_check_fails_on_a_stale_page(tmp_path, monkeypatch):
    api = _api_script()
    monkeypatch.setattr(api, "API_MD", tmp_path / "API.md")
    assert api.main(["--check"]) == 1           # no page
    api.main([])
    assert api.main(["--check"]) == 0
    (tmp_path / "API.md").write_text((tmp_path / "API.md").read_text().replace("N m", "Nm", 1))
    assert api.main(["--check"]) == 1


def test_a_public_name_left_out_of_the_page_groups_is_an_error(monkeypatch):
    api = _api_script()
    monkeypatch.setattr(api, "GROUPS", api.GROUPS[:-1])
    with pytest.raises(ValueError, match="ConfigError"):
        api.render()
