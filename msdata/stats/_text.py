"""Text of a Wilcoxon result in the paper's style (and a fuller variant).

Styles
------
The styles of :func:`format_result`:

``"paper"``: the items the paper prints: z with ``z_decimals`` decimals and the direction in
words, ``(x > y)`` when z > 0 (T⁺ above its mean), ``(x < y)`` when z < 0; ``n`` (non-zero pairs),
``ties`` (the zero differences, as the paper calls them), p with ``p_decimals`` decimals
(``p < 0.001`` below), ``two-tailed`` / ``one-tailed``, and r = |z_rounded|/√n to 3 decimals:
**the paper computes r from z already rounded to 2 decimals** (2.20/√6 = 0.898, 1.99/√6 =
0.812; its 0.899 for z = −2.201 is the same rule with ``z_decimals=3``).

``"report"`` (the ``text`` column of the statistics table, ``stats.txt``, the console and the
group report): the paper's items with the exact p beside p (``Monte Carlo p`` for a sampled
permutation p) and, when they fall on opposite sides of ``alpha``, ``(disagrees with p at
alpha = 0.05)``; then, each when the row has it, Holm's p (``p_holm``, ``p_exact_holm``), the
effect sizes (RBC and the share of pairs with x > y, zeros counted half), the pairing and who
was dropped (``dropped``).

``"full"``: signed 4-decimal z, p, T⁺, T⁻, exact p with its method, Holm p, unrounded r, RBC,
the paired share and the unpaired CLES.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

import pandas as pd

from msdata.errors import ParameterError, describe

__all__ = ["direction", "format_result", "p_text", "paper_r"]

_NEEDED = ("z", "n", "zeros", "p", "alternative")


def _fixed(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, without a ``-0.00``."""
    rounded = round(float(value), decimals)
    if rounded == 0:
        rounded = 0.0
    return f"{rounded:.{decimals}f}"


def p_text(p: float, decimals: int = 3, name: str = "p") -> str:
    """``p = 0.028``, or ``p < 0.001`` below the last printed decimal: a p-value that is not 0 is never
    printed as 0.

    >>> p_text(0.0277), p_text(0.03125, name="exact p"), p_text(4e-6), p_text(4e-6, 6)
    ('p = 0.028', 'exact p = 0.031', 'p < 0.001', 'p = 0.000004')
    """
    if not math.isfinite(p):
        return f"{name} = nan"
    floor = 10.0**-decimals
    if p < floor:
        return f"{name} < {floor:.{decimals}f}"
    return f"{name} = {p:.{decimals}f}"


def paper_r(z: float, n: int, z_decimals: int = 2) -> float:
    """The effect size r = |z|/sqrt(n) as the paper prints it: from z already rounded to ``z_decimals``
    (2.20/sqrt(6) = 0.898 for z = -2.2014); NaN for a non-finite z or n < 1.

    >>> round(paper_r(-2.2014, 6), 3), round(paper_r(-2.2014, 6, 3), 3)
    (0.898, 0.899)
    """
    if not math.isfinite(z) or n < 1:
        return float("nan")
    return abs(float(_fixed(z, z_decimals))) / math.sqrt(n)


def _finite(data: Mapping[str, Any], key: str) -> float | None:
    v = data.get(key)
    if v is None or isinstance(v, str):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def direction(data: Mapping[str, Any], z_text: str = "") -> str:
    """`` (x > y)`` / `` (x < y)`` from the sign of z and the labels; empty when z (as printed) is 0 or
    the labels are absent.

    >>> direction({"z": -1.5, "x_label": "driver", "y_label": "passenger"})
    ' (driver < passenger)'
    """
    z = float(data["z"])
    if (
        "x_label" not in data
        or "y_label" not in data
        or not math.isfinite(z)
        or z == 0
        or float(z_text or 1) == 0
    ):
        return ""
    return f" ({data['x_label']} {'>' if z > 0 else '<'} {data['y_label']})"


def _exact_text(data: Mapping[str, Any], decimals: int) -> str:
    """``exact p = 0.062 (disagrees with p at alpha = 0.05)``; empty without an exact p."""
    p_exact = _finite(data, "p_exact")
    if p_exact is None:
        return ""
    name = "Monte Carlo p" if data.get("p_exact_method") == "permutation_mc" else "exact p"
    text = p_text(p_exact, decimals, name)
    if bool(data.get("disagree", False)):
        alpha = _finite(data, "alpha") or 0.05
        text += f" (disagrees with p at alpha = {alpha:g})"
    return text


