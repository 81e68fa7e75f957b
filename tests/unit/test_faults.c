/*
 * test_faults.c -- engine error paths that Lua cannot reach (cmocka).
 *
 *  - LAPACK non-convergence: LAPACKE_dgeev, LAPACKE_dgees and
 *    LAPACKE_dgees_work (the Lyapunov solves and the CARE's Hamiltonian) are interposed
 *    (a definition in the executable wins over the shared library's) so a
 *    test can make them report info > 0 (QR failed) or info < 0 (illegal
 *    argument); the engine must return ENOCONV / EINTERNAL with a message,
 *    and the next call (real LAPACK again) must work.
 *  - Interrupts: with flapdyn_interrupt() set, every long engine loop must
 *    return FLAPDYN_EINTR (the ODE driver, 3-DOF simulation and batch,
 *    sweeps, derivative batches).  Each run below would otherwise take
 *    millions of steps, so a loop that does not poll fails the test.
 *  - Non-finite input: named by row and column.
 *  - Out of memory where no size can force it: realloc is interposed the same
 *    way, so a test can make the next calls fail (the 3-DOF delay history
 *    grows by realloc, first at the start of a run).
 * Numbers asserted come from closed forms (eigenvalues of [[0,1],[-4,-0.4]]
 * are -0.2 +- i sqrt(3.96); with I = 1e-9 and D = -1e-9 on the diagonal,
 * p' = -p: p = p0 e^-(t - t0), phi = p0 (1 - e^-(t - t0))).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_eig.h"
#include "flapdyn_sweep.h"
#include "flapdyn_err.h"
#include "flapdyn_lapack.h"
#include "flapdyn_ode.h"
#include "flapdyn_rot3.h"

#include <lapacke.h>

/* The batch of the spec struct, from the arguments in their usual order. */
static int batch(const flapdyn_rot3 *m, size_t nrun, const double *X0, double t0, double t1,
                 const flapdyn_ode_opts *o, int threads, double frac, double *Xf, double *peak,
                 double *settle, double *steps, flapdyn_progress *p, flapdyn_err *err) {
  flapdyn_rot3_batch_spec s = {m, nrun, X0, t0, t1, o, threads, frac, Xf, peak, settle, steps, NULL};
  return flapdyn_rot3_batch(&s, p, err);
}
#undef I /* <complex.h>'s imaginary unit; flapdyn_rot3 has a field I */

/* ------------------------------------------------------------ LAPACK fakes */

static lapack_int force_info = 0; /* 0: call the real routine */
static int fake_calls = 0;

typedef lapack_int (*dgeev_fn)(int, char, char, lapack_int, double *, lapack_int, double *,
                               double *, double *, lapack_int, double *, lapack_int);
typedef lapack_int (*dgees_fn)(int, char, char, LAPACK_D_SELECT2, lapack_int, double *,
                               lapack_int, lapack_int *, double *, double *, double *,
                               lapack_int);

lapack_int LAPACKE_dgeev(int layout, char jobvl, char jobvr, lapack_int n, double *a,
                         lapack_int lda, double *wr, double *wi, double *vl, lapack_int ldvl,
                         double *vr, lapack_int ldvr) {
  if (force_info != 0) {
    fake_calls++;
    return force_info;
  }
  dgeev_fn real = (dgeev_fn)(uintptr_t)dlsym(RTLD_NEXT, "LAPACKE_dgeev");
  if (real == NULL) return -1000;
  return real(layout, jobvl, jobvr, n, a, lda, wr, wi, vl, ldvl, vr, ldvr);
}

lapack_int LAPACKE_dgees(int layout, char jobvs, char sort, LAPACK_D_SELECT2 select,
                         lapack_int n, double *a, lapack_int lda, lapack_int *sdim, double *wr,
                         double *wi, double *vs, lapack_int ldvs) {
  if (force_info != 0) {
    fake_calls++;
    return force_info;
  }
  dgees_fn real = (dgees_fn)(uintptr_t)dlsym(RTLD_NEXT, "LAPACKE_dgees");
  if (real == NULL) return -1000;
  return real(layout, jobvs, sort, select, n, a, lda, sdim, wr, wi, vs, ldvs);
}

typedef lapack_int (*dgees_work_fn)(int, char, char, LAPACK_D_SELECT2, lapack_int, double *,
                                    lapack_int, lapack_int *, double *, double *, double *,
                                    lapack_int, double *, lapack_int, lapack_logical *);

