/*
 * lflapdyn_sim.c -- Lua binding of the simulation engine: ODE integration,
 * matrix exponential and exact LTI responses, 3-DOF and 6-DOF rotation
 * models (userdata built once), their runs and batches.  The public API is built on these in lua/flapdyn/response.lua,
 * rotation.lua, rotation6.lua, delay.lua and floquet.lua.
 *
 * Lua callbacks (an ODE right-hand side, a feedback law) run through
 * lua_pcall in a trampoline; a failure is kept in the registry, the engine
 * gets FLAPDYN_EBADFUNC and returns, and only then is the error rethrown
 * with its original message.  A callback may not start another simulation
 * (re-entry guard).
 */
#include "lflapdyn_aux.h"
#include "lflapdyn_insect.h"

#include <math.h>
#include <string.h>

#include "flapdyn_delay.h"
#include "flapdyn_expm.h"
#include "flapdyn_floquet.h"
#include "flapdyn_lsim.h"
#include "flapdyn_lockstep.h"
#include "flapdyn_ode.h"
#include "flapdyn_par.h"
#include "flapdyn_rng.h"
#include "flapdyn_rot3.h"
#include "flapdyn_rot6.h"
#include "flapdyn_wingbeat.h"

#define BUSY_KEY "flapdyn.sim.busy"

/* ------------------------------------------------------------ helpers */

static void guard_enter(lua_State *L, const char *fname) {
  lua_getfield(L, LUA_REGISTRYINDEX, BUSY_KEY);
  int busy = lua_toboolean(L, -1);
  lua_pop(L, 1);
  if (busy)
    luaL_error(L, "%s: called from inside a callback of a running simulation "
                  "(re-entry is not supported)", fname);
  lua_pushboolean(L, 1);
  lua_setfield(L, LUA_REGISTRYINDEX, BUSY_KEY);
}

static void guard_leave(lua_State *L) {
  lua_pushnil(L);
  lua_setfield(L, LUA_REGISTRYINDEX, BUSY_KEY);
}

typedef struct cb {
  lua_State *L;
  int fn;       /* stack index of the Lua function */
  int errref;   /* LUA_NOREF or a registry ref of the error object */
  size_t nout;  /* expected result length */
  const char *what;
} cb;

static void cb_init(cb *c, lua_State *L, int fn, size_t nout, const char *what) {
  c->L = L;
  c->fn = fn;
  c->errref = LUA_NOREF;
  c->nout = nout;
  c->what = what;
}

/* Keep the error object on top of the stack; pops it. */
static int cb_keep_error(cb *c) {
  if (c->errref == LUA_NOREF) c->errref = luaL_ref(c->L, LUA_REGISTRYINDEX);
  else lua_pop(c->L, 1);
  return FLAPDYN_EBADFUNC;
}

static int cb_fail(cb *c, const char *fmt, double t, const char *detail) {
  lua_pushfstring(c->L, fmt, c->what, t, detail);
  return cb_keep_error(c);
}

/* Read the callback's result at idx into out[nout] (table, Matrix vector, or
   nout numbers starting at idx). */
static int cb_read(cb *c, int idx, int nres, double t, double *out) {
  lua_State *L = c->L;
  if (lua_type(L, idx) == LUA_TNUMBER) {
    if ((size_t)nres < c->nout)
      return cb_fail(c, "%s returned too few numbers at t = %f s (%s)", t, "expected a table");
    for (size_t i = 0; i < c->nout; i++) {
      int isnum;
      out[i] = lua_tonumberx(L, idx + (int)i, &isnum);
      if (!isnum) return cb_fail(c, "%s returned a non-number at t = %f s (%s)", t, "");
    }
  } else if (lua_istable(L, idx)) {
    if ((size_t)luaL_len(L, idx) != c->nout) {
      lua_pushfstring(L, "%s returned a table of %I numbers at t = %f s, expected %I", c->what,
                      (lua_Integer)luaL_len(L, idx), t, (lua_Integer)c->nout);
      return cb_keep_error(c);
    }
    for (size_t i = 0; i < c->nout; i++) {
      int isnum;
      lua_geti(L, idx, (lua_Integer)i + 1);
      out[i] = lua_tonumberx(L, -1, &isnum);
      lua_pop(L, 1);
      if (!isnum) {
        lua_pushfstring(L, "%s returned a table whose element %I is not a number (t = %f s)",
                        c->what, (lua_Integer)i + 1, t);
        return cb_keep_error(c);
      }
    }
  } else {
    lfd_matrix *m = lfd_testmatrix(L, idx);
    if (m == NULL || m->rows * m->cols != c->nout || (m->rows != 1 && m->cols != 1)) {
      lua_pushfstring(L, "%s returned a %s at t = %f s, expected a table of %I numbers", c->what,
                      luaL_typename(L, idx), t, (lua_Integer)c->nout);
      return cb_keep_error(c);
    }
    memcpy(out, m->d, sizeof(double) * c->nout);
  }
  for (size_t i = 0; i < c->nout; i++)
    if (!isfinite(out[i])) {
      lua_pushfstring(L, "%s returned a non-finite value (element %I = %f) at t = %f s", c->what,
                      (lua_Integer)i + 1, out[i], t);
      return cb_keep_error(c);
    }
  return FLAPDYN_OK;
}

static int cb_call(cb *c, double t, const double *x, size_t nx, double *out) {
  if (c->errref != LUA_NOREF) return FLAPDYN_EBADFUNC;
  lua_State *L = c->L;
  if (!lua_checkstack(L, 8)) return FLAPDYN_ENOMEM;
  int top = lua_gettop(L);
  lua_pushvalue(L, c->fn);
  lua_pushnumber(L, t);
  lfd_pushvector(L, x, nx);
  int st = lua_pcall(L, 2, LUA_MULTRET, 0);
  if (st != LUA_OK) return cb_keep_error(c);
  int nres = lua_gettop(L) - top;
  if (nres < 1) {
    lua_settop(L, top);
    lua_pushfstring(L, "%s returned nothing at t = %f s, expected a table of %I numbers",
                    c->what, t, (lua_Integer)c->nout);
    return cb_keep_error(c);
  }
  st = cb_read(c, top + 1, nres, t, out);
  lua_settop(L, top);
  return st;
}

