-- bench/slow_paths.lua: the three slow paths of issue 15 (drosophila preset,
-- trimmed, p = 1 rad/s), CPU seconds (os.clock, one thread), median of R runs.
-- usage: flapdyn bench/slow_paths.lua [R]   (R = 5; any flapdyn since 724a0a9)
local R = math.tointeger(tonumber(arg[1])) or 5
local ins = flapdyn.insect("drosophila"):trim()
local x0 = {0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0}
local function med(f)
  local t = {}
  for i = 1, R do
    local c = os.clock(); f(); t[i] = os.clock() - c
  end
  table.sort(t)
  return t[(R + 1) // 2]
end
local w = med(function() flapdyn.simulate6{body = ins, x0 = x0, t = 0.2, loads = "wingbeat"} end)
local b = med(function() flapdyn.simulate6{body = ins, x0 = x0, t = 0.2, loads = "bem_average"} end)
local f = med(function() flapdyn.floquet_wingbeat(ins) end)
print(("simulate6 wingbeat t=0.2: %.4f s; bem_average t=0.2: %.4f s; floquet_wingbeat: %.4f s"):format(w, b, f))
