/* flapdyn_rot6.c -- 6-DOF rigid-body flight (stroke-averaged or
   wingbeat-resolved loads), its simulation and parallel batch. */
#include "flapdyn_rot6.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_rot3.h"
#include "flapdyn_rotutil.h"
#include "flapdyn_vmath.h"

void flapdyn_rot6_init(flapdyn_rot6 *m) {
  memset(m, 0, sizeof *m);
  for (int i = 0; i < 3; i++) {
    m->cmin[i] = -INFINITY;
    m->cmax[i] = INFINITY;
  }
}

int flapdyn_rot6_check(const flapdyn_rot6 *m, flapdyn_err *err) {
  int st;
  if (!(isfinite(m->mass) && m->mass > 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "mass is %g, expected a mass > 0 kg", m->mass);
  if (!(isfinite(m->g) && m->g >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "g is %g, expected >= 0 m/s^2", m->g);
  if ((st = flapdyn_rotutil_check("loads F0", m->F0, 6, err)) ||
      (st = flapdyn_rotutil_check("Dv", m->Dv, 36, err)) ||
      (st = flapdyn_rotutil_check("Dc", m->Dc, 18, err)) ||
      (st = flapdyn_rotutil_check("bias c0", m->c0, 3, err)))
    return st;
  if (m->has_K && (st = flapdyn_rotutil_check("gain K", m->K, 36, err))) return st;
  if ((m->switches != NULL || m->modal_loads != NULL) &&
      (m->loads == NULL || m->switches == NULL || m->modal_loads == NULL || m->nmodes == 0 ||
       m->nmodes > FLAPDYN_ROT6_MAXMODES))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "modal loads: nmodes is %zu, expected 1..%d with loads, switches and "
                        "modal_loads all set",
                        m->nmodes, FLAPDYN_ROT6_MAXMODES);
  flapdyn_rot3 r3;
  flapdyn_rot3_init(&r3);
  memcpy(r3.I, m->I, sizeof r3.I);
  memcpy(r3.cmin, m->cmin, sizeof r3.cmin);
  memcpy(r3.cmax, m->cmax, sizeof r3.cmax);
  return flapdyn_rot3_check(&r3, err); /* inertia and saturation */
}

int flapdyn_rot6_prepare(flapdyn_rot6_run *r, const flapdyn_rot6 *m, flapdyn_err *err) {
  memset(r, 0, sizeof *r);
  r->m = m;
  int st = flapdyn_rot6_check(m, err);
  if (st) return st;
  flapdyn_rotutil_inv3(m->I, r->Iinv);
  return FLAPDYN_OK;
}

void flapdyn_rot6_modes_reset(flapdyn_rot6_run *r, double t, const double *x) {
  const flapdyn_rot6 *m = r->m;
  double c[3];
  flapdyn_rot6_control(m, x, c);
  m->switches(t, x + 3, c, r->mode, m->loads_ctx);
  for (size_t i = 0; i < m->nmodes; i++) r->mode[i] = r->mode[i] < 0 ? -1.0 : 1.0;
}

void flapdyn_rot6_modes_eval(const flapdyn_rot6_run *r, double t, const double *x, double *g) {
  const flapdyn_rot6 *m = r->m;
  double c[3];
  flapdyn_rot6_control(m, x, c);
  m->switches(t, x + 3, c, g, m->loads_ctx);
  for (size_t i = 0; i < m->nmodes; i++) g[i] *= r->mode[i];
}

static void sw_reset(double t, const double *x, void *ctx) { flapdyn_rot6_modes_reset(ctx, t, x); }
static void sw_eval(double t, const double *x, double *g, void *ctx) {
  flapdyn_rot6_modes_eval(ctx, t, x, g);
}
static void sw_flip(size_t i, void *ctx) {
  flapdyn_rot6_run *r = ctx;
  r->mode[i] = -r->mode[i];
}

void flapdyn_rot6_use_switches(flapdyn_rot6_run *r, flapdyn_ode_opts *o) {
  const flapdyn_rot6 *m = r->m;
  r->frozen = o->method == FLAPDYN_ODE_DOP853 && m->modal_loads != NULL;
  o->switches = NULL;
  if (!r->frozen) return;
  r->sw.m = m->nmodes;
  r->sw.reset = sw_reset;
  r->sw.eval = sw_eval;
  r->sw.flip = sw_flip;
  o->switches = &r->sw;
}

void flapdyn_rot6_control(const flapdyn_rot6 *m, const double *x, double *c) {
  for (int i = 0; i < 3; i++) {
    double s = m->c0[i];
    if (m->has_K)
      for (int j = 0; j < 12; j++) s += m->K[12 * i + j] * x[j];
    if (s < m->cmin[i]) s = m->cmin[i];
    if (s > m->cmax[i]) s = m->cmax[i];
    c[i] = s;
  }
}

int flapdyn_rot6_rhs(double t, const double *x, double *dx, void *ctx) {
  flapdyn_rot6_run *r = ctx;
  const flapdyn_rot6 *m = r->m;
  const double *v = x + 3, *w = x + 6;
  double c[3], F[3], M[3];
  flapdyn_rot6_control(m, x, c);
  if (m->loads != NULL) {
    int st = r->frozen ? m->modal_loads(t, x + 3, c, r->mode, F, M, m->loads_ctx)
                       : m->loads(t, x + 3, c, F, M, m->loads_ctx);
    if (st) {
      r->status = st;
      return st;
    }
  } else {
    double L6[6];
    for (int i = 0; i < 6; i++) {
      double s = m->F0[i];
      for (int j = 0; j < 6; j++) s += m->Dv[6 * i + j] * x[3 + j];
      for (int j = 0; j < 3; j++) s += m->Dc[3 * i + j] * c[j];
      L6[i] = s;
    }
    F[0] = L6[0], F[1] = L6[1], F[2] = L6[2];
    M[0] = L6[3], M[1] = L6[4], M[2] = L6[5];
  }
  double ang[4] = {x[9], x[10], x[11], 0}, sv[4], cv[4];
  flapdyn_vmath_sincos4(ang, sv, cv);
  double sp = sv[0], cp = cv[0], st = sv[1], ct = cv[1], ss = sv[2], cs = cv[2];
  /* translation: v' = F/m + g_b - w x v */
  double gb[3] = {m->g * st, -m->g * ct * sp, -m->g * ct * cp};
  dx[3] = F[0] / m->mass + gb[0] - (w[1] * v[2] - w[2] * v[1]);
  dx[4] = F[1] / m->mass + gb[1] - (w[2] * v[0] - w[0] * v[2]);
  dx[5] = F[2] / m->mass + gb[2] - (w[0] * v[1] - w[1] * v[0]);
  /* rotation */
  const double *I = m->I;
  double h0 = I[0] * w[0] + I[1] * w[1] + I[2] * w[2];
  double h1 = I[3] * w[0] + I[4] * w[1] + I[5] * w[2];
  double h2 = I[6] * w[0] + I[7] * w[1] + I[8] * w[2];
  double tq[3] = {M[0] - (w[1] * h2 - w[2] * h1), M[1] - (w[2] * h0 - w[0] * h2),
                  M[2] - (w[0] * h1 - w[1] * h0)};
  const double *Ii = r->Iinv;
  for (int i = 0; i < 3; i++) dx[6 + i] = Ii[3 * i] * tq[0] + Ii[3 * i + 1] * tq[1] + Ii[3 * i + 2] * tq[2];
  /* ZYX kinematics */
  double a = (w[1] * sp + w[2] * cp) / ct;
  dx[9] = w[0] + a * st;
  dx[10] = w[1] * cp - w[2] * sp;
  dx[11] = a;
  /* position: R = Rz(psi) Ry(theta) Rx(phi), body to inertial */
  double R00 = cs * ct, R01 = cs * st * sp - ss * cp, R02 = cs * st * cp + ss * sp;
  double R10 = ss * ct, R11 = ss * st * sp + cs * cp, R12 = ss * st * cp - cs * sp;
  double R20 = -st, R21 = ct * sp, R22 = ct * cp;
  dx[0] = R00 * v[0] + R01 * v[1] + R02 * v[2];
  dx[1] = R10 * v[0] + R11 * v[1] + R12 * v[2];
  dx[2] = R20 * v[0] + R21 * v[1] + R22 * v[2];
  return FLAPDYN_OK;
}

int flapdyn_rot6_simulate(const flapdyn_rot6 *m, const double *x0, size_t nt, const double *t,
                          const flapdyn_ode_opts *opts, double *X, double *C,
                          flapdyn_ode_stats *stats, flapdyn_progress *progress,
                          flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  flapdyn_err_clear(err);
  flapdyn_rot6_run r;
  int st = flapdyn_rot6_prepare(&r, m, err);
  if (st) return st;
  if ((st = flapdyn_rotutil_check("x0", x0, 12, err))) return st;
  flapdyn_ode_opts o = *opts;
  o.breaks = NULL;
  o.nbreaks = 0;
  o.on_step = NULL;
  flapdyn_rot6_use_switches(&r, &o);
  flapdyn_ode_stats s0;
  if (stats == NULL) stats = &s0;
  st = flapdyn_ode_solve(12, flapdyn_rot6_rhs, &r, x0, nt, t, X, &o, stats, progress, err);
  if (st) return st;
  if (C != NULL)
    for (size_t k = 0; k < nt; k++) flapdyn_rot6_control(m, X + 12 * k, C + 3 * k);
  return FLAPDYN_OK;
}

/* ---------------------------------------------------------------- 6-DOF batch */

typedef struct batch6 {
  const flapdyn_rot6_batch_spec *s;
  flapdyn_ode_opts o;
} batch6;

typedef struct batch6_ws {
  flapdyn_rot6_run r;
  flapdyn_ode *w;
} batch6_ws;

static void *batch6_ws_new(flapdyn_err *e, void *ctx) {
  batch6 *b = ctx;
  batch6_ws *ws = flapdyn_batch_ws_alloc(sizeof *ws, e);
  if (ws == NULL) return NULL;
  if (flapdyn_rot6_prepare(&ws->r, b->s->model, e)) {
    free(ws);
    return NULL;
  }
  flapdyn_ode_opts o = b->o;
  flapdyn_rot6_use_switches(&ws->r, &o);
  if ((ws->w = flapdyn_ode_alloc(12, &o, e)) == NULL) {
    free(ws);
    return NULL;
  }
  return ws;
}

static void batch6_ws_free(void *v) {
  batch6_ws *ws = v;
  if (ws == NULL) return;
  flapdyn_ode_free(ws->w);
  free(ws);
}

static int batch6_item(size_t i, void *vws, double *t_fail, flapdyn_err *e, void *ctx) {
  batch6 *b = ctx;
  const flapdyn_rot6_batch_spec *bs = b->s;
  batch6_ws *ws = vws;
  double Y[24], tt[2] = {bs->t0, bs->t1};
  flapdyn_ode_stats s;
  memset(&s, 0, sizeof s);
  ws->r.status = FLAPDYN_OK;
  int st = flapdyn_ode_run(ws->w, flapdyn_rot6_rhs, &ws->r, bs->X0 + 12 * i, 2, tt, Y, &s, NULL, e);
  *t_fail = s.t;
  if (st) return st;
  if (bs->Xf) memcpy(bs->Xf + 12 * i, Y + 12, sizeof(double) * 12);
  if (bs->steps) bs->steps[i] = (double)s.steps;
  return FLAPDYN_OK;
}

static void batch6_soft_fail(size_t i, void *ctx) {
  const flapdyn_rot6_batch_spec *bs = ((batch6 *)ctx)->s;
  for (int k = 0; bs->Xf && k < 12; k++) bs->Xf[12 * i + k] = NAN;
  if (bs->steps) bs->steps[i] = NAN;
}

int flapdyn_rot6_batch(const flapdyn_rot6_batch_spec *bs, flapdyn_progress *progress,
                       flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  flapdyn_err_clear(err);
  if (bs == NULL || bs->model == NULL || bs->X0 == NULL || bs->opts == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "6-DOF batch: NULL model, initial states or options");
  int st = flapdyn_rot6_check(bs->model, err);
  if (st) return st;
  if (bs->nrun == 0) return flapdyn_fail(err, FLAPDYN_EINVAL, "run count is 0, expected >= 1");
  if ((st = flapdyn_rotutil_check("initial states", bs->X0, 12 * bs->nrun, err))) return st;
  if (!(isfinite(bs->t0) && isfinite(bs->t1) && bs->t1 > bs->t0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "time span is [%g, %g], expected t0 < t1 finite",
                        bs->t0, bs->t1);
  if ((st = flapdyn_ode_check_opts(bs->opts, err))) return st;
  batch6 b = {bs, *bs->opts};
  b.o.breaks = NULL;
  b.o.nbreaks = 0;
  b.o.on_step = NULL;
  flapdyn_batch_job j = {bs->nrun, bs->threads, &b, batch6_ws_new, batch6_ws_free, batch6_item,
                         batch6_soft_fail, "run"};
  return flapdyn_batch_run(&j, progress, bs->fail, err);
}
