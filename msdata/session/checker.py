"""The manifest's syntax: keys and types. A :class:`_Checker` collects every problem of a manifest
(``"<where>: <what>"``, the texts of :class:`msdata.errors.ManifestError`) and each of its checks returns
a usable value (or a default) instead of raising, so that one pass finds every problem; :class:`_Known`
is what the drives are checked against."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from msdata.session.model import Participant, SensorSpec
from msdata.session.wording import _as_tuple, _hint, _show, _type_name

_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


class _Checker:
    """Collects problems; every check returns a usable value (or ``None``) and never raises."""

    def __init__(self, root: Path, check_files: bool) -> None:
        self.problems: list[str] = []
        self.root = root
        self.check_files = check_files
        self.roots = [root]  # where relative paths may lead: the session folder, [session] recordings

    def add(self, where: str, msg: str) -> None:
        self.problems.append(f"{where}: {msg}")

    def keys(self, table: Mapping[str, Any], where: str, allowed: Iterable[str]) -> None:
        allowed = list(allowed)
        for k in table:
            if k not in allowed:
                self.add(where, f"unknown key {k!r}{_hint(k, allowed)}; allowed keys: {', '.join(allowed)}")

    def get(
        self,
        table: Mapping[str, Any],
        key: str,
        where: str,
        kind: type | tuple[type, ...],
        *,
        required: bool = False,
        default: Any = None,
        what: str | None = None,
    ) -> Any:
        if key not in table:
            if required:
                self.add(where, f"missing required key {key!r} ({what or _type_name(kind)})")
            return default
        val = table[key]
        ok = isinstance(val, kind) and not (isinstance(val, bool) and bool not in _as_tuple(kind))
        if not ok:
            self.add(where, f"key {key!r}: expected {what or _type_name(kind)}, found {_show(val)}")
            return default
        if isinstance(val, float) and not math.isfinite(val):
            self.add(where, f"key {key!r}: expected a finite number, found {val!r}")
            return default
        return val

    def number(
        self,
        table: Mapping[str, Any],
        key: str,
        where: str,
        default: float | None,
        *,
        positive: bool = False,
        nonneg: bool = False,
        required: bool = False,
    ) -> float | None:
        val = self.get(table, key, where, (int, float), required=required, default=None, what="a number")
        if val is None:
            return default
        val = float(val)
        if positive and val <= 0:
            self.add(where, f"key {key!r}: expected a positive number, found {val!r}")
            return default
        if nonneg and val < 0:
            self.add(where, f"key {key!r}: expected a number ≥ 0, found {val!r}")
            return default
        return val

    def choice(
        self, table: Mapping[str, Any], key: str, where: str, choices: Iterable[str], default: Any
    ) -> Any:
        choices = list(choices)
        val = self.get(table, key, where, str, default=None, what="one of " + " / ".join(map(repr, choices)))
        if val is None:
            return default
        if val not in choices:
            self.add(
                where,
                f"key {key!r}: expected one of {' / '.join(map(repr, choices))}, found {val!r}"
                + _hint(val, choices),
            )
            return default
        return val

    def name(self, table: Mapping[str, Any], key: str, where: str) -> str | None:
        val = self.get(table, key, where, str, required=True, what="a non-empty string")
        if val is None:
            return None
        if not _NAME_RE.match(val):
            self.add(where, f"key {key!r}: expected letters, digits, '_', '-' or '.', found {val!r}")
            return None
        return str(val)


@dataclass
class _Known:
    """What the drive entries are checked against, filled section by section: the valid sensors, the ids
    of the invalid ones (reported already: no "unknown sensor" for them) and the participants."""

    sensors: dict[str, SensorSpec] = field(default_factory=dict)
    bad_sensors: set[str] = field(default_factory=set)
    participants: dict[str, Participant] = field(default_factory=dict)
