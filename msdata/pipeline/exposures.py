"""Stage 9, exposures: one participant in one condition and role, all their recordings chained in time.

The paper's unit of analysis is a person in a condition and role (Wada, Fujisawa & Doi 2018, §4.2);
how the recordings of that cell were cut into files must not change its value. An **exposure** runs the
SVC model once over the chain (``docs/session.md`` §5.3):

- each recording (drive) as the drive model saw it: its model input (ω, f, g in head axes, the motion
  rows of ``signals/<drive>/drive_<role>.parquet``), in time order (from the vehicle clocks' epochs;
  a cell of several recordings without wall clocks cannot be ordered: ``exposure_order_unknown``);
- the time between two recordings as rest, for the real gap, on the model's grid: ω = 0 and f = gravity,
  except that the head's gravity direction turns at a constant rate from the last posture of one
  recording to the first of the next (for a gap of minutes and a few degrees ≈ 1e-4 rad/s: rest; it
  keeps the model's true-gravity state equal to the next recording's gravity, which a jump would not);
- then the final rest (``msi_rest_s``, ω = 0, f = gravity at the last head orientation).

Two MSI quantities per set, both from this chain (:data:`msdata.schema.EXPOSURE_MSI_QUANTITIES`):

- the **exposure MSI** (``msi_exposure_*``): the model over everything recorded (speeding up, braking,
  the runs);
- the **slalom MSI** (``msi_slalom_*``, the paper's quantity, "using the experimental results obtained
  during slalom driving"): the model sees the head's motion inside the run windows only and rest
  elsewhere. The input is weighted by w(t): 1 inside a run window, 0 outside, a raised-cosine taper of
  ``slalom_taper_s`` (1 s) inside each edge so that no edge creates a step: ω_s = w·ω, and
  f_s = g_s + w·(f − g), where g_s is the gravity the model's own state carries along ω_s
  (:func:`msdata.svc.transport_gravity`; outside the runs the head does not turn). Its sensitivity to
  the windows (``msi_slalom_window_change_pct``: every window edge moved by ±0.5 s, outward, inward,
  earlier, later) and its ratio to the exposure MSI peak (``msi_slalom_share``, a ratio of peaks: the
  model is not additive) are reported beside it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding
from msdata.findings import Code
from msdata.schema import (
    EXPOSURE_MISC_QUANTITIES,
    EXPOSURE_SIGNAL_COLUMNS,
    GAP_S,
    GRAVITY_M_S2,
    HEAD_COVERAGE,
    HEAD_G_SLALOM_X_M_S2,
    HEAD_G_SLALOM_Y_M_S2,
    HEAD_G_SLALOM_Z_M_S2,
    HEAD_INPUT_COLUMNS,
    HEAD_VALID,
    N_DRIVES,
    RECORDING_S,
    RUN_WINDOWS_S,
    SLALOM_WEIGHT,
    SOUND,
    T_EXPOSURE_S,
    TAPER_S,
    UNSOUND_REASON,
    VEHICLE_END_S,
    VEHICLE_EPOCH_NS,
    exposure_columns,
    exposure_id,
    msi_column,
)
from msdata.stream import WALL_CLOCK_MIN_NS

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline.drive import DriveResult
    from msdata.pipeline.options import DriveOptions
    from msdata.session import Session
    from msdata.svc import Exposure

__all__ = [
    "ExposurePart",
    "ExposureResult",
    "Recording",
    "analyse_exposures",
    "assemble_exposures",
    "chain_exposure",
    "exposure_cell",
    "exposure_cells",
    "exposure_order",
    "recording_of",
    "slalom_weight",
]

FloatArray = NDArray[np.float64]
WINDOW_SHIFTS_S = ((-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (1.0, 1.0))
"""The window variants of the slalom sensitivity, in units of ``window_shift_s``: (start, end) moved
outward, inward, earlier, later."""
_REST_SIGNAL_STEP_S = 1.0


@dataclass(frozen=True)
class Recording:
    """One drive's part of an exposure: its model input on the vehicle timeline and what the chain needs.

    Attributes
    ----------
    drive
        The drive id.
    t
        Sample times, s, the drive's vehicle timeline (uniform, the analysis rate).
    omega, f, g, valid
        The model input (head axes; ω rad/s, f and gravity m/s²) and the valid-sample mask.
    windows
        The run windows found in this drive, (start_s, end_s), vehicle timeline.
    epoch_ns
        The vehicle timeline's zero, ns since the Unix epoch (earlier than 1990: a device counter).
    gravity_m_s2
        The drive's local gravity, m/s².
    vehicle_end_s
        The vehicle IMU's last sample, s (vehicle timeline; its first is 0).
    after, gap_before_s
        The manifest's order for recordings without a wall clock: the drive just before and the time from
        its vehicle IMU's last sample to this drive's first, s.
    sound, reason
        False with a reason when the drive has a critical finding.
    """

    drive: str
    t: FloatArray
    omega: FloatArray
    f: FloatArray
    g: FloatArray
    valid: NDArray[np.bool_]
    windows: tuple[tuple[float, float], ...]
    epoch_ns: int
    gravity_m_s2: float
    vehicle_end_s: float = math.nan
    after: str | None = None
    gap_before_s: float | None = None
    sound: bool = True
    reason: str = ""

    @property
    def wall_clock(self) -> bool:
        """The vehicle clock is a wall clock (its epoch is after 1990)."""
        return self.epoch_ns >= WALL_CLOCK_MIN_NS

    def start_ns(self) -> int:
        """The first sample's time, ns on the vehicle clock's epoch."""
        return self.epoch_ns + round(float(self.t[0]) * 1e9)


@dataclass
class ExposureResult:
    """The exposures of a session (:func:`analyse_exposures`).

    Attributes
    ----------
    table
        One row per participant × condition × role (:func:`msdata.schema.exposure_columns`).
    signals
        Exposure id → its signals (:data:`msdata.schema.EXPOSURE_SIGNAL_COLUMNS` and the outputs).
    findings
    """

    table: pd.DataFrame
    signals: dict[str, pd.DataFrame] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)


def exposure_cells(session: Session) -> dict[tuple[str, str, str], list[str]]:
    """(participant, condition, role) → the drives of that cell, in manifest order."""
    cells: dict[tuple[str, str, str], list[str]] = {}
    for did, d in session.drives.items():
        for role in d.roles:
            pid = d.participant(role)
            assert pid is not None
            cells.setdefault((pid, d.condition, role), []).append(did)
    return cells


def slalom_weight(
    t: FloatArray,
    windows: Sequence[tuple[float, float]],
    taper_s: float,
    shift_s: tuple[float, float] = (0, 0),
) -> FloatArray:
    """w(t): 1 inside every run window, 0 outside, a raised-cosine taper of ``taper_s`` inside each edge
    (half the window when it is shorter than two tapers); windows moved by ``shift_s`` (start, end), s.

    >>> t = np.arange(0.0, 6.01, 0.5)
    >>> np.round(slalom_weight(t, [(1.0, 5.0)], 1.0), 12).tolist()
    [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0, 0.0, 0.0]
    """
    w = np.zeros(t.size)
    for a0, b0 in windows:
        a, b = a0 + shift_s[0], b0 + shift_s[1]
        if not b > a:
            continue
        T = min(float(taper_s), 0.5 * (b - a))
        inside = (t >= a) & (t <= b)
        if T > 0:
            edge = np.minimum(t - a, b - t) / T
            up = 0.5 * (1.0 - np.cos(np.pi * np.clip(edge, 0.0, 1.0)))
        else:
            up = np.ones(t.size)
        w = np.maximum(w, np.where(inside, up, 0.0))
    return w


# ---------------------------------------------------------------------------------------- recordings
def recording_of(result: DriveResult, role: str, session: Session | None = None) -> Recording | None:
    """The part of an exposure a drive's result gives for ``role`` (``None`` without a drive model)."""
    sig = result.drive_signals.get(role)
    if sig is None or not len(sig):
        return None
    motion = sig[sig["phase"] == "motion"]
    row = result.drives[result.drives["role"] == role].iloc[0]
    runs = result.runs
    windows = tuple((float(a), float(b)) for a, b in zip(runs["start_s"], runs["end_s"], strict=True))
    arrays = {k: motion[list(cols)].to_numpy(np.float64) for k, cols in HEAD_INPUT_COLUMNS.items()}
    spec = session.drives.get(result.drive) if session is not None else None
    return Recording(
        drive=result.drive,
        t=motion["t_s"].to_numpy(np.float64),
        valid=motion[HEAD_VALID].to_numpy(bool),
        windows=windows,
        epoch_ns=int(row[VEHICLE_EPOCH_NS]),
        gravity_m_s2=float(row[GRAVITY_M_S2]),
        vehicle_end_s=float(row[VEHICLE_END_S]),
        after=spec.after if spec is not None else None,
        gap_before_s=spec.gap_before_s if spec is not None else None,
        sound=bool(row[SOUND]),
        reason=str(row[UNSOUND_REASON]),
        **arrays,
    )


