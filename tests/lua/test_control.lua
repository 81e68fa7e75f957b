-- tests/lua/test_control.lua: models, closed loop, modes, sweeps, transitions,
-- controllability, pole placement, LQR.
-- Independent sources: the paper's Tables 3-6 (printed values, tolerance = print
-- rounding), spec s6/s8 numbers, closed forms (pitch-pair discriminant, the
-- longitudinal cubic and its Routh threshold, Ackermann-free checks by
-- eigenvalues), a second method (dgeev on the assembled closed loop vs the C
-- sweep path; Newton-Kleinman vs the Schur method for LQR); for issue 11,
-- 50-digit mpmath Newton-Kleinman solutions and scipy's place_poles (YT)
-- from tests/ref/care_place_ref.py (re-run it to regenerate the numbers).
local fd = flapdyn
local C = fd.complex

-- Eq. 1 and Tables 3-4 as printed
local PAPER = {Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12,
  Lp = -7.55e-12, Mq = -3.77e-12, Nr = -26.55e-12, L_dPhi = 1.22e-8, M_barPhi = 1.63e-8,
  N_dTheta = 1.63e-8}

-- Table 5: (k2 = k4 = k6 = -1e-4), modes in the paper's order
local TABLE5 = {
  {-161.31, {0.59, 0, 0.80, 0, 0, -0.01}},
  {-21.67, {-0.98, 0, 0.20, 0.05, 0, -0.01}},
  {-0.16, {0.16, 0, 0, -0.99, 0, 0}},
  {-0.06, {0, 0, 0.06, 0, 0, -1.00}},
  {-7.00, {0, -0.99, 0, 0, 0.14, 0}},
  {-0.46, {0, -0.42, 0, 0, 0.91, 0}},
}
-- Table 6: (k2 = k4 = k6 = -1), |components| of the eigenvector of the +i member
local TABLE6 = {
  {C(-14.05, 167.17), {0.83, 0, math.sqrt(0.54^2 + 0.12^2), 0, 0, 0}},
  {C(-77.56, 343.69), {math.sqrt(0.66^2 + 0.07^2), 0, 0.74, 0, 0, 0}},
  {C(-3.73, 179.44), {0, 1, 0, 0, 0.01, 0}},
}

local function nearest(modes, lam)
  local best, bd
  for _, m in ipairs(modes) do
    local d = (m.lambda - lam):abs()
    if not bd or d < bd then best, bd = m, d end
  end
  return best, bd
end

