-- flapdyn: the Lua library, assembled from its modules.  Wraps the C core
-- (flapdyn.core) and adds the Lua-level API: defaults, units, state-space
-- objects, insects, time responses, batch output, pretty-printing.
--
-- Each module under lua/flapdyn/ returns its own table and requires what it
-- uses (HACKING.md lists where each concept lives); this file copies the
-- public functions and classes of each into the one `flapdyn` table.
-- Documentation of every public function is registered with
-- flapdyn.doc(fn, name, text), so that help(fn) at the REPL prints it (and
-- tests check that nothing public is undocumented).
local core = require "flapdyn.core"
local base = require "flapdyn.base"

local flapdyn = {}
for k, v in pairs(core) do
  if k:sub(1, 1) ~= "_" then flapdyn[k] = v end
end
flapdyn.core = core
flapdyn.version = base.version
flapdyn.doc = base.doc
flapdyn._docs, flapdyn._docs_by_name = base.docs, base.docs_by_name
flapdyn._record = base.record
flapdyn.defaults = base.defaults
do -- the library's internals that scripts and tests reach through flapdyn
  local output = require "flapdyn.output"
  flapdyn._error, flapdyn._badpath, flapdyn._checkpath = base.error, base.badpath, base.checkpath
  flapdyn._write_atomic, flapdyn._write_stdout, flapdyn._gp_quote =
    output.write_atomic, output.write_stdout, output.gp_quote
end
flapdyn.rad, flapdyn.deg = base.rad, base.deg
-- Method tables of the C types
flapdyn.Matrix, flapdyn.Complex, flapdyn.Progress = base.Matrix, base.Complex, base.Progress

-- flapdyn.quiet (set by the user or by -q) lives in this upvalue and is
-- handed to the core whenever it is assigned (core._set_quiet): the
-- binding reads no field of this table.
do
  local quiet
  setmetatable(flapdyn, {
    __index = function(_, k) if k == "quiet" then return quiet end end,
    __newindex = function(t, k, v)
      if k == "quiet" then
        quiet = v
        core._set_quiet(v)
      else
        rawset(t, k, v)
      end
    end})
end

-- set before the modules load, which require "flapdyn"
package.loaded.flapdyn = flapdyn

-- The modules whose public functions and classes are flapdyn's (their
-- helpers are local, or M._name for the library's own use, not copied:
-- only the documented _classify_mode is).
local PARTS = {"ss", "models", "sweep", "transitions", "control", "insect", "trajectory", "plot", "response",
  "rotation", "delay", "floquet", "rotation6", "params", "emit"}
for _, part in ipairs(PARTS) do
  for k, v in pairs(require("flapdyn." .. part)) do
    if k ~= "methods" and (k:sub(1, 1) ~= "_" or k == "_classify_mode") then
      if flapdyn[k] ~= nil and flapdyn[k] ~= v then
        error(("flapdyn: flapdyn.%s is defined twice (flapdyn.%s)"):format(k, part))
      end
      flapdyn[k] = v
    end
  end
end
local repl = require "flapdyn.repl"
flapdyn.repl, flapdyn.help = repl, repl.help

-- issue 14 (LTI analysis, interconnection, discrete time, frequency
-- domain): each requires "flapdyn" and the modules it uses, adds its
-- functions and methods, and returns its table
require "flapdyn.lti"
require "flapdyn.tf"
for _, mod in ipairs {"analysis", "interconnect", "dtime"} do
  flapdyn["_" .. mod] = require("flapdyn." .. mod)
end

return flapdyn
