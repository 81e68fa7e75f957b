-- flapdyn._atomic_write(fname, path, text) with a non-string text: f:write
-- raised, and the temporary path.tmp... stayed behind (a Ctrl-C during a
-- large write would do the same).  Found by the fuzzer (270 stray files in
-- its scratch directory).  The writers in control.lua and sim.lua now pcall
-- the write and remove the temporary.
local flapdyn, real = ...
flapdyn = flapdyn or _G.flapdyn
local popen = (real or io).popen
if not flapdyn._atomic_write then return end
local p = popen("mktemp -d")
local dir = p:read("l")
p:close()
assert(dir and dir ~= "", "mktemp -d failed")
local ok = pcall(flapdyn._atomic_write, "fuzz", dir .. "/out.csv", {})
local ls = popen("ls -A '" .. dir .. "'")
local left = ls:read("a")
ls:close()
popen("rm -rf '" .. dir .. "'"):close()
assert(not ok, "a table was written as text")
assert(left == "", "temporary files left behind: " .. left)
