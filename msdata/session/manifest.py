"""Reading ``session.toml``: :func:`load_session` parses the TOML, :func:`parse_manifest` validates it
section by section (``[session]``, ``[analysis]``, ``[[sensors]]``, ``[[participants]]``,
``[[drives]]``, then the checks across drives) and raises one :class:`msdata.errors.ManifestError`
listing every problem, or returns the :class:`~msdata.session.model.Session`."""

from __future__ import annotations

import datetime as _dt
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from msdata.errors import ManifestError, describe
from msdata.schema import STATISTIC_MSI_ALIASES
from msdata.session.checker import _Checker, _Known
from msdata.session.drives import (
    _check_after,
    _check_duplicate_runs,
    _check_one_recording_per_role,
    _parse_drives,
)
from msdata.session.model import (
    FIT_MISC_BY,
    HEAD_ROLL_RMS,
    MSI_QUANTITIES,
    ROLES,
    XCORR_QUARTER_PERIOD,
    AnalysisDefaults,
    DriveSpec,
    Participant,
    Session,
)
from msdata.session.sensors import _parse_sensors
from msdata.session.wording import _hint, _show

MANIFEST_NAME = "session.toml"

_TOP_KEYS = ["schema", "session", "analysis", "sensors", "participants", "drives"]

_SESSION_KEYS = ["name", "date", "description", "metadata", "recordings"]

_ANALYSIS_KEYS = [
    "rate_hz",
    "max_gap_s",
    "params",
    "gia_source",
    "head_roll_rms",
    "msi_quantity",
    "xcorr_max_lag_s",
    "heading_window_s",
    "msi_rest_s",
    "misc_params",
    "fit_misc",
    "fit_misc_by",
    "fit_misc_free",
    "fit_misc_bounds",
    "drive_start",
    "slalom_taper_s",
    "stats_unsound",
    "role_pairing",
]


def load_session(path: str | Path) -> Session:
    """Read and validate a session manifest; every problem is reported at once.

    Parameters
    ----------
    path
        The ``session.toml`` file or the session folder holding it.

    Returns
    -------
    Session
        The validated session with absolute paths.

    Raises
    ------
    ManifestError
        When the manifest is missing, is not valid TOML, or has any problem (all listed in
        ``.problems``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "session.toml").write_text('[session]\\nname = "x"\\n')
    >>> try:
    ...     load_session(d)
    ... except ManifestError as err:
    ...     print(len(err.problems) >= 3)
    True
    """
    p = Path(path)
    if p.is_dir():
        p = p / MANIFEST_NAME
    if not p.is_file():
        raise ManifestError(
            describe(
                "session manifest not found",
                file=p,
                expected=f"a {MANIFEST_NAME} file (or a folder holding one)",
                found="no such file",
            )
        )
    data = _read_toml(p)
    return parse_manifest(data, p.parent, path=p)


def _read_toml(p: Path) -> Any:
    """The TOML document of the manifest ``p`` (a :class:`ManifestError` when it is not UTF-8 text, not
    TOML, nested too deep or cannot be read)."""
    from msdata.io import TomlTooDeepError, toml_loads

    try:
        return toml_loads(p.read_bytes().decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, TomlTooDeepError) as err:
        from msdata.io import RESAVE_UTF8, utf16_text

        wide = utf16_text(p.read_bytes()[:4096])
        if wide is not None or isinstance(err, UnicodeDecodeError):
            raise ManifestError(
                describe(
                    "session manifest is not UTF-8 text",
                    file=p,
                    expected="UTF-8 TOML",
                    found=wide or f"bytes that are not UTF-8 ({err})",
                    fix=RESAVE_UTF8,
                )
            ) from err
        raise ManifestError(
            describe("session manifest is not valid TOML", file=p, expected="TOML 1.0", found=str(err))
        ) from err
    except OSError as err:
        raise ManifestError(
            describe("cannot read the session manifest", file=p, found=err.strerror or str(err))
        ) from err


