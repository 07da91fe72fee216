"""The package is a straight stack (UI -> api -> library -> Blender data glue -> core), with no
import cycle, small modules and short functions: checked on the source, no bpy needed."""

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "reeb_addon"
# Lower numbers are lower layers; a module may import only from its own layer or below.
LAYERS = {"core": 0, "errors": 0, "shapes": 0, "logs": 0, "blender": 1, "library": 2, "api": 3, "__main__": 4,
          "ui": 4, "demo": 4, "__init__": 5}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        yield ".".join(parts), path


def _imports(name, path):
    """Package-internal modules (dotted, below reeb_addon) imported by module ``name``, at any depth."""
    package = name.split(".")[:-1] if not name.endswith("__init__") else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            target = base + (node.module.split(".") if node.module else [])
            if node.module is None or target[-1] in ("blender", "library", "core", "ui"):
                for alias in node.names:   # "from . import api" names modules
                    out.add(".".join(target + [alias.name]))
            else:
                out.add(".".join(target))
    return {t for t in out if t}


def _layer(module):
    return LAYERS[module.split(".")[0]]


def _resolve(target, known):
    for candidate in (target, target + ".__init__"):
        if candidate in known:
            return candidate
    return None


def test_no_module_imports_from_a_layer_above_it():
    known = dict(_modules())
    bad = []
    for name, path in known.items():
        for target in _imports(name, path):
            resolved = _resolve(target, known)
            if resolved and _layer(resolved) > _layer(name):
                bad.append(f"{name} imports {resolved}")
    assert bad == []


def test_no_import_cycle():
    known = dict(_modules())
    graph = {n: {_resolve(t, known) for t in _imports(n, p)} - {None, n} for n, p in known.items()}
    # __init__ of a package imports its children by design; a cycle through it is not one.
    graph = {n: {t for t in ts if not t.endswith("__init__")} for n, ts in graph.items()}
    state, cycles = {}, []

    def visit(n, stack):
        state[n] = "open"
        for t in graph[n]:
            if state.get(t) == "open":
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack + [t])
        state[n] = "done"

    for n in graph:
        if n not in state:
            visit(n, [n])
    assert cycles == []


def test_modules_and_functions_stay_small():
    long_modules, long_functions = [], []
    for name, path in _modules():
        text = path.read_text()
        if len(text.splitlines()) > 600:
            long_modules.append(name)
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 80:
                long_functions.append(f"{name}.{node.name}")
    assert long_modules == [] and long_functions == []


def test_readme_pictures_exist_and_stay_under_a_megabyte():
    root = PACKAGE.parent
    readme = (root / "README.md").read_text()
    import re

    pictures = re.findall(r"\]\((docs/images/[^)]+\.png)\)", readme)
    assert pictures[:3] == ["docs/images/search.png", "docs/images/demo.png", "docs/images/gallery.png"]
    for rel in pictures:
        size = (root / rel).stat().st_size
        assert 10_000 < size < 1_000_000, (rel, size)


# The core's rooms, each a folder that uses only the ones below it (parameters: all of them); rooms of
# one rank stand beside each other and use neither.
CORE_ROOMS = {"parameters": 0, "mesh": 0, "skeleton": 1, "descriptors": 2, "rig": 2, "search": 3}


def _core_room(module):
    parts = module.split(".")
    if parts[0] != "core" or len(parts) < 2 or parts[1] == "__init__":
        return None
    return parts[1]


def _room_violations(rooms):
    """Imports between core modules that go up the given room order, or across to a room beside."""
    known = dict(_modules())
    bad = []
    for name, path in known.items():
        own = _core_room(name)
        if own is None:
            continue
        for target in _imports(name, path):
            resolved = _resolve(target, known)
            other = _core_room(resolved) if resolved else None
            if other is None or other == own:
                continue
            if rooms[other] >= rooms[own]:
                bad.append(f"{name} imports {resolved}")
    return bad


def test_core_rooms_form_a_stack():
    known = dict(_modules())
    assert {n.split(".")[1] for n in known if n.startswith("core.") and n != "core.__init__"} == set(CORE_ROOMS)
    assert _room_violations(CORE_ROOMS) == []


def test_the_room_check_fails_when_two_rooms_are_swapped():
    """Each room really uses the one below it: swapping any two neighbouring ranks breaks the stack."""
    ranks = sorted(set(CORE_ROOMS.values()))
    for low, high in zip(ranks, ranks[1:]):
        swapped = {r: high if k == low else low if k == high else k for r, k in CORE_ROOMS.items()}
        assert _room_violations(swapped) != [], (low, high)
