-- flapdyn.trajectory: the Trajectory class (:at, :final, :series, :csv, :json, :plot).
local base = require "flapdyn.base"
local plot = require "flapdyn.plot"
local M = {}
local error = base.error -- usage errors at the user's line
local output = require "flapdyn.output"
local doc, isnum, argerr, uerror = base.doc, base.isnum, base.argerr, base.uerror
local fmt = string.format

-- State order (documented in flapdyn-lua(7), never changed): the 3-DOF
-- state is (p, q, r, phi, theta, psi), rad/s and rad, ZYX Euler angles, body
-- axes x forward, y left, z up; controls (dPhi, dTheta, barPhi) in rad.
local ROT_STATES = {"p", "q", "r", "phi", "theta", "psi"}
local ROT_UNITS = {p = "rad/s", q = "rad/s", r = "rad/s", phi = "rad", theta = "rad", psi = "rad"}
local CONTROLS = {"dPhi", "dTheta", "barPhi"}
local CTRL_UNITS = {dPhi = "rad", dTheta = "rad", barPhi = "rad"}
M._ROT_STATES, M._ROT_UNITS, M._CONTROLS, M._CTRL_UNITS = ROT_STATES, ROT_UNITS, CONTROLS, CTRL_UNITS

----------------------------------------------------------------- Trajectory
local Trajectory = {}
Trajectory.__name = "flapdyn.Trajectory"
M.Trajectory = Trajectory
local Tmeth = Trajectory -- methods live in the class table
Trajectory.__index = Trajectory
Trajectory.__len = function(self)
  local t = rawget(self, "t")
  return type(t) == "table" and #t or 0
end

