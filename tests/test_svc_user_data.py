"""``msdata validate --data FILE``: reading and checking a user's file, the Kaplan–Meier maths, the
comparison with the model's MSI(t), and the command end to end (issue 25, items 1 and 2).

Independent references: hand-computed Kaplan–Meier and Greenwood sums, ``scipy.stats.ecdf`` on
``scipy.stats.CensoredData`` (KM and its log–log band), ``scipy.stats.binomtest`` (Wilson), direct runs of
``msdata.svc.simulate`` on stimuli built here from the formula, and the raw CSV read with pandas.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from typer.testing import CliRunner

from msdata.errors import ParameterError
from msdata.svc import simulate
from msdata.svc.stimuli import vertical_sine_stimuli
from msdata.svc.survival import censored_log_likelihood, kaplan_meier, km_distance, wilson_interval
from msdata.svc.user_data import UserDataError, read_user_data, user_stimuli

sys.path.insert(0, str(Path(__file__).parent))
import user_data_files

DATA = Path(__file__).parent / "data" / "user"
TTE = DATA / "heave_tte.csv"
G = 9.81


def _cli(*args: str) -> tuple[int, str, str]:
    from msdata.cli import _register, app

    _register()
    res = CliRunner().invoke(app, ["validate", *args])
    return res.exit_code, res.stdout, res.stderr


# ------------------------------------------------------------------------------------ example files


def test_committed_files_are_what_the_generator_writes() -> None:
    for name, make in user_data_files.FILES.items():
        assert (DATA / name).read_text(encoding="utf-8") == make(), name


def test_the_acceptance_file_has_49_subjects_in_two_heave_conditions_censored_at_120_min() -> None:
    raw = pd.read_csv(TTE, comment="#")
    assert len(raw) == 49 and raw["condition"].nunique() == 2 and set(raw["axis"]) == {"z"}
    assert raw["time_min"].max() == 120 and set(raw["event"]) == {0, 1}
    assert (raw.loc[raw["event"] == 0, "time_min"] == 120).sum() >= 5  # censored at the end
    assert (raw.loc[raw["event"] == 0, "time_min"] < 120).sum() >= 1  # and some dropouts


# ------------------------------------------------------------------------------------ Kaplan–Meier


def test_kaplan_meier_by_hand() -> None:
    km = kaplan_meier([1, 2, 2, 3, 4], [1, 1, 0, 1, 0])
    assert km.times.tolist() == [1, 2, 3]
    assert km.n_at_risk.tolist() == [5, 4, 2] and km.n_events.tolist() == [1, 1, 1]
    np.testing.assert_allclose(km.survival, [4 / 5, 4 / 5 * 3 / 4, 4 / 5 * 3 / 4 * 1 / 2], rtol=1e-15)
    green = np.cumsum([1 / (5 * 4), 1 / (4 * 3), 1 / (2 * 1)])
    np.testing.assert_allclose(km.greenwood, green, rtol=1e-15)
    z = stats.norm.ppf(0.975)
    se = np.sqrt(green) / np.abs(np.log(km.survival))
    np.testing.assert_allclose(km.low, km.survival ** np.exp(z * se), rtol=1e-12)
    np.testing.assert_allclose(km.high, km.survival ** np.exp(-z * se), rtol=1e-12)
    assert km.censor_times.tolist() == [2, 4] and km.follow_up == 4
    np.testing.assert_allclose(km.survival_at([0.5, 1, 2.5, 10]), [1.0, 0.8, 0.6, 0.3], rtol=1e-15)
    np.testing.assert_allclose(km.survival_before([1, 2, 3]), [1.0, 0.8, 0.6], rtol=1e-15)


@pytest.mark.filterwarnings("ignore:The confidence interval is undefined:RuntimeWarning")
def test_kaplan_meier_and_band_equal_scipy_on_censored_data_with_ties() -> None:
    rng = np.random.default_rng(7)
    t_event = np.ceil(rng.exponential(40.0, 60))
    t_cens = np.round(rng.uniform(10, 150, 60))
    event = t_event <= t_cens
    t = np.where(event, t_event, t_cens)
    km = kaplan_meier(t, event)
    ref = stats.ecdf(stats.CensoredData(uncensored=t[event], right=t[~event]))
    np.testing.assert_allclose(km.survival, ref.sf.evaluate(km.times), rtol=1e-12, atol=1e-14)
    band = ref.sf.confidence_interval(0.95, method="log-log")
    ok = np.isfinite(km.low)
    np.testing.assert_allclose(km.low[ok], band.low.evaluate(km.times)[ok], rtol=1e-9)
    np.testing.assert_allclose(km.high[ok], band.high.evaluate(km.times)[ok], rtol=1e-9)


def test_everyone_has_the_event_band_is_undefined_at_zero() -> None:
    km = kaplan_meier([1, 2, 3], [1, 1, 1])
    assert km.survival[-1] == 0 and math.isnan(km.low[-1]) and math.isnan(km.high[-1])


def test_bad_samples_refused() -> None:
    with pytest.raises(ParameterError, match="time-to-event"):
        kaplan_meier([1, -2], [1, 0])
    with pytest.raises(ParameterError, match="time-to-event"):
        kaplan_meier([1, 2], [1, 2])


def test_wilson_interval_equals_scipy() -> None:
    for k, n in ((0, 10), (3, 12), (14, 20), (20, 20)):
        lo, hi = wilson_interval(k / n, n)
        ref = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert float(lo) == pytest.approx(ref.low, abs=1e-12)
        assert float(hi) == pytest.approx(ref.high, abs=1e-12)


def test_censored_log_likelihood_of_an_exponential_by_hand() -> None:
    tau, delta = 30.0, 1.0
    ev, ce = np.array([5.0, 12.0, 40.0]), np.array([60.0, 60.0])

    def cdf(t: np.ndarray) -> np.ndarray:
        return 1.0 - np.exp(-t / tau)

    ll, floored = censored_log_likelihood(cdf(ev), cdf(ev - delta), cdf(ce))
    by_hand = sum(math.log(math.exp(-(t - 1) / tau) - math.exp(-t / tau)) for t in ev) + 2 * (-60 / tau)
    assert ll == pytest.approx(by_hand, rel=1e-12) and floored == 0
    ll0, floored0 = censored_log_likelihood(np.array([0.3]), np.array([0.3]), np.array([]))
    assert floored0 == 1 and ll0 == pytest.approx(math.log(1e-9))


def test_km_distance_sup_is_the_supremum_over_the_follow_up() -> None:
    km = kaplan_meier([2, 3, 3, 5, 8, 9, 10], [1, 1, 1, 0, 1, 1, 0])

    def model(t: np.ndarray) -> np.ndarray:
        return 100.0 * 0.8 * (1.0 - np.exp(-np.asarray(t) / 4.0))

    d = km_distance(km, model(km.times), float(model(np.array(km.follow_up))))
    grid = np.linspace(0.0, km.follow_up, 200001)
    brute = np.max(np.abs(100 * (1 - km.survival_at(grid)) - model(grid)))
    assert d["max_abs_km_pct"] == pytest.approx(brute, abs=1e-3)
    e = model(km.times) - km.incidence_pct()
    assert d["rmse_km_pct"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
    lo, hi = km.incidence_band_pct()
    assert d["n_in_band"] == int(np.sum((model(km.times) >= lo) & (model(km.times) <= hi)))


# ----------------------------------------------------------------------------------- reading files


def test_reads_the_three_example_files() -> None:
    tte = read_user_data(TTE)
    assert tte.name == "heave_tte" and tte.kind == "time_to_event"
    assert [(c.label, c.n) for c in tte.conditions] == [("heave 0.2 Hz", 25), ("heave 0.25 Hz", 24)]
    c = tte.conditions[0]
    assert c.axis == "z" and c.freq_hz == 0.2 and c.a_rms_m_s2 == pytest.approx(0.234 * G)
    assert c.duration_s == 7200.0 and c.time_s.max() == 7200.0
    end = read_user_data(DATA / "incidence_end.csv")
    assert end.kind == "end" and [x.axis for x in end.conditions] == ["z", "z", "x", "y"]
    obs = end.observations()
    assert obs["t_min"].tolist() == [120, 60, 30, 30] and obs["n"].tolist() == [20, 20, 12, 12]
    tc = read_user_data(DATA / "incidence_time_course.csv")
    assert tc.kind == "time_course"
    assert tc.conditions[0].a_rms_m_s2 == 2.3 and tc.conditions[1].stimulus is not None
    assert tc.observations()["t_min"].tolist() == [10, 20, 30, 3, 6]


def test_sine_stimuli_per_axis_are_the_formula_and_z_is_vertical_sine_stimuli() -> None:
    data = read_user_data(DATA / "incidence_end.csv")
    stim = user_stimuli(data, dt_s=0.05)
    t = stim.t
    for i, (_, axis, f, a, *_rest) in enumerate(user_data_files.INCIDENCE_ROWS):
        want = np.zeros((t.size, 3))
        want[:, 2] = G
        want[:, "xyz".index(axis)] += math.sqrt(2) * a * G * np.sin(2 * math.pi * f * t)
        np.testing.assert_allclose(stim.f[i], want, rtol=0, atol=1e-12)
    ref = vertical_sine_stimuli([0.2], [0.234], duration_s=7200.0, dt_s=0.05)
    np.testing.assert_allclose(stim.f[0], ref.f[0], rtol=4e-16, atol=0)  # the same formula, to rounding
    assert np.all(stim.omega == 0)
    assert (stim.obs_time_s / 60).tolist() == [120, 60, 30, 30]


def test_stimulus_file_is_interpolated_onto_the_grid() -> None:
    data = read_user_data(DATA / "incidence_time_course.csv")
    stim = user_stimuli(data, dt_s=0.01)
    t = stim.t[stim.t <= 360.0]
    a, f = user_data_files.STIMULUS_A_RMS_M_S2, user_data_files.STIMULUS_FREQ_HZ
    want = G + math.sqrt(2) * a * np.sin(2 * math.pi * f * t)
    h = user_data_files.STIMULUS_STEP_S
    bound = math.sqrt(2) * a * (2 * math.pi * f) ** 2 * h**2 / 8 + 1e-6  # linear interpolation + rounding
    assert np.max(np.abs(stim.f[1, : t.size, 2] - want)) <= bound
    assert np.all(stim.f[1, : t.size, :2] == 0)


def _write(tmp_path: Path, text: str, name: str = "lab.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BAD_ROWS = """condition,axis,freq_hz,a_rms_g,duration_min,n,time_min,event
A,z,0.2,0.2,120,3,10,1
A,z,0.2,0.2,120,3,130,0
A,w,0.2,0.2,90,3,20,2
B,z,-1,0.3,60,,30,1
B,z,0.3,0.3,60,,abc,0
C,z,0.3,0.3,60
"""
BAD_EXPECTED = [
    ("line 3", "time_min", "after the end"),
    ("line 4", "axis", "'w'"),
    ("line 4", "event", "'2'"),
    ("line 5", "freq_hz", "'-1'"),
    ("line 6", "time_min", "'abc'"),
    ("line 7", "wrong number of fields", "found 5"),
    ("condition 'A'", "duration_min", "120.0, 90.0"),
]
"""One problem per bad cell: line 5's invalid freq_hz is not reported again as a disagreement with
line 6, and the empty n cells are allowed (n is optional in a time-to-event file)."""


def test_bad_rows_one_problem_each(tmp_path: Path) -> None:
    p = _write(tmp_path, BAD_ROWS)
    with pytest.raises(UserDataError) as info:
        read_user_data(p)
    problems = info.value.problems
    assert len(problems) == len(BAD_EXPECTED), "\n".join(problems)
    for line, field, found in BAD_EXPECTED:
        hits = [q for q in problems if line in q and field in q and found in q]
        assert len(hits) == 1, (line, field, found, problems)
    assert all(q.startswith(str(p)) for q in problems)
    assert not any("condition 'B' has several" in q for q in problems)


def test_bad_header_one_problem_each(tmp_path: Path) -> None:
    p = _write(tmp_path, "condition,axis,a_rms_g,a_rms_m_s2,n,incidence_pct,event,color\nA,z,1,1,2,3,1,red\n")
    with pytest.raises(UserDataError) as info:
        read_user_data(p)
    problems = info.value.problems
    keys = ["unknown columns", "'duration_min'", "two acceleration columns", "'freq_hz'", "two kinds"]
    assert len(problems) == len(keys), "\n".join(problems)
    for k in keys:
        assert sum(k in q for q in problems) == 1, (k, problems)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("", "empty file"),
        ("condition,axis,freq_hz,a_rms_g,duration_min,n,incidence_pct\n", "no data rows"),
        (
            "condition,axis,freq_hz,a_rms_g,duration_min,n,incidence_pct\nA,z,0.2,0.2,60,10,5\n"
            "A,z,0.2,0.2,60,10,7\n",
            "2 incidence rows",
        ),
        (
            "condition,axis,freq_hz,a_rms_g,duration_min,time_min,event,n\nA,z,0.2,0.2,60,5,1,3\n",
            "n does not match its subjects",
        ),
        (
            "condition,stimulus_file,duration_min,n,incidence_pct\nA,missing.csv,10,5,20\n",
            "no such file",
        ),
        (
            "condition,axis,freq_hz,a_rms_g,duration_min,time_min,event\nA,z,0.2,0.2,60,60,0\n",
            "no events",
        ),
        (
            "condition,axis,freq_hz,a_rms_g,duration_min,n,incidence_pct\nA,z,0.2,0.2,60,,5\n",
            "no n",
        ),
        (b"condition,n\n\xff\n", "not UTF-8 text"),
        (
            "condition,axis,freq_hz,a_rms_g,stimulus_file,duration_min,n,incidence_pct\n"
            "A,z,0.2,0.2,x.csv,10,5,20\n",
            "both a sine and a stimulus file",
        ),
    ],
)
def test_other_bad_files(tmp_path: Path, text: str | bytes, key: str) -> None:
    p = tmp_path / "lab.csv"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(UserDataError, match=re.escape(key)):
        read_user_data(p)


def test_cli_fit_on_an_unknown_dataset_names_the_user_ones() -> None:
    code, _, err = _cli("--data", str(DATA / "incidence_end.csv"), "--fit", "b", "--fit-on", "nope")
    assert code == 2 and "'incidence_end'" in err and "'mccauley1976_2h'" in err


def test_short_stimulus_file_refused(tmp_path: Path) -> None:
    _write(tmp_path, "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2\n0,0,0,9.81\n1,0,0,9.81\n", "stim.csv")
    p = _write(tmp_path, "condition,stimulus_file,duration_min,n,incidence_pct\nA,stim.csv,1,5,20\n")
    with pytest.raises(UserDataError, match=re.escape("stim.csv: stimulus shorter than the exposure")):
        read_user_data(p)


def test_cli_bad_file_exits_2_with_every_problem_and_no_traceback(tmp_path: Path) -> None:
    p = _write(tmp_path, BAD_ROWS)
    code, out, err = _cli("--data", str(p))
    assert code == 2 and out == ""
    lines = [x for x in err.splitlines() if x.startswith("  - ")]
    assert len(lines) == len(BAD_EXPECTED)
    assert "Traceback" not in err and "7 problems" in err


def test_user_dataset_name_may_not_be_a_bundled_one(tmp_path: Path) -> None:
    from msdata.svc.validation import validate

    p = _write(tmp_path, (DATA / "incidence_end.csv").read_text(), "mccauley1976_2h.csv")
    with pytest.raises(ParameterError, match="mccauley1976_2h"):
        validate("inoue2023", user_data=[read_user_data(p)], dt_s=0.05)


# ------------------------------------------------------------------------------- model comparison


def _direct_msi(freq_hz: float, a_rms_g: float, axis: str, times_s: np.ndarray, dt_s: float) -> np.ndarray:
    """The model's MSI at ``times_s`` from ``simulate`` on the formula's stimulus (built here)."""
    t = np.arange(round(7200.0 / dt_s) + 1) * dt_s
    f = np.zeros((t.size, 3))
    f[:, 2] = G
    f[:, "xyz".index(axis)] += math.sqrt(2) * a_rms_g * G * np.sin(2 * math.pi * freq_hz * t)
    msi = simulate(t, np.zeros_like(f), f, "inoue2023", method="rk4").msi
    return np.asarray(msi[np.rint(np.asarray(times_s) / dt_s).astype(int)])


@pytest.mark.filterwarnings("ignore:The confidence interval is undefined:RuntimeWarning")
def test_acceptance_time_to_event_file_through_the_cli(tmp_path: Path) -> None:
    """49 subjects, two heave conditions, censored at 120 min: KM curves, the model's MSI(t) and the
    error per condition, each against an independent computation."""
    out = tmp_path / "out"
    code, stdout, err = _cli("--data", str(TTE), "-p", "inoue2023", "--json", "-o", str(out))
    assert code == 0, err
    doc = json.loads(stdout)
    (rec,) = doc["records"]
    assert rec["dataset"] == "heave_tte" and rec["params"] == "inoue2023"
    raw = pd.read_csv(TTE, comment="#")
    conds = pd.DataFrame(rec["conditions"])
    surv = {r["condition"]: r for r in rec["survival"]}
    assert set(surv) == {"heave 0.2 Hz", "heave 0.25 Hz", "all"}
    km_csv = pd.read_csv(out / "validation_km.csv")
    curves = pd.read_csv(out / "validation_curves.csv")
    all_err = []
    for label, grp in raw.groupby("condition", sort=False):
        ev = grp["event"].to_numpy() == 1
        t = grp["time_min"].to_numpy(dtype=float)
        ref = stats.ecdf(stats.CensoredData(uncensored=t[ev], right=t[~ev]))
        times = np.unique(t[ev])
        f_km = 100 * (1 - ref.sf.evaluate(times))
        band = ref.sf.confidence_interval(0.95, method="log-log")
        sel = conds[conds["condition"] == label]
        np.testing.assert_allclose(sel["t_min"], times)
        np.testing.assert_allclose(sel["observed_pct"], f_km, rtol=1e-12)  # the KM curve
        k = km_csv[km_csv["condition"] == label]  # the band, as written (6 significant digits)
        np.testing.assert_allclose(k["incidence_low_pct"], 100 * (1 - band.high.evaluate(times)), rtol=1e-5)
        np.testing.assert_allclose(k["incidence_high_pct"], 100 * (1 - band.low.evaluate(times)), rtol=1e-5)
        f0, a0 = float(grp["freq_hz"].iloc[0]), float(grp["a_rms_g"].iloc[0])
        m = _direct_msi(f0, a0, "z", times * 60, 0.01)
        np.testing.assert_allclose(sel["predicted_pct"], m, rtol=1e-12)  # the model's MSI(t)
        c = curves[curves["condition"] == label]
        m_curve = _direct_msi(f0, a0, "z", c["t_min"].to_numpy() * 60, 0.01)
        np.testing.assert_allclose(c["predicted_pct"], m_curve, rtol=1e-5, atol=1e-9)  # CSV has 6 digits
        e = m - f_km
        all_err.append(e)
        s = surv[label]
        assert s["n"] == len(grp) and s["n_events"] == ev.sum() and s["n_censored"] == (~ev).sum()
        assert s["rmse_km_pct"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-10)  # the error
        ev_t, ce_t = t[ev] * 60, t[~ev] * 60
        p_ev = (_direct_msi(f0, a0, "z", ev_t, 0.01) - _direct_msi(f0, a0, "z", ev_t - 60, 0.01)) / 100
        p_ce = 1 - _direct_msi(f0, a0, "z", ce_t, 0.01) / 100
        ll = float(np.sum(np.log(p_ev)) + np.sum(np.log(p_ce)))
        assert s["loglik"] == pytest.approx(ll, rel=1e-10)
        assert s["n_floored"] == 0
    total = np.concatenate(all_err)
    assert surv["all"]["rmse_km_pct"] == pytest.approx(math.sqrt(np.mean(total**2)), rel=1e-10)
    assert surv["all"]["loglik"] == pytest.approx(
        surv["heave 0.2 Hz"]["loglik"] + surv["heave 0.25 Hz"]["loglik"]
    )
    assert rec["rmse_pct"] == pytest.approx(surv["all"]["rmse_km_pct"], rel=1e-12)
    for name in ("validation_heave_tte.png", "validation_heave_tte_km_1_heave-0.2-Hz.png",
                 "validation_heave_tte_km_2_heave-0.25-Hz.png", "validation_survival.csv"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    assert doc["kaplan_meier_band"].startswith("95 % pointwise, log-log")


def test_cli_resolution_constant_is_the_library_one() -> None:
    from msdata.cli.validate import RESOLUTION_MIN
    from msdata.svc import user_compare

    assert user_compare.RESOLUTION_MIN == RESOLUTION_MIN


def test_incidence_files_and_a_bundled_dataset_together() -> None:
    from msdata.svc.validation import validate

    users = [read_user_data(DATA / "incidence_end.csv"), read_user_data(DATA / "incidence_time_course.csv")]
    res = validate("inoue2023", "mccauley1976_time_course", dt_s=0.05, user_data=users)
    assert list(dict.fromkeys(res.summary["dataset"])) == [
        "mccauley1976_time_course", "incidence_end", "incidence_time_course"
    ]  # fmt: skip
    end = res.conditions[res.conditions["dataset"] == "incidence_end"]
    for row, (_, axis, f, a, dur, _n, _y) in zip(
        end.itertuples(), user_data_files.INCIDENCE_ROWS, strict=True
    ):
        want = _direct_msi(f, a, axis, np.array([dur * 60.0]), 0.05)[0]
        assert row.predicted_pct == pytest.approx(want, rel=1e-12)
    only_user = validate("inoue2023", dt_s=0.05, user_data=users[:1])
    assert set(only_user.summary["dataset"]) == {"incidence_end"}  # no bundled data unless asked


def test_fit_on_a_user_file_recovers_b_with_interval_and_leave_one_out(tmp_path: Path) -> None:
    from msdata.svc import fit, get_params
    from msdata.svc.user_compare import user_fit_data

    rows = [("a", 0.2, 0.2, 20), ("b", 0.3, 0.3, 30), ("c", 0.4, 0.35, 30)]
    truth = get_params("inoue2023").replace(b_m_s2=0.8)
    text = ["condition,axis,freq_hz,a_rms_g,duration_min,n,t_min,incidence_pct"]
    for label, f, a, dur in rows:
        times = np.array([10.0, dur]) * 60
        t = np.arange(round(dur * 60 / 0.05) + 1) * 0.05
        fz = np.zeros((t.size, 3))
        fz[:, 2] = G + math.sqrt(2) * a * G * np.sin(2 * math.pi * f * t)
        msi = simulate(t, np.zeros_like(fz), fz, truth, method="rk4").msi[np.rint(times / 0.05).astype(int)]
        text += [f"{label},z,{f},{a},{dur},25,{tm / 60:g},{y:.10f}" for tm, y in zip(times, msi, strict=True)]
    p = _write(tmp_path, "\n".join(text) + "\n")
    stim, observed = user_fit_data(read_user_data(p), dt_s=0.05)
    res = fit(stim, observed, "inoue2023", ["b"])
    assert res.params.b_m_s2 == pytest.approx(0.8, rel=1e-5)
    lo, hi = res.ci["b_m_s2"]
    assert lo <= 0.8 <= hi and res.loo_rmse_pct is not None and res.loo_rmse_pct < 0.01


def test_a_condition_without_events_and_the_figures_of_every_kind(tmp_path: Path) -> None:
    from msdata.svc.figures import write_validation
    from msdata.svc.validation import validate

    text = ["condition,axis,freq_hz,a_rms_g,duration_min,time_min,event"]
    text += [f"none,z,0.2,0.2,10,{t},0" for t in (4, 10, 10)]
    text += [f"some,y,0.2,0.2,10,{t},{e}" for t, e in ((3, 1), (5, 1), (10, 0))]
    users = [
        read_user_data(_write(tmp_path, "\n".join(text) + "\n", "small_tte.csv")),
        read_user_data(DATA / "incidence_end.csv"),
        read_user_data(DATA / "incidence_time_course.csv"),
    ]
    res = validate("inoue2023", dt_s=0.05, user_data=users)
    assert res.survival is not None
    none = res.survival[res.survival["condition"] == "none"].iloc[0]
    assert none["n_event_times"] == 0 and math.isnan(none["rmse_km_pct"]) and none["n_censored"] == 3
    curve = res.user_curves
    assert curve is not None
    c = curve[(curve["dataset"] == "small_tte") & (curve["condition"] == "none")].set_index("t_min")
    ll = sum(math.log(1 - c.loc[t, "predicted_pct"] / 100) for t in (4.0, 10.0, 10.0))
    assert none["loglik"] == pytest.approx(ll, rel=1e-12)
    paths = write_validation(res, tmp_path / "out")
    for key in ("small_tte_png", "small_tte_km_1_png", "small_tte_km_2_png", "incidence_end_png",
                "incidence_time_course_png", "km_csv", "survival_csv", "curves_csv"):  # fmt: skip
        assert paths[key].stat().st_size > 0, key
    km = pd.read_csv(paths["km_csv"])
    assert km["condition"].tolist() == ["some", "some"] and km["n_at_risk"].tolist() == [3, 2]


def test_binomial_fit_takes_the_counts_from_the_users_incidence_file() -> None:
    from msdata.svc import fit
    from msdata.svc.user_compare import user_fit_data

    path = DATA / "incidence_end.csv"
    counts = pd.read_csv(path)["n"].to_numpy(dtype=float)  # one row per condition in this file
    code, out, err = _cli("--data", str(path), "-p", "inoue2023", "--fit", "b", "--loss", "binomial",
                          "--no-loo", "--no-ci", "--dt", "0.1", "--json")  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)["fit"]
    stim, observed = user_fit_data(read_user_data(path), dt_s=0.1)
    ref = fit(stim, observed, "inoue2023", ["b"], loss="binomial", n_subjects=counts, ci=False, loo=False)
    assert doc["values"]["b_m_s2"]["value"] == pytest.approx(ref.params.b_m_s2, rel=1e-9)
    assert doc["dispersion"] == pytest.approx(ref.dispersion, rel=1e-9) and doc["dispersion"] > 0
    # Kaplan–Meier points are not shares of n subjects; the file's n is not to be overridden
    for extra in (["--data", str(TTE)], ["--data", str(path), "--n-subjects", "20"]):
        code, _, err = _cli(*extra, "-p", "inoue2023", "--fit", "b", "--loss", "binomial", "--dt", "0.5")
        assert code == 2 and "Traceback" not in err
        assert ("not Kaplan–Meier points" in err) or ("bundled tables" in err)
