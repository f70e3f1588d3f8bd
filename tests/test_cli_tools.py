"""``msdata plot`` and ``msdata init`` end to end: the figure of a recording and of a session's drive
(runs and still periods from the pipeline's stages), and a proposed manifest that ``msdata run``
accepts once the participants are filled in."""

from __future__ import annotations

import re
import shutil
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from msdata.cli import _register, app
from msdata.pipeline.overview import overview_drive
from msdata.runner import sample_session_path
from msdata.session import load_session

pypdf = pytest.importorskip("pypdf")

SAMPLE = sample_session_path()
_register()


def invoke(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, list(args))
    return res.exit_code, res.output


def windows(output: str) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in re.findall(r"run \d+: ([\d.]+) - ([\d.]+) s", output)]


# ---------------------------------------------------------------------- plot
@pytest.fixture(scope="module")
def session_runs() -> list[tuple[int, float, float]]:
    return overview_drive(load_session(SAMPLE), "P01-mild").runs


def test_plot_a_recording_finds_the_sessions_runs(tmp_path: Path, session_runs: list) -> None:
    out = tmp_path / "mtig.png"
    code, text = invoke("plot", str(SAMPLE / "raw" / "P01-mild" / "mtig.txt"), "--out", str(out))
    assert code == 0, text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    found = windows(text)
    # the recording alone (mounting estimated) gives the runs the session's manifest gives
    assert len(found) == len(session_runs) == 3
    for (a, b), (_, sa, sb) in zip(found, session_runs, strict=True):
        assert abs(a - sa) < 0.5 and abs(b - sb) < 0.5
    assert "still:" in text


def test_plot_a_session_drive_as_pdf(tmp_path: Path) -> None:
    out = tmp_path / "drive.pdf"
    code, text = invoke("plot", str(SAMPLE), "--drive", "P02-hard-run1", "--out", str(out))
    assert code == 0, text
    reader = pypdf.PdfReader(str(out))
    assert len(reader.pages) == 1
    page = reader.pages[0]
    assert (round(float(page.mediabox.width)), round(float(page.mediabox.height))) == (595, 842)
    content = re.sub(r"\s+", " ", page.extract_text())
    ov = overview_drive(load_session(SAMPLE), "P02-hard-run1")
    assert len(ov.runs) == 1
    _, a, b = ov.runs[0]
    assert f"run 1: {a:.2f}-{b:.2f} s" in content  # the caption gives the window to copy
    for label in ("lateral acc. a_y", "yaw rate", "vehicle roll", "head roll", "+ = left", "still periods"):
        assert label in content, label


def test_plot_errors_are_usage_errors(tmp_path: Path) -> None:
    code, text = invoke("plot", str(SAMPLE), "--drive", "nope", "--out", str(tmp_path / "x.png"))
    assert code == 2 and "P01-mild" in text and "Traceback" not in text
    code, text = invoke("plot", str(SAMPLE), "--out", str(tmp_path / "x.svg"))
    assert code == 2 and ".png or .pdf" in text
    code, text = invoke("plot", str(tmp_path / "missing.bag"))
    assert code == 2 and "Traceback" not in text


# ---------------------------------------------------------------------- init
WHO = {"P01-mild": ("P01", "P02"), "P02-mild": ("P02", "P03")}


def fill_in(text: str) -> str:
    """What the user does: name who drove and rode each drive, and list the participants."""
    blocks = text.split("[[drives]]")
    out = [blocks[0]]
    for b in blocks[1:]:
        did = re.search(r'^id = "([^"]+)"', b, re.M).group(1)  # type: ignore[union-attr]
        driver, passenger = WHO[did]
        filled = re.sub(r'^driver = "\?"', f'driver = "{driver}"', b, flags=re.M)
        out.append(re.sub(r'^passenger = "\?"', f'passenger = "{passenger}"', filled, flags=re.M))
    people = "".join(f'\n[[participants]]\nid = "{p}"\n' for p in ("P01", "P02", "P03"))
    return "[[drives]]".join(out) + people


