"""The run's plan (:func:`plan_run`): the configuration, the cache keys of every drive and of the
session's tables, what the cache holds, whether anything changed, the provenance as first written."""

from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import json
import os
import platform
import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from msdata.errors import Finding, ManifestError, ParameterError, describe
from msdata.findings import Code
from msdata.schema import (
    OutputLayout,
)

if TYPE_CHECKING:
    from msdata.pipeline.options import DriveOptions
    from msdata.session import Session


CACHE_VERSION = 1


PACKAGES = (
    "numpy",
    "pandas",
    "scipy",
    "numba",
    "rosbags",
    "mcap",
    "mcap-ros2-support",
    "pingouin",
    "matplotlib",
    "pyarrow",
    "typer",
    "tqdm",
)


def sample_session_path() -> Path:
    """The bundled sample session folder.

    Installed from a wheel it is the data package ``msdata/sample_data`` inside site-packages; in an
    editable install (or a source checkout) it is ``sample_data/`` beside the ``msdata`` package.
    """
    pkg = Path(__file__).resolve().parents[1]  # the msdata package
    for cand in (pkg / "sample_data", pkg.parent / "sample_data"):
        if (cand / "session.toml").is_file():
            return cand
    raise ManifestError(
        describe(
            "the bundled sample session is not installed",
            file=pkg / "sample_data",
            expected="session.toml",
            found="no such file",
            fix="reinstall msdata (pip install .) or pass a session folder",
        )
    )


def default_out_dir(session_name: str) -> Path:
    """``./msdata-out/<session>``."""
    return Path.cwd() / "msdata-out" / session_name


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """SHA-256 hex digest of a file (read in 1 MiB chunks); a directory hashes its files in order."""
    p = Path(path)
    h = hashlib.sha256()
    files = sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]
    for f in files:
        if p.is_dir():
            h.update(str(f.relative_to(p)).encode())
        with f.open("rb") as fh:
            while block := fh.read(chunk):
                h.update(block)
    return h.hexdigest()


ProgressMode = Literal["off", "bar", "lines"]
"""How a run shows its progress: nothing, a tqdm bar (a terminal), or one line on stderr per finished
task and stage with the elapsed time and the drives left (a log file, CI)."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines the outputs of a run (hashed into the cache keys)."""

    session: Path
    out_dir: Path
    params: tuple[str, ...] | None = None
    rate_hz: float | None = None
    jobs: int = 1
    scheduler: str | None = None
    force: bool = False
    wait: bool = False
    reports: bool = True
    progress: ProgressMode = "off"
    command_line: tuple[str, ...] = ()

    def resolved(self, session: Session) -> dict[str, Any]:
        """The configuration that shapes the numbers (not how they were computed)."""
        analysis = session.analysis
        return {
            "params": list(self.params) if self.params else list(analysis.params),
            "rate_hz": float(self.rate_hz) if self.rate_hz is not None else float(analysis.rate_hz),
        }


# ---------------------------------------------------------------------- helpers
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode()


