"""The model against human data (msdata.svc.validation, msdata validate): the packaged tables against the
shared CSV files, the stimuli against the formula, predictions against ``simulate`` run condition by
condition, the author's published reference number, the summary metrics against NumPy/SciPy, and the
command line."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from typer.testing import CliRunner

from msdata.errors import ParameterError
from msdata.svc import get_params, simulate
from msdata.svc.human_data import DATASETS, MEAN_ABS_TO_RMS, load_observations
from msdata.svc.stimuli import predict_incidence, vertical_sine_stimuli
from msdata.svc.validation import frequency_curves, published_stimuli, time_course_curves, validate

G = 9.81
ROOT = Path(__file__).resolve().parents[1]
HUMAN = Path(os.environ.get("MSDATA_SHARED", ROOT.parent / "shared")) / "data" / "human"  # as conftest.SHARED


def _sine(freq_hz: float, a_rms_g: float, T: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The README's stimulus, written out here independently of the package."""
    t = np.arange(round(T / dt) + 1) * dt
    f = np.zeros((t.size, 3))
    f[:, 2] = G + math.sqrt(2) * a_rms_g * G * np.sin(2 * math.pi * freq_hz * t)
    return t, f


# ----------------------------------------------------------------------------------------- the data


@pytest.fixture(scope="module")
def human() -> Path:
    if not HUMAN.is_dir():
        pytest.skip(f"shared human data not available at {HUMAN}")
    return HUMAN


def test_packaged_tables_equal_the_shared_files(human: Path) -> None:
    grid = pd.read_csv(human / "mccauley1976_2h_vertical.csv")
    tc = pd.read_csv(human / "mccauley1976_time_course.csv")
    o74 = pd.read_csv(human / "ohanlon1974_2h_vertical.csv")
    ours = load_observations()
    g = ours[ours.dataset == "mccauley1976_2h"]
    np.testing.assert_array_equal(g[["a_rms_g", "freq_hz", "observed_pct"]].to_numpy(), grid.to_numpy())
    assert set(g.t_min) == {120.0}
    c = ours[ours.dataset == "mccauley1976_time_course"]
    np.testing.assert_array_equal(
        c[["freq_hz", "a_rms_g", "t_min", "observed_pct"]].to_numpy(), tc.to_numpy()
    )
    o = ours[ours.dataset == "ohanlon1974_2h"]
    np.testing.assert_array_equal(o[["freq_hz", "a_mean_abs_g", "observed_pct"]].to_numpy(), o74.to_numpy())


def test_mean_absolute_to_rms_of_a_sine() -> None:
    x = np.sin(np.linspace(0, 2 * np.pi, 2_000_001)[:-1])
    assert np.sqrt(np.mean(x**2)) / np.mean(np.abs(x)) == pytest.approx(MEAN_ABS_TO_RMS, rel=1e-9)
    assert abs(MEAN_ABS_TO_RMS - 1.1107) < 5e-5
    o = load_observations("ohanlon1974_2h")
    np.testing.assert_allclose(o.a_rms_g, o.a_mean_abs_g * np.pi / (2 * np.sqrt(2)), rtol=1e-15)


def test_counts_and_the_two_disputed_cells() -> None:
    obs = load_observations()
    assert obs.groupby("dataset").size().to_dict() == {
        "mccauley1976_2h": 25,
        "mccauley1976_time_course": 20,
        "ohanlon1974_2h": 14,
    }
    g = obs[obs.dataset == "mccauley1976_2h"].set_index(["freq_hz", "a_rms_g"]).observed_pct
    o = obs[obs.dataset == "ohanlon1974_2h"].set_index(["freq_hz", "a_mean_abs_g"]).observed_pct
    assert (g[(0.333, 0.222)], o[(0.333, 0.2)]) == (46.0, 52.0)  # the README's disagreeing cells
    assert (g[(0.5, 0.444)], o[(0.5, 0.4)]) == (33.0, 30.0)
    assert set(DATASETS) == set(obs.dataset)


