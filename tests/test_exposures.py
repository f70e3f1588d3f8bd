"""Exposures (msdata.pipeline.exposures): one participant in one condition and role, all their recordings
chained in time; the exposure MSI and the paper's slalom MSI (docs/session.md §5.3).

Checked against: the documented recipe applied to the signals file (every exposure of the sample), an
independent high-accuracy integration (SciPy DOP853, tests/svc_reference.py), the sample's truth, a
recording split into two files, closed forms of the slalom weight and the gravity transport.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from car_drive import G, make_drive
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from svc_reference import _interval, make_rhs, rest_state

from msdata import build_stream
from msdata.findings import Code
from msdata.io import write_columns_csv
from msdata.pipeline import analyse_drive, analyse_exposures, resolve_options
from msdata.pipeline.exposures import slalom_weight
from msdata.schema import (
    EXPOSURE_MSI_QUANTITIES,
    HEAD_INPUT_COLUMNS,
    SLALOM_WEIGHT,
    T_EXPOSURE_S,
    OutputLayout,
    exposure_columns,
    msi_column,
)
from msdata.session import load_session
from msdata.svc import simulate_exposure, transport_gravity

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
SETS = ("wada2018", "wada2018_driver")
SLALOM_G = ("head_g_slalom_x_m_s2", "head_g_slalom_y_m_s2", "head_g_slalom_z_m_s2")


# ---------------------------------------------------------------------------------------- pieces
def test_slalom_weight_is_a_hann_window_per_run() -> None:
    t = np.arange(0.0, 30.0, 0.01)
    w = slalom_weight(t, [(5.0, 13.0), (20.0, 24.0)], math.inf)
    inside = (t >= 5.0) & (t <= 13.0)
    np.testing.assert_allclose(w[inside], np.sin(np.pi * (t[inside] - 5.0) / 8.0) ** 2, atol=1e-12)
    assert w[(t > 13.0) & (t < 20.0)].max() == 0.0 and w[t < 5.0].max() == 0.0
    # a finite taper: raised cosine over its length inside each edge, 1 between
    w1 = slalom_weight(t, [(5.0, 13.0)], 1.0)
    assert np.all(w1[(t >= 6.0) & (t <= 12.0)] == 1.0)
    edge = (t >= 5.0) & (t < 6.0)
    np.testing.assert_allclose(w1[edge], 0.5 * (1 - np.cos(np.pi * (t[edge] - 5.0))), atol=1e-12)
    # shifted windows
    ws = slalom_weight(t, [(5.0, 13.0)], math.inf, (0.5, -0.5))
    assert ws[(t < 5.5) | (t > 12.5)].max() == 0.0 and ws.max() == pytest.approx(1.0, abs=1e-6)


def test_transport_gravity_is_the_rotation_of_gravity() -> None:
    """Constant ω: g(t) = exp(−[ω]× t) g0, the rotation of g0 by −ω t (SciPy's Rotation)."""
    w = np.array([0.3, -0.2, 0.5])
    n, dt = 2001, 0.01
    g = transport_gravity(np.tile(w, (n, 1)), [0.0, 0.0, G], dt)
    t = np.arange(n) * dt
    exact = Rotation.from_rotvec(-np.outer(t, w)).apply([0.0, 0.0, G])
    np.testing.assert_allclose(g, exact, atol=1e-9 * G)


# ---------------------------------------------------------------------------------------- the sample
@pytest.fixture(scope="module")
def sample(sample_run: tuple[Path, Any]) -> tuple[Path, pd.DataFrame]:
    out, _ = sample_run
    return out, pd.read_parquet(out / "exposures.parquet")


def test_one_exposure_per_participant_condition_and_role(sample: tuple[Path, pd.DataFrame]) -> None:
    out, ex = sample
    assert len(ex) == 24 and list(ex.columns) == exposure_columns(SETS, ["inoue2025_misc"])
    assert set(zip(ex.participant, ex.condition, ex.role, strict=True)) == {
        (f"P0{i}", c, r) for i in range(1, 7) for c in ("mild", "hard") for r in ("driver", "passenger")
    }
    csv = pd.read_csv(out / "exposures.csv")
    assert len(csv) == 24
    # P02 drove the hard slalom in two recordings (a ROS bag, then an Xsens export on its own clock,
    # ordered by the manifest's `after` / `gap_before_s`): its exposure spans both, in time order
    p02 = ex.set_index("exposure").loc["P02-hard-driver"]
    assert p02.drives == "P02-hard-run1,P02-hard-runs2-3" and p02.n_drives == 2 and p02.n_runs == 3
    drives = pd.read_parquet(out / "drives.parquet").set_index(["drive", "role"])
    spans = [drives.loc[(d, "driver"), "duration_s"] for d in ("P02-hard-run1", "P02-hard-runs2-3")]
    assert p02.recording_s == pytest.approx(sum(spans), rel=1e-12)
    manifest_gap = load_session(SAMPLE).drives["P02-hard-runs2-3"].gap_before_s
    assert manifest_gap is not None and 60.0 < manifest_gap < 240.0
    assert manifest_gap < p02.gap_s < manifest_gap + 2.0  # plus the head streams' later start, earlier end
    assert p02.duration_s == pytest.approx(p02.recording_s + p02.gap_s, rel=1e-12)
    assert ex.sound.all() and (ex.unsound_reason == "").all()
    # one value per exposure: the statistics' MSI rows are these (nothing averaged over drives)
    stats = pd.read_parquet(out / "stats.parquet")
    row = stats[(stats.family == "msi_by_role") & (stats.condition == "hard")].iloc[0]
    assert row["n"] == 6 and row["metric"] == msi_column("slalom_peak", "wada2018")


def _recipe(sig: pd.DataFrame, params: str, slalom: bool) -> Any:
    """The documented recomputation from a signals file (docs/session.md §5.4) with msdata's model."""
    rows = sig[sig.phase != "rest"]
    om, f, g = (rows[list(HEAD_INPUT_COLUMNS[k])].to_numpy() for k in ("omega", "f", "g"))
    if slalom:
        w = rows[SLALOM_WEIGHT].to_numpy()[:, None]
        gs = rows[list(SLALOM_G)].to_numpy()
        om, f, g = w * om, gs + w * (f - g), gs
    t = rows[T_EXPOSURE_S].to_numpy()
    return simulate_exposure(t, om, f, g0=g[0], rest_f=g[-1], params=params, rest_s=1500.0)


def test_every_exposure_is_recomputed_from_its_signals_file(sample: tuple[Path, pd.DataFrame]) -> None:
    """The signals file alone reproduces every MSI value of the table (the recipe of §5.4), and its
    slalom gravity is the gravity the model carries along the slalom's rotation."""
    out, ex = sample
    layout = OutputLayout(out)
    for r in ex.to_dict("records"):
        sig = pd.read_parquet(layout.exposure_signals(r["exposure"]))
        rows = sig[sig.phase != "rest"]
        w = rows[SLALOM_WEIGHT].to_numpy()
        gs = transport_gravity(
            w[:, None] * rows[list(HEAD_INPUT_COLUMNS["omega"])].to_numpy(),
            rows[list(SLALOM_G)].to_numpy()[0],
            0.01,
        )
        np.testing.assert_allclose(rows[list(SLALOM_G)].to_numpy(), gs, atol=1e-12)
        for p in SETS:
            for slalom, kind in ((False, "exposure"), (True, "slalom")):
                e = _recipe(sig, p, slalom)
                assert r[msi_column(f"{kind}_end", p)] == pytest.approx(e.msi_end, rel=1e-9)
                assert r[msi_column(f"{kind}_peak", p)] == pytest.approx(e.msi_peak, rel=1e-9)
                assert r[msi_column(f"{kind}_peak_time", p)] == pytest.approx(e.peak_time_s, abs=1e-9)
            share = r[msi_column("slalom_peak", p)] / r[msi_column("exposure_peak", p)]
            assert r[msi_column("slalom_share", p)] == pytest.approx(share, rel=1e-12)


def _reference_chain(rows: pd.DataFrame, params: str, *, slalom: bool) -> tuple[float, float]:
    """(end, peak) by the independent integration: DOP853 restarted on every sample interval of the
    recordings (the input linear between samples), each gap integrated as one smooth segment (the
    gravity turning at its constant rate, as the samples lie), then the rest with the peak as an event."""
    rhs = make_rhs(params)
    om, f, g = (rows[list(HEAD_INPUT_COLUMNS[k])].to_numpy() for k in ("omega", "f", "g"))
    if slalom:
        w = rows[SLALOM_WEIGHT].to_numpy()[:, None]
        gs = rows[list(SLALOM_G)].to_numpy()
        om, f, g = w * om, gs + w * (f - g), gs
    t = rows[T_EXPOSURE_S].to_numpy()
    gap = (rows.phase == "gap").to_numpy()
    x = rest_state(g[0], params)
    peak = 0.0
    k = 0
    while k < t.size - 1:
        if gap[k + 1] and k + 2 < t.size and gap[k + 2]:  # a gap: from its first sample to its last
            j = k + 1
            while j + 1 < t.size and gap[j + 1]:
                j += 1
            x = _interval(
                rhs, x, t[k], t[k + 1], om[k].tolist(), om[k + 1].tolist(), f[k].tolist(), f[k + 1].tolist()
            )
            x = _gap_segment(rhs, x, t[k + 1], t[j], om[k + 1], f[k + 1], f[j])
            peak = max(peak, float(x[22]))
            k = j
            continue
        x = _interval(
            rhs, x, t[k], t[k + 1], om[k].tolist(), om[k + 1].tolist(), f[k].tolist(), f[k + 1].tolist()
        )
        peak = max(peak, float(x[22]))
        k += 1
    end = float(x[22])
    h = float(t[1] - t[0])
    x = _interval(rhs, x, 0.0, h, om[-1].tolist(), [0.0] * 3, f[-1].tolist(), g[-1].tolist())
    peak = max(peak, float(x[22]))
    fr = g[-1].tolist()

    def d_msi(_t: float, y: np.ndarray) -> float:
        return float(y[21])

    d_msi.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(
        lambda _t, y: rhs(y.tolist(), [0.0] * 3, fr),
        (h, 1500.0),
        x,
        method="DOP853",
        rtol=1e-11,
        atol=1e-13,
        events=d_msi,
    )
    return end, max(peak, float(sol.y[22, -1]), *(float(y[22]) for y in sol.y_events[0]))


def _gap_segment(
    rhs: Any, x: np.ndarray, t0: float, t1: float, w: np.ndarray, f0: np.ndarray, f1: np.ndarray
) -> np.ndarray:
    """The rest between two recordings as one smooth segment: constant ω, f = g0 rotated by −ω (t − t0)
    with its magnitude linear from |f0| to |f1|."""
    wl = w.tolist()
    u = f0 / np.linalg.norm(f0)

    def fun(tt: float, y: np.ndarray) -> list[float]:
        s = (tt - t0) / (t1 - t0)
        size = (1 - s) * np.linalg.norm(f0) + s * np.linalg.norm(f1)
        ff = Rotation.from_rotvec(-(tt - t0) * w).apply(u) * size
        return rhs(y.tolist(), wl, ff.tolist())

    sol = solve_ivp(fun, (t0, t1), x, method="DOP853", rtol=1e-11, atol=1e-13)
    assert sol.status == 0
    return np.asarray(sol.y[:, -1])


@pytest.mark.parametrize(
    ("exposure", "params"),
    [
        ("P02-hard-driver", "wada2018"),
        ("P06-hard-passenger", "wada2018_driver"),
        ("P04-mild-passenger", "wada2018_driver"),
    ],
)
def test_exposure_msi_by_an_independent_integration(
    sample: tuple[Path, pd.DataFrame], exposure: str, params: str
) -> None:
    """Chained exposures (two recordings and the 130–140-s gap between them) and a single one: the
    independent DOP853 integration of the file's input gives the table's exposure and slalom MSI to
    1e-6. (Each takes about 12 s; the other exposures are recomputed from their files with msdata's
    RK4 in test_every_exposure_is_recomputed_from_its_signals_file, whose agreement with DOP853 on any
    input tests/test_svc_accuracy.py checks.)"""
    out, ex = sample
    r = ex.set_index("exposure").loc[exposure]
    sig = pd.read_parquet(OutputLayout(out).exposure_signals(exposure))
    rows = sig[sig.phase != "rest"]
    for slalom, kind in ((False, "exposure"), (True, "slalom")):
        end, peak = _reference_chain(rows, params, slalom=slalom)
        assert r[msi_column(f"{kind}_end", params)] == pytest.approx(end, rel=1e-6)
        assert r[msi_column(f"{kind}_peak", params)] == pytest.approx(peak, rel=1e-6)


def test_sample_exposures_recover_the_truth(sample: tuple[Path, pd.DataFrame]) -> None:
    """truth.json's exposures (the generator's own head inputs, the same definitions): the exposure MSI
    within 2 %, the slalom MSI within 10 % in the mild slalom and 20 % in the hard one (0.02–0.06 %:
    sensor noise on the head's input matters at that level), and in the mild slalom every passenger's
    slalom MSI above their own as driver, in the truth and in the analysis."""
    _, ex = sample
    truth = json.loads((SAMPLE / "truth.json").read_text(encoding="utf-8"))["exposures"]
    got = ex.set_index("exposure")
    assert set(truth) == set(got.index)
    for eid, t in truth.items():
        assert ",".join(t["drives"]) == got.loc[eid, "drives"]
        for p in SETS:
            col = msi_column("exposure_peak", p)
            assert got.loc[eid, col] == pytest.approx(t[col], rel=0.02), (eid, col)
            col = msi_column("slalom_peak", p)
            tol = 0.1 if "-mild-" in eid else 0.2
            assert got.loc[eid, col] == pytest.approx(t[col], rel=tol), (eid, col)
    col = msi_column("slalom_peak", "wada2018")
    for table in (pd.DataFrame(truth).T, got):
        mild = table[[("-mild-" in str(i)) for i in table.index]]
        by = {i.split("-")[0] + "|" + i.split("-")[2]: float(v) for i, v in mild[col].items()}
        for pid in (f"P0{i}" for i in range(1, 7)):
            assert by[f"{pid}|passenger"] > by[f"{pid}|driver"], pid
    assert set(EXPOSURE_MSI_QUANTITIES) >= {"slalom_peak", "exposure_peak"}


# ---------------------------------------------------------------------------------------- file cuts
EPOCH_NS = 1_700_000_000_000_000_000
FS = 100.0


def _two_drives() -> Any:
    """Two make_drive drives back to back: the car stops at 104 s and moves off again at 125 s."""
    a, b = make_drive(FS), make_drive(FS, psi0=0.4)
    b_psi = b.psi - b.psi[0] + a.psi[-1]
    R = Rotation.concatenate([a.R, Rotation.from_euler("ZYX", np.column_stack([b_psi, 0 * b.t, b.phi]))])
    return {
        "t": np.concatenate([a.t, b.t + a.t[-1] + 1 / FS]),
        "f": np.vstack([a.f, b.f]),
        "omega": np.vstack([a.omega, b.omega]),
        "R": R,
    }


def _csv(path: Path, D: dict[str, Any], sel: np.ndarray, epoch_ns: int = EPOCH_NS) -> None:
    t_ns = epoch_ns + np.rint(D["t"][sel] * 1e9).astype(np.int64)
    s = build_stream(
        name="imu",
        t_ns=t_ns,
        acc=D["f"][sel],
        gyr=D["omega"][sel],
        quat=D["R"][sel].as_quat(),
        reference_frame="ENU",
    )
    write_columns_csv(path, s, "msdata", decimals=None)


def _manifest(root: Path, drives: list[tuple[str, str, list[int]]]) -> None:
    body = "".join(
        f"""
[[drives]]
id = "{did}"
condition = "mild"
runs = {runs}
driver = "P1"
vehicle_imu = {{ sensor = "imu", file = "{file}" }}
head_orientation.driver = "vehicle"
"""
        for did, file, runs in drives
    )
    (root / "session.toml").write_text(
        f"""[session]
name = "cuts"

[analysis]
params = ["wada2018"]

[[sensors]]
id = "imu"
kind = "vehicle_imu"
format = "columns"
options = {{ preset = "msdata" }}
reference_frame = "ENU"

[[participants]]
id = "P1"
{body}""",
        encoding="utf-8",
    )


def _exposure(root: Path) -> pd.Series:
    session = load_session(root)
    results = {d: analyse_drive(session, d) for d in session.drives}
    for r in results.values():
        assert not r.critical, [str(f) for f in r.findings if f.severity == "critical"]
    ex = analyse_exposures(session, results, resolve_options(session))
    assert len(ex.table) == 1
    return ex.table.iloc[0]


def test_splitting_a_recording_at_a_still_period_changes_no_exposure_value(tmp_path: Path) -> None:
    """One recording, and the same recording cut into two files during the stop between its two
    slaloms (the same wall clock): the exposure and slalom MSI agree to 1e-6."""
    D = _two_drives()
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    for d in (whole, cut):
        d.mkdir()
    _csv(whole / "imu.csv", D, np.ones(D["t"].size, dtype=bool))
    _manifest(whole, [("d1", "imu.csv", [1, 2, 3, 4, 5, 6])])
    first = D["t"] < 115.0
    _csv(cut / "a.csv", D, first)
    _csv(cut / "b.csv", D, ~first)
    _manifest(cut, [("d2", "b.csv", [4, 5, 6]), ("d1", "a.csv", [1, 2, 3])])  # listed out of order
    one, two = _exposure(whole), _exposure(cut)
    assert two.drives == "d1,d2" and two.n_drives == 2 and one.n_runs == two.n_runs == 6
    for q in ("exposure_end", "exposure_peak", "slalom_end", "slalom_peak"):
        col = msi_column(q, "wada2018")
        assert two[col] == pytest.approx(one[col], rel=1e-6), col
        assert one[col] > 0
    assert two.gap_s == pytest.approx(1 / FS, abs=1e-9)


def test_a_gap_between_recordings_is_rest(tmp_path: Path) -> None:
    """The same two files 10 minutes apart: the exposure MSI with a rest of 10 min between, equal to the
    model run by hand over the first recording, 10 min at rest, the second."""
    D = _two_drives()
    first = D["t"] < 115.0
    D2 = dict(D)
    D2["t"] = np.where(first, D["t"], D["t"] + 600.0)
    _csv(tmp_path / "a.csv", D2, first)
    _csv(tmp_path / "b.csv", D2, ~first)
    _manifest(tmp_path, [("d1", "a.csv", [1, 2, 3]), ("d2", "b.csv", [4, 5, 6])])
    r = _exposure(tmp_path)
    assert r.gap_s == pytest.approx(600.0 + 1 / FS, abs=1e-6)
    assert r.duration_s == pytest.approx(r.recording_s + r.gap_s, rel=1e-12)
    session = load_session(tmp_path)
    sig = {d: analyse_drive(session, d).drive_signals["driver"] for d in ("d1", "d2")}
    parts = [s[s.phase == "motion"] for s in sig.values()]
    om = [p[list(HEAD_INPUT_COLUMNS["omega"])].to_numpy() for p in parts]
    f = [p[list(HEAD_INPUT_COLUMNS["f"])].to_numpy() for p in parts]
    g = [p[list(HEAD_INPUT_COLUMNS["g"])].to_numpy() for p in parts]
    m = round(r.gap_s * FS) - 1
    assert np.allclose(g[0][-1], g[1][0], atol=1e-6)  # the same posture at both ends of the stop
    rest_g = np.tile(g[0][-1], (m, 1))
    om_all = np.vstack([om[0], np.zeros((m, 3)), om[1]])
    f_all = np.vstack([f[0], rest_g, f[1]])
    t = np.arange(om_all.shape[0]) / FS
    e = simulate_exposure(t, om_all, f_all, g0=g[0][0], rest_f=g[1][-1], params="wada2018", rest_s=1500.0)
    assert r[msi_column("exposure_peak", "wada2018")] == pytest.approx(e.msi_peak, rel=1e-6)
    assert r[msi_column("exposure_end", "wada2018")] == pytest.approx(e.msi_end, rel=1e-6)


def test_recordings_without_wall_clock_need_the_manifests_order(tmp_path: Path) -> None:
    """Two recordings of one exposure on device clocks (epoch before 1990) and no `after`: the exposure
    is left empty with exposure_order_unknown; with `after` and `gap_before_s` it is chained."""
    D = _two_drives()
    first = D["t"] < 115.0
    _csv(tmp_path / "a.csv", D, first, epoch_ns=0)
    _csv(tmp_path / "b.csv", D, ~first, epoch_ns=0)
    _manifest(tmp_path, [("d1", "a.csv", [1, 2, 3]), ("d2", "b.csv", [4, 5, 6])])
    session = load_session(tmp_path)
    results = {d: analyse_drive(session, d) for d in session.drives}
    ex = analyse_exposures(session, results, resolve_options(session))
    assert math.isnan(ex.table.iloc[0][msi_column("exposure_peak", "wada2018")])
    assert [f.code for f in ex.findings] == ["exposure_order_unknown"]
    text = (tmp_path / "session.toml").read_text(encoding="utf-8")
    text = text.replace('id = "d2"\n', 'id = "d2"\nafter = "d1"\ngap_before_s = 30.0\n')
    (tmp_path / "session.toml").write_text(text, encoding="utf-8")
    session = load_session(tmp_path)
    ex = analyse_exposures(session, results, resolve_options(session))
    row = ex.table.iloc[0]
    assert row.drives == "d1,d2" and row[msi_column("exposure_peak", "wada2018")] > 0
    # the manifest's gap is from the first file's last vehicle sample to the second's first one
    assert row.gap_s == pytest.approx(30.0, abs=0.02)


def test_a_failed_drive_leaves_its_exposure_incomplete_as_an_error(tmp_path: Path) -> None:
    """exposure_incomplete: an error when a drive of the exposure failed (absent from the results), with
    the drive named; the info grade is only for recordings that cannot give a model (tests/
    test_can_findings.py, a CAN export alone)."""
    D = _two_drives()
    first = D["t"] < 115.0
    _csv(tmp_path / "a.csv", D, first)
    _csv(tmp_path / "b.csv", D, ~first)
    _manifest(tmp_path, [("d1", "a.csv", [1, 2, 3]), ("d2", "b.csv", [4, 5, 6])])
    session = load_session(tmp_path)
    results = {"d1": analyse_drive(session, "d1")}
    ex = analyse_exposures(session, results, resolve_options(session))
    assert math.isnan(ex.table.iloc[0][msi_column("exposure_peak", "wada2018")])
    (found,) = ex.findings
    assert found.code == "exposure_incomplete" and found.severity == "error"
    assert "no drive model for d2 (see its findings)" in found.message


def test_exposure_incomplete_reads_the_drives_not_recorded_roles(tmp_path: Path) -> None:
    """exposure_incomplete is ``info`` exactly for drives whose result records the role as one the vehicle
    IMU does not record (``DriveResult.not_recorded``, set where the findings are graded), whatever
    severity its missing-model findings carry: an ``info`` head_coverage alone does not make it so."""
    import dataclasses

    D = _two_drives()
    _csv(tmp_path / "a.csv", D, D["t"] < 1e9)
    _manifest(tmp_path, [("d1", "a.csv", [1, 2, 3, 4, 5, 6])])
    session = load_session(tmp_path)
    full = analyse_drive(session, "d1")
    role = str(full.drives["role"].iloc[0])
    assert full.not_recorded == () and role in full.drive_signals  # a drive that records everything
    info_cov = Code.HEAD_COVERAGE.finding("no head data", drive="d1", role=role, severity="info")
    for recorded, severity in (((), "error"), ((role,), "info")):
        no_model = dataclasses.replace(
            full, drive_signals={}, findings=[*full.findings, info_cov], not_recorded=recorded
        )
        ex = analyse_exposures(session, {"d1": no_model}, resolve_options(session))
        (found,) = [f for f in ex.findings if f.code == "exposure_incomplete"]
        assert found.severity == severity, (recorded, found)


def test_drive_that_starts_moving(tmp_path: Path) -> None:
    """A recording that starts at 10 m/s (the first 10 s cut off): `drive_started_moving` says how fast
    and until when, and the drive MSI covers the whole recording from its first sample."""
    D = make_drive(FS)
    sel = D.t >= 10.0
    t_ns = EPOCH_NS + np.rint(D.t[sel] * 1e9).astype(np.int64)
    s = build_stream(
        name="imu", t_ns=t_ns, acc=D.f[sel], gyr=D.omega[sel], quat=D.R[sel].as_quat(), reference_frame="ENU",
        extras={"speed": D.v[sel]},
    )  # fmt: skip
    write_columns_csv(tmp_path / "imu.csv", s, "msdata", decimals=None)
    _manifest(tmp_path, [("d1", "imu.csv", [1, 2, 3])])
    res = analyse_drive(load_session(tmp_path), "d1")
    moving = [f for f in res.findings if f.code == "drive_started_moving"]
    assert len(moving) == 1 and moving[0].severity == "warning"
    assert "10.0 m/s (36 km/h)" in moving[0].message
    assert "stopped at 93.9 s" in moving[0].message  # 104 s on the drive's clock, 10 s cut off
    row = res.drives.iloc[0]
    assert row.started_moving and row.start_s == pytest.approx(0.0, abs=1e-9)
    assert row.end_s == pytest.approx(D.t[sel][-1] - D.t[sel][0], abs=0.011)
    # a recording that starts stopped gets no such finding
    _csv_still = make_drive(FS)
    t_ns = EPOCH_NS + np.rint(_csv_still.t * 1e9).astype(np.int64)
    s = build_stream(
        name="imu",
        t_ns=t_ns,
        acc=_csv_still.f,
        gyr=_csv_still.omega,
        quat=_csv_still.R.as_quat(),
        reference_frame="ENU",
        extras={"speed": _csv_still.v},
    )
    write_columns_csv(tmp_path / "imu.csv", s, "msdata", decimals=None)
    res = analyse_drive(load_session(tmp_path), "d1")
    assert "drive_started_moving" not in {f.code for f in res.findings}
    assert not res.drives.iloc[0].started_moving


def test_drive_of_a_real_bag_spans_the_whole_recording(realdata: Path, tmp_path: Path) -> None:
    """robot_localization's test1.bag (395 s of a robot, no slalom): the drive MSI starts at the first
    sample and ends at the last, whatever the still periods (it used to start at the first one)."""
    bag = realdata / "ros1-robot_localization" / "test1.bag"
    (tmp_path / "session.toml").write_text(
        f"""[session]
name = "robot"

[analysis]
params = ["wada2018"]

[[sensors]]
id = "imu"
kind = "vehicle_imu"
format = "rosbag"
stream = "/imu/data"
mounting = "estimate"

[[participants]]
id = "P1"

[[drives]]
id = "d1"
condition = "road"
runs = [1]
driver = "P1"
vehicle_imu = {{ sensor = "imu", file = "{bag.as_posix()}" }}
head_orientation.driver = "vehicle"
""",
        encoding="utf-8",
    )
    res = analyse_drive(load_session(tmp_path), "d1")
    row = res.drives.iloc[0]
    assert row.start_s == pytest.approx(0.0, abs=0.011)
    assert row.end_s == pytest.approx(row.vehicle_end_s, abs=0.011)
    assert 390.0 < row.duration_s < 400.0
    assert np.isfinite(row[msi_column("drive_peak", "wada2018")])


def test_statistics_leave_out_a_drive_whose_runs_are_not_found(tmp_path: Path) -> None:
    """The mild drives of the sample with P03-mild's run windows put where the recording has none: that
    drive is critical, its two exposures (P03 driving, P04 riding) are unsound, and the driver vs
    passenger tests drop P03's and P04's pairs, naming the drive and the reason."""
    from sessions import make_session

    from msdata.runner import RunConfig, run_session

    mild = ["P01-mild", "P02-mild", "P03-mild", "P04-mild", "P05-mild", "P06-mild"]
    root = make_session(tmp_path / "s", mild)
    text = (root / "session.toml").read_text(encoding="utf-8")
    head, sep, rest = text.partition('id = "P03-mild"')
    block, nxt, tail = rest.partition("[[drives]]")
    windows = ", ".join(
        f"{{ run = {k}, start_s = {900.0 + 20 * k}, end_s = {910.0 + 20 * k} }}" for k in (1, 2, 3)
    )
    block = block.replace('method = "auto"', f"windows = [{windows}]")
    (root / "session.toml").write_text(head + sep + block + nxt + tail, encoding="utf-8")
    out = tmp_path / "out"
    outcome = run_session(RunConfig(session=root, out_dir=out, reports=False, command_line=("msdata", "run")))
    assert outcome.critical
    ex = pd.read_parquet(out / "exposures.parquet").set_index("exposure")
    assert not ex.loc["P03-mild-driver", "sound"] and not ex.loc["P04-mild-passenger", "sound"]
    assert "P03-mild: critical" in ex.loc["P03-mild-driver", "unsound_reason"]
    assert ex.drop(["P03-mild-driver", "P04-mild-passenger"]).sound.all()
    stats = pd.read_parquet(out / "stats.parquet")
    role = stats[stats.family == "msi_by_role"]
    assert len(role) and (role["n"] == 4).all()
    for dropped in role["dropped"]:
        assert "P03 (P03-mild: critical" in dropped and "P04 (P03-mild: critical" in dropped
    assert "P03 (P03-mild: critical" in (out / "stats.txt").read_text(encoding="utf-8")


# ---------------------------------------------------------------------------------------- follow-ups
def _equal_parts(a: Any, b: Any) -> None:
    """Two exposure parts (row, signals, findings) are the same."""
    assert a[0].keys() == b[0].keys()
    for k in a[0]:
        assert a[0][k] == b[0][k] or (a[0][k] != a[0][k] and b[0][k] != b[0][k]), k  # NaN equals NaN
    pd.testing.assert_frame_equal(a[1], b[1], check_exact=True)
    assert [(f.code, f.message) for f in a[2]] == [(f.code, f.message) for f in b[2]]


def test_follow_up_inputs_give_the_exposures_and_personal_models_of_the_whole_results() -> None:
    """The runner sends the follow-up tasks ``DriveResult.for_followups`` (no run signals, the cell's
    role only) instead of the whole result: every exposure of a chained cell and the participant's
    personal model are the same, computed in this process from either; and the two modules never read
    the run signals, so leaving them out cannot change what they compute."""
    import ast

    import msdata.pipeline.exposures as exposures_module
    import msdata.pipeline.personal as personal_module
    from msdata.pipeline.exposures import exposure_cell, exposure_cells
    from msdata.pipeline.personal import fit_group, personal_groups, personal_start

    for module in (exposures_module, personal_module):
        tree = ast.parse(Path(str(module.__file__)).read_text(encoding="utf-8"))
        assert not [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "signals"]
    session = load_session(SAMPLE)
    opts = resolve_options(session)
    cells = {k: v for k, v in exposure_cells(session).items() if k[0] == "P02"}
    drives = sorted({d for v in cells.values() for d in v})
    full = {d: analyse_drive(session, d, opts) for d in drives}
    assert any(len(v) > 1 for v in cells.values())  # a cell chaining two recordings
    for key, ds in cells.items():
        slim = {d: full[d].for_followups([key[2]]) for d in ds}
        assert all(not s.signals and set(s.drive_signals) == {key[2]} for s in slim.values())
        _equal_parts(exposure_cell(session, key, ds, slim, opts), exposure_cell(session, key, ds, full, opts))
    start = personal_start(session)
    results = [full[d] for d in drives]
    (group,) = [g for g in personal_groups(session, results) if g[0] == "P02"]
    a = fit_group(session, [r.for_followups() for r in results], group, start, ci=False)
    b = fit_group(session, results, group, start, ci=False)
    _same(a, b)


def _same(a: Any, b: Any) -> None:
    """``a`` and ``b`` hold the same values: dataclasses, mappings and sequences item by item, frames and
    arrays exactly (NaN equal to NaN)."""
    import dataclasses

    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b)
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name))
    elif isinstance(a, pd.DataFrame):
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    elif hasattr(a, "keys"):  # a dict or a read-only mapping
        assert list(a.keys()) == list(b.keys())
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    elif isinstance(a, float):
        assert a == b or (math.isnan(a) and math.isnan(b))
    else:
        assert a == b
