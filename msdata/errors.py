"""One exception hierarchy and the data-quality finding type.

Broken structure raises (``MsdataError`` and subclasses); data-quality problems (gaps, lost packets,
clock jumps, irregular rate, NaN cells) travel with the data as :class:`Finding` objects, shown in
reports and in the CLI, never silently "fixed".

Every message should name the file, the field (column, topic, key), what was expected, what was found
and, where one exists, the fix. :func:`describe` builds such a message.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from os import PathLike
from typing import Any, Literal

__all__ = [
    "SEVERITIES",
    "DataQualityError",
    "Finding",
    "FormatError",
    "ManifestError",
    "MsdataError",
    "ParameterError",
    "QuantityError",
    "Severity",
    "UnknownFormatError",
    "describe",
]

Severity = Literal["info", "warning", "error", "critical"]
SEVERITIES: tuple[Severity, ...] = ("info", "warning", "error", "critical")


class MsdataError(Exception):
    """Base class of every error msdata raises on purpose."""


class FormatError(MsdataError, ValueError):
    """A file's content is not what its format requires (or cannot be parsed safely)."""


class UnknownFormatError(FormatError):
    """No reader (or more than one) recognises a file."""


class ParameterError(MsdataError, ValueError):
    """A user-supplied option, parameter set or array is invalid (shape, value, name)."""


class QuantityError(MsdataError, AttributeError):
    """A result was asked for a quantity its model does not predict (e.g. the MSI of a MISC run).

    An ``AttributeError``: ``getattr(result, "msi", None)`` is ``None`` for such a result.
    """


class ManifestError(MsdataError, ValueError):
    """A session manifest is invalid. ``problems`` lists every problem found, not just the first."""

    def __init__(self, message: str, problems: list[str] | None = None) -> None:
        self.problems = list(problems or [])
        if self.problems:
            message = message + "\n" + "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(message)


class DataQualityError(MsdataError, ValueError):
    """The data are structurally fine but unusable for the requested computation."""


def describe(
    what: str,
    *,
    file: str | PathLike[str] | None = None,
    field: str | None = None,
    expected: str | None = None,
    found: str | None = None,
    fix: str | None = None,
) -> str:
    """Build a one-paragraph error message naming file, field, expectation, finding and fix.

    >>> print(describe("bad time", file="a.csv", field="Time", expected="numbers",
    ...                found="'abc' in row 3", fix="pass time_column=..."))
    a.csv: bad time (field 'Time'): expected numbers, found 'abc' in row 3. Fix: pass time_column=....
    """
    parts = []
    head = f"{file}: {what}" if file is not None else what
    if field is not None:
        head += f" (field {field!r})"
    parts.append(head)
    detail = []
    if expected is not None:
        detail.append(f"expected {expected}")
    if found is not None:
        detail.append(f"found {found}")
    msg = parts[0]
    if detail:
        msg += ": " + ", ".join(detail)
    msg += "."
    if fix:
        msg += f" Fix: {fix}"
        if not fix.endswith("."):
            msg += "."
    return msg


@dataclass(frozen=True)
class Finding:
    """A data-quality observation attached to a stream, a run or a whole session.

    Attributes
    ----------
    severity
        ``"info"``, ``"warning"``, ``"error"`` (the affected quantity is unusable) or ``"critical"``
        (the run cannot be analysed).
    code
        Stable machine-readable identifier, e.g. ``"lost_packets"``, ``"gap"``, ``"nan_values"``.
    message
        Human-readable sentence naming where and what.
    count
        How many samples/packets/events the finding concerns, when that is meaningful.
    source
        File, stream or run the finding belongs to.
    """

    severity: Severity
    code: str
    message: str
    count: int | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        if self.severity not in SEVERITIES:
            raise ParameterError(
                describe(
                    "invalid finding severity",
                    expected=" / ".join(SEVERITIES),
                    found=repr(self.severity),
                )
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON representation (``severity``, ``code``, ``message``, ``count``, ``source``)."""
        return asdict(self)

    def __str__(self) -> str:
        where = f"[{self.source}] " if self.source else ""
        n = f" (count {self.count})" if self.count is not None else ""
        return f"{self.severity.upper()} {self.code}: {where}{self.message}{n}"
