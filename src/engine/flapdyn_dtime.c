/*
 * flapdyn_dtime.c -- c2d/d2c (zoh, foh, tustin), the principal matrix
 * logarithm, the Stein equation and the DARE (see flapdyn_dtime.h).
 */
#include "flapdyn_dtime.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_eig.h"
#include "flapdyn_expm.h"
#include "flapdyn_lapack.h"
#include "flapdyn_mat.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static double norm1(size_t n, const double *a) {
  double best = 0;
  for (size_t j = 0; j < n; j++) {
    double s = 0;
    for (size_t i = 0; i < n; i++) s += fabs(a[i * n + j]);
    if (s > best) best = s;
  }
  return best;
}

/* LU of the n x n a in place (ipiv n); 0, or the LAPACK info (> 0: singular;
   -1 also when LAPACK rejected an argument: entries that overflow) */
static lapack_int lu(size_t n, double *a, lapack_int *ipiv) {
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgetrf(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)n, a, (lapack_int)n, ipiv);
  if (info == 0 && flapdyn_lapack_rejected(NULL, NULL)) info = -1;
  return info;
}

/* b (n x q) <- op(a)^-1 b from lu(); trans 'N' or 'T' */
static void lusolve(size_t n, size_t q, const double *a, const lapack_int *ipiv, char trans, double *b) {
  if (q > 0)
    LAPACKE_dgetrs(LAPACK_ROW_MAJOR, trans, (lapack_int)n, (lapack_int)q, a, (lapack_int)n, ipiv, b,
                   (lapack_int)q);
}

/* x (c x r) = transpose of a (r x c) */
static void transpose(size_t r, size_t c, const double *a, double *x) {
  for (size_t i = 0; i < r; i++)
    for (size_t j = 0; j < c; j++) x[j * r + i] = a[i * c + j];
}

/* d (n): the diagonal D of dgebal's scaling (powers of 2, job 'S') of the
   n x n a, so that D^-1 a D is balanced; all 1 if dgebal fails */
static void balance_scale(size_t n, const double *a, double *work, double *d) {
  memcpy(work, a, sizeof(double) * n * n);
  lapack_int ilo, ihi;
  if (LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', (lapack_int)n, work, (lapack_int)n, &ilo, &ihi, d) != 0)
    for (size_t i = 0; i < n; i++) d[i] = 1;
  for (size_t i = 0; i < n; i++)
    if (!(d[i] > 0) || !isfinite(d[i])) d[i] = 1;
}

static int checkdims(size_t n, size_t m, size_t p, double dt, int method, double prewarp,
                     flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "state count is %zu, expected 1..%d", n, FLAPDYN_DTIME_MAXN);
  if (m > FLAPDYN_DTIME_MAXN || p > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "%zu inputs and %zu outputs, expected at most %d each", m, p,
                        FLAPDYN_DTIME_MAXN);
  if (!(dt > 0) || !isfinite(dt))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "dt is %g, expected a finite sample time > 0 (s)", dt);
  if (method != FLAPDYN_ZOH && method != FLAPDYN_FOH && method != FLAPDYN_TUSTIN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "method is %d, expected zoh, foh or tustin", method);
  if (!(prewarp >= 0) || !isfinite(prewarp))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "prewarp is %g rad/s, expected a finite frequency >= 0", prewarp);
  if (method == FLAPDYN_TUSTIN && prewarp * dt >= M_PI)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "prewarp is %g rad/s, expected below the Nyquist frequency pi/dt = %g rad/s",
                        prewarp, M_PI / dt);
  return FLAPDYN_OK;
}

static int checkfin(size_t n, size_t m, size_t p, const double *A, const double *B, const double *C,
                    const double *D, const char *names, flapdyn_err *err) {
  char w[3] = {names[0], 0, 0};
  int st = flapdyn_check_finite(w, n, n, A, err);
  if (!st && m) w[0] = names[1], st = flapdyn_check_finite(w, n, m, B, err);
  if (!st && p) w[0] = names[2], st = flapdyn_check_finite(w, p, n, C, err);
  if (!st && p && m) w[0] = names[3], st = flapdyn_check_finite(w, p, m, D, err);
  return st;
}

/* the effective T of the bilinear map (prewarped) */
static double tustin_T(double dt, double prewarp) {
  return prewarp > 0 ? 2 * tan(0.5 * prewarp * dt) / prewarp : dt;
}

int flapdyn_c2d(size_t n, size_t m, size_t p, const double *A, const double *B, const double *C,
                const double *D, double dt, int method, double prewarp, double *Ad, double *Bd,
                double *Cd, double *Dd, flapdyn_err *err) {
  int st = checkdims(n, m, p, dt, method, prewarp, err);
  if (!st) st = checkfin(n, m, p, A, B, C, D, "ABCD", err);
  if (st) return st;
  if (p) memcpy(Cd, C, sizeof(double) * p * n);
  if (p && m) memcpy(Dd, D, sizeof(double) * p * m);
  if (method != FLAPDYN_TUSTIN) {
    size_t N = method == FLAPDYN_ZOH ? n + m : n + 2 * m;
    double *M = calloc(2 * N * N, sizeof(double));
    if (!M) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for c2d of order %zu", n);
    double *E = M + N * N;
    for (size_t i = 0; i < n; i++) {
      for (size_t j = 0; j < n; j++) M[i * N + j] = A[i * n + j] * dt;
      for (size_t k = 0; k < m; k++) M[i * N + n + k] = B[i * m + k] * dt;
    }
    if (method == FLAPDYN_FOH)
      for (size_t k = 0; k < m; k++) M[(n + k) * N + n + m + k] = 1;
    /* exp(M) = D exp(D^-1 M D) D^-1 with D from dgebal (exact powers of 2):
       badly scaled states (mixed units) keep their accuracy */
    double *d = malloc(sizeof(double) * N);
    if (!d) {
      free(M);
      return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for c2d of order %zu", n);
    }
    balance_scale(N, M, E, d);
    for (size_t i = 0; i < N; i++)
      for (size_t j = 0; j < N; j++) M[i * N + j] *= d[j] / d[i];
    st = flapdyn_expm(N, M, E, err);
    for (size_t i = 0; i < N; i++)
      for (size_t j = 0; j < N; j++) E[i * N + j] *= d[i] / d[j];
    free(d);
    if (st) {
      free(M);
      return st;
    }
    for (size_t i = 0; i < n; i++) {
      for (size_t j = 0; j < n; j++) Ad[i * n + j] = E[i * N + j];
      for (size_t k = 0; k < m; k++) Bd[i * m + k] = E[i * N + n + k];
    }
    if (method == FLAPDYN_FOH && m) {
      /* Bd = M12 - M13 + M11 M13, Dd = D + C M13 (scipy's cont2discrete) */
      double *M13 = M; /* n x m, M is free now */
      for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < m; k++) M13[i * m + k] = E[i * N + n + m + k];
      for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < m; k++) {
          double s = 0;
          for (size_t l = 0; l < n; l++) s += E[i * N + l] * M13[l * m + k];
          Bd[i * m + k] += s - M13[i * m + k];
        }
      for (size_t i = 0; i < p; i++)
        for (size_t k = 0; k < m; k++) {
          double s = 0;
          for (size_t l = 0; l < n; l++) s += C[i * n + l] * M13[l * m + k];
          Dd[i * m + k] += s;
        }
    }
    free(M);
    return FLAPDYN_OK;
  }
  double T = tustin_T(dt, prewarp);
  double *E = malloc(sizeof(double) * (n * n + n * p));
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!E || !ipiv) {
    free(E);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for c2d of order %zu", n);
  }
  double *Ct = E + n * n;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double a = 0.5 * T * A[i * n + j];
      E[i * n + j] = (i == j) - a;
      Ad[i * n + j] = (i == j) + a;
    }
  if (lu(n, E, ipiv) != 0) {
    free(E);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ESING,
                        "tustin: I - A T/2 is singular (A has the eigenvalue 2/T = %g, T = %g s)", 2 / T, T);
  }
  lusolve(n, n, E, ipiv, 'N', Ad);
  for (size_t i = 0; i < n * m; i++) Bd[i] = B[i] * T;
  lusolve(n, m, E, ipiv, 'N', Bd);
  transpose(p, n, C, Ct);
  lusolve(n, p, E, ipiv, 'T', Ct); /* (C E^-1)' = E^-T C' */
  transpose(n, p, Ct, Cd);
  for (size_t i = 0; i < p; i++)
    for (size_t k = 0; k < m; k++) {
      double s = 0;
      for (size_t l = 0; l < n; l++) s += C[i * n + l] * Bd[l * m + k];
      Dd[i * m + k] = D[i * m + k] + 0.5 * s;
    }
  free(E);
  free(ipiv);
  return FLAPDYN_OK;
}

