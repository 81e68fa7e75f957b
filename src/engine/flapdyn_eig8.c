/* flapdyn_eig8.c -- eigenvalues of 8 small matrices in lockstep (see
   flapdyn_eig8.h).  Built with -fno-math-errno (the Makefile: the lane
   square roots become one vector instruction) and contracted multiply-adds.

   Each matrix element is a GCC vector of the 8 lanes (one AVX-512
   register; the 4 x 4 is 16 of them).  Data-dependent choices of the scalar algorithm become per-lane
   masks (selects), loops whose trip count depends on the data run while any
   lane needs them; the eigenvalue extraction at a deflation is scalar, lane
   by lane. */
#include "flapdyn_eig8.h"

#pragma GCC optimize("fp-contract=fast")
/* the vector helpers below take and return 64-byte vectors; they are all
   inlined, so no call crosses the ABI that -Wpsabi warns about */
#pragma GCC diagnostic ignored "-Wpsabi"

#include <float.h>
#include <math.h>
#include <string.h>
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#endif

#include "flapdyn_eig.h"

/* The kernel is built for AVX-512 only and chosen at run time: there a
   vector comparison is one instruction into a mask register.  Without it
   GCC 12 splits the 8-lane comparisons into scalar ones, and the kernel was
   1.4x slower than flapdyn_small_eig (AVX2) resp. 1.6x (SSE2), so other
   machines take the scalar path lane by lane. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
#define EIG8_KERNEL 1
#define EIG8_TARGET __attribute__((target("avx512f")))
static int eig8_cpu_ok(void) {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f");
}
#elif defined(__AVX512F__) && defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define EIG8_KERNEL 1
#define EIG8_TARGET
static int eig8_cpu_ok(void) { return 1; }
#else
#define EIG8_KERNEL 0
#endif

#define NL FLAPDYN_EIG8_LANES
#define MAXN FLAPDYN_SMALL_EIG_MAXN

#define AI __attribute__((always_inline))
#if defined(__GNUC__) && !defined(__clang__)
#define UNROLL _Pragma("GCC unroll 12")
#else
#define UNROLL
#endif

typedef double vd __attribute__((vector_size(NL * sizeof(double))));
typedef long long vm __attribute__((vector_size(NL * sizeof(double))));

static inline AI vd vabs(vd x) {
  const vm mag = (vm){0} + 0x7fffffffffffffffLL;
  return (vd)((vm)x & mag);
}
static inline AI vd vsqrt(vd x) {
  vd r = x; /* every lane set below */
  UNROLL for (int l = 0; l < NL; l++) r[l] = sqrt(x[l]);
  return r;
}

static inline AI vd splat(double x) { return (vd){0} + x; }

#if EIG8_KERNEL
/* everything from here to the instances is AVX-512 code */
#pragma GCC push_options
#pragma GCC target("avx512f")

/* Lane masks live in mask registers: comparisons into them, selects by
   masked blends (vector masks and an OR over the lanes for any() were a
   quarter of the kernel's time). */
typedef __mmask8 km;
#define KALL ((km)0xff)
static inline AI km LT(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
static inline AI km LE(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
static inline AI km GT(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
static inline AI km GE(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_GE_OQ); }
static inline AI km EQ(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_EQ_OQ); }
static inline AI km NE(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_NEQ_UQ); }
static inline AI km KN(km m) { return (km)~m; }
static inline AI int lane(km m, int l) { return (m >> l) & 1; }
static inline AI vd sk(km m, vd a, vd b) { return _mm512_mask_blend_pd(m, b, a); }
/* |a| with the sign of b (b >= 0: +) */
static inline AI vd vsignk(vd a, vd b) { return sk(GE(b, splat(0)), vabs(a), -vabs(a)); }

#define H(i, j) h[(i) * n + (j)]

/* balanc of EISPACK, as flapdyn_eig.c's balance: powers of 2, so every lane
   gets the same scaling as the scalar code. */
