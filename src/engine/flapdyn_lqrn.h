/*
 * flapdyn_lqrn.h -- the cross weight N of the LQR problems: the cost
 * integral (or sum) of x'Qx + u'Ru + 2 x'N u, continuous (CARE) and
 * discrete (DARE), as python-control's and MATLAB's lqr/dlqr(A, B, Q, R, N)
 * and scipy's solve_continuous_are/solve_discrete_are(..., s = N).
 *
 * A thin layer over flapdyn_care (flapdyn_ctrl.h) and flapdyn_dare
 * (flapdyn_dtime.h), by the standard change of variables u = v - R^-1 N' x:
 * with R = L L' (Cholesky, long double) and W = L^-1 N' (m x n),
 *   A~ = A - B L^-T W = A - B R^-1 N',   Q~ = Q - W'W = Q - N R^-1 N',
 * both rounded once from long double, the equations with N are exactly
 * those of (A~, B, Q~, R) without (the same P, the same closed loop).  The
 * solver's P is then refined by Newton steps on the equation WITH N (its
 * residual evaluated in long double in the caller's data, so the rounding
 * of A~ and Q~ does not stay in P), and K and the residual reported are
 * those of the equation with N.
 *
 * All matrices dense, row-major, double.  FLAPDYN_OK or a FLAPDYN_E* code
 * with a message in err; nothing printed, no global state.
 */
#ifndef FLAPDYN_LQRN_H
#define FLAPDYN_LQRN_H

#include <stddef.h>

#include "flapdyn_err.h"

/* The continuous LQR with cross weight N (n x m; NULL: none, exactly
   flapdyn_care):
     A'P + PA - (PB + N) R^-1 (B'P + N') + Q = 0,   K = -R^-1 (B'P + N')
   (u = K x; closed loop A + B K stable).  Arguments and outputs as
   flapdyn_care's; *resid = ||Res||_F / (||A'P||_F + ||PA||_F +
   ||(PB + N) R^-1 (B'P + N')||_F + ||Q||_F), in long double, the normwise
   backward error of the equation with N.  Errors: those of flapdyn_care;
   EDOM (N not finite); EINVAL (R not positive definite, or [Q N; N' R] not
   positive semidefinite: Q - N R^-1 N' has an eigenvalue below
   -1e2 n eps (||Q||_F + trace(N R^-1 N'))); ENOCONV (no stabilising
   solution, or *resid > FLAPDYN_CARE_RESID_TOL: outputs still filled in). */
int flapdyn_lqrn_care(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, const double *N, int refine, double *P, double *K,
                      double *wr, double *wi, double *resid, flapdyn_err *err);

/* The discrete LQR with cross weight N (NULL: exactly flapdyn_dare):
     A'PA - P - (A'PB + N) (R + B'PB)^-1 (B'PA + N') + Q = 0,
     K = -(R + B'PB)^-1 (B'PA + N')
   (closed loop A + B K inside the unit circle).  *resid = ||Res||_F /
   (||A'PA||_F + ||P||_F + ||G||_F + ||Q||_F), G the middle term, in long
   double.  Errors as flapdyn_lqrn_care's (FLAPDYN_DARE_RESID_TOL). */
int flapdyn_lqrn_dare(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, const double *N, int refine, double *P, double *K,
                      double *wr, double *wi, double *resid, flapdyn_err *err);

/* Many CARE solutions of one (A, B) with diagonal weights (the one CARE
   batch; lqr_batch with or without N): item k has Q = diag(qd[k*n .. k*n+n-1]),
   R = diag(rd[k*m .. k*m+m-1]) and the cross weight N = nd[k*n*m .. k*n*m +
   n*m - 1] (n x m, row-major; nd NULL: no N, each item exactly as
   flapdyn_care returns it).  Outputs K (count x m*n, item k's K row-major at
   K + k*m*n), P (count x n*n, item k's P at P + k*n*n; NULL: not wanted) and
   resid (count).  Items are spread over `threads` threads by flapdyn_par_for
   (0: all cores, else 1..FLAPDYN_PAR_MAXTHREADS); progress from the calling
   thread; polls flapdyn_interrupted().  The first failing item stops the
   batch and is named in the message. */
int flapdyn_lqrn_care_batch(size_t n, size_t m, const double *A, const double *B, size_t count,
                            const double *qd, const double *rd, const double *nd, int refine,
                            int threads, double *K, double *P, double *resid,
                            const flapdyn_progress *progress, flapdyn_err *err);

#endif
