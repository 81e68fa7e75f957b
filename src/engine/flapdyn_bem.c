/* flapdyn_bem.c -- quasi-steady blade-element model (see flapdyn_bem.h). */
#include "flapdyn_bem.h"
#include "flapdyn_bem_strips.h"
#include "flapdyn_vmath.h"

/* fused multiply-adds in the strip loops and series (ISO C mode turns
   contraction off) */
#pragma GCC optimize("fp-contract=fast")

#include <math.h>
#include <string.h>

#include <gsl/gsl_deriv.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_roots.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void cheb_fit(const flapdyn_aero *a, int which, double *c);

int flapdyn_bem_init(flapdyn_bem *b, const flapdyn_insect *ins, flapdyn_err *err) {
  if (b == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "bem: NULL workspace");
  int st = flapdyn_insect_check(ins, err);
  if (st) return st;
  double p, q, r3;
  st = flapdyn_beta_chord(ins->r1, ins->r2, &p, &q, &r3, err);
  if (st) return st;
  flapdyn_gsl_init();
  /* Gauss-Jacobi on [0, 1] with weight (1-x)^(q-1) x^(p-1) */
  gsl_integration_fixed_workspace *w =
      gsl_integration_fixed_alloc(gsl_integration_fixed_jacobi, FLAPDYN_BEM_STRIPS, 0.0, 1.0,
                                  q - 1, p - 1);
  if (w == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "bem: Gauss-Jacobi rule failed "
                                     "(p = %g, q = %g)", p, q);
  const double *x = gsl_integration_fixed_nodes(w), *wt = gsl_integration_fixed_weights(w);
  double sum = 0;
  for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) sum += wt[k];
  for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
    b->rs[k] = x[k];
    b->ws[k] = wt[k] / sum;
  }
  gsl_integration_fixed_free(w);
  gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(FLAPDYN_BEM_TPTS);
  if (t == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "bem: out of memory");
  for (int i = 0; i < FLAPDYN_BEM_TPTS; i++)
    gsl_integration_glfixed_point(0.0, 0.5, (size_t)i, &b->tx[i], &b->tw[i], t);
  gsl_integration_glfixed_table_free(t);
  b->ins = *ins;
  b->r3 = r3;
  for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
    b->rr[k] = ins->R * b->rs[k];
    b->qw[k] = 0.5 * ins->rho * ins->cbar * ins->R * b->ws[k];
    b->lr[k] = b->lr[FLAPDYN_BEM_STRIPS + k] = b->rr[k];
    b->lq[k] = b->lq[FLAPDYN_BEM_STRIPS + k] = b->qw[k];
  }
  for (int h = 0; h < 2; h++) /* half strokes [1/4, 3/4], [3/4, 5/4] */
    for (int i = 0; i < FLAPDYN_BEM_TPTS; i++) {
      double th = 2 * M_PI * (0.25 + 0.5 * h + b->tx[i]), cs = cos(th);
      double ag = M_PI / 2 - fabs(ins->Psi_a * cs);
      double *k = b->tk[h * FLAPDYN_BEM_TPTS + i];
      k[0] = sin(th);
      k[1] = cs;
      k[2] = cos(ag);
      k[3] = sin(ag);
      k[4] = sin(0.5 * ins->Phi * k[0]);
      k[5] = cos(0.5 * ins->Phi * k[0]);
    }
  b->tk_Phi = ins->Phi;
  b->cheb = ins->aero.kind == FLAPDYN_AERO_DLS99;
  if (b->cheb) {
    cheb_fit(&ins->aero, 0, b->ccl);
    cheb_fit(&ins->aero, 1, b->ccd);
  }
  return FLAPDYN_OK;
}

/* Chebyshev coefficients c[0..N-1] of f on alpha in [0, pi/2] (Gauss-Chebyshev
   nodes, so that f ~ c0/2 + sum c_j T_j(x), x = 4 alpha / pi - 1). */
