/* flapdyn_insect.c -- stroke factors and analytic derivatives (see flapdyn_insect.h). */
#include "flapdyn_insect.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>

#include "flapdyn_par.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

int flapdyn_beta_chord(double r1, double r2, double *p, double *q, double *r3,
                       flapdyn_err *err) {
  double m = r1, s2 = r2 * r2;
  if (!(isfinite(r1) && isfinite(r2) && m * m < s2 && s2 < m))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "wing shape r1 = %g, r2 = %g admits no chord distribution, expected "
                        "r1^2 < r2^2 < r1", r1, r2);
  /* r1 = p/s, r2^2 = p(p+1)/(s(s+1)) with s = p+q */
  double s = (m - s2) / (s2 - m * m);
  double pp = m * s, qq = s - pp;
  if (p) *p = pp;
  if (q) *q = qq;
  if (r3) *r3 = cbrt(pp * (pp + 1) * (pp + 2) / (s * (s + 1) * (s + 2)));
  return FLAPDYN_OK;
}

#define CHECKPOS(field, what)                                                                  \
  if (!(isfinite(ins->field) && ins->field > 0))                                               \
    return flapdyn_fail(err, isfinite(ins->field) ? FLAPDYN_EINVAL : FLAPDYN_EDOM,            \
                        "insect: field '" #field "' is %g, expected %s", ins->field, what);

int flapdyn_insect_check(const flapdyn_insect *ins, flapdyn_err *err) {
  if (ins == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: NULL");
  CHECKPOS(rho, "a positive air density in kg/m^3");
  CHECKPOS(g, "a positive gravity in m/s^2");
  CHECKPOS(mass, "a positive mass in kg");
  CHECKPOS(Ixx, "a positive moment of inertia in kg m^2");
  CHECKPOS(Iyy, "a positive moment of inertia in kg m^2");
  CHECKPOS(Izz, "a positive moment of inertia in kg m^2");
  if (!isfinite(ins->Ixz))
    return flapdyn_fail(err, FLAPDYN_EDOM, "insect: field 'Ixz' is %g, expected a finite "
                        "product of inertia in kg m^2", ins->Ixz);
  if (!(ins->Ixx * ins->Izz - ins->Ixz * ins->Ixz > 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: field 'Ixz' is %g, expected "
                        "|Ixz| < sqrt(Ixx Izz) = %g (a positive-definite inertia)", ins->Ixz,
                        sqrt(ins->Ixx * ins->Izz));
  if (!isfinite(ins->l1))
    return flapdyn_fail(err, FLAPDYN_EDOM, "insect: field 'l1' is %g, expected a finite "
                        "length in m", ins->l1);
  if (!isfinite(ins->xh))
    return flapdyn_fail(err, FLAPDYN_EDOM, "insect: field 'xh' is %g, expected a finite "
                        "length in m", ins->xh);
  CHECKPOS(R, "a positive length in m");
  CHECKPOS(cbar, "a positive length in m");
  CHECKPOS(n, "a positive frequency in Hz");
  CHECKPOS(rcp, "a centre of pressure in (0, 1]");
  if (ins->rcp > 1)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: field 'rcp' is %g, expected a "
                        "centre of pressure in (0, 1]", ins->rcp);
  CHECKPOS(r1, "a radius of the first moment in (0, 1)");
  CHECKPOS(r2, "a radius of the second moment in (0, 1)");
  CHECKPOS(r3, "a radius of the third moment in (0, 1)");
  if (!(ins->r1 < ins->r2 && ins->r2 < ins->r3 && ins->r3 < 1))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: wing shape r1 = %g, r2 = %g, r3 = %g, "
                        "expected 0 < r1 < r2 < r3 < 1", ins->r1, ins->r2, ins->r3);
  if (!(ins->r2 * ins->r2 < ins->r1))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: field 'r2' is %g, expected r2^2 < r1 "
                        "= %g (no chord distribution has these moments)", ins->r2, ins->r1);
  CHECKPOS(Phi, "a stroke amplitude in (0, 2 pi) rad");
  if (ins->Phi >= 2 * M_PI)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: field 'Phi' is %g rad, expected a "
                        "stroke amplitude in (0, 2 pi) rad", ins->Phi);
  if (!(isfinite(ins->Psi_a) && ins->Psi_a >= 0 && ins->Psi_a <= M_PI / 2))
    return flapdyn_fail(err, isfinite(ins->Psi_a) ? FLAPDYN_EINVAL : FLAPDYN_EDOM,
                        "insect: field 'Psi_a' is %g rad, expected a rotation amplitude in "
                        "[0, pi/2] rad", ins->Psi_a);
  if (ins->aero.kind != FLAPDYN_AERO_DLS99 && ins->aero.kind != FLAPDYN_AERO_TABLE)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "insect: aero kind %d unknown", ins->aero.kind);
  return FLAPDYN_OK;
}

