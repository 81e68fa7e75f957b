-- tests/lua/test_faults.lua: numerical faults give a clear error (naming what
-- went wrong, and when) or a documented soft result -- never a silent NaN.
--
-- Each test uses the public function when it exists and otherwise the C
-- entry point it is built on (flapdyn.core._*), so the engine path is covered
-- either way; tests whose functions do not exist at all are listed by
-- skip() at the end.  Numbers asserted come from closed forms:
--   y' = y^2, y(0) = 1          blows up at t* = 1/y(0) = 1 s
--   p' = (D/I) p, D/I = 1 1/s   passes 1e150 at t = ln(1e150) = 345.39 s
--   undamped rotation (D = 0)  p stays p0, phi = p0 t
--   scalar CARE a=b=q=r=1      P = 1 + sqrt(2), K = -(1 + sqrt(2)) (c = K x)
local core = flapdyn.core
local M = flapdyn.matrix
local skipped = {}
local function skip(what) skipped[#skipped + 1] = what end
local function finite(x) return type(x) == "number" and x == x and x ~= math.huge and x ~= -math.huge end
local function all_finite(m)
  local r, c = m:size()
  for i = 1, r do for j = 1, c do if not finite(m[i][j]) then return false end end end
  return true
end
-- "at t = 345.9 s" -> 345.9
local function time_in(msg) return tonumber(tostring(msg):match("at t = ([%d%.e%+%-]+)")) end

local E3 = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}
local Z3 = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}
local rot3 = core._rot3 -- (model, x0, times, opts)

------------------------------------------------------------------ inertia
if rot3 then
  test("singular inertia is refused, naming the moments", function()
    local msg = T.err("not positive definite", rot3, {I = {{1, 0, 0}, {0, 0, 0}, {0, 0, 1}}, D = E3},
      {0, 0, 0, 0, 0, 0}, {0, 1}, {})
    T.ok(msg:find("Iyy = 0", 1, true), msg)
  end)
  test("indefinite inertia is refused", function()
    T.err("not positive definite", rot3, {I = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}}, D = E3},
      {0, 0, 0, 0, 0, 0}, {0, 1}, {})
  end)
  test("indefinite inertia with positive diagonal (negative eigenvalue) is refused", function()
    -- eigenvalues of [[1,2,0],[2,1,0],[0,0,1]] are 3, -1, 1
    T.err("positive definite", rot3, {I = {{1, 2, 0}, {2, 1, 0}, {0, 0, 1}}, D = E3},
      {0, 0, 0, 0, 0, 0}, {0, 1}, {})
  end)
  test("asymmetric inertia is refused", function()
    T.err("symmetric", rot3, {I = {{1, 0.5, 0}, {0, 1, 0}, {0, 0, 1}}, D = E3},
      {0, 0, 0, 0, 0, 0}, {0, 1}, {})
  end)
  test("non-finite inertia is refused", function()
    T.err("finite", rot3, {I = {{1, 0, 0}, {0, 0 / 0, 0}, {0, 0, 1}}, D = E3}, {0, 0, 0, 0, 0, 0}, {0, 1}, {})
  end)
else
  skip("inertia checks (no flapdyn.core._rot3)")
end

if flapdyn.insect then
  local base = flapdyn.insect("paper")
  test("an insect with zero, negative or NaN mass, inertia, size or frequency is refused", function()
    for _, field in ipairs {"mass", "Ixx", "Iyy", "Izz", "R", "cbar", "rho", "n"} do
      for _, v in ipairs {0, -1e-6, 0 / 0, math.huge} do
        local ok, err = pcall(base.with, base, {[field] = v})
        T.ok(not ok, ("insect with %s = %s was accepted"):format(field, tostring(v)))
        T.ok(tostring(err):find("field '" .. field .. "'", 1, true),
          "error does not name the field: " .. tostring(err))
      end
    end
  end)
  test("an insect inertia made indefinite by Ixz is refused", function()
    -- Ixx Izz - Ixz^2 < 0: the tensor has a negative eigenvalue
    local ixz = 2 * math.sqrt(base.Ixx * base.Izz)
    T.err("positive definite", base.with, base, {Ixz = ixz})
  end)
