/*
 * flapdyn_vmath.h -- elementary functions of several arguments at once, for
 * the right-hand sides that need a handful of them per evaluation.
 */
#ifndef FLAPDYN_VMATH_H
#define FLAPDYN_VMATH_H

/* s[i] = sin(x[i]), c[i] = cos(x[i]) for i < 4 (all four lanes computed;
   pad unused ones with 0).  Within about 1 ulp of libm's: the argument
   reduced by multiples of pi/2 (Cody-Waite, four parts), fdlibm's kernels
   on [-pi/4, pi/4].  Arguments beyond 1e5 in magnitude, or not finite, are
   passed to libm's sin and cos. */
void flapdyn_vmath_sincos4(const double x[4], double s[4], double c[4]);

#endif
