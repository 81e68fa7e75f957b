/*
 * flapdyn_sweep.c -- gain/parameter sweeps over all cores, and transitions
 * by bracketing + Brent (see flapdyn_sweep.h).
 *
 * The sweep splits the states into blocks no entry of A0 or D_i couples
 * (for the paper's Eq. 9 gain layout: pitch (q, theta) and roll/yaw (p, r,
 * phi, psi)), so a 6x6 closed loop costs a 2x2 closed form and one 4x4
 * Francis QR in a per-thread workspace that never allocates.  The sweep
 * takes the points in groups of FLAPDYN_EIG8_LANES: the blocks of order 3
 * and 4 of a group are reduced in lockstep, one point per vector lane
 * (flapdyn_eig8.h, on AVX-512); a lane that fails there is redone by
 * flapdyn_small_eig and, failing that, dgeev (block_eig), as a single point
 * always was.
 */
#define _DEFAULT_SOURCE /* madvise, MADV_HUGEPAGE */
#include "flapdyn_sweep.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>

#include "flapdyn_eig.h"
#include "flapdyn_eig8.h"
#include "flapdyn_lapack.h"
#include "flapdyn_par.h"

/* ------------------------------------------------------------ blocks */

typedef struct plan {
  size_t n, ndir, nblocks, largest;
  size_t *perm;       /* states in block order */
  size_t *bstart;     /* nblocks + 1 */
  double *A0b;        /* per block b: sz*sz, concatenated */
  double *Db[FLAPDYN_SWEEP_MAXDIR];
  size_t *boff;       /* offset of block b in A0b / Db */
  int general;
} plan;

static void plan_free(plan *pl) {
  free(pl->perm);
  free(pl->bstart);
  free(pl->A0b);
  for (size_t d = 0; d < FLAPDYN_SWEEP_MAXDIR; d++) free(pl->Db[d]);
  free(pl->boff);
  memset(pl, 0, sizeof *pl);
}

static int plan_make(plan *pl, size_t n, const double *A0, size_t ndir, const double *const *D,
                     int general, flapdyn_err *err) {
  memset(pl, 0, sizeof *pl);
  pl->n = n;
  pl->ndir = ndir;
  pl->general = general;
  size_t *comp = malloc(sizeof(size_t) * n), *stack = malloc(sizeof(size_t) * n);
  pl->perm = malloc(sizeof(size_t) * n);
  pl->bstart = malloc(sizeof(size_t) * (n + 1));
  pl->boff = malloc(sizeof(size_t) * (n + 1));
  if (!comp || !stack || !pl->perm || !pl->bstart || !pl->boff) {
    free(comp);
    free(stack);
    plan_free(pl);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a sweep of order %zu", n);
  }
  for (size_t i = 0; i < n; i++) comp[i] = (size_t)-1;
  size_t nb = 0, np = 0;
  for (size_t s0 = 0; s0 < n; s0++) {
    if (comp[s0] != (size_t)-1) continue;
    pl->bstart[nb] = np;
    size_t top = 0;
    stack[top++] = s0;
    comp[s0] = nb;
    while (top) {
      size_t i = stack[--top];
      pl->perm[np++] = i;
      for (size_t j = 0; j < n; j++) {
        if (comp[j] != (size_t)-1) continue;
        int nz = general || A0[i * n + j] != 0 || A0[j * n + i] != 0;
        for (size_t d = 0; !nz && d < ndir; d++) nz = D[d][i * n + j] != 0 || D[d][j * n + i] != 0;
        if (nz) {
          comp[j] = nb;
          stack[top++] = j;
        }
      }
    }
    nb++;
  }
  pl->bstart[nb] = np;
  pl->nblocks = nb;
  /* sort each block's states by index so blocks keep the user's order */
  size_t tot = 0;
  for (size_t b = 0; b < nb; b++) {
    size_t lo = pl->bstart[b], hi = pl->bstart[b + 1];
    for (size_t i = lo + 1; i < hi; i++)
      for (size_t j = i; j > lo && pl->perm[j - 1] > pl->perm[j]; j--) {
        size_t t = pl->perm[j];
        pl->perm[j] = pl->perm[j - 1];
        pl->perm[j - 1] = t;
      }
    size_t sz = hi - lo;
    if (sz > pl->largest) pl->largest = sz;
    pl->boff[b] = tot;
    tot += sz * sz;
  }
  pl->boff[nb] = tot;
  free(comp);
  free(stack);
  pl->A0b = malloc(sizeof(double) * tot);
  for (size_t d = 0; d < ndir; d++) pl->Db[d] = malloc(sizeof(double) * tot);
  int bad = pl->A0b == NULL;
  for (size_t d = 0; d < ndir; d++) bad |= pl->Db[d] == NULL;
  if (bad) {
    plan_free(pl);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a sweep of order %zu", n);
  }
  for (size_t b = 0; b < nb; b++) {
    size_t lo = pl->bstart[b], sz = pl->bstart[b + 1] - lo;
    for (size_t i = 0; i < sz; i++)
      for (size_t j = 0; j < sz; j++) {
        size_t gi = pl->perm[lo + i], gj = pl->perm[lo + j];
        pl->A0b[pl->boff[b] + i * sz + j] = A0[gi * n + gj];
        for (size_t d = 0; d < ndir; d++) pl->Db[d][pl->boff[b] + i * sz + j] = D[d][gi * n + gj];
      }
  }
  return FLAPDYN_OK;
}

