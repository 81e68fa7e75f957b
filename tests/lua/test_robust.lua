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

test("simulate_batch and monte_carlo: a failing run is recorded, the rest go on", function()
  local ins = f.insect("paper")
  local K = {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}
  -- run 2 starts at 1e150 rad/s: the state leaves the engine's finite range
  local X0 = f.matrix {{1, 0, 0, 0, 0, 0}, {1e150, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}}
  local quiet = f.quiet
  f.quiet = true
  local r = f.simulate_batch {body = ins, x0 = X0, t = 0.5, K = K}
  f.quiet = quiet
  T.eq(#r.failed, 1); T.eq(r.failed[1].index, 2); T.eq(r.failed[1].x0[1], 1e150)
  T.ok(r.failed[1].error:find("non-finite", 1, true)); T.ok(r.failed[1].t >= 0 and r.failed[1].t < 0.5)
  T.ok(r.final[2][1] ~= r.final[2][1])
  T.ok(tostring(r):find("failed: 1 runs", 1, true))
  -- the other runs equal single runs of the same batch (a second call, no failing row)
  local one = f.simulate_batch {body = ins, x0 = f.matrix {{1, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}}, t = 0.5, K = K}
  T.eq(#one.failed, 0)
  for k = 1, 6 do
    T.near(r.final[1][k], one.final[1][k], 1e-12 * (1 + math.abs(one.final[1][k])))
    T.near(r.final[3][k], one.final[2][k], 1e-12 * (1 + math.abs(one.final[2][k])))
  end
  T.err("run 2", f.simulate_batch, {body = ins, x0 = X0, t = 0.5, K = K, stop_on_error = true})
  T.err("stop_on_error", f.simulate_batch, {body = ins, x0 = X0, t = 0.5, stop_on_error = 1})
  local mc = f.monte_carlo {body = ins, runs = 8, t = 0.1, seed = 3, K = K}
  T.eq(#mc.failed, 0)
end)
