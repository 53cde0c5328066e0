"""Property test: any scenario file either runs a short simulation with finite outputs or exits 2
with one line; never a traceback, never a leftover folder.

Generated files: a valid short scenario with random edits (values in range, of the wrong type,
non-finite, huge; keys removed or unknown; insects, boxes and thermal objects added), random
TOML tables, random text and random bytes. Every case goes through ``cyborgsim.cli.main``
unless it loads and its world must be built: then one in four runs the whole CLI (3 control
steps), the others build the simulation and step it 3 times (what is slow is the build).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from cyborgsim import cli
from cyborgsim.runs.backpacks import build_simulation
from cyborgsim.scenario import loader as scenario
from cyborgsim.scenario.spec import SCHEMA
from cyborgsim.schema import Field, ScenarioError, Section
from cyborgsim.sensors.thermal_camera import CAMERA_SECTION
from cyborgsim.worlds.thermal.objects import THERMAL_OBJECT_KINDS

N_CASES = int(os.environ.get("CYBORGSIM_FUZZ_CASES", "500"))  # 500 in CI: one file each

BASE: dict[str, Any] = {
    "duration_s": 0.03, "seed": 0,
    "arena": {"size_m": [1.0, 1.0], "wall_height_m": 0.05},
    "insects": [{"name": "a", "x_m": 0.0, "y_m": 0.0, "drive": "cpg",
                 "cpg": {"step_frequency_hz": 6.0}}],
    "outputs": {"plot": False, "video": False},
}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}"
                               for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict[str, Any]) -> str:
    """A table as TOML: one quoted key per line, nested tables inline."""
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in data.items())


def _fields(section: Section, prefix: tuple) -> list[tuple[tuple, Field]]:
    out = []
    for name, spec in section.fields.items():
        path = (*prefix, name, 0) if isinstance(spec, Section) and spec.many else (*prefix, name)
        if isinstance(spec, Section):
            out += _fields(spec, path)
        else:
            out.append((path, spec))
    return out


FIELDS = [f for f in _fields(SCHEMA, ()) if f[0][0] != "objects"] + \
    [(("thermal", "camera", name), spec) for name, spec in CAMERA_SECTION.fields.items()]

scalars = st.one_of(
    st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True),
    st.text(max_size=12), st.lists(st.floats(-5, 5), max_size=3))


def in_range(spec: Field) -> st.SearchStrategy:
    """A value of the field's kind, mostly inside its range."""
    lo = -100.0 if spec.minimum is None else spec.minimum
    hi = 100.0 if spec.maximum is None else spec.maximum
    if spec.kind is float:
        return st.floats(lo, hi)
    if spec.kind is int:
        return st.integers(math.ceil(lo), math.floor(hi))
    if spec.kind is bool:
        return st.booleans()
    if spec.kind is str:
        return st.sampled_from(spec.choices) if spec.choices else st.text(max_size=8)
    if spec.kind == "floats":
        return st.lists(st.floats(lo, hi), min_size=spec.length or 1, max_size=spec.length or 3)
    if spec.kind == "points":
        return st.lists(st.lists(st.floats(lo, hi), min_size=2, max_size=2), min_size=1,
                        max_size=3)
    return st.dictionaries(st.text(max_size=6), scalars, max_size=2)


@st.composite
def field_edit(draw) -> tuple[tuple, Any]:
    path, spec = draw(st.sampled_from(FIELDS))
    return path, draw(st.one_of(in_range(spec), in_range(spec), scalars))


def _set(data: dict, path: tuple, value: Any) -> None:
    node: Any = data
    for key in path[:-1]:
        if isinstance(key, int):
            while len(node) <= key:
                node.append({})
            node = node[key]
        else:
            node = node.setdefault(key, [] if key in ("insects", "boxes", "objects") else {})
            if not isinstance(node, dict | list):
                return
    if isinstance(node, dict):
        node[path[-1]] = value


