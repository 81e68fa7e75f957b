/* flapdyn_lockstep.c -- lockstep DOP853 batches of the 3-DOF Euler-angle
   closed loop (groups of runs sharing one adaptive step). */
#include "flapdyn_lockstep.h"

/* fused multiply-adds in the stage sums and polynomials (ISO C mode turns
   contraction off) */
#pragma GCC optimize("fp-contract=fast")

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_par.h"
#include "flapdyn_rotutil.h"

#define LG FLAPDYN_LOCKSTEP_G
/* complete unrolling of the stage loops (constant coefficients fold, the
   zero ones drop out); GCC at -O2 unrolls only loops that do not grow */
#if defined(__GNUC__) && !defined(__clang__)
#define LS_UNROLL _Pragma("GCC unroll 12")
#else
#define LS_UNROLL
#endif
#define NV (6 * LG) /* doubles in one stage (6 components x LG lanes) */
#define MAX_STEPS 2000000UL /* per group (a few seconds at most) */

/* Dormand-Prince 8(5,3), the coefficients of Hairer's dop853.f: stage
   matrix A (row 12 = the 8th-order weights B), error weights E5
   (5th order) and E3 (B minus the 3rd-order weights). */
/* (the nodes C are not needed: the system is autonomous) */

static const double A_[13][12] = {
  {0},
  {5.26001519587677318785587544488e-2},
  {1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2},
  {2.95875854768068491816892993775e-2, 0, 8.87627564304205475450678981324e-2},
  {2.41365134159266685502369798665e-1, 0, -8.84549479328286085344864962717e-1,
   9.24834003261792003115737966543e-1},
  {3.7037037037037037037037037037e-2, 0, 0, 1.70828608729473871279604482173e-1,
   1.25467687566822425016691814123e-1},
  {3.7109375e-2, 0, 0, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2,
   -1.7578125e-2},
  {3.70920001185047927108779319836e-2, 0, 0, 1.70383925712239993810214054705e-1,
   1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2,
   8.27378916381402288758473766002e-3},
  {6.24110958716075717114429577812e-1, 0, 0, -3.36089262944694129406857109825,
   -8.68219346841726006818189891453e-1, 2.75920996994467083049415600797e1,
   2.01540675504778934086186788979e1, -4.34898841810699588477366255144e1},
  {4.77662536438264365890433908527e-1, 0, 0, -2.48811461997166764192642586468,
   -5.90290826836842996371446475743e-1, 2.12300514481811942347288949897e1,
   1.52792336328824235832596922938e1, -3.32882109689848629194453265587e1,
   -2.03312017085086261358222928593e-2},
  {-9.3714243008598732571704021658e-1, 0, 0, 5.18637242884406370830023853209,
   1.09143734899672957818500254654, -8.14978701074692612513997267357,
   -1.85200656599969598641566180701e1, 2.27394870993505042818970056734e1,
   2.49360555267965238987089396762, -3.0467644718982195003823669022},
  {2.27331014751653820792359768449, 0, 0, -1.05344954667372501984066689879e1,
   -2.00087205822486249909675718444, -1.79589318631187989172765950534e1,
   2.79488845294199600508499808837e1, -2.85899827713502369474065508674,
   -8.87285693353062954433549289258, 1.23605671757943030647266201528e1,
   6.43392746015763530355970484046e-1},
  {5.42937341165687622380535766363e-2, 0, 0, 0, 0, 4.45031289275240888144113950566,
   1.89151789931450038304281599044, -5.8012039600105847814672114227,
   3.1116436695781989440891606237e-1, -1.52160949662516078556178806805e-1,
   2.01365400804030348374776537501e-1, 4.47106157277725905176885569043e-2}};

static const double E5_[12] = {
  0.1312004499419488073250102996e-1, 0, 0, 0, 0, -0.1225156446376204440720569753e1,
  -0.4957589496572501915214079952, 0.1664377182454986536961530415e1,
  -0.3503288487499736816886487290, 0.3341791187130174790297318841,
  0.8192320648511571246570742613e-1, -0.2235530786388629525884427845e-1};

