/*
 * flapdyn_lqrn.c -- the LQR cross weight N (flapdyn_lqrn.h): the change of
 * variables onto flapdyn_care / flapdyn_dare, and Newton steps on the
 * equation with N, whose residual (long double) is the one reported.
 */
#include "flapdyn_lqrn.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_dtime.h"
#include "flapdyn_eig.h"
#include "flapdyn_mat.h"
#include "flapdyn_par.h"

/* the largest order either solver takes */
#define LQRN_MAXN 512

typedef int (*riccati_fn)(size_t n, size_t m, const double *A, const double *B, const double *Q,
                          const double *R, int refine, double *P, double *K, double *wr,
                          double *wi, double *resid, flapdyn_err *err);

/* The problem and its workspace.  discrete selects the equation. */
typedef struct lqrn_ws {
  size_t n, m;
  int discrete;
  const double *A, *B, *Q, *R, *N;
  long double *L;  /* m x m: Cholesky factor of R */
  long double *wl; /* 3 n*n + 2 n*m + 2 m*m: residual scratch */
  long double *Y;  /* m x n: R^-1 (B'P + N') or S^-1 (B'PA + N') of the last residual */
  double *Res;     /* n x n: the last residual (double, symmetrised) */
} lqrn_ws;

static double fro_ld(size_t k, const long double *x) {
  long double s = 0;
  for (size_t i = 0; i < k; i++) s += x[i] * x[i];
  return (double)sqrtl(s);
}

/* L L' = S (m x m, long double, S symmetrised first) in place of L; 0, or
   the 1-based leading minor that is not positive */
static int chol_ld(size_t m, const long double *S, long double *L) {
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < m; j++) L[i * m + j] = 0;
  for (size_t j = 0; j < m; j++) {
    long double d = 0.5L * (S[j * m + j] + S[j * m + j]);
    for (size_t q = 0; q < j; q++) d -= L[j * m + q] * L[j * m + q];
    if (!(d > 0)) return (int)j + 1;
    L[j * m + j] = sqrtl(d);
    for (size_t i = j + 1; i < m; i++) {
      long double s = 0.5L * (S[i * m + j] + S[j * m + i]);
      for (size_t q = 0; q < j; q++) s -= L[i * m + q] * L[j * m + q];
      L[i * m + j] = s / L[j * m + j];
    }
  }
  return 0;
}

/* The residual of P of the equation with N, in long double, rounded to
   Res (symmetrised); w->Y gets R^-1 (B'P + N') (continuous) or S^-1 (B'PA
   + N'), S = R + B'PB (discrete), so K = -Y.  Returns the relative
   residual (the normwise backward error), INFINITY if S is not positive
   definite. */
static double lqrn_res(lqrn_ws *w, const double *P) {
  size_t n = w->n, m = w->m;
  const double *A = w->A, *B = w->B, *Q = w->Q, *N = w->N;
  long double *PA = w->wl, *T1 = PA + n * n, *G = T1 + n * n, *Z = G + n * n, *V = Z + n * m;
  long double *S = V + n * m, *Ls = S + m * m, *Y = w->Y;
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)P[i * n + q] * A[q * n + j];
      PA[i * n + j] = s;
    }
    for (size_t k = 0; k < m; k++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)P[i * n + q] * B[q * m + k];
      Z[i * m + k] = s; /* PB */
    }
  }
  const long double *Lf = w->L; /* the factor that applies the inverse */
  if (!w->discrete) {
    for (size_t k = 0; k < m; k++)
      for (size_t j = 0; j < n; j++) Y[k * n + j] = Z[j * m + k] + N[j * m + k]; /* B'P + N' */
    for (size_t i = 0; i < n; i++)
      for (size_t k = 0; k < m; k++) V[i * m + k] = Y[k * n + i]; /* PB + N */
  } else {
    for (size_t k = 0; k < m; k++) {
      for (size_t j = 0; j < n; j++) {
        long double s = N[j * m + k];
        for (size_t q = 0; q < n; q++) s += (long double)B[q * m + k] * PA[q * n + j];
        Y[k * n + j] = s; /* B'PA + N' */
        V[j * m + k] = s;
      }
      for (size_t l = 0; l < m; l++) {
        long double s = w->R[k * m + l];
        for (size_t q = 0; q < n; q++) s += (long double)B[q * m + k] * Z[q * m + l];
        S[k * m + l] = s;
      }
    }
    if (chol_ld(m, S, Ls)) return INFINITY;
    Lf = Ls;
  }
  flapdyn_mat_cholsolve_ld(m, n, Lf, Y);
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      if (w->discrete)
        for (size_t q = 0; q < n; q++) s += (long double)A[q * n + i] * PA[q * n + j]; /* A'PA */
      else
        s = PA[j * n + i]; /* (PA)' = A'P */
      T1[i * n + j] = s;
      long double g = 0;
      for (size_t k = 0; k < m; k++) g += V[i * m + k] * Y[k * n + j];
      G[i * n + j] = g;
    }
  long double nr = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double r = w->discrete ? T1[i * n + j] - P[i * n + j] - G[i * n + j] + Q[i * n + j]
                                  : T1[i * n + j] + T1[j * n + i] - G[i * n + j] + Q[i * n + j];
      PA[i * n + j] = r; /* PA is no longer needed */
      nr += r * r;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) w->Res[i * n + j] = (double)(0.5L * (PA[i * n + j] + PA[j * n + i]));
  double nq = 0, np = 0;
  for (size_t i = 0; i < n * n; i++) nq += Q[i] * Q[i], np += P[i] * P[i];
  double den = (w->discrete ? fro_ld(n * n, T1) + sqrt(np) : 2 * fro_ld(n * n, T1)) +
               fro_ld(n * n, G) + sqrt(nq);
  double r = (double)sqrtl(nr);
  return den > 0 ? r / den : r;
}

