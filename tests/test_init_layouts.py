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
from car_drive import G, make_drive
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from msdata import build_stream
from msdata.cli import _register, app
from msdata.io import write_columns_csv

_register()
FS = 100.0
PHONE_MOUNT = Rotation.from_euler("xyz", [75.0, 0.0, -90.0], degrees=True)  # vehicle_from_phone
ANDROID_T0_NS = 1_698_501_144_401_773_000


def _noisy(x: Any, sd: float, seed: int) -> Any:
    return x + np.random.default_rng(seed).normal(0.0, sd, np.shape(x))


def _sensorlog(path: Path, D: Any) -> None:
    """A SensorLog CSV: acc in g with CoreMotion's sign, gyro, attitude (z up, heading arbitrary)."""
    phone_from_vehicle = PHONE_MOUNT.inv()
    t = D.t + 5000.0  # seconds since the phone's reboot
    acc = build_stream(name="accelerometer", t_s=t, acc=_noisy(phone_from_vehicle.apply(D.f), 0.03, 1))
    gyr = build_stream(name="gyro", t_s=t, gyr=_noisy(phone_from_vehicle.apply(D.omega), 0.002, 2))
    att = (Rotation.from_euler("z", 1.1) * D.R * PHONE_MOUNT).as_quat()
    motion = build_stream(name="motion", t_s=t, quat=att, reference_frame="ZUP")
    write_columns_csv(path, {"accelerometer": acc, "gyro": gyr, "motion": motion}, "sensorlog")


def _can(path: Path, D: Any) -> None:
    """A CAN export: irregular 11–12 Hz, local date-times with microseconds and no zone, elapsed
    seconds, speed in mph, lateral acceleration in g positive to the right, no vertical axis."""
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(1 / 12, 1 / 11, int(D.t[-1] * 12)))
    t = t[t < D.t[-1] - 1.0] + 0.6  # the logger started 0.6 s after the phone
    start = pd.Timestamp("2018-04-08 10:31:37.370000")
    frame = pd.DataFrame(
        {
            "Time": (start + pd.to_timedelta(t - t[0], unit="s")).strftime("%Y-%m-%d %H:%M:%S.%f"),
            "Seconds": np.round(t - t[0], 6),
            "Speed (MPH)": np.round(np.interp(t, D.t, D.v) / 0.44704, 3),
            "Steering Angle": np.round(np.interp(t, D.t, D.a_y) * 20.0, 2),
            "Lateral Gs": np.round(-np.interp(t, D.t, D.f[:, 1]) / G, 5),
            "Acceleration Gs": np.round(np.interp(t, D.t, D.f[:, 0]) / G, 5),
        }
    )
    frame.to_csv(path, index=False)


def _android(root: Path, D: Any) -> None:
    """Android per-sensor files in earth axes (ENU), ``time`` in UNIX ns, ``seconds_elapsed``, z, y, x."""
    t_ns = ANDROID_T0_NS + np.rint(D.t * 1e9).astype(np.int64)
    up = np.array([0.0, 0.0, G])
    vectors = {
        "TotalAcceleration": _noisy(D.R.apply(D.f), 0.03, 3),
        "Gyroscope": _noisy(D.R.apply(D.omega), 0.002, 4),
        "Magnetometer": _noisy(np.tile([0.0, 20.0, -40.0], (D.t.size, 1)), 0.5, 5),
        "Accelerometer": _noisy(D.R.apply(D.f) - up, 0.03, 6),  # Sensor Logger: without gravity
    }
    for name, v in vectors.items():
        frame = pd.DataFrame(
            {"time": t_ns, "seconds_elapsed": np.round(D.t, 6), "z": v[:, 2], "y": v[:, 1], "x": v[:, 0]}
        )
        frame.to_csv(root / f"{name}.csv", index=False, float_format="%.6f")


def _layout(root: Path, layout: str) -> Path:
    D = make_drive(FS, roll_gain=0.0 if layout == "android" else 0.01)
    folder = root / "trip"
    folder.mkdir(parents=True)
    if layout in ("phone", "phone_can"):
        _sensorlog(folder / "sensorlog.csv", D)
    if layout == "phone_can":
        _can(folder / "can.csv", D)
    if layout == "android":
        _android(folder, D)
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
    # counted by the pipeline's run detection (not always all three slaloms: see the report of issue 22)
    assert drive["runs"] == list(range(1, len(drive["runs"]) + 1)) and re.search(r"runs? detected", text)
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
        assert sensors["totalacceleration"]["mounting"] == "identity"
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
    # phone + CAN: the CAN clock's a_y cross-correlation reads the phone's own y axis while its
    # mounting is to be estimated (error clock_poor, not critical: issue 22 item 5, msdata.align)
    assert res.exit_code == 0, res.output + text
    assert any(p.name == ".msdata-output" for p in out.rglob("*"))
    again = CliRunner().invoke(app, ["init", str(root), "--force", "--no-detect-runs"])
    assert again.exit_code == 0 and "msdata-out" not in again.output
    assert "msdata-out" not in (root / "session.toml").read_text(encoding="utf-8")