/* a <- a^-1 (n x n); 0 or the LAPACK info */
static lapack_int inv(size_t n, double *a, lapack_int *ipiv) {
  lapack_int info = lu(n, a, ipiv);
  if (info == 0) info = LAPACKE_dgetri(LAPACK_ROW_MAJOR, (lapack_int)n, a, (lapack_int)n, ipiv);
  return info;
}

int flapdyn_logm(size_t n, const double *M, double *L, flapdyn_err *err) {
  if (n == 0 || n > 2 * FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "matrix order is %zu, expected 1..%d", n, 2 * FLAPDYN_DTIME_MAXN);
  int st = flapdyn_check_finite("M", n, n, M, err);
  if (st) return st;
  size_t nn = n * n;
  double *w = malloc(sizeof(double) * (7 * nn + 2 * n));
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!w || !ipiv) {
    free(w);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a logarithm of order %zu", n);
  }
  double *X = w, *Y = X + nn, *Z = Y + nn, *Yi = Z + nn, *Zi = Yi + nn, *P = Zi + nn, *T = P + nn;
  double *wr = T + nn, *wi = wr + n;
  st = flapdyn_eig(n, M, wr, wi, NULL, NULL, err);
  if (st) goto done;
  for (size_t k = 0; k < n; k++)
    if (wi[k] == 0 && wr[k] <= 0) {
      st = flapdyn_fail(err, FLAPDYN_ESING,
                        "the matrix has the eigenvalue %g on the closed negative real axis: it has no "
                        "real logarithm (a discrete pole at z <= 0 has no continuous counterpart)",
                        wr[k]);
      goto done;
    }
  memcpy(X, M, sizeof(double) * nn);
  int k = 0;
  for (;;) {
    for (size_t i = 0; i < nn; i++) T[i] = X[i] - (i % (n + 1) == 0);
    if (norm1(n, T) <= 0.25) break;
    if (k >= 60) {
      st = flapdyn_fail(err, FLAPDYN_ENOCONV, "logm: no convergence of the square roots");
      goto done;
    }
    /* Denman-Beavers: Y -> X^(1/2), Z -> X^(-1/2) */
    memcpy(Y, X, sizeof(double) * nn);
    memset(Z, 0, sizeof(double) * nn);
    for (size_t i = 0; i < n; i++) Z[i * n + i] = 1;
    int it;
    for (it = 0; it < 100; it++) {
      memcpy(Yi, Y, sizeof(double) * nn);
      memcpy(Zi, Z, sizeof(double) * nn);
      if (inv(n, Yi, ipiv) != 0 || inv(n, Zi, ipiv) != 0) {
        st = flapdyn_fail(err, FLAPDYN_ESING, "logm: singular iterate in the square root");
        goto done;
      }
      double d = 0, s = 0;
      for (size_t i = 0; i < nn; i++) {
        double yn = 0.5 * (Y[i] + Zi[i]);
        d += (yn - Y[i]) * (yn - Y[i]);
        s += yn * yn;
        Y[i] = yn;
        Z[i] = 0.5 * (Z[i] + Yi[i]);
      }
      if (d <= 1e-30 * s) break;
    }
    if (it == 100) {
      st = flapdyn_fail(err, FLAPDYN_ENOCONV, "logm: the Denman-Beavers iteration did not converge");
      goto done;
    }
    memcpy(X, Y, sizeof(double) * nn);
    k++;
  }
  /* Z = (X + I)^-1 (X - I); log X = 2 (Z + Z^3/3 + Z^5/5 + ...) */
  for (size_t i = 0; i < nn; i++) {
    int d = i % (n + 1) == 0;
    Yi[i] = X[i] + d;
    Z[i] = X[i] - d;
  }
  if (lu(n, Yi, ipiv) != 0) {
    st = flapdyn_fail(err, FLAPDYN_ESING, "logm: X + I singular");
    goto done;
  }
  lusolve(n, n, Yi, ipiv, 'N', Z);
  flapdyn_mat_mul(n, n, n, Z, Z, Zi); /* Z^2 */
  memcpy(P, Z, sizeof(double) * nn);
  memcpy(L, Z, sizeof(double) * nn);
  for (int j = 1; j < 200; j++) {
    flapdyn_mat_mul(n, n, n, P, Zi, T);
    memcpy(P, T, sizeof(double) * nn);
    double tn = 0, ln = 0;
    for (size_t i = 0; i < nn; i++) {
      double t = P[i] / (2 * j + 1);
      L[i] += t;
      tn += t * t;
      ln += L[i] * L[i];
    }
    if (tn <= 1e-36 * ln) break;
  }
  double f = ldexp(2.0, k);
  for (size_t i = 0; i < nn; i++) L[i] *= f;
