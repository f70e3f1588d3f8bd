"""The table of a column-map CSV (:mod:`msdata.io.columns`): where it is and how it is read.

The header line (after ``skip_rows``, empty and comment lines), the delimiter (the map's or detected),
the check that no row is longer than the header, the column-name lookup (exact, else a unique
case-insensitive match), reading the needed columns and naming the file line of a data row.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import FormatError, describe
from msdata.io._common import data_line, detect_delimiter, read_csv_checked
from msdata.io.columnmap import ColumnMap, header_line, split_header

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Layout", "Lookup", "file_layout", "read_table", "where_row"]


class Lookup:
    """Column-name lookup: exact (after stripping), else a unique case-insensitive match."""

    def __init__(self, columns: list[str]) -> None:
        self.columns = columns
        self.exact = {c.strip(): c for c in columns}
        low: dict[str, list[str]] = {}
        for c in columns:
            low.setdefault(c.strip().lower(), []).append(c)
        self.low = low

    def get(self, name: str) -> str | None:
        if name.strip() in self.exact:
            return self.exact[name.strip()]
        cands = self.low.get(name.strip().lower(), [])
        return cands[0] if len(cands) == 1 else None


def _check_row_lengths(
    path: Path, text: str, *, header_index: int, ncols: int, delim: str, complete: bool
) -> None:
    """Compare the cell count of the first data lines with the header (the head bytes only).

    Space-delimited lines with another count mean collapsed empty cells (refused); longer lines with a
    real delimiter mean shifted cells (refused; pandas would drop them silently with ``usecols``).
    """
    lines = text.splitlines()[header_index + 1 : header_index + 500]
    if not complete and lines:
        lines = lines[:-1]  # the last line of the head bytes may be cut
    for i, ln in enumerate(lines):
        if not ln.strip():
            continue
        line_no = header_index + 2 + i
        if delim == " ":
            if len(ln.split()) != ncols:
                raise FormatError(
                    describe(
                        "space-delimited file with empty cells",
                        file=path,
                        field="delimiter",
                        expected=f"{ncols} values on every line, like the header",
                        found=f"{len(ln.split())} values on line {line_no} (empty cells collapse when the "
                        "delimiter is a space, so values cannot be assigned to their columns)",
                        fix="write the file with a comma, semicolon or tab delimiter, or fill the empty "
                        "cells with NaN",
                    )
                )
            continue
        cells = ln.split(delim)
        if len(cells) > ncols and any(c.strip() for c in cells[ncols:]):
            raise FormatError(
                describe(
                    "rows do not match the header",
                    file=path,
                    expected=f"{ncols} cells per row separated by {delim!r}, like the header",
                    found=f"{len(cells)} cells on line {line_no}",
                    fix="check the delimiter (option delimiter=) and repair merged rows",
                )
            )


def _first_long_row(
    path: Path, *, header_index: int, ncols: int, delim: str, comment: str | None
) -> tuple[int, int] | None:
    """(1-based line, cells) of the first data line of the whole file with non-empty cells beyond the
    header's ``ncols``, or ``None``. pandas drops such cells silently when it reads only some columns, so
    every line is checked (delimiters counted with NumPy; only the longer lines are split)."""
    if len(delim) != 1 or ord(delim) > 127:
        return None
    data = path.read_bytes()
    b = np.frombuffer(data, dtype=np.uint8)
    ends = np.append(np.flatnonzero(b == 10), b.size)
    per_line = np.diff(np.concatenate([[0], np.searchsorted(np.flatnonzero(b == ord(delim)), ends)]))
    for k in np.flatnonzero(per_line > ncols - 1):
        if k <= header_index:
            continue
        start = 0 if k == 0 else int(ends[k - 1]) + 1
        cells = data[start : int(ends[k])].decode("utf-8", errors="replace").rstrip("\r").split(delim)
        if comment and cells[0].lstrip().startswith(comment):
            continue
        if any(c.strip() for c in cells[ncols:]):
            return int(k) + 1, len(cells)
    return None


@dataclass(frozen=True)
class Layout:
    """Where the table is: the header's columns, its delimiter and its line (0-based)."""

    columns: list[str]
    delimiter: str
    header_index: int

    def listing(self) -> str:
        """The header's columns for error messages (the first 40)."""
        if len(self.columns) > 40:
            return ", ".join(repr(c) for c in self.columns[:40]) + f", ... ({len(self.columns)} columns)"
        return ", ".join(repr(c) for c in self.columns)


