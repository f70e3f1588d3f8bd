"""The contracts between stages: output tables, their column names, and the output folder layout.

One owner for every name that crosses a module boundary. The pipeline builds its tables with these
names, the statistics, the reports and the runner read them through these functions; nobody re-spells
or parses a column name elsewhere.

Every value column of the tables and every comparison family is a ``Final`` constant named as its value
in upper case (``RMS_HEAD_ROLL_DEG == "rms_head_roll_deg"``, ``MSI_BY_ROLE == "msi_by_role"``); the
column tuples below are built from them and the other modules use them (``tests/test_schema_contract.py``
fails on a spelled-out name). Identity and time columns (``session``, ``drive``, ``role``, ``t_s``,
``start_s`` ...) are plain words and stay spelled out.

Per-parameter-set columns are ``<quantity column>__<set>`` (e.g. ``msi_peak_pct__wada2018``): build
them with :func:`msi_column`, parse them with :func:`parse_msi_column`.

The MSI quantities (``docs/session.md`` §5; boundaries of ``msdata.svc.simulate_exposure``: the model
starts at the rest equilibrium of gravity in head axes and is followed by a rest, ω = 0 and f = gravity
in head axes at the final head orientation, for ``msi_rest_s``):

======================  ==================================  =========================================
quantity                column                              meaning
======================  ==================================  =========================================
``run_end``             ``msi_end_pct__<set>``              MSI at the end of the run (model over the
                                                            run only), %
``run_peak``            ``msi_peak_pct__<set>``             largest MSI over the run and the rest, %
``run_peak_time``       ``msi_peak_time_s__<set>``          when (s after the run's start)
``run_window_change``   ``msi_peak_window_change_pct__<set>``  largest relative change of the run peak
                                                            when either window edge moves by ±0.5 s, %
``drive_end``           ``msi_drive_end_pct__<set>``        MSI at the last sample of the recording
                                                            (model over the whole drive, from its first
                                                            still sample), %
``drive_peak``          ``msi_drive_peak_pct__<set>``       largest MSI over the drive and the rest, %
``drive_peak_time``     ``msi_drive_peak_time_s__<set>``    when (s on the vehicle timeline)
``signal``              ``msi_pct__<set>``                  the MSI time course in a signals file, %
======================  ==================================  =========================================

The MISC quantities of a MISC set (``inoue2025_misc``; the 0–10 misery scale, no unit; same boundaries):

=========================  ===============================  =========================================
quantity                   column                           meaning
=========================  ===============================  =========================================
``misc_drive_end``         ``misc_drive_end__<set>``        MISC at the last sample of the drive
``misc_drive_peak``        ``misc_drive_peak__<set>``       largest MISC over the drive and the rest
``misc_drive_peak_time``   ``misc_drive_peak_time_s__<set>``  when (s on the vehicle timeline)
``misc_signal``            ``misc__<set>``                  the MISC time course in a drive's signals
``misc_at_rating``         ``misc_predicted__<set>``        the predicted MISC at a rating's time
                                                            (ratings table)
=========================  ===============================  =========================================
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from msdata.errors import ParameterError, describe

__all__ = [
    "ALIGNMENT_COLUMNS",
    "CI_OPEN",
    "CORRELATION_BY_ROLE",
    "CORR_LAT_ACC_HEAD_ROLL",
    "CORR_LAT_ACC_HEAD_ROLL_REL",
    "DOMINANT_FREQ_HZ",
    "DRIFT_PPM",
    "DRIFT_SE_PPM",
    "DRIVE_COLUMNS",
    "DRIVE_ID_COLUMNS",
    "EXPOSURE_COLUMNS",
    "EXPOSURE_ID_COLUMNS",
    "EXPOSURE_MISC_QUANTITIES",
    "EXPOSURE_MSI",
    "EXPOSURE_MSI_QUANTITIES",
    "EXPOSURE_SIGNAL_COLUMNS",
    "FAMILIES",
    "FINDING_COLUMNS",
    "F_SOURCE",
    "GAP_S",
    "GRAVITY_M_S2",
    "HEADING_OFFSET_DEG",
    "HEADING_OFFSET_MEAN_DEG",
    "HEADING_OFFSET_RANGE_DEG",
    "HEAD_COVERAGE",
    "HEAD_F_X_M_S2",
    "HEAD_F_Y_M_S2",
    "HEAD_F_Z_M_S2",
    "HEAD_G_SLALOM_X_M_S2",
    "HEAD_G_SLALOM_Y_M_S2",
    "HEAD_G_SLALOM_Z_M_S2",
    "HEAD_G_X_M_S2",
    "HEAD_G_Y_M_S2",
    "HEAD_G_Z_M_S2",
    "HEAD_INPUT_COLUMNS",
    "HEAD_METRIC_COLUMNS",
    "HEAD_OMEGA_X_RAD_S",
    "HEAD_OMEGA_Y_RAD_S",
    "HEAD_OMEGA_Z_RAD_S",
    "HEAD_ROLL_BY_CONDITION",
    "HEAD_ROLL_BY_ROLE",
    "HEAD_ROLL_DEG",
    "HEAD_ROLL_REL_DEG",
    "HEAD_ROLL_ZERO",
    "HEAD_VALID",
    "INITIAL_OFFSET_S",
    "LAT_FREQ_HZ",
    "LOO_RMSE_MISC",
    "MEAN_HEAD_ROLL_DEG",
    "MEAN_HEAD_ROLL_REL_DEG",
    "METRIC_COLUMNS",
    "METRIC_ID_COLUMNS",
    "MISC_COLUMNS",
    "MISC_FAMILIES",
    "MISC_FIT_BY_ROLE",
    "MISC_FIT_ID_COLUMNS",
    "MISC_PERSONAL",
    "MISC_PERSONAL_LOO",
    "MISC_RATING",
    "MOUNT_PITCH_DEG",
    "MOUNT_RESIDUAL_DEG",
    "MOUNT_ROLL_DEG",
    "MOUNT_SOURCE",
    "MOUNT_SPREAD_DEG",
    "MOUNT_STILLS",
    "MOUNT_YAW_DEG",
    "MSDV_Y_M_S1_5",
    "MSDV_Z_M_S1_5",
    "MSI_BY_PARAMS",
    "MSI_BY_PASSIVE_PARAMS",
    "MSI_BY_ROLE",
    "MSI_COLUMNS",
    "N_DRIVES",
    "N_RATINGS",
    "N_WINDOWS",
    "OK",
    "OMEGA_SOURCE",
    "OVERVIEW_COLUMNS",
    "PASSIVE_PARAMS_FAMILIES",
    "PEAK_COUNT",
    "QUALITY",
    "RATING_COLUMNS",
    "RECORDING_S",
    "RMSE_MISC",
    "RMS_HEAD_ROLL_DEG",
    "RMS_HEAD_ROLL_DEMEANED_DEG",
    "RMS_HEAD_ROLL_REL_DEG",
    "RMS_HEAD_ROLL_REL_DEMEANED_DEG",
    "RMS_LAT_ACC_M_S2",
    "RMS_VEHICLE_ROLL_DEG",
    "RUN_COLUMNS",
    "RUN_STATISTIC_MSI",
    "RUN_WINDOWS_S",
    "SIGNAL_COLUMNS",
    "SLALOM_WEIGHT",
    "SOUND",
    "STARTED_MOVING",
    "STATISTIC_MSI",
    "STATISTIC_MSI_ALIASES",
    "TAPER_S",
    "T_DRIVE_S",
    "T_EXPOSURE_S",
    "T_RUN_S",
    "UNSOUND_REASON",
    "VEHICLE_ACC_COLUMNS",
    "VEHICLE_ACC_X_M_S2",
    "VEHICLE_ACC_Y_M_S2",
    "VEHICLE_ACC_Z_M_S2",
    "VEHICLE_END_S",
    "VEHICLE_EPOCH_NS",
    "VEHICLE_ROLL_DEG",
    "VEHICLE_SPEED_M_S",
    "VEHICLE_YAW_RATE_DEG_S",
    "XCORR_LAG_S",
    "XCORR_PEAK",
    "OutputLayout",
    "drive_columns",
    "exposure_columns",
    "exposure_id",
    "metric_columns",
    "misc_fit_columns",
    "misc_params",
    "msi_column",
    "msi_params",
    "overview_head_roll_column",
    "parse_msi_column",
    "rating_columns",
]

# ---------------------------------------------------------------------------------------- column names
# One constant per value column and comparison family, named as its value in upper case (module
# docstring); units are in the names (docs/session.md §5).

# metrics (one row per run × role)
PEAK_COUNT: Final = "peak_count"
RMS_HEAD_ROLL_DEG: Final = "rms_head_roll_deg"
RMS_HEAD_ROLL_DEMEANED_DEG: Final = "rms_head_roll_demeaned_deg"
MEAN_HEAD_ROLL_DEG: Final = "mean_head_roll_deg"
CORR_LAT_ACC_HEAD_ROLL: Final = "corr_lat_acc_head_roll"
XCORR_LAG_S: Final = "xcorr_lag_s"
XCORR_PEAK: Final = "xcorr_peak"
RMS_HEAD_ROLL_REL_DEG: Final = "rms_head_roll_rel_deg"
RMS_HEAD_ROLL_REL_DEMEANED_DEG: Final = "rms_head_roll_rel_demeaned_deg"
MEAN_HEAD_ROLL_REL_DEG: Final = "mean_head_roll_rel_deg"
CORR_LAT_ACC_HEAD_ROLL_REL: Final = "corr_lat_acc_head_roll_rel"
RMS_LAT_ACC_M_S2: Final = "rms_lat_acc_m_s2"
LAT_FREQ_HZ: Final = "lat_freq_hz"
MSDV_Y_M_S1_5: Final = "msdv_y_m_s1_5"
MSDV_Z_M_S1_5: Final = "msdv_z_m_s1_5"
RMS_VEHICLE_ROLL_DEG: Final = "rms_vehicle_roll_deg"
HEADING_OFFSET_DEG: Final = "heading_offset_deg"
HEAD_COVERAGE: Final = "head_coverage"
HEAD_ROLL_ZERO: Final = "head_roll_zero"
OMEGA_SOURCE: Final = "omega_source"
F_SOURCE: Final = "f_source"

# drives (one row per drive × role; also HEAD_COVERAGE)
GRAVITY_M_S2: Final = "gravity_m_s2"
VEHICLE_EPOCH_NS: Final = "vehicle_epoch_ns"
VEHICLE_END_S: Final = "vehicle_end_s"
STARTED_MOVING: Final = "started_moving"

# soundness of a row (metrics, drives, exposures): False when its drive has a critical finding
SOUND: Final = "sound"
UNSOUND_REASON: Final = "unsound_reason"

# exposures (one row per participant × condition × role; also N_DRIVES, HEAD_COVERAGE, GRAVITY_M_S2)
RECORDING_S: Final = "recording_s"
GAP_S: Final = "gap_s"
RUN_WINDOWS_S: Final = "run_windows_s"
TAPER_S: Final = "taper_s"
SLALOM_WEIGHT: Final = "slalom_weight"
T_EXPOSURE_S: Final = "t_exposure_s"
HEAD_G_SLALOM_X_M_S2: Final = "head_g_slalom_x_m_s2"
HEAD_G_SLALOM_Y_M_S2: Final = "head_g_slalom_y_m_s2"
HEAD_G_SLALOM_Z_M_S2: Final = "head_g_slalom_z_m_s2"

# runs of a drive (also PEAK_COUNT, RMS_LAT_ACC_M_S2)
DOMINANT_FREQ_HZ: Final = "dominant_freq_hz"

# ratings (one row per rating)
T_DRIVE_S: Final = "t_drive_s"
MISC_RATING: Final = "misc_rating"
MISC_PERSONAL: Final = "misc_personal"
MISC_PERSONAL_LOO: Final = "misc_personal_loo"

# personal MISC fits (one row per participant, or participant × role)
N_DRIVES: Final = "n_drives"
N_RATINGS: Final = "n_ratings"
RMSE_MISC: Final = "rmse_misc"
LOO_RMSE_MISC: Final = "loo_rmse_misc"
CI_OPEN: Final = "ci_open"

# signals (one row per grid sample of a run or drive)
T_RUN_S: Final = "t_run_s"
VEHICLE_ACC_X_M_S2: Final = "vehicle_acc_x_m_s2"
VEHICLE_ACC_Y_M_S2: Final = "vehicle_acc_y_m_s2"
VEHICLE_ACC_Z_M_S2: Final = "vehicle_acc_z_m_s2"
VEHICLE_ROLL_DEG: Final = "vehicle_roll_deg"
HEAD_ROLL_DEG: Final = "head_roll_deg"
HEAD_ROLL_REL_DEG: Final = "head_roll_rel_deg"
HEAD_OMEGA_X_RAD_S: Final = "head_omega_x_rad_s"
HEAD_OMEGA_Y_RAD_S: Final = "head_omega_y_rad_s"
HEAD_OMEGA_Z_RAD_S: Final = "head_omega_z_rad_s"
HEAD_F_X_M_S2: Final = "head_f_x_m_s2"
HEAD_F_Y_M_S2: Final = "head_f_y_m_s2"
HEAD_F_Z_M_S2: Final = "head_f_z_m_s2"
HEAD_G_X_M_S2: Final = "head_g_x_m_s2"
HEAD_G_Y_M_S2: Final = "head_g_y_m_s2"
HEAD_G_Z_M_S2: Final = "head_g_z_m_s2"
HEAD_VALID: Final = "head_valid"

# drive overview (also VEHICLE_ACC_Y_M_S2, VEHICLE_ROLL_DEG)
VEHICLE_YAW_RATE_DEG_S: Final = "vehicle_yaw_rate_deg_s"
VEHICLE_SPEED_M_S: Final = "vehicle_speed_m_s"

# alignment (one row per drive × stream)
DRIFT_PPM: Final = "drift_ppm"
INITIAL_OFFSET_S: Final = "initial_offset_s"
QUALITY: Final = "quality"
N_WINDOWS: Final = "n_windows"
DRIFT_SE_PPM: Final = "drift_se_ppm"
OK: Final = "ok"
MOUNT_ROLL_DEG: Final = "mount_roll_deg"
MOUNT_PITCH_DEG: Final = "mount_pitch_deg"
MOUNT_YAW_DEG: Final = "mount_yaw_deg"
MOUNT_STILLS: Final = "mount_stills"
MOUNT_SPREAD_DEG: Final = "mount_spread_deg"
MOUNT_SOURCE: Final = "mount_source"
MOUNT_RESIDUAL_DEG: Final = "mount_residual_deg"
HEADING_OFFSET_MEAN_DEG: Final = "heading_offset_mean_deg"
HEADING_OFFSET_RANGE_DEG: Final = "heading_offset_range_deg"

# comparison families of the statistics table (``family`` column)
HEAD_ROLL_BY_ROLE: Final = "head_roll_by_role"
CORRELATION_BY_ROLE: Final = "correlation_by_role"
MSI_BY_ROLE: Final = "msi_by_role"
HEAD_ROLL_BY_CONDITION: Final = "head_roll_by_condition"
MSI_BY_PARAMS: Final = "msi_by_params"
MSI_BY_PASSIVE_PARAMS: Final = "msi_by_passive_params"
MISC_FIT_BY_ROLE: Final = "misc_fit_by_role"

# ---------------------------------------------------------------------------------------- MSI columns
MSI_COLUMNS: dict[str, str] = {
    "run_end": "msi_end_pct",
    "run_peak": "msi_peak_pct",
    "run_peak_time": "msi_peak_time_s",
    "run_window_change": "msi_peak_window_change_pct",
    "drive_end": "msi_drive_end_pct",
    "drive_peak": "msi_drive_peak_pct",
    "drive_peak_time": "msi_drive_peak_time_s",
    "signal": "msi_pct",
    "exposure_end": "msi_exposure_end_pct",
    "exposure_peak": "msi_exposure_peak_pct",
    "exposure_peak_time": "msi_exposure_peak_time_s",
    "slalom_end": "msi_slalom_end_pct",
    "slalom_peak": "msi_slalom_peak_pct",
    "slalom_peak_time": "msi_slalom_peak_time_s",
    "slalom_window_change": "msi_slalom_window_change_pct",
    "slalom_share": "msi_slalom_share",
    "slalom_signal": "msi_slalom_pct",
}
"""MSI quantity → column stem (the column is ``<stem>__<set>``)."""

MISC_COLUMNS: dict[str, str] = {
    "misc_drive_end": "misc_drive_end",
    "misc_drive_peak": "misc_drive_peak",
    "misc_drive_peak_time": "misc_drive_peak_time_s",
    "misc_signal": "misc",
    "misc_at_rating": "misc_predicted",
    "misc_exposure_end": "misc_exposure_end",
    "misc_exposure_peak": "misc_exposure_peak",
    "misc_exposure_peak_time": "misc_exposure_peak_time_s",
}
"""MISC quantity → column stem (``<stem>__<set>``, built by :func:`msi_column` like the MSI ones)."""

_PER_SET = {**MSI_COLUMNS, **MISC_COLUMNS}

FAMILIES: tuple[str, ...] = (
    HEAD_ROLL_BY_ROLE,
    CORRELATION_BY_ROLE,
    MSI_BY_ROLE,
    HEAD_ROLL_BY_CONDITION,
    MSI_BY_PARAMS,
)
"""The comparison families of the statistics table (``family`` column), in table order; Holm's
correction is applied within each (``docs/stats.md``)."""

PASSIVE_PARAMS_FAMILIES: tuple[str, ...] = (MSI_BY_PASSIVE_PARAMS,)
"""The family comparing passive parameter sets with each other (e.g. ``inoue2023`` − ``wada2018``, per
condition and role; not one of the paper's comparisons), in the statistics table when a run has two
passive sets (``docs/stats.md``). The paper's ``msi_by_params`` compares a driver-gain set with its
passive baseline for drivers only (``msdata.svc.DRIVER_GAIN_SETS``)."""

MISC_FAMILIES: tuple[str, ...] = (MISC_FIT_BY_ROLE,)
"""The family of the personal MISC models' comparison (fitted parameters, drivers against passengers),
in the statistics table when the models are fitted per participant × role (``docs/stats.md``)."""

STATISTIC_MSI = ("slalom_peak", "slalom_end", "exposure_peak", "exposure_end", "run_peak", "run_end")
"""The MSI quantities the statistics and figures can use (``[analysis] msi_quantity``; the first is the
default). The slalom and exposure quantities come from the exposures table (one value per participant ×
condition × role), the run quantities from the metrics table (the mean over the runs of that cell)."""

EXPOSURE_MSI = ("slalom_peak", "slalom_end", "exposure_peak", "exposure_end")
"""The statistic MSI quantities of the exposures table."""

RUN_STATISTIC_MSI = ("run_peak", "run_end")
"""The statistic MSI quantities of the metrics table (a run MSI; the rest of :data:`STATISTIC_MSI`)."""

STATISTIC_MSI_ALIASES = {"drive_peak": "exposure_peak", "drive_end": "exposure_end"}
"""Older ``msi_quantity`` names: the drive MSI of one recording is, for the statistics, the MSI of the
exposure (all the recordings of a participant in a condition and role, chained in time)."""

_SEP = "__"


def msi_column(quantity: str, params: str) -> str:
    """The column of ``quantity`` (a key of :data:`MSI_COLUMNS` or :data:`MISC_COLUMNS`) for parameter
    set ``params``.

    >>> msi_column("drive_peak", "wada2018"), msi_column("misc_drive_peak", "inoue2025_misc")
    ('msi_drive_peak_pct__wada2018', 'misc_drive_peak__inoue2025_misc')
    """
    if quantity not in _PER_SET:
        raise ParameterError(
            describe(
                "unknown MSI quantity",
                field="quantity",
                expected=" / ".join(map(repr, _PER_SET)),
                found=repr(quantity),
            )
        )
    if not params or _SEP in params:
        raise ParameterError(
            describe(
                "invalid parameter-set name for a column",
                field="params",
                expected=f"a non-empty name without {_SEP!r}",
                found=repr(params),
            )
        )
    return f"{_PER_SET[quantity]}{_SEP}{params}"


def parse_msi_column(column: str) -> tuple[str, str] | None:
    """``(quantity, set)`` of a per-set column (MSI or MISC), or ``None`` for any other column.

    >>> parse_msi_column("msi_end_pct__wada2018_driver")
    ('run_end', 'wada2018_driver')
    >>> parse_msi_column("misc__inoue2025_misc")
    ('misc_signal', 'inoue2025_misc')
    >>> parse_msi_column("rms_head_roll_deg") is None
    True
    """
    stem, sep, params = column.partition(_SEP)
    if not sep or not params:
        return None
    for quantity, s in _PER_SET.items():
        if s == stem:
            return quantity, params
    return None


def msi_params(columns: Iterable[str], quantity: str | None = None) -> list[str]:
    """The parameter sets with MSI columns among ``columns`` (of ``quantity`` if given), in column order
    (MISC columns do not count: :func:`misc_params`).

    >>> msi_params(["run", "msi_end_pct__a", "msi_peak_pct__a", "msi_end_pct__b", "misc__c"])
    ['a', 'b']
    """
    return _sets(columns, MSI_COLUMNS, quantity)


def misc_params(columns: Iterable[str], quantity: str | None = None) -> list[str]:
    """The parameter sets with MISC columns among ``columns`` (of ``quantity`` if given), in order.

    >>> misc_params(["msi_pct__a", "misc__m", "misc_predicted__n"])
    ['m', 'n']
    """
    return _sets(columns, MISC_COLUMNS, quantity)


def _sets(columns: Iterable[str], kinds: dict[str, str], quantity: str | None) -> list[str]:
    out: list[str] = []
    for c in columns:
        parsed = parse_msi_column(str(c))
        if (
            parsed
            and parsed[0] in kinds
            and (quantity is None or parsed[0] == quantity)
            and parsed[1] not in out
        ):
            out.append(parsed[1])
    return out


# ---------------------------------------------------------------------------------------- tables
METRIC_ID_COLUMNS = ("session", "drive", "condition", "run", "role", "participant")
"""Identity of a metrics row (one per run × role)."""

_HEAD_ROLL_METRIC_COLUMNS = (
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    MEAN_HEAD_ROLL_DEG,
    CORR_LAT_ACC_HEAD_ROLL,
    XCORR_LAG_S,
    XCORR_PEAK,
    RMS_HEAD_ROLL_REL_DEG,
    RMS_HEAD_ROLL_REL_DEMEANED_DEG,
    MEAN_HEAD_ROLL_REL_DEG,
    CORR_LAT_ACC_HEAD_ROLL_REL,
)
"""The head-roll metrics (:func:`msdata.metrics.head_roll_metrics`): a run of :data:`METRIC_COLUMNS`."""

_HEAD_VIEW_COLUMNS = (HEADING_OFFSET_DEG, HEAD_COVERAGE)
"""The heading offset and the head coverage: a further run of :data:`METRIC_COLUMNS`."""

HEAD_METRIC_COLUMNS = (*_HEAD_ROLL_METRIC_COLUMNS, *_HEAD_VIEW_COLUMNS)
"""The value columns of :data:`METRIC_COLUMNS` measured on a role's head data, in that order: the
head-roll metrics (:func:`msdata.metrics.head_roll_metrics`), the heading offset and the head coverage
(NaN, coverage 0, for a run × role without head data)."""

METRIC_COLUMNS = (
    "duration_s",
    "start_s",
    "end_s",
    PEAK_COUNT,
    *_HEAD_ROLL_METRIC_COLUMNS,
    RMS_LAT_ACC_M_S2,
    LAT_FREQ_HZ,
    MSDV_Y_M_S1_5,
    MSDV_Z_M_S1_5,
    RMS_VEHICLE_ROLL_DEG,
    *_HEAD_VIEW_COLUMNS,
    HEAD_ROLL_ZERO,
    OMEGA_SOURCE,
    F_SOURCE,
    SOUND,
    UNSOUND_REASON,
)
"""Value columns of the metrics table before the MSI columns (``docs/session.md`` §5)."""

_RUN_MSI = ("run_end", "run_peak", "run_peak_time", "run_window_change")
DRIVE_MSI_QUANTITIES = ("drive_end", "drive_peak", "drive_peak_time")
"""The drive MSI quantities of an MSI set (:func:`msi_column`): end of the motion, peak, peak time."""
DRIVE_MISC_QUANTITIES = ("misc_drive_end", "misc_drive_peak", "misc_drive_peak_time")
"""The same for a MISC set."""
EXPOSURE_MSI_QUANTITIES = (
    "exposure_end",
    "exposure_peak",
    "exposure_peak_time",
    "slalom_end",
    "slalom_peak",
    "slalom_peak_time",
    "slalom_window_change",
    "slalom_share",
)
"""The exposure quantities of an MSI set (:func:`exposure_columns`)."""
EXPOSURE_MISC_QUANTITIES = ("misc_exposure_end", "misc_exposure_peak", "misc_exposure_peak_time")
"""The exposure quantities of a MISC set."""


def metric_columns(params: Sequence[str]) -> list[str]:
    """Column order of the metrics table (one row per run × role) for the parameter sets ``params``.

    >>> metric_columns(["wada2018"])[-4:]
    ['msi_end_pct__wada2018', 'msi_peak_pct__wada2018', 'msi_peak_time_s__wada2018', \
'msi_peak_window_change_pct__wada2018']
    """
    msi = [msi_column(q, p) for p in params for q in _RUN_MSI]
    return [*METRIC_ID_COLUMNS, *METRIC_COLUMNS, *msi]


DRIVE_ID_COLUMNS = ("session", "drive", "condition", "role", "participant")
"""Identity of a drives row (one per drive × role)."""

DRIVE_COLUMNS = (
    "start_s",
    "end_s",
    "duration_s",
    "rest_s",
    HEAD_COVERAGE,
    GRAVITY_M_S2,
    VEHICLE_EPOCH_NS,
    VEHICLE_END_S,
    STARTED_MOVING,
    SOUND,
    UNSOUND_REASON,
)
"""Value columns of the drives table before the MSI columns: the span the model ran over (vehicle
timeline: from the first sample with head data, normally the recording's first sample, to the last
sample with head data; ``drive_start = "first_still"`` starts at the first still period), the rest after
it, the valid fraction of the head input, the gravity used for the boundaries, the vehicle timeline's
zero (ns since the Unix epoch; before 1990 a device counter) and its last sample (s), whether the car
was moving at the span's start (``drive_started_moving``), and whether the drive is free of critical
findings (and if not, why)."""


def drive_columns(params: Sequence[str], misc: Sequence[str] = ()) -> list[str]:
    """Column order of the drives table (one row per drive × role): the MSI columns of ``params``, then
    the MISC columns of the MISC sets ``misc``.

    >>> drive_columns(["wada2018"])[-3:]
    ['msi_drive_end_pct__wada2018', 'msi_drive_peak_pct__wada2018', 'msi_drive_peak_time_s__wada2018']
    >>> drive_columns(["wada2018"], ["inoue2025_misc"])[-1]
    'misc_drive_peak_time_s__inoue2025_misc'
    """
    msi = [msi_column(q, p) for p in params for q in DRIVE_MSI_QUANTITIES]
    mis = [msi_column(q, p) for p in misc for q in DRIVE_MISC_QUANTITIES]
    return [*DRIVE_ID_COLUMNS, *DRIVE_COLUMNS, *msi, *mis]


EXPOSURE_ID_COLUMNS = ("session", "exposure", "participant", "condition", "role")
"""Identity of an exposures row (one per participant × condition × role)."""

EXPOSURE_COLUMNS = (
    "drives",
    N_DRIVES,
    "n_runs",
    "start_utc",
    RECORDING_S,
    GAP_S,
    "duration_s",
    RUN_WINDOWS_S,
    TAPER_S,
    "rest_s",
    HEAD_COVERAGE,
    GRAVITY_M_S2,
    SOUND,
    UNSOUND_REASON,
)
"""Value columns of the exposures table before the per-set columns: the recordings in time order
(comma-separated drive ids), how many, the runs; the first sample's UTC time (empty without a wall
clock); the recorded time, the time between recordings and the whole span (first sample to last, s);
the slalom time (the sum of the run windows) and the taper at each run edge; the rest after the last
recording; the valid head fraction; the gravity of the boundaries; whether every drive is free of
critical findings and if not, which (``docs/session.md`` §5.3)."""


def exposure_id(participant: str, condition: str, role: str) -> str:
    """The id of the exposure of ``participant`` in ``condition`` as ``role`` (its signals file's name).

    >>> exposure_id("P02", "hard", "driver")
    'P02-hard-driver'
    """
    return f"{participant}-{condition}-{role}"


def exposure_columns(params: Sequence[str], misc: Sequence[str] = ()) -> list[str]:
    """Column order of the exposures table for the MSI sets ``params`` and the MISC sets ``misc``.

    >>> exposure_columns(["wada2018"])[-3:]
    ['msi_slalom_peak_time_s__wada2018', 'msi_slalom_window_change_pct__wada2018', \
'msi_slalom_share__wada2018']
    """
    msi = [msi_column(q, p) for p in params for q in EXPOSURE_MSI_QUANTITIES]
    mis = [msi_column(q, p) for p in misc for q in EXPOSURE_MISC_QUANTITIES]
    return [*EXPOSURE_ID_COLUMNS, *EXPOSURE_COLUMNS, *msi, *mis]


RATING_COLUMNS = (
    "session",
    "drive",
    "condition",
    "role",
    "participant",
    "line",
    "time_s",
    "clock_time",
    T_DRIVE_S,
    "phase",
    MISC_RATING,
    "note",
)
"""Columns of the ratings table (one row per rating) before the ``misc_predicted__<set>`` columns:
identity; ``line`` in the ratings file; ``time_s`` on the vehicle timeline (from ``time_s`` or converted
from ``clock_time``, which is kept as written); ``t_drive_s`` since the start of the drive's model (its
first still sample, the drives table's ``start_s``); ``phase``: ``"motion"`` (within the span the model
ran over), ``"rest"`` (after it, in the simulated rest), ``"before"`` (before the model's start:
no prediction); ``misc_rating`` the rating (0–10) and its ``note``. After a personal fit
(``msdata run`` with ``fit_misc``) also ``misc_personal`` (the participant's fitted model) and
``misc_personal_loo`` (the fit without this drive: leave-one-drive-out)."""


def rating_columns(misc: Sequence[str]) -> list[str]:
    """Column order of the ratings table for the MISC sets ``misc``.

    >>> rating_columns(["inoue2025_misc"])[-2:]
    ['note', 'misc_predicted__inoue2025_misc']
    """
    return [*RATING_COLUMNS, *(msi_column("misc_at_rating", p) for p in misc)]


MISC_FIT_ID_COLUMNS = (
    "session",
    "participant",
    "role",
    "condition",
    "drives",
    N_DRIVES,
    N_RATINGS,
    "params",
    "free",
    "success",
    RMSE_MISC,
    LOO_RMSE_MISC,
)
"""Identity and summary of a personal MISC fit (one row per participant, or participant × role):
``role`` ``"driver"`` / ``"passenger"`` (a fit of that role's drives) or ``"all"``, ``condition`` ``"all"``
(a fit spans the conditions), the drives used (comma-separated) and how many, the ratings used, the
start set, the free parameters, whether the optimisation converged, the RMSE of the fitted model against
the ratings and the leave-one-drive-out RMSE (MISC points)."""


def misc_fit_columns(fields: Sequence[str]) -> list[str]:
    """Column order of the personal-fit table for the MISC set fields ``fields`` (units in their names,
    :data:`msdata.svc.MISC_PARAMETER_FIELDS`): every field's value (the fitted set, complete), then the
    95 % interval of each (``<field>_ci_low``, ``<field>_ci_high``; NaN when not free), and ``ci_open``
    (the interval ends at a bound, e.g. ``"K:high"``).

    >>> misc_fit_columns(["b_m_s2", "K"])[-7:]
    ['b_m_s2', 'K', 'b_m_s2_ci_low', 'b_m_s2_ci_high', 'K_ci_low', 'K_ci_high', 'ci_open']
    """
    ci = [f"{f}_{end}" for f in fields for end in ("ci_low", "ci_high")]
    return [*MISC_FIT_ID_COLUMNS, *fields, *ci, CI_OPEN]


SIGNAL_COLUMNS = (
    "t_s",
    T_RUN_S,
    VEHICLE_ACC_X_M_S2,
    VEHICLE_ACC_Y_M_S2,
    VEHICLE_ACC_Z_M_S2,
    VEHICLE_ROLL_DEG,
    HEAD_ROLL_DEG,
    HEAD_ROLL_REL_DEG,
    HEAD_OMEGA_X_RAD_S,
    HEAD_OMEGA_Y_RAD_S,
    HEAD_OMEGA_Z_RAD_S,
    HEAD_F_X_M_S2,
    HEAD_F_Y_M_S2,
    HEAD_F_Z_M_S2,
    HEAD_G_X_M_S2,
    HEAD_G_Y_M_S2,
    HEAD_G_Z_M_S2,
    HEAD_VALID,
)
"""Columns of a run's signals file before the ``msi_pct__<set>`` columns. Vehicle axes for
``vehicle_acc_*`` (specific force); head axes (x fwd, y left, z up) for the model input: ``head_omega_*``
(ω), ``head_f_*`` (specific force f) and ``head_g_*`` (gravity, upward, in head axes: g_x, g_y, g_z),
with masked samples bridged linearly exactly as fed to the model (``head_valid`` False there). Roll in
degrees, > 0 right side down; ``head_roll_deg`` w.r.t. the earth vertical, ``head_roll_rel_deg`` relative
to the vehicle. ``t_s`` on the vehicle timeline, ``t_run_s`` from the run's (or drive's) first sample.
A drive's signals file has the same columns plus ``phase`` (``"motion"`` rows at the grid rate, then
``"rest"`` rows every second of the rest, where only the MSI columns are filled)."""

VEHICLE_ACC_COLUMNS = (VEHICLE_ACC_X_M_S2, VEHICLE_ACC_Y_M_S2, VEHICLE_ACC_Z_M_S2)
"""The vehicle specific-force columns of a signals file (vehicle axes x, y, z; m/s²)."""

HEAD_INPUT_COLUMNS = {
    "omega": (HEAD_OMEGA_X_RAD_S, HEAD_OMEGA_Y_RAD_S, HEAD_OMEGA_Z_RAD_S),
    "f": (HEAD_F_X_M_S2, HEAD_F_Y_M_S2, HEAD_F_Z_M_S2),
    "g": (HEAD_G_X_M_S2, HEAD_G_Y_M_S2, HEAD_G_Z_M_S2),
}
"""The model input columns of a signals file (head axes): ω (rad/s), f and gravity g (m/s²)."""

EXPOSURE_SIGNAL_COLUMNS = (
    T_EXPOSURE_S,
    "phase",
    "drive",
    "t_s",
    *HEAD_INPUT_COLUMNS["omega"],
    *HEAD_INPUT_COLUMNS["f"],
    *HEAD_INPUT_COLUMNS["g"],
    HEAD_VALID,
    SLALOM_WEIGHT,
    HEAD_G_SLALOM_X_M_S2,
    HEAD_G_SLALOM_Y_M_S2,
    HEAD_G_SLALOM_Z_M_S2,
)
"""Columns of an exposure's signals file before the ``msi_pct__<set>``, ``msi_slalom_pct__<set>`` and
``misc__<set>`` columns: ``t_exposure_s`` (s since the exposure's first sample, on the model's uniform
grid), ``phase`` (``"recording"``, ``"gap"``: the time between two recordings, at rest;
``"rest"``: after the last recording, one row per second, only the outputs filled), ``drive`` and
``t_s`` (the recording and its vehicle timeline; empty / NaN in gaps and the rest), the model input ω,
f, g (head axes), ``head_valid``, and the slalom input's weight w (1 inside the runs, 0 outside, a
raised-cosine taper at each run edge) and gravity g_slalom: the slalom model runs on ω_s = w·ω and
f_s = g_slalom + w·(f − g) (``docs/session.md`` §5.3)."""

OVERVIEW_COLUMNS = (
    "t_s",
    VEHICLE_ACC_Y_M_S2,
    VEHICLE_YAW_RATE_DEG_S,
    VEHICLE_SPEED_M_S,
    VEHICLE_ROLL_DEG,
)
"""Columns of a drive overview (``msdata plot``, :func:`msdata.pipeline.overview.overview_drive`), one
row per grid sample: ``t_s`` (vehicle timeline), a_y and the yaw rate (about +z, > 0 turning left) in
vehicle axes, the speed (NaN when the stream has none), the vehicle roll (> 0 right side down); then
:func:`overview_head_roll_column` per role with a head orientation."""


def overview_head_roll_column(role: str) -> str:
    """The head roll (earth vertical, degrees, > 0 right side down) of ``role`` in a drive overview.

    >>> overview_head_roll_column("driver")
    'head_roll_driver_deg'
    """
    return f"head_roll_{role}_deg"


RUN_COLUMNS = (
    "run",
    "start_s",
    "end_s",
    "duration_s",
    "method",
    PEAK_COUNT,
    DOMINANT_FREQ_HZ,
    RMS_LAT_ACC_M_S2,
)
"""Columns of a drive's runs table (one row per run, vehicle timeline)."""

