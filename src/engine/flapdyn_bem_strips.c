/* flapdyn_bem_strips.c -- the vectorised strip loops of the blade-element
   model (see flapdyn_bem_strips.h, flapdyn_bem.c). */
#include "flapdyn_bem_strips.h"


#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define NL FLAPDYN_BEM_NL


/* fdlibm's atan kernel on |u| <= 7/16 */
static inline __attribute__((always_inline)) double atan_k(double u) {
  double z = u * u, w = z * z;
  double s1 = z * (3.33333333333329318027e-01 +
                   w * (1.42857142725034663711e-01 +
                        w * (9.09088713343650656196e-02 +
                             w * (6.66107313738753120669e-02 +
                                  w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))));
  double s2 = w * (-1.99999999998764832476e-01 +
                   w * (-1.11111104054623557880e-01 +
                        w * (-7.69187620504482999495e-02 +
                             w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))));
  return u - u * (s1 + s2);
}

/* atan2(y, x) for y, x >= 0, not both 0, without branches (about 1 ulp) */
static inline __attribute__((always_inline)) double atan2_pos(double y, double x) {
  double mx = x > y ? x : y, mn = x > y ? y : x;
  /* t = mn / mx in [0, 1]; above tan(pi/8) reduce by pi/4: u = (t - 1) / (t + 1)
     = (mn - mx) / (mn + mx), so one division either way */
  double big = mn > 0.41421356237309503 * mx ? 1.0 : 0.0;
  double num = big > 0 ? mn - mx : mn, den = big > 0 ? mn + mx : mx;
  double u = num / (den > 0 ? den : 1.0); /* mn = 0 when mx = 0 */
  double a = atan_k(u), ab = 7.85398163397448278999e-01 + (a + 3.06161699786838301793e-17);
  a = big > 0 ? ab : a;
  double ac = (1.57079632679489655800e+00 - a) + 6.12323399573676603587e-17;
  return y > x ? ac : a;
}



/* flapdyn_bem_strips_geom with frozen modes (see the header): atan2(Y, X)
   continued past X = 0 (pi - a) and Y = 0 (-a), both smooth there */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("avx512f", "arch=x86-64-v3", "default")))
#endif
static void geom_frozen(flapdyn_bem_lanes *restrict z) {
  const double *restrict sxm = z->mode, *restrict sym = z->mode + NL;
  for (int w = 0; w < 2; w++) {
    const double At = z->At[w], An = z->An[w], Bt = z->Bt[w], Bn = z->Bn[w], ca = z->ca[w],
                 ssg = z->ssg[w], sg = z->sg[w];
    for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
      int l = w * FLAPDYN_BEM_STRIPS + k;
      double at = At + z->r[l] * Bt, an = An + z->r[l] * Bn;
      double U2 = at * at + an * an;
      double sx = sxm[l], sy = sym[l];
      double X = sx * sg * (at * ca + an * ssg); /* sx x' */
      double Y = sy * sg * (an * ca - at * ssg); /* sy y' */
      z->at[l] = at;
      z->an[l] = an;
      z->qU[l] = z->q[l] * sqrt(U2);
      double a = atan2_pos(fabs(Y), fabs(X));
      a = X < 0 ? M_PI - a : a;
      z->al[l] = Y < 0 ? -a : a;
      z->sig[l] = sx * sy;
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("avx512f", "arch=x86-64-v3", "default")))
#endif
void flapdyn_bem_strips_geom(flapdyn_bem_lanes *restrict z) {
  if (z->mode != NULL) {
    geom_frozen(z);
    return;
  }
  for (int w = 0; w < 2; w++) {
    const double At = z->At[w], An = z->An[w], Bt = z->Bt[w], Bn = z->Bn[w], ca = z->ca[w],
                 ssg = z->ssg[w], side = z->side[w];
    for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
      int l = w * FLAPDYN_BEM_STRIPS + k;
      double at = At + z->r[l] * Bt, an = An + z->r[l] * Bn;
      double U2 = at * at + an * an;
      double y = an * ca - at * ssg; /* W . normal */
      double x = at * ca + an * ssg; /* W . chord */
      z->at[l] = at;
      z->an[l] = an;
      z->qU[l] = z->q[l] * sqrt(U2); /* a strip in still air (U = 0) carries nothing */
      z->al[l] = atan2_pos(fabs(y), fabs(x));
      /* lift to the side of the normal force: sigma = sign(x sign(y)), side if 0 */
      double xs = y >= 0 ? x : -x;
      double sg1 = xs < 0 ? -1.0 : side;
      z->sig[l] = xs > 0 ? 1.0 : sg1;
    }
  }
}

