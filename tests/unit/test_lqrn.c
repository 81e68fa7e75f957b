/* test_lqrn.c -- unit tests of flapdyn_lqrn.h (the LQR cross weight N).
   Reference values: the scalar closed forms (continuous: b^2 P^2 + 2 (b n -
   a r) P + n^2 - q r = 0; discrete a = 1.2, b = q = r = 1, n = 0.5: p^2 -
   0.24 p - 0.75 = 0), the boundary [Q N; N' R] singular (Q = N R^-1 N': P = 0
   when A - B R^-1 N' is stable), the defining equations with N evaluated
   here (in double, R^-1 and S^-1 by the explicit 2 x 2 inverse) on random
   weights [Q N; N' R] = G G', N = NULL against flapdyn_care/flapdyn_dare,
   the batch against single solves (1 and 2 threads), and every error path. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_dtime.h"
#include "flapdyn_lqrn.h"

static double urand(unsigned *s) {
  *s = *s * 1103515245u + 12345u;
  return ((*s >> 8) & 0xffffff) / 16777216.0 - 0.5;
}

static void test_scalar(void **st) {
  (void)st;
  double a = 1, b = 1, q = 1, r = 1, nn = 0.5, P, K, wr, wi, res;
  flapdyn_err err;
  /* P^2 - P - 3/4 = 0: P = 3/2, K = -(P + n) = -2 */
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a, &b, &q, &r, &nn, 4, &P, &K, &wr, &wi, &res, &err), 0);
  assert_true(fabs(P - 1.5) < 1e-15 && fabs(K + 2) < 1e-15 && fabs(wr + 1) < 1e-15);
  assert_true(res < 1e-15);
  /* a = -3, b = 2, q = 5, r = 0.5, n = 1: 4 P^2 + (4 + 3) P + 1 - 2.5 = 0 */
  double a2 = -3, b2 = 2, q2 = 5, r2 = 0.5, n2 = 1;
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a2, &b2, &q2, &r2, &n2, 4, &P, &K, &wr, &wi, &res, &err), 0);
  double Pr = (-7 + sqrt(49 + 24)) / 8;
  assert_true(fabs(P - Pr) < 1e-15 * Pr);
  assert_true(fabs(K + (b2 * Pr + n2) / r2) < 1e-14);
  /* boundary: q = n^2 / r, A - B R^-1 N' = 0.5: P = 2 (a - n) = 1 */
  double qb = 0.25;
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a, &b, &qb, &r, &nn, 4, &P, &K, &wr, &wi, &res, &err), 0);
  assert_true(fabs(P - 1) < 1e-15 && fabs(K + 1.5) < 1e-15);
  /* ... and with a - n < 0 (a = 0.25): P = 0, K = -n */
  double a3 = 0.25;
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a3, &b, &qb, &r, &nn, 4, &P, &K, &wr, &wi, &res, &err), 0);
  assert_true(fabs(P) < 1e-15 && fabs(K + 0.5) < 1e-15);
  /* discrete: a = 1.2, b = q = r = 1, n = 0.5 */
  double ad = 1.2;
  assert_int_equal(flapdyn_lqrn_dare(1, 1, &ad, &b, &q, &r, &nn, 8, &P, &K, &wr, &wi, &res, &err), 0);
  double pd = (0.24 + sqrt(0.24 * 0.24 + 3)) / 2;
  assert_true(fabs(P - pd) < 1e-15 * pd);
  assert_true(fabs(K + (1.2 * pd + 0.5) / (1 + pd)) < 1e-15);
  assert_true(fabs(wr - (1.2 + K)) < 1e-15);
}

/* random weights: [Q N; N' R] = G G' + 1e-3 I, (n + 2) square */
static void weights(size_t n, unsigned *s, double *Q, double *R, double *N) {
  size_t k = n + 2;
  double G[64], M[64];
  for (size_t i = 0; i < k * k; i++) G[i] = urand(s);
  for (size_t i = 0; i < k; i++)
    for (size_t j = 0; j < k; j++) {
      double v = i == j ? 1e-3 : 0;
      for (size_t l = 0; l < k; l++) v += G[i * k + l] * G[j * k + l];
      M[i * k + j] = v;
    }
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) Q[i * n + j] = M[i * k + j];
    for (size_t j = 0; j < 2; j++) N[i * 2 + j] = M[i * k + n + j];
  }
  for (size_t i = 0; i < 2; i++)
    for (size_t j = 0; j < 2; j++) R[i * 2 + j] = M[(n + i) * k + n + j];
}

