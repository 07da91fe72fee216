#!/usr/bin/env bash
# Validate the extension with Blender's own tool and build one zip per platform and Python into dist/.
#   bash tools/build.sh [PYTHON-WITH-BPY] [OUTPUT-DIR]
# Blender 4.2-5.0 run Python 3.11, Blender 5.1 and later Python 3.13, so each zip carries the wheels of
# one Python (scipy, fast-simplification; trimesh and threadpoolctl are pure Python: one wheel for all) and
# its manifest names its Blenders:
#   reeb_addon-<version>-blender4.2-5.0-<platform>.zip   cp311 wheels, blender_version_max = "5.1.0"
#   reeb_addon-<version>-blender5.1+-<platform>.zip      cp313 wheels, blender_version_min = "5.1.0"
# The repository keeps one manifest (every wheel); each build rewrites a copy of it in a temporary
# source folder holding only the extension, and Blender's tool validates that copy too.
# With no PYTHON-WITH-BPY on a fresh clone, the test environment .venv is made first (tools/env.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
    PY=$1
else
    source tools/env.sh
    [ -x .venv/bin/python ] || echo "no .venv yet: making it from requirements-test.txt (bpy, about 1 GB)" >&2
    venv_setup .venv requirements-test.txt
    PY=.venv/bin/python
fi
OUT=${2:-dist}

S=$("$PY" -c "import bpy; print(bpy.utils.system_resource('SCRIPTS'))" 2>/dev/null | tail -n 1) || S=
if [ -z "$S" ]; then
    echo "error: $PY cannot import bpy; run 'bash tools/build.sh' without arguments to set up .venv" >&2
    exit 2
fi
BLEXT="$S/addons_core/bl_pkg/cli/blender_ext.py"
TAGS="$S/modules/_bpy_internal/extensions/tags.py"

# Every wheel the manifest names, fetched once into wheels/ (the tags are in the file names).
mkdir -p wheels
"$PY" - <<'PYEOF'
import os, re, subprocess, sys
text = open("blender_manifest.toml", encoding="utf-8").read()
for path in re.findall(r'"\./(wheels/[^"]+\.whl)"', text):
    if os.path.exists(path):
        continue
    name, version, *tags = os.path.basename(path)[:-4].split("-")
    py, _abi, plat = tags[-3:]
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check", "--no-deps",
           "--only-binary=:all:", f"{name}=={version}", "-d", "wheels"]
    if plat != "any":
        cmd += ["--python-version", py[2] + "." + py[3:], "--implementation", "cp", "--abi", _abi,
                "--platform", plat.split(".")[0]]
    subprocess.run(cmd, check=True)
    if not os.path.exists(path):
        sys.exit(f"pip did not fetch {path}")
PYEOF

"$PY" "$BLEXT" validate --valid-tags="$TAGS" .
VERSION=$("$PY" -c "import re; print(re.search(r'^version = \"([^\"]+)\"', open('blender_manifest.toml').read(), re.M)[1])")
STAGE=$(mktemp -d "${TMPDIR:-/tmp}/reeb-build.XXXXXX")
trap 'rm -rf "$STAGE"' EXIT
mkdir -p "$OUT"

# stage_source PYTAG DIR: the extension in DIR, with a manifest listing only that Python's wheels.
stage_source() {
    mkdir -p "$2/wheels"
    cp __init__.py "$2/"
    cp -r reeb_addon "$2/"
    find "$2/reeb_addon" -name __pycache__ -prune -exec rm -rf {} +
    "$PY" - "$1" "$2" <<'PYEOF'
import os, re, shutil, sys
pytag, dest = sys.argv[1:]
lines = open("blender_manifest.toml", encoding="utf-8").read().splitlines(keepends=True)
out = []
for line in lines:
    wheel = re.search(r'"\./(wheels/[^"]+\.whl)"', line)
    if wheel:
        tags = os.path.basename(wheel[1])[:-4].split("-")[-3:]
        if tags[0] not in (pytag, "py3"):
            continue                                  # another Python's wheel
        try:                                          # a hard link where it can, the build reads it
            os.link(wheel[1], os.path.join(dest, wheel[1]))
        except OSError:
            shutil.copy(wheel[1], os.path.join(dest, wheel[1]))
    if line.startswith("blender_version_min") and pytag == "cp313":
        line = 'blender_version_min = "5.1.0"\n'      # Blender 5.1 moved to Python 3.13
    out.append(line)
    if line.startswith("blender_version_min") and pytag == "cp311":
        out.append('blender_version_max = "5.1.0"\n')  # the first version not supported
open(os.path.join(dest, "blender_manifest.toml"), "w", encoding="utf-8").writelines(out)
PYEOF
}

quiet() {  # quiet COMMAND...: its output only when it fails
    local log
    log=$("$@" 2>&1) || { echo "$log" >&2; echo "error: failed: $*" >&2; return 1; }
}

for variant in "cp311 blender4.2-5.0" "cp313 blender5.1+"; do
    read -r pytag blenders <<<"$variant"
    src="$STAGE/$pytag"
    stage_source "$pytag" "$src"
    quiet "$PY" "$BLEXT" validate --valid-tags="$TAGS" "$src"
    quiet "$PY" "$BLEXT" build --valid-tags="$TAGS" --source-dir "$src" --split-platforms \
        --output-filepath "$OUT/reeb_addon-$VERSION-$blenders.zip"
done
for z in "$OUT"/reeb_addon-"$VERSION"-blender*.zip; do
    echo "built $z ($(du -h "$z" | cut -f1))"
done