/* Acl = A - B Y (double), the closed loop of the last residual */
static void lqrn_acl(const lqrn_ws *w, double *Acl) {
  size_t n = w->n, m = w->m;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = w->A[i * n + j];
      for (size_t k = 0; k < m; k++) s -= (long double)w->B[i * m + k] * w->Y[k * n + j];
      Acl[i * n + j] = (double)s;
    }
}

/* Newton steps on the equation with N from P (the best iterate kept in P):
   the correction D solves Acl'D + D Acl + Res(P) = 0 (flapdyn_lyap) or
   Acl'D Acl - D + Res(P) = 0 (flapdyn_dlyap, Hewer), P += D symmetrised;
   at most `steps`, stopping after 2 steps in a row without a new best.
   Returns the relative residual of P; w->Y, w->Res are those of P. */
static double lqrn_newton(lqrn_ws *w, double *P, int steps, double *Pc, double *Acl, double *D) {
  size_t n = w->n, nn = n * n;
  double best = lqrn_res(w, P);
  memcpy(Pc, P, sizeof(double) * nn);
  int stale = 0;
  for (int it = 0; it < steps && best > 0 && isfinite(best) && stale < 2; it++) {
    lqrn_acl(w, Acl);
    flapdyn_err e2;
    int st = w->discrete ? flapdyn_dlyap(n, Acl, w->Res, D, &e2) : flapdyn_lyap(n, Acl, w->Res, D, &e2);
    if (st != FLAPDYN_OK) break;
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) D[i * n + j] = Pc[i * n + j] + 0.5 * (D[i * n + j] + D[j * n + i]);
    memcpy(Pc, D, sizeof(double) * nn);
    double r = lqrn_res(w, Pc); /* w->Res: the defect of the current iterate */
    if (!(r <= 1e6 * best)) break;
    if (r < best) {
      memcpy(P, Pc, sizeof(double) * nn);
      best = r;
      stale = 0;
    } else
      stale++;
  }
  return lqrn_res(w, P);
}