static void cheb_fit(const flapdyn_aero *a, int which, double *c) {
  const int N = FLAPDYN_BEM_NCHEB;
  double f[FLAPDYN_BEM_NCHEB];
  for (int k = 0; k < N; k++) {
    double x = cos(M_PI * (k + 0.5) / N), cl, cd;
    flapdyn_aero_eval(a, (x + 1) * M_PI / 4, &cl, &cd, NULL);
    f[k] = which ? cd : cl;
  }
  for (int j = 0; j < N; j++) {
    double s = 0;
    for (int k = 0; k < N; k++) s += f[k] * cos(M_PI * j * (k + 0.5) / N);
    c[j] = 2.0 * s / N;
  }
}

/* Both wings at phase th = 2 pi n t; F, M set (not added).

   Geometry of a wing (side +1 left, -1 right): span e_s, stroke tangent e_t
   and stroke-plane normal e_n are orthonormal with e_s x e_t = side e_n.
   The air velocity at radius r is W = A + r B with A = -(V + Om x H) and
   B = -(Om x e_s + phidot e_t) (H the hinge); without its spanwise part it
   is a_t e_t + a_n e_n, a_t = A.e_t + r B.e_t, a_n = A.e_n + r B.e_n.  The
   plate normal is (-sa sg, ca) and its chord (ca, sa sg) in (e_t, e_n); the
   lift direction e_s x W/|W| = side (-a_n, a_t)/U, turned to the side of the
   normal force.  Each strip is then a handful of flops, an arctangent (the
   angle of attack atan2(|W.n|, |W.chord|)) and the two coefficient series,
   evaluated for all 2 x STRIPS strips together (the loop vectorises); the
   forces sum per wing to F = Ft e_t + Fn e_n and the moments to
   M = H x F + side (Rt e_n - Rn e_t), R. = sum of r dF. */
/* cos and sin of the stroke-plane tilts tau = +-dTheta of the two wings
   (the same at every phase: the average computes them once) */
static void tilts(const double ctrl[3], double ct[2], double st[2]) {
  double tau = ctrl[FLAPDYN_DTHETA];
  ct[0] = ct[1] = tau == 0 ? 1.0 : cos(tau);
  st[0] = tau == 0 ? 0.0 : sin(tau);
  st[1] = -st[0];
}

/* at the phase with sin sn and cos cs, the plate at cos(alpha_g) = ca,
   sin(alpha_g) = sa, the tilts by tilts(); sph, cph: sin and cos of the
   wings' stroke angles, or NULL (computed here) */
static void lanes_at(const flapdyn_bem *b, double sn, double cs, double ca, double sa,
                     const double vel[6], const double ctrl[3], const double ctw[2],
                     const double stw[2], const double *sph, const double *cph,
                     flapdyn_bem_lanes *zp, double et_[2][3], double nn_[2][3]) {
  const flapdyn_insect *s = &b->ins;
  zp->r = b->lr;
  zp->q = b->lq;
  zp->mode = NULL;
  const double V[3] = {vel[0], vel[1], vel[2]}, Om[3] = {vel[3], vel[4], vel[5]};
  const double H[3] = {s->xh, 0.0, s->l1};
  /* Om x H + V */
  const double VH[3] = {V[0] + Om[1] * H[2] - Om[2] * H[1], V[1] + Om[2] * H[0] - Om[0] * H[2],
                        V[2] + Om[0] * H[1] - Om[1] * H[0]};
  for (int w = 0; w < 2; w++) {
    double side = w == 0 ? 1.0 : -1.0;
    double Phi_i = s->Phi + side * ctrl[FLAPDYN_DPHI];
    double phi = 0.5 * Phi_i * sn + ctrl[FLAPDYN_BARPHI];
    double phidot = 0.5 * Phi_i * 2 * M_PI * s->n * cs;
    double ct = ctw[w], st = stw[w];
    double sp, cp;
    if (sph != NULL && cph != NULL) {
      sp = sph[w];
      cp = cph[w];
    } else {
      sp = sin(phi);
      cp = cos(phi);
    }
    /* untilted span (-sin phi, side cos phi, 0), tangent d/dphi (-cos phi, -side sin phi, 0);
       tilt: v -> (cos tau vx - sin tau vz, vy, sin tau vx + cos tau vz) */
    double es[3] = {-sp * ct, side * cp, -sp * st};
    double et[3] = {-cp * ct, -side * sp, -cp * st};
    double nn[3] = {-st, 0.0, ct};
    double sg = phidot >= 0 ? 1.0 : -1.0;
    double Bv[3] = {-(Om[1] * es[2] - Om[2] * es[1] + phidot * et[0]),
                    -(Om[2] * es[0] - Om[0] * es[2] + phidot * et[1]),
                    -(Om[0] * es[1] - Om[1] * es[0] + phidot * et[2])};
    double At = -(VH[0] * et[0] + VH[1] * et[1] + VH[2] * et[2]);
    double An = -(VH[0] * nn[0] + VH[1] * nn[1] + VH[2] * nn[2]);
    double Bt = Bv[0] * et[0] + Bv[1] * et[1] + Bv[2] * et[2];
    double Bn = Bv[0] * nn[0] + Bv[1] * nn[1] + Bv[2] * nn[2];
    zp->At[w] = At;
    zp->An[w] = An;
    zp->Bt[w] = Bt;
    zp->Bn[w] = Bn;
    zp->ca[w] = ca;
    zp->ssg[w] = sa * sg;
    zp->side[w] = side;
    zp->sg[w] = sg;
    memcpy(et_[w], et, sizeof et);
    memcpy(nn_[w], nn, sizeof nn);
  }
}

