-- flapdyn.emit: flapdyn.emit: one result table as text, CSV or JSON, with a manifest;
-- reading results back (flapdyn.read_result).
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local output = require "flapdyn.output"
local M = {}
local error = base.error -- usage errors at the user's line
local params = require "flapdyn.params"
local doc, showv = base.doc, base.showv
local ARRAY, array_len, encode, decode, jstring = output.ARRAY, output.array_len, output.encode, output.decode, output.jstring
local csvcell, csv_records, sha256, shquote = output.csvcell, output.csv_records, output.sha256, output.shquote
local fmtnum = output.fmtnum
local checkp, info = params._checkp, params._info
local run_id

local function cols2_list(cols)
  local l = {}
  for j = 1, #cols do l[j] = tostring(cols[j]) end
  return l
end

local function normalise(t)
  if type(t) ~= "table" then
    error(("flapdyn.emit: result is a %s, expected a table {name=, columns=, rows=}"):format(type(t)), 3)
  end
  local name = t.name
  if type(name) ~= "string" or not name:match("^[%w_][%w_%.%-]*$") then
    error(("flapdyn.emit: name is %s, expected a file-name-safe string (letters, digits, _ . -)")
      :format(showv(name)), 3)
  end
  local cols = t.columns
  if type(cols) ~= "table" or #cols == 0 then
    error(("flapdyn.emit: columns is %s, expected a non-empty list of names"):format(showv(cols)), 3)
  end
  local ncol = #cols
  local colset = {}
  for j = 1, ncol do
    if type(cols[j]) ~= "string" or cols[j] == "" then
      error(("flapdyn.emit: columns[%d] is %s, expected a non-empty string"):format(j, showv(cols[j])), 3)
    end
    if colset[cols[j]] then error(("flapdyn.emit: columns[%d] '%s' repeats a name"):format(j, cols[j]), 3) end
    colset[cols[j]] = j
  end
  local units = setmetatable({}, ARRAY)
  local u = t.units
  if u ~= nil and type(u) ~= "table" then
    error(("flapdyn.emit: units is a %s, expected a list parallel to columns or a table by column name")
      :format(type(u)), 3)
  end
  for j = 1, ncol do
    local x = u and (u[j] or u[cols[j]]) or ""
    if type(x) ~= "string" then
      error(("flapdyn.emit: units[%d] is %s, expected a string"):format(j, showv(x)), 3)
    end
    units[j] = x
  end
  if u then
    for k in pairs(u) do
      if type(k) == "string" and not colset[k] then
        error(("flapdyn.emit: units.%s names no column"):format(k), 3)
      elseif math.type(k) == "integer" and (k < 1 or k > ncol) then
        error(("flapdyn.emit: units[%d] is beyond the %d columns"):format(k, ncol), 3)
      end
    end
  end
  local rows = t.rows
  if type(rows) ~= "table" then
    error(("flapdyn.emit: rows is %s, expected a list of rows"):format(showv(rows)), 3)
  end
  local R = setmetatable({}, ARRAY)
  for i = 1, #rows do
    local r = rows[i]
    if type(r) ~= "table" then
      error(("flapdyn.emit: rows[%d] is %s, expected a table (a list or keyed by column)")
        :format(i, showv(r)), 3)
    end
    local row = setmetatable({n = ncol}, ARRAY)
    for j = 1, ncol do
      local v = r[j]
      if v == nil then v = r[cols[j]] end
      local tv = type(v)
      if v ~= nil and tv ~= "number" and tv ~= "string" and tv ~= "boolean" then
        error(("flapdyn.emit: rows[%d].%s is a %s, expected a number, string, boolean or nil")
          :format(i, cols[j], tv), 3)
      end
      row[j] = v
    end
    -- a cell beyond the columns would be lost: refused, naming it
    for key in pairs(r) do
      if math.type(key) == "integer" then
        if key < 1 or key > ncol then
          error(("flapdyn.emit: rows[%d][%d] is an extra cell (%s): the result has %d columns")
            :format(i, key, showv(r[key]), ncol), 3)
        end
      elseif type(key) ~= "string" or not colset[key] then
        error(("flapdyn.emit: rows[%d].%s names no column (columns: %s)")
          :format(i, tostring(key), table.concat(cols2_list(cols), ", ")), 3)
      end
    end
    R[i] = row
  end
  local cols2 = setmetatable({}, ARRAY)
  for j = 1, ncol do cols2[j] = cols[j] end
  if t.title ~= nil and type(t.title) ~= "string" then
    error(("flapdyn.emit: title is a %s, expected a string"):format(type(t.title)), 3)
  end
  if t.meta ~= nil and type(t.meta) ~= "table" then
    error(("flapdyn.emit: meta is a %s, expected a table"):format(type(t.meta)), 3)
  end
  if t.meta ~= nil then
    local ok, err = pcall(encode, t.meta, nil, 0, {}, "meta")
    if not ok then error((tostring(err):gsub("^flapdyn%.json_encode", "flapdyn.emit")), 3) end
  end
  if t.text ~= nil and type(t.text) ~= "function" and type(t.text) ~= "string" then
    error(("flapdyn.emit: text is a %s, expected a function or a string"):format(type(t.text)), 3)
  end
  return {name = name, title = t.title, columns = cols2, units = units, rows = R, meta = t.meta,
    text = t.text}