#define NL FLAPDYN_EIG8_LANES

/* Per-thread workspace. */
typedef struct work {
  double *a;        /* largest^2 */
  double *lwr, *lwi;
  double *a8, *wr8, *wi8; /* a group's blocks, lane-interleaved (flapdyn_eig8) */
  int fallbacks;
} work;

static int work_init(work *w, const plan *pl) {
  size_t L = pl->largest, L8 = L < 4 ? L : 4; /* group_eig: blocks of order 3, 4 */
  /* block_eig sets a[0 .. sz*sz - 1] before every read; GCC 12's analyzer
     (-O1) cannot follow that loop to its end and reports a[1..3] unset in
     flapdyn_small_eig.  Zeroing the workspace once costs nothing. */
  w->a = calloc(L * L + 2 * L + (L8 * L8 + 2 * L8) * NL, sizeof(double));
  w->fallbacks = 0;
  if (!w->a) return FLAPDYN_ENOMEM;
  w->lwr = w->a + L * L;
  w->lwi = w->lwr + L;
  w->a8 = w->lwi + L;
  w->wr8 = w->a8 + L8 * L8 * NL;
  w->wi8 = w->wr8 + L8 * NL;
  return FLAPDYN_OK;
}

/* Eigenvalues of block b of A(p) into wr/wi (sz entries).  Status only. */
static int block_eig(const plan *pl, work *w, size_t b, const double *p, double *wr, double *wi) {
  size_t off = pl->boff[b], sz = pl->bstart[b + 1] - pl->bstart[b], nn = sz * sz;
  double *a = w->a;
  const double *a0 = pl->A0b + off;
  switch (pl->ndir) {
  case 1: {
    const double *d0 = pl->Db[0] + off;
    for (size_t i = 0; i < nn; i++) a[i] = a0[i] + p[0] * d0[i];
    break;
  }
  case 2: {
    const double *d0 = pl->Db[0] + off, *d1 = pl->Db[1] + off;
    for (size_t i = 0; i < nn; i++) a[i] = a0[i] + p[0] * d0[i] + p[1] * d1[i];
    break;
  }
  default: {
    const double *d0 = pl->Db[0] + off, *d1 = pl->Db[1] + off, *d2 = pl->Db[2] + off;
    for (size_t i = 0; i < nn; i++) a[i] = a0[i] + p[0] * d0[i] + p[1] * d1[i] + p[2] * d2[i];
  }
  }
  int st;
  if (sz <= FLAPDYN_SMALL_EIG_MAXN && !pl->general) {
    st = flapdyn_small_eig(sz, a, wr, wi);
    if (st == FLAPDYN_OK)
      for (size_t i = 0; i < sz; i++) /* eigenvalues beyond the double range */
        if (!isfinite(wr[i]) || !isfinite(wi[i])) return FLAPDYN_ENONFINITE;
    if (st != FLAPDYN_ENOCONV) return st;
    /* rebuild and fall back to dgeev */
    w->fallbacks++;
    for (size_t i = 0; i < nn; i++) {
      a[i] = a0[i];
      for (size_t d = 0; d < pl->ndir; d++) a[i] += p[d] * pl->Db[d][off + i];
    }
  } else {
    for (size_t i = 0; i < nn; i++)
      if (!isfinite(a[i])) return FLAPDYN_ENONFINITE;
  }
  lapack_int N = (lapack_int)sz;
  flapdyn_lapack_reset();
  lapack_int info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', N, a, N, wr, wi, NULL, 1, NULL, 1);
  if (flapdyn_lapack_rejected(NULL, NULL) || info < 0) { /* entries beyond LAPACK's scaling */
    flapdyn_lapack_reset();
    return FLAPDYN_EDOM;
  }
  if (info > 0) return FLAPDYN_ENOCONV;
  for (size_t i = 0; i < sz; i++)
    if (!isfinite(wr[i]) || !isfinite(wi[i])) return FLAPDYN_ENONFINITE;
  return FLAPDYN_OK;
}

