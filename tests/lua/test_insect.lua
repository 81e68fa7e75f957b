-- tests/lua/test_insect.lua: the insect model (issue 3).
-- Every expected number comes from the paper's tables, the spec's independent
-- values (the project's model specification, numpy/scipy), or a closed form computed
-- here in plain Lua -- never from flapdyn's earlier output.
local fd = flapdyn
local pi = math.pi
local rad = fd.rad

local function drosophila() return fd.insect("drosophila") end

-- plain-Lua Bessel J_k by its power series (independent of flapdyn)
local function besselj(k, x)
  local s, term = 0, (x / 2) ^ k
  for j = 1, k do term = term / j end
  for m = 0, 40 do
    s = s + term
    term = -term * (x / 2) ^ 2 / ((m + 1) * (m + 1 + k))
  end
  return s
end

------------------------------------------------------------------ stroke factors
test("stroke factors match the spec's table (Phi 130, Psi_a 60, DLS99)", function()
  local G = drosophila():derivatives().G
  local spec = {G_Lp = 3.62779260, G_Mq = 1.81111783, G_Nr = 6.37840857, G_L = 27.54511518,
    G_M = 32.51305144, G_Xu = 3.58396911, G_Yv = 2.79443946, G_Zw = 5.43891043}
  for k, v in pairs(spec) do T.rel(G[k], v, 2e-9, k) end
  local G2 = fd.stroke_factors{Phi_deg = 130, Psi_a_deg = 60}
  for k, v in pairs(spec) do T.rel(G2[k], v, 2e-9, k) end
  T.ok(G2.abserr < 1e-8, "abserr " .. G2.abserr)
end)

test("stroke factors: closed forms with constant and linear coefficients", function()
  -- CD = 1 and CL = alpha (|dCL/da| = 1): the kinematic weights
  local al, cl, cd, cl1 = {}, {}, {}, {}
  for i = 0, 18 do al[#al + 1] = 5 * i; cl[#cl + 1] = rad(5 * i); cd[#cd + 1] = 1; cl1[#cl1 + 1] = 1 end
  for _, Phid in ipairs {60, 90, 130, 170} do
    local Phi = rad(Phid)
    local G = fd.stroke_factors{Phi_deg = Phid, Psi_a_deg = 60, aero = {alpha_deg = al, CL = cl, CD = cd}}
    local c2 = 2 * (1 + math.sin(Phi) / Phi)     -- <cos^2 phi |w|>
    local s2 = 2 * (1 - math.sin(Phi) / Phi)     -- <sin^2 phi |w|>
    T.rel(G.G_Xu, c2, 1e-9, "G_Xu " .. Phid); T.rel(G.G_Lp, c2, 1e-9, "G_Lp " .. Phid)
    T.rel(G.G_Yv, s2, 1e-9, "G_Yv " .. Phid); T.rel(G.G_Mq, s2, 1e-9, "G_Mq " .. Phid)
    T.rel(G.G_Nr, 4, 1e-9, "<|w|> = 4"); T.rel(G.G_Zw, 4, 1e-9, "<|w|> = 4")
    local H = fd.stroke_factors{Phi_deg = Phid, Psi_a_deg = 60, aero = {alpha_deg = al, CL = cl1, CD = cd}}
    T.rel(H.G_M, 2 * pi ^ 2, 1e-9, "<w^2> = 2 pi^2")
    T.rel(H.G_L, 2 * pi ^ 2 * (besselj(0, Phi / 2) + besselj(2, Phi / 2)), 1e-9, "<w^2 cos phi>")
  end
  -- spec: J0 + J2 at Phi/2 = 65 deg is 0.847523
  T.near(besselj(0, rad(65)) + besselj(2, rad(65)), 0.847523, 1e-6)
end)

test("morphology-free ratios: variants A and B of spec section 5", function()
  -- paper ratios R1 = Lp/Mq, R2 = L_dPhi/M_barPhi, R3 = Nr/Lp, R4 = M_barPhi/|Nr| and the
  -- spec's deviations of variant A (Psi_a 60) and B (Psi_a 30, as printed)
  local paper = {2.0027, 0.7485, 3.5166, 613.94}
  local dev = {A = {60, {0.0002, -0.0022, 0.0000, -0.0016}}, B = {30, {-0.217, 0.025, 0.146, -0.512}}}
  for v, t in pairs(dev) do
    local d = drosophila():with{Psi_a_deg = t[1]}:derivatives()
    local R = {d.Lp / d.Mq, d.L_dPhi / d.M_barPhi, d.Nr / d.Lp, d.M_barPhi / math.abs(d.Nr)}
    for i = 1, 4 do
      T.near(R[i] / paper[i] - 1, t[2][i], 6e-4, ("variant %s R%d"):format(v, i))
    end
  end
  -- R1 = 2.0031 from the |CL'| weights, not the constant-coefficient (Phi + sin Phi)/(Phi - sin Phi)
  local d = drosophila():derivatives()
  T.near(d.Lp / d.Mq, 2.0031, 1e-4)
  local Phi = rad(130)
  T.ok(math.abs(d.Lp / d.Mq - (Phi + math.sin(Phi)) / (Phi - math.sin(Phi))) > 0.01)
end)

test("aero curves as functions are tabulated and give the same factors", function()
  local G = fd.stroke_factors{Phi_deg = 130, Psi_a_deg = 60, aero = {
    CL = function(a) return 0.225 + 1.58 * math.sin(rad(2.13 * fd.deg(a) - 7.2)) end,
    CD = function(a) return 1.92 - 1.55 * math.cos(rad(2.04 * fd.deg(a) - 9.82)) end}}
  -- cubic spline on a 0.5 deg grid: the spec's values to ~1e-5
  T.rel(G.G_Nr, 6.37840857, 1e-5); T.rel(G.G_M, 32.51305144, 1e-5); T.rel(G.G_Lp, 3.62779260, 1e-4)
end)

test("DLS99 coefficients at 45 deg (closed form)", function()
  local cl, cd, dcl = fd.aero(rad(45))
  T.near(cl, 0.225 + 1.58 * math.sin(rad(2.13 * 45 - 7.2)), 1e-14)
  T.near(cd, 1.92 - 1.55 * math.cos(rad(2.04 * 45 - 9.82)), 1e-14)
  T.near(dcl, 1.58 * 2.13 * math.cos(rad(2.13 * 45 - 7.2)), 1e-13)
  -- slope changes sign at alpha = 45.6 deg (spec section 3)
  local _, _, d1 = fd.aero(rad(45.5)); local _, _, d2 = fd.aero(rad(45.7))
  T.ok(d1 > 0 and d2 < 0)
end)

------------------------------------------------------------------ Tables 3-4
test("drosophila reproduces Tables 3 and 4 within 0.5 %", function()
  local d = drosophila():derivatives()
  T.rel(d.Lp, -7.55e-12, 0.005); T.rel(d.Mq, -3.77e-12, 0.005); T.rel(d.Nr, -26.55e-12, 0.005)
  T.rel(d.L_dPhi, 1.22e-8, 0.005); T.rel(d.M_barPhi, 1.63e-8, 0.005); T.rel(d.N_dTheta, 1.63e-8, 0.005)
  -- the spec's model values (section 5, K = 8.653576e-15; ours 8.65412e-15 from the nominal set)
  local s = d.K / 8.653576e-15
  T.rel(d.Lp, -7.5503e-12 * s, 1e-4); T.rel(d.Mq, -3.7694e-12 * s, 1e-4)
  T.rel(d.L_dPhi, 1.2154e-8 * s, 1e-4); T.rel(d.M_barPhi, 1.6274e-8 * s, 1e-4)
  -- translational derivatives, spec section 8 (K1 = 3.078e-9 kg)
  T.rel(d.K1, 3.078e-9, 1e-4)
  T.rel(d.Xu, -5.3063e-6, 1e-4); T.rel(d.Yv, -4.1373e-6, 1e-4); T.rel(d.Zw, -4.0263e-6, 1e-4)
  T.rel(d.Mu, -1.592e-9, 1e-3); T.rel(d.Lv, 1.241e-9, 1e-3)
  -- hover: mean lift 0.973 x weight (spec section 5, computed there with g = 9.81,
  -- so that g is passed explicitly; the default is flapdyn.defaults.g = 9.80665)
  T.near(drosophila():with{g = 9.81}:hover().ratio, 0.973, 5e-4)
  T.rel(drosophila():hover().ratio, drosophila():with{g = 9.81}:hover().ratio * 9.81 / 9.80665, 1e-12)
end)

test("paper preset returns Eq. 1 and Tables 3-4 exactly", function()
  local p = fd.insect("paper")
  local d = p:derivatives()
  T.eq(d.Lp, -7.55e-12); T.eq(d.Mq, -3.77e-12); T.eq(d.Nr, -26.55e-12)
  T.eq(d.L_dPhi, 1.22e-8); T.eq(d.M_barPhi, 1.63e-8); T.eq(d.N_dTheta, 1.63e-8)
  T.eq(d.Xu, -5.3063e-6); T.eq(d.Lv, 1.241e-9)
  T.eq(d.source.Lp, "paper Table 3"); T.eq(d.source.Xu, "spec 8 nominal set")
  local I = p:inertia()
  T.eq(I[1][1], 0.3058e-12); T.eq(I[2][2], 0.5060e-12); T.eq(I[3][3], 0.3058e-12)
  T.eq(I[1][3], -0.1913e-12); T.eq(I[3][1], -0.1913e-12); T.eq(I[1][2], 0); T.eq(I[2][3], 0)
  local mp = p:mass_properties()
  T.rel(mp.C1, 3.360978e12, 1e-6); T.rel(mp.C2, 5.372646e12, 1e-6)
  T.rel(mp.C3, 1.976285e12, 1e-6); T.rel(mp.C4, 5.372646e12, 1e-6)
  T.eq(p.mass, 0.96e-6); T.eq(p.l1, 0.3e-3)
  -- given = false: computed from the morphology
  local q = p:with{given = false}
  T.ok(q:derivatives().Lp ~= -7.55e-12 and q:derivatives().source == nil)
  local s = tostring(d)
  T.ok(s:find("N m s", 1, true) and s:find("paper Table 3", 1, true) and s:find("G_Lp", 1, true))
end)

------------------------------------------------------------------ mass properties
test("Eq. 1 principal axes: I_long 0.1145, I_perp 0.4971 at 45 deg (spec section 2)", function()
  local I = fd.insect("paper"):inertia()
  local vals, vecs = fd.eig(I)
  local ev = {}
  for k = 1, 3 do ev[k] = vals[k].re end
  table.sort(ev)
  T.rel(ev[1], 0.1145e-12, 1e-9); T.rel(ev[2], 0.4971e-12, 1e-9); T.rel(ev[3], 0.5060e-12, 1e-9)
  for k = 1, 3 do
    if math.abs(vals[k].re - 0.1145e-12) < 1e-16 then
      local x, z = vecs[k][1].re, vecs[k][3].re
      T.near(math.abs(math.deg(math.atan(z, x))) % 180, 45, 1e-9, "long axis at 45 deg")
    end
  end
end)

-- second method: inertia tensor of the rotated ellipsoids summed directly
local function tensor(parts, chi)
  local c, s = math.cos(chi), math.sin(chi)
  local m, mx, mz = 0, 0, 0
  for _, p in ipairs(parts) do m = m + p.m; mx = mx + p.m * p.s * c; mz = mz + p.m * p.s * s end
  local gx, gz = mx / m, mz / m
  local T_ = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}
  for _, p in ipairs(parts) do
    -- principal inertia in the ellipsoid frame (long axis e1 = (c, 0, s), e2 = y, e3 = (-s, 0, c))
    local J = {p.m * (p.b ^ 2 + p.c ^ 2) / 5, p.m * (p.a ^ 2 + p.c ^ 2) / 5, p.m * (p.a ^ 2 + p.b ^ 2) / 5}
    local E = {{c, 0, s}, {0, 1, 0}, {-s, 0, c}}
    local r = {p.s * c - gx, 0, p.s * s - gz}
    local r2 = r[1] ^ 2 + r[2] ^ 2 + r[3] ^ 2
    for i = 1, 3 do
      for j = 1, 3 do
        local v = 0
        for k = 1, 3 do v = v + J[k] * E[k][i] * E[k][j] end
        T_[i][j] = T_[i][j] + v + p.m * ((i == j and r2 or 0) - r[i] * r[j])
      end
    end
  end
  return T_, m
end

test("ellipsoid body: mass, CG and inertia against a direct tensor sum", function()
  local parts = {
    {m = 0.1e-6, a = 0.25e-3, b = 0.2e-3, c = 0.22e-3, s = 0.9e-3},
    {m = 0.5e-6, a = 0.5e-3, b = 0.3e-3, c = 0.35e-3, s = 0.2e-3},
    {m = 0.4e-6, a = 0.6e-3, b = 0.25e-3, c = 0.28e-3, s = -0.6e-3}}
  for _, chid in ipairs {0, 30, 45, 60} do
    local body = {}
    for i, p in ipairs(parts) do body[i] = {mass = p.m, a = p.a, b = p.b, c = p.c, s = p.s} end
    local ins = fd.insect("drosophila"):with{body = body, chi0_deg = chid, mass = false, inertia = false}
    local Tt, m = tensor(parts, rad(chid))
    local mp = ins:mass_properties()
    T.rel(mp.mass, m, 1e-14)
    local sbar = (0.1 * 0.9 + 0.5 * 0.2 - 0.4 * 0.6) / 1.0 * 1e-3
    T.rel(mp.s_cg, sbar, 1e-12)
    T.rel(mp.Ixx, Tt[1][1], 1e-12); T.rel(mp.Iyy, Tt[2][2], 1e-12); T.rel(mp.Izz, Tt[3][3], 1e-12)
    T.near(-mp.Ixz, Tt[1][3], 1e-12 * Tt[2][2], "Ixz = -T_xz")
    local I = ins:inertia()
    T.near(I[1][3], Tt[1][3], 1e-12 * Tt[2][2])
  end
end)

test("ellipsoid body: hand-computed sphere and dumbbell", function()
  -- one sphere: 2/5 m a^2 about every axis, no product of inertia
  local m, a = 1e-6, 0.4e-3
  local ins = drosophila():with{body = {{mass = m, a = a, b = a, c = a}}, chi0_deg = 30, mass = false, inertia = false}
  T.rel(ins.Ixx, 0.4 * m * a * a, 1e-14); T.rel(ins.Iyy, 0.4 * m * a * a, 1e-14)
  T.near(ins.Ixz, 0, 1e-30)
  -- density form: rho 4/3 pi a b c
  local ins2 = drosophila():with{body = {{density = 1000, a = a, b = a, c = a}}, chi0_deg = 0, mass = false, inertia = false}
  T.rel(ins2.mass, 1000 * 4 / 3 * pi * a ^ 3, 1e-14)
  -- dumbbell of two point-like spheres at +-d, chi0 = 45: Ixx = Izz, Ixz = (I_vert - I_long)/2
  local d = 1e-3
  local db = drosophila():with{body = {{mass = m, a = a, b = a, c = a, s = d}, {mass = m, a = a, b = a, c = a, s = -d}},
    chi0_deg = 45, mass = false, inertia = false}
  local Il, Iv = 2 * 0.4 * m * a * a, 2 * (0.4 * m * a * a + m * d * d)
  T.rel(db.Ixx, (Il + Iv) / 2, 1e-13); T.rel(db.Izz, (Il + Iv) / 2, 1e-13)
  T.rel(db.Ixz, (Iv - Il) / 2, 1e-13); T.rel(db.Iyy, Iv, 1e-13)
end)

------------------------------------------------------------------ blade elements
test("blade elements: stroke-mean lift equals 1/4 rho R^3 cbar r2^2 Phi^2 n^2 G_M", function()
  local ins = drosophila()
  local l = ins:loads()
  local G = ins:derivatives().G
  local lift = 0.25 * 1.2 * 2.5e-3 ^ 3 * 0.8e-3 * 0.57 ^ 2 * rad(130) ^ 2 * 212 ^ 2 * G.G_M
  T.rel(l.Z, lift, 1e-10)
  T.near(l.X, 0, 1e-12 * lift); T.near(l.Y, 0, 1e-12 * lift)
  T.near(l.L, 0, 1e-14 * lift); T.near(l.M, 0, 1e-14 * lift); T.near(l.N, 0, 1e-14 * lift)
end)

test("blade elements: instantaneous loads at mid-stroke (closed form)", function()
  local ins = drosophila()
  local l = ins:loads{t = 0}
  local phidot = rad(130) / 2 * 2 * pi * 212
  local q = 1.2 * 0.8e-3 * 2.5e-3 ^ 3 * 0.57 ^ 2 * phidot ^ 2 -- two wings x 1/2 rho c R^3 r2^2 phidot^2
  local cl, cd = fd.aero(rad(30))
  T.rel(l.Z, q * cl, 1e-12); T.rel(l.X, q * cd, 1e-12)   -- wings sweep backward at t = 0
  T.near(l.Y, 0, 1e-12 * q)
  T.rel(l.M, 0.3e-3 * l.X, 1e-10)                        -- drag at the hinge height l1
  -- one period later: the same
  local l2 = ins:loads{t = 1 / 212}
  T.rel(l2.Z, l.Z, 1e-9)
  T.err("expected a finite number", ins.loads, ins, {u = 0 / 0})
  T.err("unknown field 'x'", ins.loads, ins, {x = 1})
end)

test("linearise: Jacobian equals the analytic derivatives where the models agree", function()
  local ins = drosophila():with{rcp = false}   -- rcp = r3^3/r2^2 of the beta wing
  local lin = ins:linearise()
  for _, k in ipairs {"Xu", "Yv", "Mu", "Lv", "Nr"} do
    T.rel(lin.numeric[k], lin.analytic[k], 1e-7, k)
    T.ok(lin.abserr[k] < 1e-6 * math.abs(lin.analytic[k]), k .. " abserr")
  end
  -- control derivatives of the blade elements: the lever arm cos(phi) is kept,
  -- so M_barPhi = N_dTheta = 1/4 K n^2 Phi^2 G_L (G_L = <CL w^2 cos phi>)
  local d = ins:derivatives()
  local bem = 0.25 * d.K * 212 ^ 2 * rad(130) ^ 2 * d.G.G_L
  T.rel(lin.numeric.M_barPhi, bem, 1e-7); T.rel(lin.numeric.N_dTheta, bem, 1e-7)
  -- the Jacobian's structure: no X force from roll rate, no L from u
  T.near(lin.J[1][4], 0, 1e-9 * math.abs(d.Xu)); T.near(lin.J[4][1], 0, 1e-9 * math.abs(d.Lv))
  T.ok(tostring(lin):find("analytic", 1, true))
end)

test("linearise: Zw, Lp, Mq of the blade elements against their closed forms (weight dCL/da + CD)", function()
  -- a strip at inflow angle e = (vertical velocity)/U sees alpha - e; its lift
  -- tilts with the flow and its drag gets a vertical part, so
  --   dFz/d(vertical velocity) = -1/2 rho c U (dCL/da + CD)   (signed slope)
  -- giving, with l1 = 0 and Kb = rho R^4 cbar r3^3 of the strips' wing,
  --   Zw = -1/2 K1 Phi n <(CL' + CD) |w|>,  Lp = -1/2 Kb Phi n <(CL' + CD) cos^2 phi |w|>,
  --   Mq = -1/2 Kb Phi n <(CL' + CD) sin^2 phi |w|>
  local ins = drosophila():with{l1 = 0, rcp = false}
  local lin = ins:linearise()
  local Phi, Psi = rad(130), rad(60)
  local function dls(a) -- plain-Lua DLS99 (a in rad)
    local ad = fd.deg(a)
    return 1.58 * 2.13 * math.cos(rad(2.13 * ad - 7.2)), 1.92 - 1.55 * math.cos(rad(2.04 * ad - 9.82))
  end
  local function avg(weight) -- 4 x composite Simpson on [0, 1/4]
    local N, s = 4000, 0
    for i = 0, N do
      local t = 0.25 * i / N
      local c = math.cos(2 * pi * t)
      local phi = Phi / 2 * math.sin(2 * pi * t)
      local dcl, cd = dls(pi / 2 - Psi * c)
      local f = (dcl + cd) * weight(phi) * 2 * pi * c
      s = s + f * ((i == 0 or i == N) and 1 or (i % 2 == 1 and 4 or 2))
    end
    return 4 * s * 0.25 / N / 3
  end
  local K1 = 1.2 * 2.5e-3 ^ 2 * 0.8e-3 * 0.513
  local Kb = 1.2 * 2.5e-3 ^ 4 * 0.8e-3 * ins.r3 ^ 3
  local n = 212
  -- 5e-6: near reversal the inflow flips the lift (a kink inside the half
  -- stroke) that the 48-point stroke average resolves to about 1e-6
  T.rel(lin.numeric.Zw, -0.5 * K1 * Phi * n * avg(function() return 1 end), 5e-6, "Zw")
  T.rel(lin.numeric.Lp, -0.5 * Kb * Phi * n * avg(function(p) return math.cos(p) ^ 2 end), 5e-6, "Lp")
  T.rel(lin.numeric.Mq, -0.5 * Kb * Phi * n * avg(function(p) return math.sin(p) ^ 2 end), 5e-6, "Mq")
end)

test("linearise: L_dPhi of the blade elements against its closed form", function()
  -- L = sum y F_z with y = R r cos(phi_i), F_z ~ Phi_i^2 (Phi_i = Phi +- dPhi):
  -- d/dPhi_i [Phi_i^2 cos(Phi_i sin(th)/2)] = 2 Phi cos phi - Phi phi sin phi, so
  -- L_dPhi = 1/4 Kb n^2 Phi <CL w^2 (2 cos phi - phi sin phi)>
  local ins = drosophila():with{rcp = false}
  local lin = ins:linearise()
  local Phi, Psi = rad(130), rad(60)
  local N, s = 4000, 0
  for i = 0, N do
    local t = 0.25 * i / N
    local c = math.cos(2 * pi * t)
    local phi = Phi / 2 * math.sin(2 * pi * t)
    local cl = 0.225 + 1.58 * math.sin(rad(2.13 * (90 - fd.deg(Psi) * c) - 7.2))
    local f = cl * (2 * pi * c) ^ 2 * (2 * math.cos(phi) - phi * math.sin(phi))
    s = s + f * ((i == 0 or i == N) and 1 or (i % 2 == 1 and 4 or 2))
  end
  local avg = 4 * s * 0.25 / N / 3
  local Kb = 1.2 * 2.5e-3 ^ 4 * 0.8e-3 * ins.r3 ^ 3
  T.rel(lin.numeric.L_dPhi, 0.25 * Kb * 212 ^ 2 * Phi * avg, 1e-7)
end)

test("trim: lift = weight, against the closed form for n and Phi", function()
  local ins = drosophila()
  local G = ins:derivatives().G
  local W = 0.96e-6 * 9.80665
  local c = 0.25 * 1.2 * 2.5e-3 ^ 3 * 0.8e-3 * 0.57 ^ 2 * G.G_M
  local t, rep = ins:trim{vary = "n"}
  T.rel(t.n, math.sqrt(W / (c * rad(130) ^ 2)), 1e-9)
  T.rel(rep.lift, W, 1e-10)
  T.near(rep.residual.Z, 0, 1e-9 * W)
  local t2 = ins:trim{vary = "Phi"}
  T.rel(t2.Phi, math.sqrt(W / (c * 212 ^ 2)), 1e-9)
  T.rel(t2:hover().ratio, 1, 1e-9)
  T.err("expected \"n\" or \"Phi\"", ins.trim, ins, {vary = "R"})
  T.ok(tostring(rep):find("unbalanced", 1, true))
end)

------------------------------------------------------------------ batch
test("derivatives_batch: scaling laws K ~ R^4 cbar, K1 ~ R^2 cbar, rates ~ n", function()
  local ins = drosophila()
  local d0 = ins:derivatives()
  local R0 = ins.R
  local b = fd.derivatives_batch(ins, {R = {R0, 2 * R0, R0}, n = {212, 212, 424}})
  T.eq(b.n, 3)
  T.rel(b.Lp[1], d0.Lp, 1e-14)
  T.rel(b.Lp[2], 16 * d0.Lp, 1e-13); T.rel(b.Xu[2], 4 * d0.Xu, 1e-13)
  T.rel(b.Nr[3], 2 * d0.Nr, 1e-13); T.rel(b.L_dPhi[3], 4 * d0.L_dPhi, 1e-13)
  -- Phi changes: factors recomputed; Xu from the closed-form weights is not
  -- needed, compare with the spec's G factors at 130 for the first item
  local b2 = fd.derivatives_batch("drosophila", {Phi_deg = {130, 90, 130}})
  T.rel(b2.Nr[1], d0.Nr, 1e-12); T.rel(b2.Nr[3], d0.Nr, 1e-12)
  T.ok(math.abs(b2.Nr[2]) < math.abs(d0.Nr))
  T.err("item 2: insect: field 'R' is -1", fd.derivatives_batch, ins, {R = {R0, -1}})
  T.err("has 1 values, expected 2", fd.derivatives_batch, ins, {R = {R0, R0}, n = {1}})
  T.err("unknown field 'Rr'", fd.derivatives_batch, ins, {Rr = {1}})
  T.err("flapdyn.derivatives_batch: R[2] is a string, expected a number", fd.derivatives_batch, ins, {R = {1e-3, "x"}})
  T.err("flapdyn.derivatives_batch: R[1] is nan", fd.derivatives_batch, ins, {R = {0 / 0}})
  T.err("field 'R' has 0 values", fd.derivatives_batch, ins, {R = {}})
end)

------------------------------------------------------------------ description and errors
test("description: degrees, aliases, defaults, with", function()
  local ins = drosophila()
  T.rel(ins.Phi, rad(130), 1e-15); T.rel(ins.Psi_a, rad(60), 1e-15)
  local w = ins:with{Phi = rad(120), alpha_mid_deg = 40}
  T.rel(w.Phi, rad(120), 1e-15); T.rel(w.Psi_a, rad(50), 1e-15)
  T.eq(ins.Phi, rad(130)) -- unchanged
  T.eq(w.name, "drosophila'")
  -- Ellington's relation when r2 is absent
  local e = ins:with{r2 = false, rcp = false, r1 = 0.5}
  T.rel(e.r2, 0.929 * 0.5 ^ 0.732, 1e-14)
  T.rel(e.rcp, e.r3 ^ 3 / e.r2 ^ 2, 1e-14)
  T.ok(tostring(ins):find("mg", 1, true) and tostring(ins):find("Hz", 1, true))
  T.eq(getmetatable(ins), fd.Insect); T.eq(fd.Insect.__name, "flapdyn.Insect")
  T.eq(ins.g, 9.80665); T.eq(ins.rho, 1.2)
end)

test("chord distribution: exact moments of rectangular and triangular wings", function()
  local ins = drosophila()
  local rect = ins:with{chord = {r = {0, 1}, c = {0.8e-3, 0.8e-3}}, rcp = false}
  T.rel(rect.cbar, 0.8e-3, 1e-14); T.rel(rect.r1, 1 / 2, 1e-14)
  T.rel(rect.r2, math.sqrt(1 / 3), 1e-14); T.rel(rect.r3, (1 / 4) ^ (1 / 3), 1e-14)
  -- triangle c = c0 (1 - r): area c0/2, r1 = 1/3, r2^2 = 1/6, r3^3 = 1/10 (integrals of (1-r) r^k)
  local tri = ins:with{chord = {r = {0, 0.25, 1}, c = {1e-3, 0.75e-3, 0}}}
  T.rel(tri.cbar, 0.5e-3, 1e-14); T.rel(tri.r1, 1 / 3, 1e-14)
  T.rel(tri.r2, math.sqrt(1 / 6), 1e-14); T.rel(tri.r3, 0.1 ^ (1 / 3), 1e-14)
  -- changing a moment later replaces the table by its moments
  local t2 = tri:with{r1 = 0.34}
  T.rel(t2.cbar, 0.5e-3, 1e-14); T.eq(t2.r1, 0.34)
  local d = {}
  for k, v in pairs(require "flapdyn.species.drosophila") do d[k] = v end
  d.chord = {r = {0, 1}, c = {1, 1}}
  T.err("fields 'chord' and 'cbar' are both given", fd.insect, d)
  T.err("chord: r[3] is 0.5, expected strictly ascending", ins.with, ins, {chord = {r = {0, 0.5, 0.5, 1}, c = {1, 1, 1, 1}}})
  T.err("chord: r runs from 0 to 0.9", ins.with, ins, {chord = {r = {0, 0.9}, c = {1, 1}}})
end)

test("hinge position: l1 and the fore-aft offset from the body axis; pitch moment at hover", function()
  local m, a = 1e-6, 0.4e-3
  local ins = drosophila():with{body = {{mass = m, a = a, b = a, c = a, s = -0.5e-3}}, chi0_deg = 45,
    mass = false, inertia = false, hinge = {s = 0.5e-3}}
  -- hinge 1 mm up the body axis from the CG, axis at 45 deg
  local r = 1e-3 / math.sqrt(2)
  T.rel(ins.l1, r, 1e-13); T.rel(ins.xh, r, 1e-13)
  local h = ins:hover()
  -- the lift acts xh ahead of the CG: M = -xh Z (nose up), X stays 0
  T.rel(h.loads.M, -r * h.loads.Z, 1e-9)
  local _, rep = ins:trim{}
  T.rel(rep.residual.M, -r * rep.weight, 1e-9)
  -- h above the axis: l1 = h cos chi0, xh = -h sin chi0 for s at the CG
  local i2 = drosophila():with{chi0_deg = 30, l1 = false, hinge = {s = 0, h = 0.2e-3}}
  T.rel(i2.l1, 0.2e-3 * math.cos(rad(30)), 1e-13); T.rel(i2.xh, -0.2e-3 * math.sin(rad(30)), 1e-13)
  T.err("fields 'l1' and 'hinge' are both given", fd.insect, (function()
    local d = {}
    for k, v in pairs(require "flapdyn.species.drosophila") do d[k] = v end
    d.hinge = {s = 0}
    return d
  end)())
  T.err("hinge: field 's' is nan", ins.with, ins, {hinge = {s = 0 / 0}})
end)

test("validation: one clear error for each bad description", function()
  local ins = drosophila()
  T.err("insect: field 'R' is -0.0025, expected a positive length in m", ins.with, ins, {R = -0.0025})
  T.err("field 'n' is 0, expected a positive frequency in Hz", ins.with, ins, {n = 0})
  T.err("field 'cbar' is nan, expected a positive length", ins.with, ins, {cbar = 0 / 0})
  T.err("field 'rho' is inf", ins.with, ins, {rho = math.huge})
  T.err("field 'R' is 'big', expected a positive length", ins.with, ins, {R = "big"})
  T.err("insect: unknown field 'Rr', did you mean 'R'?", ins.with, ins, {Rr = 1})
  T.err("unknown preset 'bee', expected one of: drosophila, paper", fd.insect, "bee")
  T.err("expected a preset name", fd.insect, 42)
  local d = {}
  for k, v in pairs(require "flapdyn.species.drosophila") do d[k] = v end
  d.R = nil
  T.err("field 'R' is missing, expected a positive length in m", fd.insect, d)
  local d2 = {}
  for k, v in pairs(d) do d2[k] = v end
  d2.R, d2.Phi = 2.5e-3, 2
  T.err("fields 'Phi' and 'Phi_deg' are both given", fd.insect, d2)
  T.err("field 'Phi_deg' is 400", ins.with, ins, {Phi_deg = 400})
  T.err("field 'Psi_a_deg' is 100", ins.with, ins, {Psi_a_deg = 100})
  T.err("expected r1 < r2 < sqrt(r1)", ins.with, ins, {r2 = 0.9})
  T.err("field 'r3' is 0.5", ins.with, ins, {r3 = 0.5})
  T.err("field 'rcp' is 1.5", ins.with, ins, {rcp = 1.5})
  T.err("inertia: field 'Ixx' is -1", ins.with, ins, {inertia = {Ixx = -1, Iyy = 1, Izz = 1}})
  T.err("expected |Ixz| < sqrt(Ixx Izz)", ins.with, ins, {inertia = {Ixx = 1, Iyy = 1, Izz = 1, Ixz = 2}})
  T.err("body[1]: field 'a' is -1", ins.with, ins, {body = {{mass = 1, a = -1, b = 1, c = 1}}, chi0_deg = 0})
  T.err("field 'chi0_deg' (or 'chi0') is missing", ins.with, ins, {body = {{mass = 1, a = 1, b = 1, c = 1}}, chi0_deg = false})
  T.err("field 'aero' is 'xfoil'", ins.with, ins, {aero = "xfoil"})
  T.err("insect: aero table: CD[2] is -1, expected a drag coefficient >= 0", ins.with, ins, {aero = {alpha_deg = {0, 30, 60, 90}, CL = {0, 1, 1, 0}, CD = {0, -1, 1, 2}}})
  T.err("insect: aero table covers 10..90 deg, expected it to cover 0..90 deg", ins.with, ins, {aero = {alpha_deg = {10, 30, 60, 90}, CL = {0, 1, 1, 0}, CD = {0, 1, 1, 2}}})
  T.err("aero: CL(0) raised", ins.with, ins, {aero = {CL = function() error("boom") end, CD = function() return 1 end}})
  T.err("aero: CL(0 rad) returned nan", ins.with, ins, {aero = {CL = function() return 0 / 0 end, CD = function() return 1 end}})
  T.err("expected a table of changed fields", ins.with, ins, 3)
  -- nothing was changed by the failures
  T.eq(ins.R, 2.5e-3)
end)

test("Ellington's shape relations (spec: r2 = 0.929 r1^0.732, r3 = 0.900 r1^0.581)", function()
  -- reference values from Python: 0.929 * 0.513**0.732, 0.9 * 0.513**0.581
  T.rel(fd.ellington_r2(0.513), 0.5699301407694587, 1e-14, "r2")
  T.rel(fd.ellington_r3(0.513), 0.6106898453958594, 1e-14, "r3")
  T.err("ellington_r2", fd.ellington_r2, 1.5)
end)

test("one set of defaults: g = 9.80665 and rho = 1.225 unless a preset's source states its own", function()
  -- standard gravity (CGPM 1901) and the ISA sea-level density
  T.eq(fd.defaults.g, 9.80665); T.eq(fd.defaults.rho, 1.225)
  local desc = {mass = 1e-6, inertia = {Ixx = 1e-12, Iyy = 1e-12, Izz = 1e-12}, l1 = 1e-4, R = 2e-3,
    cbar = 0.7e-3, r1 = 0.5, rcp = 0.7, Phi_deg = 120, n = 200, Psi_a_deg = 60}
  local ins = fd.insect(desc)
  T.eq(ins.g, 9.80665); T.eq(ins.rho, 1.225)
  T.eq(ins:hover_model():A()[1][4], 9.80665)
  -- drosophila/paper: rho = 1.2 of the spec's nominal set (K was calibrated with it); the paper gives no g
  for _, name in ipairs {"drosophila", "paper"} do
    local p = fd.insect(name)
    T.eq(p.rho, 1.2, name); T.eq(p.g, 9.80665, name)
    T.eq(p:hover_model():A()[1][4], 9.80665, name)
  end
  -- the hover model and its direction("g") use the same default
  local sys = fd.hover_model {mass = 1, Ixx = 1, Iyy = 1, Izz = 1}
  local _, g0 = sys:direction("g")
  T.eq(g0, 9.80665)
end)

test("every public insect function is documented", function()
  for _, name in ipairs {"insect", "stroke_factors", "aero", "derivatives_batch", "ellington_r2", "ellington_r3"} do
    T.ok(fd._docs[fd[name]], "flapdyn." .. name)
  end
  for _, m in ipairs {"with", "derivatives", "inertia", "mass_properties", "loads", "linearise",
    "linearize", "hover", "trim"} do
    T.ok(fd._docs[fd.Insect[m]], "Insect:" .. m)
  end
end)

------------------------------------------------------------------ the engine object
test("an Insect holds one engine object; a closed one raises, never crashes", function()
  local core = fd.core
  local ins = fd.insect "paper"
  T.eq(type(ins._ud), "userdata")
  T.eq(ins._pack, nil) -- the old flat copy is gone
  -- the engine keeps the validated numbers: changing a field does not change a result
  local d0 = ins:derivatives()
  local R0 = ins.R
  ins.R = 1
  T.eq(ins:derivatives().Lp, d0.Lp)
  T.eq(core._insect_numbers(ins._ud).R, R0)
  ins.R = R0
  -- ins:with builds a new object
  local w = ins:with {n = 250}
  T.ok(w._ud ~= ins._ud, "with: a new engine object")
  T.eq(core._insect_numbers(w._ud).n, 250)
  -- close: idempotent, every method raises with a clear message
  w:close(); w:close()
  for _, m in ipairs {"derivatives", "loads", "linearise", "hover", "inertia", "mass_properties",
    "hover_model", "attitude_model"} do
    T.err("the insect is closed", w[m], w)
  end
  T.err("the insect is closed", w.trim, w, {vary = "n"})
  T.err("the insect is closed", fd.aero, 0.5, w)
  T.err("the insect is closed", fd.derivatives_batch, w, {R = {1e-3}})
  T.err("the insect is closed", fd.simulate6, {body = w, loads = "wingbeat", t = 0.01})
  T.err("closed Insect", fd.floquet_wingbeat, w)
  T.ok(tostring(w):find("(closed)", 1, true), tostring(w))
  T.eq(w.n, 250) -- fields stay readable
  -- the raw entry points refuse a closed object and anything that is not one
  T.err("attempt to use a closed Insect", core._insect_derivs, w._ud)
  T.err("attempt to use a closed Insect", core._bem_loads, w._ud, {0, 0, 0, 0, 0, 0}, {0, 0, 0})
  T.err("flapdyn.InsectModel expected", core._bem_jacobian, {})
  T.err("flapdyn.InsectModel expected", core._insect_derivs, io.stdout)
  -- <close>: the object is closed at the end of the scope
  local kept
  do
    local c <close> = fd.insect "drosophila"
    kept = c
    T.ok(c:derivatives().Lp < 0, "open inside the scope")
  end
  T.err("the insect is closed", kept.derivatives, kept)
  -- the original is untouched
  T.eq(ins:derivatives().Lp, d0.Lp)
end)

test("a collected Insect leaves nothing behind (its blade-element model is freed with it)", function()
  for i = 1, 50 do
    local ins = fd.insect "paper"
    ins:loads {}
  end
  collectgarbage(); collectgarbage()
  T.ok(fd.insect("paper"):loads{}.Z > 0, "a new insect after collection")
end)

test("the insect's option tables go through the one validator (did you mean)", function()
  local ins = fd.insect "paper"
  local d = {}
  for k, v in pairs(ins._desc) do d[k] = v end
  d.Phi_dge = 130
  T.err("insect: unknown field 'Phi_dge', did you mean 'Phi_deg'?", fd.insect, d)
  T.err("insect: unknown field 'rcpp', did you mean 'rcp'?", ins.with, ins, {rcpp = 0.7})
  T.err("insect: hinge: unknown field 'hh', did you mean 'h'?", ins.with, ins, {hinge = {s = 1e-3, hh = 0}})
  T.err("insect: inertia: unknown field 'Ixy'", ins.with, ins, {inertia = {Ixx = 1, Iyy = 1, Izz = 1, Ixy = 0}})
  T.err("insect: aero: unknown field 'Cl', did you mean 'CL'?", ins.with, ins, {aero = {Cl = {}, CD = {}}})
  T.err("insect: chord: unknown field 'cc', did you mean 'c'?", ins.with, ins, {chord = {r = {0, 1}, cc = {1, 1}}})
  T.err("insect: given: unknown field 'Lpp', did you mean 'Lp'?", ins.with, ins, {given = {Lpp = 1}})
  T.err("Insect:trim: unknown field 'varry', did you mean 'vary'?", ins.trim, ins, {varry = "n"})
  T.err("Insect:hover_model: unknown field 'l11', did you mean 'l1'?", ins.hover_model, ins, {l11 = 0})
  T.err("Insect:loads: unknown field 'ww', did you mean 'w'?", ins.loads, ins, {ww = 0})
  T.err("flapdyn.stroke_factors: unknown field 'Phi_dg', did you mean 'Phi_deg'?", fd.stroke_factors, {Phi_dg = 130})
  T.err("flapdyn.derivatives_batch: unknown field 'cbr', did you mean 'cbar'?", fd.derivatives_batch, ins, {cbr = {1}})
  T.err("hover_model: nondim: unknown field 'SS', did you mean 'S'?", fd.hover_model,
    {mass = 1, Ixx = 1, Iyy = 1, Izz = 1, nondim = {rho = 1, U = 1, S = 1, c = 1, SS = 1}})
  T.err("modes: unknown field 'treshold', did you mean 'threshold'?", fd.modes, fd.eye(2), {treshold = 0.1})
end)

------------------------------------------------------------------ unit sanity (issue 13)
-- the warnings written by base.warn while f runs (flapdyn.quiet off, or as given)
local function warnings(f, quiet)
  local got, saved, q = {}, io.stderr, fd.quiet
  io.stderr = {write = function(_, ...) got[#got + 1] = table.concat({...}) end}
  fd.quiet = quiet or false
  local ok, err = pcall(f)
  io.stderr, fd.quiet = saved, q
  if not ok then error(err, 0) end
  return table.concat(got)
end
local function has(text, s) T.ok(text:find(s, 1, true), ("'%s' in '%s'"):format(s, text)) end

test("unit sanity: the presets give no warning", function()
  for _, p in ipairs(fd.presets) do T.eq(warnings(function() fd.insect(p) end), "", p) end
end)

test("unit sanity: a wing length in mm given as m warns and offers R_mm", function()
  local w = warnings(function() drosophila():with{R = 13.2, name = "us-R"} end)
  has(w, 'flapdyn: insect "us-R": R = 13.2 m is implausible for an insect\'s wing length')
  has(w, "did you mean R_mm = 13.2?")
  T.ok(not w:find("lift/weight", 1, true), "the field explains lift/weight: " .. w)
  -- and the other way round: metres in R_mm
  w = warnings(function() drosophila():with{R_mm = 0.0025, name = "us-Rmm"} end)
  has(w, "R_mm = 0.0025 (R = 2.5e-06 m) is implausible"); has(w, "did you mean R = 0.0025 (m)?")
  w = warnings(function() drosophila():with{cbar = 0.8, name = "us-c"} end)
  has(w, "cbar = 0.8 m is implausible for an insect's mean chord"); has(w, "did you mean cbar_mm = 0.8?")
  w = warnings(function() drosophila():with{l1 = -0.3, name = "us-l1"} end)
  has(w, "l1 = -0.3 m is implausible"); has(w, "did you mean l1_mm = -0.3?")
end)

test("unit sanity: a mass in mg given as kg warns and offers mass_mg", function()
  local w = warnings(function() drosophila():with{mass = 175, name = "us-m"} end)
  has(w, "mass = 175 kg is implausible for an insect's mass (expected 1e-09 .. 0.1 kg); did you mean mass_mg = 175?")
  -- an ellipsoid body in mm: mass = 4/3 pi a b c rho (closed form) = 1151.92 kg
  w = warnings(function()
    drosophila():with{mass = false, body = {{density = 1100, a = 1, b = 0.5, c = 0.5}}, chi0_deg = 45, name = "us-body"}
  end)
  has(w, ("mass = %.6g kg is implausible"):format(4 / 3 * pi * 1 * 0.5 * 0.5 * 1100))
  has(w, "the mass comes from the ellipsoid body: are its a, b, c and masses in m and kg?")
  w = warnings(function() drosophila():with{mass_mg = 0.96e-6, name = "us-mg"} end)
  has(w, "mass_mg = 9.6e-07 (mass = 9.6e-13 kg) is implausible"); has(w, "did you mean mass = 9.6e-07 (kg)?")
end)

test("unit sanity: a frequency over 2 kHz warns (rad/s for Hz)", function()
  local w = warnings(function() drosophila():with{n = 1332, name = "us-n0"} end)
  T.eq(w, "", "1332 Hz is a plausible frequency")
  w = warnings(function() drosophila():with{n = 2 * pi * 400, name = "us-n"} end)
  has(w, "n = 2513.27 Hz is implausible for an insect's wingbeat frequency (expected 1 .. 2000 Hz)")
  has(w, "2513.27 rad/s is n = 400 Hz")
end)

test("unit sanity: lift/weight outside 1e-3 .. 1e3 warns when every field is plausible", function()
  -- the stroke-mean lift rho R^3 cbar r2^2 Phi^2 n^2 G_M/4 goes as n^2 (closed form)
  local w = warnings(function() drosophila():with{n = 2, name = "us-lw"} end)
  has(w, 'insect "us-lw": lift/weight = ')
  has(w, "is implausible for a hovering insect (expected 1e-3 .. 1e3)")
  local r = tonumber(w:match("lift/weight = (%S+) is"))
  T.rel(r, drosophila():hover().ratio * (2 / 212) ^ 2, 1e-4, "lift ~ n^2")
end)

test("unit sanity: a _deg angle that reads as radians warns; a radian angle out of range offers _deg", function()
  local w = warnings(function() drosophila():with{Phi_deg = 2.2, name = "us-P"} end)
  has(w, "Phi_deg = 2.2 deg is implausible for an insect's stroke amplitude; did you mean Phi = 2.2 (rad)?")
  w = warnings(function() drosophila():with{alpha_mid_deg = 0.7, name = "us-a"} end)
  has(w, "did you mean alpha_mid = 0.7 (rad)?")
  T.err("insect: field 'Phi' is 116 (rad), out of range for a stroke amplitude in (0, 360) deg; did you mean Phi_deg = 116?",
    fd.insect, {R = 2.5e-3, cbar = 0.8e-3, r1 = 0.5, mass = 1e-6, Ixx = 1e-13, Iyy = 1e-13, Izz = 1e-13,
      l1 = 0, n = 200, Phi = 116})
  local ins = drosophila()
  T.err("did you mean Psi_a_deg = 60?", ins.with, ins, {Psi_a = 60})
  T.err("did you mean chi0_deg = 45?", ins.with, ins, {Ixx = false, Iyy = false, Izz = false, Ixz = false,
    inertia = false, chi0 = 45, body = {{mass = 1e-6, a = 1e-3, b = 0.5e-3, c = 0.5e-3}}})
  -- a value out of range in both units is the plain range error
  T.err("field 'Phi' is 400, expected a stroke amplitude in (0, 360) deg (rad)", ins.with, ins, {Phi = 400})
end)

test("unit sanity: R_mm, cbar_mm, l1_mm and mass_mg are the SI fields times 1e-3 / 1e-6", function()
  local a = drosophila()
  local b = a:with{R_mm = a.R * 1e3, cbar_mm = a.cbar * 1e3, l1_mm = a.l1 * 1e3, mass_mg = a.mass * 1e6}
  for _, k in ipairs {"R", "cbar", "l1", "mass"} do T.rel(b[k], a[k], 1e-15, k) end
  T.rel(b:derivatives().Lp, a:derivatives().Lp, 1e-12, "Lp")
  T.err("insect: fields 'R' and 'R_mm' are both given, expected one of them", fd.insect,
    {R = 1e-3, R_mm = 1, cbar = 1e-3, r1 = 0.5, mass = 1e-6, Ixx = 1, Iyy = 1, Izz = 1, l1 = 0, n = 1, Phi = 2})
  T.err("insect: field 'mass_mg' is -1, expected a positive mass in mg", a.with, a, {mass_mg = -1})
  -- with: the suffixed field replaces the SI one and back
  T.rel(b:with{R = 3e-3}.R, 3e-3, 0, "R replaces R_mm")
  T.rel(a:with{R_mm = 3}:with{R_mm = 4}.R, 4e-3, 1e-15, "R_mm replaces R_mm")
end)

test("unit sanity: warnings once per message, silent with flapdyn.quiet", function()
  T.eq(warnings(function() drosophila():with{R = 13.2, name = "us-q"} end, true), "", "quiet")
  local w = warnings(function()
    for _ = 1, 3 do drosophila():with{R = 13.3, name = "us-once"} end
  end)
  local _, count = w:gsub("R = 13.3 m", "")
  T.eq(count, 1, "once: " .. w)
  -- a path of values (as sys:transitions{param = "n"} makes) warns once
  w = warnings(function()
    for n = 2500, 2600, 10 do drosophila():with{n = n, name = "us-path"} end
  end)
  _, count = w:gsub("is implausible", "")
  T.eq(count, 1, "once along a path: " .. w)
  has(w, "n = 2500 Hz")
end)
