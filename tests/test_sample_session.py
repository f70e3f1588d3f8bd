"""The bundled sample session: reproducible (byte for byte with the packages it was made with, value by
value with any others), a valid manifest, every file readable, the
paper's design, and a truth.json whose conventions hold (checked here without msdata.align)."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from sample_compare import all_files, compare_trees
from scipy.spatial.transform import Rotation

import msdata
from msdata.errors import ParameterError
from msdata.simulate import SAMPLE_SEED, SampleDesign, make_sample_session
from msdata.simulate.sample_session import (
    TRUTH_CONVENTIONS,
    TruthSignals,
    generation_environment,
    truth_drive_metrics,
    truth_run_metrics,
)
from msdata.svc import simulate_exposure

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"


@pytest.fixture(scope="module")
def truth() -> dict:
    return json.loads((SAMPLE / "truth.json").read_text(encoding="utf-8"))


@dataclass
class Generated:
    out: Path
    truth: dict[str, Any]  # what make_sample_session returned
    signals: dict[str, dict[str, TruthSignals]]


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> Generated:
    out = tmp_path_factory.mktemp("sample")
    signals: dict[str, dict[str, TruthSignals]] = {}
    truth = make_sample_session(out, seed=SAMPLE_SEED, signals=signals)
    return Generated(out, truth, signals)


@pytest.fixture(scope="module")
def regenerated(generated) -> Path:
    return generated.out


_all_files = all_files


def test_regeneration_reproduces_the_committed_sample(truth, regenerated):
    """Byte for byte in the environment truth.json was generated in (same Python, package releases,
    machine and NumPy SIMD features); in any other, value by value: text identical, numbers to 1e-9
    relative or one unit of the last printed digit (tests/sample_compare.py)."""
    same = truth["generated_with"] == generation_environment()
    committed = _all_files(SAMPLE)
    assert committed == _all_files(regenerated)
    if same:
        differ = [f for f in committed if (SAMPLE / f).read_bytes() != (regenerated / f).read_bytes()]
        assert differ == [], f"regenerate with: python pipelines/make_sample_session.py ({differ[:5]})"
    differences = compare_trees(SAMPLE, regenerated, rel=1e-9)
    assert differences == [], "\n".join(differences[:20])


def test_value_comparison_sees_a_changed_value(tmp_path):
    """The value-by-value comparison is not blind: a number changed beyond 1e-9, a word changed, a
    3-decimal value moved by two units of its last digit are each reported; one unit is not."""
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
    (a / "x.txt").write_text("v = 0.1234567891\tw 22.327\n", encoding="utf-8")
    (b / "x.txt").write_text("v = 0.1234567891\tw 22.328\n", encoding="utf-8")
    assert compare_trees(a, b) == []
    (b / "x.txt").write_text("v = 0.1234567991\tw 22.329\n", encoding="utf-8")
    assert len(compare_trees(a, b)) == 2
    (b / "x.txt").write_text("u = 0.1234567891\tw 22.327\n", encoding="utf-8")
    assert "text differs" in compare_trees(a, b)[0]
    (a / "t.json").write_text(json.dumps({"generated_with": {"numpy": "1"}, "k": [0.1, 2]}), encoding="utf-8")
    (b / "t.json").write_text(json.dumps({"generated_with": {"numpy": "2"}, "k": [0.1, 3]}), encoding="utf-8")
    assert [d for d in compare_trees(a, b) if "t.json" in d] == ["t.json:/k[1]: 2 against 3"]


def test_truth_records_the_generation_environment(truth):
    env = truth["generated_with"]
    assert set(env) == set(generation_environment())
    assert set(env["packages"]) >= {"numpy", "scipy", "pandas", "numba"}


def test_size_budget():
    total = sum((SAMPLE / f).stat().st_size for f in _all_files(SAMPLE))
    assert total <= 5_100_000  # 5 MB of recordings, plus the truth of the 24 exposures (issue 21)


def test_manifest_validates_and_has_the_papers_design(truth):
    from msdata.session import load_session

    sess = load_session(SAMPLE)
    assert len(sess.participants) == 6
    rows = [
        (d.condition, run, role, pid)
        for d in sess.drives.values()
        for run in d.runs
        for role, pid in (("driver", d.driver), ("passenger", d.passenger))
    ]
    df = pd.DataFrame(rows, columns=["condition", "run", "role", "participant"])
    # each participant: once driver and once passenger, 3 runs per condition in each role
    counts = df.groupby(["participant", "role", "condition"]).size()
    assert (counts == 3).all() and len(counts) == 6 * 2 * 2
    assert set(df["condition"]) == {"mild", "hard"}
    drives = list(sess.drives.values())
    pairs = {(d.driver, d.passenger) for d in drives}
    assert len(pairs) == 6
    assert {d.driver for d in drives} == {d.passenger for d in drives}
    assert set(truth["drives"]) == set(sess.drives)
    # every data file the manifest names exists in the folder
    assert all(p.is_file() for p in sess.input_files())
    formats = {v["format"] for v in truth["drives"].values()}
    assert formats == {"text", "rosbag", "mcap"}


def test_every_file_loads(truth):
    data = [f for f in truth["files"] if not f.endswith((".toml", ".json", ".md", "/ratings.csv"))]
    assert len(data) > 60
    kinds = {"xsens": 0, "columns": 0, "rosbag1": 0, "mcap": 0}
    for f in data:
        streams = msdata.load(SAMPLE / f)
        assert streams, f
        for s in streams:
            kinds[s.format] = kinds.get(s.format, 0) + 1
            assert s.n_samples > 100
    assert all(kinds[k] > 0 for k in ("xsens", "columns", "rosbag1", "mcap")), kinds


def test_realism_lost_packets_and_clocks(truth):
    drive = truth["drives"]["P01-mild"]
    s = msdata.load_stream(SAMPLE / drive["vehicle_file"])
    assert s.start_ns == drive["vehicle_epoch_ns"]
    lost = next(f for f in s.findings if f.code == "lost_packets")
    assert lost.count == drive["lost_samples"]["vehicle_imu"]["count"] > 0
    drifts = [c["drift_ppm"] for d in truth["drives"].values() for c in d["clocks"].values()]
    assert max(abs(x) for x in drifts) > 20  # device clocks really drift
    offsets = [c["offset_s"] for d in truth["drives"].values() for c in d["clocks"].values()]
    assert len({round(o, 6) for o in offsets}) == len(offsets)  # every device has its own offset


def test_vehicle_imu_mounting_from_gravity(truth):
    """The still period's mean specific force points along the true mounting's vertical."""
    drive = truth["drives"]["P03-hard"]
    s = msdata.load_stream(SAMPLE / drive["vehicle_file"])
    st = drive["still_windows_s"][0]
    sel = (s.t >= st["start_s"]) & (s.t <= st["end_s"])
    f = s.acc[sel].mean(axis=0)
    w, x, y, z = truth["vehicle_imu_mounting"]["true_quat_wxyz"]
    vehicle_from_sensor = Rotation.from_quat([x, y, z, w])
    up_in_sensor = vehicle_from_sensor.inv().apply([0.0, 0.0, 1.0])
    angle = np.degrees(np.arccos(np.dot(f / np.linalg.norm(f), up_in_sensor)))
    assert angle < 0.5
    # and the nominal −90° about z of the manifest is the right guess for the forward axis
    nominal = Rotation.from_euler("z", -90.0, degrees=True)
    assert (nominal.inv() * vehicle_from_sensor).magnitude() < np.radians(5.0)


def _head_yaw_rate(s: msdata.Stream) -> tuple[np.ndarray, np.ndarray]:
    # world-vertical rate of the sensor's yaw: unwrap of the Z-Y-X yaw of reference_from_sensor
    yaw = np.unwrap(Rotation.from_quat(s.quat).as_euler("ZYX")[:, 0])
    tau = s.t + s.epoch_ns * 1e-9
    return tau, np.gradient(yaw, tau)


def test_clock_truth_aligns_head_and_vehicle_yaw_rate(truth):
    """Mapping the IC3 times with truth.json's offset/drift makes its yaw rate coincide with the vehicle's.

    Independent of msdata.align: cross-correlation by hand on the mapped times."""
    drive = truth["drives"]["P04-mild"]
    v = msdata.load_stream(SAMPLE / drive["vehicle_file"])
    tv = v.t
    # vehicle yaw rate about the earth vertical from the Xsens orientation (ENU)
    yaw_v = np.unwrap(Rotation.from_quat(v.quat).as_euler("ZYX")[:, 0])
    rate_v = np.gradient(yaw_v, tv)
    for role in ("driver", "passenger"):
        h = msdata.load_stream(SAMPLE / f"raw/P04-mild/ic3_{role}.csv")
        tau, rate_h = _head_yaw_rate(h)
        rate_h = -rate_h  # NED yaw is clockwise from above: the opposite sense of ENU yaw
        c = drive["clocks"][f"head_orientation.{role}"]
        t_ref = tau + c["offset_s"] + c["drift_ppm"] * 1e-6 * (tau - c["tau0_s"])
        t_on_v = t_ref - v.start_ns * 1e-9
        grid = np.arange(max(tv[0], t_on_v[0]) + 1, min(tv[-1], t_on_v[-1]) - 1, 0.01)
        a = np.interp(grid, tv, rate_v)
        lags = np.arange(-40, 41)  # ±0.4 s
        r = [
            np.corrcoef(a[40:-40], np.interp(grid + lag * 0.01, t_on_v, rate_h)[40:-40])[0, 1] for lag in lags
        ]
        best = lags[int(np.argmax(r))] * 0.01
        assert abs(best) <= 0.05, (role, best)
        assert max(r) > 0.8


def test_truth_metrics_show_the_papers_findings(truth):
    rows = [dict(condition=d["condition"], **m) for d in truth["drives"].values() for m in d["run_metrics"]]
    df = pd.DataFrame(rows)
    assert len(df) == 6 * 2 * 3 * 2
    by = df.groupby(["condition", "role"])
    corr = by["corr_lat_acc_head_roll"].mean()
    # drivers: strong negative correlation; passengers: low positive on average, sometimes negative
    assert (corr.xs("driver", level="role") < -0.6).all()
    assert corr.xs("passenger", level="role").between(0.0, 0.7).all()
    assert (df.loc[df["role"] == "passenger", "corr_lat_acc_head_roll"] < 0).any()
    assert (df.loc[df["role"] == "driver", "corr_lat_acc_head_roll"] < 0).all()
    # RMS lateral acceleration vs the paper: 1.83 (SD 0.16) and 3.45 (SD 0.64) m/s²
    rms = df[df["role"] == "driver"].groupby("condition")["rms_lat_acc_m_s2"].mean()
    assert rms["mild"] == pytest.approx(1.83, abs=0.3)
    assert rms["hard"] == pytest.approx(3.45, abs=0.7)
    # predicted MSI: drivers below passengers in most pairs (the paper, Sec. 4.2.2)
    m = df.pivot_table(index=["condition", "participant"], columns="role", values="msi_end_pct__wada2018")
    assert (df["msi_end_pct__wada2018_driver"] < df["msi_end_pct__wada2018"]).all()
    assert m["driver"].mean() < m["passenger"].mean()


def test_design_validation():
    with pytest.raises(ParameterError, match="n_participants"):
        make_sample_session(Path("unused"), design=SampleDesign(n_participants=1))


# ------------------------------------------------------------------------------ truth definitions
def _nan_to_none(x: Any) -> Any:
    return None if isinstance(x, float) and not math.isfinite(x) else x


def _run_window(sig: TruthSignals, run: int) -> slice:
    _, t0, t1 = next(r for r in sig.runs if r[0] == run)
    idx = np.flatnonzero((sig.t_s >= t0) & (sig.t_s <= t1))  # inclusive at both edges
    assert idx.size and np.all(np.diff(idx) == 1)
    return slice(int(idx[0]), int(idx[-1]) + 1)


def _by_hand(sig: TruthSignals, sel: slice) -> dict[str, np.ndarray]:
    """The head-frame model input and the metric signals, through rotation matrices (not through
    msdata.frames or SciPy's Euler angles, as the generator does)."""
    Rh = sig.world_from_head[sel].as_matrix()  # world_from_head, (n, 3, 3)
    Rv = sig.world_from_vehicle[sel].as_matrix()
    f_w = sig.f_imu_world[sel]
    rel = np.einsum("nji,njk->nik", Rv, Rh)  # vehicle_from_head = Rvᵀ Rh
    return {
        "t": sig.t_s[sel],
        "a_y": np.einsum("nji,nj->ni", Rv, f_w)[:, 1],  # Rvᵀ f
        "f": np.einsum("nji,nj->ni", Rh, f_w),  # Rhᵀ f
        "g": sig.gravity_m_s2 * Rh[:, 2, :],  # Rhᵀ (0, 0, g): the third row of Rh
        "omega": sig.omega_head[sel],
        "roll": np.arctan2(Rh[:, 2, 1], Rh[:, 2, 2]),  # Z-Y-X: R[2] = (−sθ, cθ sφ, cθ cφ)
        "roll_rel": np.arctan2(rel[:, 2, 1], rel[:, 2, 2]),
    }


def _msi_by_hand(x: dict[str, np.ndarray], params: str):
    """The exposure with the truth's rest scheme (fixed RK4 steps: the committed sample's)."""
    return simulate_exposure(
        x["t"] - x["t"][0], x["omega"], x["f"], g0=x["g"][0], rest_f=x["g"][-1], params=params, rest_s=1500.0,
        rest_scheme="fixed",
    )  # fmt: skip


def _quarter_period_s(a: np.ndarray, fs: float) -> float:
    """A quarter of the period of a's periodogram peak in 0.05–2 Hz (Hann window, zero-padded 16×), at
    most 1 s: the analysis' default lag range, by NumPy's FFT."""
    n = 16 * a.size
    spec = np.abs(np.fft.rfft((a - a.mean()) * np.hanning(a.size), n)) ** 2
    f = np.fft.rfftfreq(n, 1 / fs)
    band = (f >= 0.05) & (f <= 2.0)
    return min(1.0, 0.25 / float(f[band][np.argmax(spec[band])]))


def _best_integer_lag(a: np.ndarray, b: np.ndarray, fs: float, max_lag_s: float) -> tuple[float, float]:
    """The strongest lobe (a local maximum of |r| not on the range's edge) of r(a(t), b(t + L)) over the
    whole-sample lags within ±max_lag_s, by np.corrcoef per lag."""
    k = int(np.floor(max_lag_s * fs + 1e-6))
    lags = np.arange(-k, k + 1)
    r = np.array(
        [
            np.corrcoef(*((a[: a.size - g], b[g:]) if g >= 0 else (a[-g:], b[: b.size + g])))[0, 1]
            for g in lags
        ]
    )
    m = np.abs(r)
    inner = [i for i in range(1, m.size - 1) if m[i] >= m[i - 1] and m[i] >= m[i + 1]]
    i = max(inner, key=lambda j: m[j]) if inner else int(np.argmax(m))
    return float(lags[i] / fs), float(r[i])


@pytest.mark.parametrize(
    ("drive", "run", "role"), [("P03-hard", 2, "passenger"), ("P02-hard-run1", 1, "driver")]
)
def test_truth_run_metrics_by_an_independent_route(generated, drive, run, role):
    """The truth's run metrics recomputed from the truth signals with matrices and NumPy (this machine's
    generation; the committed truth.json equals it to 1e-9: test_regeneration_reproduces_...)."""
    truth = generated.truth
    sig = generated.signals[drive][role]
    row = next(m for m in truth["drives"][drive]["run_metrics"] if m["run"] == run and m["role"] == role)
    sel = _run_window(sig, run)
    x = _by_hand(sig, sel)
    fs = 1.0 / float(sig.t_s[1] - sig.t_s[0])
    assert fs == pytest.approx(200.0)
    _, t0, t1 = next(r for r in sig.runs if r[0] == run)
    assert row["start_s"] == sig.vehicle_offset_s + sig.vehicle_scale * t0
    assert row["end_s"] == sig.vehicle_offset_s + sig.vehicle_scale * t1
    w = next(w for w in truth["drives"][drive]["run_windows_s"] if w["run"] == run)
    assert (w["start_s"], w["end_s"]) == (row["start_s"], row["end_s"])
    assert row["n_samples"] == x["t"].size
    deg = np.degrees
    assert row["rms_head_roll_deg"] == pytest.approx(deg(np.sqrt(np.mean(x["roll"] ** 2))), rel=1e-10)
    assert row["rms_head_roll_demeaned_deg"] == pytest.approx(deg(np.std(x["roll"])), rel=1e-10)
    assert row["mean_head_roll_deg"] == pytest.approx(deg(np.mean(x["roll"])), rel=1e-10)
    assert row["rms_head_roll_rel_deg"] == pytest.approx(deg(np.sqrt(np.mean(x["roll_rel"] ** 2))), rel=1e-10)
    assert row["corr_lat_acc_head_roll"] == pytest.approx(np.corrcoef(x["a_y"], x["roll"])[0, 1], abs=1e-12)
    assert row["corr_lat_acc_head_roll_rel"] == pytest.approx(
        np.corrcoef(x["a_y"], x["roll_rel"])[0, 1], abs=1e-12
    )
    assert row["rms_lat_acc_m_s2"] == pytest.approx(np.sqrt(np.mean(x["a_y"] ** 2)), rel=1e-12)
    lag, peak = _best_integer_lag(x["a_y"], x["roll"], fs, _quarter_period_s(x["a_y"], fs))
    assert abs(row["xcorr_lag_s"] - lag) <= 1.0 / fs  # refined around the best integer lag
    assert row["xcorr_peak"] == pytest.approx(peak, abs=1e-10)
    for p in ("wada2018", "wada2018_driver"):
        e = _msi_by_hand(x, p)
        assert row[f"msi_end_pct__{p}"] == pytest.approx(e.msi_end, rel=1e-9)
        assert row[f"msi_peak_pct__{p}"] == pytest.approx(e.msi_peak, rel=1e-9)
        assert row[f"msi_peak_time_s__{p}"] == pytest.approx(e.peak_time_s, rel=1e-4)  # vehicle clock
        assert 0 < row[f"msi_end_pct__{p}"] < row[f"msi_peak_pct__{p}"]


def test_truth_drive_msi_by_an_independent_route(generated):
    truth = generated.truth
    drive = "P01-mild"
    for role in ("driver", "passenger"):
        sig = generated.signals[drive][role]
        row = next(m for m in truth["drives"][drive]["drive_metrics"] if m["role"] == role)
        x = _by_hand(sig, slice(None))  # the drive MSI starts at the recording's first sample (issue 21)
        assert row["start_s"] == pytest.approx(
            sig.vehicle_offset_s + sig.vehicle_scale * x["t"][0], abs=1e-12
        )
        assert row["start_s"] < truth["drives"][drive]["still_windows_s"][0]["start_s"]
        assert row["end_s"] == pytest.approx(
            sig.vehicle_offset_s + sig.vehicle_scale * sig.t_s[-1], abs=1e-12
        )
        for p in ("wada2018", "wada2018_driver"):
            e = _msi_by_hand(x, p)
            assert row[f"msi_drive_end_pct__{p}"] == pytest.approx(e.msi_end, rel=1e-9)
            assert row[f"msi_drive_peak_pct__{p}"] == pytest.approx(e.msi_peak, rel=1e-9)
            when = sig.vehicle_offset_s + sig.vehicle_scale * (x["t"][0] + e.peak_time_s)
            assert row[f"msi_drive_peak_time_s__{p}"] == pytest.approx(when, abs=1e-6)
            # the model keeps rising after the last run: the peak comes minutes after the drive
            assert row[f"msi_drive_peak_time_s__{p}"] > row["end_s"] + 300
        still = np.zeros(sig.t_s.size, dtype=bool)
        for a, b in sig.stills:
            still |= (sig.t_s >= a) & (sig.t_s <= b)
        rest = _by_hand(sig, slice(None))["roll"][still]
        assert row["head_roll_at_rest_deg"] == pytest.approx(np.degrees(rest.mean()), rel=1e-10)


def test_truth_json_holds_exactly_the_computed_values(generated):
    """No rounding between the computation and the file: the truth.json the generator wrote equals what
    it returns, and its metric rows equal the truth functions' floats bit for bit (one machine, one
    process; the committed file is compared value by value in test_regeneration_...)."""
    written = json.loads((generated.out / "truth.json").read_text(encoding="utf-8"))
    truth = generated.truth
    assert written == truth
    for drive in ("P01-mild", "P05-hard-run3"):
        sigs = generated.signals[drive]
        for row in truth["drives"][drive]["run_metrics"]:
            fresh = truth_run_metrics(sigs[row["role"]], row["run"])
            assert {k: row[k] for k in fresh} == {k: _nan_to_none(v) for k, v in fresh.items()}
        for row in truth["drives"][drive]["drive_metrics"]:
            fresh = truth_drive_metrics(sigs[row["role"]])
            assert {k: row[k] for k in fresh} == {k: _nan_to_none(v) for k, v in fresh.items()}


def test_truth_json_floats_round_trip(truth):
    text = (SAMPLE / "truth.json").read_text(encoding="utf-8")

    def no_constants(name: str) -> None:
        raise AssertionError(f"non-standard JSON constant {name} in truth.json")

    assert json.loads(text, parse_constant=no_constants) == truth

    def floats(x: Any):
        if isinstance(x, dict):
            for v in x.values():
                yield from floats(v)
        elif isinstance(x, list):
            for v in x:
                yield from floats(v)
        elif isinstance(x, float):
            yield x

    values = list(floats(truth))
    assert len(values) > 3000
    assert all(json.loads(json.dumps(v)) == v for v in values)
    # the epoch-scale clock values keep their sub-millisecond part (rounding to 10 digits lost 0.1 s)
    ros = [
        c
        for d in truth["drives"].values()
        if d["format"] != "text"
        for c in d["clocks"].values()
        if abs(c["offset_s"]) > 1e9 or c["tau0_s"] > 1e9
    ]
    assert ros
    for c in ros:
        big = c["offset_s"] if abs(c["offset_s"]) > 1e9 else c["tau0_s"]
        assert big != round(big, 3)


def test_json_writer_is_exact():
    from msdata.simulate.sample_manifest import dump_json

    values = {
        "epoch": 1528786800.1234567,
        "third": 0.1 + 0.2,
        "tiny": 5e-324,
        "np": np.float64(2.0) / 3.0,
        "nan": float("nan"),
        "inf": np.float64("inf"),
        "int": np.int64(7),
        "flag": np.bool_(True),
        "list": [1e300, -0.0, (1 / 3,)],
    }
    back = json.loads(dump_json(values))
    assert back["epoch"] == 1528786800.1234567
    assert back["third"] == 0.1 + 0.2
    assert back["tiny"] == 5e-324
    assert back["np"] == float(np.float64(2.0) / 3.0)
    assert back["nan"] is None and back["inf"] is None
    assert back["int"] == 7 and back["flag"] is True
    assert back["list"] == [1e300, -0.0, [1 / 3]]


def test_clock_reference_times_are_the_files_times(truth):
    """tau0_s of a device clock is its first sample's time exactly as the file holds it (ms decimals)."""
    for drive in ("P04-mild", "P06-hard"):
        d = truth["drives"][drive]
        for key, c in d["clocks"].items():
            kind, role = key.split(".")
            name = "ic3" if kind == "head_orientation" else "waa"
            s = msdata.load_stream(SAMPLE / f"raw/{drive}/{name}_{role}.csv")
            assert c["tau0_s"] == s.start_ns / 1e9, key


def test_manifest_windows_and_stills_are_exact(truth):
    manifest = tomllib.loads((SAMPLE / "session.toml").read_text(encoding="utf-8"))
    declared = 0
    for d in manifest["drives"]:
        t = truth["drives"][d["id"]]
        seg = d.get("segmentation", {})
        if "windows" in seg:
            declared += 1
            assert seg["windows"] == t["run_windows_s"]  # floats equal bit for bit
        if "still" in d:
            assert d["still"] == t["still_windows_s"][0]
    assert declared == 2


def test_truth_conventions_are_stated(truth):
    conv = truth["conventions"]
    assert conv == {**TRUTH_CONVENTIONS, "gravity_m_s2": conv["gravity_m_s2"]}
    readme = " ".join((SAMPLE / "README.md").read_text(encoding="utf-8").split())
    for key, text in TRUTH_CONVENTIONS.items():
        assert f"`{key}`: {text}" in readme
    row = truth["drives"]["P01-mild"]["run_metrics"][0]
    for field in (
        "rms_head_roll_demeaned_deg",
        "corr_lat_acc_head_roll_rel",
        "xcorr_peak",
        "msi_peak_pct__wada2018",
    ):
        assert field in row and f"`{field}`" in readme
    assert "`msi_drive_peak_time_s__wada2018_driver`" in readme


# --------------------------------------------------------------------------- truth properties
def _with_head(sig: TruthSignals, world_from_head: Rotation) -> TruthSignals:
    return TruthSignals(**{**sig.__dict__, "world_from_head": world_from_head})


def test_truth_of_a_head_rigid_with_the_car(generated):
    """Exactly compliant (head = vehicle orientation): the relative roll is constant, so its correlation
    is undefined; the earth roll is the vehicle's (rolls outward: r > 0)."""
    sig = generated.signals["P01-mild"]["passenger"]
    rigid = truth_run_metrics(_with_head(sig, sig.world_from_vehicle), 2)
    assert math.isnan(rigid["corr_lat_acc_head_roll_rel"])
    assert rigid["rms_head_roll_rel_deg"] < 1e-9
    assert rigid["rms_head_roll_deg"] == pytest.approx(rigid["rms_vehicle_roll_deg"], rel=1e-12)
    assert rigid["corr_lat_acc_head_roll"] > 0.9
    # a head exactly upright (yawing with the car only): no roll at all, nothing to correlate
    yaw = sig.world_from_vehicle.as_euler("ZYX")[:, 0]
    upright = truth_run_metrics(_with_head(sig, Rotation.from_euler("z", yaw[:, None])), 2)
    assert upright["rms_head_roll_deg"] == 0.0
    assert math.isnan(upright["corr_lat_acc_head_roll"]) and math.isnan(upright["xcorr_peak"])
    assert upright["rms_head_roll_rel_deg"] == pytest.approx(upright["rms_vehicle_roll_deg"], rel=1e-6)
    assert upright["corr_lat_acc_head_roll_rel"] < -0.9  # relative to the car it rolls inward


def test_truth_matches_the_analysis_where_the_windows_are_declared(truth):
    """The analysis of the drives with declared (exact) run windows recovers the truth: the same
    definitions, measured through the sensors' noise, mountings and clocks."""
    from msdata.pipeline import analyse_drive
    from msdata.session import load_session

    session = load_session(SAMPLE)
    for drive in ("P02-hard-run1", "P05-hard-run3"):
        res = analyse_drive(session, drive)
        assert not res.critical
        got = res.metrics.set_index(["run", "role"])
        for row in truth["drives"][drive]["run_metrics"]:
            m = got.loc[(row["run"], row["role"])]
            assert m["start_s"] == row["start_s"] and m["end_s"] == row["end_s"]
            assert m["rms_lat_acc_m_s2"] == pytest.approx(row["rms_lat_acc_m_s2"], rel=0.03)
            assert m["rms_head_roll_demeaned_deg"] == pytest.approx(
                row["rms_head_roll_demeaned_deg"], rel=0.05
            )
            assert m["corr_lat_acc_head_roll"] == pytest.approx(row["corr_lat_acc_head_roll"], abs=0.1)
            for p in ("wada2018", "wada2018_driver"):
                assert m[f"msi_peak_pct__{p}"] == pytest.approx(row[f"msi_peak_pct__{p}"], rel=0.1)
        drives = res.drives.set_index("role")
        for row in truth["drives"][drive]["drive_metrics"]:
            m = drives.loc[row["role"]]
            for p in ("wada2018", "wada2018_driver"):
                assert m[f"msi_drive_peak_pct__{p}"] == pytest.approx(
                    row[f"msi_drive_peak_pct__{p}"], rel=0.05
                )
