-- flapdyn.ss: the StateSpace class: named states and inputs, closed loops, modes,
-- export.  Every StateSpace method is listed here; the longer ones live in
-- the module of their concept and are loaded from there.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local output = require "flapdyn.output"
local M = {}
local error = base.error -- usage errors at the user's line
local doc, matrix = base.doc, core.matrix

local doc = base.doc
local matrix = core.matrix

local StateSpace = {}
StateSpace.__index = StateSpace
StateSpace.__name = "flapdyn.StateSpace"
M.StateSpace = StateSpace

local function names(list, n, what, default_prefix)
  if list == nil then
    local t = {}
    for i = 1, n do t[i] = default_prefix .. i end
    return t
  end
  if type(list) ~= "table" then
    error(("flapdyn.ss: %s is a %s, expected a table of %d names"):format(what, type(list), n), 3)
  end
  if #list ~= n then
    error(("flapdyn.ss: %s has %d names, expected %d"):format(what, #list, n), 3)
  end
  local seen = {}
  for i = 1, n do
    local s = list[i]
    if type(s) ~= "string" or s == "" then
      error(("flapdyn.ss: %s[%d] is %s, expected a non-empty string"):format(what, i, tostring(s)), 3)
    end
    if seen[s] then error(("flapdyn.ss: %s[%d] '%s' repeats a name"):format(what, i, s), 3) end
    seen[s] = true
  end
  return {table.unpack(list)}
end

local function tomatrix(x, what)
  if x == nil then return nil end
  local ok, m = pcall(matrix, x)
  if not ok then
    error(("flapdyn.ss: %s: %s"):format(what, (tostring(m):gsub("^.-bad argument #1 to '%w+' %((.*)%)$", "%1"))), 3)
  end
  return m
end

-- units: nil or a list of n strings (one per name, in order)
local function unitlist(list, n, what)
  if list == nil then return nil end
  if type(list) ~= "table" or #list ~= n then
    error(("flapdyn.ss: %s is %s, expected a list of %d unit strings"):format(what,
      type(list) == "table" and ("a list of " .. #list) or tostring(list), n), 3)
  end
  for i = 1, n do
    if type(list[i]) ~= "string" then
      error(("flapdyn.ss: %s[%d] is %s, expected a unit string"):format(what, i, tostring(list[i])), 3)
    end
  end
  return {table.unpack(list)}
end

--- flapdyn.ss{A=, B=, C=, D=, states=, inputs=, outputs=, *_units=, name=, dt=}
--- Outputs y = C x + D c.  Without C, C = I (the outputs are the states,
--- named and unitised as the states); without D, D = 0.
local SS_KEYS = base.set {"A", "B", "C", "D", "states", "inputs", "outputs", "state_units", "input_units",
  "output_units", "name", "meta", "dt"}
function M.ss(spec)
  if type(spec) ~= "table" then
    error(("flapdyn.ss: argument is a %s, expected a table {A = ..., B = ...}"):format(type(spec)), 2)
  end
  base.check_options("flapdyn.ss", spec, SS_KEYS)
  local A = tomatrix(spec.A, "A")
  if A == nil then error("flapdyn.ss: field 'A' is missing, expected a square matrix", 2) end
  local dt = spec.dt
  if dt ~= nil and not (type(dt) == "number" and dt > 0 and dt < math.huge) then
    error(("flapdyn.ss: dt is %s, expected a sample time > 0 (s) for a discrete system, or nil"):format(tostring(dt)), 2)
  end
  local n, n2 = A:size()
  if n ~= n2 then error(("flapdyn.ss: A is %dx%d, expected a square matrix"):format(n, n2), 2) end
  local B = tomatrix(spec.B, "B")
  local m = 0
  if B ~= nil then
    local r
    r, m = B:size()
    if r ~= n then error(("flapdyn.ss: B has %d rows, expected %d (the rows of A)"):format(r, n), 2) end
  end
  local C = tomatrix(spec.C, "C")
  local p
  if C ~= nil then
    local c
    p, c = C:size()
    if c ~= n then error(("flapdyn.ss: C has %d columns, expected %d (the states)"):format(c, n), 2) end
  else
    p = n
    C = core.eye(n)
  end
  local D = tomatrix(spec.D, "D")
  if D ~= nil then
    local r, c = D:size()
    if m == 0 then error("flapdyn.ss: D is given, but the system has no inputs (B is missing)", 2) end
    if r ~= p or c ~= m then
      error(("flapdyn.ss: D is %dx%d, expected %dx%d (outputs x inputs)"):format(r, c, p, m), 2)
    end
  elseif m > 0 then
    D = matrix(p, m, 0)
  end
  local states = names(spec.states, n, "states", "x")
  local inputs = m > 0 and names(spec.inputs, m, "inputs", "u") or {}
  local default_out = spec.C == nil
  local outputs = names(spec.outputs or (default_out and states or nil), p, "outputs", "y")
  local state_units = unitlist(spec.state_units, n, "state_units")
  local output_units = unitlist(spec.output_units or (default_out and state_units or nil), p, "output_units")
  -- an output may carry a state's name only if it is that state (so the
  -- columns of a response never disagree); it may not carry an input's
  local sidx, iidx = {}, {}
  for i, s in ipairs(states) do sidx[s] = i end
  for i, s in ipairs(inputs) do iidx[s] = i end
  for i, s in ipairs(outputs) do
    if iidx[s] then
      error(("flapdyn.ss: outputs[%d] '%s' is also an input name, expected a distinct name"):format(i, s), 2)
    end
    local k = sidx[s]
    if k then
      local same = true
      for j = 1, n do if C[i][j] ~= (j == k and 1 or 0) then same = false end end
      for j = 1, m do if D[i][j] ~= 0 then same = false end end
      if not same then
        error(("flapdyn.ss: outputs[%d] '%s' is a state name but row %d of C, D is not that state; "
          .. "expected another name"):format(i, s, i), 2)
      end
    end
  end
  local sys = setmetatable({
    n = n, m = m, p = p, _A = A, _B = B, _C = C, _D = D, name = spec.name,
    states = states, inputs = inputs, outputs = outputs,
    state_units = state_units, input_units = unitlist(spec.input_units, m, "input_units"),
    output_units = output_units, meta = spec.meta, dt = dt,
  }, StateSpace)
  sys.index = sidx
  sys.input_index = iidx
  sys.output_index = {}
  for i, s in ipairs(outputs) do sys.output_index[s] = i end
  return sys
end

local function checksys(sys, fname)
  if getmetatable(sys) ~= StateSpace then
    base.uerror(("%s: self is a %s, expected a StateSpace (use sys:%s(...))"):format(
      fname, type(sys), fname:match("[%w_]+$")))
  end
  return sys
end
M._checksys = checksys

function StateSpace.A(sys) return checksys(sys, "A")._A:copy() end
function StateSpace.B(sys)
  checksys(sys, "B")
  return sys._B and sys._B:copy() or nil
end
function StateSpace.C(sys) return checksys(sys, "C")._C:copy() end
function StateSpace.D(sys)
  checksys(sys, "D")
  return sys._D and sys._D:copy() or nil
end

--- Paper gain layout (Eq. 9) for the attitude model: K is 3x6 with rows
--- (dPhi, dTheta, barPhi) and columns (p, q, r, phi, theta, psi).
function M.paper_gains(k)
  if type(k) ~= "table" then
    error(("flapdyn.paper_gains: argument is a %s, expected a table {k1=..., ..., k6=...}"):format(type(k)), 2)
  end
  for key, v in pairs(k) do
    if not (type(key) == "string" and key:match("^k[1-6]$")) then
      error(("flapdyn.paper_gains: unknown gain '%s', expected k1..k6"):format(tostring(key)), 2)
    end
    if type(v) ~= "number" or v ~= v or v == math.huge or v == -math.huge then
      error(("flapdyn.paper_gains: %s is %s, expected a finite number"):format(key, tostring(v)), 2)
    end
  end
  local g = function(name) return k[name] or 0 end
  return matrix {
    {g "k1", 0, 0, g "k2", 0, 0},
    {0, 0, g "k5", 0, 0, g "k6"},
    {0, g "k3", 0, 0, g "k4", 0},
  }
end

----------------------------------------------------------------- named gains
-- One home for gain names (feedback, sweep, transitions, delay_*): the
-- paper's Eq. 9 names k1..k6 are (input, state) pairs found by name, so
-- they mean the same feedback on the attitude and the hover model;
-- "<input>_<state>" names any entry (barPhi_u, dPhi_v, ...); K<i>_<j> by index.
local paper_pairs = {k1 = {"dPhi", "p"}, k2 = {"dPhi", "phi"}, k3 = {"barPhi", "q"},
  k4 = {"barPhi", "theta"}, k5 = {"dTheta", "r"}, k6 = {"dTheta", "psi"}}
local paper_pos = {k1 = {1, 1}, k2 = {1, 4}, k5 = {2, 3}, k6 = {2, 6}, k3 = {3, 2}, k4 = {3, 5}}
local function index_of(list, name)
  for i, s in ipairs(list or {}) do if s == name then return i end end
end
local function gain_names(sys)
  local ks = {}
  for _, k in ipairs {"k1", "k2", "k3", "k4", "k5", "k6"} do
    local pr = paper_pairs[k]
    if (index_of(sys.inputs, pr[1]) and index_of(sys.states, pr[2])) or (sys.n == 6 and sys.m == 3) then
      ks[#ks + 1] = k
    end
  end
  local eg = (sys.inputs[1] or "u1") .. "_" .. (sys.states[1] or "x1")
  return ("%s, <input>_<state> (inputs %s; states %s; e.g. %s) or K<i>_<j> (1 <= i <= %d, 1 <= j <= %d)"):format(
    #ks > 0 and table.concat(ks, ", ") or "(no k1..k6)", table.concat(sys.inputs, " "),
    table.concat(sys.states, " "), eg, sys.m, sys.n)
end
--- flapdyn._gain_entry(sys, name) -> i, j | nil, why: the entry of K a gain name is.
function M._gain_entry(sys, name)
  if type(name) ~= "string" then
    return nil, ("gain name is %s, expected a string: %s"):format(tostring(name), gain_names(sys))
  end
  local i, j = name:match("^K(%d+)_(%d+)$")
  if i then
    i, j = tonumber(i), tonumber(j)
    if i < 1 or i > sys.m or j < 1 or j > sys.n then
      return nil, ("gain '%s' is outside K (%dx%d)"):format(name, sys.m, sys.n)
    end
    return i, j
  end
  local pr = paper_pairs[name]
  if pr then
    local a, b = index_of(sys.inputs, pr[1]), index_of(sys.states, pr[2])
    if a and b then return a, b end
    if sys.n == 6 and sys.m == 3 then return paper_pos[name][1], paper_pos[name][2] end
    return nil, ("gain '%s' is %s <- %s (Eq. 9), but this model has no %s %s; gain names here: %s"):format(
      name, pr[1], pr[2], a and "state" or "input", a and pr[2] or pr[1], gain_names(sys))
  end
  for at = 1, #name do
    if name:sub(at, at) == "_" then
      local a, b = index_of(sys.inputs, name:sub(1, at - 1)), index_of(sys.states, name:sub(at + 1))
      if a and b then return a, b end
    end
  end
  return nil, ("unknown gain '%s', expected %s"):format(name, gain_names(sys))
end
--- flapdyn._gain_matrix(sys, K, fname, level): a table of named gains -> the m x n K.
function M._gain_matrix(sys, K, fname, level)
  local Km = matrix(sys.m, sys.n, 0)
  for key, v in pairs(K) do
    local i, j = M._gain_entry(sys, key)
    if not i then error(("%s: %s"):format(fname, j), (level or 1) + 1) end
    if type(v) ~= "number" or v ~= v or v == math.huge or v == -math.huge then
      error(("%s: gain %s is %s, expected a finite number"):format(fname, tostring(key), tostring(v)), (level or 1) + 1)
    end
    Km[i][j] = Km[i][j] + v
  end
  return Km
end

--- sys:feedback(K): closed loop for c = K x (A_cl = A + B K).
function StateSpace.feedback(sys, K)
  checksys(sys, "feedback")
  if sys._B == nil then error("feedback: the system has no inputs (B is missing)", 2) end
  local Km
  if type(K) == "table" and getmetatable(K) == nil and K[1] == nil then
    Km = M._gain_matrix(sys, K, "feedback", 2)
  else
    local ok, r = pcall(matrix, K)
    if not ok then error("feedback: K: " .. tostring(r):gsub("^.-%((.*)%)$", "%1"), 2) end
    Km = r
  end
  local r, c = Km:size()
  if r ~= sys.m or c ~= sys.n then
    error(("feedback: K is %dx%d, expected %dx%d (inputs x states)"):format(r, c, sys.m, sys.n), 2)
  end
  local cl = M.ss {
    A = sys._A + sys._B * Km, B = sys._B, C = sys._C + sys._D * Km, D = sys._D,
    states = sys.states, inputs = sys.inputs, outputs = sys.outputs,
    state_units = sys.state_units, input_units = sys.input_units, output_units = sys.output_units,
    name = (sys.name or "system") .. " (closed loop)", meta = sys.meta,
  }
  cl.K = Km
  cl.open_loop = sys
  return cl
end

function StateSpace.eig(sys, values_only)
  checksys(sys, "eig")
  return core.eig(sys._A, values_only)
end

----------------------------------------------------------------- modes
local Modes = {}
Modes.__index = Modes
Modes.__name = "flapdyn.Modes"
M.Modes = Modes

local ln2 = math.log(2)

-- one mode of a Modes list: a plain table that prints on one line
local Mode = {__name = "flapdyn.Mode"}
function Mode.__tostring(m)
  local life = m.t_half and ("t_half %.4g s"):format(m.t_half)
    or m.t_double and ("t_double %.4g s"):format(m.t_double) or "neutral"
  return ("mode %s: lambda = %s (%s%s, %s)%s"):format(tostring(m.index), tostring(m.lambda),
    m.kind, m.period and (", period %.4g s"):format(m.period) or "", life,
    m.name and (" " .. m.name) or "")
end

--- flapdyn.modes(A_or_sys [, opts]) -> Modes
local MODE_OPTS = {threshold = true, states = true}
function M.modes(A, opts)
  opts = opts or {}
  if type(opts) ~= "table" then
    error(("modes: options are a %s, expected a table {threshold =, states =}"):format(type(opts)), 2)
  end
  base.check_options("modes", opts, MODE_OPTS, "options")
  local states, A_m = nil, A
  local sys = getmetatable(A) == StateSpace and A or nil
  if sys then states, A_m = sys.states, sys.dt and require("flapdyn")._continuous_A(sys) or sys._A end
  states = states or opts.states
  local thr = opts.threshold or 0.1
  if type(thr) ~= "number" or not (thr >= 0 and thr <= 1) then
    error(("modes: threshold is %s, expected a number in [0, 1]"):format(tostring(thr)), 2)
  end
  local vals, vecs = core.eig(A_m)
  local n = #vals
  if states == nil then
    states = {}
    for i = 1, n do states[i] = "x" .. i end
  end
  local list = setmetatable({states = states, threshold = thr, dt = sys and sys.dt,
    wingbeat_hz = sys and require("flapdyn")._wingbeat_hz and require("flapdyn")._wingbeat_hz(sys)}, Modes)
  for k = 1, n do
    local lam = vals[k]
    local re, im = lam.re, lam.im
    local wn = lam:abs()
    local mode = setmetatable({
      index = k, lambda = lam, re = re, im = im, wn = wn,
      zeta = wn > 0 and -re / wn or nil,
      kind = im ~= 0 and "oscillatory" or "real",
      stable = re < 0,
      vector = {}, dominant = {},
    }, Mode)
    if im ~= 0 then mode.period = 2 * math.pi / math.abs(im) end
    if re < 0 then mode.t_half = ln2 / -re elseif re > 0 then mode.t_double = ln2 / re end
    for i = 1, n do
      local z = vecs[k][i]
      mode.vector[i] = z
      mode.vector[states[i]] = z
      if z:abs() >= thr then mode.dominant[#mode.dominant + 1] = states[i] end
    end
    if M._classify_mode then mode.name = M._classify_mode(mode, states) end
    list[k] = mode
  end
  return list
end

function StateSpace.modes(sys, opts)
  checksys(sys, "modes")
  return M.modes(sys, opts)
end

local function fmt_num(x, w)
  if math.abs(x) < 0.005 then x = 0 end
  return ("%" .. w .. ".2f"):format(x)
end
local function fmt_c(re, im, pair)
  if math.abs(re) < 0.005 then re = 0 end
  if math.abs(im) < 0.005 or not pair then return ("%.2f"):format(re) end
  return ("%.2f ± %.2fi"):format(re, math.abs(im))
end

--- tostring(modes): the layout of the paper's Tables 5-6: one column per
--- real mode or conjugate pair, eigenvalue row, one row per state;
--- '*' marks dominant components (|v_i| >= threshold).
function Modes.__tostring(list)
  local cols = {}
  local k = 1
  while list[k] do
    local m = list[k]
    cols[#cols + 1] = m
    if m.im ~= 0 and list[k + 1] and list[k + 1].im == -m.im then k = k + 2 else k = k + 1 end
  end
  local out = {}
  local w = 18
  local head = {("%-10s"):format("Mode")}
  local lrow = {("%-10s"):format("lambda")}
  for j, m in ipairs(cols) do
    head[#head + 1] = ("%" .. w .. "s"):format(tostring(j))
    local pair = m.im ~= 0
    lrow[#lrow + 1] = ("%" .. w .. "s"):format(pair and ("%.2f ± %.2fi"):format(m.re, math.abs(m.im))
      or ("%.2f"):format(m.re))
  end
  out[#out + 1] = table.concat(head)
  out[#out + 1] = table.concat(lrow)
  for i, s in ipairs(list.states) do
    local row = {("%-10s"):format("d" .. s)}
    for _, m in ipairs(cols) do
      local z = m.vector[i]
      local cell = fmt_c(z.re, z.im, m.im ~= 0)
      if z:abs() >= list.threshold then cell = cell .. "*" else cell = cell .. " " end
      row[#row + 1] = ("%" .. w .. "s"):format(cell)
    end
    out[#out + 1] = table.concat(row)
  end
  -- the mode figures (flapdyn.modes' fields): wn, zeta, period, t_half (or
  -- t_double, marked +), the same in wingbeats when the model knows its
  -- wingbeat frequency, and the mode name
  local function frow(label, f)
    local row = {("%-10s"):format(label)}
    for _, m in ipairs(cols) do row[#row + 1] = ("%" .. w .. "s"):format(f(m) .. " ") end
    out[#out + 1] = table.concat(row)
  end
  local function g(x) return x and ("%.4g"):format(x) or "-" end
  frow("wn", function(m) return g(m.wn) end)
  frow("zeta", function(m) return g(m.zeta) end)
  frow("period", function(m) return g(m.period) end)
  frow("t_half", function(m) return m.t_half and g(m.t_half) or m.t_double and (g(m.t_double) .. "+") or "-" end)
  local fw = list.wingbeat_hz
  if fw then
    frow("t_half_wb", function(m)
      return m.t_half and g(m.t_half * fw) or m.t_double and (g(m.t_double * fw) .. "+") or "-"
    end)
  end
  frow("name", function(m) return m.name or "-" end)
  out[#out + 1] = ("* dominant (|component| >= %g); eigenvalues in 1/s; wn in rad/s, period and t_half in s%s%s"):format(
    list.threshold, fw and (", t_half_wb in wingbeats (%g Hz)"):format(fw) or "",
    "; t_half + is a doubling time (unstable)")
  return table.concat(out, "\n")
end

--- modes:csv(): one row per mode: mode,re,im then re,im of each component;
--- the units line gives re in 1/s and im in rad/s (the eigenvalues of a
--- discrete model are its continuous ones too, s = log(z)/dt: flapdyn.modes);
--- the components (of a vector of arbitrary scale) have none.
function Modes.csv(list)
  local h = {"mode", "re", "im"}
  for _, s in ipairs(list.states) do h[#h + 1] = s .. "_re"; h[#h + 1] = s .. "_im" end
  local rows = {}
  for k, m in ipairs(list) do
    local row = {k, m.re, m.im}
    for i = 1, #list.states do
      row[#row + 1] = m.vector[i].re
      row[#row + 1] = m.vector[i].im
    end
    rows[k] = row
  end
  return output.csv {header = h, units = {re = "1/s", im = "rad/s"}, rows = rows}
end

function StateSpace.__tostring(sys)
  local lines = {("StateSpace%s: %d states (%s), %d inputs (%s), %d outputs (%s)"):format(
    sys.name and (" '" .. sys.name .. "'") or "", sys.n, table.concat(sys.states, ", "),
    sys.m, table.concat(sys.inputs, ", "), sys.p, table.concat(sys.outputs, ", "))}
  lines[#lines + 1] = "A = " .. tostring(sys._A)
  if sys._B then lines[#lines + 1] = "B = " .. tostring(sys._B) end
  lines[#lines + 1] = "C = " .. tostring(sys._C)
  if sys._D then lines[#lines + 1] = "D = " .. tostring(sys._D) end
  return table.concat(lines, "\n")
end


------------------------------------------------------------ methods elsewhere
-- The methods whose work lives in the module of its concept, loaded when
-- first called.  A tail call: error levels and positions are the method's.
local function from(mod, name)
  local function method(...) return require(mod).methods[name](...) end
  return method
end
-- gain and parameter sweeps (flapdyn.sweep)
StateSpace.sweep = from("flapdyn.sweep", "sweep")
StateSpace.transitions = from("flapdyn.transitions", "transitions")
StateSpace.direction = from("flapdyn.sweep", "direction")
-- controllability, placement, LQR (flapdyn.control)
StateSpace.controllable = from("flapdyn.control", "controllable")
StateSpace.stabilisable = from("flapdyn.control", "stabilisable")
StateSpace.place = from("flapdyn.control", "place")
StateSpace.lqr = from("flapdyn.control", "lqr")
StateSpace.lqr_batch = from("flapdyn.control", "lqr_batch")
-- time responses (flapdyn.response)
StateSpace.initial = from("flapdyn.response", "initial")
StateSpace.step = from("flapdyn.response", "step")
StateSpace.impulse = from("flapdyn.response", "impulse")
StateSpace.lsim = from("flapdyn.response", "lsim")
StateSpace.horizon = from("flapdyn.response", "horizon")
-- delayed loops (flapdyn.delay)
StateSpace.delay_margin = from("flapdyn.delay", "delay_margin")
StateSpace.delay_roots = from("flapdyn.delay", "delay_roots")

------------------------------------------------------------ mode names
local groups = {p = "roll", phi = "roll", q = "pitch", theta = "pitch", r = "yaw", psi = "yaw",
  u = "forward", w = "heave", v = "side"}

--- flapdyn._classify_mode(mode, states): a name from the dominant variables.
function M._classify_mode(mode, states)
  if type(mode) ~= "table" or type(mode.vector) ~= "table" or type(mode.re) ~= "number"
     or type(mode.im) ~= "number" then
    error(("_classify_mode: mode is %s, expected a mode table from flapdyn.modes"):format(tostring(mode)), 2)
  end
  if type(states) ~= "table" then
    error(("_classify_mode: states is %s, expected a table of state names"):format(tostring(states)), 2)
  end
  for i, s in ipairs(states) do
    if type(s) ~= "string" or not (base.Complex and getmetatable(mode.vector[i]) == getmetatable(core.complex(0))) then
      error(("_classify_mode: state %d (%s) or mode.vector[%d] is invalid, expected a name and a complex component"):format(
        i, tostring(s), i), 2)
    end
  end
  local best, order = {}, {}
  for i, s in ipairs(states) do
    local gname = groups[s] or s
    local a = mode.vector[i]:abs()
    if a >= 0.1 then
      if best[gname] == nil then order[#order + 1] = gname; best[gname] = a
      elseif a > best[gname] then best[gname] = a end
    end
  end
  local rank = {roll = 1, pitch = 2, yaw = 3, forward = 4, side = 5, heave = 6}
  table.sort(order, function(x, y) return (rank[x] or 99) < (rank[y] or 99) end)
  local what = #order > 0 and table.concat(order, "-") or "mixed"
  local scale = mode.wn
  local kind
  if mode.im ~= 0 then
    kind = mode.re < 0 and "oscillation" or (mode.re > 0 and "unstable oscillation" or "neutral oscillation")
  elseif mode.re < 0 then kind = "subsidence"
  elseif mode.re > 0 then kind = "divergence"
  else kind = "neutral" end
  if mode.im == 0 and math.abs(mode.re) < 1e-12 * math.max(1, scale) then kind = "neutral" end
  return what .. " " .. kind
end

------------------------------------------------------------ export
local function atomic_write(fname, path, text) return output.write_file(fname, path, text, "file") end

local num = output.fmtnum

function StateSpace.export(sys, opts)
  local fname = "export"
  if getmetatable(sys) ~= StateSpace then error("export: self is not a StateSpace (use sys:export{...})", 2) end
  opts = opts or {}
  if type(opts) ~= "table" then error(("export: argument is a %s, expected a table {format=, file=}"):format(type(opts)), 2) end
  base.check_options("export", opts, {format = true, file = true}, "opts")
  local fmt = opts.format or "csv"
  local n, m = sys.n, sys.m
  local A, B = sys._A, sys._B
  local out = {}
  local su = sys.state_units or {}
  if fmt == "csv" then
    local h = {"row"}
    for j = 1, n do h[#h + 1] = "A:" .. sys.states[j] end
    for j = 1, m do h[#h + 1] = "B:" .. sys.inputs[j] end
    h[#h + 1] = "unit"
    local rows = {}
    for i = 1, n do
      local r = {sys.states[i]}
      for j = 1, n do r[#r + 1] = A[i][j] end
      for j = 1, m do r[#r + 1] = B[i][j] end
      r[#r + 1] = su[i] or ""
      rows[i] = r
    end
    out[1] = output.csv({header = h, rows = rows}):sub(1, -2)
  elseif fmt == "octave" or fmt == "matlab" then
    local function mat(name, M, r, c)
      out[#out + 1] = name .. " = ["
      for i = 1, r do
        local row = {}
        for j = 1, c do row[j] = num(M[i][j]) end
        out[#out + 1] = "  " .. table.concat(row, " ") .. (i < r and ";" or "")
      end
      out[#out + 1] = "];"
    end
    out[1] = "% flapdyn " .. base.version .. ": " .. (sys.name or "StateSpace") .. "  (dx/dt = A x + B c, y = C x + D c, SI units)"
    mat("A", A, n, n)
    if m > 0 then mat("B", B, n, m) end
    mat("C", sys._C, sys.p, n)
    if m > 0 then mat("D", sys._D, sys.p, m) end
    local q = function(list) local t = {} for i, s in ipairs(list) do t[i] = "'" .. s .. "'" end return "{" .. table.concat(t, ", ") .. "}" end
    out[#out + 1] = "states = " .. q(sys.states) .. ";"
    if m > 0 then out[#out + 1] = "inputs = " .. q(sys.inputs) .. ";" end
    out[#out + 1] = "outputs = " .. q(sys.outputs) .. ";"
  elseif fmt == "numpy" then
    out[1] = ("# flapdyn %s: %s; %d states, %d inputs; rows are [A | B]"):format(base.version,
      sys.name or "StateSpace", n, m)
    out[2] = "# states: " .. table.concat(sys.states, " ")
    out[3] = "# inputs: " .. table.concat(sys.inputs, " ")
    out[4] = ("# AB = numpy.loadtxt(file); A, B = AB[:, :%d], AB[:, %d:]"):format(n, n)
    for i = 1, n do
      local r = {}
      for j = 1, n do r[#r + 1] = num(A[i][j]) end
      for j = 1, m do r[#r + 1] = num(B[i][j]) end
      out[#out + 1] = table.concat(r, " ")
    end
  elseif fmt == "json" then
    local function arr(Mx, r, c)
      local rows = {}
      for i = 1, r do
        local row = {}
        for j = 1, c do row[j] = Mx[i][j] end
        rows[i] = output.array(row)
      end
      return output.array(rows)
    end
    local function list(t) local l = {}; for i, x in ipairs(t) do l[i] = x end; return output.array(l) end
    out[1] = output.encode(output.object({name = ((sys.name or ""):gsub('[%c"\\]', "")),
      states = list(sys.states), inputs = list(sys.inputs), outputs = list(sys.outputs), A = arr(A, n, n),
      B = m > 0 and arr(B, n, m) or nil, C = arr(sys._C, sys.p, n), D = m > 0 and arr(sys._D, sys.p, m) or nil},
      {"name", "states", "inputs", "outputs", "A", "B", "C", "D"}), nil, 0, {}, "export", {sep = ", "})
  else
    error(("export: format is %s, expected 'csv', 'octave', 'numpy' or 'json'"):format(tostring(fmt)), 2)
  end
  local text = table.concat(out, "\n") .. "\n"
  if opts.file ~= nil then atomic_write(fname, opts.file, text) end
  return text
end

doc(M.ss, "flapdyn.ss", [[
flapdyn.ss{A = A, B = B, C = C, D = D, states = {...}, inputs = {...}, outputs = {...}
           [, state_units, input_units, output_units, name]}
  A linear time-invariant model dx/dt = A x + B c, y = C x + D c with named
  states, inputs and outputs.  A is n x n, B n x m (optional), C p x n, D
  p x m.  Without C, C = I: the outputs are the states (their names and
  units); without D, D = 0.  Names default to x1.., u1.., y1...  An output
  may carry a state's name only if it is that state (row of C a unit
  vector, row of D zero).  Units are lists of strings, one per name.
  Unknown fields are rejected.
  Methods: sys:A(), B(), C(), D(), feedback(K), eig(), modes(), and the
  responses (step, impulse, lsim, initial: trajectories carry the outputs
  as extra columns).]])
doc(StateSpace.A, "StateSpace:A", "sys:A() -> a copy of the state matrix")
doc(StateSpace.B, "StateSpace:B", "sys:B() -> a copy of the input matrix (nil if none)")
doc(StateSpace.C, "StateSpace:C", "sys:C() -> a copy of the output matrix (p x n; I when not given)")
doc(StateSpace.D, "StateSpace:D", "sys:D() -> a copy of the feedthrough matrix (p x m; nil if no inputs)")
doc(StateSpace.feedback, "StateSpace:feedback", [[
sys:feedback(K) -> closed-loop StateSpace
  The closed loop for the control law c = K x (the paper's sign convention,
  Eq. 9): A_cl = A + B K, with the outputs of the closed loop y = (C + D K) x
  + D v for a reference input v added to c (c = K x + v; B, D unchanged).
  K is an m x n matrix (inputs x states) or a
  table of named gains (missing ones are 0): k1..k6 of Eq. 9 (dPhi <- p, phi;
  barPhi <- q, theta; dTheta <- r, psi, found by state/input name, so the
  hover model takes k1..k5), <input>_<state> for any entry (barPhi_u,
  dPhi_v, ...) or K<i>_<j> by index.]])
doc(StateSpace.eig, "StateSpace:eig", "sys:eig() -> values, vectors   (as flapdyn.eig(sys:A()))")
doc(StateSpace.modes, "StateSpace:modes", [[
sys:modes([{threshold = 0.1}]) -> Modes
  One entry per eigenvalue, in flapdyn.eig order: lambda (complex), re, im,
  vector (unit eigenvector keyed by index and by state name), dominant (state
  names with |component| >= threshold), wn = |lambda| (rad/s), zeta =
  -re/|lambda|, kind ("real"/"oscillatory"), stable, period = 2 pi/|im| (s,
  oscillatory only), t_half = ln 2/|re| (s, stable) or t_double (unstable).
  tostring(modes) prints the layout of the paper's Tables 5-6; modes:csv()
  gives one row per mode (mode,re,im, then re,im of each component).]])
doc(M.modes, "flapdyn.modes", "flapdyn.modes(A_or_sys [, {threshold=, states=}]) -> Modes (see StateSpace:modes)")
doc(M.paper_gains, "flapdyn.paper_gains", [[
flapdyn.paper_gains{k1=, ..., k6=} -> 3x6 Matrix
  The gain matrix of the paper's Eq. 9: rows (dPhi, dTheta, barPhi), columns
  (p, q, r, phi, theta, psi): dPhi = k1 p + k2 phi, dTheta = k5 r + k6 psi,
  barPhi = k3 q + k4 theta.  Gains in rad per (rad/s) or rad per rad.]])
doc(Modes.csv, "Modes:csv", "modes:csv() -> CSV text: mode,re,im,<state>_re,<state>_im,...; # units: re=1/s im=rad/s")

doc(M._classify_mode, "flapdyn._classify_mode", [=[
flapdyn._classify_mode(mode, states) -> name
  The mode name used by sys:modes(): the motions whose states dominate
  (roll = p/phi, pitch = q/theta, yaw = r/psi, forward = u, side = v,
  heave = w, in that order), and subsidence / divergence / oscillation /
  unstable oscillation / neutral.]=])
doc(StateSpace.export, "StateSpace:export", [=[
sys:export{format = "csv"|"octave"|"numpy"|"json" [, file = path]} -> text
  The model as text: CSV (one row per state: A then B columns, unit),
  Octave/MATLAB assignments (A = [...]; B = [...]; states = {...}), numpy
  (rows [A | B] for numpy.loadtxt, names in # comments) or JSON.  With file,
  the text is also written there (atomically: temp file then rename).]=])

return M
