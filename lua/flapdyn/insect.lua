-- flapdyn.insect: the Insect class: morphology and kinematics, validation, mass
-- properties, derivatives, blade-element loads, linearisation, trim.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local models = require "flapdyn.models"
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

---------------------------------------------------------------- validation
local function fail(fmt, ...) error("insect: " .. fmt:format(...), 0) end

local function num(v) return type(v) == "number" end
local function showv(v)
  if type(v) == "string" then return "'" .. v .. "'" end
  if num(v) then return v ~= v and "nan" or ("%.6g"):format(v) end
  return tostring(v) .. " (a " .. type(v) .. ")"
end

-- copy a table (deep: nested tables too; cycles are kept as cycles)
local function copy(t, deep, seen)
  if type(t) ~= "table" then return t end
  seen = seen or {}
  if seen[t] then return seen[t] end
  local c = {}
  seen[t] = c
  for k, v in pairs(t) do
    if deep and type(v) == "table" then c[k] = copy(v, true, seen) else c[k] = v end
  end
  return c
end

local function check_number(d, k, what, pred, default)
  local v = d[k]
  if v == nil then
    if default == false then return nil end -- optional
    if default ~= nil then return default end
    fail("field '%s' is missing, expected %s", k, what)
  end
  if not num(v) or v ~= v or v == math.huge or v == -math.huge or not pred(v) then
    fail("field '%s' is %s, expected %s", k, showv(v), what)
  end
  return v
end
local function pos(v) return v > 0 end
local function any(v) return true end

-- angle field: k (rad) or k_deg (deg), not both.  what states the range
-- in degrees; a radian value out of range that would be in range in
-- degrees is most likely a unit slip: the error offers k_deg.
local function angle(d, k, what, pred, default)
  local kd = k .. "_deg"
  if d[k] ~= nil and d[kd] ~= nil then
    fail("fields '%s' and '%s' are both given, expected one of them", k, kd)
  end
  if d[kd] ~= nil then
    local v = check_number(d, kd, what .. " (degrees)", function(x) return pred(rad(x)) end)
    return rad(v)
  end
  local v = d[k]
  if num(v) and v == v and math.abs(v) ~= math.huge and not pred(v) and pred(rad(v)) then
    fail("field '%s' is %s (rad), out of range for %s; did you mean %s = %s?",
      k, showv(v), what, kd, showv(v))
  end
  return check_number(d, k, what .. " (rad)", pred, default)
end

-- Length and mass fields in mm and mg: k_mm / k_mg (give one of k and
-- its suffixed form); scaled to SI before anything else reads them.
local SCALED = {
  {k = "R", sfx = "R_mm", f = 1e-3, what = "a positive length in mm", pred = pos},
  {k = "cbar", sfx = "cbar_mm", f = 1e-3, what = "a positive length in mm", pred = pos},
  {k = "l1", sfx = "l1_mm", f = 1e-3, what = "the hinge height above the CG in mm", pred = any},
  {k = "mass", sfx = "mass_mg", f = 1e-6, what = "a positive mass in mg (or give body)", pred = pos},
}
-- d with every suffixed field scaled into its SI field (a copy if any is
-- given), and the set of SI fields that came from a suffixed one
local function scaled_fields(d)
  local via = {}
  for _, c in ipairs(SCALED) do
    if d[c.sfx] ~= nil then
      if d[c.k] ~= nil then fail("fields '%s' and '%s' are both given, expected one of them", c.k, c.sfx) end
      local v = check_number(d, c.sfx, c.what, c.pred)
      if via[c.k] == nil and next(via) == nil then d = copy(d) end
      d[c.k], d[c.sfx], via[c.k] = v * c.f, nil, c
    end
  end
  return d, via
end

