-- tests/lua/test_batch.lua: flapdyn.params, emit, shard_range, item_seed,
-- JSON, merge (lua/flapdyn/params.lua, emit.lua, output.lua, merge.lua).
-- the library's output layer and shard merger
-- (shards captured from stdout have no manifest: merge them as
-- `flapdyn merge --no-manifest` does)
local batch = {merge = function(paths, opts)
  return require("flapdyn.merge").merge(paths, opts or {no_manifest = true})
end}
do
  local output = require "flapdyn.output"
  batch.sha256, batch.fmtnum, batch.fmtnum_lua = output.sha256, output.fmtnum, output.fmtnum_lua
end
-- SHA-256 by coreutils' sha256sum (an independent implementation)
local function sha256sum(s)
  local path = os.tmpname()
  local f = assert(io.open(path, "wb")); f:write(s); f:close()
  local p = assert(io.popen("sha256sum " .. path))
  local out = p:read("a"); p:close(); os.remove(path)
  return out:match("^(%x+)")
end

local SPEC = {"A test script.",
  preset = {"drosophila", "insect preset name"},
  k2 = {-1e-4, "roll gain", unit = "rad/rad"},
  n = {100, "points", type = "integer", min = 1},
  on = {false, "a switch"},
  ks = {{1.5, 2.5}, "a list", unit = "s"},
  mode = {"a", "a choice", choices = {"a", "b"}},
}

local function parse(argv) return flapdyn.parse_params(SPEC, argv, "s.lua") end

-- capture io.write output of f()
local function capture(f, ...)
  local name = os.tmpname()
  local old = io.output()
  io.output(name)
  local ok, err = pcall(f, ...)
  io.output():close()
  io.output(old)
  local fh = io.open(name, "rb"); local s = fh:read("a"); fh:close(); os.remove(name)
  if not ok then error(err, 0) end
  return s
end

local function tmpdir()
  local d = os.tmpname()
  os.remove(d)
  assert(os.execute("mkdir -p " .. d))
  return d
end

local function slurp(path)
  local f = assert(io.open(path, "rb")); local s = f:read("a"); f:close(); return s
end

test("params: defaults and types", function()
  local p = parse {}
  T.eq(p.preset, "drosophila"); T.eq(p.k2, -1e-4); T.eq(p.n, 100); T.eq(math.type(p.n), "integer")
  T.eq(p.on, false); T.eq(p.ks[1], 1.5); T.eq(p.ks[2], 2.5)
  T.eq(p.csv, false); T.eq(p.json, false); T.eq(p.quick, false); T.eq(p.out, nil)
  T.eq(p.shard, nil); T.eq(p.seed, 1)
end)

