"""Shared definitions of the numpy/scipy benchmark peers (bench/w*.py).

The model is the paper's attitude model (spec section 6), in SI units:
state x = (p, q, r, phi, theta, psi), input c = (dPhi, dTheta, barPhi),
dx/dt = A x + B c, control law c = K x, closed loop A + B K.
"""
import os
import sys
import time

import numpy as np

# Eq. 1 inertia [kg m^2] and Tables 3-4 derivatives (the paper's numbers).
IXX, IYY, IZZ, IXZ = 0.3058e-12, 0.5060e-12, 0.3058e-12, 0.1913e-12
LP, MQ, NR = -7.55e-12, -3.77e-12, -26.55e-12
L_DPHI, M_BARPHI, N_DTHETA = 1.22e-8, 1.63e-8, 1.63e-8
DET = IXX * IZZ - IXZ * IXZ
C1, C2, C3, C4 = IXZ / DET, IXX / DET, 1.0 / IYY, IZZ / DET


def attitude_model():
    """A (6x6) and B (6x3) of Eqs. 7-8 (spec section 6)."""
    A = np.zeros((6, 6))
    A[0, 0], A[0, 2] = C4 * LP, C1 * NR
    A[1, 1] = C3 * MQ
    A[2, 0], A[2, 2] = C1 * LP, C2 * NR
    A[3, 0] = A[4, 1] = A[5, 2] = 1.0
    B = np.zeros((6, 3))
    B[0, 0], B[2, 0] = C4 * L_DPHI, C1 * L_DPHI
    B[0, 1], B[2, 1] = C1 * N_DTHETA, C2 * N_DTHETA
    B[1, 2] = C3 * M_BARPHI
    return A, B


def gain_grid(n):
    """The W1 grid: k2, k4, k6 each -10^e, e = linspace(-5, 0, n); k2 slowest."""
    k = -10.0 ** np.linspace(-5.0, 0.0, n)
    k2, k4, k6 = np.meshgrid(k, k, k, indexing="ij")
    return k2.ravel(), k4.ravel(), k6.ravel()


def read_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def result(n, t, checksum, **extra):
    """The one line bench/harness.lua parses."""
    fields = " ".join("%s=%s" % (k, v) for k, v in extra.items())
    print("RESULT n=%d t=%.9g sum=%.17g %s" % (n, t, checksum, fields))
    sys.stdout.flush()


def blas_note():
    """Which BLAS/LAPACK kernel numpy runs (threadpoolctl), for the report."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "threadpoolctl-missing"
    parts = []
    for d in threadpool_info():
        parts.append("%s:%s:%s:threads=%s" % (d.get("internal_api"), d.get("version"),
                                             d.get("architecture"), d.get("num_threads")))
    return ",".join(parts) or "none"


now = time.perf_counter
ncpu = os.cpu_count() or 1
