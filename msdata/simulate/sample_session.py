"""A realistic, seeded sample session of the paper's experiment (Wada, Fujisawa & Doi 2018, Section 4).

:func:`make_sample_session` writes a session folder in the formats users really have, with the
imperfections real recordings have, plus ``truth.json`` with the true values the analysis should
recover:

- Design: 6 participants, each once driver and once front passenger (6 pairings: P01 drives P02, P02
  drives P03, …, P06 drives P01); conditions mild (30 km/h, 20 m pylon gap) and hard (40 km/h, 15 m);
  3 runs per condition through 5 pylons. One drive = one continuous recording of a pairing in one
  condition (its runs separated by stops); one run is recorded as a ROS1 bag and one as an MCAP file
  (JSON channels) instead.
- Each run: standstill (for mounting estimation), acceleration, the slalom (the vehicle model of
  :mod:`msdata.simulate.vehicle` with its preview driver, run-to-run variation of speed and path
  amplitude), braking, standstill. The return to the start between runs is not simulated: the car waits.
- Vehicle IMU (Xsens MTi-G near the shift lever, 40 Hz): MT Manager ASCII export with PacketCounter,
  SampleTimeFine, Acc, Gyr and Euler orientation (ENU); a few lost packets; noise, bias, road vibration,
  orientation-filter errors; mounted rotated by −90° about the vertical plus a small unknown tilt.
- Head orientation (InterSense InertiaCube3 on a cap, 60 Hz): a lab logger CSV ``TimeStamp, Yaw, Pitch,
  Roll`` (s with ms resolution; degrees, NED, x fwd / y right / z down) on its own clock, boresighted at
  the logger's start with slow yaw drift, a cap mounting tilt, jitter, dropped rows.
- Head accelerometer (wireless, on the cap, 10 Hz): a CSV ``time_ms, ax_g, ay_g, az_g`` on its own clock,
  with a sidecar column map; noisy, biased, arbitrarily mounted, with a burst of lost samples.
- Rates and printed decimals are chosen to keep the whole folder under 5 MB (the ROS recordings carry
  the vehicle IMU at 40 Hz and the head sensors at 30 Hz).
- Clocks: every device has its own offset and drift; in the ROS recordings all topics carry the laptop's
  receive time with device-specific latencies.
- Heads: drivers tilt toward the curve centre with individual gain and lag, passengers move passively
  with lag and variance (:class:`~msdata.simulate.head.HeadBehaviour`).

Everything derives from one seed through ``numpy.random.default_rng``; the output is byte-for-byte
reproducible with the same library versions (the MCAP library string is pinned by the writer's JSON
encoding; chunk compression uses zstd / bz2 whose output is fixed for a given library version).

The generator in parts, each importing only those before it: :mod:`~msdata.simulate.sample_motion`
(the design, the true motion of the car and the heads), :mod:`~msdata.simulate.sample_truth` (the
truth signals and metrics), :mod:`~msdata.simulate.sample_misc` (the MISC ratings),
:mod:`~msdata.simulate.sample_files` (each device's sampling and file format),
:mod:`~msdata.simulate.sample_manifest` (``session.toml``, ``README.md``, truth.json's meanings and
encoding); this module runs the drives in time order and assembles ``truth.json``.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_write_text
from msdata.simulate.head import HeadBehaviour, draw_head_behaviour
from msdata.simulate.sample_files import (
    DeviceClock,
    DriveInfo,
    DrivePlan,
    RecordedDrive,
    Rig,
    quat_wxyz,
    write_drive,
)
from msdata.simulate.sample_manifest import (
    TRUTH_CONVENTIONS,
    dump_json,
    generation_environment,
    jsonable,
    manifest_drive,
    readme_text,
    session_manifest,
)
from msdata.simulate.sample_misc import draw_misc_participant, ratings_of_drive
from msdata.simulate.sample_motion import (
    G_LOCAL_M_S2,
    PASSENGER_BRACING_HARD,
    SAMPLE_SEED,
    TRUTH_RATE_HZ,
    SampleDesign,
    TrueDrive,
    TrueHead,
    simulate_drive,
    simulate_head,
)
from msdata.simulate.sample_truth import (
    TRUTH_PARAMS,
    TRUTH_REST_S,
    TruthSignals,
    truth_drive_metrics,
    truth_inputs,
    truth_metrics,
    truth_run_metrics,
    truth_signals,
)

if TYPE_CHECKING:
    from msdata.pipeline.exposures import Recording


__all__ = [
    "SAMPLE_SEED",
    "TRUTH_CONVENTIONS",
    "SampleDesign",
    "TruthSignals",
    "generation_environment",
    "make_sample_session",
    "truth_drive_metrics",
    "truth_inputs",
    "truth_run_metrics",
]


# ================================================================================ the generator


def make_sample_session(
    out_dir: str | os.PathLike[str],
    seed: int = SAMPLE_SEED,
    *,
    design: SampleDesign | None = None,
    signals: dict[str, dict[str, TruthSignals]] | None = None,
) -> dict[str, Any]:
    """Write the sample session (``session.toml``, ``truth.json`` and the recordings) into ``out_dir``.

    Parameters
    ----------
    out_dir
        Output folder (created; existing files of the same names are replaced atomically).
    seed
        Seed of every random choice (default :data:`SAMPLE_SEED`, the committed ``sample_data/``).
    design
        What to generate (default :class:`SampleDesign`: the paper's design).
    signals
        When given, filled with the truth signals the true metrics come from: drive id → role →
        :class:`TruthSignals` (for tests and figures; tens of MB for the default design).

    Returns
    -------
    dict
        The truth written to ``truth.json`` (true clock mappings, mountings, biases, lost packets, run
        windows, head behaviours, per-run and per-drive true metrics), with ``files`` listing every
        written path relative to ``out_dir``; every float exactly as in the file (NaN as ``None``).
    """
    d = design or SampleDesign()
    if d.n_participants < 2:
        raise ParameterError(
            describe(
                "too few participants", field="n_participants", expected="≥ 2", found=repr(d.n_participants)
            )
        )
    s = _start_session(Path(out_dir), d, seed, signals)
    for pi, (driver, passenger) in enumerate(s.pairings(), start=1):
        for plan in _pairing_drives(s, pi, driver, passenger):
            _make_drive(s, plan)
    return _finish_session(s)


@dataclass
class _Session:
    """The session being generated: the folder, design and seed, the random streams (the MISC ratings
    have their own, so that the recordings do not depend on them), the participants, the vehicle IMU,
    the ROS laptop's clock, and what has been written so far (files, truth.json's drives, the
    manifest's ``[[drives]]``, the truth signals if asked for)."""

    out: Path
    d: SampleDesign
    seed: int
    rng: np.random.Generator
    rng_misc: np.random.Generator
    pids: list[str]
    behaviours: dict[str, dict[str, HeadBehaviour]]
    ages: dict[str, int]
    misc: dict[str, dict[str, Any]]
    rig: Rig
    laptop_drift_ppm: float
    signals: dict[str, dict[str, TruthSignals]] | None
    t_laptop: float = 0.0  # laptop seconds since EPOCH_UTC_NS at the start of the next drive
    files: list[str] = field(default_factory=list)
    truth_drives: dict[str, Any] = field(default_factory=dict)
    manifest_drives: list[str] = field(default_factory=list)
    recorded: dict[str, RecordedDrive] = field(default_factory=dict)  # drive id → the drive, in time order

    def pairings(self) -> list[tuple[str, str]]:
        """(driver, passenger) per pairing: P_i drives P_(i+1), the last drives the first."""
        return [(p, self.pids[(i + 1) % len(self.pids)]) for i, p in enumerate(self.pids)]


def _start_session(
    out: Path, d: SampleDesign, seed: int, signals: dict[str, dict[str, TruthSignals]] | None
) -> _Session:
    """The folder, the random streams, the participants (head behaviours, ages, MISC parameters) and the
    session's fixed mountings: the Xsens on the console, rotated −90° about z, with an unknown tilt."""
    from scipy.spatial.transform import Rotation

    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    pids = [f"P{i + 1:02d}" for i in range(d.n_participants)]
    behaviours = {p: {role: draw_head_behaviour(role, rng) for role in ("driver", "passenger")} for p in pids}
    ages = {p: int(rng.integers(22, 25)) for p in pids}
    rng_misc = np.random.default_rng([seed, 16])
    misc = {p: draw_misc_participant(rng_misc) for p in pids}
    mtig_nominal = Rotation.from_euler("z", -90.0, degrees=True)
    mtig_tilt = Rotation.from_euler("xyz", rng.normal(0.0, 1.2, 3), degrees=True)
    rig = Rig(
        nominal=mtig_nominal,
        vehicle_from_mtig=mtig_nominal * mtig_tilt,
        acc_bias=rng.normal(0.0, 0.03, 3),
        gyr_bias=rng.normal(0.0, 0.002, 3),
    )
    return _Session(
        out=out, d=d, seed=seed, rng=rng, rng_misc=rng_misc, pids=pids, behaviours=behaviours, ages=ages,
        misc=misc, rig=rig, laptop_drift_ppm=float(rng.uniform(-20, 20)), signals=signals,
    )  # fmt: skip


def _pairing_drives(s: _Session, pairing: int, driver: str, passenger: str) -> list[DrivePlan]:
    """The drives of one pairing (numbered from 1): the conditions in a random order, each one drive, or
    several when a run of it is recorded through ROS."""
    cond_order = list(s.d.conditions)
    if s.rng.uniform() < 0.5:
        cond_order.reverse()
    plans = []
    for cname, speed, gap in cond_order:
        groups = _recording_groups(s.d, pairing, cname)
        for runs, fmt in groups:
            if fmt == "text" and len(groups) == 1:
                drive_id = f"{driver}-{cname}"
            elif len(runs) == 1:
                drive_id = f"{driver}-{cname}-run{runs[0]}"
            else:
                drive_id = f"{driver}-{cname}-runs{runs[0]}-{runs[-1]}"
            plans.append(DrivePlan(drive_id, driver, passenger, cname, speed, gap, runs, fmt))
    return plans


def _recording_groups(d: SampleDesign, pairing: int, condition: str) -> list[tuple[list[int], str]]:
    """The runs of a condition as recordings, in time order: the runs before a ROS run (text files), the
    ROS run (``rosbag`` / ``mcap``), the runs after it."""
    runs = list(range(1, d.runs_per_condition + 1))
    special: dict[int, str] = {}
    for fmt, (sp, sc, sr) in (("rosbag", d.rosbag_run), ("mcap", d.mcap_run)):
        if sp == pairing and sc == condition and sr in runs:
            special[sr] = fmt
    groups: list[tuple[list[int], str]] = []
    cur: list[int] = []
    for r in runs:
        if r in special:
            if cur:
                groups.append((cur, "text"))
                cur = []
            groups.append(([r], special[r]))
        else:
            cur.append(r)
    if cur:
        groups.append((cur, "text"))
    return groups


def _make_drive(s: _Session, plan: DrivePlan) -> None:
    """Simulate and write one drive, its true metrics and ratings; its truth.json and manifest entries."""
    rec = _record_drive(s, plan)
    _link_previous(s, rec)
    run_truth, drive_truth = truth_metrics(
        rec.dr,
        rec.heads,
        rec.sigs,
        driver=plan.driver,
        passenger=plan.passenger,
        speed=plan.speed,
        gap=plan.gap,
        behaviours=s.behaviours,
    )
    if s.signals is not None:
        s.signals[plan.drive_id] = rec.sigs
    ratings = _write_ratings(s, rec, span=(drive_truth[0]["start_s"], drive_truth[0]["end_s"]))
    s.truth_drives[plan.drive_id] = _drive_truth(rec, run_truth, drive_truth, ratings)
    s.manifest_drives.append(manifest_drive(rec, ratings=ratings["file"]))


def _record_drive(s: _Session, plan: DrivePlan) -> RecordedDrive:
    """The drive's truth (vehicle, both heads) and its recordings; the laptop clock moves on to the
    next drive (1–4 minutes later)."""
    hard = plan.condition == "hard"
    dr = simulate_drive(plan.speed, plan.gap, plan.runs, s.d.n_pylons, s.rng, hard=hard)
    heads = {
        role: simulate_head(
            dr, role, s.behaviours[who][role], s.rng, bracing=PASSENGER_BRACING_HARD if hard else 0.0
        )
        for role, who in plan.occupants()
    }
    rel = Path("raw") / plan.drive_id
    laptop_start = s.t_laptop
    (s.out / rel).mkdir(parents=True, exist_ok=True)
    info = write_drive(
        s.out, rel, fmt=plan.fmt, d=s.d, dr=dr, heads=heads, rng=s.rng, rig=s.rig,
        laptop=DeviceClock(start_s=s.t_laptop, drift_ppm=s.laptop_drift_ppm),
    )  # fmt: skip
    s.t_laptop += float(dr.t[-1]) + float(s.rng.uniform(60.0, 240.0))
    s.files.extend(info.files)
    rec = _on_vehicle_timeline(s.out, plan, dr, heads, rel, info)
    rec.laptop_start_s, rec.laptop_scale = laptop_start, 1.0 + 1e-6 * s.laptop_drift_ppm
    s.recorded[plan.drive_id] = rec
    return rec


def _link_previous(s: _Session, rec: RecordedDrive) -> None:
    """A drive that continues the exposure of the drive before it (same condition and occupants) and
    has, or follows, a recording without a wall clock (an Xsens export on its own clock) gets the
    manifest's ``after`` and ``gap_before_s``: the laptop time from that drive's last vehicle sample to
    this one's first."""
    earlier = [r for r in s.recorded.values() if r is not rec and _cell(r.plan) == _cell(rec.plan)]
    if not earlier:
        return
    prev = earlier[-1]
    if prev.plan.fmt != "text" and rec.plan.fmt != "text":
        return
    last = prev.laptop_time(prev.vehicle_true_time(prev.vehicle_end_s))
    first = rec.laptop_time(rec.vehicle_true_time(0.0))
    rec.after, rec.gap_before_s = prev.plan.drive_id, first - last


def _cell(plan: DrivePlan) -> tuple[str, str, str]:
    return plan.condition, plan.driver, plan.passenger


def _on_vehicle_timeline(
    out: Path, plan: DrivePlan, dr: TrueDrive, heads: dict[str, TrueHead], rel: Path, info: DriveInfo
) -> RecordedDrive:
    """The drive on the vehicle timeline, seconds since the first sample of the vehicle stream as msdata
    reads it: t_v = τ_v(T) − τ_v(first sample) = (start − τ_first) + (1 + drift)·T."""
    from msdata.io import load_stream

    vstream = load_stream(out / info.vehicle_file, stream=info.vehicle_stream)
    clk_v = info.vehicle_clock
    sigs = {
        role: truth_signals(
            dr,
            heads[role],
            vehicle_offset_s=clk_v.start_s - info.vehicle_first_tau_s,  # = vstream.start_ns on τ's zero
            vehicle_scale=1.0 + 1e-6 * clk_v.drift_ppm,
        )
        for role in heads
    }
    tv = sigs["driver"].to_vehicle_time
    windows = [
        {"run": r["run"], "start_s": float(tv(r["T_start"])), "end_s": float(tv(r["T_end"]))} for r in dr.runs
    ]
    stills = [{"start_s": float(tv(a)), "end_s": float(tv(b))} for a, b in dr.stills]
    end = float(vstream.t[-1] - vstream.t[0])
    return RecordedDrive(plan, dr, heads, rel, info, vstream.epoch_ns, sigs, windows, stills, end)


def _write_ratings(s: _Session, rec: RecordedDrive, span: tuple[float, float]) -> dict[str, Any]:
    """Both occupants' MISC ratings of the drive (``span``: the drive MSI's start and end on the vehicle
    timeline); returns truth.json's ``misc_ratings``."""
    plan = rec.plan
    ratings_text, misc_truth = ratings_of_drive(
        rec.sigs, dict(plan.occupants()), s.misc, span, s.rng_misc,
        fmt=plan.fmt, epoch_ns=rec.epoch_ns, rest_s=TRUTH_REST_S,
    )  # fmt: skip
    ratings_file = (rec.rel / "ratings.csv").as_posix()
    atomic_write_text(s.out / ratings_file, ratings_text)
    s.files.append(ratings_file)
    return {"file": ratings_file, **misc_truth}


def _drive_truth(
    rec: RecordedDrive,
    run_truth: list[dict[str, Any]],
    drive_truth: list[dict[str, Any]],
    misc_ratings: dict[str, Any],
) -> dict[str, Any]:
    """truth.json's entry of one drive."""
    plan, info = rec.plan, rec.info
    return {
        "condition": plan.condition,
        "runs": plan.runs,
        "driver": plan.driver,
        "passenger": plan.passenger,
        "format": plan.fmt,
        "speed_nominal_m_s": plan.speed,
        "gap_m": plan.gap,
        "lat_freq_nominal_hz": plan.speed / (2 * plan.gap),
        "vehicle_file": info.vehicle_file,
        "vehicle_epoch_ns": rec.epoch_ns,
        "run_windows_s": rec.windows,
        "still_windows_s": rec.stills,
        "runs_detail": [{k: v for k, v in r.items() if not k.startswith("T_")} for r in rec.dr.runs],
        "clocks": info.clocks,
        "mountings": info.mountings,
        "sensor_errors": info.errors,
        "lost_samples": info.lost,
        "run_metrics": run_truth,
        "drive_metrics": drive_truth,
        "head_run_gains_deg_per_m_s2": {
            role: {str(k): v for k, v in head.run_gains.items()} for role, head in rec.heads.items()
        },
        "misc_ratings": misc_ratings,
    }


def _finish_session(s: _Session) -> dict[str, Any]:
    """The manifest, truth.json and the README; returns the truth (with ``files``)."""
    atomic_write_text(s.out / "session.toml", session_manifest(s.d, s.pids, s.ages, s.manifest_drives))
    s.files.append("session.toml")
    truth = jsonable(_session_truth(s))
    s.files.extend(["truth.json", "README.md"])
    truth["files"] = sorted(set(s.files))
    atomic_write_text(
        s.out / "README.md", readme_text(s.d, s.seed, truth["drives"], list(truth), truth["participants"])
    )
    atomic_write_text(s.out / "truth.json", dump_json(truth))
    return truth


def _session_truth(s: _Session) -> dict[str, Any]:
    """truth.json (before ``files``): the environment it was generated in, the conventions, the design,
    the participants, the vehicle IMU's mounting and biases, the drives."""
    d, rig = s.d, s.rig
    return {
        "generator": "msdata.simulate.sample_session.make_sample_session",
        "generated_with": generation_environment(),
        "seed": s.seed,
        "conventions": {**TRUTH_CONVENTIONS, "gravity_m_s2": G_LOCAL_M_S2},
        "design": {
            "n_participants": d.n_participants,
            "runs_per_condition": d.runs_per_condition,
            "n_pylons": d.n_pylons,
            "conditions": {c: {"speed_m_s": sp, "gap_m": g} for c, sp, g in d.conditions},
            "rates_hz": {
                "vehicle_imu": d.vehicle_rate_hz,
                "head_orientation": d.head_orientation_rate_hz,
                "head_acc": d.head_acc_rate_hz,
                "ros_vehicle_imu": d.ros_vehicle_rate_hz,
                "ros_head_orientation": d.ros_head_rate_hz,
            },
        },
        "participants": {
            p: {"age": s.ages[p], **{r: b.to_dict() for r, b in s.behaviours[p].items()}, "misc": s.misc[p]}
            for p in s.pids
        },
        "vehicle_imu_mounting": {
            "nominal_quat_wxyz": quat_wxyz(rig.nominal),
            "true_quat_wxyz": quat_wxyz(rig.vehicle_from_mtig),
            "acc_bias_m_s2": rig.acc_bias.tolist(),
            "gyr_bias_rad_s": rig.gyr_bias.tolist(),
        },
        "drives": s.truth_drives,
        "exposures": _truth_exposures(s),
    }


def _truth_recording(rec: RecordedDrive, role: str) -> Recording:
    """One drive × role of the truth as a part of an exposure: the truth signals' model input on the
    vehicle timeline, the true run windows."""
    from msdata.pipeline.exposures import Recording

    sig = rec.sigs[role]
    inp = truth_inputs(sig)
    return Recording(
        drive=rec.plan.drive_id,
        t=sig.t_vehicle_s,
        omega=inp["omega"],
        f=inp["f"],
        g=inp["g"],
        valid=np.ones(sig.t_s.size, dtype=bool),
        windows=tuple((w["start_s"], w["end_s"]) for w in rec.windows),
        epoch_ns=rec.epoch_ns,
        gravity_m_s2=sig.gravity_m_s2,
    )


def _truth_exposures(s: _Session) -> dict[str, Any]:
    """The true exposures: per participant × condition × role, the drives in time order, the true gaps
    between them (laptop clock, last truth sample to the next first one) and the exposure and slalom MSI
    of every truth set from the generator's own head inputs (:func:`msdata.pipeline.chain_exposure`,
    the analysis' definitions)."""
    from msdata.pipeline.exposures import chain_exposure
    from msdata.pipeline.options import DriveOptions
    from msdata.schema import EXPOSURE_MSI_QUANTITIES, exposure_id, msi_column

    # the rest in fixed RK4 steps, as the committed sample's truth was made (sample_truth._truth_exposure)
    opts = DriveOptions(
        params=TRUTH_PARAMS, rate_hz=TRUTH_RATE_HZ, msi_rest_s=TRUTH_REST_S, rest_scheme="fixed"
    )
    cells: dict[str, list[tuple[RecordedDrive, str]]] = {}
    for rec in s.recorded.values():
        for role, who in rec.plan.occupants():
            cells.setdefault(exposure_id(who, rec.plan.condition, role), []).append((rec, role))
    out: dict[str, Any] = {}
    for eid, parts in sorted(cells.items()):
        recs = [_truth_recording(r, role) for r, role in parts]
        gaps = [
            b.laptop_time(float(b.sigs[rb].t_s[0])) - a.laptop_time(float(a.sigs[ra].t_s[-1]))
            for (a, ra), (b, rb) in itertools.pairwise(parts)
        ]
        values, _ = chain_exposure(recs, gaps, opts)
        keep = [msi_column(q, p) for p in TRUTH_PARAMS for q in EXPOSURE_MSI_QUANTITIES]
        out[eid] = {
            "drives": [r.plan.drive_id for r, _ in parts],
            "gaps_s": gaps,
            **{k: values[k] for k in keep},
        }
    return out
