-- flapdyn.output: the output layer: number text, JSON, CSV cells, SHA-256, atomic writes,
-- the gnuplot driver.  Every file the library writes goes through it.
local core = require "flapdyn.core"
local base = require "flapdyn.base"
local M = {}
local error = base.error -- usage errors at the user's line
local showv = base.showv


-- ------------------------------------------------------------ numbers & text

--- Shortest decimal text that reads back as exactly x ("full precision");
--- floats always carry a '.', 'e', 'inf' or 'nan' so that integer and float
--- survive a round trip.  nonfinite: what to write for NaN/inf (nil: inf/nan).
local function fmtnum(x, nonfinite)
  if math.type(x) == "integer" then return ("%d"):format(x) end
  if x ~= x or x == math.huge or x == -math.huge then
    if nonfinite then return nonfinite end
    return x ~= x and "nan" or (x > 0 and "inf" or "-inf")
  end
  local s
  -- 15 digits at least for a normal double (then %g's stripped zeros give
  -- the shortest); a subnormal carries fewer bits: from 1 digit up (5e-324)
  for p = (x ~= 0 and math.abs(x) < 2.2250738585072014e-308) and 1 or 15, 17 do
    s = ("%." .. p .. "g"):format(x)
    if tonumber(s) == x then break end
  end
  if not s:find("[%.eEn]") then s = s .. ".0" end
  return s
end
M.fmtnum_lua = fmtnum
M.fmtnum = function(x, nonfinite) return fmtnum(x, nonfinite) end

-- A user value in an error message, without running its __tostring

local function shquote(s)
  s = tostring(s)
  if s:match("^[%w%-%+%./_=:,@%%]+$") then return s end
  return "'" .. s:gsub("'", "'\\''") .. "'"
end

-- ------------------------------------------------------------ SHA-256
-- In C (src/bind/lflapdyn_batch.c), for the manifests.
M.sha256 = core._sha256

-- ------------------------------------------------------------ JSON
-- Arrays carry this metatable when decoded, so that an empty array is
-- written back as [] (and not {}).
local ARRAY = {__name = "flapdyn.json_array"}
M.ARRAY = ARRAY
-- lengths of decoded arrays (which may end in nulls, i.e. nils)
local array_len = setmetatable({}, {__mode = "k"})

local escapes = {['"'] = '\\"', ["\\"] = "\\\\", ["\b"] = "\\b", ["\f"] = "\\f",
  ["\n"] = "\\n", ["\r"] = "\\r", ["\t"] = "\\t"}
local function jstring(s)
  return '"' .. s:gsub('[%c"\\]', function(c)
    return escapes[c] or ("\\u%04x"):format(c:byte())
  end) .. '"'
end

local function is_array(t)
  if getmetatable(t) == ARRAY then return true end
  if next(t) == nil then return false end
  local n = #t
  if n == 0 then return false end
  local count = 0
  for k in pairs(t) do
    if math.type(k) ~= "integer" or k < 1 or k > n then return false end
    count = count + 1
  end
  return count == n
end

--- encode(v [, indent]): JSON text; object keys sorted; arrays of scalars on
--- one line; indent (a string) pretty-prints objects and nested arrays.
-- objects written with their keys in a given order (M.object), not sorted
local key_order = setmetatable({}, {__mode = "k"})
--- object(t, keys) -> t: encode writes t's keys in the order of keys (the
--- fixed layouts of Trajectory:json and export); keys whose value is nil
--- are left out.
function M.object(t, keys) key_order[t] = keys; return t end
--- array(t) -> t: encode writes t as an array even when empty.
function M.array(t) return setmetatable(t, ARRAY) end

