-- flapdyn.models: hover (8-state) and attitude (6-state) model builders (Eqs. 4, 6-8).
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local M = {}
local error = base.error -- usage errors at the user's line
local doc, matrix, isnum, set = base.doc, core.matrix, base.isnum, base.set

local checkspec = base.check_options

local function field(fname, t, key, default, expect)
  local v = t[key]
  if v == nil then return default end
  if not isnum(v) then
    error(("%s: %s is %s, expected %s"):format(fname, key,
      type(v) == "string" and ("'" .. v .. "'") or tostring(v), expect or "a finite number"), 3)
  end
  return v
end



------------------------------------------------------------ inertia
-- C-constants of Eq. 5 from Ixx, Izz, Ixz (I_b = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]]).
local function cconst(fname, t)
  local Ixx, Iyy, Izz, Ixz = t.Ixx, t.Iyy, t.Izz, t.Ixz
  if t.C1 or t.C2 or t.C3 or t.C4 then
    local c = {}
    for _, k in ipairs {"C1", "C2", "C3", "C4"} do
      c[k] = field(fname, t, k, nil)
      if c[k] == nil then error(("%s: %s is missing (give all of C1..C4, or Ixx, Iyy, Izz, Ixz)"):format(fname, k), 3) end
    end
    return c
  end
  for _, k in ipairs {"Ixx", "Iyy", "Izz"} do
    local v = field(fname, t, k, nil, "a positive moment of inertia in kg m^2")
    if v == nil or v <= 0 then
      error(("%s: %s is %s, expected a positive moment of inertia in kg m^2"):format(fname, k, tostring(t[k])), 3)
    end
  end
  Ixz = field(fname, t, "Ixz", 0, "a product of inertia in kg m^2")
  local det = Ixx * Izz - Ixz * Ixz
  if not (det > 0) then
    error(("%s: Ixx*Izz - Ixz^2 is %g, expected > 0 (a positive definite inertia)"):format(fname, det), 3)
  end
  return {C1 = Ixz / det, C2 = Ixx / det, C3 = 1 / Iyy, C4 = Izz / det}
end

local att_states = {"p", "q", "r", "phi", "theta", "psi"}
local att_units = {"rad/s", "rad/s", "rad/s", "rad", "rad", "rad"}
local inputs = {"dPhi", "dTheta", "barPhi"}
local input_units = {"rad", "rad", "rad"}

local att_known = set {"Ixx", "Iyy", "Izz", "Ixz", "C1", "C2", "C3", "C4", "Lp", "Mq", "Nr",
  "L_dPhi", "M_barPhi", "N_dTheta", "name"}

--- flapdyn.attitude_model{...}: Eqs. 6-8.
function M.attitude_model(t)
  local fname = "attitude_model"
  checkspec(fname, t, att_known)
  local c = cconst(fname, t)
  local d = {}
  for _, k in ipairs {"Lp", "Mq", "Nr", "L_dPhi", "M_barPhi", "N_dTheta"} do
    d[k] = field(fname, t, k, nil, "a finite number (SI units)")
    if d[k] == nil then error(("%s: %s is missing, expected a number (SI units)"):format(fname, k), 2) end
  end
  local C1, C2, C3, C4 = c.C1, c.C2, c.C3, c.C4
  local A = matrix {
    {C4 * d.Lp, 0, C1 * d.Nr, 0, 0, 0},
    {0, C3 * d.Mq, 0, 0, 0, 0},
    {C1 * d.Lp, 0, C2 * d.Nr, 0, 0, 0},
    {1, 0, 0, 0, 0, 0},
    {0, 1, 0, 0, 0, 0},
    {0, 0, 1, 0, 0, 0},
  }
  local B = matrix {
    {C4 * d.L_dPhi, C1 * d.N_dTheta, 0},
    {0, 0, C3 * d.M_barPhi},
    {C1 * d.L_dPhi, C2 * d.N_dTheta, 0},
    {0, 0, 0}, {0, 0, 0}, {0, 0, 0},
  }
  return ss.ss {A = A, B = B, states = att_states, inputs = inputs,
    state_units = att_units, input_units = input_units, name = t.name or "attitude model",
    meta = {kind = "attitude", derivatives = d, C = c, spec = t}}
end

local hover_states = {"u", "w", "q", "theta", "v", "p", "r", "phi"}
local hover_units = {"m/s", "m/s", "rad/s", "rad", "m/s", "rad/s", "rad/s", "rad"}
local lon = {"Xu", "Xw", "Xq", "Zu", "Zw", "Zq", "Mu", "Mw", "Mq"}
local lat = {"Yv", "Yp", "Yr", "Lv", "Lp", "Lr", "Nv", "Np", "Nr"}
local ctl = {"L_dPhi", "M_barPhi", "N_dTheta"}
local hover_known = set {"mass", "g", "l1", "Lv_sign", "nondim", "frame", "name",
  "Ixx", "Iyy", "Izz", "Ixz", "C1", "C2", "C3", "C4"}
