/* test_ode.c -- unit tests of the simulation engine: flapdyn_ode.h,
   flapdyn_expm.h, flapdyn_rot3.h, flapdyn_rotutil.h, flapdyn_delay.h, flapdyn_floquet.h.
   Reference values: closed forms (harmonic oscillator, rotation matrices,
   first-order lag, pure pitch decay, x' = -k x(t - tau) margin pi/(2k),
   diagonal periodic systems, exponential growth, piecewise polynomials,
   the relay oscillator x'' = -x - sign(x) and its switch times),
   the observed order of dop853 by step halving, the spec's Fig. 3 numbers,
   and second methods (quaternion vs Euler angles, batch vs single run). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "flapdyn_delay.h"
#include "flapdyn_expm.h"
#include "flapdyn_floquet.h"
#include "flapdyn_lsim.h"
#include "flapdyn_ode.h"
#include "flapdyn_rot3.h"
#include "flapdyn_rotutil.h"

/* The batch of the spec struct, from the arguments in their usual order. */
static int batch(const flapdyn_rot3 *m, size_t nrun, const double *X0, double t0, double t1,
                 const flapdyn_ode_opts *o, int threads, double frac, double *Xf, double *peak,
                 double *settle, double *steps, flapdyn_progress *p, flapdyn_err *err) {
  flapdyn_rot3_batch_spec s = {m, nrun, X0, t0, t1, o, threads, frac, Xf, peak, settle, steps, NULL};
  return flapdyn_rot3_batch(&s, p, err);
}

#define PI 3.14159265358979323846

static int harmonic(double t, const double *y, double *dy, void *ctx) {
  (void)t;
  (void)ctx;
  dy[0] = y[1];
  dy[1] = -y[0];
  return FLAPDYN_OK;
}

static int blowup(double t, const double *y, double *dy, void *ctx) {
  (void)t;
  (void)ctx;
  dy[0] = y[0] * y[0];
  return FLAPDYN_OK;
}

static void test_methods(void **state) {
  (void)state;
  for (int m = 0; m < FLAPDYN_ODE_NMETHODS; m++) {
    flapdyn_ode_opts o;
    flapdyn_ode_defaults(&o);
    o.method = m;
    o.rtol = 1e-11;
    o.atol = 1e-13;
    o.h = 1e-3;
    double y0[2] = {1, 0}, t[3] = {0, 1, 2 * PI}, Y[6];
    flapdyn_err err;
    flapdyn_ode_stats st;
    assert_int_equal(flapdyn_ode_solve(2, harmonic, NULL, y0, 3, t, Y, &o, &st, NULL, &err), 0);
    assert_true(fabs(Y[2] - cos(1.0)) < 1e-8);
    assert_true(fabs(Y[3] + sin(1.0)) < 1e-8);
    assert_true(fabs(Y[4] - 1) < 1e-8);
    assert_true(st.steps > 0);
  }
  assert_int_equal(flapdyn_ode_method("rkf45"), FLAPDYN_ODE_RKF45);
  assert_int_equal(flapdyn_ode_method("euler"), -1);
}

static void test_failures(void **state) {
  (void)state;
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  double y0[1] = {1}, t[2] = {0, 2}, Y[2];
  flapdyn_err err;
  flapdyn_ode_stats st;
  int rc = flapdyn_ode_solve(1, blowup, NULL, y0, 2, t, Y, &o, &st, NULL, &err);
  assert_true(rc == FLAPDYN_ENONFINITE || rc == FLAPDYN_ESTEP);
  assert_non_null(strstr(err.msg, "t = "));
  assert_true(fabs(st.t - 1) < 1e-3); /* x = 1/(1 - t) */
  double bad[2] = {0, 0};
  assert_int_equal(flapdyn_ode_solve(1, blowup, NULL, y0, 2, bad, Y, &o, NULL, NULL, &err),
                   FLAPDYN_EINVAL);
  o.rtol = -1;
  assert_int_equal(flapdyn_ode_solve(1, blowup, NULL, y0, 2, t, Y, &o, NULL, NULL, &err),
                   FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "rtol"));
  flapdyn_interrupt();
  flapdyn_ode_defaults(&o);
  rc = flapdyn_ode_solve(2, harmonic, NULL, (double[]){1, 0}, 2, t, (double[4]){0}, &o, NULL,
                         NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(rc, FLAPDYN_EINTR);
}

