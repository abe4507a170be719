"""Generated bad input for every command and every file kind: exit status 2, one line `error: ...`,
no traceback, nothing written (test_faults.py injects faults into running sweeps).

Values are generated from the same declarations the files are checked against (schema.py,
configuration.TABLES): for each table and key, values of another type, non-finite numbers, sizes no
machine holds, unknown keys; files that are not UTF-8 or not TOML. No bad input may start a run:
the simulator is replaced by a tripwire. The tally printed at the end (`pytest -s`) is the figure
of docs/RELIABILITY.md."""

from __future__ import annotations

import collections
import io
import json
import re
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import nnsmc
from nnsmc.cli import main
from nnsmc.controllers import controller_names
from nnsmc.errors import ConfigError
from nnsmc.schema import INT64_MAX, matches, understood
from nnsmc.sim.plants import plant_names
from nnsmc.studies import configuration
from nnsmc.studies.sweeps.executors import SCHEDULER_ADDRESS
from nnsmc.studies.sweeps.spec import Sweep
from nnsmc.studies.sweeps.store import SweepStore

TALLY: collections.Counter = collections.Counter()
EXAMPLES = settings(max_examples=150, deadline=None)


@pytest.fixture(autouse=True, scope="module")
def _report_tally():
    yield
    print(f"\nfuzz: {sum(v for k, v in TALLY.items() if k.endswith('tried'))} cases, "
          + json.dumps(dict(sorted(TALLY.items()))))


@pytest.fixture(autouse=True)
def _no_run_may_start(monkeypatch):
    def tripwire(*args, **kwargs):
        raise AssertionError("a bad input started a run")
    monkeypatch.setattr(configuration, "simulate", tripwire)
    monkeypatch.setattr("nnsmc.studies.bench.run_benchmarks", tripwire)
    monkeypatch.setattr("nnsmc.studies.sweeps.run.run_sweep", tripwire)
    monkeypatch.setattr("nnsmc.studies.tuning.tune", tripwire)


def _refused_cleanly(args: list[str], kind: str, workdir: Path) -> None:
    """The command refuses in one line with status 2 and leaves `workdir` as it was."""
    before = sorted(workdir.rglob("*"))
    TALLY[f"{kind} tried"] += 1
    result = CliRunner().invoke(main, args)
    assert isinstance(result.exception, SystemExit), (args, result.exception)
    assert result.exit_code == 2, (args, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), (args, result.stderr)
    assert "Traceback" not in result.output
    assert sorted(workdir.rglob("*")) == before, (args, "wrote output")
    TALLY[f"{kind} refused"] += 1


# --- values of the declared tables -------------------------------------------------------------

ANY_VALUE = st.recursive(
    st.booleans() | st.integers(min_value=-2**70, max_value=2**70) | st.floats()
    | st.text(st.characters(codec="utf-8"), max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text("abc", min_size=1, max_size=3), inner,
                                                                  max_size=2),
    max_leaves=6)
NON_FINITE = st.sampled_from([float("nan"), float("inf"), -float("inf")])


def _tables(controller: str, scenario: str, plant: str) -> dict[str, dict]:
    data = {"controller": controller, "scenario": {"name": scenario}, "plant": {"name": plant}}
    return {table: keys(data) for table, keys in configuration.TABLES.items()}


def _numeric(annotation) -> bool:
    return matches(1.5, annotation)


def test_every_built_in_declaration_has_a_checked_type():
    for controller in controller_names():
        for scenario in nnsmc.scenario_names():
            for plant in plant_names():
                for table, keys in _tables(controller, scenario, plant).items():
                    assert all(understood(a) for a in keys.values()), (controller, scenario, plant, table, keys)


