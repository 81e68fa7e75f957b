/* lflapdyn_aux.c -- shared helpers of the Lua binding. */
#include "lflapdyn_aux.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_par.h"

lfd_matrix *lfd_newmatrix_uninit(lua_State *L, size_t rows, size_t cols) {
  if (rows == 0 || cols == 0 || rows > LFD_MAXELEMS / cols)
    luaL_error(L, "matrix size %I x %I is out of range (1..%I elements)",
               (lua_Integer)rows, (lua_Integer)cols, (lua_Integer)LFD_MAXELEMS);
  lfd_matrix *m = lua_newuserdatauv(L, sizeof *m + sizeof(double) * rows * cols, 0);
  m->rows = rows;
  m->cols = cols;
  luaL_setmetatable(L, LFD_MATRIX_MT);
  return m;
}

lfd_matrix *lfd_newmatrix(lua_State *L, size_t rows, size_t cols) {
  lfd_matrix *m = lfd_newmatrix_uninit(L, rows, cols);
  memset(m->d, 0, sizeof(double) * rows * cols);
  return m;
}

lfd_matrix *lfd_testmatrix(lua_State *L, int idx) {
  return luaL_testudata(L, idx, LFD_MATRIX_MT);
}

lfd_matrix *lfd_checkmatrix(lua_State *L, int idx) {
  return luaL_checkudata(L, idx, LFD_MATRIX_MT);
}

/* The error helpers below never return: luaL_argerror and luaL_error raise
   (longjmp), but Lua's headers do not say so, so each ends in abort() (not
   reached) and is marked _Noreturn.  That tells readers, the compiler and the
   analyzers that code after a failed check runs only when the check passed
   (e.g. the division by cols in lfd_tomatrix). */
static _Noreturn void argerr(lua_State *L, int idx, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  const char *msg = lua_pushvfstring(L, fmt, ap);
  va_end(ap);
  luaL_argerror(L, idx, msg);
  abort(); /* not reached */
}

