"""The sample session's text files: its ``session.toml`` (:func:`session_manifest`, one
:func:`manifest_drive` per drive), its ``README.md`` (:func:`readme_text`), and how ``truth.json`` is
written (:data:`TRUTH_CONVENTIONS`: what each of its entries means; :func:`dump_json`: every float
exactly; :func:`generation_environment`: the Python, package releases and machine it was generated
with)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.simulate.sample_files import RecordedDrive
from msdata.simulate.sample_misc import CONVENTION as MISC_CONVENTION
from msdata.simulate.sample_motion import SampleDesign

if TYPE_CHECKING:
    pass


__all__ = [
    "TRUTH_CONVENTIONS",
    "dump_json",
    "generation_environment",
    "jsonable",
    "manifest_drive",
    "readme_text",
    "session_manifest",
]


def jsonable(x: Any) -> Any:
    """Plain JSON values: every float as is (``json`` writes the shortest repr, which reads back bit for
    bit), a non-finite float as ``None``."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def dump_json(x: Any) -> str:
    return json.dumps(jsonable(x), indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def _toml_float(x: float) -> str:
    """A TOML float that reads back bit for bit (Python's shortest repr is valid TOML)."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"not a finite float: {v!r}")
    return repr(v)


GENERATION_PACKAGES = ("numpy", "scipy", "pandas", "numba", "pyarrow", "rosbags", "mcap", "mcap-ros2-support")
"""The packages whose releases can change the generator's last bits (truth.json ``generated_with``)."""


def generation_environment() -> dict[str, Any]:
    """What the generator's floats depend on besides the seed: Python, the package releases of
    :data:`GENERATION_PACKAGES`, the machine and the SIMD features NumPy uses on this CPU.

    truth.json records it as ``generated_with``; a regeneration in the same environment reproduces the
    sample byte for byte, in another one value by value (``tests/test_sample_session.py``)."""
    import platform
    from importlib import metadata

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # NumPy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features  # type: ignore[no-redef]
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "packages": {p: metadata.version(p) for p in GENERATION_PACKAGES},
        "numpy_cpu_features": sorted(k for k, on in features.items() if on),
    }


