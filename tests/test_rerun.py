"""Rerun recordings, read back without a viewer (``rerun.chunk.RrdReader``), and one real render.

The reference is the trace itself (values must come back bit for bit) and the print grid (times
must be exactly k * print_interval in integer nanoseconds).  The viewer test renders a recording
in the headless native viewer and checks that every view of the blueprint shows curves.
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

import blockflow
from blockflow import DiagramError, load_diagram
from blockflow.cli import main
from blockflow.rerun_export import (
    entity_path,
    export_run,
    grid_columns,
    runs_to_rerun,
    viewer_executable,
)
from blockflow.rerun_screenshot import no_vulkan_message, vulkan_driver_present
from blockflow.trace import Trace
from blockflow.views import QUANTITY_VIEWS

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
LAG_VIEWS = REPO / "tests" / "data" / "lag_views.yaml"
#: the diagram the viewer test renders (to be pointed at diagrams/fig11_signal_feedback.yaml)
VIEWER_DIAGRAM = REPO / "diagrams" / "fig11_signal_feedback.yaml"


# ---- reading recordings back -----------------------------------------------------------------
def read_series(path: Path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, str]]:
    """{entity: (time in ns, values)} of every scalar entity, and {entity: series name}."""
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    names: dict[str, str] = {}
    for ch in RrdReader(path).stream().to_chunks():
        rb = ch.to_record_batch()
        cols = rb.schema.names
        if "Scalars:scalars" in cols:
            t = rb.column("sim_time").to_numpy().astype("timedelta64[ns]").astype(np.int64)
            y = rb.column("Scalars:scalars").flatten().to_numpy()
            assert len(y) == len(t), "one scalar per row"
            parts[ch.entity_path].append((t, y))
        if "SeriesLines:names" in cols:
            names[ch.entity_path] = rb.column("SeriesLines:names").to_pylist()[0][0]
    out = {}
    for ent, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        y = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[ent] = (t[order], y[order])
    return out, names


def read_views(path: Path) -> list[tuple[str, list[str]]]:
    """The embedded blueprint's time-series views, in layout order: (title, queries)."""
    blueprints = RrdReader(path).blueprints()
    assert blueprints, "no blueprint embedded in the recording"
    titles, queries, order = {}, {}, []
    for ch in RrdReader(path).stream(store=blueprints[0]).to_chunks():
        rb = ch.to_record_batch()
        cols = rb.schema.names
        ent = ch.entity_path.lstrip("/")
        if "ViewBlueprint:display_name" in cols:
            assert rb.column("ViewBlueprint:class_identifier").to_pylist()[0] == ["TimeSeries"]
            titles[ent] = rb.column("ViewBlueprint:display_name").to_pylist()[0][0]
        if "ViewContents:query" in cols:
            queries[ent.rsplit("/", 1)[0]] = rb.column("ViewContents:query").to_pylist()[0]
        if "ContainerBlueprint:contents" in cols:
            order += rb.column("ContainerBlueprint:contents").to_pylist()[0]
    assert sorted(order) == sorted(titles), "every view sits in the layout"
    return [(titles[v], queries[v]) for v in order]


def ns_grid(trace: Trace, dt: float) -> np.ndarray:
    """Exact nanosecond times of the print grid k * dt (dt a whole number of ns)."""
    step = round(dt * 1e9)
    assert abs(step - dt * 1e9) < 1e-6
    return np.arange(len(trace.t), dtype=np.int64) * step


@pytest.fixture(scope="module")
def lag_trace() -> Trace:
    return blockflow.run(LAG_VIEWS)


# ---- one run ---------------------------------------------------------------------------------
def test_values_bit_for_bit_and_exact_ns_times(lag_trace, tmp_path):
    path = lag_trace.to_rerun(tmp_path / "lag.rrd")
    series, names = read_series(path)
    assert sorted(series) == sorted(entity_path(n) for n in lag_trace.names)
    grid = ns_grid(lag_trace, 1e-3)
    for n in lag_trace.names:
        t, y = series[entity_path(n)]
        assert np.array_equal(t, grid), n
        assert np.array_equal(y.view(np.int64), lag_trace[n].view(np.int64)), n
        assert lag_trace.units[n] == "1"  # pure numbers: shown as they are, unit 1
        assert names[entity_path(n)] == f"{n} [1]"
    # the trace itself follows the analytic lag response 2 (1 - exp(-t/tau))
    exact = 2.0 * (1.0 - np.exp(-lag_trace.t / 0.05))
    assert np.max(np.abs(lag_trace["lag.y"] - exact)) < 1e-6


