-- flapdyn.control: controllability (PBH), pole placement, LQR (single and batch), Lyapunov.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local M = {}
local error = base.error -- usage errors at the user's line
local ss = require "flapdyn.ss"
local doc, matrix, isnum, set = base.doc, core.matrix, base.isnum, base.set
local StateSpace = ss.StateSpace
local checkspec, checksys = base.check_options, ss._checksys
local TOL_KEYS, PLACE_KEYS = set {"tol"}, set {"maxiter"}
local methods = {}
M.methods = methods

------------------------------------------------------------ controllability
function methods.controllable(sys, opts)
  checksys(sys, "controllable")
  opts = opts or {}
  if type(opts) ~= "table" then error("controllable: argument must be a table {tol=}", 2) end
  checkspec("controllable", opts, TOL_KEYS)
  local tol = opts.tol or 1e-9
  if not isnum(tol) or tol <= 0 or tol >= 1 then
    error(("controllable: tol is %s, expected a number in (0, 1)"):format(tostring(tol)), 2)
  end
  if sys._B == nil then error("controllable: the system has no inputs (B is missing)", 2) end
  local vals, s, flags = core._pbh(sys._A, sys._B, tol)
  local unc = {}
  local stabilisable = true
  local smin = math.huge
  for k = 1, #vals do
    if s[k] < smin then smin = s[k] end
    if flags[k] then
      unc[#unc + 1] = {lambda = vals[k], s = s[k]}
      if vals[k].re >= 0 then stabilisable = false end
    end
  end
  return #unc == 0, {uncontrollable = unc, stabilisable = stabilisable, s = s, eigenvalues = vals,
    tol = tol, margin = smin}
end

function methods.stabilisable(sys, opts)
  checksys(sys, "stabilisable")
  local _, info = StateSpace.controllable(sys, opts)
  return info.stabilisable, info
end

------------------------------------------------------------ placement, LQR
function methods.place(sys, poles, opts)
  checksys(sys, "place")
  if sys._B == nil then error("place: the system has no inputs (B is missing)", 2) end
  if type(poles) ~= "table" then error(("place: poles is a %s, expected a table of %d numbers or complex numbers"):format(type(poles), sys.n), 2) end
  opts = opts or {}
  if type(opts) ~= "table" then
    error(("place: options are a %s, expected a table {maxiter = n}"):format(type(opts)), 2)
  end
  checkspec("place", opts, PLACE_KEYS, "options")
  local maxiter = opts.maxiter or 50
  if math.type(maxiter) ~= "integer" or maxiter < 1 or maxiter > 10000 then
    error(("place: maxiter is %s, expected an integer in 1..10000"):format(tostring(maxiter)), 2)
  end
  local K, achieved, cond = core._place(sys._A, sys._B, poles, maxiter)
  return K, base.record({poles = achieved, cond = cond}, "PlaceInfo")
end