static inline AI void balance8(const int n, vd *h) {
  for (int sweep = 0; sweep < 100; sweep++) {
    km changed = 0;
    UNROLL for (int i = 0; i < n; i++) {
      vd c = splat(0), r = splat(0);
      UNROLL for (int j = 0; j < n; j++)
        if (j != i) {
          c += vabs(H(j, i));
          r += vabs(H(i, j));
        }
      km ok = NE(c, splat(0)) & NE(r, splat(0)) & LE(vabs(c + r), splat(DBL_MAX));
      if (!ok) continue;
      vd g = r / 2, f = splat(1), s = c + r;
      km mk = ok & LT(c, g);
      while (mk) {
        f = sk(mk, f * 2, f);
        c = sk(mk, c * 4, c);
        mk &= LT(c, g);
      }
      g = r * 2;
      mk = ok & GT(c, g);
      while (mk) {
        f = sk(mk, f / 2, f);
        c = sk(mk, c / 4, c);
        mk &= GT(c, g);
      }
      vd finv = 1 / f; /* a power of 2: (c + r) * finv is (c + r) / f exactly */
      km sc = ok & LT((c + r) * finv, 0.95 * s);
      if (!sc) continue;
      changed |= sc;
      vd gi = sk(sc, finv, splat(1)), fj = sk(sc, f, splat(1));
      UNROLL for (int j = 0; j < n; j++) H(i, j) *= gi;
      UNROLL for (int j = 0; j < n; j++) H(j, i) *= fj;
    }
    if (!changed) break;
  }
}

/* Householder reduction to upper Hessenberg form, as flapdyn_eig.c's. */
static inline AI void hessenberg8(const int n, vd *h) {
  vd v[MAXN];
  UNROLL for (int k = 0; k + 2 < n; k++) {
    vd scale = splat(0);
    UNROLL for (int i = k + 1; i < n; i++) scale += vabs(H(i, k));
    km zero = EQ(scale, splat(0)); /* nothing to do in this lane */
    if (zero == KALL) continue;
    vd sc = sk(zero, splat(1), scale), hh = splat(0), rsc = 1 / sc;
    UNROLL for (int i = k + 1; i < n; i++) {
      v[i] = H(i, k) * rsc;
      hh += v[i] * v[i];
    }
    vd sq = vsqrt(hh);
    vd g = sk(GE(v[k + 1], splat(0)), -sq, sq);
    hh -= v[k + 1] * g;
    v[k + 1] -= g;
    vd rh = 1 / sk(zero, splat(1), hh);
    UNROLL for (int j = k; j < n; j++) {
      vd f = splat(0);
      UNROLL for (int i = k + 1; i < n; i++) f += v[i] * H(i, j);
      f *= rh;
      UNROLL for (int i = k + 1; i < n; i++) H(i, j) -= f * v[i];
    }
    UNROLL for (int i = 0; i < n; i++) {
      vd f = splat(0);
      UNROLL for (int j = k + 1; j < n; j++) f += v[j] * H(i, j);
      f *= rh;
      UNROLL for (int j = k + 1; j < n; j++) H(i, j) -= f * v[j];
    }
    H(k + 1, k) = sk(zero, H(k + 1, k), sc * g);
    UNROLL for (int i = k + 2; i < n; i++) H(i, k) = splat(0);
  }
}

static double sign1(double a, double b) { return b >= 0 ? fabs(a) : -fabs(a); }

/* Lane l's deflation test of hqr: the largest l in 1..nn with a negligible
   subdiagonal (set to 0), or 0. */
static inline AI int lane_split(const int n, vd *h, int lane, int nn, double anorm) {
  for (int l = nn; l >= 1; l--) {
    double s = fabs(H(l - 1, l - 1)[lane]) + fabs(H(l, l)[lane]);
    if (s == 0.0) s = anorm;
    if (fabs(H(l, l - 1)[lane]) <= DBL_EPSILON * 0.5 * s) {
      H(l, l - 1)[lane] = 0.0;
      return l;
    }
  }
  return 0;
}

