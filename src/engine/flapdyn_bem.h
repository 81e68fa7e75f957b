/*
 * flapdyn_bem.h -- quasi-steady blade-element forces of both wings.
 *
 * FRAME AND SIGNS (documented once, used everywhere):
 *  - body axes x forward, y LEFT, z UP, origin at the centre of gravity (CG);
 *    forces F = (X, Y, Z) in N and moments about the CG M = (L, M, N) in N m,
 *    both in body axes.  L > 0 rolls right side down, M > 0 pitches nose down,
 *    N > 0 yaws nose left (right-handed about x, y, z).
 *  - both wing hinges at (xh, 0, l1): l1 above the CG and xh ahead of it (0
 *    in the paper).  The stroke plane is the body x-y plane through the hinges.
 *  - body velocity (u, v, w) of the CG in m/s and angular velocity (p, q, r) in
 *    rad/s, body axes; the air is at rest.
 *  - stroke angle of each wing phi_i(t) = (Phi_i/2) sin(2 pi n t) + barPhi,
 *    measured in the stroke plane from the lateral axis, POSITIVE BACKWARD
 *    (towards the tail), so that barPhi > 0 moves the lift behind the CG and
 *    gives M > 0 (M_barPhi > 0 as in Table 4).
 *  - dPhi is the half-difference of amplitude: LEFT wing Phi + dPhi, RIGHT
 *    wing Phi - dPhi, so dPhi > 0 gives L > 0 (L_dPhi > 0 as in Table 4; the
 *    paper's text calls the larger wing "right" in its own frame).
 *  - dTheta tilts the LEFT wing's stroke plane normal backward and the RIGHT
 *    wing's forward by dTheta (rotation about y), giving N > 0 (N_dTheta > 0).
 *  - wing rotation psi_w = Psi_a cos(2 pi n t); geometric angle of attack
 *    against the flapping motion alpha_g = pi/2 - |psi_w|, leading edge up.
 *
 * MODEL: each wing is cut into FLAPDYN_BEM_STRIPS spanwise strips at the
 * Gauss-Jacobi nodes of the beta chord distribution c^(r^) ~ r^(p-1)(1-r^)^(q-1)
 * with the insect's r1, r2 (so the strips integrate c(r) r^k exactly for
 * k <= 2*STRIPS-1: r1, r2^2 and r3^3 are those of the beta wing).  A strip at
 * radius r sees the air velocity W = -(V + omega x P + r dphi/dt e_t) with
 * P = hinge + r e_span; the spanwise component of W is dropped; lift
 * C_L(alpha) is normal to W (on the side of the plate's normal force) and
 * drag C_D(alpha) along W, with alpha = the angle between W and the plate
 * (0..pi/2), dF = 1/2 rho |W|^2 c(r) dr (C_L e_L + C_D e_W).  No added mass,
 * no rotational circulation, no wake capture, no wing inertia.
 * The moment uses the strips' own lever arms, i.e. r3^3 of the beta wing,
 * not the insect's rcp (which only the analytic formulas use).
 */
#ifndef FLAPDYN_BEM_H
#define FLAPDYN_BEM_H

#include "flapdyn_err.h"
#include "flapdyn_insect.h"

#define FLAPDYN_BEM_STRIPS 8
#define FLAPDYN_BEM_TPTS 48   /* Gauss-Legendre points per half stroke */
#define FLAPDYN_BEM_NCHEB 18  /* Chebyshev terms of the DLS99 C_L, C_D on [0, pi/2] */

/* Set up once per insect (flapdyn_bem_init); then read-only and plain data:
   copy it, share it between threads.  Of ins, only n and Phi may be changed
   after flapdyn_bem_init (the strip geometry is precomputed from R, cbar,
   rho, r1, r2, the coefficient curves from aero and the plate's angle at
   the average's nodes from Psi_a). */
typedef struct flapdyn_bem {
  flapdyn_insect ins;
  double rs[FLAPDYN_BEM_STRIPS];   /* strip radii / R */
  double ws[FLAPDYN_BEM_STRIPS];   /* strip chord weights (sum 1): dS = cbar R ws */
  double rr[FLAPDYN_BEM_STRIPS];   /* strip radii R rs (m) */
  double qw[FLAPDYN_BEM_STRIPS];   /* 1/2 rho cbar R ws (kg/m) */
  double lr[2 * FLAPDYN_BEM_STRIPS], lq[2 * FLAPDYN_BEM_STRIPS]; /* rr, qw for both wings */
  int cheb;                        /* 1: cl, cd by the Chebyshev series below (DLS99) */
  double ccl[FLAPDYN_BEM_NCHEB], ccd[FLAPDYN_BEM_NCHEB];
  double tx[FLAPDYN_BEM_TPTS], tw[FLAPDYN_BEM_TPTS]; /* GL nodes/weights on [0, 1/2] */
  double tk[2 * FLAPDYN_BEM_TPTS][6]; /* at the stroke-average nodes: sin, cos of the phase,
                                         cos, sin of alpha_g, sin, cos of Phi/2 sin(phase)
                                         (the last two for tk_Phi) */
  double tk_Phi;                   /* the Phi of tk (trim changes ins.Phi) */
  double r3;                       /* r3 of the beta wing */
} flapdyn_bem;