static void test_expm(void **state) {
  (void)state;
  double A[4] = {0, 2, -2, 0}, E[4];
  flapdyn_err err;
  assert_int_equal(flapdyn_expm(2, A, E, &err), 0);
  assert_true(fabs(E[0] - cos(2.0)) < 1e-15 && fabs(E[1] - sin(2.0)) < 1e-15);
  double D[4] = {-50, 0, 0, 3};
  assert_int_equal(flapdyn_expm(2, D, E, &err), 0);
  assert_true(fabs(E[0] / exp(-50.0) - 1) < 1e-13 && fabs(E[3] / exp(3.0) - 1) < 1e-14);
  /* lsim of x' = -a x + b u, unit step: b/a (1 - e^{-a t}) */
  double a = 4, b = 2, Aa[1] = {-a}, Bb[1] = {b}, t[3] = {0, 0.1, 1}, U[3] = {1, 1, 1}, X[3];
  assert_int_equal(flapdyn_lsim(1, 1, Aa, Bb, NULL, 3, t, U, 0, X, &err), 0);
  for (int k = 0; k < 3; k++) assert_true(fabs(X[k] - b / a * (1 - exp(-a * t[k]))) < 1e-14);
  double T;
  assert_int_equal(flapdyn_lsim_horizon(1, Aa, &T, &err), 0);
  assert_true(fabs(T - 5 / a) < 1e-12);
}

/* paper Eq. 1, Table 3 */
static void paper_body(flapdyn_rot3 *m) {
  flapdyn_rot3_init(m);
  double Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12;
  double I[9] = {Ixx, 0, -Ixz, 0, Iyy, 0, -Ixz, 0, Izz};
  memcpy(m->I, I, sizeof I);
  m->D[0] = -7.55e-12;
  m->D[4] = -3.77e-12;
  m->D[8] = -26.55e-12;
  m->G[0] = 1.22e-8;
  m->G[5] = 1.63e-8;
  m->G[7] = 1.63e-8;
}

static void test_rot3(void **state) {
  (void)state;
  flapdyn_rot3 m;
  paper_body(&m);
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.rtol = 1e-12;
  o.atol = 1e-15;
  flapdyn_err err;
  /* pure pitch: q = q0 e^{Mq t / Iyy} */
  double x0[6] = {0, 10, 0, 0, 0, 0}, t[2] = {0, 0.1}, X[12];
  assert_int_equal(flapdyn_rot3_simulate(&m, x0, 2, t, &o, X, NULL, NULL, NULL, &err), 0);
  assert_true(fabs(X[7] - 10 * exp(-3.77e-12 / 0.5060e-12 * 0.1)) < 1e-9);
  /* linear roll case: final angles (spec section 7) */
  double xr[6] = {10, 0, 0, 0, 0, 0}, tl[2] = {0, 4}, Xl[12];
  m.form = FLAPDYN_ROT_LINEAR;
  assert_int_equal(flapdyn_rot3_simulate(&m, xr, 2, tl, &o, Xl, NULL, NULL, NULL, &err), 0);
  assert_true(fabs(Xl[9] * 180 / PI - 23.2067) < 1e-4);
  assert_true(fabs(Xl[11] * 180 / PI + 4.1283) < 1e-4);
  /* Euler vs quaternion */
  double te[3] = {0, 0.5, 2}, Xe[18], Xq[18];
  m.form = FLAPDYN_ROT_EULER;
  assert_int_equal(flapdyn_rot3_simulate(&m, xr, 3, te, &o, Xe, NULL, NULL, NULL, &err), 0);
  m.form = FLAPDYN_ROT_QUATERNION;
  assert_int_equal(flapdyn_rot3_simulate(&m, xr, 3, te, &o, Xq, NULL, NULL, NULL, &err), 0);
  for (int i = 0; i < 18; i++) assert_true(fabs(Xe[i] - Xq[i]) < 1e-7);
  /* batch = single run, any thread count */
  m.form = FLAPDYN_ROT_EULER;
  m.has_K = 1;
  m.K[3] = m.K[6 * 2 + 4] = m.K[6 * 1 + 5] = -1;
  double X0[24] = {10, 0, 0, 0, 0, 0, 0, 10, 0, 0, 0, 0, 0, 0, 10, 0, 0, 0, 5, -5, 5, 0, 0, 0};
  double Xf1[24], Xf2[24], Xs[12], tb[2] = {0, 0.3};
  assert_int_equal(batch(&m, 4, X0, 0, 0.3, &o, 1, 0.02, Xf1, NULL, NULL, NULL,
                                      NULL, &err), 0);
  assert_int_equal(batch(&m, 4, X0, 0, 0.3, &o, 3, 0.02, Xf2, NULL, NULL, NULL,
                                      NULL, &err), 0);
  assert_memory_equal(Xf1, Xf2, sizeof Xf1);
  assert_int_equal(flapdyn_rot3_simulate(&m, X0 + 18, 2, tb, &o, Xs, NULL, NULL, NULL, &err), 0);
  for (int i = 0; i < 6; i++) assert_true(fabs(Xs[6 + i] - Xf1[18 + i]) < 1e-12);
  /* bad input */
  m.I[0] = -1;
  assert_int_equal(flapdyn_rot3_simulate(&m, xr, 2, tb, &o, Xs, NULL, NULL, NULL, &err),
                   FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "positive definite"));
}

