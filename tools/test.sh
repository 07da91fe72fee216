#!/usr/bin/env bash
# Set up everything the tests need on a fresh machine, then run them.
#   bash tools/test.sh            all tests in bpy 5.0.1, then the Blender tests again in bpy 4.2 LTS,
#                                 then the core tests with numpy 2 and no bpy
#   bash tools/test.sh -k field   extra arguments go to pytest (bpy 5.0.1 run only)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/env.sh

venv_setup .venv requirements-test.txt
.venv/bin/python -m pytest -q "$@"

if [ $# -eq 0 ] && [ -z "${SKIP_BL42:-}" ]; then
    venv_setup .venv-bl42 requirements-bl42.txt
    .venv-bl42/bin/python -m pytest -q -m blender
fi

if [ $# -eq 0 ] && [ -z "${SKIP_NP2:-}" ]; then
    venv_setup .venv-np2 requirements-core-np2.txt
    .venv-np2/bin/python -m pytest -q -m "not blender" --ignore-glob="tests/test_blender_*"
fi
