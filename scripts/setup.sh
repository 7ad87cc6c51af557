#!/usr/bin/env bash
# Creates .venv and installs lunarexp with its dev extras. Idempotent.
#   bash scripts/setup.sh            # exact versions from requirements.lock (default)
#   bash scripts/setup.sh --latest   # the newest versions pyproject.toml's ranges allow
# torch is installed first, pinned to the CPU build (2.13.0) that this machine keeps on disk:
# a bare `torch` requirement would resolve a multi-GB CUDA build. The mode is written to
# .venv/lunarexp-setup, which the test suite reads to check the installed versions.
set -euo pipefail
cd "$(dirname "$0")/.."
MODE=lock
for arg in "$@"; do
  case "$arg" in
    --latest) MODE=latest ;;
    *) echo "setup: unknown argument $arg (expected --latest)" >&2; exit 2 ;;
  esac
done
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
PIP=(.venv/bin/python -m pip install -q)
TORCH=$(bash scripts/torch-requirement.sh)
if [ "$MODE" = lock ]; then
  "${PIP[@]}" -r requirements.lock
  "${PIP[@]}" --no-deps -e .
else
  "${PIP[@]}" --upgrade pip
  "${PIP[@]}" "$TORCH"
  # Upgrade everything within the ranges, but keep torch at the CPU build on disk.
  echo "$TORCH" > .venv/torch-constraint.txt
  "${PIP[@]}" --upgrade --upgrade-strategy eager -c .venv/torch-constraint.txt -e '.[dev]'
fi
echo "$MODE" > .venv/lunarexp-setup
# Offscreen rendering for videos (MUJOCO_GL=osmesa); optional, tests skip without it.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    (apt-get install -y -qq libosmesa6 >/dev/null 2>&1 \
      || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libosmesa6 >/dev/null 2>&1)) \
      || echo "setup: libosmesa6 not installed; video rendering will be skipped" >&2
  fi
fi
echo "setup: .venv ready from the $MODE set ($(.venv/bin/python -c 'import torch, mujoco, rsl_rl, importlib.metadata as m; print("torch", torch.__version__, "mujoco", mujoco.__version__, "rsl-rl-lib", m.version("rsl-rl-lib"))'))"
