"""Malformed specs and options, generated: ``run``, ``optimize`` and ``sensitivity`` answer
each with one line on stderr, exit code 2, and no work done (issue 25).

The generator mutates the shipped specs (``sweeps/``), made quick first (short linear
runs, few samples) so that a mutation the checks miss costs seconds, not minutes. One mutation
per example, each invalid by the spec vocabulary itself: a value of the wrong type, a
number outside its parameter's range (NaN, infinities, 1e300, negative, huge), an
unknown key, a missing required table, a bad axis, a bad option. The CLI runs in-process
(:func:`eelsweep.cli.main`), so an example costs the validation alone.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import re
import tempfile
import tomllib
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from eelsweep.cli import main as cli_main  # noqa: E402
from eelsweep.optimize.spec import parse_optimization_spec  # noqa: E402
from eelsweep.sensitivity.spec import parse_sensitivity_spec  # noqa: E402
from eelsweep.sweep.params import PARAMETERS, lookup  # noqa: E402
from eelsweep.sweep.spec import parse_spec  # noqa: E402

SWEEPS = Path(__file__).resolve().parent.parent / "sweeps"
EXAMPLES = settings(
    max_examples=50,
    deadline=None,
    database=None,  # nothing written into the checkout
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: One line, the project's error form (``eelsweep run: error: ...`` for argparse's own).
ONE_LINE = re.compile(r"^eelsweep( \w+)?: error: [^\n]+\n$")


# ------------------------------------------------------------------------ TOML out
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    """TOML of a spec dict: tables as [a.b], the axes as [[axes]], anything nested inline."""
    lines = [f"{json.dumps(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, (dict, list))]

    def table(path: list[str], d: dict) -> None:
        lines.append("[" + ".".join(json.dumps(p) for p in path) + "]")
        lines.extend(f"{json.dumps(k)} = {_value(v)}" for k, v in d.items() if not isinstance(v, dict))
        for k, v in d.items():
            if isinstance(v, dict):
                table([*path, k], v)

    for k, v in doc.items():
        if isinstance(v, dict):
            table([k], v)
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines.append(f"[[{json.dumps(k)}]]")
                lines.extend(f"{json.dumps(a)} = {_value(b)}" for a, b in item.items())
        elif isinstance(v, list):
            lines.append(f"{json.dumps(k)} = {_value(v)}")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------- the valid shipped specs
def _quick(doc: dict, kind: str) -> dict:
    """A shipped spec made quick to run (short linear runs, few samples), if it stays valid."""
    doc = copy.deepcopy(doc)
    base = doc.setdefault("base", {})
    base.update(model="linear", duration=2.0, dt=2e-3)
    metrics = base.setdefault("metrics", {})
    metrics["min_time_s"] = 0.2
    metrics.pop("stop_when_steady", None)
    if kind == "sensitivity" and isinstance(doc.get("sensitivity"), dict):
        doc["sensitivity"]["n"] = 2 if doc["sensitivity"].get("method") == "morris" else 4
    return doc


_PARSERS = {"run": parse_spec, "optimize": parse_optimization_spec, "sensitivity": parse_sensitivity_spec}


def _shipped(kind: str, paths) -> list[dict]:
    docs = []
    for path in paths:
        doc = _quick(tomllib.loads(path.read_text()), kind)
        try:
            _PARSERS[kind](to_toml(doc), str(path))
        except Exception:  # another kind's spec, or one whose segments need its duration: left out
            continue
        docs.append(doc)
    assert docs, f"no shipped {kind} spec stays valid when made quick"
    return docs


SPECS = {
    "run": _shipped("run", [*SWEEPS.glob("*.toml"), *(SWEEPS / "paper" / "reduced").glob("*.toml")]),
    "optimize": _shipped("optimize", sorted((SWEEPS / "optimize").glob("*.toml"))),
    "sensitivity": _shipped("sensitivity", sorted((SWEEPS / "sensitivity").glob("*.toml"))),
}
#: Tables each kind of spec cannot do without.
REQUIRED = {"run": (), "optimize": ("variables",), "sensitivity": ("sensitivity", "variables")}


# ------------------------------------------------------------------------ mutations
NAMES = st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12).map(lambda s: "zz" + s)
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])


def other_type(value) -> st.SearchStrategy:
    """A value of another TOML type than ``value``'s."""
    options = {
        bool: st.sampled_from(["yes", 1, [True]]),
        int: st.sampled_from(["7", True, [7], {"a": 7}]),
        float: st.sampled_from(["0.5", True, [0.5], {"a": 0.5}]),
        str: st.sampled_from([7, 2.5, True, [], {"a": 1}]),
        list: st.sampled_from([7, "x", True]),
        dict: st.sampled_from([7, "x", [1, 2]]),
    }
    return options[type(value)]


