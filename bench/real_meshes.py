"""Real meshes that no one here made: the mesh data of Debian's ``libcgal-demo`` package.

``load(names)`` fetches the package with ``apt-get download`` into
``bench/data/`` (never committed), unpacks its ``data.tar.gz`` and reads the
OFF files with the reader below (vertices (m, 3), triangles (F, 3); polygons
are fanned into triangles).
"""

from __future__ import annotations

import glob
import os
import subprocess
import tarfile

import numpy as np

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


def read_off(path: str):
    """(vertices, triangles) of an OFF file; extra per-vertex or per-face values (colours) are ignored."""
    with open(path, "r", errors="replace") as fh:
        lines = [ln.split("#", 1)[0].split() for ln in fh]
    lines = [ln for ln in lines if ln]
    head = lines[0]
    if not head[0].upper().endswith("OFF"):
        raise ValueError(f"{path} is not an OFF file")
    counts = head[1:] if len(head) > 1 else lines[1]
    body = lines[1:] if len(head) > 1 else lines[2:]
    nv, nf = int(counts[0]), int(counts[1])
    v = np.array([ln[:3] for ln in body[:nv]], dtype=np.float64)
    tris = []
    for ln in body[nv:nv + nf]:
        k = int(ln[0])
        idx = [int(x) for x in ln[1:1 + k]]
        tris += [(idx[0], idx[i], idx[i + 1]) for i in range(1, k - 1)]
    return v, np.array(tris, dtype=np.int64)


def load(names=NAMES):
    """{name: (vertices, triangles)} of the real meshes that exist in the package."""
    meshes = _fetch()
    out = {}
    for name in names:
        path = os.path.join(meshes, f"{name}.off")
        if os.path.exists(path):
            out[name] = read_off(path)
    return out
