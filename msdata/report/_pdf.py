"""Assemble the per-participant and group PDF reports from the files of an output folder."""

from __future__ import annotations

import contextlib
import json
import textwrap
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_path
from msdata.report._figures import (
    plot_condition_timeseries,
    plot_misc_ratings,
    plot_msi_courses,
    plot_param_comparison,
    plot_role_comparison,
    plot_roll_scatter,
)
from msdata.schema import OutputLayout, misc_params, msi_column, msi_params

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.backends.backend_pdf import PdfPages

__all__ = ["Outputs", "load_outputs", "write_group_report", "write_participant_report"]

A4 = (8.27, 11.69)
SIGNS = (
    "Sign conventions: vehicle and head axes x forward, y left, z up; lateral acceleration "
    "a_y > 0 points left; roll > 0 is right-hand about +x (right side down). Head roll is "
    "measured against the earth vertical. r(a_y, head roll) > 0: the head rolls with the "
    "centrifugal direction (passive); < 0: toward the curve centre."
)
RC = {
    "pdf.fonttype": 42,  # TrueType: text stays extractable and searchable
    "font.family": "DejaVu Sans",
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

    @property
    def params(self) -> list[str]:
        """The parameter sets of the MSI columns."""
        return msi_params(self.metrics.columns)

    @property
    def msi_quantity(self) -> str:
        """The MSI quantity the statistics use (``drive_peak`` unless the run chose another)."""
        return str(self.provenance.get("configuration", {}).get("msi_quantity", "drive_peak"))

    @property
    def head_roll_column(self) -> str:
        """The RMS head-roll column the statistics use (``head_roll_rms`` of the run)."""
        from msdata.stats import HEAD_ROLL_COLUMNS

        rms = self.provenance.get("configuration", {}).get("head_roll_rms", "demeaned")
        return HEAD_ROLL_COLUMNS.get(str(rms), "rms_head_roll_demeaned_deg")

    def msi_table(self) -> pd.DataFrame:
        """The table holding the statistics' MSI quantity (drives or metrics)."""
        if self.msi_quantity.startswith("drive"):
            return self.drives if self.drives is not None else self.metrics.iloc[0:0]
        return self.metrics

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
        ratings=optional(layout.table("ratings", ".parquet")),
        misc_fits=optional(layout.table("misc_fits", ".parquet")),
        misc_courses=optional(layout.misc_courses),
    )


# ---------------------------------------------------------------------- PDF helpers
@contextlib.contextmanager
def _pdf(path: Path, title: str, subject: str, version: str) -> Iterator[PdfPages]:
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
    with plt.rc_context(cast(Any, RC)), atomic_path(path) as tmp, PdfPages(tmp, metadata=meta) as pdf:
        yield pdf


def _save(pdf: PdfPages, fig: Any) -> None:
    import matplotlib.pyplot as plt

    pdf.savefig(fig)
    plt.close(fig)


def _text_pages(
    pdf: PdfPages,
    title: str,
    lines: Sequence[str],
    *,
    fontsize: float = 7.5,
    per_page: int = 78,
    header: Sequence[str] = (),
) -> None:
    """Monospace text pages (tables, findings, provenance), continued over pages as needed."""
    import matplotlib.pyplot as plt

    wrapped: list[str] = []
    for line in lines:
        wrapped += textwrap.wrap(line, 110, subsequent_indent="    ", drop_whitespace=False) or [""]
    body = per_page - len(header) - 3
    chunks = [wrapped[i : i + body] for i in range(0, max(len(wrapped), 1), body)] or [[]]
    for k, chunk in enumerate(chunks):
        fig = plt.figure(figsize=A4)
        cont = f" (continued, {k + 1}/{len(chunks)})" if len(chunks) > 1 else ""
        fig.text(0.06, 0.965, title + cont, fontsize=12, weight="bold", va="top")
        y = 0.94
        for h in header:
            fig.text(0.06, y, h, fontsize=8, va="top")
            y -= 0.016
        fig.text(
            0.06,
            y - 0.005,
            "\n".join(chunk),
            fontsize=fontsize,
            family="DejaVu Sans Mono",
            va="top",
            linespacing=1.25,
        )
        _save(pdf, fig)


def _fmt(v: Any, nd: int = 3) -> str:
    """Fixed ``nd`` decimals; a negative ``nd`` means ``|nd|`` significant digits."""
    if isinstance(v, float | np.floating):
        if not np.isfinite(v):
            return "nan"
        return f"{v:.{-nd}g}" if nd < 0 else f"{v:.{nd}f}"
    return str(v)