--- Build a trajectory: t (array), X (Matrix nt x n), names; C, cnames optional.
local function new_traj(t, X, names, units, C, cnames, cunits, extra)
  local tr = {t = t, names = {}, states = names, inputs = cnames or {}, units = {}, data = {}}
  for j, s in ipairs(names) do
    tr.names[#tr.names + 1] = s
    tr.data[s] = X:col(j)
    tr.units[s] = units and units[s]
  end
  if C then
    for j, s in ipairs(cnames) do
      tr.names[#tr.names + 1] = s
      tr.data[s] = C:col(j)
      tr.units[s] = cunits and cunits[s]
    end
  end
  for k, v in pairs(extra or {}) do tr[k] = v end
  -- columns as fields too (traj.phi), unless the name is taken
  for s, col in pairs(tr.data) do
    if rawget(tr, s) == nil and Trajectory[s] == nil then tr[s] = col end
  end
  return setmetatable(tr, Trajectory)
end
M._new_trajectory = new_traj

local function checktraj(self, fname)
  if getmetatable(self) ~= Trajectory or type(rawget(self, "t")) ~= "table" or
    type(rawget(self, "data")) ~= "table" or type(rawget(self, "names")) ~= "table" or
    type(rawget(self, "units")) ~= "table" then
    uerror(fmt("%s: self is a %s, expected a Trajectory (use traj:%s(...))", fname, type(self),
      fname:match("[%w_]+$")))
  end
  return self
end

local function row_at(self, i)
  local r = {t = self.t[i]}
  for j, s in ipairs(self.names) do
    local v = self.data[s][i]
    r[s] = v
    r[j] = v
  end
  return r
end

function Tmeth.at(self, t)
  checktraj(self, "at")
  local ts = self.t
  local n = #ts
  if not isnum(t) then argerr("at", "t", t, "a finite time in s") end
  if n == 0 or type(ts[1]) ~= "number" or type(ts[n]) ~= "number" then
    uerror("at: the trajectory has no valid times (a broken copy?)")
  end
  if t < ts[1] or t > ts[n] then
    argerr("at", "t", t, fmt("a time in [%.9g, %.9g] s (the trajectory's span)", ts[1], ts[n]))
  end
  local lo, hi = 1, n
  while hi - lo > 1 do
    local mid = (lo + hi) // 2
    if ts[mid] <= t then lo = mid else hi = mid end
  end
  if ts[lo] == t then return row_at(self, lo) end
  if ts[hi] == t then return row_at(self, hi) end
  local w = (t - ts[lo]) / (ts[hi] - ts[lo])
  local r = {t = t}
  for j, s in ipairs(self.names) do
    local col = self.data[s]
    local v = col[lo] + w * (col[hi] - col[lo])
    r[s] = v
    r[j] = v
  end
  return r
end

function Tmeth.final(self)
  checktraj(self, "final")
  return row_at(self, #self.t)
end

function Tmeth.series(self, name)
  checktraj(self, "series")
  if name == "t" then return self.t end
  local c = self.data[name]
  if c == nil then
    argerr("series", "name", name, "one of t, " .. table.concat(self.names, ", "))
  end
  return c
end

--- CSV text: header t,<names>, then the units line (output.csv's dialect).
local function csv_text(self, opts)
  local deg = opts and opts.deg
  local u = {"s"}
  local head = {"t"}
  local conv = {}
  for _, s in ipairs(self.names) do
    local unit = self.units[s]
    if deg and unit == "rad" then
      head[#head + 1] = s .. "_deg"; u[#u + 1] = "deg"; conv[s] = 180 / math.pi
    elseif deg and unit == "rad/s" then
      head[#head + 1] = s .. "_deg"; u[#u + 1] = "deg/s"; conv[s] = 180 / math.pi
    else
      head[#head + 1] = s
      u[#u + 1] = unit or ""
    end
  end
  local cols, rows = {}, {}
  for j, s in ipairs(self.names) do cols[j] = self.data[s] end
  for i = 1, #self.t do
    local row = {self.t[i]}
    for j, s in ipairs(self.names) do row[j + 1] = cols[j][i] * (conv[s] or 1) end
    rows[i] = row
  end
  return output.csv {header = head, units = u, rows = rows}
end

local atomic_write = output.write_file


function Tmeth.csv(self, path, opts)
  checktraj(self, "csv")
  if type(path) == "table" and opts == nil then path, opts = nil, path end
  if opts ~= nil and type(opts) ~= "table" then argerr("csv", "opts", opts, "a table {deg = true}") end
  if opts ~= nil then base.check_options("csv", opts, {deg = true}, "opts") end
  local text = csv_text(self, opts)
  if path == nil then return text end
  return atomic_write("csv", path, text)
end

-- the layout of Trajectory:json: shortest round-trip numbers (NaN, inf as
-- null), no spaces, keys in this order (output.encode with a style)
local JSON_STYLE = {sep = ",", colon = ":"}

--- JSON: {"t": [...], "columns": {"name": [...]}, "units": {...}, "states": [...], "inputs": [...]}
function Tmeth.json(self, path)
  checktraj(self, "json")
  local columns, units = {}, {}
  for _, s in ipairs(self.names) do columns[s] = output.array(self.data[s]); units[s] = self.units[s] end
  local list = function(t) local l = {}; for i, x in ipairs(t or {}) do l[i] = x end; return output.array(l) end
  local doc = output.object({t = list(self.t), columns = output.object(columns, self.names),
    units = output.object(units, self.names), states = list(self.states), inputs = list(self.inputs)},
    {"t", "columns", "units", "states", "inputs"})
  local text = output.encode(doc, nil, 0, {}, "trajectory", JSON_STYLE) .. "\n"
  if path == nil then return text end
  return atomic_write("json", path, text)
end

function Trajectory.__tostring(self)
  if not pcall(checktraj, self, "tostring") or #self.t == 0 then return "Trajectory (empty or broken)" end
  local n = #self.t
  local lines = {fmt("Trajectory: %d samples, t = %.6g .. %.6g s, %s", n, self.t[1], self.t[n],
    table.concat(self.names, ", "))}
  if self.form then lines[1] = lines[1] .. fmt(" (%s", self.form) ..
    (self.steps and fmt(", %d steps)", self.steps) or ")") end
  local fin = row_at(self, n)
  local parts = {}
  for _, s in ipairs(self.names) do
    local u = self.units[s]
    if u == "rad" then parts[#parts + 1] = fmt("%s = %.6g deg", s, fin[s] * 180 / math.pi)
    else parts[#parts + 1] = fmt("%s = %.6g%s", s, fin[s], u and (" " .. u) or "") end
  end
  lines[2] = "final: " .. table.concat(parts, ", ")
  return table.concat(lines, "\n")
end


--- panel for a trajectory
local function traj_panel(self, opts, fname)
  local vars = opts.vars or opts[1] or self.states
  if type(vars) == "string" then vars = {vars} end
  if type(vars) ~= "table" or #vars == 0 then argerr(fname, "vars", vars, "a list of state or input names") end
  local deg = opts.deg
  if deg == nil then deg = true end
  local series, units = {}, {}
  for i, v in ipairs(vars) do
    local col = self.data[v]
    if col == nil then
      argerr(fname, fmt("vars[%d]", i), v, "one of " .. table.concat(self.names, ", "))
    end
    local u = self.units[v]
    local y = col
    if deg and (u == "rad" or u == "rad/s") then
      y = {}
      for k = 1, #col do y[k] = col[k] * 180 / math.pi end
      u = u == "rad" and "deg" or "deg/s"
    end
    units[u or ""] = true
    series[#series + 1] = {x = self.t, y = y, label = v .. (u and (" (" .. u .. ")") or ""),
      dash = opts.dash}
  end
  local ul = {}
  for u in pairs(units) do if u ~= "" then ul[#ul + 1] = u end end
  table.sort(ul)
  return {series = series, title = opts.title, xlabel = opts.xlabel or "t (s)",
    ylabel = opts.ylabel or table.concat(ul, ", ")}
end
M._traj_panel = traj_panel

function Tmeth.plot(self, opts)
  checktraj(self, "plot")
  opts = opts or {}
  if type(opts) ~= "table" then argerr("plot", "opts", opts, "a table {vars = {...}, file = ...}") end
  local panel = traj_panel(self, opts, "plot")
  return plot.plot {panels = {panel}, file = opts.file, title = opts.title, size = opts.size,
    quiet = opts.quiet}
end


doc(Tmeth.at, "Trajectory:at", "traj:at(t) -> row {t=, <name>=, [i]=} by linear interpolation between samples")
doc(Tmeth.final, "Trajectory:final", "traj:final() -> the last row {t=, p=, ..., [1]=, ...}")
doc(Tmeth.series, "Trajectory:series", "traj:series(name) -> the column of a state or input (also traj.name), or traj.t")
doc(Tmeth.csv, "Trajectory:csv", [=[
traj:csv([path] [, {deg = true}]) -> CSV text or path
  Header t,<states>,<inputs>, then a '# units:' line, then the rows;
  shortest round-trip numbers (flapdyn(1) OUTPUT).  With a path the file
  is written to path.tmp-XXXX and renamed (no half files).]=])
doc(Tmeth.json, "Trajectory:json", [=[
traj:json([path]) -> JSON text or path
  {"t": [...], "columns": {"<name>": [...]}, "units": {...}, "states": [...],
  "inputs": [...]}; full-precision numbers, NaN/inf as null.  Written
  atomically with a path.]=])
doc(Tmeth.plot, "Trajectory:plot", [=[
traj:plot{vars = {"phi", "theta"}, file = "x.svg", deg = true, title =, quiet =} -> file | nil | text
  Angles and rates are plotted in degrees unless deg = false.  Without file
  a terminal preview is printed (nil returned), or with quiet = true
  returned as text.]=])

return M
