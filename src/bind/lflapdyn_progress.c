/* lflapdyn_progress.c -- a progress bar with a time estimate on stderr. */
#include <stdio.h>
#include <time.h>
#include <unistd.h>

#include "lflapdyn_aux.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void draw(void *vctx, size_t done, size_t total) {
  lfd_progress_ctx *c = vctx;
  double t = now();
  if (t - c->last < 0.1 && done < total) return;
  if (!c->active && t - c->t0 < 0.5) return; /* short loops draw nothing */
  c->last = t;
  c->active = 1;
  double f = total ? (double)done / (double)total : 1.0;
  int w = 30, k = (int)(f * w);
  char bar[64];
  for (int i = 0; i < w; i++) bar[i] = i < k ? '#' : '.';
  bar[w] = '\0';
  double el = t - c->t0, eta = f > 0 ? el * (1 - f) / f : 0;
  fprintf(stderr, "\r%s [%s] %3.0f%% %zu/%zu  %.1fs elapsed, ~%.1fs left ", c->label, bar,
          100 * f, done, total, el, eta);
  fflush(stderr);
}

void lfd_progress_init(lua_State *L, flapdyn_progress *p, lfd_progress_ctx *ctx,
                       const char *label) {
  int quiet = 0;
  if (lua_getglobal(L, "flapdyn") == LUA_TTABLE) {
    lua_getfield(L, -1, "quiet");
    quiet = lua_toboolean(L, -1);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  ctx->label = label;
  ctx->t0 = ctx->last = now();
  ctx->active = 0;
  p->ctx = ctx;
  p->fn = (!quiet && isatty(STDERR_FILENO)) ? draw : NULL;
}

void lfd_progress_done(flapdyn_progress *p) {
  lfd_progress_ctx *c = p->ctx;
  if (p->fn != NULL && c != NULL && c->active) {
    fprintf(stderr, "\r%*s\r", 100, "");
    fflush(stderr);
  }
  p->fn = NULL;
}
