/*
 * flapdyn_ctrl.c -- PBH controllability, CARE (LQR) by the ordered QZ form of
 * the balanced extended Hamiltonian pencil with Newton refinement, Lyapunov by
 * Bartels-Stewart, and pole placement by the Tits & Yang (1996) iteration.
 */
#include <complex.h>

#include "flapdyn_ctrl.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_eig.h"
#include "flapdyn_lapack.h"
#include "flapdyn_mat.h"
#include "flapdyn_par.h"

typedef double _Complex zc;

static double fro(size_t n, const double *x) {
  double s = 0;
  for (size_t i = 0; i < n; i++) s += x[i] * x[i];
  return sqrt(s);
}

static int checkdims(size_t n, size_t m, flapdyn_err *err) {
  if (n == 0 || n > 512)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "state count is %zu, expected 1..512", n);
  if (m == 0 || m > 512)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "input count is %zu, expected 1..512", m);
  return FLAPDYN_OK;
}

/* Singular values (and, if Vt != NULL, all right singular vectors V^H,
   row-major cols x cols) of the row-major rows x cols complex matrix a.
   Column-major in a padded buffer of our own: OpenBLAS 0.3.21's zgemv kernel
   reads past the end of some matrices (seen with LAPACKE's row-major copy
   under ASan and valgrind). */
static lapack_int zsvd(size_t rows, size_t cols, const zc *a, double *sv, zc *Vt) {
  size_t k = rows < cols ? rows : cols;
  zc *c = malloc(sizeof(zc) * (rows * cols + (Vt ? cols * cols : 0) + 64));
  double *superb = malloc(sizeof(double) * (k + 1));
  if (!c || !superb) {
    free(c);
    free(superb);
    return LAPACK_WORK_MEMORY_ERROR;
  }
  memset(c, 0, sizeof(zc) * (rows * cols + (Vt ? cols * cols : 0) + 64));
  zc *vt = c + rows * cols;
  for (size_t i = 0; i < rows; i++)
    for (size_t j = 0; j < cols; j++) c[j * rows + i] = a[i * cols + j];
  lapack_int info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', Vt ? 'A' : 'N', (lapack_int)rows,
                                   (lapack_int)cols, c, (lapack_int)rows, sv, NULL, 1,
                                   Vt ? vt : NULL, Vt ? (lapack_int)cols : 1, superb);
  if (info == 0 && Vt)
    for (size_t i = 0; i < cols; i++)
      for (size_t j = 0; j < cols; j++) Vt[i * cols + j] = vt[j * cols + i];
  free(c);
  free(superb);
  return info;
}

/* ------------------------------------------------------------ PBH */

int flapdyn_pbh(size_t n, size_t m, const double *A, const double *B, double tol, double *wr,
                double *wi, double *s, int *unc, flapdyn_err *err) {
  int st = checkdims(n, m, err);
  if (st) return st;
  if (!(tol > 0 && tol < 1))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "tolerance is %g, expected a number in (0, 1)", tol);
  if ((st = flapdyn_check_finite("A", n, n, A, err))) return st;
  if ((st = flapdyn_check_finite("B", n, m, B, err))) return st;
  size_t w = n + m, nn = n * n;
  zc *M = malloc(sizeof(zc) * (n * w + 64));
  double *Bs = malloc(sizeof(double) * (n * m + 2 * n + 5 * nn + 6 * n));
  if (!M || !Bs) {
    free(M);
    free(Bs);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for the PBH test");
  }
  memset(M, 0, sizeof(zc) * (n * w + 64));
  double *sv = Bs + n * m, *superb = sv + n, *Ab = superb + n, *ev = Ab + nn;
  double *vl = ev + nn, *vr = vl + nn, *d = vr + nn, *xr = d + n, *xi = xr + n, *rce = xi + n;
  double *rcv = rce + n, *kap = rcv + n; /* kap: condition numbers, then error bounds */
  /* balance (powers of 2, no permutation): Ab = D^-1 A D, B <- D^-1 B, an
     exact similarity that keeps (A, B)'s controllability and makes the
     eigenvalue error bounds below those of a balanced matrix */
  memcpy(Ab, A, sizeof(double) * nn);
  lapack_int ilo, ihi;
  flapdyn_lapack_reset();
  if (LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', (lapack_int)n, Ab, (lapack_int)n, &ilo, &ihi, d) != 0) {
    memcpy(Ab, A, sizeof(double) * nn);
    for (size_t i = 0; i < n; i++) d[i] = 1;
  }
  if ((st = flapdyn_eig(n, Ab, wr, wi, NULL, NULL, err))) goto done;
  /* eigenvalue condition numbers kappa = 1 / |y^H x| of Ab (dgeevx) */
  memcpy(ev, Ab, sizeof(double) * nn);
  double abnrm = 0; /* dgeevx's scale output (unused, balanc 'N') goes to kap, set below */
  lapack_int info = LAPACKE_dgeevx(LAPACK_ROW_MAJOR, 'N', 'V', 'V', 'E', (lapack_int)n, ev, (lapack_int)n,
                                   xr, xi, vl, (lapack_int)n, vr, (lapack_int)n, &ilo, &ihi, kap, &abnrm,
                                   rce, rcv);
  if ((st = flapdyn_lapack_check(err, "PBH test: eigenvalue condition numbers", "dgeevx", info))) goto done;
  /* match each sorted eigenvalue to the nearest unused dgeevx one */
  for (size_t j = 0; j < n; j++) ev[j] = 0; /* used flags */
  for (size_t k = 0; k < n; k++) {
    size_t best = 0;
    double bd = INFINITY;
    for (size_t j = 0; j < n; j++)
      if (ev[j] == 0 && hypot(xr[j] - wr[k], xi[j] - wi[k]) < bd) {
        bd = hypot(xr[j] - wr[k], xi[j] - wi[k]);
        best = j;
      }
    ev[best] = 1;
    kap[k] = rce[best] > 0 ? 1 / rce[best] : INFINITY;
  }
  double nA = fro(nn, Ab), tgt = nA > 0 ? nA : 1;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < m; j++) Bs[i * m + j] = B[i * m + j] / d[i];
  for (size_t j = 0; j < m; j++) {
    double c = 0;
    for (size_t i = 0; i < n; i++) c += Bs[i * m + j] * Bs[i * m + j];
    c = sqrt(c);
    if (c > 0)
      for (size_t i = 0; i < n; i++) Bs[i * m + j] *= tgt / c;
  }
  double nAB = sqrt(nA * nA + fro(n * m, Bs) * fro(n * m, Bs));
  if (nAB == 0) nAB = 1;
  /* clusters of (numerically) repeated eigenvalues share one rank test: the
     number of small singular values is the number of uncontrollable modes.
     Two eigenvalues are one cluster when they are closer than the sum of
     their error bounds 1e2 n eps ||Ab||_F kappa (a defective eigenvalue's
     computed copies are split by about that much) */
  for (size_t k = 0; k < n; k++) {
    double e = 1e2 * (double)n * DBL_EPSILON * nA * kap[k];
    kap[k] = isfinite(e) ? e : INFINITY; /* kap now holds the error bound */
  }
  for (size_t k = 0; k < n; k++) unc[k] = -1;
  for (size_t k = 0; k < n && st == FLAPDYN_OK; k++) {
    if (unc[k] != -1) continue;
    size_t members[512], nm = 0;
    double mr = 0, mi = 0;
    for (size_t j = k; j < n; j++)
      if (unc[j] == -1 && (j == k || hypot(wr[j] - wr[k], wi[j] - wi[k]) <= kap[j] + kap[k])) {
        members[nm++] = j;
        mr += wr[j];
        mi += wi[j];
      }
    zc lam = mr / (double)nm + mi / (double)nm * _Complex_I;
    /* column-major in our own (padded) buffer: OpenBLAS 0.3.21's zgemv
       kernel reads past the end of some matrices, which LAPACKE's row-major
       copy does not allow for */
    for (size_t i = 0; i < n; i++) {
      for (size_t j = 0; j < n; j++) M[j * n + i] = Ab[i * n + j] - (i == j ? lam : 0);
      for (size_t j = 0; j < m; j++) M[(n + j) * n + i] = Bs[i * m + j];
    }
    flapdyn_lapack_reset();
    info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', (lapack_int)n, (lapack_int)w, M, (lapack_int)n, sv,
                          NULL, 1, NULL, 1, superb);
    if ((st = flapdyn_lapack_check(err, "PBH test [A - lambda I, B]", "zgesvd", info))) break;
    size_t dd = 0;
    while (dd < n && sv[n - 1 - dd] / nAB <= tol) dd++;
    for (size_t q = 0; q < nm; q++) {
      size_t j = members[q];
      s[j] = sv[n - 1 - (q < n ? q : n - 1)] / nAB;
      unc[j] = q < dd;
    }
  }
done:
  free(M);
  free(Bs);
  return st;
}

/* ------------------------------------------------------------ Lyapunov */

/* Workspace (doubles) of lyap_schur for order n, and whether a fixed
   workspace gives dgees exactly the result of LAPACK's optimal one: up to
   order 64 dgehrd, dorghr and dhseqr take their unblocked paths
   (crossovers nx = 128, nmin = 75) whatever lwork is. */
#define LYAP_FIXED_MAXN 64
static size_t lyap_lwork(size_t n) { return 3 * n + 64 * n; }

/* The Schur form A = U T U' (dgees) of a Lyapunov solve, which lyap_apply
   then uses for any number of right-hand sides.  A row-major; T, U
   column-major (as LAPACK holds them, so that dtrsyl needs no copies);
   work: lyap_lwork(n) doubles, bwork-free (no sorting).  The same
   arithmetic as LAPACKE_dgees on the row-major A. */
static int lyap_schur(size_t n, const double *A, double *T, double *U, double *wr, double *wi,
                      double *work, flapdyn_err *err) {
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) T[j * n + i] = A[i * n + j];
  lapack_int sdim = 0, lw = (lapack_int)lyap_lwork(n);
  flapdyn_lapack_reset();
  if (n > LYAP_FIXED_MAXN) { /* LAPACKE's workspace query */
    double q = 0;
    lapack_int info = LAPACKE_dgees_work(LAPACK_COL_MAJOR, 'V', 'N', NULL, (lapack_int)n, T, (lapack_int)n,
                                         &sdim, wr, wi, U, (lapack_int)n, &q, -1, NULL);
    if (info == 0 && (lapack_int)q > lw) {
      double *wk = malloc(sizeof(double) * (size_t)q);
      if (!wk) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Lyapunov equation of order %zu", n);
      info = LAPACKE_dgees_work(LAPACK_COL_MAJOR, 'V', 'N', NULL, (lapack_int)n, T, (lapack_int)n, &sdim, wr,
                                wi, U, (lapack_int)n, wk, (lapack_int)q, NULL);
      free(wk);
      return flapdyn_lapack_check(err, "Lyapunov: Schur form of A", "dgees", info);
    }
  }
  lapack_int info = LAPACKE_dgees_work(LAPACK_COL_MAJOR, 'V', 'N', NULL, (lapack_int)n, T, (lapack_int)n,
                                       &sdim, wr, wi, U, (lapack_int)n, work, lw, NULL);
  return flapdyn_lapack_check(err, "Lyapunov: Schur form of A", "dgees", info);
}

/* A'X + XA + C = 0 from lyap_schur's T, U: F = -U'CU, dtrsyl, X = U Y U'
   (symmetrised where C is symmetric).  C, X row-major; W, F: n x n
   scratch. */
static int lyap_apply(size_t n, const double *T, const double *U, const double *C, double *X,
                      int perturbed, double *W, double *F, flapdyn_err *err) {
#define UC(i, j) U[(j) * n + (i)]
  /* F = -U' C U (F column-major) */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += C[i * n + k] * UC(k, j);
      W[i * n + j] = s;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += UC(k, i) * W[k * n + j];
      F[j * n + i] = -s;
    }
  double scale = 1;
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dtrsyl_work(LAPACK_COL_MAJOR, 'T', 'N', 1, (lapack_int)n, (lapack_int)n, T,
                                        (lapack_int)n, T, (lapack_int)n, F, (lapack_int)n, &scale);
  if ((info != 0 && !(info == 1 && perturbed)) || flapdyn_lapack_rejected(NULL, NULL)) {
    if (info == 1)
      return flapdyn_fail(err, FLAPDYN_ESING,
                          "Lyapunov equation is singular: A has eigenvalues with "
                          "lambda_i + lambda_j = 0 (e.g. on the imaginary axis)");
    return flapdyn_lapack_check(err, "Lyapunov: Sylvester solve", "dtrsyl", info);
  }
  /* X = U Y U' with Y = F / scale */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += UC(i, k) * F[j * n + k];
      W[i * n + j] = s / scale;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += W[i * n + k] * UC(j, k);
      X[i * n + j] = s;
    }
#undef UC
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) {
      double a = 0.5 * (X[i * n + j] + X[j * n + i]);
      if (fabs(C[i * n + j] - C[j * n + i]) <= 1e-14 * (fabs(C[i * n + j]) + fabs(C[j * n + i])))
        X[i * n + j] = X[j * n + i] = a;
    }
  return FLAPDYN_OK;
}

/* flapdyn_lyap; perturbed != 0 also accepts dtrsyl's "perturbed values
   used" (info 1: lambda_i + lambda_j within eps ||T|| of 0), as the Newton
   corrections of flapdyn_care do: their residual check judges the step. */
