-- W5 flapdyn: stroke-averaged derivatives of many morphologies in one C batch
-- call (formulas, inputs and checksum: bench/w5_deriv.py).  Columns of the CSV
-- (rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi, n, Psi_a) are passed as
-- arrays; the engine recomputes the stroke factors only when (Phi, Psi_a)
-- change from one item to the next (adaptive GSL quadrature, rtol 1e-11).
-- usage: flapdyn w5_deriv.lua MORPH.csv [OUT.csv]
-- OUT.csv (written after the timing): the 10 derivatives per item, compared
-- item by item with the peer's by bench/harness.lua.
-- Uses flapdyn.derivatives_batch when the insect module provides it, else
-- the engine entry underneath it (flapdyn.core._derivatives_batch).
local here = arg[0]:match("^(.*)/") or "."
local B = dofile(here .. "/fd_common.lua")
local rows, names = B.read_csv(arg[1])
local N = #rows
local cols = {}
for j, name in ipairs(names) do
  local c = {}
  for i = 1, N do c[i] = rows[i][j] end
  cols[name] = c
end
-- the base insect: the paper's body (Eq. 1) and the first morphology; every
-- field given as an array overrides it per item
local P = B.paper
local base = {g = 9.81, Ixx = P.Ixx, Iyy = P.Iyy, Izz = P.Izz, Ixz = P.Ixz}
for j, name in ipairs(names) do base[name] = rows[1][j] end

local run, api
if flapdyn.derivatives_batch then
  api = "derivatives_batch"
  local ins = flapdyn.insect and select(2, pcall(flapdyn.insect, "paper"))
  if type(ins) == "table" then base = ins end
  run = function(c) return flapdyn.derivatives_batch(base, c) end
else
  api = "core._derivatives_batch"
  run = function(c) return flapdyn.core._derivatives_batch(base, c) end
end

local few = {}
for k, v in pairs(cols) do few[k] = {v[1], v[2]} end
run(few)                                 -- warm-up
local t0 = B.now()
local d = run(cols)
local t = B.now() - t0

local fields = {"Lp", "Mq", "Nr", "Xu", "Yv", "Zw", "Mu", "Lv", "L_dPhi", "M_barPhi"}
local sum = 0
for _, f in ipairs(fields) do
  local a = d[f]
  for i = 1, N do sum = sum + math.log(math.abs(a[i])) end
end
if arg[2] then
  local f = assert(io.open(arg[2], "w"))
  f:write(table.concat(fields, ","), "\n")
  for i = 1, N do
    local r = {}
    for j, fl in ipairs(fields) do r[j] = ("%.17g"):format(d[fl][i]) end
    f:write(table.concat(r, ","), "\n")
  end
  f:close()
end
B.result(N, t, sum, {api = api})
