-- flapdyn.merge: joining the outputs of a sharded run (`flapdyn merge`),
-- each shard verified before it is joined.
local base = require "flapdyn.base"
local M = {}
local output = require "flapdyn.output"
local emit = require "flapdyn.emit"
local params = require "flapdyn.params"
local ARRAY, encode, decode, csv_records = output.ARRAY, output.encode, output.decode, output.csv_records
local csv_cells, csv_value, array_len = output.csv_cells, output.csv_value, output.array_len
local sha256, shquote, render_json = output.sha256, output.shquote, emit._render_json
local showv = base.showv
local MAX_SHARDS = params.MAX_SHARDS

local function read_file(path)
  if base.badpath(path) then return nil, "file name " .. base.badpath(path) end
  local f, err = io.open(path, "rb")
  if not f then return nil, err end
  local s = f:read("a")
  f:close()
  if s == nil then return nil, path .. ": cannot read (a directory?)" end
  return s
end

-- "i", "n" (digits) -> i, n, or nil, message: 1 <= i <= n <= MAX_SHARDS,
-- checked on the text first (a forged 1/99999999999999999999 is no number)
local function shard_index(path, si_, sn)
  local i = #si_ <= 10 and math.tointeger(tonumber(si_))
  local n = #sn <= 10 and math.tointeger(tonumber(sn))
  if not (i and n and n >= 1 and n <= MAX_SHARDS and i >= 1 and i <= n) then
    return nil, ("%s: shard %s/%s is out of range (expected i/N with 1 <= i <= N <= %d)")
      :format(path, si_:sub(1, 24), sn:sub(1, 24), MAX_SHARDS)
  end
  return i, n
end

