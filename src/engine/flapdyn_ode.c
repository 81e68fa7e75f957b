/* flapdyn_ode.c -- GSL odeiv2 stepping with output times, breakpoints,
   interrupt polling and failures reported with the time. */
#include "flapdyn_ode.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

const char *const flapdyn_ode_method_names[] = {"rk8pd", "rkf45", "rkck", "rk4", "dop853",
                                                 NULL};

void flapdyn_ode_defaults(flapdyn_ode_opts *o) {
  memset(o, 0, sizeof *o);
  o->method = FLAPDYN_ODE_RK8PD;
  o->atol = 1e-10;
  o->rtol = 1e-8;
}

int flapdyn_ode_method(const char *name) {
  for (int i = 0; flapdyn_ode_method_names[i] != NULL; i++)
    if (strcmp(name, flapdyn_ode_method_names[i]) == 0) return i;
  return -1;
}

int flapdyn_ode_check_opts(const flapdyn_ode_opts *o, flapdyn_err *err) {
  if (o->method < 0 || o->method >= FLAPDYN_ODE_NMETHODS)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "method is %d, expected one of rk8pd, rkf45, rkck, rk4, dop853", o->method);
  if (!(isfinite(o->atol) && o->atol >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "atol is %g, expected a finite number >= 0", o->atol);
  if (!(isfinite(o->rtol) && o->rtol >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "rtol is %g, expected a finite number >= 0", o->rtol);
  if (o->method != FLAPDYN_ODE_RK4 && o->atol == 0 && o->rtol == 0)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "atol and rtol are both 0, expected one > 0");
  if (o->method != FLAPDYN_ODE_RK4 && o->rtol > 0 && o->rtol < 1e-15)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "rtol is %g, expected >= 1e-15 (double precision)", o->rtol);
  if (!(isfinite(o->h) && o->h >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "h is %g, expected a finite step > 0", o->h);
  if (!(isfinite(o->hmax) && o->hmax >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "hmax is %g, expected a finite step > 0", o->hmax);
  const flapdyn_ode_switches *sw = o->switches;
  if (sw != NULL && (sw->m == 0 || sw->m > 1000000 || sw->reset == NULL || sw->eval == NULL ||
                     sw->flip == NULL))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "switches: m is %zu (expected 1..1000000) with reset, eval and flip all set",
                        sw->m);
  for (size_t i = 0; i < o->nbreaks; i++)
    if (!isfinite(o->breaks[i]) || (i > 0 && o->breaks[i] < o->breaks[i - 1]))
      return flapdyn_fail(err, FLAPDYN_EINVAL,
                          "breakpoint %zu is %g, expected finite and sorted", i + 1, o->breaks[i]);
  return FLAPDYN_OK;
}

int flapdyn_check_times(size_t nt, const double *t, flapdyn_err *err) {
  if (nt < 2)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "times has %zu entries, expected at least 2 (start and end)", nt);
  return flapdyn_check_increasing(nt, t, err);
}

int flapdyn_check_increasing(size_t nt, const double *t, flapdyn_err *err) {
  for (size_t k = 0; k < nt; k++) {
    if (!isfinite(t[k]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "times[%zu] is %g, expected a finite time", k + 1,
                          t[k]);
    if (k > 0 && !(t[k] > t[k - 1]))
      return flapdyn_fail(err, FLAPDYN_EINVAL,
                          "times[%zu] = %.17g is not after times[%zu] = %.17g, expected "
                          "strictly increasing times",
                          k + 1, t[k], k, t[k - 1]);
  }
  return FLAPDYN_OK;
}

/* Dormand-Prince 8(5,3) with its 7th-order dense output (Hairer, Norsett,
   Wanner, Solving ODEs I, sec. II.10, dop853.f; the coefficients as in
   scipy.integrate's dop853_coefficients: nodes dp_c, stages dp_a (row 12 =
   the 8th-order weights; rows 13-15 the three extra stages of the dense
   output), error weights dp_e5 (5th order) and dp_e3 (3rd order), dense
   output rows dp_d). */
static const double dp_c[16] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778};
static const double dp_a[16][15] = {
  {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0, 0.0, 0.0, 0.0},
  {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0, 0.0, 0.0, 0.0},
  {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259, 0.0, 0.0, 0.0},
  {0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0},
  {0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0},
  {-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987},
};
static const double dp_e5[12] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294};
static const double dp_e3[12] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082};
static const double dp_d[4][16] = {
  {-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894},
  {10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408},
  {19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279},
  {-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564},
};
#define DP_ROWS (16 + 2 + 7)

