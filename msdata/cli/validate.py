"""``msdata validate``: the SVC model against the published human vertical-motion data, optionally with
a fitted parameter set beside the published ones. No science here: every number comes from
:mod:`msdata.svc.validation` and :func:`msdata.svc.fit`."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, cast

import typer

from msdata.cli._app import app
from msdata.cli._interrupt import say_interrupted, signals_interrupt

if TYPE_CHECKING:
    from msdata.svc.fit import FitResult
    from msdata.svc.validation import ValidationResult


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"msdata: {message}", err=True)
    raise typer.Exit(code)


def _split(values: list[str] | None) -> list[str] | None:
    """Repeated options and comma-separated lists → one list (``-p a -p b,c`` → a, b, c)."""
    if not values:
        return None
    return [v.strip() for item in values for v in item.split(",") if v.strip()]


ParamsOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--params",
        "-p",
        help="SVC parameter set; repeat the option (-p wada2018 -p inoue2023) or give a "
        "comma-separated list (-p wada2018,inoue2023). Default: every published set.",
    ),
]
DatasetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--dataset",
        "-d",
        help="Dataset (repeat or comma-separate): mccauley1976_2h, mccauley1976_time_course, "
        "ohanlon1974_2h. Default: all three.",
    ),
]
DataOpt = Annotated[
    list[Path] | None,
    typer.Option(
        "--data",
        help="Your own data: a CSV of conditions with incidences or times to an event "
        "(docs/validation.md, 'Your own data'); repeat for several files. The dataset is named by the "
        "file stem. With --data only the given files are compared unless --dataset is also given.",
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON: one record per dataset × set.")]
OutOpt = Annotated[
    Path | None,
    typer.Option("--out", "-o", help="Write the CSV tables and one PNG figure per dataset here."),
]
FitOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--fit",
        help="Fit these parameters (b, P, tau_I, K_a, ... or field names; repeat or comma-separate) "
        "and show the fitted set beside the others.",
    ),
]
FitOnOpt = Annotated[
    str | None,
    typer.Option(
        "--fit-on",
        help="Dataset the fit is made on (a bundled name or the stem of a --data file); the others are "
        "held out. Default: the first --data file, else mccauley1976_2h.",
    ),
]
FitFromOpt = Annotated[str, typer.Option("--fit-from", help="Parameter set the fit starts from.")]
LooOpt = Annotated[bool, typer.Option("--loo/--no-loo", help="Leave-one-condition-out RMSE of the fit.")]
CiOpt = Annotated[
    bool, typer.Option("--ci/--no-ci", help="95 % profile-likelihood intervals of the fitted values.")
]
LossOpt = Annotated[
    str,
    typer.Option(
        "--loss",
        help="What the fit minimises: least-squares (every observation alike) or binomial (the "
        "deviance of incidences as shares of n subjects; quasi-likelihood intervals).",
    ),
]
SubjectsOpt = Annotated[
    float | None,
    typer.Option(
        "--n-subjects",
        help="Subjects per condition for --loss binomial on a bundled table (which gives none); "
        "only the reported deviance and dispersion depend on it.",
    ),
]
MethodOpt = Annotated[str, typer.Option("--method", help="Integration method: rk4 or euler.")]
DtOpt = Annotated[float, typer.Option("--dt", help="Integration step, s.")]
JobsOpt = Annotated[int, typer.Option("--jobs", "-j", help="Threads (-1: all cores).")]


@app.command("validate")
def validate_cmd(
    *,
    params: ParamsOpt = None,
    datasets: DatasetOpt = None,
    data_files: DataOpt = None,
    as_json: JsonOpt = False,
    out: OutOpt = None,
    fit_free: FitOpt = None,
    fit_on: FitOnOpt = None,
    fit_from: FitFromOpt = "inoue2023",
    loo: LooOpt = True,
    ci: CiOpt = True,
    loss: LossOpt = "least-squares",
    n_subjects: SubjectsOpt = None,
    method: MethodOpt = "rk4",
    dt: DtOpt = 0.01,
    jobs: JobsOpt = -1,
) -> None:
    """Run parameter sets on the published vertical-motion conditions (2-h exposures; f_z = g +
    √2·a_rms·g·sin 2πft, ω = 0) and compare with the observed vomiting incidence; with --data, on your
    own conditions (incidences, or times to an event compared as Kaplan–Meier cumulative incidence).

    Prints per dataset the observed and predicted incidence of every condition and, per set, the RMSE,
    the mean error (predicted − observed) and Pearson r, in percentage points; the data's own
    uncertainty is ±6 points. --json prints an object whose "records" list holds one record per
    dataset × set (its summary and its conditions) and whose "fit" is the fit or null. Exit code 2 on
    invalid options, 130 / 143 when interrupted (each file written with --out is whole).
    """
    from msdata.errors import MsdataError

    how = cast(Literal["rk4", "euler"], method)  # checked by the library (ParameterError → exit 2)
    wanted = _FitChoice(_split(fit_free), fit_from, loo, ci, loss, n_subjects)
    wanted.check()
    try:
        with signals_interrupt():
            res, fitted, on, paths = _validate(
                _split(params), _split(datasets), data_files, fit_on, wanted, how, dt, jobs, out
            )
    except KeyboardInterrupt as err:
        left = (
            f"each file it wrote into {out} is whole (written at once or not at all); run it again for "
            "the complete set"
            if out is not None
            else "nothing was written"
        )
        say_interrupted(err, f"the validation stopped before it finished; {left}.")
        return
    except MsdataError as err:
        _fail(str(err))
        return
    except OSError as err:
        _fail(f"{err.filename or ''}: {err.strerror or err}")
        return
    if as_json:
        _print_json(res, fitted, on)
    else:
        _print_text(res, fitted, on)
    for p in paths.values():
        typer.echo(f"wrote {p}", err=True)


@dataclass(frozen=True)
class _FitChoice:
    """What ``--fit`` asks for: the parameters to fit (none: no fit), the set the fit starts from, the
    leave-one-condition-out RMSE, the intervals, the loss and the subjects per condition."""

    free: list[str] | None
    start: str
    loo: bool
    ci: bool
    loss: str
    n_subjects: float | None

    def check(self) -> None:
        """Exit 2 on an unknown loss, or ``--n-subjects`` without the binomial loss."""
        if self.loss not in ("least-squares", "binomial"):
            _fail(f"--loss: expected least-squares or binomial, found {self.loss!r}")
        if self.n_subjects is not None and self.loss != "binomial":
            _fail("--n-subjects: used only by --loss binomial (the subjects behind each incidence)")

    def fit(
        self, on: str, users: list[Any], how: Literal["rk4", "euler"], dt: float, jobs: int, stage: _Stages
    ) -> FitResult:
        """The fit on the dataset ``on`` (:func:`msdata.svc.fit`), its stage line first."""
        from msdata.svc import fit

        free = self.free or []
        stim, observed, counts = _fit_data(on, users, dt, self.loss, self.n_subjects)
        extras = (", with intervals" if self.ci else "") + (", leave-one-condition-out" if self.loo else "")
        stage(f"fitting {', '.join(free)} on {on} ({len(observed)} observations{extras})")
        return fit(
            stim, observed, self.start, free, method=how, n_jobs=jobs, ci=self.ci, loo=self.loo,
            loss=self.loss.replace("-", "_"), n_subjects=counts,
        )  # fmt: skip


def _validate(
    params: list[str] | None,
    datasets: list[str] | None,
    data_files: list[Path] | None,
    fit_on: str | None,
    wanted: _FitChoice,
    how: Literal["rk4", "euler"],
    dt: float,
    jobs: int,
    out: Path | None,
) -> tuple[ValidationResult, FitResult | None, str, dict[str, Path]]:
    """The validation (with the fit when ``wanted``), its stages on stderr, its files written into
    ``out``: the result, the fit, the dataset fitted on and the files."""
    from msdata.svc.figures import write_validation
    from msdata.svc.params import MSI_PARAMETER_SETS
    from msdata.svc.user_data import read_user_data
    from msdata.svc.validation import DEFAULT_FIT_DATASET, validate

    sets: list[Any] = params or list(MSI_PARAMETER_SETS)
    stage = _Stages()
    users = [read_user_data(p) for p in data_files or []]
    on = fit_on or (users[0].name if users else DEFAULT_FIT_DATASET)
    fitted = wanted.fit(on, users, how, dt, jobs, stage) if wanted.free else None
    fitted_on: dict[str, str] = {}
    if fitted is not None:
        sets.append(fitted.params)
        fitted_on[fitted.params.name] = on
    stage(f"simulating {len(sets)} parameter set{'s' if len(sets) > 1 else ''} on the conditions")
    res = validate(sets, datasets, method=how, dt_s=dt, n_jobs=jobs, fitted_on=fitted_on, user_data=users)
    if out is not None:
        stage(f"writing the tables and figures to {out}")
    paths = write_validation(res, out, fit=fitted, n_jobs=jobs) if out is not None else {}
    stage("done")
    return res, fitted, on, paths


def _print_json(res: ValidationResult, fitted: FitResult | None, on: str) -> None:
    """The JSON document of ``--json``: one record per dataset × set, and the fit or null."""
    doc = {
        "method": res.method,
        "dt_s": res.dt_s,
        "uncertainty_pct": 6.0,
        "error_sign": "predicted - observed",
        "records": res.records(),
        "fit": None if fitted is None else fitted.to_dict() | {"fitted_on": on},
    }
    if res.user:
        from msdata.svc.survival import BAND_METHOD

        doc["kaplan_meier_band"] = BAND_METHOD
        doc["loglik_resolution_min"] = RESOLUTION_MIN
    typer.echo(json.dumps(doc, indent=2))


RESOLUTION_MIN = 1.0  # msdata.svc.user_compare.RESOLUTION_MIN (imported lazily elsewhere; tested equal)
_LOSS_TEXT = {"least_squares": "least squares", "binomial": "binomial deviance"}
_CI_TEXT = {"least_squares": "profile likelihood", "binomial": "profile quasi-likelihood"}


class _Stages:
    """One line on stderr per stage of the command, ``[elapsed s] what``, so that a long validation
    in a log file shows where it is."""

    def __init__(self) -> None:
        import time

        self.clock, self.t0 = time.perf_counter, time.perf_counter()

    def __call__(self, text: str) -> None:
        typer.echo(f"[{self.clock() - self.t0:7.1f} s] {text}", err=True)


def _fit_data(
    name: str, users: list[Any], dt: float, loss: str, n_subjects: float | None
) -> tuple[Any, Any, Any]:
    """Stimuli, observed values and (binomial loss) subject counts of the dataset the fit is made on
    (bundled: ``--n-subjects`` or none; a user file: its ``n``)."""
    from msdata.errors import ParameterError, describe
    from msdata.svc.human_data import DATASETS
    from msdata.svc.user_compare import user_fit_data

    for u in users:
        if u.name == name:
            stim, observed = user_fit_data(u, dt_s=dt)
            return stim, observed, _user_counts(u, loss, n_subjects)
    if users and name not in DATASETS:
        raise ParameterError(
            describe(
                "unknown dataset to fit on",
                field="--fit-on",
                expected="one of " + ", ".join(repr(x) for x in [*(u.name for u in users), *DATASETS]),
                found=repr(name),
            )
        )
    from msdata.svc.validation import published_stimuli

    stim, obs = published_stimuli(name, dt_s=dt)
    return stim, obs["observed_pct"], n_subjects


def _user_counts(u: Any, loss: str, n_subjects: float | None) -> Any:
    """A user file's subjects per observation for the binomial loss (``None`` for least squares)."""
    from msdata.errors import ParameterError, describe

    if loss != "binomial":
        return None
    if n_subjects is not None:
        raise ParameterError(
            describe(
                "--n-subjects is for the bundled tables: a user file gives n per condition",
                file=u.path,
                field="--n-subjects",
                expected="no --n-subjects with --data",
                found=f"--n-subjects {n_subjects:g}",
            )
        )
    if u.kind == "time_to_event":
        raise ParameterError(
            describe(
                "the binomial loss is for incidences, not Kaplan–Meier points",
                file=u.path,
                field="--loss",
                expected="--loss least-squares for a time-to-event file (its KM points are not shares of n)",
                found="--loss binomial",
            )
        )
    return u.observations()["n"].to_numpy(dtype=float)


