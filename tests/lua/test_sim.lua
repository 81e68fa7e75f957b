-- tests/lua/test_sim.lua: integrators, exact LTI responses, 3-DOF rotation,
-- delay, saturation, batches, Floquet, trajectories.  Every expected number
-- comes from the paper (Eq. 1, Table 3-4), the spec (model.md section 7) or a
-- closed form written out here -- never from flapdyn's earlier output.
local fd = flapdyn
local pi = math.pi
local exp = math.exp

-- Paper Eq. 1 and Tables 3-4 (SI)
local Ixx, Iyy, Izz, Ixz = 0.3058e-12, 0.5060e-12, 0.3058e-12, 0.1913e-12
local Lp, Mq, Nr = -7.55e-12, -3.77e-12, -26.55e-12
local LdP, MbP, NdT = 1.22e-8, 1.63e-8, 1.63e-8
local body = {Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz, Lp = Lp, Mq = Mq, Nr = Nr,
  L_dPhi = LdP, M_barPhi = MbP, N_dTheta = NdT}
local det = Ixx * Izz - Ixz * Ixz
local C1, C2, C3, C4 = Ixz / det, Ixx / det, 1 / Iyy, Izz / det

-- attitude model A_a, B_a (spec section 6), built here from the C-constants
local function attitude_ss()
  return fd.ss {
    A = {{C4 * Lp, 0, C1 * Nr, 0, 0, 0}, {0, C3 * Mq, 0, 0, 0, 0}, {C1 * Lp, 0, C2 * Nr, 0, 0, 0},
      {1, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0}},
    B = {{C4 * LdP, C1 * NdT, 0}, {0, 0, C3 * MbP}, {C1 * LdP, C2 * NdT, 0},
      {0, 0, 0}, {0, 0, 0}, {0, 0, 0}},
    states = {"p", "q", "r", "phi", "theta", "psi"}, inputs = {"dPhi", "dTheta", "barPhi"},
  }
end

local tight = {rtol = 1e-12, atol = 1e-15}

local function final_closed_form(p0, q0, r0)
  return (Ixx * p0 - Ixz * r0) / math.abs(Lp), Iyy * q0 / math.abs(Mq), (Izz * r0 - Ixz * p0) / math.abs(Nr)
end

----------------------------------------------------------------- linear runs
test("linear runs reach -D^-1 I w0 within 1e-8 rad (ODE and expm)", function()
  local sys = attitude_ss()
  for _, w in ipairs {{10, 0, 0}, {0, 10, 0}, {0, 0, 10}, {5, -5, 5}} do
    local ephi, eth, epsi = final_closed_form(w[1], w[2], w[3])
    local tr = fd.simulate {body = body, omega0 = w, t = 4, n = 3, form = "linear",
      rtol = 1e-12, atol = 1e-15}
    local f = tr:final()
    T.near(f.phi, ephi, 1e-8, "phi (ode)")
    T.near(f.theta, eth, 1e-8, "theta (ode)")
    T.near(f.psi, epsi, 1e-8, "psi (ode)")
    local li = sys:initial({w[1], w[2], w[3], 0, 0, 0}, 4, {n = 3}):final()
    T.near(li.phi, ephi, 1e-8, "phi (expm)")
    T.near(li.theta, eth, 1e-8, "theta (expm)")
    T.near(li.psi, epsi, 1e-8, "psi (expm)")
  end
end)

test("linear final angles match the spec's printed degrees", function()
  local f = fd.simulate {body = body, omega0 = {10, 0, 0}, t = 4, n = 2, form = "linear", rtol = 1e-12, atol = 1e-15}:final()
  T.near(fd.deg(f.phi), 23.2067, 1e-4)
  T.near(fd.deg(f.psi), -4.1283, 1e-4)
  f = fd.simulate {body = body, omega0 = {0, 10, 0}, t = 4, n = 2, form = "linear", rtol = 1e-12, atol = 1e-15}:final()
  T.near(fd.deg(f.theta), 76.9010, 1e-4)
  f = fd.simulate {body = body, omega0 = {0, 0, 10}, t = 4, n = 2, form = "linear", rtol = 1e-12, atol = 1e-15}:final()
  T.near(fd.deg(f.phi), -14.5175, 1e-4)
  T.near(fd.deg(f.psi), 6.5993, 1e-4)
end)

test("rate-block decay: time constants 6.196, 45.825, 134.218 ms", function()
  -- pitch: q(t) = q0 exp(C3 Mq t)
  local tr = fd.simulate {body = body, omega0 = {0, 10, 0}, t = {0, 0.05, 0.1}, form = "linear", rtol = 1e-12, atol = 1e-15}
  local tau_q = -0.1 / math.log(tr.q[3] / 10)
  T.near(tau_q * 1e3, 134.218, 1e-3)
  -- roll/yaw block M = [[C4 Lp, C1 Nr], [C1 Lp, C2 Nr]]: closed-form 2x2 exponential
  local a, b, c, d = C4 * Lp, C1 * Nr, C1 * Lp, C2 * Nr
  local tr2, dt = (a + d) / 2, math.sqrt(((a - d) / 2) ^ 2 + b * c)
  local l1, l2 = tr2 + dt, tr2 - dt
  T.near(-1e3 / l1, 45.825, 1e-3)
  T.near(-1e3 / l2, 6.196, 1e-3)
  local ts = {0, 0.002, 0.01, 0.05, 0.2}
  local run = fd.simulate {body = body, omega0 = {10, 0, 0}, t = ts, form = "linear", rtol = 1e-12, atol = 1e-15}
  for k, t in ipairs(ts) do
    local e1, e2 = exp(l1 * t), exp(l2 * t)
    -- e^{Mt} = (e1 (M - l2 I) - e2 (M - l1 I)) / (l1 - l2), applied to (10, 0)
    local p = (e1 * (a - l2) - e2 * (a - l1)) / (l1 - l2) * 10
    local r = (e1 * c - e2 * c) / (l1 - l2) * 10
    T.near(run.p[k], p, 1e-9 * 10, "p at t=" .. t)
    T.near(run.r[k], r, 1e-9 * 10, "r at t=" .. t)
  end
end)

