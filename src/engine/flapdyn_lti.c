/*
 * flapdyn_lti.c -- frequency response, singular values, transmission zeros,
 * minimal realisation and loop margins of LTI models (see flapdyn_lti.h).
 */
#include "flapdyn_lti.h"

#include <complex.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>

#include "flapdyn_eig.h"
#include "flapdyn_lapack.h"

#define LTI_MAXN ((size_t)1 << 12)
#define LTI_PI 3.14159265358979323846

static int check_dims(size_t n, size_t m, size_t p, flapdyn_err *err) {
  if (n < 1 || n > LTI_MAXN)
    return flapdyn_fail(err, FLAPDYN_EDIM, "n is %zu, expected 1..%zu states", n, LTI_MAXN);
  if (m < 1 || m > LTI_MAXN || p < 1 || p > LTI_MAXN)
    return flapdyn_fail(err, FLAPDYN_EDIM, "%zu inputs and %zu outputs, expected 1..%zu each", m,
                        p, LTI_MAXN);
  return FLAPDYN_OK;
}

static int finite_all(const double *x, size_t k) {
  for (size_t i = 0; i < k; i++)
    if (!isfinite(x[i])) return 0;
  return 1;
}

static int check_finite(size_t n, size_t m, size_t p, const double *A, const double *B,
                        const double *C, const double *D, flapdyn_err *err) {
  if (!finite_all(A, n * n)) return flapdyn_fail(err, FLAPDYN_EDOM, "A has a non-finite entry");
  if (!finite_all(B, n * m)) return flapdyn_fail(err, FLAPDYN_EDOM, "B has a non-finite entry");
  if (!finite_all(C, p * n)) return flapdyn_fail(err, FLAPDYN_EDOM, "C has a non-finite entry");
  if (D && !finite_all(D, p * m)) return flapdyn_fail(err, FLAPDYN_EDOM, "D has a non-finite entry");
  return FLAPDYN_OK;
}

/* The Hessenberg form: H (n x n row-major), Bt = Q' B (n x m), Ct = C Q. */
typedef struct hess {
  size_t n, m, p;
  double *H, *Bt, *Ct;
  double complex *M, *X; /* per-frequency work: n x n and n x m */
  double scale;          /* ||A||_F, for the singularity test */
} hess;

static void hess_free(hess *h) {
  free(h->H);
  free(h->Bt);
  free(h->Ct);
  free(h->M);
  free(h->X);
}

static int hess_init(hess *h, size_t n, size_t m, size_t p, const double *A, const double *B,
                     const double *C, flapdyn_err *err) {
  memset(h, 0, sizeof *h);
  h->n = n, h->m = m, h->p = p;
  double *Q = malloc(n * n * sizeof *Q), *tau = malloc(n * sizeof *tau);
  h->H = calloc(n * n, sizeof *h->H); /* zeroed: the analyzer follows no LAPACK */
  h->Bt = calloc(n * m, sizeof *h->Bt);
  h->Ct = calloc(p * n, sizeof *h->Ct);
  h->M = malloc(n * n * sizeof *h->M);
  h->X = malloc(n * m * sizeof *h->X);
  if (!Q || !tau || !h->H || !h->Bt || !h->Ct || !h->M || !h->X) {
    free(Q), free(tau), hess_free(h);
    flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a %zu-state frequency response", n);
    return FLAPDYN_ENOMEM; /* a literal code: the analyzer does not know flapdyn_fail's */
  }
  memcpy(Q, A, n * n * sizeof *Q);
  double s = 0;
  for (size_t i = 0; i < n * n; i++) s += A[i] * A[i];
  h->scale = sqrt(s);
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgehrd(LAPACK_ROW_MAJOR, (lapack_int)n, 1, (lapack_int)n, Q,
                                   (lapack_int)n, tau);
  int st = flapdyn_lapack_check(err, "frequency response: Hessenberg form of A", "dgehrd", info);
  if (st == FLAPDYN_OK) {
    for (size_t i = 0; i < n; i++)
      for (size_t j = 0; j < n; j++) h->H[i * n + j] = (j + 1 >= i) ? Q[i * n + j] : 0.0;
    info = LAPACKE_dorghr(LAPACK_ROW_MAJOR, (lapack_int)n, 1, (lapack_int)n, Q, (lapack_int)n, tau);
    st = flapdyn_lapack_check(err, "frequency response: Hessenberg form of A", "dorghr", info);
  }
  free(tau);
  if (st != FLAPDYN_OK) {
    free(Q), hess_free(h);
    return st != 0 ? st : FLAPDYN_EINTERNAL;
  }
  /* Bt = Q' B, Ct = C Q */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < m; j++) {
      double acc = 0;
      for (size_t k = 0; k < n; k++) acc += Q[k * n + i] * B[k * m + j];
      h->Bt[i * m + j] = acc;
    }
  for (size_t i = 0; i < p; i++)
    for (size_t j = 0; j < n; j++) {
      double acc = 0;
      for (size_t k = 0; k < n; k++) acc += C[i * n + k] * Q[k * n + j];
      h->Ct[i * n + j] = acc;
    }
  free(Q);
  return FLAPDYN_OK;
}