struct flapdyn_ode {
  size_t n;
  flapdyn_ode_opts o;
  gsl_odeiv2_step *s;
  gsl_odeiv2_control *c;
  gsl_odeiv2_evolve *e;
  double *y, *yerr;
  double *dk; /* dop853: 16 stages, new state, stage state, 7 dense-output rows (n each) */
  double *sg; /* dop853 with switches: g at the step's start and end, at the ends of the
                 bracket and a trial time of locate (m each), a trial state (n) */
  /* per run */
  flapdyn_ode_fn f;
  void *ctx;
  int status; /* first non-OK status of f */
};

static int gsl_rhs(double t, const double y[], double dydt[], void *params) {
  flapdyn_ode *w = params;
  int st = w->f(t, y, dydt, w->ctx);
  if (st != FLAPDYN_OK) {
    if (w->status == FLAPDYN_OK) w->status = st;
    return GSL_EBADFUNC;
  }
  return GSL_SUCCESS;
}

flapdyn_ode *flapdyn_ode_alloc(size_t n, const flapdyn_ode_opts *o, flapdyn_err *err) {
  if (n == 0 || n > 1000000) {
    flapdyn_fail(err, FLAPDYN_EINVAL, "system dimension is %zu, expected 1..1000000", n);
    return NULL;
  }
  if (flapdyn_ode_check_opts(o, err)) return NULL;
  flapdyn_gsl_init();
  flapdyn_ode *w = calloc(1, sizeof *w);
  if (w == NULL) goto nomem;
  w->n = n;
  w->o = *o;
  const gsl_odeiv2_step_type *T = gsl_odeiv2_step_rk8pd;
  switch (o->method) {
  case FLAPDYN_ODE_RKF45: T = gsl_odeiv2_step_rkf45; break;
  case FLAPDYN_ODE_RKCK: T = gsl_odeiv2_step_rkck; break;
  case FLAPDYN_ODE_RK4: T = gsl_odeiv2_step_rk4; break;
  default: break;
  }
  w->y = malloc(sizeof(double) * n);
  w->yerr = malloc(sizeof(double) * n);
  if (w->y == NULL || w->yerr == NULL) goto nomem;
  if (o->method == FLAPDYN_ODE_DOP853) {
    w->dk = malloc(sizeof(double) * n * DP_ROWS);
    if (w->dk == NULL) goto nomem;
    if (o->switches != NULL) {
      w->sg = malloc(sizeof(double) * (5 * o->switches->m + n));
      if (w->sg == NULL) goto nomem;
    }
    return w;
  }
  w->s = gsl_odeiv2_step_alloc(T, n);
  if (w->s == NULL) goto nomem;
  if (o->method != FLAPDYN_ODE_RK4) {
    w->c = gsl_odeiv2_control_standard_new(o->atol, o->rtol, 1.0, 0.0);
    w->e = gsl_odeiv2_evolve_alloc(n);
    if (w->c == NULL || w->e == NULL) goto nomem;
  }
  return w;
nomem:
  flapdyn_ode_free(w);
  flapdyn_fail(err, FLAPDYN_ENOMEM, "ODE workspace for %zu states: out of memory", n);
  return NULL;
}

void flapdyn_ode_free(flapdyn_ode *w) {
  if (w == NULL) return;
  if (w->e) gsl_odeiv2_evolve_free(w->e);
  if (w->c) gsl_odeiv2_control_free(w->c);
  if (w->s) gsl_odeiv2_step_free(w->s);
  free(w->y);
  free(w->yerr);
  free(w->dk);
  free(w->sg);
  free(w);
}

/* Non-finite or absurdly large state -> index+1 of the first bad one, else 0. */
static size_t bad_state(size_t n, const double *y) {
  for (size_t i = 0; i < n; i++)
    if (!isfinite(y[i]) || fabs(y[i]) > 1e150) return i + 1;
  return 0;
}

