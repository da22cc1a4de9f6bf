#!/usr/bin/env bash
# Set up conbots on a fresh machine: a virtual environment in .venv with the core, the FC and WESL
# task plugins and the test tools. Idempotent: rerunning only installs what is missing.
#
# torch is pinned to 2.13.0 first: on this project's machines that release is a CPU build that pip
# takes from local disk, while a bare `torch` requirement may pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "torch==2.13.0"
.venv/bin/python -m pip install --quiet -e ".[test]" -e plugins/fc -e plugins/wesl
echo "conbots is installed in .venv: $(.venv/bin/conbots --version)"