/* E3 = B - bhh (bhh1 = 0.244094488188976377952755905512,
   bhh2 = 0.733846688281611857341361741547, bhh3 = 0.220588235294117647058823529412e-1) */
#define E3_(j) (A_[12][j] - ((j) == 0 ? 0.244094488188976377952755905512 \
                             : (j) == 8 ? 0.733846688281611857341361741547 \
                             : (j) == 11 ? 0.220588235294117647058823529412e-1 : 0.0))

typedef struct ls_model {
  double I[9], Iinv[9], D[9], GK[18], Gc0[3];
} ls_model;

typedef struct ls_work {
  double y[NV], yn[NV], ys[NV], k[13][NV];
  double peak[3][LG], thr[LG], settle[LG], prev_w[LG];
} ls_work;

/* One component of the group as a GCC vector of LG doubles (the stage
   sums keep their accumulators in registers; without AVX the compiler
   splits the vectors). */
typedef double ls_vec __attribute__((vector_size(LG * sizeof(double)), may_alias));
#define V(p, i) (((const ls_vec *)(p))[i])
/* sin and cos of the LG lanes of x without branches:
   x = k pi/2 + r, |r| <= pi/4 (Cody-Waite, 3-part pi/2), fdlibm's kernel
   polynomials (__kernel_sin, __kernel_cos), the quadrant k mod 4 chosen
   by exact products with 0 and +-1.  Accurate to about 1 ulp for
   |x| < 1e5; larger angles are redone with libm (ls_fix_large). */
#define LS_MAGIC 6755399441055744.0 /* 1.5 * 2^52: (x + M) - M rounds x to an integer */
#define LS_PIO2_A (3.141592651605606 / 2)
#define LS_PIO2_B (1.9841871583270443e-09 / 2)
#define LS_PIO2_C (1.034036596358821e-18 / 2)
static inline __attribute__((always_inline)) void ls_sincos(const ls_vec *xp, ls_vec *s,
                                                            ls_vec *c) {
  ls_vec x = *xp;
  ls_vec k = (x * 0.636619772367581343075535053490 + LS_MAGIC) - LS_MAGIC;
  ls_vec r = ((x - k * LS_PIO2_A) - k * LS_PIO2_B) - k * LS_PIO2_C;
  /* the quadrant q = k mod 4 in 0..3, its bits hi = q >= 2 and odd = q & 1,
     as exact floating-point integers (floors by rounding at an offset) */
  ls_vec q = k - 4 * ((k * 0.25 - 0.375 + LS_MAGIC) - LS_MAGIC);
  ls_vec hi = (q * 0.5 - 0.25 + LS_MAGIC) - LS_MAGIC, odd = q - 2 * hi;
  ls_vec z = r * r;
  ls_vec ps = -1.66666666666666324348e-01 +
              z * (8.33333333332248946124e-03 +
                   z * (-1.98412698298579493134e-04 +
                        z * (2.75573137070700676789e-06 +
                             z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10))));
  ls_vec pc = 4.16666666666666019037e-02 +
              z * (-1.38888888888741095749e-03 +
                   z * (2.48015872894767294178e-05 +
                        z * (-2.75573143513906633035e-07 +
                             z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11))));
  ls_vec sr = r + r * z * ps, cr = (1 - 0.5 * z) + z * z * pc;
  /* sin: (sr, cr, -sr, -cr) in quadrants 0..3; cos: sin's of quadrant
     q + 1.  Products with 0 and +-1 are exact selects. */
  ls_vec even = 1 - odd, hic = hi + odd - 2 * hi * odd; /* hic: quadrant q + 1 >= 2 */
  *s = (odd * cr + even * sr) * (1 - 2 * hi);
  *c = (even * cr + odd * sr) * (1 - 2 * hic);
}

