#!/usr/bin/env bash
# Validate the extension with Blender's own tool and build one zip per platform into dist/.
#   bash tools/build.sh [PYTHON-WITH-BPY] [OUTPUT-DIR]
# Each zip holds the extension (blender_manifest.toml, __init__.py, reeb_addon/) and the wheels the
# manifest lists for its platform: scipy for Python 3.11 and 3.13, and trimesh.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${1:-.venv/bin/python}
OUT=${2:-dist}

S=$("$PY" -c "import bpy; print(bpy.utils.system_resource('SCRIPTS'))" 2>/dev/null | tail -n 1)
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
mkdir -p "$OUT"
"$PY" "$BLEXT" build --valid-tags="$TAGS" --source-dir . --output-dir "$OUT" --split-platforms >/dev/null
for z in "$OUT"/reeb_addon-*.zip; do
    echo "built $z ($(du -h "$z" | cut -f1))"
done
