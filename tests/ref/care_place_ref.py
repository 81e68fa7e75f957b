#!/usr/bin/python3
"""Independent reference numbers for the Riccati (lqr) and pole-placement
tests of issue 11 (tests/unit/test_ctrl.c, tests/lua/test_control.lua).

Run:  /usr/bin/python3 tests/ref/care_place_ref.py
Needs Debian's python3-scipy and python3-mpmath (apt-get install -y python3-mpmath).

CARE  A'P + PA - P B R^-1 B' P + Q = 0, K = -R^-1 B' P (flapdyn's sign).
Method: Newton-Kleinman in 50-digit mpmath arithmetic, started from scipy's
solve_continuous_are solution (only as a stabilising start: the iteration
converges quadratically to the unique stabilising solution from any
stabilising gain), each Lyapunov step solved exactly by the Kronecker
system in mpmath.  The iteration stops when the step is below 1e-40 of P;
the script prints the 50-digit residual to show it.  Also printed: scipy's
own K error against this solution, for the report.

place: scipy.signal.place_poles(method='YT') on the attitude model, and the
condition number of its eigenvector matrix X (numpy.linalg.cond, 2-norm).

Case 354 (scipy fails on it) comes from care_mp_ham: mpmath's eigenvectors
of the Hamiltonian at 100 digits, then Newton-Kleinman, no double start.

Matrices: the pitch/forward subsystem as typed in issue 11; the drosophila
and a hawkmoth-sized hover model and the paper's attitude model as flapdyn
built them (printed with %.17g on 2026-12-18, the inputs of the tests).
"""
import mpmath as mp
import numpy as np
import scipy.linalg as sl
import scipy.signal as ss

mp.mp.dps = 50

A3 = [[-5.5274, 0, 9.81], [-3146, -7.4498, 0], [0, 1, 0]]
B3 = [[0], [1], [0]]

A_dro = [[-5.5273659839100153, 0, 0, 9.8100000000000005, 0, 0, 0, 0],
         [0, -4.1940719253235734, 0, 0, 0, 0, 0, 0],
         [-3146.0106785890994, 0, -7.4498163709746459, 0, 0, 0, 0, 0],
         [0, 0, 1, 0, 0, 0, 0, 0],
         [0, 0, 0, 0, -4.3097161641991626, 0, 0, -9.8100000000000005],
         [0, 0, 0, 0, 6668.518920085593, -40.567669585353599, -89.23956191744476, 0],
         [0, 0, 0, 0, 4171.6405147559644, -25.378009129097919, -142.6526818314407, 0],
         [0, 0, 0, 0, 0, 1, 0, 0]]
B_dro = [[0, 0, 0], [0, 0, 0], [0, 0, 32164.972052020305], [0, 0, 0], [0, 0, 0],
         [65300.734142211149, 54701.522660198592, 0],
         [40850.328454561786, 87442.371298947881, 0], [0, 0, 0]]
# the drosophila preset as built after g became 9.80665 (printed %.17g on
# 2026-12-23): A_dro with g = 9.80665, B unchanged
A_dro_g = [[9.8066499999999994 if x == 9.8100000000000005 else
            -9.8066499999999994 if x == -9.8100000000000005 else x for x in r] for r in A_dro]
# hawkmoth-sized: flapdyn.insect("drosophila"):with{mass=1.6e-3, R=50e-3,
# cbar=18e-3, n=25, Phi_deg=115, l1=5e-3, inertia={Ixx=2e-7, Iyy=6e-7,
# Izz=5e-7, Ixz=1e-7}}:hover_model()
A_hm = [[-3.5138730197242642, 0, 0, 9.8100000000000005, 0, 0, 0, 0],
        [0, -2.3625895007492179, 0, 0, 0, 0, 0, 0],
        [-46.851640262990195, 0, -1.9786483180456531, 0, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, -2.0275166881637947, 0, 0, -9.8100000000000005],
        [0, 0, 0, 0, 90.111852807279789, -17.022875328930219, -11.079249345295533, 0],
        [0, 0, 0, 0, 18.022370561455954, -3.4045750657860436, -22.158498690591067, 0],
        [0, 0, 0, 0, 0, 1, 0, 0]]
