/*
 * flapdyn_dtime.h -- discrete time: discretisation of continuous LTI models
 * (zero-order hold, first-order hold, Tustin), its inverse, the discrete
 * Lyapunov (Stein) equation and the discrete algebraic Riccati equation.
 *
 * Models are x' = A x + B u, y = C x + D u (continuous) and x[k+1] = Ad x[k]
 * + Bd u[k], y[k] = Cd x[k] + Dd u[k] (sample time dt).  Matrices dense,
 * row-major; A n x n, B n x m, C p x n, D p x m; m or p may be 0 (B, D or C,
 * D then unused and may be NULL).  Every function returns FLAPDYN_OK or a
 * FLAPDYN_E* code with a message in err; none prints or keeps state.
 */
#ifndef FLAPDYN_DTIME_H
#define FLAPDYN_DTIME_H

#include <stddef.h>

#include "flapdyn_err.h"

enum { FLAPDYN_ZOH = 0, FLAPDYN_FOH, FLAPDYN_TUSTIN };

/* Largest order accepted here (n + 2m for the augmented exponentials). */
#define FLAPDYN_DTIME_MAXN 512

/* Discretise with sample time dt > 0 (the definitions of scipy.signal.
   cont2discrete, so results compare entry by entry):
   zoh:    exp([A B; 0 0] dt) = [Ad Bd; 0 I], Cd = C, Dd = D.
   foh:    the triangle hold (Franklin, Powell & Workman), from
           exp([A B 0; 0 0 I; 0 0 0] dt) = [M11 M12 M13; ...]:
           Ad = M11, Bd = M12 - M13 + M11 M13, Cd = C, Dd = D + C M13.
   tustin: s = (2/T)(z-1)/(z+1) (bilinear), T = dt, or with prewarp w0 > 0
           (exact match of the frequency response at w0 rad/s) T = 2
           tan(w0 dt/2) / w0: with E = I - A T/2,
           Ad = E^-1 (I + A T/2), Bd = E^-1 B T, Cd = C E^-1, Dd = D + C Bd/2.
   prewarp is ignored unless tustin (0 = none).  Errors: EINVAL (dt, method,
   prewarp w0 dt >= pi), EDOM, ESING (tustin: 2/T an eigenvalue of A). */
int flapdyn_c2d(size_t n, size_t m, size_t p, const double *A, const double *B, const double *C,
                const double *D, double dt, int method, double prewarp, double *Ad, double *Bd,
                double *Cd, double *Dd, flapdyn_err *err);

/* The inverse of flapdyn_c2d for zoh (principal matrix logarithm of [Ad Bd;
   0 I], flapdyn_logm), foh (A = log(Ad)/dt; Bd = F B and Dd = D + C W13 B
   with F, W13 the foh blocks of (A, I), solved for B and D) and tustin (A =
   (2/T)(Ad + I)^-1 (Ad - I), B = (2/T) (Ad + I)^-1 Bd, C = 2 Cd (Ad + I)^-1,
   D = Dd - C Bd/2).  Errors as c2d; ESING if Ad has an eigenvalue at -1
   (tustin) or on the closed negative real axis (zoh, foh: no real
   logarithm), or F is singular (foh). */
int flapdyn_d2c(size_t n, size_t m, size_t p, const double *Ad, const double *Bd,
                const double *Cd, const double *Dd, double dt, int method, double prewarp,
                double *A, double *B, double *C, double *D, flapdyn_err *err);

/* L = log(M), the principal logarithm of the n x n M (no eigenvalue on the
   closed negative real axis, else ESING): inverse scaling and squaring
   (Denman-Beavers square roots until ||M^(1/2^k) - I||_1 <= 0.25, then the
   series 2 atanh(Z), Z = (X - I)(X + I)^-1, to full precision), L = 2^k
   log(X). */
int flapdyn_logm(size_t n, const double *M, double *L, flapdyn_err *err);

/* Stein (discrete Lyapunov) equation A' X A - X + C = 0 (C symmetric), by the
   Cayley transform Ac = (A + I)^-1 (A - I), which turns it into the
   continuous Ac' X + X Ac + 2 (A + I)^-T C (A + I)^-1 = 0 solved by
   flapdyn_lyap (Bartels-Stewart).  ESING if A has an eigenvalue at -1 or a
   pair lambda_i lambda_j = 1 (no unique solution).  The discrete Gramians:
   Wc from (A', B B'), Wo from (A, C' C). */
