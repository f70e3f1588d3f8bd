"""The group report's findings in words and its tables (msdata.report._summary), against the paper's
published numbers (Wada et al. 2018, §4.2: z = 2.20, n = 6, p = 0.028, r = 0.898 for six pairs of one
sign) and against SciPy and NumPy on the same pairs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from msdata.report import _summary
from msdata.stats import condition_order, wilcoxon

DRIVER = np.array([0.10, 0.12, 0.09, 0.15, 0.11, 0.13])
PASSENGER = DRIVER + np.array([1.0, 1.5, 2.0, 2.5, 3.0, 3.5]) / 100  # six differences of one sign


def row(x: np.ndarray, y: np.ndarray, **labels: str) -> pd.DataFrame:
    """A statistics-table row: msdata's Wilcoxon of the pairs with the table's identity columns."""
    x_label, y_label = labels.pop("x_label", "driver"), labels.pop("y_label", "passenger")
    out = wilcoxon(x, y, x_label=x_label, y_label=y_label)
    ident = {"family": "msi_by_role", "metric": "msi_slalom_peak_pct__wada2018", "condition": "mild"}
    return out.assign(**{**ident, **labels})


def test_a_significant_role_difference_in_the_papers_words() -> None:
    r = row(DRIVER, PASSENGER).iloc[0].to_dict()
    text = _summary.sentence([r])
    assert text.startswith(
        "The predicted MSI (slalom peak, wada2018) was lower for drivers than for passengers in the mild "
        "condition ("
    )
    # the paper's numbers for six pairs of one sign (its r from z rounded to 2 decimals)
    assert "z = -2.20, n = 6, ties = 0, p = 0.028" in text and "effect size r = 0.898" in text
    # the exact p: SciPy's exact distribution; the median difference: NumPy's, in the unit (%)
    exact = scipy.stats.wilcoxon(DRIVER, PASSENGER, method="exact").pvalue
    assert f"exact p = {exact:.3f}" in text
    assert f"median difference driver - passenger = {np.median(DRIVER - PASSENGER):#.3g} %" in text


def test_no_difference_and_p_below_the_last_decimal() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(0, 1, 6)
    b = a + np.array([0.3, -0.2, 0.1, -0.4, 0.25, -0.15])  # mixed signs
    r = row(a, b, metric="rms_head_roll_demeaned_deg", family="head_roll_by_role").iloc[0].to_dict()
    text = _summary.sentence([r])
    assert "did not differ significantly between drivers and passengers" in text and " deg;" in text
    # n = 12 pairs of one sign: exact p = 2/2^12 = 0.00049 is printed "< 0.001", never "= 0.000"
    x = np.arange(12.0)
    cond = row(
        x, x + np.arange(1, 13) / 10, x_label="mild", y_label="hard", condition="mild vs hard",
        metric="rms_head_roll_demeaned_deg", family="head_roll_by_condition",
    )  # fmt: skip
    assert float(cond["p_exact"].iloc[0]) == pytest.approx(2 / 2**12)
    text = _summary.sentence(cond.to_dict("records"))
    assert "was lower in the mild than in the hard condition" in text
    assert "exact p < 0.001" in text and "0.000" not in text


def test_one_sentence_per_quantity_and_the_tests_table() -> None:
    stats = pd.concat([row(DRIVER, PASSENGER), row(DRIVER, DRIVER[::-1], condition="hard")])
    para = _summary.results_paragraph(stats)
    assert "compared drivers with passengers. " in para  # only role tests in this table
    # one sentence for the quantity, its two conditions joined
    assert para.count("The predicted MSI (slalom peak, wada2018)") == 1
    assert "in the mild condition (" in para and "in the hard condition (" in para
    rows = _summary.test_rows(stats)
    assert len(rows) == 2 and len(rows[0]) == len(_summary.TEST_HEADER)
    head = dict(zip(_summary.TEST_HEADER, rows[0], strict=True))
    assert head["quantity [unit]"] == "MSI slalom peak [%] wada2018"
    assert head["n\npairs"] == "6" and head["exact\np"] == "0.031" and head["r"] == "0.898"


def test_quantities_have_words_and_units() -> None:
    assert _summary.quantity("rms_head_roll_deg")[1] == "deg"
    assert _summary.quantity("corr_lat_acc_head_roll") == ("correlation r(a_y, head roll)", "")
    assert _summary.quantity("msi_slalom_peak_pct") == ("predicted MSI (slalom peak)", "%")
    words, unit = _summary.quantity("b_m_s2")  # a personal MISC model's parameter
    assert unit == "m/s²" and "b_m_s2" in words and "half-saturation" in words


def test_conditions_in_the_papers_order_then_as_they_appear() -> None:
    assert condition_order(["hard", "night", "mild", "hard", "wet"]) == ["mild", "hard", "night", "wet"]


def test_findings_are_told_one_paragraph_per_code_worst_first() -> None:
    """One paragraph per code, the worst severity first (then the code's name), each with its count,
    its drives (sorted, six at most, then how many more), and its first three rows in drive order
    (drive-less rows last, the table's order kept among equals); rows without a code are left out."""
    from msdata.report._pdf import findings_by_code

    nan = float("nan")
    rows = [
        ("info", "zeta", "d2", "z one"),
        ("warning", "beta", "d3", "b one"),
        ("info", "zeta", None, "z no drive"),
        ("info", "zeta", "d1", "z two"),
        ("critical", "omega", "d9", "o one"),
        ("info", "zeta", "d1", "z three"),
        ("warning", None, "d1", "no code"),
        ("info", "alpha", nan, "a session"),
    ]
    f = pd.DataFrame(rows, columns=["severity", "code", "drive", "message"]).assign(
        stream=None, run=nan, role=None, source=None
    )
    out = findings_by_code(f, examples=3)
    assert [p.split(" × ")[0] for p in out] == ["CRITICAL omega", "WARNING beta", "INFO alpha", "INFO zeta"]
    zeta = out[-1]
    assert zeta.startswith("INFO zeta × 4 in drives d1, d2. E.g. d1: z two; d1: z three; d2: z one")
    assert zeta.endswith("; … and 1 more (findings.csv).")
    assert out[2] == "INFO alpha × 1. E.g. session: a session."
    assert not any("no code" in p for p in out)
    many = pd.concat([f.iloc[[1]].assign(drive=f"d{k}") for k in range(8)], ignore_index=True)
    (beta,) = findings_by_code(many)
    assert "in drives d0, d1, d2, d3, d4, d5 and 2 more." in beta and "× 8" in beta
    assert findings_by_code(f.iloc[:0]) == ["no data-quality findings"]
