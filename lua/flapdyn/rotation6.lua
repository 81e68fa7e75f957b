-- flapdyn.rotation6: 6-DOF flight (wingbeat-resolved or averaged) and the wingbeat Floquet
-- analysis, single and batch.
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local M = {}
local error = base.error -- usage errors at the user's line
local core = require "flapdyn.core"
local trajectory = require "flapdyn.trajectory"
local response = require "flapdyn.response"
local rotation = require "flapdyn.rotation"
local insect = require "flapdyn.insect"
local doc, isnum, argerr, uerror, call, clean = base.doc, base.isnum, base.argerr, base.uerror, base.call, base.clean
local fmt, matrix, new_traj = string.format, core.matrix, trajectory._new_trajectory
local time_grid = response._time_grid
-- 6-DOF runs integrate by default with dop853: its dense output gives the
-- output times without stepping to them (a 1001-point grid or one point per
-- wingbeat costs no steps), and it needs fewer right-hand sides than rk8pd
-- across the blade-element loads' switches (one home for this default)
local function ode_opts(spec)
  local o = response._ode_opts(spec)
  o.method = o.method or "dop853"
  return o
end
local CONTROLS, CTRL_UNITS = trajectory._CONTROLS, trajectory._CTRL_UNITS
local body_params, check_keys, saturation, tomat, vec3 = rotation._body_params, rotation._check_keys, rotation._saturation, rotation._tomat, rotation._vec3

----------------------------------------------------------------- 6 DOF
local STATES12 = {"x", "y", "z", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi"}
local UNITS12 = {x = "m", y = "m", z = "m", u = "m/s", v = "m/s", w = "m/s", p = "rad/s",
  q = "rad/s", r = "rad/s", phi = "rad", theta = "rad", psi = "rad"}
M.STATES12 = STATES12

local function is_insect(b) return insect._engine(b) ~= nil end

-- the engine's numbers of Insect b (raises for a closed one)
local function insect_nums(fname, b, what)
  if insect._closed(b) then
    uerror(fmt("%s: %s is a closed Insect (ins:close() was called)", fname, what or "body"))
  end
  return core._insect_numbers(insect._engine(b))
end

--- 6-DOF model table for the C engine (core._rot6_model builds it once into
--- a flapdyn.Rot6Model, which every run takes).
local function rot6_model(fname, spec)
  local b = spec.body
  local bp = body_params(fname, b)
  local d = bp.derivatives
  local mass, g
  if is_insect(b) then
    local p = insect_nums(fname, b)
    mass, g = p.mass, p.g
  else mass, g = b and b.mass, (b and b.g) or base.defaults.g end
  if not isnum(mass) or mass <= 0 then argerr(fname, "body.mass", mass, "a mass > 0 kg", 2) end
  if not isnum(g) or g < 0 then argerr(fname, "body.g", g, "gravity >= 0 m/s^2", 2) end
  local loads = spec.loads or "derivatives"
  if loads ~= "derivatives" and loads ~= "wingbeat" and loads ~= "bem_average" then
    argerr(fname, "loads", loads, "'derivatives', 'bem_average' or 'wingbeat'", 2)
  end
  local m = {mass = mass, g = g, I = bp.I, loads = loads}
  if loads ~= "derivatives" then
    if not is_insect(b) then argerr(fname, "body", b, "an Insect (flapdyn.insect) for blade-element loads", 2) end
    m.insect = insect._engine(b)
  else
    local function get(k)
      local v = d[k]
      if v == nil then return 0 end
      if not isnum(v) then argerr(fname, "body." .. k, v, "a finite derivative (SI)", 3) end
      return v
    end
    m.F0 = {0, 0, mass * g, 0, 0, 0} -- hover trim: lift = weight
    local D, G = bp.D, bp.G
    m.Dv = {
      {get "Xu", 0, 0, 0, 0, 0},
      {0, get "Yv", 0, 0, 0, 0},
      {0, 0, get "Zw", 0, 0, 0},
      {0, get "Lv", 0, D[1][1], D[1][2], D[1][3]},
      {get "Mu", 0, 0, D[2][1], D[2][2], D[2][3]},
      {0, 0, 0, D[3][1], D[3][2], D[3][3]},
    }
    m.Dc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, G:row(1), G:row(2), G:row(3)}
  end
  if spec.K ~= nil then
    local K = spec.K
    if type(K) == "table" and getmetatable(K) == nil and K[1] == nil then
      local ok, k6 = pcall(ss.paper_gains, K)
      if not ok then uerror(fname .. ": K: " .. clean(k6)) end
      -- attitude gains (p, q, r, phi, theta, psi) -> columns 7..12
      local K12 = matrix(3, 12, 0)
      for i = 1, 3 do for j = 1, 6 do K12[i][6 + j] = k6[i][j] end end
      m.K = K12
    else
      m.K = tomat(fname, "K", K, 3, 12)
    end
  end
  m.c0 = vec3(fname, "c0", spec.c0)
  m.cmin, m.cmax = saturation(fname, spec.saturation)
  return m