----------------------------------------------------------------- nonlinear
test("Euler-angle and quaternion runs agree within 1e-7 rad", function()
  for _, w in ipairs {{10, 0, 0}, {0, 0, 10}, {5, -5, 5}} do
    local ts = {0, 0.01, 0.05, 0.2, 0.5, 1, 2}
    local e = fd.simulate {body = body, omega0 = w, t = ts, form = "euler", rtol = 1e-12, atol = 1e-15}
    local q = fd.simulate {body = body, omega0 = w, t = ts, form = "quaternion", rtol = 1e-12, atol = 1e-15}
    for k = 1, #ts do
      for _, s in ipairs {"phi", "theta", "psi"} do T.near(q[s][k], e[s][k], 1e-7, s) end
      for _, s in ipairs {"p", "q", "r"} do T.near(q[s][k], e[s][k], 1e-7, s) end
    end
  end
end)

test("nonlinear roll: gyroscopic pitch rate reaches -0.473 rad/s (spec section 7)", function()
  local tr = fd.simulate {body = body, omega0 = {10, 0, 0}, t = 0.3, n = 3001, rtol = 1e-12, atol = 1e-15}
  local qmin = 0
  for i = 1, #tr.q do qmin = math.min(qmin, tr.q[i]) end
  T.near(qmin, -0.473, 0.0005)
end)

test("pure pitch is exactly linear (nonlinear = closed form)", function()
  local tr = fd.simulate {body = body, omega0 = {0, 10, 0}, t = {0, 0.1, 1}, rtol = 1e-12, atol = 1e-15}
  for k, t in ipairs {0, 0.1, 1} do
    T.near(tr.q[k], 10 * exp(C3 * Mq * t), 1e-9)
    T.near(tr.theta[k], 10 / (C3 * -Mq) * (1 - exp(C3 * Mq * t)), 1e-9)
  end
end)

test("rk8pd vs rkf45 vs rk4 agree within their tolerances", function()
  local ts = {0, 0.1, 0.5, 2}
  local a = fd.simulate {body = body, omega0 = {5, -5, 5}, t = ts, rtol = 1e-12, atol = 1e-15}
  local b = fd.simulate {body = body, omega0 = {5, -5, 5}, t = ts, method = "rkf45", rtol = 1e-10, atol = 1e-12}
  local c = fd.simulate {body = body, omega0 = {5, -5, 5}, t = ts, method = "rk4", h = 1e-5}
  T.ok(a.method == "rk8pd" and b.steps > a.steps, "rkf45 needs more steps than rk8pd")
  for k = 1, #ts do
    for _, s in ipairs {"phi", "theta", "psi"} do
      T.near(b[s][k], a[s][k], 1e-7, s .. " rkf45")
      T.near(c[s][k], a[s][k], 1e-6, s .. " rk4 h=1e-5 (spec: better than 1e-6 rad)")
    end
  end
end)

