"""Mechanics: the rigid-body-spring network, its spring laws and the explicit solver.

Threading: numba's OpenMP layer busy-waits, and on a shared 2-core machine another busy
process then slows every parallel step by 10–100× (measured: 0.8 vs 22 M spring
updates/s). Unless the user chose a layer (NUMBA_THREADING_LAYER), the workqueue layer
is used; results do not depend on the layer or the thread count (fixed-order gathers).
"""

import numba

if numba.config.THREADING_LAYER == "default":
    numba.config.THREADING_LAYER = "workqueue"
