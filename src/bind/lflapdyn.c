/*
 * lflapdyn.c -- luaopen_flapdyn_core: the C core module "flapdyn.core".
 *
 * Each binding file adds its functions to the module table; the Lua side
 * (lua/flapdyn/init.lua) wraps them into the public "flapdyn" library.
 */
#include "lflapdyn_aux.h"

int luaopen_flapdyn_core(lua_State *L) {
  lua_newtable(L);                /* core */
  lflapdyn_open_core(L);
  lflapdyn_open_insect(L);
  lflapdyn_open_ctrl(L);
  lflapdyn_open_sim(L);
  lflapdyn_open_progress(L);
  lflapdyn_open_batch(L);
  return 1;
}
