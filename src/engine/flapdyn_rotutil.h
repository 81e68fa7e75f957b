/*
 * flapdyn_rotutil.h -- helpers shared by the rigid-body models
 * (flapdyn_rot3.h, flapdyn_rot6.h, flapdyn_lockstep.h): the inverse of a 3x3
 * matrix, quaternion <-> ZYX Euler angles (q = qz(psi) qy(theta) qx(phi),
 * body to inertial), and the check that a vector is finite.
 */
#ifndef FLAPDYN_ROTUTIL_H
#define FLAPDYN_ROTUTIL_H

#include <stddef.h>

#include "flapdyn_err.h"

/* Inverse of a row-major 3x3 matrix a into b; returns 1 (b unset) if a is
   singular or not finite, else 0. */
int flapdyn_rotutil_inv3(const double *a, double *b);

/* Quaternion <-> ZYX Euler angles. */
void flapdyn_rotutil_euler_to_quat(const double e[3], double q[4]);
void flapdyn_rotutil_quat_to_euler(const double q[4], double e[3]);

/* FLAPDYN_OK if all n elements of x are finite, else FLAPDYN_EDOM with
   "<what> element <i> is <x>, expected a finite number" (1-based). */
int flapdyn_rotutil_check(const char *what, const double *x, size_t n, flapdyn_err *err);

#endif
