/* flapdyn_par.c -- the engine's one parallel-for (see flapdyn_par.h). */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* sched_getcpu, CPU_SET, pthread_attr_setaffinity_np */
#endif
#include "flapdyn_par.h"

#include <pthread.h>
#if defined(__linux__)
#include <sched.h>
#define PAR_PLACE 1
#else
#define PAR_PLACE 0
#endif
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

int flapdyn_par_threads(int requested, int *nthreads, flapdyn_err *err) {
  if (requested < 0 || requested > FLAPDYN_PAR_MAXTHREADS)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "threads is %d, expected 0 (all cores) or 1..%d",
                        requested, FLAPDYN_PAR_MAXTHREADS);
  int n = requested;
  if (n == 0) {
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    n = ncpu < 1 ? 1 : ncpu > FLAPDYN_PAR_MAXTHREADS ? FLAPDYN_PAR_MAXTHREADS : (int)ncpu;
  }
  if (nthreads) *nthreads = n;
  return FLAPDYN_OK;
}

typedef struct par_run {
  const flapdyn_par_spec *s;
  size_t grain;
  atomic_size_t next, done;
  atomic_int stop;
  pthread_mutex_t mu; /* guards the failure below */
  int status;         /* FLAPDYN_OK, or of the lowest failing chunk (EINTR last) */
  size_t bad_lo;
  flapdyn_err err;
#if PAR_PLACE
  int placed;      /* workers start on given CPUs, then get `mask` back */
  cpu_set_t mask;  /* the caller's affinity */
#endif
} par_run;

/* Keep a failure if it is the first, or comes from a lower chunk, or
   replaces an interrupt; every failure stops the handing out of chunks. */
static void par_failed(par_run *r, int st, size_t lo, const flapdyn_err *e) {
  pthread_mutex_lock(&r->mu);
  int better = r->status == FLAPDYN_OK ||
               (st != FLAPDYN_EINTR && (r->status == FLAPDYN_EINTR || lo < r->bad_lo));
  if (better) {
    r->status = st;
    r->bad_lo = lo;
    r->err = *e;
  }
  pthread_mutex_unlock(&r->mu);
  atomic_store(&r->stop, 1);
}

static void par_work(par_run *r, int is_main) {
  const flapdyn_par_spec *s = r->s;
  const flapdyn_progress *prog = is_main ? s->progress : NULL;
  void *local = NULL;
  flapdyn_err e;
  flapdyn_err_clear(&e);
  if (s->init) {
    int st = s->init(&local, &e, s->ctx);
    if (st) {
      par_failed(r, st, 0, &e);
      return;
    }
  }
  for (;;) {
    if (atomic_load(&r->stop)) break;
    if (flapdyn_interrupted()) {
      flapdyn_fail(&e, FLAPDYN_EINTR, "interrupted!");
      par_failed(r, FLAPDYN_EINTR, (size_t)-1, &e);
      break;
    }
    size_t lo = atomic_fetch_add(&r->next, r->grain);
    if (lo >= s->count) break;
    size_t hi = s->count - lo < r->grain ? s->count : lo + r->grain;
    int st = s->body(lo, hi, local, &e, s->ctx);
    if (st) {
      if (st == FLAPDYN_EINTR) flapdyn_fail(&e, FLAPDYN_EINTR, "interrupted!");
      par_failed(r, st, lo, &e);
      break;
    }
    size_t d = atomic_fetch_add(&r->done, hi - lo) + (hi - lo);
    if (prog && prog->fn) prog->fn(d, s->count, prog->ctx);
  }
  if (s->fini) s->fini(local, s->ctx);
}

static void *par_thread(void *v) {
#if PAR_PLACE
  par_run *r = v;
  if (r->placed) pthread_setaffinity_np(pthread_self(), sizeof r->mask, &r->mask);
#endif
  par_work(v, 0);
  return NULL;
}

/* Where worker t (1..nth-1) starts.  Linux tends to start a new thread on
   its creator's CPU and to move it only at the next load balance, a few ms
   later: on the 2-core development machine a loop of 2 x 3 ms took 4.6 ms
   in 6 of 10 tries (and simulate_batch's 1000 runs, W2, 6.8 ms instead of
   4.0 in 7 of 10 fresh processes).  So the workers are created on the
   other CPUs of the caller's affinity set in turn (never on the caller's
   own), and each gets the whole set back as soon as it runs (a running
   thread stays where it is; test_par.c checks that none stays pinned).
   Returns 0 (no placement: attr untouched) when the set has one CPU or is
   unknown. */
#if PAR_PLACE
static int par_place(par_run *r, int t, pthread_attr_t *at) {
  if (!r->placed) return 0;
  int me = sched_getcpu(), ncpu = CPU_COUNT(&r->mask), k = 0, want = (t - 1) % (ncpu - 1);
  for (int c = 0; c < CPU_SETSIZE; c++) {
    if (!CPU_ISSET(c, &r->mask) || c == me) continue;
    if (k++ == want) {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(c, &one);
      return pthread_attr_setaffinity_np(at, sizeof one, &one) == 0;
    }
  }
  return 0;
}
#endif

