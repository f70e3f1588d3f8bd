"""What both reports share: the outputs they read (:class:`Outputs`), the PDF file, text tables,
findings summarised per code, provenance."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_path
from msdata.report._typeset import Table
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    EXPOSURE_MSI,
    LAT_FREQ_HZ,
    MSDV_Y_M_S1_5,
    MSI_COLUMNS,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    STATISTIC_MSI_ALIASES,
    XCORR_LAG_S,
    OutputLayout,
    msi_column,
    msi_params,
    parse_msi_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.backends.backend_pdf import PdfPages

__all__ = ["Outputs", "load_outputs"]

SIGNS = (
    "Sign conventions: vehicle and head axes x forward, y left, z up; lateral acceleration "
    "a_y > 0 points left; roll > 0 is right-hand about +x (right side down). Head roll is "
    "measured against the earth vertical. r(a_y, head roll) > 0: the head rolls with the "
    "centrifugal direction (passive); < 0: toward the curve centre."
)
RC = {
    # the PDF standard fonts (Helvetica, Courier): nothing to embed or subset and whole strings per
    # text, so pages are fast to write; their text extracts and searches like any other (WinAnsi
    # encoding: the reports write Latin-1 text, see msdata.report._layout.latin)
    "pdf.use14corefonts": True,
    "font.family": "sans-serif",
    "font.sans-serif": ["Helvetica"],
    "font.monospace": ["Courier"],
    "axes.unicode_minus": False,
    "font.weight": "medium",  # the weight the AFM metrics of Helvetica and Courier declare
    "axes.titleweight": "medium",
    "axes.labelweight": "medium",
    "figure.titleweight": "medium",
    "font.size": 8,
    "axes.titlesize": 9,
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "path.simplify": True,
}


@dataclass
class Outputs:
    """The files of one ``msdata run`` output folder, loaded (:class:`msdata.schema.OutputLayout`)."""

    out_dir: Path
    metrics: pd.DataFrame
    stats: pd.DataFrame
    findings: pd.DataFrame
    alignment: pd.DataFrame
    provenance: dict[str, Any]
    signals_data: dict[tuple[str, int, str], pd.DataFrame] | None = None
    drives: pd.DataFrame | None = None
    drive_signals_data: dict[tuple[str, str], pd.DataFrame] | None = None
    ratings: pd.DataFrame | None = None
    misc_fits: pd.DataFrame | None = None
    misc_courses: pd.DataFrame | None = None
    exposures: pd.DataFrame | None = None
    exposure_signals_data: dict[str, pd.DataFrame] | None = None

    @property
    def params(self) -> list[str]:
        """The parameter sets of the MSI columns."""
        return msi_params(self.metrics.columns)

    @property
    def msi_quantity(self) -> str:
        """The MSI quantity the statistics use (``slalom_peak`` unless the run chose another)."""
        q = str(self.provenance.get("configuration", {}).get("msi_quantity", "slalom_peak"))
        return STATISTIC_MSI_ALIASES.get(q, q)

    @property
    def head_roll_column(self) -> str:
        """The RMS head-roll column the statistics use (``head_roll_rms`` of the run)."""
        from msdata.stats import HEAD_ROLL_COLUMNS

        rms = self.provenance.get("configuration", {}).get("head_roll_rms", "demeaned")
        return HEAD_ROLL_COLUMNS.get(str(rms), RMS_HEAD_ROLL_DEMEANED_DEG)

    def msi_table(self) -> pd.DataFrame:
        """The table holding the statistics' MSI quantity (exposures or metrics)."""
        if self.msi_quantity in EXPOSURE_MSI:
            return self.exposures if self.exposures is not None else self.metrics.iloc[0:0]
        return self.metrics

    def exposure_signals(self, exposure: str) -> pd.DataFrame | None:
        """An exposure's signals table (the chained input and outputs, with the rest), or ``None``."""
        import pandas as pd

        if self.exposure_signals_data is not None:
            return self.exposure_signals_data.get(exposure)
        path = OutputLayout(self.out_dir).exposure_signals(exposure)
        return pd.read_parquet(path) if path.is_file() else None

    def signals(self, drive: str, run: int, role: str) -> pd.DataFrame | None:
        """A run's signals table, or ``None``."""
        import pandas as pd

        if self.signals_data is not None:
            return self.signals_data.get((drive, int(run), role))
        path = OutputLayout(self.out_dir).run_signals(drive, run, role)
        return pd.read_parquet(path) if path.is_file() else None

    def drive_signals(self, drive: str, role: str) -> pd.DataFrame | None:
        """A drive's signals table (with the rest), or ``None``."""
        import pandas as pd

        if self.drive_signals_data is not None:
            return self.drive_signals_data.get((drive, role))
        path = OutputLayout(self.out_dir).drive_signals(drive, role)
        return pd.read_parquet(path) if path.is_file() else None


