"""The follow-up tasks of the drives: every exposure (:func:`msdata.pipeline.exposures.exposure_cell`) and
every personal MISC model (:func:`msdata.pipeline.personal.fit_group`), each submitted to the executor as
soon as the drives it needs are done, so that they run in the worker processes while the other drives
are analysed instead of in this process once all are done. The profile-likelihood intervals of a model
fitted once every drive is done (the last participant's, which nothing else runs beside) are follow-ups
of its fit: each end of each interval (:func:`msdata.svc.fit.pending_end`) is a task of its own, so
that they share the workers instead of running one after the other in one of them; a model fitted
while drives remain has its intervals computed by its fit's task (no extra tasks to send).

A follow-up is only a head start: :func:`msdata.runner._gather.gather_models` uses its result when it was
computed from exactly the drives the gathered table uses, and computes it itself otherwise (a task that
failed, a participant rated in a drive the manifest does not name them in); the tables are the same
either way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline import DriveOptions, DriveResult
    from msdata.pipeline.exposures import ExposurePart
    from msdata.pipeline.personal import GroupFit, PersonalFit
    from msdata.session import Session
    from msdata.svc.fit import PendingIntervals

Cell = tuple[str, str, str]  # participant, condition, role
Group = tuple[str, "str | None"]  # participant, role (None: every role)
Ready = tuple[
    Literal["exposure", "fit", "ci"], Any, Callable[..., Any], tuple[Any, ...]
]  # kind, key, task function, its arguments
End = tuple[float, bool, int]  # an interval end: θ, open?, the parameter sets evaluated
Partial = tuple["PersonalFit", list["pd.DataFrame"], dict[int, End]]  # a model, its courses, its ends so far
Exposure = tuple["ExposurePart", "bytes | None"]  # an exposure, its signal file's bytes (None: no signals)


def _exposure_task(
    session: Session, key: Cell, drives: list[str], results: Mapping[str, DriveResult], options: DriveOptions
) -> Exposure:
    """One exposure, and its signal file's bytes (Parquet, as the tables' writer writes it: encoded
    here, in the worker, rather than in the main process); a task (module-level so that processes and
    Dask can pickle it)."""
    from msdata.pipeline.exposures import exposure_cell
    from msdata.runner._encode import encode_frame

    part = exposure_cell(session, key, drives, results, options)
    return part, None if part[1] is None else encode_frame(part[1])


def _fit_task(
    session: Session, pid: str, results: Sequence[DriveResult], start: str, later: bool = False
) -> list[tuple[Group, GroupFit]]:
    """Every personal model of one participant (one, or one per role) from ``results`` (every drive the
    manifest names them in), their intervals pending (``later``: each end a task, :func:`_end_task`) or
    computed here; a task."""
    from msdata.pipeline.personal import fit_group, personal_groups

    ci: bool | Literal["later"] = "later" if later else True
    groups = [g for g in personal_groups(session, results) if g[0] == pid]
    return [(g, _portable(fit_group(session, results, g, start, ci=ci))) for g in groups]


def _end_task(pending: PendingIntervals, j: int, direction: float) -> End:
    """One end of a model's pending interval (:func:`msdata.svc.fit.pending_end`); a task."""
    from msdata.svc.fit import pending_end

    return pending_end(pending, j, direction)


def _portable(done: GroupFit) -> GroupFit:
    """A group's model with its fit's read-only mappings (which do not pickle) as dicts, to travel back
    from a worker (:func:`_restored` is the inverse)."""
    from msdata.pipeline.personal import PersonalFit

    pf, courses = done
    if not isinstance(pf, PersonalFit):
        return done
    r = pf.result
    res = dataclasses.replace(r, bounds=dict(r.bounds), ci=dict(r.ci), ci_open=dict(r.ci_open))
    return dataclasses.replace(pf, result=res), courses


def _restored(done: GroupFit) -> GroupFit:
    """The model as :func:`msdata.pipeline.personal.fit_group` returned it in the worker."""
    from msdata.pipeline.personal import PersonalFit

    pf, courses = done
    if not isinstance(pf, PersonalFit):
        return done
    r = pf.result
    res = dataclasses.replace(
        r, bounds=MappingProxyType(r.bounds), ci=MappingProxyType(r.ci), ci_open=MappingProxyType(r.ci_open)
    )
    return dataclasses.replace(pf, result=res), courses