B_hm = [[0, 0, 0], [0, 0, 0], [0, 0, 1062.6792906368557], [0, 0, 0], [0, 0, 0],
        [3102.8814813001509, 708.45286042457042, 0],
        [620.57629626003006, 1416.9057208491408, 0], [0, 0, 0]]
A_att = [[-40.563477778099873, 0, -89.233976276376779, 0, 0, 0],
         [0, -7.450592885375495, 0, 0, 0, 0],
         [-25.375386850721082, 0, -142.64375298126512, 0, 0, 0],
         [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]]
B_att = [[65546.281972558732, 54783.947770430939, 0],
         [0, 0, 32213.438735177868],
         [41003.9363680526, 87574.130832189127, 0],
         [0, 0, 0], [0, 0, 0], [0, 0, 0]]

# xval case 557 (tests/xval/gen.py, N = 1050, seed 1; family hover/attitude,
# mixed units, R spanning 1e-2..1e11), printed by Python repr (round trip)
A_557 = [[31.45425489602447, 0.0, -0.060518645775407436, 0.0, 0.0, 0.0],
         [0.0, -5.992289172055064, 0.0, 0.0, 0.0, -0.0],
         [-7757.81032655423, 0.0, -37.761679611779556, 0.0, 0.0, -0.0],
         [424.99563663658614, 0.0, -0.0, 0.0, -0.0, 0.0],
         [0.0, 0.0004249956366365861, -0.0, 0.0, -0.0, 0.0],
         [-0.0, 0.0, 24.35045629075189, 0.0, 0.0, 0.0]]
B_557 = [[0.3092295107058414, 32.10191009485112, 0.0],
         [0.0, 0.0, 298.21035799911465],
         [369.5014549417032, 13194.757644798023, 0.0],
         [0.0, 0.0, 0.0],
         [0.0, 0.0, 0.0],
         [0.0, 0.0, 0.0]]
Q_557 = [14.301785078819767, 2.0762411581960567, 110.52632565288565, 0.012778304804349631, 2.09831289976792,
         12.107017669856575]
R_557 = [148516065692.9374, 0.06456922243421875, 6.292840233941325]


# xval case 636, lqr_batch item 2 (tests/xval/gen.py, N = 1050, seed 1;
# family hover: position states in km/mm next to a fast mode, closed-loop
# eigenvalues from -1.3e10 to -1.3e-6), printed by Python repr
A_636 = [[-19.539650690191166, 0.0, -874.8822874826102, 0.0, 0.0, 0.0], [0.0, -4.421069372979353, -0.0, 0.0, 0.0, 0.0],
         [-1.303057590655009, 0.0, 50.51879167232178, 0.0, 0.0, -0.0], [0.0006877976635426189, -0.0, 0.0, 0.0, 0.0, -0.0],
         [0.0, 687.7976635426189, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.687797663542619, 0.0, 0.0, 0.0]]
