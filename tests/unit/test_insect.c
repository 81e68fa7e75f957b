/* test_insect.c -- the insect engine (stroke factors, derivatives, batch),
   the aero curves and the blade-element model, against the spec's independent
   numbers and closed forms (cmocka). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "flapdyn_bem.h"
#include "flapdyn_insect.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define DEG (M_PI / 180)

static void assert_rel(double got, double want, double tol, const char *what) {
  double e = fabs(got - want) / fmax(fabs(want), 1e-300);
  if (!(e <= tol)) fail_msg("%s: got %.17g, expected %.17g (rel err %.3g > %.3g)", what, got, want, e, tol);
}

/* The spec's nominal set (section 5) with Eq. 1's inertia. */
static flapdyn_insect nominal(void) {
  flapdyn_insect s;
  memset(&s, 0, sizeof s);
  s.rho = 1.2; s.g = 9.81; s.mass = 0.96e-6;
  s.Ixx = 0.3058e-12; s.Iyy = 0.5060e-12; s.Izz = 0.3058e-12; s.Ixz = 0.1913e-12;
  s.l1 = 0.3e-3; s.R = 2.5e-3; s.cbar = 0.8e-3; s.r1 = 0.513; s.r2 = 0.57; s.r3 = 0.612;
  s.rcp = 0.7103; s.Phi = 130 * DEG; s.n = 212; s.Psi_a = 60 * DEG;
  flapdyn_aero_dls99(&s.aero);
  return s;
}