test("params: overrides converted to the default's type", function()
  local p = parse {"k2=-1e-3", "n=7", "preset=bee", "on=yes", "ks=1,2,4", "mode=b"}
  T.eq(p.k2, -1e-3); T.eq(math.type(p.k2), "float"); T.eq(p.n, 7); T.eq(math.type(p.n), "integer")
  T.eq(p.preset, "bee"); T.eq(p.on, true); T.eq(#p.ks, 3); T.eq(p.ks[3], 4); T.eq(p.mode, "b")
  -- an integer written as 1e3 is still an integer; a float parameter given 3 is a float
  T.eq(parse({"n=1e3"}).n, 1000); T.eq(math.type(parse({"k2=3"}).k2), "float")
end)

test("params: list first:last:count is a linspace", function()
  local p = parse {"ks=0:1:5"}
  T.eq(#p.ks, 5)
  for i = 1, 5 do T.near(p.ks[i], (i - 1) / 4, 1e-15) end
  T.eq(p.ks[5], 1.0)
end)

test("params: flags", function()
  local p = parse {"--csv", "-o", "out", "--quick", "--shard", "2/8", "--seed", "42", "-q"}
  T.eq(p.csv, true); T.eq(p.out, "out"); T.eq(p.quick, true); T.eq(p.shard.i, 2); T.eq(p.shard.n, 8)
  T.eq(p.seed, 42); T.eq(p.quiet, true)
  p = parse {"--json", "--shard=3/3", "--seed=7", "-odir"}
  T.eq(p.json, true); T.eq(p.shard.i, 3); T.eq(p.seed, 7); T.eq(p.out, "dir")
end)

test("params: usage errors name the argument and give status 2", function()
  local cases = {
    {{"k3=1"}, "unknown parameter 'k3', did you mean 'k2'? (parameters: k2, ks, mode, n, on, preset)"},
    {{"zzzzzz=1"}, "unknown parameter 'zzzzzz' (parameters:"},
    {{"k2=abc"}, "bad value for parameter k2: 'abc' (expected number, unit rad/rad)"},
    {{"n=0"}, "parameter n: '0' (expected integer >= 1)"},
    {{"n=2.5"}, "parameter n: '2.5'"},
    {{"on=maybe"}, "expected true or false"},
    {{"mode=c"}, "expected one of a, b"},
    {{"k2=nan"}, "parameter k2: 'nan'"},
    {{"ks=1,x"}, "parameter ks: '1,x'"},
    {{"ks=0:1:100000000000"}, "1 <= count <= 10000000"},
    {{"--shard", "0/4"}, "bad --shard '0/4'"},
    {{"--shard", "5/4"}, "bad --shard '5/4'"},
    {{"--shard"}, "bad --shard (missing)"},
    {{"--seed", "-1"}, "bad --seed '-1'"},
    {{"--bogus"}, "unknown option '--bogus'"},
    {{"loose"}, "unexpected argument 'loose'"},
    {{"-o"}, "option -o needs a directory"},
    {{"--csv", "--json"}, "--csv and --json together need -o DIR"},
  }
  for _, c in ipairs(cases) do
    local p, msg, st = parse(c[1])
    T.eq(p, nil, c[2]); T.eq(st, 2, c[2])
    T.ok(msg:find(c[2], 1, true), ("'%s' lacks '%s'"):format(msg, c[2]))
    T.ok(msg:find("s.lua --help", 1, true), msg)
  end
end)

test("params: --help lists every parameter with default, unit and help", function()
  local p, text, st = parse {"--help"}
  T.eq(p, nil); T.eq(st, 0)
  for _, want in ipairs {"A test script.", "k2=-0.0001", "roll gain [rad/rad]", "n=100",
    "(integer >= 1)", "preset=drosophila", "ks=1.5,2.5", "--shard i/N", "--json"} do
    T.ok(text:find(want, 1, true), "help lacks " .. want)
  end
end)

test("params: bad spec is a Lua error naming the parameter", function()
  T.err("spec is a number", flapdyn.parse_params, 3, {})
  T.err("parameter 'csv' is reserved", flapdyn.parse_params, {csv = {1, "x"}}, {})
  T.err("parameter 'x': default 1.5 does not match type integer", flapdyn.parse_params,
    {x = {1.5, "x", type = "integer"}}, {})
  T.err("parameter 'x': no default and no type=", flapdyn.parse_params, {x = {nil, "x"}}, {})
  T.err("type is 'complex'", flapdyn.parse_params, {x = {1, "x", type = "complex"}}, {})
  T.err("argv[1] is a number", flapdyn.parse_params, {}, {1})
  T.err("argv is a string", flapdyn.parse_params, {}, "x")
  T.err("argv is a string", flapdyn.params, {}, "x")
  -- a parameter with no default but a type stays nil until given
  local p = flapdyn.parse_params({x = {nil, "x", type = "number"}}, {})
  T.eq(p.x, nil)
  T.eq(flapdyn.parse_params({x = {nil, "x", type = "number"}}, {"x=2"}).x, 2.0)
end)

test("shard_range: contiguous blocks that tile 1..n (closed form)", function()
  for _, n in ipairs {0, 1, 7, 100, 101} do
    for _, N in ipairs {1, 2, 3, 4, 7, 16} do
      local nextfirst = 1
      for i = 1, N do
        local p = parse {"--shard", i .. "/" .. N}
        local a, b = flapdyn.shard_range(p, n)
        T.eq(a, nextfirst, ("n=%d shard %d/%d"):format(n, i, N))
        T.ok(b - a + 1 >= n // N and b - a + 1 <= n // N + 1, "balanced")
        nextfirst = b + 1
      end
      T.eq(nextfirst, n + 1)
    end
  end
  local a, b = flapdyn.shard_range(parse {}, 5)
  T.eq(a, 1); T.eq(b, 5)
  T.err("n is -1", flapdyn.shard_range, parse {}, -1)
  T.err("n is 2.5", flapdyn.shard_range, parse {}, 2.5)
  T.err("expected the result of flapdyn.params", flapdyn.shard_range, {}, 3)
end)

test("item_seed: splitmix64 reference value, independent of sharding", function()
  -- splitmix64 from state 0 gives 0xE220A8397B1DCDAF first (Vigna's
  -- reference implementation); item_seed(s, k) = mix(mix(s) + k) >> 11.
  local ref = 0xE220A8397B1DCDAF
  local ref2 = 0x6E789E6AA1B965F4   -- second output of splitmix64 from state 0
  -- mix(0) = ref, so item_seed(0, k) with mix(0) + k = golden (state 2*golden - golden):
  -- check via k chosen so that mix(0) + k == golden*1 => second output is mix(golden)
  local golden = 0x9E3779B97F4A7C15
  T.eq(flapdyn.item_seed(0, golden - ref), ref2 >> 11)
  local p1, p4 = parse {}, parse {"--shard", "3/4"}
  T.eq(flapdyn.item_seed(p1, 17), flapdyn.item_seed(p4, 17))
  T.eq(flapdyn.item_seed(p1, 17), flapdyn.item_seed(1, 17))
  T.ok(flapdyn.item_seed(p1, 17) ~= flapdyn.item_seed(p1, 18))
  T.ok(flapdyn.item_seed(parse {"--seed", "2"}, 17) ~= flapdyn.item_seed(p1, 17))
  local s = flapdyn.item_seed(p1, 1)
  T.ok(s > 0 and s < 2 ^ 53)
  T.err("k is 1.5", flapdyn.item_seed, p1, 1.5)
  T.err("seed is 'x'", flapdyn.item_seed, "x", 1)
end)

test("json: encode/decode round trip, sorted keys, full precision", function()
  T.eq(flapdyn.json_encode {b = 1, a = {1, 2.5, "x"}, c = true}, '{"a": [1, 2.5, "x"], "b": 1, "c": true}')
  T.eq(flapdyn.json_encode(0.1), "0.1")
  T.eq(flapdyn.json_encode(1 / 3), "0.3333333333333333")
  T.eq(flapdyn.json_encode(3.0), "3.0")
  T.eq(flapdyn.json_encode(-0.0), "-0.0")
  T.eq(flapdyn.json_encode(0 / 0), "null")
  T.eq(flapdyn.json_encode('a"b\n\1'), '"a\\"b\\n\\u0001"')
  for _, x in ipairs {math.pi, 1e-300, -2.2250738585072014e-308, 6.02214076e23, 2 ^ 53 + 0.0,
    0.1 + 0.2, 5e-324} do
    T.eq(flapdyn.json_decode(flapdyn.json_encode(x)), x)
  end
  local v = flapdyn.json_decode(' {"a": [1, -2.5e3, "\\u00e9\\ud83d\\ude00"], "n": null, "t": false} ')
  T.eq(v.a[1], 1); T.eq(v.a[2], -2500.0); T.eq(v.a[3], "\xc3\xa9\xf0\x9f\x98\x80"); T.eq(v.t, false)
  T.eq(flapdyn.json_encode(flapdyn.json_decode("[]")), "[]")
  T.eq(flapdyn.json_encode(flapdyn.json_decode("[1, null, null]")), "[1, null, null]")
  T.err("expected ',' or ']' at byte 4", flapdyn.json_decode, "[1 2]")
  T.err("unterminated string", flapdyn.json_decode, '"abc')
  T.err("trailing text", flapdyn.json_decode, "1 2")
  T.err("argument is a nil", flapdyn.json_decode)
  T.err("is a function", flapdyn.json_encode, {f = print})
  T.err("cycle", flapdyn.json_encode, (function() local t = {}; t.t = t; return t end)())
  T.err("has a key of type boolean", flapdyn.json_encode, {[true] = 1})
end)

local RESULT = {name = "r", title = "A result", columns = {"k", "x", "label"},
  units = {x = "1/s"}, rows = {{1, 0.1, "a,b"}, {2, 1 / 3, 'q"t'}, {k = 3, x = -0.0, label = "c"}}}

test("emit: CSV with units comment and shortest round-trip numbers", function()
  local s = capture(flapdyn.emit, parse {"--csv"}, RESULT)
  -- header first, then the units line; strings always quoted (RFC 4180)
  T.eq(s, 'k,x,label\n# units: x=1/s\n1,0.1,"a,b"\n2,0.3333333333333333,"q""t"\n3,-0.0,"c"\n')
end)

test("emit: JSON with units field, rows one per line", function()
  local s = capture(flapdyn.emit, parse {"--json"}, RESULT)
  local d = flapdyn.json_decode(s)
  T.eq(d.name, "r"); T.eq(d.units[2], "1/s"); T.eq(d.units[1], ""); T.eq(#d.rows, 3)
  T.eq(d.rows[2][2], 1 / 3); T.eq(d.rows[1][3], "a,b"); T.eq(d.columns[3], "label")
  T.ok(s:find('\n    [1, 0.1, "a,b"],\n', 1, true), s)
end)

test("emit: text, text function and sharded marks", function()
  local s = capture(flapdyn.emit, parse {}, RESULT)
  T.ok(s:find("A result\n", 1, true)); T.ok(s:find("x [1/s]", 1, true)); T.ok(s:find("0.333333", 1, true))
  s = capture(flapdyn.emit, parse {}, {name = "r", columns = {"a"}, rows = {},
    text = function(r) return "custom " .. r.name end})
  T.eq(s, "custom r\n")
  s = capture(flapdyn.emit, nil, {name = "r", columns = {"a"}, rows = {{1}}, text = "plain"})
  T.eq(s, "plain\n")
  local p = parse {"--csv", "--shard", "2/3"}
  flapdyn.shard_range(p, 3)
  s = capture(flapdyn.emit, p, {name = "r", columns = {"a"}, rows = {{1}}})
  T.ok(s:match("^a\n# shard 2/3 run %x+\n1\n$"), s)
end)

test("emit: bad results name the field", function()
  local p = parse {"--csv"}
  T.err("result is a nil", flapdyn.emit, p)
  T.err("name is 'a/b'", flapdyn.emit, p, {name = "a/b", columns = {"x"}, rows = {}})
  T.err("columns is nil", flapdyn.emit, p, {name = "a", rows = {}})
  T.err("columns[2] 'x' repeats", flapdyn.emit, p, {name = "a", columns = {"x", "x"}, rows = {}})
  T.err("rows[2] is 5", flapdyn.emit, p, {name = "a", columns = {"x"}, rows = {{1}, 5}})
  T.err("rows[1].x is a function", flapdyn.emit, p, {name = "a", columns = {"x"}, rows = {{print}}})
  T.err("units.y names no column", flapdyn.emit, p, {name = "a", columns = {"x"}, units = {y = "m"}, rows = {}})
  T.err("p is a plain table", flapdyn.emit, {}, {name = "a", columns = {"x"}, rows = {}})
end)

test("emit -o: files, manifest, atomic (no temporaries left)", function()
  local d = tmpdir()
  local p = parse {"--csv", "--json", "-o", d .. "/sub", "k2=-2e-3", "--seed", "9", "-q"}
  local names = flapdyn.emit(p, RESULT)
  T.eq(#names, 2)
  local csv = slurp(d .. "/sub/r.csv")
  T.ok(csv:find("k,x,label\n", 1, true))
  local m = flapdyn.json_decode(slurp(d .. "/sub/r.manifest.json"))
  T.eq(m.flapdyn, flapdyn.version); T.eq(m.script, "s.lua"); T.eq(m.seed, 9)
  T.eq(m.parameters.k2, -2e-3); T.eq(m.parameters.n, 100); T.eq(m.parameters.preset, "drosophila")
  T.eq(m.rows, 3); T.eq(m.outputs[1], "r.csv"); T.eq(m.outputs[2], "r.json"); T.eq(m.shard, nil)
  T.ok(m.command:find("flapdyn s.lua --csv --json -o ", 1, true) and m.command:find(" k2=-2e-3 --seed 9 -q", 1, true), m.command)
  local ls = io.popen("ls -A " .. d .. "/sub"):read("a")
  T.eq(ls, "r.csv\nr.json\nr.manifest.json\n")
  os.execute("rm -rf " .. d)
end)

test("merge: 4 shards in any order give the unsharded output byte for byte", function()
  local d = tmpdir()
  local function run(argv, n)
    local p = parse(argv)
    local a, b = flapdyn.shard_range(p, n)
    local rows = {}
    for k = a, b do rows[#rows + 1] = {k, math.sin(k) / 7, flapdyn.item_seed(p, k)} end
    return capture(flapdyn.emit, p, {name = "s", columns = {"k", "y", "seed"}, units = {y = "m"}, rows = rows})
  end
  for _, fmt in ipairs {"--csv", "--json"} do
    for _, n in ipairs {10, 3} do   -- n = 3 < 4 shards: one shard is empty
      local full = run({fmt}, n)
      local paths = {}
      for i = 4, 1, -1 do
        local path = ("%s/s%d%s"):format(d, i, fmt)
        local f = assert(io.open(path, "wb")); f:write(run({fmt, "--shard", i .. "/4"}, n)); f:close()
        paths[#paths + 1] = path
      end
      local merged = batch.merge(paths)
      T.eq(merged, full, fmt .. " n=" .. n)
    end
  end
  -- errors: missing, duplicate, mixed runs
  local p1 = ("%s/s1--csv"):format(d)
  local _, err = batch.merge {p1}
  T.ok(err:find("missing shard(s) 2/4, 3/4, 4/4", 1, true), err)
  _, err = batch.merge {p1, p1}
  T.ok(err:find("both shard 1/4", 1, true), err)
  _, err = batch.merge {p1, d .. "/s2--json"}
  T.ok(err:find("one format", 1, true), err)
  -- shards of runs with another seed or parameter value are refused
  local other = ("%s/other.csv"):format(d)
  local f = assert(io.open(other, "wb")); f:write(run({"--csv", "--seed", "2", "--shard", "2/4"}, 10)); f:close()
  _, err = batch.merge {p1, other, ("%s/s3--csv"):format(d), ("%s/s4--csv"):format(d)}
  T.ok(err and err:find("come from different runs", 1, true), err)
  local other2 = ("%s/other2.json"):format(d)
  f = assert(io.open(other2, "wb")); f:write(run({"--json", "k2=5", "--shard", "2/4"}, 10)); f:close()
  _, err = batch.merge {("%s/s1--json"):format(d), other2, ("%s/s3--json"):format(d), ("%s/s4--json"):format(d)}
  T.ok(err and err:find("come from different runs", 1, true), err)
  _, err = batch.merge {d .. "/nonexistent"}
  T.ok(err:find("nonexistent", 1, true), err)
  os.execute("rm -rf " .. d)
end)

test("progress: counts, caps, errors, idempotent done", function()
  local bar = flapdyn.progress("t", 10)
  T.eq(getmetatable(bar).__name, "flapdyn.Progress")
  bar:step(); bar:step(3)
  local d, n = bar:count(); T.eq(d, 4); T.eq(n, 10)
  bar:update(7); T.eq((bar:count()), 7)
  bar:step(100); T.eq((bar:count()), 10)
  bar:update(50); T.eq((bar:count()), 10)
  T.ok(tostring(bar):find("Progress(t: 10/10)", 1, true), tostring(bar))
  bar:done(); bar:done()
  T.ok(tostring(bar):find("done", 1, true))
  T.err("total is -1", flapdyn.progress, "x", -1)
  T.err("total is 1.5", flapdyn.progress, "x", 1.5)
  T.err("bad argument #1", flapdyn.progress, nil, 3)
  T.err("n is -2", bar.step, bar, -2)
  T.err("(done is ", bar.update, bar, 0 / 0)
  T.err("Progress:step: self is table, expected a Progress", bar.step, {}, 1)
  do local b <close> = flapdyn.progress("c", 3); b:step() end
  T.eq(flapdyn.progress("z", 0):count(), 0)
end)

test("sha256 (manifests): FIPS 180-2 test vectors", function()
  T.eq(batch.sha256("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
  T.eq(batch.sha256(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855")
  T.eq(batch.sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
    "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1")
  -- 55, 56 and 64 bytes: the padding boundaries
  for _, n in ipairs {55, 56, 63, 64, 65} do T.eq(#batch.sha256(("x"):rep(n)), 64) end
end)

test("emit: meta goes into JSON; a bad meta names the path", function()
  local s = capture(flapdyn.emit, parse {"--json"}, {name = "m", columns = {"a"}, rows = {{1}},
    meta = {k = -1e-4, states = {"p", "q"}}})
  local d = flapdyn.json_decode(s)
  T.eq(d.meta.k, -1e-4); T.eq(d.meta.states[2], "q")
  T.err("flapdyn.emit: meta.f is a function", flapdyn.emit, parse {"--json"},
    {name = "m", columns = {"a"}, rows = {}, meta = {f = print}})
end)

test("C and Lua implementations agree (fmtnum, sha256)", function()
  math.randomseed(42)
  for _ = 1, 2000 do
    local x = (math.random() - 0.5) * 10 ^ math.random(-300, 300)
    local c, l = batch.fmtnum(x), batch.fmtnum_lua(x)
    T.eq(c, l, "fmtnum")
    T.eq(tonumber(c), x, "round trip of " .. c)
  end
  for _, x in ipairs {0.0, -0.0, 1 / 0, -1 / 0, 0 / 0, 3, -7, math.mininteger, 1e300 * 10} do
    T.eq(batch.fmtnum(x), batch.fmtnum_lua(x))
  end
  -- powers of two (an asymmetric rounding interval) and their neighbours
  for k = -1074, 1023 do
    for _, x in ipairs {2.0 ^ k, -(2.0 ^ k), 2.0 ^ k * (1 + 2 ^ -52), 2.0 ^ k * (1 - 2 ^ -53)} do
      T.eq(batch.fmtnum(x), batch.fmtnum_lua(x), "2^" .. k)
    end
  end
  T.eq(batch.fmtnum(2.0 ^ -645), "6.84940421565126e-195")   -- 15 digits, not 17
  for n = 0, 200, 7 do
    local s = {}
    for i = 1, n do s[i] = string.char(math.random(0, 255)) end
    s = table.concat(s)
    T.eq(batch.sha256(s), sha256sum(s), "sha256 of " .. n .. " bytes")
  end
  T.err("bad argument #1", flapdyn.core._sha256, {})
  T.err("rows[2] is a number", flapdyn.core._render_rows, {{1}, 5}, 1, "csv")
  T.err("rows[1][1] is a function", flapdyn.core._render_rows, {{print}}, 1, "json")
  T.err("ncol must be in 1..100000", flapdyn.core._render_rows, {}, 0, "csv")
  local many = {}
  for i = 1, 50 do many[i] = {} end
  T.err("more than 4194304 cells per call", flapdyn.core._render_rows, many, 100000, "json")
  T.eq(flapdyn.core._render_rows({{1}, {2}, {3}}, 1, "csv", 2, 3), "2\n3")
  T.eq(flapdyn.core._render_rows({{1}, {2}, {3}}, 1, "csv", 3, 2), "")
  T.err("last must be <= #rows", flapdyn.core._render_rows, {{1}}, 1, "csv", 1, 2)
  T.err("invalid option 'xml'", flapdyn.core._render_rows, {}, 1, "xml")
end)

test("merge: JSON shards re-indented by another tool still merge exactly", function()
  local d = tmpdir()
  local function run(argv)
    local p = parse(argv)
    local a, b = flapdyn.shard_range(p, 9)
    local rows = {}
    for k = a, b do rows[#rows + 1] = {k, 1 / k, k % 2 == 0 and "even" or nil} end
    return capture(flapdyn.emit, p, {name = "s", columns = {"k", "inv", "tag"}, units = {inv = "1/s"},
      meta = {note = "x"}, rows = rows})
  end
  local full = run {"--json"}
  local paths = {}
  for i = 1, 3 do
    local text = run {"--json", "--shard", i .. "/3"}
    if i == 2 then text = flapdyn.json_encode(flapdyn.json_decode(text), "\t") end  -- other layout
    paths[i] = d .. "/p" .. i .. ".json"
    local f = assert(io.open(paths[i], "wb")); f:write(text); f:close()
  end
  T.eq(batch.merge(paths), full)
  os.execute("rm -rf " .. d)
end)

test("emit: large results are rendered in chunks, same text as row by row", function()
  local cols, rows = {}, {}
  for j = 1, 2000 do cols[j] = "c" .. j end           -- 32 rows per chunk
  for i = 1, 100 do
    local r = {}
    for j = 1, 2000 do r[j] = i + j / 4 end
    rows[i] = r
  end
  local s = capture(flapdyn.emit, parse {"--csv"}, {name = "big", columns = cols, rows = rows})
  local lines = {}
  for l in s:gmatch("[^\n]+") do lines[#lines + 1] = l end
  T.eq(#lines, 101)
  T.eq(lines[2]:sub(1, 16), "1.25,1.5,1.75,2.")
  T.eq(lines[101], flapdyn.core._render_rows(rows, 2000, "csv", 100, 100))
  T.eq(select(2, lines[65]:gsub(",", "")), 1999)
end)

test("p changed by hand or faked is a clear error", function()
  local p = parse {}
  p.shard = {i = 5, n = 4}
  T.err("flapdyn.shard_range: p.shard is", flapdyn.shard_range, p, 10)
  p.shard, p.out = nil, 42
  T.err("flapdyn.emit: p.out is 42", flapdyn.emit, p, {name = "a", columns = {"x"}, rows = {}})
  p.out, p.seed = nil, 1.5
  T.err("p.seed is 1.5", flapdyn.shard_range, p, 10)
  local fake = setmetatable({seed = 1}, flapdyn.Params)
  T.err("p was not made by flapdyn.params", flapdyn.emit, fake, {name = "a", columns = {"x"}, rows = {}})
end)

test("read_result: what emit writes reads back exactly (CSV and JSON)", function()
  local d = tmpdir()
  local rows = {{1, 0.1, "a,b", true, -1 / 0}, {2, 1 / 3, 'q"t\nnew', false, 1 / 0},
    {3, -0.0, "c", nil, 5e-324}, {4, 2 ^ 60, " padded ", true, 0 / 0}}
  local res = {name = "rt", columns = {"k", "x", "s", "b", "y"},
    units = {x = "N m s", y = "1/s"}, rows = rows}
  for _, fmt in ipairs {"--csv", "--json"} do
    local p = parse {fmt, "-o", d, "-q", "--shard", "1/1"}
    flapdyn.shard_range(p, #rows)
    flapdyn.emit(p, res)
    local r = flapdyn.read_result(d .. "/rt.shard-1-of-1." .. fmt:sub(3))
    T.eq(r.columns[3], "s"); T.eq(r.units[2], "N m s"); T.eq(r.units[5], "1/s"); T.eq(r.units[1], "")
    T.eq(r.shard.i, 1); T.eq(r.shard.n, 1)
    T.eq(#r.rows, 4)
    for i = 1, 4 do
      for j = 1, 4 do
        if fmt == "--csv" or j ~= 5 then T.eq(r.rows[i][j], rows[i][j], ("%s [%d][%d]"):format(fmt, i, j)) end
      end
    end
    T.eq(math.type(r.rows[1][1]), "integer"); T.eq(math.type(r.rows[4][2]), "float")
    T.eq(1 / r.rows[3][2], -1 / 0, "-0.0 keeps its sign")
    if fmt == "--csv" then
      T.eq(r.rows[1][5], -1 / 0); T.eq(r.rows[2][5], 1 / 0); T.eq(r.rows[3][5], 5e-324)
      T.ok(r.rows[4][5] ~= r.rows[4][5], "nan")
    else
      T.eq(r.rows[1][5], nil, "JSON writes inf as null")
    end
  end
  T.err("cannot open", flapdyn.read_result, d .. "/nope.csv")
  T.err("path is 3", flapdyn.read_result, 3)
  local f = assert(io.open(d .. "/bad.csv", "wb")); f:write("a,b\n1,2,3\n"); f:close()
  T.err("row 1 (record 2) has 3 fields, expected 2: an extra cell in column 3 ('3')", flapdyn.read_result, d .. "/bad.csv")
  os.execute("rm -rf " .. d)
end)

-- issue 13 item 8: string cells that look like values stay strings; a cell
-- beyond the columns is refused, not dropped
test("emit/read_result: string cells \"1\", \"nan\", \"true\", \"\" stay strings", function()
  local d = tmpdir()
  local rows = {{"1", 1}, {"nan", 0 / 0}, {"true", true}, {"", nil}, {"-inf", -1 / 0}, {"false", false}}
  local res = {name = "s", columns = {"s", "v"}, rows = rows}
  local s = capture(flapdyn.emit, parse {"--csv"}, res)
  T.eq(s, 's,v\n"1",1\n"nan",nan\n"true",true\n"",\n"-inf",-inf\n"false",false\n')
  for _, fmt in ipairs {"--csv", "--json"} do
    local p = parse {fmt, "-o", d, "-q"}
    flapdyn.emit(p, res)
    local r = flapdyn.read_result(d .. "/s." .. fmt:sub(3))
    for i, row in ipairs(rows) do
      T.eq(type(r.rows[i][1]), "string", fmt .. " row " .. i)
      T.eq(r.rows[i][1], row[1], fmt .. " row " .. i)
    end
    T.eq(math.type(r.rows[1][2]), "integer"); T.eq(r.rows[3][2], true); T.eq(r.rows[4][2], nil)
    T.eq(r.rows[6][2], false)
  end
  T.err("rows[1][3] is an extra cell (3): the result has 2 columns", flapdyn.emit, parse {"--csv"},
    {name = "x", columns = {"a", "b"}, rows = {{1, 2, 3}}})
  T.err("rows[2].c names no column (columns: a, b)", flapdyn.emit, parse {"--csv"},
    {name = "x", columns = {"a", "b"}, rows = {{1, 2}, {a = 1, c = 3}}})
  os.execute("rm -rf " .. d)
end)
