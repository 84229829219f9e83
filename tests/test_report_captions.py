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


def captions(config: dict, scale: str) -> list[tuple[str, str | None]]:
    """(caption stem, the experiment its rule passes as `experiment`) of every exhibit built at `scale`
    on any of its tasks (study_grid.exhibit_experiments, the rules' own), and the report's front page."""
    tasks = {
        env for e in study_grid.experiment_names(config, scale=scale) for env in study_grid.experiment_envs(config, e)
    }
    found = set()
    for ex in exhibits.EXHIBITS:
        for env in sorted(tasks):
            shown = study_grid.exhibit_experiments(config, ex.experiments, env, scale)
            if shown and not ex.from_actors:
                found |= {(cap, shown[0]) for _, _, cap in ex.files() if cap}
            elif shown:
                found |= {(cap, None) for _, _, cap in ex.files() if cap}  # Figure 1's rule has no such param
    return sorted(found) + [("workflow", None)]


class _Snakemake:
    """What a caption sees as `snakemake` (snakemake.report renders with the job's config and params)."""

    def __init__(self, config, experiment):
        self.config = config
        self.params = type("Params", (), {"experiment": experiment})() if experiment else object()


@pytest.mark.parametrize("scale", SCALES)
def test_every_caption_renders_without_a_docutils_message(scale):
    config = study_config.load_config(scale=scale)
    env = jinja2.Environment(undefined=jinja2.StrictUndefined)
    problems = []
    for stem, experiment in captions(config, scale):
        text = (REPO / "workflow" / "report" / f"{stem}.rst").read_text()
        try:
            rst = env.from_string(text).render(snakemake=_Snakemake(config, experiment), categories={}, files={})
        except jinja2.UndefinedError as e:
            problems.append(f"{stem}.rst: {e}")
            continue
        messages = io.StringIO()
        publish_parts(rst, writer="html", settings_overrides={"warning_stream": messages, "report_level": 1})
        if messages.getvalue():
            problems.append(f"{stem}.rst: {messages.getvalue().strip()}")
    assert not problems, "\n".join(problems)


def test_table3_captions_read_the_experiment_their_rule_reads():
    """Table 3 reads returns_table where the scale runs it, else the ablations (the horizon scale): each
    caption gives the seeds and steps of that one."""
    env = jinja2.Environment(undefined=jinja2.StrictUndefined)
    text = (REPO / "workflow" / "report" / "table3_returns.rst").read_text()
    for scale, experiment, said in [
        ("verify", "returns_table", "10 × 30000 steps at scale ``verify``"),
        ("horizon", "ablations", "20 × 45000 steps at scale ``horizon``"),
    ]:
        config = study_config.load_config(scale=scale)
        ex = exhibits.BY_NAME["table3_returns"]
        assert study_grid.exhibit_experiments(config, ex.experiments, "Reacher-v5")[0] == experiment
        rst = env.from_string(text).render(snakemake=_Snakemake(config, experiment), categories={}, files={})
        assert said in " ".join(rst.split()), rst


def test_the_check_sees_a_blank_setting():
    """A caption reading a setting that is missing is caught (the check is not vacuous)."""
    env = jinja2.Environment(undefined=jinja2.StrictUndefined)
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("every {{ m.measure_every }} steps").render(m={})
    messages = io.StringIO()
    rst = "Scale ``smoke``:\n2 seeds, measured every\n steps inside the runs."  # a blank setting mid-paragraph
    publish_parts(rst, writer="html", settings_overrides={"warning_stream": messages})
    assert "Unexpected indentation" in messages.getvalue()
