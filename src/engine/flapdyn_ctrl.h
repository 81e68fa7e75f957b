/*
 * flapdyn_ctrl.h -- control design and analysis: PBH controllability, pole
 * placement, continuous algebraic Riccati equation (LQR, also in batches
 * over the engine's threads), Lyapunov equation.  (Sweeps and transitions:
 * flapdyn_sweep.h; eigenvalues: flapdyn_eig.h.)
 *
 * All matrices are dense, row-major, double precision.  Every function
 * returns FLAPDYN_OK or a FLAPDYN_E* code with a message in err (see
 * flapdyn_err.h); none prints, exits or keeps global state.
 */
#ifndef FLAPDYN_CTRL_H
#define FLAPDYN_CTRL_H

#include <stddef.h>

#include "flapdyn_err.h"

/* PBH test on the balanced pair: Ab = D^-1 A D, Bb = D^-1 B, D diagonal in
   powers of 2 (dgebal 'S': an exact similarity).  For each eigenvalue
   lambda_k of Ab, the singular values of [Ab - lambda_k I, B~] /
   ||[Ab, B~]||_F, where B~ is Bb with each column scaled to the Frobenius
   norm of Ab (or 1 if Ab = 0), so the test depends neither on state nor on
   input units.  Eigenvalues closer than the sum of their error bounds
   1e2 n eps ||Ab||_F kappa_k (kappa_k = 1/|y_k^H x_k| by dgeevx) form one
   cluster, tested at its mean; if d singular values of the cluster's
   matrix are <= tol, the first d members are uncontrollable (unc[k] = 1).
   Outputs wr, wi (sorted eigenvalues of Ab), s (the member's small
   singular value, relative) and unc. */
int flapdyn_pbh(size_t n, size_t m, const double *A, const double *B, double tol, double *wr,
                double *wi, double *s, int *unc, flapdyn_err *err);

/* Relative Riccati residual above which flapdyn_care fails (see below). */
#define FLAPDYN_CARE_RESID_TOL 1e-8

/* Continuous algebraic Riccati equation A'P + PA - P B R^-1 B' P + Q = 0,
   G = B R^-1 B'.  First a fast attempt (flapdyn_care_fast below), whose
   result is returned only when a first-order a-posteriori estimate puts
   its K within 8 eps ||K||_F of the exact one; otherwise, as if it had not been made, the extended pencil's path
   (flapdyn_care_pencil): the stable deflating subspace [U11; U21] of the
   extended pencil [A 0 B; -Q -A' 0; 0 B' R] - s diag(I, I, 0) (which keeps
   B and R apart), after a scaling: (Q, R) by 1/beta, beta a power of 4
   near sqrt(||Q|| / ||G||), and a balancing of the pencil (dgebal, powers
   of 2) imposed in the symplectic form diag(t, 1/t) on the states (Benner
   1997); a QR compression to 2n x 2n and the ordered QZ (dgges, stable
   eigenvalues first); X = U21 U11^-1 by dgesvx (equilibrated, its
   reciprocal condition checked), symmetrised; then up to `refine` Newton
   steps as defect correction on the scaled equation (a Lyapunov equation
   for the correction, kept only while the residual falls), the exact
   unscaling, up to `refine` such steps on the original equation, then up to
   2 refine + 4 Newton steps on the original equation with the residual
   evaluated in long double (the best iterate kept; they stop after 3 steps
   without a new best: near the accuracy floor of double the residual
   jitters instead of falling).  If that result is not stabilising, its
   residual above FLAPDYN_CARE_RESID_TOL, or U11 ill-conditioned, the whole
   solve is repeated (at most twice) in states rescaled by powers of 2 so
   that the previous subspace solution's diagonal becomes 1, and the
   stabilising attempt of least residual is kept (a fast unstable mode
   reached through tiny B entries: P_ii ~ 2 a r / b^2, which the pencil's
   balancing cannot see).
   Outputs P (n x n, symmetric), K (m x n) = -R^-1 B' P (rounded once from
   long double; c = K x gives A + B K), wr/wi (closed-loop eigenvalues,
   sorted), and the relative (normwise backward-error) residual of the P
   returned, in the caller's coordinates, evaluated in long double:
     *resid = ||A'P + PA - PGP + Q||_F /
              (||A'P||_F + ||PA||_F + ||PGP||_F + ||Q||_F)   (0 when P = Q = 0).  Errors:
   EINVAL (Q not symmetric, R not symmetric positive definite), ENOCONV (no
   stabilising solution: pencil eigenvalues on the imaginary axis, U11
   singular, an unstable closed loop; or *resid > FLAPDYN_CARE_RESID_TOL:
   P, K, wr, wi, *resid are then still filled in). */