def _by_manifest(recs: list[Recording]) -> tuple[list[Recording], list[float]] | None:
    """The recordings in the order of their ``after`` keys and the gaps between them (last head sample to
    next first one, s), or ``None`` when the keys do not put all of them in one chain."""
    by_id = {r.drive: r for r in recs}
    firsts = [r for r in recs if r.after not in by_id]
    if len(firsts) != 1:
        return None
    order = [firsts[0]]
    while len(order) < len(recs):
        nxt = [r for r in recs if r.after == order[-1].drive]
        if len(nxt) != 1:
            return None
        order.append(nxt[0])
    gaps = []
    for a, b in itertools.pairwise(order):
        assert b.gap_before_s is not None
        gaps.append(b.gap_before_s + (a.vehicle_end_s - float(a.t[-1])) + float(b.t[0]))
    return order, gaps


def _by_clock(recs: list[Recording]) -> tuple[list[Recording], list[float]]:
    """The recordings in the order of their wall clocks and the gaps between them, s."""
    recs = sorted(recs, key=lambda r: r.start_ns())
    gaps = []
    for a, b in itertools.pairwise(recs):
        end_ns = a.epoch_ns + round(float(a.t[-1]) * 1e9)
        gaps.append((b.start_ns() - end_ns) * 1e-9)
    return recs, gaps


