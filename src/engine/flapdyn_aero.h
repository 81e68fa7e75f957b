/*
 * flapdyn_aero.h -- quasi-steady lift and drag coefficients C_L(alpha), C_D(alpha).
 *
 * alpha is the effective angle of attack in RADIANS, 0..pi/2 (the wing's
 * mirror-symmetric angle alpha_eff = pi/2 - |psi_w|, spec section 3).
 * Two kinds of curve:
 *  - FLAPDYN_AERO_DLS99: Dickinson, Lehmann & Sane 1999 (Science 284:1954),
 *      C_L = 0.225 + 1.58 sin(2.13 a - 7.2 deg),
 *      C_D = 1.92 - 1.55 cos(2.04 a - 9.82 deg)   (a in degrees there);
 *  - FLAPDYN_AERO_TABLE: a user table (alpha ascending, covering [0, pi/2]),
 *    interpolated by natural cubic splines, so dC_L/dalpha is continuous.
 * The struct is plain data (no pointers): copy it freely, share it between
 * threads read-only.
 */
#ifndef FLAPDYN_AERO_H
#define FLAPDYN_AERO_H

#include <stddef.h>

#include "flapdyn_err.h"

#define FLAPDYN_AERO_MAXPTS 512

enum { FLAPDYN_AERO_DLS99 = 0, FLAPDYN_AERO_TABLE = 1 };

typedef struct flapdyn_aero {
  int kind;                        /* FLAPDYN_AERO_DLS99 or FLAPDYN_AERO_TABLE */
  size_t n;                        /* table points (TABLE only) */
  double alpha[FLAPDYN_AERO_MAXPTS];
  double cl[FLAPDYN_AERO_MAXPTS], cd[FLAPDYN_AERO_MAXPTS];
  double cl2[FLAPDYN_AERO_MAXPTS], cd2[FLAPDYN_AERO_MAXPTS]; /* spline 2nd derivatives */
} flapdyn_aero;

/* The DLS99 curves. */
void flapdyn_aero_dls99(flapdyn_aero *a);

/* A tabulated curve from n points (alpha[] strictly ascending, radians, with
   alpha[0] <= 0 and alpha[n-1] >= pi/2; cl[], cd[] finite; cd >= 0).
   Inputs: n in 4..FLAPDYN_AERO_MAXPTS.
   Return: FLAPDYN_OK; EINVAL naming the bad point; EDOM for a non-finite value. */
int flapdyn_aero_table(flapdyn_aero *a, size_t n, const double *alpha, const double *cl,
                       const double *cd, flapdyn_err *err);

/* C_L, C_D and dC_L/dalpha (per radian) at alpha (radians).  Any pointer may
   be NULL.  A table is extrapolated linearly outside its range (never reached
   for alpha in [0, pi/2]). */
void flapdyn_aero_eval(const flapdyn_aero *a, double alpha, double *cl, double *cd,
                       double *dcl);

/* 1 if two curves are the same (same kind, same table). */
int flapdyn_aero_equal(const flapdyn_aero *a, const flapdyn_aero *b);

#endif
