-- tests/lua/test_docs.lua: help and completion coverage.  Walks every public
-- function of the flapdyn table and every method of every class (tables
-- with __name reachable from flapdyn, and the method tables of the C types)
-- and checks that each (1) has documentation registered with flapdyn.doc,
-- so help() prints it, (2) is named in the Lua API man page (the fragments
-- man/lua/*.man), and (3) is offered by Tab completion.  A failure lists
-- every missing name, so whoever adds a function sees what to write.
local repl = flapdyn.repl
local docs = flapdyn._docs

-- Not part of the public surface: internals and the REPL's own machinery.
local SKIP_TABLES = {core = true, repl = true, _docs = true, _docs_by_name = true}

local function sorted_keys(t)
  local keys = {}
  for k in pairs(t) do if type(k) == "string" then keys[#keys + 1] = k end end
  table.sort(keys)
  return keys
end

local function is_public(k) return type(k) == "string" and not k:match("^_") end

-- the man page text, roff escapes removed
local function man_text()
  local parts = {}
  local p = io.popen("ls man/lua/*.man 2>/dev/null")
  for f in p:lines() do
    local fh = io.open(f)
    if fh then parts[#parts + 1] = fh:read("a"); fh:close() end
  end
  p:close()
  local s = table.concat(parts, "\n")
  s = s:gsub("\\f[BIRP]", ""):gsub("\\%-", "-"):gsub("\\e", "\\"):gsub("\\&", ""):gsub("\\ ", " ")
    :gsub("\\%(aq", "'"):gsub("\\%(dq", '"')
  return s
end

-- functions: flapdyn.<name>
local function public_functions()
  local out = {}
  for _, k in ipairs(sorted_keys(flapdyn)) do
    if is_public(k) and type(flapdyn[k]) == "function" then out[#out + 1] = k end
  end
  return out
end

-- classes: short name -> method table
local function classes()
  local out = {}
  for _, k in ipairs(sorted_keys(flapdyn)) do
    local v = flapdyn[k]
    if is_public(k) and not SKIP_TABLES[k] and type(v) == "table" then
      local named = rawget(v, "__name") ~= nil
      local cmeth = (k == "Matrix" or k == "Complex" or k == "Progress")
      if named or cmeth then out[k] = v end
    end
  end
  return out
end

local function methods(cls)
  local out = {}
  for _, k in ipairs(sorted_keys(cls)) do
    if is_public(k) and type(cls[k]) == "function" then out[#out + 1] = k end
  end
  return out
end

local function report(what, missing)
  if #missing > 0 then
    error(("%d %s:\n    %s"):format(#missing, what, table.concat(missing, "\n    ")), 0)
  end
end

test("every public function and method has help text", function()
  local missing = {}
  for _, k in ipairs(public_functions()) do
    if not docs[flapdyn[k]] then missing[#missing + 1] = "flapdyn." .. k end
  end
  for _, cname in ipairs(sorted_keys(classes())) do
    local cls = flapdyn[cname]
    for _, m in ipairs(methods(cls)) do
      if not docs[cls[m]] then missing[#missing + 1] = cname .. ":" .. m end
    end
  end
  report("functions/methods without flapdyn.doc (help() has nothing to print)", missing)
end)

test("every public function and method is in the Lua API man page", function()
  local text = man_text()
  T.ok(#text > 1000, "man/lua/*.man not found (run from the source tree)")
  local missing = {}
  for _, k in ipairs(public_functions()) do
    if not text:find("flapdyn." .. k, 1, true) then missing[#missing + 1] = "flapdyn." .. k end
  end
  for _, cname in ipairs(sorted_keys(classes())) do
    for _, m in ipairs(methods(flapdyn[cname])) do
      -- methods are written obj:name(...) (M:size(), sys:feedback(K), ...)
      if not text:find(":" .. m .. "(", 1, true) and not text:find(":" .. m .. " ", 1, true)
        and not text:find(cname .. "." .. m, 1, true) then
        missing[#missing + 1] = cname .. ":" .. m
      end
    end
  end
  report("functions/methods missing from man/lua/*.man", missing)
end)

test("Tab completion offers every public function and method", function()
  local function has(list, x)
    for _, v in ipairs(list) do if v == x then return true end end
    return false
  end
  local missing = {}
  local all = repl.complete("flapdyn.")
  for _, k in ipairs(public_functions()) do
    if not has(all, "flapdyn." .. k) then missing[#missing + 1] = "flapdyn." .. k end
  end
  -- an object of each class: a real one for the C types, else a bare table
  -- with the class as metatable (what constructors of Lua classes return)
  local samples = {Matrix = flapdyn.eye(2), Complex = flapdyn.complex(1, 2),
    Progress = flapdyn.progress and flapdyn.progress("x", 1) or nil}
  for _, cname in ipairs(sorted_keys(classes())) do
    local cls = flapdyn[cname]
    local obj = samples[cname]
    if obj == nil then
      local mt = rawget(cls, "__index") ~= nil and cls or {__index = cls}
      obj = setmetatable({}, mt)
    end
    _G.__doc_cov = obj
    local got = repl.complete("__doc_cov:")
    for _, m in ipairs(methods(cls)) do
      if not has(got, "__doc_cov:" .. m) then missing[#missing + 1] = cname .. ":" .. m end
    end
  end
  _G.__doc_cov = nil
  report("functions/methods Tab does not complete", missing)
end)

test("help() prints the registered text of every documented function", function()
  local out = {}
  local w = io.write
  io.write = function(...) for _, v in ipairs {...} do out[#out + 1] = tostring(v) end end
  local ok, err = pcall(function()
    for _, k in ipairs(public_functions()) do
      local e = docs[flapdyn[k]]
      if e then
        out = {}
        help(flapdyn[k])
        local s = table.concat(out)
        if s ~= e.text .. "\n" then error("help(flapdyn." .. k .. ") printed " .. s, 0) end
      end
    end
  end)
  io.write = w
  T.ok(ok, err)
end)
