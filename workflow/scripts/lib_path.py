"""Puts the workflow's library (workflow/lib) on a script job's path: `import lib_path` comes first.

Snakemake runs a `script:` with the script's own folder on the path; the modules the scripts share
live apart from them, in workflow/lib.
"""

import sys
from pathlib import Path

LIB = str(Path(__file__).resolve().parents[1] / "lib")
if LIB not in sys.path:
    sys.path.insert(0, LIB)
