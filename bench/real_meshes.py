"""Real meshes that no one here made: the mesh data of Debian's ``libcgal-demo`` package.

``load(names)`` fetches the package with ``apt-get download`` into
``bench/data/`` (never committed), unpacks its ``data.tar.gz`` and reads the
OFF files with the add-on's own mesh-file reader (vertices (m, 3), triangles
(F, 3); polygons are fanned into triangles, coincident vertices welded).
"""

from __future__ import annotations

import glob
import os
import subprocess
import sys
import tarfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon.library.mesh_files import read_mesh_file  # noqa: E402

DATA = os.path.join(os.path.dirname(__file__), "data")
NAMES = ("armadillo", "camel", "cow", "elephant", "hand", "man", "bear", "dino", "elk", "pig", "eight",
         "double-torus-example", "3torus", "knot1", "mushroom", "femur")


def _fetch() -> str:
    meshes = os.path.join(DATA, "cgal", "data", "meshes")
    if os.path.isdir(meshes):
        return meshes
    os.makedirs(DATA, exist_ok=True)
    debs = glob.glob(os.path.join(DATA, "libcgal-demo_*.deb"))
    if not debs:
        subprocess.run(["apt-get", "download", "libcgal-demo"], cwd=DATA, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        debs = glob.glob(os.path.join(DATA, "libcgal-demo_*.deb"))
    pkg = os.path.join(DATA, "pkg")
    subprocess.run(["dpkg-deb", "-x", debs[0], pkg], check=True)
    out = os.path.join(DATA, "cgal")
    with tarfile.open(os.path.join(pkg, "usr", "share", "doc", "libcgal-dev", "data.tar.gz")) as tar:
        members = [m for m in tar.getmembers() if m.name.startswith("data/meshes/") and m.isfile()]
        tar.extractall(out, members=members, filter="data")
    return meshes


def load(names=NAMES):
    """{name: (vertices, triangles)} of the real meshes that exist in the package."""
    meshes = _fetch()
    out = {}
    for name in names:
        path = os.path.join(meshes, f"{name}.off")
        if os.path.exists(path):
            try:
                out[name] = read_mesh_file(path)
            except ValueError as exc:
                print(f"left out: {exc}", file=sys.stderr)
    return out
