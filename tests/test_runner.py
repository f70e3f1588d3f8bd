"""``msdata run`` end to end: outputs, reports, provenance, idempotence, interruption, broken files,
scale-out. The numbers are checked against the library called directly (``analyse_drive`` and
``msdata.stats``), the PDFs by page count and extracted text (pypdf)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from msdata.runner import RunConfig, run_session, sample_session_path
from msdata.schema import SIGNAL_COLUMNS, msi_column

pypdf = pytest.importorskip("pypdf")

SAMPLE = sample_session_path()
ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------- helpers
def subset_session(dst: Path, drives: list[str]) -> Path:
    """Copy the sample session keeping only ``drives`` (and the participants they involve)."""
    import tomllib

    text = (SAMPLE / "session.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    keep = [d for d in data["drives"] if d["id"] in drives]
    people = {d["driver"] for d in keep} | {d.get("passenger") for d in keep if d.get("passenger")}
    head, _, rest = text.partition("[[drives]]")
    blocks = ["[[drives]]" + b for b in ("[[drives]]" + rest).split("[[drives]]")[1:]]
    kept = [b for b in blocks if re.search(r'^id = "([^"]+)"', b, re.M).group(1) in drives]  # type: ignore[union-attr]
    pre, _, parts = head.partition("[[participants]]")
    pblocks = ["[[participants]]" + b for b in ("[[participants]]" + parts).split("[[participants]]")[1:]]
    pkept = [b for b in pblocks if re.search(r'^id = "([^"]+)"', b, re.M).group(1) in people]  # type: ignore[union-attr]
    dst.mkdir(parents=True)
    (dst / "session.toml").write_text(pre + "".join(pkept) + "".join(kept), encoding="utf-8")
    for d in keep:
        shutil.copytree(SAMPLE / "raw" / d["id"], dst / "raw" / d["id"])
    return dst


def pdf_text(path: Path) -> tuple[int, str, dict[str, str]]:
    reader = pypdf.PdfReader(str(path))
    text = "\n".join(page.extract_text() or "" for page in reader.pages)
    meta = {k: str(v) for k, v in (reader.metadata or {}).items()}
    return len(reader.pages), text, meta


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def numeric_equal(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_exact=True)


# ---------------------------------------------------------------------- the full sample session
@pytest.fixture(scope="module")
def full_run(sample_run: tuple[Path, object]) -> tuple[Path, object]:
    return sample_run


def test_full_run_writes_every_output(full_run: tuple[Path, object]) -> None:
    out, outcome = full_run
    assert not outcome.critical  # type: ignore[attr-defined]
    for name in (
        "metrics.csv",
        "metrics.parquet",
        "stats.csv",
        "stats.parquet",
        "stats.txt",
        "drives.csv",
        "drives.parquet",
        "findings.csv",
        "alignment.csv",
        "provenance.json",
    ):
        assert (out / name).is_file(), name
    metrics = pd.read_parquet(out / "metrics.parquet")
    # 6 participants x 2 conditions x 3 runs x 2 roles
    assert len(metrics) == 72
    assert set(metrics["participant"]) == {f"P0{i}" for i in range(1, 7)}
    counts = metrics.groupby(["participant", "role", "condition"]).size()
    assert (counts == 3).all()
    # one signals table per run x role and per drive x role, holding what the model was fed
    sig_files = sorted((out / "signals").rglob("run*.parquet"))
    assert len(sig_files) == 72
    assert len(sorted((out / "signals").rglob("drive_*.parquet"))) == 2 * 14
    sig = pd.read_parquet(sig_files[0])
    for col in (
        "t_s",
        "vehicle_acc_y_m_s2",
        "head_roll_deg",
        *SIGNAL_COLUMNS,
        msi_column("signal", "wada2018"),
    ):
        assert col in sig.columns
    # one drives row per drive x role, with the drive MSI
    drives = pd.read_parquet(out / "drives.parquet")
    assert len(drives) == 2 * 14 and (drives[msi_column("drive_peak", "wada2018")] > 0).all()
    # CSV and Parquet hold the same tables, float for float (no rounding in the CSV)
    for stem in ("metrics", "drives", "stats"):
        csv = pd.read_csv(out / f"{stem}.csv")
        par = pd.read_parquet(out / f"{stem}.parquet")
        for col in par.select_dtypes("float").columns:
            np.testing.assert_array_equal(csv[col].to_numpy(), par[col].to_numpy(), err_msg=f"{stem}.{col}")
    align = pd.read_csv(out / "alignment.csv")
    assert (align.offset_s.abs() > 100).any()  # epoch-scale clock offsets, exact in the CSV too


def test_provenance_hashes_every_input(full_run: tuple[Path, object]) -> None:
    out, _ = full_run
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["msdata_version"]
    assert prov["command_line"] == ["msdata", "run"]
    assert "numpy" in prov["packages"] and "rosbags" in prov["packages"]
    inputs = prov["inputs"]
    assert "session.toml" in inputs
    data_files = [p for p in SAMPLE.rglob("*") if p.is_file() and p.parent != SAMPLE]
    assert len(inputs) == 1 + len(data_files)
    for rel, digest in inputs.items():
        assert sha256(SAMPLE / rel) == digest, rel


def test_the_sample_session_gives_at_most_ten_warnings(full_run: tuple[Path, object]) -> None:
    """Calibrated findings: what no metric uses is info, gaps the analysis bridges are info."""
    out, _ = full_run
    findings = pd.read_csv(out / "findings.csv")
    warnings = findings[findings.severity == "warning"]
    assert len(warnings) <= 10, warnings[["drive", "stream", "code", "message"]].to_string()
    assert not (findings.severity.isin(["error", "critical"])).any()
    head_acc = findings[findings.stream.astype(str).str.startswith("head_acc")]
    assert len(head_acc) and (head_acc.severity == "info").all()  # gia_source = "vehicle": unused
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["complete"] is True


def test_metrics_equal_the_library_called_directly(full_run: tuple[Path, object]) -> None:
    from msdata.pipeline import analyse_drive
    from msdata.session import load_session

    out, _ = full_run
    metrics = pd.read_parquet(out / "metrics.parquet")
    session = load_session(SAMPLE)
    for drive in ("P01-mild", "P05-hard-run3"):
        direct = analyse_drive(session, drive).metrics
        mine = metrics[metrics["drive"] == drive].sort_values(["run", "role"])
        direct = direct.sort_values(["run", "role"])
        for col in (
            "rms_head_roll_deg",
            "corr_lat_acc_head_roll",
            "rms_lat_acc_m_s2",
            "msi_end_pct__wada2018",
            "msi_peak_pct__wada2018_driver",
        ):
            np.testing.assert_allclose(mine[col].to_numpy(), direct[col].to_numpy(), rtol=1e-12, err_msg=col)
    drives = pd.read_parquet(out / "drives.parquet")
    direct_d = analyse_drive(session, "P01-mild").drives
    mine_d = drives[drives["drive"] == "P01-mild"]
    col = msi_column("drive_peak", "wada2018")
    np.testing.assert_allclose(mine_d[col].to_numpy(), direct_d[col].to_numpy(), rtol=1e-12)


def test_statistics_equal_msdata_stats_and_scipy(full_run: tuple[Path, object]) -> None:
    from scipy.stats import wilcoxon as scipy_wilcoxon

    out, _ = full_run
    metrics = pd.read_parquet(out / "metrics.parquet")
    stats = pd.read_parquet(out / "stats.parquet")
    row = stats[(stats["family"] == "correlation_by_role") & (stats["condition"] == "mild")].iloc[0]
    # independent reference: participant means over runs, paired by participant, SciPy's test
    pm = metrics[metrics.condition == "mild"].groupby(["participant", "role"])["corr_lat_acc_head_roll"]
    wide = pm.mean().unstack("role")
    res = scipy_wilcoxon(
        wide["driver"], wide["passenger"], zero_method="wilcox", correction=False, method="asymptotic"
    )
    assert row["p"] == pytest.approx(res.pvalue, rel=1e-12)
    assert abs(row["z"]) == pytest.approx(abs(res.zstatistic), rel=1e-12)
    text = (out / "stats.txt").read_text()
    assert row["text"] in text
    assert row["text"].startswith(f"z = {row['z']:.2f} (driver < passenger)")  # the signed z, as the table
    # the MSI comparison uses the slalom MSI (default msi_quantity = "slalom_peak"): one value per
    # exposure, a participant's recordings of a condition and role chained (P02 and P05 hard come in
    # two files each: one exposure each, nothing averaged over files)
    exposures = pd.read_parquet(out / "exposures.parquet")
    col = msi_column("slalom_peak", "wada2018")
    row = stats[(stats.family == "msi_by_role") & (stats.condition == "hard") & (stats.metric == col)].iloc[0]
    hard = exposures[exposures.condition == "hard"]
    assert not hard.duplicated(["participant", "role"]).any()
    wide = hard.set_index(["participant", "role"])[col].unstack("role")
    res = scipy_wilcoxon(
        wide["driver"], wide["passenger"], zero_method="wilcox", correction=False, method="asymptotic"
    )
    assert row["p"] == pytest.approx(res.pvalue, rel=1e-12) and row["n"] == 6
    # the head-roll comparisons use the RMS about the run mean: the sample's head mountings are estimated
    assert set(stats.loc[stats.family == "head_roll_by_role", "metric"]) == {"rms_head_roll_demeaned_deg"}


def test_participant_report_pages_and_text(full_run: tuple[Path, object]) -> None:
    out, _ = full_run
    metrics = pd.read_parquet(out / "metrics.parquet")
    for pid in sorted(metrics["participant"].unique()):
        path = out / "reports" / f"{pid}.pdf"
        n, text, meta = pdf_text(path)
        conditions = metrics[metrics.participant == pid]["condition"].nunique()
        # text (summary, tables, findings, provenance) + one time-series page per condition + one page
        # of head roll vs a_y and MSI courses per two conditions
        assert n >= 1 + conditions + 1
        for run in (1, 2, 3):
            assert f"run {run}" in text
        assert f"Participant {pid}" in text
        assert "Sign conventions" in text
        assert "right side down" in text  # sign convention on the axes
        assert "Provenance" in text and "SHA-256" in text
        assert "predicted MSI" in text
        # units with their powers: m/s² in the fonts' own superscript, m/s^1.5 drawn raised (no caret)
        assert "MSDV_y" in text and "[m/s²]" in text and "^" not in text
        assert "?" not in text  # no character the report's fonts cannot print
        mine = metrics[(metrics.participant == pid) & (metrics.role == "driver")]
        # the metrics table shows this participant's RMS head roll values
        for v in mine["rms_head_roll_deg"].head(3):
            assert f"{v:.2f}" in text
        assert meta["/Title"] == f"msdata report: participant {pid}"
        assert meta["/Author"] == "msdata"


def test_group_report_has_the_paper_figures_and_statistics(full_run: tuple[Path, object]) -> None:
    out, _ = full_run
    n, text, meta = pdf_text(out / "reports" / "group.pdf")
    for fig in ("Fig. 10", "Fig. 11", "Fig. 12"):
        assert fig in text
    stats = pd.read_parquet(out / "stats.parquet")
    flat = re.sub(r"\s+", " ", text)
    for t in stats["text"]:
        assert t in flat
    assert "Data-quality findings" in text
    assert "?" not in text  # every symbol the texts use prints in the PDF standard fonts (≠ was "?")
    assert n >= 5  # text, then Figs. 10-12 and the parameter sets, two figures a page
    assert meta["/Title"].startswith("msdata group report")


def test_second_run_reuses_everything_and_gives_identical_outputs(full_run: tuple[Path, object]) -> None:
    out, first = full_run
    before = {p: sha256(p) for p in (out / "reports").glob("*.pdf")}
    metrics_before = pd.read_parquet(out / "metrics.parquet")
    again = run_session(RunConfig(session=SAMPLE, out_dir=out, jobs=1, command_line=("msdata", "run")))
    assert again.computed == [] and len(again.cached) == len(first.cached) + len(first.computed)  # type: ignore[attr-defined]
    assert again.reports_skipped
    numeric_equal(pd.read_parquet(out / "metrics.parquet"), metrics_before)
    assert {p: sha256(p) for p in (out / "reports").glob("*.pdf")} == before


def test_reports_are_deterministic_and_regenerated_by_msdata_report(
    full_run: tuple[Path, object], tmp_path: Path
) -> None:
    from msdata.cli import _register, app

    out, _ = full_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns(".cache", "reports"))
    _register()
    res = CliRunner().invoke(app, ["report", str(copy)])
    assert res.exit_code == 0, res.output
    for pdf in (out / "reports").glob("*.pdf"):
        assert sha256(copy / "reports" / pdf.name) == sha256(pdf), pdf.name


# ---------------------------------------------------------------------- smaller sessions
SMALL = ["P01-mild", "P02-mild"]


@pytest.fixture(scope="module")
def small_session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return subset_session(tmp_path_factory.mktemp("small") / "session", SMALL)


@pytest.fixture(scope="module")
def small_serial(small_session: Path, tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("serial") / "out"
    run_session(RunConfig(session=small_session, out_dir=out, reports=False))
    return pd.read_parquet(out / "metrics.parquet")


def test_an_unchanged_rerun_writes_nothing_and_a_damaged_output_is_rewritten(
    small_session: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import msdata.runner._run as run_module

    started: list[int] = []

    class _Counted(run_module.Executor):
        def __enter__(self) -> run_module.Executor:
            started.append(self.jobs)
            return super().__enter__()

    monkeypatch.setattr(run_module, "Executor", _Counted)
    out = tmp_path / "o"
    config = RunConfig(session=small_session, out_dir=out, reports=False, jobs=1)
    first = run_session(config)
    # every output; not msdata's own bookkeeping (.cache/, the ledger, compacted at each start)
    files = sorted(
        p for p in out.rglob("*") if p.is_file() and not p.relative_to(out).parts[0].startswith(".")
    )
    stamps = {p: (p.stat().st_mtime_ns, sha256(p)) for p in files}
    again = run_session(config)
    assert again.unchanged and not first.unchanged and again.written == [] and again.computed == []
    assert len(started) == 1  # the rerun that found nothing changed started no workers
    assert {p: (p.stat().st_mtime_ns, sha256(p)) for p in files} == stamps  # not even provenance.json
    for name in ("metrics", "stats", "findings", "drives"):
        a, b = getattr(first, name), getattr(again, name)
        assert list(a.columns) == list(b.columns) and len(a) == len(b), name
    numeric_equal(again.metrics, first.metrics)
    signal = next(p for p in files if p.suffix == ".parquet" and "signals" in p.parts)
    signal.write_bytes(signal.read_bytes()[:-10])  # a damaged (truncated) signal file
    (out / "stats.csv").unlink()
    third = run_session(config)
    assert not third.unchanged and third.computed == []  # the drives come from the cache
    assert sha256(signal) == stamps[signal][1] and sha256(out / "stats.csv") == stamps[out / "stats.csv"][1]
    (misc,) = (out / ".cache").glob("misc-*.zip")  # the personal models' entry
    fitted = misc.stat().st_mtime_ns
    forced = run_session(RunConfig(session=small_session, out_dir=out, reports=False, jobs=1, force=True))
    assert not forced.unchanged and sorted(forced.computed) == sorted(SMALL)
    assert misc.stat().st_mtime_ns != fitted  # --force refits the personal models too
    other = run_session(RunConfig(session=small_session, out_dir=out, reports=False, jobs=1, rate_hz=50.0))
    assert not other.unchanged and sorted(other.computed) == sorted(SMALL)
    (now,) = (out / ".cache").glob("misc-*.zip")  # the entry under the old key was deleted
    assert now != misc


def test_cli_run_exit_codes_and_summary(small_session: Path, tmp_path: Path) -> None:
    from msdata.cli import _register, app

    _register()
    runner = CliRunner()
    res = runner.invoke(app, ["run", str(small_session), "--out", str(tmp_path / "o"), "--no-reports"])
    assert res.exit_code == 0, res.output
    assert "drives computed" in res.output and "Wilcoxon" in res.output
    # no terminal: one progress line per finished drive and stage, elapsed time first, drives counting down
    lines = [line for line in res.stderr.splitlines() if line.startswith("[")]
    elapsed = [float(line[1:].split(" s]")[0]) for line in lines]
    assert elapsed == sorted(elapsed)
    texts = [line.split("] ", 1)[1] for line in lines]
    assert texts[0] == f"{len(SMALL)} of {len(SMALL)} drives to analyse"
    done = [t for t in texts if t.startswith("drive ")]
    assert sorted(t.split()[1] for t in done) == sorted(SMALL)
    assert [t.split("; ")[1].rstrip(")") for t in done] == ["1 drive left", "0 drives left"]
    assert texts[-1] == "tables written"
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "session.toml").write_text('schema = 1\n[session]\nname = "x"\n', encoding="utf-8")
    res = runner.invoke(app, ["run", str(bad)])
    assert res.exit_code == 2
    assert "session.toml" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["run", str(tmp_path / "nowhere")])
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_a_broken_file_is_reported_and_the_rest_still_analysed(
    small_session: Path, tmp_path: Path, small_serial: pd.DataFrame
) -> None:
    from msdata.cli import _register, app

    broken = tmp_path / "broken"
    shutil.copytree(small_session, broken)
    victim = broken / "raw" / "P02-mild" / "mtig.txt"
    victim.write_bytes(b"\x00\x01garbage\xff" * 10)
    _register()
    res = CliRunner().invoke(app, ["run", str(broken), "--out", str(tmp_path / "o"), "--no-reports"])
    assert res.exit_code == 1, res.output
    assert "P02-mild" in res.output
    metrics = pd.read_parquet(tmp_path / "o" / "metrics.parquet")
    good = metrics[metrics.drive == "P01-mild"].reset_index(drop=True)
    ref = small_serial[small_serial.drive == "P01-mild"].reset_index(drop=True)
    np.testing.assert_allclose(good["rms_head_roll_deg"], ref["rms_head_roll_deg"], rtol=1e-12)
    findings = pd.read_csv(tmp_path / "o" / "findings.csv")
    crit = findings[findings.severity == "critical"]
    assert len(crit) and crit["message"].str.contains("mtig.txt").any()
    assert (crit["drive"] == "P02-mild").all()


def _copy_with_run_msi(src: Path, dst: Path) -> Path:
    """A copy of a session whose statistics use the run MSI peak (``msi_quantity = "run_peak"``)."""
    shutil.copytree(src, dst)
    manifest = dst / "session.toml"
    text = manifest.read_text(encoding="utf-8")
    manifest.write_text(
        text.replace("[analysis]\n", '[analysis]\nmsi_quantity = "run_peak"\n', 1), encoding="utf-8"
    )
    return dst


def test_quiet_run_still_prints_the_critical_findings_and_the_exit_reason(
    small_session: Path, tmp_path: Path
) -> None:
    """``-q`` drops the summary, not why the run exits 1: one line per critical finding of findings.csv
    (drive, run and role when it has them, code, message) and the exit reason, on stderr."""
    from msdata.cli import _register, app

    broken = _copy_with_run_msi(small_session, tmp_path / "broken")
    (broken / "raw" / "P02-mild" / "mtig.txt").write_bytes(b"\x00\x01garbage\xff" * 10)
    _register()
    out = tmp_path / "o"
    res = CliRunner().invoke(app, ["run", str(broken), "--out", str(out), "--no-reports", "-q"])
    assert res.exit_code == 1, res.output
    findings = pd.read_csv(out / "findings.csv")
    crit = findings[findings.severity == "critical"]
    assert len(crit) >= 1 and set(crit.drive) == {"P02-mild"}
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("msdata: CRITICAL ")]
    assert len(lines) == len(crit), res.stderr
    for line, row in zip(lines, crit.itertuples(), strict=True):
        where = row.drive + (f" run {int(row.run)}" if pd.notna(row.run) else "")
        where += "".join(f" {x}" for x in (row.role, row.stream) if isinstance(x, str) and x)
        assert line == f"msdata: CRITICAL {where}: {row.code}: {row.message}"
    assert "mtig.txt" in res.stderr
    reason = res.stderr.strip().splitlines()[-1]
    assert reason == (
        f"msdata: exit 1: {len(crit)} critical finding{'s' if len(crit) > 1 else ''} in 1 drive (P02-mild); "
        f"everything else was written (all findings: {out / 'findings.csv'})"
    )
    # nothing else: no summary table, no statistics
    assert res.stdout.strip() == ""
    # without -q the summary lists them, and the exit reason follows
    res = CliRunner().invoke(app, ["run", str(broken), "--out", str(out), "--no-reports"])
    assert res.exit_code == 1 and "drives computed" in res.stdout and "CRITICAL P02-mild" in res.stdout
    assert res.stderr.strip().splitlines()[-1] == reason


def test_a_quiet_run_without_critical_findings_prints_nothing(small_session: Path, tmp_path: Path) -> None:
    from msdata.cli import _register, app

    session = _copy_with_run_msi(small_session, tmp_path / "s")
    _register()
    res = CliRunner().invoke(app, ["run", str(session), "--out", str(tmp_path / "o"), "--no-reports", "-q"])
    assert res.exit_code == 0, res.output
    assert res.output.strip() == ""


def test_participant_reports_are_drawn_while_the_statistics_are_computed(
    small_session: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The participant reports need no statistics: they are submitted before this process computes
    the statistics and writes the tables, and the group report (which needs them) is queued right
    after, before the participant reports left (in this process, ``--jobs 1``: tasks run as
    submitted). Every report is made once, the group's with the statistics."""
    import msdata.runner._run as run_mod

    events: list[str] = []
    compute = run_mod.gather_statistics

    def statistics(*args: object) -> object:
        events.append("statistics")
        return compute(*args)  # type: ignore[arg-type]

    def report(kind: str, out_dir: str, participant: str | None, outputs: object) -> list[str]:
        events.append(participant or "group")
        assert len(outputs.stats) if kind == "group" else not len(outputs.stats)  # type: ignore[attr-defined]
        return [str(Path(out_dir) / "reports" / f"{participant or 'group'}.pdf")]

    monkeypatch.setattr(run_mod, "gather_statistics", statistics)
    monkeypatch.setattr(run_mod, "_report_task", report)
    out = run_session(RunConfig(session=small_session, out_dir=tmp_path / "o", reports=True, jobs=1))
    people = sorted(out.metrics["participant"].unique())
    assert len(people) >= 3 and sorted(e for e in events if e.startswith("P")) == people
    assert events[0] == people[0] and events[1:3] == ["statistics", "group"] and events[3:] == people[1:]
    assert json.loads((tmp_path / "o" / "provenance.json").read_text())["reports"] == sorted(
        f"reports/{k}.pdf" for k in ["group", *people]
    )