@st.composite
def bad_experiments(draw) -> dict:
    """A valid experiment with one defect: a value of another type, a non-finite number, a size no
    machine holds, an unknown key, or a table that is not a table."""
    controller = draw(st.sampled_from(controller_names()))
    scenario = draw(st.sampled_from(nnsmc.scenario_names()))
    plant = draw(st.sampled_from(plant_names()))
    data = {"controller": controller, "scenario": {"name": scenario}, "plant": {"name": plant}}
    tables = _tables(controller, scenario, plant)
    defect = draw(st.sampled_from(["type", "non-finite", "size", "unknown key", "not a table", "top"]))
    table = draw(st.sampled_from(sorted(tables)))
    keys = {k: a for k, a in tables[table].items() if k != "name"}
    if defect == "type":
        key = draw(st.sampled_from(sorted(tables[table])))
        data.setdefault(table, {})[key] = draw(ANY_VALUE.filter(lambda v: not matches(v, tables[table][key])))
    elif defect == "non-finite" and any(_numeric(a) for a in keys.values()):
        key = draw(st.sampled_from(sorted(k for k, a in keys.items() if _numeric(a))))
        data.setdefault(table, {})[key] = draw(NON_FINITE)
    elif defect == "size":
        size = draw(st.sampled_from(["duration", "sample time", "hidden"]))
        if size == "hidden" and "hidden" in tables["controller_options"]:
            data["controller_options"] = {"hidden": draw(st.integers(10**11, INT64_MAX))}
        elif size == "sample time":
            data["scenario"]["sample_time_s"] = draw(st.floats(1e-320, 1e-13))
        else:
            data["scenario"]["duration_s"] = draw(st.floats(1e10, 1e300))
    elif defect == "unknown key":
        key = draw(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12).filter(
            lambda k: k not in tables[table]))
        data.setdefault(table, {})[key] = 1.0
    elif defect == "not a table":
        data[table] = draw(ANY_VALUE.filter(lambda v: not isinstance(v, dict)))
    else:
        key = draw(st.sampled_from(["controller", "seed", "no_such_key"]))
        data[key] = draw(ANY_VALUE.filter(lambda v: not isinstance(v, int) or v > INT64_MAX
                                          or key != "seed" or v < 0))
        if key == "controller" and isinstance(data[key], str) and data[key] in controller_names():
            data[key] = [data[key]]
    return data


@st.composite
def damaged_files(draw, data: dict) -> bytes:
    """The TOML of `data`, or a copy of it made not UTF-8 or not TOML."""
    try:
        text = tomli_w.dumps(data).encode()
    except (TypeError, ValueError):    # a value TOML cannot hold: such a file is simply not TOML
        return b"[table\n"
    damage = draw(st.sampled_from(["none", "not UTF-8", "not TOML"]))
    at = draw(st.integers(0, len(text)))
    if damage == "not UTF-8":
        return text[:at] + draw(st.sampled_from([b"\xff", b"\xc3(", b"\xed\xa0\x80"])) + text[at:]
    if damage == "not TOML":
        return text + b"\n" + draw(st.sampled_from([b"= 1", b"[[[", b"key = ", b'k = "open']))
    return text


@st.composite
def bad_sweeps(draw) -> dict:
    """A sweep file with one defect in its base, its axes or its size."""
    valid_base = {"controller": "pd", "scenario": {"name": "hold"}}
    defect = draw(st.sampled_from(["base", "axis name", "axis values", "distribution", "size", "random"]))
    if defect == "base":
        return {"base": draw(bad_experiments()), "grid": {"seed": [0, 1]}}
    if defect == "axis name":
        name = draw(st.text("abcdefgh._", min_size=1, max_size=12).filter(
            lambda n: n not in ("controller", "seed") and not re.fullmatch(
                r"(controller_options|scenario|plant|sensor|gain_scale)\.\w+", n)))
        return {"base": valid_base, "grid": {name: [1.0]}}
    if defect == "axis values":
        table = draw(st.sampled_from(["controller_options", "scenario", "plant", "sensor"]))
        keys = _tables("pd", "hold", "analytic")[table]
        key = draw(st.sampled_from(sorted(keys)))
        bad = draw(ANY_VALUE.filter(lambda v: not matches(v, keys[key])))
        return {"base": valid_base, "grid": {f"{table}.{key}": [bad]}}
    if defect == "distribution":
        bad_bounds = st.lists(st.floats(allow_nan=True), max_size=3).filter(
            lambda b: not (len(b) == 2 and all(np.isfinite(b)) and b[0] <= b[1]))
        spec = draw(st.one_of(ANY_VALUE.filter(lambda v: not isinstance(v, dict)),
                              st.fixed_dictionaries({"uniform": bad_bounds}),
                              st.fixed_dictionaries({"integers": st.tuples(st.just(0), st.integers(2**63, 2**70))
                                                     .map(list)}),
                              st.fixed_dictionaries({"normal": st.just([0, 1])})))
        return {"base": valid_base, "random": {"samples": 2, "axes": {"plant.mass_scale": spec}}}
    if defect == "size":
        return {"base": valid_base, "max_runs": draw(st.integers(1, 5)), "grid": {"seed": list(range(6))}} \
            if draw(st.booleans()) else {"base": valid_base, "random": {
                "samples": draw(st.integers(10**6 + 1, 10**12)), "axes": {"plant.mass_scale": {"uniform": [0.5, 1]}}}}
    return {"base": valid_base, "random": {"samples": draw(st.integers(-5, -1)) if draw(st.booleans()) else 2,
                                           "seed": draw(st.integers(2**63, 2**70)),
                                           "axes": {"plant.mass_scale": {"uniform": [0.5, 1]}}}}


