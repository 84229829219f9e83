"""Shared pytest setup."""

import sys
from pathlib import Path

# Figure/statistics scripts live in workflow/scripts and import each other by module name
# (they are run as `python workflow/scripts/X.py`); make the same imports work in tests.
_SCRIPTS = Path(__file__).resolve().parents[1] / "workflow" / "scripts"
if str(_SCRIPTS) not in sys.path:
    sys.path.insert(0, str(_SCRIPTS))
