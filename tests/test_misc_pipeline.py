"""Ratings and MISC in the drive pipeline, and personal models: the ratings stage against the files and
the drive model's exposure, the sample's ratings against their truth, times outside the recording and
clock times, personal fits and their statistics."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from msdata.errors import ParameterError
from msdata.pipeline import analyse_drive, drive_exposure, fit_personal_model, predict_misc
from msdata.runner import sample_session_path
from msdata.schema import msi_column
from msdata.session import load_session
from msdata.svc import get_params, simulate_exposure

SAMPLE = sample_session_path()
MISC = "inoue2025_misc"
PRED = msi_column("misc_at_rating", MISC)


@pytest.fixture(scope="module")
def truth() -> dict:  # type: ignore[type-arg]
    return json.loads((SAMPLE / "truth.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def session():  # type: ignore[no-untyped-def]
    return load_session(SAMPLE)


@pytest.fixture(scope="module")
def analysed(session):  # type: ignore[no-untyped-def]
    """The drives of participant P02 (driver in three, passenger in two) and P01-mild."""
    ids = ["P01-mild", "P01-hard", "P02-mild", "P02-hard-run1", "P02-hard-runs2-3"]
    return {d: analyse_drive(session, d) for d in ids}


def test_ratings_table_is_the_file_on_the_timeline(analysed) -> None:  # type: ignore[no-untyped-def]
    res = analysed["P01-mild"]
    file = pd.read_csv(SAMPLE / "raw" / "P01-mild" / "ratings.csv")
    r = res.ratings
    assert len(r) == len(file) and r["line"].tolist() == list(range(2, len(file) + 2))
    assert r["participant"].tolist() == file["participant"].tolist()
    assert r["time_s"].tolist() == file["time_s"].tolist()
    assert r["misc_rating"].tolist() == file["misc"].astype(float).tolist()
    assert set(r["role"]) == {"driver", "passenger"}
    assert (r.loc[r.participant == "P01", "role"] == "driver").all()
    start = res.drives.set_index("role")["start_s"]
    end = res.drives.set_index("role")["end_s"]
    for _, row in r.iterrows():
        assert row["t_drive_s"] == row["time_s"] - start[row["role"]]
        want = "motion" if row["time_s"] <= end[row["role"]] else "rest"
        assert row["phase"] == want


def test_predicted_misc_is_the_drive_exposure_at_each_rating(analysed) -> None:  # type: ignore[no-untyped-def]
    """The prediction is simulate_exposure on the drive signals' model input, read at t_drive_s; the
    drives table's MISC peak is that exposure's."""
    res = analysed["P02-mild"]
    for role in ("driver", "passenger"):
        x = drive_exposure(res, role)
        e = simulate_exposure(x["t"], x["omega"], x["f"], g0=x["g0"], rest_f=x["rest_f"], params=MISC)
        mine = res.ratings[res.ratings.role == role]
        np.testing.assert_array_equal(mine[PRED].to_numpy(), e.at(mine["t_drive_s"].to_numpy()))
        row = res.drives.set_index("role").loc[role]
        assert row[msi_column("misc_drive_peak", MISC)] == e.peak
        assert row[msi_column("misc_drive_peak_time", MISC)] == pytest.approx(e.peak_time_s + x["start_s"])
        sig = res.drive_signals[role]
        assert sig[msi_column("misc_signal", MISC)].max() <= e.peak
        assert x["start_s"] == row["start_s"]


def test_sample_ratings_come_from_each_participants_truth(analysed, truth) -> None:  # type: ignore[no-untyped-def]
    """With the participant's true parameters, the drive model on the *measured* head motion predicts
    the generator's true MISC at the ratings (from the noise-free motion) closely, and the ratings are
    that MISC plus the participant's noise, rounded."""
    for did, res in analysed.items():
        t = truth["drives"][did]["misc_ratings"]
        for role in ("driver", "passenger"):
            pid = truth["drives"][did][role]
            p = get_params(MISC, **truth["participants"][pid]["misc"]["params"])
            mine = res.ratings[res.ratings.role == role]
            assert mine["time_s"].to_numpy() == pytest.approx(np.asarray(t["times_s"]), abs=1e-9)
            pred = predict_misc(res, role, p).at(mine["t_drive_s"].to_numpy())
            true = np.asarray(t["true_misc"][role])
            assert np.max(np.abs(pred - true)) < 0.05 * max(1.0, true.max()), (did, role)
            noise = mine["misc_rating"].to_numpy() - true
            assert np.all(np.abs(noise) < 0.5 + 4 * truth["participants"][pid]["misc"]["rating_noise_sd"])


def test_clock_times_are_placed_with_the_vehicle_clock(analysed, truth) -> None:  # type: ignore[no-untyped-def]
    res = analysed["P02-hard-run1"]  # ROS drive: ratings as UTC clock times
    r = res.ratings
    assert (r["clock_time"].str.endswith("Z")).all()
    epoch = truth["drives"]["P02-hard-run1"]["vehicle_epoch_ns"]
    for text, t in zip(r["clock_time"], r["time_s"], strict=True):
        utc = pd.Timestamp(text)
        assert t == pytest.approx((utc.value - epoch) * 1e-9, abs=1e-9)


