#!/usr/bin/env bash
# Set up everything the tests need on a fresh machine, then run them: one stage per supported Blender.
#   bash tools/test.sh            1. every test in bpy 5.0.1 (Python 3.11, numpy 1.26)
#                                 2. the Blender tests in bpy 4.2.23 LTS       (Python 3.11)
#                                 3. the Blender tests in bpy 4.5.17 LTS       (Python 3.11)
#                                 4. every test in bpy 5.2.3 LTS               (Python 3.13, numpy 2)
#                                 5. the core and CLI tests with numpy 2 and no bpy at all
#   bash tools/test.sh -k field   extra arguments go to pytest (stage 1 only; an existing .venv is used as
#                                 it is: no set-up, no fetch)
#   bash tools/test.sh --quick    the core and layout tests but the slow ones (no bpy needed, under a minute)
#                                 in .venv, with no set-up when it exists; further arguments go to pytest
# Each Blender stage builds the extension with that Blender's own tool, installs the zip in an isolated
# user folder and exercises the installed copy (tests/test_blender_package.py). Existing venvs with the
# same pins are reused. SKIP_BL42=1, SKIP_BL45=1, SKIP_BL52=1, SKIP_NP2=1 leave a stage out.
set -euo pipefail
cd "$(dirname "$0")/.."

# Chosen tests, and the quick loop: in .venv as it is when it exists (no set-up, no fetch, no apt).
QUICK=(tests/test_core_*.py tests/test_package_layout.py)
if [ "${1:-}" = "--quick" ]; then
    shift
    [ -x .venv/bin/python ] || { source tools/env.sh; venv_setup .venv requirements-test.txt; }
    exec .venv/bin/python -m pytest -q -m "not slow" "${QUICK[@]}" "$@"
fi
if [ $# -gt 0 ] && [ -x .venv/bin/python ]; then
    exec .venv/bin/python -m pytest -q "$@"
fi

source tools/env.sh

stage() { echo "== $*" >&2; }

# The bench's real meshes (Debian's libcgal-demo, a 24 MB package, bench/real_meshes.py) for the tests that
# rig one (tests/conftest.py, fixture real_mesh): fetched once into bench/data, before the stages.
REAL_MESHES=bench/data/cgal/data/meshes
fetch_real_meshes() {
    if [ -f "$REAL_MESHES/hand.off" ] && [ -f "$REAL_MESHES/elephant.off" ] && [ -f "$REAL_MESHES/man.off" ]; then
        return
    fi
    stage "the bench's real meshes: apt-get download libcgal-demo"
    rm -rf bench/data/cgal bench/data/pkg bench/data/libcgal-demo_*.deb    # what a fetch cut short leaves
    if ! apt-cache show libcgal-demo >/dev/null 2>&1; then   # a fresh machine may have no package lists yet
        if [ "$(id -u)" = 0 ]; then
            apt-get update -qq || true
        elif sudo -n true 2>/dev/null; then
            sudo apt-get update -qq || true
        fi
    fi
    if ! .venv/bin/python -c 'import sys; sys.path.insert(0, "bench"); import real_meshes; real_meshes.load(())' \
            || [ ! -f "$REAL_MESHES/hand.off" ] || [ ! -f "$REAL_MESHES/elephant.off" ] || [ ! -f "$REAL_MESHES/man.off" ]; then
        echo "could not fetch the bench's real meshes into $REAL_MESHES (apt-get download libcgal-demo, from" \
             "Debian's archive: needs its package lists, apt-get update, and the network); the rig's tests need them" >&2
        exit 2
    fi
}

stage "bpy 5.0.1"
venv_setup .venv requirements-test.txt
fetch_real_meshes
.venv/bin/python -m pytest -q "$@"
[ $# -eq 0 ] || exit 0

if [ -z "${SKIP_BL42:-}" ]; then
    stage "bpy 4.2.23 LTS: Blender tests"
    venv_setup .venv-bl42 requirements-bl42.txt
    .venv-bl42/bin/python -m pytest -q -m blender
fi

if [ -z "${SKIP_BL45:-}" ]; then
    stage "bpy 4.5.17 LTS: Blender tests"
    venv_setup .venv-bl45 requirements-bl45.txt
    .venv-bl45/bin/python -m pytest -q -m blender
fi

if [ -z "${SKIP_BL52:-}" ]; then
    stage "bpy 5.2.3 LTS (Python 3.13): every test"
    PY313=$(find_python 3.13)
    if [ -z "$PY313" ]; then
        echo "Python 3.13 is needed for bpy 5.2 (Blender 5.1 and later)" >&2
        exit 2
    fi
    venv_setup .venv-bl52 requirements-bl52.txt "$PY313"
    .venv-bl52/bin/python -m pytest -q
fi

if [ -z "${SKIP_NP2:-}" ]; then
    stage "numpy 2, no bpy: core and command-line tests"
    venv_setup .venv-np2 requirements-core-np2.txt
    .venv-np2/bin/python -m pytest -q -m "not blender" --ignore-glob="tests/test_blender_*"
fi
