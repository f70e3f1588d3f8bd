"""The drive cache of an output folder (``OUT/.cache``): data, never code.

An entry is one ZIP file of Arrow IPC tables and JSON (no pickle: reading an entry cannot run code, however
it was made), written atomically:

- ``meta.json``: the format and version, the entry's ``kind`` (``"drive"`` or ``"misc"``), its ``key`` (the
  cache key of everything its result depends on: the inputs' SHA-256, the manifest entry, the options,
  msdata's version and source), its ``name`` (the drive id), msdata's version, and the SHA-256 of every
  other member;
- ``meta.sig``: an HMAC-SHA256 of ``meta.json`` with a secret of the user's own
  (``$XDG_CACHE_HOME/msdata/cache.key``, created on first use, readable by the user only): an entry
  another user or a tool wrote, or any edited entry, does not verify;
- the result's tables (``*.arrow``: Arrow IPC files, written and read about twice as fast as Parquet for
  the many small tables of a drive) and lists (``*.json``).

:func:`load_entry` verifies all of it and returns ``None`` with the reason when anything does not hold
(another key or drive, another version, a member missing, changed or extra, a bad signature, a file that
is not such an entry): the caller recomputes, and says so in an info finding (``cache_entry_rejected``).
"""

from __future__ import annotations

import hashlib
import hmac
import io
import json
import os
import secrets
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import Finding
from msdata.fileio import atomic_write_bytes
from msdata.findings import Code

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline import DriveResult

__all__ = [
    "CACHE_FORMAT",
    "Entry",
    "cache_secret",
    "decode_drive",
    "encode_drive",
    "encode_frames",
    "encode_members",
    "load_entry",
    "save_entry",
    "save_members",
]

CACHE_FORMAT = "msdata-cache-3"
"""The format name of an entry's ``meta.json`` (version 1 was a pickle, version 2 held Parquet tables)."""
_TABLE = ".arrow"
"""The suffix of a table member."""
MAX_ENTRY_BYTES = 2_000_000_000
"""A larger member is not read (a ZIP bomb is a rejected entry, not a full disk)."""


@dataclass
class Entry:
    """What an entry holds besides its identity: tables by name, JSON values by name."""

    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)


