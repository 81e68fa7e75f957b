-- scripts/wingbeat_vs_averaged.lua: is the stroke-averaged model good enough?
--
-- 1. Disturbance response: the 6-DOF body of the trimmed insect with the
--    instantaneous blade-element loads of both wings (wingbeat-resolved),
--    against the same body with stroke-averaged blade-element loads (nonlinear
--    averaged) and with the stroke-averaged derivatives (the paper's model),
--    after the same disturbance of the rates, in closed loop on the attitude
--    angles (paper's gains k2 = k4 = k6 = k), and with the linearisation of the
--    derivative model at hover (exact matrix exponential).  The resolved run starts on its
--    periodic hover orbit; its perturbation is x(t) - x_ref(t), x_ref the
--    undisturbed resolved run, sampled once per wingbeat.
-- 2. Floquet: multipliers and exponents of the resolved model linearised
--    along its periodic orbit, beside the eigenvalues of the averaged model,
--    as the flapping frequency is raised by a factor s with the mean forces
--    held fixed (chord / s^2, so lift ~ cbar n^2 stays = weight).
--   flapdyn scripts/wingbeat_vs_averaged.lua [beats=200] [p0=1] [q0=1] [k=-1] [--csv] [--quick]
local fd = flapdyn
local p = fd.params {
  "Wingbeat-resolved vs stroke-averaged flight: disturbance response and Floquet exponents.",
  beats = {200, "wingbeats simulated", type = "integer", min = 1},
  p0 = {1, "initial roll-rate disturbance", unit = "rad/s"},
  q0 = {1, "initial pitch-rate disturbance", unit = "rad/s"},
  r0 = {0, "initial yaw-rate disturbance", unit = "rad/s"},
  k = {-1, "attitude gain k2 = k4 = k6 (angle feedback)", unit = "rad/rad"},
  insect = {"paper", "insect preset"},
  scales = {{1, 2, 4, 8}, "frequency factors s of the Floquet table", type = "list"},
  every = {20, "print every N-th wingbeat", type = "integer", min = 1},
}
if p.quick then p.beats, p.scales, p.every = math.min(p.beats, 10), {1}, 5 end

local base = fd.insect(p.insect)
local ins, trim = base:trim()
if not p.quiet then io.stderr:write(tostring(trim), "\n") end
local n = ins.n
local Tb = 1 / n
local K = {k2 = p.k, k4 = p.k, k6 = p.k}
local tend = p.beats * Tb

-- 1. disturbance response --------------------------------------------------
local fl = fd.floquet_wingbeat(ins)
local orbit = fl.orbit
local x0 = {}
for i = 1, 12 do x0[i] = orbit[i] end
x0[7], x0[8], x0[9] = x0[7] + p.p0, x0[8] + p.q0, x0[9] + p.r0
local opts = {rtol = 1e-10, atol = 1e-13}
local function run6(spec)
  for k, v in pairs(opts) do spec[k] = spec[k] or v end
  spec.body, spec.K = ins, K
  return fd.simulate6(spec)
end
local ref = run6 {x0 = orbit, t = tend + Tb / 2, loads = "wingbeat", per_beat = true}
local res = run6 {x0 = x0, t = tend + Tb / 2, loads = "wingbeat", per_beat = true}
local times = ref.t
local dx0 = {0, 0, 0, 0, 0, 0, p.p0, p.q0, p.r0, 0, 0, 0}
-- the stroke-averaged blade-element loads cost a full stroke quadrature per
-- evaluation: a looser tolerance (its error is far below the differences)
local avg = run6 {x0 = dx0, t = times, loads = "bem_average", rtol = 1e-8, atol = 1e-11}
local der = run6 {x0 = dx0, t = times, loads = "derivatives"}

-- the linear averaged model: the derivative model linearised at hover
-- (12 states, the order of flapdyn.simulate6), closed loop, exact exponential
local d = ins:derivatives()
local m, g = ins.mass, ins.g
local I = ins:inertia():totable()
local a, b, c = I[1], I[2], I[3]
local det = a[1] * (b[2] * c[3] - b[3] * c[2]) - a[2] * (b[1] * c[3] - b[3] * c[1]) + a[3] * (b[1] * c[2] - b[2] * c[1])
local Ii = {
  {(b[2] * c[3] - b[3] * c[2]) / det, (a[3] * c[2] - a[2] * c[3]) / det, (a[2] * b[3] - a[3] * b[2]) / det},
  {(b[3] * c[1] - b[1] * c[3]) / det, (a[1] * c[3] - a[3] * c[1]) / det, (a[3] * b[1] - a[1] * b[3]) / det},
  {(b[1] * c[2] - b[2] * c[1]) / det, (a[2] * c[1] - a[1] * c[2]) / det, (a[1] * b[2] - a[2] * b[1]) / det}}
local A = fd.zeros(12)
local B = fd.zeros(12, 3)
for i = 1, 3 do A[i][3 + i] = 1; A[9 + i][6 + i] = 1 end -- position and angle kinematics
A[4][4], A[4][11] = d.Xu / m, g
A[5][5], A[5][10] = d.Yv / m, -g
A[6][6] = d.Zw / m
local mom_v = {{0, d.Lv, 0}, {d.Mu, 0, 0}, {0, 0, 0}}   -- moments per (u, v, w)
local mom_w = {{d.Lp, 0, 0}, {0, d.Mq, 0}, {0, 0, d.Nr}} -- per (p, q, r)
local mom_c = {{d.L_dPhi, 0, 0}, {0, 0, d.M_barPhi}, {0, d.N_dTheta, 0}} -- per (dPhi, dTheta, barPhi)
for i = 1, 3 do
  for j = 1, 3 do
    local sv, sw, sc = 0, 0, 0
    for k = 1, 3 do
      sv = sv + Ii[i][k] * mom_v[k][j]
      sw = sw + Ii[i][k] * mom_w[k][j]
      sc = sc + Ii[i][k] * mom_c[k][j]
    end
    A[6 + i][3 + j], A[6 + i][6 + j], B[6 + i][j] = sv, sw, sc
  end
end
local sys12 = fd.ss {A = A, B = B, states = fd.STATES12, inputs = {"dPhi", "dTheta", "barPhi"}}
local K12 = fd.zeros(3, 12)
local k6 = fd.paper_gains(K)
for i = 1, 3 do for j = 1, 6 do K12[i][6 + j] = k6[i][j] end end
local lin = sys12:feedback(K12):initial(dx0, times)

local deg = fd.deg
local rows = {}
local maxd = {bem_average = {}, derivatives = {}, linear = {}}
local show = {"u", "w", "q", "theta", "v", "p", "r", "phi"} -- the hover model's order (Eq. 4)
for k = 1, #times do
  local row = {beat = k - 1, t = times[k]}
  for _, s in ipairs(show) do
    local d = res[s][k] - ref[s][k]
    row[s] = d
    for name, tr in pairs {bem_average = avg, derivatives = der, linear = lin} do
      local e = math.abs(d - tr[s][k])
      maxd[name][s] = math.max(maxd[name][s] or 0, e)
    end
  end
  row.theta_avg, row.theta_der = avg.theta[k], der.theta[k]
  row.phi_avg, row.phi_der = avg.phi[k], der.phi[k]
  rows[#rows + 1] = row
end

local units = {t = "s", u = "m/s", w = "m/s", v = "m/s", q = "rad/s", p = "rad/s", r = "rad/s",
  theta = "rad", phi = "rad", theta_avg = "rad", theta_der = "rad", phi_avg = "rad", phi_der = "rad"}
local cols = {"beat", "t", "u", "w", "q", "theta", "v", "p", "r", "phi", "theta_avg", "theta_der", "phi_avg", "phi_der"}
-- --csv/--json on standard output hold one result (flapdyn(1) OUTPUT): the
-- other results only as text or in files (-o DIR)
local one = (p.csv or p.json) and not p.out
fd.emit(p, {
  name = "wingbeat_response", columns = cols, units = units,
  rows = (p.csv or p.json) and rows or (function()
    local sub = {}
    for i, r in ipairs(rows) do if (i - 1) % p.every == 0 or i == #rows then sub[#sub + 1] = r end end
    return sub
  end)(),
  title = ("Disturbance (p, q, r) = (%g, %g, %g) rad/s, n = %.4g Hz, %d wingbeats: resolved perturbation "
    .. "(sampled at the start of each beat) and averaged models (_avg blade-element, _der derivatives)")
    :format(p.p0, p.q0, p.r0, n, p.beats),
  meta = {insect = p.insect, n = n, beats = p.beats, k = p.k},
})

local diff = {}
for _, s in ipairs(show) do
  diff[#diff + 1] = {state = s, unit = units[s], bem_average = maxd.bem_average[s],
    derivatives = maxd.derivatives[s], linear = maxd.linear[s]}
end
if not one then fd.emit(p, {
  name = "wingbeat_difference", columns = {"state", "unit", "bem_average", "derivatives", "linear"},
  rows = diff,
  title = ("Largest |resolved - averaged| over %d wingbeats (per-beat samples): bem_average = nonlinear "
    .. "stroke-averaged blade-element loads, derivatives = the derivative model (nonlinear body), "
    .. "linear = its linearisation at hover (exact exponential)"):format(p.beats),
})
end

-- 2. Floquet exponents vs averaged eigenvalues ------------------------------
local frows = {}
for _, s in ipairs(p.scales) do
  local insS = s == 1 and ins or ins:with {n = n * s, cbar = ins.cbar / (s * s)}
  local r = s == 1 and fl or fd.floquet_wingbeat(insS)
  for i = 1, 8 do
    local e, a = r.exponents[i], r.averaged[i]
    frows[#frows + 1] = {s = s, n = insS.n, mode = i, mu_re = r.multipliers[i].re,
      mu_im = r.multipliers[i].im, exp_re = e.re, exp_im = e.im, avg_re = a.re, avg_im = a.im,
      diff = (e - a):abs()}
  end
end
if not one then fd.emit(p, {
  name = "floquet_vs_averaged",
  columns = {"s", "n", "mode", "mu_re", "mu_im", "exp_re", "exp_im", "avg_re", "avg_im", "diff"},
  units = {n = "Hz", exp_re = "1/s", exp_im = "1/s", avg_re = "1/s", avg_im = "1/s", diff = "1/s"},
  rows = frows,
  title = "Floquet exponents of the resolved model vs eigenvalues of the stroke-averaged model "
    .. "(frequency x s, chord / s^2: mean forces fixed)",
})
end