end

local SIM6_KEYS = {body = 1, x0 = 1, position0 = 1, velocity0 = 1, omega0 = 1, omega0_deg = 1,
  angles0 = 1, angles0_deg = 1, t = 1, n = 1, t0 = 1, loads = 1, K = 1, c0 = 1, saturation = 1,
  method = 1, rtol = 1, atol = 1, h = 1, hmax = 1, max_steps = 1, per_beat = 1}

local function x0_12(fname, spec)
  if spec.x0 ~= nil then
    if type(spec.x0) ~= "table" or #spec.x0 ~= 12 then
      argerr(fname, "x0", spec.x0, "a table of 12 numbers (x, y, z, u, v, w, p, q, r, phi, theta, psi)", 2)
    end
    local x = {}
    for i = 1, 12 do
      if not isnum(spec.x0[i]) then argerr(fname, fmt("x0[%d]", i), spec.x0[i], "a finite number", 2) end
      x[i] = spec.x0[i]
    end
    return x
  end
  local pos = vec3(fname, "position0", spec.position0) or {0, 0, 0}
  local vel = vec3(fname, "velocity0", spec.velocity0) or {0, 0, 0}
  local w = vec3(fname, "omega0", spec.omega0) or vec3(fname, "omega0_deg", spec.omega0_deg, true) or {0, 0, 0}
  local a = vec3(fname, "angles0", spec.angles0) or vec3(fname, "angles0_deg", spec.angles0_deg, true) or {0, 0, 0}
  return {pos[1], pos[2], pos[3], vel[1], vel[2], vel[3], w[1], w[2], w[3], a[1], a[2], a[3]}
end

function M.simulate6(spec)
  if type(spec) ~= "table" then argerr("simulate6", "argument", spec, "a table {body = ..., t = ...}") end
  check_keys("simulate6", spec, SIM6_KEYS)
  local m = rot6_model("simulate6", spec)
  local x0 = x0_12("simulate6", spec)
  local ts
  if spec.per_beat then
    if not is_insect(spec.body) then argerr("simulate6", "body", spec.body, "an Insect (per_beat needs the wingbeat period)") end
    local Tb = 1 / insect_nums("simulate6", spec.body).n
    local T = spec.t or 1
    if not isnum(T) or T <= 0 then argerr("simulate6", "t", T, "an end time > 0 s") end
    local nb = math.floor(T / Tb + 1e-9)
    if nb < 1 or nb > 1e6 then argerr("simulate6", "t", T, "at least one wingbeat and at most 1e6") end
    ts = {}
    for k = 0, nb do ts[k + 1] = (spec.t0 or 0) + k * Tb end
  else
    ts = time_grid("simulate6", spec.t or 1, spec.n, spec.t0)
  end
  local model <close> = call("simulate6", core._rot6_model, m)
  local X, C, stats = call("simulate6", core._rot6, model, x0, ts, ode_opts(spec))
  local ctrl = m.K or m.c0 or m.cmin
  return new_traj(ts, X, STATES12, UNITS12, ctrl and C or nil, ctrl and CONTROLS or nil, CTRL_UNITS,
    {form = "6-DOF " .. m.loads, steps = stats.steps, rejected = stats.rejected, events = stats.events,
      x0 = x0})
end

----------------------------------------------------------------- wingbeat Floquet
local FloquetResult = {}
FloquetResult.__index = FloquetResult
FloquetResult.__name = "flapdyn.FloquetResult"
M.FloquetResult = FloquetResult

-- the integration options of floquet_wingbeat (and, with threads and
-- stop_on_error, of floquet_batch)
local FW_KEYS = response._integ_keys

