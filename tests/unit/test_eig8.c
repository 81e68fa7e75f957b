/* test_eig8.c -- the lockstep eigenvalue kernel (flapdyn_eig8) and the
   sweep that uses it, against LAPACK's dgeevx on generated matrices
   (cmocka).

   Bound: each eigenvalue mu_k of LAPACK (dgeevx, balancing 'B') has the
   error bound eps ||A_bal||_1 / rcond_k (LAPACK Users' Guide, "Error bounds
   for the nonsymmetric eigenproblem": EERRBD = EPSMCH * ABNRM / RCONDE);
   the kernel's eigenvalues must match LAPACK's one to one with
   |lambda - mu_k| <= C n eps ||A_bal||_1 / rcond_k, C = TOL_C (both
   methods' errors, each within the bound). */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <lapacke.h>

#include "flapdyn_eig.h"
#include "flapdyn_eig8.h"
#include "flapdyn_sweep.h"

#define NL FLAPDYN_EIG8_LANES
#define NMAX 8
#define TOL_C 10.0

/* ------------------------------------------------------------ generators */

static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;
static double urand(void) { /* uniform [-1, 1), xorshift64* */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  uint64_t x = rng_state * 0x2545f4914f6cdd1dULL;
  return (double)(x >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

/* A = Q M Q' with Q the product of two random Householder reflectors */
static void orth_sim(size_t n, const double *M, double *A) {
  double Q[NMAX * NMAX], T[NMAX * NMAX];
  for (size_t i = 0; i < n * n; i++) Q[i] = (i % (n + 1)) == 0;
  for (int r = 0; r < 2; r++) {
    double v[NMAX], vv = 0;
    for (size_t i = 0; i < n; i++) {
      v[i] = urand();
      vv += v[i] * v[i];
    }
    if (vv == 0) continue;
    for (size_t i = 0; i < n; i++) /* Q <- Q (I - 2 v v' / v'v) */
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t k = 0; k < n; k++) s += Q[i * n + k] * v[k];
        T[i * n + j] = Q[i * n + j] - 2 * s * v[j] / vv;
      }
    memcpy(Q, T, sizeof(double) * n * n);
  }
  for (size_t i = 0; i < n; i++) /* T = Q M */
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += Q[i * n + k] * M[k * n + j];
      T[i * n + j] = s;
    }
  for (size_t i = 0; i < n; i++) /* A = T Q' */
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += T[i * n + k] * Q[j * n + k];
      A[i * n + j] = s;
    }
}

enum { C_RANDOM, C_SCALED, C_GRADED, C_DEFECTIVE, C_REPEATED, C_DECOUPLED, C_COMPLEX,
       C_SPARSE, NCLASS };
static const char *class_name[NCLASS] = {"random", "badly scaled", "graded", "defective",
                                         "repeated", "nearly decoupled", "complex pairs",
                                         "sparse/structured"};

