#!/usr/bin/env bash
# Set up a fresh Debian/Ubuntu machine for td3-reacher: the offscreen OpenGL libraries MuJoCo's
# renderer needs (Figure 1) and the exact Python environment of environment.lock.
# Idempotent; safe to run again. Usage: bash workflow/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."

GL_PACKAGES="libegl1 libegl-mesa0 libgl1 libosmesa6"
if command -v apt-get >/dev/null 2>&1; then
  missing=$(for p in $GL_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
  if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    echo "setup: installing offscreen OpenGL for MuJoCo rendering: $missing"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
  fi
else
  echo "setup: no apt-get here; install EGL or OSMesa yourself for the Figure 1 rendering" >&2
fi

echo "setup: installing the Python environment from environment.lock"
python3 -m pip install -q --disable-pip-version-check -r environment.lock
python3 -m pip install -q --disable-pip-version-check --no-deps -e .
echo "setup: done"
