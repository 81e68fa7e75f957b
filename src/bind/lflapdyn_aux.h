/*
 * lflapdyn_aux.h -- shared helpers of the Lua binding (src/bind/).
 *
 * Rules (DEVELOPERS.md, anchors.md §6.3-6.5):
 *  - check arguments with luaL_check* and luaL_argerror; messages name the
 *    argument, its value and what was expected;
 *  - never raise while holding malloc'ed memory: temporary buffers are Lua
 *    userdata (lfd_newbuf), so a later error cannot leak them;
 *  - engine failures raise through lfd_error();
 *  - a Lua callback run from engine code goes through lua_pcall and is
 *    rethrown with lua_error() once the engine has returned.
 */
#ifndef LFLAPDYN_AUX_H
#define LFLAPDYN_AUX_H

#include <stddef.h>

#include "lua.h"
#include "lauxlib.h"

#include "flapdyn_err.h"

/* Usage errors at the user's line: luaL_error prefixes the position of the
   C function's caller, which is the library's own Lua code when a library
   function called the core ("control.lua:873: ...").  lfd_luaerror prefixes
   the innermost frame that is neither C nor the flapdyn library's Lua code
   (the rule of flapdyn._error in base.lua and of flapdyn(1)'s messages);
   every binding file raises through it. */
_Noreturn int lfd_luaerror(lua_State *L, const char *fmt, ...);
/* Push "src:line: " of that frame (or "" if there is none). */
void lfd_userwhere(lua_State *L);
#define luaL_error lfd_luaerror

#define LFD_MATRIX_MT  "flapdyn.Matrix"
#define LFD_COMPLEX_MT "flapdyn.Complex"
#define LFD_ROW_MT     "flapdyn.MatrixRow"

/* Dense row-major matrix stored in the userdata itself (no __gc needed). */
typedef struct lfd_matrix {
  size_t rows, cols;
  double d[];          /* rows*cols, row-major: d[i*cols + j] */
} lfd_matrix;

/* Largest number of elements a matrix or vector argument may have. */
#define LFD_MAXELEMS ((size_t)1 << 26)

/* Push a new rows x cols matrix (zero-filled); returns it. Raises on too large. */
lfd_matrix *lfd_newmatrix(lua_State *L, size_t rows, size_t cols);
/* As lfd_newmatrix, but the elements are left unset: only for outputs that
   the engine writes in full (its threads then first-touch the pages). */
lfd_matrix *lfd_newmatrix_uninit(lua_State *L, size_t rows, size_t cols);
/* The Matrix userdata at idx, or NULL. */
lfd_matrix *lfd_testmatrix(lua_State *L, int idx);
/* Matrix at idx, or raise "bad argument #idx (Matrix expected, got ...)". */
lfd_matrix *lfd_checkmatrix(lua_State *L, int idx);
/* Accept a Matrix or a nested table of rows of numbers (all finite unless
   allow_nonfinite).  For a table, a converted Matrix is pushed on the stack
   (and stays there until the C function returns); for a Matrix nothing is
   pushed.  Raises a clear error naming argument idx and the bad element. */
lfd_matrix *lfd_tomatrix(lua_State *L, int idx, int allow_nonfinite);
/* Accept a flat table of numbers or a vector-shaped Matrix (n x 1 or 1 x n).
   Sets *n.  Pushes a converted copy (a Matrix n x 1) in the table case.
   Elements must be finite. */
double *lfd_tovector(lua_State *L, int idx, size_t *n);
/* Push a Lua array (table) of n numbers. */
void lfd_pushvector(lua_State *L, const double *v, size_t n);

/* Complex numbers (userdata {re, im}). */
void lfd_pushcomplex(lua_State *L, double re, double im);
/* Complex or number at idx -> re, im; returns 0 if neither. */
int lfd_tocomplex(lua_State *L, int idx, double *re, double *im);

/* The readers shared by the Riccati and discrete-time bindings (_care,
   _dare, ...), each raising a message that names the argument:
   lfd_checksquare: a square matrix ("A is 2 x 3, expected a square matrix");
   lfd_checkrows: a matrix of n rows ("B has 2 rows, expected 3 (the states)");
   lfd_checkdims: an r x c matrix ("Q is 2 x 2, expected 3 x 3"), its data;
   lfd_optrefine: an optional count of refinement steps 0..50 (default def). */