-- Unit sanity (issue 13): a value no insect has is most likely a unit slip.
-- A warning (base.warn, once per message; silent with flapdyn.quiet, -q)
-- names the field and the likely slip, offering the _mm / _mg field.
-- Ranges: wing length 0.1 mm .. 0.2 m, mean chord 0.02 mm .. 0.1 m,
-- |l1| <= 0.1 m, mass 1 ug .. 0.1 kg, frequency 1 Hz .. 2 kHz; a _deg
-- angle that reads as radians; lift/weight 1e-3 .. 1e3 (checked when no
-- field was flagged: a flagged field explains it).
local SANITY = {
  {k = "R", lo = 1e-4, hi = 0.2, unit = "m", what = "wing length"},
  {k = "cbar", lo = 2e-5, hi = 0.1, unit = "m", what = "mean chord"},
  {k = "l1", hi = 0.1, unit = "m", what = "hinge height", abs = true},
  {k = "mass", lo = 1e-9, hi = 0.1, unit = "kg", what = "mass"},
  {k = "n", lo = 1, hi = 2000, unit = "Hz", what = "wingbeat frequency"},
}
local SFX = {}
for _, c in ipairs(SCALED) do SFX[c.k] = c end
local DEG_SANITY = {
  {k = "Phi_deg", max = 2 * pi, what = "stroke amplitude"},
  {k = "Psi_a_deg", max = pi / 2, what = "rotation amplitude"},
  {k = "alpha_mid_deg", max = pi / 2, what = "mid-stroke angle of attack"},
}
M._sanity_ranges = SANITY
local function sanity(raw, via, ins, lift)
  local g = function(x) return ("%.6g"):format(x) end
  local who = ('insect "%s"'):format(tostring(ins.name))
  local flagged = false
  local function warn(fmt, ...)
    flagged = true
    base.warn(who .. ": " .. fmt:format(...), true)
  end
  for _, c in ipairs(SANITY) do
    local v = ins[c.k]
    local av = c.abs and math.abs(v) or v
    local sc = via[c.k] -- given as k_mm / k_mg
    local shown = sc and ("%s = %s (%s = %s %s)"):format(sc.sfx, g(raw[sc.sfx]), c.k, g(v), c.unit)
      or ("%s = %s %s"):format(c.k, g(v), c.unit)
    local range = c.lo and ("%s .. %s %s"):format(g(c.lo), g(c.hi), c.unit) or ("|%s| <= %s %s"):format(c.k, g(c.hi), c.unit)
    local sx = SFX[c.k]
    if av > c.hi then
      local hint
      if c.k == "mass" and raw.mass == nil and raw.mass_mg == nil then
        hint = "the mass comes from the ellipsoid body: are its a, b, c and masses in m and kg?"
      elseif c.k == "n" then
        hint = ("is it an angular frequency? %s rad/s is n = %s Hz"):format(g(v), g(v / (2 * pi)))
      elseif sc then
        hint = ("check its unit (%s is in %s)"):format(sc.sfx, sc.sfx:match("_(%a+)$"))
      elseif raw[c.k] == nil then
        hint = "it is computed from other fields (chord, hinge): are their lengths in m?"
      elseif sx then
        hint = ("did you mean %s = %s?"):format(sx.sfx, g(raw[c.k]))
      else
        hint = "check its unit"
      end
      warn("%s is implausible for an insect's %s (expected %s); %s", shown, c.what, range, hint)
    elseif c.lo and av < c.lo then
      local hint = sc and ("did you mean %s = %s (%s)?"):format(c.k, g(raw[sc.sfx]), c.unit) or "check its unit"
      warn("%s is implausible for an insect's %s (expected %s); %s", shown, c.what, range, hint)
    end
  end
  for _, c in ipairs(DEG_SANITY) do
    local v = raw[c.k]
    if num(v) and v > 0 and v <= c.max then
      warn("%s = %s deg is implausible for an insect's %s; did you mean %s = %s (rad)?",
        c.k, g(v), c.what, c.k:sub(1, -5), g(v))
    end
  end
  local ratio = lift / (ins.mass * ins.g)
  if not flagged and not (ratio >= 1e-3 and ratio <= 1e3) then
    warn("lift/weight = %s is implausible for a hovering insect (expected 1e-3 .. 1e3): "
      .. "check the units of R, cbar (m or _mm), mass (kg or _mg) and n (Hz)", g(ratio))
  end
