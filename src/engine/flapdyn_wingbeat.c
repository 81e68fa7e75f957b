/* flapdyn_wingbeat.c -- blade-element loads for the 6-DOF body, periodic
   hover orbit by shooting, Floquet analysis beside the averaged model. */
#include "flapdyn_wingbeat.h"

#include <math.h>
#include <string.h>

#include <lapacke.h>

#include "flapdyn_eig.h"
#include "flapdyn_floquet.h"

/* reduced 8-state flow: z8 -> 12-state with position 0 and psi = 0 */
typedef struct red_ctx {
  flapdyn_rot6_run run;
  double x12[12], d12[12];
} red_ctx;

static int red_rhs(double t, const double *z, double *dz, void *vctx) {
  red_ctx *r = vctx;
  memset(r->x12, 0, sizeof r->x12);
  memcpy(r->x12 + 3, z, sizeof(double) * 8);
  int st = flapdyn_rot6_rhs(t, r->x12, r->d12, &r->run);
  if (st) return st;
  memcpy(dz, r->d12 + 3, sizeof(double) * 8);
  return FLAPDYN_OK;
}

static void red_x12(red_ctx *r, const double *z) {
  memset(r->x12, 0, sizeof r->x12);
  memcpy(r->x12 + 3, z, sizeof(double) * 8);
}

/* the modes of modal loads on the reduced flow (flapdyn_rot6_use_switches) */
static void red_reset(double t, const double *z, void *vctx) {
  red_ctx *r = vctx;
  red_x12(r, z);
  flapdyn_rot6_modes_reset(&r->run, t, r->x12);
}

static void red_eval(double t, const double *z, double *g, void *vctx) {
  red_ctx *r = vctx;
  red_x12(r, z);
  flapdyn_rot6_modes_eval(&r->run, t, r->x12, g);
}

static void red_flip(size_t i, void *vctx) {
  red_ctx *r = vctx;
  r->run.mode[i] = -r->run.mode[i];
}

static const double zscale[8] = {0.01, 0.01, 0.01, 1, 1, 1, 0.01, 0.01};