done:
  free(w);
  free(ipiv);
  return st;
}

int flapdyn_d2c(size_t n, size_t m, size_t p, const double *Ad, const double *Bd,
                const double *Cd, const double *Dd, double dt, int method, double prewarp,
                double *A, double *B, double *C, double *D, flapdyn_err *err) {
  int st = checkdims(n, m, p, dt, method, prewarp, err);
  if (!st) st = checkfin(n, m, p, Ad, Bd, Cd, Dd, "ABCD", err);
  if (st) return st;
  if (method == FLAPDYN_FOH) {
    /* A = log(Ad)/dt; Bd = F B and Dd = D + C W13 B are linear in B, with F
       and W13 the foh blocks of (A, I): flapdyn_c2d on (A, I, I, 0) gives
       F as its Bd and W13 as its Dd.  B = F^-1 Bd, C = Cd, D = Dd - C W13 B. */
    size_t nn = n * n;
    double *W = malloc(sizeof(double) * 6 * nn);
    lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
    if (!W || !ipiv) {
      free(W);
      free(ipiv);
      return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for d2c of order %zu", n);
    }
    double *Id = W, *Z = W + nn, *F = W + 2 * nn, *W13 = W + 3 * nn, *X = W + 4 * nn, *Y = W + 5 * nn;
    for (size_t i = 0; i < nn; i++) Id[i] = i % (n + 1) == 0, Z[i] = 0;
    st = flapdyn_logm(n, Ad, A, err);
    if (!st) {
      for (size_t i = 0; i < nn; i++) A[i] /= dt;
      st = flapdyn_c2d(n, n, n, A, Id, Id, Z, dt, FLAPDYN_FOH, 0, X, F, Y, W13, err);
    }
    if (!st && m) {
      if (lu(n, F, ipiv) != 0) {
        st = flapdyn_fail(err, FLAPDYN_ESING, "foh: the hold's input matrix is singular for this Ad "
                          "(an eigenvalue of log(Ad)/dt at 2 pi k i / dt, k != 0)");
      } else {
        memcpy(B, Bd, sizeof(double) * n * m);
        lusolve(n, m, F, ipiv, 'N', B);
      }
    }
    if (!st) {
      if (p) memcpy(C, Cd, sizeof(double) * p * n);
      for (size_t i = 0; i < p; i++)
        for (size_t k = 0; k < m; k++) {
          double s = 0;
          for (size_t l = 0; l < n; l++)
            for (size_t q = 0; q < n; q++) s += C[i * n + l] * W13[l * n + q] * B[q * m + k];
          D[i * m + k] = Dd[i * m + k] - s;
        }
    }
    free(W);
    free(ipiv);
    return st;
  }
  if (method == FLAPDYN_ZOH) {
    size_t N = n + m;
    double *M = calloc(2 * N * N, sizeof(double));
    if (!M) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for d2c of order %zu", n);
    double *Lg = M + N * N;
    for (size_t i = 0; i < n; i++) {
      for (size_t j = 0; j < n; j++) M[i * N + j] = Ad[i * n + j];
      for (size_t k = 0; k < m; k++) M[i * N + n + k] = Bd[i * m + k];
    }
    for (size_t k = 0; k < m; k++) M[(n + k) * N + n + k] = 1;
    st = flapdyn_logm(N, M, Lg, err);
    if (!st) {
      for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < n; j++) A[i * n + j] = Lg[i * N + j] / dt;
        for (size_t k = 0; k < m; k++) B[i * m + k] = Lg[i * N + n + k] / dt;
      }
      if (p) memcpy(C, Cd, sizeof(double) * p * n);
      if (p && m) memcpy(D, Dd, sizeof(double) * p * m);
    }
    free(M);
    return st;
  }
  double T = tustin_T(dt, prewarp);
  double *F = malloc(sizeof(double) * (n * n + n * p));
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!F || !ipiv) {
    free(F);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for d2c of order %zu", n);
  }
  double *Ct = F + n * n;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      F[i * n + j] = Ad[i * n + j] + (i == j);
      A[i * n + j] = Ad[i * n + j] - (i == j);
    }
  if (lu(n, F, ipiv) != 0) {
    free(F);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ESING, "tustin: Ad + I is singular (a discrete pole at z = -1)");
  }
  lusolve(n, n, F, ipiv, 'N', A); /* (Ad + I)^-1 (Ad - I): they commute */
  for (size_t i = 0; i < n * n; i++) A[i] *= 2 / T;
  for (size_t i = 0; i < n * m; i++) B[i] = Bd[i] * 2 / T;
  lusolve(n, m, F, ipiv, 'N', B);
  transpose(p, n, Cd, Ct);
  lusolve(n, p, F, ipiv, 'T', Ct);
  transpose(n, p, Ct, C);
  for (size_t i = 0; i < p * n; i++) C[i] *= 2;
  for (size_t i = 0; i < p; i++)
    for (size_t k = 0; k < m; k++) {
      double s = 0;
      for (size_t l = 0; l < n; l++) s += C[i * n + l] * Bd[l * m + k];
      D[i * m + k] = Dd[i * m + k] - 0.5 * s;
    }
  free(F);
  free(ipiv);
  return FLAPDYN_OK;
}

/* ||A'XA - X + C||_F / || |A'||X||A| + |X| + |C| ||_F; W: 2 n*n scratch */
static double stein_res(size_t n, const double *A, const double *X, const double *C, double *R,
                        double *W) {
  double nr = 0, nd = 0;
  for (int pass = 0; pass < 2; pass++) {
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t k = 0; k < n; k++)
          s += pass ? fabs(X[i * n + k]) * fabs(A[k * n + j]) : X[i * n + k] * A[k * n + j];
        W[i * n + j] = s; /* X A */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t k = 0; k < n; k++) s += (pass ? fabs(A[k * n + i]) : A[k * n + i]) * W[k * n + j];
        if (pass) {
          double d = s + fabs(X[i * n + j]) + fabs(C[i * n + j]);
          nd += d * d;
        } else {
          R[i * n + j] = s - X[i * n + j] + C[i * n + j];
          nr += R[i * n + j] * R[i * n + j];
        }
      }
  }
  return nd > 0 ? sqrt(nr / nd) : sqrt(nr);
}

