#!/usr/bin/env python3
"""Cross-validation corpus generator (seeded, deterministic).

    gen.py OUT.json [--n N] [--seed S] [--only ID,ID,...|ROUTINE,...]

Writes N generated systems (default 1050) as JSON: every case has an id, a
family, A (n x n, n in 1..12), usually B (n x m), and the inputs of each
routine that is run on it ("tasks").  Case k is drawn from
numpy.random.default_rng([S, k]), so one case can be regenerated alone
(--only) and replayed (see README).

Families (all seeded):
  dense      Gaussian A, B, well scaled
  graded     D A D^-1 with D spanning up to 1e9: entries 1e-10..1e8,
             balancing-sensitive, same eigenvalues as a dense matrix
  wide       sparse, entries sign * 10^U(-12, 8)
  illcond    U diag(sigma) W', sigma log-spaced over up to 12 decades
  hover      the structure of flapdyn's hover_model (Eq. 4: states
             u, w, q, theta, v, p, r, phi; drosophila's magnitudes), the
             derivatives perturbed, time rescaled (insect size), states
             rescaled (m/s vs mm/s, rad vs deg), inputs rescaled; also its
             3-state pitch/forward and 4-state subsystems
  nearunc    a stable mode coupled to the input by delta in {0, 1e-14,
             1e-10, 1e-6} (near-uncontrollable, stabilisable), rotated
  lightdamp  eigenvalues -zeta w +- i w, zeta 1e-6..1e-2, random basis
             (the last three: issue 11's drosophila hover model, pitch/forward
             subsystem and attitude model as they are)
  delay      A0 = V diag(a) V^-1, A1 = V diag(b) V^-1 (commuting), whose
             delay roots and margin have a closed form (Lambert W)
"""
import json
import math
import sys

import numpy as np

FAMILIES = [("dense", 150), ("graded", 200), ("wide", 100), ("illcond", 100),
            ("hover", 200), ("nearunc", 100), ("lightdamp", 100), ("delay", 100)]

# The hover model of flapdyn.insect("drosophila"):hover_model() (Eq. 4): its
# sparsity and magnitudes are the template of the "hover" family (inputs to the
# generator, not numbers any test asserts).
HOVER_A = [
    [-5.5274, 0, 0, 9.81, 0, 0, 0, 0],
    [0, -4.1941, 0, 0, 0, 0, 0, 0],
    [-3146, 0, -7.4498, 0, 0, 0, 0, 0],
    [0, 0, 1, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, -4.3097, 0, 0, -9.81],
    [0, 0, 0, 0, 6668.5, -40.568, -89.24, 0],
    [0, 0, 0, 0, 4171.6, -25.378, -142.65, 0],
    [0, 0, 0, 0, 0, 1, 0, 0]]
HOVER_B = [[0, 0, 0], [0, 0, 0], [0, 0, 32165], [0, 0, 0],
           [0, 0, 0], [65301, 54702, 0], [40850, 87442, 0], [0, 0, 0]]
# flapdyn.insect("paper"):attitude_model() (Eqs. 6-8): states p, q, r, phi,
# theta, psi; the place case of issue 11 uses it.
ATT_A = [
    [-40.563477778099873, 0, -89.233976276376779, 0, 0, 0],
    [0, -7.450592885375495, 0, 0, 0, 0],
    [-25.375386850721082, 0, -142.64375298126512, 0, 0, 0],
    [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]]