for _, k in ipairs(lon) do hover_known[k] = true end
for _, k in ipairs(lat) do hover_known[k] = true end
for _, k in ipairs(ctl) do hover_known[k] = true end

local G0 = base.defaults.g

-- Non-dimensional derivative scales (Sun & Xiong 2005): velocities by U,
-- rates by 1/t (t = c/U unless given), forces by 0.5 rho U^2 S, moments by
-- 0.5 rho U^2 S c.  Everything else (mass, inertia, g, l1, control
-- derivatives) stays SI.
local nondim_known = set {"rho", "U", "S", "c", "t"}
local function dimscale(fname, nd)
  if type(nd) ~= "table" then
    error(("%s: nondim is a %s, expected a table {rho=, U=, S=, c= [, t=]}"):format(fname, type(nd)), 3)
  end
  checkspec(fname .. ": nondim", nd, nondim_known, "nondim")
  for _, k in ipairs {"rho", "U", "S", "c"} do
    if not isnum(nd[k]) or nd[k] <= 0 then
      error(("%s: nondim.%s is %s, expected a positive number (SI)"):format(fname, k, tostring(nd[k])), 3)
    end
  end
  local t = nd.t
  if t == nil then t = nd.c / nd.U
  elseif not isnum(t) or t <= 0 then
    error(("%s: nondim.t is %s, expected a positive reference time in s (default c/U)"):format(fname, tostring(t)), 3)
  end
  local F = 0.5 * nd.rho * nd.U * nd.U * nd.S  -- reference force
  local fv, fr = F / nd.U, F * t                -- force per velocity, per rate
  local mv, mr = fv * nd.c, fr * nd.c           -- moment per velocity, per rate
  return {
    Xu = fv, Xw = fv, Zu = fv, Zw = fv, Yv = fv,          -- N s/m
    Xq = fr, Zq = fr, Yp = fr, Yr = fr,                   -- N s
    Mu = mv, Mw = mv, Lv = mv, Nv = mv,                   -- N s
    Mq = mr, Lp = mr, Lr = mr, Np = mr, Nr = mr,          -- N m s
  }, {rho = nd.rho, U = nd.U, S = nd.S, c = nd.c, t = t}
end

-- frame = "z-down" (x forward, y right, z down, theta nose-up: the frame of
-- most CFD and aircraft texts) -> flapdyn's z-up frame: y -> -y, z -> -z,
-- so w, q, theta, v, r and the forces/moments Y, Z, M, N change sign.  A
-- derivative changes sign when exactly one of (force/moment, variable) does.
local zdown_flip = set {"Xw", "Xq", "Zu", "Mu", "Yp", "Lv", "Lr", "Np", "M_barPhi", "N_dTheta"}