else
  skip("insect morphology checks (no flapdyn.insect)")
end
if flapdyn.simulate then
  test("simulate: singular body inertia is refused, naming the moment", function()
    T.err("Iyy is 0", flapdyn.simulate, {body = {Ixx = 1, Iyy = 0, Izz = 1, Ixz = 0, Lp = -1, Mq = -1,
      Nr = -1, L_dPhi = 1, M_barPhi = 1, N_dTheta = 1}, omega0 = {1, 0, 0}, t = 1})
  end)
end

------------------------------------------------------------------ damping
if rot3 then
  test("zero damping: neutral rotation p = p0, phi = p0 t (soft, finite)", function()
    local X = rot3({I = E3, D = Z3}, {0.5, 0, 0, 0, 0, 0}, {0, 2}, {rtol = 1e-12, atol = 1e-14})
    T.near(X[2][1], 0.5, 1e-12)
    T.near(X[2][4], 1.0, 1e-10)
  end)
  test("negative damping: the blow-up is an error with the time it happened", function()
    -- D/I = +1: p = e^t passes the engine's 1e150 bound at ln(1e150) = 345.39 s
    local msg = T.err("at t =", rot3, {I = E3, D = E3}, {1, 0, 0, 0, 0, 0}, {0, 400}, {})
    local t = time_in(msg)
    T.ok(t and t > 340 and t < 350, "blow-up time " .. tostring(t) .. " in: " .. msg)
  end)
  test("negative damping over a short span is a finite, growing result", function()
    local X = rot3({I = E3, D = E3}, {1, 0, 0, 0, 0, 0}, {0, 10}, {rtol = 1e-12, atol = 1e-14})
    T.rel(X[2][1], math.exp(10), 1e-9)
  end)
else
  skip("damping faults (no flapdyn.core._rot3)")
end

if flapdyn.simulate then
  local function body(d)
    return {Ixx = 1, Iyy = 1, Izz = 1, Ixz = 0, Lp = d, Mq = d, Nr = d, L_dPhi = 1, M_barPhi = 1, N_dTheta = 1}
  end
  test("simulate: zero damping is neutral (p = p0, phi = p0 t)", function()
    local tr = flapdyn.simulate {body = body(0), omega0 = {0.5, 0, 0}, t = 2, rtol = 1e-12, atol = 1e-14}
    local f = tr:final()
    T.near(f.p, 0.5, 1e-10)
    T.near(f.phi, 1.0, 1e-9)
  end)
  test("simulate: negative damping blows up with an error giving the time", function()
    local msg = T.err("at t =", flapdyn.simulate, {body = body(1), omega0 = {1, 0, 0}, t = 400})
    local t = time_in(msg)
    T.ok(t and t > 340 and t < 350, "blow-up time " .. tostring(t) .. " in: " .. msg)
    T.ok(msg:find("simulate", 1, true), "message does not name the function: " .. msg)
  end)
else
  skip("public simulate faults (no flapdyn.simulate)")
end
if flapdyn.ode then
  test("flapdyn.ode: blow-up of y' = y^2 at t = 1 s is an error with the time", function()
    local msg = T.err("at t =", flapdyn.ode, function(t, x) return {x[1] ^ 2} end, {1}, 2)
    local t = time_in(msg)
    T.ok(t and t > 0.98 and t <= 1 + 1e-9, msg)
  end)
  test("flapdyn.ode: a right-hand side returning NaN is named", function()
    T.err("non-finite", flapdyn.ode, function(t, x) return {0 / 0} end, {1}, 2)
  end)
else
  skip("public ode faults (no flapdyn.ode)")
end