function M.floquet_wingbeat(ins, opts)
  if not is_insect(ins) then argerr("floquet_wingbeat", "insect", ins, "an Insect (flapdyn.insect)") end
  opts = opts or {}
  if type(opts) ~= "table" then argerr("floquet_wingbeat", "opts", opts, "a table {rtol =, atol =}") end
  check_keys("floquet_wingbeat", opts, FW_KEYS)
  local p = insect_nums("floquet_wingbeat", ins, "insect")
  local o = response._ode_opts(opts) -- rk8pd (the shooting's nt = 2 has nothing to interpolate)
  o.rtol, o.atol = o.rtol or 1e-11, o.atol or 1e-14
  o.max_steps = o.max_steps or 1000000
  local model <close> = call("floquet_wingbeat", core._rot6_model,
    {mass = p.mass, g = p.g, I = ins:inertia(), insect = insect._engine(ins), loads = "wingbeat"})
  local r = call("floquet_wingbeat", core._wingbeat_floquet, model, o)
  r.n = p.n
  return setmetatable(r, FloquetResult)
end

local FB_KEYS = {threads = 1, stop_on_error = 1}
for k in pairs(FW_KEYS) do FB_KEYS[k] = 1 end

-- the batch options shared by floquet_batch and simulate6_batch
local function batch_threads(fname, spec)
  local th = spec.threads or 0 -- checked by the engine (flapdyn_par_threads)
  if spec.stop_on_error ~= nil and type(spec.stop_on_error) ~= "boolean" then
    argerr(fname, "stop_on_error", spec.stop_on_error, "a boolean", 3)
  end
  return th, not spec.stop_on_error
end

local function warn_failed(fname, failed, n, what)
  if #failed > 0 then
    local f1 = failed[1]
    base.warn(fmt("%s: %d of %d %s failed (first: %s %d, %s); see result.failed",
      fname, #failed, n, what, what:sub(1, -2), f1.index, f1.error))
  end
end

function M.floquet_batch(insects, opts)
  if type(insects) ~= "table" or getmetatable(insects) ~= nil or #insects < 1 then
    argerr("floquet_batch", "insects", insects, "a list of Insects (flapdyn.insect)")
  end
  opts = opts or {}
  if type(opts) ~= "table" then argerr("floquet_batch", "opts", opts, "a table {threads =, rtol =, atol =, ...}") end
  check_keys("floquet_batch", opts, FB_KEYS)
  local th, keep = batch_threads("floquet_batch", opts)
  local models, freq = {}, {}
  for i, ins in ipairs(insects) do
    if not is_insect(ins) then argerr("floquet_batch", fmt("insects[%d]", i), ins, "an Insect (flapdyn.insect)") end
    local p = insect_nums("floquet_batch", ins, fmt("insects[%d]", i))
    models[i] = call("floquet_batch", core._rot6_model, {mass = p.mass, g = p.g, I = ins:inertia(),
      insect = insect._engine(ins), loads = "wingbeat"})
    freq[i] = p.n
  end
  local o = response._ode_opts(opts) -- rk8pd, as floquet_wingbeat
  o.rtol, o.atol = o.rtol or 1e-11, o.atol or 1e-14
  o.max_steps = o.max_steps or 1000000
  local res, failed = call("floquet_batch", core._wingbeat_floquet_batch, models, o, th, keep)
  for i, r in ipairs(res) do
    if r then
      r.n = freq[i]
      setmetatable(r, FloquetResult)
    end
  end
  res.failed = failed
  warn_failed("floquet_batch", failed, #insects, "insects")
  return res
end

local Batch6 = {}
Batch6.__index = Batch6
Batch6.__name = "flapdyn.Batch6Result"
M.Batch6Result = Batch6

local SIM6B_KEYS = {body = 1, x0 = 1, t = 1, t0 = 1, loads = 1, K = 1, c0 = 1, saturation = 1,
  method = 1, rtol = 1, atol = 1, h = 1, hmax = 1, max_steps = 1, threads = 1, stop_on_error = 1}

function M.simulate6_batch(spec)
  if type(spec) ~= "table" then argerr("simulate6_batch", "argument", spec, "a table {body =, x0 = Matrix N x 12, t = ...}") end
  check_keys("simulate6_batch", spec, SIM6B_KEYS)
  local m = rot6_model("simulate6_batch", spec)
  local ok, M0 = pcall(matrix, spec.x0)
  if not ok then argerr("simulate6_batch", "x0", spec.x0, "an N x 12 matrix of initial states (x, y, z, u, v, w, p, q, r, phi, theta, psi)") end
  local _, c = M0:size()
  if c ~= 12 then argerr("simulate6_batch", "x0", fmt("%dx%d", M0:size()), "an N x 12 matrix") end
  local T = spec.t or 1
  if not isnum(T) or T <= 0 then argerr("simulate6_batch", "t", T, "an end time > 0 s") end
  local t0 = spec.t0 or 0
  if not isnum(t0) then argerr("simulate6_batch", "t0", t0, "a start time (s)") end
  local th, keep = batch_threads("simulate6_batch", spec)
  local model <close> = call("simulate6_batch", core._rot6_model, m)
  local Xf, ns, failed = call("simulate6_batch", core._rot6_batch, model, M0, t0, t0 + T, ode_opts(spec), th, keep)
  for _, f in ipairs(failed) do f.x0 = M0:row(f.index) end
  local res = setmetatable({x0 = M0, final = Xf, steps = ns:col(1), t = T, t0 = t0, loads = m.loads,
    failed = failed}, Batch6)
  warn_failed("simulate6_batch", failed, #res.steps, "runs")
  return res
end

function Batch6.__tostring(r)
  if type(rawget(r, "steps")) ~= "table" or type(rawget(r, "t")) ~= "number" then return "Batch6Result (empty or broken)" end
  local s = fmt("Batch6Result: %d runs to t = %g s (6-DOF %s)", #r.steps, r.t, tostring(r.loads))
  local failed = rawget(r, "failed")
  if type(failed) == "table" and #failed > 0 then s = s .. fmt("\nfailed: %d runs (NaN rows; see .failed)", #failed) end
  return s
end

function FloquetResult.__tostring(r)
  if type(rawget(r, "T")) ~= "number" or type(rawget(r, "exponents")) ~= "table" or
    type(rawget(r, "averaged")) ~= "table" or type(rawget(r, "multipliers")) ~= "table" then
    return "FloquetResult (empty or broken)"
  end
  local out = {fmt("Floquet analysis of the hover orbit, n = %.6g Hz (T = %.6g ms), %d Newton steps, residual %.2g",
    r.n, r.T * 1e3, r.iterations, r.residual),
    fmt("%4s  %-26s %-24s %-24s", "", "multiplier", "exponent (1/s)", "averaged eigenvalue (1/s)")}
  -- both lists are in flapdyn.eig order (real part ascending)
  for i, e in ipairs(r.exponents) do
    out[#out + 1] = fmt("%4d  %-26s %-24s %-24s", i, tostring(r.multipliers[i]), tostring(e),
      tostring(r.averaged[i]))
  end
  return table.concat(out, "\n")
end


doc(M.simulate6, "flapdyn.simulate6", [=[
flapdyn.simulate6{body =, x0 = {12} | position0=, velocity0=, omega0=, angles0=, t =, loads =, ...} -> Trajectory
  6-DOF flight, 12 states (x, y, z, u, v, w, p, q, r, phi, theta, psi):
  m (v' + w x v) = F + m g_b, I w' = M - w x I w, ZYX kinematics, position in
  the inertial frame (z up).  loads: "derivatives" (default: hover trim
  lift = m g plus the stroke-averaged derivatives of body:derivatives()),
  "bem_average" (stroke-averaged blade-element loads) or "wingbeat"
  (instantaneous blade-element loads; per_beat = true samples once per
  wingbeat).  K: 3x12 matrix or attitude gains {k1..k6}; c0, saturation,
  method, rtol, atol, h, hmax as flapdyn.simulate, but method defaults to
  "dop853" (output times by its dense output).]=])
doc(M.floquet_batch, "flapdyn.floquet_batch", [=[
flapdyn.floquet_batch({ins, ...} [, {threads = 0, rtol = 1e-11, atol = 1e-14, stop_on_error = false}]) -> {result, ...}
  flapdyn.floquet_wingbeat for a list of Insects, in C over all cores
  (threads; 0 = every online CPU).  Entry i is the FloquetResult of
  insect i (false if it failed: listed in .failed {index =, error =}, one
  warning; stop_on_error = true raises at the first).  Results do not depend
  on the thread count.]=])
doc(M.simulate6_batch, "flapdyn.simulate6_batch", [=[
flapdyn.simulate6_batch{body =, x0 = N x 12, t = 1, loads =, K =, threads = 0, ...} -> Batch6Result
  N runs of flapdyn.simulate6 (same body, loads, K, c0, saturation and
  integrator options) from the rows of x0 to t0 + t, in C over all cores.
  Fields: final (N x 12 Matrix), steps, x0, t, t0, loads, failed (soft
  failures as simulate_batch: NaN rows; stop_on_error = true raises).]=])
doc(M.floquet_wingbeat, "flapdyn.floquet_wingbeat", [=[
flapdyn.floquet_wingbeat(ins [, {method = "rk8pd", rtol = 1e-11, atol = 1e-14, h, hmax, max_steps}]) -> result
  Periodic hover orbit of the wingbeat-resolved model (Newton shooting on
  z = (u, v, w, p, q, r, phi, theta)), its monodromy over one wingbeat
  (central differences), Floquet multipliers and exponents, and the
  eigenvalues of the stroke-averaged blade-element model at hover.  Fields:
  multipliers, exponents, averaged, orbit (12-state at t = 0), T, residual,
  iterations; tostring prints them side by side.  Trim the insect first
  (ins:trim()), so that the mean lift equals the weight.]=])

return M
