-- tests/fuzz/fuzz.lua [ITER [SEED [CORPUS_DIR]]]: a deterministic fuzzer over
-- the whole public Lua API of flapdyn.
--
-- Pass = every call returns or raises a Lua error; a crash (segfault, ASan or
-- UBSan report, abort) kills the process, so `make fuzz` fails.  Run it from a
-- scratch directory (the Makefile does): calls that write files get random
-- names.
--
--  1. Replays tests/fuzz/corpus/*.lua (inputs that once crashed flapdyn).
--  2. Discovers targets: every function reachable from the flapdyn table
--     (sub-tables too), every method of every class (tables with __name or
--     used as __index, method tables of C types) and the metamethods of every
--     object met on the way; objects returned by any call join a pool of
--     samples, so new modules' classes are found without being named here.
--  3. Calls random targets ITER times with adversarial arguments: wrong types,
--     nil, NaN, +-inf, huge/negative/zero sizes, empty/deep/cyclic tables,
--     tables with wrong-typed option fields, strings from the API's own
--     vocabulary (option and preset names), objects of the wrong class,
--     "closed" objects (__gc/__close already run), broken copies of objects,
--     callbacks that raise, return garbage, collect garbage, mutate objects
--     or call back into flapdyn.  Successful argument lists are kept and
--     mutated one argument or field at a time, to reach deeper code.
--
-- Environment: FUZZ_LOG=1 prints every call to stderr before making it (the
-- last line before a crash is the culprit); FUZZ_VERBOSE=1 prints per-target
-- statistics and the raw-Lua-error findings in full; FUZZ_ONLY=PATTERN (a Lua
-- pattern) calls only the targets whose names match, e.g. FUZZ_ONLY=Insect
-- to focus on one module (seeding and callbacks still see everything).
local ITER = tonumber(arg and arg[1]) or 10000
local SEED = tonumber(arg and arg[2]) or 12345
local script_dir = (arg and arg[0] or ""):match("^(.*)/[^/]*$") or "."
local CORPUS = arg and arg[3] or (script_dir .. "/corpus")
local LOG = os.getenv("FUZZ_LOG") == "1"
local VERBOSE = os.getenv("FUZZ_VERBOSE") == "1"

local flapdyn = assert(_G.flapdyn or require "flapdyn", "flapdyn library not loaded")
local stderr = io.stderr

------------------------------------------------------------------ PRNG
-- xorshift64* on Lua 5.4 integers (wrapping arithmetic), seeded from argv.
local state = (SEED * 0x9E3779B97F4A7C15) ~ 0x2545F4914F6CDD1D
if state == 0 then state = 1 end
local function rnd64()
  state = state ~ (state >> 12)
  state = state ~ (state << 25)
  state = state ~ (state >> 27)
  return state * 0x2545F4914F6CDD1D
end
local function rint(n) -- 1..n
  return (rnd64() >> 1) % n + 1
end
local function rfloat() return ((rnd64() >> 11) + 0.0) / 9007199254740992.0 end
local function chance(p) return rfloat() < p end
local function pick(t) return t[rint(#t)] end

------------------------------------------------------------------ sandbox
-- Nothing the fuzzer calls may exit, spawn programs, block on stdin or flood
-- the terminal; file writes go to the scratch directory (cwd).
local real = {
  print = print, write = io.write, exit = os.exit, execute = os.execute,
  popen = io.popen, read = io.read, input = io.input, output = io.output,
  stdout = io.stdout, stdin = io.stdin, stderr = io.stderr, arg = _G.arg, remove = os.remove, rename = os.rename,
  open = io.open, lines = io.lines, clock = os.clock, sethook = debug.sethook,
  collect = collectgarbage, gethook = debug.gethook, tmpname = os.tmpname,
}
-- Every file the calls create (io.open for writing a name that did not
-- exist, os.tmpname) is recorded and removed at the end: the sandbox cleans
-- up after itself wherever it is run.
local created, ncreated = {}, 0
local function note_created(n)
  if type(n) == "string" and not created[n] then created[n] = true; ncreated = ncreated + 1 end
end
local devnull = assert(real.open("/dev/null", "w"))
local function sandbox_on()
  _G.print = function() end
  io.write = function(...) return io.stdout end
  io.output(devnull)
  io.stdout = devnull
  io.stderr = devnull
  _G.arg = {[0] = "fuzz"} -- flapdyn.params() must not see the fuzzer's argv
  io.read = function() return nil end
  io.lines = function(f, ...)
    if f == nil then return function() return nil end end
    return real.lines(f, ...)
  end
  io.input = function(f) if f == nil then return real.stdin end error("fuzz: io.input disabled", 2) end
  os.exit = function() error("fuzz: os.exit called", 2) end
  os.execute = function(c) if c == nil then return false end return nil, "exit", 127 end
  io.popen = function() return nil, "fuzz: io.popen disabled" end
  os.remove = function(n)
    if type(n) == "string" and n:find("/", 1, true) and not n:match("^/tmp/") then
      return nil, "fuzz: remove outside cwd"
    end
    return real.remove(n)
  end
  os.rename = function(a, b)
    local function outside(x) return type(x) == "string" and x:find("/", 1, true) and not x:match("^/tmp/") end
    if outside(a) or outside(b) then
      return nil, "fuzz: rename outside cwd"
    end
    return real.rename(a, b)
  end
  io.open = function(n, mode)
    local writes = type(mode) == "string" and mode:find("[wa+]") and type(n) == "string"
    if writes and n:find("/", 1, true) and not n:match("^/tmp/") and n ~= "/dev/null" then
      return nil, "fuzz: write outside cwd"
    end
    if writes and n ~= "/dev/null" and not n:find("\0", 1, true) then
      local old = real.open(n, "rb")
      if old then old:close() else note_created(n) end
    end
    return real.open(n, mode)
  end
  os.tmpname = function()
    local n = real.tmpname()
    note_created(n)
    return n
  end
  collectgarbage = function(opt, ...)
    if opt == "stop" or opt == "generational" or opt == "incremental" then return 0 end
    return real.collect(opt, ...)
  end
  debug.sethook = function() end -- keep the fuzzer's budget hook
end
local function sandbox_off()
  _G.print, io.write, os.exit, os.execute = real.print, real.write, real.exit, real.execute
  io.popen, io.read, io.stdout, io.input = real.popen, real.read, real.stdout, real.input
  io.stderr, _G.arg = real.stderr, real.arg
  os.remove, os.rename, io.open, io.lines = real.remove, real.rename, real.open, real.lines
  os.tmpname = real.tmpname
  collectgarbage, debug.sethook = real.collect, real.sethook
  io.output(real.stdout)
end
local function say(...) real.write(...) end

-- Functions that must not be called at all (they would legitimately block,
-- or run the whole REPL).  Names as discovered ("flapdyn.x", "Class:m").
local EXCLUDE = {
  ["flapdyn.repl.run"] = "runs a REPL on stdin",
  ["flapdyn.repl.loop"] = "runs a REPL on stdin",
}
-- Targets (found by name pattern) whose size-like arguments are capped so a
-- legitimate call cannot take long; see `cap` in gen_number.
local ITERATION_BUDGET = 20000000 -- Lua VM instructions per top-level call
-- CPU seconds a single target may use in one run; a target past it is no
-- longer picked (legitimately expensive calls, e.g. a wingbeat-resolved
-- Floquet analysis, would otherwise eat the run).  Listed in the report.
local TARGET_CPU = tonumber(os.getenv("FUZZ_TARGET_CPU")) or 1.5

------------------------------------------------------------------ discovery
local targets, target_by_name = {}, {}
local classes, class_list = {}, {} -- key: method table -> {name=, methods=}
local vocabulary, vocab_seen = {}, {}
local pool, pool_max = {}, 64 -- sample objects
local pool_seen = setmetatable({}, {__mode = "k"})

local function add_word(s)
  if type(s) == "string" and #s > 0 and #s <= 40 and not vocab_seen[s] then
    vocab_seen[s] = true
    vocabulary[#vocabulary + 1] = s
  end
end

local function add_target(name, fn, class)
  if type(fn) ~= "function" or target_by_name[name] or EXCLUDE[name] then return end
  local t = {name = name, fn = fn, class = class, calls = 0, ok = 0, errs = 0,
             raw = 0, raw_example = nil, good = {}, budget = 0, slow = 0, maxt = 0}
  targets[#targets + 1] = t
  target_by_name[name] = t
end

local function sorted_keys(t)
  local ks = {}
  for k in next, t do if type(k) == "string" then ks[#ks + 1] = k end end
  table.sort(ks)
  return ks
end

local add_class
local function walk(tbl, prefix, depth, seen)
  if seen[tbl] or depth > 3 then return end
  seen[tbl] = true
  for _, k in ipairs(sorted_keys(tbl)) do
    add_word(k)
    local v = rawget(tbl, k)
    local name = prefix .. "." .. k
    if type(v) == "function" then
      if not k:match("^__") then add_target(name, v) end
    elseif type(v) == "table" and not k:match("^_") then
      if rawget(v, "__name") or rawget(v, "__index") == v then
        add_class(v, tostring(rawget(v, "__name") or name))
      else
        walk(v, name, depth + 1, seen)
      end
    elseif type(v) == "string" then
      add_word(v)
    end
  end
  -- array part: preset lists, option lists
  for i = 1, math.min(#tbl, 50) do
    local v = rawget(tbl, i)
    if type(v) == "string" then add_word(v) end
  end
end

-- A class: a method table (and maybe metatable).  Methods become targets
-- "Short:method" called with a sample of the class as self.
add_class = function(mt, name)
  if type(mt) ~= "table" or classes[mt] then return classes[mt] end
  local short = tostring(name):gsub("^flapdyn%.", "")
  local c = {name = short, mt = mt, samples = {}}
  classes[mt] = c
  class_list[#class_list + 1] = c
  local seen = {}
  local function scan(t)
    if type(t) ~= "table" or seen[t] then return end
    seen[t] = true
    for _, k in ipairs(sorted_keys(t)) do
      local v = rawget(t, k)
      add_word(k)
      if type(v) == "function" then
        if k:match("^__") then
          if k ~= "__gc" and k ~= "__close" then add_target(short .. ":" .. k, v, c) end
        else
          add_target(short .. ":" .. k, v, c)
        end
      end
    end
    local m = rawget(t, "methods")
    if type(m) == "table" then scan(m) end
    local idx = rawget(t, "__index")
    if type(idx) == "table" then scan(idx) end
    local parent = getmetatable(t)
    if type(parent) == "table" then
      local pidx = rawget(parent, "__index")
      if type(pidx) == "table" then scan(pidx) end
    end
  end
  scan(mt)
  return c
end

-- The class of a value (its metatable's entry), registering new ones.
local foreign_mt = setmetatable({}, {__mode = "k"}) -- the fuzzer's own
local function class_of(v)
  local mt = getmetatable(v)
  if type(mt) ~= "table" then return nil end
  if classes[mt] then return classes[mt] end
  if foreign_mt[mt] or rawget(mt, "__name") == "FILE*" then return nil end
  local idx = rawget(mt, "__index")
  if type(idx) == "table" and classes[idx] then
    -- the metatable is another face of a known class: scan metamethods too
    local c = classes[idx]
    classes[mt] = c
    for _, k in ipairs(sorted_keys(mt)) do
      local f = rawget(mt, k)
      if type(f) == "function" and k:match("^__") and k ~= "__gc" and k ~= "__close" then
        add_target(c.name .. ":" .. k, f, c)
      end
    end
    return c
  end
  local name = rawget(mt, "__name") or (type(idx) == "table" and rawget(idx, "__name"))
    or ("anon" .. (#class_list + 1))
  return add_class(mt, name)
end

local function add_sample(v, depth)
  depth = depth or 0
  local tv = type(v)
  if (tv ~= "table" and tv ~= "userdata") or pool_seen[v] then return end
  local c = class_of(v)
  if c == nil then
    -- plain tables returned by calls may carry objects (results, lists)
    if tv == "table" and depth < 2 then
      local n = 0
      for _, x in next, v do
        n = n + 1
        if n > 20 then break end
        add_sample(x, depth + 1)
      end
    end
    return
  end
  pool_seen[v] = true
  if #c.samples < 8 then c.samples[#c.samples + 1] = v
  else c.samples[rint(8)] = v end
  if #pool < pool_max then pool[#pool + 1] = v else pool[rint(pool_max)] = v end
  if tv == "table" and depth < 2 then
    for _, k in ipairs(sorted_keys(v)) do add_word(k); add_sample(rawget(v, k), depth + 1) end
  end
end

local function discover()
  walk(flapdyn, "flapdyn", 0, {})
  -- method tables of the C types (flapdyn.Matrix is a plain method table)
  for _, k in ipairs(sorted_keys(flapdyn)) do
    local v = rawget(flapdyn, k)
    if type(v) == "table" and k:match("^%u") and not classes[v] then add_class(v, "flapdyn." .. k) end
  end
  -- vocabulary from the documentation: option names, presets
  for name, e in pairs(flapdyn._docs_by_name or {}) do
    add_word(name:match("[%w_]+$"))
    if type(e) == "table" and type(e.text) == "string" then
      for w in e.text:gmatch("[%a_][%w_]*") do if #w > 1 and #vocabulary < 3000 then add_word(w) end end
      for w in e.text:gmatch("\"([^\"\n]+)\"") do add_word(w) end
    end
  end
  table.sort(vocabulary) -- determinism (pairs order is not)
  table.sort(targets, function(a, b) return a.name < b.name end)
end

------------------------------------------------------------------ values
local NAN, INF = 0 / 0, math.huge
local NUMBERS = {0, 1, -1, 2, 3, 6, 8, 0.5, -0.5, 1e-300, -1e-300, 1e300, -1e300, NAN, INF, -INF,
  -0.0, 2 ^ 31, -2 ^ 31, 2 ^ 53, 2 ^ 63, 1e9, 1e6, 100, 1000, 0.001, 1e-12, 4096, 4097, 2049,
  math.pi, 2 * math.pi, 360, 180, 90, 0.1, 10}
local INTEGERS = {0, 1, -1, 2, 3, 4, 6, 8, 12, 100, 1000, 2049, 4097, 1 << 20, (1 << 20) + 1,
  (1 << 31) - 1, 1 << 31, 1 << 32, 1 << 53, math.maxinteger, math.mininteger, -1000}
local STRINGS = {"", " ", "x", "paper", "fruitfly", "drosophila", "default", "nan", "inf", "-1",
  "1e999", "0x10", "deg", "rad", "csv", "json", "svg", "png", "rk45", "rk4", "msadams", "bsimp",
  "fuzz_out.csv", "fuzz_out.json", "fuzz_plot.svg", "fuzz_dir/x.csv", "..", "/", "%s%s%s%n",
  "\0\1\2", "\255\254", ("x"):rep(300), "%", "\n", "p", "q", "r", "phi", "theta", "psi", "u", "w", "v",
  "dPhi", "dTheta", "barPhi", "values", "all"}

local gen -- forward

local function gen_number()
  local r = rint(10)
  if r <= 5 then return pick(NUMBERS) end
  if r <= 7 then return pick(INTEGERS) end
  if r == 8 then return (rfloat() - 0.5) * 20 end
  if r == 9 then return rint(12) - 3 end
  return (rfloat() - 0.5) * 10 ^ (rint(40) - 20)
end

local function gen_string()
  local r = rint(10)
  if r <= 4 and #vocabulary > 0 then return pick(vocabulary) end
  if r <= 7 then return pick(STRINGS) end
  local n = rint(r == 10 and 2000 or 12) - 1
  local b = {}
  for i = 1, n do b[i] = string.char(rint(256) - 1) end
  return table.concat(b)
end

local function gen_matrixlike(depth)
  local r, c = rint(9) - 1, rint(9) - 1
  if chance(0.3) then r, c = pick {3, 6, 8}, pick {1, 3, 6, 8} end
  local t = {}
  for i = 1, r do
    local row = {}
    local ci = chance(0.05) and rint(9) - 1 or c -- ragged
    for j = 1, ci do
      if chance(0.03) then row[j] = gen(depth + 1) else row[j] = (rfloat() - 0.5) * 4 end
      if chance(0.01) then row[j] = pick {NAN, INF, -INF} end
    end
    t[i] = row
  end
  return t
end

local function gen_vector()
  local n = rint(10) - 1
  if chance(0.3) then n = pick {3, 6, 8} end
  local t = {}
  for i = 1, n do t[i] = chance(0.03) and gen_number() or (rfloat() - 0.5) * 2 end
  return t
end

local function deep_table(n)
  local t = {}
  local cur = t
  for _ = 1, n do
    local nx = {}
    cur[1] = nx
    cur.x = nx
    cur = nx
  end
  return t
end

local function nasty_mt(mt) foreign_mt[mt] = true; return mt end
local function nasty_table()
  local r = rint(7)
  if r == 1 then -- cyclic
    local t = {1, 2, 3}
    t[4] = t
    t.self = t
    return t
  elseif r == 2 then -- __index that raises
    return setmetatable({}, nasty_mt {__index = function(_, k) error("fuzz: __index raised for " .. tostring(k)) end})
  elseif r == 3 then -- __len lies
    return setmetatable({1, 2}, nasty_mt {__len = function() return pick {1 << 40, -5, 0, 2.5, 1e308} end})
  elseif r == 4 then -- proxy returning numbers for every key
    return setmetatable({}, nasty_mt {__index = function(_, k) return type(k) == "number" and 1.0 or nil end,
                             __len = function() return 3 end})
  elseif r == 5 then -- __pairs / __tostring raising
    return setmetatable({a = 1}, nasty_mt {__pairs = function() error("fuzz: __pairs raised") end,
                                  __tostring = function() error("fuzz: __tostring raised") end})
  elseif r == 6 then -- __newindex that raises (read-only table)
    return setmetatable({}, nasty_mt {__newindex = function() error("fuzz: read-only") end})
  else -- a table with a metatable from a flapdyn class but no fields
    local c = #class_list > 0 and pick(class_list) or nil
    if c and type(c.mt) == "table" then
      local ok, t = pcall(setmetatable, {}, c.mt)
      if ok then return t end
    end
    return {}
  end
end

-- An option-like table: keys from the vocabulary, values of any kind.
local function option_table(depth)
  local t = {}
  for _ = 1, rint(6) do
    local k = #vocabulary > 0 and pick(vocabulary) or "x"
    t[k] = gen(depth + 1)
  end
  return t
end

local callback_depth = 0
local call_target -- forward

local function gen_callback(depth)
  local r = rint(9)
  if r == 1 then return function() error("fuzz: callback raised") end end
  if r == 2 then return function() error({"fuzz: non-string error"}) end end
  if r == 3 then return function() return gen(depth + 1), gen(depth + 1) end end
  if r == 4 then return function() collectgarbage("collect"); return 0 end end
  if r == 5 then -- re-entrant: call a random target from inside the callback
    return function(...)
      if callback_depth < 2 and #targets > 0 then
        callback_depth = callback_depth + 1
        pcall(call_target, pick(targets), true)
        callback_depth = callback_depth - 1
      end
      return ...
    end
  end
  if r == 6 then -- mutate a sample object, then collect
    return function(...)
      local o = #pool > 0 and pick(pool) or nil
      if type(o) == "table" then
        local ks = sorted_keys(o)
        if #ks > 0 then pcall(rawset, o, pick(ks), gen(depth + 1)) end
      end
      collectgarbage("collect")
      return ...
    end
  end
  if r == 7 then return function() return NAN end end
  if r == 8 then return function() return coroutine.yield(1) end end
  return function(...) return ... end
end

local function broken_copy(o)
  -- same metatable, fields shuffled or replaced by garbage
  if type(o) ~= "table" then return o end
  local t = {}
  for _, k in ipairs(sorted_keys(o)) do t[k] = rawget(o, k) end
  for i = 1, math.min(rawlen(o), 20) do t[i] = rawget(o, i) end
  local ks = sorted_keys(t)
  if #ks > 0 then
    for _ = 1, rint(3) do
      local k = pick(ks)
      if chance(0.4) then t[k] = nil else t[k] = gen(2) end
    end
  end
  local mt = getmetatable(o)
  if type(mt) == "table" then pcall(setmetatable, t, mt) end
  return t
end

local closed_file
local function closed_object()
  -- an object whose finaliser already ran (userdata with __gc/__close)
  for _ = 1, 4 do
    local o = #pool > 0 and pick(pool) or nil
    local mt = o ~= nil and getmetatable(o) or nil
    if type(o) == "userdata" and type(mt) == "table" then
      local fin = rawget(mt, "__close") or rawget(mt, "__gc")
      if type(fin) == "function" then
        pcall(fin, o)
        pcall(fin, o) -- finalisers must be idempotent
        return o
      end
    end
  end
  if closed_file == nil then closed_file = real.open("/dev/null"); closed_file:close() end
  return closed_file
end

local function gen_object()
  if #pool == 0 then return {} end
  local r = rint(10)
  if r <= 6 then return pick(pool) end
  if r <= 8 then return broken_copy(pick(pool)) end
  if r == 9 then return closed_object() end
  local o = pick(pool) -- a row view, a field of an object
  if type(o) == "userdata" then
    local ok, v = pcall(function() return o[1] end)
    if ok and v ~= nil then return v end
  elseif type(o) == "table" then
    local ks = sorted_keys(o)
    if #ks > 0 then return rawget(o, pick(ks)) end
  end
  return o
end

gen = function(depth)
  depth = depth or 0
  if depth > 4 then return pick {0, 1, "x", NAN} end
  local r = rint(100)
  if r <= 8 then return nil end
  if r <= 10 then return chance(0.5) end
  if r <= 30 then return gen_number() end
  if r <= 42 then return gen_string() end
  if r <= 62 then return gen_object() end
  if r <= 70 then return gen_matrixlike(depth) end
  if r <= 75 then return gen_vector() end
  if r <= 83 then return option_table(depth) end
  if r <= 86 then return {} end
  if r <= 88 then return deep_table(pick {10, 200, 1000}) end
  if r <= 92 then return nasty_table() end
  if r <= 97 then return gen_callback(depth) end
  if r == 98 then return coroutine.create(function() end) end
  if r == 99 then return pick(targets).fn end
  return devnull -- a userdata of the wrong type
end

-- Mutate a successful argument list: replace one argument, or one field of a
-- table argument, or drop/append an argument.
local function mutate(args)
  local a = table.pack(table.unpack(args, 1, args.n))
  local r = rint(10)
  if a.n == 0 or r == 1 then
    a.n = a.n + 1
    a[a.n] = gen(1)
  elseif r == 2 then
    a[a.n] = nil
    a.n = a.n - 1
  else
    local i = rint(a.n)
    local v = a[i]
    if type(v) == "table" and getmetatable(v) == nil and r <= 7 then
      local t = {}
      for k, x in next, v do t[k] = x end
      local ks = sorted_keys(t)
      if chance(0.15) and #vocabulary > 0 then -- an extra, possibly unknown, option
        t[pick(vocabulary)] = gen(2)
      elseif #ks > 0 and chance(0.7) then
        t[pick(ks)] = gen(2)
      elseif #t > 0 then
        t[rint(#t)] = gen(2)
      else
        t[#vocabulary > 0 and pick(vocabulary) or "x"] = gen(2)
      end
      a[i] = t
    else
      a[i] = gen(1)
    end
  end
  return a
end

------------------------------------------------------------------ calling
local function describe(v, depth)
  depth = depth or 0
  local tv = type(v)
  if tv == "string" then
    local s = v:sub(1, 40):gsub("[^%w%p ]", function(c) return ("\\%d"):format(c:byte()) end)
    return ("%q"):format(s) .. (#v > 40 and ("..(" .. #v .. ")") or "")
  end
  if tv == "number" then
    if v ~= v then return "0/0" end
    if v == INF then return "math.huge" elseif v == -INF then return "-math.huge" end
    return math.type(v) == "integer" and tostring(v) or ("%.17g"):format(v)
  end
  if tv ~= "table" then
    local c = (tv == "userdata") and classes[getmetatable(v) or false] or nil
    return c and ("<" .. c.name .. ">") or ("<" .. tv .. ">")
  end
  local c = classes[getmetatable(v) or false]
  if c then return "<" .. c.name .. ">" end
  if depth > 1 then return "{...}" end
  local parts, n = {}, 0
  for k, x in next, v do
    n = n + 1
    if n > 6 then parts[#parts + 1] = "..."; break end
    parts[#parts + 1] = (type(k) == "string" and k .. "=" or "") .. describe(x, depth + 1)
  end
  return "{" .. table.concat(parts, ", ") .. "}"
end

local function describe_call(t, args)
  local a = {}
  for i = 1, args.n do a[i] = describe(args[i]) end
  return t.name .. "(" .. table.concat(a, ", ") .. ")"
end

-- Lua-internal error messages that mean an argument was not validated.
local RAW = {"attempt to index a", "attempt to call a", "attempt to perform arithmetic",
  "attempt to compare", "attempt to concatenate", "bad argument #%d+ to '%?'",
  "table index is nil", "table index is NaN", "attempt to get length", "number has no integer representation"}
local function is_raw(msg)
  if type(msg) ~= "string" then return true end
  if msg:find("fuzz:", 1, true) then return false end
  for _, p in ipairs(RAW) do if msg:find(p) then return true end end
  return false
end

local budget_hook = function() error("fuzz: instruction budget exceeded", 0) end
local stats = {calls = 0, ok = 0, errs = 0, budget = 0, nonstring = 0}

local function make_args(t)
  if #t.good > 0 and chance(0.5) then return mutate(pick(t.good)) end
  local a = {n = rint(5) - 1}
  if t.class then
    a.n = math.max(a.n, 1)
    if #t.class.samples > 0 and chance(0.8) then a[1] = pick(t.class.samples) else a[1] = gen(0) end
    for i = 2, a.n do a[i] = gen(0) end
  else
    for i = 1, a.n do a[i] = gen(0) end
  end
  return a
end

call_target = function(t, nested)
  if (t.cpu or 0) > TARGET_CPU then t.throttled = true; return end
  local args = make_args(t)
  if LOG and not nested then stderr:write(("[%d] %s\n"):format(stats.calls + 1, describe_call(t, args))) end
  t.calls = t.calls + 1
  stats.calls = stats.calls + 1
  local t0, kb0 = real.clock(), real.collect("count")
  local res = table.pack(pcall(t.fn, table.unpack(args, 1, args.n)))
  local dt = real.clock() - t0
  t.cpu = (t.cpu or 0) + dt
  local big = real.collect("count") - kb0 > 8192 -- > 8 MiB: keep nothing, collect
  if big then
    t.big = (t.big or 0) + 1
    res = {n = 1, res[1], res[1] and nil or res[2]}
    real.collect("collect")
  end
  if dt > t.maxt then t.maxt = dt end
  if dt > 1.0 then t.slow = t.slow + 1; t.slow_example = t.slow_example or describe_call(t, args) end
  if res[1] then
    stats.ok = stats.ok + 1
    t.ok = t.ok + 1
    if big then -- a huge legitimate result: do not mutate from it
    elseif #t.good < 8 then t.good[#t.good + 1] = args elseif chance(0.05) then t.good[rint(8)] = args end
    for i = 2, math.min(res.n, 4) do add_sample(res[i]) end
  else
    local msg = res[2]
    stats.errs = stats.errs + 1
    t.errs = t.errs + 1
    if type(msg) == "string" and msg:find("fuzz: instruction budget", 1, true) then
      stats.budget = stats.budget + 1
      t.budget = t.budget + 1
      t.budget_example = t.budget_example or describe_call(t, args)
    elseif type(msg) ~= "string" and not (type(msg) == "table" and msg[1] == "fuzz: non-string error") then
      stats.nonstring = stats.nonstring + 1
    end
    -- a raw Lua error with a proper self is a missing argument check
    local self_ok = not t.class or classes[getmetatable(args[1]) or false] == t.class
    if self_ok and is_raw(msg) and not (type(msg) == "table") then
      t.raw = t.raw + 1
      if not t.raw_example then
        t.raw_example = describe_call(t, args) .. "\n      -> " .. tostring(msg):sub(1, 200)
      end
    end
  end
end

------------------------------------------------------------------ corpus
local function list_corpus()
  local files = {}
  local p = real.popen('ls "' .. CORPUS .. '"/*.lua 2>/dev/null')
  if p then
    for f in p:lines() do files[#files + 1] = f end
    p:close()
  end
  table.sort(files)
  return files
end

local function replay_corpus()
  local files, failed = list_corpus(), 0
  for _, f in ipairs(files) do
    local chunk, err = loadfile(f)
    local ok, e = chunk ~= nil, err
    if chunk then
      sandbox_on()
      ok, e = pcall(chunk, flapdyn, real)
      sandbox_off()
    end
    if not ok then
      failed = failed + 1
      stderr:write(("fuzz: corpus %s failed: %s\n"):format(f, tostring(e)))
    end
  end
  return #files, failed
end

------------------------------------------------------------------ seeding
-- Build sample objects with the constructors that exist (each guarded) and
-- with generic plausible argument lists on every discovered function.
local function seed_objects()
  local A6 = {
    {-1, 0, 0, 0, 0, 0}, {0, -2, 0, 0, 0, 0}, {0, 0, -3, 0, 0, 0},
    {1, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0}}
  local tries = {
    function() return flapdyn.matrix {{1, 2}, {3, 4}} end,
    function() return flapdyn.matrix(3, 1, 0.5) end,
    function() return flapdyn.eye(6) end,
    function() return flapdyn.zeros(8) end,
    function() return flapdyn.complex(-1, 2) end,
    function() return flapdyn.ss {A = A6, B = flapdyn.matrix(6, 3, 0.1)} end,
    function() return flapdyn.ss {A = flapdyn.eye(8) * -1} end,
    function() return flapdyn.modes(A6) end,
    function() return flapdyn.insect("paper") end,
    function() return flapdyn.insect() end,
    function() return flapdyn.insect "paper":hover_model() end,
    function() return flapdyn.insect "paper":attitude_model() end,
    function() return flapdyn.insect "paper":linearize() end,
    function() return flapdyn.attitude_model() end,
    function() return flapdyn.hover_model() end,
    function() return flapdyn.paper_model() end,
    function() return flapdyn.paper_gains {k1 = 0.1, k3 = 0.2} end,
  }
  for _, f in ipairs(tries) do
    local ok, a, b = pcall(f)
    if ok then add_sample(a); add_sample(b) end
  end
  -- known-good argument lists, so mutation starts from calls that work
  -- (a name that does not exist, or a list that fails, is skipped)
  local M = function() return flapdyn.matrix {{1, 2, 3}, {4, 5, 6}, {7, 8, 10}} end
  local sys = function() return flapdyn.ss {A = A6, B = flapdyn.matrix(6, 3, 0.1)} end
  local good = {
    {"flapdyn.ss", function() return {A = A6, B = flapdyn.matrix(6, 3, 0.1),
      states = {"p", "q", "r", "phi", "theta", "psi"}, inputs = {"dPhi", "dTheta", "barPhi"}} end},
    {"flapdyn.modes", function() return A6, {threshold = 0.2} end},
    {"flapdyn.eig", function() return A6 end},
    {"flapdyn.matrix", function() return 3, 4, 1.5 end},
    {"flapdyn.paper_gains", function() return {k1 = 1, k2 = 2, k6 = -1} end},
    {"Matrix:get", function() return M(), 2, 3 end},
    {"Matrix:set", function() return M(), 2, 3, 1.5 end},
    {"Matrix:row", function() return M(), 2 end},
    {"Matrix:col", function() return M(), 3 end},
    {"StateSpace:feedback", function() return sys(), flapdyn.matrix(3, 6, 0.01) end},
    {"StateSpace:feedback", function() return sys(), {k1 = 0.1, k4 = 0.2} end},
    {"StateSpace:modes", function() return sys(), {threshold = 0.3} end},
    {"StateSpace:sweep", function() return sys(), {gains = {k2 = {-1, 0, 5}}} end},
    {"StateSpace:sweep", function() return sys(), {gains = {k1 = {-1, 0, 3}, k4 = {values = {0, 1}}}} end},
    {"StateSpace:transitions", function() return sys(), {gain = "k4", from = -1, to = 0, n = 20} end},
    {"StateSpace:place", function() return sys(), {-1, -2, -3, -4, -5, -6} end},
    {"StateSpace:lqr", function() return sys(), {} end},
    {"StateSpace:lsim", function() return sys(), function(t) return {0, 0, 0} end, {0, 0.1, 0.2} end},
    {"StateSpace:initial", function() return sys(), {1, 0, 0, 0, 0, 0}, 0.5 end},
    {"StateSpace:step", function() return sys() end},
    {"StateSpace:delay_roots", function() return sys(), flapdyn.matrix(3, 6, -0.01), 0.01 end},
    {"StateSpace:delay_margin", function() return sys(), flapdyn.matrix(3, 6, -0.01) end},
    {"StateSpace:freqresp", function() return sys(), {0.1, 1, 10} end},
    {"StateSpace:bode", function() return sys(), {w = {1, 10}, input = 2, output = 3} end},
    {"StateSpace:nyquist", function() return sys(), {w = {1, 10}} end},
    {"StateSpace:sigma", function() return sys(), {w = {1, 10}} end},
    {"StateSpace:margin", function() return sys(), {input = 1, output = 1, tau = 0.01, n = 50} end},
    {"StateSpace:zpk", function() return sys(), 1, 1 end},
    {"StateSpace:tf", function() return sys(), 2, 3 end},
    {"StateSpace:minreal", function() return sys(), {tol = 1e-6} end},
    {"flapdyn.ode", function() return function(t, x) return {-x[1]} end, {1}, 0.5, {n = 5} end},
    {"flapdyn.insect", function() return "paper" end},
    {"flapdyn.insect", function() return "drosophila" end},
    {"Insect:with", function() return flapdyn.insect "paper", {mass = 1.1e-6} end},
    {"Insect:linearize", function() return flapdyn.insect "paper" end},
    {"Insect:trim", function() return flapdyn.insect "paper" end},
    {"Insect:loads", function() return flapdyn.insect "paper" end},
    {"flapdyn.simulate", function() return {body = flapdyn.insect "paper", omega0 = {1, 0, 0}, t = 0.05, n = 6} end},
    {"flapdyn.simulate_batch", function() return {body = flapdyn.insect "paper", x0 = flapdyn.matrix(3, 6, 0.1), t = 0.02} end},
    {"flapdyn.monte_carlo", function() return {body = flapdyn.insect "paper", runs = 3, t = 0.02} end},
    {"flapdyn.attitude_model", function() return "paper" end},
    {"flapdyn.hover_model", function() return "paper" end},
    {"flapdyn.stroke_factors", function() return {Phi = 2.27, Psi_a = 1.05} end},
    {"flapdyn.lyap", function() return {{-1, 0}, {0, -2}}, {{1, 0}, {0, 1}} end},
    {"flapdyn.expm", function() return {{0, 1}, {-1, 0}} end},
    {"flapdyn.json_encode", function() return {a = {1, 2, 3}, b = "x"} end},
    {"flapdyn.json_decode", function() return '{"a": [1, 2, {"b": null}], "c": "\\u00e9"}' end},
    {"flapdyn.params", function() return {"fuzz", n = {3, "count"}}, {"n=4", "--csv"} end},
    {"flapdyn.insect", function() -- a full description table (the validator)
      local d = flapdyn.insect("paper")._desc
      local t = {}
      for k, v in pairs(d) do t[k] = v end
      return t
    end},
  }
  -- the raw C entry points (flapdyn.core._*): most of the C argument
  -- handling is here, so mutation starts from calls that work
  local c = "flapdyn.core."
  local E3 = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}
  local D3 = {{-1, 0, 0}, {0, -1, 0}, {0, 0, -1}}
  local pack = function() return require("flapdyn.insect")._engine(flapdyn.insect("paper")) end
  local B6 = function() return flapdyn.matrix {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}} end
  local rot = function() return {I = E3, D = D3, G = E3, K = flapdyn.matrix(3, 6, -0.01)} end
  local more = {
    {c .. "_rot3", function() return rot(), {1, 0, 0, 0, 0, 0}, {0, 0.05, 0.1}, {} end},
    {c .. "_rot3", function() local m = rot(); m.law = function(t, x) return {0, 0, 0} end; m.delay = 0.01
      return m, {1, 0, 0, 0.1, 0, 0}, {0, 0.05}, {method = "rk4", h = 0.01} end},
    {c .. "_rot3_batch", function() return rot(), flapdyn.matrix(4, 6, 0.1), 0, 0.05, {}, 2, 0.02 end},
    {c .. "_rot3_model", function() return rot() end},
    {c .. "_rot3", function() return flapdyn.core._rot3_model(rot()), {1, 0, 0, 0, 0, 0}, {0, 0.05}, {} end},
    {c .. "_rot6_model", function() return {mass = 1e-6, g = 9.8, I = E3, loads = "bem_average", insect = pack()} end},
    {c .. "_insect_bem", function() return pack() end},
    {c .. "_ode", function() return function(t, x) return {-x[1], x[1]} end, {1, 0}, {0, 0.5, 1}, {} end},
    {c .. "_lsim", function() return A6, flapdyn.matrix(6, 3, 0.1), {1, 0, 0, 0, 0, 0}, {0, 0.1, 0.2},
      flapdyn.matrix(3, 3, 0.5), true end},
    {c .. "_care", function() return A6, B6(), flapdyn.eye(6), flapdyn.eye(3), 2 end},
    {c .. "_care_batch", function() return A6, B6(), flapdyn.matrix(2, 6, 1),
      flapdyn.matrix(2, 3, 1), 2, 2 end},
    {c .. "_sweep", function() return A6, {flapdyn.matrix(6, 6, 0.01)}, {{0, 1, 2}}, 2, false end},
    {c .. "_transitions", function() return {{0, 1}, {-1, -1}}, {{0, 0}, {0, -1}}, {0, 1, 2, 3, 4}, 1e-12 end},
    {c .. "_pbh", function() return A6, flapdyn.matrix(6, 3, 0.1), 1e-9 end},
    {c .. "_place", function() return A6, B6(), {-1, -2, -3, -4, -5, -6}, 20 end},
    {c .. "_delay_roots", function() return {{0, 1}, {-1, 0}}, {{0, 0}, {0, -0.5}}, 0.1, 10, 4 end},
    {c .. "_delay_margin", function() return {{0, 1}, {-1, -1}}, {{0, 0}, {-0.5, 0}}, 2, 10 end},
    {c .. "_monodromy", function() return function(t) return {0, 1, -1 - 0.1 * math.cos(t), 0} end, 2,
      2 * math.pi, {} end},
    {c .. "_uniform", function() return 7, 5, -1, 1 end},
    {c .. "_horizon", function() return A6 end},
    {c .. "_insect_derivs", function() return pack() end},
    {c .. "_stroke_factors", function() return 2.27, 1.05, {alpha = {-0.1, 0.5, 1, 1.7}, CL = {0, 1, 1.2, 0}, CD = {0.1, 1, 2, 3}} end},
    {c .. "_aero_eval", function() return 0.5, pack() end},
    {c .. "_bem_loads", function() return pack(), {0, 0, 0, 0, 0, 0}, {0, 0, 0}, 0.001 end},
    {c .. "_bem_trim", function() return pack(), "n" end},
    {c .. "_beta_chord", function() return 0.5, 0.55 end},
    {c .. "_insect_new", function() return flapdyn.core._insect_numbers(pack()) end},
    {c .. "_insect_numbers", function() return pack() end},
    {c .. "_insect_closed", function() return pack() end},
    {c .. "_bem_jacobian", function() return pack() end},
    {c .. "_derivatives_batch", function() return pack(), {R = {2e-3, 3e-3}} end},
    {c .. "_body_mass", function() return {{mass = 1e-6, a = 1e-3, b = 0.3e-3, c = 0.3e-3, s = 0},
      {density = 1100, a = 0.5e-3, b = 0.4e-3, c = 0.4e-3, s = 1e-3}}, 0.7 end},
    {c .. "_chord_moments", function() return {0, 0.3, 1}, {0.5e-3, 1e-3, 0} end},
    {"Insect:close", function() return flapdyn.insect "paper" end},
  }
  for _, g in ipairs(more) do
    local t = target_by_name[g[1]]
    if t then
      local okb, a = pcall(function() return table.pack(g[2]()) end)
      if okb and pcall(t.fn, table.unpack(a, 1, a.n)) then t.good[#t.good + 1] = a
      elseif VERBOSE then stderr:write("fuzz: good seed for " .. g[1] .. " failed\n") end
    end
  end
  -- structured inputs for the script-parameter parser: a rich spec and
  -- argument vectors built from its option vocabulary
  local pspec = function()
    return {"fuzz script", n = {3, "count", min = 1, max = 100}, x = {1.5, "a length", unit = "m"},
      mode = {"a", "mode", choices = {"a", "b"}}, list = {{1, 2, 3}, "values"}, flag = {false, "a flag"},
      name = {"x", "a name", type = "string"}}
  end
  local ARGV = {"--csv", "--json", "-o", "out_dir", "--quick", "--shard", "1/2", "3/2", "0/0", "-1/2",
    "--seed", "7", "-7", "1e999", "-q", "n=5", "n=0", "n=1e9", "n=abc", "x=2.5", "x=nan", "x=inf",
    "mode=b", "mode=c", "list=1,2,3", "list=1:10:5", "list=1:10:0", "list=", "flag=true", "flag=maybe",
    "name=", "=", "==", "n", "--", "-", "--nope", "unknown=1"}
  for _ = 1, 12 do
    local argv = {}
    for i = 1, rint(6) - 1 do argv[i] = pick(ARGV) end
    good[#good + 1] = {"flapdyn.params", function() return pspec(), argv end}
    good[#good + 1] = {"flapdyn.parse_params", function() return pspec(), argv, "fuzz" end}
  end
  local extra = rawget(_G, "FUZZ_GOOD") -- a corpus file may add more
  if type(extra) == "table" then for _, g in ipairs(extra) do good[#good + 1] = g end end
  for _, g in ipairs(good) do
    local t = target_by_name[g[1]]
    if t then
      local okb, a = pcall(function() return table.pack(g[2]()) end)
      if okb then
        local ok, r1, r2 = pcall(t.fn, table.unpack(a, 1, a.n))
        if ok then
          t.good[#t.good + 1] = a
          add_sample(r1); add_sample(r2)
        elseif VERBOSE then
          stderr:write(("fuzz: good seed for %s failed: %s\n"):format(g[1], tostring(r1)))
        end
      end
    end
  end
  -- generic argument lists on every free function (and methods with samples)
  local generic = {{n = 0}, {n = 1, "paper"}, {n = 1, {}}, {n = 1, 6}}
  for _, o in ipairs(pool) do generic[#generic + 1] = {n = 1, o} end
  for _, c in ipairs(class_list) do
    for _, s in ipairs(c.samples) do generic[#generic + 1] = {n = 2, s, {}} end
  end
  for round = 1, 2 do
    local n = #targets
    for i = 1, n do
      local t = targets[i]
      if t.class == nil or round == 2 then
        local lists = generic
        if t.class and #t.class.samples > 0 then
          lists = {{n = 1, t.class.samples[1]}, {n = 2, t.class.samples[1], {}}}
        end
        for _, a in ipairs(lists) do
          if (t.cpu or 0) > TARGET_CPU / 3 then break end -- an expensive target: enough seeds
          local function go()
            local c0 = real.clock()
            real.sethook(budget_hook, "", ITERATION_BUDGET)
            local res = table.pack(pcall(t.fn, table.unpack(a, 1, a.n)))
            real.sethook()
            t.cpu = (t.cpu or 0) + real.clock() - c0
            return res
          end
          if LOG then stderr:write("[seed] " .. describe_call(t, a) .. "\n") end
          local res = go()
          if res[1] then
            if #t.good < 8 then t.good[#t.good + 1] = a end
            for j = 2, math.min(res.n, 4) do add_sample(res[j]) end
          end
        end
      end
    end
  end
end

------------------------------------------------------------------ main
local t_start = real.clock()
local ncorpus, corpus_failed = replay_corpus()
pcall(function() flapdyn.quiet = true end)
discover()
sandbox_on()
local ok_seed, seed_err = pcall(seed_objects)
sandbox_off()
if not ok_seed then stderr:write("fuzz: seeding failed: " .. tostring(seed_err) .. "\n") end
if #targets == 0 then stderr:write("fuzz: no targets found\n"); os.exit(1) end
local ONLY = os.getenv("FUZZ_ONLY")
local pickable = targets
if ONLY and ONLY ~= "" then
  pickable = {}
  for _, t in ipairs(targets) do if t.name:find(ONLY) then pickable[#pickable + 1] = t end end
  if #pickable == 0 then stderr:write("fuzz: no target matches FUZZ_ONLY=" .. ONLY .. "\n"); os.exit(1) end
end

local mem_peak = 0
sandbox_on()
for i = 1, ITER do
  local t = pickable[rint(#pickable)]
  for _ = 1, 20 do
    if (t.cpu or 0) <= TARGET_CPU then break end
    t.throttled = true
    t = pickable[rint(#pickable)]
  end
  real.sethook(budget_hook, "", ITERATION_BUDGET)
  local ok, e = pcall(call_target, t, false)
  real.sethook()
  if not ok and not tostring(e):find("fuzz:", 1, true) then
    sandbox_off()
    stderr:write("fuzz: internal error at call " .. i .. ": " .. tostring(e) .. "\n")
    os.exit(1)
  end
  if i % 1000 == 0 then
    -- keep the process state sane: restore globals the calls may have broken
    if _G.flapdyn ~= flapdyn then _G.flapdyn = flapdyn end
    pcall(function() flapdyn.quiet = true end)
    local kb = real.collect("count")
    if kb > mem_peak then mem_peak = kb end
    if kb > 128 * 1024 then real.collect("collect") end
  end
  if i % 5000 == 0 then
    -- new classes met in the pool bring new targets: sort them in
    table.sort(targets, function(a, b) return a.name < b.name end)
  end
end
sandbox_off()

------------------------------------------------------------------ report
local elapsed = real.clock() - t_start
local ncls = 0
for _ in pairs(classes) do ncls = ncls + 1 end
say(("fuzz: %d calls (seed %d) over %d targets in %d classes, %.1f s CPU: %d returned, %d raised"
  .. " (%d hit the instruction budget, %d non-string errors); corpus %d replayed, %d failed;"
  .. " peak Lua heap %.0f MiB\n"):format(stats.calls, SEED, #targets, #class_list, elapsed, stats.ok,
  stats.errs, stats.budget, stats.nonstring, ncorpus, corpus_failed, mem_peak / 1024))

-- temporaries left in the scratch directory (cwd) mean a writer lost track of
-- its file on an error: "nothing half-written"
do
  local p = real.popen("ls -A 2>/dev/null")
  local n, example = 0, nil
  if p then
    for f in p:lines() do
      if f:find("%.tmp") then n = n + 1; example = example or f end
    end
    p:close()
  end
  if n > 0 then
    say(("fuzz: note: %d temporary files left in the scratch directory, e.g. %q\n"):format(n, example))
  end
end
-- the sandbox's own clean-up: every file the calls created (renamed targets
-- of atomic writes are created through their temporaries' names, so remove
-- the cwd's *.tmp-* and result files too when the scratch directory is cwd)
do
  local removed = 0
  for name in pairs(created) do
    if real.remove(name) then removed = removed + 1 end
  end
  say(("fuzz: removed %d of the %d files the calls created\n"):format(removed, ncreated))
end

local raw, never, slow = {}, {}, {}
for _, t in ipairs(targets) do
  if t.raw > 0 then raw[#raw + 1] = t end
  if t.calls > 0 and t.ok == 0 then never[#never + 1] = t.name end
  if t.slow > 0 or t.budget > 0 or t.throttled then slow[#slow + 1] = t end
end
if #raw > 0 and not VERBOSE then
  say(("fuzz: note: %d targets raised raw Lua errors on some bad input (FUZZ_VERBOSE=1 lists them)\n")
    :format(#raw))
elseif #raw > 0 then
  say(("fuzz: note: %d targets raised raw Lua errors (missing argument checks):\n"):format(#raw))
  for _, t in ipairs(raw) do
    say(("  %-28s %5d of %d calls%s\n"):format(t.name, t.raw, t.calls,
      VERBOSE and ("\n    e.g. " .. t.raw_example) or ""))
  end
end
if #slow > 0 then
  say("fuzz: note: slow calls (> 1 s CPU) or instruction budget hits:\n")
  for _, t in ipairs(slow) do
    say(("  %-28s slow %d, budget %d, max %.2f s%s: %s\n"):format(t.name, t.slow, t.budget, t.maxt,
      t.throttled and (", throttled after %d calls"):format(t.calls) or "",
      (t.slow_example or t.budget_example or ""):sub(1, 160)))
  end
end
if VERBOSE then
  local bycpu = {}
  for _, t in ipairs(targets) do bycpu[#bycpu + 1] = t end
  table.sort(bycpu, function(a, b) return (a.cpu or 0) > (b.cpu or 0) end)
  say("fuzz: most CPU:")
  for i = 1, math.min(12, #bycpu) do say((" %s %.1fs/%d"):format(bycpu[i].name, bycpu[i].cpu or 0, bycpu[i].calls)) end
  say("\n")
  say("fuzz: never returned normally: " .. table.concat(never, ", ") .. "\n")
  for _, t in ipairs(targets) do
    say(("  %-28s calls %6d ok %6d err %6d max %.3f s\n"):format(t.name, t.calls, t.ok, t.errs, t.maxt))
  end
end
-- The completion line: `make fuzz` fails without it (a process ended by
-- something that exits with status 0, as reference LAPACK's XERBLA did, must
-- not pass for a finished run).
say(("fuzz: complete: %d calls, seed %d, corpus %d failed\n"):format(stats.calls, SEED, corpus_failed))
os.exit(corpus_failed == 0 and 0 or 1)
