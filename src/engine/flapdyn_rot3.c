/* flapdyn_rot3.c -- 3-DOF rotational dynamics (Euler angles, quaternion,
   linear), feedback with delay and saturation, parallel batches. */
#include "flapdyn_rot3.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_par.h"
#include "flapdyn_rotutil.h"

#define TWO_PI 6.283185307179586476925

const char *const flapdyn_rot_form_names[] = {"euler", "quaternion", "linear", NULL};

void flapdyn_rot3_init(flapdyn_rot3 *m) {
  memset(m, 0, sizeof *m);
  m->form = FLAPDYN_ROT_EULER;
  for (int i = 0; i < 3; i++) {
    m->cmin[i] = -INFINITY;
    m->cmax[i] = INFINITY;
  }
  m->t_on = 0;
  m->t_off = 0;
}

int flapdyn_rot3_check(const flapdyn_rot3 *m, flapdyn_err *err) {
  int st;
  if ((st = flapdyn_rotutil_check("inertia I", m->I, 9, err)) ||
      (st = flapdyn_rotutil_check("damping D", m->D, 9, err)) ||
      (st = flapdyn_rotutil_check("control torques G", m->G, 9, err)) ||
      (st = flapdyn_rotutil_check("bias c0", m->c0, 3, err)) ||
      (st = flapdyn_rotutil_check("torque", m->torque, 3, err)))
    return st;
  if (m->has_K && (st = flapdyn_rotutil_check("gain K", m->K, 18, err))) return st;
  if (m->form < 0 || m->form >= FLAPDYN_ROT_NFORMS)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "formulation is %d, expected euler, quaternion or linear", m->form);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < i; j++)
      if (fabs(m->I[i * 3 + j] - m->I[j * 3 + i]) > 1e-12 * (fabs(m->I[0]) + fabs(m->I[4]) + fabs(m->I[8])))
        return flapdyn_fail(err, FLAPDYN_EINVAL,
                            "inertia I[%d][%d] = %g differs from I[%d][%d] = %g, expected a "
                            "symmetric matrix",
                            i + 1, j + 1, m->I[i * 3 + j], j + 1, i + 1, m->I[j * 3 + i]);
  /* positive definite: leading minors */
  double d1 = m->I[0], d2 = m->I[0] * m->I[4] - m->I[1] * m->I[3];
  double inv[9];
  double d3 = m->I[0] * (m->I[4] * m->I[8] - m->I[5] * m->I[7]) -
              m->I[1] * (m->I[3] * m->I[8] - m->I[5] * m->I[6]) +
              m->I[2] * (m->I[3] * m->I[7] - m->I[4] * m->I[6]);
  if (!(d1 > 0 && d2 > 0 && d3 > 0) || flapdyn_rotutil_inv3(m->I, inv))
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "inertia I (Ixx = %g, Iyy = %g, Izz = %g) is not positive definite, "
                        "expected a physical inertia tensor in kg m^2",
                        m->I[0], m->I[4], m->I[8]);
  for (int i = 0; i < 3; i++) {
    if (isnan(m->cmin[i]) || isnan(m->cmax[i]) || !(m->cmin[i] < m->cmax[i]))
      return flapdyn_fail(err, FLAPDYN_EINVAL,
                          "saturation of control %d is [%g, %g], expected lower < upper", i + 1,
                          m->cmin[i], m->cmax[i]);
  }
  if (!(isfinite(m->delay) && m->delay >= 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "delay is %g, expected a finite time >= 0 s",
                        m->delay);
  if (!isfinite(m->t_on) || !isfinite(m->t_off) || m->t_off < m->t_on)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "torque interval is [%g, %g], expected finite t_on <= t_off", m->t_on,
                        m->t_off);
  return FLAPDYN_OK;
}
/* ---------------------------------------------------------------- runtime */

typedef struct rot_run {
  const flapdyn_rot3 *m;
  double Iinv[9];
  size_t n;           /* 6 or 7 */
  int control;        /* any control at all */
  /* delay history */
  size_t nh, caph;
  double *ht, *hx;
  double t0, x0[6];
  int status;
  /* batch statistics */
  int want_stats;
  double peak[3], thr, settle, prev_t, prev_w;
  double ref[3]; /* last accepted angles: branch of phi, psi for quaternions */
  int fast;       /* c = c0 + K x without law, delay or saturation: tau += GK x + Gc0 */
  double GK[18], Gc0[3];
} rot_run;

