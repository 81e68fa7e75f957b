-- scripts/paper/modes_table.lua: shared body of table5.lua and table6.lua:
-- parameters, closed loop with the Eq. 9 P-control layout, and output as the
-- paper's table (text), one CSV row per mode, or JSON.
return function(flapdyn, t)
  local p = flapdyn.params {
    k = {t.default_k, "position gain k2 = k4 = k6", unit = "rad/rad"},
    k1 = {0, "roll-rate gain k1", unit = "rad/(rad/s)"},
    k3 = {0, "pitch-rate gain k3", unit = "rad/(rad/s)"},
    k5 = {0, "yaw-rate gain k5", unit = "rad/(rad/s)"},
    model = {"typed", "'typed' (Eq. 1 and Tables 3-4 as printed, typed into attitude_typed.lua) or an insect preset (paper, drosophila) through ins:attitude_model()"},
  }
  local open_loop
  if p.model == "typed" then
    open_loop = t.build(flapdyn)
  else
    local ok, ins = pcall(flapdyn.insect, p.model)
    if not ok then
      io.stderr:write("flapdyn: model=", p.model, ": ", tostring(ins), "\n")
      os.exit(2)
    end
    open_loop = ins:attitude_model()
  end
  local sys = open_loop:feedback {k1 = p.k1, k2 = p.k, k3 = p.k3, k4 = p.k, k5 = p.k5, k6 = p.k}
  local modes = sys:modes()
  local columns, units = {"mode", "re", "im"}, {"", "1/s", "rad/s"}
  for _, s in ipairs(modes.states) do
    columns[#columns + 1] = s .. "_re"; units[#units + 1] = ""
    columns[#columns + 1] = s .. "_im"; units[#units + 1] = ""
  end
  local rows = {}
  for k, m in ipairs(modes) do
    local row = {k, m.re, m.im}
    for i = 1, #modes.states do
      row[#row + 1] = m.vector[i].re
      row[#row + 1] = m.vector[i].im
    end
    rows[k] = row
  end
  flapdyn.emit(p, {
    name = t.name, columns = columns, units = units, rows = rows,
    text = function()
      print(t.title:format(p.k))
      print(modes)
    end,
  })
  return modes
end