/* G(s) = Ct (s I - H)^-1 Bt + D into G (p x m complex).  Returns 0, or -1
   if s I - H is singular to working precision. */
static int hess_eval(hess *h, double complex s, const double *D, double complex *G) {
  size_t n = h->n, m = h->m, p = h->p;
  double complex *M = h->M, *X = h->X;
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j < n; j++)
      M[i * n + j] = (j + 1 >= i) ? ((i == j ? s : 0) - h->H[i * n + j]) : 0;
  for (size_t i = 0; i < n * m; i++) X[i] = h->Bt[i];
  double tiny = DBL_EPSILON * (h->scale + cabs(s)) * 1e-3;
  if (tiny == 0) tiny = DBL_MIN;
  /* elimination: only row k+1 has a nonzero below the diagonal of column k */
  for (size_t k = 0; k + 1 < n; k++) {
    if (cabs(M[(k + 1) * n + k]) > cabs(M[k * n + k])) {
      for (size_t j = k; j < n; j++) {
        double complex t = M[k * n + j];
        M[k * n + j] = M[(k + 1) * n + j], M[(k + 1) * n + j] = t;
      }
      for (size_t j = 0; j < m; j++) {
        double complex t = X[k * m + j];
        X[k * m + j] = X[(k + 1) * m + j], X[(k + 1) * m + j] = t;
      }
    }
    if (cabs(M[k * n + k]) <= tiny) return -1;
    double complex l = M[(k + 1) * n + k] / M[k * n + k];
    if (l != 0) {
      for (size_t j = k + 1; j < n; j++) M[(k + 1) * n + j] -= l * M[k * n + j];
      for (size_t j = 0; j < m; j++) X[(k + 1) * m + j] -= l * X[k * m + j];
    }
    M[(k + 1) * n + k] = 0;
  }
  if (cabs(M[(n - 1) * n + n - 1]) <= tiny) return -1;
  for (size_t ii = n; ii-- > 0;) {
    for (size_t j = 0; j < m; j++) {
      double complex acc = X[ii * m + j];
      for (size_t k = ii + 1; k < n; k++) acc -= M[ii * n + k] * X[k * m + j];
      X[ii * m + j] = acc / M[ii * n + ii];
    }
  }
  for (size_t i = 0; i < p; i++)
    for (size_t j = 0; j < m; j++) {
      double complex acc = D ? D[i * m + j] : 0;
      for (size_t k = 0; k < n; k++) acc += h->Ct[i * n + k] * X[k * m + j];
      G[i * m + j] = acc;
    }
  for (size_t i = 0; i < p * m; i++)
    if (!isfinite(creal(G[i])) || !isfinite(cimag(G[i]))) return -1;
  return 0;
}

int flapdyn_lti_freqresp(size_t n, size_t m, size_t p, const double *A, const double *B,
                         const double *C, const double *D, size_t nw, const double *w,
                         double *Gre, double *Gim, flapdyn_err *err) {
  int st = check_dims(n, m, p, err);
  if (st) return st;
  if ((st = check_finite(n, m, p, A, B, C, D, err))) return st;
  for (size_t k = 0; k < nw; k++)
    if (!isfinite(w[k]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "w[%zu] is %g, expected a finite frequency", k + 1,
                          w[k]);
  hess h;
  if ((st = hess_init(&h, n, m, p, A, B, C, err))) return st;
  double complex *G = malloc(p * m * sizeof *G);
  if (!G) {
    hess_free(&h);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for G");
  }
  for (size_t k = 0; k < nw && st == FLAPDYN_OK; k++) {
    if ((k & 255) == 255 && flapdyn_interrupted()) {
      st = flapdyn_fail(err, FLAPDYN_EINTR, "interrupted");
      break;
    }
    if (hess_eval(&h, I * w[k], D, G) != 0) {
      st = flapdyn_fail(err, FLAPDYN_ESING,
                        "jw I - A is singular at w = %g rad/s (a pole on the imaginary axis)", w[k]);
      break;
    }
    for (size_t i = 0; i < p * m; i++) Gre[k * p * m + i] = creal(G[i]), Gim[k * p * m + i] = cimag(G[i]);
  }
  free(G);
  hess_free(&h);
  return st;
}

int flapdyn_lti_sigma(size_t n, size_t m, size_t p, const double *A, const double *B,
                      const double *C, const double *D, size_t nw, const double *w, double *sv,
                      flapdyn_err *err) {
  int st = check_dims(n, m, p, err);
  if (st) return st;
  if ((st = check_finite(n, m, p, A, B, C, D, err))) return st;
  size_t q = m < p ? m : p;
  hess h;
  if ((st = hess_init(&h, n, m, p, A, B, C, err))) return st;
  double complex *G = malloc(p * m * sizeof *G);
  double *sup = malloc(q * sizeof *sup);
  if (!G || !sup) {
    free(G), free(sup), hess_free(&h);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for G");
  }
  for (size_t k = 0; k < nw && st == FLAPDYN_OK; k++) {
    if (!isfinite(w[k])) {
      st = flapdyn_fail(err, FLAPDYN_EDOM, "w[%zu] is %g, expected a finite frequency", k + 1, w[k]);
      break;
    }
    if (hess_eval(&h, I * w[k], D, G) != 0) {
      st = flapdyn_fail(err, FLAPDYN_ESING,
                        "jw I - A is singular at w = %g rad/s (a pole on the imaginary axis)", w[k]);
      break;
    }
    flapdyn_lapack_reset();
    lapack_int info = LAPACKE_zgesvd(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)p, (lapack_int)m,
                                     (lapack_complex_double *)G, (lapack_int)m, sv + k * q, NULL,
                                     1, NULL, 1, sup);
    st = flapdyn_lapack_check(err, "singular values of G(jw)", "zgesvd", info);
  }
  free(G), free(sup), hess_free(&h);
  return st;
}