-- the rows of a CSV shard, each checked: as many fields as the header,
-- every unquoted cell a value of the dialect (a number, true/false,
-- nan/inf, empty) -- a row cut short or damaged is refused
local function check_csv_rows(path, recs, first, columns)
  local ncol, rows = #columns, {}
  for k = first, #recs do
    local rec, n = recs[k], k - first + 1
    if rec:sub(1, 1) == "#" then
      return nil, ("%s: row %d (record %d) is a comment line among the rows"):format(path, n, k)
    end
    local cells, cerr = csv_cells(rec)
    if not cells then return nil, ("%s: row %d (record %d): %s"):format(path, n, k, cerr) end
    if #cells ~= ncol then
      return nil, ("%s: row %d (record %d) has %d fields, expected %d (damaged or cut short)")
        :format(path, n, k, #cells, ncol)
    end
    for j, c in ipairs(cells) do
      local _, okv = csv_value(c)
      if okv == false then
        return nil, ("%s: row %d (record %d), column %d (%s): %s is not a number, quoted string, true/false or empty")
          :format(path, n, k, j, columns[j], showv(c[1]:sub(1, 40)))
      end
    end
    rows[n] = rec
  end
  return rows
end

-- the rows of a JSON shard in render_json's layout (lines "    [a, b]"),
-- each checked for its number of fields
local function check_json_body(path, body, ncol)
  local n = 0
  for line in (body .. "\n"):gmatch("([^\n]*)\n") do
    n = n + 1
    local inner = line:match("^    %[(.*)%],?$")
    local count
    if inner and not inner:find('"', 1, true) then
      count = 0
      for cell in (inner .. ", "):gmatch("(.-), ") do
        count = count + 1
        if not (cell == "null" or cell == "true" or cell == "false" or
            (tonumber(cell) and cell:match("^%-?%d"))) then count = nil; break end
      end
    elseif inner then
      local ok, row = pcall(decode, "[" .. inner .. "]")
      count = ok and type(row) == "table" and (array_len[row] or #row) or nil
    end
    if count ~= ncol then
      return nil, ("%s: row %d has %s fields, expected %d (damaged or cut short)")
        :format(path, n, count and tostring(count) or "unreadable", ncol)
    end
  end
  return n
end

-- Parse one shard's output -> {format=, shard={i,n,run}, head=, rows=|body=, nrows=}
local function parse_shard(path, text, fast)
  local first = text:match("^%s*(.)")
  if first == "{" and fast then
    -- the layout render_json writes: raw newlines occur only between its
    -- lines (strings escape theirs), so the shard line and the rows can be
    -- cut out as text, without decoding every row
    local head, si_, sn, run, rest = text:match(
      '^(%{\n.-)\n  "shard": {"i": (%d+), "n": (%d+)(.-)},\n  "rows": (.*)$')
    if run and run ~= "" then run = run:match('^, "run": "(%x+)"$') or false else run = nil end
    if run == false then return nil, "not in flapdyn's layout" end
    local body
    if rest == "[]\n}\n" then body = ""
    elseif rest then body = rest:match("^%[\n(    %[.*%])\n  %]\n}\n$") end
    if not body then return nil, "not in flapdyn's layout" end
    local i, n = shard_index(path, si_, sn)
    if not i then return nil, n, true end
    local ok, d = pcall(decode, (head:gsub(",$", "")) .. "\n}")
    if not ok or type(d) ~= "table" or type(d.columns) ~= "table" then return nil, "not in flapdyn's layout" end
    local nrows = 0
    if body ~= "" then
      local cerr
      nrows, cerr = check_json_body(path, body, #d.columns)
      if not nrows then return nil, cerr, true end
    end
    return {format = "json", fast = true, shard = {i = i, n = n, run = run}, head = head, body = body,
      nrows = nrows}
  end
  if first == "{" then
    local ok, d = pcall(decode, text)
    if not ok then return nil, path .. ": " .. tostring(d) end
    if type(d) ~= "table" or type(d.columns) ~= "table" or type(d.rows) ~= "table" then
      return nil, path .. ": not a flapdyn JSON result (no columns/rows)"
    end
    local sh = d.shard
    if type(sh) ~= "table" or type(sh.i) ~= "number" or type(sh.n) ~= "number" then
      return nil, path .. ": has no \"shard\" field (was it made with --shard i/N?)"
    end
    local i, n = shard_index(path, tostring(math.tointeger(sh.i) or sh.i), tostring(math.tointeger(sh.n) or sh.n))
    if not i then return nil, n end
    local rows, ncol = d.rows, #d.columns
    for k = 1, array_len[rows] or #rows do
      local r = rows[k]
      if type(r) ~= "table" or (array_len[r] or #r) ~= ncol then
        return nil, ("%s: row %d has %s fields, expected %d"):format(path, k,
          type(r) == "table" and tostring(array_len[r] or #r) or ("no list (" .. type(r) .. ")"), ncol)
      end
      for j = 1, ncol do
        if type(r[j]) == "table" then return nil, ("%s: row %d, column %d is not a value"):format(path, k, j) end
      end
    end
    d.rows, d.shard = nil, nil
    -- compare everything but rows and shard
    return {format = "json", shard = {i = i, n = n, run = type(sh.run) == "string" and sh.run or nil},
      head = encode(d), doc = d, rows = rows, nrows = #rows}
  end
  -- CSV: the header, comment lines ("# units:", "# shard i/N run ID"), rows;
  -- every line ends in a newline, so a file without one was cut short
  if text:sub(-1) ~= "\n" then
    return nil, path .. ": does not end in a newline: cut short (an interrupted run or a full disk?)"
  end
  local recs = csv_records(text)
  if not recs[1] or recs[1]:sub(1, 1) == "#" then
    return nil, path .. ": first line is not a CSV header (flapdyn's CSV: header, '# units:', '# shard i/N run ID', rows)"
  end
  local columns = {}
  local hc, herr = csv_cells(recs[1])
  if not hc then return nil, ("%s: header: %s"):format(path, herr) end
  for j, c in ipairs(hc) do columns[j] = c[1] end
  local head, k, shard = {recs[1]}, 2, nil
  while recs[k] and recs[k]:sub(1, 1) == "#" do
    local si_, sn, rest = recs[k]:match("^# shard (%d+)/(%d+)(.*)$")
    if si_ then
      if shard then return nil, path .. ": has two '# shard' lines" end
      local run = rest:match("^ run (%x+)$")
      if rest ~= "" and not run then return nil, ("%s: bad shard line %s"):format(path, showv(recs[k]:sub(1, 80))) end
      local i, n = shard_index(path, si_, sn)
      if not i then return nil, n end
      shard = {i = i, n = n, run = run}
    else
      head[#head + 1] = recs[k]
    end
    k = k + 1
  end
  if not shard then
    return nil, path .. ": has no '# shard i/N run ID' line after the header (was it made with --shard i/N --csv?)"
  end
  local rows, rerr = check_csv_rows(path, recs, k, columns)
  if not rows then return nil, rerr end
  return {format = "csv", shard = shard, head = table.concat(head, "\n"), headlines = head, rows = rows,
    nrows = #rows}
end

-- a manifest (NAME.manifest.json) among the files: set aside, not a result
local function is_manifest(d)
  return type(d) == "table" and d.outputs ~= nil and d.flapdyn ~= nil and d.columns ~= nil
    and type(d.rows) ~= "table"
end

-- the indices 1..n not in by, the first few named (n may be 1e9: no list of n)
local function missing_list(by, count, n)
  local have = {}
  for i in pairs(by) do have[#have + 1] = i end
  table.sort(have)
  local out, prev, k = {}, 0, 1
  while #out < 10 do
    local nxt = have[k] or n + 1
    for i = prev + 1, math.min(nxt - 1, prev + 10) do
      if #out < 10 then out[#out + 1] = ("%d/%d"):format(i, n) end
    end
    if nxt > n then break end
    prev, k = nxt, k + 1
  end
  local more = (n - count) - #out
  return table.concat(out, ", ") .. (more > 0 and (" and %d more"):format(more) or "")
end

--- merge(paths [, opts]) -> text of the joined result, manifests, shards;
--- or nil, message.  opts.no_manifest: accept shards that have no manifest
--- beside them (stdout shards); a manifest present is checked.
local function merge(paths, opts)
  opts = opts or {}
  local slow = opts.slow
  local shards, manifests = {}, {}
  for _, path in ipairs(paths) do
    -- a shard set left half renamed by a kill is finished first
    local rok, rerr = output.recover(path)
    if not rok then return nil, rerr end
    local text, err = read_file(path)
    if not text then return nil, tostring(err) end
    local s, perr, final
    if not slow and text:match("^%s*{") then s, perr, final = parse_shard(path, text, true) end
    if final then return nil, perr end
    if not s and text:match("^%s*{") then
      -- manifests beside the shards (a glob such as NAME.shard-*.json picks
      -- them up) are set aside: they describe, they are not results
      local ok, d = pcall(decode, text)
      if ok and is_manifest(d) then goto continue end
      -- a JSON result not in flapdyn's own layout (edited, re-indented):
      -- decode every file instead of cutting text
      if not slow then return merge(paths, {slow = true, no_manifest = opts.no_manifest}) end
    end
    if not s then
      s, perr = parse_shard(path, text, false)
      if not s then return nil, perr end
    end
    s.path = path
    if not s.shard.run then
      return nil, ("%s: shard %d/%d has no run id (# shard i/N run ID): cannot tell which run it belongs to")
        :format(path, s.shard.i, s.shard.n)
    end
    do -- the shard against its manifest (written beside it by -o DIR)
      local m, merr = output.check_manifest(path, text, not opts.no_manifest)
      if m == nil then
        if not opts.no_manifest and merr:find("no manifest", 1, true) then
          merr = merr .. " (shards written with -o DIR have one; merge --no-manifest accepts shards written to stdout)"
        end
        return nil, merr
      end
      if m then
        if m.rows ~= s.nrows then
          return nil, ("%s: %d rows, but its manifest says %s"):format(path, s.nrows, tostring(m.rows))
        end
        if type(m.shard) ~= "table" or m.shard.i ~= s.shard.i or m.shard.n ~= s.shard.n then
          return nil, ("%s: shard %d/%d, but its manifest says %s"):format(path, s.shard.i, s.shard.n,
            type(m.shard) == "table" and ("%s/%s"):format(tostring(m.shard.i), tostring(m.shard.n)) or "not a shard")
        end
        manifests[#manifests + 1] = m
      end
    end
    shards[#shards + 1] = s
    ::continue::
  end
  if #shards == 0 then return nil, "no shard results among the files (only manifests)" end
  local n = shards[1].shard.n
  local by = {}
  for _, s in ipairs(shards) do
    if s.format ~= shards[1].format then
      return nil, ("%s is %s but %s is %s: merge shards of one format"):format(s.path, s.format,
        shards[1].path, shards[1].format)
    end
    if s.shard.n ~= n then
      return nil, ("%s is shard %d/%d but %s is of %d shards"):format(s.path, s.shard.i, s.shard.n,
        shards[1].path, n)
    end
    if s.shard.run ~= shards[1].shard.run then
      return nil, ("%s and %s come from different runs (script, parameters, seed, --quick or flapdyn version differ)")
        :format(shards[1].path, s.path)
    end
    if by[s.shard.i] then
      return nil, ("%s and %s are both shard %d/%d"):format(by[s.shard.i].path, s.path, s.shard.i, n)
    end
    if s.head ~= shards[1].head then
      return nil, ("%s and %s have different headers (not shards of one run)"):format(shards[1].path, s.path)
    end
    by[s.shard.i] = s
  end
  if #shards < n then return nil, "missing shard(s) " .. missing_list(by, #shards, n) end
  if shards[1].format == "csv" then
    local out = {table.concat(shards[1].headlines, "\n")}
    for i = 1, n do for _, r in ipairs(by[i].rows) do out[#out + 1] = r end end
    return table.concat(out, "\n") .. "\n", manifests, shards
  end
  if shards[1].fast then
    local bodies = {}
    for i = 1, n do if by[i].body ~= "" then bodies[#bodies + 1] = by[i].body end end
    return shards[1].head .. '\n  "rows": ' ..
      (#bodies == 0 and "[]" or ("[\n" .. table.concat(bodies, ",\n") .. "\n  ]")) .. "\n}\n",
      manifests, shards
  end
  local d = shards[1].doc
  local rows = setmetatable({}, ARRAY)
  for i = 1, n do for _, r in ipairs(by[i].rows) do rows[#rows + 1] = r end end
  local ncol = #d.columns
  for _, r in ipairs(rows) do r.n = ncol end
  return render_json({name = d.name, title = d.title, columns = d.columns, units = d.units or
    setmetatable({}, ARRAY), meta = d.meta, rows = rows}, nil), manifests, shards
end
M.merge = merge

-- the merged result's manifest: the shards' run (from their first
-- manifest, --shard and -o left out of its command) and the merge
local function merged_manifest(out, text, manifests, shards, pending)
  local m = manifests[1] or {flapdyn = base.version}
  local args = setmetatable({}, ARRAY)
  local k = 1
  while m.args and k <= #m.args do
    local a = m.args[k]
    if a == "--shard" then k = k + 1
    elseif a == "-o" then k = k + 1
    elseif not (a:match("^%-%-shard=") or a:match("^%-o.")) then args[#args + 1] = a end
    k = k + 1
  end
  if m.script then
    local parts = {"flapdyn", shquote(m.script)}
    for _, a in ipairs(args) do parts[#parts + 1] = shquote(a) end
    m.args, m.command = args, table.concat(parts, " ")
  end
  local from = setmetatable({}, ARRAY)
  for _, s in ipairs(shards) do from[#from + 1] = s.path:match("[^/]*$") end
  table.sort(from)
  local rows = 0
  for _, s in ipairs(shards) do rows = rows + s.nrows end
  m.shard, m.rows = nil, rows
  m.outputs = setmetatable({out:match("[^/]*$")}, ARRAY)
  m.merged_from = from
  m.verified = #manifests == #shards and "every shard against its manifest" or "unverified shards (--no-manifest)"
  m.sha256 = {[out:match("[^/]*$")] = sha256(text)}
  m.created = os.date("!%Y-%m-%dT%H:%M:%SZ")
  m.state, m.pending = pending and "committing" or nil, pending
  return encode(m, "  ") .. "\n"
end

local merge_usage = [[
usage: flapdyn merge [-o FILE] [--no-manifest] SHARD...
  Join the outputs of a run split with --shard i/N (all N shards, CSV or
  JSON, in any order) into exactly what the unsharded run writes; to FILE
  and FILE.manifest.json (written as one set) or to stdout.  Every shard
  is verified (complete rows, run id, its manifest's row count and
  SHA-256); --no-manifest accepts shards without a manifest (written to
  stdout), a manifest present is still checked.  See flapdyn(1), SHARDING.
]]

function M.merge_main(argv)
  local out, paths, opts = nil, {}, {}
  local i, n = 1, #argv
  while i <= n do
    local a = argv[i]
    if a == "-h" or a == "--help" then output.write_stdout(merge_usage, "merge"); return 0
    elseif a == "-o" then
      out = argv[i + 1]
      if out == nil or out == "" then
        io.stderr:write("flapdyn merge: option -o needs a file name\n", merge_usage)
        return 2
      end
      i = i + 1
    elseif a:match("^%-o.") then out = a:sub(3)
    elseif a == "--no-manifest" then opts.no_manifest = true
    elseif a == "--" then
      for j = i + 1, n do paths[#paths + 1] = argv[j] end
      break
    elseif a:match("^%-.") then
      io.stderr:write(("flapdyn merge: unknown option '%s'\n"):format(a), merge_usage)
      return 2
    else paths[#paths + 1] = a end
    i = i + 1
  end
  if #paths == 0 then
    io.stderr:write("flapdyn merge: no shard files given\n", merge_usage)
    return 2
  end
  local text, err, shards = merge(paths, opts)
  if not text then
    io.stderr:write("flapdyn merge: ", err, "\n")
    return 1
  end
  local manifests = err
  if out then
    if base.badpath(out) then
      io.stderr:write(("flapdyn merge: -o %s\n"):format(base.badpath(out)))
      return 2
    end
    -- the result and its own manifest, FILE.manifest.json, as one set
    local ok, werr = output.commit_set({{out, text}}, out .. ".manifest.json", function(pending)
      return merged_manifest(out, text, manifests, shards, pending)
    end)
    if not ok then
      io.stderr:write(("flapdyn merge: cannot write %s\n"):format(tostring(werr)))
      return 1
    end
  else
    output.write_stdout(text, "merge")
  end
  return 0
end

return M