end

local render_rows = output.render_rows

-- header, "# units:", "# shard i/N run ID" (a shard), rows: the dialect of
-- output.csv; merge re-creates the unsharded text by leaving out the shard line
local function render_csv(r, shard)
  local out = {}
  if shard then
    out[1] = ("# shard %d/%d"):format(shard.i, shard.n) .. (shard.run and (" run " .. shard.run) or "")
  end
  return output.csv {header = r.columns, units = r.units, comments = out, rows = r.rows, ncol = #r.columns}
end

-- Fixed layout: one row per line; merge re-creates it byte for byte.
local function render_json(r, shard)
  local out = {"{"}
  local function field(k, v) out[#out + 1] = "  " .. jstring(k) .. ": " .. v .. "," end
  field("name", jstring(r.name))
  if r.title then field("title", jstring(r.title)) end
  field("columns", encode(r.columns))
  field("units", encode(r.units))
  if r.meta ~= nil then field("meta", encode(r.meta)) end
  if shard then field("shard", encode({i = shard.i, n = shard.n, run = shard.run})) end
  if #r.rows == 0 then out[#out + 1] = '  "rows": []'
  else out[#out + 1] = '  "rows": [\n' .. render_rows(r.rows, #r.columns, "json") .. "\n  ]" end
  out[#out + 1] = "}"
  return table.concat(out, "\n") .. "\n"
end
M._render_csv, M._render_json = render_csv, render_json

local function render_text(r)
  local w = {}
  local cells = {}
  local hdr = {}
  for j, c in ipairs(r.columns) do
    hdr[j] = r.units[j] ~= "" and (c .. " [" .. r.units[j] .. "]") or c
    w[j] = #hdr[j]
  end
  for i, row in ipairs(r.rows) do
    cells[i] = {}
    for j = 1, #r.columns do
      local v = row[j]
      local s
      if v == nil then s = ""
      elseif math.type(v) == "float" then s = ("%.6g"):format(v)
      else s = tostring(v) end
      cells[i][j] = s
      if #s > w[j] then w[j] = #s end
    end
  end
  local out = {}
  if r.title then out[#out + 1] = r.title end
  local function line(t)
    local parts = {}
    for j = 1, #r.columns do parts[j] = (" "):rep(w[j] - #t[j]) .. t[j] end
    return table.concat(parts, "  ")
  end
  out[#out + 1] = line(hdr)
  for i = 1, #cells do out[#out + 1] = line(cells[i]) end
  return table.concat(out, "\n") .. "\n"
end


local ensure_dir = output.ensure_dir

local function command_line(p, si)
  local parts = {"flapdyn", shquote(si.script)}
  for _, a in ipairs(si.argv) do parts[#parts + 1] = shquote(a) end
  return table.concat(parts, " ")
end

-- the text of the script that is running: the file, or what flapdyn read
-- from stdin (`flapdyn - ...`, kept by src/main.c); nil when unknown
local function script_text(si)
  if si.script == "-" then
    local reg = debug.getregistry()["flapdyn.stdin_script"]
    if type(reg) == "string" then return reg end
  end
  local f = io.open(si.script, "rb")
  if not f then return nil end
  local text = f:read("a")
  f:close()
  return text
end

-- the declared parameters of p as JSON values (lists as arrays)
local function param_values(p, si)
  local params = {}
  for _, name in ipairs(si.names) do
    local v = p[name]
    if type(v) == "table" then v = setmetatable({table.unpack(v)}, ARRAY) end
    params[name] = v
  end
  return params
end

-- the manifest's text; pending (the temporaries of output.commit_set)
-- marks a set not yet in place
local function manifest(p, si, r, files, texts, pending)
  local params = param_values(p, si)
  local outs = setmetatable({}, ARRAY)
  for i, f in ipairs(files) do outs[i] = f:match("[^/]*$") end
  local m = {
    flapdyn = base.version, lua = _VERSION, script = si.script, name = r.name,
    args = setmetatable({table.unpack(si.argv)}, ARRAY), command = command_line(p, si),
    parameters = params, seed = p.seed, quick = p.quick,
    shard = p.shard and {i = p.shard.i, n = p.shard.n} or nil,
    outputs = outs, rows = #r.rows, columns = r.columns, units = r.units,
    created = os.date("!%Y-%m-%dT%H:%M:%SZ"),
    script_sha256 = script_text(si) and sha256(script_text(si)) or nil,
    state = pending and "committing" or nil, pending = pending,
  }
  local sums = {}
  for i, f in ipairs(files) do sums[f:match("[^/]*$")] = sha256(texts[i]) end
  m.sha256 = sums
  return encode(m, "  ") .. "\n"
end

-- What makes the shards of one run one run: script text (a script read
-- from stdin included), parameters, seed, --quick, flapdyn version and
-- result name.  Shards whose ids differ are refused by merge (a shard run
-- with another seed, value or script would otherwise join silently).
function run_id(p, si, r)
  local params = param_values(p, si)
  local script = script_text(si)
  local key = encode({flapdyn = base.version, script = script and sha256(script) or
    si.script:match("[^/]*$"), parameters = params, seed = p.seed, quick = p.quick, name = r.name})
  return sha256(key):sub(1, 16)
end

function M.emit(p, t)
  if p ~= nil then checkp("flapdyn.emit", p) end
  local r = normalise(t)
  local si = p and info(p)
  local shard = p and p.shard
  if shard and not si.shard_range_called then
    -- every shard would hold every row, and merge would repeat them
    error(("flapdyn.emit: --shard %d/%d given, but %s never called flapdyn.shard_range(p, n): "
      .. "it cannot be split into shards (run it without --shard)"):format(shard.i, shard.n, si.script), 2)
  end
  if shard then shard = {i = shard.i, n = shard.n, run = run_id(p, si, r)} end
  if p and p.out then
    local dir = p.out
    if not ensure_dir(dir) then
      error(("flapdyn.emit: cannot create or write directory '%s' (-o)"):format(dir), 2)
    end
    local stem = dir .. "/" .. r.name .. (shard and (".shard-%d-of-%d"):format(shard.i, shard.n) or "")
    local files = {}
    if p.csv or not p.json then files[#files + 1] = {stem .. ".csv", render_csv(r, shard)} end
    if p.json then files[#files + 1] = {stem .. ".json", render_json(r, shard)} end
    local names, texts = {}, {}
    for _, f in ipairs(files) do names[#names + 1] = f[1]; texts[#texts + 1] = f[2] end
    -- the outputs and their manifest as one set (output.commit_set)
    local ok, err = output.commit_set(files, stem .. ".manifest.json", function(pending)
      return manifest(p, si, r, names, texts, pending)
    end)
    if not ok then error(("flapdyn.emit: cannot write %s"):format(tostring(err)), 2) end
    if not (p.quiet or base.quiet()) then
      io.stderr:write(("flapdyn: wrote %s\n"):format(table.concat(names, ", ")))
    end
    return names
  end
  local text
  if p and (p.csv or p.json) then
    -- a CSV or JSON stream holds one result, so that numpy, Octave, csv and
    -- json load it (flapdyn(1) OUTPUT); further results need files
    if si.stdout_result then
      error(("flapdyn.emit: result '%s' would be the second on standard output after '%s': "
        .. "--%s on standard output holds one result; write each result to its own file with -o DIR")
        :format(tostring(r.name), si.stdout_result, p.csv and "csv" or "json"), 2)
    end
    si.stdout_result = tostring(r.name)
  end
  if p and p.csv then text = render_csv(r, shard)
  elseif p and p.json then text = render_json(r, shard)
  elseif type(r.text) == "function" then
    local s = r.text(r)
    if s ~= nil then
      if type(s) ~= "string" then
        error(("flapdyn.emit: text function returned a %s, expected a string or nothing"):format(type(s)), 2)
      end
      text = s
      if text:sub(-1) ~= "\n" then text = text .. "\n" end
    end
  elseif type(r.text) == "string" then
    text = r.text:sub(-1) == "\n" and r.text or r.text .. "\n"
  else
    text = render_text(r)
  end
  if text then output.write_stdout(text, "flapdyn.emit") end
  return nil
end

function M.json_encode(v, indent)
  if indent ~= nil and type(indent) ~= "string" then
    error(("flapdyn.json_encode: indent is a %s, expected a string such as '  '"):format(type(indent)), 2)
  end
  local ok, s = pcall(encode, v, indent)
  if not ok then error(s, 2) end
  return s
end
-- ------------------------------------------------------------ reading

local csv_cells, csv_value = output.csv_cells, output.csv_value

function M.read_result(path)
  base.checkpath("flapdyn.read_result", path, "path")
  -- a set left half renamed by a kill is finished first (output.recover)
  local rok, rerr = output.recover(path)
  if not rok then error("flapdyn.read_result: " .. rerr, 2) end
  local f, ferr = io.open(path, "rb")
  if not f then error(("flapdyn.read_result: cannot open '%s': %s"):format(path, tostring(ferr)), 2) end
  local text = f:read("a")
  f:close()
  if text == nil then error(("flapdyn.read_result: cannot read '%s' (a directory?)"):format(path), 2) end
  -- the manifest beside it, when there is one (an -o run), must agree
  local mok, merr = output.check_manifest(path, text)
  if mok == nil then error("flapdyn.read_result: " .. merr, 2) end
  if text:match("^%s*{") then
    local ok, d = pcall(decode, text)
    if not ok then error(("flapdyn.read_result: %s: %s"):format(path, tostring(d)), 2) end
    if type(d) ~= "table" or type(d.columns) ~= "table" or type(d.rows) ~= "table" then
      error(("flapdyn.read_result: %s is not a flapdyn result (no columns/rows)"):format(path), 2)
    end
    return base.record(d, "Result")
  end
  local recs = csv_records(text)
  local r = {columns = setmetatable({}, ARRAY), units = setmetatable({}, ARRAY),
    rows = setmetatable({}, ARRAY)}
  -- comment records: "#" first (a string cell is always quoted, so no row
  -- starts with '#'); the header is the first other record
  local unitline, hdrk
  local data = {}
  for k, rec in ipairs(recs) do
    if rec:sub(1, 1) == "#" then
      local si_, sn, run = rec:match("^# shard (%d+)/(%d+) run (%x+)$")
      if not si_ then si_, sn = rec:match("^# shard (%d+)/(%d+)$") end
      if si_ then
        r.shard = {i = math.tointeger(tonumber(si_)), n = math.tointeger(tonumber(sn)), run = run}
      end
      if rec:match("^# units: ") then unitline = rec:sub(10) end
    elseif not hdrk then hdrk = k
    else data[#data + 1] = k end
  end
  if not hdrk then error(("flapdyn.read_result: %s has no CSV header line"):format(path), 2) end
  local hdr, herr = csv_cells(recs[hdrk])
  if not hdr then error(("flapdyn.read_result: %s: header: %s"):format(path, herr), 2) end
  local colset = {}
  for j, c in ipairs(hdr) do r.columns[j] = c[1]; r.units[j] = ""; colset[c[1]] = j end
  if unitline then  -- "a=1/s b=N m s": a new entry starts at a column name and '='
    local cur
    for tok in unitline:gmatch("%S+") do
      local name, u = tok:match("^([^=]+)=(.*)$")
      if name and colset[name] then cur = colset[name]; r.units[cur] = u
      elseif cur then r.units[cur] = r.units[cur] .. " " .. tok end
    end
  end
  local ncol = #r.columns
  for n, i in ipairs(data) do
    local cells, cerr = csv_cells(recs[i])
    if not cells then error(("flapdyn.read_result: %s: row %d (record %d): %s"):format(path, n, i, cerr), 2) end
    if #cells > ncol then
      error(("flapdyn.read_result: %s: row %d (record %d) has %d fields, expected %d: an extra cell in column %d (%s)")
        :format(path, n, i, #cells, ncol, ncol + 1, showv(cells[ncol + 1][1])), 2)
    elseif #cells < ncol then
      error(("flapdyn.read_result: %s: row %d (record %d) has %d fields, expected %d: column %d ('%s') is missing")
        :format(path, n, i, #cells, ncol, #cells + 1, r.columns[#cells + 1]), 2)
    end
    local row = setmetatable({}, ARRAY)
    for j = 1, ncol do row[j] = csv_value(cells[j]) end
    array_len[row] = ncol
    r.rows[#r.rows + 1] = row
  end
  return base.record(r, "Result")
end

function M.json_decode(s)
  local ok, v = pcall(decode, s)
  if not ok then error(v, 2) end
  return v
end


doc(M.emit, "flapdyn.emit", [==[
flapdyn.emit(p, {name =, columns = {...}, units = {...}, rows = {...},
             title =, meta = {...}, text = function(r) ... end})
  Output one result table the way the command line asked (p from
  flapdyn.params, or nil for plain text): plain text (text(r) if given -- it
  may print or return a string -- else an aligned table), --csv (header row,
  shortest round-trip numbers, units in a "# units:" comment), --json
  (fixed key order, one row per line, units as a list parallel to columns,
  NaN/inf as null).  With -o DIR writes DIR/NAME.csv and/or DIR/NAME.json
  and DIR/NAME.manifest.json (version, script, command, parameters, seed,
  shard, SHA-256 of the script and outputs) atomically, and returns the
  file names.  units is a list parallel
  to columns or a table by column name; a row is a list or keyed by column.
  A sharded run (--shard i/N) marks its output "# shard i/N run ID" (CSV)
  or "shard" (JSON; ID hashes script, parameters, seed, --quick, version,
  so merge refuses shards of different runs) and names its files
  NAME.shard-i-of-N.*.]==])
doc(M.read_result, "flapdyn.read_result", [==[
flapdyn.read_result(path) -> {name =, columns =, units =, rows =, shard =, ...}
  Read back a result written by flapdyn.emit or flapdyn merge (CSV or JSON):
  columns and units as lists, rows as lists of values (CSV: numbers, true/
  false, nan/inf, empty = nil, anything else -- or quoted -- a string).
  For sums and histograms over a merged Monte Carlo.]==])
doc(M.json_encode, "flapdyn.json_encode", [==[
flapdyn.json_encode(v [, indent]) -> string
  JSON text of v (tables with keys 1..n are arrays, others objects with
  sorted string keys; numbers at full precision; NaN/inf as null).]==])
doc(M.json_decode, "flapdyn.json_decode", [==[
flapdyn.json_decode(s) -> value
  Parse JSON text (null becomes nil); errors name the byte offset.]==])

return M