def parse_manifest(
    data: Mapping[str, Any],
    root: str | Path,
    *,
    path: str | Path | None = None,
    check_files: bool = True,
) -> Session:
    """Validate an already-parsed manifest (a TOML document as a dict) and build a :class:`Session`.

    Parameters
    ----------
    data
        The manifest content (what :func:`tomllib.load` returns).
    root
        Folder against which relative paths are resolved.
    path
        Manifest path recorded in the session (default ``root / "session.toml"``).
    check_files
        Check that every referenced file exists (default true).

    Raises
    ------
    ManifestError
        With every problem found in ``.problems``.
    """
    root = Path(root).resolve()
    mpath = Path(path).resolve() if path is not None else root / MANIFEST_NAME
    ck = _Checker(root, check_files)
    if not isinstance(data, Mapping):
        raise ManifestError(
            f"{mpath}: invalid session manifest", [f"expected a TOML table, found {_show(data)}"]
        )
    header, analysis, known, drives = _parse_sections(ck, data)
    if ck.problems or header.name is None:
        n = len(ck.problems)
        raise ManifestError(
            f"{mpath}: invalid session manifest ({n} problem{'s' if n != 1 else ''})", ck.problems
        )
    return Session(
        path=mpath,
        root=root,
        name=header.name,
        date=header.date,
        description=header.description,
        metadata=header.metadata,
        analysis=analysis,
        sensors=known.sensors,
        participants=known.participants,
        drives=drives,
    )


def _parse_sections(
    ck: _Checker, data: Mapping[str, Any]
) -> tuple[_SessionTable, AnalysisDefaults, _Known, dict[str, DriveSpec]]:
    """Every section of the manifest in order, then the checks across drives (the problems into
    ``ck``): the ``[session]`` table, the ``[analysis]`` defaults, what the drives were checked against
    and the valid drives."""
    ck.keys(data, "top level", _TOP_KEYS)
    schema = ck.get(data, "schema", "top level", int, default=1)
    if schema != 1:
        ck.add("top level", f"key 'schema': only schema 1 exists, found {schema!r}")
    header = _parse_session_table(ck, data.get("session"))
    analysis = _parse_analysis(ck, data.get("analysis"))
    known = _Known()
    _parse_sensors(ck, _array_of_tables(ck, data, "sensors"), known)
    _parse_participants(ck, _array_of_tables(ck, data, "participants"), known)
    raw_drives = _array_of_tables(ck, data, "drives")
    drives, identities = _parse_drives(ck, raw_drives, known)
    _check_duplicate_runs(ck, identities)
    _check_after(ck, drives)
    _check_one_recording_per_role(ck, drives)
    _check_participants_have_drives(ck, known.participants, raw_drives)
    return header, analysis, known, drives


@dataclass(frozen=True)
class _SessionTable:
    """The ``[session]`` table as parsed (``name`` ``None`` when missing or invalid)."""

    name: str | None = None
    date: str | None = None
    description: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)


def _parse_session_table(ck: _Checker, sess: Any) -> _SessionTable:
    """The required ``[session]`` table: ``name``, ``date``, ``description``, ``metadata``."""
    if sess is None:
        ck.add("top level", "missing required table [session] (with at least name = '...')")
        return _SessionTable()
    if not isinstance(sess, dict):
        ck.add("[session]", f"expected a table, found {_show(sess)}")
        return _SessionTable()
    ck.keys(sess, "[session]", _SESSION_KEYS)
    name = ck.name(sess, "name", "[session]")
    date = _session_date(ck, sess["date"]) if "date" in sess else None
    description = str(ck.get(sess, "description", "[session]", str, default=""))
    mt = ck.get(sess, "metadata", "[session]", dict, default={}, what="a table")
    rec = ck.get(sess, "recordings", "[session]", str, what="a folder path (string)")
    if isinstance(rec, str) and rec.strip():
        ck.roots.append(Path(os.path.normpath(ck.root / Path(rec).expanduser())))
    elif rec is not None:
        ck.add("[session]", "key 'recordings': empty folder path")
    return _SessionTable(name, date, description, _scalar_meta(ck, mt, "[session], metadata"))


def _session_date(ck: _Checker, dv: Any) -> str | None:
    """``date = 2018-06-12`` (a TOML date or a ``YYYY-MM-DD`` string) as an ISO string."""
    if isinstance(dv, _dt.date):
        return dv.isoformat()
    if not isinstance(dv, str):
        ck.add("[session]", f"key 'date': expected a date, found {_show(dv)}")
        return None
    try:
        return _dt.date.fromisoformat(dv).isoformat()
    except ValueError:
        ck.add("[session]", f"key 'date': expected YYYY-MM-DD, found {dv!r}")
        return None


