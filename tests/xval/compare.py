#!/usr/bin/env python3
"""Cross-validation comparer.

    compare.py CORPUS.json FLAPDYN.json SCIPY.json[,SCIPY2.json...] [OCTAVE.json] [--known known.txt]
               [--replay 'command with {id}']

Judges every (case, routine, reference) check, prints the worst relative
error and the worst error/tolerance ratio per routine and reference, each
failure with its case id and a replay command, and ends with the line
"N passed, N failed".  Exit status 1 on any failure that known.txt does not
list.  The tolerances (formulas in README) come from condition numbers that
ref_scipy.py computes; where a reference is itself inaccurate (CARE) it is
refined (Newton steps with the residual in long double) before comparing.
"""
import json
import math
import sys
from collections import defaultdict

import numpy as np
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, __file__.rsplit("/", 1)[0] if "/" in __file__ else ".")
import ref_scipy as R  # noqa: E402  (long-double residuals, refinement)

EPS = np.finfo(float).eps
# Backward error (relative residual) a CARE solution must reach: the
# residual ||A'P + PA - PGP + Q||_F over the sum of the four terms' norms,
# evaluated in long double.  c n eps with c = 1e3.
CARE_C = 1e3
CARE_FLOOR_C = 2  # P within one rounding of fl(P*): see care_rounding_floor
# place: eigenvector conditioning no worse than scipy's YT by this factor
PLACE_COND_FACTOR = 2.0
# a placement whose best (YT) eigenvector matrix is worse conditioned than
# this is not well posed: flapdyn may refuse it
PLACE_COND_MAX = 1e8


def cplx(v):
    return np.array([complex(a, b) for a, b in v]) if len(v) else np.zeros(0, complex)


def mat(x):
    return np.array(x, float)


def match(a, b):
    """Assignment of a to b minimising the sum of |a_i - b_j|; returns index
    pairs."""
    C = np.abs(a[:, None] - b[None, :])
    C = np.where(np.isfinite(C), C, 1e300)
    r, c = linear_sum_assignment(C)
    return list(zip(r, c))


class Check:
    """Collects the outcome of the checks of one (case, routine, reference)."""

    def __init__(self):
        self.fail = []       # messages
        self.worst_rel = 0.0
        self.worst_ratio = 0.0
        self.illposed = False

    def cmp(self, what, err, tol, scale=1.0):
        err = float(err)
        rel = err / scale if scale > 0 else err
        if not np.isfinite(rel):
            rel = float("inf")
        self.worst_rel = max(self.worst_rel, rel)
        ratio = err / tol if tol > 0 else (0.0 if err == 0 else float("inf"))
        if not np.isfinite(ratio) and err == 0:
            ratio = 0.0
        self.worst_ratio = max(self.worst_ratio, ratio)
        if not (err <= tol):
            self.fail.append("%s: error %.3g > tolerance %.3g" % (what, err, tol))

    def bad(self, msg):
        self.fail.append(msg)
        self.worst_ratio = float("inf")


def fd_error(fd):
    return isinstance(fd, dict) and "error" in fd


# ---------------------------------------------------------------- checkers
def eig_tols(ref, n, balanced=True):
    """First-order eigenvalue error bound of a backward stable QR:
    1e2 n eps ||A||_F kappa_i, on the balanced matrix (LAPACK dgeev) or on A."""
    if balanced and "kappa_b" in ref:
        return np.array(ref["kappa_b"]) * 1e2 * max(n, 1) * EPS * max(ref["norm_b"], 1e-300)
    return np.array(ref["kappa"]) * 1e2 * max(n, 1) * EPS * max(ref["norm"], 1e-300)


def cluster_tols(lr, tol, nrm, n):
    """Where k reference eigenvalues lie within ||M|| (1e2 n eps)^(1/2) of
    each other (a possibly defective cluster), the first-order bound does not
    hold; use the Hoelder bound ||M|| (1e2 n eps)^(1/k) instead."""
    e = 1e2 * max(n, 1) * EPS
    out = np.array(tol, float)
    r = nrm * math.sqrt(e)
    for i, z in enumerate(lr):
        k = int(np.sum(np.abs(lr - z) <= r))
        if k >= 2:
            out[i] = max(out[i], nrm * e ** (1.0 / k))
    return out


def chk_eig(case, fd, ref, c, refname):
    A = mat(case["A"])
    n = case["n"]
    lf, lr = cplx(fd["vals"]), cplx(ref["vals"])
    tol = eig_tols(ref, n) if "kappa" in ref else None
    nA = np.linalg.norm(A)
    if tol is not None:
        tol = cluster_tols(lr, tol, nA, n)
    Tb = mat(ref["T"]) if "T" in ref else np.eye(n)
    Tbi = np.linalg.inv(Tb)
    nAb = ref.get("norm_b", nA)
    for i, j in match(lf, lr):
        t = tol[j] if tol is not None else 1e2 * n * EPS * nA
        c.cmp("eigenvalue %d (%s)" % (i + 1, lf[i]), abs(lf[i] - lr[j]), t, max(nA, 1e-300))
    if refname != "scipy":
        return
    # eigenvectors: backward error (of the balanced matrix T^-1 A T, as
    # dgeev computes them), unit norm, phase convention, conjugates
    V = [cplx(v) for v in fd["vecs"]]
    for k, (lam, v) in enumerate(zip(lf, V)):
        nv = np.linalg.norm(v)
        c.cmp("eigenvector %d norm" % (k + 1), abs(nv - 1), 1e2 * n * EPS)
        vb = Tbi @ v
        nvb = max(np.linalg.norm(vb), 1e-300)
        c.cmp("eigenvector %d backward error (balanced)" % (k + 1),
              np.linalg.norm(Tbi @ (A @ v - lam * v)) / nvb, 1e2 * n * EPS * nAb, max(nAb, 1e-300))
        mx = np.max(np.abs(v))
        cand = [x for x in v if abs(x) >= (1 - 1e-8) * mx]
        if not any(x.real > 0 and abs(x.imag) <= 1e2 * EPS * mx for x in cand):
            c.bad("eigenvector %d: no largest component is real and positive (CONVENTIONS)" % (k + 1))
    # ordering: real part ascending, conjugate pairs adjacent with +i first
    for k in range(len(lf) - 1):
        if lf[k + 1].real < lf[k].real - 1e-12 * max(nA, 1e-300):
            c.bad("eigenvalues %d, %d out of order (real part ascending)" % (k + 1, k + 2))
    k = 0
    while k < len(lf):
        if lf[k].imag != 0:
            if lf[k].imag < 0 or k + 1 >= len(lf) or lf[k + 1] != lf[k].conjugate():
                c.bad("eigenvalue %d %s: its conjugate does not follow it" % (k + 1, lf[k]))
                break
            if np.max(np.abs(V[k + 1] - V[k].conjugate())) > 0:
                c.bad("eigenvector %d is not the conjugate of %d" % (k + 2, k + 1))
            k += 2
        else:
            k += 1


def chk_modes(case, fd, ref, c, refname):
    n = case["n"]
    lr = cplx(ref["vals"])
    tol = eig_tols(ref, n)
    lf = np.array([complex(m["re"], m["im"]) for m in fd])
    for i, j in match(lf, lr):
        m, z, t = fd[i], lr[j], tol[j]
        a = abs(z)
        c.cmp("mode %d wn" % (i + 1), abs(m["wn"] - a), t, max(a, 1e-300))
        if a > 2 * t:
            c.cmp("mode %d zeta" % (i + 1), abs(m["zeta"] - (-z.real / a)), 2 * t / a + 1e2 * EPS)
        if abs(z.imag) > 2 * t:
            if m["kind"] != "oscillatory":
                c.bad("mode %d: kind %s, expected oscillatory (lambda %s)" % (i + 1, m["kind"], z))
            elif m.get("period") is not None:
                p = 2 * math.pi / abs(z.imag)
                c.cmp("mode %d period" % (i + 1), abs(m["period"] - p), p * 2 * t / abs(z.imag) + 1e2 * EPS * p, p)
        elif z.imag == 0 and abs(z.real) > 2 * t and m["kind"] != "real" and t < 1e-8 * max(a, 1e-300):
            c.bad("mode %d: kind %s, expected real (lambda %s)" % (i + 1, m["kind"], z))
        if z.real < -2 * t and m.get("t_half") is not None:
            th = math.log(2) / abs(z.real)
            c.cmp("mode %d t_half" % (i + 1), abs(m["t_half"] - th), th * 2 * t / abs(z.real) + 1e2 * EPS * th, th)


def chk_expm(case, fd, ref, c, refname, cond=None):
    E, Er = mat(fd["E"]), mat(ref["E"])
    n = case["n"]
    k = cond if cond is not None else ref["cond"]
    if not np.isfinite(k):
        c.illposed = True
        return
    ne = np.linalg.norm(Er)
    c.cmp("expm", np.linalg.norm(E - Er), 1e2 * n * EPS * max(1.0, k) * ne, ne)


