"""Numerics of atqc: the bundle adjustment, its reliability, simulation and planning.

Threads. CHOLMOD (SuiteSparse 5, Debian 12) runs small OpenMP loops inside every supernode
of a factorization with a fixed team of four threads. On two cores, starting and spinning
that team costs more than the factorization itself: 0.23 s for the reduced camera system
of 3,400 photos, against 0.10 s with one OpenMP thread. OpenMP is therefore limited to one
thread by default. The dense kernels stay parallel through OpenBLAS's own threads, and
numba's parallel loops run on its workqueue layer, which is not OpenMP. The environment
overrides both defaults. They are set here, before anything loads libgomp, because libgomp
reads its environment once, when it is loaded.
"""

import os
import sys

os.environ.setdefault("OMP_THREAD_LIMIT", "1")
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")
if "numba" in sys.modules:  # imported before us: numba reads its environment at import
    sys.modules["numba"].config.THREADING_LAYER = os.environ["NUMBA_THREADING_LAYER"]
