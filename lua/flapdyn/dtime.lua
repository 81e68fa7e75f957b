-- flapdyn.dtime: discrete time (c2d, d2c, dlqr, discrete responses) and
-- estimation (lqe / kalman, continuous and discrete, by duality with
-- lqr / dlqr).  A discrete StateSpace carries its sample time sys.dt (s):
-- x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].
--
-- A module: it requires what it uses, adds its functions to flapdyn and
-- flapdyn.StateSpace and returns them.
local flapdyn = require "flapdyn"

local core = flapdyn.core
local matrix = flapdyn.matrix
local StateSpace = flapdyn.StateSpace
local doc = flapdyn.doc
local checksys = require("flapdyn.ss")._checksys
local checkspec = require("flapdyn.base").check_options
local show = require("flapdyn.base").showv

local error = require("flapdyn.base").error -- usage errors at the user's line

local M = {}

local isnum = require("flapdyn.base").isnum
local set = require("flapdyn.base").set
-- an engine error, named by the function, at the user's line
local call = require("flapdyn.base").call

--- flapdyn._wingbeat_hz(sys) -> the wingbeat frequency (Hz) a model knows, or nil
function flapdyn._wingbeat_hz(sys)
  local meta = type(sys.meta) == "table" and sys.meta or nil
  if not meta then return nil end
  if isnum(meta.wingbeat_hz) and meta.wingbeat_hz > 0 then return meta.wingbeat_hz end
  local ins = meta.insect
  local ok, n = pcall(function() return ins and ins.n end)
  if ok and isnum(n) and n > 0 then return n end
  return nil
end

--- flapdyn._continuous_A(sys): log(Ad)/dt, whose eigenvalues are s = log(z)/dt
--- (same eigenvectors as Ad): the modes table of a discrete system.
function flapdyn._continuous_A(sys)
  return call("modes", core.logm, sys._A) * (1 / sys.dt)
end

local function copy_names(sys, extra)
  local t = {states = sys.states, inputs = #sys.inputs > 0 and sys.inputs or nil, outputs = sys.outputs,
    state_units = sys.state_units, input_units = sys.input_units, output_units = sys.output_units,
    meta = sys.meta}
  for k, v in pairs(extra) do t[k] = v end
  return t
end

local METHODS = {zoh = true, foh = true, tustin = true, bilinear = "tustin"}

local function method_arg(fname, method)
  method = method or "zoh"
  local m = METHODS[method]
  if not m then
    error(("%s: method is %s, expected \"zoh\", \"foh\" or \"tustin\""):format(fname,
      show(method)), 3)
  end
  return m == true and method or m
end

local function sample_time(sys, fname, dt)
  if dt == "wingbeat" then
    local f = flapdyn._wingbeat_hz(sys)
    if not f then
      error(("%s: dt is 'wingbeat', but this model does not know its wingbeat frequency (build it from an insect, or set meta.wingbeat_hz)"):format(fname), 3)
    end
    return 1 / f
  end
  if not (isnum(dt) and dt > 0) then
    error(("%s: dt is %s, expected a sample time > 0 (s) or \"wingbeat\""):format(fname,
      show(dt)), 3)
  end
  return dt
end

local C2D_OPTS = set {"prewarp"}

--- sys:c2d(dt [, method = "zoh"] [, {prewarp = w0}]) -> discrete StateSpace
function StateSpace.c2d(sys, dt, method, opts)
  checksys(sys, "c2d")
  if sys.dt then error(("c2d: the system is already discrete (dt = %g s)"):format(sys.dt), 2) end
  dt = sample_time(sys, "c2d", dt)
  method = method_arg("c2d", method)
  opts = opts or {}
  checkspec("c2d", opts, C2D_OPTS)
  local w0 = opts.prewarp or 0
  if not (isnum(w0) and w0 >= 0) then
    error(("c2d: prewarp is %s, expected a frequency >= 0 (rad/s)"):format(show(w0)), 2)
  end
  if w0 > 0 and method ~= "tustin" then error("c2d: prewarp is only for method \"tustin\"", 2) end
  local Ad, Bd, Cd, Dd = call("c2d", core._c2d, sys._A, sys._B, sys._C, sys._D, dt, method, w0)
  local d = flapdyn.ss(copy_names(sys, {A = Ad, B = Bd, C = Cd, D = Dd, dt = dt,
    outputs = flapdyn._output_names(sys.states, sys.inputs, Cd, Dd or matrix(sys.p, 1, 0), sys.outputs),
    name = (sys.name or "system") .. (" (%s, dt = %g s)"):format(method, dt)}))
  d.method, d.prewarp = method, w0 > 0 and w0 or nil
  return d