def _synthetic_trace() -> Trace:
    """Analytic signals, one per quantity (plus two of 'other'), on a 0.1 ms grid."""
    t = np.arange(2001) * 1e-4
    units = {
        "piston.x": "m",
        "piston.v": "m/s",
        "cyl.p1": "Pa",
        "orif.q": "m**3/s",
        "spring.f": "N",
        "lag.y": "",
        "shaft.w": "rad/s",
        "body.a": "m/s**2",
        "spool.x": "m",
        "ode.s[0]": "m",
        "ode.s[1]": "m",
    }
    values = {n: np.sin(2 * np.pi * (k + 1) * 10 * t) * 10.0**k for k, n in enumerate(units)}
    return Trace(t, values, units, name="synthetic")


#: the display unit and factor (shown = factor * SI) of every synthetic signal: its peak is 10**k
#: (k its place), and a view's signals of one SI unit share the unit chosen for the largest
SYNTHETIC_SHOWN = {
    "piston.x": ("m", 1.0),  # with spool.x (1e8 m) and ode.s (1e10 m) in 'displacements'
    "piston.v": ("m/s", 1.0),
    "cyl.p1": ("bar", 1e-5),
    "orif.q": ("L/min", 6e4),
    "spring.f": ("kN", 1e-3),
    "lag.y": ("1", 1.0),
    "shaft.w": ("rpm", 60 / (2 * math.pi)),
    "body.a": ("m/s²", 1.0),
    "spool.x": ("m", 1.0),
    "ode.s[0]": ("m", 1.0),
    "ode.s[1]": ("m", 1.0),
}


def test_default_views_grouped_by_quantity_with_units(tmp_path):
    tr = _synthetic_trace()
    path = tr.to_rerun(tmp_path / "q.rrd")
    views = read_views(path)
    expected = [
        ("displacements", ["piston.x", "spool.x", "ode.s[0]", "ode.s[1]"]),
        ("velocities", ["piston.v"]),
        ("pressures", ["cyl.p1"]),
        ("flows", ["orif.q"]),
        ("forces", ["spring.f"]),
        ("signals", ["lag.y"]),
        ("other", ["shaft.w", "body.a"]),
    ]
    assert [title for title, _ in views] == [title for title, _ in expected]
    assert {t for t, _ in QUANTITY_VIEWS} | {"other"} == {t for t, _ in expected}
    for (title, queries), (_, variables) in zip(views, expected, strict=True):
        assert queries == [entity_path(n) for n in variables], title
    series, names = read_series(path)
    assert names[entity_path("orif.q")] == "orif.q [L/min]"  # not the SI m³/s
    assert names[entity_path("cyl.p1")] == "cyl.p1 [bar]"
    assert names[entity_path("body.a")] == "body.a [m/s²]"
    assert names[entity_path("ode.s[1]")] == "ode.s[1] [m]"
    assert entity_path("ode.s[1]") == "/ode/s\\[1\\]"
    for n in tr.names:
        t, y = series[entity_path(n)]
        shown, factor = SYNTHETIC_SHOWN[n]
        assert names[entity_path(n)] == f"{n} [{shown}]"
        assert np.array_equal(t, ns_grid(tr, 1e-4)), n
        if factor == 1.0:
            assert np.array_equal(y.view(np.int64), tr[n].view(np.int64)), n  # bit for bit
        else:
            assert np.array_equal(y, factor * tr[n]), n


