/* lflapdyn_sim.c -- Lua binding of the sim engine module (placeholder). */
#include "lflapdyn_aux.h"

void lflapdyn_open_sim(lua_State *L) { (void)L; }