static void test_quat(void **state) {
  (void)state;
  double e[3] = {0.3, -1.1, 2.5}, q[4], e2[3];
  flapdyn_rotutil_euler_to_quat(e, q);
  flapdyn_rotutil_quat_to_euler(q, e2);
  for (int i = 0; i < 3; i++) assert_true(fabs(e[i] - e2[i]) < 1e-14);
}

static void test_delay(void **state) {
  (void)state;
  flapdyn_err err;
  for (double k = 0.5; k < 10; k *= 3) {
    double A0[1] = {0}, A1[1] = {-k}, tc, om;
    assert_int_equal(flapdyn_delay_margin(1, A0, A1, 5 / k, 0, &tc, &om, &err), 0);
    assert_true(fabs(tc * k - PI / 2) < 1e-6);
    assert_true(fabs(om - k) < 1e-6 * k);
  }
  double A0[1] = {1}, A1[1] = {0}, tc, om;
  assert_int_equal(flapdyn_delay_margin(1, A0, A1, 1, 0, &tc, &om, &err), 0);
  assert_true(tc == 0);
}

static int diag_A(double t, double *A, void *ctx) {
  (void)ctx;
  A[0] = -1 + 0.5 * cos(2 * PI * t);
  A[1] = A[2] = 0;
  A[3] = 0.3 + sin(2 * PI * t);
  return FLAPDYN_OK;
}

static void test_floquet(void **state) {
  (void)state;
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.rtol = 1e-12;
  o.atol = 1e-14;
  double M[4], mr[2], mi[2], er[2], ei[2];
  flapdyn_err err;
  assert_int_equal(flapdyn_monodromy_lin(2, diag_A, NULL, 1, &o, M, &err), 0);
  assert_true(fabs(M[0] - exp(-1.0)) < 1e-10 && fabs(M[3] - exp(0.3)) < 1e-10);
  assert_int_equal(flapdyn_floquet(2, M, 1, mr, mi, er, ei, &err), 0);
  assert_true(fabs(er[0] + 1) < 1e-9 && fabs(er[1] - 0.3) < 1e-9);
  /* finite differences of the flow of a linear system = exact monodromy */
  double x0[2] = {0.2, -0.1}, Mf[4];
  assert_int_equal(flapdyn_monodromy_fd(2, harmonic, NULL, x0, 0, 1, NULL, 0, &o, Mf, &err), 0);
  assert_true(fabs(Mf[0] - cos(1.0)) < 1e-8 && fabs(Mf[1] - sin(1.0)) < 1e-8);
}

/* ---- dop853: closed forms, the order by step halving, the dense output */

static int growth(double t, const double *y, double *dy, void *ctx) {
  (void)t;
  dy[0] = *(const double *)ctx * y[0];
  return FLAPDYN_OK;
}

/* y' = 1 before t = 1, 1 - 2 (t - 1) after (a kink of f at t = 1):
   y = t, then t - (t - 1)^2; without the breakpoint a step across the kink
   is only first-order accurate */
static int kink(double t, const double *y, double *dy, void *ctx) {
  (void)y;
  (void)ctx;
  dy[0] = t < 1 ? 1 : 1 - 2 * (t - 1);
  return FLAPDYN_OK;
}