int flapdyn_care(size_t n, size_t m, const double *A, const double *B, const double *Q,
                 const double *R, int refine, double *P, double *K, double *wr,
                 double *wi, double *resid, flapdyn_err *err);

/* flapdyn_care's second path alone: the extended pencil, as described
   above (the cross-weight LQR, flapdyn_lqrn.c, uses it: its own Newton
   steps on the equation with N start from this P, as before the fast
   attempt existed). */
int flapdyn_care_pencil(size_t n, size_t m, const double *A, const double *B, const double *Q,
                        const double *R, int refine, double *P, double *K, double *wr,
                        double *wi, double *resid, flapdyn_err *err);

/* flapdyn_care's fast first attempt alone (outputs as flapdyn_care's):
   the ordered real Schur form of the Hamiltonian [A, -G; -Q, -A'] (scaled
   by a power of 2 between its off-diagonal blocks and balanced in the
   symplectic form diag(t, 1/t), dgees), X = U21 U11^-1 with cond(U11) <=
   1e8, then Newton steps on the user's equation (residual in long double,
   at most 3) until P is at its rounding floor and its own Newton
   correction dP moves K by at most 8 eps ||K||_F.  Accepted only if A + B K
   is stable and the a-posteriori estimate (first order in the long double
   residual, whose own rounding it takes as 0)
     ||K - K*||_F <= ||R^-1 B' dP||_F + ||R^-1 B'||_F (n eps kappa ||dP||_F
                     + 4 ||H_L||_F ||L^-1 B' dP||_F^2)     (R = L L')
   is at most 8 eps ||K||_F, where H_L solves Acl'H + H Acl = -I (||H_L||_2
   is the norm of the inverse Lyapunov operator of Acl = A + B K, Hewer &
   Kenney 1988) and kappa = 2 ||H_L||_F ||Acl||_F <= 1e10.  ENOCONV when not
   accepted (outputs then untouched), else as flapdyn_care. */
int flapdyn_care_fast(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, double *P, double *K, double *wr, double *wi,
                      double *resid, flapdyn_err *err);

/* The argument checks of flapdyn_care and flapdyn_dare: A, B, Q, R finite,
   Q and R symmetric (1e-12 relative); EDOM / EINVAL naming the entry. */
int flapdyn_riccati_check(size_t n, size_t m, const double *A, const double *B, const double *Q,
                          const double *R, flapdyn_err *err);

/* Building block of flapdyn_care and flapdyn_dare (flapdyn_dtime.h): X = U21
   U11^-1 (symmetrised) from the deflating subspace [U11; U21] of the
   extended pencil Hx - s Jx ((2n+m) square, row-major; the last m columns of
   Hx are the input columns) that belongs to its stable eigenvalues
   (discrete = 0: Re < 0; discrete = 1: inside the unit circle).  Method: a
   QR factorisation of the last m columns compresses the pencil to 2n x 2n,
   the ordered QZ (dgges) gives the subspace (discrete: if the count
   inside is not n, the n eigenvalues of smallest modulus, reordered by
   dtgsen; the caller checks that its P stabilises), dgesvx (equilibrated, its
   reciprocal condition checked) solves for X.  Errors: ENOCONV (not n such
   eigenvalues, U11 singular), EINTERNAL, ENOMEM; on an error X is NaN,
   except after an ill-conditioned (not exactly singular) U11, where it
   holds dgesvx's unsymmetrised X (flapdyn_care's rescaling reads its
   diagonal). */
int flapdyn_riccati_subspace(size_t n, size_t m, const double *Hx, const double *Jx, int discrete,
                             double *X, flapdyn_err *err);

/* Lyapunov equation A' X + X A + C = 0 (C symmetric) by Bartels-Stewart
   (dgees + dtrsyl).  ESING if A has eigenvalues lambda_i + lambda_j = 0. */
int flapdyn_lyap(size_t n, const double *A, const double *C, double *X, flapdyn_err *err);

/* Pole placement: K (m x n) with eig(A + B K) = the requested poles (pr + i
   pi, n of them, complex ones in conjugate pairs), by the Kautsky-Nichols-
   Van Dooren method 0 (eigenvector conditioning sweeps, up to maxiter).
   Outputs K, the achieved poles (ar/ai sorted) and *cond (2-norm condition
   number of the closed-loop eigenvector matrix).  Errors: EINVAL (poles not
   in conjugate pairs, a pole repeated more than rank(B) times), ESING
   (uncontrollable: a pole cannot be assigned), EDIM. */
int flapdyn_place(size_t n, size_t m, const double *A, const double *B, const double *pr,
                  const double *pi, int maxiter, double *K, double *ar, double *ai,
                  double *cond, flapdyn_err *err);

#endif