--- flapdyn.hover_model{...}: Eq. 4.
function M.hover_model(t)
  local fname = "hover_model"
  checkspec(fname, t, hover_known)
  local m = field(fname, t, "mass", nil, "a positive mass in kg")
  if m == nil or m <= 0 then
    error(("%s: mass is %s, expected a positive mass in kg"):format(fname, tostring(t.mass)), 2)
  end
  local g = field(fname, t, "g", G0, "the gravitational acceleration in m/s^2")
  local l1 = field(fname, t, "l1", nil, "the hinge height above the CG in m")
  local sign = t.Lv_sign or "frame"
  if sign ~= "frame" and sign ~= "paper" then
    error(("%s: Lv_sign is %s, expected 'frame' (Lv = -l1 Yv) or 'paper' (Lv = +l1 Yv)"):format(
      fname, tostring(sign)), 2)
  end
  local frame = t.frame or "z-up"
  if frame ~= "z-up" and frame ~= "z-down" then
    error(("%s: frame is %s, expected 'z-up' (flapdyn: x forward, y left, z up, theta nose-down) or 'z-down' (x forward, y right, z down, theta nose-up)"):format(
      fname, type(frame) == "string" and ("'" .. frame .. "'") or tostring(frame)), 2)
  end
  local zdown = frame == "z-down"
  local c = cconst(fname, t)
  if zdown then c.C1 = -c.C1 end  -- Ixz = int x z dm changes sign with z
  local scale, ref
  if t.nondim ~= nil then scale, ref = dimscale(fname, t.nondim) end
  local d = {}
  for _, list in ipairs {lon, lat} do
    for _, k in ipairs(list) do
      local v = field(fname, t, k, nil, "a finite number")
      if v ~= nil and scale then v = v * scale[k] end
      if v ~= nil and zdown and zdown_flip[k] then v = -v end
      d[k] = v
    end
  end
  if l1 ~= nil then
    if d.Mu == nil then d.Mu = l1 * (d.Xu or 0) end
    if d.Lv == nil then d.Lv = (sign == "paper" and 1 or -1) * l1 * (d.Yv or 0) end
  end
  for _, list in ipairs {lon, lat} do
    for _, k in ipairs(list) do d[k] = d[k] or 0 end
  end
  for _, k in ipairs(ctl) do
    d[k] = field(fname, t, k, 0, "a finite number (N m/rad)")
    if zdown and zdown_flip[k] then d[k] = -d[k] end
  end
  local C1, C2, C3, C4 = c.C1, c.C2, c.C3, c.C4
  local A = matrix {
    {d.Xu / m, d.Xw / m, d.Xq / m, g, 0, 0, 0, 0},
    {d.Zu / m, d.Zw / m, d.Zq / m, 0, 0, 0, 0, 0},
    {C3 * d.Mu, C3 * d.Mw, C3 * d.Mq, 0, 0, 0, 0, 0},
    {0, 0, 1, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, d.Yv / m, d.Yp / m, d.Yr / m, -g},
    {0, 0, 0, 0, C4 * d.Lv + C1 * d.Nv, C4 * d.Lp + C1 * d.Np, C4 * d.Lr + C1 * d.Nr, 0},
    {0, 0, 0, 0, C1 * d.Lv + C2 * d.Nv, C1 * d.Lp + C2 * d.Np, C1 * d.Lr + C2 * d.Nr, 0},
    {0, 0, 0, 0, 0, 1, 0, 0},
  }
  local B = matrix {
    {0, 0, 0}, {0, 0, 0},
    {0, 0, C3 * d.M_barPhi},
    {0, 0, 0}, {0, 0, 0},
    {C4 * d.L_dPhi, C1 * d.N_dTheta, 0},
    {C1 * d.L_dPhi, C2 * d.N_dTheta, 0},
    {0, 0, 0},
  }
  return ss.ss {A = A, B = B, states = hover_states, inputs = inputs,
    state_units = hover_units, input_units = input_units, name = t.name or "hover model",
    meta = {kind = "hover", derivatives = d, C = c, mass = m, g = g, l1 = l1, Lv_sign = sign,
      frame = frame, nondim = ref, spec = t}}
end


doc(M.attitude_model, "flapdyn.attitude_model", [=[
flapdyn.attitude_model{Ixx=, Iyy=, Izz=, Ixz=, Lp=, Mq=, Nr=, L_dPhi=, M_barPhi=, N_dTheta= [, name]}
  The 6-state attitude model of the paper (Eqs. 6-8): states (p, q, r, phi,
  theta, psi) in rad/s and rad, inputs (dPhi, dTheta, barPhi) in rad.
  Inertia in kg m^2 with I_b = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]] (or
  C1..C4 of Eq. 5 directly); damping derivatives in N m s, control
  derivatives in N m/rad.]=])
doc(M.hover_model, "flapdyn.hover_model", [=[
flapdyn.hover_model{mass=, Iyy=, Ixx=, Izz=, Ixz= [, g=9.80665, l1=, Lv_sign="frame", frame="z-up"], derivatives... [, nondim={rho=,U=,S=,c= [,t=]}]}
  The 8-state hover model (Eq. 4): states (u, w, q, theta, v, p, r, phi).
  Longitudinal derivatives Xu Xw Xq Zu Zw Zq Mu Mw Mq, lateral Yv Yp Yr Lv Lp
  Lr Nv Np Nr (missing ones are 0), control L_dPhi M_barPhi N_dTheta.  With
  l1 (hinge above the CG, m), Mu defaults to l1 Xu and Lv to -l1 Yv (the
  frame-consistent sign; Lv_sign = "paper" gives +l1 Yv).
  frame: the axes the derivatives are typed in; "z-up" is flapdyn's (x fwd,
  y left, z up, theta nose-down), "z-down" that of CFD/aircraft texts (x fwd,
  y right, z down, theta nose-up: Xw Xq Zu Mu Yp Lv Lr Np M_barPhi N_dTheta
  and Ixz change sign).  The model is always in flapdyn's axes.
  nondim: aerodynamic derivatives are non-dimensional (Sun & Xiong 2005):
  velocity U, length c, area S, time t (default c/U), force 0.5 rho U^2 S,
  moment 0.5 rho U^2 S c.  Mass, inertia, g, l1 and the control derivatives
  stay SI; eigenvalues are in 1/s (lambda t is the paper's lambda+).]=])

M._dimscale, M._lon, M._lat, M._ctl, M._zdown_flip = dimscale, lon, lat, ctl, zdown_flip

return M
