-- scripts/paper/table3.lua: the paper's Table 3 -- stability derivatives
-- Lp, Mq, Nr of an insect preset (default drosophila: from morphology and
-- kinematics; "paper": the published values).
--   flapdyn scripts/paper/table3.lua [preset=drosophila] [--csv | --json] [-o DIR]
-- --csv: name,value rows in SI units (N m s).
-- Paper: -7.55, -3.77, -26.55 (x 1e-12 N m s).
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
return dofile(here .. "/deriv_table.lua")(flapdyn, {
  name = "table3",
  description = "The paper's Table 3: stability derivatives Lp, Mq, Nr of an insect preset.",
  title = "Table 3. Stability derivatives",
  header = "Stability Derivatives", values = "Values (10^-12 N m s)",
  names = {"Lp", "Mq", "Nr"}, labels = {"L_p", "M_q", "N_r"},
  unit = "N m s",
  scale = 1e-12, paper = {-7.55, -3.77, -26.55},
})
