-- tests/lua/test_lockstep.lua: simulate_batch{method = "lockstep"} (groups
-- of runs sharing one DOP853 step).  Expected numbers come from a second
-- method (per-run GSL rk8pd batches at rtol 1e-12) and the linear closed
-- form -D^-1 I_b omega0 with the spec's printed degrees (model.md section 7).
local fd = flapdyn

-- Paper Eq. 1 and Tables 3-4 (SI)
local Ixx, Iyy, Izz, Ixz = 0.3058e-12, 0.5060e-12, 0.3058e-12, 0.1913e-12
local Lp, Mq, Nr = -7.55e-12, -3.77e-12, -26.55e-12
local body = {Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz, Lp = Lp, Mq = Mq, Nr = Nr,
  L_dPhi = 1.22e-8, M_barPhi = 1.63e-8, N_dTheta = 1.63e-8}
local K = {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}

local function states(n)
  local X = {}
  for i = 1, n do
    X[i] = {20 * math.sin(1.3 * i), 8 * math.cos(2.1 * i), -15 * math.sin(0.7 * i + 1),
      0.4 * math.sin(3.1 * i), 0.3 * math.cos(1.7 * i), -0.2 * math.sin(0.9 * i)}
  end
  return X
end

local function rel(a, b)
  local sc, e = 0, 0
  for j = 1, 6 do sc = math.max(sc, math.abs(b[j])); e = math.max(e, math.abs(a[j] - b[j])) end
  return e / sc
end

test("lockstep = per-run rk8pd within 1e-8 relative (N = 19, N = 1)", function()
  local X0 = states(19)
  local ref = fd.simulate_batch {body = body, x0 = X0, t = 1, K = K, method = "rk8pd", rtol = 1e-12, atol = 1e-15}
  local ls = fd.simulate_batch {body = body, x0 = X0, t = 1, K = K, method = "lockstep", rtol = 1e-12, atol = 1e-15, threads = 2}
  for i = 1, 19 do T.ok(rel(ls.final[i], ref.final[i]) < 1e-8, "run " .. i) end
  T.eq(#ls.settle, 19)
  T.ok(tostring(ls):find("BatchResult: 19 runs", 1, true))
  local one = fd.simulate_batch {body = body, x0 = {X0[19]}, t = 1, K = K, method = "lockstep", rtol = 1e-12, atol = 1e-15}
  T.ok(rel(one.final[1], ref.final[19]) < 1e-8)
  -- the W2 tolerances stay within 1e-7 of the tight run
  local w2 = fd.simulate_batch {body = fd.insect("paper"), x0 = X0, t = 1, K = K, method = "lockstep", rtol = 1e-9, atol = 1e-12}
  local w2ref = fd.simulate_batch {body = fd.insect("paper"), x0 = X0, t = 1, K = K, method = "rk8pd", rtol = 1e-12, atol = 1e-15}
  for i = 1, 19 do T.ok(rel(w2.final[i], w2ref.final[i]) < 1e-7, "W2 tolerance run " .. i) end
end)

test("lockstep open loop, tiny rates: final angles -D^-1 I_b omega0 (spec degrees)", function()
  local a = 1e-6
  local r = fd.simulate_batch {body = body, x0 = {{10 * a, 0, 0, 0, 0, 0}, {0, 10 * a, 0, 0, 0, 0}}, t = 6,
    method = "lockstep", rtol = 1e-10, atol = 1e-16}
  T.near(math.deg(r.final[1][4]) / a, 23.2067, 2e-3)
  T.near(math.deg(r.final[1][6]) / a, -4.1283, 2e-3)
  T.near(math.deg(r.final[2][5]) / a, 76.9010, 2e-3)
  T.near(r.final[1][4], Ixx * 10 * a / -Lp, 1e-5 * r.final[1][4])
  T.near(r.final[2][5], Iyy * 10 * a / -Mq, 1e-5 * r.final[2][5])
end)

test("lockstep errors: non-finite run named with its time; unsupported options", function()
  local X0 = states(10)
  X0[7] = {1e200, 0, 1e200, 0, 0, 0}
  T.err("run 7: the state became non-finite at t = 0 s", fd.simulate_batch,
    {body = body, x0 = X0, t = 1, K = K, method = "lockstep"})
  local X1 = states(3)
  T.err("form", fd.simulate_batch, {body = body, x0 = X1, form = "quaternion", method = "lockstep"})
  T.err("lockstep", fd.simulate_batch, {body = body, x0 = X1, K = K, delay = 1e-3, method = "lockstep"})
  T.err("lockstep", fd.simulate_batch, {body = body, x0 = X1, K = K, saturation = {dPhi = 0.1}, method = "lockstep"})
  T.err("lockstep", fd.simulate_batch, {body = body, x0 = X1, K = K, torque = {1e-12, 0, 0}, method = "lockstep"})
  T.err("rtol", fd.simulate_batch, {body = body, x0 = X1, K = K, rtol = -1, method = "lockstep"})
end)
