"""The report's captions as `snakemake --report` renders them: Jinja with the workflow's config (checked,
defaults filled in), then docutils. A caption naming a setting that is not there renders as a blank
that docutils then reads as an indented block (the report's "Unexpected indentation" box), so both
steps must pass without a message, for every caption of every exhibit built at every scale."""

import io

import jinja2
import pytest
from docutils.core import publish_parts
from workflow_support import REPO

from td3workflow import exhibits, study_config, study_grid

SCALES = list(study_config.load_config()["scales"])


def captions(config: dict, scale: str) -> list[str]:
    """The caption stems of the exhibits built at `scale` (any of their experiments enabled), and the
    report's front page."""
    on = set(study_grid.experiment_names(config, scale=scale))
    stems = {cap for ex in exhibits.EXHIBITS if on & set(ex.experiments) for _, _, cap in ex.files() if cap}
    return sorted(stems) + ["workflow"]


class _Snakemake:
    """What a caption sees as `snakemake` (snakemake.report renders with the job's config)."""

    def __init__(self, config):
        self.config = config


@pytest.mark.parametrize("scale", SCALES)
def test_every_caption_renders_without_a_docutils_message(scale):
    config = study_config.load_config(scale=scale)
    env = jinja2.Environment(undefined=jinja2.StrictUndefined)
    problems = []
    for stem in captions(config, scale):
        text = (REPO / "workflow" / "report" / f"{stem}.rst").read_text()
        try:
            rst = env.from_string(text).render(snakemake=_Snakemake(config), categories={}, files={})
        except jinja2.UndefinedError as e:
            problems.append(f"{stem}.rst: {e}")
            continue
        messages = io.StringIO()
        publish_parts(rst, writer="html", settings_overrides={"warning_stream": messages, "report_level": 1})
        if messages.getvalue():
            problems.append(f"{stem}.rst: {messages.getvalue().strip()}")
    assert not problems, "\n".join(problems)


def test_the_check_sees_a_blank_setting():
    """A caption reading a setting that is missing is caught (the check is not vacuous)."""
    env = jinja2.Environment(undefined=jinja2.StrictUndefined)
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("every {{ m.measure_every }} steps").render(m={})
    messages = io.StringIO()
    rst = "Scale ``smoke``:\n2 seeds, measured every\n steps inside the runs."  # a blank setting mid-paragraph
    publish_parts(rst, writer="html", settings_overrides={"warning_stream": messages})
    assert "Unexpected indentation" in messages.getvalue()