static double fro(const double *x, size_t k) {
  double s = 0;
  for (size_t i = 0; i < k; i++) s += x[i] * x[i];
  return sqrt(s);
}

/* Diagonal state scaling by powers of 2 (exact; zeros and G unchanged):
   A <- T^-1 A T, B <- T^-1 B, C <- C T, balancing the 1-norm of each row of
   [A B] against that of the column of [A; C] (off the diagonal), dgebal's
   iteration as SLICOT TB01ID.  Row strides lda, ldb, ldc. */
static void balance_states(size_t n, size_t m, size_t p, double *A, size_t lda, double *B,
                           size_t ldb, double *C, size_t ldc) {
  for (int it = 0, noconv = 1; noconv && it < 100; it++) {
    noconv = 0;
    for (size_t i = 0; i < n; i++) {
      double c = 0, r = 0;
      for (size_t k = 0; k < n; k++)
        if (k != i) c += fabs(A[k * lda + i]), r += fabs(A[i * lda + k]);
      for (size_t k = 0; k < p; k++) c += fabs(C[k * ldc + i]);
      for (size_t k = 0; k < m; k++) r += fabs(B[i * ldb + k]);
      if (c == 0 || r == 0) continue;
      double f = 1, s = c + r;
      while (c < r / 2 && f < 1e300) f *= 2, c *= 2, r /= 2;
      while (r / 2 <= c && f > 1e-300) f /= 2, c /= 2, r *= 2;
      if (c + r >= 0.95 * s) continue;
      noconv = 1;
      for (size_t k = 0; k < n; k++) A[k * lda + i] *= f, A[i * lda + k] /= f;
      for (size_t k = 0; k < p; k++) C[k * ldc + i] *= f;
      for (size_t k = 0; k < m; k++) B[i * ldb + k] /= f;
    }
  }
}

/*
 * Invariant zeros by the reduction of Emami-Naeini & Van Dooren (Automatica
 * 18:415, 1982; the algorithm of SLICOT AB08ND).  The system matrix
 *     S = [A B; C D]   ((n + p) x (n + m), pencil S - s [I 0; 0 0])
 * lives in one row-major array with a fixed row stride; a reduction step
 * shrinks n, m, p in place.  Every rank decision is an SVD whose singular
 * values above thr count (thr = (n + p)(n + m) eps ||S||_F of the balanced
 * S, as AB08ND's default tolerance).
 */
typedef struct zsys {
  size_t n, m, p, ld; /* current sizes; row stride of S */
  double *S;
  double *U, *Vt, *sv, *sup, *blk, *tmp; /* SVD work, (ld x ld) each (sv, sup: ld) */
} zsys;

#define ZS(z, i, j) ((z)->S[(i) * (z)->ld + (j)])

/* SVD of the r x c block of S at (i0, j0): U (r x r) into z->U, V' (c x c)
   into z->Vt (when want_v), singular values into z->sv; returns the number
   above thr through *rank. */
static int zsvd(zsys *z, size_t i0, size_t j0, size_t r, size_t c, int want_u, int want_v,
                double thr, size_t *rank, flapdyn_err *err) {
  for (size_t i = 0; i < r; i++)
    for (size_t j = 0; j < c; j++) z->blk[i * c + j] = ZS(z, i0 + i, j0 + j);
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, want_u ? 'A' : 'N', want_v ? 'A' : 'N',
                                   (lapack_int)r, (lapack_int)c, z->blk, (lapack_int)c, z->sv,
                                   z->U, (lapack_int)(r > 0 ? r : 1), z->Vt,
                                   (lapack_int)(c > 0 ? c : 1), z->sup);
  int st = flapdyn_lapack_check(err, "invariant zeros: rank decision", "dgesvd", info);
  size_t q = r < c ? r : c, k = 0;
  while (st == FLAPDYN_OK && k < q && z->sv[k] > thr) k++;
  *rank = k;
  return st;
}

/* rows i0..i0+r-1 of S (columns 0..ncols-1) <- U' (those rows) */
static void zrows(zsys *z, size_t i0, size_t r, size_t ncols) {
  for (size_t j = 0; j < ncols; j++) {
    for (size_t i = 0; i < r; i++) {
      double acc = 0;
      for (size_t l = 0; l < r; l++) acc += z->U[l * r + i] * ZS(z, i0 + l, j);
      z->tmp[i] = acc;
    }
    for (size_t i = 0; i < r; i++) ZS(z, i0 + i, j) = z->tmp[i];
  }
}

