/*
 * flapdyn_ode.h -- initial-value problems through GSL odeiv2 and flapdyn's
 * own DOP853.
 *
 * Methods (selectable by name, luaL_checkoption style):
 *   "rk8pd"  Dormand-Prince 8(7), adaptive (default)
 *   "rkf45"  Runge-Kutta-Fehlberg 4(5), adaptive
 *   "rkck"   Cash-Karp 4(5), adaptive
 *   "rk4"    classical 4th order, FIXED step h (opts.h)
 *   "dop853" Dormand-Prince 8(5,3) of Hairer's dop853 (flapdyn's own, not
 *            GSL's), adaptive, with its 7th-order dense output: the output
 *            times are interpolated, not stepped to, so a fine output grid
 *            costs no extra steps (3 extra evaluations in a step that holds
 *            output times); 12 evaluations per step (the last is the next
 *            step's first), 11 per rejected one
 * Error control (adaptive methods): per component |err_i| <= atol + rtol |y_i|
 * (gsl_odeiv2_control_standard_new(atol, rtol, 1, 0)).
 *
 * Output: the state at each requested time t[0..nt-1] (t[0] is the initial
 * time, strictly increasing), reached by stepping exactly to each time
 * (dop853: by its dense output; the last time is stepped to).
 * Breakpoints (discontinuities of the right-hand side, e.g. the start and end
 * of a torque pulse) restart the stepper there.
 *
 * Switches (dop853 only; the other methods ignore them): a right-hand side
 * that jumps where one of m switching functions changes sign (a mode
 * switch), integrated exactly across the jumps (Hairer's event location with
 * frozen modes).  The caller keeps the modes in the rhs's ctx; within a step
 * the rhs uses the frozen modes (a smooth continuation past the switch).
 * After each accepted step the solver evaluates g (signed so that g_i >= 0
 * while mode i is right) at the step's end; if some g_i < 0 it locates the
 * earliest sign change on the 7th-order dense output (Illinois on min_i g_i,
 * to a few ulps of t), ends the step there, flips every mode whose g is
 * negative there and restarts from the interpolated state (stats.events).
 * A switch that changes sign twice within one step goes unnoticed (as with
 * any event location on a grid of steps); one that the flow slides along
 * (flipped back at once) ends every step there until max_steps.
 *
 * Failures carry the time: step-size underflow (ESTEP), a state that becomes
 * non-finite or larger than 1e150 (ENONFINITE), too many steps (ESTEP), an
 * interrupt (EINTR, polled every step), or the right-hand side's own status
 * (e.g. EBADFUNC from a Lua callback; its message is left to the caller).
 */
#ifndef FLAPDYN_ODE_H
#define FLAPDYN_ODE_H

#include <stddef.h>

#include "flapdyn_err.h"

enum { FLAPDYN_ODE_RK8PD, FLAPDYN_ODE_RKF45, FLAPDYN_ODE_RKCK, FLAPDYN_ODE_RK4,
       FLAPDYN_ODE_DOP853, FLAPDYN_ODE_NMETHODS };

/* NULL-terminated list of method names, index = method code. */
extern const char *const flapdyn_ode_method_names[];

/* Right-hand side: dydt = f(t, y).  Returns FLAPDYN_OK or an error code. */
typedef int (*flapdyn_ode_fn)(double t, const double *y, double *dydt, void *ctx);
/* Called after every accepted step (t, y at the step's end); non-zero stops. */
typedef int (*flapdyn_ode_stepfn)(double t, const double *y, void *ctx);

/* Mode switches (see above); every callback gets the ctx of the rhs. */
typedef struct flapdyn_ode_switches {
  size_t m; /* number of switching functions, 1..1000000 */
  /* set every mode from the state (at the start of a run) */
  void (*reset)(double t, const double *y, void *ctx);
  /* g[0..m-1] at (t, y), each signed by its mode: g_i >= 0 while mode i is
     right.  Cheap compared with the rhs (no loads). */
  void (*eval)(double t, const double *y, double *g, void *ctx);
  /* switch mode i (g_i changes sign) */
  void (*flip)(size_t i, void *ctx);
} flapdyn_ode_switches;

typedef struct flapdyn_ode_opts {
  int method;        /* FLAPDYN_ODE_* */
  double atol, rtol; /* adaptive tolerances (defaults 1e-10, 1e-8) */
  double h;          /* fixed step of rk4, and first trial step of the others
                        (0: rk4 uses span/10000, adaptive ones 1e-6 * span) */
  double hmax;       /* largest step (0: unlimited) */
  size_t max_steps;  /* 0: 10^7 */
  const double *breaks; /* optional sorted breakpoints */
  size_t nbreaks;
  flapdyn_ode_stepfn on_step; /* may be NULL; gets the ctx of the rhs */
  const flapdyn_ode_switches *switches; /* may be NULL; dop853 only */
} flapdyn_ode_opts;

typedef struct flapdyn_ode_stats {
  size_t steps;    /* accepted steps */
  size_t failed;   /* rejected trial steps */
  size_t events;   /* mode switches located (opts.switches; steps ended there) */
  double t;        /* time reached (the failure time on error) */
} flapdyn_ode_stats;

void flapdyn_ode_defaults(flapdyn_ode_opts *o);
/* Method code for a name, or -1. */
int flapdyn_ode_method(const char *name);

/* Reusable workspace for systems of dimension n (no allocation per run). */
typedef struct flapdyn_ode flapdyn_ode;
flapdyn_ode *flapdyn_ode_alloc(size_t n, const flapdyn_ode_opts *o, flapdyn_err *err);
void flapdyn_ode_free(flapdyn_ode *w);

/* Integrate from y0 at t[0]; Y (nt x n, row-major) receives y at each t[k]
   (row 0 = y0).  progress may be NULL (only call it from the main thread).
   stats may be NULL. */
int flapdyn_ode_run(flapdyn_ode *w, flapdyn_ode_fn f, void *ctx, const double *y0,
                    size_t nt, const double *t, double *Y, flapdyn_ode_stats *stats,
                    flapdyn_progress *progress, flapdyn_err *err);

/* One-shot: alloc + run + free. */
int flapdyn_ode_solve(size_t n, flapdyn_ode_fn f, void *ctx, const double *y0, size_t nt,
                      const double *t, double *Y, const flapdyn_ode_opts *o,
                      flapdyn_ode_stats *stats, flapdyn_progress *progress,
                      flapdyn_err *err);

/* Validate options (tolerances positive and finite, ...). */
int flapdyn_ode_check_opts(const flapdyn_ode_opts *o, flapdyn_err *err);
/* Validate an output time grid: nt >= 2, finite, strictly increasing. */
int flapdyn_check_times(size_t nt, const double *t, flapdyn_err *err);
/* Times t[0..nt-1] finite and strictly increasing (any nt), else EDOM/EINVAL
   naming the element. */
int flapdyn_check_increasing(size_t nt, const double *t, flapdyn_err *err);

#endif
