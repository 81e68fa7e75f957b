-- flapdyn.tf: transfer functions of StateSpace models: poles, transmission
-- zeros, zpk / tf per input/output pair (printed readably) and the minimal
-- realisation.  The numerics (zeros by the Rosenbrock pencil, minreal by
-- orthogonal staircases) are in src/engine/flapdyn_lti.c; the frequency
-- domain is flapdyn.lti.
--
-- Conventions: G(s) = C (sI - A)^-1 B + D; G[i][j] is output i <- input j.
local flapdyn = require "flapdyn"
local core = require "flapdyn.core"
local lti = require "flapdyn.lti"

local M = {}

local StateSpace = flapdyn.StateSpace
local matrix, complex, doc = flapdyn.matrix, flapdyn.complex, flapdyn.doc
local uerror, argerr, call = require("flapdyn.base").uerror, require("flapdyn.base").argerr, require("flapdyn.base").call
local checkspec, checksys = require("flapdyn.base").check_options, require("flapdyn.ss")._checksys
local fmt = string.format
local isnum = require("flapdyn.base").isnum -- a finite number
local needs_inputs, pick, siso, poles_of = lti._needs_inputs, lti._pick, lti._siso, lti._poles_of

---------------------------------------------------------------- zeros, zpk, tf
function StateSpace.poles(sys)
  checksys(sys, "poles")
  return poles_of(sys)
end

function StateSpace.zeros(sys, output, input)
  checksys(sys, "zeros")
  needs_inputs(sys, "zeros")
  if output ~= nil or input ~= nil then
    local i, j = pick(sys, "zeros", "output", output), pick(sys, "zeros", "input", input)
    local A, b, c, d = siso(sys, i, j)
    local z, r = call("zeros", core._zeros, A, b, c, {{d}})
    return flapdyn._record(z, "Zeros"), r
  end
  local z, r = call("zeros", core._zeros, sys._A, sys._B, sys._C, sys._D)
  return flapdyn._record(z, "Zeros"), r
end

-- polynomial coefficients (descending) of prod (s - r_k), real parts
local function poly(roots)
  local c = {complex(1, 0)}
  for _, r in ipairs(roots) do
    local nc = {}
    for k = 1, #c + 1 do
      local a = c[k] or complex(0, 0)
      local b = c[k - 1] and c[k - 1] * r or complex(0, 0)
      nc[k] = a - b
    end
    c = nc
  end
  local out = {}
  for k = 1, #c do out[k] = c[k].re end
  return out
end

local function fmt_coef(x)
  local s = fmt("%.5g", x)
  return s
end