/* ------------------------------------------------------------ sweep */

#define CHUNK 512

typedef struct shared {
  const plan *pl;
  const flapdyn_sweep_spec *spec;
  double *wr, *wi, *absc;
  atomic_int fallbacks;
  atomic_size_t nfailed;
} shared;

static void point_params(const flapdyn_sweep_spec *s, size_t j, double *p) {
  for (size_t d = s->ndir; d-- > 0;) {
    size_t i = j % s->nval[d];
    j /= s->nval[d];
    p[d] = s->val[d][i];
  }
}

static int point_failed(const flapdyn_sweep_spec *s, size_t j, int st, flapdyn_err *err) {
  double p[FLAPDYN_SWEEP_MAXDIR] = {0, 0, 0};
  point_params(s, j, p);
  if (st == FLAPDYN_ENONFINITE)
    return flapdyn_fail(err, st, "sweep point %zu (p = %g, %g, %g): the matrix is not finite",
                        j + 1, p[0], p[1], p[2]);
  return flapdyn_fail(err, st, "sweep point %zu (p = %g, %g, %g): eigenvalues failed (%s)",
                      j + 1, p[0], p[1], p[2], flapdyn_strerror(st));
}

static int sweep_init(void **local, flapdyn_err *err, void *v) {
  work *w = malloc(sizeof *w);
  if (w == NULL || work_init(w, ((shared *)v)->pl)) {
    free(w);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for sweep workspaces");
  }
  *local = w;
  return FLAPDYN_OK;
}

static void sweep_fini(void *local, void *v) {
  work *w = local;
  atomic_fetch_add(&((shared *)v)->fallbacks, w->fallbacks);
  free(w->a);
  free(w);
}

/* The points j0 .. j0 + cnt - 1 (cnt <= NL) of one group: their sorted
   eigenvalues into sh->wr/wi, their statuses into st (the first failing
   block's code; later blocks of a failed point are not computed).
   Blocks of order 3 and 4 go through flapdyn_eig8 where it runs them in
   lockstep (the lanes past cnt repeat the last point), the others through
   block_eig point by point. */
