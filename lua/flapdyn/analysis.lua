-- flapdyn.analysis: step-response figures (stepinfo), damp (the
-- python-control/MATLAB name of modes), the controllability and
-- observability matrices, observability and detectability (PBH, by duality
-- with controllable/stabilisable) and the Gramians.
--
-- A module: it requires what it uses, adds its methods to
-- flapdyn.StateSpace and returns them.
local flapdyn = require "flapdyn"

local core = flapdyn.core
local matrix = flapdyn.matrix
local StateSpace = flapdyn.StateSpace
local doc = flapdyn.doc
local checksys = require("flapdyn.ss")._checksys
local checkspec = require("flapdyn.base").check_options

local error = require("flapdyn.base").error -- usage errors at the user's line

local M = {}

-- a user value in an error message (base.showv: the one home)
local show = require("flapdyn.base").showv

local isnum = require("flapdyn.base").isnum
local nan = 0 / 0

local set = require("flapdyn.base").set

----------------------------------------------------------------- stepinfo
-- stable: every pole in the open left half plane (|z| < 1 when discrete)
local function is_stable(sys)
  local vals = flapdyn.eig(sys._A, true)
  for k = 1, #vals do
    local v = vals[k]
    if sys.dt then
      if v:abs() >= 1 then return false end
    elseif v.re >= 0 then
      return false
    end
  end
  return true
end
M.is_stable = is_stable

-- golden-section maximum of f on [a, b] (40 steps: 1e-8 of the bracket)
local function golden_max(f, a, b)
  local r = (math.sqrt(5) - 1) / 2
  local c, d = b - r * (b - a), a + r * (b - a)
  local fc, fd = f(c), f(d)
  for _ = 1, 40 do
    if fc >= fd then b, d, fd = d, c, fc; c = b - r * (b - a); fc = f(c)
    else a, c, fc = c, d, fd; d = a + r * (b - a); fd = f(d) end
  end
  if fc >= fd then return c, fc end
  return d, fd
end

-- root of g (g(a) < 0 <= g(b)) by bisection to 1e-12 of the bracket
local function bisect(g, a, b)
  for _ = 1, 45 do
    local c = 0.5 * (a + b)
    if g(c) >= 0 then b = c else a = c end
  end
  return b
end

local STEPINFO_OPTS = set {"T", "n", "settling", "rise"}

local StepInfo = {}
StepInfo.__index = StepInfo
StepInfo.__name = "flapdyn.StepInfo"
flapdyn.StepInfo = StepInfo