int flapdyn_dlyap(size_t n, const double *A, const double *C, double *X, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "matrix order is %zu, expected 1..%d", n, FLAPDYN_DTIME_MAXN);
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (!st) st = flapdyn_check_finite("C", n, n, C, err);
  if (st) return st;
  size_t nn = n * n;
  double *w = malloc(sizeof(double) * 7 * nn);
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!w || !ipiv) {
    free(w);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Stein equation of order %zu", n);
  }
  double *F = w, *Ac = F + nn, *Cc = Ac + nn, *V = Cc + nn, *R = V + nn, *W = R + nn, *dX = W + nn;
  for (size_t i = 0; i < nn; i++) {
    int d = i % (n + 1) == 0;
    F[i] = A[i] + d;
    Ac[i] = A[i] - d;
  }
  if (lu(n, F, ipiv) != 0) {
    st = flapdyn_fail(err, FLAPDYN_ESING, "Stein equation: A has the eigenvalue -1 (A + I singular)");
    goto done;
  }
  lusolve(n, n, F, ipiv, 'N', Ac);
  /* up to 3 passes: X, then corrections from the residual (the equation is linear) */
  memcpy(R, C, sizeof(double) * nn);
  memset(X, 0, sizeof(double) * nn);
  double res = INFINITY;
  for (int pass = 0; pass < 3; pass++) {
    /* Cc = 2 F^-T R F^-1 */
    memcpy(V, R, sizeof(double) * nn);
    lusolve(n, n, F, ipiv, 'T', V); /* F^-T R */
    transpose(n, n, V, Cc);
    lusolve(n, n, F, ipiv, 'T', Cc); /* F^-T (F^-T R)' = (F^-T R F^-1)' */
    for (size_t i = 0; i < n; i++)
      for (size_t j = i; j < n; j++) Cc[i * n + j] = Cc[j * n + i] = Cc[i * n + j] + Cc[j * n + i];
    flapdyn_err e2;
    int s2 = flapdyn_lyap(n, Ac, Cc, dX, &e2);
    if (s2) {
      if (pass == 0) {
        st = s2 == FLAPDYN_ESING
               ? flapdyn_fail(err, FLAPDYN_ESING,
                              "Stein equation: A has eigenvalues with lambda_i lambda_j = 1 (no "
                              "unique solution)")
               : flapdyn_fail(err, s2, "Stein equation: %s", e2.msg);
        goto done;
      }
      break;
    }
    for (size_t i = 0; i < nn; i++) V[i] = X[i] + dX[i];
    double r2 = stein_res(n, A, V, C, R, W);
    if (!(r2 < res)) break;
    memcpy(X, V, sizeof(double) * nn);
    res = r2;
    if (res <= 4 * DBL_EPSILON) break;
  }
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) X[i * n + j] = X[j * n + i] = 0.5 * (X[i * n + j] + X[j * n + i]);
done:
  free(w);
  free(ipiv);
  return st;
}

/* The DARE residual of P in the user's coordinates, evaluated in long
   double as the equation is stated:
     Res = A'PA - P - (A'PB) S^-1 (B'PA) + Q,  S = R + B'PB
   (S^-1 applied by a long double Cholesky factor), stored rounded to
   double and symmetrised; K = -S^-1 B'PA rounded once.  Returns the
   normwise backward error ||Res||_F / (||A'PA||_F + ||P||_F + ||G||_F +
   ||Q||_F), G the middle term (0/0 = 0), or INFINITY (*ok = 0) if S is not
   positive definite; *rj the same in the Joseph form (below), which steers
   the Newton steps and the choice between pencil scalings.  Double evaluation would bury the residual under its
   own rounding error when the terms cancel (large P, graded models).
   wl: 2 n*n + 3 n*m + m*m long doubles. */
static double dare_res_ld(size_t n, size_t m, const double *A, const double *B, const double *Q,
                          const double *R, const double *P, long double *wl, double *Res, double *ResJ,
                          double *K, double *rj, int *ok) {
  long double *PA = wl, *T1 = PA + n * n, *PB = T1 + n * n, *BPA = PB + n * m, *Y = BPA + n * m;
  long double *S = Y + n * m;
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)P[i * n + q] * A[q * n + j];
      PA[i * n + j] = s;
    }
    for (size_t k = 0; k < m; k++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)P[i * n + q] * B[q * m + k];
      PB[i * m + k] = s;
    }
  }
  for (size_t k = 0; k < m; k++) {
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)B[q * m + k] * PA[q * n + j];
      BPA[k * n + j] = s;
    }
    for (size_t l = 0; l < m; l++) {
      long double s = R[k * m + l];
      for (size_t q = 0; q < n; q++) s += (long double)B[q * m + k] * PB[q * m + l];
      S[k * m + l] = s;
    }
  }
  /* Cholesky S = L L' in place (lower), symmetrised first */
  for (size_t k = 0; k < m; k++)
    for (size_t l = 0; l < k; l++) S[k * m + l] = S[l * m + k] = 0.5L * (S[k * m + l] + S[l * m + k]);
  *ok = 1;
  for (size_t j = 0; j < m; j++) {
    long double d = S[j * m + j];
    for (size_t q = 0; q < j; q++) d -= S[j * m + q] * S[j * m + q];
    if (!(d > 0)) {
      *ok = 0;
      return INFINITY;
    }
    S[j * m + j] = sqrtl(d);
    for (size_t i = j + 1; i < m; i++) {
      long double s = S[i * m + j];
      for (size_t q = 0; q < j; q++) s -= S[i * m + q] * S[j * m + q];
      S[i * m + j] = s / S[j * m + j];
    }
  }
  /* Y = S^-1 BPA column by column */
  memcpy(Y, BPA, sizeof(long double) * m * n);
  flapdyn_mat_cholsolve_ld(m, n, S, Y);
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)A[q * n + i] * PA[q * n + j];
      T1[i * n + j] = s; /* A'PA */
    }
  long double n1 = 0, np = 0, ng = 0, nq = 0, nr = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double g = 0;
      for (size_t k = 0; k < m; k++) g += BPA[k * n + i] * Y[k * n + j];
      long double r = T1[i * n + j] - P[i * n + j] - g + Q[i * n + j];
      Res[i * n + j] = (double)r;
      n1 += T1[i * n + j] * T1[i * n + j];
      np += (long double)P[i * n + j] * P[i * n + j];
      ng += g * g;
      nq += (long double)Q[i * n + j] * Q[i * n + j];
      nr += r * r;
    }
  long double den = sqrtl(n1) + sqrtl(np) + sqrtl(ng) + sqrtl(nq);
  double rs = den > 0 ? (double)(sqrtl(nr) / den) : (double)sqrtl(nr);
  /* the Joseph form Res = Ak'P Ak + K'RK - P + Q, Ak = A + BK, K = -Y: the
     same matrix in exact arithmetic, stationary in K, and free of the
     cancellation of A'PA against G when both are huge (|A| >> 1): its
     terms are the size of P.  ResJ is Res in this form.  PA <- Ak,
     T1 <- P Ak, PB <- R K (m x n in BPA's place: BPA is no longer used) */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = A[i * n + j];
      for (size_t k = 0; k < m; k++) s -= (long double)B[i * m + k] * Y[k * n + j];
      PA[i * n + j] = s;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)P[i * n + q] * PA[q * n + j];
      T1[i * n + j] = s;
    }
  for (size_t k = 0; k < m; k++)
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t l = 0; l < m; l++) s -= (long double)R[k * m + l] * Y[l * n + j];
      BPA[k * n + j] = s; /* R K */
    }
  long double nj = 0, na = 0, nk = 0;
  nr = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double a = 0, k2 = 0;
      for (size_t q = 0; q < n; q++) a += PA[q * n + i] * T1[q * n + j];
      for (size_t k = 0; k < m; k++) k2 -= Y[k * n + i] * BPA[k * n + j];
      long double r = a + k2 - P[i * n + j] + Q[i * n + j];
      ResJ[i * n + j] = (double)r;
      na += a * a;
      nk += k2 * k2;
      nr += r * r;
    }
  nj = sqrtl(na) + sqrtl(nk) + sqrtl(np) + sqrtl(nq);
  *rj = nj > 0 ? (double)(sqrtl(nr) / nj) : (double)sqrtl(nr);
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) {
      Res[i * n + j] = Res[j * n + i] = 0.5 * (Res[i * n + j] + Res[j * n + i]);
      ResJ[i * n + j] = ResJ[j * n + i] = 0.5 * (ResJ[i * n + j] + ResJ[j * n + i]);
    }
  for (size_t i = 0; i < m * n; i++) K[i] = -(double)Y[i];
  return rs;
}