int flapdyn_par_for(const flapdyn_par_spec *s, int *threads_used, flapdyn_err *err) {
  if (threads_used) *threads_used = 0;
  if (s == NULL || s->body == NULL)
    return flapdyn_fail(err, FLAPDYN_EINVAL, "parallel loop: no body");
  int nth;
  int st = flapdyn_par_threads(s->threads, &nth, err);
  if (st) return st;
  if (s->count == 0) return FLAPDYN_OK;
  size_t grain = s->grain;
  if (grain == 0) grain = s->count / (16 * (size_t)nth);
  if (grain == 0) grain = 1;
  size_t nchunk = (s->count - 1) / grain + 1;
  if ((size_t)nth > nchunk) nth = (int)nchunk;

  par_run *r = malloc(sizeof *r);
  pthread_t *tid = malloc(sizeof *tid * (size_t)nth); /* nth - 1 used */
  if (r == NULL || tid == NULL) {
    free(r);
    free(tid);
    return flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory for %d threads", nth);
  }
  r->s = s;
  r->grain = grain;
  atomic_init(&r->next, 0);
  atomic_init(&r->done, 0);
  atomic_init(&r->stop, 0);
  pthread_mutex_init(&r->mu, NULL);
  r->status = FLAPDYN_OK;
  r->bad_lo = 0;
  flapdyn_err_clear(&r->err);

  int started = 0;
#if PAR_PLACE
  r->placed = nth > 1 && sched_getaffinity(0, sizeof r->mask, &r->mask) == 0 &&
              CPU_COUNT(&r->mask) > 1 && sched_getcpu() >= 0;
#endif
  for (int t = 1; t < nth; t++) {
    pthread_attr_t at, *pa = NULL;
#if PAR_PLACE
    if (pthread_attr_init(&at) == 0) {
      if (par_place(r, t, &at)) pa = &at;
      else pthread_attr_destroy(&at);
    }
#else
    (void)at;
#endif
    int rc = pthread_create(&tid[started], pa, par_thread, r);
    if (rc != 0 && pa) rc = pthread_create(&tid[started], NULL, par_thread, r);
    if (pa) pthread_attr_destroy(pa);
    if (rc == 0) started++;
  }
  par_work(r, 1); /* the calling thread works too and reports progress */
  for (int t = 0; t < started; t++) pthread_join(tid[t], NULL);

  if (s->progress && s->progress->fn)
    s->progress->fn(atomic_load(&r->done), s->count, s->progress->ctx);
  st = r->status;
  if (st && err) {
    *err = r->err;
    err->code = st;
  }
  if (threads_used) *threads_used = 1 + started;
  pthread_mutex_destroy(&r->mu);
  free(tid);
  free(r);
  return st;
}

/* ------------------------------------------------------------ one call */

typedef struct par_call {
  pthread_mutex_t mu;
  pthread_cond_t cv;
  int done, abandoned, st;
  int (*fn)(void *);
  void *job;
  void (*release)(void *);
} par_call;

static void call_free(par_call *c) {
  pthread_mutex_destroy(&c->mu);
  pthread_cond_destroy(&c->cv);
  free(c);
}

static void *call_thread(void *v) {
  par_call *c = v;
  int st = c->fn(c->job);
  pthread_mutex_lock(&c->mu);
  c->st = st;
  c->done = 1;
  int abandoned = c->abandoned;
  pthread_cond_signal(&c->cv);
  pthread_mutex_unlock(&c->mu);
  if (abandoned) { /* the caller has gone: the job and c are ours */
    if (c->release) c->release(c->job);
    call_free(c);
  }
  return NULL;
}

int flapdyn_par_call(int (*fn)(void *job), void *job, void (*release)(void *job)) {
  par_call *c = calloc(1, sizeof *c);
  if (c == NULL) return fn(job); /* run it here, uninterruptible */
  c->fn = fn;
  c->job = job;
  c->release = release;
  pthread_mutex_init(&c->mu, NULL);
  pthread_cond_init(&c->cv, NULL);
  pthread_attr_t at;
  pthread_t th;
  int rc = pthread_attr_init(&at);
  if (rc == 0) {
    pthread_attr_setdetachstate(&at, PTHREAD_CREATE_DETACHED);
    pthread_attr_setstacksize(&at, 8u << 20);
    rc = pthread_create(&th, &at, call_thread, c);
    pthread_attr_destroy(&at);
  }
  if (rc != 0) { /* no thread: run it here, uninterruptible */
    call_free(c);
    return fn(job);
  }
  pthread_mutex_lock(&c->mu);
  while (!c->done && !flapdyn_interrupted()) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_nsec += 20 * 1000000L;
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&c->cv, &c->mu, &ts);
  }
  int done = c->done, st = c->st;
  if (!done) c->abandoned = 1; /* the thread releases the job and frees c */
  pthread_mutex_unlock(&c->mu);
  if (!done) return FLAPDYN_EINTR;
  call_free(c);
  return st;
}