def invalid_for(name: str) -> st.SearchStrategy:
    """Values parameter ``name`` refuses by its own schema (type, finiteness, range)."""
    p = lookup(name)
    if p.kind in ("float", "int"):
        bad = [NON_FINITE, st.sampled_from(["1.0", True, [1.0]])]
        if p.kind == "int":
            bad.append(st.sampled_from([2.5, 1e300]))
        if p.low is not None:
            below = st.floats(min_value=1e-9, max_value=1e300).map(lambda d: p.low - d)
            bad.append(below | st.just(p.low) if p.low_open else below)
        if p.high is not None:
            above = st.floats(min_value=1e-9, max_value=1e300).map(lambda d: p.high + max(d, abs(p.high) * 1e-6))
            bad.append(above | st.just(1e300))
        if p.kind == "int" and p.high is not None:
            bad.append(st.just(10**12))
        return st.one_of(bad)
    if p.kind == "str":
        return st.one_of(st.sampled_from([7, 2.5, True, ["a"]]), NAMES.map(lambda s: "not-" + s))
    if p.kind == "bool":
        return st.sampled_from(["true", 1, 0.0, []])
    if p.kind == "floats":
        bad = [st.just([]), st.just("1.0"), NON_FINITE.map(lambda v: [v])]
        if p.low is not None:
            bad.append(st.just([p.low - 1.0]))
        return st.one_of(bad)
    return other_type([])  # segments, points: lists of tables or pairs


def _parameter_tables(doc: dict) -> list[tuple[str, ...]]:
    """Paths of the tables whose keys are sweep parameters: [base], [base.metrics], scenarios."""
    tables = [("base",)] if isinstance(doc.get("base"), dict) else []
    if isinstance(doc.get("base", {}).get("metrics"), dict):
        tables.append(("base", "metrics"))
    tables += [("scenarios", s) for s in doc.get("scenarios", {})]
    return tables


def _table(doc: dict, path: tuple[str, ...]) -> dict:
    for key in path:
        doc = doc[key]
    return doc


@st.composite
def malformed_spec(draw, kind: str) -> dict:
    doc = copy.deepcopy(draw(st.sampled_from(SPECS[kind])))
    tables = _parameter_tables(doc)
    moves = ["unknown_top", "unknown_key", "bad_parameter", "bad_parameter"]
    if REQUIRED[kind]:
        moves.append("missing_table")
    if doc.get("axes"):
        moves += ["bad_axis", "bad_axis"]
    other = [(k,) for k, v in doc.items() if isinstance(v, dict) and k not in ("base", "scenarios")]
    if other:
        moves.append("bad_field")
    move = draw(st.sampled_from(moves))
    if move == "unknown_top":
        doc[draw(NAMES)] = {"x": 1}
    elif move == "unknown_key":
        path = draw(st.sampled_from(tables + other))
        _table(doc, path)[draw(NAMES)] = draw(st.sampled_from([1, 1.5, "x", True]))
    elif move == "bad_parameter":
        path = draw(st.sampled_from(tables))
        prefix = "metrics." if path == ("base", "metrics") else ""
        names = [n[len(prefix) :] for n in PARAMETERS if (n.startswith("metrics.") == bool(prefix))]
        names = [n for n in names if n != "stop_when_steady"] or names
        # a parameter the spec sets (an edit of it) or any the schema knows (an addition)
        table = _table(doc, path)
        present = [k for k, v in table.items() if not isinstance(v, dict) and lookup(prefix + k)]
        known = st.sampled_from([*names, "A_1", "O_2", "e_3"] if not prefix else names)
        name = draw(st.sampled_from(present) | known if present else known)
        table[name] = draw(invalid_for(prefix + name))
    elif move == "missing_table":
        del doc[draw(st.sampled_from(REQUIRED[kind]))]
    elif move == "bad_axis":
        axis = draw(st.sampled_from(doc["axes"]))
        axis_move = draw(st.sampled_from(["unknown", "empty", "value", "num", "no_form"]))
        if axis_move == "unknown":
            axis[draw(NAMES)] = 1
        elif axis_move == "no_form":
            for form in ("param", "zip", "cases", "union"):
                axis.pop(form, None)
            axis.setdefault("values", [1.0])
        else:
            axis.clear()
            name = draw(st.sampled_from(["c_o", "c_a", "frequency_hz", "n_elements", "e_2", "duration"]))
            axis["param"] = name
            if axis_move == "empty":
                axis["values"] = []
            elif axis_move == "value":
                axis["values"] = [PARAMETERS.get(name, lookup(name)).default or 0.5, draw(invalid_for(name))]
            else:
                axis.update(start=0.0, stop=1.0)
                axis["num"] = draw(st.sampled_from([0, -1, 2.5, "3", 10**12, 2**40]))
    else:  # a field of the spec's own tables ([sweep], [optimize], [sensitivity], [objective], ...)
        path = draw(st.sampled_from(other))
        table = _table(doc, path)
        scalar = [k for k, v in table.items() if not isinstance(v, dict)]
        if not scalar:
            table[draw(NAMES)] = 1
        else:
            key = draw(st.sampled_from(scalar))
            table[key] = draw(other_type(table[key]))
    return doc


