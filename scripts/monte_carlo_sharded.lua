-- scripts/monte_carlo_sharded.lua: a Monte Carlo of disturbance recovery
-- that scales out.  Each run starts the paper's insect (flapdyn.insect
-- "paper") with random body rates, uniform in [-rate_max, rate_max] rad/s,
-- and simulates the nonlinear 3-DOF rotation under the Eq. 9 feedback
-- (k2 = k4 = k6 = k) for t seconds; a row per run gives the settling time
-- and the peak attitude angles.
--
-- Run j's initial rates come from flapdyn.item_seed(p, j) alone, and the
-- runs of a shard are simulated together by flapdyn.simulate_batch (C, all
-- cores), so `--shard i/N` + `flapdyn merge` equals the single run byte for
-- byte, whatever N and the thread count.
--
--   flapdyn scripts/monte_carlo_sharded.lua runs=1000 --csv -o mc
--   parallel flapdyn scripts/monte_carlo_sharded.lua runs=10000 --csv -o mc --shard {}/8 ::: 1 2 3 4 5 6 7 8
local p = flapdyn.params {
  "Monte Carlo of recovery from random body rates (sharded with --shard i/N).",
  runs = {200, "number of runs", type = "integer", min = 1, max = 10000000},
  rate_max = {20, "largest initial body rate", unit = "rad/s", min = 0},
  k = {-1e-4, "attitude gain k2 = k4 = k6", unit = "rad/rad"},
  t = {0.5, "simulated time", unit = "s", min = 1e-3},
  preset = {"paper", "insect preset"},
}
local runs = p.quick and math.min(p.runs, 16) or p.runs
local first, last = flapdyn.shard_range(p, runs)
local n = last - first + 1

local rows = {}
if n > 0 then
  local x0 = flapdyn.matrix(n, 6)
  for j = first, last do
    math.randomseed(flapdyn.item_seed(p, j))
    for c = 1, 3 do x0[j - first + 1][c] = p.rate_max * (2 * math.random() - 1) end
  end
  local r = flapdyn.simulate_batch {
    body = flapdyn.insect(p.preset), x0 = x0, t = p.t,
    K = flapdyn.paper_gains {k2 = p.k, k4 = p.k, k6 = p.k},
  }
  for i = 1, n do
    rows[i] = {first + i - 1, x0[i][1], x0[i][2], x0[i][3], r.settle[i],
      r.peak[i][1], r.peak[i][2], r.peak[i][3]}
  end
end

flapdyn.emit(p, {
  name = "monte_carlo",
  title = ("Recovery from random rates: %d runs, |omega0_i| <= %g rad/s, k = %g, t = %g s")
    :format(runs, p.rate_max, p.k, p.t),
  columns = {"run", "p0", "q0", "r0", "settle", "peak_phi", "peak_theta", "peak_psi"},
  units = {p0 = "rad/s", q0 = "rad/s", r0 = "rad/s", settle = "s", peak_phi = "rad",
    peak_theta = "rad", peak_psi = "rad"},
  rows = rows,
})