int flapdyn_dlyap(size_t n, const double *A, const double *C, double *X, flapdyn_err *err);

/* Relative residual above which flapdyn_dare fails. */
#define FLAPDYN_DARE_RESID_TOL 1e-8

/* Discrete algebraic Riccati equation
     A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0,
   the stabilising solution, and the gain K = -(R + B'PB)^-1 B'PA for u = K x
   (closed loop A + B K inside the unit circle).  Method: the deflating
   subspace inside the unit circle of the extended symplectic pencil
     [A 0 B; -Q I 0; 0 0 R] - z [I 0 0; 0 A' 0; 0 -B' 0]
   (as scipy.linalg.solve_discrete_are), by flapdyn_riccati_subspace (QR
   compression, ordered QZ, or the n eigenvalues of smallest modulus when
   rounding puts the count inside off n; dgesvx), the pencil scaled by powers of 2 and
   (Q, R) by a power of 4; three scalings in turn (the symplectic part of
   dgebal on |H| + |J|, as scipy; dgebal on A; none) until one gives a
   stabilising P with a backward error <= 1e3 n eps, else the best.  Each P
   is refined by up to `refine` Newton (Hewer) steps on the residual in the
   standard form and then up to `refine` on the Joseph form (Ak'PAk + K'RK
   - P + Q, accurate where A'PA and the middle term cancel), each a Stein
   equation (A + BK)' D (A + BK) - D + Res(P) = 0 (Kronecker form for n <=
   16, else flapdyn_dlyap, in coordinates balancing A + BK) with a line
   search, kept while the residual falls; residuals in long double.  If no
   scaling gives a stabilising P (closed-loop eigenvalues within the
   pencil's error of the unit circle), Hewer's iteration from the gain of
   the DARE of (A, B) / (1 - 2^-20), which stabilises with a margin.
   *resid = ||Res||_F / (||A'PA|| + ||P|| + ||G|| + ||Q||), the normwise
   backward error (G the middle term).  Outputs P (n x n), K (m x n),
   wr/wi (closed-loop eigenvalues, sorted), *resid.  Errors: EINVAL (Q not
   symmetric, R not symmetric positive definite), ENOCONV (no stabilising
   solution, or *resid > FLAPDYN_DARE_RESID_TOL: outputs still filled in). */
int flapdyn_dare(size_t n, size_t m, const double *A, const double *B, const double *Q,
                 const double *R, int refine, double *P, double *K, double *wr, double *wi,
                 double *resid, flapdyn_err *err);

/* Steady state of a constant unit input: X (n x m) solves A X = -B
   (continuous, discrete = 0) or (I - A) X = B (discrete = 1), the states'
   DC gain.  ESING if A (I - A) is singular: a pole at s = 0 (z = 1). */
int flapdyn_dcstate(size_t n, size_t m, const double *A, const double *B, int discrete, double *X,
                    flapdyn_err *err);

/* Discrete response: x[k+1] = A x[k] + B u[k] for k = 0..nt-2, X (nt x n)
   row k = x[k], x[0] = x0 (NULL = 0); U (nt x m, NULL or m == 0 = none).
   ENONFINITE if the response overflows. */
int flapdyn_dlsim(size_t n, size_t m, const double *A, const double *B, const double *x0,
                  size_t nt, const double *U, double *X, flapdyn_err *err);

/* Gramians of a stable system (the caller checks stability): obs = 0: Wc
   from A Wc + Wc A' + B B' = 0 (discrete: A Wc A' - Wc + B B' = 0), BC = B
   (n x k); obs = 1: Wo from A'Wo + Wo A + C'C = 0 (A'Wo A - Wo + C'C = 0),
   BC = C (k x n).  A is first balanced by a diagonal similarity of powers
   of 2 (dgebal), which the Gramians follow exactly (Wc = D Wc~ D, Wo =
   D^-1 Wo~ D^-1), so that badly scaled states (mixed units) keep their
   accuracy; then flapdyn_lyap / flapdyn_dlyap. */
int flapdyn_gram(size_t n, size_t k, const double *A, const double *BC, int obs, int discrete,
                 double *W, flapdyn_err *err);

#endif
