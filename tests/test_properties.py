"""Property-based tests (hypothesis) of the loaders and the CLI's argument checks.

The property, everywhere: a hostile input gives a ``CerlpError`` (on the CLI: exit 2 and one
line on stderr) or a valid result, never another exception nor a numpy warning; a result is
finite and within its documented range. Examples are few per test (``max_examples``) and there is no deadline, so the
whole file runs in well under a minute.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cerlp_vln.cli import build_parser, main
from cerlp_vln.config import CONFIG_ROOT, load_yaml
from cerlp_vln.embodiment import MAX_IMAGE_SIDE, MAX_SCAN_BINS, load_camera_info, load_embodiment
from cerlp_vln.errors import CerlpError
from cerlp_vln.fileio import load_image_npy

# A numpy RuntimeWarning (overflow, invalid value) leaking out of a loader is a failure too.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

FAST = settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True)
FEW = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow],
               derandomize=True)

_TMP = Path(tempfile.mkdtemp(prefix="cerlp-props-"))


def _file(name: str, content: bytes | str) -> Path:
    p = _TMP / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass"))
    return p


# -- YAML trees -------------------------------------------------------------------------------------
leaves = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10), st.integers(), st.floats(),   # floats: nan and inf too
    st.floats(-5, 5), st.text(max_size=6), st.sampled_from(["1e-3", "front", "plumb_bob", "dmr1", ""]))
trees = st.recursive(leaves, lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(st.one_of(st.text(max_size=5), st.integers(0, 3)), inner, max_size=3),
                     max_leaves=6)


def _paths(tree, prefix=()):
    """Every (path to a value) of a nested dict/list tree."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