ATT_B = [[65546.281972558732, 54783.947770430939, 0], [0, 0, 32213.438735177868],
         [41003.9363680526, 87574.130832189127, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
HOVER_VEL = {0, 1, 4}            # u, w, v (m/s); the others are rad/s or rad
HOVER_SUB = {"full": list(range(8)), "pitch": [0, 2, 3], "lon": [0, 1, 2, 3],
             "lat": [4, 5, 6, 7]}


def lg(rng, lo, hi, size=None):
    return 10.0 ** rng.uniform(lo, hi, size)


def rand_orth(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def real_from_eigs(rng, eigs, vcond):
    """A real matrix with the given eigenvalues (complex ones in conjugate
    pairs, +i first) in a random basis of condition ~vcond."""
    n = len(eigs)
    J = np.zeros((n, n))
    i = 0
    while i < n:
        z = eigs[i]
        if abs(z.imag) > 0 and i + 1 < n:
            J[i:i + 2, i:i + 2] = [[z.real, z.imag], [-z.imag, z.real]]
            i += 2
        else:
            J[i, i] = z.real
            i += 1
    U, W = rand_orth(rng, n), rand_orth(rng, n)
    s = np.logspace(0, -math.log10(vcond), n) if n > 1 else np.ones(1)
    V = U @ np.diag(s) @ W.T
    return V @ J @ np.linalg.solve(V, np.eye(n))


def gen_A(rng, fam, n, m):
    if fam == "dense":
        A = rng.standard_normal((n, n)) * lg(rng, -2, 3)
        B = rng.standard_normal((n, m))
    elif fam == "graded":
        A = rng.standard_normal((n, n))
        d = lg(rng, -5, 4, n)
        A = (d[:, None] * A) / d[None, :]
        B = d[:, None] * rng.standard_normal((n, m)) * lg(rng, -3, 3, m)[None, :]
    elif fam == "wide":
        A = np.where(rng.random((n, n)) < 0.5, 0.0,
                     rng.choice([-1.0, 1.0], (n, n)) * lg(rng, -12, 8, (n, n)))
        A += np.diag(-lg(rng, -3, 3, n))   # keep it from being nilpotent
        B = rng.choice([-1.0, 1.0], (n, m)) * lg(rng, -6, 6, (n, m))
    elif fam == "illcond":
        dec = rng.uniform(3, 12)
        s = np.logspace(0, -dec, n) if n > 1 else np.ones(1)
        A = rand_orth(rng, n) @ np.diag(s * rng.choice([-1.0, 1.0], n)) @ rand_orth(rng, n).T
        A *= lg(rng, -2, 4)
        B = rng.standard_normal((n, m))
    elif fam == "lightdamp":
        eigs = []
        while len(eigs) < n:
            w = lg(rng, -2, 3)
            z = lg(rng, -6, -2)
            if len(eigs) + 2 <= n:
                eigs += [complex(-z * w, w * math.sqrt(1 - z * z)),
                         complex(-z * w, -w * math.sqrt(1 - z * z))]
            else:
                eigs.append(complex(-lg(rng, -2, 2), 0))
        A = real_from_eigs(rng, eigs, lg(rng, 0, 3))
        B = rng.standard_normal((n, m))
    elif fam == "nearunc":
        k = int(rng.integers(1, n)) if n > 1 else 1   # size of the weakly reached part
        A = rng.standard_normal((n, n))
        A[n - k:, :n - k] = 0.0
        A22 = rng.standard_normal((k, k))
        ev = np.linalg.eigvals(A22)
        A22 -= (max(ev.real) + lg(rng, -1, 1)) * np.eye(k)      # stable
        A[n - k:, n - k:] = A22
        B = rng.standard_normal((n, m))
        delta = [0.0, 1e-14, 1e-10, 1e-6][int(rng.integers(0, 4))]
        B[n - k:, :] *= delta
        if n == 1:
            A = np.array([[-lg(rng, -1, 1)]])
            B = np.array([[delta]] * 1) * np.ones((1, m))
        Qo = rand_orth(rng, n)
        A, B = Qo @ A @ Qo.T, Qo @ B
        return A, B, {"delta": delta}
    elif fam == "hover":
        sub = (list(HOVER_SUB) + ["attitude"])[int(rng.integers(0, 5))]
        if sub == "attitude":
            idx = []
            A, B = np.array(ATT_A), np.array(ATT_B)
        else:
            idx = HOVER_SUB[sub]
            A = np.array(HOVER_A)[np.ix_(idx, idx)]
            B = np.array(HOVER_B)[idx, :]
        B = B[:, np.any(B != 0, axis=0)]
        kin = (A == 1.0) | (np.abs(A) == 9.81)          # kinematics and gravity stay
        A = np.where(kin, A, A * lg(rng, -0.3, 0.3, A.shape))
        A = np.where(kin, A, A * np.where(rng.random(A.shape) < 0.15, -1.0, 1.0))
        tau = lg(rng, -1, 1)                             # insect size: time scale
        A = A * tau
        A = np.where(np.abs(A) == 9.81 * tau, A / tau * lg(rng, -0.1, 0.1), A)
        B = B * tau * lg(rng, -0.5, 0.5, B.shape)
        su = np.array([[1.0, 1e3, 1e-3][int(rng.integers(0, 3))] if i in HOVER_VEL
                       else [1.0, 180 / math.pi][int(rng.integers(0, 2))]
                       for i in (idx or range(6))])
        A = (su[:, None] * A) / su[None, :]
        B = su[:, None] * B * np.array([[1.0, math.pi / 180][int(rng.integers(0, 2))]
                                        for _ in range(B.shape[1])])[None, :]
        return A, B, {"sub": sub}
    else:
        raise ValueError(fam)
    return A, B, {}


def tolist(M):
    return [[float(x) for x in row] for row in np.atleast_2d(M)]


def gen_poles(rng, n, m, ev):
    """Stable poles, real and complex (conjugate pairs, +i first): half the
    time near the open-loop eigenvalues ev (mirrored into the left half
    plane, moved by factors 0.5..2), else spread over decades like issue
    11's {-1, -2, -1e3, -2e3, -1e5 +- 1e4 i}."""
    p = []
    if rng.random() < 0.5:
        rho = max(np.max(np.abs(ev)), 1e-300)
        for z in sorted(ev, key=lambda z: (z.real, -z.imag)):
            re = -max(abs(z.real), 1e-2 * rho) * rng.uniform(0.5, 2)
            if abs(z.imag) > 0 and z.imag > 0:
                im = z.imag * rng.uniform(0.5, 1.5)
                p += [[re, im], [re, -im]]
            elif z.imag == 0:
                p.append([re, 0.0])
        return p
    scale = lg(rng, -1, 3)
    while len(p) < n:
        if len(p) + 2 <= n and rng.random() < 0.4:
            re, im = -scale * lg(rng, -1, 2), scale * lg(rng, -1, 2)
            p += [[re, im], [re, -im]]
        else:
            p.append([-scale * lg(rng, -1, 2), 0.0])
    return p


def gen_delay(rng, cid):
    n = int(rng.integers(1, 5))
    a = -lg(rng, -1, 1, n) * rng.choice([1.0, 1.0, -0.3], n)
    b = rng.choice([-1.0, 1.0], n) * lg(rng, -1, 1, n)
    for i in range(n):                       # stable without delay: a + b < 0
        if a[i] + b[i] >= 0:
            b[i] = -abs(b[i]) - abs(a[i])
    V = rand_orth(rng, n) @ np.diag(np.logspace(0, -rng.uniform(0, 2), n)) @ rand_orth(rng, n).T
    Vi = np.linalg.inv(V)
    A0, A1 = V @ np.diag(a) @ Vi, V @ np.diag(b) @ Vi
    scale = max(np.max(np.abs(a)), np.max(np.abs(b)))
    tau = float(lg(rng, -1.5, 0.3) / scale)
    # the closed-form margin (see ref_scipy.py); the scan of delay_margin
    # (100 eigenproblems of order 25 n) runs to 1.5 times it, on every
    # third case (it is slow)
    tm = []
    for ai, bi in zip(a, b):
        if abs(bi) > abs(ai):
            w = math.sqrt(bi * bi - ai * ai)
            tm.append(math.atan2(-w / bi, -ai / bi) % (2 * math.pi) / w)
    t = {"A1": tolist(A1), "a": [float(x) for x in a], "b": [float(x) for x in b], "tau": tau,
         "count": min(6, 2 * n)}
    if cid % 3 == 0:
        t["tau_max"] = float(1.5 * min(tm)) if tm else float(5 / scale)
    return {"id": cid, "family": "delay", "n": n, "m": 0, "A": tolist(A0), "tasks": {"delay": t}}


# The last three hover cases are issue 11's models as they are: drosophila's
# hover model, its pitch/forward subsystem with B = e2, the attitude model.
EXACT = [(HOVER_A, HOVER_B, "drosophila"),
         ([[-5.5274, 0, 9.81], [-3146, -7.4498, 0], [0, 1, 0]], [[0], [1], [0]], "pitch-issue11"),
         (ATT_A, ATT_B, "attitude-paper")]


def gen_case(seed, cid, fam, exact=None):
    rng = np.random.default_rng([seed, cid])
    if fam == "delay":
        return gen_delay(rng, cid)
    n = int(rng.integers(1, 13))
    m = int(rng.integers(1, min(n, 3) + 1))
    A, B, extra = gen_A(rng, fam, n, m)
    if exact is not None:
        A, B = np.array(EXACT[exact][0], float), np.array(EXACT[exact][1], float)
        B = B[:, np.any(B != 0, axis=0)]
        extra = {"sub": EXACT[exact][2]}
    n, m = A.shape[0], B.shape[1]
    ev = np.linalg.eigvals(A)
    rho = max(np.max(np.abs(ev)), 1e-300)
    alpha = np.max(ev.real)
    tasks = {"eig": {}, "modes": {}, "controllable": {}}
    # expm of h A: ||h A|| up to ~1e3, growth at most e^30
    t = float(lg(rng, -3, 1.5))
    h = t / rho
    if alpha > 0:
        h = min(h, 30 / alpha)
    tasks["expm"] = {"h": float(h)}
    C = rng.standard_normal((n, n))
    tasks["lyap"] = {"C": tolist(C @ C.T * lg(rng, -3, 3))}
    # issue 14 (no further draws from rng, so the other tasks' corpus is
    # unchanged): c2d with the expm task's step; Gramians of stable cases
    tasks["c2d"] = {"dt": float(h)}
    if alpha < 0:
        tasks["gram"] = {}
    tasks["dlqr"] = {"dt": float(h)}
    if not (fam == "nearunc" and extra["delta"] == 0 and False):
        Qd = lg(rng, -3, 3, n)
        Rd = lg(rng, -4, 6, m) if fam != "hover" else lg(rng, -4, 12, m)
        tasks["lqr"] = {"Q": [float(x) for x in Qd], "R": [float(x) for x in Rd]}
    if cid % 4 == 0:
        tasks["lqr_batch"] = {"Q": [[float(x) for x in lg(rng, -3, 3, n)] for _ in range(3)],
                              "R": [[float(x) for x in lg(rng, -4, 6, m)] for _ in range(3)]}
    # single-input placement of n > 4 poles is exponentially ill-conditioned
    if n <= 4 * m and (fam != "nearunc" or extra["delta"] >= 1e-6):
        if extra.get("sub") == "attitude" and rng.random() < 0.5:
            s = lg(rng, -1, 1)
            tasks["place"] = {"poles": [[-s, 0.0], [-2 * s, 0.0], [-1e3 * s, 0.0], [-2e3 * s, 0.0],
                                        [-1e5 * s, 1e4 * s], [-1e5 * s, -1e4 * s]]}
        else:
            tasks["place"] = {"poles": gen_poles(rng, n, m, ev)}
    # time responses: 21 uniform samples up to T
    T = float(lg(rng, -0.5, 1.5) / rho)
    if alpha > 0:
        T = min(T, 20 / alpha)
    nt = 21
    x0 = rng.standard_normal(n)
    U = rng.standard_normal((nt, m))
    tasks["resp"] = {"T": T, "nt": nt, "x0": [float(x) for x in x0], "U": tolist(U),
                     "input": int(rng.integers(1, m + 1))}
    if fam in ("dense", "graded", "lightdamp", "hover") and cid % 3 == 0:
        i, j = int(rng.integers(1, m + 1)), int(rng.integers(1, n + 1))
        nrmA = np.linalg.norm(A)
        gs = nrmA / max(np.linalg.norm(B[:, i - 1]), 1e-300)
        tasks["transitions"] = {"gain": "K%d_%d" % (i, j), "from": float(-gs), "to": float(gs), "n": 200}
    if cid % 5 == 0:
        i, j = int(rng.integers(1, m + 1)), int(rng.integers(1, n + 1))
        gs = np.linalg.norm(A) / max(np.linalg.norm(B[:, i - 1]), 1e-300)
        sw = {"K%d_%d" % (i, j): [float(-gs), float(gs), 5]}
        if n > 1:
            j2 = j % n + 1
            sw["K%d_%d" % (i, j2)] = [float(-gs / 3), float(gs / 3), 3]
        tasks["sweep"] = {"gains": sw}
    if exact is not None:           # as the issue typed them: lqr{} and its poles
        tasks["lqr"] = {"Q": [1.0] * n, "R": [1.0] * m}
        if EXACT[exact][2] == "attitude-paper":
            tasks["place"] = {"poles": [[-1.0, 0.0], [-2.0, 0.0], [-1e3, 0.0], [-2e3, 0.0],
                                        [-1e5, 1e4], [-1e5, -1e4]]}
    # frequency response and DC gain (issue 14): a stream of its own, so the
    # draws above (and the case ids of known.txt) do not change
    rf = np.random.default_rng([seed, cid, 14])
    p = int(rf.integers(1, 4))
    tasks["freq"] = {"C": tolist(rf.standard_normal((p, n))), "D": tolist(rf.standard_normal((p, m))),
                     "w": [float(rho * 10 ** x) for x in rf.uniform(-2, 2, 5)]}
    lti_tasks(seed, cid, tasks, ev, alpha, B)
    cross_tasks(seed, cid, tasks, n, m, exact)
    case = {"id": cid, "family": fam, "n": n, "m": m, "A": tolist(A), "B": tolist(B),
            "tasks": tasks}
    case.update(extra)
    return case


def zeros_task(seed, cid, B1):
    """a non-square system (A, B, C, D) with the zeros of a square one
    (A, B1, C1, D1), B1 the case's B (n x m), C1 (m x n), D1 (m x m, zero on
    every third case), Q random orthogonal, T random (q x m), q = 1..2:
    tall (even cases): C = Q [C1; T C1], D = Q [D1; T D1] (p = m + q);
    wide (odd cases): B = B1 [I T'] Q', C = C1, D = D1 [I T'] Q' (m + q
    inputs).  Either way the Rosenbrock matrix is the square one's times a
    constant factor of full rank, so it loses rank where, and as often as,
    the square one does.  Its own stream (no other task's draws change)."""
    rz = np.random.default_rng([seed, cid, 16])
    n, m = B1.shape
    q = int(rz.integers(1, 3))
    C1 = rz.standard_normal((m, n))
    D1 = rz.standard_normal((m, m)) * (0.0 if cid % 3 == 0 else 1.0)
    T = rz.standard_normal((q, m))
    Q, _ = np.linalg.qr(rz.standard_normal((m + q, m + q)))
    E = np.vstack([np.eye(m), T])             # (m + q) x m
    ns = {"C1": tolist(C1), "D1": tolist(D1)}
    if cid % 2 == 0:
        ns.update(kind="tall", B=tolist(B1), C=tolist(Q @ E @ C1), D=tolist(Q @ E @ D1))
    else:
        ns.update(kind="wide", B=tolist(B1 @ E.T @ Q.T), C=tolist(C1), D=tolist(D1 @ E.T @ Q.T))
    return {"ns": ns}


def lti_tasks(seed, cid, tasks, ev, alpha, B):
    """issue 14's transfer-function routines on the freq task's (C, D),
    loop pair (output 1, input 1): zeros (the MIMO zeros when p = m and the
    pair's), zpk/tf of the pair, minreal, margin (tau = 0, or a delay on
    every second case) over a fixed range, stepinfo of stable cases.  Their
    own stream, so that no other task's draws change."""
    rl = np.random.default_rng([seed, cid, 15])
    mags = np.abs(ev)
    rho = max(float(np.max(mags)), 1e-300)
    lo = float(np.min(mags[mags > 1e-12 * rho])) if np.any(mags > 1e-12 * rho) else rho
    tasks["zeros"] = zeros_task(seed, cid, B)
    tasks["tfzpk"] = {}
    tasks["minreal"] = {}
    tasks["freqsig"] = {}
    tau = 0.0 if cid % 2 == 0 else float(lg(rl, -2, 0) / rho)
    tasks["margin"] = {"tau": tau, "w": [1e-2 * lo, 1e2 * rho]}
    if alpha < 0:
        tasks["stepinfo"] = {}


def cross_tasks(seed, cid, tasks, n, m, exact):
    """issue 14: the LQR cross weight N (cost x'Qx + u'Ru + 2x'Nu) on a
    third of the lqr tasks (cid % 3 == 1, not the issue's exact cases), a
    third of the dlqr tasks (cid % 3 == 2) and half the lqr_batch tasks
    (cid % 8 == 0, every item): N = diag(sqrt q) C diag(sqrt r)
    with ||C||_2 = c in U(0.1, 0.95), so [Q N; N' R] = D [I C; C' I] D is
    positive definite and Q - N R^-1 N' >= (1 - c^2) Q.  Its own stream,
    so that no other task's draws change."""
    rn = np.random.default_rng([seed, cid, 16])
    C = rn.standard_normal((n, m))
    c = rn.uniform(0.1, 0.95)
    C *= c / max(np.linalg.norm(C, 2), 1e-300)
    if cid % 3 == 1 and exact is None and "lqr" in tasks:
        q, r = np.array(tasks["lqr"]["Q"]), np.array(tasks["lqr"]["R"])
        tasks["lqr"]["N"] = tolist(np.sqrt(q)[:, None] * C * np.sqrt(r)[None, :])
    if cid % 3 == 2 and "dlqr" in tasks:
        tasks["dlqr"]["N"] = tolist(C)    # Q = I, R = I
    if cid % 8 == 0 and "lqr_batch" in tasks:  # half the batches: row k = item k's N, row by row
        rows = []
        for q, r in zip(tasks["lqr_batch"]["Q"], tasks["lqr_batch"]["R"]):
            Ck = rn.standard_normal((n, m))
            Ck *= rn.uniform(0.1, 0.95) / max(np.linalg.norm(Ck, 2), 1e-300)
            rows.append([float(x) for x in (np.sqrt(q)[:, None] * Ck * np.sqrt(r)[None, :]).ravel()])
        tasks["lqr_batch"]["N"] = rows


def main(argv):
    out = argv[1]
    total, seed, only, routines = 1050, 1, None, None
    i = 2
    while i < len(argv):
        if argv[i] == "--n":
            total = int(argv[i + 1]); i += 2
        elif argv[i] == "--seed":
            seed = int(argv[i + 1]); i += 2
        elif argv[i] == "--only":
            # case ids, or routine names (every case, only those tasks)
            for x in argv[i + 1].split(","):
                if x.strip().isdigit():
                    only = (only or set()) | {int(x)}
                elif x.strip():
                    routines = (routines or set()) | {x.strip()}
            i += 2
        else:
            raise SystemExit("gen.py: unknown argument %s" % argv[i])
    weights = np.array([w for _, w in FAMILIES], float)
    counts = np.floor(weights / weights.sum() * total).astype(int)
    counts[0] += total - counts.sum()
    cases, cid = [], 0
    for (fam, _), c in zip(FAMILIES, counts):
        for k in range(c):
            if only is None or cid in only:
                ex = c - 1 - k if fam == "hover" and c - 1 - k < len(EXACT) else None
                cs = gen_case(seed, cid, fam, None if ex is None else len(EXACT) - 1 - ex)
                if routines is not None:
                    cs["tasks"] = {k: v for k, v in cs["tasks"].items() if k in routines}
                cases.append(cs)
            cid += 1
    with open(out + ".tmp", "w") as f:
        json.dump({"seed": seed, "total": total, "cases": cases}, f)
    import os
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main(sys.argv)
