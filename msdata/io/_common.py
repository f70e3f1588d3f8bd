"""Helpers shared by the readers: header bytes, text detection, units, option checks, topic names,
and the one adapter that turns a third-party library's exceptions into :class:`FormatError`.

Nothing here imports pandas, rosbags or mcap at module level: sniffing a file must stay cheap.
"""

from __future__ import annotations

import contextlib
import os
import re
import struct
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import FormatError, MsdataError, ParameterError, describe
from msdata.findings import Code
from msdata.stream import REFERENCE_FRAMES

if TYPE_CHECKING:
    import pandas as pd

    from msdata.errors import Finding
    from msdata.stream import Stream

__all__ = [
    "ACC_UNITS",
    "ANGLE_UNITS",
    "CORRUPT_DATA_ERRORS",
    "GYR_UNITS",
    "HEAD_BYTES",
    "RESAVE_UTF8",
    "STANDARD_GRAVITY",
    "TIME_UNITS",
    "DecodeError",
    "Failure",
    "Library",
    "PathLike",
    "TomlTooDeepError",
    "absolute_ns",
    "check_choice",
    "check_reference_frame",
    "cut_last_row",
    "data_line",
    "decode_text",
    "defined_in",
    "detect_delimiter",
    "error_text",
    "library_errors",
    "library_failure",
    "mask_angles",
    "no_file_error",
    "not_text_error",
    "raised_in",
    "read_csv_checked",
    "read_head",
    "require_finite_positive",
    "same_topic",
    "sanitize_name",
    "toml_loads",
    "topic_list",
    "truncated_row_finding",
    "undecodable_text",
    "unit_factor",
    "utf16_text",
    "write_table",
]

HEAD_BYTES = 65536
"""How many leading bytes ``sniff`` functions look at."""

PathLike = str | os.PathLike[str]
"""A file name the writers accept."""

STANDARD_GRAVITY = 9.80665
"""Standard gravity g₀, m/s² (CGPM 1901), used to convert accelerations given in g."""

# unit name (normalised: lower case, no spaces) -> factor to SI
ACC_UNITS: dict[str, float] = {
    "m/s2": 1.0,
    "m/s^2": 1.0,
    "m/s²": 1.0,
    "m_s2": 1.0,
    "mps2": 1.0,
    "g": STANDARD_GRAVITY,
    "mg": STANDARD_GRAVITY / 1000.0,
}
GYR_UNITS: dict[str, float] = {
    "rad/s": 1.0,
    "rad_s": 1.0,
    "deg/s": np.pi / 180.0,
    "deg_s": np.pi / 180.0,
    "dps": np.pi / 180.0,
    "°/s": np.pi / 180.0,
}
ANGLE_UNITS: dict[str, float] = {"rad": 1.0, "deg": np.pi / 180.0, "°": np.pi / 180.0}
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}


def unit_factor(
    unit: str, table: Mapping[str, float], what: str, where: str | None = None, field: str | None = None
) -> float:
    """Factor converting values in ``unit`` to SI for the quantity ``what``; an unknown unit is a
    :class:`ParameterError` naming ``field`` (default ``"<what> unit"``) and listing the units.

    >>> round(unit_factor("deg/s", GYR_UNITS, "gyr"), 6)
    0.017453
    """
    key = str(unit).strip().lower().replace(" ", "")
    if key not in table:
        raise ParameterError(
            describe(
                f"unknown unit for {what}",
                file=where,
                field=field or f"{what} unit",
                expected=" / ".join(dict.fromkeys(table)),
                found=repr(unit),
            )
        )
    return table[key]


def read_head(path: Path, n: int = HEAD_BYTES) -> bytes:
    """The first ``n`` bytes of a file (``b""`` for a directory).

    Raises
    ------
    FormatError
        ``path`` is a FIFO, a device or a socket: reading one could block forever or never end.
    """
    import stat

    if path.is_dir():
        return b""
    mode = path.stat().st_mode
    if not stat.S_ISREG(mode):
        kind = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a device or socket"
        raise FormatError(
            describe("not a regular file", file=path, expected="a recording file or bag folder", found=kind)
        )
    with path.open("rb") as fh:
        return fh.read(n)


