"""The layering of src/revi, checked on its import graph.

Every import statement counts, function-level ones included (a lazy import is still a
dependency); only `if TYPE_CHECKING:` blocks are exempt. A stage is the first component
after `revi.`; a stage may import only stages of lower or equal rank, the module graph
has no cycles, and the pure core `revi.control` needs nothing beyond the standard library
and numpy. Each failure lists its offenders as `file:line: importer -> imported`.
"""

from __future__ import annotations

import ast
import functools
import sys
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "revi"
ROOT = "<root>"  # the stage of revi/__init__.py
# A stage may import only stages of lower or equal rank. A new stage must be added here.
STAGE_RANKS = {
    ROOT: -1,  # revi/__init__.py imports nothing of revi
    "control": 0,  # the pure core: imports no other stage
    "scene": 1,
    "render": 2,
    "codec": 3,
    "compaction": 4,
    "measure": 5,
    "estimate": 6,
    "stream": 7,
    "exec": 8,
    "profile": 9,
    "experiments": 10,
    "cli": 11,
}
CONTROL_MAY_IMPORT = frozenset(sys.stdlib_module_names) | {"numpy"}


@dataclass(frozen=True)
class Import:
    importer: str  # module name, e.g. revi.render.preview
    imported: str  # resolved module name, e.g. revi.codec.video (or numpy, os.path)
    file: str  # relative to the folder above the package's source root
    line: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.importer} -> {self.imported}"


@dataclass(frozen=True)
class Graph:
    modules: dict[str, str]  # module name -> file
    imports: tuple[Import, ...]  # in file and line order


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement at any depth, except under `if TYPE_CHECKING:`."""
    found, stack = [], [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        stack.extend(ast.iter_child_nodes(node))
    return sorted(found, key=lambda n: (n.lineno, n.col_offset))


def _targets(
    node: ast.Import | ast.ImportFrom, module: str, is_package: bool, known: dict[str, str]
) -> list[str]:
    """The modules one statement imports. `import a.b.c` imports a.b.c (not its parents);
    `from p import x` imports p.x where that is a module of the tree, else p."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    if node.level:
        package = module if is_package else module.rpartition(".")[0]
        parts = package.split(".")
        parts = parts[: len(parts) - (node.level - 1)]
        base = ".".join(parts + ([node.module] if node.module else []))
    out = []
    for alias in node.names:
        sub = f"{base}.{alias.name}"
        target = sub if sub in known else base
        if target not in out:
            out.append(target)
    return out


@functools.cache
def build_graph(src: Path, package: str = PACKAGE) -> Graph:
    """The import graph of the package under `src` (parsed, not imported)."""
    files = sorted((src / package).rglob("*.py"))
    modules = {_module_name(p, src): p.relative_to(src.parent).as_posix() for p in files}
    imports = []
    for path in files:
        module = _module_name(path, src)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in _import_nodes(tree):
            for target in _targets(node, module, path.name == "__init__.py", modules):
                imports.append(Import(module, target, modules[module], node.lineno))
    return Graph(modules, tuple(imports))


def stage(module: str, package: str = PACKAGE) -> str | None:
    """revi.scene.kit.rig -> scene; revi -> ROOT; anything outside the package -> None."""
    parts = module.split(".")
    if parts[0] != package:
        return None
    return parts[1] if len(parts) > 1 else ROOT


def _rank(s: str) -> str:
    return f"{s}, {STAGE_RANKS[s]}" if s in STAGE_RANKS else f"{s}, unknown"


def upward_imports(graph: Graph, package: str = PACKAGE) -> list[str]:
    """Modules of stages missing from STAGE_RANKS, and imports of a higher-ranked stage
    (or of an unknown one)."""
    offenders = [
        f"{file}: {module}: unknown stage {stage(module, package)!r} (not in STAGE_RANKS)"
        for module, file in graph.modules.items()
        if stage(module, package) not in STAGE_RANKS
    ]
    for imp in graph.imports:
        src, dst = stage(imp.importer, package), stage(imp.imported, package)
        if dst is None or src == dst or src not in STAGE_RANKS:
            continue  # outside the package, within a stage, or already reported above
        if dst not in STAGE_RANKS or STAGE_RANKS[dst] > STAGE_RANKS[src]:
            offenders.append(f"{imp} (stage {_rank(src)} -> {_rank(dst)})")
    return offenders


