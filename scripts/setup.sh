#!/usr/bin/env bash
# Creates .venv and installs lunarexp with its dev extras. Idempotent.
# torch is installed first, pinned to the CPU build (2.13.0) that this machine keeps on disk:
# a bare `torch` requirement would resolve a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -e '.[dev]'
# Offscreen rendering for videos (MUJOCO_GL=osmesa); optional, tests skip without it.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    (apt-get install -y -qq libosmesa6 >/dev/null 2>&1 \
      || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libosmesa6 >/dev/null 2>&1)) \
      || echo "setup: libosmesa6 not installed; video rendering will be skipped" >&2
  fi
fi
echo "setup: .venv ready ($(.venv/bin/python -c 'import torch, mujoco; print("torch", torch.__version__, "mujoco", mujoco.__version__)'))"