def chk_lyap(case, fd, ref, c, refname, sep=None, nA=None):
    A = mat(case["A"])
    n = case["n"]
    C = mat(case["tasks"]["lyap"]["C"])
    sep = ref["sep"] if sep is None else sep
    nA = np.linalg.norm(A) if nA is None else nA
    kappa = 2 * nA / sep if sep > 0 else float("inf")
    if fd_error(fd):
        if kappa * EPS < 1e-6:
            c.bad("flapdyn raised (%s), but sep = %.3g, ||A|| = %.3g: well posed" % (fd["error"], sep, nA))
        else:
            c.illposed = True
        return
    X, Xr = mat(fd["X"]), mat(ref["X"])
    nx = np.linalg.norm(Xr)
    c.cmp("X", np.linalg.norm(X - Xr), 1e2 * n * EPS * kappa * nx, nx)
    if refname == "scipy":
        Xl, Al = R.ld(X), R.ld(A)
        res = Al.T @ Xl + Xl @ Al + R.ld(C)
        den = 2 * nA * np.linalg.norm(X) + np.linalg.norm(C)
        c.cmp("Lyapunov residual (long double)", float(np.sqrt(np.sum(res * res))), 1e2 * n * EPS * den, den)


def care_rounding_floor(A, B, Q, Rm, P, N=None):
    """rho_fl: a bound on the relative CARE residual of the exact solution
    P* rounded to double, fl(P*) = P* + E with |E| <= (eps/2) |P*|
    elementwise.  Since Res(P*) = 0 and the Riccati operator is quadratic,
    exactly Res(P* + E) = Acl'E + E Acl - E G E (Acl = A - G P*, G =
    B R^-1 B'), so
      |Res(fl(P*))| <= (eps/2) (|Acl'| |P*| + |P*| |Acl|)
                       + (eps/2)^2 |P*| |G| |P*|     (elementwise),
    returned over s, the sum of the norms of the four terms (the
    denominator of the relative residual).  Evaluated at the refined
    reference's P.  When the terms of Res cancel (graded, mixed-unit
    models) this is far above n eps: there even the correctly rounded
    exact solution cannot reach 1e3 n eps."""
    _, _, s = R.care_residual(A, B, Q, Rm, P, N)
    if not s > 0:
        return 0.0
    G = B @ np.linalg.solve(Rm, B.T)
    # with the cross weight N the same holds with Acl = A - B R^-1 (B'P* + N')
    # (the equation is that of A - B R^-1 N', Q - N R^-1 N' without N)
    Acl = A - G @ P if N is None else A - B @ np.linalg.solve(Rm, B.T @ P + N.T)
    aP, aA = np.abs(P), np.abs(Acl)
    M = 0.5 * EPS * (aA.T @ aP + aP @ aA) + 0.25 * EPS * EPS * (aP @ np.abs(G) @ aP)
    return float(np.linalg.norm(M)) / s


def care_judge(case, A, B, Qd, Rd, fd, ref, c, tag="", N=None):
    """fd: {K, P} from flapdyn or {error}; ref: a refined reference solution;
    N: the task's cross weight (the residual is that of the equation with N)."""
    n = A.shape[0]
    Q, Rm = np.diag(Qd), np.diag(Rd)
    ref_ok = "error" not in ref and ref.get("stable") and ref["res"] <= CARE_C * n * EPS
    if fd_error(fd):
        if ref_ok:
            c.bad("%sflapdyn raised (%s) but the refined reference solves it (residual %.2g, stabilising)"
                  % (tag, fd["error"][:160], ref["res"]))
        else:
            c.illposed = True
        return
    P, K = mat(fd["P"]), mat(fd["K"])
    _, r, s = R.care_residual(A, B, Q, Rm, P, N)
    # c n eps, or 10 times what the refined reference reaches when even it
    # cannot get there (then the problem is ill-conditioned in double)
    tres = CARE_C * n * EPS
    if "error" not in ref and ref.get("stable"):
        tres = max(tres, 10 * ref["res"])
    elif not ref_ok:
        c.illposed = True
    # the correctly rounded exact solution may leave up to rho_fl; a P with
    # |P - P*| <= eps |P*| (one rounding more) up to 2 rho_fl to first
    # order.  rho_fl at the (stabilising) reference's P, else at flapdyn's
    Pb = mat(ref["P"]) if "error" not in ref and ref.get("stable") else P
    tres = max(tres, CARE_FLOOR_C * care_rounding_floor(A, B, Q, Rm, Pb, N))
    c.cmp("%sCARE residual of P (long double, relative)" % tag, r, tres * s, s)
    ev = np.linalg.eigvals(A + B @ K)
    if not np.max(ev.real) < 0:
        c.bad("%sA + B K is not stable (max re %.3g)" % (tag, np.max(ev.real)))
    if not ref_ok:
        return
    Pr, Kr = mat(ref["P"]), mat(ref["K"])
    npr = np.linalg.norm(Pr)
    # a posteriori first-order bound: ||P - P*|| <= ||Res(P)|| / sep(Acl)
    tolP = 4 * (r + ref["resabs"]) / ref["sep"] + 1e2 * n * EPS * npr
    c.cmp("%sP vs refined reference" % tag, np.linalg.norm(P - Pr), tolP, max(npr, 1e-300))
    nk = np.linalg.norm(Kr)
    c.cmp("%sK vs refined reference" % tag, np.linalg.norm(K - Kr), ref["RiBt"] * tolP + 1e2 * n * EPS * nk,
          max(nk, 1e-300))


def chk_lqr(case, fd, ref, c, refname):
    A, B = mat(case["A"]), mat(case["B"])
    t = case["tasks"]["lqr"]
    care_judge(case, A, B, np.array(t["Q"]), np.array(t["R"]), fd, ref, c, N=R.lqr_N(t, A, B))


def chk_lqr_batch(case, fd, ref, c, refname):
    A, B = mat(case["A"]), mat(case["B"])
    t = case["tasks"]["lqr_batch"]
    if fd_error(fd):
        # the batch stops at its first failing item: judge that item
        msg = fd["error"]
        import re as _re
        mm = _re.search(r"item (\d+)", msg)
        k = int(mm.group(1)) - 1 if mm else 0
        care_judge(case, A, B, np.array(t["Q"][k]), np.array(t["R"][k]), fd, ref["items"][k], c,
                   "item %d: " % (k + 1), N=R.batch_N(t, k, A, B))
        return
    Ri = ref["items"]
    for k in range(len(t["Q"])):
        # each item's own P (the one its K and residual belong to) is judged
        # as lqr's is; K is judged against the refined reference, and must
        # be -R^-1 B'P of that P to rounding
        Kf, P = mat(fd["Ks"][k]), mat(fd["Ps"][k])
        Rd = np.array(t["R"][k])
        RiBt = np.diag(1 / Rd) @ B.T
        Nk = R.batch_N(t, k, A, B)   # the cross weight: K = -R^-1 (B'P + N')
        RiNt = 0 if Nk is None else np.diag(1 / Rd) @ Nk.T
        nN = 0 if Nk is None else np.linalg.norm(RiNt)
        c.cmp("item %d: K = -R^-1 (B'P + N') of the P returned" % (k + 1), np.linalg.norm(Kf + RiBt @ P + RiNt),
              1e2 * n_of(A) * EPS * (np.linalg.norm(RiBt) * np.linalg.norm(P) + nN), max(np.linalg.norm(Kf), 1e-300))
        care_judge(case, A, B, np.array(t["Q"][k]), Rd, {"K": Kf, "P": P}, Ri[k], c,
                   "item %d: " % (k + 1), N=Nk)


def n_of(A):
    return A.shape[0]


def eigvec_cond(M):
    w, V = np.linalg.eig(M)
    V = V / np.linalg.norm(V, axis=0)
    return w, float(np.linalg.cond(V))


def chk_place(case, fd, ref, c, refname):
    A, B = mat(case["A"]), mat(case["B"])
    n = case["n"]
    want = np.array([complex(a, b) for a, b in case["tasks"]["place"]["poles"]])

    def placed(K):
        # K carries rounding errors of size eps ||K||: the closed loop is
        # known to eps (||A|| + ||B|| ||K||), not eps ||A + B K||
        M = A + B @ K
        w, kap, _ = R.eig_cond(M)
        nm = np.linalg.norm(A) + np.linalg.norm(B) * np.linalg.norm(K)
        errs = []
        for i, j in match(w, want):
            errs.append((abs(w[i] - want[j]), 1e2 * n * EPS * nm * kap[i], abs(want[j])))
        return errs, eigvec_cond(M)[1]

    yt_ok, cyt = False, None
    if "error" not in ref:
        e, cyt = placed(mat(ref["K"]))
        # well posed: YT places every pole to 1e-8 relative, cond <= 1e8
        yt_ok = all(x <= t and x <= 1e-8 * s for x, t, s in e) and cyt <= PLACE_COND_MAX
    if fd_error(fd):
        if yt_ok:
            c.bad("flapdyn raised (%s) but YT places the poles (cond %.3g)" % (fd["error"][:120], cyt))
        else:
            c.illposed = True
        return
    e, cfd = placed(mat(fd["K"]))
    for k, (x, t, s) in enumerate(e):
        c.cmp("pole %d placed" % (k + 1), x, t, max(s, 1e-300))
    # the same diagnostic from two eigenvector sets (flapdyn's, numpy's of
    # A + B K): within 10 %
    c.cmp("reported cond vs eigenvectors of A + B K", abs(fd["cond"] - cfd), 0.1 * cfd, cfd)
    if cyt is not None and np.isfinite(cyt):
        c.cmp("eigenvector condition vs YT's (%.3g)" % cyt, cfd, PLACE_COND_FACTOR * cyt, cyt)


