"""The sample session's MISC ratings: each participant's own MISC parameters and rating noise, and the
ratings of every drive (``raw/<drive>/ratings.csv``), with the truth they come from.

**Why these participants are fast and susceptible.** The sample's drives are 20–70 s long (the 5 MB
budget of the folder). With the paper's average participant (``inoue2025_misc``: b = 1.9 m/s², β₂ =
277 s) such a drive predicts MISC ≤ 0.03 — a 0–10 integer rating is 0 everywhere and nothing can be
fitted. MISC develops in the rest after a drive (the slow path u_s keeps rising for about β₂, and the
fast path u_f, driven by K·H·u_s, for about β₁), so the ratings cover the drive and 8 minutes of rest
after it, and the participants are drawn so that the model's response to a 1-minute exposure is large
and slow enough for minute ratings to identify it:

- b 0.4–0.9 m/s² (log-uniform): the Hill function H = (c/b)²/(1 + (c/b)²) in its sensitive range for the
  sample's conflicts (|Δv| ≈ 0.7–1.2 m/s² RMS, differing between drives, roles and conditions), so b is
  seen in how MISC scales across drives, not saturated at H ≈ 1;
- β₂ 12–30 s: u_s builds up within the drive, so the fast path has something to multiply;
- K 30–70 and β₁ 40–80 s: MISC peaks at 2–9 about a minute after the drive and decays over 3–6 minutes,
  so a drive gives 3–6 non-zero minute ratings whose shape (rise and decay) separates β₁ from β₂;
- the first rating falls at a random time 5–65 s after the drive's start, then one every 60 s, so the
  drives sample the time course at different phases;
- rating noise: SD 0.3–0.5 MISC points per participant, then rounding to an integer and clipping to
  0–10 (as a person reports).

These are fictional people (β₁ > β₂ here, the reverse of the paper's average: its "fast" path is the
slower one); the point is a sample on which the fit is identifiable and checkable against the truth.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from msdata.simulate.sample_truth import TruthSignals, truth_inputs

__all__ = [
    "MISC_SET",
    "RATING_AFTER_S",
    "RATING_EVERY_S",
    "draw_misc_participant",
    "ratings_of_drive",
    "truth_misc",
]

MISC_SET = "inoue2025_misc"
"""The MISC set the participants' own parameters replace b, K, β₁, β₂ of (the rest as published)."""
RATING_EVERY_S = 60.0
"""Ratings every minute (both occupants asked together)."""
RATING_FIRST_S = (5.0, 65.0)
"""The first rating of a drive: uniformly this many seconds after the drive's start (its first still)."""
RATING_AFTER_S = 480.0
"""Ratings go on for this long after the drive's end (the car parked, the occupants seated)."""
CLOCK_FORMATS = ("rosbag",)
"""Drives whose ratings are logged as clock times (their vehicle clock is the laptop's UTC)."""

_RANGES = {"b_m_s2": (0.4, 0.9), "K": (30.0, 70.0), "beta1_s": (40.0, 80.0), "beta2_s": (12.0, 30.0)}
_NOISE_SD = (0.3, 0.5)

CONVENTION = (
    "participants.<id>.misc: the participant's own MISC parameters (b_m_s2, K, beta1_s, beta2_s; the other "
    "fields as the set inoue2025_misc) and rating_noise_sd; drives.<id>.misc_ratings: the ratings file, its "
    "time column, times_s (vehicle timeline, as the file gives them or its clock_time converted with the "
    "vehicle clock) and per role true_misc = msdata.svc.simulate_exposure with those parameters on the "
    "truth signals (the drive model's boundaries: from the first still period, 1500 s of rest) read with "
    "Exposure.at; rating = clip(round(true_misc + N(0, rating_noise_sd)), 0, 10)"
)


def _sig3(x: float) -> float:
    """x rounded to 3 significant digits (readable truth values)."""
    return float(f"{x:.3g}")


