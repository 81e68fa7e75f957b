/*
 * flapdyn_rot6.h -- 6-DOF flight of the rigid body of a hovering insect.
 *
 * Stroke-averaged (or wingbeat-resolved) flight of the rigid body, 12 states
 *   x = (xE, yE, zE, u, v, w, p, q, r, phi, theta, psi)
 * position of the CG in the inertial frame (x forward, y left, z UP at t0),
 * body velocity (m/s), body rates, ZYX Euler angles.
 *   m (v' + w x v) = F + m g_b,  g_b = g (sin theta, -cos theta sin phi, -cos theta cos phi)
 *   I w' = M - w x (I w),   r_E' = R(phi, theta, psi) v
 * Loads (F, M) about the CG, body axes: F0 + Dv (u v w p q r) + Dc c (the
 * derivative model: F0 = (0, 0, m g, 0, 0, 0) is the hover trim), or a
 * callback (e.g. blade-element loads, instantaneous or stroke-averaged).
 * Control c = sat(c0 + K x) with K 3 x 12.
 */
#ifndef FLAPDYN_ROT6_H
#define FLAPDYN_ROT6_H

#include <stddef.h>

#include "flapdyn_batch.h"
#include "flapdyn_err.h"
#include "flapdyn_ode.h"

typedef int (*flapdyn_loads_fn)(double t, const double vel[6], const double c[3],
                                double F[3], double M[3], void *ctx);

/* Loads that jump where one of nmodes switching functions changes sign
   (the blade-element strips: flapdyn_bem_switches, flapdyn_bem_loads_frozen),
   given as switching functions g(t, vel, c) and the loads with frozen modes
   mode[i] = +-1 (a smooth continuation past g_i = 0, equal to the loads
   while mode[i] g_i > 0).  With method dop853, flapdyn_rot6_simulate, the
   batch and flapdyn_wingbeat integrate them with event location
   (flapdyn_ode_switches): the same solution, resolved at the switches. */
typedef void (*flapdyn_switch_fn)(double t, const double vel[6], const double c[3], double *g,
                                  void *ctx);
typedef int (*flapdyn_modal_loads_fn)(double t, const double vel[6], const double c[3],
                                      const double *mode, double F[3], double M[3], void *ctx);
#define FLAPDYN_ROT6_MAXMODES 64

typedef struct flapdyn_rot6 {
  double mass, g;
  double I[9];
  double F0[6];     /* loads at zero velocity and control */
  double Dv[36];    /* 6 x 6: d(X Y Z L M N)/d(u v w p q r) */
  double Dc[18];    /* 6 x 3: d(loads)/d(dPhi dTheta barPhi) */
  flapdyn_loads_fn loads; /* if non-NULL replaces F0 + Dv v + Dc c */
  void *loads_ctx;
  /* optional, with loads (same ctx): 0 < nmodes <= FLAPDYN_ROT6_MAXMODES */
  size_t nmodes;
  flapdyn_switch_fn switches;
  flapdyn_modal_loads_fn modal_loads;
  int has_K;
  double K[36];     /* 3 x 12 */
  double c0[3], cmin[3], cmax[3];
} flapdyn_rot6;

void flapdyn_rot6_init(flapdyn_rot6 *m);
int flapdyn_rot6_check(const flapdyn_rot6 *m, flapdyn_err *err);
/* Right-hand side (ctx = a prepared flapdyn_rot6_run, see below). */
typedef struct flapdyn_rot6_run {
  const flapdyn_rot6 *m;
  double Iinv[9];
  int status;
  int frozen;                          /* the rhs uses modal_loads with mode */
  double mode[FLAPDYN_ROT6_MAXMODES];
  flapdyn_ode_switches sw;             /* for the 12 states, ctx = this run */
} flapdyn_rot6_run;
int flapdyn_rot6_prepare(flapdyn_rot6_run *r, const flapdyn_rot6 *m, flapdyn_err *err);
int flapdyn_rot6_rhs(double t, const double *x, double *dx, void *run);
/* Event location for modal loads: if the model has them and o->method is
   dop853, r->frozen = 1 and o->switches = &r->sw (else r->frozen = 0 and
   o->switches = NULL).  Before flapdyn_ode_alloc/solve with o. */
void flapdyn_rot6_use_switches(flapdyn_rot6_run *r, flapdyn_ode_opts *o);
/* The modes from the signs of the switching functions at the 12 states x
   (reset), and the switching functions signed by the modes (eval). */
void flapdyn_rot6_modes_reset(flapdyn_rot6_run *r, double t, const double *x);
void flapdyn_rot6_modes_eval(const flapdyn_rot6_run *r, double t, const double *x, double *g);
/* Applied control at (t, x). */
void flapdyn_rot6_control(const flapdyn_rot6 *m, const double *x, double *c);
/* Simulate: X (nt x 12), C (nt x 3, may be NULL). */
int flapdyn_rot6_simulate(const flapdyn_rot6 *m, const double *x0, size_t nt, const double *t,
                          const flapdyn_ode_opts *opts, double *X, double *C,
                          flapdyn_ode_stats *stats, flapdyn_progress *progress,
                          flapdyn_err *err);

/* A batch of nrun 6-DOF runs (the spec of flapdyn_rot6_batch). */
typedef struct flapdyn_rot6_batch_spec {
  const flapdyn_rot6 *model;    /* model->loads, if any, must be safe to call from several
                                   threads (the blade-element ones are) */
  size_t nrun;                  /* >= 1 */
  const double *X0;             /* nrun x 12 initial states */
  double t0, t1;                /* t0 < t1, finite */
  const flapdyn_ode_opts *opts; /* integrator */
  int threads;                  /* 0: all online cores; 1..FLAPDYN_PAR_MAXTHREADS */
  /* Outputs, any may be NULL: Xf (nrun x 12) final states, steps (nrun)
     accepted steps; every element is written (NaN rows for a run that
     failed with keep_going), so they need not be zeroed. */
  double *Xf, *steps;
  flapdyn_batch_fail *fail;     /* NULL: stop at the first failing run; else
                                   as for flapdyn_rot3_batch (flapdyn_rot3.h) */
} flapdyn_rot6_batch_spec;

/* Run the batch on flapdyn_batch_run, each run integrated on its own.  On
   error the failing run is named. */
int flapdyn_rot6_batch(const flapdyn_rot6_batch_spec *spec, flapdyn_progress *progress,
                       flapdyn_err *err);

#endif