def _table(df: pd.DataFrame, cols: Sequence[tuple[str, str, int]]) -> list[str]:
    """Fixed-width text table: (column, header, decimals)."""
    present = [(c, h, d) for c, h, d in cols if c in df.columns]
    widths = [max(len(h), *(len(_fmt(v, d)) for v in df[c])) if len(df) else len(h) for c, h, d in present]
    out = ["  ".join(h.rjust(w) for (_, h, _), w in zip(present, widths, strict=True))]
    out.append("  ".join("-" * w for w in widths))
    for _, row in df.iterrows():
        out.append("  ".join(_fmt(row[c], d).rjust(w) for (c, _, d), w in zip(present, widths, strict=True)))
    return out


def _motion_cols() -> list[tuple[str, str, int]]:
    return [
        ("condition", "cond", 0),
        ("run", "run", 0),
        ("role", "role", 0),
        ("drive", "drive", 0),
        ("rms_head_roll_deg", "RMS roll[deg]", 2),
        ("rms_head_roll_demeaned_deg", "RMS-mean[deg]", 2),
        ("corr_lat_acc_head_roll", "r(ay,roll)", 3),
        ("xcorr_lag_s", "lag[s]", 2),
        ("rms_lat_acc_m_s2", "RMS ay[m/s2]", 2),
        ("lat_freq_hz", "f_lat[Hz]", 3),
        ("msdv_y_m_s1_5", "MSDVy[m/s1.5]", 2),
    ]


def _msi_cols(params: Sequence[str]) -> list[tuple[str, str, int]]:
    cols = []
    for p in params:
        cols.append((msi_column("run_end", p), f"run end {p}", -4))
        cols.append((msi_column("run_peak", p), f"run peak {p}", -4))
    return cols


def _drive_msi_cols(params: Sequence[str]) -> list[tuple[str, str, int]]:
    cols = []
    for p in params:
        cols.append((msi_column("drive_end", p), f"drive end {p}", -4))
        cols.append((msi_column("drive_peak", p), f"drive peak {p}", -4))
    return cols


def _drive_lines(o: Outputs, participant: str | None = None) -> list[str]:
    """The drive MSI table (the model over the whole drive, then rest), for one participant or all."""
    d = o.drives
    if d is None or not len(d):
        return []
    if participant is not None:
        d = d[d["participant"] == participant]
    cols = [
        ("condition", "cond", 0),
        ("role", "role", 0),
        ("drive", "drive", 0),
        ("duration_s", "T[s]", 1),
        *_drive_msi_cols(o.params),
    ]
    return [
        "Predicted MSI per drive [%] (model run over the whole recording from its first still sample, then",
        f"{d['rest_s'].iloc[0]:g} s of rest; end = at the last sample, peak = maximum with the rest):",
        *_table(d.sort_values(["condition", "role", "drive"]), cols),
        "",
    ]


def _provenance_lines(o: Outputs, drives: Sequence[str] | None = None) -> list[str]:
    p = o.provenance
    lines = [
        f"msdata version: {p.get('msdata_version')}",
        "command line:   " + " ".join(map(str, p.get("command_line", []))),
        "configuration:  "
        + json.dumps(
            {k: v for k, v in p.get("configuration", {}).items() if k in ("params", "rate_hz")},
            sort_keys=True,
        ),
        "session:        " + json.dumps(p.get("session", {}), sort_keys=True),
        "",
        "package versions:",
    ]
    lines += [f"  {k:<20} {v}" for k, v in sorted(p.get("packages", {}).items())]
    lines += ["", "input files (SHA-256):"]
    inputs = p.get("inputs", {})
    for name, digest in sorted(inputs.items()):
        if drives is None or name == "session.toml" or any(d in name for d in drives):
            lines.append(f"  {digest[:16]}…  {name}")
    return lines


