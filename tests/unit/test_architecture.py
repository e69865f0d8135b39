"""The rules of docs/architecture.md that the import graph shows."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATABASE_SIDE = {"qc", "reports", "sqlalchemy", "geoalchemy2", "psycopg", "alembic"}


def imported_modules(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports."""
    tree = ast.parse(path.read_text(), str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_solver_never_imports_the_database_side() -> None:
    offenders = {str(p.relative_to(ROOT)): sorted(imported_modules(p) & DATABASE_SIDE)
                 for p in sorted((ROOT / "solver").rglob("*.py"))}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_every_room_is_a_package() -> None:
    for top in ("qc", "solver", "reports"):
        for folder in [ROOT / top, *(ROOT / top).rglob("*")]:
            if folder.is_dir() and any(folder.glob("*.py")):
                assert (folder / "__init__.py").exists(), folder


def test_the_makefile_imports_modules_that_exist() -> None:
    """The Makefile's Python one-liners (stopping the test cluster) name real modules."""
    text = (ROOT / "Makefile").read_text()
    modules = re.findall(r"from ((?:qc|solver|reports)[\w.]*) import (\w+)", text)
    assert modules
    for module, name in modules:
        assert hasattr(importlib.import_module(module), name), (module, name)


def test_cholmod_factors_come_only_from_the_solver_s_factor_module() -> None:
    """scikit-sparse's factors are made safe for the cycle collector in one place."""
    allowed = {"solver/normals/factor.py"}
    importers = {str(p.relative_to(ROOT)) for top in ("qc", "solver", "reports", "tests",
                                                      "benchmarks")
                 for p in sorted((ROOT / top).rglob("*.py")) if "sksparse" in imported_modules(p)}
    assert "solver/normals/factor.py" in importers  # the scan sees the one that does
    assert importers - allowed == set()
