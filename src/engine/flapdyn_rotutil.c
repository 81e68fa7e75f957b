/* flapdyn_rotutil.c -- helpers shared by the 3-DOF and 6-DOF bodies: the
   3x3 inverse, quaternion <-> ZYX Euler angles, the finite-vector check. */
#include "flapdyn_rotutil.h"

#include <math.h>

int flapdyn_rotutil_inv3(const double *a, double *b) {
  double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8],
         c02 = a[3] * a[7] - a[4] * a[6];
  double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
  if (!(fabs(det) > 0) || !isfinite(det)) return 1;
  b[0] = c00 / det;
  b[1] = (a[2] * a[7] - a[1] * a[8]) / det;
  b[2] = (a[1] * a[5] - a[2] * a[4]) / det;
  b[3] = c01 / det;
  b[4] = (a[0] * a[8] - a[2] * a[6]) / det;
  b[5] = (a[2] * a[3] - a[0] * a[5]) / det;
  b[6] = c02 / det;
  b[7] = (a[1] * a[6] - a[0] * a[7]) / det;
  b[8] = (a[0] * a[4] - a[1] * a[3]) / det;
  return 0;
}

int flapdyn_rotutil_check(const char *what, const double *x, size_t n, flapdyn_err *err) {
  for (size_t i = 0; i < n; i++)
    if (!isfinite(x[i]))
      return flapdyn_fail(err, FLAPDYN_EDOM, "%s element %zu is %g, expected a finite number",
                          what, i + 1, x[i]);
  return FLAPDYN_OK;
}

void flapdyn_rotutil_euler_to_quat(const double e[3], double q[4]) {
  double cp = cos(e[0] / 2), sp = sin(e[0] / 2), ct = cos(e[1] / 2), st = sin(e[1] / 2),
         cy = cos(e[2] / 2), sy = sin(e[2] / 2);
  q[0] = cy * ct * cp + sy * st * sp;
  q[1] = cy * ct * sp - sy * st * cp;
  q[2] = cy * st * cp + sy * ct * sp;
  q[3] = sy * ct * cp - cy * st * sp;
}

void flapdyn_rotutil_quat_to_euler(const double qi[4], double e[3]) {
  double nq = sqrt(qi[0] * qi[0] + qi[1] * qi[1] + qi[2] * qi[2] + qi[3] * qi[3]);
  double q0 = qi[0] / nq, q1 = qi[1] / nq, q2 = qi[2] / nq, q3 = qi[3] / nq;
  e[0] = atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2));
  double s = 2 * (q0 * q2 - q3 * q1);
  e[1] = asin(s > 1 ? 1 : s < -1 ? -1 : s);
  e[2] = atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3));
}
