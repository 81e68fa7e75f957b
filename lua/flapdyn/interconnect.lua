-- flapdyn.interconnect: series, parallel, feedback of two systems, append
-- and connection by signal names.  Every one is the same operation: append
-- the systems (block diagonal, names made unique), then close the static
-- interconnection u = E r + H y (r the external inputs, y all outputs)
-- and select the external outputs z = S y:
--   F = I - H D,  A_cl = A + B F^-1 H C,  B_cl = B F^-1 E,
--   C_cl = S (C + D F^-1 H C),  D_cl = S D F^-1 E
-- (F singular: an algebraic loop without a solution, an error).
--
-- A module: it requires what it uses, adds its functions to flapdyn and
-- flapdyn.StateSpace and returns them.
local flapdyn = require "flapdyn"

local core = flapdyn.core
local matrix = flapdyn.matrix
local StateSpace = flapdyn.StateSpace
local doc = flapdyn.doc
local checksys = require("flapdyn.ss")._checksys
local checkspec = require("flapdyn.base").check_options
local show = require("flapdyn.base").showv

local error = require("flapdyn.base").error -- usage errors at the user's line

local M = {}

local isnum = require("flapdyn.base").isnum

local function need_sys(fname, what, s)
  if getmetatable(s) ~= StateSpace then
    error(("%s: %s is a %s, expected a StateSpace"):format(fname, what, type(s)), 3)
  end
  if s.m == 0 then error(("%s: %s has no inputs (B is missing)"):format(fname, what), 3) end
  return s
end

local function same_dt(fname, list)
  local dt = list[1].dt
  for k = 2, #list do
    if list[k].dt ~= dt then
      error(("%s: system %d has dt = %s but system 1 has dt = %s, expected the same sample time (or all continuous)"):format(
        fname, k, show(list[k].dt), show(dt)), 3)
    end
  end
  return dt
end

-- unique names over several lists: a name used twice becomes
-- <system name>.<name> (or <name>_<k> for the k-th system)
local function unique(lists, sysnames)
  local count = {}
  for _, l in ipairs(lists) do for _, s in ipairs(l) do count[s] = (count[s] or 0) + 1 end end
  local out, used = {}, {}
  for k, l in ipairs(lists) do
    for _, s in ipairs(l) do
      local name = s
      if count[s] > 1 then name = sysnames[k] and (sysnames[k] .. "." .. s) or (s .. "_" .. k) end
      while used[name] do name = name .. "'" end
      used[name] = true
      out[#out + 1] = name
    end
  end
  return out
end

--- flapdyn._output_names(states, inputs, C, D, outputs) -> outputs with
--- each name that is a state it is not (its row of C not that unit row, or
--- of D not 0) or an input's name suffixed by _y (flapdyn.ss's rule)
function flapdyn._output_names(states, inputs, C, D, outputs)
  local sidx, iidx = {}, {}
  for k, nm in ipairs(states) do sidx[nm] = k end
  for _, nm in ipairs(inputs) do iidx[nm] = true end
  local out = {}
  for i, o in ipairs(outputs) do
    local k = sidx[o]
    local is = k ~= nil
    if is then
      for j = 1, #states do if C[i][j] ~= (j == k and 1 or 0) then is = false end end
      for j = 1, #inputs do if D[i][j] ~= 0 then is = false end end
    end
    out[i] = ((k and not is) or iidx[o]) and (o .. "_y") or o
  end
  return out
end

