"""``msdata init`` on the layouts real loggers write (issue 22, item 1).

Three folders are generated from the exact kinematics of a slalom drive (``car_drive.make_drive``: 3
slaloms, a stop at each end) with a little sensor noise, in the layouts of ``docs/importers.md``,
"Phone loggers and CAN exports": an iOS SensorLog CSV (phone in a holder, three streams in one file), the
same phone beside a CAN export (irregular 11–12 Hz, local date-times with microseconds and no zone,
lateral acceleration positive to the right, speed in mph), and an Android app's per-sensor files in earth
axes (total acceleration, gyroscope, magnetometer, linear acceleration; UNIX ns, axes written z, y, x).
``msdata init`` proposes the manifest; the test fills in only the participants, as a user would, and
``msdata run --no-reports`` analyses it with exit 0.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from car_drive import make_drive
from logger_layouts import write_android, write_android_head, write_can, write_sensorlog
from typer.testing import CliRunner

from msdata.cli import _register, app
from msdata.schema import msi_column

_register()
FS = 100.0


def _layout(root: Path, layout: str) -> Path:
    D = make_drive(FS, roll_gain=0.0 if layout == "android" else 0.01)
    folder = root / "trip"
    folder.mkdir(parents=True)
    if layout in ("phone", "phone_can"):
        write_sensorlog(folder / "sensorlog.csv", D)
    if layout == "phone_can":
        write_can(folder / "can.csv", D)
    if layout == "android":
        write_android(folder, D)
    return root


def _fill_in_participants(manifest: Path) -> None:
    """What a user does: the FILL IN participants replaced by ids, one [[participants]] table each."""
    text = manifest.read_text(encoding="utf-8")
    ids = iter(f"P{k:02d}" for k in range(1, 99))
    used: list[str] = []

    def person(m: re.Match[str]) -> str:
        used.append(next(ids))
        return f'{m.group(1)} = "{used[-1]}"'

    text = re.sub(r'^(driver|passenger) = "\?"', person, text, flags=re.M)
    people = "".join(f'\n[[participants]]\nid = "{p}"\n' for p in used)
    manifest.write_text(text + people, encoding="utf-8")


def _init(root: Path) -> tuple[str, Any]:
    res = CliRunner().invoke(app, ["init", str(root)])
    assert res.exit_code == 0, res.output
    return (root / "session.toml").read_text(encoding="utf-8"), res


def _sources(data: dict[str, Any]) -> list[dict[str, Any]]:
    (drive,) = data["drives"]
    role = drive["vehicle_imu"]
    return role if isinstance(role, list) else [role]


def _check_proposal(layout: str, text: str) -> None:
    """What the proposal holds for each layout, every guess marked."""
    data = tomllib.loads(text)
    sources = _sources(data)
    sensors = {s["id"]: s for s in data["sensors"]}
    (drive,) = data["drives"]
    assert drive["head_orientation"] == {"driver": "vehicle"} and drive["driver"] == "?"
    # counted by the pipeline's run detection: the three slaloms (the phone's mounting yaw no longer
    # turned by the steady stretches taken for stills: tests/test_phone_mounting.py)
    assert drive["runs"] == [1, 2, 3] and "3 runs detected" in text
    if layout in ("phone", "phone_can"):
        assert [e.get("stream") for e in sources[:3]] == ["accelerometer", "gyro", "motion"]
        assert sensors["sensorlog"]["format"] == "columns" and "options" not in sensors["sensorlog"]
    if layout == "phone_can":
        can = sources[3]
        assert can["quantities"] == ["speed"] and can["clock"]["signal"] == "a_y"
        opts = sensors["can"]["options"]
        assert opts["acc"] == ["Acceleration Gs", "-Lateral Gs", ""] and opts["acc_unit"] == "g"
        assert opts["time_unit"] == "datetime" and opts["time_fine"] == "Seconds"
        assert re.search(r'^# timezone = "[^"]+" +# FILL IN: the date-times carry no zone', text, re.M)
    if layout == "android":
        assert [Path(e["file"]).name for e in sources] == ["TotalAcceleration.csv", "Gyroscope.csv"]
        for e in sources:
            s = sensors[e["sensor"]]
            assert s["vector_frame"] == "earth" and s["reference_frame"] == "ENU"
            assert s["options"]["time_unit"] == "ns"
        # each earth-axis file's sensor (the role's mounting is its first source's, whichever it is)
        assert sensors["totalacceleration"]["mounting"] == sensors["gyroscope"]["mounting"] == "identity"
        assert re.search(r"not used: trip/Accelerometer\.csv \(.*without gravity", text)
        assert "Magnetometer.csv: magnetometer not used" in text
    # every proposed value that is a guess carries its mark on its line
    for line in text.splitlines():
        if re.match(r"^(acc|gyr|time|time_unit|time_fine|vector_frame|mounting|kind) = ", line):
            assert "# CONFIRM" in line, line


@pytest.mark.parametrize("layout", ["phone", "phone_can", "android"])
def test_init_then_run(tmp_path: Path, layout: str) -> None:
    """Acceptance (issue 22, item 1): init proposes a manifest that, with only the participants filled
    in, msdata run analyses with exit 0; a second init skips the output folder."""
    root = _layout(tmp_path, layout)
    text, _ = _init(root)
    _check_proposal(layout, text)
    _fill_in_participants(root / "session.toml")
    out = root / "msdata-out"  # inside the recordings folder, where a second init must skip it
    res = CliRunner().invoke(app, ["run", str(root), "--no-reports", "-q", "--out", str(out)])
    assert res.exit_code == 0, res.output + text
    # every clock is found, the CAN's too while the phone's mounting is still to be estimated
    # (issue 22 item 5: the CAN's a_y is correlated along the phone's provisional left axis)
    (findings,) = out.rglob("findings.csv")
    assert "clock_poor" not in findings.read_text(encoding="utf-8")
    assert any(p.name == ".msdata-output" for p in out.rglob("*"))
    again = CliRunner().invoke(app, ["init", str(root), "--force", "--no-detect-runs"])
    assert again.exit_code == 0 and "msdata-out" not in again.output
    assert "msdata-out" not in (root / "session.toml").read_text(encoding="utf-8")


def test_a_head_phones_per_sensor_files_are_one_head_sensor(tmp_path: Path) -> None:
    """Per-sensor head files (issue 22, item 1): a SensorLog phone in the car and an Android phone on the
    driver's head writing Accelerometer.csv and Gyroscope.csv in ``trip/driver_head/``. init proposes one
    drive (the head folder is not a drive of its own) whose ``head_orientation.driver`` lists both files,
    the accelerometer first; the run estimates the head's orientation from acc + gyro and gives head
    roll and the MSI."""
    D = make_drive(FS, roll_gain=0.01)
    write_sensorlog(tmp_path / "trip" / "sensorlog.csv", D)
    write_android_head(tmp_path / "trip" / "driver_head", D)
    text, _ = _init(tmp_path)
    data = tomllib.loads(text)
    (drive,) = data["drives"]
    files = [e["file"] for e in drive["head_orientation"]["driver"]]
    assert files == ["trip/driver_head/Accelerometer.csv", "trip/driver_head/Gyroscope.csv"], text
    kinds = {s["id"]: s["kind"] for s in data["sensors"]}
    assert kinds == {
        "sensorlog": "vehicle_imu",
        "driver_head_accelerometer": "head_orientation",
        "driver_head_gyroscope": "head_orientation",
    }
    assert "passenger" not in drive  # one occupant: the driver
    _fill_in_participants(tmp_path / "session.toml")
    out = tmp_path / "msdata-out"
    res = CliRunner().invoke(app, ["run", str(tmp_path), "--no-reports", "-q", "--out", str(out)])
    assert res.exit_code == 0, res.output + text
    found = (out / "findings.csv").read_text(encoding="utf-8")
    assert "the head_orientation stream has no orientation: it is estimated" in found
    metrics = pd.read_csv(out / "metrics.csv")
    assert (metrics["omega_source"] == "gyro").all() and (metrics["head_coverage"] == 1.0).all()
    # the head phone is rigid with the car: its roll (AHRS orientation, estimated mounting) is the car's
    # roll (0.01 rad per m/s² of a_y), within 3 % in RMS, in phase with a_y
    np.testing.assert_allclose(metrics["rms_head_roll_deg"], metrics["rms_vehicle_roll_deg"], rtol=0.03)
    assert (metrics["corr_lat_acc_head_roll"] > 0.99).all()
    assert metrics[msi_column("run_peak", "wada2018")].notna().all() and len(metrics) == 3


def _gyroscope_later(folder: Path, shift_s: float) -> None:
    """The head phone's Gyroscope.csv sampled ``shift_s`` later than its accelerometer (Android samples
    each sensor on its own): each sample's time moved, its values those at the new time (linear
    interpolation of the written ones: the motion is smooth at 100 Hz)."""
    path = folder / "Gyroscope.csv"
    g = pd.read_csv(path)
    t = (g["time"] - g["time"].iloc[0]).to_numpy() * 1e-9
    for axis in "xyz":
        g[axis] = np.interp(t + shift_s, t, g[axis].to_numpy())
    g["time"] += round(shift_s * 1e9)
    g["seconds_elapsed"] = np.round(g["seconds_elapsed"] + shift_s, 6)
    g.to_csv(path, index=False, float_format="%.6f")


def _swap_head_files(manifest: Path) -> None:
    """The head's two files listed the other way round (the Gyroscope first: the timeline)."""
    text = manifest.read_text(encoding="utf-8")
    acc = '    {sensor = "driver_head_accelerometer", file = "trip/driver_head/Accelerometer.csv"},\n'
    gyr = '    {sensor = "driver_head_gyroscope", file = "trip/driver_head/Gyroscope.csv"},\n'
    assert acc + gyr in text, text
    manifest.write_text(text.replace(acc + gyr, gyr + acc), encoding="utf-8")


