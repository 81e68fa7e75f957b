-- scripts/paper/gain_study.lua: the gain study of the paper's Sec. V.B.
-- Starting from Table 5 (k1 = k3 = k5 = 0, k2 = k4 = k6 = -1e-4), the
-- position gains are increased (made more negative) and flapdyn finds where
-- the modes change character: the pitch pair (Modes 5, 6) turns oscillatory
-- with the theta gain k4 (the paper prints "k6"; spec s9 item 4), then the
-- roll/yaw pairs (Modes 2, 4 and 1, 3) with k2 and k6, until all three modes
-- are oscillatory and stable, as in Table 6 (k = -1).
--   flapdyn scripts/paper/gain_study.lua [preset=paper] [n=400] [plot=locus.svg]
--                                       [--csv | --json] [-o DIR]
-- Each transition: step, gain, kind, value, re/im of the eigenvalue there,
-- and the name of the mode just past it.  Bracketed on a log grid of n
-- points, refined by Brent's method (sys:transitions).
local p = flapdyn.params {
  "The gain study of Sec. V.B: where the modes turn oscillatory as k2, k4, k6 grow.",
  preset = {"paper", "insect preset whose attitude model is studied", choices = flapdyn.presets},
  n = {400, "grid points per gain sweep (log spaced)", min = 10, max = 100000},
  kmin = {-1e-6, "smallest gain magnitude (negative)", unit = "rad/rad", max = -1e-12},
  kmax = {-1, "largest gain magnitude (negative)", unit = "rad/rad", max = -1e-12},
  plot = {"", "write a root locus of the common gain k2 = k4 = k6 to this .svg/.png file"},
}

local sys = flapdyn.insect(p.preset):attitude_model()
local K5 = {k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}
local rows = {}
local function study(step, what, spec)
  spec.from, spec.to, spec.n, spec.log = p.kmin, p.kmax, p.n, true
  local tr = sys:transitions(spec)
  for _, t in ipairs(tr) do
    rows[#rows + 1] = {step, what, t.kind, t.value, t.lambda.re, t.lambda.im, t.mode or ""}
  end
  return tr
end

-- 1. the theta gain alone (k2 = k6 = -1e-4 as in Table 5)
study(1, "k4", {gain = "k4", K = {k2 = K5.k2, k6 = K5.k6}})
-- 2. then roll and yaw: k2 and k6 together (k4 = -1, pitch already oscillatory)
study(2, "k2=k6", {gain = "k26", layout = {k26 = {{1, 4}, {2, 6}}}, K = {k4 = -1}})
-- 3. each alone, the other at -1 (which of the two pairs each gain controls)
study(3, "k2", {gain = "k2", K = {k4 = -1, k6 = -1}})
study(4, "k6", {gain = "k6", K = {k2 = -1, k4 = -1}})
-- 5. the common gain k2 = k4 = k6 = k, from Table 5's -1e-4 to Table 6's -1
study(5, "k2=k4=k6", {gain = "k", layout = {k = {{1, 4}, {2, 6}, {3, 5}}}})

local t6 = sys:feedback {k2 = -1, k4 = -1, k6 = -1}:modes()
local nosc = 0
for _, m in ipairs(t6) do if m.kind == "oscillatory" and m.stable then nosc = nosc + 1 end end

if p.plot ~= "" then
  local res = sys:sweep {gains = {k = {p.kmin, p.kmax, p.n, "log"}}, layout = {k = {{1, 4}, {2, 6}, {3, 5}}}}
  res:plot {file = p.plot, title = "root locus, k2 = k4 = k6 = k (" .. p.preset .. ")"}
  if not p.quiet then io.stderr:write("gain_study: wrote " .. p.plot .. "\n") end
end

flapdyn.emit(p, {
  name = "gain_study",
  columns = {"step", "gain", "kind", "value", "re", "im", "mode"},
  units = {"", "", "", "rad/rad", "1/s", "rad/s", ""},
  rows = rows,
  meta = {preset = p.preset, oscillatory_modes_at_k_minus_1 = nosc / 2},
  text = function()
    print(("Gain study (Sec. V.B), %s attitude model; gains made more negative from %g to %g"):format(
      p.preset, p.kmin, p.kmax))
    local titles = {
      "1. k4 alone (k2 = k6 = -1e-4): the pitch pair (Modes 5, 6) turns oscillatory",
      "2. k2 = k6 together (k4 = -1): the roll/yaw pairs (Modes 2, 4 and 1, 3)",
      "3. k2 alone (k4 = k6 = -1)",
      "4. k6 alone (k2 = k4 = -1)",
      "5. k2 = k4 = k6 = k (Table 5 -> Table 6)",
    }
    for s = 1, 5 do
      print(titles[s])
      local any = false
      for _, r in ipairs(rows) do
        if r[1] == s then
          any = true
          print(("   %-8s %-12s at %-12.5g lambda = %.4g%+.4gi  -> %s"):format(r[2], r[3], r[4], r[5], r[6], r[7]))
        end
      end
      if not any then print("   (no transition in the range)") end
    end
    print(("At k2 = k4 = k6 = -1 (Table 6): %d oscillatory stable modes."):format(nosc // 2))
  end,
})