/* The Stein equation Ab' X Ab - X + C = 0 of a small order (n <= 16) by
   its Kronecker form, (Ab' (x) Ab' - I) vec X = -vec C, LU with partial
   pivoting (dgesv): backward stable in the n^2 unknowns, where the Cayley
   transform of flapdyn_dlyap loses accuracy on strongly non-normal closed
   loops (graded models).  0, or the LAPACK info (singular). */
#define DARE_KRON_MAXN 16
static lapack_int stein_kron(size_t n, const double *Ab, const double *C, double *X, double *M,
                             lapack_int *ipiv) {
  size_t N = n * n;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++)
      for (size_t k = 0; k < n; k++)
        for (size_t l = 0; l < n; l++)
          M[(i * n + j) * N + k * n + l] = Ab[k * n + i] * Ab[l * n + j] - (i == k && j == l);
  for (size_t i = 0; i < N; i++) X[i] = -C[i];
  return LAPACKE_dgesv(LAPACK_ROW_MAJOR, (lapack_int)N, 1, M, (lapack_int)N, ipiv, X, 1);
}

/* DARE work space: the residual's long doubles, the current iterate (P,
   K, its residuals in both forms and their sizes) and the Newton arrays */
typedef struct dare_ws {
  size_t n, m;
  const double *A, *B, *Q, *R;
  long double *wl;
  double *P, *K, *Res, *ResJ, rs, rj;
  double *Ak, *Pn, *Kn, *Rn, *RnJ, *t, *D;
  double *M;        /* n^4 (Kronecker Stein form) when n <= DARE_KRON_MAXN, else NULL */
  lapack_int *ipiv; /* n^2 */
} dare_ws;

/* the residuals of w->P (and K); 0 if S = R + B'PB is not positive definite */
static int dare_eval(dare_ws *w) {
  int ok = 1;
  w->rs = dare_res_ld(w->n, w->m, w->A, w->B, w->Q, w->R, w->P, w->wl, w->Res, w->ResJ, w->K, &w->rj, &ok);
  return ok && isfinite(w->rs) && isfinite(w->rj);
}

/* Pn = P + t D, its residuals into Rn, RnJ, Kn; 0 if S is not positive definite */
static int dare_try(dare_ws *w, double t, double *rs, double *rj) {
  size_t n = w->n, nn = n * n;
  for (size_t i = 0; i < nn; i++) w->Pn[i] = w->P[i] + t * w->D[i];
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++)
      w->Pn[i * n + j] = w->Pn[j * n + i] = 0.5 * (w->Pn[i * n + j] + w->Pn[j * n + i]);
  int ok = 1;
  *rs = dare_res_ld(n, w->m, w->A, w->B, w->Q, w->R, w->Pn, w->wl, w->Rn, w->RnJ, w->Kn, rj, &ok);
  return ok && isfinite(*rs) && isfinite(*rj);
}

/* Up to `steps` Newton (Hewer) steps as defect correction on the original
   equation: (A + BK)' D (A + BK) - D + Res(P) = 0, then P += t D with a
   line search: t = 1 when it halves the residual, else the best of t in
   {1, 1.5, 0.75, 0.5, 0.25, 0.125, 1/16} (ill-conditioned equations, where
   the full step overshoots; cf. Benner & Byers 1998 for the CARE).  A step
   is kept only if it reduces the residual that steers: joseph = 0 the
   standard form (what is reported), joseph = 1 the Joseph form, whose
   evaluation error is the size of P rather than of A'PA (it corrects P
   where the standard form is already at its rounding level); a Joseph step
   also only if the standard backward error stays below max(rs_cap, its
   current value). */