/* hqr on the 8 Hessenberg matrices in h.  wr/wi as flapdyn_eig8; st per
   lane (lanes with st != OK on entry are skipped). */
static inline AI void hqr8(const int n, vd *h, double *wr, double *wi, int *st) {
  vd anorm = splat(0);
  UNROLL for (int i = 0; i < n; i++)
    UNROLL for (int j = i > 0 ? i - 1 : 0; j < n; j++) anorm += vabs(H(i, j));
  km run = 0;
  for (int l = 0; l < NL; l++) {
    if (st[l] == FLAPDYN_OK && !(anorm[l] <= DBL_MAX)) st[l] = FLAPDYN_ENONFINITE;
    if (st[l] == FLAPDYN_OK) run |= (km)(1u << l);
  }
  vd nnv = splat(n - 1), itsv = splat(0), tv = splat(0), lv = splat(0);
  /* each round deflates or takes a QR step in every running lane; a lane
     takes at most 30 steps per eigenvalue */
  for (int round = 0; round < 32 * n + 8 && run; round++) {
    /* the split point l of every lane */
    lv = splat(0);
    UNROLL for (int l = 1; l < n; l++) {
      vd s = vabs(H(l - 1, l - 1)) + vabs(H(l, l));
      s = sk(EQ(s, splat(0)), anorm, s);
      km sm = LE(vabs(H(l, l - 1)), DBL_EPSILON * 0.5 * s) & LE(splat(l), nnv);
      lv = sk(sm, splat(l), lv);
    }
    UNROLL for (int l = 1; l < n; l++) H(l, l - 1) = sk(run & EQ(lv, splat(l)), splat(0), H(l, l - 1));
    /* deflations, lane by lane, until the lane needs a QR step or is done */
    km defl = run & GE(lv, nnv - 1);
    if (defl) {
      for (int ln = 0; ln < NL; ln++) {
        if (!lane(defl, ln)) continue;
        int nn = (int)nnv[ln], l = (int)lv[ln];
        double t = tv[ln];
        while (nn >= 0 && l >= nn - 1) {
          double x = H(nn, nn)[ln];
          if (l == nn) {
            wr[nn * NL + ln] = x + t;
            wi[nn * NL + ln] = 0.0;
            nn--;
          } else {
            double y = H(nn - 1, nn - 1)[ln], w = H(nn, nn - 1)[ln] * H(nn - 1, nn)[ln];
            double p = 0.5 * (y - x), q = p * p + w, z = sqrt(fabs(q));
            x += t;
            if (q >= 0.0) {
              z = p + sign1(z, p);
              wr[(nn - 1) * NL + ln] = wr[nn * NL + ln] = x + z;
              if (z != 0) wr[nn * NL + ln] = x - w / z;
              wi[(nn - 1) * NL + ln] = wi[nn * NL + ln] = 0.0;
            } else {
              wr[(nn - 1) * NL + ln] = wr[nn * NL + ln] = x + p;
              wi[(nn - 1) * NL + ln] = z;
              wi[nn * NL + ln] = -z;
            }
            nn -= 2;
          }
          if (nn >= 0) l = lane_split(n, h, ln, nn, anorm[ln]);
        }
        nnv[ln] = nn;
        lv[ln] = l;
        itsv[ln] = 0;
        if (nn < 0) run &= (km)~(1u << ln);
      }
    }
    km qr = run;
    km fail = qr & EQ(itsv, splat(30));
    if (fail) {
      for (int ln = 0; ln < NL; ln++)
        if (lane(fail, ln)) st[ln] = FLAPDYN_ENOCONV;
      run &= KN(fail);
      qr &= KN(fail);
    }
    if (!qr) continue;
    /* shifts from the trailing 2 x 2 of each lane's window (nn >= 2 here) */
    vd x = splat(0), y = splat(0), w = splat(0), es = splat(0);
    UNROLL for (int i = 2; i < n; i++) {
      km at = EQ(nnv, splat(i));
      x = sk(at, H(i, i), x);
      y = sk(at, H(i - 1, i - 1), y);
      w = sk(at, H(i, i - 1) * H(i - 1, i), w);
    }
    km ex = qr & (EQ(itsv, splat(10)) | EQ(itsv, splat(20)));
    if (ex) { /* exceptional shift */
      tv = sk(ex, tv + x, tv);
      UNROLL for (int i = 0; i < n; i++) H(i, i) = sk(ex & LE(splat(i), nnv), H(i, i) - x, H(i, i));
      UNROLL for (int i = 2; i < n; i++)
        es = sk(EQ(nnv, splat(i)), vabs(H(i, i - 1)) + vabs(H(i - 1, i - 2)), es);
      x = sk(ex, 0.75 * es, x);
      y = sk(ex, 0.75 * es, y);
      w = sk(ex, -0.4375 * es * es, w);
    }
    itsv = sk(qr, itsv + 1, itsv);
    /* the start m of the sweep: two consecutive small subdiagonals */
    vd mv = lv, pm = splat(0), qm = splat(0), rm = splat(0);
    km found = KN(qr);
    UNROLL for (int m = n - 3; m >= 0; m--) {
      km cand = KN(found) & LE(splat(m), nnv - 2) & GE(splat(m), lv);
      if (!cand) continue;
      vd z = H(m, m), r = x - z, s = y - z;
      vd p = (r * s - w) / H(m + 1, m) + H(m, m + 1);
      vd q = H(m + 1, m + 1) - z - r - s;
      r = H(m + 2, m + 1);
      s = 1 / (vabs(p) + vabs(q) + vabs(r));
      p *= s;
      q *= s;
      r *= s;
      km take = EQ(lv, splat(m));
      if (m >= 1) {
        vd u = vabs(H(m, m - 1)) * (vabs(q) + vabs(r));
        vd v = vabs(p) * (vabs(H(m - 1, m - 1)) + vabs(z) + vabs(H(m + 1, m + 1)));
        take |= LE(u, DBL_EPSILON * 0.5 * v);
      }
      take &= cand;
      pm = sk(take, p, pm);
      qm = sk(take, q, qm);
      rm = sk(take, r, rm);
      mv = sk(take, splat(m), mv);
      found |= take;
    }
    /* below the subdiagonal: zeros (stale bulge entries of the last step) */
    UNROLL for (int i = 2; i < n; i++) UNROLL for (int j = 0; j + 1 < i; j++) H(i, j) = splat(0);
    /* the double-shift sweep, reflectors k = m .. nn-1 of each lane, on
       whole rows and columns */
    UNROLL for (int k = 0; k + 1 < n; k++) {
      km act = qr & GE(splat(k), mv) & LE(splat(k), nnv - 1);
      if (!act) continue;
      km ism = EQ(mv, splat(k)), last = EQ(nnv - 1, splat(k));
      vd p, q, r, xs = splat(0);
      if (k == 0) {
        p = pm;
        q = qm;
        r = rm;
      } else {
        p = sk(ism, pm, H(k, k - 1));
        q = sk(ism, qm, H(k + 1, k - 1));
        r = k + 2 < n ? sk(ism, rm, sk(last, splat(0), H(k + 2, k - 1))) : splat(0);
        xs = vabs(p) + vabs(q) + vabs(r);
        vd d = 1 / sk(KN(ism) & NE(xs, splat(0)), xs, splat(1));
        p *= d;
        q *= d;
        r *= d;
      }
      vd s = vsignk(vsqrt(p * p + q * q + r * r), p);
      act &= NE(s, splat(0));
      if (k >= 1) {
        vd hk = H(k, k - 1);
        hk = sk(act & ism & NE(lv, mv), -hk, hk);
        H(k, k - 1) = sk(act & KN(ism), -s * xs, hk);
      }
      p += s;
      /* reciprocals (three divisions instead of eight; LAPACK's dlarfg
         scales by reciprocals too) */
      vd s1 = 1 / sk(act, s, splat(1)), p1 = 1 / sk(act, p, splat(1));
      vd xx = sk(act, p * s1, splat(0)), yy = sk(act, q * s1, splat(0));
      vd zz = sk(act, r * s1, splat(0));
      vd qq = sk(act, q * p1, splat(0)), rr = sk(act, r * p1, splat(0));
      UNROLL for (int j = k; j < n; j++) {
        vd pj = H(k, j) + qq * H(k + 1, j);
        if (k + 2 < n) {
          pj += rr * H(k + 2, j);
          H(k + 2, j) -= pj * zz;
        }
        H(k + 1, j) -= pj * yy;
        H(k, j) -= pj * xx;
      }
      const int imax = k + 3 < n ? k + 3 : n - 1;
      UNROLL for (int i = 0; i <= imax; i++) {
        vd pi = xx * H(i, k) + yy * H(i, k + 1);
        if (k + 2 < n) {
          pi += zz * H(i, k + 2);
          H(i, k + 2) -= pi * rr;
        }
        H(i, k + 1) -= pi * qq;
        H(i, k) -= pi;
      }
    }
  }
  for (int l = 0; l < NL; l++)
    if (lane(run, l)) st[l] = FLAPDYN_ENOCONV; /* the round limit (not reached by hqr's own) */
}