static void test_factors_spec(void **state) {
  (void)state;
  flapdyn_aero a;
  flapdyn_aero_dls99(&a);
  flapdyn_factors G;
  flapdyn_err err;
  assert_int_equal(flapdyn_stroke_factors(130 * DEG, 60 * DEG, &a, &G, &err), FLAPDYN_OK);
  assert_rel(G.Lp, 3.62779260, 2e-9, "G_Lp"); assert_rel(G.Mq, 1.81111783, 2e-9, "G_Mq");
  assert_rel(G.Nr, 6.37840857, 2e-9, "G_Nr"); assert_rel(G.L, 27.54511518, 2e-9, "G_L");
  assert_rel(G.M, 32.51305144, 2e-9, "G_M"); assert_rel(G.Xu, 3.58396911, 2e-9, "G_Xu");
  assert_rel(G.Yv, 2.79443946, 2e-9, "G_Yv"); assert_rel(G.Zw, 5.43891043, 2e-9, "G_Zw");
  assert_true(G.abserr < 1e-8);
  assert_int_equal(flapdyn_stroke_factors(0, 1, &a, &G, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_stroke_factors(1, 2, &a, &G, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_stroke_factors(NAN, 1, &a, &G, &err), FLAPDYN_EINVAL);
}

static void test_factors_closed_forms(void **state) {
  (void)state;
  /* C_D = 1, C_L = alpha: the kinematic weights of spec section 3 */
  double al[19], cl[19], cd[19], one[19];
  for (int i = 0; i < 19; i++) { al[i] = 5 * i * DEG; cl[i] = al[i]; cd[i] = 1; one[i] = 1; }
  flapdyn_aero a, b;
  flapdyn_err err;
  assert_int_equal(flapdyn_aero_table(&a, 19, al, cl, cd, &err), FLAPDYN_OK);
  assert_int_equal(flapdyn_aero_table(&b, 19, al, one, cd, &err), FLAPDYN_OK);
  double Phi = 130 * DEG;
  flapdyn_factors G, H;
  assert_int_equal(flapdyn_stroke_factors(Phi, 60 * DEG, &a, &G, &err), FLAPDYN_OK);
  assert_rel(G.Xu, 2 * (1 + sin(Phi) / Phi), 1e-9, "<cos^2 |w|>");
  assert_rel(G.Yv, 2 * (1 - sin(Phi) / Phi), 1e-9, "<sin^2 |w|>");
  assert_rel(G.Xu, 2.675248, 1e-6, "spec 2.675248");
  assert_rel(G.Yv, 1.324752, 1e-6, "spec 1.324752");
  assert_rel(G.Lp, G.Xu, 1e-9, "|CL'| = 1");
  assert_rel(G.Nr, 4, 1e-10, "<|w|>");
  assert_rel(G.Zw, 4, 1e-10, "<|w|>");
  assert_int_equal(flapdyn_stroke_factors(Phi, 60 * DEG, &b, &H, &err), FLAPDYN_OK);
  assert_rel(H.M, 2 * M_PI * M_PI, 1e-10, "<w^2>");
  assert_rel(H.L / H.M, 0.847523, 1e-6, "J0 + J2 (spec)");
}

static void test_aero_table(void **state) {
  (void)state;
  double al[5] = {0, 20 * DEG, 45 * DEG, 70 * DEG, 90 * DEG}, cl[5], cd[5];
  for (int i = 0; i < 5; i++) { cl[i] = 0.3 + 2 * al[i]; cd[i] = 0.1 + al[i]; }
  flapdyn_aero a;
  flapdyn_err err;
  assert_int_equal(flapdyn_aero_table(&a, 5, al, cl, cd, &err), FLAPDYN_OK);
  for (double x = 0; x <= 90; x += 7.5) { /* a natural spline reproduces a line */
    double l, d, dl;
    flapdyn_aero_eval(&a, x * DEG, &l, &d, &dl);
    assert_rel(l, 0.3 + 2 * x * DEG, 1e-13, "CL");
    assert_rel(d, 0.1 + x * DEG, 1e-13, "CD");
    assert_rel(dl, 2, 1e-12, "dCL");
  }
  flapdyn_aero b;
  flapdyn_aero_dls99(&b);
  assert_false(flapdyn_aero_equal(&a, &b));
  assert_true(flapdyn_aero_equal(&a, &a));
  double bad[5] = {0, 20 * DEG, 10 * DEG, 70 * DEG, 90 * DEG};
  assert_int_equal(flapdyn_aero_table(&a, 5, bad, cl, cd, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "strictly ascending"));
  double short_[5] = {0, 10 * DEG, 20 * DEG, 30 * DEG, 80 * DEG};
  assert_int_equal(flapdyn_aero_table(&a, 5, short_, cl, cd, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "cover 0..90"));
  cd[2] = NAN;
  assert_int_equal(flapdyn_aero_table(&a, 5, al, cl, cd, &err), FLAPDYN_EDOM);
  assert_int_equal(flapdyn_aero_table(&a, 3, al, cl, cd, &err), FLAPDYN_EINVAL);
}

static void test_derivatives(void **state) {
  (void)state;
  flapdyn_insect s = nominal();
  flapdyn_derivs d;
  flapdyn_err err;
  assert_int_equal(flapdyn_insect_derivatives(&s, NULL, &d, &err), FLAPDYN_OK);
  /* paper Tables 3-4 within 0.5 % */
  assert_rel(d.Lp, -7.55e-12, 5e-3, "Lp"); assert_rel(d.Mq, -3.77e-12, 5e-3, "Mq");
  assert_rel(d.Nr, -26.55e-12, 5e-3, "Nr"); assert_rel(d.L_dPhi, 1.22e-8, 5e-3, "L_dPhi");
  assert_rel(d.M_barPhi, 1.63e-8, 5e-3, "M_barPhi"); assert_rel(d.N_dTheta, 1.63e-8, 5e-3, "N_dTheta");
  /* spec section 8 */
  assert_rel(d.Xu, -5.3063e-6, 1e-4, "Xu"); assert_rel(d.Yv, -4.1373e-6, 1e-4, "Yv");
  assert_rel(d.Zw, -4.0263e-6, 1e-4, "Zw"); assert_rel(d.Mu, 0.3e-3 * d.Xu, 1e-15, "Mu");
  assert_rel(d.Lv, -0.3e-3 * d.Yv, 1e-15, "Lv");
  assert_rel(d.lift / (s.mass * s.g), 0.973, 5e-4, "lift/weight (spec 0.973)");
}

static void test_check(void **state) {
  (void)state;
  flapdyn_err err;
  flapdyn_insect s = nominal();
  assert_int_equal(flapdyn_insect_check(&s, &err), FLAPDYN_OK);
  struct { double *f; double v; const char *name; int code; } cases[] = {
    {&s.R, -2.5e-3, "'R' is -0.0025", FLAPDYN_EINVAL},
    {&s.n, 0, "'n' is 0", FLAPDYN_EINVAL},
    {&s.cbar, NAN, "'cbar' is nan", FLAPDYN_EDOM},
    {&s.rho, INFINITY, "'rho' is inf", FLAPDYN_EDOM},
    {&s.Phi, 7, "'Phi' is 7", FLAPDYN_EINVAL},
    {&s.Psi_a, 2, "'Psi_a' is 2", FLAPDYN_EINVAL},
    {&s.rcp, 1.2, "'rcp' is 1.2", FLAPDYN_EINVAL},
    {&s.Ixz, 1e-12, "'Ixz' is 1e-12", FLAPDYN_EINVAL},
    {&s.r2, 0.8, "r2 = 0.8", FLAPDYN_EINVAL},
    {&s.l1, NAN, "'l1' is nan", FLAPDYN_EDOM},
  };
  for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
    flapdyn_insect t = nominal();
    double *f = (double *)((char *)&t + ((char *)cases[k].f - (char *)&s));
    *f = cases[k].v;
    int st = flapdyn_insect_check(&t, &err);
    if (st != cases[k].code || strstr(err.msg, cases[k].name) == NULL)
      fail_msg("case %zu: status %d, message '%s', expected %d with '%s'", k, st, err.msg,
               cases[k].code, cases[k].name);
  }
}

static void test_beta_chord(void **state) {
  (void)state;
  /* p = q = 2: r1 = 1/2, r2^2 = 2*3/(4*5) = 0.3, r3^3 = 2*3*4/(4*5*6) = 0.2 */
  double p, q, r3;
  flapdyn_err err;
  assert_int_equal(flapdyn_beta_chord(0.5, sqrt(0.3), &p, &q, &r3, &err), FLAPDYN_OK);
  assert_rel(p, 2, 1e-13, "p"); assert_rel(q, 2, 1e-13, "q"); assert_rel(r3, cbrt(0.2), 1e-13, "r3");
  assert_int_equal(flapdyn_beta_chord(0.5, 0.72, &p, &q, &r3, &err), FLAPDYN_EINVAL);
}

static void test_bem(void **state) {
  (void)state;
  flapdyn_insect s = nominal();
  flapdyn_err err;
  double r3;
  assert_int_equal(flapdyn_beta_chord(s.r1, s.r2, NULL, NULL, &r3, &err), FLAPDYN_OK);
  s.r3 = r3;
  s.rcp = r3 * r3 * r3 / (s.r2 * s.r2);
  flapdyn_bem b;
  assert_int_equal(flapdyn_bem_init(&b, &s, &err), FLAPDYN_OK);
  /* strips integrate the area moments exactly */
  double m1 = 0, m2 = 0, m3 = 0;
  for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
    m1 += b.ws[k] * b.rs[k]; m2 += b.ws[k] * b.rs[k] * b.rs[k]; m3 += b.ws[k] * pow(b.rs[k], 3);
  }
  assert_rel(m1, s.r1, 1e-12, "r1"); assert_rel(m2, s.r2 * s.r2, 1e-12, "r2^2");
  assert_rel(m3, r3 * r3 * r3, 1e-12, "r3^3");
  double vel[6] = {0}, F[3], M[3];
  /* stroke-mean lift = 1/4 rho R^3 cbar r2^2 Phi^2 n^2 G_M */
  assert_int_equal(flapdyn_bem_average(&b, vel, NULL, F, M, &err), FLAPDYN_OK);
  flapdyn_derivs d;
  assert_int_equal(flapdyn_insect_derivatives(&s, NULL, &d, &err), FLAPDYN_OK);
  assert_rel(F[2], d.lift, 1e-10, "mean lift");
  assert_true(fabs(F[0]) < 1e-12 * F[2] && fabs(F[1]) < 1e-12 * F[2]);
  /* instantaneous at mid-stroke: both wings sweep backward at alpha = 30 deg */
  assert_int_equal(flapdyn_bem_force(&b, 0.0, vel, NULL, F, M, &err), FLAPDYN_OK);
  double phidot = s.Phi / 2 * 2 * M_PI * s.n, cl, cd;
  flapdyn_aero_eval(&s.aero, 30 * DEG, &cl, &cd, NULL);
  double q = s.rho * s.cbar * pow(s.R, 3) * s.r2 * s.r2 * phidot * phidot;
  assert_rel(F[2], q * cl, 1e-12, "Z(0)"); assert_rel(F[0], q * cd, 1e-12, "X(0)");
  assert_rel(M[1], s.l1 * F[0], 1e-10, "M(0) = l1 X");
  double F2[3], M2[3];
  assert_int_equal(flapdyn_bem_loads_force(0.0, vel, NULL, F2, M2, &b), FLAPDYN_OK);
  assert_true(F2[2] == F[2] && M2[1] == M[1]);
  double bad[6] = {0, 0, NAN, 0, 0, 0};
  assert_int_equal(flapdyn_bem_force(&b, 0.0, bad, NULL, F, M, &err), FLAPDYN_EDOM);
  assert_non_null(strstr(err.msg, "w is nan"));
  /* Jacobian: the translational terms and Nr equal the analytic ones */
  double J[54], E[54], F0[6];
  assert_int_equal(flapdyn_bem_jacobian(&b, J, E, F0, &err), FLAPDYN_OK);
  assert_rel(J[0 * 9 + 0], d.Xu, 1e-7, "Xu"); assert_rel(J[1 * 9 + 1], d.Yv, 1e-7, "Yv");
  assert_rel(J[5 * 9 + 5], d.Nr, 1e-7, "Nr"); assert_rel(J[4 * 9 + 0], d.Mu, 1e-7, "Mu");
  assert_rel(J[3 * 9 + 1], d.Lv, 1e-7, "Lv");
  assert_rel(J[4 * 9 + 8], 0.25 * d.K * s.n * s.n * s.Phi * s.Phi * 27.54511518, 1e-7, "M_barPhi (cos phi arm)");
  assert_true(E[0] < 1e-6 * fabs(d.Xu));
  /* trim on n: closed form n = sqrt(m g / (1/4 rho R^3 cbar r2^2 Phi^2 G_M)) */
  double x, loads[6];
  assert_int_equal(flapdyn_bem_trim(&s, 'n', &x, loads, &err), FLAPDYN_OK);
  double c = 0.25 * s.rho * pow(s.R, 3) * s.cbar * s.r2 * s.r2 * s.Phi * s.Phi * 32.51305144;
  assert_rel(x, sqrt(s.mass * s.g / c), 1e-9, "trim n");
  assert_int_equal(flapdyn_bem_trim(&s, 'x', &x, loads, &err), FLAPDYN_EINVAL);
  s.mass = 1; /* far too heavy: no root in the bracket */
  assert_int_equal(flapdyn_bem_trim(&s, 'n', &x, loads, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "lift/weight"));
}


