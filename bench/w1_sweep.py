"""W1 numpy peer: spectral abscissa of the closed-loop attitude model over a
(k2, k4, k6) grid, by one batched numpy.linalg.eigvals over an (N, 6, 6) stack.

usage: w1_sweep.py N_PER_GAIN [threads]
  threads = 1: one call on the whole stack (run with OMP/OPENBLAS_NUM_THREADS=1)
  threads > 1: the stack split into that many chunks, eigvals on each in a
               thread pool (numpy's gufunc loops release the GIL), the fastest
               all-core form numpy offers for many small matrices.
Timed: building the stack + eigenvalues + abscissae.  Checksum: sum of the
spectral abscissae (max real part) over the grid.
"""
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import peers


def abscissae(A, B, k2, k4, k6):
    n = k2.size
    S = np.empty((n, 6, 6))
    S[:] = A
    # c = K x with K[dPhi, phi] = k2, K[dTheta, psi] = k6, K[barPhi, theta] = k4 (Eq. 9)
    S[:, :, 3] += B[:, 0][None, :] * k2[:, None]
    S[:, :, 5] += B[:, 1][None, :] * k6[:, None]
    S[:, :, 4] += B[:, 2][None, :] * k4[:, None]
    return np.linalg.eigvals(S).real.max(axis=1)


def main():
    n = int(sys.argv[1])
    threads = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    A, B = peers.attitude_model()
    k2, k4, k6 = peers.gain_grid(n)
    N = k2.size
    abscissae(A, B, k2[:10], k4[:10], k6[:10])  # warm-up (imports, first call)
    t0 = peers.now()
    if threads <= 1:
        a = abscissae(A, B, k2, k4, k6)
    else:
        chunks = np.array_split(np.arange(N), threads)
        with ThreadPoolExecutor(threads) as ex:
            parts = list(ex.map(lambda idx: abscissae(A, B, k2[idx], k4[idx], k6[idx]), chunks))
        a = np.concatenate(parts)
    t = peers.now() - t0
    peers.result(N, t, float(a.sum()), blas=peers.blas_note())


main()