local function check_table5(sys, tol_rel)
  local m = sys:feedback {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}:modes()
  for i, row in ipairs(TABLE5) do
    local md, d = nearest(m, row[1])
    -- print rounding 0.005 (and the paper's -7.00 typo for -6.99, spec s9 item 14)
    local tol = math.max(0.0051, tol_rel * math.abs(row[1]))
    if i == 5 then tol = math.max(tol, 0.0104) end
    T.ok(d <= tol, ("Table 5 mode %d: %s vs %g"):format(i, tostring(md.lambda), row[1]))
    -- eigenvector up to sign: align on the largest printed component
    local big, bi = 0, 1
    for j = 1, 6 do if math.abs(row[2][j]) > big then big, bi = math.abs(row[2][j]), j end end
    local s = (md.vector[bi].re * row[2][bi] < 0) and -1 or 1
    for j = 1, 6 do
      T.near(s * md.vector[j].re, row[2][j], 0.0051 + 0.01 * tol_rel * 100, ("Table 5 mode %d comp %d"):format(i, j))
    end
  end
  return m
end

local function check_table6(sys, tol_rel)
  local m = sys:feedback {k2 = -1, k4 = -1, k6 = -1}:modes()
  for i, row in ipairs(TABLE6) do
    local md, d = nearest(m, row[1])
    T.ok(d <= math.max(0.0071, tol_rel * row[1]:abs()), ("Table 6 mode %d: %s"):format(i, tostring(md.lambda)))
    for j = 1, 6 do
      T.near(md.vector[j]:abs(), row[2][j], 0.0072 + tol_rel, ("Table 6 mode %d comp %d"):format(i, j))
    end
  end
  return m
end

test("attitude_model from Tables 3-4: A, B entries (Eqs. 5, 7, 8)", function()
  local sys = fd.attitude_model(PAPER)
  local A, B = sys:A(), sys:B()
  -- C-constants of spec s2
  T.rel(A[1][1], 5.372646e12 * -7.55e-12, 1e-6)
  T.rel(A[1][3], 3.360978e12 * -26.55e-12, 1e-6)
  T.rel(A[2][2], 1.976285e12 * -3.77e-12, 1e-6)
  T.rel(A[3][1], 3.360978e12 * -7.55e-12, 1e-6)
  T.rel(A[3][3], 5.372646e12 * -26.55e-12, 1e-6)
  T.eq(A[4][1], 1); T.eq(A[5][2], 1); T.eq(A[6][3], 1)
  T.rel(B[1][1], 5.372646e12 * 1.22e-8, 1e-6)
  T.rel(B[1][2], 3.360978e12 * 1.63e-8, 1e-6)
  T.rel(B[2][3], 1.976285e12 * 1.63e-8, 1e-6)
  T.rel(B[3][2], 5.372646e12 * 1.63e-8, 1e-6)
  T.eq(table.concat(sys.states, ","), "p,q,r,phi,theta,psi")
  T.eq(table.concat(sys.inputs, ","), "dPhi,dTheta,barPhi")
  T.eq(sys.state_units[4], "rad")
end)

test("open-loop spectrum (spec s6): 0, 0, 0, -161.385, -21.8222, -7.45059", function()
  local v = fd.attitude_model(PAPER):eig(true)
  local want = {-161.385, -21.8222, -7.45059}
  for i, w in ipairs(want) do T.rel(v[i].re, w, 5e-6) end
  for i = 4, 6 do T.near(v[i]:abs(), 0, 1e-12) end
end)

test("Table 5 from typed derivatives (and spec s6 six-digit eigenvalues)", function()
  local sys = fd.attitude_model(PAPER)
  local m = check_table5(sys, 0)
  local spec = {-161.310, -21.673, -6.990, -0.4609, -0.1627, -0.0614}
  for _, w in ipairs(spec) do
    local _, d = nearest(m, w)
    T.ok(d <= 0.51 * 10 ^ math.floor(math.log(math.abs(w), 10) - 3 + 1e-9) + 5e-4 * math.abs(w) * 0 + 0.0005, "spec " .. w)
  end
  -- the pitch pair sums to C3 Mq = -7.4506 (spec s9 item 14)
  local q1, q2 = nearest(m, -6.99), nearest(m, -0.46)
  T.near(q1.re + q2.re, -7.4506, 1e-4)
  -- names from the dominant variables
  T.eq(nearest(m, -161.31).name, "roll-yaw subsidence")
  T.eq(nearest(m, -6.99).name, "pitch subsidence")
  T.eq(nearest(m, -0.06).name, "yaw subsidence")
end)

test("Table 6 from typed derivatives (spec s6 pairs)", function()
  local m = check_table6(fd.attitude_model(PAPER), 0)
  for _, z in ipairs {C(-14.046, 167.172), C(-77.557, 343.694), C(-3.725, 179.442)} do
    local _, d = nearest(m, z)
    T.ok(d < 1.5e-3, tostring(z))
  end
  T.eq(nearest(m, C(-3.73, 179.44)).name, "pitch oscillation")
  T.eq(nearest(m, C(-14.05, 167.17)).name, "roll-yaw oscillation")
  T.eq(nearest(m, C(-14.05, 167.17)).kind, "oscillatory")
end)

if fd.insect and fd.Insect and fd.Insect.attitude_model then
  test("Tables 5-6 from flapdyn.insect('paper') through ins:attitude_model()", function()
    local sys = fd.insect("paper"):attitude_model()
    check_table5(sys, 0)
    check_table6(sys, 0)
  end)
  test("Tables 5-6 from flapdyn.insect('drosophila') (computed derivatives, spec s5: within 0.4%)", function()
    local sys = fd.insect("drosophila"):attitude_model()
    check_table5(sys, 0.005)
    check_table6(sys, 0.005)
  end)

  -- Durand-Kerner roots of a monic cubic (a second method, not eig)
  local function cubic_roots(c2, c1, c0)
    local z = {C(0.4, 0.9), C(0.4, 0.9) * C(0.4, 0.9), C(0.4, 0.9) * C(0.4, 0.9) * C(0.4, 0.9)}
    local scale = math.max(1, math.abs(c2), math.abs(c1) ^ 0.5, math.abs(c0) ^ (1 / 3))
    for i = 1, 3 do z[i] = z[i] * scale end
    local p = function(x) return ((x + c2) * x + c1) * x + c0 end
    for _ = 1, 500 do
      for i = 1, 3 do
        local den = C(1, 0)
        for j = 1, 3 do if j ~= i then den = den * (z[i] - z[j]) end end
        z[i] = z[i] - p(z[i]) / den
      end
    end
    return z
  end

  test("hover model of 'drosophila': structure (spec s8) and the closed-form cubic", function()
    local ins = fd.insect("drosophila")
    local sys = ins:hover_model()
    local A = sys:A()
    local mp, d = ins:mass_properties(), ins:derivatives()
    T.eq(table.concat(sys.states, ","), "u,w,q,theta,v,p,r,phi")
    T.rel(A[1][1], -5.527, 1e-3)        -- Xu/m (spec s8)
    T.rel(A[2][2], -4.194, 1e-3)        -- Zw/m
    T.rel(A[5][5], -4.310, 1e-3)        -- Yv/m
    T.eq(A[1][4], 9.80665); T.eq(A[5][8], -9.80665); T.eq(A[4][3], 1); T.eq(A[8][6], 1)
    T.rel(A[3][1], mp.C3 * 0.3e-3 * d.Xu, 1e-12)  -- C3 Mu, Mu = l1 Xu
    T.rel(A[6][5], mp.C4 * -0.3e-3 * d.Yv, 1e-12) -- C4 Lv, Lv = -l1 Yv
    T.ok(A[6][5] > 0, "frame-consistent Lv > 0")
    -- longitudinal cubic s^3 - (a+c) s^2 + a c s - g C3 l1 Xu
    local a, c = d.Xu / mp.mass, mp.C3 * d.Mq
    local roots = cubic_roots(-(a + c), a * c, -9.80665 * mp.C3 * 0.3e-3 * d.Xu)
    local m = sys:modes()
    local nosc, nunst = 0, 0
    for _, z in ipairs(roots) do
      local md, dist = nearest(m, z)
      T.ok(dist <= 1e-9 * z:abs(), ("cubic root %s vs %s"):format(tostring(z), tostring(md.lambda)))
      T.ok(md.dominant[1] ~= "v" and md.dominant[1] ~= "p", "longitudinal")
      if md.kind == "oscillatory" then nosc = nosc + 1; if not md.stable then nunst = nunst + 1 end end
    end
    T.eq(nosc, 2, "an oscillatory pitch/forward pair")
    T.eq(nunst, 2, "which is unstable")
    T.ok(nearest(m, roots[1]).name:find("pitch", 1, true) or nearest(m, roots[2]).name:find("pitch", 1, true))
    local heave = nearest(m, d.Zw / mp.mass)
    T.rel(heave.re, d.Zw / mp.mass, 1e-12)
    T.eq(heave.name, "heave subsidence")
    -- names are plain ASCII: motions joined by "-" (issue 16)
    local joined = 0
    for _, md in ipairs(m) do
      T.ok(md.name:match("^[a-z][a-z %-]*$"), ("mode name %q is not plain ASCII"):format(md.name))
      if md.name:find("roll-yaw ", 1, true) then joined = joined + 1 end
    end
    T.ok(joined >= 1, "a roll-yaw mode")
    -- lateral block (frame sign): an unstable oscillatory roll/side mode and two subsidences
    local lat_osc, lat_real = 0, 0
    for _, md in ipairs(m) do
      local lat = md.vector.v:abs() + md.vector.p:abs() + md.vector.phi:abs() + md.vector.r:abs() > 0.5
      if lat then
        if md.kind == "oscillatory" then lat_osc = lat_osc + 1; T.ok(not md.stable) else lat_real = lat_real + 1; T.ok(md.stable) end
      end
    end
    T.eq(lat_osc, 2); T.eq(lat_real, 2)
    -- the paper's printed sign gives a real lateral divergence (spec s8)
    local mp2 = ins:hover_model {Lv_sign = "paper"}:modes()
    local div = false
    for _, md in ipairs(mp2) do
      if md.kind == "real" and md.re > 1e-9 and (md.vector.p:abs() + md.vector.v:abs() > 0.5) then div = true end
    end
    T.ok(div, "lateral divergence with Lv = +l1 Yv")
  end)

  test("Routh threshold l1 = 5.2 um by transitions (spec s8) vs the closed form", function()
    local ins = fd.insect("drosophila")
    local mp, d = ins:mass_properties(), ins:derivatives()
    local a, c = d.Xu / mp.mass, mp.C3 * d.Mq
    local l1star = (a + c) * a * c / (9.80665 * mp.C3 * d.Xu)   -- a2 a1 = a0
    T.rel(l1star, 5.2e-6, 0.02)
    local s0, s1 = ins:hover_model {l1 = 0}, ins:hover_model {l1 = 1e-6}
    local D = (s1:A() - s0:A()) * 1e6                        -- A is affine in l1
    local tr = s0:transitions {direction = D, param = "l1", from = 0.2e-6, to = 100e-6, n = 300, log = true}
    local found
    for _, t in ipairs(tr) do
      if t.kind == "unstable" and t.mode and (t.mode:find("pitch", 1, true) or t.mode:find("forward", 1, true)) then found = t end
    end
    T.ok(found, "a longitudinal instability transition:\n" .. tostring(tr))
    T.rel(found.value, l1star, 1e-8)
    T.rel(found.value, 5.2e-6, 0.02)
    T.ok(found.lambda.im > 0, "a Hopf crossing (oscillatory pitch/forward mode)")
    -- the same by parameter name: A(l1) = A + (l1 - l1_0) dA/dl1 from the builder
    local sys = ins:hover_model()
    local Dn, p0 = sys:direction("l1")
    T.eq(p0, 0.3e-3)
    T.ok((Dn - D):norm() <= 1e-9 * D:norm())
    local tr2 = sys:transitions {param = "l1", from = 0.2e-6, to = 100e-6, n = 300, log = true}
    local f2
    for _, t in ipairs(tr2) do if t.kind == "unstable" and t.mode:find("pitch", 1, true) then f2 = t end end
    T.rel(f2.value, l1star, 1e-8)
    local sw = sys:sweep {params = {l1 = {values = {0.9 * l1star, 1.1 * l1star}}}}
    local lon = function(j) -- largest real part of the longitudinal eigenvalues
      local m = -math.huge
      for _, z in ipairs(cubic_roots(-(a + c), a * c, -9.80665 * mp.C3 * sw:point(j).l1 * d.Xu)) do m = math.max(m, z.re) end
      return m
    end
    T.ok(lon(1) < 0 and lon(2) > 0)
    T.err("A is not affine in the insect parameter mass", sys.direction, sys, "mass")
    T.err("unknown parameter 'Rx'; parameters of this hover model: l1, g, Xu", sys.direction, sys, "Rx")
    T.err("was not built by", fd.ss {A = {{1}}}.direction, fd.ss {A = {{1}}}, "l1")
  end)

  -- insect("paper") has the published (given) Mu; moving the hinge moves it by
  -- dMu/dl1 = Xu, so the Routh threshold a2 a1 = a0 of the cubic
  -- s^3 - (a + c) s^2 + a c s - g C3 Mu(l1) is at Mu* = (a + c) a c / (g C3),
  -- l1* = l1_0 + (Mu* - Mu_0) / Xu (closed form)
  test("transitions{param = 'l1'} on insect('paper'):hover_model() (published Mu, Lv) vs the Routh closed form", function()
    local ins = fd.insect("paper")
    local sys = ins:hover_model()
    local mp, d = ins:mass_properties(), ins:derivatives()
    local a, c = d.Xu / mp.mass, mp.C3 * d.Mq
    local Mustar = (a + c) * a * c / (fd.defaults.g * mp.C3)
    local l1star = ins.l1 + (Mustar - d.Mu) / d.Xu
    local tr = sys:transitions {param = "l1", from = 1e-7, to = 1e-4, n = 200, log = true}
    local f
    for _, t in ipairs(tr) do if t.kind == "unstable" and t.mode:find("pitch", 1, true) then f = t end end
    T.ok(f ~= nil, "a pitch instability")
    T.rel(f.value, l1star, 1e-8)
    -- at l1_0 the model is the published one (A unchanged), D moves Mu by Xu and Lv by -Yv
    local D, p0 = sys:direction("l1")
    T.eq(p0, ins.l1)
    T.rel(D[3][1], mp.C3 * d.Xu, 1e-12); T.rel(D[6][5], mp.C4 * -d.Yv, 1e-12)
    T.eq(sys:A()[3][1], mp.C3 * d.Mu)
  end)

  -- a non-affine insect parameter: each transition must be a transition of the
  -- model rebuilt there (ins:with{R = R*}:hover_model(), eig by dgeev: a second,
  -- direct method): the spectral abscissa is 0 to rounding and changes sign across R*
  test("transitions{param = 'R'} follows the insect (non-affine): checked by direct rebuilds", function()
    local ins = fd.insect("drosophila")
    local sys = ins:hover_model()
    local tr = sys:transitions {param = "R", from = 1e-3, to = 5e-3, n = 120}
    T.ok(#tr >= 1, "transitions found")
    -- (a transition is per block of states: the eigenvalue of that mode crosses 0)
    local function near(R, lam)
      local best, bd
      for _, z in ipairs(ins:with {R = R}:hover_model():eig(true)) do
        local dd = (z - lam):abs()
        if not bd or dd < bd then best, bd = z, dd end
      end
      return best
    end
    local nstab = 0
    for _, t in ipairs(tr) do
      if t.kind == "stable" or t.kind == "unstable" then
        nstab = nstab + 1
        local R = t.value
        local z = near(R, t.lambda)
        T.ok(math.abs(z.re) <= 1e-9 * z:abs(), ("Re lambda at R = %.10g is %g"):format(R, z.re))
        T.rel(z.im, t.lambda.im, 1e-9)
        local lo, hi = near(R * (1 - 1e-5), z).re, near(R * (1 + 1e-5), z).re
        T.ok(lo * hi < 0, ("sign change across R = %g: %g, %g"):format(R, lo, hi))
        T.ok((t.kind == "stable") == (hi < 0), t.kind)
      end
    end
    T.ok(nstab >= 1)
    -- the same through K (a closed loop of the rebuilt model), and the errors that name the way
    local trk = sys:transitions {param = "R", from = 1e-3, to = 5e-3, n = 60, K = {k4 = -1e-2}}
    T.ok(getmetatable(trk) ~= nil)
    local paper = fd.insect("paper"):hover_model()
    T.err("A does not depend on R for this insect (its derivatives are given", paper.transitions, paper,
      {param = "R", from = 1e-3, to = 5e-3, n = 20})
    T.err("sweep: A is not affine in the insect parameter R; use sys:transitions{param = 'R'", sys.sweep, sys,
      {params = {R = {1e-3, 5e-3, 5}}})
    local msg = T.err("transitions: unknown parameter 'Rx'; parameters of this hover model: l1, g, Xu", sys.transitions, sys,
      {param = "Rx", from = 1, to = 2})
    T.ok(msg:find("cbar, r1, r2, r3, rcp, Phi", 1, true), msg)
    local u = fd.hover_model {mass = 1e-6, Ixx = 1, Iyy = 1, Izz = 1, Xu = -1e-6, Mu = 1e-9, l1 = 1e-3}
    T.err("Mu and Lv were given, so l1 has no effect; omit Mu and Lv", u.transitions, u, {param = "l1", from = 0, to = 1})
    T.err("Insect:hover_model: unknown field 'frame'", ins.hover_model, ins, {frame = "z-down"})
    T.err("transitions: R = -0.001: insect: field 'R' is -0.001, expected a positive length", sys.transitions, sys,
      {param = "R", from = -1e-3, to = 5e-3, n = 10})
    local att = fd.insect("drosophila"):attitude_model()
    local ta = att:transitions {param = "R", from = 1e-3, to = 5e-3, n = 40}
    T.ok(getmetatable(ta) ~= nil)
  end)

  -- barPhi = k3 q + k4 theta + ku u on (u, q, theta): with a = Xu/m, e = C3 Mu,
  -- b = C3 M_barPhi, c' = C3 Mq + b k3 the characteristic polynomial is
  -- s^3 - (a + c') s^2 + (a c' - b k4) s + a b k4 - g (e + b ku)  (closed form)
  test("hover model named gains: k3, k4, barPhi_u, K3_1 against the closed-loop cubic", function()
    local ins = fd.insect("drosophila")
    local sys = ins:hover_model()
    local mp, d = ins:mass_properties(), ins:derivatives()
    local a, e, b = d.Xu / mp.mass, mp.C3 * 0.3e-3 * d.Xu, mp.C3 * d.M_barPhi
    local g = fd.defaults.g
    local function check(k3, k4, ku, cl)
      local c1 = mp.C3 * d.Mq + b * k3
      local roots = cubic_roots(-(a + c1), a * c1 - b * k4, a * b * k4 - g * (e + b * ku))
      local m = cl:modes()
      for _, z in ipairs(roots) do
        local _, dist = nearest(m, z)
        T.ok(dist <= 1e-8 * z:abs(), ("k3=%g k4=%g ku=%g: root %s off by %g"):format(k3, k4, ku, tostring(z), dist))
      end
    end
    check(-1e-4, -2e-3, 3e-2, sys:feedback {k3 = -1e-4, k4 = -2e-3, barPhi_u = 3e-2})
    check(0, -1e-2, 1e-2, sys:feedback {K3_4 = -1e-2, barPhi_u = 1e-2})
    -- the names are the entries of K: k1 (dPhi<-p), k2 (dPhi<-phi), k5 (dTheta<-r), dPhi_v
    local cl = sys:feedback {k1 = 1, k2 = 2, k3 = 3, k4 = 4, k5 = 5, dPhi_v = 6, dTheta_w = 7}
    local K = cl.K
    T.eq(K[1][6], 1); T.eq(K[1][8], 2); T.eq(K[3][3], 3); T.eq(K[3][4], 4); T.eq(K[2][7], 5)
    T.eq(K[1][5], 6); T.eq(K[2][2], 7)
    local nz = 0
    for i = 1, 3 do for j = 1, 8 do if K[i][j] ~= 0 then nz = nz + 1 end end end
    T.eq(nz, 7)
    -- sweep over a named hover gain: the C path against the cubic at every point
    local r = sys:sweep {gains = {barPhi_u = {-5e-2, 5e-2, 5}}, K = {k4 = -2e-3}}
    for j = 1, r.npoints do
      local ku = r:point(j).barPhi_u
      local c1 = mp.C3 * d.Mq
      local roots = cubic_roots(-(a + c1), a * c1 - b * -2e-3, a * b * -2e-3 - g * (e + b * ku))
      local ev = r:eigenvalues(j)
      for _, z in ipairs(roots) do
        local best = math.huge
        for _, w in ipairs(ev) do best = math.min(best, (w - z):abs()) end
        T.ok(best <= 1e-8 * z:abs(), ("sweep point %d root %s off by %g"):format(j, tostring(z), best))
      end
    end
    -- transitions over a named hover gain find the abscissa crossing of the cubic:
    -- a0 = a b k4 - g (e + b ku) = 0 is where a real root crosses 0
    local tr = sys:transitions {gain = "barPhi_u", from = -1, to = 1, n = 400, K = {k4 = -2e-3}}
    local want = (a * b * -2e-3 - g * e) / (g * b)
    local hit
    for _, t in ipairs(tr) do if math.abs(t.value - want) <= 1e-6 * math.abs(want) then hit = t end end
    T.ok(hit ~= nil, ("a transition at barPhi_u = %g"):format(want))
    -- k6 feeds psi back: the hover model has no psi, and the error lists the names that work
    local msg = T.err("gain 'k6' is dTheta <- psi (Eq. 9), but this model has no state psi", sys.feedback, sys, {k6 = 1})
    T.ok(msg:find("k1, k2, k3, k4, k5, <input>_<state>", 1, true), msg)
    T.err("sweep: unknown gain 'barPhi_x'", sys.sweep, sys, {gains = {barPhi_x = {0, 1, 2}}})
    T.err("feedback: gain k4 is x, expected a finite number", sys.feedback, sys, {k4 = "x"})
    -- a generic 6-state 3-input model keeps the positional Eq. 9 layout
    local gsys = fd.ss {A = fd.zeros(6, 6), B = fd.matrix {{1, 0, 0}, {0, 0, 0}, {0, 1, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 1}}}
    T.eq(gsys:feedback {k6 = 2}.K[2][6], 2)
  end)
end

test("hover_model from a full user derivative set; non-dimensional input", function()
  local base = {mass = 1e-6, Ixx = 1e-12, Iyy = 2e-12, Izz = 1e-12, Ixz = 0,
    Xu = -1e-6, Xw = 2e-7, Xq = 3e-9, Zu = 4e-7, Zw = -5e-6, Zq = 6e-9, Mu = 7e-10, Mw = 8e-10, Mq = -9e-12,
    Yv = -2e-6, Yp = 1e-9, Yr = 2e-9, Lv = 3e-10, Lp = -4e-12, Lr = 5e-13, Nv = 6e-10, Np = 7e-13, Nr = -8e-12}
  local A = fd.hover_model(base):A()
  T.rel(A[1][2], 2e-7 / 1e-6, 1e-14); T.rel(A[2][3], 6e-9 / 1e-6, 1e-14)
  T.rel(A[3][2], 8e-10 / 2e-12, 1e-14); T.rel(A[5][7], 2e-9 / 1e-6, 1e-14)
  T.rel(A[6][7], 5e-13 / 1e-12, 1e-14)  -- C4 Lr + C1 Nr with Ixz = 0
  T.rel(A[7][6], 7e-13 / 1e-12, 1e-14)
  -- non-dimensional: Xu+ = Xu / (0.5 rho U S), Mq+ = Mq / (0.5 rho U S c^2)
  local nd = {rho = 1.2, U = 2, S = 3e-6, c = 1e-3}
  local f = 0.5 * 1.2 * 2 * 3e-6
  local B2 = fd.hover_model {mass = 1e-6, Ixx = 1e-12, Iyy = 2e-12, Izz = 1e-12, nondim = nd,
    Xu = -1e-6 / f, Mq = -9e-12 / (f * 1e-6), Mu = 7e-10 / (f * 1e-3)}:A()
  T.rel(B2[1][1], -1, 1e-14); T.rel(B2[3][3], -9e-12 / 2e-12, 1e-14); T.rel(B2[3][1], 7e-10 / 2e-12, 1e-14)
end)

-- z-down frame (x forward, y right, z down, theta nose-up): the equations of
-- motion written directly in that frame (closed form), A_zd x_zd, must be the
-- flapdyn model seen through T = diag(1, -1, -1, -1, -1, 1, -1, 1) on
-- (u, w, q, theta, v, p, r, phi): A = T A_zd T, B = T B_zd.
local function zdown_A(d, m, g, Ixx, Iyy, Izz, Ixz)
  local det = Ixx * Izz - Ixz * Ixz
  local C1, C2, C3, C4 = Ixz / det, Ixx / det, 1 / Iyy, Izz / det
  local A = {
    {d.Xu / m, d.Xw / m, d.Xq / m, -g, 0, 0, 0, 0},      -- du/dt = X/m - g theta
    {d.Zu / m, d.Zw / m, d.Zq / m, 0, 0, 0, 0, 0},
    {C3 * d.Mu, C3 * d.Mw, C3 * d.Mq, 0, 0, 0, 0, 0},
    {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, d.Yv / m, d.Yp / m, d.Yr / m, g},       -- dv/dt = Y/m + g phi
    {0, 0, 0, 0, C4 * d.Lv + C1 * d.Nv, C4 * d.Lp + C1 * d.Np, C4 * d.Lr + C1 * d.Nr, 0},
    {0, 0, 0, 0, C1 * d.Lv + C2 * d.Nv, C1 * d.Lp + C2 * d.Np, C1 * d.Lr + C2 * d.Nr, 0},
    {0, 0, 0, 0, 0, 1, 0, 0},
  }
  local B = {{0, 0, 0}, {0, 0, 0}, {0, 0, C3 * d.M_barPhi}, {0, 0, 0}, {0, 0, 0},
    {C4 * d.L_dPhi, C1 * d.N_dTheta, 0}, {C1 * d.L_dPhi, C2 * d.N_dTheta, 0}, {0, 0, 0}}
  return A, B
end

test("hover_model frame = 'z-down': A = T A_zd T, B = T B_zd on random derivative sets (closed form)", function()
  local Tz = {1, -1, -1, -1, -1, 1, -1, 1}
  local names = {"Xu", "Xw", "Xq", "Zu", "Zw", "Zq", "Mu", "Mw", "Mq", "Yv", "Yp", "Yr", "Lv", "Lp", "Lr",
    "Nv", "Np", "Nr", "L_dPhi", "M_barPhi", "N_dTheta"}
  local seed = 20261218
  local function rnd() seed = (seed * 1103515245 + 12345) % 2147483648; return seed / 2147483648 end
  for trial = 1, 50 do
    -- badly scaled on purpose: each derivative 1e-14 .. 1e-2, either sign
    local d = {}
    for _, k in ipairs(names) do d[k] = (rnd() < 0.5 and -1 or 1) * 10 ^ (-14 + 12 * rnd()) end
    local m, g = 10 ^ (-7 + 4 * rnd()), 9 + 2 * rnd()
    local Ixx, Izz = 10 ^ (-13 + 5 * rnd()), 10 ^ (-13 + 5 * rnd())
    local Iyy, Ixz = 10 ^ (-13 + 5 * rnd()), (rnd() - 0.5) * math.sqrt(Ixx * Izz)
    local spec = {mass = m, g = g, Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = Ixz, frame = "z-down"}
    for k, v in pairs(d) do spec[k] = v end
    local sys = fd.hover_model(spec)
    local Azd, Bzd = zdown_A(d, m, g, Ixx, Iyy, Izz, Ixz)
    local A, B = sys:A(), sys:B()
    for i = 1, 8 do
      for j = 1, 8 do
        local want = Tz[i] * Azd[i][j] * Tz[j]
        T.ok(math.abs(A[i][j] - want) <= 1e-14 * math.abs(want), ("trial %d A[%d][%d] %g vs %g"):format(trial, i, j, A[i][j], want))
      end
      for j = 1, 3 do
        local want = Tz[i] * Bzd[i][j]
        T.ok(math.abs(B[i][j] - want) <= 1e-14 * math.abs(want), ("trial %d B[%d][%d]"):format(trial, i, j))
      end
    end
    -- and the same physical system typed in flapdyn's z-up frame is the same model
    local up = {mass = m, g = g, Ixx = Ixx, Iyy = Iyy, Izz = Izz, Ixz = -Ixz}
    local flip = {Xw = 1, Xq = 1, Zu = 1, Mu = 1, Yp = 1, Lv = 1, Lr = 1, Np = 1, M_barPhi = 1, N_dTheta = 1}
    for k, v in pairs(d) do up[k] = flip[k] and -v or v end
    local U = fd.hover_model(up)
    T.eq((U:A() - A):norm(), 0, "z-up retyped A"); T.eq((U:B() - B):norm(), 0, "z-up retyped B")
  end
  -- C1..C4 given directly: C1 = Ixz/det changes sign with z as well
  local t = {mass = 1e-6, C1 = 0.2e12, C2 = 3e12, C3 = 2e12, C4 = 3e12, Lp = -1e-12, Nr = -2e-12, frame = "z-down"}
  local A = fd.hover_model(t):A()
  T.rel(A[7][6], -0.2e12 * -1e-12, 1e-14)
  T.err("frame is 'z_down', expected 'z-up'", fd.hover_model, {mass = 1, Iyy = 1, Ixx = 1, Izz = 1, frame = "z_down"})
end)

-- A published non-dimensional hover derivative set in the z-down frame (J Exp
-- Biol, Table 1 "Non-dimensional aerodynamic derivatives" of a Sun-group CFD
-- study whose exact paper was not confirmed; the table of Sun & Xiong 2005
-- itself could not be retrieved), with bumblebee reference values (spec s10:
-- m = 175 mg, R = 13.2 mm, cbar = 4.01 mm, n = 155 Hz, Phi = 116 deg, r2 =
-- 0.55; U = 2 Phi n r2 R, S = 2 R cbar, rho = 1.225, t = c/U) and an ASSUMED
-- Iyy = 3.3e-9 kg m^2 (m L^2/12, L = 15 mm).  Reference eigenvalues: numpy
-- (scipy stack) on the Sun & Xiong non-dimensional equations written in their
-- own frame (m+ = m/(0.5 rho U S t), Iy+ = Iyy/(0.5 rho U^2 S c t^2), g+ =
-- g t/U, -g+ theta in the u equation), divided by t.
local SX = {Xu = -0.785, Zu = -0.031, Mu = 2.389, Xw = 0.050, Zw = -1.033, Mw = -0.190,
  Xq = -0.090, Zq = -0.031, Mq = -0.883}
local function sx_model(frame)
  local R, c = 13.2e-3, 4.01e-3
  local t = {mass = 175e-6, Iyy = 3.3e-9, Ixx = 1e-9, Izz = 3.3e-9, frame = frame,
    nondim = {rho = 1.225, U = 2 * math.rad(116) * 155 * 0.55 * R, S = 2 * R * c, c = c}}
  for k, v in pairs(SX) do t[k] = v end
  return fd.hover_model(t)
end
local function lon_eigs(sys)
  local A, L = sys:A(), {}
  for i = 1, 4 do L[i] = {} for j = 1, 4 do L[i][j] = A[i][j] end end
  return fd.eig(fd.matrix(L))
end

test("a z-down CFD derivative set typed as printed gives the published mode structure (numpy reference)", function()
  local sys = sx_model("z-down")
  local want = {C(-21.20132950879693, 0), C(-1.748174131807186, 0), C(9.304471545795533, 17.611220856999847),
    C(9.304471545795533, -17.611220856999847)}
  local got = lon_eigs(sys)
  for _, w in ipairs(want) do
    local _, bd = nearest((function() local t = {} for i, z in ipairs(got) do t[i] = {lambda = z} end return t end)(), w)
    T.ok(bd <= 1e-9 * w:abs(), ("eigenvalue %s: off by %g"):format(tostring(w), bd))
  end
  -- one unstable oscillation + a fast and a slow subsidence, as Sun & Xiong report for the bumblebee
  local osc, sub = 0, 0
  for _, z in ipairs(got) do
    if z.im ~= 0 then osc = osc + 1; T.ok(z.re > 0) else sub = sub + 1; T.ok(z.re < 0) end
  end
  T.eq(osc, 2); T.eq(sub, 2)
  -- non-dimensional eigenvalues: lambda+ = lambda t, t = sys.meta.nondim.t = c/U
  T.rel(sys.meta.nondim.t, 4.01e-3 / (2 * math.rad(116) * 155 * 0.55 * 13.2e-3), 1e-15)
  -- the same numbers typed as z-up (the issue's symptom): a real divergence and a stable pair
  local bad = lon_eigs(sx_model("z-up"))
  local want_bad = {C(19.474020533132872, 0), C(-11.033199671181261, 17.612040455435775)}
  for _, w in ipairs(want_bad) do
    local best = math.huge
    for _, z in ipairs(bad) do best = math.min(best, (z - w):abs()) end
    T.ok(best <= 1e-9 * w:abs(), ("z-up eigenvalue %s: off by %g"):format(tostring(w), best))
  end
end)

test("nondim: reference time t, unknown keys, SI quantities untouched", function()
  local base = {mass = 2e-6, Iyy = 3e-12, Ixx = 1e-12, Izz = 1e-12, g = 9.7, Xq = 0.5, Mq = -0.25, Xu = -1,
    L_dPhi = 1e-8}
  local nd = {rho = 1.2, U = 2, S = 3e-6, c = 1e-3, t = 1 / 200}
  base.nondim = nd
  local sys = fd.hover_model(base)
  local A, B = sys:A(), sys:B()
  local F = 0.5 * 1.2 * 2 ^ 2 * 3e-6
  T.rel(A[1][3], 0.5 * F * (1 / 200) / 2e-6, 1e-14)          -- Xq = Xq+ F t
  T.rel(A[3][3], -0.25 * F * 1e-3 * (1 / 200) / 3e-12, 1e-14) -- Mq = Mq+ F c t
  T.rel(A[1][1], -1 * F / 2 / 2e-6, 1e-14)                    -- Xu = Xu+ F / U
  T.eq(A[1][4], 9.7)                                           -- g stays SI
  T.rel(B[6][1], 1e-8 / 1e-12, 1e-14)                          -- control derivatives stay SI
  T.err("nondim: unknown field 'T', did you mean 't'?", fd.hover_model, {mass = 1, Iyy = 1, Ixx = 1, Izz = 1,
    nondim = {rho = 1, U = 1, S = 1, c = 1, T = 1}})
  T.err("nondim.t is -1, expected a positive reference time", fd.hover_model, {mass = 1, Iyy = 1, Ixx = 1, Izz = 1,
    nondim = {rho = 1, U = 1, S = 1, c = 1, t = -1}})
  -- the default g is standard gravity, the same as an insect's
  T.eq(fd.hover_model{mass = 1, Iyy = 1, Ixx = 1, Izz = 1}:A()[1][4], 9.80665)
  T.eq(fd.defaults.g, 9.80665); T.eq(fd.defaults.rho, 1.225)
  T.eq(fd.insect("drosophila").g, fd.defaults.g)
  T.err("flapdyn.defaults is read-only", function() fd.defaults.g = 9.81 end)
end)

test("builder errors name the field, value and expectation", function()
  local t = {}
  for k, v in pairs(PAPER) do t[k] = v end
  t.Lp = nil
  T.err("attitude_model: Lp is missing", fd.attitude_model, t)
  t.Lp = "x"
  T.err("attitude_model: Lp is 'x', expected a finite number", fd.attitude_model, t)
  t.Lp = -1e-12; t.Ixx = -1
  T.err("Ixx is -1, expected a positive moment of inertia", fd.attitude_model, t)
  t.Ixx = 0.1e-12
  T.err("Ixx*Izz - Ixz^2", fd.attitude_model, t)
  T.err("unknown field 'Lpp'", fd.attitude_model, {Lpp = 1})
  T.err("argument is a number", fd.attitude_model, 3)
  T.err("mass is nil, expected a positive mass", fd.hover_model, {Iyy = 1, Ixx = 1, Izz = 1})
  T.err("Lv_sign is up", fd.hover_model, {mass = 1, Iyy = 1, Ixx = 1, Izz = 1, Lv_sign = "up"})
  T.err("nondim.U is nil", fd.hover_model, {mass = 1, Iyy = 1, Ixx = 1, Izz = 1, nondim = {rho = 1}})
end)

test("sweep: C path equals the dgeev closed loop at every point (second method)", function()
  local sys = fd.attitude_model(PAPER)
  local r = sys:sweep {gains = {k2 = {-1, -1e-5, 7, "log"}, k4 = {-1e-4, -1, 5}, k6 = {values = {-0.3, -1e-3}}}, K = {k1 = -1e-5}}
  T.eq(r.npoints, 70)
  T.eq(table.concat(r.names, ","), "k2,k4,k6")
  T.eq(r.info.nblocks, 2)
  for j = 1, r.npoints, 3 do
    local p = r:point(j)
    local v = sys:feedback {k1 = -1e-5, k2 = p.k2, k4 = p.k4, k6 = p.k6}:eig(true)
    local mine = r:eigenvalues(j)
    local nrm = (sys:A() + sys:B() * fd.paper_gains {k1 = -1e-5, k2 = p.k2, k4 = p.k4, k6 = p.k6}):norm()
    local amax = -math.huge
    for k = 1, 6 do
      T.ok((mine[k] - v[k]):abs() <= 1e-10 * v[k]:abs() + 1e-13 * nrm, ("point %d eig %d"):format(j, k))
      amax = math.max(amax, v[k].re)
    end
    T.near(r.abscissa[j][1], amax, 1e-13 * nrm)
  end
  -- general (dgeev) path gives the same
  local g = sys:sweep {gains = {k2 = {-1, -1e-5, 7, "log"}}, general = true}
  local f = sys:sweep {gains = {k2 = {-1, -1e-5, 7, "log"}}, threads = 2}
  for j = 1, 7 do
    for k = 1, 6 do
      T.ok(math.abs(g.re[j][k] - f.re[j][k]) <= 1e-10 * (math.abs(g.re[j][k]) + math.abs(g.im[j][k])) + 1e-12)
    end
  end
  -- csv: header, units line (gains in rad/rad, rad/(m/s)...) and one row per point
  local csv = r:csv()
  local lines = 0
  for _ in csv:gmatch("[^\n]+") do lines = lines + 1 end
  T.eq(lines, 72)
  T.ok(csv:match("^k2,k4,k6,abscissa,re1,im1[^\n]*\n# units: k2=rad/rad k4=rad/rad k6=rad/rad abscissa=1/s re1=1/s im1=rad/s "))
  T.ok(tostring(r):find("Sweep of 70 points", 1, true))
end)

test("sweep over a model parameter direction, and custom layouts", function()
  local A = fd.matrix {{-2, 0}, {1, 0}}
  local sys = fd.ss {A = A, B = {{1}, {0}}}
  -- s^2 + 2 s + p with p = -K1_2 (c = K x): A + B K = [[-2 + k11, k12], [1, 0]]
  local r = sys:sweep {gains = {K1_2 = {values = {-0.5, -1, -2}}}}
  T.near(r.re[1][1], -1 - math.sqrt(0.5), 1e-14); T.near(r.re[1][2], -1 + math.sqrt(0.5), 1e-14)
  T.near(r.re[2][1], -1, 1e-7); T.near(r.im[3][1], 1, 1e-14)
  local r2 = sys:sweep {gains = {g = {values = {-2}}}, layout = {g = {{1, 2}}}}
  T.near(r2.im[1][1], 1, 1e-14)
  local r3 = sys:sweep {params = {p = {direction = {{0, -1}, {0, 0}}, values = {2}}}}
  T.near(r3.im[1][1], 1, 1e-14)
end)

test("sweep errors", function()
  local sys = fd.attitude_model(PAPER)
  T.err("unknown gain 'k9'", sys.sweep, sys, {gains = {k9 = {-1, 0, 3}}})
  T.err("k2 has n = 0", sys.sweep, sys, {gains = {k2 = {from = -1, to = 0, n = 0}}})
  T.err("log range", sys.sweep, sys, {gains = {k2 = {-1, 1, 3, "log"}}})
  T.err("k2 value 2 is", sys.sweep, sys, {gains = {k2 = {1, 0 / 0}}})
  T.err("expected 1 to 3", sys.sweep, sys, {gains = {k1 = {1}, k2 = {1}, k3 = {1}, k4 = {1}}})
  T.err("threads is -1", sys.sweep, sys, {gains = {k2 = {1}}, threads = -1})
  T.err("unknown field 'gain'", sys.sweep, sys, {gain = {}})
  T.err("self is a table", fd.StateSpace.sweep, {}, {gains = {}})
end)

test("transitions: the pitch pair turns oscillatory at k4 = -(C3 Mq)^2 / (4 C3 M_barPhi)", function()
  local sys = fd.attitude_model(PAPER)
  local C3 = 1 / 0.5060e-12
  local k4star = -(C3 * -3.77e-12) ^ 2 / (4 * C3 * 1.63e-8)
  local tr = sys:transitions {gain = "k4", from = -1e-6, to = -1, n = 100, log = true, K = {k2 = -1e-4, k6 = -1e-4}}
  T.eq(#tr, 1)
  T.eq(tr[1].kind, "oscillatory")
  T.rel(tr[1].value, k4star, 1e-9)
  T.near(tr[1].lambda.re, C3 * -3.77e-12 / 2, 1e-4)  -- the double root is half the trace
  T.eq(tr[1].mode, "pitch oscillation")
  -- roll and yaw: with k2 (and k6) the roll/yaw pairs merge, all stable
  local t2 = sys:transitions {gain = "k2", from = -1e-6, to = -1, n = 200, log = true, K = {k4 = -1, k6 = -1}}
  local osc = 0
  for _, t in ipairs(t2) do
    T.ok(t.kind == "oscillatory" or t.kind == "real", t.kind)
    if t.kind == "oscillatory" then osc = osc + 1 end
  end
  T.ok(osc >= 1, tostring(t2))
  T.ok(tostring(tr):find("pitch oscillation", 1, true))
  T.err("give gain", sys.transitions, sys, {from = 0, to = 1})
  T.err("direction is 1x1", sys.transitions, sys, {direction = {{1}}, from = 0, to = 1})
end)

test("transitions: none where the gain leaves the spectrum unchanged (repeated zero eigenvalues)", function()
  -- K3_3 feeds r into the pitch input: A + g B e3 e3' only adds the (q, r)
  -- entry, and q feeds nothing back into r, so the characteristic polynomial
  -- (hence the triple zero of phi, theta, psi) does not depend on g: no
  -- transition exists (xval case 555 found 54 from rounding noise)
  local sys = fd.attitude_model(PAPER)
  local tr = sys:transitions {gain = "K3_3", from = -1e-4, to = 1e-4, n = 200}
  T.eq(#tr, 0, tostring(tr))
end)

test("controllable: PBH on the attitude model and a known uncontrollable system", function()
  local sys = fd.attitude_model(PAPER)
  local ok, info = sys:controllable()
  T.eq(ok, true); T.eq(#info.uncontrollable, 0); T.eq(info.stabilisable, true)
  -- only barPhi (pitch): roll/yaw modes (-161.385, -21.822 and the two zeros) are uncontrollable
  local pitch = fd.ss {A = sys:A(), B = {{0}, {sys:B()[2][3]}, {0}, {0}, {0}, {0}}}
  local ok2, i2 = pitch:controllable()
  T.eq(ok2, false)
  T.eq(#i2.uncontrollable, 4)
  T.eq(i2.stabilisable, false)  -- zero eigenvalues of phi, psi are not asymptotically stable
  local got = {}
  for _, u in ipairs(i2.uncontrollable) do got[#got + 1] = u.lambda.re end
  table.sort(got)
  T.rel(got[1], -161.385, 1e-5); T.rel(got[2], -21.8222, 1e-5)
  -- diag(-1, -2): only the first state actuated; -2 uncontrollable but stable
  local s2 = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1}, {0}}}
  local ok3, i3 = s2:controllable()
  T.eq(ok3, false); T.eq(i3.stabilisable, true); T.eq(i3.uncontrollable[1].lambda.re, -2)
  T.eq((s2:stabilisable()), true)
  T.err("tol is 2", s2.controllable, s2, {tol = 2})
end)

test("place: attitude poles to 1e-8 relative (checked by dgeev on A + B K)", function()
  local sys = fd.attitude_model(PAPER)
  local want = {-10, -20, -30, C(-5, 3), C(-5, -3), -40}
  local K, info = sys:place(want)
  local v = flapdyn.eig(sys:A() + sys:B() * K, true)
  for _, w in ipairs(want) do
    local wz = type(w) == "number" and C(w, 0) or w
    local best = math.huge
    for _, z in ipairs(v) do best = math.min(best, (z - wz):abs()) end
    T.ok(best <= 1e-8 * wz:abs(), tostring(w))
  end
  T.ok(info.cond >= 1 and info.cond < 1e6)
  T.err("3 poles given, expected 6", sys.place, sys, {-1, -2, -3})
  T.err("no complex conjugate", sys.place, sys, {-1, -2, -3, -4, -5, C(-1, 1)})
  T.err("expected a number or complex", sys.place, sys, {-1, -2, -3, -4, -5, "x"})
end)

test("lqr: residual < 1e-9, stable, agrees with Newton-Kleinman (second method)", function()
  local sys = fd.attitude_model(PAPER)
  local Q = {1, 1, 1, 100, 100, 100}
  local R = {1e4, 1e4, 1e4}
  local K, P, poles, res = sys:lqr {Q = Q, R = R}
  T.ok(res < 1e-9, "residual " .. res)
  for _, z in ipairs(poles) do T.ok(z.re < 0) end
  -- Newton-Kleinman from a stabilising gain by pole placement
  local A, B = sys:A(), sys:B()
  local Qm, Rinv = fd.zeros(6), fd.zeros(3)
  for i = 1, 6 do Qm[i][i] = Q[i] end
  for i = 1, 3 do Rinv[i][i] = 1 / R[i] end
  local Kk = sys:place {-1, -2, -3, -4, -5, -6}
  for _ = 1, 40 do
    local Ac = A + B * Kk
    local Pk = fd.lyap(Ac, Qm + Kk:t() * fd.matrix {{R[1], 0, 0}, {0, R[2], 0}, {0, 0, R[3]}} * Kk)
    Kk = -(Rinv * B:t() * Pk)
    Pk = Pk
  end
  local Ac = A + B * Kk
  local Pnk = fd.lyap(Ac, Qm + Kk:t() * fd.matrix {{R[1], 0, 0}, {0, R[2], 0}, {0, 0, R[3]}} * Kk)
  T.ok((Pnk - P):norm() <= 1e-8 * P:norm(), "P vs Newton-Kleinman")
  T.ok((Kk - K):norm() <= 1e-7 * K:norm(), "K vs Newton-Kleinman")
  -- closed form: double integrator, Q = I, R = 1 -> K = -[1, sqrt 3]
  local di = fd.ss {A = {{0, 1}, {0, 0}}, B = {{0}, {1}}}
  local K2 = di:lqr {}
  T.near(K2[1][1], -1, 1e-13); T.near(K2[1][2], -math.sqrt(3), 1e-13)
  T.err("lqr: no stabilising Riccati solution", fd.ss {A = {{1}}, B = {{0}}}.lqr, fd.ss {A = {{1}}, B = {{0}}}, {})
  T.err("lqr_batch: item 1: no stabilising Riccati solution", fd.ss {A = {{1}}, B = {{0}}}.lqr_batch,
    fd.ss {A = {{1}}, B = {{0}}}, {Q = {{1}}, R = {{1}}})
  T.err("R is not positive definite", di.lqr, di, {R = {-1}})
  T.err("Q has 1 diagonal entries, expected 2", di.lqr, di, {Q = {1}})
  T.err("unknown field 'q'", di.lqr, di, {q = 1})
end)

-- issue 11: badly scaled Riccati problems.  References: 50-digit Newton-
-- Kleinman in mpmath (tests/ref/care_place_ref.py), K = -R^-1 B'P.
local function relres(sys, Q, R, P)
  -- ||A'P + PA - P B R^-1 B' P + Q||_F / (||Q|| + 2 ||A'P|| + ||P G P||), here in Lua
  local A, B = sys:A(), sys:B()
  local Qm, Ri = fd.zeros(sys.n), fd.zeros(sys.m)
  for i = 1, sys.n do Qm[i][i] = Q[i] end
  for i = 1, sys.m do Ri[i][i] = 1 / R[i] end
  local AP, PGP = A:t() * P, P * B * Ri * B:t() * P
  return (AP + AP:t() - PGP + Qm):norm() / (Qm:norm() + 2 * AP:norm() + PGP:norm())
end
local function Kerr(K, ref)
  local d, r, k = 0, 0, 0
  local m, n = K:size()
  for i = 1, m do for j = 1, n do k = k + 1; d = d + (K[i][j] - ref[k]) ^ 2; r = r + ref[k] ^ 2 end end
  return math.sqrt(d / r)
end
local function ones(n) local t = {} for i = 1, n do t[i] = 1 end return t end

test("lqr: pitch/forward subsystem, R = 1e-4 .. 1e12 (mpmath reference), lqr and lqr_batch", function()
  local sys = fd.ss {A = {{-5.5274, 0, 9.81}, {-3146, -7.4498, 0}, {0, 1, 0}}, B = {{0}, {1}, {0}}}
  local ref = {
    [-4] = {1.1392171891992811e+3, -1.1132175651596684e+2, -2.0255915585927525e+3},
    [0] = {7.8145157420895025e+2, -4.5751068640933229e+1, -1.3869164520549163e+3},
    [4] = {7.8135519038557565e+2, -4.5738447367176776e+1, -1.3867450189759936e+3},
    [8] = {7.8135518074448151e+2, -4.573844610480915e+1, -1.3867450018278729e+3},
    [12] = {7.813551807435174e+2, -4.5738446104682913e+1, -1.386745001826158e+3},
  }
  local Qb, Rb, es = {}, {}, {-4, 0, 4, 8, 12}
  for i, e in ipairs(es) do
    local K, P, poles, res = sys:lqr {R = {10.0 ^ e}}
    T.ok(Kerr(K, ref[e]) <= 1e-10, ("R = 1e%d: K error %.3g"):format(e, Kerr(K, ref[e])))
    T.ok(relres(sys, {1, 1, 1}, {10.0 ^ e}, P) <= 1e-13 and res <= 1e-13, "residual at R = 1e" .. e)
    for _, z in ipairs(poles) do T.ok(z.re < 0) end
    Qb[i], Rb[i] = {1, 1, 1}, {10.0 ^ e}
  end
  local b = sys:lqr_batch {Q = Qb, R = Rb, threads = 2}
  for i, e in ipairs(es) do T.ok(Kerr(b:K(i), ref[e]) <= 1e-10, "batch R = 1e" .. e) end
end)

test("lqr: drosophila and hawkmoth-sized hover models (mpmath reference), the preset's residual", function()
  -- the 8-state models as flapdyn built them (%.17g), the inputs of tests/ref/care_place_ref.py
  local dro = fd.ss {A = {
    {-5.5273659839100153, 0, 0, 9.8100000000000005, 0, 0, 0, 0}, {0, -4.1940719253235734, 0, 0, 0, 0, 0, 0},
    {-3146.0106785890994, 0, -7.4498163709746459, 0, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, -4.3097161641991626, 0, 0, -9.8100000000000005},
    {0, 0, 0, 0, 6668.518920085593, -40.567669585353599, -89.23956191744476, 0},
    {0, 0, 0, 0, 4171.6405147559644, -25.378009129097919, -142.6526818314407, 0}, {0, 0, 0, 0, 0, 1, 0, 0}},
    B = {{0, 0, 0}, {0, 0, 0}, {0, 0, 32164.972052020305}, {0, 0, 0}, {0, 0, 0},
      {65300.734142211149, 54701.522660198592, 0}, {40850.328454561786, 87442.371298947881, 0}, {0, 0, 0}}}
  local Kdro = {0, 0, 0, 0, 7.1207847887418758e-2, -9.9532341210721266e-1, 9.0553438305546888e-2, -2.0922725390010617,
    0, 0, 0, 0, 1.5763740010983018e-2, -9.0528663585014843e-2, -9.9426154330831433e-1, -1.9023569371369567e-1,
    -2.2206431163648249e-2, 0, -9.9982535388173112e-1, -1.8315183125455421, 0, 0, 0, 0}
  local hm = fd.ss {A = {
    {-3.5138730197242642, 0, 0, 9.8100000000000005, 0, 0, 0, 0}, {0, -2.3625895007492179, 0, 0, 0, 0, 0, 0},
    {-46.851640262990195, 0, -1.9786483180456531, 0, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, -2.0275166881637947, 0, 0, -9.8100000000000005},
    {0, 0, 0, 0, 90.111852807279789, -17.022875328930219, -11.079249345295533, 0},
    {0, 0, 0, 0, 18.022370561455954, -3.4045750657860436, -22.158498690591067, 0}, {0, 0, 0, 0, 0, 1, 0, 0}},
    B = {{0, 0, 0}, {0, 0, 0}, {0, 0, 1062.6792906368557}, {0, 0, 0}, {0, 0, 0},
      {3102.8814813001509, 708.45286042457042, 0}, {620.57629626003006, 1416.9057208491408, 0}, {0, 0, 0}}}
  local Khm = {0, 0, 0, 0, 3.7467507193777162e-1, -9.9537381256155855e-1, 2.1198325073272654e-2, -2.9882231019097515,
    0, 0, 0, 0, 8.6812115989834682e-3, -2.0732867054710118e-2, -9.8425893975484943e-1, -6.2760443498178449e-2,
    -1.8215423535665593e-1, 0, -1.0003359837722332, -2.3364160888402196, 0, 0, 0, 0}
  for _, c in ipairs {{dro, Kdro, "drosophila"}, {hm, Khm, "hawkmoth-sized"}} do
    local K, P = c[1]:lqr {}
    T.ok(Kerr(K, c[2]) <= 1e-10, c[3] .. (" K error %.3g"):format(Kerr(K, c[2])))
    T.ok(relres(c[1], ones(8), ones(3), P) <= 1e-13, c[3] .. " residual")
  end
  -- the presets as built now (their matrices may change with the model):
  -- the residual recomputed here, a stable closed loop
  local hawk = fd.insect("drosophila"):with {name = "hawkmoth-sized", mass = 1.6e-3, R = 50e-3, cbar = 18e-3,
    n = 25, Phi_deg = 115, l1 = 5e-3, inertia = {Ixx = 2.0e-7, Iyy = 6.0e-7, Izz = 5.0e-7, Ixz = 1.0e-7}}
  for _, sys in ipairs {fd.insect("drosophila"):hover_model(), hawk:hover_model()} do
    local K, P, poles, res = sys:lqr {}
    T.ok(relres(sys, ones(8), ones(3), P) <= 1e-9 and res <= 1e-9, "preset residual " .. res)
    for _, z in ipairs(poles) do T.ok(z.re < 0) end
  end
end)

test("lqr: the drosophila preset's hover_model():lqr{} (issue 11): residual, K vs mpmath", function()
  -- issue 11's "done when": the preset as built now, lqr{} (Q = I, R = I):
  -- relative residual <= 1e-9 and K within 1e-6 of a 50-digit solution
  -- (tests/ref/care_place_ref.py, "drosophila preset, g = 9.80665").  The
  -- reference belongs to the matrices below: if the preset's model changes,
  -- the first check fails; rerun that script on the new matrices.
  local Aref = {
    {-5.5273659839100153, 0, 0, 9.80665, 0, 0, 0, 0}, {0, -4.1940719253235734, 0, 0, 0, 0, 0, 0},
    {-3146.0106785890994, 0, -7.4498163709746459, 0, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, -4.3097161641991626, 0, 0, -9.80665},
    {0, 0, 0, 0, 6668.518920085593, -40.567669585353599, -89.23956191744476, 0},
    {0, 0, 0, 0, 4171.6405147559644, -25.378009129097919, -142.6526818314407, 0}, {0, 0, 0, 0, 0, 1, 0, 0}}
  local Bref = {{0, 0, 0}, {0, 0, 0}, {0, 0, 32164.972052020305}, {0, 0, 0}, {0, 0, 0},
    {65300.734142211149, 54701.522660198592, 0}, {40850.328454561786, 87442.371298947881, 0}, {0, 0, 0}}
  local Kref = {0, 0, 0, 0, 7.1164371467658698e-2, -9.9532340060743034e-1, 9.0553431607997297e-2, -2.0917931967631811,
    0, 0, 0, 0, 1.5759783021223327e-2, -9.0528662539340297e-2, -9.942615439173016e-1, -1.90192103214966e-1,
    -2.2172931331069792e-2, 0, -9.9982534147891545e-1, -1.8311193536026013, 0, 0, 0, 0}
  local sys = fd.insect("drosophila"):hover_model()
  local A, B, dev = sys:A(), sys:B(), 0
  for i = 1, 8 do
    for j = 1, 8 do dev = math.max(dev, math.abs(A[i][j] - Aref[i][j]) / math.max(math.abs(Aref[i][j]), 1)) end
    for j = 1, 3 do dev = math.max(dev, math.abs(B[i][j] - Bref[i][j]) / math.max(math.abs(Bref[i][j]), 1)) end
  end
  T.ok(dev <= 1e-12, ("the preset's hover model is the reference's (max relative deviation %.3g)"):format(dev))
  local K, P, poles, res = sys:lqr {}
  T.ok(res <= 1e-9 and relres(sys, ones(8), ones(3), P) <= 1e-9, "residual " .. res)
  T.ok(Kerr(K, Kref) <= 1e-6, ("K error %.3g vs the 50-digit solution"):format(Kerr(K, Kref)))
  T.ok(Kerr(K, Kref) <= 1e-10, ("K error %.3g (flapdyn reaches ~1e-15)"):format(Kerr(K, Kref)))
  for _, z in ipairs(poles) do T.ok(z.re < 0) end
end)

test("lqr: xval case 636 (km/mm position states, closed loop -1.3e10..-1.3e-6): P, K (mpmath)", function()
  -- tests/xval/gen.py case 636, lqr_batch item 2 (N = 1050, seed 1); the
  -- reference: 50-digit Newton-Kleinman, tests/ref/care_place_ref.py.
  -- The Lyapunov operator of the closed loop has condition 1e16: Newton
  -- corrections by dtrsyl in double diverged, leaving residual 3.7e-11, P
  -- 7e-6 and K 1.3e-8 off; they now come from the long double Kronecker
  -- solve.
  local sys = fd.ss {A = {
    {-19.539650690191166, 0, -874.8822874826102, 0, 0, 0}, {0, -4.421069372979353, 0, 0, 0, 0},
    {-1.303057590655009, 0, 50.51879167232178, 0, 0, 0}, {0.0006877976635426189, 0, 0, 0, 0, 0},
    {0, 687.7976635426189, 0, 0, 0, 0}, {0, 0, 0.687797663542619, 0, 0, 0}},
    B = {{1257092.6577973252, 92671649.16448916, 0}, {0, 0, 7929.6266471798535},
      {9360.58495492574, 6190386.834418377, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}
  local Q = {501.63627433611964, 260.161559867885, 0.0034221985377639124, 0.001726882080295685,
    0.0013643729221713007, 5.778354056779216}
  local R = {77.0021316256519, 0.026138770183240366, 0.9979887368855415}
  local Kref = {-1.2154135699243351e-3, 0, 8.6454785511379081e-3, -2.255128886844791e-6, 0, 2.7393697223046273e-1,
    -1.3853255424108955e+2, 0, -1.924925802042289e-4, -2.5703290046739356e-1, 0, -7.0802876115521983e-3,
    0, -1.6145410448838708e+1, 0, 0, -3.6974620557349241e-2, 0}
  local Pref = {7.8887131835155191e-8, 0, -5.9600960416584999e-7, 1.4637068339078415e-10, 0, -1.8884907957363655e-5,
    0, 2.0319919836409549e-3, 0, 0, 4.6534668665610634e-6, 0,
    -5.9600960416584999e-7, 0, 8.9224146155694175e-6, -1.1058902920646939e-9, 0, 2.827118557547974e-4,
    1.4637068339078415e-10, 0, -1.1058902920646939e-9, 1.353209730802499e+3, 0, -3.5030163953188971e-8,
    0, 4.6534668665610634e-6, 0, 0, 8.6622907487529436e-4, 0,
    -1.8884907957363655e-5, 0, 2.827118557547974e-4, -3.5030163953188971e-8, 0, 2.2035710205815331e-1}
  local K, P, _, res = sys:lqr {Q = Q, R = R}
  T.ok(res <= 1e3 * 6 * 2.220446049250313e-16, "residual " .. res)
  T.ok(Kerr(K, Kref) <= 1e-10, ("K error %.3g"):format(Kerr(K, Kref)))
  T.ok(Kerr(P, Pref) <= 1e-9, ("P error %.3g"):format(Kerr(P, Pref)))
  local b = sys:lqr_batch {Q = {Q}, R = {R}}
  T.ok(Kerr(b:K(1), Kref) <= 1e-10, ("lqr_batch K error %.3g"):format(Kerr(b:K(1), Kref)))
end)

test("lqr: xval case 354 (unstable mode 1.65e6 reached through B ~3e-5, P 1e-9..2.4e20): P, K (mpmath)", function()
  -- tests/xval/gen.py case 354 (N = 1050, seed 1); reference: the
  -- Hamiltonian's eigenvectors at 100 digits then Newton-Kleinman
  -- (care_mp_ham in tests/ref/care_place_ref.py; scipy fails on it).  The
  -- pencil's balancing cannot see P33 ~ 2 a r / b^2: the first subspace's
  -- closed loop is unstable (eigenvalue 2.4e6, residual 1) and lqr raised;
  -- the second attempt, in states scaled by that subspace's diagonal, solves it.
  local sys = fd.ss {A = {
    {-0.002958981991893037, 0, 0, 0, 0},
    {-5.872393057483718e-09, -0.017937190842731245, -10101.712877976446, -0.007022052083470524, 0},
    {0, 0.6560932554387297, 599.3112335525171, 0, 0},
    {0, 0, 0, 1634076.0796391934, 86585.74645810996}, {0, 0, 0, 367408.4968682625, -345.28486669530923}},
    B = {{-0.0007609088029587495}, {-14264.896577348489}, {-74857.71046899202}, {2.6837627245229922e-05},
      {6.731354192252737e-06}}}
  local Q = {0.08022708855472693, 0.10895056771736772, 67.8384781833416, 0.0016519920997131933, 3.4446176721652058}
  local R = {53030.70167677562}
  local Kref = {-1.1738848227393566e-9, 1.4239818525788362e-3, -4.9951192017570841e-2, -1.2188492559880945e+11,
    -6.3819069334389653e+9}
  local Pref = {1.3556535452810901e+1, -8.3392180988999223e-9, -1.3537412747977333e-7, 4.589312295182153,
    2.4029685223539851e-1,
    -8.3392180988999223e-9, 3.120811096947164e-4, -1.0728114328134834e-3, -5.5671462031844763e+6,
    -2.9149633376745041e+5,
    -1.3537412747977333e-7, -1.0728114328134834e-3, 3.5711915324085293e-2, 1.9517982728943541e+8,
    1.0219635339860556e+7,
    4.589312295182153, -5.5671462031844763e+6, 1.9517982728943541e+8, 2.3825505629746179e+20, 1.2475058652589559e+19,
    2.4029685223539851e-1, -2.9149633376745041e+5, 1.0219635339860556e+7, 1.2475058652589559e+19,
    6.5319532271016726e+17}
  local K, P, poles, res = sys:lqr {Q = Q, R = R}
  T.ok(res <= 1e3 * 5 * 2.220446049250313e-16, "residual " .. res)
  T.ok(relres(sys, Q, R, P) <= 1e-12, ("residual recomputed %.3g"):format(relres(sys, Q, R, P)))
  T.ok(Kerr(P, Pref) <= 1e-12, ("P error %.3g"):format(Kerr(P, Pref)))
  T.ok(Kerr(K, Kref) <= 1e-12, ("K error %.3g"):format(Kerr(K, Kref)))
  -- the slow states' block (entries 1e-9..14, 20 orders below P33): to 1e-6
  local Pb, Pbref = fd.zeros(3), {}
  for i = 1, 3 do for j = 1, 3 do Pb[i][j] = P[i][j]; Pbref[#Pbref + 1] = Pref[(i - 1) * 5 + j] end end
  T.ok(Kerr(Pb, Pbref) <= 1e-6, ("P(1:3, 1:3) error %.3g"):format(Kerr(Pb, Pbref)))
  -- closed loop: the unstable modes mirrored (-1.65e6, -2711, -404), the stable ones kept
  local want = {-1653313.625, -19582.83063, -2711.324473, -404.2885423, -0.002958981992}
  for k, z in ipairs(poles) do
    T.ok(math.abs(z.re - want[k]) <= 1e-6 * math.abs(want[k]) and z.im == 0, ("pole %d: %.10g"):format(k, z.re))
  end
  local b = sys:lqr_batch {Q = {Q}, R = {R}}
  T.ok(Kerr(b:K(1), Kref) <= 1e-12, ("lqr_batch K error %.3g"):format(Kerr(b:K(1), Kref)))
end)

test("lqr: a variant of xval case 354 whose first subspace has an ill-conditioned U11: P, K (mpmath)", function()
  -- case 354 with A[4][4] = 1.8e5, B[4:5] 0.83 times, other Q, R: lqr raised
  -- "U11 ... singular (reciprocal condition 1.45e-16)"; the rescaled attempt
  -- starts from that X's diagonal.  Reference: care_mp_ham (tests/ref/care_place_ref.py).
  local sys = fd.ss {A = {
    {-0.002958981991893037, 0, 0, 0, 0},
    {-5.872393057483718e-09, -0.017937190842731245, -10101.712877976446, -0.007022052083470524, 0},
    {0, 0.6560932554387297, 599.3112335525171, 0, 0},
    {0, 0, 0, 180431.4235258286, 86585.74645810996}, {0, 0, 0, 367408.4968682625, -345.28486669530923}},
    B = {{-0.0007609088029587495}, {-14264.896577348489}, {-74857.71046899202}, {2.2241155645565795e-05},
      {5.578477371613942e-06}}}
  local Q = {57.37602137027342, 4.588337735864567e-05, 7.907355589740569, 3.4428468666759554e-06, 0.3777497611557147}
  local R = {168197.9195019879}
  local Kref = {-2.0344166998885741e-5, 9.647329808988227e-6, -1.8754865267228355e-2, -2.4380081410052936e+10,
    -7.2705656917435255e+9}
  local Pref = {9.6952181380037374e+3, -9.3557763394455618e-6, -5.0613509542008629e-5, 2.8767300831073929e+5,
    8.5789110769838479e+4,
    -9.3557763394455618e-6, 4.4053263004268833e-6, -2.2916707968885574e-5, -1.3701506600541159e+5,
    -4.0860283499305886e+4,
    -5.0613509542008629e-5, -2.2916707968885574e-5, 4.237566218383809e-2, 2.6464807863550126e+8,
    7.8922674971860988e+7,
    2.8767300831073929e+5, -1.3701506600541159e+5, 2.6464807863550126e+8, 1.7237106072991985e+20,
    5.1404058063384206e+19,
    8.5789110769838479e+4, -4.0860283499305886e+4, 7.8922674971860988e+7, 5.1404058063384206e+19,
    1.5329587079144288e+19}
  local K, P, poles, res = sys:lqr {Q = Q, R = R}
  T.ok(res <= 1e3 * 5 * 2.220446049250313e-16, "residual " .. res)
  T.ok(Kerr(P, Pref) <= 1e-12, ("P error %.3g"):format(Kerr(P, Pref)))
  T.ok(Kerr(K, Kref) <= 1e-12, ("K error %.3g"):format(Kerr(K, Kref)))
  for _, z in ipairs(poles) do T.ok(z.re < 0) end
end)

test("lqr: xval case 557 (mixed units, R 1e-2..1e11): P, K and the reported residual (mpmath reference)", function()
  -- tests/xval/gen.py case 557 (N = 1050, seed 1); reference: 50-digit
  -- Newton-Kleinman, tests/ref/care_place_ref.py.  Before the fix lqr
  -- reported a residual of 3e-19 for a P 0.8 % off (its true residual 2.3e-10).
  local sys = fd.ss {A = {
    {31.45425489602447, 0, -0.060518645775407436, 0, 0, 0}, {0, -5.992289172055064, 0, 0, 0, 0},
    {-7757.81032655423, 0, -37.761679611779556, 0, 0, 0}, {424.99563663658614, 0, 0, 0, 0, 0},
    {0, 0.0004249956366365861, 0, 0, 0, 0}, {0, 0, 24.35045629075189, 0, 0, 0}},
    B = {{0.3092295107058414, 32.10191009485112, 0}, {0, 0, 298.21035799911465},
      {369.5014549417032, 13194.757644798023, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}
  local Q = {14.301785078819767, 2.0762411581960567, 110.52632565288565, 0.012778304804349631, 2.09831289976792,
    12.107017669856575}
  local R = {148516065692.9374, 0.06456922243421875, 6.292840233941325}
  local Kref = {4.9907244244468581e-6, 0, -1.2141972074753897e-8, -2.9332550467337475e-7, 0, -5.3807180662502464e-9,
    -3.1416034629258742e+4, 0, 3.5055729599144128e+1, -2.6511372393442081e-4, 0, 1.3693224635338415e+1,
    0, -5.5466010418939254e-1, 0, 0, -5.7744652529261105e-1, 0}
  local Pref = {1.2569231858334542e+6, 0, -3.057851283440457e+3, -7.386891009491437e+4, 0, -1.3550819405391575e+3,
    0, 1.170444730097356e-2, 0, 0, 1.2185286760970751e-2, 0,
    -3.057851283440457e+3, 0, 7.4393638826650207, 1.7971782237497842e+2, 0, 3.2967513035471881,
    -7.386891009491437e+4, 0, 1.7971782237497842e+2, 8.7476395171894316e+3, 0, 9.511116861237509e+1,
    0, 1.2185286760970751e-2, 0, 0, 4.9142383341538834e+3, 0,
    -1.3550819405391575e+3, 0, 3.2967513035471881, 9.511116861237509e+1, 0, 3.017522778244894}
  local K, P, poles, res = sys:lqr {Q = Q, R = R}
  T.ok(Kerr(K, Kref) <= 1e-9, ("K error %.3g"):format(Kerr(K, Kref)))
  -- P is ill-determined along the near-undetectable direction: ||dP|| <~ ||Res|| / sep
  T.ok(Kerr(P, Pref) <= 3e-5, ("P error %.3g"):format(Kerr(P, Pref)))
  -- the reported residual is the normwise one of the P returned (here at the
  -- level a double P can reach), not a tiny number hiding a wrong P
  T.ok(res > 1e-16 and res <= 1e-11, ("reported residual %.3g"):format(res))
  for _, z in ipairs(poles) do T.ok(z.re < 0) end
end)

test("lqr: cheap control R = 1e-12 on the attitude model (mpmath reference)", function()
  local sys = fd.attitude_model(PAPER)
  local Kref = {-9.9597491795728868e+5, 0, 8.9632371912451401e+4, -9.959749183254854e+6, 0, 8.9632371755648123e+5,
    -8.9632371638286159e+4, 0, -9.9597491688425841e+5, -8.9632371755648123e+5, 0, -9.959749183254854e+6,
    0, -1.0000000000791411e+6, 0, 0, -1.0e+7, 0}
  local Q, R = {1, 1, 1, 100, 100, 100}, {1e-12, 1e-12, 1e-12}
  local K, P = sys:lqr {Q = Q, R = R}
  -- the model is built from the paper's values here, the reference from its %.17g print
  T.ok(Kerr(K, Kref) <= 1e-9, ("K error %.3g"):format(Kerr(K, Kref)))
  T.ok(relres(sys, Q, R, P) <= 1e-13)
end)

test("place: a complex pair far out is no worse conditioned than scipy's YT", function()
  local sys = fd.attitude_model(PAPER)
  -- scipy.signal.place_poles(method = "YT") cond(X), tests/ref/care_place_ref.py
  for _, c in ipairs {
    {{-1, -2, -1e3, -2e3, C(-1e5, 1e4), C(-1e5, -1e4)}, 2024.13918},
    {{-10, -20, -30, C(-5, 3), C(-5, -3), -40}, 80.1124824},
    {{C(-1, 1), C(-1, -1), C(-2, 2), C(-2, -2), C(-3, 1), C(-3, -1)}, 6.12971332}} do
    local K, info = sys:place(c[1])
    T.ok(info.cond <= c[2] * (1 + 1e-8), ("cond %.9g, scipy %.9g"):format(info.cond, c[2]))
    local v = flapdyn.eig(sys:A() + sys:B() * K, true)
    for _, w in ipairs(c[1]) do
      local wz = type(w) == "number" and C(w, 0) or w
      local best = math.huge
      for _, z in ipairs(v) do best = math.min(best, (z - wz):abs()) end
      T.ok(best <= 1e-8 * wz:abs(), tostring(w))
    end
  end
end)

test("place: a graded system whose eigenvector gain misses the poles (xval seed 3 case 65)", function()
  -- ||A|| = 4.1e7, singular values of B 5.9e5 .. 1.3, poles O(1).  The gain
  -- from the YT eigenvectors places them only to 1.2e-6 relative (the
  -- rounding of X Lambda X^-1 on the graded entries); Newton steps on the
  -- poles must bring that under 1e-8 without losing YT's conditioning.
  -- References: the requested poles (checked here by dgeev on A + B K) and
  -- scipy 1.10 place_poles(YT) on the same A, B: cond(X) 4.515e7 (placing to
  -- 2.4e-9).  Before the Newton steps flapdyn refused ("differ ... by 1.19e-06").
  local A = fd.matrix({
    {-0.010456276725122393, 2.9055636889161804, -0.35365400403494029, -1.2831258466240356, 265.28032437481124, 538.62508972121304, 25906.53177306816, -0.00015619217791635329, 2143.7970386716829, 0.00095559464676682807},
    {0.1622879104584927, 0.36334007853020833, 1.2858271807623802, 0.29092824428279601, 969.45330787863577, 93.540630613524556, -792.90624724666009, 0.00026038163222868549, 550.01160946578182, -0.0014050629165491648},
    {0.10494859749129355, 0.86317503362769554, -1.8176270099100755, -0.094368848404468061, -3585.7608977802092, 27.350854045768742, 3861.5476789598015, 0.00038894057125993004, -3.6912952007946704, 0.00095604954697788361},
    {-0.16189665695675126, 3.1487933586609156, -2.2924260978721338, 0.36161256417507681, 6654.5234387106393, 209.92824853265972, -6850.589353649194, 0.00040567142268318053, 3178.3815837177831, -0.0013644368328570187},
    {0.00010544828089289112, -0.00019992397235572959, -0.00015568040476133729, 4.3409015841618955e-05, 0.72480692166474747, 0.021457268751794201, -0.19814489196128349, 4.3220307521275035e-08, 0.30354473743287597, -1.149994331608488e-07},
    {-0.00061423583837554561, 0.0052904343451819569, 0.0058656971863045382, -0.0018943314645961981, 17.924716631025927, -1.5068901103020584, -51.663474848714024, -3.3972715138109661e-07, 8.3191861696429097, -3.2754540322874778e-06},
    {3.8310692500521137e-05, -0.00032435753875127878, 0.000364422560131815, -1.8986288372844668e-05, 0.27238077705496444, -0.031966905019385095, -1.3616071052708933, -2.0053521577971017e-08, 0.28698715229729582, -4.9772871238900197e-08},
    {-468.44018578413716, -3458.6736605628321, -1094.4711809457115, -149.99195020420103, 20748486.896310739, 154181.27245456187, -34701299.339792445, -1.765625158608858, 2054061.3969814235, -1.0071104123653776},
    {-0.00049376537224224469, -0.0016221930094315474, -0.0016637149968443646, -1.9180254389183383e-05, -3.3422815039518636, 0.0039237296960091895, 4.9506413155872115, -5.5512275445371101e-08, 0.21638006861939243, -1.0251042955290383e-06},
    {241.67939229430934, 665.03677687836853, -641.40811498134758, 101.72096735805452, 2140009.3897446617, -152800.02034269829, -4906740.9332237998, 0.098471832238400572, -1633307.3650995237, 0.62970795325711959}})
  local B = fd.matrix({
    {-0.49531424119311562, -250.82189157593598, -5.186751822431142},
    {-0.016774315974548624, -10.334620703564742, -12.581120229490551},
    {-0.061331504333774066, 76.02183661618308, -2.978275084520563},
    {-0.39319938315924624, 355.47756499304512, -2.8321161076566548},
    {3.3690411652332336e-05, 0.021453342848806001, -0.0017223594215623143},
    {1.7923154144659869e-06, -0.55125313586824942, 0.031726301942839076},
    {1.6127794223478227e-05, 0.030323318086086435, 0.00045057645250559181},
    {533.21218848651006, -587266.84021312871, 21589.681846724561},
    {-0.00026221249708628381, 0.14661527842093378, -0.016690542467710508},
    {-314.86200306996284, -10754.892804057374, -3961.4747505905457}})
  local want = {-8.4037452962798174, C(-1.6584403869546807, 0.33450295850282158), C(-1.6584403869546807, -0.33450295850282158), C(-0.95207838874796025, 1.2040055469326578), C(-0.95207838874796025, -1.2040055469326578), -0.49025007758611572, -0.91855009709207769, -1.8697096615098578, C(-2.3357582436845323, 1.8638352378012135), C(-2.3357582436845323, -1.8638352378012135)}
  local sys = fd.ss {A = A, B = B}
  local K, info = sys:place(want)
  local v = flapdyn.eig(A + B * K, true)
  for _, w in ipairs(want) do
    local wz = type(w) == "number" and C(w, 0) or w
    local best = math.huge
    for _, z in ipairs(v) do best = math.min(best, (z - wz):abs()) end
    T.ok(best <= 1e-8 * wz:abs(), ("pole %s placed to %.3g"):format(tostring(w), best / wz:abs()))
  end
  T.ok(info.cond <= 2 * 4.515e7, ("cond %.4g, scipy's YT 4.515e7"):format(info.cond))
end)

test("lqr_batch: threaded items equal sys:lqr, and satisfy the Riccati equation (residual in Lua)", function()
  local sys = fd.attitude_model(PAPER)
  local Q, R = {}, {}
  math.randomseed(5)
  for i = 1, 40 do
    Q[i], R[i] = {}, {}
    for j = 1, 6 do Q[i][j] = 10 ^ (4 * math.random() - 2) end
    for j = 1, 3 do R[i][j] = 10 ^ (4 * math.random() - 2) end
  end
  local res = sys:lqr_batch {Q = Q, R = R, threads = 2}
  T.eq(res.count, 40)
  local A, B = sys:A(), sys:B()
  for i = 1, 40, 7 do
    local K, P = sys:lqr {Q = Q[i], R = R[i]}
    T.ok((res:K(i) - K):norm() <= 1e-12 * K:norm(), "item " .. i)
    T.ok(res.residual[i][1] < 1e-9)
    -- Riccati residual recomputed here: A'P + PA - P B R^-1 B' P + Q
    local Qm, Ri = fd.zeros(6), fd.zeros(3)
    for j = 1, 6 do Qm[j][j] = Q[i][j] end
    for j = 1, 3 do Ri[j][j] = 1 / R[i][j] end
    local Res = A:t() * P + P * A - P * B * Ri * B:t() * P + Qm
    T.ok(Res:norm() <= 1e-9 * Qm:norm(), "residual item " .. i)
  end
  T.err("Q has 5 columns, expected 6", sys.lqr_batch, sys, {Q = {{1, 1, 1, 1, 1}}, R = {{1, 1, 1}}})
  T.err("item 2:", sys.lqr_batch, sys, {Q = {{1, 1, 1, 1, 1, 1}, {1, 1, 1, 1, 1, 1}}, R = {{1, 1, 1}, {1, -1, 1}}})
  T.err("k is 41", res.K, res, 41)
  -- res:P(i) is the P that sys:lqr returns for the same weights, and the
  -- one K belongs to: K = -R^-1 B'P
  for i = 3, 40, 9 do
    local K, P = sys:lqr {Q = Q[i], R = R[i]}
    T.ok((res:P(i) - P):norm() <= 1e-12 * P:norm(), "P of item " .. i)
    local Ri = fd.zeros(3)
    for j = 1, 3 do Ri[j][j] = 1 / R[i][j] end
    T.ok((-(Ri * B:t() * res:P(i)) - res:K(i)):norm() <= 1e-12 * K:norm(), "K = -R^-1 B'P, item " .. i)
  end
  T.err("k is 0", res.P, res, 0)
end)

test("lqr: diagonals as any Lua sequence of numbers, JSON-decoded ones included (closed form)", function()
  -- double integrator, Q = diag(4, 1), R = 1: K = -[2, sqrt 5], P11 = 2 sqrt 5
  local di = fd.ss {A = {{0, 1}, {0, 0}}, B = {{0}, {1}}}
  local w = fd.json_decode('{"Q": [4, 1], "R": [1]}')
  T.ok(getmetatable(w.Q) ~= nil, "decoded arrays carry a metatable")
  for _, spec in ipairs {{Q = w.Q, R = w.R}, {Q = setmetatable({4, 1}, {}), R = {1}}, {Q = {4, 1}, R = w.R}} do
    local K, P = di:lqr(spec)
    T.near(K[1][1], -2, 1e-13); T.near(K[1][2], -math.sqrt(5), 1e-13)
    T.near(P[1][1], 2 * math.sqrt(5), 1e-13)
  end
  T.err("lqr: Q has 3 diagonal entries, expected 2", di.lqr, di, {Q = fd.json_decode("[4, 1, 2]")})
  T.err("lqr: Q[2] is", di.lqr, di, {Q = fd.json_decode('[4, "x"]')})
end)

test("lqr with a cross weight N: scalar closed forms, scipy solve_continuous_are(s = N), Octave lqr(A, B, Q, R, N)", function()
  -- scalar 2aP - (bP + n)^2 / r + q = 0, a = b = q = r = 1, n = 0.5:
  -- P^2 - P - 3/4 = 0, P = 3/2, K = -(P + n) / r = -2, closed loop -1
  local s1 = fd.ss {A = {{1}}, B = {{1}}}
  local K, P, poles, res = s1:lqr {Q = {{1}}, R = {{1}}, N = {{0.5}}}
  T.rel(P[1][1], 1.5, 1e-15); T.rel(K[1][1], -2, 1e-15); T.rel(poles[1].re, -1, 1e-15)
  T.ok(res <= 1e-15, "residual " .. res)
  -- [Q N; N' R] singular (q = n^2 / r: Q - N R^-1 N' = 0) is accepted: then
  -- 2 (a - n) P - P^2 = 0, stabilising P = 2 (a - n) = 1, K = -(P + n) = -1.5
  K, P, poles = s1:lqr {Q = {0.25}, R = {1}, N = {{0.5}}}
  T.rel(P[1][1], 1, 1e-15); T.rel(K[1][1], -1.5, 1e-15); T.rel(poles[1].re, -0.5, 1e-15)
  -- the same for a matrix N with Q = N N' (rounded): A - B N' is stable, so
  -- P = 0 and K = -N'
  local Nn = fd.matrix {{1 / 3}, {2 / 3}}
  local di = fd.ss {A = {{0, 1}, {0, 0}}, B = {{0}, {1}}}
  K, P = di:lqr {Q = Nn * Nn:t(), R = {1}, N = Nn}
  T.ok(P:norm() <= 1e-15, "P = 0: " .. P:norm())
  T.near(K[1][1], -1 / 3, 1e-15); T.near(K[1][2], -2 / 3, 1e-15)
  -- 2 states, unstable A; scipy 1.10 solve_continuous_are(A, B, Q, R, s = N),
  -- K = -R^-1 (B'P + N'); Octave control 3.4 lqr(A, B, Q, R, N) agrees to 1e-15
  local s2 = fd.ss {A = {{0, 1}, {2, -1}}, B = {{0}, {1}}}
  local N = {{0.3}, {-0.4}}
  K, P, poles, res = s2:lqr {Q = {{2, 0.5}, {0.5, 1}}, R = {{0.5}}, N = N}
  local Pr = {{2.9363836552432505, 1.8832159566199267}, {1.8832159566199267, 1.394394846290608}}
  for i = 1, 2 do for j = 1, 2 do T.rel(P[i][j], Pr[i][j], 1e-14) end end
  T.rel(K[1][1], -4.366431913239853, 1e-14); T.rel(K[1][2], -1.9887896925812159, 1e-14)
  T.ok(res <= 1e-15, "residual " .. res)
  for k = 1, #poles do T.ok(poles[k].re < 0, "stable") end
  -- the residual of the equation with N, recomputed in Lua
  local A, B, Nm = s2:A(), s2:B(), fd.matrix(N)
  local Res = A:t() * P + P * A - (P * B + Nm) * (1 / 0.5) * (B:t() * P + Nm:t()) + fd.matrix {{2, 0.5}, {0.5, 1}}
  T.ok(Res:norm() <= 1e-14 * P:norm(), "CARE residual with N " .. Res:norm())
  -- N = 0 is the problem without N
  local K0 = s2:lqr {Q = {{2, 0.5}, {0.5, 1}}, R = {{0.5}}}
  local Kz = s2:lqr {Q = {{2, 0.5}, {0.5, 1}}, R = {{0.5}}, N = {{0}, {0}}}
  T.ok((K0 - Kz):norm() <= 1e-14 * K0:norm(), "N = 0")
end)

test("lqr_batch with N: items vs scipy solve_continuous_are(s = N), sys:lqr{N =}, 1 and 2 threads", function()
  local s2 = fd.ss {A = {{0, 1}, {2, -1}}, B = {{0}, {1}}}
  local Q, R, N = {{2, 1}, {1, 1}, {3, 2}}, {{0.5}, {1}, {2}}, {{0.3, -0.4}, {0, 0}, {1, 0.5}}
  local r1 = s2:lqr_batch {Q = Q, R = R, N = N, threads = 1}
  local r2 = s2:lqr_batch {Q = Q, R = R, N = N, threads = 2}
  -- item 3: scipy 1.10 solve_continuous_are(A, B, diag(3, 2), 2, s = [1; 0.5])
  local K3, P3 = r1:K(3), r1:P(3)
  T.rel(K3[1][1], -3.870828693386973, 1e-14); T.rel(K3[1][2], -2.0400094385994834, 1e-14)
  T.rel(P3[1][1], 15.37467377179827, 1e-14); T.rel(P3[1][2], 6.741657386773946, 1e-14)
  T.rel(P3[2][2], 3.5800188771989667, 1e-14)
  for k = 1, 3 do
    T.ok((r1:K(k) - r2:K(k)):norm() == 0, "1 and 2 threads agree, item " .. k)
    local Kk, Pk = s2:lqr {Q = Q[k], R = R[k], N = {{N[k][1]}, {N[k][2]}}}
    T.ok((Kk - r1:K(k)):norm() == 0 and (Pk - r1:P(k)):norm() == 0, "item = sys:lqr, item " .. k)
    -- the residual of the equation with N, here in Lua
    local P, Nm, B, A = r1:P(k), fd.matrix {{N[k][1]}, {N[k][2]}}, s2:B(), s2:A()
    local Qm = fd.matrix {{Q[k][1], 0}, {0, Q[k][2]}}
    local Res = A:t() * P + P * A - (P * B + Nm) * (1 / R[k][1]) * (B:t() * P + Nm:t()) + Qm
    T.ok(Res:norm() <= 1e-14 * P:norm(), "residual with N, item " .. k)
    T.ok(r1.residual[k][1] <= 1e-15, "reported residual, item " .. k)
  end
  T.err("lqr_batch: N is 1x1, expected a 3x2 matrix (a row per item", s2.lqr_batch, s2, {Q = Q, R = R, N = {{1}}})
  T.err("lqr_batch: item 2: N is too large for Q and R", s2.lqr_batch, s2,
    {Q = Q, R = R, N = {{0.3, -0.4}, {5, 5}, {0, 0}}})
end)

test("lqr with N: bad N named (shape, [Q N; N' R] indefinite, R singular)", function()
  local s2 = fd.ss {A = {{0, 1}, {2, -1}}, B = {{0}, {1}}}
  T.err("lqr: N is 1x2, expected a 2x1 matrix (states x inputs", s2.lqr, s2, {N = {{1, 2}}})
  T.err("lqr: N is 'x', expected a 2x1 matrix", s2.lqr, s2, {N = "x"})
  -- q r - n^2 < 0: Q - N R^-1 N' = 1 - 1.5^2 = -1.25
  local s1 = fd.ss {A = {{1}}, B = {{1}}}
  local msg = T.err("lqr: N is too large for Q and R: Q - N R^-1 N' has the eigenvalue -1.25", s1.lqr, s1,
    {Q = {1}, R = {1}, N = {{1.5}}})
  T.ok(msg:find("expected [Q N; N' R] positive semidefinite", 1, true), msg)
  T.err("lqr: R is not positive definite", s1.lqr, s1, {Q = {1}, R = {{0}}, N = {{0.5}}})
  T.err("lqr: N[2][1] is", s2.lqr, s2, {N = {{1}, {0 / 0}}})
end)

test("export: csv, octave, numpy, json carry the exact matrices", function()
  local sys = fd.attitude_model(PAPER)
  local A, B = sys:A(), sys:B()
  local csv = sys:export {format = "csv"}
  local row = 0
  for line in csv:gmatch("[^\n]+") do
    if row > 0 then
      local cells = {}
      for c in line:gmatch("[^,]+") do cells[#cells + 1] = c end
      T.eq(cells[1], '"' .. sys.states[row] .. '"')   -- strings quoted
      for j = 1, 6 do T.eq(tonumber(cells[1 + j]), A[row][j]) end
      for j = 1, 3 do T.eq(tonumber(cells[7 + j]), B[row][j]) end
    end
    row = row + 1
  end
  T.eq(row, 7)
  local np = sys:export {format = "numpy"}
  local r = 0
  for line in np:gmatch("[^\n]+") do
    if not line:match("^#") then
      r = r + 1
      local j = 0
      for c in line:gmatch("%S+") do j = j + 1; T.eq(tonumber(c), j <= 6 and A[r][j] or B[r][j - 6]) end
      T.eq(j, 9)
    end
  end
  T.eq(r, 6)
  local oct = sys:export {format = "octave"}
  T.ok(oct:find("A = [", 1, true) and oct:find("states = {'p', 'q'", 1, true))
  T.ok(sys:export {format = "json"}:find('"states": ["p", "q"', 1, true))
  local f = os.tmpname()
  sys:export {format = "octave", file = f}
  local h = io.open(f); local txt = h:read("a"); h:close(); os.remove(f)
  T.eq(txt, oct)
  T.err("format is xls, expected 'csv'", sys.export, sys, {format = "xls"})
end)

test("every public control function is documented", function()
  for _, name in ipairs {"attitude_model", "hover_model", "lyap"} do
    T.ok(fd._docs[fd[name]], name)
  end
  for _, name in ipairs {"export", "sweep", "transitions", "controllable", "stabilisable", "place", "lqr", "lqr_batch", "direction"} do
    T.ok(fd._docs[fd.StateSpace[name]], name)
  end
  for _, name in ipairs {"point", "eigenvalues", "csv", "plot"} do T.ok(fd._docs[fd.Sweep[name]], name) end
end)