/* After the engine returned: rethrow a callback error if there is one. */
static void cb_rethrow(cb *c) {
  if (c->errref == LUA_NOREF) return;
  lua_rawgeti(c->L, LUA_REGISTRYINDEX, c->errref);
  luaL_unref(c->L, LUA_REGISTRYINDEX, c->errref);
  c->errref = LUA_NOREF;
  lua_error(c->L);
}

/* Integrator options from the table at idx (may be absent). */
static void check_opts(lua_State *L, int idx, flapdyn_ode_opts *o) {
  flapdyn_ode_defaults(o);
  if (lua_isnoneornil(L, idx)) return;
  luaL_checktype(L, idx, LUA_TTABLE);
  if (lua_getfield(L, idx, "method") != LUA_TNIL) {
    const char *s = lua_tostring(L, -1);
    int k = s ? flapdyn_ode_method(s) : -1;
    if (k < 0)
      luaL_error(L, "method is %s, expected one of 'rk8pd', 'rkf45', 'rkck', 'rk4', 'dop853'",
                 s ? lua_pushfstring(L, "'%s'", s) : luaL_typename(L, -1));
    o->method = k;
  }
  lua_pop(L, 1);
  o->atol = lfd_optfield(L, idx, "atol", o->atol);
  o->rtol = lfd_optfield(L, idx, "rtol", o->rtol);
  o->h = lfd_optfield(L, idx, "h", 0);
  o->hmax = lfd_optfield(L, idx, "hmax", 0);
  double ms = lfd_optfield(L, idx, "max_steps", 0);
  if (ms < 0 || ms > 1e12) luaL_error(L, "field 'max_steps' is %f, expected 0..1e12", ms);
  o->max_steps = (size_t)ms;
  if (o->atol < 0) luaL_error(L, "field 'atol' is %f, expected a number >= 0", o->atol);
  if (o->rtol < 0) luaL_error(L, "field 'rtol' is %f, expected a number >= 0", o->rtol);
  if (o->h < 0) luaL_error(L, "field 'h' is %f, expected a step > 0 s", o->h);
  if (o->hmax < 0) luaL_error(L, "field 'hmax' is %f, expected a step > 0 s", o->hmax);
}

static void push_stats(lua_State *L, const flapdyn_ode_stats *s) {
  lua_createtable(L, 0, 4);
  lua_pushinteger(L, (lua_Integer)s->events);
  lua_setfield(L, -2, "events");
  lua_pushinteger(L, (lua_Integer)s->steps);
  lua_setfield(L, -2, "steps");
  lua_pushinteger(L, (lua_Integer)s->failed);
  lua_setfield(L, -2, "rejected");
  lua_pushnumber(L, s->t);
  lua_setfield(L, -2, "t");
}

/* ------------------------------------------------------------ expm, lsim */

