/*
 * flapdyn_sweep.h -- eigenvalue sweeps of a parametric family over all cores,
 * and the transitions along one parameter (bracketing + Brent).
 *
 * Parametric family used by sweeps and transitions:
 *     A(p) = A0 + p_1 D_1 + ... + p_k D_k       (k = 1..3)
 * A feedback gain g that enters K at entries S (c = K x) gives D = B S, so a
 * gain sweep of the closed loop A + B K is this family with A0 = A + B K0.
 * A model parameter that enters A affinely (e.g. the hinge offset l1 of the
 * hover model) gives a direction D as well.
 *
 * Eigenvalues come from flapdyn_eig8 (8 points in lockstep) and
 * flapdyn_small_eig (blocks up to FLAPDYN_SMALL_EIG_MAXN) or dgeev, in the
 * ordering of flapdyn_eig.h.
 */
#ifndef FLAPDYN_SWEEP_H
#define FLAPDYN_SWEEP_H

#include <stddef.h>

#include "flapdyn_err.h"

/* Largest state count of sweeps/transitions. */
#define FLAPDYN_SWEEP_MAXN 256
#define FLAPDYN_SWEEP_MAXDIR 3

typedef struct flapdyn_sweep_spec {
  size_t n;                                 /* order of A0 and D_i */
  const double *A0;                         /* n x n */
  size_t ndir;                              /* 1..FLAPDYN_SWEEP_MAXDIR */
  const double *D[FLAPDYN_SWEEP_MAXDIR];    /* n x n each */
  size_t nval[FLAPDYN_SWEEP_MAXDIR];        /* grid sizes (>= 1) */
  const double *val[FLAPDYN_SWEEP_MAXDIR];  /* grid values of each p_i */
  int threads;                              /* 0: all online cores; else 1..FLAPDYN_PAR_MAXTHREADS */
  int general;                              /* 1: force the dgeev path (for checks) */
  int stop_on_error;                        /* 1: a failing point fails the sweep */
  int *point_status;                        /* npoints, may be NULL: per-point status
                                               (FLAPDYN_OK, or the code of a failed point) */
} flapdyn_sweep_spec;

/* Block structure found by flapdyn_sweep_blocks: the states split into
   nblocks groups that no A0 or D_i entry couples (connected components of
   the union sparsity pattern); the eigenvalues of A(p) are those of the
   diagonal blocks. */
typedef struct flapdyn_sweep_info {
  size_t npoints;          /* product of nval */
  size_t nblocks;
  size_t largest_block;
  int threads_used;
  int fallbacks;           /* points that fell back to dgeev */
  size_t failed;           /* points whose eigenvalues failed (NaN rows) */
} flapdyn_sweep_info;

/* Eigenvalues of A(p) for every grid point.  Point index
   j = ((i_1 * nval[1]) + i_2) * nval[2] + i_3  (the first parameter varies
   slowest).  Outputs: wr, wi (npoints * n, row j holds the sorted
   eigenvalues of point j), abscissa (npoints: max real part); outputs of 4 MB
   or more are advised for transparent huge pages (madvise, Linux) before
   the threads write them.  info may be NULL.  Polls flapdyn_interrupted() (FLAPDYN_EINTR), reports progress from
   the calling thread.  Errors: EINVAL/EDIM/EDOM on bad specs, ENOMEM.
   A point whose matrix is not finite (ENONFINITE) or whose QR iteration does
   not converge (ENOCONV) gets NaN eigenvalues and abscissa, its code in
   point_status, and is counted in info->failed; the sweep goes on (a soft
   failure) unless stop_on_error, when that code is returned. */
int flapdyn_sweep(const flapdyn_sweep_spec *spec, double *wr, double *wi,
                  double *abscissa, flapdyn_sweep_info *info,
                  const flapdyn_progress *progress, flapdyn_err *err);

/* Kinds of transitions along a one-parameter family A0 + p D. */
enum {
  FLAPDYN_TR_OSCILLATORY = 1, /* two real eigenvalues merge into a complex pair */
  FLAPDYN_TR_REAL,            /* a complex pair splits into two real eigenvalues */
  FLAPDYN_TR_UNSTABLE,        /* the spectral abscissa crosses 0 upwards */
  FLAPDYN_TR_STABLE           /* the spectral abscissa crosses 0 downwards */
};

typedef struct flapdyn_transition {
  int kind;
  double p;        /* parameter value at the transition */
  double re, im;   /* eigenvalue there (double real root, or crossing eigenvalue, im >= 0) */
  size_t block;    /* index of the decoupled block it happened in (0-based) */
} flapdyn_transition;

/* Transitions of A0 + p D for p on the grid val[0..nval-1] (monotone):
   brackets on the grid where the number of real eigenvalues of a block
   changes, or the spectral abscissa changes sign (|abscissa| <= zero_tol *
   max(1, ||A||) counts as zero: neither sign), refined by GSL's Brent solver
   on a continuous signed discriminant (the squared gap of the merging real
   pair, minus the squared double imaginary part of the new pair), or on
   the abscissa, to |dp| <= 1e-13 |p| + tiny.  Up to maxout results, in
   grid order; *nout set.  Errors as flapdyn_sweep. */
int flapdyn_transitions(size_t n, const double *A0, const double *D, size_t nval,
                        const double *val, double zero_tol, flapdyn_transition *out,
                        size_t maxout, size_t *nout, flapdyn_err *err);

#endif
