-- scripts/paper/all.lua: reproduce the paper's tables and figures in turn
-- (what `make demo` runs).  Each part is its own script in this directory;
-- run them one by one for their options (--csv, --json, -o DIR, --help).
local here = (arg and arg[0] or ""):match("^(.*)/") or "."
local parts = {
  {"table3.lua", "Table 3: stability derivatives"},
  {"table4.lua", "Table 4: control derivatives"},
  {"table5.lua", "Table 5: closed loop, k2 = k4 = k6 = -1e-4"},
  {"table6.lua", "Table 6: closed loop, k2 = k4 = k6 = -1"},
  {"gain_study.lua", "Sec. V.B: gains at which the modes turn oscillatory"},
  {"fig3.lua", "Fig. 3: passive body rotation"},
}
local extra = {}
for i = 1, #arg do extra[#extra + 1] = arg[i] end
for _, part in ipairs(parts) do
  local path = here .. "/" .. part[1]
  local f = io.open(path)
  if f then
    f:close()
    print(("==== %s  (%s)"):format(part[2], path))
    local saved = arg
    arg = {[0] = path, table.unpack(extra)}
    dofile(path)
    arg = saved
    print()
  end
end
