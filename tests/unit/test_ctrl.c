/* test_ctrl.c -- unit tests of flapdyn_ctrl.h (sweeps, small eigenvalues,
   transitions, PBH, Lyapunov, CARE, pole placement).  Reference values: LAPACK
   dgeev (a second method), closed forms (2x2 discriminants, scalar and
   double-integrator Riccati solutions), residuals of the defining
   equations, and 50-digit mpmath / scipy numbers (tests/ref/care_place_ref.py). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_eig.h"
#include "flapdyn_lqrn.h"
#include "flapdyn_sweep.h"

static double urand(unsigned *s) {
  *s = *s * 1103515245u + 12345u;
  return ((*s >> 8) & 0xffffff) / 16777216.0;
}

/* the paper's attitude model from Eq. 1 and Tables 3-4 (spec s2, s6) */
static void attitude(double *A, double *B) {
  double Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12;
  double det = Ixx * Izz - Ixz * Ixz;
  double C1 = Ixz / det, C2 = Ixx / det, C3 = 1 / Iyy, C4 = Izz / det;
  double Lp = -7.55e-12, Mq = -3.77e-12, Nr = -26.55e-12, Ld = 1.22e-8, Mb = 1.63e-8, Nd = 1.63e-8;
  memset(A, 0, 36 * sizeof *A);
  memset(B, 0, 18 * sizeof *B);
  A[0] = C4 * Lp; A[2] = C1 * Nr; A[7] = C3 * Mq; A[12] = C1 * Lp; A[14] = C2 * Nr;
  A[18] = 1; A[25] = 1; A[32] = 1;
  B[0] = C4 * Ld; B[1] = C1 * Nd; B[5] = C3 * Mb; B[6] = C1 * Ld; B[7] = C2 * Nd;
}

/* |mine - ref| <= 1e-10 |ref| + 1e-13 ||A|| for every eigenvalue whose
   nearest other eigenvalue is farther than 1e-6 ||A|| (near-defective ones
   are ill-conditioned for any method: checked to 1e-6 ||A||). */
static void compare_eigs(size_t n, const double *wr, const double *wi, const double *rr,
                         const double *ri, double nrm, int *nclose) {
  for (size_t i = 0; i < n; i++) {
    double gap = HUGE_VAL;
    for (size_t j = 0; j < n; j++)
      if (j != i) gap = fmin(gap, hypot(rr[i] - rr[j], ri[i] - ri[j]));
    double d = hypot(wr[i] - rr[i], wi[i] - ri[i]);
    if (gap > 1e-6 * nrm) {
      if (!(d <= 1e-10 * hypot(rr[i], ri[i]) + 1e-13 * nrm))
        fail_msg("eigenvalue %zu: %.17g%+.17gi vs dgeev %.17g%+.17gi", i, wr[i], wi[i], rr[i], ri[i]);
    } else {
      (*nclose)++;
      assert_true(d <= 1e-6 * nrm);
    }
  }
}

static void dgeev_sorted(size_t n, const double *M, double *rr, double *ri) {
  double c[FLAPDYN_SMALL_EIG_MAXN * FLAPDYN_SMALL_EIG_MAXN];
  memcpy(c, M, sizeof(double) * n * n);
  assert_int_equal(LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)n, c, (lapack_int)n, rr,
                                 ri, NULL, 1, NULL, 1), 0);
  flapdyn_eig_sort(n, rr, ri);
}

static void test_small_eig_random(void **state) {
  (void)state;
  unsigned s = 7;
  int nclose = 0;
  for (int t = 0; t < 3000; t++) {
    size_t n = 1 + (size_t)t % FLAPDYN_SMALL_EIG_MAXN;
    double M[FLAPDYN_SMALL_EIG_MAXN * FLAPDYN_SMALL_EIG_MAXN], a[FLAPDYN_SMALL_EIG_MAXN * FLAPDYN_SMALL_EIG_MAXN];
    double nrm = 0;
    for (size_t i = 0; i < n * n; i++) {
      /* entries spread over 6 decades, some zeros */
      M[i] = urand(&s) < 0.2 ? 0 : (urand(&s) - 0.5) * pow(10, 6 * urand(&s) - 3);
      nrm += M[i] * M[i];
    }
    nrm = sqrt(nrm);
    if (nrm == 0) continue;
    double wr[16], wi[16], rr[16], ri[16];
    memcpy(a, M, sizeof(double) * n * n);
    assert_int_equal(flapdyn_small_eig(n, a, wr, wi), FLAPDYN_OK);
    flapdyn_eig_sort(n, wr, wi);
    dgeev_sorted(n, M, rr, ri);
    compare_eigs(n, wr, wi, rr, ri, nrm, &nclose);
  }
}

