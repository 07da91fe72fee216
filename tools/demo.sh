#!/usr/bin/env bash
# The headless demo on a fresh machine: a scene of generated shapes and Suzanne with
# fields and skeletons, saved as demo_out/reeb_demo.blend and rendered to demo_out/reeb_demo.png.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/env.sh
venv_setup .venv requirements-test.txt
.venv/bin/python -m reeb_addon demo --output "${1:-demo_out}"
