-- flapdyn.response: time responses: the general ODE integrator and exact LTI responses
-- (initial, step, impulse, lsim) by the matrix exponential.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local M = {}
local error = base.error -- usage errors at the user's line
local trajectory = require "flapdyn.trajectory"
local doc, isnum, argerr, uerror, call = base.doc, base.isnum, base.argerr, base.uerror, base.call
local fmt, matrix, new_traj = string.format, core.matrix, trajectory._new_trajectory
local StateSpace = ss.StateSpace
local checksys = ss._checksys
local methods = {}
M.methods = methods

----------------------------------------------------------------- time grids
local function time_grid(fname, T, npts, t0)
  t0 = t0 or 0
  if type(T) == "table" then
    if #T < 2 then argerr(fname, "times", T, "a list of at least 2 increasing times (s)") end
    return T
  end
  if not isnum(T) or T <= 0 then argerr(fname, "t", T, "an end time > 0 s or a list of times") end
  npts = npts or 1001
  if math.type(npts) ~= "integer" or npts < 2 or npts > 1000000 then
    argerr(fname, "n", npts, "an integer number of output points in 2..1e6")
  end
  local ts = {}
  for i = 0, npts - 1 do ts[i + 1] = t0 + T * i / (npts - 1) end
  return ts
end

-- the integration options (those ode_opts passes on): flapdyn.ode adds its
-- grid's, monodromy and floquet_wingbeat take these alone
local INTEG_KEYS = base.set {"method", "atol", "rtol", "h", "hmax", "max_steps"}
local ODE_KEYS = base.set {"n", "t0", "states"}
for k in pairs(INTEG_KEYS) do ODE_KEYS[k] = true end
local function ode_opts(spec)
  return {method = spec.method, atol = spec.atol, rtol = spec.rtol, h = spec.h, hmax = spec.hmax,
    max_steps = spec.max_steps}
end

----------------------------------------------------------------- general ODE
function M.ode(f, x0, t, opts)
  if type(f) ~= "function" then argerr("ode", "f", f, "a function f(t, x) returning dx/dt") end
  if type(x0) ~= "table" and getmetatable(x0) ~= nil and not pcall(function() return x0:size() end) then
    argerr("ode", "x0", x0, "a table of initial values")
  end
  opts = opts or {}
  if type(opts) ~= "table" then argerr("ode", "opts", opts, "a table {method =, rtol =, atol =, ...}") end
  base.check_options("ode", opts, ODE_KEYS, "opts")
  local ts = time_grid("ode", t, opts.n, opts.t0)
  local Y, stats = call("ode", core._ode, f, x0, ts, ode_opts(opts))
  local _, n = Y:size()
  local names = opts.states
  if names == nil then names = {}; for i = 1, n do names[i] = "x" .. i end end
  if type(names) ~= "table" or #names ~= n then
    argerr("ode", "states", names, fmt("a list of %d names", n))
  end
  return new_traj(ts, Y, names, nil, nil, nil, nil,
    {steps = stats.steps, rejected = stats.rejected, form = "ode " .. (opts.method or "rk8pd")})
end

----------------------------------------------------------------- LTI responses
local StateSpace = ss.StateSpace
local checksys = ss._checksys


local function lti_times(sys, fname, T, npts)
  if T == nil then T = call(fname, core._horizon, sys._A) end
  return time_grid(fname, T, npts or 1001)
end

