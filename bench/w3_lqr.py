"""W3 scipy peer: LQR gains of the attitude model (bench/peers.py) for random
diagonal weights: Q = diag(q1..q6), R = diag(r1..r3) from the CSV (each
10^U(-2, 2), drawn by bench/harness.lua).  P solves
A'P + PA - P B R^-1 B'P + Q = 0 (scipy.linalg.solve_continuous_are, the
Schur method); K = -R^-1 B'P (flapdyn's sign: c = K x, closed loop A + B K).
Checksum: sum over solutions of sum |K_ij|; sub<S> = the same over the first S.

usage: w3_lqr.py WEIGHTS.csv S1[,S2...]
"""
import sys

import numpy as np
from scipy.linalg import solve_continuous_are

import peers


def main():
    W = peers.read_csv(sys.argv[1])
    subs = [int(s) for s in sys.argv[2].split(",")] if len(sys.argv) > 2 else []
    A, B = peers.attitude_model()
    solve_continuous_are(A, B, np.eye(6), np.eye(3))
    n = W.shape[0]
    per = np.empty(n)
    t0 = peers.now()
    for i in range(n):
        R = np.diag(W[i, 6:9])
        P = solve_continuous_are(A, B, np.diag(W[i, :6]), R)
        K = -np.linalg.solve(R, B.T @ P)
        per[i] = np.abs(K).sum()
    t = peers.now() - t0
    extra = {"sub%d" % s: repr(float(per[:s].sum())) for s in subs}
    peers.result(n, t, float(per.sum()), **extra)


main()
