/*
 * lclock.c -- a wall clock for the flapdyn side of the benchmarks.
 *
 * Lua's os.clock() is process CPU time (summed over threads, so useless for
 * multi-threaded engine calls) and os.time() has 1 s resolution.  This tiny
 * C module gives CLOCK_MONOTONIC in seconds.  It is built by bench/run.sh as
 * a shared object and loaded by the bench scripts with require "bench_clock";
 * it links against nothing: flapdyn is linked with -Wl,-E, so the Lua API
 * symbols come from the flapdyn executable itself (as for any C module).
 */
#define _POSIX_C_SOURCE 200809L
#include <time.h>

#include <lauxlib.h>
#include <lua.h>

static int l_now(lua_State *L) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  lua_pushnumber(L, (lua_Number)ts.tv_sec + 1e-9 * (lua_Number)ts.tv_nsec);
  return 1;
}

int luaopen_bench_clock(lua_State *L);
int luaopen_bench_clock(lua_State *L) {
  static const luaL_Reg f[] = {{"now", l_now}, {NULL, NULL}};
  luaL_newlib(L, f);
  return 1;
}
