/*
 * flapdyn_insect.h -- the insect model: stroke factors and the analytic
 * (quasi-steady FCT/FCF) stability and control derivatives.
 *
 * Everything SI, angles in radians.  Frame (spec section 1): body axes x
 * forward, y left, z up, origin at the centre of gravity; the wing hinges are
 * l1 above the CG; the stroke plane is parallel to the body x-y plane.
 *
 * Kinematics (the table-consistent reading, spec sections 3 and 9):
 *   stroke    phi_w(t) = (Phi/2) sin(2 pi n t)
 *   rotation  psi_w(t) = Psi_a cos(2 pi n t),   alpha_eff = pi/2 - |psi_w|
 *   normalised angular velocity  w^ = 2 pi cos(2 pi t^)   (t^ = n t)
 * Stroke factors are the stroke averages <...> of spec section 4 (G_Lp ...
 * G_Zw), evaluated with the coefficients on the instantaneous alpha_eff and
 * |dC_L/dalpha|.  They depend only on Phi, Psi_a and the C_L/C_D curves.
 *
 * Morphology groups: K = rho R^4 cbar r2^2 rcp [kg m^2], K1 = rho R^2 cbar r1 [kg].
 */
#ifndef FLAPDYN_INSECT_H
#define FLAPDYN_INSECT_H

#include <stddef.h>

#include "flapdyn_aero.h"
#include "flapdyn_err.h"

typedef struct flapdyn_insect {
  double rho;     /* air density, kg m^-3 */
  double g;       /* gravity, m s^-2 */
  double mass;    /* kg */
  double Ixx, Iyy, Izz, Ixz; /* body-frame inertia, kg m^2; I_b = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]] */
  double l1;      /* hinge height above the CG, m (may be 0 or negative) */
  double R;       /* wing length, m */
  double cbar;    /* mean chord, m */
  double r1, r2;  /* r^_1 and r^_2 (non-dimensional radii of the 1st and 2nd area moments) */
  double r3;      /* r^_3 (3rd moment radius) */
  double rcp;     /* non-dimensional spanwise centre of pressure */
  double Phi;     /* stroke amplitude (peak to peak), rad */
  double n;       /* flapping frequency, Hz */
  double Psi_a;   /* wing-rotation amplitude, rad (alpha runs from pi/2 - Psi_a to pi/2) */
  flapdyn_aero aero;
  double xh;      /* hinge ahead of the CG, m (0: directly above it, as in the paper);
                     used by the blade-element model only */
} flapdyn_insect;

/* Stroke factors (dimensionless), spec section 4. */
typedef struct flapdyn_factors {
  double Lp, Mq, Nr, L, M, Xu, Yv, Zw;
  double abserr;   /* largest absolute quadrature error estimate */
} flapdyn_factors;

/* Analytic derivatives of the wing pair (SI). */
typedef struct flapdyn_derivs {
  double Lp, Mq, Nr;            /* N m s */
  double Xu, Yv, Zw;            /* N s m^-1 */
  double Mu, Lv;                /* N s  (Mu = l1 Xu, Lv = -l1 Yv) */
  double L_dPhi, M_barPhi, N_dTheta; /* N m rad^-1 */
  double K, K1;                 /* kg m^2, kg */
  double lift;                  /* stroke-mean lift of the pair, N: 1/4 rho R^3 cbar r2^2 Phi^2 n^2 G_M */
} flapdyn_derivs;

/* Check every field (finite; positive lengths, frequency, density, mass,
   inertia; 0 < r1 < r2 < 1, r2^2 > r1^2 ...; 0 < Phi < 2 pi; 0 <= Psi_a <= pi/2;
   positive-definite inertia).  The message names the field, its value and
   what was expected. */
int flapdyn_insect_check(const flapdyn_insect *ins, flapdyn_err *err);

/* Stroke factors for stroke amplitude Phi and rotation amplitude Psi_a with
   the curves aero: 4x the first quarter stroke, split at the kinks of the
   integrands (table knots, zeros of dC_L/dalpha).  All eight by fixed 12- and
   20-point Gauss-Legendre rules on each piece when the two agree to 1e-11
   relative (abserr = their difference); otherwise by adaptive GSL QAGP
   (relative tolerance 1e-11) one by one.  Turns GSL's aborting error handler
   off (flapdyn_gsl_init of flapdyn_err.h; safe from any thread).
   Return: FLAPDYN_OK; EINVAL for a bad Phi/Psi_a; ENOMEM; ENOCONV. */
int flapdyn_stroke_factors(double Phi, double Psi_a, const flapdyn_aero *aero,
                           flapdyn_factors *G, flapdyn_err *err);

