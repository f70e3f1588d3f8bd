"""The drive cache is data, not code, and serves only what it verifies (msdata.cache; issue 26, item 1).

Each case tampers with the cache of a finished run and runs again: the entry is not used (an info
finding ``cache_entry_rejected`` says why), the drive is recomputed, and the outputs equal a fresh run's.
"""

from __future__ import annotations

import hashlib
import pickle
import shutil
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from sessions import make_session

from msdata.cache import Entry, decode_drive, encode_drive, load_entry, save_entry
from msdata.runner import RunConfig, run_session

DRIVES = ["P01-mild", "P02-mild"]


class _Payload:
    """Unpickling this creates the file ``marker``: proof that the pickle was loaded."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path(self.marker).touch, ())


@pytest.fixture(scope="module")
def first(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, pd.DataFrame]:
    root = make_session(tmp_path_factory.mktemp("cache") / "s", DRIVES)
    out = root.parent / "out"
    _run(root, out)
    return root, out, pd.read_csv(out / "metrics.csv")


def _run(root: Path, out: Path) -> Any:
    return run_session(RunConfig(session=root, out_dir=out, reports=False, command_line=("msdata", "run")))


def _again(first: tuple[Path, Path, pd.DataFrame], tmp_path: Path, tamper: Any) -> tuple[Any, pd.DataFrame]:
    """A copy of the first run's output folder, tampered with, run again."""
    root, out, _ = first
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    tamper(copy / ".cache")
    (copy / "metrics.csv").unlink()  # an output missing: the run reads the cache (no "unchanged" shortcut)
    outcome = _run(root, copy)
    return outcome, pd.read_csv(copy / "findings.csv")


def _entries(cache: Path) -> dict[str, Path]:
    return {
        p.name.split("-")[0] + "-" + "-".join(p.name.split("-")[1:3]): p for p in cache.glob("drive-*.zip")
    }


def test_entries_are_zip_files_of_tables_and_json(first: tuple[Path, Path, pd.DataFrame]) -> None:
    _, out, _ = first
    entries = sorted((out / ".cache").glob("drive-*.zip"))
    assert [p.name.rsplit("-", 1)[0] for p in entries] == [f"drive-{d}" for d in DRIVES]
    assert not list((out / ".cache").glob("*.pkl"))
    import zipfile

    with zipfile.ZipFile(entries[0]) as z:
        names = set(z.namelist())
    assert {"meta.json", "meta.sig", "metrics.arrow", "findings.json"} <= names
    assert not [n for n in names if n.endswith((".pkl", ".pickle", ".npy"))]


def test_a_crafted_pickle_under_the_current_key_runs_no_code(
    first: tuple[Path, Path, pd.DataFrame], tmp_path: Path
) -> None:
    marker = tmp_path / "code-ran"

    def tamper(cache: Path) -> None:
        for p in cache.glob("drive-*.zip"):
            p.write_bytes(pickle.dumps(_Payload(str(marker))))
            p.with_suffix(".pkl").write_bytes(pickle.dumps(_Payload(str(marker))))  # the old format's name

    outcome, findings = _again(first, tmp_path, tamper)
    assert not marker.exists()
    assert sorted(outcome.computed) == sorted(DRIVES)
    rejected = findings[findings.code == "cache_entry_rejected"]
    assert len(rejected) == 2 and set(rejected.severity) == {"info"}
    assert rejected.message.str.contains("not a readable cache entry").all()
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "metrics.csv"), first[2])


def test_exchanged_entries_are_not_served(first: tuple[Path, Path, pd.DataFrame], tmp_path: Path) -> None:
    def tamper(cache: Path) -> None:
        a, b = sorted(cache.glob("drive-*.zip"))
        tmp = cache / "swap"
        a.rename(tmp)
        b.rename(a)
        tmp.rename(b)

    outcome, findings = _again(first, tmp_path, tamper)
    assert sorted(outcome.computed) == sorted(DRIVES)
    msgs = findings.loc[findings.code == "cache_entry_rejected", "message"]
    assert len(msgs) == 2 and msgs.str.contains("its key is").all() and msgs.str.contains("name is").all()
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "metrics.csv"), first[2])


def test_a_forged_entry_does_not_verify(
    first: tuple[Path, Path, pd.DataFrame], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An entry rewritten with head roll ×10, its hashes consistent, signed with another secret (another
    user, or a tool that does not have this user's): rejected, the true numbers written."""
    from msdata import __version__

    def tamper(cache: Path) -> None:
        path = sorted(cache.glob("drive-*.zip"))[0]
        drive, key = path.stem[len("drive-") :].rsplit("-", 1)
        entry, why = load_entry(path, "drive", key, drive, __version__)
        assert entry is not None and why is None
        result = decode_drive(entry)
        result.metrics["rms_head_roll_deg"] *= 10
        with monkeypatch.context() as m:
            m.setenv("XDG_CACHE_HOME", str(tmp_path / "someone-else"))
            save_entry(path, "drive", key, drive, __version__, encode_drive(result))

    outcome, findings = _again(first, tmp_path, tamper)
    assert len(outcome.computed) == 1
    msgs = findings.loc[findings.code == "cache_entry_rejected", "message"]
    assert len(msgs) == 1 and "signature does not verify" in msgs.iloc[0]
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "metrics.csv"), first[2])


