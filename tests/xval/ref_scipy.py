#!/usr/bin/env python3
"""Cross-validation reference: scipy/numpy over a whole corpus, one process.

    ref_scipy.py CORPUS.json OUT.json [i/k]

For each case and task, what scipy computes independently of flapdyn, plus
the condition numbers the comparer derives its tolerances from.  Failures
of scipy itself are recorded as {"error": ...} (the comparer then skips
that reference).  Conventions converted here: scipy's u = -K x is flapdyn's
c = K x with K -> -K; scipy's Lyapunov solves A X + X A^H = Q.
"""
import json
import math
import sys
import time
import warnings

import numpy as np
import scipy.linalg as sl
import scipy.signal as ss
import scipy.special as sp
from scipy.sparse.linalg import LinearOperator, onenormest

warnings.simplefilter("ignore")
EPS = np.finfo(float).eps
CLOCK = {}


def cl(z):
    return [[float(np.real(x)), float(np.imag(x))] for x in z]


def ml(M):
    return [[float(x) for x in row] for row in np.atleast_2d(M)]


def eig_cond(A):
    """Eigenvalues and their condition numbers 1/|y^H x| (unit y, x)."""
    w, vl, vr = sl.eig(A, left=True, right=True)
    k = []
    for i in range(len(w)):
        x, y = vr[:, i], vl[:, i]
        d = abs(np.vdot(y, x)) / (np.linalg.norm(x) * np.linalg.norm(y))
        k.append(float(1 / d) if d > 0 else 1e300)
    return w, k, vr


def expm_cond(A):
    """1-norm estimate of the relative condition number of expm at A
    (Higham, Functions of Matrices, Alg. 3.20 with onenormest)."""
    n = A.shape[0]
    E = sl.expm(A)
    nE = np.linalg.norm(E, 1)
    if not np.isfinite(nE) or nE == 0:
        return float("inf")

    def mv(x):
        return sl.expm_frechet(A, x.reshape(n, n), compute_expm=False).ravel()

    def rmv(x):
        return sl.expm_frechet(A.T, x.reshape(n, n), compute_expm=False).ravel()
    if n == 1:
        return float(abs(A[0, 0]))
    L = LinearOperator((n * n, n * n), matvec=mv, rmatvec=rmv, dtype=float)
    try:
        est = onenormest(L, t=2)
    except Exception:
        est = float("nan")
    return float(est * np.linalg.norm(A, 1) / nE)


def sep_lyap(Acl):
    """sigma_min of X -> Acl' X + X Acl (Kronecker form, n^2 x n^2)."""
    n = Acl.shape[0]
    K = np.kron(np.eye(n), Acl.T) + np.kron(Acl.T, np.eye(n))
    return float(sl.svdvals(K)[-1])


def ld(M):
    return np.asarray(M, dtype=np.longdouble)


def care_residual(A, B, Q, R, P, N=None):
    """||A'P + PA - (PB + N) R^-1 (B'P + N') + Q||_F in long double (64-bit
    mantissa), and the sum of the norms of the four terms (N = None: 0)."""
    Al, Bl, Ql, Pl = ld(A), ld(B), ld(Q), ld(P)
    Ril = ld(np.diag(1 / np.diag(R))) if np.all(R == np.diag(np.diag(R))) else ld(np.linalg.inv(R))
    T1, T2 = Al.T @ Pl, Pl @ Al
    PBN = Pl @ Bl if N is None else Pl @ Bl + ld(N)
    T3 = PBN @ Ril @ PBN.T
    Rs = T1 + T2 - T3 + Ql
    f = lambda X: float(np.sqrt(np.sum(X * X)))
    return Rs, f(Rs), f(T1) + f(T2) + f(T3) + f(Ql)


# unit roundoff of the long double residual (x87 extended: 64-bit mantissa)
EPS_LD = float(np.finfo(np.longdouble).eps) / 2


def dare_residual(A, B, Q, R, P, _mp=False, N=None):
    """Res = A'PA - P - (A'PB + N) S^-1 (B'PA + N') + Q, S = R + B'PB (N =
    None: 0), evaluated in
    long double (S^-1 by a long double Cholesky factor), or with mpmath at
    40 digits when S is ill-conditioned (cond > 1e6: long double's S^-1
    would err by cond(S) 1e-19 relative) or when the long double value is
    below its own rounding-error level n u (||A'PA|| + ||P|| + ||G|| +
    ||Q||), u = 2^-64 (a residual that small is rounding noise: Newton steps
    on it would wander, case 191).  Returns (Res as double, ||Res||_F,
    ||A'PA|| + ||P|| + ||G|| + ||Q||)."""
    n, m = A.shape[0], B.shape[1]
    S0 = R + B.T @ P @ B
    if _mp or not np.all(np.isfinite(S0)) or np.linalg.cond(S0) > 1e6:
        import mpmath as mp
        mp.mp.dps = 40
        Am, Bm, Qm, Rm, Pm = (mp.matrix(np.asarray(X, float).tolist()) for X in (A, B, Q, R, P))
        PA, PB = Pm * Am, Pm * Bm
        S = Rm + Bm.T * PB
        V = Bm.T * PA
        if N is not None:
            V = V + mp.matrix(np.asarray(N, float).T.tolist())
        try:
            Y = mp.inverse(S) * V
        except ZeroDivisionError:
            return np.full((n, n), np.inf), math.inf, 1.0
        T1, G = Am.T * PA, V.T * Y
        Rs = T1 - Pm - G + Qm
        f = lambda X: float(mp.mnorm(X, "f"))
        out = np.array([[float(Rs[i, j]) for j in range(n)] for i in range(n)])
        return out, f(Rs), f(T1) + f(Pm) + f(G) + f(Qm)
    Al, Bl, Ql, Rl, Pl = ld(A), ld(B), ld(Q), ld(R), ld(P)
    PA = Pl @ Al
    S = Rl + Bl.T @ Pl @ Bl
    V = Bl.T @ PA if N is None else Bl.T @ PA + ld(N).T
    L = np.zeros((m, m), dtype=np.longdouble)
    for j in range(m):
        d = S[j, j] - np.sum(L[j, :j] ** 2)
        if not d > 0:
            return np.full((n, n), np.inf), math.inf, 1.0
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, m):
            L[i, j] = (S[i, j] - np.sum(L[i, :j] * L[j, :j])) / L[j, j]
    Z = np.zeros_like(V)
    for k in range(m):
        Z[k] = (V[k] - L[k, :k] @ Z[:k]) / L[k, k]
    Y = np.zeros_like(V)
    for k in reversed(range(m)):
        Y[k] = (Z[k] - L[k + 1:, k] @ Y[k + 1:]) / L[k, k]
    T1, G = Al.T @ PA, V.T @ Y
    Rs = T1 - Pl - G + Ql
    f = lambda X: float(np.sqrt(np.sum(X * X)))
    r, s = f(Rs), f(T1) + f(Pl) + f(G) + f(Ql)
    if r <= n * EPS_LD * s:
        return dare_residual(A, B, Q, R, P, _mp=True, N=N)
    return np.asarray(Rs, float), r, s


