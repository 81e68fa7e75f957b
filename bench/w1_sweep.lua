-- W1 flapdyn: spectral abscissa of the closed-loop attitude model over a
-- (k2, k4, k6) grid of -10^e, e = linspace(-5, 0, n) each.
-- usage: flapdyn w1_sweep.lua N_PER_GAIN [threads]
-- Uses sys:sweep{...} (C, threaded) when the control module provides it; else
-- the engine entry underneath it (flapdyn.core._sweep, api=core._sweep); else a
-- Lua loop of sys:feedback{...} + flapdyn.eig (api=eig-loop).
-- Timed: the sweep call.  Checksum: sum of spectral abscissae.
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local n = math.tointeger(tonumber(arg[1])) or 47
local threads = math.tointeger(tonumber(arg[2] or ""))
local sys = B.attitude_model()
local k = B.gains(n)
local N = n * n * n

local sum, t, api = 0, 0, nil
local function total(a)
  local m = type(a) == "table" and #a or a:size()
  local acc = 0
  for i = 1, m do
    local v = a[i]
    acc = acc + (type(v) == "number" and v or v[1])
  end
  return acc
end
if sys.sweep then
  local spec = {gains = {k2 = k, k4 = k, k6 = k}, order = {"k2", "k4", "k6"}, threads = threads}
  sys:sweep{gains = {k2 = {k[1], k[2]}, k4 = {k[1]}, k6 = {k[1]}}, order = {"k2", "k4", "k6"}, threads = threads}
  local t0 = B.now()
  local res = sys:sweep(spec)
  t = B.now() - t0
  sum = total(res.abscissa)
  api = "sweep"
  threads = res.info and res.info.threads or threads
elseif flapdyn.core._sweep then
  -- the engine entry under sys:sweep: A(k) = A + k2 D2 + k4 D4 + k6 D6 with
  -- D = B S (S: the gain's entry of K), the first gain varying slowest
  local A, Bm = sys:A(), sys:B()
  local function dir(input, state)
    local D = flapdyn.zeros(6, 6)
    for i = 1, 6 do D[i][state] = Bm[i][input] end
    return D
  end
  local D2, D4, D6 = dir(1, 4), dir(3, 5), dir(2, 6)
  flapdyn.core._sweep(A, {D2, D4, D6}, {{k[1]}, {k[1]}, {k[1]}}, threads or 0)
  local t0 = B.now()
  local _, _, a = flapdyn.core._sweep(A, {D2, D4, D6}, {k, k, k}, threads or 0)
  t = B.now() - t0
  sum = total(a)
  api = "core._sweep"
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
B.result(N, t, sum, {api = api, model = B.route, threads = threads or "all"})
