"""The watch over an invocation a user started here: while it trains, its progress line a minute
(progress_report) and, for local execution, Ctrl-C or SIGTERM ending it with a short message
(clean_stop). Started at onstart (the DAG is built; never for dry runs), ended at onsuccess and onerror.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from td3core.options import RunOptions

from . import clean_stop, progress_report


@dataclass
class Watch:
    progress: progress_report.Reporter | None = None
    stop: clean_stop.CleanStop | None = None

    def end(self) -> None:
        """The progress line ends; after a clean stop, its message."""
        if self.progress is not None:
            self.progress.stop()
        if self.stop is not None:
            self.stop.finish()


def start(groups, planned: set[str] | None, logger, local: bool) -> Watch:
    """Watch the training groups of `groups` whose rules are `planned` (None: every group): the progress
    line over their runs not yet finished, and the clean stop where jobs run on this machine (`local`)."""
    from snakemake.settings.enums import Quietness

    groups = [g for g in groups if planned is None or g.rule_name in planned]
    runs = {r.dir: r.steps for g in groups for r in g.runs if not os.path.exists(f"{r.dir}/run.json")}
    watch, on_stop = Watch(), []
    if runs:
        emit = lambda text: logger.info(text, extra={"quietness": Quietness.PROGRESS})
        watch.progress = progress_report.Reporter(progress_report.Progress(runs), emit).start()
        on_stop.append(watch.progress.stop)
    if local:
        training = {
            g.rule_name: clean_stop.TrainingJob(
                [r.dir for r in g.runs], str(RunOptions(out=g.out).checkpoint_path(g.seeds)), g.runs[0].steps
            )
            for g in groups
        }
        watch.stop = clean_stop.CleanStop(logger, training, on_stop).install()
    return watch