static void group_eig(shared *sh, work *w, size_t j0, size_t cnt, int *st) {
  const plan *pl = sh->pl;
  const size_t n = pl->n, nd = pl->ndir;
  const int lockstep = !pl->general && flapdyn_eig8_lockstep();
  double p[NL][FLAPDYN_SWEEP_MAXDIR] = {{0}};
  for (size_t l = 0; l < NL; l++) {
    if (l < cnt) point_params(sh->spec, j0 + l, p[l]);
    else memcpy(p[l], p[cnt - 1], sizeof p[l]);
    st[l] = FLAPDYN_OK;
  }
  size_t k = 0;
  for (size_t b = 0; b < pl->nblocks; b++) {
    size_t off = pl->boff[b], sz = pl->bstart[b + 1] - pl->bstart[b], nn = sz * sz;
    if (!lockstep || sz < 3 || sz > 4) {
      for (size_t l = 0; l < cnt; l++)
        if (st[l] == FLAPDYN_OK)
          st[l] = block_eig(pl, w, b, p[l], sh->wr + (j0 + l) * n + k, sh->wi + (j0 + l) * n + k);
      k += sz;
      continue;
    }
    /* A(p) of each lane, summed as block_eig sums it */
    const double *a0 = pl->A0b + off, *d0 = pl->Db[0] + off;
    const double *d1 = nd > 1 ? pl->Db[1] + off : NULL, *d2 = nd > 2 ? pl->Db[2] + off : NULL;
    double *a8 = w->a8;
    for (size_t i = 0; i < nn; i++)
      for (size_t l = 0; l < NL; l++) {
        double x = a0[i] + p[l][0] * d0[i];
        if (d1) x += p[l][1] * d1[i];
        if (d2) x += p[l][2] * d2[i];
        a8[i * NL + l] = x;
      }
    int st8[NL];
    if (flapdyn_eig8(sz, a8, w->wr8, w->wi8, st8) != FLAPDYN_OK)
      for (size_t l = 0; l < NL; l++) st8[l] = FLAPDYN_EINVAL;
    for (size_t l = 0; l < cnt; l++) {
      if (st[l] != FLAPDYN_OK) continue;
      double *wr = sh->wr + (j0 + l) * n + k, *wi = sh->wi + (j0 + l) * n + k;
      if (st8[l] == FLAPDYN_OK) {
        for (size_t i = 0; i < sz; i++) {
          wr[i] = w->wr8[i * NL + l];
          wi[i] = w->wi8[i * NL + l];
          if (!isfinite(wr[i]) || !isfinite(wi[i])) st[l] = FLAPDYN_ENONFINITE;
        }
      } else /* this lane alone, by the scalar path and its dgeev fallback */
        st[l] = block_eig(pl, w, b, p[l], wr, wi);
    }
    k += sz;
  }
  for (size_t l = 0; l < cnt; l++)
    if (st[l] == FLAPDYN_OK) flapdyn_eig_sort(n, sh->wr + (j0 + l) * n, sh->wi + (j0 + l) * n);
}

/* Points [j0, j1) on one thread (flapdyn_par_for's body), in groups of NL. */
static int sweep_chunk(size_t j0, size_t j1, void *local, flapdyn_err *err, void *v) {
  shared *sh = v;
  work *w = local;
  const size_t n = sh->pl->n;
  int gst[NL];
  for (size_t j = j0; j < j1; j++) {
    size_t l = (j - j0) % NL;
    if (l == 0) group_eig(sh, w, j, j1 - j < NL ? j1 - j : NL, gst);
    double *wr = sh->wr + j * n, *wi = sh->wi + j * n;
    int st = gst[l];
    if (sh->spec->point_status) sh->spec->point_status[j] = st;
    if (st && sh->spec->stop_on_error) return point_failed(sh->spec, j, st, err);
    if (st) { /* record and go on: NaN row, counted */
      for (size_t i = 0; i < n; i++) wr[i] = wi[i] = NAN;
      sh->absc[j] = NAN;
      atomic_fetch_add(&sh->nfailed, 1);
      continue;
    }
    sh->absc[j] = wr[n - 1];
  }
  return FLAPDYN_OK;
}

/* Ask for transparent huge pages on a large output before the threads
   write it first: one page fault per 2 MB instead of per 4 kB.  With THP in
   "madvise" mode (Debian's default) the 4 kB faults on the W1 sweep's 11 MB
   of fresh results cost more CPU than its eigenvalues (0.25 vs 0.20 us per
   point).  A hint: the contents are unchanged and a failure is ignored. */
static void advise_huge(void *p, size_t len) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const uintptr_t pg = 4096;
  uintptr_t a = ((uintptr_t)p + pg - 1) & ~(pg - 1), b = ((uintptr_t)p + len) & ~(pg - 1);
  if (len >= ((size_t)4 << 20) && b > a) (void)madvise((void *)a, b - a, MADV_HUGEPAGE);
#else
  (void)p;
  (void)len;
#endif
}

