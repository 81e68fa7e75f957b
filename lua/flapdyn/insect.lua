-- flapdyn.insect: the Insect class: built from a checked description
-- (flapdyn.description), mass properties, derivatives, blade-element loads,
-- linearisation, trim, state-space models.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local models = require "flapdyn.models"
local description = require "flapdyn.description"
local M = {}
local error = base.error -- usage errors at the user's line

local doc = base.doc
local pi = math.pi
local rad = base.rad

local Insect = {}
Insect.__index = Insect
Insect.__name = "flapdyn.Insect"
M.Insect = Insect

local PRESETS = {"drosophila", "paper"}
M.presets = PRESETS

---------------------------------------------------------------- building
local copy, showv, num, options, set = description.copy, description.showv, description.num, description.options, base.set
local angle, check_aero, chord_moments = description.angle, description.check_aero, description.chord_moments

-- Check description d (flapdyn.description) and build its engine object once;
-- return an Insect.
local function build(d)
  local ins, pack, raw, via = description.check(d)
  -- the engine object, built and checked once (also validates the aero
  -- table); every method uses it
  local ok, e = pcall(core._insect_new, pack)
  if not ok then
    e = base.clean(e)
    error(e:find("^insect: ") and e or "insect: " .. e, 0)
  end
  ins._ud = e
  description.sanity(raw, via, ins, core._insect_derivs(e).lift)
  return setmetatable(ins, Insect)
end

local function preset(name)
  for _, p in ipairs(PRESETS) do
    if p == name then return copy(require("flapdyn.species." .. name), true) end
  end
  error(("flapdyn.insect: unknown preset '%s', expected one of: %s"):format(name, table.concat(PRESETS, ", ")), 3)
end

M.ellington_r2, M.ellington_r3 = description.ellington_r2, description.ellington_r3
doc(M.ellington_r2, "flapdyn.ellington_r2", "flapdyn.ellington_r2(r1)\n  Ellington (1984) shape relation r2 = 0.929 r1^0.732.")
doc(M.ellington_r3, "flapdyn.ellington_r3", "flapdyn.ellington_r3(r1)\n  Ellington (1984) shape relation r3 = 0.900 r1^0.581.")

function M.insect(x)
  local d
  if type(x) == "string" then
    d = preset(x)
  elseif type(x) == "table" then
    if getmetatable(x) == Insect then return x end
    d = x
  else
    error(("flapdyn.insect: argument is %s, expected a preset name (%s) or a description table"):format(
      showv(x), table.concat(PRESETS, ", ")), 2)
  end
  local ok, ins = pcall(build, d)
  if not ok then error(ins, 2) end
  return ins
end
doc(M.insect, "flapdyn.insect", [[
flapdyn.insect(name | description) -> Insect
  An insect from a preset name ("drosophila", "paper"; see flapdyn.presets)
  or a description table (flapdyn-species(5)): rho, g, mass and/or body
  (ellipsoids), inertia (or Ixx, Iyy, Izz, Ixz), chi0_deg, l1 or hinge, R,
  cbar, r1 [, r2, r3] or chord, rcp, Phi_deg, n, Psi_a_deg (or
  alpha_mid_deg), aero; R_mm, cbar_mm, l1_mm, mass_mg in mm and mg.
  Validated once: an error names the field, its value and what was
  expected; unknown fields are errors.  An implausible value (R > 0.2 m,
  mass > 0.1 kg, n > 2 kHz, lift/weight outside 1e-3..1e3 ...) warns on
  stderr with the likely unit slip ("did you mean R_mm = 13.2?"); not with
  flapdyn.quiet (-q).
  Fields of the result (SI, for reading; change with ins:with): name, rho,
  g, mass, l1, xh, R, cbar, r1, r2, r3, rcp, Phi, n, Psi_a, Ixx, Iyy, Izz,
  Ixz.]])
doc(nil, "flapdyn.presets", "flapdyn.presets\n  The names of the insect presets.")

