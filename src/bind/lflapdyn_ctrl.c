/* lflapdyn_ctrl.c -- Lua binding of the ctrl engine module (placeholder). */
#include "lflapdyn_aux.h"

void lflapdyn_open_ctrl(lua_State *L) { (void)L; }