def _order(
    recs: list[Recording], where: str, role: str
) -> tuple[list[Recording], list[float], list[Finding]]:
    """The recordings in time order and the gaps between them (s, last sample to next first sample):
    from the manifest's ``after`` / ``gap_before_s`` where given, else from the wall clocks; a finding
    (and no gaps) when they cannot be ordered or overlap."""
    if len(recs) == 1:
        return recs, [], []
    linked = _by_manifest(recs) if any(r.after is not None for r in recs) else None
    if linked is None and not all(r.wall_clock for r in recs):
        names = ", ".join(r.drive for r in recs if not r.wall_clock)
        msg = (
            f"{where}: the recordings {', '.join(r.drive for r in recs)} cannot be put in time order: "
            f"{names} has no wall clock (vehicle epoch before 1990) and the manifest's 'after' / "
            "'gap_before_s' keys do not chain them; the exposure MSI is left empty"
        )
        return recs, [], [Code.EXPOSURE_ORDER_UNKNOWN.finding(msg, source=where, role=role)]
    recs, gaps = linked if linked is not None else _by_clock(recs)
    dt = float(recs[0].t[1] - recs[0].t[0])
    bad = [(a.drive, b.drive, g) for a, b, g in zip(recs[:-1], recs[1:], gaps, strict=True) if g < 0.5 * dt]
    if bad:
        text = "; ".join(f"{b} starts {-g:.3f} s before {a} ends" for a, b, g in bad)
        msg = f"{where}: recordings overlap in time ({text}); the exposure MSI is left empty"
        return recs, [], [Code.EXPOSURE_RECORDINGS_OVERLAP.finding(msg, source=where, role=role)]
    return recs, gaps, []


# ---------------------------------------------------------------------------------------- the chain
@dataclass(frozen=True)
class _Chain:
    """The exposure's model input on one uniform grid (recordings, then gap samples, ...)."""

    dt: float
    omega: FloatArray
    f: FloatArray
    g: FloatArray
    valid: NDArray[np.bool_]
    part: NDArray[np.int64]  # index of the recording, −1 in a gap
    t_vehicle: FloatArray  # the recording's vehicle timeline, NaN in a gap

    @property
    def t(self) -> FloatArray:
        return np.arange(self.omega.shape[0], dtype=np.float64) * self.dt


