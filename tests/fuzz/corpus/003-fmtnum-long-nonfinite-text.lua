-- flapdyn.core._fmtnum(x, nonfinite) with a non-finite x and a replacement
-- text longer than the 64-byte stack buffer: snprintf truncated, but its
-- return value (the full length) was passed to lua_pushlstring, reading past
-- the buffer (ASan: stack-buffer-overflow in l_fmtnum, src/bind/lflapdyn_batch.c).
-- Found by the fuzzer (FUZZ_ONLY='^flapdyn%.core%._', seed 5, under ASan).
local flapdyn = ... or _G.flapdyn
local fmt = flapdyn.core._fmtnum
if not fmt then return end
local long = string.rep("x", 729)
assert(fmt(0 / 0, long) == long)
assert(fmt(1 / 0, long) == long)
assert(fmt(-1 / 0, string.rep("y", 64)) == string.rep("y", 64))
assert(fmt(1 / 0, "null") == "null")
assert(fmt(0.1) == "0.1")
