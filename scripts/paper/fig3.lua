-- scripts/paper/fig3.lua: the paper's Fig. 3 -- passive body rotation after an
-- initial angular velocity about (A) roll, (B) pitch, (C) yaw and (D) a mixed
-- disturbance (5, -5, 5) rad/s (spec section 7), nonlinear 3-DOF (Euler's
-- equations with Ixz, ZYX Euler angles; solid) and linear attitude model
-- A_a (dashed), over 2 s.
--   flapdyn scripts/paper/fig3.lua [rate=10] [t=2] [plot=fig3.svg] [--csv] [-o DIR] [--quick]
-- Prints the final angles beside the linear closed form -D^-1 I_b w0; writes
-- the four-panel figure (gnuplot, SVG or PNG by the name); --csv also gives
-- the time series (tables fig3_A ... fig3_D: t, nonlinear and linear rates
-- and angles; files DIR/fig3_A.csv ... with -o DIR, else on stdout).
local fd = flapdyn
local p = fd.params {
  "Fig. 3: passive body rotation after an initial angular velocity (nonlinear and linear).",
  rate = {10, "initial angular velocity of cases A-C", unit = "rad/s", min = 0},
  t = {2, "simulated time", unit = "s", min = 1e-6},
  n = {2001, "output points", type = "integer", min = 2},
  rtol = {1e-12, "relative tolerance (rk8pd)", min = 1e-15},
  atol = {1e-15, "absolute tolerance", min = 0},
  insect = {"paper", "insect preset (flapdyn.insect name)"},
  plot = {"fig3.svg", "figure file (.svg or .png; 'none' to skip)"},
}
if p.quick then p.t, p.n = math.min(p.t, 0.5), math.min(p.n, 201) end

local ins = fd.insect(p.insect)
local w = p.rate
local cases = {
  {"A", "Roll", {w, 0, 0}}, {"B", "Pitch", {0, w, 0}}, {"C", "Yaw", {0, 0, w}},
  {"D", "Mixed (5, -5, 5) rad/s", {5, -5, 5}},
}
local I = ins:inertia()
local d = ins:derivatives()
local Lp, Mq, Nr = d.Lp, d.Mq, d.Nr

local rows, panels = {}, {}
local deg = fd.deg
local names = {"phi", "theta", "psi"}
for _, c in ipairs(cases) do
  local w0 = c[3]
  local nl = fd.simulate {body = ins, omega0 = w0, t = p.t, n = p.n, rtol = p.rtol, atol = p.atol}
  local li = fd.simulate {body = ins, omega0 = w0, t = p.t, n = p.n, form = "linear", rtol = p.rtol, atol = p.atol}
  -- closed form of the linear model's final attitude: -D^-1 I_b w0
  local Iw = {}
  for i = 1, 3 do Iw[i] = I[i][1] * w0[1] + I[i][2] * w0[2] + I[i][3] * w0[3] end
  local cf = {-Iw[1] / Lp, -Iw[2] / Mq, -Iw[3] / Nr}
  local fn, fl = nl:final(), li:final()
  for k, s in ipairs(names) do
    rows[#rows + 1] = {case = c[1], angle = s, nonlinear_deg = deg(fn[s]), linear_deg = deg(fl[s]),
      closed_form_deg = deg(cf[k])}
  end
  local series = {}
  local labels = {phi = "{/Symbol f}", theta = "{/Symbol q}", psi = "{/Symbol y}"}
  local colors = {phi = "#1f5fbf", theta = "#c0392b", psi = "#2e8b3a"}
  for _, s in ipairs(names) do
    local yn, yl = {}, {}
    local tt = {}
    local stride = math.max(1, math.ceil(#nl.t / 500)) -- at most ~500 points per curve
    for i = 1, #nl.t, stride do
      tt[#tt + 1] = nl.t[i]
      yn[#yn + 1], yl[#yl + 1] = deg(nl[s][i]), deg(li[s][i])
    end
    series[#series + 1] = {x = tt, y = yn, label = labels[s] .. " nonlinear", color = colors[s]}
    series[#series + 1] = {x = tt, y = yl, label = labels[s] .. " linear", dash = true, color = colors[s]}
  end
  panels[#panels + 1] = {series = series, title = c[1] .. ") " .. c[2], xlabel = "t (s)",
    ylabel = "angle (deg)", key = "outside right"}
  if p.out then -- the time series: files (stdout holds one result)
    local ts_rows = {}
    for i = 1, #nl.t do
      local r = {t = nl.t[i]}
      for _, s in ipairs {"p", "q", "r", "phi", "theta", "psi"} do
        r[s] = nl[s][i]
        r[s .. "_lin"] = li[s][i]
      end
      ts_rows[i] = r
    end
    local cols, units = {"t"}, {t = "s"}
    for _, suffix in ipairs {"", "_lin"} do
      for _, s in ipairs {"p", "q", "r", "phi", "theta", "psi"} do
        cols[#cols + 1] = s .. suffix
        units[s .. suffix] = (s == "p" or s == "q" or s == "r") and "rad/s" or "rad"
      end
    end
    fd.emit(p, {name = "fig3_" .. c[1], columns = cols, units = units, rows = ts_rows,
      title = "Fig. 3" .. c[1] .. " time series (_lin: linear model)",
      meta = {case = c[2], omega0 = w0, t = p.t}})
  end
end

fd.emit(p, {
  name = "fig3_final", title = ("Fig. 3: attitude at t = %g s after the disturbance (deg)"):format(p.t),
  columns = {"case", "angle", "nonlinear_deg", "linear_deg", "closed_form_deg"},
  units = {nonlinear_deg = "deg", linear_deg = "deg", closed_form_deg = "deg"},
  rows = rows,
  meta = {insect = p.insect, rate = w, t = p.t, rtol = p.rtol, atol = p.atol,
    note = "closed form = final attitude of the linear model, -D^-1 I_b w0 (spec section 7)"},
})
if p.plot ~= "none" then
  local file = p.plot
  if p.out and not file:find("/", 1, true) then file = p.out .. "/" .. file end
  fd.plot {panels = panels, layout = {2, 2}, file = file,
    title = "Passive body rotation (solid: nonlinear, dashed: linear)"}
  if not p.quiet then io.stderr:write("flapdyn: wrote ", file, "\n") end
end
