/*
 * lflapdyn_dtime.c -- Lua binding of flapdyn_dtime.h: c2d/d2c, the matrix
 * logarithm, the DARE (dlyap is beside lyap in lflapdyn_ctrl.c).  The Lua-level API (method
 * names, options, StateSpace objects) is in lua/flapdyn/dtime.lua.
 */
#include "lflapdyn_aux.h"

#include <string.h>

#include "flapdyn_dtime.h"
#include "flapdyn_lqrn.h"

/* an optional r x c matrix (nil: absent, NULL) */
static const double *optm(lua_State *L, int idx, const char *what, size_t r, size_t c) {
  if (lua_isnoneornil(L, idx) || r == 0 || c == 0) return NULL;
  return lfd_checkdims(L, idx, what, r, c);
}

static int method_of(lua_State *L, int idx) {
  static const char *const names[] = {"zoh", "foh", "tustin", NULL};
  return luaL_checkoption(L, idx, "zoh", names);
}

/* _c2d / _d2c (A, B|nil, C|nil, D|nil, dt, method, prewarp) -> A', B' | nil, C' | nil, D' | nil */
static int convert(lua_State *L, int inverse) {
  lua_settop(L, 7); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows, m = 0, p = 0;
  if (!lua_isnil(L, 2)) m = lfd_tomatrix(L, 2, 0)->cols;
  if (!lua_isnil(L, 3)) p = lfd_tomatrix(L, 3, 0)->rows;
  const double *B = optm(L, 2, "B", n, m), *C = optm(L, 3, "C", p, n);
  const double *D = optm(L, 4, "D", p, m);
  double dt = luaL_checknumber(L, 5);
  int method = method_of(L, 6);
  double pw = luaL_optnumber(L, 7, 0);
  double *Dz = NULL;
  if (p && m && D == NULL) Dz = lfd_newbuf(L, p * m), memset(Dz, 0, sizeof(double) * p * m), D = Dz;
  lfd_matrix *Ao = lfd_newmatrix(L, n, n);
  int iA = lua_gettop(L);
  lfd_matrix *Bo = m ? lfd_newmatrix(L, n, m) : NULL;
  int iB = lua_gettop(L);
  lfd_matrix *Co = p ? lfd_newmatrix(L, p, n) : NULL;
  int iC = lua_gettop(L);
  lfd_matrix *Do = p && m ? lfd_newmatrix(L, p, m) : NULL;
  int iD = lua_gettop(L);
  flapdyn_err err;
  double *bo = Bo ? Bo->d : NULL, *co = Co ? Co->d : NULL, *dd = Do ? Do->d : NULL;
  int st = inverse ? flapdyn_d2c(n, m, p, A->d, B, C, D, dt, method, pw, Ao->d, bo, co, dd, &err)
                   : flapdyn_c2d(n, m, p, A->d, B, C, D, dt, method, pw, Ao->d, bo, co, dd, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushvalue(L, iA);
  if (Bo) lua_pushvalue(L, iB); else lua_pushnil(L);
  if (Co) lua_pushvalue(L, iC); else lua_pushnil(L);
  if (Do) lua_pushvalue(L, iD); else lua_pushnil(L);
  return 4;
}

static int l_c2d(lua_State *L) { return convert(L, 0); }
static int l_d2c(lua_State *L) { return convert(L, 1); }

/* logm(M) -> the principal logarithm */
static int l_logm(lua_State *L) {
  lfd_matrix *M = lfd_checksquare(L, 1, "M");
  lfd_matrix *X = lfd_newmatrix(L, M->rows, M->rows);
  flapdyn_err err;
  int st = flapdyn_logm(M->rows, M->d, X->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* _dare(A, B, Q, R, refine [, N]) -> P, K, closed-loop eigenvalues, residual */
static int l_dare(lua_State *L) { return lfd_riccati(L, flapdyn_lqrn_dare, 8); }

/* _dcstate(A, B, discrete) -> X (n x m), the steady state of unit inputs */
static int l_dcstate(lua_State *L) {
  lua_settop(L, 3);
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  lfd_matrix *B = lfd_checkrows(L, 2, "B", A->rows);
  lfd_matrix *X = lfd_newmatrix(L, A->rows, B->cols);
  flapdyn_err err;
  int st = flapdyn_dcstate(A->rows, B->cols, A->d, B->d, lua_toboolean(L, 3), X->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* _dlsim(A, B|nil, x0|nil, nt, U|nil) -> X (nt x n) */
static int l_dlsim(lua_State *L) {
  lua_settop(L, 5);
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows, m = 0, nx = 0;
  lua_Integer nt = luaL_checkinteger(L, 4);
  luaL_argcheck(L, nt >= 1 && nt <= 100000000, 4, "sample count out of range 1..1e8");
  const double *B = NULL, *U = NULL, *x0 = NULL;
  if (!lua_isnil(L, 2) && !lua_isnil(L, 5)) {
    lfd_matrix *Bm = lfd_checkrows(L, 2, "B", n);
    m = Bm->cols;
    B = Bm->d;
    U = optm(L, 5, "U", (size_t)nt, m);
  }
  if (!lua_isnil(L, 3)) {
    x0 = lfd_tovector(L, 3, &nx);
    if (nx != n) return luaL_error(L, "x0 has %I entries, expected %I (the states)", (lua_Integer)nx, (lua_Integer)n);
  }
  if ((size_t)nt > LFD_MAXELEMS / n) return luaL_error(L, "%I samples x %I states is too large", nt, (lua_Integer)n);
  lfd_matrix *X = lfd_newmatrix(L, (size_t)nt, n);
  flapdyn_err err;
  int st = flapdyn_dlsim(n, m, A->d, B, x0, (size_t)nt, U, X->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* _gram(A, B_or_C, obs, discrete) -> W */
static int l_gram(lua_State *L) {
  lua_settop(L, 4);
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  lfd_matrix *M = lfd_tomatrix(L, 2, 0);
  int obs = lua_toboolean(L, 3);
  size_t n = A->rows;
  if ((obs ? M->cols : M->rows) != n)
    return luaL_error(L, "%s is %I x %I, does not conform with %I states", obs ? "C" : "B",
                      (lua_Integer)M->rows, (lua_Integer)M->cols, (lua_Integer)n);
  lfd_matrix *W = lfd_newmatrix(L, n, n);
  flapdyn_err err;
  int st = flapdyn_gram(n, obs ? M->rows : M->cols, A->d, M->d, obs, lua_toboolean(L, 4), W->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

static const luaL_Reg funcs[] = {{"_c2d", l_c2d},     {"_d2c", l_d2c},   {"logm", l_logm},
                                 {"_dare", l_dare},
                                 {"_dcstate", l_dcstate}, {"_dlsim", l_dlsim},
                                 {"_gram", l_gram},       {NULL, NULL}};

void lflapdyn_open_dtime(lua_State *L) { luaL_setfuncs(L, funcs, 0); }
