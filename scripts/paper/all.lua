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
-- all.lua has no parameters of its own: --help lists the common options,
-- --quick and -q are passed on to every part.
local p = flapdyn.params {}
local extra = {}
if p.quick then extra[#extra + 1] = "--quick" end
if p.quiet then extra[#extra + 1] = "-q" end
if p.csv or p.json or p.out or p.shard then
  io.stderr:write("flapdyn: all.lua prints the tables as text; run each script for --csv, --json, -o\n")
  os.exit(2)
end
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