def sep_stein(Acl):
    """sigma_min of the Stein operator E -> Acl' E Acl - E (Kronecker form)."""
    n = Acl.shape[0]
    return float(sl.svdvals(np.kron(Acl.T, Acl.T) - np.eye(n * n))[-1])


def dare_ref(A, B, Q, R, P0=None, N=None):
    """scipy's solve_discrete_are (or P0; with the cross weight s = N),
    refined by Newton (Hewer) steps whose residual is evaluated by
    dare_residual; with its backward error, the Stein separation of the
    closed loop and ||S^-1 B'|| (the K bound)."""
    if P0 is None:
        P0 = sl.solve_discrete_are(A, B, Q, R, s=N)
    Nt = 0 if N is None else N.T
    best = (P0 + P0.T) / 2
    Rs, r, s = dare_residual(A, B, Q, R, best, N=N)
    r0 = r / s
    for _ in range(4):
        K = -np.linalg.solve(R + B.T @ best @ B, B.T @ best @ A + Nt)
        Acl = A + B @ K
        try:
            dP = sl.solve_discrete_lyapunov(Acl.T, Rs)
        except Exception:
            break
        Pn = best + (dP + dP.T) / 2
        Rn, rn, sn = dare_residual(A, B, Q, R, Pn, N=N)
        if not rn < r:
            break
        best, Rs, r, s = Pn, Rn, rn, sn
    S = R + B.T @ best @ B
    K = -np.linalg.solve(S, B.T @ best @ A + Nt)
    condS = float(np.linalg.cond(S))
    if not condS <= 1e6:
        # the double solve errs by cond(S) eps relative (seed 3 case 321:
        # cond(S) 5.8e8, K 2.8e-8 off the mpmath Newton solution): K of the
        # refined P at 40 digits, as dare_residual's S^-1
        import mpmath as mp
        mp.mp.dps = 40
        Am, Bm, Rm, Pm = (mp.matrix(np.asarray(X, float).tolist()) for X in (A, B, R, best))
        V = Bm.T * Pm * Am
        if N is not None:
            V = V + mp.matrix(np.asarray(N, float).T.tolist())
        try:
            Km = -(mp.inverse(Rm + Bm.T * Pm * Bm) * V)
            K = np.array([[float(Km[i, j]) for j in range(A.shape[0])] for i in range(B.shape[1])])
        except ZeroDivisionError:
            pass
    Acl = A + B @ K
    return {"P": ml(best), "K": ml(K), "rho": float(np.max(np.abs(np.linalg.eigvals(Acl)))),
            "res": r / s, "resabs": r, "res_raw": r0, "sep": sep_stein(Acl),
            "condS": condS,
            "SiBt": float(np.linalg.norm(np.linalg.solve(S, B.T), 2)),
            "BPA": float(np.linalg.norm(np.linalg.solve(S, B.T @ A), 2))}


def refine_care(A, B, Q, R, P, steps=4, N=None):
    """Newton refinement of a CARE solution (with the cross weight N):
    residual in long double, correction from Acl' dP + dP Acl = -Res (scipy
    Lyapunov), Acl = A - B R^-1 (B'P + N')."""
    Ri = np.linalg.inv(R)
    Nt = 0 if N is None else N.T
    best = P
    Rs, r, s = care_residual(A, B, Q, R, P, N)
    for _ in range(steps):
        Acl = A - B @ Ri @ (B.T @ best + Nt)
        dP = sl.solve_continuous_lyapunov(Acl.T, -np.asarray(Rs, float))
        Pn = best + dP
        Pn = (Pn + Pn.T) / 2
        Rn, rn, sn = care_residual(A, B, Q, R, Pn, N)
        if not (rn < r):
            break
        best, Rs, r, s = Pn, Rn, rn, sn
    return best, r, s


def lqr_ref(A, B, Qd, Rd, N=None):
    """scipy's CARE (with s = N when the task has a cross weight), refined;
    K = -R^-1 (B'P + N')."""
    Q, R = np.diag(Qd), np.diag(Rd)
    Nt = 0 if N is None else N.T
    out = {}
    try:
        P0 = sl.solve_continuous_are(A, B, Q, R, s=N)
    except Exception as e:
        return {"error": "solve_continuous_are: %s" % e}
    _, r0, s0 = care_residual(A, B, Q, R, P0, N)
    P, r, s = refine_care(A, B, Q, R, P0, N=N)
    K = -np.diag(1 / Rd) @ (B.T @ P + Nt)
    Acl = A + B @ K
    ev = np.linalg.eigvals(Acl)
    out.update(P_raw=ml(P0), K_raw=ml(-np.diag(1 / Rd) @ (B.T @ P0 + Nt)), res_raw=r0 / s0,
               P=ml(P), K=ml(K), res=r / s, resabs=r, sep=sep_lyap(Acl),
               stable=bool(np.max(ev.real) < 0), RiBt=float(np.linalg.norm(np.diag(1 / Rd) @ B.T, 2)))
    return out


def blocks(A0, D):
    """Connected components of the pattern of |A0| + |D| (symmetrised)."""
    n = A0.shape[0]
    G = (np.abs(A0) + np.abs(D)) > 0
    G = G | G.T
    seen, comps = [False] * n, []
    for s in range(n):
        if seen[s]:
            continue
        stack, comp = [s], []
        seen[s] = True
        while stack:
            i = stack.pop()
            comp.append(i)
            for j in np.nonzero(G[i])[0]:
                if not seen[j]:
                    seen[j] = True
                    stack.append(int(j))
        comps.append(sorted(comp))
    return comps