#: Options every command that runs cases shares, each with values they refuse.
BAD_OPTIONS = st.sampled_from(
    [
        ["--jobs", "0"],
        ["--jobs", "-3"],
        ["--jobs", "two"],
        ["--backend", "threads"],
        ["--backend", "dask", "--scheduler", "127.0.0.1::8786"],
        ["--backend", "dask", "--scheduler", "tcp://host:notaport"],
        ["--no-such-option"],
    ]
)


def run_cli(argv: list[str]) -> tuple[int, str]:
    """``eelsweep ARGV`` in this process: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli_main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    return code, err.getvalue()


def assert_refused(kind: str, text: str, options: list[str] = ()) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        spec, out = Path(tmp) / "spec.toml", Path(tmp) / "out"
        spec.write_text(text, encoding="utf-8")
        code, err = run_cli([kind, str(spec), "--out", str(out), "--backend", "serial", *options])
        assert code == 2 and ONE_LINE.match(err), f"exit {code}, stderr {err!r} for\n{text}"
        assert not out.exists() or not any(out.iterdir()), f"work was done for\n{text}: {list(out.iterdir())}"


@pytest.mark.parametrize("kind", sorted(SPECS))
def test_the_generator_starts_from_valid_specs(kind):
    # the mutations alone make the specs invalid: each base spec passes as it is
    for doc in SPECS[kind]:
        assert _PARSERS[kind](to_toml(doc)).n_cases >= 1  # raises on an invalid base spec


@pytest.mark.parametrize("kind", sorted(SPECS))
@EXAMPLES
@given(data=st.data())
def test_a_malformed_spec_is_refused_in_one_line_before_any_work(kind, data):
    assert_refused(kind, to_toml(data.draw(malformed_spec(kind))))


@pytest.mark.parametrize("kind", sorted(SPECS))
@settings(EXAMPLES, max_examples=15)
@given(data=st.data())
def test_a_bad_option_is_refused_in_one_line_before_any_work(kind, data):
    doc = data.draw(st.sampled_from(SPECS[kind]))
    assert_refused(kind, to_toml(doc), data.draw(BAD_OPTIONS))


@pytest.mark.parametrize(
    "kind, text, message",
    [
        # found by the generator: the readers took n_actuators and head_ratio from [base]
        # before [base] was checked (a TypeError, a ValueError traceback)
        (
            "optimize",
            '[optimize]\nmethod = "differential_evolution"\n[base]\nn_actuators = "1.0"\n[variables]\n'
            'A_1 = [0.0, 5.0]\n[objective]\nmaximize = "speed_m_s"\n',
            "eelsweep: error: base.n_actuators: n_actuators must be an integer (got a string '1.0')\n",
        ),
        (
            "sensitivity",
            '[sensitivity]\nmethod = "morris"\nn = 2\n[base]\nhead_ratio = "x"\n[variables]\nA_1 = [0.0, 5.0]\n',
            "eelsweep: error: base.head_ratio: head_ratio must be a number (got a string 'x')\n",
        ),
    ],
)
def test_the_study_readers_check_base_before_reading_it(kind, text, message, tmp_path):
    (tmp_path / "spec.toml").write_text(text)
    code, err = run_cli([kind, str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out")])
    assert (code, err) == (2, message)
    assert not (tmp_path / "out").exists()