static int fail_f(flapdyn_ode *w, double t, flapdyn_err *err) {
  int st = w->status;
  if (st == FLAPDYN_EBADFUNC || st == FLAPDYN_EINTR) return st; /* message left to the caller */
  if (err != NULL && err->code == st && err->msg[0] != '\0') return st; /* rhs wrote one */
  return flapdyn_fail(err, st, "right-hand side failed at t = %.9g s: %s", t,
                      flapdyn_strerror(st));
}

/* After each accepted step to tc (w->y the state): the step hook, whose
   non-zero return stops the run (EBADFUNC, or the right-hand side's own
   failure), and a progress report every 64 steps over [t0, t0 + span]. */
static int after_step(flapdyn_ode *w, double tc, double t0, double span, size_t *since_progress,
                      flapdyn_ode_stats *stats, flapdyn_progress *progress, flapdyn_err *err) {
  const flapdyn_ode_opts *o = &w->o;
  if (o->on_step != NULL && o->on_step(tc, w->y, w->ctx) != 0) {
    stats->t = tc;
    if (w->status != FLAPDYN_OK) return fail_f(w, tc, err);
    return flapdyn_fail(err, FLAPDYN_EBADFUNC, "step hook stopped at t = %.9g s", tc);
  }
  if (progress != NULL && progress->fn != NULL && ++*since_progress >= 64) {
    *since_progress = 0;
    progress->fn((size_t)(1000.0 * (tc - t0) / span), 1000, progress->ctx);
  }
  return FLAPDYN_OK;
}

/* dst = y + h sum_j a[j] K[j] over the non-zero a[j], j < s, vectorised
   along the state (the K rows are contiguous; GCC's default -O2 cost
   model leaves loops of unknown length scalar); y NULL: 0 */
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("vect-cost-model=dynamic")))
#endif
static void dp_combine(size_t n, int s, const double *a, double h, double *const *K,
                       const double *y, double *dst) {
  if (y != NULL) memcpy(dst, y, sizeof(double) * n);
  else memset(dst, 0, sizeof(double) * n);
  for (int j = 0; j < s; j++) {
    if (a[j] == 0) continue;
    const double c = h * a[j], *kj = K[j];
    for (size_t i = 0; i < n; i++) dst[i] += c * kj[i];
  }
}

/* the dense output of a step from (tc, y) of length hs (rows F, 7 x n) at
   tc + x hs */
static void dense_at(size_t n, const double *F, const double *y, double x, double *out) {
  double x1 = 1 - x;
  for (size_t i = 0; i < n; i++) {
    double v = F[6 * n + i];
    v = F[5 * n + i] + x * v;
    v = F[4 * n + i] + x1 * v;
    v = F[3 * n + i] + x * v;
    v = F[2 * n + i] + x1 * v;
    v = F[n + i] + x * v;
    v = F[i] + x1 * v;
    out[i] = y[i] + x * v;
  }
}

static double gmin(size_t m, const double *g) {
  double v = g[0];
  for (size_t i = 1; i < m; i++) v = g[i] < v ? g[i] : v;
  return v;
}

/* The earliest sign change of a g_i in (tc, tnew] on the dense output, to a
   few ulps of t: the event time, with gb = g there (some g_i < 0) and yb the
   state there.  At tc every g_i >= 0 (g0), at tnew some g_i < 0 (g1).  The
   bracket [a, b] keeps every g_i >= 0 at a and some g_i < 0 at b; each trial
   point is the secant point of the switch j that the straight lines between
   a and b put first (regula falsi on g_j with Anderson and Bjorck's weights;
   a bisection every 8th trial), so that the switches that just flipped at tc
   (g_i ~ 0 there) do not slow it down. */