/* state transform x = W x~ with W = V reversed (W[:, k] = V[:, c-1-k], V
   from z->Vt, c = n): A <- W'AW, B <- W'B, C <- CW */
static void zstates(zsys *z) {
  size_t n = z->n, rows = z->n + z->p, cols = z->n + z->m;
  /* columns 0..n-1 of every row: S[i][:n] W; W[l][k] = V[l][n-1-k] = Vt[n-1-k][l] */
  for (size_t i = 0; i < rows; i++) {
    for (size_t k = 0; k < n; k++) {
      double acc = 0;
      for (size_t l = 0; l < n; l++) acc += ZS(z, i, l) * z->Vt[(n - 1 - k) * n + l];
      z->tmp[k] = acc;
    }
    for (size_t k = 0; k < n; k++) ZS(z, i, k) = z->tmp[k];
  }
  /* rows 0..n-1: W' S[:n][:] */
  for (size_t j = 0; j < cols; j++) {
    for (size_t k = 0; k < n; k++) {
      double acc = 0;
      for (size_t l = 0; l < n; l++) acc += z->Vt[(n - 1 - k) * n + l] * ZS(z, l, j);
      z->tmp[k] = acc;
    }
    for (size_t k = 0; k < n; k++) ZS(z, k, j) = z->tmp[k];
  }
}

/* delete columns j0..j0+k-1 of S (rows 0..rows-1, cols columns before) */
static void zdelcols(zsys *z, size_t rows, size_t cols, size_t j0, size_t k) {
  for (size_t i = 0; i < rows; i++)
    memmove(&ZS(z, i, j0), &ZS(z, i, j0 + k), (cols - j0 - k) * sizeof *z->S);
}

/*
 * One reduction (the paper's procedure): unimodular and orthogonal
 * transformations that keep the finite zeros and remove rows and columns
 * until D has full row rank.  Per step: rotate the outputs so that D =
 * [D1; 0] (D1 sigma rows, full row rank); if C2, the rows of C below D1,
 * has rank rho > 0, rotate the states so that C2 = [0 C22] (C22 rho columns,
 * full column rank) and drop the states x2 of C22 with the rows of C2 (the
 * rows [0 C22 0] clear the column of x2 by a unimodular row transformation
 * and carry rank rho at every s); the rows of A that belonged to x2 become
 * outputs.  Zero rows are dropped.  At the end p is the normal rank.
 */
static int zreduce(zsys *z, double thr, flapdyn_err *err) {
  for (;;) {
    size_t n = z->n, m = z->m, p = z->p, sigma, rho;
    int st = zsvd(z, n, n, p, m, 1, 0, thr, &sigma, err);
    if (st) return st;
    zrows(z, n, p, n + m);
    for (size_t i = sigma; i < p; i++)
      for (size_t j = 0; j < m; j++) ZS(z, n + i, n + j) = 0;
    if (sigma == p) return FLAPDYN_OK;
    rho = 0;
    if (n > 0 && (st = zsvd(z, n + sigma, 0, p - sigma, n, 0, 1, thr, &rho, err))) return st;
    if (rho == 0) { /* the rows of C2 (and D2) are zero: drop them */
      z->p = sigma;
      return FLAPDYN_OK;
    }
    zstates(z);
    /* rows: A11 (n - rho), A21 (rho: now outputs), C1 (sigma); C2 dropped;
       columns: x1, inputs (x2 dropped) */
    zdelcols(z, n + sigma, n + m, n - rho, rho);
    z->n = n - rho;
    z->p = rho + sigma;
  }
}

/* S <- S' of the dual system (A', C', B', D'): m and p swap */
static void ztranspose(zsys *z) {
  size_t r = z->n + z->p, c = z->n + z->m;
  for (size_t i = 0; i < r; i++)
    for (size_t j = 0; j < c; j++) z->blk[j * r + i] = ZS(z, i, j);
  for (size_t i = 0; i < c; i++)
    for (size_t j = 0; j < r; j++) ZS(z, i, j) = z->blk[i * r + j];
  size_t t = z->m;
  z->m = z->p, z->p = t;
}