static void dare_newton(dare_ws *w, int steps, int joseph, double rs_cap) {
  static const double ts[] = {1, 1.5, 0.75, 0.5, 0.25, 0.125, 0.0625};
  size_t n = w->n, m = w->m, nn = n * n;
  for (int it = 0; it < steps; it++) {
    /* in the coordinates that balance Ak = A + BK (graded closed loops):
       Ak = T Ab T^-1, Ab' X Ab - X + T Res T = 0, D = T^-1 X T^-1 */
    const double *Res = joseph ? w->ResJ : w->Res;
    flapdyn_mat_mul(n, m, n, w->B, w->K, w->Ak);
    for (size_t i = 0; i < nn; i++) w->Ak[i] += w->A[i];
    balance_scale(n, w->Ak, w->Pn, w->t);
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        w->Ak[i * n + j] *= w->t[j] / w->t[i];
        w->Rn[i * n + j] = Res[i * n + j] * w->t[i] * w->t[j];
      }
    flapdyn_err e2;
    if (w->M ? stein_kron(n, w->Ak, w->Rn, w->D, w->M, w->ipiv) != 0
             : flapdyn_dlyap(n, w->Ak, w->Rn, w->D, &e2) != FLAPDYN_OK)
      break;
    for (size_t i = 0; i < nn; i++) w->D[i] /= w->t[i / n] * w->t[i % n];
    double cur = joseph ? w->rj : w->rs, bt = 0, bv = cur, rs, rj;
    size_t last = 0;
    for (size_t k = 0; k < sizeof ts / sizeof ts[0]; k++) {
      last = k + 1;
      if (!dare_try(w, ts[k], &rs, &rj)) continue;
      double v = joseph ? rj : rs;
      if (joseph && !(rs <= fmax(rs_cap, w->rs))) continue;
      if (v < bv) bv = v, bt = ts[k];
      if (k == 0 && v <= 0.5 * cur) break;
    }
    if (bt == 0) break;
    if (ts[last - 1] != bt && !dare_try(w, bt, &rs, &rj)) break;
    memcpy(w->P, w->Pn, sizeof(double) * nn);
    memcpy(w->Res, w->Rn, sizeof(double) * nn);
    memcpy(w->ResJ, w->RnJ, sizeof(double) * nn);
    memcpy(w->K, w->Kn, sizeof(double) * m * n);
    w->rs = rs, w->rj = rj;
  }
}

/* spectral radius of A + B K (wr, wi: the eigenvalues, sorted); -1 if the
   eigenvalue routine fails */
static double dare_rho(size_t n, size_t m, const double *A, const double *B, const double *K,
                       double *Ak, double *wr, double *wi) {
  flapdyn_mat_mul(n, m, n, B, K, Ak);
  for (size_t i = 0; i < n * n; i++) Ak[i] += A[i];
  flapdyn_err e2;
  if (flapdyn_eig(n, Ak, wr, wi, NULL, NULL, &e2) != FLAPDYN_OK) return -1;
  double rmax = 0;
  for (size_t i = 0; i < n; i++) rmax = fmax(rmax, hypot(wr[i], wi[i]));
  return rmax;
}

/* The extended symplectic pencil of (A, B, Q / beta, R / beta), scaled by
   the diagonal D (powers of 2, exact): H <- D H D^-1, J <- D J D^-1, and
   its solution X = U21 U11^-1 mapped back to P = beta T^-1 X T^-1.
   scaling 0: dgebal on |H| + |J| without the diagonal gives d; the states
   get its symplectic part, D = diag(1/t, t, d_inputs) with t_i =
   2^-round((log2 d_{n+i} - log2 d_i) / 2) (Benner 1997; scipy's
   solve_discrete_are balances so); scaling 1: t = D of dgebal on A, states
   only; scaling 2: none.  beta = 4^round(log4 sqrt(||Q~|| / (||B~||^2 /
   ||R||))) in the scaled coordinates.  Hx, Jx, Ws: N3 x N3, t: n, dsc: N3. */
static int dare_pencil(size_t n, size_t m, const double *A, const double *B, const double *Q,
                       const double *R, int scaling, double *Hx, double *Jx, double *Ws, double *t,
                       double *dsc, double *P, flapdyn_err *err) {
  size_t N2 = 2 * n, N3 = N2 + m;
  memset(Hx, 0, sizeof(double) * N3 * N3);
  memset(Jx, 0, sizeof(double) * N3 * N3);
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) {
      Hx[i * N3 + j] = A[i * n + j];
      Hx[(n + i) * N3 + j] = -Q[i * n + j];
      Jx[(n + i) * N3 + n + j] = A[j * n + i];
    }
    Hx[(n + i) * N3 + n + i] = 1;
    Jx[i * N3 + i] = 1;
    for (size_t k = 0; k < m; k++) {
      Hx[i * N3 + N2 + k] = B[i * m + k];
      Jx[(N2 + k) * N3 + n + i] = -B[i * m + k];
    }
  }
  for (size_t k = 0; k < m; k++)
    for (size_t l = 0; l < m; l++) Hx[(N2 + k) * N3 + N2 + l] = R[k * m + l];
  for (size_t i = 0; i < N3; i++) dsc[i] = 1;
  if (scaling == 0) {
    for (size_t i = 0; i < N3; i++)
      for (size_t j = 0; j < N3; j++) Ws[i * N3 + j] = i == j ? 0 : fabs(Hx[i * N3 + j]) + fabs(Jx[i * N3 + j]);
    lapack_int ilo, ihi;
    if (LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', (lapack_int)N3, Ws, (lapack_int)N3, &ilo, &ihi, dsc) != 0)
      for (size_t i = 0; i < N3; i++) dsc[i] = 1;
    for (size_t i = 0; i < N3; i++)
      if (!(dsc[i] > 0) || !isfinite(dsc[i])) dsc[i] = 1;
    for (size_t i = 0; i < n; i++) t[i] = ldexp(1.0, -(int)lround(0.5 * (log2(dsc[n + i]) - log2(dsc[i]))));
  } else if (scaling == 1) {
    balance_scale(n, A, Ws, t); /* x = t x~, A~ = T^-1 A T balanced */
  } else {
    for (size_t i = 0; i < n; i++) t[i] = 1;
  }
  /* D = diag(1/t, t, d_inputs): A~ = T^-1 A T, P = T^-1 X T^-1 */
  for (size_t i = 0; i < n; i++) {
    dsc[i] = 1 / t[i];
    dsc[n + i] = t[i];
  }
  for (size_t k = 0; k < m; k++) dsc[N2 + k] = scaling == 0 ? 1 / dsc[N2 + k] : 1;
  for (size_t i = 0; i < N3; i++)
    for (size_t j = 0; j < N3; j++) {
      Hx[i * N3 + j] *= dsc[i] / dsc[j];
      Jx[i * N3 + j] *= dsc[i] / dsc[j];
    }
  /* beta from the scaled blocks: Q~ = Hx rows n.., cols ..n; B~ cols 2n.. */
  double beta = 1.0, nB = 0, nQ = 0, nR = 0;
  for (size_t i = 0; i < n; i++) {
    for (size_t k = 0; k < m; k++) nB += Hx[i * N3 + N2 + k] * Hx[i * N3 + N2 + k];
    for (size_t j = 0; j < n; j++) nQ += Hx[(n + i) * N3 + j] * Hx[(n + i) * N3 + j];
  }
  for (size_t k = 0; k < m; k++)
    for (size_t l = 0; l < m; l++) nR += Hx[(N2 + k) * N3 + N2 + l] * Hx[(N2 + k) * N3 + N2 + l];
  nQ = sqrt(nQ), nR = sqrt(nR);
  if (nB > 0 && nQ > 0 && nR > 0) beta = ldexp(1.0, 2 * (int)lround(0.125 * (log2(nQ) - log2(nB / nR))));
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) Hx[(n + i) * N3 + j] /= beta;
  for (size_t k = 0; k < m; k++)
    for (size_t l = 0; l < m; l++) Hx[(N2 + k) * N3 + N2 + l] /= beta;
  int st = flapdyn_riccati_subspace(n, m, Hx, Jx, 1, Ws, err);
  if (st) return st;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) P[i * n + j] = Ws[i * n + j] * beta / (t[i] * t[j]);
  return FLAPDYN_OK;
}