lapack_int LAPACKE_dgees_work(int layout, char jobvs, char sort, LAPACK_D_SELECT2 select,
                              lapack_int n, double *a, lapack_int lda, lapack_int *sdim,
                              double *wr, double *wi, double *vs, lapack_int ldvs, double *work,
                              lapack_int lwork, lapack_logical *bwork) {
  if (force_info != 0) {
    fake_calls++;
    return force_info;
  }
  dgees_work_fn real = (dgees_work_fn)(uintptr_t)dlsym(RTLD_NEXT, "LAPACKE_dgees_work");
  if (real == NULL) return -1000;
  return real(layout, jobvs, sort, select, n, a, lda, sdim, wr, wi, vs, ldvs, work, lwork, bwork);
}

/* ------------------------------------------------------------ realloc fake */

typedef void *(*realloc_fn)(void *, size_t);
static int fail_reallocs = 0; /* the next fail_reallocs calls return NULL */
static int failed_reallocs = 0;

void *realloc(void *p, size_t n) {
  static realloc_fn real = NULL;
  if (fail_reallocs > 0) {
    fail_reallocs--;
    failed_reallocs++;
    return NULL; /* as a failing realloc: p is left alone */
  }
  if (real == NULL) real = (realloc_fn)(uintptr_t)dlsym(RTLD_NEXT, "realloc");
  if (real == NULL) return NULL;
  return real(p, n);
}

static int teardown(void **state) {
  (void)state;
  force_info = 0;
  fail_reallocs = 0;
  flapdyn_interrupt_clear();
  return 0;
}

static void assert_msg(const flapdyn_err *err, const char *needle) {
  if (strstr(err->msg, needle) == NULL)
    fail_msg("message '%s' lacks '%s'", err->msg, needle);
}

static const double A2[4] = {0, 1, -4, -0.4};

static void check_A2(const double *wr, const double *wi) {
  /* closed form: -0.2 +- i sqrt(4 - 0.04) */
  assert_true(fabs(wr[0] + 0.2) < 1e-12 && fabs(wr[1] + 0.2) < 1e-12);
  assert_true(fabs(fabs(wi[0]) - sqrt(3.96)) < 1e-12);
  assert_true(fabs(wi[0] + wi[1]) < 1e-15);
}

/* ------------------------------------------------------------ eig */

static void eig_noconv(void **state) {
  (void)state;
  double wr[2], wi[2], vre[4], vim[4];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  force_info = 2;
  fake_calls = 0;
  int st = flapdyn_eig(2, A2, wr, wi, vre, vim, &err);
  force_info = 0;
  assert_int_equal(fake_calls, 1);
  assert_int_equal(st, FLAPDYN_ENOCONV);
  assert_int_equal(err.code, FLAPDYN_ENOCONV);
  assert_msg(&err, "converge");
  /* the next call is real again and right */
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_eig(2, A2, wr, wi, vre, vim, &err), FLAPDYN_OK);
  check_A2(wr, wi);
}

static void eig_illegal_argument(void **state) {
  (void)state;
  double wr[2], wi[2];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  force_info = -4;
  int st = flapdyn_eig(2, A2, wr, wi, NULL, NULL, &err);
  force_info = 0;
  assert_int_equal(st, FLAPDYN_EINTERNAL);
  assert_msg(&err, "4");
}

static void eig_nonfinite(void **state) {
  (void)state;
  double A[4] = {1, 0, NAN, 1}, wr[2], wi[2];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_eig(2, A, wr, wi, NULL, NULL, &err), FLAPDYN_EDOM);
  assert_msg(&err, "2"); /* row 2 */
  A[2] = INFINITY;
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_eig(2, A, wr, wi, NULL, NULL, &err), FLAPDYN_EDOM);
}



/* Large eig runs dgeev in a thread of its own: an interrupt returns EINTR at
   once; without one the result is right (upper triangular: the eigenvalues
   are the diagonal, a closed form). */
static void eig_large_interruptible(void **state) {
  (void)state;
  size_t n = 300;
  double *A = calloc(n * n, sizeof *A), *wr = malloc(n * sizeof *wr), *wi = malloc(n * sizeof *wi);
  assert_non_null(A);
  for (size_t i = 0; i < n; i++)
    for (size_t j = i; j < n; j++) A[i * n + j] = i == j ? (double)i - 150.5 : 0.01 * (double)((i * 7 + j) % 13);
  flapdyn_err err;
  flapdyn_err_clear(&err);
  flapdyn_interrupt();
  assert_int_equal(flapdyn_eig(n, A, wr, wi, NULL, NULL, &err), FLAPDYN_EINTR);
  flapdyn_interrupt_clear();
  assert_int_equal(flapdyn_eig(n, A, wr, wi, NULL, NULL, &err), FLAPDYN_OK);
  for (size_t k = 0; k < n; k++) {
    assert_true(fabs(wr[k] - ((double)k - 150.5)) < 1e-9);
    assert_true(wi[k] == 0);
  }
  free(A);
  free(wr);
  free(wi);
}