ALIGNMENT_COLUMNS = (
    "session",
    "drive",
    "stream",
    "sensor",
    "file",
    "method",
    "offset_s",
    DRIFT_PPM,
    INITIAL_OFFSET_S,
    "signal",
    QUALITY,
    N_WINDOWS,
    DRIFT_SE_PPM,
    OK,
    MOUNT_ROLL_DEG,
    MOUNT_PITCH_DEG,
    MOUNT_YAW_DEG,
    "mounting",
    MOUNT_STILLS,
    MOUNT_SPREAD_DEG,
    MOUNT_SOURCE,
    MOUNT_RESIDUAL_DEG,
    HEADING_OFFSET_MEAN_DEG,
    HEADING_OFFSET_RANGE_DEG,
)
"""Columns of the alignment table (one row per drive × stream, plus one per further source of a role,
``vehicle_imu#2`` ...: its clock onto the first source): clock mapping, mounting (Z-Y-X angles of
``body_from_sensor``; how many still periods it came from and their largest disagreement, where its tilt
came from — ``stills``, ``drive`` or ``calibration`` — and the angle between the still periods' and the
drive's gravity direction), and the head-vs-vehicle heading offset."""

FINDING_COLUMNS = ("severity", "code", "message", "count", "source", "drive", "stream", "run", "role")
"""Columns of ``findings.csv`` (the fields of :class:`msdata.Finding`)."""