def _head_file_orders(tmp_path: Path, shift_s: float) -> list[dict[str, pd.DataFrame]]:
    """The metrics, drives and exposures of a SensorLog car phone and an Android head phone whose
    Gyroscope samples ``shift_s`` after its Accelerometer: with the head files listed Accelerometer
    first (as init proposes them), then Gyroscope first (the files also created in the other order)."""
    D = make_drive(FS, roll_gain=0.01)
    outs = []
    for order in ("acc-first", "gyr-first"):
        root = tmp_path / order
        write_sensorlog(root / "trip" / "sensorlog.csv", D)
        head = root / "trip" / "driver_head"
        write_android_head(head, D)
        if order == "gyr-first":  # the accelerometer's file made after the gyroscope's
            (head / "Accelerometer.csv").rename(root / "acc.tmp")
            (root / "acc.tmp").rename(head / "Accelerometer.csv")
        if shift_s:
            _gyroscope_later(head, shift_s)
        text, _ = _init(root)
        files = [e["file"] for e in tomllib.loads(text)["drives"][0]["head_orientation"]["driver"]]
        assert files == ["trip/driver_head/Accelerometer.csv", "trip/driver_head/Gyroscope.csv"]
        _fill_in_participants(root / "session.toml")
        if order == "gyr-first":
            _swap_head_files(root / "session.toml")
        out = root / "msdata-out"
        res = CliRunner().invoke(app, ["run", str(root), "--no-reports", "-q", "--out", str(out)])
        assert res.exit_code == 0, res.output
        outs.append({f: pd.read_csv(out / f"{f}.csv") for f in ("metrics", "drives", "exposures")})
    return outs