TRUTH_CONVENTIONS: dict[str, str] = {
    "frames": "vehicle and head x forward, y left, z up; earth ENU; roll > 0 right side down; a_y > 0 "
    "left; specific force includes gravity",
    "vehicle_timeline": "seconds since the first sample of the vehicle IMU stream as msdata.load reads "
    "it; every time in truth.json (windows, stills, peak times) is on it",
    "clocks": "t_ref = tau + offset_s + drift_ppm*1e-6*(tau - tau0_s); tau = the stream's time on its own "
    "clock as msdata.load reads it (t + epoch), tau0_s = its first sample, t_ref on the vehicle IMU's "
    "clock (docs/session.md 1.6)",
    "mountings": "quat_wxyz of vehicle_from_sensor / head_from_sensor in (FLU-converted) sensor axes",
    "run_windows": "from the start of the entry ramp (one gap before the first pylon) to the end of the "
    "exit ramp (one gap after the last pylon); a run is every sample inside, both edges inclusive",
    "still_windows": "the car stopped: from 0.2 s after it stops to 0.2 s before it moves off",
    "numbers": "every float is the generator's float64 value, written as its shortest repr (reads back bit "
    "for bit); null = undefined (NaN)",
    "truth_signals": "run_metrics and drive_metrics come from the generator's noise-free signals: the "
    "vehicle motion at the vehicle IMU's position and the participant's true head orientation and angular "
    "velocity (the behaviours' random head movements are head motion, so they are in; sensor noise, bias, "
    "vibration, orientation-filter errors, mountings, clocks and sampling are not), on the generator's "
    "uniform true-time grid at 200 Hz (not resampled to the analysis' 100 Hz); a window's times map to "
    "the vehicle timeline by t_v = offset + (1 + drift)*T (|drift| <= 20 ppm)",
    "a_y": "lateral specific force of the vehicle IMU in vehicle axes (y of vehicle_from_earth * "
    "f_earth), m/s2",
    "head_roll": "phi_h = msdata.frames.roll_angle(earth_from_head) (the X angle of the Z-Y-X "
    "decomposition) about the true earth vertical; phi_rel = roll_angle(vehicle_from_head), "
    "vehicle_from_head = earth_from_vehicle^-1 * earth_from_head",
    "head_roll_metrics": "msdata.metrics.head_roll_metrics(a_y, phi_h, phi_rel, 200 Hz, max_lag_s=T/4 "
    "(a quarter of the period of msdata.segment.dominant_frequency(a_y), at most 1 s), lobes_only=True) "
    "over the run: rms_head_roll_deg = sqrt(mean phi_h^2) (about the true vertical; an analysis that "
    "takes the resting posture as upright measures about head_roll_at_rest_deg instead), "
    "rms_head_roll_demeaned_deg about the run mean, mean_head_roll_deg, corr_lat_acc_head_roll = "
    "pearson(a_y, phi_h) (null for a constant series), xcorr_lag_s / xcorr_peak = lagged_xcorr(a_y, "
    "phi_h) (lag > 0: the head after the vehicle; peak = r at the best integer lag), and the *_rel_* "
    "columns the same with phi_rel",
    "vehicle_metrics": "msdata.metrics.vehicle_run_metrics over the run: rms_lat_acc_m_s2 = sqrt(mean "
    "a_y^2), rms_vehicle_roll_deg (roll_angle(earth_from_vehicle)), msdv_y_m_s1_5 / msdv_z_m_s1_5 (W_f "
    "MSDV of the IMU's a_y, a_z in vehicle axes)",
    "run_msi": "msi_end_pct__<set> (at the window's last sample), msi_peak_pct__<set>, "
    "msi_peak_time_s__<set> (s after the window's first sample, vehicle clock): "
    "msdata.svc.simulate_exposure over the run's samples with omega = head angular velocity (head axes), "
    "f = head_from_earth * f_earth of the vehicle IMU (its specific force in head axes: the paper's "
    "choice), g0 = head_from_earth * (0, 0, g) at the first sample, rest_f = the same at the last sample, "
    "rest 1500 s, rk4; sets wada2018 and wada2018_driver",
    "drive_msi": "drive_metrics, per role: msi_drive_end_pct__<set> (at the last sample), "
    "msi_drive_peak_pct__<set>, msi_drive_peak_time_s__<set> (vehicle timeline): the same model run "
    "continuously from the start of the first still period (start_s) to the drive's last sample (end_s) "
    "with the same boundaries, then 1500 s of rest",
    "head_roll_at_rest": "head_roll_at_rest_deg / head_roll_rel_at_rest_deg: mean phi_h / phi_rel over "
    "the samples of every still period of the drive (the resting posture)",
    "behaviour": "head_lag_s and head_gain_deg_per_m_s2 are the generator's parameters (the behaviour's "
    "lag and the run's gain, docs/simulation.md), not measured; lat_freq_hz = the run's speed / (2 gap), "
    "lat_freq_nominal_hz = the condition's speed / (2 gap)",
    "misc_ratings": MISC_CONVENTION,
}
"""The definitions of truth.json (its ``conventions``), also listed in the sample's README."""


# ================================================================================ manifest


def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def manifest_drive(rec: RecordedDrive, *, ratings: str | None = None) -> str:
    """The manifest's ``[[drives]]`` entry of one drive (its ratings file, if any)."""
    lines = (
        _drive_table(rec, ratings)
        + _drive_sensors(rec)
        + ["", "[drives.segmentation]", _drive_segmentation(rec)]
    )
    return "\n".join(lines) + "\n"


def _drive_table(rec: RecordedDrive, ratings: str | None) -> list[str]:
    """The ``[[drives]]`` table: id, condition, runs, occupants, ratings; for a ROS drive a note and its
    first still period, declared."""
    plan = rec.plan
    lines = [
        "[[drives]]",
        f"id = {_toml_str(plan.drive_id)}",
        f"condition = {_toml_str(plan.condition)}",
        f"runs = [{', '.join(str(r) for r in plan.runs)}]",
        f"driver = {_toml_str(plan.driver)}",
        f"passenger = {_toml_str(plan.passenger)}",
    ]
    if ratings is not None:
        lines.append(f"ratings = {_toml_str(ratings)}")
    if rec.after is not None and rec.gap_before_s is not None:
        lines.append(f"after = {_toml_str(rec.after)}")
        lines.append(f"gap_before_s = {_toml_float(rec.gap_before_s)}")
    if plan.fmt != "text":
        note = f"recorded with the ROS logger ({plan.fmt}); head accelerometers on their own loggers"
        lines.append(f"notes = {_toml_str(note)}")
        st0, st1 = _toml_float(rec.stills[0]["start_s"]), _toml_float(rec.stills[0]["end_s"])
        lines.append(f"still = {{ start_s = {st0}, end_s = {st1} }}")
    return lines