@st.composite
def mutated(draw, base: dict):
    """``base`` with a few random edits: a value replaced by a random tree, a key dropped, a key added."""
    tree = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(tree) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = tree
        for k in path[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
        if op == "replace":
            parent[path[-1]] = draw(trees)
        elif op == "drop":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = draw(trees)
        else:
            parent.append(draw(trees))
    return tree


def _dump(data) -> str:
    return yaml.safe_dump(data, allow_unicode=True)


def _finite_fields(obj, where="") -> None:
    """Every float of a (nested) dataclass is finite."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            _finite_fields(getattr(obj, f.name), f"{where}.{f.name}")
    elif isinstance(obj, (tuple, list)):
        for i, v in enumerate(obj):
            _finite_fields(v, f"{where}[{i}]")
    elif isinstance(obj, float):
        assert math.isfinite(obj), where


ROBOT = yaml.safe_load((CONFIG_ROOT / "robots" / "dmr6.yaml").read_text())
CAMERA = yaml.safe_load((CONFIG_ROOT / "cameras" / "orbbec_femto_bolt_rgb.yaml").read_text())
VLN = yaml.safe_load((CONFIG_ROOT / "vln" / "paper.yaml").read_text())


@FAST
@given(mutated(ROBOT))
def test_robot_configs(data):
    path = _file("robot.yaml", _dump(data))
    try:
        emb = load_embodiment(path)
    except CerlpError:
        return
    _finite_fields(emb)
    b, lim, sc = emb.body, emb.limits, emb.scan
    assert min(b.l_front, b.l_rear, b.width, b.height) > 0
    assert min(lim.v_max, lim.w_max, lim.a_v_max, lim.a_w_max) > 0
    assert 1 <= sc.bins <= MAX_SCAN_BINS and 0 <= sc.range_min < sc.range_max and 1 <= sc.fov_deg <= 360
    assert b.height > sc.h_min and emb.h_max > sc.h_min
    for cam in emb.cameras:
        i = cam.intrinsics
        assert 1 <= i.width <= MAX_IMAGE_SIDE and 1 <= i.height <= MAX_IMAGE_SIDE and i.fx > 0 and i.fy > 0


@FAST
@given(mutated(CAMERA))
def test_camera_configs(data):
    path = _file("cam.yaml", _dump(data))
    try:
        intr = load_camera_info(path)
    except CerlpError:
        return
    _finite_fields(intr)
    assert 1 <= intr.width <= MAX_IMAGE_SIDE and 1 <= intr.height <= MAX_IMAGE_SIDE
    assert intr.fx > 0 and intr.fy > 0 and np.isfinite(intr.K).all()
    assert len(intr.distortion) in (0, 4, 5, 8)


@FAST
@given(mutated(VLN))
def test_vln_configs(data):
    from cerlp_vln.vln.config import POLICIES, load_vln_config

    path = _file("vln.yaml", _dump(data))
    try:
        cfg = load_vln_config(path)
    except CerlpError:
        return
    _finite_fields(cfg)
    assert cfg.policy in POLICIES and cfg.decision_rate_hz > 0 and cfg.stop.threshold >= cfg.rules.s_turn


@FAST
@given(st.one_of(st.binary(max_size=200), st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
                 trees.map(lambda t: _dump(t).encode())))
def test_any_bytes_as_a_yaml_file(content):
    path = _file("any.yaml", content)
    try:
        data = load_yaml(path)
    except CerlpError as exc:
        assert "\n" not in str(exc) and "<unicode string>" not in str(exc)
        return
    assert isinstance(data, dict)


@FAST
@given(st.one_of(mutated({"s1": 0.5, "s2": 0.02, "camera": "cam.yaml", "n_images": 4, "rmse_depth_m": 0.01}),
                 st.binary(max_size=120)))
def test_calibration_files(data):
    from cerlp_vln.perception.scale import load_calibration

    path = _file("cal.yaml", data if isinstance(data, bytes) else _dump(data))
    try:
        cal = load_calibration(path)
    except CerlpError:
        return
    _finite_fields(cal)
    assert cal.n_images >= 0 and cal.n_corners >= 0 and cal.rmse_depth_m >= 0
    z = cal.correction.metric_depth(np.linspace(-2, 2, 9, dtype=np.float32))
    assert np.all(np.isnan(z) | ((z > 0) & np.isfinite(z)))


# -- arrays and .npy files --------------------------------------------------------------------------
dtypes = st.sampled_from([np.float16, np.float32, np.float64, np.int8, np.uint8, np.int32, np.uint16, np.int64,
                          np.bool_, np.complex64, ">f4"])
arrays = hnp.arrays(dtypes, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=9))


@pytest.fixture(scope="module")
def v2s():
    from cerlp_vln.perception.visual_to_scan import VisualToScan
    from cerlp_vln.scan import ScanGrid

    emb = load_embodiment("dmr6")
    sc = emb.scan
    return emb, VisualToScan(emb, ScanGrid(sc.bins, np.deg2rad(sc.fov_deg), sc.range_min, sc.range_max))


@FAST
@given(arrays)
def test_depth_arrays_load_and_scan_within_range(v2s, arr):
    emb, to_scan = v2s
    np.save(_TMP / "d.npy", arr)
    try:
        depth = load_image_npy(_TMP / "d.npy", "--depth")
    except CerlpError:
        assert arr.ndim != 2 or 0 in arr.shape or arr.dtype.kind in "bc"
        return
    assert depth.dtype == np.float32 and depth.shape == arr.shape and arr.dtype.kind in "iuf"
    scan = to_scan.camera_scan(emb.cameras[0], depth)
    g = scan.grid
    assert np.all(np.isfinite(scan.ranges)) and np.all((scan.ranges >= g.range_min) & (scan.ranges <= g.range_max))


def _npy_bytes(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


GOOD_NPY = _npy_bytes(np.linspace(0.5, 4.0, 48, dtype=np.float32).reshape(6, 8))


@st.composite
def damaged(draw, good: bytes, header: int):
    """``good`` cut short, overwritten in a span, with bytes appended or inserted, or replaced by noise."""
    kind = draw(st.sampled_from(["cut", "overwrite", "append", "insert", "noise", "header+noise"]))
    if kind == "cut":
        return good[:draw(st.integers(0, len(good) - 1))]
    if kind == "noise":
        return draw(st.binary(max_size=400))
    if kind == "header+noise":
        return good[:header] + draw(st.binary(max_size=400))
    at = draw(st.integers(0, len(good)))
    junk = draw(st.binary(min_size=1, max_size=64))
    if kind == "overwrite":
        return good[:at] + junk + good[at + len(junk):]
    if kind == "append":
        return good + junk
    return good[:at] + junk + good[at:]


@FAST
@given(damaged(GOOD_NPY, 10))
def test_damaged_npy_files(content):
    path = _file("x.npy", content)
    try:
        arr = load_image_npy(path, "--rel-depth")
    except CerlpError as exc:
        assert "--rel-depth" in str(exc) and "\n" not in str(exc)
        return
    assert arr.dtype == np.float32 and arr.ndim == 2 and min(arr.shape) >= 1


@FAST
@given(hnp.arrays(np.float64, st.integers(0, 12), elements=st.floats(allow_nan=True, allow_infinity=True)),
       st.sampled_from([0.0, 1e-3, 1.0]))
def test_scale_fit_is_refused_or_finite(rel, ridge):
    from cerlp_vln.perception.calibration import fit_scale

    z = np.linspace(0.5, 5.0, len(rel))
    ok = np.isfinite(rel)
    try:
        corr = fit_scale(rel[ok], z[ok], ridge)
    except CerlpError:
        return
    assert math.isfinite(corr.s1) and math.isfinite(corr.s2)
    with np.errstate(over="ignore"):
        rel32 = rel.astype(np.float32)
    with np.errstate(all="raise", under="ignore"):   # no numpy warning leaks out of the correction
        d = corr.metric_depth(rel32)
    assert np.all(np.isnan(d) | ((d > 0) & np.isfinite(d)))


# -- .rrd logs --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def good_rrd(tmp_path_factory) -> bytes:
    from tests.app.test_recorder import write_episode

    path = tmp_path_factory.mktemp("rrd") / "ep.rrd"
    write_episode(path, 12, finish=True, flush_every=3)
    return path.read_bytes()


@FEW
@given(st.data())
def test_damaged_rrd_logs(good_rrd, data):
    from cerlp_vln.app.replay_log import read_episode, summarize

    content = data.draw(damaged(good_rrd, 12))
    path = _file("ep.rrd", content)
    try:
        log = read_episode(path)
    except CerlpError as exc:
        assert "\n" not in str(exc)
        return
    s = summarize(log)
    assert s.outcome in ("reached", "wrong_object", "collision", "timeout", "truncated")
    assert s.steps >= 0 and math.isfinite(s.sim_time_s) and s.sim_time_s >= 0
    assert math.isfinite(s.path_length_m) and s.path_length_m >= 0


# -- the CLI's argument checks ----------------------------------------------------------------------
# (argv before the option, option, check of the parsed value)
NUMERIC_OPTIONS = [
    (["scan", "--robot", "r", "--example"], "--bins", lambda v: 1 <= v <= MAX_SCAN_BINS),
    (["run", "x"], "--max-time", lambda v: math.isfinite(v) and v > 0),
    (["eval", "barn", "--barn-dir", "d"], "--seed", lambda v: v >= 0),
    (["eval", "barn", "--barn-dir", "d"], "--v-max", lambda v: math.isfinite(v) and v > 0),
    (["eval", "barn", "--barn-dir", "d"], "--runs", lambda v: v >= 1),
    (["eval", "barn", "--barn-dir", "d"], "--range-noise", lambda v: math.isfinite(v) and v >= 0),
    (["eval", "vln"], "--seed", lambda v: v >= 0),
    (["eval", "vln"], "--episodes", lambda v: v >= 1),
    (["eval", "vln"], "--max-time", lambda v: math.isfinite(v) and v > 0),
    (["calibrate"], "--ridge", lambda v: math.isfinite(v) and v >= 0),
    (["calibrate"], "--min-spread", lambda v: math.isfinite(v) and v >= 0),
    (["calibrate"], "--marker-size", lambda v: math.isfinite(v) and v > 0),
    (["calibrate", "--sim"], "--noise", lambda v: math.isfinite(v) and v >= 0),
    (["train"], "--minutes", lambda v: math.isfinite(v) and v > 0),
    (["train"], "--seed", lambda v: v >= 0),
    (["sim-ros"], "--real-time-factor", lambda v: math.isfinite(v) and v > 0),
]
values = st.one_of(st.integers().map(str), st.floats().map(repr), st.floats().map(str),
                   st.text(max_size=8), st.sampled_from(["", "-0", "1e400", "nan", "-inf", "0x10", " 3 ", "1_0"]))
PARSER = build_parser()


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.sampled_from(NUMERIC_OPTIONS), values)
def test_numeric_options_are_refused_naming_the_option_or_in_range(case, value):
    before, option, in_range = case
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            ns = PARSER.parse_args(before + [f"{option}={value}"])
        except SystemExit as exc:
            assert exc.code == 2
            lines = [l for l in err.getvalue().splitlines() if l.strip()]
            assert len(lines) == 1 and option in lines[0], err.getvalue()
            return
    parsed = getattr(ns, option.lstrip("-").replace("-", "_"))
    assert in_range(parsed), (option, value, parsed)


@FEW
@given(st.one_of(arrays, st.just(None)), st.one_of(st.none(), st.integers(-3, MAX_SCAN_BINS + 3)))
def test_cli_scan_end_to_end(arr, bins):
    """``scan --depth D.npy [--bins N] --json`` in process: exit 0 with a valid scan, or 2 and one line."""
    path = _TMP / "cli.npy"
    if arr is None:
        path.write_bytes(b"\x93NUMPY junk")
    else:
        np.save(path, arr)
    argv = ["scan", "--robot", "dmr6", "--depth", str(path), "--json"] + ([] if bins is None else ["--bins", str(bins)])
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
    lines = [l for l in err.getvalue().splitlines() if l.strip()]
    if rc == 2:
        assert len(lines) == 1 and "Traceback" not in err.getvalue()
        return
    assert rc == 0 and len(lines) <= 1      # at most the one "no valid depth pixel" warning
    scan = json.loads(out.getvalue())
    r = np.array(scan["ranges"])
    assert len(r) == (bins or 360) and np.all((r >= scan["range_min"]) & (r <= scan["range_max"]))