end

--- sys:d2c([method = "zoh"] [, {prewarp = w0}]) -> continuous StateSpace
function StateSpace.d2c(sys, method, opts)
  checksys(sys, "d2c")
  if not sys.dt then error("d2c: the system is continuous (no dt), expected a discrete system", 2) end
  method = method_arg("d2c", method or sys.method)
  opts = opts or {}
  checkspec("d2c", opts, C2D_OPTS)
  local w0 = opts.prewarp or sys.prewarp or 0
  if not (isnum(w0) and w0 >= 0) then
    error(("d2c: prewarp is %s, expected a frequency >= 0 (rad/s)"):format(show(w0)), 2)
  end
  local A, B, C, D = call("d2c", core._d2c, sys._A, sys._B, sys._C, sys._D, sys.dt, method, w0)
  return flapdyn.ss(copy_names(sys, {A = A, B = B, C = C, D = D,
    outputs = flapdyn._output_names(sys.states, sys.inputs, C, D or matrix(sys.p, 1, 0), sys.outputs),
    name = (sys.name or "system") .. " (continuous)"}))
end
M.c2d, M.d2c = StateSpace.c2d, StateSpace.d2c

----------------------------------------------------------------- weights
local function weight(fname, name, x, n)
  if x == nil then return flapdyn.eye(n) end
  if type(x) == "number" and n == 1 then x = {x} end
  if type(x) == "table" and getmetatable(x) == nil and type(x[1]) == "number" then
    if #x ~= n then error(("%s: %s has %d diagonal entries, expected %d"):format(fname, name, #x, n), 3) end
    local W = flapdyn.zeros(n, n)
    for i = 1, n do
      if not isnum(x[i]) then error(("%s: %s[%d] is %s, expected a finite number"):format(fname, name, i, show(x[i])), 3) end
      W[i][i] = x[i]
    end
    return W
  end
  local ok, W = pcall(matrix, x)
  if not ok then
    error(("%s: %s is %s, expected an %dx%d matrix, a list of %d diagonal entries or nil (identity)")
      :format(fname, name, show(x), n, n, n), 3)
  end
  local r, c = W:size()
  if r ~= n or c ~= n then error(("%s: %s is %dx%d, expected %dx%d"):format(fname, name, r, c, n, n), 3) end
  return W
end

-- the DARE's default is 8 Newton steps per phase (standard, then Joseph
-- form, each with a line search), the CARE's 4
local function refine_arg(fname, r, default)
  r = r or default or 4
  if math.type(r) ~= "integer" or r < 0 or r > 50 then
    error(("%s: refine is %s, expected an integer 0..50"):format(fname, show(r)), 3)
  end
  return r
end

local DLQR_OPTS = set {"Q", "R", "N", "refine"}

--- flapdyn.dlqr(sys | A, B, {Q =, R =, refine =}) -> K, P, poles, residual
function flapdyn.dlqr(a, b, spec)
  local A, B
  if getmetatable(a) == StateSpace then
    if not a.dt then error("dlqr: the system is continuous (no dt): use sys:lqr, or sys:c2d(dt) first", 2) end
    if a.m == 0 then error("dlqr: the system has no inputs (B is missing)", 2) end
    A, B, spec = a._A, a._B, b
  else
    local ok1, A1 = pcall(matrix, a)
    local ok2, B1 = pcall(matrix, b)
    if not (ok1 and ok2) then error("dlqr: expected a discrete StateSpace or matrices A, B", 2) end
    A, B = A1, B1
  end
  spec = spec or {}
  checkspec("dlqr", spec, DLQR_OPTS)
  local n = A:size()
  local _, m = B:size()
  local Q = weight("dlqr", "Q", spec.Q, n)
  local R = weight("dlqr", "R", spec.R, m)
  local N = require("flapdyn.control")._cross_weight("dlqr", spec.N, n, m)
  local P, K, poles, res = call("dlqr", core._dare, A, B, Q, R, refine_arg("dlqr", spec.refine, 8), N)
  return K, P, poles, res
end
function StateSpace.dlqr(sys, spec)
  checksys(sys, "dlqr")
  return flapdyn.dlqr(sys, spec)
end
M.dlqr = flapdyn.dlqr

----------------------------------------------------------------- estimation
local LQE_OPTS = set {"G", "QN", "RN", "NN", "refine"}