static double locate(flapdyn_ode *w, const double *F, double tc, double hs, double tnew,
                     const double *g0, const double *g1, double *gb, double *yb) {
  const flapdyn_ode_switches *sw = w->o.switches;
  const size_t m = sw->m, n = w->n;
  double *ga = w->sg + 2 * m, *gc = w->sg + 4 * m, *yc = w->sg + 5 * m;
  double a = tc, b = tnew;
  memcpy(ga, g0, sizeof(double) * m);
  memcpy(gb, g1, sizeof(double) * m);
  size_t jprev = m;
  int side = 0;
  double wa = 1, wb = 1;
  for (int it = 0; it < 200; it++) {
    double tol = 4 * DBL_EPSILON * fmax(fabs(a), fabs(b));
    if (!(b - a > tol)) break;
    size_t j = m;
    double xj = INFINITY;
    for (size_t i = 0; i < m; i++)
      if (gb[i] < 0) {
        double gi = ga[i] > 0 ? ga[i] : 0, x = gi / (gi - gb[i]);
        if (x < xj) {
          xj = x;
          j = i;
        }
      }
    if (j != jprev) {
      jprev = j;
      side = 0;
      wa = wb = 1;
    }
    double c = a + xj * (b - a);
    if (side != 0) {
      double fa = wa * (ga[j] > 0 ? ga[j] : 0), fb = wb * gb[j];
      c = b - fb * (b - a) / (fb - fa);
    }
    double lo = a + 0.5 * tol, hi = b - 0.5 * tol;
    if (!(c > lo)) c = lo;
    if (!(c < hi)) c = hi;
    if (it % 8 == 7) c = 0.5 * (a + b);
    dense_at(n, F, w->y, (c - tc) / hs, yc);
    sw->eval(c, yc, gc, w->ctx);
    if (gmin(m, gc) < 0) { /* the earliest switch is before c */
      if (gc[j] < 0 && side < 0) {
        double q = 1 - gc[j] / gb[j];
        wa *= q > 0 ? q : 0.5;
      }
      side = -1;
      b = c;
      memcpy(gb, gc, sizeof(double) * m);
    } else {
      if (side > 0) {
        double q = 1 - gc[j] / ga[j];
        wb *= q > 0 ? q : 0.5;
      }
      side = 1;
      a = c;
      memcpy(ga, gc, sizeof(double) * m);
    }
  }
  dense_at(n, F, w->y, (b - tc) / hs, yb);
  return b;
}

/* flapdyn_ode_run's loop for dop853: free steps, the output times by the
   dense output, the breakpoints and the last time stepped to. */
