"""CHOLMOD factors are freed, and the interpreter left intact, when they die in cyclic
garbage: scikit-sparse 0.4's ``Factor`` leaked L and wrote into Python's static data when
the cycle collector cleared it before deallocating it (a worker then crashed at exit)."""

from __future__ import annotations

import gc
import subprocess
import sys
import textwrap
import weakref
from pathlib import Path

import numpy as np

from solver.adjustment.adjust import Readjustment
from solver.config import AdjustmentConfig
from solver.simulation.simulate import design_for_scale, simulate

ROOT = Path(__file__).resolve().parents[2]

FACTORS_IN_CYCLES = textwrap.dedent("""
    import gc
    import numpy as np
    import scipy.sparse as sp
    from solver.normals.factor import cholesky

    def resident_mb():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 2**20

    class Holder:
        pass

    n = 1500  # L of about 9 MB
    a = sp.csc_matrix(np.eye(n) * n + np.ones((n, n)))
    gc.collect()
    before = resident_mb()
    for _ in range(20):
        factor = cholesky(a)  # tracked before its holder: the collector meets it first
        holder = Holder()
        holder.factor, holder.me = factor, holder
        del factor, holder
        gc.collect()
    print(resident_mb() - before)
""")


def test_factors_collected_from_cyclic_garbage_are_freed_and_exit_cleanly() -> None:
    done = subprocess.run([sys.executable, "-c", FACTORS_IN_CYCLES], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr  # -11 (SIGSEGV) at exit before the fix
    grown_mb = float(done.stdout)
    assert grown_mb < 60, grown_mb  # 20 leaked factors: 340 MB


def test_an_adjustment_is_freed_with_its_factor_without_the_cycle_collector() -> None:
    block = simulate(design_for_scale(13000, strips=2, photos_per_strip=5, seed=3)).block
    gc.collect()
    gc.disable()
    try:
        run = Readjustment(block, AdjustmentConfig())
        sigma0 = run.adjust().sigma0
        factor = weakref.ref(run._factor)
        del run
        assert factor() is None  # no reference cycle keeps the factor for the collector
    finally:
        gc.enable()
    assert np.isfinite(sigma0)
