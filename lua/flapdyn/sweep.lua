-- flapdyn.sweep: gain layouts and parameter directions of a StateSpace, and the
-- gain and parameter sweeps over them (in C, over all cores).  Transitions
-- along one of these paths: flapdyn.transitions.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local ss = require "flapdyn.ss"
local models = require "flapdyn.models"
local M = {}
local error = base.error -- usage errors at the user's line
local output = require "flapdyn.output"
local plot = require "flapdyn.plot"
local doc, matrix, isnum, set = base.doc, core.matrix, base.isnum, base.set
local StateSpace = ss.StateSpace
local atomic_write = output.write_file
local G0, dimscale, lon, lat, ctl, zdown_flip = base.defaults.g, models._dimscale, models._lon, models._lat, models._ctl, models._zdown_flip
local checkspec, checksys, num = base.check_options, ss._checksys, output.fmtnum
local methods = {}
M.methods = methods

------------------------------------------------------------ gain layouts

local function base_K(sys, fname, K)
  if K == nil then return core.zeros(sys.m, sys.n) end
  local Km
  if type(K) == "table" and getmetatable(K) == nil and K[1] == nil then
    Km = ss._gain_matrix(sys, K, fname .. ": K", 3)
  else
    local ok, r = pcall(matrix, K)
    if not ok then error(fname .. ": K: " .. tostring(r), 3) end
    Km = r
  end
  local r, c = Km:size()
  if r ~= sys.m or c ~= sys.n then
    error(("%s: K is %dx%d, expected %dx%d (inputs x states)"):format(fname, r, c, sys.m, sys.n), 3)
  end
  return Km
end

-- Direction D = B S of a gain: S has ones at the layout's entries.
local function gain_direction(sys, fname, name, layout)
  local entries = layout and layout[name]
  if entries == nil then
    local i, j = ss._gain_entry(sys, name)
    if not i then error(("%s: %s, or a name in layout"):format(fname, j), 3) end
    entries = {{i, j}}
  end
  local S = core.zeros(sys.m, sys.n)
  for _, e in ipairs(entries) do
    local i, j, w = e[1], e[2], e[3] or 1
    if math.type(i) ~= "integer" or math.type(j) ~= "integer" or i < 1 or i > sys.m or j < 1 or j > sys.n then
      error(("%s: gain '%s' entry {%s, %s} is outside K (%dx%d)"):format(fname, name, tostring(i),
        tostring(j), sys.m, sys.n), 3)
    end
    S[i][j] = S[i][j] + w
  end
  return sys._B * S
end

