"""The house's import rules, checked on the source (issue 18): every module of planner/ and
viewer/ (subpackages included) is read with ``ast``, imports inside functions count too (only
those under ``if TYPE_CHECKING:`` may point anywhere), and

(a) no import cycle among the project's modules;
(b) each wing imports only the wings its row of ``ALLOWED`` names (bottom to top: the leaves,
    scene, formats / freespace, search, colony / planners, runs, api, study, cli; the viewer's
    drawing and editing wings on runs and below, its top level on those and planner); planner
    never imports viewer or viser;
(c) no module over ``MAX_LINES`` lines unless ``LONG_MODULES`` gives a reason;
(d) no module imports or reads another module's private (``_name``) names; a private submodule
    (``planner.colony._kernel``) is its own package's.

``KNOWN`` lists violations accepted for a while (empty since issue 18 landed): the test fails on
a violation not in it and on an entry that no longer occurs, so the list only shrinks.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "viewer")
MAX_LINES = 600

LONG_MODULES: dict[str, str] = {}
"""Modules allowed over MAX_LINES, each with the reason."""

LAZY_ENTRIES: dict[tuple[str, str], str] = {
    ("planner.cli.serve", "viewer.app"): "`antlink serve` starts the viewer: the one command "
                                         "that needs it imports it when it runs",
}
"""Imports exempt from the layering, each with the reason (never one the cycles may use)."""

FORBIDDEN_EXTERNAL = {"planner": ("viser",)}
"""Third-party packages a package's modules may not import (the viewer's web framework)."""

ALLOWED: dict[str, frozenset[str]] = {}
"""Wing -> the wings its modules may import (besides its own modules)."""


def _floor(wing: str, *on: str) -> None:
    """``wing`` sits on the wings ``on``: it may import them and whatever they may import."""
    ALLOWED[wing] = frozenset(on).union(*(ALLOWED[w] for w in on))


LEAVES = ("planner._version", "planner.geometry", "planner.jsonfile", "planner.atomic")
for _leaf in LEAVES:
    _floor(_leaf)
_floor("planner.scene", *LEAVES)
_floor("planner.formats", "planner.scene")
_floor("planner.freespace", "planner.scene")
_floor("planner.search", "planner.formats", "planner.freespace")
_floor("planner.colony", "planner.search")
_floor("planner.planners", "planner.search")  # the baseline planners, beside the colony
_floor("planner.runs", "planner.colony", "planner.planners")
_floor("planner.api", "planner.runs")
_floor("planner", "planner.api")  # the package itself: its lazy names come from api and below
_floor("planner.study", "planner.api")
_floor("planner.cli", "planner.study", "planner")
_floor("viewer.draw", "planner.runs")
_floor("viewer.edit", "viewer.draw")
_floor("viewer", "viewer.edit", "viewer.draw", "planner.study", "planner")

KNOWN: frozenset[str] = frozenset()
"""Violations accepted for now, each with the reason (none: a new one is fixed, not listed)."""


# ---------------------------------------------------------------- reading the modules
@dataclass(frozen=True)
class Import:
    """One imported project module (or a name of one), where it is imported."""

    target: str  # the project module the statement loads
    line: int
    type_only: bool  # under ``if TYPE_CHECKING:``
    names: tuple[str, ...] = ()  # names taken from ``target`` (``from target import names``)


@dataclass
class Module:
    """A project module as the checks see it."""

    name: str
    path: Path
    lines: int
    imports: list[Import] = field(default_factory=list)
    external: list[tuple[str, int]] = field(default_factory=list)  # (top-level package, line)
    private: list[tuple[str, int]] = field(default_factory=list)  # ("module.name", line)


def module_names(root: Path, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Every module under the packages: dotted name -> file (``.pyi``: a compiled module)."""
    out: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py*")):
            if path.suffix not in (".py", ".pyi"):
                continue
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            if path.suffix == ".py" or name not in out:
                out[name] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (their ``else`` runs, so it counts)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and (
                (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
                or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")):
            for stmt in node.body:
                out.update(id(n) for n in ast.walk(stmt))
    return out


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def read_module(name: str, path: Path, names: dict[str, Path]) -> Module:
    """The imports, third-party imports and private reach-ins of one module."""
    text = path.read_text(encoding="utf-8")
    mod = Module(name, path, len(text.splitlines()))
    if path.suffix == ".pyi":  # a compiled module's stub: its imports are for type checkers
        return mod
    tree = ast.parse(text, str(path))
    type_only = _type_checking_nodes(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    bound: dict[str, str] = {}  # local name -> the project module it is bound to

    def reach_in(dotted: str, line: int) -> None:
        """Record ``dotted`` (a module, or a name in one) if a part of it is private and this
        module is outside what owns that part: ``planner._version`` is all of planner's,
        ``planner.colony._kernel`` the colony's (compiled: no ``.py`` to find it by),
        ``planner.scene.model._fmt`` the model's alone."""
        parts = dotted.split(".")
        for k in range(1, len(parts)):
            if _is_private(parts[k]):
                package_of = ".".join(parts[:k])
                if not (name == package_of or name.startswith(package_of + ".")):
                    mod.private.append((".".join(parts[:k + 1]), line))
                return

    for node in ast.walk(tree):
        tc = id(node) in type_only
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in names:
                    mod.imports.append(Import(alias.name, node.lineno, tc))
                    bound[alias.asname or alias.name.partition(".")[0]] = (
                        alias.name if alias.asname else alias.name.partition(".")[0])
                    reach_in(alias.name, node.lineno)
                elif alias.name.partition(".")[0] not in PACKAGES:
                    mod.external.append((alias.name.partition(".")[0], node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[:len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base not in names and not any(f"{base}.{a.name}" in names for a in node.names):
                if base.partition(".")[0] not in PACKAGES:
                    mod.external.append((base.partition(".")[0], node.lineno))
                continue
            reach_in(base, node.lineno)
            taken: list[str] = []
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in names:  # a submodule
                    mod.imports.append(Import(sub, node.lineno, tc))
                    bound[alias.asname or alias.name] = sub
                    reach_in(sub, node.lineno)
                else:
                    taken.append(alias.name)
                    reach_in(f"{base}.{alias.name}", node.lineno)
            if taken:
                mod.imports.append(Import(base, node.lineno, tc, tuple(taken)))
    for node in ast.walk(tree):  # module._name, read through a name bound to a project module
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            dotted = _dotted(node.value)
            if dotted is None:
                continue
            head, _, rest = dotted.partition(".")
            if head not in bound:
                continue
            target = bound[head] + ("." + rest if rest else "")
            if target in names and target != name:
                reach_in(f"{target}.{node.attr}", node.lineno)
    return mod


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` of a chain of names, else None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        inner = _dotted(node.value)
        return None if inner is None else f"{inner}.{node.attr}"
    return None


def read_project(root: Path, packages: tuple[str, ...] = PACKAGES) -> dict[str, Module]:
    names = module_names(root, packages)
    return {n: read_module(n, p, names) for n, p in names.items()}


# ---------------------------------------------------------------- the checks
def runtime_edges(mods: dict[str, Module]) -> dict[str, dict[str, int]]:
    """module -> {imported project module: first line}, ``TYPE_CHECKING`` imports left out."""
    edges: dict[str, dict[str, int]] = {m: {} for m in mods}
    for m, mod in mods.items():
        for imp in mod.imports:
            if not imp.type_only and imp.target != m:
                edges[m].setdefault(imp.target, imp.line)
    return edges


def cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, without
    recursion), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return sorted(out)


def wing_of(name: str) -> str | None:
    """The row of ALLOWED a module belongs to: the longest wing it is in (the bare ``planner``
    wing is the package's ``__init__`` only), None for a module no row covers."""
    best = None
    for wing in ALLOWED:
        if name == wing or (wing != "planner" and name.startswith(wing + ".")):
            if best is None or len(wing) > len(best):
                best = wing
    if best is None or name.count(".") - best.count(".") > 1:
        return None  # a module of a subpackage the table does not name
    return best


def violations(mods: dict[str, Module]) -> dict[str, str]:
    """Every violation of (a) - (d): a stable key (what KNOWN lists) -> a message."""
    out: dict[str, str] = {}
    edges = runtime_edges(mods)
    for comp in cycles(edges):
        members = set(comp)
        for src in comp:
            for dst, line in edges[src].items():
                if dst in members:
                    out[f"cycle: {src} -> {dst}"] = (
                        f"{mods[src].path.name}:{line}: {src} imports {dst}, and {dst} leads "
                        f"back to it (cycle {', '.join(comp)})")
    for src, mod in mods.items():
        wing = wing_of(src)
        if wing is None:
            out[f"unmapped: {src}"] = f"{src} is in no wing of ALLOWED: add its row"
            continue
        for dst, line in edges[src].items():
            dwing = wing_of(dst)
            if dwing is None or dwing == wing or (src, dst) in LAZY_ENTRIES:
                continue
            if dwing not in ALLOWED[wing]:
                out[f"layer: {src} -> {dst}"] = (
                    f"{mod.path.name}:{line}: {src} ({wing}) imports {dst} ({dwing}), which "
                    f"{wing} may not import")
        for pkg, line in mod.external:
            if pkg in FORBIDDEN_EXTERNAL.get(src.partition(".")[0], ()):
                out[f"external: {src} -> {pkg}"] = f"{mod.path.name}:{line}: {src} imports {pkg}"
        if mod.lines > MAX_LINES and src not in LONG_MODULES:
            out[f"size: {src}"] = f"{src} has {mod.lines} lines (> {MAX_LINES})"
        for target, line in mod.private:
            out[f"private: {src} -> {target}"] = (
                f"{mod.path.name}:{line}: {src} reaches into {target}")
    return out


# ---------------------------------------------------------------- the tree
@pytest.fixture(scope="module")
def project() -> dict[str, Module]:
    return read_project(ROOT)


def test_the_tree_has_no_violation_beyond_the_known(project):
    found = violations(project)
    new = {k: v for k, v in found.items() if k not in KNOWN}
    gone = sorted(KNOWN - set(found))
    assert not new, "new violations:\n" + "\n".join(sorted(new.values()))
    assert not gone, "fixed (remove them from KNOWN):\n" + "\n".join(gone)


def test_every_module_is_read(project):
    """The walk sees the subpackages and the functions' imports (a guard on the guard)."""
    for wing in ALLOWED:  # every wing's folder or file is found, subpackages included
        path = ROOT / Path(*wing.split("."))
        if path.is_dir() or path.with_suffix(".py").exists():
            assert any(m == wing or m.startswith(wing + ".") for m in project), wing
    assert {"planner.cli.main", "viewer.app", "viewer.draw.drawing"} <= set(project)
    # serve's import of the viewer is inside its function: read
    assert set(LAZY_ENTRIES) <= {(m, imp.target) for m in project for imp in project[m].imports}


# ---------------------------------------------------------------- the checker on planted trees
def _tree(root: Path, files: dict[str, str]) -> dict[str, Module]:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for pkg in PACKAGES:
        (root / pkg).mkdir(exist_ok=True)
        (root / pkg / "__init__.py").touch()
    return read_project(root)


def test_a_planted_cycle_is_found(tmp_path):
    """A cycle through an import inside a function counts; a TYPE_CHECKING one does not."""
    mods = _tree(tmp_path, {
        "planner/scene/__init__.py": "",
        "planner/scene/a.py": "from planner.scene import b\n",
        "planner/scene/b.py": "def f():\n    from planner.scene.c import x\n",
        "planner/scene/c.py": "import planner.scene.a\nx = 1\n",
        "planner/scene/d.py": "from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from planner.scene.e import y\n",
        "planner/scene/e.py": "from planner.scene.d import z\n",
    })
    assert cycles(runtime_edges(mods)) == [["planner.scene.a", "planner.scene.b",
                                            "planner.scene.c"]]
    found = violations(mods)
    assert {k for k in found if k.startswith("cycle")} == {
        "cycle: planner.scene.a -> planner.scene.b", "cycle: planner.scene.b -> planner.scene.c",
        "cycle: planner.scene.c -> planner.scene.a"}


def test_a_planted_upward_import_is_found(tmp_path):
    mods = _tree(tmp_path, {
        "planner/geometry.py": "def f():\n    from planner.runs.run import Run\n",
        "planner/runs/__init__.py": "",
        "planner/runs/run.py": "from planner.geometry import f\nRun = 1\n",
        "planner/search/__init__.py": "",
        "planner/search/route.py": "from ..runs import run\nfrom planner.freespace import g\n",
        "planner/freespace/__init__.py": "from typing import TYPE_CHECKING\n"
                                         "if TYPE_CHECKING:\n    import planner.runs.run\ng = 1\n",
        "planner/formats/__init__.py": "from planner.freespace import g\nimport viewer.app\n",
        "viewer/app.py": "import viser\nfrom planner.runs.run import Run\n",
        "viewer/draw/__init__.py": "",
        "viewer/draw/x.py": "from viewer import app\n",
        "planner/colony/colony.py": "import viser.extras\n",
    })
    found = violations(mods)
    assert {k for k in found if not k.startswith("cycle")} == {
        "layer: planner.geometry -> planner.runs.run",  # in a function
        "layer: planner.search.route -> planner.runs.run",  # relative
        "layer: planner.formats -> planner.freespace",  # a sibling on the same floor
        "layer: planner.formats -> viewer.app",
        "layer: viewer.draw.x -> viewer.app",
        "external: planner.colony.colony -> viser",
    }
    assert "cycle: planner.geometry -> planner.runs.run" in found


def test_planted_long_and_private_modules_are_found(tmp_path):
    mods = _tree(tmp_path, {
        "planner/scene/__init__.py": "",
        "planner/scene/model.py": "def _fmt(): pass\n" + "x = 1\n" * MAX_LINES,
        "planner/scene/cspace.py": "from planner.scene.model import _fmt, x\n",
        "planner/scene/edit.py": "from planner.scene import model as m\nm._fmt()\nm.__name__\n",
        "planner/scene/random.py": "import planner.scene.model\nplanner.scene.model._fmt()\n",
        "planner/colony/__init__.py": "",
        "planner/colony/_kernel.pyi": "def run() -> None: ...\n",
        "planner/colony/colony.py": "from planner.colony import _kernel as k\nk.run()\n",
        "planner/runs/__init__.py": "",
        "planner/runs/run.py": "from planner.colony import _kernel\n",
    })
    found = violations(mods)
    assert set(found) == {
        "size: planner.scene.model",
        "private: planner.scene.cspace -> planner.scene.model._fmt",
        "private: planner.scene.edit -> planner.scene.model._fmt",
        "private: planner.scene.random -> planner.scene.model._fmt",
        "private: planner.runs.run -> planner.colony._kernel",  # its package's own
    }
