-- REPL helpers: completion, help, result formatting.
local repl = flapdyn.repl

local function has(list, x)
  for _, v in ipairs(list) do if v == x then return true end end
  return false
end

test("completion of globals, fields and methods", function()
  T.ok(has(repl.complete("flapdyn.ei"), "flapdyn.eig"))
  T.ok(has(repl.complete("flapdyn.ey"), "flapdyn.eye"))
  T.ok(has(repl.complete("flap"), "flapdyn"))
  T.ok(has(repl.complete("fu"), "function"))
  _G.__cm = flapdyn.eye(2)
  T.ok(has(repl.complete("__cm:tr"), "__cm:t") == false)
  T.ok(has(repl.complete("__cm:to"), "__cm:totable"))
  _G.__cs = flapdyn.ss {A = flapdyn.eye(2)}
  T.ok(has(repl.complete("__cs:mo"), "__cs:modes"))
  T.ok(has(repl.complete("__cs:fe"), "__cs:feedback"))
  T.eq(#repl.complete("nosuchglobal.x"), 0)
  T.eq(#repl.complete("flapdyn.eig.x"), 0)
  _G.__cm, _G.__cs = nil, nil
end)

test("help finds functions, names and objects", function()
  local out = {}
  local w = io.write
  io.write = function(...) for _, v in ipairs {...} do out[#out + 1] = tostring(v) end end
  local ok, err = pcall(function()
    help(flapdyn.eig); help("eig"); help("flapdyn.ss"); help(flapdyn.ss {A = flapdyn.eye(1)})
    help("nosuch"); help()
  end)
  io.write = w
  T.ok(ok, err)
  local text = table.concat(out)
  T.ok(text:find("Eigenvalues", 1, true))
  T.ok(text:find("StateSpace:feedback", 1, true) or text:find("sys:feedback", 1, true))
  T.ok(text:find("no documentation for 'nosuch'", 1, true))
  T.ok(text:find("flapdyn.matrix", 1, true))
end)

test("result formatting", function()
  T.eq(repl.format({1, 2, a = "x"}), '{1, 2, a = "x"}')
  T.eq(repl.format("s"), "s")
  T.eq(repl.format(flapdyn.complex(1, 2)), "1+2i")
  local t = {}; t.self = t
  T.eq(repl.format(t), "{self = <cycle>}")
  T.ok(repl.format(flapdyn.eye(2)):find("Matrix 2x2", 1, true))
end)
