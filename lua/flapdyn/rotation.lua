-- flapdyn.rotation: nonlinear 3-DOF rotation (Euler angles, quaternion, linear), open and
-- closed loop with delay and saturation; parallel batches, Monte Carlo.
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local M = {}
local error = base.error -- usage errors at the user's line
local core = require "flapdyn.core"
local output = require "flapdyn.output"
local trajectory = require "flapdyn.trajectory"
local response = require "flapdyn.response"
local doc, isnum, argerr, uerror, call, clean = base.doc, base.isnum, base.argerr, base.uerror, base.call, base.clean
local fmt, matrix, new_traj = string.format, core.matrix, trajectory._new_trajectory
local atomic_write = output.write_file
local ode_opts, time_grid = response._ode_opts, response._time_grid
local ROT_STATES, ROT_UNITS, CONTROLS, CTRL_UNITS = trajectory._ROT_STATES, trajectory._ROT_UNITS, trajectory._CONTROLS, trajectory._CTRL_UNITS

----------------------------------------------------------------- 3-DOF body
local function tomat(fname, what, x, r, c)
  local ok, m = pcall(matrix, x)
  if not ok then argerr(fname, what, x, fmt("a %dx%d matrix", r, c), 3) end
  local rr, cc = m:size()
  if rr ~= r or cc ~= c then argerr(fname, what, fmt("%dx%d", rr, cc), fmt("a %dx%d matrix", r, c), 3) end
  return m
end

--- Rigid-body parameters {I, D, G} from an Insect (duck-typed: :derivatives(),
--- :inertia()) or a plain table.
local function body_params(fname, b)
  if b == nil then argerr(fname, "body", b, "an Insect or a table {Ixx=, Iyy=, Izz=, Ixz=, Lp=, Mq=, Nr=, ...}") end
  if type(b) ~= "table" and type(b) ~= "userdata" then
    argerr(fname, "body", b, "an Insect or a table {Ixx=, Iyy=, Izz=, Ixz=, Lp=, Mq=, Nr=, ...}")
  end
  local d, I
  local ok_d, has = pcall(function() return type(b.derivatives) == "function" end)
  if ok_d and has then
    local okx, dd = pcall(b.derivatives, b)
    if not okx then uerror(fname .. ": body:derivatives() failed: " .. clean(dd)) end
    d = dd
    local oki, ii = pcall(b.inertia, b)
    if not oki then uerror(fname .. ": body:inertia() failed: " .. clean(ii)) end
    I = tomat(fname, "body:inertia()", ii, 3, 3)
  else
    d = b
    if b.I ~= nil then I = tomat(fname, "body.I", b.I, 3, 3)
    else
      for _, k in ipairs {"Ixx", "Iyy", "Izz"} do
        if not isnum(b[k]) or b[k] <= 0 then argerr(fname, "body." .. k, b[k], "a moment of inertia > 0 (kg m^2)", 2) end
      end
      local Ixz = b.Ixz or 0
      if not isnum(Ixz) then argerr(fname, "body.Ixz", Ixz, "a finite product of inertia (kg m^2, positive as in Eq. 1)", 2) end
      I = matrix {{b.Ixx, 0, -Ixz}, {0, b.Iyy, 0}, {-Ixz, 0, b.Izz}}
    end
  end
  local function get(k, required)
    local v = d[k]
    if v == nil and not required then return 0 end
    if not isnum(v) then argerr(fname, "body." .. k, v, "a finite derivative (SI units)", 3) end
    return v
  end
  local plain = d == b -- a plain table may give D and G directly
  local D = plain and d.D and tomat(fname, "body.D", d.D, 3, 3) or
    matrix {{get("Lp", true), 0, 0}, {0, get("Mq", true), 0}, {0, 0, get("Nr", true)}}
  local G = plain and d.G and tomat(fname, "body.G", d.G, 3, 3) or
    matrix {{get("L_dPhi"), 0, 0}, {0, 0, get("M_barPhi")}, {0, get("N_dTheta"), 0}}
  return {I = I, D = D, G = G, derivatives = d}