-- "s^2 + 3 s + 2" from descending coefficients
local function poly_str(c)
  local deg = #c - 1
  local parts = {}
  for k, a in ipairs(c) do
    local pw = deg - k + 1
    if a ~= 0 then
      local mag = math.abs(a)
      local term
      if pw == 0 then term = fmt_coef(mag)
      else
        term = (mag == 1 and "" or (fmt_coef(mag) .. " ")) .. (pw == 1 and "s" or ("s^" .. pw))
      end
      if #parts == 0 then parts[1] = (a < 0 and "-" or "") .. term
      else parts[#parts + 1] = (a < 0 and "- " or "+ ") .. term end
    end
  end
  return #parts > 0 and table.concat(parts, " ") or "0"
end

-- "(s + 1) (s^2 + 2 s + 5)" from roots (conjugate pairs as quadratics)
local function factor_str(roots)
  local used, parts = {}, {}
  for k, r in ipairs(roots) do
    if not used[k] then
      used[k] = true
      local tol = 1e-9 * math.max(1, r:abs())
      if math.abs(r.im) <= tol then
        parts[#parts + 1] = r.re == 0 and "s" or fmt("(s %s %s)", r.re < 0 and "+" or "-", fmt_coef(math.abs(r.re)))
      else
        for l = k + 1, #roots do
          if not used[l] and (roots[l] - r:conj()):abs() <= 1e-6 * math.max(1, r:abs()) then used[l] = true; break end
        end
        parts[#parts + 1] = "(" .. poly_str({1, -2 * r.re, r.re * r.re + r.im * r.im}) .. ")"
      end
    end
  end
  return #parts > 0 and table.concat(parts, " ") or "1"
end

local ZPK = {__name = "flapdyn.ZPK"}
ZPK.__index = ZPK
flapdyn.ZPK = ZPK
local TF = {__name = "flapdyn.TF"}
TF.__index = TF
flapdyn.TF = TF
local TFMatrix = {__name = "flapdyn.TFMatrix"}
TFMatrix.__index = TFMatrix

local function label(z) return fmt("%s <- %s", z.output, z.input) end

function ZPK.__tostring(z)
  if z.k == 0 then return label(z) .. ":  0" end
  return fmt("%s:  %s %s / %s", label(z), fmt_coef(z.k), factor_str(z.zeros), factor_str(z.poles))
end

function TF.__tostring(t)
  local num, den = poly_str(t.num), poly_str(t.den)
  local w = math.max(#num, #den)
  local pad = function(s) return string.rep(" ", (w - #s) // 2) .. s end
  local head = label(t) .. ":"
  local ind = string.rep(" ", #head + 2)
  return table.concat({ind .. pad(num), head .. "  " .. string.rep("-", w), ind .. pad(den)}, "\n")
end

function TFMatrix.__tostring(t)
  local out = {}
  for i = 1, #t do for j = 1, #t[i] do out[#out + 1] = tostring(t[i][j]) end end
  return table.concat(out, "\n")
end

local function zpk_pair(sys, i, j)
  local A, b, c, d = siso(sys, i, j)
  local poles = poles_of(sys)
  local ok, zs = pcall(core._zeros, A, b, c, {{d}})
  local z = {output = sys.outputs[i], input = sys.inputs[j], poles = {}, zeros = {}, k = 0}
  for k, p in ipairs(poles) do z.poles[k] = p end
  -- gain from G at s0 = j w0 beyond every pole and zero: k = G(s0) prod(s0 - p) / prod(s0 - z)
  local R = 1
  for _, p in ipairs(poles) do R = math.max(R, p:abs()) end
  if ok then for _, q in ipairs(zs) do R = math.max(R, q:abs()) end end
  local w0 = 2.5 * R
  local re, im = core._freqresp(A, b, c, {{d}}, {w0})
  local G = complex(re[1][1], im[1][1])
  if not ok or G:abs() == 0 then return setmetatable(z, ZPK) end -- G = 0: no zeros, k = 0
  for k, q in ipairs(zs) do z.zeros[k] = q end
  local s0 = complex(0, w0)
  local g = G
  for _, p in ipairs(poles) do g = g * (s0 - p) end
  for _, q in ipairs(zs) do g = g / (s0 - q) end
  z.k = g.re
  -- a biproper pair (d ~= 0, n finite zeros): G(inf) = d is the gain exactly
  if d ~= 0 and #zs == #poles then z.k = d end
  return setmetatable(z, ZPK)
end

local function per_pair(sys, fname, output, input, f)
  checksys(sys, fname)
  needs_inputs(sys, fname)
  if output ~= nil or input ~= nil then
    return f(sys, pick(sys, fname, "output", output), pick(sys, fname, "input", input))
  end
  local t = setmetatable({}, TFMatrix)
  for i = 1, sys.p do
    t[i] = {}
    for j = 1, sys.m do t[i][j] = f(sys, i, j) end
  end
  return t
end

function StateSpace.zpk(sys, output, input) return per_pair(sys, "zpk", output, input, zpk_pair) end

function StateSpace.tf(sys, output, input)
  return per_pair(sys, "tf", output, input, function(s, i, j)
    local z = zpk_pair(s, i, j)
    local num = poly(z.zeros)
    for k = 1, #num do num[k] = num[k] * z.k end
    return setmetatable({output = z.output, input = z.input, num = num, den = poly(z.poles)}, TF)
  end)
end

---------------------------------------------------------------- minreal
local MINREAL_OPTS = {tol = true}
function StateSpace.minreal(sys, opts)
  checksys(sys, "minreal")
  needs_inputs(sys, "minreal")
  opts = opts or {}
  checkspec("minreal", opts, MINREAL_OPTS)
  local tol = opts.tol or 0
  if not isnum(tol) or tol < 0 or tol >= 1 then argerr("minreal", "tol", tol, "a relative tolerance in [0, 1)") end
  local A, B, C = call("minreal", core._minreal, sys._A, sys._B, sys._C, tol)
  if A == nil then
    uerror("minreal: no state is both controllable and observable (the system is the static gain D)")
  end
  local r = A:size()
  local states = {}
  for k = 1, r do states[k] = "x" .. k end
  local out = {}
  for _, s in ipairs(sys.outputs) do out[#out + 1] = sys.index[s] and (s .. "_y") or s end
  local red = flapdyn.ss {A = A, B = B, C = C, D = sys._D, states = states, inputs = sys.inputs,
    outputs = out, input_units = sys.input_units, output_units = sys.output_units,
    name = (sys.name or "system") .. " (minimal)"}
  return red
end

---------------------------------------------------------------- docs
doc(StateSpace.poles, "StateSpace:poles", [[
sys:poles() -> list of Complex: the eigenvalues of A (as sys:eig(true)),
  the poles of every G_ij before cancellations (python-control's poles()).]])
doc(StateSpace.zeros, "StateSpace:zeros", [[
sys:zeros([output, input]) -> list of Complex, normal rank
  Invariant (transmission) zeros of the system, any numbers of outputs and
  inputs: the s at which [sI - A, -B; C, D] loses rank below its normal
  rank.  The pencil is reduced by orthogonal row and column compressions
  (Emami-Naeini & Van Dooren 1982, SLICOT AB08ND, as Octave's zero and
  MATLAB's tzero) to a square pencil of full normal rank, whose generalized
  eigenvalues (LAPACK dggev) are the zeros; rank decisions by SVD above
  (n + p)(n + m) eps ||[A B; C D]||_F after a diagonal state balancing.
  A system with p ~= m usually has none (an empty list).  With an output
  and an input (names or indices): the zeros of that SISO pair.  The second
  value is the normal rank of G(s) (its rank at almost every s).  A system
  whose G(s) has normal rank below min(p, m) (every s is a zero: e.g. two
  equal inputs, or an output without a path) is an error that names the
  rank.]])
doc(StateSpace.zpk, "StateSpace:zpk", [[
sys:zpk([output, input]) -> ZPK (one pair) or a table t[i][j] of them
  Zeros, poles (all n eigenvalues of A, as scipy.signal.ss2zpk) and gain k
  of G_ij(s) = k prod(s - z) / prod(s - p).  Prints as
  "y <- u:  k (s + 1) (s^2 + 2 s + 5) / ...".  A pair with G = 0 has k = 0.]])
doc(StateSpace.tf, "StateSpace:tf", [[
sys:tf([output, input]) -> TF (one pair) or a table t[i][j] of them
  Numerator and denominator coefficients in descending powers of s (tf.num,
  tf.den; den monic of degree n, as scipy.signal.ss2tf without its leading
  zeros), from the zeros, poles and gain of sys:zpk; prints as a fraction.]])
doc(StateSpace.minreal, "StateSpace:minreal", [[
sys:minreal([{tol = sqrt(eps)}]) -> StateSpace
  A minimal realisation: the states balanced (diagonal scaling by powers
  of 2, as SLICOT TB01ID), the controllable part by the orthogonal
  staircase of (A, B), then the observable part of that by the staircase
  of (A', C').  SVD rank decisions, each block against the norm of its
  own matrix: the first block (B, or C in the dual) keeps the singular
  values above tol ||B||_F (tol ||C||_F), the later blocks (parts of A)
  those above tol ||A||_F, all of the balanced system; so the order does
  not change with the units of the states, inputs, outputs or time.  States are renamed x1..xr (they mix the original ones);
  inputs, outputs, D are kept (outputs named as states get a "_y" suffix).]])

M.poly = poly
return M