def utf16_text(head: bytes) -> str | None:
    r"""A description of UTF-16 (or UTF-32) text, which msdata does not read, or ``None``.

    Recognised by a byte-order mark or by NUL bytes at every other position of mostly-ASCII text.

    >>> utf16_text("a,b\n1,2\n".encode("utf-16"))
    'UTF-16 text (little-endian, with a byte-order mark)'
    >>> utf16_text(b"a,b\n1,2\n") is None
    True
    """
    boms = (
        (b"\xff\xfe\x00\x00", "UTF-32 text (little-endian, with a byte-order mark)"),
        (b"\x00\x00\xfe\xff", "UTF-32 text (big-endian, with a byte-order mark)"),
        (b"\xff\xfe", "UTF-16 text (little-endian, with a byte-order mark)"),
        (b"\xfe\xff", "UTF-16 text (big-endian, with a byte-order mark)"),
    )
    for bom, what in boms:
        if head.startswith(bom):
            return what
    sample = head[:4096]
    if len(sample) >= 8:
        even, odd = sample[0::2], sample[1::2]
        if odd.count(0) > 0.9 * len(odd) and even.count(0) < 0.1 * len(even):
            return "UTF-16 text (little-endian, without a byte-order mark)"
        if even.count(0) > 0.9 * len(even) and odd.count(0) < 0.1 * len(odd):
            return "UTF-16 text (big-endian, without a byte-order mark)"
    return None


RESAVE_UTF8 = "re-save the file as UTF-8 (e.g. in a text editor: Save As, encoding UTF-8)"
"""The fix for text files in an encoding msdata does not read."""


def decode_text(head: bytes) -> str | None:
    """The header bytes as text, or ``None`` when they look binary (NUL bytes, invalid UTF-8/Latin-1)."""
    if not head or b"\x00" in head:
        return None
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as err:
        # a multi-byte character cut at the end of the head is fine
        if err.start >= len(head) - 4:
            text = head[: err.start].decode("utf-8", errors="replace")
        else:
            return None
    # mostly printable?
    bad = sum(1 for c in text[:4096] if ord(c) < 32 and c not in "\r\n\t\f")
    if bad > 0.01 * max(1, min(len(text), 4096)):
        return None
    return text.lstrip("\ufeff")


class TomlTooDeepError(ValueError):
    """TOML text whose arrays or inline tables nest deeper than the parser can follow."""


def toml_loads(text: str) -> dict[str, Any]:
    """:func:`tomllib.loads`, with arrays or tables nested thousands of levels deep refused by a
    :class:`TomlTooDeepError` saying so (``tomllib`` recurses per level: a ``RecursionError``)."""
    import tomllib

    try:
        return tomllib.loads(text)
    except RecursionError:
        depth = level = 0
        for ch in text:
            level += (ch in "[{") - (ch in "]}")
            depth = max(depth, level)
        raise TomlTooDeepError(
            f"arrays or inline tables nested about {depth} levels deep (a manifest needs at most 3)"
        ) from None


def _bad_utf8(data: bytes) -> tuple[int, int, int, int] | None:
    """Where ``data`` first stops being UTF-8: (offset, byte, line, column), or ``None``."""
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = data[: err.start]
        line = before.count(b"\n") + 1
        return err.start, data[err.start], line, len(before) - (before.rfind(b"\n") + 1) + 1
    return None


def _bad_utf8_text(data: bytes) -> str | None:
    """``a byte that is not UTF-8 (0x..) on line L, column C``, or ``None`` for valid UTF-8."""
    bad = _bad_utf8(data)
    return (
        None
        if bad is None
        else f"a byte that is not UTF-8 (0x{bad[1]:02x}) on line {bad[2]}, column {bad[3]}"
    )


def undecodable_text(head: bytes) -> str | None:
    r"""A description of text that holds a byte that is not UTF-8, with its line and column, or
    ``None`` (valid UTF-8, or binary from its first byte).

    >>> undecodable_text(b"// Xsens\nAcc_X;Ac\xe3_Y\n1;2\n").split(":")[0]
    'text with a byte that is not UTF-8 (0xe3) on line 2, column 9'
    """
    if not head or b"\x00" in head:
        return None
    bad = _bad_utf8(head)
    if bad is None or bad[0] == 0 or bad[0] >= len(head) - 4 or decode_text(head[: bad[0]]) is None:
        return None
    damaged = "the file is damaged (bit flips, a cut copy) or in another encoding"
    return f"text with {_bad_utf8_text(head)}: {damaged}"