int flapdyn_sweep(const flapdyn_sweep_spec *s, double *wr, double *wi, double *abscissa,
                  flapdyn_sweep_info *info, const flapdyn_progress *progress, flapdyn_err *err) {
  if (s == NULL || wr == NULL || wi == NULL || abscissa == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "NULL sweep argument");
  if (s->n == 0 || s->n > FLAPDYN_SWEEP_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "sweep order is %zu, expected 1..%d", s->n,
                        FLAPDYN_SWEEP_MAXN);
  if (s->ndir < 1 || s->ndir > FLAPDYN_SWEEP_MAXDIR)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "sweep has %zu parameters, expected 1..%d",
                        s->ndir, FLAPDYN_SWEEP_MAXDIR);
  int st = flapdyn_check_finite("A", s->n, s->n, s->A0, err);
  if (st) return st;
  size_t npts = 1;
  for (size_t d = 0; d < s->ndir; d++) {
    if (s->D[d] == NULL || s->val[d] == NULL || s->nval[d] == 0)
      return flapdyn_fail(err, FLAPDYN_EINVAL, "sweep parameter %zu has no values", d + 1);
    char what[32];
    snprintf(what, sizeof what, "D%zu", d + 1);
    if ((st = flapdyn_check_finite(what, s->n, s->n, s->D[d], err))) return st;
    snprintf(what, sizeof what, "values%zu", d + 1);
    if ((st = flapdyn_check_finite(what, 1, s->nval[d], s->val[d], err))) return st;
    if (npts > ((size_t)1 << 40) / s->nval[d])
      return flapdyn_fail(err, FLAPDYN_EINVAL, "sweep has too many points");
    npts *= s->nval[d];
  }
  plan pl;
  if ((st = plan_make(&pl, s->n, s->A0, s->ndir, s->D, s->general, err))) return st;

  shared sh;
  sh.pl = &pl;
  sh.spec = s;
  sh.wr = wr;
  sh.wi = wi;
  sh.absc = abscissa;
  atomic_init(&sh.fallbacks, 0);
  atomic_init(&sh.nfailed, 0);
  advise_huge(wr, sizeof(double) * npts * s->n);
  advise_huge(wi, sizeof(double) * npts * s->n);
  advise_huge(abscissa, sizeof(double) * npts);
  flapdyn_par_spec ps = {npts, CHUNK, s->threads, sweep_init, sweep_chunk, sweep_fini, &sh,
                         progress};
  int nth = 0;
  st = flapdyn_par_for(&ps, &nth, err);
  if (info) {
    info->npoints = npts;
    info->nblocks = pl.nblocks;
    info->largest_block = pl.largest;
    info->threads_used = nth;
    info->fallbacks = atomic_load(&sh.fallbacks);
    info->failed = atomic_load(&sh.nfailed);
  }
  plan_free(&pl);
  return st;
}

/* ------------------------------------------------------------ transitions */

typedef struct tr_ctx {
  const plan *pl;
  work *w;
  size_t block;      /* block to analyse (discriminant); (size_t)-1: whole */
  int nreal_a;       /* number of real eigenvalues at the bracket's left end */
  double zero;       /* abscissa zero tolerance */
  int status;
  double wr[FLAPDYN_SWEEP_MAXN], wi[FLAPDYN_SWEEP_MAXN];
} tr_ctx;

static int block_nreal(tr_ctx *c, double p, size_t b, size_t *sz) {
  *sz = c->pl->bstart[b + 1] - c->pl->bstart[b];
  int st = block_eig(c->pl, c->w, b, &p, c->wr, c->wi);
  if (st) {
    c->status = st;
    return -1;
  }
  /* An eigenvalue within sqrt(eps) times the block's spectral radius of
     zero is rounding noise of a repeated zero eigenvalue (e.g. the kinematic
     zeros of the attitude model, which the gain may not touch), not an
     oscillatory pair: it is taken as real, or every grid point would flip
     the count of real eigenvalues. */
  double rho = 0;
  for (size_t i = 0; i < *sz; i++) {
    double a = hypot(c->wr[i], c->wi[i]);
    if (a > rho) rho = a;
  }
  int nr = 0;
  for (size_t i = 0; i < *sz; i++) {
    if (hypot(c->wr[i], c->wi[i]) <= 1.5e-8 * rho) c->wi[i] = 0;
    nr += c->wi[i] == 0;
  }
  return nr;
}

/* Continuous signed discriminant of block c->block at p: positive with the
   bracket's left-end count of real eigenvalues (min squared gap of adjacent
   real eigenvalues), negative otherwise (-(2 min |im|)^2). */