/* the loads at the phase as lanes_at; mode: NULL, or the frozen modes
   (flapdyn_bem_strips.h) */
static void pair_at(const flapdyn_bem *b, double sn, double cs, double ca, double sa,
                    const double vel[6], const double ctrl[3], const double ctw[2],
                    const double stw[2], const double *sph, const double *cph,
                    const double *mode, double F[3], double M[3]) {
  const flapdyn_insect *s = &b->ins;
  const double H[3] = {s->xh, 0.0, s->l1};
  flapdyn_bem_lanes z;
  double et_[2][3], nn_[2][3];
  lanes_at(b, sn, cs, ca, sa, vel, ctrl, ctw, stw, sph, cph, &z, et_, nn_);
  z.mode = mode;
  flapdyn_bem_strips_geom(&z);
  if (b->cheb) flapdyn_bem_strips_cheb(b->ccl, b->ccd, &z);
  else
    for (int l = 0; l < FLAPDYN_BEM_NL; l++) flapdyn_aero_eval(&s->aero, z.al[l], &z.cl[l], &z.cd[l], NULL);
  flapdyn_bem_strips_sum(&z);
  F[0] = F[1] = F[2] = M[0] = M[1] = M[2] = 0;
  for (int w = 0; w < 2; w++) {
    double side = w == 0 ? 1.0 : -1.0;
    double Ft = z.Ft[w], Fn = z.Fn[w], Rt = z.Rt[w], Rn = z.Rn[w];
    const double *et = et_[w], *nn = nn_[w];
    double Fw[3] = {Ft * et[0] + Fn * nn[0], Ft * et[1] + Fn * nn[1], Ft * et[2] + Fn * nn[2]};
    F[0] += Fw[0];
    F[1] += Fw[1];
    F[2] += Fw[2];
    M[0] += H[1] * Fw[2] - H[2] * Fw[1] + side * (Rt * nn[0] - Rn * et[0]);
    M[1] += H[2] * Fw[0] - H[0] * Fw[2] + side * (Rt * nn[1] - Rn * et[1]);
    M[2] += H[0] * Fw[1] - H[1] * Fw[0] + side * (Rt * nn[2] - Rn * et[2]);
  }
}

/* the trigonometry of both wings at phase th: sin, cos of th, of alpha_g
   (ca = cos, sa = sin), of the stroke angles (sph, cph) and of the tilts
   (ct, st), the last three sets by one flapdyn_vmath_sincos4 */
