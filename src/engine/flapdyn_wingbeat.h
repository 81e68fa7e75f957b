/*
 * flapdyn_wingbeat.h -- wingbeat-resolved flight: the 6-DOF body of
 * flapdyn_rot6.h driven by the instantaneous quasi-steady blade-element loads
 * of both wings (flapdyn_bem.h), its periodic hover orbit, and the Floquet
 * multipliers of the linearisation along that orbit beside the eigenvalues
 * of the stroke-averaged model.
 *
 * Reduced state for the periodic analysis (the loads depend neither on the
 * position nor on the heading): z8 = (u, v, w, p, q, r, phi, theta), indices
 * 3..10 of the 12-state vector.
 */
#ifndef FLAPDYN_WINGBEAT_H
#define FLAPDYN_WINGBEAT_H

#include <stddef.h>

#include "flapdyn_bem.h"
#include "flapdyn_err.h"
#include "flapdyn_ode.h"
#include "flapdyn_rot6.h"

typedef struct flapdyn_floquet_result {
  double orbit[12];          /* state at t = 0 on the periodic orbit (position, psi = 0) */
  double mu_re[8], mu_im[8]; /* Floquet multipliers (flapdyn_eig order) */
  double ex_re[8], ex_im[8]; /* characteristic exponents log(mu)/T */
  double ev_re[8], ev_im[8]; /* eigenvalues of the stroke-averaged model at hover */
  double residual;           /* max |z8(T) - z8(0)| on the orbit */
  int iterations;            /* Newton iterations */
} flapdyn_floquet_result;

/* Periodic orbit (Newton shooting from zero velocity and attitude), the
   monodromy of z8 over one wingbeat T = 1/n by central differences, its
   multipliers and exponents, and the eigenvalues of the stroke-averaged model
   (the Jacobian of flapdyn_rot6_rhs with stroke-averaged blade-element loads
   at hover, central differences).  resolved/averaged: the same body with
   loads = flapdyn_bem_loads_force / flapdyn_bem_loads_average. */
int flapdyn_wingbeat_floquet(const flapdyn_rot6 *resolved, const flapdyn_rot6 *averaged,
                             double T, const flapdyn_ode_opts *o, flapdyn_floquet_result *res,
                             flapdyn_err *err);

/* flapdyn_wingbeat_floquet for n insects (resolved[i], averaged[i], T[i])
   on flapdyn_batch_run over nthreads threads (0: all CPUs); res (n).  A
   failed insect (with fail->keep_going) gets res[i].iterations = -1 and NaN
   numbers; otherwise the first failure stops the batch ("insect <i>: ..."). */
int flapdyn_wingbeat_floquet_batch(size_t n, const flapdyn_rot6 *resolved,
                                   const flapdyn_rot6 *averaged, const double *T,
                                   const flapdyn_ode_opts *o, int nthreads,
                                   flapdyn_floquet_result *res, flapdyn_progress *progress,
                                   flapdyn_batch_fail *fail, flapdyn_err *err);

#endif
