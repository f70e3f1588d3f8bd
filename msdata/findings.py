"""The registry of finding codes: every code msdata raises, defined once.

Each member of :class:`Code` is the code's string (``Code.GAP == "gap"``), its default severity, its
meaning (one sentence) and the section of the docs that explains it. The stages create their findings
through it (``Code.GAP_MASKED.finding(msg, count, source)``), so that a code is spelled in one place;
:mod:`msdata.pipeline.grade` then grades them for the drive's context. A stage that grades a code by what
it sees passes ``severity=`` and may only choose among the code's ``severities``.

The table of docs/session.md §7 is :func:`doc_table` (a test keeps the two equal), and a contract test
fails on a code spelled as a bare string anywhere else in the package.

A :class:`~msdata.errors.Finding` keeps its code as a plain ``str``: what a run writes is unchanged, and a
reader plugin may still raise codes of its own.
"""

from __future__ import annotations

from dataclasses import replace
from enum import StrEnum

from msdata.errors import SEVERITIES, Finding, ParameterError, Severity, describe

__all__ = ["Code", "doc_table"]

_S1_4 = "docs/session.md §1.4"
_S1_8 = "docs/session.md §1.8"
_S1_10 = "docs/session.md §1.10"
_S2 = "docs/session.md §2"
_S3 = "docs/session.md §3"
_S4 = "docs/session.md §4"
_S5_1 = "docs/session.md §5.1"
_S5_2 = "docs/session.md §5.2"
_S5_3 = "docs/session.md §5.3"
_S5_5 = "docs/session.md §5.5"
_S5_6 = "docs/session.md §5.6"
_S5_7 = "docs/session.md §5.7"
_S7 = "docs/session.md §7"
_S8 = "docs/session.md §8"
_READERS = "docs/importers.md: Conventions shared by every reader"
_SIGNED_RANK = "docs/stats.md: Columns"
_SOUND = "docs/stats.md: Sound inputs only"
_SESSION_STATS = "docs/stats.md: What `msdata run` computes"
_DOSES = "docs/svc.md: Doses of ISO 2631-1"