--- sys:stepinfo([{T =, n = 2001, settling = 0.02, rise = {0.1, 0.9}}]) -> StepInfo
function StateSpace.stepinfo(sys, opts)
  checksys(sys, "stepinfo")
  opts = opts or {}
  checkspec("stepinfo", opts, STEPINFO_OPTS)
  if sys.m == 0 then error("stepinfo: the system has no inputs (B is missing)", 2) end
  local thr = opts.settling or 0.02
  if not (isnum(thr) and thr > 0 and thr < 1) then
    error(("stepinfo: settling is %s, expected a fraction in (0, 1)"):format(show(thr)), 2)
  end
  local rise = opts.rise or {0.1, 0.9}
  if type(rise) ~= "table" or not (isnum(rise[1]) and isnum(rise[2]) and 0 <= rise[1] and rise[1] < rise[2] and rise[2] <= 1) then
    error("stepinfo: rise is not {lo, hi} with 0 <= lo < hi <= 1, expected e.g. {0.1, 0.9}", 2)
  end
  local npts = opts.n or 2001
  if math.type(npts) ~= "integer" or npts < 10 or npts > 1e7 then
    error(("stepinfo: n is %s, expected an integer 10..1e7"):format(show(npts)), 2)
  end
  local T = opts.T
  if T ~= nil and not (isnum(T) and T > 0) then
    error(("stepinfo: T is %s, expected a horizon > 0 (s)"):format(show(T)), 2)
  end
  local A, B, C, D, dt = sys._A, sys._B, sys._C, sys._D, sys.dt
  local stable = is_stable(sys)
  local G -- p x m steady state
  if stable then
    local ok, X = pcall(core._dcstate, A, B, dt ~= nil)
    if not ok then error("stepinfo: " .. tostring(X):gsub("^[^\n]-:%d+: ", ""), 2) end
    G = C * X + D
  end
  -- the sampled response (all inputs): Y[j] = nt x p
  local function sampled(Tend)
    local ts, Ys = {}, {}
    if dt then
      local nt = math.floor(Tend / dt + 0.5) + 1
      for k = 1, nt do ts[k] = (k - 1) * dt end
      for j = 1, sys.m do
        local U = matrix(nt, sys.m, 0)
        for k = 1, nt do U[k][j] = 1 end
        Ys[j] = core._dlsim(A, B, nil, nt, U) * C:t() + U * D:t()
      end
    else
      for k = 1, npts do ts[k] = Tend * (k - 1) / (npts - 1) end
      for j = 1, sys.m do
        local U = matrix(npts, sys.m, 0)
        for k = 1, npts do U[k][j] = 1 end
        Ys[j] = core._lsim(A, B, nil, ts, U, false) * C:t() + U * D:t()
      end
    end
    return ts, Ys
  end
  if T == nil then
    if dt then
      local r = 0
      local vals = flapdyn.eig(A, true)
      for k = 1, #vals do r = math.max(r, vals[k]:abs()) end
      local steps = r > 0 and r < 1 and math.log(1e-6) / math.log(r) or 100
      T = math.min(math.max(steps, 50), 1e6) * dt
    else
      T = 2 * core._horizon(A)
    end
  end
  local ts, Ys = sampled(T)
  -- the exact response at time t (continuous): y(t) = C int_0^t e^{As} ds B + D
  local function yat(t)
    if t <= 0 then return D end
    local _, Bd = core._c2d(A, B, nil, nil, t, "zoh", 0)
    return C * Bd + D
  end
  local info = setmetatable({outputs = sys.outputs, inputs = sys.inputs, stable = stable,
    settling = thr, rise = {rise[1], rise[2]}, T = T}, StepInfo)
  for i = 1, sys.p do
    info[i] = {}
    info[sys.outputs[i]] = info[i]
    for j = 1, sys.m do
      local Y = Ys[j]
      local nt = #ts
      local y = {}
      for k = 1, nt do y[k] = Y[k][i] end
      local f = function(t) return yat(t)[i][j] end
      local r = {stable = stable}
      -- peak: max |y| (refined between samples)
      local kp, vp = 1, -1
      for k = 1, nt do if math.abs(y[k]) > vp then kp, vp = k, math.abs(y[k]) end end
      local function refine_max(g, k, v)
        if dt or k == 1 or k == nt then return ts[k], v end
        return golden_max(g, ts[k - 1], ts[k + 1])
      end
      r.peak_time, r.peak = refine_max(function(t) return math.abs(f(t)) end, kp, vp)
      if not stable then
        r.rise_time, r.settling_time, r.settling_min, r.settling_max = nan, nan, nan, nan
        r.overshoot, r.undershoot, r.steady_state = nan, nan, nan
        r.peak, r.peak_time = math.huge, math.huge
      else
        local yss, y0 = G[i][j], D[i][j]
        local delta = yss - y0
        r.steady_state = yss
        if math.abs(delta) <= 1e-12 * math.max(math.abs(yss), math.abs(y0), 1e-300) then
          r.rise_time, r.settling_time, r.settling_min, r.settling_max = nan, nan, nan, nan
          r.overshoot, r.undershoot = nan, nan
        else
          local s = delta > 0 and 1 or -1
          local e = function(v) return s * (v - y0) / math.abs(delta) end
          -- first time e reaches lvl (linear interpolation for discrete)
          local function reach(lvl)
            for k = 1, nt do
              if e(y[k]) >= lvl then
                if k == 1 then return ts[1] end
                if dt then
                  local a, b = e(y[k - 1]), e(y[k])
                  return ts[k - 1] + (lvl - a) / (b - a) * (ts[k] - ts[k - 1])
                end
                return bisect(function(t) return e(f(t)) - lvl end, ts[k - 1], ts[k])
              end
            end
            return nan
          end
          local t_lo, t_hi = reach(rise[1]), reach(rise[2])
          r.rise_time = t_hi - t_lo
          -- settling: the last time |y - yss| > thr |delta|
          local band = thr * math.abs(delta)
          local last = nil
          for k = nt, 1, -1 do
            if math.abs(y[k] - yss) > band then last = k; break end
          end
          if last == nil then r.settling_time = 0
          elseif last == nt then r.settling_time = nan -- not settled within T
          elseif dt then r.settling_time = ts[last + 1]
          else
            r.settling_time = bisect(function(t) return band - math.abs(f(t) - yss) end, ts[last], ts[last + 1])
          end
          local lo, hi = math.huge, -math.huge
          for k = 1, nt do
            if ts[k] >= t_hi then lo, hi = math.min(lo, y[k]), math.max(hi, y[k]) end
          end
          r.settling_min, r.settling_max = lo, hi
          -- overshoot beyond yss and undershoot below y0, in % of |delta|
          local ko, vo, ku, vu = 1, -math.huge, 1, -math.huge
          for k = 1, nt do
            local a, b = s * (y[k] - yss), -s * (y[k] - y0)
            if a > vo then ko, vo = k, a end
            if b > vu then ku, vu = k, b end
          end
          local _, os = refine_max(function(t) return s * (f(t) - yss) end, ko, vo)
          local _, us = refine_max(function(t) return -s * (f(t) - y0) end, ku, vu)
          r.overshoot = 100 * math.max(0, os) / math.abs(delta)
          r.undershoot = 100 * math.max(0, us) / math.abs(delta)
        end
      end
      info[i][j] = r
      info[i][sys.inputs[j]] = r
    end
  end
  if sys.p == 1 and sys.m == 1 then
    for k, v in pairs(info[1][1]) do if info[k] == nil then info[k] = v end end
  end
  return info
