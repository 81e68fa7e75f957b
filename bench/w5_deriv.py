"""W5 numpy peer: stroke-averaged (quasi-steady FCT/FCF) derivatives of many
morphologies, spec sections 3-4, vectorised over morphologies.

Per item (CSV columns rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi, n, Psi_a):
  stroke phi_w = (Phi/2) sin 2 pi t^, rotation psi_w = Psi_a cos 2 pi t^,
  alpha = pi/2 - |psi_w|, w^ = 2 pi cos 2 pi t^; DLS99 curves (alpha in deg)
  C_L = 0.225 + 1.58 sin(2.13 alpha - 7.2), C_D = 1.92 - 1.55 cos(2.04 alpha - 9.82),
  |C_L'| = |1.58 * 2.13 cos(2.13 alpha - 7.2)| per rad.
  Stroke factors G_Lp ... G_Zw (spec section 4 table) = 4 x the integral over
  the first quarter stroke t^ in [0, 1/4], by Gauss-Legendre with NG nodes on
  each side of the kink of |C_L'| (2.13 alpha - 7.2 = 90 deg), so the rule
  converges spectrally.  K = rho R^4 cbar r2^2 rcp, K1 = rho R^2 cbar r1, and
  Lp = -K Phi n G_Lp / 2, Mq = -K Phi n G_Mq / 2, Nr = -K Phi n G_Nr,
  L_dPhi = K n^2 Phi G_L / 2, M_barPhi = N_dTheta = K n^2 Phi^2 G_M / 4,
  Xu = -K1 Phi n G_Xu, Yv = -K1 Phi n G_Yv, Zw = -K1 Phi n G_Zw / 2,
  Mu = l1 Xu, Lv = -l1 Yv.
Checksum: sum over items of log|d| for d in (Lp, Mq, Nr, Xu, Yv, Zw, Mu, Lv,
L_dPhi, M_barPhi).  Timed: everything after reading the CSV.

usage: w5_deriv.py MORPH.csv [NG [OUT.csv]]   (NG default 16; OUT: per-item
       derivatives, written after the timing, compared by bench/harness.lua)
       w5_deriv.py --check              (prints the spec's G for the paper)
"""
import sys

import numpy as np

import peers

DEG = np.pi / 180.0
A_KINK = 97.2 / 2.13 * DEG   # 2.13 alpha - 7.2 deg = 90 deg


def stroke_factors(Phi, Psi_a, ng=24):
    """G (8, m) for arrays Phi, Psi_a (m,)."""
    x, w = np.polynomial.legendre.leggauss(ng)
    Phi = np.atleast_1d(Phi)[:, None]
    Psi = np.atleast_1d(Psi_a)[:, None]
    # alpha = pi/2 - Psi cos(2 pi t): kink at t_k with Psi cos 2 pi t_k = pi/2 - A_KINK
    c = (np.pi / 2 - A_KINK) / np.maximum(Psi, 1e-300)
    tk = np.where(c < 1.0, np.arccos(np.minimum(c, 1.0)) / (2 * np.pi), 0.25)
    tk = np.clip(tk, 0.0, 0.25)
    G = 0.0
    for a, b in ((np.zeros_like(tk), tk), (tk, np.full_like(tk, 0.25))):
        h = (b - a) / 2
        t = a + h * (x[None, :] + 1)
        wt = 4 * h * w[None, :]          # 4 x quarter-stroke integral
        cs = np.cos(2 * np.pi * t)
        phw = (Phi / 2) * np.sin(2 * np.pi * t)
        alpha_deg = 90.0 - Psi / DEG * cs
        what = 2 * np.pi * cs            # >= 0 on the first quarter
        arg_l = (2.13 * alpha_deg - 7.2) * DEG
        CL = 0.225 + 1.58 * np.sin(arg_l)
        CD = 1.92 - 1.55 * np.cos((2.04 * alpha_deg - 9.82) * DEG)
        dCL = np.abs(1.58 * 2.13 * np.cos(arg_l))
        c2 = np.cos(phw) ** 2
        s2 = 1.0 - c2
        G = G + np.stack([
            (wt * dCL * c2 * what).sum(1),
            (wt * dCL * s2 * what).sum(1),
            (wt * CD * what).sum(1),
            (wt * CL * what ** 2 * np.cos(phw)).sum(1),
            (wt * CL * what ** 2).sum(1),
            (wt * CD * c2 * what).sum(1),
            (wt * CD * s2 * what).sum(1),
            (wt * dCL * what).sum(1),
        ])
    return G


def derivatives(M, ng=24):
    rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi, n, Psi = M.T
    # stroke factors once per distinct (Phi, Psi_a), as flapdyn does
    kin = np.stack([Phi, Psi], axis=1)
    uk, inv = np.unique(kin, axis=0, return_inverse=True)
    G = stroke_factors(uk[:, 0], uk[:, 1], ng)[:, inv.ravel()]
    GLp, GMq, GNr, GL, GM, GXu, GYv, GZw = G
    K = rho * R ** 4 * cbar * r2 ** 2 * rcp
    K1 = rho * R ** 2 * cbar * r1
    Xu = -K1 * Phi * n * GXu
    Yv = -K1 * Phi * n * GYv
    return np.stack([
        -0.5 * K * Phi * n * GLp, -0.5 * K * Phi * n * GMq, -K * Phi * n * GNr,
        Xu, Yv, -0.5 * K1 * Phi * n * GZw, l1 * Xu, -l1 * Yv,
        0.5 * K * n ** 2 * Phi * GL, 0.25 * K * n ** 2 * Phi ** 2 * GM])


def main():
    if sys.argv[1] == "--check":
        for ng in (8, 16, 24, 32):
            print(ng, " ".join("%.10f" % g for g in stroke_factors(130 * DEG, 60 * DEG, ng)[:, 0]))
        return
    ng = int(sys.argv[2]) if len(sys.argv) > 2 else 16
    M = peers.read_csv(sys.argv[1])
    derivatives(M[:4], ng)
    t0 = peers.now()
    D = derivatives(M, ng)
    s = float(np.log(np.abs(D)).sum())
    t = peers.now() - t0
    if len(sys.argv) > 3:
        np.savetxt(sys.argv[3], D.T, fmt="%.17g", delimiter=",",
                   header="Lp,Mq,Nr,Xu,Yv,Zw,Mu,Lv,L_dPhi,M_barPhi", comments="")
    peers.result(M.shape[0], t, s, nodes=2 * ng)


main()