def transitions_ref(A, B, t):
    """Independent scan: on flapdyn's grid, per block, the number of
    complex eigenvalues and the sign of the largest real part; each change
    between neighbours is bracketed and bisected (scipy eig) to 1e-14."""
    i, j = [int(x) for x in t["gain"][1:].split("_")]
    D = np.zeros_like(A)
    D[:, j - 1] = B[:, i - 1]
    comps = blocks(A, D)
    vals = np.linspace(t["from"], t["to"], int(t["n"]))
    zt = 1e-12
    events = []
    for comp in comps:
        ix = np.ix_(comp, comp)
        A0b, Db = A[ix], D[ix]
        if not np.any(Db):
            continue

        def ind(g):
            M = A0b + g * Db
            w = np.linalg.eigvals(M)
            nrm = max(1.0, np.linalg.norm(M))
            ncx = int(np.sum(np.abs(w.imag) > 0))
            a = np.max(w.real)
            sg = 1 if a > zt * nrm else (-1 if a < -zt * nrm else 0)
            return ncx, sg, w

        prev = ind(vals[0])
        for k in range(1, len(vals)):
            cur = ind(vals[k])
            for kind, which in (("osc", 0), ("sgn", 1)):
                if prev[which] == cur[which]:
                    continue
                if kind == "sgn" and 0 in (prev[1], cur[1]):
                    continue
                lo, hi, ilo = vals[k - 1], vals[k], prev[which]
                for _ in range(200):
                    mid = 0.5 * (lo + hi)
                    if hi - lo <= 1e-14 * max(abs(lo), abs(hi)) or mid in (lo, hi):
                        break
                    if ind(mid)[which] == ilo:
                        lo = mid
                    else:
                        hi = mid
                g = 0.5 * (lo + hi)
                M = A0b + g * Db
                if kind == "osc":
                    name = "oscillatory" if cur[0] > prev[0] else "real"
                    # sensitivity of the squared gap (discriminant) to g, from
                    # the neighbouring grid point farther from g
                    gg = vals[k] if abs(vals[k] - g) > abs(vals[k - 1] - g) else vals[k - 1]
                    w0 = np.linalg.eigvals(M)
                    # the merging pair: the two closest eigenvalues at g
                    best = (float("inf"), 0, 0)
                    for p1 in range(len(w0)):
                        for p2 in range(p1 + 1, len(w0)):
                            if abs(w0[p1] - w0[p2]) < best[0]:
                                best = (abs(w0[p1] - w0[p2]), p1, p2)
                    lam = 0.5 * (w0[best[1]] + w0[best[2]]) if len(w0) > 1 else w0[0]
                    wg = np.linalg.eigvals(A0b + gg * Db)
                    d2 = np.sort(np.abs(wg - lam))[:2]
                    slope = (d2[0] + d2[1]) ** 2 / max(abs(gg - g), 1e-300)
                    tol = 1e3 * EPS * np.linalg.norm(M) ** 2 / max(slope, 1e-300) + 1e-10 * abs(g)
                else:
                    name = "unstable" if cur[1] > prev[1] else "stable"
                    _, kap, _ = eig_cond(M)
                    # d lambda / dg = y^H D x / y^H x
                    wl, VL, VR = sl.eig(M, left=True, right=True)
                    q = int(np.argmax(wl.real))
                    dl = np.vdot(VL[:, q], Db @ VR[:, q]) / np.vdot(VL[:, q], VR[:, q])
                    slope = abs(dl.real)
                    nrm = max(1.0, np.linalg.norm(M))
                    tol = (1e2 * len(comp) * EPS * np.linalg.norm(M) * kap[q] + 2 * zt * nrm) / max(slope, 1e-300) \
                        + 1e-10 * abs(g)
                    lam = wl[q]
                events.append({"kind": name, "value": float(g), "tol": float(tol),
                               "lo": float(vals[k - 1]), "hi": float(vals[k]),
                               "lambda": [float(np.real(lam)), float(np.imag(lam))],
                               "edge": bool(k == 1 or k == len(vals) - 1)})
            prev = cur
    return {"events": events, "h": float(vals[1] - vals[0])}


def delay_ref(t, n):
    """Closed form for commuting A0 = V diag(a) V^-1, A1 = V diag(b) V^-1:
    the roots are a_i + W_k(b_i tau e^{-a_i tau}) / tau (Lambert W, all
    branches |k| <= 8), the margin the smallest tau with a root i w:
    w = sqrt(b^2 - a^2), cos(w tau) = -a/b, sin(w tau) = -w/b."""
    a, b, tau = np.array(t["a"]), np.array(t["b"]), t["tau"]
    roots = []
    for ai, bi in zip(a, b):
        if tau == 0:
            roots.append(complex(ai + bi))
            continue
        for k in range(-8, 9):
            roots.append(complex(ai + sp.lambertw(bi * tau * np.exp(-ai * tau), k) / tau))
    roots.sort(key=lambda z: -z.real)
    out = {"roots": cl(roots)}
    tm, wm = float("inf"), float("nan")
    for ai, bi in zip(a, b):
        if abs(bi) > abs(ai):
            w = math.sqrt(bi * bi - ai * ai)
            tc = math.atan2(-w / bi, -ai / bi) % (2 * math.pi) / w
            if tc < tm:
                tm, wm = tc, w
    out["margin"], out["omega"] = tm, wm
    out["scale"] = float(max(np.max(np.abs(a)), np.max(np.abs(b))))
    return out


def resp_ref(A, B, t):
    n, m = B.shape
    T = np.linspace(0, t["T"], int(t["nt"]))
    x0 = np.array(t["x0"])
    j = int(t["input"]) - 1
    sysc = ss.StateSpace(A, B, np.eye(n), np.zeros((n, m)))
    out = {}
    out["initial"] = ml([sl.expm(A * tk) @ x0 for tk in T])
    out["impulse"] = ml([sl.expm(A * tk) @ B[:, j] for tk in T])
    Ustep = np.zeros((len(T), m))
    Ustep[:, j] = 1
    shp = lambda x: ml(np.reshape(x, (len(T), n)))      # lsim squeezes n = 1
    out["step"] = shp(ss.lsim(sysc, Ustep, T, np.zeros(n), interp=True)[2])
    U = np.array(t["U"])
    out["lsim"] = shp(ss.lsim(sysc, U, T, x0, interp=True)[2])
    out["lsim_zoh"] = shp(ss.lsim(sysc, U, T, x0, interp=False)[2])
    out["kexp"] = expm_cond(A * t["T"]) if t["T"] > 0 else 1.0
    return out


def pbh_balanced(A, B):
    """flapdyn's PBH pair: Ab = D^-1 A D, Bb = D^-1 B (LAPACK gebal, scaling
    only: scipy matrix_balance(permute=False)), Bb's columns scaled to
    ||Ab||_F; returns Ab, B~, ||[Ab, B~]||_F."""
    Ab, (d, _) = sl.matrix_balance(A, permute=False, separate=True)
    Bb = B / d[:, None]
    nA = np.linalg.norm(Ab)
    for k in range(Bb.shape[1]):
        c = np.linalg.norm(Bb[:, k])
        if c > 0 and nA > 0:
            Bb[:, k] *= nA / c
    nAB = np.linalg.norm(np.hstack([Ab, Bb]))
    return Ab, Bb, float(nAB)


