"""Ratings tables (msdata.ratings) and their place in the manifest: every problem named with file, line,
field, expected and found; clock times against datetime; the files among the session's inputs."""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path
from typing import Any

import pytest

from msdata.errors import ManifestError
from msdata.ratings import parse_clock_time, read_ratings
from msdata.session import parse_manifest

PEOPLE = {"P1", "P2"}


def _write(tmp_path: Path, text: str, name: str = "r.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_reads_vehicle_times_and_notes(tmp_path: Path) -> None:
    p = _write(tmp_path, 'participant,time_s,misc,note\nP1,0,0,\nP2,60.5,2,"queasy, a bit"\n\nP1,120,1.5,\n')
    spec, problems = read_ratings(p, known=PEOPLE | {"P3"}, people=PEOPLE)
    assert problems == [] and spec is not None
    assert spec.time == "time_s" and spec.path == p.resolve()
    assert [(r.line, r.participant, r.time_s, r.misc, r.note) for r in spec.rows] == [
        (2, "P1", 0.0, 0.0, ""),
        (3, "P2", 60.5, 2.0, "queasy, a bit"),
        (5, "P1", 120.0, 1.5, ""),
    ]


def test_clock_times_against_datetime(tmp_path: Path) -> None:
    p = _write(tmp_path, "\ufeffclock_time,participant,misc\n2018-06-12T09:03:00.25+02:00,P1,3\n")
    spec, problems = read_ratings(p, known=PEOPLE, people=PEOPLE)
    assert problems == [] and spec is not None
    want = dt.datetime(2018, 6, 12, 7, 3, 0, 250000, tzinfo=dt.UTC)
    r = spec.rows[0]
    assert r.clock_ns == round(want.timestamp() * 1e6) * 1000 and r.time_s is None
    assert r.clock_time == "2018-06-12T09:03:00.25+02:00"
    assert (
        parse_clock_time("2018-06-12T07:03:00Z")
        == int(dt.datetime(2018, 6, 12, 7, 3, tzinfo=dt.UTC).timestamp()) * 10**9
    )


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (
            "participant,time_s,misc\nP1,10,11\n",
            r"r.csv line 2, field 'misc': expected a MISC rating, a number in \[0, 10\], found '11'",
        ),
        ("participant,time_s,misc\nP1,10,-1\n", r"line 2, field 'misc'.*found '-1'"),
        ("participant,time_s,misc\nP1,10,bad\n", r"line 2, field 'misc'.*found 'bad'"),
        (
            "participant,time_s,misc\nP9,10,1\n",
            r"line 2, field 'participant': expected a participant of the session, found 'P9'",
        ),
        (
            "participant,time_s,misc\nP3,10,1\n",
            r"line 2, field 'participant': expected the drive's driver or passenger \(P1, P2\), found 'P3'",
        ),
        (
            "participant,time_s,misc\nP1,soon,1\n",
            r"line 2, field 'time_s': expected a time in seconds, found 'soon'",
        ),
        ("participant,time_s,misc\nP1,nan,1\n", r"field 'time_s'.*found 'nan'"),
        (
            "participant,clock_time,misc\nP1,2018-06-12T07:03:00,1\n",
            r"'clock_time': expected an ISO 8601 date-time with a UTC offset.*found '2018-06-12T07:03:00'",
        ),
        ("participant,misc\nP1,1\n", r"line 1: expected exactly one time column.*found none"),
        (
            "participant,time_s,clock_time,misc\nP1,1,2018-06-12T07:03:00Z,1\n",
            r"expected exactly one time column.*\['time_s', 'clock_time'\]",
        ),
        ("participant,time_s,misk\nP1,1,1\n", r"line 1: unknown column 'misk' \(did you mean 'misc'\?\)"),
        (
            "participant,time_s,misc\nP1,10,1\nP1,10,2\n",
            r"line 3: duplicate rating of 'P1' at time_s '10' \(first on line 2\)",
        ),
        ("participant,time_s,misc\nP1,10,1,extra\n", r"line 2: expected 3 fields, found 4"),
        ("", r"empty ratings table"),
        ("participant,time_s,misc\n", r"no ratings"),
    ],
    ids=[
        "above-10",
        "negative",
        "not-a-number",
        "unknown-participant",
        "not-in-drive",
        "bad-time",
        "nan-time",
        "clock-no-offset",
        "no-time-column",
        "two-time-columns",
        "unknown-column",
        "duplicate",
        "extra-field",
        "empty",
        "header-only",
    ],
)
def test_every_bad_row_is_named(tmp_path: Path, text: str, pattern: str) -> None:
    spec, problems = read_ratings(_write(tmp_path, text), known=PEOPLE | {"P3"}, people=PEOPLE)
    assert spec is None
    assert any(re.search(pattern, m) for m in problems), problems


