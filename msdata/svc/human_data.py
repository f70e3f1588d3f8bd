"""Published human motion-sickness incidences on vertical-motion simulators, as data.

Seated subjects, head upright, eyes open in a closed cab, sinusoidal vertical oscillation; incidence is
the percentage of subjects who **vomited** (not the mild nausea or MISC ratings car studies collect).
Three tables (:data:`DATASETS`):

``mccauley1976_2h``
    25 conditions, incidence after 2 h (or at the end of exposure), RMS acceleration in g.
``mccauley1976_time_course``
    Incidence over time for three of those conditions (minutes from the start).
``ohanlon1974_2h``
    The earlier 2-h table, 14 conditions, **mean absolute** acceleration in g; for a sine the RMS is
    :data:`MEAN_ABS_TO_RMS` = π/(2√2) ≈ 1.1107 times the mean absolute value.

Sources: McCauley M. E., Royal J. W., Wylie C. D., O'Hanlon J. F., Mackie R. R. (1976), *Motion sickness
incidence: exploratory studies of habituation, pitch and roll, and the refinement of a mathematical
model*, Human Factors Research Inc., Technical Report 1733-2 (the 2-h table and the Appendix B time
courses); O'Hanlon J. F., McCauley M. E. (1974), *Motion sickness incidence as a function of the
frequency and acceleration of vertical sinusoidal motion*, Aerospace Medicine 45(4), 366–369.

Provenance of the numbers: the 2-h grid is the table the SVC model's first author uses to check his
public model code (it reproduces 71 % at 0.2 Hz / 0.234 g, the model's reference case); the time courses
and the 1974 table are as quoted by an open-source motion-sickness benchmark. The secondary copies
disagree in two cells (0.333 Hz at 0.222 g RMS: 46 % in the 1976 grid vs 52 % in the 1974 table at
0.20 g mean absolute; 0.5 Hz at 0.444 g: 33 % vs 30 %), so treat ±6 percentage points
(:data:`UNCERTAINTY_PCT`) as the data's own uncertainty whenever a model is compared with them.

>>> obs = load_observations("ohanlon1974_2h")
>>> row = obs.iloc[8]
>>> float(row.freq_hz), float(row.a_mean_abs_g), round(float(row.a_rms_g), 4), float(row.observed_pct)
(0.333, 0.2, 0.2221, 52.0)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

from msdata.errors import ParameterError, describe

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DATASETS",
    "MEAN_ABS_TO_RMS",
    "UNCERTAINTY_PCT",
    "Dataset",
    "check_datasets",
    "load_observations",
]

UNCERTAINTY_PCT = 6.0
"""The data's own uncertainty, ± percentage points (the secondary copies differ by up to 6 points)."""

MEAN_ABS_TO_RMS = math.pi / (2.0 * math.sqrt(2.0))
"""RMS / mean absolute value of a sine, π/(2√2) ≈ 1.1107."""

_MCCAULEY1976 = (
    "McCauley, Royal, Wylie, O'Hanlon & Mackie (1976), Motion sickness incidence: exploratory studies of "
    "habituation, pitch and roll, and the refinement of a mathematical model, Human Factors Research "
    "Inc., Technical Report 1733-2"
)
_OHANLON1974 = (
    "O'Hanlon & McCauley (1974), Motion sickness incidence as a function of the frequency and "
    "acceleration of vertical sinusoidal motion, Aerospace Medicine 45(4):366-369"
)

# (a_rms_g, freq_hz, incidence_pct) after 2 h (or at the end of exposure)
_GRID_1976: tuple[tuple[float, float, float], ...] = (
    (0.0278, 0.083, 0), (0.0278, 0.167, 0),
    (0.055, 0.083, 5), (0.055, 0.167, 10), (0.055, 0.333, 5),
    (0.111, 0.167, 30), (0.111, 0.25, 31), (0.111, 0.333, 15), (0.111, 0.5, 0),
    (0.17, 0.18, 60),
    (0.222, 0.167, 60), (0.222, 0.25, 63), (0.222, 0.333, 46), (0.222, 0.5, 14),
    (0.234, 0.2, 71),
    (0.333, 0.25, 69), (0.333, 0.333, 50), (0.333, 0.417, 50), (0.333, 0.5, 25),
    (0.444, 0.417, 40), (0.444, 0.5, 33), (0.444, 0.6, 8),
    (0.555, 0.5, 42), (0.555, 0.6, 18), (0.555, 0.7, 4),
)  # fmt: skip

# (freq_hz, a_rms_g, t_min, incidence_pct)
_TIME_COURSE_1976: tuple[tuple[float, float, float, float], ...] = (
    (0.2, 0.234, 5, 11), (0.2, 0.234, 15, 37), (0.2, 0.234, 25, 43), (0.2, 0.234, 35, 57),
    (0.2, 0.234, 45, 60), (0.2, 0.234, 55, 69), (0.2, 0.234, 85, 71),
    (0.25, 0.333, 5, 2), (0.25, 0.333, 15, 40), (0.25, 0.333, 25, 51), (0.25, 0.333, 35, 56),
    (0.25, 0.333, 65, 58), (0.25, 0.333, 75, 67), (0.25, 0.333, 115, 69),
    (0.18, 0.17, 5, 8), (0.18, 0.17, 15, 23), (0.18, 0.17, 25, 40), (0.18, 0.17, 35, 47),
    (0.18, 0.17, 45, 55), (0.18, 0.17, 85, 60),
)  # fmt: skip

