/*
 * flapdyn_par.h -- the engine's one parallel-for: thread count, work
 * distribution, progress, interrupt polling and the first error.
 *
 * flapdyn_par_for runs body(lo, hi, ...) over [0, count) in chunks of
 * `grain` items that the threads claim one after another (dynamic
 * scheduling: a slow item delays only its own thread).  The calling thread
 * works too and is the only one that reports progress (after each of its
 * chunks, with the items done by all threads) and the only one that touches
 * the caller's flapdyn_progress.  Before each claim every thread polls
 * flapdyn_interrupted().  A body that fails returns its status with a
 * message (naming the item) in its err; no further chunks are handed out,
 * and flapdyn_par_for returns the failure of the lowest-numbered chunk
 * among those that failed (an interrupt only if nothing else failed:
 * FLAPDYN_EINTR, "interrupted!").  A thread that cannot be started leaves
 * its share to the others.
 */
#ifndef FLAPDYN_PAR_H
#define FLAPDYN_PAR_H

#include <stddef.h>

#include "flapdyn_err.h"

/* The largest thread count accepted anywhere (every `threads` argument of
   the engine and the Lua API). */
#define FLAPDYN_PAR_MAXTHREADS 256

/* Resolve a requested thread count: 0 = all online cores (at most
   FLAPDYN_PAR_MAXTHREADS), 1..FLAPDYN_PAR_MAXTHREADS as given.  EINVAL
   ("threads is -1, expected 0 (all cores) or 1..256") otherwise.  *nthreads
   may be NULL (a check only). */
int flapdyn_par_threads(int requested, int *nthreads, flapdyn_err *err);

typedef struct flapdyn_par_spec {
  size_t count;  /* items 0..count-1 */
  size_t grain;  /* items per claim (>= 1; 0: count / (16 threads), at least 1) */
  int threads;   /* 0: all online cores; 1..FLAPDYN_PAR_MAXTHREADS */
  /* Per-thread state, may be NULL: init sets *local (or fails with a status
     and message), fini releases it (called for every successful init). */
  int (*init)(void **local, flapdyn_err *err, void *ctx);
  /* Items [lo, hi): FLAPDYN_OK, or a status and message. */
  int (*body)(size_t lo, size_t hi, void *local, flapdyn_err *err, void *ctx);
  void (*fini)(void *local, void *ctx);
  void *ctx;
  const flapdyn_progress *progress; /* may be NULL */
} flapdyn_par_spec;

/* Run the loop (see above).  *threads_used (may be NULL) receives the number
   of threads that ran, the caller's included.  count == 0 returns OK at once.
   Errors: EINVAL (threads out of range, no body), ENOMEM, or the body's. */
int flapdyn_par_for(const flapdyn_par_spec *spec, int *threads_used, flapdyn_err *err);

/* Run fn(job) on a thread of its own while the calling thread waits,
   polling flapdyn_interrupted() every 20 ms: for one long call that cannot
   poll the flag itself (a large LAPACK routine).  Returns fn's status, and
   the job is the caller's again; on an interrupt returns FLAPDYN_EINTR at
   once and abandons the job: fn finishes in the background and the thread
   then calls release(job) (may be NULL), so an abandoned job must own
   everything fn touches.  If no thread can be started, fn runs on the
   calling thread. */
int flapdyn_par_call(int (*fn)(void *job), void *job, void (*release)(void *job));

#endif
