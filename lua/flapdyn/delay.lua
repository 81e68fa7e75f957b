-- flapdyn.delay: delayed feedback loops: characteristic roots and delay margins.
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local M = {}
local error = base.error -- usage errors at the user's line
local core = require "flapdyn.core"
local doc, isnum, argerr, uerror, call = base.doc, base.isnum, base.argerr, base.uerror, base.call
local fmt, matrix = string.format, core.matrix
local StateSpace = ss.StateSpace
local checksys = ss._checksys
local methods = {}
M.methods = methods

----------------------------------------------------------------- delay
function M.delay_roots(A0, A1, tau, opts)
  opts = opts or {}
  if type(opts) ~= "table" then argerr("delay_roots", "opts", opts, "a table {N =, count =}") end
  base.check_options("delay_roots", opts, {N = 1, count = 1}, "opts")
  if not isnum(tau) or tau < 0 then argerr("delay_roots", "tau", tau, "a delay >= 0 s") end
  return base.record(call("delay_roots", core._delay_roots, A0, A1, tau, opts.N or 0, opts.count or 10),
    "DelayRoots")
end

function M.delay_margin(A0, A1, opts)
  opts = opts or {}
  if type(opts) ~= "table" then argerr("delay_margin", "opts", opts, "a table {tau_max =, N =}") end
  base.check_options("delay_margin", opts, {tau_max = 1, N = 1}, "opts")
  local tmax = opts.tau_max or 0.1
  if not isnum(tmax) or tmax <= 0 then argerr("delay_margin", "tau_max", tmax, "a delay > 0 s") end
  return call("delay_margin", core._delay_margin, A0, A1, tmax, opts.N or 0)
end

local function delayed_loop(sys, K, fname)
  checksys(sys, fname)
  if sys._B == nil then uerror(fname .. ": the system has no inputs (B is missing)") end
  local Km
  if type(K) == "table" and getmetatable(K) == nil and K[1] == nil then Km = ss._gain_matrix(sys, K, fname, 3)
  else
    local ok, r = pcall(matrix, K)
    if not ok then argerr(fname, "K", K, fmt("a %dx%d gain matrix or a gain table", sys.m, sys.n), 2) end
    Km = r
  end
  local r, c = Km:size()
  if r ~= sys.m or c ~= sys.n then argerr(fname, "K", fmt("%dx%d", r, c), fmt("%dx%d (inputs x states)", sys.m, sys.n), 2) end
  return sys._A, sys._B * Km
end

function methods.delay_margin(sys, K, opts)
  local A0, A1 = delayed_loop(sys, K, "delay_margin")
  return M.delay_margin(A0, A1, opts)
end
function methods.delay_roots(sys, K, tau, opts)
  local A0, A1 = delayed_loop(sys, K, "delay_roots")
  return M.delay_roots(A0, A1, tau, opts)
end


doc(M.delay_roots, "flapdyn.delay_roots", [=[
flapdyn.delay_roots(A0, A1, tau [, {N = 24, count = 10}]) -> roots
  Rightmost characteristic roots of dx/dt = A0 x(t) + A1 x(t - tau) (real part
  descending) by Chebyshev collocation of degree N (Breda et al. 2005).]=])
doc(M.delay_margin, "flapdyn.delay_margin", [=[
flapdyn.delay_margin(A0, A1 [, {tau_max = 0.1, N = 24}]) -> tau, omega
  Smallest delay at which dx/dt = A0 x + A1 x(t - tau) loses stability and the
  crossing frequency (rad/s); 0 if unstable without delay, inf if stable up to
  tau_max.]=])
doc(StateSpace.delay_margin, "StateSpace:delay_margin", "sys:delay_margin(K [, opts]) -> tau, omega   (A0 = A, A1 = B K: feedback c = K x(t - tau))")
doc(StateSpace.delay_roots, "StateSpace:delay_roots", "sys:delay_roots(K, tau [, opts]) -> roots   (A0 = A, A1 = B K)")

return M
