"""W2 scipy peer: nonlinear 3-DOF closed-loop attitude runs.

The equations (the same in bench/w2_sim.lua's engine call, bench/w2_sim.m):
  state x = (p, q, r, phi, theta, psi), omega = (p, q, r), ZYX Euler angles;
  I = [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]]            (Eq. 1)
  D = diag(Lp, Mq, Nr)                                          (Table 3)
  control c = K x, (dPhi, dTheta, barPhi) = (k2 phi, k6 psi, k4 theta),
    k2 = k4 = k6 = -1e-4                                        (Eq. 9, spec 6)
  control torque tau_c = (L_dPhi dPhi, M_barPhi barPhi, N_dTheta dTheta)  (Table 4)
  I domega/dt = D omega - omega x (I omega) + tau_c
  phi'   = p + (q sin phi + r cos phi) tan theta
  theta' = q cos phi - r sin phi
  psi'   = (q sin phi + r cos phi) / cos theta
Runs: t in [0, 1] s from the initial states in the CSV (angles 0, rates
drawn by bench/harness.lua: p, r uniform in [-20, 20], q in [-8, 8] rad/s so
that theta stays clear of the ZYX singularity at 90 deg), rtol 1e-9,
atol 1e-12.  Checksum: sum over runs and components of |x(1 s)|.

usage: w2_sim.py X0.csv per-run|stacked S1[,S2...]
  per-run: solve_ivp(DOP853) once per run, on the first S1 runs (timed).
  stacked: one solve_ivp(DOP853) on all runs as one vectorised 6N system.
Prints nfev per run, and (stacked) sub<S> = the checksum of the first S runs.
"""
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp

import peers

K2 = K4 = K6 = -1e-4
IXX, IYY, IZZ, IXZ = peers.IXX, peers.IYY, peers.IZZ, peers.IXZ
C1, C2, C3, C4 = peers.C1, peers.C2, peers.C3, peers.C4
LP, MQ, NR = peers.LP, peers.MQ, peers.NR
GL, GM, GN = peers.L_DPHI * K2, peers.M_BARPHI * K4, peers.N_DTHETA * K6
RTOL, ATOL = 1e-9, 1e-12


def rhs(t, x):
    p, q, r, phi, th, psi = x
    hx = IXX * p - IXZ * r
    hy = IYY * q
    hz = IZZ * r - IXZ * p
    L = LP * p - (q * hz - r * hy) + GL * phi
    M = MQ * q - (r * hx - p * hz) + GM * th
    N = NR * r - (p * hy - q * hx) + GN * psi
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(th)
    u = q * sf + r * cf
    return [C4 * L + C1 * N, C3 * M, C1 * L + C2 * N,
            p + u * math.tan(th), q * cf - r * sf, u / ct]


def rhs_stacked(t, y):
    x = y.reshape(6, -1)
    p, q, r, phi, th, psi = x
    hx = IXX * p - IXZ * r
    hy = IYY * q
    hz = IZZ * r - IXZ * p
    L = LP * p - (q * hz - r * hy) + GL * phi
    M = MQ * q - (r * hx - p * hz) + GM * th
    N = NR * r - (p * hy - q * hx) + GN * psi
    sf, cf = np.sin(phi), np.cos(phi)
    ct = np.cos(th)
    u = q * sf + r * cf
    return np.concatenate([C4 * L + C1 * N, C3 * M, C1 * L + C2 * N,
                           p + u * np.tan(th), q * cf - r * sf, u / ct])


def main():
    X0 = peers.read_csv(sys.argv[1])
    mode = sys.argv[2]
    subs = [int(v) for v in sys.argv[3].split(",")]
    rhs(0.0, X0[0])
    if mode == "per-run":
        n = min(subs[0], X0.shape[0])
        t0 = peers.now()
        total, nfev = 0.0, 0
        for i in range(n):
            sol = solve_ivp(rhs, (0.0, 1.0), X0[i], method="DOP853", rtol=RTOL, atol=ATOL)
            if sol.status != 0:
                raise SystemExit("run %d failed: %s" % (i + 1, sol.message))
            total += float(np.abs(sol.y[:, -1]).sum())
            nfev += sol.nfev
        t = peers.now() - t0
        peers.result(n, t, total, nfev=nfev / n)
    else:
        n = X0.shape[0]
        y0 = X0.T.ravel().copy()
        t0 = peers.now()
        sol = solve_ivp(rhs_stacked, (0.0, 1.0), y0, method="DOP853", rtol=RTOL, atol=ATOL)
        t = peers.now() - t0
        if sol.status != 0:
            raise SystemExit("stacked run failed: %s" % sol.message)
        xf = sol.y[:, -1].reshape(6, n)
        per = np.abs(xf).sum(axis=0)
        extra = {"sub%d" % k: repr(float(per[:k].sum())) for k in subs}
        peers.result(n, t, float(per.sum()), nfev=sol.nfev, **extra)


main()
