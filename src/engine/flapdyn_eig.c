/* flapdyn_eig.c -- eigenvalues of real matrices: the one ordering, the
   LAPACK-free small-matrix path, and the dgeev wrapper (unpacking, ordering,
   normalisation). */
#include "flapdyn_eig.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_lapack.h"
#include "flapdyn_par.h"

/* ------------------------------------------------------------ ordering */

/* The one eigenvalue ordering of flapdyn (flapdyn_eig.h): real part
   ascending, then imaginary part descending; a stable insertion sort, so
   equal eigenvalues keep their order.  perm (may be NULL) is permuted
   alongside. */
static void eig_order(size_t n, double *wr, double *wi, size_t *perm) {
  for (size_t i = 1; i < n; i++) {
    double r = wr[i], im = wi[i];
    size_t p = perm ? perm[i] : 0, j = i;
    while (j > 0 && (wr[j - 1] > r || (wr[j - 1] == r && wi[j - 1] < im))) {
      wr[j] = wr[j - 1];
      wi[j] = wi[j - 1];
      if (perm) perm[j] = perm[j - 1];
      j--;
    }
    wr[j] = r;
    wi[j] = im;
    if (perm) perm[j] = p;
  }
}

void flapdyn_eig_sort(size_t n, double *wr, double *wi) { eig_order(n, wr, wi, NULL); }

/* ------------------------------------------------------------ small eig
 * The EISPACK hqr algorithm (Wilkinson & Reinsch, Handbook for Automatic
 * Computation II/14) after balancing (balanc) and a Householder reduction to
 * Hessenberg form; in place, never allocates. */

#if defined(__GNUC__)
#define FD_ALWAYS_INLINE __attribute__((always_inline))
#else
#define FD_ALWAYS_INLINE
#endif
/* full unrolling of the constant-bound loops of the n = 4 path (GCC at -O2
   unrolls completely only when the code does not grow) */
#if defined(__GNUC__) && !defined(__clang__)
#define FD_UNROLL _Pragma("GCC unroll 4")
#else
#define FD_UNROLL
#endif

#define A_(i, j) a[(i) * n + (j)]

static inline FD_ALWAYS_INLINE void balance(size_t n, double *a) {
  const double radix = 2.0, sqrdx = 4.0;
  int last = 0;
  for (int sweep = 0; !last && sweep < 100; sweep++) {
    last = 1;
    FD_UNROLL for (size_t i = 0; i < n; i++) {
      double r = 0, c = 0;
      FD_UNROLL for (size_t j = 0; j < n; j++)
        if (j != i) {
          c += fabs(A_(j, i));
          r += fabs(A_(i, j));
        }
      /* c + r overflowing to inf would never leave `while (c > g) c /= 4` */
      if (c != 0 && r != 0 && isfinite(c + r)) {
        double g = r / radix, f = 1, s = c + r;
        while (c < g) {
          f *= radix;
          c *= sqrdx;
        }
        g = r * radix;
        while (c > g) {
          f /= radix;
          c /= sqrdx;
        }
        if ((c + r) / f < 0.95 * s) {
          last = 0;
          g = 1 / f;
          FD_UNROLL for (size_t j = 0; j < n; j++) A_(i, j) *= g;
          FD_UNROLL for (size_t j = 0; j < n; j++) A_(j, i) *= f;
        }
      }
    }
  }
}

/* Householder reduction to upper Hessenberg form (similarity). */
static inline FD_ALWAYS_INLINE void hessenberg(size_t n, double *a) {
  double v[FLAPDYN_SMALL_EIG_MAXN];
  FD_UNROLL for (size_t k = 0; k + 2 < n; k++) {
    double scale = 0;
    FD_UNROLL for (size_t i = k + 1; i < n; i++) scale += fabs(A_(i, k));
    if (scale == 0) continue;
    double h = 0;
    FD_UNROLL for (size_t i = k + 1; i < n; i++) {
      v[i] = A_(i, k) / scale;
      h += v[i] * v[i];
    }
    double g = v[k + 1] >= 0 ? -sqrt(h) : sqrt(h);
    h -= v[k + 1] * g; /* = v'v / 2 after the update below */
    v[k + 1] -= g;
    /* H = I - v v' / h; apply from the left: rows k+1.., columns k.. */
    FD_UNROLL for (size_t j = k; j < n; j++) {
      double f = 0;
      FD_UNROLL for (size_t i = k + 1; i < n; i++) f += v[i] * A_(i, j);
      f /= h;
      FD_UNROLL for (size_t i = k + 1; i < n; i++) A_(i, j) -= f * v[i];
    }
    /* from the right: all rows, columns k+1.. */
    FD_UNROLL for (size_t i = 0; i < n; i++) {
      double f = 0;
      FD_UNROLL for (size_t j = k + 1; j < n; j++) f += v[j] * A_(i, j);
      f /= h;
      FD_UNROLL for (size_t j = k + 1; j < n; j++) A_(i, j) -= f * v[j];
    }
    A_(k + 1, k) = scale * g;
    FD_UNROLL for (size_t i = k + 2; i < n; i++) A_(i, k) = 0;
  }
}

