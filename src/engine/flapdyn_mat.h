/*
 * flapdyn_mat.h -- small dense-matrix kernels shared by the LTI code
 * (flapdyn_expm.c, flapdyn_dtime.c, flapdyn_ctrl.c, flapdyn_lqrn.c), written
 * out where the summation order matters or long double is wanted.
 * Row-major throughout.
 */
#ifndef FLAPDYN_MAT_H
#define FLAPDYN_MAT_H

#include <stddef.h>

/* c (r x q) = a (r x k) b (k x q); c may not alias a or b.  Zero entries of
   a are skipped. */
void flapdyn_mat_mul(size_t r, size_t k, size_t q, const double *a, const double *b, double *c);

/* Acl (n x n) = A + B K, A n x n, B n x m, K m x n (the closed loop of
   u = K x); Acl may not alias A, B or K. */
void flapdyn_mat_closed_loop(size_t n, size_t m, const double *A, const double *B, const double *K,
                             double *Acl);

/* Y (m x n) <- (L L')^-1 Y in place, column by column (forward, then back
   substitution), L the m x m lower Cholesky factor; all long double. */
void flapdyn_mat_cholsolve_ld(size_t m, size_t n, const long double *L, long double *Y);

#endif
