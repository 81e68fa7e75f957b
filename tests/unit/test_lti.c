/* test_lti.c -- unit tests of flapdyn_lti.h.  References: closed forms
   (first and second order responses, the zero of a sum of first-order
   lags, a lag with a pure delay), a second method (the Hessenberg response
   against a dense complex Gaussian elimination on random, badly scaled
   systems), and the invariants of a minimal realisation (order, and the
   same G(jw) before and after). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_lti.h"

static double urand(unsigned *s) {
  *s = *s * 1103515245u + 12345u;
  return ((*s >> 8) & 0xffffff) / 16777216.0;
}

/* G = 1 / (s^2 + 2 z w s + w^2) (states x, x'), closed form at a few w */
static void test_freqresp_second_order(void **state) {
  (void)state;
  double wn = 3, z = 0.2;
  double A[4] = {0, 1, -wn * wn, -2 * z * wn}, B[2] = {0, 1}, C[2] = {1, 0};
  double w[4] = {0, 0.5, 3, 100}, re[4], im[4];
  flapdyn_err err;
  assert_int_equal(flapdyn_lti_freqresp(2, 1, 1, A, B, C, NULL, 4, w, re, im, &err), FLAPDYN_OK);
  for (int k = 0; k < 4; k++) {
    double complex s = I * w[k], g = 1.0 / (s * s + 2 * z * wn * s + wn * wn);
    assert_true(cabs(re[k] + I * im[k] - g) <= 1e-15 * cabs(g));
  }
  /* an undamped oscillator is singular at its frequency: an error naming it */
  double A0[4] = {0, 1, -4, 0}, w2 = 2;
  assert_int_equal(flapdyn_lti_freqresp(2, 1, 1, A0, B, C, NULL, 1, &w2, re, im, &err), FLAPDYN_ESING);
  assert_non_null(strstr(err.msg, "w = 2 rad/s"));
  double bad = NAN;
  assert_int_equal(flapdyn_lti_freqresp(2, 1, 1, A, B, C, NULL, 1, &bad, re, im, &err), FLAPDYN_EDOM);
}

/* random systems, entries over 8 decades: Hessenberg vs dense elimination */
static void test_freqresp_random_vs_dense(void **state) {
  (void)state;
  unsigned seed = 14;
  for (int trial = 0; trial < 20; trial++) {
    size_t n = 2 + (size_t)(urand(&seed) * 30), m = 2, p = 3;
    double *A = malloc(n * n * sizeof *A), *B = malloc(n * m * sizeof *B),
           *C = malloc(p * n * sizeof *C), D[6] = {0.1, 0, 0, 0, -2, 0};
    double complex *M = malloc(n * n * sizeof *M), *X = malloc(n * m * sizeof *X);
    for (size_t i = 0; i < n * n; i++) A[i] = (urand(&seed) - 0.5) * pow(10, 8 * urand(&seed) - 4);
    for (size_t i = 0; i < n; i++) A[i * n + i] -= 1 + n;
    for (size_t i = 0; i < n * m; i++) B[i] = urand(&seed) - 0.5;
    for (size_t i = 0; i < p * n; i++) C[i] = urand(&seed) - 0.5;
    double w = pow(10, 4 * urand(&seed) - 2), re[6], im[6];
    flapdyn_err err;
    assert_int_equal(flapdyn_lti_freqresp(n, m, p, A, B, C, D, 1, &w, re, im, &err), FLAPDYN_OK);
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) M[i * n + j] = (i == j ? I * w : 0) - A[i * n + j];
    for (size_t i = 0; i < n * m; i++) X[i] = B[i];
    for (size_t k = 0; k < n; k++) { /* partial pivoting */
      size_t piv = k;
      for (size_t i = k + 1; i < n; i++)
        if (cabs(M[i * n + k]) > cabs(M[piv * n + k])) piv = i;
      for (size_t j = 0; j < n; j++) {
        double complex t = M[k * n + j]; M[k * n + j] = M[piv * n + j]; M[piv * n + j] = t;
      }
      for (size_t j = 0; j < m; j++) {
        double complex t = X[k * m + j]; X[k * m + j] = X[piv * m + j]; X[piv * m + j] = t;
      }
      for (size_t i = k + 1; i < n; i++) {
        double complex l = M[i * n + k] / M[k * n + k];
        for (size_t j = k; j < n; j++) M[i * n + j] -= l * M[k * n + j];
        for (size_t j = 0; j < m; j++) X[i * m + j] -= l * X[k * m + j];
      }
    }
    for (size_t ii = n; ii-- > 0;)
      for (size_t j = 0; j < m; j++) {
        double complex acc = X[ii * m + j];
        for (size_t k = ii + 1; k < n; k++) acc -= M[ii * n + k] * X[k * m + j];
        X[ii * m + j] = acc / M[ii * n + ii];
      }
    for (size_t i = 0; i < p; i++)
      for (size_t j = 0; j < m; j++) {
        double complex g = D[i * m + j], scale = 0;
        for (size_t k = 0; k < n; k++) g += C[i * n + k] * X[k * m + j], scale += cabs(C[i * n + k] * X[k * m + j]);
        assert_true(cabs(re[i * m + j] + I * im[i * m + j] - g) <= 1e-10 * (cabs(scale) + fabs(D[i * m + j]) + 1e-300));
      }
    free(A), free(B), free(C), free(M), free(X);
  }
}

