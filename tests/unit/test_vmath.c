/* test_vmath.c -- flapdyn_vmath.h against libm's sin and cos (a second,
   independent implementation): random arguments over several ranges, the
   multiples of pi/2 where the reduction cancels, zeros, and the
   arguments that go to libm (large, not finite). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "flapdyn_vmath.h"

#define PI 3.14159265358979323846

/* |a - b| in units of the last place of b */
static double ulps(double a, double b) {
  if (a == b) return 0;
  double u = nextafter(fabs(b), INFINITY) - fabs(b);
  return fabs(a - b) / u;
}

static uint64_t rng = 88172645463325252ULL;
static double unif(void) { /* xorshift64, in [-1, 1) */
  rng ^= rng << 13;
  rng ^= rng >> 7;
  rng ^= rng << 17;
  return (double)(rng >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

static void check4(const double x[4], double *worst) {
  double s[4], c[4];
  flapdyn_vmath_sincos4(x, s, c);
  for (int k = 0; k < 4; k++) {
    *worst = fmax(*worst, fmax(ulps(s[k], sin(x[k])), ulps(c[k], cos(x[k]))));
    /* the absolute error is what the right-hand sides see */
    assert_true(fabs(s[k] - sin(x[k])) <= 2.3e-16 && fabs(c[k] - cos(x[k])) <= 2.3e-16);
  }
}

static void test_sincos4(void **state) {
  (void)state;
  const double ranges[] = {1e-8, 1e-3, 0.8, 3.2, 7, 100, 1e4, 9.9e4};
  double worst = 0;
  for (int r = 0; r < 8; r++)
    for (int it = 0; it < 20000; it++) {
      double x[4];
      for (int k = 0; k < 4; k++) x[k] = ranges[r] * unif();
      check4(x, &worst);
    }
  assert_true(worst <= 2.0);
  /* near k pi/2 the reduced argument cancels: relative accuracy kept */
  double w2 = 0;
  for (int k = -64; k <= 64; k += 4) {
    double x[4] = {k * (PI / 2), (k + 1) * (PI / 2), (k + 2) * (PI / 2), (k + 3) * (PI / 2)};
    check4(x, &w2);
  }
  assert_true(w2 <= 2.0);
  /* zeros, and the lanes handed to libm */
  double z[4] = {-0.0, 0.0, 2e5, -1e300}, s[4], c[4];
  flapdyn_vmath_sincos4(z, s, c);
  assert_true(s[0] == 0 && c[0] == 1 && s[1] == 0 && c[1] == 1);
  for (int k = 2; k < 4; k++) assert_true(s[k] == sin(z[k]) && c[k] == cos(z[k]));
  double nf[4] = {0.5, NAN, INFINITY, 1};
  flapdyn_vmath_sincos4(nf, s, c);
  assert_true(s[0] == sin(0.5) && isnan(s[1]) && isnan(c[2]) && c[3] == cos(1.0));
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_sincos4)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