def pbh_ref(A, B):
    """flapdyn's PBH definition, computed independently: on the balanced
    pair, s = sigma_min([Ab - lambda I, B~]) / ||[Ab, B~]||_F per
    eigenvalue of Ab, with the eigenvalue condition numbers of Ab."""
    n = A.shape[0]
    Ab, Bt, nAB = pbh_balanced(A, B)
    w, kap, _ = eig_cond(Ab)
    s = [float(sl.svdvals(np.hstack([Ab - z * np.eye(n), Bt]))[-1] / nAB) if nAB > 0 else 0.0 for z in w]
    return {"eigenvalues": cl(w), "s": s, "kappa": kap, "nAB": float(nAB), "norm_s": float(np.linalg.norm(Ab))}


def place_ref(A, B, poles):
    p = np.array([complex(x, y) for x, y in poles])
    try:
        r = ss.place_poles(A, B, p, method="YT", maxiter=10)
    except Exception as e:
        return {"error": "place_poles: %s" % e}
    K = -r.gain_matrix
    return {"K": ml(K)}


def sweep_ref(A, B, t):
    """Eigenvalues at every point of the grid (names alphabetical, first
    slowest, as flapdyn documents)."""
    names = sorted(t["gains"])
    axes = [np.linspace(*t["gains"][k][:2], int(t["gains"][k][2])) for k in names]
    pts = []
    for idx in np.ndindex(*[len(a) for a in axes]):
        K = np.zeros((B.shape[1], A.shape[0]))
        g = {}
        for k, nm in enumerate(names):
            i, j = [int(x) for x in nm[1:].split("_")]
            K[i - 1, j - 1] += axes[k][idx[k]]
            g[nm] = float(axes[k][idx[k]])
        M = A + B @ K
        w, kap, _ = eig_cond(M)
        pts.append({"gains": g, "eig": cl(w), "kappa": kap, "norm": float(np.linalg.norm(M))})
    return {"points": pts}


def freq_ref(A, B, t):
    """G(jw) = C (jw I - A)^-1 B + D by a dense complex solve (numpy), the
    condition of jw I - A and the scale ||C|| ||X|| + ||D|| of the error
    bound; DC gain D - C A^-1 B likewise (None if A is singular)."""
    n = A.shape[0]
    C, D = np.array(t["C"], float), np.array(t["D"], float)
    G, cond, scale = [], [], []
    for w in t["w"]:
        M = 1j * w * np.eye(n) - A
        X = np.linalg.solve(M, B)
        Gk = C @ X + D
        G.append([[[float(g.real), float(g.imag)] for g in row] for row in Gk])
        cond.append(float(np.linalg.cond(M)))
        scale.append(float(np.linalg.norm(C, 2) * np.linalg.norm(X, 2) + np.linalg.norm(D, 2)))
    r = {"G": G, "cond": cond, "scale": scale, "dc": None}
    kA = float(np.linalg.cond(A))
    if np.isfinite(kA) and kA * EPS < 1e-3:
        X = np.linalg.solve(A, B)
        r["dc"] = ml(D - C @ X)
        r["dc_cond"] = kA
        r["dc_scale"] = float(np.linalg.norm(C, 2) * np.linalg.norm(X, 2) + np.linalg.norm(D, 2))
    return r


# ------------------------------------------------ issue 14: zeros, zpk/tf, minreal, margin, stepinfo
def chordal(a, b):
    """chordal distance on the Riemann sphere (b may be inf)"""
    if not np.isfinite(b):
        return 1 / math.sqrt(1 + abs(a) ** 2) if np.isfinite(a) else 0.0
    if not np.isfinite(a):
        return 1 / math.sqrt(1 + abs(b) ** 2)
    return abs(a - b) / (math.sqrt(1 + abs(a) ** 2) * math.sqrt(1 + abs(b) ** 2))


def pencil_zeros(A, B, C, D):
    """Eigenvalues of the Rosenbrock pencil [A B; C D] - s [I 0; 0 0]
    (square systems: its finite ones are the transmission zeros) by QZ with
    left and right eigenvectors, each with the first-order chordal error
    bound of a backward stable QZ, 1e2 N eps ||(M, N)||_F kappa, kappa =
    ||x|| ||y|| / |(y'Mx, y'Nx)| (Stewart & Sun VI.2).  Infinite ones as inf."""
    n, m = B.shape
    M = np.block([[A, B], [C, D]])
    Nn = np.zeros_like(M)
    Nn[:n, :n] = np.eye(n)
    N = M.shape[0]
    w, vl, vr = sl.eig(M, Nn, left=True, right=True, homogeneous_eigvals=True)
    nrm = math.sqrt(np.linalg.norm(M) ** 2 + n)
    out = []
    for i in range(N):
        x, y = vr[:, i], vl[:, i]
        a, b = np.vdot(y, M @ x), np.vdot(y, Nn @ x)
        den = math.hypot(abs(a), abs(b))
        kap = np.linalg.norm(x) * np.linalg.norm(y) / den if den > 0 else 1e300
        al, be = w[0][i], w[1][i]
        z = al / be if abs(be) > 0 else complex("inf")
        out.append([[float(np.real(z)), float(np.imag(z))] if np.isfinite(z) else None,
                    float(1e2 * N * EPS * nrm * kap)])
    return out


def zeros_ref(A, B, t, task):
    C, D = np.array(t["C"], float), np.array(t["D"], float)
    r = {"siso": pencil_zeros(A, B[:, :1], C[:1], D[:1, :1])}
    if C.shape[0] == B.shape[1]:
        r["mimo"] = pencil_zeros(A, B, C, D)
    if "ns" in task:
        # the non-square system's zeros are those of its square factor (gen.py zeros_task)
        ns = task["ns"]
        r["ns"] = pencil_zeros(A, B, np.array(ns["C1"], float), np.array(ns["D1"], float))
    return r


def poly_tol(roots, tols):
    """First-order bound on the coefficients (descending) of prod (s - r_i)
    when each root errs by tols[i]: |dc_k| <= sum_i tols_i e_(k-1)(|r_j|, j != i),
    plus the rounding of the expansion, 1e2 n eps e_k(|r|)."""
    a = np.abs(np.asarray(roots, complex))
    n = len(a)

    def esym(v):
        e = np.zeros(len(v) + 1)
        e[0] = 1
        for x in v:
            e[1:] = e[1:] + x * e[:-1]
        return e
    tol = 1e2 * max(n, 1) * EPS * esym(a)
    for i in range(n):
        e = esym(np.delete(a, i))
        tol[1:] += tols[i] * e
    return tol