/* One Euler-angle kinematics row for lane l with libm (large angles). */
static void ls_fix_large(const double *restrict y, double *restrict f, int l) {
  double w1 = y[LG + l], w2 = y[2 * LG + l];
  double sp = sin(y[3 * LG + l]), cp = cos(y[3 * LG + l]), st = sin(y[4 * LG + l]),
         ict = 1 / cos(y[4 * LG + l]);
  double a = (w1 * sp + w2 * cp) * ict;
  f[3 * LG + l] = y[l] + a * st;
  f[4 * LG + l] = w1 * cp - w2 * sp;
  f[5 * LG + l] = a;
}

/* f = rhs(y) for the LG lanes, as GCC vectors (one instruction stream for
   all lanes); the same operations as rot_rhs in flapdyn_rot3.c (form euler,
   the "fast" gain-matrix loop). */
static inline __attribute__((always_inline)) void ls_rhs(const ls_model *restrict md,
                                                         const double *restrict y,
                                                         double *restrict f) {
  const double *D = md->D, *I = md->I, *Ii = md->Iinv, *GK = md->GK, *Gc0 = md->Gc0;
  ls_vec w0 = V(y, 0), w1 = V(y, 1), w2 = V(y, 2), x3 = V(y, 3), x4 = V(y, 4), x5 = V(y, 5);
  ls_vec t0 = D[0] * w0 + D[1] * w1 + D[2] * w2;
  ls_vec t1 = D[3] * w0 + D[4] * w1 + D[5] * w2;
  ls_vec t2 = D[6] * w0 + D[7] * w1 + D[8] * w2;
  t0 += Gc0[0] + GK[0] * w0 + GK[1] * w1 + GK[2] * w2 + GK[3] * x3 + GK[4] * x4 + GK[5] * x5;
  t1 += Gc0[1] + GK[6] * w0 + GK[7] * w1 + GK[8] * w2 + GK[9] * x3 + GK[10] * x4 + GK[11] * x5;
  t2 += Gc0[2] + GK[12] * w0 + GK[13] * w1 + GK[14] * w2 + GK[15] * x3 + GK[16] * x4 +
        GK[17] * x5;
  ls_vec h0 = I[0] * w0 + I[1] * w1 + I[2] * w2;
  ls_vec h1 = I[3] * w0 + I[4] * w1 + I[5] * w2;
  ls_vec h2 = I[6] * w0 + I[7] * w1 + I[8] * w2;
  t0 -= w1 * h2 - w2 * h1;
  t1 -= w2 * h0 - w0 * h2;
  t2 -= w0 * h1 - w1 * h0;
  ls_vec *o = (ls_vec *)f;
  o[0] = Ii[0] * t0 + Ii[1] * t1 + Ii[2] * t2;
  o[1] = Ii[3] * t0 + Ii[4] * t1 + Ii[5] * t2;
  o[2] = Ii[6] * t0 + Ii[7] * t1 + Ii[8] * t2;
  ls_vec sp, cp, st, ct;
  ls_sincos(&x3, &sp, &cp);
  ls_sincos(&x4, &st, &ct);
  ls_vec ict = 1 / ct;
  ls_vec a = (w1 * sp + w2 * cp) * ict;
  o[3] = w0 + a * st;
  o[4] = w1 * cp - w2 * sp;
  o[5] = a;
  int large = 0;
  for (int l = 0; l < LG; l++) large |= !(fabs(y[3 * LG + l]) < 1e5) | !(fabs(y[4 * LG + l]) < 1e5);
  if (large)
    for (int l = 0; l < LG; l++)
      if (!(fabs(y[3 * LG + l]) < 1e5) || !(fabs(y[4 * LG + l]) < 1e5)) ls_fix_large(y, f, l);
}