/* ---------------------------------------------------------- stroke factors */

enum { F_LP, F_MQ, F_NR, F_L, F_M, F_XU, F_YV, F_ZW, F_N };

typedef struct fparams {
  double Phi, Psi_a;
  const flapdyn_aero *aero;
  int which;
} fparams;

/* Integrand on the first quarter stroke t^ in [0, 1/4], where w^ >= 0. */
static double integrand(double t, void *vp) {
  const fparams *p = vp;
  double c = cos(2 * M_PI * t);
  double w = 2 * M_PI * c;                    /* w^ */
  double phi = 0.5 * p->Phi * sin(2 * M_PI * t);
  double alpha = M_PI / 2 - p->Psi_a * fabs(c);
  double cl, cd, dcl;
  flapdyn_aero_eval(p->aero, alpha, &cl, &cd, &dcl);
  double c2 = cos(phi) * cos(phi), s2 = sin(phi) * sin(phi);
  switch (p->which) {
  case F_LP: return fabs(dcl) * c2 * w;
  case F_MQ: return fabs(dcl) * s2 * w;
  case F_NR: return cd * w;
  case F_L: return cl * w * w * cos(phi);
  case F_M: return cl * w * w;
  case F_XU: return cd * c2 * w;
  case F_YV: return cd * s2 * w;
  default: return fabs(dcl) * w;
  }
}

/* All eight integrands at t^ (one evaluation of the coefficients). */
static void integrands(const fparams *p, double t, double out[F_N]) {
  double c = cos(2 * M_PI * t);
  double w = 2 * M_PI * c;
  double phi = 0.5 * p->Phi * sin(2 * M_PI * t);
  double alpha = M_PI / 2 - p->Psi_a * fabs(c);
  double cl, cd, dcl;
  flapdyn_aero_eval(p->aero, alpha, &cl, &cd, &dcl);
  double cp = cos(phi), sp = sin(phi), c2 = cp * cp, s2 = sp * sp, adcl = fabs(dcl);
  out[F_LP] = adcl * c2 * w;
  out[F_MQ] = adcl * s2 * w;
  out[F_NR] = cd * w;
  out[F_L] = cl * w * w * cp;
  out[F_M] = cl * w * w;
  out[F_XU] = cd * c2 * w;
  out[F_YV] = cd * s2 * w;
  out[F_ZW] = adcl * w;
}

#define NLO 12
#define NHI 20
/* Fast path: fixed NLO- and NHI-point Gauss-Legendre rules on every smooth
   piece between break points, all eight integrands at once.  Returns 1 and
   the NHI-point values if the two rules agree to the tolerance, else 0 (the
   caller then runs adaptive QAGP). */