def _strongly_connected(nodes: list[str], edges: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's components, each sorted; recursion is fine at this size."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, []):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            components.append(sorted(component))

    for v in nodes:
        if v not in index:
            visit(v)
    return components


def _shortest_cycle(start: str, members: set[str], edges: dict[str, list[str]]) -> list[str]:
    """The shortest path start -> ... -> start inside one component."""
    before: dict[str, str] = {}
    queue = deque([start])
    while queue:
        v = queue.popleft()
        for w in edges[v]:
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(before[path[-1]])
                return path[::-1]
            if w in members and w not in before:
                before[w] = v
                queue.append(w)
    raise AssertionError(f"{start} is on no cycle")  # cannot happen in a component


def import_cycles(graph: Graph) -> list[str]:
    """One entry per cycle of modules (a strongly connected component): its modules, a
    shortest cycle through the first, and every import inside it (the edges to cut)."""
    first: dict[tuple[str, str], Import] = {}
    for imp in graph.imports:
        if imp.imported in graph.modules and imp.imported != imp.importer:
            first.setdefault((imp.importer, imp.imported), imp)
    edges: dict[str, list[str]] = {m: [] for m in graph.modules}
    for a, b in first:
        edges[a].append(b)
    offenders = []
    for component in _strongly_connected(sorted(graph.modules), edges):
        if len(component) < 2:
            continue
        members = set(component)
        path = _shortest_cycle(component[0], members, edges)
        inside = [imp for imp in graph.imports if {imp.importer, imp.imported} <= members]
        offenders.append(
            "\n    ".join(
                [
                    f"cycle of {len(component)} modules: {', '.join(component)}",
                    "e.g. " + " -> ".join([*path, path[0]]),
                    *(str(imp) for imp in inside if imp.importer != imp.imported),
                ]
            )
        )
    return offenders


def control_outside_imports(graph: Graph, package: str = PACKAGE) -> list[str]:
    """Imports of revi.control that are neither the standard library, numpy nor
    revi.control itself."""
    offenders = []
    for imp in graph.imports:
        if stage(imp.importer, package) != "control":
            continue
        top = imp.imported.split(".")[0]
        allowed = (
            stage(imp.imported, package) == "control"
            if top == package
            else top in CONTROL_MAY_IMPORT
        )
        if not allowed:
            offenders.append(str(imp))
    return offenders


def _fail_on(offenders: list[str], what: str) -> None:
    if offenders:
        pytest.fail(f"{len(offenders)} {what}:\n" + "\n".join(offenders), pytrace=False)


# --- the tree ------------------------------------------------------------------------


def test_no_import_goes_up_the_stages() -> None:
    _fail_on(upward_imports(build_graph(SRC)), "upward imports or unknown stages")


def test_modules_import_no_cycle() -> None:
    _fail_on(import_cycles(build_graph(SRC)), "import cycles")


def test_control_imports_only_the_standard_library_and_numpy() -> None:
    _fail_on(control_outside_imports(build_graph(SRC)), "imports of control beyond stdlib/numpy")


# --- the checker itself, on a fake package -----------------------------------------

FAKE = {
    "revi/__init__.py": "",
    "revi/control/__init__.py": (
        "from __future__ import annotations\n"
        "import os.path\n"
        "from typing import TYPE_CHECKING\n"
        "import numpy as np\n"
        "from . import core\n"
        "if TYPE_CHECKING:\n"
        "    from revi.render import draw\n"  # exempt: type checking only
        "    import requests\n"
        "else:\n"
        "    import json\n"
    ),
    "revi/control/units.py": "",
    "revi/control/core.py": "def f():\n    import scipy\n    from .. import scene\n",
    "revi/scene/__init__.py": "from revi.scene.shape import Shape\n",
    "revi/scene/shape.py": (
        "class Shape:\n"
        "    def draw(self):\n"
        "        from revi import render\n"  # function level: upward and part of a cycle
        "        return render.draw(self)\n"
    ),
    "revi/render/__init__.py": "from revi.render.draw import draw\n",
    "revi/render/draw.py": "from revi.scene import Shape\nfrom revi.codec import video\n",
    "revi/codec/video.py": "import revi.control.units\n",
    "revi/gadgets.py": "import revi\n",
}


@pytest.fixture()
def fake(tmp_path: Path) -> Graph:
    src = tmp_path / "src"
    for name, text in FAKE.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    return build_graph(src)


def test_graph_builder_resolves_every_import(fake: Graph) -> None:
    got = {(i.importer, i.imported, i.line) for i in fake.imports}
    assert got == {
        ("revi.control", "__future__", 1),
        ("revi.control", "os.path", 2),
        ("revi.control", "typing", 3),
        ("revi.control", "numpy", 4),
        ("revi.control", "revi.control.core", 5),  # relative, to a submodule
        ("revi.control", "json", 10),  # the else of TYPE_CHECKING counts
        ("revi.control.core", "scipy", 2),
        ("revi.control.core", "revi.scene", 3),  # relative, upward, to a package
        ("revi.scene", "revi.scene.shape", 1),
        ("revi.scene.shape", "revi.render", 3),  # `from revi import render`: the package
        ("revi.render", "revi.render.draw", 1),
        ("revi.render.draw", "revi.scene", 1),  # a name of the package: its __init__
        ("revi.render.draw", "revi.codec.video", 2),
        ("revi.codec.video", "revi.control.units", 1),  # not its parents
        ("revi.gadgets", "revi", 1),
    }


def test_checks_catch_upward_imports_cycles_and_impure_control(fake: Graph) -> None:
    assert upward_imports(fake) == [
        "src/revi/gadgets.py: revi.gadgets: unknown stage 'gadgets' (not in STAGE_RANKS)",
        "src/revi/control/core.py:3: revi.control.core -> revi.scene "
        "(stage control, 0 -> scene, 1)",
        "src/revi/render/draw.py:2: revi.render.draw -> revi.codec.video "
        "(stage render, 2 -> codec, 3)",
        "src/revi/scene/shape.py:3: revi.scene.shape -> revi.render (stage scene, 1 -> render, 2)",
    ]
    (cycle,) = import_cycles(fake)
    assert cycle.splitlines()[:2] == [
        "cycle of 4 modules: revi.render, revi.render.draw, revi.scene, revi.scene.shape",
        "    e.g. revi.render -> revi.render.draw -> revi.scene -> revi.scene.shape -> revi.render",
    ]
    assert control_outside_imports(fake) == [
        "src/revi/control/core.py:2: revi.control.core -> scipy",
        "src/revi/control/core.py:3: revi.control.core -> revi.scene",
    ]
