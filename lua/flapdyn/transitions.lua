-- flapdyn.transitions: sys:transitions, where two real modes merge into an
-- oscillatory pair (or split), or the spectral abscissa crosses zero, along
-- one gain or parameter (the paths of flapdyn.sweep); bracketed in C.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local sweep = require "flapdyn.sweep"
local M = {}
local error = base.error -- usage errors at the user's line
local doc, matrix, isnum, set = base.doc, core.matrix, base.isnum, base.set
local StateSpace = ss.StateSpace
local checkspec, checksys = base.check_options, ss._checksys
local base_K, gain_direction, grid = sweep._base_K, sweep._gain_direction, sweep._grid
local param_direction, insect_path, is_insect_param = sweep._param_direction, sweep._insect_path, sweep._is_insect_param
local methods = {}
M.methods = methods

local tr_known = set {"gain", "param", "direction", "from", "to", "n", "log", "values", "K", "layout", "zero_tol"}

local Transitions = {}
Transitions.__index = Transitions
Transitions.__name = "flapdyn.Transitions"

-- transitions of a non-affine path p -> A(p): on each grid interval the
-- secant A(a) + (p - a) (A(b) - A(a)) / (b - a) brackets them (in C), then
-- each is refined on A itself by re-splitting its bracket at the estimate
-- (regula falsi on the matrix path) until it is 1e-12 relative.
local function path_transitions(Aof, vals, zt)
  local As = {}
  for k, v in ipairs(vals) do As[k] = Aof(v) end
  local function secant(a, b, Aa, Ab)
    local D = (Ab - Aa) * (1 / (b - a))
    return core._transitions(Aa - D * a, D, {a, b}, zt)
  end
  local list = {}
  for k = 1, #vals - 1 do
    for _, t in ipairs(secant(vals[k], vals[k + 1], As[k], As[k + 1])) do
      local a, b, Aa, Ab, best = vals[k], vals[k + 1], As[k], As[k + 1], t
      for _ = 1, 60 do
        if math.abs(b - a) <= 1e-12 * math.max(math.abs(a), math.abs(b)) then break end
        local v = best.value
        if not (v > math.min(a, b) and v < math.max(a, b)) then break end
        local Av = Aof(v)
        local pick
        for _, side in ipairs {{a, v, Aa, Av}, {v, b, Av, Ab}} do
          for _, u in ipairs(secant(side[1], side[2], side[3], side[4])) do
            if u.kind == t.kind and (pick == nil or math.abs(u.value - v) < math.abs(pick[1].value - v)) then
              pick = {u, side}
            end
          end
        end
        if pick == nil then break end
        best = pick[1]
        a, b, Aa, Ab = pick[2][1], pick[2][2], pick[2][3], pick[2][4]
      end
      local dup = false
      for _, u in ipairs(list) do
        if u.kind == best.kind and math.abs(u.value - best.value) <= 1e-9 * math.max(1, math.abs(best.value)) then dup = true end
      end
      if not dup then list[#list + 1] = best end
    end
  end
  return list, As
end

function methods.transitions(sys, spec)
  local fname = "transitions"
  checksys(sys, fname)
  checkspec(fname, spec, tr_known)
  local name, D
  local A0 = sys._A
  local Aof -- p -> A(p) for a non-affine parameter
  local Kbase = spec.K ~= nil and base_K(sys, fname, spec.K) or nil
  if Kbase then A0 = A0 + sys._B * Kbase end
  if spec.gain ~= nil then
    if sys._B == nil then error("transitions: gain needs inputs, but the system has no B", 2) end
    name = spec.gain
    D = gain_direction(sys, fname, name, spec.layout)
  elseif spec.param ~= nil and spec.direction == nil then
    name = spec.param
    local meta = type(sys.meta) == "table" and sys.meta or {}
    if meta.insect and is_insect_param[name] then
      local build = insect_path(sys, fname, name)
      Aof = function(v)
        local s2 = build(v)
        return Kbase and (s2._A + s2._B * Kbase) or s2._A
      end
    else
      local Dm, p0 = param_direction(sys, fname, name, 2)
      D = Dm
      A0 = A0 - Dm * p0
    end
  elseif spec.direction ~= nil then
    name = spec.param or "p"
    local ok, Dm = pcall(matrix, spec.direction)
    if not ok then error("transitions: direction: " .. tostring(Dm), 2) end
    local r, c = Dm:size()
    if r ~= sys.n or c ~= sys.n then
      error(("transitions: direction is %dx%d, expected %dx%d"):format(r, c, sys.n, sys.n), 2)
    end
    D = Dm
  else
    error("transitions: give gain = 'k4' (a gain name), param = 'l1' (a model parameter) or direction = D (A(p) = A + p D)", 2)
  end
  local g = spec.values and {values = spec.values} or {from = spec.from, to = spec.to, n = spec.n or 400, log = spec.log}
  local vals = grid(fname, name, g)
  if #vals < 2 then error("transitions: the grid needs at least 2 values", 2) end
  local zt = spec.zero_tol or 1e-12
  if not isnum(zt) or zt < 0 then error(("transitions: zero_tol is %s, expected a number >= 0"):format(tostring(zt)), 2) end
  local list
  if Aof then
    local As
    list, As = path_transitions(Aof, vals, zt)
    local same = true
    for k = 2, #As do if (As[k] - As[1]):norm() ~= 0 then same = false break end end
    if same then
      error(("transitions: A does not depend on %s for this insect (its derivatives are given, e.g. a published set); use an insect with computed derivatives (flapdyn.insect(\"drosophila\")), or l1, g or a derivative name"):format(
        name), 2)
    end
  else
    list = core._transitions(A0, D, vals, zt)
    Aof = function(p) return A0 + D * p end
  end
  local dir = vals[#vals] > vals[1] and 1 or -1
  for _, t in ipairs(list) do
    t.name = name
    -- name the mode just past the transition (at the double root it is degenerate)
    local after = t.value + dir * math.max(1e-6 * math.abs(t.value), 1e-9 * math.abs(vals[#vals] - vals[1]))
    local ms = ss.modes(ss.ss {A = Aof(after), states = sys.states})
    -- the mode(s) at the transition: nearest eigenvalue
    local best, bd = nil, math.huge
    for _, md in ipairs(ms) do
      local d = (md.lambda - t.lambda):abs()
      if d < bd then best, bd = md, d end
    end
    t.mode = best and best.name
    base.record(t, "Transition")
  end
  list.name = name
  return setmetatable(list, Transitions)
end

function Transitions.__tostring(list)
  local out = {("%-12s %-14s %-22s %s"):format(list.name or "value", "kind", "lambda [1/s]", "mode")}
  for _, t in ipairs(list) do
    out[#out + 1] = ("%-12.6g %-14s %-22s %s"):format(t.value, t.kind, tostring(t.lambda), t.mode or "")
  end
  if #list == 0 then out[#out + 1] = "(no transitions in the range)" end
  return table.concat(out, "\n")
end

doc(StateSpace.transitions, "StateSpace:transitions", [=[
sys:transitions{gain = "k4", from =, to =, n = 400 [, log, K, layout, zero_tol = 1e-12]} -> list
sys:transitions{direction = D, param = "l1", from =, to =, n =}
  Values of one gain (or of p in A + p D) at which two real modes merge into
  an oscillatory pair (kind "oscillatory"), a pair splits ("real"), or the
  spectral abscissa crosses zero ("unstable" / "stable"): bracketed on the
  grid, then refined by Brent's method on the discriminant or abscissa.
  Entries: kind, value, lambda (eigenvalue there), block, mode (the name of
  that mode just past the transition, in the grid's direction).
  param: l1, g or a derivative name (affine), or for a model built from an
  insect any numeric insect parameter (rho, mass, R, cbar, r1, r2, r3, rcp,
  Phi(_deg), n, Psi_a(_deg), alpha_mid(_deg), chi0(_deg), Ixx..Ixz): the
  model is rebuilt by ins:with at each grid value, transitions bracketed on
  the secants and refined on the rebuilt model.  Unknown names are errors
  listing the accepted ones.]=])

return M