function Insect:with(changes)
  if getmetatable(self) ~= Insect or type(self._desc) ~= "table" then
    error("Insect:with: self is not an Insect made by flapdyn.insect (use ins:with{...})", 2)
  end
  if type(changes) ~= "table" then
    error(("Insect:with: argument is %s, expected a table of changed fields"):format(showv(changes)), 2)
  end
  local d = copy(self._desc, true)
  local alias = {
    chord = {"cbar", "cbar_mm", "r1", "r2", "r3"}, l1 = {"hinge", "l1_mm"}, hinge = {"l1", "l1_mm"},
    l1_mm = {"l1", "hinge"}, R = {"R_mm"}, R_mm = {"R"}, cbar = {"cbar_mm"}, cbar_mm = {"cbar"},
    mass = {"mass_mg"}, mass_mg = {"mass"},
    Phi = {"Phi_deg"}, Phi_deg = {"Phi"}, chi0 = {"chi0_deg"}, chi0_deg = {"chi0"},
    Psi_a = {"Psi_a_deg", "alpha_mid", "alpha_mid_deg"}, Psi_a_deg = {"Psi_a", "alpha_mid", "alpha_mid_deg"},
    alpha_mid = {"Psi_a", "Psi_a_deg", "alpha_mid_deg"}, alpha_mid_deg = {"Psi_a", "Psi_a_deg", "alpha_mid"},
  }
  if d.chord ~= nil and (changes.cbar ~= nil or changes.cbar_mm ~= nil or changes.r1 ~= nil
    or changes.r2 ~= nil or changes.r3 ~= nil)
    and changes.chord == nil then
    -- a changed moment replaces the chord table by its moments
    local ok, m = pcall(chord_moments, d.chord)
    if ok then d.chord, d.cbar, d.r1, d.r2, d.r3 = nil, m.cbar, m.r1, m.r2, m.r3 end
  end
  -- first drop the aliases of every field given a value, then assign (so
  -- the result does not depend on the order of pairs())
  for k, v in pairs(changes) do
    if v ~= false then
      for _, a in ipairs(alias[k] or {}) do d[a] = nil end
    end
  end
  for k, v in pairs(changes) do
    if (k == "Ixx" or k == "Iyy" or k == "Izz" or k == "Ixz") and type(d.inertia) == "table" then
      d.inertia[k] = v
      goto continue
    end
    if v == false then v = nil end -- false removes a field (back to its default)
    d[k] = copy(v, true)
    ::continue::
  end
  if changes.name == nil then d.name = (self.name or "insect") .. "'" end
  local ok, ins = pcall(build, d)
  if not ok then error(ins, 2) end
  return ins
end
doc(Insect.with, "Insect:with", [[
ins:with{field = value, ...} -> Insect
  A modified copy, re-validated.  Fields as in flapdyn.insect; a field
  replaces its aliases (Phi replaces Phi_deg ...).  field = false removes
  a field (back to its default): given = false drops published derivatives,
  rcp = false restores rcp = r3^3/r2^2.]])

local function chk(self, m)
  if getmetatable(self) ~= Insect or type(self._ud) ~= "userdata" or type(self._mp) ~= "table" then
    error(("Insect:%s: self is not an Insect made by flapdyn.insect (use ins:%s())"):format(m, m), 3)
  end
  if core._insect_closed(self._ud) then
    error(("Insect:%s: the insect is closed (by ins:close() or a <close> variable)"):format(m), 3)
  end
  return self._ud
end

-- For the modules that run an Insect in the engine (rotation6): its engine
-- object, a flapdyn.InsectModel userdata, or nil if x is not an Insect
-- made by flapdyn.insect; and whether it was closed.
function M._engine(x)
  if getmetatable(x) ~= Insect then return nil end
  local e = rawget(x, "_ud")
  return type(e) == "userdata" and e or nil
end
function M._closed(x) return core._insect_closed(M._engine(x)) end

function Insect:close()
  if getmetatable(self) ~= Insect or type(self._ud) ~= "userdata" then
    error("Insect:close: self is not an Insect made by flapdyn.insect (use ins:close())", 2)
  end
  self._ud:close()