/* out = y + h sum_j<s a[j] k_j */
static inline __attribute__((always_inline)) void ls_combine(const double *restrict y,
                                                             const double (*restrict k)[NV],
                                                             const double *restrict a, int s,
                                                             double h, double *restrict out) {
  ls_vec c0 = a[0] * V(k[0], 0), c1 = a[0] * V(k[0], 1), c2 = a[0] * V(k[0], 2),
         c3 = a[0] * V(k[0], 3), c4 = a[0] * V(k[0], 4), c5 = a[0] * V(k[0], 5);
  LS_UNROLL for (int j = 1; j < s; j++) {
    double c = a[j];
    if (c == 0) continue;
    c0 += c * V(k[j], 0);
    c1 += c * V(k[j], 1);
    c2 += c * V(k[j], 2);
    c3 += c * V(k[j], 3);
    c4 += c * V(k[j], 4);
    c5 += c * V(k[j], 5);
  }
  ls_vec *o = (ls_vec *)out;
  o[0] = V(y, 0) + h * c0;
  o[1] = V(y, 1) + h * c1;
  o[2] = V(y, 2) + h * c2;
  o[3] = V(y, 3) + h * c3;
  o[4] = V(y, 4) + h * c4;
  o[5] = V(y, 5) + h * c5;
}

/* Hairer's error norm of each lane: el = h S5 / sqrt(6 (S5 + 0.01 S3)),
   S5, S3 the sums of squares of the 5th- and 3rd-order estimates scaled by
   atol + rtol max(|y|, |ynew|). */
static inline __attribute__((always_inline)) void ls_errnorm(const double *restrict y,
                                                             const double *restrict yn,
                                                             const double (*restrict k)[NV],
                                                             double h, double rtol, double atol,
                                                             double *restrict el) {
  double e5[NV], e3[NV], s5[LG], s3[LG];
  for (int i = 0; i < 6; i++) {
    ls_vec a5 = E5_[0] * V(k[0], i), a3 = E3_(0) * V(k[0], i);
    LS_UNROLL for (int j = 1; j < 12; j++) {
      if (E5_[j] != 0) a5 += E5_[j] * V(k[j], i);
      a3 += E3_(j) * V(k[j], i);
    }
    ((ls_vec *)e5)[i] = a5;
    ((ls_vec *)e3)[i] = a3;
  }
  for (int n = 0; n < NV; n++) {
    double ay = y[n] < 0 ? -y[n] : y[n], ayn = yn[n] < 0 ? -yn[n] : yn[n];
    double sk = atol + rtol * (ay > ayn ? ay : ayn);
    e5[n] /= sk;
    e3[n] /= sk;
  }
  for (int l = 0; l < LG; l++) s5[l] = s3[l] = 0;
  for (int i = 0; i < 6; i++)
    for (int l = 0; l < LG; l++) {
      s5[l] += e5[i * LG + l] * e5[i * LG + l];
      s3[l] += e3[i * LG + l] * e3[i * LG + l];
    }
  for (int l = 0; l < LG; l++) {
    double den = s5[l] + 0.01 * s3[l];
    el[l] = den > 0 ? h * s5[l] / sqrt(6 * den) : (den == 0 ? 0 : NAN);
  }
}

typedef struct ls_result {
  int status;
  int lane;     /* failing lane */
  double t;     /* failure time */
  size_t steps; /* accepted steps */
} ls_result;

static void ls_stats(ls_work *w, int start, double t, double prev_t) {
  for (int l = 0; l < LG; l++) {
    for (int i = 0; i < 3; i++) {
      double a = fabs(w->y[(3 + i) * LG + l]);
      if (start || a > w->peak[i][l]) w->peak[i][l] = a;
    }
    double p = w->y[l], q = w->y[LG + l], r = w->y[2 * LG + l];
    double wn = sqrt(p * p + q * q + r * r);
    if (start) w->settle[l] = wn > w->thr[l] ? INFINITY : t;
    else if (wn > w->thr[l]) w->settle[l] = INFINITY;
    else if (w->prev_w[l] > w->thr[l])
      w->settle[l] = prev_t + (t - prev_t) * (w->prev_w[l] - w->thr[l]) / (w->prev_w[l] - wn);
    w->prev_w[l] = wn;
  }
}

