"""How one drive is analysed, one module per stage, in the order they run.

=================  ==================================================  =====================================
stage              function                                             result
=================  ==================================================  =====================================
1. load            :func:`~msdata.pipeline.load.load_streams`          streams as read (``msdata.io``)
2. clocks          :func:`~msdata.pipeline.clocks.align_streams`       all streams on one vehicle-time grid
3. mountings       :func:`~msdata.pipeline.mountings.estimate_mountings`  still periods, mountings, gravity
4. frames          :func:`~msdata.pipeline.frames.compute_frames`      vehicle and head frames
5. runs            :func:`~msdata.pipeline.runs.find_runs`             the run windows (on the vehicle a_y)
6. run metrics     :func:`~msdata.pipeline.run_metrics.compute_run_metrics`  head roll, r, a_y per run × role
7. drive model     :func:`~msdata.pipeline.model.run_drive_model`      run and drive MSI (SVC model), MISC
8. ratings         :func:`~msdata.pipeline.ratings.rate_drive`         ratings beside the predicted MISC
9. grading         :func:`~msdata.pipeline.grade.grade_findings`       each finding's severity for the drive
=================  ==================================================  =====================================

:func:`analyse_drive` (:mod:`msdata.pipeline.drive`) composes them; each stage returns a small dataclass
with its findings, whose ``drive``, ``stream``, ``run`` and ``role`` the stage sets, and writes into no
other stage's result. Stages 6 and 7 share the model's head input (:class:`~msdata.pipeline.model_input.
HeadInput`) through :mod:`msdata.pipeline.model_input`, below both. Nothing below this package imports it.

Across drives, :mod:`msdata.pipeline.exposures` chains the drives of each participant × condition × role
in time into one **exposure** and runs the model over it, for the whole exposure and for the slalom runs
only (:func:`analyse_exposures`: the unit the statistics use), and :mod:`msdata.pipeline.personal` fits
a participant's personal MISC model to their ratings
(:func:`fit_personal_model`, :func:`fit_personal_models`) and predicts MISC for any analysed drive
(:func:`predict_misc`).
"""

from __future__ import annotations

from msdata.pipeline.drive import DriveResult, analyse_drive, with_finding
from msdata.pipeline.exposures import ExposureResult, analyse_exposures, exposure_cells
from msdata.pipeline.options import DriveOptions, resolve_options
from msdata.pipeline.personal import (
    PersonalFit,
    PersonalModels,
    drive_exposure,
    fit_personal_model,
    fit_personal_models,
    predict_misc,
)

__all__ = [
    "DriveOptions",
    "DriveResult",
    "ExposureResult",
    "PersonalFit",
    "PersonalModels",
    "analyse_drive",
    "analyse_exposures",
    "drive_exposure",
    "exposure_cells",
    "fit_personal_model",
    "fit_personal_models",
    "predict_misc",
    "resolve_options",
    "with_finding",
]