def test_diagram_views_section_is_the_blueprint(lag_trace, tmp_path, capsys):
    d = load_diagram(LAG_VIEWS)
    out = export_run(lag_trace, d, rrd=tmp_path / "v.rrd")
    assert out == tmp_path / "v.rrd"
    assert read_views(out) == [
        ("lag outputs", ["/lag/y", "/lag2/y"]),
        ("sources", ["/src/y", "/src2/y"]),
    ]
    # variables in no view are still recorded
    series, _ = read_series(out)
    assert {"/lag/x", "/lag2/x"} <= set(series)
    assert "wrote" in capsys.readouterr().out


def test_api_views_and_vector_state_expansion(tmp_path):
    tr = _synthetic_trace()
    path = tr.to_rerun(
        tmp_path / "v.rrd",
        views=[{"title": "states", "variables": ["ode.s", "piston.x"]}],
    )
    assert read_views(path) == [("states", ["/ode/s\\[0\\]", "/ode/s\\[1\\]", "/piston/x"])]


def test_unknown_view_variable_names_view_and_suggests(tmp_diagram, tmp_path):
    text = LAG_VIEWS.read_text().replace("[lag.y, lag2.y]", "[lag.y, lag2.yy, lagg.y]")
    d = load_diagram(tmp_diagram(text))
    tr = blockflow.run(d)
    with pytest.raises(DiagramError) as exc:
        export_run(tr, d, rrd=tmp_path / "x.rrd")
    assert exc.value.codes == ["views.unknown-variable"] * 2
    msg = str(exc.value)
    assert "view 'lag outputs': unknown variable 'lag2.yy'" in msg
    assert "did you mean 'lag2.y'" in msg
    assert "unknown variable 'lagg.y'" in msg
    line = next(k for k, s in enumerate(text.splitlines(), 1) if "lag2.yy" in s)
    assert f"d.yaml:{line}:" in msg
    assert not (tmp_path / "x.rrd").exists()


@pytest.mark.parametrize(
    "views, code",
    [
        ({"title": "a", "variables": ["lag.y"]}, "views.not-list"),
        (["lag.y"], "views.not-mapping"),
        ([{"variables": ["lag.y"]}], "views.no-title"),
        ([{"title": "a"}], "views.no-variables"),
        ([{"title": "a", "variables": ["lag.y"], "colour": "red"}], "views.unknown-key"),
    ],
)
def test_malformed_views(lag_trace, tmp_path, views, code):
    with pytest.raises(DiagramError) as exc:
        lag_trace.to_rerun(tmp_path / "m.rrd", views=views)
    assert exc.value.codes == [code]


# ---- display units (issue 9) ------------------------------------------------------------------
def _stroke_trace(x_peak: float, name: str = "stroke") -> Trace:
    t = np.arange(101) * 1e-3
    s = np.sin(2 * np.pi * 5 * t)
    values = {"piston.x": x_peak * s, "cap.p": 9e6 + 1e5 * s, "pa.q": 1e-4 * s}
    units = {"piston.x": "m", "cap.p": "Pa", "pa.q": "m³/s"}
    return Trace(t, values, units, name=name)


def test_a_view_unit_scales_the_recorded_values(tmp_path):
    tr = _stroke_trace(5.0)  # 5 m: left to itself, the display unit would be m
    views = [
        {"title": "stroke", "unit": "mm", "variables": ["piston.x"]},
        {"title": "fine stroke", "unit": "um", "variables": ["piston.x"]},
        {"title": "chamber", "variables": ["cap.p"]},
    ]
    path = tr.to_rerun(tmp_path / "u.rrd", views=views)
    series, names = read_series(path)
    fine = entity_path("piston.x", unit="µm")
    assert fine == "/piston/x\\ \\[µm\\]"
    assert read_views(path) == [
        ("stroke", ["/piston/x"]),
        ("fine stroke", [fine]),
        ("chamber", ["/cap/p"]),
    ]
    assert names["/piston/x"] == "piston.x [mm]" and names[fine] == "piston.x [µm]"
    assert np.array_equal(series["/piston/x"][1], 1e3 * tr["piston.x"])
    assert series["/piston/x"][1].max() == pytest.approx(5000.0)
    assert np.array_equal(series[fine][1], 1e6 * tr["piston.x"])
    assert names["/cap/p"] == "cap.p [MPa]"  # chosen from the data: ~9 MPa
    assert np.array_equal(series["/cap/p"][1], 1e-6 * tr["cap.p"])
    assert names["/pa/q"] == "pa.q [L/min]"  # in no view: recorded, in its display unit
    assert np.array_equal(series["/pa/q"][1], 6e4 * tr["pa.q"])