end
M._body_params = body_params

local function vec3(fname, what, v, deg)
  if v == nil then return nil end
  if type(v) ~= "table" or #v ~= 3 then argerr(fname, what, v, "a table of 3 numbers", 2) end
  local out = {}
  for i = 1, 3 do
    if not isnum(v[i]) then argerr(fname, fmt("%s[%d]", what, i), v[i], "a finite number", 2) end
    out[i] = deg and v[i] * math.pi / 180 or v[i]
  end
  return out
end

local function gain_matrix(fname, K)
  if K == nil then return nil end
  if type(K) == "table" and getmetatable(K) == nil and K[1] == nil then
    local ok, m = pcall(ss.paper_gains, K)
    if not ok then uerror(fname .. ": K: " .. clean(m)) end
    return m
  end
  return tomat(fname, "K", K, 3, 6)
end

local function saturation(fname, s)
  if s == nil then return nil, nil end
  if type(s) ~= "table" then argerr(fname, "saturation", s, "a table {dPhi = limit, dTheta = , barPhi = } (rad)", 2) end
  local lo, hi = {-math.huge, -math.huge, -math.huge}, {math.huge, math.huge, math.huge}
  for k, v in pairs(s) do
    local j
    for i, c in ipairs(CONTROLS) do if c == k or c .. "_deg" == k then j = i end end
    if j == nil then argerr(fname, "saturation key", k, "dPhi, dTheta or barPhi (or *_deg)", 2) end
    local sc = (type(k) == "string" and k:match("_deg$")) and math.pi / 180 or 1
    if isnum(v) and v > 0 then lo[j], hi[j] = -v * sc, v * sc
    elseif type(v) == "table" and isnum(v[1]) and isnum(v[2]) and v[1] < v[2] then lo[j], hi[j] = v[1] * sc, v[2] * sc
    else argerr(fname, "saturation." .. k, v, "a limit > 0 or {lower, upper} (rad)", 2) end
  end
  return lo, hi
end

local FORMS = {euler = true, quaternion = true, linear = true}

--- Normalised model table for the C engine from a simulate/batch spec
--- (core._rot3_model builds it once into a flapdyn.Rot3Model).
local function rot_model(fname, spec)
  local bp = body_params(fname, spec.body)
  local form = spec.form or "euler"
  if not FORMS[form] then argerr(fname, "form", form, "'euler', 'quaternion' or 'linear'", 2) end
  local m = {I = bp.I, D = bp.D, G = bp.G, form = form}
  m.K = gain_matrix(fname, spec.K)
  if spec.law ~= nil then
    if type(spec.law) ~= "function" then argerr(fname, "law", spec.law, "a function law(t, x) returning {dPhi, dTheta, barPhi}", 2) end
    if m.K ~= nil then uerror(fname .. ": give either K or law, not both") end
    m.law = spec.law
  end
  m.c0 = vec3(fname, "c0", spec.c0)
  m.cmin, m.cmax = saturation(fname, spec.saturation)
  if spec.delay ~= nil and (not isnum(spec.delay) or spec.delay < 0) then
    argerr(fname, "delay", spec.delay, "a sensing delay >= 0 s", 2)
  end
  m.delay = spec.delay
  if spec.history ~= nil and spec.history ~= "zero" and spec.history ~= "initial" then
    argerr(fname, "history", spec.history, "'zero' or 'initial'", 2)
  end
  m.history = spec.history
  if spec.torque ~= nil then
    m.torque = vec3(fname, "torque", spec.torque)
    local t_on, t_off = spec.t_on or 0, spec.t_off or math.huge
    if not isnum(t_on) then argerr(fname, "t_on", t_on, "a finite time (s)", 2) end
    if t_off == math.huge then t_off = 1e300 end
    if not isnum(t_off) or t_off < t_on then argerr(fname, "t_off", spec.t_off, "a time >= t_on (s)", 2) end
    m.t_on, m.t_off = t_on, t_off
  end
  return m, bp
end