/* 1/(s+1) + 1/(s+2) = (2s + 3)/((s+1)(s+2)): one zero at -1.5; with D = 1
   the zeros are the eigenvalues of A - B C: s^2 + 5 s + 5 -> (-5 +- sqrt 5)/2 */
static void test_zeros_closed_form(void **state) {
  (void)state;
  double A[4] = {-1, 0, 0, -2}, B[2] = {1, 1}, C[2] = {1, 1}, D = 1, zr[2], zi[2];
  size_t nz;
  flapdyn_err err;
  assert_int_equal(flapdyn_lti_zeros(2, 1, 1, A, B, C, NULL, zr, zi, &nz, NULL, &err), FLAPDYN_OK);
  assert_int_equal(nz, 1);
  assert_true(fabs(zr[0] + 1.5) < 1e-13 && fabs(zi[0]) < 1e-13);
  assert_int_equal(flapdyn_lti_zeros(2, 1, 1, A, B, C, &D, zr, zi, &nz, NULL, &err), FLAPDYN_OK);
  assert_int_equal(nz, 2);
  double lo = fmin(zr[0], zr[1]), hi = fmax(zr[0], zr[1]);
  assert_true(fabs(lo - (-5 - sqrt(5)) / 2) < 1e-13 && fabs(hi - (-5 + sqrt(5)) / 2) < 1e-13);
  assert_true(fabs(zi[0]) < 1e-13 && fabs(zi[1]) < 1e-13);
  /* G = 0 (no path): degenerate */
  double C0[2] = {0, 0};
  assert_int_equal(flapdyn_lti_zeros(2, 1, 1, A, B, C0, NULL, zr, zi, &nz, NULL, &err), FLAPDYN_ESING);
  size_t rank = 9;
  assert_int_equal(flapdyn_lti_zeros(2, 1, 1, A, B, C0, NULL, zr, zi, &nz, &rank, &err), FLAPDYN_ESING);
  assert_int_equal(rank, 0);
}

/* non-square, by hand: A = diag(-1, -2, -3), b = 1, G1 = 3/(s+1) - 2/(s+2) =
   (s+4)/((s+1)(s+2)), G2 = 2/(s+2) - 1/(s+3) = (s+4)/((s+2)(s+3)): both
   vanish at -4 only, so [sI - A, b; C, 0] loses rank at s = -4 alone; the
   dual (A', C', b', 0) (p < m) has the same zero; with C1 = e1, d1 = 1/3
   (G1 + d1 = (s+4)/(3(s+1))) the zero stays at -4; C = I (two outputs of
   two states, one input) has none */
static void test_zeros_nonsquare(void **state) {
  (void)state;
  double A[9] = {-1, 0, 0, 0, -2, 0, 0, 0, -3}, b[3] = {1, 1, 1};
  double C[6] = {3, -2, 0, 0, 2, -1}, Ct[6] = {3, 0, -2, 2, 0, -1}, zr[3], zi[3];
  size_t nz = 9, rank = 9;
  flapdyn_err err;
  assert_int_equal(flapdyn_lti_zeros(3, 1, 2, A, b, C, NULL, zr, zi, &nz, &rank, &err), FLAPDYN_OK);
  assert_int_equal(nz, 1);
  assert_int_equal(rank, 1);
  assert_true(fabs(zr[0] + 4) < 1e-13 && fabs(zi[0]) == 0);
  assert_int_equal(flapdyn_lti_zeros(3, 2, 1, A, Ct, b, NULL, zr, zi, &nz, &rank, &err), FLAPDYN_OK);
  assert_int_equal(nz, 1);
  assert_int_equal(rank, 1);
  assert_true(fabs(zr[0] + 4) < 1e-13 && fabs(zi[0]) == 0);
  double C2[6] = {1, 0, 0, 0, 2, -1}, D2[2] = {1.0 / 3, 0};
  assert_int_equal(flapdyn_lti_zeros(3, 1, 2, A, b, C2, D2, zr, zi, &nz, &rank, &err), FLAPDYN_OK);
  assert_int_equal(nz, 1);
  assert_true(fabs(zr[0] + 4) < 1e-12 && fabs(zi[0]) == 0);
  double A2[4] = {-1, 0, 0, -2}, b2[2] = {1, 1}, I2[4] = {1, 0, 0, 1};
  assert_int_equal(flapdyn_lti_zeros(2, 1, 2, A2, b2, I2, NULL, zr, zi, &nz, &rank, &err), FLAPDYN_OK);
  assert_int_equal(nz, 0);
  assert_int_equal(rank, 1);
  /* two equal inputs, two outputs: normal rank 1 < 2 */
  double B2[4] = {1, 1, 1, 1};
  assert_int_equal(flapdyn_lti_zeros(2, 2, 2, A2, B2, I2, NULL, zr, zi, &nz, &rank, &err), FLAPDYN_ESING);
  assert_int_equal(rank, 1);
  assert_non_null(strstr(err.msg, "normal rank 1"));
}

