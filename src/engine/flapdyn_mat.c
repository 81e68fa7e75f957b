/* flapdyn_mat.c -- small dense-matrix kernels (flapdyn_mat.h). */
#include "flapdyn_mat.h"

#include <string.h>

void flapdyn_mat_mul(size_t r, size_t k, size_t q, const double *a, const double *b, double *c) {
  memset(c, 0, sizeof(double) * r * q);
  for (size_t i = 0; i < r; i++)
    for (size_t l = 0; l < k; l++) {
      double x = a[i * k + l];
      if (x == 0) continue;
      for (size_t j = 0; j < q; j++) c[i * q + j] += x * b[l * q + j];
    }
}

void flapdyn_mat_cholsolve_ld(size_t m, size_t n, const long double *L, long double *Y) {
  for (size_t j = 0; j < n; j++) {
    for (size_t k = 0; k < m; k++) {
      long double s = Y[k * n + j];
      for (size_t q = 0; q < k; q++) s -= L[k * m + q] * Y[q * n + j];
      Y[k * n + j] = s / L[k * m + k];
    }
    for (size_t k = m; k-- > 0;) {
      long double s = Y[k * n + j];
      for (size_t q = k + 1; q < m; q++) s -= L[q * m + k] * Y[q * n + j];
      Y[k * n + j] = s / L[k * m + k];
    }
  }
}

void flapdyn_mat_closed_loop(size_t n, size_t m, const double *A, const double *B, const double *K,
                             double *Acl) {
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = A[i * n + j];
      for (size_t k = 0; k < m; k++) s += B[i * m + k] * K[k * n + j];
      Acl[i * n + j] = s;
    }
}