/* ------------------------------------------------------------ xerbla */

/* The issue-13 matrix: finite, but dgeev/zgesvd's scaling overflows and
   DLASCL is called with CFROM = inf; reference XERBLA would print and STOP. */
static const double XA[9] = {-3, 1, 2.5, 1e-320, 1.7976931348623157e308, 1e154, 1, 1e200, 1e154};
static const double XB[3] = {-3, 1e10, 1e10};

static void xerbla_is_an_error(void **state) {
  (void)state;
  double wr[3], wi[3], s[3];
  int unc[3];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  int st = flapdyn_pbh(3, 1, XA, XB, 1e-10, wr, wi, s, unc, &err);
  assert_int_equal(st, FLAPDYN_EDOM);
  assert_msg(&err, "DLASCL");
  assert_msg(&err, "argument 4");
  /* the record was consumed: the next call is clean and right */
  assert_int_equal(flapdyn_lapack_rejected(NULL, NULL), 0);
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_eig(2, A2, wr, wi, NULL, NULL, &err), FLAPDYN_OK);
  check_A2(wr, wi);
}

void xerbla_(const char *srname, const int *info, size_t len);

static void *xerbla_thread(void *v) {
  int arg = 7;
  xerbla_("DGEBAL ", &arg, 7);
  char name[16];
  int got = 0;
  *(int *)v = flapdyn_lapack_rejected(name, &got) && got == 7 && strcmp(name, "DGEBAL") == 0;
  flapdyn_lapack_reset();
  return NULL;
}

static void xerbla_is_thread_local(void **state) {
  (void)state;
  flapdyn_lapack_reset();
  pthread_t th;
  int ok = 0;
  assert_int_equal(pthread_create(&th, NULL, xerbla_thread, &ok), 0);
  pthread_join(th, NULL);
  assert_true(ok);
  assert_int_equal(flapdyn_lapack_rejected(NULL, NULL), 0); /* not this thread's */
}

/* ------------------------------------------------------------ Schur-based */

static void care_schur_fails(void **state) {
  (void)state;
  double A[1] = {1}, B[1] = {1}, Q[1] = {1}, R[1] = {1}, P[1], K[1], wr[1], wi[1], res;
  flapdyn_err err;
  flapdyn_err_clear(&err);
  force_info = 3;
  int st = flapdyn_care(1, 1, A, B, Q, R, 2, P, K, wr, wi, &res, &err);
  force_info = 0;
  assert_int_equal(st, FLAPDYN_ENOCONV);
  assert_true(err.msg[0] != '\0');
  /* real again: P = 1 + sqrt(2) (scalar CARE 2P - P^2 + 1 = 0) */
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_care(1, 1, A, B, Q, R, 2, P, K, wr, wi, &res, &err), FLAPDYN_OK);
  assert_true(fabs(P[0] - (1 + sqrt(2.0))) < 1e-12);
}

static void care_no_stabilising_solution(void **state) {
  (void)state;
  /* (A, B) = (1, 0): the unstable mode cannot be stabilised */
  double A[1] = {1}, B[1] = {0}, Q[1] = {1}, R[1] = {1}, P[1], K[1], wr[1], wi[1], res;
  flapdyn_err err;
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_care(1, 1, A, B, Q, R, 2, P, K, wr, wi, &res, &err), FLAPDYN_ENOCONV);
  assert_msg(&err, "stabilising");
}

static void lyap_schur_fails(void **state) {
  (void)state;
  double A[4] = {-1, 0, 0, -2}, C[4] = {1, 0, 0, 1}, X[4];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  force_info = 1;
  int st = flapdyn_lyap(2, A, C, X, &err);
  force_info = 0;
  assert_int_equal(st, FLAPDYN_ENOCONV);
  assert_true(err.msg[0] != '\0');
  /* real again: diagonal A gives X = diag(1/2, 1/4) */
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_lyap(2, A, C, X, &err), FLAPDYN_OK);
  assert_true(fabs(X[0] - 0.5) < 1e-14 && fabs(X[3] - 0.25) < 1e-14);
}

