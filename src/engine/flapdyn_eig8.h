/*
 * flapdyn_eig8.h -- eigenvalues of FLAPDYN_EIG8_LANES small matrices of one
 * order in lockstep, one matrix per vector lane (the sweep's kernel).
 *
 * The algorithm is flapdyn_small_eig's (flapdyn_eig.h): balancing,
 * Householder Hessenberg reduction, EISPACK hqr's Francis double-shift QR
 * with its deflation tests and exceptional shifts, run on all lanes with one
 * instruction stream: every QR step works on each lane's own active window
 * (lanes that have converged or are deflating are masked), the reflectors
 * are applied to whole rows and columns (a similarity of the whole matrix,
 * as LAPACK's dlahqr with wantt), eigenvalues are extracted lane by lane.
 * Results agree with flapdyn_small_eig to rounding, not bitwise.  Orders 3
 * and 4 (the blocks of the attitude and hover models) run in lockstep on
 * x86-64 with AVX-512 (chosen at run time); other orders, and machines
 * without AVX-512 (where the kernel was slower than the scalar code), take
 * flapdyn_small_eig lane by lane.
 */
#ifndef FLAPDYN_EIG8_H
#define FLAPDYN_EIG8_H

#include <stddef.h>

#include "flapdyn_err.h"

#define FLAPDYN_EIG8_LANES 8

/* Eigenvalues of FLAPDYN_EIG8_LANES n x n matrices, 1 <= n <=
   FLAPDYN_SMALL_EIG_MAXN (flapdyn_eig.h).
   a: n * n * LANES doubles, lane-interleaved: element (i, j) of matrix l at
   a[(i * n + j) * LANES + l] (row-major within a matrix); read only.
   wr, wi: n * LANES each, eigenvalue k of matrix l at [k * LANES + l], in no
   particular order; conjugate pairs have exactly opposite imaginary parts.
   st: LANES statuses: FLAPDYN_OK, or FLAPDYN_ENONFINITE (a non-finite
   element, or overflow in the reduction) or FLAPDYN_ENOCONV (no convergence
   in 30 QR steps for one eigenvalue): that lane's wr/wi are undefined and the
   caller redoes the matrix with flapdyn_small_eig (or dgeev).
   Returns FLAPDYN_OK, or FLAPDYN_EINVAL (n out of range or a NULL pointer;
   st untouched).  Never allocates; safe from any thread. */
int flapdyn_eig8(size_t n, const double *a, double *wr, double *wi, int *st);

/* 1 if flapdyn_eig8 runs orders 3 and 4 in lockstep on this machine, 0 if
   it takes the scalar path lane by lane. */
int flapdyn_eig8_lockstep(void);

#endif
