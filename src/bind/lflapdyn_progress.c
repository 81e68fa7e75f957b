/* lflapdyn_progress.c -- a progress bar with a time estimate on stderr.
 *
 * The bar is drawn only when stderr is a terminal and quiet is not set
 * (flapdyn.quiet, flapdyn -q, a script's -q: handed down by the library
 * through core._set_quiet), and only for loops longer than 0.5 s;
 * FLAPDYN_PROGRESS=always draws it anyway (at once on a terminal; in a log a
 * line every 5 s), FLAPDYN_PROGRESS=never never does.  The
 * same drawing serves engine loops (lfd_progress_init/done, via
 * flapdyn_progress) and Lua loops (flapdyn.progress(label, total) objects).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "lflapdyn_aux.h"

#define LFD_PROGRESS_MT "flapdyn.Progress"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* 1 = FLAPDYN_PROGRESS=always, -1 = never, 0 = decide by the terminal */
static int forced(void) {
  const char *e = getenv("FLAPDYN_PROGRESS");
  if (e == NULL) return 0;
  if (strcmp(e, "always") == 0 || strcmp(e, "1") == 0) return 1;
  if (strcmp(e, "never") == 0 || strcmp(e, "0") == 0) return -1;
  return 0;
}

static void fmt_time(char *buf, size_t n, double s) {
  if (!(s >= 0) || s > 359999) {
    snprintf(buf, n, "--:--");
  } else if (s < 60) {
    snprintf(buf, n, "%.1fs", s);
  } else {
    long t = (long)(s + 0.5);
    if (t < 3600)
      snprintf(buf, n, "%ldm%02lds", t / 60, t % 60);
    else
      snprintf(buf, n, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  }
}

/* Columns of the terminal on stderr (80 if unknown), so the line never wraps
   (a wrapped line cannot be redrawn with \r). */
static int term_cols(void) {
  struct winsize ws;
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col >= 20) return ws.ws_col;
  return 80;
}

static void draw(size_t done, size_t total, void *vctx) {
  lfd_progress_ctx *c = vctx;
  double t = now();
  int tty = isatty(STDERR_FILENO);
  if (done > total) done = total;
  /* on a terminal redraw every 0.1 s; in a log (FLAPDYN_PROGRESS=always)
     write a line every 5 s and at the end */
  if (c->active && t - c->last < (tty ? 0.1 : 5.0) && done < total) return;
  if (!tty && c->active && done == total && c->last < 0) return; /* end line written */
  /* short loops show nothing (not even in a log: engine calls are many);
     FLAPDYN_PROGRESS=always on a terminal draws at once */
  if (!c->active && t - c->t0 < 0.5 && !(tty && forced() == 1)) return;
  c->last = t;
  c->active = 1;
  double f = total ? (double)done / (double)total : 1.0;
  double el = t - c->t0, eta = f > 0 ? el * (1 - f) / f : -1;
  char sel[32], seta[32], tail[160];
  fmt_time(sel, sizeof sel, el);
  fmt_time(seta, sizeof seta, eta);
  int nt = snprintf(tail, sizeof tail, " %3.0f%% %zu/%zu %s, ~%s left", 100 * f, done, total, sel,
                    seta);
  if (nt < 0) return;
  const char *label = c->label ? c->label : "";
  if (!tty) {
    fprintf(stderr, "%.40s:%s\n", label, tail);
    fflush(stderr);
    if (done == total) c->last = -1; /* marks the end line as written */
    return;
  }
  int cols = term_cols() - 1, nl = (int)strlen(label);
  if (nl > 24) nl = 24;
  int w = cols - nl - 3 - nt; /* "label [bar]tail" */
  if (w > 30) w = 30;
  char bar[32];
  if (w >= 5) {
    int k = (int)(f * w);
    for (int i = 0; i < w; i++) bar[i] = i < k ? '#' : '.';
    bar[w] = '\0';
    fprintf(stderr, "\r%.*s [%s]%s", nl, label, bar, tail);
  } else { /* a narrow terminal: no bar */
    fprintf(stderr, "\r%.*s%.*s", nl, label, cols - nl > 0 ? cols - nl : 0, tail);
  }
  fprintf(stderr, "\033[K"); /* clear the rest of a longer previous line */
  fflush(stderr);
}

/* The quiet flag (flapdyn.quiet, -q), kept in the registry: the library
   hands it down with core._set_quiet whenever flapdyn.quiet is assigned,
   so the binding reads no field of the library's table. */
#define LFD_QUIET_KEY "flapdyn.quiet"

static int is_quiet(lua_State *L) {
  lua_getfield(L, LUA_REGISTRYINDEX, LFD_QUIET_KEY);
  int quiet = lua_toboolean(L, -1);
  lua_pop(L, 1);
  return quiet;
}

/* core._set_quiet(b): no progress bars while b is true */
static int p_set_quiet(lua_State *L) {
  luaL_checkany(L, 1);
  lua_pushboolean(L, lua_toboolean(L, 1));
  lua_setfield(L, LUA_REGISTRYINDEX, LFD_QUIET_KEY);
  return 0;
}

static int enabled(lua_State *L) {
  if (is_quiet(L)) return 0;
  int f = forced();
  if (f != 0) return f > 0;
  return isatty(STDERR_FILENO);
}

void lfd_progress_init(lua_State *L, flapdyn_progress *p, lfd_progress_ctx *ctx,
                       const char *label) {
  ctx->label = label;
  ctx->t0 = ctx->last = now();
  ctx->active = 0;
  p->ctx = ctx;
  p->fn = enabled(L) ? draw : NULL;
}

