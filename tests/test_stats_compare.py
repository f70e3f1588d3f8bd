"""The paper's comparisons on a hand-built metrics table: 6 participants × 2 roles × 2 conditions × 3 runs.

The table is designed so that every comparison reproduces one of the paper's seven results (§4.2):
the per-participant means (the aggregation the paper's design implies) have differences with chosen
rank patterns. The expected statistics come from ``scipy.stats.wilcoxon`` on those designed means,
not from msdata's own aggregation.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from msdata.errors import DataQualityError, ParameterError
from msdata.stats import (
    FAMILIES,
    STATS_COLUMNS,
    adjust_holm,
    aggregate,
    compare_conditions,
    compare_params,
    compare_roles,
    format_result,
    msi_column,
    paper_comparisons,
)

IDS = [f"P{i}" for i in range(1, 7)]
I = np.arange(1, 7, dtype=float)
OFFSETS = np.array([-0.5, 0.125, 0.375])  # run offsets, sum exactly 0: the mean of runs is the design

# RMS head roll, deg. Driver - passenger: mild ranks with negatives {2, 6} (T = 8), hard {3, 6} (T = 9).
DM = 0.01 * np.array([1, -2, 3, 4, 5, -6])
DH = 0.003 * np.array([1, 2, -3, 4, 5, -6])
# mild - hard of the passenger; the driver's is E_PASS + DM - DH. Over the 12 participant × role
# pairs the negative ranks are 1 (P1 passenger), 3-4 (P2) and 11-12 (P6): T = 31.
E_PASS = np.array([-(DM[0] - DH[0]) / 3, -1.0, 2.0, 3.0, 4.0, -5.0])
ROLL = {
    ("passenger", "mild"): 10.0 + I,
    ("passenger", "hard"): 10.0 + I - E_PASS,
    ("driver", "mild"): 10.0 + I + DM,
    ("driver", "hard"): 10.0 + I - E_PASS + DH,
}
# correlation a_y vs head roll: drivers negative, passengers positive (T = 0 in both conditions)
CORR = {
    ("driver", "mild"): -0.6 - 0.01 * I,
    ("passenger", "mild"): 0.2 + 0.02 * I,
    ("driver", "hard"): -0.7 - 0.013 * I,
    ("passenger", "hard"): 0.1 + 0.03 * I,
}
# MSI wada2018, %: driver - passenger has one positive difference of rank 1 (mild, T = 1) / rank 4 (hard)
MSI_PASS = 0.5 + 0.05 * I
MSI_D = {"mild": 0.01 * np.array([1, -2, -3, -4, -5, -6]), "hard": 0.01 * np.array([-1, -2, -3, 4, -5, -6])}
MSI = {
    ("passenger", "mild"): MSI_PASS,
    ("passenger", "hard"): MSI_PASS + 0.1,
    ("driver", "mild"): MSI_PASS + MSI_D["mild"],
    ("driver", "hard"): MSI_PASS + 0.1 + MSI_D["hard"],
}
# driver gains lower every driver's MSI (T = 0)
GAIN_DROP = 0.001 * np.array([3, 1, 6, 2, 5, 4])


def _build() -> pd.DataFrame:
    rows = []
    for (role, cond), roll in ROLL.items():
        corr, msi = CORR[(role, cond)], MSI[(role, cond)]
        msi_drv = msi - GAIN_DROP if role == "driver" else msi
        for k, pid in enumerate(IDS):
            for run, off in enumerate(OFFSETS, start=1):
                rows.append(
                    {
                        "session": "S1",
                        "drive": f"{pid}-{role}",
                        "condition": cond,
                        "run": run,
                        "role": role,
                        "participant": pid,
                        "duration_s": 20.0,
                        "rms_head_roll_deg": roll[k] + 0.2 * off,
                        "corr_lat_acc_head_roll": corr[k] + 0.01 * off,
                        "msi_end_pct__wada2018": msi[k] + 0.001 * off,
                        "msi_end_pct__wada2018_driver": msi_drv[k] + 0.001 * off,
                    }
                )
    return pd.DataFrame(rows)


@pytest.fixture
def metrics() -> pd.DataFrame:
    return _build()


def _ref(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    # reference: scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=False, method="asymptotic");
    # its zstatistic is -|z|, the sign comes from the direction of the design
    res = stats.wilcoxon(x, y, zero_method="wilcox", correction=False, method="asymptotic")
    return abs(float(res.zstatistic)), float(res.pvalue)


# ---------------------------------------------------------------------------------------- aggregation
def test_aggregate_is_the_mean_of_runs(metrics: pd.DataFrame) -> None:
    metrics.loc[
        (metrics.participant == "P1") & (metrics.role == "driver") & (metrics.run == 3),
        "corr_lat_acc_head_roll",
    ] = np.nan
    agg = aggregate(metrics, "corr_lat_acc_head_roll")
    assert len(agg) == 6 * 2 * 2
    cell = agg[(agg.participant == "P1") & (agg.role == "driver") & (agg.condition == "mild")].iloc[0]
    runs = CORR[("driver", "mild")][0] + 0.01 * OFFSETS[:2]
    assert cell["corr_lat_acc_head_roll"] == pytest.approx(runs.mean())
    assert (cell["n_runs"], cell["n_runs_missing"]) == (2, 1)
    med = aggregate(metrics, "rms_head_roll_deg", how="median")
    p2 = med[(med.participant == "P2") & (med.role == "passenger") & (med.condition == "mild")].iloc[0]
    assert p2["rms_head_roll_deg"] == pytest.approx(ROLL[("passenger", "mild")][1] + 0.2 * 0.125)
    with pytest.raises(ParameterError, match="how"):
        aggregate(metrics, "rms_head_roll_deg", how="max")  # type: ignore[arg-type]


def test_cell_values_are_each_value_s_aggregate_in_one_grouping(metrics: pd.DataFrame) -> None:
    """Every value of :func:`cell_values` is :func:`aggregate`'s for that value alone: the same cells
    in the same order, the same bits, the same soundness (rows of a drive with a critical finding
    make their cell unsound), for the mean and the median, NaN runs skipped; a per-exposure quantity
    with two rows in a cell is refused as there."""
    from msdata.stats._compare import cell_values

    metrics.loc[(metrics.participant == "P1") & (metrics.run == 3), "corr_lat_acc_head_roll"] = np.nan
    metrics = metrics.assign(sound=metrics["participant"] != "P4", unsound_reason="")
    metrics.loc[metrics.participant == "P4", "unsound_reason"] = "P4-x: critical run_not_found"
    values = ["corr_lat_acc_head_roll", "rms_head_roll_deg"]
    for how in ("mean", "median"):
        got = cell_values(metrics, values, how)  # type: ignore[arg-type]
        for v in values:
            one = aggregate(metrics, v, how=how)  # type: ignore[arg-type]
            assert got[["participant", "role", "condition"]].equals(one[["participant", "role", "condition"]])
            assert got[v].to_numpy().tobytes() == one[v].to_numpy().tobytes()
            assert got["sound"].tolist() == one["sound"].tolist()
            assert got["unsound_reason"].tolist() == one["unsound_reason"].tolist()
    assert (~got["sound"]).sum() == 4 and not got.loc[got.participant == "P4", "sound"].any()
    assert set(got.loc[~got["sound"], "unsound_reason"]) == {"P4-x: critical run_not_found"}
    assert list(cell_values(metrics)) == ["participant", "role", "condition", "sound", "unsound_reason"]
    twice = pd.concat([metrics.iloc[:1], metrics.iloc[:1]]).assign(msi_slalom_peak_pct__wada2018=1.0)
    with pytest.raises(DataQualityError, match="msi_slalom_peak_pct__wada2018"):
        cell_values(twice, ["msi_slalom_peak_pct__wada2018"])


def test_cell_values_refuse_bad_input_with_a_clear_error(metrics: pd.DataFrame) -> None:
    """Not a table, a missing identifier or value column, an unknown ``how``: a ParameterError that
    names what was expected and what was found, never a pandas traceback."""
    from msdata.stats._compare import cell_values

    with pytest.raises(ParameterError, match="metrics is not a table"):
        cell_values([1, 2], ["rms_head_roll_deg"])  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"role.*no_such_deg|no_such_deg.*role"):
        cell_values(metrics.drop(columns="role"), ["no_such_deg"])
    with pytest.raises(ParameterError, match="how"):
        cell_values(metrics, ["rms_head_roll_deg"], how="max")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------- single comparisons
ROLE_CASES = [
    ("rms_head_roll_deg", ROLL, "mild", 0.5241, 1),
    ("rms_head_roll_deg", ROLL, "hard", 0.3145, 1),
    ("corr_lat_acc_head_roll", CORR, "mild", 2.2014, -1),
    ("corr_lat_acc_head_roll", CORR, "hard", 2.2014, -1),
    ("msi_end_pct__wada2018", MSI, "mild", 1.9917, -1),
    ("msi_end_pct__wada2018", MSI, "hard", 1.3628, -1),
]


@pytest.mark.parametrize("case", ROLE_CASES, ids=[f"{c[0]}-{c[2]}" for c in ROLE_CASES])
def test_compare_roles(metrics: pd.DataFrame, case: tuple) -> None:
    value, design, cond, z_abs, sign = case
    row = compare_roles(metrics, value, cond).iloc[0]
    x, y = design[("driver", cond)], design[("passenger", cond)]
    z_ref, p_ref = _ref(x, y)
    assert row["z"] == pytest.approx(sign * z_ref) and row["p"] == pytest.approx(p_ref)
    assert round(abs(row["z"]), 4) == z_abs
    assert (row["n"], row["n_pairs"], row["zeros"]) == (6, 6, 0)
    assert (row["metric"], row["condition"], row["x_label"], row["y_label"]) == (
        value,
        cond,
        "driver",
        "passenger",
    )
    assert row["pairs"] == ",".join(IDS)
    assert (row["pairing"], row["dropped"]) == ("participant", "")
    assert row["text"] == format_result(row, "report")
    assert row["mean_x"] == pytest.approx(x.mean()) and row["mean_y"] == pytest.approx(y.mean())
    swapped = compare_roles(metrics, value, cond, x_role="passenger", y_role="driver").iloc[0]
    assert swapped["z"] == pytest.approx(-row["z"])


def test_compare_conditions_uses_all_2n_pairs(metrics: pd.DataFrame) -> None:
    row = compare_conditions(metrics, "rms_head_roll_deg").iloc[0]
    x = np.concatenate([ROLL[("driver", "mild")], ROLL[("passenger", "mild")]])
    y = np.concatenate([ROLL[("driver", "hard")], ROLL[("passenger", "hard")]])
    z_ref, p_ref = _ref(x, y)
    assert (row["n"], row["T_minus"]) == (12, 31.0)
    assert row["z"] == pytest.approx(z_ref) and row["p"] == pytest.approx(p_ref)  # mild mostly above hard
    assert round(row["z"], 4) == 0.6276
    assert row["condition"] == "mild vs hard" and (row["x_label"], row["y_label"]) == ("mild", "hard")
    assert row["pairs"].split(",")[:2] == ["P1/driver", "P1/passenger"]
    drivers = compare_conditions(metrics, "rms_head_roll_deg", role="driver").iloc[0]
    z_ref, p_ref = _ref(ROLL[("driver", "mild")], ROLL[("driver", "hard")])
    assert drivers["n"] == 6 and abs(drivers["z"]) == pytest.approx(z_ref)
    assert drivers["condition"] == "mild vs hard (driver)"


def test_compare_params(metrics: pd.DataFrame) -> None:
    row = compare_params(metrics, condition="mild").iloc[0]
    base = MSI[("driver", "mild")]
    z_ref, p_ref = _ref(base, base - GAIN_DROP)
    assert row["z"] == pytest.approx(z_ref) and row["p"] == pytest.approx(
        p_ref
    )  # wada2018 above driver gains
    assert (row["metric"], row["x_label"], row["y_label"]) == ("msi_end_pct", "wada2018", "wada2018_driver")
    pooled = compare_params(metrics, "wada2018_driver", "wada2018").iloc[0]
    assert pooled["n"] == 12 and pooled["condition"] == "all" and pooled["T_plus"] == 0
    with pytest.raises(ParameterError, match="msi_peak_pct__wada2018"):
        compare_params(metrics, msi="peak", condition="mild")
    with pytest.raises(DataQualityError, match="role"):
        compare_params(metrics, role="pilot", condition="mild")


# ---------------------------------------------------------------------------------------- the table
PAPER_TEXT = {
    # family, condition -> (z decimals the paper prints, the paper's words in §4.2, msdata's direction).
    # The paper (SPSS) prints |z| (but "z = -2.201" for the gains); msdata prints the signed z of the CSV
    # (z > 0 when the first-named group tends to exceed the second) with the direction in words.
    ("head_roll_by_role", "mild"): (
        3,
        "z = 0.524, n = 6, ties = 0, p = 0.600, two-tailed",
        "driver > passenger",
    ),
    ("head_roll_by_role", "hard"): (
        3,
        "z = 0.314, n = 6, ties = 0, p = 0.753, two-tailed",
        "driver > passenger",
    ),
    ("correlation_by_role", "mild"): (
        2,
        "z = 2.20, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898",
        "driver < passenger",
    ),
    ("correlation_by_role", "hard"): (
        2,
        "z = 2.20, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898",
        "driver < passenger",
    ),
    ("msi_by_role", "mild"): (
        2,
        "z = 1.99, n = 6, ties = 0, p = 0.046, two-tailed, r = 0.812",
        "driver < passenger",
    ),
    ("msi_by_role", "hard"): (2, "z = 1.36, n = 6, ties = 0, p = 0.173, two-tailed", "driver < passenger"),
    ("head_roll_by_condition", "mild vs hard"): (
        3,
        "z = 0.628, n = 12, ties = 0, p = 0.530, two-tailed",
        "mild > hard",
    ),
    ("msi_by_params", "mild"): (
        3,
        "z = -2.201, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.899",
        "wada2018_driver < wada2018",
    ),
    ("msi_by_params", "hard"): (
        3,
        "z = -2.201, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.899",
        "wada2018_driver < wada2018",
    ),
}


def _paper_words(text: str) -> tuple[str, str, bool]:
    """msdata's paper-style text with |z| and without the direction, the direction, and whether the
    printed z is negative."""
    m = re.match(r"^z = (-?)([0-9.]+) \((.+?)\)(, .*)$", text)
    assert m, text
    return f"z = {m.group(2)}{m.group(4)}", m.group(3), m.group(1) == "-"


def test_paper_comparisons_reproduce_the_paper(metrics: pd.DataFrame) -> None:
    table = paper_comparisons(metrics)
    assert list(table.columns) == [*STATS_COLUMNS, "text"]
    assert list(dict.fromkeys(table["family"])) == list(FAMILIES)
    assert len(table) == len(PAPER_TEXT)
    for _, row in table.iterrows():
        zdec, paper, direction = PAPER_TEXT[(row["family"], row["condition"])]
        words, found, negative = _paper_words(format_result(row, z_decimals=zdec))
        assert words.startswith(paper.replace("z = -", "z = ")), (row["family"], row["condition"], words)
        assert found == direction
        assert (row["z"] < 0) == ("<" in direction) == negative  # the text prints the CSV's signed z
        assert row["text"] == format_result(row, "report")
    gains = table[table.family == "msi_by_params"].iloc[0]
    assert (gains["x_label"], gains["y_label"]) == ("wada2018_driver", "wada2018") and gains["z"] < 0
    # every driver below their passenger: exact p = 2/2^6, RBC = -1, no pair with driver > passenger
    assert (
        table.loc[table.family == "correlation_by_role", "text"].tolist()
        == [
            "z = -2.20 (driver < passenger), n = 6, ties = 0, p = 0.028, exact p = 0.031, two-tailed, "
            "r = 0.898; RBC = -1.000, driver > passenger in 0 of 6 pairs (share = 0.000); "
            "paired by participant"
        ]
        * 2
    )
    # the paper's MSI mild result is significant only by the normal approximation
    msi_mild = table[(table.family == "msi_by_role") & (table.condition == "mild")].iloc[0]
    assert msi_mild["disagree"] and msi_mild["p_exact"] == pytest.approx(4 / 64)


def _holm_by_hand(p: list[float]) -> list[float]:
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out = [0.0] * m
    running = 0.0
    for j, i in enumerate(order):
        running = max(running, (m - j) * p[i])
        out[i] = min(1.0, running)
    return out


def test_holm_within_families(metrics: pd.DataFrame) -> None:
    table = paper_comparisons(metrics, holm=True)
    for family, part in table.groupby("family"):
        expected = _holm_by_hand(part["p"].tolist())
        assert part["p_holm"].tolist() == pytest.approx(expected), family
        assert part["p_exact_holm"].tolist() == pytest.approx(_holm_by_hand(part["p_exact"].tolist()))
        for _, row in part.iterrows():
            assert f"Holm p = {row['p_holm']:.3f}" in row["text"]
    single = table[table.family == "head_roll_by_condition"].iloc[0]
    assert single["p_holm"] == single["p"]
    assert "p_holm" not in paper_comparisons(metrics).columns
    assert adjust_holm([0.01, 0.04, 0.03, np.nan]).tolist()[:3] == pytest.approx([0.03, 0.06, 0.06])
    assert np.isnan(adjust_holm([0.01, np.nan])[1])


# ---------------------------------------------------------------------------------------- bad tables
def test_missing_columns_are_all_named(metrics: pd.DataFrame) -> None:
    bad = metrics.drop(columns=["corr_lat_acc_head_roll", "msi_end_pct__wada2018_driver"])
    with pytest.raises(ParameterError, match="corr_lat_acc_head_roll, msi_end_pct__wada2018_driver"):
        paper_comparisons(bad)
    with pytest.raises(ParameterError, match="participant"):
        compare_roles(metrics.drop(columns="participant"), "rms_head_roll_deg", "mild")


def test_participant_without_both_roles(metrics: pd.DataFrame) -> None:
    bad = metrics[
        ~((metrics.participant == "P3") & (metrics.role == "passenger") & (metrics.condition == "mild"))
    ]
    with pytest.raises(DataQualityError, match=r"P3 \(no passenger\)"):
        compare_roles(bad, "rms_head_roll_deg", "mild")
    with pytest.raises(DataQualityError, match="P3"):
        paper_comparisons(bad)
    row = compare_roles(bad, "rms_head_roll_deg", "mild", on_missing="drop").iloc[0]
    assert row["n"] == 5 and "P3" not in row["pairs"].split(",")
    assert "unpaired_dropped" in row["findings"] and "P3" in row["findings"]
    keep = [k for k in range(6) if k != 2]
    z_ref, _ = _ref(ROLL[("driver", "mild")][keep], ROLL[("passenger", "mild")][keep])
    assert abs(row["z"]) == pytest.approx(z_ref)
    with pytest.raises(DataQualityError, match=r"P3/passenger \(no mild\)"):
        compare_conditions(bad, "rms_head_roll_deg")


def test_all_nan_cell_is_dropped_and_named(metrics: pd.DataFrame) -> None:
    sel = (metrics.participant == "P2") & (metrics.role == "driver") & (metrics.condition == "hard")
    metrics.loc[sel, "corr_lat_acc_head_roll"] = np.nan
    row = compare_roles(metrics, "corr_lat_acc_head_roll", "hard").iloc[0]
    assert (row["n"], row["nan_dropped"]) == (5, 1)
    assert "no_valid_runs" in row["findings"] and "P2" in row["findings"]


def test_bad_levels_and_types(metrics: pd.DataFrame) -> None:
    with pytest.raises(DataQualityError, match=r"\['hard', 'mild'\]"):
        compare_roles(metrics, "rms_head_roll_deg", "extreme")
    with pytest.raises(DataQualityError, match="role"):
        compare_roles(metrics, "rms_head_roll_deg", "mild", y_role="rear")
    text = metrics.assign(rms_head_roll_deg=metrics["rms_head_roll_deg"].astype(str))
    with pytest.raises(ParameterError, match="not numeric"):
        compare_roles(text, "rms_head_roll_deg", "mild")
    with pytest.raises(ParameterError, match="not a table"):
        aggregate([1, 2, 3], "x")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="two conditions"):
        paper_comparisons(metrics, conditions=("mild", "hard", "x"))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="on_missing"):
        compare_roles(metrics, "rms_head_roll_deg", "mild", on_missing="ignore")  # type: ignore[arg-type]
    no_id = metrics.copy()
    no_id.loc[3, "role"] = None
    with pytest.raises(DataQualityError, match=r"rows \[3\]"):
        aggregate(no_id, "rms_head_roll_deg")


def test_all_zero_comparison_names_itself(metrics: pd.DataFrame) -> None:
    same = metrics.assign(msi_end_pct__wada2018_driver=metrics["msi_end_pct__wada2018"])
    with pytest.raises(
        DataQualityError, match=r"msi_end_pct \[mild\] wada2018_driver vs wada2018.*0 non-zero"
    ):
        paper_comparisons(same)


def test_msi_column_names() -> None:
    assert msi_column("wada2018") == "msi_end_pct__wada2018"
    with pytest.raises(ParameterError, match="msi"):
        msi_column("wada2018", "mean")  # type: ignore[arg-type]


def test_options_are_forwarded_and_labels_reserved(metrics: pd.DataFrame) -> None:
    one = compare_roles(metrics, "corr_lat_acc_head_roll", "mild", alternative="less").iloc[0]
    ref = stats.wilcoxon(
        CORR[("driver", "mild")],
        CORR[("passenger", "mild")],
        correction=False,
        alternative="less",
        method="asymptotic",
    )
    assert one["alternative"] == "less" and one["p"] == pytest.approx(ref.pvalue)
    assert format_result(one).split(", ")[4] == "one-tailed" and one["text"] == format_result(one, "report")
    with pytest.raises(ParameterError, match="x_label"):
        compare_roles(metrics, "corr_lat_acc_head_roll", "mild", x_label="d")
