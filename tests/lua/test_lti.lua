-- tests/lua/test_lti.lua: outputs (C, D), and the frequency-domain toolkit
-- (lua/flapdyn/lti.lua, tf.lua).  Independent sources: closed forms (first/second
-- order systems, a pure delay), and scipy.signal / GNU Octave control
-- numbers typed from tests/ref/lti_ref.py and tests/ref/lti_ref.m.
local fd = flapdyn

test("ss: default C = I, D = 0, outputs named as states", function()
  local sys = fd.ss {A = {{-1, 0}, {1, -2}}, B = {{1}, {0}}, states = {"a", "b"},
    state_units = {"m", "m/s"}}
  T.eq(sys.p, 2)
  T.eq(sys.outputs[1], "a"); T.eq(sys.outputs[2], "b")
  T.eq(sys.output_units[2], "m/s")
  local C, D = sys:C(), sys:D()
  T.eq(C[1][1], 1); T.eq(C[1][2], 0); T.eq(C[2][2], 1)
  T.eq(D[1][1], 0); T.eq(D[2][1], 0)
  local tr = sys:step(1, 1, {n = 11})
  T.eq(#tr.names, 3)   -- a, b, u1: no duplicate output columns
end)

test("ss: C, D, named outputs; step output = closed form", function()
  -- x1' = -x1 + u, x2' = x1 - 2 x2, y = x2 + 0.5 u
  -- x1 = 1 - e^-t, x2 = 1/2 - e^-t + e^-2t/2
  local sys = fd.ss {A = {{-1, 0}, {1, -2}}, B = {{1}, {0}}, C = {{0, 1}}, D = {{0.5}},
    outputs = {"y"}, output_units = {"m"}}
  T.eq(sys.p, 1); T.eq(sys.outputs[1], "y"); T.eq(sys.output_index.y, 1)
  local tr = sys:step(1, 2, {n = 201})
  for k = 1, 201, 20 do
    local t = tr.t[k]
    T.near(tr.y[k], 0.5 - math.exp(-t) + 0.5 * math.exp(-2 * t) + 0.5, 1e-10, "t=" .. t)
  end
  T.eq(tr.units.y, "m")
  -- feedback carries C + D K
  local cl = sys:feedback {{-1, 0}}
  local Cc = cl:C()
  T.eq(Cc[1][1], -0.5); T.eq(Cc[1][2], 1); T.eq(cl:D()[1][1], 0.5)
  T.eq(cl.outputs[1], "y")
end)

test("ss: bad C, D, outputs are errors naming them", function()
  local A, B = {{-1, 0}, {1, -2}}, {{1}, {0}}
  T.err("C has 3 columns, expected 2", fd.ss, {A = A, B = B, C = {{1, 2, 3}}})
  T.err("D is 1x2, expected 1x1", fd.ss, {A = A, B = B, C = {{1, 0}}, D = {{1, 2}}})
  T.err("D is given, but the system has no inputs", fd.ss, {A = A, C = {{1, 0}}, D = {{1}}})
  T.err("outputs has 2 names, expected 1", fd.ss, {A = A, B = B, C = {{1, 0}}, outputs = {"a", "b"}})
  T.err("is a state name but row 1", fd.ss, {A = A, B = B, C = {{1, 1}}, outputs = {"x1"}})
  T.err("is also an input name", fd.ss, {A = A, B = B, C = {{1, 1}}, outputs = {"u1"}})
  T.err("unknown field 'E'", fd.ss, {A = A, E = 1})
  T.err("output_units is a list of 2, expected a list of 1", fd.ss,
    {A = A, B = B, C = {{1, 0}}, output_units = {"m", "s"}})
  -- an output named as a state that is that state is fine
  local s = fd.ss {A = A, B = B, C = {{0, 1}}, outputs = {"x2"}}
  T.eq(s.outputs[1], "x2")
end)

---------------------------------------------------------------- references
-- S1 of tests/ref/lti_ref.py / lti_ref.m: 4 states, 2 x 2, mixed scales
local S1 = fd.ss {
  A = {{-1, 2, 0, 0.5}, {-2, -1, 0.3, 0}, {0, 0, -30, 1}, {0.1, 0, -5, -0.2}},
  B = {{1, 0}, {0, 0}, {0, 100}, {1, 1}},
  C = {{1, 0, 0, 1}, {0, 1, 0.01, 0}}, D = {{0, 0}, {0, 0.5}}}

local function cnear(z, re, im, tol, msg)
  T.ok((z - fd.complex(re, im)):abs() <= tol * math.max(1, math.abs(re) + math.abs(im)),
    ("%s: expected %.17g%+.17gi, got %s"):format(msg or "", re, im, tostring(z)))
end

-- match two root lists (any order)
local function roots_match(got, want, tol, msg)
  T.eq(#got, #want, (msg or "") .. " count")
  local used = {}
  for _, w in ipairs(want) do
    local best, bd
    for k, g in ipairs(got) do
      local d = (g - fd.complex(w[1], w[2])):abs()
      if not used[k] and (not bd or d < bd) then best, bd = k, d end
    end
    used[best] = true
    T.ok(bd <= tol * math.max(1, math.abs(w[1]) + math.abs(w[2])),
      ("%s: root %.17g%+.17gi off by %g"):format(msg or "", w[1], w[2], bd))
  end
end

test("freqresp: S1 against numpy solve and scipy.signal.freqresp", function()
  -- G(jw) from tests/ref/lti_ref.py (numpy.linalg.solve of (jwI - A) X = B)
  local ref = {
    [0.1] = {{{3.142657643160004, -0.7840610767564445}, {-44.60765050452189, 12.38521092010081}},
      {{-0.9201075994043733, 0.1829601251236253}, {8.687361256310306, -2.582601680954864}}},
    [1] = {{{0.7328774285376013, -0.9469109117361499}, {-5.467885621994931, 15.933223511511022}},
      {{-0.373309079893096, 0.41513969077528}, {0.2888837195571634, -3.15234788003948}}},
    [3] = {{{0.24178339676276167, -0.7350060520356398}, {0.6588313147863247, 5.64777540063526}},
      {{0.19392844842329376, 0.20694885995786136}, {0.18372614670313442, 0.03126961989660429}}},
    [50] = {{{2.5912665945526122e-04, -4.0058110016476217e-02}, {1.4742984485080238e-01, 6.7940940715965459e-02}},
      {{7.9661930765194140e-04, 2.4031920453594868e-05}, {5.0016753883187526e-01, -2.0183197052097073e-02}}},
  }
  local ws = {0.1, 1, 3, 50}
  local fr = S1:freqresp(ws)
  for k, w in ipairs(ws) do
    for i = 1, 2 do for j = 1, 2 do
      local r = ref[w][i][j]
      cnear(fr[k][i][j], r[1], r[2], 1e-12, ("G%d%d(j%g)"):format(i, j, w))
    end end
  end
  -- scipy.signal.freqresp on ss2tf's y2 <- u1 (the polynomial route: 1e-10)
  local sc = {{-9.201075994043725e-01, 1.8296012512362492e-01}, {-3.733090798930959e-01, 4.1513969077528007e-01},
    {1.939284484232940e-01, 2.0694885995786141e-01}, {7.966193076521382e-04, 2.4031920453286545e-05}}
  for k = 1, 4 do cnear(fr[k][2][1], sc[k][1], sc[k][2], 1e-10, "scipy freqresp") end
  T.eq(#fr, 4)
  T.err("w[2] is -1, expected a frequency >= 0 rad/s", S1.freqresp, S1, {1, -1})
end)

test("freqresp: first order closed form, badly scaled, pole on the axis", function()
  -- G = b / (s + a): |G| = b / sqrt(w^2 + a^2), phase -atan(w / a); a = 1e6, b = 1e-3
  local a, b = 1e6, 1e-3
  local sys = fd.ss {A = {{-a}}, B = {{b}}, C = {{1}}}
  local ws = {1e-3, 1, 1e6, 1e9}
  local fr = sys:freqresp(ws)
  local mag, ph = fr:mag(), fr:phase()
  for k, w in ipairs(ws) do
    T.rel(mag[k], b / math.sqrt(w * w + a * a), 1e-14, "mag w=" .. w)
    T.near(ph[k], -math.atan(w / a), 1e-14, "phase w=" .. w)
  end
  -- an undamped oscillator at w = 2 is singular there
  local osc = fd.ss {A = {{0, 1}, {-4, 0}}, B = {{0}, {1}}, C = {{1, 0}}}
  T.err("singular at w = 2 rad/s", osc.freqresp, osc, {1, 2})
  T.err("dcgain: A is singular", fd.ss {A = {{0}}, B = {{1}}}.dcgain, fd.ss {A = {{0}}, B = {{1}}})
end)

test("freqresp: a 60-state random system against a dense complex solve", function()
  -- second method: Gaussian elimination on the full complex (jwI - A) in Lua
  math.randomseed(14)
  local n = 60
  local A, B, C = fd.matrix(n, n, 0), fd.matrix(n, 1, 0), fd.matrix(1, n, 0)
  for i = 1, n do
    for j = 1, n do A[i][j] = (math.random() - 0.5) * 10 ^ math.random(-2, 2) end
    A[i][i] = A[i][i] - 20
    B[i][1] = math.random() - 0.5; C[1][i] = math.random() - 0.5
  end
  local sys = fd.ss {A = A, B = B, C = C}
  local w = 7.3
  local g = sys:freqresp {w}[1][1][1]
  local Mre, Mim, x = {}, {}, {}
  for i = 1, n do
    Mre[i], Mim[i] = {}, {}
    for j = 1, n do Mre[i][j] = -A[i][j]; Mim[i][j] = (i == j) and w or 0 end
    x[i] = fd.complex(B[i][1], 0)
  end
  local M = {}
  for i = 1, n do M[i] = {} for j = 1, n do M[i][j] = fd.complex(Mre[i][j], Mim[i][j]) end end
  for k = 1, n do
    local piv = k
    for i = k + 1, n do if M[i][k]:abs() > M[piv][k]:abs() then piv = i end end
    M[k], M[piv] = M[piv], M[k]; x[k], x[piv] = x[piv], x[k]
    for i = k + 1, n do
      local l = M[i][k] / M[k][k]
      for j = k, n do M[i][j] = M[i][j] - l * M[k][j] end
      x[i] = x[i] - l * x[k]
    end
  end
  for i = n, 1, -1 do
    local acc = x[i]
    for j = i + 1, n do acc = acc - M[i][j] * x[j] end
    x[i] = acc / M[i][i]
  end
  local ref = fd.complex(0, 0)
  for i = 1, n do ref = ref + fd.complex(C[1][i], 0) * x[i] end
  T.ok((g - ref):abs() <= 1e-11 * ref:abs(), ("G = %s, dense solve %s"):format(tostring(g), tostring(ref)))
end)

test("tf, zpk: S1 against scipy.signal.ss2tf / ss2zpk", function()
  local den = {1, 32.19999999999997, 76.34999999999991, 171.44999999999973, 53.43999999999994}
  local nums = {
    {{2.0000000000000213, 63.800000000000182, 124.80000000000072, 179.60000000000051},
     {1.0000000000000497, -467.50000000000034, -1109.5000000000005, -2566.3999999999951}},
    {{-1.9899999999999807, -61.078999999999937, -51.618999999999943},
     {0.5, 17.099999999999998, 70.385000000000034, 126.39499999999997, 502.51999999999902}},
  }
  local tfs = S1:tf()
  for i = 1, 2 do for j = 1, 2 do
    local t = tfs[i][j]
    T.eq(#t.den, 5)
    for k = 1, 5 do T.rel(t.den[k], den[k], 1e-12, ("den %d%d[%d]"):format(i, j, k)) end
    T.eq(#t.num, #nums[i][j], ("num %d%d length"):format(i, j))
    for k = 1, #t.num do T.rel(t.num[k], nums[i][j][k], 1e-11, ("num %d%d[%d]"):format(i, j, k)) end
  end end
  local z = S1:zpk(2, 2)
  T.rel(z.k, 0.5, 1e-14)
  roots_match(z.zeros, {{-29.70991604187815, 0}, {-4.516609076844637, 0},
    {1.326255936139377e-02, -2.736715235409563}, {1.326255936139377e-02, 2.736715235409563}}, 1e-10, "z22")
  z = S1:zpk(1, 2)
  T.rel(z.k, 1.0000000000000497, 1e-12)
  roots_match(z.zeros, {{-1.1864505274240251, -2.013513770386502}, {-1.1864505274240251, 2.013513770386502},
    {469.8729010548255, 0}}, 1e-10, "z12")
  z = S1:zpk("y2", "u1")
  T.rel(z.k, -1.9899999999999807, 1e-12)
  roots_match(z.zeros, {{-29.823199113156047, 0}, {-0.8697657109648255, 0}}, 1e-10, "z21")
  T.eq(#z.poles, 4)
  -- poles: the eigenvalues of A, roots of scipy's ss2tf denominator
  local pr = S1:poles()
  T.eq(#pr, 4)
  for _, q in ipairs(pr) do
    local v = fd.complex(1, 0)
    for k = 2, 5 do v = v * q + fd.complex(den[k], 0) end
    T.ok(v:abs() <= 1e-9 * 171, "den(pole) = " .. tostring(v))
  end
  -- printing: one fraction per pair
  T.ok(tostring(tfs):find("y2 <- u2:", 1, true), tostring(tfs))
  T.ok(tostring(z):find("(s + 29.823)", 1, true), tostring(z))
  -- a pair with G = 0 (no path from the input)
  local zero = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1}, {0}}, C = {{0, 1}}}
  T.eq(zero:zpk(1, 1).k, 0)
  T.eq(#zero:tf(1, 1).num, 1)
end)

test("zeros, dcgain: S1 against Octave control (zero, dcgain)", function()
  roots_match(S1:zeros(), {{-28.407749279209344, 0}, {3.1997712036044654, 0}, {-8.692021924395144, 0}}, 1e-10, "tzero")
  local G = S1:dcgain()
  local ref = {{3.3607784431137628, -48.023952095808291}, {-0.96592440119760303, 9.4034431137724379}}
  for i = 1, 2 do for j = 1, 2 do T.rel(G[i][j], ref[i][j], 1e-12, ("dc %d%d"):format(i, j)) end end
  -- closed form: second order w^2 / (s^2 + 2 zeta w s + w^2) has no zeros, DC gain 1
  local so = fd.ss {A = {{0, 1}, {-9, -1.2}}, B = {{0}, {9}}, C = {{1, 0}}}
  T.eq(#so:zeros(), 0)
  T.rel(so:dcgain()[1][1], 1, 1e-15)
end)

test("zeros: non-square systems (closed forms by hand; Octave zero agrees)", function()
  -- A = diag(-1, -2, -3), b = 1: G1 = 3/(s+1) - 2/(s+2) = (s+4)/((s+1)(s+2)),
  -- G2 = 2/(s+2) - 1/(s+3) = (s+4)/((s+2)(s+3)) vanish together at s = -4 only
  local A = {{-1, 0, 0}, {0, -2, 0}, {0, 0, -3}}
  local tall = fd.ss {A = A, B = {{1}, {1}, {1}}, C = {{3, -2, 0}, {0, 2, -1}}}
  local z, r = tall:zeros()
  T.eq(#z, 1); T.eq(r, 1)
  T.ok(math.abs(z[1].re + 4) < 1e-13 and z[1].im == 0, tostring(z[1]))
  -- D ~= 0: G1 = 1/(s+1) + 1/3 = (s+4)/(3(s+1)), G2 as above: the zero stays at -4
  local withd = fd.ss {A = A, B = {{1}, {1}, {1}}, C = {{1, 0, 0}, {0, 2, -1}}, D = {{1 / 3}, {0}}}
  z = withd:zeros()
  T.eq(#z, 1)
  T.ok(math.abs(z[1].re + 4) < 1e-12, tostring(z[1]))
  -- p < m: the dual (A', C', b', 0) has the same zero
  local wide = fd.ss {A = A, B = {{3, 0}, {-2, 2}, {0, -1}}, C = {{1, 1, 1}}}
  z, r = wide:zeros()
  T.eq(#z, 1); T.eq(r, 1)
  T.ok(math.abs(z[1].re + 4) < 1e-13, tostring(z[1]))
  -- an uncontrollable mode of a wide system is an (input-decoupling) zero: -2
  local unc = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1, 1}, {0, 0}}, C = {{1, 1}}}
  z = unc:zeros()
  T.eq(#z, 1)
  T.ok(math.abs(z[1].re + 2) < 1e-13, tostring(z[1]))
  -- two outputs that are the two states, one input: [sI - A, b; I, 0] never loses rank
  local none = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1}, {1}}}
  z, r = none:zeros()
  T.eq(#z, 0); T.eq(r, 1)
  -- two equal inputs into two outputs: normal rank 1 < min(p, m) = 2
  local deg = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1, 1}, {1, 1}}}
  T.err("G(s) has normal rank 1, expected min(p, m) = min(2, 2) = 2", deg.zeros, deg)
end)

test("minreal: S2 against Octave control minreal", function()
  -- S2 of tests/ref/lti_ref.m: S1 + an uncontrollable (-3) and an
  -- unobservable (-7) state, mixed by the reflector I - 2 v v'/(v'v), v = 1..6
  local A2 = fd.matrix(6, 6, 0)
  for i = 1, 4 do for j = 1, 4 do A2[i][j] = S1:A()[i][j] end end
  A2[5][5], A2[6][6], A2[1][5], A2[6][1] = -3, -7, 0.4, 0.2
  local B2, C2 = fd.matrix(6, 2, 0), fd.matrix(2, 6, 0)
  for i = 1, 4 do for j = 1, 2 do B2[i][j] = S1:B()[i][j]; C2[j][i] = S1:C()[j][i] end end
  B2[6][1], B2[6][2], C2[1][5], C2[2][5] = 1, -1, 0.3, 0.1
  local T6 = fd.eye(6)
  for i = 1, 6 do for j = 1, 6 do T6[i][j] = T6[i][j] - 2 * i * j / 91 end end
  local S2 = fd.ss {A = T6 * A2 * T6:t(), B = T6 * B2, C = C2 * T6:t(), D = S1:D()}
  local m = S2:minreal()
  T.eq(m.n, 4)
  local ev = fd.eig(m:A(), true)
  roots_match(ev, {{-29.831251833739191, 0}, {-1.0038792703082542, 1.9886486185976227},
    {-1.0038792703082542, -1.9886486185976227}, {-0.36098962564429038, 0}}, 1e-10, "minreal poles")
  -- same transfer function: G of S2 and of its minimal form at three frequencies
  local a, b = S2:freqresp {0.2, 2, 20}, m:freqresp {0.2, 2, 20}
  for k = 1, 3 do for i = 1, 2 do for j = 1, 2 do
    T.ok((a[k][i][j] - b[k][i][j]):abs() <= 1e-10 * math.max(1, a[k][i][j]:abs()), "G kept")
  end end end
  T.err("unknown field 'tolerance'", S2.minreal, S2, {tolerance = 1})
  -- the order of a minimal realisation does not depend on units (a
  -- similarity or an input/output/time scaling keeps (A, B) controllable
  -- and (A, C) observable): S2 with inputs in 1e-9, time in 1e-6 and a
  -- state scaling diag(1e-4 .. 1e6) keeps Octave's order 4
  local Ts, Ti = fd.matrix(6, 6, 0), fd.matrix(6, 6, 0)
  for i = 1, 6 do Ts[i][i] = 10 ^ (2 * i - 6); Ti[i][i] = 10 ^ (6 - 2 * i) end
  local S3 = fd.ss {A = Ti * S2:A() * Ts * 1e6, B = Ti * S2:B() * 1e-9 * 1e6, C = S2:C() * Ts, D = S2:D()}
  T.eq(S3:minreal().n, 4)
end)

test("minreal: badly scaled systems keep their states (closed form)", function()
  -- 1e-3/(s + 1e6) + 1e-3/(s + 2e6): two distinct poles, both residues
  -- nonzero, so the realisation is minimal (order 2)
  local tiny = fd.ss {A = {{-1e6, 0}, {0, -2e6}}, B = {{1e-3}, {1e-3}}, C = {{1, 1}}}
  local m = tiny:minreal()
  T.eq(m.n, 2)
  local g = m:freqresp {1e6}[1][1][1]
  local ref = fd.complex(1e-3, 0) / fd.complex(1e6, 1e6) + fd.complex(1e-3, 0) / fd.complex(2e6, 1e6)
  T.ok((g - ref):abs() <= 1e-14 * ref:abs(), tostring(g))
  -- an exactly uncontrollable state stays out however the rest is scaled
  local unc = fd.ss {A = {{-1e6, 0}, {0, -2}}, B = {{1e-3}, {0}}, C = {{1, 1}}}
  T.eq(unc:minreal().n, 1)
end)

test("margin: known loops (Octave margin, closed forms) and the delay", function()
  -- 4 / (s (s + 1) (s + 2)): Octave margin gm 1.5 at sqrt 2, pm 11.4249818 deg at 1.1432030
  local L = fd.ss {A = {{0, 1, 0}, {0, 0, 1}, {0, -2, -3}}, B = {{0}, {0}, {1}}, C = {{4, 0, 0}}}
  local mg = L:margin()
  T.rel(mg.gm, 1.4999999999999996, 1e-10)
  T.rel(mg.wpc, 1.4142135623730949, 1e-10)
  T.rel(mg.pm_deg, 11.424981844921405, 1e-9)
  T.rel(mg.wgc, 1.1432030439610741, 1e-10)
  T.eq(mg.stable, true)
  -- the delay margin agrees with delay_margin on the same loop: A0 = A, A1 = -b c
  local A1 = fd.matrix {{0, 0, 0}, {0, 0, 0}, {-4, 0, 0}}
  local tc = fd.delay_margin(L:A(), A1, {tau_max = 1})
  T.rel(mg.dm, tc, 1e-8)
  T.rel(mg.dm, mg.pm / mg.wgc, 1e-12)
  -- 2 / (s + 1) e^{-s tau}: wgc = sqrt 3, pm = 2 pi/3 - sqrt(3) tau, no phase
  -- crossover without delay; with tau the first one solves atan w + w tau = pi
  local P = fd.ss {A = {{-1}}, B = {{1}}, C = {{2}}}
  local m0 = P:margin()
  T.eq(m0.gm, math.huge)
  T.rel(m0.pm, 2 * math.pi / 3, 1e-10)
  local tau = 0.2
  local m1 = P:margin {tau = tau}
  T.rel(m1.wgc, math.sqrt(3), 1e-10)
  T.rel(m1.pm, 2 * math.pi / 3 - math.sqrt(3) * tau, 1e-10)
  T.rel(m1.dm, m0.dm - tau, 1e-9)
  -- phase crossover: atan(w) + w tau = pi; gm = sqrt(1 + w^2) / 2
  local w = 2
  for _ = 1, 60 do w = w - (math.atan(w) + w * tau - math.pi) / (1 / (1 + w * w) + tau) end
  T.rel(m1.wpc, w, 1e-9)
  T.rel(m1.gm, math.sqrt(1 + w * w) / 2, 1e-9)
  T.rel(m1.dm + tau, fd.delay_margin({{-1}}, {{-2}}, {tau_max = 2}), 1e-8)
  T.eq(m1.stable, true)
  T.eq(P:margin {tau = 1.5}.stable, false)  -- beyond the delay margin 1.209 s
  T.err("unknown field 'delay'", P.margin, P, {delay = 1})
  T.err("margin: tau is -1, expected a delay >= 0 s", P.margin, P, {tau = -1})
  T.err("margin: input is 'x', expected an input name (u1)", P.margin, P, {input = "x"})
end)

test("margin: crossovers of a sharp resonance inside one log cell (xval seed 3 case 357)", function()
  -- poles -1e-4 +- 10i (zeta 1e-5): both crossovers of the resonance lie
  -- within a few 1e-4 rad/s, far inside one cell of the 400-per-decade log
  -- grid (0.058 rad/s at 10), which found neither.  Expected values: mpmath
  -- (50 digits): poles, zeros and gain of L, every crossover bracketed by a
  -- subdivision on which each factor's log-magnitude and phase are monotone,
  -- then bisection.  Tolerance 1e-8: w to 1e-13 times d ln L / d ln w ~ 1/zeta.
  -- (0.002 / (s^2 + 2e-4 s + 100) + 0.5) e^{-0.22 s}
  local P = fd.ss {A = {{0, 1}, {-100, -2e-4}}, B = {{0}, {1}}, C = {{0.002, 0}}, D = {{0.5}}}
  local m = P:margin {tau = 0.22, w = {0.1, 1000}}
  T.rel(m.gm, 0.84299259321744802, 1e-8)
  T.rel(m.wpc, 9.9999793443210176, 1e-12)
  T.rel(m.pm, -0.33050209019476207, 1e-8)
  T.rel(m.wgc, 10.000021524776468, 1e-12)
  T.rel(m.dm, 0.064294036128176441, 1e-8)
  T.rel(m.wdm, 9.999845138667931, 1e-12)
  -- tau = 0 (as seed 1 N 200 case 162): -6e-5 s / (s^2 + 2e-4 s + 100) + 1 / (s + 1),
  -- phase crossovers at 10.0000377 (gm 3.956) and 10.000265 (gm 36.47), no gain crossover
  local Q = fd.ss {A = {{0, 1, 0}, {-100, -2e-4, 0}, {0, 0, -1}}, B = {{0}, {1}, {1}},
    C = {{0, -6e-5, 1}}}
  local q = Q:margin {w = {0.1, 1000}}
  T.rel(q.gm, 3.9560006318768828, 1e-8)
  T.rel(q.wpc, 10.00003769193339, 1e-12)
  T.eq(q.wgc ~= q.wgc, true)
end)

test("freqresp of a pure delay: phase -w tau (exact, through margin)", function()
  -- L = 1/(s/100 + 1) e^{-s tau}: at the gain crossover |L| = 1 only at w = 0,
  -- so take 10 / (s + 1): wgc = sqrt 99, pm = pi - atan(sqrt 99) - sqrt(99) tau
  local P = fd.ss {A = {{-1}}, B = {{1}}, C = {{10}}}
  for _, tau in ipairs {0, 0.01, 0.1} do
    local m = P:margin {tau = tau}
    T.rel(m.pm, math.pi - math.atan(math.sqrt(99)) - math.sqrt(99) * tau, 1e-10, "tau " .. tau)
  end
end)

test("bode, nyquist, nichols, sigma: data, grids, plots, options", function()
  -- first order 10 / (s + 10): -3.01 dB and -45 deg at 10 rad/s
  local sys = fd.ss {A = {{-10}}, B = {{10}}, C = {{1}}}
  local b = sys:bode {w = {10, 1e4}}
  T.near(b.mag_db[1], -10 * math.log(2, 10), 1e-12)
  T.near(b.phase_deg[1], -45, 1e-12)
  -- automatic grid: one decade beyond the pole at 10 -> 1 .. 100 rad/s
  local auto = sys:bode {}
  T.eq(#auto.w, 1000)
  T.rel(auto.w[1], 1, 1e-15); T.rel(auto.w[1000], 100, 1e-14)
  local ny = sys:nyquist {w = {10}}
  T.near(ny.re[1], 0.5, 1e-15); T.near(ny.im[1], -0.5, 1e-15)
  local ni = sys:nichols {w = {10}}
  T.near(ni.phase_deg[1], -45, 1e-12)
  -- singular values of diag(1/(s+1), 2/(s+2)) at w = 0: 1, 1 ... at w = 2: 2/sqrt 8, 1/sqrt 5
  local d = fd.ss {A = {{-1, 0}, {0, -2}}, B = {{1, 0}, {0, 2}}, C = {{1, 0}, {0, 1}}}
  local sg = d:sigma {w = {2}}
  T.rel(sg.sv[1][1], 2 / math.sqrt(8), 1e-14); T.rel(sg.sv[2][1], 1 / math.sqrt(5), 1e-14)
  -- plots: a preview text and an SVG file
  local text = sys:bode {plot = true, quiet = true, size = {60, 24}}
  T.ok(text.file:find("phase", 1, true))
  local f = os.tmpname() .. ".svg"
  T.eq(sys:nyquist {file = f}.file, f)
  local h = io.open(f); local svg = h:read("a"); h:close(); os.remove(f)
  T.ok(svg:find("<svg", 1, true))
  T.err("unknown field 'omega'", sys.bode, sys, {omega = {1}})
  T.err("bode: plot is 3, expected true", sys.bode, sys, {plot = 3})
  T.err("nothing: sigma is of the whole G", d.sigma, d, {input = 1})
end)
