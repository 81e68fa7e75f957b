-- flapdyn.base: what every module of the library shares -- the documentation
-- registry, the one error path (argerror, uerror), the one option validator
-- (check_options), plain result records, units, physical defaults, and the
-- documentation of the C core's own functions.
local core = require "flapdyn.core"
local M = {}

M.version = "0.1.0"
M.Matrix = core._methods.Matrix
M.Complex = core._methods.Complex

------------------------------------------------------------------ docs
-- documentation registry: docs[fn] = {name=, text=}; docs_by_name[name] = entry
local docs = setmetatable({}, {__mode = "k"})
local by_name = {}
M.docs, M.docs_by_name = docs, by_name

--- doc(fn_or_nil, name, text): register documentation (flapdyn.doc).
function M.doc(fn, name, text)
  if type(name) ~= "string" or name == "" then
    error(("flapdyn.doc: name is %s, expected a non-empty string"):format(
      type(name) == "string" and "''" or ("a " .. type(name))), 2)
  end
  if type(text) ~= "string" then
    error(("flapdyn.doc: text is a %s, expected a string"):format(type(text)), 2)
  end
  local e = {name = name, text = text}
  if fn ~= nil then docs[fn] = e end
  by_name[name] = e
  return fn
end
local doc = M.doc
doc(M.doc, "flapdyn.doc", [[
flapdyn.doc(fn, name, text) -> fn
  Register documentation so that help(fn) and help(name) print `text`.
  name is "flapdyn.x" for a function, "Type:method" for a method.]])

------------------------------------------------------------------ defaults
-- The one set of physical defaults, used by every builder that takes g or rho
-- (insect, hover_model, the simulator).  Read-only: pass g = / rho = instead.
M.defaults = setmetatable({}, {
  __index = {g = 9.80665, rho = 1.225},
  __newindex = function(_, k)
    error(("flapdyn.defaults is read-only (tried to set '%s'); pass %s = ... to the builder instead"):format(
      tostring(k), tostring(k)), 2)
  end,
  __pairs = function(t) return next, getmetatable(t).__index, nil end,
})
doc(nil, "flapdyn.defaults", [[
flapdyn.defaults -> {g = 9.80665, rho = 1.225}   (read-only)
  The physical defaults of every builder: g (standard gravity, m/s^2) for
  flapdyn.insect, flapdyn.hover_model and the simulator; rho (ISA sea
  level, kg/m^3) for flapdyn.insect.  A preset may state its own sourced
  value (drosophila/paper: rho = 1.2, the density the paper's Table 3 was
  calibrated with).]])

--- quiet() -> flapdyn.quiet (set by the user or by -q): no progress or notes.
function M.quiet()
  local f = package.loaded.flapdyn
  return type(f) == "table" and f.quiet
end

--- warn(msg [, once]): the one warning path of the library: "flapdyn: <msg>"
--- on stderr, unless flapdyn.quiet is set (-q).  With once (true, or a key
--- string), a warning of the same message (or key) already given in this
--- process is not repeated: a loop that builds many insects warns once.
--- Returns true if it was written.
local warned, nwarned = {}, 0
function M.warn(msg, once)
  local key = once == true and msg or once
  if M.quiet() or (key and warned[key]) then return false end
  if key and nwarned < 10000 then warned[key], nwarned = true, nwarned + 1 end
  io.stderr:write("flapdyn: ", msg, "\n")
  return true
end

