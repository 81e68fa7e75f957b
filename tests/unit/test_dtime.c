/* test_dtime.c -- unit tests of flapdyn_dtime.h (c2d/d2c, logm, Stein
   equation, DARE, steady state, discrete response, Gramians).  Reference
   values: closed forms (scalar zoh/foh/tustin of 1/(s + a), the scalar DARE
   p^2 - p - 1 = 0, x = c/(1 - a^2)), identities (log(exp(X)) = X, d2c(c2d)
   = id), residuals of the defining equations on random and badly scaled
   inputs, and error paths. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_dtime.h"
#include "flapdyn_expm.h"

static double urand(unsigned *s) {
  *s = *s * 1103515245u + 12345u;
  return ((*s >> 8) & 0xffffff) / 16777216.0;
}

static void test_c2d_scalar(void **st) {
  (void)st;
  double a = -2, b = 3, c = 0.5, d = 0.25, dt = 0.3, Ad, Bd, Cd, Dd;
  flapdyn_err err;
  assert_int_equal(flapdyn_c2d(1, 1, 1, &a, &b, &c, &d, dt, FLAPDYN_ZOH, 0, &Ad, &Bd, &Cd, &Dd, &err), 0);
  assert_true(fabs(Ad - exp(a * dt)) < 1e-15);
  assert_true(fabs(Bd - b * (exp(a * dt) - 1) / a) < 1e-15);
  assert_true(Cd == c && Dd == d);
  /* foh (triangle hold): Bd = b/a (e^{a dt} - 1) - b/(a^2 dt) (e^{a dt} - 1 - a dt) ... in
     scipy's form Bd = M12 - M13 + M11 M13 with M13 = b (e^{a dt} - 1 - a dt)/(a^2 dt) */
  double e = exp(a * dt), m12 = b * (e - 1) / a, m13 = b * (e - 1 - a * dt) / (a * a * dt);
  assert_int_equal(flapdyn_c2d(1, 1, 1, &a, &b, &c, &d, dt, FLAPDYN_FOH, 0, &Ad, &Bd, &Cd, &Dd, &err), 0);
  assert_true(fabs(Bd - (m12 - m13 + e * m13)) < 1e-14);
  assert_true(fabs(Dd - (d + c * m13)) < 1e-14);
  /* tustin: Ad = (1 + a T/2)/(1 - a T/2) */
  assert_int_equal(flapdyn_c2d(1, 1, 1, &a, &b, &c, &d, dt, FLAPDYN_TUSTIN, 0, &Ad, &Bd, &Cd, &Dd, &err), 0);
  assert_true(fabs(Ad - (1 + a * dt / 2) / (1 - a * dt / 2)) < 1e-15);
  /* errors */
  assert_int_equal(flapdyn_c2d(1, 1, 1, &a, &b, &c, &d, -1, FLAPDYN_ZOH, 0, &Ad, &Bd, &Cd, &Dd, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "dt is -1"));
  double two = 2 / dt * 1.0;
  assert_int_equal(flapdyn_c2d(1, 1, 1, &two, &b, &c, &d, dt, FLAPDYN_TUSTIN, 0, &Ad, &Bd, &Cd, &Dd, &err), FLAPDYN_ESING);
  assert_int_equal(flapdyn_c2d(1, 1, 1, &a, &b, &c, &d, dt, FLAPDYN_TUSTIN, 20, &Ad, &Bd, &Cd, &Dd, &err), FLAPDYN_EINVAL);
  double nan = NAN;
  assert_int_equal(flapdyn_c2d(1, 1, 1, &nan, &b, &c, &d, dt, FLAPDYN_ZOH, 0, &Ad, &Bd, &Cd, &Dd, &err), FLAPDYN_EDOM);
}

/* random and badly scaled systems: d2c(c2d(.)) = identity (zoh, tustin) */
static void test_roundtrip(void **st) {
  (void)st;
  unsigned seed = 14;
  enum { n = 5, m = 2, p = 2 };
  double A[n * n], B[n * m], C[p * n], D[p * m], Ad[n * n], Bd[n * m], Cd[p * n], Dd[p * m];
  double A2[n * n], B2[n * m], C2[p * n], D2[p * m];
  flapdyn_err err;
  for (int trial = 0; trial < 20; trial++) {
    double sc[n];
    for (int i = 0; i < n; i++) sc[i] = trial % 2 ? pow(10.0, 3 * urand(&seed) - 1.5) : 1;
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) A[i * n + j] = (urand(&seed) - 0.5 - 2.0 * (i == j)) * sc[i] / sc[j];
    for (int i = 0; i < n * m; i++) B[i] = urand(&seed) - 0.5;
    for (int i = 0; i < p * n; i++) C[i] = urand(&seed) - 0.5;
    for (int i = 0; i < p * m; i++) D[i] = urand(&seed) - 0.5;
    for (int meth = FLAPDYN_ZOH; meth <= FLAPDYN_TUSTIN; meth += 2) {
      assert_int_equal(flapdyn_c2d(n, m, p, A, B, C, D, 0.05, meth, 0, Ad, Bd, Cd, Dd, &err), 0);
      assert_int_equal(flapdyn_d2c(n, m, p, Ad, Bd, Cd, Dd, 0.05, meth, 0, A2, B2, C2, D2, &err), 0);
      double ea = 0, na = 0;
      for (int i = 0; i < n * n; i++) { ea = fmax(ea, fabs(A2[i] - A[i])); na = fmax(na, fabs(A[i])); }
      assert_true(ea <= 1e-9 * na);
      for (int i = 0; i < p * m; i++) assert_true(fabs(D2[i] - D[i]) < 1e-11);
    }
  }
}

