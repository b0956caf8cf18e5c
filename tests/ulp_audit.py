"""pytest plugin for ``make test-simd``: numpy's transcendental ufuncs answer one ulp up.

NumPy dispatches ``sin``, ``cos``, ``arctan2``, ``exp``, ``tanh``, ... to its own SIMD code
where the CPU has it (AVX-512 on x86-64 for most of them), and that code may differ from
the C library by an ulp or so (issue 28: ``-0.057347790587497394`` against
``-0.05734779058749695`` on an AMD EPYC with AVX-512).  The compiled numba kernels call the
C library.  With this plugin every float64 array result of those ufuncs is moved one ulp
towards +inf, on any machine, so a test that compares numpy's values with a compiled
kernel's bit for bit fails here as it would on such a CPU.  Tests that compare the same
code twice (determinism, executors) are not affected: both sides move alike.

Only the pytest process is patched: worker processes (campaign pools, the service's pool)
run numpy as it is, so tests that compare a serial run with a pool's are left out of the
set it runs (they compare the same code on one machine and stay exact in ``make test``).
Run over the whole suite on 24 Dec 2026, it found the desired-yaw kernel test (now
bounded) and one count threshold that sat on its measured value (test_flight_stepper).

The kernels must already be compiled and cached (``make test`` first): numba compiling a
kernel while ``np.sin`` is wrapped cannot type the wrapper and says so in an error.

Use: ``PYTHONPATH=tests python -m pytest -p ulp_audit ...`` (the Makefile's ``test-simd``).
"""

from __future__ import annotations

import numpy as np

NAMES = ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh",
         "tanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "cbrt", "power")
"""The ufuncs numpy may dispatch to SIMD code of its own (SVML / Highway) on x86-64."""


class _OneUlpUp:
    """A ufunc whose float64 array results move one ulp towards +inf (attributes such as
    ``.outer`` and ``.reduce`` are the ufunc's own)."""

    def __init__(self, ufunc):
        self._ufunc = ufunc

    def __call__(self, *args, **kwargs):
        out = self._ufunc(*args, **kwargs)
        if isinstance(out, np.ndarray) and out.dtype == np.float64 and out.size > 1:
            return np.nextafter(out, np.inf)
        return out

    def __getattr__(self, name):
        return getattr(self._ufunc, name)


def pytest_configure(config):
    for name in NAMES:
        setattr(np, name, _OneUlpUp(getattr(np, name)))


def pytest_report_header(config):
    return f"ulp_audit: numpy {', '.join(NAMES)} answer one ulp up (float64 arrays)"
