-- flapdyn.lti: the frequency domain of StateSpace models: DC gain,
-- frequency response (Hessenberg method in C), Bode / Nyquist / Nichols /
-- singular-value plots through flapdyn.plot, and loop margins with an exact
-- delay (transfer functions, zeros and minreal: flapdyn.tf).  The numerics
-- are in src/engine/flapdyn_lti.c.
--
-- Conventions: G(s) = C (sI - A)^-1 B + D; G[i][j] is output i <- input j.
-- margin closes the loop u_j = -y_i(t - tau) (negative feedback, delay tau).
local flapdyn = require "flapdyn"
local core = require "flapdyn.core"

local M = {}

local StateSpace = flapdyn.StateSpace
local matrix, complex, doc = flapdyn.matrix, flapdyn.complex, flapdyn.doc
local uerror, argerr, call = require("flapdyn.base").uerror, require("flapdyn.base").argerr, require("flapdyn.base").call
local checkspec, checksys = require("flapdyn.base").check_options, require("flapdyn.ss")._checksys
local fmt = string.format
local pi = math.pi

local isnum = require("flapdyn.base").isnum -- a finite number

local function needs_inputs(sys, fname)
  if sys._B == nil then uerror(fname .. ": the system has no inputs (B is missing)") end
end

--- index of an input or output given by name or index (default 1)
local function pick(sys, fname, what, v)
  local list = what == "input" and sys.inputs or sys.outputs
  local idx = what == "input" and sys.input_index or sys.output_index
  if v == nil then return 1 end
  if math.type(v) == "integer" and v >= 1 and v <= #list then return v end
  if type(v) == "string" and idx[v] then return idx[v] end
  argerr(fname, what, v, fmt("an %s name (%s) or index 1..%d", what, table.concat(list, ", "), #list))
end

-- the SISO subsystem (A, b_j, c_i, d_ij)
local function siso(sys, i, j)
  local n = sys.n
  local b, c = matrix(n, 1, 0), matrix(1, n, 0)
  for k = 1, n do b[k][1] = sys._B[k][j]; c[1][k] = sys._C[i][k] end
  return sys._A, b, c, sys._D[i][j]
end

---------------------------------------------------------------- frequency grids
local function poles_of(sys) return flapdyn.eig(sys._A, true) end

local function pair_zeros(sys, i, j)
  local A, b, c, d = siso(sys, i, j)
  local ok, z = pcall(core._zeros, A, b, c, {{d}})
  return ok and z or {}
end

--- python-control's default_frequency_range: one decade beyond the
--- smallest and the largest nonzero |pole| and |zero| (1 rad/s if none).
local function auto_range(sys, pairs_)
  local feats = {}
  for _, p in ipairs(poles_of(sys)) do feats[#feats + 1] = p:abs() end
  for _, ij in ipairs(pairs_) do
    for _, z in ipairs(pair_zeros(sys, ij[1], ij[2])) do feats[#feats + 1] = z:abs() end
  end
  local lo, hi
  for _, f in ipairs(feats) do
    if f > 1e-300 and f < math.huge then
      local l = math.log(f, 10)
      lo = lo and math.min(lo, l) or l
      hi = hi and math.max(hi, l) or l
    end
  end
  lo, hi = lo or 0, hi or 0
  return math.floor(lo + 0.5) - 1, math.floor(hi + 0.5) + 1
end

local function logspace(a, b, n)
  local w = {}
  for k = 0, n - 1 do w[k + 1] = 10 ^ (a + (b - a) * k / (n - 1)) end
  return w
end

local function all_pairs(sys)
  local t = {}
  for i = 1, sys.p do for j = 1, sys.m do t[#t + 1] = {i, j} end end
  return t
end

local function freq_list(fname, sys, w, pairs_, npts)
  if w == nil then
    local a, b = auto_range(sys, pairs_)
    return logspace(a, b, npts or 1000)
  end
  if isnum(w) then w = {w} end
  if type(w) ~= "table" or #w == 0 then
    argerr(fname, "w", w, "a frequency (rad/s) or a non-empty list of frequencies")
  end
  for k = 1, #w do
    if not isnum(w[k]) or w[k] < 0 then argerr(fname, fmt("w[%d]", k), w[k], "a frequency >= 0 rad/s") end
  end
  return w
end

---------------------------------------------------------------- freqresp
local FreqResponse = {__name = "flapdyn.FreqResponse"}
FreqResponse.__index = FreqResponse
flapdyn.FreqResponse = FreqResponse

local function G_at(fr, k, i, j)
  local c = (i - 1) * fr.m + j
  return fr._re[k][c], fr._im[k][c]
end

--- fr[k] -> p x m table of Complex (G(j w_k)); fr:mag(i, j), fr:phase(i, j)
function FreqResponse.__index(fr, k)
  if math.type(k) == "integer" then
    if type(rawget(fr, "w")) ~= "table" or k < 1 or k > #fr.w then return nil end
    local t = {}
    for i = 1, fr.p do
      t[i] = {}
      for j = 1, fr.m do t[i][j] = complex(G_at(fr, k, i, j)) end
    end
    return t
  end
  return FreqResponse[k]
end
function FreqResponse.__len(fr) local w = rawget(fr, "w") return type(w) == "table" and #w or 0 end

local function fr_pair(fr, fname, i, j)
  if getmetatable(fr) ~= FreqResponse or getmetatable(rawget(fr, "system")) ~= StateSpace
      or type(rawget(fr, "w")) ~= "table" then
    uerror(fmt("%s: self is a %s, expected a FreqResponse (use fr:%s(...))", fname, type(fr), fname))
  end
  local sys = fr.system
  return pick(sys, fname, "output", i), pick(sys, fname, "input", j)
end

function FreqResponse.mag(fr, i, j)
  i, j = fr_pair(fr, "mag", i, j)
  local t = {}
  for k = 1, #fr.w do
    local re, im = G_at(fr, k, i, j)
    t[k] = math.sqrt(re * re + im * im)
  end
  return t
end

--- unwrapped phase (rad), continuous from the first frequency
function FreqResponse.phase(fr, i, j)
  i, j = fr_pair(fr, "phase", i, j)
  local t, prev = {}, nil
  for k = 1, #fr.w do
    local re, im = G_at(fr, k, i, j)
    local ph = math.atan(im, re)
    if prev then ph = ph + 2 * pi * math.floor((prev - ph) / (2 * pi) + 0.5) end
    t[k], prev = ph, ph
  end
  return t
end

function FreqResponse.__tostring(fr)
  -- never raises (error messages and printers call it on whatever they get)
  if type(rawget(fr, "w")) ~= "table" or #fr.w == 0 then return "FreqResponse (not built by freqresp)" end
  return fmt("FreqResponse: %d frequencies in [%.4g, %.4g] rad/s, %d outputs x %d inputs "
    .. "(fr[k][i][j] = G(j w_k), fr:mag(i, j), fr:phase(i, j))", #fr.w, fr.w[1], fr.w[#fr.w], fr.p, fr.m)
end

local function freqresp(sys, fname, w, pairs_, npts)
  needs_inputs(sys, fname)
  local ws = freq_list(fname, sys, w, pairs_ or all_pairs(sys), npts)
  local re, im = call(fname, core._freqresp, sys._A, sys._B, sys._C, sys._D, ws)
  return setmetatable({w = ws, p = sys.p, m = sys.m, system = sys, _re = re, _im = im}, FreqResponse)
end

function StateSpace.freqresp(sys, w)
  checksys(sys, "freqresp")
  return freqresp(sys, "freqresp", w)
end

function StateSpace.dcgain(sys)
  checksys(sys, "dcgain")
  needs_inputs(sys, "dcgain")
  local ok, re = pcall(core._freqresp, sys._A, sys._B, sys._C, sys._D, {0})
  if not ok then
    uerror("dcgain: A is singular (a pole at s = 0): the DC gain is infinite")
  end
  local G = matrix(sys.p, sys.m, 0)
  for i = 1, sys.p do for j = 1, sys.m do G[i][j] = re[1][(i - 1) * sys.m + j] end end
  return G
end

-- "y <- u" of a result that names its output and input
local function label(z) return fmt("%s <- %s", z.output, z.input) end

---------------------------------------------------------------- plots
local function plot_target(fname, plot, file)
  if file ~= nil then return file end
  if plot == nil or plot == false then return false end
  if plot == true then return nil end
  if type(plot) == "string" then return plot end
  argerr(fname, "plot", plot, "true (terminal preview), a file name .svg/.png, or false")
end

local function draw(fname, opts, panels, layout)
  local target = plot_target(fname, opts.plot, opts.file)
  if target == false then return nil end
  return flapdyn.plot {panels = panels, file = target, title = opts.title, size = opts.size,
    layout = layout, quiet = opts.quiet}
end

local PLOT_KEYS = {w = true, plot = true, file = true, title = true, size = true, quiet = true,
  input = true, output = true, n = true}
local BODE_KEYS = {hz = true}
for k in pairs(PLOT_KEYS) do BODE_KEYS[k] = true end
local function plot_opts(fname, opts, known)
  opts = opts or {}
  checkspec(fname, opts, known or PLOT_KEYS)
  if opts.n ~= nil and (math.type(opts.n) ~= "integer" or opts.n < 2 or opts.n > 1000000) then
    argerr(fname, "n", opts.n, "an integer number of frequencies in 2..1e6")
  end
  return opts
end

local function db(x) return 20 * math.log(x, 10) end

-- the common head of the one-pair plots: checks, options, the pair, G(jw)
local function pair_response(sys, fname, opts, known)
  checksys(sys, fname)
  opts = plot_opts(fname, opts, known)
  needs_inputs(sys, fname)
  local i, j = pick(sys, fname, "output", opts.output), pick(sys, fname, "input", opts.input)
  return opts, i, j, freqresp(sys, fname, opts.w, {{i, j}}, opts.n)
end

function StateSpace.bode(sys, opts)
  local i, j, fr
  opts, i, j, fr = pair_response(sys, "bode", opts, BODE_KEYS)
  local mag, ph = fr:mag(i, j), fr:phase(i, j)
  local res = {w = fr.w, mag = mag, mag_db = {}, phase = ph, phase_deg = {},
    output = sys.outputs[i], input = sys.inputs[j]}
  local x = {}
  local f = opts.hz and 1 / (2 * pi) or 1
  for k = 1, #fr.w do
    res.mag_db[k] = db(mag[k]); res.phase_deg[k] = ph[k] * 180 / pi; x[k] = fr.w[k] * f
  end
  local xl = opts.hz and "f (Hz)" or "w (rad/s)"
  local lab = label(res)
  res.file = draw("bode", opts, {
    {series = {{x = x, y = res.mag_db, label = lab}}, xlabel = xl, ylabel = "|G| (dB)", logx = true,
      title = "magnitude", key = "off"},
    {series = {{x = x, y = res.phase_deg, label = lab}}, xlabel = xl, ylabel = "phase (deg)",
      logx = true, title = "phase", key = "off"},
  }, {2, 1})
  return flapdyn._record(res, "Bode")
end

function StateSpace.nyquist(sys, opts)
  local i, j, fr
  opts, i, j, fr = pair_response(sys, "nyquist", opts)
  local res = {w = fr.w, re = {}, im = {}, output = sys.outputs[i], input = sys.inputs[j]}
  local xr, yr = {}, {}
  for k = 1, #fr.w do res.re[k], res.im[k] = G_at(fr, k, i, j) end
  for k = #fr.w, 1, -1 do xr[#xr + 1] = res.re[k]; yr[#yr + 1] = -res.im[k] end
  res.file = draw("nyquist", opts, {{series = {
      {x = res.re, y = res.im, label = "w > 0"},
      {x = xr, y = yr, label = "w < 0", dash = true},
      {x = {-1}, y = {0}, label = "-1", style = "points"}},
    xlabel = "Re G", ylabel = "Im G", title = label(res)}})
  return flapdyn._record(res, "Nyquist")
end

function StateSpace.nichols(sys, opts)
  local i, j, fr
  opts, i, j, fr = pair_response(sys, "nichols", opts)
  local mag, ph = fr:mag(i, j), fr:phase(i, j)
  local res = {w = fr.w, mag_db = {}, phase_deg = {}, output = sys.outputs[i], input = sys.inputs[j]}
  for k = 1, #fr.w do res.mag_db[k] = db(mag[k]); res.phase_deg[k] = ph[k] * 180 / pi end
  res.file = draw("nichols", opts, {{series = {{x = res.phase_deg, y = res.mag_db, label = label(res)},
      {x = {-180}, y = {0}, label = "(-180 deg, 0 dB)", style = "points"}},
    xlabel = "phase (deg)", ylabel = "|G| (dB)", title = label(res)}})
  return flapdyn._record(res, "Nichols")
end

function StateSpace.sigma(sys, opts)
  checksys(sys, "sigma")
  opts = plot_opts("sigma", opts)
  if opts.input ~= nil or opts.output ~= nil then
    argerr("sigma", "input/output", opts.input or opts.output, "nothing: sigma is of the whole G (p x m)")
  end
  needs_inputs(sys, "sigma")
  local ws = freq_list("sigma", sys, opts.w, all_pairs(sys), opts.n)
  local S = call("sigma", core._sigma, sys._A, sys._B, sys._C, sys._D, ws)
  local q = math.min(sys.p, sys.m)
  local res = {w = ws, sv = {}}
  local series = {}
  for l = 1, q do
    res.sv[l] = S:col(l)
    local y = {}
    for k = 1, #ws do y[k] = db(math.max(res.sv[l][k], 1e-300)) end
    series[l] = {x = ws, y = y, label = "sigma_" .. l}
  end
  res.file = draw("sigma", opts, {{series = series, xlabel = "w (rad/s)", ylabel = "singular value (dB)",
    logx = true, title = "singular values"}})
  return flapdyn._record(res, "Sigma")
end

---------------------------------------------------------------- margin
local MARGIN_OPTS = {input = true, output = true, tau = true, w = true, n = true}
function StateSpace.margin(sys, opts)
  checksys(sys, "margin")
  opts = opts or {}
  checkspec("margin", opts, MARGIN_OPTS)
  needs_inputs(sys, "margin")
  local i, j = pick(sys, "margin", "output", opts.output), pick(sys, "margin", "input", opts.input)
  local tau = opts.tau or 0
  if not isnum(tau) or tau < 0 then argerr("margin", "tau", tau, "a delay >= 0 s") end
  local A, b, c, d = siso(sys, i, j)
  local wmin, wmax
  if opts.w ~= nil then
    local w = opts.w
    if type(w) ~= "table" or not isnum(w[1]) or not isnum(w[2]) or not (w[1] > 0 and w[2] > w[1]) then
      argerr("margin", "w", w, "a range {wmin, wmax} with 0 < wmin < wmax (rad/s)")
    end
    wmin, wmax = w[1], w[2]
  else
    local a, bb = auto_range(sys, {{i, j}})
    wmin, wmax = 10 ^ (a - 2), 10 ^ (bb + 2)
    if tau > 0 then wmax = math.max(wmax, 100 / tau) end
  end
  local decades = math.log(wmax / wmin, 10)
  -- resolve the delay's phase: under pi per step at wmax
  local npts = opts.n or math.min(400000, math.max(math.floor(400 * decades),
    math.floor(decades * math.log(10) * tau * wmax * 2)))
  if math.type(npts) ~= "integer" or npts < 2 then argerr("margin", "n", npts, "an integer >= 2") end
  local r = call("margin", core._margin, A, b, c, d, tau, wmin, wmax, npts)
  r.gm_db = r.gm == math.huge and math.huge or db(r.gm)
  r.pm_deg = r.pm == r.pm and r.pm * 180 / pi or r.pm
  r.output, r.input, r.tau = sys.outputs[i], sys.inputs[j], tau
  -- stability of the closed loop (the margins mean robustness only if it is stable)
  if d == 0 then
    local A1 = b * c
    for k = 1, sys.n do for l = 1, sys.n do A1[k][l] = -A1[k][l] end end
    if tau > 0 then
      local roots = flapdyn.delay_roots(A, A1, tau, {count = 1})
      r.stable = roots[1].re < 0
    else
      local ev = flapdyn.eig(A + A1, true)
      r.stable = true
      for _, e in ipairs(ev) do if e.re >= 0 then r.stable = false end end
    end
  end
  return flapdyn._record(r, "Margin")
end

---------------------------------------------------------------- docs
doc(StateSpace.freqresp, "StateSpace:freqresp", [[
sys:freqresp([w]) -> FreqResponse
  G(jw) = C (jw I - A)^-1 B + D at the frequencies w (rad/s; a number or a
  list, >= 0; default: 1000 log-spaced points one decade beyond the poles
  and zeros), by the Hessenberg method: A = Q H Q' once, then one
  O(n^2 m) Hessenberg solve per frequency (no polynomials).  fr[k][i][j]
  is the Complex G_ij(j w_k) (output i <- input j), fr.w the frequencies,
  fr:mag(i, j) and fr:phase(i, j) (rad, unwrapped) lists for a pair given
  by name or index.  A pole on the imaginary axis at a requested w is an
  error naming w.]])
doc(StateSpace.dcgain, "StateSpace:dcgain", [[
sys:dcgain() -> p x m Matrix  G(0) = D - C A^-1 B
  An error if A is singular (a pole at s = 0, infinite DC gain).]])
doc(StateSpace.bode, "StateSpace:bode", [[
sys:bode([{w =, n = 1000, input =, output =, hz =, plot = true | 'file.svg', file =, title =, size =, quiet =}]) -> Bode
  Magnitude and phase of G_ij(jw) for one pair (input, output: names or
  indices, default 1, 1): fields w, mag, mag_db, phase (rad, unwrapped),
  phase_deg.  w: a list, or an automatic log grid one decade beyond the
  poles and zeros (python-control's rule).  plot = true draws a terminal
  preview, plot/file = 'x.svg' or '.png' writes the figure (flapdyn.plot);
  hz = true labels the axis in Hz.  Unknown options are errors.]])
doc(StateSpace.nyquist, "StateSpace:nyquist", [[
sys:nyquist([{w =, n =, input =, output =, plot =, file =, title =, size =, quiet =}]) -> Nyquist
  Re and Im of G_ij(jw) (fields w, re, im); the plot draws w > 0, its
  mirror image w < 0 (dashed) and the point -1.]])
doc(StateSpace.nichols, "StateSpace:nichols", [[
sys:nichols([{w =, n =, input =, output =, plot =, file =, title =, size =, quiet =}]) -> Nichols
  Magnitude (dB) against unwrapped phase (deg) of G_ij(jw) (fields w,
  mag_db, phase_deg); the plot marks (-180 deg, 0 dB).]])
doc(StateSpace.sigma, "StateSpace:sigma", [[
sys:sigma([{w =, n =, plot =, file =, title =, size =, quiet =}]) -> Sigma
  The singular values of G(jw) (p x m; LAPACK zgesvd), descending: fields
  w and sv[l][k] (l = 1..min(p, m)); plotted in dB.]])
doc(StateSpace.margin, "StateSpace:margin", [[
sys:margin([{input =, output =, tau = 0, w = {wmin, wmax}, n =}]) -> Margin
  Margins of the loop closed at one pair by negative feedback with a pure
  delay: u_input = -y_output(t - tau), loop gain L(jw) = G_ij(jw) e^{-jw tau}
  (exact, no Pade).  Fields: gm (1/|L| at the phase crossover arg L = -180
  deg whose margin is nearest 0 dB; inf if none) and gm_db, wpc; pm (pi +
  arg L at the gain crossover |L| = 1 of smallest |pm|, rad) and pm_deg,
  wgc; dm, the delay margin (s): the extra delay that destabilises, min
  over gain crossovers of pm_k / w_k with pm_k in [0, 2 pi), and wdm;
  stable (D_ij = 0 only): the closed loop at tau is stable, from the
  characteristic roots (delay_roots).  For a stable loop, dm + tau is the
  delay_margin of the state-space loop A0 = A, A1 = -b_j c_i.
  Crossovers are found on a log grid (default: two decades beyond the
  poles and zeros, up to 100/tau; n points), with points added around
  each lightly damped pole and zero -sigma + i w0 (steps of sigma/8
  within 4 sigma of w0, then geometric out to the log grid's spacing:
  both crossovers of a sharp resonance can fall in one log cell), and
  refined by bisection.
  To close a loop with positive feedback (the paper's c = K x), negate
  the output (C -> -C) first.]])
doc(FreqResponse.mag, "FreqResponse:mag", "fr:mag([output, input]) -> list of |G_ij(j w_k)|")
doc(FreqResponse.phase, "FreqResponse:phase", "fr:phase([output, input]) -> list of arg G_ij(j w_k) (rad, unwrapped from the first frequency)")

M.freqresp, M.auto_range = freqresp, auto_range
-- shared with flapdyn.tf (transfer functions)
M._needs_inputs, M._pick, M._siso, M._poles_of = needs_inputs, pick, siso, poles_of
return M