static int lqrn_solve(int discrete, size_t n, size_t m, const double *A, const double *B,
                      const double *Q, const double *R, const double *N, int refine, double *P,
                      double *K, double *wr, double *wi, double *resid, flapdyn_err *err) {
  riccati_fn solve = discrete ? flapdyn_dare : flapdyn_care;
  if (N == NULL) return solve(n, m, A, B, Q, R, refine, P, K, wr, wi, resid, err);
  if (n == 0 || n > LQRN_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "state count is %zu, expected 1..%d", n, LQRN_MAXN);
  if (m == 0 || m > LQRN_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "input count is %zu, expected 1..%d", m, LQRN_MAXN);
  int st = flapdyn_riccati_check(n, m, A, B, Q, R, err);
  if (st) return st;
  if ((st = flapdyn_check_finite("N", n, m, N, err))) return st;
  size_t nn = n * n;
  double *wd = malloc(sizeof(double) * (7 * nn + m * n));
  long double *wl = malloc(sizeof(long double) * (3 * nn + 4 * n * m + 4 * m * m));
  if (!wd || !wl) {
    free(wd);
    free(wl);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  }
  double *At = wd, *Qt = At + nn, *Res = Qt + nn, *Pc = Res + nn, *Acl = Pc + nn, *D = Acl + nn;
  double *Ev = D + nn, *K0 = Ev + nn;
  long double *L = wl, *Wt = L + m * m, *Y = Wt + n * m, *Rl = Y + n * m, *ws = Rl + m * m;
  lqrn_ws w = {n, m, discrete, A, B, Q, R, N, L, ws, Y, Res};
  for (size_t i = 0; i < m * m; i++) Rl[i] = R[i];
  int minor = chol_ld(m, Rl, L);
  if (minor) {
    st = flapdyn_fail(err, FLAPDYN_EINVAL,
                      "R is not positive definite (leading minor %d), expected a symmetric "
                      "positive definite R (the cross weight N needs R^-1)", minor);
    goto done;
  }
  /* Wt = L^-1 N' (m x n); A~ = A - B L^-T Wt; Q~ = Q - Wt'Wt */
  for (size_t j = 0; j < n; j++)
    for (size_t k = 0; k < m; k++) {
      long double s = N[j * m + k];
      for (size_t q = 0; q < k; q++) s -= L[k * m + q] * Wt[q * n + j];
      Wt[k * n + j] = s / L[k * m + k];
    }
  memcpy(Y, Wt, sizeof(long double) * n * m);
  for (size_t j = 0; j < n; j++) /* Y <- L^-T Wt = R^-1 N' */
    for (size_t k = m; k-- > 0;) {
      long double s = Y[k * n + j];
      for (size_t q = k + 1; q < m; q++) s -= L[q * m + k] * Y[q * n + j];
      Y[k * n + j] = s / L[k * m + k];
    }
  double nq = 0, nw = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double a = A[i * n + j], q = Q[i * n + j] + Q[j * n + i];
      for (size_t k = 0; k < m; k++) {
        a -= (long double)B[i * m + k] * Y[k * n + j];
        q -= 2 * Wt[k * n + i] * Wt[k * n + j];
      }
      At[i * n + j] = (double)a;
      Qt[i * n + j] = (double)(0.5L * q);
      nq += Q[i * n + j] * Q[i * n + j];
    }
  for (size_t i = 0; i < n * m; i++) nw += (double)(Wt[i] * Wt[i]);
  /* [Q N; N' R] >= 0 with R > 0 if and only if its Schur complement Q~ >= 0 */
  memcpy(Ev, Qt, sizeof(double) * nn);
  if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)n, Ev, (lapack_int)n, D) != 0) {
    st = flapdyn_fail(err, FLAPDYN_EINTERNAL, "the eigenvalues of Q - N R^-1 N' did not converge");
    goto done;
  }
  double tol = 1e2 * (double)n * DBL_EPSILON * (sqrt(nq) + nw);
  if (!(D[0] >= -tol)) {
    st = flapdyn_fail(err, FLAPDYN_EINVAL,
                      "N is too large for Q and R: Q - N R^-1 N' has the eigenvalue %.6g (below "
                      "-%.3g), expected [Q N; N' R] positive semidefinite", D[0], tol);
    goto done;
  }
  double r0 = -1;
  flapdyn_err e1;
  /* continuous: the pencil's path (its P is only the start of lqrn_newton,
     whose result on the equation with N depends on where it starts) */
  flapdyn_err_clear(&e1);
  if (discrete)
    st = flapdyn_dare(n, m, At, B, Qt, R, refine, P, K0, wr, wi, &r0, &e1);
  else
    st = flapdyn_care_pencil(n, m, At, B, Qt, R, refine, P, K0, wr, wi, &r0, &e1);
  /* the solver's own accuracy test is that of (A~, Q~): with outputs (an
     inaccurate or non-stabilising P), go on, and judge the equation with N */
  if (st != FLAPDYN_OK && !(st == FLAPDYN_ENOCONV && r0 >= 0)) {
    st = flapdyn_fail(err, st, "%s", e1.msg);
    goto done;
  }
  *resid = lqrn_newton(&w, P, 2 * refine + 4, Pc, Acl, D);
  for (size_t i = 0; i < m * n; i++) K[i] = -(double)Y[i];
  flapdyn_mat_closed_loop(n, m, A, B, K, Acl);
  if ((st = flapdyn_eig(n, Acl, wr, wi, NULL, NULL, err))) goto done;
  double rho = 0;
  size_t worst = 0;
  for (size_t i = 0; i < n; i++) {
    double v = discrete ? hypot(wr[i], wi[i]) : wr[i];
    if (i == 0 || v > rho) rho = v, worst = i;
  }
  if (discrete ? !(rho < 1) : !(rho < 0))
    st = flapdyn_fail(err, FLAPDYN_ENOCONV,
                      "no stabilising Riccati solution found (closed-loop eigenvalue %g%+gi, "
                      "relative residual %.3g): (A, B) may not be stabilisable or (A - B R^-1 N', "
                      "Q - N R^-1 N') not detectable", wr[worst], wi[worst], *resid);
  else if (!(*resid <= (discrete ? FLAPDYN_DARE_RESID_TOL : FLAPDYN_CARE_RESID_TOL)))
    st = flapdyn_fail(err, FLAPDYN_ENOCONV,
                      "Riccati solution inaccurate: relative residual %.3g, expected <= %g (the "
                      "problem is too ill-conditioned)",
                      *resid, discrete ? FLAPDYN_DARE_RESID_TOL : FLAPDYN_CARE_RESID_TOL);