static int counted_harmonic(double t, const double *y, double *dy, void *ctx) {
  ++*(int *)ctx;
  return harmonic(t, y, dy, NULL);
}

static int fails_late(double t, const double *y, double *dy, void *ctx) {
  (void)ctx;
  dy[0] = -y[0];
  return t > 0.5 ? FLAPDYN_EBADFUNC : FLAPDYN_OK;
}

static flapdyn_ode_opts dop_opts(double rtol, double atol) {
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.method = FLAPDYN_ODE_DOP853;
  o.rtol = rtol;
  o.atol = atol;
  return o;
}

/* fixed steps h = 1/N (tolerances so loose that no step is rejected, hmax
   caps them): y' = 5 y, y(1) = e^5 and the dense output at the midpoints of
   the steps; the errors fall 2^8 per halving (8th-order steps; the 7th-order
   interpolant's local error is O(h^8) as well). */
static void dop_fixed(int N, double *end_err, double *mid_err) {
  double lam = 5;
  flapdyn_ode_opts o = dop_opts(1e-3, 1e3);
  o.h = o.hmax = 1.0 / N;
  double t[2 * 16 + 1], Y[2 * 16 + 1], y0 = 1;
  int nt = 2 * N + 1;
  for (int k = 0; k < nt; k++) t[k] = (double)k / (2 * N);
  t[nt - 1] = 1;
  flapdyn_err err;
  flapdyn_ode_stats st;
  assert_int_equal(flapdyn_ode_solve(1, growth, &lam, &y0, (size_t)nt, t, Y, &o, &st, NULL, &err), 0);
  assert_int_equal(st.steps, (size_t)N);
  assert_int_equal(st.failed, 0);
  *end_err = fabs(Y[nt - 1] / exp(lam) - 1);
  *mid_err = 0;
  for (int k = 1; k < nt; k += 2) *mid_err = fmax(*mid_err, fabs(Y[k] / exp(lam * t[k]) - 1));
}

static void test_dop853_order(void **state) {
  (void)state;
  double e4, m4, e8, m8, e16, m16;
  dop_fixed(4, &e4, &m4);
  dop_fixed(8, &e8, &m8);
  dop_fixed(16, &e16, &m16);
  /* observed orders log2(e_h / e_h/2) */
  double p1 = log2(e4 / e8), p2 = log2(e8 / e16);
  double q1 = log2(m4 / m8), q2 = log2(m8 / m16);
  assert_true(e16 > 0 && e16 < 1e-9);
  assert_true(p1 > 7.3 && p1 < 9.0 && p2 > 7.3 && p2 < 9.0);
  assert_true(q1 > 6.8 && q1 < 9.0 && q2 > 6.8 && q2 < 9.0);
}