def _session_with(tmp_path: Path, drive: str, text: str) -> Path:
    dst = tmp_path / "s"
    shutil.copytree(SAMPLE, dst)
    (dst / "raw" / drive / "ratings.csv").write_text(text, encoding="utf-8")
    return dst


def test_times_outside_the_recording_are_named(tmp_path: Path) -> None:
    text = "participant,time_s,misc,note\nP01,30,1,\nP01,5000,2,\nP02,-50,0,\nP02,0.1,0,\n"
    s = load_session(_session_with(tmp_path, "P01-mild", text))
    res = analyse_drive(s, "P01-mild")
    r = res.ratings.set_index("line")
    assert r.loc[2, "phase"] == "motion" and np.isfinite(r.loc[2, PRED])
    assert r.loc[3, "phase"] == "outside" and r.loc[4, "phase"] == "outside" and r.loc[5, "phase"] == "before"
    assert r.loc[[3, 4, 5], PRED].isna().all()
    out = [f for f in res.findings if f.code == "rating_outside_recording"]
    assert {f.role for f in out} == {"driver", "passenger"} and all(f.severity == "error" for f in out)
    drv = next(f for f in out if f.role == "driver")
    assert "ratings.csv" in drv.message and "line 3" in drv.message and "found 5000 s" in drv.message
    assert "expected times in [0.53, 1567.6" in drv.message
    before = [f for f in res.findings if f.code == "rating_before_model_start"]
    assert len(before) == 1 and before[0].role == "passenger" and "line 5" in before[0].message


def test_clock_times_need_a_wall_clock(tmp_path: Path) -> None:
    text = "participant,clock_time,misc\nP01,2018-06-12T07:03:00Z,1\n"
    s = load_session(_session_with(tmp_path, "P01-mild", text))  # the Xsens file: a device clock
    res = analyse_drive(s, "P01-mild")
    f = next(f for f in res.findings if f.code == "rating_clock_unusable")
    assert f.severity == "error" and "no wall clock" in f.message and "device clock" in f.message
    assert res.ratings["phase"].tolist() == ["outside"] and math.isnan(res.ratings[PRED].iloc[0])


# ------------------------------------------------------------------------------- personal models


def test_personal_model_predictions_are_the_drive_model_with_the_fitted_set(analysed) -> None:  # type: ignore[no-untyped-def]
    pf = fit_personal_model(list(analysed.values()), "P02", ci=False)
    assert pf.role == "all" and set(pf.drives) == {"P01-mild", "P01-hard", "P02-mild", "P02-hard-run1",
                                                   "P02-hard-runs2-3"}  # fmt: skip
    assert pf.result.free == ("b_m_s2", "K", "beta1_s", "beta2_s") and pf.result.success
    for (did, role), part in pf.ratings.groupby(["drive", "role"]):
        e = predict_misc(analysed[did], role, pf.result.params)
        np.testing.assert_allclose(
            part["misc_personal"], e.at(part["t_drive_s"].to_numpy()), rtol=1e-8, atol=1e-9
        )
    # leave-one-drive-out: each drive's ratings predicted by a fit to the others (worse, not better)
    assert pf.result.loo_rmse is not None and pf.result.loo_rmse >= pf.result.rmse
    assert np.isfinite(pf.ratings["misc_personal_loo"]).all()
    drivers = fit_personal_model(
        list(analysed.values()), "P02", role="driver", free=["b"], ci=False, loo=False
    )
    assert (
        set(drivers.drives) == {"P02-mild", "P02-hard-run1", "P02-hard-runs2-3"} and drivers.role == "driver"
    )


def test_personal_model_does_not_depend_on_the_order_of_the_drives(analysed) -> None:  # type: ignore[no-untyped-def]
    """The fit sees the drives as a set: handing them over in reverse order gives the same model (to the
    optimiser's tolerance) and the same ratings table."""
    drives = list(analysed.values())
    a = fit_personal_model(drives, "P02", ci=False, loo=False)
    b = fit_personal_model(drives[::-1], "P02", ci=False, loo=False)
    for name in a.result.free:
        assert getattr(b.result.params, name) == pytest.approx(getattr(a.result.params, name), rel=1e-4)
    assert b.result.rmse == pytest.approx(a.result.rmse, rel=1e-6)
    key = ["drive", "role", "line"]
    pa = a.ratings.sort_values(key, ignore_index=True)
    pb = b.ratings.sort_values(key, ignore_index=True)
    np.testing.assert_allclose(pb["misc_personal"], pa["misc_personal"], rtol=1e-4, atol=1e-4)