end
Insect.__close = function(self) Insect.close(self) end
doc(Insect.close, "Insect:close", [[
ins:close()
  Release the engine object of the insect (also at the end of the scope of
  `local ins <close> = flapdyn.insect(...)`; the garbage collector does it
  otherwise).  Its fields stay readable; any method then raises "the insect
  is closed".  Idempotent.]])

function Insect:mass_properties()
  chk(self, "mass_properties")
  local t = copy(self._mp, true)
  return base.record(t, "MassProperties")
end
doc(Insect.mass_properties, "Insect:mass_properties", [[
ins:mass_properties() -> {mass=, cg=, Ixx=, Iyy=, Izz=, Ixz=, C1=, C2=, C3=, C4=, ...}
  Mass (kg), centre of gravity cg = {x, y, z} (m, from the origin of the
  body description, body axes), inertia (kg m^2, Ixz as in Eq. 1: I_b[1][3]
  = -Ixz) and the Eq. 5 constants C1..C4 (1/(kg m^2)).  For an ellipsoid
  body also s_cg, I_long, I_lat, I_vert (principal, before the rotation by
  chi0).]])

function Insect:inertia()
  chk(self, "inertia")
  local p = self._mp
  return core.matrix {{p.Ixx, 0, -p.Ixz}, {0, p.Iyy, 0}, {-p.Ixz, 0, p.Izz}}
end
doc(Insect.inertia, "Insect:inertia", [==[
ins:inertia() -> Matrix 3x3
  The body-frame inertia tensor I_b (kg m^2) of Eq. 1,
  {{Ixx, 0, -Ixz}, {0, Iyy, 0}, {-Ixz, 0, Izz}}.]==])

---------------------------------------------------------------- derivatives
local UNITS = {
  Lp = "N m s", Mq = "N m s", Nr = "N m s", Xu = "N s/m", Yv = "N s/m", Zw = "N s/m",
  Mu = "N s", Lv = "N s", L_dPhi = "N m/rad", M_barPhi = "N m/rad", N_dTheta = "N m/rad",
  K = "kg m^2", K1 = "kg", lift = "N",
}
M.derivative_units = UNITS
local ORDER = {"Lp", "Mq", "Nr", "Xu", "Yv", "Zw", "Mu", "Lv", "L_dPhi", "M_barPhi", "N_dTheta"}
local GORDER = {"G_Lp", "G_Mq", "G_Nr", "G_L", "G_M", "G_Xu", "G_Yv", "G_Zw"}
M.derivative_names = ORDER

local Derivs = {__name = "flapdyn.Derivatives"}
Derivs.__index = Derivs
function Derivs.__tostring(d)
  if getmetatable(d) ~= Derivs or type(d.G) ~= "table" then
    error("tostring: the argument is not a " .. Derivs.__name .. " made by ins:derivatives()", 2)
  end
  local out = {("derivatives of %s (SI):"):format(d.insect or "?")}
  for _, k in ipairs(ORDER) do
    local src = d.source and d.source[k]
    out[#out + 1] = ("  %-9s %13.5e %-8s%s"):format(k, d[k], UNITS[k], src and ("  [" .. src .. "]") or "")
  end
  out[#out + 1] = ("  %-9s %13.5e %-8s"):format("K", d.K, UNITS.K)
  out[#out + 1] = ("  %-9s %13.5e %-8s"):format("K1", d.K1, UNITS.K1)
  out[#out + 1] = ("  %-9s %13.5e %-8s (stroke-mean lift of the wing pair)"):format("lift", d.lift, "N")
  out[#out + 1] = "stroke factors (dimensionless):"
  for _, k in ipairs(GORDER) do out[#out + 1] = ("  %-9s %13.8f"):format(k, d.G[k]) end
  return table.concat(out, "\n")
end

function Insect:derivatives()
  chk(self, "derivatives")
  local d = core._insect_derivs(self._ud)
  d.insect = self.name
  if self.given then
    d.computed = {}
    d.source = {}
    for k, v in pairs(self.given) do
      d.computed[k] = d[k]
      d[k] = v
      d.source[k] = self.given_source[k] or "given"
    end
  end
  return setmetatable(d, Derivs)
end
doc(Insect.derivatives, "Insect:derivatives", [[
ins:derivatives() -> table
  The analytic (quasi-steady FCT/FCF) derivatives of the wing pair in SI
  units: Lp, Mq, Nr (N m s), Xu, Yv, Zw (N s/m), Mu = l1 Xu, Lv = -l1 Yv
  (N s), L_dPhi, M_barPhi, N_dTheta (N m/rad); K, K1, lift; G = the stroke
  factors G_Lp .. G_Zw.  For an insect with published values (the "paper"
  preset) those replace the computed ones; d.source names where each came
  from and d.computed keeps the model's values.  tostring lists them with
  units.]])

local SF_KEYS = set {"Phi", "Phi_deg", "Psi_a", "Psi_a_deg", "aero"}
function M.stroke_factors(spec)
  if type(spec) ~= "table" then
    error(("flapdyn.stroke_factors: argument is %s, expected {Phi_deg=, Psi_a_deg= [, aero=]}"):format(showv(spec)), 2)
  end
  local ok, res = pcall(function()
    options("flapdyn.stroke_factors", spec, SF_KEYS)
    local Phi = angle(spec, "Phi", "a stroke amplitude in (0, 360) deg", function(x) return x > 0 and x < 2 * pi end)
    local Psi = angle(spec, "Psi_a", "a rotation amplitude in [0, 90] deg", function(x) return x >= 0 and x <= pi / 2 end, rad(60))
    return core._stroke_factors(Phi, Psi, (check_aero(spec.aero)))
  end)
  if not ok then error((tostring(res):gsub("^insect: ", "flapdyn.stroke_factors: ")), 2) end
  return base.record(res, "StrokeFactors")
end
doc(M.stroke_factors, "flapdyn.stroke_factors", [[
flapdyn.stroke_factors{Phi_deg=, Psi_a_deg= [, aero=]} -> {G_Lp=, ..., G_Zw=, abserr=}
  The eight dimensionless stroke averages of spec section 4 (Gauss-Legendre
  12/20 points on the pieces between the kinks of |dC_L/dalpha| and table
  knots, else adaptive GSL QAGP; relative tolerance 1e-11; abserr is the
  largest error estimate).  They depend only on
  the kinematics and the C_L/C_D curves, not on the morphology.]])

function M.aero(alpha, ins)
  if not num(alpha) or alpha ~= alpha then
    error(("flapdyn.aero: alpha is %s, expected an angle of attack in rad"):format(showv(alpha)), 2)
  end
  if ins ~= nil and getmetatable(ins) ~= Insect then
    error(("flapdyn.aero: ins is %s, expected an Insect or nil (DLS99)"):format(showv(ins)), 2)
  end
  return core._aero_eval(alpha, ins and chk(ins, "aero"))
end
doc(M.aero, "flapdyn.aero", [[
flapdyn.aero(alpha [, ins]) -> CL, CD, dCL/dalpha
  The quasi-steady coefficients at angle of attack alpha (rad): the
  Dickinson-Lehmann-Sane 1999 curves, or ins's own curves (a table is
  interpolated by cubic splines; dCL/dalpha per rad).]])

---------------------------------------------------------------- blade elements
local STATE = {"u", "v", "w", "p", "q", "r"}
local CTRL = {"dPhi", "dTheta", "barPhi"}
local STATE_KEYS = set {"u", "v", "w", "p", "q", "r", "dPhi", "dTheta", "barPhi", "t"}
local function parse_state(s, where)
  s = s or {}
  if type(s) ~= "table" then error(("%s: argument is %s, expected a table {u=, ..., r=, dPhi=, dTheta=, barPhi=, t=}"):format(where, showv(s)), 3) end
  local v, c = {}, {}
  options(where, s, STATE_KEYS)
  for k, x in pairs(s) do
    if not num(x) or x ~= x or math.abs(x) == math.huge then
      error(("%s: field '%s' is %s, expected a finite number (SI)"):format(where, k, showv(x)), 3)
    end
  end
  for i, n in ipairs(STATE) do v[i] = s[n] or 0 end
  for i, n in ipairs(CTRL) do c[i] = s[n] or 0 end
  return v, c, s.t
end

function Insect:loads(s)
  chk(self, "loads")
  local v, c, t = parse_state(s, "Insect:loads")
  local F, M = core._bem_loads(self._ud, v, c, t)
  return base.record({X = F[1], Y = F[2], Z = F[3], L = M[1], M = M[2], N = M[3]}, "Loads")
end
doc(Insect.loads, "Insect:loads", [[
ins:loads{u=, v=, w=, p=, q=, r=, dPhi=, dTheta=, barPhi= [, t=]} -> {X=, Y=, Z=, L=, M=, N=}
  Quasi-steady blade-element force (N) and moment about the CG (N m) of both
  wings in body axes (x forward, y left, z up): instantaneous at time t (s),
  or averaged over one wingbeat if t is absent.  Missing fields are 0.  The
  model and its signs are in flapdyn-lua(7), BLADE-ELEMENT MODEL.]])

local ROWS = {"X", "Y", "Z", "L", "M", "N"}
local COLS = {"u", "v", "w", "p", "q", "r", "dPhi", "dTheta", "barPhi"}
-- analytic derivative -> (row, col) of the Jacobian
local JPOS = {Xu = {1, 1}, Yv = {2, 2}, Zw = {3, 3}, Lp = {4, 4}, Mq = {5, 5}, Nr = {6, 6},
  Mu = {5, 1}, Lv = {4, 2}, L_dPhi = {4, 7}, M_barPhi = {5, 9}, N_dTheta = {6, 8}}
local NOTES = {
  Xu = "agree", Yv = "agree", Nr = "agree if rcp = r3^3/r2^2", Mu = "agree", Lv = "agree",
  Zw = "analytic: |dCL/da| only; BEM adds the rotation of drag with the inflow",
  Lp = "as Zw, plus l1 terms", Mq = "as Zw, plus l1 terms",
  L_dPhi = "analytic drops d(cos phi)/dPhi", M_barPhi = "analytic lacks <cos phi> weighting",
  N_dTheta = "analytic lacks <cos phi> weighting",
}

local Lin = {__name = "flapdyn.Linearisation"}
Lin.__index = Lin
function Lin.__tostring(l)
  if getmetatable(l) ~= Lin or type(l.analytic) ~= "table" or type(l.numeric) ~= "table"
    or type(l.abserr) ~= "table" then
    error("tostring: the argument is not a " .. Lin.__name .. " made by ins:linearise()", 2)
  end
  local out = {("linearisation of %s: stroke-averaged blade elements at hover (central differences)"):format(l.insect),
    ("  %-9s %13s %13s %10s %9s  %s"):format("", "analytic", "numeric", "+-", "num/an", "")}
  for _, k in ipairs(ORDER) do
    local a, nm, e = l.analytic[k], l.numeric[k], l.abserr[k]
    out[#out + 1] = ("  %-9s %13.5e %13.5e %10.2e %9.4f  %s"):format(k, a, nm, e, nm / a, NOTES[k])
  end
  out[#out + 1] = "  (rows X Y Z L M N, columns u v w p q r dPhi dTheta barPhi: field J)"
  return table.concat(out, "\n")
end

function Insect:linearise()
  chk(self, "linearise")
  local J, E, F0 = core._bem_jacobian(self._ud)
  local an = core._insect_derivs(self._ud)
  local num_, err_, an_ = {}, {}, {}
  for k, p in pairs(JPOS) do
    num_[k] = J[p[1]][p[2]]
    err_[k] = E[p[1]][p[2]]
    an_[k] = an[k]
  end
  local hover = {}
  for i, r in ipairs(ROWS) do hover[r] = F0[i] end
  return setmetatable({insect = self.name, J = J, abserr_J = E, rows = ROWS, cols = COLS,
    numeric = num_, abserr = err_, analytic = an_, hover = hover}, Lin)
end
Insect.linearize = function(self) return Insect.linearise(self) end
doc(Insect.linearize, "Insect:linearize", "ins:linearize()\n  The same as ins:linearise().")
doc(Insect.linearise, "Insect:linearise", [[
ins:linearise() -> {J=, abserr_J=, numeric=, abserr=, analytic=, hover=, rows=, cols=}
  Jacobian J (Matrix 6x9: rows X Y Z L M N, columns u v w p q r dPhi dTheta
  barPhi) of the stroke-averaged blade-element loads at hover, by
  gsl_deriv_central with its error estimate abserr_J; numeric[k] and
  abserr[k] pick the entries matching the analytic derivatives analytic[k]
  (always computed from the morphology); hover = loads at hover.  tostring
  prints them side by side with the reason where they differ (also
  ins:linearize()).]])

function Insect:hover()
  local d = core._insect_derivs(chk(self, "hover"))
  local l = Insect.loads(self)
  local W = self._mp.mass * self.g
  return base.record({weight = W, lift = d.lift, lift_bem = l.Z, ratio = d.lift / W, loads = l}, "HoverCheck")
end
doc(Insect.hover, "Insect:hover", [[
ins:hover() -> {weight=, lift=, lift_bem=, ratio=, loads=}
  Hover check: weight m g (N), the analytic stroke-mean lift
  1/4 rho R^3 cbar r2^2 Phi^2 n^2 G_M and the blade-element one (N), their
  ratio lift/weight, and all six stroke-averaged blade-element loads.]])

local Trim = {__name = "flapdyn.TrimReport"}
Trim.__index = Trim
function Trim.__tostring(t)
  if getmetatable(t) ~= Trim or type(t.residual) ~= "table" then
    error("tostring: the argument is not a " .. Trim.__name .. " made by ins:trim()", 2)
  end
  local out = {("trim of %s by %s: %s = %.6g %s (was %.6g)"):format(t.insect, t.vary, t.vary,
    t.vary == "n" and t.value or base.deg(t.value), t.vary == "n" and "Hz" or "deg",
    t.vary == "n" and t.before or base.deg(t.before)),
    ("  lift %.6g N = weight %.6g N"):format(t.lift, t.weight),
    "  unbalanced (stroke-averaged, body axes):"}
  for _, k in ipairs(ROWS) do
    out[#out + 1] = ("    %s %13.5e %s"):format(k, t.residual[k], (k == "X" or k == "Y" or k == "Z") and "N" or "N m")
  end
  return table.concat(out, "\n")
end

local TRIM_KEYS = set {"vary"}
function Insect:trim(opts)
  chk(self, "trim")
  opts = opts or {}
  if type(opts) ~= "table" then error(("Insect:trim: argument is %s, expected {vary = \"n\" or \"Phi\"}"):format(showv(opts)), 2) end
  options("Insect:trim", opts, TRIM_KEYS)
  local vary = opts.vary or "n"
  if vary ~= "n" and vary ~= "Phi" then
    error(("Insect:trim: vary is %s, expected \"n\" or \"Phi\""):format(showv(vary)), 2)
  end
  local ok, x, loads = pcall(core._bem_trim, self._ud, vary)
  if not ok then error("Insect:trim: " .. tostring(x):gsub("^trim: ", ""), 2) end
  local t = Insect.with(self, {[vary] = x})
  local W = self._mp.mass * self.g
  local res = {X = loads[1], Y = loads[2], Z = loads[3] - W, L = loads[4], M = loads[5], N = loads[6]}
  return t, setmetatable({insect = self.name, vary = vary, value = x, before = core._insect_numbers(self._ud)[vary],
    lift = loads[3], weight = W, residual = res}, Trim)
end
doc(Insect.trim, "Insect:trim", [[
ins:trim{vary = "n" | "Phi"} -> trimmed Insect, report
  Solves stroke-averaged blade-element lift = m g for the flapping frequency
  (default) or the stroke amplitude by Brent's method (GSL), searching x/4 ..
  4x.  The report has value, before, lift, weight and residual = the loads
  that stay unbalanced (X, Y, Z - m g, L, M, N); tostring prints it.]])

---------------------------------------------------------------- batch
local BATCH_KEYS = set {"rho", "mass", "l1", "R", "cbar", "r1", "r2", "r3", "rcp", "Phi", "Phi_deg",
  "n", "Psi_a", "Psi_a_deg"}
function M.derivatives_batch(ins0, cols)
  if getmetatable(ins0) ~= Insect then
    local ok, b = pcall(M.insect, ins0)
    if not ok then error("flapdyn.derivatives_batch: base: " .. tostring(b), 2) end
    ins0 = b
  end
  if type(cols) ~= "table" then
    error(("flapdyn.derivatives_batch: cols is %s, expected a table of arrays {R = {...}, n = {...}, ...}"):format(showv(cols)), 2)
  end
  local c = {}
  options("flapdyn.derivatives_batch", cols, BATCH_KEYS)
  for k, v in pairs(cols) do
    local kk = k
    if k == "Phi_deg" or k == "Psi_a_deg" then kk = k:sub(1, -5) end
    if c[kk] then error(("flapdyn.derivatives_batch: '%s' given twice (with and without _deg)"):format(kk), 2) end
    if kk ~= k then
      if type(v) ~= "table" then error(("flapdyn.derivatives_batch: field '%s' is %s, expected an array"):format(k, showv(v)), 2) end
      local r = {}
      for i = 1, #v do
        if not num(v[i]) then error(("flapdyn.derivatives_batch: %s[%d] is %s, expected a number"):format(k, i, showv(v[i])), 2) end
        r[i] = v[i] * pi / 180
      end
      v = r
    end
    c[kk] = v
  end
  local ok, res = pcall(core._derivatives_batch, chk(ins0, "derivatives_batch"), c)
  if not ok then
    error("flapdyn.derivatives_batch: " .. tostring(res):gsub("^derivatives_batch: ", ""), 2)
  end
  return base.record(res, "DerivativesBatch")
end
doc(M.derivatives_batch, "flapdyn.derivatives_batch", [[
flapdyn.derivatives_batch(base, {field = array, ...}) -> {Lp = {...}, ..., n = count}
  Analytic derivatives of many morphologies in one C loop (no Lua call per
  item).  base is an Insect (or a preset name / description); each array
  (rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi or Phi_deg, n, Psi_a or
  Psi_a_deg) replaces that field item by item; all arrays have the same
  length.  Stroke factors are reused while Phi and Psi_a stay the same
  (sort by them).  rcp does not follow r2; r3 follows the beta chord.
  Returns arrays Lp, Mq, Nr, Xu, Yv, Zw, Mu, Lv, L_dPhi, M_barPhi,
  N_dTheta, K, K1, lift.  A bad item raises naming its index and field.]])

---------------------------------------------------------------- printing
function Insect.__tostring(ins)
  if getmetatable(ins) ~= Insect or type(ins._ud) ~= "userdata" then
    error("tostring: the argument is not a flapdyn.Insect made by flapdyn.insect", 2)
  end
  local deg = base.deg
  if core._insect_closed(ins._ud) then return ("Insect '%s' (closed)"):format(tostring(ins.name)) end
  local p = core._insect_numbers(ins._ud) -- the engine's numbers (fields of ins are for reading only)
  local d = core._insect_derivs(ins._ud)
  local chi0 = num(ins.chi0) and (", chi0 %.4g deg"):format(deg(ins.chi0)) or ""
  return table.concat({
    ("Insect '%s'%s"):format(tostring(ins.name), ins.given and " (published derivatives)" or ""),
    ("  body   mass %.4g mg, Ixx %.4g Iyy %.4g Izz %.4g Ixz %.4g (1e-12 kg m^2)%s"):format(
      p.mass * 1e6, p.Ixx * 1e12, p.Iyy * 1e12, p.Izz * 1e12, p.Ixz * 1e12, chi0),
    ("  wing   R %.4g mm, cbar %.4g mm, r1 %.4g, r2 %.4g, r3 %.4g, rcp %.4g; hinge l1 %.4g mm above the CG%s"):format(
      p.R * 1e3, p.cbar * 1e3, p.r1, p.r2, p.r3, p.rcp, p.l1 * 1e3,
      (p.xh or 0) ~= 0 and (", %.4g mm ahead"):format(p.xh * 1e3) or ""),
    ("  stroke Phi %.4g deg, n %.4g Hz, Psi_a %.4g deg (alpha %.4g..90 deg), aero %s"):format(
      deg(p.Phi), p.n, deg(p.Psi_a), 90 - deg(p.Psi_a), tostring(ins.aero)),
    ("  air    rho %.4g kg/m^3, g %.4g m/s^2; lift/weight %.4f"):format(p.rho, p.g, d.lift / (p.mass * p.g)),
  }, "\n")
end

------------------------------------------------------------ from an insect
local function props(ins, fname)
  if type(ins) ~= "table" or type(ins.derivatives) ~= "function" then
    error(("Insect:%s: self is a %s, expected an Insect (use ins:%s())"):format(fname, type(ins), fname), 3)
  end
  local d = ins:derivatives()
  local mp = ins:mass_properties()
  return d, mp
end
function Insect.attitude_model(ins)
  local d, mp = props(ins, "attitude_model")
  local sys = models.attitude_model {Ixx = mp.Ixx, Iyy = mp.Iyy, Izz = mp.Izz, Ixz = mp.Ixz,
    Lp = d.Lp, Mq = d.Mq, Nr = d.Nr, L_dPhi = d.L_dPhi, M_barPhi = d.M_barPhi,
    N_dTheta = d.N_dTheta, name = (ins.name and (ins.name .. " ") or "") .. "attitude model"}
  sys.meta.insect = ins
  return sys
end
local HM_KEYS = set {"l1", "Lv_sign"} -- the insect's frame is flapdyn's z-up one
function Insect.hover_model(ins, opts)
  opts = opts or {}
  local d, mp = props(ins, "hover_model")
  if type(opts) ~= "table" then
    error(("Insect:hover_model: argument is a %s, expected a table {l1 =, Lv_sign =}"):format(type(opts)), 2)
  end
  options("Insect:hover_model", opts, HM_KEYS)
  local l1 = opts.l1 or ins.l1
  -- published (given) Mu, Lv of the insect are kept unless l1 or the sign is
  -- overridden; computed ones follow from l1 (Mu = l1 Xu, Lv = -l1 Yv), so
  -- that sys:direction("l1") works
  local own = opts.l1 == nil and opts.Lv_sign == nil and d.source ~= nil
  local sys = models.hover_model {mass = mp.mass or ins.mass, g = ins.g, l1 = l1,
    Lv_sign = opts.Lv_sign, Ixx = mp.Ixx, Iyy = mp.Iyy, Izz = mp.Izz, Ixz = mp.Ixz,
    Xu = d.Xu, Zw = d.Zw, Mq = d.Mq, Yv = d.Yv, Lp = d.Lp, Nr = d.Nr,
    Mu = own and d.source.Mu and d.Mu or nil, Lv = own and d.source.Lv and d.Lv or nil,
    L_dPhi = d.L_dPhi, M_barPhi = d.M_barPhi, N_dTheta = d.N_dTheta,
    name = (ins.name and (ins.name .. " ") or "") .. "hover model"}
  -- the insect it came from: sys:transitions{param = "R"} rebuilds it
  sys.meta.insect, sys.meta.insect_opts = ins, {l1 = opts.l1, Lv_sign = opts.Lv_sign}
  return sys
end
doc(Insect.attitude_model, "Insect:attitude_model", [=[
ins:attitude_model() -> StateSpace
  The 6-state attitude model (Eqs. 6-8) of the insect: flapdyn.attitude_model
  filled from ins:mass_properties() and ins:derivatives().]=])
doc(Insect.hover_model, "Insect:hover_model", [=[
ins:hover_model([{l1 =, Lv_sign = "frame"|"paper"}]) -> StateSpace
  The 8-state hover model (Eq. 4) of the insect, with Mu = l1 Xu and
  Lv = -l1 Yv (spec s9 item 10; Lv_sign = "paper" for +l1 Yv).]=])

return M
