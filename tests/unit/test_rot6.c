/* test_rot6.c -- unit tests of flapdyn_rot6_batch (flapdyn_rot6.h, the 6-DOF
   batch on its spec struct).  Reference values: closed forms of the rigid
   body with no loads -- free fall with a constant horizontal velocity
   (x = u0 t, z = w0 t - g t^2 / 2, w = w0 - g t) and a torque-free spin
   about a principal axis (phi = p0 t, the rest at rest) -- and the
   batch's own runs on 1 and on several threads, which must agree to the bit. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "flapdyn_ode.h"
#include "flapdyn_rot6.h"

#define G 9.81
#define NRUN 24

/* a body with no loads at all (F0 = 0: not the hover trim) */
static void free_body(flapdyn_rot6 *m) {
  flapdyn_rot6_init(m);
  m->mass = 1e-6;
  m->g = G;
  double I[9] = {3e-13, 0, 0, 0, 5e-13, 0, 0, 0, 4e-13};
  memcpy(m->I, I, sizeof I);
}

/* run i: level, not rotating, moving with u0 forward and w0 up */
static void fall_x0(size_t i, double *x0) {
  memset(x0, 0, 12 * sizeof(double));
  x0[3] = 0.1 * (double)(i + 1);  /* u0, m/s */
  x0[5] = 0.05 * (double)i - 0.3; /* w0, m/s */
}

static void test_free_fall_closed_form(void **state) {
  (void)state;
  flapdyn_rot6 m;
  free_body(&m);
  double X0[12 * NRUN], Xf1[12 * NRUN], Xf2[12 * NRUN], st1[NRUN], st2[NRUN];
  for (size_t i = 0; i < NRUN; i++) fall_x0(i, X0 + 12 * i);
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const double t1 = 0.3;
  flapdyn_err err;
  flapdyn_rot6_batch_spec s = {&m, NRUN, X0, 0, t1, &o, 1, Xf1, st1, NULL};
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_OK);
  s.threads = 3;
  s.Xf = Xf2;
  s.steps = st2;
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_OK);
  /* independent runs: the thread count cannot change a bit */
  assert_memory_equal(Xf1, Xf2, sizeof Xf1);
  assert_memory_equal(st1, st2, sizeof st1);
  for (size_t i = 0; i < NRUN; i++) {
    const double *x0 = X0 + 12 * i, *x = Xf1 + 12 * i;
    double u0 = x0[3], w0 = x0[5];
    double want[12] = {u0 * t1, 0, w0 * t1 - 0.5 * G * t1 * t1, u0, 0, w0 - G * t1, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 12; k++) assert_true(fabs(x[k] - want[k]) <= 1e-10 * (1 + fabs(want[k])));
    assert_true(st1[i] >= 1);
  }
}

static void test_spin_closed_form(void **state) {
  (void)state;
  flapdyn_rot6 m;
  free_body(&m);
  m.g = 0; /* no gravity: a spin about the body x axis (a principal axis) stays one */
  double X0[12 * 4], Xf[12 * 4];
  const double p0[4] = {0.5, -1.0, 2.0, 3.0}; /* rad/s; phi stays below pi */
  for (int i = 0; i < 4; i++) {
    memset(X0 + 12 * i, 0, 12 * sizeof(double));
    X0[12 * i + 6] = p0[i];
  }
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const double t1 = 1.0;
  flapdyn_err err;
  flapdyn_rot6_batch_spec s = {&m, 4, X0, 0, t1, &o, 2, Xf, NULL, NULL};
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_OK);
  for (int i = 0; i < 4; i++) {
    const double *x = Xf + 12 * i;
    for (int k = 0; k < 12; k++) {
      double want = k == 6 ? p0[i] : k == 9 ? p0[i] * t1 : 0;
      assert_true(fabs(x[k] - want) <= 1e-10 * (1 + fabs(want)));
    }
  }
}

static void test_batch_errors(void **state) {
  (void)state;
  flapdyn_rot6 m;
  free_body(&m);
  double X0[12] = {0}, Xf[12];
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  flapdyn_err err;
  assert_int_equal(flapdyn_rot6_batch(NULL, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "NULL"));
  flapdyn_rot6_batch_spec s = {&m, 0, X0, 0, 1, &o, 1, Xf, NULL, NULL};
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "run count is 0"));
  s.nrun = 1;
  s.t1 = 0;
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "time span is [0, 0]"));
  s.t1 = 1;
  X0[4] = NAN;
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "initial states element 5 is nan"));
  X0[4] = 0;
  s.threads = -1;
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "threads is -1"));
  s.threads = 1;
  m.mass = 0;
  assert_int_equal(flapdyn_rot6_batch(&s, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "mass is 0"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_free_fall_closed_form),
    cmocka_unit_test(test_spin_closed_form),
    cmocka_unit_test(test_batch_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
