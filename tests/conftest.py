"""Test-session settings.

One BLAS thread: the fits' small SVDs gain nothing from threads, and with LAMMPS children or
other processes on the same two cores a threaded OpenBLAS spins and runs them up to 100x slower
(measured). Set before numpy is first imported (pytest loads this file before the test modules).
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
