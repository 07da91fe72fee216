#!/usr/bin/env bash
# Set up everything the tests need on a fresh machine, then run them.
#   bash tools/test.sh            all tests in bpy 5.0.1, then the Blender tests in bpy 4.2 LTS
#   bash tools/test.sh -k field   extra arguments go to pytest (bpy 5.0.1 run only)
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-$(command -v python3.11 || true)}
if [ -z "$PY" ]; then
    echo "tools/test.sh: Python 3.11 is needed (bpy 5.0 and 4.2 wheels are built for it)" >&2
    exit 2
fi

venv() {  # venv DIR REQUIREMENTS
    if [ ! -x "$1/bin/python" ] || ! cmp -s "$2" "$1/.requirements"; then
        rm -rf "$1"
        "$PY" -m venv "$1"
        "$1/bin/python" -m pip install --quiet --disable-pip-version-check -r "$2"
        cp "$2" "$1/.requirements"
    fi
}

venv .venv requirements-test.txt
.venv/bin/python -m pytest -q "$@"

if [ $# -eq 0 ] && [ -z "${SKIP_BL42:-}" ]; then
    venv .venv-bl42 requirements-bl42.txt
    .venv-bl42/bin/python -m pytest -q -m blender
fi