-- The unit of a gain: K maps states to inputs (c = K x), so entry (i, j) is
-- in <input unit>/<state unit> ("rad/(rad/s)", as the scripts write it);
-- nil when the model does not give both units or the entries of a layout
-- gain differ in unit (left out of the CSV's units line).
local function gain_unit(sys, name, layout)
  local entries = layout and layout[name]
  if entries == nil then
    local i, j = ss._gain_entry(sys, name)
    entries = {{i, j}}
  end
  local iu, su, unit = sys.input_units, sys.state_units, nil
  if not (iu and su) then return nil end
  for _, e in ipairs(entries) do
    local a, b = iu[e[1]], su[e[2]]
    if a == nil or b == nil or a == "" or b == "" then return nil end
    local u = a .. "/" .. (b:find("[/ ]") and ("(" .. b .. ")") or b)
    if unit ~= nil and u ~= unit then return nil end
    unit = u
  end
  return unit
end

-- Grid values from {from, to, n [, "log"]}, {from=, to=, n=, log=}, {values = {...}} or a list.
local function grid(fname, name, g)
  if type(g) ~= "table" then
    error(("%s: %s is %s, expected {from, to, n [, log = true]} or a list of values"):format(fname, name, tostring(g)), 3)
  end
  local from, to, n, lg = g.from, g.to, g.n, g.log
  -- {from, to, n [, "log"]}: n may be an integral float (100.0, a script
  -- parameter given as 1e3); with a 4th element "log"/"lin" it must be a count
  local function whole(x) return math.type(x) == "integer" or (isnum(x) and x == math.floor(x)) end
  if from == nil and #g >= 3 and #g <= 4 and g.values == nil
     and ((#g == 3 and whole(g[3])) or g[4] == "log" or g[4] == "lin") then
    from, to, n = g[1], g[2], g[3]
    if g[4] == "log" then lg = true end
  end
  if math.type(n) == "float" and n == math.floor(n) and n >= 1 and n <= 1e7 then n = math.tointeger(n) end
  local vals = {}
  if from ~= nil then
    if not isnum(from) or not isnum(to) then
      error(("%s: %s range is from %s to %s, expected finite numbers"):format(fname, name, tostring(from), tostring(to)), 3)
    end
    if math.type(n) ~= "integer" or n < 1 or n > 1e7 then
      error(("%s: %s has n = %s, expected a whole number of points in 1..1e7"):format(fname, name, tostring(n)), 3)
    end
    if lg then
      if from == 0 or to == 0 or (from < 0) ~= (to < 0) then
        error(("%s: %s log range from %g to %g must not include or cross 0"):format(fname, name, from, to), 3)
      end
      local s = from < 0 and -1 or 1
      local a, b = math.log(math.abs(from)), math.log(math.abs(to))
      for i = 1, n do vals[i] = s * math.exp(n == 1 and a or a + (b - a) * (i - 1) / (n - 1)) end
      vals[1], vals[n] = from, to
    else
      for i = 1, n do vals[i] = n == 1 and from or from + (to - from) * (i - 1) / (n - 1) end
      vals[n] = to
    end
  else
    local list = g.values or g
    for i = 1, #list do
      if not isnum(list[i]) then
        error(("%s: %s value %d is %s, expected a finite number"):format(fname, name, i, tostring(list[i])), 3)
      end
      vals[i] = list[i]
    end
    if #vals == 0 then error(("%s: %s has no values"):format(fname, name), 3) end
  end
  return vals, lg and true or false
end

------------------------------------------------------------ model parameters
local affine = set {"l1", "g"}
for _, list in ipairs {lon, lat, ctl} do for _, k in ipairs(list) do affine[k] = true end end
-- insect parameters a model built by ins:hover_model() / ins:attitude_model()
-- can be rebuilt with (ins:with{name = value}); A is not affine in them
local insect_params = {"rho", "mass", "R", "cbar", "r1", "r2", "r3", "rcp", "Phi", "Phi_deg", "n",
  "Psi_a", "Psi_a_deg", "alpha_mid", "alpha_mid_deg", "chi0", "chi0_deg", "Ixx", "Iyy", "Izz", "Ixz"}
local is_insect_param = set(insect_params)

local function param_names(sys)
  local meta = type(sys.meta) == "table" and sys.meta or {}
  local names = {}
  if meta.kind == "hover" then
    names = {"l1", "g"}
    for _, list in ipairs {lon, lat, ctl} do for _, k in ipairs(list) do names[#names + 1] = k end end
  elseif meta.kind == "attitude" then
    names = {"Lp", "Mq", "Nr", "L_dPhi", "M_barPhi", "N_dTheta"}
  end
  if meta.insect then for _, k in ipairs(insect_params) do names[#names + 1] = k end end
  return table.concat(names, ", ")
end

-- D = dA/dp and p0 of a parameter A is affine in (model-builder fields)
local function param_direction(sys, fname, name, level)
  level = (level or 1) + 1
  local meta = type(sys.meta) == "table" and sys.meta or {}
  local spec = meta.spec
  if type(spec) ~= "table" or (meta.kind ~= "hover" and meta.kind ~= "attitude") then
    error(("%s: the system was not built by flapdyn.hover_model, flapdyn.attitude_model or an insect, so it has no named parameters; pass direction = D (A(p) = A + p D)"):format(fname), level)
  end
  if not affine[name] then
    error(("%s: unknown parameter '%s'; parameters of this %s model: %s (or pass direction = D)"):format(
      fname, tostring(name), meta.kind, param_names(sys)), level)
  end
  local builder = meta.kind == "hover" and models.hover_model or models.attitude_model
  local function with(base, v)
    local t = {}
    for k, x in pairs(base) do t[k] = x end
    t[name] = v
    return builder(t)._A
  end
  local ok, A1 = pcall(with, spec, 1)
  if not ok then
    error(("%s: %s is not a parameter of this %s model; its parameters: %s (or pass direction = D)"):format(
      fname, name, meta.kind, param_names(sys)), level)
  end
  local D = A1 - with(spec, 0)
  if D:norm() == 0 and name == "l1" and meta.insect and (spec.Mu ~= nil or spec.Lv ~= nil) then
    -- an insect's published Mu, Lv: moving the hinge moves them as Mu = l1 Xu, Lv = -l1 Yv
    local t = {}
    for k, x in pairs(spec) do t[k] = x end
    t.Mu, t.Lv = nil, nil
    D = with(t, 1) - with(t, 0)
  end
  if D:norm() == 0 then
    if name == "l1" then
      error(("%s: A does not depend on l1 in this model: Mu and Lv were given, so l1 has no effect; omit Mu and Lv (they then follow l1: Mu = l1 Xu, Lv = -l1 Yv), build from an insect (ins:hover_model()), or pass direction = D"):format(fname), level)
    end
    error(("%s: A does not depend on %s in this model (parameters: %s)"):format(fname, name, param_names(sys)), level)
  end
  local p0 = spec[name]
  if p0 == nil then p0 = name == "g" and G0 or 0 end
  if spec.l1 ~= nil and (name == "Mu" or name == "Lv") and spec[name] == nil then
    -- the value that came from l1, in the units and frame it is typed in
    p0 = meta.derivatives[name]
    if spec.nondim ~= nil then p0 = p0 / dimscale(fname, spec.nondim)[name] end
    if meta.frame == "z-down" and zdown_flip[name] then p0 = -p0 end
  end
  return D, p0
end

-- A(p) for a parameter of the insect the model was built from (not affine)
local function insect_path(sys, fname, name)
  local meta = sys.meta
  local ins, opts, kind = meta.insect, meta.insect_opts, meta.kind
  local function A_of(v)
    local ok, r = pcall(function()
      local i2 = ins:with {[name] = v}
      return kind == "hover" and i2:hover_model(opts) or i2:attitude_model()
    end)
    if not ok then
      error(("%s: %s = %.6g: %s"):format(fname, name, v, tostring(r):gsub("^.-:%d+: ", "")), 0)
    end
    return r
  end
  return A_of
end

------------------------------------------------------------ sweep
local Sweep = {}
Sweep.__index = Sweep
Sweep.__name = "flapdyn.Sweep"
M.Sweep = Sweep

local sweep_known = set {"gains", "params", "K", "layout", "order", "threads", "general",
  "stop_on_error"}

function methods.sweep(sys, spec)
  local fname = "sweep"
  checksys(sys, fname)
  checkspec(fname, spec, sweep_known)
  local gains, params = spec.gains or {}, spec.params or {}
  if type(gains) ~= "table" or type(params) ~= "table" then
    error("sweep: gains and params must be tables {name = range}", 2)
  end
  local names = {}
  for k in pairs(gains) do names[#names + 1] = k end
  for k in pairs(params) do
    if gains[k] ~= nil then error(("sweep: '%s' is both a gain and a parameter"):format(k), 2) end
    names[#names + 1] = k
  end
  if spec.order then
    if type(spec.order) ~= "table" or #spec.order ~= #names then
      error(("sweep: order lists %s names, expected all %d swept names"):format(
        type(spec.order) == "table" and #spec.order or tostring(spec.order), #names), 2)
    end
    for _, k in ipairs(spec.order) do
      if gains[k] == nil and params[k] == nil then error(("sweep: order names '%s', which is not swept"):format(tostring(k)), 2) end
    end
    names = {table.unpack(spec.order)}
  else
    table.sort(names, function(a, b) return tostring(a) < tostring(b) end)
  end
  if #names < 1 or #names > 3 then
    error(("sweep: %d swept gains/parameters, expected 1 to 3"):format(#names), 2)
  end
  local A0 = sys._A
  if next(gains) ~= nil then
    if sys._B == nil then error("sweep: gains need inputs, but the system has no B", 2) end
    A0 = A0 + sys._B * base_K(sys, fname, spec.K)
  elseif spec.K ~= nil then
    A0 = A0 + sys._B * base_K(sys, fname, spec.K)
  end
  local D, V, LG = {}, {}, {}
  for i, k in ipairs(names) do
    if gains[k] ~= nil then
      D[i] = gain_direction(sys, fname, k, spec.layout)
      V[i], LG[i] = grid(fname, k, gains[k])
    else
      local p = params[k]
      if type(p) ~= "table" then
        error(("sweep: params.%s is %s, expected {from, to, n [, direction = D]}"):format(k, tostring(p)), 2)
      end
      if p.direction == nil then
        -- a parameter of the model builder: A(p) = A + (p - p0) D
        if type(sys.meta) == "table" and sys.meta.insect and is_insect_param[k] then
          error(("sweep: A is not affine in the insect parameter %s; use sys:transitions{param = '%s', ...} (follows the insect), flapdyn.derivatives_batch, or an affine parameter (l1, g, a derivative name)"):format(k, k), 2)
        end
        local Dm, p0 = param_direction(sys, fname, k, 2)
        D[i] = Dm
        A0 = A0 - Dm * p0
      else
        local ok, Dm = pcall(matrix, p.direction)
        if not ok then error(("sweep: params.%s.direction: %s"):format(k, tostring(Dm)), 2) end
        D[i] = Dm
      end
      local g = {}
      for kk, vv in pairs(p) do if kk ~= "direction" then g[kk] = vv end end
      V[i], LG[i] = grid(fname, k, g)
    end
  end
  local threads = spec.threads or 0 -- checked by the engine (flapdyn_par_threads)
  if spec.stop_on_error ~= nil and type(spec.stop_on_error) ~= "boolean" then
    error(("sweep: stop_on_error is %s, expected a boolean"):format(tostring(spec.stop_on_error)), 2)
  end
  local re, im, ab, info = core._sweep(A0, D, V, threads, spec.general, spec.stop_on_error)
  -- the units of the CSV's columns: the gains' (parameters have none
  -- known); eigenvalues in 1/s and rad/s, or z of a discrete model (dt) in 1
  local units = {}
  for _, k in ipairs(names) do
    if gains[k] ~= nil then units[k] = gain_unit(sys, k, spec.layout) end
  end
  local ure, uim = "1/s", "rad/s"
  if sys.dt then ure, uim = "1", "1" end
  units.abscissa = ure
  for k = 1, sys.n do units["re" .. k] = ure; units["im" .. k] = uim end
  local res = setmetatable({names = names, values = V, npoints = info.npoints, re = re, im = im,
    abscissa = ab, info = info, states = sys.states, n = sys.n, system = sys, log = LG,
    failed = info.failed, units = units}, Sweep)
  -- failed points are a soft failure: recorded with their parameters, NaN
  -- rows in the result, one warning (stop_on_error = true raises instead)
  if #res.failed > 0 then
    for _, f in ipairs(res.failed) do f.params = res:point(f.index) end
    local first, parts = res.failed[1], {}
    for _, k in ipairs(names) do parts[#parts + 1] = ("%s=%.6g"):format(k, first.params[k]) end
    base.warn(("sweep: %d of %d points failed (first: point %d, %s: %s); their eigenvalues are NaN, see result.failed")
      :format(#res.failed, res.npoints, first.index, table.concat(parts, " "), first.error))
  end
  return res
end

--- res:point(j) -> {name = value, ...} of point j (1-based).
function Sweep.point(res, j)
  if math.type(j) ~= "integer" or j < 1 or j > res.npoints then
    error(("point: j is %s, expected an integer in 1..%d"):format(tostring(j), res.npoints), 2)
  end
  local t, r = {}, j - 1
  for d = #res.names, 1, -1 do
    local nv = #res.values[d]
    t[res.names[d]] = res.values[d][r % nv + 1]
    r = r // nv
  end
  return base.record(t, "SweepPoint")
end

function Sweep.eigenvalues(res, j)
  res:point(j)
  local t = {}
  for k = 1, res.n do t[k] = core.complex(res.re[j][k], res.im[j][k]) end
  return t
end

function Sweep.csv(res, file)
  local h = {}
  for _, k in ipairs(res.names) do h[#h + 1] = k end
  h[#h + 1] = "abscissa"
  for k = 1, res.n do h[#h + 1] = "re" .. k; h[#h + 1] = "im" .. k end
  local rows = {}
  local re, im, ab = res.re, res.im, res.abscissa
  for j = 1, res.npoints do
    local p = res:point(j)
    local r = {}
    for _, k in ipairs(res.names) do r[#r + 1] = p[k] end
    r[#r + 1] = ab[j][1]
    local rr, ii = re:row(j), im:row(j)
    for k = 1, res.n do r[#r + 1] = rr[k]; r[#r + 1] = ii[k] end
    rows[j] = r
  end
  local text = output.csv {header = h, units = res.units, rows = rows}
  if file ~= nil then atomic_write("csv", file, text) end
  return text
end

function Sweep.__tostring(res)
  local nst, minab, maxab = 0, math.huge, -math.huge
  for j = 1, res.npoints do
    local a = res.abscissa[j][1]
    if a < 0 then nst = nst + 1 end
    if a == a and a < minab then minab = a end -- failed points (NaN) do not count
    if a == a and a > maxab then maxab = a end
  end
  local parts = {}
  for i, k in ipairs(res.names) do
    local v = res.values[i]
    parts[#parts + 1] = ("%s: %d values %g .. %g"):format(k, #v, v[1], v[#v])
  end
  local range = minab <= maxab and ("spectral abscissa %.6g .. %.6g 1/s"):format(minab, maxab)
    or "spectral abscissa: none (every point failed)"
  return ("Sweep of %d points (%s); %d blocks, %d threads\n  stable at %d points; %s"):format(
    res.npoints, table.concat(parts, "; "), res.info.nblocks, res.info.threads, nst, range)
end

--- res:plot{file=, title=}: root locus (all eigenvalues of every point).
function Sweep.plot(res, opts)
  opts = opts or {}
  if type(opts) ~= "table" then error("plot: argument must be a table {file=, title=}", 2) end
  local file = opts.file
  local term
  if file == nil then term = "dumb size 79,24"
  elseif base.badpath(file) then error("plot: file " .. base.badpath(file), 2)
  elseif file:match("%.svg$") then term = "svg size 800,600 dynamic"
  elseif file:match("%.png$") then term = "pngcairo size 800,600"
  else error(("plot: file '%s' should end in .svg or .png"):format(file), 2) end
  -- the points as a gnuplot datablock in the script (no data file)
  local re, im = res.re, res.im
  local lines = {"$roots << EOD"}
  for j = 1, res.npoints do
    local p = res:point(j)
    local rr, ii = re:row(j), im:row(j)
    local c = p[res.names[1]]
    if res.log and res.log[1] then c = math.log(math.abs(c), 10) end
    for k = 1, res.n do lines[#lines + 1] = num(rr[k]) .. " " .. num(ii[k]) .. " " .. num(c) end
  end
  lines[#lines + 1] = "EOD\n"
  local data = table.concat(lines, "\n")
  local q = output.gp_quote
  local ok, r = pcall(output.gnuplot, "plot", function(target)
    local s = {data, ("set terminal %s\nset output %s\n"):format(term, target),
      ("set title %s\n"):format(q(opts.title or ("root locus over " .. table.concat(res.names, ", ")))),
      "set xlabel 'Re(lambda) [1/s]'\nset ylabel 'Im(lambda) [rad/s]'\nset grid\n"}
    if file then
      s[#s + 1] = ("set cblabel %s\nplot $roots using 1:2:3 with points pt 7 ps 0.4 palette notitle\n"):format(
        q((res.log and res.log[1]) and ("log10 |" .. res.names[1] .. "|") or res.names[1]))
    else
      s[#s + 1] = "plot $roots using 1:2 with points pt '*' notitle\n"
    end
    return table.concat(s)
  end, file)
  if not ok then base.uerror(base.clean(r)) end
  return r
end

--- sys:direction(name) -> D, p0: dA/dp of a model parameter (A is affine in it), current value.
function methods.direction(sys, name)
  checksys(sys, "direction")
  local meta = type(sys.meta) == "table" and sys.meta or {}
  if meta.insect and is_insect_param[name] then
    error(("direction: A is not affine in the insect parameter %s; sys:transitions{param = '%s'} follows it on the insect (ins:with), or pick an affine parameter: l1, g or a derivative name"):format(name, name), 2)
  end
  return param_direction(sys, "direction", name, 2)
end


doc(StateSpace.sweep, "StateSpace:sweep", [=[
sys:sweep{gains = {k2 = {from, to, n [, "log"]}, ...} [, params =, K =, layout =, order =, threads = 0]} -> Sweep
  Eigenvalues of the closed loop A + B (K + sum g_i S_i) on the grid of one
  to three gains, in C over all cores.  Gains: the names of sys:feedback
  (k1..k6 of Eq. 9 by state/input name, k1..k5 on the hover model;
  <input>_<state> such as barPhi_u; K<i>_<j>), or names in layout
  ({name = {{row, col [, weight]}, ...}}).  Ranges {from, to, n [, "log"]},
  {from=, to=, n=, log=}, {values = {...}} or a list of values.  params =
  {name = {direction = D, from, to, n}} sweeps A + p D instead.  Names are
  swept in alphabetical order (or order = {...}), the first slowest.
  Result fields: names, values, npoints, re, im (npoints x n Matrices, each
  row sorted as flapdyn.eig), abscissa (npoints x 1), info; methods
  :point(j), :eigenvalues(j), :csv([file]), :plot{file=}.]=])
doc(Sweep.point, "Sweep:point", "res:point(j) -> {name = value, ...}: the gains of point j")
doc(Sweep.eigenvalues, "Sweep:eigenvalues", "res:eigenvalues(j) -> the sorted eigenvalues (complex) of point j")
doc(Sweep.csv, "Sweep:csv", "res:csv([file]) -> CSV: gains..., abscissa, re1, im1, ..., one row per point; # units: line (gains in input/state units, eigenvalues 1/s, rad/s; 1 for a discrete model)")
doc(Sweep.plot, "Sweep:plot", [=[
res:plot{file = "locus.svg"|"locus.png" [, title]} -> file | text
  Root locus: every eigenvalue of every point in the complex plane,
  coloured by the first gain (gnuplot).  Without file, returns a text
  plot for the terminal.]=])
doc(StateSpace.direction, "StateSpace:direction", [=[
sys:direction(name) -> D, p0
  For models built by flapdyn.hover_model / attitude_model: the matrix D =
  dA/dp of a parameter p that A depends on affinely (l1, g, or a derivative
  such as Mq, Xu, Lv) and its current value p0, so A(p) = A + (p - p0) D.
  On an insect's model l1 moves the published Mu, Lv by Xu, -Yv per metre.
  sys:sweep{params = {l1 = {from, to, n}}} and sys:transitions{param = "l1",
  ...} use it when no direction is given (p is then the parameter's value).]=])

-- for flapdyn.transitions: the same gain layouts, grids and parameter paths
M._base_K, M._gain_direction, M._grid = base_K, gain_direction, grid
M._param_direction, M._insect_path, M._is_insect_param = param_direction, insect_path, is_insect_param

return M
