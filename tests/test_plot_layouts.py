"""``msdata plot`` over every format and layout of ``docs/importers.md`` (issue 22, item 7): it exits 0,
draws the panels each layout's streams give (every stream of a multi-stream file, labelled by stream),
and says which panels are missing and why; ``--panels`` chooses them; the still periods of a stream with
a speed are never taken while the car brakes.

The recordings are generated from the exact kinematics of a slalom drive (``car_drive.make_drive``: a
start, three slaloms, a stop), written with msdata's writers or in the phone and CAN layouts of
``tests/test_init_layouts.py``. The figure is caught as ``write_recording_figure`` draws it, and its
axes (one per panel) and y labels are read back.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from car_drive import G, make_drive
from logger_layouts import write_android as _android
from logger_layouts import write_can as _can
from logger_layouts import write_sensorlog as _sensorlog
from typer.testing import CliRunner

import msdata
from msdata.cli import _register, app
from msdata.io import write_mcap, write_rosbag1, write_xsens
from msdata.report import _recording
from msdata.runner import sample_session_path

pypdf = pytest.importorskip("pypdf")
_register()
SAMPLE = sample_session_path()
CAN_MAP = """[[stream]]
name = "can"
acc = { columns = ["Acceleration Gs", "-Lateral Gs", ""], unit = "g" }
extras = { speed = { column = "Speed (MPH)", unit = "mph" } }

[stream.time]  # the docs' map (docs/importers.md, CAN exports)
column = "Time"
unit = "datetime"
format = "%Y-%m-%d %H:%M:%S"
timezone = "America/New_York"
fine = "Seconds"
"""
ANDROID_SIDECAR = """[[stream]]
name = "acc"
time = { column = "time", unit = "ns" }
acc = { columns = ["z", "y", "x"], order = "zyx" }
vector_frame = "earth"
reference_frame = "ENU"
"""
CSV_MAP = """[[stream]]
name = "imu"
time = { column = "t", unit = "s" }
acc = ["ax", "ay", "az"]
gyr = ["gx", "gy", "gz"]
extras = { speed = "speed" }
"""
Y_LABEL = {
    "a_y": "lateral acc",
    "yaw rate": "yaw rate",
    "speed": "speed",
    "vehicle roll": "vehicle roll",
    "head roll": "head roll",
}


@pytest.fixture
def figures(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Every figure ``msdata plot`` draws, caught on its way to the file."""
    caught: list[Any] = []
    draw = _recording.plot_recording

    def catch(*args: Any, **kw: Any) -> Any:
        caught.append(draw(*args, **kw))
        return caught[-1]

    monkeypatch.setattr(_recording, "plot_recording", catch)
    return caught


def _plot(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, ["plot", *args])
    return res.exit_code, res.output


def _panels_of(fig: Any) -> list[str]:
    """The panels of a figure, from its y labels, in page order."""
    labels = [ax.get_ylabel() for ax in fig.axes]
    return [next(p for p, lab in Y_LABEL.items() if text.startswith(lab)) for text in labels]


def _caption(fig: Any) -> str:
    return " ".join(t.get_text().replace("\n", " ") for t in fig.texts)


def _check_file(path: Path) -> None:
    data = path.read_bytes()
    if path.suffix == ".pdf":
        assert len(pypdf.PdfReader(path).pages) == 1
    else:
        assert data[:8] == b"\x89PNG\r\n\x1a\n"


def _vehicle_stream(D: Any, name: str = "imu", **kw: Any) -> msdata.Stream:
    rng = np.random.default_rng(11)
    return msdata.build_stream(
        name=name,
        t_s=D.t,
        epoch_ns=1_600_000_000_000_000_000,
        acc=D.f + rng.normal(0.0, 0.02, D.f.shape),
        gyr=D.omega + rng.normal(0.0, 0.001, D.omega.shape),
        quat=D.R.as_quat(),
        reference_frame="ENU",
        **kw,
    )


def _xsens(root: Path, D: Any) -> tuple[Path, list[str]]:
    return write_xsens(root / "mtig.txt", _vehicle_stream(D)), []


def _csv_with_map(root: Path, D: Any) -> tuple[Path, list[str]]:
    s = _vehicle_stream(D)
    cols = {"t": D.t, "speed": D.v}
    cols.update({f"a{k}": s.acc[:, i] for i, k in enumerate("xyz")})
    cols.update({f"g{k}": s.gyr[:, i] for i, k in enumerate("xyz")})
    pd.DataFrame(cols).to_csv(root / "imu.csv", index=False)
    (root / "imu.map.toml").write_text(CSV_MAP, encoding="utf-8")
    return root / "imu.csv", ["--columns", str(root / "imu.map.toml")]


def _bag(writer: Any, name: str) -> Any:
    def write(root: Path, D: Any) -> tuple[Path, list[str]]:
        head = _vehicle_stream(D, name="head")  # a second IMU: its panels are the vehicle's
        return writer(root / name, {"/car/imu": _vehicle_stream(D), "/head/imu": head}), []

    return write