static void y_to_x(const rot_run *r, const double *y, double *x) {
  x[0] = y[0];
  x[1] = y[1];
  x[2] = y[2];
  if (r->n == 7) {
    flapdyn_rotutil_quat_to_euler(y + 3, x + 3);
    /* continuous angles: the 2 pi branch nearest the last accepted step */
    x[3] += TWO_PI * round((r->ref[0] - x[3]) / TWO_PI);
    x[5] += TWO_PI * round((r->ref[2] - x[5]) / TWO_PI);
  } else {
    x[3] = y[3];
    x[4] = y[4];
    x[5] = y[5];
  }
}

static int hist_push(rot_run *r, double t, const double *x) {
  if (r->nh == r->caph) {
    size_t nc = r->caph ? 2 * r->caph : 256;
    double *nt = realloc(r->ht, sizeof(double) * nc);
    if (nt == NULL) return 1;
    r->ht = nt;
    double *nx = realloc(r->hx, sizeof(double) * 6 * nc);
    if (nx == NULL) return 1;
    r->hx = nx;
    r->caph = nc;
  }
  r->ht[r->nh] = t;
  memcpy(r->hx + 6 * r->nh, x, sizeof(double) * 6);
  r->nh++;
  return 0;
}

/* x(ts) from the history: cubic Lagrange through 4 neighbouring points. */
static void hist_at(const rot_run *r, double ts, double *x) {
  if (ts < r->t0 || r->nh == 0) {
    for (int i = 0; i < 6; i++) x[i] = r->m->hist_initial ? r->x0[i] : 0.0;
    return;
  }
  size_t nh = r->nh;
  if (ts >= r->ht[nh - 1] || nh == 1) {
    memcpy(x, r->hx + 6 * (nh - 1), sizeof(double) * 6);
    return;
  }
  size_t lo = 0, hi = nh - 1; /* ht[lo] <= ts < ht[hi] */
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    if (r->ht[mid] <= ts) lo = mid;
    else hi = mid;
  }
  /* stencil of up to 4 points inside the delay segment [t0 + k tau, t0 + (k+1) tau]
     that holds ts: the history's derivatives jump at the multiples of tau */
  double tau = r->m->delay;
  double kseg = floor((ts - r->t0) / tau);
  double s0 = kseg >= 3 ? -INFINITY : r->t0 + kseg * tau - 1e-12 * tau;
  double s1 = kseg >= 3 ? INFINITY : r->t0 + (kseg + 1) * tau + 1e-12 * tau;
  size_t first = lo, last = hi;
  while (first > 0 && r->ht[first - 1] >= s0 && lo - (first - 1) <= 3) first--;
  while (last + 1 < nh && r->ht[last + 1] <= s1 && (last + 1) - hi <= 3) last++;
  if (r->ht[first] < s0) first = lo; /* lo itself is before the segment: linear */
  size_t a = lo > first ? lo - 1 : first, b = a + 3;
  if (b > last) {
    b = last;
    a = b >= first + 3 ? b - 3 : first;
  }
  for (int i = 0; i < 6; i++) x[i] = 0;
  for (size_t j = a; j <= b; j++) {
    double w = 1;
    for (size_t k = a; k <= b; k++)
      if (k != j) w *= (ts - r->ht[k]) / (r->ht[j] - r->ht[k]);
    for (int i = 0; i < 6; i++) x[i] += w * r->hx[6 * j + i];
  }
}

static int control_at(rot_run *r, double t, const double *xnow, double *c) {
  const flapdyn_rot3 *m = r->m;
  double xs[6];
  const double *x = xnow;
  if (m->delay > 0) {
    hist_at(r, t - m->delay, xs);
    x = xs;
  }
  if (m->law != NULL) {
    int st = m->law(t, x, c, m->law_ctx);
    if (st) return st;
    for (int i = 0; i < 3; i++)
      if (!isfinite(c[i])) return FLAPDYN_ENONFINITE;
  } else {
    for (int i = 0; i < 3; i++) {
      double s = m->c0[i];
      if (m->has_K)
        for (int j = 0; j < 6; j++) s += m->K[i * 6 + j] * x[j];
      c[i] = s;
    }
  }
  for (int i = 0; i < 3; i++) {
    if (c[i] < m->cmin[i]) c[i] = m->cmin[i];
    if (c[i] > m->cmax[i]) c[i] = m->cmax[i];
  }
  return FLAPDYN_OK;
}