static void test_dop853_closed_forms(void **state) {
  (void)state;
  flapdyn_err err;
  flapdyn_ode_stats st;
  /* exponential growth and decay at rtol 1e-12: relative error ~ rtol */
  for (int s = -1; s <= 1; s += 2) {
    double lam = 3.0 * s, y0 = 2, t[3] = {0, 0.7, 4}, Y[3];
    flapdyn_ode_opts o = dop_opts(1e-12, 1e-300);
    assert_int_equal(flapdyn_ode_solve(1, growth, &lam, &y0, 3, t, Y, &o, &st, NULL, &err), 0);
    for (int k = 1; k < 3; k++) assert_true(fabs(Y[k] / (2 * exp(lam * t[k])) - 1) < 2e-11);
  }
  /* harmonic oscillator over 10 periods, a 2001-point grid by the dense
     output: every point within 1e-10 of (cos t, -sin t); the grid costs no
     steps and does not change the solution */
  enum { NT = 2001 };
  static double t[NT], Y[2 * NT];
  double T1 = 20 * PI;
  for (int k = 0; k < NT; k++) t[k] = T1 * k / (NT - 1);
  flapdyn_ode_opts o = dop_opts(1e-12, 1e-14);
  int calls = 0;
  assert_int_equal(flapdyn_ode_solve(2, counted_harmonic, &calls, (double[]){1, 0}, NT, t, Y, &o,
                                     &st, NULL, &err), 0);
  double e = 0;
  for (int k = 0; k < NT; k++)
    e = fmax(e, fmax(fabs(Y[2 * k] - cos(t[k])), fabs(Y[2 * k + 1] + sin(t[k]))));
  assert_true(e < 1e-10);
  assert_true(st.steps < NT / 4);
  double t2[2] = {0, T1}, Y2[4];
  flapdyn_ode_stats st2;
  int calls2 = 0;
  assert_int_equal(flapdyn_ode_solve(2, counted_harmonic, &calls2, (double[]){1, 0}, 2, t2, Y2,
                                     &o, &st2, NULL, &err), 0);
  assert_int_equal(st2.steps, st.steps);
  assert_int_equal((size_t)calls2, 1 + 11 * (st2.steps + st2.failed) + st2.steps);
  assert_true(Y2[2] == Y[2 * (NT - 1)] && Y2[3] == Y[2 * (NT - 1) + 1]);
  /* the grid's only cost: 3 dense-output stages in each step that holds
     output times (all but the first few short steps, h0 = 1e-6 span growing
     at most 10x per step) */
  int extra = calls - calls2;
  assert_true(extra % 3 == 0 && (size_t)extra <= 3 * st.steps && (size_t)extra >= 3 * (st.steps - 6));
  /* a breakpoint at the kink: exact (piecewise polynomial) at the output
     times, before, on and after it */
  double tb[6] = {0, 0.25, 1, 1.5, 2.75, 3}, Yb[6], brk = 1, y0 = 0;
  o = dop_opts(1e-10, 1e-12);
  o.breaks = &brk;
  o.nbreaks = 1;
  assert_int_equal(flapdyn_ode_solve(1, kink, NULL, &y0, 6, tb, Yb, &o, &st, NULL, &err), 0);
  for (int k = 0; k < 6; k++) {
    double ex = tb[k] <= 1 ? tb[k] : tb[k] - (tb[k] - 1) * (tb[k] - 1);
    assert_true(fabs(Yb[k] - ex) < 1e-13);
  }
  assert_true(st.failed == 0);
  /* the right-hand side's failure stops the run with the time */
  double tf[2] = {0, 1}, Yf[2];
  flapdyn_err_clear(&err);
  int rc = flapdyn_ode_solve(1, fails_late, NULL, (double[]){1}, 2, tf, Yf, &o, &st, NULL, &err);
  assert_int_equal(rc, FLAPDYN_EBADFUNC);
  assert_true(st.t > 0.3 && st.t <= 0.5 + 1e-12);
  /* blow-up of x' = x^2, x(0) = 1 at t = 1 */
  double tu[2] = {0, 2}, Yu[2];
  rc = flapdyn_ode_solve(1, blowup, NULL, (double[]){1}, 2, tu, Yu, &o, &st, NULL, &err);
  assert_true(rc == FLAPDYN_ENONFINITE || rc == FLAPDYN_ESTEP);
  assert_non_null(strstr(err.msg, "t = "));
  assert_true(fabs(st.t - 1) < 1e-3);
  /* the step limit */
  o = dop_opts(1e-10, 1e-12);
  o.max_steps = 5;
  rc = flapdyn_ode_solve(2, harmonic, NULL, (double[]){1, 0}, 2, t2, Y2, &o, &st, NULL, &err);
  assert_int_equal(rc, FLAPDYN_ESTEP);
  assert_non_null(strstr(err.msg, "step limit of 5"));
}

/* ---- dop853 with mode switches (flapdyn_ode_switches) */

/* x'' = -x - sign(x) (a spring with a relay), as x' = v, v' = -x - s with
   the frozen mode s = +-1 (the sign of x); g = s x.  From (1, 0): x = 2 cos t
   - 1 until x = 0 at t = pi/3 (v = -sqrt 3); then each half-swing about
   x = -s lasts 2 pi/3 with the speed sqrt 3 at every crossing, so the
   switches are at pi/3 + 2 pi k/3 and, with tau the time since the last one
   and s the mode after it, x = s (2 cos(tau - pi/3) - 1) (closed form). */
typedef struct relay {
  double s;
  int flips, resets;
  double tsw[16];
  int nsw;
} relay;

static int relay_rhs(double t, const double *y, double *dy, void *ctx) {
  (void)t;
  const relay *r = ctx;
  dy[0] = y[1];
  dy[1] = -y[0] - r->s;
  return FLAPDYN_OK;
}

static void relay_reset(double t, const double *y, void *ctx) {
  (void)t;
  relay *r = ctx;
  r->s = y[0] < 0 ? -1 : 1;
  r->resets++;
}