@pytest.mark.parametrize(
    "content", [b"", b"garbage", b"PK\x03\x04 truncated zip"], ids=["empty", "text", "zip"]
)
def test_damaged_entries_are_recomputed(
    first: tuple[Path, Path, pd.DataFrame], tmp_path: Path, content: bytes
) -> None:
    def tamper(cache: Path) -> None:
        for p in cache.glob("drive-*.zip"):
            p.write_bytes(content)

    outcome, findings = _again(first, tmp_path, tamper)
    assert sorted(outcome.computed) == sorted(DRIVES) and not outcome.critical
    assert (findings.code == "cache_entry_rejected").sum() == 2


def test_an_entry_with_a_member_changed_or_added(tmp_path: Path) -> None:
    """Verification of one entry: a changed member, an extra member, another version: each rejected."""
    import zipfile

    path = tmp_path / "e.zip"
    frame = pd.DataFrame({"a": [1.0, 2.0]})
    save_entry(path, "misc", "k" * 20, "s", "1.0", Entry({"t": frame}, {"v": [1, None]}))
    entry, why = load_entry(path, "misc", "k" * 20, "s", "1.0")
    assert why is None and entry is not None
    pd.testing.assert_frame_equal(entry.tables["t"], frame)
    assert entry.values["v"] == [1, None]
    assert "msdata is '1.0', not '2.0'" in str(load_entry(path, "misc", "k" * 20, "s", "2.0")[1])
    for name, data in (("v.json", b"[2, null]"), ("extra.json", b"1")):
        with zipfile.ZipFile(path) as z:
            members = {n: z.read(n) for n in z.namelist()}
        members[name] = data
        bad = tmp_path / f"bad-{name}.zip"
        with zipfile.ZipFile(bad, "w") as z:
            for n, b in members.items():
                z.writestr(n, b)
        entry, why = load_entry(bad, "misc", "k" * 20, "s", "1.0")
        assert entry is None and why is not None and why.code == "cache_entry_rejected"


def test_a_lock_file_that_is_a_symlink_is_not_followed(tmp_path: Path) -> None:
    """OUT/.msdata-lock planted as a symbolic link to a user's file: the run refuses it and the file
    stays as it was (issue 26, item 3)."""
    from msdata.errors import MsdataError
    from msdata.outdir import OutputLock

    out = tmp_path / "out"
    out.mkdir()
    thesis = tmp_path / "thesis.tex"
    thesis.write_text("my thesis\n", encoding="utf-8")
    (out / ".msdata-lock").symlink_to(thesis)
    with pytest.raises(MsdataError, match=r"\.msdata-lock"), OutputLock(out):
        pass
    assert thesis.read_text(encoding="utf-8") == "my thesis\n"


def test_a_file_edited_while_its_drive_is_read_is_critical_and_not_cached(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 26, item 2: the inputs are hashed under the lock, and again once a drive is analysed; a
    file that changed in between gives a critical ``input_changed`` naming it, no cache entry, and the
    next run computes the drive afresh from the file as it now is."""
    import msdata.pipeline

    root = make_session(tmp_path / "s", ["P01-mild"])
    victim = root / "raw" / "P01-mild" / "waa_driver.csv"
    real = msdata.pipeline.analyse_drive

    def edit_meanwhile(session: Any, drive_id: str, *args: Any, **kw: Any) -> Any:
        result = real(session, drive_id, *args, **kw)
        lines = victim.read_text(encoding="utf-8").splitlines(keepends=True)
        lines[-1] = lines[-1].replace(",", ",1", 1)  # someone edits the file while msdata reads it
        victim.write_text("".join(lines), encoding="utf-8")
        return result

    monkeypatch.setattr(msdata.pipeline, "analyse_drive", edit_meanwhile)
    out = tmp_path / "out"
    outcome = _run(root, out)
    crit = outcome.findings[outcome.findings.code == "input_changed"]
    assert len(crit) == 1 and crit.iloc[0].severity == "critical" and str(victim) in crit.iloc[0].message
    assert not outcome.metrics["sound"].any() and not list((out / ".cache").glob("drive-*.zip"))
    import json

    prov = json.loads((out / "provenance.json").read_text(encoding="utf-8"))
    assert prov["inputs_changed_during_run"] == {str(victim): hashlib.sha256(victim.read_bytes()).hexdigest()}
    monkeypatch.setattr(msdata.pipeline, "analyse_drive", real)
    again = _run(root, out)
    assert again.computed == ["P01-mild"] and "input_changed" not in set(again.findings.code)
    assert again.metrics["sound"].all()