static void phase_trig(const flapdyn_bem *b, double th, const double ctrl[3], double *sn,
                       double *cs, double *ca, double *sa, double sph[2], double cph[2],
                       double ct[2], double st[2]) {
  const flapdyn_insect *s = &b->ins;
  *sn = sin(th);
  *cs = cos(th);
  double tau = ctrl[FLAPDYN_DTHETA];
  /* alpha_g = pi/2 - |Psi_a cos th|: cos alpha_g = sin |.|, sin alpha_g = cos |.| */
  double x[4] = {fabs(s->Psi_a * *cs),
                 0.5 * (s->Phi + ctrl[FLAPDYN_DPHI]) * *sn + ctrl[FLAPDYN_BARPHI],
                 0.5 * (s->Phi - ctrl[FLAPDYN_DPHI]) * *sn + ctrl[FLAPDYN_BARPHI], tau};
  double sv[4], cv[4];
  flapdyn_vmath_sincos4(x, sv, cv);
  *ca = sv[0];
  *sa = cv[0];
  sph[0] = sv[1];
  cph[0] = cv[1];
  sph[1] = sv[2];
  cph[1] = cv[2];
  ct[0] = ct[1] = tau == 0 ? 1.0 : cv[3];
  st[0] = tau == 0 ? 0.0 : sv[3];
  st[1] = -st[0];
}

static void pair(const flapdyn_bem *b, double th, const double vel[6], const double ctrl[3],
                 const double *mode, double F[3], double M[3]) {
  double sn, cs, ca, sa, sph[2], cph[2], ct[2], st[2];
  phase_trig(b, th, ctrl, &sn, &cs, &ca, &sa, sph, cph, ct, st);
  pair_at(b, sn, cs, ca, sa, vel, ctrl, ct, st, sph, cph, mode, F, M);
}

/* the phase 2 pi (n t mod 1): full precision at large t */
static double phase(const flapdyn_bem *b, double t) {
  double tn = b->ins.n * t;
  return 2 * M_PI * (tn - floor(tn));
}

