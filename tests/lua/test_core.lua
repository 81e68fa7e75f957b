-- Lua API tests of the core: Matrix, Complex, eig, ss, feedback, modes.
-- Expected numbers: closed forms, the paper's Tables 5-6 and spec section 6.
local f = flapdyn

test("matrix construction, indexing, size", function()
  local M = f.matrix {{1, 2, 3}, {4, 5, 6}}
  local r, c = M:size()
  T.eq(r, 2); T.eq(c, 3); T.eq(#M, 2); T.eq(#M[1], 3)
  T.eq(M[2][3], 6); T.eq(M:get(1, 2), 2)
  M[1][1] = 10
  T.eq(M[1][1], 10)
  M:set(2, 1, -1)
  T.eq(M:get(2, 1), -1)
  T.eq(f.matrix(2, 3, 7)[2][3], 7)
  T.eq(f.eye(3)[2][2], 1); T.eq(f.eye(3)[1][2], 0)
  local Z = f.zeros(2, 4); T.eq(select(2, Z:size()), 4)
  T.eq(f.zeros(3)[3][3], 0)
  local C = f.matrix(M); C[1][1] = 0; T.eq(M[1][1], 10) -- a copy
  T.eq(M:totable()[2][2], 5); T.eq(M:row(2)[3], 6); T.eq(M:col(3)[2], 6)
  T.near(f.matrix {{3, 4}}:norm(), 5, 1e-15)
end)

test("matrix arithmetic against hand results", function()
  local A = f.matrix {{1, 2}, {3, 4}}
  local B = f.matrix {{0, 1}, {1, 0}}
  T.ok(A * B == f.matrix {{2, 1}, {4, 3}})
  T.ok(A + B == f.matrix {{1, 3}, {4, 4}})
  T.ok(A - B == f.matrix {{1, 1}, {2, 4}})
  T.ok(2 * A == f.matrix {{2, 4}, {6, 8}})
  T.ok(A * 2 == 2 * A)
  T.ok(A / 2 == f.matrix {{0.5, 1}, {1.5, 2}})
  T.ok(-A == f.matrix {{-1, -2}, {-3, -4}})
  T.ok(A:t() == f.matrix {{1, 3}, {2, 4}})
  T.ok(f.matrix {{1, 2, 3}} * f.matrix {{1}, {1}, {1}} == f.matrix {{6}})
  T.ok(tostring(A):find("Matrix 2x2", 1, true))
end)

test("matrix errors name the problem", function()
  T.err("empty table", f.matrix, {})
  T.err("row 2 has 1 elements, expected 2", f.matrix, {{1, 2}, {3}})
  -- the argument error stops before the size check divides by the column count
  T.err("row 1 is empty, expected at least one number", f.matrix, {{}})
  T.err("row 1 is empty, expected at least one number", f.eig, {{}, {}})
  T.err("element [1][2] is a string", f.matrix, {{1, "x"}})
  T.err("row 1 is a number", f.matrix, {1, 2})
  T.err("matrix expected", f.matrix, "abc")
  T.err("row index 3 out of range 1..2", function() return f.eye(2)[3] end)
  T.err("column index 0 out of range", function() return f.eye(2)[1][0] end)
  T.err("expected a finite number", function() local M = f.eye(2); M[1][1] = 0 / 0 end)
  T.err("does not conform", function() return f.matrix {{1, 2}} * f.matrix {{1, 2}} end)
  T.err("differ in size", function() return f.eye(2) + f.eye(3) end)
  T.err("arithmetic on a Matrix and a string", function() return f.eye(2) * "x" end)
  T.err("row count out of range", f.matrix, -1, 2)
  T.err("out of range", f.eye, 0)
  T.err("cannot assign", function() local M = f.eye(2); M[1] = 3 end)
end)

test("complex numbers", function()
  local z = f.complex(3, 4)
  T.eq(z.re, 3); T.eq(z.im, 4); T.eq(z:abs(), 5)
  T.near(f.complex(0, 1):arg(), math.pi / 2, 1e-15)
  T.ok(z * z:conj() == f.complex(25, 0))
  T.ok(z + 1 == f.complex(4, 4)); T.ok(1 - z == f.complex(-2, -4))
  T.ok(z / z == f.complex(1, 0)); T.ok(-z == f.complex(-3, -4))
  T.eq(tostring(f.complex(-14.046, 167.172)), "-14.046+167.172i")
  T.eq(tostring(f.complex(-1, -2)), "-1-2i")
  T.err("division by zero", function() return z / 0 end)
  T.err("complex arithmetic on a table", function() return z + {} end)
end)

test("eig: closed forms and conventions", function()
  local vals, vecs = f.eig {{0, 1}, {-1, 0}}
  T.eq(vals[1].re, 0); T.near(vals[1].im, 1, 1e-15); T.near(vals[2].im, -1, 1e-15)
  T.near(vecs[1][1].re, math.sqrt(0.5), 1e-15); T.near(vecs[1][2].im, math.sqrt(0.5), 1e-15)
  -- triangular: eigenvalues are the diagonal, ascending
  local v = f.eig({{-1, 5, 7}, {0, -3, 2}, {0, 0, 4}}, true)
  T.near(v[1].re, -3, 1e-14); T.near(v[2].re, -1, 1e-14); T.near(v[3].re, 4, 1e-14)
  -- A v = lambda v on a random matrix
  local A = f.matrix(5, 5)
  local s = 7
  for i = 1, 5 do for j = 1, 5 do s = (s * 1103515245 + 12345) % 2147483648; A[i][j] = s / 2147483648 - 0.5 end end
  vals, vecs = f.eig(A)
  for k = 1, 5 do
    for i = 1, 5 do
      local acc = f.complex(0, 0)
      for j = 1, 5 do acc = acc + A[i][j] * vecs[k][j] end
      T.near((acc - vals[k] * vecs[k][i]):abs(), 0, 1e-13)
    end
  end
end)

test("eig errors", function()
  T.err("square matrix expected, got 2 x 3", f.eig, {{1, 2, 3}, {4, 5, 6}})
  T.err("expected a finite number", f.eig, {{1, 0 / 0}, {0, 1}})
  T.err("element [2][1] is inf", f.eig, {{1, 0}, {math.huge, 1}})
  T.err("matrix expected", f.eig, nil)
  T.err("empty table", f.eig, {})
end)

local attitude = dofile("scripts/paper/attitude_typed.lua")(f)

test("open loop spectrum (spec section 6)", function()
  local m = attitude:modes()
  local want = {-161.385, -21.8222, -7.45059, 0, 0, 0}
  for k = 1, 6 do T.near(m[k].re, want[k], 1e-3); T.eq(m[k].im, 0) end
end)

-- compare unit eigenvectors up to a complex phase: |<v, w>| = 1
local function same_direction(v, w, tol)
  local dot = f.complex(0, 0)
  for i = 1, #w do dot = dot + v[i]:conj() * w[i] end
  return math.abs(dot:abs() - 1) < tol
end

test("Table 5: k2 = k4 = k6 = -1e-4", function()
  local m = attitude:feedback {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}:modes()
  -- paper order 1..6 = -161.31, -21.67, -0.16, -0.06, -7.00 (spec -6.99), -0.46
  local byval = {}
  for _, mode in ipairs(m) do byval[#byval + 1] = mode end
  local want = {-161.31, -21.67, -6.99, -0.46, -0.16, -0.06}
  for k = 1, 6 do T.near(m[k].re, want[k], 0.005 + 1e-12); T.eq(m[k].im, 0) end
  -- Table 5 eigenvectors (p, q, r, phi, theta, psi), printed to 2 decimals
  local C = f.complex
  local tab = {
    [1] = {0.59, 0, 0.80, 0, 0, -0.01}, [2] = {-0.98, 0, 0.20, 0.05, 0, -0.01},
    [3] = {0, -0.99, 0, 0, 0.14, 0}, [4] = {0, -0.42, 0, 0, 0.91, 0},
    [5] = {0.16, 0, 0, -0.99, 0, 0}, [6] = {0, 0, 0.06, 0, 0, -1.00},
  }
  for k = 1, 6 do
    local s = 0
    for i = 1, 6 do s = s + tab[k][i] * m[k].vector[i].re end
    local sign = s < 0 and -1 or 1
    for i = 1, 6 do T.near(sign * m[k].vector[i].re, tab[k][i], 0.01, ("mode %d comp %d"):format(k, i)) end
  end
  T.ok(m[1].vector.p == m[1].vector[1])
  T.ok(m[1].t_half and math.abs(m[1].t_half - math.log(2) / 161.31) < 1e-4)
end)

test("Table 6: k2 = k4 = k6 = -1", function()
  local m = attitude:feedback {k2 = -1, k4 = -1, k6 = -1}:modes()
  local want = {{-77.557, 343.694}, {-77.557, -343.694}, {-14.046, 167.172}, {-14.046, -167.172},
    {-3.725, 179.442}, {-3.725, -179.442}}
  for k = 1, 6 do T.near(m[k].re, want[k][1], 0.001); T.near(m[k].im, want[k][2], 0.001) end
  local C = f.complex
  -- Table 6 columns (paper mode 1 = -14.05, 2 = -77.56, 3 = -3.73)
  local v1 = {C(0.83, 0), C(0, 0), C(-0.54, 0.12), C(0, 0), C(0, 0), C(0, 0)}
  local v2 = {C(-0.66, 0.07), C(0, 0), C(-0.74, 0), C(0, 0), C(0, 0), C(0, 0)}
  local v3 = {C(0, 0), C(1, 0), C(0, 0), C(0, 0), C(0, 0.01), C(0, 0)}
  -- the paper prints rounded components; the phase-free match tolerance
  -- reflects 2-decimal rounding of 6 components
  T.ok(same_direction(m[3].vector, v1, 0.02), "mode -14.05")
  T.ok(same_direction(m[1].vector, v2, 0.02), "mode -77.56")
  T.ok(same_direction(m[5].vector, v3, 0.02), "mode -3.73")
  T.eq(m[1].kind, "oscillatory")
  T.near(m[3].period, 2 * math.pi / 167.172, 1e-5)
  T.near(m[3].zeta, 14.046 / math.sqrt(14.046 ^ 2 + 167.172 ^ 2), 1e-5)
  local csv = m:csv()
  T.ok(csv:match("^mode,re,im,p_re,p_im,q_re[^\n]*\n# units: re=1/s im=rad/s\n"))
  local n = 0
  for _ in csv:gmatch("\n") do n = n + 1 end
  T.eq(n, 8) -- header, units line, 6 modes
  T.ok(tostring(m):find("-14.05 ± 167.17i", 1, true))
end)

test("ss and feedback errors", function()
  T.err("field 'A' is missing", f.ss, {})
  T.err("expected a square matrix", f.ss, {A = {{1, 2}}})
  T.err("B has 1 rows, expected 2", f.ss, {A = f.eye(2), B = {{1}}})
  T.err("states has 1 names, expected 2", f.ss, {A = f.eye(2), states = {"a"}})
  T.err("repeats a name", f.ss, {A = f.eye(2), states = {"a", "a"}})
  T.err("expected a table", f.ss, 3)
  local s = f.ss {A = f.eye(2), B = {{1}, {0}}}
  T.err("K is 1x3, expected 1x2", s.feedback, s, {{1, 2, 3}})
  T.err("gain 'k1' is dPhi <- p (Eq. 9), but this model has no input dPhi", s.feedback, s, {k1 = 1})
  T.err("unknown gain 'k7'", attitude.feedback, attitude, {k7 = 1})
  T.err("nan, expected a finite number", attitude.feedback, attitude, {k2 = 0 / 0})
  T.err("no inputs", f.ss {A = f.eye(2)}.feedback, f.ss {A = f.eye(2)}, {{1, 1}})
  T.err("expected a StateSpace", s.modes, 42)
end)

test("feedback is A + B K", function()
  local s = f.ss {A = {{0, 1}, {0, 0}}, B = {{0}, {1}}}
  local cl = s:feedback {{-2, -3}}
  T.ok(cl:A() == f.matrix {{0, 1}, {-2, -3}})
  local v = cl:eig(true)   -- s^2 + 3 s + 2: -2, -1
  T.near(v[1].re, -2, 1e-14); T.near(v[2].re, -1, 1e-14)
end)

test("option and argument checks of modes, rad/deg, doc", function()
  T.err("modes: options are a number", flapdyn.modes, f.eye(2), 4)
  T.err("modes: unknown field 'bogus'", flapdyn.modes, f.eye(2), {bogus = 1})
  T.err("threshold is 2, expected a number in [0, 1]", flapdyn.modes, f.eye(2), {threshold = 2})
  T.err("rad: argument is a string", f.rad, "x")
  T.err("deg: argument is a nil", f.deg)
  T.near(f.rad(180), math.pi, 1e-15); T.near(f.deg(math.pi / 2), 90, 1e-13)
  T.err("flapdyn.doc: name is a number", f.doc, print, 3, "x")
  T.err("flapdyn.doc: text is a nil", f.doc, print, "x")
  local s = f.ss {A = {{0, 1}, {0, 0}}, B = {{0}, {1}}}
  T.err("place: options are a string", s.place, s, {-1, -2}, "x")
  T.err("place: maxiter is 0", s.place, s, {-1, -2}, {maxiter = 0})
end)

test("atomic writes: content, NUL names, no temporary left on an error", function()
  local dir = os.tmpname(); os.remove(dir); os.execute("mkdir -p " .. dir)
  local path = dir .. "/out.csv"
  T.ok(f._write_atomic(path, "a,b\n1,2\n"))
  local fh = io.open(path); T.eq(fh:read("a"), "a,b\n1,2\n"); fh:close()
  local ok, err = f._write_atomic(dir .. "/x\0y", "z")
  T.eq(ok, nil); T.ok(err:find("without NUL bytes", 1, true))
  -- an error raised while writing (as Ctrl-C's "interrupted!" would be)
  local real_open = io.open
  io.open = function(name, mode)
    local h = real_open(name, mode)
    return setmetatable({}, {__index = {
      write = function() error("interrupted!") end,
      close = function() return h:close() end}})
  end
  local pok, perr = pcall(f._write_atomic, dir .. "/half.csv", "data")
  io.open = real_open
  T.eq(pok, false); T.ok(tostring(perr):find("interrupted!", 1, true))
  local p = io.popen("ls -A " .. dir)
  local listing = p:read("a"); p:close()
  T.eq(listing, "out.csv\n")   -- neither half.csv nor a temporary
  os.execute("rm -rf " .. dir)
end)

-- The one option validator (base.check_options): an unknown key is an error
-- naming it, with the nearest known name; these four were accepted silently.
test("option tables reject unknown keys with a 'did you mean'", function()
  local A = f.matrix {{0, 1}, {-1, -1}}
  T.err("flapdyn.ss: unknown field 'staets', did you mean 'states'?", f.ss,
    {A = A, staets = {"x", "v"}})
  T.err("ode: unknown field 'metod', did you mean 'method'?", f.ode,
    function(_, x) return {-x[1]} end, {1}, 1, {metod = "rk4"})
  local sys = f.ss {A = A, B = f.matrix {{0}, {1}}}
  T.err("place: unknown field 'maxiters', did you mean 'maxiter'?", sys.place, sys,
    {f.complex(-2), f.complex(-3)}, {maxiters = 5})
  T.err("controllable: unknown field 'tl', did you mean 'tol'?", sys.controllable, sys, {tl = 1e-9})
  -- the known keys still work
  T.ok(sys:controllable {tol = 1e-9})
  T.eq(#f.ss {A = A, states = {"x", "v"}}.states, 2)
end)