/* Random Eq. 9 gains on the paper's attitude model: sweep path vs dgeev. */
static void test_sweep_attitude_vs_dgeev(void **state) {
  (void)state;
  double A[36], B[18];
  attitude(A, B);
  /* directions of k2 (K[0][3]), k4 (K[2][4]), k6 (K[1][5]) */
  double D[3][36];
  memset(D, 0, sizeof D);
  for (int i = 0; i < 6; i++) {
    D[0][i * 6 + 3] = B[i * 3 + 0];
    D[1][i * 6 + 4] = B[i * 3 + 2];
    D[2][i * 6 + 5] = B[i * 3 + 1];
  }
  enum { NV = 23 };
  double v[3][NV];
  unsigned s = 11;
  for (int d = 0; d < 3; d++)
    for (int i = 0; i < NV; i++) v[d][i] = -pow(10, -7 + 7 * urand(&s)) * (urand(&s) < 0.1 ? -1 : 1);
  flapdyn_sweep_spec sp;
  memset(&sp, 0, sizeof sp);
  sp.n = 6;
  sp.A0 = A;
  sp.ndir = 3;
  sp.threads = 2;
  for (int d = 0; d < 3; d++) {
    sp.D[d] = D[d];
    sp.nval[d] = NV;
    sp.val[d] = v[d];
  }
  size_t np = NV * NV * NV;
  double *wr = malloc(sizeof(double) * np * 6), *wi = malloc(sizeof(double) * np * 6);
  double *ab = malloc(sizeof(double) * np);
  assert_non_null(wr);
  assert_non_null(wi);
  assert_non_null(ab);
  flapdyn_sweep_info info;
  flapdyn_err err;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, &info, NULL, &err), FLAPDYN_OK);
  assert_int_equal(info.npoints, np);
  assert_int_equal(info.nblocks, 2); /* pitch (q, theta) and roll/yaw (p, r, phi, psi) */
  assert_int_equal(info.largest_block, 4);
  int nclose = 0;
  for (size_t j = 0; j < np; j++) {
    size_t i1 = j / (NV * NV), i2 = (j / NV) % NV, i3 = j % NV;
    double M[36], nrm = 0;
    for (int k = 0; k < 36; k++) {
      M[k] = A[k] + v[0][i1] * D[0][k] + v[1][i2] * D[1][k] + v[2][i3] * D[2][k];
      nrm += M[k] * M[k];
    }
    nrm = sqrt(nrm);
    double rr[6], ri[6];
    dgeev_sorted(6, M, rr, ri);
    compare_eigs(6, wr + 6 * j, wi + 6 * j, rr, ri, nrm, &nclose);
    assert_true(ab[j] == wr[6 * j + 5]);
  }
  assert_true(nclose < (int)(np * 6 / 10)); /* few near-defective points */
  free(wr);
  free(wi);
  free(ab);
}

static void test_sweep_errors(void **state) {
  (void)state;
  double A[4] = {1, 2, 3, NAN}, D[4] = {0}, v[2] = {0, 1}, wr[4], wi[4], ab[2];
  flapdyn_sweep_spec sp;
  memset(&sp, 0, sizeof sp);
  sp.n = 2;
  sp.A0 = A;
  sp.ndir = 1;
  sp.D[0] = D;
  sp.nval[0] = 2;
  sp.val[0] = v;
  flapdyn_err err;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "A[2][2]"));
  A[3] = 0;
  sp.ndir = 4;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_EINVAL);
  sp.ndir = 1;
  sp.threads = -1;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_EINVAL);
  sp.threads = 1;
  D[0] = 1e308;
  v[1] = 1e308; /* A + p D overflows at point 2 */
  sp.stop_on_error = 1;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_ENONFINITE);
  /* by default a failed point is recorded (NaN row, status) and the sweep goes on */
  sp.stop_on_error = 0;
  int pst[2] = {-1, -1};
  sp.point_status = pst;
  flapdyn_sweep_info info;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, &info, NULL, &err), FLAPDYN_OK);
  assert_int_equal(info.failed, 1);
  assert_int_equal(pst[0], FLAPDYN_OK);
  assert_int_equal(pst[1], FLAPDYN_ENONFINITE);
  assert_true(isnan(ab[1]) && isfinite(ab[0]));
  sp.point_status = NULL;
  flapdyn_interrupt();
  D[0] = 1;
  v[1] = 1;
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_EINTR);
  flapdyn_interrupt_clear();
  assert_int_equal(flapdyn_sweep(&sp, wr, wi, ab, NULL, NULL, &err), FLAPDYN_OK);
}

