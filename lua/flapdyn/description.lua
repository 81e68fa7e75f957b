-- flapdyn.description: an insect description (flapdyn-species(5)) checked
-- into the numbers of an Insect: fields and their units (_deg, _mm, _mg),
-- aerodynamic tables, ellipsoid body, chord distribution, hinge; the unit
-- sanity warnings; the Ellington shape relations.  The Insect class
-- (flapdyn.insect) builds its engine object from the result.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local M = {}
local error = base.error -- usage errors at the user's line

local pi = math.pi
local rad = base.rad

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
  -- once per insect name and field: a path of ins:with (sys:transitions
  -- on an insect parameter) warns once, not at every value
  local function warn(key, fmt, ...)
    flagged = true
    base.warn(who .. ": " .. fmt:format(...), ("sanity %s %s"):format(who, key))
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
      warn(c.k, "%s is implausible for an insect's %s (expected %s); %s", shown, c.what, range, hint)
    elseif c.lo and av < c.lo then
      local hint = sc and ("did you mean %s = %s (%s)?"):format(c.k, g(raw[sc.sfx]), c.unit) or "check its unit"
      warn(c.k, "%s is implausible for an insect's %s (expected %s); %s", shown, c.what, range, hint)
    end
  end
  for _, c in ipairs(DEG_SANITY) do
    local v = raw[c.k]
    if num(v) and v > 0 and v <= c.max then
      warn(c.k, "%s = %s deg is implausible for an insect's %s; did you mean %s = %s (rad)?",
        c.k, g(v), c.what, c.k:sub(1, -5), g(v))
    end
  end
  local ratio = lift / (ins.mass * ins.g)
  if not flagged and not (ratio >= 1e-3 and ratio <= 1e3) then
    warn("lift/weight", "lift/weight = %s is implausible for a hovering insect (expected 1e-3 .. 1e3): "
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

---------------------------------------------------------------- Ellington (1984)
local function checkr1(fname, r1)
  if not num(r1) or not (r1 > 0 and r1 < 1) then
    error(("flapdyn.%s: r1 is %s, expected a non-dimensional radius in (0, 1)"):format(fname, showv(r1)), 3)
  end
end
function M.ellington_r2(r1) checkr1("ellington_r2", r1); return 0.929 * r1 ^ 0.732 end
function M.ellington_r3(r1) checkr1("ellington_r3", r1); return 0.900 * r1 ^ 0.581 end

---------------------------------------------------------------- the check
--- check(d) -> ins, pack, raw, via: the checked fields of an Insect (SI,
--- without its engine object), the numbers for core._insect_new, and for
--- sanity() the description as given and the fields given in mm / mg.
function M.check(d)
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
  local pack = {
    rho = ins.rho, g = ins.g, mass = ins.mass, Ixx = ins.Ixx, Iyy = ins.Iyy, Izz = ins.Izz,
    Ixz = ins.Ixz, l1 = ins.l1, R = ins.R, cbar = ins.cbar, r1 = ins.r1, r2 = ins.r2,
    r3 = ins.r3, rcp = ins.rcp, Phi = ins.Phi, n = ins.n, Psi_a = ins.Psi_a, aero = pack_aero,
    xh = ins.xh,
  }
  return ins, pack, raw, via
end

M.sanity = sanity
M.angle, M.check_aero, M.chord_moments, M.copy, M.showv, M.options = angle, check_aero, chord_moments, copy, showv, options
M.num, M.fail = num, fail

return M