def chk_resp(case, fd, ref, c, refname):
    n = case["n"]
    t = case["tasks"]["resp"]
    k = ref.get("kexp", 1.0)
    if not np.isfinite(k):
        c.illposed = True
        return
    nt = int(t["nt"])
    for name in ("initial", "step", "impulse", "lsim", "lsim_zoh"):
        if name not in ref:
            continue
        X, Xr = mat(fd[name]), mat(ref[name])
        sc = np.max(np.linalg.norm(Xr, axis=1)) if Xr.size else 0.0
        if sc == 0:
            sc = 1.0
        err = np.max(np.linalg.norm(X - Xr, axis=1))
        c.cmp(name, err, 1e2 * n * EPS * nt * max(1.0, k) * sc, sc)


def chk_controllable(case, fd, ref, c, refname):
    """PBH on the balanced pair (ref_scipy.pbh_ref).  Eigenvalues whose
    distance is below the sum of their error bounds e = 1e2 n eps ||Ab||
    kappa form one cluster (flapdyn's rule); each cluster's s values are
    the smallest singular values of [Ab - mu I, B~] at its mean mu,
    compared with the same SVD in numpy at the reference cluster's mean.
    Ill-posed only where the grouping itself is ambiguous (a distance
    within 4x of the sum of the bounds)."""
    n = case["n"]
    A, B = mat(case["A"]), mat(case["B"])
    lf, lr = cplx(fd["eigenvalues"]), cplx(ref["eigenvalues"])
    e = np.array(ref["kappa"]) * 1e2 * n * EPS * ref["norm_s"]
    sf, sr = np.array(fd["s"]), np.array(ref["s"])
    nab = max(ref["nAB"], 1e-300)
    pairs = match(lf, lr)
    f_of = {j: i for i, j in pairs}
    # the reference clusters (same rule), and whether the rule is clear-cut
    cl_of, clusters = {}, []
    for k in range(len(lr)):
        for j in range(k + 1, len(lr)):
            dist, bnd = abs(lr[j] - lr[k]), e[j] + e[k]
            if bnd / 4 < dist <= 4 * bnd and np.isfinite(bnd):
                c.illposed = True
                return
    for k in range(len(lr)):
        if k in cl_of:
            continue
        mem = [j for j in range(k, len(lr)) if j not in cl_of and (j == k or abs(lr[j] - lr[k]) <= e[j] + e[k])]
        for j in mem:
            cl_of[j] = len(clusters)
        clusters.append(mem)
    Ab, Bt, _ = R.pbh_balanced(A, B)
    tol_s = []
    for mem in clusters:
        mu = np.mean(lr[mem])
        sv = np.sort(np.linalg.svd(np.hstack([Ab - mu * np.eye(n), Bt]), compute_uv=False))[:len(mem)] / nab
        # Weyl: the means differ by at most the largest bound of the members
        ts = max(e[j] for j in mem) / nab + 1e2 * n * EPS
        got = np.sort([sf[f_of[j]] for j in mem])
        for q, j in enumerate(mem):
            tol_s.append((sv[q], ts, j))
            c.cmp("PBH s %d of eigenvalue %s (cluster of %d)" % (q + 1, lr[j], len(mem)), abs(got[q] - sv[q]), ts)
    # the verdict, where no s is within 100 times its tolerance of tol = 1e-9
    TOL = 1e-9
    if all(abs(s - TOL) > 100 * ts and (s > 10 * TOL or s < TOL / 10) for s, ts, _ in tol_s):
        expect = all(s > TOL for s, _, _ in tol_s)
        if bool(fd["ok"]) != expect:
            c.bad("controllable = %s, expected %s (smallest s %.3g)" % (fd["ok"], expect, min(s for s, _, _ in tol_s)))
        stab = all(s > TOL or lr[j].real < 0 for s, _, j in tol_s)
        if bool(fd["stabilisable"]) != stab and all(abs(z.real) > e[j] for j, z in enumerate(lr)):
            c.bad("stabilisable = %s, expected %s" % (fd["stabilisable"], stab))
    else:
        c.illposed = True


def tr_flips(A, D, kind, v, h):
    """Does an independent eigen-analysis (numpy) see a transition of this
    kind at v: is the indicator different at v - h/4 and v + h/4 in some
    block?  Complex means |im| > 1e-8 max(||M||, 1) (rounding noise of a
    repeated eigenvalue does not count), a real part counts as zero within
    1e-12 max(||M||, 1) (flapdyn's zero_tol)."""
    for comp in R.blocks(A, D):
        ix = np.ix_(comp, comp)
        if not np.any(D[ix]):
            continue

        def ind(g):
            M = A[ix] + g * D[ix]
            w = np.linalg.eigvals(M)
            nm = max(np.linalg.norm(M), 1.0)
            if kind in ("oscillatory", "real"):
                return int(np.sum(np.abs(w.imag) > 1e-8 * nm))
            a = np.max(w.real)
            return 1 if a > 1e-12 * nm else (-1 if a < -1e-12 * nm else 0)
        a, b = ind(v - h / 4), ind(v + h / 4)
        if a != b and not (kind in ("stable", "unstable") and 0 in (a, b)):
            return True
    return False


def chk_transitions(case, fd, ref, c, refname):
    """Each transition the reference scan brackets must be reported (same
    kind) in that grid cell, within the reference's tolerance of its value,
    or, where the cell holds several roots (the grid cannot tell which one
    a bisection finds), at a value where numpy's eigenvalues show the same
    transition; every other reported transition must be such a verified
    one."""
    ev = ref["events"]
    got = fd["list"]
    h = ref["h"]
    t = case["tasks"]["transitions"]
    A, B = mat(case["A"]), mat(case["B"])
    i, j = [int(x) for x in t["gain"][1:].split("_")]
    D = np.zeros_like(A)
    D[:, j - 1] = B[:, i - 1]
    used = set()
    for e in ev:
        cands = [k for k, g in enumerate(got) if g["kind"] == e["kind"] and k not in used
                 and min(e["lo"], e["hi"]) - 1e-9 * h <= g["value"] <= max(e["lo"], e["hi"]) + 1e-9 * h]
        if not cands:
            if not e["edge"]:
                c.bad("missing %s transition at %.9g" % (e["kind"], e["value"]))
            continue
        k = min(cands, key=lambda k: abs(got[k]["value"] - e["value"]))
        used.add(k)
        d = abs(got[k]["value"] - e["value"])
        if d <= e["tol"]:
            c.cmp("%s at %.9g" % (e["kind"], e["value"]), d, e["tol"], max(abs(e["value"]), h))
        elif tr_flips(A, D, e["kind"], got[k]["value"], min(h, 4 * max(d, e["tol"]))):
            c.illposed = True     # another root in the same cell, verified
        else:
            c.bad("%s transition at %.9g, the reference finds %.9g (tolerance %.3g) and numpy sees none there"
                  % (e["kind"], got[k]["value"], e["value"], e["tol"]))
    for k, g in enumerate(got):
        if k in used:
            continue
        if not tr_flips(A, D, g["kind"], g["value"], h):
            c.bad("extra %s transition at %.9g (lambda %s): neither the reference scan nor numpy at "
                  "+-h/4 sees one" % (g["kind"], g["value"], g["lambda"]))
        else:
            c.illposed = True


def chk_sweep(case, fd, ref, c, refname):
    n = case["n"]
    rp = {tuple(sorted((k, round(v, 12)) for k, v in p["gains"].items())): p for p in ref["points"]}
    if len(fd["points"]) != len(rp):
        c.bad("%d points, expected %d" % (len(fd["points"]), len(rp)))
    for j, p in enumerate(fd["points"]):
        key = tuple(sorted((k, round(v, 12)) for k, v in p["gains"].items()))
        r = rp.get(key)
        if r is None:
            # compare gains by relative closeness
            for kk, rr in rp.items():
                if all(abs(p["gains"][a] - rr["gains"][a]) <= 1e-12 * max(1, abs(rr["gains"][a])) for a in rr["gains"]):
                    r = rr
                    break
        if r is None:
            c.bad("point %d: gains %s not on the grid" % (j + 1, p["gains"]))
            continue
        lf, lr = cplx(p["eig"]), cplx(r["eig"])
        tol = cluster_tols(lr, np.array(r["kappa"]) * 1e2 * n * EPS * max(r["norm"], 1e-300), r["norm"], n)
        for i, k in match(lf, lr):
            c.cmp("point %d eigenvalue %d" % (j + 1, i + 1), abs(lf[i] - lr[k]), tol[k], max(r["norm"], 1e-300))


