/* flapdyn_aero.c -- quasi-steady coefficient curves (see flapdyn_aero.h). */
#include "flapdyn_aero.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define DEG (M_PI / 180.0)

void flapdyn_aero_dls99(flapdyn_aero *a) {
  a->kind = FLAPDYN_AERO_DLS99;
  a->n = 0;
}

/* Natural cubic spline second derivatives y2 of (x, y), n >= 3; u is scratch. */
static void spline(size_t n, const double *x, const double *y, double *y2, double *u) {
  y2[0] = u[0] = 0.0;
  for (size_t i = 1; i + 1 < n; i++) {
    double sig = (x[i] - x[i - 1]) / (x[i + 1] - x[i - 1]);
    double p = sig * y2[i - 1] + 2.0;
    y2[i] = (sig - 1.0) / p;
    u[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]) - (y[i] - y[i - 1]) / (x[i] - x[i - 1]);
    u[i] = (6.0 * u[i] / (x[i + 1] - x[i - 1]) - sig * u[i - 1]) / p;
  }
  y2[n - 1] = 0.0;
  for (size_t k = n - 1; k-- > 0;) y2[k] = y2[k] * y2[k + 1] + u[k];
}

int flapdyn_aero_table(flapdyn_aero *a, size_t n, const double *alpha, const double *cl,
                       const double *cd, flapdyn_err *err) {
  if (a == NULL || alpha == NULL || cl == NULL || cd == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "aero table: NULL argument");
  if (n < 4 || n > FLAPDYN_AERO_MAXPTS)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "aero table has %zu points, expected 4..%d", n,
                        FLAPDYN_AERO_MAXPTS);
  for (size_t i = 0; i < n; i++) {
    if (!isfinite(alpha[i]) || !isfinite(cl[i]) || !isfinite(cd[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM,
                          "aero table point %zu is (alpha %g, CL %g, CD %g), expected finite "
                          "numbers", i + 1, alpha[i], cl[i], cd[i]);
    if (i > 0 && !(alpha[i] > alpha[i - 1]))
      return flapdyn_fail(err, FLAPDYN_EINVAL,
                          "aero table: alpha[%zu] = %g deg is not above alpha[%zu] = %g deg, "
                          "expected strictly ascending angles", i + 1, alpha[i] / DEG, i,
                          alpha[i - 1] / DEG);
    if (cd[i] < 0)
      return flapdyn_fail(err, FLAPDYN_EINVAL,
                          "aero table: CD[%zu] is %g, expected a drag coefficient >= 0", i + 1,
                          cd[i]);
  }
  if (alpha[0] > 1e-12 || alpha[n - 1] < M_PI / 2 - 1e-12)
    return flapdyn_fail(err, FLAPDYN_EINVAL,
                        "aero table covers %g..%g deg, expected it to cover 0..90 deg",
                        alpha[0] / DEG, alpha[n - 1] / DEG);
  a->kind = FLAPDYN_AERO_TABLE;
  a->n = n;
  memcpy(a->alpha, alpha, n * sizeof *alpha);
  memcpy(a->cl, cl, n * sizeof *cl);
  memcpy(a->cd, cd, n * sizeof *cd);
  double u[FLAPDYN_AERO_MAXPTS];
  spline(n, a->alpha, a->cl, a->cl2, u);
  spline(n, a->alpha, a->cd, a->cd2, u);
  return FLAPDYN_OK;
}

/* Evaluate the spline (x, y, y2) at t: value and derivative. */
static void splint(const flapdyn_aero *a, const double *y, const double *y2, double t,
                   double *val, double *der) {
  size_t n = a->n;
  const double *x = a->alpha;
  if (t <= x[0] || t >= x[n - 1]) { /* linear extrapolation with the end slope */
    size_t k = t <= x[0] ? 0 : n - 2;
    double h = x[k + 1] - x[k];
    double d = (y[k + 1] - y[k]) / h - h * (2 * y2[k] + y2[k + 1]) / 6.0;
    if (k == n - 2) d = (y[k + 1] - y[k]) / h + h * (y2[k] + 2 * y2[k + 1]) / 6.0;
    double x0 = k == 0 ? x[0] : x[n - 1], y0 = k == 0 ? y[0] : y[n - 1];
    *val = y0 + d * (t - x0);
    *der = d;
    return;
  }
  size_t lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    if (x[mid] > t) hi = mid; else lo = mid;
  }
  double h = x[hi] - x[lo];
  double A = (x[hi] - t) / h, B = (t - x[lo]) / h;
  *val = A * y[lo] + B * y[hi] + ((A * A * A - A) * y2[lo] + (B * B * B - B) * y2[hi]) * h * h / 6.0;
  *der = (y[hi] - y[lo]) / h - (3 * A * A - 1) / 6.0 * h * y2[lo] + (3 * B * B - 1) / 6.0 * h * y2[hi];
}

void flapdyn_aero_eval(const flapdyn_aero *a, double alpha, double *cl, double *cd,
                       double *dcl) {
  double l, d, dl;
  if (a->kind == FLAPDYN_AERO_TABLE) {
    double dd;
    splint(a, a->cl, a->cl2, alpha, &l, &dl);
    splint(a, a->cd, a->cd2, alpha, &d, &dd);
  } else {
    double ad = alpha / DEG;
    l = 0.225 + 1.58 * sin((2.13 * ad - 7.2) * DEG);
    d = 1.92 - 1.55 * cos((2.04 * ad - 9.82) * DEG);
    dl = 1.58 * 2.13 * cos((2.13 * ad - 7.2) * DEG);
  }
  if (cl) *cl = l;
  if (cd) *cd = d;
  if (dcl) *dcl = dl;
}

int flapdyn_aero_equal(const flapdyn_aero *a, const flapdyn_aero *b) {
  if (a->kind != b->kind) return 0;
  if (a->kind == FLAPDYN_AERO_DLS99) return 1;
  return a->n == b->n && memcmp(a->alpha, b->alpha, a->n * sizeof(double)) == 0 &&
         memcmp(a->cl, b->cl, a->n * sizeof(double)) == 0 &&
         memcmp(a->cd, b->cd, a->n * sizeof(double)) == 0;
}