static int run_dop853(flapdyn_ode *w, size_t nt, const double *t, double *Y,
                      flapdyn_ode_stats *stats, flapdyn_progress *progress, flapdyn_err *err) {
  const flapdyn_ode_opts *o = &w->o;
  const size_t n = w->n;
  double *K[16];
  for (int s = 0; s < 16; s++) K[s] = w->dk + (size_t)s * n;
  double *yn = w->dk + 16 * n, *yt = w->dk + 17 * n, *F = w->dk + 18 * n;
  double *y = w->y;
  void *ctx = w->ctx;
  const double span = t[nt - 1] - t[0];
  double h = o->h > 0 ? o->h : 1e-6 * span;
  const size_t max_steps = o->max_steps ? o->max_steps : 10000000;
  size_t ib = 0; /* next breakpoint */
  while (ib < o->nbreaks && o->breaks[ib] <= t[0]) ib++;
  double tc = t[0];
  const flapdyn_ode_switches *sw = o->switches;
  double *g0 = NULL, *g1 = NULL, *gb = NULL, *yb = NULL;
  if (sw != NULL) {
    g0 = w->sg;
    g1 = w->sg + sw->m;
    gb = w->sg + 3 * sw->m;
    yb = yt; /* the stage state is free once a step is accepted */
    sw->reset(tc, y, ctx);
    sw->eval(tc, y, g0, ctx);
  }
  int st = w->f(tc, y, K[0], ctx);
  if (st) {
    w->status = st;
    stats->t = tc;
    return fail_f(w, tc, err);
  }
  size_t k = 1, since_progress = 0;
  int rejected = 0, retries = 0;
  while (k < nt) {
    double tend = t[nt - 1];
    int at_break = 0;
    if (ib < o->nbreaks && o->breaks[ib] < tend) {
      tend = o->breaks[ib];
      at_break = 1;
    }
    if (flapdyn_interrupted()) {
      stats->t = tc;
      return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted!");
    }
    if (stats->steps >= max_steps) {
      stats->t = tc;
      return flapdyn_fail(err, FLAPDYN_ESTEP, "step limit of %zu steps reached at t = %.9g s",
                          max_steps, tc);
    }
    if (o->hmax > 0 && h > o->hmax) h = o->hmax;
    double hs = h;
    int last = 0;
    if (tc + 1.01 * hs >= tend) {
      hs = tend - tc;
      last = 1;
    }
    if (!(hs > 10 * (nextafter(tc, INFINITY) - tc))) {
      stats->t = tc;
      return flapdyn_fail(err, FLAPDYN_ESTEP,
                          "step-size failure at t = %.9g s (step %.3g s underflowed; "
                          "the problem may be stiff or singular there)",
                          tc, hs);
    }
    /* stages 1..11 and the 8th-order solution */
    for (int s = 1; s <= 12; s++) {
      dp_combine(n, s, dp_a[s], hs, K, y, s < 12 ? yt : yn);
      if (s < 12 && (st = w->f(tc + dp_c[s] * hs, yt, K[s], ctx))) {
        w->status = st;
        stats->t = tc;
        return fail_f(w, tc, err);
      }
    }
    /* error: Hairer's 5th/3rd-order combination, per component (the
       estimates in the first two dense-output rows, free until the step is
       accepted) */
    double *E5 = F, *E3 = F + n;
    memset(E5, 0, sizeof(double) * 2 * n);
    for (int j = 0; j < 12; j++) {
      if (dp_e5[j] == 0 && dp_e3[j] == 0) continue;
      const double c5 = dp_e5[j], c3 = dp_e3[j], *kj = K[j];
      for (size_t i = 0; i < n; i++) {
        E5[i] += c5 * kj[i];
        E3[i] += c3 * kj[i];
      }
    }
    double errn = 0;
    for (size_t i = 0; i < n; i++) {
      double e5 = E5[i], e3 = E3[i];
      double sc = o->atol + o->rtol * fmax(fabs(y[i]), fabs(yn[i]));
      double den = sqrt(e5 * e5 + 0.01 * e3 * e3);
      double d = den > 0 ? fabs(hs) * (e5 * e5 / den) / sc : 0;
      if (!(d <= errn)) errn = d; /* (NaN propagates) */
    }
    if (!(errn <= 1) || bad_state(n, yn)) {
      stats->failed++;
      rejected = 1;
      if (!isfinite(errn) || bad_state(n, yn)) {
        /* a state that overflows: retry 16x shorter; only one that overflows
           on ever shorter steps is a blow-up */
        if (++retries > 40) {
          size_t bad = bad_state(n, yn);
          stats->t = tc;
          return flapdyn_fail(err, FLAPDYN_ENONFINITE,
                              "state %zu became %s at t = %.9g s (blow-up after t = %.9g s)",
                              bad ? bad : 1, bad && isfinite(yn[bad - 1]) ? "larger than 1e150"
                                                                          : "non-finite",
                              tc + hs, tc);
        }
        h = hs / 16;
      } else
        h = hs * fmax(0.2, 0.9 * pow(errn, -0.125));
      continue;
    }
    retries = 0;
    double tnew = last ? tend : tc + hs;
    if ((st = w->f(tnew, yn, K[12], ctx))) {
      w->status = st;
      stats->t = tnew;
      return fail_f(w, tnew, err);
    }
    /* a mode switch inside the step: end the step at the earliest one */
    int ev = 0;
    if (sw != NULL) {
      sw->eval(tnew, yn, g1, ctx);
      for (size_t i = 0; i < sw->m && !ev; i++) ev = g1[i] < 0;
    }
    /* output times inside the step, or an event: the dense output */
    if (t[k] < tnew || ev) {
      for (int s = 13; s <= 15; s++) {
        dp_combine(n, s, dp_a[s], hs, K, y, yt);
        if ((st = w->f(tc + dp_c[s] * hs, yt, K[s], ctx))) {
          w->status = st;
          stats->t = tc;
          return fail_f(w, tc, err);
        }
      }
      for (size_t i = 0; i < n; i++) {
        double dy = yn[i] - y[i];
        F[i] = dy;
        F[n + i] = hs * K[0][i] - dy;
        F[2 * n + i] = 2 * dy - hs * (K[12][i] + K[0][i]);
      }
      for (int r = 0; r < 4; r++) dp_combine(n, 16, dp_d[r], hs, K, NULL, F + (3 + r) * n);
    }
    double te = ev ? locate(w, F, tc, hs, tnew, g0, g1, gb, yb) : tnew;
    for (; k < nt && t[k] < te; k++) dense_at(n, F, y, (t[k] - tc) / hs, Y + k * n);
    if (ev) {
      /* restart at the event with the modes that are right after it */
      for (; k < nt && t[k] == te; k++) memcpy(Y + k * n, yb, sizeof(double) * n);
      memcpy(y, yb, sizeof(double) * n);
      for (size_t i = 0; i < sw->m; i++) {
        if (gb[i] < 0) sw->flip(i, ctx);
        g0[i] = fabs(gb[i]);
      }
      stats->events++;
      if ((st = w->f(te, y, K[0], ctx))) {
        w->status = st;
        stats->t = te;
        return fail_f(w, te, err);
      }
      if (te < tnew) last = 0;
    } else {
      for (; k < nt && t[k] == tnew; k++) memcpy(Y + k * n, yn, sizeof(double) * n);
      memcpy(y, yn, sizeof(double) * n);
      double *f0 = K[0]; /* the last stage is the next step's first */
      K[0] = K[12];
      K[12] = f0;
      if (sw != NULL) {
        double *gt = g0;
        g0 = g1;
        g1 = gt;
      }
    }
    tc = te;
    stats->steps++;
    if ((st = after_step(w, tc, t[0], span, &since_progress, stats, progress, err))) return st;
    double fac = errn > 0 ? fmin(10.0, 0.9 * pow(errn, -0.125)) : 10.0;
    if (rejected || ev) fac = fmin(fac, 1.0); /* no growth past a rejection or an event */
    rejected = 0;
    double hnext = hs * fac;
    if (last && hnext < h) hnext = fmin(h, fac * h); /* a step cut short to land on tend */
    h = hnext;
    if (last && at_break) ib++;
  }
  stats->t = tc;
  if (progress != NULL && progress->fn != NULL) progress->fn(1000, 1000, progress->ctx);
  return FLAPDYN_OK;
}