-- the cross weight N of lqr/dlqr (cost x'Qx + u'Ru + 2x'Nu): nil, or an
-- n x m matrix (states x inputs); its [Q N; N' R] >= 0 is the engine's check
function M._cross_weight(fname, x, n, m)
  if x == nil then return nil end
  local ok, W = pcall(matrix, x)
  local r, c = 0, 0
  if ok then r, c = W:size() end
  if not ok or r ~= n or c ~= m then
    error(("%s: N is %s, expected a %dx%d matrix (states x inputs: the cross weight of 2x'Nu)")
      :format(fname, ok and (r .. "x" .. c) or base.showv(x), n, m), 2)
  end
  for i = 1, n do for j = 1, m do
    if not isnum(W[i][j]) then
      error(("%s: N[%d][%d] is %s, expected a finite number"):format(fname, i, j, tostring(W[i][j])), 2)
    end
  end end
  return W
end

-- a Riccati failure from the engine, raised at the caller's line and
-- named by the method (Ctrl-C passes through unchanged)
local function riccati_error(what, e)
  if type(e) ~= "string" or e:find("interrupted!", 1, true) then error(e, 0) end
  error(what .. ": " .. (e:gsub("^[^\n]-:%d+: ", "")), 3)
end

function methods.lqr(sys, spec)
  checksys(sys, "lqr")
  checkspec("lqr", spec, set {"Q", "R", "N", "refine"})
  if sys._B == nil then error("lqr: the system has no inputs (B is missing)", 2) end
  local function weight(name, x, n)
    if x == nil then return core.eye(n) end
    -- any Lua sequence of numbers is a diagonal: plain tables and those with
    -- a metatable alike (flapdyn.output.decode's JSON arrays carry one)
    if type(x) == "table" and type(x[1]) == "number" then
      if #x ~= n then error(("lqr: %s has %d diagonal entries, expected %d"):format(name, #x, n), 3) end
      local M = core.zeros(n, n)
      for i = 1, n do
        if not isnum(x[i]) then error(("lqr: %s[%d] is %s, expected a finite number"):format(name, i, tostring(x[i])), 3) end
        M[i][i] = x[i]
      end
      return M
    end
    local ok, M = pcall(matrix, x)
    if not ok then error(("lqr: %s: %s"):format(name, tostring(M)), 3) end
    return M
  end
  local Q = weight("Q", spec.Q, sys.n)
  local R = weight("R", spec.R, sys.m)
  local N = M._cross_weight("lqr", spec.N, sys.n, sys.m)
  local refine = spec.refine or 4
  if math.type(refine) ~= "integer" or refine < 0 or refine > 50 then
    error(("lqr: refine is %s, expected an integer 0..50"):format(tostring(refine)), 2)
  end
  local ok, P, K, poles, res = pcall(core._care, sys._A, sys._B, Q, R, refine, N)
  if not ok then riccati_error("lqr", P) end
  return K, P, poles, res
end

--- sys:lqr_batch{Q = rows of diagonals, R = rows of diagonals [, threads, refine]}
local LqrBatch = {}
LqrBatch.__index = LqrBatch
LqrBatch.__name = "flapdyn.LqrBatch"
M.LqrBatch = LqrBatch

function methods.lqr_batch(sys, spec)
  checksys(sys, "lqr_batch")
  checkspec("lqr_batch", spec, set {"Q", "R", "N", "refine", "threads"})
  if sys._B == nil then error("lqr_batch: the system has no inputs (B is missing)", 2) end
  local function rows(name, x, w)
    if x == nil then error(("lqr_batch: %s is missing, expected a Matrix or table of rows of %d diagonal weights"):format(name, w), 3) end
    local ok, M = pcall(matrix, x)
    if not ok then error(("lqr_batch: %s: %s"):format(name, tostring(M)), 3) end
    local _, c = M:size()
    if c ~= w then error(("lqr_batch: %s has %d columns, expected %d diagonal weights"):format(name, c, w), 3) end
    return M
  end
  local Q, R = rows("Q", spec.Q, sys.n), rows("R", spec.R, sys.m)
  local Nr -- the cross weights: row k = item k's N (n x m) row by row
  if spec.N ~= nil then
    local ok, W = pcall(matrix, spec.N)
    local r, c = 0, 0
    if ok then r, c = W:size() end
    if not ok or r ~= (Q:size()) or c ~= sys.n * sys.m then
      error(("lqr_batch: N is %s, expected a %dx%d matrix (a row per item: its %dx%d N row by row)")
        :format(ok and (r .. "x" .. c) or base.showv(spec.N), (Q:size()), sys.n * sys.m, sys.n, sys.m), 2)
    end
    Nr = W
  end
  local refine, threads = spec.refine or 4, spec.threads or 0 -- threads: checked by the engine
  if math.type(refine) ~= "integer" or refine < 0 or refine > 50 then
    error(("lqr_batch: refine is %s, expected an integer 0..50"):format(tostring(refine)), 2)
  end
  local ok, K, res, P = pcall(core._care_batch, sys._A, sys._B, Q, R, refine, threads, Nr)
  if not ok then riccati_error("lqr_batch", K) end
  return setmetatable({Ks = K, Ps = P, residual = res, count = (Q:size()), m = sys.m, n = sys.n}, LqrBatch)
end

-- item k of a batch's packed rows (Ks or Ps) as an r x n matrix
local function batch_item(res, name, packed, r, k)
  if math.type(k) ~= "integer" or k < 1 or k > res.count then
    error(("%s: k is %s, expected an integer in 1..%d"):format(name, tostring(k), res.count), 3)
  end
  local M = core.zeros(r, res.n)
  local row = packed:row(k)
  for i = 1, r do for j = 1, res.n do M[i][j] = row[(i - 1) * res.n + j] end end
  return M
end

--- res:K(k) -> the m x n gain of item k
function LqrBatch.K(res, k) return batch_item(res, "K", res.Ks, res.m, k) end

--- res:P(k) -> the n x n Riccati solution of item k
function LqrBatch.P(res, k) return batch_item(res, "P", res.Ps, res.n, k) end


doc(StateSpace.lqr_batch, "StateSpace:lqr_batch", [=[
sys:lqr_batch{Q = rows, R = rows [, N = rows, threads = 0, refine = 4]} -> LqrBatch
  Many LQR solutions at once, in C over all cores: item k has Q = diag(Q[k])
  and R = diag(R[k]) (Q: count x n, R: count x m, Matrices or tables of rows),
  and the cross weight N (count x n*m: row k is item k's n x m N row by row;
  as sys:lqr{N =}).
  Result: Ks (count x m*n Matrix, row k = item k's K row by row), Ps
  (count x n*n, item k's P row by row), residual (count x 1), count;
  res:K(k) and res:P(k) give item k's K (m x n) and P (n x n).  Same
  method, P, K = -R^-1 B'P and residual as sys:lqr; the first failing item
  is an error that names it.]=])
doc(LqrBatch.K, "LqrBatch:K", "res:K(k) -> the m x n gain matrix of item k of sys:lqr_batch")
doc(LqrBatch.P, "LqrBatch:P", "res:P(k) -> the n x n Riccati solution of item k of sys:lqr_batch")
doc(StateSpace.controllable, "StateSpace:controllable", [=[
sys:controllable([{tol = 1e-9}]) -> bool, info
  PBH rank test on the balanced pair (D^-1 A D, D^-1 B; dgebal, powers of 2):
  mode lambda is uncontrollable when sigma_min([A - lambda I, B~]) <= tol
  ||[A, B~]||_F, B~ being B with columns scaled to ||A||_F.  Eigenvalues
  closer than the sum of their error bounds 1e2 n eps ||A||_F kappa
  (kappa: eigenvalue condition number) share one test.
  info: uncontrollable (list of {lambda, s}), stabilisable, s (relative
  sigma_min per eigenvalue), eigenvalues, margin (smallest s).]=])
doc(StateSpace.stabilisable, "StateSpace:stabilisable", "sys:stabilisable([{tol=}]) -> bool, info: every uncontrollable mode is stable (PBH, see controllable)")
doc(StateSpace.place, "StateSpace:place", [=[
sys:place(poles [, {maxiter = 50}]) -> K, info
  A gain K (c = K x) with eig(A + B K) = poles; multi-input systems get
  well-conditioned eigenvectors by the Tits-Yang iteration (scipy's YT).
  poles: numbers or complex numbers, complex ones in conjugate pairs.
  info: poles (achieved, sorted), cond (eigenvector condition number).]=])
doc(StateSpace.lqr, "StateSpace:lqr", [=[
sys:lqr{Q = , R = [, N = , refine = 4]} -> K, P, poles, residual
  Linear-quadratic regulator: P solves A'P + PA - P G P + Q = 0, G = B R^-1 B'
  (the stabilising solution: the Hamiltonian's ordered Schur form and Newton
  steps, kept only when an error estimate puts K within 8 eps; else the
  ordered QZ of the balanced and scaled pencil [A 0 B; -Q -A' 0; 0 B' R],
  then Newton steps, the last ones with the residual in long double, the
  best iterate kept), K = -R^-1 B' P for
  c = K x.  Q, R: matrices or diagonals (sequences of numbers); default
  identities.  residual: the relative residual of the P returned (long
  double) ||A'P + PA - PGP + Q||_F / (||A'P||_F + ||PA||_F + ||PGP||_F +
  ||Q||_F); above 1e-8 it is an error.
  N (n x m): the cross weight of the cost x'Qx + u'Ru + 2x'Nu: then
  A'P + PA - (PB + N) R^-1 (B'P + N') + Q = 0 and K = -R^-1 (B'P + N')
  (python-control's and MATLAB's lqr(A, B, Q, R, N)), by the change of
  variables A - B R^-1 N', Q - N R^-1 N' (R by Cholesky) and Newton steps
  on the equation with N, whose residual is the one returned; [Q N; N' R]
  must be positive semidefinite (Q >= 0 alone is not enough:
  Q - N R^-1 N' >= 0 is what is checked).]=])
doc(core.lyap, "flapdyn.lyap", [=[
flapdyn.lyap(A, C) -> X
  The solution of the Lyapunov equation A'X + XA + C = 0 (Bartels-Stewart).]=])

return M
