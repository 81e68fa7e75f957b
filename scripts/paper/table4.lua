-- scripts/paper/table4.lua: the paper's Table 4 -- control derivatives
-- L_dPhi, M_barPhi, N_dTheta of an insect preset (default drosophila).
--   flapdyn scripts/paper/table4.lua [preset=drosophila] [--csv | --json] [-o DIR]
-- --csv: name,value rows in SI units (N m/rad).
-- Paper: 1.22, 1.63, 1.63 (x 1e-8 N m).
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
return dofile(here .. "/deriv_table.lua")(flapdyn, {
  name = "table4",
  description = "The paper's Table 4: control derivatives L_dPhi, M_barPhi, N_dTheta of an insect preset.",
  title = "Table 4. Control derivatives",
  header = "Control Derivatives", values = "Values (10^-8 N m)",
  names = {"L_dPhi", "M_barPhi", "N_dTheta"}, labels = {"L_dPhi", "M_barPhi", "N_dTheta"},
  unit = "N m/rad",
  scale = 1e-8, paper = {1.22, 1.63, 1.63},
})
