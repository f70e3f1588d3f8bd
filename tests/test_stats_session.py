"""session_comparisons on hand-made metrics and exposures tables (issue 21, "One exposure per person").

Six participants; in each condition Pk drives drive ``Pk-<condition>`` with P(k+1) as passenger (P6 with
P1), two runs per participant × condition × role whose offsets cancel (the mean of a cell's runs is the
designed value); P2's hard drive is recorded in two files (``P2-hard-a``, ``P2-hard-b``). The exposures
table has one row per participant × condition × role with designed slalom and exposure MSI values. Every
expected statistic is computed here from the designed values with ``scipy.stats.wilcoxon`` (the sign of z
from the rank sums), by hand (counts, Holm) or from the design (who is dropped and why).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from msdata.errors import DataQualityError, ParameterError
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    MSI_BY_PARAMS,
    MSI_BY_PASSIVE_PARAMS,
    MSI_BY_ROLE,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    SOUND,
    UNSOUND_REASON,
    exposure_id,
    msi_column,
)
from msdata.stats import (
    STATS_COLUMNS,
    TABLE_FAMILIES,
    adjust_holm,
    cell_means,
    compare_roles,
    format_result,
    p_text,
    resolve_msi,
    session_comparisons,
    wilcoxon,
)

IDS = [f"P{k}" for k in range(1, 7)]
CONDS = ("mild", "hard")
ROLES = ("driver", "passenger")
SETS = ("wada2018", "wada2018_driver", "inoue2023")
K = np.arange(6, dtype=float)
REASON = "P3-hard: critical run_not_found"

# per (role, condition): participant k's designed value (the mean of their runs / their exposure)
ROLL = {
    ("driver", "mild"): np.array([2.10, 2.95, 3.42, 2.61, 3.88, 2.27]),
    ("passenger", "mild"): np.array([2.50, 2.70, 3.95, 3.30, 3.10, 3.05]),
    ("driver", "hard"): np.array([3.12, 4.01, 3.33, 4.46, 3.71, 4.90]),
    ("passenger", "hard"): np.array([3.60, 3.55, 4.21, 4.02, 4.93, 4.17]),
}
CORR = {
    ("driver", "mild"): -0.61 - 0.013 * K,
    ("passenger", "mild"): 0.21 + 0.017 * K,
    ("driver", "hard"): -0.70 - 0.011 * K,
    ("passenger", "hard"): 0.12 + 0.029 * K,
}
SLALOM = {
    "wada2018": {
        ("driver", "mild"): np.array([0.81, 0.66, 0.93, 0.58, 1.02, 0.74]),
        ("passenger", "mild"): np.array([0.95, 0.71, 0.89, 0.83, 1.31, 1.07]),
        ("driver", "hard"): np.array([1.21, 1.48, 1.05, 1.63, 1.37, 1.12]),
        ("passenger", "hard"): np.array([1.52, 1.44, 1.58, 1.96, 1.71, 1.39]),
    },
}
# the driver gains lower every driver's MSI by different amounts; inoue2023 scales and shifts wada2018
GAIN_DROP = np.array([0.031, 0.012, 0.057, 0.024, 0.046, 0.039])
SLALOM["wada2018_driver"] = {
    (r, c): v - GAIN_DROP if r == "driver" else v for (r, c), v in SLALOM["wada2018"].items()
}
INOUE_SHIFT = np.array([0.05, -0.03, 0.08, -0.06, 0.02, 0.11])
SLALOM["inoue2023"] = {key: 1.3 * v + INOUE_SHIFT for key, v in SLALOM["wada2018"].items()}
EXPOSURE_PEAK = {key: v + 0.4 + 0.01 * K for key, v in SLALOM["wada2018"].items()}
RUN_PEAK = {key: 0.5 * v + 0.02 * K for key, v in SLALOM["wada2018"].items()}
OFFSETS = (-0.1, 0.1)


def _drives_of(k: int, cond: str) -> list[str]:
    return ["P2-hard-a", "P2-hard-b"] if (k, cond) == (1, "hard") else [f"{IDS[k]}-{cond}"]


def _driver_of(k: int) -> int:
    """The driver of passenger k's drives (P(k-1))."""
    return (k - 1) % 6