end

local KNOWN = {
  name = true, source = true, notes = true, rho = true, g = true, mass = true,
  body = true, inertia = true, chi0 = true, chi0_deg = true, l1 = true, R = true,
  cbar = true, r1 = true, r2 = true, r3 = true, rcp = true, Phi = true, Phi_deg = true,
  R_mm = true, cbar_mm = true, l1_mm = true, mass_mg = true,
  n = true, Psi_a = true, Psi_a_deg = true, alpha_mid = true, alpha_mid_deg = true,
  aero = true, given = true, given_source = true,
  Ixx = true, Iyy = true, Izz = true, Ixz = true, chord = true, hinge = true,
}
local set = base.set
local AERO_KEYS = set {"alpha", "alpha_deg", "CL", "CD", "name"}
local BODY_KEYS = set {"mass", "density", "a", "b", "c", "s", "name"}
local CHORD_KEYS = set {"r", "c"}
local INERTIA_KEYS = set {"Ixx", "Iyy", "Izz", "Ixz"}
local HINGE_KEYS = set {"s", "h"}
local GIVEN_KEYS = set {"Lp", "Mq", "Nr", "Xu", "Yv", "Zw", "Mu", "Lv", "L_dPhi", "M_barPhi", "N_dTheta"}
-- the one option validator (unknown keys: "did you mean"); a table with a
-- metatable is accepted here as a description (a copy is checked)
local function options(where, t, known, what)
  if getmetatable(t) ~= nil then
    local c = {}
    for k, v in pairs(t) do c[k] = v end
    t = c
  end
  return base.check_options(where, t, known, what)
end

