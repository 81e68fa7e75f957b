/* lflapdyn_insect.c -- Lua binding of the insect engine module (placeholder). */
#include "lflapdyn_aux.h"

void lflapdyn_open_insect(lua_State *L) { (void)L; }
