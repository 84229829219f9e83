#!/usr/bin/env bash
# Set up a fresh Debian/Ubuntu machine for td3-reacher: the offscreen OpenGL libraries MuJoCo's
# renderer needs (Figure 1), Graphviz's dot (the DAG's drawing) and the project's own virtual
# environment .venv/ with the exact Python environment of environment.lock plus this project's
# packages, editable (pyproject.toml):
# td3core and the workflow's library td3workflow (in workflow/td3workflow). Nothing is installed into the
# system Python (Debian 12 / Ubuntu 23.04+ refuse that: PEP 668), and nothing needs activating:
#
#   bash workflow/setup.sh && .venv/bin/snakemake --cores 2 --config scale=quick
#
# Idempotent: a second run checks and returns in seconds (the pip step is skipped while the
# stamp .venv/.lock.sha256 matches environment.lock). Usage: bash workflow/setup.sh
#   TD3_PYTHON  the interpreter that creates .venv (default: python3 on PATH; Python >= 3.11)
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
apt_install() { # apt_install PACKAGE...: Debian packages, quietly
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

GL_PACKAGES="libegl1 libegl-mesa0 libgl1 libosmesa6"
# Graphviz's `dot`: README.md draws the DAG with `snakemake ... --dag | dot -Tsvg > dag.svg`.
TOOL_PACKAGES="graphviz"
if command -v apt-get >/dev/null 2>&1; then
  missing=$(for p in $GL_PACKAGES $TOOL_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
  if [ -n "$missing" ]; then
    echo "setup: installing offscreen OpenGL for MuJoCo rendering and Graphviz for the DAG:" $missing
    # shellcheck disable=SC2086 # one word per package
    apt_install $missing
  fi
else
  echo "setup: no apt-get here; install EGL or OSMesa yourself for the Figure 1 rendering, and Graphviz (dot) for the DAG" >&2
fi

PY=${TD3_PYTHON:-python3}
VENV=.venv
if [ ! -x "$VENV/bin/python" ]; then
  command -v "$PY" >/dev/null 2>&1 || {
    echo "setup: no $PY on PATH; install Python 3.11 (Debian: apt-get install python3)" >&2
    exit 1
  }
  "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' || {
    echo "setup: $PY is Python $("$PY" -c 'import platform; print(platform.python_version())'); need >= 3.11" >&2
    exit 1
  }
  # Debian ships venv's pip bootstrap (ensurepip's wheels) in python3-venv: `import ensurepip`
  # works without it, only creating the environment fails. So try, and install it on failure.
  echo "setup: creating $VENV with $("$PY" -c 'import sys; print(sys.executable)')"
  if ! "$PY" -m venv "$VENV"; then
    rm -rf "$VENV"
    command -v apt-get >/dev/null 2>&1 || {
      echo "setup: $PY -m venv failed; install venv/ensurepip for it (Debian: python3-venv)" >&2
      exit 1
    }
    echo "setup: installing Debian's python3-venv (ensurepip for $PY), then again"
    apt_install python3-venv
    "$PY" -m venv "$VENV" || {
      rm -rf "$VENV"
      echo "setup: $PY -m venv failed even with python3-venv installed" >&2
      exit 1
    }
  fi
elif [ -n "${TD3_PYTHON:-}" ]; then
  echo "setup: $VENV exists (Python $("$VENV/bin/python" -c 'import platform; print(platform.python_version())')); TD3_PYTHON=$TD3_PYTHON is not used: rm -rf $VENV to rebuild with it" >&2
fi

STAMP=$VENV/.lock.sha256
HASH=$(sha256sum environment.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null)" != "$HASH" ]; then
  echo "setup: installing environment.lock into $VENV (torch is the CPU build, pinned)"
  rm -f "$STAMP"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r environment.lock
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps -e .
  echo "$HASH" >"$STAMP"
else
  echo "setup: $VENV matches environment.lock (stamp $STAMP); nothing to install"
fi
# td3core's mkl-isa product path preloads a one-function library built from td3core/native/mkl_isa.c
# (td3core/products.py). Where `--products auto` takes it (AMD with full-width AVX-512), a C compiler
# must be there to build it: install one if need be, and build it now rather than in the first job.
AUTO_PATH=$("$VENV/bin/python" -c 'from td3core import products as p; print(p.auto_path(p.cpu_id())[0])')
if [ "$AUTO_PATH" = mkl-isa ]; then
  if ! command -v "${CC:-cc}" >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing a C compiler for td3core's mkl-isa product path (MKL's AVX-512 kernels on this AMD CPU)"
    apt_install gcc libc6-dev
  fi
  "$VENV/bin/python" -c 'from td3core import products; print("setup: mkl-isa product path built:", products.library())' ||
    echo "setup: the mkl-isa product path cannot be built here; training takes the default path" >&2
fi
"$VENV/bin/python" -c 'import td3core, td3workflow, snakemake' || {
  echo "setup: $VENV is broken (td3core, td3workflow or snakemake not importable); rm -rf $VENV and run again" >&2
  exit 1
}
echo "setup: done; use $VENV/bin/snakemake and $VENV/bin/python (no activation needed)"