static int lyap_solve(size_t n, const double *A, const double *C, double *X, int perturbed,
                      flapdyn_err *err) {
  if (n == 0 || n > 512)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "order is %zu, expected 1..512", n);
  int st;
  if ((st = flapdyn_check_finite("A", n, n, A, err))) return st;
  if ((st = flapdyn_check_finite("C", n, n, C, err))) return st;
  size_t nn = n * n;
  double *T = malloc(sizeof(double) * (4 * nn + 2 * n + lyap_lwork(n)));
  if (!T) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Lyapunov equation of order %zu", n);
  double *U = T + nn, *F = U + nn, *W = F + nn, *wr = W + nn, *wi = wr + n, *work = wi + n;
  if ((st = lyap_schur(n, A, T, U, wr, wi, work, err)) == FLAPDYN_OK)
    st = lyap_apply(n, T, U, C, X, perturbed, W, F, err);
  free(T);
  return st;
}

int flapdyn_lyap(size_t n, const double *A, const double *C, double *X, flapdyn_err *err) {
  return lyap_solve(n, A, C, X, 0, err);
}

/* ------------------------------------------------------------ CARE */

static lapack_logical sel_stable_gen(const double *ar, const double *ai, const double *b) {
  (void)ai;
  return *b > 0 && *ar < 0; /* dgges: beta >= 0 */
}

/* symmetric within 1e-12 relative, else EINVAL naming the entries */
static int check_sym(const char *what, size_t n, const double *M, flapdyn_err *err) {
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++)
      if (fabs(M[i * n + j] - M[j * n + i]) > 1e-12 * (fabs(M[i * n + j]) + fabs(M[j * n + i])))
        return flapdyn_fail(err, FLAPDYN_EINVAL,
                            "%s[%zu][%zu] = %g but %s[%zu][%zu] = %g: expected a symmetric %s", what,
                            i + 1, j + 1, M[i * n + j], what, j + 1, i + 1, M[j * n + i], what);
  return FLAPDYN_OK;
}

int flapdyn_riccati_check(size_t n, size_t m, const double *A, const double *B, const double *Q,
                          const double *R, flapdyn_err *err) {
  int st;
  if ((st = flapdyn_check_finite("A", n, n, A, err))) return st;
  if ((st = flapdyn_check_finite("B", n, m, B, err))) return st;
  if ((st = flapdyn_check_finite("Q", n, n, Q, err))) return st;
  if ((st = flapdyn_check_finite("R", m, m, R, err))) return st;
  if ((st = check_sym("Q", n, Q, err))) return st;
  return check_sym("R", m, R, err);
}

static lapack_logical sel_inside_gen(const double *ar, const double *ai, const double *b) {
  return hypot(*ar, *ai) < *b; /* |alpha / beta| < 1, without over/underflow */
}

/* The discrete pencil's eigenvalues come in pairs z, 1/conj(z), and the
   stabilising subspace belongs to the smaller of each pair.  dgges's count
   inside the unit circle can miss n when eigenvalues are computed with
   errors beyond their distance to the circle: a graded pencil (xval seed 2
   case 20: ||Ad|| ~ 1e11, closed-loop |z| down to 3.7e-5, where one small
   eigenvalue came out as alpha = 2e-5, beta = 0), or a pair within rounding
   of the circle.  Then the n eigenvalues of smallest |alpha / beta| are
   taken (blocks in increasing modulus; a complex pair is one 2x2 block) and
   moved first by dtgsen on dgges's Schur form (S, T, Z): its X is only a
   starting point, which the callers refine by Newton steps and check for
   stability.  0 on success, -1 if n cannot be reached without splitting a
   block or dtgsen fails, -2 if out of memory.  Qd: N2 x N2 scratch
   (dtgsen's unused Q). */
static int reorder_smallest(size_t n, double *S, double *T, double *alr, double *ali, double *bet,
                            double *Qd, double *Z) {
  size_t N2 = 2 * n, chosen = 0;
  lapack_logical *sel = malloc(sizeof(lapack_logical) * N2);
  double *key = malloc(sizeof(double) * N2);
  int rc = -1;
  if (!sel || !key) {
    rc = -2;
    goto out;
  }
  for (size_t j = 0; j < N2; j++) {
    sel[j] = 0;
    key[j] = bet[j] > 0 ? hypot(alr[j], ali[j]) / bet[j] : INFINITY;
  }
  while (chosen < n) {
    size_t bj = N2;
    for (size_t j = 0; j < N2; j++) {
      if (sel[j] || (j > 0 && ali[j] < 0 && ali[j - 1] > 0)) continue; /* second of a pair */
      if (bj == N2 || key[j] < key[bj]) bj = j;
    }
    if (bj == N2) goto out;
    size_t sz = ali[bj] > 0 && bj + 1 < N2 ? 2 : 1;
    if (chosen + sz > n) goto out;
    for (size_t k = 0; k < sz; k++) sel[bj + k] = 1;
    chosen += sz;
  }
  lapack_int mm = 0;
  double pl = 0, pr = 0, dif[2] = {0, 0};
  flapdyn_lapack_reset();
  /* ijob 1 (also the projections pl, pr, cheap): LAPACKE 3.9's dtgsen
     allocates no iwork for ijob 0, where dtgsen still writes it */
  lapack_int info = LAPACKE_dtgsen(LAPACK_ROW_MAJOR, 1, 0, 1, sel, (lapack_int)N2, S, (lapack_int)N2, T,
                                   (lapack_int)N2, alr, ali, bet, Qd, (lapack_int)N2, Z, (lapack_int)N2,
                                   &mm, &pl, &pr, dif);
  if (info == 0 && !flapdyn_lapack_rejected(NULL, NULL) && (size_t)mm == n) rc = 0;
out:
  free(sel);
  free(key);
  return rc;
}

int flapdyn_riccati_subspace(size_t n, size_t m, const double *Hx, const double *Jx, int discrete,
                             double *X, flapdyn_err *err) {
  size_t N2 = 2 * n, N3 = N2 + m, nn = n * n;
  for (size_t i = 0; i < nn; i++) X[i] = NAN; /* until dgesvx writes it */
  double *w = malloc(sizeof(double) * (N3 * N3 + N3 + 4 * N2 * N2 + 3 * N2 + 4 * nn + 4 * n));
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!w || !ipiv) {
    free(w);
    free(ipiv);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  }
  double *qf = w, *qtau = qf + N3 * N3, *H2 = qtau + N3, *J2 = H2 + N2 * N2, *vsl = J2 + N2 * N2;
  double *VS = vsl + N2 * N2, *alr = VS + N2 * N2, *ali = alr + N2, *bet = ali + N2;
  double *U11t = bet + N2, *U21t = U11t + nn, *AF = U21t + nn, *W = AF + nn;
  double *er = W + nn, *ec = er + n, *ferr = ec + n; /* ferr: 2n (ferr, berr) */
  int st = FLAPDYN_OK;
  flapdyn_lapack_reset(); /* the checks below report any argument rejection */
  /* compress: Q_f' [H(:, N2:); ...], keep rows m.. of Q_f' H(:, :N2).
     dorgqr reads (LAPACKE NaN-checks) the whole N3 x N3 array: zero it */
  memset(qf, 0, sizeof(double) * N3 * N3);
  for (size_t i = 0; i < N3; i++)
    for (size_t k = 0; k < m; k++) qf[i * N3 + k] = Hx[i * N3 + N2 + k];
  lapack_int info = LAPACKE_dgeqrf(LAPACK_ROW_MAJOR, (lapack_int)N3, (lapack_int)m, qf, (lapack_int)N3, qtau);
  if (info == 0)
    info = LAPACKE_dorgqr(LAPACK_ROW_MAJOR, (lapack_int)N3, (lapack_int)N3, (lapack_int)m, qf, (lapack_int)N3, qtau);
  if ((st = flapdyn_lapack_check(err, "Riccati: QR compression of the extended pencil", "dgeqrf/dorgqr", info)))
    goto done;
  for (size_t i = 0; i < N2; i++)
    for (size_t j = 0; j < N2; j++) {
      double sh = 0, sj = 0;
      for (size_t k = 0; k < N3; k++) {
        double qk = qf[k * N3 + m + i];
        sh += qk * Hx[k * N3 + j];
        sj += qk * Jx[k * N3 + j];
      }
      H2[i * N2 + j] = sh;
      J2[i * N2 + j] = sj;
    }
  lapack_int sdim = 0;
  info = LAPACKE_dgges(LAPACK_ROW_MAJOR, 'N', 'V', 'S', discrete ? sel_inside_gen : sel_stable_gen,
                       (lapack_int)N2, H2, (lapack_int)N2, J2, (lapack_int)N2, &sdim, alr, ali, bet,
                       vsl, (lapack_int)N2, VS, (lapack_int)N2);
  if ((info != 0 && info != (lapack_int)N2 + 2 && info != (lapack_int)N2 + 3) ||
      flapdyn_lapack_rejected(NULL, NULL)) {
    st = flapdyn_lapack_check(err, "Riccati: QZ of the extended pencil", "dgges", info);
    goto done;
  }
  if ((size_t)sdim != n && discrete) {
    int rs = reorder_smallest(n, H2, J2, alr, ali, bet, vsl, VS);
    if (rs == -2) {
      st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
      goto done;
    }
    if (rs == 0) sdim = (lapack_int)n; /* whether P stabilises: the caller checks */
  }
  if ((size_t)sdim != n) {
    st = flapdyn_fail(err, FLAPDYN_ENOCONV,
                      "no stabilising Riccati solution: the %s pencil has %d %s eigenvalues, "
                      "expected %zu (eigenvalues on the %s: (A, B) not stabilisable or (A, Q) "
                      "not detectable)",
                      discrete ? "symplectic" : "Hamiltonian", (int)sdim,
                      discrete ? "inside-the-unit-circle" : "stable", n,
                      discrete ? "unit circle" : "imaginary axis");
    goto done;
  }
  /* X U11 = U21  <=>  U11' X' = U21', by dgesvx (equilibration, rcond) */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      U11t[i * n + j] = VS[j * N2 + i];
      U21t[i * n + j] = VS[(n + j) * N2 + i];
    }
  char equed = 'N';
  double rcond = 0;
  info = LAPACKE_dgesvx(LAPACK_ROW_MAJOR, 'E', 'N', (lapack_int)n, (lapack_int)n, U11t, (lapack_int)n,
                        AF, (lapack_int)n, ipiv, &equed, er, ec, U21t, (lapack_int)n, X,
                        (lapack_int)n, &rcond, ferr, ferr + n, W);
  if ((info != 0 && info != (lapack_int)n + 1) || !(rcond > 1e-14)) {
    st = flapdyn_fail(err, FLAPDYN_ENOCONV,
                      "no stabilising Riccati solution: U11 of the stable invariant subspace is "
                      "singular (reciprocal condition %.3g): (A, B) may not be stabilisable or "
                      "(A, Q) not detectable", rcond);
    goto done;
  }
  /* X holds X' = X: symmetrise */
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) X[i * n + j] = X[j * n + i] = 0.5 * (X[i * n + j] + X[j * n + i]);
done:
  free(ipiv);
  free(w);
  return st;
}

/* Riccati residual Rr = A'X + XA - X G X + Q with G = F' F given by its
   factor F (m x n; F = L^-1 B', R = L L'), so that G is never formed: X G X
   = (F X)' (F X) keeps the contribution of every input whatever the spread
   of R.  V: m x n scratch, W2: n x n scratch.  Returns
   ||Rr||_F / || |Q| + |A'||X| + |X||A| + (|F||X|)'(|F||X|) ||_F (|.|
   elementwise; 0/0 = 0): the rounding error of evaluating Rr in double is a
   few eps of that, so it steers the double-precision Newton steps.  It is
   not what flapdyn_care reports: when the terms cancel (large P, small R)
   that denominator can exceed the normwise one by 1e9 and hide a wrong P
   (xval case 557); see care_res_ld. */
static double care_res(size_t n, size_t m, const double *A, const double *F, const double *Q,
                       const double *X, double *V, double *W2, double *Rr) {
  double nr = 0, nd = 0;
  for (int pass = 0; pass < 2; pass++) {
    /* pass 0: the residual; pass 1: the same products in absolute values */
    for (size_t k = 0; k < m; k++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t i = 0; i < n; i++) s += pass ? fabs(F[k * n + i]) * fabs(X[i * n + j]) : F[k * n + i] * X[i * n + j];
        V[k * n + j] = s; /* F X */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double u = 0;
        for (size_t k = 0; k < n; k++) {
          double a = A[k * n + i], xk = X[k * n + j];
          u += pass ? fabs(a) * fabs(xk) : a * xk;
        }
        W2[i * n + j] = u; /* A' X */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double xgx = 0;
        for (size_t k = 0; k < m; k++) xgx += V[k * n + i] * V[k * n + j];
        double q = Q[i * n + j];
        if (pass) {
          double d = fabs(q) + W2[i * n + j] + W2[j * n + i] + xgx;
          nd += d * d;
        } else {
          double r = q + W2[i * n + j] + W2[j * n + i] - xgx; /* X A = (A' X)' for symmetric X */
          Rr[i * n + j] = r;
          nr += r * r;
        }
      }
  }
  return nd > 0 ? sqrt(nr / nd) : sqrt(nr);
}

/* Up to `steps` Newton steps on A'X + XA - XGX + Q = 0 (G = F'F) as defect
   correction, (A - G X)' dX + dX (A - G X) + Res(X) = 0, X += dX, kept only
   while the relative residual falls.  On entry Rr = Res(X) and res its
   relative size (care_res); returns the final relative residual. */