/* Derivatives of ins.  G: its stroke factors, or NULL to compute them.
   Return: as flapdyn_insect_check and flapdyn_stroke_factors. */
int flapdyn_insect_derivatives(const flapdyn_insect *ins, const flapdyn_factors *G,
                               flapdyn_derivs *d, flapdyn_err *err);

/* Batch of count morphologies that share base's C_L/C_D curves.  cols[f]
   (f = FLAPDYN_B_RHO ... FLAPDYN_B_PSI_A) is NULL (every item takes base's
   value) or an array of count values of that field.  When r1 or r2 vary and
   r3 does not, r3 follows the beta chord (flapdyn_beta_chord); rcp never
   follows (give it).  Stroke factors are computed once and recomputed only
   when Phi or Psi_a change from one item to the next (sort by kinematics for
   speed).  Polls flapdyn_interrupted(); reports progress through prog (may be
   NULL).  On a bad item, fails naming its 1-based index and the field.
   Return: FLAPDYN_OK, EINTR, or a validation error. */
enum {
  FLAPDYN_B_RHO, FLAPDYN_B_MASS, FLAPDYN_B_L1, FLAPDYN_B_R, FLAPDYN_B_CBAR, FLAPDYN_B_R1,
  FLAPDYN_B_R2, FLAPDYN_B_R3, FLAPDYN_B_RCP, FLAPDYN_B_PHI, FLAPDYN_B_N, FLAPDYN_B_PSI_A,
  FLAPDYN_B_NFIELDS
};
/* Field names in that order ("rho", "mass", "l1", "R", "cbar", ...). */
extern const char *const flapdyn_batch_fields[FLAPDYN_B_NFIELDS];
int flapdyn_derivatives_batch(const flapdyn_insect *base, size_t count,
                              const double *const cols[FLAPDYN_B_NFIELDS], flapdyn_derivs *d,
                              const flapdyn_progress *prog, flapdyn_err *err);

/* Beta-distribution chord c^(r^) ~ r^(p-1) (1-r^)(q-1) (Ellington 1984) with the
   given r1, r2: sets p, q and returns r3 (its third-moment radius).
   Return: FLAPDYN_OK, or EINVAL unless r1^2 < r2^2 < r1. */
int flapdyn_beta_chord(double r1, double r2, double *p, double *q, double *r3,
                       flapdyn_err *err);

/* Mass properties of a body made of n uniform solid ellipsoids (semi-axes a
   along the body axis, b lateral, c vertical, m; centres s m along the body
   axis), the body axis at chi0 rad above the x axis.  Part i has mass
   e[i].mass > 0 kg, or (mass == 0) density e[i].density > 0 kg/m^3 (mass =
   density 4/3 pi a b c).  Principal moments about the common CG:
   I_long = sum m (b^2 + c^2)/5, I_lat and I_vert the same with a, c and a, b
   plus m d^2 (d = s - s_cg, parallel axes); then rotated by chi0 into body
   axes: Ixx = I_long cos^2 + I_vert sin^2, Izz = I_long sin^2 + I_vert cos^2,
   Iyy = I_lat, Ixz = (I_vert - I_long) sin cos (I_b[1][3] = -Ixz), cg =
   (s_cg cos, 0, s_cg sin).  part_mass (may be NULL) receives each part's mass.
   Return: FLAPDYN_OK; EINVAL (n == 0, a bad part: the message names body[i]
   and its field); EDOM for a non-finite value. */
typedef struct flapdyn_ellipsoid {
  double mass, density; /* one of them > 0, the other 0 */
  double a, b, c, s;
} flapdyn_ellipsoid;
typedef struct flapdyn_mass_props {
  double mass, s_cg, I_long, I_lat, I_vert;
  double Ixx, Iyy, Izz, Ixz;
  double cg[3];
} flapdyn_mass_props;
int flapdyn_insect_body_mass(size_t n, const flapdyn_ellipsoid *e, double chi0,
                             flapdyn_mass_props *mp, double *part_mass, flapdyn_err *err);

/* Mean chord and the radii of the first three area moments of a wing whose
   chord (m) is linear between n >= 2 points: r[] strictly ascending fractions
   of R from 0 to 1, c[] >= 0.  Integrated exactly segment by segment:
   cbar = int c dr^, r1 = int c r^ / cbar, r2 = sqrt(int c r^2 / cbar),
   r3 = cbrt(int c r^3 / cbar).
   Return: FLAPDYN_OK; EINVAL naming r[i] or c[i], or for a wing of no area. */
int flapdyn_insect_chord_moments(size_t n, const double *r, const double *c, double *cbar,
                                 double *r1, double *r2, double *r3, flapdyn_err *err);

#endif
