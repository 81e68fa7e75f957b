-- scripts/yaw_control.lua: a delayed PD yaw law on the paper's attitude
-- model (Eqs. 6-8 with the numbers of Eq. 1 and Tables 3-4, the model of
-- Table 5), in the style of fruit-fly yaw-control studies (a sensing delay
-- of a few ms between the halteres / eyes and the wing stroke):
--     dTheta(t) = -(kd r(t - tau) + kp psi(t - tau))      (k5 = -kd, k6 = -kp)
-- with roll and pitch held by the Table 5 angle gains k2 = k4 (undelayed:
-- their modes are slower than 1 1/s, where a few ms of delay is < 0.1 deg).
-- Output: the loop's gain and phase margins, crossover frequencies and
-- delay margin (sys:margin, exact e^{-s tau}), the delay margin of the same
-- loop from the characteristic roots (flapdyn.delay_margin) as a check,
-- the step response to a yaw command psi_ref, and a figure (Bode plot of the
-- loop gain with the delay, and the step response).
--   flapdyn scripts/yaw_control.lua [kp=0.06] [kd=0.003] [tau=0.005] [psi_ref_deg=10]
--                                    [plot=yaw_control.svg] [--csv] [-o DIR] [--quick]
local fd = flapdyn
local p = fd.params {
  "Delayed PD yaw control of the attitude model: Bode plot, margins, step response.",
  kp = {0.06, "yaw angle gain (dTheta per rad of psi; k6 = -kp)", unit = "rad/rad", min = 0},
  kd = {0.003, "yaw rate gain (dTheta per rad/s of r; k5 = -kd)", unit = "rad/(rad/s)", min = 0},
  tau = {0.005, "sensing delay", unit = "s", min = 0},
  k_rp = {-1e-4, "roll and pitch angle gains k2 = k4 (Table 5)", unit = "rad/rad"},
  psi_ref_deg = {10, "yaw step command", unit = "deg"},
  t = {0.5, "step response length", unit = "s", min = 1e-3},
  plot = {"yaw_control.svg", "figure file (.svg or .png; 'none' to skip)"},
}
if p.kp == 0 and p.kd == 0 then
  io.stderr:write("yaw_control: kp and kd are both 0: there is no loop to analyse\n")
  os.exit(2)
end
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
local sys = dofile(here .. "/paper/attitude_typed.lua")(fd)

