"""The comparisons of the paper as one table: :func:`session_comparisons` builds it for any session,
:func:`paper_comparisons` is its configuration for the paper's design (strict: a comparison that cannot
run raises); :func:`cell_means` gives the means the reports print beside it, over the same unit.

Families
--------
The families of :data:`TABLE_FAMILIES` (Holm's correction, when asked, applies within each):
``head_roll_by_role``, ``correlation_by_role``, ``msi_by_role`` (driver − passenger per condition,
every *passive* parameter set); ``head_roll_by_condition`` (every
pair of conditions, all participant × role pairs); ``msi_by_params`` (drivers, each driver-gain set −
its passive baseline, per condition: the paper's §4.2.3); ``msi_by_passive_params`` (every other
passive set − the first, per condition and role: a comparison of models, not the paper's); and with
role-wise personal models ``misc_fit_by_role``.

The paper's design (:func:`paper_comparisons`) has five:

============================ ======================================= ======= ===================
family                       metric                                  x − y   pairs
============================ ======================================= ======= ===================
``head_roll_by_role``        ``rms_head_roll_deg``, per condition    driver  participant (n)
                                                                     − pass.
``correlation_by_role``      ``corr_lat_acc_head_roll``, per cond.   driver  participant
                                                                     − pass.
``msi_by_role``              ``msi_<msi>_pct__<params[0]>``, per c.  driver  participant
                                                                     − pass.
``head_roll_by_condition``   ``rms_head_roll_deg``                   c₀ − c₁ participant × role
``msi_by_params``            ``msi_<msi>_pct``, drivers, per cond.   p₁ − p₀ participant
============================ ======================================= ======= ===================

The parameter comparison is ``params[1]`` (the driver gains) minus ``params[0]``, so that z < 0
reads "the driver gains lower the MSI", the sign the paper prints (z = −2.201).

Parameters
----------
The parameters of :func:`session_comparisons`; those of :func:`paper_comparisons` and
:func:`cell_means` of the same name are these, unless their docstrings say otherwise.

metrics
    The per-run table (one row per run × role).
exposures
    The exposures table (one row per participant × condition × role: all the recordings of that cell
    chained in time; :func:`msdata.schema.exposure_columns`), needed for the exposure quantities. A
    cell with two rows is a :class:`~msdata.errors.DataQualityError` naming them.
msi_quantity
    The MSI compared (:data:`msdata.schema.STATISTIC_MSI`): ``"slalom_peak"`` (default: the model fed
    only the slalom runs of the exposure, its maximum), ``"slalom_end"``, ``"exposure_peak"``,
    ``"exposure_end"`` (the model over the whole exposure, then rest) from ``exposures``;
    ``"run_peak"`` or ``"run_end"`` (the model per run; mean over the cell's runs) from ``metrics``.
    ``"drive_peak"`` / ``"drive_end"`` are aliases of the exposure quantities
    (:data:`msdata.schema.STATISTIC_MSI_ALIASES`). The ``metric`` column names the column compared.
head_roll_rms
    ``"demeaned"`` (``rms_head_roll_demeaned_deg``, about the run mean) or ``"absolute"``
    (``rms_head_roll_deg``, about the declared zero). The ``metric`` column names it.
conditions, params
    Restrict to these (default: all in the tables; params in column order). A set without a column
    of ``msi_quantity`` is left out with a finding.
holm
    Add ``p_holm`` (of ``p``) and ``p_exact_holm`` (of ``p_exact``): Holm's correction within each
    family of the table.
how
    ``"mean"`` or ``"median"`` over a cell's runs.
misc_fits
    The personal MISC models (``misc_fits`` of ``msdata run``, :func:`msdata.schema.misc_fit_columns`).
    When they were fitted per participant × role (``fit_misc_by = "role"``), every fitted parameter is
    compared between the roles: family ``misc_fit_by_role`` (:data:`msdata.schema.MISC_FAMILIES`),
    driver − passenger, paired by participant, condition ``"all"``.
pairing
    How the role comparisons pair driver and passenger (:data:`msdata.stats.PAIRINGS`; the
    ``pairing`` column says it for every row): ``"participant"`` (default, the paper's design: a
    participant's driver value against the same participant's passenger value) or ``"drive"`` (the
    driver and the passenger of the same drive(s): the same car motion, different people; for
    exposures, exposures whose drives are identical). The other families pair by participant × role
    (conditions) and by participant (parameter sets, misc fits).
include_unsound
    ``False`` (default): rows with ``sound == False`` (their drive had a critical finding) are left out
    of every comparison; a cell with such a row is left out whole and its pair named in ``dropped``
    with the ``unsound_reason``. ``True`` keeps them and ``dropped`` says they were included. A table
    without a ``sound`` column counts as all sound.
driver_gain_sets
    Driver-gain set → its passive baseline (default :data:`msdata.svc.DRIVER_GAIN_SETS`).
**options
    The options of the test, :class:`msdata.stats.WilcoxonOptions` (``alternative``, ``correction``,
    ``zero_method``, ``alpha``, ``nan_policy``, ``n_resamples``, ``seed``), for every comparison.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from itertools import combinations
from typing import Any, Literal, TypedDict

import numpy as np
import pandas as pd

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.findings import Code
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    CORRELATION_BY_ROLE,
    EXPOSURE_MSI,
    FAMILIES,
    HEAD_ROLL_BY_CONDITION,
    HEAD_ROLL_BY_ROLE,
    MISC_FAMILIES,
    MSI_BY_PARAMS,
    MSI_BY_PASSIVE_PARAMS,
    MSI_BY_ROLE,
    PASSIVE_PARAMS_FAMILIES,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    SOUND,
    msi_params,
    parse_msi_column,
)
from msdata.stats._compare import (
    STATS_COLUMNS,
    MsiQuantity,
    Pairing,
    adjust_holm,
    cell_values,
    check_one_per_cell,
    check_pairing,
    check_table,
    compare_conditions,
    compare_params,
    compare_roles,
    msi_column,
    resolve_msi,
)
from msdata.stats._text import format_result
from msdata.svc import DRIVER_GAIN_SETS
from msdata.svc.params import modelled_rows

__all__ = [
    "HEAD_ROLL_COLUMNS",
    "TABLE_FAMILIES",
    "cell_means",
    "condition_order",
    "fitted_parameters",
    "paper_comparisons",
    "session_comparisons",
]

KNOWN_ORDER = ("mild", "hard")
ROLES = ("driver", "passenger")

HEAD_ROLL_COLUMNS = {"absolute": RMS_HEAD_ROLL_DEG, "demeaned": RMS_HEAD_ROLL_DEMEANED_DEG}
"""``head_roll_rms`` → the metrics column the head-roll comparisons use."""

TABLE_FAMILIES: tuple[str, ...] = (*FAMILIES, *PASSIVE_PARAMS_FAMILIES, *MISC_FAMILIES)
"""Every family of the statistics table, in table order (Holm's correction applies within each)."""


@dataclass(frozen=True)
class _Planned:
    family: str
    label: str
    run: Callable[..., pd.DataFrame]
    role: str | None = None  # the one role it compares within (None: both, or not by role)


@dataclass(frozen=True)
class _Config:
    conditions: list[str]
    passive: list[str]  # passive sets with the MSI quantity, the first is the baseline of the others
    gains: list[tuple[str, str]]  # (driver-gain set, its passive baseline), both with the quantity
    msi: str
    head_roll: str
    pairing: Pairing
    on_missing: Literal["raise", "drop"]
    include_unsound: bool
    options: dict[str, Any]
    passive_roles: tuple[str, ...] = ROLES


class _Choices(TypedDict):
    """How the comparisons of a plan pair and what they leave out (fields of :class:`_Config`)."""

    pairing: Pairing
    on_missing: Literal["raise", "drop"]
    include_unsound: bool


def fitted_parameters(misc_fits: pd.DataFrame) -> list[str]:
    """The parameters fitted in a personal-model table (its ``free`` column, comma-separated) that have a
    value column, in order.

    >>> t = pd.DataFrame({"free": ["b_m_s2,K", "b_m_s2,beta2_s"], "b_m_s2": [1.0, 2.0], "K": 1.0,
    ...                   "beta2_s": 9.0})
    >>> fitted_parameters(t)
    ['b_m_s2', 'K', 'beta2_s']
    """
    out: list[str] = []
    for free in misc_fits.get("free", pd.Series([], dtype=object)):
        for name in str(free).split(","):
            if name and name not in out and name in misc_fits:
                out.append(name)
    return out


def _plan_misc(misc_fits: pd.DataFrame | None, cfg: _Config) -> list[_Planned]:
    """Every fitted MISC parameter, drivers against passengers (personal models fitted per role; paired
    by participant whatever ``pairing``: a fit spans a participant's drives)."""
    if misc_fits is None or not len(misc_fits) or not {"driver", "passenger"} <= set(misc_fits["role"]):
        return []
    kw = {"on_missing": cfg.on_missing, "include_unsound": cfg.include_unsound, **cfg.options}
    fam = MISC_FAMILIES[0]
    return [
        _Planned(fam, f"{fam} {name}", partial(compare_roles, misc_fits, name, "all", family=fam, **kw))
        for name in fitted_parameters(misc_fits)
    ]


def condition_order(conditions: Iterable[Any]) -> list[str]:
    """The conditions in the order the statistics and the reports show them: the paper's (mild before
    hard) first, then any other in the order it first appears (the manifest's order of drives).

    >>> condition_order(["hard", "wet", "mild", "hard"])
    ['mild', 'hard', 'wet']
    """
    present = [str(c) for c in dict.fromkeys(conditions)]
    known = [c for c in KNOWN_ORDER if c in present]
    return known + [c for c in present if c not in known]


def _plan(metrics: pd.DataFrame, msi_table: pd.DataFrame | None, cfg: _Config) -> list[_Planned]:
    """Every comparison: per condition the roles (head roll, correlation, MSI per passive set), then
    every pair of conditions, then each driver-gain set against its baseline for drivers, then every
    other passive set against the first per condition and role."""
    kw = {
        "on_missing": cfg.on_missing,
        "include_unsound": cfg.include_unsound,
        "pairing": cfg.pairing,
        **cfg.options,
    }
    roll, q = cfg.head_roll, cfg.msi
    out: list[_Planned] = []
    for c in cfg.conditions:
        for family, value in ((HEAD_ROLL_BY_ROLE, roll), (CORRELATION_BY_ROLE, CORR_LAT_ACC_HEAD_ROLL)):
            run = partial(compare_roles, metrics, value, c, family=family, **kw)
            out.append(_Planned(family, f"{family} {c}", run))
        if msi_table is not None:
            for p in cfg.passive:
                run = partial(compare_roles, msi_table, msi_column(p, q), c, family=MSI_BY_ROLE, **kw)  # type: ignore[arg-type]
                out.append(_Planned(MSI_BY_ROLE, f"{MSI_BY_ROLE} {p} {c}", run))
    kw.pop("pairing")
    for a, b in combinations(cfg.conditions, 2):
        run = partial(compare_conditions, metrics, roll, a, b, family=HEAD_ROLL_BY_CONDITION, **kw)
        out.append(_Planned(HEAD_ROLL_BY_CONDITION, f"{HEAD_ROLL_BY_CONDITION} {a} vs {b}", run))
    if msi_table is None:
        return out
    sets_kw = {"include_unsound": cfg.include_unsound, "msi": q, **cfg.options}
    for gain, base in cfg.gains:
        for c in cfg.conditions:
            run = partial(
                compare_params,
                msi_table,
                gain,
                base,
                role="driver",
                condition=c,
                family=MSI_BY_PARAMS,
                **sets_kw,
            )
            out.append(_Planned(MSI_BY_PARAMS, f"{MSI_BY_PARAMS} {gain} vs {base} {c}", run))
    for p in cfg.passive[1:]:
        base = cfg.passive[0]
        for c in cfg.conditions:
            for role in cfg.passive_roles:
                shown = f"{c} ({role})"
                run = partial(
                    compare_params,
                    msi_table,
                    p,
                    base,
                    role=role,
                    condition=c,
                    family=MSI_BY_PASSIVE_PARAMS,
                    label=shown,
                    **sets_kw,
                )
                label = f"{MSI_BY_PASSIVE_PARAMS} {p} vs {base} {shown}"
                out.append(_Planned(MSI_BY_PASSIVE_PARAMS, label, run, role))
    return out


ROLE_FAMILIES = (HEAD_ROLL_BY_ROLE, CORRELATION_BY_ROLE, MSI_BY_ROLE)
"""The families that compare the driver with the passenger."""


def _participants(*tables: pd.DataFrame | None) -> list[str]:
    """The participants of the tables the comparisons read (metrics, the MSI table, the MISC fits)."""
    found = {
        str(p) for t in tables if t is not None and "participant" in t for p in t["participant"].dropna()
    }
    return sorted(found)


def _applicable(
    plan: list[_Planned], metrics: pd.DataFrame, *others: pd.DataFrame | None
) -> tuple[list[_Planned], list[Finding]]:
    """The plan without the role comparisons when the session has one role only (a one-occupant session:
    nothing to compare between driver and passenger), and without any comparison when the tables it
    reads (``metrics`` and ``others``) hold one participant (nothing to pair), each said once in an info
    finding instead of a ``comparison_skipped`` warning per comparison."""
    people = _participants(metrics, *others)
    if len(people) == 1:
        msg = (
            f"the session has one participant ({people[0]}): a signed-rank test pairs participants and "
            f"needs at least two, so none of the {len(plan)} comparisons applies"
        )
        return [], [Code.COMPARISON_SKIPPED.finding(msg, source="statistics", severity="info")]
    roles = sorted({str(r) for r in metrics["role"].dropna()}) if "role" in metrics else []
    if len(roles) != 1:
        return plan, []
    kept = [p for p in plan if p.family not in ROLE_FAMILIES and p.role in (None, roles[0])]
    msg = (
        f"every analysed occupant is a {roles[0]}: the driver–passenger comparisons "
        f"({', '.join(ROLE_FAMILIES)}) and those within the other role do not apply to this session "
        f"({len(plan) - len(kept)} comparisons left out)"
    )
    return kept, [Code.COMPARISON_SKIPPED.finding(msg, source="statistics", severity="info")]


def _execute(plan: list[_Planned], *, strict: bool) -> tuple[list[pd.DataFrame], list[Finding]]:
    """Run every planned comparison; with ``strict`` an error propagates, else it becomes a
    ``comparison_skipped`` finding. The comparisons' own findings keep their severity."""
    rows: list[pd.DataFrame] = []
    findings: list[Finding] = []
    for item in plan:
        own: list[Finding] = []
        try:
            rows.append(item.run(findings=own))
        except (DataQualityError, ParameterError) as err:
            if strict:
                raise
            findings.append(Code.COMPARISON_SKIPPED.finding(f"{item.label}: {err}", source="statistics"))
        findings.extend(own)
    return rows, findings


def _finish(rows: list[pd.DataFrame], holm: bool) -> pd.DataFrame:
    """The table in family order (:data:`TABLE_FAMILIES`), Holm's p within each family, the text."""
    extra = ["p_holm", "p_exact_holm"] if holm else []
    if not rows:
        return pd.DataFrame(columns=[*STATS_COLUMNS, *extra, "text"])
    table = pd.concat(rows, ignore_index=True)[list(STATS_COLUMNS)]
    rank = {f: i for i, f in enumerate(TABLE_FAMILIES)}
    order = np.argsort([rank.get(f, len(rank)) for f in table["family"]], kind="stable")
    table = table.iloc[order].reset_index(drop=True)
    if holm:
        table["p_holm"] = np.nan
        table["p_exact_holm"] = np.nan
        for _, idx in table.groupby("family", sort=False).groups.items():
            table.loc[idx, "p_holm"] = adjust_holm(table.loc[idx, "p"].to_numpy())
            table.loc[idx, "p_exact_holm"] = adjust_holm(table.loc[idx, "p_exact"].to_numpy())
    table["text"] = [format_result(r, "report") for _, r in table.iterrows()]
    return table


def _check_choices(head_roll_rms: str, pairing: str, options: Mapping[str, Any]) -> None:
    if "drives" in options:
        raise ParameterError(
            describe(
                "session_comparisons no longer takes the drives table",
                field="drives",
                expected="the exposures table as the second argument (exposures=...): one row per "
                "participant × condition × role",
                found="drives=...",
                fix="pass exposures=<exposures.csv of msdata run>; the drive MSI of one recording is not "
                "averaged into a participant's value any more",
            )
        )
    if head_roll_rms not in HEAD_ROLL_COLUMNS:
        raise ParameterError(
            describe(
                "unknown head-roll RMS",
                field="head_roll_rms",
                expected="'absolute' or 'demeaned'",
                found=repr(head_roll_rms),
            )
        )
    check_pairing(pairing)


def _msi_source(
    metrics: pd.DataFrame, exposures: pd.DataFrame | None, quantity: str
) -> tuple[pd.DataFrame | None, list[str], str]:
    """The table holding MSI ``quantity`` (exposures for the exposure quantities, metrics for the run
    ones; checked for one row per cell), its sets with that quantity, and why there is none."""
    if quantity in EXPOSURE_MSI:
        if exposures is None or not len(exposures):
            return None, [], f"no exposures table: no comparison of the exposure quantity {quantity!r}"
        table, name = exposures, "exposures table"
    else:
        table, name = metrics, "metrics table"
    sets = msi_params(table.columns, quantity)
    if not sets:
        return None, [], f"the {name} has no {msi_column('<set>', quantity)} column: no MSI comparisons"  # type: ignore[arg-type]
    if quantity in EXPOSURE_MSI:
        check_one_per_cell(table)
    return table, sets, ""


def _split_sets(
    sets: list[str], wanted: Sequence[str] | None, gains: Mapping[str, str], quantity: str
) -> tuple[list[str], list[tuple[str, str]], list[Finding]]:
    """The passive sets (roles and passive-set families) and the (driver-gain set, baseline) pairs
    (``msi_by_params``) among ``wanted`` (default: every set of the table), with a finding for each set
    that cannot be compared."""
    findings: list[Finding] = []
    chosen = list(wanted) if wanted else sets
    for p in chosen:
        if p not in sets:
            msg = f"parameter set {p!r} has no {msi_column(p, quantity)} column: left out of the statistics"  # type: ignore[arg-type]
            findings.append(Code.COMPARISON_SKIPPED.finding(msg, source="statistics"))
    chosen = [p for p in chosen if p in sets]
    passive = [p for p in chosen if p not in gains]
    pairs = []
    for g in (p for p in chosen if p in gains):
        if gains[g] in chosen:
            pairs.append((g, gains[g]))
        else:
            msg = (
                f"driver-gain set {g!r}: its passive baseline {gains[g]!r} is not among the sets "
                f"({', '.join(chosen)}): no {MSI_BY_PARAMS} comparison"
            )
            findings.append(Code.COMPARISON_SKIPPED.finding(msg, source="statistics"))
    return passive, pairs, findings


def session_comparisons(
    metrics: pd.DataFrame,
    exposures: pd.DataFrame | None = None,
    *,
    msi_quantity: MsiQuantity = "slalom_peak",
    head_roll_rms: Literal["absolute", "demeaned"] = "demeaned",
    conditions: Sequence[str] | None = None,
    params: Sequence[str] | None = None,
    holm: bool = False,
    how: Literal["mean", "median"] = "mean",
    misc_fits: pd.DataFrame | None = None,
    pairing: Pairing = "participant",
    include_unsound: bool = False,
    driver_gain_sets: Mapping[str, str] | None = None,
    **options: Any,
) -> tuple[pd.DataFrame, list[Finding]]:
    """The paper's comparisons (§4.2) for whatever conditions and parameter sets a session has.

    Each comparison runs on its own: one that cannot run (too few non-zero differences, an absent
    condition) is left out and reported as a finding. Participants without both sides of a comparison
    and cells from a drive with a critical finding are dropped from it and named in its ``dropped``
    column, never silently; every finding keeps its severity. Every parameter is described in
    *Parameters* of :mod:`msdata.stats._session`, the families of the table in its *Families*.

    Returns
    -------
    (pandas.DataFrame, list of Finding)
        The table (:data:`STATS_COLUMNS`, ``p_holm`` and ``p_exact_holm`` when asked, ``text``) in
        family order, and the findings.

    Raises
    ------
    ParameterError
        Unknown ``msi_quantity``, ``head_roll_rms`` or ``pairing``; the old ``drives=`` argument.
    DataQualityError
        An exposures table with two rows for one participant × condition × role.
    """
    _check_choices(head_roll_rms, pairing, options)
    quantity = resolve_msi(msi_quantity)
    if not len(metrics):
        none = Code.NO_STATISTICS.finding("no metrics rows: no statistics computed", source="statistics")
        return _finish([], holm), [none]
    msi_table, sets, why = _msi_source(metrics, exposures, quantity)
    gains = DRIVER_GAIN_SETS if driver_gain_sets is None else driver_gain_sets
    passive, gain_pairs, findings = _split_sets(sets, params if sets else None, gains, quantity)
    cfg = _Config(
        conditions=list(conditions) if conditions else condition_order(metrics["condition"]),
        passive=passive,
        gains=gain_pairs,
        msi=quantity,
        head_roll=HEAD_ROLL_COLUMNS[head_roll_rms],
        pairing=pairing,
        on_missing="drop",
        include_unsound=include_unsound,
        options={"how": how, **options},
    )
    table, more = _run_session(metrics, msi_table, misc_fits, cfg, holm)
    return table, [*findings, *more, *_skipped(why)]


def _run_session(
    metrics: pd.DataFrame,
    msi_table: pd.DataFrame | None,
    misc_fits: pd.DataFrame | None,
    cfg: _Config,
    holm: bool,
) -> tuple[pd.DataFrame, list[Finding]]:
    """Every comparison that applies to the session, run leniently: the table and the findings."""
    planned = _plan(metrics, msi_table, cfg) + _plan_misc(misc_fits, cfg)
    plan, one_role = _applicable(planned, metrics, msi_table, misc_fits)
    rows, run_findings = _execute(plan, strict=False)
    return _finish(rows, holm), one_role + run_findings


def _skipped(why: str) -> list[Finding]:
    """The ``comparison_skipped`` finding of ``why`` (none when empty)."""
    return [Code.COMPARISON_SKIPPED.finding(why, source="statistics")] if why else []


def paper_comparisons(
    metrics: pd.DataFrame,
    holm: bool = False,
    params: tuple[str, str] = ("wada2018", "wada2018_driver"),
    msi: MsiQuantity = "end",
    *,
    conditions: tuple[str, str] = ("mild", "hard"),
    how: Literal["mean", "median"] = "mean",
    on_missing: Literal["raise", "drop"] = "raise",
    exposures: pd.DataFrame | None = None,
    pairing: Pairing = "participant",
    include_unsound: bool = False,
    **options: Any,
) -> pd.DataFrame:
    """The statistics table of the paper (§4.2): every comparison as one row, with the text.

    The configuration of :func:`session_comparisons` for the paper's design: two conditions, a passive
    set and its driver-gain set, the head roll about zero (``rms_head_roll_deg``), the run MSI by default,
    and strict: a comparison that cannot run raises. Rows in the order of the paper's five families
    (*Families* of :mod:`msdata.stats._session`).

    Parameters
    ----------
    params
        (passive baseline, its driver-gain set): ``params[1]`` must be a driver-gain set of
        ``params[0]`` (:data:`msdata.svc.DRIVER_GAIN_SETS`); ``params[0]`` is used for the role
        comparison. Other sets: :func:`session_comparisons` (family ``msi_by_passive_params``).
    msi
        The MSI quantity (default ``"end"``, the run MSI of the metrics table); an exposure quantity
        (``"slalom_peak"`` ...) reads ``exposures``.
    conditions
        The two conditions (``head_roll_by_condition`` is ``conditions[0]`` − ``conditions[1]``).
    metrics, holm, how, on_missing, exposures, pairing, include_unsound, **options
        As in :func:`session_comparisons` (*Parameters* of :mod:`msdata.stats._session`);
        ``on_missing`` as in :func:`compare_roles`.

    Returns
    -------
    pandas.DataFrame
        :data:`STATS_COLUMNS`, then ``p_holm`` and ``p_exact_holm`` (when ``holm``) and ``text``.

    Raises
    ------
    ParameterError
        Missing metric columns (all of them are named at once), sets that are not a passive set and its
        driver-gain set, or invalid options.
    DataQualityError
        Unpaired participants (with ``on_missing="raise"``), absent conditions or roles, or a
        comparison with fewer than 2 non-zero differences (the message names the comparison).
    """
    base, gain = _check_paper_design(conditions, params)
    quantity = resolve_msi(msi)
    choices: _Choices = {"pairing": pairing, "on_missing": on_missing, "include_unsound": include_unsound}
    cfg = _paper_config(conditions, (base, gain), quantity, choices, {"how": how, **options})
    table = _paper_msi_table(metrics, exposures, quantity, params)
    rows, _ = _execute(_plan(metrics, table, cfg), strict=True)
    return _finish(rows, holm)


def _paper_config(
    conditions: tuple[str, str],
    sets: tuple[str, str],
    quantity: str,
    choices: _Choices,
    options: dict[str, Any],
) -> _Config:
    """The plan's configuration of the paper's design: the two ``conditions``, the (baseline,
    driver-gain set) ``sets``, the head roll about zero; ``choices``: pairing, on_missing, include_unsound."""
    base, gain = sets
    return _Config(
        conditions=list(conditions),
        passive=[base],
        gains=[(gain, base)],
        msi=quantity,
        head_roll=RMS_HEAD_ROLL_DEG,
        pairing=choices["pairing"],
        on_missing=choices["on_missing"],
        include_unsound=choices["include_unsound"],
        options=options,
    )


def _check_paper_design(conditions: tuple[str, str], params: tuple[str, str]) -> tuple[str, str]:
    """The (baseline, driver-gain set) of ``params``, checked with the two ``conditions``."""
    if len(conditions) != 2 or len(params) != 2:
        raise ParameterError(
            describe(
                "paper_comparisons needs two conditions and two parameter sets",
                field="conditions/params",
                expected="tuples of length 2",
                found=f"conditions={conditions!r}, params={params!r}",
            )
        )
    base, gain = params
    if DRIVER_GAIN_SETS.get(gain) != base:
        raise ParameterError(
            describe(
                "paper_comparisons compares a passive set with its driver-gain set",
                field="params",
                expected="(baseline, driver-gain set) of msdata.svc.DRIVER_GAIN_SETS: "
                + ", ".join(f"({b!r}, {g!r})" for g, b in DRIVER_GAIN_SETS.items()),
                found=repr(params),
                fix="compare other sets with session_comparisons(..., params=[...]) (family "
                f"{MSI_BY_PASSIVE_PARAMS})",
            )
        )
    return base, gain


def _paper_msi_table(
    metrics: pd.DataFrame, exposures: pd.DataFrame | None, quantity: str, params: tuple[str, str]
) -> pd.DataFrame:
    """The table of the MSI ``quantity`` (the exposures for an exposure quantity, else the metrics),
    both tables checked for the paper's columns (every missing one named at once)."""
    if quantity not in EXPOSURE_MSI:
        needed = [RMS_HEAD_ROLL_DEG, CORR_LAT_ACC_HEAD_ROLL, *(msi_column(p, quantity) for p in params)]  # type: ignore[arg-type]
        check_table(metrics, needed)
        return metrics
    if exposures is None:
        raise ParameterError(
            describe(
                "an exposure MSI quantity needs the exposures table",
                field="exposures",
                expected="the exposures table (one row per participant × condition × role)",
                found="None",
            )
        )
    check_one_per_cell(check_table(exposures, [msi_column(p, quantity) for p in params]))  # type: ignore[arg-type]
    check_table(metrics, [RMS_HEAD_ROLL_DEG, CORR_LAT_ACC_HEAD_ROLL])
    return exposures


def cell_means(
    table: pd.DataFrame,
    columns: Sequence[str],
    *,
    how: Literal["mean", "median"] = "mean",
    include_unsound: bool = False,
    driver_gain_sets: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """The means the reports print beside the statistics, over the statistics' unit: per condition × role,
    the mean over the participant × condition × role cells (exposures) of each cell's value (its ``how``
    over its runs, or the exposure's own value), from the sound cells only unless ``include_unsound`` (as
    the statistics). A driver-gain set's MSI is a model of a driver: its columns are NaN for the other
    roles (the statistics never use them).

    Parameters
    ----------
    table
        The metrics table or the exposures table.
    columns
        Numeric columns (those absent are skipped).
    how, include_unsound, driver_gain_sets
        As in :func:`session_comparisons`.

    Returns
    -------
    pandas.DataFrame
        Index (condition, role); columns ``cells`` (the cells averaged), ``unsound`` (the cells left out
        for a critical finding in their drive), then ``columns``.

    Examples
    --------
    Two runs of P1 (mean 2.0) and one of P2 (4.0): the mean over the two participants is 3.0, not the
    mean over the three runs (2.67).

    >>> m = pd.DataFrame({"participant": ["P1", "P1", "P2"], "role": "driver", "condition": "mild",
    ...                   "x_deg": [1.0, 3.0, 4.0]})
    >>> cell_means(m, ["x_deg"]).reset_index().to_dict("records")
    [{'condition': 'mild', 'role': 'driver', 'cells': 2, 'unsound': 0, 'x_deg': 3.0}]
    """
    cols = [c for c in columns if c in table.columns]
    keys = ["condition", "role"]
    cells = cell_values(table, cols, how)  # checks the table
    keep = cells[SOUND] | include_unsound
    by = [cells[k] for k in keys]
    out = pd.DataFrame(
        {
            "cells": keep.groupby(by, sort=True).sum().astype(int),
            "unsound": (~keep).groupby(by, sort=True).sum().astype(int),
        }
    )
    gains = DRIVER_GAIN_SETS if driver_gain_sets is None else driver_gain_sets
    used = cells[keep]  # the cells the means average (sound ones, unless include_unsound)
    for c in cols:
        parsed = parse_msi_column(c)  # a driver-gain set's MSI: drivers only
        agg = used if parsed is None else used.loc[modelled_rows(parsed[1], used["role"], gains)]
        out[c] = agg.groupby(keys, sort=True)[c].mean()
    return out