static double disc_fn(double p, void *v) {
  tr_ctx *c = v;
  size_t sz;
  int nr = block_nreal(c, p, c->block, &sz);
  if (nr < 0) return GSL_NAN;
  if (nr == c->nreal_a) {
    double r[FLAPDYN_SWEEP_MAXN];
    size_t k = 0;
    for (size_t i = 0; i < sz; i++)
      if (c->wi[i] == 0) r[k++] = c->wr[i];
    double zero[FLAPDYN_SWEEP_MAXN] = {0};
    flapdyn_eig_sort(k, r, zero);
    double g = HUGE_VAL;
    for (size_t i = 1; i < k; i++) {
      double d = r[i] - r[i - 1];
      if (d * d < g) g = d * d;
    }
    return g == HUGE_VAL ? 1.0 : g;
  }
  double g = HUGE_VAL;
  for (size_t i = 0; i < sz; i++)
    if (c->wi[i] != 0) {
      double d = 4 * c->wi[i] * c->wi[i];
      if (d < g) g = d;
    }
  return g == HUGE_VAL ? -1.0 : -g;
}

static double block_absc_fn(double p, void *v) {
  tr_ctx *c = v;
  size_t sz;
  if (block_nreal(c, p, c->block, &sz) < 0) return GSL_NAN;
  double m = -HUGE_VAL;
  for (size_t i = 0; i < sz; i++)
    if (c->wr[i] > m) m = c->wr[i];
  return m;
}

static int brent(double (*f)(double, void *), tr_ctx *c, double lo, double hi, double *root) {
  gsl_function F = {f, c};
  flapdyn_gsl_init();
  gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
  if (s == NULL) return FLAPDYN_ENOMEM;
  if (lo > hi) {
    double t = lo;
    lo = hi;
    hi = t;
  }
  int st = gsl_root_fsolver_set(s, &F, lo, hi);
  double r = 0.5 * (lo + hi);
  for (int it = 0; st == GSL_SUCCESS && it < 200; it++) {
    st = gsl_root_fsolver_iterate(s);
    if (st != GSL_SUCCESS || c->status) break;
    r = gsl_root_fsolver_root(s);
    double a = gsl_root_fsolver_x_lower(s), b = gsl_root_fsolver_x_upper(s);
    if (gsl_root_test_interval(a, b, 1e-300, 1e-14) == GSL_SUCCESS) break;
  }
  gsl_root_fsolver_free(s);
  if (c->status) return c->status;
  if (st != GSL_SUCCESS) return FLAPDYN_ENOCONV;
  *root = r;
  return FLAPDYN_OK;
}