def draw_misc_participant(rng: np.random.Generator) -> dict[str, Any]:
    """One participant's MISC parameters (b log-uniform, the others uniform in the ranges above, 3
    significant digits) and rating noise SD (2 decimals)."""
    lo, hi = _RANGES["b_m_s2"]
    params = {"b_m_s2": _sig3(math.exp(rng.uniform(math.log(lo), math.log(hi))))}
    for name in ("K", "beta1_s", "beta2_s"):
        params[name] = _sig3(float(rng.uniform(*_RANGES[name])))
    return {"set": MISC_SET, "params": params, "rating_noise_sd": round(float(rng.uniform(*_NOISE_SD)), 2)}


def truth_misc(
    sig: TruthSignals, params: Mapping[str, float], times_v: np.ndarray, *, rest_s: float = 1500.0
) -> np.ndarray:
    """The true MISC at vehicle-timeline times: the model with the participant's parameters on the truth
    signals from the start of the first still period, then ``rest_s`` of rest (the drive model's
    boundaries; fixed RK4 rest steps of 0.05 s, with which the committed sample was made), read at the
    nearest model sample."""
    from msdata.svc import get_params, simulate_exposure

    inp = truth_inputs(sig)
    t = sig.t_s
    i0 = int(np.searchsorted(t, sig.stills[0][0], side="left")) if sig.stills else 0
    g = inp["g"][i0:]
    e = simulate_exposure(
        t[i0:] - t[i0], inp["omega"][i0:], inp["f"][i0:], g0=g[0], rest_f=g[-1],
        params=get_params(MISC_SET, **params), rest_s=rest_s, rest_scheme="fixed",
    )  # fmt: skip
    true_t = (np.asarray(times_v, dtype=np.float64) - sig.vehicle_offset_s) / sig.vehicle_scale
    return e.at(true_t - t[i0])


def _clock_text(ns: int) -> str:
    t = _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC) + _dt.timedelta(microseconds=ns // 1000)
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def ratings_of_drive(
    sigs: Mapping[str, TruthSignals],
    people: Mapping[str, str],
    misc: Mapping[str, Mapping[str, Any]],
    span_v: tuple[float, float],
    rng: np.random.Generator,
    *,
    fmt: str,
    epoch_ns: int,
    rest_s: float = 1500.0,
) -> tuple[str, dict[str, Any]]:
    """The ratings file of one drive and its truth.

    Parameters
    ----------
    sigs, people
        Role → truth signals, role → participant id.
    misc
        Participant → :func:`draw_misc_participant`'s draw.
    span_v
        The drive's start (first still period) and end on the vehicle timeline, s.
    rng
        The ratings' random numbers (their own stream: the recordings do not change).
    fmt, epoch_ns
        The drive's recording format (clock times for :data:`CLOCK_FORMATS`) and its vehicle epoch (ns).

    Returns
    -------
    (str, dict)
        The CSV text and the drive's ``misc_ratings`` truth.
    """
    from msdata.ratings import parse_clock_time

    start, end = span_v
    first = start + float(rng.uniform(*RATING_FIRST_S))
    sched = first + RATING_EVERY_S * np.arange(int((end + RATING_AFTER_S - first) // RATING_EVERY_S) + 1)
    clock = fmt in CLOCK_FORMATS
    if clock:
        texts = [_clock_text(epoch_ns + round(float(tv) * 1e9)) for tv in sched]
        times = np.array([(parse_clock_time(x) - epoch_ns) * 1e-9 for x in texts])
    else:
        texts = [f"{float(tv):.1f}" for tv in sched]
        times = np.array([float(x) for x in texts])
    col = "clock_time" if clock else "time_s"
    lines = [f"participant,{col},misc,note"]
    true: dict[str, list[float]] = {}
    for role in ("driver", "passenger"):
        pid = people[role]
        m = truth_misc(sigs[role], misc[pid]["params"], times, rest_s=rest_s)
        noisy = m + rng.normal(0.0, misc[pid]["rating_noise_sd"], m.size)
        rated = np.clip(np.rint(noisy), 0, 10).astype(int)
        lines += [f"{pid},{x},{int(r)}," for x, r in zip(texts, rated, strict=True)]
        true[role] = m.tolist()
    truth = {"time": col, "times_s": times.tolist(), "true_misc": true}
    return "\n".join(lines) + "\n", truth