static double care_newton(size_t n, size_t m, const double *A, const double *F, const double *Q,
                          double *X, int steps, double res, double *Ac, double *Xn, double *V,
                          double *W2, double *Rr) {
  size_t nn = n * n;
  for (int it = 0; it < steps && res > 4 * DBL_EPSILON; it++) {
    for (size_t k = 0; k < m; k++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t i = 0; i < n; i++) s += F[k * n + i] * X[i * n + j];
        V[k * n + j] = s; /* F X */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t k = 0; k < m; k++) s += F[k * n + i] * V[k * n + j];
        Ac[i * n + j] = A[i * n + j] - s; /* A - F'(F X) */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++) Rr[i * n + j] = Rr[j * n + i] = 0.5 * (Rr[i * n + j] + Rr[j * n + i]);
    flapdyn_err e2;
    if (lyap_solve(n, Ac, Rr, Xn, 1, &e2) != FLAPDYN_OK) break;
    for (size_t i = 0; i < nn; i++) Xn[i] += X[i];
    double r2 = care_res(n, m, A, F, Q, Xn, V, W2, Rr);
    if (!(r2 < res)) break;
    memcpy(X, Xn, sizeof(double) * nn);
    res = r2;
  }
  return res;
}

/* The Riccati residual of X in the user's coordinates, evaluated in long
   double (as the equation is stated, with R^-1 applied by the long double
   Cholesky factor Lr of R, m x m lower, row-major):
     Rr = A'X + XA - (XB) R^-1 (B'X) + Q   (stored rounded to double),
   returns ||Rr||_F / (||A'X||_F + ||XA||_F + ||XGX||_F + ||Q||_F) (0/0 = 0),
   the normwise backward error that flapdyn_care reports.  Double
   evaluation would bury the residual under its own rounding error when
   the terms cancel (large P, small R).  wl: 2nm + n*n long doubles;
   after the call wl + nm holds Y = R^-1 B'X (m x n); *denp (if not NULL)
   gets the denominator. */
static double care_res_ld(size_t n, size_t m, const double *A, const double *B, const long double *Lr,
                          const double *Q, const double *X, long double *wl, double *Rr, double *denp) {
  long double *XB = wl, *Y = XB + n * m, *T1 = Y + n * m;
  for (size_t i = 0; i < n; i++)
    for (size_t k = 0; k < m; k++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)X[i * n + q] * B[q * m + k];
      XB[i * m + k] = s;
    }
  /* Y = R^-1 (XB)' column by column: L z = y, L' w = z */
  for (size_t k = 0; k < m; k++)
    for (size_t j = 0; j < n; j++) Y[k * n + j] = XB[j * m + k];
  flapdyn_mat_cholsolve_ld(m, n, Lr, Y);
  long double n1 = 0, n3 = 0, nq = 0, nr = 0;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = 0;
      for (size_t q = 0; q < n; q++) s += (long double)A[q * n + i] * X[q * n + j];
      T1[i * n + j] = s; /* A' X */
      n1 += s * s;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double t3 = 0;
      for (size_t k = 0; k < m; k++) t3 += XB[i * m + k] * Y[k * n + j];
      long double r = (long double)Q[i * n + j] + T1[i * n + j] + T1[j * n + i] - t3;
      Rr[i * n + j] = (double)r;
      n3 += t3 * t3;
      nq += (long double)Q[i * n + j] * Q[i * n + j];
      nr += r * r;
    }
  long double den = 2 * sqrtl(n1) + sqrtl(n3) + sqrtl(nq);
  if (denp) *denp = (double)den;
  return den > 0 ? (double)(sqrtl(nr) / den) : (double)sqrtl(nr);
}

/* Orders up to which the Newton corrections of flapdyn_care solve their
   Lyapunov equation as its Kronecker form in long double (n^2 unknowns,
   O(n^6) work: 1e7 flops at 16). */
#define CARE_KRON_LD_MAX 16

/* Ac' X + X Ac + C = 0 for X (n x n, row-major), Ac in long double, by
   Gaussian elimination with partial pivoting on the n^2 x n^2 Kronecker
   form, in long double.  Bartels-Stewart in double (lyap_solve) is
   accurate to eps ||Ac|| / sep relative, O(1) when the closed loop's
   eigenvalues span 1e16 (a slow integrator state next to a fast mode:
   xval case 636), and its Newton corrections then diverge; in long
   double the same bound is 2048 times smaller.  Returns 0, or -1 (no
   memory, or singular). */
static int lyap_kron_ld(size_t n, const long double *Ac, const double *C, double *X) {
  size_t N = n * n;
  long double *L = calloc(N * N + N, sizeof(long double));
  if (!L) return -1;
  long double *b = L + N * N;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      size_t row = i * n + j;
      for (size_t k = 0; k < n; k++) {
        L[row * N + k * n + j] += Ac[k * n + i]; /* (Ac' X)_ij */
        L[row * N + i * n + k] += Ac[k * n + j]; /* (X Ac)_ij */
      }
      b[row] = -(long double)C[row];
    }
  int st = 0;
  for (size_t c = 0; c < N && st == 0; c++) {
    size_t piv = c;
    for (size_t r = c + 1; r < N; r++)
      if (fabsl(L[r * N + c]) > fabsl(L[piv * N + c])) piv = r;
    if (!(L[piv * N + c] != 0)) {
      st = -1;
      break;
    }
    if (piv != c) {
      for (size_t k = c; k < N; k++) {
        long double t = L[c * N + k];
        L[c * N + k] = L[piv * N + k];
        L[piv * N + k] = t;
      }
      long double t = b[c];
      b[c] = b[piv];
      b[piv] = t;
    }
    for (size_t r = c + 1; r < N; r++) {
      long double f = L[r * N + c] / L[c * N + c];
      if (f == 0) continue;
      for (size_t k = c + 1; k < N; k++) L[r * N + k] -= f * L[c * N + k];
      b[r] -= f * b[c];
    }
  }
  for (size_t r = N; st == 0 && r-- > 0;) {
    long double s = b[r];
    for (size_t k = r + 1; k < N; k++) s -= L[r * N + k] * b[k];
    b[r] = s / L[r * N + r];
    if (!isfinite((double)b[r])) st = -1;
  }
  if (st == 0)
    for (size_t k = 0; k < N; k++) X[k] = (double)b[k];
  free(L);
  return st;
}

/* Acl = A - B Y in long double, Y = R^-1 B'X as care_res_ld leaves it in
   wl: the closed loop of X, for the Kronecker corrections. */
static void care_acl_ld(size_t n, size_t m, const double *A, const double *B, const long double *wl,
                        long double *Acl) {
  const long double *Y = wl + n * m;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      long double s = A[i * n + j];
      for (size_t k = 0; k < m; k++) s -= (long double)B[i * m + k] * Y[k * n + j];
      Acl[i * n + j] = s;
    }
}

/* The rounding floor of X with closed loop Acl (care_acl_ld):
   (eps/2) || |Acl'||X| + |X||Acl| ||_F / den, den the denominator of the
   relative residual: to first order a bound on the residual that rounding
   the exact solution to double leaves (Res(P* + E) = Acl'E + E Acl - EGE,
   |E| <= (eps/2)|P*|).  Above it a Newton step can still gain. */
static double care_floor(size_t n, const long double *Acl, const double *X, double den) {
  double f = 0;
  if (n <= 16) { /* the same sums on |Acl|, |X| tabulated in double */
    double ab[256], xb[256];
    for (size_t k = 0; k < n * n; k++) {
      ab[k] = fabs((double)Acl[k]);
      xb[k] = fabs(X[k]);
    }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double a = 0, b = 0;
        for (size_t k = 0; k < n; k++) {
          a += ab[k * n + i] * xb[k * n + j];
          b += xb[i * n + k] * ab[k * n + j];
        }
        f += (a + b) * (a + b);
      }
    return den > 0 ? 0.5 * DBL_EPSILON * sqrt(f) / den : 0;
  }
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double a = 0, b = 0;
      for (size_t k = 0; k < n; k++) {
        a += fabs((double)Acl[k * n + i]) * fabs(X[k * n + j]); /* (|Acl'||X|)_ij */
        b += fabs(X[i * n + k]) * fabs((double)Acl[k * n + j]); /* (|X||Acl|)_ij */
      }
      f += (a + b) * (a + b);
    }
  return den > 0 ? 0.5 * DBL_EPSILON * sqrt(f) / den : 0;
}

/* Newton steps (defect correction) on the original equation with the
   residual in long double: (A - G X)' dX + dX (A - G X) + Res(X) = 0,
   X += dX (symmetrised).  Near the accuracy floor of double (the residual
   that rounding the solution to double leaves; far above n eps when the
   four terms cancel) the residual of successive iterates jitters rather
   than falls: the iteration goes on from each new iterate, keeps the best
   one (returned in X), and stops after `steps` steps, after 3 steps in a
   row without a new best, when the residual is 0, or when it grows 1e6
   times past the best (divergence).  The corrections come from dtrsyl
   (lyap_solve), accurate to about eps ||Acl|| / sep: when the closed
   loop's eigenvalues span 1e16 they are wrong by O(1) and the iteration
   stalls or diverges.  So after the first step without a new best, if the
   best residual is still above the rounding floor (care_floor) and n <=
   CARE_KRON_LD_MAX, the iteration restarts from the best iterate with
   corrections from the long double Kronecker solve (lyap_kron_ld, closed
   loop in long double): 2048 times more accurate, at O(n^6) cost, paid
   only where dtrsyl stalls (xval case 636).  RB = R^-1 B' (m x n).
   Returns the relative residual of X. */
static double care_newton_ld(size_t n, size_t m, const double *A, const double *B, const double *RB,
                             const long double *Lr, const double *Q, double *X, int steps, double *Ac,
                             double *Xn, double *V, double *Rr, long double *wl) {
  size_t nn = n * n;
  double *Xc = malloc(sizeof(double) * nn); /* the current iterate (X holds the best) */
  long double *Acl = n <= CARE_KRON_LD_MAX ? malloc(sizeof(long double) * nn) : NULL; /* NULL: dtrsyl only */
  if (!Xc) {
    free(Acl);
    return care_res_ld(n, m, A, B, Lr, Q, X, wl, Rr, NULL);
  }
  memcpy(Xc, X, sizeof(double) * nn);
  double den = 0, dn = 0;
  double best = care_res_ld(n, m, A, B, Lr, Q, X, wl, Rr, &den);
  int stale = 0, kron = 0; /* kron: corrections by lyap_kron_ld */
  for (int it = 0; it < steps && best > 0 && stale < 3; it++) {
    for (size_t k = 0; k < m; k++)
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t i = 0; i < n; i++) s += RB[k * n + i] * Xc[i * n + j];
        V[k * n + j] = s; /* R^-1 B' X */
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double s = A[i * n + j];
        for (size_t k = 0; k < m; k++) s -= B[i * m + k] * V[k * n + j];
        Ac[i * n + j] = s;
      }
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++) Rr[i * n + j] = Rr[j * n + i] = 0.5 * (Rr[i * n + j] + Rr[j * n + i]);
    flapdyn_err e2;
    int solved = 0;
    if (kron) { /* wl holds Y = R^-1 B'Xc from the care_res_ld call on Xc */
      care_acl_ld(n, m, A, B, wl, Acl);
      solved = lyap_kron_ld(n, Acl, Rr, Xn) == 0;
    }
    if (!solved && lyap_solve(n, Ac, Rr, Xn, 1, &e2) != FLAPDYN_OK) break;
    for (size_t i = 0; i < nn; i++) Xn[i] += Xc[i];
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++) Xn[i * n + j] = Xn[j * n + i] = 0.5 * (Xn[i * n + j] + Xn[j * n + i]);
    double r2 = care_res_ld(n, m, A, B, Lr, Q, Xn, wl, Rr, &dn); /* Rr: Res(Xn), the next defect */
    if (!(r2 <= 1e6 * best)) break;                              /* diverging (or NaN) */
    memcpy(Xc, Xn, sizeof(double) * nn);
    if (r2 < best) {
      memcpy(X, Xn, sizeof(double) * nn);
      best = r2;
      den = dn;
      stale = 0;
      continue;
    }
    stale++;
    if (!kron && Acl) {
      /* is the best above its rounding floor?  then restart from it with
         the long double corrections */
      (void)care_res_ld(n, m, A, B, Lr, Q, X, wl, Rr, &den);
      care_acl_ld(n, m, A, B, wl, Acl);
      if (best > care_floor(n, Acl, X, den)) {
        kron = 1;
        stale = 0;
        memcpy(Xc, X, sizeof(double) * nn); /* Rr, wl: those of X */
      } else
        (void)care_res_ld(n, m, A, B, Lr, Q, Xc, wl, Rr, NULL); /* back to Xc's defect */
    }
  }
  free(Xc);
  free(Acl);
  return best;
}

/* Pointers into flapdyn_care's workspace (n x n: nn, m x n: mn doubles). */
typedef struct care_ws {
  double *X, *Rr, *Pn, *Ac, *As, *Gs, *Qs, *W2; /* n x n */
  double *t;                                   /* n */
  double *Fs, *V;                              /* m x n */
} care_ws;

