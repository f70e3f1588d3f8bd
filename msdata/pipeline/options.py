"""The analysis options of one drive, resolved once from the manifest and the caller's overrides."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from msdata.errors import ParameterError, describe

if TYPE_CHECKING:
    from msdata.session import Session

__all__ = ["DriveOptions", "check_params", "options_or_defaults", "resolve_options"]


@dataclass(frozen=True)
class DriveOptions:
    """Everything that shapes a drive's numbers (``docs/session.md`` §1.3).

    Attributes
    ----------
    params
        SVC parameter sets of the MSI columns.
    rate_hz
        Common grid rate, Hz.
    max_gap_s
        Longest gap interpolated, s.
    gia_source
        ``"vehicle"`` (the vehicle specific force rotated into head axes, the paper's choice) or
        ``"head_acc"``.
    xcorr_max_lag_s
        Search range of the head-roll vs a_y lag: ``"quarter_period"`` (± a quarter of each run's dominant
        period, capped at 1 s, 1 s when the dominant frequency is undefined:
        :func:`msdata.metrics.quarter_period_lag_s`) or a fixed range, s.
    heading_window_s
        Window of the head-vs-vehicle heading offset, s.
    msi_rest_s
        Rest after a run or a drive for the MSI peak, s.
    rest_scheme
        How that rest is integrated (:func:`msdata.svc.simulate_exposure`): ``"adaptive"`` (default) or
        ``"fixed"`` (RK4 steps of 0.05 s, with which the bundled sample's truth was made).
    svc
        Run the SVC model (False leaves the MSI columns NaN).
    min_coverage
        Smallest valid fraction of the head data for head metrics and the MSI.
    window_shift_s, window_change_limit
        The run-MSI window check: each window edge moved by ±``window_shift_s``; a peak changing by
        more than ``window_change_limit`` (relative) gives ``msi_window_sensitive``.
    msi_quantity
        The MSI the statistics use (``[analysis] msi_quantity``): sets the severity of that finding.
    misc_params
        MISC parameter sets (``[analysis] misc_params``): the drive MISC, its time course and the
        predicted MISC at each rating. Default: ``("inoue2025_misc",)`` when the session has ratings or
        fits personal models, none otherwise.
    drive_start
        Where the drive MSI starts (``[analysis] drive_start``): ``"recording"`` (the first sample with
        head data) or ``"first_still"`` (the first still period).
    slalom_taper_s
        The raised-cosine taper inside each run edge of the slalom MSI's input, s; ``inf`` (the default,
        ``"hann"`` in the manifest): half of each run, a Hann window over the run.
    """

    params: tuple[str, ...] = ("wada2018", "wada2018_driver")
    rate_hz: float = 100.0
    max_gap_s: float = 0.1
    gia_source: Literal["vehicle", "head_acc"] = "vehicle"
    xcorr_max_lag_s: float | Literal["quarter_period"] = "quarter_period"
    heading_window_s: float = 30.0
    msi_rest_s: float = 1500.0
    rest_scheme: Literal["adaptive", "fixed"] = "adaptive"
    svc: bool = True
    min_coverage: float = 0.9
    window_shift_s: float = 0.5
    window_change_limit: float = 0.2
    msi_quantity: str = "slalom_peak"
    misc_params: tuple[str, ...] = ()
    drive_start: str = "recording"
    slalom_taper_s: float = math.inf


DEFAULT_MISC_PARAMS = ("inoue2025_misc",)
"""The MISC sets used when the manifest names none and the session has ratings or fits personal models."""

_FROM_MANIFEST = (
    "msi_quantity",
    "params",
    "rate_hz",
    "max_gap_s",
    "gia_source",
    "xcorr_max_lag_s",
    "heading_window_s",
    "msi_rest_s",
    "drive_start",
    "slalom_taper_s",
)


def check_params(names: Any) -> list[str]:
    """Problems with a list of SVC parameter-set names for the drive pipeline, which computes the MSI:
    unknown names (with a "did you mean") and sets of another model output (MISC); empty when every name
    is a known MSI set."""
    import difflib

    from msdata.svc import PARAMETER_SETS  # lazy: msdata.svc (start-up)

    if isinstance(names, str) or not names:
        return [f"expected a non-empty list of parameter-set names, found {names!r}"]
    msi_sets = [k for k, v in PARAMETER_SETS.items() if getattr(v, "quantity", "msi") == "msi"]
    known = ", ".join(map(repr, msi_sets))
    problems = []
    for name in names:
        if name in msi_sets:
            continue
        if name in PARAMETER_SETS:
            what = PARAMETER_SETS[name].quantity
            problems.append(
                f"parameter set {name!r} predicts {what!r}, not the MSI the analysis computes; "
                f"MSI sets: {known}"
            )
            continue
        close = difflib.get_close_matches(str(name), msi_sets, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"unknown SVC parameter set {name!r}{hint}; known sets: {known}")
    return problems


def resolve_options(session: Session, **overrides: Any) -> DriveOptions:
    """The manifest's ``[analysis]`` values with the non-``None`` ``overrides`` on top.

    Raises
    ------
    ParameterError
        An unknown option or an invalid GIA source.
    """
    import difflib

    known = set(DriveOptions.__dataclass_fields__)
    unknown = sorted(set(overrides) - known)
    if unknown:
        close = [difflib.get_close_matches(k, sorted(known), n=1, cutoff=0.6) for k in unknown]
        hints = [
            f"{k!r} (did you mean {c[0]!r}?)" if c else repr(k) for k, c in zip(unknown, close, strict=True)
        ]
        raise ParameterError(
            describe(
                "unknown analysis option",
                field=", ".join(unknown),
                expected="one of " + ", ".join(sorted(known)),
                found=", ".join(hints),
            )
        )
    values: dict[str, Any] = {k: getattr(session.analysis, k) for k in _FROM_MANIFEST}
    misc = session.analysis.misc_params
    if misc is None:
        misc = DEFAULT_MISC_PARAMS if session.has_ratings or session.analysis.fit_misc else ()
    values["misc_params"] = misc
    values.update({k: v for k, v in overrides.items() if v is not None})
    values["params"] = tuple(values["params"])
    problems = check_params(values["params"])
    if problems:
        raise ParameterError(describe("unknown SVC parameter set", field="params", found="; ".join(problems)))
    values["misc_params"] = _misc_sets(tuple(values["misc_params"]))
    _check_ranges(values)
    values["xcorr_max_lag_s"] = _lag_range(values["xcorr_max_lag_s"])
    if values["gia_source"] not in ("vehicle", "head_acc"):
        raise ParameterError(
            describe(
                "unknown GIA source",
                field="gia_source",
                expected="'vehicle' or 'head_acc'",
                found=repr(values["gia_source"]),
            )
        )
    return DriveOptions(**values)


def options_or_defaults(session: Session, options: DriveOptions | None) -> DriveOptions:
    """The options a drive is analysed with: ``options``, or the manifest's (:func:`resolve_options`)
    when ``None``.

    Raises
    ------
    ParameterError
        ``options`` is neither (a dict of overrides, say: pass ``resolve_options(session, **overrides)``).
    """
    if options is None:
        return resolve_options(session)
    if not isinstance(options, DriveOptions):
        raise ParameterError(
            describe(
                "analysis options of the wrong type",
                field="options",
                expected="a DriveOptions, such as msdata.pipeline.resolve_options(session, svc=False)",
                found=f"a {type(options).__name__}: {options!r}",
            )
        )
    return options


def _lag_range(value: Any) -> float | Literal["quarter_period"]:
    """``xcorr_max_lag_s`` checked: ``"quarter_period"`` or a positive finite number (s, as a float)."""
    import math

    if value == "quarter_period":
        return "quarter_period"
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0:
        return float(value)
    raise ParameterError(
        describe(
            "invalid lag range",
            field="xcorr_max_lag_s",
            expected="'quarter_period' or a positive number of seconds",
            found=repr(value),
        )
    )


MAX_RATE_HZ = 1000.0
"""The highest common rate (the fastest head sensors log at 180–200 Hz; 1 MHz would allocate the drive's
grid at a million samples a second)."""

_RANGES: dict[str, tuple[float, float, str]] = {
    "rate_hz": (0.0, MAX_RATE_HZ, "Hz"),
    "max_gap_s": (0.0, 3600.0, "s"),
    "msi_rest_s": (0.0, 86400.0, "s"),
    "heading_window_s": (0.0, 3600.0, "s"),
    "slalom_taper_s": (0.0, math.inf, "s"),
}
"""Numeric options: (exclusive lower bound for rates, 0 allowed for durations; upper bound; unit)."""


def _check_ranges(values: dict[str, Any]) -> None:
    """Every numeric option finite (``slalom_taper_s`` may be ``inf``: a Hann window) and in its range:
    a ``ParameterError`` naming the option, the value and the range (exit 2, before anything runs)."""
    for key, (low, high, unit) in _RANGES.items():
        v = values.get(key)
        if v is None:
            continue
        ok = isinstance(v, int | float) and not isinstance(v, bool) and not math.isnan(v)
        ok = ok and (v > low if key == "rate_hz" else v >= low) and v <= high
        ok = ok and (math.isfinite(v) or key == "slalom_taper_s")
        if not ok:
            what = (
                f"> {low:g} and ≤ {high:g} {unit}"
                if key == "rate_hz"
                else f"between {low:g} and {high:g} {unit}"
            )
            raise ParameterError(
                describe(
                    "analysis option out of range",
                    field=key + (" (--rate-hz)" if key == "rate_hz" else ""),
                    expected=f"a finite number {what}",
                    found=repr(v),
                )
            )


def _misc_sets(names: tuple[str, ...]) -> tuple[str, ...]:
    """The names, each checked to be a MISC parameter set."""
    from msdata.svc import get_params  # lazy: msdata.svc (start-up)

    for name in names:
        if get_params(name).quantity != "misc":
            raise ParameterError(
                describe(
                    "not a MISC parameter set",
                    field="misc_params",
                    expected="sets predicting MISC, such as 'inoue2025_misc'",
                    found=f"{name!r}, which predicts the MSI (put it in params)",
                )
            )
    return names