def test_stimulus_is_the_formula() -> None:
    s = vertical_sine_stimuli([0.2, 0.5], [0.234, 0.444], duration_s=100.0, dt_s=0.01)
    for i, (fr, a) in enumerate([(0.2, 0.234), (0.5, 0.444)]):
        t, f = _sine(fr, a, 100.0, 0.01)
        np.testing.assert_array_equal(s.t, t)
        np.testing.assert_allclose(s.f[i], f, rtol=0, atol=1e-12)
        # whole periods: the RMS of the oscillating part is a_rms in m/s²
        assert np.sqrt(np.mean((f[:-1, 2] - G) ** 2)) == pytest.approx(a * G, rel=1e-6)
    assert np.all(s.omega == 0.0)


def test_published_stimuli_dedupe_shared_cells() -> None:
    stim, obs = published_stimuli(dt_s=0.5)
    assert stim.n_observations == len(obs) == 59
    # the three time courses are cells of the 2-h grid: 25 + 14 distinct conditions
    assert stim.n_conditions == 39
    np.testing.assert_allclose(stim.obs_time_s, obs.t_min.to_numpy() * 60.0)


# ------------------------------------------------------------------------------- predictions


def test_predictions_equal_simulate_condition_by_condition() -> None:
    dt = 0.05
    res = validate("inoue2023", dt_s=dt)
    tab = res.conditions
    for (fr, a), grp in tab.groupby(["freq_hz", "a_rms_g"]):
        t, f = _sine(float(fr), float(a), 7200.0, dt)
        msi = simulate(t, np.zeros_like(f), f, params="inoue2023").msi
        idx = np.rint(grp.t_min.to_numpy() * 60.0 / dt).astype(int)
        np.testing.assert_allclose(grp.predicted_pct, msi[idx], rtol=1e-13, atol=0)
    assert len(tab) == 59
    np.testing.assert_allclose(tab.error_pct, tab.predicted_pct - tab.observed_pct)


def test_published_reference_case_euler() -> None:
    # the author's test: 0.2 Hz, 0.234 g, 2 h, Euler at 0.01 s gives 70.989271 % (inoue2023) and
    # 14.599819 % (wada2018)
    stim, obs = published_stimuli("mccauley1976_2h", dt_s=0.01)
    j = int(np.flatnonzero((obs.freq_hz == 0.2) & (obs.a_rms_g == 0.234))[0])
    one = dataclasses.replace(stim, obs_condition=stim.obs_condition[[j]], obs_index=stim.obs_index[[j]])
    got = predict_incidence(one, ["inoue2023", "wada2018"], method="euler")[:, 0]
    assert abs(got[0] - 70.989271) < 1e-6
    assert abs(got[1] - 14.599819) < 1e-6
    assert float(obs.observed_pct[j]) == 71.0


def test_summary_metrics_against_numpy_and_scipy() -> None:
    res = validate(["inoue2023", "wada2018"], ["mccauley1976_2h", "ohanlon1974_2h"], dt_s=0.1)
    assert len(res.summary) == 4
    for row in res.summary.itertuples():
        sel = res.conditions[(res.conditions.dataset == row.dataset) & (res.conditions.params == row.params)]
        e = sel.predicted_pct.to_numpy() - sel.observed_pct.to_numpy()
        assert row.rmse_pct == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
        assert row.mean_error_pct == pytest.approx(e.mean(), rel=1e-12)
        assert row.pearson_r == pytest.approx(
            stats.pearsonr(sel.observed_pct, sel.predicted_pct)[0], rel=1e-9
        )
        assert row.n_within_uncertainty == int(np.sum(np.abs(e) <= 6.0))
        assert row.role == "published"


def test_the_sets_rank_as_published_on_the_2h_grid() -> None:
    # independent figures (issue 15): RMSE 8.8 points for inoue2023, 31 for wada2018 on the 1976 2-h grid
    res = validate(["inoue2023", "wada2018"], "mccauley1976_2h", dt_s=0.05)
    rmse = dict(zip(res.summary.params, res.summary.rmse_pct, strict=True))
    assert rmse["inoue2023"] == pytest.approx(8.8, abs=0.05)
    assert rmse["wada2018"] == pytest.approx(31.0, abs=0.1)