static inline AI void eig8_body(const int n, vd *h, const double *a, double *wr, double *wi,
                                int *st) {
  km bad = 0;
  for (int i = 0; i < n * n; i++) {
    memcpy(&h[i], a + (size_t)i * NL, sizeof h[i]);
    bad |= KN(LE(vabs(h[i]), splat(DBL_MAX)));
  }
  if (bad)
    for (int i = 0; i < n * n; i++) h[i] = sk(bad, splat(0), h[i]);
  for (int l = 0; l < NL; l++) st[l] = lane(bad, l) ? FLAPDYN_ENONFINITE : FLAPDYN_OK;
  balance8(n, h);
  hessenberg8(n, h);
  hqr8(n, h, wr, wi, st);
}

/* one instance per order, so that every loop unrolls with constant bounds
   (the orders of the models' blocks) */
#define EIG8_INSTANCE(N)                                                         \
  EIG8_TARGET static void eig8_##N(const double *a, double *wr, double *wi, int *st) { \
    vd h[N * N] = {{0}}; /* (set in full below; GCC's analyzer cannot see that) */ \
    eig8_body(N, h, a, wr, wi, st);                                              \
  }
EIG8_INSTANCE(3)
EIG8_INSTANCE(4)

#pragma GCC pop_options
#endif /* EIG8_KERNEL */