/* Index of body velocity and control arrays. */
enum { FLAPDYN_U, FLAPDYN_V, FLAPDYN_W, FLAPDYN_P, FLAPDYN_Q, FLAPDYN_R };
enum { FLAPDYN_DPHI, FLAPDYN_DTHETA, FLAPDYN_BARPHI };

/* Validate ins (flapdyn_insect_check) and set up b.
   Return: FLAPDYN_OK, validation errors, ENOMEM. */
int flapdyn_bem_init(flapdyn_bem *b, const flapdyn_insect *ins, flapdyn_err *err);

/* INSTANTANEOUS force F[3] and moment about the CG M[3] of both wings, body
   axes, at time t (s), for body velocity vel[6] = (u, v, w, p, q, r) and
   controls ctrl[3] = (dPhi, dTheta, barPhi) in rad (ctrl may be NULL: zero).
   No allocation, no failure: returns FLAPDYN_OK, or EDOM if an input is not
   finite. */
int flapdyn_bem_force(const flapdyn_bem *b, double t, const double vel[6],
                      const double ctrl[3], double F[3], double M[3], flapdyn_err *err);

/* STROKE AVERAGE over one wingbeat [0, 1/n) of flapdyn_bem_force for fixed
   vel and ctrl (Gauss-Legendre, FLAPDYN_BEM_TPTS points per half stroke,
   split at the stroke reversals). */
int flapdyn_bem_average(const flapdyn_bem *b, const double vel[6], const double ctrl[3],
                        double F[3], double M[3], flapdyn_err *err);

/* Jacobian of the stroke-averaged (X, Y, Z, L, M, N) with respect to
   (u, v, w, p, q, r, dPhi, dTheta, barPhi) at hover (all zero), by
   gsl_deriv_central (steps scaled by the wing-tip speed Phi n R and the
   flapping rate Phi n); J and abserr are 6 x 9 row-major (abserr may be NULL).
   F0 (may be NULL) receives the six stroke-averaged loads at hover. */
int flapdyn_bem_jacobian(const flapdyn_bem *b, double J[54], double abserr[54],
                         double F0[6], flapdyn_err *err);

/* Adapters with the signature of a loads callback (flapdyn_loads_fn of
   flapdyn_rot6.h): ctx is a const flapdyn_bem * set up by flapdyn_bem_init.
   _force: instantaneous at t; _average: stroke-averaged (t ignored).
   Return FLAPDYN_OK or EDOM for a non-finite input. */
int flapdyn_bem_loads_force(double t, const double vel[6], const double c[3], double F[3],
                            double M[3], void *ctx);
int flapdyn_bem_loads_average(double t, const double vel[6], const double c[3], double F[3],
                              double M[3], void *ctx);

/* The instantaneous loads jump where a strip's air velocity W crosses the
   plate's chord (y' = 0: the lift side flips, C_L(0) != 0) or its normal
   (x' = 0: alpha = pi/2, C_L(pi/2) != 0).  For event location
   (flapdyn_ode_switches, flapdyn_rot6's modal loads) they come as a smooth
   continuation with FLAPDYN_BEM_NMODES frozen modes:
   _switches: g[0..NMODES-1] = x' of the 2 x STRIPS strips (left wing
     first), then their y', with x' = sg W.chord, y' = sg W.normal (sg the
     sign of dphi/dt: the plate's chord and normal as they turn smoothly
     through the stroke reversal); a few flops, no loads.
   _frozen: the loads with mode[i] = +-1 taken as the sign of g_i (alpha and
     the lift side continued smoothly past g_i = 0); equal to _force while
     every mode[i] g_i > 0.  Returns FLAPDYN_OK or EDOM. */
#define FLAPDYN_BEM_NMODES (4 * FLAPDYN_BEM_STRIPS)
void flapdyn_bem_switches(double t, const double vel[6], const double c[3], double *g,
                          void *ctx);
int flapdyn_bem_loads_frozen(double t, const double vel[6], const double c[3],
                             const double *mode, double F[3], double M[3], void *ctx);

/* Trim: find the frequency (vary = 'n') or the stroke amplitude (vary = 'P')
   at which the stroke-averaged BEM lift Z equals m g (Brent's method on a
   bracket [x/4, 4x] around the insect's value).  *x gets the solution;
   loads[6] (may be NULL) the stroke-averaged loads there.
   Return: OK; EINVAL (bad vary, or no root in the bracket, with the lift/weight
   ratios at its ends); ENOCONV. */
int flapdyn_bem_trim(const flapdyn_insect *ins, char vary, double *x, double loads[6],
                     flapdyn_err *err);

#endif