def _holm_text(data: Mapping[str, Any], decimals: int) -> str:
    """``Holm p = 0.083, Holm exact p = 0.125``; empty without Holm's p."""
    parts = []
    if (h := _finite(data, "p_holm")) is not None:
        parts.append(p_text(h, decimals, "Holm p"))
    if (h := _finite(data, "p_exact_holm")) is not None:
        parts.append(p_text(h, decimals, "Holm exact p"))
    return ", ".join(parts)


def _share_text(data: Mapping[str, Any]) -> str:
    """``driver > passenger in 0 of 6 pairs (share = 0.000)``, zeros counted half; empty without the
    counts."""
    share = _finite(data, "share_positive")
    n_pos, n_pairs = _finite(data, "n_positive"), _finite(data, "n_pairs")
    if share is None or n_pos is None or n_pairs is None:
        return ""
    x, y = data.get("x_label", "x"), data.get("y_label", "y")
    zeros = int(data.get("zeros", 0) or 0)
    tied = f", {zeros} tied counted half" if zeros else ""
    return f"{x} > {y} in {int(n_pos)} of {int(n_pairs)} pairs{tied} (share = {share:.3f})"


def _report_tail(data: Mapping[str, Any], decimals: int) -> list[str]:
    """The groups after the test's own numbers: Holm, effect sizes, pairing, who was dropped."""
    groups = []
    if holm := _holm_text(data, decimals):
        groups.append(holm)
    sizes = []
    if (rbc := _finite(data, "rbc")) is not None:
        sizes.append(f"RBC = {rbc:.3f}")
    if share := _share_text(data):
        sizes.append(share)
    if sizes:
        groups.append(", ".join(sizes))
    if isinstance(data.get("pairing"), str) and data["pairing"]:
        groups.append(f"paired by {data['pairing']}")
    if isinstance(data.get("dropped"), str) and data["dropped"]:
        groups.append(f"dropped: {data['dropped']}")
    return groups


def format_result(
    row: pd.Series | pd.DataFrame | Mapping[str, Any],
    style: Literal["paper", "report", "full"] = "paper",
    *,
    z_decimals: int = 2,
    p_decimals: int = 3,
) -> str:
    """Text of one Wilcoxon result, e.g. ``z = -2.20 (driver < passenger), n = 6, ties = 0, p = 0.028, ...``.

    z is printed **signed**, as in the table (z > 0 when x, the first-named group, tends to exceed y),
    and its direction is said in words after it; a z printed as 0 has no direction.

    Parameters
    ----------
    row
        One row of :func:`msdata.stats.wilcoxon` or of the statistics table (a Series, a mapping or a
        one-row DataFrame) with at least ``z``, ``n``, ``zeros``, ``p``, ``alternative`` (and
        ``x_label``, ``y_label`` for the direction; ``n_ranked``, ``T_plus`` ... for ``style="full"``).
    style
        ``"paper"`` (the items the paper prints), ``"report"`` (those with the exact p, Holm's p, the
        effect sizes, the pairing and who was dropped: the ``text`` column) or ``"full"``: each
        described in *Styles* of :mod:`msdata.stats._text`.
    z_decimals, p_decimals
        Decimals of z and of the p-values (a p below the last decimal is ``p < 0.001``, never 0).

    Returns
    -------
    str
        One line of text.

    Examples
    --------
    >>> row = {"z": -2.2014, "n": 6, "zeros": 0, "p": 0.0277, "alternative": "two-sided",
    ...        "n_ranked": 6, "x_label": "driver", "y_label": "passenger"}
    >>> format_result(row)
    'z = -2.20 (driver < passenger), n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898'
    >>> format_result({**row, "x_label": "wada2018_driver", "y_label": "wada2018"}, z_decimals=3)
    'z = -2.201 (wada2018_driver < wada2018), n = 6, ties = 0, p = 0.028, two-tailed, r = 0.899'
    >>> format_result({**row, "z": 1.9917, "p": 0.0464,  # doctest: +NORMALIZE_WHITESPACE
    ...                "p_exact": 0.0625, "disagree": True, "alpha": 0.05, "p_holm": 0.0928,
    ...                "rbc": 0.905, "n_positive": 5, "n_pairs": 6, "share_positive": 5 / 6,
    ...                "pairing": "participant",
    ...                "dropped": "P07 (P07-hard: critical run_not_found)"}, "report")
    'z = 1.99 (driver > passenger), n = 6, ties = 0, p = 0.046, exact p = 0.062 (disagrees with p at
    alpha = 0.05), two-tailed, r = 0.812; Holm p = 0.093; RBC = 0.905, driver > passenger in 5 of 6
    pairs (share = 0.833); paired by participant; dropped: P07 (P07-hard: critical run_not_found)'
    """
    data = _as_mapping(row)
    if style not in ("paper", "report", "full"):
        raise ParameterError(
            describe(
                "unknown text style",
                field="style",
                expected="'paper', 'report' or 'full'",
                found=repr(style),
            )
        )
    if style == "full":
        return _full_text(data)
    return _paper_text(data, style == "report", z_decimals, p_decimals)


