/* test_par.c -- unit tests of the engine's parallel-for (flapdyn_par.h).
   Reference values: closed forms (every index visited once: the sum of
   0..n-1 is n(n-1)/2; the item counts of a progress report), and the
   documented rules (thread range, lowest failing chunk kept, an interrupt
   only when nothing else failed, per-thread state set up and released once
   per thread; a single call returns at an interrupt well before it ends and
   an abandoned job is released by the thread, a finished one is not). */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* sched_getaffinity, CPU_EQUAL */
#endif
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

#include "flapdyn_par.h"

typedef struct counts {
  unsigned char *seen;    /* count */
  atomic_size_t sum;      /* sum of the indices */
  atomic_int inits, finis;
  size_t fail_at;         /* (size_t)-1: none */
  int interrupt_at_start; /* raise the interrupt flag in the first chunk */
  size_t last_done, calls;
  size_t total;
} counts;

static int c_init(void **local, flapdyn_err *err, void *v) {
  counts *c = v;
  atomic_fetch_add(&c->inits, 1);
  *local = malloc(16);
  return *local ? FLAPDYN_OK : flapdyn_fail(err, FLAPDYN_ENOMEM, "no memory");
}

static void c_fini(void *local, void *v) {
  atomic_fetch_add(&((counts *)v)->finis, 1);
  free(local);
}

static int c_body(size_t lo, size_t hi, void *local, flapdyn_err *err, void *v) {
  counts *c = v;
  assert_non_null(local);
  if (c->interrupt_at_start) flapdyn_interrupt();
  for (size_t i = lo; i < hi; i++) {
    if (i >= c->fail_at && c->fail_at != (size_t)-1)
      return flapdyn_fail(err, FLAPDYN_ENOCONV, "item %zu failed", i + 1);
    c->seen[i]++;
    atomic_fetch_add(&c->sum, i);
  }
  return FLAPDYN_OK;
}

static void c_progress(size_t done, size_t total, void *v) {
  counts *c = v;
  assert_true(done >= c->last_done); /* monotone: one reporting thread */
  assert_int_equal(total, c->total);
  c->last_done = done;
  c->calls++;
}

static counts *new_counts(size_t n) {
  counts *c = calloc(1, sizeof *c);
  c->seen = calloc(n ? n : 1, 1);
  c->fail_at = (size_t)-1;
  c->total = n;
  return c;
}

static void free_counts(counts *c) {
  free(c->seen);
  free(c);
}

static void test_threads(void **state) {
  (void)state;
  flapdyn_err err;
  int n = -5;
  assert_int_equal(flapdyn_par_threads(0, &n, &err), FLAPDYN_OK);
  assert_true(n >= 1 && n <= FLAPDYN_PAR_MAXTHREADS);
  assert_int_equal(flapdyn_par_threads(7, &n, &err), FLAPDYN_OK);
  assert_int_equal(n, 7);
  assert_int_equal(flapdyn_par_threads(FLAPDYN_PAR_MAXTHREADS, &n, &err), FLAPDYN_OK);
  assert_int_equal(n, FLAPDYN_PAR_MAXTHREADS); /* accepted means used: no silent cap */
  assert_int_equal(flapdyn_par_threads(-1, &n, &err), FLAPDYN_EINVAL);
  assert_string_equal(err.msg, "threads is -1, expected 0 (all cores) or 1..256");
  assert_int_equal(flapdyn_par_threads(FLAPDYN_PAR_MAXTHREADS + 1, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "threads is 257"));
}

static void test_every_item_once(void **state) {
  (void)state;
  const size_t sizes[] = {1, 2, 3, 17, 1000, 4097};
  const size_t grains[] = {0, 1, 7, 512};
  const int threads[] = {1, 3, 8};
  for (size_t a = 0; a < sizeof sizes / sizeof *sizes; a++)
    for (size_t g = 0; g < sizeof grains / sizeof *grains; g++)
      for (size_t t = 0; t < sizeof threads / sizeof *threads; t++) {
        size_t n = sizes[a];
        counts *c = new_counts(n);
        flapdyn_progress p = {c_progress, c};
        flapdyn_par_spec s = {n, grains[g], threads[t], c_init, c_body, c_fini, c, &p};
        flapdyn_err err;
        int used = 0;
        assert_int_equal(flapdyn_par_for(&s, &used, &err), FLAPDYN_OK);
        for (size_t i = 0; i < n; i++) assert_int_equal(c->seen[i], 1);
        assert_int_equal(atomic_load(&c->sum), n * (n - 1) / 2);
        assert_true(used >= 1 && used <= threads[t]);
        size_t chunks = grains[g] ? (n + grains[g] - 1) / grains[g] : n;
        assert_true((size_t)used <= chunks);
        assert_int_equal(atomic_load(&c->inits), used); /* one state per thread */
        assert_int_equal(atomic_load(&c->finis), used);
        assert_int_equal(c->last_done, n); /* the last report is complete */
        free_counts(c);
      }
}

static void test_first_error(void **state) {
  (void)state;
  for (int th = 1; th <= 4; th++) {
    counts *c = new_counts(10000);
    c->fail_at = 5000; /* every item from 5000 fails: the lowest is reported */
    flapdyn_par_spec s = {10000, 10, th, c_init, c_body, c_fini, c, NULL};
    flapdyn_err err;
    assert_int_equal(flapdyn_par_for(&s, NULL, &err), FLAPDYN_ENOCONV);
    assert_int_equal(err.code, FLAPDYN_ENOCONV);
    assert_string_equal(err.msg, "item 5001 failed");
    assert_int_equal(atomic_load(&c->inits), atomic_load(&c->finis));
    free_counts(c);
  }
}