/* A second, direct implementation of the strip model of flapdyn_bem.h (3-D
   vectors, libm asin for the angle of attack, the lift direction es x W
   turned to the side of the plate normal), to check the engine's reduced
   (e_t, e_n) form on random inputs. */
static void ref_cross(const double a[3], const double c[3], double o[3]) {
  o[0] = a[1] * c[2] - a[2] * c[1];
  o[1] = a[2] * c[0] - a[0] * c[2];
  o[2] = a[0] * c[1] - a[1] * c[0];
}
static double ref_dot(const double a[3], const double c[3]) { return a[0] * c[0] + a[1] * c[1] + a[2] * c[2]; }

static void ref_force(const flapdyn_bem *b, double t, const double vel[6], const double ctrl[3],
                      double F[3], double Mo[3]) {
  const flapdyn_insect *s = &b->ins;
  double th = 2 * M_PI * s->n * t;
  F[0] = F[1] = F[2] = Mo[0] = Mo[1] = Mo[2] = 0;
  for (int side = 1; side >= -1; side -= 2) {
    double Phi_i = s->Phi + side * ctrl[0];
    double phi = 0.5 * Phi_i * sin(th) + ctrl[2], phidot = 0.5 * Phi_i * 2 * M_PI * s->n * cos(th);
    double tau = side * ctrl[1];
    double es[3] = {-sin(phi) * cos(tau), side * cos(phi), -sin(phi) * sin(tau)};
    double et[3] = {-cos(phi) * cos(tau), -side * sin(phi), -cos(phi) * sin(tau)};
    double nn[3] = {-sin(tau), 0, cos(tau)};
    double ag = M_PI / 2 - fabs(s->Psi_a * cos(th)), sg = phidot >= 0 ? 1 : -1, np[3];
    for (int i = 0; i < 3; i++) np[i] = -sin(ag) * sg * et[i] + cos(ag) * nn[i];
    for (int k = 0; k < FLAPDYN_BEM_STRIPS; k++) {
      double r = s->R * b->rs[k], P[3] = {s->xh + r * es[0], r * es[1], s->l1 + r * es[2]}, oxp[3], W[3];
      ref_cross(vel + 3, P, oxp);
      for (int i = 0; i < 3; i++) W[i] = -(vel[i] + oxp[i] + r * phidot * et[i]);
      double wsp = ref_dot(W, es);
      for (int i = 0; i < 3; i++) W[i] -= wsp * es[i];
      double U = sqrt(ref_dot(W, W)), Wh[3] = {W[0] / U, W[1] / U, W[2] / U}, eL[3], cl, cd;
      double sw = ref_dot(Wh, np);
      ref_cross(es, Wh, eL);
      if (ref_dot(eL, np) * (sw >= 0 ? 1 : -1) < 0)
        for (int i = 0; i < 3; i++) eL[i] = -eL[i];
      flapdyn_aero_eval(&s->aero, asin(fmin(1, fabs(sw))), &cl, &cd, NULL);
      double qd = 0.5 * s->rho * s->cbar * s->R * b->ws[k] * U * U, dF[3], dM[3];
      for (int i = 0; i < 3; i++) dF[i] = qd * (cl * eL[i] + cd * Wh[i]);
      ref_cross(P, dF, dM);
      for (int i = 0; i < 3; i++) {
        F[i] += dF[i];
        Mo[i] += dM[i];
      }
    }
  }
}

