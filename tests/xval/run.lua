-- Cross-validation: run flapdyn's numerical routines on every case of a
-- corpus written by tests/xval/gen.py, in one process.
--   flapdyn tests/xval/run.lua CORPUS.json OUT.json
-- OUT has one entry per case id: for each task the results, or
-- {error = message} when the call raised (the comparer judges that).
local corpus_path, out_path = arg[1], arg[2]
if not corpus_path or not out_path then
  io.stderr:write("usage: flapdyn tests/xval/run.lua CORPUS.json OUT.json\n")
  os.exit(2)
end

local f = assert(io.open(corpus_path, "rb"))
local corpus = flapdyn.json_decode(f:read("a"))
f:close()

local cx = flapdyn.complex
local function C(z) return {z.re, z.im} end
-- a table of r rows of c numbers get(i, j)
local function rows(r, c, get)
  local t = {}
  for i = 1, r do
    local row = {}
    for j = 1, c do row[j] = get(i, j) end
    t[i] = row
  end
  return t
end
local function M(m)
  local r, c = m:size()
  return rows(r, c, function(i, j) return m[i][j] end)
end
local function traj(tr, n)
  -- rows of states at the sample times
  local cols = {}
  for i = 1, n do cols[i] = tr:series(tr.states[i]) end
  return rows(#cols[1], n, function(k, i) return cols[i][k] end)
end

local run = {}

function run.eig(cs, sys)
  local vals, vecs = flapdyn.eig(cs.A)
  local v, V = {}, {}
  for k = 1, #vals do
    v[k] = C(vals[k])
    local col = {}
    for i = 1, cs.n do col[i] = C(vecs[k][i]) end
    V[k] = col
  end
  return {vals = v, vecs = V}
end

function run.modes(cs, sys)
  local out = {}
  for k, md in ipairs(sys:modes()) do
    out[k] = {re = md.re, im = md.im, wn = md.wn, zeta = md.zeta, period = md.period,
      t_half = md.t_half, t_double = md.t_double, kind = md.kind, stable = md.stable}
  end
  return out
end

function run.expm(cs, sys, t)
  return {E = M(flapdyn.expm(flapdyn.matrix(cs.A) * t.h))}
end

function run.lyap(cs, sys, t)
  return {X = M(flapdyn.lyap(cs.A, t.C))}
end

function run.lqr(cs, sys, t)
  local K, P, _, res = sys:lqr{Q = t.Q, R = t.R, N = t.N} -- decoded JSON arrays as diagonals
  return {K = M(K), P = M(P), res = res}
end

function run.lqr_batch(cs, sys, t)
  local r = sys:lqr_batch{Q = t.Q, R = t.R, N = t.N}
  local Ks = {}
  for k = 1, r.count do Ks[k] = M(r:K(k)) end
  local res, Ps = {}, {}
  for k = 1, r.count do res[k], Ps[k] = r.residual[k][1], M(r:P(k)) end
  return {Ks = Ks, Ps = Ps, residual = res}
end

function run.place(cs, sys, t)
  local poles = {}
  for k, p in ipairs(t.poles) do poles[k] = p[2] == 0 and p[1] or cx(p[1], p[2]) end
  local K, info = sys:place(poles)
  local ach = {}
  for k, p in ipairs(info.poles) do ach[k] = type(p) == "number" and {p, 0} or C(p) end
  return {K = M(K), cond = info.cond, poles = ach}
end

function run.resp(cs, sys, t)
  local times = {}
  for k = 1, t.nt do times[k] = t.T * (k - 1) / (t.nt - 1) end
  local n = cs.n
  return {
    initial = traj(sys:initial(t.x0, times), n),
    step = traj(sys:step(t.input, times), n),
    impulse = traj(sys:impulse(t.input, times), n),
    lsim = traj(sys:lsim(t.U, times, t.x0), n),
    lsim_zoh = traj(sys:lsim(t.U, times, t.x0, {method = "zoh"}), n),
  }
end

function run.controllable(cs, sys)
  local ok, info = sys:controllable()
  local ev, s = {}, {}
  for k = 1, #info.eigenvalues do ev[k], s[k] = C(info.eigenvalues[k]), info.s[k] end
  return {ok = ok, stabilisable = info.stabilisable, eigenvalues = ev, s = s}
end

function run.transitions(cs, sys, t)
  local list = sys:transitions{gain = t.gain, from = t.from, to = t.to, n = t.n}
  local out = {}
  for k, x in ipairs(list) do out[k] = {kind = x.kind, value = x.value, lambda = C(x.lambda), block = x.block} end
  return {list = out}
end

function run.sweep(cs, sys, t)
  local gains = {}
  for name, g in pairs(t.gains) do gains[name] = {g[1], g[2], math.tointeger(g[3])} end
  local r = sys:sweep{gains = gains}
  local pts = {}
  for j = 1, r.npoints do
    local p = r:point(j)
    local ev = {}
    for k, z in ipairs(r:eigenvalues(j)) do ev[k] = C(z) end
    pts[j] = {gains = p, eig = ev}
  end
  return {points = pts}
end

function run.delay(cs, sys, t)
  local roots = flapdyn.delay_roots(cs.A, t.A1, t.tau, {count = math.tointeger(t.count)})
  local r = {}
  for k, z in ipairs(roots) do r[k] = C(z) end
  local out = {roots = r}
  if t.tau_max then
    out.margin, out.omega = flapdyn.delay_margin(cs.A, t.A1, {tau_max = t.tau_max})
  end
  return out
end

function run.c2d(cs, sys, t)
  local out = {}
  for _, m in ipairs {"zoh", "foh", "tustin"} do
    local d = sys:c2d(t.dt, m)
    out[m] = {A = M(d:A()), B = d:B() and M(d:B()) or nil}
  end
  return out
end

function run.gram(cs, sys)
  return {Wc = sys.m > 0 and M(sys:gram("c")) or nil, Wo = M(sys:gram("o"))}
end

function run.dlqr(cs, sys, t)
  local d = sys:c2d(t.dt)
  -- a refusal keeps Ad, Bd: the comparer judges it on flapdyn's own equation
  local ok, K, P, _, res = pcall(d.dlqr, d, {N = t.N})
  if not ok then return {error = tostring(K), Ad = M(d:A()), Bd = M(d:B())} end
  return {K = M(K), P = M(P), res = res, Ad = M(d:A()), Bd = M(d:B())}
end

function run.freq(cs, sys, t)
  local s = flapdyn.ss{A = cs.A, B = cs.B, C = t.C, D = t.D}
  local fr = s:freqresp({table.unpack(t.w)})
  local G = {}
  for k = 1, #t.w do G[k] = rows(s.p, s.m, function(i, j) return C(fr[k][i][j]) end) end
  local ok, dc = pcall(s.dcgain, s)
  return {G = G, dc = ok and M(dc) or {error = tostring(dc)}}
end

-- issue 14's transfer-function routines on (A, B, C, D) of the freq task,
-- loop pair (output 1, input 1)
local function out_sys(cs)
  local f = cs.tasks.freq
  return flapdyn.ss{A = cs.A, B = cs.B, C = f.C, D = f.D}
end
local function clist(zs)
  local t = {}
  for k, z in ipairs(zs) do t[k] = type(z) == "number" and {z, 0} or C(z) end
  return t
end

-- zeros: the pair (1, 1), the whole system (any p, m) and the non-square
-- system of the task (ns: tall or wide, built with known zeros), each with
-- its normal rank
function run.zeros(cs, sys, t)
  local s = out_sys(cs)
  local out = {siso = clist(s:zeros(1, 1))}
  local function mimo(k, q)
    local ok, z, r = pcall(q.zeros, q)
    out[k] = ok and clist(z) or {error = tostring(z)}
    if ok then out[k .. "_rank"] = r end
  end
  mimo("mimo", s)
  if t.ns then mimo("ns", flapdyn.ss{A = cs.A, B = t.ns.B, C = t.ns.C, D = t.ns.D}) end
  return out
end

function run.tfzpk(cs, sys, t)
  local s = out_sys(cs)
  local z, g = s:zpk(1, 1), s:tf(1, 1)
  return {zeros = clist(z.zeros), poles = clist(z.poles), k = z.k, num = g.num, den = g.den}
end

function run.freqsig(cs, sys, t)
  local s = out_sys(cs)
  local fr = s:freqresp({table.unpack(cs.tasks.freq.w)})
  local G = {}
  for k = 1, #cs.tasks.freq.w do G[k] = C(fr[k][1][1]) end
  return {G = G}
end

function run.minreal(cs, sys, t)
  local s = out_sys(cs)
  local ok, r = pcall(s.minreal, s)
  if not ok then return {error = tostring(r), order = 0} end
  local w = {table.unpack(cs.tasks.freq.w)}
  local fr = r:freqresp(w)
  local G = {}
  for k = 1, #w do G[k] = rows(r.p, r.m, function(i, j) return C(fr[k][i][j]) end) end
  return {order = r.n, G = G, A = M(r:A()), B = M(r:B()), C = M(r:C())}
end

function run.margin(cs, sys, t)
  local r = out_sys(cs):margin{tau = t.tau, w = {t.w[1], t.w[2]}}
  local function num(x) return x == x and x or "nan" end
  return {gm = num(r.gm), wpc = num(r.wpc), pm = num(r.pm), wgc = num(r.wgc), dm = num(r.dm), wdm = num(r.wdm)}
end

function run.stepinfo(cs, sys, t)
  local r = out_sys(cs):stepinfo()
  local x = r[1][1]
  local out = {T = r.T}
  for _, k in ipairs {"rise_time", "settling_time", "settling_min", "settling_max", "overshoot",
    "undershoot", "peak", "peak_time", "steady_state"} do
    local v = x[k]
    out[k] = v == v and v or "nan"
  end
  return out
end

local ORDER = {"eig", "modes", "expm", "lyap", "controllable", "lqr", "lqr_batch", "place",
  "resp", "transitions", "sweep", "delay", "c2d", "gram", "dlqr", "freq",
  "zeros", "tfzpk", "freqsig", "minreal", "margin", "stepinfo"}
local results, clock = {}, {}
local t0 = os.clock()
for _, cs in ipairs(corpus.cases) do
  local sys
  if cs.B then sys = flapdyn.ss{A = cs.A, B = cs.B} else sys = flapdyn.ss{A = cs.A} end
  local r = {}
  for _, name in ipairs(ORDER) do
    local t = cs.tasks[name]
    if t then
      local c0 = os.clock()
      local ok, v = pcall(run[name], cs, sys, t)
      clock[name] = (clock[name] or 0) + os.clock() - c0
      if ok then r[name] = v else r[name] = {error = tostring(v)} end
    end
  end
  results[tostring(math.tointeger(cs.id))] = r
end
local text = flapdyn.json_encode({results = results, seconds = os.clock() - t0, clock = clock})
local ok, err = flapdyn._write_atomic(out_path, text)
if not ok then io.stderr:write("run.lua: " .. tostring(err) .. "\n") os.exit(1) end
