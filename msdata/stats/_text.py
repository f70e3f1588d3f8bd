"""Text of a Wilcoxon result in the paper's style (and a fuller variant)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

import pandas as pd

from msdata.errors import ParameterError, describe

__all__ = ["direction", "format_result"]

_NEEDED = ("z", "n", "zeros", "p", "alternative")


def _fixed(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, without a ``-0.00``."""
    rounded = round(float(value), decimals)
    if rounded == 0:
        rounded = 0.0
    return f"{rounded:.{decimals}f}"


def _p_text(p: float, decimals: int) -> str:
    if not math.isfinite(p):
        return "p = nan"
    floor = 10.0**-decimals
    if p < floor:
        return f"p < {floor:.{decimals}f}"
    return f"p = {p:.{decimals}f}"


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


def format_result(
    row: pd.Series | pd.DataFrame | Mapping[str, Any],
    style: Literal["paper", "full"] = "paper",
    *,
    z_decimals: int = 2,
    p_decimals: int = 3,
) -> str:
    """Text of one Wilcoxon result, e.g. ``z = 2.20 (driver > passenger), n = 6, ties = 0, p = 0.028, ...``.

    Parameters
    ----------
    row
        One row of :func:`msdata.stats.wilcoxon` or of the statistics table (a Series, a mapping or a
        one-row DataFrame) with at least ``z``, ``n``, ``zeros``, ``p``, ``alternative`` (and
        ``x_label``, ``y_label`` for the direction; ``n_ranked``, ``T_plus`` ... for ``style="full"``).
    style
        ``"paper"``: **|z|** with ``z_decimals`` decimals and the direction in words, as the paper
        (SPSS output) prints it: ``(x > y)`` when z > 0 (x tends to exceed y: T⁺ above its mean),
        ``(x < y)`` when z < 0, nothing when z = 0; ``n`` (non-zero pairs), ``ties`` (the zero
        differences, as the paper calls them), p with ``p_decimals`` decimals (``p < 0.001`` below),
        ``two-tailed`` / ``one-tailed``, and r = |z_rounded|/√n to 3 decimals: **the paper computes r
        from z already rounded to 2 decimals** (2.20/√6 = 0.898, 1.99/√6 = 0.812; its 0.899 for
        z = −2.201 is the same rule with ``z_decimals=3``). The table keeps the signed z.
        ``"full"``: signed 4-decimal z, p, T⁺, T⁻, exact p with its method, Holm p, unrounded r, RBC
        and CLES.
    z_decimals, p_decimals
        Decimals of z and of p in the text.

    Returns
    -------
    str
        One line of text.

    Examples
    --------
    >>> format_result({"z": 2.2014, "n": 6, "zeros": 0, "p": 0.0277, "alternative": "two-sided",
    ...                "n_ranked": 6, "x_label": "passenger", "y_label": "driver"})
    'z = 2.20 (passenger > driver), n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898'
    >>> format_result({"z": -2.2014, "n": 6, "zeros": 0, "p": 0.0277, "alternative": "two-sided",
    ...                "x_label": "wada2018_driver", "y_label": "wada2018"}, z_decimals=3)
    'z = 2.201 (wada2018_driver < wada2018), n = 6, ties = 0, p = 0.028, two-tailed, r = 0.899'
    """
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
    if style not in ("paper", "full"):
        raise ParameterError(
            describe("unknown text style", field="style", expected="'paper' or 'full'", found=repr(style))
        )
    z = float(data["z"])
    n = int(data["n"])
    n_ranked = int(data.get("n_ranked", n))
    tails = "two-tailed" if data["alternative"] == "two-sided" else "one-tailed"
    if style == "paper":
        z_text = _fixed(abs(z), z_decimals) if math.isfinite(z) else "nan"
        r_paper = float(z_text) / math.sqrt(n_ranked) if math.isfinite(z) else float("nan")
        return (
            f"z = {z_text}{direction(data, z_text)}, n = {n}, ties = {int(data['zeros'])}, "
            f"{_p_text(float(data['p']), p_decimals)}, {tails}, r = {r_paper:.3f}"
        )
    parts = [f"z = {_fixed(z, 4)}", f"n = {n}", f"ties = {int(data['zeros'])}"]
    if "T_plus" in data and "T_minus" in data:
        parts.append(f"T+ = {float(data['T_plus']):g}, T- = {float(data['T_minus']):g}")
    parts.append(_p_text(float(data["p"]), 4))
    if "p_exact" in data:
        method = data.get("p_exact_method", "exact")
        parts.append(f"{method} p = {float(data['p_exact']):.4f}")
    if "p_holm" in data and data["p_holm"] is not None and math.isfinite(float(data["p_holm"])):
        parts.append(f"Holm p = {float(data['p_holm']):.4f}")
    parts.append(tails)
    parts.append(f"r = {abs(z) / math.sqrt(n_ranked):.4f}")
    if "rbc" in data:
        parts.append(f"RBC = {float(data['rbc']):.3f}")
    if "cles" in data:
        parts.append(f"CLES = {float(data['cles']):.3f}")
    return ", ".join(parts)
