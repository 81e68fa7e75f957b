/* flapdyn_batch.c -- the driver of the engine's independent-run batches
   (3-DOF, 6-DOF, Floquet) on flapdyn_par_for. */
#include "flapdyn_batch.h"

#include <math.h>
#include <stdatomic.h>

#include "flapdyn_par.h"

/* The batch driver (flapdyn_batch_run, flapdyn_batch.h) on the engine's
   parallel-for: one item a claim, a workspace per thread, the failure
   policy (keep_going) applied here once for every batch. */
typedef struct driver {
  const flapdyn_batch_job *j;
  flapdyn_batch_fail *fail; /* NULL or keep_going == 0: stop at the first failure */
  atomic_size_t nfailed;
} driver;

static int driver_init(void **local, flapdyn_err *err, void *v) {
  const flapdyn_batch_job *j = ((driver *)v)->j;
  *local = NULL;
  if (j->ws_new == NULL) return FLAPDYN_OK;
  flapdyn_err_clear(err);
  *local = j->ws_new(err, j->ctx);
  if (*local == NULL) return err->code ? err->code : FLAPDYN_ENOMEM;
  return FLAPDYN_OK;
}

static void driver_fini(void *local, void *v) {
  const flapdyn_batch_job *j = ((driver *)v)->j;
  if (j->ws_free) j->ws_free(local);
}

static int driver_items(size_t lo, size_t hi, void *local, flapdyn_err *err, void *v) {
  driver *d = v;
  const flapdyn_batch_job *j = d->j;
  flapdyn_batch_fail *fail = d->fail;
  for (size_t i = lo; i < hi; i++) {
    double t_fail = NAN;
    flapdyn_err e;
    flapdyn_err_clear(&e);
    int st = j->item(i, local, &t_fail, &e, j->ctx);
    if (st && st != FLAPDYN_EINTR && st != FLAPDYN_ENOMEM && fail && fail->keep_going) {
      /* record the failed item, let the job NaN its rows, and go on */
      if (fail->status) fail->status[i] = st;
      if (fail->t_fail) fail->t_fail[i] = t_fail;
      if (j->soft_fail) j->soft_fail(i, j->ctx);
      atomic_fetch_add(&d->nfailed, 1);
      continue;
    }
    if (st == FLAPDYN_EINTR) return st;
    if (st) return flapdyn_fail(err, st, "%s %zu: %s", j->what, i + 1, e.msg);
    if (fail && fail->status) fail->status[i] = FLAPDYN_OK;
    if (fail && fail->t_fail) fail->t_fail[i] = NAN;
  }
  return FLAPDYN_OK;
}

int flapdyn_batch_run(const flapdyn_batch_job *j, flapdyn_progress *progress,
                      flapdyn_batch_fail *fail, flapdyn_err *err) {
  if (j->n == 0) return flapdyn_fail(err, FLAPDYN_EINVAL, "%s count is 0, expected >= 1", j->what);
  driver d = {j, fail, 0};
  atomic_init(&d.nfailed, 0);
  if (fail) fail->nfailed = 0;
  flapdyn_par_spec ps = {j->n, 1, j->nthreads, driver_init, driver_items, driver_fini, &d,
                         progress};
  int st = flapdyn_par_for(&ps, NULL, err);
  if (fail) fail->nfailed = atomic_load(&d.nfailed);
  return st;
}