def _gap(g_from: FloatArray, g_to: FloatArray, m: int, dt: float) -> tuple[FloatArray, FloatArray]:
    """ω and f = g of the ``m`` rest samples between two recordings: gravity turning at a constant rate
    (about g_from × g_to, head axes) from the last posture to the next one, its magnitude linear."""
    from scipy.spatial.transform import Rotation

    cross = np.cross(g_from, g_to)
    angle = math.atan2(float(np.linalg.norm(cross)), float(np.dot(g_from, g_to)))
    s = np.arange(1, m + 1, dtype=np.float64) / (m + 1)
    if angle > 1e-12:
        axis = cross / np.linalg.norm(cross)
        turned = Rotation.from_rotvec(np.outer(s * angle, axis)).apply(g_from / np.linalg.norm(g_from))
        omega = np.tile(-angle / ((m + 1) * dt) * axis, (m, 1))  # dg/dt = −ω × g turns g about +axis
    else:
        turned = np.tile(g_from / np.linalg.norm(g_from), (m, 1))
        omega = np.zeros((m, 3))
    size = (1.0 - s) * np.linalg.norm(g_from) + s * np.linalg.norm(g_to)
    return omega, turned * size[:, None]


def _chain(recs: Sequence[Recording], gaps: Sequence[float]) -> _Chain:
    """Recordings and gaps on one grid: a gap G becomes round(G/dt) − 1 rest samples (the next recording
    moves by at most dt/2; contiguous files, G = dt, add none)."""
    dt = float(recs[0].t[1] - recs[0].t[0])
    parts: dict[str, list[Any]] = {k: [] for k in ("omega", "f", "g", "valid", "part", "t")}
    for i, r in enumerate(recs):
        if i:
            m = max(0, round(gaps[i - 1] / dt) - 1)
            w, f = _gap(recs[i - 1].g[-1], r.g[0], m, dt)
            parts["omega"].append(w)
            parts["f"].append(f)
            parts["g"].append(f)
            parts["valid"].append(np.ones(m, dtype=bool))
            parts["part"].append(np.full(m, -1))
            parts["t"].append(np.full(m, np.nan))
        for k in ("omega", "f", "g", "valid", "t"):
            parts[k].append(getattr(r, k))
        parts["part"].append(np.full(r.t.size, i))
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return _Chain(dt, cat["omega"], cat["f"], cat["g"], cat["valid"], cat["part"].astype(np.int64), cat["t"])


def _weight(
    chain: _Chain, recs: Sequence[Recording], taper_s: float, shift: tuple[float, float]
) -> FloatArray:
    """The slalom weight over the chain (0 in gaps)."""
    w = np.zeros(chain.part.size)
    for i, r in enumerate(recs):
        sel = chain.part == i
        w[sel] = slalom_weight(chain.t_vehicle[sel], r.windows, taper_s, shift)
    return w