# (freq_hz, a_mean_abs_g, incidence_pct) after 2 h
_TABLE_1974: tuple[tuple[float, float, float], ...] = (
    (0.083, 0.025, 0), (0.083, 0.05, 5),
    (0.167, 0.025, 0), (0.167, 0.05, 10), (0.167, 0.1, 30), (0.167, 0.2, 60),
    (0.333, 0.05, 5), (0.333, 0.1, 15), (0.333, 0.2, 52), (0.333, 0.3, 52),
    (0.5, 0.1, 0), (0.5, 0.2, 15), (0.5, 0.3, 25), (0.5, 0.4, 30),
)  # fmt: skip


@dataclass(frozen=True)
class Dataset:
    """One published table.

    Attributes
    ----------
    name
        Key (``"mccauley1976_2h"``, ``"mccauley1976_time_course"``, ``"ohanlon1974_2h"``).
    title
        One-line description.
    source
        The publication.
    kind
        ``"end"`` (one incidence per condition after 2 h) or ``"time_course"``.
    """

    name: str
    title: str
    source: str
    kind: str


DATASETS: Mapping[str, Dataset] = MappingProxyType(
    {
        "mccauley1976_2h": Dataset(
            "mccauley1976_2h", "McCauley et al. 1976, 2-h incidence, 25 conditions", _MCCAULEY1976, "end"
        ),
        "mccauley1976_time_course": Dataset(
            "mccauley1976_time_course",
            "McCauley et al. 1976, incidence over time, 3 conditions (Appendix B)",
            _MCCAULEY1976,
            "time_course",
        ),
        "ohanlon1974_2h": Dataset(
            "ohanlon1974_2h",
            "O'Hanlon & McCauley 1974, 2-h incidence, 14 conditions (mean absolute acceleration)",
            _OHANLON1974,
            "end",
        ),
    }
)
"""The published tables by name (read-only)."""


def check_datasets(datasets: str | Iterable[str] | None) -> list[str]:
    """Dataset names (``None`` → all of :data:`DATASETS`), validated, duplicates dropped.

    Raises
    ------
    ParameterError
        An unknown name (the message lists the known ones) or an empty list.
    """
    if datasets is None:
        return list(DATASETS)
    names = [datasets] if isinstance(datasets, str) else list(datasets)
    unknown = [d for d in names if d not in DATASETS]
    if unknown or not names:
        raise ParameterError(
            describe(
                "unknown human dataset",
                field="datasets",
                expected="one or more of " + ", ".join(repr(k) for k in DATASETS),
                found=", ".join(repr(u) for u in unknown) if unknown else "an empty list",
            )
        )
    return list(dict.fromkeys(names))


def load_observations(datasets: str | Iterable[str] | None = None) -> pd.DataFrame:
    """The published incidences as one tidy table, one row per observation.

    Parameters
    ----------
    datasets
        A name, several names, or ``None`` (all of :data:`DATASETS`).

    Returns
    -------
    pandas.DataFrame
        Columns ``dataset``, ``condition`` (label ``"0.2 Hz 0.234 g"`` with the RMS, for the 1974 table
        ``"0.333 Hz 0.2 g mean abs"``), ``freq_hz``, ``a_rms_g``
        (RMS, g), ``a_mean_abs_g`` (mean absolute, g; for the 1976 tables a_rms / 1.1107),
        ``t_min`` (observation time, minutes; 120 for the 2-h tables), ``observed_pct``.
    """
    import pandas as pd

    rows: list[dict[str, object]] = []
    for name in check_datasets(datasets):
        if name == "mccauley1976_2h":
            src = [(f, a, a / MEAN_ABS_TO_RMS, 120.0, y) for a, f, y in _GRID_1976]
        elif name == "mccauley1976_time_course":
            src = [(f, a, a / MEAN_ABS_TO_RMS, tm, y) for f, a, tm, y in _TIME_COURSE_1976]
        else:
            src = [(f, am * MEAN_ABS_TO_RMS, am, 120.0, y) for f, am, y in _TABLE_1974]
        for f, a, am, tm, y in src:
            rows.append(
                {
                    "dataset": name,
                    "condition": f"{f:g} Hz {am:g} g mean abs"
                    if name == "ohanlon1974_2h"
                    else f"{f:g} Hz {a:g} g",
                    "freq_hz": float(f),
                    "a_rms_g": float(a),
                    "a_mean_abs_g": float(am),
                    "t_min": float(tm),
                    "observed_pct": float(y),
                }
            )
    return pd.DataFrame(rows)
