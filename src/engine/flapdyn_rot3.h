/*
 * flapdyn_rot3.h -- nonlinear rigid-body rotation (3 DOF) of a hovering
 * insect under flapping counter-torques, and its closed loops.
 *
 * Frame and order (spec section 1, never changed): body axes x forward,
 * y left, z up; rates omega = (p, q, r); ZYX Euler angles (phi, theta, psi);
 * the 3-DOF state is x = (p, q, r, phi, theta, psi); the controls
 * c = (dPhi, dTheta, barPhi) (paper's Eq. 6 order).
 *
 *   I domega/dt = D omega + G c + tau_ext(t) - omega x (I omega)
 *   phi'   = p + (q sin phi + r cos phi) tan theta
 *   theta' = q cos phi - r sin phi
 *   psi'   = (q sin phi + r cos phi) / cos theta
 *
 * D is the aerodynamic damping (diag(Lp, Mq, Nr) for the paper), G maps the
 * controls to torques (columns (L_dPhi,0,0), (0,0,N_dTheta), (0,M_barPhi,0)).
 * The quaternion formulation integrates q = (q0, q1, q2, q3) (body to
 * inertial, q = qz(psi) qy(theta) qx(phi)), dq/dt = q (x) (0, omega) / 2,
 * and reports ZYX angles (unwrapped to be continuous).  The linear
 * formulation drops omega x I omega and uses phi' = p, theta' = q, psi' = r
 * (the paper's attitude model A_a, B_a).
 *
 * Control: c = sat(c0 + K x(t - tau)) or sat(law(t, x(t - tau))), saturated
 * componentwise to [cmin, cmax].  With a delay tau > 0 the loop reads a
 * history of the accepted steps (cubic interpolation); before t0 the history
 * is zero (a disturbance that arrives at t0) or x0 (hist_initial = 1).
 */
#ifndef FLAPDYN_ROT3_H
#define FLAPDYN_ROT3_H

#include <stddef.h>

#include "flapdyn_batch.h"
#include "flapdyn_err.h"
#include "flapdyn_ode.h"

enum { FLAPDYN_ROT_EULER, FLAPDYN_ROT_QUATERNION, FLAPDYN_ROT_LINEAR, FLAPDYN_ROT_NFORMS };
extern const char *const flapdyn_rot_form_names[]; /* "euler", "quaternion", "linear" */

/* Feedback callback: c (3) from t and the (possibly delayed) x (6). */
typedef int (*flapdyn_law_fn)(double t, const double *x, double *c, void *ctx);

typedef struct flapdyn_rot3 {
  double I[9];       /* inertia about the CG, body axes (kg m^2), symmetric positive definite */
  double D[9];       /* damping torque per rate (N m s) */
  double G[9];       /* torque per control (N m / rad), columns dPhi, dTheta, barPhi */
  int form;          /* FLAPDYN_ROT_* */
  int has_K;         /* use K */
  double K[18];      /* 3 x 6 gain, c = K x */
  flapdyn_law_fn law; /* used when non-NULL (instead of K) */
  void *law_ctx;
  double c0[3];      /* control bias */
  double cmin[3], cmax[3]; /* saturation (use -INFINITY/INFINITY for none) */
  double delay;      /* sensing delay tau >= 0 (s) */
  int hist_initial;  /* pre-history x0 (1) or zero (0) */
  double torque[3];  /* external torque (N m), on during [t_on, t_off) */
  double t_on, t_off;
} flapdyn_rot3;

/* Defaults: form euler, no feedback, no saturation, no delay, no torque. */
void flapdyn_rot3_init(flapdyn_rot3 *m);
int flapdyn_rot3_check(const flapdyn_rot3 *m, flapdyn_err *err);

/* Simulate from x0 (6) through times t (nt, strictly increasing).  X (nt x 6)
   receives the states, C (nt x 3, may be NULL) the applied controls.
   opts: integrator options (its breaks/on_step are overridden). */
int flapdyn_rot3_simulate(const flapdyn_rot3 *m, const double *x0, size_t nt,
                          const double *t, const flapdyn_ode_opts *opts, double *X,
                          double *C, flapdyn_ode_stats *stats, flapdyn_progress *progress,
                          flapdyn_err *err);

/* A batch of nrun 3-DOF runs from X0 over [t0, t1] (flapdyn_rot3_batch and
   flapdyn_rot3_lockstep of flapdyn_lockstep.h). */
typedef struct flapdyn_rot3_batch_spec {
  const flapdyn_rot3 *model;    /* model->law must be NULL */
  size_t nrun;                  /* >= 1 */
  const double *X0;             /* nrun x 6 initial states */
  double t0, t1;                /* t0 < t1 */
  const flapdyn_ode_opts *opts; /* integrator (the lockstep batch reads rtol, atol only) */
  int threads;                  /* 0: all online cores; 1..FLAPDYN_PAR_MAXTHREADS */
  double settle_frac;           /* in (0, 1), see settle */
  /* Outputs, any may be NULL: Xf (nrun x 6) final states, peak (nrun x 3)
     largest |phi|, |theta|, |psi| over the accepted steps, settle (nrun) the
     time after which |omega| stays below settle_frac |omega0| (INFINITY if
     it does not), steps (nrun) accepted steps.  Every element is written (NaN
     rows for a run that failed with keep_going), so they need not be zeroed. */
  double *Xf, *peak, *settle, *steps;
  flapdyn_batch_fail *fail;     /* NULL: stop at the first failing run */
} flapdyn_rot3_batch_spec;

/* Check a batch spec (both kinds): model, no law, runs, finite X0, time
   span, settle fraction, thread count.  The errors name the value. */
int flapdyn_rot3_batch_check(const flapdyn_rot3_batch_spec *spec, flapdyn_err *err);

/* Run the batch in C over the engine's threads (flapdyn_par.h), each run
   integrated on its own.  On error the failing run is named. */
int flapdyn_rot3_batch(const flapdyn_rot3_batch_spec *spec, flapdyn_progress *progress,
                       flapdyn_err *err);

#endif
