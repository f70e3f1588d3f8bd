"""Findings of a role read from several sources (issue 22, item 6: one gap, one warning).

A SensorLog CSV holds three streams (accelerometer, gyro, motion) that are one vehicle IMU's sources
(``docs/session.md`` §1.10); a logging pause is a gap of all three. The readers' ``gap`` info says which
stream it is about, and the gap is masked once: the further sources are resampled at the first
source's sample times, where their shared gap holds no sample, and the grid's resampling counts a gap
every channel shares (acc, gyr, orientation) once.
"""

from __future__ import annotations

from pathlib import Path

from car_drive import make_drive
from logger_layouts import write_sensorlog
from test_init_layouts import FS, _fill_in_participants, _init

from msdata.pipeline.clocks import align_streams
from msdata.pipeline.load import load_streams
from msdata.pipeline.options import resolve_options
from msdata.session import load_session


def test_a_gap_of_every_stream_of_a_sensorlog_file_is_one_masked_gap(tmp_path: Path) -> None:
    (tmp_path / "trip").mkdir()
    path = tmp_path / "trip" / "sensorlog.csv"
    write_sensorlog(path, make_drive(FS, roll_gain=0.01))
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    del lines[4001:4301]  # 3 s of every stream (100 Hz rows)
    path.write_text("".join(lines), encoding="utf-8")
    _init(tmp_path)
    _fill_in_participants(tmp_path / "session.toml")
    session = load_session(tmp_path)
    (drive,) = session.drives.values()
    loaded = load_streams(drive)
    gaps = [f for f in loaded.findings if f.code == "gap"]
    assert sorted(f.message.split(":")[0] for f in gaps) == [
        "sensorlog.csv [accelerometer]",
        "sensorlog.csv [gyro]",
        "sensorlog.csv [motion]",
    ]
    assert all("1 gap longer than" in f.message and "3.01 s" in f.message for f in gaps)
    assert not [f for f in loaded.findings if f.code == "gap_masked"]  # the merge masks nothing
    aligned = align_streams(drive, loaded, resolve_options(session))
    (masked,) = [f for f in aligned.findings if f.code == "gap_masked"]
    assert masked.count == 1 and "1 gap longer than 0.1 s (3.01 s in total) is masked" in masked.message