@pytest.mark.parametrize("shift_s", [0.0, 0.01, 0.004], ids=["same-times", "one-sample", "4-ms"])
def test_the_order_of_a_head_phones_files_changes_no_result(tmp_path: Path, shift_s: float) -> None:
    """A head phone's per-sensor files listed Gyroscope first instead of Accelerometer first (the first
    is the role's timeline, the other is interpolated onto it; init proposes the accelerometer first
    whatever the order on disk):

    - the files share their sample times: every metric, drive and exposure value identical to the bit;
    - the gyroscope samples one sample (10 ms) later: the timeline moves, nothing is interpolated
      between samples: every value within 0.1 % (relative);
    - 4 ms later: each order interpolates the other file's noise between its samples (smoothing it),
      so the AHRS head roll differs by up to 0.5 % between the orders; both give the head roll of a
      phone rigid with the car, the car's roll, within 1 % RMS, and the MSI agree within 0.5 %.
    """
    outs = _head_file_orders(tmp_path, shift_s)
    for name, a in outs[0].items():
        b = outs[1][name]
        assert list(a.columns) == list(b.columns) and len(a) == len(b) > 0
        numeric = a.select_dtypes("number").columns
        others = [c for c in a.columns if c not in numeric and c != "session"]
        pd.testing.assert_frame_equal(a[others], b[others])
        if shift_s == 0.0:
            pd.testing.assert_frame_equal(a[numeric], b[numeric], check_exact=True)
        elif shift_s == 0.01:
            pd.testing.assert_frame_equal(a[numeric], b[numeric], rtol=1e-3)
    if shift_s == 0.004:
        for m in (outs[0]["metrics"], outs[1]["metrics"]):
            np.testing.assert_allclose(m["rms_head_roll_deg"], m["rms_vehicle_roll_deg"], rtol=0.01)
        msi = [c for c in outs[0]["drives"].columns if c.startswith("msi_")]
        assert msi
        pd.testing.assert_frame_equal(outs[0]["drives"][msi], outs[1]["drives"][msi], rtol=5e-3)


