-- tests/lua/test_csv_units.lua: the '# units:' line of Modes:csv and
-- Sweep:csv (issue 16: one CSV dialect), and their numbers against the
-- closed-form eigenvalues of 2x2 systems:
--   A = [0 1; -4+k -0.4]: lambda = -0.2 +- i sqrt(3.96 - k)  (trace -0.4,
--       determinant 4 - k);
--   Ad = diag(0.5 + k, 0.25) (dt = 0.1): z = 0.5 + k and 0.25; the modes of
--       diag(0.5, 0.25) are s = ln(z)/dt (flapdyn.modes' continuous ones).

-- lines of a CSV text: header cells, units line, rows of numbers
local function parse(text)
  local lines = {}
  for l in text:gmatch("([^\n]*)\n") do lines[#lines + 1] = l end
  local function cells(l)
    local c = {}
    for x in (l .. ","):gmatch("([^,]*),") do c[#c + 1] = x end
    return c
  end
  local rows = {}
  for i = 3, #lines do
    local r = {}
    for j, x in ipairs(cells(lines[i])) do r[j] = tonumber(x) end
    rows[#rows + 1] = r
  end
  return cells(lines[1]), lines[2], rows
end

local function osc(k) return flapdyn.ss {A = {{0, 1}, {-4 + k, -0.4}}, B = {{0}, {1}},
  states = {"x", "v"}, inputs = {"u"}, state_units = {"m", "m/s"}, input_units = {"N"}} end

test("Modes:csv: header first, then # units: re=1/s im=rad/s; values closed form", function()
  local h, u, rows = parse(osc(0):modes():csv())
  T.eq(table.concat(h, ","), "mode,re,im,x_re,x_im,v_re,v_im")
  T.eq(u, "# units: re=1/s im=rad/s")
  T.eq(#rows, 2)
  local w = math.sqrt(3.96)
  T.near(rows[1][2], -0.2, 1e-14); T.near(rows[2][2], -0.2, 1e-14)
  T.near(math.abs(rows[1][3]), w, 1e-14); T.near(rows[1][3] + rows[2][3], 0, 1e-14)
end)

test("Modes:csv of a discrete model: s = ln(z)/dt, still in 1/s", function()
  local d = flapdyn.ss {A = {{0.5, 0}, {0, 0.25}}, dt = 0.1}
  local _, u, rows = parse(d:modes():csv())
  T.eq(u, "# units: re=1/s im=rad/s")
  local re = {rows[1][2], rows[2][2]}
  table.sort(re)
  T.rel(re[1], math.log(0.25) / 0.1, 1e-12); T.rel(re[2], math.log(0.5) / 0.1, 1e-12)
end)

test("Sweep:csv: gain in input/state units, eigenvalues in 1/s and rad/s", function()
  local sys = osc(0)
  local text = sys:sweep {gains = {u_x = {values = {-1, 0, 1}}, u_v = {values = {0}}}}:csv()
  local h, u, rows = parse(text)
  T.eq(table.concat(h, ","), "u_v,u_x,abscissa,re1,im1,re2,im2")
  T.eq(u, "# units: u_v=N/(m/s) u_x=N/m abscissa=1/s re1=1/s im1=rad/s re2=1/s im2=rad/s")
  T.eq(#rows, 3)
  for i, k in ipairs {-1, 0, 1} do
    local r = rows[i]
    T.eq(r[2], k)
    T.near(r[3], -0.2, 1e-13, "abscissa")
    T.near(r[4], -0.2, 1e-13); T.near(r[6], -0.2, 1e-13)
    T.near(math.abs(r[5]), math.sqrt(3.96 - k), 1e-13, "k=" .. k)
    T.near(r[5] + r[7], 0, 1e-13)
  end
end)

test("Sweep:csv of a discrete model: z dimensionless ('1')", function()
  local d = flapdyn.ss {A = {{0.5, 0}, {0, 0.25}}, B = {{1}, {0}}, dt = 0.1}
  local h, u, rows = parse(d:sweep {gains = {K1_1 = {values = {0, 0.1}}}}:csv())
  T.eq(table.concat(h, ","), "K1_1,abscissa,re1,im1,re2,im2")
  -- no units on the model: the gain column is left out of the line
  T.eq(u, "# units: abscissa=1 re1=1 im1=1 re2=1 im2=1")
  for i, k in ipairs {0, 0.1} do
    local z = {rows[i][3], rows[i][5]}
    table.sort(z)
    T.near(z[1], 0.25, 1e-14); T.near(z[2], 0.5 + k, 1e-14)
    T.near(rows[i][2], 0.5 + k, 1e-14, "abscissa = max re")
  end
end)

test("Sweep:csv: unknown units left out (parameters, mixed layout gains)", function()
  local sys = osc(0)
  -- a layout gain over K(1,1) (N/m) and K(1,2) (N/(m/s)): no one unit
  local text = sys:sweep {gains = {g = {values = {0, 1}}}, layout = {g = {{1, 1}, {1, 2}}}}:csv()
  local _, u = parse(text)
  T.eq(u, "# units: abscissa=1/s re1=1/s im1=rad/s re2=1/s im2=rad/s")
  -- a layout gain whose entries share one unit keeps it
  _, u = parse(sys:sweep {gains = {g = {values = {0}}}, layout = {g = {{1, 1, 2}}}}:csv())
  T.eq(u, "# units: g=N/m abscissa=1/s re1=1/s im1=rad/s re2=1/s im2=rad/s")
  -- A + p D: p has no unit the library knows
  local h, pu, rows = parse(sys:sweep {params = {p = {direction = {{0, 0}, {1, 0}}, values = {1}}}}:csv())
  T.eq(h[1], "p")
  T.eq(pu, "# units: abscissa=1/s re1=1/s im1=rad/s re2=1/s im2=rad/s")
  T.near(math.abs(rows[1][4]), math.sqrt(2.96), 1e-13)
end)