/* s^2 + 2 s + p: roots -1 +- sqrt(1 - p): unstable for p < 0, merge at p = 1. */
static void test_transitions_closed_form(void **state) {
  (void)state;
  double A0[4] = {-2, 0, 1, 0}, D[4] = {0, -1, 0, 0};
  double v[101];
  for (int i = 0; i <= 100; i++) v[i] = -1 + 3.0 * i / 100.0 + 0.0123;
  flapdyn_transition tr[8];
  size_t n = 0;
  flapdyn_err err;
  assert_int_equal(flapdyn_transitions(2, A0, D, 101, v, 1e-12, tr, 8, &n, &err), FLAPDYN_OK);
  assert_int_equal(n, 2);
  assert_int_equal(tr[0].kind, FLAPDYN_TR_STABLE);
  assert_true(fabs(tr[0].p - 0) < 1e-12);
  assert_int_equal(tr[1].kind, FLAPDYN_TR_OSCILLATORY);
  assert_true(fabs(tr[1].p - 1) < 1e-10);
  assert_true(fabs(tr[1].re + 1) < 1e-4); /* double root -1 (sqrt-sensitive) */
  /* decreasing grid: the pair splits, then the system becomes unstable */
  double w[101];
  for (int i = 0; i <= 100; i++) w[i] = v[100 - i];
  assert_int_equal(flapdyn_transitions(2, A0, D, 101, w, 1e-12, tr, 8, &n, &err), FLAPDYN_OK);
  assert_int_equal(n, 2);
  assert_int_equal(tr[0].kind, FLAPDYN_TR_REAL);
  assert_int_equal(tr[1].kind, FLAPDYN_TR_UNSTABLE);
  /* Hopf crossing: [[a, -1], [1, a]] with a = p: eigenvalues p +- i */
  double H0[4] = {0, -1, 1, 0}, HD[4] = {1, 0, 0, 1}, h[3] = {-1, 0.3, 2};
  assert_int_equal(flapdyn_transitions(2, H0, HD, 3, h, 1e-12, tr, 8, &n, &err), FLAPDYN_OK);
  assert_int_equal(n, 1);
  assert_int_equal(tr[0].kind, FLAPDYN_TR_UNSTABLE);
  assert_true(fabs(tr[0].p) < 1e-13);
  assert_true(fabs(tr[0].im - 1) < 1e-12);
  double bad[3] = {0, 1, 1};
  assert_int_equal(flapdyn_transitions(2, H0, HD, 3, bad, 1e-12, tr, 8, &n, &err), FLAPDYN_EINVAL);
}

static void test_pbh(void **state) {
  (void)state;
  /* diag(-1, -2, 3), B = (1, 0, 1)': mode -2 is uncontrollable */
  double A[9] = {-1, 0, 0, 0, -2, 0, 0, 0, 3}, B[3] = {1, 0, 1};
  double wr[3], wi[3], s[3];
  int unc[3];
  flapdyn_err err;
  assert_int_equal(flapdyn_pbh(3, 1, A, B, 1e-9, wr, wi, s, unc, &err), FLAPDYN_OK);
  assert_true(unc[0] == 1 && unc[1] == 0 && unc[2] == 0);
  assert_true(wr[0] == -2); /* sorted: -2, -1, 3 */
  assert_true(s[0] < 1e-15);
  assert_true(s[1] > 1e-3 && s[2] > 1e-3);
  double Bn[3] = {1, 0, NAN};
  assert_int_equal(flapdyn_pbh(3, 1, A, Bn, 1e-9, wr, wi, s, unc, &err), FLAPDYN_EDOM);
  /* a repeated eigenvalue: A = 0 (2x2), B = (1, 0)': one of the two zero modes is uncontrollable */
  double Z[4] = {0, 0, 0, 0}, b1[2] = {1, 0};
  assert_int_equal(flapdyn_pbh(2, 1, Z, b1, 1e-9, wr, wi, s, unc, &err), FLAPDYN_OK);
  assert_int_equal(unc[0] + unc[1], 1);
}

static void test_lyap(void **state) {
  (void)state;
  double a = -3, c = 5, x;
  flapdyn_err err;
  assert_int_equal(flapdyn_lyap(1, &a, &c, &x, &err), FLAPDYN_OK);
  assert_true(fabs(x - 5.0 / 6.0) < 1e-15);
  /* random stable 5x5: residual */
  unsigned s = 3;
  double A[25], C[25], X[25];
  for (int i = 0; i < 25; i++) A[i] = urand(&s) - 0.5;
  for (int i = 0; i < 5; i++) A[i * 6] -= 3;
  for (int i = 0; i < 5; i++)
    for (int j = 0; j <= i; j++) C[i * 5 + j] = C[j * 5 + i] = urand(&s) + (i == j ? 2 : 0);
  assert_int_equal(flapdyn_lyap(5, A, C, X, &err), FLAPDYN_OK);
  for (int i = 0; i < 5; i++)
    for (int j = 0; j < 5; j++) {
      double r = C[i * 5 + j];
      for (int k = 0; k < 5; k++) r += A[k * 5 + i] * X[k * 5 + j] + X[i * 5 + k] * A[k * 5 + j];
      assert_true(fabs(r) < 1e-13);
    }
  double Z[4] = {0, 1, -1, 0}, C2[4] = {1, 0, 0, 1}, X2[4];
  assert_int_equal(flapdyn_lyap(2, Z, C2, X2, &err), FLAPDYN_ESING);
}