/* The stable deflating subspace of the extended pencil (Van Dooren 1981,
   Arnold & Laub 1984; as scipy's solve_continuous_are and SLICOT SB02OD):
     H = [A 0 B; -Q -A' 0; 0 B' R],  J = diag(I, I, 0)   (2n+m square),
   which keeps B and R apart (G is never formed), built in the coordinates
   x = T0 x^ (T0 = diag(t0), powers of 2; t0 NULL: T0 = I), i.e. from
   (T0^-1 A T0, T0^-1 B, T0 Q T0, R).  Scaling, undone at the end exactly
   (powers of 2): dgebal on |H| + |J| without the diagonal gives d; the
   states get the symplectic part x^ = T x~, T = diag(t), t_i =
   2^-round((log2 d_{n+i} - log2 d_i) / 2) (Benner 1997), the inputs
   d_{2n+k}.  Then flapdyn_riccati_subspace (QR compression, ordered QZ,
   X = U21 U11^-1), up to `refine` Newton steps on the scaled equation (its
   Lyapunov equations are balanced), and the unscaling P = beta (T0 T)^-1 X
   (T0 T)^-1.  G = B R^-1 B', F = L^-1 B' (R = L L').  dg (n) gets the
   diagonal of the subspace's P before the Newton steps (care_rescale),
   also when U11 is ill-conditioned (ENOCONV; NaN where there is no X). */
static int care_pencil(size_t n, size_t m, const double *A, const double *B, const double *Q,
                       const double *R, const double *G, const double *F, const double *t0, int refine,
                       double *P, double *dg, const care_ws *w, flapdyn_err *err) {
  size_t N2 = 2 * n, N3 = N2 + m;
  double *X = w->X, *Rr = w->Rr, *Pn = w->Pn, *Ac = w->Ac, *As = w->As, *Gs = w->Gs, *Qs = w->Qs;
  double *W2 = w->W2, *t = w->t, *Fs = w->Fs, *V = w->V;
  double *pw = malloc(sizeof(double) * (3 * N3 * N3 + N3));
  if (!pw) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  double *Hx = pw, *Jx = Hx + N3 * N3, *qf = Jx + N3 * N3, *qtau = qf + N3 * N3;
#define S0(i) (t0 ? t0[i] : 1.0)
  /* P = beta P^ with beta = 4^round(log4 (||Q|| / ||G||)^(1/4)) (Frobenius
     norms of the state-scaled Q and G; the fourth root, not the square root
     that would equalise them, is what the corpus was validated with): the pencil of
     (Q/beta, R/beta), whose solution is P/beta (the equation is homogeneous
     in (P, Q, R)), keeps U11 well-conditioned when R or Q is huge. */
  double beta = 1.0;
  {
    double sg = 0, sq = 0;
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) {
        double g = G[i * n + j] / (S0(i) * S0(j)), q = Q[i * n + j] * S0(i) * S0(j);
        sg += g * g;
        sq += q * q;
      }
    if (sg > 0 && sq > 0) beta = ldexp(1.0, 2 * (int)lround(0.125 * (log2(sqrt(sq)) - log2(sqrt(sg)))));
  }
  memset(Hx, 0, sizeof(double) * 2 * N3 * N3);
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) {
      Hx[i * N3 + j] = A[i * n + j] * S0(j) / S0(i);
      Hx[(n + i) * N3 + j] = -Q[i * n + j] * S0(i) * S0(j) / beta;
      Hx[(n + i) * N3 + n + j] = -A[j * n + i] * S0(i) / S0(j);
    }
    for (size_t k = 0; k < m; k++) {
      Hx[i * N3 + N2 + k] = B[i * m + k] / S0(i);
      Hx[(N2 + k) * N3 + n + i] = B[i * m + k] / S0(i);
    }
  }
  for (size_t k = 0; k < m; k++)
    for (size_t l = 0; l < m; l++) Hx[(N2 + k) * N3 + N2 + l] = R[k * m + l] / beta;
  for (size_t i = 0; i < N2; i++) Jx[i * N3 + i] = 1;
  double *dsc = qtau; /* N3 scale factors (qtau is free until the QR) */
  {
    for (size_t i = 0; i < N3; i++)
      for (size_t j = 0; j < N3; j++) qf[i * N3 + j] = i == j ? 0 : fabs(Hx[i * N3 + j]) + fabs(Jx[i * N3 + j]);
    lapack_int ilo, ihi;
    if (LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', (lapack_int)N3, qf, (lapack_int)N3, &ilo, &ihi, dsc) != 0)
      for (size_t i = 0; i < N3; i++) dsc[i] = 1;
    for (size_t i = 0; i < N3; i++)
      if (!(dsc[i] > 0) || !isfinite(dsc[i])) dsc[i] = 1;
    for (size_t i = 0; i < n; i++) {
      double ti = ldexp(1.0, -(int)lround(0.5 * (log2(dsc[n + i]) - log2(dsc[i]))));
      dsc[i] = 1 / ti;
      dsc[n + i] = ti;
      t[i] = ti * S0(i); /* the whole state scaling T0 T */
    }
    /* H <- D H D^-1 with D = diag(1/t, t, d_inputs), J likewise */
    for (size_t i = 0; i < N3; i++)
      for (size_t j = 0; j < N3; j++) {
        Hx[i * N3 + j] *= dsc[i] / dsc[j];
        Jx[i * N3 + j] *= dsc[i] / dsc[j];
      }
  }
#undef S0
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      As[i * n + j] = A[i * n + j] * t[j] / t[i];
      Gs[i * n + j] = beta * G[i * n + j] / (t[i] * t[j]);
      Qs[i * n + j] = Q[i * n + j] * t[i] * t[j] / beta;
    }
  for (size_t k = 0; k < m; k++)
    for (size_t j = 0; j < n; j++) Fs[k * n + j] = sqrt(beta) * F[k * n + j] / t[j];
  int st = flapdyn_riccati_subspace(n, m, Hx, Jx, 0, X, err);
  free(pw);
  for (size_t i = 0; i < n; i++) dg[i] = beta * X[i * n + i] / (t[i] * t[i]); /* NaN if no X */
  if (st) return st;
  double res = care_res(n, m, As, Fs, Qs, X, V, W2, Rr);
  care_newton(n, m, As, Fs, Qs, X, refine, res, Ac, Pn, V, W2, Rr);
  /* unscale: P = beta T^-1 X T^-1 (exact) */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) P[i * n + j] = beta * X[i * n + j] / (t[i] * t[j]);
  return FLAPDYN_OK;
}

/* From care_pencil's P: Newton on the original equation (in double, then
   with the residual in long double: the residual reported is that of the P
   returned, in the user's coordinates), K = -R^-1 B' P rounded once from
   long double (R^-1 applied by the long double Cholesky factor Lr: the Y
   of care_res_ld at the returned P), and the closed-loop eigenvalues. */
static int care_finish(size_t n, size_t m, const double *A, const double *B, const double *Q,
                       const double *F, const double *RB, const long double *Lr, int refine, double *P,
                       double *K, double *wr, double *wi, double *resid, const care_ws *w,
                       long double *wl, flapdyn_err *err) {
  double *Rr = w->Rr, *Pn = w->Pn, *Ac = w->Ac, *W2 = w->W2, *V = w->V;
  care_newton(n, m, A, F, Q, P, refine, care_res(n, m, A, F, Q, P, V, W2, Rr), Ac, Pn, V, W2, Rr);
  *resid = care_newton_ld(n, m, A, B, RB, Lr, Q, P, 2 * refine + 4, Ac, Pn, V, Rr, wl);
  (void)care_res_ld(n, m, A, B, Lr, Q, P, wl, Rr, NULL);
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < n; j++) K[i * n + j] = -(double)wl[n * m + i * n + j];
  flapdyn_mat_closed_loop(n, m, A, B, K, Ac);
  return flapdyn_eig(n, Ac, wr, wi, NULL, NULL, err);
}

/* The state scaling of a further attempt of care_pencil: t0_i = 2^-round(
   log2 |dg_i| / 2), dg the diagonal of the previous attempt's subspace
   solution (before its Newton steps; t0_i = 1 where dg_i is 0 or not
   finite), so that the scaled solution T0 P T0 has a diagonal near 1
   (returns 0 when T0 = I: nothing to gain).  The
   pencil's balancing sees the size of A, B, Q, R, not that of P: a fast
   unstable mode a reached only through tiny B entries b has P_ii ~ 2 a r /
   b^2 (2.4e20 in xval case 354), far from the sqrt(q r) / b that balancing
   the pencil assumes; the subspace is then inaccurate and its closed loop
   unstable, but its P_ii have the right magnitude.  (Newton steps from it
   may converge to a non-stabilising solution, whose P_ii do not.) */
#define CARE_RESCALE_MAX 2
static int care_rescale(size_t n, const double *dg, double *t0) {
  int any = 0;
  for (size_t i = 0; i < n; i++) {
    double d = fabs(dg[i]);
    int e = d > 0 && isfinite(d) ? -(int)lround(0.5 * log2(d)) : 0;
    t0[i] = ldexp(1.0, e < -480 ? -480 : e > 480 ? 480 : e);
    any |= e != 0;
  }
  return any;
}

/* ---- The fast first attempt of flapdyn_care (care_fast) */

static lapack_logical sel_stable(const double *re, const double *im) {
  (void)im;
  return *re < 0;
}

/* Diagonal scaling d (powers of 2) that balances the off-diagonal part of
   the nonnegative N x N matrix M (column-major, overwritten by
   D^-1 M D): the iteration of LAPACK's dgebal (Parlett & Reinsch 1969) in
   1-norms, at most 32 sweeps. */
static void balance_abs(size_t N, double *M, double *d) {
  for (size_t i = 0; i < N; i++) d[i] = 1;
  for (int sweep = 0, noconv = 1; noconv && sweep < 32; sweep++) {
    noconv = 0;
    for (size_t i = 0; i < N; i++) {
      double c = 0, r = 0;
      for (size_t j = 0; j < N; j++)
        if (j != i) {
          c += M[i * N + j]; /* column i */
          r += M[j * N + i]; /* row i */
        }
      if (!(c > 0) || !(r > 0) || !isfinite(c) || !isfinite(r)) continue;
      double g = r / 2, f = 1, s = c + r;
      while (c < g && f < 0x1p500) {
        f *= 2;
        c *= 4;
      }
      g = r * 2;
      while (c >= g && f > 0x1p-500) {
        f /= 2;
        c /= 4;
      }
      if ((c + r) / f < 0.95 * s) {
        d[i] *= f;
        noconv = 1;
        for (size_t j = 0; j < N; j++) {
          M[j * N + i] /= f; /* row i */
          M[i * N + j] *= f; /* column i */
        }
      }
    }
  }
}

/* Newton steps of care_fast at most, and its acceptance thresholds. */
#define CARE_FAST_STEPS 3
#define CARE_FAST_COND 1e8
#define CARE_FAST_KAPPA 1e10
#define CARE_FAST_KERR 8.0

/* care_fast's workspace: doubles, then lapack_ints (n), long doubles (n^2
   in their own block). */
static size_t care_fast_nd(size_t n, size_t m) {
  size_t N2 = 2 * n, nn = n * n;
  return 2 * N2 * N2 + 3 * N2 + lyap_lwork(N2) + n + 13 * nn + 2 * n + m * n + n; /* + n: ipiv */
}

/* The fast first attempt: the ordered real Schur form of the balanced
   Hamiltonian (flapdyn's method of 2026-12-13), Newton steps with the
   residual in long double, and an a-posteriori estimate (first order in
   the computed residual) that its K is within 8 eps ||K||_F of the exact
   one; 1 if accepted (P, K, wr, wi, *resid
   written as flapdyn_care returns them), 0 if not (outputs untouched: the
   extended pencil's path then runs from scratch, as if no attempt had
   been made).

   1. H = [A, -b G; -Q/b, -A'], b = 2^round(log2 sqrt(||Q|| / ||G||)), in
      states scaled by powers of 2, t_i = sqrt(d_i / d_{n+i}) rounded, d the
      balancing of |H| without its diagonal (its symplectic part, as
      care_pencil does); dgees with the stable eigenvalues first: exactly n.
   2. X = U21 U11^-1 by LU; [U11; U21] has orthonormal columns, so
      cond_2(U11) <= sqrt(1 + ||X||_F^2) <= CARE_FAST_COND.
   3. Newton steps on the user's equation (care_res_ld's long double
      residual, dtrsyl corrections) until the P at hand is at its rounding
      floor (care_floor) and its own Newton correction dP = L^-1(-Res(P))
      moves K by at most y = CARE_FAST_KERR eps ||K||_F; at most
      CARE_FAST_STEPS corrections are applied, the last (checked) one is
      not.  L: E -> Acl'E + E Acl, Acl = A - G P.
   4. K = -R^-1 B'P from long double (as care_finish); A + B K stable
      (flapdyn_eig: the eigenvalues returned); residual <= the tolerance.
   5. H_L with Acl'H_L + H_L Acl = -I on the same Schur form: ||L^-1||_2 =
      ||H_L||_2 (Hewer & Kenney 1988), and kappa = 2 ||H_L||_F ||Acl||_F >=
      the condition number of L, at most CARE_FAST_KAPPA: dtrsyl's dP is
      then accurate to about n eps kappa relative.
   6. P - P* = E satisfies L(E) = Res(P) + E G E exactly, so E = -dP -
      L^-1(E G E) and ||K - K*||_F <= e = ||R^-1 B' dP||_F + ||R^-1 B'||_F
      (n eps kappa ||dP||_F + 4 ||H_L||_F ||F dP||_F^2) (G = F'F; ||E|| <=
      2 ||dP|| to first order) plus the rounding of K from long double.
      Accepted when e <= y.  e takes the long double residual as exact:
      its own rounding, about (n + m) 2^-64 (||A'P|| + ||PGP|| + ||Q||),
      becomes an error of up to ||H_L|| times that in P, which e does not
      bound and which limits the pencil path's Newton steps (driven by the
      same residual) just as much (xval case 882: K 21 eps off a 40-digit
      solution where e said 2 eps; the pencil path's K 52 eps off).  A
      problem whose e stays above y (ill-conditioned, badly scaled,
      near-singular) goes to the pencil.
   Workspace: fw care_fast_nd(n, m) doubles, Acl n^2 long doubles. */
