-- W6, W7, W8 flapdyn side: the blade-element model of both wings on the
-- 6-DOF body (peer: bench/w6_bem.py, which documents the model and the
-- checksums).  Inputs: a CSV written by bench/harness.lua, one insect per row
-- (mass, g, Ixx, Iyy, Izz, Ixz, l1, xh, R, cbar, r1, r2, Phi, n, Psi_a, rho
-- [, 12 initial states, 3 x 12 gains K]).
-- usage:
--   flapdyn w6_bem.lua sim INSECT.csv BEATS S         W6: BEATS wingbeats (sub<S> after S)
--   flapdyn w6_bem.lua floquet INSECTS.csv S [THREADS|loop]   W7: floquet_batch (or a loop)
--   flapdyn w6_bem.lua jac INSECTS.csv S               W8: ins:linearise() per insect
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local fd = flapdyn
local mode, path = arg[1], arg[2]
local rows = B.read_csv(path)
local base = fd.insect("paper")

local function insect(r)
  return base:with {mass = r[1], g = r[2], Ixx = r[3], Iyy = r[4], Izz = r[5], Ixz = r[6], l1 = r[7],
    R = r[9], cbar = r[10], r1 = r[11], r2 = r[12], Phi = r[13], n = r[14], Psi_a = r[15], rho = r[16]}
end

if mode == "sim" then
  local beats, S = math.tointeger(tonumber(arg[3])), math.tointeger(tonumber(arg[4]))
  local r = rows[1]
  local ins = insect(r)
  local x0, K = {}, fd.zeros(3, 12)
  for i = 1, 12 do x0[i] = r[16 + i] end
  for i = 1, 3 do for j = 1, 12 do K[i][j] = r[28 + 12 * (i - 1) + j] end end
  local Tb = 1 / ins.n
  local ts = {}
  for k = 0, beats do ts[k + 1] = k * Tb end
  local spec = {body = ins, x0 = x0, t = ts, loads = "wingbeat", K = K, rtol = 1e-9, atol = 1e-12}
  local t0 = B.now()
  local tr = fd.simulate6(spec)
  local t = B.now() - t0
  local function ck(k)
    local s = 0
    for i = 4, 11 do s = s + math.abs(tr[fd.STATES12[i]][k]) end
    return s
  end
  -- simulate6's default dop853: 12 evaluations per accepted step (the 13th
  -- is the next step's first), 11 per rejected one, 3 more in a step that
  -- holds an output time (at most one per wingbeat here), 4 more in a step
  -- that ends at a located switch (the dense output and the restart)
  B.result(beats, t, ck(beats + 1), {["sub" .. S] = ("%.17g"):format(ck(S + 1)),
    nfev = ("%.1f"):format((12 * tr.steps + 11 * tr.rejected + 3 * beats + 4 * (tr.events or 0)) / beats),
    api = "simulate6"})
elseif mode == "floquet" then
  local S = math.tointeger(tonumber(arg[3]))
  local how = arg[4] or "0"
  local list = {}
  for i, r in ipairs(rows) do list[i] = insect(r) end
  local t0 = B.now()
  local res
  if how == "loop" then
    res = {}
    for i, ins in ipairs(list) do res[i] = fd.floquet_wingbeat(ins) end
  else
    res = fd.floquet_batch(list, {threads = math.tointeger(tonumber(how))})
  end
  local t = B.now() - t0
  local sum, sub = 0, 0
  for i, r in ipairs(res) do
    for k = 1, 8 do sum = sum + r.multipliers[k]:abs() end
    if i == S then sub = sum end
  end
  B.result(#list, t, sum, {["sub" .. S] = ("%.17g"):format(sub),
    api = how == "loop" and "floquet_wingbeat-loop" or "floquet_batch"})
elseif mode == "jac" then
  local S = math.tointeger(tonumber(arg[3]))
  local list = {}
  for i, r in ipairs(rows) do list[i] = insect(r) end
  local t0 = B.now()
  local J = {}
  for i, ins in ipairs(list) do J[i] = ins:linearise().J end
  local t = B.now() - t0
  local sum, sub = 0, 0
  for i, Ji in ipairs(J) do
    for c = 1, 9 do
      local mx = 0
      for o = 1, 6 do mx = math.max(mx, math.abs(Ji[o][c])) end
      for o = 1, 6 do sum = sum + math.abs(Ji[o][c]) / math.max(mx, 1e-300) end
    end
    if i == S then sub = sum end
  end
  B.result(#list, t, sum, {["sub" .. S] = ("%.17g"):format(sub), api = "linearise"})
else
  io.stderr:write("usage: flapdyn w6_bem.lua sim|floquet|jac CSV ...\n")
  os.exit(2)
end