static void relay_eval(double t, const double *y, double *g, void *ctx) {
  (void)t;
  g[0] = ((const relay *)ctx)->s * y[0];
}

static void relay_flip(size_t i, void *ctx) {
  relay *r = ctx;
  assert_int_equal(i, 0);
  r->s = -r->s;
  r->flips++;
}

/* step ends with x = 0 (to 1e-9): the switch times */
static int relay_step(double t, const double *y, void *ctx) {
  relay *r = ctx;
  if (fabs(y[0]) < 1e-9 && r->nsw < 16) r->tsw[r->nsw++] = t;
  return 0;
}

static void relay_exact(double t, double *x, double *v) {
  if (t < PI / 3) {
    *x = 2 * cos(t) - 1;
    *v = -2 * sin(t);
    return;
  }
  double k = floor((t - PI / 3) / (2 * PI / 3)), tau = t - PI / 3 - k * 2 * PI / 3;
  double s = fmod(k, 2) == 0 ? -1 : 1; /* the mode after switch k */
  *x = s * (2 * cos(tau - PI / 3) - 1);
  *v = -s * 2 * sin(tau - PI / 3);
}

static void test_dop853_switches(void **state) {
  (void)state;
  flapdyn_err err;
  flapdyn_ode_stats st;
  flapdyn_ode_switches sw = {1, relay_reset, relay_eval, relay_flip};
  enum { NT = 41 };
  double t[NT], Y[2 * NT];
  for (int k = 0; k < NT; k++) t[k] = 10.0 * k / (NT - 1);
  relay r = {0};
  flapdyn_ode_opts o = dop_opts(1e-12, 1e-14);
  o.switches = &sw;
  o.on_step = relay_step;
  assert_int_equal(flapdyn_ode_solve(2, relay_rhs, &r, (double[]){1, 0}, NT, t, Y, &o, &st, NULL,
                                     &err), 0);
  /* switches at pi/3 + 2 pi k/3 < 10: k = 0..4 */
  assert_int_equal(st.events, 5);
  assert_int_equal(r.flips, 5);
  assert_int_equal(r.resets, 1);
  assert_int_equal(r.nsw, 5);
  for (int k = 0; k < 5; k++) assert_true(fabs(r.tsw[k] - (PI / 3 + 2 * PI * k / 3)) < 1e-12);
  /* the state on the grid (the dense output) and at the end */
  double e = 0;
  for (int k = 0; k < NT; k++) {
    double x, v;
    relay_exact(t[k], &x, &v);
    e = fmax(e, fmax(fabs(Y[2 * k] - x), fabs(Y[2 * k + 1] - v)));
  }
  assert_true(e < 1e-11);
  /* bad switches: m = 0, or a callback missing */
  flapdyn_ode_switches bad = {0, relay_reset, relay_eval, relay_flip};
  o.switches = &bad;
  assert_int_equal(flapdyn_ode_check_opts(&o, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "switches: m is 0"));
  bad.m = 1;
  bad.flip = NULL;
  assert_int_equal(flapdyn_ode_check_opts(&o, &err), FLAPDYN_EINVAL);
  /* a start on the switch (x = 0, v < 0): the mode from the sign of x
     (+1) is wrong at once; the event at t0+ flips it and the solution is
     the exact one shifted to t = pi/3 */
  relay r2 = {0};
  o.switches = &sw;
  o.on_step = NULL;
  double t2[2] = {0, 2}, Y2[4];
  assert_int_equal(flapdyn_ode_solve(2, relay_rhs, &r2, (double[]){0, -sqrt(3)}, 2, t2, Y2, &o, &st,
                                     NULL, &err), 0);
  double x, v;
  relay_exact(2 + PI / 3, &x, &v);
  assert_true(fabs(Y2[2] - x) < 1e-11 && fabs(Y2[3] - v) < 1e-11);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_methods), cmocka_unit_test(test_failures),
    cmocka_unit_test(test_expm),    cmocka_unit_test(test_rot3),
    cmocka_unit_test(test_quat),    cmocka_unit_test(test_delay),
    cmocka_unit_test(test_floquet), cmocka_unit_test(test_dop853_order),
    cmocka_unit_test(test_dop853_closed_forms), cmocka_unit_test(test_dop853_switches),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