static int fixed_rule(const fparams *p, const double *bp, size_t nb, double v[F_N], double *emax) {
  double xl[NLO], wl[NLO], xh[NHI], wh[NHI];
  /* GSL's precomputed Gauss-Legendre tables (n <= 20 are stored, not computed) */
  gsl_integration_glfixed_table *tl = gsl_integration_glfixed_table_alloc(NLO);
  gsl_integration_glfixed_table *th = gsl_integration_glfixed_table_alloc(NHI);
  if (tl == NULL || th == NULL) {
    if (tl) gsl_integration_glfixed_table_free(tl);
    if (th) gsl_integration_glfixed_table_free(th);
    return 0;
  }
  for (int i = 0; i < NLO; i++) gsl_integration_glfixed_point(-1, 1, (size_t)i, &xl[i], &wl[i], tl);
  for (int i = 0; i < NHI; i++) gsl_integration_glfixed_point(-1, 1, (size_t)i, &xh[i], &wh[i], th);
  gsl_integration_glfixed_table_free(tl);
  gsl_integration_glfixed_table_free(th);
  double Ilo[F_N] = {0}, Ihi[F_N] = {0}, f[F_N];
  for (size_t s = 0; s + 1 < nb; s++) {
    double a = bp[s], b = bp[s + 1], h = 0.5 * (b - a), m = 0.5 * (a + b);
    for (int i = 0; i < NLO; i++) {
      integrands(p, m + h * xl[i], f);
      for (int k = 0; k < F_N; k++) Ilo[k] += h * wl[i] * f[k];
    }
    for (int i = 0; i < NHI; i++) {
      integrands(p, m + h * xh[i], f);
      for (int k = 0; k < F_N; k++) Ihi[k] += h * wh[i] * f[k];
    }
  }
  double e = 0;
  for (int k = 0; k < F_N; k++) {
    double d = fabs(Ihi[k] - Ilo[k]);
    if (!(d <= 1e-11 * fabs(Ihi[k]) + 1e-14)) return 0;
    if (d > e) e = d;
    v[k] = 4 * Ihi[k];
  }
  *emax = 4 * e;
  return 1;
}

/* Break points of the integrands in t^ on (0, 1/4): where alpha(t^) crosses a
   table knot or a zero of dC_L/dalpha (the kink of |dC_L/dalpha|).  alpha(t^)
   = pi/2 - Psi_a cos(2 pi t^) is increasing there. */
static size_t breakpoints(double Psi_a, const flapdyn_aero *a, double *bp, size_t max) {
  size_t nb = 0;
  bp[nb++] = 0.0;
  if (Psi_a > 0) {
    double alo = M_PI / 2 - Psi_a, ahi = M_PI / 2;
    double cand[2 * FLAPDYN_AERO_MAXPTS + 8];
    size_t nc = 0;
    if (a->kind == FLAPDYN_AERO_DLS99) {
      cand[nc++] = (90.0 + 7.2) / 2.13 * M_PI / 180; /* dC_L/dalpha = 0 */
    } else {
      for (size_t k = 0; k < a->n; k++) cand[nc++] = a->alpha[k];
      /* zeros of the spline derivative: scan each knot interval, bisect */
      for (size_t k = 0; k + 1 < a->n && nc + 4 < sizeof cand / sizeof *cand; k++) {
        double x0 = a->alpha[k], x1 = a->alpha[k + 1], d0;
        flapdyn_aero_eval(a, x0 + 1e-12 * (x1 - x0), NULL, NULL, &d0);
        for (int j = 1; j <= 8; j++) {
          double xj = x0 + (x1 - x0) * j / 8.0, dj;
          flapdyn_aero_eval(a, j == 8 ? x1 - 1e-12 * (x1 - x0) : xj, NULL, NULL, &dj);
          if ((d0 < 0) != (dj < 0)) {
            double lo = xj - (x1 - x0) / 8.0, hi = xj;
            for (int it = 0; it < 60; it++) {
              double mid = 0.5 * (lo + hi), dm, dl;
              flapdyn_aero_eval(a, mid, NULL, NULL, &dm);
              flapdyn_aero_eval(a, lo, NULL, NULL, &dl);
              if ((dl < 0) == (dm < 0)) lo = mid; else hi = mid;
            }
            cand[nc++] = 0.5 * (lo + hi);
            if (nc + 4 >= sizeof cand / sizeof *cand) break;
          }
          d0 = dj;
        }
      }
    }
    /* sort candidates (insertion; few) and map to t^ */
    for (size_t i = 1; i < nc; i++)
      for (size_t j = i; j > 0 && cand[j - 1] > cand[j]; j--) {
        double tmp = cand[j]; cand[j] = cand[j - 1]; cand[j - 1] = tmp;
      }
    for (size_t i = 0; i < nc && nb + 1 < max; i++) {
      if (!(cand[i] > alo && cand[i] < ahi)) continue;
      double t = acos((M_PI / 2 - cand[i]) / Psi_a) / (2 * M_PI);
      if (t > bp[nb - 1] + 1e-12 && t < 0.25 - 1e-12) bp[nb++] = t;
    }
  }
  bp[nb++] = 0.25;
  return nb;
}

