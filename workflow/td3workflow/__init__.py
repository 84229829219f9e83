"""td3workflow: the library of the study's Snakemake workflow (workflow/td3workflow), installed beside td3core.

The experiment grid and its de-duplicated runs (study_grid), the checked config (study_config), where
runs live (study_paths), the cost model (cost), the registry of exhibits (exhibits), the tables shipped
runs come from (shipped_runs), and the statistics, tables and plots the exhibit scripts share. The
Snakefile, the scripts of workflow/scripts, the tools of workflow/tools and the tests import it by name
(`from td3workflow import study_grid`); pyproject.toml maps the package to this folder and
workflow/setup.sh installs it, editable, into .venv.
"""
