"""The layouts ``msdata init`` guesses from a CSV header (``msdata.template.layouts``), and the folders
it never scans; fast checks beside the end-to-end ``tests/test_init_layouts.py``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from msdata.fileio import MARKER
from msdata.template import scan_folder
from msdata.template.layouts import guess_layout

G = 9.80665


def _write(path: Path, columns: dict[str, object]) -> Path:
    pd.DataFrame(columns).to_csv(path, index=False)
    return path


def test_a_can_export_with_local_date_times(tmp_path: Path) -> None:
    n = 50
    t = np.arange(n) / 11.5
    g = guess_layout(
        _write(
            tmp_path / "bmw.csv",
            {
                "Time": (pd.Timestamp("2018-04-08 10:31:37.37") + pd.to_timedelta(t, unit="s")).strftime(
                    "%Y-%m-%d %H:%M:%S.%f"
                ),
                "Seconds": t,
                "Speed (KM/H)": np.full(n, 30.0),
                "Lateral Gs": np.sin(t) * 0.2,
                "Acceleration Gs": np.zeros(n),
                "Yaw Rate (deg/s)": np.sin(t) * 10,
            },
        )
    )
    assert g is not None and g.source == "can"
    assert g.options["acc"] == ["Acceleration Gs", "-Lateral Gs", ""]  # right-positive lateral negated
    assert g.options["acc_unit"] == "g" and g.options["gyr"] == ["", "", "Yaw Rate (deg/s)"]
    assert g.options["gyr_unit"] == "deg/s" and g.options["extras"]["speed"]["unit"] == "km/h"
    assert (g.options["time"], g.options["time_unit"], g.options["time_fine"]) == (
        "Time",
        "datetime",
        "Seconds",
    )
    assert "timezone" in g.questions and "timezone" not in g.options
    assert set(g.reasons) == set(g.options)  # every guess has its reason


def test_a_zone_in_the_date_times_asks_no_question(tmp_path: Path) -> None:
    t = pd.Timestamp("2024-05-03 10:15:00", tz="UTC") + pd.to_timedelta(np.arange(20) / 10, unit="s")
    path = _write(
        tmp_path / "can.csv",
        {"Timestamp": [x.isoformat() for x in t], "Lateral Gs": np.zeros(20), "Speed (MPH)": np.ones(20)},
    )
    g = guess_layout(path)
    assert g is not None and g.options["time_unit"] == "datetime" and not g.questions


def _android(path: Path, v: np.ndarray, t0_ns: int = 1_698_501_144_401_773_000) -> Path:
    t = t0_ns + np.arange(len(v)) * 10_000_000
    cols = {"time": t, "seconds_elapsed": np.arange(len(v)) / 100, "z": v[:, 2], "y": v[:, 1], "x": v[:, 0]}
    return _write(path, cols)


def test_android_files_by_name_and_magnitude(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 200
    level = np.column_stack([rng.normal(0, 0.5, n), rng.normal(0, 0.5, n), np.full(n, G)])
    tilted = np.tile([0.0, G * np.sin(1.2), G * np.cos(1.2)], (n, 1))  # a phone in a holder
    total = guess_layout(_android(tmp_path / "TotalAcceleration.csv", level))
    assert total is not None and total.source == "acc" and total.earth_axes
    assert total.options["acc"] == ["x", "y", "z"] and total.options["time_unit"] == "ns"
    held = guess_layout(_android(tmp_path / "Accelerometer.csv", tilted))
    assert held is not None and held.source == "acc" and not held.earth_axes
    lin = guess_layout(_android(tmp_path / "LinearAcceleration.csv", level - [0, 0, G]))
    assert lin is not None and lin.source == "linear"
    sensor_logger = guess_layout(_android(tmp_path / "Accelerometer.csv", level - [0, 0, G]))
    assert sensor_logger is not None and sensor_logger.source == "linear"  # told by the magnitude
    in_g = guess_layout(_android(tmp_path / "accel.csv", tilted / G))
    assert in_g is not None and in_g.options["acc_unit"] == "g"
    gyr = guess_layout(_android(tmp_path / "Gyroscope.csv", rng.normal(0, 0.1, (n, 3))))
    assert gyr is not None and gyr.source == "gyr" and "gyr_unit" not in gyr.options
    mag = guess_layout(_android(tmp_path / "Magnetometer.csv", rng.normal(20, 1, (n, 3))))
    assert mag is not None and mag.options["extras"] == {"mag_x": "x", "mag_y": "y", "mag_z": "z"}
    assert (
        guess_layout(_write(tmp_path / "ratings.csv", {"participant": ["P1"] * 3, "rating": [1, 2, 3]}))
        is None
    )


def test_msdata_output_folders_are_never_scanned(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    _android(tmp_path / "Gyroscope.csv", rng.normal(0, 0.1, (50, 3)))
    out = tmp_path / "results" / "s1"
    out.mkdir(parents=True)
    (out.parent / MARKER).write_text("{}", encoding="utf-8")
    _android(out / "Gyroscope.csv", rng.normal(0, 0.1, (50, 3)))
    (out / "metrics.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    recs, skipped = scan_folder(tmp_path)
    assert [r.file for r in recs] == ["Gyroscope.csv"] and skipped == []


def test_the_doc_sections_init_names_exist() -> None:
    """Every ``docs/...md#anchor`` msdata init points to is a heading of that page (GitHub's slugs)."""
    import re

    from msdata.template.layouts import DOCS

    root = Path(__file__).resolve().parents[1]
    for ref in DOCS.values():
        page, anchor = ref.split("#")
        heads = re.findall(r"^#+ (.+)$", (root / page).read_text(encoding="utf-8"), re.M)
        slugs = {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}
        assert anchor in slugs, ref
