"""The package's layer order, as data, and a check that every import runs downward.

Every ``import`` and ``from ... import`` in ``graspkit/`` is parsed with :mod:`ast` (those inside
functions too; relative imports resolved), and so is every lazy target written as a whole string
(``"graspkit.cna:plan_cna"``, ``"graspkit.haf.cli"``).  An import may go to its own room, or to a
room on a lower layer.  It may not go up, and a planner package may not import another planner
package (they sit side by side on one layer).  ``docs/architecture.md`` draws the same order.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "graspkit"

#: Module prefix -> layer (lowest first).  The longest matching prefix decides a module's room.
LAYERS: dict[str, int] = {
    "graspkit.errors": 0,
    "graspkit._validate": 1,
    "graspkit._cli_util": 1,
    "graspkit._threads": 1,  # the command lines' shared helpers: a leaf on errors alone
    "graspkit.transforms": 2,
    "graspkit.grippers": 2,
    "graspkit.metrics": 2,
    "graspkit.grasp": 3,
    "graspkit.cloud": 4,
    "graspkit.data": 5,
    "graspkit.workspace": 5,
    "graspkit.collision": 5,
    "graspkit.visibility": 4,  # the unseen space: below collision, which sweeps the tool against it
    "graspkit.robust": 5,
    "graspkit.cna": 6,
    "graspkit.haf": 6,
    "graspkit.agile": 6,
    "graspkit.baseline": 6,
    "graspkit.planners": 7,
    "graspkit.parallel": 8,
    "graspkit.robot": 8,
    "graspkit.scene": 8,
    "graspkit.viz": 8,
    "graspkit.evaluate": 9,
    "graspkit.strategy": 10,
    "graspkit.training": 11,  # above strategy: the selector learns on strategy's features
    "graspkit.experiments": 12,
    # Command lines: every feature's cli sits on the cli layer, below the root command.
    "graspkit.cna.cli": 13,
    "graspkit.haf.cli": 13,
    "graspkit.agile.cli": 13,
    "graspkit.robot.cli": 13,
    "graspkit.scene.cli": 13,
    "graspkit.viz.cli": 13,
    "graspkit.evaluate.cli": 13,
    "graspkit.strategy.cli": 13,
    "graspkit.training.cli": 13,
    "graspkit.experiments.cli": 13,
    "graspkit.cli": 14,
    # The public face: the package itself re-exports from below and is imported by nothing.
    "graspkit": 15,
}

#: Rooms on one layer that may not import each other.
SIDE_BY_SIDE = ({"graspkit.cna", "graspkit.haf", "graspkit.agile", "graspkit.baseline"},)

_LAZY_TARGET = re.compile(r"graspkit(\.[A-Za-z_]\w*)+(:[A-Za-z_]\w*)?")


def room_of(module: str, layers: dict[str, int] = LAYERS) -> str:
    """The longest prefix in ``layers`` that names ``module`` or one of its parents."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        if prefix in layers:
            return prefix
    raise KeyError(f"module {module!r} is on no layer; add it to LAYERS in tests/test_layers.py")


def module_name(path: Path, root: Path) -> tuple[str, bool]:
    """Dotted name of the source file ``path`` under the package directory ``root``."""
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    is_package = parts[-1] == "__init__"
    if is_package:
        parts = parts[:-1]
    return ".".join(parts), is_package


def _exists(module: str, root: Path) -> bool:
    rel = Path(*module.split(".")[1:]) if "." in module else Path()
    base = root / rel
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports_of(source: str, module: str, is_package: bool, root: Path) -> list[tuple[int, str]]:
    """Every graspkit module that ``source`` imports, as ``(line, module)`` pairs.

    Relative imports are resolved against ``module``; ``from pkg import name`` counts as an
    import of ``pkg.name`` when that is a module, else of ``pkg``.  Whole-string lazy targets
    (``"graspkit.x.y"`` or ``"graspkit.x:func"``) count as imports too.
    """
    tree = ast.parse(source)
    package = module if is_package else module.rpartition(".")[0]
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                if node.level > 1:
                    base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((node.lineno, sub if _exists(sub, root) else base))
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings
              and _LAZY_TARGET.fullmatch(node.value)):
            target = node.value.split(":")[0]
            if _exists(target, root):
                found.append((node.lineno, target))
    found = sorted(set(found))
    return [(line, name) for line, name in found if name == "graspkit" or name.startswith("graspkit.")]