def tfzpk_ref(A, B, t, eigref):
    """scipy ss2zpk and ss2tf of the pair (1, 1) (polynomial methods:
    num = poly(A - b c) + (d - 1) poly(A)), with first-order coefficient
    bounds: den from the eigenvalue bounds of A (eigref), num from those of
    A - b c (their condition numbers here)."""
    C, D = np.array(t["C"], float)[:1], np.array(t["D"], float)[:1, :1]
    b = B[:, :1]
    num, den = ss.ss2tf(A, b, C, D)
    z, p, k = ss.ss2zpk(A, b, C, D)
    n = A.shape[0]
    lam, kap, _ = eig_cond(A)
    tl = np.array(kap) * 1e2 * n * EPS * np.linalg.norm(A)
    M = A - b @ C
    mu, kapm, _ = eig_cond(M)
    tm = np.array(kapm) * 1e2 * n * EPS * np.linalg.norm(M)
    dtol = poly_tol(lam, tl)
    ntol = poly_tol(mu, tm) + abs(D[0, 0] - 1) * dtol
    # flapdyn's gain k = G(s0) prod(s0 - p) / prod(s0 - z), s0 = 2.5j max(1,
    # |p|, |z|) (exact d when d != 0 with n zeros): its relative error bound
    zr = pencil_zeros(A, b, C, D)
    zf = [complex(*e[0]) for e in zr if e[0] is not None]
    zt = [e[1] * (1 + abs(complex(*e[0])) ** 2) for e in zr if e[0] is not None]
    s0 = 2.5j * max([1.0] + [abs(x) for x in lam] + [abs(x) for x in zf])
    Ms = s0 * np.eye(n) - A
    Xs = np.linalg.solve(Ms, b)
    Gs = (C @ Xs + D)[0, 0]
    krel = (1e2 * n * EPS * np.linalg.cond(Ms) * (np.linalg.norm(C) * np.linalg.norm(Xs) + abs(D[0, 0]))
            / max(abs(Gs), 1e-300) + sum(t / abs(s0 - x) for t, x in zip(tl, lam))
            + sum(t / abs(s0 - x) for t, x in zip(zt, zf)))
    if D[0, 0] != 0 and len(zf) == n:
        krel = 1e2 * EPS
    return {"num": [float(x) for x in np.ravel(num)], "den": [float(x) for x in den], "k_rel": float(krel),
            "num_tol": [float(x) for x in ntol], "den_tol": [float(x) for x in dtol],
            "poles": cl(lam), "pole_tol": [float(x) for x in tl],
            "zeros": cl(z), "k": float(k), "zref": zr}


def freqsig_ref(A, B, t):
    """scipy.signal.freqresp of the pair (1, 1) at freq's frequencies (it
    evaluates ss2tf's polynomials), with a first-order error bound from the
    coefficient bounds of tfzpk_ref plus the rounding of the evaluation:
    (sum (dn_k + g |n_k|) |w|^k + |G| sum (dd_k + g |d_k|) |w|^k) / |den(jw)|,
    g = 1e2 n eps."""
    tz = tfzpk_ref(A, B, t, None)
    C, D = np.array(t["C"], float)[:1], np.array(t["D"], float)[:1, :1]
    ws = np.array(t["w"], float)
    _, H = ss.freqresp((A, B[:, :1], C, D), w=ws)
    num, den = np.array(tz["num"]), np.array(tz["den"])
    dn, dd = np.array(tz["num_tol"]), np.array(tz["den_tol"])
    n = A.shape[0]
    g = 1e2 * max(n, 1) * EPS
    out, tol = [], []
    for w, h in zip(ws, H):
        pw = np.abs(w) ** np.arange(len(den) - 1, -1, -1)
        pn = np.abs(w) ** np.arange(len(num) - 1, -1, -1)
        dv = abs(np.polyval(den, 1j * w))
        e = (np.sum((dn + g * np.abs(num)) * pn) + abs(h) * np.sum((dd + g * np.abs(den)) * pw)) / max(dv, 1e-300)
        out.append([float(h.real), float(h.imag)])
        tol.append(float(e))
    return {"G": out, "tol": tol}