static void test_care_closed_forms(void **state) {
  (void)state;
  flapdyn_err err;
  /* scalar: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2 */
  double a = 2, b = 3, q = 5, r = 7, P, K, wr, wi, res;
  assert_int_equal(flapdyn_care(1, 1, &a, &b, &q, &r, 2, &P, &K, &wr, &wi, &res, &err), FLAPDYN_OK);
  double Pc = r * (a + sqrt(a * a + b * b * q / r)) / (b * b);
  assert_true(fabs(P - Pc) < 1e-14 * Pc);
  assert_true(fabs(K + b * Pc / r) < 1e-14 * fabs(b * Pc / r));
  assert_true(fabs(wr + sqrt(a * a + b * b * q / r)) < 1e-13);
  assert_true(res < 1e-14);
  /* double integrator, Q = I, R = 1: P = [[sqrt3, 1], [1, sqrt3]], K = -[1, sqrt3] */
  double A[4] = {0, 1, 0, 0}, B[2] = {0, 1}, Q[4] = {1, 0, 0, 1}, R = 1, P2[4], K2[2], w2r[2], w2i[2];
  assert_int_equal(flapdyn_care(2, 1, A, B, Q, &R, 2, P2, K2, w2r, w2i, &res, &err), FLAPDYN_OK);
  double s3 = sqrt(3.0);
  assert_true(fabs(P2[0] - s3) < 1e-13 && fabs(P2[1] - 1) < 1e-13 && fabs(P2[2] - 1) < 1e-13 &&
              fabs(P2[3] - s3) < 1e-13);
  assert_true(fabs(K2[0] + 1) < 1e-13 && fabs(K2[1] + s3) < 1e-13);
  assert_true(res < 1e-13);
  /* closed loop s^2 + sqrt3 s + 1: -sqrt3/2 +- i/2 */
  assert_true(fabs(w2r[0] + s3 / 2) < 1e-13 && fabs(fabs(w2i[0]) - 0.5) < 1e-13);
  /* no stabilising solution: unstable and uncontrollable */
  double a1 = 1, b0 = 0, q1 = 1, r1 = 1;
  assert_int_equal(flapdyn_care(1, 1, &a1, &b0, &q1, &r1, 2, &P, &K, &wr, &wi, &res, &err),
                   FLAPDYN_ENOCONV);
  assert_non_null(strstr(err.msg, "stabilising"));
  double rneg = -1;
  assert_int_equal(flapdyn_care(1, 1, &a, &b, &q, &rneg, 2, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
  double Qns[4] = {1, 2, 0, 1};
  assert_int_equal(flapdyn_care(2, 1, A, B, Qns, &R, 2, P2, K2, w2r, w2i, &res, &err), FLAPDYN_EINVAL);
}

static void test_place_attitude(void **state) {
  (void)state;
  double A[36], B[18], K[18], ar[6], ai[6], cond;
  attitude(A, B);
  double pr[6] = {-10, -20, -30, -5, -5, -40}, pi[6] = {0, 0, 0, 3, -3, 0};
  flapdyn_err err;
  int st = flapdyn_place(6, 3, A, B, pr, pi, 50, K, ar, ai, &cond, &err);
  if (st) fail_msg("place: %s", err.msg);
  /* independent check: eigenvalues of A + B K by dgeev */
  double M[36], rr[6], ri[6];
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      double s = A[i * 6 + j];
      for (int k = 0; k < 3; k++) s += B[i * 3 + k] * K[k * 6 + j];
      M[i * 6 + j] = s;
    }
  dgeev_sorted(6, M, rr, ri);
  double er[6] = {-40, -30, -20, -10, -5, -5}, ei[6] = {0, 0, 0, 0, 3, -3};
  for (int i = 0; i < 6; i++)
    assert_true(hypot(rr[i] - er[i], ri[i] - ei[i]) <= 1e-8 * hypot(er[i], ei[i]));
  assert_true(cond >= 1 && cond < 1e8);
  /* a pole without its conjugate */
  pi[4] = 1;
  assert_int_equal(flapdyn_place(6, 3, A, B, pr, pi, 50, K, ar, ai, &cond, &err), FLAPDYN_EINVAL);
  /* uncontrollable: only the barPhi column (pitch) */
  double Bp[6] = {0, B[5], 0, 0, 0, 0}, Kp[6];
  double qr[6] = {-1, -2, -3, -4, -5, -6}, qi[6] = {0};
  assert_int_not_equal(flapdyn_place(6, 1, A, Bp, qr, qi, 50, Kp, ar, ai, &cond, &err), FLAPDYN_OK);
}

/* ---- issue 11: badly scaled Riccati problems and complex-pair placement.
   Reference numbers from tests/ref/care_place_ref.py: Newton-Kleinman in
   50-digit mpmath (from scipy's solution as a stabilising start, or the
   previous R's gain where scipy fails), and scipy.signal.place_poles (YT).
   The matrices are those the script holds (the models as flapdyn built
   them, printed with %.17g). */

/* ||A'P + PA - P G P + Q||_F / (||Q||_F + 2 ||A'P||_F + ||P G P||_F), G =
   B R^-1 B' for diagonal R, computed here (not by the solver) */
static double riccati_relres(int n, int m, const double *A, const double *B, const double *Q,
                             const double *Rd, const double *P) {
  double G[144], AP[144], GP[144];
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double g = 0, ap = 0;
      for (int k = 0; k < m; k++) g += B[i * m + k] * B[j * m + k] / Rd[k];
      for (int k = 0; k < n; k++) ap += A[k * n + i] * P[k * n + j];
      G[i * n + j] = g;
      AP[i * n + j] = ap;
    }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0;
      for (int k = 0; k < n; k++) s += G[i * n + k] * P[k * n + j];
      GP[i * n + j] = s;
    }
  double nr = 0, nq = 0, nap = 0, npgp = 0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0;
      for (int k = 0; k < n; k++) s += P[i * n + k] * GP[k * n + j];
      double r = AP[i * n + j] + AP[j * n + i] - s + Q[i * n + j];
      nr += r * r;
      nq += Q[i * n + j] * Q[i * n + j];
      nap += AP[i * n + j] * AP[i * n + j];
      npgp += s * s;
    }
  return sqrt(nr) / (sqrt(nq) + 2 * sqrt(nap) + sqrt(npgp));
}