def _scalar_meta(ck: _Checker, table: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, _dt.date | _dt.datetime | _dt.time):
            out[k] = v.isoformat()
        elif isinstance(v, str | int | float | bool):
            out[k] = v
        else:
            ck.add(where, f"metadata key {k!r}: expected a string, number or boolean, found {_show(v)}")
    return out


def _parse_analysis(ck: _Checker, raw: Any) -> AnalysisDefaults:
    if raw is None:
        return AnalysisDefaults()
    w = "[analysis]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return AnalysisDefaults()
    if "roll_remove_mean" in raw:
        ck.add(
            w,
            "key 'roll_remove_mean' was replaced by head_roll_rms = 'demeaned' | 'absolute' (both RMS "
            "values are always computed; head_roll_rms picks what the statistics use)",
        )
        raw = {k: v for k, v in raw.items() if k != "roll_remove_mean"}
    ck.keys(raw, w, _ANALYSIS_KEYS)
    d = AnalysisDefaults()
    params = ck.get(raw, "params", w, list, default=None, what="a list of parameter-set names")
    if params is not None and (not params or not all(isinstance(p, str) and p for p in params)):
        ck.add(w, f"key 'params': expected a non-empty list of strings, found {_show(params)}")
        params = None
    return AnalysisDefaults(
        rate_hz=float(ck.number(raw, "rate_hz", w, d.rate_hz, positive=True) or d.rate_hz),
        max_gap_s=float(ck.number(raw, "max_gap_s", w, d.max_gap_s, nonneg=True) or d.max_gap_s),
        params=tuple(params) if params else d.params,
        gia_source=ck.choice(raw, "gia_source", w, ["vehicle", "head_acc"], d.gia_source),
        head_roll_rms=ck.choice(raw, "head_roll_rms", w, list(HEAD_ROLL_RMS), d.head_roll_rms),
        msi_quantity=STATISTIC_MSI_ALIASES.get(
            q := ck.choice(raw, "msi_quantity", w, list(MSI_QUANTITIES), d.msi_quantity), q
        ),
        xcorr_max_lag_s=_parse_xcorr_max_lag(ck, raw, w),
        heading_window_s=float(
            ck.number(raw, "heading_window_s", w, d.heading_window_s, positive=True) or d.heading_window_s
        ),
        msi_rest_s=float(_or(ck.number(raw, "msi_rest_s", w, d.msi_rest_s, nonneg=True), d.msi_rest_s)),
        **_parse_misc_analysis(ck, raw, w),
        **_parse_exposure_analysis(ck, raw, w),
    )


def _parse_exposure_analysis(ck: _Checker, raw: Mapping[str, Any], w: str) -> dict[str, Any]:
    """The exposure and statistics keys of ``[analysis]``: ``drive_start``, ``slalom_taper_s``,
    ``stats_unsound``, ``role_pairing``."""
    d = AnalysisDefaults()
    taper: Any = raw.get("slalom_taper_s")
    if taper == "hann":
        taper = math.inf
    elif taper is not None:
        taper = ck.number(raw, "slalom_taper_s", w, d.slalom_taper_s, nonneg=True)
    return {
        "drive_start": ck.choice(raw, "drive_start", w, ["recording", "first_still"], d.drive_start),
        "slalom_taper_s": float(_or(taper, d.slalom_taper_s)),
        "stats_unsound": ck.choice(raw, "stats_unsound", w, ["exclude", "include"], d.stats_unsound),
        "role_pairing": ck.choice(raw, "role_pairing", w, ["participant", "drive"], d.role_pairing),
    }


def _parse_xcorr_max_lag(ck: _Checker, raw: Mapping[str, Any], w: str) -> float | Literal["quarter_period"]:
    """``xcorr_max_lag_s``: ``"quarter_period"`` (the default) or a positive finite number of seconds."""
    val = raw.get("xcorr_max_lag_s", XCORR_QUARTER_PERIOD)
    if val == XCORR_QUARTER_PERIOD:
        return XCORR_QUARTER_PERIOD
    number = isinstance(val, int | float) and not isinstance(val, bool)
    if number and math.isfinite(val) and val > 0:
        return float(val)
    hint = _hint(val, [XCORR_QUARTER_PERIOD]) if isinstance(val, str) else ""
    ck.add(
        w,
        f"key 'xcorr_max_lag_s': expected {XCORR_QUARTER_PERIOD!r} or a positive number of seconds, "
        f"found {_show(val)}{hint}",
    )
    return XCORR_QUARTER_PERIOD