int flapdyn_transitions(size_t n, const double *A0, const double *D, size_t nval,
                        const double *val, double zero_tol, flapdyn_transition *out,
                        size_t maxout, size_t *nout, flapdyn_err *err) {
  if (nout) *nout = 0;
  if (A0 == NULL || D == NULL || val == NULL || nout == NULL || (out == NULL && maxout))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "NULL transitions argument");
  if (n == 0 || n > FLAPDYN_SWEEP_MAXN)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "order is %zu, expected 1..%d", n,
                        FLAPDYN_SWEEP_MAXN);
  if (nval < 2) return flapdyn_fail(err, FLAPDYN_EINVAL, "grid has %zu points, expected >= 2", nval);
  if (!(zero_tol >= 0) || !isfinite(zero_tol))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "zero tolerance is %g, expected >= 0", zero_tol);
  int st;
  if ((st = flapdyn_check_finite("A", n, n, A0, err))) return st;
  if ((st = flapdyn_check_finite("D", n, n, D, err))) return st;
  if ((st = flapdyn_check_finite("values", 1, nval, val, err))) return st;
  for (size_t i = 1; i < nval; i++)
    if ((val[i] - val[i - 1]) * (val[1] - val[0]) <= 0)
      return flapdyn_fail(err, FLAPDYN_EINVAL, "grid value %zu (%g) is not strictly monotone",
                          i + 1, val[i]);
  const double *Dp[1] = {D};
  plan pl;
  if ((st = plan_make(&pl, n, A0, 1, Dp, 0, err))) return st;
  work w;
  if (work_init(&w, &pl)) {
    plan_free(&pl);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for transitions");
  }
  /* scale for the abscissa zero test */
  double nA = 0;
  for (size_t i = 0; i < n * n; i++) nA += A0[i] * A0[i];
  double scale = sqrt(nA);
  for (size_t i = 0; i < nval; i++) {
    double nd = 0;
    for (size_t k = 0; k < n * n; k++) nd += (A0[k] + val[i] * D[k]) * (A0[k] + val[i] * D[k]);
    if (sqrt(nd) > scale) scale = sqrt(nd);
  }
  double ztol = zero_tol * (scale > 1 ? scale : 1);

  tr_ctx c;
  c.pl = &pl;
  c.w = &w;
  c.zero = ztol;
  c.status = 0;
  size_t nb = pl.nblocks;
  int *nr_prev = malloc(sizeof(int) * 4 * (nb + 1));
  int *nr_cur = nr_prev ? nr_prev + (nb + 1) : NULL;
  int *sg_prev = nr_prev ? nr_prev + 2 * (nb + 1) : NULL, *sg_cur = nr_prev ? nr_prev + 3 * (nb + 1) : NULL;
  if (!nr_prev) {
    free(w.a);
    plan_free(&pl);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for transitions");
  }
  size_t k = 0;
  for (size_t b = 0; b < nb; b++) sg_prev[b] = 0;
  for (size_t i = 0; i < nval && st == FLAPDYN_OK; i++) {
    if ((i & 63) == 0 && flapdyn_interrupted()) {
      st = FLAPDYN_EINTR;
      break;
    }
    size_t sz;
    for (size_t b = 0; b < nb; b++) {
      nr_cur[b] = block_nreal(&c, val[i], b, &sz);
      if (nr_cur[b] < 0) break;
    }
    if (c.status) {
      st = c.status;
      break;
    }
    for (size_t b = 0; b < nb; b++) {
      c.block = b;
      double a = block_absc_fn(val[i], &c);
      if (c.status) break;
      sg_cur[b] = a > ztol ? 1 : (a < -ztol ? -1 : 0);
    }
    if (c.status) {
      st = c.status;
      break;
    }
    if (i > 0) {
      for (size_t b = 0; b < nb && st == FLAPDYN_OK; b++) {
        if (nr_cur[b] != nr_prev[b]) {
          c.block = b;
          c.nreal_a = nr_prev[b];
          double root;
          st = brent(disc_fn, &c, val[i - 1], val[i], &root);
          if (st) break;
          if (k < maxout) {
            out[k].kind = nr_cur[b] < nr_prev[b] ? FLAPDYN_TR_OSCILLATORY : FLAPDYN_TR_REAL;
            out[k].p = root;
            out[k].block = b;
            /* the double root: mean of the closest real pair / pair at root */
            block_nreal(&c, root, b, &sz);
            double best = HUGE_VAL, re = 0;
            for (size_t x = 0; x < sz; x++)
              for (size_t y = x + 1; y < sz; y++) {
                if (c.wi[x] != -c.wi[y]) continue;
                double d = hypot(c.wr[x] - c.wr[y], c.wi[x] - c.wi[y]);
                if (d < best) {
                  best = d;
                  re = 0.5 * (c.wr[x] + c.wr[y]);
                }
              }
            out[k].re = re;
            out[k].im = 0;
          }
          k++;
        }
        if (sg_cur[b] != 0 && sg_prev[b] != 0 && sg_cur[b] != sg_prev[b]) {
          c.block = b;
          double root;
          st = brent(block_absc_fn, &c, val[i - 1], val[i], &root);
          if (st) break;
          if (k < maxout) {
            out[k].kind = sg_cur[b] > 0 ? FLAPDYN_TR_UNSTABLE : FLAPDYN_TR_STABLE;
            out[k].p = root;
            out[k].block = b;
            block_nreal(&c, root, b, &sz);
            size_t imax = 0;
            for (size_t x = 1; x < sz; x++)
              if (c.wr[x] > c.wr[imax]) imax = x;
            out[k].re = c.wr[imax];
            out[k].im = fabs(c.wi[imax]);
          }
          k++;
        }
      }
      if (st) break;
    }
    for (size_t b = 0; b < nb; b++)
      if (sg_cur[b] != 0) sg_prev[b] = sg_cur[b];
    memcpy(nr_prev, nr_cur, sizeof(int) * nb);
  }
  free(nr_prev);
  free(w.a);
  plan_free(&pl);
  if (st == FLAPDYN_EINTR) return flapdyn_fail(err, st, "interrupted!");
  if (st) return flapdyn_fail(err, st, "transitions: root finding failed (%s)", flapdyn_strerror(st));
  *nout = k;
  return FLAPDYN_OK;
}