def _sensorlog_csv(root: Path, D: Any) -> tuple[Path, list[str]]:
    _sensorlog(root / "sensorlog.csv", D)
    return root / "sensorlog.csv", []


def _can_csv(root: Path, D: Any) -> tuple[Path, list[str]]:
    _can(root / "can.csv", D)
    (root / "can.columns.toml").write_text(CAN_MAP, encoding="utf-8")
    return root / "can.csv", ["--columns", str(root / "can.columns.toml")]


def _android_earth(root: Path, D: Any) -> tuple[Path, list[str]]:
    _android(root, D)
    (root / "TotalAcceleration.csv.columns.toml").write_text(ANDROID_SIDECAR, encoding="utf-8")
    return root / "TotalAcceleration.csv", []


NO_SPEED = "no stream gives a speed"
NO_HEAD = "no head sensor"
NO_GYR = "no stream gives a rotation rate"
LAYOUTS = {
    # layout: (writer, panels drawn, {missing panel: words of its reason}, text in the labels)
    "xsens": (_xsens, ["a_y", "yaw rate", "vehicle roll"], {"speed": NO_SPEED, "head roll": NO_HEAD}, []),
    "columns_map": (_csv_with_map, ["a_y", "yaw rate", "speed", "vehicle roll"], {"head roll": NO_HEAD}, []),
    "sensorlog": (
        _sensorlog_csv,
        ["a_y", "yaw rate", "vehicle roll"],
        {"speed": NO_SPEED, "head roll": NO_HEAD},
        ["stream accelerometer", "stream gyro", "stream motion"],
    ),
    "can": (
        _can_csv,
        ["a_y", "speed"],
        {"yaw rate": NO_GYR, "vehicle roll": "no stream gives an orientation", "head roll": NO_HEAD},
        [],
    ),
    "android_earth_sidecar": (
        _android_earth,
        [],
        {"a_y": "earth_axes_not_rotated", "yaw rate": NO_GYR, "speed": NO_SPEED, "head roll": NO_HEAD},
        [],
    ),
    "mcap": (_bag(write_mcap, "drive.mcap"), ["a_y", "yaw rate", "vehicle roll"], {"speed": NO_SPEED}, []),
    "rosbag1": (
        _bag(write_rosbag1, "drive.bag"),
        ["a_y", "yaw rate", "vehicle roll"],
        {"speed": NO_SPEED},
        [],
    ),
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_plot_every_layout(tmp_path: Path, figures: list[Any], layout: str) -> None:
    writer, drawn, missing, labels = LAYOUTS[layout]
    D = make_drive(100.0, roll_gain=0.01)
    path, extra = writer(tmp_path, D)
    out = tmp_path / ("fig.pdf" if layout in ("xsens", "can", "mcap") else "fig.png")
    code, text = _plot(str(path), *extra, "--out", str(out))
    assert code == 0, text
    _check_file(out)
    (fig,) = figures
    assert _panels_of(fig) == drawn
    for panel, why in missing.items():
        assert (
            f"not drawn: {panel}: " in text and why in text.split(f"not drawn: {panel}: ")[1].split("\n")[0]
        )
        assert f"{panel} (" in _caption(fig) and why in _caption(fig)
    for lab in labels:
        assert any(lab in ax.get_ylabel() for ax in fig.axes), lab
    if layout in ("mcap", "rosbag1"):
        assert "stream '/head/imu' not drawn" in text and "--topic /head/imu" in text
        code, text = _plot(str(path), "--topic", "/head/imu", "--out", str(out))
        assert code == 0 and "/head/imu" not in text.split("\n")[0], text


def test_plot_android_folder_as_its_manifest(tmp_path: Path, figures: list[Any]) -> None:
    """Android per-sensor files in earth axes with the manifest ``msdata init`` proposes: the heading
    is estimated from acc + gyr, so a_y and the yaw rate are drawn."""
    _android(tmp_path, make_drive(100.0, roll_gain=0.0))
    assert CliRunner().invoke(app, ["init", str(tmp_path), "--no-detect-runs"]).exit_code == 0
    code, text = _plot(str(tmp_path), "--out", str(tmp_path / "a.png"))
    assert code == 0, text
    assert {"a_y", "yaw rate"} <= set(_panels_of(figures[0]))
    assert "not drawn: speed: " in text


@pytest.mark.parametrize("drive", ["P01-mild", "P02-hard-run1", "P05-hard-runs1-2"])
def test_plot_sample_drives(tmp_path: Path, figures: list[Any], drive: str) -> None:
    """Drives of the bundled sample (a whole drive, a drive split over files, two runs of three): every
    panel but the speed (the Xsens export has none) with both occupants' head rolls."""
    code, text = _plot(str(SAMPLE), "--drive", drive, "--out", str(tmp_path / "s.png"))
    assert code == 0, text
    assert _panels_of(figures[0]) == ["a_y", "yaw rate", "vehicle roll", "head roll"]
    assert len(figures[0].axes[-1].get_lines()) == 2  # driver and passenger
    assert "not drawn: speed: " + NO_SPEED in text


def test_plot_panels_chosen_and_unknown(tmp_path: Path, figures: list[Any]) -> None:
    path, _ = _xsens(tmp_path, make_drive(100.0))
    code, text = _plot(str(path), "--panels", "Vehicle_Roll,a_y", "--out", str(tmp_path / "p.png"))
    assert code == 0, text
    assert _panels_of(figures[0]) == ["a_y", "vehicle roll"]  # in page order
    assert "not drawn: head roll" not in text  # not asked for
    code, text = _plot(str(path), "--panels", "a_y,pitch", "--out", str(tmp_path / "p.png"))
    assert code == 2 and "'pitch'" in text
    for name in ("a_y", "yaw rate", "speed", "vehicle roll", "head roll"):
        assert name in text


def _braking_csv(root: Path) -> Path:
    """A car standing 5 s, driving off to 5 m/s, then braking smoothly (0.5 m/s²) to a stop: a level
    IMU in vehicle axes, no orientation, the speed in its own column."""
    fs = 100.0
    t = np.arange(0.0, 40.0, 1 / fs)
    a_x = np.where((t >= 5) & (t < 10), 1.0, 0.0) - np.where((t >= 15) & (t < 25), 0.5, 0.0)
    v = np.clip(np.concatenate([[0.0], np.cumsum(0.5 * (a_x[1:] + a_x[:-1])) / fs]), 0.0, None)
    rng = np.random.default_rng(5)
    acc = np.column_stack([a_x, np.zeros_like(t), np.full_like(t, G)]) + rng.normal(0, 0.01, (t.size, 3))
    gyr = rng.normal(0.0, 0.001, (t.size, 3))
    cols = {"t": t, "speed": v}
    cols.update({f"a{k}": acc[:, i] for i, k in enumerate("xyz")})
    cols.update({f"g{k}": gyr[:, i] for i, k in enumerate("xyz")})
    pd.DataFrame(cols).to_csv(root / "brake.csv", index=False)
    return root / "brake.csv"


@pytest.mark.parametrize("with_speed", [True, False])
def test_plot_never_takes_a_still_while_braking(tmp_path: Path, with_speed: bool) -> None:
    """With a speed, no still period is taken while the car moves (braking from 5 m/s, 15-25 s);
    without it, the IMU alone cannot tell smooth braking (|f| 0.01 m/s² above g) from standing: the
    reason the speed is used."""
    path = _braking_csv(tmp_path)
    cmap = CSV_MAP if with_speed else CSV_MAP.replace('extras = { speed = "speed" }\n', "")
    (tmp_path / "m.toml").write_text(cmap, encoding="utf-8")
    code, text = _plot(str(path), "--columns", str(tmp_path / "m.toml"), "--out", str(tmp_path / "b.png"))
    assert code == 0, text
    stills = [(float(a), float(b)) for a, b in re.findall(r"still: ([\d.]+) - ([\d.]+) s", text)]
    assert stills and stills[0][0] == 0.0
    overlap = [s for s in stills if s[0] < 25.0 and s[1] > 15.0]
    assert bool(overlap) is not with_speed, stills


@pytest.mark.parametrize(
    ("broken", "problem"),
    [
        (CSV_MAP.replace("[[stream]]", "[[stream]"), "invalid TOML in the column map"),
        (CSV_MAP.replace('"gz"', '"g_z"'), "columns missing for stream 'imu' (field 'g_z')"),
    ],
    ids=["toml_syntax", "column_not_in_file"],
)
def test_plot_a_broken_column_map_is_a_usage_error_naming_the_map(
    tmp_path: Path, broken: str, problem: str
) -> None:
    """``--columns`` with a map that is not TOML, or names a column the file lacks: exit 2 with one
    message naming the map file and the problem, no traceback, no figure."""
    path = _braking_csv(tmp_path)
    cmap = tmp_path / "BROKEN.toml"
    cmap.write_text(broken, encoding="utf-8")
    res = CliRunner().invoke(
        app, ["plot", "--columns", str(cmap), str(path), "--out", str(tmp_path / "b.png")]
    )
    assert res.exit_code == 2, res.output
    assert str(cmap) in res.output and problem in res.output, res.output
    assert "Traceback" not in res.output and not (tmp_path / "b.png").exists()


def test_grid_of_no_panel_is_empty() -> None:
    """The ZeroDivisionError of issue 22: a grid of no row (or no column) is no axes, not an error."""
    from msdata.report._layout import figure_page, grid_axes

    fig = figure_page("t")
    assert grid_axes(fig, 1.0, 2.0, 0, 1) == [] and grid_axes(fig, 1.0, 2.0, 2, 0) == []
    assert fig.axes == []