/* Hewer's iteration from a stabilising gain (Hewer 1971, IEEE TAC 16):
   the fallback when no scaling of the pencil gives a stabilising P, which
   happens when closed-loop eigenvalues lie so close to the unit circle
   (within about the pencil's eigenvalue error) that the pencil's pair z,
   1/z cannot be told apart by the ordered QZ.  K0 is the gain of the DARE
   of (A / rho, B / rho), rho = 1 - 2^-20: its closed loop A + B K0 has every
   eigenvalue inside |z| < rho, far enough from the circle to be ordered.
   P1 solves the Stein equation (A + B K0)' P1 (A + B K0) - P1 + Q + K0' R K0
   = 0 (the cost of K0); from there each Newton step is Hewer's step, whose
   gains stay stabilising while P decreases monotonically to the stabilising
   solution.  As, Bs: n x n and n x m work.  1 if w->P (K, residuals) holds
   the result, 0 if a step failed. */
static int dare_hewer(dare_ws *w, int steps, double target, double *Hx, double *Jx, double *Ws,
                      double *t, double *dsc, double *As, double *Bs) {
  size_t n = w->n, m = w->m, nn = n * n;
  const double rho = 1 - ldexp(1.0, -20);
  const double *A = w->A, *B = w->B;
  for (size_t i = 0; i < nn; i++) As[i] = A[i] / rho;
  for (size_t i = 0; i < n * m; i++) Bs[i] = B[i] / rho;
  flapdyn_err e1;
  if (dare_pencil(n, m, As, Bs, w->Q, w->R, 0, Hx, Jx, Ws, t, dsc, w->P, &e1) != FLAPDYN_OK) return 0;
  w->A = As, w->B = Bs;
  int ok = dare_eval(w); /* w->K: the shifted problem's gain K0 */
  w->A = A, w->B = B;
  if (!ok) return 0;
  /* Ak = A + B K0; C = Q + K0' R K0 (in Rn) */
  flapdyn_mat_mul(n, m, n, B, w->K, w->Ak);
  for (size_t i = 0; i < nn; i++) w->Ak[i] += A[i];
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = w->Q[i * n + j];
      for (size_t k = 0; k < m; k++)
        for (size_t l = 0; l < m; l++) s += w->K[k * n + i] * w->R[k * m + l] * w->K[l * n + j];
      w->Rn[i * n + j] = s;
    }
  flapdyn_err e2;
  if (w->M ? stein_kron(n, w->Ak, w->Rn, w->D, w->M, w->ipiv) != 0
           : flapdyn_dlyap(n, w->Ak, w->Rn, w->D, &e2) != FLAPDYN_OK)
    return 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) w->P[i * n + j] = 0.5 * (w->D[i * n + j] + w->D[j * n + i]);
  if (!dare_eval(w)) return 0;
  dare_newton(w, steps, 0, 0);
  dare_newton(w, steps, 1, target);
  return 1;
}

int flapdyn_dare(size_t n, size_t m, const double *A, const double *B, const double *Q,
                 const double *R, int refine, double *P, double *K, double *wr, double *wi,
                 double *resid, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN || m == 0 || m > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "%zu states and %zu inputs, expected 1..%d each", n, m,
                        FLAPDYN_DTIME_MAXN);
  int st = flapdyn_riccati_check(n, m, A, B, Q, R, err);
  if (st) return st;
  size_t N3 = 2 * n + m, nn = n * n;
  size_t need = 3 * N3 * N3 + N3 + 2 * n + 10 * nn + 3 * m * n;
  double *w = malloc(sizeof(double) * need);
  long double *wl = malloc(sizeof(long double) * (2 * nn + 3 * n * m + m * m));
  int kron = n <= DARE_KRON_MAXN;
  double *M = kron ? malloc(sizeof(double) * nn * nn) : NULL;
  lapack_int *kp = kron ? malloc(sizeof(lapack_int) * nn) : NULL;
  if (!w || !wl || (kron && (!M || !kp))) {
    free(w);
    free(wl);
    free(M);
    free(kp);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  }
  double *Hx = w, *Jx = Hx + N3 * N3, *Ws = Jx + N3 * N3, *dsc = Ws + N3 * N3, *t = dsc + N3;
  double *Pt = t + n, *Kt = Pt + nn, *Z = Kt + m * n;
  dare_ws ws = {n, m, A, B, Q, R, wl, Pt, Kt, Z, Z + nn, 0, 0,
                Z + 2 * nn, Z + 3 * nn, Z + 4 * nn, Z + 4 * nn + m * n, Z + 5 * nn + m * n,
                Z + 6 * nn + m * n, Z + 6 * nn + m * n + n, M, kp};
  /* R positive definite (the pencil's solution needs it) */
  memcpy(Ws, R, sizeof(double) * m * m);
  if (LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'L', (lapack_int)m, Ws, (lapack_int)m) != 0) {
    st = flapdyn_fail(err, FLAPDYN_EINVAL, "R is not positive definite, expected a symmetric positive definite R");
    goto done;
  }
  /* Each scaling of the pencil in turn (see dare_pencil), each solution
     refined by Newton steps with the residual in long double; the first
     stabilising one with a backward error of at most 1e3 n eps is taken,
     else the stabilising one with the smallest. */
  const double target = 1e3 * (double)n * DBL_EPSILON;
  double best = INFINITY;
  int have = 0;
  flapdyn_err e0;
  int st0 = FLAPDYN_ENOCONV;
  e0.msg[0] = 0;
  for (int sc = 0; sc < 3 && !(have && best <= target); sc++) {
    flapdyn_err e1;
    int s1 = dare_pencil(n, m, A, B, Q, R, sc, Hx, Jx, Ws, t, dsc, Pt, &e1);
    if (s1) {
      if (sc == 0) st0 = s1, e0 = e1;
      if (s1 == FLAPDYN_ENOMEM) {
        st = flapdyn_fail(err, s1, "%s", e1.msg);
        goto done;
      }
      continue;
    }
    if (!dare_eval(&ws)) continue;
    dare_newton(&ws, refine, 0, 0);
    dare_newton(&ws, refine, 1, target);
    double r = ws.rs;
    double rho = dare_rho(n, m, A, B, Kt, ws.Ak, wr, wi);
    if (!(rho >= 0 && rho < 1)) {
      if (sc == 0 && st0 == FLAPDYN_ENOCONV && !e0.msg[0])
        flapdyn_fail(&e0, FLAPDYN_ENOCONV,
                     "no stabilising Riccati solution found (closed-loop eigenvalue of modulus %g, "
                     "relative residual %.3g): (A, B) may not be stabilisable or (A, Q) not detectable",
                     rho, r);
      continue;
    }
    if (!have || r < best) {
      memcpy(P, Pt, sizeof(double) * nn);
      memcpy(K, Kt, sizeof(double) * m * n);
      best = r;
      *resid = r;
      have = 1;
    }
  }
  if (!have && st0 == FLAPDYN_ENOCONV) {
    /* closed-loop eigenvalues too near the unit circle for the pencil */
    double *As = Z + 6 * nn + m * n + n + nn, *Bs = As + nn;
    if (dare_hewer(&ws, 64 + refine, target, Hx, Jx, Ws, t, dsc, As, Bs)) {
      double rho = dare_rho(n, m, A, B, Kt, ws.Ak, wr, wi);
      if (rho >= 0 && rho < 1) {
        memcpy(P, Pt, sizeof(double) * nn);
        memcpy(K, Kt, sizeof(double) * m * n);
        *resid = ws.rs;
        have = 1;
      }
    }
  }
  if (!have) {
    st = flapdyn_fail(err, st0, "%s", e0.msg[0] ? e0.msg : "no stabilising Riccati solution found");
    goto done;
  }
  (void)dare_rho(n, m, A, B, K, ws.Ak, wr, wi);
  if (!(*resid <= FLAPDYN_DARE_RESID_TOL))
    st = flapdyn_fail(err, FLAPDYN_ENOCONV,
                      "Riccati solution inaccurate: relative residual %.3g, expected <= %g (the "
                      "problem is too ill-conditioned)", *resid, FLAPDYN_DARE_RESID_TOL);