void flapdyn_bem_strips_switches(const flapdyn_bem_lanes *restrict z, double *restrict g) {
  for (int w = 0; w < 2; w++) {
    const double At = z->At[w], An = z->An[w], Bt = z->Bt[w], Bn = z->Bn[w], ca = z->ca[w],
                 ssg = z->ssg[w], sg = z->sg[w];
    for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
      int l = w * FLAPDYN_BEM_STRIPS + k;
      double at = At + z->r[l] * Bt, an = An + z->r[l] * Bn;
      g[l] = sg * (at * ca + an * ssg);
      g[NL + l] = sg * (an * ca - at * ssg);
    }
  }
}

/* 4 lanes of doubles (GCC vector extension: AVX2 registers, SSE2 pairs in
   the default clone); the Clenshaw recurrences of both curves run in
   registers, 8 lanes at a time (4 independent chains).  The clones:
   x86-64-v3 = AVX2 with FMA. */
typedef double v4d __attribute__((vector_size(4 * sizeof(double))));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
static void cheb4(const double *restrict ccl, const double *restrict ccd,
                  flapdyn_bem_lanes *restrict z) {
  _Static_assert(NL % 8 == 0, "the recurrences run on pairs of groups of 4 lanes");
  const v4d zero = {0, 0, 0, 0};
  for (int g = 0; g < NL; g += 8) { /* 8 accumulators: fits 16 registers */
    v4d x0, x1;
    memcpy(&x0, z->al + g, sizeof x0);
    memcpy(&x1, z->al + g + 4, sizeof x1);
    x0 = 2 * (x0 * (4 / M_PI) - 1);
    x1 = 2 * (x1 * (4 / M_PI) - 1);
    /* a: C_L's b_{j+1}, b: its b_{j+2}; c, d the same for C_D */
    v4d a0 = zero, a1 = zero, b0 = zero, b1 = zero, c0 = zero, c1 = zero, d0 = zero, d1 = zero;
    for (int j = FLAPDYN_BEM_NCHEB - 1; j >= 1; j--) {
      double cj = ccl[j], dj = ccd[j];
      /* x a + (c_j - b): the subtraction waits only for b, the previous
         step's a, so one FMA per step is on the chain (not FMA + add) */
      v4d na0 = x0 * a0 + (cj - b0), na1 = x1 * a1 + (cj - b1);
      v4d nc0 = x0 * c0 + (dj - d0), nc1 = x1 * c1 + (dj - d1);
      b0 = a0;
      b1 = a1;
      a0 = na0;
      a1 = na1;
      d0 = c0;
      d1 = c1;
      c0 = nc0;
      c1 = nc1;
    }
    v4d l0 = 0.5 * ccl[0] + 0.5 * x0 * a0 - b0, l1 = 0.5 * ccl[0] + 0.5 * x1 * a1 - b1;
    v4d e0 = 0.5 * ccd[0] + 0.5 * x0 * c0 - d0, e1 = 0.5 * ccd[0] + 0.5 * x1 * c1 - d1;
    memcpy(z->cl + g, &l0, sizeof l0);
    memcpy(z->cl + g + 4, &l1, sizeof l1);
    memcpy(z->cd + g, &e0, sizeof e0);
    memcpy(z->cd + g + 4, &e1, sizeof e1);
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
#define CHEB8 1
typedef double v8d __attribute__((vector_size(8 * sizeof(double))));

__attribute__((target("avx512f"))) static void cheb8(const double *restrict ccl,
                                                     const double *restrict ccd,
                                                     flapdyn_bem_lanes *restrict z) {
  _Static_assert(NL == 16, "the recurrences run on two groups of 8 lanes");
  const v8d zero = {0, 0, 0, 0, 0, 0, 0, 0};
  /* all 16 lanes at once: 8 independent chains (2 groups x 2 curves x b_{j+1},
     b_{j+2}), one 512-bit register each */
  v8d x0, x1;
  memcpy(&x0, z->al, sizeof x0);
  memcpy(&x1, z->al + 8, sizeof x1);
  x0 = 2 * (x0 * (4 / M_PI) - 1);
  x1 = 2 * (x1 * (4 / M_PI) - 1);
  /* a: C_L's b_{j+1}, b: its b_{j+2}; c, d the same for C_D */
  v8d a0 = zero, a1 = zero, b0 = zero, b1 = zero, c0 = zero, c1 = zero, d0 = zero, d1 = zero;
  for (int j = FLAPDYN_BEM_NCHEB - 1; j >= 1; j--) {
    double cj = ccl[j], dj = ccd[j];
    /* x a + (c_j - b): the subtraction waits only for b, the previous
       step's a, so one FMA per step is on the chain (not FMA + add) */
    v8d na0 = x0 * a0 + (cj - b0), na1 = x1 * a1 + (cj - b1);
    v8d nc0 = x0 * c0 + (dj - d0), nc1 = x1 * c1 + (dj - d1);
    b0 = a0;
    b1 = a1;
    a0 = na0;
    a1 = na1;
    d0 = c0;
    d1 = c1;
    c0 = nc0;
    c1 = nc1;
  }
  v8d l0 = 0.5 * ccl[0] + 0.5 * x0 * a0 - b0, l1 = 0.5 * ccl[0] + 0.5 * x1 * a1 - b1;
  v8d e0 = 0.5 * ccd[0] + 0.5 * x0 * c0 - d0, e1 = 0.5 * ccd[0] + 0.5 * x1 * c1 - d1;
  memcpy(z->cl, &l0, sizeof l0);
  memcpy(z->cl + 8, &l1, sizeof l1);
  memcpy(z->cd, &e0, sizeof e0);
  memcpy(z->cd + 8, &e1, sizeof e1);
}

#else
#define CHEB8 0
#endif

/* The AVX-512 machine takes all 16 lanes at once (cheb8: 10 of its 32
   registers); with 16 registers (AVX2, SSE2) that form spills, so the
   others run cheb4's two groups of 8 lanes. */
void flapdyn_bem_strips_cheb(const double *restrict ccl, const double *restrict ccd,
                             flapdyn_bem_lanes *restrict z) {
#if CHEB8
  if (__builtin_cpu_supports("avx512f")) {
    cheb8(ccl, ccd, z);
    return;
  }
#endif
  cheb4(ccl, ccd, z);
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("avx512f", "arch=x86-64-v3", "default")))
#endif
void flapdyn_bem_strips_sum(flapdyn_bem_lanes *restrict z) {
  _Static_assert(FLAPDYN_BEM_STRIPS % 4 == 0, "a wing's strips are whole groups of 4 lanes");
  for (int w = 0; w < 2; w++) {
    const v4d zero = {0, 0, 0, 0};
    v4d Ft = zero, Fn = zero, Rt = zero, Rn = zero;
    for (int k = 0; k < FLAPDYN_BEM_STRIPS; k += 4) {
      int l = w * FLAPDYN_BEM_STRIPS + k;
      v4d cl, sig, cd, qU, at, an, r;
      memcpy(&cl, z->cl + l, sizeof cl);
      memcpy(&sig, z->sig + l, sizeof sig);
      memcpy(&cd, z->cd + l, sizeof cd);
      memcpy(&qU, z->qU + l, sizeof qU);
      memcpy(&at, z->at + l, sizeof at);
      memcpy(&an, z->an + l, sizeof an);
      memcpy(&r, z->r + l, sizeof r);
      cl *= sig;
      v4d dFt = qU * (cd * at - cl * an), dFn = qU * (cd * an + cl * at);
      Ft += dFt;
      Fn += dFn;
      Rt += r * dFt;
      Rn += r * dFn;
    }
    z->Ft[w] = (Ft[0] + Ft[1]) + (Ft[2] + Ft[3]);
    z->Fn[w] = (Fn[0] + Fn[1]) + (Fn[2] + Fn[3]);
    z->Rt[w] = (Rt[0] + Rt[1]) + (Rt[2] + Rt[3]);
    z->Rn[w] = (Rn[0] + Rn[1]) + (Rn[2] + Rn[3]);
  }
}