--- Initial 3-DOF state from a spec (x0, or omega0/angles0 [_deg], impulse).
local function rot_x0(fname, spec, bp)
  local x0
  if spec.x0 ~= nil then
    if type(spec.x0) ~= "table" or #spec.x0 ~= 6 then
      argerr(fname, "x0", spec.x0, "a table of 6 numbers (p, q, r, phi, theta, psi)", 2)
    end
    x0 = {}
    for i = 1, 6 do
      if not isnum(spec.x0[i]) then argerr(fname, fmt("x0[%d]", i), spec.x0[i], "a finite number", 2) end
      x0[i] = spec.x0[i]
    end
  else
    local w = vec3(fname, "omega0", spec.omega0) or vec3(fname, "omega0_deg", spec.omega0_deg, true) or {0, 0, 0}
    local a = vec3(fname, "angles0", spec.angles0) or vec3(fname, "angles0_deg", spec.angles0_deg, true) or {0, 0, 0}
    x0 = {w[1], w[2], w[3], a[1], a[2], a[3]}
  end
  if spec.impulse ~= nil then -- angular impulse H (N m s): delta omega = I^-1 H
    local H = vec3(fname, "impulse", spec.impulse)
    local I = bp.I:totable()
    local a, b, c = I[1], I[2], I[3]
    local det = a[1] * (b[2] * c[3] - b[3] * c[2]) - a[2] * (b[1] * c[3] - b[3] * c[1]) + a[3] * (b[1] * c[2] - b[2] * c[1])
    local inv = {
      {(b[2] * c[3] - b[3] * c[2]) / det, (a[3] * c[2] - a[2] * c[3]) / det, (a[2] * b[3] - a[3] * b[2]) / det},
      {(b[3] * c[1] - b[1] * c[3]) / det, (a[1] * c[3] - a[3] * c[1]) / det, (a[3] * b[1] - a[1] * b[3]) / det},
      {(b[1] * c[2] - b[2] * c[1]) / det, (a[2] * c[1] - a[1] * c[2]) / det, (a[1] * b[2] - a[2] * b[1]) / det}}
    for i = 1, 3 do x0[i] = x0[i] + inv[i][1] * H[1] + inv[i][2] * H[2] + inv[i][3] * H[3] end
  end
  return x0
end

local SIM_KEYS = {body = 1, x0 = 1, omega0 = 1, omega0_deg = 1, angles0 = 1, angles0_deg = 1,
  impulse = 1, t = 1, n = 1, form = 1, K = 1, law = 1, c0 = 1, saturation = 1, delay = 1,
  history = 1, torque = 1, t_on = 1, t_off = 1, method = 1, rtol = 1, atol = 1, h = 1, hmax = 1,
  max_steps = 1, t0 = 1}
local BATCH_KEYS, MC_KEYS = {threads = 1, settle_frac = 1, stop_on_error = 1}, {threads = 1, settle_frac = 1, stop_on_error = 1,
  seed = 1, rate_max = 1, angle_max = 1, runs = 1}
for k in pairs(SIM_KEYS) do BATCH_KEYS[k], MC_KEYS[k] = 1, 1 end
BATCH_KEYS.n, MC_KEYS.n, MC_KEYS.x0 = nil, nil, nil

-- the one option validator (base.check_options: did you mean, the known keys)
local function check_keys(fname, spec, allowed) return base.check_options(fname, spec, allowed) end

function M.simulate(spec)
  if type(spec) ~= "table" then argerr("simulate", "argument", spec, "a table {body = ..., omega0 = {...}, t = ...}") end
  check_keys("simulate", spec, SIM_KEYS)
  local m, bp = rot_model("simulate", spec)
  local x0 = rot_x0("simulate", spec, bp)
  local ts = time_grid("simulate", spec.t or 2, spec.n, spec.t0)
  local model <close> = call("simulate", core._rot3_model, m) -- built and checked once
  local ok, X, C, stats = pcall(core._rot3, model, x0, ts, ode_opts(spec))
  if not ok then
    local msg = clean(X)
    if m.form == "euler" and msg:find("non-finite", 1, true) then
      msg = msg .. " (ZYX Euler angles are singular at theta = +-90 deg; form = 'quaternion' is not)"
    end
    uerror("simulate: " .. msg)
  end
  local has_ctrl = m.K or m.law or m.c0 or m.cmin
  return new_traj(ts, X, ROT_STATES, ROT_UNITS, has_ctrl and C or nil, has_ctrl and CONTROLS or nil,
    CTRL_UNITS, {form = m.form, steps = stats.steps, rejected = stats.rejected, x0 = x0,
      method = spec.method or "rk8pd"})
