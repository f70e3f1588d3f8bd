"""One exception hierarchy and the data-quality finding type.

Broken structure raises (``MsdataError`` and subclasses); data-quality problems (gaps, lost packets,
clock jumps, irregular rate, NaN cells) travel with the data as :class:`Finding` objects, shown in
reports and in the CLI, never silently "fixed".

Every message should name the file, the field (column, topic, key), what was expected, what was found
and, where one exists, the fix. :func:`describe` builds such a message.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from os import PathLike
from typing import Any, Literal

__all__ = [
    "EXIT_CRITICAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "EXIT_WRITE_ERROR",
    "FINDING_CONTEXT",
    "SEVERITIES",
    "DataQualityError",
    "Finding",
    "FormatError",
    "ManifestError",
    "MsdataError",
    "OutputWriteError",
    "ParameterError",
    "QuantityError",
    "Severity",
    "UnknownFormatError",
    "describe",
    "plain_numbers",
    "with_context",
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
        self.problems = [plain_numbers(str(p)) for p in problems or []]
        if self.problems:
            message = message + "\n" + "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(message)


class DataQualityError(MsdataError, ValueError):
    """The data are structurally fine but unusable for the requested computation."""


class OutputWriteError(MsdataError):
    """An output file could not be written (disk full, no permission, file too large ...).

    ``path`` is the file msdata was writing; the message names it and the operating system's reason.
    ``msdata run`` exits with code 3 on it (:data:`msdata.errors.EXIT_WRITE_ERROR`).
    """

    def __init__(self, message: str, path: str | PathLike[str] | None = None) -> None:
        super().__init__(message)
        self.path = path


EXIT_OK = 0
"""Exit code: the run succeeded."""
EXIT_CRITICAL = 1
"""Exit code: a run had a critical finding (every other output is still written)."""
EXIT_USAGE = 2
"""Exit code: usage or manifest error, a refused or locked output folder; nothing was written."""
EXIT_WRITE_ERROR = 3
"""Exit code: an output could not be written (the message names the file); the set is incomplete."""
EXIT_INTERRUPTED = 130
"""Exit code after SIGINT (128 + 2); SIGTERM gives 143 (128 + 15). A rerun resumes."""


_NUMPY_REPR = re.compile(r"\bnp\.(?:float|int|uint|complex|bool|str)\w*\(([^()]*)\)")


def plain_numbers(text: str) -> str:
    """``text`` with NumPy scalar reprs (``np.float64(1.5)``) written as plain numbers (``1.5``).

    >>> plain_numbers("found np.float64(0.25) at np.int64(3)")
    'found 0.25 at 3'
    """
    return _NUMPY_REPR.sub(r"\1", text) if "np." in text else text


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
    return plain_numbers(msg)


FINDING_CONTEXT: tuple[str, ...] = ("drive", "stream", "run", "role")
"""The context fields of a :class:`Finding`, set by the pipeline stage that raises it."""


@dataclass(frozen=True)
class Finding:
    """A data-quality observation attached to a stream, a run or a whole session.

    Attributes
    ----------
    severity
        ``"info"``, ``"warning"``, ``"error"`` (the affected quantity is unusable) or ``"critical"``
        (the run cannot be analysed).
    code
        Stable machine-readable identifier, e.g. ``"lost_packets"``, ``"gap"``, ``"nan_values"``: msdata's
        own codes are the members of :class:`msdata.findings.Code` (a plain ``str`` here, whatever made it).
    message
        Human-readable sentence naming where and what.
    count
        How many samples/packets/events the finding concerns, when that is meaningful.
    source
        The file (or the part of the analysis, e.g. ``"statistics"``) the finding comes from.
    drive, stream, run, role
        Where in a session it belongs: the drive id, the stream label (``"vehicle_imu"``,
        ``"head_orientation[driver]"``, see :func:`msdata.session.stream_label`), the run number and the
        role (``"driver"`` / ``"passenger"``). Set by the stage that raises the finding (or added with
        :meth:`at`); ``None`` where they do not apply. Nothing parses them out of the text.
    """

    severity: Severity
    code: str
    message: str
    count: int | None = None
    source: str | None = None
    drive: str | None = None
    stream: str | None = None
    run: int | None = None
    role: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "message", plain_numbers(str(self.message)))
        if type(self.code) is not str:  # a registry code (msdata.findings.Code) is written as its string
            object.__setattr__(self, "code", str(self.code))
        if self.severity not in SEVERITIES:
            raise ParameterError(
                describe(
                    "invalid finding severity",
                    expected=" / ".join(SEVERITIES),
                    found=repr(self.severity),
                )
            )

    def at(self, **context: Any) -> Finding:
        """This finding with the context fields ``drive``, ``stream``, ``run``, ``role`` set where they
        are still ``None`` (a stage adds what it knows; what an earlier stage set is kept).

        >>> Finding("info", "x", "m", role="driver").at(drive="d1", role="passenger").role
        'driver'
        """
        unknown = set(context) - set(FINDING_CONTEXT)
        if unknown:
            raise ParameterError(
                describe(
                    "unknown finding context",
                    field=", ".join(sorted(unknown)),
                    expected=" / ".join(FINDING_CONTEXT),
                    found=repr(sorted(unknown)),
                )
            )
        new = {k: v for k, v in context.items() if v is not None and getattr(self, k) is None}
        return replace(self, **new) if new else self

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON representation (``severity``, ``code``, ``message``, ``count``, ``source``,
        ``drive``, ``stream``, ``run``, ``role``)."""
        return asdict(self)

    def __str__(self) -> str:
        ctx = " ".join(str(v) for v in (self.drive, self.stream, self.run, self.role) if v is not None)
        where = " ".join(x for x in (ctx, self.source or "") if x)
        where = f"[{where}] " if where else ""
        n = f" (count {self.count})" if self.count is not None else ""
        return f"{self.severity.upper()} {self.code}: {where}{self.message}{n}"


def with_context(findings: Iterable[Finding], **context: Any) -> list[Finding]:
    """:meth:`Finding.at` applied to every finding."""
    return [f.at(**context) for f in findings]
