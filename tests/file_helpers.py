"""Writing library files for tests (no bpy)."""

import numpy as np


def write_off(path, v, t):
    """A plain OFF file of (m, 3) vertices and (F, 3) triangles, floats written with repr (exact)."""
    with open(path, "w") as fh:
        fh.write(f"OFF\n{len(v)} {len(t)} 0\n")
        fh.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in np.asarray(v, float).tolist())
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in np.asarray(t).tolist())


def dying_describe(path, parameters):
    """A worker's work that kills the worker on a file named ``die*`` (a crash, an out-of-memory kill)."""
    import os

    from reeb_addon.library.describers import describe_file

    if os.path.basename(path).startswith("die"):
        os._exit(1)
    return describe_file(path, parameters)