def step_ref(A, B, t, T):
    """stepinfo of the pair (1, 1) from the exact step response y(t) = c
    int_0^t e^{As} ds b + d (expm of [A b; 0 0] t), by the definitions of
    flapdyn's man page on [0, T] (flapdyn's T), on a grid of its own: 4001
    points and, per pole, a step of 0.1 / |lambda| while sigma t < 45
    (propagated by one step's exponential per segment; the grid only
    brackets).  Every sampled local extremum within 10 % of the range of the
    largest is refined by bounded minimisation on the exact y, crossings by
    brentq; r["unresolved"] when the grid would exceed 2e5 points."""
    from scipy.optimize import brentq, minimize_scalar
    C, D = np.array(t["C"], float)[:1], np.array(t["D"], float)[:1, :1]
    b = B[:, :1]
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, b
    c, d0 = C[0], float(D[0, 0])

    def z(tt):
        """y(tt) - d: the change, without d (a figure of the change is not
        lost in the rounding of y when |d| is much larger than it)"""
        if tt <= 0:
            return 0.0
        E = sl.expm(M * tt)
        return float(c @ E[:n, n])

    def y(tt):
        return z(tt) + d0 if tt > 0 else d0
    dz = float(-(C @ np.linalg.solve(A, b))[0, 0])    # yss - y0
    yss = dz + d0
    y0 = d0
    # the grid: breakpoints where a mode dies, step the smallest alive
    ev = np.linalg.eigvals(A)
    life = [(min(T, 45 / -l.real), 0.1 / abs(l)) for l in ev if l.real < 0 and abs(l) > 0]
    life.sort()
    hu = T / 4000
    pieces, prev = [], 0.0
    for k in range(len(life) + 1):
        te = life[k][0] if k < len(life) else T
        h = min([hu] + [q[1] for q in life[k:]])
        if te > prev:
            pieces.append((prev, te, h))
            prev = te
    count = sum(math.ceil((b_ - a_) / h) for a_, b_, h in pieces)
    r = {"steady_state": yss, "T": T, "unresolved": count > 200000, "npts": count}
    if r["unresolved"]:
        return r
    ts, zs = [0.0], [0.0]
    for a_, b_, h in pieces:
        m = max(1, math.ceil((b_ - a_) / h))
        h = (b_ - a_) / m
        E = sl.expm(M * h)
        Ea, Eb = E[:n, :n], E[:n, n]
        E0 = sl.expm(M * a_)
        x = E0[:n, n].copy()
        for q in range(1, m + 1):
            x = Ea @ x + Eb
            ts.append(a_ + q * h)
            zs.append(float(c @ x))
    ts, zs = np.array(ts), np.array(zs)
    ys = zs + d0
    try:
        kx = expm_cond(M * T)
    except Exception:
        kx = 1e300
    # the error level of values from expm at t: extrema within it of each
    # other (or of the band) cannot be told apart
    dy = 1e2 * (n + 1) * EPS * max(1.0, kx) * float(np.max(np.abs(ys)))
    delta = dz
    r["dy"] = float(dy)
    r["flat"] = bool(abs(delta) <= 1e-12 * max(abs(yss), abs(y0)))
    r["scale"] = float(max(np.max(np.abs(ys)), abs(yss)))
    if r["flat"]:
        # no DC change (e.g. b = 0): the comparer expects nan; refining
        # every sample of a constant response (each one a local maximum)
        # would only cost time (and the shoots divide by delta = 0)
        return r
    sg = 1.0 if delta > 0 else -1.0
    e = lambda v: sg * v / abs(delta)     # of the change z
    nt = len(ts)

    def refmax(g, k, k0=0):
        lo, hi = ts[max(k - 1, k0)], ts[min(k + 1, nt - 1)]
        o = minimize_scalar(lambda tt: -g(tt), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-13 * max(hi, 1e-300)})
        cands = [(float(o.x), -float(o.fun)), (lo, g(lo)), (hi, g(hi))]
        return max(cands, key=lambda p: p[1])

    def locmax(gs, k0=0):
        """sampled local maxima of gs from k0 within 10 % of the range"""
        g = gs[k0:]
        if len(g) == 0:
            return []
        top, rng = float(np.max(g)), float(np.max(g) - np.min(g))
        out = []
        for k in range(k0, nt):
            if (k == k0 or gs[k] >= gs[k - 1]) and (k == nt - 1 or gs[k] >= gs[k + 1]) and gs[k] >= top - 0.1 * rng:
                out.append(k)
        return out

    def gmax(g, k0=0, dev=False):
        """the largest of g(y) (of g(z) when dev) from sample k0"""
        vs, yf = (zs, z) if dev else (ys, y)
        gs = np.array([g(v) for v in vs])
        best = (ts[k0], gs[k0])
        allv = []
        for k in locmax(gs, k0):
            p = refmax(lambda tt: g(yf(tt)), k, k0)
            allv.append(p)
            if p[1] > best[1]:
                best = p
        return best, allv
    es = np.array([e(v) for v in zs])

    def reach(lvl):
        if es[0] >= lvl:
            return 0.0
        for k in range(1, nt):
            if es[k] >= lvl:
                return brentq(lambda tt: e(z(tt)) - lvl, ts[k - 1], ts[k], xtol=1e-15 * ts[k])
            if k < nt - 1 and es[k] >= es[k - 1] and es[k] >= es[k + 1] and es[k] >= lvl - 0.1:
                tp, vp = refmax(lambda tt: e(z(tt)), k)
                if vp >= lvl:
                    return brentq(lambda tt: e(z(tt)) - lvl, ts[k - 1], tp, xtol=1e-15 * tp)
        return float("nan")
    tlo, thi = reach(0.1), reach(0.9)
    r["rise_time"] = thi - tlo
    band = 0.02 * abs(delta)
    dd = np.abs(zs - dz) - band
    out = np.nonzero(dd > 0)[0]
    last = int(out[-1]) if len(out) else None
    texit = ts[last] if last is not None else None
    near = []   # refined local maxima of |y - yss| - band after the last sample out
    for k in range(nt - 2, (last if last is not None else 0), -1):
        if dd[k] >= dd[k - 1] and dd[k] >= dd[k + 1] and dd[k] >= -0.1 * band:
            tp, vp = refmax(lambda tt: abs(z(tt) - dz) - band, k)
            near.append(vp)
            if vp > 0:
                last, texit = k, tp
                break
    if last is None:
        r["settling_time"] = 0.0
    elif last == nt - 1:
        r["settling_time"] = float("nan")
    else:
        r["settling_time"] = brentq(lambda tt: band - abs(z(tt) - dz), texit, ts[last + 1],
                                    xtol=1e-15 * ts[last + 1])
    (tpk, pk), pks = gmax(abs)
    r["peak_time"], r["peak"] = tpk, pk
    h = 1e-4 * T
    tp = min(max(r["peak_time"], h), T - h)
    y2 = abs(y(tp + h) - 2 * y(tp) + y(tp - h)) / (h * h)
    r["peak_time_tol"] = float(math.sqrt(2 * EPS * abs(r["peak"]) / y2)) if y2 > 0 else float(T)
    r["overshoot"] = 100 * max(0.0, gmax(lambda v: sg * (v - dz), dev=True)[0][1]) / abs(delta)
    r["undershoot"] = 100 * max(0.0, gmax(lambda v: -sg * v, dev=True)[0][1]) / abs(delta)
    if np.isfinite(thi) and thi <= T:
        khi = int(np.searchsorted(ts, thi))
        yh = y(thi)
        if khi < nt:
            r["settling_max"] = max(gmax(lambda v: v, khi)[0][1], yh)
            r["settling_min"] = min(-gmax(lambda v: -v, khi)[0][1], yh)
        else:
            r["settling_max"] = r["settling_min"] = yh
    else:
        r["settling_min"] = r["settling_max"] = float("nan")
    # ill-posed figures: another refined local maximum of |y| within 2 dy of
    # the largest (the peak time may jump), a refined local extremum of
    # |y - yss| within 2 dy of the band (settling may jump)
    r["peak_ambiguous"] = bool(sum(1 for q in pks if q[1] >= pk - 2 * dy and abs(q[0] - tpk) > 1e-6 * T) > 0)
    r["settle_ambiguous"] = bool(np.any(np.abs(dd) <= 2 * dy) or any(abs(v) <= 2 * dy for v in near))
    return r


def loop_sens(A, b, C, D, tau, w):
    """at frequency w: L, the absolute error bound of L by a backward
    stable solve (1e2 n eps cond(jwI - A) (||c|| ||x|| + |d|)) and the
    derivatives d ln|L|/dw, d arg L/dw, d Im L/dw (central differences)"""
    n = A.shape[0]

    def L(x):
        return ((C @ np.linalg.solve(1j * x * np.eye(n) - A, b) + D)[0, 0]) * np.exp(-1j * x * tau)
    M = 1j * w * np.eye(n) - A
    X = np.linalg.solve(M, b)
    eL = 1e2 * n * EPS * np.linalg.cond(M) * (np.linalg.norm(C) * np.linalg.norm(X) + abs(D[0, 0]))
    h = 1e-6 * w
    l1, l0, l2 = L(w + h), L(w), L(w - h)
    return {"L": l0, "eL": float(eL), "dlog": float((math.log(abs(l1)) - math.log(abs(l2))) / (2 * h)),
            "darg": float(np.angle(l1 / l2) / (2 * h)), "dim": float((l1.imag - l2.imag) / (2 * h))}