static double urand(unsigned *st) {
  *st = *st * 1103515245u + 12345u;
  return ((*st >> 8) & 0xffffff) / (double)0x1000000;
}

static void test_bem_reference(void **state) {
  (void)state;
  flapdyn_insect s = nominal();
  s.xh = 0.1e-3;
  flapdyn_err err;
  unsigned seed = 12345;
  double worst = 0;
  for (int curve = 0; curve < 2; curve++) {
    if (curve == 1) { /* a tabulated curve: the engine's scalar coefficient path */
      double al[16], cl[16], cd[16];
      for (int i = 0; i < 16; i++) {
        al[i] = -0.1 + i * (M_PI / 2 + 0.2) / 15;
        cl[i] = 1.8 * sin(2 * al[i]) + 0.1 * al[i];
        cd[i] = 1.9 - 1.5 * cos(2 * al[i]) + 0.05;
      }
      assert_int_equal(flapdyn_aero_table(&s.aero, 16, al, cl, cd, &err), FLAPDYN_OK);
    }
    flapdyn_bem b;
    assert_int_equal(flapdyn_bem_init(&b, &s, &err), FLAPDYN_OK);
    double Utip = s.Phi * s.n * s.R, rate = s.Phi * s.n;
    for (int it = 0; it < 20000; it++) {
      double sc = pow(10, -6 + 6.5 * urand(&seed)), v[6], c[3], F[3], M[3], Fr[3], Mr[3];
      for (int i = 0; i < 3; i++) v[i] = sc * Utip * (2 * urand(&seed) - 1);
      for (int i = 3; i < 6; i++) v[i] = sc * rate * (2 * urand(&seed) - 1);
      for (int i = 0; i < 3; i++) c[i] = (it % 3 ? 0.3 : 0) * (2 * urand(&seed) - 1);
      double t = urand(&seed) / s.n;
      assert_int_equal(flapdyn_bem_force(&b, t, v, c, F, M, &err), FLAPDYN_OK);
      ref_force(&b, t, v, c, Fr, Mr);
      double nf = 0, nm = 0, df = 0, dm = 0;
      for (int i = 0; i < 3; i++) {
        nf = fmax(nf, fabs(Fr[i]));
        nm = fmax(nm, fabs(Mr[i]));
        df = fmax(df, fabs(F[i] - Fr[i]));
        dm = fmax(dm, fabs(M[i] - Mr[i]));
      }
      /* asin loses digits as alpha -> pi/2 (the reference's error, up to ~1e-10) */
      double e = fmax(df / nf, dm / nm);
      if (e > worst) worst = e;
      if (!(e < 1e-9)) fail_msg("curve %d, sample %d: rel. difference %.3g (sc %g)", curve, it, e, sc);
    }
    /* the stroke average (stroke angles by angle addition from the nodes'
       precomputed sin, cos) against the reference at the same nodes, and
       against the engine's direct path (taken when Phi differs from the
       Phi of the precomputed values) */
    flapdyn_bem bd = b;
    bd.tk_Phi = NAN;
    for (int it = 0; it < 200; it++) {
      double sc = pow(10, -4 + 4 * urand(&seed)), v[6], c[3], F[3], M[3], Fd[3], Md[3];
      double Fr[3] = {0}, Mr[3] = {0};
      for (int i = 0; i < 3; i++) v[i] = sc * Utip * (2 * urand(&seed) - 1);
      for (int i = 3; i < 6; i++) v[i] = sc * rate * (2 * urand(&seed) - 1);
      for (int i = 0; i < 3; i++) c[i] = 0.3 * (2 * urand(&seed) - 1);
      assert_int_equal(flapdyn_bem_average(&b, v, c, F, M, &err), FLAPDYN_OK);
      assert_int_equal(flapdyn_bem_average(&bd, v, c, Fd, Md, &err), FLAPDYN_OK);
      for (int h = 0; h < 2; h++)
        for (int i = 0; i < FLAPDYN_BEM_TPTS; i++) {
          double f[3], m[3];
          ref_force(&b, (0.25 + 0.5 * h + b.tx[i]) / s.n, v, c, f, m);
          for (int k = 0; k < 3; k++) {
            Fr[k] += b.tw[i] * f[k];
            Mr[k] += b.tw[i] * m[k];
          }
        }
      double nf = 0, nm = 0, df = 0, dm = 0, dfd = 0, dmd = 0;
      for (int i = 0; i < 3; i++) {
        nf = fmax(nf, fabs(Fr[i]));
        nm = fmax(nm, fabs(Mr[i]));
        df = fmax(df, fabs(F[i] - Fr[i]));
        dm = fmax(dm, fabs(M[i] - Mr[i]));
        dfd = fmax(dfd, fabs(F[i] - Fd[i]));
        dmd = fmax(dmd, fabs(M[i] - Md[i]));
      }
      if (!(fmax(df / nf, dm / nm) < 1e-9))
        fail_msg("curve %d, average %d: rel. difference %.3g from the reference", curve, it,
                 fmax(df / nf, dm / nm));
      if (!(fmax(dfd / nf, dmd / nm) < 1e-13))
        fail_msg("curve %d, average %d: rel. difference %.3g from the direct path", curve, it,
                 fmax(dfd / nf, dmd / nm));
    }
  }
  assert_true(worst > 0); /* two different evaluations */
}