/* Integrate the group in w->y from t0 to t1. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
static ls_result ls_group(const ls_model *md, ls_work *w, double t0, double t1, double rtol,
                          double atol) {
  ls_result res = {FLAPDYN_OK, 0, t0, 0};
  double t = t0;
  ls_rhs(md, w->y, w->k[0]);
  for (int n = 0; n < NV; n++)
    if (!isfinite(w->k[0][n])) {
      res.status = FLAPDYN_ENONFINITE;
      res.lane = n % LG;
      return res;
    }
  /* initial step (Hairer's hinit), the smallest over the lanes */
  double span = t1 - t0, h = span;
  {
    double dnf[LG], dny[LG], d2[LG], h0 = 0;
    for (int l = 0; l < LG; l++) dnf[l] = dny[l] = d2[l] = 0;
    for (int i = 0; i < 6; i++)
      for (int l = 0; l < LG; l++) {
        double sk = atol + rtol * fabs(w->y[i * LG + l]);
        double a = w->k[0][i * LG + l] / sk, b = w->y[i * LG + l] / sk;
        dnf[l] += a * a;
        dny[l] += b * b;
      }
    for (int l = 0; l < LG; l++) { /* h0: the smallest over the lanes */
      double hl = (dnf[l] <= 1e-10 || dny[l] <= 1e-10) ? 1e-6 : sqrt(dny[l] / dnf[l]) * 0.01;
      if (hl > span) hl = span;
      if (l == 0 || hl < h0) h0 = hl;
    }
    for (int n = 0; n < NV; n++) w->ys[n] = w->y[n] + h0 * w->k[0][n];
    ls_rhs(md, w->ys, w->k[1]);
    for (int i = 0; i < 6; i++)
      for (int l = 0; l < LG; l++) {
        double sk = atol + rtol * fabs(w->y[i * LG + l]);
        double a = (w->k[1][i * LG + l] - w->k[0][i * LG + l]) / sk;
        d2[l] += a * a;
      }
    h = span;
    for (int l = 0; l < LG; l++) {
      double der2 = sqrt(d2[l]) / h0, der12 = fmax(der2, sqrt(dnf[l]));
      double h1 = der12 <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / der12, 1.0 / 8);
      double hh = fmin(100 * h0, h1);
      if (!(hh >= h)) h = hh;
    }
    if (!(h > 0)) h = 1e-6 * span;
  }
  ls_stats(w, 1, t0, t0);
  int reject = 0, last = 0;
  double prev_t = t0;
  for (size_t nstep = 0;; nstep++) {
    if (flapdyn_interrupted()) {
      res.status = FLAPDYN_EINTR;
      res.t = t;
      return res;
    }
    if (nstep >= MAX_STEPS || !(h > 0) || t + 0.0625 * h == t) { /* h below 16 ulp of t */
      res.status = FLAPDYN_ESTEP;
      res.t = t;
      return res; /* res.lane: the lane of the largest error so far */
    }
    if (t + 1.01 * h >= t1) {
      h = t1 - t;
      last = 1;
    }
    LS_UNROLL for (int s = 1; s < 12; s++) {
      ls_combine(w->y, (const double(*)[NV])w->k, A_[s], s, h, w->ys);
      ls_rhs(md, w->ys, w->k[s]);
    }
    ls_combine(w->y, (const double(*)[NV])w->k, A_[12], 12, h, w->yn);
    double el[LG];
    ls_errnorm(w->y, w->yn, (const double(*)[NV])w->k, h, rtol, atol, el);
    double err = 0;
    int bad = -1;
    for (int l = 0; l < LG; l++) {
      if (!(el[l] <= DBL_MAX)) {
        if (bad < 0) bad = l;
      } else if (el[l] > err) {
        err = el[l];
        res.lane = l;
      }
    }
    if (bad >= 0) { /* a non-finite stage: shrink, and give up when the step underflows */
      if (!(0.2 * h > 0) || t + 0.0125 * h == t) {
        res.status = FLAPDYN_ENONFINITE;
        res.lane = bad;
        res.t = t;
        return res;
      }
      h *= 0.2;
      last = 0;
      reject = 1;
      continue;
    }
    double fac = pow(err, 1.0 / 8) / 0.9;
    if (fac > 3) fac = 3;
    if (fac < 1.0 / 6) fac = 1.0 / 6;
    double hnew = h / fac;
    if (err <= 1) { /* accept */
      ls_rhs(md, w->yn, w->k[12]);
      int nf = -1;
      for (int n = 0; n < NV; n++)
        if (!isfinite(w->k[12][n]) || !isfinite(w->yn[n])) {
          nf = n % LG;
          break;
        }
      if (nf >= 0) {
        res.status = FLAPDYN_ENONFINITE;
        res.lane = nf;
        res.t = last ? t1 : t + h;
        return res;
      }
      memcpy(w->y, w->yn, sizeof w->y);
      memcpy(w->k[0], w->k[12], sizeof w->k[0]);
      prev_t = t;
      t = last ? t1 : t + h;
      res.steps++;
      ls_stats(w, 0, t, prev_t);
      if (last) {
        res.t = t1;
        return res;
      }
      if (reject && hnew > h) hnew = h;
      reject = 0;
    } else {
      last = 0;
      reject = 1;
    }
    h = hnew;
  }
}