@pytest.fixture
def recordings(tmp_path: Path) -> Path:
    root = tmp_path / "study"
    for d in WHO:
        shutil.copytree(SAMPLE / "raw" / d, root / "raw" / d)
    return root


def test_init_proposes_a_manifest_that_runs_once_filled_in(recordings: Path, tmp_path: Path) -> None:
    code, text = invoke("init", str(recordings))
    assert code == 0, text
    manifest = recordings / "session.toml"
    proposed = manifest.read_text(encoding="utf-8")
    data = tomllib.loads(proposed)  # valid TOML, comments and all
    assert {d["id"] for d in data["drives"]} == set(WHO)
    assert all(d["runs"] == [1, 2, 3] for d in data["drives"])  # detected by the pipeline
    kinds = {s["kind"] for s in data["sensors"]}
    assert kinds == {"vehicle_imu", "head_orientation", "head_acc"}
    assert {s["format"] for s in data["sensors"]} == {"xsens", "columns"}
    assert proposed.count("CONFIRM") >= 10 and "FILL IN" in proposed
    # not runnable as proposed: the participants are the user's to fill in
    code, text = invoke("run", str(recordings), "--no-reports", "--out", str(tmp_path / "o0"))
    assert code == 2 and "participant" in text
    manifest.write_text(fill_in(proposed), encoding="utf-8")
    code, text = invoke("run", str(recordings), "--no-reports", "-q", "--out", str(tmp_path / "o"))
    assert code in (0, 1), text
    metrics = pd.read_parquet(tmp_path / "o" / "metrics.parquet")
    assert len(metrics) == 2 * 3 * 2  # drives × runs × roles
    assert metrics["rms_head_roll_deg"].notna().all()
    assert set(metrics["participant"]) == {"P01", "P02", "P03"}


def test_init_refuses_to_overwrite_and_needs_recordings(recordings: Path, tmp_path: Path) -> None:
    (recordings / "session.toml").write_text("# mine\n", encoding="utf-8")
    code, text = invoke("init", str(recordings), "--no-detect-runs")
    assert code == 2 and "--force" in text
    assert (recordings / "session.toml").read_text(encoding="utf-8") == "# mine\n"
    code, text = invoke("init", str(recordings), "--force", "--no-detect-runs")
    assert code == 0 and "CONFIRM" in (recordings / "session.toml").read_text(encoding="utf-8")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    code, text = invoke("init", str(empty))
    assert code == 2 and "no vehicle IMU" in text


def test_run_on_a_recording_says_what_to_do() -> None:
    code, text = invoke("run", str(SAMPLE / "raw" / "P01-mild" / "mtig.txt"))
    assert code == 2 and "not a session" in text and "msdata init" in text and "TOML" not in text


def test_the_proposed_manifest_counts_runs_in_words(recordings: Path) -> None:
    from msdata.template import propose_manifest

    text = propose_manifest(recordings, runs={"P01-mild": 1, "P02-mild": 3})
    assert "CONFIRM: 1 run detected" in text and "CONFIRM: 3 runs detected" in text
    assert "1 runs" not in text


