/*
 * lflapdyn_insect.c -- Lua binding of the insect engine (flapdyn_insect.h,
 * flapdyn_aero.h, flapdyn_bem.h).  Private functions of flapdyn.core (names
 * start with "_").  lua/flapdyn/insect.lua validates the user's description
 * and builds the engine object once with
 *   _insect_new{rho g mass Ixx Iyy Izz Ixz l1 R cbar r1 r2 r3 rcp Phi n Psi_a [xh],
 *               aero = nil (DLS99) | {alpha = {...rad}, CL = {...}, CD = {...}}}
 * -> a flapdyn.InsectModel userdata (as liolib's files: luaL_newmetatable,
 * luaL_checkudata, __gc and __close).  It holds the checked flapdyn_insect,
 * its stroke factors and derivatives (computed once) and, built on first
 * use, its blade-element model (user value 1, a flapdyn.BladeElementModel
 * userdata with __gc/__close of its own).  Every other function takes
 * it as argument 1; a closed one raises "attempt to use a closed Insect".
 */
#include "lflapdyn_aux.h"

#include <math.h>
#include <string.h>

#include "flapdyn_bem.h"
#include "flapdyn_insect.h"
#include "lflapdyn_insect.h"

#define LFD_INSECT_MT "flapdyn.InsectModel"

typedef struct lfd_insect {
  int closed;
  flapdyn_insect ins;
  flapdyn_factors G;
  flapdyn_derivs d;
} lfd_insect;

/* the aero table {alpha =, CL =, CD =} at idx into a */
static void readaero(lua_State *L, int idx, flapdyn_aero *a) {
  int top = lua_gettop(L);
  idx = lua_absindex(L, idx);
  size_t n1, n2, n3;
  lua_getfield(L, idx, "alpha");
  double *al = lfd_tovector(L, -1, &n1);
  lua_getfield(L, idx, "CL");
  double *cl = lfd_tovector(L, -1, &n2);
  lua_getfield(L, idx, "CD");
  double *cd = lfd_tovector(L, -1, &n3);
  if (n1 != n2 || n1 != n3)
    luaL_error(L, "aero table: alpha, CL and CD have %I, %I and %I points, expected equal "
               "lengths", (lua_Integer)n1, (lua_Integer)n2, (lua_Integer)n3);
  flapdyn_err err;
  int st = flapdyn_aero_table(a, n1, al, cl, cd, &err);
  if (st) lfd_error(L, st, &err);
  lua_settop(L, top);
}

static lfd_insect *checkud(lua_State *L, int idx) {
  lfd_insect *u = luaL_checkudata(L, idx, LFD_INSECT_MT);
  if (u->closed) luaL_error(L, "attempt to use a closed Insect");
  return u;
}

/* _insect_new(pack) -> InsectModel: read, check and derive once */
static int l_new(lua_State *L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  lua_settop(L, 1);
  lfd_insect *u = lua_newuserdatauv(L, sizeof *u, 1);
  memset(u, 0, sizeof *u);
  u->closed = 1; /* until it is complete */
  luaL_setmetatable(L, LFD_INSECT_MT);
  flapdyn_insect *s = &u->ins;
  s->rho = lfd_checkfield(L, 1, "rho");
  s->g = lfd_checkfield(L, 1, "g");
  s->mass = lfd_checkfield(L, 1, "mass");
  s->Ixx = lfd_checkfield(L, 1, "Ixx");
  s->Iyy = lfd_checkfield(L, 1, "Iyy");
  s->Izz = lfd_checkfield(L, 1, "Izz");
  s->Ixz = lfd_checkfield(L, 1, "Ixz");
  s->l1 = lfd_checkfield(L, 1, "l1");
  s->R = lfd_checkfield(L, 1, "R");
  s->cbar = lfd_checkfield(L, 1, "cbar");
  s->r1 = lfd_checkfield(L, 1, "r1");
  s->r2 = lfd_checkfield(L, 1, "r2");
  s->r3 = lfd_checkfield(L, 1, "r3");
  s->rcp = lfd_checkfield(L, 1, "rcp");
  s->Phi = lfd_checkfield(L, 1, "Phi");
  s->n = lfd_checkfield(L, 1, "n");
  s->Psi_a = lfd_checkfield(L, 1, "Psi_a");
  s->xh = lfd_optfield(L, 1, "xh", 0.0);
  flapdyn_aero_dls99(&s->aero);
  if (lua_getfield(L, 1, "aero") == LUA_TTABLE) readaero(L, -1, &s->aero);
  lua_pop(L, 1);
  flapdyn_err err;
  int st = flapdyn_insect_check(s, &err);
  if (st == FLAPDYN_OK) st = flapdyn_stroke_factors(s->Phi, s->Psi_a, &s->aero, &u->G, &err);
  if (st == FLAPDYN_OK) st = flapdyn_insect_derivatives(s, &u->G, &u->d, &err);
  if (st) return lfd_error(L, st, &err);
  u->closed = 0;
  return 1;
}