int flapdyn_lti_zeros(size_t n, size_t m, size_t p, const double *A, const double *B,
                      const double *C, const double *D, double *zre, double *zim, size_t *nz,
                      size_t *rank, flapdyn_err *err) {
  *nz = 0;
  if (rank) *rank = 0;
  int st = check_dims(n, m, p, err);
  if (st) return st;
  if ((st = check_finite(n, m, p, A, B, C, D, err))) return st;
  size_t ld = n + (m > p ? m : p);
  zsys z = {n, m, p, ld, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
  z.S = calloc(ld * ld, sizeof *z.S);
  z.U = malloc(ld * ld * sizeof *z.U);
  z.Vt = malloc(ld * ld * sizeof *z.Vt);
  z.blk = malloc(ld * ld * sizeof *z.blk);
  z.tmp = malloc(ld * sizeof *z.tmp);
  z.sv = malloc(ld * sizeof *z.sv);
  z.sup = malloc(ld * sizeof *z.sup);
  double *Af = NULL, *Ef = NULL, *ar = NULL, *ai = NULL, *be = NULL;
  if (!z.S || !z.U || !z.Vt || !z.blk || !z.tmp || !z.sv || !z.sup) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a %zu x %zu system matrix", n + p,
                      n + m);
    goto done;
  }
  for (size_t i = 0; i < n; i++) {
    for (size_t j = 0; j < n; j++) ZS(&z, i, j) = A[i * n + j];
    for (size_t j = 0; j < m; j++) ZS(&z, i, n + j) = B[i * m + j];
  }
  for (size_t i = 0; i < p; i++) {
    for (size_t j = 0; j < n; j++) ZS(&z, n + i, j) = C[i * n + j];
    for (size_t j = 0; j < m; j++) ZS(&z, n + i, n + j) = D ? D[i * m + j] : 0.0;
  }
  balance_states(n, m, p, z.S, ld, z.S + n, ld, z.S + n * ld, ld);
  double nrm = 0;
  for (size_t i = 0; i < n + p; i++)
    for (size_t j = 0; j < n + m; j++) nrm += ZS(&z, i, j) * ZS(&z, i, j);
  nrm = sqrt(nrm);
  double thr = (double)((n + p) * (n + m)) * DBL_EPSILON * nrm;
  if ((st = zreduce(&z, thr, err))) goto done;
  size_t r = z.p; /* the normal rank of G */
  if (rank) *rank = r;
  size_t full = m < p ? m : p;
  if (r < full) {
    st = flapdyn_fail(err, FLAPDYN_ESING,
                      "G(s) has normal rank %zu, expected min(p, m) = min(%zu, %zu) = %zu "
                      "(a degenerate system: the system matrix [sI - A, B; C, D] loses rank for "
                      "every s, e.g. an output or input without a path)",
                      r, p, m, full);
    goto done;
  }
  ztranspose(&z);
  if ((st = zreduce(&z, thr, err))) goto done;
  if (z.p != r || z.m != r) {
    st = flapdyn_fail(err, FLAPDYN_ESING,
                      "the rank decisions are inconsistent (normal rank %zu, then %zu x %zu): "
                      "the system is too close to a degenerate one", r, z.p, z.m);
    goto done;
  }
  size_t nf = z.n, c = nf + r;
  if (nf == 0) goto done; /* no finite zeros */
  /* [C D] V = [U S 0]: its null space V(:, r..) gives the square pencil
     ([A B] V2, [I 0] V2) of order nf, whose eigenvalues are the zeros */
  size_t rk;
  if ((st = zsvd(&z, nf, 0, r, c, 0, 1, thr, &rk, err))) goto done;
  Af = malloc(nf * nf * sizeof *Af), Ef = malloc(nf * nf * sizeof *Ef);
  ar = malloc(nf * sizeof *ar), ai = malloc(nf * sizeof *ai), be = malloc(nf * sizeof *be);
  if (!Af || !Ef || !ar || !ai || !be) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a pencil of order %zu", nf);
    goto done;
  }
  for (size_t i = 0; i < nf; i++)
    for (size_t k = 0; k < nf; k++) {
      const double *v = z.Vt + (r + k) * c; /* column r + k of V */
      double acc = 0;
      for (size_t l = 0; l < c; l++) acc += ZS(&z, i, l) * v[l];
      Af[i * nf + k] = acc;
      Ef[i * nf + k] = v[i];
    }
  double nf_nrm = fro(Af, nf * nf);
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dggev(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)nf, Af, (lapack_int)nf,
                                  Ef, (lapack_int)nf, ar, ai, be, NULL, 1, NULL, 1);
  if ((st = flapdyn_lapack_check(err, "invariant zeros: QZ of the reduced pencil", "dggev", info))) goto done;
  /* Ef is nonsingular in exact arithmetic; a beta at rounding level
     (|z| >= ||Af|| / (nf eps)) is an infinite eigenvalue of the rounded
     pencil, not a zero */
  for (size_t k = 0; k < nf; k++) {
    double amag = hypot(ar[k], ai[k]);
    if (be[k] == 0 || fabs(be[k]) * nf_nrm <= (double)nf * DBL_EPSILON * amag) continue;
    zre[*nz] = ar[k] / be[k];
    zim[*nz] = ai[k] / be[k];
    (*nz)++;
  }
done:
  free(z.S), free(z.U), free(z.Vt), free(z.blk), free(z.tmp), free(z.sv), free(z.sup);
  free(Af), free(Ef), free(ar), free(ai), free(be);
  return st;
}

