-- W1 flapdyn: spectral abscissa of the closed-loop attitude model over a
-- (k2, k4, k6) grid of -10^e, e = linspace(-5, 0, n) each.
-- usage: flapdyn w1_sweep.lua N_PER_GAIN [threads]
-- Uses sys:sweep{...} (C, threaded) when the control module provides it; else
-- a Lua loop of sys:feedback{...} + flapdyn.eig (one engine call per point:
-- the closest existing call, reported as api=eig-loop).
-- Timed: the sweep call.  Checksum: sum of spectral abscissae.
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local n = math.tointeger(tonumber(arg[1])) or 47
local threads = math.tointeger(tonumber(arg[2] or ""))
local sys = B.attitude_model()
local k = B.gains(n)
local N = n * n * n

local sum, t, api = 0, 0, nil
if sys.sweep then
  local spec = {gains = {k2 = k, k4 = k, k6 = k}, threads = threads, progress = false}
  sys:sweep{gains = {k2 = {k[1], k[2]}, k4 = {k[1]}, k6 = {k[1]}}, threads = threads, progress = false}
  local t0 = B.now()
  local res = sys:sweep(spec)
  t = B.now() - t0
  local a = res.abscissa
  local m = type(a) == "table" and #a or a:size()
  for i = 1, m do sum = sum + a[i] end
  api = "sweep"
else
  local eig = flapdyn.eig
  local t0 = B.now()
  for i2 = 1, n do
    for i4 = 1, n do
      for i6 = 1, n do
        local w = eig(sys:feedback{k2 = k[i2], k4 = k[i4], k6 = k[i6]}:A(), true)
        local amax = -math.huge
        for j = 1, #w do
          local re = type(w[j]) == "number" and w[j] or w[j].re
          if re > amax then amax = re end
        end
        sum = sum + amax
      end
    end
  end
  t = B.now() - t0
  api = "eig-loop"
end
B.result(N, t, sum, {api = api, model = B.route})
