/*
 * lflapdyn_insect.c -- Lua binding of the insect engine (flapdyn_insect.h,
 * flapdyn_aero.h, flapdyn_bem.h).  Private functions of flapdyn.core (names
 * start with "_"); lua/flapdyn/insect.lua validates the user's description
 * once and passes a flat "pack" table of SI numbers:
 *   rho g mass Ixx Iyy Izz Ixz l1 R cbar r1 r2 r3 rcp Phi n Psi_a [xh]
 *   aero = nil (DLS99) | {alpha = {...rad}, CL = {...}, CD = {...}}
 */
#include "lflapdyn_aux.h"

#include <math.h>
#include <string.h>

#include "flapdyn_bem.h"
#include "flapdyn_insect.h"
#include "lflapdyn_insect.h"

/* Heap-free: the insect (about 20 kB with its aero table) lives in a userdata. */
static flapdyn_insect *checkpack(lua_State *L, int idx) {
  idx = lua_absindex(L, idx);
  luaL_checktype(L, idx, LUA_TTABLE);
  /* an Insect object: read its validated pack (removed again below) */
  int pushed = 0;
  if (lua_getfield(L, idx, "_pack") == LUA_TTABLE) {
    idx = lua_gettop(L);
    pushed = 1;
  } else {
    lua_pop(L, 1);
  }
  flapdyn_insect *s = lua_newuserdatauv(L, sizeof *s, 0);
  memset(s, 0, sizeof *s);
  s->rho = lfd_checkfield(L, idx, "rho");
  s->g = lfd_checkfield(L, idx, "g");
  s->mass = lfd_checkfield(L, idx, "mass");
  s->Ixx = lfd_checkfield(L, idx, "Ixx");
  s->Iyy = lfd_checkfield(L, idx, "Iyy");
  s->Izz = lfd_checkfield(L, idx, "Izz");
  s->Ixz = lfd_checkfield(L, idx, "Ixz");
  s->l1 = lfd_checkfield(L, idx, "l1");
  s->R = lfd_checkfield(L, idx, "R");
  s->cbar = lfd_checkfield(L, idx, "cbar");
  s->r1 = lfd_checkfield(L, idx, "r1");
  s->r2 = lfd_checkfield(L, idx, "r2");
  s->r3 = lfd_checkfield(L, idx, "r3");
  s->rcp = lfd_checkfield(L, idx, "rcp");
  s->Phi = lfd_checkfield(L, idx, "Phi");
  s->n = lfd_checkfield(L, idx, "n");
  s->Psi_a = lfd_checkfield(L, idx, "Psi_a");
  s->xh = lfd_optfield(L, idx, "xh", 0.0);
  flapdyn_aero_dls99(&s->aero);
  if (lua_getfield(L, idx, "aero") == LUA_TTABLE) {
    int a = lua_absindex(L, -1);
    size_t n1, n2, n3;
    lua_getfield(L, a, "alpha");
    double *al = lfd_tovector(L, -1, &n1);
    lua_getfield(L, a, "CL");
    double *cl = lfd_tovector(L, -1, &n2);
    lua_getfield(L, a, "CD");
    double *cd = lfd_tovector(L, -1, &n3);
    if (n1 != n2 || n1 != n3)
      luaL_error(L, "aero table: alpha, CL and CD have %I, %I and %I points, expected equal "
                 "lengths", (lua_Integer)n1, (lua_Integer)n2, (lua_Integer)n3);
    flapdyn_err err;
    int st = flapdyn_aero_table(&s->aero, n1, al, cl, cd, &err);
    if (st) lfd_error(L, st, &err);
    lua_settop(L, a - 1);
  } else {
    lua_pop(L, 1);
  }
  flapdyn_err err;
  int st = flapdyn_insect_check(s, &err);
  if (st) lfd_error(L, st, &err);
  if (pushed) lua_remove(L, idx);
  return s; /* its userdata stays on the stack */
}

static void setnum(lua_State *L, const char *k, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, k);
}

static void pushfactors(lua_State *L, const flapdyn_factors *G) {
  lua_createtable(L, 0, 9);
  setnum(L, "G_Lp", G->Lp); setnum(L, "G_Mq", G->Mq); setnum(L, "G_Nr", G->Nr);
  setnum(L, "G_L", G->L); setnum(L, "G_M", G->M); setnum(L, "G_Xu", G->Xu);
  setnum(L, "G_Yv", G->Yv); setnum(L, "G_Zw", G->Zw); setnum(L, "abserr", G->abserr);
}