static void inv2(const double *S, double *Si) {
  double d = S[0] * S[3] - S[1] * S[2];
  Si[0] = S[3] / d, Si[1] = -S[1] / d, Si[2] = -S[2] / d, Si[3] = S[0] / d;
}

static void test_random(void **st) {
  (void)st;
  unsigned s = 14;
  for (int trial = 0; trial < 20; trial++) {
    size_t n = 2 + (size_t)trial % 5, m = 2;
    double A[36], B[12], Q[36], R[4], N[12], P[36], K[12], wr[6], wi[6], res, Ri[4];
    for (size_t i = 0; i < n * n; i++) A[i] = 2 * urand(&s);
    for (size_t i = 0; i < n * m; i++) B[i] = 2 * urand(&s);
    weights(n, &s, Q, R, N);
    inv2(R, Ri);
    flapdyn_err err;
    for (int disc = 0; disc < 2; disc++) {
      int rc = disc ? flapdyn_lqrn_dare(n, m, A, B, Q, R, N, 8, P, K, wr, wi, &res, &err)
                    : flapdyn_lqrn_care(n, m, A, B, Q, R, N, 4, P, K, wr, wi, &res, &err);
      assert_int_equal(rc, 0);
      assert_true(res <= 1e3 * (double)n * 2.3e-16);
      for (size_t i = 0; i < n; i++) assert_true(disc ? hypot(wr[i], wi[i]) < 1 : wr[i] < 0);
      /* the equation with N, here in double */
      double PB[12], PA[36], V[12], Y[12], S2[4], Si[4];
      for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < m; k++) {
          double v = 0;
          for (size_t q = 0; q < n; q++) v += P[i * n + q] * B[q * m + k];
          PB[i * m + k] = v;
        }
        for (size_t j = 0; j < n; j++) {
          double v = 0;
          for (size_t q = 0; q < n; q++) v += P[i * n + q] * A[q * n + j];
          PA[i * n + j] = v;
        }
      }
      for (size_t k = 0; k < m; k++)
        for (size_t j = 0; j < n; j++) { /* V = B'P + N' or B'PA + N' */
          double v = N[j * m + k];
          for (size_t q = 0; q < n; q++) v += B[q * m + k] * (disc ? PA[q * n + j] : P[q * n + j]);
          V[k * n + j] = v;
        }
      if (disc) {
        for (size_t k = 0; k < m; k++)
          for (size_t l = 0; l < m; l++) {
            double v = R[k * m + l];
            for (size_t q = 0; q < n; q++) v += B[q * m + k] * PB[q * m + l];
            S2[k * m + l] = v;
          }
        inv2(S2, Si);
      } else
        memcpy(Si, Ri, sizeof Si);
      for (size_t k = 0; k < m; k++)
        for (size_t j = 0; j < n; j++) Y[k * n + j] = Si[k * m] * V[j] + Si[k * m + 1] * V[n + j];
      double nr = 0, n1 = 0, n2 = 0, ng = 0, nq = 0;
      for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
          double t1 = 0, t2 = 0, g = 0;
          for (size_t q = 0; q < n; q++) {
            t1 += disc ? A[q * n + i] * PA[q * n + j] : A[q * n + i] * P[q * n + j];
            t2 += disc ? 0 : P[i * n + q] * A[q * n + j];
          }
          if (disc) t2 = -P[i * n + j];
          for (size_t k = 0; k < m; k++) g += V[k * n + i] * Y[k * n + j];
          double r = t1 + t2 - g + Q[i * n + j];
          nr += r * r, n1 += t1 * t1, n2 += t2 * t2, ng += g * g, nq += Q[i * n + j] * Q[i * n + j];
        }
      /* K = -R^-1 (B'P + N') or -S^-1 (B'PA + N') */
      for (size_t k = 0; k < m * n; k++) assert_true(fabs(K[k] + Y[k]) <= 1e-12 * (1 + fabs(K[k])));
      assert_true(sqrt(nr) <= 1e-13 * (sqrt(n1) + sqrt(n2) + sqrt(ng) + sqrt(nq)));
    }
  }
}