static int factors(double Phi, double Psi_a, const flapdyn_aero *aero, flapdyn_factors *G,
                   flapdyn_err *err);

int flapdyn_stroke_factors(double Phi, double Psi_a, const flapdyn_aero *aero,
                           flapdyn_factors *G, flapdyn_err *err) {
  flapdyn_gsl_init(); /* GSL's default handler aborts; we return codes */
  return factors(Phi, Psi_a, aero, G, err);
}

/* The work of flapdyn_stroke_factors; the GSL handler is already off
   (flapdyn_gsl_init). */
static int factors(double Phi, double Psi_a, const flapdyn_aero *aero, flapdyn_factors *G,
                   flapdyn_err *err) {
  if (!(isfinite(Phi) && Phi > 0 && Phi < 2 * M_PI))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "stroke factors: Phi is %g rad, expected (0, 2 pi)", Phi);
  if (!(isfinite(Psi_a) && Psi_a >= 0 && Psi_a <= M_PI / 2))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "stroke factors: Psi_a is %g rad, expected [0, pi/2]",
                        Psi_a);
  if (aero == NULL || G == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "stroke factors: NULL");
  enum { LIMIT = 4 * FLAPDYN_AERO_MAXPTS + 200 };
  double bp[3 * FLAPDYN_AERO_MAXPTS + 4];
  size_t nb = breakpoints(Psi_a, aero, bp, sizeof bp / sizeof *bp);
  double v[F_N], emax = 0;
  fparams fp = {Phi, Psi_a, aero, 0};
  if (fixed_rule(&fp, bp, nb, v, &emax)) goto done;
  gsl_integration_workspace *ws = gsl_integration_workspace_alloc(LIMIT);
  if (ws == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "stroke factors: out of memory");
  gsl_function F = {integrand, &fp};
  static const char *names[F_N] = {"G_Lp", "G_Mq", "G_Nr", "G_L", "G_M", "G_Xu", "G_Yv", "G_Zw"};
  for (int k = 0; k < F_N; k++) {
    double r, e;
    fp.which = k;
    /* QAGP: adaptive Gauss-Kronrod with the kinks as break points */
    int st = gsl_integration_qagp(&F, bp, nb, 1e-15, 1e-11, LIMIT, ws, &r, &e);
    /* a roundoff report at this tolerance still has a tiny error estimate */
    if (st == GSL_EROUND && e <= 1e-8 * fabs(r) + 1e-15) st = GSL_SUCCESS;
    if (st != GSL_SUCCESS) {
      gsl_integration_workspace_free(ws);
      return flapdyn_fail(err, FLAPDYN_ENOCONV, "stroke factors: quadrature of %s failed (%s)",
                          names[k], gsl_strerror(st));
    }
    v[k] = 4 * r;
    if (4 * e > emax) emax = 4 * e;
  }
  gsl_integration_workspace_free(ws);
done:
  G->Lp = v[F_LP]; G->Mq = v[F_MQ]; G->Nr = v[F_NR]; G->L = v[F_L]; G->M = v[F_M];
  G->Xu = v[F_XU]; G->Yv = v[F_YV]; G->Zw = v[F_ZW];
  G->abserr = emax;
  return FLAPDYN_OK;
}

