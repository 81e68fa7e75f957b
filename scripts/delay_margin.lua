-- scripts/delay_margin.lua: how much sensing delay can the paper's attitude
-- loop take?  For the linear closed loop dx/dt = A x(t) + B K x(t - tau)
-- (attitude model, Eqs. 6-8; gains k2 = k4 = k6 = k, k1 = k3 = k5 = kr):
--   1. the largest stable delay tau* and the crossing frequency (Chebyshev
--      collocation of the delay equation + bisection);
--   2. the rightmost characteristic roots at a few delays;
--   3. a check in the time domain: nonlinear 3-DOF runs with the sensed state
--      delayed by 0.8 tau* and 1.2 tau* (and optionally saturated controls),
--      whose peak rates decay and grow.
--   flapdyn scripts/delay_margin.lua [k=-1] [kr=0] [sat_deg=0] [--csv] [--quick]
local fd = flapdyn
local p = fd.params {
  "Delay margin of the attitude loop (linear roots and nonlinear runs).",
  k = {-1, "angle gains k2 = k4 = k6", unit = "rad/rad"},
  kr = {0, "rate gains k1 = k3 = k5", unit = "rad/(rad/s)"},
  insect = {"paper", "insect preset"},
  tau_max = {0.05, "largest delay searched", unit = "s", min = 1e-6},
  sat_deg = {0, "control saturation |c| <= sat in the nonlinear runs (0: none)", unit = "deg", min = 0},
  t = {1, "nonlinear run length", unit = "s", min = 1e-3},
}
if p.quick then p.t = math.min(p.t, 0.3) end

local ins = fd.insect(p.insect)
local sys = ins:attitude_model()
local K = {k1 = p.kr, k2 = p.k, k3 = p.kr, k4 = p.k, k5 = p.kr, k6 = p.k}
local tau, omega = sys:delay_margin(K, {tau_max = p.tau_max})

local rows = {}
local taus = {0}
if tau > 0 and tau < math.huge then taus = {0, 0.5 * tau, tau, 1.5 * tau} end
for _, tt in ipairs(taus) do
  local r = sys:delay_roots(K, tt, {count = 4})
  for i = 1, #r do
    rows[#rows + 1] = {tau = tt, root = i, re = r[i].re, im = r[i].im}
  end
end

local runs = {}
if tau > 0 and tau < math.huge then
  local sat
  if p.sat_deg > 0 then sat = {dPhi_deg = p.sat_deg, dTheta_deg = p.sat_deg, barPhi_deg = p.sat_deg} end
  for _, f in ipairs {0.8, 1.2} do
    local tr = fd.simulate {body = ins, omega0 = {1, 1, 1}, t = p.t, n = 2001, K = K, delay = f * tau,
      saturation = sat, rtol = 1e-9, atol = 1e-12}
    -- peak |omega| over the first and the last fifth of the run
    local n = #tr.t
    local function peak(a, b)
      local m = 0
      for i = a, b do m = math.max(m, math.abs(tr.p[i]), math.abs(tr.q[i]), math.abs(tr.r[i])) end
      return m
    end
    runs[#runs + 1] = {delay_factor = f, delay = f * tau, peak_first = peak(1, n // 5),
      peak_last = peak(n - n // 5, n)}
  end
end

-- --csv/--json on standard output hold one result (flapdyn(1) OUTPUT): the
-- other results only as text or in files (-o DIR)
local one = (p.csv or p.json) and not p.out
fd.emit(p, {
  name = "delay_margin",
  title = ("Largest stable sensing delay of the attitude loop (k = %g, kr = %g): tau* = %.6g ms at omega = %.6g rad/s")
    :format(p.k, p.kr, tau * 1e3, omega or 0 / 0),
  columns = {"tau", "root", "re", "im"}, units = {tau = "s", re = "1/s", im = "rad/s"}, rows = rows,
  meta = {tau_crit = tau, omega = omega, k = p.k, kr = p.kr, insect = p.insect},
})
if #runs > 0 and not one then
  fd.emit(p, {
    name = "delay_runs",
    title = "Nonlinear 3-DOF runs with delayed feedback (omega0 = (1, 1, 1) rad/s): peak |rate| early vs late",
    columns = {"delay_factor", "delay", "peak_first", "peak_last"},
    units = {delay = "s", peak_first = "rad/s", peak_last = "rad/s"}, rows = runs,
  })
end