int flapdyn_lockstep_supported(const flapdyn_rot3 *m, flapdyn_err *err) {
  if (m->form != FLAPDYN_ROT_EULER)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "formulation is %s, expected euler",
                        m->form >= 0 && m->form < FLAPDYN_ROT_NFORMS
                          ? flapdyn_rot_form_names[m->form] : "unknown"), 0;
  if (m->law != NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "a feedback function is given, expected a gain matrix"), 0;
  if (m->delay != 0)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "delay is %g s, expected 0", m->delay), 0;
  for (int i = 0; i < 3; i++)
    if (isfinite(m->cmin[i]) || isfinite(m->cmax[i]))
      return flapdyn_fail(err, FLAPDYN_EINVAL, "control %d is saturated, expected no saturation",
                          i + 1), 0;
  if (m->t_off > m->t_on && (m->torque[0] != 0 || m->torque[1] != 0 || m->torque[2] != 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "a torque pulse is given, expected none"), 0;
  return 1;
}


typedef struct ls_batch {
  ls_model md;
  const flapdyn_rot3_batch_spec *s;
  size_t ngroup;
  double rtol, atol;
} ls_batch;

static int ls_init(void **local, flapdyn_err *err, void *v) {
  ls_work *w = aligned_alloc(64, (sizeof(ls_work) + 63) / 64 * 64);
  if (w == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a lockstep group");
  *local = w;
  return FLAPDYN_OK;
}

static void ls_fini(void *local, void *v) { free(local); }

/* Groups [g0, g1) on one thread (flapdyn_par_for's body). */
static int ls_groups(size_t g0, size_t g1, void *local, flapdyn_err *err, void *v) {
  const ls_batch *b = v;
  const flapdyn_rot3_batch_spec *bs = b->s;
  ls_work *w = local;
  for (size_t g = g0; g < g1; g++) {
    size_t first = g * LG, nl = bs->nrun - first < LG ? bs->nrun - first : LG;
    for (int l = 0; l < LG; l++) { /* pad a short group with its last run */
      const double *x0 = bs->X0 + 6 * (first + ((size_t)l < nl ? (size_t)l : nl - 1));
      for (int i = 0; i < 6; i++) w->y[i * LG + l] = x0[i];
      w->thr[l] = bs->settle_frac * sqrt(x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2]);
    }
    ls_result r = ls_group(&b->md, w, bs->t0, bs->t1, b->rtol, b->atol);
    size_t run = first + ((size_t)r.lane < nl ? (size_t)r.lane : nl - 1) + 1;
    if (r.status == FLAPDYN_ENONFINITE)
      return flapdyn_fail(err, r.status, "run %zu: the state became non-finite at t = %.9g s "
                          "(a blow-up, or theta near +-90 deg where ZYX Euler angles are singular)",
                          run, r.t);
    if (r.status == FLAPDYN_ESTEP)
      return flapdyn_fail(err, r.status, "run %zu: step size underflow or more than %lu steps at "
                          "t = %.9g s (rtol = %g, atol = %g)", run, MAX_STEPS, r.t, b->rtol,
                          b->atol);
    if (r.status) return flapdyn_fail(err, r.status, "run %zu: %s", run, flapdyn_strerror(r.status));
    for (size_t l = 0; l < nl; l++) {
      size_t i = first + l;
      if (bs->Xf)
        for (int c = 0; c < 6; c++) bs->Xf[6 * i + c] = w->y[c * LG + l];
      if (bs->peak)
        for (int c = 0; c < 3; c++) bs->peak[3 * i + c] = w->peak[c][l];
      if (bs->settle) bs->settle[i] = w->settle[l];
      if (bs->steps) bs->steps[i] = (double)r.steps;
    }
  }
  return FLAPDYN_OK;
}

