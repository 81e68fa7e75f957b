-- scripts/paper/table6.lua: the paper's Table 6 -- as Table 5 with
-- k2 = k4 = k6 = -1: three oscillatory modes,
-- -14.05 +- 167.17i, -77.56 +- 343.69i, -3.73 +- 179.44i.
--   flapdyn scripts/paper/table6.lua [k=-1] [model=typed|paper|drosophila] [--csv | --json] [-o DIR]
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
local attitude = dofile(here .. "/attitude_typed.lua")
return dofile(here .. "/modes_table.lua")(flapdyn, {
  name = "table6", default_k = -1,
  title = "Table 6. Eigenvalues and eigenvectors of the system matrix, k1 = k3 = k5 = 0, k2 = k4 = k6 = %g",
  build = attitude,
})