def cache_secret() -> bytes | None:
    """The user's cache secret (32 bytes, created readable by the user only), or ``None`` when it cannot
    be read or created: entries are then written unsigned and never trusted."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "msdata"
    path = base / "cache.key"
    try:
        if path.is_file() and not path.is_symlink():
            key = path.read_bytes()
            return key if len(key) == 32 else None
        base.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(32))
        return path.read_bytes()
    except OSError:
        return None


def _sign(meta: bytes, secret: bytes | None) -> bytes:
    return hmac.new(secret, meta, hashlib.sha256).hexdigest().encode() if secret else b""


def _arrow(df: pd.DataFrame) -> bytes:
    """A table as an Arrow IPC file (the index dropped, as the tables' indexes carry nothing)."""
    import pyarrow as pa

    table = pa.Table.from_pandas(df, preserve_index=False)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_file(sink, table.schema) as writer:
        writer.write_table(table)
    return bytes(sink.getvalue().to_pybytes())


def _from_arrow(b: bytes) -> pd.DataFrame:
    import pyarrow as pa

    return pa.ipc.open_file(pa.py_buffer(b)).read_all().to_pandas()


def encode_members(entry: Entry) -> dict[str, bytes]:
    """An entry's members as bytes: its tables as Arrow IPC files, its values as JSON. The costly part of
    :func:`save_entry`, done where the result was computed (a worker process); :func:`save_members`
    then signs and writes them with this user's secret."""
    members: dict[str, bytes] = {f"{k}{_TABLE}": _arrow(df) for k, df in entry.tables.items()}
    members |= {f"{k}.json": json.dumps(v, allow_nan=True).encode() for k, v in entry.values.items()}
    return members


def save_entry(path: Path, kind: str, key: str, name: str, version: str, entry: Entry) -> None:
    """Write an entry atomically (:func:`msdata.fileio.atomic_write_bytes`)."""
    save_members(path, kind, key, name, version, encode_members(entry))


def save_members(path: Path, kind: str, key: str, name: str, version: str, members: dict[str, bytes]) -> None:
    """Write an entry of encoded members (:func:`encode_members`) atomically, with its ``meta.json``
    (their SHA-256) and its signature."""
    meta = json.dumps(
        {
            "format": CACHE_FORMAT,
            "kind": kind,
            "key": key,
            "name": name,
            "msdata": version,
            "members": {m: hashlib.sha256(b).hexdigest() for m, b in sorted(members.items())},
        },
        sort_keys=True,
    ).encode()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr("meta.json", meta)
        z.writestr("meta.sig", _sign(meta, cache_secret()))
        for m, b in members.items():
            z.writestr(m, b)
    atomic_write_bytes(path, buf.getvalue())


def _read_verified(path: Path, kind: str, key: str, name: str, version: str) -> dict[str, bytes] | str:
    """The members of a verified entry, or why it is rejected."""
    secret = cache_secret()
    if secret is None:
        return "no cache secret of this user (entries cannot be verified)"
    try:
        with zipfile.ZipFile(path) as z:
            infos = {i.filename: i for i in z.infolist()}
            if "meta.json" not in infos or "meta.sig" not in infos:
                return "no meta.json / meta.sig"
            if any(i.file_size > MAX_ENTRY_BYTES for i in infos.values()):
                return "a member is larger than an entry can be"
            meta_bytes = z.read("meta.json")
            if not hmac.compare_digest(z.read("meta.sig"), _sign(meta_bytes, secret)):
                return "its signature does not verify (written by someone else, or edited)"
            meta = json.loads(meta_bytes)
            want = {"format": CACHE_FORMAT, "kind": kind, "key": key, "name": name, "msdata": version}
            wrong = [k for k, v in want.items() if meta.get(k) != v]
            if wrong:
                return "its " + ", ".join(f"{k} is {meta.get(k)!r}, not {want[k]!r}" for k in wrong)
            listed = meta.get("members", {})
            if set(listed) != set(infos) - {"meta.json", "meta.sig"}:
                return "its members are not the ones its meta.json lists"
            out = {m: z.read(m) for m in listed}
    except (OSError, zipfile.BadZipFile, ValueError, KeyError, TypeError, AttributeError) as err:
        return f"not a readable cache entry ({type(err).__name__})"
    bad = [m for m, b in out.items() if hashlib.sha256(b).hexdigest() != listed[m]]
    return f"members changed: {', '.join(sorted(bad))}" if bad else out


def load_entry(
    path: Path, kind: str, key: str, name: str, version: str
) -> tuple[Entry | None, Finding | None]:
    """The entry at ``path`` if it verifies as ``kind`` / ``key`` / ``name`` / ``version``; else ``None``
    and (when there was a file) an info finding saying why it was not used."""

    if not path.is_file():
        return None, None
    got = _read_verified(path, kind, key, name, version)
    if isinstance(got, str):
        msg = f"cache entry {path.name} not used: {got}; recomputed"
        return None, Code.CACHE_ENTRY_REJECTED.finding(msg, source=str(path))
    try:
        tables = {m.removesuffix(_TABLE): _from_arrow(b) for m, b in got.items() if m.endswith(_TABLE)}
        values = {m[:-5]: json.loads(b) for m, b in got.items() if m.endswith(".json")}
    except (OSError, ValueError) as err:
        msg = f"cache entry {path.name} not used: a member cannot be read ({type(err).__name__}); recomputed"
        return None, Code.CACHE_ENTRY_REJECTED.finding(msg, source=str(path))
    return Entry(tables, values), None


# ---------------------------------------------------------------------------------------- drive results
_TABLES = ("metrics", "drives", "alignment", "runs", "ratings")


def encode_drive(result: DriveResult) -> Entry:
    """A drive's result as tables and JSON values (:func:`decode_drive` is the inverse)."""
    e = Entry()
    for name in _TABLES:
        e.tables[name] = getattr(result, name)
    index = []
    for i, ((run, role), df) in enumerate(sorted(result.signals.items())):
        e.tables[f"signal{i}"] = df
        index.append([int(run), str(role)])
    for role, df in sorted(result.drive_signals.items()):
        e.tables[f"drive_signal_{role}"] = df
    e.values["signals"] = index
    e.values["drive_signals"] = sorted(result.drive_signals)
    e.values["findings"] = [f.to_dict() for f in result.findings]
    e.values["log"] = list(result.log)
    e.values["ids"] = [result.session, result.drive]
    e.values["not_recorded"] = list(result.not_recorded)
    return e


def decode_drive(e: Entry) -> DriveResult:
    """The drive result of an entry (its tables and values checked only as far as verifying did)."""
    from msdata.pipeline import DriveResult

    session, drive = e.values["ids"]
    return DriveResult(
        str(session),
        str(drive),
        metrics=e.tables["metrics"],
        drives=e.tables["drives"],
        signals={
            (int(r), str(role)): e.tables[f"signal{i}"] for i, (r, role) in enumerate(e.values["signals"])
        },
        drive_signals={str(role): e.tables[f"drive_signal_{role}"] for role in e.values["drive_signals"]},
        alignment=e.tables["alignment"],
        runs=e.tables["runs"],
        findings=[Finding(**f) for f in e.values["findings"]],
        log=[str(x) for x in e.values["log"]],
        ratings=e.tables["ratings"],
        not_recorded=tuple(str(r) for r in e.values["not_recorded"]),
    )


def encode_frames(frames: Mapping[str, pd.DataFrame | None], findings: list[Finding]) -> Entry:
    """Named tables (``None`` kept as absent) and findings, for the session-level entries."""
    e = Entry(tables={k: v for k, v in frames.items() if v is not None})
    e.values["absent"] = sorted(k for k, v in frames.items() if v is None)
    e.values["findings"] = [f.to_dict() for f in findings]
    return e