--- sys:lqe{G =, QN =, RN =} -> L, P, poles, residual
-- Plant x' = A x + B u + G w, y = C x + D u + v, E ww' = QN, E vv' = RN;
-- the estimator x^' = A x^ + B u + L (y - C x^ - D u).  By duality L = -K'
-- of lqr/dlqr on (A', C') with Q = G QN G', R = RN, P the error covariance.
function StateSpace.lqe(sys, spec)
  checksys(sys, "lqe")
  spec = spec or {}
  checkspec("lqe", spec, LQE_OPTS)
  local n, p = sys.n, sys.p
  local G = spec.G
  if G == nil then G = flapdyn.eye(n) else
    local ok, Gm = pcall(matrix, G)
    if not ok then error("lqe: G: " .. tostring(Gm), 2) end
    local r = Gm:size()
    if r ~= n then error(("lqe: G has %d rows, expected %d (the states)"):format(r, n), 2) end
    G = Gm
  end
  local _, nw = G:size()
  local QN = weight("lqe", "QN", spec.QN, nw)
  local RN = weight("lqe", "RN", spec.RN, p)
  local Qd = G * QN * G:t()
  -- cross-covariance E w v' = NN: with S = G NN, the equivalent uncorrelated
  -- problem has A~ = A - S RN^-1 C and Q~ = G QN G' - S RN^-1 S'
  local A, S, Ri = sys._A, nil, nil -- Ri: S RN^-1
  if spec.NN ~= nil then
    local ok, Nm = pcall(matrix, spec.NN)
    local r, c = 0, 0
    if ok then r, c = Nm:size() end
    if not ok or r ~= nw or c ~= p then
      error(("lqe: NN is %s, expected a %dx%d matrix (E w v', noise inputs x outputs)")
        :format(ok and (r .. "x" .. c) or show(spec.NN), nw, p), 2)
    end
    S = G * Nm
    -- X = RN^-1 S' (the engine's linear solve: RN X = S'), so S RN^-1 = X'
    local okr, X = pcall(core._dcstate, RN, S:t() * -1, false)
    if not okr then error("lqe: RN is singular, expected a positive definite RN", 2) end
    Ri = X:t()
    A = A - Ri * sys._C
    Qd = Qd - S * X
  end
  for i = 1, n do for j = i + 1, n do local v = 0.5 * (Qd[i][j] + Qd[j][i]); Qd[i][j] = v; Qd[j][i] = v end end
  local refine = refine_arg("lqe", spec.refine, sys.dt and 8 or 4)
  local P, K, poles, res
  if sys.dt then
    P, K, poles, res = call("lqe", core._dare, A:t(), sys._C:t(), Qd, RN, refine)
  else
    P, K, poles, res = call("lqe", core._care, A:t(), sys._C:t(), Qd, RN, refine)
  end
  -- L = -K' (+ S RN^-1 with cross-covariance); discrete: the predictor gain
  -- L = (A P C' + S) (C P C' + RN)^-1
  local L = K:t() * -1
  if S then L = L + Ri end
  return L, P, poles, res
end
M.lqe = StateSpace.lqe

--- flapdyn.kalman(sys, {G =, QN =, RN =}) -> estimator StateSpace, L, P
-- The estimator as a system: inputs (u, y), outputs the estimates x^ (the
-- names of the states with a "_hat" suffix), A - L C, [B - L D, L], I, 0.
function flapdyn.kalman(sys, spec)
  checksys(sys, "kalman")
  local L, P = StateSpace.lqe(sys, spec)
  local n, m, p = sys.n, sys.m, sys.p
  local Ae = sys._A - L * sys._C
  local Be = matrix(n, m + p, 0)
  local BLD = m > 0 and (sys._B - L * sys._D) or nil
  for i = 1, n do
    for j = 1, m do Be[i][j] = BLD[i][j] end
    for j = 1, p do Be[i][m + j] = L[i][j] end
  end
  local outs, ins = {}, {}
  for i, s in ipairs(sys.states) do outs[i] = s .. "_hat" end
  for j = 1, m do ins[j] = sys.inputs[j] end
  for j = 1, p do ins[m + j] = sys.outputs[j] .. "_meas" end
  local est = flapdyn.ss {A = Ae, B = Be, C = flapdyn.eye(n), D = matrix(n, m + p, 0),
    states = outs, outputs = nil, inputs = ins, dt = sys.dt,
    name = (sys.name or "system") .. " (Kalman estimator)", state_units = sys.state_units}
  est.L, est.P = L, P
  return est, L, P