static int care_fast(size_t n, size_t m, const double *A, const double *B, const double *Q,
                     const double *G, const double *F, const double *RB, const long double *Lr,
                     double *P, double *K, double *wr, double *wi, double *resid, long double *wl,
                     double *fw, long double *Acl) {
  size_t N2 = 2 * n, nn = n * n;
  double *H = fw, *VS = H + N2 * N2, *hr = VS + N2 * N2, *hi = hr + N2, *dsc = hi + N2;
  double *work = dsc + N2, *t = work + lyap_lwork(N2), *U11 = t + n, *Z = U11 + nn, *Pf = Z + nn;
  double *Rr = Pf + nn, *Ac = Rr + nn, *dP = Ac + nn, *Ts = dP + nn, *Us = Ts + nn, *W = Us + nn;
  double *Fw = W + nn, *HL = Fw + nn, *Eye = HL + nn, *Kf = Eye + nn, *wrf = Kf + m * n, *wif = wrf + n;
  lapack_int *ipiv = (lapack_int *)(void *)(wif + n); /* n of them (<= n doubles) */
  lapack_logical *bwork = (lapack_logical *)(void *)Z; /* N2 of them; Z is free until step 2 */
  int ok = 0;
  flapdyn_err e2;
  /* 1. the balanced Hamiltonian, column-major */
  double sg = fro(nn, G), sq = fro(nn, Q);
  double b = sg > 0 && sq > 0 ? ldexp(1.0, (int)lround(0.5 * (log2(sq) - log2(sg)))) : 1.0;
#define HC(i, j) H[(size_t)(j) * N2 + (i)]
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      HC(i, j) = A[i * n + j];
      HC(i, n + j) = -b * G[i * n + j];
      HC(n + i, j) = -Q[i * n + j] / b;
      HC(n + i, n + j) = -A[j * n + i];
    }
  for (size_t k = 0; k < N2 * N2; k++) VS[k] = fabs(H[k]);
  balance_abs(N2, VS, dsc);
  for (size_t i = 0; i < n; i++) {
    double ti = ldexp(1.0, -(int)lround(0.5 * (log2(dsc[n + i]) - log2(dsc[i]))));
    t[i] = ti;
    dsc[i] = 1 / ti;
    dsc[n + i] = ti;
  }
  for (size_t j = 0; j < N2; j++)
    for (size_t i = 0; i < N2; i++) HC(i, j) *= dsc[i] / dsc[j]; /* exact: powers of 2 */
#undef HC
  lapack_int sdim = 0;
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgees_work(LAPACK_COL_MAJOR, 'V', 'S', sel_stable, (lapack_int)N2, H,
                                       (lapack_int)N2, &sdim, hr, hi, VS, (lapack_int)N2, work,
                                       (lapack_int)lyap_lwork(N2), bwork);
  if (info != 0 || flapdyn_lapack_rejected(NULL, NULL) || (size_t)sdim != n) goto out;
  /* 2. U11' X' = U21' (column-major U11; Z = U21' column-major) */
  for (size_t j = 0; j < n; j++)
    for (size_t i = 0; i < n; i++) {
      U11[j * n + i] = VS[j * N2 + i];
      Z[i * n + j] = VS[j * N2 + n + i];
    }
  info = LAPACKE_dgetrf_work(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)n, U11, (lapack_int)n, ipiv);
  if (info != 0) goto out;
  info = LAPACKE_dgetrs_work(LAPACK_COL_MAJOR, 'T', (lapack_int)n, (lapack_int)n, U11, (lapack_int)n, ipiv,
                             Z, (lapack_int)n);
  double cond = sqrt(1 + fro(nn, Z) * fro(nn, Z));
  if (info != 0 || flapdyn_lapack_rejected(NULL, NULL) || !(cond <= CARE_FAST_COND)) goto out;
  /* Z = X' (column-major) = X: P = b T^-1 X T^-1, symmetrised */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) Pf[i * n + j] = 0.5 * b * (Z[j * n + i] + Z[i * n + j]) / (t[i] * t[j]);
  /* 3. Newton steps */
  double nRB = fro(m * n, RB), den = 0, fl = 0, res = 0, ek = 0, ydst = 0;
  int steps = 0;
  for (;; steps++) {
    res = care_res_ld(n, m, A, B, Lr, Q, Pf, wl, Rr, &den);
    if (!isfinite(res)) goto out;
    care_acl_ld(n, m, A, B, wl, Acl);
    fl = care_floor(n, Acl, Pf, den);
    for (size_t i = 0; i < nn; i++) Ac[i] = (double)Acl[i];
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++) Rr[i * n + j] = Rr[j * n + i] = 0.5 * (Rr[i * n + j] + Rr[j * n + i]);
    if (lyap_schur(n, Ac, Ts, Us, wrf, wif, work, &e2) || lyap_apply(n, Ts, Us, Rr, dP, 1, W, Fw, &e2))
      goto out;
    double s2 = 0, y2 = 0;
    for (size_t k = 0; k < m; k++)
      for (size_t j = 0; j < n; j++) {
        double sk = 0, yk = (double)wl[n * m + k * n + j];
        for (size_t i = 0; i < n; i++) sk += RB[k * n + i] * dP[i * n + j];
        s2 += sk * sk;
        y2 += yk * yk;
      }
    ek = sqrt(s2);
    ydst = CARE_FAST_KERR * DBL_EPSILON * sqrt(y2); /* 8 eps ||K||_F */
    if ((res <= fl && ek <= ydst) || steps == CARE_FAST_STEPS) break;
    for (size_t i = 0; i < nn; i++) Pf[i] += dP[i];
    for (size_t i = 0; i < n; i++)
      for (size_t j = i + 1; j < n; j++) Pf[i * n + j] = Pf[j * n + i] = 0.5 * (Pf[i * n + j] + Pf[j * n + i]);
  }
  if (!(res <= fl) || !(res <= FLAPDYN_CARE_RESID_TOL) || !(ek <= ydst)) goto out;
  /* 4. K (wl holds Y = R^-1 B'P of Pf) and the closed loop A + B K */
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < n; j++) Kf[i * n + j] = -(double)wl[n * m + i * n + j];
  flapdyn_mat_closed_loop(n, m, A, B, Kf, Z);
  if (flapdyn_eig(n, Z, wrf, wif, NULL, NULL, &e2) || !(wrf[n - 1] < 0)) goto out;
  /* 5. H_L on the Schur form of Acl (Ts, Us from the last step) */
  for (size_t i = 0; i < nn; i++) Eye[i] = 0;
  for (size_t i = 0; i < n; i++) Eye[i * n + i] = 1;
  if (lyap_apply(n, Ts, Us, Eye, HL, 1, W, Fw, &e2)) goto out;
  double nH = fro(nn, HL), kappa = 2 * nH * fro(nn, Ac);
  if (!(kappa <= CARE_FAST_KAPPA)) goto out;
  /* 6. the K error bound against the yardstick */
  double ndP = fro(nn, dP), fe = 0;
  for (size_t k = 0; k < m; k++)
    for (size_t j = 0; j < n; j++) {
      double sk = 0;
      for (size_t i = 0; i < n; i++) sk += F[k * n + i] * dP[i * n + j];
      fe += sk * sk; /* ||F dP||_F^2 >= ||dP G dP||_2 */
    }
  double est = ek + nRB * ((double)n * DBL_EPSILON * kappa * ndP + 4 * nH * fe);
  if (!(est <= ydst)) goto out;
  memcpy(P, Pf, sizeof(double) * nn);
  memcpy(K, Kf, sizeof(double) * m * n);
  memcpy(wr, wrf, sizeof(double) * n);
  memcpy(wi, wif, sizeof(double) * n);
  *resid = res;
  ok = 1;
out:
  return ok;
}

/* The paths of care_solve. */
enum { CARE_BOTH, CARE_PENCIL, CARE_FAST };

/* flapdyn_care, flapdyn_care_pencil and flapdyn_care_fast. */
static int care_solve(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, int refine, double *P, double *K, double *wr, double *wi,
                      double *resid, int path, flapdyn_err *err) {
  int st = checkdims(n, m, err);
  if (st) return st;
  if ((st = flapdyn_riccati_check(n, m, A, B, Q, R, err))) return st;
  size_t nn = n * n;
  size_t need = m * m + m * n + 9 * nn + 2 * n + 3 * m * n + care_fast_nd(n, m);
  double *Rc = malloc(sizeof(double) * need);
  if (!Rc) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  double *RB = Rc + m * m; /* R^-1 B'  (m x n) */
  double *G = RB + m * n;  /* B R^-1 B' */
  care_ws w;
  w.X = G + nn;
  w.Rr = w.X + nn;
  w.Pn = w.Rr + nn;
  w.Ac = w.Pn + nn;
  w.As = w.Ac + nn;
  w.Gs = w.As + nn;
  w.Qs = w.Gs + nn;
  w.W2 = w.Qs + nn;
  w.t = w.W2 + nn;
  double *F = w.t + n; /* F = L^-1 B' (m x n) */
  w.Fs = F + m * n;
  w.V = w.Fs + m * n;
  double *dg = w.V + m * n; /* the subspace solution's diagonal (care_pencil) */
  double *fw = dg + n;      /* care_fast's */
  memcpy(Rc, R, sizeof(double) * m * m);
  flapdyn_lapack_reset(); /* the Hamiltonian's dgees check below reports any rejection */
  lapack_int info = LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'L', (lapack_int)m, Rc, (lapack_int)m);
  if (info != 0) {
    free(Rc);
    return flapdyn_fail(err, FLAPDYN_EINVAL, "R is not positive definite (leading minor %d), expected a symmetric positive definite R", (int)info);
  }
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < n; j++) RB[i * n + j] = F[i * n + j] = B[j * m + i];
  LAPACKE_dtrtrs(LAPACK_ROW_MAJOR, 'L', 'N', 'N', (lapack_int)m, (lapack_int)n, Rc, (lapack_int)m, F, (lapack_int)n);
  LAPACKE_dpotrs(LAPACK_ROW_MAJOR, 'L', (lapack_int)m, (lapack_int)n, Rc, (lapack_int)m, RB, (lapack_int)n);
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < m; k++) s += B[i * m + k] * RB[k * n + j];
      G[i * n + j] = s;
    }
  for (size_t i = 0; i < n; i++)
    for (size_t j = i + 1; j < n; j++) G[i * n + j] = G[j * n + i] = 0.5 * (G[i * n + j] + G[j * n + i]);
  /* long double workspace of the Newton steps and Cholesky factor of R */
  long double *wl = calloc(2 * n * m + 2 * nn + m * m, sizeof(long double));
  if (!wl) {
    free(Rc);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a Riccati equation of order %zu", n);
  }
  long double *Lr = wl + 2 * n * m + nn;
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < m; j++) {
      long double s = j <= i ? (long double)R[i * m + j] : 0;
      if (j <= i) {
        for (size_t k = 0; k < j; k++) s -= Lr[i * m + k] * Lr[j * m + k];
        s = j == i ? sqrtl(s > 0 ? s : 0) : s / Lr[j * m + j];
      }
      Lr[i * m + j] = s;
    }
  if (path != CARE_PENCIL) {
    int fast = care_fast(n, m, A, B, Q, G, F, RB, Lr, P, K, wr, wi, resid, wl, fw, Lr + m * m);
    if (fast || path == CARE_FAST) {
      free(wl);
      free(Rc);
      return fast ? FLAPDYN_OK
                  : flapdyn_fail(err, FLAPDYN_ENOCONV,
                                 "the fast Riccati attempt was not accepted (its K error estimate "
                                 "exceeds 8 eps ||K||): the extended pencil's path "
                                 "(flapdyn_care) is needed");
    }
  }
  int st0 = care_pencil(n, m, A, B, Q, R, G, F, NULL, refine, P, dg, &w, err);
  st = st0;
  if (st == FLAPDYN_OK) st = care_finish(n, m, A, B, Q, F, RB, Lr, refine, P, K, wr, wi, resid, &w, wl, err);
#define CARE_BAD (st == FLAPDYN_OK ? wr[n - 1] >= 0 || !(*resid <= FLAPDYN_CARE_RESID_TOL) : st0 == FLAPDYN_ENOCONV)
  if (CARE_BAD) {
    /* up to CARE_RESCALE_MAX more attempts, each in coordinates scaled by
       the previous attempt's subspace solution (care_rescale; also after an
       ill-conditioned U11, whose X is still a guide); one is kept if it is
       stabilising and its residual smaller than the one kept so far (or
       that one's closed loop unstable, or there is none) */
    double *w2 = malloc(sizeof(double) * (nn + m * n + 3 * n));
    if (w2) {
      double *P2 = w2, *K2 = P2 + nn, *wr2 = K2 + m * n, *wi2 = wr2 + n, *t0 = wi2 + n, res2 = 0;
      for (int a = 0; a < CARE_RESCALE_MAX && CARE_BAD && care_rescale(n, dg, t0); a++) {
        flapdyn_err e2;
        int s2 = care_pencil(n, m, A, B, Q, R, G, F, t0, refine, P2, dg, &w, &e2);
        if (s2 == FLAPDYN_ENOCONV) continue; /* dg may still guide the next attempt */
        if (s2 != FLAPDYN_OK ||
            care_finish(n, m, A, B, Q, F, RB, Lr, refine, P2, K2, wr2, wi2, &res2, &w, wl, &e2) != FLAPDYN_OK)
          break;
        if (wr2[n - 1] < 0 && (st != FLAPDYN_OK || wr[n - 1] >= 0 || res2 < *resid)) {
          memcpy(P, P2, sizeof(double) * nn);
          memcpy(K, K2, sizeof(double) * m * n);
          memcpy(wr, wr2, sizeof(double) * n);
          memcpy(wi, wi2, sizeof(double) * n);
          *resid = res2;
          st = FLAPDYN_OK;
        }
      }
      free(w2);
    }
  }
