-- scripts/sweep_example.lua: a small gain sweep with a Monte Carlo on the
-- aerodynamic damping -- the pattern for sweeps that scale out.
--
-- For n attitude gains k = k2 = k4 = k6 spaced logarithmically from kmin to
-- kmax, and `trials` random perturbations of the paper's attitude model
-- (each nonzero entry of A and B scaled by 1 + spread * U(-1, 1)), close the
-- loop (Eq. 9) and record the largest real part of the eigenvalues.
-- Item j = (gain - 1) * trials + trial; its random numbers come from
-- flapdyn.item_seed(p, j), so a run split with --shard i/N and joined with
-- `flapdyn merge` equals the unsharded run byte for byte.
--
--   flapdyn scripts/sweep_example.lua n=20 trials=10 --csv
--   for i in 1 2 3 4; do flapdyn scripts/sweep_example.lua --csv --shard $i/4 > s$i.csv; done
--   flapdyn merge --no-manifest s1.csv s2.csv s3.csv s4.csv > all.csv
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
local p = flapdyn.params {
  "Gain sweep with a Monte Carlo over the aerodynamic damping (a sharding example).",
  kmin = {-1e-5, "first gain k2 = k4 = k6", unit = "rad/rad", max = 0},
  kmax = {-1, "last gain", unit = "rad/rad", max = 0},
  n = {12, "number of gains (log-spaced)", type = "integer", min = 1, max = 100000},
  trials = {5, "random models per gain (1 = the nominal model only)", type = "integer", min = 1,
    max = 100000},
  spread = {0.2, "relative spread of each A, B entry", min = 0, max = 1},
}
local n, trials = p.n, p.trials
if p.quick then n, trials = math.min(n, 4), math.min(trials, 2) end

local nominal = dofile(here .. "/paper/attitude_typed.lua")(flapdyn)
local A0, B0 = nominal:A(), nominal:B()

local function gain(g)
  if g == 1 then return p.kmin elseif g == n then return p.kmax end
  -- log spacing of the magnitudes (both negative, or zero handled linearly)
  if p.kmin < 0 and p.kmax < 0 then
    local a, b = math.log(-p.kmin), math.log(-p.kmax)
    return -math.exp(a + (b - a) * (g - 1) / (n - 1))
  end
  return p.kmin + (p.kmax - p.kmin) * (g - 1) / (n - 1)
end

local function perturbed(M, spread)
  local r, c = M:size()
  local out = flapdyn.matrix(r, c)
  for i = 1, r do
    for j = 1, c do
      local x = M[i][j]
      if x ~= 0 then x = x * (1 + spread * (2 * math.random() - 1)) end
      out[i][j] = x
    end
  end
  return out
end

local total = n * trials
local first, last = flapdyn.shard_range(p, total)
local bar = flapdyn.progress("sweep", last - first + 1)
local rows = {}
for j = first, last do
  local g, t = (j - 1) // trials + 1, (j - 1) % trials + 1
  local k = gain(g)
  local A, B = A0, B0
  if t > 1 and p.spread > 0 then   -- trial 1 is the nominal model
    math.randomseed(flapdyn.item_seed(p, j))
    A, B = perturbed(A0, p.spread), perturbed(B0, p.spread)
  end
  local sys = flapdyn.ss {A = A, B = B, states = nominal.states, inputs = nominal.inputs}
  local vals = sys:feedback {k2 = k, k4 = k, k6 = k}:eig(true)
  local maxre = -math.huge
  for _, z in ipairs(vals) do maxre = math.max(maxre, z.re) end
  rows[#rows + 1] = {j, g, t, k, maxre, maxre < 0}
  bar:step()
end
bar:done()

flapdyn.emit(p, {
  name = "sweep", title = ("Largest closed-loop real part, %d gains x %d models (spread %g)")
    :format(n, trials, p.spread),
  columns = {"item", "gain", "trial", "k", "max_re", "stable"},
  units = {k = "rad/rad", max_re = "1/s"},
  rows = rows,
})