class Code(StrEnum):
    """A finding code: the string written in findings.csv, with its default ``severity``, the other
    ``severities`` a stage may give it by what it sees, its ``meaning`` and its ``doc`` section."""

    severity: Severity
    severities: tuple[Severity, ...]
    meaning: str
    doc: str

    def __new__(cls, value: str, severity: Severity, meaning: str, doc: str, *also: Severity) -> Code:
        obj = str.__new__(cls, value)
        obj._value_ = value
        obj.severity = severity
        obj.severities = (severity, *also)
        obj.meaning = meaning
        obj.doc = doc
        return obj

    def finding(
        self,
        message: str,
        count: int | None = None,
        source: str | None = None,
        *,
        severity: Severity | None = None,
        drive: str | None = None,
        stream: str | None = None,
        run: int | None = None,
        role: str | None = None,
    ) -> Finding:
        """A :class:`~msdata.errors.Finding` of this code, of its default severity unless the stage
        grades it (``severity``, one of :attr:`severities`)."""
        sev = self.severity if severity is None else severity
        if sev not in self.severities:
            raise ParameterError(
                describe(
                    f"severity not registered for the finding code {self.value!r}",
                    expected=" / ".join(self.severities),
                    found=repr(sev),
                    fix="register it in msdata.findings",
                )
            )
        return Finding(sev, self.value, message, count, source, drive, stream, run, role)

    def instead_of(self, finding: Finding, message: str) -> Finding:
        """``finding`` recoded as this code (its default severity; count, source and context kept)."""
        return replace(finding, severity=self.severity, code=self.value, message=message)

    # -- the readers (msdata.io) and build_stream (msdata.stream) ------------------------------------
    LOST_PACKETS = ("lost_packets", "warning", "Xsens PacketCounter jumps: packets were lost.", _READERS)
    DUPLICATE_PACKETS = ("duplicate_packets", "warning", "Rows repeat the previous PacketCounter.", _READERS)
    COUNTER_BACKWARDS = ("counter_backwards", "warning", "The PacketCounter steps backwards.", _READERS)
    RATE_OVERRIDE = (
        "rate_override",
        "info",
        "The rate_hz option differs from the header's Update Rate (the option wins).",
        _READERS,
    )
    TIMES_FROM_ROWS = (
        "times_from_rows",
        "info",
        "No counter or clock column: times assume no lost rows.",
        _READERS,
    )
    NOT_PROVIDED = (
        "not_provided",
        "warning",
        "ROS covariance[0] = -1 in some messages: those samples are NaN.",
        _READERS,
    )
    ORIENTATION_CONSTANT = (
        "orientation_constant",
        "warning",
        "The ROS orientation is the identity with zero covariance in every message.",
        _READERS,
    )
    FRAME_ID_CHANGES = (
        "frame_id_changes",
        "warning",
        "A topic's messages carry several frame ids.",
        _READERS,
    )
    UNDECODABLE_CHANNEL = (
        "undecodable_channel",
        "info",
        "A bag/MCAP channel could not be decoded and was skipped.",
        _READERS,
    )
    SKIPPED_CHANNELS = ("skipped_channels", "info", "MCAP channels that are not sensor_msgs/Imu.", _READERS)
    TRUNCATED = (
        "truncated",
        "warning",
        "The MCAP file is cut short: the complete chunks were read.",
        _READERS,
    )
    NO_SUMMARY = (
        "no_summary",
        "info",
        "The MCAP summary is unreadable: the file was read linearly.",
        _READERS,
    )
    TRUNCATED_ROW = (
        "truncated_row",
        "warning",
        "A text export ends in the middle of a row: that row is left out.",
        _READERS,
    )
    CLOCK_JUMP = (
        "clock_jump",
        "warning",
        "Xsens SampleTimeFine jumps while PacketCounter is continuous: times repaired from the counter.",
        _READERS,
    )
    ORIENTATION_FALLBACK = (
        "orientation_fallback",
        "info",
        "Xsens rows without a quaternion take the same row's Mat, else Roll/Pitch/Yaw.",
        _READERS,
    )
    IMPOSSIBLE_VALUES = (
        "impossible_values",
        "warning",
        "Infinite or physically impossible values were masked (NaN).",
        _READERS,
    )
    DUPLICATE_TIMES = (
        "duplicate_times",
        "warning",
        "Samples repeat the previous time stamp (critical when more than 5 % of the samples are lost).",
        _READERS,
        "critical",
    )
    TIME_COLUMNS_DISAGREE = (
        "time_columns_disagree",
        "warning",
        "A coarse date-time and the fine elapsed column combined with it drift apart.",
        _READERS,
    )
    TIME_ZONE_ASSUMED = (
        "time_zone_assumed",
        "warning",
        "Date-times without a zone were read as UTC.",
        _READERS,
    )
    ROTATION_RATE_SOURCE = (
        "rotation_rate_source",
        "info",
        "Which angular-velocity columns a stream with a fallback read.",
        _READERS,
    )
    AXIS_NOT_RECORDED = (
        "axis_not_recorded",
        "info",
        "An axis is given as a blank column (NaN throughout).",
        _READERS,
    )
    NAN_TIMES = ("nan_times", "warning", "Rows without a valid time were dropped.", _READERS)
    NAN_ROWS = ("nan_rows", "warning", "Rows without any value were dropped.", _READERS)
    NAN_VALUES = ("nan_values", "warning", "Samples have missing (NaN) values (kept).", _READERS)
    NO_ORIENTATION = (
        "no_orientation",
        "warning",
        "Samples have an all-zero quaternion (no orientation).",
        _READERS,
    )
    QUAT_NOT_UNIT = (
        "quat_not_unit",
        "info",
        "Quaternions more than 1e-3 off unit length were normalised.",
        _READERS,
    )
    UNSORTED_TIMES = ("unsorted_times", "warning", "Times step backwards: samples sorted by time.", _READERS)
    GAP = ("gap", "warning", "Sample intervals longer than 1.5 times the sample interval.", _READERS)
    IRREGULAR_RATE = (
        "irregular_rate",
        "info",
        "Sample intervals vary by more than 10 % around the median.",
        _READERS,
    )
    RATE_MISMATCH = (
        "rate_mismatch",
        "warning",
        "The measured rate differs from the stated rate_hz by more than 2 %.",
        _READERS,
    )
    # -- stage 1, load (msdata.pipeline.load, sources) ---------------------------------------------
    FILE_UNREADABLE = ("file_unreadable", "critical", "A recording file of the drive could not be read.", _S7)
    IMPLAUSIBLE_VALUES = (
        "implausible_values",
        "warning",
        "Values impossible for the sensor's kind in a car ride were masked.",
        _READERS,
    )
    SENSOR_FROZEN = (
        "sensor_frozen",
        "warning",
        "A head sensor's values repeat unchanged for 10 s or more: masked.",
        _READERS,
    )
    TIME_ZONE_REQUIRED = (
        "time_zone_required",
        "critical",
        "Zone-less date-times in a drive where another source has absolute times: a timezone is required.",
        _READERS,
    )
    EARTH_AXES_NOT_ROTATED = (
        "earth_axes_not_rotated",
        "critical",
        "Earth-axis acc/gyr without orientation or GNSS course: only the vertical is known.",
        _S1_4,
    )
    ORIENTATION_ESTIMATED = (
        "orientation_estimated",
        "info",
        "A stream without orientation got one estimated from its accelerometer and gyroscope (an AHRS).",
        "docs/importers.md: Orientation from acc + gyro",
    )
    HEADING_ESTIMATED = (
        "heading_estimated",
        "info",
        "Earth-axis vectors rotated into a level car's axes along a heading estimated from the data.",
        "docs/importers.md: Phone loggers and CAN exports",
        "warning",
    )
    SOURCE_QUANTITY_UNUSED = (
        "source_quantity_unused",
        "info",
        "A quantity of a source is not used: another source provides it.",
        _S1_10,
    )
    # -- stage 2, clocks (msdata.align, msdata.pipeline.clocks) ------------------------------------
    DRIVE_NOT_ANALYSED = (
        "drive_not_analysed",
        "critical",
        "The vehicle IMU could not be read or aligned: no analysis.",
        _S7,
    )
    STREAM_NOT_ALIGNED = (
        "stream_not_aligned",
        "critical",
        "A stream could not be put on the vehicle timeline.",
        _S7,
    )
    CLOCK_SIGNAL = ("clock_signal", "info", "Which signal the clock offset was estimated from.", _S2)
    CLOCK_AMBIGUOUS = (
        "clock_ambiguous",
        "warning",
        "Two clock offsets fit almost equally (periodic motion).",
        _S2,
    )
    CLOCK_SIGN_INVERTED = (
        "clock_sign_inverted",
        "warning",
        "The stream's signal correlates with the vehicle's with the opposite sign (info where the mounting "
        "estimate sets the axes).",
        _S2,
        "info",
    )
    CLOCK_NO_OVERLAP = (
        "clock_no_overlap",
        "error",
        "Nothing to cross-correlate: the starting guess of the clock offset is kept.",
        _S7,
    )
    CLOCK_LAG_AT_EDGE = (
        "clock_lag_at_edge",
        "warning",
        "The clock estimate lies at the edge of the search range.",
        _S2,
    )
    CLOCK_POOR = (
        "clock_poor",
        "warning",
        "The clock estimate's peak correlation is below min_quality (an error below half of it: the "
        "starting guess is kept).",
        _S2,
        "error",
    )
    CLOCK_DRIFT_NOT_FITTED = (
        "clock_drift_not_fitted",
        "warning",
        "Too few well-correlated windows to fit a clock drift.",
        _S2,
    )
    GAP_INTERPOLATED = (
        "gap_interpolated",
        "info",
        "Gaps up to max_gap_s were bridged by interpolation.",
        _S2,
    )
    GAP_MASKED = ("gap_masked", "warning", "Gaps longer than max_gap_s were masked (NaN).", _S2)
    PARTIAL_COVERAGE = (
        "partial_coverage",
        "info",
        "The stream covers only part of the vehicle timeline.",
        _S2,
    )
    # -- stage 3, mountings and frames (msdata.frames, msdata.pipeline.mountings/frames) ------------
    MOUNTING_NOT_APPLIED = (
        "mounting_not_applied",
        "info",
        "A stream already in vehicle axes: the manifest's mounting does not apply.",
        _S7,
    )
    STILL_MISSING = (
        "still_missing",
        "error",
        "No still period (or no acc or orientation) to estimate the mounting from: identity used.",
        _S4,
    )
    STILL_MOVING = (
        "still_moving",
        "warning",
        "The sensor moved during the declared or every still period.",
        _S4,
    )
    STILL_REJECTED = ("still_rejected", "info", "A still period was left out of the mounting estimate.", _S4)
    MOUNTING_STILLS_DISAGREE = (
        "mounting_stills_disagree",
        "warning",
        "The still periods give different mounting tilts.",
        _S4,
    )
    MOUNTING_FROM_DRIVE = (
        "mounting_from_drive",
        "warning",
        "The mounting tilt was estimated from the drive, not from stills.",
        _S4,
    )
    MOUNTING_ROAD_TILT = (
        "mounting_road_tilt",
        "warning",
        "The mounting tilt may include the road's slope.",
        _S4,
    )
    MOUNTING_YAW = (
        "mounting_yaw",
        "warning",
        "The mounting yaw could not be estimated: 0 used (info for an orientation-only sensor).",
        _S4,
        "info",
    )
    VEHICLE_ORIENTATION = (
        "vehicle_orientation",
        "warning",
        "The vehicle IMU has no usable orientation: the vehicle is taken as level (info without a yaw rate).",
        _S4,
        "info",
    )
    HEADING_OFFSET = (
        "heading_offset",
        "info",
        "The heading offset between a head sensor and the vehicle IMU.",
        _S4,
    )
    VEHICLE_FRAMES_FAILED = (
        "vehicle_frames_failed",
        "critical",
        "The vehicle frames could not be computed: no analysis.",
        _S7,
    )
    NO_HEAD_ORIENTATION = (
        "no_head_orientation",
        "error",
        "No head orientation stream for a role: its head metrics are empty.",
        _S7,
    )
    GIA_FALLBACK = (
        "gia_fallback",
        "warning",
        "With gia_source 'head_acc' but no usable head accelerometer, the vehicle's is used for the role.",
        _S7,
    )
    HEAD_FRAMES_FAILED = (
        "head_frames_failed",
        "critical",
        "The head frames of a role could not be computed.",
        _S7,
    )
    FRAMES_FAILED = (
        "frames_failed",
        "warning",
        "The frames of a drive's overview (msdata plot) could not be computed.",
        _S7,
    )
    NONSTANDARD_AXIS = (
        "nonstandard_axis",
        "warning",
        "K_m applied to a horizontal axis, which ISO 2631-1 does not relate to MSI.",
        _DOSES,
    )
    # -- stage 4, runs (msdata.segment, msdata.pipeline.runs) ---------------------------------------
    WINDOW_ORIGIN = (
        "window_origin",
        "info",
        "Run windows given relative to an origin were shifted by it.",
        _S7,
    )
    WINDOW_ORIGIN_UNKNOWN = (
        "window_origin_unknown",
        "critical",
        "The origin of the run windows is unknown: no run placed.",
        _S1_8,
    )
    RUNS_DETECTED = ("runs_detected", "info", "The runs found in the recording.", _S3)
    RUNS_EXTRA = (
        "runs_extra",
        "warning",
        "More runs detected than the manifest lists: the strongest kept.",
        _S3,
    )
    RUNS_MISSING = (
        "runs_missing",
        "error",
        "Fewer runs detected than the manifest lists (critical when there is no vehicle data).",
        _S3,
        "critical",
    )
    WINDOW_OUTSIDE_DATA = (
        "window_outside_data",
        "critical",
        "A run window lies outside the vehicle data.",
        _S3,
    )
    WINDOW_CLIPPED = ("window_clipped", "warning", "A run window was clipped to the data.", _S3)
    WINDOW_NO_SLALOM = (
        "window_no_slalom",
        "warning",
        "A run window has no lateral-acceleration peak above the threshold (info when its label names "
        "no slalom).",
        _S3,
        "info",
    )
    RUN_AT_RECORDING_END = (
        "run_at_recording_end",
        "warning",
        "A detected run reaches the end of the recording, which may stop inside it.",
        _S3,
    )
    RUN_NOT_FOUND = ("run_not_found", "critical", "A run is not in the recording.", _S3)
    # -- stages 5-7, metrics and model (msdata.pipeline.run_metrics, model) --------------------------
    SIGNAL_MISSING = (
        "signal_missing",
        "critical",
        "A signal a metric needs is NaN throughout the drive or a run (info where the vehicle IMU does "
        "not record it).",
        _S1_10,
        "info",
    )
    HEAD_COVERAGE = (
        "head_coverage",
        "error",
        "Too little of a run or drive has valid head data: its head metrics are left empty (info where "
        "the vehicle IMU does not record what a rigid head needs).",
        _S5_1,
        "info",
    )
    CORRELATION_UNDEFINED = (
        "correlation_undefined",
        "warning",
        "A head-roll correlation is undefined: head roll or a_y is constant over the run.",
        _S5_1,
    )
    XCORR_LOBES_AMBIGUOUS = (
        "xcorr_lobes_ambiguous",
        "info",
        "Two cross-correlation lobes of opposite sign are almost equally strong.",
        _S5_1,
    )
    XCORR_LOBE_OUTSIDE_RANGE = (
        "xcorr_lobe_outside_range",
        "info",
        "The strongest cross-correlation lobe lies outside the lag search range.",
        _S5_1,
    )
    MSI_WINDOW_SENSITIVE = (
        "msi_window_sensitive",
        "warning",
        "The run's MSI peak depends on the run window (info when the statistics use the drive MSI).",
        _S5_1,
        "info",
    )
    SVC_INPUT_FILLED = (
        "svc_input_filled",
        "info",
        "Masked samples of the SVC model input were interpolated linearly.",
        _S5_3,
    )
    DRIVE_STARTED_MOVING = (
        "drive_started_moving",
        "warning",
        "The recording starts while the car moves: the drive MSI misses the motion before it.",
        _S5_2,
    )
    # -- ratings, exposures, personal models (msdata.pipeline.ratings, exposures, personal) ----------
    RATING_CLOCK_UNUSABLE = (
        "rating_clock_unusable",
        "error",
        "Ratings given as clock times, but the vehicle IMU has no wall clock.",
        _S5_5,
    )
    RATING_OUTSIDE_RECORDING = (
        "rating_outside_recording",
        "error",
        "Ratings outside the recording and its rest.",
        _S5_5,
    )
    RATING_BEFORE_MODEL_START = (
        "rating_before_model_start",
        "warning",
        "Ratings before the model's start (no prediction).",
        _S5_5,
    )
    MISC_FIT_SKIPPED = (
        "misc_fit_skipped",
        "warning",
        "No personal MISC model (no ratings, or the fit failed).",
        _S5_6,
    )
    MISC_FIT_NOT_CONVERGED = (
        "misc_fit_not_converged",
        "warning",
        "A personal MISC fit did not converge.",
        _S5_6,
    )
    EXPOSURE_ORDER_UNKNOWN = (
        "exposure_order_unknown",
        "error",
        "An exposure's recordings cannot be put in time order: its MSI is left empty.",
        _S5_7,
    )
    EXPOSURE_RECORDINGS_OVERLAP = (
        "exposure_recordings_overlap",
        "error",
        "An exposure's recordings overlap in time: its MSI is left empty.",
        _S5_7,
    )
    EXPOSURE_INCOMPLETE = (
        "exposure_incomplete",
        "error",
        "A drive of an exposure has no drive model: its MSI is left empty (info when the recordings "
        "cannot give one: the vehicle IMU records no such data).",
        _S5_7,
        "info",
    )
    EXPOSURE_CHAINED = (
        "exposure_chained",
        "info",
        "An exposure chains several recordings in time, at rest between them.",
        _S5_7,
    )
    # -- statistics (msdata.stats) -----------------------------------------------------------------
    ZERO_DIFFERENCES = ("zero_differences", "info", "Pairs with a zero difference.", _SIGNED_RANK)
    EXACT_AND_NORMAL_DISAGREE = (
        "exact_and_normal_disagree",
        "warning",
        "The normal-approximation and exact p fall on opposite sides of alpha.",
        _SIGNED_RANK,
    )
    NAN_PAIRS_DROPPED = ("nan_pairs_dropped", "warning", "Pairs with a NaN value were dropped.", _SIGNED_RANK)
    UNPAIRED_DROPPED = ("unpaired_dropped", "warning", "Unpaired observations were dropped.", _SIGNED_RANK)
    UNSOUND_INCLUDED = (
        "unsound_included",
        "warning",
        "Unsound pairs were included (include_unsound).",
        _SOUND,
    )
    UNSOUND_DROPPED = ("unsound_dropped", "info", "Unsound pairs were dropped.", _SOUND)
    NO_VALID_RUNS = ("no_valid_runs", "warning", "Pairs without a valid run were dropped.", _SIGNED_RANK)
    COMPARISON_SKIPPED = (
        "comparison_skipped",
        "warning",
        "A comparison was not computed (info when it does not apply: a one-role or one-participant session).",
        _SESSION_STATS,
        "info",
    )
    NO_STATISTICS = ("no_statistics", "error", "No metrics rows: no statistics computed.", _S7)
    # -- msdata run (msdata.runner, msdata.cache) ---------------------------------------------------
    CACHE_ENTRY_REJECTED = (
        "cache_entry_rejected",
        "info",
        "A cache entry was unusable: the drive is analysed again.",
        _S8,
    )
    WORKER_DIED = ("worker_died", "warning", "A worker process died: the drive was analysed again.", _S8)
    DRIVE_FAILED = ("drive_failed", "critical", "A drive's analysis failed.", _S8)
    INPUT_CHANGED = (
        "input_changed",
        "critical",
        "An input file changed while its drive was analysed: its numbers are unsound.",
        _S8,
    )
    NO_RUNS = ("no_runs", "critical", "No run could be analysed: no statistics.", _S7)
    STATISTICS_FAILED = (
        "statistics_failed",
        "critical",
        "The statistics could not be computed.",
        _SESSION_STATS,
    )
    REPORT_FAILED = ("report_failed", "critical", "A report could not be written.", _S7)


def _check() -> None:
    """Every member's severities are severities and its meaning one sentence (at import: a registry
    error is a bug of msdata, caught by any test)."""
    for code in Code:
        bad = [s for s in code.severities if s not in SEVERITIES]
        if bad or not code.meaning.endswith(".") or not code.doc.startswith("docs/"):
            raise ParameterError(describe("bad finding-code registration", field=code.value, found=repr(bad)))


_check()


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _where(doc: str) -> str:
    """A doc section as written in docs/session.md: ``§2`` for its own, ``importers.md: ...`` for others."""
    if doc == _S7:
        return "this table"
    return doc.removeprefix("docs/session.md ").removeprefix("docs/")


def doc_table() -> str:
    """The Markdown table of every code, in the registry's order (docs/session.md §7): the code, its
    default severity (then the others a stage may give it), its meaning and where it is explained."""
    lines = ["| code | severity | meaning | explained in |", "|---|---|---|---|"]
    for code in Code:
        sev = " / ".join(code.severities)
        lines.append(f"| `{code.value}` | {sev} | {_cell(code.meaning)} | {_cell(_where(code.doc))} |")
    return "\n".join(lines) + "\n"