------------------------------------------------------------------ errors
--- error(msg [, level]): error() for the library's usage errors (flapdyn._error).
--- The position is that of the innermost frame at or above `level` that
--- is neither C nor the library's own Lua code -- the user's line, however
--- deep in the library the check ran.  Level 0 and non-string values
--- are passed on as they are.  Every module binds `local error` to it; the
--- C binding's luaL_error follows the same rule (lfd_luaerror).
local raw_error, getinfo = error, debug.getinfo
function M.error(msg, level)
  level = level or 1
  if level == 0 or type(msg) ~= "string" then return raw_error(msg, level) end
  local function lib(info)
    return info.source:find("lua/flapdyn/", 1, true) or info.source:find("lua/5.4/flapdyn/", 1, true)
  end
  local l = level + 1 -- as seen from here (1 is this function)
  while true do
    local info = getinfo(l, "Sln")
    if info == nil then return raw_error(msg, 0) end
    if info.currentline > 0 and not lib(info) then return raw_error(msg, l) end
    if info.what == "C" and (info.name == "pcall" or info.name == "xpcall") then
      -- a pcall of the library's own: it catches this and re-raises it
      -- its own way, so no position (it would end up inside its message)
      local up = getinfo(l + 1, "S")
      if up and lib(up) then return raw_error(msg, 0) end
    end
    l = l + 1
  end
end
local error = M.error

--- badpath(path) -> nil if path is a usable file name, else the text
--- "is ..., expected ..." (to follow the argument's name).  A NUL byte
--- would cut the name that the C library sees ("x\0y.csv" opened "x"):
--- refused everywhere a path is taken (the one check of file names).
function M.badpath(path)
  if type(path) == "string" and path ~= "" and not path:find("\0", 1, true) then return nil end
  if type(path) ~= "string" then
    return ("is %s, expected a file name"):format(type(path) == "number" and tostring(path) or ("a " .. type(path)))
  end
  return ("is %q, expected a non-empty file name without NUL bytes"):format(path)
end
--- checkpath(fname, path [, what]): raise "<fname>: <what> is ...,
--- expected ..." (what defaults to "file name") unless path is usable.
function M.checkpath(fname, path, what)
  local bad = M.badpath(path)
  if bad then error(("%s: %s %s"):format(fname, what or "file name", bad), 3) end
  return path
end
function M.isnum(x) return type(x) == "number" and x == x and x ~= math.huge and x ~= -math.huge end

--- showv(v): a user value in an error message, without running its
--- __tostring (which could raise, or not return a string).
function M.showv(v)
  local t = type(v)
  if t == "string" then return "'" .. (#v > 60 and v:sub(1, 57) .. "..." or v) .. "'" end
  if t == "number" or t == "boolean" or t == "nil" then return tostring(v) end
  local mt = getmetatable(v)
  local name = type(mt) == "table" and rawget(mt, "__name")
  return "a " .. (type(name) == "string" and name or t)
end

--- uerror(msg): error(msg) at the user's line (M.error's placement; the
--- form the older modules use).
function M.uerror(msg) M.error(msg, 2) end
local uerror = M.uerror

--- argerr(fname, what, v, expected): "<fname>: <what> is <v>, expected <expected>"
--- at the user's line (the argerror of the library).
function M.argerr(fname, what, v, expected)
  local s = type(v) == "string" and ("'" .. v .. "'") or tostring(v)
  if type(v) == "table" and getmetatable(v) == nil then s = "a table" end
  uerror(("%s: %s is %s, expected %s"):format(fname, what, s, expected))
end

--- clean(msg): strip the library's own position from an error re-raised at
--- the user's level (a user callback's error keeps its own).
function M.clean(msg)
  msg = tostring(msg)
  return (msg:gsub("^[^:\n]*lua/flapdyn/[%w_]+%.lua:%d+: ", ""))
end

--- call(fname, f, ...): f(...), its error re-raised as "<fname>: ..." at the user's line.
function M.call(fname, f, ...)
  local r = table.pack(pcall(f, ...))
  if not r[1] then uerror(fname .. ": " .. M.clean(r[2])) end
  return table.unpack(r, 2, r.n)
end

------------------------------------------------------------------ options
--- set(list) -> {name = true, ...}
function M.set(list)
  local s = {}
  for _, k in ipairs(list) do s[k] = true end
  return s
end