/* a controllable-observable pair plus an uncontrollable and an unobservable
   state, mixed by a rotation: order 2 kept, G(jw) unchanged */
static void test_minreal(void **state) {
  (void)state;
  double A[16] = {-1, 2, 0.5, 0, -2, -1, 0, 0, 0, 0, -3, 0, 0.3, 0, 0, -7};
  double B[4] = {1, 0, 0, 1}, C[4] = {1, 0, 1, 0};
  /* rotate states 1 and 3, 2 and 4 by 30 degrees: T A T', T B, C T' */
  double c = cos(0.5236), s = sin(0.5236), T[16] = {c, 0, -s, 0, 0, c, 0, -s, s, 0, c, 0, 0, s, 0, c};
  double TA[16] = {0}, At[16] = {0}, Bt[4] = {0}, Ct[4] = {0};
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++)
      for (int k = 0; k < 4; k++) TA[i * 4 + j] += T[i * 4 + k] * A[k * 4 + j];
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++)
      for (int k = 0; k < 4; k++) At[i * 4 + j] += TA[i * 4 + k] * T[j * 4 + k];
  for (int i = 0; i < 4; i++)
    for (int k = 0; k < 4; k++) Bt[i] += T[i * 4 + k] * B[k], Ct[i] += C[k] * T[i * 4 + k];
  double w[3] = {0.1, 1, 10}, r0[3], i0[3], r1[3], i1[3];
  flapdyn_err err;
  assert_int_equal(flapdyn_lti_freqresp(4, 1, 1, At, Bt, Ct, NULL, 3, w, r0, i0, &err), FLAPDYN_OK);
  size_t r;
  assert_int_equal(flapdyn_lti_minreal(4, 1, 1, At, Bt, Ct, 0, &r, &err), FLAPDYN_OK);
  assert_int_equal(r, 2);
  assert_int_equal(flapdyn_lti_freqresp(r, 1, 1, At, Bt, Ct, NULL, 3, w, r1, i1, &err), FLAPDYN_OK);
  for (int k = 0; k < 3; k++) assert_true(cabs((r0[k] - r1[k]) + I * (i0[k] - i1[k])) < 1e-12);
}

/* L = 2/(s+1) e^{-s tau}: wgc = sqrt 3, pm = 2 pi/3 - sqrt(3) tau */
static void test_margin_delay(void **state) {
  (void)state;
  double A = -1, b = 1, c = 2, tau = 0.1;
  flapdyn_margin mg;
  flapdyn_err err;
  assert_int_equal(flapdyn_lti_margin(1, &A, &b, &c, 0, tau, 1e-3, 1e4, 20000, &mg, &err), FLAPDYN_OK);
  assert_true(fabs(mg.wgc - sqrt(3)) < 1e-10);
  assert_true(fabs(mg.pm - (2 * acos(-1.0) / 3 - sqrt(3) * tau)) < 1e-10);
  assert_true(fabs(mg.dm - mg.pm / mg.wgc) < 1e-12);
  assert_true(isfinite(mg.gm) && mg.gm > 1);
  assert_int_equal(flapdyn_lti_margin(1, &A, &b, &c, 0, -1, 1e-3, 1e4, 100, &mg, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_lti_margin(1, &A, &b, &c, 0, 0, 1, 0.5, 100, &mg, &err), FLAPDYN_EINVAL);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_freqresp_second_order),
    cmocka_unit_test(test_freqresp_random_vs_dense),
    cmocka_unit_test(test_zeros_closed_form),
    cmocka_unit_test(test_zeros_nonsquare),
    cmocka_unit_test(test_minreal),
    cmocka_unit_test(test_margin_delay),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