def chk_delay(case, fd, ref, c, refname):
    t = case["tasks"]["delay"]
    A0, A1 = mat(case["A"]), mat(t["A1"])
    tau = t["tau"]
    cf = cplx(ref["roots"])
    sc = ref["scale"]
    # conditioning of the common eigenbasis (the roots are those of the
    # scalar equations, perturbed through V)
    kv = np.linalg.cond(np.linalg.eig(A0)[1]) if A0.shape[0] > 1 else 1.0
    roots = cplx(fd["roots"])
    for k, z in enumerate(roots):
        d = np.abs(cf - z)
        j = int(np.argmin(d))
        # Chebyshev collocation (N = 24) converges spectrally for the
        # rightmost roots: 1e-8 relative to |lambda| + scale, times cond(V)
        c.cmp("root %d (%s)" % (k + 1, z), d[j], 1e-8 * kv * (abs(cf[j]) + sc), abs(cf[j]) + sc)
    if len(roots):
        floor = np.min(roots.real)
        tolr = 1e-8 * kv * (np.max(np.abs(roots)) + sc)
        for z in cf:
            if z.real > floor + tolr and np.min(np.abs(roots - z)) > 1e-6 * (abs(z) + sc):
                c.bad("root %s (closed form) is missing from the rightmost %d" % (z, len(roots)))
                break
    if "margin" in fd or "tau_max" in t:
        m, mr = fd.get("margin"), ref["margin"]
        m = float("inf") if m is None else m          # JSON writes inf as null
        mr = float("inf") if mr is None else mr
        if mr is None or not np.isfinite(mr) or mr > t["tau_max"]:
            if np.isfinite(m):
                c.bad("delay margin %.9g, expected inf (closed form %.9g, tau_max %.3g)" % (m, mr, t["tau_max"]))
        else:
            c.cmp("delay margin", abs(m - mr), 1e-8 * kv * mr, mr)
            if fd.get("omega") is not None:
                c.cmp("crossing frequency", abs(fd["omega"] - ref["omega"]), 1e-6 * kv * ref["omega"], ref["omega"])


def chk_c2d(case, fd, ref, c, refname):
    """c2d: Ad, Bd of zoh, foh, tustin against scipy's cont2discrete; the
    tolerance of an exponential (zoh: of [A B; 0 0] dt, foh: of the 3-block
    matrix) or of the solve with I - A dt/2 (tustin).  Relative to the norm of
    what is computed: for tustin ||[Ad Bd]||; for zoh and foh the whole
    exponential, whose identity block (m ones) both sides also round, so
    ||e^M|| >= sqrt(||[Ad Bd]||^2 + m) (the foh matrix's is larger still).
    Relative to ||[Ad Bd]|| alone, the tolerance fell below the rounding of
    e^M when ||[Ad Bd]|| << 1 (seed 2, case 322: Ad = 3.8e-7, tolerance
    1.2e-19, while scipy's cont2discrete is 3.3e-17 off mpmath's exp(A dt)
    -- within its bound on e^M, 3.3e-13)."""
    n = case["n"]
    for meth, k in (("zoh", ref["cond"]), ("foh", ref["cond_foh"]), ("tustin", ref["cond_t"])):
        if not np.isfinite(k):
            c.illposed = True
            continue
        Ad, Ar = mat(fd[meth]["A"]), mat(ref[meth]["A"])
        Bd, Br = mat(fd[meth]["B"]), mat(ref[meth]["B"])
        nab = np.linalg.norm(np.hstack([Ar, Br]))
        if meth != "tustin":
            nab = math.sqrt(nab * nab + Br.shape[1])
        tol = 1e2 * n * EPS * max(1.0, k) * nab
        c.cmp(meth + " Ad", np.linalg.norm(Ad - Ar), tol, nab)
        c.cmp(meth + " Bd", np.linalg.norm(Bd - Br), tol, nab)


def chk_gram(case, fd, ref, c, refname):
    """gram: Wc (A Wc + Wc A' + BB' = 0), Wo (C = I) against scipy's
    solve_continuous_lyapunov, with lyap's tolerance 1e2 n eps (2||A||/sep)."""
    n = case["n"]
    sep, nA = ref["sep"], ref["normA"]
    kappa = 2 * nA / sep if sep > 0 else float("inf")
    if not np.isfinite(kappa) or kappa * EPS > 1e-6:
        c.illposed = True
        return
    for k in ("Wc", "Wo"):
        W, Wr = mat(fd[k]), mat(ref[k])
        nw = np.linalg.norm(Wr)
        c.cmp(k, np.linalg.norm(W - Wr), 1e2 * n * EPS * kappa * nw, nw)


def chk_dlqr(case, fd, ref, c, refname):
    """dlqr{} (Q = I, R = I; a cross weight N on a third of the tasks, then
    every residual is that of the equation with N) of the zoh
    discretisation.  The reference is
    scipy's solve_discrete_are refined by Newton steps on flapdyn's own Ad,
    Bd (the same equation; residuals in long double, or mpmath when S = R +
    B'PB is ill-conditioned).  Backward error <= 1e3 n eps, closed loop
    inside the unit circle; P within the a-posteriori first-order bound
    4 (||Res(P)|| + ||Res(P_ref)||) / sep(Acl) + 1e2 n eps ||P_ref||, sep the
    smallest singular value of the Stein operator E -> Acl' E Acl - E, and
    K within ||S^-1 B'|| ||A|| tolP + ||S^-1 B'A|| ||B|| tolP + 1e2 n eps ||K||
    (first order in dP)."""
    n = case["n"]
    tres = 1e3 * n * EPS
    rr = None
    t = case["tasks"]["dlqr"]
    N = np.array(t["N"], float).reshape(n, case["m"]) if "N" in t else None  # the cross weight
    if not fd_error(fd):
        Ad, Bd = mat(fd["Ad"]), mat(fd["Bd"])
        I, Im = np.eye(n), np.eye(Bd.shape[1])
    if "P" in ref and not fd_error(fd):
        try:
            rr = R.dare_ref(Ad, Bd, I, Im, np.atleast_2d(mat(ref["P"])), N=N)
        except Exception:
            rr = None
    if fd_error(fd):
        # judged on flapdyn's own Ad, Bd (the same equation; scipy's c2d
        # differs by rounding, which moves the closed loop of the
        # strongly graded cases across the unit circle)
        if "Ad" in fd:
            try:
                A1, B1 = mat(fd["Ad"]), mat(fd["Bd"])
                ref = R.dare_ref(A1, B1, np.eye(n), np.eye(B1.shape[1]), N=N)
            except Exception as e:
                ref = {"error": str(e)}
        if ref.get("rho", 2) < 1 - 1e-8 and ref.get("res", 1) <= tres and ref.get("condS", 1) * EPS < 1:
            c.bad("flapdyn raised (%s), scipy found a stabilising solution (backward error %.2g)"
                  % (fd["error"][:160], ref["res"]))
        else:
            # no stabilising solution, or not well posed: S = R + B'PB so ill
            # conditioned (cond(S) eps >= 1) that its rounding error eps
            # ||B'PB|| exceeds lambda_min(S): K = -S^-1 B'PA has no correct
            # digit in double precision
            c.illposed = True
        return
    P, K = mat(fd["P"]), mat(fd["K"])
    _, r, s = R.dare_residual(Ad, Bd, I, Im, P, N=N)
    c.cmp("DARE backward error (long double)", r, tres * s, s)
    rho = float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ K))))
    if not rho < 1:
        c.bad("closed loop |z|max = %.17g, expected < 1" % rho)
    if rr is None or not (rr["rho"] < 1 and rr["res"] <= tres):
        return
    if not rr["sep"] > 0:
        # sep(Acl) came out 0 (seed 3 case 96: rho 0.08, graded; the SVD of
        # the Kronecker form errs by eps ||Acl||^2, more than sep): no
        # forward bound can be formed, P and K are not judged (the backward
        # error above still is); was a ZeroDivisionError
        c.illposed = True
        return
    Pr, Kr = mat(rr["P"]), mat(rr["K"])
    npr, nk = np.linalg.norm(Pr), np.linalg.norm(Kr)
    tolP = 4 * (r + rr["resabs"]) / rr["sep"] + 1e2 * n * EPS * npr
    c.cmp("P vs refined %s" % refname, np.linalg.norm(P - Pr), tolP, max(npr, 1e-300))
    tolK = (rr["SiBt"] * np.linalg.norm(Ad, 2) + rr["BPA"] * np.linalg.norm(Bd, 2)) * tolP \
        + 1e2 * n * EPS * nk
    c.cmp("K vs refined %s" % refname, np.linalg.norm(K - Kr), tolK, max(nk, 1e-300))


def chk_freq(case, fd, ref, c, refname):
    """G(jw) (Hessenberg method) against numpy's dense solve: a backward
    stable method errs by <= O(n eps) cond(jwI - A) (||C|| ||X|| + ||D||)."""
    n = case["n"]
    for k, (Gf, Gr) in enumerate(zip(fd["G"], ref["G"])):
        kc = ref["cond"][k]
        if not np.isfinite(kc) or kc * EPS > 1e-3:
            c.illposed = True
            continue
        gf, gr = np.array(Gf, float), np.array(Gr, float)
        gf, gr = gf[..., 0] + 1j * gf[..., 1], gr[..., 0] + 1j * gr[..., 1]
        sc = ref["scale"][k]
        c.cmp("G(j w_%d)" % (k + 1), np.linalg.norm(gf - gr), 1e2 * n * EPS * kc * sc, sc)
    if ref.get("dc") is not None:
        if fd_error(fd["dc"]):
            c.bad("dcgain raised (%s), but cond(A) = %.3g" % (fd["dc"]["error"][:100], ref["dc_cond"]))
        else:
            d, dr = mat(fd["dc"]), mat(ref["dc"])
            sc = ref["dc_scale"]
            c.cmp("dcgain", np.linalg.norm(d - dr), 1e2 * n * EPS * ref["dc_cond"] * sc, sc)