--- edit_distance(a, b): Levenshtein distance (for "did you mean"), short names only.
function M.edit_distance(a, b)
  if #a > 40 or #b > 40 then return math.huge end
  local prev = {}
  for j = 0, #b do prev[j] = j end
  for i = 1, #a do
    local cur = {[0] = i}
    for j = 1, #b do
      local cost = a:byte(i) == b:byte(j) and 0 or 1
      cur[j] = math.min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost)
    end
    prev = cur
  end
  return prev[#b]
end

--- suggest(name, known_list) -> the nearest known name (edit distance <= 2
--- and below the length of name), or nil.
function M.suggest(name, known)
  if type(name) ~= "string" then return nil end
  local best, bd = nil, 3
  for _, k in ipairs(known) do
    local d = M.edit_distance(name:lower(), k:lower())
    if d < bd and d < #name then best, bd = k, d end
  end
  return best
end

--- check_options(fname, t, known [, what]): the one validator of option
--- tables.  t must be a plain table; every key must be in known (a set);
--- an unknown key raises "<fname>: unknown field 'k', did you mean 'x'?
--- (expected one of ...)" at the user's line.  Returns t.
function M.check_options(fname, t, known, what)
  if type(t) ~= "table" or getmetatable(t) ~= nil then
    uerror(("%s: %s is a %s, expected a table of fields"):format(fname, what or "argument", type(t)))
  end
  for k in pairs(t) do
    if not known[k] then
      local list = {}
      for name in pairs(known) do list[#list + 1] = name end
      table.sort(list)
      local best = M.suggest(k, list)
      uerror(("%s: unknown field %s%s (%s)"):format(fname,
        type(k) == "string" and ("'" .. k .. "'") or tostring(k),
        best and (", did you mean '" .. best .. "'?") or "",
        #list > 0 and ("expected one of " .. table.concat(list, ", ")) or "this call takes no options"))
    end
  end
  return t
end

------------------------------------------------------------------ records
--- record(t, name) -> t: a plain result table (fields, lists) that prints
--- readably: tostring gives "name {field = value, ...}", as the REPL shows
--- tables.  One metatable per name.
local records = {}
local function record_mt(name, mt)
  mt = mt or {}
  mt.__name = "flapdyn." .. name
  mt.__record = name
  function mt.__tostring(v)
    local repl = package.loaded["flapdyn.repl"]
    return name .. " " .. (repl and repl.format(v, 0, nil, true) or "{...}")
  end
  records[name] = mt
  return mt
end
function M.record(t, name)
  return setmetatable(t, records[name] or record_mt(name))
end
M.record_mt = record_mt
-- the lists flapdyn.eig returns ("Eigenvalues {0+1i, 0-1i}")
if core._Eigenvalues then record_mt("Eigenvalues", core._Eigenvalues) end
if core._Eigenvectors then record_mt("Eigenvectors", core._Eigenvectors) end

------------------------------------------------------------------ units
--- Units: SI and radians inside; conversions only at the edges.
local pi = math.pi
function M.rad(deg)
  if type(deg) ~= "number" then
    error(("rad: argument is a %s, expected a number of degrees"):format(type(deg)), 2)
  end
  return deg * pi / 180
end
function M.deg(rad)
  if type(rad) ~= "number" then
    error(("deg: argument is a %s, expected a number of radians"):format(type(rad)), 2)
  end
  return rad * 180 / pi
end
doc(M.rad, "flapdyn.rad", "flapdyn.rad(x)\n  x degrees in radians (flapdyn.rad(180) == math.pi).")
doc(M.deg, "flapdyn.deg", "flapdyn.deg(x)\n  x radians in degrees (flapdyn.deg(math.pi) == 180).")

------------------------------------------------------------------ the C core's docs
doc(core.matrix, "flapdyn.matrix", [[
flapdyn.matrix(rows) | flapdyn.matrix(r, c [, fill]) | flapdyn.matrix(M)
  A dense real matrix from a table of rows ({{1,2},{3,4}}), an r x c matrix
  filled with `fill` (default 0), or a copy of a Matrix.  M[i][j] reads and
  writes elements (1-based); #M is the row count; M:size() returns rows, cols.
  Operators: + - (same size), * (matrix product or by a number), / (by a
  number), unary -, ==.  Errors name the bad row/element.]])
doc(core.eye, "flapdyn.eye", "flapdyn.eye(n)\n  The n x n identity matrix.")
doc(core.zeros, "flapdyn.zeros", "flapdyn.zeros(r [, c])\n  An r x c (default r x r) zero matrix.")
doc(core.complex, "flapdyn.complex", [[
flapdyn.complex(re [, im])
  A complex number with fields .re and .im, methods :abs(), :arg() (radians),
  :conj(), arithmetic with numbers and complex numbers, tostring -14.046+167.172i.]])
doc(core.eig, "flapdyn.eig", [[
flapdyn.eig(M [, values_only]) -> values, vectors
  Eigenvalues (an array of complex numbers) and right eigenvectors
  (vectors[k][i]: component i of the eigenvector of values[k]) of a real
  square matrix, by LAPACK dgeev.  Order: real part ascending, then imaginary
  part descending (a conjugate pair is adjacent, +i first).  Each vector has
  unit 2-norm and its largest-modulus component is real and positive.
  Raises on a non-square, empty or non-finite matrix.]])
doc(core.interrupted, "flapdyn.interrupted",
  "flapdyn.interrupted()\n  true while an interrupt (Ctrl-C) is pending; long Lua loops may poll it.")


local Mx = M.Matrix
doc(Mx.size, "Matrix:size", "M:size() -> rows, cols")
doc(Mx.get, "Matrix:get", "M:get(i, j) -> element (1-based)")
doc(Mx.set, "Matrix:set", "M:set(i, j, x) -> M   (x must be finite)")
doc(Mx.t, "Matrix:t", "M:t() -> the transpose (a new matrix)")
doc(Mx.copy, "Matrix:copy", "M:copy() -> a copy")
doc(Mx.totable, "Matrix:totable", "M:totable() -> a table of rows of numbers")
doc(Mx.row, "Matrix:row", "M:row(i) -> row i as a table of numbers")
doc(Mx.col, "Matrix:col", "M:col(j) -> column j as a table of numbers")
doc(Mx.norm, "Matrix:norm", "M:norm() -> the Frobenius norm")
local C = M.Complex
doc(C.abs, "Complex:abs", "z:abs() -> |z|")
doc(C.arg, "Complex:arg", "z:arg() -> the argument of z in radians, in (-pi, pi]")
doc(C.conj, "Complex:conj", "z:conj() -> the complex conjugate")
-- progress bars (src/bind/lflapdyn_progress.c)
if core.progress then
  local P = core._methods and core._methods.Progress
  M.Progress = P
  doc(core.progress, "flapdyn.progress", [==[
flapdyn.progress(label, total) -> bar
  A progress bar for a Lua loop over total items, drawn on stderr with the
  elapsed time and an estimate of the time left -- only when stderr is a
  terminal, flapdyn.quiet is not set (-q) and the loop lasts over 0.5 s;
  FLAPDYN_PROGRESS=always shows it also in a log (a line every 5 s and at
  the end) and at once on a terminal; =never never.  Methods:
  bar:step([n]), bar:update(done), bar:count(), bar:done() (clears it; also
  run when the bar is collected or closed: local bar <close> = ...).]==])
  doc(core.progress_enabled, "flapdyn.progress_enabled",
    "flapdyn.progress_enabled() -> true when progress bars are drawn (terminal, not quiet)")
  doc(nil, "Progress", "Progress: a progress bar from flapdyn.progress(label, total)")
  if P then
    doc(P.step, "Progress:step", "bar:step([n]) -> bar   (n items more, default 1; capped at total)")
    doc(P.update, "Progress:update", "bar:update(done) -> bar   (done items so far)")
    doc(P.count, "Progress:count", "bar:count() -> done, total")
    doc(P.done, "Progress:done", "bar:done()   (clear the bar; idempotent)")
  end
end

return M
