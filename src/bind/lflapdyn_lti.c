/*
 * lflapdyn_lti.c -- Lua binding of flapdyn_lti.h: frequency response,
 * singular values, transmission zeros, minimal realisation, loop margins.
 * The Lua-level API is lua/flapdyn/lti.lua; these are its thin C entry points.
 */
#include "lflapdyn_aux.h"

#include <math.h>

#include "flapdyn_lti.h"

/* A, B, C, D at 1..4 (D may be nil): checks the shapes */
static void abcd(lua_State *L, lfd_matrix **A, lfd_matrix **B, lfd_matrix **C, lfd_matrix **D) {
  *A = lfd_tomatrix(L, 1, 0);
  *B = lfd_tomatrix(L, 2, 0);
  *C = lfd_tomatrix(L, 3, 0);
  *D = lua_isnil(L, 4) ? NULL : lfd_tomatrix(L, 4, 0);
  size_t n = (*A)->rows;
  if ((*A)->cols != n) luaL_argerror(L, 1, "A must be square");
  if ((*B)->rows != n) luaL_argerror(L, 2, "B must have as many rows as A");
  if ((*C)->cols != n) luaL_argerror(L, 3, "C must have as many columns as A");
  if (*D && ((*D)->rows != (*C)->rows || (*D)->cols != (*B)->cols))
    luaL_argerror(L, 4, "D must be outputs x inputs");
}

/* _freqresp(A, B, C, D, w) -> Gre, Gim (nw x p*m Matrices, row k = G(jw_k) row-major) */
static int l_freqresp(lua_State *L) {
  lua_settop(L, 5);
  lfd_matrix *A, *B, *C, *D;
  abcd(L, &A, &B, &C, &D);
  size_t nw;
  double *w = lfd_tovector(L, 5, &nw);
  size_t pm = C->rows * B->cols;
  lfd_matrix *Gr = lfd_newmatrix(L, nw, pm), *Gi = lfd_newmatrix(L, nw, pm);
  flapdyn_err err;
  int st = flapdyn_lti_freqresp(A->rows, B->cols, C->rows, A->d, B->d, C->d, D ? D->d : NULL, nw,
                                w, Gr->d, Gi->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 2;
}

/* _sigma(A, B, C, D, w) -> nw x min(p, m) Matrix of singular values */
static int l_sigma(lua_State *L) {
  lua_settop(L, 5);
  lfd_matrix *A, *B, *C, *D;
  abcd(L, &A, &B, &C, &D);
  size_t nw;
  double *w = lfd_tovector(L, 5, &nw);
  size_t q = C->rows < B->cols ? C->rows : B->cols;
  lfd_matrix *S = lfd_newmatrix(L, nw, q);
  flapdyn_err err;
  int st = flapdyn_lti_sigma(A->rows, B->cols, C->rows, A->d, B->d, C->d, D ? D->d : NULL, nw, w,
                             S->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}

/* _zeros(A, B, C, D) -> list of Complex, normal rank of G */
static int l_zeros(lua_State *L) {
  lua_settop(L, 4);
  lfd_matrix *A, *B, *C, *D;
  abcd(L, &A, &B, &C, &D);
  size_t n = A->rows, nz = 0, rank = 0;
  double *buf = lfd_newbuf(L, 2 * n);
  flapdyn_err err;
  int st = flapdyn_lti_zeros(n, B->cols, C->rows, A->d, B->d, C->d, D ? D->d : NULL, buf,
                             buf + n, &nz, &rank, &err);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, (int)nz, 0);
  for (size_t k = 0; k < nz; k++) {
    lfd_pushcomplex(L, buf[k], buf[n + k]);
    lua_rawseti(L, -2, (lua_Integer)k + 1);
  }
  lua_pushinteger(L, (lua_Integer)rank);
  return 2;
}

/* _minreal(A, B, C, tol) -> Ar, Br, Cr (order r >= 0; r = 0 gives nil, nil, nil) */
static int l_minreal(lua_State *L) {
  lua_settop(L, 4);
  lfd_matrix *A = lfd_tomatrix(L, 1, 0), *B = lfd_tomatrix(L, 2, 0), *C = lfd_tomatrix(L, 3, 0);
  double tol = luaL_optnumber(L, 4, 0);
  size_t n = A->rows, m = B->cols, p = C->rows;
  if (A->cols != n || B->rows != n || C->cols != n) luaL_error(L, "minreal: A, B, C do not conform");
  double *a = lfd_newbuf(L, n * n), *b = lfd_newbuf(L, n * m), *c = lfd_newbuf(L, p * n);
  for (size_t i = 0; i < n * n; i++) a[i] = A->d[i];
  for (size_t i = 0; i < n * m; i++) b[i] = B->d[i];
  for (size_t i = 0; i < p * n; i++) c[i] = C->d[i];
  size_t r = 0;
  flapdyn_err err;
  int st = flapdyn_lti_minreal(n, m, p, a, b, c, tol, &r, &err);
  if (st) return lfd_error(L, st, &err);
  if (r == 0) {
    lua_pushnil(L), lua_pushnil(L), lua_pushnil(L);
    return 3;
  }
  lfd_matrix *Ar = lfd_newmatrix(L, r, r), *Br = lfd_newmatrix(L, r, m), *Cr = lfd_newmatrix(L, p, r);
  for (size_t i = 0; i < r * r; i++) Ar->d[i] = a[i];
  for (size_t i = 0; i < r * m; i++) Br->d[i] = b[i];
  for (size_t i = 0; i < p * r; i++) Cr->d[i] = c[i];
  return 3;
}

static void setnum(lua_State *L, const char *k, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, k);
}

/* _margin(A, b (n x 1), c (1 x n), d, tau, wmin, wmax, npts) -> table */
static int l_margin(lua_State *L) {
  lua_settop(L, 8);
  lfd_matrix *A = lfd_tomatrix(L, 1, 0), *b = lfd_tomatrix(L, 2, 0), *c = lfd_tomatrix(L, 3, 0);
  double d = luaL_checknumber(L, 4), tau = luaL_checknumber(L, 5);
  double wmin = luaL_checknumber(L, 6), wmax = luaL_checknumber(L, 7);
  lua_Integer npts = luaL_checkinteger(L, 8);
  size_t n = A->rows;
  if (A->cols != n || b->rows != n || b->cols != 1 || c->rows != 1 || c->cols != n)
    luaL_error(L, "margin: A, b, c do not conform (a SISO loop)");
  if (npts < 2) luaL_error(L, "margin: npts is %I, expected >= 2", npts);
  flapdyn_margin mg;
  flapdyn_err err;
  int st = flapdyn_lti_margin(n, A->d, b->d, c->d, d, tau, wmin, wmax, (size_t)npts, &mg, &err);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, 0, 6);
  setnum(L, "gm", mg.gm);
  setnum(L, "wpc", mg.wpc);
  setnum(L, "pm", mg.pm);
  setnum(L, "wgc", mg.wgc);
  setnum(L, "dm", mg.dm);
  setnum(L, "wdm", mg.wdm);
  return 1;
}

static const luaL_Reg funcs[] = {
  {"_freqresp", l_freqresp}, {"_sigma", l_sigma},   {"_zeros", l_zeros},
  {"_minreal", l_minreal},   {"_margin", l_margin}, {NULL, NULL}};

void lflapdyn_open_lti(lua_State *L) { luaL_setfuncs(L, funcs, 0); }
