/* flapdyn_expm.c -- the matrix exponential: Pade [13/13] scaling and
   squaring. */
#include "flapdyn_expm.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_eig.h"
#include "flapdyn_lapack.h"
#include "flapdyn_mat.h"

int flapdyn_expm(size_t n, const double *A, double *E, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_EXPM_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "matrix order is %zu, expected 1..%d", n,
                        FLAPDYN_EXPM_MAXN);
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (st) return st;
  static const double b[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                               1187353796428800.0,  129060195264000.0,   10559470521600.0,
                               670442572800.0,      33522128640.0,       1323241920.0,
                               40840800.0,          960960.0,            16380.0,
                               182.0,               1.0};
  const double theta13 = 5.371920351148152;
  size_t nn = n * n;
  double *w = malloc(sizeof(double) * nn * 8);
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (w == NULL || ipiv == NULL) {
    free(w);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a %zux%zu exponential", n, n);
  }
  double *As = w, *A2 = w + nn, *A4 = w + 2 * nn, *A6 = w + 3 * nn, *U = w + 4 * nn,
         *V = w + 5 * nn, *T = w + 6 * nn, *T2 = w + 7 * nn;
  /* 1-norm */
  double nrm = 0;
  for (size_t j = 0; j < n; j++) {
    double s = 0;
    for (size_t i = 0; i < n; i++) s += fabs(A[i * n + j]);
    if (s > nrm) nrm = s;
  }
  int s = 0;
  if (nrm > theta13) s = (int)ceil(log2(nrm / theta13));
  if (s > 1000) {
    free(w);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_EDOM, "matrix 1-norm %g is too large for exp", nrm);
  }
  double scale = ldexp(1.0, -s);
  for (size_t i = 0; i < nn; i++) As[i] = A[i] * scale;
  flapdyn_mat_mul(n, n, n, As, As, A2);
  flapdyn_mat_mul(n, n, n, A2, A2, A4);
  flapdyn_mat_mul(n, n, n, A4, A2, A6);
  /* U = As [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I] */
  for (size_t i = 0; i < nn; i++) T[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
  flapdyn_mat_mul(n, n, n, A6, T, T2);
  for (size_t i = 0; i < nn; i++) T2[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
  for (size_t i = 0; i < n; i++) T2[i * n + i] += b[1];
  flapdyn_mat_mul(n, n, n, As, T2, U);
  /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
  for (size_t i = 0; i < nn; i++) T[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
  flapdyn_mat_mul(n, n, n, A6, T, V);
  for (size_t i = 0; i < nn; i++) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
  for (size_t i = 0; i < n; i++) V[i * n + i] += b[0];
  /* (V - U) E = (V + U) */
  for (size_t i = 0; i < nn; i++) {
    T[i] = V[i] - U[i];
    E[i] = V[i] + U[i];
  }
  lapack_int N = (lapack_int)n;
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgesv(LAPACK_ROW_MAJOR, N, N, T, N, ipiv, E, N);
  if (info != 0 || flapdyn_lapack_rejected(NULL, NULL)) {
    free(w);
    free(ipiv);
    if (info > 0)
      return flapdyn_fail(err, FLAPDYN_ESING, "Pade denominator of exp is singular (dgesv info %d)",
                          (int)info);
    return flapdyn_lapack_check(err, "matrix exponential", "dgesv", info);
  }
  for (int k = 0; k < s; k++) {
    flapdyn_mat_mul(n, n, n, E, E, T);
    memcpy(E, T, sizeof(double) * nn);
  }
  free(w);
  free(ipiv);
  return flapdyn_check_finite("exp(A)", n, n, E, err) ? flapdyn_fail(
             err, FLAPDYN_ENONFINITE, "exp(A) overflowed (1-norm of A is %g)", nrm)
                                                       : FLAPDYN_OK;
}