/* The blade-element model of an insect: a flapdyn.BladeElementModel
   userdata (luaL_checkudata, __gc/__close), built and checked once by
   flapdyn_bem_init on first use and kept as the insect's user value 1.  It
   holds no other resource; closing it (or its insect) makes every use raise. */
#define LFD_BEM_MT "flapdyn.BladeElementModel"
typedef struct lfd_bem {
  int closed;
  flapdyn_bem b;
} lfd_bem;

static int bem_close(lua_State *L) {
  luaL_checkudata(L, 1, LFD_BEM_MT);
  ((lfd_bem *)lua_touserdata(L, 1))->closed = 1;
  return 0;
}

static int bem_tostring(lua_State *L) {
  lfd_bem *u = luaL_checkudata(L, 1, LFD_BEM_MT);
  if (u->closed) lua_pushliteral(L, "BladeElementModel (closed)");
  else lua_pushfstring(L, "BladeElementModel (%p)", (void *)u);
  return 1;
}

flapdyn_bem *lfd_checkbem(lua_State *L, int idx) {
  lfd_bem *u = luaL_checkudata(L, idx, LFD_BEM_MT);
  if (u->closed) luaL_error(L, "attempt to use a closed blade-element model (its Insect was closed)");
  return &u->b;
}

/* model:close() / __close / __gc: idempotent; closes and drops the
   blade-element model */
static int l_close(lua_State *L) {
  lfd_insect *u = luaL_checkudata(L, 1, LFD_INSECT_MT);
  u->closed = 1;
  if (lua_getiuservalue(L, 1, 1) == LUA_TUSERDATA) ((lfd_bem *)lua_touserdata(L, -1))->closed = 1;
  lua_pop(L, 1);
  lua_pushnil(L);
  lua_setiuservalue(L, 1, 1);
  return 0;
}

static int l_tostring(lua_State *L) {
  lfd_insect *u = luaL_checkudata(L, 1, LFD_INSECT_MT);
  if (u->closed) lua_pushliteral(L, "InsectModel (closed)");
  else lua_pushfstring(L, "InsectModel (%p)", (void *)u);
  return 1;
}

/* _insect_bem(model) -> its BladeElementModel (built on first use) */
static int l_getbem(lua_State *L) {
  lfd_newbem(L, 1);
  return 1;
}