end

function StepInfo.__tostring(info)
  local out = {("%-22s %11s %11s %10s %10s %11s %11s %11s"):format("output <- input", "rise (s)",
    "settle (s)", "overshoot%", "undershoot", "peak", "peak t (s)", "steady")}
  for i, o in ipairs(info.outputs) do
    for j, u in ipairs(info.inputs) do
      local r = info[i][j]
      out[#out + 1] = ("%-22s %11.4g %11.4g %10.4g %10.4g %11.4g %11.4g %11.4g"):format(
        o .. " <- " .. u, r.rise_time, r.settling_time, r.overshoot, r.undershoot, r.peak,
        r.peak_time, r.steady_state)
    end
  end
  out[#out + 1] = ("rise %g-%g %%, settling band %g %% of |steady - initial|%s"):format(
    100 * info.rise[1], 100 * info.rise[2], 100 * info.settling, info.stable and "" or "; unstable: nan")
  return table.concat(out, "\n")
end
M.stepinfo = StateSpace.stepinfo

----------------------------------------------------------------- damp
StateSpace.damp = StateSpace.modes
M.damp = StateSpace.damp

----------------------------------------------------------------- ctrb, obsv
function StateSpace.ctrb(sys)
  checksys(sys, "ctrb")
  if sys.m == 0 then error("ctrb: the system has no inputs (B is missing)", 2) end
  local n, m = sys.n, sys.m
  local Wc = matrix(n, n * m, 0)
  local P = sys._B
  for k = 0, n - 1 do
    for i = 1, n do for j = 1, m do Wc[i][k * m + j] = P[i][j] end end
    if k < n - 1 then P = sys._A * P end
  end
  return Wc
end

function StateSpace.obsv(sys)
  checksys(sys, "obsv")
  local n, p = sys.n, sys.p
  local Wo = matrix(n * p, n, 0)
  local P = sys._C
  for k = 0, n - 1 do
    for i = 1, p do for j = 1, n do Wo[k * p + i][j] = P[i][j] end end
    if k < n - 1 then P = P * sys._A end
  end
  return Wo
end
M.ctrb, M.obsv = StateSpace.ctrb, StateSpace.obsv

--- sys:observable([{tol=}]): PBH on the dual (A', C')
local PBH_OPTS = set {"tol"}
function StateSpace.observable(sys, opts)
  checksys(sys, "observable")
  opts = opts or {}
  checkspec("observable", opts, PBH_OPTS)
  local tol = opts.tol or 1e-9
  if not isnum(tol) or tol <= 0 or tol >= 1 then
    error(("observable: tol is %s, expected a number in (0, 1)"):format(show(tol)), 2)
  end
  local vals, s, flags = core._pbh(sys._A:t(), sys._C:t(), tol)
  local unobs, detectable, smin = {}, true, math.huge
  for k = 1, #vals do
    if s[k] < smin then smin = s[k] end
    if flags[k] then
      unobs[#unobs + 1] = {lambda = vals[k], s = s[k]}
      if (sys.dt and vals[k]:abs() >= 1) or (not sys.dt and vals[k].re >= 0) then detectable = false end
    end
  end
  return #unobs == 0, {unobservable = unobs, detectable = detectable, s = s, eigenvalues = vals,
    tol = tol, margin = smin}
end

function StateSpace.detectable(sys, opts)
  checksys(sys, "detectable")
  opts = opts or {}
  checkspec("detectable", opts, PBH_OPTS)
  local _, info = StateSpace.observable(sys, opts)
  return info.detectable, info
