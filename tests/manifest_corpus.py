"""A deterministic corpus of broken session manifests and what the session loader says of each.

The guard of a refactoring of :mod:`msdata.session` (issue 24): every case is a manifest (mostly a
mutation of the bundled sample's ``session.toml``, of the examples in ``docs/session.md`` and
``docs/importers.md``, or of a manifest using every feature), written into one fixture folder and
loaded with :func:`msdata.session.load_session`. The outcome of a case is ``"ok <digest of the
session's repr>"``, ``"error"`` and the :class:`~msdata.errors.ManifestError` text, or ``"crash"`` and
any other exception; the fixture folder is written ``<ROOT>`` in every outcome.

The cases: each key deleted; each value (tables and lists included) replaced by a value of every other
TOML type; an unknown key and a misspelt one in every table; every array entry deleted and duplicated;
wrong paths (missing, outside the folder, a folder, broken and looping links, a device, a FIFO, ``~``);
mountings, clocks, run lists, roles, segmentations, event tables, column maps (time zones included),
ratings tables (clock times with and without an offset), still periods, ``after`` chains, the
``[analysis]`` keys; TOML text that is not TOML, not UTF-8 or nested too deep.

Record the outcomes before a change and compare after::

    python tests/manifest_corpus.py /tmp/before.json          # on the old code
    python tests/manifest_corpus.py /tmp/after.json
    python tests/manifest_corpus.py --compare /tmp/before.json /tmp/after.json

``tests/test_manifest_corpus.py`` runs a subset and checks what holds of every outcome.
"""

from __future__ import annotations

import argparse
import copy
import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import sys
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
SAMPLE_DRIVES = ("P01-hard", "P02-hard-run1", "P02-hard-runs2-3", "P05-hard-runs1-2", "P05-hard-run3")
"""The drives of the sample kept in its base manifest: text, ROS 1 bag, MCAP, windows, stills, after."""

Key = str | int
Manifest = dict[str, Any]


@dataclass(frozen=True)
class Case:
    """One manifest: a table to write as TOML, or the bytes of ``session.toml`` (``text``)."""

    name: str
    data: Manifest | None = None
    text: bytes | None = None


# ====================================================================== TOML text
def toml_value(v: Any) -> str:
    """``v`` as an inline TOML value (tables inline, on one line)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, _dt.datetime | _dt.date | _dt.time):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"not a TOML value: {v!r}")


def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(k: str) -> str:
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else _toml_string(k)


def toml_document(data: Manifest) -> str:
    """A TOML document whose every top-level value is on one line."""
    return "".join(f"{_toml_key(k)} = {toml_value(v)}\n" for k, v in data.items())


# ====================================================================== the fixture folder
def build_fixture(root: Path) -> None:
    """Every file the cases name, under ``root``: the sample's recordings of :data:`SAMPLE_DRIVES`, the
    documented examples' files, event tables, column maps, ratings tables and odd paths."""
    for d in SAMPLE_DRIVES:
        shutil.copytree(SAMPLE / "raw" / d, root / "raw" / d)
    for rel in (
        "raw/P01-mild/mtig.txt",
        "raw/P01-mild/ic3_driver.csv",
        "raw/P01-mild/ic3_passenger.csv",
        "raw/P01-mild/waa_driver.csv",
        "raw/P01-mild/waa_passenger.csv",
        "raw/P02-hard-run1.bag",
        "raw/sensorlog.csv",
        "raw/can.csv",
    ):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("x\n", encoding="utf-8")
    (root / "raw/sensorlog.csv").write_text(_SENSORLOG_HEADER, encoding="utf-8")
    _write_all(root / "raw/events", EVENT_TABLES)
    _write_all(root / "raw/maps", COLUMN_MAPS)
    _write_all(root / "raw/ratings", _ratings_tables())
    (root / "raw/can.columns.toml").write_text(COLUMN_MAPS["doc.toml"], encoding="utf-8")
    (root / "raw/maps/folder.toml").mkdir()
    (root / "raw/empty_dir").mkdir()
    (root / "raw/bag_dir").mkdir()
    (root / "raw/bag_dir/metadata.yaml").write_text("rosbag2_bagfile_information: {}\n", encoding="utf-8")
    (root / "raw/utf16.csv").write_bytes("time,a\n1,2\n".encode("utf-16"))
    (root / "raw/broken_link").symlink_to(root / "raw/nowhere")
    (root / "raw/loop_a").symlink_to(root / "raw/loop_b")
    (root / "raw/loop_b").symlink_to(root / "raw/loop_a")
    (root / "raw/good_link.txt").symlink_to(root / "raw/P01-hard/mtig.txt")
    if hasattr(os, "mkfifo"):
        os.mkfifo(root / "raw/fifo")