# ---------------------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class OutputLayout:
    """Where ``msdata run`` writes what, below ``root`` (the ``--out`` folder).

    >>> OutputLayout(Path("out")).run_signals("P01-mild", 2, "driver").as_posix()
    'out/signals/P01-mild/run2_driver.parquet'
    """

    root: Path

    def table(self, stem: str, suffix: str = ".csv") -> Path:
        """``<root>/<stem><suffix>`` for the tables ``metrics``, ``drives``, ``stats``, ``findings``,
        ``alignment``."""
        return self.root / f"{stem}{suffix}"

    @property
    def provenance(self) -> Path:
        """``provenance.json``: versions, command line, configuration, input hashes (written last)."""
        return self.root / "provenance.json"

    @property
    def stats_text(self) -> Path:
        """``stats.txt``: the statistics in the paper's words."""
        return self.root / "stats.txt"

    @property
    def cache(self) -> Path:
        """The drive cache folder."""
        return self.root / ".cache"

    @property
    def reports(self) -> Path:
        """The PDF reports folder."""
        return self.root / "reports"

    @property
    def folders(self) -> tuple[Path, ...]:
        """The folders msdata writes into (created when missing)."""
        signals = self.root / "signals"
        return (self.cache, self.reports, signals, signals / "exposures")

    def report(self, participant: str | None) -> Path:
        """``reports/<participant>.pdf``, or ``reports/group.pdf`` for ``None``."""
        return self.reports / f"{participant or 'group'}.pdf"

    def run_signals(self, drive: str, run: int, role: str) -> Path:
        """``signals/<drive>/run<k>_<role>.parquet``: one run's model input and MSI."""
        return self.root / "signals" / drive / f"run{int(run)}_{role}.parquet"

    def drive_signals(self, drive: str, role: str) -> Path:
        """``signals/<drive>/drive_<role>.parquet``: the whole drive's model input and MSI."""
        return self.root / "signals" / drive / f"drive_{role}.parquet"

    def exposure_signals(self, exposure: str) -> Path:
        """``signals/exposures/<exposure>.parquet``: an exposure's chained model input, its drive and
        slalom MSI (:func:`exposure_id`)."""
        return self.root / "signals" / "exposures" / f"{exposure}.parquet"

    @property
    def misc_courses(self) -> Path:
        """``misc_courses.parquet``: the personal models' MISC time courses per drive × role."""
        return self.table("misc_courses", ".parquet")