# ------------------------------------------------ issue 14: zeros, tf, minreal, margin, stepinfo
def num_or(x, default):
    """a JSON number, or default for null (inf) and "nan" """
    if x is None:
        return default
    if isinstance(x, str):
        return float(x)
    return float(x)


def match_zeros(fdz, refl, c, what, n):
    """flapdyn's zeros against the reference pencil's eigenvalues (finite and
    infinite), matched by an assignment in the chordal metric; each pair
    within twice the reference's chordal bound (both are backward stable
    QZ), where that bound is < 1e-2 (the eigenvalue is determined); every
    determined finite reference zero must be matched."""
    rz = [complex(*e[0]) if e[0] is not None else complex("inf") for e in refl]
    rt = [e[1] for e in refl]
    fz = [complex(a, b) for a, b in fdz]
    if len(fz) > len(rz):
        c.bad("%s: %d zeros, the pencil has %d eigenvalues" % (what, len(fz), len(rz)))
        return
    cost = np.array([[R.chordal(f, r) for r in rz] for f in fz]).reshape(len(fz), len(rz))
    used = set()
    if len(fz):
        rows, cols = linear_sum_assignment(cost)
        for i, j in zip(rows, cols):
            used.add(j)
            if rt[j] < 1e-2:
                c.cmp("%s zero %.6g%+.6gi (chordal)" % (what, fz[i].real, fz[i].imag), cost[i, j], 2 * rt[j])
            else:
                c.illposed = True
    for j in range(len(rz)):
        if j not in used and np.isfinite(rz[j]) and rt[j] < 1e-2 and R.chordal(rz[j], complex("inf")) > 2 * rt[j]:
            c.bad("%s: zero %.6g%+.6gi of the pencil missing" % (what, rz[j].real, rz[j].imag))


def zsys(case, k):
    """(A, B, C, D) of the zeros task's system k ("mimo": freq's C, D; "ns")"""
    A, B = mat(case["A"]), mat(case["B"])
    if k == "ns":
        ns = case["tasks"]["zeros"]["ns"]
        return A, mat(ns["B"]), mat(ns["C"]), mat(ns["D"])
    f = case["tasks"]["freq"]
    return A, B, mat(f["C"]), mat(f["D"])


def zbalance(S, n):
    """the state scaling of flapdyn's zeros (powers of 2, dgebal's rule on the
    rows of [A B] and the columns of [A; C]): S -> diag(t^-1, I) S diag(t, I)"""
    S = S.copy()
    for _ in range(100):
        moved = False
        for i in range(n):
            c = np.sum(np.abs(S[:, i])) - abs(S[i, i])
            r = np.sum(np.abs(S[i, :])) - abs(S[i, i])
            if c == 0 or r == 0:
                continue
            s0, f = c + r, 1.0
            while c < r / 2 and f < 1e300:
                f, c, r = f * 2, c * 2, r / 2
            while r / 2 <= c and f > 1e-300:
                f, c, r = f / 2, c / 2, r * 2
            if c + r >= 0.95 * s0:
                continue
            moved = True
            S[:, i] *= f
            S[i, :] /= f
        if not moved:
            break
    return S


def rosenbrock_ok(case, k, zs, c):
    """each zero z of system k makes [A - zI, B; C, D] lose rank: its
    smallest singular value (the min(n + p, n + m)-th) is a backward error,
    within 1e2 N eps (||S||_F + |z| sqrt(n)) in the raw or the state-balanced
    coordinates (flapdyn's rank decisions are (n + p)(n + m) eps ||S||_F of
    the balanced S); numpy SVD, independent of the reduction"""
    A, B, Cm, Dm = zsys(case, k)
    n, m, p = A.shape[0], B.shape[1], Cm.shape[0]
    S = np.block([[A, B], [Cm, Dm]])
    Nn = np.zeros_like(S)
    Nn[:n, :n] = np.eye(n)
    Sb = zbalance(S, n)
    N = max(n + p, n + m)
    for z in zs:
        best, tol = math.inf, 1.0
        for X in (S, Sb):
            sv = np.linalg.svd(X - z * Nn, compute_uv=False)
            t = 1e2 * N * EPS * (np.linalg.norm(X) + abs(z) * math.sqrt(n))
            if sv[-1] / t < best / tol:
                best, tol = sv[-1], t
        c.cmp("%s zero %.6g%+.6gi: sigma_min of [A - zI, B; C, D]" % (k, z.real, z.imag), best, tol,
              tol / (1e2 * N * EPS))


def rect_zero_bounds(case, k, zs):
    """first-order chordal bound of each zero z of the (rectangular) pencil
    of system k, 1e2 N eps ||(M, N)||_F / (|u'Nv| sqrt(1 + |z|^2)), u, v the
    singular vectors of the smallest singular value of M - zN (the square
    case's kappa with the null vectors); >= 1 when that singular value is
    not simple (a multiple zero: not determined)"""
    A, B, Cm, Dm = zsys(case, k)
    n = A.shape[0]
    S = np.block([[A, B], [Cm, Dm]])
    Nn = np.zeros_like(S)
    Nn[:n, :n] = np.eye(n)
    N = max(S.shape)
    nrm = math.sqrt(np.linalg.norm(S) ** 2 + n)
    out = []
    for z in zs:
        U, sv, Vh = np.linalg.svd(S - z * Nn)
        q = len(sv) - 1
        u, v = U[:, q], Vh[q].conj()
        den = abs(np.vdot(u, Nn @ v)) * math.sqrt(1 + abs(z) ** 2)
        simple = q == 0 or sv[q - 1] > 1e3 * max(sv[q], 1e2 * N * EPS * nrm)
        out.append([[z.real, z.imag], float(1e2 * N * EPS * nrm / den) if den > 0 and simple else 1.0])
    return out


def zero_count_differs(case, k, f, ref, c, cnt):
    """flapdyn and Octave find different numbers of zeros of system k.  ns:
    its zeros are known (its square factor's, scipy): Octave off by that
    count is refbad, flapdyn off is a failure.  A non-square system with
    p != m generically has no zeros, so whether a zero exists is decided
    at rounding level: if every zero that one side has and the other lacks
    makes the Rosenbrock matrix lose rank to 1e2 N eps (both answers
    belong to systems within rounding of this one) the count is not
    determined (illpos); an unmatched Octave zero that fails it is
    refbad; flapdyn's zeros are each checked (rosenbrock_ok)."""
    fz = [complex(a, b) for a, b in f]
    if k == "ns":
        known_n = sum(1 for e in ref.get("ns", []) if e[0] is not None)
        if "ns" not in ref or any(e[1] >= 1e-2 for e in ref["ns"]):
            c.illposed = True   # a zero of the square factor is not determined
        elif len(fz) == known_n:
            c.refbad = "ns: Octave finds %d zeros, the square factor has %d (as flapdyn)" % (cnt, known_n)
        else:
            c.bad("ns: %d zeros, Octave (AB08ND) finds %d" % (len(fz), cnt))
        return
    oz = [complex(*e[0]) for e in ref.get(k, [])]
    cost = np.array([[R.chordal(a, b) for b in oz] for a in fz]).reshape(len(fz), len(oz))
    rows, cols = linear_sum_assignment(cost) if len(fz) and len(oz) else ([], [])
    close = {(i, j) for i, j in zip(rows, cols) if cost[i, j] < 1e-6}
    extra_f = [fz[i] for i in range(len(fz)) if i not in {a for a, _ in close}]
    extra_o = [oz[j] for j in range(len(oz)) if j not in {b for _, b in close}]
    chk = Check()
    rosenbrock_ok(case, k, extra_f + extra_o, chk)
    if not chk.fail:
        c.illposed = True
    elif extra_o:
        c.refbad = "%s: Octave's %d zeros (flapdyn %d) fail the Rosenbrock check: %s" % (k, cnt, len(fz), chk.fail[0])
    else:
        c.bad("%s: %d zeros, Octave (AB08ND) finds %d" % (k, len(fz), cnt))


