-- Issue 13 (process, engine and CLI layer), the Lua-visible parts.  Each
-- test is the issue's reproduction; expected values are closed forms or the
-- issue's stated truth (noted where used).
local f = flapdyn

local function tmpdir()
  local d = os.tmpname()
  os.remove(d)
  assert(os.execute("mkdir -p '" .. d .. "'"))
  return d
end
local function rmdir(d) os.execute("rm -rf '" .. d .. "'") end
local function exists(p) local h = io.open(p, "rb"); if h then h:close() end; return h ~= nil end
local function slurp(p) local h = assert(io.open(p, "rb")); local s = h:read("a"); h:close(); return s end

-- ------------------------------------------------ 5. gnuplot injection
test("plot: a newline in a title, label, state name or gain name runs no command", function()
  local d = tmpdir()
  local pwn = d .. "/PWNED"
  local payload = "x\n!touch " .. pwn .. "\n"
  local tr = f.ode(function() return {1} end, {0}, 1)
  tr:plot {file = d .. "/a.svg", title = payload}
  T.ok(not exists(pwn), "title ran a shell command")
  T.ok(exists(d .. "/a.svg"))
  T.ok(slurp(d .. "/a.svg"):find("!touch", 1, true), "the title text is in the plot")
  tr:plot {file = d .. "/b.svg", title = "t", xlabel = payload, ylabel = payload .. "'\r\0"}
  T.ok(not exists(pwn), "labels ran a shell command")
  f.plot {file = d .. "/c.svg", title = payload,
    panels = {{title = payload, series = {{x = {0, 1}, y = {0, 1}, label = payload}}},
              {series = {{x = {0, 1}, y = {1, 0}, label = "`touch " .. pwn .. "`"}}}}}
  T.ok(not exists(pwn), "multiplot/series label ran a shell command")
  -- state names come from data
  local sys = f.ss {A = {{-1, 0}, {0, -2}}, B = {{1}, {1}}, states = {"a\n!touch " .. pwn, "b"}}
  sys:initial({1, 1}, 1):plot {file = d .. "/d.svg"}
  T.ok(exists(d .. "/d.svg"))
  T.ok(not exists(pwn), "a state name ran a shell command")
  local sw = sys:sweep {gains = {K1_1 = {-1, 0, 3}}}
  sw:plot {file = d .. "/e.svg", title = payload}
  T.ok(not exists(pwn), "the sweep plot's title ran a shell command")
  T.ok(exists(d .. "/e.svg"))
  -- quoting itself: the concatenation form, quotes doubled, controls blanked
  T.eq(f._gp_quote("a'b\nc\0d"), "'a'.\"'\".'b'.\"\\n\".'c d'")
  rmdir(d)
end)