int flapdyn_ode_run(flapdyn_ode *w, flapdyn_ode_fn f, void *ctx, const double *y0,
                    size_t nt, const double *t, double *Y, flapdyn_ode_stats *stats,
                    flapdyn_progress *progress, flapdyn_err *err) {
  flapdyn_ode_stats st0;
  if (stats == NULL) stats = &st0;
  memset(stats, 0, sizeof *stats);
  if (err != NULL) flapdyn_err_clear(err);
  int rc = flapdyn_check_times(nt, t, err);
  if (rc) return rc;
  size_t n = w->n;
  for (size_t i = 0; i < n; i++)
    if (!isfinite(y0[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "initial state %zu is %g, expected a finite number",
                          i + 1, y0[i]);
  w->f = f;
  w->ctx = ctx;
  w->status = FLAPDYN_OK;
  double *y = w->y;
  memcpy(y, y0, sizeof(double) * n);
  memcpy(Y, y0, sizeof(double) * n);
  if (w->o.method == FLAPDYN_ODE_DOP853) return run_dop853(w, nt, t, Y, stats, progress, err);
  gsl_odeiv2_system sys = {gsl_rhs, NULL, n, w};
  gsl_odeiv2_step_reset(w->s);
  if (w->e) {
    gsl_odeiv2_evolve_reset(w->e);
  }
  const flapdyn_ode_opts *o = &w->o;
  double span = t[nt - 1] - t[0];
  double h = o->h > 0 ? o->h : (o->method == FLAPDYN_ODE_RK4 ? span / 10000 : 1e-6 * span);
  if (o->hmax > 0 && h > o->hmax) h = o->hmax;
  size_t max_steps = o->max_steps ? o->max_steps : 10000000;
  if (o->method == FLAPDYN_ODE_RK4 && span / h > (double)max_steps)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "rk4 with h = %g s over %g s needs %.3g steps, more than max_steps = %zu",
                        h, span, span / h, max_steps);
  size_t ib = 0; /* next breakpoint */
  while (ib < o->nbreaks && o->breaks[ib] <= t[0]) ib++;
  double tc = t[0];
  size_t since_progress = 0;
  int retries = 0; /* overflowing steps retried in a row */
  for (size_t k = 1; k < nt; k++) {
    while (tc < t[k]) {
      double target = t[k];
      int at_break = 0;
      if (ib < o->nbreaks && o->breaks[ib] < target) {
        target = o->breaks[ib];
        at_break = 1;
      }
      while (tc < target) {
        if (flapdyn_interrupted()) {
          stats->t = tc;
          return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted!");
        }
        if (stats->steps >= max_steps) {
          stats->t = tc;
          return flapdyn_fail(err, FLAPDYN_ESTEP,
                              "step limit of %zu steps reached at t = %.9g s", max_steps, tc);
        }
        int g;
        double t_before = tc;
        if (o->method == FLAPDYN_ODE_RK4) {
          double hs = h;
          int last = 0;
          if (tc + hs >= target - 1e-12 * hs) {
            hs = target - tc;
            last = 1;
          }
          g = gsl_odeiv2_step_apply(w->s, tc, hs, y, w->yerr, NULL, NULL, &sys);
          if (g == GSL_SUCCESS) tc = last ? target : tc + hs;
        } else {
          if (o->hmax > 0 && h > o->hmax) h = o->hmax;
          size_t fails0 = w->e->failed_steps;
          memcpy(w->yerr, y, sizeof(double) * n); /* (yerr is rk4's only) */
          g = gsl_odeiv2_evolve_apply(w->e, w->c, w->s, &sys, &tc, target, &h, y);
          stats->failed += w->e->failed_steps - fails0;
          /* A trial step far too long (the first step is 1e-6 of the span:
             1 s for t = 1e6 s) can overflow the state; GSL's error control,
             comparing NaN, accepts it.  Undo it and retry 16x shorter; only a
             state that overflows on ever shorter steps is a blow-up. */
          if (g == GSL_SUCCESS && bad_state(n, y) && retries < 40 && (tc - t_before) / 16 > 0) {
            h = (tc - t_before) / 16;
            memcpy(y, w->yerr, sizeof(double) * n);
            tc = t_before;
            retries++;
            stats->failed++;
            gsl_odeiv2_step_reset(w->s);
            gsl_odeiv2_evolve_reset(w->e);
            continue;
          } else if (g == GSL_SUCCESS)
            retries = 0;
        }
        if (g != GSL_SUCCESS) {
          stats->t = tc;
          if (w->status != FLAPDYN_OK) return fail_f(w, tc, err);
          if (g == GSL_FAILURE)
            return flapdyn_fail(err, FLAPDYN_ESTEP,
                                "step-size failure at t = %.9g s (step %.3g s underflowed; "
                                "the problem may be stiff or singular there)",
                                tc, h);
          return flapdyn_fail(err, FLAPDYN_ESTEP, "integrator failed at t = %.9g s: %s", tc,
                              gsl_strerror(g));
        }
        stats->steps++;
        size_t bad = bad_state(n, y);
        if (bad) {
          stats->t = tc;
          return flapdyn_fail(err, FLAPDYN_ENONFINITE,
                              "state %zu became %s at t = %.9g s (blow-up after t = %.9g s)",
                              bad, isfinite(y[bad - 1]) ? "larger than 1e150" : "non-finite",
                              tc, t_before);
        }
        if ((rc = after_step(w, tc, t[0], span, &since_progress, stats, progress, err)))
          return rc;
      }
      if (at_break) {
        ib++;
        if (w->e) gsl_odeiv2_evolve_reset(w->e);
        gsl_odeiv2_step_reset(w->s);
      }
    }
    memcpy(Y + k * n, y, sizeof(double) * n);
  }
  stats->t = tc;
  if (progress != NULL && progress->fn != NULL) progress->fn(1000, 1000, progress->ctx);
  return FLAPDYN_OK;
}

int flapdyn_ode_solve(size_t n, flapdyn_ode_fn f, void *ctx, const double *y0, size_t nt,
                      const double *t, double *Y, const flapdyn_ode_opts *o,
                      flapdyn_ode_stats *stats, flapdyn_progress *progress,
                      flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  flapdyn_ode *w = flapdyn_ode_alloc(n, o, err);
  if (w == NULL) return err->code;
  int rc = flapdyn_ode_run(w, f, ctx, y0, nt, t, Y, stats, progress, err);
  flapdyn_ode_free(w);
  return rc;
}