end
M.observable, M.detectable = StateSpace.observable, StateSpace.detectable

----------------------------------------------------------------- gram
function StateSpace.gram(sys, kind)
  checksys(sys, "gram")
  if kind ~= "c" and kind ~= "o" then
    error(("gram: kind is %s, expected \"c\" (controllability) or \"o\" (observability)"):format(
      show(kind)), 2)
  end
  if kind == "c" and sys.m == 0 then error("gram: the system has no inputs (B is missing)", 2) end
  if not is_stable(sys) then
    error(("gram: the system is not stable (a pole %s), expected a stable system: the Gramian "
      .. "integral diverges"):format(sys.dt and "on or outside the unit circle" or "with Re >= 0"), 2)
  end
  local ok, W = pcall(core._gram, sys._A, kind == "c" and sys._B or sys._C, kind == "o", sys.dt ~= nil)
  if not ok then error("gram: " .. tostring(W):gsub("^[^\n]-:%d+: ", ""), 2) end
  return W
end
M.gram = StateSpace.gram

----------------------------------------------------------------- docs
doc(StateSpace.stepinfo, "StateSpace:stepinfo", [=[
sys:stepinfo([{T =, n = 2001, settling = 0.02, rise = {0.1, 0.9}}]) -> StepInfo
  Step-response figures per output i and input j (info[i][j], also
  info[output][input]; a SISO system's figures are also fields of info),
  as MATLAB's stepinfo defines them, with y0 = y(0) = D and yss the
  steady state C (-A)^-1 B + D ((I - A)^-1 for a discrete system):
  rise_time     first time y reaches 90 % of the way from y0 to yss minus
                the first time it reaches 10 % (rise = {lo, hi})
  settling_time the last time |y - yss| > 2 % of |yss - y0| (settling)
  settling_min, settling_max   min and max of y after the rise
  overshoot     100 max(0, max s (y - yss)) / |yss - y0| (s = sign(yss - y0))
  undershoot    100 max(0, max -s (y - y0)) / |yss - y0|
  peak, peak_time   max |y| and when
  steady_state  yss.
  Times are found between the samples of the exact response (expm) by
  bisection and golden-section search on the exact y(t), to ~1e-10 s;
  discrete systems use their samples (crossings interpolated linearly).
  T defaults to twice sys:horizon().  Unstable systems: nan (peak inf);
  a zero DC change (yss = y0): nan.]=])
doc(StepInfo.__tostring, "StepInfo", "StepInfo: sys:stepinfo()'s result; prints one row per output/input pair")
doc(StateSpace.damp, "StateSpace:damp", [=[
sys:damp([{threshold =}]) -> Modes
  The python-control / MATLAB name of sys:modes(): per pole wn, zeta,
  period, t_half and the mode name (printed as rows of the modes table).]=])
doc(StateSpace.ctrb, "StateSpace:ctrb", [=[
sys:ctrb() -> [B, AB, ..., A^(n-1) B]   (n x nm)
  The controllability matrix (for display; controllable() does not use its
  rank, which is ill-conditioned, but the PBH test).]=])
doc(StateSpace.obsv, "StateSpace:obsv", [=[
sys:obsv() -> [C; CA; ...; C A^(n-1)]   (np x n), the observability matrix]=])
doc(StateSpace.observable, "StateSpace:observable", [=[
sys:observable([{tol = 1e-9}]) -> bool, info
  PBH test on the dual pair (A', C') (see controllable): mode lambda is
  unobservable when sigma_min([A' - lambda I, C~']) <= tol ||[A', C~']||_F.
  info: unobservable (list of {lambda, s}), detectable, s, eigenvalues,
  margin.]=])
doc(StateSpace.detectable, "StateSpace:detectable", [=[
sys:detectable([{tol=}]) -> bool, info: every unobservable mode is stable
  (Re < 0; |z| < 1 for a discrete system), by the PBH test of observable.]=])
doc(StateSpace.gram, "StateSpace:gram", [=[
sys:gram("c" | "o") -> W
  Gramians of a stable system: controllability Wc (A Wc + Wc A' + B B' = 0)
  or observability Wo (A'Wo + Wo A + C'C = 0), by Bartels-Stewart
  (flapdyn.lyap); discrete: A Wc A' - Wc + B B' = 0, A'Wo A - Wo + C'C = 0
  (flapdyn.dlyap).  A is balanced first (a diagonal similarity of powers of
  2, undone exactly), so badly scaled states keep their accuracy.  An
  unstable system is an error.]=])

return M