def chk_zeros(case, fd, ref, c, refname):
    """invariant zeros: the pair (1, 1), the whole system and the task's
    non-square one (ns, built with the zeros of a square factor: gen.py
    zeros_task) against the QZ eigenvalues of a square Rosenbrock pencil
    (scipy; for ns its square factor's) or Octave's zero (SLICOT AB08ND,
    with scipy's bounds: octave_lti_ref; for a non-square system without a
    square reference, the rectangular pencil's bound at Octave's zeros); the
    number of zeros and the normal rank against Octave's; every zero of a
    whole or ns system passes the Rosenbrock rank check (rosenbrock_ok)"""
    n = case["n"]
    for k in ("siso", "mimo", "ns"):
        f = fd.get(k)
        if refname == "scipy" and k != "siso" and f is not None and not fd_error(f):
            rosenbrock_ok(case, k, [complex(a, b) for a, b in f], c)
        if refname == "octave" and ("count_" + k) in ref and f is not None and not fd_error(f):
            cnt, rank = ref["count_" + k]
            if fd.get(k + "_rank") != rank:
                c.bad("%s: normal rank %s, Octave's %d" % (k, fd.get(k + "_rank"), rank))
            elif len(f) != cnt:
                zero_count_differs(case, k, f, ref, c, cnt)
                continue        # the values only where the counts agree
        if k not in ref:
            continue
        # a singular pencil (every s a zero) has no determined eigenvalue; a
        # multiple infinite one (D = 0: the relative degree) is not degeneracy
        degenerate = any(e[1] >= 1 for e in ref[k] if e[0] is not None) or all(e[1] >= 1 for e in ref[k])
        if f is None or fd_error(f):
            if degenerate:
                c.illposed = True
            else:
                c.bad("%s zeros raised (%s)" % (k, (f or {}).get("error", "missing")[:120]))
            continue
        if degenerate:
            c.illposed = True
            continue
        match_zeros(f, ref[k], c, k, n)


def chk_tfzpk(case, fd, ref, c, refname):
    """tf of the pair (1, 1): den against scipy ss2tf's (both poly(eig A)),
    each coefficient within the sum of both first-order bounds from the
    eigenvalue bounds; num (flapdyn: k prod(s - z)) against ss2tf's
    (poly(A - b c) + (d - 1) den) within scipy's bound plus flapdyn's, from
    the zeros' bounds (the pencil's, absolute: chordal (1 + |z|^2)) and a
    relative 1e-8 on k (G at s0 = 2.5j max|p|, |z| by the Hessenberg solve)."""
    den, dr, dt = np.array(fd["den"]), np.array(ref["den"]), np.array(ref["den_tol"])
    for k in range(len(dr)):
        c.cmp("den[%d]" % k, abs(den[k] - dr[k]) if k < len(den) else abs(dr[k]), 2 * dt[k], max(abs(dr[k]), 1e-300))
    nr, nt = np.array(ref["num"]), np.array(ref["num_tol"])
    nf = np.array(fd["num"], float)
    nf = np.concatenate([np.zeros(len(nr) - len(nf)), nf]) if len(nf) <= len(nr) else nf
    if len(nf) != len(nr):
        c.bad("num has %d coefficients, expected <= %d" % (len(fd["num"]), len(nr)))
        return
    zs = [e for e in ref.get("zref", []) if e[0] is not None]
    if any(e[1] >= 1e-2 for e in ref.get("zref", [])) or "zref" not in ref:
        c.illposed = True
        return
    zv = [complex(*e[0]) for e in zs]
    zt = [e[1] * (1 + abs(z) ** 2) for e, z in zip(zs, zv)]
    kf = abs(fd["k"])
    ftol = kf * R.poly_tol(zv, zt) if zv else np.array([1e2 * EPS * kf])
    ftol = np.concatenate([np.zeros(len(nr) - len(ftol)), ftol])
    ftol += ref["k_rel"] * np.abs(nf)
    for k in range(len(nr)):
        c.cmp("num[%d]" % k, abs(nf[k] - nr[k]), nt[k] + ftol[k], max(abs(nr[k]), 1e-300))


def chk_freqsig(case, fd, ref, c, refname):
    """G_11(jw) against scipy.signal.freqresp (ss2tf's polynomials
    evaluated): within the reference's own first-order bound (ref_scipy
    freqsig_ref) plus 1e2 n eps |G| (flapdyn's Hessenberg solve is judged
    by freq's bound against the dense solve); illpos where the reference's
    bound exceeds 1e-3 |G| (its polynomial evaluation is not accurate)."""
    n = case["n"]
    for k, (gf, gr) in enumerate(zip(fd["G"], ref["G"])):
        f, r = complex(*gf), complex(*gr)
        t = ref["tol"][k]
        sc = max(abs(r), 1e-300)
        if not (np.isfinite(t) and t <= 1e-3 * sc):
            c.illposed = True
            continue
        c.cmp("G11(j w_%d) vs scipy.signal" % (k + 1), abs(f - r), t + 1e2 * n * EPS * sc, sc)


def chk_minreal(case, fd, ref, c, refname):
    """minreal: the reduced system's G(jw) at the freq task's frequencies
    against G of the full system (numpy's dense solve; freq's bound plus
    the first-order effect of the rank decisions, perturbations of size
    n sqrt(eps) ||X_b|| of each of A_b, B_b, C_b, the state-balanced
    matrices, on C_b R_b B_b, R_b = (jwI - A_b)^-1); vs Octave (minreal, tol sqrt(eps)): the order, where
    flapdyn's is larger only if the reduced system passes PBH at eta."""
    n = case["n"]
    if refname == "octave":
        o, f = ref["order"], fd["order"]
        if f < o:
            c.illposed = True          # flapdyn removed more (its G is checked against scipy)
            return
        if fd_error(fd):
            return
        elif f > o:
            Ar, Br, Cr = mat(fd["A"]), mat(fd["B"]), mat(fd["C"])
            eta = math.sqrt(EPS) * max(1, np.linalg.norm(Ar), np.linalg.norm(Br), np.linalg.norm(Cr))
            for lam in np.linalg.eigvals(Ar):
                sc = np.linalg.svd(np.hstack([Ar - lam * np.eye(f), Br]), compute_uv=False)[-1]
                so = np.linalg.svd(np.vstack([Ar - lam * np.eye(f), Cr]), compute_uv=False)[-1]
                if min(sc, so) <= 1e-3 * eta:   # clearly (1e3 below the decision level) not minimal
                    c.bad("order %d > Octave's %d and mode %.4g%+.4gi fails PBH (sigma %.3g <= %.3g)"
                          % (f, o, lam.real, lam.imag, min(sc, so), eta))
                    return
        return
    static = fd_error(fd) and "static gain" in fd["error"]
    if fd_error(fd) and not static:
        c.bad("minreal raised: %s" % fd["error"][:150])
        return
    A, B = mat(case["A"]), mat(case["B"])
    Cm = mat(case["tasks"]["freq"]["C"])
    Dm = mat(case["tasks"]["freq"]["D"])
    # flapdyn's rank decisions are made on the state-balanced system, each
    # block against the norm of its own matrix (B, A; C, A of the dual):
    # perturbations eta_X = n sqrt(eps) ||X_b|| of the balanced A_b, B_b, C_b
    # (zbalance: the same scaling), whose effect on G = C_b R_b B_b + D is
    # first order in R_b = (jwI - A_b)^-1
    Sb = zbalance(np.block([[A, B], [Cm, np.zeros_like(Dm)]]), n)
    Ab, Bb, Cb = Sb[:n, :n], Sb[:n, n:], Sb[n:, :n]
    et = n * math.sqrt(EPS)
    eA, eB, eC = et * np.linalg.norm(Ab), et * np.linalg.norm(Bb), et * np.linalg.norm(Cb)
    for k, Gr in enumerate(ref["G"]):
        kc = ref["cond"][k]
        if not np.isfinite(kc) or kc * EPS > 1e-3:
            c.illposed = True
            continue
        gr = np.array(Gr, float)
        gr = gr[..., 0] + 1j * gr[..., 1]
        # "no state is both controllable and observable": G must be D
        gf = Dm.astype(complex) if static else (lambda g: g[..., 0] + 1j * g[..., 1])(np.array(fd["G"][k], float))
        w = case["tasks"]["freq"]["w"][k]
        Rn = np.linalg.norm(np.linalg.inv(1j * w * np.eye(n) - Ab), 2)
        nb, ncm = np.linalg.norm(Bb, 2), np.linalg.norm(Cb, 2)
        tol = 1e2 * n * EPS * kc * ref["scale"][k] + (eA * ncm * Rn * Rn * nb + eB * Rn * ncm + eC * Rn * nb)
        c.cmp("G_min(j w_%d)" % (k + 1), np.linalg.norm(gf - gr), tol, ref["scale"][k])