------------------------------------------------------------------ blow-up, stiffness
local ode = core._ode -- (f, x0, times, opts)
if ode then
  test("finite-time blow-up (y' = y^2) fails at t = 1 s, not with NaN", function()
    local msg = T.err("at t =", ode, function(t, y) return {y[1] * y[1]} end, {1}, {0, 2}, {})
    local t = time_in(msg)
    T.ok(t and t > 0.98 and t <= 1.0 + 1e-9, "failure time " .. tostring(t) .. " in: " .. msg)
  end)
  test("fixed-step blow-up reports the non-finite state and the time", function()
    local msg = T.err("at t =", ode, function(t, y) return {y[1] * y[1]} end, {1}, {0, 2},
      {method = "rk4", h = 0.01})
    T.ok(msg:find("state 1", 1, true), msg)
    local t = time_in(msg)
    T.ok(t and t > 0.9 and t < 1.1, msg)
  end)
  test("step-size underflow at a singularity (y' = 1/(1-t)) names the time", function()
    local msg = T.err("step", ode, function(t, y) return {1 / (1 - t)} end, {0}, {0, 2}, {})
    local t = time_in(msg)
    T.ok(t and math.abs(t - 1) < 1e-3, msg)
  end)
  test("stiff system with an explicit fixed step blows up with a message", function()
    -- y' = -1e6 y with rk4, h = 0.01: |1 + h lambda + ...| >> 1
    local msg = T.err("at t =", ode, function(t, y) return {-1e6 * y[1]} end, {1}, {0, 1},
      {method = "rk4", h = 0.01})
    T.ok(msg:find("larger than", 1, true) or msg:find("finite", 1, true), msg)
  end)
  test("stiff system with the adaptive method hits the step limit, with the time", function()
    local msg = T.err("step limit", ode, function(t, y) return {-1e9 * (y[1] - math.cos(t))} end,
      {1}, {0, 10}, {max_steps = 1000})
    T.ok(time_in(msg) ~= nil and time_in(msg) < 10, msg)
  end)
  test("a right-hand side that returns NaN is named, with the time", function()
    local msg = T.err("non-finite", ode, function(t, y) return {t > 0.5 and 0 / 0 or -y[1]} end,
      {1}, {0, 1}, {})
    T.ok(time_in(msg) ~= nil, msg)
  end)
  test("non-finite, repeated or decreasing output times are refused", function()
    T.err("finite", ode, function(t, y) return {0} end, {1}, {0, 0 / 0}, {})
    T.err("increasing", ode, function(t, y) return {0} end, {1}, {0, 2, 1}, {})
    T.err("increasing", ode, function(t, y) return {0} end, {1}, {0, 1, 1}, {})
  end)
  test("bad tolerances are refused, naming the field", function()
    T.err("atol", ode, function(t, y) return {0} end, {1}, {0, 1}, {atol = -1})
    T.err("rtol", ode, function(t, y) return {0} end, {1}, {0, 1}, {rtol = 0 / 0})
  end)
else
  skip("ODE faults (no flapdyn.core._ode)")
end

if rot3 then
  test("huge feedback gains make the loop stiff: an error, never NaN output", function()
    local K = {{-1e12, 0, 0, -1e12, 0, 0}, {0, 0, -1e12, 0, 0, -1e12}, {0, -1e12, 0, 0, -1e12, 0}}
    local ok, X = pcall(rot3, {I = E3, D = Z3, G = E3, K = K}, {1, 0, 0, 0.1, 0, 0}, {0, 1},
      {max_steps = 20000})
    if ok then T.ok(all_finite(X), "stiff run returned non-finite states")
    else T.ok(tostring(X):find("at t =", 1, true), "stiff failure lacks the time: " .. tostring(X)) end
  end)
end

------------------------------------------------------------------ Riccati / LQR
local care = core._care
if flapdyn.StateSpace.lqr then
  test("sys:lqr: closed form P = 1 + sqrt(2), K = -P for a = b = q = r = 1", function()
    local sys = flapdyn.ss {A = {{1}}, B = {{1}}}
    local K, P = sys:lqr {}
    T.near(P[1][1], 1 + math.sqrt(2), 1e-12)
    T.near(K[1][1], -(1 + math.sqrt(2)), 1e-12)
  end)
  test("sys:lqr without a stabilising solution is an error", function()
    local sys = flapdyn.ss {A = {{1}}, B = {{0}}}
    T.err("no stabilising Riccati solution", sys.lqr, sys, {Q = {{1}}, R = {{1}}})
  end)
  test("sys:lqr with a singular R is refused", function()
    local sys = flapdyn.ss {A = {{1}}, B = {{1}}}
    T.err("positive definite", sys.lqr, sys, {Q = {{1}}, R = {{0}}})
  end)