def margin_ref(A, B, t, task):
    """Gain and phase crossovers of L(jw) = G_11(jw) e^{-jw tau} on
    [wmin, wmax] (the task's range) by a 5x finer log grid than flapdyn's
    (numpy dense solves) and brentq, then flapdyn's documented choice (gm
    nearest 0 dB, pm of smallest |pm|, dm the min over crossovers of
    pm_k / w_k with pm_k in [0, 2 pi)); with the smallest spacing of
    neighbouring crossovers."""
    from scipy.optimize import brentq
    C, D = np.array(t["C"], float)[:1], np.array(t["D"], float)[:1, :1]
    b = B[:, :1]
    n = A.shape[0]
    tau = task["tau"]
    wmin, wmax = task["w"]
    dec = math.log10(wmax / wmin)
    npts = min(400000, max(int(400 * dec), int(dec * math.log(10) * tau * wmax * 2)))

    def L(w):
        G = (C @ np.linalg.solve(1j * w * np.eye(n) - A, b) + D)[0, 0]
        return G * np.exp(-1j * w * tau)
    ws = np.exp(np.linspace(math.log(wmin), math.log(wmax), 5 * (npts - 1) + 1))
    # near a pole or zero r = -sigma + i w0, L varies on the scale sigma, far
    # below the log step when r is lightly damped (both crossovers of a sharp
    # resonance in one cell: seed 3 case 357): points sigma/40 apart within
    # 6 sigma of w0, then 1.04 apart out to the log step (numpy's poles, the
    # pair's zeros by QZ); flapdyn's documented grid (sigma/8 within 4 sigma,
    # 1.2 apart) for the resolvability test below
    roots = [complex(r) for r in np.linalg.eigvals(A)]
    roots += [complex(z[0][0], z[0][1]) for z in pencil_zeros(A, b, C, D) if z[0] is not None]
    rel_fd = math.expm1(math.log(wmax / wmin) / (npts - 1))

    def local(core, per, q, rel):
        out = []
        for r in roots:
            w0, sg = r.imag, abs(r.real)
            if not (wmin < w0 < wmax and sg > 0 and np.isfinite(sg)):
                continue
            out += [w0 + sg * u / per for u in range(-core * per, core * per + 1)]
            dl = core * sg * q
            while dl * (q - 1) < 2 * rel * w0:
                out += [w0 - dl, w0 + dl]
                dl *= q
        return [x for x in out if wmin < x < wmax]
    ws = np.unique(np.concatenate([ws, local(6, 40, 1.04, rel_fd / 5)]))
    gfd = np.unique(np.concatenate([np.exp(np.linspace(math.log(wmin), math.log(wmax), npts)),
                                    local(4, 8, 1.2, rel_fd)]))
    Ls = np.empty(len(ws), complex)
    I = np.eye(n)
    for a in range(0, len(ws), 2000):       # batched dense solves
        wk = ws[a:a + 2000]
        X = np.linalg.solve(1j * wk[:, None, None] * I[None] - A[None], np.broadcast_to(b, (len(wk), n, 1)))
        Ls[a:a + 2000] = ((C @ X)[:, 0, 0] + D[0, 0]) * np.exp(-1j * wk * tau)
    gain, phase, imz = [], [], []
    fg, fp = np.log(np.abs(Ls)), Ls.imag
    for k in range(1, len(ws)):
        if (fg[k - 1] < 0) != (fg[k] < 0):
            gain.append(brentq(lambda w: math.log(abs(L(w))), ws[k - 1], ws[k], xtol=1e-15 * ws[k], rtol=4 * EPS))
        if (fp[k - 1] < 0) != (fp[k] < 0):
            wc = brentq(lambda w: L(w).imag, ws[k - 1], ws[k], xtol=1e-15 * ws[k], rtol=4 * EPS)
            if L(wc).real < 0:
                phase.append(wc)
            else:
                imz.append(wc)      # Im L = 0 at Re L > 0: not a crossover, but a sign change
    r = {"gm": float("inf"), "wpc": float("nan"), "pm": float("nan"), "wgc": float("nan"),
         "dm": float("inf"), "wdm": float("nan"), "ngain": len(gain), "nphase": len(phase),
         "npts": npts, "gains": gain, "phases": phase}
    bg = float("inf")
    for wc in phase:
        gm = 1 / abs(L(wc))
        if abs(math.log(gm)) < bg:
            bg, r["gm"], r["wpc"] = abs(math.log(gm)), gm, wc
    bp = float("inf")
    for wc in gain:
        pm = math.pi + np.angle(L(wc))
        if pm > math.pi:
            pm -= 2 * math.pi
        if abs(pm) < bp:
            bp, r["pm"], r["wgc"] = abs(pm), pm, wc
        pmp = pm + 2 * math.pi if pm < 0 else pm
        if pmp / wc < r["dm"]:
            r["dm"], r["wdm"] = pmp / wc, wc
    # the smallest ratio of neighbouring crossovers (flapdyn's grid resolves
    # ratios above exp(ln(wmax/wmin)/(npts-1)))
    allc = sorted(gain + phase)
    r["min_ratio"] = min([allc[i + 1] / allc[i] for i in range(len(allc) - 1)], default=float("inf"))
    r["grid_ratio"] = math.exp(math.log(wmax / wmin) / (npts - 1))
    # two sign changes of ln|L| or of Im L (crossovers, and Im L = 0 at
    # Re L > 0) in one cell of flapdyn's documented grid cancel there: not
    # resolvable by its method (was: crossovers closer than the log step)
    cells = np.searchsorted(gfd, sorted(gain + phase + imz))
    r["same_cell"] = bool(np.any(cells[1:] == cells[:-1]))
    # first-order error bounds of the chosen figures from the error of L
    tol = {}
    if np.isfinite(r["wpc"]):
        q = loop_sens(A, b, C, D, tau, r["wpc"])
        tw = q["eL"] / max(abs(q["dim"]), 1e-300)
        tol["wpc"] = tw
        tol["gm"] = r["gm"] * (q["eL"] / abs(q["L"]) + abs(q["dlog"]) * tw)
    if np.isfinite(r["wgc"]):
        q = loop_sens(A, b, C, D, tau, r["wgc"])
        tw = q["eL"] / abs(q["L"]) / max(abs(q["dlog"]), 1e-300)
        tol["wgc"] = tw
        tol["pm"] = q["eL"] / abs(q["L"]) + abs(q["darg"]) * tw
    if np.isfinite(r["wdm"]):
        q = loop_sens(A, b, C, D, tau, r["wdm"])
        tw = q["eL"] / abs(q["L"]) / max(abs(q["dlog"]), 1e-300)
        tp = q["eL"] / abs(q["L"]) + abs(q["darg"]) * tw
        tol["dm"] = tp / r["wdm"] + r["dm"] / r["wdm"] * tw
    r["tol"] = tol
    return r


