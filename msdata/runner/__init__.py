"""The batch runner behind ``msdata run``: orchestration only, no science.

A run is a plan, then tasks, then a gather step, each a function whose state is declared in one place and
passed explicitly:

- **plan** (:mod:`msdata.runner._plan`, :func:`plan_run`): validate the configuration, compute every
  drive's cache key and the session tables' key, decide whether anything changed since the last run
  (then nothing is computed or written), which drives the cache holds, the order the others are
  submitted in, and whether the reports are kept;
- **execute** (:mod:`msdata.runner._run`, :mod:`msdata.runner._executor`): every drive is an independent
  task (:func:`msdata.pipeline.analyse_drive`: in this process, on local processes with ``jobs > 1``, or
  on a Dask distributed cluster with ``scheduler=``), cached and its signals written as soon as it is
  done;
- **gather** (:mod:`msdata.runner._gather`): the per-run and per-drive tables, the exposures, the
  personal models and :func:`msdata.stats.session_comparisons`, written atomically (temporary name, then
  rename), so that an interrupted run never leaves a partial file;
- then the reports, one task each, and the provenance, written last. The participant reports need the
  exposures and the personal models only: they are submitted first, and drawn by the workers while this
  process computes the statistics and writes the tables; the group report follows.

Finished drives are cached under ``<out>/.cache`` keyed by the SHA-256 of their input files and the
resolved configuration: a second run with the same inputs reuses them (unless ``force``) and gives the
same numbers.

Outputs in ``out_dir``::

    metrics.csv, metrics.parquet      per-run × role metrics (msdata.schema)
    drives.csv, drives.parquet        per-drive × role: the drive MSI (model over the whole drive)
    stats.csv, stats.parquet, stats.txt
    ratings.csv, ratings.parquet      per rating (drives with ratings): the rated and predicted MISC
    misc_fits.csv, misc_fits.parquet  per participant (``fit_misc``): the personal MISC model
    misc_courses.parquet              the personal models' MISC time courses per drive × role
    findings.csv                      every data-quality finding, with drive/run/role
    alignment.csv                     clock-alignment estimates per drive and stream
    signals/<drive>/run<k>_<role>.parquet   the aligned head-frame signals fed to the model per run
    signals/<drive>/drive_<role>.parquet    the same over the whole drive, with the rest
    reports/<participant>.pdf, reports/group.pdf
    provenance.json                   versions, command line, configuration, SHA-256 of inputs and outputs
"""

from msdata._malloc import keep_freed_memory
from msdata.runner._executor import Executor, available_cores, prestart_workers, progress_wanted
from msdata.runner._gather import (
    RunOutcome,
    _findings_table,
    _statistics,
    human_data_lines,
    write_table_files,
)
from msdata.runner._plan import (
    ProgressMode,
    RunConfig,
    checked_options,
    default_out_dir,
    drive_order,
    msdata_source_digest,
    sample_session_path,
    sha256_file,
    statistics_choices,
)
from msdata.runner._reports import check_complete, write_reports
from msdata.runner._run import run_session
from msdata.runner._summary import summary_text

__all__ = [
    "Executor",
    "ProgressMode",
    "RunConfig",
    "RunOutcome",
    "_findings_table",
    "_statistics",
    "available_cores",
    "check_complete",
    "checked_options",
    "default_out_dir",
    "drive_order",
    "human_data_lines",
    "keep_freed_memory",
    "msdata_source_digest",
    "prestart_workers",
    "progress_wanted",
    "run_session",
    "sample_session_path",
    "sha256_file",
    "statistics_choices",
    "summary_text",
    "write_reports",
    "write_table_files",
]
