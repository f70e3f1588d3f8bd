"""The manifest keys for real-world logs: roles from several sources, heads rigid with the car, drives
with one occupant, earth-axis sensors, clock signals, windows on other time origins and event tables."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from msdata.errors import ManifestError
from msdata.session import load_session

HEAD = """
[session]
name = "s"

[[sensors]]
id = "phone"
kind = "vehicle_imu"
format = "columns"
options = { preset = "sensorlog" }
mounting = "estimate"

[[sensors]]
id = "android"
kind = "vehicle_imu"
vector_frame = "earth"
reference_frame = "ENU"

[[sensors]]
id = "ic3"
kind = "head_orientation"

[[sensors]]
id = "waa"
kind = "head_acc"

[[participants]]
id = "P1"
"""


def _session(tmp_path: Path, drive: str, files: tuple[str, ...] = ("log.csv", "a.csv", "g.csv")) -> Path:
    for f in files:
        (tmp_path / f).write_text("x\n")
    (tmp_path / "session.toml").write_text(HEAD + drive, encoding="utf-8")
    return tmp_path


def _problems(
    tmp_path: Path, drive: str, files: tuple[str, ...] = ("log.csv", "a.csv", "g.csv")
) -> list[str]:
    with pytest.raises(ManifestError) as err:
        load_session(_session(tmp_path, drive, files))
    return err.value.problems


def test_a_role_from_several_sources(tmp_path: Path) -> None:
    s = load_session(
        _session(
            tmp_path,
            """
[[drives]]
id = "d1"
condition = "city"
runs = [1]
passenger = "P1"
vehicle_imu = [
  { sensor = "phone", file = "log.csv", stream = "accelerometer" },
  { sensor = "phone", file = "log.csv", stream = "motion", quantities = ["orientation"] },
  { sensor = "android", file = "g.csv", clock = { method = "xcorr", signal = "speed", max_lag_s = 3.0 } },
]
head_orientation.passenger = "vehicle"
""",
        )
    )
    d = s.drives["d1"]
    v = d.vehicle_imu
    assert (v.stream, v.mounting.kind, v.quantities, len(v.sources)) == ("accelerometer", "estimate", (), 2)
    m, a = v.sources
    assert (m.stream, m.quantities, m.clock.method) == ("motion", ("orientation",), "shared")
    assert (a.sensor, a.vector_frame, a.reference_frame) == ("android", "earth", "ENU")
    assert (a.clock.method, a.clock.signal, a.clock.max_lag_s) == ("xcorr", "speed", 3.0)
    assert v.paths == ((tmp_path / "log.csv").resolve(), (tmp_path / "g.csv").resolve())
    assert [v.source_label(i) for i in range(3)] == ["vehicle_imu", "vehicle_imu#2", "vehicle_imu#3"]
    assert d.roles == ("passenger",) and d.driver is None and d.vehicle_heads == ("passenger",)
    assert d.head_orientation == {} and len(s.runs()) == 1
    assert {p.name for p in s.input_files()} == {"session.toml", "log.csv", "g.csv"}


@pytest.mark.parametrize(
    ("drive", "expected"),
    [
        (
            'vehicle_imu = [{ sensor = "phone", file = "log.csv" }, '
            '{ sensor = "phone", file = "a.csv", mounting = "identity" }]',
            "a further source takes the mounting of the first source",
        ),
        (
            'vehicle_imu = [{ sensor = "phone", file = "log.csv", clock = "xcorr" }]',
            "the vehicle IMU's clock is the reference timeline: expected 'shared', found 'xcorr' (a further",
        ),
        ("vehicle_imu = []", "expected at least one source"),
        (
            'vehicle_imu = [{ sensor = "phone", file = "log.csv" }, { sensor = "ic3", file = "a.csv" }]',
            "sensor 'ic3' is a 'head_orientation', expected a 'vehicle_imu' sensor here",
        ),
        (
            'vehicle_imu = [{ sensor = "phone", file = "log.csv", quantities = [1] }]',
            "key 'quantities': expected names",
        ),
    ],
)
def test_bad_source_lists_are_named(tmp_path: Path, drive: str, expected: str) -> None:
    problems = _problems(
        tmp_path, f'[[drives]]\nid = "d1"\ncondition = "c"\nruns = [1]\ndriver = "P1"\n{drive}\n'
    )
    assert any(expected in p for p in problems), problems


@pytest.mark.parametrize(
    ("people", "heads", "expected"),
    [
        ("", "", "missing key 'driver' or 'passenger'"),
        (
            'driver = "P1"',
            'head_orientation.passenger = "vehicle"',
            "a passenger stream is given but the drive",
        ),
        (
            'driver = "P1"',
            'head_orientation.driver = "vehicle"\nhead_acc.driver = { sensor = "waa", file = "a.csv" }',
            "declared rigid with the vehicle",
        ),
        ('driver = "P1"', 'head_orientation.driver = "car"', "or 'vehicle' (a head rigid with the car)"),
    ],
)
def test_occupants_and_rigid_heads(tmp_path: Path, people: str, heads: str, expected: str) -> None:
    drive = f"""
