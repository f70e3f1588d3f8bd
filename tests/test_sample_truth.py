"""The bundled sample session analysed end to end against its truth (``sample_data/truth.json``, made by
the generator from its own noise-free signals under the definitions of docs/session.md §5).

What is asserted, and why these bounds:

- the RMS head roll the statistics use (about the run mean: the sample's head mountings are estimated)
  within 0.15° of the truth for every run × role;
- the correlation r(a_y, head roll) within 0.1 of the truth, and within 0.03 in the median: the head
  sensors' clocks are estimated by cross-correlating yaw rates (±22 ms SD on the sample; docs/session.md
  §2), and a lagging passenger's r moves by ≈ 2 per second of clock error; the cap sensors' yaw on the
  head (up to 7°) is not observable without a gyro-free reference and mixes a little head pitch into
  the roll;
- the drive MSI (window-independent) within 3 % of the truth for every drive × role and within 0.5 % in
  the median (the largest errors are on the two ROS drives, whose 30 Hz head streams give the angular
  velocity, differenced from the orientation, less detail than the 60 Hz logger files);
- the drive MSI unchanged (1e-9) when a drive's explicit windows move by ±0.5 s;
- a run's MSI recomputed from its signals file by the independent integration of tests/svc_reference.py
  to 1e-6.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from svc_reference import reference_exposure

from msdata.pipeline import analyse_drive
from msdata.schema import HEAD_INPUT_COLUMNS, msi_column
from msdata.session import load_session

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"


@pytest.fixture(scope="module")
def truth() -> dict[str, Any]:
    return json.loads((SAMPLE / "truth.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def results() -> dict[str, Any]:
    session = load_session(SAMPLE)
    return {did: analyse_drive(session, did) for did in session.drives}


def _runs_against_truth(results: dict[str, Any], truth: dict[str, Any]) -> pd.DataFrame:
    parts = []
    for did, res in results.items():
        true = pd.DataFrame(truth["drives"][did]["run_metrics"])
        parts.append(res.metrics.merge(true, on=["run", "role"], suffixes=("", "_true")))
    return pd.concat(parts, ignore_index=True)


def test_head_roll_and_correlation_against_truth(results: dict[str, Any], truth: dict[str, Any]) -> None:
    m = _runs_against_truth(results, truth)
    assert len(m) == 72 and not m.rms_head_roll_demeaned_deg.isna().any()
    err_rms = (m.rms_head_roll_demeaned_deg - m.rms_head_roll_demeaned_deg_true).abs()
    assert err_rms.max() < 0.15, m.loc[err_rms.idxmax(), ["drive", "run", "role"]].to_dict()
    err_r = (m.corr_lat_acc_head_roll - m.corr_lat_acc_head_roll_true).abs()
    assert err_r.max() < 0.1 and err_r.median() < 0.03
    # the windows are the true ones (entry ramp to exit ramp) to better than 0.1 s
    assert (m.start_s - m.start_s_true).abs().max() < 0.1 and (m.end_s - m.end_s_true).abs().max() < 0.1


def test_drive_msi_against_truth(results: dict[str, Any], truth: dict[str, Any]) -> None:
    errors = []
    for did, res in results.items():
        true = pd.DataFrame(truth["drives"][did]["drive_metrics"]).set_index("role")
        for row in res.drives.itertuples():
            for p in ("wada2018", "wada2018_driver"):
                col = msi_column("drive_peak", p)
                got, want = getattr(row, col), true.loc[row.role, col]
                assert got == pytest.approx(want, rel=0.03), (did, row.role, p)
                errors.append(abs(got / want - 1))
    assert len(errors) == 56 and float(np.median(errors)) < 0.005


def test_drive_msi_does_not_move_with_the_windows(tmp_path: Path) -> None:
    """P02-hard-run1 (a ROS bag) has an explicit window: moved by ±0.5 s at both edges, the run's
    metrics change, the drive MSI does not."""
    did = "P02-hard-run1"
    text = (SAMPLE / "session.toml").read_text(encoding="utf-8")
    m = re.search(r"windows = \[\{ run = 1, start_s = ([0-9.e+-]+), end_s = ([0-9.e+-]+) \}\]", text)
    assert m is not None
    a, b = float(m.group(1)), float(m.group(2))
    out = {}
    for shift in (-0.5, 0.5):
        root = tmp_path / f"s{shift}"
        shutil.copytree(SAMPLE, root)
        moved = text.replace(
            m.group(0), f"windows = [{{ run = 1, start_s = {a + shift}, end_s = {b - shift} }}]"
        )
        (root / "session.toml").write_text(moved, encoding="utf-8")
        out[shift] = analyse_drive(load_session(root), did)
    for p in ("wada2018", "wada2018_driver"):
        for q in ("drive_end", "drive_peak"):
            col = msi_column(q, p)
            np.testing.assert_allclose(out[-0.5].drives[col], out[0.5].drives[col], rtol=1e-9, atol=0)
    assert not np.allclose(out[-0.5].metrics.duration_s, out[0.5].metrics.duration_s)


def test_run_msi_from_the_signals_file(results: dict[str, Any]) -> None:
    res = results["P05-hard-run3"]
    sig = res.signals[(3, "passenger")]
    row = res.metrics[(res.metrics.run == 3) & (res.metrics.role == "passenger")].iloc[0]
    om, f, g = (sig[list(HEAD_INPUT_COLUMNS[k])].to_numpy() for k in ("omega", "f", "g"))
    end, peak = reference_exposure(
        sig.t_run_s.to_numpy(), om, f, "wada2018", g0=g[0], rest_f=g[-1], rest_s=1500.0
    )
    assert row[msi_column("run_end", "wada2018")] == pytest.approx(end, rel=1e-6)
    assert row[msi_column("run_peak", "wada2018")] == pytest.approx(peak, rel=1e-6)


def test_every_finding_names_its_drive(results: dict[str, Any]) -> None:
    for did, res in results.items():
        assert all(f.drive == did for f in res.findings)
        assert not res.critical