done:
  free(w);
  free(wl);
  free(M);
  free(kp);
  return st;
}

int flapdyn_dcstate(size_t n, size_t m, const double *A, const double *B, int discrete, double *X,
                    flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN || m == 0 || m > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "%zu states and %zu inputs, expected 1..%d each", n, m,
                        FLAPDYN_DTIME_MAXN);
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (!st) st = flapdyn_check_finite("B", n, m, B, err);
  if (st) return st;
  double *F = malloc(sizeof(double) * n * n);
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!F || !ipiv) {
    free(F);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a system of order %zu", n);
  }
  for (size_t i = 0; i < n * n; i++) F[i] = discrete ? (i % (n + 1) == 0) - A[i] : -A[i];
  memcpy(X, B, sizeof(double) * n * m);
  double anorm = norm1(n, F), rcond = 0;
  lapack_int info = lu(n, F, ipiv);
  if (info == 0) LAPACKE_dgecon(LAPACK_ROW_MAJOR, '1', (lapack_int)n, F, (lapack_int)n, anorm, &rcond);
  if (info != 0 || !(rcond > 1e-14)) {
    free(F);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ESING,
                        "no steady state: the system has a pole at %s (reciprocal condition %.3g)",
                        discrete ? "z = 1" : "s = 0", rcond);
  }
  lusolve(n, m, F, ipiv, 'N', X);
  free(F);
  free(ipiv);
  return FLAPDYN_OK;
}

int flapdyn_dlsim(size_t n, size_t m, const double *A, const double *B, const double *x0,
                  size_t nt, const double *U, double *X, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN || nt == 0)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "%zu states and %zu samples, expected 1..%d states and at least 1 sample",
                        n, nt, FLAPDYN_DTIME_MAXN);
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (!st && m && U) st = flapdyn_check_finite("B", n, m, B, err);
  if (!st && m && U) st = flapdyn_check_finite("U", nt, m, U, err);
  if (!st && x0) st = flapdyn_check_finite("x0", 1, n, x0, err);
  if (st) return st;
  for (size_t i = 0; i < n; i++) X[i] = x0 ? x0[i] : 0;
  for (size_t k = 0; k + 1 < nt; k++) {
    const double *x = X + k * n;
    double *y = X + (k + 1) * n;
    for (size_t i = 0; i < n; i++) {
      double s = 0;
      for (size_t j = 0; j < n; j++) s += A[i * n + j] * x[j];
      if (m && U)
        for (size_t j = 0; j < m; j++) s += B[i * m + j] * U[k * m + j];
      if (!isfinite(s))
        return flapdyn_fail(err, FLAPDYN_ENONFINITE, "discrete response overflows at sample %zu", k + 2);
      y[i] = s;
    }
  }
  return FLAPDYN_OK;
}

int flapdyn_gram(size_t n, size_t k, const double *A, const double *BC, int obs, int discrete,
                 double *W, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_DTIME_MAXN || k == 0 || k > FLAPDYN_DTIME_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "%zu states and %zu %s, expected 1..%d each", n, k,
                        obs ? "outputs" : "inputs", FLAPDYN_DTIME_MAXN);
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (!st) st = flapdyn_check_finite(obs ? "C" : "B", obs ? k : n, obs ? n : k, BC, err);
  if (st) return st;
  size_t nn = n * n;
  double *w = malloc(sizeof(double) * (3 * nn + n));
  if (!w) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Gramian of order %zu", n);
  double *F = w, *Q = F + nn, *X = Q + nn, *d = X + nn;
  balance_scale(n, A, F, d);
  /* Ab = D^-1 A D; c: F = Ab', Q = D^-1 B B' D^-1; o: F = Ab, Q = D C'C D */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double ab = A[i * n + j] * d[j] / d[i];
      if (obs) F[i * n + j] = ab; else F[j * n + i] = ab;
      double q = 0;
      for (size_t l = 0; l < k; l++) q += obs ? BC[l * n + i] * BC[l * n + j] : BC[i * k + l] * BC[j * k + l];
      Q[i * n + j] = obs ? q * d[i] * d[j] : q / (d[i] * d[j]);
    }
  st = discrete ? flapdyn_dlyap(n, F, Q, X, err) : flapdyn_lyap(n, F, Q, X, err);
  if (!st)
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++)
        W[i * n + j] = obs ? X[i * n + j] / (d[i] * d[j]) : X[i * n + j] * d[i] * d[j];
  free(w);
  return st;
}