static void test_no_n(void **st) {
  (void)st;
  double A[4] = {0, 1, 2, -1}, B[2] = {0, 1}, Q[4] = {2, 0.5, 0.5, 1}, R = 0.5;
  double P1[4], K1[2], w1[4], r1, P2[4], K2[2], w2[4], r2;
  flapdyn_err err;
  for (int disc = 0; disc < 2; disc++) {
    if (disc) {
      assert_int_equal(flapdyn_dare(2, 1, A, B, Q, &R, 8, P1, K1, w1, w1 + 2, &r1, &err), 0);
      assert_int_equal(flapdyn_lqrn_dare(2, 1, A, B, Q, &R, NULL, 8, P2, K2, w2, w2 + 2, &r2, &err), 0);
    } else {
      assert_int_equal(flapdyn_care(2, 1, A, B, Q, &R, 4, P1, K1, w1, w1 + 2, &r1, &err), 0);
      assert_int_equal(flapdyn_lqrn_care(2, 1, A, B, Q, &R, NULL, 4, P2, K2, w2, w2 + 2, &r2, &err), 0);
    }
    assert_memory_equal(P1, P2, sizeof P1);
    assert_memory_equal(K1, K2, sizeof K1);
    assert_true(r1 == r2);
  }
}

static void test_errors(void **st) {
  (void)st;
  double a = 1, b = 1, q = 1, r = 1, n = 1.5, P, K, wr, wi, res, bad = NAN, zero = 0, mr = -1;
  flapdyn_err err;
  /* q r - n^2 < 0: [Q N; N' R] indefinite */
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a, &b, &q, &r, &n, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "N is too large for Q and R"));
  assert_non_null(strstr(err.msg, "-1.25"));
  assert_int_equal(flapdyn_lqrn_dare(1, 1, &a, &b, &q, &r, &n, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "expected [Q N; N' R] positive semidefinite"));
  /* N not finite */
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a, &b, &q, &r, &bad, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "N"));
  /* R singular or negative */
  double h = 0.5;
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a, &b, &q, &zero, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "R is not positive definite"));
  assert_int_equal(flapdyn_lqrn_dare(1, 1, &a, &b, &q, &mr, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  /* sizes */
  assert_int_equal(flapdyn_lqrn_care(0, 1, &a, &b, &q, &r, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_lqrn_dare(1, 0, &a, &b, &q, &r, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  /* not stabilisable: b = 0, a = 2 (q - n^2 / r = 0.75 >= 0) */
  double a2 = 2;
  assert_int_equal(flapdyn_lqrn_care(1, 1, &a2, &zero, &q, &r, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_ENOCONV);
  assert_int_equal(flapdyn_lqrn_dare(1, 1, &a2, &zero, &q, &r, &h, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_ENOCONV);
}

/* the batch: items equal flapdyn_lqrn_care, 1 and 2 threads agree, nd =
   NULL gives flapdyn_care's items, the failing item is named */
static void test_batch(void **st) {
  (void)st;
  double A[4] = {0, 1, 2, -1}, B[2] = {0, 1};
  double qd[6] = {2, 1, 1, 1, 3, 2}, rd[3] = {0.5, 1, 2}, nd[6] = {0.3, -0.4, 0, 0, 1, 0.5};
  double K1[6], P1[12], r1[3], K2[6], P2[12], r2[3];
  flapdyn_err err;
  assert_int_equal(flapdyn_lqrn_care_batch(2, 1, A, B, 3, qd, rd, nd, 4, 1, K1, P1, r1, NULL, &err), 0);
  assert_int_equal(flapdyn_lqrn_care_batch(2, 1, A, B, 3, qd, rd, nd, 4, 2, K2, P2, r2, NULL, &err), 0);
  assert_memory_equal(K1, K2, sizeof K1);
  assert_memory_equal(P1, P2, sizeof P1);
  for (size_t k = 0; k < 3; k++) {
    double Q[4] = {qd[2 * k], 0, 0, qd[2 * k + 1]}, P[4], K[2], wr[2], wi[2], res;
    assert_int_equal(flapdyn_lqrn_care(2, 1, A, B, Q, rd + k, nd + 2 * k, 4, P, K, wr, wi, &res, &err), 0);
    assert_memory_equal(K, K1 + 2 * k, sizeof K);
    assert_memory_equal(P, P1 + 4 * k, sizeof P);
    assert_true(res == r1[k]);
  }
  /* item 3: scipy 1.10 solve_continuous_are(A, B, diag(3, 2), 2, s = [1; 0.5]) */
  assert_true(fabs(K1[4] + 3.870828693386973) < 1e-14 * 3.9);
  assert_true(fabs(P1[8] - 15.37467377179827) < 1e-14 * 15.4);
  assert_int_equal(flapdyn_lqrn_care_batch(2, 1, A, B, 3, qd, rd, NULL, 4, 2, K2, P2, r2, NULL, &err), 0);
  for (size_t k = 0; k < 3; k++) { /* no N: each item is flapdyn_care's */
    double Q[4] = {qd[2 * k], 0, 0, qd[2 * k + 1]}, P[4], K[2], wr[2], wi[2], res;
    assert_int_equal(flapdyn_care(2, 1, A, B, Q, rd + k, 4, P, K, wr, wi, &res, &err), 0);
    assert_memory_equal(K, K2 + 2 * k, sizeof K);
    assert_memory_equal(P, P2 + 4 * k, sizeof P);
    assert_true(res == r2[k]);
  }
  double bad[6] = {0.3, -0.4, 5, 5, 0, 0};
  assert_int_equal(flapdyn_lqrn_care_batch(2, 1, A, B, 3, qd, rd, bad, 4, 2, K1, P1, r1, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "item 2: N is too large"));
  bad[0] = NAN;
  assert_int_equal(flapdyn_lqrn_care_batch(2, 1, A, B, 3, qd, rd, bad, 4, 2, K1, P1, r1, NULL, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "N rows"));
}

/* xval seed 2 case 20 (dense, n = 4, m = 1, zoh at dt: ||Ad|| ~ 1e11, an
   open-loop eigenvalue 1.3e11, closed loop |z| 0.076 .. 3.7e-5; Q = R = I,
   N = C): the ordered QZ counted 3 eigenvalues inside the unit circle (a
   small one came out as alpha 2e-5, beta 0) and dlqr refused, where scipy
   1.10 solve_discrete_are(s = N) solves it.  Reference: Newton (Hewer)
   steps in 50-digit mpmath on the equation with N (Stein steps by the
   Kronecker form), started from scipy's P, until the step is below
   1e-28 relative.  K is insensitive (flapdyn's agrees to the last digit);
   P is determined to the a-posteriori bound 4 (||Res(P)|| + ||Res(P*)||) /
   sep + 1e2 n eps ||P|| of tests/xval (sep 0.0108): 5.6e-4 relative. */
static void test_dare_graded_count(void **st) {
  (void)st;
  enum { n = 4, m = 1 };
  static const double A[n * n] = {105557802692.67113, 68584029880.613441, -14772066152.038132, 230227009125.14374,
                                  60669908791.219597, 39419036122.849434, -8490323625.9309568, 132324198577.39124,
                                  -14139797113.774109, -9187044851.4370766, 1978764364.3075476, -30839626404.682652,
                                  -6075264501.3248253, -3947279229.6045003, 850190197.36744428, -13250465054.265228};
  static const double B[n * m] = {-2499361832639.4492, -1436521512914.6025, 334797318012.8335, 143848051299.74023};
  static const double N[n * m] = {0.19401160544393548, -0.20835513234107919, 0.060333346090691423,
                                  0.15856872586776879};
  static const double Kmp[m * n] = {0.04223390199563417, 0.027440616634250688, -0.0059103351739398964,
                                    0.092114317389200701};
  static const double Pmp[n * n] = {15.947749375578203, 9.7039896013273736, -2.0276613549143425, 32.569399113405652,
                                    9.7039896013273736, 7.2997710822118398, -1.3162776085283967, 21.143830105164479,
                                    -2.0276613549143425, -1.3162776085283967, 1.2751226771964725, -4.418020243346521,
                                    32.569399113405652, 21.143830105164479, -4.418020243346521, 71.964887578213791};
  double Q[n * n] = {0}, R = 1, P[n * n], K[m * n], wr[n], wi[n], res;
  for (int i = 0; i < n; i++) Q[i * n + i] = 1;
  flapdyn_err err;
  assert_int_equal(flapdyn_lqrn_dare(n, m, A, B, Q, &R, N, 8, P, K, wr, wi, &res, &err), 0);
  double dk = 0, nk = 0, dp = 0, np = 0, rho = 0;
  for (int i = 0; i < m * n; i++) dk += (K[i] - Kmp[i]) * (K[i] - Kmp[i]), nk += Kmp[i] * Kmp[i];
  for (int i = 0; i < n * n; i++) dp += (P[i] - Pmp[i]) * (P[i] - Pmp[i]), np += Pmp[i] * Pmp[i];
  for (int i = 0; i < n; i++) rho = fmax(rho, hypot(wr[i], wi[i]));
  assert_true(sqrt(dk) <= 1e-9 * sqrt(nk));
  assert_true(sqrt(dp) <= 5.6e-4 * sqrt(np));
  assert_true(rho < 0.1); /* mpmath's closed loop: |z| <= 0.0756 */
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_scalar),
    cmocka_unit_test(test_random),
    cmocka_unit_test(test_no_n),
    cmocka_unit_test(test_errors),
    cmocka_unit_test(test_batch),
    cmocka_unit_test(test_dare_graded_count),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