def _slalom_input(chain: _Chain, w: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ω_s = w·ω, the gravity g_s the model carries along ω_s, and f_s = g_s + w·(f − g)."""
    from msdata.svc import transport_gravity  # lazy: msdata.svc (start-up)

    omega = w[:, None] * chain.omega
    g = transport_gravity(omega, chain.g[0], chain.dt)
    return omega, g + w[:, None] * (chain.f - chain.g), g


def _expose(
    chain: _Chain, omega: FloatArray, f: FloatArray, g: FloatArray, params: str, options: DriveOptions
) -> Exposure:
    from msdata.svc import simulate_exposure  # lazy: msdata.svc (start-up)

    return simulate_exposure(
        chain.t, omega, f, g0=g[0], rest_f=g[-1], params=params, rest_s=options.msi_rest_s,
        rest_scheme=options.rest_scheme,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------- one exposure
@dataclass
class _Outputs:
    """The model outputs of one exposure: the row's per-set values and the signal columns."""

    values: dict[str, float] = field(default_factory=dict)
    motion: dict[str, FloatArray] = field(default_factory=dict)
    rest: dict[str, FloatArray] = field(default_factory=dict)
    rest_t: FloatArray | None = None


def _record(out: _Outputs, e: Exposure, names: tuple[str, str, str], signal: str) -> None:
    end, peak, when = names
    out.values.update({end: e.end, peak: e.peak, when: e.peak_time_s})
    out.motion[signal] = e.output
    every = max(1, round(_REST_SIGNAL_STEP_S / e.rest_dt_s))
    out.rest_t = e.t_rest[every - 1 :: every]
    out.rest[signal] = e.output_rest[every - 1 :: every]


def _slalom(
    chain: _Chain, recs: Sequence[Recording], p: str, base: Exposure, options: DriveOptions, out: _Outputs
) -> tuple[FloatArray, FloatArray]:
    """The slalom MSI of set ``p`` into ``out`` with its window sensitivity and share; returns the weight
    and g_s (NaN values when no run window lies in the exposure)."""
    w = _weight(chain, recs, options.slalom_taper_s, (0.0, 0.0))
    om, f, g = _slalom_input(chain, w)
    names = tuple(msi_column(q, p) for q in ("slalom_end", "slalom_peak", "slalom_peak_time"))
    if not w.any():
        out.values.update(dict.fromkeys(names, math.nan))
        out.values[msi_column("slalom_window_change", p)] = math.nan
        out.values[msi_column("slalom_share", p)] = math.nan
        out.motion[msi_column("slalom_signal", p)] = np.full(w.size, np.nan)
        return w, g
    e = _expose(chain, om, f, g, p, options)
    _record(out, e, names, msi_column("slalom_signal", p))  # type: ignore[arg-type]
    worst = 0.0
    for a, b in WINDOW_SHIFTS_S:
        shift = (a * options.window_shift_s, b * options.window_shift_s)
        ws = _weight(chain, recs, options.slalom_taper_s, shift)
        es = _expose(chain, *_slalom_input(chain, ws), p, options)
        if e.peak > 0:
            worst = max(worst, abs(es.peak / e.peak - 1.0))
    out.values[msi_column("slalom_window_change", p)] = 100.0 * worst
    out.values[msi_column("slalom_share", p)] = e.peak / base.peak if base.peak > 0 else math.nan
    return w, g


def _model(
    chain: _Chain, recs: Sequence[Recording], options: DriveOptions
) -> tuple[_Outputs, FloatArray, FloatArray]:
    """Every set's exposure and slalom MSI, and every MISC set's exposure MISC."""
    out = _Outputs()
    w = np.zeros(chain.part.size)
    g_s = chain.g
    for p in options.params:
        e = _expose(chain, chain.omega, chain.f, chain.g, p, options)
        names = tuple(msi_column(q, p) for q in ("exposure_end", "exposure_peak", "exposure_peak_time"))
        _record(out, e, names, msi_column("signal", p))  # type: ignore[arg-type]
        w, g_s = _slalom(chain, recs, p, e, options, out)
    for p in options.misc_params:
        e = _expose(chain, chain.omega, chain.f, chain.g, p, options)
        names = tuple(msi_column(q, p) for q in EXPOSURE_MISC_QUANTITIES)
        _record(out, e, names, msi_column("misc_signal", p))  # type: ignore[arg-type]
    return out, w, g_s


def _signals(
    chain: _Chain, recs: Sequence[Recording], out: _Outputs, w: FloatArray, g_s: FloatArray
) -> pd.DataFrame:
    """The exposure's signals file: the chained input rows, then one rest row per second."""
    import pandas as pd

    names = np.array([r.drive for r in recs] + [""], dtype=object)
    phase = np.where(chain.part >= 0, "recording", "gap").astype(object)
    cols: dict[str, Any] = {
        T_EXPOSURE_S: chain.t,
        "phase": phase,
        "drive": names[chain.part],
        "t_s": chain.t_vehicle,
    }
    for key, triple in HEAD_INPUT_COLUMNS.items():
        cols.update({c: getattr(chain, key)[:, j] for j, c in enumerate(triple)})
    cols[HEAD_VALID] = chain.valid
    cols[SLALOM_WEIGHT] = w
    for j, c in enumerate((HEAD_G_SLALOM_X_M_S2, HEAD_G_SLALOM_Y_M_S2, HEAD_G_SLALOM_Z_M_S2)):
        cols[c] = g_s[:, j]
    motion = pd.DataFrame({**cols, **out.motion})
    assert list(motion.columns[: len(EXPOSURE_SIGNAL_COLUMNS)]) == list(EXPOSURE_SIGNAL_COLUMNS)
    if out.rest_t is None:
        return motion
    rest = pd.DataFrame({T_EXPOSURE_S: out.rest_t, "phase": "rest", "drive": "", **out.rest})
    return pd.concat([motion, rest], ignore_index=True)


def _spans(recs: Sequence[Recording], gaps: Sequence[float], options: DriveOptions) -> dict[str, Any]:
    """The row's description of the chain: drives in order, spans, gaps, runs, coverage, gravity."""
    from datetime import UTC, datetime

    recorded = sum(float(r.t[-1] - r.t[0]) for r in recs)
    windows = [w for r in recs for w in r.windows]
    first = recs[0]
    start = (
        datetime.fromtimestamp(first.start_ns() / 1e9, tz=UTC).isoformat(timespec="milliseconds")
        if first.wall_clock
        else ""
    )
    n = sum(r.t.size for r in recs)
    return {
        "drives": ",".join(r.drive for r in recs),
        N_DRIVES: len(recs),
        "n_runs": len(windows),
        "start_utc": start.replace("+00:00", "Z"),
        RECORDING_S: recorded,
        GAP_S: float(sum(gaps)),
        "duration_s": recorded + float(sum(gaps)),
        RUN_WINDOWS_S: float(sum(b - a for a, b in windows)),
        TAPER_S: options.slalom_taper_s,
        "rest_s": options.msi_rest_s,
        HEAD_COVERAGE: float(sum(r.valid.sum() for r in recs)) / max(1, n),
        GRAVITY_M_S2: float(np.mean([r.gravity_m_s2 for r in recs])),
    }


# ---------------------------------------------------------------------------------------- the session
def _soundness(
    session: Session, drives: Sequence[str], results: Mapping[str, DriveResult], role: str
) -> tuple[bool, str, list[Recording], list[str]]:
    """Whether every drive of a cell is sound, the reasons, its recordings and the drives without one."""
    reasons, recs, missing = [], [], []
    for did in drives:
        res = results.get(did)
        if res is None:
            reasons.append(f"{did}: not analysed")
            missing.append(did)
            continue
        rec = recording_of(res, role, session)
        row = res.drives[res.drives["role"] == role]
        if len(row) and not bool(row[SOUND].iloc[0]):
            reasons.append(str(row[UNSOUND_REASON].iloc[0]))
        if rec is None:
            missing.append(did)
        else:
            recs.append(rec)
    return not reasons, "; ".join(reasons), recs, missing


def _not_recorded(result: DriveResult | None, role: str) -> bool:
    """Whether a sound drive has no model for ``role`` because its recordings cannot give one: the vehicle
    IMU does not record the role's head data (:attr:`~msdata.pipeline.DriveResult.not_recorded`)."""
    return result is not None and not result.critical and role in result.not_recorded


def _incomplete(where: str, missing: list[str], results: Mapping[str, DriveResult], role: str) -> Finding:
    """The ``exposure_incomplete`` finding of drives without a drive model: an error, or ``info`` when
    none of them could have one (the recordings lack the data, as their findings say)."""
    drives = ", ".join(missing)
    if all(_not_recorded(results.get(did), role) for did in missing):
        msg = (
            f"{where}: no drive model for {drives}: its recordings give no head motion for the model (see "
            "its signal_missing and head_coverage findings): exposure MSI left empty"
        )
        return Code.EXPOSURE_INCOMPLETE.finding(msg, source=where, role=role, severity="info")
    msg = f"{where}: no drive model for {drives} (see its findings): exposure MSI left empty"
    return Code.EXPOSURE_INCOMPLETE.finding(msg, source=where, role=role)


ExposurePart = tuple[dict[str, Any], "pd.DataFrame | None", list[Finding]]
"""One exposure's row, signals (``None``: not modelled) and findings (:func:`exposure_cell`)."""


def exposure_cell(
    session: Session,
    key: tuple[str, str, str],
    drives: list[str],
    results: Mapping[str, DriveResult],
    options: DriveOptions,
) -> ExposurePart:
    """The exposure of one cell (``key``: participant, condition, role; ``drives``: its drives,
    :func:`exposure_cells`) from its drives' results (a drive absent from ``results`` failed); an
    independent task."""
    pid, condition, role = key
    eid = exposure_id(pid, condition, role)
    cols = exposure_columns(options.params, options.misc_params)
    row: dict[str, Any] = dict.fromkeys(cols, math.nan)
    row.update(session=session.name, exposure=eid, participant=pid, condition=condition, role=role)
    sound, reason, recs, missing = _soundness(session, drives, results, role)
    row.update({"drives": ",".join(drives), N_DRIVES: len(drives), SOUND: sound, UNSOUND_REASON: reason})
    where = f"exposure {eid}"
    if missing:
        return row, None, [_incomplete(where, missing, results, role)]
    recs, gaps, findings = _order(recs, where, role)
    if findings:
        row.update(_spans(recs, [0.0] * (len(recs) - 1), options))
        row.update({GAP_S: math.nan, "duration_s": math.nan})
        return row, None, findings
    values, signals = chain_exposure(recs, gaps, options)
    row.update(values)
    if len(recs) > 1:
        text = ", ".join(f"{g:.1f}" for g in gaps)
        msg = f"{where}: {len(recs)} recordings chained in time ({row['drives']}), gaps {text} s at rest"
        findings.append(Code.EXPOSURE_CHAINED.finding(msg, len(recs), source=where, role=role))
    return row, signals, findings


def chain_exposure(
    recs: Sequence[Recording], gaps: Sequence[float], options: DriveOptions
) -> tuple[dict[str, Any], pd.DataFrame]:
    """The model over recordings in time order with the given gaps between them (s, from the last
    sample of one to the first of the next): the exposures row's spans and every set's exposure and
    slalom values (:data:`msdata.schema.EXPOSURE_MSI_QUANTITIES`; MISC sets: the exposure MISC), and the
    exposure's signals. Used by :func:`analyse_exposures` and by the sample generator's truth."""
    chain = _chain(recs, gaps)
    out, w, g_s = _model(chain, recs, options)
    return {**_spans(recs, gaps, options), **out.values}, _signals(chain, recs, out, w, g_s)


def analyse_exposures(
    session: Session, results: Mapping[str, DriveResult], options: DriveOptions
) -> ExposureResult:
    """Every exposure of the session (one per participant × condition × role, sorted by condition,
    participant, role) from the drives' results (drive id → :class:`~msdata.pipeline.DriveResult`;
    a drive absent from it failed).

    Returns
    -------
    ExposureResult
        The table, the signals per exposure and the findings (``exposure_chained`` info;
        ``exposure_incomplete``, ``exposure_order_unknown``, ``exposure_recordings_overlap`` errors:
        the values of that exposure are NaN).
    """
    cells = exposure_cells(session)
    parts = [exposure_cell(session, key, cells[key], results, options) for key in exposure_order(cells)]
    return assemble_exposures(parts, options)


def exposure_order(cells: Mapping[tuple[str, str, str], Any]) -> list[tuple[str, str, str]]:
    """The cells in the exposures table's order: by condition (mild, hard, then the others), participant,
    role."""
    order = {c: i for i, c in enumerate(("mild", "hard"))}
    return sorted(cells, key=lambda k: (order.get(k[1], len(order)), k[1], k[0], k[2]))


def assemble_exposures(parts: Sequence[ExposurePart], options: DriveOptions) -> ExposureResult:
    """The exposures of the session from every cell's :func:`exposure_cell`, in :func:`exposure_order`."""
    import pandas as pd

    rows, signals, findings = [], {}, []
    for row, sig, found in parts:
        rows.append(row)
        findings += found
        if sig is not None:
            signals[str(row["exposure"])] = sig
    table = pd.DataFrame(rows, columns=exposure_columns(options.params, options.misc_params))
    return ExposureResult(table, signals, findings)