def test_personal_model_errors(analysed) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError, match=r"no usable ratings for a personal model.*'P06'"):
        fit_personal_model(list(analysed.values()), "P06")
    with pytest.raises(ParameterError, match=r"needs a MISC parameter set.*'wada2018'"):
        fit_personal_model(list(analysed.values()), "P02", params="wada2018")
    with pytest.raises(ParameterError, match=r"no drive model input for this role"):
        drive_exposure(analysed["P01-mild"], "copilot")


def test_fitted_parameters_compared_between_roles_with_wilcoxon() -> None:
    """The misc_fit_by_role family is the Wilcoxon signed-rank test of driver − passenger per fitted
    parameter, paired by participant (SciPy's exact test on the same differences)."""
    from msdata.stats import session_comparisons

    rng = np.random.default_rng(2)
    people = [f"P{i}" for i in range(8)]
    rows = []
    for role, shift in (("driver", 0.3), ("passenger", 0.0)):
        for p in people:
            b, K = 1.0 + shift + rng.normal(0, 0.2), 5.0 + rng.normal(0, 1)
            rows.append(
                {"participant": p, "role": role, "condition": "all", "free": "b_m_s2,K", "b_m_s2": b, "K": K}
            )
    fits = pd.DataFrame(rows)
    metrics = pd.DataFrame(
        {"participant": ["P0", "P0"], "role": ["driver", "passenger"], "condition": ["mild", "mild"],
         "run": [1, 1], "rms_head_roll_demeaned_deg": [1.0, 2.0], "corr_lat_acc_head_roll": [0.1, 0.2]}
    )  # fmt: skip
    table, _ = session_comparisons(metrics, None, misc_fits=fits)
    misc = table[table["family"] == "misc_fit_by_role"].set_index("metric")
    assert set(misc.index) == {"b_m_s2", "K"}
    for name in ("b_m_s2", "K"):
        d = (
            fits[fits.role == "driver"].set_index("participant")[name]
            - fits[fits.role == "passenger"].set_index("participant")[name]
        )
        assert misc.loc[name, "n"] == 8 and misc.loc[name, "condition"] == "all"
        assert misc.loc[name, "p_exact"] == pytest.approx(sps.wilcoxon(d.to_numpy(), method="exact").pvalue)
    only_one = fits[fits.role == "driver"]
    table, _ = session_comparisons(metrics, None, misc_fits=only_one)
    assert "misc_fit_by_role" not in set(table["family"])


def test_worked_example_predicts_a_new_drive(capsys: pytest.CaptureFixture[str]) -> None:
    """pipelines/misc_personal_model.py: P02's model fitted without P02-mild predicts P02's ratings there
    about as well as their rating noise allows, far better than the published average set."""
    from scripts import load_script

    mod = load_script("misc_personal_model")
    assert mod.main(["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "P02-mild" not in out["fitted_on"] and out["n_ratings"] > 5
    assert out["rmse_new_drive_personal_misc"] < 0.6
    assert out["rmse_new_drive_published_misc"] > 2.0


def test_personal_models_per_role_table(session, analysed) -> None:  # type: ignore[no-untyped-def]
    """fit_misc_by = "role": one row per participant × role present in the ratings, schema columns,
    intervals around the values, personal predictions merged into the session's ratings."""
    import dataclasses

    from msdata.pipeline import fit_personal_models
    from msdata.schema import misc_fit_columns
    from msdata.svc import MISC_PARAMETER_FIELDS

    a = dataclasses.replace(session.analysis, fit_misc_by="role", fit_misc_free=("b", "beta1"))
    pm = fit_personal_models(dataclasses.replace(session, analysis=a), list(analysed.values()))
    t = pm.table
    assert list(t.columns) == misc_fit_columns(MISC_PARAMETER_FIELDS)
    keys = set(zip(t["participant"], t["role"], strict=True))
    assert {("P02", "driver"), ("P02", "passenger"), ("P01", "driver"), ("P03", "passenger")} <= keys
    row = t[(t.participant == "P02") & (t.role == "driver")].iloc[0]
    assert row["free"] == "b_m_s2,beta1_s" and row["n_drives"] == 3
    assert set(row["drives"].split(",")) == {"P02-mild", "P02-hard-run1", "P02-hard-runs2-3"}
    assert row["b_m_s2_ci_low"] < row["b_m_s2"] < row["b_m_s2_ci_high"] and math.isnan(row["K_ci_low"])
    assert row["K"] == get_params(MISC).K  # fixed at the start set
    r = pm.ratings
    mine = r[(r.participant == "P02") & (r.role == "driver")]
    assert mine["misc_personal"].notna().all()
    fit = next(f for f in pm.fits if (f.participant, f.role) == ("P02", "driver"))
    np.testing.assert_allclose(np.sort(mine["misc_personal"]), np.sort(fit.result.predicted))
    c = pm.courses
    assert set(c.loc[(c.participant == "P02") & (c.role == "driver"), "drive"]) == set(
        row["drives"].split(",")
    )