static void gen(int cls, size_t n, double *A) {
  double M[NMAX * NMAX] = {0};
  switch (cls) {
  case C_RANDOM:
    for (size_t i = 0; i < n * n; i++) A[i] = urand();
    break;
  case C_SCALED: /* entries 1e-8 .. 1e8 in magnitude */
    for (size_t i = 0; i < n * n; i++) A[i] = urand() * pow(10.0, 8 * urand());
    break;
  case C_GRADED: { /* D R D^-1, D = diag(10^U(-4, 4)) */
    double d[NMAX];
    for (size_t i = 0; i < n; i++) d[i] = pow(10.0, 4 * urand());
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) A[i * n + j] = urand() * d[i] / d[j];
    break;
  }
  case C_DEFECTIVE: /* a Jordan block of size 2 (or 3) and others, rotated */
    for (size_t i = 0; i < n; i++) M[i * n + i] = urand();
    M[1 * n + 1] = M[0];
    M[0 * n + 1] = 0.5 + urand() * 0.5;
    if (n >= 4 && urand() > 0) {
      M[2 * n + 2] = M[0];
      M[1 * n + 2] = 1;
    }
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++)
        if (M[i * n + j] == 0) M[i * n + j] = 0.1 * urand();
    orth_sim(n, M, A);
    break;
  case C_REPEATED: { /* semisimple repeated eigenvalues, rotated */
    double lam = urand(), mu = urand();
    for (size_t i = 0; i < n; i++) M[i * n + i] = i % 2 ? mu : lam;
    orth_sim(n, M, A);
    break;
  }
  case C_DECOUPLED: { /* two blocks coupled by 0, 1e-14 or 1e-8 */
    size_t k = 1 + (size_t)((urand() + 1) * 0.5 * (double)(n - 1));
    if (k >= n) k = n - 1;
    double u = urand(), eps = u < -0.33 ? 0 : (u < 0.33 ? 1e-14 : 1e-8);
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++)
        A[i * n + j] = ((i < k) == (j < k)) ? urand() : eps * urand();
    break;
  }
  case C_COMPLEX: { /* 2x2 rotation-scalings (and a real one), rotated */
    for (size_t i = 0; i + 1 < n; i += 2) {
      double a = urand(), b = pow(10.0, 3 * urand());
      M[i * n + i] = M[(i + 1) * n + i + 1] = a;
      M[i * n + i + 1] = b;
      M[(i + 1) * n + i] = -b * (0.5 + 0.5 * fabs(urand()));
    }
    if (n % 2) M[n * n - 1] = urand();
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 2; j < n; j++) M[i * n + j] = 0.1 * urand();
    orth_sim(n, M, A);
    break;
  }
  default: { /* zeros, triangular, companion, zero matrix */
    double u = urand();
    memset(A, 0, sizeof(double) * n * n);
    if (u < -0.5) {
      for (size_t i = 0; i < n * n; i++) A[i] = urand() > 0.2 ? 0 : urand();
    } else if (u < 0) {
      for (size_t i = 0; i < n; i++)
        for (size_t j = i; j < n; j++) A[i * n + j] = urand();
    } else if (u < 0.9) {
      for (size_t j = 0; j < n; j++) A[j] = urand();
      for (size_t i = 1; i < n; i++) A[i * n + i - 1] = 1;
    }
    break;
  }
  }
}

/* ------------------------------------------------------------ reference */

typedef struct ref {
  double wr[NMAX], wi[NMAX], tol[NMAX]; /* tol: n eps ||A_bal|| / rcond */
} ref;

static void lapack_ref(size_t n, const double *A, ref *r) {
  double a[NMAX * NMAX], vl[NMAX * NMAX], vr[NMAX * NMAX], scale[NMAX], rconde[NMAX],
      rcondv[NMAX], abnrm;
  lapack_int ilo, ihi, N = (lapack_int)n;
  memcpy(a, A, sizeof(double) * n * n);
  lapack_int info = LAPACKE_dgeevx(LAPACK_ROW_MAJOR, 'B', 'V', 'V', 'E', N, a, N, r->wr, r->wi,
                                   vl, N, vr, N, &ilo, &ihi, scale, &abnrm, rconde, rcondv);
  assert_int_equal(info, 0);
  for (size_t k = 0; k < n; k++)
    r->tol[k] = (double)n * DBL_EPSILON * abnrm / rconde[k] + DBL_MIN;
}

/* Smallest over the matchings of max_k |lambda_pi(k) - mu_k| / tol_k. */
static double match_ratio(size_t n, const double *wr, const double *wi, const ref *r) {
  size_t perm[NMAX];
  for (size_t i = 0; i < n; i++) perm[i] = i;
  double best = HUGE_VAL;
  for (;;) {
    double worst = 0;
    for (size_t k = 0; k < n && worst < best; k++) {
      double e = hypot(wr[perm[k]] - r->wr[k], wi[perm[k]] - r->wi[k]) / r->tol[k];
      if (e > worst) worst = e;
    }
    if (worst < best) best = worst;
    /* next permutation (lexicographic) */
    size_t i = n - 1;
    while (i > 0 && perm[i - 1] > perm[i]) i--;
    if (i == 0) break;
    size_t j = n - 1;
    while (perm[j] < perm[i - 1]) j--;
    size_t t = perm[i - 1];
    perm[i - 1] = perm[j];
    perm[j] = t;
    for (size_t a = i, b = n - 1; a < b; a++, b--) {
      t = perm[a];
      perm[a] = perm[b];
      perm[b] = t;
    }
  }
  return best;
}

/* conjugate pairs: exactly opposite imaginary parts, equal real parts */
static void check_pairs(size_t n, const double *wr, const double *wi) {
  for (size_t k = 0; k < n; k++) {
    if (wi[k] == 0) continue;
    int ok = 0;
    for (size_t j = 0; j < n; j++) ok |= j != k && wi[j] == -wi[k] && wr[j] == wr[k];
    assert_true(ok);
  }
}

