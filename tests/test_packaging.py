"""The Python package: ``pip install .`` gives the importable ``reeb_addon`` and the ``reeb-addon`` command.

No bpy needed (runs in the bpy-free stage too). The wheel is built from this
checkout and installed into a fresh venv (``--without-pip``, no system site
packages) that sees this test environment's site-packages through one ``.pth``
line, so the dependencies are the ones the tests already use and nothing is
fetched; the command then runs from outside the source tree.
"""

import ast
import json
import os
import re
import subprocess
import sys
import sysconfig
import tomllib
import zipfile

import numpy as np
import pytest

from reeb_addon import shapes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLEAN_ENV = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}


def _package_version():
    """``__version__`` from reeb_addon/__init__.py, read as source (the one home of the version)."""
    with open(os.path.join(ROOT, "reeb_addon", "__init__.py"), encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and [t.id for t in node.targets] == ["__version__"]:
            return node.value.value
    raise AssertionError("reeb_addon/__init__.py sets no __version__")


def _toml(name):
    with open(os.path.join(ROOT, name), "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", ROOT, "--no-deps", "--quiet",
                          "--disable-pip-version-check", "-w", str(out)],
                         capture_output=True, text=True, timeout=300, env=CLEAN_ENV)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    (name,) = os.listdir(out)
    return os.path.join(out, name)


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory):
    """A fresh venv with the wheel installed (``--no-deps``); its dependencies are this environment's."""
    root = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True, timeout=120)
    python = str(root / "bin" / "python")
    site = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True, env=CLEAN_ENV).stdout.strip()
    ours = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    with open(os.path.join(site, "test-environment.pth"), "w") as fh:
        fh.write("".join(p + "\n" for p in ours))
    run = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
                          "--quiet", "--disable-pip-version-check", wheel],
                         capture_output=True, text=True, timeout=300, env=CLEAN_ENV)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return root


def test_one_version_in_the_package_the_manifest_and_the_wheel(wheel):
    version = _package_version()
    assert re.fullmatch(r"\d+\.\d+\.\d+", version)
    assert _toml("blender_manifest.toml")["version"] == version
    assert os.path.basename(wheel) == f"reeb_addon-{version}-py3-none-any.whl"
    meta = zipfile.ZipFile(wheel).read(f"reeb_addon-{version}.dist-info/METADATA").decode()
    assert f"\nVersion: {version}\n" in meta


def test_the_wheel_holds_the_package_and_nothing_else(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    version = _package_version()
    dist_info = f"reeb_addon-{version}.dist-info/"
    assert [n for n in names if not n.startswith(("reeb_addon/", dist_info))] == []
    sources = {os.path.relpath(os.path.join(d, f), ROOT) for d, _, fs in os.walk(os.path.join(ROOT, "reeb_addon"))
               for f in fs if f.endswith(".py")}
    assert {n for n in names if n.startswith("reeb_addon/")} == sources     # every module, no cache
    entry_points = zipfile.ZipFile(wheel).read(dist_info + "entry_points.txt").decode()
    assert "reeb-addon = reeb_addon.__main__:run" in entry_points


def test_the_wheel_declares_the_dependencies_extras_and_licence(wheel):
    z = zipfile.ZipFile(wheel)
    dist_info = f"reeb_addon-{_package_version()}.dist-info/"
    meta = z.read(dist_info + "METADATA").decode()
    requires = re.findall(r"^Requires-Dist: ([A-Za-z0-9_.-]+)(.*)$", meta, re.M)
    plain = {name.lower() for name, rest in requires if "extra ==" not in rest}
    assert plain == {"numpy", "scipy", "trimesh", "fast-simplification", "threadpoolctl"}
    extras = {re.search(r"extra == '(\w+)'", rest).group(1): name for name, rest in requires if "extra ==" in rest}
    assert extras == {"dask": "dask", "blender": "bpy"}
    assert "dask[distributed]" in meta
    assert "License-Expression: GPL-3.0-or-later" in meta
    with open(os.path.join(ROOT, "LICENSE"), "rb") as fh:
        licence = fh.read()
    assert z.read(dist_info + "licenses/LICENSE") == licence
    assert licence.split(b"\n")[:2] == [b"                    GNU GENERAL PUBLIC LICENSE",
                                        b"                       Version 3, 29 June 2007"]
    assert _toml("blender_manifest.toml")["license"] == ["SPDX:GPL-3.0-or-later"]      # the same licence
    assert _toml("pyproject.toml")["project"]["license"] == "GPL-3.0-or-later"


def _write_off(path, v, t):
    with open(path, "w") as fh:
        fh.write(f"OFF\n{len(v)} {len(t)} 0\n")
        fh.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in np.asarray(v, float).tolist())
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in np.asarray(t).tolist())


def test_installed_command_indexes_and_queries_from_outside_the_tree(venv, tmp_path):
    library = tmp_path / "library"
    library.mkdir()
    _write_off(library / "torus.off", *shapes.genus_surface(1, spacing=0.1))
    _write_off(library / "double torus.off", *shapes.genus_surface(2, spacing=0.1))
    work = tmp_path / "elsewhere"
    work.mkdir()
    command = str(venv / "bin" / "reeb-addon")

    def run(*args):
        out = subprocess.run([command, *args], capture_output=True, text=True, timeout=300, cwd=work, env=CLEAN_ENV)
        return out.returncode, out.stdout, out.stderr

    code, out, err = run("--version")
    assert (code, out.strip()) == (0, f"reeb-addon {_package_version()}"), err
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import reeb_addon; print(reeb_addon.__file__)"],
                           capture_output=True, text=True, cwd=work, env=CLEAN_ENV, check=True).stdout.strip()
    assert where.startswith(str(venv)) and not where.startswith(ROOT), where
    index = str(tmp_path / "library.reeb_index.sqlite")
    code, out, err = run("index", str(library), "--jobs", "1", "--index", index)
    assert code == 0, err
    assert os.path.isfile(index)
    code, out, err = run("query", str(library / "torus.off"), "--library", str(library), "--jobs", "1",
                         "--index", index, "--top", "2", "--json")
    assert code == 0, err
    matches = json.loads(out)["matches"]
    assert [os.path.basename(m["file"]) for m in matches] == ["torus.off", "double torus.off"], out
    assert matches[0]["dissimilarity"] < 1e-6 < matches[1]["dissimilarity"]