#undef CARE_BAD
  free(wl);
  free(Rc);
  if (st == FLAPDYN_OK && wr[n - 1] >= 0)
    return flapdyn_fail(err, FLAPDYN_ENOCONV,
                        "no stabilising Riccati solution found (closed-loop eigenvalue %g%+gi, "
                        "relative residual %.3g): (A, B) may not be stabilisable or (A, Q) not "
                        "detectable, or the problem is too ill-conditioned",
                        wr[n - 1], wi[n - 1], *resid);
  if (st == FLAPDYN_OK && !(*resid <= FLAPDYN_CARE_RESID_TOL))
    return flapdyn_fail(err, FLAPDYN_ENOCONV,
                        "Riccati solution inaccurate: relative residual %.3g, expected <= %g (the "
                        "problem is too ill-conditioned: near-uncontrollable or near-undetectable "
                        "modes close to the imaginary axis)",
                        *resid, FLAPDYN_CARE_RESID_TOL);
  return st;
}

int flapdyn_care(size_t n, size_t m, const double *A, const double *B, const double *Q,
                 const double *R, int refine, double *P, double *K, double *wr,
                 double *wi, double *resid, flapdyn_err *err) {
  return care_solve(n, m, A, B, Q, R, refine, P, K, wr, wi, resid, CARE_BOTH, err);
}

int flapdyn_care_pencil(size_t n, size_t m, const double *A, const double *B, const double *Q,
                        const double *R, int refine, double *P, double *K, double *wr,
                        double *wi, double *resid, flapdyn_err *err) {
  return care_solve(n, m, A, B, Q, R, refine, P, K, wr, wi, resid, CARE_PENCIL, err);
}

int flapdyn_care_fast(size_t n, size_t m, const double *A, const double *B, const double *Q,
                      const double *R, double *P, double *K, double *wr, double *wi,
                      double *resid, flapdyn_err *err) {
  return care_solve(n, m, A, B, Q, R, 0, P, K, wr, wi, resid, CARE_FAST, err);
}

/* ------------------------------------------------------------ place */

/* ---- Tits & Yang (1996) "YT" eigenvector updates, as scipy's place_poles
   (scipy/signal/_ltisys.py: _KNV0, _YT_real, _YT_complex, _YT_loop).  They
   work on the real transfer matrix T (n x n, row-major): a real pole's
   eigenvector is a column, a complex pair (x, conj x) is two columns
   (Re x, Im x).  Kernel bases S (n x m, orthonormal columns) are complex
   arrays; those of real poles are real. */

typedef struct yt_ws {
  size_t n, m;
  double *Q, *tau, *M, *U, *Vt, *sv, *t, *km; /* Q n*n, tau n, M/U/Vt m*m, sv 2m, t 2n, km 4n */
  zc *Mz, *kz;                                /* Mz m*m, kz 2n */
} yt_ws;

static int allclose0(size_t k, const double *x) {
  for (size_t i = 0; i < k; i++)
    if (fabs(x[i]) > 1e-8) return 0;
  return 1;
}

/* Q: full orthogonal factor of T without columns i and j (j may equal i) */
static int yt_complement(yt_ws *w, const double *T, size_t i, size_t j) {
  size_t n = w->n, c = 0;
  for (size_t k = 0; k < n; k++) {
    if (k == i || k == j) continue;
    for (size_t r = 0; r < n; r++) w->Q[r * n + c] = T[r * n + k];
    c++;
  }
  /* LAPACKE_dorgqr (row-major) transposes and NaN-checks the whole n x n
     array: the columns c..n-1 must hold defined values (dorgqr overwrites them) */
  for (size_t r = 0; r < n; r++)
    for (size_t k = c; k < n; k++) w->Q[r * n + k] = 0;
  if (c > 0 && LAPACKE_dgeqrf(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)c, w->Q, (lapack_int)n, w->tau) != 0)
    return -1;
  return LAPACKE_dorgqr(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)n, (lapack_int)c, w->Q, (lapack_int)n, w->tau) != 0 ? -1 : 0;
}

/* KNV method 0 on the real pole in column j */
static void yt_knv0(yt_ws *w, double *T, size_t j, const zc *S) {
  size_t n = w->n, m = w->m;
  if (yt_complement(w, T, j, j)) return;
  double nrm = 0;
  for (size_t r = 0; r < n; r++) {
    double s = 0;
    for (size_t k = 0; k < m; k++) {
      double c = 0;
      for (size_t q = 0; q < n; q++) c += creal(S[q * m + k]) * w->Q[q * n + n - 1];
      s += creal(S[r * m + k]) * c;
    }
    w->t[r] = s;
    nrm += s * s;
  }
  if (allclose0(n, w->t)) return;
  nrm = sqrt(nrm);
  for (size_t r = 0; r < n; r++) T[r * n + j] = w->t[r] / nrm;
}

/* section 6.1: the real poles in columns i and j together */
static void yt_real(yt_ws *w, double *T, size_t i, size_t j, const zc *Si, const zc *Sj) {
  size_t n = w->n, m = w->m;
  if (yt_complement(w, T, i, j)) return;
  /* M = Si' (u v' - v u') Sj, u, v the last two columns of Q */
  double *a = w->t, *b = w->t + n; /* m each: Si'u, Si'v; then Sj'u, Sj'v in km */
  double *c = w->km, *d = w->km + m;
  for (size_t k = 0; k < m; k++) {
    double su = 0, sv = 0, tu = 0, tv = 0;
    for (size_t r = 0; r < n; r++) {
      double u = w->Q[r * n + n - 2], v = w->Q[r * n + n - 1];
      su += creal(Si[r * m + k]) * u;
      sv += creal(Si[r * m + k]) * v;
      tu += creal(Sj[r * m + k]) * u;
      tv += creal(Sj[r * m + k]) * v;
    }
    a[k] = su;
    b[k] = sv;
    c[k] = tu;
    d[k] = tv;
  }
  for (size_t p = 0; p < m; p++)
    for (size_t q = 0; q < m; q++) w->M[p * m + q] = a[p] * d[q] - b[p] * c[q];
  if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', (lapack_int)m, (lapack_int)m, w->M, (lapack_int)m, w->sv,
                     w->U, (lapack_int)m, w->Vt, (lapack_int)m, w->sv + m) != 0)
    return;
  int two = fabs(w->sv[0] - w->sv[1]) <= 1e-8 + 1e-5 * fabs(w->sv[1]); /* numpy allclose */
  size_t nc = two ? 2 : 1;
  /* km (2n x nc) = [Si mu; Sj nu] */
  double *km = w->km;
  for (size_t r = 0; r < n; r++)
    for (size_t q = 0; q < nc; q++) {
      double s1 = 0, s2 = 0;
      for (size_t k = 0; k < m; k++) {
        s1 += creal(Si[r * m + k]) * w->U[k * m + q];
        s2 += creal(Sj[r * m + k]) * w->Vt[q * m + k];
      }
      km[r * 2 + q] = s1;
      km[(n + r) * 2 + q] = s2;
    }
  double h[2] = {0, 0};
  for (size_t q = 0; q < nc; q++)
    for (size_t r = 0; r < n; r++) h[q] += km[r * 2 + q] * T[r * n + i] + km[(n + r) * 2 + q] * T[r * n + j];
  double nrm = 0;
  for (size_t r = 0; r < 2 * n; r++) {
    double s = 0;
    for (size_t q = 0; q < nc; q++) s += km[r * 2 + q] * h[q];
    w->t[r] = s;
    nrm += s * s;
  }
  if (!allclose0(2 * n, w->t)) {
    nrm = sqrt(nrm);
    for (size_t r = 0; r < n; r++) {
      T[r * n + i] = sqrt(2.0) * w->t[r] / nrm;
      T[r * n + j] = sqrt(2.0) * w->t[n + r] / nrm;
    }
  } else
    for (size_t r = 0; r < n; r++) {
      T[r * n + i] = km[r * 2];
      T[r * n + j] = km[(n + r) * 2];
    }
}

/* section 6.2: the complex pair in columns i (Re x) and j = i + 1 (Im x) */
static void yt_complex(yt_ws *w, double *T, size_t i, size_t j, const zc *S) {
  size_t n = w->n, m = w->m;
  if (yt_complement(w, T, i, j)) return;
  /* u = sqrt2 (ur + i ui); M = S^H (u u^H - conj(u) u^T) S = a a^H - b b^H,
     a = S^H u, b = S^H conj(u): Hermitian */
  zc *a = w->kz, *b = w->kz + m;
  for (size_t k = 0; k < m; k++) {
    zc sa = 0, sb = 0;
    for (size_t r = 0; r < n; r++) {
      zc u = sqrt(2.0) * (w->Q[r * n + n - 2] + w->Q[r * n + n - 1] * _Complex_I);
      sa += conj(S[r * m + k]) * u;
      sb += conj(S[r * m + k]) * conj(u);
    }
    a[k] = sa;
    b[k] = sb;
  }
  zc *M = w->Mz;
  for (size_t p = 0; p < m; p++)
    for (size_t q = 0; q < m; q++) M[p * m + q] = a[p] * conj(a[q]) - b[p] * conj(b[q]);
  double *ev = w->sv;
  if (LAPACKE_zheev(LAPACK_ROW_MAJOR, 'V', 'U', (lapack_int)m, M, (lapack_int)m, ev) != 0) return;
  size_t i1 = 0, i2 = 1;
  for (size_t k = 1; k < m; k++)
    if (fabs(ev[k]) > fabs(ev[i1])) i1 = k;
  if (i1 == 1) i2 = 0;
  for (size_t k = 0; k < m; k++)
    if (k != i1 && fabs(ev[k]) > fabs(ev[i2])) i2 = k;
  int two = fabs(fabs(ev[i1]) - fabs(ev[i2])) <= 1e-8 + 1e-5 * fabs(ev[i2]);
  size_t nc = two ? 2 : 1;
  zc *kz = w->kz; /* n x nc; a, b are no longer needed */
  for (size_t r = 0; r < n; r++)
    for (size_t q = 0; q < nc; q++) {
      size_t col = q ? i2 : i1;
      zc s = 0;
      for (size_t k = 0; k < m; k++) s += S[r * m + k] * M[k * m + col];
      kz[r * 2 + q] = s;
    }
  zc h[2] = {0, 0};
  for (size_t q = 0; q < nc; q++)
    for (size_t r = 0; r < n; r++) h[q] += conj(kz[r * 2 + q]) * (T[r * n + i] + T[r * n + j] * _Complex_I);
  double nrm = 0;
  for (size_t r = 0; r < n; r++) {
    zc s = 0;
    for (size_t q = 0; q < nc; q++) s += kz[r * 2 + q] * h[q];
    w->t[r] = creal(s);
    w->t[n + r] = cimag(s);
    nrm += creal(s * conj(s));
  }
  if (!allclose0(2 * n, w->t)) {
    nrm = sqrt(nrm);
    for (size_t r = 0; r < n; r++) {
      T[r * n + i] = w->t[r] / nrm;
      T[r * n + j] = w->t[n + r] / nrm;
    }
  } else
    for (size_t r = 0; r < n; r++) {
      T[r * n + i] = creal(kz[r * 2]);
      T[r * n + j] = cimag(kz[r * 2]);
    }
}

/* |det T| by LU (T unchanged; scratch n*n + n) */
static double yt_absdet(size_t n, const double *T, double *Wk, lapack_int *ipiv) {
  memcpy(Wk, T, sizeof(double) * n * n);
  if (LAPACKE_dgetrf(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)n, Wk, (lapack_int)n, ipiv) < 0) return 0;
  double d = 1;
  for (size_t i = 0; i < n; i++) d *= fabs(Wk[i * n + i]);
  return d;
}

/* The update order of the YT paper (IEEE edition p. 1442) as scipy's
   _YT_loop builds it: pairs of 0-based columns, nreal real poles first.
   Returns the count (at most 2 n^2 + 8 n). */
