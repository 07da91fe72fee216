#!/usr/bin/env bash
# Every benchmark and picture (each bench/*.py with a command line; the others are modules they share),
# in the bench's own environment (.venv-bench: the add-on's stack plus VTK, skeletor, matplotlib and Dask).
# Tables go to bench/out/*.md, pictures to bench/out/*.png and docs/images/.
#   bash bench/run_all.sh            (about 20 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/env.sh
venv_setup .venv-bench requirements-bench.txt
PY=.venv-bench/bin/python
mkdir -p bench/out docs/images
run() { local name=$1; shift; echo "== $name" >&2; "$PY" "$@" | tee "bench/out/$name.md"; }
run perf_core bench/perf_core.py
run ab_core bench/ab_core.py HEAD --size 50000
run perf_search bench/perf_search.py
run perf_fused bench/perf_fused.py
run perf_blender bench/perf_blender.py
run mesh_read bench/mesh_read.py
run search_steps bench/search_steps.py --files 300
run perf_index bench/perf_index.py
run perf_mesh_read bench/perf_mesh_read.py
run peers bench/peers.py
run retrieval bench/retrieval.py
run fusion_weights bench/fusion_weights.py
run fusion_rules bench/fusion_rules.py
run rerank_sets bench/rerank_sets.py
run paths_field bench/paths_field.py
run spectrum_proxy bench/spectrum_proxy.py
run index_size bench/index_size.py
run robustness bench/robustness.py
run gallery bench/gallery.py
run search_picture bench/search_picture.py
run rig_picture bench/rig_picture.py
"$PY" -m reeb_addon demo --output bench/out/demo
cp bench/out/demo/reeb_demo.png docs/images/demo.png
cp bench/out/precision_recall.png bench/out/gallery.png bench/out/search.png bench/out/scene.png bench/out/rig.png docs/images/