def test_a_report_that_fails_is_a_critical_finding_and_the_set_says_so(
    small_session: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A participant's report raising (``--jobs 1``, the other reports made): the run's findings get a
    critical ``report_failed`` naming the report and the error, findings.csv is rewritten with it, the
    provenance (complete) hashes that rewritten file, and the outcome lists each file written once."""
    import msdata.runner._run as run_mod

    def report(kind: str, out_dir: str, participant: str | None, outputs: object) -> list[str]:
        if participant == "P02":
            raise RuntimeError("the font is missing")
        return [str(Path(out_dir) / "reports" / f"{participant or 'group'}.pdf")]

    monkeypatch.setattr(run_mod, "_report_task", report)
    out = tmp_path / "o"
    res = run_session(RunConfig(session=small_session, out_dir=out, reports=True, jobs=1))
    failed = res.findings[res.findings["code"] == "report_failed"]
    assert res.critical and len(failed) == 1 and (failed["severity"] == "critical").all()
    assert "report P02: RuntimeError: the font is missing" in failed["message"].iloc[0]
    on_disk = pd.read_csv(out / "findings.csv")
    assert (on_disk["code"] == "report_failed").sum() == 1
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["complete"] is True
    assert prov["outputs"]["findings.csv"] == sha256(out / "findings.csv")
    assert len(res.written) == len(set(res.written)), sorted(map(str, res.written))
    assert out / "findings.csv" in res.written


def test_interrupted_run_then_rerun_gives_complete_outputs(
    small_session: Path, tmp_path: Path, small_serial: pd.DataFrame
) -> None:
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "msdata", "run", str(small_session), "--out", str(out), "--no-reports"]
    env = {**os.environ, "CI": "true"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if any((out / ".cache").glob("drive-*.zip")):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # whatever exists now is complete: no temporary leftovers under their final names
    for p in out.rglob("*"):
        if p.is_file() and p.suffix == ".parquet" and not p.name.startswith("."):
            pd.read_parquet(p)
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    numeric_equal(pd.read_parquet(out / "metrics.parquet"), small_serial)
    assert not list(out.rglob(".msdata-tmp-*"))  # the killed run's temporaries are cleaned


def test_jobs_and_dask_give_identical_results(
    small_session: Path, tmp_path: Path, small_serial: pd.DataFrame
) -> None:
    run_session(RunConfig(session=small_session, out_dir=tmp_path / "j2", jobs=2, reports=False))
    numeric_equal(pd.read_parquet(tmp_path / "j2" / "metrics.parquet"), small_serial)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_session(
            RunConfig(
                session=small_session,
                out_dir=tmp_path / "dask",
                reports=False,
                scheduler=cluster.scheduler_address,
            )
        )
    numeric_equal(pd.read_parquet(tmp_path / "dask" / "metrics.parquet"), small_serial)


def test_documented_families_and_columns_are_the_tables(full_run: tuple[Path, object]) -> None:
    """docs/stats.md names the families msdata run writes, and docs/session.md §5 every column of the
    tables: both read from the docs and checked against the real outputs (and msdata.schema)."""
    from msdata.schema import FAMILIES, drive_columns, metric_columns, misc_fit_columns, rating_columns
    from msdata.svc import MISC_PARAMETER_FIELDS

    out, _ = full_run
    docs = ROOT / "docs"
    stats_doc = (docs / "stats.md").read_text(encoding="utf-8")
    section = stats_doc[stats_doc.index("### What `msdata run` computes") :]
    section = section[: section.index("\n### ", 10)]
    documented = [f for f in re.findall(r"^\| `(\w+)` \|", section, re.M) if f != "family"]
    assert documented == list(FAMILIES)
    stats = pd.read_csv(out / "stats.csv")
    assert set(stats["family"]) == set(FAMILIES)
    session_doc = (docs / "session.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`([a-z_0-9]+(?:__P)?)`", session_doc))
    sets = ["wada2018", "wada2018_driver"]
    misc = ["inoue2025_misc"]  # the sample has ratings: the drive MISC of the default MISC set
    for build, table, args in (
        (metric_columns, "metrics", (sets,)),
        (drive_columns, "drives", (sets, misc)),
        (rating_columns, "ratings", (misc,)),
    ):
        missing = [c for c in build(*(["P"] for _ in args)) if c not in named]
        assert not missing, f"{table} columns not documented in docs/session.md: {missing}"
        assert list(pd.read_csv(out / f"{table}.csv", nrows=0).columns)[: len(build(*args))] == build(*args)
    fits = list(pd.read_csv(out / "misc_fits.csv", nrows=0).columns)
    assert fits == misc_fit_columns(MISC_PARAMETER_FIELDS)
    any_case = set(re.findall(r"`([A-Za-z_0-9<>]+)`", session_doc))
    wanted = [c for c in misc_fit_columns(["<field>"]) if c != "<field>"] + list(MISC_PARAMETER_FIELDS)
    missing = [c for c in wanted if c not in any_case]
    assert not missing, f"misc_fits columns not documented in docs/session.md: {missing}"


# --------------------------------------------------------------------------- ratings and personal models


def test_sample_personal_models_against_the_truth(full_run: tuple[Path, object]) -> None:
    """msdata run on the sample fits every participant's personal MISC model: the true parameters lie in
    the 95 % intervals for most participants, the fitted model is as close to the ratings as the true one
    is (the rating noise), the leave-one-drive-out error is not smaller, and each participant's report
    shows the ratings beside the predictions."""
    import json

    out, outcome = full_run
    truth = json.loads((SAMPLE / "truth.json").read_text(encoding="utf-8"))
    fits = pd.read_csv(out / "misc_fits.csv")
    ratings = pd.read_csv(out / "ratings.csv")
    assert sorted(fits["participant"]) == sorted(truth["participants"]) and set(fits["role"]) == {"all"}
    assert outcome.misc_fits is not None and len(outcome.misc_fits) == 6  # type: ignore[attr-defined]
    inside = 0
    for row in fits.itertuples():
        true = truth["participants"][row.participant]["misc"]["params"]
        inside += all(
            getattr(row, f"{k}_ci_low") <= v <= getattr(row, f"{k}_ci_high") for k, v in true.items()
        )
        mine = ratings[ratings.participant == row.participant]
        true_misc = np.concatenate(
            [
                np.asarray(truth["drives"][d]["misc_ratings"]["true_misc"][r])
                for d, r in mine[["drive", "role"]].drop_duplicates().itertuples(index=False)
            ]
        )
        noise = float(np.sqrt(np.mean((mine["misc_rating"].to_numpy() - true_misc) ** 2)))
        assert row.rmse_misc < noise + 0.15, (row.participant, row.rmse_misc, noise)
        assert row.loo_rmse_misc >= row.rmse_misc
        fitted = np.sqrt(np.mean((mine["misc_personal"] - mine["misc_rating"]) ** 2))
        assert fitted == pytest.approx(row.rmse_misc, rel=1e-9)
    assert inside >= 4
    assert (ratings["phase"].isin(["motion", "rest"])).all() and len(ratings) == sum(
        len(d["misc_ratings"]["times_s"]) * 2 for d in truth["drives"].values()
    )
    assert list((out / ".cache").glob("misc-*.zip"))
    _, text, _ = pdf_text(out / "reports" / "P02.pdf")
    assert "P02: rated vs predicted MISC" in text and "personal model" in text


def test_sample_vs_truth_script_reads_the_written_outputs(
    full_run: tuple[Path, object], capsys: pytest.CaptureFixture[str]
) -> None:
    """pipelines/sample_vs_truth.py (the README's "Results on the bundled sample") compares the CSV files
    msdata run wrote with truth.json: the same bounds as tests/test_sample_truth.py, which checks the
    library's results in memory, so the files carry the numbers unrounded."""
    from scripts import load_script

    mod = load_script("sample_vs_truth")
    out, _ = full_run
    res = mod.main([str(out)])
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(res))
    assert res["runs"] == 72 and res["head_roll_rms_column"] == "rms_head_roll_demeaned_deg"
    for role in ("driver", "passenger"):
        assert res["head_roll_rms_deg"][role]["n"] == 36 and res["head_roll_rms_deg"][role]["max"] < 0.15
        assert res["corr"][role]["max"] < 0.1 and res["corr"][role]["median"] < 0.03
        assert res["drive_msi_peak_rel_error"]["wada2018"][role]["max"] < 0.03
    assert res["window_edges_s"]["n"] == 144 and res["window_edges_s"]["max"] < 0.1
    assert res["misc_fits"]["participants_all_inside"] >= 4
    with pytest.raises(SystemExit, match=r"provenance\.json: not found; expected the outputs of `msdata run"):
        mod.main([str(out / "reports")])


def test_jobs_default_to_the_cores_available(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import os

    import msdata.runner
    from msdata.cli import _register, app

    seen: list[int] = []

    def capture(config: RunConfig, notify: object = None, session: object = None) -> None:
        assert session is not None  # the CLI hands over the session it loaded: loaded once per run
        seen.append(config.jobs)
        raise KeyboardInterrupt

    monkeypatch.setattr(msdata.runner, "run_session", capture)
    _register()
    for extra, expect in (([], len(os.sched_getaffinity(0))), (["--jobs", "1"], 1)):
        CliRunner().invoke(app, ["run", str(SAMPLE), "--out", str(tmp_path / "o"), *extra])
        assert seen.pop() == expect