def chk_margin(case, fd, ref, c, refname):
    """margin of the loop at (1, 1): the crossovers and flapdyn's choice
    against a 5x finer scan with brentq (scipy, numpy dense solves), or
    Octave's margin (tau = 0; polynomial roots; compared where flapdyn's
    and Octave's choice rules coincide: at most one crossover of each
    kind).  Frequencies and margins to 1e-9 relative (bisection to 1e-13,
    the reference to 4 eps); cases with two crossovers closer than
    flapdyn's grid spacing are not resolvable by its documented method."""
    if fd_error(fd):
        c.bad("margin raised: %s" % fd["error"][:150])
        return
    gm, wpc = num_or(fd["gm"], math.inf), num_or(fd["wpc"], math.nan)
    pm, wgc = num_or(fd["pm"], math.nan), num_or(fd["wgc"], math.nan)
    dm = num_or(fd["dm"], math.inf)
    if refname == "octave":
        sc = ref["scipy"]
        if isinstance(sc, dict) and "error" not in sc and (sc["ngain"] > 1 or sc["nphase"] > 1):
            return
        og, ow = num_or(ref["gm"], math.inf), num_or(ref["wpc"], math.nan)
        op, ogc = num_or(ref["pm"], math.nan), num_or(ref["wgc"], math.nan)
        w0, w1 = case["tasks"]["margin"]["w"]
        if not all(np.isnan(x) or w0 <= x <= w1 for x in (ow, ogc)):
            return              # Octave's crossover outside the task's range
        if isinstance(sc, dict) and "tol" in sc:
            tl = sc["tol"]
            if any(not tl.get(k, 0) * 1e3 < abs(num_or(sc[k], 1.0)) for k in ("gm", "wpc", "wgc")):
                return          # not well determined (see the scipy check)
        if np.isfinite(og) != np.isfinite(gm):
            c.bad("gain margin %g (flapdyn) vs %g (Octave)" % (gm, og))
        elif np.isfinite(og):
            c.cmp("gm", abs(gm - og), 1e-6 * og, og)
            c.cmp("wpc", abs(wpc - ow), 1e-6 * ow, ow)
        if np.isfinite(ogc) != np.isfinite(wgc):
            c.bad("gain crossover %g (flapdyn) vs %g (Octave)" % (wgc, ogc))
        elif np.isfinite(ogc):
            pmo = op * math.pi / 180
            pmo = pmo - 2 * math.pi if pmo > math.pi else pmo
            c.cmp("pm", abs(pm - pmo), 1e-6 * math.pi, math.pi)
            c.cmp("wgc", abs(wgc - ogc), 1e-6 * ogc, ogc)
        return
    if ref.get("same_cell", ref["min_ratio"] <= ref["grid_ratio"]):
        c.illposed = True
        return
    rt = 1e-12                  # flapdyn's bisection (1e-13) and the reference's brentq
    for name, f, r in (("gm", gm, ref["gm"]), ("wpc", wpc, ref["wpc"]), ("pm", pm, ref["pm"]),
                       ("wgc", wgc, ref["wgc"]), ("dm", dm, ref["dm"])):
        r = num_or(r, math.inf if name in ("gm", "dm") else math.nan)
        sc = math.pi if name == "pm" else abs(r)
        t = ref.get("tol", {}).get(name, 0.0)
        if name in ref.get("tol", {}) and not t * 1e3 < sc:
            # first-order bound above 1e-3 relative: not well determined, nor
            # is the crossover's existence (seed 1 N 200 case 52: eL 1.6e5 |L|;
            # was checked after a missing flapdyn value had already failed)
            c.illposed = True
            continue
        if not np.isfinite(r) or not np.isfinite(f):
            if not (np.isnan(r) and np.isnan(f)) and r != f:
                c.bad("%s: %g, expected %g" % (name, f, r))
            continue
        c.cmp(name, abs(f - r), 2 * t + rt * sc, sc)


STEP_REFS = {}   # case id -> step_ref's result, computed beforehand by main on 2 processes


def step_job(job):
    """step_ref of one case on flapdyn's T; "raised" when it raised"""
    case, T = job
    try:
        return R.step_ref(mat(case["A"]), mat(case["B"]), case["tasks"]["freq"], T)
    except Exception:
        return "raised"


def step_refs(corpus, fdr, scr, procs=2):
    """the scipy stepinfo references (the comparer's costliest part: they
    need flapdyn's horizon T, so they cannot run in ref_scipy.py beside
    flapdyn), computed on `procs` processes; chk_stepinfo reads them"""
    jobs = []
    for case in corpus["cases"]:
        cid = str(case["id"])
        fd, sc = fdr.get(cid, {}).get("stepinfo"), scr.get(cid, {}).get("freq")
        if "stepinfo" in case["tasks"] and isinstance(fd, dict) and not fd_error(fd) \
                and isinstance(sc, dict) and sc.get("dc") is not None:
            jobs.append((case, float(fd["T"])))
    if not jobs:
        return
    import multiprocessing
    with multiprocessing.get_context("fork").Pool(procs) as pool:
        for job, r in zip(jobs, pool.map(step_job, jobs, chunksize=1)):
            STEP_REFS[job[0]["id"]] = r


def chk_stepinfo(case, fd, ref, c, refname):
    """stepinfo of the pair (1, 1) of a stable case against the
    definitions evaluated by scipy on the exact response (ref_scipy
    step_ref, on flapdyn's horizon T, bracketed on a grid of its own that
    resolves every mode): times to 1e-7 T (peak time plus 10 sqrt(2 eps |y|
    / |y''|)), values to 1e-7 of max |y| (settling_min/max plus twice the
    values' error bound dy); a peak or settling time that may jump between
    extrema within 2 dy of each other (or of the band) is not compared."""
    if fd_error(fd) or ref.get("dc") is None:
        # a stable case whose A is too ill conditioned for its steady state
        # (freq's dcgain criterion): flapdyn may refuse
        if ref.get("dc") is None:
            c.illposed = True
        else:
            c.bad("stepinfo raised: %s" % fd["error"][:150])
        return
    r = STEP_REFS.get(case["id"])
    if r is None:
        r = step_job((case, float(fd["T"])))
    if r == "raised":
        c.illposed = True
        return
    if r["unresolved"]:
        # the reference's grid would exceed 2e5 points (very lightly damped
        # fast modes over a long T): no reference
        c.illposed = True
        return
    T, sc = float(fd["T"]), r["scale"]
    if not r["dy"] < 1e-3 * sc:
        # the exact response's error bound exceeds 0.1 % of it (kappa_exp(A T)
        # large): the figures are not determined
        c.illposed = True
        return
    if r["flat"]:
        # flapdyn's documented rule: |yss - y0| <= 1e-12 max(|yss|, |y0|) is
        # no DC change (the figures would measure rounding): nan
        if not np.isnan(num_or(fd["rise_time"], math.nan)):
            c.bad("rise_time %s, expected nan (no DC change)" % fd["rise_time"])
        c.illposed = True
        return
    for k in ("rise_time", "settling_time", "peak_time", "peak", "overshoot", "undershoot",
              "steady_state", "settling_min", "settling_max"):
        if k == "peak_time" and r["peak_ambiguous"]:
            continue
        if k == "settling_time" and r["settle_ambiguous"]:
            continue
        f, v = num_or(fd[k], math.nan), r[k]
        if np.isnan(v) or np.isnan(f):
            if np.isnan(v) != np.isnan(f):
                c.bad("%s: %g, expected %g" % (k, f, v))
            continue
        tol = 1e-7 * T if k.endswith("_time") else (1e-5 if k.endswith("shoot") else 1e-7 * sc)
        if k in ("settling_min", "settling_max"):
            tol += 2 * r["dy"]      # over the samples: both within dy of the truth
        if k == "peak_time":
            tol += 10 * r["peak_time_tol"]
        c.cmp(k, abs(f - v), tol, abs(v) if abs(v) > 0 else 1)


def octave_lti_ref(case, name, oc, sc):
    """Octave's zero / margin / minreal in the checkers' layout (bounds from scipy)"""
    lt = oc.get("lti")
    if not isinstance(lt, dict) or "error" in lt:
        return None
    if name == "zeros":
        szr = sc.get("zeros")
        if not isinstance(szr, dict) or "error" in szr:
            return None
        out = {}
        for k in ("mimo", "ns"):
            o, rk = lt.get("zeros_" + k), lt.get("zeros_%s_rank" % k)
            if o is not None and not isinstance(o, dict) and rk is not None:
                out["count_" + k] = (len(np.atleast_2d(np.array(o, float))) if len(o) else 0, int(rk))
        for k in ("siso", "mimo", "ns"):
            o = lt.get("zeros_" + k)
            if o is None or isinstance(o, dict):
                continue
            o = np.atleast_2d(np.array(o, float)) if len(o) else np.zeros((0, 2))
            ov = [complex(a, b) for a, b in o]
            if k not in szr:
                # non-square without a square reference: Octave's zeros with
                # the rectangular pencil's bounds (no infinite ones listed)
                if k == "mimo":
                    out[k] = rect_zero_bounds(case, k, ov)
                continue
            # Octave's values with the bound of the nearest scipy eigenvalue;
            # scipy's infinite ones stay (flapdyn may not return them)
            ref = [list(e) for e in szr[k]]
            fin = [j for j, e in enumerate(ref) if e[0] is not None]
            if len(ov) != len(fin):
                out[k] = ref
                continue
            cost = np.array([[R.chordal(z, complex(*ref[j][0])) for j in fin] for z in ov]).reshape(len(ov), len(fin))
            if len(ov):
                rows, cols = linear_sum_assignment(cost)
                for i, j in zip(rows, cols):
                    ref[fin[j]][0] = [ov[i].real, ov[i].imag]
            out[k] = ref
        return out
    if name == "margin":
        m = lt.get("margin")
        if not isinstance(m, dict) or "error" in m:
            return None
        r = dict(m)
        r["scipy"] = sc.get("margin")
        return r
    if name == "minreal":
        m = lt.get("minreal")
        if not isinstance(m, dict) or "error" in m:
            return None
        return {"order": int(m["order"])}
    return None