def test_a_view_unit_of_another_dimension_is_a_located_error(tmp_diagram, tmp_path, capsys):
    text = LAG_VIEWS.read_text().replace(
        "  - title: sources\n", "  - title: sources\n    unit: MPa\n"
    )
    path = tmp_diagram(text)
    d = load_diagram(path)
    with pytest.raises(DiagramError) as exc:
        export_run(blockflow.run(d), d, rrd=tmp_path / "x.rrd")
    assert exc.value.codes == ["views.unit-dimension"]
    line = text.splitlines().index("    unit: MPa") + 1
    msg = str(exc.value)
    assert f"d.yaml:{line}:11: view 'sources': unit 'MPa' does not fit src.y, src2.y" in msg
    assert "(a pure number, unit 1); expected a dimensionless unit (1, %), got MPa" in msg
    assert not (tmp_path / "x.rrd").exists()
    # the command line says so before the run
    assert main(["run", str(path), "--rrd", str(tmp_path / "x.rrd")]) == 1
    err = capsys.readouterr().err
    assert f"d.yaml:{line}:11: view 'sources'" in err and "steps" not in capsys.readouterr().out
    assert not (tmp_path / "x.rrd").exists()


def test_a_sweep_shares_one_display_unit_chosen_from_every_run(tmp_path):
    runs = [("small", _stroke_trace(5e-4)), ("large", _stroke_trace(5e-3))]
    alone, _ = read_series(runs_to_rerun(runs[:1], tmp_path / "one.rrd"))
    path = runs_to_rerun(runs, tmp_path / "two.rrd")
    series, names = read_series(path)
    assert names[entity_path("piston.x", "small")] == "piston.x [mm] (small)"
    small = series[entity_path("piston.x", "small")][1]
    assert np.array_equal(small, 1e3 * runs[0][1]["piston.x"])  # mm for both, from 'large'
    # alone, the small run's 0.5 mm peak would be shown in µm
    assert np.array_equal(alone[entity_path("piston.x", "small")][1], 1e6 * runs[0][1]["piston.x"])


# ---- sweeps ----------------------------------------------------------------------------------
def test_sweep_overlay_one_series_per_run(tmp_path):
    taus = [20, 50, 120]
    runs = [(f"tau={ms} ms", blockflow.run(LAG_VIEWS, {"tau": f"{ms} ms"})) for ms in taus]
    path = runs_to_rerun(runs, tmp_path / "sweep.rrd")
    series, names = read_series(path)
    for var in runs[0][1].names:
        ents = sorted(e for e in series if e.startswith(entity_path(var) + "/"))
        assert len(ents) == len(runs), var
        for label, tr in runs:
            ent = entity_path(var, label)
            t, y = series[ent]
            assert np.array_equal(t, ns_grid(tr, 1e-3))
            assert np.array_equal(y, tr[var])
            assert names[ent] == f"{var} [1] ({label})"
    # the runs differ where they should: tau sets the lag's response at t = 20 ms
    for (label, _), ms in zip(runs, taus, strict=True):
        t, y = series[entity_path("lag.y", label)]
        assert y[20] == pytest.approx(2 * (1 - math.exp(-20 / ms)), abs=1e-6)
    # the same views as a single run, each query covering every run
    views = read_views(path)
    assert [title for title, _ in views] == ["lag outputs", "sources"]
    assert views[0][1] == ["/lag/y/**", "/lag2/y/**"]


def test_sweep_needs_distinct_labels(lag_trace, tmp_path):
    with pytest.raises(ValueError, match="own label"):
        runs_to_rerun([("a", lag_trace), ("a", lag_trace)], tmp_path / "s.rrd")


