-- tests/lua/run.lua [file...]: run the Lua API tests (tests/lua/test_*.lua).
-- Each test file calls test(name, fn); helpers: T.eq, T.near, T.rel, T.err,
-- T.ok.  Prints "lua: N passed, N failed" and exits non-zero on failure.
local files = {}
if #arg > 0 then
  for i = 1, #arg do files[#files + 1] = arg[i] end
else
  local p = io.popen("ls tests/lua/test_*.lua 2>/dev/null")
  for f in p:lines() do files[#files + 1] = f end
  p:close()
end

local pass, fail = 0, 0
local current = "?"

T = {}
local function where() return debug.traceback("", 3):match("\n%s*([^\n]*tests/lua/[^\n]*)") or "" end

function T.ok(cond, msg)
  if not cond then error("assertion failed: " .. tostring(msg or "") , 2) end
end
function T.eq(a, b, msg)
  if a ~= b then error(("expected %s, got %s %s"):format(tostring(b), tostring(a), msg or ""), 2) end
end
function T.near(a, b, tol, msg)
  if type(a) ~= "number" or math.abs(a - b) > tol or a ~= a then
    error(("expected %.17g +- %g, got %s %s"):format(b, tol, tostring(a), msg or ""), 2)
  end
end
function T.rel(a, b, tol, msg)
  local d = math.abs(a - b) / math.max(math.abs(b), 1e-300)
  if type(a) ~= "number" or d > tol or a ~= a then
    error(("expected %.17g (rel %g), got %.17g (rel err %.3g) %s"):format(b, tol, a, d, msg or ""), 2)
  end
end
--- T.err(pattern, f, ...): f(...) must raise an error whose message contains
--- `pattern` (plain text).
function T.err(pattern, f, ...)
  local ok, msg = pcall(f, ...)
  if ok then error(("expected an error containing '%s', got success"):format(pattern), 2) end
  msg = tostring(msg)
  if not msg:find(pattern, 1, true) then
    error(("expected an error containing '%s', got '%s'"):format(pattern, msg), 2)
  end
  return msg
end

function test(name, fn)
  local ok, err = xpcall(fn, debug.traceback)
  if ok then pass = pass + 1
  else
    fail = fail + 1
    io.stderr:write(("FAIL %s: %s\n  %s\n"):format(current, name, tostring(err)))
  end
end

for _, f in ipairs(files) do
  current = f
  local chunk, err = loadfile(f)
  if not chunk then
    fail = fail + 1
    io.stderr:write(("FAIL %s: %s\n"):format(f, err))
  else
    local ok, e = xpcall(chunk, debug.traceback)
    if not ok then
      fail = fail + 1
      io.stderr:write(("FAIL %s (top level): %s\n"):format(f, e))
    end
  end
end
print(("lua: %d passed, %d failed"):format(pass, fail))
os.exit(fail == 0 and 0 or 1)