def file_layout(path: Path, text: str, cm: ColumnMap, *, complete: bool) -> Layout:
    """The header line (after ``skip_rows``, empty and comment lines), the delimiter (the map's or
    detected) and the check that no row is longer than the header."""
    header = header_line(text, cm.comment, cm.skip_rows)
    if header is None:
        raise FormatError(
            describe(
                "no header line",
                file=path,
                expected="a line of column names",
                found="only empty or comment lines",
            )
        )
    delim = cm.delimiter or detect_delimiter(header)
    columns = split_header(header, delim)
    lines = text.splitlines()
    header_index = cm.skip_rows + next(i for i, ln in enumerate(lines[cm.skip_rows :]) if ln == header)
    ncols = len(columns)
    _check_row_lengths(path, text, header_index=header_index, ncols=ncols, delim=delim, complete=complete)
    if delim != " ":
        long_row = _first_long_row(
            path, header_index=header_index, ncols=ncols, delim=delim, comment=cm.comment
        )
        if long_row is not None:
            raise FormatError(
                describe(
                    "rows do not match the header",
                    file=path,
                    expected=f"{ncols} cells per row separated by {delim!r}, like the header",
                    found=f"{long_row[1]} cells on line {long_row[0]}",
                    fix="check the delimiter (option delimiter=) and repair merged rows",
                )
            )
    return Layout(columns, delim, header_index)


def read_table(path: Path, *, layout: Layout, cm: ColumnMap, needed: Mapping[str, str]) -> pd.DataFrame:
    """The needed columns of the table (numbers as float64, text columns as str); a non-numeric cell in
    a numeric column is refused with its line."""
    import pandas as pd

    delim, header_index, columns = layout.delimiter, layout.header_index, layout.columns

    dtype: dict[str, Any] = {c: (str if k == "str" else np.float64) for c, k in needed.items()}
    kw: dict[str, Any] = {
        "sep": r"\s+" if delim == " " else delim,
        "skiprows": header_index,
        "header": 0,
        "engine": "c",
        "index_col": False,
        "usecols": list(needed),
        "na_values": ["NaN", "nan", "NA", "N/A", ""],
        "keep_default_na": False,
        "comment": cm.comment if cm.comment and len(cm.comment) == 1 else None,
        "skipinitialspace": True,
    }

    df, as_text = read_csv_checked(
        path,
        kw,
        dtype,
        empty="no header line",
        expected=f"{len(columns)} cells per row separated by {delim!r}",
        fix="check the delimiter (option delimiter=) and repair truncated or merged rows",
    )
    if not as_text:
        return df
    text_df = df
    for c, kind in needed.items():
        if kind != "num":
            continue
        num = pd.to_numeric(text_df[c], errors="coerce")
        bad = num.isna() & text_df[c].notna()
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise FormatError(
                describe(
                    "non-numeric value in a numeric column",
                    file=path,
                    field=c,
                    expected="numbers (empty or NaN for missing)",
                    found=f"{text_df[c].iloc[i]!r} {where_row(path, cm, header_index, i)}",
                    fix="check the delimiter and the decimal separator",
                )
            )
        text_df[c] = num.astype(np.float64)
    return text_df


def where_row(path: Path, cm: ColumnMap, header_index: int, row: int) -> str:
    """``"on line L (data row r)"`` for data row ``row`` (0-based) of the table."""
    comment = cm.comment if cm.comment and len(cm.comment) == 1 else None
    line = data_line(path, header_index + 1, row, comment)
    return f"on line {line} (data row {row + 1})" if line else f"in data row {row + 1}"