static int rot_rhs(double t, const double *y, double *dy, void *ctx) {
  rot_run *r = ctx;
  const flapdyn_rot3 *m = r->m;
  const double *w = y;
  double tau[3];
  for (int i = 0; i < 3; i++)
    tau[i] = m->D[i * 3] * w[0] + m->D[i * 3 + 1] * w[1] + m->D[i * 3 + 2] * w[2];
  if (r->fast) {
    double xq[6];
    const double *x = y;
    if (r->n == 7) {
      y_to_x(r, y, xq);
      x = xq;
    }
    for (int i = 0; i < 3; i++) {
      const double *g = r->GK + 6 * i;
      tau[i] += r->Gc0[i] + g[0] * x[0] + g[1] * x[1] + g[2] * x[2] + g[3] * x[3] +
                g[4] * x[4] + g[5] * x[5];
    }
  } else if (r->control) {
    double x[6], c[3];
    y_to_x(r, y, x);
    int st = control_at(r, t, x, c);
    if (st) {
      r->status = st;
      return st;
    }
    for (int i = 0; i < 3; i++)
      tau[i] += m->G[i * 3] * c[0] + m->G[i * 3 + 1] * c[1] + m->G[i * 3 + 2] * c[2];
  }
  if (t >= m->t_on && t < m->t_off)
    for (int i = 0; i < 3; i++) tau[i] += m->torque[i];
  if (m->form != FLAPDYN_ROT_LINEAR) {
    const double *I = m->I;
    double h0 = I[0] * w[0] + I[1] * w[1] + I[2] * w[2];
    double h1 = I[3] * w[0] + I[4] * w[1] + I[5] * w[2];
    double h2 = I[6] * w[0] + I[7] * w[1] + I[8] * w[2];
    tau[0] -= w[1] * h2 - w[2] * h1;
    tau[1] -= w[2] * h0 - w[0] * h2;
    tau[2] -= w[0] * h1 - w[1] * h0;
  }
  const double *Ii = r->Iinv;
  dy[0] = Ii[0] * tau[0] + Ii[1] * tau[1] + Ii[2] * tau[2];
  dy[1] = Ii[3] * tau[0] + Ii[4] * tau[1] + Ii[5] * tau[2];
  dy[2] = Ii[6] * tau[0] + Ii[7] * tau[1] + Ii[8] * tau[2];
  switch (m->form) {
  case FLAPDYN_ROT_LINEAR:
    dy[3] = w[0];
    dy[4] = w[1];
    dy[5] = w[2];
    break;
  case FLAPDYN_ROT_EULER: {
    double sp = sin(y[3]), cp = cos(y[3]), st = sin(y[4]), ict = 1 / cos(y[4]);
    double a = (w[1] * sp + w[2] * cp) * ict;
    dy[3] = w[0] + a * st;
    dy[4] = w[1] * cp - w[2] * sp;
    dy[5] = a;
    break;
  }
  default: { /* quaternion: dq = q (x) (0, w) / 2 */
    const double *q = y + 3;
    dy[3] = 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2]);
    dy[4] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
    dy[5] = 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]);
    dy[6] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
    break;
  }
  }
  return FLAPDYN_OK;
}

static int rot_step(double t, const double *y, void *ctx) {
  rot_run *r = ctx;
  double x[6];
  y_to_x(r, y, x);
  r->ref[0] = x[3];
  r->ref[1] = x[4];
  r->ref[2] = x[5];
  if (r->m->delay > 0 && hist_push(r, t, x)) {
    r->status = FLAPDYN_ENOMEM;
    return 1;
  }
  if (r->want_stats) {
    for (int i = 0; i < 3; i++)
      if (fabs(x[3 + i]) > r->peak[i]) r->peak[i] = fabs(x[3 + i]);
    double wn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    if (wn > r->thr) r->settle = INFINITY;
    else if (r->prev_w > r->thr) /* crossing: interpolate linearly */
      r->settle = r->prev_t + (t - r->prev_t) * (r->prev_w - r->thr) / (r->prev_w - wn);
    r->prev_t = t;
    r->prev_w = wn;
  }
  return 0;
}