def _write_all(folder: Path, files: dict[str, str | bytes]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in files.items():
        if isinstance(content, bytes):
            (folder / name).write_bytes(content)
        else:
            (folder / name).write_text(content, encoding="utf-8")


_SENSORLOG_HEADER = (
    "loggingTime(txt),accelerometerTimestamp_sinceReboot(s),accelerometerAccelerationX(G),"
    "accelerometerAccelerationY(G),accelerometerAccelerationZ(G)\n"
)

EVENT_TABLES: dict[str, str | bytes] = {
    "ok.csv": "start,end,label\n6.0,15.0,slalom 1\n20,30,slalom 2\n35,45,slalom 3\n",
    "ok_s.csv": "start_s,end_s,label\n6.0,15.0,run 1\n20,30,run 2\n35,45,run 3\n",
    "unnumbered.csv": "start,end,label\n6,15,a\n20,30,b\n35,45,c\n",
    "two_rows.csv": "start,end,label\n6,15,a\n20,30,b\n",
    "no_end.csv": "start,label\n6,slalom 1\n",
    "bad_cell.csv": "start,end,label\nsix,15,slalom 1\n20,,slalom 2\n35,45,slalom 3\n",
    "semicolon.csv": "start;end;label\n6;15;slalom 1\n20;30;slalom 2\n35;45;slalom 3\n",
    "utc.csv": (
        "start,end,label\n2018-06-12T10:00:00Z,2018-06-12T10:00:10Z,slalom 1\n"
        "2018-06-12T10:01:00+02:00,2018-06-12T10:01:10+02:00,slalom 2\n"
        "2018-06-12T10:02:00,2018-06-12T10:02:10,slalom 3\n"
    ),
    "empty.csv": "",
    "header_only.csv": "start,end,label\n",
    "latin1.csv": "start,end,label\n6,15,d\xe9part 1\n".encode("latin-1"),
    "overlap.csv": "start,end,label\n6,25,slalom 1\n20,30,slalom 2\n35,45,slalom 3\n",
    "reversed.csv": "start,end,label\n15,6,slalom 1\n20,30,slalom 2\n35,45,slalom 3\n",
    "run9.csv": "start,end,label\n6,15,slalom 9\n20,30,slalom 2\n35,45,slalom 3\n",
    "custom.csv": "t0,t1,name\n6000,15000,slalom 1\n20000,30000,slalom 2\n35000,45000,slalom 3\n",
    "mixed.csv": "start,end,label\n1,2,warmup\n6,15,slalom 1\n20,30,slalom 2\n35,45,slalom 3\n50,60,cool\n",
    "nan.csv": "start,end,label\nnan,15,slalom 1\ninf,30,slalom 2\n35,45,slalom 3\n",
    "upper.csv": "START,End,LABEL\n6,15,slalom 1\n20,30,slalom 2\n35,45,slalom 3\n",
}

_DT = 'column = "Time", unit = "datetime", format = "%Y-%m-%d %H:%M:%S"'
_ABC = 'acc = { columns = ["a", "b", "c"], unit = "g" }\n'


def _map(time: str, acc: str = _ABC, name: str = "s") -> str:
    return f'[[stream]]\nname = "{name}"\ntime = {{ {time} }}\n{acc}'


COLUMN_MAPS: dict[str, str | bytes] = {
    "doc.toml": _map(
        f'{_DT}, timezone = "America/New_York", fine = "Seconds"',
        'acc = { columns = ["Acceleration Gs", "-Lateral Gs", ""], unit = "g" }\n'
        'extras = { speed = { column = "Speed (MPH)", unit = "mph" } }\n',
        name="can",
    ),
    "bad_zone.toml": _map(f'{_DT}, timezone = "Mars/Olympus_Mons"'),
    "zone_typo.toml": _map(f'{_DT}, timezone = "Europe/Berlln"'),
    "zone_number.toml": _map('column = "Time", unit = "datetime", timezone = 2'),
    "no_zone.toml": _map(_DT),
    "unknown_key.toml": _map('column = "t", unit = "s"', _ABC + "bogus = 1\n"),
    "bad_unit.toml": _map('column = "t", unit = "fortnights"'),
    "acc_unit.toml": _map(
        'column = "t", unit = "s"', 'acc = { columns = ["a", "b", "c"], unit = "furlongs" }\n'
    ),
    "two_cols.toml": _map('column = "t", unit = "s"', 'acc = { columns = ["a", "b"], unit = "g" }\n'),
    "no_time.toml": '[[stream]]\nname = "s"\n' + _ABC,
    "no_stream.toml": 'delimiter = ";"\n',
    "not_toml.toml": "[[stream]\nname = \n",
    "preset.toml": 'preset = "intersense_ic3"\n',
    "bad_preset.toml": 'preset = "intersense_ic4"\n',
    "deep.toml": "x = " + "[" * 3000 + "]" * 3000 + "\n",
    "utf16.toml": '[[stream]]\nname = "s"\n'.encode("utf-16"),
}


def _ratings_tables() -> dict[str, str | bytes]:
    head = "participant,time_s,misc,note\n"
    return {
        "ok.csv": head + "P01,38.0,1,\nP02,98.0,2,\n",
        "clock.csv": (
            "participant,clock_time,misc\nP01,2018-06-12T07:03:00Z,1\nP02,2018-06-12T09:03:00+02:00,2\n"
        ),
        "clock_naive.csv": "participant,clock_time,misc\nP01,2018-06-12T07:03:00,1\n",
        "clock_bad.csv": "participant,clock_time,misc\nP01,yesterday,1\nP02,2018-13-12T07:03:00Z,2\n",
        "both_times.csv": "participant,time_s,clock_time,misc\nP01,3,2018-06-12T07:03:00Z,1\n",
        "misc_12.csv": head + "P01,38.0,12,\nP02,98.0,-1,\nP01,99,x,\n",
        "unknown_person.csv": head + "P99,38.0,1,\nP0l,40,1,\n",
        "not_in_drive.csv": head + "P03,38.0,1,\n",
        "no_misc.csv": "participant,time_s\nP01,38.0\n",
        "no_time.csv": "participant,misc\nP01,1\n",
        "nan_time.csv": head + "P01,nan,1,\nP01,inf,2,\n",
        "empty.csv": "",
        "header_only.csv": head,
        "latin1.csv": (head + "P01,38.0,1,tr\xe8s\n").encode("latin-1"),
        "duplicate.csv": head + "P01,38.0,1,\nP01,38.0,2,\n",
    }


# ====================================================================== the base manifests
def sample_manifest() -> Manifest:
    """The sample's manifest with :data:`SAMPLE_DRIVES` and their participants."""
    data = tomllib.loads((SAMPLE / "session.toml").read_text(encoding="utf-8"))
    data["drives"] = [d for d in data["drives"] if d["id"] in SAMPLE_DRIVES]
    people = {d[r] for d in data["drives"] for r in ("driver", "passenger") if r in d}
    data["participants"] = [p for p in data["participants"] if p["id"] in people]
    return data


def _toml_blocks(doc: str) -> list[str]:
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    out, block, inside = [], [], False
    for line in text.splitlines():
        if line.startswith("```toml"):
            inside, block = True, []
        elif inside and line.startswith("```"):
            inside = False
            out.append("\n".join(block) + "\n")
        elif inside:
            block.append(line)
    return out


def doc_manifest() -> Manifest:
    """The complete example of ``docs/session.md``."""
    return tomllib.loads(max(_toml_blocks("session.md"), key=len))


def phone_manifest() -> Manifest:
    """The phone + CAN example of ``docs/importers.md`` (sources, a head rigid with the car, events)."""
    block = next(b for b in _toml_blocks("importers.md") if b.startswith("# session.toml: phone + CAN"))
    data = tomllib.loads(block)
    data["drives"][0]["segmentation"] = {"events": "raw/events/ok.csv", "event_label": "^slalom"}
    return data


def features_manifest() -> Manifest:
    """A manifest that uses the keys the others do not: calibration and quaternion mountings, UTC
    windows, an event table as a table, a head from several sources, ratings as a table, every
    ``[analysis]`` key, ``recordings``, ``after``."""
    veh = {"sensor": "mtig", "file": "raw/P01-hard/mtig.txt"}
    ic3 = {"sensor": "ic3", "file": "raw/P01-hard/ic3_driver.csv"}
    return {
        "schema": 1,
        "session": {
            "name": "features",
            "date": "2018-06-12",
            "description": "every feature",
            "metadata": {"site": "track", "laps": 3, "wet": False, "start": _dt.time(9, 30)},
            "recordings": "raw",
        },
        "analysis": {
            "rate_hz": 50,
            "max_gap_s": 0.2,
            "params": ["wada2018"],
            "gia_source": "head_acc",
            "head_roll_rms": "demeaned",
            "msi_quantity": "slalom_peak",
            "xcorr_max_lag_s": 1.5,
            "heading_window_s": 20.0,
            "msi_rest_s": 0,
            "misc_params": ["wada2018"],
            "fit_misc": True,
            "fit_misc_by": "role",
            "fit_misc_free": ["b", "K"],
            "fit_misc_bounds": {"b": [0.1, 2.0], "K": [1, 10]},
            "drive_start": "first_still",
            "slalom_taper_s": "hann",
            "stats_unsound": "include",
            "role_pairing": "drive",
        },
        "sensors": [
            {"id": "mtig", "kind": "vehicle_imu", "format": "xsens", "mounting": {"quat_xyzw": [0, 0, 0, 1]}},
            {
                "id": "ic3",
                "kind": "head_orientation",
                "format": "columns",
                "options": {"preset": "intersense_ic3"},
                "rate_hz": 60.0,
                "reference_frame": "NED",
                "sensor_axes": "FRD",
                "vector_frame": "sensor",
                "mounting": {"calibration_s": [0.5, 2.0]},
                "clock": {"method": "xcorr", "drift": True, "window_s": 30, "min_quality": 0.3},
            },
            {
                "id": "waa",
                "kind": "head_acc",
                "format": "columns",
                "clock": {"method": "known", "offset_s": 0.1},
            },
        ],
        "participants": [{"id": "P01", "age": 23}, {"id": "P02", "born": _dt.date(1995, 1, 2)}],
        "drives": [
            {
                "id": "A",
                "condition": "hard",
                "runs": [1, 2],
                "driver": "P01",
                "passenger": "P02",
                "notes": "utc windows",
                "vehicle_imu": veh,
                "head_orientation": {
                    "driver": [
                        ic3,
                        {
                            "sensor": "ic3",
                            "file": "raw/P01-hard/ic3_passenger.csv",
                            "quantities": ["orientation"],
                        },
                    ],
                    "passenger": "vehicle",
                },
                "head_acc": {"driver": {"sensor": "waa", "file": "raw/P01-hard/waa_driver.csv"}},
                "segmentation": {
                    "origin": "utc",
                    "windows": [
                        {
                            "run": 1,
                            "start": _dt.datetime(2018, 6, 12, 10, 0, tzinfo=_dt.UTC),
                            "end": "2018-06-12T10:00:10Z",
                        },
                        {"run": 2, "start": "2018-06-12T10:01:00+02:00", "end": "2018-06-12T10:01:10+02:00"},
                    ],
                },
                "still": [[0.0, 1.0], {"start_s": 2, "end_s": 3}],
                "ratings": {"file": "raw/ratings/ok.csv"},
            },
            {
                "id": "B",
                "condition": "hard",
                "run": 3,
                "driver": "P01",
                "passenger": "P02",
                "vehicle_imu": veh,
                "head_orientation": {"driver": ic3},
                "segmentation": {
                    "events": {
                        "file": "raw/events/custom.csv",
                        "start": "t0",
                        "end": "t1",
                        "label": "name",
                        "unit": "ms",
                        "offset_s": 1.0,
                    },
                    "event_label": "slalom 3",
                    "origin": "file_start",
                },
                "after": "A",
                "gap_before_s": 60.0,
            },
        ],
    }


BASES: dict[str, Callable[[], Manifest]] = {
    "sample": sample_manifest,
    "doc": doc_manifest,
    "phone": phone_manifest,
    "features": features_manifest,
}


# ====================================================================== mutations
TYPE_VALUES: dict[str, Any] = {
    "str": "x",
    "empty_str": "",
    "long_str": "y" * 70,
    "int": 7,
    "negative": -3,
    "zero": 0,
    "float": 2.5,
    "nan": math.nan,
    "inf": math.inf,
    "bool": True,
    "empty_list": [],
    "list": [1, "a"],
    "empty_table": {},
    "table": {"zz": 1},
    "date": _dt.date(2018, 6, 12),
    "datetime": _dt.datetime(2018, 6, 12, 10, 0, tzinfo=_dt.UTC),
    "time": _dt.time(10, 0),
}


def _walk(node: Any, path: tuple[Key, ...] = ()) -> Iterator[tuple[tuple[Key, ...], Any]]:
    """Every position below ``node`` (not ``node`` itself) with its value, depth first."""
    items: list[tuple[Key, Any]] = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
    for k, v in items:
        yield (*path, k), v
        if isinstance(v, dict | list):
            yield from _walk(v, (*path, k))


def _label(path: tuple[Key, ...]) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")


def _get(data: Any, path: tuple[Key, ...]) -> Any:
    for k in path:
        data = data[k]
    return data


def _with(data: Manifest, path: tuple[Key, ...], value: Any) -> Manifest:
    out = copy.deepcopy(data)
    _get(out, path[:-1])[path[-1]] = value
    return out


def _without(data: Manifest, path: tuple[Key, ...]) -> Manifest:
    out = copy.deepcopy(data)
    del _get(out, path[:-1])[path[-1]]
    return out


def _tables(data: Manifest) -> Iterator[tuple[tuple[Key, ...], dict[str, Any]]]:
    yield (), data
    for path, v in _walk(data):
        if isinstance(v, dict):
            yield path, v


def generic_cases(base: str, data: Manifest) -> Iterator[Case]:
    """Each position deleted and replaced by every other type; unknown and misspelt keys in every
    table; every array entry duplicated; every string slightly misspelt."""
    yield Case(f"{base}:as-is", data)
    for path, value in _walk(data):
        lab = f"{base}:{_label(path)}"
        yield Case(f"{lab}:deleted", _without(data, path))
        for tname, tval in TYPE_VALUES.items():
            if type(tval) is not type(value) or tval != value:
                yield Case(f"{lab}:={tname}", _with(data, path, tval))
        if isinstance(value, str) and value:
            yield Case(f"{lab}:misspelt", _with(data, path, value[:-1] + ("x" if value[-1] != "x" else "y")))
            yield Case(f"{lab}:upper", _with(data, path, value.upper() + "_"))
        if isinstance(value, list) and value:
            yield Case(f"{lab}:doubled", _with(data, path, [*value, copy.deepcopy(value[0])]))
    for path, table in _tables(data):
        lab = f"{base}:{_label(path) or 'top'}"
        yield Case(f"{lab}:+bogus", _with_key(data, path, "bogus_key", 1))
        for k in list(table)[:3]:
            if len(k) > 3:
                yield Case(f"{lab}:+{k[:-1]}", _with_key(data, path, k[:-1], copy.deepcopy(table[k])))


def _with_key(data: Manifest, path: tuple[Key, ...], key: str, value: Any) -> Manifest:
    out = copy.deepcopy(data)
    _get(out, path)[key] = value
    return out


MOUNTINGS: list[Any] = [
    "identity",
    "estimate",
    "estmate",
    "rotation",
    {"quat_wxyz": [1, 0, 0, 0]},
    {"quat_xyzw": [0, 0, 0, 1]},
    {"quat_wxyz": [0.7071068, 0, 0, 0.7071068]},
    {"quat_wxyz": [1, 0, 0]},
    {"quat_wxyz": [2, 0, 0, 0]},
    {"quat_wxyz": [1.005, 0, 0, 0]},
    {"quat_wxyz": [0, 0, 0, 0]},
    {"quat_wxyz": [1, 0, 0, "a"]},
    {"quat_wxyz": [1.0, 0, 0, math.nan]},
    {"quat_wxyz": [1, 0, 0, True]},
    {"quat_wxyz": [1, 0, 0, 0], "sequence": "xyz"},
    {"quat_wxyz": [1, 0, 0, 0], "quat_xyzw": [0, 0, 0, 1]},
    {},
    {"euler_deg": [0, 0, 90]},
    {"euler_deg": [0, 0, 90], "sequence": "xyz"},
    {"euler_deg": [90], "sequence": "z"},
    {"euler_deg": [0, 0], "sequence": "xyz"},
    {"euler_deg": [0, 0, 0], "sequence": "xYz"},
    {"euler_deg": [0, 0, 0, 0], "sequence": "xyzx"},
    {"euler_deg": [0, 0, 0], "sequence": 3},
    {"euler_deg": [10, 20, 30], "sequence": "ZYX"},
    {"euler_deg": [0, 0, 0], "sequence": "xxy"},
    {"euler_deg": "90", "sequence": "z"},
    {"euler_deg": [math.inf], "sequence": "z"},
    {"calibration_s": [0, 4]},
    {"calibration_s": [4, 0]},
    {"calibration_s": [0, 0]},
    {"calibration_s": {"start_s": 0, "end_s": 4}},
    {"calibration_s": {"start_s": 0}},
    {"calibration_s": {"start_s": 0, "end_s": 4, "mid_s": 2}},
    {"calibration_s": [0]},
    {"calibration_s": [0, 4], "quat_wxyz": [1, 0, 0, 0]},
    {"calibration_s": "0-4"},
    {"calibration_s": [0, math.inf]},
    {"calibration_s": [True, 4]},
    5,
    True,
    ["identity"],
    {"bogus": 1},
]

CLOCKS: list[Any] = [
    "shared",
    "start",
    "xcorr",
    "known",
    "sharde",
    {"method": "shared"},
    {"method": "shared", "offset_s": 1},
    {"method": "known", "offset_s": 1.5, "drift_ppm": 20},
    {"offset_s": -0.35},
    {"drift_ppm": "x"},
    {"offset_s": math.nan},
    {"method": "start", "offset_s": 2},
    {"method": "start", "drift_ppm": 1},
    {"method": "xcorr"},
    {"method": "xcorr", "signal": "yaw_rate", "initial": "start", "max_lag_s": 5},
    {"method": "xcorr", "signal": "yawrate"},
    {"method": "xcorr", "signal": 1},
    {"method": "xcorr", "initial": "end"},
    {"method": "xcorr", "max_lag_s": 0},
    {"method": "xcorr", "max_lag_s": -1},
    {"method": "xcorr", "max_lag_s": "5"},
    {"method": "xcorr", "drift": True},
    {"method": "xcorr", "drift": "auto"},
    {"method": "xcorr", "drift": "yes"},
    {"method": "xcorr", "drift": 1},
    {"method": "xcorr", "window_s": 0},
    {"method": "xcorr", "min_quality": 1.5},
    {"method": "xcorr", "min_quality": -0.1},
    {"method": "xcorr", "min_quality": 0},
    {"method": "xcorr", "min_quality": "high"},
    {"method": "xcorr", "initial_offset_s": 3},
    {"method": "xcorr", "offset_s": 3},
    {"method": "bogus"},
    {"method": "xcor"},
    {"method": 5},
    {},
    {"method": "known", "bogus": 1},
    3,
    [],
    True,
    {"method": "xcorr", "signal": "speed", "max_lag_s": math.inf},
]

RUNS: list[tuple[str, dict[str, Any]]] = [
    ("runs=[1,2,3]", {"runs": [1, 2, 3]}),
    ("runs=[1,1]", {"runs": [1, 1]}),
    ("runs=[2,2,-1]", {"runs": [2, 2, -1]}),
    ("runs=[-1]", {"runs": [-1]}),
    ("runs=[]", {"runs": []}),
    ("runs=[1.5]", {"runs": [1.5]}),
    ("runs=['1']", {"runs": ["1"]}),
    ("runs=[true]", {"runs": [True]}),
    ("runs=1", {"runs": 1}),
    ("run=2", {"run": 2}),
    ("run=2.0", {"run": 2.0}),
    ("run=true", {"run": True}),
    ("run+runs", {"run": 1, "runs": [1]}),
    ("runs=[7]", {"runs": [7]}),
    ("runs=[1,2,3,4,5]", {"runs": [1, 2, 3, 4, 5]}),
]

SEGMENTATIONS: list[Any] = [
    {"method": "auto"},
    {"method": "whole"},
    {"method": "windows"},
    {"method": "bogus"},
    {"method": "window"},
    {
        "windows": [
            {"run": 1, "start_s": 6, "end_s": 15},
            {"run": 2, "start_s": 20, "end_s": 30},
            {"run": 3, "start_s": 35, "end_s": 45},
        ]
    },
    {"windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {
        "windows": [
            {"run": 1, "start_s": 6, "end_s": 25},
            {"run": 2, "start_s": 20, "end_s": 30},
            {"run": 3, "start_s": 35, "end_s": 45},
        ]
    },
    {"windows": [{"run": 1, "start_s": 15, "end_s": 6}]},
    {"windows": [{"run": 1, "start_s": 6, "end_s": 15}, {"run": 1, "start_s": 16, "end_s": 18}]},
    {"windows": [{"run": 9, "start_s": 6, "end_s": 15}]},
    {"windows": [{"run": "1", "start_s": 6, "end_s": 15}]},
    {"windows": [{"run": 1, "start_s": "6", "end_s": 15}]},
    {"windows": [{"run": 1, "start": 6, "end_s": 15}]},
    {"windows": [{"start_s": 6, "end_s": 15}]},
    {"windows": [{"run": 1, "start_s": 6, "end_s": 15, "label": "x"}]},
    {"windows": [[1, 6, 15]]},
    {"windows": {"run": 1}},
    {"windows": []},
    {"method": "auto", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {
        "origin": "utc",
        "windows": [{"run": 1, "start": "2018-06-12T10:00:00Z", "end": "2018-06-12T10:00:10Z"}],
    },
    {
        "origin": "utc",
        "windows": [{"run": 1, "start": "2018-06-12T10:00:00+05:30", "end": "2018-06-12T10:00:10"}],
    },
    {"origin": "utc", "windows": [{"run": 1, "start": "noon", "end": "2018-06-12T10:00:10Z"}]},
    {
        "origin": "utc",
        "windows": [{"run": 1, "start": "2018-06-12T10:00:00+25:00", "end": "2018-06-12T10:00:10Z"}],
    },
    {"origin": "utc", "windows": [{"run": 1, "start": _dt.date(2018, 6, 12), "end": "2018-06-12T10:00:10Z"}]},
    {
        "origin": "utc",
        "windows": [
            {
                "run": 1,
                "start": _dt.datetime(2018, 6, 12, 10),
                "end": _dt.datetime(2018, 6, 12, 10, 0, 10, tzinfo=_dt.timezone(_dt.timedelta(hours=-3))),
            }
        ],
    },
    {"origin": "utc", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {"origin": "utc", "windows": [{"run": 1, "end": "2018-06-12T10:00:10Z"}]},
    {"origin": "file_start", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {"origin": "vehicle_start", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {"origin": "vehicle-start", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {"origin": "timeline", "windows": [{"run": 1, "start": "2018-06-12T10:00:00Z", "end_s": 15}]},
    {"events": "raw/events/ok.csv", "windows": [{"run": 1, "start_s": 6, "end_s": 15}]},
    {"event_label": "slalom"},
    {"method": "auto", "threshold_m_s2": 0},
    {"method": "auto", "threshold_m_s2": -1, "window_s": 0, "min_duration_s": "5", "min_speed_m_s": -1},
    {"method": "auto", "threshold_m_s2": 0.7, "window_s": 3, "min_duration_s": 4, "min_speed_m_s": 0},
    {"method": "auto", "treshold_m_s2": 0.7},
    "auto",
    [],
]

EVENT_SEGMENTATIONS: list[Any] = [
    *({"events": f"raw/events/{name}"} for name in EVENT_TABLES),
    *({"events": f"raw/events/{name}", "origin": "utc"} for name in ("utc.csv", "ok.csv", "empty.csv")),
    {"events": "raw/events/mixed.csv", "event_label": "^slalom"},
    {"events": "raw/events/mixed.csv", "event_label": "nothing matches"},
    {"events": "raw/events/mixed.csv", "event_label": "(unclosed"},
    {"events": "raw/events/mixed.csv", "event_label": 5},
    {"events": "raw/events/ok.csv", "event_label": ""},
    {"events": "raw/events/ok.csv", "method": "auto"},
    {"events": "raw/events/ok.csv", "method": "whole"},
    {"events": "raw/events/ok.csv", "origin": "vehicle_start"},
    {"events": "raw/events/missing.csv"},
    {"events": "raw/events"},
    {"events": "../events.csv"},
    {"events": ""},
    {"events": 5},
    {"events": {"file": "raw/events/custom.csv", "start": "t0", "end": "t1", "label": "name", "unit": "ms"}},
    {
        "events": {
            "file": "raw/events/custom.csv",
            "start": "t0",
            "end": "t1",
            "label": "name",
            "unit": "ms",
            "offset_s": -2.5,
        }
    },
    {"events": {"file": "raw/events/custom.csv", "start": "t0", "end": "t1"}},
    {"events": {"file": "raw/events/custom.csv", "start": "T0", "end": "t1", "label": "NAME", "unit": "min"}},
    {
        "events": {
            "file": "raw/events/custom.csv",
            "start": "t0",
            "end": "t1",
            "label": "name",
            "unit": "hours",
        }
    },
    {"events": {"file": "raw/events/custom.csv", "start": 1, "end": "t1", "label": "name"}},
    {"events": {"file": "raw/events/ok.csv", "offset_s": "1"}},
    {"events": {"file": "raw/events/ok.csv", "column": "x"}},
    {"events": {"start": "t0"}},
    {"events": {"file": "raw/events/utc.csv", "unit": "ms"}, "origin": "utc"},
    {"events": {"file": "raw/events/ok.csv", "offset_s": 1.0}, "origin": "utc"},
]

PATHS: list[Any] = [
    "raw/nowhere.csv",
    "../outside.csv",
    "raw/../../outside.csv",
    "raw/../raw/P01-hard/mtig.txt",
    "/nonexistent/abs.csv",
    "~/nonexistent_msdata_corpus.csv",
    "raw",
    "raw/empty_dir",
    "raw/bag_dir",
    "raw/broken_link",
    "raw/loop_a",
    "raw/good_link.txt",
    "raw/fifo",
    "/dev/null",
    "raw/utf16.csv",
    "raw/events/ok.csv",
    "   ",
    "",
    "raw/P01-hard/mtig.txt\n",
    "raw/P01-hard/MTIG.TXT",
]

RATINGS: list[Any] = [
    *(f"raw/ratings/{name}" for name in _ratings_tables()),
    {"file": "raw/ratings/ok.csv"},
    {"file": "raw/ratings/ok.csv", "sheet": 1},
    {"path": "raw/ratings/ok.csv"},
    {},
    "raw/ratings/missing.csv",
    "raw/ratings",
    5,
    ["raw/ratings/ok.csv"],
]

STILLS: list[Any] = [
    {"start_s": 0, "end_s": 4},
    {"start_s": 4, "end_s": 0},
    {"start_s": 0},
    {"start_s": 0, "end_s": 4, "label": "x"},
    {"start_s": "0", "end_s": 4},
    [0, 4],
    [[0, 1], [2, 3]],
    [[0, 1], [3, 2], {"start_s": 5, "end_s": 6}],
    [0],
    [0, 1, 2],
    [math.nan, 1],
    [],
    "0-4",
    5,
    [True, False],
]

ANALYSIS: list[tuple[str, Any]] = [
    ("roll_remove_mean", True),
    ("params", []),
    ("params", ["wada2018", ""]),
    ("params", ["wada2018", 3]),
    ("gia_source", "head"),
    ("head_roll_rms", "auto"),
    ("head_roll_rms", "absolut"),
    ("msi_quantity", "slalom_mean"),
    ("msi_quantity", "drive_peak"),
    ("msi_quantity", "slalom"),
    ("xcorr_max_lag_s", "quarter_period"),
    ("xcorr_max_lag_s", "quarter-period"),
    ("xcorr_max_lag_s", 0),
    ("xcorr_max_lag_s", -1.0),
    ("xcorr_max_lag_s", math.inf),
    ("xcorr_max_lag_s", True),
    ("rate_hz", 0),
    ("rate_hz", -5),
    ("max_gap_s", -0.1),
    ("max_gap_s", 0),
    ("msi_rest_s", -1),
    ("misc_params", []),
    ("misc_params", ["a", 1]),
    ("fit_misc", "yes"),
    ("fit_misc_by", "drive"),
    ("fit_misc_free", []),
    ("fit_misc_free", ["b", "Q"]),
    ("fit_misc_bounds", {"b": [2, 1]}),
    ("fit_misc_bounds", {"b": [1, math.inf]}),
    ("fit_misc_bounds", {"b": [1]}),
    ("fit_misc_bounds", {"b": "1-2", "K": [True, 3]}),
    ("fit_misc_bounds", [1, 2]),
    ("drive_start", "first-still"),
    ("slalom_taper_s", "hann"),
    ("slalom_taper_s", "hanning"),
    ("slalom_taper_s", 0),
    ("slalom_taper_s", -2),
    ("slalom_taper_s", 1.5),
    ("stats_unsound", "drop"),
    ("role_pairing", "role"),
]

SESSION_TABLE: list[tuple[str, Any]] = [
    ("date", "2018-06-12"),
    ("date", "2018-13-12"),
    ("date", "12.06.2018"),
    ("date", _dt.datetime(2018, 6, 12, 10, tzinfo=_dt.UTC)),
    ("date", _dt.datetime(2018, 6, 12, 10)),
    ("date", _dt.time(10, 0)),
    ("name", "with space"),
    ("name", "ok.name-1_2"),
    ("name", "ümlaut"),
    ("metadata", {"a": [1, 2], "b": {"c": 1}, "d": _dt.datetime(2018, 6, 12, 10, tzinfo=_dt.UTC)}),
    ("recordings", "raw"),
    ("recordings", ".."),
    ("recordings", ""),
    ("recordings", 5),
    ("recordings", "~/elsewhere"),
]


def semantic_cases(base: str, data: Manifest) -> Iterator[Case]:
    """The domain's own mistakes, at the places of ``data`` where they can be made."""
    yield from _sensor_cases(base, data)
    yield from _drive_cases(base, data)
    yield from _top_cases(base, data)


def _sensor_cases(base: str, data: Manifest) -> Iterator[Case]:
    seen: set[str] = set()
    for i, s in enumerate(data.get("sensors", [])):
        if s.get("kind") in seen:
            continue
        seen.add(s.get("kind"))
        for j, m in enumerate(MOUNTINGS):
            yield Case(f"{base}:sensors[{i}].mounting:{j}", _with(data, ("sensors", i, "mounting"), m))
        for j, c in enumerate(CLOCKS):
            yield Case(f"{base}:sensors[{i}].clock:{j}", _with(data, ("sensors", i, "clock"), c))
        for key, vals in (
            ("kind", ["vehicle_imu", "head_orientation", "head_acc", "head", "vehicle-imu"]),
            ("format", ["xsens", "columns", "rosbag", "mcap", "csv", "parquet", "xsense", "COLUMNS", "nope"]),
            ("reference_frame", ["ENU", "NED", "NWU", "ZUP", "enu", "XYZ"]),
            ("sensor_axes", ["FLU", "FRD", "flu", "RFU"]),
            ("vector_frame", ["sensor", "earth", "world"]),
            ("rate_hz", [100, 0, -1, "100"]),
            ("stream", ["/imu", ""]),
            (
                "options",
                [
                    {"preset": "intersense_ic3"},
                    {"presett": "x"},
                    {"columns": "raw/maps/doc.toml"},
                    {"delimiter": ";"},
                ],
            ),
            ("id", ["with space", "ümlaut", "a/b", ""]),
        ):
            for v in vals:
                yield Case(f"{base}:sensors[{i}].{key}={v!r}", _with(data, ("sensors", i, key), v))


def _entries(data: Manifest) -> Iterator[tuple[tuple[Key, ...], dict[str, Any]]]:
    """The stream entries of the first two drives (a role given as a list: its first two entries)."""
    for i, d in enumerate(data.get("drives", [])[:2]):
        if isinstance(d.get("vehicle_imu"), dict):
            yield ("drives", i, "vehicle_imu"), d["vehicle_imu"]
        elif isinstance(d.get("vehicle_imu"), list):
            for j, e in enumerate(d["vehicle_imu"][:2]):
                yield ("drives", i, "vehicle_imu", j), e
        for kind in ("head_orientation", "head_acc"):
            for role, e in d.get(kind, {}).items():
                if isinstance(e, dict):
                    yield ("drives", i, kind, role), e
                elif isinstance(e, list):
                    for j, x in enumerate(e[:2]):
                        yield ("drives", i, kind, role, j), x


def _drive_cases(base: str, data: Manifest) -> Iterator[Case]:
    for path, _entry in _entries(data):
        lab = f"{base}:{_label(path)}"
        for j, p in enumerate(PATHS):
            yield Case(f"{lab}.file:{j}", _with(data, (*path, "file"), p))
        for j, m in enumerate(MOUNTINGS[::3]):
            yield Case(f"{lab}.mounting:{j}", _with(data, (*path, "mounting"), m))
        for j, c in enumerate(CLOCKS[::2]):
            yield Case(f"{lab}.clock:{j}", _with(data, (*path, "clock"), c))
        for q in (["acc"], ["acc", "gyr"], ["speed"], [], ["acc", 1], "acc"):
            yield Case(f"{lab}.quantities={q!r}", _with(data, (*path, "quantities"), q))
        for j, o in enumerate({"columns": f"raw/maps/{n}"} for n in COLUMN_MAPS):
            yield Case(f"{lab}.options.columns:{j}", _with(data, (*path, "options"), o))
        for o in (
            {"preset": "sensorlog"},
            {"preset": "nope"},
            {"columns": "raw/maps"},
            {"columns": "raw/maps/missing.toml"},
            {"bogus": 1},
            {"columns": {"time": "t"}},
        ):
            yield Case(f"{lab}.options={o!r}", _with(data, (*path, "options"), o))
        for sid in ("nope", "mtig", "ic3_driver", "waa_driver", "iphone", 5):
            yield Case(f"{lab}.sensor={sid!r}", _with(data, (*path, "sensor"), sid))
        for fmt in ("rosbag", "mcap", "xsense", "columns", 3):
            yield Case(f"{lab}.format={fmt!r}", _with(data, (*path, "format"), fmt))
    for i, d in enumerate(data.get("drives", [])[:3]):
        yield from _one_drive_cases(base, data, i, d)


def _one_drive_cases(base: str, data: Manifest, i: int, d: dict[str, Any]) -> Iterator[Case]:
    lab = f"{base}:drives[{i}]"
    for name, keys in RUNS:
        new = {k: v for k, v in d.items() if k not in ("run", "runs")} | keys
        yield Case(f"{lab}:{name}", _with(data, ("drives", i), new))
    for j, s in enumerate(SEGMENTATIONS + EVENT_SEGMENTATIONS):
        yield Case(f"{lab}.segmentation:{j}", _with(data, ("drives", i, "segmentation"), s))
    for j, s in enumerate(STILLS):
        yield Case(f"{lab}.still:{j}", _with(data, ("drives", i, "still"), s))
    for j, r in enumerate(RATINGS):
        yield Case(f"{lab}.ratings:{j}", _with(data, ("drives", i, "ratings"), r))
    people = [p["id"] for p in data.get("participants", [])]
    for role in ("driver", "passenger"):
        for pid in ("P99", "P0l", people[0] if people else "P01", 3):
            yield Case(f"{lab}.{role}={pid!r}", _with(data, ("drives", i, role), pid))
        if role in d:
            yield Case(f"{lab}:-{role}", _without(data, ("drives", i, role)))
    yield Case(
        f"{lab}:-driver-passenger",
        _without(_without(data, ("drives", i, "driver")), ("drives", i, "passenger"))
        if "driver" in d and "passenger" in d
        else data,
    )
    for kind in ("head_orientation", "head_acc"):
        for v in ("vehicle", {"driver": "vehicle"}, {"drivr": {}}, {"driver": []}, {"driver": "x"}, [], {}):
            yield Case(f"{lab}.{kind}={v!r}", _with(data, ("drives", i, kind), v))
        tab = d.get(kind)
        if isinstance(tab, dict) and "driver" in tab and "passenger" in tab:
            yield Case(
                f"{lab}.{kind}:same-file",
                _with(data, ("drives", i, kind, "passenger"), copy.deepcopy(tab["driver"])),
            )
    ids = [x.get("id") for x in data.get("drives", [])]
    for after, gap in (
        ("nope", 5.0),
        (d.get("id"), 5.0),
        (ids[-1], 5.0),
        (ids[0], -1.0),
        (ids[0], None),
        (None, 3.0),
        (ids[0], "5"),
    ):
        new = {k: v for k, v in d.items() if k not in ("after", "gap_before_s")}
        new |= ({"after": after} if after is not None else {}) | (
            {"gap_before_s": gap} if gap is not None else {}
        )
        yield Case(f"{lab}:after={after!r},gap={gap!r}", _with(data, ("drives", i), new))
    for cond in ("", "  ", "mild", 1):
        yield Case(f"{lab}.condition={cond!r}", _with(data, ("drives", i, "condition"), cond))


def _top_cases(base: str, data: Manifest) -> Iterator[Case]:
    for key, val in ANALYSIS:
        analysis = dict(data.get("analysis", {})) | {key: val}
        yield Case(f"{base}:analysis.{key}={val!r}", _with(data, ("analysis",), analysis))
    for key, val in SESSION_TABLE:
        yield Case(f"{base}:session.{key}={val!r}", _with(data, ("session", key), val))
    for key in ("sensors", "participants", "drives"):
        entries = data.get(key, [])
        if entries:
            yield Case(f"{base}:{key}:dup-id", _with(data, (key,), [*entries, copy.deepcopy(entries[0])]))
            yield Case(f"{base}:{key}:only-first", _with(data, (key,), entries[:1]))
            yield Case(f"{base}:{key}:reversed", _with(data, (key,), entries[::-1]))
        yield Case(f"{base}:{key}=table", _with(data, (key,), {"id": "x"}))
    for schema in (2, 0, "1", 1.0):
        yield Case(f"{base}:schema={schema!r}", _with(data, ("schema",), schema))
    if data.get("participants"):
        extra = {"id": "P77", "tags": ["a"], "group": {"x": 1}}
        yield Case(
            f"{base}:participants:+unused", _with(data, ("participants",), [*data["participants"], extra])
        )
    drives = data.get("drives", [])
    if len(drives) >= 2:
        twins = copy.deepcopy(drives[:2])
        twins[1]["condition"], twins[1]["runs"] = (
            twins[0]["condition"],
            twins[0].get("runs", [twins[0].get("run")]),
        )
        for k in ("driver", "passenger", "after", "gap_before_s"):
            twins[1].pop(k, None)
        twins[1] |= {k: twins[0][k] for k in ("driver", "passenger") if k in twins[0]}
        yield Case(f"{base}:drives:duplicate-runs", _with(data, ("drives",), [*twins, *drives[2:]]))
        loop = copy.deepcopy(drives)
        loop[0] |= {"after": loop[-1]["id"], "gap_before_s": 1.0}
        loop[-1] |= {"after": loop[0]["id"], "gap_before_s": 1.0}
        yield Case(f"{base}:drives:after-loop", _with(data, ("drives",), loop))


TEXT_CASES: list[tuple[str, bytes]] = [
    ("empty", b""),
    ("not-toml", b"[session\nname = 'x'\n"),
    ("duplicate-key", b"[session]\nname = 'a'\nname = 'b'\n"),
    ("bad-value", b"schema = one\n"),
    ("utf16", "[session]\nname = 'x'\n".encode("utf-16")),
    ("latin1", "[session]\nname = 'caf\xe9'\n".encode("latin-1")),
    ("bom", "\ufeff[session]\nname = 'x'\n".encode()),
    ("deep-array", b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n"),
    ("deep-table", b"x = " + b"{a = " * 3000 + b"1" + b"}" * 3000 + b"\n"),
    ("nul", b"[session]\nname = 'x\x00'\n"),
    ("top-array", b"sensors = 5\n"),
    ("only-session", b"[session]\nname = 'x'\n"),
]
"""Manifests given as text (a case with neither table nor text: no manifest in the folder)."""


def cases() -> Iterator[Case]:
    """Every case, in a fixed order."""
    for base, make in BASES.items():
        data = make()
        yield from generic_cases(base, data)
        yield from semantic_cases(base, data)
    for name, text in TEXT_CASES:
        yield Case(f"text:{name}", text=text)
    yield Case("text:no-manifest")


# ====================================================================== running
def outcome(case: Case, root: Path) -> str:
    """What the loader says of ``case``, with ``root`` written ``<ROOT>``."""
    from msdata.errors import ManifestError
    from msdata.session import load_session

    manifest = root / "session.toml"
    if case.text is None and case.data is None:
        manifest.unlink(missing_ok=True)
    else:
        text = case.text if case.text is not None else toml_document(case.data or {}).encode("utf-8")
        manifest.write_bytes(text)
    try:
        session = load_session(root)
    except ManifestError as err:
        result = "error\n" + str(err)
    except Exception as err:  # a crash is an outcome of the corpus
        result = f"crash\n{type(err).__name__}: {err}"
    else:
        shown = repr(session).replace(str(root), "<ROOT>")
        result = "ok " + hashlib.sha256(shown.encode("utf-8")).hexdigest()[:20]
    return result.replace(str(root), "<ROOT>")


def run(every: int = 1, root: Path | None = None) -> dict[str, str]:
    """The outcome of every ``every``-th case (in a fresh fixture folder when ``root`` is ``None``)."""
    if root is None:
        with tempfile.TemporaryDirectory(prefix="msdata-corpus-") as tmp:
            return run(every, Path(tmp))
    build_fixture(root)
    out: dict[str, str] = {}
    for n, case in enumerate(cases()):
        if n % every == 0:
            name = case.name if case.name not in out else f"{case.name}#{n}"
            out[name] = outcome(case, root)
    return out


def compare(before: dict[str, str], after: dict[str, str]) -> list[str]:
    """Lines describing every case whose outcome differs (or that only one side has)."""
    diff = []
    for name in sorted(set(before) | set(after)):
        if before.get(name) != after.get(name):
            diff.append(f"{name}:\n  before: {before.get(name)!r}\n  after:  {after.get(name)!r}")
    return diff


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", help="JSON file to write the outcomes to")
    ap.add_argument("--every", type=int, default=1, help="run every N-th case only")
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="compare two outcome files")
    args = ap.parse_args(argv)
    if args.compare:
        before, after = (json.loads(Path(p).read_text(encoding="utf-8")) for p in args.compare)
        diff = compare(before, after)
        same = len(set(before) | set(after)) - len(diff)
        print(f"{len(before)} cases before, {len(after)} after, {same} identical, {len(diff)} differ")
        print("\n".join(diff[:20]))
        return 1 if diff else 0
    out = run(args.every)
    kinds: dict[str, int] = {}
    for v in out.values():
        k = v.split(None, 1)[0]
        kinds[k] = kinds.get(k, 0) + 1
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=0, ensure_ascii=False), encoding="utf-8")
    print(f"{len(out)} cases: " + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
