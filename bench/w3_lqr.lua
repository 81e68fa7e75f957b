-- W3 flapdyn: LQR gains of the attitude model for the random diagonal weights
-- of the CSV (q1..q6, r1..r3); K = -R^-1 B'P (c = K x).  Checksum as
-- bench/w3_lqr.py: sum over solutions of sum |K_ij|, sub<S> over the first S.
-- usage: flapdyn w3_lqr.lua WEIGHTS.csv S1[,S2...] [batch|loop] [threads]
--   batch (default): one sys:lqr_batch{Q = rows, R = rows} call (C, threads);
--   loop: sys:lqr{Q = diag list, R = diag list} once per solution.
-- Without sys:lqr_batch, batch falls back to the loop; without sys:lqr the
-- loop calls the engine entry underneath (flapdyn.core._care).
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local rows = B.read_csv(arg[1])
local subs = {}
for s in (arg[2] or ""):gmatch("%d+") do subs[#subs + 1] = math.tointeger(tonumber(s)) end
local mode = arg[3] or "batch"
local threads = math.tointeger(tonumber(arg[4] or "")) or 0
local sys = B.attitude_model()
local N = #rows
local per = {}
local api, t

if mode == "batch" and sys.lqr_batch then
  api = "lqr_batch"
  local Q, R = flapdyn.zeros(N, 6), flapdyn.zeros(N, 3)
  for i = 1, N do
    local r, q, rr = rows[i], Q[i], R[i]
    for j = 1, 6 do q[j] = r[j] end
    for j = 1, 3 do rr[j] = r[6 + j] end
  end
  local Q1 = {} -- warm-up call on one item
  for j = 1, 6 do Q1[j] = rows[1][j] end
  sys:lqr_batch{Q = {Q1}, R = {{rows[1][7], rows[1][8], rows[1][9]}}, threads = threads}
  local t0 = B.now()
  local res = sys:lqr_batch{Q = Q, R = R, threads = threads}
  t = B.now() - t0
  local Ks = res.Ks
  for i = 1, N do
    local s, row = 0, Ks[i]
    for j = 1, 18 do s = s + math.abs(row[j]) end
    per[i] = s
  end
else
  local function diag(r, a, b)
    local M = flapdyn.zeros(b - a + 1)
    for i = a, b do M[i - a + 1][i - a + 1] = r[i] end
    return M
  end
  local solve
  if sys.lqr then
    api = "sys:lqr-loop"
    solve = function(r)
      return (sys:lqr{Q = {r[1], r[2], r[3], r[4], r[5], r[6]}, R = {r[7], r[8], r[9]}})
    end
  else
    api = "core._care-loop"
    local A, Bm, care = sys:A(), sys:B(), flapdyn.core._care
    solve = function(r)
      local _, K = care(A, Bm, diag(r, 1, 6), diag(r, 7, 9))
      return K
    end
  end
  local function absum(K)
    local s = 0
    local m, n = K:size()
    for i = 1, m do for j = 1, n do s = s + math.abs(K[i][j]) end end
    return s
  end
  solve(rows[1])                         -- warm-up
  local Ks = {}
  local t0 = B.now()
  for i = 1, N do Ks[i] = solve(rows[i]) end
  t = B.now() - t0
  for i = 1, N do per[i] = absum(Ks[i]) end
  threads = 1
end

local sum = 0
for i = 1, N do sum = sum + per[i] end
local extra = {api = api, model = B.route, threads = threads == 0 and "all" or threads}
for _, s in ipairs(subs) do
  local acc = 0
  for i = 1, math.min(s, N) do acc = acc + per[i] end
  extra["sub" .. s] = ("%.17g"):format(acc)
end
B.result(N, t, sum, extra)