/* ---------------------------------------------------------- derivatives */

static void derivs_from(const flapdyn_insect *s, const flapdyn_factors *G, flapdyn_derivs *d) {
  double K = s->rho * pow(s->R, 4) * s->cbar * s->r2 * s->r2 * s->rcp;
  double K1 = s->rho * s->R * s->R * s->cbar * s->r1;
  double Phi = s->Phi, n = s->n;
  d->K = K;
  d->K1 = K1;
  d->Lp = -0.5 * K * Phi * n * G->Lp;
  d->Mq = -0.5 * K * Phi * n * G->Mq;
  d->Nr = -K * Phi * n * G->Nr;
  d->L_dPhi = 0.5 * K * n * n * Phi * G->L;
  d->M_barPhi = 0.25 * K * n * n * Phi * Phi * G->M;
  d->N_dTheta = d->M_barPhi;
  d->Xu = -K1 * Phi * n * G->Xu;
  d->Yv = -K1 * Phi * n * G->Yv;
  d->Zw = -0.5 * K1 * Phi * n * G->Zw;
  d->Mu = s->l1 * d->Xu;
  d->Lv = -s->l1 * d->Yv;
  d->lift = 0.25 * s->rho * pow(s->R, 3) * s->cbar * s->r2 * s->r2 * Phi * Phi * n * n * G->M;
}

int flapdyn_insect_derivatives(const flapdyn_insect *ins, const flapdyn_factors *G,
                               flapdyn_derivs *d, flapdyn_err *err) {
  int st = flapdyn_insect_check(ins, err);
  if (st) return st;
  if (d == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "derivatives: NULL output");
  flapdyn_factors g;
  if (G == NULL) {
    st = flapdyn_stroke_factors(ins->Phi, ins->Psi_a, &ins->aero, &g, err);
    if (st) return st;
    G = &g;
  }
  derivs_from(ins, G, d);
  return FLAPDYN_OK;
}

const char *const flapdyn_batch_fields[FLAPDYN_B_NFIELDS] = {
  "rho", "mass", "l1", "R", "cbar", "r1", "r2", "r3", "rcp", "Phi", "n", "Psi_a"};

typedef struct bjob {
  const flapdyn_insect *base;
  const double *const *cols;
  flapdyn_derivs *d;
} bjob;

/* A thread's copy of the insect (the aero table is large) and its last
   stroke factors (recomputed only when Phi or Psi_a change). */
typedef struct blocal {
  flapdyn_insect s;
  flapdyn_factors G;
  double gPhi, gPsi; /* the (Phi, Psi_a) of G, once have_G */
  int have_G;
} blocal;

static int batch_init(void **local, flapdyn_err *err, void *v) {
  blocal *l = malloc(sizeof *l);
  if (l == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "derivatives batch: out of memory");
  l->s = *((const bjob *)v)->base;
  l->gPhi = l->gPsi = 0;
  l->have_G = 0;
  *local = l;
  return FLAPDYN_OK;
}

static void batch_fini(void *local, void *v) { free(local); }