def violation(importer: str, imported: str, layers: dict[str, int] = LAYERS) -> str | None:
    """Why ``importer`` may not import ``imported``, or None when the import runs downward."""
    src, dst = room_of(importer, layers), room_of(imported, layers)
    if src == dst:
        return None
    if layers[dst] > layers[src]:
        return f"upward ({src} on layer {layers[src]} -> {dst} on layer {layers[dst]})"
    for group in SIDE_BY_SIDE:
        if src in group and dst in group:
            return f"sideways between planner packages ({src} -> {dst})"
    return None


def check_tree(root: Path, layers: dict[str, int] = LAYERS) -> list[str]:
    """All layer violations of the package under ``root``, one line each."""
    problems = []
    for path in sorted(root.rglob("*.py")):
        module, is_package = module_name(path, root)
        for line, imported in imports_of(path.read_text(encoding="utf-8"), module, is_package, root):
            why = violation(module, imported, layers)
            if why:
                problems.append(f"{path.relative_to(root.parent)}:{line}: imports {imported}: {why}")
    return problems


def test_every_module_has_a_layer():
    for path in PACKAGE.rglob("*.py"):
        room_of(module_name(path, PACKAGE)[0])


def test_imports_run_downward():
    problems = check_tree(PACKAGE)
    assert not problems, f"{len(problems)} layer violations:\n" + "\n".join(problems)


def _plant(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "graspkit"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


_BASE = {"__init__.py": "", "errors.py": "", "cloud/__init__.py": "", "cloud/sac.py": "",
         "planners.py": "", "cna/__init__.py": "", "haf/__init__.py": "", "haf/grid.py": "",
         "evaluate/__init__.py": "", "evaluate/world.py": ""}


def test_checker_catches_a_planted_upward_import_inside_a_function(tmp_path):
    root = _plant(tmp_path, {**_BASE, "cloud/sac.py": "def f():\n    from ..planners import as_rng\n"})
    problems = check_tree(root)
    assert len(problems) == 1
    assert "graspkit/cloud/sac.py:2" in problems[0] and "upward" in problems[0]


def test_checker_catches_absolute_sideways_and_lazy_string_imports(tmp_path):
    root = _plant(tmp_path, {**_BASE,
                             "cna/__init__.py": "import graspkit.haf.grid\n",
                             "errors.py": "TARGET = 'graspkit.evaluate.world:f'\n"})
    problems = check_tree(root)
    assert any("cna/__init__.py:1" in p and "sideways" in p for p in problems)
    assert any("errors.py:1" in p and "upward" in p for p in problems)
    assert len(problems) == 2


def test_checker_allows_downward_and_same_room_imports(tmp_path):
    root = _plant(tmp_path, {**_BASE,
                             "evaluate/world.py": "from ..cloud import sac\nfrom . import __init__\n",
                             "haf/__init__.py": "from .grid import x\nfrom graspkit.errors import E\n",
                             "cloud/sac.py": '"""graspkit.planners is above this module."""\n'})
    assert check_tree(root) == []


def test_package_face_is_imported_by_nothing(tmp_path):
    root = _plant(tmp_path, {**_BASE, "cna/__init__.py": "from graspkit import plan_grasps\n"})
    problems = check_tree(root)
    assert len(problems) == 1 and "-> graspkit on layer 15" in problems[0]


def test_unknown_module_is_reported():
    with pytest.raises(KeyError, match="no layer"):
        room_of("numpy.linalg")