static void test_batch(void **state) {
  (void)state;
  flapdyn_insect s = nominal();
  enum { N = 1500 };
  static double R[N], Phi[N];
  static flapdyn_derivs d[N];
  for (int i = 0; i < N; i++) { R[i] = 2e-3 + 1e-6 * i; Phi[i] = (100 + 0.02 * i) * DEG; }
  const double *cols[FLAPDYN_B_NFIELDS] = {0};
  cols[FLAPDYN_B_R] = R;
  cols[FLAPDYN_B_PHI] = Phi;
  flapdyn_err err;
  assert_int_equal(flapdyn_derivatives_batch(&s, N, cols, d, NULL, &err), FLAPDYN_OK);
  for (int i = 0; i < N; i += 149) { /* item by item through the single-insect path */
    flapdyn_insect t = s;
    t.R = R[i];
    t.Phi = Phi[i];
    flapdyn_derivs e;
    assert_int_equal(flapdyn_insect_derivatives(&t, NULL, &e, &err), FLAPDYN_OK);
    assert_rel(d[i].Lp, e.Lp, 1e-14, "Lp"); assert_rel(d[i].Zw, e.Zw, 1e-14, "Zw");
  }
  R[1234] = -1;
  assert_int_equal(flapdyn_derivatives_batch(&s, N, cols, d, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "item 1235: insect: field 'R' is -1"));
  R[1234] = 2e-3;
  flapdyn_interrupt();
  assert_int_equal(flapdyn_derivatives_batch(&s, N, cols, d, NULL, &err), FLAPDYN_EINTR);
  flapdyn_interrupt_clear();
}