static double relerr(int k, const double *x, const double *ref) {
  double d = 0, r = 0;
  for (int i = 0; i < k; i++) {
    d += (x[i] - ref[i]) * (x[i] - ref[i]);
    r += ref[i] * ref[i];
  }
  return sqrt(d / r);
}

/* the pitch/forward subsystem of issue 11 (u, q, theta), Q = I, R = 1e-4 .. 1e12 */
static void test_care_pitch_R_sweep(void **state) {
  (void)state;
  double A[9] = {-5.5274, 0, 9.81, -3146, -7.4498, 0, 0, 1, 0}, B[3] = {0, 1, 0};
  double Q[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  static const struct { int e; double K[3]; } ref[] = {
      {-4, {1.1392171891992811e+3, -1.1132175651596684e+2, -2.0255915585927525e+3}},
      {-2, {7.9073729635026427e+2, -4.697782630332443e+1, -1.4034334924871667e+3}},
      {0, {7.8145157420895025e+2, -4.5751068640933229e+1, -1.3869164520549163e+3}},
      {2, {7.8135614494666515e+2, -4.5738572353832495e+1, -1.3867467168049664e+3}},
      {4, {7.8135519038557565e+2, -4.5738447367176776e+1, -1.3867450189759936e+3}},
      {6, {7.8135518083993789e+2, -4.573844611730784e+1, -1.3867450019976562e+3}},
      {8, {7.8135518074448151e+2, -4.573844610480915e+1, -1.3867450018278729e+3}},
      {10, {7.8135518074352695e+2, -4.5738446104684163e+1, -1.386745001826175e+3}},
      {12, {7.813551807435174e+2, -4.5738446104682913e+1, -1.386745001826158e+3}},
  };
  for (size_t c = 0; c < sizeof ref / sizeof ref[0]; c++) {
    double R = pow(10.0, ref[c].e), P[9], K[3], wr[3], wi[3], res;
    flapdyn_err err;
    int st = flapdyn_care(3, 1, A, B, Q, &R, 4, P, K, wr, wi, &res, &err);
    if (st) fail_msg("R = 1e%d: %s", ref[c].e, err.msg);
    /* flapdyn's K = -R^-1 B'P: the script prints -K of u = -K x, i.e. the same */
    double e = relerr(3, K, ref[c].K), rr = riccati_relres(3, 1, A, B, Q, &R, P);
    if (e > 1e-10 || rr > 1e-13 || res > 1e-13 || wr[2] >= 0)
      fail_msg("R = 1e%d: K error %.3g, residual %.3g (solver %.3g), abscissa %g", ref[c].e, e, rr, res, wr[2]);
  }
  /* the same through the batch entry, which must use the same solver */
  double qd[27], rd[9], Kb[27], Pb[81], resb[9];
  for (int c = 0; c < 9; c++) {
    for (int i = 0; i < 3; i++) qd[c * 3 + i] = 1;
    rd[c] = pow(10.0, ref[c].e);
  }
  flapdyn_err err;
  int st = flapdyn_lqrn_care_batch(3, 1, A, B, 9, qd, rd, NULL, 4, 2, Kb, Pb, resb, NULL, &err);
  if (st) fail_msg("batch: %s", err.msg);
  for (int c = 0; c < 9; c++) {
    double R = rd[c];
    assert_true(relerr(3, Kb + 3 * c, ref[c].K) <= 1e-10 && resb[c] <= 1e-13);
    /* the P returned with item c is the one its K and residual belong to */
    assert_true(riccati_relres(3, 1, A, B, Q, &R, Pb + 9 * c) <= 1e-13);
    for (int j = 0; j < 3; j++) {
      double kj = 0;
      for (int i = 0; i < 3; i++) kj -= B[i] * Pb[9 * c + i * 3 + j] / R;
      assert_true(fabs(kj - Kb[3 * c + j]) <= 1e-12 * (fabs(kj) + 1e-300) + 1e-300);
    }
  }
}

/* the drosophila and a hawkmoth-sized 8-state hover model, Q = I, R = I */
static void test_care_hover_models(void **state) {
  (void)state;
  static const double A_dro[64] = {
      -5.5273659839100153, 0, 0, 9.8100000000000005, 0, 0, 0, 0,
      0, -4.1940719253235734, 0, 0, 0, 0, 0, 0,
      -3146.0106785890994, 0, -7.4498163709746459, 0, 0, 0, 0, 0,
      0, 0, 1, 0, 0, 0, 0, 0,
      0, 0, 0, 0, -4.3097161641991626, 0, 0, -9.8100000000000005,
      0, 0, 0, 0, 6668.518920085593, -40.567669585353599, -89.23956191744476, 0,
      0, 0, 0, 0, 4171.6405147559644, -25.378009129097919, -142.6526818314407, 0,
      0, 0, 0, 0, 0, 1, 0, 0};
  static const double B_dro[24] = {0, 0, 0, 0, 0, 0, 0, 0, 32164.972052020305, 0, 0, 0, 0, 0, 0,
                                   65300.734142211149, 54701.522660198592, 0,
                                   40850.328454561786, 87442.371298947881, 0, 0, 0, 0};
  static const double K_dro[24] = {
      0, 0, 0, 0, 7.1207847887418758e-2, -9.9532341210721266e-1, 9.0553438305546888e-2, -2.0922725390010617,
      0, 0, 0, 0, 1.5763740010983018e-2, -9.0528663585014843e-2, -9.9426154330831433e-1, -1.9023569371369567e-1,
      -2.2206431163648249e-2, 0, -9.9982535388173112e-1, -1.8315183125455421, 0, 0, 0, 0};
  static const double A_hm[64] = {
      -3.5138730197242642, 0, 0, 9.8100000000000005, 0, 0, 0, 0,
      0, -2.3625895007492179, 0, 0, 0, 0, 0, 0,
      -46.851640262990195, 0, -1.9786483180456531, 0, 0, 0, 0, 0,
      0, 0, 1, 0, 0, 0, 0, 0,
      0, 0, 0, 0, -2.0275166881637947, 0, 0, -9.8100000000000005,
      0, 0, 0, 0, 90.111852807279789, -17.022875328930219, -11.079249345295533, 0,
      0, 0, 0, 0, 18.022370561455954, -3.4045750657860436, -22.158498690591067, 0,
      0, 0, 0, 0, 0, 1, 0, 0};
  static const double B_hm[24] = {0, 0, 0, 0, 0, 0, 0, 0, 1062.6792906368557, 0, 0, 0, 0, 0, 0,
                                  3102.8814813001509, 708.45286042457042, 0,
                                  620.57629626003006, 1416.9057208491408, 0, 0, 0, 0};
  static const double K_hm[24] = {
      0, 0, 0, 0, 3.7467507193777162e-1, -9.9537381256155855e-1, 2.1198325073272654e-2, -2.9882231019097515,
      0, 0, 0, 0, 8.6812115989834682e-3, -2.0732867054710118e-2, -9.8425893975484943e-1, -6.2760443498178449e-2,
      -1.8215423535665593e-1, 0, -1.0003359837722332, -2.3364160888402196, 0, 0, 0, 0};
  const double *As[2] = {A_dro, A_hm}, *Bs[2] = {B_dro, B_hm}, *Ks[2] = {K_dro, K_hm};
  double Q[64] = {0}, R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, Rd[3] = {1, 1, 1};
  for (int i = 0; i < 8; i++) Q[i * 9] = 1;
  for (int c = 0; c < 2; c++) {
    double P[64], K[24], wr[8], wi[8], res;
    flapdyn_err err;
    int st = flapdyn_care(8, 3, As[c], Bs[c], Q, R, 4, P, K, wr, wi, &res, &err);
    if (st) fail_msg("%s: %s", c ? "hawkmoth-sized" : "drosophila", err.msg);
    double e = relerr(24, K, Ks[c]), rr = riccati_relres(8, 3, As[c], Bs[c], Q, Rd, P);
    if (e > 1e-10 || rr > 1e-13 || wr[7] >= 0)
      fail_msg("%s: K error %.3g, residual %.3g, abscissa %g", c ? "hawkmoth-sized" : "drosophila", e, rr, wr[7]);
  }
}

/* the attitude model with R = 1e-12 I (gains of 1e7): once reported as too
   ill-conditioned, it is an ordinary problem */
static void test_care_cheap_control(void **state) {
  (void)state;
  static const double A[36] = {-40.563477778099873, 0, -89.233976276376779, 0, 0, 0,
                               0, -7.450592885375495, 0, 0, 0, 0,
                               -25.375386850721082, 0, -142.64375298126512, 0, 0, 0,
                               1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
  static const double B[18] = {65546.281972558732, 54783.947770430939, 0, 0, 0, 32213.438735177868,
                               41003.9363680526, 87574.130832189127, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  static const double Kref[18] = {
      -9.9597491795728868e+5, 0, 8.9632371912451401e+4, -9.959749183254854e+6, 0, 8.9632371755648123e+5,
      -8.9632371638286159e+4, 0, -9.9597491688425841e+5, -8.9632371755648123e+5, 0, -9.959749183254854e+6,
      0, -1.0000000000791411e+6, 0, 0, -1.0e+7, 0};
  double Q[36] = {0}, R[9] = {0}, Rd[3] = {1e-12, 1e-12, 1e-12}, P[36], K[18], wr[6], wi[6], res;
  for (int i = 0; i < 6; i++) Q[i * 7] = i < 3 ? 1 : 100;
  for (int i = 0; i < 3; i++) R[i * 4] = 1e-12;
  flapdyn_err err;
  int st = flapdyn_care(6, 3, A, B, Q, R, 4, P, K, wr, wi, &res, &err);
  if (st) fail_msg("%s", err.msg);
  double e = relerr(18, K, Kref), rr = riccati_relres(6, 3, A, B, Q, Rd, P);
  if (e > 1e-10 || rr > 1e-13) fail_msg("K error %.3g, residual %.3g", e, rr);
}

/* flapdyn_care's fast first attempt (flapdyn_care_fast), both ways.
   Accepted: K within its estimated 8 eps ||K||_F of closed forms and of a
   50-digit mpmath solution.  Rejected: xval case 354 (P 1e-9..2.4e20, a
   fast unstable mode reached through B ~ 3e-5; mpmath reference, as
   tests/lua/test_control.lua) and case 557 (mixed units, R 1e-2..1e11):
   flapdyn_care then returns what the pencil's path alone returns, bit for
   bit, and that K matches mpmath. */
static void test_care_fast_path(void **state) {
  (void)state;
  flapdyn_err err;
  const double eps = 2.220446049250313e-16;
  double P[36], K[18], wr[6], wi[6], res;
  /* scalar: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2, K = -b P / r */
  double a = 2, b = 3, q = 5, r = 7;
  assert_int_equal(flapdyn_care_fast(1, 1, &a, &b, &q, &r, P, K, wr, wi, &res, &err), FLAPDYN_OK);
  double Kc = -b * (r * (a + sqrt(a * a + b * b * q / r)) / (b * b)) / r;
  if (fabs(K[0] - Kc) > 9 * eps * fabs(Kc)) fail_msg("scalar K %.17g vs %.17g", K[0], Kc);
  /* double integrator, Q = I, R = 1: K = -[1, sqrt 3] */
  double A2[4] = {0, 1, 0, 0}, B2[2] = {0, 1}, Q2[4] = {1, 0, 0, 1}, R2 = 1;
  assert_int_equal(flapdyn_care_fast(2, 1, A2, B2, Q2, &R2, P, K, wr, wi, &res, &err), FLAPDYN_OK);
  double K2c[2] = {-1, -sqrt(3.0)};
  if (relerr(2, K, K2c) > 9 * eps) fail_msg("double integrator K error %.3g", relerr(2, K, K2c));
  /* the pitch/forward subsystem of issue 11, Q = I, R = 1e-4 .. 1e12
     (mpmath, test_care_pitch_R_sweep): where accepted, K within the bound */
  static const double A3[9] = {-5.5274, 0, 9.81, -3146, -7.4498, 0, 0, 1, 0}, B3[3] = {0, 1, 0};
  static const double Q3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  static const struct { int e; double K[3]; } ref3[] = {
      {-4, {1.1392171891992811e+3, -1.1132175651596684e+2, -2.0255915585927525e+3}},
      {0, {7.8145157420895025e+2, -4.5751068640933229e+1, -1.3869164520549163e+3}},
      {4, {7.8135519038557565e+2, -4.5738447367176776e+1, -1.3867450189759936e+3}},
      {8, {7.8135518074448151e+2, -4.573844610480915e+1, -1.3867450018278729e+3}},
      {12, {7.813551807435174e+2, -4.5738446104682913e+1, -1.386745001826158e+3}},
  };
  int accepted = 0;
  for (size_t c = 0; c < sizeof ref3 / sizeof ref3[0]; c++) {
    double R3 = pow(10.0, ref3[c].e);
    if (flapdyn_care_fast(3, 1, A3, B3, Q3, &R3, P, K, wr, wi, &res, &err) != FLAPDYN_OK) continue;
    accepted++;
    if (relerr(3, K, ref3[c].K) > 9 * eps)
      fail_msg("pitch R = 1e%d: K error %.3g vs mpmath", ref3[c].e, relerr(3, K, ref3[c].K));
  }
  if (accepted < 3) fail_msg("pitch subsystem: %d of 5 accepted", accepted);
  /* rejected: xval case 354 */
  static const double A5[25] = {-0.002958981991893037, 0, 0, 0, 0,
                                -5.872393057483718e-09, -0.017937190842731245, -10101.712877976446,
                                -0.007022052083470524, 0, 0, 0.6560932554387297, 599.3112335525171, 0, 0,
                                0, 0, 0, 1634076.0796391934, 86585.74645810996,
                                0, 0, 0, 367408.4968682625, -345.28486669530923};
  static const double B5[5] = {-0.0007609088029587495, -14264.896577348489, -74857.71046899202,
                               2.6837627245229922e-05, 6.731354192252737e-06};
  static const double K5ref[5] = {-1.1738848227393566e-9, 1.4239818525788362e-3, -4.9951192017570841e-2,
                                  -1.2188492559880945e+11, -6.3819069334389653e+9};
  double Q5[25] = {0}, R5 = 53030.70167677562;
  const double q5[5] = {0.08022708855472693, 0.10895056771736772, 67.8384781833416, 0.0016519920997131933,
                        3.4446176721652058};
  for (int i = 0; i < 5; i++) Q5[i * 6] = q5[i];
  double Pp[36], Kp[18], wrp[6], wip[6], resp;
  K[0] = 12345;
  assert_int_equal(flapdyn_care_fast(5, 1, A5, B5, Q5, &R5, P, K, wr, wi, &res, &err), FLAPDYN_ENOCONV);
  assert_non_null(strstr(err.msg, "not accepted"));
  assert_true(K[0] == 12345); /* outputs untouched */
  assert_int_equal(flapdyn_care(5, 1, A5, B5, Q5, &R5, 4, P, K, wr, wi, &res, &err), FLAPDYN_OK);
  assert_int_equal(flapdyn_care_pencil(5, 1, A5, B5, Q5, &R5, 4, Pp, Kp, wrp, wip, &resp, &err), FLAPDYN_OK);
  assert_memory_equal(K, Kp, sizeof(double) * 5);
  assert_memory_equal(P, Pp, sizeof(double) * 25);
  assert_true(res == resp && memcmp(wr, wrp, sizeof(double) * 5) == 0);
  if (relerr(5, K, K5ref) > 1e-12) fail_msg("case 354 K error %.3g", relerr(5, K, K5ref));
  /* rejected: xval case 557 */
  static const double A6[36] = {31.45425489602447, 0, -0.060518645775407436, 0, 0, 0,
                                0, -5.992289172055064, 0, 0, 0, 0,
                                -7757.81032655423, 0, -37.761679611779556, 0, 0, 0,
                                424.99563663658614, 0, 0, 0, 0, 0,
                                0, 0.0004249956366365861, 0, 0, 0, 0,
                                0, 0, 24.35045629075189, 0, 0, 0};
  static const double B6[18] = {0.3092295107058414, 32.10191009485112, 0, 0, 0, 298.21035799911465,
                                369.5014549417032, 13194.757644798023, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  static const double K6ref[18] = {
      4.9907244244468581e-6, 0, -1.2141972074753897e-8, -2.9332550467337475e-7, 0, -5.3807180662502464e-9,
      -3.1416034629258742e+4, 0, 3.5055729599144128e+1, -2.6511372393442081e-4, 0, 1.3693224635338415e+1,
      0, -5.5466010418939254e-1, 0, 0, -5.7744652529261105e-1, 0};
  const double q6[6] = {14.301785078819767, 2.0762411581960567, 110.52632565288565, 0.012778304804349631,
                        2.09831289976792, 12.107017669856575};
  const double r6[3] = {148516065692.9374, 0.06456922243421875, 6.292840233941325};
  double Q6[36] = {0}, R6[9] = {0};
  for (int i = 0; i < 6; i++) Q6[i * 7] = q6[i];
  for (int i = 0; i < 3; i++) R6[i * 4] = r6[i];
  assert_int_equal(flapdyn_care_fast(6, 3, A6, B6, Q6, R6, P, K, wr, wi, &res, &err), FLAPDYN_ENOCONV);
  assert_int_equal(flapdyn_care(6, 3, A6, B6, Q6, R6, 4, P, K, wr, wi, &res, &err), FLAPDYN_OK);
  assert_int_equal(flapdyn_care_pencil(6, 3, A6, B6, Q6, R6, 4, Pp, Kp, wrp, wip, &resp, &err), FLAPDYN_OK);
  assert_memory_equal(K, Kp, sizeof(double) * 18);
  if (relerr(18, K, K6ref) > 1e-9) fail_msg("case 557 K error %.3g", relerr(18, K, K6ref));
}

/* place with a complex pair on the attitude model: no worse conditioned
   than scipy's YT (cond(X) = 2024.13918, tests/ref/care_place_ref.py) */
static void test_place_complex_cond(void **state) {
  (void)state;
  double A[36], B[18], K[18], ar[6], ai[6], cond;
  attitude(A, B);
  double pr[6] = {-1, -2, -1e3, -2e3, -1e5, -1e5}, pim[6] = {0, 0, 0, 0, 1e4, -1e4};
  flapdyn_err err;
  int st = flapdyn_place(6, 3, A, B, pr, pim, 50, K, ar, ai, &cond, &err);
  if (st) fail_msg("place: %s", err.msg);
  double M[36], rr[6], ri[6];
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      double s = A[i * 6 + j];
      for (int k = 0; k < 3; k++) s += B[i * 3 + k] * K[k * 6 + j];
      M[i * 6 + j] = s;
    }
  dgeev_sorted(6, M, rr, ri);
  double er[6] = {-1e5, -1e5, -2e3, -1e3, -2, -1}, ei[6] = {1e4, -1e4, 0, 0, 0, 0};
  for (int i = 0; i < 6; i++)
    if (hypot(rr[i] - er[i], ri[i] - ei[i]) > 1e-8 * hypot(er[i], ei[i]))
      fail_msg("pole %d: %g%+gi, expected %g%+gi", i, rr[i], ri[i], er[i], ei[i]);
  if (!(cond >= 1 && cond <= 2024.13918)) fail_msg("cond %.9g, scipy's YT 2024.13918", cond);
  /* m = n: X = I is optimal, cond 1 exactly (a pair in real form) */
  double A2[4] = {1, 2, 3, 4}, B2[4] = {2, 1, 0, 1}, K2[4], q2r[2] = {-1, -1}, q2i[2] = {2, -2};
  st = flapdyn_place(2, 2, A2, B2, q2r, q2i, 50, K2, ar, ai, &cond, &err);
  if (st) fail_msg("place m = n: %s", err.msg);
  assert_true(fabs(cond - 1) < 1e-12);
  assert_true(fabs(ar[0] + 1) < 1e-12 && fabs(fabs(ai[0]) - 2) < 1e-12);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_small_eig_random),
    cmocka_unit_test(test_sweep_attitude_vs_dgeev),
    cmocka_unit_test(test_sweep_errors),
    cmocka_unit_test(test_transitions_closed_form),
    cmocka_unit_test(test_pbh),
    cmocka_unit_test(test_lyap),
    cmocka_unit_test(test_care_closed_forms),
    cmocka_unit_test(test_care_pitch_R_sweep),
    cmocka_unit_test(test_care_hover_models),
    cmocka_unit_test(test_care_cheap_control),
    cmocka_unit_test(test_care_fast_path),
    cmocka_unit_test(test_place_complex_cond),
    cmocka_unit_test(test_place_attitude),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