static void test_logm(void **st) {
  (void)st;
  double X[4] = {0.3, 2.0, -1.5, -0.4}, E[4], L[4];
  flapdyn_err err;
  assert_int_equal(flapdyn_expm(2, X, E, &err), 0);
  assert_int_equal(flapdyn_logm(2, E, L, &err), 0);
  for (int i = 0; i < 4; i++) assert_true(fabs(L[i] - X[i]) < 1e-13);
  double neg[1] = {-1};
  assert_int_equal(flapdyn_logm(1, neg, L, &err), FLAPDYN_ESING);
  assert_non_null(strstr(err.msg, "negative real axis"));
}

static void test_dlyap_dare(void **st) {
  (void)st;
  double a = 0.5, c = 1, x;
  flapdyn_err err;
  assert_int_equal(flapdyn_dlyap(1, &a, &c, &x, &err), 0);
  assert_true(fabs(x - 1 / (1 - 0.25)) < 1e-15);
  double am = -1; /* eigenvalue -1: Cayley transform undefined */
  assert_int_equal(flapdyn_dlyap(1, &am, &c, &x, &err), FLAPDYN_ESING);
  /* random 6x6 Stein equations: residual */
  unsigned seed = 3;
  enum { n = 6 };
  double A[n * n], C[n * n], X[n * n];
  for (int i = 0; i < n * n; i++) A[i] = 0.3 * (urand(&seed) - 0.5);
  for (int i = 0; i < n; i++)
    for (int j = 0; j <= i; j++) C[i * n + j] = C[j * n + i] = (i == j) + 0.1 * urand(&seed);
  assert_int_equal(flapdyn_dlyap(n, A, C, X, &err), 0);
  double r = 0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0;
      for (int k = 0; k < n; k++)
        for (int l = 0; l < n; l++) s += A[k * n + i] * X[k * n + l] * A[l * n + j];
      r = fmax(r, fabs(s - X[i * n + j] + C[i * n + j]));
    }
  assert_true(r < 1e-14);
  /* scalar DARE a = b = q = r = 1: p = (1 + sqrt 5)/2, k = -p/(1 + p) */
  double one = 1, P, K, wr, wi, res;
  assert_int_equal(flapdyn_dare(1, 1, &one, &one, &one, &one, 4, &P, &K, &wr, &wi, &res, &err), 0);
  assert_true(fabs(P - (1 + sqrt(5)) / 2) < 1e-14);
  assert_true(fabs(K + P / (1 + P)) < 1e-14);
  assert_true(fabs(wr - 1 / (1 + P)) < 1e-14);
  /* unstabilisable: a = 2 with b = 0 */
  double two = 2, zero = 0;
  assert_int_equal(flapdyn_dare(1, 1, &two, &zero, &one, &one, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_ENOCONV);
  double mone = -1;
  assert_int_equal(flapdyn_dare(1, 1, &one, &one, &one, &mone, 4, &P, &K, &wr, &wi, &res, &err), FLAPDYN_EINVAL);
}

/* The zoh model of xval case 490 (illcond, n = 9, dt = 63 s; Q = R = I):
   closed-loop eigenvalues within 2e-8 of the unit circle, where the ordered
   QZ of the pencil cannot tell z from 1/z and every scaling gave a
   non-stabilising P (ENOCONV before Hewer's fallback).  Reference: scipy
   1.10 solve_discrete_are on these Ad, Bd refined by 4 Newton steps with
   the residual in long double (tests/xval/ref_scipy.py dare_ref): rho(A +
   BK) = 0.99999998008100077, backward error 7.3e-17, sep 1.76e-9; the
   a-posteriori bound 4 (||Res(P)|| + ||Res(P_ref)||) / sep + 1e2 n eps
   ||P|| allows 6.6e-7 relative in P. */