def _findings_lines(f: pd.DataFrame, full: Sequence[str] | None = None) -> list[str]:
    """One line per finding; with ``full``, only those severities in full and the rest counted."""
    if not len(f):
        return ["no data-quality findings"]
    if full is not None:
        rest = f[~f["severity"].isin(full)]
        f = f[f["severity"].isin(full)]
        counts = rest.groupby(["severity", "code"]).size()
        tail = ["", "Other findings (in findings.csv), per severity and code:"] + [
            f"  {str(k[0]).upper():<8} {k[1]!s:<24} {n:>4}"
            for k, n in zip(counts.index.tolist(), counts.tolist(), strict=True)
        ]
        return [*(_findings_lines(f) if len(f) else ["no warnings or errors"]), *(tail if len(rest) else [])]
    order = {"critical": 0, "error": 1, "warning": 2, "info": 3}
    f = f.assign(_o=f["severity"].map(order)).sort_values(["_o", "drive", "code"], kind="stable")
    lines = []
    for r in f.to_dict("records"):
        src = r.get("source")
        src = Path(src).name if isinstance(src, str) and ("/" in src or "\\" in src) else src
        where = " ".join(str(x) for x in (r.get("drive"), src) if isinstance(x, str) and x)
        c = r.get("count")
        cnt = f" (count {int(c)})" if isinstance(c, int | float) and np.isfinite(c) else ""
        lines.append(f"{str(r['severity']).upper():<8} {r['code']!s:<22} {where}: {r['message']}{cnt}")
    return lines


def _findings_summary(f: pd.DataFrame) -> list[str]:
    """Counts per severity and code (with the drives concerned), then every critical and error
    finding in full; the rest is in ``findings.csv`` and the participants' reports."""
    if not len(f):
        return ["no data-quality findings"]
    lines = [
        "Findings per severity and code (all of them: findings.csv; per participant: their reports):",
        "",
    ]
    order = {"critical": 0, "error": 1, "warning": 2, "info": 3}
    g = f.assign(_o=f["severity"].map(order), drive=f["drive"].fillna("-"))
    for (_, sev, code), grp in g.groupby(["_o", "severity", "code"], sort=True):
        drives = sorted({str(d) for d in grp["drive"]})
        shown = ", ".join(drives[:8]) + (f" and {len(drives) - 8} more" if len(drives) > 8 else "")
        lines.append(f"{str(sev).upper():<8} {code!s:<24} {len(grp):>4}  drives: {shown}")
    serious = g[g["severity"].isin(["critical", "error"])]
    if len(serious):
        lines += ["", "Critical and error findings:", *_findings_lines(serious.drop(columns="_o"))]
    return lines


def _choices(o: Outputs) -> str:
    from msdata.schema import MSI_COLUMNS

    return f"head roll {o.head_roll_column}; MSI {MSI_COLUMNS[o.msi_quantity]}__<set> ({o.msi_quantity})"


def _drive_means(o: Outputs) -> list[str]:
    d = o.drives
    if d is None or not len(d):
        return []
    means = d.groupby(["condition", "role"]).mean(numeric_only=True).reset_index()
    return [
        "Predicted MSI per drive [%] (model over the whole drive, then rest), mean over drives:",
        *_table(means, [("condition", "cond", 0), ("role", "role", 0), *_drive_msi_cols(o.params)]),
        "",
    ]