@dataclass
class Followups:
    """The follow-up tasks of one run: which are submitted, and the results of those done.

    ``fits``: whether personal models are wanted (``[analysis] fit_misc``, and no cached entry of them
    to be used); ``fit_inputs``: the drives each participant's models were fitted to."""

    session: Session
    options: DriveOptions
    drive_ids: list[str]
    people_of: dict[str, list[str]]
    fits: bool
    start: str = ""
    exposures: dict[Cell, Exposure] = field(default_factory=dict)  # each with its signal file's bytes
    models: dict[Group, GroupFit] = field(default_factory=dict)
    fit_inputs: dict[str, tuple[str, ...]] = field(default_factory=dict)
    _cells: dict[Cell, list[str]] = field(default_factory=dict)
    _submitted: set[Any] = field(default_factory=set)
    _partial: dict[Group, Partial] = field(default_factory=dict)
    _ends: list[Ready] = field(default_factory=list)

    def __post_init__(self) -> None:
        from msdata.pipeline.exposures import exposure_cells

        self._cells = exposure_cells(self.session)
        if self.fits:
            from msdata.pipeline.personal import personal_start

            self.start = personal_start(self.session)

    def ready(self, results: Mapping[str, DriveResult], failed: Mapping[str, str]) -> list[Ready]:
        """The follow-ups whose drives are all done (``results``) or failed, not submitted yet, the
        interval ends of the models fitted first."""
        finished = set(results) | set(failed)
        out, self._ends = self._ends, []
        for key, drives in self._cells.items():
            if ("exposure", key) not in self._submitted and finished.issuperset(drives):
                self._submitted.add(("exposure", key))
                mine = {d: results[d].for_followups([key[2]]) for d in drives if d in results}
                out.append(("exposure", key, _exposure_task, (self.session, key, drives, mine, self.options)))
        people = sorted({p for d in self.drive_ids for p in self.people_of.get(d, [])}) if self.fits else []
        for pid in people:
            drives = [d for d in self.drive_ids if pid in self.people_of.get(d, [])]
            if ("fit", pid) not in self._submitted and finished.issuperset(drives):
                self._submitted.add(("fit", pid))
                used = [results[d].for_followups() for d in drives if d in results]
                self.fit_inputs[pid] = tuple(r.drive for r in used)
                # once every drive is done, nothing else is left to run beside the fit: its interval
                # ends are tasks of their own, to share the workers (before, the fit task's own)
                later = finished.issuperset(self.drive_ids)
                out.append(("fit", pid, _fit_task, (self.session, pid, used, self.start, later)))
        return out

    def finished(self, kind: str, key: Any, res: Any) -> None:
        """A follow-up's result (an exception, or a worker that died, is dropped: gathering computes
        that part itself; for an interval end, the whole model)."""
        if kind == "ci":
            self._end_done(key, res)
        elif isinstance(res, BaseException):
            return
        elif kind == "exposure":
            self.exposures[key] = res
        else:
            for g, m in res:
                self._fitted(g, _restored(m))

    def exposure_files(self) -> dict[str, bytes]:
        """The signal files the exposures' tasks encoded (:attr:`exposures`), by exposure id."""
        return {str(part[0]["exposure"]): data for part, data in self.exposures.values() if data is not None}

    def _fitted(self, group: Group, done: GroupFit) -> None:
        """A group's model fitted: kept if complete, else its interval ends queued (:meth:`ready`)."""
        from msdata.pipeline.personal import PersonalFit

        pf, courses = done
        pending = pf.result.pending if isinstance(pf, PersonalFit) else None
        if not isinstance(pf, PersonalFit) or pending is None:
            self.models[group] = done
            return
        self._partial[group] = (pf, courses, {})
        self._ends += [
            ("ci", (group, i), _end_task, (pending, j, direction))
            for i, (j, direction) in enumerate(pending.ends)
        ]

    def _end_done(self, key: tuple[Group, int], res: Any) -> None:
        """An interval end computed: the model complete once every end is (a failed end drops it)."""
        import dataclasses

        from msdata.svc.fit import with_intervals

        group, i = key
        if group not in self._partial:
            return
        if isinstance(res, BaseException):
            del self._partial[group]
            return
        pf, courses, ends = self._partial[group]
        ends[i] = res
        if pf.result.pending is not None and len(ends) == len(pf.result.pending.ends):
            result = with_intervals(pf.result, [ends[n] for n in range(len(ends))])
            self.models[group] = dataclasses.replace(pf, result=result), courses
            del self._partial[group]

    def model(self, group: Group, results: Sequence[DriveResult]) -> GroupFit | None:
        """The group's model if it was fitted to every drive of ``results`` that has ratings of its
        participant (else ``None``: it is fitted again)."""
        pid = group[0]
        rated = tuple(r.drive for r in results if len(r.ratings) and (r.ratings["participant"] == pid).any())
        used = self.fit_inputs.get(pid)
        if group not in self.models or used is None or not set(rated) <= set(used):
            return None
        return self.models[group]
