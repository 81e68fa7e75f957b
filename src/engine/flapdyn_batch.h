/*
 * flapdyn_batch.h -- the batch driver of the engine's independent-run
 * batches (flapdyn_rot3_batch, flapdyn_rot6_batch, the Floquet batch) and
 * their failure policy.
 */
#ifndef FLAPDYN_BATCH_H
#define FLAPDYN_BATCH_H

#include <stddef.h>

#include "flapdyn_err.h"

/* Failure policy of a batch.  With keep_going, a run that fails (blow-up,
   step-size failure) is recorded -- status[i] its code (FLAPDYN_OK for the
   runs that succeeded), t_fail[i] the time it failed (NaN otherwise), its
   rows of Xf, peak, settle and steps NaN -- nfailed counts them, and the
   other runs go on; an interrupt still stops the batch.  status and t_fail
   may be NULL. */
typedef struct flapdyn_batch_fail {
  int keep_going;
  int *status;      /* nrun */
  double *t_fail;   /* nrun */
  size_t nfailed;   /* out */
} flapdyn_batch_fail;

/* The batch driver of the engine's independent-run batches (3-DOF, 6-DOF,
   Floquet), on flapdyn_par_for: items 0..n-1 over nthreads threads (0: all
   online CPUs, else 1..FLAPDYN_PAR_MAXTHREADS; the
   calling thread is one of them and the only one that calls progress),
   each thread with its own workspace from ws_new (NULL: none; on failure it
   returns NULL and sets err).  item returns FLAPDYN_OK or a code with a
   message in err and the failure time in *t_fail (NaN if none).  The first
   failure stops the batch ("<what> <i>: message", 1-based), unless
   fail->keep_going: then soft_fail(i, ctx) blanks the item's outputs and
   the others go on (fail as for flapdyn_rot3_batch); an interrupt
   (EINTR, polled by the integrator) and ENOMEM always stop it. */
typedef struct flapdyn_batch_job {
  size_t n;
  int nthreads;
  void *ctx;
  void *(*ws_new)(flapdyn_err *err, void *ctx);
  void (*ws_free)(void *ws);
  int (*item)(size_t i, void *ws, double *t_fail, flapdyn_err *err, void *ctx);
  void (*soft_fail)(size_t i, void *ctx);
  const char *what; /* "run", "insect" */
} flapdyn_batch_job;
int flapdyn_batch_run(const flapdyn_batch_job *j, flapdyn_progress *progress,
                      flapdyn_batch_fail *fail, flapdyn_err *err);

#endif