CHECKERS = {"zeros": chk_zeros, "tfzpk": chk_tfzpk, "freqsig": chk_freqsig, "minreal": chk_minreal, "margin": chk_margin,
            "stepinfo": chk_stepinfo,
            "freq": chk_freq, "dlqr": chk_dlqr, "c2d": chk_c2d, "gram": chk_gram, "eig": chk_eig, "modes": chk_modes, "expm": chk_expm, "lyap": chk_lyap,
            "controllable": chk_controllable, "lqr": chk_lqr, "lqr_batch": chk_lqr_batch,
            "place": chk_place, "resp": chk_resp, "transitions": chk_transitions,
            "sweep": chk_sweep, "delay": chk_delay, "freq": chk_freq}
# the reference run for each routine's "modes" is scipy's eig
REF_TASK = {"modes": "eig", "minreal": "freq", "stepinfo": "freq"}


def octave_ref(case, name, oc, sc):
    """Octave results in the reference layout (tolerance inputs from scipy)."""
    if name == "eig":
        v = np.atleast_2d(np.array(oc["eig"], float)).tolist()
        return {"vals": v, "kappa": sc["eig"]["kappa"], "norm": sc["eig"]["norm"],
                "kappa_b": sc["eig"]["kappa_b"], "norm_b": sc["eig"]["norm_b"]}
    if name == "expm":
        return {"E": np.atleast_2d(oc["expm"]), "cond": sc["expm"]["cond"]}
    if name == "lyap":
        return {"X": np.atleast_2d(oc["lyap"]), "sep": sc["lyap"]["sep"]}
    if name == "lqr":
        A, B = mat(case["A"]), mat(case["B"])
        t = case["tasks"]["lqr"]
        Qd, Rd = np.array(t["Q"]), np.array(t["R"])
        N = R.lqr_N(t, A, B)
        P0 = np.atleast_2d(mat(oc["lqr"]["P"]))
        P, r, s = R.refine_care(A, B, np.diag(Qd), np.diag(Rd), P0, N=N)
        K = -np.diag(1 / Rd) @ (B.T @ P + (0 if N is None else N.T))
        Acl = A + B @ K
        return {"P": P, "K": K, "res": r / s, "resabs": r, "sep": R.sep_lyap(Acl),
                "stable": bool(np.max(np.linalg.eigvals(Acl).real) < 0),
                "RiBt": float(np.linalg.norm(np.diag(1 / Rd) @ B.T, 2)),
                "raw_K": oc["lqr"]["K"]}
    if name == "dlqr":
        # Octave's P (on its own zoh model); chk_dlqr refines it on
        # flapdyn's Ad, Bd, as scipy's
        return {"P": np.atleast_2d(mat(oc["dlqr"]["P"]))}
    if name == "resp":
        r = {"kexp": sc["resp"].get("kexp", 1.0)}
        for k in ("initial", "lsim"):
            if k in oc["resp"]:
                r[k] = np.reshape(np.array(oc["resp"][k], float), (int(case["tasks"]["resp"]["nt"]), case["n"]))
        return r
    return None


def load_known(path):
    known = {}
    if not path:
        return known
    try:
        with open(path) as f:
            for line in f:
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.split(None, 2)
                known[(parts[0], parts[1])] = parts[2] if len(parts) > 2 else ""
    except FileNotFoundError:
        pass
    return known


def main(argv):
    args, known_path, replay, oct_path = [], None, "{id}", None
    i = 1
    while i < len(argv):
        if argv[i] == "--known":
            known_path = argv[i + 1]; i += 2
        elif argv[i] == "--replay":
            replay = argv[i + 1]; i += 2
        else:
            args.append(argv[i]); i += 1
    corpus = json.load(open(args[0]))
    fdr = json.load(open(args[1]))["results"]
    scr = {}
    for path in args[2].split(","):          # scipy's parts (ref_scipy.py ... i/k)
        scr.update(json.load(open(path))["results"])
    ocr = {}
    if len(args) > 3 and args[3]:
        ocr = {k[1:]: v for k, v in json.load(open(args[3]))["results"].items()}
    known = load_known(known_path)
    step_refs(corpus, fdr, scr)
    stats = defaultdict(lambda: {"n": 0, "fail": 0, "known": 0, "ill": 0, "refbad": 0, "rel": 0.0, "ratio": 0.0, "case": None})
    failures, known_hit, passed, failed = [], set(), 0, 0
    for case in corpus["cases"]:
        cid = str(case["id"])
        fd, sc, oc = fdr.get(cid, {}), scr.get(cid, {}), ocr.get(cid)
        for name in case["tasks"]:
            refs = [("scipy", sc.get(REF_TASK.get(name, name)))]
            if oc is not None and name in ("eig", "expm", "lyap", "lqr", "resp", "dlqr") and name in oc:
                refs.append(("octave", None))
            if oc is not None and name in ("zeros", "margin", "minreal") and "lti" in oc:
                refs.append(("octave", None))
            scipy_failed = True
            for refname, ref in refs:
                c = Check()
                f = fd.get(name)
                try:
                    if refname == "octave":
                        if name in ("zeros", "margin", "minreal"):
                            ref = octave_lti_ref(case, name, oc, sc)
                        elif isinstance(oc[name], dict) and "error" in oc[name]:
                            continue
                        else:
                            ref = octave_ref(case, name, oc, sc)
                    if ref is None or (isinstance(ref, dict) and "error" in ref and name not in ("lqr", "place", "dlqr")):
                        continue
                    if f is None:
                        c.bad("no flapdyn result")
                    elif fd_error(f) and name not in ("lqr", "lqr_batch", "place", "lyap", "dlqr", "minreal", "stepinfo", "margin", "zeros", "freqsig"):
                        c.bad("flapdyn raised: %s" % f["error"][:200])
                    else:
                        CHECKERS[name](case, f, ref, c, refname)
                except Exception as e:
                    c.bad("comparer error: %s: %s" % (type(e).__name__, e))
                st = stats[(name, refname)]
                st["n"] += 1
                st["ill"] += int(c.illposed and not c.fail)
                if c.fail and refname == "octave" and name in ("eig", "expm", "lyap", "resp") \
                        and not scipy_failed and isinstance(sc.get(name), dict) and "error" not in sc[name]:
                    # flapdyn agrees with scipy: is Octave itself off?  Judge
                    # scipy's result against Octave by the same tolerances
                    c2 = Check()
                    try:
                        CHECKERS[name](case, sc[name], ref, c2, refname)
                    except Exception as e:
                        c2.bad(str(e))
                    if c2.fail:
                        st["refbad"] += 1
                        print("refbad %-12s case %-5s octave disagrees with scipy and flapdyn: %s"
                              % (name, cid, c.fail[0]))
                        continue
                if getattr(c, "refbad", None) and not c.fail:
                    st["refbad"] += 1   # a checker's own refbad verdict (zeros counts)
                    print("refbad %-12s case %-5s %s" % (name, cid, c.refbad))
                    continue
                if refname == "scipy":
                    scipy_failed = bool(c.fail)
                k = known.get((name, cid), known.get((name, "*")))
                if not (c.fail and k is not None):     # worst over all but known failures
                    if c.worst_rel > st["rel"] and np.isfinite(c.worst_rel):
                        st["rel"] = c.worst_rel
                    if c.worst_ratio > st["ratio"]:
                        st["ratio"], st["case"] = c.worst_ratio, cid
                if c.fail:
                    if k is not None:
                        st["known"] += 1
                        known_hit.add((name, cid) if (name, cid) in known else (name, "*"))
                        print("known  %-12s case %-5s %-7s %s [%s]" % (name, cid, refname, c.fail[0], k))
                        continue
                    st["fail"] += 1
                    failed += 1
                    failures.append((name, cid, refname, case["family"], case["n"], c.fail))
                else:
                    passed += 1
    for name, cid, refname, fam, n, msgs in failures:
        print("FAIL   %-12s case %-5s vs %-7s (%s, n=%d): %s%s" % (name, cid, refname, fam, n, msgs[0],
              "" if len(msgs) == 1 else " (+%d more)" % (len(msgs) - 1)))
        print("       replay: %s" % replay.replace("{id}", cid))
    present = {str(cs["id"]) for cs in corpus["cases"]}
    for key, why in sorted(known.items()):
        if key not in known_hit and (key[1] in present or key[1] == "*"):
            print("note: known failure %s case %s passes now: remove it from known.txt" % key)
    print()
    print("%-13s %-7s %6s %6s %6s %6s %6s  %-13s %-13s %s" % ("routine", "ref", "checks", "failed", "known",
                                                              "illpos", "refbad", "worst rel err", "worst err/tol",
                                                              "(case)"))
    order = list(CHECKERS)
    for (name, refname), st in sorted(stats.items(), key=lambda kv: (order.index(kv[0][0]), kv[0][1])):
        print("%-13s %-7s %6d %6d %6d %6d %6d  %-13.3g %-13.3g %s" % (name, refname, st["n"], st["fail"], st["known"],
                                                                      st["ill"], st["refbad"], st["rel"], st["ratio"],
                                                                      st["case"]))
    per = defaultdict(int)
    for name, *_ in failures:
        per[name] += 1
    if per:
        print("failures per routine: " + ", ".join("%s %d" % kv for kv in sorted(per.items())))
    nk = sum(st["known"] for st in stats.values())
    if nk:
        print("known failures: %d checks (tests/xval/known.txt)" % nk)
    print("%d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