/* ------------------------------------------------------------ kernel */

static void test_kernel_vs_lapack(void **state) {
  (void)state;
  static const size_t orders[] = {3, 4, 1, 2, 5, 6};
  rng_state = 20261223;
  double A[NL][NMAX * NMAX], a8[NMAX * NMAX * NL], wr8[NMAX * NL], wi8[NMAX * NL];
  int st[NL];
  size_t total = 0, noconv = 0;
  for (size_t o = 0; o < sizeof orders / sizeof orders[0]; o++) {
    size_t n = orders[o], groups = n == 3 || n == 4 ? 80 : 8;
    for (int cls = 0; cls < NCLASS; cls++) {
      double worst = 0;
      for (size_t g = 0; g < groups; g++) {
        for (size_t l = 0; l < NL; l++) {
          gen(cls, n, A[l]);
          for (size_t i = 0; i < n * n; i++) a8[i * NL + l] = A[l][i];
        }
        assert_int_equal(flapdyn_eig8(n, a8, wr8, wi8, st), FLAPDYN_OK);
        for (size_t l = 0; l < NL; l++) {
          if (st[l] != FLAPDYN_OK) { /* only where the scalar hqr fails too */
            double m[NMAX * NMAX], r1[NMAX], i1[NMAX];
            memcpy(m, A[l], sizeof m);
            assert_int_equal(st[l], FLAPDYN_ENOCONV);
            assert_int_equal(flapdyn_small_eig(n, m, r1, i1), FLAPDYN_ENOCONV);
            noconv++;
            continue;
          }
          double wr[NMAX], wi[NMAX];
          for (size_t k = 0; k < n; k++) {
            wr[k] = wr8[k * NL + l];
            wi[k] = wi8[k * NL + l];
          }
          check_pairs(n, wr, wi);
          ref r;
          lapack_ref(n, A[l], &r);
          double e = match_ratio(n, wr, wi, &r);
          if (e > worst) worst = e;
          if (e > TOL_C) {
            fprintf(stderr, "n = %zu, class %s, lane %zu: error %.3g x bound\n", n,
                    class_name[cls], l, e);
            for (size_t k = 0; k < n; k++)
              fprintf(stderr, "  %.17g %+.17gi   lapack %.17g %+.17gi (tol %.3g)\n", wr[k],
                      wi[k], r.wr[k], r.wi[k], r.tol[k]);
          }
          assert_true(e <= TOL_C);
          total++;
        }
      }
      if (n == 4) print_message("n = 4, %-17s worst error / (n eps ||A|| / rcond) = %.3g\n",
                                class_name[cls], worst);
    }
  }
  print_message("%zu matrices checked against dgeevx (%s); %zu more did not converge, as in "
                "flapdyn_small_eig\n", total,
                flapdyn_eig8_lockstep() ? "lockstep kernel" : "scalar path", noconv);
}

/* a lane's result depends on its own matrix only: the same matrix among
   different neighbours (a converged one, a slow one, zeros) gives bitwise
   the same eigenvalues */
static void test_lane_independence(void **state) {
  (void)state;
  rng_state = 7;
  const size_t n = 4;
  double A[NMAX * NMAX], B[NL][NMAX * NMAX], a8[NMAX * NMAX * NL], w0r[NMAX * NL],
      w0i[NMAX * NL], wr8[NMAX * NL], wi8[NMAX * NL];
  int st[NL];
  for (int rep = 0; rep < 50; rep++) {
    gen(rep % NCLASS, n, A);
    for (size_t l = 0; l < NL; l++)
      for (size_t i = 0; i < n * n; i++) a8[i * NL + l] = A[i];
    assert_int_equal(flapdyn_eig8(n, a8, w0r, w0i, st), FLAPDYN_OK);
    for (size_t l = 0; l < NL; l++) assert_int_equal(st[l], FLAPDYN_OK);
    for (size_t lane = 0; lane < NL; lane++) {
      for (size_t l = 0; l < NL; l++) {
        gen((int)(l + (size_t)rep) % NCLASS, n, B[l]);
        if (l == (lane + 3) % NL) memset(B[l], 0, sizeof B[l]);
        for (size_t i = 0; i < n * n; i++) a8[i * NL + l] = l == lane ? A[i] : B[l][i];
      }
      assert_int_equal(flapdyn_eig8(n, a8, wr8, wi8, st), FLAPDYN_OK);
      assert_int_equal(st[lane], FLAPDYN_OK);
      for (size_t k = 0; k < n; k++) {
        assert_memory_equal(&wr8[k * NL + lane], &w0r[k * NL], sizeof(double));
        assert_memory_equal(&wi8[k * NL + lane], &w0i[k * NL], sizeof(double));
      }
    }
  }
}

