"""The personal models' interval ends as follow-up tasks of their fit (msdata.runner._follow): the model
put together from ends computed apart is the serial fit's, and a failed end leaves the gathering to fit
the model itself, with the same table."""

from __future__ import annotations

import pandas as pd
import pytest

from msdata.pipeline import analyse_drive
from msdata.pipeline.personal import fit_group, personal_start
from msdata.runner import sample_session_path
from msdata.runner._follow import Followups
from msdata.runner._gather import _personal_models
from msdata.runner._plan import checked_options
from msdata.runner._run import RunConfig
from msdata.session import load_session

DRIVES = ["P01-mild", "P01-hard"]


@pytest.fixture(scope="module")
def setting():  # type: ignore[no-untyped-def]
    session = load_session(sample_session_path())
    options = checked_options(RunConfig(session=sample_session_path(), out_dir="unused"), session)
    results = {d: analyse_drive(session, d, options) for d in DRIVES}
    return session, options, results


def _follow(setting, fail: int | None = None) -> Followups:  # type: ignore[no-untyped-def]
    """P01's model as the runner makes it: the fit, then every end as its own task (``fail``: that end
    raises instead)."""
    session, options, results = setting
    follow = Followups(session, options, DRIVES, {d: ["P01"] for d in DRIVES}, fits=True)
    fits = [r for r in follow.ready(results, {}) if r[0] == "fit"]
    assert [r[1] for r in fits] == ["P01"]
    kind, key, fn, args = fits[0]
    follow.finished(kind, key, fn(*args))
    assert follow.model(("P01", None), list(results.values())) is None  # the ends are still to come
    ends = follow.ready(results, {})
    assert [r[0] for r in ends] == ["ci"] * 8  # four free parameters, two ends each
    for n, (kind, key, fn, args) in enumerate(ends):
        follow.finished(kind, key, RuntimeError("worker failed") if n == fail else fn(*args))
    assert follow.ready(results, {}) == []
    return follow


def test_ends_computed_apart_give_the_serial_model(setting) -> None:  # type: ignore[no-untyped-def]
    session, _options, results = setting
    used = list(results.values())
    follow = _follow(setting)
    got = follow.model(("P01", None), used)
    assert got is not None
    pf, courses = got
    want, want_courses = fit_group(session, used, ("P01", None), personal_start(session))
    assert pf.result.pending is None
    assert dict(pf.result.ci) == dict(want.result.ci)  # type: ignore[union-attr]
    assert dict(pf.result.ci_open) == dict(want.result.ci_open)  # type: ignore[union-attr]
    assert pf.result.n_evaluations == want.result.n_evaluations  # type: ignore[union-attr]
    for a, b in zip(courses, want_courses, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    table = _personal_models(session, used, follow).table
    pd.testing.assert_frame_equal(table, _personal_models(session, used, None).table, check_exact=True)


def test_a_failed_end_leaves_the_model_to_the_gathering_with_the_same_table(setting) -> None:  # type: ignore[no-untyped-def]
    session, _options, results = setting
    used = list(results.values())
    follow = _follow(setting, fail=3)
    assert follow.model(("P01", None), used) is None
    gathered = _personal_models(session, used, follow)
    serial = _personal_models(session, used, None)
    pd.testing.assert_frame_equal(gathered.table, serial.table, check_exact=True)
    pd.testing.assert_frame_equal(gathered.courses, serial.courses, check_exact=True)


def test_only_a_fit_made_once_every_drive_is_done_leaves_its_ends_to_tasks(setting) -> None:  # type: ignore[no-untyped-def]
    """While drives remain, the fit's task computes its intervals itself (nothing else to send); once
    every drive is done, the ends are tasks of their own."""
    session, options, results = setting
    people = {d: ["P01"] for d in DRIVES} | {"P02-mild": ["P02"]}
    follow = Followups(session, options, [*DRIVES, "P02-mild"], people, fits=True)
    fits = [r for r in follow.ready(results, {}) if r[0] == "fit"]
    assert [(r[1], r[3][-1]) for r in fits] == [("P01", False)]
    done = Followups(session, options, DRIVES, {d: ["P01"] for d in DRIVES}, fits=True)
    assert [r[3][-1] for r in done.ready(results, {}) if r[0] == "fit"] == [True]