end
function StateSpace.kalman(sys, spec) return flapdyn.kalman(sys, spec) end
M.kalman = flapdyn.kalman

----------------------------------------------------------------- discrete responses
local function dtraj(sys, X, U, kind)
  local nt = X:size()
  local ts = {}
  for k = 1, nt do ts[k] = (k - 1) * sys.dt end
  local tr = require("flapdyn.response")._lti_traj(sys, ts, X, U, kind)
  tr.dt = sys.dt
  return tr
end

local function nsamples(sys, fname, T)
  if T == nil then
    local r = 0
    local vals = flapdyn.eig(sys._A, true)
    for k = 1, #vals do r = math.max(r, vals[k]:abs()) end
    local steps = r > 0 and r < 1 and math.log(1e-3) / math.log(r) or 100
    return math.floor(math.min(math.max(steps, 20), 1e6)) + 1
  end
  if not (isnum(T) and T > 0) then error(("%s: T is %s, expected a horizon > 0 (s)"):format(fname, show(T)), 3) end
  return math.floor(T / sys.dt + 0.5) + 1
end

local state_vec, input_idx = require("flapdyn.response")._state_vector, require("flapdyn.response")._input_index

-- the discrete counterparts of sim.lua's LTI responses (dispatched there on sys.dt)
function flapdyn._dinitial(sys, x0, T)
  checksys(sys, "initial")
  local nt = nsamples(sys, "initial", T)
  return dtraj(sys, call("initial", core._dlsim, sys._A, nil, state_vec(sys, x0, "initial"), nt, nil), nil, "initial (discrete)")
end
function flapdyn._dstep(sys, input, T, opts)
  checksys(sys, "step")
  local j = input_idx(sys, input, "step")
  local nt = nsamples(sys, "step", T)
  local U = matrix(nt, sys.m, 0)
  for k = 1, nt do U[k][j] = 1 end
  return dtraj(sys, call("step", core._dlsim, sys._A, sys._B, state_vec(sys, opts and opts.x0, "step"), nt, U), U, "step (discrete)")