static void sweep_general_noconv(void **state) {
  (void)state;
  double D[4] = {0, 0, 1, 0}, vals[3] = {0, 1, 2}, wr[6], wi[6], ab[3];
  flapdyn_sweep_spec s;
  memset(&s, 0, sizeof s);
  s.n = 2;
  s.A0 = A2;
  s.ndir = 1;
  s.D[0] = D;
  s.nval[0] = 3;
  s.val[0] = vals;
  s.threads = 1;
  s.general = 1; /* dgeev path */
  s.stop_on_error = 1;
  flapdyn_err err;
  flapdyn_err_clear(&err);
  force_info = 1;
  int st = flapdyn_sweep(&s, wr, wi, ab, NULL, NULL, &err);
  force_info = 0;
  assert_int_equal(st, FLAPDYN_ENOCONV);
  assert_true(err.msg[0] != '\0');
  /* default: the failing points are recorded and get NaN, the sweep succeeds */
  s.stop_on_error = 0;
  flapdyn_sweep_info info;
  force_info = 1;
  st = flapdyn_sweep(&s, wr, wi, ab, &info, NULL, &err);
  force_info = 0;
  assert_int_equal(st, FLAPDYN_OK);
  assert_true(info.failed >= 1);
  assert_true(isnan(ab[0]));
}

/* ------------------------------------------------------------ interrupts */

static int rhs_decay(double t, const double *y, double *dydt, void *ctx) {
  (void)t;
  (void)ctx;
  dydt[0] = -y[0];
  return FLAPDYN_OK;
}

