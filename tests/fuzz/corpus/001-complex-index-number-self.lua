-- Complex's __index called with a plain number as self and a non-string key:
-- c_index looked up the metatable of the number (none) and lua_rawget on
-- whatever was on the stack -> segfault.  Found by the fuzzer, seed 12345.
local flapdyn = ... or _G.flapdyn
local idx = getmetatable(flapdyn.complex(1, 2)).__index
pcall(idx, 2, {none = 2147483647})
pcall(idx, 2, "abs")
pcall(idx, 2, "re")
assert(idx(flapdyn.complex(1, 2), "re") == 1)