def _drive_sensors(rec: RecordedDrive) -> list[str]:
    """The drive's sensor tables: the vehicle IMU, the head orientation sensors (their own files, or
    topics of the ROS recording), the head accelerometers."""
    fmt, info = rec.plan.fmt, rec.info
    lines = ["", "[drives.vehicle_imu]", 'sensor = "mtig"', f"file = {_toml_path(info.vehicle_file)}"]
    if fmt != "text":
        lines += [f"format = {_toml_str(fmt)}", 'stream = "/vehicle/imu"']
    for role in ("driver", "passenger"):
        lines += ["", f"[drives.head_orientation.{role}]"]
        if fmt == "text":
            lines += [f'sensor = "ic3_{role}"', f"file = {_toml_path(info.ic3_files[role])}"]
        else:
            lines += [
                f'sensor = "ic3_ros_{role}"',
                f"file = {_toml_path(info.binary_file)}",
                f"format = {_toml_str(fmt)}",
                f'stream = "/{role}/head/imu"',
            ]
    for role in ("driver", "passenger"):
        lines += [
            "",
            f"[drives.head_acc.{role}]",
            f'sensor = "waa_{role}"',
            f"file = {_toml_path(info.waa_files[role])}",
        ]
    return lines


def _drive_segmentation(rec: RecordedDrive) -> str:
    """``[drives.segmentation]``: found automatically in the text drives, the true windows for ROS."""
    if rec.plan.fmt == "text":
        return 'method = "auto"'
    wins = ", ".join(
        f"{{ run = {w['run']}, start_s = {_toml_float(w['start_s'])}, end_s = {_toml_float(w['end_s'])} }}"
        for w in rec.windows
    )
    return f"windows = [{wins}]"


def _toml_path(path: str) -> str:
    """A file path as a TOML string, with forward slashes."""
    return _toml_str(Path(path).as_posix())


def session_manifest(
    d: SampleDesign, pids: Sequence[str], ages: Mapping[str, int], drives: Sequence[str]
) -> str:
    """The manifest ``session.toml``: the session and analysis, the sensors, the participants, the
    drives (their ``[[drives]]`` entries)."""
    sensors = (
        [_ic3_sensor(d, role) for role in ("driver", "passenger")]
        + [_ic3_ros_sensor(role) for role in ("driver", "passenger")]
        + [_waa_sensor(d, role) for role in ("driver", "passenger")]
    )
    parts = [f'\n[[participants]]\nid = "{p}"\nage = {ages[p]}\nsex = "male"\n' for p in pids]
    return _manifest_head(d) + "".join(sensors) + "".join(parts) + "\n" + "\n".join(drives)


def _manifest_head(d: SampleDesign) -> str:
    """The manifest's start: ``[session]``, ``[analysis]`` and the vehicle IMU's ``[[sensors]]``."""
    conds = ", ".join(f"{c} ({s * 3.6:.0f} km/h, {g:.0f} m)" for c, s, g in d.conditions)
    description = (
        f"Pylon slalom, {d.n_participants} participants, each once as driver and once as passenger; "
        f"conditions {conds}; {d.runs_per_condition} runs each through {d.n_pylons} pylons. Simulated data."
    )
    site = f"straight road with {d.n_pylons} pylons (simulated)"
    vehicle = "simulated compact sedan, 2.37 m wheelbase, right-hand drive"
    metadata = (
        f'{{ generator = "msdata.simulate.make_sample_session", site = {_toml_str(site)}, '
        f"vehicle = {_toml_str(vehicle)} }}"
    )
    return f"""# The bundled sample session of msdata: a simulated replica of the real-car experiment of
# Wada, Fujisawa & Doi (2018), Section 4. Generated by pipelines/make_sample_session.py
# (msdata.simulate.make_sample_session); the true values are in truth.json. Reference: docs/session.md.
schema = 1

[session]
name = {_toml_str(d.session_name)}
date = {d.date}
description = {_toml_str(description)}
metadata = {metadata}

[analysis]
rate_hz = 100.0
max_gap_s = 0.1
params = ["wada2018", "wada2018_driver"]
gia_source = "vehicle"
fit_misc = true                 # a personal MISC model per participant, from the ratings

# Vehicle IMU: Xsens MTi-G near the shift lever, x axis pointing to the car's right (−90° about z);
# the small tilt of the console is not known.
[[sensors]]
id = "mtig"
kind = "vehicle_imu"
format = "xsens"
mounting = {{ euler_deg = [-90.0], sequence = "z" }}
"""