static void test_kernel_errors(void **state) {
  (void)state;
  double a8[NMAX * NMAX * NL], wr8[NMAX * NL], wi8[NMAX * NL];
  int st[NL];
  rng_state = 11;
  for (size_t n = 3; n <= 4; n++) {
    for (size_t i = 0; i < n * n * NL; i++) a8[i] = urand();
    a8[5 * NL + 2] = NAN;                 /* lane 2: a NaN */
    a8[0 * NL + 6] = INFINITY;            /* lane 6: an infinity */
    for (size_t i = 0; i < n * n; i++) a8[i * NL + 4] = (i % 3 ? -1 : 1) * 1.5e308; /* overflow */
    assert_int_equal(flapdyn_eig8(n, a8, wr8, wi8, st), FLAPDYN_OK);
    assert_int_equal(st[2], FLAPDYN_ENONFINITE);
    assert_int_equal(st[6], FLAPDYN_ENONFINITE);
    assert_true(st[4] == FLAPDYN_OK || st[4] == FLAPDYN_ENONFINITE);
    for (size_t l = 0; l < NL; l++) {
      if (l == 2 || l == 6 || l == 4) continue;
      assert_int_equal(st[l], FLAPDYN_OK);
      double A[NMAX * NMAX], wr[NMAX], wi[NMAX];
      for (size_t i = 0; i < n * n; i++) A[i] = a8[i * NL + l];
      ref r;
      lapack_ref(n, A, &r);
      for (size_t k = 0; k < n; k++) {
        wr[k] = wr8[k * NL + l];
        wi[k] = wi8[k * NL + l];
      }
      assert_true(match_ratio(n, wr, wi, &r) <= TOL_C);
    }
  }
  assert_int_equal(flapdyn_eig8(0, a8, wr8, wi8, st), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_eig8(FLAPDYN_SMALL_EIG_MAXN + 1, a8, wr8, wi8, st), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_eig8(4, NULL, wr8, wi8, st), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_eig8(4, a8, wr8, wi8, NULL), FLAPDYN_EINVAL);
}

/* ------------------------------------------------------------ sweep */

/* A0 + sum p_i D_i with a 2 + 4 (attitude-like) or 4 + 4 (hover-like) block
   pattern, 3 directions, 5 x 7 x 3 = 105 points (13 groups and a part);
   every point against dgeevx, the abscissa against the largest real part,
   1 and 2 threads bitwise equal. */
