-- fd_common.lua: shared helpers of the flapdyn side of the benchmarks
-- (bench/w*.lua).  Loaded with dofile(); returns a table.
--
-- The model is built the way a user builds it: from the "paper" insect preset
-- when flapdyn.insect and Insect:attitude_model exist, else from the paper's
-- numbers (Eq. 1, Tables 3-4) through flapdyn.attitude_model or flapdyn.ss.
-- The numbers are the same as in bench/peers.py and bench/fd_attitude.m.
local flapdyn = require "flapdyn"
local M = {}

-- wall clock (bench/lclock.c, built by bench/run.sh into $BENCH_TOOLS)
local tools = os.getenv("BENCH_TOOLS")
if tools then package.cpath = tools .. "/?.so;" .. package.cpath end
local ok, clock = pcall(require, "bench_clock")
if not ok then
  io.stderr:write("bench: bench_clock module not found (run through bench/run.sh)\n")
  os.exit(1)
end
M.now = clock.now

M.paper = {
  Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12,
  Lp = -7.55e-12, Mq = -3.77e-12, Nr = -26.55e-12,
  L_dPhi = 1.22e-8, M_barPhi = 1.63e-8, N_dTheta = 1.63e-8,
}

-- Which route built the model (printed in the RESULT line as api=...).
M.route = nil

function M.attitude_model()
  if flapdyn.insect and flapdyn.Insect and flapdyn.Insect.attitude_model then
    local okm, sys = pcall(function() return flapdyn.insect("paper"):attitude_model() end)
    if okm then M.route = "insect"; return sys end
  end
  if flapdyn.attitude_model then
    local okm, sys = pcall(flapdyn.attitude_model, M.paper)
    if okm then M.route = "attitude_model"; return sys end
  end
  local P = M.paper
  local det = P.Ixx * P.Izz - P.Ixz ^ 2
  local C1, C2, C3, C4 = P.Ixz / det, P.Ixx / det, 1 / P.Iyy, P.Izz / det
  M.route = "ss"
  return flapdyn.ss {
    A = {{C4 * P.Lp, 0, C1 * P.Nr, 0, 0, 0},
         {0, C3 * P.Mq, 0, 0, 0, 0},
         {C1 * P.Lp, 0, C2 * P.Nr, 0, 0, 0},
         {1, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0}},
    B = {{C4 * P.L_dPhi, C1 * P.N_dTheta, 0},
         {0, 0, C3 * P.M_barPhi},
         {C1 * P.L_dPhi, C2 * P.N_dTheta, 0},
         {0, 0, 0}, {0, 0, 0}, {0, 0, 0}},
    states = {"p", "q", "r", "phi", "theta", "psi"},
    inputs = {"dPhi", "dTheta", "barPhi"},
  }
end

-- W1 gain values: -10^e, e = linspace(-5, 0, n) (as bench/peers.py gain_grid)
function M.gains(n)
  local k = {}
  for i = 1, n do k[i] = -10 ^ (-5 + 5 * (i - 1) / (n - 1)) end
  return k
end

-- read a CSV written by bench/harness.lua: header row, then numbers
function M.read_csv(path)
  local f = assert(io.open(path))
  local header = f:read("l")
  local cols = {}
  for name in header:gmatch("[^,]+") do cols[#cols + 1] = name end
  local rows = {}
  for line in f:lines() do
    local r = {}
    for v in line:gmatch("[^,]+") do r[#r + 1] = tonumber(v) end
    rows[#rows + 1] = r
  end
  f:close()
  return rows, cols
end

function M.result(n, t, sum, extra)
  local parts = {("RESULT n=%d t=%.9g sum=%.17g"):format(n, t, sum)}
  for k, v in pairs(extra or {}) do parts[#parts + 1] = ("%s=%s"):format(k, tostring(v)) end
  print(table.concat(parts, " "))
  io.stdout:flush()
end

return M