static const double A490[81] = {
0.82350106114012778, -0.046703293242636161, 0.089527385500767359, -0.058678526401566185, -0.045195894600225099, -0.11380898601350592, -0.24810712437277543, -0.11362563592893982, 0.11373181771875653,
0.20608084268693269, 1.0685935960014235, -0.10860688700060529, 0.066537988793360009, 0.039993251192001318, 0.1457160823072213, 0.29599515853423558, 0.13680496478354054, -0.12579277488621773,
0.22551966231014886, 0.084256609681219036, 0.8792014043870755, 0.070797866011965971, 0.036310839248960031, 0.1676564082605102, 0.32741876744545528, 0.15230707326223469, -0.13053657418055531,
0.24947076102582566, 0.10632327945420784, -0.13626985302131772, 1.0754465385750931, 0.029603089426697555, 0.19720713269489307, 0.36715529010015946, 0.17219968326456289, -0.13412084244458142,
-0.20106624021391653, -0.090050085978673616, 0.11135560895564602, -0.060495128345613644, 0.98045787839685816, -0.16300888039381867, -0.29811614267099951, -0.14011687052322547, 0.10695639499216132,
0.11520739142853263, 0.056415667943053888, -0.065283590039868167, 0.033978663575649409, 0.0067837773982620331, 1.0977664519072237, 0.17299466256161525, 0.081692040602294791, -0.058938194216170747,
-0.080493479680554231, -0.023464456571006011, 0.04132200332913951, -0.026261555247953081, -0.018860944530186236, -0.053807910616997232, 0.88602877263392721, -0.052421491395724946, 0.050151702304769522,
-0.045916166071957594, -0.0019092775693683437, 0.021116031787730822, -0.017418705253892358, -0.020123670724692979, -0.020424228008321114, -0.060589159205715684, 0.97335157065957367, 0.037285134788174919,
0.36955749358245266, 0.10974303120212772, -0.1915053093173944, 0.12179441654283923, 0.08300926981158166, 0.24937212311584259, 0.52536962604775228, 0.24152237579771321, 0.76566949624139713};
static const double B490[18] = {
-99.896070615396752, 14.977272766040263,
-30.578496891719741, 49.215637323866673,
-8.3101234886727937, -73.582189865665399,
68.111034728470244, 66.801266308719136,
48.943622691533143, -86.556775511080147,
78.456210885179814, -9.9785384172855522,
30.989727126716829, 36.294879029108898,
-46.014847535443231, 49.949601609040869,
-17.284823844925722, 114.60203786785232};

static void test_dare_near_unit_circle(void **st) {
  (void)st;
  enum { n = 9, m = 2 };
  double Q[n * n] = {0}, R[m * m] = {1, 0, 0, 1}, P[n * n], K[m * n], wr[n], wi[n], res;
  for (int i = 0; i < n; i++) Q[i * n + i] = 1;
  flapdyn_err err;
  assert_int_equal(flapdyn_dare(n, m, A490, B490, Q, R, 8, P, K, wr, wi, &res, &err), 0);
  double rho = 0, tr = 0;
  for (int i = 0; i < n; i++) rho = fmax(rho, hypot(wr[i], wi[i])), tr += P[i * n + i];
  assert_true(rho < 1);
  assert_true(fabs(rho - 0.99999998008100077) < 1e-12);
  assert_true(res < 1e3 * n * 2.2e-16);
  assert_true(fabs(P[0] - 34593020.110722058) <= 6.6e-7 * 570578479.16529405);
  assert_true(fabs(P[n * n - 1] - 9252427.9292234741) <= 6.6e-7 * 570578479.16529405);
  assert_true(fabs(tr - 594764290.19924939) <= 6.6e-7 * 570578479.16529405 * 3);
}

static void test_dcstate_dlsim_gram(void **st) {
  (void)st;
  double a = -2, b = 3, x;
  flapdyn_err err;
  assert_int_equal(flapdyn_dcstate(1, 1, &a, &b, 0, &x, &err), 0);
  assert_true(fabs(x - 1.5) < 1e-15);
  double ad = 0.5;
  assert_int_equal(flapdyn_dcstate(1, 1, &ad, &b, 1, &x, &err), 0);
  assert_true(fabs(x - 6) < 1e-14);
  double z = 0;
  assert_int_equal(flapdyn_dcstate(1, 1, &z, &b, 0, &x, &err), FLAPDYN_ESING);
  double U[4] = {1, 1, 1, 1}, X[4];
  assert_int_equal(flapdyn_dlsim(1, 1, &ad, &b, NULL, 4, U, X, &err), 0);
  assert_true(X[0] == 0 && X[1] == 3 && X[2] == 4.5 && X[3] == 5.25);
  /* Gramians of 1/(s + 2): Wc = b^2/(2*2), discrete b^2/(1 - a^2) */
  double W;
  assert_int_equal(flapdyn_gram(1, 1, &a, &b, 0, 0, &W, &err), 0);
  assert_true(fabs(W - 9.0 / 4) < 1e-15);
  assert_int_equal(flapdyn_gram(1, 1, &ad, &b, 1, 1, &W, &err), 0);
  assert_true(fabs(W - 9 / 0.75) < 1e-13);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_c2d_scalar),        cmocka_unit_test(test_roundtrip),
    cmocka_unit_test(test_logm),              cmocka_unit_test(test_dlyap_dare),
    cmocka_unit_test(test_dcstate_dlsim_gram), cmocka_unit_test(test_dare_near_unit_circle),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
