"""The README's code blocks run as written, taken from README.md itself.

* The Python block under "Scripts, headless" runs in bpy (marked ``blender``) from the factory startup
  scene, as ``python -c`` started in the checkout's root folder: its ``from reeb_addon import api``
  branch. The ``bl_ext.user_default`` branch, the extension installed from its zip, is the import
  tests/test_blender_package.py checks in the installed copy.
* The bpy-free core block runs in any environment.
* The "Command line" blocks run in the bpy-free environment, with what they cannot reach here
  substituted in this test: ``reeb-addon`` is ``python -m reeb_addon`` (as the README says) with this
  checkout on PYTHONPATH; ``~/assets`` is a temporary library of generated files (HOME is a temporary
  folder), ``/shared/assets`` the same library, ``tcp://scheduler:8786`` a local Dask cluster started
  here, ``chair.obj`` a generated shape; ``[--a | b]`` choices are run one at a time. The ``pip install``
  lines are not run (they would change this environment): tests/test_packaging.py builds the wheel,
  installs it in a fresh venv and runs the installed ``reeb-addon`` command.
* Not run here: Install's and Developing's ``bash tools/...`` lines (tests/test_blender_package.py runs
  tools/build.sh; tools/test.sh is the matrix itself).
"""

import os
import re
import shlex
import subprocess
import sys

import pytest
import trimesh

from file_helpers import write_off
from reeb_addon import shapes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _section(title):
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as fh:
        text = fh.read()
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def _blocks(title, language):
    return re.findall(rf"^```{language}\n(.*?)^```$", _section(title), re.S | re.M)


def test_the_readme_has_the_blocks_this_test_runs():
    assert len(_blocks("Scripts, headless", "python")) == 2
    assert len(_blocks("Command line", "bash")) == 2


@pytest.mark.blender
def test_the_scripts_block_runs_in_bpy_from_the_factory_scene():
    script = _blocks("Scripts, headless", "python")[0]
    run = subprocess.run([sys.executable, "-c", script + "\nimport os; os._exit(0)\n"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600,
                         env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    lines = run.stdout.splitlines()
    (figures,) = [ln for ln in lines if re.fullmatch(r"\d+ \d+ \d+\.\d{3} s", ln)]
    matches = [ln.split() for ln in lines if ln.startswith(("Cube ", "Torus "))]
    assert sorted(m[0] for m in matches) == ["Cube", "Torus"] and all(float(m[1]) >= 0 for m in matches), lines
    assert not [ln for ln in lines if ln.startswith("Suzanne")]          # the query is left out


def test_the_core_block_runs_without_blender(tmp_path):
    script = _blocks("Scripts, headless", "python")[1]
    run = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": ROOT})
    assert run.returncode == 0, run.stderr[-3000:]
    loops, shape = run.stdout.split(maxsplit=1)
    assert loops == "2" and re.fullmatch(r"\(\d+, \d+\)", shape.strip()), run.stdout


def _commands(block, home, scheduler):
    """Each command line of ``block`` as argv, with this test's substitutions; optional ``[...]``
    groups become one command each (a ``a|b|c`` group one per choice)."""
    out = []
    for line in block.splitlines():
        line = line.split("  #")[0].strip()
        if not line or line.startswith("pip install"):
            continue
        line = (line.replace("/shared/assets", "~/assets").replace("tcp://scheduler:8786", scheduler)
                .replace("~", home))
        options = re.findall(r"\[([^\]]+)\]", line)
        base = shlex.split(re.sub(r"\s*\[[^\]]+\]", "", line))
        if base[0] == "reeb-addon":
            base[:1] = ["python", "-m", "reeb_addon"]
        assert base[:3] == ["python", "-m", "reeb_addon"], line
        base[0] = sys.executable
        out.append(base)
        for option in options:
            name, _, choices = option.partition(" ")
            out += [base + [name, c] for c in choices.split("|")] if choices else [base + [name]]
    return out


def test_the_command_line_blocks_run_as_written(tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is installed by tools/test.sh")
    assets = tmp_path / "assets"
    assets.mkdir()
    for i in range(8):                                 # --jobs 8 asks for 8 files at least
        write_off(assets / f"shape{i}.off", *shapes.figure(2 + i % 4, 0.1 * (i % 3), spacing=0.1, seed=i))
    trimesh.Trimesh(*shapes.figure(4, 0.1, spacing=0.1, seed=11), process=False).export(tmp_path / "chair.obj")
    env = {**os.environ, "PYTHONPATH": ROOT, "HOME": str(tmp_path)}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        commands = [c for block in _blocks("Command line", "bash")
                    for c in _commands(block, str(tmp_path), cluster.scheduler_address)]
        assert sum("--dask" in c for c in commands) == 1 and sum("query" in c for c in commands) == 6
        for argv in commands:
            run = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
            assert run.returncode == 0, (argv, run.stderr[-3000:])
            if "query" in argv:
                assert "shape" in run.stdout and "Traceback" not in run.stderr, (argv, run.stdout)
            elif "index" in argv:
                assert "8 shapes" in run.stdout, (argv, run.stdout)
            else:
                assert run.stdout.startswith("reeb-addon "), (argv, run.stdout)