-- the plant of the yaw loop: roll/pitch closed, output y = kd r + kp psi,
-- loop closed by dTheta = -y(t - tau) (margin's negative-feedback convention)
local inner = sys:feedback {k2 = p.k_rp, k4 = p.k_rp}
local loop = fd.ss {A = inner:A(), B = inner:B(), C = {{0, 0, p.kd, 0, 0, p.kp}}, outputs = {"y_pd"},
  states = sys.states, inputs = sys.inputs, name = "yaw PD loop"}
local mg = loop:margin {input = "dTheta", output = "y_pd", tau = p.tau}
-- the same loop in the time domain: dx/dt = A x + A1 x(t - tau), A1 = -b c
local b = inner:B()
local A1 = fd.matrix(6, 6, 0)
for i = 1, 6 do
  A1[i][3] = -b[i][2] * p.kd
  A1[i][6] = -b[i][2] * p.kp
end
local tau_roots = fd.delay_margin(inner:A(), A1, {tau_max = math.max(1, 10 * p.tau)})

-- Bode plot of L(jw) = G(jw) e^{-jw tau} on an automatic grid
local bode = loop:bode {input = "dTheta", output = "y_pd", n = p.quick and 200 or 1000}
local ph = {}
for k, w in ipairs(bode.w) do ph[k] = bode.phase_deg[k] - w * p.tau * 180 / math.pi end

-- step response of the yaw command: dTheta = kp (psi_ref - psi) - kd r, delayed
-- measurements; the linear model integrated with the delay (flapdyn.simulate)
local psi_ref = p.psi_ref_deg * math.pi / 180
local body = {Ixx = 0.3058e-12, Iyy = 0.5060e-12, Izz = 0.3058e-12, Ixz = 0.1913e-12,
  Lp = -7.55e-12, Mq = -3.77e-12, Nr = -26.55e-12, L_dPhi = 1.22e-8, M_barPhi = 1.63e-8, N_dTheta = 1.63e-8}
local tr = fd.simulate {body = body, form = "linear", t = p.t, n = p.quick and 201 or 1001,
  K = {k2 = p.k_rp, k4 = p.k_rp, k5 = -p.kd, k6 = -p.kp}, c0 = {0, p.kp * psi_ref, 0},
  delay = p.tau, rtol = 1e-9, atol = 1e-12}
local psi_deg, peak = {}, 0
for k = 1, #tr.t do
  psi_deg[k] = tr.psi[k] * 180 / math.pi
  peak = math.max(peak, psi_deg[k])
end
local final = psi_deg[#psi_deg]

local rows = {{kp = p.kp, kd = p.kd, tau = p.tau, gm = mg.gm, gm_db = mg.gm_db, wpc = mg.wpc,
  pm_deg = mg.pm_deg, wgc = mg.wgc, dm = mg.dm, tau_crit = tau_roots, stable = mg.stable and 1 or 0,
  psi_peak_deg = peak, psi_final_deg = final}}
fd.emit(p, {
  name = "yaw_control",
  title = ("Delayed PD yaw loop (kp = %g, kd = %g, tau = %g ms): GM %.2f dB at %.4g rad/s, PM %.2f deg at %.4g rad/s, "
    .. "delay margin %.4g ms more (delay_margin: tau* = %.4g ms)")
    :format(p.kp, p.kd, p.tau * 1e3, mg.gm_db, mg.wpc, mg.pm_deg, mg.wgc, mg.dm * 1e3, tau_roots * 1e3),
  columns = {"kp", "kd", "tau", "gm", "gm_db", "wpc", "pm_deg", "wgc", "dm", "tau_crit", "stable",
    "psi_peak_deg", "psi_final_deg"},
  units = {kp = "rad/rad", kd = "rad/(rad/s)", tau = "s", gm_db = "dB", wpc = "rad/s", pm_deg = "deg",
    wgc = "rad/s", dm = "s", tau_crit = "s", psi_peak_deg = "deg", psi_final_deg = "deg"},
  rows = rows,
  meta = {convention = "dTheta = -(kd r + kp psi)(t - tau); margins of L = G e^{-s tau}",
    note = "tau + dm = tau_crit (frequency domain vs characteristic roots)"},
})

if p.plot ~= "none" then
  local file = p.plot
  if p.out and not file:find("/", 1, true) then file = p.out .. "/" .. file end
  local wl = {bode.w[1], bode.w[#bode.w]}
  fd.plot {file = file, layout = {3, 1}, size = {640, 900},
    title = ("Yaw PD loop, kp = %g, kd = %g, tau = %g ms: GM %.1f dB, PM %.1f deg"):format(
      p.kp, p.kd, p.tau * 1e3, mg.gm_db, mg.pm_deg),
    panels = {
      {series = {{x = bode.w, y = bode.mag_db, label = "|L(jw)|"}, {x = wl, y = {0, 0}, label = "0 dB", dash = true}},
        xlabel = "w (rad/s)", ylabel = "|L| (dB)", logx = true, title = "loop gain magnitude"},
      {series = {{x = bode.w, y = ph, label = "arg L with delay"},
          {x = bode.w, y = bode.phase_deg, label = "without delay", dash = true},
          {x = wl, y = {-180, -180}, label = "-180 deg", dash = true}},
        xlabel = "w (rad/s)", ylabel = "phase (deg)", logx = true, title = "loop gain phase", key = "bottom left"},
      {series = {{x = tr.t, y = psi_deg, label = "psi"},
          {x = {0, p.t}, y = {p.psi_ref_deg, p.psi_ref_deg}, label = "command", dash = true}},
        xlabel = "t (s)", ylabel = "psi (deg)", title = "step response to a yaw command"},
    }}
  if not p.quiet then io.stderr:write("flapdyn: wrote ", file, "\n") end
end
