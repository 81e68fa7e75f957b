-- flapdyn.params: script parameters (flapdyn.params), sharding and per-item seeds.
local base = require "flapdyn.base"
local M = {}
local error = base.error -- usage errors at the user's line
local output = require "flapdyn.output"
local doc = base.doc
local fmtnum, showv = output.fmtnum, base.showv

-- Reserved option names: a parameter may not use them.
local RESERVED = {csv = true, json = true, out = true, o = true, quick = true, shard = true,
  seed = true, q = true, quiet = true, help = true, h = true}

local DEFAULT_SEED = 1
local info = setmetatable({}, {__mode = "k"})   -- info[p] = {spec, names, script, argv}
--- info(p) -> what flapdyn.params knows of p (spec, names, script, argv).
function M._info(p) return info[p] end

local run_id
local Params = {}
Params.__name = "flapdyn.Params"
Params.__index = Params
function Params.__tostring(p)
  local repl = package.loaded["flapdyn.repl"]
  return "Params " .. (repl and repl.format(p, 0, nil, true) or "{...}")
end
M.Params = Params

local function typename(d)
  if d.type == "integer" then
    local r = "integer"
    if d.min and d.max then r = r .. (" in [%s, %s]"):format(fmtnum(d.min), fmtnum(d.max))
    elseif d.min then r = r .. " >= " .. fmtnum(d.min)
    elseif d.max then r = r .. " <= " .. fmtnum(d.max) end
    return r
  elseif d.type == "number" then
    if d.min and d.max then return ("number in [%s, %s]"):format(fmtnum(d.min), fmtnum(d.max))
    elseif d.min then return "number >= " .. fmtnum(d.min)
    elseif d.max then return "number <= " .. fmtnum(d.max) end
    return "number"
  elseif d.type == "string" and d.choices then
    return "one of " .. table.concat(d.choices, ", ")
  elseif d.type == "list" then
    return "list of numbers (a,b,c or first:last:count)"
  end
  return d.type
end

local function show(v)
  if type(v) == "table" then
    local t = {}
    for i = 1, #v do t[i] = fmtnum(v[i]) end
    return table.concat(t, ",")
  elseif type(v) == "number" then return fmtnum(v)
  elseif v == nil then return "(none)" end
  return tostring(v)
end

-- Check a declaration; returns the normalised {default, help, unit, type, min, max, choices}.
local function declare(name, d)
  local where = "flapdyn.params: parameter '" .. tostring(name) .. "'"
  if type(name) ~= "string" or not name:match("^[%a_][%w_]*$") then
    error(("flapdyn.params: parameter name %s is not an identifier"):format(showv(name)), 3)
  end
  if RESERVED[name] then
    error(("%s is reserved for the option --%s (choose another name)"):format(where, name), 3)
  end
  if type(d) ~= "table" then
    error(("%s is a %s, expected {default, help, unit=, type=, min=, max=, choices=}")
      :format(where, type(d)), 3)
  end
  local r = {default = d[1], help = d[2] or "", unit = d.unit, type = d.type,
    min = d.min, max = d.max, choices = d.choices}
  if type(r.help) ~= "string" then error(where .. ": help text (item 2) must be a string", 3) end
  if r.unit ~= nil and type(r.unit) ~= "string" then error(where .. ": unit must be a string", 3) end
  if r.type == nil then
    local t = type(r.default)
    if t == "number" then r.type = "number"
    elseif t == "string" then r.type = "string"
    elseif t == "boolean" then r.type = "boolean"
    elseif t == "table" then r.type = "list"
    else error(where .. ": no default and no type= (number, integer, string, boolean or list)", 3) end
  end
  local okt = {number = true, integer = true, string = true, boolean = true, list = true}
  if not okt[r.type] then
    error(("%s: type is %s, expected number, integer, string, boolean or list")
      :format(where, showv(r.type)), 3)
  end
  for _, k in ipairs {"min", "max"} do
    if r[k] ~= nil and type(r[k]) ~= "number" then error(("%s: %s must be a number"):format(where, k), 3) end
  end
  if r.choices ~= nil then
    if type(r.choices) ~= "table" or #r.choices == 0 then
      error(where .. ": choices must be a non-empty list of strings", 3)
    end
    for i, c in ipairs(r.choices) do
      if type(c) ~= "string" then error(("%s: choices[%d] is not a string"):format(where, i), 3) end
    end
  end
  if r.default ~= nil then
    local dt = type(r.default)
    local want = ({number = "number", integer = "number", string = "string",
      boolean = "boolean", list = "table"})[r.type]
    if dt ~= want or (r.type == "integer" and math.tointeger(r.default) == nil) then
      error(("%s: default %s does not match type %s"):format(where, show(r.default), r.type), 3)
    end
    if r.type == "integer" then r.default = math.tointeger(r.default) end
    if r.type == "list" then
      local copy = {}
      for i, x in ipairs(r.default) do
        if type(x) ~= "number" then error(("%s: default[%d] is not a number"):format(where, i), 3) end
        copy[i] = x
      end
      r.default = copy
    end
  end
  return r