end
function flapdyn._dimpulse(sys, input, T)
  checksys(sys, "impulse")
  -- unit pulse u[0] = 1/dt (the sampled Dirac, as MATLAB's impulse for discrete systems: u[0] = 1)
  local j = input_idx(sys, input, "impulse")
  local nt = nsamples(sys, "impulse", T)
  local U = matrix(nt, sys.m, 0)
  U[1][j] = 1
  return dtraj(sys, call("impulse", core._dlsim, sys._A, sys._B, nil, nt, U), U, "impulse (discrete, u[0] = 1)")
end
function flapdyn._dlsim(sys, u, nt_or_t, x0)
  checksys(sys, "lsim")
  if sys.m == 0 then error("lsim: the system has no inputs (B is missing)", 3) end
  if sys.m == 1 and type(u) == "table" and getmetatable(u) == nil and type(u[1]) == "number" then
    local col = {}
    for k = 1, #u do col[k] = {u[k]} end
    u = col
  end
  local ok, U = pcall(matrix, u)
  if not ok then error(("lsim: u is not a matrix of samples (samples x %d inputs)"):format(sys.m), 3) end
  if sys.m == 1 then
    local r, c = U:size()
    if r == 1 and c > 1 then U = U:t() end
  end
  local nt, c = U:size()
  if c ~= sys.m then error(("lsim: u has %d columns, expected %d (the inputs)"):format(c, sys.m), 3) end
  return dtraj(sys, call("lsim", core._dlsim, sys._A, sys._B, state_vec(sys, x0, "lsim"), nt, U), U, "lsim (discrete)")
end

----------------------------------------------------------------- docs
doc(StateSpace.c2d, "StateSpace:c2d", [=[
sys:c2d(dt [, method = "zoh"] [, {prewarp = w0}]) -> discrete StateSpace
  Discretise with sample time dt (s), or dt = "wingbeat" (one wingbeat
  period, for a model that knows its wingbeat frequency).  Methods (as
  scipy.signal.cont2discrete): "zoh" exp([A B; 0 0] dt); "foh" the
  triangle hold by the augmented exponential of [A B 0; 0 0 I; 0 0 0] dt
  (Bd = M12 - M13 + M11 M13, Dd = D + C M13); "tustin" (or "bilinear")
  s = (2/T)(z-1)/(z+1), with prewarp w0 (rad/s) T = 2 tan(w0 dt/2)/w0 so
  the frequency response matches at w0.  The result carries dt; its
  step/impulse/initial/lsim are discrete, its modes are those of s =
  log(z)/dt.]=])
doc(StateSpace.d2c, "StateSpace:d2c", [=[
sys:d2c([method] [, {prewarp = w0}]) -> continuous StateSpace
  The inverse of c2d: "zoh" by the principal matrix logarithm of [Ad Bd; 0 I]
  (flapdyn.logm), "foh" by A = log(Ad)/dt and the linear solve of Bd = F B,
  Dd = D + C W13 B for B and D (F, W13 the triangle hold's blocks of A),
  "tustin" by the inverse bilinear map.  The method (and
  prewarp) default to those the system was made with (else "zoh").  A pole
  on the negative real axis (z <= 0) has no zoh or foh counterpart: an error.]=])
doc(flapdyn.dlqr, "flapdyn.dlqr", [=[
flapdyn.dlqr(sys, {Q =, R = [, N =, refine = 8]}) or flapdyn.dlqr(A, B, {...}) -> K, P, poles, residual
  Discrete LQR: P solves the DARE A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0
  (stabilising solution: ordered QZ of the extended symplectic pencil
  [A 0 B; -Q I 0; 0 0 R] - z [I 0 0; 0 A' 0; 0 -B' 0], then up to `refine`
  Newton steps); K = -(R + B'PB)^-1 B'PA for u = K x, poles = eig(A + B K)
  (inside the unit circle).  residual (relative) = ||Res||_F / || |Q| + |P|
  + |A'||P||A| + |A'PB| |S^-1| |B'PA| ||_F (S = R + B'PB); above 1e-8 it is
  an error.  Q, R: matrices or diagonals; default identities.  Also
  sys:dlqr{...}.  N (n x m): the cross weight of the cost x'Qx + u'Ru +
  2x'Nu (MATLAB's dlqr(A, B, Q, R, N)): A'PA - P - (A'PB + N) S^-1 (B'PA
  + N') + Q = 0, K = -S^-1 (B'PA + N'), by the change of variables
  A - B R^-1 N', Q - N R^-1 N' (R by Cholesky) and Newton steps on the
  equation with N, whose residual is the one returned; [Q N; N' R] must be
  positive semidefinite.]=])
doc(StateSpace.dlqr, "StateSpace:dlqr", "sys:dlqr{Q =, R = [, N =]} -> K, P, poles, residual   (flapdyn.dlqr on a discrete system)")
doc(StateSpace.lqe, "StateSpace:lqe", [=[
sys:lqe{G = I, QN = I, RN = I [, NN = 0] [, refine = 4]} -> L, P, poles, residual
  Kalman gain for x' = A x + B u + G w, y = C x + D u + v, E ww' = QN,
  E vv' = RN, E wv' = NN (w, v white): the estimator x^' = A x^ + B u +
  L (y - C x^ - D u) with poles eig(A - L C).  By duality, L = -K' of the
  LQR of (A', C') with Q = G QN G', R = RN; P is the steady error
  covariance (CARE; DARE for a discrete system, where L = A P C' (C P C' +
  RN)^-1 is the predictor gain, as Octave's kalman/dlqe).  With NN (nw x
  p), S = G NN: the same for A - S RN^-1 C and Q = G QN G' - S RN^-1 S',
  and L = (P C' + S) RN^-1 (discrete: (A P C' + S)(C P C' + RN)^-1), as
  MATLAB's lqe(A, G, C, Q, R, N).]=])
doc(flapdyn.kalman, "flapdyn.kalman", [=[
flapdyn.kalman(sys, {G =, QN =, RN =}) -> estimator, L, P
  The Kalman estimator (see sys:lqe) as a StateSpace: inputs (u..., then
  <output>_meas for each measured output), states and outputs x^ (named
  <state>_hat): A - L C, [B - L D, L], I, 0.  Also sys:kalman{...}.]=])
doc(StateSpace.kalman, "StateSpace:kalman", "sys:kalman{G =, QN =, RN =} -> estimator, L, P   (flapdyn.kalman)")
doc(core.logm, "flapdyn.logm", [=[
flapdyn.logm(M) -> L
  The principal matrix logarithm (inverse scaling and squaring: Denman-
  Beavers square roots, then the atanh series); an error for an
  eigenvalue on the closed negative real axis.]=])
doc(core.dlyap, "flapdyn.dlyap", [=[
flapdyn.dlyap(A, C) -> X
  The solution of the Stein (discrete Lyapunov) equation A'XA - X + C = 0,
  by the Cayley transform to a continuous one solved by Bartels-Stewart.]=])

return M