def _read_csv(path: Path) -> pd.DataFrame:
    import pandas as pd

    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame()
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()


def load_outputs(out_dir: str | Path) -> Outputs:
    """Load the tables an output folder holds (error naming the missing file otherwise)."""
    import pandas as pd

    out = Path(out_dir)
    need = ["metrics.parquet", "provenance.json"]
    missing = [n for n in need if not (out / n).is_file()]
    if missing:
        raise ParameterError(
            describe(
                "not an msdata output folder",
                file=out,
                field=", ".join(missing),
                expected="the outputs of `msdata run`",
                found="missing",
                fix="run `msdata run SESSION --out DIR` first",
            )
        )
    layout = OutputLayout(out)
    stats_path = layout.table("stats", ".parquet")
    drives_path = layout.table("drives", ".parquet")

    def optional(path: Path) -> pd.DataFrame | None:
        return pd.read_parquet(path) if path.is_file() else None

    return Outputs(
        out_dir=out,
        metrics=pd.read_parquet(layout.table("metrics", ".parquet")),
        stats=pd.read_parquet(stats_path) if stats_path.is_file() else pd.DataFrame(),
        findings=_read_csv(layout.table("findings")),
        alignment=_read_csv(layout.table("alignment")),
        provenance=json.loads(layout.provenance.read_text(encoding="utf-8")),
        drives=pd.read_parquet(drives_path) if drives_path.is_file() else None,
        exposures=optional(layout.table("exposures", ".parquet")),
        ratings=optional(layout.table("ratings", ".parquet")),
        misc_fits=optional(layout.table("misc_fits", ".parquet")),
        misc_courses=optional(layout.misc_courses),
    )


# ---------------------------------------------------------------------- PDF file
@contextlib.contextmanager
def pdf_file(path: Path, title: str, subject: str, version: str) -> Iterator[PdfPages]:
    """A deterministic PDF (no dates; TrueType fonts, so the text can be extracted), written
    atomically."""
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    meta = {
        "Title": title,
        "Author": "msdata",
        "Subject": subject,
        "Keywords": "motion sickness; SVC model; head roll; Wilcoxon",
        "Creator": f"msdata {version}",
        "Producer": f"msdata {version} (matplotlib {matplotlib.__version__})",
        "CreationDate": None,
        "ModDate": None,
    }
    with (
        _quiet_font_lookup(),
        plt.rc_context(cast(Any, RC)),
        atomic_path(path) as tmp,
        PdfPages(tmp, metadata=meta) as pdf,
    ):
        yield pdf


@contextlib.contextmanager
def _quiet_font_lookup() -> Iterator[None]:
    """matplotlib also looks up a TrueType font for the standard fonts' names (for text metrics it
    does not use here) and warns that it found none; the PDF uses the standard fonts' own metrics."""
    import logging

    log = logging.getLogger("matplotlib.font_manager")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def warm_up() -> None:
    """Render one small page with the reports' settings in memory (nothing is kept or written).

    The batch runner's fork server calls it once (``msdata._warmup_report``) so that every worker starts
    with matplotlib's PDF and text machinery loaded."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    with _quiet_font_lookup(), plt.rc_context(cast(Any, RC)):
        fig, ax = plt.subplots()
        ax.plot([0.0, 1.0], [0.0, 1.0])
        ax.set_ylabel("a_y [m/s²] (+ = left)")
        fig.text(0.1, 0.1, "warm-up", family="monospace")
        with PdfPages(io.BytesIO()) as pdf:
            pdf.savefig(fig)
        plt.close(fig)


def fmt(v: Any, nd: int = 3) -> str:
    """Fixed ``nd`` decimals; a negative ``nd`` means ``|nd|`` significant digits."""
    if isinstance(v, float | np.floating):
        if not np.isfinite(v):
            return "nan"
        return f"{v:.{-nd}g}" if nd < 0 else f"{v:.{nd}f}"
    return str(v)


Column = tuple[str, str, int]
"""(column, header, decimals) of a table; a header may hold two lines (``\n``) and superscripts
(``m/s^{1.5}``)."""


CELL_COLUMNS: tuple[Column, ...] = (("condition", "condition", 0), ("role", "role", 0))
"""The identity columns of a condition × role: the first of every table of the reports."""
DURATION_COLUMN: Column = ("duration_s", "T\n[s]", 1)
"""A run's (or a recording's, an exposure's) duration."""
MOTION_COLUMNS: tuple[Column, ...] = (
    DURATION_COLUMN,
    (RMS_HEAD_ROLL_DEG, "RMS head roll\n[deg]", 2),
    (RMS_HEAD_ROLL_DEMEANED_DEG, "RMS about the\nrun mean [deg]", 2),
    (CORR_LAT_ACC_HEAD_ROLL, "r(a_y,\nhead roll)", 3),
    (XCORR_LAG_S, "lag\n[s]", 2),
    (RMS_LAT_ACC_M_S2, "RMS a_y\n[m/s²]", 2),
    (LAT_FREQ_HZ, "f_lat\n[Hz]", 3),
    (MSDV_Y_M_S1_5, "MSDV_y\n[m/s^{1.5}]", 2),
)
"""The head-motion columns of the reports' tables (per run, and means per condition × role)."""