def _names_list(ck: _Checker, raw: Mapping[str, Any], key: str, where: str) -> tuple[str, ...] | None:
    val = ck.get(raw, key, where, list, default=None, what="a list of names")
    if val is not None and (not val or not all(isinstance(p, str) and p for p in val)):
        ck.add(where, f"key {key!r}: expected a non-empty list of strings, found {_show(val)}")
        return None
    return None if val is None else tuple(val)


def _parse_misc_analysis(ck: _Checker, raw: Mapping[str, Any], w: str) -> dict[str, Any]:
    """The MISC keys of ``[analysis]``: ``misc_params``, ``fit_misc``, ``fit_misc_by``, ``fit_misc_free``,
    ``fit_misc_bounds`` (names of parameter sets and fields are checked when the analysis starts)."""
    d = AnalysisDefaults()
    out: dict[str, Any] = {
        "misc_params": _names_list(ck, raw, "misc_params", w),
        "fit_misc": bool(ck.get(raw, "fit_misc", w, bool, default=False)),
        "fit_misc_by": ck.choice(raw, "fit_misc_by", w, list(FIT_MISC_BY), d.fit_misc_by),
        "fit_misc_free": _names_list(ck, raw, "fit_misc_free", w) or d.fit_misc_free,
    }
    bounds = ck.get(raw, "fit_misc_bounds", w, dict, default={}, what="a table name = [lower, upper]")
    parsed: dict[str, tuple[float, float]] = {}
    for name, pair in bounds.items():
        ok = (
            isinstance(pair, list)
            and len(pair) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in pair)
            and pair[0] < pair[1]
        )
        if not ok:
            ck.add(
                w, f"fit_misc_bounds.{name}: expected [lower, upper] with lower < upper, found {_show(pair)}"
            )
            continue
        parsed[str(name)] = (float(pair[0]), float(pair[1]))
    out["fit_misc_bounds"] = parsed
    return out


def _or(value: float | None, default: float) -> float:
    return default if value is None else value


def _array_of_tables(ck: _Checker, data: Mapping[str, Any], key: str) -> list[Any]:
    """The entries of a required, non-empty array of tables ``[[key]]`` (``[]`` when it is not a list)."""
    val = data.get(key)
    if val is None:
        ck.add("top level", f"missing [[{key}]] entries")
        return []
    if not isinstance(val, list):
        ck.add("top level", f"key {key!r}: expected an array of tables [[{key}]], found {_show(val)}")
        return []
    if not val:
        ck.add("top level", f"[[{key}]] is empty")
    return val


def _parse_participants(ck: _Checker, entries: list[Any], known: _Known) -> None:
    """The ``[[participants]]`` into ``known``: an id each, the other keys as scalar metadata."""
    for i, raw in enumerate(entries):
        w = f"participants[{i}]"
        if not isinstance(raw, dict):
            ck.add(w, f"expected a table, found {_show(raw)}")
            continue
        pid = ck.name(raw, "id", w)
        if pid is None:
            continue
        if pid in known.participants:
            ck.add(w, f"duplicate participant id {pid!r}")
            continue
        known.participants[pid] = Participant(
            pid, _scalar_meta(ck, {k: v for k, v in raw.items() if k != "id"}, f"participant {pid!r}")
        )


def _check_participants_have_drives(
    ck: _Checker, participants: Mapping[str, Participant], raw_drives: list[Any]
) -> None:
    """Every participant is the driver or the passenger of some drive (as written, valid or not)."""
    seen_people: set[str] = set()
    for raw in raw_drives:
        if isinstance(raw, dict):
            for role in ROLES:
                if isinstance(raw.get(role), str):
                    seen_people.add(raw[role])
    for pid in participants:
        if pid not in seen_people:
            ck.add(f"participant {pid!r}", "has no drives (neither driver nor passenger in any drive)")