def lqr_N(t, A, B):
    """the task's cross weight N (n x m), or None"""
    if "N" not in t:
        return None
    return np.array(t["N"], float).reshape(A.shape[0], B.shape[1])


def batch_N(t, k, A, B):
    """item k's cross weight of an lqr_batch task (row k, n x m row by row), or None"""
    if "N" not in t:
        return None
    return np.array(t["N"][k], float).reshape(A.shape[0], B.shape[1])


def one(case):
    A = np.array(case["A"], float)
    n = A.shape[0]
    B = np.array(case["B"], float) if "B" in case else None
    T = case["tasks"]
    r = {}

    def guard(name, fn):
        t0 = time.process_time()
        try:
            r[name] = fn()
        except Exception as e:  # a reference failure: recorded, not fatal
            r[name] = {"error": "%s: %s" % (type(e).__name__, e)}
        CLOCK[name] = CLOCK.get(name, 0.0) + time.process_time() - t0

    def eigf():
        w, kap, vr = eig_cond(A)
        # LAPACK's balancing (dgeev's 'B'): Ab = T^-1 A T; the accuracy of a
        # balanced QR is eps ||Ab|| kappa_b
        Ab, Tb = sl.matrix_balance(A)
        wb, kb, _ = eig_cond(Ab)
        kbm = [kb[int(np.argmin(np.abs(wb - z)))] for z in w]
        return {"vals": cl(w), "kappa": kap, "norm": float(np.linalg.norm(A)),
                "kappa_b": kbm, "norm_b": float(np.linalg.norm(Ab)), "T": ml(Tb),
                "vecs": [cl(vr[:, i]) for i in range(n)]}
    guard("eig", eigf)
    if "expm" in T:
        h = T["expm"]["h"]
        guard("expm", lambda: {"E": ml(sl.expm(A * h)), "cond": expm_cond(A * h)})
    if "lyap" in T:
        def lyf():
            C = np.array(T["lyap"]["C"])
            X = sl.solve_continuous_lyapunov(A.T, -C)
            return {"X": ml(X), "sep": sep_lyap(A), "normA": float(np.linalg.norm(A))}
        guard("lyap", lyf)
    if "c2d" in T and B is not None:
        def c2df():
            dt, m = T["c2d"]["dt"], B.shape[1]
            out = {}
            for meth, sm in (("zoh", "zoh"), ("foh", "foh"), ("tustin", "bilinear")):
                Ad, Bd, _, _, _ = ss.cont2discrete((A, B, np.eye(n), np.zeros((n, m))), dt, method=sm)
                out[meth] = {"A": ml(Ad), "B": ml(Bd)}
            aug = np.zeros((n + 2 * m, n + 2 * m))
            aug[:n, :n], aug[:n, n:n + m], aug[n:n + m, n + m:] = A * dt, B * dt, np.eye(m)
            out["cond"] = expm_cond(aug[:n + m, :n + m])
            out["cond_foh"] = expm_cond(aug)
            out["cond_t"] = float(np.linalg.cond(np.eye(n) - 0.5 * dt * A))
            return out
        guard("c2d", c2df)
    if "dlqr" in T and B is not None:
        def dlqrf():
            m = B.shape[1]
            Ad, Bd, _, _, _ = ss.cont2discrete((A, B, np.eye(n), np.zeros((n, m))), T["dlqr"]["dt"])
            N = np.array(T["dlqr"]["N"], float).reshape(n, m) if "N" in T["dlqr"] else None
            return dare_ref(Ad, Bd, np.eye(n), np.eye(m), N=N)
        guard("dlqr", dlqrf)
    if "gram" in T and B is not None:
        guard("gram", lambda: {"Wc": ml(sl.solve_continuous_lyapunov(A, -B @ B.T)),
                               "Wo": ml(sl.solve_continuous_lyapunov(A.T, -np.eye(n))),
                               "sep": sep_lyap(A), "normA": float(np.linalg.norm(A))})
    if "controllable" in T and B is not None:
        guard("controllable", lambda: pbh_ref(A, B))
    if "lqr" in T:
        guard("lqr", lambda: lqr_ref(A, B, np.array(T["lqr"]["Q"]), np.array(T["lqr"]["R"]),
                                     lqr_N(T["lqr"], A, B)))
    if "lqr_batch" in T:
        guard("lqr_batch", lambda: {"items": [lqr_ref(A, B, np.array(q), np.array(rr), batch_N(T["lqr_batch"], k, A, B))
                                              for k, (q, rr) in enumerate(zip(T["lqr_batch"]["Q"], T["lqr_batch"]["R"]))]})
    if "place" in T:
        guard("place", lambda: place_ref(A, B, T["place"]["poles"]))
    if "resp" in T:
        guard("resp", lambda: resp_ref(A, B, T["resp"]))
    if "transitions" in T:
        guard("transitions", lambda: transitions_ref(A, B, T["transitions"]))
    if "sweep" in T:
        guard("sweep", lambda: sweep_ref(A, B, T["sweep"]))
    if "delay" in T:
        guard("delay", lambda: delay_ref(T["delay"], n))
    if "freq" in T:
        guard("freq", lambda: freq_ref(A, B, T["freq"]))
    if "zeros" in T:
        guard("zeros", lambda: zeros_ref(A, B, T["freq"], T["zeros"]))
    if "tfzpk" in T:
        guard("tfzpk", lambda: tfzpk_ref(A, B, T["freq"], r.get("eig")))
    if "margin" in T:
        guard("margin", lambda: margin_ref(A, B, T["freq"], T["margin"]))
    if "freqsig" in T:
        guard("freqsig", lambda: freqsig_ref(A, B, T["freq"]))
    return r


def main(argv):
    """ref_scipy.py CORPUS OUT [i/k]: with i/k, only the cases whose
    position in the corpus is i mod k (run k processes side by side)."""
    with open(argv[1]) as f:
        corpus = json.load(f)
    part, parts = 0, 1
    if len(argv) > 3:
        part, parts = [int(x) for x in argv[3].split("/")]
    out = {}
    for q, case in enumerate(corpus["cases"]):
        if q % parts == part:
            out[str(case["id"])] = one(case)
    with open(argv[2] + ".tmp", "w") as f:
        json.dump({"results": out, "clock": CLOCK}, f, allow_nan=True)
    import os
    os.replace(argv[2] + ".tmp", argv[2])


if __name__ == "__main__":
    main(sys.argv)