/* Ellipsoid bodies against closed forms: a sphere (2/5 m a^2), the parallel-
   axis term of two parts (m1 m2 / (m1 + m2) d^2), the invariants of the
   rotation by chi0 (trace and determinant of the x-z block), a density. */
static void test_body_mass(void **state) {
  (void)state;
  flapdyn_mass_props mp;
  flapdyn_err err;
  flapdyn_ellipsoid sph = {2e-6, 0, 1e-3, 1e-3, 1e-3, 0.5e-3};
  assert_int_equal(flapdyn_insect_body_mass(1, &sph, 0.3, &mp, NULL, &err), FLAPDYN_OK);
  double I0 = 0.4 * 2e-6 * 1e-6;
  assert_rel(mp.mass, 2e-6, 1e-15, "mass"); assert_rel(mp.s_cg, 0.5e-3, 1e-15, "s_cg");
  assert_rel(mp.Ixx, I0, 1e-14, "Ixx"); assert_rel(mp.Iyy, I0, 1e-14, "Iyy");
  assert_rel(mp.Izz, I0, 1e-14, "Izz"); assert_true(fabs(mp.Ixz) < 1e-14 * I0);
  assert_rel(mp.cg[0], 0.5e-3 * cos(0.3), 1e-15, "cg x"); assert_rel(mp.cg[2], 0.5e-3 * sin(0.3), 1e-15, "cg z");
  /* two parts, badly scaled (mass 1e-9 and 1e-3 kg), one by density */
  double rho = 1100, a2 = 2e-3, b2 = 0.5e-3, c2 = 0.7e-3;
  double m2 = rho * 4.0 / 3.0 * M_PI * a2 * b2 * c2;
  flapdyn_ellipsoid two[2] = {{1e-9, 0, 0.3e-3, 0.2e-3, 0.1e-3, 1e-3}, {0, rho, a2, b2, c2, -2e-3}};
  double pm[2];
  double chi = -0.9;
  assert_int_equal(flapdyn_insect_body_mass(2, two, chi, &mp, pm, &err), FLAPDYN_OK);
  double m1 = 1e-9, d = 3e-3, M = m1 + m2, red = m1 * m2 / M * d * d;
  assert_rel(pm[1], m2, 1e-15, "density mass");
  assert_rel(mp.mass, M, 1e-15, "total mass");
  assert_rel(mp.s_cg, (m1 * 1e-3 - m2 * 2e-3) / M, 1e-13, "s_cg");
  double Il = m1 * (0.04e-6 + 0.01e-6) / 5 + m2 * (b2 * b2 + c2 * c2) / 5;
  double Ilat = m1 * (0.09e-6 + 0.01e-6) / 5 + m2 * (a2 * a2 + c2 * c2) / 5 + red;
  double Iv = m1 * (0.09e-6 + 0.04e-6) / 5 + m2 * (a2 * a2 + b2 * b2) / 5 + red;
  assert_rel(mp.I_long, Il, 1e-12, "I_long"); assert_rel(mp.I_lat, Ilat, 1e-12, "I_lat");
  assert_rel(mp.I_vert, Iv, 1e-12, "I_vert"); assert_rel(mp.Iyy, Ilat, 1e-12, "Iyy");
  assert_rel(mp.Ixx + mp.Izz, Il + Iv, 1e-12, "trace");
  assert_rel(mp.Ixx * mp.Izz - mp.Ixz * mp.Ixz, Il * Iv, 1e-10, "det");
  assert_true(mp.Ixz * sin(chi) * cos(chi) * (Iv - Il) >= 0); /* the sign of the rotation */
  /* errors name the part and the field */
  flapdyn_ellipsoid bad = sph;
  bad.b = -1;
  assert_int_equal(flapdyn_insect_body_mass(1, &bad, 0, &mp, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "body[1]: field 'b' is -1"));
  bad = sph; bad.mass = 0;
  assert_int_equal(flapdyn_insect_body_mass(1, &bad, 0, &mp, NULL, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "density"));
  bad = sph; bad.s = NAN;
  assert_int_equal(flapdyn_insect_body_mass(1, &bad, 0, &mp, NULL, &err), FLAPDYN_EDOM);
  assert_int_equal(flapdyn_insect_body_mass(0, &sph, 0, &mp, NULL, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_insect_body_mass(1, &sph, 2, &mp, NULL, &err), FLAPDYN_EINVAL);
  bad = sph; bad.mass = 1e308; bad.s = 1e308;
  assert_int_equal(flapdyn_insect_body_mass(1, &bad, 0, &mp, NULL, &err), FLAPDYN_EDOM);
}

/* Chord moments against the closed forms of a rectangle (1, 1/2, sqrt(1/3),
   cbrt(1/4)) and a triangle c0 (1 - r) (c0/2, 1/3, sqrt(1/6), cbrt(1/10)),
   the latter also cut into uneven pieces. */
static void test_chord_moments(void **state) {
  (void)state;
  double cb, r1, r2, r3;
  flapdyn_err err;
  const double r[2] = {0, 1}, c[2] = {0.8e-3, 0.8e-3};
  assert_int_equal(flapdyn_insect_chord_moments(2, r, c, &cb, &r1, &r2, &r3, &err), FLAPDYN_OK);
  assert_rel(cb, 0.8e-3, 1e-15, "cbar"); assert_rel(r1, 0.5, 1e-15, "r1");
  assert_rel(r2, sqrt(1.0 / 3), 1e-15, "r2"); assert_rel(r3, cbrt(0.25), 1e-15, "r3");
  const double rt[4] = {0, 0.1, 0.75, 1}, ct[4] = {2e-3, 1.8e-3, 0.5e-3, 0};
  assert_int_equal(flapdyn_insect_chord_moments(4, rt, ct, &cb, &r1, &r2, &r3, &err), FLAPDYN_OK);
  assert_rel(cb, 1e-3, 1e-14, "cbar"); assert_rel(r1, 1.0 / 3, 1e-14, "r1");
  assert_rel(r2, sqrt(1.0 / 6), 1e-14, "r2"); assert_rel(r3, cbrt(0.1), 1e-14, "r3");
  const double rb[3] = {0, 0.5, 0.4}, z[3] = {0, 0, 0};
  assert_int_equal(flapdyn_insect_chord_moments(3, rb, ct, &cb, &r1, &r2, &r3, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "r[3] is 0.4"));
  assert_int_equal(flapdyn_insect_chord_moments(2, r, z, &cb, &r1, &r2, &r3, &err), FLAPDYN_EINVAL);
  assert_non_null(strstr(err.msg, "no area"));
  const double rh[2] = {0, 0.9};
  assert_int_equal(flapdyn_insect_chord_moments(2, rh, c, &cb, &r1, &r2, &r3, &err), FLAPDYN_EINVAL);
  assert_int_equal(flapdyn_insect_chord_moments(1, r, c, &cb, &r1, &r2, &r3, &err), FLAPDYN_EINVAL);
  const double cn[2] = {NAN, 1};
  assert_int_equal(flapdyn_insect_chord_moments(2, r, cn, &cb, &r1, &r2, &r3, &err), FLAPDYN_EINVAL);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_factors_spec), cmocka_unit_test(test_factors_closed_forms),
    cmocka_unit_test(test_aero_table),   cmocka_unit_test(test_derivatives),
    cmocka_unit_test(test_check),        cmocka_unit_test(test_beta_chord),
    cmocka_unit_test(test_bem),          cmocka_unit_test(test_batch),
    cmocka_unit_test(test_bem_reference),
    cmocka_unit_test(test_body_mass),    cmocka_unit_test(test_chord_moments),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
