"""Shared pytest setup."""

import sys
from pathlib import Path

# The workflow's modules import each other by name, as its jobs do (workflow/rules/common.smk puts
# them on the path): the library (workflow/lib), the exhibit scripts (workflow/scripts) and the
# command-line tools (workflow/tools).
_WORKFLOW = Path(__file__).resolve().parents[1] / "workflow"
for _folder in ("tools", "scripts", "lib"):
    if str(_WORKFLOW / _folder) not in sys.path:
        sys.path.insert(0, str(_WORKFLOW / _folder))