def _print_survival(res: ValidationResult, ds: str) -> None:
    from msdata.svc.survival import BAND_METHOD

    if res.survival is None:
        return
    surv = res.survival[res.survival["dataset"] == ds]
    if not len(surv):
        return
    typer.echo(
        f"Kaplan–Meier vs model MSI(t) (points; band {BAND_METHOD}; ℓ censored log-likelihood, events "
        f"known to {RESOLUTION_MIN:g} min, natural log)"
    )
    head = f"{'set':<22}{'condition':<22}{'n':>4}{'events':>7}{'cens.':>6}{'RMSE':>7}{'max':>7}"
    typer.echo(head + f"{'in band':>9}{'ℓ model':>10}{'ℓ KM':>9}")
    for r in surv.itertuples():
        band = f"{r.n_in_band}/{r.n_event_times}"
        typer.echo(
            f"{r.params!s:<22}{r.condition!s:<22}{r.n:>4}{r.n_events:>7}{r.n_censored:>6}"
            f"{r.rmse_km_pct:>7.2f}{r.max_abs_km_pct:>7.2f}{band:>9}{r.loglik:>10.2f}{r.loglik_km:>9.2f}"
        )


def _print_text(res: ValidationResult, fitted: FitResult | None, fit_on: str) -> None:
    names = [p.name for p in res.params]
    w = max(12, *(len(n) for n in names)) + 2
    bundled = any(res.user_data(str(d)) is None for d in res.summary["dataset"])
    note = "; published data ±6 points" if bundled else ""
    typer.echo(f"SVC model vs human data ({res.method}, dt {res.dt_s:g} s); incidence in %{note}")
    for ds in dict.fromkeys(res.conditions["dataset"]):
        cond = res.conditions[res.conditions["dataset"] == ds]
        first = cond[cond["params"] == names[0]]
        typer.echo(f"\n{res.title(str(ds))} [{ds}]")
        typer.echo(f"{'condition':<26}{'t min':>6}{'observed':>10}" + "".join(f"{n:>{w}}" for n in names))
        preds = {n: cond[cond["params"] == n]["predicted_pct"].to_numpy() for n in names}
        for j, row in enumerate(first.itertuples()):
            typer.echo(
                f"{row.condition:<26}{row.t_min:>6g}{row.observed_pct:>10.1f}"
                + "".join(f"{preds[n][j]:>{w}.1f}" for n in names)
            )
        summ = res.summary[res.summary["dataset"] == ds].set_index("params")
        for label, col, fmt in (
            ("RMSE (points)", "rmse_pct", ".2f"),
            ("mean error", "mean_error_pct", "+.2f"),
            ("Pearson r", "pearson_r", ".3f"),
            ("within ±6 points", "n_within_uncertainty", "d"),
        ):
            typer.echo(f"{label:<42}" + "".join(f"{format(summ.loc[n, col], fmt):>{w}}" for n in names))
        typer.echo(f"{'role':<42}" + "".join(f"{summ.loc[n, 'role']:>{w}}" for n in names))
        _print_survival(res, str(ds))
    if fitted is not None:
        typer.echo(
            f"\nfit on {fit_on} from {fitted.initial.name} ({'fast path' if fitted.fast_path else 'full'}; "
            f"{_LOSS_TEXT[fitted.loss]}):"
        )
        for row in fitted.to_frame().itertuples():
            ci = f"95 % CI {row.ci_low:.4g} ... {row.ci_high:.4g}, {_CI_TEXT[fitted.loss]}"
            if row.ci_low_open or row.ci_high_open:
                ci += (
                    "; open: the "
                    + " and ".join(
                        e for e, o in (("lower", row.ci_low_open), ("upper", row.ci_high_open)) if o
                    )
                    + " end is the bound"
                )
            typer.echo(f"  {row.parameter} = {row.value:.6g} {row.unit} ({ci})")
        loo = "n/a" if fitted.loo_rmse_pct is None else f"{fitted.loo_rmse_pct:.2f}"
        typer.echo(f"  RMSE {fitted.rmse_pct:.2f} points; leave-one-condition-out RMSE {loo} points")
        if fitted.dispersion is not None:
            typer.echo(
                f"  deviance {fitted.deviance:.2f} on {fitted.observed.size - len(fitted.free)} degrees of "
                f"freedom, dispersion {fitted.dispersion:.2f} (about 1: binomial sampling explains the "
                "misfit; far above 1: the misfit is structural and the intervals reflect it)"
            )