static int run_init(rot_run *r, const flapdyn_rot3 *m, flapdyn_err *err) {
  memset(r, 0, sizeof *r);
  r->m = m;
  int st = flapdyn_rot3_check(m, err);
  if (st) return st;
  flapdyn_rotutil_inv3(m->I, r->Iinv);
  r->n = m->form == FLAPDYN_ROT_QUATERNION ? 7 : 6;
  r->control = m->has_K || m->law != NULL || m->c0[0] != 0 || m->c0[1] != 0 || m->c0[2] != 0;
  int sat = 0;
  for (int i = 0; i < 3; i++)
    if (isfinite(m->cmin[i]) || isfinite(m->cmax[i])) sat = r->control = 1;
  r->fast = r->control && !sat && m->law == NULL && m->delay == 0;
  for (int i = 0; i < 3; i++) {
    r->Gc0[i] = 0;
    for (int k = 0; k < 3; k++) r->Gc0[i] += m->G[3 * i + k] * m->c0[k];
    for (int j = 0; j < 6; j++) {
      double s = 0;
      if (m->has_K)
        for (int k = 0; k < 3; k++) s += m->G[3 * i + k] * m->K[6 * k + j];
      r->GK[6 * i + j] = s;
    }
  }
  return FLAPDYN_OK;
}

static void run_free(rot_run *r) {
  free(r->ht);
  free(r->hx);
  r->ht = r->hx = NULL;
}

/* Reset r for a run from x0 at t0; fill y0 (n).  A failure is recorded in
   r->status as rot_step does (law_failed words it). */
static int run_start(rot_run *r, const double *x0, double t0, double *y0) {
  for (int i = 0; i < 6; i++) r->x0[i] = x0[i];
  for (int i = 0; i < 3; i++) r->ref[i] = x0[3 + i];
  r->t0 = t0;
  r->nh = 0;
  r->status = FLAPDYN_OK;
  if (r->m->delay > 0 && hist_push(r, t0, x0)) return r->status = FLAPDYN_ENOMEM;
  y0[0] = x0[0];
  y0[1] = x0[1];
  y0[2] = x0[2];
  if (r->n == 7) flapdyn_rotutil_euler_to_quat(x0 + 3, y0 + 3);
  else memcpy(y0 + 3, x0 + 3, sizeof(double) * 3);
  for (int i = 0; i < 3; i++) r->peak[i] = fabs(x0[3 + i]);
  double wn = sqrt(x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2]);
  r->settle = wn > r->thr ? INFINITY : t0;
  r->prev_t = t0;
  r->prev_w = wn;
  return FLAPDYN_OK;
}

/* Breakpoints: torque on/off and the first multiples of the delay. */
static size_t make_breaks(const flapdyn_rot3 *m, double t0, double t1, double *b) {
  size_t nb = 0;
  double cand[6] = {m->t_on, m->t_off, t0 + m->delay, t0 + 2 * m->delay, t0 + 3 * m->delay, 0};
  size_t nc = m->delay > 0 ? 5 : 2;
  if (!(m->t_off > m->t_on)) cand[0] = cand[1] = t0; /* no pulse */
  for (size_t i = 0; i < nc; i++)
    if (cand[i] > t0 && cand[i] < t1) b[nb++] = cand[i];
  for (size_t i = 1; i < nb; i++) /* insertion sort */
    for (size_t j = i; j > 0 && b[j] < b[j - 1]; j--) {
      double s = b[j];
      b[j] = b[j - 1];
      b[j - 1] = s;
    }
  return nb;
}

static void setup_opts(const flapdyn_rot3 *m, const flapdyn_ode_opts *in, flapdyn_ode_opts *o,
                       double *breaks, size_t nb) {
  *o = *in;
  o->breaks = breaks;
  o->nbreaks = nb;
  o->on_step = rot_step;
  if (m->delay > 0 && (o->hmax == 0 || o->hmax > m->delay / 2)) o->hmax = m->delay / 2;
  if (m->delay > 0 && o->method == FLAPDYN_ODE_RK4 && o->h > m->delay / 2) o->h = m->delay / 2;
}