def test_run_from_inside_a_session_analyses_that_session(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``msdata run`` in a sub-folder of a session analysed the bundled sample and wrote ``msdata-out/``
    into the recordings folder; it takes the nearest parent's session.toml and writes beside it."""
    from sessions import make_session

    root = make_session(tmp_path / "study", ["P01-mild"])
    inside = root / "raw" / "P01-mild"
    before = sorted(p.name for p in inside.iterdir())
    monkeypatch.chdir(inside)
    code, text = invoke("run", "--no-reports", "-q")
    assert code == 0, text
    first = text.splitlines()[0]
    assert "../../session.toml" in first and str(root / "session.toml") in first
    assert sorted(p.name for p in inside.iterdir()) == before  # nothing written among the recordings
    name = tomllib.loads((root / "session.toml").read_text(encoding="utf-8"))["session"]["name"]
    assert (root / "msdata-out" / name / "metrics.csv").is_file()


ODD = {  # recording folders (and one file) named with quotes, backslashes, spaces, non-ASCII, controls
    'P01-mild "take 2" \\ b': "waa 'é' \\driver\".csv",
    "P02-mild été ü 東京 \\\\srv\tnew\nline": None,
}


def test_init_escapes_paths_with_quotes_backslashes_and_non_ascii(tmp_path: Path) -> None:
    """A recording folder named with ``"`` or ``\\`` broke the TOML msdata init wrote (f-strings): every
    path now reads back from the manifest exactly, and the filled-in manifest loads as a session."""
    root = tmp_path / "study"
    for folder, waa in ODD.items():
        shutil.copytree(SAMPLE / "raw" / "P01-mild", root / "raw" / folder)
        (root / "raw" / folder / "ratings.csv").unlink()
        if waa:
            for suffix in ("", ".columns.toml"):
                (root / "raw" / folder / f"waa_driver.csv{suffix}").rename(
                    root / "raw" / folder / f"{waa}{suffix}"
                )
    expected = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.suffix in (".txt", ".csv")}
    assert any('"' in f and "\\" in f and "é" in f and " " in f for f in expected)
    code, text = invoke("init", str(root), "--no-detect-runs")
    assert code == 0, text
    proposed = (root / "session.toml").read_text(encoding="utf-8")
    data = tomllib.loads(proposed)
    assert {e["file"] for d in data["drives"] for e in _entries(d)} == expected
    assert proposed.count("CONFIRM") >= 10 and "FILL IN" in proposed  # the comments are kept
    n = iter(range(100))  # the user's part: a driver and a passenger per drive, and the participants
    filled = re.sub(r'^(driver|passenger) = "\?"', lambda m: f'{m[1]} = "P{next(n)}"', proposed, flags=re.M)
    people = "".join(f'\n[[participants]]\nid = "P{i}"\n' for i in range(next(n)))
    (root / "session.toml").write_text(filled + people, encoding="utf-8")
    session = load_session(root)
    paths = {
        s.path
        for d in session.drives.values()
        for s in (d.vehicle_imu, *d.head_acc.values(), *d.head_orientation.values())
    }
    assert paths == {root / f for f in expected}


def _entries(drive: dict) -> list[dict]:  # type: ignore[type-arg]
    out = [drive["vehicle_imu"]]
    for kind in ("head_orientation", "head_acc"):
        out += list(drive.get(kind, {}).values())
    return out


def test_the_figure_never_fails_for_lack_of_signals_and_says_what_is_missing(tmp_path: Path) -> None:
    """No valid sample at all (earth-axis data nothing could rotate) used to divide by zero rows; now
    the page says so. A recording without a speed channel or heads names the panels it leaves out."""
    import numpy as np
    import pandas as pd
    from pypdf import PdfReader

    from msdata.report import missing_panels, write_recording_figure
    from msdata.schema import OVERVIEW_COLUMNS, VEHICLE_ACC_Y_M_S2, VEHICLE_YAW_RATE_DEG_S

    t = np.arange(0.0, 60.0, 0.1)
    empty = pd.DataFrame({"t_s": t} | {c: np.full(t.size, np.nan) for c in OVERVIEW_COLUMNS if c != "t_s"})
    assert missing_panels(empty) == ["a_y", "yaw rate", "speed", "vehicle roll", "head roll"]
    path = write_recording_figure(tmp_path / "empty.pdf", empty, [], [], title="nothing")
    text = " ".join(PdfReader(path).pages[0].extract_text().split())  # caption lines joined
    assert "Nothing to draw" in text and "a_y, yaw rate, speed, vehicle roll, head roll" in text
    some = empty.copy()
    some[VEHICLE_ACC_Y_M_S2] = np.sin(t)
    some[VEHICLE_YAW_RATE_DEG_S] = np.cos(t)
    assert missing_panels(some) == ["speed", "vehicle roll", "head roll"]
    page = PdfReader(write_recording_figure(tmp_path / "some.pdf", some, [], [], title="t")).pages[0]
    text = " ".join(page.extract_text().split())
    assert "Not drawn, no valid sample: speed, vehicle roll, head roll" in text
