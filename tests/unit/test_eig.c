/* test_eig.c -- flapdyn_eig against closed forms (cmocka). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "flapdyn_eig.h"

#define N_MAX 24
#define SQRT1_2 0.70710678118654752440

typedef struct {
  double wr[N_MAX], wi[N_MAX], vre[N_MAX * N_MAX], vim[N_MAX * N_MAX];
} result;

static void eig_ok(size_t n, const double *A, result *r) {
  flapdyn_err err;
  flapdyn_err_clear(&err);
  int st = flapdyn_eig(n, A, r->wr, r->wi, r->vre, r->vim, &err);
  if (st != FLAPDYN_OK) fail_msg("flapdyn_eig failed: %s", err.msg);
}

/* ||A v_k - lambda_k v_k|| for every k, relative to ||A||_F */
static double residual(size_t n, const double *A, const result *r) {
  double an = 0, worst = 0;
  for (size_t i = 0; i < n * n; i++) an += A[i] * A[i];
  an = sqrt(an);
  for (size_t k = 0; k < n; k++) {
    double s = 0;
    for (size_t i = 0; i < n; i++) {
      double re = 0, im = 0;
      for (size_t j = 0; j < n; j++) {
        re += A[i * n + j] * r->vre[j * n + k];
        im += A[i * n + j] * r->vim[j * n + k];
      }
      double vr = r->vre[i * n + k], vi = r->vim[i * n + k];
      re -= r->wr[k] * vr - r->wi[k] * vi;
      im -= r->wr[k] * vi + r->wi[k] * vr;
      s += re * re + im * im;
    }
    if (sqrt(s) > worst) worst = sqrt(s);
  }
  return worst / (an > 0 ? an : 1);
}

/* unit norm, largest component real and positive, order */
static void check_conventions(size_t n, const result *r) {
  for (size_t k = 0; k < n; k++) {
    double s = 0, big = 0;
    size_t p = 0;
    for (size_t i = 0; i < n; i++) {
      double m = hypot(r->vre[i * n + k], r->vim[i * n + k]);
      s += m * m;
      if (m > big * (1 + 1e-8)) big = m, p = i;
    }
    assert_true(fabs(sqrt(s) - 1) < 1e-12);
    assert_true(r->vre[p * n + k] > 0);
    assert_true(fabs(r->vim[p * n + k]) < 1e-15);
    if (k > 0) {
      assert_true(r->wr[k - 1] <= r->wr[k]);
      if (r->wr[k - 1] == r->wr[k]) assert_true(r->wi[k - 1] >= r->wi[k]);
    }
  }
}

static void test_rotation(void **state) {
  (void)state;
  /* [[a, b], [-b, a]] has eigenvalues a +- b i and vectors (1, +-i)/sqrt 2 */
  const double a = -0.5, b = 2.0, A[4] = {a, b, -b, a};
  result r;
  eig_ok(2, A, &r);
  assert_true(fabs(r.wr[0] - a) < 1e-14 && fabs(r.wi[0] - b) < 1e-14);
  assert_true(fabs(r.wr[1] - a) < 1e-14 && fabs(r.wi[1] + b) < 1e-14);
  check_conventions(2, &r);
  assert_true(fabs(r.vre[0] - SQRT1_2) < 1e-14); /* v_1 = (1, i)/sqrt 2 */
  assert_true(fabs(r.vim[2] - SQRT1_2) < 1e-14);
  assert_true(fabs(r.vim[3] + SQRT1_2) < 1e-14); /* conjugate */
  assert_true(residual(2, A, &r) < 1e-14);
}

/* companion matrix of the monic polynomial with coefficients c (degree n) */
static void companion(size_t n, const double *c, double *A) {
  memset(A, 0, sizeof(double) * n * n);
  for (size_t j = 0; j < n; j++) A[j] = -c[j]; /* first row: -c_{n-1} ... -c_0 */
  for (size_t i = 1; i < n; i++) A[i * n + i - 1] = 1;
}

static void test_companion_real(void **state) {
  (void)state;
  /* (s+1)(s+2)(s+3)(s+4) = s^4 + 10 s^3 + 35 s^2 + 50 s + 24 */
  const double c[4] = {10, 35, 50, 24};
  double A[16];
  result r;
  companion(4, c, A);
  eig_ok(4, A, &r);
  for (int k = 0; k < 4; k++) {
    assert_true(fabs(r.wr[k] - (-4.0 + k)) < 1e-10);
    assert_true(r.wi[k] == 0.0);
  }
  check_conventions(4, &r);
  assert_true(residual(4, A, &r) < 1e-12);
}

static void test_companion_complex(void **state) {
  (void)state;
  /* (s^2 + 2 s + 5)(s + 3)(s - 1) = s^4 + 4 s^3 + 6 s^2 + 4 s - 15:
     roots -3, -1 +- 2i, 1 */
  const double c[4] = {4, 6, 4, -15};
  double A[16];
  result r;
  companion(4, c, A);
  eig_ok(4, A, &r);
  const double er[4] = {-3, -1, -1, 1}, ei[4] = {0, 2, -2, 0};
  for (int k = 0; k < 4; k++) {
    assert_true(fabs(r.wr[k] - er[k]) < 1e-10);
    assert_true(fabs(r.wi[k] - ei[k]) < 1e-10);
  }
  check_conventions(4, &r);
  assert_true(residual(4, A, &r) < 1e-12);
}