static int l_expm(lua_State *L) {
  lua_settop(L, 1); /* fixed arity: converted tables are pushed above */
  lfd_matrix *a = lfd_tomatrix(L, 1, 0);
  if (a->rows != a->cols)
    return luaL_error(L, "bad argument #1 to 'expm' (square matrix expected, got %I x %I)",
                      (lua_Integer)a->rows, (lua_Integer)a->cols);
  if (a->rows > FLAPDYN_EXPM_MAXN)
    return luaL_error(L, "bad argument #1 to 'expm' (order %I exceeds %d)", (lua_Integer)a->rows,
                      FLAPDYN_EXPM_MAXN);
  lfd_matrix *e = lfd_newmatrix(L, a->rows, a->cols);
  flapdyn_err err;
  int st = flapdyn_expm(a->rows, a->d, e->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* _lsim(A, B|nil, x0|nil, times, U|nil, foh) -> X (nt x n) */
static int l_lsim(lua_State *L) {
  lua_settop(L, 6); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_tomatrix(L, 1, 0);
  if (A->rows != A->cols)
    return luaL_error(L, "A is %I x %I, expected a square matrix", (lua_Integer)A->rows,
                      (lua_Integer)A->cols);
  size_t n = A->rows, m = 0;
  lfd_matrix *B = NULL, *U = NULL;
  if (!lua_isnoneornil(L, 2)) {
    B = lfd_tomatrix(L, 2, 0);
    if (B->rows != n)
      return luaL_error(L, "B has %I rows, expected %I", (lua_Integer)B->rows, (lua_Integer)n);
    m = B->cols;
  }
  double *x0 = NULL;
  if (!lua_isnoneornil(L, 3)) {
    size_t nx;
    x0 = lfd_tovector(L, 3, &nx);
    if (nx != n)
      return luaL_error(L, "x0 has %I elements, expected %I (the states)", (lua_Integer)nx,
                        (lua_Integer)n);
  }
  size_t nt;
  double *t = lfd_tovector(L, 4, &nt);
  if (!lua_isnoneornil(L, 5)) {
    U = lfd_tomatrix(L, 5, 0);
    if (B == NULL) return luaL_error(L, "an input u needs B");
    if (U->rows != nt || U->cols != m)
      return luaL_error(L, "u is %I x %I, expected %I x %I (times x inputs)",
                        (lua_Integer)U->rows, (lua_Integer)U->cols, (lua_Integer)nt,
                        (lua_Integer)m);
  }
  int foh = lua_toboolean(L, 6);
  lfd_matrix *X = lfd_newmatrix(L, nt, n);
  flapdyn_err err;
  int st = flapdyn_lsim(n, U ? m : 0, A->d, B ? B->d : NULL, x0, nt, t, U ? U->d : NULL, foh,
                        X->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

static int l_horizon(lua_State *L) {
  lua_settop(L, 1); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_tomatrix(L, 1, 0);
  if (A->rows != A->cols) return luaL_error(L, "A must be square");
  double T;
  flapdyn_err err;
  int st = flapdyn_lsim_horizon(A->rows, A->d, &T, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, T);
  return 1;
}

/* ------------------------------------------------------------ general ODE */

typedef struct ode_ctx {
  cb c;
  size_t n;
} ode_ctx;

static int ode_tramp(double t, const double *y, double *dydt, void *vctx) {
  ode_ctx *o = vctx;
  return cb_call(&o->c, t, y, o->n, dydt);
}

/* _ode(f, x0, times, opts) -> Y (nt x n), stats */
static int l_ode(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  luaL_checktype(L, 1, LUA_TFUNCTION);
  size_t n, nt;
  double *x0 = lfd_tovector(L, 2, &n);
  double *t = lfd_tovector(L, 3, &nt);
  flapdyn_ode_opts o;
  check_opts(L, 4, &o);
  lfd_matrix *Y = lfd_newmatrix(L, nt, n);
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  ode_ctx ctx;
  ctx.n = n;
  cb_init(&ctx.c, L, 1, n, "the right-hand side f(t, x)");
  flapdyn_ode_stats stats;
  guard_enter(L, "ode");
  lfd_progress_init(L, &prog, &pc, "ode");
  int st = flapdyn_ode_solve(n, ode_tramp, &ctx, x0, nt, t, Y->d, &o, &stats, &prog, &err);
  lfd_progress_done(&prog);
  guard_leave(L);
  cb_rethrow(&ctx.c);
  if (st) return lfd_error(L, st, &err);
  push_stats(L, &stats);
  return 2;
}

/* ------------------------------------------------------------ 3-DOF */

static void getmat(lua_State *L, int idx, const char *field, size_t r, size_t c, double *out,
                   int required) {
  if (lua_getfield(L, idx, field) == LUA_TNIL) {
    lua_pop(L, 1);
    if (required) luaL_error(L, "model field '%s' is missing, expected a %I x %I matrix", field,
                             (lua_Integer)r, (lua_Integer)c);
    return;
  }
  int top = lua_gettop(L);
  if (c == 1) { /* a vector: flat table or n x 1 / 1 x n Matrix */
    size_t nv;
    double *v = lfd_tovector(L, top, &nv);
    if (nv != r)
      luaL_error(L, "model field '%s' has %I elements, expected %I", field, (lua_Integer)nv,
                 (lua_Integer)r);
    memcpy(out, v, sizeof(double) * r);
    lua_settop(L, top - 1);
    return;
  }
  lfd_matrix *m = lfd_tomatrix(L, top, 0);
  if (m->rows * m->cols == r * c && (m->rows == r || c == 1 || r == 1))
    memcpy(out, m->d, sizeof(double) * r * c);
  else
    luaL_error(L, "model field '%s' is %I x %I, expected %I x %I", field, (lua_Integer)m->rows,
               (lua_Integer)m->cols, (lua_Integer)r, (lua_Integer)c);
  lua_settop(L, top - 1);
}

/* vector of 3 that may hold +-inf (saturation limits) */
static void getlim(lua_State *L, int idx, const char *field, double *out) {
  if (lua_getfield(L, idx, field) == LUA_TNIL) {
    lua_pop(L, 1);
    return;
  }
  if (!lua_istable(L, -1) || luaL_len(L, -1) != 3)
    luaL_error(L, "model field '%s' is a %s, expected a table of 3 numbers", field,
               luaL_typename(L, -1));
  for (int i = 0; i < 3; i++) {
    int isnum;
    lua_geti(L, -1, i + 1);
    double x = lua_tonumberx(L, -1, &isnum);
    if (!isnum || isnan(x))
      luaL_error(L, "model field '%s'[%d] is %s, expected a number", field, i + 1,
                 luaL_typename(L, -1));
    out[i] = x;
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

typedef struct law_ctx {
  cb c;
} law_ctx;

static int law_tramp(double t, const double *x, double *c, void *vctx) {
  law_ctx *l = vctx;
  return cb_call(&l->c, t, x, 6, c);
}

/* The control of a 3- or 6-DOF model table at idx: gain K (3 x nx, optional),
   bias c0, saturation limits cmin/cmax. */
static void check_control(lua_State *L, int idx, size_t nx, double *K, int *has_K, double *c0,
                          double *cmin, double *cmax) {
  if (lua_getfield(L, idx, "K") != LUA_TNIL) {
    lua_pop(L, 1);
    getmat(L, idx, "K", 3, nx, K, 1);
    *has_K = 1;
  } else lua_pop(L, 1);
  getmat(L, idx, "c0", 3, 1, c0, 0);
  getlim(L, idx, "cmin", cmin);
  getlim(L, idx, "cmax", cmax);
}

/* Parse the model table at idx into m; a law function is pushed/kept at a
   known stack index (*lawidx, 0 if none). */
static void check_rot3(lua_State *L, int idx, flapdyn_rot3 *m, law_ctx *lc) {
  luaL_checktype(L, idx, LUA_TTABLE);
  flapdyn_rot3_init(m);
  getmat(L, idx, "I", 3, 3, m->I, 1);
  getmat(L, idx, "D", 3, 3, m->D, 1);
  getmat(L, idx, "G", 3, 3, m->G, 0);
  check_control(L, idx, 6, m->K, &m->has_K, m->c0, m->cmin, m->cmax);
  getmat(L, idx, "torque", 3, 1, m->torque, 0);
  m->delay = lfd_optfield(L, idx, "delay", 0);
  m->t_on = lfd_optfield(L, idx, "t_on", 0);
  m->t_off = lfd_optfield(L, idx, "t_off", 0);
  if (lua_getfield(L, idx, "form") != LUA_TNIL) {
    const char *s = lua_tostring(L, -1);
    int k = -1;
    for (int i = 0; s && flapdyn_rot_form_names[i]; i++)
      if (strcmp(s, flapdyn_rot_form_names[i]) == 0) k = i;
    if (k < 0)
      luaL_error(L, "formulation is %s, expected 'euler', 'quaternion' or 'linear'",
                 s ? lua_pushfstring(L, "'%s'", s) : luaL_typename(L, -1));
    m->form = k;
  }
  lua_pop(L, 1);
  if (lua_getfield(L, idx, "history") != LUA_TNIL) {
    const char *s = lua_tostring(L, -1);
    if (s && strcmp(s, "initial") == 0) m->hist_initial = 1;
    else if (!(s && strcmp(s, "zero") == 0))
      luaL_error(L, "history is %s, expected 'zero' or 'initial'",
                 s ? lua_pushfstring(L, "'%s'", s) : luaL_typename(L, -1));
  }
  lua_pop(L, 1);
  lc->c.errref = LUA_NOREF;
  if (lua_getfield(L, idx, "law") == LUA_TFUNCTION) {
    cb_init(&lc->c, L, lua_gettop(L), 3, "the feedback law(t, x)");
    m->law = law_tramp;
    m->law_ctx = lc;
  } else if (!lua_isnil(L, -1)) {
    luaL_error(L, "model field 'law' is a %s, expected a function(t, x)", luaL_typename(L, -1));
  } else lua_pop(L, 1);
  flapdyn_err err;
  int st = flapdyn_rot3_check(m, &err);
  if (st) lfd_error(L, st, &err);
}

/* ------------------------------------------------------------ model objects

   A 3-DOF or 6-DOF model is built and checked once, from the model table of
   lua/flapdyn/rotation.lua or rotation6.lua, into a userdata
   (flapdyn.Rot3Model, flapdyn.Rot6Model; luaL_checkudata, __gc/__close as
   liolib's files): _rot3_model(table), _rot6_model(table).  Every run entry
   takes it (a table is still accepted and built for that call).  User value
   1 keeps what the model points to: the feedback law function (3-DOF) or the
   insect's BladeElementModel (6-DOF with blade-element loads). */
#define LFD_ROT3_MT "flapdyn.Rot3Model"
#define LFD_ROT6_MT "flapdyn.Rot6Model"

typedef struct lfd_rot3 {
  int closed;
  flapdyn_rot3 m; /* law_ctx is set per call */
} lfd_rot3;

typedef struct lfd_rot6 {
  int closed;
  flapdyn_rot6 m; /* loads_ctx: the BladeElementModel in user value 1 */
} lfd_rot6;

/* the closed flag of the Rot3Model or Rot6Model at idx (raises for anything else) */
static int *rot_checkany(lua_State *L, int idx, const char **name) {
  int *closed = luaL_testudata(L, idx, LFD_ROT3_MT);
  *name = "Rot3Model";
  if (!closed) {
    closed = luaL_testudata(L, idx, LFD_ROT6_MT);
    *name = "Rot6Model";
  }
  if (!closed) luaL_typeerror(L, idx, "flapdyn.Rot3Model or flapdyn.Rot6Model");
  return closed;
}

/* The Rot3Model or Rot6Model (metatable mt) at the absolute index idx, or
   a table built into one by `build` in its place; raises if it was closed.
   The closed flag is the first member of both (as rot_checkany reads it). */
static void *rot_for_call(lua_State *L, int idx, lua_CFunction build, const char *mt) {
  if (lua_istable(L, idx)) {
    lua_pushcfunction(L, build);
    lua_pushvalue(L, idx);
    lua_call(L, 1, 1);
    lua_replace(L, idx);
  }
  int *closed = luaL_checkudata(L, idx, mt);
  if (*closed) luaL_error(L, "attempt to use a closed rotation model");
  return closed;
}

/* A new Rot3Model or Rot6Model userdata of size bytes (metatable mt) at
   index 2, for the table at 1: zeroed, and closed until it is complete. */
static void *rot_new(lua_State *L, size_t size, const char *mt) {
  luaL_checktype(L, 1, LUA_TTABLE);
  lua_settop(L, 1);
  int *closed = lua_newuserdatauv(L, size, 1);
  memset(closed, 0, size);
  *closed = 1;
  luaL_setmetatable(L, mt);
  return closed;
}

static int rot_close(lua_State *L) {
  const char *name;
  int *closed = rot_checkany(L, 1, &name);
  *closed = 1;
  lua_pushnil(L);
  lua_setiuservalue(L, 1, 1);
  return 0;
}

static int rot_tostring(lua_State *L) {
  const char *name;
  int *closed = rot_checkany(L, 1, &name);
  if (*closed) lua_pushfstring(L, "%s (closed)", name);
  else lua_pushfstring(L, "%s (%p)", name, (void *)closed);
  return 1;
}

/* _rot3_model(table) -> Rot3Model */
static int l_rot3_model(lua_State *L) {
  lfd_rot3 *u = rot_new(L, sizeof *u, LFD_ROT3_MT); /* 2 */
  law_ctx lc;
  check_rot3(L, 1, &u->m, &lc); /* pushes the law function, if any */
  if (u->m.law) lua_setiuservalue(L, 2, 1);
  u->m.law_ctx = NULL;
  u->closed = 0;
  lua_settop(L, 2);
  return 1;
}

/* The model at idx (a Rot3Model, or a table built into one in its place)
   copied into *m for one call; its law function, if any, is pushed and
   bound to lc. */
static void rot3_for_call(lua_State *L, int idx, flapdyn_rot3 *m, law_ctx *lc) {
  idx = lua_absindex(L, idx);
  lfd_rot3 *u = rot_for_call(L, idx, l_rot3_model, LFD_ROT3_MT);
  *m = u->m;
  lc->c.errref = LUA_NOREF;
  if (m->law) {
    lua_getiuservalue(L, idx, 1);
    cb_init(&lc->c, L, lua_gettop(L), 3, "the feedback law(t, x)");
    m->law_ctx = lc;
  }
}

/* _rot3(model, x0, times, opts) -> X (nt x 6), C (nt x 3), stats */
static int l_rot3(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  flapdyn_rot3 m;
  law_ctx lc;
  size_t n, nt;
  double *x0 = lfd_tovector(L, 2, &n);
  if (n != 6) return luaL_error(L, "x0 has %I elements, expected 6 (p, q, r, phi, theta, psi)",
                                (lua_Integer)n);
  double *t = lfd_tovector(L, 3, &nt);
  flapdyn_ode_opts o;
  check_opts(L, 4, &o);
  rot3_for_call(L, 1, &m, &lc); /* may push the law function: keep it last */
  lfd_matrix *X = lfd_newmatrix(L, nt, 6);
  lfd_matrix *C = lfd_newmatrix(L, nt, 3);
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  flapdyn_ode_stats stats;
  guard_enter(L, "simulate");
  lfd_progress_init(L, &prog, &pc, "simulate");
  int st = flapdyn_rot3_simulate(&m, x0, nt, t, &o, X->d, C->d, &stats, &prog, &err);
  lfd_progress_done(&prog);
  guard_leave(L);
  if (m.law) cb_rethrow(&lc.c);
  if (st) return lfd_error(L, st, &err);
  push_stats(L, &stats);
  return 3;
}

/* Arguments shared by the batch entries: (model, X0 (N x 6), t0, t1, opts,
   threads, settle_frac); pushes the four outputs Xf (N x 6), peak (N x 3),
   settle (N x 1), steps (N x 1). */
typedef struct batch_args {
  flapdyn_rot3 m;
  law_ctx lc;
  lfd_matrix *X0, *Xf, *pk, *se, *ns;
  double t0, t1, frac;
  flapdyn_ode_opts o;
  int nth;
} batch_args;

static void check_batch_args(lua_State *L, batch_args *a) {
  a->X0 = lfd_tomatrix(L, 2, 0);
  if (a->X0->cols != 6)
    luaL_error(L, "initial states are %I x %I, expected N x 6 (p, q, r, phi, theta, psi)",
               (lua_Integer)a->X0->rows, (lua_Integer)a->X0->cols);
  a->t0 = luaL_checknumber(L, 3);
  a->t1 = luaL_checknumber(L, 4);
  check_opts(L, 5, &a->o);
  a->nth = lfd_optthreads(L, 6);
  a->frac = luaL_optnumber(L, 7, 0.02);
  rot3_for_call(L, 1, &a->m, &a->lc);
  if (a->m.law)
    luaL_error(L, "a batch runs in C threads and cannot call a feedback function; give a gain "
                  "matrix K");
  size_t N = a->X0->rows;
  /* written in full by either batch (NaN rows for runs failed with keep_going) */
  a->Xf = lfd_newmatrix_uninit(L, N, 6);
  a->pk = lfd_newmatrix_uninit(L, N, 3);
  a->se = lfd_newmatrix_uninit(L, N, 1);
  a->ns = lfd_newmatrix_uninit(L, N, 1);
}

/* the failed items of a batch {{index =, [t =,] error =}, ...} */
static void push_failed(lua_State *L, size_t N, const int *rst, const double *tf, size_t nfailed,
                        int keep_going) {
  lua_createtable(L, nfailed < 1000000 ? (int)nfailed : 0, 0);
  for (size_t i = 0, k = 0; keep_going && i < N && k < nfailed; i++)
    if (rst[i] != FLAPDYN_OK) {
      lua_createtable(L, 0, 3);
      lua_pushinteger(L, (lua_Integer)i + 1);
      lua_setfield(L, -2, "index");
      if (isfinite(tf[i])) {
        lua_pushnumber(L, tf[i]);
        lua_setfield(L, -2, "t");
        lua_pushfstring(L, "%s at t = %f s",
                        rst[i] == FLAPDYN_ENONFINITE ? "the state became non-finite or too large"
                                                     : flapdyn_strerror(rst[i]),
                        tf[i]);
      } else lua_pushstring(L, flapdyn_strerror(rst[i]));
      lua_setfield(L, -2, "error");
      lua_rawseti(L, -2, (lua_Integer)++k);
    }
}

/* _rot3_batch(model, X0 (N x 6), t0, t1, opts, threads, settle_frac, keep_going)
   -> Xf (N x 6), peak (N x 3), settle (N x 1), steps (N x 1), failed
   (keep_going: the failed runs {{index =, t =, error =}, ...}, their rows NaN) */
static int l_rot3_batch(lua_State *L) {
  lua_settop(L, 8); /* fixed arity: converted tables are pushed above */
  int keep_going = lua_toboolean(L, 8);
  batch_args a;
  check_batch_args(L, &a);
  size_t N = a.X0->rows;
  int *rst = lua_newuserdatauv(L, N * sizeof(int), 0); /* per-run status */
  double *tf = lfd_newbuf(L, N);                        /* failure times */
  flapdyn_batch_fail fail = {keep_going, rst, tf, 0};
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  lfd_progress_init(L, &prog, &pc, "batch");
  flapdyn_rot3_batch_spec bs = {&a.m, N, a.X0->d, a.t0, a.t1, &a.o, a.nth, a.frac,
                                a.Xf->d, a.pk->d, a.se->d, a.ns->d, &fail};
  int st = flapdyn_rot3_batch(&bs, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  push_failed(L, N, rst, tf, fail.nfailed, keep_going);
  lua_remove(L, -2); /* tf */
  lua_remove(L, -2); /* rst */
  return 5;
}

/* _rot3_lockstep(model, X0 (N x 6), t0, t1, opts, threads, settle_frac)
   -> as _rot3_batch (without failed), by the lockstep DOP853 groups
   (flapdyn_lockstep.h); opts: rtol, atol only (no method) */
static int l_rot3_lockstep(lua_State *L) {
  lua_settop(L, 7); /* fixed arity: converted tables are pushed above */
  batch_args a;
  check_batch_args(L, &a);
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  lfd_progress_init(L, &prog, &pc, "batch");
  flapdyn_rot3_batch_spec bs = {&a.m, a.X0->rows, a.X0->d, a.t0, a.t1, &a.o, a.nth, a.frac,
                                a.Xf->d, a.pk->d, a.se->d, a.ns->d, NULL};
  int st = flapdyn_rot3_lockstep(&bs, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  return 4;
}

/* _uniform(seed, n, lo, hi) -> Matrix n x 1 */
static int l_uniform(lua_State *L) {
  lua_Integer seed = luaL_checkinteger(L, 1), n = luaL_checkinteger(L, 2);
  luaL_argcheck(L, seed >= 0, 1, "seed must be >= 0");
  luaL_argcheck(L, n >= 1 && n <= 10000000, 2, "count out of range 1..10000000");
  double lo = luaL_checknumber(L, 3), hi = luaL_checknumber(L, 4);
  lfd_matrix *m = lfd_newmatrix(L, (size_t)n, 1);
  flapdyn_err err;
  int st = flapdyn_rng_uniform((unsigned long)seed, (size_t)n, lo, hi, m->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* ------------------------------------------------------------ delay */

/* A0, A1 of dx/dt = A0 x(t) + A1 x(t - tau): square, one size. */
static void check_delay_pair(lua_State *L, const lfd_matrix *A0, const lfd_matrix *A1) {
  if (A0->rows != A0->cols || A1->rows != A0->rows || A1->cols != A0->cols)
    luaL_error(L, "A0 is %I x %I and A1 %I x %I, expected square matrices of one size",
               (lua_Integer)A0->rows, (lua_Integer)A0->cols, (lua_Integer)A1->rows,
               (lua_Integer)A1->cols);
}

/* _delay_roots(A0, A1, tau, N, k) -> values (table of complex, rightmost first) */
static int l_delay_roots(lua_State *L) {
  lua_settop(L, 5); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A0 = lfd_tomatrix(L, 1, 0);
  lfd_matrix *A1 = lfd_tomatrix(L, 2, 0);
  double tau = luaL_checknumber(L, 3);
  lua_Integer N = luaL_optinteger(L, 4, 0);
  lua_Integer k = luaL_optinteger(L, 5, 10);
  check_delay_pair(L, A0, A1);
  luaL_argcheck(L, N >= 0 && N <= 200, 4, "collocation degree out of range 0..200");
  luaL_argcheck(L, k >= 1 && k <= 100000, 5, "root count out of range");
  size_t n = A0->rows, M = n * ((size_t)(N ? N : FLAPDYN_DELAY_DEFAULT_N) + 1);
  if ((size_t)k > M) k = (lua_Integer)M;
  double *w = lfd_newbuf(L, 2 * M);
  flapdyn_err err;
  size_t got = 0;
  int st = flapdyn_delay_roots(n, A0->d, A1->d, tau, (size_t)N, (size_t)k, w, w + M, &got, &err);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, (int)got, 0);
  for (size_t i = 0; i < got; i++) {
    lfd_pushcomplex(L, w[i], w[M + i]);
    lua_rawseti(L, -2, (lua_Integer)i + 1);
  }
  return 1;
}

/* _delay_margin(A0, A1, tau_max, N) -> tau_crit (inf if stable up to tau_max), omega */
static int l_delay_margin(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A0 = lfd_tomatrix(L, 1, 0);
  lfd_matrix *A1 = lfd_tomatrix(L, 2, 0);
  double tmax = luaL_checknumber(L, 3);
  lua_Integer N = luaL_optinteger(L, 4, 0);
  check_delay_pair(L, A0, A1);
  luaL_argcheck(L, N >= 0 && N <= 200, 4, "collocation degree out of range 0..200");
  double tc, om;
  flapdyn_err err;
  int st = flapdyn_delay_margin(A0->rows, A0->d, A1->d, tmax, (size_t)N, &tc, &om, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushnumber(L, tc);
  lua_pushnumber(L, om);
  return 2;
}

/* ------------------------------------------------------------ Floquet */

/* _monodromy(f, n, T, opts) -> Matrix n x n : columns = solutions of the
   linear periodic system x' = A(t) x from unit vectors; f(t) returns A(t)
   as a Matrix or a table of rows. */
typedef struct floq_ctx {
  lua_State *L;
  cb c;
  size_t n;
} floq_ctx;

static int floq_A(double t, double *A, void *vctx) {
  floq_ctx *f = vctx;
  return cb_call(&f->c, t, NULL, 0, A);
}

static int l_monodromy(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  luaL_checktype(L, 1, LUA_TFUNCTION);
  lua_Integer n = luaL_checkinteger(L, 2);
  luaL_argcheck(L, n >= 1 && n <= 64, 2, "order out of range 1..64");
  double T = luaL_checknumber(L, 3);
  flapdyn_ode_opts o;
  check_opts(L, 4, &o);
  lfd_matrix *Mo = lfd_newmatrix(L, (size_t)n, (size_t)n);
  floq_ctx ctx;
  ctx.L = L;
  ctx.n = (size_t)n;
  cb_init(&ctx.c, L, 1, (size_t)(n * n), "A(t)");
  flapdyn_err err;
  guard_enter(L, "monodromy");
  int st = flapdyn_monodromy_lin((size_t)n, floq_A, &ctx, T, &o, Mo->d, &err);
  guard_leave(L);
  cb_rethrow(&ctx.c);
  if (st) return lfd_error(L, st, &err);
  return 1;
}


/* ------------------------------------------------------------ 6 DOF, wingbeat */


static const char *const loads_names[] = {"derivatives", "wingbeat", "bem_average", NULL};

/* blade-element loads on m: wingbeat-resolved (with their switches, for
   dop853's event location) or stroke-averaged */
static void bem_loads(flapdyn_rot6 *m, int resolved) {
  m->loads = resolved ? flapdyn_bem_loads_force : flapdyn_bem_loads_average;
  m->nmodes = resolved ? FLAPDYN_BEM_NMODES : 0;
  m->switches = resolved ? flapdyn_bem_switches : NULL;
  m->modal_loads = resolved ? flapdyn_bem_loads_frozen : NULL;
}

static void check_rot6(lua_State *L, int idx, flapdyn_rot6 *m) {
  luaL_checktype(L, idx, LUA_TTABLE);
  flapdyn_rot6_init(m);
  m->mass = lfd_checkfield(L, idx, "mass");
  m->g = lfd_checkfield(L, idx, "g");
  getmat(L, idx, "I", 3, 3, m->I, 1);
  getmat(L, idx, "F0", 6, 1, m->F0, 0);
  getmat(L, idx, "Dv", 6, 6, m->Dv, 0);
  getmat(L, idx, "Dc", 6, 3, m->Dc, 0);
  check_control(L, idx, 12, m->K, &m->has_K, m->c0, m->cmin, m->cmax);
  int kind = 0;
  if (lua_getfield(L, idx, "loads") != LUA_TNIL) {
    const char *s = lua_tostring(L, -1);
    kind = -1;
    for (int i = 0; s && loads_names[i]; i++)
      if (strcmp(s, loads_names[i]) == 0) kind = i;
    if (kind < 0)
      luaL_error(L, "loads is %s, expected 'derivatives', 'wingbeat' or 'bem_average'",
                 s ? lua_pushfstring(L, "'%s'", s) : luaL_typename(L, -1));
  }
  lua_pop(L, 1);
  if (kind > 0) {
    if (lua_getfield(L, idx, "insect") != LUA_TUSERDATA)
      luaL_error(L, "blade-element loads need the insect (model field 'insect', its engine object)");
    flapdyn_bem *b = lfd_newbem(L, -1); /* built once per insect (hinge offset xh included) */
    lua_remove(L, -2);                  /* the BladeElementModel stays on the stack */
    bem_loads(m, kind == 1);
    m->loads_ctx = b;
  }
  flapdyn_err err;
  int st = flapdyn_rot6_check(m, &err);
  if (st) lfd_error(L, st, &err);
}

/* _rot6_model(table) -> Rot6Model */
static int l_rot6_model(lua_State *L) {
  lfd_rot6 *u = rot_new(L, sizeof *u, LFD_ROT6_MT); /* 2 */
  check_rot6(L, 1, &u->m); /* pushes the BladeElementModel, if any */
  if (u->m.loads) lua_setiuservalue(L, 2, 1);
  u->closed = 0;
  lua_settop(L, 2);
  return 1;
}

/* The model at idx (a Rot6Model, or a table built into one in its place)
   copied into *m for one call; raises if it, or the insect whose
   blade-element model it uses, was closed. */
static void rot6_for_call(lua_State *L, int idx, flapdyn_rot6 *m) {
  idx = lua_absindex(L, idx);
  lfd_rot6 *u = rot_for_call(L, idx, l_rot6_model, LFD_ROT6_MT);
  *m = u->m;
  if (m->loads) {
    lua_getiuservalue(L, idx, 1);
    m->loads_ctx = lfd_checkbem(L, -1); /* the model at idx keeps it alive */
    lua_pop(L, 1);
  }
}

/* _rot6(model, x0, times, opts) -> X (nt x 12), C (nt x 3), stats */
static int l_rot6(lua_State *L) {
  lua_settop(L, 4);
  size_t n, nt;
  double *x0 = lfd_tovector(L, 2, &n);
  if (n != 12)
    return luaL_error(L, "x0 has %I elements, expected 12 (x, y, z, u, v, w, p, q, r, phi, "
                         "theta, psi)", (lua_Integer)n);
  double *t = lfd_tovector(L, 3, &nt);
  flapdyn_ode_opts o;
  check_opts(L, 4, &o);
  flapdyn_rot6 m;
  rot6_for_call(L, 1, &m);
  lfd_matrix *X = lfd_newmatrix(L, nt, 12);
  lfd_matrix *C = lfd_newmatrix(L, nt, 3);
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  flapdyn_ode_stats stats;
  lfd_progress_init(L, &prog, &pc, "simulate6");
  int st = flapdyn_rot6_simulate(&m, x0, nt, t, &o, X->d, C->d, &stats, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  push_stats(L, &stats);
  return 3;
}

/* the table of one Floquet result */
static void push_floquet(lua_State *L, const flapdyn_floquet_result *r, double n) {
  lua_createtable(L, 0, 6);
  lua_createtable(L, 8, 0);
  lua_createtable(L, 8, 0);
  lua_createtable(L, 8, 0);
  for (int i = 0; i < 8; i++) {
    lfd_pushcomplex(L, r->mu_re[i], r->mu_im[i]);
    lua_rawseti(L, -4, i + 1);
    lfd_pushcomplex(L, r->ex_re[i], r->ex_im[i]);
    lua_rawseti(L, -3, i + 1);
    lfd_pushcomplex(L, r->ev_re[i], r->ev_im[i]);
    lua_rawseti(L, -2, i + 1);
  }
  lua_setfield(L, -4, "averaged");
  lua_setfield(L, -3, "exponents");
  lua_setfield(L, -2, "multipliers");
  lfd_pushvector(L, r->orbit, 12);
  lua_setfield(L, -2, "orbit");
  lua_pushnumber(L, r->residual);
  lua_setfield(L, -2, "residual");
  lua_pushinteger(L, r->iterations);
  lua_setfield(L, -2, "iterations");
  lua_pushnumber(L, 1.0 / n);
  lua_setfield(L, -2, "T");
}

/* the resolved and averaged models of the Rot6Model at idx (blade-element
   loads, "wingbeat" or "bem_average"; a table is built in its place) */
static void floquet_models(lua_State *L, int idx, flapdyn_rot6 *mr, flapdyn_rot6 *ma) {
  rot6_for_call(L, idx, mr);
  if (!mr->loads)
    luaL_error(L, "the Floquet analysis needs a model with blade-element loads ('wingbeat')");
  bem_loads(mr, 1);
  *ma = *mr;
  bem_loads(ma, 0);
}

/* _wingbeat_floquet(model (with insect), opts) -> table */
static int l_wb_floquet(lua_State *L) {
  lua_settop(L, 2);
  flapdyn_ode_opts o;
  check_opts(L, 2, &o);
  flapdyn_rot6 mr, ma;
  floquet_models(L, 1, &mr, &ma);
  double n = ((const flapdyn_bem *)mr.loads_ctx)->ins.n;
  flapdyn_floquet_result r;
  flapdyn_err err;
  int st = flapdyn_wingbeat_floquet(&mr, &ma, 1.0 / n, &o, &r, &err);
  if (st) return lfd_error(L, st, &err);
  push_floquet(L, &r, n);
  return 1;
}

/* _wingbeat_floquet_batch({models}, opts, threads, keep_going) -> {tables (false if failed)}, failed */
static int l_wb_floquet_batch(lua_State *L) {
  lua_settop(L, 4);
  luaL_checktype(L, 1, LUA_TTABLE);
  flapdyn_ode_opts o;
  check_opts(L, 2, &o);
  int nth = lfd_optthreads(L, 3);
  int keep_going = lua_toboolean(L, 4);
  lua_Integer N = (lua_Integer)lua_rawlen(L, 1);
  if (N < 1 || N > 1000000) return luaL_error(L, "insect count is %I, expected 1..1e6", N);
  lua_newtable(L); /* 5: the models, kept alive while the batch runs */
  flapdyn_rot6 *mr = lua_newuserdatauv(L, sizeof(flapdyn_rot6) * (size_t)N, 0);   /* 6 */
  flapdyn_rot6 *ma = lua_newuserdatauv(L, sizeof(flapdyn_rot6) * (size_t)N, 0);   /* 7 */
  double *T = lfd_newbuf(L, (size_t)N);                                              /* 8 */
  flapdyn_floquet_result *res = lua_newuserdatauv(L, sizeof *res * (size_t)N, 0);    /* 9 */
  int *rst = lua_newuserdatauv(L, sizeof(int) * (size_t)N, 0);                       /* 10 */
  double *tf = lfd_newbuf(L, (size_t)N);                                             /* 11 */
  for (lua_Integer i = 0; i < N; i++) {
    lua_rawgeti(L, 1, i + 1);
    floquet_models(L, -1, &mr[i], &ma[i]);
    lua_rawseti(L, 5, i + 1); /* the model (built from a table: the one in its place) */
    T[i] = 1.0 / ((const flapdyn_bem *)mr[i].loads_ctx)->ins.n;
  }
  flapdyn_batch_fail fail = {keep_going, rst, tf, 0};
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  lfd_progress_init(L, &prog, &pc, "floquet_batch");
  int st = flapdyn_wingbeat_floquet_batch((size_t)N, mr, ma, T, &o, nth, res, &prog, &fail,
                                          &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, (int)N, 0);
  for (lua_Integer i = 0; i < N; i++) {
    if (keep_going && rst[i] != FLAPDYN_OK) lua_pushboolean(L, 0);
    else push_floquet(L, &res[i], 1.0 / T[i]);
    lua_rawseti(L, -2, i + 1);
  }
  push_failed(L, (size_t)N, rst, tf, fail.nfailed, keep_going);
  return 2;
}

/* _rot6_batch(model, X0 (N x 12), t0, t1, opts, threads, keep_going)
   -> Xf (N x 12), steps (N x 1), failed */
static int l_rot6_batch(lua_State *L) {
  lua_settop(L, 7);
  lfd_matrix *X0 = lfd_tomatrix(L, 2, 0);
  if (X0->cols != 12)
    return luaL_error(L, "initial states are %I x %I, expected N x 12 (x, y, z, u, v, w, p, q, "
                         "r, phi, theta, psi)", (lua_Integer)X0->rows, (lua_Integer)X0->cols);
  double t0 = luaL_checknumber(L, 3), t1 = luaL_checknumber(L, 4);
  flapdyn_ode_opts o;
  check_opts(L, 5, &o);
  int nth = lfd_optthreads(L, 6);
  int keep_going = lua_toboolean(L, 7);
  flapdyn_rot6 m;
  rot6_for_call(L, 1, &m);
  size_t N = X0->rows;
  lfd_matrix *Xf = lfd_newmatrix_uninit(L, N, 12); /* written in full by the batch */
  lfd_matrix *ns = lfd_newmatrix_uninit(L, N, 1);
  int *rst = lua_newuserdatauv(L, N * sizeof(int), 0);
  double *tf = lfd_newbuf(L, N);
  flapdyn_batch_fail fail = {keep_going, rst, tf, 0};
  flapdyn_err err;
  flapdyn_progress prog;
  lfd_progress_ctx pc;
  lfd_progress_init(L, &prog, &pc, "simulate6_batch");
  flapdyn_rot6_batch_spec bs = {&m, N, X0->d, t0, t1, &o, nth, Xf->d, ns->d, &fail};
  int st = flapdyn_rot6_batch(&bs, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  lua_pushvalue(L, -4); /* Xf */
  lua_pushvalue(L, -4); /* steps */
  push_failed(L, N, rst, tf, fail.nfailed, keep_going);
  return 3;
}

static const luaL_Reg sim_funcs[] = {
  {"expm", l_expm},
  {"_lsim", l_lsim},
  {"_horizon", l_horizon},
  {"_ode", l_ode},
  {"_rot3", l_rot3},
  {"_rot3_batch", l_rot3_batch},
  {"_rot3_lockstep", l_rot3_lockstep},
  {"_uniform", l_uniform},
  {"_delay_roots", l_delay_roots},
  {"_delay_margin", l_delay_margin},
  {"_monodromy", l_monodromy},
  {"_rot6", l_rot6},
  {"_wingbeat_floquet", l_wb_floquet},
  {"_wingbeat_floquet_batch", l_wb_floquet_batch},
  {"_rot6_batch", l_rot6_batch},
  {"_rot3_model", l_rot3_model},
  {"_rot6_model", l_rot6_model},
  {NULL, NULL}};

void lflapdyn_open_sim(lua_State *L) {
  static const luaL_Reg meta[] = {
    {"__gc", rot_close}, {"__close", rot_close}, {"__tostring", rot_tostring}, {NULL, NULL}};
  static const luaL_Reg meth[] = {{"close", rot_close}, {NULL, NULL}};
  const char *const names[] = {LFD_ROT3_MT, LFD_ROT6_MT};
  for (int i = 0; i < 2; i++) {
    luaL_newmetatable(L, names[i]);
    luaL_setfuncs(L, meta, 0);
    luaL_newlib(L, meth);
    lua_setfield(L, -2, "__index");
    lua_pop(L, 1);
  }
  luaL_setfuncs(L, sim_funcs, 0);
}