def cut_last_row(path: Path, delimiter: str, n_cells: int) -> str | None:
    """How the file's last row is cut, or ``None`` when the file ends with a line end or its last line
    holds every cell: the file ended in the middle of a row (copied while being written, a full disk).

    The caller leaves that row out with a ``truncated_row`` warning (:func:`truncated_row_finding`).
    """
    with path.open("rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 65536))
        tail = fh.read()
    if not tail or tail.endswith((b"\n", b"\r")):
        return None
    last = tail.rsplit(b"\n", 1)[-1].decode("utf-8", errors="replace")
    cells = len(last.split(delimiter)) if delimiter.strip() else len(last.split())
    if cells >= n_cells:
        return None
    return f"its last line holds {cells} of the header's {n_cells} cells and no line end"


def truncated_row_finding(path: Path, how: str) -> Finding:
    """The ``truncated_row`` warning for a file that ends in the middle of a row."""

    return Code.TRUNCATED_ROW.finding(
        f"the file ends in the middle of a row ({how}): that row is left out; the recording was cut "
        "(copied while it was being written, or the disk was full): check that the file is complete",
        source=str(path),
    )


def detect_delimiter(header_line: str) -> str:
    r"""The delimiter of a header line: tab, then semicolon, comma, space (first one present).

    >>> detect_delimiter("a;b;c"), detect_delimiter("a\tb c")
    (';', '\t')
    """
    for d in ("\t", ";", ","):
        if d in header_line:
            return d
    return " "


def sanitize_name(name: str) -> str:
    """A snake-case identifier for an extra channel: ``"FreeAcc_E" -> "freeacc_e"``.

    >>> sanitize_name("Mat[1][2]"), sanitize_name("Temp (°C)")
    ('mat_1_2', 'temp_c')
    """
    out = re.sub(r"[^0-9a-zA-Z]+", "_", name).strip("_").lower()
    return out or "column"


def check_choice(value: Any, choices: tuple[str, ...], what: str, where: str | None = None) -> str:
    """Validate a string option against its allowed values (case-insensitive); returns the canonical one."""
    if isinstance(value, str):
        for c in choices:
            if value.lower() == c.lower():
                return c
    raise ParameterError(
        describe(
            f"invalid value for option {what!r}",
            file=where,
            field=what,
            expected=" / ".join(repr(c) for c in choices),
            found=repr(value),
        )
    )


def require_finite_positive(value: Any, what: str, where: str | None = None) -> float:
    """A positive finite float option (e.g. ``rate_hz``) or a clear error."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not np.isfinite(v) or v <= 0:
        raise ParameterError(
            describe(
                f"invalid value for option {what!r}",
                file=where,
                field=what,
                expected="a positive number",
                found=repr(value),
            )
        )
    return v


def check_reference_frame(value: Any, where: str | None = None) -> str:
    """A ``reference_frame`` option: one of :data:`msdata.stream.REFERENCE_FRAMES` (case-insensitive).

    >>> check_reference_frame("nwu")
    'NWU'
    """
    return check_choice(value, REFERENCE_FRAMES, "reference_frame", where)


def topic_list(topic: str | Sequence[str] | None) -> list[str] | None:
    """A ``topic`` option as a list of topics (``None``: every IMU topic)."""
    if topic is None:
        return None
    return [topic] if isinstance(topic, str) else [str(t) for t in topic]


def same_topic(name: str, wanted: str) -> bool:
    """Whether a topic (or stream) ``name`` is the ``wanted`` one: equal, or equal up to the leading
    slash (``"imu/data"`` is ``"/imu/data"``).

    >>> same_topic("/imu/data", "imu/data"), same_topic("/imu/data", "/imu")
    (True, False)
    """
    return name == wanted or name.lstrip("/") == wanted.lstrip("/")


MAX_ANGLE_DEG = 360.0
"""Largest meaningful |angle| of an Euler-angle column, degrees: larger values are masked."""


def mask_angles(angles: NDArray[np.float64], what: str, where: str, *, degrees: bool) -> Finding | None:
    """Mask (NaN, in place, whole rows) Euler angles (in degrees when ``degrees``, else radians) that are
    infinite or beyond ±:data:`MAX_ANGLE_DEG`; the ``impossible_values`` finding, or ``None``."""

    limit = (MAX_ANGLE_DEG if degrees else np.radians(MAX_ANGLE_DEG)) * (1 + 1e-9)
    with np.errstate(invalid="ignore"):
        bad = (np.isinf(angles) | (np.abs(angles) > limit)).any(axis=1)
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    row = angles[i][np.isfinite(angles[i])]
    big = float(np.max(np.abs(row))) if row.size else float("inf")
    shown = f"{big if degrees else np.degrees(big):.3g}°"
    angles[bad] = np.nan
    return Code.IMPOSSIBLE_VALUES.finding(
        f"{int(bad.sum())} samples of {what} are infinite or beyond ±{MAX_ANGLE_DEG:g}° (the first in data "
        f"row {i + 1}: {shown}): masked (NaN)",
        int(bad.sum()),
        where,
    )


def data_line(path: Path, header_line: int, row: int, comment: str | None = None) -> int | None:
    """The 1-based line number in ``path`` of data row ``row`` (0-based) of a table whose header is on
    line ``header_line`` (1-based), skipping blank lines (and ``comment`` lines) as the CSV reader does;
    ``None`` when the file is shorter."""
    seen = -1
    try:
        with path.open("r", encoding="utf-8", errors="replace", newline=None) as fh:
            for no, line in enumerate(fh, start=1):
                if no <= header_line:
                    continue
                body = line.strip()
                if not body or (comment and body.startswith(comment)):
                    continue
                seen += 1
                if seen == row:
                    return no
    except OSError:
        return None
    return None


def not_text_error(path: Path, head: bytes, expected: str) -> FormatError:
    """The error for a file a text reader cannot decode: UTF-16 text (re-save as UTF-8), binary or
    empty content."""
    wide = utf16_text(head)
    if wide is not None:
        return FormatError(
            describe(
                "text in an encoding msdata does not read",
                file=path,
                expected=f"{expected} in UTF-8",
                found=wide,
                fix=RESAVE_UTF8,
            )
        )
    damaged = undecodable_text(head)
    if damaged is not None:
        return FormatError(
            describe("text that cannot be decoded", file=path, expected=f"{expected} in UTF-8", found=damaged)
        )
    found = "an empty file (0 bytes)" if not head else f"binary data starting with {head[:16].hex(' ')}"
    return FormatError(describe("not a text file", file=path, expected=expected, found=found))


def no_file_error(path: Path) -> FormatError:
    """The error for a path that does not exist."""
    return FormatError(
        describe(
            "no such file or directory",
            file=path,
            expected="an existing recording file or bag folder",
            found="nothing at this path",
        )
    )


# ------------------------------------------------------------------------ third-party exceptions
class DecodeError(ValueError):
    """File content msdata cannot decode: a message or schema that is not what its channel says (a
    field missing, a value that is no number, bytes that are not UTF-8)."""


CORRUPT_DATA_ERRORS: tuple[type[Exception], ...] = (
    AssertionError,
    ArithmeticError,
    LookupError,
    NameError,
    RuntimeError,
    ValueError,
    struct.error,
)
"""Built-in exceptions the libraries raise on corrupt input (rosbags' own ``assert``, ``struct`` /
zlib / lz4 / UTF-8 decoding, ids a broken index points to, mcap-ros2's vendored schema parser). They
mean a bad file only when raised inside the library (:func:`raised_in`); raised by msdata they are a
bug and propagate. ``TypeError`` and ``AttributeError`` are never taken for a bad file."""


def raised_in(err: BaseException, packages: Sequence[str]) -> bool:
    """Whether ``err`` was raised inside one of ``packages`` (top-level module names): the innermost
    frame of its traceback that belongs to msdata or to one of them belongs to one of them. Frames of
    other modules (the standard library, numpy, code a library generated) are passed over, so an error
    of ``struct`` or ``bz2`` called by the library counts as the library's."""
    owner = None
    tb = err.__traceback__
    while tb is not None:
        top = str(tb.tb_frame.f_globals.get("__name__", "")).split(".", 1)[0]
        if top == "msdata":
            owner = top
        elif top in packages:
            owner = "library"
        tb = tb.tb_next
    return owner == "library"


def _no_errors() -> tuple[type[BaseException], ...]:
    return ()


def defined_in(cls: type[BaseException], packages: Sequence[str]) -> bool:
    """Whether an exception class (or one of its bases) is defined in one of ``packages``."""
    return any(c.__module__.split(".", 1)[0] in packages for c in cls.__mro__ if c.__module__ != "builtins")


@dataclass(frozen=True)
class Library:
    """A third-party library a reader uses, and which exceptions mean "this file is broken".

    Attributes
    ----------
    packages
        Top-level module names of the library (and of those it calls whose errors it passes on), e.g.
        ``("mcap", "zstandard")``. Exceptions of classes defined there mean a broken file, and so do
        :data:`CORRUPT_DATA_ERRORS` raised inside them.
    errors
        Returns further exception classes (imported on first use) that mean a broken file wherever
        they are raised: ``OSError`` for a reader that reads the file itself, a library's errors that
        do not follow the package rule.
    """

    packages: tuple[str, ...]
    errors: Callable[[], tuple[type[BaseException], ...]] = _no_errors

    def failed_on_file(self, err: BaseException) -> bool:
        """Whether ``err`` says the file is broken (not an msdata error, not an msdata bug): one of
        :attr:`errors`, an exception of the library's own, or one of :data:`CORRUPT_DATA_ERRORS`
        raised inside :attr:`packages`."""
        if isinstance(err, MsdataError):
            return False
        if isinstance(err, self.errors()) or defined_in(type(err), self.packages):
            return True
        return isinstance(err, CORRUPT_DATA_ERRORS) and raised_in(err, self.packages)


def error_text(err: BaseException) -> str:
    """``"TypeName: message"`` of an exception (the type name alone without a message)."""
    msg = str(err).strip()
    return f"{type(err).__name__}: {msg}" if msg else type(err).__name__


@contextlib.contextmanager
def library_errors(
    path: Path | str,
    library: Library,
    failed: str,
    *,
    expected: str | None = None,
    found: Callable[[BaseException], str] = error_text,
    fix: Callable[[BaseException], str | None] | str | None = None,
) -> Iterator[None]:
    """The adapter from a library's exceptions to :class:`FormatError`.

    Inside the ``with`` block, an exception for which ``library.failed_on_file`` holds becomes a
    :class:`FormatError` (chained with ``from``) whose message names the file, what ``failed``,
    ``expected``, ``found(err)`` (default ``"TypeName: message"``) and ``fix`` (text, or a function of
    the exception). msdata's own errors and everything else (an msdata bug: ``TypeError``, or a
    ``ValueError`` raised by msdata's code) propagate unchanged.
    """
    try:
        yield
    except Exception as err:
        if not library.failed_on_file(err):
            raise
        hint = fix(err) if callable(fix) else fix
        raise FormatError(describe(failed, file=path, expected=expected, found=found(err), fix=hint)) from err


@dataclass
class Failure:
    """What a :func:`library_failure` block stopped at: the library's exception, or ``None``."""

    error: BaseException | None = None

    def text(self) -> str:
        """``"TypeName: message"`` of the exception (:func:`error_text`)."""
        return "" if self.error is None else error_text(self.error)


class _FailureBlock:
    """The context manager of :func:`library_failure` (a class: it runs once per message)."""

    __slots__ = ("failure", "library")

    def __init__(self, library: Library) -> None:
        self.library = library
        self.failure = Failure()

    def __enter__(self) -> Failure:
        return self.failure

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None, tb: Any) -> bool:
        if not isinstance(err, Exception) or not self.library.failed_on_file(err):
            return False  # no exception, msdata's own error or a bug: propagate
        self.failure.error = err
        return True


def library_failure(library: Library) -> contextlib.AbstractContextManager[Failure]:
    """The adapter's other form, for the failures a reader survives (a channel it skips, a summary it
    reads without): an exception for which ``library.failed_on_file`` holds ends the ``with`` block and
    is kept in the yielded :class:`Failure`; msdata's own errors and bugs propagate unchanged.

    >>> import json
    >>> with library_failure(Library(("json",))) as failure:
    ...     json.loads("{not json")
    >>> type(failure.error).__name__
    'JSONDecodeError'
    """
    return _FailureBlock(library)


def _pandas_empty() -> tuple[type[BaseException], ...]:
    import pandas as pd

    return (pd.errors.EmptyDataError,)


def _pandas_rows() -> tuple[type[BaseException], ...]:
    import pandas as pd

    return (pd.errors.ParserError, pd.errors.ParserWarning)


PANDAS_EMPTY = Library((), _pandas_empty)
"""pandas' "no columns to parse" (an empty table)."""
PANDAS_ROWS = Library((), _pandas_rows)
"""pandas' parser errors (rows that do not match the header), and the warning it would give when it
drops cells (made an error)."""


def _rows_found(err: BaseException) -> str:
    text = str(err).strip()
    m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", text)
    return f"{m.group(3)} cells on line {m.group(2)} (the header has {m.group(1)})" if m else text


def csv_float_options() -> dict[str, Any]:
    """The ``pandas.read_csv`` options that read a float back as the float64 it was written from:
    pandas 3.1 does by default (and deprecates the option); earlier releases need
    ``float_precision="round_trip"`` (their default parser is off by one unit in the last place for about
    a third of the values)."""
    import pandas as pd

    major, minor = (int(x) for x in pd.__version__.split(".")[:2])
    return {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}


def read_csv_checked(
    path: Path,
    kw: Mapping[str, Any],
    dtype: Any,
    *,
    empty: str,
    expected: str,
    fix: str,
    empty_found: str = "an empty table",
) -> tuple[pd.DataFrame, bool]:
    """``pandas.read_csv(path, dtype=dtype, **kw)`` with the readers' error handling.

    A first row longer than the header (pandas would drop cells with a warning) and rows that do not
    match the header raise :class:`FormatError` (``expected`` and ``fix`` name what the reader
    wanted); an empty table raises with ``empty``. When a column is not numeric the table is read
    again as text: the result is ``(frame, True)`` and the caller converts and names what is not
    numeric; otherwise ``(frame, False)``.
    """
    import pandas as pd

    exact = csv_float_options()

    def parse(dt: Any) -> pd.DataFrame:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            return pd.read_csv(path, dtype=dt, **exact, **kw)

    rows = "rows do not match the header"
    with (
        library_errors(path, PANDAS_EMPTY, empty, found=lambda _: empty_found),
        library_errors(path, PANDAS_ROWS, rows, expected=expected, found=_rows_found, fix=fix),
    ):
        try:
            return parse(dtype), False
        except UnicodeDecodeError:
            raise _damaged_text_error(path) from None
        except ValueError as err:
            if isinstance(err, pd.errors.ParserError):
                raise
            return parse(str), True  # a column that is not numeric: the caller names the cell


def _damaged_text_error(path: Path) -> FormatError:
    """The error for a text file with a byte that is not UTF-8 past its head: line and column named."""
    found = _bad_utf8_text(path.read_bytes()) or "a byte sequence that is not UTF-8"
    return FormatError(
        describe(
            "text that cannot be decoded",
            file=path,
            expected="UTF-8 text",
            found=found,
            fix="the file is damaged (bit flips, a cut copy) or in another encoding: copy it again from "
            "the logger, or re-save it as UTF-8",
        )
    )


# ------------------------------------------------------------------------------------------ writers
def absolute_ns(stream: Stream) -> NDArray[np.int64]:
    """The stream's times as absolute integer ns on its clock (``epoch_ns`` + t)."""
    return stream.epoch_ns + np.rint(np.asarray(stream.t) * 1e9).astype(np.int64)


def write_table(fh: Any, columns: dict[str, Any], delimiter: str, nan: str) -> None:
    """Write columns (numpy arrays or lists of strings) as delimited text without quoting (pyarrow)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    arrays = []
    for v in columns.values():
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            arr = pa.array(v, from_pandas=True)  # NaN -> null
        else:
            arr = pa.array(v)
        arrays.append(arr)
    table = pa.Table.from_arrays(arrays, names=[f"c{i}" for i in range(len(arrays))])
    opts = pcsv.WriteOptions(include_header=False, delimiter=delimiter, quoting_style="none")
    if nan != "":
        import pyarrow.compute as pc

        table = pa.Table.from_arrays(
            [
                pc.fill_null(pc.cast(c, pa.string()), nan) if pa.types.is_floating(c.type) else c
                for c in table.columns
            ],
            names=table.column_names,
        )
    fh.write((delimiter.join(columns) + "\n").encode())
    pcsv.write_csv(table, fh, write_options=opts)
