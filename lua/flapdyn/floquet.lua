-- flapdyn.floquet: periodic linear systems: monodromy matrices and Floquet multipliers.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local M = {}
local error = base.error -- usage errors at the user's line
local response = require "flapdyn.response"
local doc, isnum, argerr, call, clean = base.doc, base.isnum, base.argerr, base.call, base.clean
local fmt, matrix, ode_opts = string.format, core.matrix, response._ode_opts

----------------------------------------------------------------- Floquet
function M.monodromy(A, n, T, opts)
  if type(A) ~= "function" then argerr("monodromy", "A", A, "a function A(t) returning the n x n matrix") end
  if math.type(n) ~= "integer" or n < 1 or n > 64 then argerr("monodromy", "n", n, "an order 1..64") end
  if not isnum(T) or T <= 0 then argerr("monodromy", "T", T, "a period > 0 s") end
  opts = opts or {}
  if type(opts) ~= "table" then argerr("monodromy", "opts", opts, "a table {rtol =, atol =, method =}") end
  base.check_options("monodromy", opts, response._integ_keys, "opts")
  local wrapped = function(t)
    local M = A(t)
    local ok, m = pcall(matrix, M)
    if not ok then error(fmt("A(%g) is not a matrix: %s", t, clean(m)), 0) end
    local r, c = m:size()
    if r ~= n or c ~= n then error(fmt("A(%g) is %dx%d, expected %dx%d", t, r, c, n, n), 0) end
    local flat = {}
    for i = 1, n do for j = 1, n do flat[#flat + 1] = m[i][j] end end
    return flat
  end
  local o = ode_opts(opts)
  o.rtol, o.atol = o.rtol or 1e-12, o.atol or 1e-14
  return call("monodromy", core._monodromy, wrapped, n, T, o)
end

function M.floquet(M, T)
  if not isnum(T) or T <= 0 then argerr("floquet", "T", T, "the period > 0 s") end
  local mu = call("floquet", core.eig, M, true)
  local ex = {}
  for i, z in ipairs(mu) do
    local r = z:abs()
    if r == 0 then ex[i] = core.complex(-math.huge, 0)
    else ex[i] = core.complex(math.log(r) / T, z:arg() / T) end
  end
  return mu, base.record(ex, "FloquetExponents")
end


doc(M.monodromy, "flapdyn.monodromy", [=[
flapdyn.monodromy(A, n, T [, {rtol =, atol =}]) -> Matrix
  Monodromy matrix Phi(T) of the T-periodic linear system x' = A(t) x
  (A(t) returns an n x n matrix), integrating Phi' = A Phi, Phi(0) = I.]=])
doc(M.floquet, "flapdyn.floquet", [=[
flapdyn.floquet(M, T) -> multipliers, exponents
  Floquet multipliers (eigenvalues of the monodromy M) and characteristic
  exponents log(mu)/T (principal branch), complex numbers.]=])

return M