lfd_matrix *lfd_checksquare(lua_State *L, int idx, const char *what);
lfd_matrix *lfd_checkrows(lua_State *L, int idx, const char *what, size_t n);
const double *lfd_checkdims(lua_State *L, int idx, const char *what, size_t r, size_t c);
int lfd_optrefine(lua_State *L, int idx, int def);
/* The Riccati solvers' signature with the cross weight N (NULL: none;
   flapdyn_lqrn_care, flapdyn_lqrn_dare). */
typedef int (*lfd_riccati_fn)(size_t n, size_t m, const double *A, const double *B,
                              const double *Q, const double *R, const double *N, int refine,
                              double *P, double *K, double *wr, double *wi, double *resid,
                              flapdyn_err *err);
/* The body of _care and _dare: (A, B, Q, R, refine [default refine_def]
   [, N (n x m) or nil]) -> P, K, closed-loop eigenvalues, residual, solved
   by `solve`. */
int lfd_riccati(lua_State *L, lfd_riccati_fn solve, int refine_def);
/* Push a Lua array of n Complex wr[k] + i wi[k]. */
void lfd_pushcvec(lua_State *L, const double *wr, const double *wi, size_t n);

/* Temporary buffer of n doubles owned by a userdata pushed on the stack. */
double *lfd_newbuf(lua_State *L, size_t n);

/* Raise a Lua error for an engine status (FLAPDYN_EINTR -> "interrupted!").
   Never returns (lua_error longjmps); the int return type keeps the
   `return lfd_error(L, st, &err);` idiom of luaL_error. */
_Noreturn int lfd_error(lua_State *L, int status, const flapdyn_err *err);

/* Optional thread count at arg (default 0: all cores), checked by the
   engine (flapdyn_par_threads) and raised with luaL_argerror. */
int lfd_optthreads(lua_State *L, int arg);

/* Read an optional numeric field of the table at idx: default if absent,
   error naming the field if present and not a finite number. */
double lfd_optfield(lua_State *L, int idx, const char *field, double def);
/* Required numeric field. */
double lfd_checkfield(lua_State *L, int idx, const char *field);

/* Progress bars (lflapdyn_progress.c).  lfd_progress_init fills p for a loop
   labelled `label` over `total` items: p->fn draws on stderr when stderr is a
   terminal and quiet is not set (core._set_quiet, from flapdyn.quiet), else p->fn is NULL.  Call
   lfd_progress_done(p) after the loop (clears the bar).  No Lua calls are made
   from p->fn, so it is safe inside engine loops. */
typedef struct lfd_progress_ctx {
  const char *label;
  double t0, last;
  int active;
} lfd_progress_ctx;
void lfd_progress_init(lua_State *L, flapdyn_progress *p, lfd_progress_ctx *ctx,
                       const char *label);
void lfd_progress_done(flapdyn_progress *p);

/* Register functions of module files into the table on top of the stack. */
void lflapdyn_open_core(lua_State *L);    /* lflapdyn_core.c: matrix, complex, eig */
void lflapdyn_open_insect(lua_State *L);  /* lflapdyn_insect.c: insect model (issue 3) */
void lflapdyn_open_ctrl(lua_State *L);    /* lflapdyn_ctrl.c: control, sweeps (issue 4) */
void lflapdyn_open_sim(lua_State *L);     /* lflapdyn_sim.c: simulation (issue 5) */
void lflapdyn_open_progress(lua_State *L); /* lflapdyn_progress.c: flapdyn.progress */
void lflapdyn_open_batch(lua_State *L);    /* lflapdyn_batch.c: output hot paths */
void lflapdyn_open_dtime(lua_State *L);    /* lflapdyn_dtime.c: discrete time (issue 14) */
void lflapdyn_open_lti(lua_State *L);      /* lflapdyn_lti.c: frequency domain (issue 14) */

int luaopen_flapdyn_core(lua_State *L);

#endif