-- the outputs y = C x + D c as extra columns (those not named as a state,
-- which are that state); without an input matrix U (initial, impulse) the
-- D term is left out (the impulse's D delta at t = 0 is not sampled)
local function lti_traj(sys, ts, X, U, kind)
  local C
  if U then C = U end
  local tr = new_traj(ts, X, sys.states, sys.state_units, C, C and sys.inputs, sys.input_units,
    {form = kind, system = sys, outputs = sys.outputs})
  local Y
  for i, s in ipairs(sys.outputs or {}) do
    if sys.index[s] == nil then
      if Y == nil then
        Y = X * sys._C:t()
        if U and sys._D then Y = Y + U * sys._D:t() end
      end
      tr.names[#tr.names + 1] = s
      tr.data[s] = Y:col(i)
      tr.units[s] = sys.output_units and sys.output_units[i]
      if rawget(tr, s) == nil and getmetatable(tr)[s] == nil then rawset(tr, s, tr.data[s]) end
    end
  end
  return tr
end
M._lti_traj = lti_traj -- also the discrete responses' (dtime.lua)

local function state_vector(sys, x0, fname)
  if x0 == nil then return nil end
  if type(x0) == "table" and getmetatable(x0) == nil and x0[1] == nil then
    local v = {}
    for i = 1, sys.n do v[i] = 0 end
    for k, val in pairs(x0) do
      local i = sys.index[k]
      if i == nil then argerr(fname, "x0 key", k, "a state name: " .. table.concat(sys.states, ", ")) end
      if not isnum(val) then argerr(fname, "x0." .. k, val, "a finite number") end
      v[i] = val
    end
    return v
  end
  return x0
end

local function input_index(sys, input, fname)
  if sys.m == 0 then uerror(fname .. ": the system has no inputs (B is missing)") end
  if input == nil then return 1 end
  if math.type(input) == "integer" and input >= 1 and input <= sys.m then return input end
  local i = sys.input_index[input]
  if i == nil then argerr(fname, "input", input, "an input name (" .. table.concat(sys.inputs, ", ")
    .. ") or index 1.." .. sys.m, 2) end
  return i
end
M._state_vector, M._input_index = state_vector, input_index -- dtime.lua too

-- the options of initial, step, impulse and lsim (continuous; discrete
-- systems take the sample count from T)
local RESP_KEYS = {initial = {n = 1}, step = {n = 1, x0 = 1}, impulse = {n = 1}, lsim = {method = 1}}
local DRESP_KEYS = {initial = {}, step = {x0 = 1}, impulse = {}, lsim = {}}
local function resp_opts(sys, fname, opts, what)
  opts = opts or {}
  if type(opts) ~= "table" then argerr(fname, "opts", opts, what) end
  return base.check_options(fname, opts, (sys.dt and DRESP_KEYS or RESP_KEYS)[fname], "opts")
end

function methods.initial(sys, x0, T, opts)
  checksys(sys, "initial")
  opts = resp_opts(sys, "initial", opts, "a table {n = }")
  if sys.dt then return require("flapdyn")._dinitial(sys, x0, T) end -- discrete: lua/flapdyn/dtime.lua
  local ts = lti_times(sys, "initial", T, opts.n)
  local X = call("initial", core._lsim, sys._A, nil, state_vector(sys, x0, "initial"), ts)
  return lti_traj(sys, ts, X, nil, "initial (expm)")
end

local function unit_input(sys, j, nt)
  local U = matrix(nt, sys.m, 0)
  for k = 1, nt do U[k][j] = 1 end
  return U
end

function methods.step(sys, input, T, opts)
  checksys(sys, "step")
  opts = resp_opts(sys, "step", opts, "a table {n = , x0 = }")
  if sys.dt then return require("flapdyn")._dstep(sys, input, T, opts) end -- discrete: lua/flapdyn/dtime.lua
  local j = input_index(sys, input, "step")
  local ts = lti_times(sys, "step", T, opts.n)
  local U = unit_input(sys, j, #ts)
  local X = call("step", core._lsim, sys._A, sys._B, state_vector(sys, opts.x0, "step"), ts, U, false)
  return lti_traj(sys, ts, X, U, "step (expm)")
end

function methods.impulse(sys, input, T, opts)
  checksys(sys, "impulse")
  opts = resp_opts(sys, "impulse", opts, "a table {n = }")
  if sys.dt then return require("flapdyn")._dimpulse(sys, input, T) end -- discrete: lua/flapdyn/dtime.lua
  local j = input_index(sys, input, "impulse")
  local ts = lti_times(sys, "impulse", T, opts.n)
  local x0 = {}
  for i = 1, sys.n do x0[i] = sys._B[i][j] end
  local X = call("impulse", core._lsim, sys._A, nil, x0, ts)
  return lti_traj(sys, ts, X, nil, "impulse (expm)")
end

function methods.lsim(sys, u, t, x0, opts)
  checksys(sys, "lsim")
  opts = resp_opts(sys, "lsim", opts, "a table {method = 'foh'|'zoh'}")
  if sys.dt then return require("flapdyn")._dlsim(sys, u, t, x0) end -- discrete: lua/flapdyn/dtime.lua
  if type(t) ~= "table" or #t < 2 then argerr("lsim", "t", t, "a list of at least 2 sample times (s)") end
  local method = opts.method or "foh"
  if method ~= "foh" and method ~= "zoh" then argerr("lsim", "method", method, "'foh' or 'zoh'") end
  if sys.m == 0 then uerror("lsim: the system has no inputs (B is missing)") end
  local U
  if type(u) == "function" then
    U = matrix(#t, sys.m, 0)
    for k = 1, #t do
      local v = u(t[k])
      if type(v) == "number" then v = {v} end
      if type(v) ~= "table" or #v ~= sys.m then
        argerr("lsim", fmt("u(%g)", t[k]), v, fmt("a table of %d inputs", sys.m))
      end
      for j = 1, sys.m do
        if not isnum(v[j]) then argerr("lsim", fmt("u(%g)[%d]", t[k], j), v[j], "a finite number") end
        U[k][j] = v[j]
      end
    end
  else
    local ok, r = pcall(matrix, u)
    if not ok then argerr("lsim", "u", u, fmt("a %d x %d matrix of samples (times x inputs) or a function u(t)", #t, sys.m)) end
    U = r
    if sys.m == 1 then
      local rr, cc = U:size()
      if rr == 1 and cc == #t then U = U:t() end
    end
  end
  local X = call("lsim", core._lsim, sys._A, sys._B, state_vector(sys, x0, "lsim"), t, U, method == "foh")
  return lti_traj(sys, t, X, U, "lsim " .. method .. " (expm)")
end

function methods.horizon(sys)
  checksys(sys, "horizon")
  return call("horizon", core._horizon, sys._A)
end


doc(core.expm, "flapdyn.expm", [=[
flapdyn.expm(A) -> Matrix
  The matrix exponential e^A of a square matrix, by scaling and squaring
  with the [13/13] Pade approximant (Higham 2005).]=])
doc(M.ode, "flapdyn.ode", [=[
flapdyn.ode(f, x0, t [, {method=, rtol=, atol=, h=, hmax=, max_steps=, n=, states=}]) -> Trajectory
  Integrate dx/dt = f(t, x) (f returns a table) from x0 at t0 = 0 to the end
  time t (n output points, default 1001) or through the list of times t.
  method: "rk8pd" (Dormand-Prince 8, default), "rkf45", "rkck", "dop853"
  (Dormand-Prince 8(5,3), output times by its dense output), "rk4" (fixed
  step h).  Error per step <= atol + rtol |x_i| (defaults 1e-10, 1e-8).
  Step-size failures and non-finite states are errors naming the time.]=])
doc(StateSpace.initial, "StateSpace:initial", [=[
sys:initial(x0 [, T | times [, {n =}]]) -> Trajectory
  Free response x(t) = e^{At} x0, exact (matrix exponential).  x0 is a list
  or a table keyed by state name.  T defaults to sys:horizon().]=])
doc(StateSpace.step, "StateSpace:step", "sys:step([input [, T | times [, {n=, x0=}]]]) -> Trajectory\n  Unit step in one input (name or index, default 1), exact.")
doc(StateSpace.impulse, "StateSpace:impulse", "sys:impulse([input [, T | times]]) -> Trajectory\n  Unit impulse response: x(0+) = B e_j, exact.")
doc(StateSpace.lsim, "StateSpace:lsim", [=[
sys:lsim(u, t [, x0 [, {method = "foh"|"zoh"}]]) -> Trajectory
  Response to sampled inputs u (a #t x m matrix, or a function u(t)) at the
  times t, exact between samples for linear ("foh", default) or held
  ("zoh") inputs.]=])
doc(StateSpace.horizon, "StateSpace:horizon", [=[
sys:horizon() -> T (s)
  Default response horizon: 5 time constants of the slowest decaying mode,
  at most 5 doubling times of a growing one, at least 3 periods of the
  slowest oscillation (if < 60 s); 10 s if all modes are marginal.]=])

M._ode_opts, M._time_grid, M._integ_keys = ode_opts, time_grid, INTEG_KEYS

return M