int flapdyn_eig8_lockstep(void) {
#if EIG8_KERNEL
  return eig8_cpu_ok();
#else
  return 0;
#endif
}

int flapdyn_eig8(size_t n, const double *a, double *wr, double *wi, int *st) {
  if (n == 0 || n > MAXN || a == NULL || wr == NULL || wi == NULL || st == NULL)
    return FLAPDYN_EINVAL;
#if EIG8_KERNEL
  if (n == 3 && eig8_cpu_ok()) {
    eig8_3(a, wr, wi, st);
    return FLAPDYN_OK;
  }
  if (n == 4 && eig8_cpu_ok()) {
    eig8_4(a, wr, wi, st);
    return FLAPDYN_OK;
  }
#endif
  { /* 1, 2 (closed forms), 5.., or no AVX-512: the scalar path, lane by lane */
    for (int l = 0; l < NL; l++) {
      double m[MAXN * MAXN], r[MAXN], im[MAXN];
      for (size_t i = 0; i < n * n; i++) m[i] = a[i * NL + l];
      st[l] = flapdyn_small_eig(n, m, r, im);
      for (size_t k = 0; k < n; k++) {
        wr[k * NL + l] = r[k];
        wi[k * NL + l] = im[k];
      }
    }
    return FLAPDYN_OK;
  }
}