/* _insect_closed(model) -> true when closed (or collected: never seen from Lua) */
static int l_isclosed(lua_State *L) {
  lfd_insect *u = luaL_checkudata(L, 1, LFD_INSECT_MT);
  lua_pushboolean(L, u->closed);
  return 1;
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

/* _insect_derivs(model) -> derivs (with .G), computed when the model was built */
static int l_derivs(lua_State *L) {
  lfd_insect *u = checkud(L, 1);
  const flapdyn_derivs *d = &u->d;
  lua_createtable(L, 0, 16);
  setnum(L, "Lp", d->Lp); setnum(L, "Mq", d->Mq); setnum(L, "Nr", d->Nr);
  setnum(L, "Xu", d->Xu); setnum(L, "Yv", d->Yv); setnum(L, "Zw", d->Zw);
  setnum(L, "Mu", d->Mu); setnum(L, "Lv", d->Lv);
  setnum(L, "L_dPhi", d->L_dPhi); setnum(L, "M_barPhi", d->M_barPhi);
  setnum(L, "N_dTheta", d->N_dTheta);
  setnum(L, "K", d->K); setnum(L, "K1", d->K1); setnum(L, "lift", d->lift);
  pushfactors(L, &u->G);
  lua_setfield(L, -2, "G");
  return 1;
}

/* _insect_numbers(model) -> {rho=, g=, mass=, ..., Psi_a=, xh=}: the checked numbers */
static int l_numbers(lua_State *L) {
  const flapdyn_insect *s = &checkud(L, 1)->ins;
  lua_createtable(L, 0, 18);
  setnum(L, "rho", s->rho); setnum(L, "g", s->g); setnum(L, "mass", s->mass);
  setnum(L, "Ixx", s->Ixx); setnum(L, "Iyy", s->Iyy); setnum(L, "Izz", s->Izz);
  setnum(L, "Ixz", s->Ixz); setnum(L, "l1", s->l1); setnum(L, "R", s->R);
  setnum(L, "cbar", s->cbar); setnum(L, "r1", s->r1); setnum(L, "r2", s->r2);
  setnum(L, "r3", s->r3); setnum(L, "rcp", s->rcp); setnum(L, "Phi", s->Phi);
  setnum(L, "n", s->n); setnum(L, "Psi_a", s->Psi_a); setnum(L, "xh", s->xh);
  return 1;
}

/* _stroke_factors(Phi, Psi_a [, aero table {alpha=, CL=, CD=}]) -> G */
static int l_factors(lua_State *L) {
  double Phi = luaL_checknumber(L, 1), Psi = luaL_checknumber(L, 2);
  flapdyn_aero *a = lua_newuserdatauv(L, sizeof *a, 0); /* about 20 kB: not on the C stack */
  flapdyn_aero_dls99(a);
  if (!lua_isnoneornil(L, 3)) {
    luaL_checktype(L, 3, LUA_TTABLE);
    readaero(L, 3, a);
  }
  flapdyn_factors G;
  flapdyn_err err;
  int st = flapdyn_stroke_factors(Phi, Psi, a, &G, &err);
  if (st) return lfd_error(L, st, &err);
  pushfactors(L, &G);
  return 1;
}

/* _aero_eval(alpha [, model]) -> CL, CD, dCL/dalpha */
static int l_aero(lua_State *L) {
  double a = luaL_checknumber(L, 1);
  lfd_insect *u = lua_isnoneornil(L, 2) ? NULL : checkud(L, 2);
  flapdyn_aero dls;
  if (!u) flapdyn_aero_dls99(&dls);
  double cl, cd, dcl;
  flapdyn_aero_eval(u ? &u->ins.aero : &dls, a, &cl, &cd, &dcl);
  lua_pushnumber(L, cl);
  lua_pushnumber(L, cd);
  lua_pushnumber(L, dcl);
  return 3;
}

flapdyn_insect *lfd_checkinsect(lua_State *L, int idx) { return &checkud(L, idx)->ins; }

/* The blade-element model of the insect at idx, built on first use and
   kept as its user value 1; pushes the BladeElementModel (which keeps it
   alive; it does not depend on the insect's userdata after that). */
flapdyn_bem *lfd_newbem(lua_State *L, int idx) {
  idx = lua_absindex(L, idx);
  lfd_insect *u = checkud(L, idx);
  if (lua_getiuservalue(L, idx, 1) == LUA_TUSERDATA) return lfd_checkbem(L, -1);
  lua_pop(L, 1);
  lfd_bem *b = lua_newuserdatauv(L, sizeof *b, 0);
  b->closed = 1; /* until it is complete */
  luaL_setmetatable(L, LFD_BEM_MT);
  flapdyn_err err;
  int st = flapdyn_bem_init(&b->b, &u->ins, &err);
  if (st) lfd_error(L, st, &err);
  b->closed = 0;
  lua_pushvalue(L, -1);
  lua_setiuservalue(L, idx, 1);
  return &b->b;
}

/* the blade-element model of the insect at idx (built on first use); pushes nothing */
static flapdyn_bem *getbem(lua_State *L, int idx) {
  flapdyn_bem *b = lfd_newbem(L, idx);
  lua_pop(L, 1); /* the insect at idx keeps it alive */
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

/* _bem_loads(model, vel6, ctrl3 [, t]) -> {X,Y,Z}, {L,M,N}: instantaneous at t, else averaged */
static int l_bem(lua_State *L) {
  double vel[6], ctrl[3], F[3], M[3];
  int inst = !lua_isnoneornil(L, 4);
  double t = inst ? luaL_checknumber(L, 4) : 0;
  lua_settop(L, 3); /* the vector conversions push above the arguments */
  readn(L, 2, vel, 6, "velocity (u, v, w, p, q, r)");
  readn(L, 3, ctrl, 3, "controls (dPhi, dTheta, barPhi)");
  flapdyn_bem *b = getbem(L, 1);
  flapdyn_err err;
  int st = inst ? flapdyn_bem_force(b, t, vel, ctrl, F, M, &err)
                : flapdyn_bem_average(b, vel, ctrl, F, M, &err);
  if (st) return lfd_error(L, st, &err);
  lfd_pushvector(L, F, 3);
  lfd_pushvector(L, M, 3);
  return 2;
}

/* _bem_jacobian(model) -> J (6x9 Matrix), abserr (6x9 Matrix), loads0 {6} */
static int l_jac(lua_State *L) {
  flapdyn_bem *b = getbem(L, 1);
  lfd_matrix *J = lfd_newmatrix(L, 6, 9);
  lfd_matrix *E = lfd_newmatrix(L, 6, 9);
  double F0[6];
  flapdyn_err err;
  int st = flapdyn_bem_jacobian(b, J->d, E->d, F0, &err);
  if (st) return lfd_error(L, st, &err);
  lfd_pushvector(L, F0, 6);
  return 3;
}

/* _bem_trim(model, "n"|"Phi") -> x, loads{6} */
static int l_trim(lua_State *L) {
  static const char *const vary_names[] = {"n", "Phi", NULL};
  flapdyn_insect *s = &checkud(L, 1)->ins;
  char vary = luaL_checkoption(L, 2, NULL, vary_names) == 0 ? 'n' : 'P';
  double x, loads[6];
  flapdyn_err err;
  int st = flapdyn_bem_trim(s, vary, &x, loads, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, x);
  lfd_pushvector(L, loads, 6);
  return 2;
}

/* _derivatives_batch(model, cols) -> table of arrays (Lp ... N_dTheta, K, K1, lift) */
static int l_batch(lua_State *L) {
  luaL_checkstack(L, 2 * FLAPDYN_B_NFIELDS + 10, NULL);
  flapdyn_insect *s = &checkud(L, 1)->ins;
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

/* _body_mass({{mass= | density=, a=, b=, c=, s=}, ...}, chi0) -> props, {part masses} */
static int l_body_mass(lua_State *L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  double chi0 = luaL_checknumber(L, 2);
  lua_Integer n = (lua_Integer)lua_rawlen(L, 1);
  if (n < 1 || n > 100000)
    return luaL_error(L, "body has %I ellipsoids, expected 1..100000", n);
  flapdyn_ellipsoid *e = lua_newuserdatauv(L, sizeof *e * (size_t)n, 0);
  double *pm = lfd_newbuf(L, (size_t)n);
  for (lua_Integer i = 0; i < n; i++) {
    if (lua_rawgeti(L, 1, i + 1) != LUA_TTABLE)
      return luaL_error(L, "body[%I] is a %s, expected a table", i + 1, luaL_typename(L, -1));
    int t = lua_gettop(L);
    e[i].mass = lfd_optfield(L, t, "mass", 0);
    e[i].density = lfd_optfield(L, t, "density", 0);
    e[i].a = lfd_checkfield(L, t, "a");
    e[i].b = lfd_checkfield(L, t, "b");
    e[i].c = lfd_checkfield(L, t, "c");
    e[i].s = lfd_optfield(L, t, "s", 0);
    lua_pop(L, 1);
  }
  flapdyn_mass_props mp;
  flapdyn_err err;
  int st = flapdyn_insect_body_mass((size_t)n, e, chi0, &mp, pm, &err);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, 0, 10);
  setnum(L, "mass", mp.mass); setnum(L, "s_cg", mp.s_cg);
  setnum(L, "I_long", mp.I_long); setnum(L, "I_lat", mp.I_lat); setnum(L, "I_vert", mp.I_vert);
  setnum(L, "Ixx", mp.Ixx); setnum(L, "Iyy", mp.Iyy); setnum(L, "Izz", mp.Izz);
  setnum(L, "Ixz", mp.Ixz);
  lfd_pushvector(L, mp.cg, 3);
  lua_setfield(L, -2, "cg");
  lfd_pushvector(L, pm, (size_t)n);
  return 2;
}

/* _chord_moments(r {fractions of R}, c {m}) -> cbar, r1, r2, r3 */
static int l_chord(lua_State *L) {
  lua_settop(L, 2);
  size_t nr, nc;
  double *r = lfd_tovector(L, 1, &nr);
  double *c = lfd_tovector(L, 2, &nc);
  if (nr != nc)
    return luaL_error(L, "chord: r and c have %I and %I values, expected equal lengths",
                      (lua_Integer)nr, (lua_Integer)nc);
  double cb, r1, r2, r3;
  flapdyn_err err;
  int st = flapdyn_insect_chord_moments(nr, r, c, &cb, &r1, &r2, &r3, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, cb);
  lua_pushnumber(L, r1);
  lua_pushnumber(L, r2);
  lua_pushnumber(L, r3);
  return 4;
}

void lflapdyn_open_insect(lua_State *L) {
  static const luaL_Reg meta[] = {
    {"__gc", l_close}, {"__close", l_close}, {"__tostring", l_tostring}, {NULL, NULL}};
  static const luaL_Reg meth[] = {{"close", l_close}, {NULL, NULL}};
  luaL_newmetatable(L, LFD_INSECT_MT);
  luaL_setfuncs(L, meta, 0);
  luaL_newlib(L, meth);
  lua_setfield(L, -2, "__index");
  lua_pop(L, 1);
  static const luaL_Reg bmeta[] = {
    {"__gc", bem_close}, {"__close", bem_close}, {"__tostring", bem_tostring}, {NULL, NULL}};
  static const luaL_Reg bmeth[] = {{"close", bem_close}, {NULL, NULL}};
  luaL_newmetatable(L, LFD_BEM_MT);
  luaL_setfuncs(L, bmeta, 0);
  luaL_newlib(L, bmeth);
  lua_setfield(L, -2, "__index");
  lua_pop(L, 1);
  static const luaL_Reg fns[] = {
    {"_insect_new", l_new},       {"_insect_closed", l_isclosed}, {"_insect_bem", l_getbem}, {"_insect_numbers", l_numbers},
    {"_insect_derivs", l_derivs}, {"_stroke_factors", l_factors}, {"_aero_eval", l_aero},
    {"_bem_loads", l_bem},        {"_bem_jacobian", l_jac},       {"_bem_trim", l_trim},
    {"_derivatives_batch", l_batch}, {"_beta_chord", l_beta},
    {"_body_mass", l_body_mass},  {"_chord_moments", l_chord},    {NULL, NULL}};
  luaL_setfuncs(L, fns, 0);
}
