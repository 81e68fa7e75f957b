/*
 * flapdyn_bem_strips.h -- private to flapdyn_bem.c: the strip loops of the
 * blade-element model over the 2 x FLAPDYN_BEM_STRIPS strips of both wings
 * (lanes: left wing's strips, then the right's), in their own translation
 * unit so that they can be built with the flags that let GCC vectorise them
 * (-fno-math-errno -fno-trapping-math -ffinite-math-only: their inputs are
 * finite, checked by flapdyn_bem_force).  See flapdyn_bem.c for the algebra.
 */
#ifndef FLAPDYN_BEM_STRIPS_H
#define FLAPDYN_BEM_STRIPS_H

#include "flapdyn_bem.h"

#define FLAPDYN_BEM_NL (2 * FLAPDYN_BEM_STRIPS)

/* Inputs per wing w (0 left, 1 right): A, B (air velocity A + r B in the
   (e_t, e_n) plane), the plate's (ca, sa sg), side; per lane: strip radius r
   and weight q (FLAPDYN_BEM_STRIPS lanes per wing, left wing first).
   Work per lane: a_t, a_n, the lift side sigma, q U, the angle of attack and
   cl, cd.  Outputs per wing: Ft, Fn = sum dF along e_t, e_n and Rt, Rn =
   sum r dF.
   Frozen modes (mode non-NULL, 2 x FLAPDYN_BEM_NL signs +-1: the signs of
   x' = sg W.chord, then of y' = sg W.normal, sg the wing's sign of dphi/dt,
   i.e. W's components along the plate's chord and normal as they turn
   smoothly through the stroke reversal): alpha = atan2(sy y', sx x') and
   sigma = sx sy, a smooth continuation of the loads past x' = 0 or y' = 0
   (the same loads while the modes are the signs of x', y'); C_L, C_D by
   the same series, a polynomial, smooth and (its coefficients fall faster
   than T_k grows) close to the curves for alpha in [-pi/2, pi]. */
typedef struct flapdyn_bem_lanes {
  double At[2], An[2], Bt[2], Bn[2], ca[2], ssg[2], side[2], sg[2];
  const double *r, *q; /* FLAPDYN_BEM_NL each */
  const double *mode;  /* NULL, or the frozen modes (above) */
  double at[FLAPDYN_BEM_NL], an[FLAPDYN_BEM_NL], sig[FLAPDYN_BEM_NL], qU[FLAPDYN_BEM_NL];
  double al[FLAPDYN_BEM_NL], cl[FLAPDYN_BEM_NL], cd[FLAPDYN_BEM_NL];
  double Ft[2], Fn[2], Rt[2], Rn[2];
} flapdyn_bem_lanes;

/* at, an, sig, qU, al from the inputs */
void flapdyn_bem_strips_geom(flapdyn_bem_lanes *restrict z);
/* the switching functions g[0..NL-1] = x', g[NL..2 NL-1] = y' */
void flapdyn_bem_strips_switches(const flapdyn_bem_lanes *restrict z, double *restrict g);
/* cl, cd from al by the Chebyshev series ccl, ccd (FLAPDYN_BEM_NCHEB terms) */
void flapdyn_bem_strips_cheb(const double *restrict ccl, const double *restrict ccd,
                             flapdyn_bem_lanes *restrict z);
/* Ft, Fn, Rt, Rn from the lanes */
void flapdyn_bem_strips_sum(flapdyn_bem_lanes *restrict z);

#endif