static double sign_(double a, double b) { return b >= 0 ? fabs(a) : -fabs(a); }

/* One double-shift QR sweep of hqr over rows/columns m..nn of the active
   window l..nn, from the first Householder vector (p, q, r).  Inlined with
   constant (n, l, m, nn) for n = 4, where every loop unrolls. */
static inline FD_ALWAYS_INLINE void hqr_sweep(const int n, double *a, const int l, const int m,
                                              const int nn, double p, double q, double r) {
#define H(i, j) a[(i) * n + (j)]
  int k, j, i, mmin;
  double x = 0, y, z, s;
  FD_UNROLL for (i = m + 2; i <= nn; i++) {
    H(i, i - 2) = 0.0;
    if (i != m + 2) H(i, i - 3) = 0.0;
  }
  FD_UNROLL for (k = m; k <= nn - 1; k++) {
    if (k != m) {
      p = H(k, k - 1);
      q = H(k + 1, k - 1);
      r = 0.0;
      if (k != nn - 1) r = H(k + 2, k - 1);
      if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) {
        p /= x;
        q /= x;
        r /= x;
      }
    }
    if ((s = sign_(sqrt(p * p + q * q + r * r), p)) != 0.0) {
      if (k == m) {
        if (l != m) H(k, k - 1) = -H(k, k - 1);
      } else
        H(k, k - 1) = -s * x;
      p += s;
      x = p / s;
      y = q / s;
      z = r / s;
      q /= p;
      r /= p;
      FD_UNROLL for (j = k; j <= nn; j++) {
        p = H(k, j) + q * H(k + 1, j);
        if (k != nn - 1) {
          p += r * H(k + 2, j);
          H(k + 2, j) -= p * z;
        }
        H(k + 1, j) -= p * y;
        H(k, j) -= p * x;
      }
      mmin = nn < k + 3 ? nn : k + 3;
      FD_UNROLL for (i = l; i <= mmin; i++) {
        p = x * H(i, k) + y * H(i, k + 1);
        if (k != nn - 1) {
          p += z * H(i, k + 2);
          H(i, k + 2) -= p * r;
        }
        H(i, k + 1) -= p * q;
        H(i, k) -= p;
      }
    }
  }
#undef H
}

/* hqr_sweep with the window as constants: the four windows of a 4 x 4 that
   iterate (l < nn - 1); other orders take the generic loop. */
static inline FD_ALWAYS_INLINE void hqr_sweep_n(const int n, double *a, int l, int m, int nn,
                                                double p, double q, double r) {
  if (n == 4) {
    switch (l * 16 + m * 4 + nn) {
    case 0 * 16 + 0 * 4 + 2: hqr_sweep(4, a, 0, 0, 2, p, q, r); return;
    case 0 * 16 + 0 * 4 + 3: hqr_sweep(4, a, 0, 0, 3, p, q, r); return;
    case 0 * 16 + 1 * 4 + 3: hqr_sweep(4, a, 0, 1, 3, p, q, r); return;
    case 1 * 16 + 1 * 4 + 3: hqr_sweep(4, a, 1, 1, 3, p, q, r); return;
    default: break;
    }
  }
  hqr_sweep(n, a, l, m, nn, p, q, r);
}

