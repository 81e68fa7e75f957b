-- bench/w4_parse.lua: how much of flapdyn's start-up (W4) is compiling its
-- embedded Lua library, and what loading it as stripped bytecode would cost
-- instead (string.dump(f, true), as `luac -s` makes).  Run with Debian's Lua
-- (or flapdyn) from the checkout, with bench_clock on package.cpath:
--   lua5.4 -e 'package.cpath = "build/bench-tools/?.so;" .. package.cpath' bench/w4_parse.lua
-- Prints both times (best of 5); the difference is what precompiled bytecode
-- would save.
local c = require "bench_clock"
local srcs, bytes = {}, 0
for f in io.popen("ls lua/flapdyn/*.lua lua/flapdyn/species/*.lua"):lines() do
  local h = assert(io.open(f))
  srcs[#srcs + 1] = h:read("a")
  h:close()
  bytes = bytes + #srcs[#srcs]
end
local bcs = {}
for i, s in ipairs(srcs) do bcs[i] = string.dump(assert(load(s)), true) end
local tsrc, tbc = math.huge, math.huge   -- best of 5 each
for _ = 1, 5 do
  local t0 = c.now()
  for _, s in ipairs(srcs) do assert(load(s)) end
  tsrc = math.min(tsrc, c.now() - t0)
  t0 = c.now()
  for _, b in ipairs(bcs) do assert(load(b, "=bytecode", "b")) end
  tbc = math.min(tbc, c.now() - t0)
end
print(("compile %d library files (%d bytes) from source: %.2f ms; load them as stripped bytecode: %.2f ms")
  :format(#srcs, bytes, tsrc * 1e3, tbc * 1e3))