static int check_inputs(const double vel[6], const double ctrl[3], flapdyn_err *err) {
  static const char *vn[6] = {"u", "v", "w", "p", "q", "r"};
  static const char *cn[3] = {"dPhi", "dTheta", "barPhi"};
  for (int i = 0; i < 6; i++)
    if (!isfinite(vel[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "bem: %s is %g, expected a finite number", vn[i], vel[i]);
  for (int i = 0; ctrl && i < 3; i++)
    if (!isfinite(ctrl[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "bem: %s is %g, expected a finite angle in rad",
                          cn[i], ctrl[i]);
  return FLAPDYN_OK;
}

static const double zero3[3] = {0, 0, 0};

int flapdyn_bem_force(const flapdyn_bem *b, double t, const double vel[6],
                      const double ctrl[3], double F[3], double M[3], flapdyn_err *err) {
  if (b == NULL || vel == NULL || F == NULL || M == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "bem: NULL argument");
  if (!isfinite(t)) return flapdyn_fail(err, FLAPDYN_EDOM, "bem: t is %g, expected a finite time", t);
  int st = check_inputs(vel, ctrl, err);
  if (st) return st;
  if (ctrl == NULL) ctrl = zero3;
  pair(b, phase(b, t), vel, ctrl, NULL, F, M);
  return FLAPDYN_OK;
}

static void average(const flapdyn_bem *b, const double vel[6], const double ctrl[3],
                    double F[3], double M[3]) {
  F[0] = F[1] = F[2] = M[0] = M[1] = M[2] = 0;
  double ct[2], st[2];
  tilts(ctrl, ct, st);
  /* the stroke angles phi = a + beta +- d, a = Phi/2 sin(phase) (its sin and
     cos at the nodes precomputed), beta = barPhi, d = dPhi/2 sin(phase):
     by angle addition, one sincos per node instead of one per wing */
  const int pre = b->tk_Phi == b->ins.Phi;
  const double beta = ctrl[FLAPDYN_BARPHI], dP = ctrl[FLAPDYN_DPHI];
  const double sb = beta == 0 ? 0.0 : sin(beta), cb = beta == 0 ? 1.0 : cos(beta);
  for (int h = 0; h < 2; h++) {          /* half strokes [1/4, 3/4], [3/4, 5/4] */
    for (int i = 0; i < FLAPDYN_BEM_TPTS; i++) {
      const double *nk = b->tk[h * FLAPDYN_BEM_TPTS + i];
      double f[3], m[3], sph[2], cph[2];
      if (pre) {
        double sA = nk[4] * cb + nk[5] * sb, cA = nk[5] * cb - nk[4] * sb;
        double d = 0.5 * dP * nk[0];
        double sd = d == 0 ? 0.0 : sin(d), cd = d == 0 ? 1.0 : cos(d);
        sph[0] = sA * cd + cA * sd; /* left wing: Phi + dPhi */
        cph[0] = cA * cd - sA * sd;
        sph[1] = sA * cd - cA * sd;
        cph[1] = cA * cd + sA * sd;
      }
      pair_at(b, nk[0], nk[1], nk[2], nk[3], vel, ctrl, ct, st, pre ? sph : NULL,
              pre ? cph : NULL, NULL, f, m);
      for (int k = 0; k < 3; k++) {
        F[k] += b->tw[i] * f[k];
        M[k] += b->tw[i] * m[k];
      }
    }
  }
}

int flapdyn_bem_average(const flapdyn_bem *b, const double vel[6], const double ctrl[3],
                        double F[3], double M[3], flapdyn_err *err) {
  if (b == NULL || vel == NULL || F == NULL || M == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "bem: NULL argument");
  int st = check_inputs(vel, ctrl, err);
  if (st) return st;
  average(b, vel, ctrl ? ctrl : zero3, F, M);
  return FLAPDYN_OK;
}

int flapdyn_bem_loads_force(double t, const double vel[6], const double c[3], double F[3],
                            double M[3], void *ctx) {
  return flapdyn_bem_force(ctx, t, vel, c, F, M, NULL);
}

int flapdyn_bem_loads_frozen(double t, const double vel[6], const double c[3],
                             const double *mode, double F[3], double M[3], void *ctx) {
  const flapdyn_bem *b = ctx;
  if (!isfinite(t)) return FLAPDYN_EDOM;
  int st = check_inputs(vel, c, NULL);
  if (st) return st;
  pair(b, phase(b, t), vel, c ? c : zero3, mode, F, M);
  return FLAPDYN_OK;
}

void flapdyn_bem_switches(double t, const double vel[6], const double c[3], double *g,
                          void *ctx) {
  const flapdyn_bem *b = ctx;
  if (c == NULL) c = zero3;
  double sn, cs, ca, sa, sph[2], cph[2], ct[2], st[2];
  phase_trig(b, phase(b, t), c, &sn, &cs, &ca, &sa, sph, cph, ct, st);
  flapdyn_bem_lanes z;
  double et_[2][3], nn_[2][3];
  lanes_at(b, sn, cs, ca, sa, vel, c, ct, st, sph, cph, &z, et_, nn_);
  flapdyn_bem_strips_switches(&z, g);
}

int flapdyn_bem_loads_average(double t, const double vel[6], const double c[3], double F[3],
                              double M[3], void *ctx) {
  (void)t;
  return flapdyn_bem_average(ctx, vel, c, F, M, NULL);
}

/* The stroke-averaged loads along input `in`, for gsl_deriv_central one
   output at a time; the six loads of the last JCACHE abscissae are kept, so
   that the six outputs of one input share their averages (the central rule
   evaluates every output at the same x +- h, x +- h/2). */
#define JCACHE 16
typedef struct jparams {
  const flapdyn_bem *b;
  int in, out;
  int nc, next;
  double cx[JCACHE], cf[JCACHE][6];
} jparams;

static double jfun(double x, void *vp) {
  jparams *p = vp;
  for (int k = 0; k < p->nc; k++)
    if (p->cx[k] == x) return p->cf[k][p->out];
  double v[9] = {0};
  v[p->in] = x;
  double F[3], M[3];
  average(p->b, v, v + 6, F, M);
  int k = p->next;
  p->next = (p->next + 1) % JCACHE;
  if (p->nc < JCACHE) p->nc++;
  p->cx[k] = x;
  for (int i = 0; i < 3; i++) {
    p->cf[k][i] = F[i];
    p->cf[k][3 + i] = M[i];
  }
  return p->cf[k][p->out];
}

int flapdyn_bem_jacobian(const flapdyn_bem *b, double J[54], double abserr[54], double F0[6],
                         flapdyn_err *err) {
  if (b == NULL || J == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "bem: NULL argument");
  flapdyn_gsl_init();
  const flapdyn_insect *s = &b->ins;
  double Utip = s->Phi * s->n * s->R, rate = s->Phi * s->n;
  double h[9] = {1e-3 * Utip, 1e-3 * Utip, 1e-3 * Utip, 1e-3 * rate, 1e-3 * rate,
                 1e-3 * rate, 1e-3, 1e-3, 1e-3};
  jparams jp;
  memset(&jp, 0, sizeof jp);
  jp.b = b;
  gsl_function f = {jfun, &jp};
  for (int i = 0; i < 9; i++) {
    jp.in = i;
    jp.nc = jp.next = 0; /* a new input: the cache is for this column only */
    for (int o = 0; o < 6; o++) {
      if (flapdyn_interrupted()) return flapdyn_fail(err, FLAPDYN_EINTR, "interrupted");
      double r, e;
      jp.out = o;
      gsl_deriv_central(&f, 0.0, h[i], &r, &e);
      J[o * 9 + i] = r;
      if (abserr) abserr[o * 9 + i] = e;
    }
  }
  if (F0) {
    double v[9] = {0}, F[3], M[3];
    average(b, v, v + 6, F, M);
    for (int k = 0; k < 3; k++) {
      F0[k] = F[k];
      F0[3 + k] = M[k];
    }
  }
  return FLAPDYN_OK;
}

typedef struct tparams {
  flapdyn_bem *b;
  char vary;
} tparams;

static double tfun(double x, void *vp) {
  tparams *p = vp;
  if (p->vary == 'n') p->b->ins.n = x; else p->b->ins.Phi = x;
  double v[9] = {0}, F[3], M[3];
  average(p->b, v, v + 6, F, M);
  return F[2] / (p->b->ins.mass * p->b->ins.g) - 1.0;
}

int flapdyn_bem_trim(const flapdyn_insect *ins, char vary, double *x, double loads[6],
                     flapdyn_err *err) {
  if (vary != 'n' && vary != 'P')
    return flapdyn_fail(err, FLAPDYN_EINVAL, "trim: vary is '%c', expected 'n' or 'Phi'", vary);
  if (x == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "trim: NULL argument");
  flapdyn_bem b;
  int st = flapdyn_bem_init(&b, ins, err);
  if (st) return st;
  tparams tp = {&b, vary};
  gsl_function f = {tfun, &tp};
  double x0 = vary == 'n' ? ins->n : ins->Phi;
  double lo = x0 / 4, hi = vary == 'n' ? 4 * x0 : fmin(4 * x0, 2 * M_PI * 0.999);
  double flo = tfun(lo, &tp), fhi = tfun(hi, &tp);
  if (!(flo < 0 && fhi > 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "trim: lift/weight is %g at %s = %g and %g at %s = %g, expected "
                        "the bracket to contain lift = weight", flo + 1,
                        vary == 'n' ? "n" : "Phi", lo, fhi + 1, vary == 'n' ? "n" : "Phi", hi);
  gsl_root_fsolver *sv = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
  if (sv == NULL) return flapdyn_fail(err, FLAPDYN_ENOMEM, "trim: out of memory");
  gsl_root_fsolver_set(sv, &f, lo, hi);
  int status = GSL_CONTINUE, iter = 0;
  double root = x0;
  while (status == GSL_CONTINUE && iter++ < 100) {
    if (gsl_root_fsolver_iterate(sv) != GSL_SUCCESS) break;
    root = gsl_root_fsolver_root(sv);
    status = gsl_root_test_interval(gsl_root_fsolver_x_lower(sv), gsl_root_fsolver_x_upper(sv),
                                    0, 1e-13);
  }
  gsl_root_fsolver_free(sv);
  if (status != GSL_SUCCESS)
    return flapdyn_fail(err, FLAPDYN_ENOCONV, "trim: Brent's method did not converge");
  *x = root;
  if (loads) {
    if (vary == 'n') b.ins.n = root; else b.ins.Phi = root;
    double v[9] = {0}, F[3], M[3];
    average(&b, v, v + 6, F, M);
    for (int k = 0; k < 3; k++) {
      loads[k] = F[k];
      loads[3 + k] = M[k];
    }
  }
  return FLAPDYN_OK;
}