def test_all_problems_of_a_file_at_once(tmp_path: Path) -> None:
    p = _write(tmp_path, "participant,time_s,misc\nP1,10,12\nP9,x,1\nP2,30,3\n")
    _, problems = read_ratings(p, known=PEOPLE, people=PEOPLE)
    assert len(problems) == 3
    assert [m.split(",")[0] for m in problems] == ["r.csv line 2", "r.csv line 3", "r.csv line 3"]


# ---------------------------------------------------------------------------------- the manifest


def _manifest(ratings: Any) -> dict[str, Any]:
    return {
        "session": {"name": "s1"},
        "analysis": {"fit_misc": True, "fit_misc_by": "role", "fit_misc_bounds": {"b": [0.1, 5.0]}},
        "sensors": [{"id": "veh", "kind": "vehicle_imu"}, {"id": "ic3", "kind": "head_orientation"}],
        "participants": [{"id": "P1"}, {"id": "P2"}],
        "drives": [
            {
                "id": "d1",
                "condition": "mild",
                "runs": [1],
                "driver": "P1",
                "passenger": "P2",
                "vehicle_imu": {"sensor": "veh", "file": "v.txt"},
                "head_orientation": {"driver": {"sensor": "ic3", "file": "h.txt"}},
                "ratings": ratings,
            }
        ],
    }


def test_manifest_reads_the_ratings_and_lists_the_file(tmp_path: Path) -> None:
    for f in ("v.txt", "h.txt"):
        (tmp_path / f).write_text("x")
    _write(tmp_path, "participant,time_s,misc\nP1,10,1\nP2,10,0\n", "ratings.csv")
    for form in ("ratings.csv", {"file": "ratings.csv"}):
        s = parse_manifest(_manifest(form), tmp_path)
        d = s.drives["d1"]
        assert d.ratings is not None and [r.participant for r in d.ratings.rows] == ["P1", "P2"]
        assert (tmp_path / "ratings.csv").resolve() in s.input_files()
        assert s.has_ratings
        a = s.analysis
        assert a.fit_misc and a.fit_misc_by == "role" and a.fit_misc_bounds == {"b": (0.1, 5.0)}
        assert a.fit_misc_free == ("b", "K", "beta1", "beta2") and a.misc_params is None
        assert s.to_dict()["drives"]["d1"]["ratings"]["rows"][0]["misc"] == 1.0  # in the cache key


def test_manifest_lists_every_ratings_problem(tmp_path: Path) -> None:
    for f in ("v.txt", "h.txt"):
        (tmp_path / f).write_text("x")
    _write(tmp_path, "participant,time_s,misc\nP1,10,15\nP7,20,1\n", "ratings.csv")
    data = _manifest("ratings.csv")
    data["analysis"] = {"fit_misc_by": "everyone", "fit_misc_bounds": {"K": [5.0, 1.0]}}
    with pytest.raises(ManifestError) as err:
        parse_manifest(data, tmp_path)
    text = "\n".join(err.value.problems)
    assert "drive 'd1', ratings: ratings.csv line 2, field 'misc'" in text
    assert (
        "ratings.csv line 3, field 'participant': expected a participant of the session, found 'P7'" in text
    )
    assert "key 'fit_misc_by': expected one of 'participant' / 'role', found 'everyone'" in text
    assert "fit_misc_bounds.K: expected [lower, upper] with lower < upper" in text


def test_manifest_missing_ratings_file(tmp_path: Path) -> None:
    for f in ("v.txt", "h.txt"):
        (tmp_path / f).write_text("x")
    with pytest.raises(ManifestError) as err:
        parse_manifest(_manifest({"file": "nope.csv", "sheet": 1}), tmp_path)
    text = "\n".join(err.value.problems)
    assert "file not found: 'nope.csv'" in text and "unknown key 'sheet'" in text