done:
  free(wd);
  free(wl);
  return st;
}

int flapdyn_lqrn_care(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, const double *N, int refine, double *P, double *K,
                      double *wr, double *wi, double *resid, flapdyn_err *err) {
  return lqrn_solve(0, n, m, A, B, Q, R, N, refine, P, K, wr, wi, resid, err);
}

int flapdyn_lqrn_dare(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, const double *N, int refine, double *P, double *K,
                      double *wr, double *wi, double *resid, flapdyn_err *err) {
  return lqrn_solve(1, n, m, A, B, Q, R, N, refine, P, K, wr, wi, resid, err);
}

/* ------------------------------------------------------------ batch */

typedef struct lqrn_job {
  size_t n, m;
  const double *A, *B, *qd, *rd, *nd;
  int refine;
  double *K, *P, *resid;
} lqrn_job;

static int lqrn_init(void **local, flapdyn_err *err, void *v) {
  const lqrn_job *j = v;
  size_t n = j->n, m = j->m;
  double *w = calloc(2 * n * n + m * m + 2 * n, sizeof(double));
  if (!w) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati batch");
  *local = w;
  return FLAPDYN_OK;
}

static void lqrn_fini(void *local, void *v) { free(local); }

/* items [k0, k1) on one thread (flapdyn_par_for's body) */
static int lqrn_items(size_t k0, size_t k1, void *local, flapdyn_err *err, void *v) {
  const lqrn_job *j = v;
  size_t n = j->n, m = j->m;
  double *Q = local, *P = Q + n * n, *R = P + n * n, *wr = R + m * m, *wi = wr + n;
  for (size_t k = k0; k < k1; k++) {
    for (size_t i = 0; i < n; i++) Q[i * n + i] = j->qd[k * n + i];
    for (size_t i = 0; i < m; i++) R[i * m + i] = j->rd[k * m + i];
    flapdyn_err e1;
    int st = flapdyn_lqrn_care(n, m, j->A, j->B, Q, R, j->nd ? j->nd + k * n * m : NULL, j->refine,
                               j->P ? j->P + k * n * n : P, j->K + k * m * n, wr, wi, &j->resid[k], &e1);
    if (st) return flapdyn_fail(err, st, "item %zu: %s", k + 1, e1.msg);
  }
  return FLAPDYN_OK;
}

int flapdyn_lqrn_care_batch(size_t n, size_t m, const double *A, const double *B, size_t count,
                            const double *qd, const double *rd, const double *nd, int refine,
                            int threads, double *K, double *P, double *resid,
                            const flapdyn_progress *progress, flapdyn_err *err) {
  if (n == 0 || n > LQRN_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "state count is %zu, expected 1..%d", n, LQRN_MAXN);
  if (m == 0 || m > LQRN_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "input count is %zu, expected 1..%d", m, LQRN_MAXN);
  if (count == 0) return FLAPDYN_OK;
  int st;
  if ((st = flapdyn_par_threads(threads, NULL, err))) return st;
  if ((st = flapdyn_check_finite("A", n, n, A, err))) return st;
  if ((st = flapdyn_check_finite("B", n, m, B, err))) return st;
  if ((st = flapdyn_check_finite("Q diagonals", count, n, qd, err))) return st;
  if ((st = flapdyn_check_finite("R diagonals", count, m, rd, err))) return st;
  if (nd && (st = flapdyn_check_finite("N rows", count, n * m, nd, err))) return st;
  lqrn_job j = {n, m, A, B, qd, rd, nd, refine, K, P, resid};
  flapdyn_par_spec ps = {count, 1, threads, lqrn_init, lqrn_items, lqrn_fini, &j, progress};
  return flapdyn_par_for(&ps, NULL, err);
}