B_636 = [[1257092.6577973252, 92671649.16448916, 0.0], [0.0, 0.0, 7929.6266471798535],
         [9360.58495492574, 6190386.834418377, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
Q_636 = [501.63627433611964, 260.161559867885, 0.0034221985377639124, 0.001726882080295685,
         0.0013643729221713007, 5.778354056779216]
R_636 = [77.0021316256519, 0.026138770183240366, 0.9979887368855415]


# xval case 354 (tests/xval/gen.py, N = 1050, seed 1; family wide: an
# unstable mode at 1.65e6 reached only through B entries ~3e-5, P spanning
# 1e-9..2.4e20), printed by Python repr.  scipy fails on it ("Failed to find a
# finite solution"): care_mp_ham below needs no start.
A_354 = [[-0.002958981991893037, 0.0, 0.0, 0.0, 0.0],
         [-5.872393057483718e-09, -0.017937190842731245, -10101.712877976446, -0.007022052083470524, 0.0],
         [0.0, 0.6560932554387297, 599.3112335525171, 0.0, 0.0],
         [0.0, 0.0, 0.0, 1634076.0796391934, 86585.74645810996],
         [0.0, 0.0, 0.0, 367408.4968682625, -345.28486669530923]]
B_354 = [[-0.0007609088029587495], [-14264.896577348489], [-74857.71046899202], [2.6837627245229922e-05],
         [6.731354192252737e-06]]
Q_354 = [0.08022708855472693, 0.10895056771736772, 67.8384781833416, 0.0016519920997131933, 3.4446176721652058]
R_354 = [53030.70167677562]
# a variant of case 354 on which the first subspace's U11 is ill-conditioned
# (reciprocal condition 1.5e-16: lqr raised "U11 ... singular"): A[3][3],
# B[3:5], Q and R changed, printed by Python repr
A_354v = [r[:] for r in A_354]
A_354v[3][3] = 180431.4235258286
B_354v = [[-0.0007609088029587495], [-14264.896577348489], [-74857.71046899202], [2.2241155645565795e-05],
          [5.578477371613942e-06]]
Q_354v = [57.37602137027342, 4.588337735864567e-05, 7.907355589740569, 3.4428468666759554e-06, 0.3777497611557147]
R_354v = [168197.9195019879]


def lyap_mp(Ac, C):
    """Ac' X + X Ac + C = 0 by the Kronecker system, in mpmath."""
    n = Ac.rows
    M = mp.zeros(n * n, n * n)
    rhs = mp.zeros(n * n, 1)
    for i in range(n):
        for j in range(n):
            r = i * n + j
            rhs[r] = -C[i, j]
            for k in range(n):
                M[r, k * n + j] += Ac[k, i]   # (Ac' X)_ij
                M[r, i * n + k] += Ac[k, j]   # (X Ac)_ij
    x = mp.lu_solve(M, rhs)
    X = mp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            X[i, j] = x[i * n + j]
    return (X + X.T) / 2


def care_mp(A, B, Q, R, Kstart=None, want_p=False):
    """Kstart (u = -Kstart x), used where scipy fails: any stabilising gain.
    want_p: also return P (mpmath matrix)."""
    An, Bn, Qn, Rn = (np.array(x, float) for x in (A, B, Q, R))
    try:
        P0 = sl.solve_continuous_are(An, Bn, Qn, Rn)
        K0 = np.linalg.solve(Rn, Bn.T @ P0)
    except np.linalg.LinAlgError:
        P0, K0 = None, np.array(Kstart, float)
    assert max(np.linalg.eigvals(An - Bn @ K0).real) < 0, "scipy start not stabilising"
    Am, Bm, Qm, Rm = (mp.matrix(x) for x in (A, B, Q, R))
    Ri = mp.inverse(Rm)
    K = mp.matrix(K0.tolist())
    P = None
    for it in range(60):
        Ac = Am - Bm * K
        Pn = lyap_mp(Ac, Qm + K.T * Rm * K)
        K = Ri * Bm.T * Pn
        if P is not None and mp.mnorm(Pn - P, 'f') <= mp.mpf(10) ** -40 * mp.mnorm(Pn, 'f'):
            P = Pn
            break
        P = Pn
    G = Bm * Ri * Bm.T
    Res = Am.T * P + P * Am - P * G * P + Qm
    rel = mp.mnorm(Res, 'f') / (mp.mnorm(Qm, 'f') + 2 * mp.mnorm(Am.T * P, 'f') + mp.mnorm(P * G * P, 'f'))
    Kf = -K  # flapdyn's sign
    Kref = np.array(Kf.tolist(), float)
    scipy_err = float("nan")  # scipy failed ("Failed to find a finite solution")
    if P0 is not None:
        Ks = -np.linalg.solve(Rn, Bn.T @ P0)
        scipy_err = np.linalg.norm(Ks - Kref) / np.linalg.norm(Kref)
    if want_p:
        return Kf, rel, scipy_err, it, P
    return Kf, rel, scipy_err, it


def care_mp_ham(A, B, Q, R, dps=100):
    """Independent of any double-precision solver: the stable invariant
    subspace of the Hamiltonian [A -G; -Q -A'] (G = B R^-1 B') from mpmath's
    eigenvectors at `dps` digits, P = U21 U11^-1, then Newton-Kleinman steps
    (Kronecker Lyapunov solves in mpmath) until the step is below 1e-60 of P.
    Returns K (flapdyn's sign), P, the relative residual, the Newton steps and
    the closed-loop eigenvalues."""
    with mp.workdps(dps):
        Am, Bm, Qm, Rm = (mp.matrix(x) for x in (A, B, Q, R))
        n = Am.rows
        Ri = mp.inverse(Rm)
        G = Bm * Ri * Bm.T
        H = mp.zeros(2 * n, 2 * n)
        for i in range(n):
            for j in range(n):
                H[i, j], H[i, n + j] = Am[i, j], -G[i, j]
                H[n + i, j], H[n + i, n + j] = -Qm[i, j], -Am[j, i]
        E, V = mp.eig(H)
        idx = [k for k in range(2 * n) if mp.re(E[k]) < 0]
        assert len(idx) == n, "Hamiltonian eigenvalues on the imaginary axis"
        U = mp.matrix(2 * n, n)
        for c, k in enumerate(idx):
            for i in range(2 * n):
                U[i, c] = V[i, k]
        X = U[n:, :] * mp.inverse(U[:n, :])
        P = mp.matrix([[mp.re(X[i, j] + X[j, i]) / 2 for j in range(n)] for i in range(n)])
        it = 0
        for it in range(1, 30):
            K = Ri * Bm.T * P
            Pn = lyap_mp(Am - Bm * K, Qm + K.T * Rm * K)
            step = mp.mnorm(Pn - P, 'f')
            P = Pn
            if step <= mp.mpf(10) ** -60 * mp.mnorm(P, 'f'):
                break
        K = Ri * Bm.T * P
        Res = Am.T * P + P * Am - P * G * P + Qm
        rel = mp.mnorm(Res, 'f') / (mp.mnorm(Qm, 'f') + 2 * mp.mnorm(Am.T * P, 'f') + mp.mnorm(P * G * P, 'f'))
        cl = mp.eig(Am - Bm * K)[0]
        return -K, P, rel, it, cl


def fmt(K):
    """17 digits; entries below 1e-60 of the largest are structural zeros
    (the hover model's decoupled heave state w) and print as 0."""
    big = max(abs(K[i, j]) for i in range(K.rows) for j in range(K.cols))
    return ", ".join("0" if abs(K[i, j]) < mp.mpf(10) ** -60 * big else
                     mp.nstr(K[i, j], 17, min_fixed=1, max_fixed=0)
                     for i in range(K.rows) for j in range(K.cols))


def main():
    print("/* pitch/forward subsystem, Q = I3, K (1x3) for R = 10^e */")
    Kprev = None
    for e in range(-4, 13, 2):
        # start where scipy fails: the previous R's gain (stabilising whatever R)
        K, rel, se, it = care_mp(A3, B3, np.eye(3), [[10.0 ** e]], Kprev)
        Kprev = [[-float(K[0, j]) for j in range(3)]]
        print("  {%d, {%s}}, /* NK its %d, mp residual %.1e, scipy K err %.1e */" % (e, fmt(K), it, float(rel), se))
    for name, A, B in (("drosophila", A_dro, B_dro), ("hawkmoth-sized", A_hm, B_hm),
                       ("drosophila preset, g = 9.80665", A_dro_g, B_dro)):
        K, rel, se, it = care_mp(A, B, np.eye(8), np.eye(3))
        print("/* %s hover model, Q = I8, R = I3: K (3x8) row by row; NK its %d, mp residual %.1e, scipy K err %.1e */"
              % (name, it, float(rel), se))
        print("  {%s}" % fmt(K))
    K, rel, se, it = care_mp(A_att, B_att, np.diag([1, 1, 1, 100, 100, 100.0]), 1e-12 * np.eye(3))
    print("/* attitude model, Q = diag(1,1,1,100,100,100), R = 1e-12 I3: K (3x6); NK its %d, mp residual %.1e, scipy K err %.1e */"
          % (it, float(rel), se))
    print("  {%s}" % fmt(K))
    K, rel, se, it, P = care_mp(A_557, B_557, np.diag(Q_557), np.diag(R_557), want_p=True)
    print("/* xval case 557: K (3x6) and P (6x6) row by row; NK its %d, mp residual %.1e, scipy K err %.1e */"
          % (it, float(rel), se))
    print("  K = {%s}" % fmt(K))
    print("  P = {%s}" % fmt(P))
    K, rel, se, it, P = care_mp(A_636, B_636, np.diag(Q_636), np.diag(R_636), want_p=True)
    print("/* xval case 636 item 2: K (3x6) and P (6x6) row by row; NK its %d, mp residual %.1e, scipy K err %.1e */"
          % (it, float(rel), se))
    print("  K = {%s}" % fmt(K))
    print("  P = {%s}" % fmt(P))
    K, P, rel, it, cl = care_mp_ham(A_354, B_354, np.diag(Q_354), np.diag(R_354))
    print("/* xval case 354: K (1x5) and P (5x5) row by row; Hamiltonian eigenvectors at 100 digits + NK its %d,"
          " mp residual %.1e, closed loop max re %.6g */" % (it, float(rel), float(max(mp.re(z) for z in cl))))
    print("  K = {%s}" % fmt(K))
    print("  P = {%s}" % fmt(P))
    K, P, rel, it, cl = care_mp_ham(A_354v, B_354v, np.diag(Q_354v), np.diag(R_354v))
    print("/* case 354 variant (U11 ill-conditioned at first): K (1x5) and P (5x5); NK its %d, mp residual %.1e,"
          " closed loop max re %.6g */" % (it, float(rel), float(max(mp.re(z) for z in cl))))
    print("  K = {%s}" % fmt(K))
    print("  P = {%s}" % fmt(P))
    poles = [-1, -2, -1e3, -2e3, -1e5 + 1e4j, -1e5 - 1e4j]
    r = ss.place_poles(np.array(A_att), np.array(B_att), poles, method='YT', maxiter=100)
    print("/* place, attitude model, poles {-1,-2,-1e3,-2e3,-1e5+-1e4i}: scipy YT cond(X) = %.9g */"
          % np.linalg.cond(r.X))
    poles2 = [-10, -20, -30, -5 + 3j, -5 - 3j, -40]
    r2 = ss.place_poles(np.array(A_att), np.array(B_att), poles2, method='YT', maxiter=100)
    print("/* place, attitude model, poles {-10,-20,-30,-5+-3i,-40}: scipy YT cond(X) = %.9g */"
          % np.linalg.cond(r2.X))
    poles3 = [-1 + 1j, -1 - 1j, -2 + 2j, -2 - 2j, -3 + 1j, -3 - 1j]
    r3 = ss.place_poles(np.array(A_att), np.array(B_att), poles3, method='YT', maxiter=100)
    print("/* place, attitude model, poles {-1+-i,-2+-2i,-3+-i}: scipy YT cond(X) = %.9g */"
          % np.linalg.cond(r3.X))


if __name__ == "__main__":
    main()