[[drives]]
id = "d1"
condition = "c"
runs = [1]
{people}
vehicle_imu = {{ sensor = "phone", file = "log.csv" }}
{heads}
"""
    problems = _problems(tmp_path, drive)
    assert any(expected in p for p in problems), problems


def test_a_driver_alone(tmp_path: Path) -> None:
    s = load_session(
        _session(
            tmp_path,
            '[[drives]]\nid = "d1"\ncondition = "c"\nruns = [1, 2]\ndriver = "P1"\n'
            'vehicle_imu = { sensor = "phone", file = "log.csv" }\n'
            '[[drives]]\nid = "d2"\ncondition = "c"\nruns = [1]\npassenger = "P2"\n'
            'vehicle_imu = { sensor = "phone", file = "log.csv" }\n[[participants]]\nid = "P2"\n',
        )
    )
    assert s.drives["d1"].roles == ("driver",) and s.drives["d2"].roles == ("passenger",)
    assert [r[3:] for r in s.runs()] == [("driver", "P1"), ("driver", "P1"), ("passenger", "P2")]


# ---------------------------------------------------------------------------------------------- windows
def _drive_with(seg: str) -> str:
    return (
        '[[drives]]\nid = "d1"\ncondition = "c"\nruns = [1, 2]\ndriver = "P1"\n'
        f'vehicle_imu = {{ sensor = "phone", file = "log.csv" }}\n[drives.segmentation]\n{seg}\n'
    )


def test_windows_on_other_origins(tmp_path: Path) -> None:
    s = load_session(
        _session(
            tmp_path,
            _drive_with(
                'origin = "utc"\nwindows = ['
                "{ run = 1, start = 2024-05-03T10:15:00Z, end = 2024-05-03T10:15:30Z }, "
                '{ run = 2, start = "2024-05-03T12:16:00+02:00", end = "2024-05-03T10:16:30" }]'
            ),
        )
    )
    seg = s.drives["d1"].segmentation
    t0 = dt.datetime(2024, 5, 3, 10, 15, tzinfo=dt.UTC).timestamp()
    assert seg.method == "windows" and seg.origin == "utc"
    assert [(w.run, w.start_s - t0, w.end_s - t0) for w in seg.windows] == [(1, 0.0, 30.0), (2, 60.0, 90.0)]
    s = load_session(
        _session(
            tmp_path,
            _drive_with(
                'origin = "vehicle_start"\nwindows = [{ run = 1, start_s = 5, end_s = 9 }, '
                "{ run = 2, start_s = 20, end_s = 29 }]"
            ),
        )
    )
    assert s.drives["d1"].segmentation.origin == "vehicle_start"


@pytest.mark.parametrize(
    ("seg", "expected"),
    [
        (
            'origin = "utc"\n'
            "windows = [{ run = 1, start_s = 0, end_s = 1 }, { run = 2, start_s = 2, end_s = 3 }]",
            "origin 'utc' takes start = <date-time>",
        ),
        ('origin = "gps"\nwindows = []', "key 'origin': expected one of"),
        (
            "windows = [{ run = 1, start = 2024-05-03T10:15:00Z, end = 2024-05-03T10:16:00Z }]",
            "is a date-time edge for origin = 'utc'",
        ),
        ('events = "ev.csv"\nwindows = []', "give either 'windows' or 'events'"),
        ('event_label = "run"\nwindows = []', "'event_label' selects rows of an event table"),
    ],
)
def test_bad_windows_are_named(tmp_path: Path, seg: str, expected: str) -> None:
    problems = _problems(tmp_path, _drive_with(seg), files=("log.csv", "ev.csv"))
    assert any(expected in p for p in problems), problems


def test_windows_from_an_event_table(tmp_path: Path) -> None:
    """start, end, label: the rows chosen by event_label, numbered by the integer in their label (or in
    time order when the labels have none)."""
    (tmp_path / "events.csv").write_text(
        "start,end,label\n 80.5,91,run 2\n10.0,20.0,stop at the lights\n40,52.25,run 1\n", encoding="utf-8"
    )
    s = load_session(
        _session(tmp_path, _drive_with('events = "events.csv"\nevent_label = "^run"\norigin = "file_start"'))
    )
    seg = s.drives["d1"].segmentation
    assert (seg.method, seg.origin, seg.events) == (
        "windows",
        "file_start",
        (tmp_path / "events.csv").resolve(),
    )
    assert [(w.run, w.start_s, w.end_s, w.label) for w in sorted(seg.windows, key=lambda w: w.run)] == [
        (1, 40.0, 52.25, "run 1"),
        (2, 80.5, 91.0, "run 2"),
    ]
    assert (tmp_path / "events.csv").resolve() in s.input_files()
    # labels without numbers: the selected rows in time order are the runs
    (tmp_path / "events.csv").write_text(
        "Start;End;Label\n40;52;slalom\n80;91;slalom\n5;9;brake\n", encoding="utf-8"
    )
    s = load_session(_session(tmp_path, _drive_with('events = "events.csv"\nevent_label = "slalom"')))
    assert [(w.run, w.start_s) for w in s.drives["d1"].segmentation.windows] == [(1, 40.0), (2, 80.0)]


@pytest.mark.parametrize(
    ("table", "seg", "expected"),
    [
        ("begin,end,label\n1,2,run 1\n", "", "missing column 'start'"),
        ("start,end,label\n1,2,run 1\n3,4,run 1\n", "", "run 1 has 2 windows, expected one"),
        ("start,end,label\n1,x,run 1\n3,4,run 2\n", "", "line 2, column 'end': expected seconds"),
        ("start,end,label\n1,2,a\n3,4,b\n5,6,c\n", "", "3 event rows selected for the runs [1, 2]"),
        ("start,end,label\n1,2,run 1\n3,4,run 7\n", "", "run 7 (label 'run 7') is not among"),
        ("start,end,label\n1,2,run 1\n", 'event_label = "slalom"', "no event row selected by event_label"),
    ],
)
def test_bad_event_tables_are_named(tmp_path: Path, table: str, seg: str, expected: str) -> None:
    (tmp_path / "events.csv").write_text(table, encoding="utf-8")
    problems = _problems(tmp_path, _drive_with(f'events = "events.csv"\n{seg}'))
    assert any(expected in p for p in problems), problems


def test_an_event_table_with_its_own_column_names_unit_and_offset(tmp_path: Path) -> None:
    """An export with other column names, times in ms counted from a trip start 0.32 s before the
    vehicle file's first sample: a column map for the table, no hand conversion."""
    (tmp_path / "events.csv").write_text(
        "t_begin;t_finish;what\n40500;52250;slalom 1\n10000;12000;brake\n80320;91000;slalom 2\n",
        encoding="utf-8",
    )
    seg = (
        'origin = "file_start"\nevent_label = "slalom"\nevents = { file = "events.csv", start = "t_begin", '
        'end = "t_finish", label = "what", unit = "ms", offset_s = -0.32 }'
    )
    s = load_session(_session(tmp_path, _drive_with(seg)))
    got = [(w.run, w.start_s, w.end_s, w.label) for w in s.drives["d1"].segmentation.windows]
    want = [(1, 40.5 - 0.32, 52.25 - 0.32, "slalom 1"), (2, 80.32 - 0.32, 91.0 - 0.32, "slalom 2")]
    assert [g[0] for g in got] == [1, 2] and [g[3] for g in got] == ["slalom 1", "slalom 2"]
    np.testing.assert_allclose([g[1:3] for g in got], [w[1:3] for w in want], rtol=0, atol=1e-12)
    assert (tmp_path / "events.csv").resolve() in s.input_files()


