/*
 * flapdyn_lsim.h -- exact responses of linear time-invariant systems.
 *
 * lsim: dx/dt = A x + B u sampled at the times t[k] (need not be uniform),
 * the input u given at the same times and held constant over each interval
 * ("zoh") or interpolated linearly ("foh", as MATLAB lsim does for smooth
 * input).  Each interval is propagated exactly by the exponential
 * (flapdyn_expm.h) of an augmented matrix [[A B 0] [0 0 I/dt] [0 0 0]] dt
 * (Van Loan 1978), computed once per distinct interval length, with the
 * input columns scaled by a power of 2 to ||A dt|| (a large ||B dt|| would
 * otherwise set the exponential's scaling and cost accuracy in every block).
 */
#ifndef FLAPDYN_LSIM_H
#define FLAPDYN_LSIM_H

#include <stddef.h>

#include "flapdyn_err.h"

/* X (nt x n) = response from x0 (n, NULL = 0) to input U (nt x m, row k =
   u(t[k]); NULL or m == 0 = no input).  B is n x m.  foh: 1 linear
   interpolation of u between samples, 0 zero-order hold. */
int flapdyn_lsim(size_t n, size_t m, const double *A, const double *B, const double *x0,
                 size_t nt, const double *t, const double *U, int foh, double *X,
                 flapdyn_err *err);

/* Default simulation horizon for dx/dt = A x from its eigenvalues: 5 time
   constants of the slowest decaying mode (|Re| > 1e-9 (1 + max|lambda|));
   if some mode grows, at most 5 doubling times of the fastest-growing one;
   at least 3 periods of the slowest oscillation when that is shorter than
   60 s; 10 s if every mode is marginal. */
int flapdyn_lsim_horizon(size_t n, const double *A, double *T, flapdyn_err *err);

#endif