/* Progress in runs, not groups. */
typedef struct ls_prog {
  const flapdyn_progress *p;
  size_t nrun;
} ls_prog;

static void ls_progress(size_t done, size_t total, void *v) {
  const ls_prog *lp = v;
  size_t runs = done * LG < lp->nrun ? done * LG : lp->nrun;
  lp->p->fn(done == total ? lp->nrun : runs, lp->nrun, lp->p->ctx);
}

int flapdyn_rot3_lockstep(const flapdyn_rot3_batch_spec *bs, flapdyn_progress *progress,
                          flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  flapdyn_err_clear(err);
  int st = flapdyn_rot3_batch_check(bs, err);
  if (st) return st;
  const flapdyn_rot3 *m = bs->model;
  if (!flapdyn_lockstep_supported(m, err)) {
    char msg[FLAPDYN_ERRMSG];
    memcpy(msg, err->msg, sizeof msg);
    msg[sizeof msg - 1] = '\0';
    return flapdyn_fail(err, FLAPDYN_EINVAL, "lockstep batch: %s", msg);
  }
  if (bs->fail != NULL && bs->fail->keep_going)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "lockstep batch: keep_going is not supported");
  size_t nrun = bs->nrun;
  double rtol = bs->opts->rtol, atol = bs->opts->atol;
  if (!(rtol >= 0 && atol >= 0 && rtol + atol > 0 && isfinite(rtol) && isfinite(atol)))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "tolerances are rtol = %g, atol = %g, expected >= 0, not both 0", rtol,
                        atol);
  ls_batch *b = calloc(1, sizeof *b);
  if (b == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for a batch");
  memcpy(b->md.I, m->I, sizeof b->md.I);
  memcpy(b->md.D, m->D, sizeof b->md.D);
  flapdyn_rotutil_inv3(m->I, b->md.Iinv); /* positive definite: checked */
  for (int i = 0; i < 3; i++) { /* as run_init in flapdyn_rot3.c */
    b->md.Gc0[i] = 0;
    for (int k = 0; k < 3; k++) b->md.Gc0[i] += m->G[3 * i + k] * m->c0[k];
    for (int j = 0; j < 6; j++) {
      double s = 0;
      if (m->has_K)
        for (int k = 0; k < 3; k++) s += m->G[3 * i + k] * m->K[6 * k + j];
      b->md.GK[6 * i + j] = s;
    }
  }
  b->s = bs;
  b->ngroup = (nrun + LG - 1) / LG;
  b->rtol = rtol;
  b->atol = atol;
  ls_prog lp = {progress, nrun};
  flapdyn_progress gp = {ls_progress, &lp};
  flapdyn_par_spec ps = {b->ngroup, 1, bs->threads, ls_init, ls_groups, ls_fini, b,
                         progress && progress->fn ? &gp : NULL};
  st = flapdyn_par_for(&ps, NULL, err);
  free(b);
  return st;
}