def build_metrics() -> pd.DataFrame:
    rows = []
    for (role, cond), roll in ROLL.items():
        for k, pid in enumerate(IDS):
            drives = _drives_of(k if role == "driver" else _driver_of(k), cond)
            for run, off in enumerate(OFFSETS, start=1):
                rows.append(
                    {
                        "session": "S",
                        "drive": drives[min(run - 1, len(drives) - 1)],
                        "condition": cond,
                        "run": run,
                        "role": role,
                        "participant": pid,
                        RMS_HEAD_ROLL_DEMEANED_DEG: roll[k] + off,
                        CORR_LAT_ACC_HEAD_ROLL: CORR[(role, cond)][k] + 0.1 * off,
                        msi_column("run_peak", "wada2018"): RUN_PEAK[(role, cond)][k] + 0.01 * off,
                        SOUND: True,
                        UNSOUND_REASON: "",
                    }
                )
    return pd.DataFrame(rows)


def build_exposures() -> pd.DataFrame:
    rows = []
    for role, cond in ROLL:
        for k, pid in enumerate(IDS):
            row = {
                "session": "S",
                "exposure": exposure_id(pid, cond, role),
                "participant": pid,
                "condition": cond,
                "role": role,
                "drives": ",".join(_drives_of(k if role == "driver" else _driver_of(k), cond)),
                SOUND: True,
                UNSOUND_REASON: "",
            }
            for p in SETS:
                row[msi_column("slalom_peak", p)] = SLALOM[p][(role, cond)][k]
            row[msi_column("exposure_peak", "wada2018")] = EXPOSURE_PEAK[(role, cond)][k]
            rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture
def metrics() -> pd.DataFrame:
    return build_metrics()


@pytest.fixture
def exposures() -> pd.DataFrame:
    return build_exposures()


def mark_unsound(table: pd.DataFrame) -> pd.DataFrame:
    """Drive P3-hard (P3 driving, P4 riding) had a critical finding."""
    bad = table["drive" if "drive" in table else "drives"] == "P3-hard"
    out = table.copy()
    out.loc[bad, SOUND] = False
    out.loc[bad, UNSOUND_REASON] = REASON
    assert bad.sum() == (4 if "drive" in table else 2)
    return out