end

-- Convert the text of name=value; returns value or nil, expected-text.
local function convert(d, s)
  local t = d.type
  local v
  if t == "number" or t == "integer" then
    v = tonumber(s)
    -- "1e999" reads as inf, "inf" not at all: both are refused, as nan
    if v == nil or v ~= v then return nil, "expected " .. typename(d) end
    if v == math.huge or v == -math.huge then return nil, "expected a finite " .. typename(d) end
    if t == "integer" then
      v = math.tointeger(v)
      if v == nil then return nil, "expected " .. typename(d) end
    elseif math.type(d.default) == "integer" and math.tointeger(v) then
      v = math.tointeger(v) -- n=1e3 for a default of 100: the count 1000, as the default is
    else
      v = v + 0.0
    end
    if (d.min and v < d.min) or (d.max and v > d.max) then return nil, "expected " .. typename(d) end
  elseif t == "boolean" then
    local b = ({["true"] = true, ["1"] = true, yes = true, on = true,
      ["false"] = false, ["0"] = false, no = false, off = false})[s:lower()]
    if b == nil then return nil, "expected true or false" end
    v = b
  elseif t == "string" then
    v = s
    if d.choices then
      local ok = false
      for _, c in ipairs(d.choices) do if c == s then ok = true end end
      if not ok then return nil, "expected one of " .. table.concat(d.choices, ", ") end
    end
  elseif t == "list" then
    v = {}
    local a, b, n = s:match("^([^:,]+):([^:,]+):([^:,]+)$")
    if a then
      a, b, n = tonumber(a), tonumber(b), math.tointeger(tonumber(n))
      if not (a and b and n and n >= 1 and n <= 10000000 and a == a and b == b
              and math.abs(a) ~= math.huge and math.abs(b) ~= math.huge) then
        return nil, "expected first:last:count with numbers and 1 <= count <= 10000000"
      end
      for i = 1, n do v[i] = n == 1 and a + 0.0 or a + (b - a) * (i - 1) / (n - 1) end
    elseif s ~= "" then
      for item in (s .. ","):gmatch("([^,]*),") do
        local x = tonumber(item)
        if x == nil or x ~= x then return nil, "expected " .. typename(d) end
        if x == math.huge or x == -math.huge then return nil, "expected finite numbers" end
        v[#v + 1] = x
      end
    end
    for _, x in ipairs(v) do
      if (d.min and x < d.min) or (d.max and x > d.max) then
        return nil, ("expected values in [%s, %s]"):format(fmtnum(d.min or -math.huge), fmtnum(d.max or math.huge))
      end
    end
  end
  return v
end

local function help_text(spec_info)
  local script = spec_info.script
  local out = {}
  out[#out + 1] = ("usage: flapdyn %s [name=value ...] [--csv | --json] [-o DIR] [--quick]\n" ..
    "         [--shard i/N] [--seed N] [-q] [--help]"):format(script)
  if spec_info.description then out[#out + 1] = "\n" .. spec_info.description end
  out[#out + 1] = "\nParameters (name=value):"
  if #spec_info.names == 0 then out[#out + 1] = "  (none)" end
  for _, name in ipairs(spec_info.names) do
    local d = spec_info.spec[name]
    local left = ("  %s=%s"):format(name, show(d.default))
    local right = d.help .. (d.unit and (" [" .. d.unit .. "]") or "") .. " (" .. typename(d) .. ")"
    if #left < 26 then out[#out + 1] = left .. (" "):rep(26 - #left) .. right
    else out[#out + 1] = left .. "\n" .. (" "):rep(26) .. right end
  end
  out[#out + 1] = [[

Options:
  --csv        machine-readable CSV (full precision, units in a # comment)
  --json       machine-readable JSON (units in a field)
  -o DIR       write results to DIR/NAME.csv|json and DIR/NAME.manifest.json
  --quick      a faster, coarser run (for tests and previews)
  --shard i/N  run only shard i of N (1 <= i <= N); join with `flapdyn merge`
  --seed N     base random seed (default 1); per-item seeds do not depend on N
  -q           no progress bars or status messages
  --help       this text
See flapdyn(1).]]
  return table.concat(out, "\n") .. "\n"
end

--- parse_params(spec, argv) -> p | nil, message, status (2 usage, 0 help)
local function parse(spec, argv, script)
  if type(spec) ~= "table" then
    error(("flapdyn.params: spec is a %s, expected a table {name = {default, help, ...}}")
      :format(type(spec)), 3)
  end
  local si = {spec = {}, names = {}, script = script, argv = {}, description = nil}
  for k, d in pairs(spec) do
    if k == 1 then
      if type(d) ~= "string" then error("flapdyn.params: spec[1] (the description) must be a string", 3) end
      si.description = d
    else
      si.spec[k] = declare(k, d)
      si.names[#si.names + 1] = k
    end
  end
  table.sort(si.names)
  local p = setmetatable({}, Params)
  for _, name in ipairs(si.names) do
    local dflt = si.spec[name].default
    if type(dflt) == "table" then dflt = {table.unpack(dflt)} end
    p[name] = dflt
  end
  p.csv, p.json, p.quick, p.quiet, p.seed = false, false, false, false, DEFAULT_SEED
  p.out, p.shard = nil, nil
  si.set = {}
  local n = #argv
  for i = 1, n do
    if type(argv[i]) ~= "string" then
      error(("flapdyn.params: argv[%d] is a %s, expected a string"):format(i, type(argv[i])), 3)
    end
    si.argv[i] = argv[i]
  end
  local i = 1
  local function usage(msg) return nil, ("%s: %s\nTry 'flapdyn %s --help'."):format(script, msg, script), 2 end
  while i <= n do
    local a = argv[i]
    local function optarg(opt)
      local v = a:match("^%-%-?[%w]+=(.*)$") or (a:match("^%-o(.+)$") and a:sub(3))
      if v then return v end
      i = i + 1
      return argv[i]
    end
    if a == "--help" or a == "-h" then
      return nil, help_text(si), 0
    elseif a == "--csv" then p.csv = true
    elseif a == "--json" then p.json = true
    elseif a == "--quick" then p.quick = true
    elseif a == "-q" or a == "--quiet" then p.quiet = true
    elseif a == "-o" or a:match("^%-o.") or a == "--out" or a:match("^%-%-out=") then
      local v = optarg()
      if v == nil or v == "" then return usage("option -o needs a directory") end
      if base.badpath(v) then return usage("option -o " .. base.badpath(v)) end
      p.out = v
    elseif a == "--shard" or a:match("^%-%-shard=") then
      local v = optarg()
      local si_, sn = (v or ""):match("^(%d+)/(%d+)$")
      si_, sn = math.tointeger(tonumber(si_)), math.tointeger(tonumber(sn))
      if not si_ or not sn or sn < 1 or sn > M.MAX_SHARDS or si_ < 1 or si_ > sn then
        return usage(("bad --shard %s (expected i/N with 1 <= i <= N <= 1e9, e.g. --shard 2/8)")
          :format(v == nil and "(missing)" or ("'" .. v .. "'")))
      end
      p.shard = {i = si_, n = sn}
    elseif a == "--seed" or a:match("^%-%-seed=") then
      local v = optarg()
      local s = math.tointeger(tonumber(v or ""))
      if s == nil or s < 0 then
        return usage(("bad --seed %s (expected a non-negative integer)")
          :format(v == nil and "(missing)" or ("'" .. v .. "'")))
      end
      p.seed = s
    elseif a:match("^%-") then
      return usage(("unknown option '%s'"):format(a))
    else
      local name, val = a:match("^([^=]+)=(.*)$")
      if not name then
        return usage(("unexpected argument '%s' (expected name=value or an option)"):format(a))
      end
      local d = si.spec[name]
      if not d then
        local best = base.suggest(name, si.names)
        return usage(("unknown parameter '%s'%s (parameters: %s)"):format(name,
          best and (", did you mean '" .. best .. "'?") or "",
          #si.names > 0 and table.concat(si.names, ", ") or "none"))
      end
      local v, expected = convert(d, val)
      if v == nil then
        return usage(("bad value for parameter %s: '%s' (%s%s)"):format(name, val, expected,
          d.unit and (", unit " .. d.unit) or ""))
      end
      p[name] = v
      si.set[name] = true
    end
    i = i + 1
  end
  if p.csv and p.json and not p.out then
    return usage("--csv and --json together need -o DIR (stdout takes one format)")
  end
  info[p] = si
  return p
end

local function script_name()
  local a = rawget(_G, "arg")
  local s = type(a) == "table" and a[0]
  return type(s) == "string" and s or "script"
end

local function global_argv()
  local a = rawget(_G, "arg")
  local t = {}
  if type(a) == "table" then
    for i = 1, #a do t[i] = tostring(a[i]) end
  end
  return t
end

function M.parse_params(spec, argv, script)
  if argv ~= nil and type(argv) ~= "table" then
    error(("flapdyn.parse_params: argv is a %s, expected a table of strings"):format(type(argv)), 2)
  end
  if script ~= nil and type(script) ~= "string" then
    error(("flapdyn.parse_params: script is a %s, expected a string"):format(type(script)), 2)
  end
  return parse(spec, argv or global_argv(), script or script_name())
end

function M.params(spec, argv)
  if argv ~= nil and type(argv) ~= "table" then
    error(("flapdyn.params: argv is a %s, expected a table of strings"):format(type(argv)), 2)
  end
  local p, msg, status = parse(spec, argv or global_argv(), script_name())
  if p then
    if p.quiet then require("flapdyn").quiet = true end
    return p
  end
  if status == 0 then
    io.stdout:write(msg)
    io.stdout:flush()
  else
    io.stderr:write("flapdyn: ", msg, "\n")
    io.stderr:flush()
  end
  os.exit(status, true)
end

-- ------------------------------------------------------------ sharding
--- the most shards of one run (--shard i/N, and what merge accepts)
M.MAX_SHARDS = 1000000000

local function checkp(fname, p)
  if getmetatable(p) ~= Params then
    error(("%s: p is a %s, expected the result of flapdyn.params"):format(fname,
      type(p) == "table" and "plain table" or type(p)), 3)
  end
  if info[p] == nil then
    error(("%s: p was not made by flapdyn.params (a copy?)"):format(fname), 3)
  end
  -- fields a script may have changed by hand
  local sh = p.shard
  if sh ~= nil and not (type(sh) == "table" and math.type(sh.i) == "integer" and
      math.type(sh.n) == "integer" and sh.i >= 1 and sh.i <= sh.n) then
    error(("%s: p.shard is %s, expected nil or {i = , n = } with 1 <= i <= n"):format(fname,
      showv(sh)), 3)
  end
  if p.out ~= nil and (type(p.out) ~= "string" or p.out == "") then
    error(("%s: p.out is %s, expected nil or a directory name"):format(fname, showv(p.out)), 3)
  end
  if math.type(p.seed) ~= "integer" then
    error(("%s: p.seed is %s, expected an integer"):format(fname, showv(p.seed)), 3)
  end
end

function M.shard_range(p, n)
  checkp("flapdyn.shard_range", p)
  local nn = type(n) == "number" and math.tointeger(n)
  if not nn or nn < 0 then
    error(("flapdyn.shard_range: n is %s, expected a non-negative integer (the number of items)")
      :format(showv(n)), 2)
  end
  n = nn
  info[p].shard_range_called = true -- flapdyn.emit refuses --shard without it
  if not p.shard then return 1, n end
  local i, k = p.shard.i, p.shard.n
  -- floor(j n / k) without forming j n (which wraps for n near 2^63):
  -- n = q k + r, so j n / k = j q + j r / k, and j r < k^2 <= 1e18
  local q, r = n // k, n % k
  local function cut(j) return j * q + j * r // k end
  return cut(i - 1) + 1, cut(i)
end

-- splitmix64 finaliser (Steele, Lea, Flood 2014), on Lua's wrapping integers.
local function mix(z)
  z = z + 0x9E3779B97F4A7C15
  z = (z ~ (z >> 30)) * 0xBF58476D1CE4E5B9
  z = (z ~ (z >> 27)) * 0x94D049BB133111EB
  return z ~ (z >> 31)
end

function M.item_seed(p_or_seed, k)
  local seed = p_or_seed
  if getmetatable(p_or_seed) == Params then seed = p_or_seed.seed end
  seed = math.tointeger(seed)
  if seed == nil then
    error(("flapdyn.item_seed: seed is %s, expected the result of flapdyn.params or an integer")
      :format(showv(p_or_seed)), 2)
  end
  local kk = math.tointeger(k)
  if kk == nil then
    error(("flapdyn.item_seed: k is %s, expected an integer item index"):format(showv(k)), 2)
  end
  local z = mix(mix(seed) + kk) >> 11   -- 53 bits: exact as a double too
  if z == 0 then z = 1 end
  return z
end


doc(M.params, "flapdyn.params", [==[
flapdyn.params(spec [, argv]) -> p
  Declare a script's parameters and parse its arguments (the global `arg`,
  or argv).  spec = {"description", name = {default, "help", unit = "m/s",
  type = "number"|"integer"|"string"|"boolean"|"list", min =, max =,
  choices = {...}}, ...}; the type defaults to that of the default value
  (a table of numbers is a list: a,b,c or first:last:count).
  Arguments: name=value overrides, --csv, --json, -o DIR, --quick,
  --shard i/N, --seed N (default 1), -q, --help.  Returns p with p[name],
  p.csv, p.json, p.out (DIR or nil), p.quick, p.quiet, p.seed and p.shard
  ({i=, n=} or nil).  --help prints the parameters and exits 0; an unknown
  name or bad value prints an error naming it on stderr and exits 2.
  -q also sets flapdyn.quiet.  Errors in spec itself are Lua errors.]==])
doc(nil, "Params", [==[
Params: the parameters of a script, from flapdyn.params(spec)
  p[name] for each declared parameter; p.csv, p.json, p.out, p.quick,
  p.quiet, p.seed, p.shard ({i=, n=} or nil).  Pass p to flapdyn.emit,
  flapdyn.shard_range and flapdyn.item_seed.]==])
doc(M.parse_params, "flapdyn.parse_params", [==[
flapdyn.parse_params(spec [, argv [, script]]) -> p | nil, message, status
  As flapdyn.params but never exits: on --help returns nil, the help text, 0;
  on a usage error nil, the message, 2.]==])
doc(M.shard_range, "flapdyn.shard_range", [==[
flapdyn.shard_range(p, n) -> first, last
  The items first..last (1-based, inclusive, possibly empty) that this run
  computes out of n: all of them without --shard, else contiguous block i of
  N (first = (i-1)*n//N + 1, last = i*n//N), so shards joined in order give
  the unsharded sequence.]==])
doc(M.item_seed, "flapdyn.item_seed", [==[
flapdyn.item_seed(p_or_seed, k) -> integer
  A random seed for item k, from p.seed (or an integer) and k only (so the
  same in every sharding): splitmix64, 53 bits, never 0.  Use as
  math.randomseed(flapdyn.item_seed(p, k)).]==])

M._checkp = checkp

return M
