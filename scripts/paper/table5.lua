-- scripts/paper/table5.lua: the paper's Table 5 -- eigenvalues and unit
-- eigenvectors of the closed-loop attitude matrix (Eq. 11, 6x6) with
-- k1 = k3 = k5 = 0 and k2 = k4 = k6 = k (default -1e-4).
--   flapdyn scripts/paper/table5.lua [k=-1e-4] [model=typed|paper|drosophila] [--csv | --json] [-o DIR]
-- --csv: one row per mode: mode,re,im, then re,im of each state component.
-- Paper: -161.31, -21.67, -0.16, -0.06, -7.00 (spec: -6.99), -0.46.
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
local attitude = dofile(here .. "/attitude_typed.lua")
return dofile(here .. "/modes_table.lua")(flapdyn, {
  name = "table5", default_k = -1e-4,
  title = "Table 5. Eigenvalues and eigenvectors of the system matrix, k1 = k3 = k5 = 0, k2 = k4 = k6 = %g",
  build = attitude,
})