def test_an_event_table_problem_is_one_line_not_one_per_run(tmp_path: Path) -> None:
    """Other column names without a map: one problem per missing column, with the fix, and no 'run n
    has no window' consequences; a map naming a column the file lacks says which key named it."""
    (tmp_path / "events.csv").write_text("begin,finish,name\n1,2,run 1\n3,4,run 2\n", encoding="utf-8")
    problems = _problems(tmp_path, _drive_with('events = "events.csv"'))
    assert len(problems) == 3, problems  # start, end, label: one each
    assert all("missing column" in p and "events = { file = ..." in p for p in problems)
    assert not any("has no window" in p for p in problems)
    seg = 'events = { file = "events.csv", start = "begin", end = "stop", label = "name" }'
    (problem,) = _problems(tmp_path, _drive_with(seg))
    assert "the column 'stop' (events.end)" in problem and "'finish'" in problem


@pytest.mark.parametrize(
    ("events", "expected"),
    [
        ('{ file = "events.csv", unit = "h" }', "key 'unit': expected one of 's' / 'ms' / 'min'"),
        ('{ file = "events.csv", colour = "x" }', "unknown key 'colour'"),
        ('{ start = "a" }', "missing required key 'file'"),
        ('{ file = "events.csv", offset_s = "soon" }', "key 'offset_s': expected a number"),
    ],
)
def test_bad_event_maps_are_named(tmp_path: Path, events: str, expected: str) -> None:
    (tmp_path / "events.csv").write_text("start,end,label\n1,2,run 1\n3,4,run 2\n", encoding="utf-8")
    problems = _problems(tmp_path, _drive_with(f"events = {events}"))
    assert any(expected in p for p in problems), problems