def test_frequency_curves_equal_direct_runs() -> None:
    # the lines use linearity (one run per frequency); direct runs are the reference
    curves = frequency_curves("wada2018", [0.1, 0.3], [0.15, 0.4], duration_s=900.0, dt_s=0.05)
    for row in curves.itertuples():
        t, f = _sine(row.freq_hz, row.a_rms_g, 900.0, 0.05)
        ref = float(simulate(t, np.zeros_like(f), f, params="wada2018").msi_end)
        assert row.predicted_pct == pytest.approx(ref, rel=1e-10)
    assert len(curves) == 4


def test_time_course_curves_equal_direct_runs() -> None:
    tc = time_course_curves("inoue2023", [0.2], [0.234], step_min=5.0, duration_s=1800.0, dt_s=0.05)
    t, f = _sine(0.2, 0.234, 1800.0, 0.05)
    msi = simulate(t, np.zeros_like(f), f, params="inoue2023").msi
    np.testing.assert_allclose(tc.predicted_pct, msi[np.rint(tc.t_min * 1200).astype(int)], rtol=1e-13)
    assert tc.t_min.tolist() == [0, 5, 10, 15, 20, 25, 30]


def test_custom_sets_and_roles() -> None:
    mine = get_params("inoue2023", b_m_s2=0.6)
    res = validate(["inoue2023", mine], "ohanlon1974_2h", dt_s=0.2, fitted_on={mine.name: "mccauley1976_2h"})
    assert dict(zip(res.summary.params, res.summary.role, strict=True)) == {
        "inoue2023": "published",
        mine.name: "held-out",
    }
    other = get_params("wada2018", K_a=0.3)
    assert validate(other, "ohanlon1974_2h", dt_s=0.2).summary.role.tolist() == ["given"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"params": "nope"}, "unknown SVC parameter set.*'nope'"),
        ({"params": []}, "no parameter set given"),
        ({"params": ["inoue2023", "inoue2023"]}, "same name"),
        ({"datasets": "mccauley1977"}, "unknown human dataset.*'mccauley1977'"),
        ({"method": "rk45"}, "unknown SVC integration method"),
        ({"dt_s": -0.01}, "invalid step"),
        ({"n_jobs": 0}, "invalid n_jobs"),
    ],
    ids=["unknown-set", "no-set", "duplicate-set", "unknown-dataset", "method", "dt", "n_jobs"],
)
def test_bad_inputs(kwargs: dict, match: str) -> None:
    args = {"params": "inoue2023", "datasets": "ohanlon1974_2h", "dt_s": 0.5} | kwargs
    with pytest.raises(ParameterError, match=match):
        validate(**args)


# ----------------------------------------------------------------------------------- command line


def _cli(args: list[str]):  # type: ignore[no-untyped-def]
    from msdata.cli import _register, app

    _register()
    return CliRunner().invoke(app, ["validate", *args])