@pytest.mark.parametrize("command, contents, kind", [("run", bad_experiments, "configuration file"),
                                                     ("sweep", bad_sweeps, "sweep file")])
@EXAMPLES
@given(data=st.data())
@pytest.mark.slow
def test_every_bad_file_is_refused(command, contents, kind, data):
    """`nnsmc run` on a bad configuration file, `nnsmc sweep` on a bad sweep file."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.toml"
        path.write_bytes(data.draw(damaged_files(data.draw(contents()))))
        _refused_cleanly([command, str(path), "--out", str(Path(tmp) / "out")], f"{command}: {kind}", Path(tmp))


SHORT_SWEEP = {"base": {"controller": "pd", "scenario": {"name": "hold", "duration_s": 0.1}}, "grid": {"seed": [0, 1]}}


@EXAMPLES
@given(st.binary(max_size=64) | st.text(max_size=40).map(str.encode))
@pytest.mark.slow
def test_sweep_refuses_a_folder_whose_plan_is_damaged(plan):
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "sweep.toml", Path(tmp) / "out"
        path.write_text(tomli_w.dumps(SHORT_SWEEP))
        out.mkdir()
        (out / "plan.json").write_bytes(plan)
        _refused_cleanly(["sweep", str(path), "--out", str(out)], "sweep: plan file", Path(tmp))


NOT_ROWS = st.one_of(st.binary(min_size=1, max_size=30).filter(lambda b: b"\n" not in b and b.strip()),
                     st.sampled_from([b"[]", b"null", b"3", b'"run"', b'{"run": -1}', b'{"run": true}',
                                      b'{"run": 2}', b'{"run": 99}', b'{"run": "0"}', b"{}"]))


@EXAMPLES
@given(st.lists(st.tuples(st.booleans(), NOT_ROWS), min_size=1, max_size=8))
@pytest.mark.slow
def test_rows_that_are_not_rows_of_the_plan_are_ignored_with_a_warning(lines):
    """rows.jsonl: every line not a row of this plan (damaged, not a row, a run the plan does not
    have) is ignored with a warning; the rows of the plan are kept."""
    sweep = Sweep.from_dict(SHORT_SWEEP)
    TALLY["rows file tried"] += 1
    with tempfile.TemporaryDirectory() as tmp:
        store = SweepStore(Path(tmp), sweep)
        good = [{"run": 0, "error": ""}, {"run": 1, "error": ""}]
        content = [json.dumps(row).encode() for row in good]
        for before_rows, line in lines:
            content.insert(0 if before_rows else len(content), line)
        store.rows_path.write_bytes(b"\n".join(content) + b"\n")
        with pytest.warns(nnsmc.errors.NnsmcWarning, match="not rows of this sweep's plan"):
            assert store.rows() == good
            assert sorted(store.table()["run"]) == [0, 1]
    TALLY["rows file ignored with a warning"] += 1


# --- options of every command ------------------------------------------------------------------

BAD_NUMBER = st.one_of(st.text(max_size=6).filter(lambda t: not _is_float(t)), st.just("nan"), st.just("inf"),
                       st.just("-1"), st.just("0"), st.just("1e300"))
BAD_NAMES = st.text("abcxyz,", min_size=1, max_size=10).filter(
    lambda t: any(n.strip() not in controller_names() for n in t.split(",")) or not t.strip(","))


def _valid_mismatch(text: str) -> bool:
    """`--mismatch` as documented: comma-separated mass=F, friction=F, payload=F with F > 0 and
    armature=R with R >= 0 (empty items allowed)."""
    items = [item for item in text.split(",") if item]
    return all(re.fullmatch(r"(mass|friction|payload|armature)=(\d+\.?\d*|\.\d+)", item)
               and (float(item.split("=")[1]) > 0 or item.startswith("armature="))
               for item in items)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@st.composite
def bad_options(draw) -> list[str]:
    """A command with one bad option value."""
    command = draw(st.sampled_from(["demo", "reproduce", "compare", "bench", "tune", "sweep"]))
    choices = {
        "demo": [("--duration", BAD_NUMBER)],
        "reproduce": [("--duration", BAD_NUMBER), ("--seed", st.sampled_from(["-1", str(2**64), "x"])),
                      ("--controllers", BAD_NAMES), ("--plant", st.text(max_size=5)),
                      ("--mismatch", st.text("massfriction=0.x-,", min_size=1, max_size=14).filter(
                          lambda t: not _valid_mismatch(t)))],
        "compare": [("--controllers", BAD_NAMES), ("--seed", st.sampled_from(["-3", str(2**63)])),
                    ("--mismatch", st.sampled_from(["mass=0", "mass=-1", "friction=inf", "payload=nan", "x=1"]))],
        "bench": [("--repeats", st.sampled_from(["0", "99", "-1", "many"])), ("--runs", st.sampled_from(["0", "x"])),
                  ("--controllers", BAD_NAMES)],
        "tune": [("--seeds", st.sampled_from(["", "a", "1,,2", "-1", str(2**64)])),
                 ("--workers", st.sampled_from(["0", "100000"])), ("--samples", st.just("-1")),
                 ("--controllers", BAD_NAMES)],
        "sweep": [("--workers", st.sampled_from(["0", "100000", "two"])), ("--max-runs", st.just("0")),
                  ("--scheduler", st.text(max_size=20).filter(lambda a: not SCHEDULER_ADDRESS.fullmatch(a)))],
    }[command]
    option, values = draw(st.sampled_from(choices))
    return [command, option, draw(values)]


@EXAMPLES
@given(bad_options())
@pytest.mark.slow
def test_every_command_refuses_bad_option_values(args):
    with tempfile.TemporaryDirectory() as tmp:
        extra = []
        if args[0] == "sweep":
            (Path(tmp) / "s.toml").write_text(tomli_w.dumps(SHORT_SWEEP))
            extra = [str(Path(tmp) / "s.toml")]
        out = ["--out", str(Path(tmp) / ("out.json" if args[0] == "bench" else "out"))]
        _refused_cleanly([args[0], *extra, *args[1:], *out], f"{args[0]}: options", Path(tmp))


# --- result files ------------------------------------------------------------------------------

def _result_bytes(n: int = 5, **meta) -> bytes:
    arrays = {name: np.zeros(n) if name in ("t", "payload_kg", "tip_error") else np.zeros((n, 3))
              for name in nnsmc.analysis.result.SERIES}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, meta=np.array(json.dumps({"format_version": 1, **meta})), **arrays)
    return buffer.getvalue()


@st.composite
def damaged_results(draw) -> bytes:
    damage = draw(st.sampled_from(["truncated", "bytes changed", "newer version", "bad version", "series length",
                                   "series missing", "series of text", "meta not JSON"]))
    good = _result_bytes()
    if damage == "truncated":
        return good[:draw(st.integers(0, len(good) - 1))]
    if damage == "bytes changed":
        at = draw(st.integers(0, len(good) - 1))
        return good[:at] + bytes([good[at] ^ draw(st.integers(1, 255))]) + good[at + 1:]
    if damage in ("newer version", "bad version"):
        version = draw(st.integers(2, 2**70)) if damage == "newer version" else draw(ANY_VALUE.filter(
            lambda v: not isinstance(v, int) or isinstance(v, bool) or v < 1))
        buffer = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(good)) as old, zipfile.ZipFile(buffer, "w") as new:
            for item in old.namelist():
                content = old.read(item)
                if item == "meta.npy":
                    meta = np.lib.format.read_array(io.BytesIO(content))
                    replaced = io.BytesIO()
                    np.lib.format.write_array(replaced, np.array(str(meta).replace(
                        '"format_version": 1', f'"format_version": {json.dumps(version)}')))
                    content = replaced.getvalue()
                new.writestr(item, content)
        return buffer.getvalue()
    arrays = {name: np.zeros(5) if name in ("t", "payload_kg", "tip_error") else np.zeros((5, 3))
              for name in nnsmc.analysis.result.SERIES}
    name = draw(st.sampled_from(nnsmc.analysis.result.SERIES))
    meta = json.dumps({"format_version": 1})
    if damage == "series length":
        arrays[name] = np.zeros((draw(st.integers(0, 4)),) + arrays[name].shape[1:])
    elif damage == "series missing":
        del arrays[name]
    elif damage == "series of text":
        arrays[name] = np.full(arrays[name].shape, "x")
    else:
        meta = draw(st.sampled_from(["{", "[1, 2]", "", "null"]))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, meta=np.array(meta), **arrays)
    return buffer.getvalue()


@EXAMPLES
@given(damaged_results())
def test_result_load_refuses_damaged_files_naming_them(content):
    TALLY["result file tried"] += 1
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.npz"
        path.write_bytes(content)
        try:
            loaded = nnsmc.Result.load(path)
        except ConfigError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
            TALLY["result file refused"] += 1
            return
        # a change that left the data intact (a zip header's timestamp): it must load unchanged
        assert all(np.array_equal(getattr(loaded, n), 0 * getattr(loaded, n)) for n in nnsmc.analysis.result.SERIES)
        TALLY["result file intact"] += 1
