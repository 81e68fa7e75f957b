/*
 * lflapdyn_insect.h -- for other binding files: read an Insect from Lua.
 *
 *   flapdyn_insect *s = lfd_checkinsect(L, idx);   -- an Insect (flapdyn.insect)
 *   flapdyn_bem *b = lfd_newbem(L, idx);           -- its blade-element model
 *
 * Both accept, at idx, an Insect object or its validated "pack" (ins._pack),
 * push a userdata that owns the struct (so nothing leaks if a later call
 * raises) and return a pointer to it; bad input raises a Lua error naming the
 * field.  With lfd_newbem and flapdyn_bem_loads_force (flapdyn_bem.h) a
 * simulation gets wingbeat-resolved loads without any Lua call per step.
 */
#ifndef LFLAPDYN_INSECT_H
#define LFLAPDYN_INSECT_H

#include "lua.h"

#include "flapdyn_bem.h"
#include "flapdyn_insect.h"

flapdyn_insect *lfd_checkinsect(lua_State *L, int idx);
flapdyn_bem *lfd_newbem(lua_State *L, int idx);

#endif
