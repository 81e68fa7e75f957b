/* flapdyn_lsim.c -- exact sampled LTI responses through augmented
   exponentials (see flapdyn_lsim.h). */
#include "flapdyn_lsim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_eig.h"
#include "flapdyn_expm.h"
#include "flapdyn_ode.h"

int flapdyn_lsim(size_t n, size_t m, const double *A, const double *B, const double *x0,
                 size_t nt, const double *t, const double *U, int foh, double *X,
                 flapdyn_err *err) {
  if (n == 0 || n > 200)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "system order is %zu, expected 1..200", n);
  if (U == NULL || B == NULL) m = 0;
  if (m > 200)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "input count %zu is too large", m);
  if (nt < 1) return flapdyn_fail(err, FLAPDYN_EINVAL, "times is empty, expected >= 1 time");
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (!st && m) st = flapdyn_check_finite("B", n, m, B, err);
  if (!st && m) st = flapdyn_check_finite("u", nt, m, U, err);
  if (!st && x0) st = flapdyn_check_finite("x0", 1, n, x0, err);
  if (st) return st;
  if ((st = flapdyn_check_increasing(nt, t, err))) return st;
  size_t N = n + 2 * m; /* augmented order */
  double *M = malloc(sizeof(double) * N * N * 2);
  double *xn = malloc(sizeof(double) * n);
  if (M == NULL || xn == NULL) {
    free(M);
    free(xn);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for lsim of order %zu", n);
  }
  double *E = M + N * N;
  for (size_t i = 0; i < n; i++) X[i] = x0 ? x0[i] : 0.0;
  double dt_prev = -1;
  st = FLAPDYN_OK;
  for (size_t k = 1; k < nt; k++) {
    double dt = t[k] - t[k - 1];
    if (dt != dt_prev) {
      /* the input blocks scaled by a power of 2, beta: exp(M) = S exp(S^-1 M S) S^-1
         with S = diag(I, beta I, beta I) puts beta B dt in M's (1,2) block and
         leaves its (2,3) block I, so [E12 E13] = [E'12 E'13] / beta exactly.
         Without it a large ||B dt|| sets the exponential's scaling and costs
         its accuracy in every block (xval seed 1 N 200 case 71: B dt = 8.9e3,
         A dt = -0.019, e^{A dt} and its integral 5e-14 off, lsim 5e-13) */
      double na = 1, nb = 0;
      for (size_t i = 0; i < n * n; i++) na = fmax(na, fabs(A[i] * dt));
      for (size_t i = 0; i < n * m; i++) nb = fmax(nb, fabs(B[i] * dt));
      double beta = 1;
      if (nb > na) {
        int ex;
        (void)frexp(na / nb, &ex);
        beta = ldexp(1.0, ex - 1); /* a power of 2 <= na / nb */
      }
      memset(M, 0, sizeof(double) * N * N);
      for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < n; j++) M[i * N + j] = A[i * n + j] * dt;
        for (size_t j = 0; j < m; j++) M[i * N + n + j] = B[i * m + j] * dt * beta;
      }
      for (size_t j = 0; j < m; j++) M[(n + j) * N + n + m + j] = 1.0; /* (I/dt) dt */
      st = flapdyn_expm(N, M, E, err);
      if (st) break;
      for (size_t i = 0; i < n; i++)
        for (size_t j = n; j < N; j++) E[i * N + j] /= beta;
      dt_prev = dt;
    }
    const double *xp = X + (k - 1) * n;
    const double *u0 = m ? U + (k - 1) * m : NULL, *u1 = m ? U + k * m : NULL;
    for (size_t i = 0; i < n; i++) {
      double s = 0;
      for (size_t j = 0; j < n; j++) s += E[i * N + j] * xp[j];
      for (size_t j = 0; j < m; j++) {
        s += E[i * N + n + j] * u0[j];
        if (foh) s += E[i * N + n + m + j] * (u1[j] - u0[j]);
      }
      xn[i] = s;
    }
    for (size_t i = 0; i < n; i++) {
      if (!isfinite(xn[i])) {
        st = flapdyn_fail(err, FLAPDYN_ENONFINITE, "state %zu became non-finite at t = %.9g s",
                          i + 1, t[k]);
        break;
      }
      X[k * n + i] = xn[i];
    }
    if (st) break;
    if (flapdyn_interrupted()) {
      st = flapdyn_fail(err, FLAPDYN_EINTR, "interrupted!");
      break;
    }
  }
  free(M);
  free(xn);
  return st;
}

int flapdyn_lsim_horizon(size_t n, const double *A, double *T, flapdyn_err *err) {
  double *w = malloc(sizeof(double) * 2 * (n ? n : 1));
  if (w == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory");
  int st = flapdyn_eig(n, A, w, w + n, NULL, NULL, err);
  if (st) {
    free(w);
    return st;
  }
  double big = 0;
  for (size_t i = 0; i < n; i++) big = fmax(big, hypot(w[i], w[n + i]));
  double tiny = 1e-9 * (1 + big);
  double slow = INFINITY, grow = 0, wmin = INFINITY;
  for (size_t i = 0; i < n; i++) {
    double re = w[i], im = fabs(w[n + i]);
    if (re < -tiny) slow = fmin(slow, -re);
    if (re > tiny) grow = fmax(grow, re);
    if (im > tiny) wmin = fmin(wmin, im);
  }
  double h = isfinite(slow) ? 5.0 / slow : 10.0;
  if (grow > 0) h = fmin(h, 5.0 * log(2.0) / grow);
  if (isfinite(wmin)) {
    double per = 2 * 3.14159265358979323846 / wmin;
    if (3 * per < 60 && 3 * per > h) h = 3 * per;
  }
  *T = h;
  free(w);
  return FLAPDYN_OK;
}