static void ode_polls_interrupt(void **state) {
  (void)state;
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.hmax = 1e-4;         /* 1e8 steps to the end: only an interrupt stops it */
  o.max_steps = 1000000000;
  double y0[1] = {1}, t[2] = {0, 1e4}, Y[2];
  flapdyn_ode_stats stats;
  flapdyn_err err;
  flapdyn_err_clear(&err);
  flapdyn_interrupt();
  int st = flapdyn_ode_solve(1, rhs_decay, NULL, y0, 2, t, Y, &o, &stats, NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
  assert_true(stats.steps < 1000); /* stopped at once, not at the end */
}

static flapdyn_rot3 rot_model(void) {
  flapdyn_rot3 m;
  flapdyn_rot3_init(&m);
  for (int i = 0; i < 3; i++) {
    m.I[4 * i] = 1e-9;
    m.D[4 * i] = -1e-9;
  }
  return m;
}

static void rot3_polls_interrupt(void **state) {
  (void)state;
  flapdyn_rot3 m = rot_model();
  flapdyn_err err;
  flapdyn_err_clear(&err);
  assert_int_equal(flapdyn_rot3_check(&m, &err), FLAPDYN_OK);
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.hmax = 1e-4;
  o.max_steps = 1000000000;
  double x0[6] = {1, 0, 0, 0, 0, 0}, t[2] = {0, 1e4}, X[12];
  flapdyn_ode_stats stats;
  flapdyn_interrupt();
  int st = flapdyn_rot3_simulate(&m, x0, 2, t, &o, X, NULL, &stats, NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
}

static void rot3_batch_polls_interrupt(void **state) {
  (void)state;
  flapdyn_rot3 m = rot_model();
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  o.hmax = 1e-4;
  o.max_steps = 1000000000;
  double X0[4 * 6] = {1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0, 0, 0};
  double Xf[4 * 6];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  flapdyn_interrupt();
  int st = batch(&m, 4, X0, 0, 1e4, &o, 2, 0.02, Xf, NULL, NULL, NULL, NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
}

/* ------------------------------------------------------------ out of memory */

static flapdyn_rot3 rot_delay_model(void) {
  flapdyn_rot3 m = rot_model();
  m.delay = 0.01; /* the history is kept (and grown by realloc) from t0 on */
  return m;
}

/* A batch whose run cannot start (its delay history cannot be allocated)
   stops, naming the run, the cause and the time -- with keep_going too (out
   of memory is not a per-run failure) -- and the next batch works. */
static void rot3_batch_start_nomem(void **state) {
  (void)state;
  flapdyn_rot3 m = rot_delay_model();
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  double X0[2 * 6] = {1, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0}, Xf[2 * 6];
  int status[2] = {-1, -1};
  double t_fail[2];
  flapdyn_batch_fail keep = {1, status, t_fail, 0};
  flapdyn_batch_fail *policies[2] = {NULL, &keep};
  for (int k = 0; k < 2; k++) {
    flapdyn_err err;
    flapdyn_err_clear(&err);
    fail_reallocs = 1;
    failed_reallocs = 0;
    flapdyn_rot3_batch_spec bs = {&m, 2, X0, 0.5, 1.5, &o, 1, 0.02, Xf, NULL, NULL, NULL,
                                  policies[k]};
    int st = flapdyn_rot3_batch(&bs, NULL, &err);
    fail_reallocs = 0;
    assert_int_equal(failed_reallocs, 1);
    assert_int_equal(st, FLAPDYN_ENOMEM);
    assert_int_equal(err.code, FLAPDYN_ENOMEM);
    assert_msg(&err, "run 1: delay history: out of memory at t = 0.5 s");
  }
  assert_int_equal(keep.nfailed, 0);
  /* real realloc again: p = p0 e^-1, phi = p0 (1 - e^-1) at t1 - t0 = 1 s */
  flapdyn_err err;
  flapdyn_err_clear(&err);
  flapdyn_rot3_batch_spec bs = {&m, 2, X0, 0.5, 1.5, &o, 1, 0.02, Xf, NULL, NULL, NULL, &keep};
  assert_int_equal(flapdyn_rot3_batch(&bs, NULL, &err), FLAPDYN_OK);
  for (int i = 0; i < 2; i++) {
    double p0 = X0[6 * i];
    assert_true(fabs(Xf[6 * i] - p0 * exp(-1.0)) < 1e-7 * p0);
    assert_true(fabs(Xf[6 * i + 3] - p0 * (1 - exp(-1.0))) < 1e-7 * p0);
    assert_int_equal(status[i], FLAPDYN_OK);
  }
}

/* The same start failure in a single run: the same message. */
static void rot3_simulate_start_nomem(void **state) {
  (void)state;
  flapdyn_rot3 m = rot_delay_model();
  flapdyn_ode_opts o;
  flapdyn_ode_defaults(&o);
  double x0[6] = {1, 0, 0, 0, 0, 0}, t[2] = {0.25, 1}, X[12];
  flapdyn_err err;
  flapdyn_err_clear(&err);
  fail_reallocs = 1;
  failed_reallocs = 0;
  int st = flapdyn_rot3_simulate(&m, x0, 2, t, &o, X, NULL, NULL, NULL, &err);
  fail_reallocs = 0;
  assert_int_equal(failed_reallocs, 1);
  assert_int_equal(st, FLAPDYN_ENOMEM);
  assert_msg(&err, "delay history: out of memory at t = 0.25 s");
}

static void sweep_polls_interrupt(void **state) {
  (void)state;
  enum { NP = 20000 };
  static double vals[NP], wr[2 * NP], wi[2 * NP], ab[NP];
  for (int i = 0; i < NP; i++) vals[i] = i;
  double D[4] = {0, 0, 1, 0};
  flapdyn_sweep_spec s;
  memset(&s, 0, sizeof s);
  s.n = 2;
  s.A0 = A2;
  s.ndir = 1;
  s.D[0] = D;
  s.nval[0] = NP;
  s.val[0] = vals;
  s.threads = 2;
  flapdyn_err err;
  flapdyn_err_clear(&err);
  flapdyn_interrupt();
  int st = flapdyn_sweep(&s, wr, wi, ab, NULL, NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test_teardown(eig_noconv, teardown),
    cmocka_unit_test_teardown(eig_illegal_argument, teardown),
    cmocka_unit_test_teardown(eig_nonfinite, teardown),
    cmocka_unit_test_teardown(care_schur_fails, teardown),
    cmocka_unit_test_teardown(care_no_stabilising_solution, teardown),
    cmocka_unit_test_teardown(lyap_schur_fails, teardown),
    cmocka_unit_test_teardown(sweep_general_noconv, teardown),
    cmocka_unit_test_teardown(ode_polls_interrupt, teardown),
    cmocka_unit_test_teardown(rot3_polls_interrupt, teardown),
    cmocka_unit_test_teardown(rot3_batch_polls_interrupt, teardown),
    cmocka_unit_test_teardown(sweep_polls_interrupt, teardown),
    cmocka_unit_test_teardown(rot3_batch_start_nomem, teardown),
    cmocka_unit_test_teardown(rot3_simulate_start_nomem, teardown),
    cmocka_unit_test_teardown(eig_large_interruptible, teardown),
    cmocka_unit_test_teardown(xerbla_is_an_error, teardown),
    cmocka_unit_test_teardown(xerbla_is_thread_local, teardown),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
