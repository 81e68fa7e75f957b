/*
 * lflapdyn_insect.h -- for other binding files: read an Insect from Lua.
 *
 *   flapdyn_insect *s = lfd_checkinsect(L, idx);   -- the insect
 *   flapdyn_bem *b = lfd_newbem(L, idx);           -- its blade-element model
 *   flapdyn_bem *b = lfd_checkbem(L, idx);         -- a blade-element model
 *
 * lfd_checkinsect and lfd_newbem take, at idx, the engine object of an
 * Insect (a flapdyn.InsectModel userdata made by core._insect_new) and raise
 * for anything else or a closed one.  lfd_checkinsect pushes nothing; the
 * pointer lives as long as the userdata.  lfd_newbem builds the
 * blade-element model on first use (flapdyn_bem_init, once per insect; kept
 * with the insect), pushes it (a flapdyn.BladeElementModel userdata, which
 * keeps the model alive while it is referenced) and returns it.
 * lfd_checkbem returns the model of the BladeElementModel at idx, raising
 * for a closed one (its insect was closed).  With lfd_newbem and
 * flapdyn_bem_loads_force (flapdyn_bem.h) a simulation gets
 * wingbeat-resolved loads without any Lua call per step.
 */
#ifndef LFLAPDYN_INSECT_H
#define LFLAPDYN_INSECT_H

#include "lua.h"

#include "flapdyn_bem.h"
#include "flapdyn_insect.h"

flapdyn_insect *lfd_checkinsect(lua_State *L, int idx);
flapdyn_bem *lfd_newbem(lua_State *L, int idx);
flapdyn_bem *lfd_checkbem(lua_State *L, int idx);

#endif