--- encode(v [, indent, depth, seen, path, style]): numbers in the shortest
--- round trip (NaN/inf as null); style = {sep =, colon =} for the compact
--- layout of Trajectory:json ("," and ":" without spaces); default ", "
--- and ": ".
local function encode(v, indent, depth, seen, path, style)
  depth, seen, path = depth or 0, seen or {}, path or "value"
  local t = type(v)
  if v == nil then return "null" end
  if t == "boolean" then return tostring(v) end
  if t == "number" then return fmtnum(v, "null") end
  if t == "string" then return jstring(v) end
  if t ~= "table" then
    error(("flapdyn.json_encode: %s is a %s, expected a number, string, boolean or table")
      :format(path, t), 0)
  end
  if seen[v] then error(("flapdyn.json_encode: %s is a cycle"):format(path), 0) end
  seen[v] = true
  local nl, pad, pad1 = "", "", ""
  if indent then nl, pad, pad1 = "\n", indent:rep(depth), indent:rep(depth + 1) end
  local out
  if is_array(v) then
    local parts, nested = {}, false
    for i = 1, array_len[v] or #v do
      if type(v[i]) == "table" then nested = true end
      parts[i] = encode(v[i], indent, depth + 1, seen, ("%s[%d]"):format(path, i), style)
    end
    if #parts == 0 then out = "[]"
    elseif nested and indent then out = "[" .. nl .. pad1 .. table.concat(parts, "," .. nl .. pad1) .. nl .. pad .. "]"
    else out = "[" .. table.concat(parts, style and style.sep or ", ") .. "]" end
  else
    local keys = {}
    if key_order[v] then
      for _, k in ipairs(key_order[v]) do if v[k] ~= nil then keys[#keys + 1] = k end end
    else
      for k in pairs(v) do
        if type(k) ~= "string" then
          error(("flapdyn.json_encode: %s has a key of type %s, expected string keys")
            :format(path, type(k)), 0)
        end
        keys[#keys + 1] = k
      end
      table.sort(keys)
    end
    if #keys == 0 then out = "{}"
    else
      local parts = {}
      local colon = style and style.colon or ": "
      for i, k in ipairs(keys) do
        parts[i] = jstring(k) .. colon .. encode(v[k], indent, depth + 1, seen, path .. "." .. k, style)
      end
      if indent then out = "{" .. nl .. pad1 .. table.concat(parts, "," .. nl .. pad1) .. nl .. pad .. "}"
      else out = "{" .. table.concat(parts, style and style.sep or ", ") .. "}" end
    end
  end
  seen[v] = nil
  return out
end
M.encode = encode

--- decode(s) -> value, or raises "flapdyn.json_decode: ... at byte N".
local function decode(s)
  local pos = 1
  local function fail(msg) error(("flapdyn.json_decode: %s at byte %d"):format(msg, pos), 0) end
  local function ws() pos = s:find("[^ \t\r\n]", pos) or #s + 1 end
  local value
  local function str()
    local out = {}
    pos = pos + 1
    while true do
      local a, b = s:find('["\\%c]', pos)
      if not a then fail("unterminated string") end
      out[#out + 1] = s:sub(pos, a - 1)
      local c = s:sub(a, a)
      if c == '"' then pos = a + 1; break end
      if c ~= "\\" then pos = a; fail("control character in string") end
      local e = s:sub(a + 1, a + 1)
      local simple = ({['"'] = '"', ["\\"] = "\\", ["/"] = "/", b = "\b", f = "\f", n = "\n",
        r = "\r", t = "\t"})[e]
      if simple then out[#out + 1] = simple; pos = a + 2
      elseif e == "u" then
        local h = s:match("^%x%x%x%x", a + 2)
        if not h then pos = a; fail("bad \\u escape") end
        local cp = tonumber(h, 16)
        pos = a + 6
        if cp >= 0xD800 and cp <= 0xDBFF then
          local h2 = s:match("^\\u(%x%x%x%x)", pos)
          local lo = h2 and tonumber(h2, 16)
          if lo and lo >= 0xDC00 and lo <= 0xDFFF then
            cp = 0x10000 + (cp - 0xD800) * 0x400 + (lo - 0xDC00)
            pos = pos + 6
          end
        end
        out[#out + 1] = utf8.char(cp)
      else pos = a; fail("bad escape") end
    end
    return table.concat(out)
  end
  function value(depth)
    if depth > 200 then fail("nesting too deep") end
    ws()
    local c = s:sub(pos, pos)
    if c == "{" then
      local t = {}
      pos = pos + 1; ws()
      if s:sub(pos, pos) == "}" then pos = pos + 1; return t end
      while true do
        ws()
        if s:sub(pos, pos) ~= '"' then fail("expected a string key") end
        local k = str()
        ws()
        if s:sub(pos, pos) ~= ":" then fail("expected ':'") end
        pos = pos + 1
        t[k] = value(depth + 1)
        ws()
        c = s:sub(pos, pos)
        pos = pos + 1
        if c == "}" then return t end
        if c ~= "," then pos = pos - 1; fail("expected ',' or '}'") end
      end
    elseif c == "[" then
      local t, n = setmetatable({}, ARRAY), 0
      pos = pos + 1; ws()
      if s:sub(pos, pos) == "]" then pos = pos + 1; return t end
      while true do
        n = n + 1
        t[n] = value(depth + 1)
        ws()
        c = s:sub(pos, pos)
        pos = pos + 1
        if c == "]" then array_len[t] = n; return t end
        if c ~= "," then pos = pos - 1; fail("expected ',' or ']'") end
      end
    elseif c == '"' then return str()
    elseif s:find("^true", pos) then pos = pos + 4; return true
    elseif s:find("^false", pos) then pos = pos + 5; return false
    elseif s:find("^null", pos) then pos = pos + 4; return nil
    else
      local num = s:match("^-?%d+%.?%d*[eE]?[-+]?%d*", pos)
      local x = num and tonumber(num)
      if not x then fail(c == "" and "unexpected end of input" or ("unexpected '" .. c .. "'")) end
      pos = pos + #num
      return x
    end
  end
  if type(s) ~= "string" then
    error(("flapdyn.json_decode: argument is a %s, expected a string"):format(type(s)), 0)
  end
  local v = value(0)
  ws()
  if pos <= #s then fail("trailing text") end
  return v
end
M.decode = decode

-- ------------------------------------------------------------ CSV

-- One CSV cell of the dialect (flapdyn(1) OUTPUT): numbers as fmtnum,
-- booleans true/false, nil empty, strings always quoted (RFC 4180: '"' as
-- '""'), so that a string "1", "nan", "true" or "" reads back as a string.
-- header: a column name, quoted only when it must be (a comma, quote,
-- newline, edge space or a leading '#', which would read as a comment).
local function csvcell(v, where, header)
  local t = type(v)
  if v == nil then return "" end
  if t == "number" then return fmtnum(v) end
  if t == "boolean" then return tostring(v) end
  if t == "string" then
    if header and not (v:find('[,"\r\n]') or v:match("^%s") or v:match("%s$") or v:match("^#")) then
      return v
    end
    return '"' .. v:gsub('"', '""') .. '"'
  end
  error(("flapdyn.emit: %s is a %s, expected a number, string, boolean or nil"):format(where, t), 0)
end

-- Split CSV text into records (a quoted field may hold newlines).
local function csv_records(text)
  local recs, cur = {}, nil
  for line in text:gmatch("([^\n]*)\n?") do
    if cur then cur = cur .. "\n" .. line else cur = line end
    local _, q = cur:gsub('"', "")
    if q % 2 == 0 then recs[#recs + 1] = cur; cur = nil end
  end
  if cur then recs[#recs + 1] = cur end
  -- gmatch yields a final empty match after a trailing newline
  if recs[#recs] == "" then recs[#recs] = nil end
  return recs
end

-- cells of one CSV record: {text, quoted}
local function csv_cells(rec)
  local cells, pos, n = {}, 1, #rec
  while true do
    if rec:sub(pos, pos) == '"' then
      local buf, i = {}, pos + 1
      while true do
        local q = rec:find('"', i, true)
        if not q then return nil, "unterminated quote" end
        buf[#buf + 1] = rec:sub(i, q - 1)
        if rec:sub(q + 1, q + 1) == '"' then buf[#buf + 1] = '"'; i = q + 2
        else pos = q + 1; break end
      end
      cells[#cells + 1] = {table.concat(buf), true}
      local c = rec:sub(pos, pos)
      if c == "" then break end
      if c ~= "," then return nil, "text after a closing quote" end
      pos = pos + 1
    else
      local c = rec:find(",", pos, true)
      cells[#cells + 1] = {rec:sub(pos, (c or n + 1) - 1), false}
      if not c then break end
      pos = c + 1
    end
  end
  return cells
end

-- the value of a cell: quoted -> the string; "" -> nil; true/false;
-- nan/inf/-inf; a number; else nil, "not a value" (unquoted text is not in
-- the dialect: a damaged file)
local function csv_value(cell)
  local t, quoted = cell[1], cell[2]
  if quoted then return t end
  if t == "" then return nil end
  if t == "true" then return true elseif t == "false" then return false end
  if t == "nan" then return 0 / 0 elseif t == "inf" then return math.huge
  elseif t == "-inf" then return -math.huge end
  local x = tonumber(t)
  if x ~= nil and t:match("^[-+]?[%d.]") then return x end
  return t, false
end

M.csv_cells, M.csv_value = csv_cells, csv_value
M.shquote, M.jstring, M.csvcell, M.csv_records, M.array_len = shquote, jstring, csvcell, csv_records, array_len

-- the C versions of the hot paths (src/bind/lflapdyn_batch.c); the Lua
-- one above stays as the reference the tests compare against
if core._fmtnum then fmtnum = core._fmtnum end

-- the rows as text: in C (core._render_rows, in chunks of rows), else
-- cell by cell in Lua
local c_render = core._render_rows
M.render_rows = c_render and function(rows, ncol, fmt)
  local n, chunk = #rows, math.max(1, 65536 // ncol)
  if n <= chunk then return c_render(rows, ncol, fmt) end
  local parts = {}
  for a = 1, n, chunk do parts[#parts + 1] = c_render(rows, ncol, fmt, a, math.min(n, a + chunk - 1)) end
  return table.concat(parts, fmt == "csv" and "\n" or ",\n")
end or function(rows, ncol, fmt)
  local lines = {}
  for i, row in ipairs(rows) do
    local cells = {}
    for j = 1, ncol do
      cells[j] = fmt == "csv" and csvcell(row[j], ("rows[%d][%d]"):format(i, j)) or encode(row[j])
    end
    lines[i] = fmt == "csv" and table.concat(cells, ",") or ("    [" .. table.concat(cells, ", ") .. "]")
  end
  return table.concat(lines, fmt == "csv" and "\n" or ",\n")
end

local render_rows = M.render_rows

--- units_line(header, units) -> "# units: a=s b=N m" or nil: units a list
--- parallel to header or a table by column name; empty units left out.
function M.units_line(header, units)
  if units == nil then return nil end
  local parts = {}
  for j, c in ipairs(header) do
    local u = units[j] or units[c]
    if u ~= nil and u ~= "" then parts[#parts + 1] = c .. "=" .. u end
  end
  return #parts > 0 and ("# units: " .. table.concat(parts, " ")) or nil
end

--- csv{header =, units =, comments =, rows = [, ncol =]} -> text: the one
--- CSV writer of the library, in its one dialect (flapdyn(1) OUTPUT):
--- the header line first (so that numpy.genfromtxt(names=True) takes the
--- names from it), then "# units: col=unit ..." (units: a list parallel to
--- header or a table by name), then the comments (whole lines such as "#
--- shard i/N run ID"), then the rows: lists of cells, numbers in the
--- shortest text that reads back as the same double, strings always
--- quoted, booleans true/false, nil empty.  Rows rendered in C.  Lines
--- end in "\n".
function M.csv(t)
  local hdr = {}
  for j, c in ipairs(t.header) do hdr[j] = csvcell(c, "columns[" .. j .. "]", true) end
  local out = {table.concat(hdr, ",")}
  out[#out + 1] = M.units_line(t.header, t.units)
  for _, c in ipairs(t.comments or {}) do out[#out + 1] = c end
  local rows = t.rows
  if #rows > 0 then out[#out + 1] = render_rows(rows, t.ncol or #t.header, "csv") end
  return table.concat(out, "\n") .. "\n"
end

-- ------------------------------------------------------------ atomic write
--- tmpname(path) -> a temporary name beside path, path.tmp-<hex> (unique
--- in the process; no math.random: the user's random sequence is theirs).
local function tmpname(path)
  return ("%s.tmp-%s"):format(path, (tostring({}):match("0x(%x+)") or tostring(os.time())))
end
M.tmpname = tmpname

--- write_atomic(path, text) -> true | nil, message
--- Write text to a temporary file beside path, then rename it onto path,
--- so a reader (or a run killed half-way) never sees half a file.  Any error
--- raised meanwhile (Ctrl-C's "interrupted!" included) removes the
--- temporary before it propagates.  Shared by every writer of the library.
function M.write_atomic(path, text)
  local bad = base.badpath(path)
  if bad then return nil, "file name " .. bad end
  if type(text) ~= "string" then return nil, "text to write is a " .. type(text) end
  local tmp = tmpname(path)
  local f, err
  local ok, perr = pcall(function()
    f, err = io.open(tmp, "wb")
    if not f then return end
    local wok, werr = f:write(text)
    local cok, cerr = f:close()
    f = nil
    if not wok or not cok then err = werr or cerr; os.remove(tmp); return end
    local rok, rerr = os.rename(tmp, path)
    if not rok then err = rerr; os.remove(tmp); return end
    err = false
  end)
  if not ok then
    if f then pcall(f.close, f) end
    os.remove(tmp)
    error(perr, 0)
  end
  if err then return nil, err end
  return true
end

-- ------------------------------------------------------------ sets of files
-- A test hook: FLAPDYN_TEST_KILL_AT=k sends FLAPDYN_TEST_KILL_SIG (default
-- KILL) to this process at step k of commit_set: 1 with the temporaries
-- written, 2 with the manifest marked committing, 2 + i with file i renamed
-- (tests/cli/test_merge.sh stops a run at every step).
local function test_kill(step)
  local k = os.getenv("FLAPDYN_TEST_KILL_AT")
  if k == nil or tonumber(k) ~= step then return end
  local f = io.open("/proc/self/stat")
  local pid = f and f:read("a"):match("^(%d+)")
  if f then f:close() end
  local sig = (os.getenv("FLAPDYN_TEST_KILL_SIG") or "KILL"):match("^%u+$") or "KILL"
  if pid then os.execute("kill -" .. sig .. " " .. pid); while true do end end
end

--- manifest_path(path) -> the manifest that describes path, nil when none
--- exists: FILE.manifest.json (merge -o FILE), else the -o run's
--- STEM.manifest.json (STEM: path without its extension).
function M.manifest_path(path)
  for _, m in ipairs {path .. ".manifest.json", (path:gsub("%.[%w]+$", "")) .. ".manifest.json"} do
    local f = io.open(m, "rb")
    if f then f:close(); return m end
  end
  return nil
end

local function slurp(path)
  local f = io.open(path, "rb")
  if not f then return nil end
  local t = f:read("a")
  f:close()
  return t
end

local function dir_of(path) return path:match("^(.*/)") or "" end

-- the renames that finish a set whose manifest mpath is marked committing:
-- pending = {name = temporary, ...} (names beside mpath), the manifest's
-- own entry last; each temporary checked against sums first.  Renames
-- already done are skipped (their file must have its new SHA-256).
local function roll_forward(mpath, pending, sums)
  local dir, mname = dir_of(mpath), mpath:match("[^/]*$")
  local names = {}
  for name in pairs(pending) do if name ~= mname then names[#names + 1] = name end end
  table.sort(names)
  names[#names + 1] = mname
  for _, name in ipairs(names) do
    local tmp, target = dir .. tostring(pending[name]), dir .. name
    local text = slurp(tmp)
    if text then
      if name ~= mname and sums[name] ~= M.sha256(text) then
        return nil, ("'%s': its SHA-256 differs from the manifest's (damaged)"):format(tmp)
      end
      local ok, err = os.rename(tmp, target)
      if not ok then return nil, ("'%s': %s"):format(target, tostring(err)) end
    elseif name == mname then
      return nil, ("'%s': the final manifest '%s' is gone"):format(mpath, tmp)
    else
      local have = slurp(target)
      if not have or M.sha256(have) ~= sums[name] then
        return nil, ("'%s' is neither the new file nor is its temporary '%s' there"):format(target, tmp)
      end
    end
  end
  return true
end

--- recover(path) -> true | nil, message: when the manifest beside path is
--- marked committing (an -o run or merge -o stopped by SIGKILL or a power
--- cut while it renamed its files), finish that set: every file still
--- under its temporary name (listed in the manifest, checked against its
--- SHA-256) is renamed into place and the final manifest last, so that the
--- reader sees the new set.  true when there is nothing to do.
function M.recover(path)
  local mpath = M.manifest_path(path)
  local mt = mpath and slurp(mpath)
  if not mt or not mt:find('"committing"', 1, true) then return true end
  local ok, m = pcall(M.decode, mt)
  if not ok or type(m) ~= "table" or m.state ~= "committing" then return true end
  if type(m.pending) ~= "table" or type(m.sha256) ~= "table" then
    return nil, ("%s: its manifest '%s' is marked committing and lists no pending files"):format(path, mpath)
  end
  local rok, err = roll_forward(mpath, m.pending, m.sha256)
  if not rok then return nil, ("%s: cannot finish the interrupted set of '%s': %s"):format(path, mpath, err) end
  return true
end

--- commit_set(files, mpath, mtext) -> true | nil, message: write the
--- files ({{path, text}, ...}, all beside mpath) and their manifest mpath
--- as one set.  Every text goes to a temporary first, the final manifest's
--- too; then the manifest is replaced by one marked "state": "committing"
--- that lists the temporaries ("pending"); then the files are renamed into
--- place and the final manifest last.  Stopped before the mark, the old
--- set stands (with its manifest); after it, the new set is finished --
--- in this process on an error or signal (SIGINT, SIGTERM, SIGHUP), or by
--- the next reader (recover) after a SIGKILL.  mtext(pending) returns the
--- manifest's text: pending nil for the final one.  On an error before the
--- mark the temporaries are removed.
function M.commit_set(files, mpath, mtext)
  local dir = dir_of(mpath)
  local tmps, pending, sums, marked = {}, {}, {}, false
  local mtmp
  local function finish()
    local ok, err = roll_forward(mpath, pending, sums)
    if ok then tmps, mtmp = {}, nil end
    return ok, err
  end
  local ok, res, err = pcall(function()
    for i, f in ipairs(files) do
      local bad = base.badpath(f[1])
      if bad then return nil, ("'%s': file name %s"):format(tostring(f[1]), bad) end
      if dir_of(f[1]) ~= dir then return nil, ("'%s' is not beside its manifest '%s'"):format(f[1], mpath) end
      local t = tmpname(f[1])
      tmps[i] = t
      local h, oerr = io.open(t, "wb")
      if not h then return nil, ("'%s': %s"):format(f[1], tostring(oerr)) end
      local wok, werr = h:write(f[2])
      local cok, cerr = h:close()
      if not (wok and cok) then return nil, ("'%s': %s"):format(f[1], tostring(werr or cerr)) end
      pending[f[1]:match("[^/]*$")] = t:match("[^/]*$")
      sums[f[1]:match("[^/]*$")] = M.sha256(f[2])
    end
    mtmp = tmpname(mpath)
    local h, oerr = io.open(mtmp, "wb")
    if not h then return nil, ("'%s': %s"):format(mpath, tostring(oerr)) end
    local wok, werr = h:write(mtext(nil))
    local cok, cerr = h:close()
    if not (wok and cok) then return nil, ("'%s': %s"):format(mpath, tostring(werr or cerr)) end
    pending[mpath:match("[^/]*$")] = mtmp:match("[^/]*$")
    test_kill(1)
    local aok, aerr = M.write_atomic(mpath, mtext(pending))
    if not aok then return nil, ("'%s': %s"):format(mpath, tostring(aerr)) end
    marked = true
    test_kill(2)
    for i, f in ipairs(files) do
      local rok, rerr = os.rename(tmps[i], f[1])
      if not rok then return nil, ("'%s': %s"):format(f[1], tostring(rerr)) end
      tmps[i] = false
      test_kill(2 + i)
    end
    return finish()
  end)
  if marked and (not ok or not res) then
    -- past the mark: the new set is finished, whatever stopped us (an
    -- interrupt is raised again after it); a failure leaves the committing
    -- manifest and its temporaries, which readers refuse (or recover)
    local fok, ferr = finish()
    if not fok and ok then
      return nil, (ferr == err and err or (err .. "; " .. ferr)) .. " (the set is left marked committing)"
    end
  elseif not marked then
    for _, t in ipairs(tmps) do if t then os.remove(t) end end
    if mtmp then os.remove(mtmp) end
  end
  if not ok then error(res, 0) end
  if not res then return nil, err end
  return true
end

--- check_manifest(path, text [, required]) -> manifest | false, or nil,
--- message: path's text against the manifest beside it (manifest_path):
--- refused when the manifest is marked committing (an interrupted -o
--- run), does not list path, or its SHA-256 differs.  false when there is
--- no manifest (an error when required).
function M.check_manifest(path, text, required)
  local mpath = M.manifest_path(path)
  local f = mpath and io.open(mpath, "rb")
  local mt = f and f:read("a")
  if f then f:close() end
  if not mt then
    if required then
      return nil, ("%s: no manifest (%s) to verify it against"):format(path,
        (path:gsub("%.[%w]+$", "")) .. ".manifest.json")
    end
    return false
  end
  local ok, m = pcall(decode, mt)
  if not ok or type(m) ~= "table" or type(m.sha256) ~= "table" then
    return nil, ("%s: its manifest '%s' is not a flapdyn manifest%s"):format(path, mpath,
      ok and "" or (" (" .. tostring(m) .. ")"))
  end
  if m.state == "committing" then
    return nil, ("%s: its manifest '%s' is marked committing: the run that wrote them was interrupted (rerun it)")
      :format(path, mpath)
  end
  local base_name = path:match("[^/]*$")
  local want = m.sha256[base_name]
  if want == nil then
    return nil, ("%s: its manifest '%s' does not list '%s'"):format(path, mpath, base_name)
  end
  local have = M.sha256(text)
  if have ~= want then
    return nil, ("%s: SHA-256 %s differs from its manifest's %s (damaged, cut short or from another run)")
      :format(path, have, tostring(want))
  end
  return m
end

--- write_file(fname, path, text [, what]) -> path: write_atomic, its
--- failure raised as "<fname>: cannot write '<path>': <reason>" at the
--- user's line (what: the argument's name in the message, default "path").
function M.write_file(fname, path, text, what)
  local bad = base.badpath(path)
  if bad then base.uerror(("%s: %s %s"):format(fname, what or "path", bad)) end
  local ok, err = M.write_atomic(path, text)
  if not ok then base.uerror(("%s: cannot write '%s': %s"):format(fname, path, tostring(err))) end
  return path
end

--- write_stdout(text [, what]): write and flush standard output, raising
--- "<what>: write error on standard output: <reason>" when that fails (a
--- full disk, /dev/full), at the user's line.  The one place the library
--- writes results to stdout.
function M.write_stdout(text, what)
  local out = io.output() -- standard output unless a caller redirected it
  local ok, err = out:write(text)
  if ok then ok, err = out:flush() end
  if not ok then
    base.error(("%s: write error on standard output: %s"):format(what or "write", tostring(err)), 3)
  end
  return true
end

--- ensure_dir(dir) -> true | nil: dir exists and takes files (mkdir -p if not).
function M.ensure_dir(dir)
  local probe = dir .. "/.flapdyn-probe." .. (tostring({}):match("0x(%x+)") or "x")
  local f = io.open(probe, "wb")
  if f then f:close(); os.remove(probe); return true end
  os.execute("mkdir -p " .. M.shquote(dir) .. " 2>/dev/null")
  f = io.open(probe, "wb")
  if f then f:close(); os.remove(probe); return true end
  return nil
end

-- ------------------------------------------------------------ gnuplot
--- gp_quote(s) -> a gnuplot string expression for s, the one quoting of
--- every gnuplot script the library writes.  Single quotes (no backquote
--- substitution, no escapes); a newline, which would end the command and
--- let the next line run (`!cmd` is a shell escape), becomes the
--- concatenation 'a'."\n".'b', and a quote 'a'."'".'b' (gnuplot's '' is
--- misread at the start of a string); other control characters (NUL, CR,
--- tab, ...) become spaces.
local gp_special = {["\n"] = "'.\"\\n\".'", ["'"] = "'.\"'\".'"}
function M.gp_quote(s)
  s = tostring(s):gsub("[%c']", function(c) return gp_special[c] or " " end)
  return "'" .. s .. "'"
end


--- gnuplot(fname, build, file) -> file | text: the one gnuplot driver.
--- build(out) returns the script, given out, the quoted name gnuplot is to
--- write ("set output " .. out).  With file the picture is written beside
--- it and renamed onto it (a reader never sees half a picture); without
--- file the (dumb) terminal's text is returned.  Failures raise
--- "<fname>: gnuplot ..." at the user's line, the temporaries removed.
function M.gnuplot(fname, build, file)
  local ok = os.execute("command -v gnuplot >/dev/null 2>&1")
  if not (ok == true or ok == 0) then
    base.uerror(fname .. ": gnuplot was not found on PATH (Debian: apt-get install gnuplot-nox)")
  end
  local out = file and tmpname(file) or os.tmpname()
  -- os.tmpname() creates the file; gnuplot creates it again
  if not file then os.remove(out) end
  local script = build(M.gp_quote(out))
  local sf = os.tmpname()
  local f = io.open(sf, "w")
  local wok = f and f:write(script)
  local cok = f and f:close()
  if not (wok and cok) then
    os.remove(sf)
    base.uerror(fname .. ": cannot write the gnuplot script to " .. sf)
  end
  local ef = os.tmpname()
  ok = os.execute(("gnuplot %s 2>%s"):format(sf, ef))
  os.remove(sf)
  local eh = io.open(ef)
  local errtext = eh and eh:read("a") or ""
  if eh then eh:close() end
  os.remove(ef)
  if not (ok == true or ok == 0) then
    os.remove(out)
    base.uerror(fname .. ": gnuplot failed: " .. errtext:sub(1, 500))
  end
  if file then
    local rok, rerr = os.rename(out, file)
    if not rok then
      os.remove(out)
      base.uerror(("%s: cannot rename to '%s': %s"):format(fname, file, tostring(rerr)))
    end
    return file
  end
  local rf = io.open(out)
  local text = rf and rf:read("a") or ""
  if rf then rf:close() end
  os.remove(out)
  return text
end

return M