--- append(list) -> the block-diagonal system of all, with unique names
local function append_list(fname, list)
  local dt = same_dt(fname, list)
  local n, m, p = 0, 0, 0
  for _, s in ipairs(list) do n, m, p = n + s.n, m + s.m, p + s.p end
  local A, B, C, D = matrix(n, n, 0), matrix(n, m, 0), matrix(p, n, 0), matrix(p, m, 0)
  local on, om, op = 0, 0, 0
  local st, inp, outp, snames = {}, {}, {}, {}
  local sunits, iunits, ounits = {}, {}, {}
  local has_su, has_iu, has_ou = false, false, false
  for k, s in ipairs(list) do
    for i = 1, s.n do
      for j = 1, s.n do A[on + i][on + j] = s._A[i][j] end
      for j = 1, s.m do B[on + i][om + j] = s._B[i][j] end
    end
    for i = 1, s.p do
      for j = 1, s.n do C[op + i][on + j] = s._C[i][j] end
      for j = 1, s.m do D[op + i][om + j] = s._D[i][j] end
    end
    for i = 1, s.n do sunits[on + i] = s.state_units and s.state_units[i] or "" end
    for i = 1, s.m do iunits[om + i] = s.input_units and s.input_units[i] or "" end
    for i = 1, s.p do ounits[op + i] = s.output_units and s.output_units[i] or "" end
    has_su = has_su or s.state_units ~= nil
    has_iu = has_iu or s.input_units ~= nil
    has_ou = has_ou or s.output_units ~= nil
    on, om, op = on + s.n, om + s.m, op + s.p
    st[k], inp[k], outp[k], snames[k] = s.states, s.inputs, s.outputs, s.name
  end
  -- states, inputs and outputs share one name space per system (ss forbids
  -- an output carrying another state's name); make each unique overall
  local states, inputs, outputs = unique(st, snames), unique(inp, snames), unique(outp, snames)
  -- an output that is a state of its system keeps the state's (renamed) name
  local si = 0
  local oi = 0
  for _, s in ipairs(list) do
    for i = 1, s.p do
      local k = s.index[s.outputs[i]]
      if k then outputs[oi + i] = states[si + k] end
    end
    si, oi = si + s.n, oi + s.p
  end
  outputs = flapdyn._output_names(states, inputs, C, D, outputs)
  local sys = flapdyn.ss {A = A, B = B, C = C, D = D, states = states, inputs = inputs, outputs = outputs,
    dt = dt, state_units = has_su and sunits or nil, input_units = has_iu and iunits or nil,
    output_units = has_ou and ounits or nil}
  return sys
end

-- F^-1 (m x m) by the engine's LU (core._dcstate solves (-A) X = B)
local function inverse(fname, F)
  local m = F:size()
  local ok, X = pcall(core._dcstate, F * -1, flapdyn.eye(m), false)
  if not ok then
    error(("%s: the algebraic loop I - H D is singular (a feedthrough loop without a solution)"):format(fname), 3)
  end
  return X
end

--- close(S, H, E, Sel, inputs, outputs, name) -> closed system
local function close(fname, S, H, E, Sel, in_names, out_names, name)
  local F = flapdyn.eye(S.m) - H * S._D
  local Fi = inverse(fname, F)
  local HC = H * S._C
  local A = S._A + S._B * Fi * HC
  local B = S._B * Fi * E
  local C = Sel * (S._C + S._D * Fi * HC)
  local D = Sel * S._D * Fi * E
  -- outputs that are states (C row a unit row, D row 0) keep the state's name;
  -- other output names must not clash with states
  local outs = flapdyn._output_names(S.states, in_names, C, D, out_names)
  local ui = {}
  local su = S.state_units
  if S.input_units then for j, s in ipairs(in_names) do ui[j] = S.input_units[S.input_index[s]] or "" end end
  local ou = {}
  if S.output_units then for i, o in ipairs(out_names) do ou[i] = S.output_units[S.output_index[o]] or "" end end
  return flapdyn.ss {A = A, B = B, C = C, D = D, states = S.states, inputs = in_names, outputs = outs,
    dt = S.dt, state_units = su, input_units = S.input_units and ui or nil,
    output_units = S.output_units and ou or nil, name = name}
end

local function selector(rows, cols, pairs_)
  local X = matrix(rows, cols, 0)
  for _, pr in ipairs(pairs_) do X[pr[1]][pr[2]] = X[pr[1]][pr[2]] + (pr[3] or 1) end
  return X
end

local function names_of(S, kind, a, b)
  local list = S[kind]
  local out = {}
  for i = a, b do out[#out + 1] = list[i] end
  return out
end

--- flapdyn.series(a, b): u -> a -> b (b's inputs are a's outputs)
function flapdyn.series(a, b)
  need_sys("series", "a", a)
  need_sys("series", "b", b)
  if a.p ~= b.m then
    error(("series: a has %d outputs but b has %d inputs, expected as many"):format(a.p, b.m), 2)
  end
  local S = append_list("series", {a, b})
  local H, E, Sel = {}, {}, {}
  for i = 1, b.m do H[#H + 1] = {a.m + i, i} end
  for j = 1, a.m do E[#E + 1] = {j, j} end
  for i = 1, b.p do Sel[#Sel + 1] = {i, a.p + i} end
  return close("series", S, selector(S.m, S.p, H), selector(S.m, a.m, E), selector(b.p, S.p, Sel),
    names_of(S, "inputs", 1, a.m), names_of(S, "outputs", a.p + 1, S.p),
    ("%s -> %s"):format(a.name or "a", b.name or "b"))
end

--- flapdyn.parallel(a, b): the same inputs into both, outputs summed
function flapdyn.parallel(a, b)
  need_sys("parallel", "a", a)
  need_sys("parallel", "b", b)
  if a.m ~= b.m or a.p ~= b.p then
    error(("parallel: a is %dx%d (outputs x inputs) and b %dx%d, expected the same sizes"):format(
      a.p, a.m, b.p, b.m), 2)
  end
  local S = append_list("parallel", {a, b})
  local E, Sel = {}, {}
  for j = 1, a.m do E[#E + 1] = {j, j}; E[#E + 1] = {a.m + j, j} end
  for i = 1, a.p do Sel[#Sel + 1] = {i, i}; Sel[#Sel + 1] = {i, a.p + i} end
  local outs = {}
  for i = 1, a.p do outs[i] = a.outputs[i] == b.outputs[i] and a.outputs[i] or ("y" .. i) end
  for i = 1, a.p do if S.index[outs[i]] then outs[i] = outs[i] .. "_y" end end
  local sys = close("parallel", S, matrix(S.m, S.p, 0), selector(S.m, a.m, E), selector(a.p, S.p, Sel),
    {table.unpack(a.inputs)}, outs, ("%s + %s"):format(a.name or "a", b.name or "b"))
  return sys
end

--- flapdyn.feedback(a, b [, sign = -1]): u_a = r + sign y_b, u_b = y_a;
--- b may be a StateSpace or a static gain (number or m_a x p_a matrix)
function flapdyn.feedback(a, b, sign)
  need_sys("feedback", "a", a)
  sign = sign or -1
  if sign ~= 1 and sign ~= -1 then
    error(("feedback: sign is %s, expected -1 (negative feedback, the default) or 1"):format(show(sign)), 2)
  end
  local name = ("%s (feedback)"):format(a.name or "a")
  if getmetatable(b) ~= StateSpace then
    local K
    if isnum(b) then K = matrix(a.m, a.p, 0); for i = 1, math.min(a.m, a.p) do K[i][i] = b end
    else
      local ok, Km = pcall(matrix, b)
      if not ok then error(("feedback: b is a %s, expected a StateSpace, a number or a %dx%d gain matrix"):format(type(b), a.m, a.p), 2) end
      K = Km
    end
    local r, c = K:size()
    if r ~= a.m or c ~= a.p then error(("feedback: gain is %dx%d, expected %dx%d (a's inputs x outputs)"):format(r, c, a.m, a.p), 2) end
    return close("feedback", a, K * sign, flapdyn.eye(a.m), flapdyn.eye(a.p), {table.unpack(a.inputs)},
      {table.unpack(a.outputs)}, name)
  end
  need_sys("feedback", "b", b)
  if b.m ~= a.p or b.p ~= a.m then
    error(("feedback: a is %dx%d (outputs x inputs), b is %dx%d, expected b %dx%d"):format(
      a.p, a.m, b.p, b.m, a.m, a.p), 2)
  end
  local S = append_list("feedback", {a, b})
  local H, E, Sel = {}, {}, {}
  for j = 1, a.m do H[#H + 1] = {j, a.p + j, sign} end
  for i = 1, b.m do H[#H + 1] = {a.m + i, i} end
  for j = 1, a.m do E[#E + 1] = {j, j} end
  for i = 1, a.p do Sel[#Sel + 1] = {i, i} end
  return close("feedback", S, selector(S.m, S.p, H), selector(S.m, a.m, E), selector(a.p, S.p, Sel),
    names_of(S, "inputs", 1, a.m), names_of(S, "outputs", 1, a.p), name)
end

--- sys:append(b, ...) -> block-diagonal system (inputs and outputs of all)
function StateSpace.append(sys, ...)
  checksys(sys, "append")
  local list = {sys, ...}
  for k = 2, #list do need_sys("append", ("argument %d"):format(k - 1), list[k]) end
  if sys.m == 0 then error("append: the system has no inputs (B is missing)", 2) end
  return append_list("append", list)
end

local CONNECT_OPTS = {systems = true, connections = true, inputs = true, outputs = true, name = true}

--- flapdyn.connect{systems = {...}, connections = {{"out", "in" [, gain]}, ...},
---                 inputs = {names}, outputs = {names} [, name =]}
function flapdyn.connect(spec)
  checkspec("connect", spec, CONNECT_OPTS)
  local list = spec.systems
  if type(list) ~= "table" or #list == 0 then error("connect: systems is missing, expected a list of StateSpace", 2) end
  for k, s in ipairs(list) do need_sys("connect", ("systems[%d]"):format(k), s) end
  local S = append_list("connect", list)
  local function find(kind, index, nm, what)
    if type(nm) ~= "string" then error(("connect: %s is %s, expected a signal name"):format(what, show(nm)), 3) end
    local i = S[index][nm]
    if not i then
      error(("connect: %s '%s' is not a%s of the systems, expected one of %s"):format(what, nm,
        kind == "inputs" and "n input" or "n output", table.concat(S[kind], ", ")), 3)
    end
    return i
  end
  local H = {}
  for k, c in ipairs(spec.connections or {}) do
    if type(c) ~= "table" then error(("connect: connections[%d] is a %s, expected {\"output\", \"input\" [, gain]}"):format(k, type(c)), 2) end
    local o = find("outputs", "output_index", c[1], ("connections[%d][1] (output)"):format(k))
    local i = find("inputs", "input_index", c[2], ("connections[%d][2] (input)"):format(k))
    local g = c[3] or 1
    if not isnum(g) then error(("connect: connections[%d][3] (gain) is %s, expected a number"):format(k, show(g)), 2) end
    H[#H + 1] = {i, o, g}
  end
  if type(spec.inputs) ~= "table" or #spec.inputs == 0 then error("connect: inputs is missing, expected a list of input names", 2) end
  if type(spec.outputs) ~= "table" or #spec.outputs == 0 then error("connect: outputs is missing, expected a list of output names", 2) end
  local E, Sel = {}, {}
  for j, nm in ipairs(spec.inputs) do E[#E + 1] = {find("inputs", "input_index", nm, ("inputs[%d]"):format(j)), j} end
  for i, nm in ipairs(spec.outputs) do Sel[#Sel + 1] = {i, find("outputs", "output_index", nm, ("outputs[%d]"):format(i))} end
  return close("connect", S, selector(S.m, S.p, H), selector(S.m, #spec.inputs, E),
    selector(#spec.outputs, S.p, Sel), {table.unpack(spec.inputs)}, {table.unpack(spec.outputs)},
    spec.name or "interconnection")
end
M.series, M.parallel, M.feedback, M.append, M.connect =
  flapdyn.series, flapdyn.parallel, flapdyn.feedback, StateSpace.append, flapdyn.connect

----------------------------------------------------------------- docs
doc(flapdyn.series, "flapdyn.series", [=[
flapdyn.series(a, b) -> StateSpace: u -> a -> b (b's inputs are a's outputs;
  python-control's series(a, b) = b * a).  States (a's, b's), inputs a's,
  outputs b's; names made unique (see sys:append).]=])
doc(flapdyn.parallel, "flapdyn.parallel", [=[
flapdyn.parallel(a, b) -> StateSpace: the same inputs into a and b, the outputs
  summed (y = y_a + y_b); a and b have the same numbers of inputs and outputs.]=])
doc(flapdyn.feedback, "flapdyn.feedback", [=[
flapdyn.feedback(a, b [, sign = -1]) -> StateSpace
  The loop u_a = r + sign y_b, u_b = y_a (negative feedback by default, as
  python-control and MATLAB); inputs r (a's input names), outputs y_a.
  b is a StateSpace (p_a inputs, m_a outputs) or a static gain (a number
  for a square loop, or an m_a x p_a matrix).  A singular algebraic loop
  (I - H D) is an error.  State feedback c = K x stays sys:feedback(K).]=])
doc(StateSpace.append, "StateSpace:append", [=[
sys:append(b, ...) -> StateSpace: the block-diagonal system of all (states,
  inputs and outputs of each, in order; no connection).  A name used by
  more than one system becomes <system name>.<name> (or <name>_<k> for
  the k-th system when it has no name).]=])
doc(flapdyn.connect, "flapdyn.connect", [=[
flapdyn.connect{systems = {s1, s2, ...}, connections = {{"out", "in" [, gain]}, ...},
                inputs = {"in", ...}, outputs = {"out", ...} [, name =]} -> StateSpace
  Interconnection by signal names (MATLAB's connect, python-control's
  interconnect with named signals): the systems are appended (names made
  unique as by sys:append), each connection feeds output "out" (times
  gain, default 1) into input "in" (several into one input are summed),
  the external inputs are the named inputs (an input may be both external
  and connected: the signals add) and the outputs the named outputs.  A
  negative feedback is a connection with gain -1.]=])

return M
