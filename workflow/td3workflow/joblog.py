"""The one way a script job logs: its warnings, progress and traceback go to its rule's log file."""

import sys


def to_log(snakemake) -> None:
    """Send this process's stderr to the job's log (`log:` of the rule that runs the script)."""
    sys.stderr = open(snakemake.log[0], "w")  # noqa: SIM115 (open for the life of the job)