int flapdyn_wingbeat_floquet(const flapdyn_rot6 *resolved, const flapdyn_rot6 *averaged,
                             double T, const flapdyn_ode_opts *o, flapdyn_floquet_result *res,
                             flapdyn_err *err) {
  flapdyn_err e0;
  if (err == NULL) err = &e0;
  if (!(isfinite(T) && T > 0))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "period T is %g, expected a finite time > 0 s", T);
  memset(res, 0, sizeof *res);
  red_ctx rc;
  int st = flapdyn_rot6_prepare(&rc.run, resolved, err);
  if (st) return st;
  flapdyn_ode_opts oo = *o;
  flapdyn_rot6_use_switches(&rc.run, &oo);
  flapdyn_ode_switches rsw = {resolved->nmodes, red_reset, red_eval, red_flip};
  if (oo.switches != NULL) oo.switches = &rsw;
  o = &oo;
  double z[8] = {0}, Y[16], tt[2] = {0, T}, M[64], A[64], prev = INFINITY, zM[8] = {0};
  int have_M = 0; /* M formed at zM (not yet when the first guess already converges) */
  /* Newton on F(z) = phi_T(z) - z with chord steps: the monodromy (16
     flows; a residual costs one) is reused while the residual at least
     halves each step or is near the noise of the flow (1e-8 scaled), and
     formed again at the converged orbit for the multipliers unless it was
     formed within 1e-9 (scaled) of it. */
  for (int it = 0; it < 16; it++) {
    st = flapdyn_ode_solve(8, red_rhs, &rc, z, 2, tt, Y, o, NULL, NULL, err);
    if (st) return st;
    double Fz[8], nf = 0;
    for (int i = 0; i < 8; i++) {
      Fz[i] = Y[8 + i] - z[i];
      nf = fmax(nf, fabs(Fz[i]) / zscale[i]);
    }
    res->residual = 0;
    for (int i = 0; i < 8; i++) res->residual = fmax(res->residual, fabs(Fz[i]));
    res->iterations = it;
    if (nf < 1e-10 || it == 15) {
      double dist = 0;
      for (int i = 0; i < 8; i++) dist = fmax(dist, fabs(z[i] - zM[i]) / zscale[i]);
      if (!have_M || dist > 1e-9) st = flapdyn_monodromy_fd(8, red_rhs, &rc, z, 0, T, zscale, 1e-5, o, M, err);
      if (st) return st;
      break;
    }
    if (it == 0 || !(nf < 0.5 * prev || nf < 1e-8)) { /* (re)form the Jacobian here */
      st = flapdyn_monodromy_fd(8, red_rhs, &rc, z, 0, T, zscale, 1e-5, o, M, err);
      if (st) return st;
      memcpy(zM, z, sizeof z);
      have_M = 1;
    }
    prev = nf;
    /* (M - I) dz = -F */
    for (int i = 0; i < 64; i++) A[i] = M[i];
    for (int i = 0; i < 8; i++) A[9 * i] -= 1;
    lapack_int ipiv[8];
    double b[8];
    for (int i = 0; i < 8; i++) b[i] = -Fz[i];
    lapack_int info = LAPACKE_dgesv(LAPACK_ROW_MAJOR, 8, 1, A, 8, ipiv, b, 1);
    if (info != 0)
      return flapdyn_fail(err, FLAPDYN_ESING,
                          "periodic orbit: M - I is singular (a multiplier is 1), dgesv info %d",
                          (int)info);
    for (int i = 0; i < 8; i++) z[i] += b[i];
    res->iterations = it + 1;
  }
  memset(res->orbit, 0, sizeof res->orbit);
  memcpy(res->orbit + 3, z, sizeof z);
  st = flapdyn_floquet(8, M, T, res->mu_re, res->mu_im, res->ex_re, res->ex_im, err);
  if (st) return st;
  /* averaged model: Jacobian of the reduced right-hand side at hover */
  red_ctx ra;
  st = flapdyn_rot6_prepare(&ra.run, averaged, err);
  if (st) return st;
  double J[64], zp[8], fp[8], fm[8];
  for (int j = 0; j < 8; j++) {
    double h = 1e-4 * zscale[j];
    memset(zp, 0, sizeof zp);
    zp[j] = h;
    if ((st = red_rhs(0, zp, fp, &ra))) return flapdyn_fail(err, st, "averaged loads failed");
    zp[j] = -h;
    if ((st = red_rhs(0, zp, fm, &ra))) return flapdyn_fail(err, st, "averaged loads failed");
    for (int i = 0; i < 8; i++) J[8 * i + j] = (fp[i] - fm[i]) / (2 * h);
  }
  return flapdyn_eig(8, J, res->ev_re, res->ev_im, NULL, NULL, err);
}

typedef struct fbatch {
  const flapdyn_rot6 *resolved, *averaged;
  const double *T;
  const flapdyn_ode_opts *o;
  flapdyn_floquet_result *res;
} fbatch;

static int fbatch_item(size_t i, void *ws, double *t_fail, flapdyn_err *e, void *ctx) {
  (void)ws;
  const fbatch *b = ctx;
  *t_fail = NAN;
  return flapdyn_wingbeat_floquet(&b->resolved[i], &b->averaged[i], b->T[i], b->o, &b->res[i], e);
}

static void fbatch_soft_fail(size_t i, void *ctx) {
  const fbatch *b = ctx;
  flapdyn_floquet_result *r = &b->res[i];
  double *d[] = {r->orbit, r->mu_re, r->mu_im, r->ex_re, r->ex_im, r->ev_re, r->ev_im};
  int len[] = {12, 8, 8, 8, 8, 8, 8};
  for (int k = 0; k < 7; k++)
    for (int j = 0; j < len[k]; j++) d[k][j] = NAN;
  r->residual = NAN;
  r->iterations = -1;
}

int flapdyn_wingbeat_floquet_batch(size_t n, const flapdyn_rot6 *resolved,
                                   const flapdyn_rot6 *averaged, const double *T,
                                   const flapdyn_ode_opts *o, int nthreads,
                                   flapdyn_floquet_result *res, flapdyn_progress *progress,
                                   flapdyn_batch_fail *fail, flapdyn_err *err) {
  if (n > 0 && (resolved == NULL || averaged == NULL || T == NULL || res == NULL))
    return flapdyn_fail(err, FLAPDYN_EINVAL, "floquet batch: NULL argument");
  fbatch b = {resolved, averaged, T, o, res};
  flapdyn_batch_job j = {n, nthreads, &b, NULL, NULL, fbatch_item, fbatch_soft_fail, "insect"};
  return flapdyn_batch_run(&j, progress, fail, err);
}