/* X[k..k+r-1][:] = U' X[k..k+r-1][:] (X with ncols columns, row stride ncols) */
static void rot_rows(double *X, size_t ncols, size_t ld, size_t k, size_t r, const double *U,
                     double *tmp) {
  for (size_t j = 0; j < ncols; j++) {
    for (size_t i = 0; i < r; i++) {
      double acc = 0;
      for (size_t l = 0; l < r; l++) acc += U[l * r + i] * X[(k + l) * ld + j];
      tmp[i] = acc;
    }
    for (size_t i = 0; i < r; i++) X[(k + i) * ld + j] = tmp[i];
  }
}

/* X[:][k..k+r-1] = X[:][k..k+r-1] U (X with nrows rows, row stride ld) */
static void rot_cols(double *X, size_t ld, size_t nrows, size_t k, size_t r, const double *U,
                     double *tmp) {
  for (size_t i = 0; i < nrows; i++) {
    for (size_t j = 0; j < r; j++) {
      double acc = 0;
      for (size_t l = 0; l < r; l++) acc += X[i * ld + k + l] * U[l * r + j];
      tmp[j] = acc;
    }
    for (size_t j = 0; j < r; j++) X[i * ld + k + j] = tmp[j];
  }
}

/*
 * Controllability staircase of (A, B) (A n x n row stride n, B n x m):
 * orthogonal Z with Z'AZ = [Ac *; 0 Au], Z'B = [Bc; 0]; A, B are
 * overwritten by Z'AZ and Z'B, C (p x n) by C Z; returns the order nc.
 */
static int staircase(size_t n, size_t m, size_t p, double *A, double *B, double *C, double thr_b,
                     double thr_a, size_t *nc, flapdyn_err *err) {
  size_t k = 0; /* rows/cols already in the controllable part */
  size_t bc = m; /* columns of the current "B" block */
  double *blk = malloc(n * (m > n ? m : n) * sizeof *blk), *U = malloc(n * n * sizeof *U),
         *S = malloc(n * sizeof *S), *sup = malloc(n * sizeof *sup), *tmp = malloc(n * n * sizeof *tmp);
  int st = FLAPDYN_OK;
  *nc = 0;
  if (!blk || !U || !S || !sup || !tmp) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "minreal: no memory");
    goto done;
  }
  size_t col0 = 0; /* first column of the current B block inside A (when k > 0) */
  while (k < n) {
    size_t r = n - k;
    /* current block: rows k..n-1 of B (k == 0) or of A's columns col0..col0+bc-1 */
    for (size_t i = 0; i < r; i++)
      for (size_t j = 0; j < bc; j++)
        blk[i * bc + j] = (k == 0) ? B[(k + i) * m + j] : A[(k + i) * n + col0 + j];
    size_t q = r < bc ? r : bc;
    flapdyn_lapack_reset();
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'N', (lapack_int)r, (lapack_int)bc,
                                     blk, (lapack_int)bc, S, U, (lapack_int)r, NULL, 1, sup);
    if ((st = flapdyn_lapack_check(err, "minreal: staircase SVD", "dgesvd", info))) goto done;
    size_t rank = 0;
    double thr = k == 0 ? thr_b : thr_a;
    while (rank < q && S[rank] > thr) rank++;
    if (rank == 0) break;
    /* apply U' to rows k.. of A, B; U to columns k.. of A, C */
    rot_rows(A, n, n, k, r, U, tmp);
    rot_rows(B, m, m, k, r, U, tmp);
    rot_cols(A, n, n, k, r, U, tmp);
    rot_cols(C, n, p, k, r, U, tmp);
    col0 = k;
    bc = rank;
    k += rank;
  }
  *nc = k;
done:
  free(blk), free(U), free(S), free(sup), free(tmp);
  return st;
}

/* dst (rows x cols, packed) = the transpose of the leading cols x rows
   block of src, whose rows are lds apart; dst may not alias src. */
static void transpose(size_t rows, size_t cols, const double *src, size_t lds, double *dst) {
  for (size_t i = 0; i < rows; i++)
    for (size_t j = 0; j < cols; j++) dst[i * cols + j] = src[j * lds + i];
}

int flapdyn_lti_minreal(size_t n, size_t m, size_t p, double *A, double *B, double *C,
                        double tol, size_t *r, flapdyn_err *err) {
  *r = 0;
  int st = check_dims(n, m, p, err);
  if (st) return st;
  if ((st = check_finite(n, m, p, A, B, C, NULL, err))) return st;
  if (!(tol > 0)) tol = sqrt(DBL_EPSILON);
  /* scale-aware rank decisions: after the state balancing, a block of B
     counts against ||B||, a block of A against ||A|| (and C, A of the
     dual likewise), so that the order does not change with the units of
     the states, inputs, outputs or time */
  balance_states(n, m, p, A, n, B, m, C, n);
  size_t nc;
  if ((st = staircase(n, m, p, A, B, C, tol * fro(B, n * m), tol * fro(A, n * n), &nc, err)))
    return st;
  /* keep the controllable part, then the dual staircase on (A', C', B') */
  double *At = malloc(nc * nc * sizeof *At), *Bt = malloc(nc * p * sizeof *Bt),
         *Ct = malloc(m * nc * sizeof *Ct);
  if (!At || !Bt || !Ct) {
    free(At), free(Bt), free(Ct);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "minreal: no memory");
  }
  transpose(nc, nc, A, n, At);
  transpose(nc, p, C, n, Bt);
  transpose(m, nc, B, m, Ct);
  size_t no = 0;
  if (nc > 0)
    st = staircase(nc, p, m, At, Bt, Ct, tol * fro(Bt, nc * p), tol * fro(At, nc * nc), &no, err);
  if (st == FLAPDYN_OK) {
    transpose(no, no, At, nc, A);
    transpose(no, m, Ct, nc, B);
    transpose(p, no, Bt, p, C);
    *r = no;
  }
  free(At), free(Bt), free(Ct);
  return st;
}