def _tails(data: Mapping[str, Any]) -> str:
    return "two-tailed" if data["alternative"] == "two-sided" else "one-tailed"


def _paper_text(data: Mapping[str, Any], report: bool, z_decimals: int, p_decimals: int) -> str:
    """The ``"paper"`` style, or with ``report`` the ``"report"`` style (*Styles*)."""
    z = float(data["z"])
    n = int(data["n"])
    n_ranked = int(data.get("n_ranked", n))
    z_text = _fixed(z, z_decimals) if math.isfinite(z) else "nan"
    r_paper = paper_r(z, n_ranked, z_decimals)
    items = [
        f"z = {z_text}{direction(data, z_text)}",
        f"n = {n}",
        f"ties = {int(data['zeros'])}",
        p_text(float(data["p"]), p_decimals),
    ]
    if report and (exact := _exact_text(data, p_decimals)):
        items.append(exact)
    items += [_tails(data), f"r = {r_paper:.3f}"]
    head = ", ".join(items)
    return "; ".join([head, *_report_tail(data, p_decimals)]) if report else head


def _full_text(data: Mapping[str, Any]) -> str:
    """The ``"full"`` style (*Styles*): z, p and r to 4 decimals, the effect sizes to 3."""
    z = float(data["z"])
    n = int(data["n"])
    n_ranked = int(data.get("n_ranked", n))
    parts = [f"z = {_fixed(z, 4)}", f"n = {n}", f"ties = {int(data['zeros'])}"]
    if "T_plus" in data and "T_minus" in data:
        parts.append(f"T+ = {float(data['T_plus']):g}, T- = {float(data['T_minus']):g}")
    parts.append(p_text(float(data["p"]), 4))
    if (p_exact := _finite(data, "p_exact")) is not None:
        parts.append(p_text(p_exact, 4, f"{data.get('p_exact_method', 'exact')} p"))
    if holm := _holm_text(data, 4):
        parts.append(holm)
    parts.append(_tails(data))
    parts.append(f"r = {abs(z) / math.sqrt(n_ranked):.4f}")
    if (rbc := _finite(data, "rbc")) is not None:
        parts.append(f"RBC = {rbc:.3f}")
    if (share := _finite(data, "share_positive")) is not None:
        parts.append(f"share x > y = {share:.3f}")
    if (cles := _finite(data, "cles_unpaired")) is not None:
        parts.append(f"CLES (unpaired) = {cles:.3f}")
    return ", ".join(parts)


def _as_mapping(row: pd.Series | pd.DataFrame | Mapping[str, Any]) -> Mapping[str, Any]:
    """The row as a mapping, checked for the columns every style needs."""
    if isinstance(row, pd.DataFrame):
        if len(row) != 1:
            raise ParameterError(
                describe(
                    "format_result formats one result",
                    field="row",
                    expected="a Series, a mapping or a one-row DataFrame",
                    found=f"a DataFrame with {len(row)} rows",
                    fix="apply it per row: table.apply(format_result, axis=1)",
                )
            )
        row = row.iloc[0]
    data: Mapping[str, Any] = {str(k): v for k, v in row.items()} if isinstance(row, pd.Series) else row
    missing = [k for k in _NEEDED if k not in data]
    if missing:
        raise ParameterError(
            describe(
                "result lacks columns",
                field="row",
                expected=", ".join(_NEEDED),
                found=f"missing {missing}",
            )
        )
    return data