else
  skip("public LQR faults (no StateSpace:lqr)")
end
if not care then skip("Riccati core (no flapdyn.core._care)") end
if care then
  test("CARE: closed form 1 + sqrt(2) for the scalar problem", function()
    local P, K = care(M {{1}}, M {{1}}, M {{1}}, M {{1}})
    T.near(P[1][1], 1 + math.sqrt(2), 1e-12)
    T.near(K[1][1], -(1 + math.sqrt(2)), 1e-12)
  end)
  test("CARE: unstabilisable (A, B) has no stabilising solution", function()
    T.err("no stabilising Riccati solution", care, M {{1}}, M {{0}}, M {{1}}, M {{1}})
  end)
  test("CARE: undetectable mode on the imaginary axis is an error", function()
    T.err("imaginary axis", care, M {{0, 1}, {-1, 0}}, M {{0}, {1}}, M {{0, 0}, {0, 0}}, M {{1}})
  end)
  test("CARE: singular or indefinite R is refused", function()
    T.err("positive definite", care, M {{1}}, M {{1}}, M {{1}}, M {{0}})
    T.err("positive definite", care, M {{1}}, M {{1}}, M {{1}}, M {{-1}})
  end)
  test("control entry points read optional arguments after table conversions", function()
    -- tables converted to matrices are pushed on the stack; an optional
    -- argument read afterwards must not see them (it did: "number expected,
    -- got flapdyn.Matrix")
    if core._sweep then
      local re = core._sweep({{0, 1}, {-4, -0.4}}, {{{0, 0}, {0, 0}}}, {{0}})
      T.near(re[1][1], -0.2, 1e-12) -- -0.2 +- i sqrt(3.96)
    end
    if core._place then
      local K = core._place({{0, 1}, {0, 0}}, {{0}, {1}}, {-1, -2})
      -- closed form: A + B K = [[0, 1], [k1, k2]] has poles -1, -2 => k1 = -2, k2 = -3
      T.near(K[1][1], -2, 1e-9)
      T.near(K[1][2], -3, 1e-9)
    end
  end)
  test("CARE accepts tables of rows as well as matrices", function()
    local ok, P = pcall(care, {{1}}, {{1}}, {{1}}, {{1}})
    T.ok(ok, "care with tables failed: " .. tostring(P))
    T.near(P[1][1], 1 + math.sqrt(2), 1e-12)
  end)
end
if core.lyap then
  test("Lyapunov equation with eigenvalues summing to zero is singular", function()
    T.err("singular", core.lyap, M {{0, 0}, {0, -1}}, M {{1, 0}, {0, 1}})
  end)
end

------------------------------------------------------------------ eigen-analysis
test("eig of a non-finite matrix names the element", function()
  local msg = T.err("element [1][2]", flapdyn.eig, {{1, 0 / 0}, {0, 1}})
  T.ok(msg:find("finite", 1, true), msg)
  T.err("element [2][1]", flapdyn.eig, {{1, 0}, {math.huge, 1}})
end)
test("eig of an empty or non-square matrix is refused", function()
  T.err("square", flapdyn.eig, {{1, 2, 3}, {4, 5, 6}})
  T.err("empty", flapdyn.eig, {})
end)
test("modes of a matrix with an eigenvalue at 0 are finite (zeta undefined, no NaN)", function()
  local modes = flapdyn.modes {{0, 0}, {0, -1}}
  for _, m in ipairs(modes) do
    T.ok(finite(m.re) and finite(m.im) and finite(m.wn), "non-finite mode field")
    T.ok(m.zeta == nil or finite(m.zeta), "zeta is NaN for lambda = 0")
  end
end)
if core.expm then
  test("expm overflow is an error, not inf", function()
    T.err("overflow", core.expm, {{1e6, 0}, {0, 1}})
  end)
end
if core._sweep then
  test("a sweep point whose matrix overflows is named (stop_on_error) or recorded", function()
    local msg = T.err("not finite", core._sweep, M {{0, 1}, {-1, 0}}, {M {{1e308, 0}, {0, 0}}},
      {{1, 1e308}}, 1, false, true)
    T.ok(msg:find("point", 1, true), msg)
    local re, im, ab, info = core._sweep(M {{0, 1}, {-1, 0}}, {M {{1e308, 0}, {0, 0}}}, {{1, 1e308}}, 1)
    T.eq(#info.failed, 1); T.eq(info.failed[1].index, 2)
    T.ok(info.failed[1].error:find("not finite", 1, true))
    T.ok(ab[2][1] ~= ab[2][1])
  end)
end

------------------------------------------------------------------ limits
test("a matrix too large is refused before allocation", function()
  T.err("out of range", flapdyn.matrix, 1 << 20, 1 << 20)
  T.err("out of range", flapdyn.zeros, 1 << 30)
  T.err("out of range", flapdyn.eye, 1 << 20)
end)
test("a table claiming a huge length is refused before allocation", function()
  local fake = setmetatable({}, {__len = function() return 1 << 40 end,
                                 __index = function() return {1} end})
  T.err("too large", flapdyn.matrix, fake)
end)
if core._sweep then
  test("a sweep grid too large for memory is refused before allocation", function()
    local v = {}
    for i = 1, 5000 do v[i] = i end -- 5000^3 = 1.25e11 points
    T.err("too many points", core._sweep, M {{0, 1}, {-1, 0}},
      {M {{1, 0}, {0, 0}}, M {{0, 0}, {0, 1}}, M {{0, 1}, {0, 0}}}, {v, v, v})
  end)
end
if core._uniform then
  test("a random sample too large is refused", function()
    T.err("out of range", core._uniform, 1, 1 << 40, 0, 1)
  end)
end
if core._lsim then
  test("a trajectory time grid too long is refused before allocation", function()
    local times = setmetatable({}, {__len = function() return 1 << 40 end, __index = function(_, i) return i end})
    T.err("too large", core._lsim, {{0, 1}, {-1, 0}}, nil, {1, 0}, times)
  end)
end

if flapdyn.insect and flapdyn.StateSpace.sweep then
  test("public sweeps: a grid too large is refused before allocation", function()
    local sys = flapdyn.insect("paper"):attitude_model()
    T.err("too many points", sys.sweep, sys, {gains = {k1 = {-1, 0, 10000}, k4 = {-1, 0, 10000}}})
    T.err("too many points", sys.sweep, sys, {gains = {k1 = {-1, 0, 1000}, k2 = {-1, 0, 1000}, k4 = {-1, 0, 1000}}})
  end)
end
if flapdyn.ode then
  test("public trajectories: absurd output point counts are refused, naming n", function()
    T.err("n is 1099511627776", flapdyn.ode, function(t, x) return {-x[1]} end, {1}, 1, {n = 1 << 40})
    T.err("n is", flapdyn.ode, function(t, x) return {-x[1]} end, {1}, 1, {n = 0})
  end)
end
if flapdyn.simulate and flapdyn.insect then
  test("public simulate/monte_carlo: absurd sizes are refused, naming the field", function()
    local ins = flapdyn.insect("paper")
    T.err("n is 1099511627776", flapdyn.simulate, {body = ins, omega0 = {1, 0, 0}, t = 1, n = 1 << 40})
    if flapdyn.monte_carlo then
      T.err("runs is 1099511627776", flapdyn.monte_carlo, {body = ins, runs = 1 << 40, t = 0.01})
      T.err("runs is -1", flapdyn.monte_carlo, {body = ins, runs = -1, t = 0.01})
    end
  end)
end

test("faults: list of fault tests that could not run (for the report)", function()
  if #skipped > 0 then io.stderr:write("test_faults: skipped: " .. table.concat(skipped, "; ") .. "\n") end
end)