/* Eigenvalues of an upper Hessenberg matrix (EISPACK hqr). */
static inline FD_ALWAYS_INLINE int hqr(const int n, double *a, double *wr, double *wi) {
#define H(i, j) a[(i) * n + (j)]
  int nn, m, l, j, its, i;
  double z = 0, y, x, w, v, u, t, s, r = 0, q = 0, p = 0, anorm = 0;
  for (i = 0; i < n; i++)
    for (j = i > 0 ? i - 1 : 0; j < n; j++) anorm += fabs(H(i, j));
  if (!isfinite(anorm)) return FLAPDYN_ENONFINITE;
  nn = n - 1;
  t = 0.0;
  while (nn >= 0) {
    its = 0;
    do {
      for (l = nn; l >= 1; l--) {
        s = fabs(H(l - 1, l - 1)) + fabs(H(l, l));
        if (s == 0.0) s = anorm;
        if (fabs(H(l, l - 1)) <= DBL_EPSILON * 0.5 * s) {
          H(l, l - 1) = 0.0;
          break;
        }
      }
      x = H(nn, nn);
      if (l == nn) {
        wr[nn] = x + t;
        wi[nn--] = 0.0;
      } else {
        y = H(nn - 1, nn - 1);
        w = H(nn, nn - 1) * H(nn - 1, nn);
        if (l == nn - 1) {
          p = 0.5 * (y - x);
          q = p * p + w;
          z = sqrt(fabs(q));
          x += t;
          if (q >= 0.0) {
            z = p + sign_(z, p);
            wr[nn - 1] = wr[nn] = x + z;
            if (z != 0) wr[nn] = x - w / z;
            wi[nn - 1] = wi[nn] = 0.0;
          } else {
            wr[nn - 1] = wr[nn] = x + p;
            wi[nn - 1] = z;
            wi[nn] = -z;
          }
          nn -= 2;
        } else {
          if (its == 30) return FLAPDYN_ENOCONV;
          if (its == 10 || its == 20) {
            t += x;
            for (i = 0; i <= nn; i++) H(i, i) -= x;
            s = fabs(H(nn, nn - 1)) + fabs(H(nn - 1, nn - 2));
            y = x = 0.75 * s;
            w = -0.4375 * s * s;
          }
          ++its;
          for (m = nn - 2; m >= l; m--) {
            z = H(m, m);
            r = x - z;
            s = y - z;
            p = (r * s - w) / H(m + 1, m) + H(m, m + 1);
            q = H(m + 1, m + 1) - z - r - s;
            r = H(m + 2, m + 1);
            s = fabs(p) + fabs(q) + fabs(r);
            p /= s;
            q /= s;
            r /= s;
            if (m == l) break;
            u = fabs(H(m, m - 1)) * (fabs(q) + fabs(r));
            v = fabs(p) * (fabs(H(m - 1, m - 1)) + fabs(z) + fabs(H(m + 1, m + 1)));
            if (u <= DBL_EPSILON * 0.5 * v) break;
          }
          hqr_sweep_n(n, a, l, m, nn, p, q, r);
        }
      }
    } while (l < nn - 1);
  }
  return FLAPDYN_OK;
#undef H
}

/* Closed form for 2x2 [[a, b], [c, d]] (the cancellation-free hqr formula). */
static void eig2(double a, double b, double c, double d, double *wr, double *wi) {
  /* p^2 + bc without forming p^2 or bc: entries near 1e308 overflowed them
     (an abscissa of inf or -inf for a finite matrix).  sw = sqrt|bc|. */
  double ap = fabs(0.5 * a - 0.5 * d);
  double sw = sqrt(fabs(b)) * sqrt(fabs(c));
  int wpos = (b >= 0) == (c >= 0); /* sign of bc */
  double z;
  int real = 1;
  if (sw == 0)
    z = ap;
  else if (ap >= sw) { /* q = p^2 (1 +- t^2) >= 0 */
    double t = sw / ap;
    z = ap * sqrt(wpos ? 1 + t * t : (1 - t) * (1 + t));
  } else { /* q = sw^2 (r^2 +- 1) */
    double r = ap / sw;
    z = sw * sqrt(wpos ? r * r + 1 : (1 - r) * (1 + r));
    real = wpos;
  }
  if (real) {
    /* the root of larger modulus, m + sign(m) z (|big| >= max(|a|, |d|)),
       then the other as det / big = a (d / big) - bc / big, each term
       bounded (|bc / big| = sw (sw / |big|), sw <= z <= |big|) */
    double m = 0.5 * a + 0.5 * d;
    double big = 2 * (0.5 * m + sign_(0.5 * z, m));
    wr[0] = wr[1] = big;
    if (big != 0)
      wr[1] = a * (d / big) - ((wpos ? 1 : -1) * (big > 0 ? 1 : -1)) * sw * (sw / fabs(big));
    wi[0] = wi[1] = 0;
  } else {
    wr[0] = wr[1] = 0.5 * a + 0.5 * d;
    wi[0] = z;
    wi[1] = -z;
  }
}

