"""The real DBAT Strasbourg block in ``../shared`` and its converter (for the tests)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]
SXB = REPO.parent / "shared" / "data" / "dbat-sxb"

needs_sxb = pytest.mark.skipif(not (SXB / "sxb.xml").exists(),
                               reason=f"the DBAT sxb block is not present at {SXB}")


def load_converter() -> ModuleType:
    """``benchmarks/dbat_sxb.py`` as a module."""
    spec = importlib.util.spec_from_file_location("dbat_sxb", REPO / "benchmarks" / "dbat_sxb.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["dbat_sxb"] = module
    spec.loader.exec_module(module)
    return module