/* L(jw) = G(jw) e^{-jw tau} of the SISO loop */
static int loop_at(hess *h, double d, double tau, double w, double complex *L) {
  double complex G;
  if (hess_eval(h, I * w, &d, &G) != 0) return -1;
  *L = G * cexp(-I * w * tau);
  return 0;
}

static double f_gain(hess *h, double d, double tau, double w, int *bad) {
  double complex L;
  if (loop_at(h, d, tau, w, &L)) { *bad = 1; return 0; }
  return log(cabs(L));
}

/* phase crossover: Im L changes sign with Re L < 0 */
static double f_phase(hess *h, double d, double tau, double w, int *bad) {
  double complex L;
  if (loop_at(h, d, tau, w, &L)) { *bad = 1; return 0; }
  return cimag(L);
}

static double bisect(hess *h, double d, double tau, double a, double b, double fa,
                     double (*f)(hess *, double, double, double, int *), int *bad) {
  for (int it = 0; it < 200 && (b - a) > 1e-13 * b; it++) {
    double c = sqrt(a * b);
    double fc = f(h, d, tau, c, bad);
    if (*bad) return c;
    if ((fc < 0) == (fa < 0)) a = c, fa = fc;
    else b = c;
  }
  return sqrt(a * b);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Near a pole or zero r = -sigma + i w0 (w0 > 0) L varies on the scale
   sigma, far below the log grid's spacing when r is lightly damped: both
   crossovers of a resonance can fall in one cell and be lost.  Points
   around w0: offsets sigma u, |u| <= MG_CORE in steps of 1 / MG_PER, then
   geometric ones 1.2 apart out to where the log grid's own step (rel w0)
   is finer than theirs. */
#define MG_CORE 4
#define MG_PER 8
#define MG_GEOM 1.2
static size_t mg_points(double w0, double sigma, double rel, double wmin, double wmax,
                        double *out) {
  size_t k = 0;
  if (!(w0 > wmin && w0 < wmax) || !(sigma > 0) || !isfinite(sigma)) return 0;
  for (int u = -MG_CORE * MG_PER; u <= MG_CORE * MG_PER; u++) {
    double w = w0 + sigma * u / MG_PER;
    if (w > wmin && w < wmax) out[k++] = w;
  }
  for (double dl = MG_CORE * sigma * MG_GEOM; dl * (MG_GEOM - 1) < 2 * rel * w0; dl *= MG_GEOM) {
    if (w0 + dl < wmax) out[k++] = w0 + dl;
    if (w0 - dl > wmin) out[k++] = w0 - dl;
  }
  return k;
}

/* the bound of mg_points' count for a root (the geometric part: offsets
   from MG_CORE sigma to 2 rel w0 / (MG_GEOM - 1), capped by wmax) */
static size_t mg_count(double w0, double sigma, double rel) {
  if (!(sigma > 0) || !isfinite(sigma)) return 0;
  double span = 2 * rel * w0 / (MG_GEOM - 1) / (MG_CORE * sigma);
  size_t g = span > 1 ? (size_t)ceil(log(span) / log(MG_GEOM)) + 2 : 2;
  return 2 * MG_CORE * MG_PER + 1 + 2 * g;
}

/* the scan's extra frequencies: around the poles of the loop and its
   zeros (flapdyn_lti_zeros; a loop without zeros or a degenerate one has
   none to add), sorted; *out NULL when none.  Poles only up to
   FLAPDYN_EIG_MAXN states. */
static int mg_grid(size_t n, const double *A, const double *b, const double *c, double d,
                   double wmin, double wmax, double rel, double **out, size_t *nout,
                   flapdyn_err *err) {
  *out = NULL, *nout = 0;
  double *re = malloc(2 * n * sizeof *re);
  if (!re) return flapdyn_fail(err, FLAPDYN_ENOMEM, "margin: no memory");
  double *im = re + n;
  size_t np = 0, nz = 0;
  int st = FLAPDYN_OK;
  if (n <= FLAPDYN_EIG_MAXN) {
    st = flapdyn_eig(n, A, re, im, NULL, NULL, err);
    if (st) {
      free(re);
      return st;
    }
    np = n;
  }
  double *zre = malloc(2 * n * sizeof *zre);
  if (!zre) {
    free(re);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "margin: no memory");
  }
  double *zim = zre + n;
  flapdyn_err zerr = {0, ""};
  if (flapdyn_lti_zeros(n, 1, 1, A, b, c, &d, zre, zim, &nz, NULL, &zerr) != FLAPDYN_OK) nz = 0;
  size_t cap = 0;
  for (size_t i = 0; i < np; i++)
    if (im[i] > 0) cap += mg_count(im[i], fabs(re[i]), rel);
  for (size_t i = 0; i < nz; i++)
    if (zim[i] > 0 && isfinite(zre[i])) cap += mg_count(zim[i], fabs(zre[i]), rel);
  double *w = cap ? malloc(cap * sizeof *w) : NULL;
  if (cap && !w) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "margin: no memory for %zu frequencies", cap);
  } else if (cap) {
    size_t k = 0;
    for (size_t i = 0; i < np; i++)
      if (im[i] > 0) k += mg_points(im[i], fabs(re[i]), rel, wmin, wmax, w + k);
    for (size_t i = 0; i < nz; i++)
      if (zim[i] > 0 && isfinite(zre[i])) k += mg_points(zim[i], fabs(zre[i]), rel, wmin, wmax, w + k);
    qsort(w, k, sizeof *w, cmp_double);
    *out = w, *nout = k;
    if (k == 0) free(w), *out = NULL;
  }
  free(re), free(zre);
  return st;
}

