/* flapdyn_vmath.c -- see flapdyn_vmath.h. */
#include "flapdyn_vmath.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

typedef double v4d __attribute__((vector_size(4 * sizeof(double))));
typedef int64_t v4l __attribute__((vector_size(4 * sizeof(int64_t))));

/* fdlibm (musl __sin.c, __cos.c, __rem_pio2.c) */
static const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                    S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                    S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
static const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                    C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                    C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
static const double invpio2 = 6.36619772367581382433e-01, pio2_1 = 1.57079632673412561417e+00,
                    pio2_2 = 6.07710050630396597660e-11, pio2_3 = 2.02226624871116645580e-21,
                    pio2_3t = 8.47842766036889956997e-32;

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FLAPDYN_NO_CLONES)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void flapdyn_vmath_sincos4(const double x[4], double s[4], double c[4]) {
  for (int i = 0; i < 4; i++)
    if (!(fabs(x[i]) <= 1e5)) {
      for (int k = 0; k < 4; k++) {
        s[k] = sin(x[k]);
        c[k] = cos(x[k]);
      }
      return;
    }
  v4d xv;
  memcpy(&xv, x, sizeof xv);
  const double big = 6755399441055744.0; /* 1.5 * 2^52: x + big - big rounds to an integer */
  v4d fb = xv * invpio2 + big, fn = fb - big;
  /* the quadrant from fb's low mantissa bits (big + n, big's are 0): no
     float-to-integer conversion, which AVX2 lacks for 64-bit lanes */
  v4l q;
  memcpy(&q, &fb, sizeof q);
  /* r = x - fn pi/2 in four parts (fn pio2_1, fn pio2_2 exact for |fn| < 2^20;
     each difference exact where they cancel) */
  v4d r = (((xv - fn * pio2_1) - fn * pio2_2) - fn * pio2_3) - fn * pio2_3t;
  v4d z = r * r, w = z * z;
  v4d rs = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
  v4d sn = r + (z * r) * (S1 + z * rs);
  v4d rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  v4d hz = 0.5 * z, one = 1.0 - hz;
  v4d cn = one + (((1.0 - one) - hz) + z * rc);
  /* quadrant q mod 4: sin = (s, c, -s, -c), cos = (c, -s, -c, s) */
  v4l odd = (q & 1) != 0;
  v4l sl, cl;
  memcpy(&sl, &sn, sizeof sl);
  memcpy(&cl, &cn, sizeof cl);
  v4l ss = (odd & cl) | (~odd & sl), cc = (odd & sl) | (~odd & cl);
  const int64_t sbit = INT64_MIN;
  ss ^= ((q & 2) != 0) & sbit;
  cc ^= (((q + 1) & 2) != 0) & sbit;
  memcpy(s, &ss, sizeof ss);
  memcpy(c, &cc, sizeof cc);
}