def test_the_order_of_a_vehicle_phones_files_changes_no_result(tmp_path: Path) -> None:
    """The Android per-sensor files of the vehicle IMU (earth axes) listed Gyroscope first instead of
    TotalAcceleration first: the same metrics, drives and exposures to the bit, and the same findings
    (init proposes ``mounting = "identity"`` for each earth-axis sensor, so the role's mounting, its
    first source's, does not change with the order)."""
    outs = []
    for order in ("acc-first", "gyr-first"):
        root = _layout(tmp_path / order, "android")
        _init(root)
        _fill_in_participants(root / "session.toml")
        if order == "gyr-first":
            text = (root / "session.toml").read_text(encoding="utf-8")
            acc = '    {sensor = "totalacceleration", file = "trip/TotalAcceleration.csv"},\n'
            gyr = '    {sensor = "gyroscope", file = "trip/Gyroscope.csv"},\n'
            assert acc + gyr in text, text
            (root / "session.toml").write_text(text.replace(acc + gyr, gyr + acc), encoding="utf-8")
        out = root / "msdata-out"
        res = CliRunner().invoke(app, ["run", str(root), "--no-reports", "-q", "--out", str(out)])
        assert res.exit_code == 0, res.output
        tables = {f: pd.read_csv(out / f"{f}.csv") for f in ("metrics", "drives", "exposures", "findings")}
        tables["findings"] = tables["findings"][["severity", "code", "stream", "role"]]
        outs.append(tables)
    for name, a in outs[0].items():  # the session's name is its folder's
        b = outs[1][name]
        pd.testing.assert_frame_equal(
            a.drop(columns="session", errors="ignore"),
            b.drop(columns="session", errors="ignore"),
            check_exact=True,
        )


def test_a_file_name_that_is_not_utf8_is_listed_as_not_read(tmp_path: Path) -> None:
    """A file whose name is not valid UTF-8 (bytes ``P01-\\xff.csv``: surrogate escapes in Python) cannot
    be named in a TOML manifest: ``msdata init`` leaves it out, and its output and the manifest's
    comments name it (as Python shows it), say why and what to do; the other recordings are proposed as
    without it, and the manifest is valid TOML."""
    import os

    root = _layout(tmp_path, "phone")
    bad = root / "trip" / os.fsdecode(b"P01-\xff.csv")
    try:
        bad.write_bytes((root / "trip" / "sensorlog.csv").read_bytes())
    except (OSError, UnicodeEncodeError):
        pytest.skip("this file system takes only UTF-8 names")
    text, res = _init(root)
    shown = repr("trip/" + os.fsdecode(b"P01-\xff.csv"))
    line = f"not read: {shown}: its name is not valid UTF-8"
    assert line in res.output and "rename it" in res.output, res.output
    assert line in text and "\\udcff" in text
    data = tomllib.loads(text)
    assert [s["file"] for s in _sources(data)] == ["trip/sensorlog.csv"] * len(_sources(data))
