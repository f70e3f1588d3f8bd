"""``msdata simulate slalom|sweep``: the paper's simulation study (Fig. 5 and Fig. 6). No science here:
every number comes from :mod:`msdata.simulate`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from msdata.cli._app import app

simulate_app = typer.Typer(
    help="The paper's simulation study: a sedan in a pylon slalom with four head conditions (Fig. 5) "
    "and a head-roll amplitude sweep (Fig. 6).",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(simulate_app, name="simulate")

ParamsOpt = Annotated[str, typer.Option("--params", "-p", help="SVC parameter set.")]
SpeedOpt = Annotated[float, typer.Option("--speed-kmh", help="Vehicle speed, km/h.")]
GapOpt = Annotated[float, typer.Option("--gap-m", help="Pylon gap, m.")]
SlalomOpt = Annotated[float, typer.Option("--slalom-s", help="Duration of the slalom, s.")]
StopOpt = Annotated[float, typer.Option("--stop-s", help="Time stopped after the slalom, s.")]
AmpOpt = Annotated[
    float | None,
    typer.Option("--amplitude-m", help="Lateral amplitude of the target path, m (default: speed/gap rule)."),
]
MethodOpt = Annotated[str, typer.Option("--method", help="SVC integration method: rk4 or euler.")]
JobsOpt = Annotated[int, typer.Option("--jobs", "-j", help="Threads for the SVC batch (-1: all cores).")]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", help="Write PNG, PDF and CSV into this folder.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")]


OmegaOpt = Annotated[
    str,
    typer.Option("--omega", help="Head ω of the conditions: kinematic or paper (the formulas literally)."),
]


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"msdata: {message}", err=True)
    raise typer.Exit(code)


def _common(
    params: str,
    speed_kmh: float,
    gap_m: float,
    slalom_s: float,
    stop_s: float,
    amplitude_m: float | None,
    method: str,
    jobs: int,
) -> dict[str, Any]:
    """The keywords of :func:`msdata.simulate.simulate_fig5` and ``simulate_fig6`` from the options both
    commands share (in their order; the speed in m/s)."""
    return {
        "params": params,
        "speed_m_s": speed_kmh / 3.6,
        "gap_m": gap_m,
        "slalom_s": slalom_s,
        "stop_s": stop_s,
        "amplitude_m": amplitude_m,
        "method": method,
        "n_jobs": jobs,
    }


def _os_error(err: OSError) -> None:
    _fail(f"{err.filename or ''}: {err.strerror or err}")


def _wrote(paths: dict[str, Path]) -> None:
    for p in paths.values():
        typer.echo(f"wrote {p}", err=True)


@simulate_app.command("slalom", short_help="Fig. 5: MSI time course of four head conditions in the slalom.")
def slalom_cmd(
    *,
    out: OutOpt = None,
    as_json: JsonOpt = False,
    params: ParamsOpt = "wada2018",
    speed_kmh: SpeedOpt = 30.0,
    gap_m: GapOpt = 15.0,
    slalom_s: SlalomOpt = 1800.0,
    stop_s: StopOpt = 1200.0,
    amplitude_m: AmpOpt = None,
    method: MethodOpt = "rk4",
    omega: OmegaOpt = "kinematic",
    jobs: JobsOpt = 1,
) -> None:
    """Fig. 5: MSI time course of the compliant, vertical, resistant and GIA head conditions.

    --json prints {"compliant": {"peak_msi": %, "peak_time_s": s, ...}, "vertical": ..., "resistant": ...,
    "gia": ...}. Exit code 2 on invalid options.
    """
    from msdata.errors import MsdataError
    from msdata.simulate import simulate_fig5, write_fig5

    common = _common(params, speed_kmh, gap_m, slalom_s, stop_s, amplitude_m, method, jobs)
    try:
        res = simulate_fig5(**common, omega_convention=omega)  # type: ignore[arg-type]
        paths = write_fig5(res, out) if out is not None else {}
    except MsdataError as err:
        _fail(str(err))
        return
    except OSError as err:
        _os_error(err)
        return
    _print_fig5(res, as_json)
    _wrote(paths)


def _print_fig5(res: Any, as_json: bool) -> None:
    """Per head condition: the peak (and when), the value at the end of the slalom and at the end, the
    head-roll amplitude; as JSON or as a table."""
    o, q = res.output, res.output.quantity
    summary = {
        str(r["condition"]): {
            f"peak_{q}": float(r[o.peak]),
            "peak_time_s": float(r["peak_time_s"]),
            f"{q}_end_slalom": float(r[o.end_slalom]),
            f"{q}_end": float(r[o.end]),
            "head_roll_amplitude_deg": float(r["head_roll_amplitude_deg"]),
        }
        for r in res.summary.to_dict("records")
    }
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    head = f"peak {o.name} {o.unit}"
    typer.echo(f"{'condition':<10} {head:>14} {'peak at s':>10} {'head roll amp deg':>18}")
    for cond, s in summary.items():
        typer.echo(
            f"{cond:<10} {s[f'peak_{q}']:>14.3f} {s['peak_time_s']:>10.1f} "
            f"{s['head_roll_amplitude_deg']:>18.2f}"
        )


@simulate_app.command("sweep", short_help="Fig. 6: peak MSI against the head-roll amplitude.")
def sweep_cmd(
    *,
    out: OutOpt = None,
    as_json: JsonOpt = False,
    params: ParamsOpt = "wada2018",
    speed_kmh: SpeedOpt = 30.0,
    gap_m: GapOpt = 15.0,
    slalom_s: SlalomOpt = 1800.0,
    stop_s: StopOpt = 1200.0,
    amplitude_m: AmpOpt = None,
    min_deg: Annotated[float, typer.Option("--min-deg", help="Smallest head-roll amplitude, deg.")] = -30.0,
    max_deg: Annotated[float, typer.Option("--max-deg", help="Largest head-roll amplitude, deg.")] = 50.0,
    step_deg: Annotated[float, typer.Option("--step-deg", help="Amplitude step, deg.")] = 5.0,
    method: MethodOpt = "rk4",
    jobs: JobsOpt = 1,
) -> None:
    """Fig. 6: peak MSI against the head-roll amplitude (> 0 centripetal: toward the curve centre).

    --json prints {"sweep": [[amplitude_deg, peak_msi], ...], "min_amplitude_deg": ...,
    "min_amplitude_refined_deg": ..., "gia_amplitude_deg": ...}. Exit code 2 on invalid options.
    """
    import numpy as np

    from msdata.errors import MsdataError
    from msdata.simulate import simulate_fig6, write_fig6

    if not step_deg > 0 or max_deg < min_deg:
        _fail(f"invalid amplitude range: expected --min-deg ≤ --max-deg and --step-deg > 0, found "
              f"{min_deg:g}, {max_deg:g}, {step_deg:g}")  # fmt: skip
        return
    amps = np.arange(min_deg, max_deg + step_deg * 1e-6, step_deg)
    common = _common(params, speed_kmh, gap_m, slalom_s, stop_s, amplitude_m, method, jobs)
    try:
        sweep = simulate_fig6(amps, **common)
        paths = write_fig6(sweep, out) if out is not None else {}
    except MsdataError as err:
        _fail(str(err))
        return
    except OSError as err:
        _os_error(err)
        return
    _print_fig6(sweep, as_json)
    _wrote(paths)


def _print_fig6(sweep: Any, as_json: bool) -> None:
    """The peak per amplitude and the amplitude of the smallest peak (on the grid and refined by a
    parabola), with the GIA head's amplitude in the JSON; as JSON or as a table."""
    from msdata.simulate import find_min_amplitude, sweep_output

    grid, refined = find_min_amplitude(sweep)
    o = sweep_output(sweep)
    pairs = [[float(a), float(m)] for a, m in zip(sweep["amplitude_deg"], sweep[o.peak], strict=True)]
    if as_json:
        doc = {
            "sweep": pairs,
            "min_amplitude_deg": grid,
            "min_amplitude_refined_deg": refined,
            "gia_amplitude_deg": float(sweep["gia_amplitude_deg"].iloc[0]),
        }
        typer.echo(json.dumps(doc, indent=2))
        return
    head = f"peak {o.name} {o.unit}"
    typer.echo(f"{'amplitude deg':>13} {head:>14}")
    for a, m in pairs:
        typer.echo(f"{a:>13.1f} {m:>14.3f}")
    typer.echo(f"minimum at {grid:g} deg (parabolic refinement {refined:.1f} deg)")