@st.composite
def added_thing(draw) -> tuple[str, dict]:
    xy = {"x_m": draw(st.floats(-0.6, 0.6)), "y_m": draw(st.floats(-0.6, 0.6))}
    what = draw(st.sampled_from(("insects", "boxes", "objects")))
    if what == "insects":
        return what, {"name": draw(st.sampled_from(("b", "c", "a"))), **xy, "drive": "cpg",
                      "yaw_deg": draw(st.floats(-360, 360))}
    if what == "boxes":
        return what, {**xy, "length_m": draw(st.floats(0.01, 0.5)),
                      "width_m": draw(st.floats(0.01, 0.5)), "height_m": 0.05}
    return what, {"kind": draw(st.sampled_from(THERMAL_OBJECT_KINDS)), "name": "o", **xy,
                  "z_m": draw(st.sampled_from((0.0, 2.0))),
                  "params": draw(st.dictionaries(st.sampled_from(
                      ("skin_c", "size_m", "temperature_c", "hat")), scalars, max_size=1))}


@st.composite
def edited_scenario(draw) -> bytes:
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(("field", "field", "add", "remove", "unknown")))
        if kind == "field":
            _set(data, *draw(field_edit()))
        elif kind == "add":
            what, thing = draw(added_thing())
            target = data.setdefault("arena", {}) if what == "boxes" else data
            target.setdefault(what, []).append(thing)
        elif kind == "remove":
            key = draw(st.sampled_from(sorted(data)))
            data.pop(key)
        else:
            data[draw(st.text(min_size=1, max_size=8))] = draw(scalars)
    return to_toml(data).encode()


random_toml = st.dictionaries(
    st.sampled_from(("duration_s", "arena", "insects", "seed", "objects", "thermal", "x")),
    st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=5), inner, max_size=3)),
        max_leaves=6), max_size=4).map(lambda d: to_toml(d).encode())

files = st.one_of(
    edited_scenario(), edited_scenario(), edited_scenario(), random_toml,
    st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
    st.binary(max_size=200))


def _assert_one_line(message: str) -> None:
    assert "Traceback" not in message, message
    assert len(message.strip().splitlines()) == 1, message


def _run_cli(path: Path, out: Path, capsys) -> None:
    code = cli.main(["scenario", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    if code == 0:
        summary = json.loads((out / "summary.json").read_text())
        assert summary["duration_s"] > 0
        for csv in out.glob("trajectory*.csv"):
            table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
            assert len(table) == 4 and np.all(np.isfinite(table))  # t = 0 and 3 steps
    else:
        assert code == 2, captured.err
        _assert_one_line(captured.err)
        assert not out.exists()
    assert not out.with_name("out.partial").exists() and not out.with_name("out.lock").exists()


@settings(max_examples=N_CASES, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large])
@given(content=files, full_run=st.integers(0, 3))
def test_any_scenario_file_runs_or_is_one_line_exit_2(content: bytes, full_run: int,
                                                      capsys) -> None:
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    folder = Path(tempfile.mkdtemp(prefix="fuzz-"))
    try:
        path = folder / "s.toml"
        path.write_bytes(content)
        out = folder / "out"
        try:
            loaded = scenario.load(str(path))
        except ScenarioError as err:
            event("refused when loaded")
            _assert_one_line(str(err))
            _run_cli(path, out, capsys)  # the CLI says the same in one line, exit 2
            return
        if full_run == 0 and loaded.duration_s <= 0.05:
            event("whole CLI run")
            _run_cli(path, out, capsys)
            return
        try:
            sim = build_simulation(loaded, settle_s=0.0)
        except ScenarioError as err:
            event("refused when the world was built")
            _assert_one_line(str(err))
            return
        event("world built and stepped")
        for _ in range(3):
            for sample in sim.step():
                assert np.all(np.isfinite(sample.accel_mps2))
                assert np.all(np.isfinite(sample.gyro_radps))
        for i in range(sim.n_insects):
            assert np.all(np.isfinite(sim.true_pose(i)))
    finally:
        shutil.rmtree(folder)
        for s, handler in saved.items():
            signal.signal(s, handler)