static void test_defective_and_repeated(void **state) {
  (void)state;
  /* Jordan block: eigenvalue 2 twice, one eigenvector (1, 0) */
  const double J[4] = {2, 1, 0, 2};
  result r;
  eig_ok(2, J, &r);
  assert_true(fabs(r.wr[0] - 2) < 1e-7 && fabs(r.wr[1] - 2) < 1e-7);
  assert_true(fabs(r.vre[0] - 1) < 1e-7 && fabs(r.vre[1] - 1) < 1e-7);
  assert_true(residual(2, J, &r) < 1e-12);
  /* 3 I: repeated, diagonalisable; eigenvectors the unit vectors */
  const double I3[9] = {3, 0, 0, 0, 3, 0, 0, 0, 3};
  eig_ok(3, I3, &r);
  for (int k = 0; k < 3; k++) assert_true(r.wr[k] == 3 && r.wi[k] == 0);
  check_conventions(3, &r);
  /* zero matrix */
  const double Z[4] = {0, 0, 0, 0};
  eig_ok(2, Z, &r);
  assert_true(r.wr[0] == 0 && r.wr[1] == 0);
}

static void test_paper_open_loop(void **state) {
  (void)state;
  /* Eq. 7 with Eq. 1 and Table 3; the rate block [[C4 Lp, C1 Nr], [C1 Lp,
     C2 Nr]] has the closed-form eigenvalues of a 2x2 (trace/determinant),
     the angle rows add three zeros, q gives C3 Mq.  Spec 6: 0, 0, 0,
     -161.385, -21.8222, -7.45059. */
  const double Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12;
  const double Lp = -7.55e-12, Mq = -3.77e-12, Nr = -26.55e-12;
  const double d = Ixx * Izz - Ixz * Ixz, C1 = Ixz / d, C2 = Ixx / d, C3 = 1 / Iyy, C4 = Izz / d;
  const double A[36] = {C4 * Lp, 0, C1 * Nr, 0, 0, 0, 0, C3 * Mq, 0, 0, 0, 0,
                        C1 * Lp, 0, C2 * Nr, 0, 0, 0, 1, 0, 0, 0, 0, 0,
                        0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
  double tr = C4 * Lp + C2 * Nr, det = C4 * Lp * C2 * Nr - C1 * Nr * C1 * Lp;
  double l1 = (tr - sqrt(tr * tr - 4 * det)) / 2, l2 = (tr + sqrt(tr * tr - 4 * det)) / 2;
  result r;
  eig_ok(6, A, &r);
  assert_true(fabs(r.wr[0] - l1) < 1e-9 * fabs(l1));
  assert_true(fabs(r.wr[1] - l2) < 1e-9 * fabs(l2));
  assert_true(fabs(r.wr[2] - C3 * Mq) < 1e-9 * fabs(C3 * Mq));
  assert_true(fabs(l1 - -161.385) < 1e-3 && fabs(l2 - -21.8222) < 1e-4);
  assert_true(fabs(C3 * Mq - -7.45059) < 1e-5);
  for (int k = 3; k < 6; k++) assert_true(fabs(r.wr[k]) < 1e-9 && r.wi[k] == 0);
}

static uint64_t rng = 88172645463325252ULL;
static double urand(void) { /* xorshift64, in [-1, 1) */
  rng ^= rng << 13;
  rng ^= rng >> 7;
  rng ^= rng << 17;
  return (double)(rng >> 11) / 4503599627370496.0 - 1.0;
}

static void test_random_residuals(void **state) {
  (void)state;
  double A[N_MAX * N_MAX];
  result r;
  for (size_t n = 1; n <= N_MAX; n++) {
    for (int rep = 0; rep < 5; rep++) {
      for (size_t i = 0; i < n * n; i++) A[i] = urand() * (rep == 4 ? 1e6 : 1.0);
      eig_ok(n, A, &r);
      assert_true(residual(n, A, &r) < 1e-12 * (double)n);
      check_conventions(n, &r);
      /* values only agree with values+vectors */
      double wr[N_MAX], wi[N_MAX];
      assert_int_equal(flapdyn_eig(n, A, wr, wi, NULL, NULL, NULL), FLAPDYN_OK);
      for (size_t k = 0; k < n; k++)
        assert_true(fabs(wr[k] - r.wr[k]) <= 1e-12 * (1 + fabs(r.wr[k])));
    }
  }
}

static void test_errors(void **state) {
  (void)state;
  double A[4] = {1, 2, 3, NAN}, wr[2], wi[2];
  flapdyn_err err;
  assert_int_equal(flapdyn_eig(2, A, wr, wi, NULL, NULL, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "A[2][2]"));
  assert_non_null(strstr(err.msg, "finite"));
  A[3] = INFINITY;
  assert_int_equal(flapdyn_eig(2, A, wr, wi, NULL, NULL, &err), FLAPDYN_EDOM);
  assert_int_equal(flapdyn_eig(0, A, wr, wi, NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "order is 0"));
  assert_int_equal(flapdyn_eig(2, NULL, wr, wi, NULL, NULL, NULL), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_eig(2, A, wr, wi, wr, NULL, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_eig(FLAPDYN_EIG_MAXN + 1, A, wr, wi, NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_string_equal(flapdyn_strerror(FLAPDYN_EINTR), "interrupted!");
  assert_string_equal(flapdyn_strerror(-1), "unknown error");
  assert_string_equal(flapdyn_strerror(FLAPDYN_NCODES), "unknown error");
  flapdyn_interrupt_clear();
  assert_false(flapdyn_interrupted());
  flapdyn_interrupt();
  assert_true(flapdyn_interrupted());
  flapdyn_interrupt_clear();
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_rotation),         cmocka_unit_test(test_companion_real),
    cmocka_unit_test(test_companion_complex), cmocka_unit_test(test_defective_and_repeated),
    cmocka_unit_test(test_paper_open_loop),  cmocka_unit_test(test_random_residuals),
    cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests_name("eig", tests, NULL, NULL);
}
