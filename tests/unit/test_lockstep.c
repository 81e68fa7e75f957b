/* test_lockstep.c -- unit tests of flapdyn_lockstep.h (lockstep DOP853
   batches of the 3-DOF Euler-angle closed loop).  Reference values: a
   second method (per-run GSL rk8pd through flapdyn_rot3_batch at rtol
   1e-12), the linear closed form of the final attitude -D^-1 I_b omega0
   (spec section 7) and its printed numbers (23.2067 deg, 76.9010 deg). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "flapdyn_lockstep.h"
#include "flapdyn_ode.h"
#include "flapdyn_rot3.h"

/* The batch of the spec struct, from the arguments in their usual order. */
static int batch(const flapdyn_rot3 *m, size_t nrun, const double *X0, double t0, double t1,
                 const flapdyn_ode_opts *o, int threads, double frac, double *Xf, double *peak,
                 double *settle, double *steps, flapdyn_progress *p, flapdyn_err *err) {
  flapdyn_rot3_batch_spec s = {m, nrun, X0, t0, t1, o, threads, frac, Xf, peak, settle, steps, NULL};
  return flapdyn_rot3_batch(&s, p, err);
}

static int lockstep(const flapdyn_rot3 *m, size_t nrun, const double *X0, double t0, double t1,
                    double rtol, double atol, int threads, double frac, double *Xf, double *peak,
                    double *settle, double *steps, flapdyn_progress *p, flapdyn_err *err) {
  flapdyn_ode_opts o = {0};
  o.rtol = rtol;
  o.atol = atol;
  flapdyn_rot3_batch_spec s = {m, nrun, X0, t0, t1, &o, threads, frac, Xf, peak, settle, steps, NULL};
  return flapdyn_rot3_lockstep(&s, p, err);
}

#define PI 3.14159265358979323846

/* Paper Eq. 1 and Tables 3-4 (SI) */
static const double IXX = 0.3058e-12, IYY = 0.5060e-12, IZZ = 0.3058e-12, IXZ = 0.1913e-12;
static const double LP = -7.55e-12, MQ = -3.77e-12, NR = -26.55e-12;
static const double LDP = 1.22e-8, MBP = 1.63e-8, NDT = 1.63e-8;

static void paper_model(flapdyn_rot3 *m, int closed) {
  flapdyn_rot3_init(m);
  double I[9] = {IXX, 0, -IXZ, 0, IYY, 0, -IXZ, 0, IZZ};
  double D[9] = {LP, 0, 0, 0, MQ, 0, 0, 0, NR};
  double G[9] = {LDP, 0, 0, 0, 0, MBP, 0, NDT, 0}; /* columns dPhi, dTheta, barPhi */
  memcpy(m->I, I, sizeof I);
  memcpy(m->D, D, sizeof D);
  memcpy(m->G, G, sizeof G);
  if (closed) { /* Eq. 9 pattern: dPhi <- p, phi; dTheta <- r, psi; barPhi <- q, theta */
    double k = -1e-4;
    double K[18] = {k, 0, 0, k, 0, 0, 0, 0, k, 0, 0, k, 0, k, 0, 0, k, 0};
    memcpy(m->K, K, sizeof K);
    m->has_K = 1;
  }
}

static void states(size_t n, double *X0) {
  for (size_t i = 0; i < n; i++) { /* rates up to 20 rad/s, angles up to 0.5 rad */
    double s = (double)i;
    X0[6 * i + 0] = 20 * sin(1.3 * s + 0.2);
    X0[6 * i + 1] = 8 * cos(2.1 * s + 0.5);
    X0[6 * i + 2] = -15 * sin(0.7 * s + 1.1);
    X0[6 * i + 3] = 0.5 * sin(3.1 * s);
    X0[6 * i + 4] = 0.3 * cos(1.7 * s);
    X0[6 * i + 5] = -0.4 * sin(0.9 * s + 0.3);
  }
}

static double relerr(const double *a, const double *b) {
  double sc = 0, e = 0;
  for (int j = 0; j < 6; j++) {
    if (fabs(b[j]) > sc) sc = fabs(b[j]);
    if (fabs(a[j] - b[j]) > e) e = fabs(a[j] - b[j]);
  }
  return e / sc;
}