test("dop853 dense output: a fine output grid by interpolation, closed forms within 1e-9", function()
  -- forced damped oscillator x'' + 2 z w x' + w^2 x = cos(W t), x(0) = 1,
  -- x'(0) = 0: closed form (homogeneous part + steady state)
  local w, z, W = 7, 0.1, 3
  local wd = w * math.sqrt(1 - z * z)
  local den = (w * w - W * W) ^ 2 + (2 * z * w * W) ^ 2
  local A, B = (w * w - W * W) / den, 2 * z * w * W / den -- x_p = A cos + B sin
  local c1 = 1 - A
  local c2 = (z * w * c1 - B * W) / wd
  local function exact(t)
    return math.exp(-z * w * t) * (c1 * math.cos(wd * t) + c2 * math.sin(wd * t)) + A * math.cos(W * t) + B * math.sin(W * t)
  end
  local f = function(t, x) return {x[2], math.cos(W * t) - 2 * z * w * x[2] - w * w * x[1]} end
  local tr = fd.ode(f, {1, 0}, 5, {method = "dop853", rtol = 1e-12, atol = 1e-14, n = 5001})
  local err = 0
  for k = 1, #tr.t do err = math.max(err, math.abs(tr.x1[k] - exact(tr.t[k]))) end
  T.ok(err < 1e-9, ("dense output within 1e-9 of the closed form (%.2g)"):format(err))
  T.ok(tr.steps < 1000, "the 5001 output times cost no steps: " .. tr.steps .. " steps")
  T.near(tr.t[#tr.t], 5, 0)
  -- the closed form at output times that fall inside steps and on a breakpoint-free end
  local rk = fd.ode(f, {1, 0}, 5, {rtol = 1e-12, atol = 1e-14, n = 5001})
  T.ok(rk.steps >= 5000, "rk8pd steps to each output time")
end)

test("simulate6: the output grid costs no steps (dop853's dense output, the default)", function()
  local ins = fd.insect("paper"):trim()
  local K = {k2 = -1, k4 = -1, k6 = -1}
  for _, loads in ipairs {"derivatives", "wingbeat"} do
    local spec = {body = ins, t = 0.02, loads = loads, omega0 = {1, 1, 0}, K = K}
    spec.n = 2
    local a = fd.simulate6(spec)
    spec.n = 1001
    local b = fd.simulate6(spec)
    T.eq(b.steps, a.steps, loads .. ": steps with 1001 output times")
    T.eq(b.rejected, a.rejected, loads .. ": rejected steps")
    local fa, fb = a:final(), b:final()
    for _, s in ipairs(fd.STATES12) do T.eq(fb[s], fa[s], loads .. " final " .. s) end
    spec.method = "rk8pd" -- which steps to every output time
    T.ok(fd.simulate6(spec).steps >= 1000, loads .. ": rk8pd steps to each output time")
  end
end)

test("simulate6 with dop853 = rk8pd at rtol 1e-12 (second method), all three loads", function()
  local ins = fd.insect("paper"):trim()
  local K = {k2 = -1, k4 = -1, k6 = -1}
  for _, c in ipairs {{"derivatives", 0.2, 1e-9}, {"bem_average", 0.05, 1e-7}, {"wingbeat", 0.05, 1e-6}} do
    local loads, t, tol = c[1], c[2], c[3]
    local spec = {body = ins, t = t, n = 201, loads = loads, omega0 = {1, 1, 0}, K = K}
    spec.method, spec.rtol, spec.atol = "rk8pd", 1e-12, 1e-15
    local ref = fd.simulate6(spec)
    spec.method, spec.rtol, spec.atol = "dop853", 1e-10, 1e-13
    local tr = fd.simulate6(spec)
    local err = 0
    for _, s in ipairs(fd.STATES12) do
      for k = 1, #tr.t do err = math.max(err, math.abs(tr[s][k] - ref[s][k])) end
    end
    -- tolerance: the states are O(1) (rad/s, rad) and O(1e-2) (m/s, m); the
    -- wingbeat loads switch sides at every strip's zero angle of attack, which
    -- both integrators step across
    T.ok(err < tol, ("%s: dop853 within %g of rk8pd 1e-12 (%.2g)"):format(loads, tol, err))
  end
end)

test("exact exponential and ODE of the same closed loop agree within 1e-9", function()
  local sys = attitude_ss()
  local K = {k1 = -1e-4, k2 = -1e-3, k3 = -2e-4, k4 = -1e-3, k5 = -1e-4, k6 = -1e-3}
  local cl = sys:feedback(K)
  local ts = {0, 0.01, 0.1, 0.5, 1}
  local x0 = {3, -2, 1, 0.1, -0.05, 0.02}
  local ex = cl:initial(x0, ts)
  local od = fd.simulate {body = body, x0 = x0, t = ts, form = "linear", K = K, rtol = 1e-12, atol = 1e-15}
  for k = 1, #ts do
    for _, s in ipairs(sys.states) do T.near(od[s][k], ex[s][k], 1e-9, s) end
  end
  -- the applied controls are c = K x
  local Km = fd.paper_gains(K)
  local f = od:final()
  T.near(f.dPhi, Km[1][1] * f.p + Km[1][4] * f.phi, 1e-15)
end)

----------------------------------------------------------------- delay, saturation, torques
test("sensing delay: pure pitch with rate feedback follows the method of steps", function()
  -- Iyy q' = Mq' q(t - tau) with Mq' = M_barPhi k3 (D's Mq = 0), history q0
  local k3, tau = -2e-4, 0.01
  local b2 = {Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz, Lp = Lp, Mq = 0, Nr = Nr, M_barPhi = MbP}
  local a = MbP * k3 / Iyy
  local ts = {0, 0.005, 0.01, 0.015, 0.02}
  local tr = fd.simulate {body = b2, omega0 = {0, 1, 0}, t = ts, K = {k3 = k3}, delay = tau,
    history = "initial", rtol = 1e-12, atol = 1e-15}
  for k, t in ipairs(ts) do
    local q = 1 + a * t
    if t > tau then q = q + a * a * (t - tau) ^ 2 / 2 end
    T.near(tr.q[k], q, 1e-9, "t=" .. t)
  end
  -- zero history: no control until tau
  local z = fd.simulate {body = b2, omega0 = {0, 1, 0}, t = {0, 0.005, 0.015}, K = {k3 = k3}, delay = tau, rtol = 1e-12, atol = 1e-15}
  T.near(z.q[2], 1, 1e-12)
  T.near(z.q[3], 1 + a * 0.005, 1e-9)
end)

test("saturation clamps the control (closed form)", function()
  local lim = 0.01
  local tr = fd.simulate {body = body, t = {0, 0.05, 0.3}, c0 = {0, 0, 1}, saturation = {barPhi = lim}, rtol = 1e-12, atol = 1e-15}
  T.near(tr.barPhi[2], lim, 0)
  local qinf = -MbP * lim / Mq
  for k, t in ipairs {0, 0.05, 0.3} do T.near(tr.q[k], qinf * (1 - exp(C3 * Mq * t)), 1e-9) end
  local tr2 = fd.simulate {body = body, t = 0.1, n = 3, c0 = {0, 0, -1}, saturation = {barPhi_deg = {-2, 5}}}
  T.near(tr2.barPhi[3], fd.rad(-2), 1e-15)
end)

test("torque pulse and angular impulse (closed forms)", function()
  local M0, t_on, t_off = 1e-11, 0.1, 0.2
  local ts = {0, 0.1, 0.15, 0.2, 0.5}
  local tr = fd.simulate {body = body, t = ts, torque = {0, M0, 0}, t_on = t_on, t_off = t_off, rtol = 1e-12, atol = 1e-15}
  local qinf, lam = -M0 / Mq, C3 * Mq
  local q_off = qinf * (1 - exp(lam * (t_off - t_on)))
  local expect = {0, 0, qinf * (1 - exp(lam * 0.05)), q_off, q_off * exp(lam * 0.3)}
  for k = 1, #ts do T.near(tr.q[k], expect[k], 1e-9, "t=" .. ts[k]) end
  local H = 2e-12 -- N m s about y: q0 = H / Iyy
  local ti = fd.simulate {body = body, t = {0, 0.1}, impulse = {0, H, 0}}
  T.near(ti.q[1], H / Iyy, 1e-12)
end)

test("feedback law function: same as the gain matrix; errors rethrown", function()
  local Km = fd.paper_gains {k2 = -1e-3, k4 = -1e-3, k6 = -1e-3}
  local law = function(t, x)
    local c = {}
    for i = 1, 3 do
      local s = 0
      for j = 1, 6 do s = s + Km[i][j] * x[j] end
      c[i] = s
    end
    return c
  end
  local ts = {0, 0.1, 0.5}
  local a = fd.simulate {body = body, omega0 = {5, -5, 5}, t = ts, K = Km, rtol = 1e-11, atol = 1e-14}
  local b = fd.simulate {body = body, omega0 = {5, -5, 5}, t = ts, law = law, rtol = 1e-11, atol = 1e-14}
  for k = 1, 3 do T.near(b.phi[k], a.phi[k], 1e-9) end
  T.err("boom at 0.25", fd.simulate, {body = body, omega0 = {1, 0, 0}, t = 1,
    law = function(t) if t > 0.25 then error("boom at 0.25") end return {0, 0, 0} end})
  T.err("expected 3", fd.simulate, {body = body, omega0 = {1, 0, 0}, t = 1, law = function() return {1, 2} end})
  T.err("re-entry", fd.simulate, {body = body, omega0 = {1, 0, 0}, t = 1,
    law = function() fd.simulate {body = body, t = 1} return {0, 0, 0} end})
end)

----------------------------------------------------------------- delay analysis
test("delay margin of x' = -k x(t - tau) is tau k = pi/2 within 1e-6", function()
  for _, k in ipairs {1, 2, 7.5} do
    local tau, om = fd.delay_margin({{0}}, {{-k}}, {tau_max = 5 / k})
    T.near(tau * k, pi / 2, 1e-6)
    T.near(om, k, 1e-6)
  end
  local roots = fd.delay_roots({{0}}, {{-1}}, pi / 2)
  T.near(roots[1].re, 0, 1e-9)
  T.near(math.abs(roots[1].im), 1, 1e-9)
  -- no delay: the roots of A0 + A1
  local r0 = fd.delay_roots({{-1, 0}, {0, -3}}, {{0, 0}, {0, 0}}, 0)
  T.near(r0[1].re, -1, 1e-12)
  local tau = fd.delay_margin({{0}}, {{-1}}, {tau_max = 1})
  T.eq(tau, math.huge, "stable up to tau_max")
end)

test("delay_roots returns only roots: every one satisfies s - a - b e^(-s tau) = 0 (closed form)", function()
  -- x' = a x + b x(t - tau): many roots with |s| tau beyond what N = 24
  -- resolves; the collocation eigenvalues out there are not roots (xval
  -- case 1042) and must be dropped, the ones returned refined
  local a, b, tau = -1, -5, 2
  local r = fd.delay_roots({{a}}, {{b}}, tau, {count = 40})
  T.ok(#r >= 4 and #r <= 40, "count " .. #r)
  for k, s in ipairs(r) do
    local m = math.exp(-s.re * tau) -- e^(-s tau) = m (cos(im tau) - i sin(im tau))
    local fr = s.re - a - b * m * math.cos(s.im * tau)
    local fi = s.im + b * m * math.sin(s.im * tau)
    local f = math.sqrt(fr * fr + fi * fi)
    T.ok(f <= 1e-9 * math.max(1, s:abs()), ("root %d %s: residual %.3g"):format(k, tostring(s), f))
    if k > 1 then T.ok(r[k].re <= r[k - 1].re + 1e-12 * math.max(1, s:abs()), "real part descending") end
  end
end)

test("delayed closed loop: margin consistent with the delay-free gains", function()
  local sys = attitude_ss()
  local K = {k2 = -1, k4 = -1, k6 = -1} -- the paper's second gain set (oscillatory)
  local tau, om = sys:delay_margin(K, {tau_max = 0.05})
  T.ok(tau > 0 and tau < 0.05, "finite margin " .. tostring(tau))
  -- at the margin the rightmost root is on the imaginary axis at omega
  local r = sys:delay_roots(K, tau)
  T.near(r[1].re, 0, 1e-6 * om)
  T.near(math.abs(r[1].im), om, 1e-6 * om)
end)

----------------------------------------------------------------- Floquet
test("monodromy of a diagonal periodic system: exp of the integral", function()
  local T_ = 0.25
  local w = 2 * pi / T_
  local M = fd.monodromy(function(t) return {{-1 + 0.5 * math.cos(w * t), 0}, {0, 0.3 + math.sin(w * t)}} end, 2, T_)
  T.near(M[1][1], exp(-T_), 1e-10)
  T.near(M[2][2], exp(0.3 * T_), 1e-10)
  T.near(M[1][2], 0, 1e-12)
  local mu, ex = fd.floquet(M, T_)
  T.near(ex[1].re, -1, 1e-8)
  T.near(ex[2].re, 0.3, 1e-8)
  -- constant coupled system: multipliers exp(eig(A) T)
  local M2 = fd.monodromy(function() return {{0, 1}, {-4, 0}} end, 2, 1)
  T.near(M2[1][1], math.cos(2), 1e-9)
  T.near(M2[1][2], math.sin(2) / 2, 1e-9)
end)

----------------------------------------------------------------- general ODE, expm, lsim
test("ode: methods on the harmonic oscillator; blow-up reported with its time", function()
  for _, m in ipairs {"rk8pd", "rkf45", "rkck", "dop853"} do
    local tr = fd.ode(function(t, x) return {x[2], -x[1]} end, {1, 0}, {0, 1, 2 * pi}, {method = m, rtol = 1e-11, atol = 1e-13})
    T.near(tr.x1[2], math.cos(1), 1e-8, m)
    T.near(tr.x1[3], 1, 1e-8, m)
  end
  local r4 = fd.ode(function(t, x) return {x[2], -x[1]} end, {1, 0}, 1, {method = "rk4", h = 1e-3, n = 2})
  T.near(r4.x1[2], math.cos(1), 1e-11) -- O(h^4) global error
  -- x' = x^2, x(0) = 1: x = 1/(1 - t) blows up at t = 1
  for _, m in ipairs {"rk8pd", "dop853"} do
    local msg = T.err("at t = ", fd.ode, function(t, x) return {x[1] * x[1]} end, {1}, 2, {method = m})
    local tb = tonumber(msg:match("at t = ([%d%.e%-]+)"))
    T.ok(tb and math.abs(tb - 1) < 1e-3, m .. ": blow-up time near 1: " .. msg)
  end
  T.err("method is 'euler'", fd.ode, function(t, x) return x end, {1}, 1, {method = "euler"})
  T.err("expected 2", fd.ode, function(t, x) return {1} end, {1, 2}, 1)
  T.err("my rhs error", fd.ode, function() error("my rhs error") end, {1}, 1)
  T.err("strictly increasing", fd.ode, function(t, x) return x end, {1}, {0, 1, 1})
  T.err("max_steps", fd.ode, function(t, x) return x end, {1}, 1, {method = "rk4", h = 1e-9})
end)

test("expm: closed forms", function()
  local E = fd.expm {{0, 2}, {-2, 0}}
  T.near(E[1][1], math.cos(2), 1e-15)
  T.near(E[1][2], math.sin(2), 1e-15)
  local N = fd.expm {{0, 1, 0}, {0, 0, 1}, {0, 0, 0}}
  T.near(N[1][3], 0.5, 1e-15)
  local D = fd.expm {{-50, 0}, {0, 3}} -- large norm: scaling and squaring
  T.rel(D[1][1], exp(-50), 1e-13)
  T.rel(D[2][2], exp(3), 1e-14)
  T.err("square", fd.expm, {{1, 2}})
end)

test("step, impulse and lsim of a first-order system (closed forms)", function()
  local a, b = 4, 2
  local sys = fd.ss {A = {{-a}}, B = {{b}}, states = {"x"}, inputs = {"u"}}
  local st = sys:step("u", {0, 0.1, 1})
  for k, t in ipairs {0, 0.1, 1} do T.near(st.x[k], b / a * (1 - exp(-a * t)), 1e-14) end
  T.near(st.u[2], 1, 0)
  local im = sys:impulse(1, {0, 0.3})
  T.near(im.x[2], b * exp(-a * 0.3), 1e-14)
  -- ramp u = t, exact with foh: x = b (t/a - (1 - e^{-at})/a^2)
  local ts = {0, 0.25, 0.5, 1.5}
  local ls = sys:lsim(function(t) return t end, ts)
  for k, t in ipairs(ts) do T.near(ls.x[k], b * (t / a - (1 - exp(-a * t)) / a ^ 2), 1e-14) end
  -- zoh of a ramp: each interval holds u(t_k)
  local lz = sys:lsim({{0}, {1}}, {0, 1}, nil, {method = "zoh"})
  T.near(lz.x[2], 0, 0)
  T.near(sys:horizon(), 5 / a, 1e-12)
  T.err("an input name", sys.step, sys, "nope")
end)

----------------------------------------------------------------- batches
test("batch: thread count does not change results; linear batch = expm", function()
  local K = {k2 = -1e-3, k4 = -1e-3, k6 = -1e-3}
  local X0 = {}
  for i = 1, 8 do X0[i] = {i, -i / 2, 3 - i / 3, 0, 0.1, 0} end
  local a = fd.simulate_batch {body = body, x0 = X0, t = 0.5, K = K, threads = 1, rtol = 1e-10}
  local b = fd.simulate_batch {body = body, x0 = X0, t = 0.5, K = K, threads = 3, rtol = 1e-10}
  for i = 1, 8 do for j = 1, 6 do T.eq(a.final[i][j], b.final[i][j]) end end
  -- a single run of the same state
  local s = fd.simulate {body = body, x0 = X0[5], t = 0.5, n = 2, K = K, rtol = 1e-10}:final()
  T.near(a.final[5][4], s.phi, 1e-12)
  -- linear form against the closed-loop exponential
  local cl = attitude_ss():feedback(K)
  local lin = fd.simulate_batch {body = body, x0 = X0, t = 0.5, K = K, form = "linear", rtol = 1e-12, atol = 1e-15}
  for i = 1, 8 do
    local e = cl:initial(X0[i], {0, 0.5}):final()
    for j, n in ipairs(cl.states) do T.near(lin.final[i][j], e[n], 1e-9) end
  end
  T.ok(tostring(a):find("BatchResult: 8 runs", 1, true))
end)

test("monte_carlo: seeded, rates within rate_max, summary statistics", function()
  local K = {k2 = -1, k4 = -1, k6 = -1}
  local r1 = fd.monte_carlo {body = body, runs = 20, seed = 7, rate_max = 20, t = 0.2, K = K, rtol = 1e-9}
  local r2 = fd.monte_carlo {body = body, runs = 20, seed = 7, rate_max = 20, t = 0.2, K = K, rtol = 1e-9, threads = 1}
  local r3 = fd.monte_carlo {body = body, runs = 20, seed = 8, rate_max = 20, t = 0.2, K = K, rtol = 1e-9}
  local same, differ = true, false
  for i = 1, 20 do
    for j = 1, 3 do
      T.ok(math.abs(r1.x0[i][j]) <= 20, "rate within rate_max")
      same = same and r1.x0[i][j] == r2.x0[i][j] and r1.final[i][j] == r2.final[i][j]
      differ = differ or r1.x0[i][j] ~= r3.x0[i][j]
    end
    T.eq(r1.x0[i][4], 0)
  end
  T.ok(same and differ, "seed reproducibility")
  T.ok(r1.summary.runs == 20 and r1.summary.peak_angle.max > 0)
  local csv = r1:csv()
  T.ok(csv:find("run,p0,q0", 1, true))
  T.err("law", fd.simulate_batch, {body = body, x0 = {{1, 0, 0, 0, 0, 0}}, law = function() return {0, 0, 0} end})
end)

----------------------------------------------------------------- trajectories
test("Trajectory: at, final, series, csv (atomic), plot", function()
  local tr = fd.ode(function(t, x) return {1, 2} end, {0, 0}, {0, 1, 2}, {states = {"a", "b"}})
  T.near(tr:at(1.5).a, 1.5, 1e-12)
  T.near(tr:at(0.25)[2], 0.5, 1e-12)
  T.eq(tr:final().t, 2)
  T.eq(#tr:series("b"), 3)
  T.eq(#tr, 3)
  T.err("expected a time in", tr.at, tr, 3)
  T.err("one of t, a, b", tr.series, tr, "zz")
  local dir = os.tmpname()
  os.remove(dir)
  os.execute("mkdir -p " .. dir)
  local path = dir .. "/tr.csv"
  tr:csv(path)
  local f = assert(io.open(path))
  local text = f:read("a")
  f:close()
  -- the dialect of flapdyn(1) OUTPUT: header, units line, shortest
  -- round-trip numbers (floats keep a ".0", the integer times do not)
  T.eq(text, "t,a,b\n# units: t=s\n0,0.0,0.0\n1,1.0,2.0\n2,2.0,4.0\n")
  local ls = io.popen("ls " .. dir):read("a")
  T.ok(not ls:find("tmp", 1, true), "no temporary file left: " .. ls)
  T.eq(tr:json(), '{"t":[0,1,2],"columns":{"a":[0.0,1.0,2.0],"b":[0.0,2.0,4.0]},"units":{},"states":["a","b"],"inputs":[]}\n')
  tr:json(dir .. "/tr.json")
  T.ok(io.open(dir .. "/tr.json"), "json file")
  local rot = fd.simulate {body = body, omega0 = {10, 0, 0}, t = 0.5, n = 51}
  local svg = rot:plot {vars = {"phi", "theta", "psi"}, file = dir .. "/p.svg"}
  local sf = assert(io.open(svg))
  T.ok(sf:read("a"):find("<svg", 1, true))
  sf:close()
  local prev = rot:plot {vars = "phi", quiet = true, size = {60, 15}}
  T.ok(prev:find("phi", 1, true), "terminal preview")
  T.err("vars[1]", rot.plot, rot, {vars = {"nope"}, quiet = true})
  T.err(".svg or .png", rot.plot, rot, {file = dir .. "/x.pdf"})
  os.execute("rm -rf " .. dir)
  T.ok(tostring(rot):find("Trajectory: 51 samples", 1, true))
end)

----------------------------------------------------------------- errors
test("clear errors for bad input", function()
  T.err("body.Ixx", fd.simulate, {body = {Iyy = 1, Izz = 1, Lp = -1, Mq = -1, Nr = -1}})
  T.err("body.Lp", fd.simulate, {body = {Ixx = 1, Iyy = 1, Izz = 1, Mq = -1, Nr = -1}})
  T.err("positive definite", fd.simulate, {body = {Ixx = 1, Iyy = 1, Izz = 1, Ixz = 2, Lp = -1, Mq = -1, Nr = -1}})
  T.err("form is 'fast'", fd.simulate, {body = body, form = "fast"})
  T.err("x0 is", fd.simulate, {body = body, x0 = {1, 2}})
  T.err("expected a 3x6 matrix", fd.simulate, {body = body, K = {{1, 2, 3, 4, 5, 6}, {1, 2, 3, 4, 5, 6}}})
  T.err("unknown gain", fd.simulate, {body = body, K = {k9 = 1}})
  T.err("delay is -1", fd.simulate, {body = body, delay = -1})
  T.err("unknown field 'omega', did you mean 'omega0'?", fd.simulate, {body = body, omega = {1, 2, 3}})
  T.err("saturation.dPhi", fd.simulate, {body = body, saturation = {dPhi = -1}})
  T.err("rtol", fd.simulate, {body = body, rtol = -1})
  T.err("t is", fd.simulate, {body = body, t = -1})
  T.err("runs is 0", fd.monte_carlo, {body = body, runs = 0})
  T.err("tau is", fd.delay_roots, {{0}}, {{-1}}, -1)
end)

----------------------------------------------------------------- 6 DOF and wingbeat
test("torque-free body: |I w| and the kinetic energy are conserved (closed form)", function()
  local b0 = {Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz, Lp = 0, Mq = 0, Nr = 0}
  local tr = fd.simulate {body = b0, omega0 = {3, -2, 5}, t = {0, 0.5, 2}, rtol = 1e-12, atol = 1e-15}
  local function inv(k)
    local p, q, r = tr.p[k], tr.q[k], tr.r[k]
    local hx, hy, hz = Ixx * p - Ixz * r, Iyy * q, Izz * r - Ixz * p
    return math.sqrt(hx * hx + hy * hy + hz * hz), 0.5 * (p * hx + q * hy + r * hz)
  end
  local H0, E0 = inv(1)
  for k = 2, 3 do
    local H, E = inv(k)
    T.rel(H, H0, 1e-10)
    T.rel(E, E0, 1e-10)
  end
end)

-- the 8-state hover model of Eq. 4 (spec section 8), written out here
local function hover_A(d, m, g)
  return {
    {d.Xu / m, 0, 0, g, 0, 0, 0, 0},
    {0, d.Zw / m, 0, 0, 0, 0, 0, 0},
    {C3 * d.Mu, 0, C3 * d.Mq, 0, 0, 0, 0, 0},
    {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, d.Yv / m, 0, 0, -g},
    {0, 0, 0, 0, C4 * d.Lv, C4 * d.Lp, C1 * d.Nr, 0},
    {0, 0, 0, 0, C1 * d.Lv, C1 * d.Lp, C2 * d.Nr, 0},
    {0, 0, 0, 0, 0, 1, 0, 0},
  }
end

test("6-DOF derivative model: small motions follow the 8-state hover model (Eq. 4) to O(eps^2)", function()
  local d = {Xu = -5.3063e-6, Yv = -4.1373e-6, Zw = -4.0263e-6, Mu = -1.592e-9, Lv = 1.241e-9,
    Lp = Lp, Mq = Mq, Nr = Nr}
  local m, g = 0.96e-6, 9.81
  local b6 = {mass = m, g = g, Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz}
  for k, v in pairs(d) do b6[k] = v end
  local sys = fd.ss {A = hover_A(d, m, g), states = {"u", "w", "q", "theta", "v", "p", "r", "phi"}}
  local eps = 1e-6 -- the states grow to ~70 eps by t = 0.1 s; the nonlinear terms are O(eps^2)
  local x8 = {eps, -eps, 2 * eps, 0, eps, -eps, eps, 0}
  local ts = {0, 0.05, 0.1}
  local lin = sys:initial(x8, ts)
  local nl = fd.simulate6 {body = b6, velocity0 = {x8[1], x8[5], x8[2]}, omega0 = {x8[6], x8[3], x8[7]},
    t = ts, rtol = 1e-12, atol = 1e-16}
  for k = 1, #ts do
    for _, s in ipairs(sys.states) do
      T.near(nl[s][k], lin[s][k], 1e-3 * eps, s .. " at t=" .. ts[k])
    end
  end
  -- hover trim is an equilibrium
  local rest = fd.simulate6 {body = b6, t = 1, n = 2}:final()
  for _, s in ipairs(fd.STATES12) do T.eq(rest[s], 0, s) end
end)

local ins_ok, trimmed = pcall(function() return fd.insect("paper"):trim() end)

test("wingbeat-resolved loads: stroke average of the lift = weight after trim", function()
  T.ok(ins_ok, "insect preset and trim: " .. tostring(trimmed))
  local ins = trimmed
  local Tb = 1 / ins.n
  local W = ins.mass * ins.g
  -- adaptive integration of the instantaneous loads over one wingbeat (a
  -- second quadrature, independent of the blade-element model's own average)
  local tr = fd.ode(function(t) local L = ins:loads {t = t}; return {L.Z, L.X, L.M} end, {0, 0, 0},
    {0, Tb}, {rtol = 1e-12, atol = 1e-20})
  local f = tr:final()
  T.rel(f.x1 / Tb, W, 1e-7)
  T.near(f.x2 / Tb, 0, 1e-9 * W)
end)

test("wingbeat-resolved periodic orbit; Floquet exponents approach the averaged eigenvalues", function()
  T.ok(ins_ok, "insect preset and trim")
  local ins = trimmed
  local r = fd.floquet_wingbeat(ins)
  T.ok(r.residual < 1e-8, "orbit residual " .. r.residual)
  -- a second integration from the orbit returns to it after one wingbeat
  local one = fd.simulate6 {body = ins, x0 = r.orbit, t = r.T * 1.25, per_beat = true, loads = "wingbeat",
    rtol = 1e-12, atol = 1e-15}
  for i, s in ipairs(fd.STATES12) do
    if i >= 4 and i <= 11 then T.near(one[s][2], r.orbit[i], 1e-7 * (i >= 7 and i <= 9 and 10 or 1), s) end
  end
  local n = ins.n
  local r4 = fd.floquet_wingbeat(ins:with {n = 4 * n, cbar = ins.cbar / 16})
  local d1, d4 = 0, 0
  for i = 1, 8 do
    d1 = math.max(d1, (r.exponents[i] - r.averaged[i]):abs())
    d4 = math.max(d4, (r4.exponents[i] - r4.averaged[i]):abs())
  end
  T.ok(d4 < d1 / 4, ("max |exponent - eigenvalue|: %g at n, %g at 4n"):format(d1, d4))
  T.ok(tostring(r):find("averaged eigenvalue", 1, true))
end)

test("wingbeat loads: dop853 locates the strips' switches (events) within 5e-8 of rk8pd at 1e-13", function()
  T.ok(ins_ok, "insect preset and trim")
  local ins = trimmed
  -- W6's start: the periodic orbit plus (p, q) = 1 rad/s, attitude gains
  local orbit = fd.floquet_wingbeat(ins).orbit
  local x0 = {}
  for i = 1, 12 do x0[i] = orbit[i] + ((i == 7 or i == 8) and 1 or 0) end
  local Tb, beats = 1 / ins.n, 10
  local spec = {body = ins, x0 = x0, t = {0, 5 * Tb, beats * Tb}, loads = "wingbeat", K = {k2 = -1, k4 = -1, k6 = -1}}
  -- the reference: GSL's rk8pd, which steps across the jumps of the loads
  -- (no events), at a tolerance 1e4 tighter
  spec.method, spec.rtol, spec.atol = "rk8pd", 1e-13, 1e-16
  local ref = fd.simulate6(spec)
  spec.method, spec.rtol, spec.atol = "dop853", 1e-9, 1e-12
  local tr = fd.simulate6(spec)
  local err = 0
  for i = 4, 11 do
    local s = fd.STATES12[i]
    for k = 2, 3 do err = math.max(err, math.abs(tr[s][k] - ref[s][k])) end
  end
  -- (stepping across the jumps instead, dop853 at 1e-9 is ~1e-7 off)
  T.ok(err < 5e-8, ("u..theta within 5e-8 of the reference (%.2g)"):format(err))
  -- every strip's air velocity crosses its plate's chord at each stroke
  -- reversal (the wing's own speed changes sign): >= 2 x 16 switches a wingbeat
  T.ok(tr.events >= 32 * beats, "events " .. tr.events)
  T.eq(ref.events, 0, "rk8pd: no event location")
end)

test("floquet_batch: the per-insect analysis, independent of the threads; failures", function()
  T.ok(ins_ok, "insect preset and trim")
  local ins = trimmed
  local fast = ins:with {n = 2 * ins.n, cbar = ins.cbar / 4}
  local list = {ins, fast, ins}
  local r1 = fd.floquet_batch(list, {threads = 1})
  local r2 = fd.floquet_batch(list, {threads = 2})
  local one = {fd.floquet_wingbeat(ins), fd.floquet_wingbeat(fast)}
  T.eq(#r1, 3)
  T.eq(#r1.failed, 0)
  for i = 1, 3 do
    local want = one[i == 2 and 2 or 1]
    T.eq(r1[i].T, want.T)
    for k = 1, 8 do
      T.eq(r1[i].multipliers[k].re, want.multipliers[k].re, "multiplier " .. k)
      T.eq(r2[i].multipliers[k].im, want.multipliers[k].im, "threads")
      T.eq(r1[i].averaged[k].re, want.averaged[k].re)
    end
    T.ok(tostring(r1[i]):find("Floquet analysis", 1, true))
  end
  T.err("insects", function() fd.floquet_batch({}) end)
  T.err("insects[2]", function() fd.floquet_batch({ins, 3}) end)
  T.err("thread", function() fd.floquet_batch({ins}, {thread = 2}) end)
  -- floquet_wingbeat's own options are checked too (they were ignored silently)
  T.err("floquet_wingbeat: unknown field 'rtl', did you mean 'rtol'?", fd.floquet_wingbeat, ins, {rtl = 1e-9})
  T.err("unknown field 'threads'", fd.floquet_wingbeat, ins, {threads = 2})
  T.err("threads", function() fd.floquet_batch({ins}, {threads = -1}) end)
  -- too few steps for one wingbeat: a soft failure, or an error with stop_on_error
  local q = fd.quiet
  fd.quiet = true
  local rf = fd.floquet_batch({ins, fast}, {max_steps = 5})
  fd.quiet = q
  T.eq(#rf.failed, 2)
  T.eq(rf[1], false)
  T.ok(rf.failed[1].index == 1 and rf.failed[1].error:find("step"), rf.failed[1].error)
  T.err("insect 1", function() fd.floquet_batch({ins, fast}, {max_steps = 5, stop_on_error = true}) end)
end)

test("simulate6_batch: each run as simulate6, independent of the threads; soft failures", function()
  T.ok(ins_ok, "insect preset and trim")
  local ins = trimmed
  local X0 = {}
  for i = 1, 5 do X0[i] = {0, 0, 0, 0.01 * i, 0, -0.01, 0.5 * i, -0.3, 0.2, 0.01, 0, 0} end
  for _, loads in ipairs {"wingbeat", "bem_average", "derivatives"} do
    local t = loads == "bem_average" and 0.005 or 0.02
    local b1 = fd.simulate6_batch {body = ins, x0 = X0, t = t, loads = loads, threads = 1, K = {k2 = -1, k4 = -1, k6 = -1}}
    local b2 = fd.simulate6_batch {body = ins, x0 = X0, t = t, loads = loads, threads = 2, K = {k2 = -1, k4 = -1, k6 = -1}}
    T.ok(tostring(b1):find("5 runs", 1, true))
    for i = 1, #X0, 2 do
      local one = fd.simulate6 {body = ins, x0 = X0[i], t = {0, t}, loads = loads, K = {k2 = -1, k4 = -1, k6 = -1}}
      local f = one:final()
      for j, s in ipairs(fd.STATES12) do
        T.eq(b1.final[i][j], f[s], loads .. " run " .. i .. " " .. s)
        T.eq(b2.final[i][j], f[s], "threads")
      end
      T.eq(b1.steps[i], one.steps)
    end
  end
  T.err("x0", function() fd.simulate6_batch {body = ins, x0 = {{1, 2, 3}}} end)
  T.err("bogus", function() fd.simulate6_batch {body = ins, x0 = X0, bogus = 1} end)
  T.err("threads", function() fd.simulate6_batch {body = ins, x0 = X0, threads = 1.5} end)
  T.err("stop_on_error", function() fd.simulate6_batch {body = ins, x0 = X0, stop_on_error = 1} end)
  local bad = {0, 0, 0, 0, 0, 0, 0, 1e200, 0, 0, 0, 0}
  local q = fd.quiet
  fd.quiet = true
  local b = fd.simulate6_batch {body = ins, x0 = {X0[1], bad}, t = 0.01}
  fd.quiet = q
  T.eq(#b.failed, 1)
  T.eq(b.failed[1].index, 2)
  T.ok(b.final[2][1] ~= b.final[2][1], "NaN row")
  T.ok(b.final[1][1] == b.final[1][1], "the other run goes on")
  T.err("run 2", function() fd.simulate6_batch {body = ins, x0 = {X0[1], bad}, t = 0.01, stop_on_error = true} end)
end)

test("delay margin agrees with delayed time-domain runs (decay below, growth above)", function()
  local sys = attitude_ss()
  local K = {k2 = -1, k4 = -1, k6 = -1}
  local tau = sys:delay_margin(K, {tau_max = 0.01})
  local function growth(f)
    local tr = fd.simulate {body = body, omega0 = {1, 1, 1}, t = 0.6, n = 601, form = "linear", K = K,
      delay = f * tau, history = "initial", rtol = 1e-9, atol = 1e-12}
    local function peak(a, b)
      local m = 0
      for i = a, b do m = math.max(m, math.abs(tr.p[i]), math.abs(tr.q[i]), math.abs(tr.r[i])) end
      return m
    end
    return peak(481, 601) / peak(1, 121)
  end
  T.ok(growth(0.8) < 1, "decays at 0.8 tau*")
  T.ok(growth(1.2) > 1, "grows at 1.2 tau*")
end)

------------------------------------------------------------------ model objects (issue 12 item 6)
test("rotation models are userdata built and checked once, with __gc/__close", function()
  local core = fd.core
  local I = fd.matrix {{Ixx, 0, -Ixz}, {0, Iyy, 0}, {-Ixz, 0, Izz}}
  local D = fd.matrix {{Lp, 0, 0}, {0, Mq, 0}, {0, 0, Nr}}
  local m = core._rot3_model {I = I, D = D}
  T.ok(tostring(m):find("^Rot3Model"), tostring(m))
  -- a model object runs exactly as the table it was built from (a table is built per call)
  local X1 = core._rot3(m, {1, 0, 0, 0, 0, 0}, {0, 0.01}, {})
  local X2 = core._rot3({I = I, D = D}, {1, 0, 0, 0, 0, 0}, {0, 0.01}, {})
  T.eq(X1[2][1], X2[2][1])
  -- checked once, when built: the message names the field
  T.err("model field 'D' is missing", core._rot3_model, {I = I})
  T.err("flapdyn.Rot3Model expected", core._rot3, io.stdout, {1, 0, 0, 0, 0, 0}, {0, 1}, {})
  -- close (idempotent), <close>, and a closed model refuses to run
  m:close(); m:close()
  T.ok(tostring(m):find("(closed)", 1, true), tostring(m))
  T.err("attempt to use a closed rotation model", core._rot3, m, {1, 0, 0, 0, 0, 0}, {0, 0.01}, {})
  local kept
  do
    local c <close> = core._rot3_model {I = I, D = D, law = function() return {0, 0, 0} end}
    kept = c
    T.ok(core._rot3(c, {1, 0, 0, 0, 0, 0}, {0, 0.01}, {})[2][1] < 1, "the law's model runs")
  end
  T.err("attempt to use a closed rotation model", core._rot3_batch, kept, fd.matrix(2, 6, 0), 0, 1, {}, 1, 0.02)
end)

test("a 6-DOF model keeps the insect's blade-element model; closing the insect closes it", function()
  local core = fd.core
  local ins = fd.insect "drosophila"
  local e = require("flapdyn.insect")._engine(ins)
  local b = core._insect_bem(e)
  T.ok(tostring(b):find("^BladeElementModel"), tostring(b))
  T.eq(core._insect_bem(e), b, "built once per insect")
  local m = core._rot6_model {mass = ins.mass, g = ins.g, I = ins:inertia(), loads = "bem_average", insect = e}
  T.ok(tostring(m):find("^Rot6Model"), tostring(m))
  local X = core._rot6(m, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {0, 1e-3}, {})
  T.ok(X[2][6] == X[2][6], "runs")
  T.err("blade-element loads need the insect", core._rot6_model, {mass = 1, g = 1, I = ins:inertia(), loads = "wingbeat"})
  ins:close()
  T.ok(tostring(b):find("(closed)", 1, true), tostring(b))
  T.err("attempt to use a closed blade-element model", core._rot6, m, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {0, 1e-3}, {})
  m:close()
  T.err("attempt to use a closed rotation model", core._rot6, m, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {0, 1e-3}, {})
  T.err("flapdyn.Rot6Model expected", core._rot6_batch, b, fd.matrix(1, 12, 0), 0, 1, {}, 1, true)
end)
