#!/usr/bin/env bash
# Validate the extension with Blender's own tool and build one zip per platform into dist/.
#   bash tools/build.sh [PYTHON-WITH-BPY] [OUTPUT-DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${1:-.venv/bin/python}
OUT=${2:-dist}
SCIPY=1.17.1

S=$("$PY" -c "import bpy; print(bpy.utils.system_resource('SCRIPTS'))" 2>/dev/null | tail -n 1)
BLEXT="$S/addons_core/bl_pkg/cli/blender_ext.py"
TAGS="$S/modules/_bpy_internal/extensions/tags.py"

mkdir -p wheels
for plat in manylinux_2_27_x86_64 win_amd64 macosx_14_0_arm64 macosx_14_0_x86_64; do
    if ! ls wheels/scipy-$SCIPY-cp311-cp311-*${plat}*.whl >/dev/null 2>&1; then
        "$PY" -m pip download --quiet --disable-pip-version-check "scipy==$SCIPY" --no-deps \
            --only-binary=:all: --python-version 3.11 --platform "$plat" -d wheels
    fi
done

"$PY" "$BLEXT" validate --valid-tags="$TAGS" .
mkdir -p "$OUT"
"$PY" "$BLEXT" build --valid-tags="$TAGS" --source-dir . --output-dir "$OUT" --split-platforms