/* lockstep vs per-run GSL rk8pd, N = 13 (not a multiple of the group size) */
static void test_vs_rk8pd(void **state) {
  (void)state;
  enum { N = 13 };
  flapdyn_rot3 m;
  paper_model(&m, 1);
  double X0[6 * N], Xa[6 * N], Xb[6 * N], pa[3 * N], pb[3 * N], sa[N], sb[N], na[N];
  states(N, X0);
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.rtol = 1e-12;
  o.atol = 1e-15;
  flapdyn_err err;
  assert_int_equal(batch(&m, N, X0, 0, 1, &o, 1, 0.02, Xa, pa, sa, NULL, NULL, &err),
                   FLAPDYN_OK);
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 1e-12, 1e-15, 2, 0.02, Xb, pb, sb, na,
                                         NULL, &err), FLAPDYN_OK);
  for (int i = 0; i < N; i++) {
    assert_true(relerr(Xb + 6 * i, Xa + 6 * i) < 1e-8);
    assert_true(na[i] >= 1);
    /* the peaks are over each method's own accepted steps: close, not equal */
    for (int k = 0; k < 3; k++) assert_true(pb[3 * i + k] <= pa[3 * i + k] * 1.01 + 1e-12);
  }
  /* N = 1 equals the first run of the group (its own step sequence) to the tolerance */
  double X1[6];
  assert_int_equal(lockstep(&m, 1, X0, 0, 1, 1e-12, 1e-15, 0, 0.02, X1, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_OK);
  assert_true(relerr(X1, Xa) < 1e-8);
  /* the last run alone (a group padded with copies) */
  assert_int_equal(lockstep(&m, 1, X0 + 6 * (N - 1), 0, 1, 1e-12, 1e-15, 1, 0.02,
                                         X1, NULL, NULL, NULL, NULL, &err), FLAPDYN_OK);
  assert_true(relerr(X1, Xa + 6 * (N - 1)) < 1e-8);
  /* large angles (|phi| > 1e5 rad goes through libm): same as GSL */
  double Xl[6] = {1, 2, -1, 2e5, 0.1, 3e5}, Ya[6], Yb[6];
  assert_int_equal(batch(&m, 1, Xl, 0, 0.1, &o, 1, 0.02, Ya, NULL, NULL, NULL, NULL,
                                      &err), FLAPDYN_OK);
  assert_int_equal(lockstep(&m, 1, Xl, 0, 0.1, 1e-12, 1e-15, 1, 0.02, Yb, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_OK);
  assert_true(relerr(Yb, Ya) < 1e-8);
}

/* open loop, tiny rates: final attitude -D^-1 I_b omega0 (spec section 7) */
static void test_linear_limit(void **state) {
  (void)state;
  flapdyn_rot3 m;
  paper_model(&m, 0);
  double a = 1e-6;
  double X0[18] = {10 * a, 0, 0, 0, 0, 0, 0, 10 * a, 0, 0, 0, 0, 5 * a, -5 * a, 5 * a, 0, 0, 0};
  double Xf[18];
  flapdyn_err err;
  /* slowest time constant 134 ms (spec): t = 6 s leaves e^-45 */
  assert_int_equal(lockstep(&m, 3, X0, 0, 6, 1e-10, 1e-16, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_OK);
  for (int i = 0; i < 3; i++) {
    const double *w = X0 + 6 * i, *x = Xf + 6 * i;
    double phi = (IXX * w[0] - IXZ * w[2]) / fabs(LP), th = IYY * w[1] / fabs(MQ),
           psi = (IZZ * w[2] - IXZ * w[0]) / fabs(NR);
    double sc = fabs(phi) + fabs(th) + fabs(psi);
    assert_true(fabs(x[3] - phi) < 1e-5 * sc);
    assert_true(fabs(x[4] - th) < 1e-5 * sc);
    assert_true(fabs(x[5] - psi) < 1e-5 * sc);
    for (int j = 0; j < 3; j++) assert_true(fabs(x[j]) < 1e-12);
  }
  /* the spec's printed degrees, scaled by a */
  assert_true(fabs(Xf[3] * 180 / PI / a - 23.2067) < 2e-3);
  assert_true(fabs(Xf[5] * 180 / PI / a + 4.1283) < 2e-3);
  assert_true(fabs(Xf[6 + 4] * 180 / PI / a - 76.9010) < 2e-3);
}

static void test_errors(void **state) {
  (void)state;
  flapdyn_rot3 m;
  paper_model(&m, 1);
  enum { N = 11 };
  double X0[6 * N], Xf[6 * N];
  states(N, X0);
  flapdyn_err err;
  /* run 10 overflows at once: omega x (I omega) is inf - inf */
  X0[6 * 9 + 0] = 1e200;
  X0[6 * 9 + 2] = 1e200;
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 1e-9, 1e-12, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_ENONFINITE);
  assert_non_null(strstr(err.msg, "run 10:"));
  assert_non_null(strstr(err.msg, "t = 0 s"));
  states(N, X0);
  /* interrupt */
  flapdyn_interrupt();
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 1e-9, 1e-12, 2, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_EINTR);
  assert_string_equal(err.msg, "interrupted!");
  flapdyn_interrupt_clear();
  /* bad arguments */
  X0[7] = NAN;
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 1e-9, 1e-12, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "run 2"));
  states(N, X0);
  assert_int_equal(lockstep(&m, 0, X0, 0, 1, 1e-9, 1e-12, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_int_equal(lockstep(&m, N, X0, 1, 1, 1e-9, 1e-12, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 0, 0, 1, 0.02, Xf, NULL, NULL, NULL,
                                         NULL, &err), FLAPDYN_EINVAL);
  m.form = FLAPDYN_ROT_QUATERNION;
  assert_int_equal(flapdyn_lockstep_supported(&m, NULL), 0);
  assert_int_equal(lockstep(&m, N, X0, 0, 1, 1e-9, 1e-12, 1, 0.02, Xf, NULL, NULL,
                                         NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "euler"));
  m.form = FLAPDYN_ROT_EULER;
  m.delay = 1e-3;
  assert_int_equal(flapdyn_lockstep_supported(&m, &err), 0);
  m.delay = 0;
  m.cmax[0] = 0.1;
  assert_int_equal(flapdyn_lockstep_supported(&m, &err), 0);
  m.cmax[0] = INFINITY;
  assert_int_equal(flapdyn_lockstep_supported(&m, &err), 1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_vs_rk8pd),
    cmocka_unit_test(test_linear_limit),
    cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