# ---------------------------------------------------------------------- participant report
def write_participant_report(
    out_dir: str | Path, participant: str, *, outputs: Outputs | None = None
) -> Path:
    """Write ``reports/<participant>.pdf``: who/when/conditions and the metrics of both roles, the
    time series of every run, head roll vs a_y, the MSI time courses, findings and provenance."""
    import matplotlib.pyplot as plt

    o = outputs if outputs is not None else load_outputs(out_dir)
    m = o.metrics
    mine = m[m["participant"] == participant] if len(m) else m
    if not len(mine):
        raise ParameterError(
            describe(
                "no such participant in the metrics",
                file=o.out_dir / "metrics.parquet",
                field="participant",
                expected=", ".join(sorted(m["participant"].unique())),
                found=repr(participant),
            )
        )
    version = str(o.provenance.get("msdata_version", ""))
    sess = o.provenance.get("session", {})
    params = o.params
    path = o.out_dir / "reports" / f"{participant}.pdf"
    drives = sorted(mine["drive"].unique())
    with _pdf(
        path,
        f"msdata report: participant {participant}",
        f"session {sess.get('name')}, participant {participant}",
        version,
    ) as pdf:
        # --- page 1: who, when, conditions, metrics table
        meta = o.provenance.get("resolved_manifest", {}).get("participants", {}).get(participant, {})
        info = [
            f"Participant: {participant}   "
            + "   ".join(f"{k}: {v}" for k, v in sorted((meta.get("metadata") or {}).items())),
            f"Session: {sess.get('name')}   date: {sess.get('date') or 'not given'}",
            "Conditions: " + ", ".join(sorted(mine["condition"].unique())),
            "Drives as driver: " + ", ".join(sorted(mine.loc[mine.role == "driver", "drive"].unique())),
            "Drives as passenger: " + ", ".join(sorted(mine.loc[mine.role == "passenger", "drive"].unique())),
            "",
        ]
        ordered = mine.sort_values(["condition", "role", "run"])
        msi_cols = _msi_cols(params)
        means = ordered.groupby(["condition", "role"], sort=True).mean(numeric_only=True).reset_index()
        lines = [
            *info,
            "Head motion per run (head roll w.r.t. the earth vertical; r and lag: vehicle a_y vs head roll,",
            "lag > 0 = head after vehicle):",
            *_table(ordered, _motion_cols()),
            "",
            *_drive_lines(o, participant),
            "Predicted MSI per run, 6-DOF SVC model [%] (model over the run's window only: end = at the end",
            "of the run; peak = maximum when the run is followed by rest; depends on the window edges):",
            *_table(ordered, [("condition", "cond", 0), ("run", "run", 0), ("role", "role", 0), *msi_cols]),
            "",
            "Means over runs:",
            *_table(means, [c for c in _motion_cols() if c[0] not in ("run", "drive")]),
            "",
            *_table(means, [("condition", "cond", 0), ("role", "role", 0), *msi_cols]),
            "",
            *textwrap.wrap(SIGNS, 110),
        ]
        _text_pages(pdf, f"Participant {participant}: head motion and predicted motion sickness", lines)

        # --- time series: one page per condition, one column per run, shared time axis per run
        scatter: dict[tuple[str, str], list[pd.DataFrame]] = {}
        courses: dict[tuple[str, str], list[tuple[int, pd.DataFrame]]] = {}
        for cond_key, cgrp in mine.groupby("condition", sort=True):
            cond = str(cond_key)
            runs = []
            for run_key, grp in cgrp.groupby("run", sort=True):
                run = int(cast(int, run_key))
                sig: dict[str, pd.DataFrame | None] = {}
                for role in ("driver", "passenger"):
                    rows = grp[grp["role"] == role]
                    sg = o.signals(str(rows["drive"].iloc[0]), run, role) if len(rows) else None
                    sig[role] = sg
                    if sg is not None:
                        scatter.setdefault((cond, role), []).append(sg)
                        courses.setdefault((cond, role), []).append((run, sg))
                runs.append((run, sig["driver"], sig["passenger"]))
            _save(
                pdf,
                plot_condition_timeseries(
                    runs,
                    title=f"Participant {participant}, {cond} condition: vehicle and head per run "
                    "(time since run start)",
                ),
            )
        if scatter:
            _save(
                pdf,
                plot_roll_scatter(
                    scatter,
                    title=f"Participant {participant}: head roll vs vehicle lateral acceleration (all runs)",
                ),
            )
            _save(
                pdf,
                plot_msi_courses(
                    courses,
                    params,
                    title=f"Participant {participant}: predicted MSI (6-DOF SVC model) "
                    "per run and parameter set",
                ),
            )
        _misc_page(pdf, o, participant)
        # --- findings and provenance
        f = o.findings
        mine_f = f[f["drive"].isin(drives)] if len(f) and "drive" in f else f
        _text_pages(
            pdf,
            f"Participant {participant}: data-quality findings",
            _findings_lines(mine_f, full=("critical", "error", "warning")),
            header=[f"drives {', '.join(drives)}"],
        )
        _text_pages(pdf, "Provenance", _provenance_lines(o, drives))
    plt.close("all")
    return path


def _misc_page(pdf: PdfPages, o: Outputs, participant: str) -> None:
    """The predicted-vs-rated MISC figure of a participant (when they have ratings): one panel per drive
    × role, the personal model's fitted values beside the published set's."""
    r = o.ratings
    if r is None or not len(r):
        return
    mine = r[(r["participant"] == participant) & r["phase"].isin(["motion", "rest"])]
    if not len(mine):
        return
    sets = misc_params(mine.columns, "misc_at_rating")
    panels = []
    for (drive, role), rated in mine.groupby(["drive", "role"], sort=True):
        c = o.misc_courses
        course = (
            c[(c["drive"] == drive) & (c["role"] == role) & (c["participant"] == participant)]
            if c is not None
            else None
        )
        panels.append((str(drive), str(role), o.drive_signals(str(drive), str(role)), rated, course))
    fits = o.misc_fits
    note = ""
    if fits is not None and len(fits):
        row = fits[fits["participant"] == participant]
        if len(row):
            x = row.iloc[0]
            note = (
                f"; personal model: b = {x['b_m_s2']:.3g} m/s², K = {x['K']:.3g}, β₁ = {x['beta1_s']:.3g} s, "
                f"β₂ = {x['beta2_s']:.3g} s"
            )
    _save(
        pdf,
        plot_misc_ratings(
            panels,
            sets[0] if sets else None,
            title=f"Participant {participant}: rated vs predicted MISC{note}",
        ),
    )