def table_of(df: pd.DataFrame, cols: Sequence[Column], *, keys: int = 0) -> tuple[Table, list[str]]:
    """A typeset table of ``cols`` (those present; a missing value shows as "-"), the first ``keys``
    (identity) columns left-aligned and repeated when the table is split to fit the page; an identity
    column of long ids is shown as short keys, with the sentences that say which is which."""
    present = [c for c in cols if c[0] in df.columns]
    df, legend = _abbreviate(df, [c[0] for c in present[:keys]])
    rows = tuple(
        tuple(_cell(v, d) for v, (_, _, d) in zip(row, present, strict=True))
        for row in df[[c for c, _, _ in present]].itertuples(index=False)
    )
    return Table(tuple(h for _, h, _ in present), rows, text_cols=keys, keys=keys), legend


def _cell(v: Any, nd: int) -> str:
    text = fmt(v, nd)
    return "-" if text == "nan" else text


LONG_ID = 22


def _abbreviate(df: pd.DataFrame, columns: Sequence[str]) -> tuple[pd.DataFrame, list[str]]:
    """Ids longer than ``LONG_ID`` characters in ``columns`` replaced by ``<c>1``, ``<c>2``, …
    (``d1`` for drives), with the lines that say which is which."""
    legend: list[str] = []
    for col in columns:
        values = [str(v) for v in df[col]] if len(df) else []
        if not values or max(map(len, values)) <= LONG_ID:
            continue
        keys = {v: f"{col[0]}{k + 1}" for k, v in enumerate(dict.fromkeys(values))}
        df = df.assign(**{col: [keys[v] for v in values]})
        name = col.capitalize() if col.endswith("s") else f"{col.capitalize()}s"
        legend.append(f"{name}: " + "; ".join(f"{k} = {v}" for v, k in keys.items()) + ".")
    return df, legend


def human_data_text(params: Sequence[str]) -> str:
    """Each MSI set's error against human data (the McCauley 1976 2-h incidence grid), for every MSI
    table of the reports (:func:`msdata.svc.validation.human_data_error_text`), in one paragraph."""
    from msdata.svc.validation import human_data_error_text

    errors = "; ".join(human_data_error_text(p) for p in params)
    return f"Absolute scale: compare MSI between people and conditions, not as incidences. {errors}."