lfd_matrix *lfd_tomatrix(lua_State *L, int idx, int allow_nonfinite) {
  idx = lua_absindex(L, idx);
  lfd_matrix *m = lfd_testmatrix(L, idx);
  if (m != NULL) {
    if (!allow_nonfinite)
      for (size_t i = 0; i < m->rows * m->cols; i++)
        if (!isfinite(m->d[i]))
          argerr(L, idx, "element [%I][%I] is %f, expected a finite number",
                 (lua_Integer)(i / m->cols + 1), (lua_Integer)(i % m->cols + 1), m->d[i]);
    return m;
  }
  if (!lua_istable(L, idx))
    argerr(L, idx, "matrix expected (Matrix or table of rows), got %s", luaL_typename(L, idx));
  lua_Integer rows = luaL_len(L, idx);
  if (rows <= 0) argerr(L, idx, "matrix expected, got an empty table");
  if (lua_geti(L, idx, 1) != LUA_TTABLE)
    argerr(L, idx, "row 1 is a %s, expected a table of numbers", luaL_typename(L, -1));
  lua_Integer cols = luaL_len(L, -1);
  lua_pop(L, 1);
  if (cols <= 0) argerr(L, idx, "row 1 is empty, expected at least one number");
  if ((size_t)rows > LFD_MAXELEMS / (size_t)cols)
    argerr(L, idx, "matrix of %I x %I is too large", rows, cols);
  m = lfd_newmatrix(L, (size_t)rows, (size_t)cols);
  for (lua_Integer i = 1; i <= rows; i++) {
    if (lua_geti(L, idx, i) != LUA_TTABLE)
      argerr(L, idx, "row %I is a %s, expected a table of numbers", i, luaL_typename(L, -1));
    if (luaL_len(L, -1) != cols)
      argerr(L, idx, "row %I has %I elements, expected %I (as row 1)", i, luaL_len(L, -1), cols);
    for (lua_Integer j = 1; j <= cols; j++) {
      int isnum;
      lua_geti(L, -1, j);
      double x = lua_tonumberx(L, -1, &isnum);
      if (!isnum)
        argerr(L, idx, "element [%I][%I] is a %s, expected a number", i, j, luaL_typename(L, -1));
      if (!allow_nonfinite && !isfinite(x))
        argerr(L, idx, "element [%I][%I] is %f, expected a finite number", i, j, x);
      m->d[(i - 1) * cols + (j - 1)] = x;
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  return m;
}

double *lfd_tovector(lua_State *L, int idx, size_t *n) {
  idx = lua_absindex(L, idx);
  lfd_matrix *m = lfd_testmatrix(L, idx);
  if (m != NULL) {
    if (m->rows != 1 && m->cols != 1)
      argerr(L, idx, "vector expected, got a %I x %I matrix", (lua_Integer)m->rows,
             (lua_Integer)m->cols);
    *n = m->rows * m->cols;
    for (size_t i = 0; i < *n; i++)
      if (!isfinite(m->d[i]))
        argerr(L, idx, "element %I is %f, expected a finite number", (lua_Integer)(i + 1), m->d[i]);
    return m->d;
  }
  if (!lua_istable(L, idx))
    argerr(L, idx, "vector expected (table of numbers), got %s", luaL_typename(L, idx));
  lua_Integer len = luaL_len(L, idx);
  if (len <= 0) argerr(L, idx, "vector expected, got an empty table");
  if ((size_t)len > LFD_MAXELEMS) argerr(L, idx, "vector of %I elements is too large", len);
  m = lfd_newmatrix(L, (size_t)len, 1);
  for (lua_Integer i = 1; i <= len; i++) {
    int isnum;
    lua_geti(L, idx, i);
    double x = lua_tonumberx(L, -1, &isnum);
    if (!isnum) argerr(L, idx, "element %I is a %s, expected a number", i, luaL_typename(L, -1));
    if (!isfinite(x)) argerr(L, idx, "element %I is %f, expected a finite number", i, x);
    m->d[i - 1] = x;
    lua_pop(L, 1);
  }
  *n = (size_t)len;
  return m->d;
}

void lfd_pushvector(lua_State *L, const double *v, size_t n) {
  luaL_checkstack(L, 2, NULL);
  lua_createtable(L, n < (size_t)1 << 30 ? (int)n : 0, 0);
  for (size_t i = 0; i < n; i++) {
    lua_pushnumber(L, v[i]);
    lua_rawseti(L, -2, (lua_Integer)i + 1);
  }
}

typedef struct {
  double re, im;
} lfd_complex;

void lfd_pushcomplex(lua_State *L, double re, double im) {
  lfd_complex *z = lua_newuserdatauv(L, sizeof *z, 0);
  z->re = re;
  z->im = im;
  luaL_setmetatable(L, LFD_COMPLEX_MT);
}

int lfd_tocomplex(lua_State *L, int idx, double *re, double *im) {
  lfd_complex *z = luaL_testudata(L, idx, LFD_COMPLEX_MT);
  if (z != NULL) {
    *re = z->re;
    *im = z->im;
    return 1;
  }
  if (lua_type(L, idx) == LUA_TNUMBER) {
    *re = lua_tonumber(L, idx);
    *im = 0;
    return 1;
  }
  return 0;
}

lfd_matrix *lfd_checksquare(lua_State *L, int idx, const char *what) {
  lfd_matrix *a = lfd_tomatrix(L, idx, 0);
  if (a->rows != a->cols)
    luaL_error(L, "%s is %I x %I, expected a square matrix", what, (lua_Integer)a->rows,
               (lua_Integer)a->cols);
  return a;
}

lfd_matrix *lfd_checkrows(lua_State *L, int idx, const char *what, size_t n) {
  lfd_matrix *a = lfd_tomatrix(L, idx, 0);
  if (a->rows != n)
    luaL_error(L, "%s has %I rows, expected %I (the states)", what, (lua_Integer)a->rows, (lua_Integer)n);
  return a;
}

const double *lfd_checkdims(lua_State *L, int idx, const char *what, size_t r, size_t c) {
  lfd_matrix *a = lfd_tomatrix(L, idx, 0);
  if (a->rows != r || a->cols != c)
    luaL_error(L, "%s is %I x %I, expected %I x %I", what, (lua_Integer)a->rows, (lua_Integer)a->cols,
               (lua_Integer)r, (lua_Integer)c);
  return a->d;
}

int lfd_optrefine(lua_State *L, int idx, int def) {
  lua_Integer refine = luaL_optinteger(L, idx, def);
  luaL_argcheck(L, refine >= 0 && refine <= 50, idx, "refine steps out of range 0..50");
  return (int)refine;
}

void lfd_pushcvec(lua_State *L, const double *wr, const double *wi, size_t n) {
  luaL_checkstack(L, 4, NULL);
  lua_createtable(L, (int)n, 0);
  for (size_t k = 0; k < n; k++) {
    lfd_pushcomplex(L, wr[k], wi[k]);
    lua_rawseti(L, -2, (lua_Integer)k + 1);
  }
}

int lfd_riccati(lua_State *L, lfd_riccati_fn solve, int refine_def) {
  lua_settop(L, 6); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows;
  lfd_matrix *B = lfd_checkrows(L, 2, "B", n);
  size_t m = B->cols;
  const double *Q = lfd_checkdims(L, 3, "Q", n, n), *R = lfd_checkdims(L, 4, "R", m, m);
  int refine = lfd_optrefine(L, 5, refine_def);
  const double *N = lua_isnil(L, 6) ? NULL : lfd_checkdims(L, 6, "N", n, m);
  lfd_matrix *P = lfd_newmatrix(L, n, n);
  int iP = lua_gettop(L);
  lfd_matrix *K = lfd_newmatrix(L, m, n);
  int iK = lua_gettop(L);
  double *w = lfd_newbuf(L, 2 * n);
  double resid = 0;
  flapdyn_err err;
  int st = solve(n, m, A->d, B->d, Q, R, N, refine, P->d, K->d, w, w + n, &resid, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushvalue(L, iP);
  lua_pushvalue(L, iK);
  lfd_pushcvec(L, w, w + n, n);
  lua_pushnumber(L, resid);
  return 4;
}

double *lfd_newbuf(lua_State *L, size_t n) {
  if (n > LFD_MAXELEMS) luaL_error(L, "work buffer of %I doubles is too large", (lua_Integer)n);
  return lua_newuserdatauv(L, sizeof(double) * (n ? n : 1), 0);
}


#undef luaL_error

static int lib_source(const char *src) {
  return strstr(src, "lua/flapdyn/") != NULL || strstr(src, "lua/5.4/flapdyn/") != NULL;
}

/* The same walk as flapdyn._error: the first Lua frame outside the library,
   unless a pcall made by the library comes first (the library catches the
   error and re-raises it its own way: then no position). */
void lfd_userwhere(lua_State *L) {
  lua_Debug ar;
  for (int level = 1; lua_getstack(L, level, &ar); level++) {
    if (!lua_getinfo(L, "Sln", &ar)) break;
    if (ar.currentline <= 0) { /* C */
      lua_Debug up;
      if (ar.name != NULL && (strcmp(ar.name, "pcall") == 0 || strcmp(ar.name, "xpcall") == 0) &&
          lua_getstack(L, level + 1, &up) && lua_getinfo(L, "S", &up) && lib_source(up.source))
        break;
      continue;
    }
    if (lib_source(ar.source)) continue;
    lua_pushfstring(L, "%s:%d: ", ar.short_src, ar.currentline);
    return;
  }
  lua_pushliteral(L, "");
}

_Noreturn int lfd_luaerror(lua_State *L, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  lfd_userwhere(L);
  lua_pushvfstring(L, fmt, ap);
  va_end(ap);
  lua_concat(L, 2);
  lua_error(L);
  abort(); /* not reached */
}

#define luaL_error lfd_luaerror

_Noreturn int lfd_error(lua_State *L, int status, const flapdyn_err *err) {
  if (status == FLAPDYN_EINTR) luaL_error(L, "interrupted!");
  if (err != NULL && err->msg[0] != '\0') luaL_error(L, "%s", err->msg);
  luaL_error(L, "%s", flapdyn_strerror(status));
}

double lfd_optfield(lua_State *L, int idx, const char *field, double def) {
  int t = lua_getfield(L, idx, field);
  if (t == LUA_TNIL) {
    lua_pop(L, 1);
    return def;
  }
  int isnum;
  double x = lua_tonumberx(L, -1, &isnum);
  if (!isnum)
    luaL_error(L, "field '%s' is a %s, expected a number", field, luaL_typename(L, -1));
  if (!isfinite(x)) luaL_error(L, "field '%s' is %f, expected a finite number", field, x);
  lua_pop(L, 1);
  return x;
}

double lfd_checkfield(lua_State *L, int idx, const char *field) {
  if (lua_getfield(L, idx, field) == LUA_TNIL)
    luaL_error(L, "field '%s' is missing, expected a number", field);
  lua_pop(L, 1);
  return lfd_optfield(L, idx, field, 0.0);
}

int lfd_optthreads(lua_State *L, int arg) {
  int isint = 1;
  lua_Integer t = lua_isnoneornil(L, arg) ? 0 : lua_tointegerx(L, arg, &isint);
  if (!isint)
    return luaL_argerror(L, arg, lua_pushfstring(L, "threads is %s, expected an integer",
                                                 luaL_tolstring(L, arg, NULL)));
  int v = t < INT_MIN ? INT_MIN : t > INT_MAX ? INT_MAX : (int)t;
  flapdyn_err err;
  if (flapdyn_par_threads(v, NULL, &err)) return luaL_argerror(L, arg, err.msg);
  return v;
}
