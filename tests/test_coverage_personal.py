"""The coverage study of the personal MISC models (``pipelines/coverage_personal.py``) on small synthetic
drives: the ratings are integers 0–10 with the floor, the true MISC is ``simulate_exposure``'s, and the
coverage table is an independent count of the per-participant rows (Wilson's interval in closed form)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm
from scripts import load_script

from msdata.svc import get_params, simulate_exposure


def _script():  # type: ignore[no-untyped-def]
    return load_script("coverage_personal")


def _drive(amp: float, seconds: float = 40.0, dt: float = 0.05) -> dict:
    """A lateral sway drive in head axes: f_y = amp·sin(2π·0.2 t) m/s², a little roll rate."""
    t = np.arange(0.0, seconds, dt)
    f = np.tile([0.0, 0.0, 9.81], (t.size, 1))
    f[:, 1] = amp * np.sin(2 * np.pi * 0.2 * t)
    w = np.zeros_like(f)
    w[:, 0] = 0.2 * np.cos(2 * np.pi * 0.2 * t)
    up = np.array([0.0, 0.0, 9.81])
    return {"t": t, "omega": w, "f": f, "g0": up, "rest_f": up}


DESIGNS = [[_drive(3.0), _drive(1.5, 30.0)], [_drive(2.5, 35.0), _drive(4.0, 25.0)]]


def test_participants_rate_integers_on_the_scale_from_the_true_model():
    cp = _script()
    person = cp.make_participant(DESIGNS[0], np.random.default_rng(3))
    y = person["ratings"]["integer"]
    assert np.array_equal(y, np.rint(y)) and y.min() >= 0 and y.max() <= 10
    assert (y == 0).any()  # the floor is reached in the rest
    c = person["ratings"]["continuous"]
    assert c.min() >= 0 and c.max() <= 10 and not np.array_equal(c, np.rint(c))
    stim, p = person["stimuli"], get_params("inoue2025_misc", **person["params"])
    for e, d in enumerate(DESIGNS[0]):  # the truth is simulate_exposure's (fixed rest steps, as the fits')
        times = stim.obs_time_s[stim.obs_condition == e]
        assert times[0] >= 5.0 and times[0] <= 65.0 and np.allclose(np.diff(times), 60.0)
        assert times[-1] <= d["t"][-1] + 480.0 < times[-1] + 60.0
        ex = simulate_exposure(
            d["t"], d["omega"], d["f"], g0=d["g0"], rest_f=d["rest_f"], params=p, rest_s=1500.0,
            rest_scheme="fixed",
        )  # fmt: skip
        assert np.allclose(person["true_misc"][stim.obs_condition == e], ex.at(times), rtol=1e-9, atol=1e-10)
    # the integer ratings are the continuous ones rounded (one noise draw for both)
    assert np.array_equal(y, np.clip(np.rint(c), 0, 10))


def test_coverage_table_is_the_count_of_the_rows():
    cp = _script()
    rows = cp.run_study(DESIGNS, 6, 11, ["integer"], jobs=2)
    assert len(rows) == 6 and [r["participant"] for r in rows] == list(range(6))
    again = cp.run_study(DESIGNS, 6, 11, ["integer"], jobs=1)
    assert [r["b_m_s2"] for r in again] == pytest.approx([r["b_m_s2"] for r in rows], nan_ok=True)
    s = cp.summarise(rows)
    ok = [r for r in rows if "error" not in r]
    assert s["n"] == 6 and s["n_fitted"] == len(ok)
    for k in cp.PARAMS:
        n_in = 0
        for r in ok:
            n_in += int(r[f"{k}_ci_low"] <= r[f"{k}_true"] and r[f"{k}_true"] <= r[f"{k}_ci_high"])
        t = s["params"][k]
        assert t["n_inside"] == n_in and t["coverage"] == pytest.approx(n_in / len(ok))
        # Wilson's interval in closed form
        n, p, z = len(ok), n_in / len(ok), norm.ppf(0.975)
        mid, half = (
            (p + z * z / (2 * n)) / (1 + z * z / n),
            z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)),
        )
        assert t["coverage_ci95"] == pytest.approx([mid - half, mid + half], abs=1e-9)
        rel = [r[k] / r[f"{k}_true"] - 1 for r in ok]
        assert t["median_rel_bias"] == pytest.approx(float(np.median(rel)))
        assert t["share_open_high"] == pytest.approx(sum(r[f"{k}_open_high"] for r in ok) / len(ok))
        assert t["miss_low"] + t["miss_high"] == pytest.approx(1 - t["coverage"])