def ref(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """scipy.stats.wilcoxon in the paper's convention; z signed by T+ against its mean."""
    res = stats.wilcoxon(x, y, zero_method="wilcox", correction=False, method="asymptotic")
    d = np.asarray(x) - np.asarray(y)
    ranks = stats.rankdata(np.abs(d))
    t_plus, n = ranks[d > 0].sum(), d.size
    z = abs(float(res.zstatistic)) * np.sign(t_plus - n * (n + 1) / 4)
    exact = stats.wilcoxon(x, y, zero_method="wilcox", method="exact").pvalue
    return {"z": z, "p": float(res.pvalue), "p_exact": float(exact), "n": n}


def check(row: pd.Series, x: np.ndarray, y: np.ndarray) -> None:
    r = ref(x, y)
    assert row["z"] == pytest.approx(r["z"], abs=1e-12)
    assert row["p"] == pytest.approx(r["p"], rel=1e-12)
    assert row["p_exact"] == pytest.approx(r["p_exact"], rel=1e-12)
    assert row["n"] == r["n"]
    assert row["mean_x"] == pytest.approx(np.mean(x)) and row["mean_y"] == pytest.approx(np.mean(y))


def one(table: pd.DataFrame, **where: object) -> pd.Series:
    sel = np.ones(len(table), dtype=bool)
    for k, v in where.items():
        sel &= (table[k] == v).to_numpy()
    assert sel.sum() == 1, (where, sel.sum())
    return table[sel].iloc[0]


# ---------------------------------------------------------------------------------------- exposures
def test_exposure_msi_is_one_value_per_exposure(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    table, findings = session_comparisons(metrics, exposures)  # default: slalom_peak
    assert list(table.columns) == [*STATS_COLUMNS, "text"]
    for cond in CONDS:
        col = msi_column("slalom_peak", "wada2018")
        row = one(table, family=MSI_BY_ROLE, condition=cond, metric=col)
        check(row, SLALOM["wada2018"][("driver", cond)], SLALOM["wada2018"][("passenger", cond)])
        assert (row["pairing"], row["pairs"], row["dropped"]) == ("participant", ",".join(IDS), "")
        assert row["text"] == format_result(row, "report")
    # run quantities from the metrics table: the mean of each cell's runs
    row = one(table, family="head_roll_by_role", condition="hard")
    assert row["metric"] == RMS_HEAD_ROLL_DEMEANED_DEG
    check(row, ROLL[("driver", "hard")], ROLL[("passenger", "hard")])
    assert not [f for f in findings if f.code == "comparison_skipped"]


def test_two_rows_for_one_exposure_are_an_error_naming_them(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    extra = exposures[(exposures.participant == "P2") & (exposures.condition == "hard")].iloc[[0]]
    extra = extra.assign(exposure="P2-hard-driver#2")
    doubled = pd.concat([exposures, extra], ignore_index=True)
    with pytest.raises(
        DataQualityError, match=r"P2/hard/driver: 2 rows \(P2-hard-driver, P2-hard-driver#2\)"
    ):
        session_comparisons(metrics, doubled)
    with pytest.raises(DataQualityError, match="P2/hard/driver: 2 rows"):
        compare_roles(doubled, msi_column("slalom_peak", "wada2018"), "hard")
    # nothing is averaged over recordings: a drive MSI of two recordings of one cell is an error too
    drives = pd.DataFrame(
        {"participant": ["P2", "P2"], "role": "driver", "condition": "hard",
         "drive": ["P2-hard-a", "P2-hard-b"], msi_column("drive_peak", "wada2018"): [1.0, 2.0]}
    )  # fmt: skip
    with pytest.raises(DataQualityError, match=r"P2/hard/driver: 2 rows \(P2-hard-a, P2-hard-b\)"):
        compare_roles(drives, msi_column("drive_peak", "wada2018"), "hard")


def test_aliases_name_the_exposure_quantity(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    assert [resolve_msi(q) for q in ("drive_peak", "drive_end", "end", "peak")] == [
        "exposure_peak",
        "exposure_end",
        "run_end",
        "run_peak",
    ]
    with pytest.raises(ParameterError, match="'drive_peak' = 'exposure_peak'"):
        resolve_msi("drive_mean")
    table, _ = session_comparisons(metrics, exposures, msi_quantity="drive_peak")
    col = msi_column("exposure_peak", "wada2018")
    row = one(table, family=MSI_BY_ROLE, condition="mild")
    assert row["metric"] == col  # the real column, not the alias
    check(row, EXPOSURE_PEAK[("driver", "mild")], EXPOSURE_PEAK[("passenger", "mild")])
    # the exposures table has no other set of this quantity: no parameter families
    assert set(table["family"]) & {MSI_BY_PARAMS, MSI_BY_PASSIVE_PARAMS} == set()


def test_run_quantities_come_from_the_metrics_table(metrics: pd.DataFrame) -> None:
    table, _ = session_comparisons(metrics, None, msi_quantity="run_peak")
    row = one(table, family=MSI_BY_ROLE, condition="hard")
    assert row["metric"] == msi_column("run_peak", "wada2018")
    check(row, RUN_PEAK[("driver", "hard")], RUN_PEAK[("passenger", "hard")])
    # an exposure quantity without an exposures table: no MSI comparison, and a finding that says so
    table, findings = session_comparisons(metrics, None)
    assert MSI_BY_ROLE not in set(table["family"])
    assert any(f.code == "comparison_skipped" and "no exposures table" in f.message for f in findings)


def test_the_old_drives_argument_is_refused(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    with pytest.raises(ParameterError, match="exposures"):
        session_comparisons(metrics, drives=exposures)


# ---------------------------------------------------------------------------------------- soundness
def test_unsound_cells_are_left_out_and_named(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    table, findings = session_comparisons(mark_unsound(metrics), mark_unsound(exposures))
    keep = [0, 1, 4, 5]  # P3 drove P3-hard, P4 rode in it
    both = f"P3 ({REASON}), P4 ({REASON})"
    for family, value, design in (
        ("head_roll_by_role", RMS_HEAD_ROLL_DEMEANED_DEG, ROLL),
        ("correlation_by_role", CORR_LAT_ACC_HEAD_ROLL, CORR),
        (MSI_BY_ROLE, msi_column("slalom_peak", "wada2018"), SLALOM["wada2018"]),
    ):
        row = one(table, family=family, condition="hard", metric=value)
        check(row, design[("driver", "hard")][keep], design[("passenger", "hard")][keep])
        assert row["dropped"] == both and row["pairs"] == "P1,P2,P5,P6"
        assert row["text"].endswith(f"; paired by participant; dropped: {both}")
        mild = one(table, family=family, condition="mild", metric=value)
        assert mild["dropped"] == "" and mild["n"] == 6
    cond = one(table, family="head_roll_by_condition")
    assert cond["n"] == 10 and cond["dropped"] == f"P3/driver ({REASON}), P4/passenger ({REASON})"
    gains = one(table, family=MSI_BY_PARAMS, condition="hard")  # drivers only: P3
    assert gains["dropped"] == f"P3 ({REASON})" and gains["n"] == 5
    dropped = [f for f in findings if f.code == "unsound_dropped"]
    assert dropped and all(REASON in f.message for f in dropped)


def test_include_unsound_keeps_them_and_says_so(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    table, findings = session_comparisons(
        mark_unsound(metrics), mark_unsound(exposures), include_unsound=True
    )
    row = one(table, family="head_roll_by_role", condition="hard")
    check(row, ROLL[("driver", "hard")], ROLL[("passenger", "hard")])
    assert row["dropped"] == f"unsound included: P3 ({REASON}), P4 ({REASON})"
    assert "dropped: unsound included: P3" in row["text"]
    assert any(f.code == "unsound_included" and f.severity == "warning" for f in findings)


def test_a_table_without_the_sound_column_is_all_sound(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    bare, _ = session_comparisons(
        metrics.drop(columns=[SOUND, UNSOUND_REASON]), exposures.drop(columns=[SOUND, UNSOUND_REASON])
    )
    full, _ = session_comparisons(metrics, exposures)
    pd.testing.assert_series_equal(bare["z"], full["z"])
    assert (bare["dropped"] == "").all()
    # sound False without a reason column: the reason says so
    no_reason = mark_unsound(metrics).drop(columns=UNSOUND_REASON)
    row = compare_roles(no_reason, RMS_HEAD_ROLL_DEMEANED_DEG, "hard").iloc[0]
    assert row["dropped"] == "P3 (sound = False), P4 (sound = False)"


def test_soundness_must_be_true_or_false(metrics: pd.DataFrame) -> None:
    bad = metrics.astype({SOUND: object})
    bad.loc[5, SOUND] = None
    with pytest.raises(DataQualityError, match=r"sound.*rows \[5\]"):
        compare_roles(bad, RMS_HEAD_ROLL_DEMEANED_DEG, "mild")


# ---------------------------------------------------------------------------------------- pairing
def test_pairing_by_drive_pairs_the_two_occupants_of_a_drive(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    table, _ = session_comparisons(metrics, exposures, pairing="drive")
    passengers_of_drives = [(k + 1) % 6 for k in range(6)]  # drive Pk-c: driver k, passenger k+1
    for cond in CONDS:
        row = one(table, family="head_roll_by_role", condition=cond)
        check(row, ROLL[("driver", cond)], ROLL[("passenger", cond)][passengers_of_drives])
        assert row["pairing"] == "drive"
        keys = sorted("+".join(_drives_of(k, cond)) for k in range(6))
        assert row["pairs"] == ",".join(keys)
        assert "paired by drive" in row["text"]
        msi = one(table, family=MSI_BY_ROLE, condition=cond, metric=msi_column("slalom_peak", "wada2018"))
        check(
            msi,
            SLALOM["wada2018"][("driver", cond)],
            SLALOM["wada2018"][("passenger", cond)][passengers_of_drives],
        )
    assert "P2-hard-a+P2-hard-b" in one(table, family="head_roll_by_role", condition="hard")["pairs"]
    # every row says how it paired
    pairing = dict(zip(table["family"], table["pairing"], strict=True))
    assert pairing == {
        "head_roll_by_role": "drive",
        "correlation_by_role": "drive",
        MSI_BY_ROLE: "drive",
        "head_roll_by_condition": "participant/role",
        MSI_BY_PARAMS: "participant",
        MSI_BY_PASSIVE_PARAMS: "participant",
    }
    default, _ = session_comparisons(metrics, exposures)
    assert set(default.loc[default.family == "head_roll_by_role", "pairing"]) == {"participant"}


def test_exposures_pair_by_drive_only_with_identical_drives(exposures: pd.DataFrame) -> None:
    e = exposures.copy()
    col = msi_column("slalom_peak", "wada2018")
    sel = (e.participant == "P5") & (e.condition == "hard") & (e.role == "driver")
    e.loc[sel, "drives"] = "P5-hard-b,P5-hard"  # P6 rode only in P5-hard
    row = compare_roles(e, col, "hard", pairing="drive", on_missing="drop").iloc[0]
    assert row["dropped"] == "P5-hard (no driver), P5-hard+P5-hard-b (no passenger)"
    assert row["n"] == 5
    with pytest.raises(DataQualityError, match=r"P5-hard \(no driver\)"):
        compare_roles(e, col, "hard", pairing="drive")
    with pytest.raises(ParameterError, match="pairing"):
        compare_roles(e, col, "hard", pairing="car")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="drive ids"):
        compare_roles(e.drop(columns="drives"), col, "hard", pairing="drive")


# ---------------------------------------------------------------------------------------- parameter sets
def test_roles_use_passive_sets_and_driver_gains_their_baseline(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    table, _ = session_comparisons(metrics, exposures)
    by_role = set(table.loc[table.family == MSI_BY_ROLE, "metric"])
    assert by_role == {msi_column("slalom_peak", "wada2018"), msi_column("slalom_peak", "inoue2023")}
    for cond in CONDS:
        row = one(table, family=MSI_BY_PARAMS, condition=cond)
        assert (row["x_label"], row["y_label"], row["metric"]) == (
            "wada2018_driver",
            "wada2018",
            "msi_slalom_peak_pct",
        )
        check(row, SLALOM["wada2018_driver"][("driver", cond)], SLALOM["wada2018"][("driver", cond)])
        assert row["z"] < 0 and row["n_positive"] == 0  # the driver gains lower every driver's MSI
        for role in ROLES:
            other = one(table, family=MSI_BY_PASSIVE_PARAMS, condition=f"{cond} ({role})")
            assert (other["x_label"], other["y_label"]) == ("inoue2023", "wada2018")
            check(other, SLALOM["inoue2023"][(role, cond)], SLALOM["wada2018"][(role, cond)])
    order = [TABLE_FAMILIES.index(f) for f in table["family"]]
    assert order == sorted(order)  # rows in family order


def test_a_driver_gain_set_without_its_baseline_is_not_compared(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    table, findings = session_comparisons(metrics, exposures, params=["wada2018_driver", "inoue2023"])
    assert MSI_BY_PARAMS not in set(table["family"]) and MSI_BY_PASSIVE_PARAMS not in set(table["family"])
    assert set(table.loc[table.family == MSI_BY_ROLE, "metric"]) == {msi_column("slalom_peak", "inoue2023")}
    assert any("baseline 'wada2018' is not among the sets" in f.message for f in findings)
    # a registry of one's own: inoue2023 declared a driver-gain variant of wada2018
    table, _ = session_comparisons(
        metrics, exposures, params=["wada2018", "inoue2023"], driver_gain_sets={"inoue2023": "wada2018"}
    )
    row = one(table, family=MSI_BY_PARAMS, condition="mild")
    check(row, SLALOM["inoue2023"][("driver", "mild")], SLALOM["wada2018"][("driver", "mild")])


# ---------------------------------------------------------------------------------------- Holm, text
def _holm_by_hand(p: list[float]) -> list[float]:
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out, running = [0.0] * m, 0.0
    for j, i in enumerate(order):
        running = max(running, (m - j) * p[i])
        out[i] = min(1.0, running)
    return out


def test_holm_within_every_family(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    table, _ = session_comparisons(metrics, exposures, holm=True)
    assert list(table.columns) == [*STATS_COLUMNS, "p_holm", "p_exact_holm", "text"]
    for family, part in table.groupby("family"):
        assert part["p_holm"].tolist() == pytest.approx(_holm_by_hand(part["p"].tolist())), family
        assert part["p_exact_holm"].tolist() == pytest.approx(_holm_by_hand(part["p_exact"].tolist()))
    row = one(table, family=MSI_BY_ROLE, condition="mild", metric=msi_column("slalom_peak", "wada2018"))
    assert f"Holm p = {row['p_holm']:.3f}, Holm exact p = {row['p_exact_holm']:.3f}" in row["text"]
    assert adjust_holm([0.2]).tolist() == [0.2]


def test_the_paired_share_by_hand() -> None:
    # d = 1, 0, -2, 3, 0, 4, -5, 6: 4 positive, 2 negative, 2 zero -> share = (4 + 2/2)/8
    d = np.array([1.0, 0.0, -2.0, 3.0, 0.0, 4.0, -5.0, 6.0])
    y = np.linspace(10.0, 17.0, d.size)
    row = wilcoxon(y + d, y, x_label="driver", y_label="passenger").iloc[0]
    assert (row["n_positive"], row["n_negative"], row["zeros"], row["n_pairs"]) == (4, 2, 2, 8)
    assert row["share_positive"] == 0.625
    assert wilcoxon(y, y + d).iloc[0]["share_positive"] == 0.375  # 1 - share when x and y swap
    assert "driver > passenger in 4 of 8 pairs, 2 tied counted half (share = 0.625)" in format_result(
        row, "report"
    )
    # all six paired differences negative while the participants differ much more among themselves: the
    # paired share is 0, the unpaired CLES 8/36 (an x above a y in 8 of the 36 combinations)
    y6 = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    x6 = y6 - np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    six = wilcoxon(x6, y6).iloc[0]
    unpaired = sum(float(a > b) + 0.5 * float(a == b) for a in x6 for b in y6) / 36
    assert six["share_positive"] == 0.0 and six["rbc"] == -1.0
    assert six["cles_unpaired"] == pytest.approx(unpaired) and unpaired == pytest.approx(15 / 36)


def test_exact_p_beside_p_and_the_disagreement_in_words() -> None:
    # n = 6, one negative difference of rank 1 (T = 1): p = 0.046 but exact p = 4/64 = 0.0625
    d = np.array([-0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    row = wilcoxon(d, np.zeros(6), x_label="driver", y_label="passenger").iloc[0]
    text = format_result(row, "report")
    assert text.startswith(
        "z = 1.99 (driver > passenger), n = 6, ties = 0, p = 0.046, exact p = 0.062 (disagrees with p at "
        "alpha = 0.05), two-tailed, r = 0.812"
    )


def test_a_p_that_is_not_zero_is_never_printed_as_zero() -> None:
    d = np.arange(1.0, 31.0)  # 30 positive differences: exact p = 2/2^30
    row = wilcoxon(d, np.zeros(d.size)).iloc[0]
    assert row["p_exact"] == pytest.approx(2.0**-29)
    text = format_result(row, "report")
    assert "p < 0.001" in text and "exact p < 0.001" in text and "0.000," not in text
    assert "= 0.000" not in format_result({**row.to_dict(), "p_holm": 1e-7}, "report")
    assert p_text(0.00049) == "p < 0.001" and p_text(0.0005, 4) == "p = 0.0005"


# ---------------------------------------------------------------------------------------- means
def test_cell_means_are_over_participants_and_sound_cells() -> None:
    m = pd.DataFrame(
        {"participant": ["P1", "P1", "P1", "P2", "P3"], "role": "driver", "condition": "mild",
         "x_deg": [1.0, 2.0, 6.0, 5.0, 100.0], SOUND: [True, True, True, True, False],
         UNSOUND_REASON: ["", "", "", "", REASON]}
    )  # fmt: skip
    means = cell_means(m, ["x_deg"]).reset_index().to_dict("records")
    # P1: mean of 3 runs = 3; P2: 5; P3 unsound: left out -> (3 + 5)/2 (over runs it would be 3.5)
    assert means == [{"condition": "mild", "role": "driver", "cells": 2, "unsound": 1, "x_deg": 4.0}]
    kept = cell_means(m, ["x_deg"], include_unsound=True).iloc[0]
    assert (kept["cells"], kept["x_deg"]) == (3, pytest.approx(108 / 3))


def test_cell_means_give_a_driver_gain_set_for_drivers_only(exposures: pd.DataFrame) -> None:
    """A driver-gain set's means are over the drivers only (the passengers' cells NaN), whether the set is
    the default registry's (wada2018_driver) or the caller's (``driver_gain_sets``); a passive set keeps
    both roles."""
    gain, passive = msi_column("slalom_peak", "wada2018_driver"), msi_column("slalom_peak", "inoue2023")
    default = cell_means(exposures, [gain, passive])
    mine = cell_means(exposures, [gain, passive], driver_gain_sets={"inoue2023": "wada2018"})
    for cond in ("mild", "hard"):
        drivers = exposures[(exposures["condition"] == cond) & (exposures["role"] == "driver")]
        assert default.loc[(cond, "driver"), gain] == pytest.approx(drivers[gain].mean())
        assert np.isnan(default.loc[(cond, "passenger"), gain])
        assert np.isfinite(default.loc[(cond, "passenger"), passive])
        assert np.isnan(mine.loc[(cond, "passenger"), passive])  # the caller's registry names it
        assert np.isfinite(mine.loc[(cond, "passenger"), gain])  # and no longer the default's set
        assert mine.loc[(cond, "driver"), passive] == pytest.approx(drivers[passive].mean())


def test_cell_means_equal_the_statistics_means(metrics: pd.DataFrame, exposures: pd.DataFrame) -> None:
    """The mean the reports print (over the sound cells) is the mean the statistics compare when every
    pair is complete; where a pair is dropped, the cell mean keeps its other member (stats.csv's mean_x and
    mean_y are over the pairs tested)."""
    m, e = mark_unsound(metrics), mark_unsound(exposures)
    table, _ = session_comparisons(m, e)
    col = msi_column("slalom_peak", "wada2018")
    means = cell_means(e, [col])
    mild = one(table, family=MSI_BY_ROLE, condition="mild", metric=col)
    assert means.loc[("mild", "driver"), col] == pytest.approx(mild["mean_x"])
    assert means.loc[("mild", "passenger"), col] == pytest.approx(mild["mean_y"])
    roll = cell_means(m, [RMS_HEAD_ROLL_DEMEANED_DEG])
    hard = one(table, family="head_roll_by_role", condition="hard")
    assert roll.loc[("hard", "driver"), RMS_HEAD_ROLL_DEMEANED_DEG] == pytest.approx(
        np.mean(ROLL[("driver", "hard")][[0, 1, 3, 4, 5]])  # P3 left out as driver only
    )
    assert hard["mean_x"] == pytest.approx(np.mean(ROLL[("driver", "hard")][[0, 1, 4, 5]]))  # pairs: P4 too
    assert roll.loc[("hard", "driver"), "unsound"] == 1


def test_a_one_occupant_session_says_once_that_roles_are_not_compared(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    """Drivers only: no driver–passenger comparison is attempted, one info finding says why (no warning
    per comparison), and every other family is what the full session gives for the drivers."""
    drivers = metrics[metrics["role"] == "driver"]
    table, findings = session_comparisons(drivers, exposures[exposures["role"] == "driver"])
    skipped = [f for f in findings if f.code == "comparison_skipped"]
    assert [f.severity for f in skipped] == ["info"] and "every analysed occupant is a driver" in skipped[
        0
    ].message
    assert not set(table["family"]) & {"head_roll_by_role", "correlation_by_role", "msi_by_role"}
    assert "head_roll_by_condition" in set(table["family"])
    full, _ = session_comparisons(metrics, exposures)
    roles = {"head_roll_by_role", "correlation_by_role", "msi_by_role"}
    assert set(table["family"]) <= set(full["family"]) - roles


def test_a_one_participant_session_says_once_that_nothing_is_compared(
    metrics: pd.DataFrame, exposures: pd.DataFrame
) -> None:
    """One participant (issue 22, item 6): the signed-rank tests pair participants, so none applies: one
    info finding says so instead of a comparison_skipped warning per comparison; with two participants
    the tests run (too few pairs is then the test's own finding, not this one)."""
    first = sorted(metrics["participant"].unique())[:2]
    for k in (1, 2):
        m = metrics[metrics["participant"].isin(first[:k])]
        e = exposures[exposures["participant"].isin(first[:k])]
        table, findings = session_comparisons(m, e)
        one = [f for f in findings if "the session has one participant" in f.message]
        if k == 1:
            assert len(table) == 0 and [f.severity for f in findings] == ["info"], findings
            assert len(one) == 1 and first[0] in one[0].message and one[0].code == "comparison_skipped"
        else:
            assert not one and len(table) > 0
