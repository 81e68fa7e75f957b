-- W3 flapdyn: LQR gains of the attitude model for the random diagonal weights
-- of the CSV (q1..q6, r1..r3); K = -R^-1 B'P (c = K x).  Checksum as
-- bench/w3_lqr.py: sum over solutions of sum |K_ij|, sub<S> over the first S.
-- usage: flapdyn w3_lqr.lua WEIGHTS.csv S1[,S2...]
-- Uses sys:lqr{Q = diag list, R = diag list} once per solution (one engine
-- call each: the control module has no batch entry), or the engine call
-- underneath (flapdyn.core._care) if sys:lqr is missing.
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local rows = B.read_csv(arg[1])
local subs = {}
for s in (arg[2] or ""):gmatch("%d+") do subs[#subs + 1] = math.tointeger(tonumber(s)) end
local sys = B.attitude_model()
local N = #rows

local function diag(r, a, b)
  local M = flapdyn.zeros(b - a + 1)
  for i = a, b do M[i - a + 1][i - a + 1] = r[i] end
  return M
end

local function absum(K)
  local s = 0
  local m, n = K:size()
  for i = 1, m do for j = 1, n do s = s + math.abs(K[i][j]) end end
  return s
end

local api, solve
if sys.lqr then
  api = "sys:lqr"
  solve = function(r)
    local K = sys:lqr{Q = {r[1], r[2], r[3], r[4], r[5], r[6]}, R = {r[7], r[8], r[9]}}
    return K
  end
else
  api = "core._care"
  local A, Bm = sys:A(), sys:B()
  local care = flapdyn.core._care
  solve = function(r)
    local _, K = care(A, Bm, diag(r, 1, 6), diag(r, 7, 9))
    return K
  end
end

solve(rows[1])                           -- warm-up
local per = {}
local t0 = B.now()
for i = 1, N do per[i] = absum(solve(rows[i])) end
local t = B.now() - t0
local sum = 0
for i = 1, N do sum = sum + per[i] end
local extra = {api = api, model = B.route}
for _, s in ipairs(subs) do
  local acc = 0
  for i = 1, math.min(s, N) do acc = acc + per[i] end
  extra["sub" .. s] = ("%.17g"):format(acc)
end
B.result(N, t, sum, extra)
