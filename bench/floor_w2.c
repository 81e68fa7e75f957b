/*
 * floor_w2.c -- what one right-hand-side evaluation of W2 costs in plain C,
 * to say how far flapdyn's batch is from what the hardware allows and what
 * would close the gap (bench/RESULTS.md).  Not part of flapdyn.
 *
 * The right-hand side is the 3-DOF closed loop of bench/w2_sim.py.  Two
 * forms, each timed over many evaluations with changing states:
 *   scalar: one run at a time (what a per-run integrator calls);
 *   lockstep: LANES runs in structure-of-arrays form, VL at a time with GCC
 *     vector types and glibc's vector sin/cos (libmvec), i.e. what a batch
 *     integrator that steps several runs together would call.
 * Output: "FLOOR rhs_scalar_ns=<ns per evaluation> rhs_lockstep_ns=<ns per
 * run-evaluation>".
 *
 * build: cc -std=gnu11 -O2 -march=native -o floor_w2 floor_w2.c -lmvec -lm
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define LANES 64

static const double IXX = 0.3058e-12, IYY = 0.5060e-12, IZZ = 0.3058e-12, IXZ = 0.1913e-12;
static const double LP = -7.55e-12, MQ = -3.77e-12, NR = -26.55e-12;
static const double GL = 1.22e-8 * -1e-4, GM = 1.63e-8 * -1e-4, GN = 1.63e-8 * -1e-4;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double C1, C2, C3, C4;  /* set in main */

__attribute__((noinline)) static void rhs(const double *x, double *f) {
  double p = x[0], q = x[1], r = x[2], phi = x[3], th = x[4], psi = x[5];
  double hx = IXX * p - IXZ * r, hy = IYY * q, hz = IZZ * r - IXZ * p;
  double L = LP * p - (q * hz - r * hy) + GL * phi;
  double M = MQ * q - (r * hx - p * hz) + GM * th;
  double N = NR * r - (p * hy - q * hx) + GN * psi;
  double sf = sin(phi), cf = cos(phi), ct = cos(th), u = q * sf + r * cf;
  f[0] = C4 * L + C1 * N;
  f[1] = C3 * M;
  f[2] = C1 * L + C2 * N;
  f[3] = p + u * sin(th) / ct;
  f[4] = q * cf - r * sf;
  f[5] = u / ct;
}

/* glibc's vector math (libmvec): 8 lanes with AVX-512, else 4 with AVX2 */
#if defined(__AVX512F__)
#define VL 8
typedef double vd __attribute__((vector_size(64)));
extern vd _ZGVeN8v_sin(vd), _ZGVeN8v_cos(vd);
#define VSIN _ZGVeN8v_sin
#define VCOS _ZGVeN8v_cos
#else
#define VL 4
typedef double vd __attribute__((vector_size(32)));
extern vd _ZGVdN4v_sin(vd), _ZGVdN4v_cos(vd);
#define VSIN _ZGVdN4v_sin
#define VCOS _ZGVdN4v_cos
#endif

__attribute__((noinline)) static void rhs_lockstep(const double *restrict x, double *restrict f) {
  /* x, f: 6 rows of LANES (structure of arrays), VL lanes at a time */
  for (int k = 0; k < LANES; k += VL) {
    vd p, q, r, phi, th, psi;
    __builtin_memcpy(&p, x + k, sizeof p);
    __builtin_memcpy(&q, x + LANES + k, sizeof q);
    __builtin_memcpy(&r, x + 2 * LANES + k, sizeof r);
    __builtin_memcpy(&phi, x + 3 * LANES + k, sizeof phi);
    __builtin_memcpy(&th, x + 4 * LANES + k, sizeof th);
    __builtin_memcpy(&psi, x + 5 * LANES + k, sizeof psi);
    vd hx = IXX * p - IXZ * r, hy = IYY * q, hz = IZZ * r - IXZ * p;
    vd L = LP * p - (q * hz - r * hy) + GL * phi;
    vd M = MQ * q - (r * hx - p * hz) + GM * th;
    vd N = NR * r - (p * hy - q * hx) + GN * psi;
    vd sf = VSIN(phi), cf = VCOS(phi), st = VSIN(th), ct = VCOS(th), u = q * sf + r * cf;
    vd f0 = C4 * L + C1 * N, f1 = C3 * M, f2 = C1 * L + C2 * N;
    vd f3 = p + u * st / ct, f4 = q * cf - r * sf, f5 = u / ct;
    __builtin_memcpy(f + k, &f0, sizeof f0);
    __builtin_memcpy(f + LANES + k, &f1, sizeof f1);
    __builtin_memcpy(f + 2 * LANES + k, &f2, sizeof f2);
    __builtin_memcpy(f + 3 * LANES + k, &f3, sizeof f3);
    __builtin_memcpy(f + 4 * LANES + k, &f4, sizeof f4);
    __builtin_memcpy(f + 5 * LANES + k, &f5, sizeof f5);
  }
}

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 2000000L;
  double det = IXX * IZZ - IXZ * IXZ;
  C1 = IXZ / det; C2 = IXX / det; C3 = 1 / IYY; C4 = IZZ / det;
  double x[6] = {3, -2, 5, 0.1, 0.2, -0.3}, f[6], acc = 0;
  double best_s = 1e30, best_v = 1e30;
  static double X[6 * LANES], F[6 * LANES];
  for (int rep = 0; rep < 5; rep++) {
    double t0 = now();
    for (long i = 0; i < n; i++) {
      rhs(x, f);
      for (int j = 0; j < 6; j++) x[j] += 1e-12 * f[j];  /* a stage update */
      acc += f[0];
    }
    double ts = (now() - t0) / (double)n;
    if (ts < best_s) best_s = ts;
    for (int j = 0; j < 6; j++)
      for (int k = 0; k < LANES; k++) X[j * LANES + k] = x[j] * (1 + 0.01 * k);
    long m = n / LANES;
    t0 = now();
    for (long i = 0; i < m; i++) {
      rhs_lockstep(X, F);
      for (int j = 0; j < 6; j++)
        for (int k = 0; k < LANES; k++) X[j * LANES + k] += 1e-12 * F[j * LANES + k];
      acc += F[0];
    }
    double tv = (now() - t0) / (double)(m * LANES);
    if (tv < best_v) best_v = tv;
  }
  printf("FLOOR rhs_scalar_ns=%.2f rhs_lockstep_ns=%.2f (check %g)\n", best_s * 1e9, best_v * 1e9, acc);
  return 0;
}