# ---- command line, no display ----------------------------------------------------------------
@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    def refuse(*a, **k):
        raise AssertionError("rr.spawn called without a display")

    monkeypatch.setattr(rr, "spawn", refuse)


def test_cli_run_rrd(tmp_path, capsys):
    out = tmp_path / "cli.rrd"
    assert main(["run", str(LAG_VIEWS), "--rrd", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert [t for t, _ in read_views(out)] == ["lag outputs", "sources"]


def test_spawn_without_display_saves_default_file(no_display, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(LAG_VIEWS), "--spawn"]) == 0
    text = capsys.readouterr().out
    assert "no display" in text and "lag_views.rrd" in text
    assert "--serve-web" in text
    series, _ = read_series(tmp_path / "lag_views.rrd")
    assert "/lag/y" in series


def test_spawn_without_display_uses_rrd_path(no_display, tmp_path, capsys):
    out = tmp_path / "given.rrd"
    assert main(["run", str(LAG_VIEWS), "--spawn", "--rrd", str(out)]) == 0
    assert f"saving the recording to {out}" in capsys.readouterr().out
    assert out.is_file()


def test_view_without_display_says_how(no_display, lag_trace, tmp_path, capsys):
    path = lag_trace.to_rerun(tmp_path / "v.rrd")
    assert main(["view", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"rerun {path}" in err and "--serve-web" in err
    assert main(["view", str(tmp_path / "missing.rrd")]) == 1
    assert "no such recording" in capsys.readouterr().err


def test_blockflow_import_does_not_import_rerun():
    code = (
        "import sys, blockflow, blockflow.cli, blockflow.rerun_export; "
        "sys.exit(int(any(m == 'rerun' or m.startswith('rerun.') for m in sys.modules)))"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ---- the real viewer -------------------------------------------------------------------------
#: without a Vulkan driver the viewer falls back to OpenGL and panics at its first frame
needs_vulkan = pytest.mark.skipif(not vulkan_driver_present(), reason=no_vulkan_message())


def _curve_coverage(cell: np.ndarray) -> float:
    """Share of the cell's pixel columns crossed by a curve (a strongly coloured pixel).

    A plotted trace spans the whole time axis; the background, grid, text and frames are grey,
    and the coloured legend dots cover only a few columns."""
    chroma = cell.max(axis=2).astype(int) - cell.min(axis=2).astype(int)
    return float(np.mean((chroma > 60).any(axis=0)))


def _cells(img: np.ndarray, n_views: int) -> list[np.ndarray]:
    """Each view's area: the viewport (below the top bar, above the collapsed time panel) split
    into the blueprint's grid, without the y-axis labels."""
    h, w = img.shape[:2]
    top, bottom = int(0.05 * h), int(0.96 * h)
    cols = grid_columns(n_views)
    rows = math.ceil(n_views / cols)
    out = []
    for k in range(n_views):
        r, c = divmod(k, cols)
        y0, y1 = top + (bottom - top) * r // rows, top + (bottom - top) * (r + 1) // rows
        x0, x1 = w * c // cols + w // (12 * cols), w * (c + 1) // cols - 8
        # the viewer's start-up notifications cover the top-right corner of the window
        if x1 > 0.7 * w and y0 < 0.4 * h:
            x1 = int(0.7 * w)
        out.append(img[y0:y1, x0:x1])
    return out


def _screenshots(rrd: Path, shot: Path):
    """Screenshots of the recording in the headless native viewer, until the caller is happy.

    First ``rerun X.rrd --headless --screenshot-to``, which shoots after a fixed number of
    frames (before a large recording has loaded); then, through the viewer's experimental
    control API, repeated shots of one viewer while it loads (up to 30 s)."""
    cmd = [sys.executable, "-m", "rerun", str(rrd), "--headless", "--new"]
    cmd += ["--screenshot-to", str(shot), "--window-size", "1280x720"]
    for _ in range(2):
        shot.unlink(missing_ok=True)
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            pytest.skip("the headless Rerun viewer did not finish within 120 s")
        if not shot.is_file():
            full = res.stderr + res.stdout
            log = full[-600:]
            graphics = ("adapter", "vulkan", "wgpu", "graphics", "display", "render context")
            if "Headless viewer running" not in full and any(g in full.lower() for g in graphics):
                pytest.skip(
                    "the headless Rerun viewer cannot render here (no Vulkan adapter?): "
                    "install Debian's mesa-vulkan-drivers (.ci/install-viewer.sh); "
                    f"viewer said: {log}"
                )
            pytest.fail(f"the viewer wrote no screenshot: {log}")
        yield shot
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    client = rr.Viewer.spawn(
        headless=True, port=port, hide_welcome_screen=True, executable_path=viewer_executable()
    )
    try:
        client.open(str(rrd.resolve()))
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            time.sleep(1.5)
            shot.unlink(missing_ok=True)
            client.save_screenshot(str(shot.resolve()))
            yield shot
    finally:
        client.quit()


@pytest.mark.viewer
@needs_vulkan
def test_headless_viewer_renders_every_view(tmp_path):
    from PIL import Image

    d = load_diagram(VIEWER_DIAGRAM)
    rrd = export_run(blockflow.run(d), d, rrd=tmp_path / "viewer.rrd")
    n_views = len(read_views(rrd))
    coverage: list[float] = []
    for shot in _screenshots(rrd, tmp_path / "shot.png"):
        img = np.asarray(Image.open(shot).convert("RGB"))
        coverage = [_curve_coverage(c) for c in _cells(img, n_views)]
        if min(coverage) > 0.5:
            break
    assert coverage and min(coverage) > 0.5, f"blank view(s): curve coverage {coverage}"
    # negative control: the space below the last view of an odd grid holds no curve
    if n_views % grid_columns(n_views):
        h, w = img.shape[:2]
        empty = img[int(0.8 * h) : int(0.93 * h), int(0.55 * w) : int(0.95 * w)]
        assert _curve_coverage(empty) < 0.02


@pytest.mark.viewer
@needs_vulkan
def test_spawn_with_display_streams_to_the_viewer(lag_trace, tmp_path, monkeypatch, capsys):
    """``--spawn`` with a display: the recording reaches a running viewer (here a headless one
    on a free port) with its views, and the --rrd file is written as well."""
    from blockflow import rerun_export

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(rerun_export, "VIEWER_PORT", port)
    monkeypatch.setenv("DISPLAY", ":0")
    try:
        client = rr.Viewer.spawn(
            headless=True, port=port, hide_welcome_screen=True, executable_path=viewer_executable()
        )
    except Exception as exc:  # no graphics adapter: the viewer cannot start
        pytest.skip(f"the headless Rerun viewer cannot start here: {exc}")
    try:
        d = load_diagram(LAG_VIEWS)
        out = export_run(lag_trace, d, rrd=tmp_path / "live.rrd", spawn=True)
        assert "sent the recording to the Rerun viewer" in capsys.readouterr().out
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            state = client.get_state()
            if any("lag_views" in r.store_id for r in state.recordings) and state.views:
                break
            time.sleep(0.5)
        assert any("lag_views" in r.store_id for r in state.recordings)
        assert sorted(v.name for v in state.views) == ["lag outputs", "sources"]
    finally:
        client.quit()
    assert [t for t, _ in read_views(out)] == ["lag outputs", "sources"]


@pytest.mark.viewer
@needs_vulkan
def test_view_screenshot_command_renders_the_views(tmp_path):
    """``blockflow view FILE --screenshot PNG`` (what the README's picture comes from)."""
    from PIL import Image

    from blockflow.cli import main

    d = load_diagram(VIEWER_DIAGRAM)
    rrd = export_run(blockflow.run(d), d, rrd=tmp_path / "fig11.rrd")
    png = tmp_path / "fig11.png"
    assert main(["view", str(rrd), "--screenshot", str(png)]) == 0
    img = np.asarray(Image.open(png).convert("RGB"))
    coverage = [_curve_coverage(c) for c in _cells(img, len(read_views(rrd)))]
    assert min(coverage) > 0.5, coverage
