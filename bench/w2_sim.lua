-- W2 flapdyn: nonlinear 3-DOF closed-loop attitude runs in one C batch call
-- (the equations, inputs, tolerances and checksum are written out in
-- bench/w2_sim.py).  Model: inertia I (Eq. 1, Ixz entries negative),
-- D = diag(Lp, Mq, Nr), control torques G, gains K (Eq. 9) with
-- k2 = k4 = k6 = -1e-4; Dormand-Prince 8 (method lockstep: DOP853 over
-- groups of runs; or rk8pd per run), rtol 1e-9, atol 1e-12.
-- usage: flapdyn w2_sim.lua X0.csv S1[,S2...] [threads]
-- Prints sub<S> = the checksum of the first S runs, and nfev = the mean
-- right-hand-side evaluations per run (13 per accepted step of rk8pd).
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local rows = B.read_csv(arg[1])
local subs = {}
for s in (arg[2] or ""):gmatch("%d+") do subs[#subs + 1] = math.tointeger(tonumber(s)) end
local threads = math.tointeger(tonumber(arg[3] or "")) or 0
local P = B.paper
local k = -1e-4
local model = {
  I = {{P.Ixx, 0, -P.Ixz}, {0, P.Iyy, 0}, {-P.Ixz, 0, P.Izz}},
  D = {{P.Lp, 0, 0}, {0, P.Mq, 0}, {0, 0, P.Nr}},
  G = {{P.L_dPhi, 0, 0}, {0, 0, P.M_barPhi}, {0, P.N_dTheta, 0}},
  K = flapdyn.paper_gains {k2 = k, k4 = k, k6 = k},
  form = "euler",
}
local opts = {method = "rk8pd", rtol = 1e-9, atol = 1e-12}
local X0 = flapdyn.matrix(rows)
local N = #rows

local run, api
-- lockstep: groups of runs sharing one DOP853 step (12 evaluations per
-- step); FLAPDYN_W2_METHOD=rk8pd measures the per-run GSL path
local method = os.getenv("FLAPDYN_W2_METHOD") or "lockstep"
local per_step = method == "lockstep" and 12 or 13
if flapdyn.simulate_batch then
  -- the user's call: the paper insect (Eq. 1, Tables 3-4) as the body
  local body = B.paper
  if flapdyn.insect then
    local ok, ins = pcall(flapdyn.insect, "paper")
    if ok then body = ins end
  end
  api = "simulate_batch"
  run = function(x0, b)
    return flapdyn.simulate_batch {body = b or body, x0 = x0, t = 1, K = {k2 = k, k4 = k, k6 = k},
      form = "euler", method = method, rtol = 1e-9, atol = 1e-12, threads = threads}
  end
  -- an Insect body may be refused (its derivatives() carries the stroke
  -- factors in a field G, which simulate_batch reads as the control-torque
  -- matrix): then give the paper's numbers as a table, and say so
  if body ~= B.paper and not pcall(run, flapdyn.matrix {rows[1]}) then
    body = B.paper
    api = "simulate_batch:table-body(Insect-body-refused)"
  end
else
  api = "core._rot3_batch"
  run = function(x0)
    local Xf, _, _, steps = flapdyn.core._rot3_batch(model, x0, 0, 1, opts, threads, 0.02)
    return {final = Xf, steps = steps}
  end
end

run(flapdyn.matrix {rows[1]})          -- warm-up
local t0 = B.now()
local res = run(X0)
local t = B.now() - t0

local Xf = res.final
local per = {}
local sum = 0
for i = 1, N do
  local s = 0
  for j = 1, 6 do s = s + math.abs(Xf[i][j]) end
  per[i] = s
  sum = sum + s
end
local extra = {api = api, method = method, model = "paper", threads = threads == 0 and "all" or threads}
for _, s in ipairs(subs) do
  local acc = 0
  for i = 1, math.min(s, N) do acc = acc + per[i] end
  extra["sub" .. s] = ("%.17g"):format(acc)
end
local steps = res.steps
if steps then
  local tot = 0
  for i = 1, N do local s = steps[i]; tot = tot + (type(s) == "number" and s or s[1]) end
  extra.nfev = ("%.1f"):format(per_step * tot / N)
end
B.result(N, t, sum, extra)
