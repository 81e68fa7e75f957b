/*
 * flapdyn_lockstep.h -- lockstep batches of the nonlinear 3-DOF Euler-angle
 * closed loop: groups of FLAPDYN_LOCKSTEP_G runs advanced together by one
 * embedded Dormand-Prince 8(5,3) pair (DOP853, Hairer's coefficients) with
 * ONE adaptive step per group, chosen from the largest error norm of the
 * group (each run is integrated at least as accurately as alone).  The
 * states are stored structure-of-arrays (component x lane) so that the
 * right-hand side and the stage combinations vectorise.
 *
 * Model: the same equations as flapdyn_rot3 (flapdyn_rot3.h), form euler:
 *   I domega/dt = D omega + G (c0 + K x) - omega x (I omega)
 *   phi' = p + (q sin phi + r cos phi) tan theta, theta' = q cos phi - r sin phi,
 *   psi' = (q sin phi + r cos phi) / cos theta
 * Only the gain-matrix loop without delay, saturation or torque pulse is
 * handled (flapdyn_lockstep_supported tells); the others go through
 * flapdyn_rot3_batch.
 */
#ifndef FLAPDYN_LOCKSTEP_H
#define FLAPDYN_LOCKSTEP_H

#include <stddef.h>

#include "flapdyn_err.h"
#include "flapdyn_rot3.h"

#define FLAPDYN_LOCKSTEP_G 8 /* runs per group (lanes) */

/* 1 if m can be run in lockstep (form euler, no law, no delay, no
   saturation, no torque pulse), else 0 and a reason in err (if non-NULL). */
int flapdyn_lockstep_supported(const flapdyn_rot3 *m, flapdyn_err *err);

/* The batch of spec (flapdyn_rot3.h) with the tolerances spec->opts->rtol,
   atol (per component |err_i| <= atol + rtol max(|y_i|, |ynew_i|); the
   other options are not used; spec->fail must be NULL or not keep_going),
   over the engine's threads (flapdyn_par.h), one group of runs per work
   item.  Outputs as flapdyn_rot3_batch: Xf, peak (largest |angle| over the
   accepted steps), settle, steps (accepted steps of the run's group).
   Errors name the run (1-based) and the time: a non-finite state
   (FLAPDYN_ENONFINITE), a step-size underflow or more than 2e6 steps in a
   group (FLAPDYN_ESTEP), FLAPDYN_EINTR when flapdyn_interrupted(). */
int flapdyn_rot3_lockstep(const flapdyn_rot3_batch_spec *spec, flapdyn_progress *progress,
                          flapdyn_err *err);

#endif