end

----------------------------------------------------------------- batches
local Batch = {}
Batch.__index = Batch
Batch.__name = "flapdyn.BatchResult"
M.BatchResult = Batch

local function stats_of(v)
  local s = {}
  local finite = {}
  for i = 1, #v do if v[i] == v[i] and v[i] ~= math.huge then finite[#finite + 1] = v[i] end end
  table.sort(finite)
  s.n, s.count = #v, #finite
  if #finite == 0 then return s end
  local sum = 0
  for _, x in ipairs(finite) do sum = sum + x end
  s.mean = sum / #finite
  s.min, s.max = finite[1], finite[#finite]
  local mid = (#finite + 1) / 2
  s.median = (finite[math.floor(mid)] + finite[math.ceil(mid)]) / 2
  s.p95 = finite[math.max(1, math.ceil(0.95 * #finite))]
  return s
end

local function batch_impl(fname, spec)
  local m = rot_model(fname, spec)
  if m.law then uerror(fname .. ": a batch runs in C threads; give a gain matrix K instead of law") end
  local X0 = spec.x0
  local ok, M0 = pcall(matrix, X0)
  if not ok then argerr(fname, "x0", X0, "an N x 6 matrix of initial states (p, q, r, phi, theta, psi)") end
  local _, c = M0:size()
  if c ~= 6 then argerr(fname, "x0", fmt("%dx%d", M0:size()), "an N x 6 matrix (p, q, r, phi, theta, psi)") end
  local T = spec.t or 1
  if not isnum(T) or T <= 0 then argerr(fname, "t", T, "an end time > 0 s") end
  local th = spec.threads or 0 -- checked by the engine (flapdyn_par_threads)
  local frac = spec.settle_frac or 0.02
  if not isnum(frac) or frac <= 0 or frac >= 1 then argerr(fname, "settle_frac", frac, "a fraction in (0, 1)") end
  local t0 = spec.t0 or 0
  if spec.stop_on_error ~= nil and type(spec.stop_on_error) ~= "boolean" then
    argerr(fname, "stop_on_error", spec.stop_on_error, "a boolean")
  end
  local model <close> = call(fname, core._rot3_model, m) -- built and checked once
  local Xf, pk, se, ns, failed
  if spec.method == "lockstep" then -- groups of runs sharing one DOP853 step (flapdyn_lockstep.h)
    if m.form ~= "euler" then argerr(fname, "form", m.form, "'euler' with method = 'lockstep'") end
    if m.cmin or (m.delay or 0) > 0 or m.torque or (spec.h or 0) > 0 or (spec.hmax or 0) > 0 or spec.max_steps then
      uerror(fname .. ": method = 'lockstep' takes a gain matrix K (and c0) only: no saturation, delay, torque, h, hmax or max_steps")
    end
    Xf, pk, se, ns = call(fname, core._rot3_lockstep, model, M0, t0, t0 + T,
      {atol = spec.atol, rtol = spec.rtol}, th, frac)
  else
    Xf, pk, se, ns, failed = call(fname, core._rot3_batch, model, M0, t0, t0 + T, ode_opts(spec),
      th, frac, not spec.stop_on_error)
  end
  local res = setmetatable({x0 = M0, final = Xf, peak = pk, settle = se:col(1), steps = ns:col(1),
    t = T, form = m.form, settle_frac = frac, failed = failed or {}}, Batch)
  -- failed runs are a soft failure: recorded (index, x0, time, error), NaN
  -- rows, one warning; stop_on_error = true raises at the first instead
  if #res.failed > 0 then
    for _, f in ipairs(res.failed) do f.x0 = M0:row(f.index) end
    local f1 = res.failed[1]
    base.warn(fmt("%s: %d of %d runs failed (first: run %d, %s); their rows are NaN, see result.failed",
      fname, #res.failed, #res.settle, f1.index, f1.error))
  end
  local N = #res.settle
  local pmax = {}
  for i = 1, N do
    local r = pk[i]
    pmax[i] = math.max(r[1], r[2], r[3])
  end
  local unsettled = 0
  for i = 1, N do if res.settle[i] == math.huge then unsettled = unsettled + 1 end end
  res.summary = {runs = N, settle = stats_of(res.settle), peak_angle = stats_of(pmax),
    unsettled = unsettled}
  return res
end

function M.simulate_batch(spec)
  if type(spec) ~= "table" then argerr("simulate_batch", "argument", spec, "a table {body =, x0 = Matrix N x 6, t = ...}") end
  check_keys("simulate_batch", spec, BATCH_KEYS)
  return batch_impl("simulate_batch", spec)
end

function Batch.__tostring(r)
  local s = rawget(r, "summary")
  if type(s) ~= "table" or type(s.settle) ~= "table" or type(s.peak_angle) ~= "table" then
    return "BatchResult (empty or broken)"
  end
  local lines = {fmt("BatchResult: %d runs to t = %g s (%s)", s.runs, r.t, r.form)}
  local st = s.settle
  if st.count > 0 then
    lines[#lines + 1] = fmt("settling time (|omega| < %g |omega0|): median %.4g s, mean %.4g s, 95%% %.4g s, max %.4g s",
      r.settle_frac, st.median, st.mean, st.p95, st.max)
  end
  if s.unsettled > 0 then lines[#lines + 1] = fmt("not settled by t = %g s: %d runs", r.t, s.unsettled) end
  local failed = rawget(r, "failed")
  if type(failed) == "table" and #failed > 0 then
    lines[#lines + 1] = fmt("failed: %d runs (NaN rows; see .failed)", #failed)
  end
  local pa = s.peak_angle
  if pa.count > 0 then
    lines[#lines + 1] = fmt("peak |angle|: median %.4g deg, 95%% %.4g deg, max %.4g deg",
      pa.median * 180 / math.pi, pa.p95 * 180 / math.pi, pa.max * 180 / math.pi)
  end
  return table.concat(lines, "\n")
end

function Batch.csv(r, path)
  if getmetatable(r) ~= Batch then uerror("csv: self is not a BatchResult (use res:csv(path))") end
  local units = {p0 = "rad/s", q0 = "rad/s", r0 = "rad/s", phi0 = "rad", theta0 = "rad", psi0 = "rad",
    p = "rad/s", q = "rad/s", r = "rad/s", phi = "rad", theta = "rad", psi = "rad",
    peak_phi = "rad", peak_theta = "rad", peak_psi = "rad", settle = "s"}
  local header = {"run", "p0", "q0", "r0", "phi0", "theta0", "psi0", "p", "q", "r", "phi", "theta", "psi",
    "peak_phi", "peak_theta", "peak_psi", "settle", "steps"}
  local rows = {}
  -- numbers through the one CSV writer: a failed run's NaN row is written
  -- as nan (fmt("%d", NaN) raised here before)
  for i = 1, #r.settle do
    local row = {i}
    for j = 1, 6 do row[#row + 1] = r.x0[i][j] end
    for j = 1, 6 do row[#row + 1] = r.final[i][j] end
    for j = 1, 3 do row[#row + 1] = r.peak[i][j] end
    row[#row + 1] = r.settle[i]
    local st = r.steps[i]
    row[#row + 1] = math.tointeger(st) or st
    rows[i] = row
  end
  local text = output.csv {header = header, units = units, rows = rows}
  if path == nil then return text end
  return atomic_write("csv", path, text)
end

function M.monte_carlo(spec)
  if type(spec) ~= "table" then argerr("monte_carlo", "argument", spec, "a table {body =, runs =, rate_max =, seed =, ...}") end
  check_keys("monte_carlo", spec, MC_KEYS)
  local N = spec.runs or 1000
  if math.type(N) ~= "integer" or N < 1 or N > 1000000 then argerr("monte_carlo", "runs", N, "an integer 1..1e6") end
  local seed = spec.seed or 1
  if math.type(seed) ~= "integer" or seed < 0 then argerr("monte_carlo", "seed", seed, "an integer >= 0") end
  local rmax = spec.rate_max or 20
  if not isnum(rmax) or rmax < 0 then argerr("monte_carlo", "rate_max", rmax, "a rate >= 0 rad/s") end
  local amax = spec.angle_max or 0
  if not isnum(amax) or amax < 0 then argerr("monte_carlo", "angle_max", amax, "an angle >= 0 rad") end
  if spec.x0 ~= nil then uerror("monte_carlo: x0 is drawn at random; use simulate_batch for given states") end
  local u = core._uniform(seed, 6 * N, -1, 1)
  local X0 = matrix(N, 6, 0)
  for i = 1, N do
    for j = 1, 6 do X0[i][j] = u[6 * (i - 1) + j][1] * (j <= 3 and rmax or amax) end
  end
  local s = {}
  for k, v in pairs(spec) do s[k] = v end
  s.runs, s.seed, s.rate_max, s.angle_max = nil, nil, nil, nil
  s.x0 = X0
  local r = batch_impl("monte_carlo", s)
  r.seed, r.rate_max, r.angle_max = seed, rmax, amax
  return r
end


doc(M.simulate, "flapdyn.simulate", [=[
flapdyn.simulate{body =, omega0 = {p,q,r} | x0 = {p,q,r,phi,theta,psi}, t = 2, ...} -> Trajectory
  Nonlinear 3-DOF rotation: I w' = D w + G c + torque - w x (I w), ZYX Euler
  kinematics.  body: an Insect or {Ixx=, Iyy=, Izz=, Ixz= (Eq. 1 sign),
  Lp=, Mq=, Nr=, L_dPhi=, M_barPhi=, N_dTheta=} (or I=, D=, G= matrices).
  form: "euler" (default), "quaternion", "linear" (the attitude model A_a).
  Feedback c = K x (K 3x6 or {k1..k6}) or law(t, x) -> {dPhi, dTheta, barPhi};
  delay = tau (s, history zero before t0 or history = "initial");
  saturation = {dPhi = lim | {lo, hi}, ...}; c0 = bias; torque = {L, M, N}
  on during [t_on, t_off); impulse = {L, M, N} (N m s, added to omega0).
  Also omega0_deg, angles0(_deg), n (points), method, rtol, atol, h, hmax.]=])
doc(M.simulate_batch, "flapdyn.simulate_batch", [=[
flapdyn.simulate_batch{body =, x0 = Matrix N x 6, t = 1, K = ..., rtol =, threads = 0} -> BatchResult
  N runs of flapdyn.simulate's model in C over all cores (no Lua per step).
  Result: final (N x 6 Matrix), peak (N x 3: max |phi|, |theta|, |psi|), settle
  (times after which |omega| < settle_frac |omega0|, inf if never), steps,
  summary (median/mean/p95/max); res:csv([path]).
  method = "lockstep" (form euler, gain matrix K only): groups of 8 runs
  share one adaptive DOP853 step sized by the group's largest error norm
  (each run at least as accurate as alone), SIMD right-hand side; steps is
  the group's count.]=])
doc(M.monte_carlo, "flapdyn.monte_carlo", [=[
flapdyn.monte_carlo{body =, runs = 1000, seed = 1, rate_max = 20, angle_max = 0, t = 1, ...} -> BatchResult
  simulate_batch over random initial states: each rate uniform in
  [-rate_max, rate_max] rad/s, each angle in [-angle_max, angle_max] rad,
  from GSL's mt19937 with the seed (same numbers whatever the thread count).]=])
doc(Batch.csv, "BatchResult:csv", "res:csv([path]) -> CSV text, or writes path atomically")

M._check_keys, M._saturation, M._tomat, M._vec3 = check_keys, saturation, tomat, vec3

return M
