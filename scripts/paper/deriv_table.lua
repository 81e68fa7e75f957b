-- scripts/paper/deriv_table.lua: shared body of table3.lua and table4.lua:
-- parameters, the derivatives of a preset, and output as the paper prints
-- the table (text, with the paper's values and the relative difference) or as
-- name,value rows in SI units (--csv) or JSON (--json).
return function(flapdyn, t)
  local p = flapdyn.params {t.description,
    preset = {"drosophila", "insect preset", choices = flapdyn.presets},
  }
  local ins = flapdyn.insect(p.preset)
  local d = ins:derivatives()
  local rows = {}
  for i, k in ipairs(t.names) do rows[i] = {k, d[k]} end
  flapdyn.emit(p, {
    name = t.name, columns = {"name", "value"}, units = {"", t.unit}, rows = rows,
    meta = {preset = p.preset, source = ins.source},
    text = function()
      print(("%s  (preset %s)"):format(t.title, p.preset))
      local hdr, val, pap, dif = {("%-24s"):format(t.header)}, {("%-24s"):format(t.values)},
        {("%-24s"):format("Paper")}, {("%-24s"):format("Difference")}
      for i, k in ipairs(t.names) do
        local v = d[k] / t.scale
        hdr[#hdr + 1] = ("%10s"):format(t.labels[i])
        val[#val + 1] = ("%10.4g"):format(v)
        pap[#pap + 1] = ("%10.4g"):format(t.paper[i])
        local r = 100 * (v - t.paper[i]) / math.abs(t.paper[i])
        dif[#dif + 1] = ("%9.2f%%"):format(math.abs(r) < 0.005 and 0 or r)
      end
      print(table.concat(hdr))
      print(table.concat(val))
      print(table.concat(pap))
      print(table.concat(dif))
      if d.source then
        print("(published values: " .. d.source[t.names[1]] .. ")")
      else
        print(("(from morphology and kinematics; K = %.5g kg m^2)"):format(d.K))
      end
    end,
  })
  return d
end