static int law_failed(rot_run *r, double t, flapdyn_err *err) {
  if (r->status == FLAPDYN_ENONFINITE)
    return flapdyn_fail(err, FLAPDYN_ENONFINITE,
                        "feedback law returned a non-finite control at t = %.9g s", t);
  if (r->status == FLAPDYN_ENOMEM)
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "delay history: out of memory at t = %.9g s", t);
  return r->status;
}

int flapdyn_rot3_simulate(const flapdyn_rot3 *m, const double *x0, size_t nt,
                          const double *t, const flapdyn_ode_opts *opts, double *X,
                          double *C, flapdyn_ode_stats *stats, flapdyn_progress *progress,
                          flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  flapdyn_err_clear(err);
  rot_run r;
  int st = run_init(&r, m, err);
  if (st) return st;
  if ((st = flapdyn_rotutil_check("x0", x0, 6, err))) return st;
  if ((st = flapdyn_check_times(nt, t, err))) return st;
  double breaks[6], y0[7];
  size_t nb = make_breaks(m, t[0], t[nt - 1], breaks);
  flapdyn_ode_opts o;
  setup_opts(m, opts, &o, breaks, nb);
  double *Y = malloc(sizeof(double) * nt * r.n);
  flapdyn_ode *w = NULL;
  if (Y == NULL) {
    st = flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for %zu output times", nt);
    goto done;
  }
  w = flapdyn_ode_alloc(r.n, &o, err);
  if (w == NULL) {
    st = err->code;
    goto done;
  }
  if (run_start(&r, x0, t[0], y0)) {
    st = law_failed(&r, t[0], err);
    goto done;
  }
  flapdyn_ode_stats s0;
  if (stats == NULL) stats = &s0;
  st = flapdyn_ode_run(w, rot_rhs, &r, y0, nt, t, Y, stats, progress, err);
  if (st && r.status != FLAPDYN_OK && st != FLAPDYN_EINTR) {
    st = law_failed(&r, stats->t, err);
    goto done;
  }
  if (st) goto done;
  for (int i = 0; i < 3; i++) r.ref[i] = x0[3 + i];
  for (size_t k = 0; k < nt; k++) { /* continuous angles, sample to sample */
    y_to_x(&r, Y + k * r.n, X + k * 6);
    for (int i = 0; i < 3; i++) r.ref[i] = X[k * 6 + 3 + i];
  }
  if (C != NULL) {
    for (size_t k = 0; k < nt; k++) {
      if (r.control) {
        st = control_at(&r, t[k], X + k * 6, C + 3 * k);
        if (st) {
          r.status = st;
          st = law_failed(&r, t[k], err);
          goto done;
        }
      } else {
        C[3 * k] = C[3 * k + 1] = C[3 * k + 2] = 0;
      }
    }
  }
done:
  flapdyn_ode_free(w);
  free(Y);
  run_free(&r);
  return st;
}

/* ---------------------------------------------------------------- batch */

/* ---------------------------------------------------------------- batch */

/* the 3-DOF batch on the driver */
typedef struct batch {
  const flapdyn_rot3_batch_spec *s;
  flapdyn_ode_opts o;
  double breaks[6];
} batch;

typedef struct batch_ws {
  rot_run r;
  flapdyn_ode *w;
} batch_ws;

static void *batch_ws_new(flapdyn_err *e, void *ctx) {
  batch *b = ctx;
  batch_ws *ws = calloc(1, sizeof *ws);
  if (ws == NULL) {
    flapdyn_fail(e, FLAPDYN_ENOMEM, "no memory for a batch workspace");
    return NULL;
  }
  if (run_init(&ws->r, b->s->model, e)) { /* checked by the caller */
    free(ws);
    return NULL;
  }
  ws->w = flapdyn_ode_alloc(ws->r.n, &b->o, e);
  if (ws->w == NULL) {
    run_free(&ws->r);
    free(ws);
    return NULL;
  }
  ws->r.want_stats = 1;
  return ws;
}

static void batch_ws_free(void *v) {
  batch_ws *ws = v;
  if (ws == NULL) return;
  flapdyn_ode_free(ws->w);
  run_free(&ws->r);
  free(ws);
}