void lfd_progress_done(flapdyn_progress *p) {
  lfd_progress_ctx *c = p->ctx;
  if (p->fn != NULL && c != NULL && c->active && isatty(STDERR_FILENO)) {
    fprintf(stderr, "\r\033[K");
    fflush(stderr);
  }
  p->fn = NULL;
}

/* ------------------------------------------------------------ Lua objects */

typedef struct lprogress {
  lfd_progress_ctx ctx;
  flapdyn_progress p;
  size_t done, total;
  int closed;
  char label[48];
} lprogress;

/* self of bar:method(...), or an error that names the method and the value */
static lprogress *checkprogress(lua_State *L, const char *method) {
  lprogress *b = (lprogress *)luaL_testudata(L, 1, LFD_PROGRESS_MT);
  if (b == NULL)
    luaL_error(L, "Progress:%s: self is %s, expected a Progress (use bar:%s(...))", method,
               luaL_typename(L, 1), method);
  return b;
}

static size_t checkcount(lua_State *L, int idx, const char *fname, const char *what) {
  int isnum = 0;
  lua_Integer n = lua_tointegerx(L, idx, &isnum);
  if (!isnum || n < 0) {
    /* no luaL_tolstring: a __tostring metamethod could raise or yield */
    int t = lua_type(L, idx);
    const char *v = (t == LUA_TNUMBER || t == LUA_TSTRING) ? lua_tostring(L, idx)
                                                          : luaL_typename(L, idx);
    return (size_t)luaL_error(L, "bad argument #%d to '%s' (%s is %s, expected a non-negative integer)",
                              idx, fname, what, v);
  }
  return (size_t)n;
}

/* flapdyn.progress(label, total) */
static int p_new(lua_State *L) {
  size_t len;
  const char *label = luaL_checklstring(L, 1, &len);
  size_t total = checkcount(L, 2, "progress", "total");
  lprogress *b = (lprogress *)lua_newuserdatauv(L, sizeof *b, 0);
  memset(b, 0, sizeof *b);
  if (len >= sizeof b->label) len = sizeof b->label - 1;
  memcpy(b->label, label, len);
  b->label[len] = '\0';
  for (char *s = b->label; *s; s++)
    if ((unsigned char)*s < 32) *s = ' ';
  b->total = total;
  luaL_setmetatable(L, LFD_PROGRESS_MT);
  lfd_progress_init(L, &b->p, &b->ctx, b->label);
  return 1;
}

static void redraw(lprogress *b) {
  if (!b->closed && b->p.fn != NULL) b->p.fn(b->done, b->total, b->p.ctx);
}

/* bar:update(done) -> bar */
static int p_update(lua_State *L) {
  lprogress *b = checkprogress(L, "update");
  size_t n = checkcount(L, 2, "update", "done");
  b->done = n > b->total ? b->total : n;
  redraw(b);
  lua_settop(L, 1);
  return 1;
}

/* bar:step([n]) -> bar */
static int p_step(lua_State *L) {
  lprogress *b = checkprogress(L, "step");
  size_t n = lua_isnoneornil(L, 2) ? 1 : checkcount(L, 2, "step", "n");
  b->done = n > b->total - b->done ? b->total : b->done + n;
  redraw(b);
  lua_settop(L, 1);
  return 1;
}

/* bar:count() -> done, total */
static int p_count(lua_State *L) {
  lprogress *b = checkprogress(L, "count");
  lua_pushinteger(L, (lua_Integer)b->done);
  lua_pushinteger(L, (lua_Integer)b->total);
  return 2;
}

/* bar:done(): clear the bar (idempotent; also __close and __gc) */
static int p_done(lua_State *L) {
  lprogress *b = checkprogress(L, "done");
  if (!b->closed) {
    b->closed = 1;
    lfd_progress_done(&b->p);
  }
  return 0;
}

static int p_tostring(lua_State *L) {
  lprogress *b = checkprogress(L, "__tostring");
  lua_pushfstring(L, "Progress(%s: %I/%I%s)", b->label, (lua_Integer)b->done,
                  (lua_Integer)b->total, b->closed ? ", done" : "");
  return 1;
}

/* flapdyn.progress_enabled() -> true when bars are drawn here */
static int p_enabled(lua_State *L) {
  lua_pushboolean(L, enabled(L));
  return 1;
}

static const luaL_Reg p_meth[] = {
  {"update", p_update}, {"step", p_step}, {"count", p_count}, {"done", p_done}, {NULL, NULL}};
static const luaL_Reg p_meta[] = {
  {"__gc", p_done}, {"__close", p_done}, {"__tostring", p_tostring}, {NULL, NULL}};
static const luaL_Reg p_funcs[] = {
  {"progress", p_new}, {"progress_enabled", p_enabled}, {"_set_quiet", p_set_quiet},
  {NULL, NULL}};

void lflapdyn_open_progress(lua_State *L) {
  luaL_newmetatable(L, LFD_PROGRESS_MT);
  luaL_setfuncs(L, p_meta, 0);
  lua_newtable(L);
  luaL_setfuncs(L, p_meth, 0);
  lua_pushvalue(L, -1);
  lua_setfield(L, -3, "__index");
  lua_setfield(L, -2, "methods");
  lua_pop(L, 1);
  luaL_setfuncs(L, p_funcs, 0);
  /* core._methods.Progress, as for Matrix and Complex */
  if (lua_getfield(L, -1, "_methods") == LUA_TTABLE) {
    luaL_getmetatable(L, LFD_PROGRESS_MT);
    lua_getfield(L, -1, "methods");
    lua_setfield(L, -3, "Progress");
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}