-- Tabulate or check a user aero description; returns (pack_aero or nil, label).
local function check_aero(a)
  if a == nil or a == "dls99" then return nil, "dls99" end
  if type(a) == "string" then
    fail("field 'aero' is '%s', expected \"dls99\" or a table {alpha_deg=, CL=, CD=} or {CL = f, CD = f}", a)
  end
  if type(a) ~= "table" then
    fail("field 'aero' is %s, expected \"dls99\" or a table", showv(a))
  end
  options("insect: aero", a, AERO_KEYS)
  local CL, CD = a.CL, a.CD
  if CL == nil or CD == nil then
    fail("aero: field '%s' is missing, expected a function of alpha (rad) or a table", CL == nil and "CL" or "CD")
  end
  local alpha, cl, cd = {}, {}, {}
  if type(CL) == "function" or type(CD) == "function" then
    if type(CL) ~= "function" or type(CD) ~= "function" then
      fail("aero: CL is a %s and CD a %s, expected two functions or two tables", type(CL), type(CD))
    end
    -- tabulated once here (0..90 deg every 0.5 deg); no Lua call in the engine
    for i = 0, 180 do
      local al = rad(i * 0.5)
      local ok, l = pcall(CL, al)
      if not ok then fail("aero: CL(%g) raised: %s", al, tostring(l)) end
      local ok2, dd = pcall(CD, al)
      if not ok2 then fail("aero: CD(%g) raised: %s", al, tostring(dd)) end
      if not num(l) or l ~= l or math.abs(l) == math.huge then
        fail("aero: CL(%g rad) returned %s, expected a finite number", al, showv(l))
      end
      if not num(dd) or dd ~= dd or math.abs(dd) == math.huge or dd < 0 then
        fail("aero: CD(%g rad) returned %s, expected a finite number >= 0", al, showv(dd))
      end
      alpha[#alpha + 1], cl[#cl + 1], cd[#cd + 1] = al, l, dd
    end
  else
    if a.alpha ~= nil and a.alpha_deg ~= nil then
      fail("aero: fields 'alpha' and 'alpha_deg' are both given, expected one of them")
    end
    local src = a.alpha_deg or a.alpha
    local scale = a.alpha_deg and pi / 180 or 1
    if type(src) ~= "table" then fail("aero: field 'alpha_deg' (or 'alpha') is %s, expected a table of angles", showv(src)) end
    if type(CL) ~= "table" or type(CD) ~= "table" then
      fail("aero: CL is a %s and CD a %s, expected two tables like alpha", type(CL), type(CD))
    end
    if #src ~= #CL or #src ~= #CD then
      fail("aero: alpha, CL and CD have %d, %d and %d values, expected equal lengths", #src, #CL, #CD)
    end
    for i = 1, #src do
      for _, p in ipairs {{"alpha", src}, {"CL", CL}, {"CD", CD}} do
        local v = p[2][i]
        if not num(v) or v ~= v or math.abs(v) == math.huge then
          fail("aero: %s[%d] is %s, expected a finite number", p[1], i, showv(v))
        end
      end
      alpha[i], cl[i], cd[i] = src[i] * scale, CL[i], CD[i]
    end
  end
  return {alpha = alpha, CL = cl, CD = cd}, a.name or "table"
end

local function mass_from_body(body, chi0)
  if type(body) ~= "table" or #body == 0 then
    fail("field 'body' is %s, expected a list of ellipsoids {mass= or density=, a=, b=, c=, s=}", showv(body))
  end
  local parts = {}
  for i, e in ipairs(body) do
    if type(e) ~= "table" then fail("body[%d] is %s, expected a table {mass=, a=, b=, c=, s=}", i, showv(e)) end
    options(("insect: body[%d]"):format(i), e, BODY_KEYS)
    local function f(k, what, pred, def)
      local v = e[k]
      if v == nil then
        if def ~= nil then return def end
        fail("body[%d]: field '%s' is missing, expected %s", i, k, what)
      end
      if not num(v) or v ~= v or math.abs(v) == math.huge or not pred(v) then
        fail("body[%d]: field '%s' is %s, expected %s", i, k, showv(v), what)
      end
      return v
    end
    local a = f("a", "a positive semi-axis in m (along the body)", pos)
    local b = f("b", "a positive semi-axis in m (lateral)", pos)
    local c = f("c", "a positive semi-axis in m (vertical)", pos)
    local s = f("s", "a position in m along the body axis", any, 0)
    local mi, rho_b
    if e.mass ~= nil and e.density ~= nil then
      fail("body[%d]: fields 'mass' and 'density' are both given, expected one of them", i)
    elseif e.mass ~= nil then
      mi = f("mass", "a positive mass in kg", pos)
    else
      rho_b = f("density", "a positive density in kg/m^3 (or give mass)", pos)
    end
    parts[i] = {name = e.name, mass = mi, density = rho_b, a = a, b = b, c = c, s = s}
  end
  -- the ellipsoid inertia is the engine's (flapdyn_insect_body_mass)
  local ok, mp, pm = pcall(core._body_mass, parts, chi0)
  if not ok then fail("%s", base.clean(mp)) end
  for i, p in ipairs(parts) do p.mass, p.density = pm[i], nil end
  mp.parts = parts
  return mp
end

-- Chord distribution {r = {fractions of R, 0..1 ascending}, c = {chord in m}},
-- linear between the points: mean chord and the radii of the first three
-- area moments, integrated exactly segment by segment.
local function chord_moments(ch)
  if type(ch) ~= "table" then fail("field 'chord' is %s, expected {r = {...}, c = {...}}", showv(ch)) end
  options("insect: chord", ch, CHORD_KEYS)
  local r, cc = ch.r, ch.c
  if type(r) ~= "table" or type(cc) ~= "table" then
    fail("chord: r is %s and c is %s, expected two tables of numbers", showv(r), showv(cc))
  end
  if #r < 2 or #r ~= #cc then fail("chord: r and c have %d and %d values, expected equal lengths >= 2", #r, #cc) end
  for i = 1, #r do
    if not num(r[i]) or r[i] ~= r[i] or r[i] < 0 or r[i] > 1 or (i > 1 and not (r[i] > r[i - 1])) then
      fail("chord: r[%d] is %s, expected strictly ascending fractions of R in [0, 1]", i, showv(r[i]))
    end
    if not num(cc[i]) or cc[i] ~= cc[i] or cc[i] < 0 or cc[i] == math.huge then
      fail("chord: c[%d] is %s, expected a chord >= 0 in m", i, showv(cc[i]))
    end
  end
  if r[1] ~= 0 or r[#r] ~= 1 then fail("chord: r runs from %s to %s, expected 0 to 1", showv(r[1]), showv(r[#r])) end
  -- integrated by the engine (flapdyn_insect_chord_moments)
  local ok, cbar, r1, r2, r3 = pcall(core._chord_moments, r, cc)
  if not ok then fail("%s", base.clean(cbar)) end
  return {cbar = cbar, r1 = r1, r2 = r2, r3 = r3}
end

-- Validate description d; return an Insect.
local function build(d)
  options("insect", d, KNOWN, "description")
  local ins = {_desc = copy(d, true)}
  local raw, via = d, nil
  d, via = scaled_fields(d)
  if d.name ~= nil and type(d.name) ~= "string" then fail("field 'name' is %s, expected a string", showv(d.name)) end
  ins.name = d.name or "insect"
  ins.source = d.source
  ins.rho = check_number(d, "rho", "a positive air density in kg/m^3", pos, base.defaults.rho)
  ins.g = check_number(d, "g", "a positive gravity in m/s^2", pos, base.defaults.g)
  ins.chi0 = angle(d, "chi0", "a body angle in [-pi/2, pi/2]",
    function(x) return x >= -pi / 2 and x <= pi / 2 end, false)
  -- mass properties
  local mp = {}
  if d.body ~= nil then
    if ins.chi0 == nil then fail("field 'chi0_deg' (or 'chi0') is missing, expected the body angle of the ellipsoid body") end
    mp = mass_from_body(d.body, ins.chi0)
    mp.source = "ellipsoid body"
    ins.body = mp.parts
    mp.parts = nil
  end
  if d.mass ~= nil or mp.mass == nil then
    mp.mass = check_number(d, "mass", "a positive mass in kg (or give body)", pos)
  end
  local flatI = d.Ixx ~= nil or d.Iyy ~= nil or d.Izz ~= nil or d.Ixz ~= nil
  if flatI and d.inertia ~= nil then
    fail("fields 'inertia' and 'Ixx'/'Iyy'/'Izz'/'Ixz' are both given, expected one form")
  end
  local I_given = d.inertia
  if flatI then I_given = {Ixx = d.Ixx, Iyy = d.Iyy, Izz = d.Izz, Ixz = d.Ixz} end
  if I_given ~= nil then
    local I = I_given
    if type(I) ~= "table" then fail("field 'inertia' is %s, expected {Ixx=, Iyy=, Izz=, Ixz=} in kg m^2", showv(I)) end
    options("insect: inertia", I, INERTIA_KEYS)
    for _, k in ipairs {"Ixx", "Iyy", "Izz"} do
      local v = I[k]
      if not num(v) or v ~= v or v == math.huge or v <= 0 then
        fail("inertia: field '%s' is %s, expected a positive moment of inertia in kg m^2", k, showv(v))
      end
      mp[k] = v
    end
    local v = I.Ixz or 0
    if not num(v) or v ~= v or math.abs(v) == math.huge then
      fail("inertia: field 'Ixz' is %s, expected a finite product of inertia in kg m^2", showv(v))
    end
    mp.Ixz = v
    mp.source = d.body and "inertia given (body used for the mass only)" or "inertia given"
  elseif mp.Ixx == nil then
    fail("field 'inertia' is missing, expected {Ixx=, Iyy=, Izz=, Ixz=} in kg m^2 or an ellipsoid body")
  end
  if mp.Ixx * mp.Izz - mp.Ixz ^ 2 <= 0 then
    fail("inertia: field 'Ixz' is %.6g, expected |Ixz| < sqrt(Ixx Izz) = %.6g (positive definite)",
      mp.Ixz, math.sqrt(mp.Ixx * mp.Izz))
  end
  local det = mp.Ixx * mp.Izz - mp.Ixz ^ 2
  mp.C1, mp.C2, mp.C3, mp.C4 = mp.Ixz / det, mp.Ixx / det, 1 / mp.Iyy, mp.Izz / det
  mp.cg = mp.cg or {0, 0, 0}
  mp.chi0 = ins.chi0
  ins._mp = mp
  ins.mass = mp.mass
  ins.Ixx, ins.Iyy, ins.Izz, ins.Ixz = mp.Ixx, mp.Iyy, mp.Izz, mp.Ixz
  if d.hinge ~= nil then
    if d.l1 ~= nil then fail("fields 'l1' and 'hinge' are both given, expected one of them") end
    local h = d.hinge
    if type(h) ~= "table" then fail("field 'hinge' is %s, expected {s = m along the body axis, h = m above it}", showv(h)) end
    options("insect: hinge", h, HINGE_KEYS)
    local function hf(k, def)
      local v = h[k]
      if v == nil and def ~= nil then return def end
      if not num(v) or v ~= v or math.abs(v) == math.huge then
        fail("hinge: field '%s' is %s, expected a position in m", k, showv(v))
      end
      return v
    end
    local hs, hh = hf("s"), hf("h", 0)
    local chi = ins.chi0 or 0
    local ds = hs - (mp.s_cg or 0)
    ins.l1 = ds * math.sin(chi) + hh * math.cos(chi)
    ins.xh = ds * math.cos(chi) - hh * math.sin(chi)
    if d.chi0 == nil and d.chi0_deg == nil then fail("field 'chi0_deg' (or 'chi0') is missing, expected the body angle that places the hinge") end
  else
    ins.l1 = check_number(d, "l1", "the hinge height above the CG in m", any)
    ins.xh = 0
  end
  -- wing
  ins.R = check_number(d, "R", "a positive length in m", pos)
  if d.chord ~= nil then
    for _, k in ipairs {"cbar", "r1", "r2", "r3"} do
      if d[k] ~= nil then fail("fields 'chord' and '%s' are both given, expected one of them (chord gives %s)", k, k) end
    end
    local m = chord_moments(d.chord)
    d = copy(d)
    d.cbar, d.r1, d.r2, d.r3 = m.cbar, m.r1, m.r2, m.r3
  end
  ins.cbar = check_number(d, "cbar", "a positive length in m", pos)
  local unit = function(x) return x > 0 and x < 1 end
  if d.r1 == nil and d.r2 == nil then
    fail("field 'r1' is missing, expected the radius of the first moment of wing area in (0, 1) (or give r2)")
  end
  if d.r1 ~= nil then
    ins.r1 = check_number(d, "r1", "a non-dimensional radius in (0, 1)", unit)
    ins.r2 = check_number(d, "r2", "a non-dimensional radius in (0, 1)", unit, M.ellington_r2(ins.r1))
  else
    ins.r2 = check_number(d, "r2", "a non-dimensional radius in (0, 1)", unit)
    ins.r1 = (ins.r2 / 0.929) ^ (1 / 0.732) -- Ellington 1984 inverted
  end
  if not (ins.r1 ^ 2 < ins.r2 ^ 2 and ins.r2 ^ 2 < ins.r1) then
    fail("field 'r2' is %.6g, expected r1 < r2 < sqrt(r1) = %.6g (r1 = %.6g; no chord distribution has these moments)",
      ins.r2, math.sqrt(ins.r1), ins.r1)
  end
  local _, _, r3b = core._beta_chord(ins.r1, ins.r2)
  ins.r3 = check_number(d, "r3", "a non-dimensional radius in (r2, 1)",
    function(x) return x > ins.r2 and x < 1 end, r3b)
  ins.rcp = check_number(d, "rcp", "a centre of pressure in (0, 1]",
    function(x) return x > 0 and x <= 1 end, ins.r3 ^ 3 / ins.r2 ^ 2)
  -- kinematics
  ins.Phi = angle(d, "Phi", "a stroke amplitude in (0, 360) deg", function(x) return x > 0 and x < 2 * pi end)
  ins.n = check_number(d, "n", "a positive frequency in Hz", pos)
  local nrot = (d.Psi_a and 1 or 0) + (d.Psi_a_deg and 1 or 0) + (d.alpha_mid and 1 or 0) + (d.alpha_mid_deg and 1 or 0)
  if nrot > 1 then fail("give one of 'Psi_a', 'Psi_a_deg', 'alpha_mid', 'alpha_mid_deg', not %d of them", nrot) end
  local in90 = function(x) return x >= 0 and x <= pi / 2 end
  if d.alpha_mid ~= nil or d.alpha_mid_deg ~= nil then
    ins.Psi_a = pi / 2 - angle(d, "alpha_mid", "a mid-stroke angle of attack in [0, 90] deg", in90)
  else
    ins.Psi_a = angle(d, "Psi_a", "a rotation amplitude in [0, 90] deg", in90, rad(60))
  end
  local pack_aero, aero_label = check_aero(d.aero)
  ins.aero = aero_label
  -- published values
  if d.given ~= nil and d.given ~= false then
    if type(d.given) ~= "table" then fail("field 'given' is %s, expected a table of derivatives", showv(d.given)) end
    options("insect: given", d.given, GIVEN_KEYS)
    for k, v in pairs(d.given) do
      if not num(v) or v ~= v or math.abs(v) == math.huge then fail("given: field '%s' is %s, expected a finite number", k, showv(v)) end
    end
    ins.given = copy(d.given)
    ins.given_source = copy(d.given_source or {})
  end
  -- the engine object, built and checked once (also validates the aero
  -- table); every method uses it
  local ok, e = pcall(core._insect_new, {
    rho = ins.rho, g = ins.g, mass = ins.mass, Ixx = ins.Ixx, Iyy = ins.Iyy, Izz = ins.Izz,
    Ixz = ins.Ixz, l1 = ins.l1, R = ins.R, cbar = ins.cbar, r1 = ins.r1, r2 = ins.r2,
    r3 = ins.r3, rcp = ins.rcp, Phi = ins.Phi, n = ins.n, Psi_a = ins.Psi_a, aero = pack_aero,
    xh = ins.xh,
  })
  if not ok then
    e = base.clean(e)
    error(e:find("^insect: ") and e or "insect: " .. e, 0)
  end
  ins._ud = e
  sanity(raw, via, ins, core._insect_derivs(e).lift)
  return setmetatable(ins, Insect)
end

local function preset(name)
  for _, p in ipairs(PRESETS) do
    if p == name then return copy(require("flapdyn.species." .. name), true) end
  end
  error(("flapdyn.insect: unknown preset '%s', expected one of: %s"):format(name, table.concat(PRESETS, ", ")), 3)
end

local function checkr1(fname, r1)
  if not num(r1) or not (r1 > 0 and r1 < 1) then
    error(("flapdyn.%s: r1 is %s, expected a non-dimensional radius in (0, 1)"):format(fname, showv(r1)), 3)
  end
end
function M.ellington_r2(r1) checkr1("ellington_r2", r1); return 0.929 * r1 ^ 0.732 end
function M.ellington_r3(r1) checkr1("ellington_r3", r1); return 0.900 * r1 ^ 0.581 end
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
