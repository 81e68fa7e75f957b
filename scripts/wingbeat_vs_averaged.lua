-- scripts/wingbeat_vs_averaged.lua: is the stroke-averaged model good enough?
--
-- 1. Disturbance response: the 6-DOF body of the trimmed insect with the
--    instantaneous blade-element loads of both wings (wingbeat-resolved),
--    against the same body with stroke-averaged blade-element loads (nonlinear
--    averaged) and with the stroke-averaged derivatives (the paper's model),
--    after the same disturbance of the rates, in closed loop on the attitude
--    angles (paper's gains k2 = k4 = k6 = k).  The resolved run starts on its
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
local n = ins._pack.n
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

local deg = fd.deg
local rows = {}
local maxd = {bem_average = {}, derivatives = {}}
local show = {"u", "w", "q", "theta", "v", "p", "r", "phi"} -- the hover model's order (Eq. 4)
for k = 1, #times do
  local row = {beat = k - 1, t = times[k]}
  for _, s in ipairs(show) do
    local d = res[s][k] - ref[s][k]
    row[s] = d
    for name, tr in pairs {bem_average = avg, derivatives = der} do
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
fd.emit(p.csv and p or nil, {
  name = "wingbeat_response", columns = cols, units = units,
  rows = p.csv and rows or (function()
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
  diff[#diff + 1] = {state = s, unit = units[s], bem_average = maxd.bem_average[s], derivatives = maxd.derivatives[s]}
end
fd.emit(p.csv and p or nil, {
  name = "wingbeat_difference", columns = {"state", "unit", "bem_average", "derivatives"},
  rows = diff,
  title = ("Largest |resolved - averaged| over %d wingbeats (per-beat samples)"):format(p.beats),
})

-- 2. Floquet exponents vs averaged eigenvalues ------------------------------
local frows = {}
for _, s in ipairs(p.scales) do
  local insS = s == 1 and ins or ins:with {n = n * s, cbar = ins._pack.cbar / (s * s)}
  local r = s == 1 and fl or fd.floquet_wingbeat(insS)
  for i = 1, 8 do
    local e, a = r.exponents[i], r.averaged[i]
    frows[#frows + 1] = {s = s, n = insS._pack.n, mode = i, mu_re = r.multipliers[i].re,
      mu_im = r.multipliers[i].im, exp_re = e.re, exp_im = e.im, avg_re = a.re, avg_im = a.im,
      diff = (e - a):abs()}
  end
end
fd.emit(p.csv and p or nil, {
  name = "floquet_vs_averaged",
  columns = {"s", "n", "mode", "mu_re", "mu_im", "exp_re", "exp_im", "avg_re", "avg_im", "diff"},
  units = {n = "Hz", exp_re = "1/s", exp_im = "1/s", avg_re = "1/s", avg_im = "1/s", diff = "1/s"},
  rows = frows,
  title = "Floquet exponents of the resolved model vs eigenvalues of the stroke-averaged model "
    .. "(frequency x s, chord / s^2: mean forces fixed)",
})