/* Items [lo, hi) on one thread (flapdyn_par_for's body). */
static int batch_items(size_t lo, size_t hi, void *local, flapdyn_err *err, void *v) {
  const bjob *j = v;
  blocal *l = local;
  flapdyn_insect *s = &l->s;
  double *field[FLAPDYN_B_NFIELDS] = {&s->rho, &s->mass, &s->l1, &s->R, &s->cbar, &s->r1,
                                      &s->r2, &s->r3, &s->rcp, &s->Phi, &s->n, &s->Psi_a};
  const double *const *cols = j->cols;
  int r3follows = (cols[FLAPDYN_B_R1] || cols[FLAPDYN_B_R2]) && !cols[FLAPDYN_B_R3];
  for (size_t i = lo; i < hi; i++) {
    for (int f = 0; f < FLAPDYN_B_NFIELDS; f++)
      if (cols[f]) *field[f] = cols[f][i];
    flapdyn_err e;
    int st = r3follows ? flapdyn_beta_chord(s->r1, s->r2, NULL, NULL, &s->r3, &e) : FLAPDYN_OK;
    if (st == FLAPDYN_OK) st = flapdyn_insect_check(s, &e);
    if (st == FLAPDYN_OK && (!l->have_G || s->Phi != l->gPhi || s->Psi_a != l->gPsi)) {
      st = factors(s->Phi, s->Psi_a, &s->aero, &l->G, &e);
      l->gPhi = s->Phi;
      l->gPsi = s->Psi_a;
      l->have_G = st == FLAPDYN_OK;
    }
    if (st) return flapdyn_fail(err, st, "item %zu: %s", i + 1, e.msg);
    derivs_from(s, &l->G, &j->d[i]);
  }
  return FLAPDYN_OK;
}

int flapdyn_derivatives_batch(const flapdyn_insect *base, size_t count,
                              const double *const cols[FLAPDYN_B_NFIELDS], flapdyn_derivs *d,
                              const flapdyn_progress *prog, flapdyn_err *err) {
  if (base == NULL || cols == NULL || (count > 0 && d == NULL))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "derivatives batch: NULL argument");
  int st = flapdyn_insect_check(base, err);
  if (st) return st;
  flapdyn_gsl_init(); /* before any thread runs a quadrature */
  /* Threads only pay when the stroke factors are recomputed often. */
  int varies = cols[FLAPDYN_B_PHI] != NULL || cols[FLAPDYN_B_PSI_A] != NULL;
  bjob j = {base, cols, d};
  flapdyn_par_spec ps = {count, 256, varies && count >= 512 ? 0 : 1, batch_init, batch_items,
                         batch_fini, &j, prog};
  return flapdyn_par_for(&ps, NULL, err);
}

/* ------------------------------------------------------------ mass properties */

int flapdyn_insect_body_mass(size_t n, const flapdyn_ellipsoid *e, double chi0,
                             flapdyn_mass_props *mp, double *part_mass, flapdyn_err *err) {
  if (n == 0 || e == NULL || mp == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "body has %zu ellipsoids, expected at least one", n);
  if (!(isfinite(chi0) && fabs(chi0) <= M_PI / 2))
    return flapdyn_fail(err, isfinite(chi0) ? FLAPDYN_EINVAL : FLAPDYN_EDOM,
                        "field 'chi0' is %g, expected a body angle in [-pi/2, pi/2]", chi0);
  double m = 0, ms = 0;
  for (size_t i = 0; i < n; i++) {
    const flapdyn_ellipsoid *p = &e[i];
    const double ax[3] = {p->a, p->b, p->c};
    const char *names = "abc";
    for (int k = 0; k < 3; k++)
      if (!(isfinite(ax[k]) && ax[k] > 0))
        return flapdyn_fail(err, isfinite(ax[k]) ? FLAPDYN_EINVAL : FLAPDYN_EDOM,
                            "body[%zu]: field '%c' is %g, expected a positive semi-axis in m",
                            i + 1, names[k], ax[k]);
    if (!isfinite(p->s))
      return flapdyn_fail(err, FLAPDYN_EDOM, "body[%zu]: field 's' is %g, expected a position "
                          "in m along the body axis", i + 1, p->s);
    double mi;
    if (p->mass != 0) {
      if (!(isfinite(p->mass) && p->mass > 0) || p->density != 0)
        return flapdyn_fail(err, FLAPDYN_EINVAL, "body[%zu]: field 'mass' is %g (density %g), "
                            "expected a positive mass in kg and no density", i + 1, p->mass,
                            p->density);
      mi = p->mass;
    } else {
      if (!(isfinite(p->density) && p->density > 0))
        return flapdyn_fail(err, FLAPDYN_EINVAL, "body[%zu]: field 'density' is %g, expected a "
                            "positive density in kg/m^3 (or give mass)", i + 1, p->density);
      mi = p->density * 4 / 3 * M_PI * p->a * p->b * p->c;
    }
    if (part_mass) part_mass[i] = mi;
    m += mi;
    ms += mi * p->s;
  }
  if (!(isfinite(m) && isfinite(ms)))
    return flapdyn_fail(err, FLAPDYN_EDOM, "body: total mass %g kg, expected a finite one", m);
  double sbar = ms / m, Il = 0, Ilat = 0, Iv = 0;
  for (size_t i = 0; i < n; i++) {
    const flapdyn_ellipsoid *p = &e[i];
    double mi = p->mass != 0 ? p->mass : p->density * 4 / 3 * M_PI * p->a * p->b * p->c;
    double d2 = (p->s - sbar) * (p->s - sbar);
    Il += mi * (p->b * p->b + p->c * p->c) / 5;
    Ilat += mi * (p->a * p->a + p->c * p->c) / 5 + mi * d2;
    Iv += mi * (p->a * p->a + p->b * p->b) / 5 + mi * d2;
  }
  double c = cos(chi0), s = sin(chi0);
  mp->mass = m;
  mp->s_cg = sbar;
  mp->I_long = Il;
  mp->I_lat = Ilat;
  mp->I_vert = Iv;
  mp->Ixx = Il * c * c + Iv * s * s;
  mp->Izz = Il * s * s + Iv * c * c;
  mp->Iyy = Ilat;
  mp->Ixz = (Iv - Il) * s * c;
  mp->cg[0] = sbar * c;
  mp->cg[1] = 0;
  mp->cg[2] = sbar * s;
  if (!(isfinite(Il) && isfinite(Ilat) && isfinite(Iv)))
    return flapdyn_fail(err, FLAPDYN_EDOM, "body: moments of inertia %g, %g, %g kg m^2, "
                        "expected finite ones", Il, Ilat, Iv);
  return FLAPDYN_OK;
}