static size_t yt_order(size_t n, size_t nreal, size_t *o0, size_t *o1) {
  size_t c = 0, hnb = nreal / 2, odd = nreal % 2;
#define YT_ADD(a, b) (o0[c] = (a) - 1, o1[c] = (b) - 1, c++)
#define YT_COMP() for (size_t rc = nreal + 1; rc <= n; rc += 2) YT_ADD(rc, rc + 1)
#define YT_ONE() if (hnb == 0 && nreal > 0) YT_ADD(1, 1)
  if (nreal > 0) YT_ADD(nreal, 1);
  for (size_t r = 1; r < hnb + odd; r++) YT_ADD(2 * r, 2 * r + 1);        /* 1.a */
  YT_COMP();                                                             /* 1.b */
  for (size_t r = 1; r <= hnb; r++) YT_ADD(2 * r - 1, 2 * r);            /* 1.c */
  YT_ONE();                                                              /* 1.d */
  YT_COMP();
  for (size_t jj = 2; jj < hnb + odd; jj++)                              /* 2.a */
    for (size_t ii = 1; ii <= hnb; ii++) YT_ADD(ii, ii + jj);
  YT_ONE();                                                              /* 2.b */
  YT_COMP();
  for (size_t jj = 2; jj < hnb + odd; jj++)                              /* 2.c */
    for (size_t ii = hnb + 1; ii <= nreal; ii++) YT_ADD(ii, ii + jj > nreal ? ii + jj - nreal : ii + jj);
  YT_ONE();                                                              /* 2.d */
  YT_COMP();
  for (size_t ii = 1; ii <= hnb; ii++) YT_ADD(ii, ii + hnb);             /* 3.a */
  YT_ONE();                                                              /* 3.b */
  YT_COMP();
#undef YT_ADD
#undef YT_COMP
#undef YT_ONE
  return c;
}

/* The eigenvector matrix of a real transfer matrix T (columns in the
   order ord: real poles, then (Re x, Im x) of each pair): unit columns,
   conjugate pairs adjacent, in pole order. */
static void yt_unpack(size_t n, const double *si, const size_t *ord, const double *T, zc *X) {
  for (size_t q = 0; q < n; q++) {
    size_t j = ord[q];
    if (si[j] < 0) continue;
    double s2 = 0;
    for (size_t rr = 0; rr < n; rr++) {
      zc x = si[j] > 0 ? T[rr * n + q] + T[rr * n + q + 1] * _Complex_I : T[rr * n + q];
      X[rr * n + j] = x;
      s2 += creal(x * conj(x));
    }
    s2 = sqrt(s2);
    for (size_t rr = 0; rr < n; rr++) {
      X[rr * n + j] /= s2;
      if (si[j] > 0) X[rr * n + j + 1] = conj(X[rr * n + j]);
    }
  }
}

/* 2-norm condition number of the n x n complex X (HUGE_VAL if singular) */
static double yt_cond(size_t n, const zc *X, double *sv) {
  lapack_int info = zsvd(n, n, X, sv, NULL);
  return (info == 0 && sv[n - 1] > 0) ? sv[0] / sv[n - 1] : HUGE_VAL;
}

/* Largest relative distance of a requested pole sr + i si to an achieved
   one ar + i ai (greedy matching, each achieved pole used once); match[j]:
   the achieved index of requested pole j (may be NULL); used: n bytes. */
static double place_worst(size_t n, const double *sr, const double *si, const double *ar,
                          const double *ai, size_t *match, char *used) {
  double worst = 0;
  memset(used, 0, n);
  for (size_t j = 0; j < n; j++) {
    size_t best = 0;
    double bd = HUGE_VAL;
    for (size_t k = 0; k < n; k++) {
      if (used[k]) continue;
      double d = hypot(ar[k] - sr[j], ai[k] - si[j]);
      if (d < bd) {
        bd = d;
        best = k;
      }
    }
    used[best] = 1;
    if (match) match[j] = best;
    double rel = bd / fmax(hypot(sr[j], si[j]), 1e-300);
    if (rel > worst) worst = rel;
  }
  return worst;
}

/* Right (vr) and left (vl) eigenvectors and eigenvalues wr + i wi of
   A + B K (dgeev, row-major), and the 2-norm condition number of the
   unit-column complex eigenvector matrix in *cond if cond is not NULL (V,
   sv: scratch).  Non-zero on a LAPACK failure. */
static int place_eigvec(size_t n, size_t m, const double *A, const double *B, const double *K,
                        double *Acl, double *wr, double *wi, double *vl, double *vr, zc *V,
                        double *sv, double *cond) {
  flapdyn_mat_closed_loop(n, m, A, B, K, Acl);
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'V', 'V', (lapack_int)n, Acl, (lapack_int)n, wr, wi,
                                  vl, (lapack_int)n, vr, (lapack_int)n);
  if (info != 0 || flapdyn_lapack_rejected(NULL, NULL)) return 1;
  if (cond == NULL) return 0;
  for (size_t k = 0; k < n; k++) {
    /* a pair (k, k+1): columns re, im of the eigenvalue with wi > 0 */
    size_t kc = wi[k] < 0 ? k - 1 : k;
    double sg = wi[k] < 0 ? -1 : 1, s = 0;
    for (size_t i = 0; i < n; i++) {
      zc v = wi[k] != 0 ? vr[i * n + kc] + sg * vr[i * n + kc + 1] * I : vr[i * n + k];
      V[i * n + k] = v;
      s += creal(v * conj(v));
    }
    s = s > 0 ? sqrt(s) : 1;
    for (size_t i = 0; i < n; i++) V[i * n + k] /= s;
  }
  *cond = yt_cond(n, V, sv);
  return 0;
}

/* Newton steps on the closed-loop poles: with right and left eigenvectors
   v_j, u_j of A + B K, the pole moves by dlambda_j = u_j^H B dK v_j /
   (u_j^H v_j); the smallest dK (Frobenius) that moves every achieved pole
   onto its requested one solves n real equations (a conjugate pair gives
   the real and imaginary parts of one) in m n unknowns (dgels, minimum
   norm).  Used when the gain from X places the poles worse than 1e-8: on a
   graded system the rounding of M = X Lambda X^-1 can cost more than the
   eigenvector conditioning predicts (xval seed 3 case 65: 1.2e-6; after
   one step 1.2e-11, cond unchanged).  At most 3 steps; a step is kept only
   if it lowers *worst and keeps the eigenvector condition within 10 % of
   *cond (YT's conditioning is what place promises; xval seed 1 case 227,
   n = 2, would lose a factor 10 of it); K, ar, ai, *worst and *cond (then
   that of the refined closed loop) are updated in place.  Allocation or
   LAPACK failure leaves them unchanged. */
static void place_refine(size_t n, size_t m, const double *A, const double *B, const double *sr,
                         const double *si, double *K, double *ar, double *ai, double *worst,
                         double *cond) {
  size_t nn = n * n, mn = m * n, lr = mn > n ? mn : n;
  double *w = malloc(sizeof(double) * (3 * nn + 2 * mn + n * mn + lr + 4 * n + 2 * m + 2 * n));
  zc *V = malloc(sizeof(zc) * nn);
  size_t *match = malloc(sizeof(size_t) * n);
  char *used = malloc(n + 1);
  if (!w || !V || !match || !used) goto out;
  double *Acl = w, *vl = Acl + nn, *vr = vl + nn, *Kn = vr + nn, *Kb = Kn + mn, *G = Kb + mn;
  double *rhs = G + n * mn, *wr = rhs + lr, *wi = wr + n, *br = wi + n, *bi = br + n;
  double *uB = bi + n, *sv = uB + 2 * m; /* uB: u^H B / (u^H v), m complex */
  zc *ub = (zc *)(void *)uB;
  double c0 = *cond;
  memcpy(Kb, K, sizeof(double) * mn);
  if (place_eigvec(n, m, A, B, Kb, Acl, wr, wi, vl, vr, V, sv, NULL)) goto out;
  for (int it = 0; it < 3 && *worst > 1e-14; it++) {
    place_worst(n, sr, si, wr, wi, match, used);
    size_t row = 0;
    int ok = 1;
    for (size_t j = 0; j < n && ok; j++) {
      if (si[j] < 0) continue; /* the conjugate of pole j - 1 */
      size_t k = match[j], kc = wi[k] < 0 ? k - 1 : k;
      double sg = wi[k] < 0 ? -1 : 1;
      if ((si[j] > 0) != (wi[k] != 0)) {
        ok = 0; /* a complex pole met a real eigenvalue: no linearisation */
        break;
      }
      zc d = 0;
      for (size_t a = 0; a < m; a++) ub[a] = 0;
      for (size_t i = 0; i < n; i++) {
        zc u = wi[k] != 0 ? vl[i * n + kc] + sg * vl[i * n + kc + 1] * I : vl[i * n + k];
        zc v = wi[k] != 0 ? vr[i * n + kc] + sg * vr[i * n + kc + 1] * I : vr[i * n + k];
        d += conj(u) * v;
        for (size_t a = 0; a < m; a++) ub[a] += conj(u) * B[i * m + a];
      }
      if (cabs(d) == 0) {
        ok = 0;
        break;
      }
      zc e = (wr[k] + wi[k] * I) - (sr[j] + si[j] * I);
      for (int part = 0; part < (si[j] > 0 ? 2 : 1); part++, row++) {
        for (size_t a = 0; a < m; a++)
          for (size_t b = 0; b < n; b++) {
            zc v = wi[k] != 0 ? vr[b * n + kc] + sg * vr[b * n + kc + 1] * I : vr[b * n + k];
            zc c = ub[a] / d * v;
            G[row * mn + a * n + b] = part ? cimag(c) : creal(c);
          }
        rhs[row] = -(part ? cimag(e) : creal(e));
      }
    }
    for (size_t a = row; a < lr; a++) rhs[a] = 0; /* dgels reads max(n, m n) rows */
    if (!ok || row != n) break;
    flapdyn_lapack_reset();
    lapack_int info = LAPACKE_dgels(LAPACK_ROW_MAJOR, 'N', (lapack_int)n, (lapack_int)mn, 1, G,
                                    (lapack_int)mn, rhs, 1);
    if (info != 0 || flapdyn_lapack_rejected(NULL, NULL)) break;
    for (size_t a = 0; a < mn; a++) Kn[a] = Kb[a] + rhs[a];
    double cn;
    if (place_eigvec(n, m, A, B, Kn, Acl, br, bi, vl, vr, V, sv, &cn)) break;
    double wn = place_worst(n, sr, si, br, bi, NULL, used);
    if (!(wn < *worst) || !(cn <= 1.1 * c0)) break;
    *worst = wn;
    *cond = cn;
    memcpy(Kb, Kn, sizeof(double) * mn);
    memcpy(K, Kn, sizeof(double) * mn);
    memcpy(ar, br, sizeof(double) * n);
    memcpy(ai, bi, sizeof(double) * n);
    memcpy(wr, br, sizeof(double) * n);
    memcpy(wi, bi, sizeof(double) * n);
  }
out:
  free(w);
  free(V);
  free(match);
  free(used);
}

