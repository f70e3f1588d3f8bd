"""The layout of an Xsens MT Manager ASCII export (:mod:`msdata.io.xsens`): header and table.

The ``//`` header lines and their key/values (:func:`parse_header`), the column line and its delimiter,
the column names through the alias table (:data:`ALIASES`), the data rows as float64 columns; the
counters' moduli and the local frames a header names, shared by the reader and the writer.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import FormatError, describe
from msdata.io._common import (
    HEAD_BYTES,
    data_line,
    decode_text,
    detect_delimiter,
    not_text_error,
    read_csv_checked,
    read_head,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "ALIASES",
    "ALIAS_LOOKUP",
    "COORDINATE_SYSTEMS",
    "COUNTER_MODULUS",
    "STF_MODULUS",
    "STF_TICK_NS",
    "XSENS_COMMENT_KEYS",
    "Header",
    "has_columns",
    "map_columns",
    "norm_name",
    "parse_header",
    "parse_rate",
    "read_data",
    "read_header",
]

FloatArray = NDArray[np.float64]

COUNTER_MODULUS = 65536
STF_MODULUS = 2**32
STF_TICK_NS = 100_000  # SampleTimeFine: 0.1 ms

# canonical name -> accepted spellings (compared after removing case, spaces and underscores)
ALIASES: dict[str, tuple[str, ...]] = {
    "PacketCounter": ("PacketCounter", "Packet Counter", "Counter"),
    "SampleTimeFine": ("SampleTimeFine", "Sample Time Fine"),
    "SampleTimeCoarse": ("SampleTimeCoarse",),
    **{f"Acc_{a}": (f"Acc_{a}", f"Acc{a}", f"Acc {a}", f"Acceleration_{a}") for a in "XYZ"},
    **{f"Gyr_{a}": (f"Gyr_{a}", f"Gyr{a}", f"Gyro_{a}", f"Gyr {a}", f"RateOfTurn_{a}") for a in "XYZ"},
    **{f"Quat_q{i}": (f"Quat_q{i}", f"q{i}", f"Quat q{i}") for i in range(4)},
    "Roll": ("Roll", "Euler_X", "Roll_deg"),
    "Pitch": ("Pitch", "Euler_Y", "Pitch_deg"),
    "Yaw": ("Yaw", "Euler_Z", "Yaw_deg", "Heading"),
    **{f"Mat[{i}][{j}]": (f"Mat[{i}][{j}]", f"Mat_{i}{j}") for i in (1, 2, 3) for j in (1, 2, 3)},
}


XSENS_COMMENT_KEYS = (
    "mt manager",
    "update rate",
    "start time",
    "filter profile",
    "firmware version",
    "deviceid",
    "xda version",
    "coordinate system",
    "option flags",
)


def norm_name(name: str) -> str:
    return re.sub(r"[\s_]+", "", name.strip()).lower()


ALIAS_LOOKUP: dict[str, str] = {norm_name(a): canon for canon, alist in ALIASES.items() for a in alist}


def parse_header(text: str) -> tuple[int, dict[str, str], str | None]:
    """Split the start of an export into (number of ``//`` lines, header key/values, column line).

    >>> n, meta, cols = parse_header("// Update Rate: 100.0Hz\\nPacketCounter\\tAcc_X\\n1\\t2\\n")
    >>> n, meta["update rate"], cols
    (1, '100.0Hz', 'PacketCounter\\tAcc_X')
    """
    n = 0
    meta: dict[str, str] = {}
    column_line = None
    for line in text.splitlines():
        if line.startswith("//"):
            n += 1
            body = line[2:].strip()
            if ":" in body:
                k, v = body.split(":", 1)
                meta[k.strip().lower()] = v.strip()
            continue
        if not line.strip():
            n += 1  # blank line before the header: skip it too
            continue
        column_line = line.rstrip("\r\n")
        break
    return n, meta, column_line


def parse_rate(value: str, where: Path) -> float | None:
    m = re.search(r"([0-9]+(?:\.[0-9]*)?)", value)
    if not m:
        return None
    rate = float(m.group(1))
    if rate <= 0:
        raise FormatError(
            describe(
                "invalid Update Rate in the header",
                file=where,
                field="Update Rate",
                expected="a positive rate such as '100.0Hz'",
                found=repr(value),
            )
        )
    return rate


def _space_refusal(path: Path, text: str, n_skip: int, complete: bool) -> None:
    lines = text.splitlines()[n_skip + 1 : n_skip + 200]
    if not complete and lines:
        lines = lines[:-1]  # the last line of the head bytes may be cut
    bad = next((i for i, ln in enumerate(lines) if "  " in ln.strip("\r\n") or ln.startswith(" ")), None)
    if bad is not None:
        raise FormatError(
            describe(
                "space-delimited export with empty cells",
                file=path,
                field="delimiter",
                expected="no empty cells when the delimiter is a space",
                found=f"consecutive spaces in data line {n_skip + 2 + bad} (empty cells collapse, so "
                "values cannot be assigned to their columns safely)",
                fix="export again from MT Manager with the tab, comma or semicolon delimiter, or only "
                "with columns that are never empty",
            )
        )


def _read_table(
    path: Path, delimiter: str, n_skip: int, columns: list[str]
) -> tuple[pd.DataFrame, dict[str, str]]:
    """The data rows as float64 columns, and the non-numeric columns with their first bad cell."""
    import pandas as pd

    kw: dict[str, Any] = {
        "sep": delimiter,
        "skiprows": n_skip,
        "header": 0,
        "engine": "c",
        "index_col": False,
        "na_values": ["NaN", "nan", "NAN", "-NaN", ""],
        "keep_default_na": False,
        "skip_blank_lines": True,
    }

    df, as_text = read_csv_checked(
        path,
        kw,
        np.float64,
        empty="file has no column header line",
        empty_found="only comment lines",
        expected=f"{len(columns)} cells per row separated by {delimiter!r} like the header",
        fix="check the delimiter (option delimiter=) or repair the truncated/merged rows",
    )
    if not as_text:
        return df, {}
    # a non-numeric column: read as text, convert what is numeric, name what is not
    good: dict[str, FloatArray] = {}
    non_numeric: dict[str, str] = {}
    for c in df.columns:
        num = pd.to_numeric(df[c], errors="coerce")
        bad = num.isna() & df[c].notna()
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            line = data_line(path, n_skip + 1, i)
            where = f"on line {line} (data row {i + 1})" if line else f"in data row {i + 1}"
            non_numeric[str(c)] = f"{df[c].iloc[i]!r} {where}"
        else:
            good[str(c)] = num.to_numpy(dtype=np.float64)
    return pd.DataFrame(good), non_numeric


COORDINATE_SYSTEMS = ("ENU", "NWU", "NED")
"""The local frames an export's ``Coordinate system`` header line names (all of them
:data:`msdata.stream.REFERENCE_FRAMES`); the writer states one of them."""


@dataclass(frozen=True)
class Header:
    """The start of an export: ``//`` (and blank) lines to skip, their key/values, the column names
    and the delimiter."""

    n_skip: int
    meta: dict[str, str]
    columns: list[str]
    delimiter: str


def read_header(path: Path, delimiter: str | None) -> Header:
    """The header from the first bytes; a file that is no text, or has no column line, is refused."""
    head = read_head(path)
    text = decode_text(head)
    if text is None:
        raise not_text_error(path, head, "an Xsens ASCII export")
    n_skip, meta, column_line = parse_header(text)
    if column_line is None:
        raise FormatError(
            describe(
                "header only: no column header line",
                file=path,
                expected="a line of column names after the // lines, then data rows",
                found=f"{n_skip} comment lines and nothing else",
            )
        )
    delim = delimiter if delimiter is not None else detect_delimiter(column_line)
    if delim == " ":
        columns = column_line.split()
        _space_refusal(path, text, n_skip, complete=len(head) < HEAD_BYTES)
    else:
        columns = [c.strip() for c in column_line.split(delim)]
    return Header(n_skip, meta, columns, delim)


def has_columns(canon: Mapping[str, str], *names: str) -> bool:
    return all(n in canon for n in names)


def map_columns(path: Path, header: Header) -> dict[str, str]:
    """Canonical name → the file's column (the first of its aliases); incomplete acc/gyr axes and a
    header without any motion column are refused."""
    columns = header.columns
    canon: dict[str, str] = {}
    for c in columns:
        k = ALIAS_LOOKUP.get(norm_name(c))
        if k and k not in canon:
            canon[k] = c
    for q in ("Acc", "Gyr"):
        present = [a for a in "XYZ" if f"{q}_{a}" in canon]
        if 0 < len(present) < 3:
            raise FormatError(
                describe(
                    f"incomplete {q} columns",
                    file=path,
                    field=f"{q}_X/Y/Z",
                    expected="all three axes",
                    found=", ".join(canon[f"{q}_{a}"] for a in present) + f" (columns: {', '.join(columns)})",
                )
            )
    motion = any(has_columns(canon, f"{q}_X", f"{q}_Y", f"{q}_Z") for q in ("Acc", "Gyr"))
    orientation = (
        has_columns(canon, *(f"Quat_q{i}" for i in range(4)))
        or has_columns(canon, "Roll", "Pitch", "Yaw")
        or "Mat[1][1]" in canon
    )
    if not motion and not orientation:
        raise _no_motion_error(path, header)
    return canon


def _no_motion_error(path: Path, header: Header) -> FormatError:
    columns, one = header.columns, len(header.columns) == 1
    return FormatError(
        describe(
            "no motion columns found",
            file=path,
            field="header",
            expected="Acc_X/Y/Z, Gyr_X/Y/Z, Quat_q0..q3, Roll/Pitch/Yaw or Mat[i][j] columns",
            found=("a single column " + repr(columns[0][:80]) if one else "columns " + ", ".join(columns)),
            fix=(
                f"the delimiter {header.delimiter!r} does not split the header: pass the right delimiter="
                if one
                else "check that this is an Xsens export, or read it with format='columns' and a column map"
            ),
        )
    )


def read_data(path: Path, header: Header, canon: Mapping[str, str]) -> tuple[pd.DataFrame, dict[str, str]]:
    """The data rows (float64 columns) and the non-numeric columns with their first bad cell; no data
    rows, or a non-numeric cell in a column the reader maps, is refused."""
    df, non_numeric = _read_table(path, header.delimiter, header.n_skip, header.columns)
    # drop unnamed trailing columns (a delimiter at the end of each line)
    for c in list(df.columns):
        if str(c).startswith("Unnamed") and df[c].isna().all():
            del df[c]
    if len(df) == 0:
        raise FormatError(
            describe(
                "header only: no data rows",
                file=path,
                expected="at least one data row after the column header",
                found="the column header and nothing else",
            )
        )
    for c in canon.values():
        if c in non_numeric:
            raise FormatError(
                describe(
                    "non-numeric value in a numeric column",
                    file=path,
                    field=c,
                    expected="numbers (empty or NaN for missing)",
                    found=non_numeric[c],
                    fix="check the delimiter and the decimal separator (a decimal comma needs "
                    "delimiter=';' or tab)",
                )
            )
    return df, non_numeric