# ---------------------------------------------------------------------- group report
def write_group_report(out_dir: str | Path, *, outputs: Outputs | None = None) -> Path:
    """Write ``reports/group.pdf``: the paper's Figs. 10–12 (RMS head roll, correlation, predicted
    MSI by role and condition with individual points), the gain comparison for drivers, the
    statistics in the paper's style, findings and provenance."""
    import matplotlib.pyplot as plt

    o = outputs if outputs is not None else load_outputs(out_dir)
    m = o.metrics
    version = str(o.provenance.get("msdata_version", ""))
    sess = o.provenance.get("session", {})
    params = o.params
    path = o.out_dir / "reports" / "group.pdf"
    with _pdf(
        path,
        f"msdata group report: session {sess.get('name')}",
        f"session {sess.get('name')}: drivers vs passengers",
        version,
    ) as pdf:
        n_part = m["participant"].nunique() if len(m) else 0
        means = m.groupby(["condition", "role"]).mean(numeric_only=True).reset_index() if len(m) else m
        motion = [c for c in _motion_cols() if c[0] not in ("run", "drive")]
        lines = [
            f"Session: {sess.get('name')}   date: {sess.get('date') or 'not given'}",
            f"Participants: {n_part}   runs analysed: {len(m)} (run × role rows)",
            "Conditions: " + (", ".join(sorted(m["condition"].unique())) if len(m) else ""),
            "",
            "Means over participants and runs:",
            *_table(means, motion),
            "",
            "Predicted MSI per run [%] (6-DOF SVC; model over the run's window: end of run, and peak",
            "when the run is followed by rest):",
            *_table(means, [("condition", "cond", 0), ("role", "role", 0), *_msi_cols(params)]),
            "",
            *_drive_means(o),
            f"The statistics use: {_choices(o)}.",
        ]
        lines += ["", *textwrap.wrap(SIGNS, 110)]
        _text_pages(pdf, "Group report: head tilt of drivers and passengers", lines)
        if len(m):
            _save(
                pdf,
                plot_role_comparison(
                    m, o.head_roll_column, title="Fig. 10: RMS head roll angle during the slalom"
                ),
            )
            _save(
                pdf,
                plot_role_comparison(
                    m,
                    "corr_lat_acc_head_roll",
                    title="Fig. 11: correlation between vehicle lateral acceleration and head roll",
                ),
            )
            mt = o.msi_table()
            q = o.msi_quantity
            for p in params:
                if len(mt):
                    _save(
                        pdf, plot_role_comparison(mt, msi_column(q, p), title=f"Fig. 12: predicted MSI ({p})")
                    )
            if len(params) > 1 and len(mt):
                _save(
                    pdf,
                    plot_param_comparison(
                        mt,
                        [msi_column(q, p) for p in params],
                        role="driver",
                        title="Drivers' predicted MSI under the parameter sets (paper §4.2.3)",
                    ),
                )
        st = o.stats
        slines: list[str] = []
        if len(st):
            for r in st.itertuples():
                flag = " [exact p disagrees at alpha]" if bool(getattr(r, "disagree", False)) else ""
                holm = f", p_holm = {r.p_holm:.3f}" if "p_holm" in st.columns else ""
                slines.append(f"{r.family} / {r.metric} / {r.condition}: {r.x_label} vs {r.y_label}")
                slines.append(f"    {r.text}; exact p = {_fmt(r.p_exact)}{holm}{flag}")
        else:
            slines = ["no statistics (see findings)"]
        _text_pages(
            pdf,
            "Wilcoxon signed-rank tests (paper convention)",
            slines,
            header=[
                "z > 0 when the first-named group tends to exceed the second; normal "
                "approximation without continuity correction, tie-corrected variance; "
                "r = |z|/sqrt(n); participants' means over runs."
            ],
        )
        _text_pages(pdf, "Data-quality findings", _findings_summary(o.findings))
        _text_pages(pdf, "Provenance", _provenance_lines(o))
    plt.close("all")
    return path