/* The same, specialised by the compiler for n = 4 (the roll/yaw block of
   Eq. 9): constant strides and bounds. */
static int small_eig4(double *a, double *wr, double *wi) {
  balance(4, a);
  hessenberg(4, a);
  return hqr(4, a, wr, wi);
}

int flapdyn_small_eig(size_t n, double *a, double *wr, double *wi) {
  if (n == 0 || n > FLAPDYN_SMALL_EIG_MAXN) return FLAPDYN_EINVAL;
  for (size_t i = 0; i < n * n; i++)
    if (!isfinite(a[i])) return FLAPDYN_ENONFINITE;
  if (n == 1) {
    wr[0] = a[0];
    wi[0] = 0;
    return FLAPDYN_OK;
  }
  if (n == 2) {
    eig2(a[0], a[1], a[2], a[3], wr, wi);
    return FLAPDYN_OK;
  }
  if (n == 4) return small_eig4(a, wr, wi);
  balance(n, a);
  hessenberg(n, a);
  return hqr((int)n, a, wr, wi);
}
#undef A_

/* ------------------------------------------------------------ dgeev */

int flapdyn_check_finite(const char *what, size_t rows, size_t cols,
                         const double *x, flapdyn_err *err) {
  for (size_t i = 0; i < rows * cols; i++)
    if (!isfinite(x[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM,
                          "%s[%zu][%zu] is %g, expected a finite number", what,
                          i / cols + 1, i % cols + 1, x[i]);
  return FLAPDYN_OK;
}

/* ------------------------------------------------------------ dgeev, interruptible

   dgeev cannot be stopped inside (an n = 2048 problem with vectors takes about
   a minute with reference LAPACK), so from FLAPDYN_EIG_THREADN on it runs
   through flapdyn_par_call: on its own thread while the caller polls the
   interrupt flag.  On an interrupt the caller returns FLAPDYN_EINTR at once
   and abandons the job, which owns its buffers and is freed when LAPACK
   returns. */
#define FLAPDYN_EIG_THREADN 200

typedef struct geev_job {
  lapack_int n;
  int want_vec;
  double *a, *vr, *r, *im; /* one block, owned by the job */
  int st;
  flapdyn_err err;
} geev_job;

static int geev_run(lapack_int N, int want_vec, double *a, double *r, double *im, double *vr,
                    flapdyn_err *err) {
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', want_vec ? 'V' : 'N', N, a, N,
                                  r, im, NULL, 1, vr, want_vec ? N : 1);
  int st = flapdyn_lapack_check(err, "eigenvalues", "dgeev", info);
  if (st == FLAPDYN_OK)
    for (lapack_int k = 0; k < N; k++) /* overflow inside dgeev's balancing/scaling */
      if (!isfinite(r[k]) || !isfinite(im[k])) {
        st = flapdyn_fail(err, FLAPDYN_ENONFINITE,
                          "eigenvalues: eigenvalue %d of the %dx%d matrix is not finite "
                          "(entries too large: the largest is beyond LAPACK's range)",
                          (int)k + 1, (int)N, (int)N);
        break;
      }
  return st;
}

static int geev_job_run(void *v) {
  geev_job *j = v;
  j->st = geev_run(j->n, j->want_vec, j->a, j->r, j->im, j->vr, &j->err);
  return j->st;
}

static void geev_job_free(void *v) {
  geev_job *j = v;
  free(j->a);
  free(j);
}

/* dgeev on the copy in a (n*n, then vr, r, im as laid out by flapdyn_eig);
   results copied back into a's block.  Threaded for large n. */
static int geev(size_t n, int want_vec, double *a, double *vr, double *r, double *im,
                flapdyn_err *err) {
  lapack_int N = (lapack_int)n;
  if (n < FLAPDYN_EIG_THREADN) return geev_run(N, want_vec, a, r, im, vr, err);
  if (flapdyn_interrupted()) return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted!");
  size_t nn = n * n, len = nn * (want_vec ? 2 : 1) + 2 * n;
  geev_job *j = calloc(1, sizeof *j);
  double *buf = malloc(sizeof(double) * len);
  if (j == NULL || buf == NULL) {
    free(j);
    free(buf);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a %zux%zu eigenproblem", n, n);
  }
  memcpy(buf, a, sizeof(double) * nn);
  j->n = N;
  j->want_vec = want_vec;
  j->a = buf;
  j->vr = want_vec ? buf + nn : NULL;
  j->r = buf + nn * (want_vec ? 2 : 1);
  j->im = j->r + n;
  flapdyn_err_clear(&j->err);
  /* dgeev never returns EINTR: EINTR is the abandoned job (not ours now) */
  int st = flapdyn_par_call(geev_job_run, j, geev_job_free);
  if (st == FLAPDYN_EINTR) return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted!");
  if (st && err) *err = j->err;
  memcpy(r, j->r, sizeof(double) * n);
  memcpy(im, j->im, sizeof(double) * n);
  if (want_vec) memcpy(vr, j->vr, sizeof(double) * nn);
  geev_job_free(j);
  return st;
}

int flapdyn_eig(size_t n, const double *A, double *wr, double *wi,
                double *vre, double *vim, flapdyn_err *err) {
  if (n == 0 || n > FLAPDYN_EIG_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "matrix order is %zu, expected 1..%d", n, FLAPDYN_EIG_MAXN);
  if (A == NULL || wr == NULL || wi == NULL || ((vre == NULL) != (vim == NULL)))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "NULL output buffer");
  int st = flapdyn_check_finite("A", n, n, A, err);
  if (st) return st;

  int want_vec = vre != NULL;
  size_t nn = n * n;
  /* one block: copy of A, VR, wr, wi, order */
  double *a = malloc(sizeof(double) * (nn * (want_vec ? 2 : 1) + 2 * n));
  size_t *perm = calloc(n, sizeof(size_t));
  if (a == NULL || perm == NULL) {
    free(a);
    free(perm);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a %zux%zu eigenproblem", n, n);
  }
  double *vr = want_vec ? a + nn : NULL;
  double *r = a + nn * (want_vec ? 2 : 1), *im = r + n;
  memcpy(a, A, sizeof(double) * nn);

  st = geev(n, want_vec, a, vr, r, im, err);
  if (st) {
    free(a);
    free(perm);
    return st;
  }
  for (size_t k = 0; k < n; k++) {
    wr[k] = r[k];
    wi[k] = im[k];
    perm[k] = k;
  }
  eig_order(n, wr, wi, perm);

  for (size_t j = 0; j < n; j++) {
    if (!want_vec) continue;
    /* dgeev: for a pair (k, k+1) with wi[k] > 0, v_k = VR(:,k) + i VR(:,k+1),
       v_{k+1} = conj(v_k).  Real eigenvalue: v = VR(:,k). */
    size_t k = perm[j];
    double sgn = 1.0;
    size_t cre = k, cim = k;
    int cplx = im[k] != 0.0;
    if (cplx) {
      if (im[k] > 0) {
        cre = k;
        cim = k + 1;
      } else {
        cre = k - 1;
        cim = k;
        sgn = -1.0;
      }
    }
    double nrm = 0, big = 0;
    for (size_t i = 0; i < n; i++) {
      double x = vr[i * n + cre], y = cplx ? sgn * vr[i * n + cim] : 0.0;
      vre[i * n + j] = x;
      vim[i * n + j] = y;
      nrm += x * x + y * y;
      double m = hypot(x, y);
      if (m > big) big = m;
    }
    nrm = sqrt(nrm);
    size_t p = 0;
    for (size_t i = 0; i < n; i++)
      if (hypot(vre[i * n + j], vim[i * n + j]) >= big * (1 - 1e-8)) {
        p = i;
        break;
      }
    /* multiply by conj(v_p)/|v_p| / nrm: v_p becomes real positive */
    double pr = vre[p * n + j], pi = vim[p * n + j], pm = hypot(pr, pi);
    double cr = pr / pm / nrm, ci = -pi / pm / nrm;
    if (!cplx) { /* real vector: a sign, and exact zeros (no -0) for imag */
      for (size_t i = 0; i < n; i++) {
        vre[i * n + j] *= cr;
        vim[i * n + j] = 0.0;
      }
      continue;
    }
    for (size_t i = 0; i < n; i++) {
      double x = vre[i * n + j], y = vim[i * n + j];
      vre[i * n + j] = x * cr - y * ci;
      vim[i * n + j] = x * ci + y * cr;
    }
    vim[p * n + j] = 0.0;
  }
  free(a);
  free(perm);
  return FLAPDYN_OK;
}