int flapdyn_lti_margin(size_t n, const double *A, const double *b, const double *c, double d,
                       double tau, double wmin, double wmax, size_t npts, flapdyn_margin *out,
                       flapdyn_err *err) {
  out->gm = INFINITY, out->wpc = NAN, out->pm = NAN, out->wgc = NAN, out->dm = INFINITY,
  out->wdm = NAN;
  int st = check_dims(n, 1, 1, err);
  if (st) return st;
  if ((st = check_finite(n, 1, 1, A, b, c, &d, err))) return st;
  if (!(tau >= 0) || !isfinite(tau))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "tau is %g, expected a delay >= 0 s", tau);
  if (!(wmin > 0) || !(wmax > wmin) || !isfinite(wmax))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "frequency range [%g, %g], expected 0 < wmin < wmax",
                        wmin, wmax);
  if (npts < 2 || npts > 10000000)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "npts is %zu, expected 2..1e7", npts);
  double lr = log(wmax / wmin);
  double *xw;
  size_t nx;
  if ((st = mg_grid(n, A, b, c, d, wmin, wmax, expm1(lr / (double)(npts - 1)), &xw, &nx, err)))
    return st;
  hess h;
  if ((st = hess_init(&h, n, 1, 1, A, b, c, err))) {
    free(xw);
    return st;
  }
  double best_gm = INFINITY, best_pm = INFINITY;
  int bad = 0;
  double w0 = wmin, g0 = f_gain(&h, d, tau, w0, &bad), p0 = f_phase(&h, d, tau, w0, &bad);
  /* the log grid merged with the extra points (xw, sorted) */
  size_t kx = 0, it = 0;
  for (size_t k = 1; k < npts && !bad; it++) {
    if ((it & 1023) == 0 && flapdyn_interrupted()) {
      hess_free(&h), free(xw);
      return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted");
    }
    double w1 = k + 1 == npts ? wmax : wmin * exp(lr * (double)k / (double)(npts - 1));
    while (kx < nx && !(xw[kx] > w0)) kx++;
    if (kx < nx && xw[kx] < w1) w1 = xw[kx++];
    else k++;
    double g1 = f_gain(&h, d, tau, w1, &bad), p1 = f_phase(&h, d, tau, w1, &bad);
    if (bad) break;
    if ((g0 < 0) != (g1 < 0) || g1 == 0) {
      double wc = g1 == 0 ? w1 : bisect(&h, d, tau, w0, w1, g0, f_gain, &bad);
      double complex L;
      if (!bad && loop_at(&h, d, tau, wc, &L) == 0) {
        double pm = LTI_PI + carg(L); /* in (0, 2 pi] */
        if (pm > LTI_PI) pm -= 2 * LTI_PI;
        if (fabs(pm) < best_pm) best_pm = fabs(pm), out->pm = pm, out->wgc = wc;
        double pmp = pm < 0 ? pm + 2 * LTI_PI : pm;
        if (pmp / wc < out->dm) out->dm = pmp / wc, out->wdm = wc;
      }
    }
    if ((p0 < 0) != (p1 < 0) || p1 == 0) {
      double wc = p1 == 0 ? w1 : bisect(&h, d, tau, w0, w1, p0, f_phase, &bad);
      double complex L;
      if (!bad && loop_at(&h, d, tau, wc, &L) == 0 && creal(L) < 0) {
        double gm = 1.0 / cabs(L);
        if (fabs(log(gm)) < best_gm) best_gm = fabs(log(gm)), out->gm = gm, out->wpc = wc;
      }
    }
    w0 = w1, g0 = g1, p0 = p1;
  }
  hess_free(&h), free(xw);
  if (bad)
    return flapdyn_fail(err, FLAPDYN_ESING,
                        "margin: the loop has a pole on the imaginary axis inside [%g, %g] rad/s",
                        wmin, wmax);
  return FLAPDYN_OK;
}