int flapdyn_insect_chord_moments(size_t n, const double *r, const double *c, double *cbar,
                                 double *r1, double *r2, double *r3, flapdyn_err *err) {
  if (n < 2 || r == NULL || c == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "chord: %zu points, expected at least 2", n);
  for (size_t i = 0; i < n; i++) {
    if (!(r[i] >= 0 && r[i] <= 1 && (i == 0 || r[i] > r[i - 1])))
      return flapdyn_fail(err, FLAPDYN_EINVAL, "chord: r[%zu] is %g, expected strictly "
                          "ascending fractions of R in [0, 1]", i + 1, r[i]);
    if (!(c[i] >= 0 && isfinite(c[i])))
      return flapdyn_fail(err, FLAPDYN_EINVAL, "chord: c[%zu] is %g, expected a chord >= 0 in m",
                          i + 1, c[i]);
  }
  if (r[0] != 0 || r[n - 1] != 1)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "chord: r runs from %g to %g, expected 0 to 1",
                        r[0], r[n - 1]);
  double mom[4] = {0, 0, 0, 0};
  for (size_t i = 0; i + 1 < n; i++) {
    double b = (c[i + 1] - c[i]) / (r[i + 1] - r[i]);
    double a = c[i] - b * r[i];
    for (int k = 0; k <= 3; k++) {
      double x1 = r[i + 1], x0 = r[i];
      double F1 = a * pow(x1, k + 1) / (k + 1) + b * pow(x1, k + 2) / (k + 2);
      double F0 = a * pow(x0, k + 1) / (k + 1) + b * pow(x0, k + 2) / (k + 2);
      mom[k] += F1 - F0;
    }
  }
  if (!(mom[0] > 0) || !isfinite(mom[0]))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "chord: the wing has no area (all chords 0)");
  if (cbar) *cbar = mom[0];
  if (r1) *r1 = mom[1] / mom[0];
  if (r2) *r2 = sqrt(mom[2] / mom[0]);
  if (r3) *r3 = cbrt(mom[3] / mom[0]);
  return FLAPDYN_OK;
}