def modelled_roles_only(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` (rows with a ``role``) with each set's MSI emptied on the rows of a role the set does not
    model: a driver-gain set's on a passenger's rows (:func:`msdata.svc.params.models_role`), as the
    statistics and the group report's means leave them out."""
    from msdata.svc.params import modelled_rows

    out = df
    for c in df.columns:
        parsed = parse_msi_column(str(c))
        if parsed is None:
            continue
        off = ~modelled_rows(parsed[1], df["role"])
        if off.any():
            out = out.copy() if out is df else out
            out.loc[off, c] = np.nan
    return out


def driver_sets_text(params: Sequence[str]) -> str:
    """The sentence saying which of ``params`` model drivers only ("" when none does)."""
    from msdata.svc.params import models_role

    gains = [p for p in params if not models_role(p, "passenger")]
    if not gains:
        return ""
    return f"{', '.join(gains)}: a model of a driver, shown for drivers only."


def msi_cols(params: Sequence[str], quantities: Sequence[str]) -> list[Column]:
    """MSI columns of ``quantities`` for every set, headed ``<quantity>`` over ``<set>`` (``run peak`` /
    ``wada2018``, ``slalom peak`` / ``wada2018`` ...)."""
    return [(msi_column(q, p), f"{q.replace('_', ' ')}\n{p}", -4) for p in params for q in quantities]


# ---------------------------------------------------------------------- findings
SEVERITY_ORDER = {"critical": 0, "error": 1, "warning": 2, "info": 3}


def own_findings(findings: pd.DataFrame, metrics: pd.DataFrame, participant: str) -> pd.DataFrame:
    """The findings about ``participant``: of their drives, and not about the other occupant (a finding
    with a role belongs to whoever had that role in that drive; one without a role, e.g. the vehicle
    IMU's, to both)."""
    if not len(findings) or "drive" not in findings:
        return findings
    mine = metrics.loc[metrics["participant"] == participant, ["drive", "role"]].drop_duplicates()
    roles = {(str(d), str(r)) for d, r in mine.itertuples(index=False)}
    drives = {d for d, _ in roles}
    f = findings[findings["drive"].isin(drives)]
    if "role" not in f:
        return f
    keep = [
        not isinstance(r, str) or not r or (str(d), r) in roles
        for d, r in zip(f["drive"], f["role"], strict=True)
    ]
    return f[keep]


def findings_by_code(f: pd.DataFrame, *, examples: int = 3) -> list[str]:
    """One paragraph per finding code: the worst severity, the code × how many, the drives, and the
    first ``examples`` (drive, stream or source, message); ordered by worst severity, then code."""
    import pandas as pd

    if not len(f):
        return ["no data-quality findings"]
    g = f.assign(_o=f["severity"].map(SEVERITY_ORDER).fillna(9), _d=f["drive"].fillna("~"))
    groups = _rows_by_code(g.sort_values(["_o", "_d"], kind="stable"))
    order = sorted(groups, key=lambda c: (groups[c][0]["_o"], c))
    out = []
    for code in order:
        grp = groups[code]
        drives = sorted({str(r["drive"]) for r in grp if not pd.isna(r["drive"])})
        where = f" in drives {', '.join(drives[:6])}" + (
            f" and {len(drives) - 6} more" if len(drives) > 6 else ""
        )
        said = [f"{_where(r)}: {' '.join(str(r['message']).split())}" for r in grp[:examples]]
        more = f"; … and {len(grp) - examples} more (findings.csv)" if len(grp) > examples else ""
        head = f"{str(grp[0]['severity']).upper()} {code} × {len(grp)}{where if drives else ''}"
        out.append(f"{head}. E.g. {'; '.join(said)}{more}.")
    return out


def _rows_by_code(f: pd.DataFrame) -> dict[str, list[dict[Any, Any]]]:
    """The rows of ``f`` (as records, in ``f``'s order) of each code, codes in order of first
    appearance, rows without a code left out: ``groupby("code", sort=False)``'s groups, read with
    one ``to_dict`` for the whole table instead of one per group (6 ms each)."""
    import pandas as pd

    out: dict[str, list[dict[Any, Any]]] = {}
    for r in f.to_dict("records"):
        if not pd.isna(r["code"]):
            out.setdefault(str(r["code"]), []).append(r)
    return out


def _where(r: Mapping[Any, Any]) -> str:
    parts = []
    for key in ("drive", "stream"):
        v = r.get(key)
        if isinstance(v, str) and v:
            parts.append(v)
    run = r.get("run")
    if run is not None and not (isinstance(run, float) and np.isnan(run)) and str(run) not in ("<NA>", "nan"):
        parts.append(f"run {int(run)}")
    role = r.get("role")
    if isinstance(role, str) and role and not any(role in p for p in parts):
        parts.append(role)
    if not parts:
        src = r.get("source")
        parts.append(Path(src).name if isinstance(src, str) and src else "session")
    return " ".join(parts)


# ---------------------------------------------------------------------- provenance and conventions
SIGNS_LINES = [
    "Sign conventions: vehicle and head axes x forward, y left, z up (ISO 8855); a_y > 0 points left.",
    "Roll > 0 is right-hand about +x (right side down); head roll against the earth vertical.",
    "r(a_y, head roll) > 0: the head rolls with the centrifugal direction (passive); < 0: toward the centre.",
]


def provenance_lines(o: Outputs, drives: Sequence[str] | None = None) -> list[str]:
    """Version, command line, configuration, packages and the SHA-256 of the inputs (of ``drives``
    and the manifest only, when given)."""
    p = o.provenance
    conf = {
        k: v
        for k, v in p.get("configuration", {}).items()
        if k in ("params", "rate_hz", "msi_quantity", "head_roll_rms")
    }
    lines = [
        f"msdata version: {p.get('msdata_version')}",
        "command line:   " + " ".join(map(str, p.get("command_line", []))),
        "configuration:  " + json.dumps(conf, sort_keys=True),
        "session:        " + json.dumps(p.get("session", {}), sort_keys=True),
        "packages:       " + ", ".join(f"{k} {v}" for k, v in sorted(p.get("packages", {}).items())),
        "",
        "input files (SHA-256, first 16 hex digits):",
    ]
    for name, digest in sorted(p.get("inputs", {}).items()):
        if (
            drives is None
            or name == "session.toml"
            or any(d in Path(name).parts or d in name for d in drives)
        ):
            lines.append(f"  {digest[:16]}  {name}")
    return lines


def choices_line(o: Outputs) -> str:
    """What the statistics compare (the run's ``head_roll_rms`` and ``msi_quantity``, an alias named with
    the quantity it stands for), how they pair, which rows they leave out, and Holm's correction."""
    from msdata.stats import resolve_msi

    conf = o.provenance.get("configuration", {})
    asked = str(conf.get("msi_quantity", o.msi_quantity))
    try:
        quantity = resolve_msi(asked)
    except ParameterError:
        quantity = asked
    alias = f", i.e. {quantity!r}" if quantity != asked else ""
    stem = MSI_COLUMNS.get(quantity, quantity)
    pairing = str(conf.get("pairing", "participant"))
    unsound = "included (marked per test)" if conf.get("include_unsound") else "left out (named per test)"
    holm = "; Holm's correction within each family" if conf.get("holm") else ""
    return (
        f"The statistics compare head roll {o.head_roll_column} and the MSI {stem}__<set> "
        f"(msi_quantity = {asked!r}{alias}), one value per participant × condition × role; driver and "
        f"passenger paired by {pairing}; cells from drives with a critical finding {unsound}{holm}."
    )


def conditions_of(table: pd.DataFrame) -> list[str]:
    """The conditions of ``table`` in the statistics' order (:func:`msdata.stats.condition_order`:
    mild before hard, then the others as they first appear)."""
    from msdata.stats import condition_order

    return condition_order(table["condition"]) if len(table) and "condition" in table else []


def sort_conditions(
    table: pd.DataFrame, by: Sequence[str], order: Sequence[str] | None = None
) -> pd.DataFrame:
    """``table`` sorted by ``by`` (stable), its ``condition`` column in ``order`` (default
    :func:`conditions_of` ``table``; give the order of the table a summary was made from)."""
    rank = {c: k for k, c in enumerate(order if order is not None else conditions_of(table))}
    return table.sort_values(
        list(by), key=lambda s: s.map(rank) if s.name == "condition" else s, kind="stable"
    )


def durations_text(o: Outputs) -> str:
    """The mean durations of the runs (and drives) per condition, for the captions."""
    m = o.metrics
    parts = []
    if len(m) and "duration_s" in m:
        runs = m.drop_duplicates(["drive", "run"]).groupby("condition")["duration_s"].mean()
        text = ", ".join(f"{c} {runs[c]:.1f} s" for c in conditions_of(m) if c in runs.index)
        parts.append(f"runs last {text} on average")
    e = o.exposures
    if o.msi_quantity in EXPOSURE_MSI and e is not None and len(e) and "duration_s" in e:
        dd = e.groupby("condition")["duration_s"].mean()
        rest = float(e["rest_s"].iloc[0]) if "rest_s" in e else float("nan")
        parts.append(
            "exposures (all recordings of a participant in a condition and role) "
            + ", ".join(f"{c} {dd[c]:.0f} s" for c in conditions_of(e) if c in dd.index)
            + f", then {rest:g} s of rest"
        )
    return "; ".join(parts)