static void sweep_case(size_t n, const size_t *blk, int scaled) {
  double A0[NMAX * NMAX] = {0}, D[3][NMAX * NMAX] = {{0}}, val[3][7];
  size_t nval[3] = {5, 7, 3};
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      if (blk[i] != blk[j]) continue;
      double s = scaled ? pow(10.0, 3 * urand()) : 1.0;
      A0[i * n + j] = urand() * s;
      for (int d = 0; d < 3; d++) D[d][i * n + j] = urand() > 0.3 ? urand() * s : 0;
    }
  for (int d = 0; d < 3; d++)
    for (size_t k = 0; k < nval[d]; k++) val[d][k] = -pow(10.0, -3 + 3 * (double)k / 6);
  flapdyn_sweep_spec s = {0};
  s.n = n;
  s.A0 = A0;
  s.ndir = 3;
  for (int d = 0; d < 3; d++) {
    s.D[d] = D[d];
    s.nval[d] = nval[d];
    s.val[d] = val[d];
  }
  size_t np = 105;
  double *wr = malloc(sizeof(double) * np * n * 2), *wi = malloc(sizeof(double) * np * n * 2);
  double ab[2][105];
  int pst[105];
  assert_non_null(wr);
  assert_non_null(wi);
  for (int t = 0; t < 2; t++) {
    flapdyn_sweep_info info;
    flapdyn_err err;
    s.threads = t + 1;
    s.point_status = pst;
    assert_int_equal(flapdyn_sweep(&s, wr + t * np * n, wi + t * np * n, ab[t], &info, NULL, &err),
                     FLAPDYN_OK);
    assert_int_equal(info.npoints, np);
    assert_int_equal(info.nblocks, 2);
    assert_int_equal(info.failed, 0);
    for (size_t j = 0; j < np; j++) assert_int_equal(pst[j], FLAPDYN_OK);
  }
  assert_memory_equal(wr, wr + np * n, sizeof(double) * np * n);
  assert_memory_equal(wi, wi + np * n, sizeof(double) * np * n);
  assert_memory_equal(ab[0], ab[1], sizeof ab[0]);
  for (size_t j = 0; j < np; j++) {
    size_t i1 = j / 21, i2 = (j / 3) % 7, i3 = j % 3;
    double A[NMAX * NMAX];
    for (size_t i = 0; i < n * n; i++)
      A[i] = A0[i] + val[0][i1] * D[0][i] + val[1][i2] * D[1][i] + val[2][i3] * D[2][i];
    ref r;
    lapack_ref(n, A, &r);
    assert_true(match_ratio(n, wr + j * n, wi + j * n, &r) <= TOL_C);
    double mx = -HUGE_VAL;
    for (size_t k = 0; k < n; k++) {
      if (wr[j * n + k] > mx) mx = wr[j * n + k];
      if (k > 0) /* the order of flapdyn_eig.h */
        assert_true(wr[j * n + k - 1] < wr[j * n + k] ||
                    (wr[j * n + k - 1] == wr[j * n + k] && wi[j * n + k - 1] >= wi[j * n + k]));
    }
    assert_true(ab[0][j] == mx);
  }
  free(wr);
  free(wi);
}

static void test_sweep_vs_lapack(void **state) {
  (void)state;
  rng_state = 42;
  static const size_t att[6] = {0, 1, 0, 0, 1, 0}, hov[8] = {0, 0, 0, 0, 1, 1, 1, 1},
                      b33[6] = {0, 1, 1, 0, 1, 0};
  for (int rep = 0; rep < 4; rep++) {
    sweep_case(6, att, rep & 1);
    sweep_case(8, hov, rep & 1);
    sweep_case(6, b33, rep & 1);
  }
}

/* a point whose matrix overflows fails alone; its group's other points
   are right */
static void test_sweep_failed_point(void **state) {
  (void)state;
  double A0[16] = {-1, 2, 0, 0, -2, -1, 0, 0, 0, 0, -3, 1, 0, 0, 0, -4};
  double D[16] = {0, 0, 0, 0, 0, 0, 0, 0, 10, 0, 0, 0, 0, 0, 0, 0};
  double val[11] = {0, 1, 2, 3, 1e308, 5, 6, 7, 8, 9, 10}; /* 10 * 1e308 = inf */
  flapdyn_sweep_spec s = {0};
  s.n = 4;
  s.A0 = A0;
  s.ndir = 1;
  s.D[0] = D;
  s.nval[0] = 11;
  s.val[0] = val;
  s.threads = 1;
  int pst[11];
  s.point_status = pst;
  double wr[44], wi[44], ab[11];
  flapdyn_sweep_info info;
  flapdyn_err err;
  assert_int_equal(flapdyn_sweep(&s, wr, wi, ab, &info, NULL, &err), FLAPDYN_OK);
  assert_int_equal(info.failed, 1);
  for (size_t j = 0; j < 11; j++) {
    if (j == 4) {
      assert_int_not_equal(pst[j], FLAPDYN_OK);
      assert_true(isnan(ab[j]));
      continue;
    }
    assert_int_equal(pst[j], FLAPDYN_OK);
    /* block triangular: eigenvalues -1 +- 2i, -3, -4 */
    assert_true(fabs(ab[j] - -1.0) < 1e-12);
  }
  s.stop_on_error = 1;
  assert_int_not_equal(flapdyn_sweep(&s, wr, wi, ab, &info, NULL, &err), FLAPDYN_OK);
  assert_non_null(strstr(err.msg, "sweep point 5"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_kernel_vs_lapack), cmocka_unit_test(test_lane_independence),
    cmocka_unit_test(test_kernel_errors), cmocka_unit_test(test_sweep_vs_lapack),
    cmocka_unit_test(test_sweep_failed_point),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