static void test_interrupt(void **state) {
  (void)state;
  counts *c = new_counts(100000);
  c->interrupt_at_start = 1;
  flapdyn_par_spec s = {100000, 10, 2, c_init, c_body, c_fini, c, NULL};
  flapdyn_err err;
  int st = flapdyn_par_for(&s, NULL, &err);
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
  assert_string_equal(err.msg, "interrupted!");
  size_t visited = 0;
  for (size_t i = 0; i < 100000; i++) visited += c->seen[i];
  assert_true(visited < 100000); /* it stopped early */
  /* a real failure wins over an interrupt */
  memset(c->seen, 0, 100000);
  c->fail_at = 0;
  assert_int_equal(flapdyn_par_for(&s, NULL, &err), FLAPDYN_ENOCONV);
  flapdyn_interrupt_clear();
  assert_string_equal(err.msg, "item 1 failed");
  free_counts(c);
}

static void test_bad_spec(void **state) {
  (void)state;
  counts *c = new_counts(4);
  flapdyn_err err;
  flapdyn_par_spec s = {4, 1, -2, NULL, c_body, NULL, c, NULL};
  assert_int_equal(flapdyn_par_for(&s, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "threads is -2"));
  s.threads = 1;
  s.body = NULL;
  assert_int_equal(flapdyn_par_for(&s, NULL, &err), FLAPDYN_EINVAL);
  s.body = c_body;
  s.count = 0; /* nothing to do */
  assert_int_equal(flapdyn_par_for(&s, NULL, &err), FLAPDYN_OK);
  free_counts(c);
}

typedef struct slow_job {
  int ms;          /* how long fn takes */
  int result;
  atomic_int *released;
} slow_job;

static int slow_fn(void *v) {
  slow_job *j = v;
  struct timespec ts = {j->ms / 1000, (j->ms % 1000) * 1000000L};
  nanosleep(&ts, NULL);
  return j->result;
}

static void slow_release(void *v) {
  slow_job *j = v;
  atomic_fetch_add(j->released, 1);
  free(j);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void test_call(void **state) {
  (void)state;
  static atomic_int released;
  atomic_store(&released, 0);
  /* runs to the end: fn's status, released once */
  slow_job *j = malloc(sizeof *j);
  *j = (slow_job){30, FLAPDYN_ENOCONV, &released};
  assert_int_equal(flapdyn_par_call(slow_fn, j, slow_release), FLAPDYN_ENOCONV);
  assert_int_equal(atomic_load(&released), 0); /* finished: the job is the caller's */
  slow_release(j);
  assert_int_equal(atomic_load(&released), 1);
  /* interrupted: returns at once (well before fn's 600 ms), then the thread
     releases the job when fn returns */
  j = malloc(sizeof *j);
  *j = (slow_job){600, FLAPDYN_OK, &released};
  flapdyn_interrupt();
  double t0 = now_s();
  int st = flapdyn_par_call(slow_fn, j, slow_release);
  double dt = now_s() - t0;
  flapdyn_interrupt_clear();
  assert_int_equal(st, FLAPDYN_EINTR);
  assert_true(dt < 0.3);
  for (int k = 0; k < 200 && atomic_load(&released) < 2; k++) {
    struct timespec ts = {0, 10000000L};
    nanosleep(&ts, NULL);
  }
  assert_int_equal(atomic_load(&released), 2);
}

#if defined(__linux__)
/* Workers start on another CPU than the caller's (flapdyn_par.c,
   par_place) but must run with the caller's whole affinity set: a worker
   left pinned to one CPU could not move away from a busy core. */
typedef struct aff {
  cpu_set_t want;
  atomic_int bad, seen;
} aff;

static int aff_body(size_t lo, size_t hi, void *local, flapdyn_err *err, void *v) {
  (void)lo, (void)hi, (void)local, (void)err;
  aff *a = v;
  cpu_set_t got;
  if (pthread_getaffinity_np(pthread_self(), sizeof got, &got) != 0 || !CPU_EQUAL(&got, &a->want))
    atomic_fetch_add(&a->bad, 1);
  atomic_fetch_add(&a->seen, 1);
  struct timespec ts = {0, 200000}; /* let every thread take chunks */
  nanosleep(&ts, NULL);
  return FLAPDYN_OK;
}

static void test_affinity_restored(void **state) {
  (void)state;
  aff a;
  atomic_init(&a.bad, 0);
  atomic_init(&a.seen, 0);
  assert_int_equal(sched_getaffinity(0, sizeof a.want, &a.want), 0);
  for (int nth = 2; nth <= 5; nth += 3) {
    flapdyn_par_spec ps = {64, 1, nth, NULL, aff_body, NULL, &a, NULL};
    flapdyn_err err;
    int used = 0;
    assert_int_equal(flapdyn_par_for(&ps, &used, &err), FLAPDYN_OK);
    assert_int_equal(used, nth);
  }
  assert_int_equal(atomic_load(&a.seen), 128);
  assert_int_equal(atomic_load(&a.bad), 0);
  /* and the caller's own set is untouched */
  cpu_set_t now;
  assert_int_equal(sched_getaffinity(0, sizeof now, &now), 0);
  assert_true(CPU_EQUAL(&now, &a.want));
}
#endif

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_threads), cmocka_unit_test(test_every_item_once),
    cmocka_unit_test(test_first_error), cmocka_unit_test(test_interrupt),
    cmocka_unit_test(test_bad_spec), cmocka_unit_test(test_call),
#if defined(__linux__)
    cmocka_unit_test(test_affinity_restored),
#endif
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