int flapdyn_place(size_t n, size_t m, const double *A, const double *B, const double *pr,
                  const double *pim, int maxiter, double *K, double *ar, double *ai,
                  double *cond, flapdyn_err *err) {
  int st = checkdims(n, m, err);
  if (st) return st;
  if (m > n) return flapdyn_fail(err, FLAPDYN_EDIM, "B has %zu columns, expected at most %zu (the states)", m, n);
  if ((st = flapdyn_check_finite("A", n, n, A, err))) return st;
  if ((st = flapdyn_check_finite("B", n, m, B, err))) return st;
  if ((st = flapdyn_check_finite("poles (real parts)", 1, n, pr, err))) return st;
  if ((st = flapdyn_check_finite("poles (imaginary parts)", 1, n, pim, err))) return st;
  if (maxiter < 0 || maxiter > 10000)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "maxiter is %d, expected 0..10000", maxiter);
  /* poles: complex ones in adjacent conjugate pairs (+ first after sorting) */
  double *sr = malloc(sizeof(double) * 2 * n);
  if (!sr) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory");
  double *si = sr + n;
  memcpy(sr, pr, sizeof(double) * n);
  memcpy(si, pim, sizeof(double) * n);
  flapdyn_eig_sort(n, sr, si);
  for (size_t j = 0; j < n; j++) {
    if (si[j] > 0) {
      if (j + 1 >= n || sr[j + 1] != sr[j] || si[j + 1] != -si[j]) {
        st = flapdyn_fail(err, FLAPDYN_EINVAL, "pole %g%+gi has no complex conjugate, expected conjugate pairs", sr[j], si[j]);
        free(sr);
        return st;
      }
      j++;
    } else if (si[j] < 0) {
      st = flapdyn_fail(err, FLAPDYN_EINVAL, "pole %g%+gi has no complex conjugate, expected conjugate pairs", sr[j], si[j]);
      free(sr);
      return st;
    }
  }
  for (size_t j = 0; j < n; j++) {
    size_t mult = 0;
    for (size_t k = 0; k < n; k++) mult += sr[k] == sr[j] && si[k] == si[j];
    if (mult > m) {
      st = flapdyn_fail(err, FLAPDYN_EINVAL, "pole %g%+gi is repeated %zu times, expected at most %zu (the inputs)", sr[j], si[j], mult, m);
      free(sr);
      return st;
    }
  }
  size_t nn = n * n;
  double *Q = malloc(sizeof(double) * (nn + n + m * m + 2 * nn));
  zc *S = malloc(sizeof(zc) * n * n * m);  /* S_j: n x m basis, per pole */
  zc *X = malloc(sizeof(zc) * nn), *Y = malloc(sizeof(zc) * nn), *Mz = malloc(sizeof(zc) * nn);
  zc *Vt = malloc(sizeof(zc) * nn), *Wz = malloc(sizeof(zc) * nn), *Xb = malloc(sizeof(zc) * nn);
  zc *Xq = malloc(sizeof(zc) * (2 * nn + n + 64)); /* scipy's start; then QR scratch */
  double *sv = malloc(sizeof(double) * 2 * n);
  lapack_int *ipiv = malloc(sizeof(lapack_int) * n);
  if (!Q || !S || !X || !Y || !Mz || !Vt || !Wz || !Xb || !Xq || !sv || !ipiv) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for pole placement of order %zu", n);
    goto done;
  }
  double *tau = Q + nn, *Z = tau + n, *Kt = Z + m * m, *Acl = Kt + nn;
  /* B = Q [Z; 0] */
  memset(Q, 0, sizeof(double) * nn);
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < m; j++) Q[i * n + j] = B[i * m + j];
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgeqrf(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)m, Q, (lapack_int)n, tau);
  if ((st = flapdyn_lapack_check(err, "place: QR of B", "dgeqrf", info))) goto done;
  double zmax = 0;
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < m; j++) {
      Z[i * m + j] = j >= i ? Q[i * n + j] : 0;
      if (fabs(Z[i * m + j]) > zmax) zmax = fabs(Z[i * m + j]);
    }
  for (size_t i = 0; i < m; i++)
    if (fabs(Z[i * m + i]) <= 1e-12 * zmax) {
      st = flapdyn_fail(err, FLAPDYN_ESING, "B has rank < %zu (input %zu depends on the others), expected full column rank", m, i + 1);
      goto done;
    }
  info = LAPACKE_dorgqr(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)n, (lapack_int)m, Q, (lapack_int)n, tau);
  if ((st = flapdyn_lapack_check(err, "place: QR of B", "dorgqr", info))) goto done;
  /* S_j = null(U1' (A - lambda_j I)), U1 = Q[:, m:n] */
  size_t r = n - m;
  for (size_t j = 0; j < n; j++) {
    zc lam = sr[j] + si[j] * _Complex_I;
    if (r == 0) {
      for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < m; k++) S[(j * n + i) * m + k] = i == k;
      continue;
    }
    /* Mz (r x n) = U1' (A - lam I) */
    for (size_t a = 0; a < r; a++)
      for (size_t c = 0; c < n; c++) {
        zc s = 0;
        for (size_t k = 0; k < n; k++) s += Q[k * n + m + a] * (A[k * n + c] - (k == c ? lam : 0));
        Mz[a * n + c] = s;
      }
    if (si[j] == 0) {
      /* real pole: a real basis, so that the eigenvector stays real */
      double *Mr = (double *)(void *)Y, *Vr = (double *)(void *)Wz;
      for (size_t a = 0; a < r * n; a++) Mr[a] = creal(Mz[a]);
      info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)r, (lapack_int)n, Mr, (lapack_int)n,
                            sv, NULL, 1, Vr, (lapack_int)n, sv + n);
      for (size_t a = 0; a < nn; a++) Vt[a] = Vr[a];
    } else
      info = zsvd(r, n, Mz, sv, Vt);
    if ((st = flapdyn_lapack_check(err, "place: null space of U1' (A - lambda I)",
                                   si[j] == 0 ? "dgesvd" : "zgesvd", info)))
      goto done;
    /* last m rows of V^H, conjugated, are the null-space basis */
    for (size_t i = 0; i < n; i++)
      for (size_t k = 0; k < m; k++) S[(j * n + i) * m + k] = conj(Vt[(r + k) * n + i]);
    /* scipy's start vector (place_poles, YT): the sum of the kernel basis
       of the complete QR of (U1' (A - conj(lambda) I))^T = conj(Mz)^T,
       whose last m columns span null(U1' (A - lambda I)); column-major in a
       padded buffer of our own (see zsvd) */
    if (si[j] < 0) {
      for (size_t i = 0; i < n; i++) Xq[i * n + j] = conj(Xq[i * n + j - 1]);
      continue;
    }
    zc *qb = Xq + nn, *qt = qb + nn;
    memset(qb, 0, sizeof(zc) * (nn + n + 64));
    for (size_t a = 0; a < r; a++)
      for (size_t i = 0; i < n; i++) qb[a * n + i] = conj(Mz[a * n + i]);
    info = LAPACKE_zgeqrf(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)r, qb, (lapack_int)n, qt);
    if (info == 0)
      info = LAPACKE_zungqr(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)n, (lapack_int)r, qb, (lapack_int)n, qt);
    if ((st = flapdyn_lapack_check(err, "place: kernel of U1' (A - lambda I)", "zgeqrf/zungqr", info))) goto done;
    double nq = 0;
    for (size_t i = 0; i < n; i++) {
      zc t = 0;
      for (size_t c = r; c < n; c++) t += qb[c * n + i];
      if (si[j] == 0) t = creal(t);
      Xq[i * n + j] = t;
      nq += creal(t * conj(t));
    }
    nq = nq > 0 ? sqrt(nq) : 1;
    for (size_t i = 0; i < n; i++) Xq[i * n + j] /= nq;
  }
  /* X: the closed-loop eigenvectors (unit columns, conjugate pairs adjacent).
     m = n: X = I, real form (a pair gets (e_j +- i e_j+1)/sqrt2), cond 1.
     m < n: the YT iteration (Tits & Yang 1996, as scipy.signal.place_poles
     with method "YT") on the real transfer matrix, real poles first, then
     the pairs, until |det T| changes by less than 1e-10 relative or after
     maxiter sweeps; from three starts (distinct combinations of each
     pole's SVD kernel basis; the sum of that basis; scipy's own start, the
     sum of the kernel basis of its complete QR), keeping the best
     conditioned X over all starts and sweeps: the starts reach different
     local maxima of |det T|, so with scipy's among them the result is no
     worse conditioned than scipy's YT (xval cases 394, 893).  Nothing to
     optimise when m = 1 (unique eigenvectors). */
  if (m == n) {
    for (size_t a = 0; a < nn; a++) X[a] = 0;
    for (size_t j = 0; j < n; j++) {
      if (si[j] > 0) {
        X[j * n + j] = X[j * n + j + 1] = sqrt(0.5);
        X[(j + 1) * n + j] = sqrt(0.5) * _Complex_I;
        X[(j + 1) * n + j + 1] = -sqrt(0.5) * _Complex_I;
        j++;
      } else
        X[j * n + j] = 1;
    }
  } else {
    double best = HUGE_VAL;
    for (int start = 0; start < (m > 1 ? 3 : 1); start++) {
      for (size_t j = 0; j < n && start == 2; j++)
        for (size_t i = 0; i < n; i++) X[i * n + j] = Xq[i * n + j];
      for (size_t j = 0; j < n && start < 2; j++) {
        size_t rep = 0;
        for (size_t k = 0; k < j; k++) rep += sr[k] == sr[j] && si[k] == si[j];
        for (size_t i = 0; i < n; i++) {
          zc s = 0;
          for (size_t k = 0; k < m; k++) /* distinct combinations for distinct poles */
            s += S[(j * n + i) * m + k] *
                 (start ? 1.0 : k == rep % m ? 1.0 : 0.5 * cos(1.7 * (double)(j + 1) * (double)(k + 1)));
          X[i * n + j] = s;
        }
        if (si[j] < 0)
          for (size_t i = 0; i < n; i++) X[i * n + j] = conj(X[i * n + j - 1]);
      }
      for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t i = 0; i < n; i++) s += creal(X[i * n + j] * conj(X[i * n + j]));
        s = sqrt(s);
        for (size_t i = 0; i < n; i++) X[i * n + j] /= s;
      }
      if (m > 1 && maxiter > 0) {
        size_t *ord = malloc(sizeof(size_t) * (n + 2 * (2 * n * n + 8 * n)));
        double *T = malloc(sizeof(double) * (3 * n * n + 3 * m * m + 2 * m + 7 * n));
        zc *wz = malloc(sizeof(zc) * (m * m + 2 * n + 2 * m));
        if (!ord || !T || !wz) {
          free(ord);
          free(T);
          free(wz);
          st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for pole placement of order %zu", n);
          goto done;
        }
        size_t *o0 = ord + n, *o1 = o0 + 2 * n * n + 8 * n, nreal = 0, p = 0;
        for (size_t j = 0; j < n; j++)
          if (si[j] == 0) ord[p++] = j;
        nreal = p;
        for (size_t j = 0; j < n; j++)
          if (si[j] > 0) {
            ord[p++] = j;
            ord[p++] = j + 1;
          }
        yt_ws w = {n, m, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, wz, wz + m * m};
        w.Q = T + n * n;
        double *Wk = w.Q + n * n;
        w.tau = Wk + n * n;
        w.M = w.tau + n;
        w.U = w.M + m * m;
        w.Vt = w.U + m * m;
        w.sv = w.Vt + m * m;
        w.t = w.sv + 2 * m;
        w.km = w.t + 2 * n;
        for (size_t q = 0; q < n; q++) {
          size_t j = ord[q];
          for (size_t rr = 0; rr < n; rr++)
            T[rr * n + q] = si[j] < 0 ? cimag(X[rr * n + j - 1]) : creal(X[rr * n + j]);
        }
        size_t nup = yt_order(n, nreal, o0, o1);
        double tiny = sqrt(DBL_EPSILON);
        /* |det T| is what YT raises; cond(X) is what place promises: keep
           the best conditioned iterate (when |det T| stays below sqrt(eps)
           the sweeps need not settle, and where they stop is arbitrary).
           Y: the current X, Mz: the best one (both free here) */
        double cbest = yt_cond(n, X, sv);
        memcpy(Mz, X, sizeof(zc) * nn);
        for (int it = 0; it < maxiter; it++) {
          double detb = yt_absdet(n, T, Wk, ipiv);
          for (size_t u = 0; u < nup; u++) {
            size_t i = o0[u], j = o1[u];
            if (i == j) yt_knv0(&w, T, i, S + ord[i] * n * m);
            else if (i < nreal) yt_real(&w, T, i, j, S + ord[i] * n * m, S + ord[j] * n * m);
            else yt_complex(&w, T, i, j, S + ord[i] * n * m);
          }
          yt_unpack(n, si, ord, T, Y);
          double c = yt_cond(n, Y, sv);
          if (c < cbest) {
            cbest = c;
            memcpy(Mz, Y, sizeof(zc) * nn);
          }
          double det = fmax(tiny, yt_absdet(n, T, Wk, ipiv));
          if (fabs(det - detb) / det < 1e-10 && det > tiny) break;
        }
        memcpy(X, Mz, sizeof(zc) * nn);
        free(ord);
        free(T);
        free(wz);
      }
      info = zsvd(n, n, X, sv, NULL);
      double c = (info == 0 && sv[n - 1] > 0) ? sv[0] / sv[n - 1] : HUGE_VAL;
      if (start == 0 || c < best) {
        best = c;
        memcpy(Xb, X, sizeof(zc) * nn);
      }
    }
    memcpy(X, Xb, sizeof(zc) * nn);
  }
  /* M = X Lambda X^-1: solve X' M' = (X Lambda)' -> use Mz = (X Lambda), then M X = X Lambda */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++) {
      Y[j * n + i] = X[i * n + j];                                  /* X^T */
      Mz[j * n + i] = X[i * n + j] * (sr[j] + si[j] * _Complex_I);  /* (X Lambda)^T */
    }
  flapdyn_lapack_reset();
  info = zsvd(n, n, X, sv, NULL);
  *cond = (info == 0 && sv[n - 1] > 0) ? sv[0] / sv[n - 1] : HUGE_VAL;
  info = LAPACKE_zgesv(LAPACK_ROW_MAJOR, (lapack_int)n, (lapack_int)n, Y, (lapack_int)n, ipiv, Mz, (lapack_int)n);
  if (flapdyn_lapack_rejected(NULL, NULL)) {
    st = flapdyn_lapack_check(err, "place: closed-loop matrix", "zgesv", info);
    goto done;
  }
  if (info != 0 || !isfinite(*cond) || *cond > 1e14) {
    st = flapdyn_fail(err, FLAPDYN_ESING,
                      "place: the closed-loop eigenvectors are (nearly) dependent; the poles "
                      "cannot be placed robustly (uncontrollable system or repeated poles?)");
    goto done;
  }
  /* Mz now holds M^T; K = Z^-1 U0' (M - A) */
  for (size_t i = 0; i < m; i++)
    for (size_t j = 0; j < n; j++) {
      double s = 0;
      for (size_t k = 0; k < n; k++) s += Q[k * n + i] * (creal(Mz[j * n + k]) - A[k * n + j]);
      Kt[i * n + j] = s;
    }
  /* back substitution with upper-triangular Z */
  for (size_t j = 0; j < n; j++)
    for (size_t i = m; i-- > 0;) {
      double s = Kt[i * n + j];
      for (size_t k = i + 1; k < m; k++) s -= Z[i * m + k] * K[k * n + j];
      K[i * n + j] = s / Z[i * m + i];
    }
  flapdyn_mat_closed_loop(n, m, A, B, K, Acl);
  if ((st = flapdyn_eig(n, Acl, ar, ai, NULL, NULL, err))) goto done;
  /* check: every requested pole has an achieved one nearby */
  {
    double worst = place_worst(n, sr, si, ar, ai, NULL, (char *)Wz);
    if (worst > 1e-8) place_refine(n, m, A, B, sr, si, K, ar, ai, &worst, cond);
    if (worst > 1e-6)
      st = flapdyn_fail(err, FLAPDYN_ESING,
                        "place: achieved poles differ from the requested ones by %.3g relative "
                        "(the system is not controllable, or the problem is ill-conditioned)", worst);
  }
done:
  free(sr);
  free(Q);
  free(S);
  free(X);
  free(Y);
  free(Mz);
  free(Vt);
  free(Wz);
  free(Xb);
  free(Xq);
  free(sv);
  free(ipiv);
  return st;
}