static int batch_item(size_t i, void *vws, double *t_fail, flapdyn_err *e, void *ctx) {
  const flapdyn_rot3_batch_spec *bs = ((batch *)ctx)->s;
  batch_ws *ws = vws;
  rot_run *r = &ws->r;
  double y0[7], Y[14], tt[2] = {bs->t0, bs->t1};
  const double *x0 = bs->X0 + 6 * i;
  double wn = sqrt(x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2]);
  r->thr = bs->settle_frac * wn;
  flapdyn_ode_stats s;
  memset(&s, 0, sizeof s);
  double t_end = bs->t0; /* where the run stopped: s is filled only by flapdyn_ode_run */
  int st = run_start(r, x0, bs->t0, y0);
  if (st == FLAPDYN_OK) {
    st = flapdyn_ode_run(ws->w, rot_rhs, r, y0, 2, tt, Y, &s, NULL, e);
    t_end = s.t;
  }
  if (st && r->status != FLAPDYN_OK && st != FLAPDYN_EINTR) st = law_failed(r, t_end, e);
  *t_fail = t_end;
  if (st) return st;
  if (bs->Xf) y_to_x(r, Y + r->n, bs->Xf + 6 * i);
  if (bs->peak)
    for (int k = 0; k < 3; k++) bs->peak[3 * i + k] = r->peak[k];
  if (bs->settle) bs->settle[i] = r->settle;
  if (bs->steps) bs->steps[i] = (double)s.steps;
  return FLAPDYN_OK;
}

static void batch_soft_fail(size_t i, void *ctx) {
  const flapdyn_rot3_batch_spec *bs = ((batch *)ctx)->s;
  for (int k = 0; bs->Xf && k < 6; k++) bs->Xf[6 * i + k] = NAN;
  for (int k = 0; bs->peak && k < 3; k++) bs->peak[3 * i + k] = NAN;
  if (bs->settle) bs->settle[i] = NAN;
  if (bs->steps) bs->steps[i] = NAN;
}

int flapdyn_rot3_batch_check(const flapdyn_rot3_batch_spec *bs, flapdyn_err *err) {
  if (bs == NULL || bs->model == NULL || bs->opts == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "batch: NULL spec, model or options");
  int st = flapdyn_rot3_check(bs->model, err);
  if (st) return st;
  if (bs->model->law != NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "a batch runs in C threads and cannot call a feedback function; "
                        "give a gain matrix K");
  if (bs->nrun == 0) return flapdyn_fail(err, FLAPDYN_EINVAL, "run count is 0, expected >= 1");
  if (bs->X0 == NULL) return flapdyn_fail(err, FLAPDYN_EINVAL, "initial states are NULL");
  for (size_t i = 0; i < 6 * bs->nrun; i++)
    if (!isfinite(bs->X0[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM,
                          "initial states element %zu (run %zu) is %g, expected a finite number",
                          i + 1, i / 6 + 1, bs->X0[i]);
  if (!(isfinite(bs->t0) && isfinite(bs->t1) && bs->t1 > bs->t0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "time span is [%g, %g], expected t0 < t1 finite",
                        bs->t0, bs->t1);
  if (!(bs->settle_frac > 0 && bs->settle_frac < 1))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "settle fraction is %g, expected in (0, 1)",
                        bs->settle_frac);
  return flapdyn_par_threads(bs->threads, NULL, err);
}

int flapdyn_rot3_batch(const flapdyn_rot3_batch_spec *bs, flapdyn_progress *progress,
                       flapdyn_err *err) {
  int st = flapdyn_rot3_batch_check(bs, err);
  if (st || (st = flapdyn_ode_check_opts(bs->opts, err))) return st;
  batch b;
  memset(&b, 0, sizeof b);
  b.s = bs;
  size_t nb = make_breaks(bs->model, bs->t0, bs->t1, b.breaks);
  setup_opts(bs->model, bs->opts, &b.o, b.breaks, nb);
  flapdyn_batch_job j = {bs->nrun, bs->threads, &b, batch_ws_new, batch_ws_free, batch_item,
                         batch_soft_fail, "run"};
  return flapdyn_batch_run(&j, progress, bs->fail, err);
}