/* _insect_derivs(pack) -> derivs (with .G) */
static int l_derivs(lua_State *L) {
  flapdyn_insect *s = checkpack(L, 1);
  flapdyn_factors G;
  flapdyn_derivs d;
  flapdyn_err err;
  int st = flapdyn_stroke_factors(s->Phi, s->Psi_a, &s->aero, &G, &err);
  if (st == FLAPDYN_OK) st = flapdyn_insect_derivatives(s, &G, &d, &err);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, 0, 16);
  setnum(L, "Lp", d.Lp); setnum(L, "Mq", d.Mq); setnum(L, "Nr", d.Nr);
  setnum(L, "Xu", d.Xu); setnum(L, "Yv", d.Yv); setnum(L, "Zw", d.Zw);
  setnum(L, "Mu", d.Mu); setnum(L, "Lv", d.Lv);
  setnum(L, "L_dPhi", d.L_dPhi); setnum(L, "M_barPhi", d.M_barPhi);
  setnum(L, "N_dTheta", d.N_dTheta);
  setnum(L, "K", d.K); setnum(L, "K1", d.K1); setnum(L, "lift", d.lift);
  pushfactors(L, &G);
  lua_setfield(L, -2, "G");
  return 1;
}

/* _stroke_factors(Phi, Psi_a [, pack-with-aero]) -> G */
static int l_factors(lua_State *L) {
  double Phi = luaL_checknumber(L, 1), Psi = luaL_checknumber(L, 2);
  flapdyn_insect *s = lua_isnoneornil(L, 3) ? NULL : checkpack(L, 3);
  flapdyn_aero dls;
  flapdyn_aero_dls99(&dls);
  flapdyn_factors G;
  flapdyn_err err;
  int st = flapdyn_stroke_factors(Phi, Psi, s ? &s->aero : &dls, &G, &err);
  if (st) return lfd_error(L, st, &err);
  pushfactors(L, &G);
  return 1;
}

/* _aero_eval(alpha [, pack]) -> CL, CD, dCL/dalpha */
static int l_aero(lua_State *L) {
  double a = luaL_checknumber(L, 1);
  flapdyn_insect *s = lua_isnoneornil(L, 2) ? NULL : checkpack(L, 2);
  flapdyn_aero dls;
  flapdyn_aero_dls99(&dls);
  double cl, cd, dcl;
  flapdyn_aero_eval(s ? &s->aero : &dls, a, &cl, &cd, &dcl);
  lua_pushnumber(L, cl);
  lua_pushnumber(L, cd);
  lua_pushnumber(L, dcl);
  return 3;
}

flapdyn_insect *lfd_checkinsect(lua_State *L, int idx) { return checkpack(L, idx); }

static flapdyn_bem *newbem(lua_State *L, int idx) {
  flapdyn_insect *s = checkpack(L, idx);
  flapdyn_bem *b = lua_newuserdatauv(L, sizeof *b, 0);
  flapdyn_err err;
  int st = flapdyn_bem_init(b, s, &err);
  if (st) lfd_error(L, st, &err);
  return b;
}

static void readn(lua_State *L, int idx, double *x, size_t n, const char *what) {
  if (lua_isnoneornil(L, idx)) {
    for (size_t i = 0; i < n; i++) x[i] = 0;
    return;
  }
  size_t m;
  double *v = lfd_tovector(L, idx, &m);
  if (m != n) luaL_error(L, "%s has %I elements, expected %I", what, (lua_Integer)m, (lua_Integer)n);
  memcpy(x, v, n * sizeof *x);
}

flapdyn_bem *lfd_newbem(lua_State *L, int idx) { return newbem(L, idx); }

/* _bem_loads(pack, vel6, ctrl3 [, t]) -> {X,Y,Z}, {L,M,N}: instantaneous at t, else averaged */
static int l_bem(lua_State *L) {
  double vel[6], ctrl[3], F[3], M[3];
  int inst = !lua_isnoneornil(L, 4);
  double t = inst ? luaL_checknumber(L, 4) : 0;
  lua_settop(L, 3); /* the vector conversions push above the arguments */
  readn(L, 2, vel, 6, "velocity (u, v, w, p, q, r)");
  readn(L, 3, ctrl, 3, "controls (dPhi, dTheta, barPhi)");
  flapdyn_bem *b = newbem(L, 1);
  flapdyn_err err;
  int st = inst ? flapdyn_bem_force(b, t, vel, ctrl, F, M, &err)
                : flapdyn_bem_average(b, vel, ctrl, F, M, &err);
  if (st) return lfd_error(L, st, &err);
  lfd_pushvector(L, F, 3);
  lfd_pushvector(L, M, 3);
  return 2;
}

/* _bem_jacobian(pack) -> J (6x9 Matrix), abserr (6x9 Matrix), loads0 {6} */
static int l_jac(lua_State *L) {
  flapdyn_bem *b = newbem(L, 1);
  lfd_matrix *J = lfd_newmatrix(L, 6, 9);
  lfd_matrix *E = lfd_newmatrix(L, 6, 9);
  double F0[6];
  flapdyn_err err;
  int st = flapdyn_bem_jacobian(b, J->d, E->d, F0, &err);
  if (st) return lfd_error(L, st, &err);
  lfd_pushvector(L, F0, 6);
  return 3;
}

