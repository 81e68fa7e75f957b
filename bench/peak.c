/*
 * peak.c -- one core's measured floating-point peak, for the "fraction of
 * peak" column of bench/run.sh.
 *
 * Method: a loop of independent fused multiply-adds x = x*a + b on NACC
 * accumulators (enough to cover FMA latency x throughput), for three widths:
 * scalar double, 256-bit (4 doubles) and 512-bit (8 doubles) GCC vector types.
 * Built with -O2 -march=native -ffp-contract=fast so that x*a + b is one FMA
 * instruction of the widest width the CPU has.  One FMA = 2 flops.  The best
 * of REPS timings (wall clock, CLOCK_MONOTONIC) is reported, single thread.
 *
 * Output (one line each, parsed by bench/harness.lua):
 *   PEAK scalar=<Gflop/s> v256=<Gflop/s> v512=<Gflop/s> best=<Gflop/s>
 *
 * usage: peak [iterations]   (default 20000000)
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define NACC 16
#define REPS 5

typedef double v4d __attribute__((vector_size(32)));
typedef double v8d __attribute__((vector_size(64)));

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

volatile double sink;

#define KERNEL(NAME, T, LANES, ATTR)                                        \
  ATTR static double NAME(long iters) {                                          \
    T x[NACC], a, b;                                                        \
    for (int l = 0; l < LANES; l++) {                                       \
      ((double *)&a)[l] = 0.999999999;                                      \
      ((double *)&b)[l] = 1e-9;                                             \
    }                                                                       \
    for (int k = 0; k < NACC; k++)                                          \
      for (int l = 0; l < LANES; l++) ((double *)&x[k])[l] = 1.0 + 0.01 * k + 0.001 * l; \
    double t0 = now();                                                      \
    for (long i = 0; i < iters; i++) {                                      \
      _Pragma("GCC unroll 16")                                              \
      for (int k = 0; k < NACC; k++) x[k] = x[k] * a + b;                   \
    }                                                                       \
    double t = now() - t0;                                                  \
    double s = 0;                                                           \
    for (int k = 0; k < NACC; k++)                                          \
      for (int l = 0; l < LANES; l++) s += ((double *)&x[k])[l];            \
    sink = s;                                                               \
    return 2.0 * LANES * NACC * (double)iters / t * 1e-9;                   \
  }

/* The scalar kernel must not be SLP-vectorised across accumulators. */
KERNEL(k_scalar, double, 1, __attribute__((optimize("no-tree-vectorize", "no-tree-slp-vectorize"))))
KERNEL(k_v256, v4d, 4, )
KERNEL(k_v512, v8d, 8, )

static double best_of(double (*k)(long), long iters) {
  double best = 0;
  for (int r = 0; r < REPS; r++) {
    double g = k(iters);
    if (g > best) best = g;
  }
  return best;
}

int main(int argc, char **argv) {
  long iters = argc > 1 ? atol(argv[1]) : 20000000L;
  if (iters < 1000) iters = 1000;
  double s = best_of(k_scalar, iters);
  double v4 = best_of(k_v256, iters / 2);
  double v8 = best_of(k_v512, iters / 4);
  double best = s > v4 ? s : v4;
  if (v8 > best) best = v8;
  printf("PEAK scalar=%.2f v256=%.2f v512=%.2f best=%.2f\n", s, v4, v8, best);
  return 0;
}