def _ic3_sensor(d: SampleDesign, role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's InertiaCube3 as the lab logger writes it."""
    return f"""
# InertiaCube3 on the {role}'s cap, logged by the lab logger (TimeStamp s, Yaw/Pitch/Roll deg)
[[sensors]]
id = "ic3_{role}"
kind = "head_orientation"
format = "columns"
options = {{ preset = "intersense_ic3" }}
rate_hz = {d.head_orientation_rate_hz:.1f}
reference_frame = "NED"
sensor_axes = "FRD"
mounting = "estimate"
clock = {{ method = "xcorr", signal = "yaw_rate", initial = "start", max_lag_s = 5.0 }}
"""


def _ic3_ros_sensor(role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's InertiaCube3 published through ROS."""
    return f"""
# the same cap sensor published through ROS (ENU / FLU), laptop receive stamps
[[sensors]]
id = "ic3_ros_{role}"
kind = "head_orientation"
reference_frame = "ENU"
sensor_axes = "FLU"
mounting = "estimate"
clock = {{ method = "xcorr", signal = "yaw_rate", initial = "shared", max_lag_s = 1.0 }}
"""


def _waa_sensor(d: SampleDesign, role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's wireless accelerometer."""
    return f"""
# wireless accelerometer on the {role}'s cap: own clock (ms), column map in a sidecar file
[[sensors]]
id = "waa_{role}"
kind = "head_acc"
format = "columns"
rate_hz = {d.head_acc_rate_hz:.1f}
mounting = "estimate"
clock = {{ method = "xcorr", signal = "acc", initial = "start", max_lag_s = 5.0 }}
"""


def _wrap(text: str, indent: str = "") -> str:
    import textwrap

    return textwrap.fill(
        text, width=110, initial_indent=indent, subsequent_indent=" " * len(indent), break_on_hyphens=False
    )


def _names(row: Iterable[str]) -> str:
    return ", ".join(f"`{k}`" for k in row)


def readme_text(
    d: SampleDesign,
    seed: int,
    drives: Mapping[str, Any],
    top: Sequence[str],
    people: Mapping[str, Any] | None = None,
) -> str:
    """The sample's README: the folder, the design and drives, the MISC raters, truth.json's fields
    and definitions (``top``: its top-level keys; ``people``: truth.json's participants)."""
    return _readme_intro(d, seed, drives) + _readme_misc(people or {}) + _readme_truth(drives, top)


def _files_kind(fmt: str) -> str:
    """The files of a drive recorded as ``fmt``, for the README's table."""
    return "Xsens .txt + IC3 .csv + accelerometer .csv" if fmt == "text" else f"{fmt} + accelerometer .csv"


def _readme_intro(d: SampleDesign, seed: int, drives: Mapping[str, Any]) -> str:
    """The README's start: what the folder holds, how to regenerate it, the design, the drives."""
    rows = "\n".join(
        f"| `{k}` | {v['condition']} | {', '.join(str(r) for r in v['runs'])} | {v['driver']} | "
        f"{v['passenger']} | {_files_kind(v['format'])} |"
        for k, v in drives.items()
    )
    conds = ", ".join(f"{c} ({sp * 3.6:.0f} km/h, {g:.0f} m)" for c, sp, g in d.conditions)
    return f"""# msdata sample session (simulated)

A seeded, simulated replica of the real-car experiment of Wada, Fujisawa & Doi (2018), Section 4, in the
file formats such experiments really produce. It is the default session of `msdata run`. Regenerate it
with `python pipelines/make_sample_session.py` (seed {seed}); `tests/test_sample_session.py` checks that
this reproduces every file: byte for byte with the Python, package releases, machine and NumPy SIMD
features recorded in `truth.json` (`generated_with`), and with any others value by value (text
identical, every number to 1e-9 relative or one unit of its last printed digit).

- `session.toml`: the manifest (`docs/session.md`).
- `truth.json`: the true values: clock offsets and drifts in the manifest's convention, mountings,
  sensor biases, lost samples, run windows and still periods on the vehicle timeline, the participants'
  head behaviours, and the true metrics per run × role and the true drive MSI per drive × role, under
  the definitions of the analysis (below).
- `raw/<drive>/`: `mtig.txt` (Xsens MT Manager export, {d.vehicle_rate_hz:g} Hz), `ic3_<role>.csv`
  (InertiaCube3 logger, {d.head_orientation_rate_hz:g} Hz, degrees, NED / FRD), `waa_<role>.csv` (head
  accelerometer, {d.head_acc_rate_hz:g} Hz, g, own clock, with a `.columns.toml` column map), or
  `drive.bag` / `drive.mcap` (ROS `sensor_msgs/Imu` topics `/vehicle/imu`, `/driver/head/imu`,
  `/passenger/head/imu`), and `ratings.csv` (both occupants' MISC ratings, 0–10: `time_s` on the
  vehicle timeline, or `clock_time` in UTC for the ROS drive).

Design: {d.n_participants} participants, each once driver and once front passenger; conditions
{conds}; {d.runs_per_condition} runs each
through {d.n_pylons} pylons. The car is right-hand drive (driver on the right). Simulation details:
`docs/simulation.md`.

| drive | condition | runs | driver | passenger | files |
|---|---|---|---|---|---|
{rows}
"""


def _readme_misc(people: Mapping[str, Any]) -> str:
    """The README's MISC section: how the ratings come about, each participant's parameters."""
    misc_rows = "\n".join(
        f"| {p} | {v['misc']['params']['b_m_s2']:g} | {v['misc']['params']['K']:g} | "
        f"{v['misc']['params']['beta1_s']:g} | {v['misc']['params']['beta2_s']:g} | "
        f"{v['misc']['rating_noise_sd']:g} |"
        for p, v in people.items()
    )
    return f"""
## MISC ratings

Both occupants rate their MISC every minute, from a random moment 5–65 s after the drive's start
until 8 minutes after its end (the car parked, the occupants seated), as integers 0–10: the MISC
variant of the SVC model (`inoue2025_misc`) with each participant's own b, K, β₁, β₂ on their true head
motion, plus the participant's rating noise, rounded and clipped. `msdata run` fits a personal model
per participant to these ratings (`fit_misc = true`).

| participant | b [m/s²] | K | β₁ [s] | β₂ [s] | rating noise SD |
|---|---|---|---|---|---|
{misc_rows}

These participants are fictional and far faster and more susceptible than the paper's average
(b = 1.9 m/s², K = 5.97, β₁ = 23.9 s, β₂ = 277 s), with which these 20–70-s drives predict MISC ≤ 0.03:
integer ratings would all be 0. The ranges (b 0.4–0.9 m/s², K 30–70, β₁ 40–80 s, β₂ 12–30 s) make MISC
peak at 2–9 about a minute after a drive and decay over minutes, so that minute ratings identify the
four parameters (`msdata/simulate/sample_misc.py` explains the choice).
"""


def _readme_truth(drives: Mapping[str, Any], top: Sequence[str]) -> str:
    """The README's truth.json section: its fields and definitions (TRUTH_CONVENTIONS)."""
    first = next(iter(drives.values()))
    fields = "\n\n".join(
        [
            _wrap(f"Top level: {_names(top)}."),
            _wrap(f"Per drive (`drives.<id>`): {_names(first)}."),
            _wrap(f"`run_metrics`, one row per run × role: {_names(first['run_metrics'][0])}.", "- ")
            + "\n"
            + _wrap(f"`drive_metrics`, one row per role: {_names(first['drive_metrics'][0])}.", "- "),
        ]
    )
    conventions = "\n".join(_wrap(f"`{k}`: {v}", "- ") for k, v in TRUTH_CONVENTIONS.items())
    return f"""
## truth.json

{fields}

`<set>` is `wada2018` or `wada2018_driver`. Definitions (truth.json's `conventions`):

{conventions}
"""