def test_cli_json_one_record_per_dataset_and_set() -> None:
    r = _cli(
        ["--json", "-p", "inoue2023,wada2018", "-d", "mccauley1976_2h", "-d", "ohanlon1974_2h", "--dt", "0.1"]
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    recs = doc["records"]
    assert sorted((x["dataset"], x["params"]) for x in recs) == sorted(
        (d, p) for d in ("mccauley1976_2h", "ohanlon1974_2h") for p in ("inoue2023", "wada2018")
    )
    sizes = {x["dataset"]: len(x["conditions"]) for x in recs}
    assert sizes == {"mccauley1976_2h": 25, "ohanlon1974_2h": 14}
    for x in recs:
        e = np.array([c["predicted_pct"] - c["observed_pct"] for c in x["conditions"]])
        assert x["rmse_pct"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert doc["fit"] is None and doc["uncertainty_pct"] == 6.0


def test_cli_repeated_and_comma_separated_params_agree() -> None:
    a = json.loads(
        _cli(["--json", "-p", "inoue2023", "-p", "wada2018", "-d", "ohanlon1974_2h", "--dt", "0.2"]).stdout
    )
    b = json.loads(
        _cli(["--json", "--params", "inoue2023,wada2018", "-d", "ohanlon1974_2h", "--dt", "0.2"]).stdout
    )
    assert a == b
    assert [x["params"] for x in a["records"]] == ["inoue2023", "wada2018"]


def test_cli_text_table() -> None:
    r = _cli(["-p", "inoue2023", "-d", "mccauley1976_time_course", "--dt", "0.2"])
    assert r.exit_code == 0, r.output
    assert "McCauley et al. 1976, incidence over time" in r.stdout
    assert "RMSE (points)" in r.stdout and "Pearson r" in r.stdout
    assert r.stdout.count("0.2 Hz 0.234 g") == 7  # the seven observation times of that time course


def test_cli_fit_and_out(tmp_path: Path) -> None:
    out = tmp_path / "val"
    r = _cli(
        ["--json", "-p", "inoue2023", "--fit", "b", "--fit-on", "mccauley1976_time_course", "--no-loo",
         "--dt", "0.2", "-o", str(out)]
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    fitted = doc["fit"]["params"]["name"]
    roles = {(x["dataset"], x["params"]): x["role"] for x in doc["records"]}
    assert roles[("mccauley1976_time_course", fitted)] == "fitted"
    assert roles[("mccauley1976_2h", fitted)] == roles[("ohanlon1974_2h", fitted)] == "held-out"
    lo, hi = doc["fit"]["values"]["b_m_s2"]["ci95"]
    assert lo < doc["fit"]["values"]["b_m_s2"]["value"] < hi
    summary = pd.read_csv(out / "validation_summary.csv")
    assert len(summary) == 6
    for ds in DATASETS:
        png = out / f"validation_{ds}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    conds = pd.read_csv(out / "validation_conditions.csv")
    first = next(x for x in doc["records"] if x["params"] == "inoue2023" and x["dataset"] == "ohanlon1974_2h")
    sel = conds[(conds.params == "inoue2023") & (conds.dataset == "ohanlon1974_2h")]
    np.testing.assert_allclose(
        sel.predicted_pct, [c["predicted_pct"] for c in first["conditions"]], rtol=1e-5
    )
    assert not list(out.glob(".*tmp*"))  # atomic writes leave no temporaries


def test_cli_binomial_fit_is_the_library_fit() -> None:
    from msdata.svc import fit
    from msdata.svc.validation import published_stimuli

    args = ["-p", "inoue2023", "-d", "mccauley1976_time_course", "--fit", "b", "--fit-on",
            "mccauley1976_time_course", "--no-loo", "--dt", "0.2", "--loss", "binomial"]  # fmt: skip
    doc = json.loads(_cli([*args, "--json"]).stdout)["fit"]
    stim, obs = published_stimuli("mccauley1976_time_course", dt_s=0.2)
    ref = fit(stim, obs["observed_pct"], "inoue2023", ["b"], loss="binomial", loo=False)
    assert doc["loss"] == "binomial" and doc["dispersion"] is None
    assert doc["values"]["b_m_s2"]["value"] == pytest.approx(ref.params.b_m_s2, rel=1e-9)
    assert doc["values"]["b_m_s2"]["ci95"] == pytest.approx(list(ref.ci["b_m_s2"]), rel=1e-9)
    text = _cli([*args, "--no-ci", "--n-subjects", "20"])
    assert text.exit_code == 0, text.output
    assert "binomial deviance" in text.stdout and "dispersion" in text.stdout
    # one line per stage on stderr, elapsed time first, in order
    stages = [line.split("] ", 1)[1] for line in text.stderr.splitlines() if line.startswith("[")]
    assert stages[0].startswith("fitting b on mccauley1976_time_course (20 observations")
    assert stages[1].startswith(
        "simulating 2 parameter sets"
    )  # inoue2023 and the fit and stages[-1] == "done"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--loss", "l1"], "expected least-squares or binomial"),
        (["--n-subjects", "20"], "used only by --loss binomial"),
        (["-p", "nope"], "unknown SVC parameter set"),
        (["-d", "nope"], "unknown human dataset"),
        (["--fit", "zeta"], "invalid free parameters"),
        (["--method", "rk45"], "unknown SVC integration method"),
    ],
    ids=["loss", "n_subjects", "set", "dataset", "free", "method"],
)
def test_cli_bad_options_exit_2(args: list[str], match: str) -> None:
    r = _cli([*args, "--dt", "0.5"])
    assert r.exit_code == 2
    assert match in r.stderr


# ------------------------------------------------------------------------- the absolute scale, stated
def test_human_data_error_is_what_msdata_validate_reports() -> None:
    """RMSE and mean bias on the 1976 2-h grid equal the command's JSON (same step); the bias and RMSE
    again by hand from the packaged observations and the command's per-condition predictions."""
    from msdata.svc.validation import human_data_error

    r = _cli(["--json", "-p", "wada2018,inoue2023", "-d", "mccauley1976_2h", "--dt", "0.05"])
    assert r.exit_code == 0, r.output
    records = {x["params"]: x for x in json.loads(r.stdout)["records"]}
    observed = load_observations("mccauley1976_2h").set_index("condition")["observed_pct"]
    for name in ("wada2018", "inoue2023"):
        rec = records[name]
        err = human_data_error(name, dt_s=0.05)
        assert (err.params, err.dataset, err.method, err.dt_s) == (name, "mccauley1976_2h", "rk4", 0.05)
        assert err.rmse_pct == rec["rmse_pct"] and err.mean_bias_pct == rec["mean_error_pct"]
        assert err.n_conditions == rec["n_observations"] == len(rec["conditions"]) == 25
        e = np.array([c["predicted_pct"] - observed[c["condition"]] for c in rec["conditions"]])
        assert err.mean_bias_pct == pytest.approx(e.mean(), rel=1e-12)
        assert err.rmse_pct == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
    # docs/validation.md (rk4, 0.01 s): wada2018 30.96 / −24.14, inoue2023 8.80 / +2.36; 0.05 s is close
    wada, inoue = human_data_error("wada2018", dt_s=0.05), human_data_error("inoue2023", dt_s=0.05)
    assert wada.text() == (
        "wada2018: RMSE 31.0 points, mean bias \u221224.1 points against McCauley et al. 1976, "
        "2-h incidence, n = 25"
    )
    assert inoue.text().startswith("inoue2023: RMSE 8.8 points, mean bias +2.3 points against McCauley")
    assert "McCauley" in wada.source and "1976" in wada.source


def test_human_data_error_is_memoised_per_parameter_values() -> None:
    from msdata.svc.validation import _grid_error, human_data_error

    first = human_data_error("inoue2023", dt_s=0.2)
    hits = _grid_error.cache_info().hits
    again = human_data_error(get_params("inoue2023"), dt_s=0.2)
    renamed = human_data_error(get_params("inoue2023").replace(name="mine"), dt_s=0.2)
    assert _grid_error.cache_info().hits == hits + 2  # same values: no simulation
    assert again == first and renamed == dataclasses.replace(first, params="mine")
    misses = _grid_error.cache_info().misses
    other = human_data_error(get_params("inoue2023").replace(P_pct=50.0), dt_s=0.2)
    assert _grid_error.cache_info().misses == misses + 1
    # the MSI is linear in P (P·H through a linear lag): every prediction scales by 50/P, and so does
    # their mean, mean(pred) = bias + mean(obs)
    k = 50.0 / get_params("inoue2023").P_pct
    mean_obs = float(load_observations("mccauley1976_2h").observed_pct.mean())
    assert other.mean_bias_pct == pytest.approx(k * (first.mean_bias_pct + mean_obs) - mean_obs, rel=1e-9)
    with pytest.raises(ParameterError, match="MSI parameter set"):
        human_data_error("inoue2025_misc")


def test_the_bundled_sets_errors_are_what_human_data_error_computes() -> None:
    """The table the reports and stats.txt quote equals the computation, set by set (1e-9)."""
    from msdata.svc.validation import BUNDLED_SET_ERRORS, human_data_error, human_data_error_text

    for name, (rmse, bias, n) in BUNDLED_SET_ERRORS.items():
        e = human_data_error(name)
        assert e.rmse_pct == pytest.approx(rmse, rel=1e-9) and e.mean_bias_pct == pytest.approx(
            bias, rel=1e-9
        )
        assert e.n_conditions == n and human_data_error_text(name) == e.text()
    assert "msdata validate --params custom" in human_data_error_text("custom")
