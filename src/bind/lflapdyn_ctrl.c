/*
 * lflapdyn_ctrl.c -- Lua binding of the control engine (flapdyn_ctrl.h):
 * sweeps, transitions, PBH, CARE, Lyapunov, pole placement.  The Lua-level
 * API (argument defaults, gain layouts, result objects) is in
 * lua/flapdyn/models.lua, sweep.lua and control.lua; these are its thin C
 * entry points.
 */
#include "lflapdyn_aux.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flapdyn_ctrl.h"
#include "flapdyn_dtime.h"
#include "flapdyn_eig.h"
#include "flapdyn_lqrn.h"
#include "flapdyn_sweep.h"

/* _sweep(A0, {D1..Dk}, {values1..valuesk}, threads, general, stop_on_error)
   -> re (npts x n Matrix), im, abscissa (npts x 1), info (info.failed lists
   the points whose eigenvalues failed: NaN rows, unless stop_on_error) */
static int l_sweep(lua_State *L) {
  lua_settop(L, 6); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A0 = lfd_checksquare(L, 1, "A");
  luaL_checktype(L, 2, LUA_TTABLE);
  luaL_checktype(L, 3, LUA_TTABLE);
  int threads = lfd_optthreads(L, 4);
  int general = lua_toboolean(L, 5);
  int stop_on_error = lua_toboolean(L, 6);
  lua_Integer k = luaL_len(L, 2);
  if (k < 1 || k > FLAPDYN_SWEEP_MAXDIR || luaL_len(L, 3) != k)
    return luaL_error(L, "sweep: %I directions, expected 1..%d with as many value lists", k,
                      FLAPDYN_SWEEP_MAXDIR);
  flapdyn_sweep_spec s;
  memset(&s, 0, sizeof s);
  s.n = A0->rows;
  s.A0 = A0->d;
  s.ndir = (size_t)k;
  s.threads = threads;
  s.general = general;
  size_t npts = 1;
  for (lua_Integer i = 1; i <= k; i++) {
    lua_geti(L, 2, i);
    lfd_matrix *D = lfd_tomatrix(L, -1, 0);
    if (D->rows != A0->rows || D->cols != A0->cols)
      return luaL_error(L, "sweep: direction %I is %I x %I, expected %I x %I", i,
                        (lua_Integer)D->rows, (lua_Integer)D->cols, (lua_Integer)A0->rows,
                        (lua_Integer)A0->cols);
    s.D[i - 1] = D->d;
    lua_geti(L, 3, i);
    size_t nv;
    s.val[i - 1] = lfd_tovector(L, -1, &nv);
    s.nval[i - 1] = nv;
    if (npts > LFD_MAXELEMS / nv) return luaL_error(L, "sweep: too many points");
    npts *= nv;
  }
  if (npts > LFD_MAXELEMS / s.n)
    return luaL_error(L, "sweep: %I points x %I eigenvalues is too large", (lua_Integer)npts,
                      (lua_Integer)s.n);
  /* written in full by the sweep's threads, which so first-touch them */
  lfd_matrix *re = lfd_newmatrix_uninit(L, npts, s.n);
  lfd_matrix *im = lfd_newmatrix_uninit(L, npts, s.n);
  lfd_matrix *ab = lfd_newmatrix_uninit(L, npts, 1);
  int *pst = lua_newuserdatauv(L, npts * sizeof(int), 0); /* per-point status */
  s.point_status = pst;
  s.stop_on_error = stop_on_error;
  flapdyn_progress prog;
  lfd_progress_ctx pctx;
  lfd_progress_init(L, &prog, &pctx, "sweep");
  flapdyn_sweep_info info;
  flapdyn_err err;
  int st = flapdyn_sweep(&s, re->d, im->d, ab->d, &info, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  lua_createtable(L, 0, 6);
  /* failed points: {{index = j (1-based), error = "..."}, ...} (soft failures) */
  lua_createtable(L, info.failed < 1000000 ? (int)info.failed : 0, 0);
  for (size_t j = 0, m = 0; j < npts && m < info.failed; j++)
    if (pst[j] != FLAPDYN_OK) {
      lua_createtable(L, 0, 2);
      lua_pushinteger(L, (lua_Integer)j + 1);
      lua_setfield(L, -2, "index");
      lua_pushstring(L, pst[j] == FLAPDYN_ENONFINITE
                            ? "the closed-loop matrix or its eigenvalues are not finite "
                              "(entries beyond the range of doubles)"
                        : pst[j] == FLAPDYN_EDOM
                            ? "LAPACK rejected the closed-loop matrix (entries too large for "
                              "its scaling)"
                            : "eigenvalues failed to converge");
      lua_setfield(L, -2, "error");
      lua_rawseti(L, -2, (lua_Integer)++m);
    }
  lua_setfield(L, -2, "failed");
  lua_pushinteger(L, (lua_Integer)info.npoints);
  lua_setfield(L, -2, "npoints");
  lua_pushinteger(L, (lua_Integer)info.nblocks);
  lua_setfield(L, -2, "nblocks");
  lua_pushinteger(L, (lua_Integer)info.largest_block);
  lua_setfield(L, -2, "largest_block");
  lua_pushinteger(L, info.threads_used);
  lua_setfield(L, -2, "threads");
  lua_pushinteger(L, info.fallbacks);
  lua_setfield(L, -2, "fallbacks");
  lua_remove(L, -2); /* the status buffer, below info */
  return 4;
}

static const char *const trkind[] = {"", "oscillatory", "real", "unstable", "stable"};

/* _transitions(A0, D, values, zero_tol) -> {{kind=, value=, re=, im=, block=}, ...} */
static int l_transitions(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A0 = lfd_checksquare(L, 1, "A");
  lfd_matrix *D = lfd_tomatrix(L, 2, 0);
  if (D->rows != A0->rows || D->cols != A0->cols)
    return luaL_error(L, "transitions: direction is %I x %I, expected %I x %I",
                      (lua_Integer)D->rows, (lua_Integer)D->cols, (lua_Integer)A0->rows,
                      (lua_Integer)A0->cols);
  size_t nv;
  double *v = lfd_tovector(L, 3, &nv);
  double ztol = luaL_optnumber(L, 4, 1e-12);
  size_t maxout = 4 * A0->rows * (nv < 64 ? nv : 64) + 16;
  flapdyn_transition *out = (flapdyn_transition *)(void *)lfd_newbuf(
      L, (maxout * sizeof(flapdyn_transition) + sizeof(double) - 1) / sizeof(double));
  size_t nout = 0;
  flapdyn_err err;
  int st = flapdyn_transitions(A0->rows, A0->d, D->d, nv, v, ztol, out, maxout, &nout, &err);
  if (st) return lfd_error(L, st, &err);
  if (nout > maxout) nout = maxout;
  lua_createtable(L, (int)nout, 0);
  for (size_t i = 0; i < nout; i++) {
    lua_createtable(L, 0, 5);
    lua_pushstring(L, trkind[out[i].kind]);
    lua_setfield(L, -2, "kind");
    lua_pushnumber(L, out[i].p);
    lua_setfield(L, -2, "value");
    lfd_pushcomplex(L, out[i].re, out[i].im);
    lua_setfield(L, -2, "lambda");
    lua_pushinteger(L, (lua_Integer)out[i].block + 1);
    lua_setfield(L, -2, "block");
    lua_rawseti(L, -2, (lua_Integer)i + 1);
  }
  return 1;
}

/* _pbh(A, B, tol) -> eigenvalues (complex array), s (relative sigma), unc (booleans) */
static int l_pbh(lua_State *L) {
  lua_settop(L, 3); /* fixed arity: converted tables are pushed above */
  double tol = luaL_optnumber(L, 3, 1e-9);
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  lfd_matrix *B = lfd_checkrows(L, 2, "B", A->rows);
  size_t n = A->rows;
  double *w = lfd_newbuf(L, 3 * n);
  int *unc = (int *)(void *)lfd_newbuf(L, n);
  flapdyn_err err;
  int st = flapdyn_pbh(n, B->cols, A->d, B->d, tol, w, w + n, w + 2 * n, unc, &err);
  if (st) return lfd_error(L, st, &err);
  lfd_pushcvec(L, w, w + n, n);
  lfd_pushvector(L, w + 2 * n, n);
  lua_createtable(L, (int)n, 0);
  for (size_t k = 0; k < n; k++) {
    lua_pushboolean(L, unc[k] == 1);
    lua_rawseti(L, -2, (lua_Integer)k + 1);
  }
  return 3;
}

/* _care(A, B, Q, R, refine [, N]) -> P, K, closed-loop eigenvalues, residual */
static int l_care(lua_State *L) { return lfd_riccati(L, flapdyn_lqrn_care, 2); }

/* _care_batch(A, B, Qd (count x n), Rd (count x m), refine, threads [, Nd (count x n*m)])
   -> K (count x m*n), resid (count x 1), P (count x n*n) */
static int l_care_batch(lua_State *L) {
  lua_settop(L, 7); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows;
  lfd_matrix *B = lfd_checkrows(L, 2, "B", n);
  size_t m = B->cols;
  lfd_matrix *Qd = lfd_tomatrix(L, 3, 0);
  lfd_matrix *Rd = lfd_tomatrix(L, 4, 0);
  if (Qd->cols != n)
    return luaL_error(L, "Q diagonals have %I columns, expected %I (the states)", (lua_Integer)Qd->cols, (lua_Integer)n);
  if (Rd->cols != m)
    return luaL_error(L, "R diagonals have %I columns, expected %I (the inputs)", (lua_Integer)Rd->cols, (lua_Integer)m);
  if (Rd->rows != Qd->rows)
    return luaL_error(L, "%I Q rows but %I R rows, expected as many", (lua_Integer)Qd->rows, (lua_Integer)Rd->rows);
  int refine = lfd_optrefine(L, 5, 4);
  int threads = lfd_optthreads(L, 6);
  size_t count = Qd->rows;
  const double *Nd = lua_isnil(L, 7) ? NULL : lfd_checkdims(L, 7, "N rows", count, n * m);
  if (count > LFD_MAXELEMS / (m * n) || count > LFD_MAXELEMS / (n * n))
    return luaL_error(L, "Riccati batch of %I items is too large", (lua_Integer)count);
  lfd_matrix *K = lfd_newmatrix(L, count, m * n);
  int iK = lua_gettop(L);
  lfd_matrix *P = lfd_newmatrix(L, count, n * n);
  int iP = lua_gettop(L);
  lfd_matrix *res = lfd_newmatrix(L, count, 1);
  int iR = lua_gettop(L);
  flapdyn_progress prog;
  lfd_progress_ctx pctx;
  lfd_progress_init(L, &prog, &pctx, "lqr");
  flapdyn_err err;
  int st = flapdyn_lqrn_care_batch(n, m, A->d, B->d, count, Qd->d, Rd->d, Nd, refine, threads,
                                   K->d, P->d, res->d, &prog, &err);
  lfd_progress_done(&prog);
  if (st) return lfd_error(L, st, &err);
  lua_pushvalue(L, iK);
  lua_pushvalue(L, iR);
  lua_pushvalue(L, iP);
  return 3;
}

/* lyap(A, C) -> X with A'X + XA + C = 0; dlyap(A, C): A'XA - X + C = 0 */
static int lyap_common(lua_State *L, int discrete) {
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows;
  lfd_matrix *C = lfd_tomatrix(L, 2, 0);
  if (C->rows != n || C->cols != n)
    return luaL_error(L, "bad argument #2 to '%s' (C is %I x %I, expected %I x %I)",
                      discrete ? "dlyap" : "lyap", (lua_Integer)C->rows, (lua_Integer)C->cols,
                      (lua_Integer)n, (lua_Integer)n);
  lfd_matrix *X = lfd_newmatrix(L, n, n);
  flapdyn_err err;
  int st = discrete ? flapdyn_dlyap(n, A->d, C->d, X->d, &err) : flapdyn_lyap(n, A->d, C->d, X->d, &err);
  if (st) return lfd_error(L, st, &err);
  return 1;
}
static int l_lyap(lua_State *L) { return lyap_common(L, 0); }
static int l_dlyap(lua_State *L) { return lyap_common(L, 1); }

/* _place(A, B, poles, maxiter) -> K, achieved poles, cond */
static int l_place(lua_State *L) {
  lua_settop(L, 4); /* fixed arity: converted tables are pushed above */
  lfd_matrix *A = lfd_checksquare(L, 1, "A");
  size_t n = A->rows;
  lfd_matrix *B = lfd_checkrows(L, 2, "B", n);
  size_t m = B->cols;
  luaL_checktype(L, 3, LUA_TTABLE);
  if ((size_t)luaL_len(L, 3) != n)
    return luaL_error(L, "place: %I poles given, expected %I (the states)", luaL_len(L, 3),
                      (lua_Integer)n);
  lua_Integer maxiter = luaL_optinteger(L, 4, 50);
  double *p = lfd_newbuf(L, 4 * n);
  for (size_t i = 0; i < n; i++) {
    lua_geti(L, 3, (lua_Integer)i + 1);
    if (!lfd_tocomplex(L, -1, &p[i], &p[n + i]))
      return luaL_error(L, "place: pole %I is a %s, expected a number or complex",
                        (lua_Integer)i + 1, luaL_typename(L, -1));
    lua_pop(L, 1);
  }
  if (maxiter < 0 || maxiter > 10000)
    return luaL_error(L, "place: maxiter is %I, expected 0..10000", maxiter);
  lfd_matrix *K = lfd_newmatrix(L, m, n);
  int iK = lua_gettop(L);
  double cond = 0;
  flapdyn_err err;
  int st = flapdyn_place(n, m, A->d, B->d, p, p + n, (int)maxiter, K->d, p + 2 * n, p + 3 * n,
                         &cond, &err);
  if (st) return lfd_error(L, st, &err);
  lua_pushvalue(L, iK);
  lfd_pushcvec(L, p + 2 * n, p + 3 * n, n);
  lua_pushnumber(L, cond);
  return 3;
}

static const luaL_Reg funcs[] = {
  {"_sweep", l_sweep}, {"_transitions", l_transitions}, {"_pbh", l_pbh},
  {"_care", l_care},   {"lyap", l_lyap},                {"_place", l_place},
  {"_care_batch", l_care_batch}, {"dlyap", l_dlyap},
  {NULL, NULL}};

#if defined(__GNUC__) && !defined(FLAPDYN_NO_BLAS_HINT)
/* OpenBLAS (Debian's default BLAS under LAPACK) threads every call; for the
   small matrices of flapdyn that costs ~2x per call and serialises the
   engine's own threads (sweeps, LQR batches).  Ask it for one thread unless
   the user chose (OPENBLAS_NUM_THREADS / OMP_NUM_THREADS).  A weak
   reference: absent with other BLAS implementations. */
extern void openblas_set_num_threads(int) __attribute__((weak));
static void blas_single_thread(void) {
  if (openblas_set_num_threads != NULL && getenv("OPENBLAS_NUM_THREADS") == NULL &&
      getenv("OMP_NUM_THREADS") == NULL)
    openblas_set_num_threads(1);
}
#else
static void blas_single_thread(void) {}
#endif

void lflapdyn_open_ctrl(lua_State *L) {
  blas_single_thread();
  luaL_setfuncs(L, funcs, 0);
}