@functools.cache
def msdata_source_digest() -> str:
    """SHA-256 of msdata's own source files (every ``*.py`` of the package, in order): changes with
    any code change, also in an editable install where the version number stays the same."""
    pkg = Path(__file__).resolve().parents[1]  # the msdata package
    h = hashlib.sha256()
    for f in sorted(pkg.rglob("*.py")):
        h.update(str(f.relative_to(pkg)).encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


def _identity(opts: DriveOptions) -> dict[str, Any]:
    """What, besides a drive's own definition and files, determines its numbers: the msdata version and
    source, the package versions, the resolved drive options and the values of every parameter set."""
    import dataclasses

    import msdata
    from msdata.svc.params import get_msi_params

    return {
        "cache": CACHE_VERSION,
        "msdata": msdata.__version__,
        "source": msdata_source_digest(),
        "packages": _versions(),
        "options": dataclasses.asdict(opts),
        "parameter_sets": {p: dataclasses.asdict(get_msi_params(p)) for p in opts.params},
    }


def _drive_key(identity: dict[str, Any], drive_def: Any, hashes: dict[str, str]) -> str:
    """The cache key of one drive: everything its result depends on (``identity``, the drive's
    definition in the manifest, the SHA-256 of every file its readers read: data, sidecars, maps)."""
    blob = json.dumps(
        {"identity": identity, "drive": drive_def, "inputs": hashes}, sort_keys=True, default=str
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _drive_entry(cache: Path, drive_id: str, key: str) -> Path:
    """The cache entry of a drive under a key (:mod:`msdata.cache`: a ZIP of Arrow IPC tables and JSON)."""
    return cache / f"drive-{drive_id}-{key}.zip"


def _write_cache(cache: Path, drive_id: str, key: str, members: dict[str, bytes]) -> None:
    """Store a drive's result under its key (``members``: the result encoded by the task that computed
    it, :func:`msdata.cache.encode_members`; data only, signed here by :func:`msdata.cache.save_members`)
    and delete that drive's entries under other keys (only entries msdata made: ``drive-<id>-<20
    hex>.zip`` files its ledger lists, :func:`msdata.fileio.made_by_msdata`)."""
    from msdata import __version__
    from msdata.cache import save_members

    path = _drive_entry(cache, drive_id, key)
    save_members(path, "drive", key, drive_id, __version__, members)
    _prune(cache, f"drive-{drive_id}", path)


def _prune(cache: Path, stem: str, kept: Path) -> None:
    """Delete the entries ``<stem>-<20 hex>.zip`` other than ``kept`` (only entries msdata made: files
    its ledger lists, :func:`msdata.fileio.made_by_msdata`)."""
    from msdata.fileio import made_by_msdata

    own = re.compile(rf"^{re.escape(stem)}-[0-9a-f]{{20}}\.zip$")
    for old in cache.glob(f"{glob.escape(stem)}-*.zip"):
        if own.match(old.name) and old.name != kept.name and made_by_msdata(old):
            with contextlib.suppress(OSError):
                old.unlink()


def checked_options(config: RunConfig, session: Session) -> DriveOptions:
    """The drive options of this run (:meth:`RunConfig.resolved` over the manifest's), resolved once for
    every task: unknown parameter sets (with a "did you mean") and options raise before anything runs."""
    from msdata.pipeline.options import check_params, resolve_options

    resolved = config.resolved(session)
    where = "--params" if config.params else f"{session.path}: [analysis] params"
    problems = check_params(resolved["params"])
    if problems:
        raise ParameterError(f"{where}: " + "; ".join(problems))
    options = {k: (tuple(v) if isinstance(v, list) else v) for k, v in resolved.items() if v is not None}
    return resolve_options(session, **options)  # unknown options, invalid values


@dataclass
class DrivePlan:
    """Which drives need computing. ``keys``: each drive's cache key (its input files, the resolved
    configuration, the version); ``files_of``: its input files; ``results``: the drives found in the
    cache; ``todo``: the drives to compute, in manifest order."""

    keys: dict[str, str] = field(default_factory=dict)
    files_of: dict[str, list[str]] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    todo: list[str] = field(default_factory=list)
    rejected: list[Finding] = field(default_factory=list)  # cache entries found and not used, and why


def _drive_files(drive: Any, inputs: dict[str, str]) -> dict[str, str]:
    """A drive's input files (its streams' files, events and ratings tables) with their SHA-256."""
    files = {str(m): inputs[str(m)] for spec in drive.streams() for m in spec.input_files()}
    for extra in (drive.segmentation.events, drive.ratings.path if drive.ratings is not None else None):
        if extra is not None:
            files[str(extra)] = inputs[str(extra)]
    return files


def _cached_result(cache: Path, drive_id: str, key: str) -> tuple[Any | None, Finding | None]:
    """A cached drive result that verifies (:func:`msdata.cache.load_entry`), or ``None`` and the reason
    a present entry was not used (an info finding: the drive is recomputed)."""
    from msdata import __version__
    from msdata.cache import decode_drive, load_entry

    entry, why = load_entry(_drive_entry(cache, drive_id, key), "drive", key, drive_id, __version__)
    if entry is None:
        return None, why.at(drive=drive_id) if why is not None else None
    try:
        return decode_drive(entry), None
    except (KeyError, TypeError, ValueError) as err:
        msg = f"cache entry of {drive_id} not used: its content is not a drive result ({err}); recomputed"
        return None, Code.CACHE_ENTRY_REJECTED.finding(msg, drive=drive_id, source="cache")


def _drive_keys(
    session: Session, session_dict: dict[str, Any], identity: dict[str, Any], inputs: dict[str, str]
) -> DrivePlan:
    """The cache key and input files of every drive (``session_dict``: the resolved manifest); nothing
    is read from the cache yet."""
    plan = DrivePlan()
    for did, d in session.drives.items():
        files = _drive_files(d, inputs)
        drive_def = {
            "drive": session_dict["drives"][did],
            "analysis": session_dict["analysis"],
            "sensors": session_dict["sensors"],
        }
        plan.keys[did] = _drive_key(identity, drive_def, files)
        plan.files_of[did] = list(files)
    return plan


def _plan_drives(plan: DrivePlan, cache: Path, force: bool) -> DrivePlan:
    """The drives already cached under their keys (``plan.results``) and the drives to compute."""
    for did, key in plan.keys.items():
        cached, why = (None, None) if force else _cached_result(cache, did, key)
        if why is not None:
            plan.rejected.append(why)
        if cached is not None:
            plan.results[did] = cached
        else:
            plan.todo.append(did)
    return plan


def _tables_key(plan: DrivePlan, prov: dict[str, Any]) -> str:
    """The key of the session's tables: the drives' keys and everything else the exposures, personal
    models and statistics read (the resolved manifest, every input file's SHA-256, the configuration
    that shapes the numbers; not ``jobs``, ``scheduler`` or ``reports``)."""
    config = {k: v for k, v in prov["configuration"].items() if k not in ("jobs", "scheduler", "reports")}
    blob = {
        "run": _run_key(plan.keys, {}),
        "configuration": config,
        "manifest": prov["resolved_manifest"],
        "inputs": prov["inputs"],
        "source": prov["msdata_source_sha256"],
    }
    return hashlib.sha256(_json_bytes(blob)).hexdigest()[:20]


def _output_hashes(out: Path, files: Iterable[Path], sha256: Mapping[Path, str]) -> dict[str, str]:
    """SHA-256 of the tables and signal files of a run (``sha256``: as their writers hashed the bytes they
    wrote), by their path relative to ``out``."""
    return {str(p.relative_to(out)): sha256[p] for p in sorted(set(files))}


def _outputs_current(prev: dict[str, Any], tables_key: str, out: Path) -> bool:
    """The previous run into ``out`` finished without a failed drive, under the same tables key, and
    every table and signal file it wrote is there with the SHA-256 it was written with."""
    recorded = prev.get("outputs")
    if not (
        prev.get("complete") is True
        and prev.get("tables_key") == tables_key
        and prev.get("failed") == {}
        and isinstance(recorded, dict)
        and recorded
    ):
        return False
    for rel, digest in recorded.items():
        path = out / str(rel)
        if not path.is_file() or sha256_file(path) != digest:
            return False
    return True


def _provenance(
    config: RunConfig,
    session: Session,
    session_dict: dict[str, Any],
    identity: dict[str, Any],
    inputs: dict[str, str],
) -> dict[str, Any]:
    """The provenance record as written first (``"complete": false`` until the run's last write)."""
    import msdata

    return {
        "complete": False,
        "msdata_version": msdata.__version__,
        "msdata_source_sha256": identity["source"],
        "packages": identity["packages"],
        "command_line": list(config.command_line) or sys.argv,
        "session": {"name": session.name, "manifest": str(session.path), "date": session.date},
        "resolved_manifest": session_dict,
        "configuration": {
            **config.resolved(session),
            **statistics_choices(session),
            "jobs": config.jobs,
            "scheduler": config.scheduler,
            "reports": config.reports,
        },
        "drive_options": identity["options"],
        "parameter_sets": identity["parameter_sets"],
        "inputs": {
            str(Path(p).relative_to(session.root)) if Path(p).is_relative_to(session.root) else p: h
            for p, h in sorted(inputs.items())
        },
    }


def _previous_provenance(path: Path) -> dict[str, Any]:
    """The provenance of the previous run into the same folder (empty when none or unreadable)."""
    try:
        prev = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    except (OSError, ValueError):
        return {}
    return prev if isinstance(prev, dict) else {}


def drive_order(todo: Sequence[str], people_of: dict[str, list[str]], size: dict[str, int]) -> list[str]:
    """The order drives are submitted in: participant by participant (each one's remaining drives,
    largest first), so that participants' reports become ready one after another."""
    left = list(todo)
    order: list[str] = []
    for person in sorted({p for d in todo for p in people_of.get(d, [])}):
        mine = sorted((d for d in left if person in people_of.get(d, [])), key=lambda d: (-size[d], d))
        order += mine
        left = [d for d in left if d not in mine]
    return order + sorted(left, key=lambda d: (-size[d], d))


def _run_key(keys: dict[str, str], failed: dict[str, str]) -> str:
    blob = json.dumps({"drives": keys, "failed": sorted(failed)}, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def _changed_inputs(files: Iterable[str], hashes: dict[str, str]) -> dict[str, tuple[str, str]]:
    """The drive's input files whose SHA-256 now differs from the one taken under the lock at the
    start: name → (before, now). A file that changed while it was read may have given either version's
    numbers (or a mix)."""
    changed = {}
    for f in files:
        before = hashes.get(str(f))
        try:
            now = sha256_file(Path(f))
        except OSError:
            now = "unreadable"
        if before is not None and now != before:
            changed[str(f)] = (before, now)
    return changed


def _input_changed(did: str, name: str, before: str, now: str) -> Finding:
    msg = (
        f"{name} changed while the drive was analysed (SHA-256 {before[:12]}… at the start, {now[:12]}… "
        "after): its numbers may come from either version, so they are marked unsound and not cached; "
        "run again once the file stays as it is"
    )
    return Code.INPUT_CHANGED.finding(msg, drive=did, source=name)


def statistics_choices(session: Session) -> dict[str, Any]:
    """What the statistics use (recorded in the provenance; the options of
    :func:`msdata.stats.session_comparisons`): the manifest's ``msi_quantity`` and resolved
    ``head_roll_rms``; driver and passenger paired as ``[analysis] role_pairing`` says (by participant,
    the paper's design, by default); rows of a drive with a critical finding left out unless
    ``stats_unsound = "include"`` (each test names the pairs it dropped); Holm's correction within each
    family of tests."""
    a = session.analysis
    return {
        "msi_quantity": a.msi_quantity,
        "head_roll_rms": session.head_roll_rms,
        "pairing": a.role_pairing,
        "include_unsound": a.stats_unsound == "include",
        "holm": True,
    }


@dataclass
class RunPlan:
    """Everything a run decides before its first task, set once by :func:`plan_run` and read by the
    steps after it: the output paths, the provenance as first written (``prov``) and the previous run's
    (``prev``), who drove with whom, the drives' keys and the cached results (``drives``), whether
    nothing changed, whether the reports are kept or made, and the order the drives are submitted in."""

    config: RunConfig
    session: Session
    options: DriveOptions  # resolved once (:func:`checked_options`); every task gets this object
    inputs: dict[str, str]  # every input file's SHA-256, taken under the output folder's lock
    t_start: float
    out: Path
    layout: OutputLayout
    prov: dict[str, Any]
    prev: dict[str, Any]
    people_of: dict[str, list[str]]  # drive → its participants
    expected: list[Path]  # the reports a complete run with reports has
    drives: DrivePlan
    unchanged: bool
    reports_skipped: bool
    make_reports: bool
    queue: list[str]

    @property
    def drive_ids(self) -> list[str]:
        return list(self.session.drives)

    @property
    def people(self) -> list[str]:
        return sorted({p for ps in self.people_of.values() for p in ps})

    @property
    def cache(self) -> Path:
        return self.layout.cache


def plan_run(
    config: RunConfig, session: Session, options: DriveOptions, inputs: dict[str, str], t_start: float
) -> RunPlan:
    """The plan of a run into ``config.out_dir``: keys first; the cache is read only when something
    changed (:func:`_outputs_current`), and the reports are kept when they are current."""
    out = Path(config.out_dir)
    layout = OutputLayout(out)
    identity = _identity(options)
    session_dict = session.to_dict()
    prov = _provenance(config, session, session_dict, identity, inputs)
    prev = _previous_provenance(layout.provenance)
    people_of = {did: sorted({p for p in (d.driver, d.passenger) if p}) for did, d in session.drives.items()}
    people = sorted({p for ps in people_of.values() for p in ps})
    expected = [layout.report(None)] + [layout.report(p) for p in people]
    drives = _drive_keys(session, session_dict, identity, inputs)
    prov["tables_key"] = _tables_key(drives, prov)
    reports_current = _reports_current(config, prev, prov["tables_key"], expected, out)
    unchanged = (
        not config.force
        and _outputs_current(prev, prov["tables_key"], out)
        and (not config.reports or reports_current)
    )
    if not unchanged:
        _plan_drives(drives, layout.cache, config.force)
    reports_skipped = reports_current and not drives.todo
    size = {d: sum(Path(f).stat().st_size for f in drives.files_of[d]) for d in drives.todo}
    return RunPlan(
        config=config,
        session=session,
        options=options,
        inputs=inputs,
        t_start=t_start,
        out=out,
        layout=layout,
        prov=prov,
        prev=prev,
        people_of=people_of,
        expected=expected,
        drives=drives,
        unchanged=unchanged,
        reports_skipped=reports_skipped,
        make_reports=config.reports and not reports_skipped and not unchanged,
        queue=drive_order(drives.todo, people_of, size),
    )


def _reports_current(
    config: RunConfig, prev: dict[str, Any], tables_key: str, expected: list[Path], out: Path
) -> bool:
    """The previous run's reports are complete and from the same tables: they are kept."""
    return bool(
        config.reports
        and not config.force
        and prev.get("complete") is True
        and prev.get("tables_key") == tables_key
        and prev.get("reports") == sorted(str(p.relative_to(out)) for p in expected)
        and all(p.is_file() for p in expected)
    )
