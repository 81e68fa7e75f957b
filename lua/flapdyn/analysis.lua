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

-- golden-section maximum of f on [a, b], to 1e-13 of the bracket
local function golden_max(f, a, b)
  local r = (math.sqrt(5) - 1) / 2
  local c, d = b - r * (b - a), a + r * (b - a)
  local fc, fd = f(c), f(d)
  local fa, fb = f(a), f(b)
  for _ = 1, 64 do
    if fc >= fd then b, d, fd = d, c, fc; c = b - r * (b - a); fc = f(c)
    else a, c, fc = c, d, fd; d = a + r * (b - a); fd = f(d) end
  end
  local t, v = c, fc
  if fd > v then t, v = d, fd end
  if fa > v then t, v = a, fa end -- a maximum at an end of the bracket
  if fb > v then t, v = b, fb end
  return t, v
end

-- root of g (g(a) < 0 <= g(b)) by bisection to the last bit of the bracket
local function bisect(g, a, b)
  for _ = 1, 200 do
    local c = 0.5 * (a + b)
    if c <= a or c >= b then break end
    if g(c) >= 0 then b = c else a = c end
  end
  return b
end

-- the bracketing grid of a continuous stable system on [0, T]: n uniform
-- points, and for each pole lambda = -sigma + i omega a step of at most
-- 0.25 / |lambda| (an oscillation: 0.25 rad per sample) for as long as the
-- mode lives (sigma t < 40, e^-40 of its start); piecewise uniform (one
-- step per segment, so _lsim computes few exponentials).  Returns the grid
-- and whether MAXGRID capped it (then fast oscillations are not resolved).
local MAXGRID = 100000
local function step_grid(vals, T, npts)
  local segs = {} -- {t_end, h}
  for k = 1, #vals do
    local v = vals[k]
    local mag, sig = v:abs(), -v.re
    if mag > 0 and sig > 0 then segs[#segs + 1] = {math.min(T, 40 / sig), 0.25 / mag} end
  end
  local hu = T / (npts - 1)
  table.sort(segs, function(a, b) return a[1] < b[1] end)
  -- h(t) = min(hu, min of h over segments alive at t): nondecreasing in t
  local count, prev = 0, 0
  local pieces = {}
  for k = 1, #segs + 1 do
    local te = segs[k] and segs[k][1] or T
    local h = hu
    for q = k, #segs do h = math.min(h, segs[q][2]) end
    if te > prev then
      pieces[#pieces + 1] = {prev, te, h}
      count = count + math.ceil((te - prev) / h)
      prev = te
    end
  end
  local scale, capped = 1, false
  if count > MAXGRID then scale, capped = count / MAXGRID, true end
  -- steps are powers of 2 and each piece ends on a multiple of the next
  -- piece's step: every difference t[k] - t[k-1] of a piece is exact, so
  -- _lsim computes one exponential per piece (not one per sample)
  local function pow2(h) local mnt, ex = math.frexp(h); local _ = mnt; return 2.0 ^ (ex - 1) end
  local ts, t = {0}, 0
  for q, pc in ipairs(pieces) do
    local h = pow2(pc[3] * scale)
    local nx = pieces[q + 1]
    local te = pc[2]
    if nx then
      local hn = pow2(nx[3] * scale)
      te = math.ceil(te / hn) * hn
      if te > T then te = T end
    end
    while t + h <= te do t = t + h; ts[#ts + 1] = t end
    if not nx and t < T then ts[#ts + 1] = T; t = T end
    if t >= T then break end
  end
  return ts, capped
end

-- the largest maximum of g over the samples k0..nt, refined on the exact
-- response: every sampled local maximum within `margin` of the largest
-- sample is refined by golden section between its neighbours (a peak
-- between samples can exceed a neighbouring sample's value)
local function refined_max(g, ts, gs, k0, margin, best)
  local nt = #ts
  local bt, bv = ts[k0], gs[k0]
  local cands = {}
  local lim = best - margin
  for k = k0, nt do
    local v = gs[k]
    if v >= lim and (k == k0 or v >= gs[k - 1]) and (k == nt or v >= gs[k + 1]) then
      cands[#cands + 1] = k
    end
  end
  -- the 32 highest (a flat tail's rounding makes every other sample a local
  -- maximum: those tie within rounding and are not refined one by one)
  table.sort(cands, function(a, b) return gs[a] > gs[b] end)
  for q = 1, math.min(#cands, 32) do
    local k = cands[q]
    local t, v
    if k == k0 and k == nt then t, v = ts[k], gs[k]
    else t, v = golden_max(g, ts[math.max(k - 1, k0)], ts[math.min(k + 1, nt)]) end
    if v > bv then bt, bv = t, v end
  end
  return bt, bv
end

local STEPINFO_OPTS = set {"T", "n", "settling", "rise"}

local StepInfo = {}
StepInfo.__index = StepInfo
StepInfo.__name = "flapdyn.StepInfo"
flapdyn.StepInfo = StepInfo

local warn = require("flapdyn.base").warn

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
  local userT = T ~= nil
  local A, B, C, D, dt = sys._A, sys._B, sys._C, sys._D, sys.dt
  local stable = is_stable(sys)
  if not stable then
    warn(("stepinfo: the system is not stable (a pole %s): its figures are nan (peak inf)")
      :format(dt and "on or outside the unit circle" or "with Re >= 0"))
  end
  local G, GX -- p x m steady state, and its change C X from y(0) = D
  if stable then
    local ok, X = pcall(core._dcstate, A, B, dt ~= nil)
    if not ok then error("stepinfo: " .. tostring(X):gsub("^[^\n]-:%d+: ", ""), 2) end
    GX = C * X
    G = GX + D
  end
  local vals = flapdyn.eig(A, true)
  local capped = false
  -- the sampled response (all inputs): Y[j] = nt x p; continuous: the
  -- bracketing grid (step_grid), values refined on the exact y(t) below
  -- nt x m: a unit step on input j (a product in C, not nt row writes)
  local function unit_steps(nt, j)
    local ej = matrix(1, sys.m, 0)
    ej[1][j] = 1
    return matrix(nt, 1, 1) * ej
  end
  -- (Zs: the change y - D, without D: a figure of the change is not lost
  -- in the rounding of y when |D| is much larger than the change)
  local function sampled(Tend)
    local ts, Ys, Zs = {}, {}, {}
    if dt then
      local nt = math.floor(Tend / dt + 0.5) + 1
      for k = 1, nt do ts[k] = (k - 1) * dt end
      for j = 1, sys.m do
        local U = unit_steps(nt, j)
        Zs[j] = core._dlsim(A, B, nil, nt, U) * C:t()
        Ys[j] = Zs[j] + U * D:t()
      end
    else
      if stable then ts, capped = step_grid(vals, Tend, npts)
      else for k = 1, npts do ts[k] = Tend * (k - 1) / (npts - 1) end end
      local nt = #ts
      for j = 1, sys.m do
        local U = unit_steps(nt, j)
        Zs[j] = core._lsim(A, B, nil, ts, U, false) * C:t()
        Ys[j] = Zs[j] + U * D:t()
      end
    end
    return ts, Ys, Zs
  end
  local Tmax = math.huge
  if T == nil then
    if dt then
      local r = 0
      for k = 1, #vals do r = math.max(r, vals[k]:abs()) end
      local steps = r > 0 and r < 1 and math.log(1e-6) / math.log(r) or 100
      T = math.min(math.max(steps, 50), 1e6) * dt
    else
      -- from the slowest mode: (ln(1/settling) + 10) / min sigma, at least
      -- twice the horizon, at most 1e6 / max |lambda|
      local smin, rho = math.huge, 0
      for k = 1, #vals do
        smin = math.min(smin, -vals[k].re); rho = math.max(rho, vals[k]:abs())
      end
      T = 2 * core._horizon(A)
      if stable and smin > 0 then
        Tmax = 1e6 / rho
        T = math.min(math.max(T, (math.log(1 / thr) + 10) / smin), Tmax)
      end
    end
  end
  -- the exact response at time t (continuous): y(t) = C int_0^t e^{As} ds B + D
  -- (memoised: the bisections and golden sections of every pair and figure
  -- revisit the same times, and each value is one exponential)
  -- zat(t) = y(t) - D, the change (no cancellation against D)
  local ycache, zcache = {}, {}
  local zero = D * 0
  local function zat(t)
    if t <= 0 then return zero end
    local z = zcache[t]
    if z == nil then
      local _, Bd = core._c2d(A, B, nil, nil, t, "zoh", 0)
      z = C * Bd
      zcache[t] = z
    end
    return z
  end
  local function yat(t)
    if t <= 0 then return D end
    local y = ycache[t]
    if y == nil then
      y = zat(t) + D
      ycache[t] = y
    end
    return y
  end
  -- settled within T: every pair's last sample inside a quarter of its band
  local function settled(ts, Zs)
    local nt = #ts
    for i = 1, sys.p do
      for j = 1, sys.m do
        local dz = GX[i][j] -- on the change z = y - D (Zs)
        if math.abs(Zs[j][nt][i] - dz) > 0.25 * thr * math.abs(dz) then return false end
      end
    end
    return true
  end
  local ts, Ys, Zs = sampled(T)
  if stable and not dt and not userT then
    -- the default horizon did not settle (a large residue of a slow mode): longer
    for _ = 1, 3 do
      if settled(ts, Zs) or T >= Tmax then break end
      T = math.min(4 * T, Tmax)
      ts, Ys, Zs = sampled(T)
    end
  end
  if capped then
    warn(("stepinfo: %d samples do not resolve the oscillations over T = %g s (lightly damped "
      .. "or stiff system): crossings between samples may be missed; pass a shorter T"):format(MAXGRID, T))
  end
  -- the peak time as the root of the slope y'(t) = (C e^{At} B)_ij between
  -- the samples around the golden-section maximum: a maximum of the values
  -- is only located to sqrt(2 dy / |y''|) by values that carry the error dy
  -- of e^{At} at large t (xval seed 1 N 200 case 170: 5.2e-4 s off at t = 1270 s,
  -- y 4e-10 off), the slope's root to dy' / |y''|.  Kept when y' does not
  -- change sign there (a maximum at an end, or another extremum in between).
  local function slope(t, i, j) return (C * flapdyn.expm(A * t) * B)[i][j] end
  local function polish_peak(tp, vp, i, j, f)
    local k = 1
    while k < #ts and ts[k + 1] <= tp do k = k + 1 end
    if k >= #ts then return tp, vp end
    local h = 0.05 * (ts[k + 1] - ts[k]) -- a twentieth of the local step each side
    local a, b = math.max(tp - h, ts[1]), math.min(tp + h, ts[#ts])
    if not (a < tp and tp < b) then return tp, vp end
    local sg = f(tp) >= 0 and 1 or -1
    local g = function(t) return -sg * slope(t, i, j) end -- < 0 before the peak, > 0 after
    if not (g(a) < 0 and g(b) > 0) then return tp, vp end
    local t = bisect(g, a, b)
    local v = math.abs(f(t))
    return t, v
  end
  local info = setmetatable({outputs = sys.outputs, inputs = sys.inputs, stable = stable,
    settling = thr, rise = {rise[1], rise[2]}, T = T}, StepInfo)
  local unsettled = {}
  local cols, zcols = {}, {}
  for i = 1, sys.p do
    info[i] = {}
    info[sys.outputs[i]] = info[i]
    for j = 1, sys.m do
      local nt = #ts
      if not cols[j] then -- every output's samples of input j, read once
        local Y, Z, cj, zj = Ys[j], Zs[j], {}, {}
        for q = 1, sys.p do cj[q], zj[q] = Y:col(q), Z:col(q) end
        cols[j], zcols[j] = cj, zj
      end
      local y, z = cols[j][i], zcols[j][i]
      local f = function(t) return yat(t)[i][j] end
      local fz = function(t) return zat(t)[i][j] end
      local r = {stable = stable}
      -- the largest of g over the samples from k0 (discrete: the samples);
      -- continuous: refined on the exact response
      -- (of the change z = y - D when dev)
      local function gmax(g, k0, dev)
        k0 = k0 or 1
        local ys, yf = y, f
        if dev then ys, yf = z, fz end
        local gs, lo, hi = {}, math.huge, -math.huge
        for k = k0, nt do
          local v = g(ys[k])
          gs[k] = v
          if v < lo then lo = v end
          if v > hi then hi = v end
        end
        if dt then
          local kb = k0
          for k = k0, nt do if gs[k] > gs[kb] then kb = k end end
          return ts[kb], gs[kb]
        end
        return refined_max(function(t) return g(yf(t)) end, ts, gs, k0, 0.05 * (hi - lo), hi)
      end
      if not stable then
        r.rise_time, r.settling_time, r.settling_min, r.settling_max = nan, nan, nan, nan
        r.overshoot, r.undershoot, r.steady_state = nan, nan, nan
        r.peak, r.peak_time = math.huge, math.huge
      else
        r.peak_time, r.peak = gmax(math.abs)
        if not dt then r.peak_time, r.peak = polish_peak(r.peak_time, r.peak, i, j, f) end
        local yss, y0 = G[i][j], D[i][j]
        local delta = GX[i][j] -- yss - y0, not computed as that difference
        r.steady_state = yss
        if math.abs(delta) <= 1e-12 * math.max(math.abs(yss), math.abs(y0), 1e-300) then
          r.rise_time, r.settling_time, r.settling_min, r.settling_max = nan, nan, nan, nan
          r.overshoot, r.undershoot = nan, nan
        else
          local s = delta > 0 and 1 or -1
          -- (e, d and the shoots on the change z = y - y0)
          local e = function(v) return s * v / math.abs(delta) end
          local es = {}
          for k = 1, nt do es[k] = e(z[k]) end
          local ef = function(t) return e(fz(t)) end
          -- first time e reaches lvl: the first sample at or above lvl, or
          -- an earlier sampled local maximum within 5 % of lvl whose refined
          -- maximum reaches it (discrete: linear interpolation)
          local function reach(lvl)
            if es[1] >= lvl then return ts[1] end
            local tries = 0
            for k = 2, nt do
              if es[k] >= lvl then
                if dt then
                  local a, b = es[k - 1], es[k]
                  return ts[k - 1] + (lvl - a) / (b - a) * (ts[k] - ts[k - 1])
                end
                return bisect(function(t) return ef(t) - lvl end, ts[k - 1], ts[k])
              end
              if not dt and k < nt and tries < 20 and es[k] >= es[k - 1] and es[k] >= es[k + 1] and es[k] >= lvl - 0.05 then
                tries = tries + 1
                local tp, vp = golden_max(ef, ts[k - 1], ts[k + 1])
                if vp >= lvl then return bisect(function(t) return ef(t) - lvl end, ts[k - 1], tp) end
              end
            end
            return nan
          end
          local t_lo, t_hi = reach(rise[1]), reach(rise[2])
          r.rise_time = t_hi - t_lo
          -- settling: the last time |y - yss| > thr |delta|: after the last
          -- sample outside the band, a sampled local maximum of |y - yss|
          -- within 5 % of the band may still leave it between samples
          local band = thr * math.abs(delta)
          local d = function(v) return math.abs(v - delta) - band end
          local ds = {}
          for k = 1, nt do ds[k] = d(z[k]) end
          local last = nil
          for k = nt, 1, -1 do
            if ds[k] > 0 then last = k; break end
          end
          local texit = last and ts[last]
          if not dt then
            local dfun = function(t) return d(fz(t)) end
            local tries = 0
            for k = nt - 1, (last or 1) + 1, -1 do
              if tries < 20 and ds[k] >= ds[k - 1] and ds[k] >= ds[k + 1] and ds[k] >= -0.05 * band then
                tries = tries + 1
                local tp, vp = golden_max(dfun, ts[k - 1], ts[k + 1])
                if vp > 0 then last, texit = k, tp; break end
              end
            end
            if last and last < nt then
              local tb = ts[last + 1]
              if texit > ts[last] then tb = ts[last + 1] end
              r.settling_time = bisect(function(t) return -dfun(t) end, texit, tb)
            end
          end
          if last == nil then r.settling_time = 0
          elseif last == nt then
            r.settling_time = nan -- not settled within T
            unsettled[#unsettled + 1] = sys.outputs[i] .. " <- " .. sys.inputs[j]
          elseif dt then r.settling_time = ts[last + 1]
          end
          if t_hi == t_hi then
            local khi = nt + 1
            for k = 1, nt do if ts[k] >= t_hi then khi = k; break end end
            if khi <= nt then
              local tmx, vmx = gmax(function(v) return v end, khi)
              local tmn, vmn = gmax(function(v) return -v end, khi)
              local yhi = dt and -math.huge or f(t_hi)
              r.settling_max = math.max(vmx, yhi)
              r.settling_min = math.min(-vmn, dt and math.huge or yhi)
              local _ = tmx, tmn
            else
              r.settling_min, r.settling_max = nan, nan
            end
          else
            r.settling_min, r.settling_max = nan, nan
          end
          -- overshoot beyond yss and undershoot below y0, in % of |delta|
          local _, os = gmax(function(v) return s * (v - delta) end, nil, true)
          local _, us = gmax(function(v) return -s * v end, nil, true)
          r.overshoot = 100 * math.max(0, os) / math.abs(delta)
          r.undershoot = 100 * math.max(0, us) / math.abs(delta)
        end
      end
      info[i][j] = r
      info[i][sys.inputs[j]] = r
    end
  end
  if #unsettled > 0 then
    warn(("stepinfo: %s not settled within T = %g s (settling_time nan)%s"):format(
      table.concat(unsettled, ", "), T, userT and "; pass a longer T" or ""))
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
  Accuracy: the figures are those of the exact response y(t) = C int_0^t
  e^{As} ds B + D (expm at t), not of samples.  A grid only brackets: n
  points on [0, T] plus, per pole lambda, a step of 0.25/|lambda| while the
  mode lives (Re lambda t > -40), so every oscillation and fast transient
  is resolved (at most 1e5 points, else a warning).  Crossings (rise
  thresholds, the last exit from the settling band) are refined by
  bisection to the last bit, maxima (peak, overshoot, undershoot,
  settling_min/max) by golden section around the 32 highest sampled local maxima
  within 5 % of the largest, peak_time then as the root of the slope
  (C e^{At} B)_ij by bisection within a twentieth of the local step (the
  values' maximum alone is located only to the square root of their
  error): times to ~1e-12 relative, values to ~1e-12 of max |y|
  (times the conditioning of expm(A T) for stiff systems).  Discrete
  systems use their samples (crossings interpolated linearly).
  T defaults to max(2 sys:horizon(), (ln(1/settling) + 10)/min sigma)
  (sigma = -Re lambda, the slowest mode), at most 1e6/max |lambda|; if a
  pair has not settled there, T is multiplied by 4 (up to 3 times).  Not
  settled within T: settling_time nan and a warning.  Unstable or marginal
  systems: nan (peak inf) and a warning;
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