/* _bem_trim(pack, "n"|"Phi") -> x, loads{6} */
static int l_trim(lua_State *L) {
  const char *v = luaL_checkstring(L, 2);
  char vary = strcmp(v, "n") == 0 ? 'n' : strcmp(v, "Phi") == 0 ? 'P' : 0;
  if (!vary) return luaL_error(L, "trim: vary is '%s', expected \"n\" or \"Phi\"", v);
  flapdyn_insect *s = checkpack(L, 1);
  double x, loads[6];
  flapdyn_err err;
  int st = flapdyn_bem_trim(s, vary, &x, loads, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, x);
  lfd_pushvector(L, loads, 6);
  return 2;
}

/* _derivatives_batch(pack, cols) -> table of arrays (Lp ... N_dTheta, K, K1, lift) */
static int l_batch(lua_State *L) {
  luaL_checkstack(L, 2 * FLAPDYN_B_NFIELDS + 10, NULL);
  flapdyn_insect *s = checkpack(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  const double *cols[FLAPDYN_B_NFIELDS];
  size_t count = 0;
  int any = 0;
  for (int f = 0; f < FLAPDYN_B_NFIELDS; f++) {
    cols[f] = NULL;
    if (lua_getfield(L, 2, flapdyn_batch_fields[f]) == LUA_TNIL) {
      lua_pop(L, 1);
      continue;
    }
    const char *name = flapdyn_batch_fields[f];
    if (!lua_istable(L, -1))
      return luaL_error(L, "derivatives_batch: field '%s' is a %s, expected an array of numbers",
                        name, luaL_typename(L, -1));
    lua_Integer len = (lua_Integer)lua_rawlen(L, -1);
    if (len < 1 || (size_t)len > LFD_MAXELEMS)
      return luaL_error(L, "derivatives_batch: field '%s' has %I values, expected 1..%I", name, len,
                        (lua_Integer)LFD_MAXELEMS);
    size_t n = (size_t)len;
    double *buf = lfd_newbuf(L, n); /* stays on the stack until we return */
    for (lua_Integer i = 1; i <= len; i++) {
      int isnum;
      lua_rawgeti(L, -2, i);
      double x = lua_tonumberx(L, -1, &isnum);
      if (!isnum)
        return luaL_error(L, "derivatives_batch: %s[%I] is a %s, expected a number", name, i,
                          luaL_typename(L, -1));
      if (!isfinite(x))
        return luaL_error(L, "derivatives_batch: %s[%I] is %s, expected a finite number", name, i,
                          x != x ? "nan" : x > 0 ? "inf" : "-inf");
      buf[i - 1] = x;
      lua_pop(L, 1);
    }
    cols[f] = buf;
    if (any && n != count)
      return luaL_error(L, "derivatives_batch: field '%s' has %I values, expected %I like the "
                        "others", flapdyn_batch_fields[f], (lua_Integer)n, (lua_Integer)count);
    count = n;
    any = 1;
  }
  if (!any) return luaL_error(L, "derivatives_batch: no array of morphology fields given, expected "
                              "at least one of rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi, n, Psi_a");
  flapdyn_derivs *d = (flapdyn_derivs *)lfd_newbuf(L, count * (sizeof *d / sizeof(double)));
  flapdyn_progress prog;
  lfd_progress_ctx pctx;
  lfd_progress_init(L, &prog, &pctx, "derivatives");
  flapdyn_err err;
  int st = flapdyn_derivatives_batch(s, count, cols, d, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  static const char *names[] = {"Lp", "Mq", "Nr", "Xu", "Yv", "Zw", "Mu", "Lv",
                                "L_dPhi", "M_barPhi", "N_dTheta", "K", "K1", "lift"};
  lua_createtable(L, 0, 15);
  for (int k = 0; k < 14; k++) {
    lua_createtable(L, (int)count, 0);
    for (size_t i = 0; i < count; i++) {
      const double *row = (const double *)&d[i];
      lua_pushnumber(L, row[k]);
      lua_rawseti(L, -2, (lua_Integer)i + 1);
    }
    lua_setfield(L, -2, names[k]);
  }
  lua_pushinteger(L, (lua_Integer)count);
  lua_setfield(L, -2, "n");
  return 1;
}

/* _beta_chord(r1, r2) -> p, q, r3 */
static int l_beta(lua_State *L) {
  double p, q, r3;
  flapdyn_err err;
  int st = flapdyn_beta_chord(luaL_checknumber(L, 1), luaL_checknumber(L, 2), &p, &q, &r3, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, p);
  lua_pushnumber(L, q);
  lua_pushnumber(L, r3);
  return 3;
}

void lflapdyn_open_insect(lua_State *L) {
  static const luaL_Reg fns[] = {
    {"_insect_derivs", l_derivs}, {"_stroke_factors", l_factors}, {"_aero_eval", l_aero},
    {"_bem_loads", l_bem},        {"_bem_jacobian", l_jac},       {"_bem_trim", l_trim},
    {"_derivatives_batch", l_batch}, {"_beta_chord", l_beta},     {NULL, NULL}};
  luaL_setfuncs(L, fns, 0);
}
