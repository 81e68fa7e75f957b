-- Batch robustness (issue 7 item 5): a failing point of a sweep is recorded
-- with its parameters and the error, the other points go on; stop_on_error
-- turns it into an error.  Expected values come from flapdyn.eig of the
-- closed loop assembled by hand (a second method).
local f = flapdyn

test("sweep: a non-finite point is recorded, the rest computed", function()
  local sys = f.insect("paper"):attitude_model()
  local quiet = f.quiet
  f.quiet = true
  local r = sys:sweep {gains = {k2 = {values = {-1e-4, 1e306, -1.0}}}, threads = 1}
  f.quiet = quiet
  T.eq(#r.failed, 1)
  T.eq(r.failed[1].index, 2)
  T.eq(r.failed[1].params.k2, 1e306)
  T.ok(r.failed[1].error:find("not finite", 1, true))
  T.ok(r.abscissa[2][1] ~= r.abscissa[2][1])          -- NaN row
  for j, k in pairs {[1] = -1e-4, [3] = -1} do
    local vals = sys:feedback {k2 = k}:eig(true)
    local want = -math.huge
    for _, z in ipairs(vals) do want = math.max(want, z.re) end
    T.near(r.abscissa[j][1], want, 1e-9 * math.max(1, math.abs(want)))
  end
  T.err("sweep point 2", sys.sweep, sys, {gains = {k2 = {values = {-1e-4, 1e306, -1.0}}}, stop_on_error = true})
  T.err("stop_on_error is yes, expected a boolean", sys.sweep, sys, {gains = {k2 = {-1, 0, 2}}, stop_on_error = "yes"})
end)