-- ------------------------------------------------ 6. data faults (issue item 8)
test("BatchResult:csv() with a failed run writes its NaN row", function()
  local ins = f.insect("paper")
  local K = {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}
  local quiet = f.quiet
  f.quiet = true
  -- run 2 starts at 1e150 rad/s: it fails (test_robust.lua checks that)
  local r = f.simulate_batch {body = ins, x0 = f.matrix {{1, 0, 0, 0, 0, 0}, {1e150, 0, 0, 0, 0, 0}}, t = 0.2, K = K}
  f.quiet = quiet
  T.eq(#r.failed, 1)
  local text = r:csv()              -- raised "bad argument #2 to 'fmt'" before
  local rows = {}
  for line in text:gmatch("[^\n]+") do
    if not line:find("^#") then rows[#rows + 1] = line end
  end
  T.eq(#rows, 3)                    -- header + 2 runs
  local cells = {}
  for c in (rows[3] .. ","):gmatch("([^,]*),") do cells[#cells + 1] = c end
  T.eq(cells[1], "2"); T.eq(cells[2], "1e+150")
  for k = 8, #cells do T.eq(cells[k], "nan") end
  -- the good run reads back exactly
  local good = {}
  for c in (rows[2] .. ","):gmatch("([^,]*),") do good[#good + 1] = c end
  for k = 1, 6 do T.eq(tonumber(good[7 + k]), r.final[1][k]) end
end)

test("sweep: an integral float count is a count; a fractional or infinite one is refused", function()
  local sys = f.insect("paper"):attitude_model()
  local quiet = f.quiet
  f.quiet = true
  local r = sys:sweep {gains = {k2 = {-1, -1e-6, 100.0}}}
  T.eq(r.npoints, 100)
  -- the grid: linear from -1 to -1e-6 (closed form)
  T.eq(r.values[1][1], -1); T.eq(r.values[1][100], -1e-6)
  T.near(r.values[1][2], -1 + (1 - 1e-6) / 99, 1e-15)
  T.eq(sys:sweep {gains = {k2 = {-1, -1e-6, 1e1, "log"}}}.npoints, 10)
  T.eq(sys:sweep {gains = {k2 = {from = -1, to = 0, n = 4.0}}}.npoints, 4)
  f.quiet = quiet
  T.err("n = 2.5, expected a whole number of points", sys.sweep, sys, {gains = {k2 = {-1, 0, 2.5, "log"}}})
  T.err("n = inf, expected a whole number", sys.sweep, sys, {gains = {k2 = {from = -1, to = 0, n = 1e999}}})
  T.err("n = 2.5", sys.sweep, sys, {gains = {k2 = {from = -1, to = 0, n = 2.5}}})
  -- three values none of which is whole stay a list of values
  T.eq(sys:sweep {gains = {k2 = {-0.1, -0.2, -0.3}}}.npoints, 3)
end)

test("shard_range: no overflow for n near 2^63; the shards tile 1..n", function()
  local n = math.maxinteger
  -- floor(j n / 7) for j = 1..7, computed with Python's exact integers
  local want = {1317624576693539401, 2635249153387078802, 3952873730080618203, 5270498306774157604,
    6588122883467697005, 7905747460161236406, 9223372036854775807}
  local prev = 0
  for i = 1, 7 do
    local p = f.params({"x"}, {"--shard", i .. "/7"})
    local a, b = f.shard_range(p, n)
    T.eq(a, prev + 1); T.eq(b, want[i])
    prev = b
  end
  local a, b = f.shard_range(f.params({"x"}, {"--shard", "3/1000000000"}), n)
  T.eq(a, 18446744074); T.eq(b, 27670116110)   -- Python: 2n // 1e9 + 1, 3n // 1e9
  local a1, b1 = f.shard_range(f.params({"x"}, {"--shard", "2/3"}), 10)
  T.eq(a1, 4); T.eq(b1, 6)
end)

test("NUL bytes in file names are refused, nothing is written", function()
  local d = tmpdir()
  local tr = f.ode(function() return {1} end, {0}, 1)
  T.err("without NUL bytes", tr.csv, tr, d .. "/x\0y.csv")
  T.ok(not exists(d .. "/x"), "tr:csv wrote the part before the NUL")
  T.err("without NUL bytes", f.read_result, d .. "/a\0b")
  T.err("without NUL bytes", tr.plot, tr, {file = d .. "/p\0.svg"})
  local ok, err = f._write_atomic(d .. "/w\0z", "text")
  T.eq(ok, nil); T.ok(err:find("NUL", 1, true))
  T.ok(not exists(d .. "/w"))
  T.err("path is 3, expected a file name", f.read_result, 3)
  rmdir(d)
end)

-- ------------------------------------------------ 7. numeric edges (issue item 9)
test("sweep: 2x2 closed loops with gains near 1e308 give the true abscissa, not inf", function()
  local s = f.ss {A = {{0, 1}, {-1, -1}}, B = {{1, 0}, {0, 1}}}
  -- closed loop [[a, 1 + c], [-1, -1 + b]]; abscissae from Python's decimal
  -- module at 1000 digits (the old closed form overflowed p^2 and bc to inf)
  local cases = {
    {3, -1.7976931348623157e308, 1, 3},
    {1e308, -1e308, 0, 1e308},
    {3, -1e308, -1.7976931348623157e308, 4.7976931348623157},
    {1, -1e308, 1, 1},
    {1e300, -1e308, 1, 1.0000000000000001e300},
    {-1, -1.7976931348623157e308, 0, -1},
    {3, 1, 1e308, 1.5},
  }
  for i, c in ipairs(cases) do
    local r = s:sweep {gains = {K1_1 = {values = {c[1]}}, K2_2 = {values = {c[2]}}, K1_2 = {values = {c[3]}}}}
    T.eq(#r.failed, 0, "case " .. i)
    T.rel(r.abscissa[1][1], c[4], 1e-15, "case " .. i)
  end
  -- a matrix whose eigenvalue itself overflows is a failed point, not -inf
  local quiet = f.quiet
  f.quiet = true
  local r = s:sweep {gains = {K1_1 = {values = {1.7976931348623157e308}}, K2_2 = {values = {1.7976931348623157e308}}}}
  f.quiet = quiet
  T.ok(#r.failed == 1 or r.abscissa[1][1] == 1.7976931348623157e308 or r.abscissa[1][1] == math.huge)
  T.ok(r.abscissa[1][1] ~= -math.huge)
  -- a sweep whose every point failed says so (it printed "inf .. -inf")
  f.quiet = true
  local all = f.ss {A = {{0, 1, 0}, {1e308, 0, 0}, {1e308, 0, 0}}, B = {{1}, {0}, {0}}}:sweep {gains = {K1_1 = {-1, 1, 3}}}
  f.quiet = quiet
  T.eq(#all.failed, 3)
  T.ok(tostring(all):find("spectral abscissa: none (every point failed)", 1, true), tostring(all))
  T.ok(all.failed[1].error:find("not finite", 1, true))
end)

test("delay_margin: tau_max = 1e300 finds the first crossing (closed form pi / 2k)", function()
  for _, k in ipairs {1, 2.2, 40} do
    local tau, om = f.delay_margin({{0}}, {{-k}}, {tau_max = 1e300})
    T.rel(tau, math.pi / (2 * k), 1e-9)
    T.rel(om, k, 1e-7)
  end
  -- stable for every delay (|A1| < -A0): no crossing; beyond the resolvable
  -- range the answer is refused, not invented
  T.eq(f.delay_margin({{-2}}, {{1}}, {tau_max = 1e3}), math.huge)
  T.err("cannot resolve the roots", f.delay_margin, {{-2}}, {{1}}, {tau_max = 1e300})
end)

test("simulate{paper, t = 1e6}: no false blow-up at t = 1 s", function()
  -- the first trial step (1e-6 of the span = 1 s) overflowed the state and
  -- was reported as a blow-up; now it is retried shorter.  A step limit keeps
  -- the test short: the run must end at that limit, far past t = 1 s.
  local ok, err = pcall(f.simulate, {body = f.insect("paper"), omega0 = {1, 0, 0}, t = 1e6, max_steps = 20000})
  T.ok(not ok)
  T.ok(err:find("step limit of 20000 steps", 1, true), err)
  T.ok(not err:find("non-finite", 1, true), err)
  local t_end = tonumber(err:match("at t = ([%d%.e+]+) s"))
  T.ok(t_end and t_end > 100, err)
  -- a real blow-up is still one (test_robust.lua: a run from 1e150 rad/s)
end)

-- ------------------------------------------------ 8. errors caught by pcall
test("usage errors caught by pcall are at the caller's line, never at a library line", function()
  local s = f.ss {A = {{1}}}
  local bad = f.ss {A = {{-3, 1, 2.5}, {1e-320, 1.7976931348623157e308, 1e154}, {1, 1e200, 1e154}},
    B = {{-3}, {1e10}, {1e10}}}
  local calls = {
    function() s:sweep {bogus = 1} end,                         -- control.lua's option check
    function() f.insect {Phi = 116} end,                        -- description.lua, through helpers
    function() bad:controllable() end,                          -- C (LAPACK), called by control.lua
    function() f.eig({{1, 2, 3}}) end,                          -- C, called directly
    function() f.plot {panels = 3} end,                         -- sim.lua
    function() f.insect("paper"):attitude_model():lqr {Q = 1} end,
    function() f.derivatives_batch(f.insect("paper"), {R = {1, "x"}}) end,
  }
  for i, fn in ipairs(calls) do
    local line = debug.getinfo(fn, "S").linedefined
    local ok, e = pcall(fn)
    T.ok(not ok, "call " .. i)
    T.ok(not e:find("lua/flapdyn/", 1, true), "call " .. i .. ": " .. e)
    T.ok(e:find("^tests/lua/test_hardening%.lua:" .. line .. ": "), "call " .. i .. ": " .. e)
  end
end)

-- ------------------------------------------------ 9. option tables
test("option tables of the response, delay, Floquet, export and csv calls reject unknown keys", function()
  -- each of these ignored a misspelt option before (found by probing every
  -- documented option table with a bogus key)
  local s = f.ss {A = {{-1}}, B = {{1}}, C = {{1}}}
  local d = s:c2d(0.1)
  local A0, A1 = {{0, 1}, {-1, -1}}, {{0, 0}, {-0.5, 0}}
  local ins = f.insect("paper"):trim()
  local cases = {
    {"initial: unknown field 'm' (expected one of n)", function() s:initial({1}, 1, {m = 5}) end},
    {"step: unknown field 'x1', did you mean 'x0'?", function() s:step(1, 1, {x1 = {1}}) end},
    {"impulse: unknown field 'nn'", function() s:impulse(1, 1, {nn = 5}) end},
    {"lsim: unknown field 'methd', did you mean 'method'?", function() s:lsim({{0}, {0}}, {0, 1}, nil, {methd = "zoh"}) end},
    {"initial: unknown field 'n' (this call takes no options)", function() d:initial({1}, 5, {n = 5}) end},
    {"step: unknown field 'n' (expected one of x0)", function() d:step(1, 5, {n = 5}) end},
    {"impulse: unknown field 'n' (this call takes no options)", function() d:impulse(1, 5, {n = 5}) end},
    {"delay_margin: unknown field 'tau' (expected one of N, tau_max)", function() f.delay_margin(A0, A1, {tau = 1}) end},
    {"monodromy: unknown field 'rtl', did you mean 'rtol'?", function() f.monodromy(function() return {{-1}} end, 1, 1, {rtl = 1e-9}) end},
    {"floquet_wingbeat: unknown field 'threads'", function() f.floquet_wingbeat(ins, {threads = 2}) end},
    {"delay_roots: unknown field 'cnt'", function() f.delay_roots(A0, A1, 0.1, {cnt = 3}) end},
    {"export: unknown field 'fmt' (expected one of file, format)", function() s:export {fmt = "json"} end},
    {"csv: unknown field 'degrees' (expected one of deg)", function() s:initial({1}, 1, {n = 3}):csv {degrees = true} end},
  }
  for i, c in ipairs(cases) do
    local ok, e = pcall(c[2])
    T.ok(not ok, "case " .. i)
    T.ok(tostring(e):find(c[1], 1, true), "case " .. i .. ": " .. tostring(e))
  end
  -- and the documented options still work
  T.eq(#s:initial({1}, 1, {n = 5}).t, 5)
  T.eq(#s:step(1, 1, {n = 4, x0 = {0}}).t, 4)
  T.ok(s:lsim({{0}, {0}}, {0, 1}, nil, {method = "zoh"}) ~= nil)
  T.ok(d:step(1, 5, {x0 = {0}}) ~= nil)
end)
