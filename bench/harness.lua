-- bench/harness.lua: flapdyn against numpy/scipy and GNU Octave (+ control).
-- Run through bench/run.sh (which builds bench/peak.c and bench/lclock.c and
-- then runs this file with the flapdyn binary).  See bench/README.md.
--
--   sh bench/run.sh [--quick] [--reps N] [--only W1,W4] [--md FILE] [--keep DIR]
--
-- Protocol.  Every workload has one flapdyn implementation (a Lua script that
-- calls the engine as a user would) and the peers.  Each program prints one
-- line "RESULT n=<items> t=<seconds> sum=<checksum> [sub<S>=<checksum of the
-- first S items> ...] [key=value ...]" where t is its own wall-clock time of the work
-- (interpreter start-up and reading inputs excluded; W4 times whole processes
-- instead).  The implementations run in turn, A B C A B C ..., for R rounds;
-- the median time per implementation is reported with the per-item cost, the
-- ratio peer/flapdyn of the per-item costs, the checksum and whether it agrees
-- with flapdyn's within the workload's tolerance.  Slow peers may run on the
-- first S items only (then `sub` is compared), and in fewer rounds.
--
-- "fraction of peak" = (flop count of the work / one core's measured peak) /
-- flapdyn's time.  The peak is bench/peak.c's best FMA rate (see there).
local clock = require "bench_clock"
local now = clock.now

local HERE = (arg[0]:match("^(.*)/") or ".")
local FLAPDYN = os.getenv("FLAPDYN_BIN") or "./flapdyn"
local TOOLS = os.getenv("BENCH_TOOLS") or "build/bench-tools"
local PY = os.getenv("PYTHON") or "/usr/bin/python3"
local OCTAVE = os.getenv("OCTAVE") or "octave-cli"
local REFBLAS = "/usr/lib/x86_64-linux-gnu" -- Debian's reference BLAS/LAPACK (libblas3, liblapack3)

---------------------------------------------------------------- options
local opt = {quick = false, reps = nil, only = nil, md = nil, keep = nil}
do
  local i = 1
  while arg[i] do
    local a = arg[i]
    if a == "--quick" then opt.quick = true
    elseif a == "--reps" then i = i + 1; opt.reps = math.tointeger(tonumber(arg[i] or ""))
    elseif a == "--only" then i = i + 1; opt.only = {}
      for w in (arg[i] or ""):gmatch("[^,]+") do opt.only[w:upper()] = true end
    elseif a == "--md" then i = i + 1; opt.md = arg[i]
    elseif a == "--keep" then i = i + 1; opt.keep = arg[i]
    elseif a == "-h" or a == "--help" then
      print("usage: sh bench/run.sh [--quick] [--reps N] [--only W1,W2,...] [--md FILE] [--keep DIR]")
      os.exit(0)
    else
      io.stderr:write(("bench: unknown option '%s' (try --help)\n"):format(a)); os.exit(2)
    end
    i = i + 1
  end
  if opt.reps ~= nil and opt.reps < 1 then
    io.stderr:write("bench: --reps expects a positive integer\n"); os.exit(2)
  end
end
local REPS = opt.reps or (opt.quick and 2 or 5)

---------------------------------------------------------------- helpers
local function q(s) return "'" .. tostring(s):gsub("'", "'\\''") .. "'" end

local function capture(cmd)
  local f = io.popen(cmd .. " 2>&1", "r")
  local out = f:read("a")
  local ok, _, code = f:close()
  return out, ok and 0 or (code or 1)
end

local function sh_ok(cmd) return os.execute("{ " .. cmd .. "; } >/dev/null 2>&1") == true end

local function median(t)
  local s = {table.unpack(t)}
  table.sort(s)
  local n = #s
  if n == 0 then return nil end
  if n % 2 == 1 then return s[(n + 1) // 2] end
  return 0.5 * (s[n // 2] + s[n // 2 + 1])
end

local function fmt_time(t)
  if t == nil then return "-" end
  if t >= 1 then return ("%.3g s"):format(t) end
  if t >= 1e-3 then return ("%.3g ms"):format(t * 1e3) end
  if t >= 1e-6 then return ("%.3g us"):format(t * 1e6) end
  return ("%.3g ns"):format(t * 1e9)
end

local md = {}          -- lines of the Markdown report
local function out(s) print(s); io.stdout:flush() end
local function both(s) out(s); md[#md + 1] = s end

local tmp = opt.keep or os.tmpname()
if not opt.keep then os.remove(tmp) end
os.execute("mkdir -p " .. q(tmp))

-- Park-Miller minimal standard LCG (x <- 16807 x mod 2^31-1): the inputs of
-- W2, W3, W5 are drawn once here and written to CSV files every
-- implementation reads, so all see bit-identical inputs.
local function lcg(seed)
  local x = seed % 2147483647
  if x == 0 then x = 1 end
  return function()
    x = (16807 * x) % 2147483647
    return x / 2147483647
  end
end

local function write_csv(path, header, rows)
  local f = assert(io.open(path, "w"))
  f:write(table.concat(header, ","), "\n")
  for _, r in ipairs(rows) do
    local s = {}
    for j = 1, #r do s[j] = ("%.17g"):format(r[j]) end
    f:write(table.concat(s, ","), "\n")
  end
  f:close()
end

local function parse_result(text)
  local line = text:match("RESULT [^\n]*")
  if not line then return nil end
  local r = {}
  for k, v in line:gmatch("(%w+)=(%S+)") do r[k] = tonumber(v) or v end
  return r
end

---------------------------------------------------------------- machine
local function first_line(cmd)
  local o = capture(cmd)
  return ((o:match("[^\n]*") or ""):gsub("%s+$", ""))
end

local machine = {
  cpu = first_line("LC_ALL=C lscpu | sed -n 's/^Model name: *//p'"),
  ncpu = tonumber(first_line("nproc")) or 1,
  kernel = first_line("uname -sr"),
  date = first_line("date -u '+%Y-%m-%d %H:%M UTC'"),
  commit = first_line("git -C " .. q(HERE .. "/..") .. " rev-parse --short HEAD 2>/dev/null"),
  load = first_line("cut -d' ' -f1-3 /proc/loadavg"),
}

-- peers available?
local NP_ENV = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE"
local have_py = sh_ok(PY .. " -c 'import numpy, scipy.linalg, scipy.integrate'")
local have_oct = sh_ok(OCTAVE .. " --norc --quiet --eval 'pkg load control; exit(0)'")
local have_hf = sh_ok("command -v hyperfine")
local py_ver, oct_ver = "-", "-"
if have_py then
  py_ver = first_line(PY .. " -c 'import sys, numpy, scipy; print(\"Python %s, numpy %s, scipy %s\" % (sys.version.split()[0], numpy.__version__, scipy.__version__))'")
end
if have_oct then
  oct_ver = first_line(OCTAVE .. " --norc --quiet --eval 'pkg load control; v = pkg(\"list\", \"control\"); printf(\"Octave %s, control %s\\n\", version(), v{1}.version)' 2>/dev/null")
end
local fd_ver = first_line(q(FLAPDYN) .. " -v")

-- one core's peak
local peak_line = first_line(q(TOOLS .. "/peak") .. (opt.quick and " 5000000" or " 20000000"))
local PEAK = {}
for k, v in peak_line:gmatch("(%w+)=([%d.]+)") do PEAK[k] = tonumber(v) * 1e9 end
local peak = PEAK.best

both("# flapdyn benchmarks" .. (opt.quick and " (--quick: small sizes, few rounds)" or ""))
both("")
both(("- date: %s; flapdyn %s (commit %s)"):format(machine.date, fd_ver:match("[%d.]+") or fd_ver, machine.commit))
both(("- machine: %s, %d cores online, %s; load average at start %s"):format(machine.cpu, machine.ncpu, machine.kernel, machine.load))
both(("- peers: %s; %s; hyperfine %s"):format(have_py and py_ver or "numpy/scipy not found (skipped)",
  have_oct and oct_ver or "Octave+control not found (skipped)", have_hf and "yes" or "no"))
if peak then
  both(("- one core's peak (bench/peak.c, FMA loop, best of 5): %.1f Gflop/s (scalar %.1f, 256-bit %.1f, 512-bit %.1f)")
    :format(PEAK.best / 1e9, (PEAK.scalar or 0) / 1e9, (PEAK.v256 or 0) / 1e9, (PEAK.v512 or 0) / 1e9))
else
  both("- peak: bench/peak failed (" .. peak_line .. "); fraction of peak not shown")
end
both(("- rounds: %d (implementations alternate A B C A B C ...; medians); command: `sh bench/run.sh %s`")
  :format(REPS, table.concat(arg, " ")))
if have_py then
  local o = capture(NP_ENV .. " OPENBLAS_NUM_THREADS=1 " .. PY .. " -c " ..
    q("import sys; sys.path.insert(0, " .. ("%q"):format(HERE) .. "); import peers; print(peers.blas_note())"))
  both(("- numpy's BLAS (threadpoolctl, with OPENBLAS_CORETYPE/L2_SIZE unset for numpy only): %s")
    :format((o:gsub("%s+$", ""))))
end
both("")

---------------------------------------------------------------- workloads
local FD = q(FLAPDYN)
local PYC = function(threads)
  local t = tostring(threads)
  return ("%s OMP_NUM_THREADS=%s OPENBLAS_NUM_THREADS=%s MKL_NUM_THREADS=%s %s")
    :format(NP_ENV, t, t, t, PY)
end
local OCT = OCTAVE .. " --norc --quiet --no-window-system"
local B = function(f) return q(HERE .. "/" .. f) end
local NCPU = machine.ncpu

local W = {}

-- W1 ------------------------------------------------------------------
do
  local n = opt.quick and 15 or 47
  local N = n * n * n
  W[#W + 1] = {
    id = "W1", title = ("gain sweep: spectral abscissa of %d closed-loop 6x6 attitude matrices, (k2, k4, k6) grid %d^3"):format(N, n),
    unit = "matrix", tol = 1e-9,
    -- Golub & Van Loan: ~10 n^3 flops for the eigenvalues of a real n x n
    -- matrix (Hessenberg reduction + Francis QR), n = 6.
    flops = 10 * 6 ^ 3, flops_note = "10 n^3 = 2160 flop/matrix (Hessenberg + Francis QR, eigenvalues only)",
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w1_sweep.lua") .. " " .. n},
      {name = "flapdyn, 1 thread", fd = true, cmd = FD .. " " .. B("w1_sweep.lua") .. " " .. n .. " 1"},
      {name = "numpy eigvals, 1 core", peer = "py", target = 3, vs = "flapdyn, 1 thread",
       cmd = PYC(1) .. " " .. B("w1_sweep.py") .. " " .. n .. " 1"},
      {name = ("numpy eigvals, %d threads"):format(NCPU), peer = "py", target = 5,
       cmd = PYC(NCPU) .. " " .. B("w1_sweep.py") .. " " .. n .. " " .. NCPU},
      {name = "Octave eig loop", peer = "oct", target = 50, max_reps = 3, cmd = OCT .. " " .. B("w1_sweep.m") .. " " .. n},
    },
  }
end

-- W2 ------------------------------------------------------------------
do
  local N = opt.quick and 100 or 1000
  local S = opt.quick and 20 or 100       -- per-run peers: first S runs
  local So = opt.quick and 10 or 50       -- Octave ode45: first So runs
  W[#W + 1] = {
    id = "W2", title = ("nonlinear 3-DOF closed loop: %d runs to t = 1 s, random initial rates, rtol 1e-9"):format(N),
    unit = "run", tol = 1e-8,
    inputs = function(dir)
      local u = lcg(20261213)
      local rows = {}
      for i = 1, N do
        local p, qq, r = 40 * u() - 20, 16 * u() - 8, 40 * u() - 20
        rows[i] = {p, qq, r, 0, 0, 0}
      end
      write_csv(dir .. "/w2_x0.csv", {"p", "q", "r", "phi", "theta", "psi"}, rows)
    end,
    -- flop count: per right-hand side ~60 flops of arithmetic + 6 sin/cos/tan
    -- (counted 20 each) = 180, plus the Runge-Kutta stage combinations (~100
    -- per evaluation for DOP853): 280 flop per evaluation, times the number of
    -- evaluations reported by the implementation (nfev per run).
    flops_per_eval = 280,
    -- what the right-hand side alone costs in plain C (bench/floor_w2.c)
    floor = function(ref)
      local o = capture(q(TOOLS .. "/floor_w2") .. (opt.quick and " 300000" or " 2000000"))
      local s, v = o:match("rhs_scalar_ns=([%d.]+) rhs_lockstep_ns=([%d.]+)")
      local nfev = ref and ref.res and ref.res.nfev
      if s and nfev then
        s, v = tonumber(s), tonumber(v)
        both(("- floor (bench/floor_w2.c, one core): one right-hand side costs %.1f ns in scalar C and %.2f ns per run in a lock-step SIMD batch (libmvec); x %.0f evaluations/run = %s per run (scalar) and %s per run (lock-step), before the Runge-Kutta stage arithmetic")
          :format(s, v, nfev, fmt_time(s * 1e-9 * nfev), fmt_time(v * 1e-9 * nfev)))
      end
    end,
    flops_note = "280 flop per right-hand-side evaluation x evaluations per run (reported by flapdyn, else scipy DOP853)",
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w2_sim.lua") .. " " .. q(tmp .. "/w2_x0.csv") .. " " .. S .. "," .. So},
      {name = "flapdyn, 1 thread", fd = true,
       cmd = FD .. " " .. B("w2_sim.lua") .. " " .. q(tmp .. "/w2_x0.csv") .. " " .. S .. "," .. So .. " 1"},
      {name = "scipy solve_ivp DOP853 per run", peer = "py", target = 100, max_reps = 3, subset = S,
       cmd = PYC(1) .. " " .. B("w2_sim.py") .. " " .. q(tmp .. "/w2_x0.csv") .. " per-run " .. S},
      {name = "scipy solve_ivp DOP853 stacked", peer = "py", target = 10,
       cmd = PYC(1) .. " " .. B("w2_sim.py") .. " " .. q(tmp .. "/w2_x0.csv") .. " stacked " .. S .. "," .. So},
      {name = "Octave ode45 per run", peer = "oct", max_reps = 2, subset = So,
       cmd = OCT .. " " .. B("w2_sim.m") .. " " .. q(tmp .. "/w2_x0.csv") .. " " .. So},
      {name = "Octave ode45 stacked", peer = "oct", max_reps = 3,
       cmd = OCT .. " " .. B("w2_sim.m") .. " " .. q(tmp .. "/w2_x0.csv") .. " " .. So .. " stacked"},
    },
  }
end

-- W3 ------------------------------------------------------------------
do
  local N = opt.quick and 500 or 10000
  local S = opt.quick and 100 or 1000     -- Octave lqr: first S
  W[#W + 1] = {
    id = "W3", title = ("LQR: %d Riccati solutions for the attitude model, random diagonal Q, R"):format(N),
    unit = "solve", tol = 1e-7,
    inputs = function(dir)
      local u = lcg(7)
      local rows = {}
      for i = 1, N do
        local r = {}
        for j = 1, 9 do r[j] = 10 ^ (4 * u() - 2) end
        rows[i] = r
      end
      write_csv(dir .. "/w3_weights.csv", {"q1", "q2", "q3", "q4", "q5", "q6", "r1", "r2", "r3"}, rows)
    end,
    -- ordered real Schur form of the 12x12 Hamiltonian with Schur vectors
    -- ~25 (2n)^3, plus the n x n solve and K = -R^-1 B'P: ~44000 flop.
    flops = 25 * 12 ^ 3 + 3 * 8000 + 800, flops_note = "25 (2n)^3 + 3 x 8000 + 800 = 68000 flop/solve, the fast path most items take (real Schur form with vectors of the 12x12 Hamiltonian, Golub & Van Loan; 3 Newton steps, each a 6x6 Schur form + dtrsyl, ~8000); the extended pencil's QZ, for the items it rejects, is 66 (2n)^3",
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w3_lqr.lua") .. " " .. q(tmp .. "/w3_weights.csv") .. " " .. S},
      {name = "flapdyn, 1 thread", fd = true, cmd = FD .. " " .. B("w3_lqr.lua") .. " " .. q(tmp .. "/w3_weights.csv") .. " " .. S .. " batch 1"},
      {name = "flapdyn, sys:lqr per item", fd = true, cmd = FD .. " " .. B("w3_lqr.lua") .. " " .. q(tmp .. "/w3_weights.csv") .. " " .. S .. " loop"},
      {name = "scipy solve_continuous_are", peer = "py", target = 10,
       cmd = PYC(1) .. " " .. B("w3_lqr.py") .. " " .. q(tmp .. "/w3_weights.csv") .. " " .. S},
      {name = "Octave lqr", peer = "oct", target = 10, max_reps = 2, subset = S,
       cmd = OCT .. " " .. B("w3_lqr.m") .. " " .. q(tmp .. "/w3_weights.csv") .. " " .. S},
    },
  }
end

-- W4 ------------------------------------------------------------------
W[#W + 1] = {id = "W4", title = "start-up: launch, one eigen-analysis of the closed-loop attitude model, exit",
  unit = "launch", startup = true, tol = 1e-9}

-- W5 ------------------------------------------------------------------
for _, variant in ipairs {"kin", "fixed"} do
  local N = opt.quick and 1000 or 10000
  local fixed = variant == "fixed"
  W[#W + 1] = {
    id = fixed and "W5f" or "W5",
    title = ("stroke-averaged derivatives of %d random morphologies%s"):format(N,
      fixed and " (paper kinematics: stroke factors shared)" or " with random Phi, Psi_a (stroke factors per item)"),
    unit = "morphology", tol = 1e-9, item_tol = 1e-9,
    inputs = function(dir)
      local u = lcg(fixed and 5 or 3)
      local rows = {}
      for i = 1, N do
        local R = 2e-3 + 13e-3 * u()
        local cbar = R * (0.25 + 0.15 * u())
        local r1 = 0.45 + 0.1 * u()
        local r2 = 0.929 * r1 ^ 0.732        -- Ellington 1984 shape relations
        local r3 = 0.900 * r1 ^ 0.581
        local rcp = r3 ^ 3 / r2 ^ 2           -- spec section 10 preset rule
        local rho = 1.1 + 0.15 * u()
        local mass = 0.96e-6 * (R / 2.5e-3) ^ 3 * (0.8 + 0.4 * u())
        local l1 = 0.12 * R * (0.5 + u())
        local n = 212 * (2.5e-3 / R) * (0.8 + 0.4 * u())
        local Phi = fixed and math.rad(130) or math.rad(100 + 50 * u())
        local Psi_a = fixed and math.rad(60) or math.rad(45 + 20 * u())
        rows[i] = {rho, mass, l1, R, cbar, r1, r2, r3, rcp, Phi, n, Psi_a}
      end
      write_csv(dir .. "/w5_" .. variant .. ".csv",
        {"rho", "mass", "l1", "R", "cbar", "r1", "r2", "r3", "rcp", "Phi", "n", "Psi_a"}, rows)
    end,
    -- fixed kinematics: the 10 derivative formulas, ~40 flop per item.  Random
    -- kinematics: 8 stroke factors per item by a 2 x 16-point Gauss-Legendre
    -- rule (split at the kink of |dC_L/dalpha|; converged to 1e-10 already
    -- with 2 x 8), ~5 transcendental functions (20 flop each) + 30 flop per
    -- node, + 40.
    flops = fixed and 40 or (32 * 130 + 40),
    flops_note = fixed and "40 flop/item (derivative formulas; stroke factors shared)"
      or "32 nodes x 130 flop + 40 = 4200 flop/item (Gauss-Legendre stroke factors + formulas)",
    impls = {
      {name = "flapdyn", out = tmp .. "/w5_fd.csv",
       cmd = FD .. " " .. B("w5_deriv.lua") .. " " .. q(tmp .. "/w5_" .. variant .. ".csv") .. " " .. q(tmp .. "/w5_fd.csv")},
      {name = "numpy (vectorised Gauss-Legendre)", peer = "py", out = tmp .. "/w5_np.csv",
       cmd = PYC(1) .. " " .. B("w5_deriv.py") .. " " .. q(tmp .. "/w5_" .. variant .. ".csv") .. " 16 " .. q(tmp .. "/w5_np.csv")},
    },
  }
end

---------------------------------------------------------------- runner
local function available(impl)
  if impl.peer == "py" then return have_py, "numpy/scipy not installed (make bench-deps)" end
  if impl.peer == "oct" then return have_oct, "Octave+control not installed (make bench-deps)" end
  return true
end

local function agree(a, b, tol)
  if type(a) ~= "number" or type(b) ~= "number" then return false end
  local d = math.abs(a - b) / math.max(math.abs(a), math.abs(b), 1e-300)
  return d <= tol, d
end

-- "yes (2e-13)" / "NO (1e-3)": the verdict with the relative difference
local function verdict_of(a, b, tol, what)
  local ok, d = agree(a, b, tol)
  return ("%s (%.1g%s)"):format(ok and "yes" or "NO", d or 0, what or "")
end

local summary = {}

local function run_workload(w)
  both(("## %s %s"):format(w.id, w.title))
  both("")
  if w.inputs then w.inputs(tmp) end
  local impls = {}
  for _, im in ipairs(w.impls) do
    local ok, why = available(im)
    if ok then impls[#impls + 1] = im
    else both(("- %s: skipped, %s"):format(im.name, why)); impls.skipped = true end
  end
  if impls.skipped then both("") end
  for _, im in ipairs(impls) do im.times, im.res, im.err = {}, nil, nil end
  for round = 1, REPS do
    for _, im in ipairs(impls) do
      if not im.err and round <= (im.max_reps or REPS) then
        local text, code = capture(im.cmd)
        local r = parse_result(text)
        if code ~= 0 or not r then
          im.err = (text:gsub("%s+$", ""):sub(-400))
          if im.err == "" then im.err = "exit status " .. tostring(code) end
        else
          im.times[#im.times + 1] = r.t
          im.res = r
        end
      end
    end
  end
  local ref = impls[1]
  if ref and ref.name ~= "flapdyn" then ref = nil end
  local fd_per = ref and not ref.err and ref.res and median(ref.times) / ref.res.n or nil
  -- a peer may be compared with another flapdyn row (vs = its name), e.g.
  -- numpy on one core with flapdyn on one thread
  local function per_of(name)
    for _, im in ipairs(impls) do
      if im.name == name and im.res and not im.err then return median(im.times) / im.res.n end
    end
  end
  both("| implementation | items | median time | per " .. w.unit .. " | peer/flapdyn | target | checksum | agrees (rel. diff) |")
  both("|---|---|---|---|---|---|---|---|")
  for _, im in ipairs(impls) do
    if im.err then
      both(("| %s | - | failed | - | - | - | - | - |"):format(im.name))
    else
      local r = im.res
      local t = median(im.times)
      local per = t / r.n
      local ratio, verdict = "-", "-"
      local base = im.vs and per_of(im.vs) or fd_per
      if im.fd then
        ratio = ("%.3gx (vs flapdyn)"):format(per / fd_per)
      elseif im ~= ref and base then
        local x = per / base
        ratio = ("%.3gx%s"):format(x, im.vs and (" vs " .. im.vs) or "")
        if im.target then
          verdict = (x >= im.target and "met" or "MISSED") .. (" (>= %gx)"):format(im.target)
          summary[#summary + 1] = ("%s: %s vs %s: %.3gx, target %gx: %s"):format(w.id, im.name, im.vs or "flapdyn", x,
            im.target, x >= im.target and "met" or "MISSED")
        end
      elseif im.target then
        verdict = (">= %gx (no flapdyn figure)"):format(im.target)
      end
      local ck, ag = r.sum, "ref"
      if im ~= ref then
        ag = "-"
        if ref and ref.res then
          if r.n == ref.res.n then ag = verdict_of(r.sum, ref.res.sum, w.tol)
          elseif ref.res["sub" .. r.n] then
            ag = verdict_of(r.sum, ref.res["sub" .. r.n], w.tol, (", first %d"):format(r.n))
          end
        end
      end
      both(("| %s | %d | %s | %s | %s | %s | %.12g | %s |"):format(im.name .. (r.api and (" [" .. r.api .. "]") or ""),
        r.n, fmt_time(t), fmt_time(per), ratio, verdict, ck, ag))
    end
  end
  both("")
  for _, im in ipairs(impls) do
    if im.err then both(("- %s failed: `%s`"):format(im.name, (im.err:gsub("\n", " | ")))) end
  end
  -- item-by-item comparison of the outputs written by the implementations
  if ref and ref.out and not ref.err then
    for _, im in ipairs(impls) do
      if im ~= ref and im.out and not im.err then
        local worst, wi, wf, nbad, cols = 0, 0, "", 0, nil
        local fa, fb = io.open(ref.out), io.open(im.out)
        if fa and fb then
          local ha = fa:read("l"); fb:read("l")
          cols = {}
          for c in ha:gmatch("[^,]+") do cols[#cols + 1] = c end
          local i = 0
          for la in fa:lines() do
            local lb = fb:read("l")
            if not lb then break end
            i = i + 1
            local va, vb = {}, {}
            for v in la:gmatch("[^,]+") do va[#va + 1] = tonumber(v) end
            for v in lb:gmatch("[^,]+") do vb[#vb + 1] = tonumber(v) end
            local bad = false
            for j = 1, #va do
              local d = math.abs(va[j] - vb[j]) / math.max(math.abs(va[j]), math.abs(vb[j]), 1e-300)
              if d > worst then worst, wi, wf = d, i, cols[j] end
              if d > w.item_tol then bad = true end
            end
            if bad then nbad = nbad + 1 end
          end
          both(("- item by item, flapdyn vs %s: largest relative difference %.2g (item %d, %s); %d items differ by more than %g%s")
            :format(im.name, worst, wi, wf, nbad, w.item_tol, nbad > 0 and " -> DISAGREE" or ""))
          if nbad > 0 then
            summary[#summary + 1] = ("%s: flapdyn and %s disagree on %d items (largest relative difference %.2g, item %d, %s)")
              :format(w.id, im.name, nbad, worst, wi, wf)
          end
        end
        if fa then fa:close() end
        if fb then fb:close() end
      end
    end
  end
  -- fraction of peak
  if ref and ref.res and peak then
    local flops = w.flops
    if w.flops_per_eval then
      local nfev = ref.res.nfev
      local src = "flapdyn"
      if not nfev then
        for _, im in ipairs(impls) do
          if im.res and im.res.nfev then nfev, src = im.res.nfev, im.name; break end
        end
      end
      flops = nfev and nfev * w.flops_per_eval or nil
      if flops then w.flops_note = w.flops_note .. ("; %.0f evaluations/run (%s)"):format(nfev, src) end
    end
    if flops then
      local lb = flops / peak
      local one = per_of("flapdyn, 1 thread")
      local which = one and "flapdyn on 1 thread" or
        ("flapdyn" .. (ref.res.threads and (" on %s threads"):format(ref.res.threads) or ""))
      both(("- fraction of peak (%s): %s; lower bound %s per %s at %.1f Gflop/s -> %.2g%% of one core's peak")
        :format(which, w.flops_note, fmt_time(lb), w.unit, peak / 1e9, 100 * lb / (one or fd_per)))
    end
  end
  if w.floor then w.floor(ref) end
  both("- commands:")
  for _, im in ipairs(impls) do
    both(("  - %s%s: `%s`"):format(im.name, im.subset and (" (first %d items)"):format(im.subset) or "",
      (im.cmd:gsub(q(tmp), "$TMP"):gsub(tmp, "$TMP"))))
  end
  both("")
end

-- W6, W7, W8: the blade-element model (bench/w6_bem.lua, bench/w6_bem.py) --
local INS_COLS = {"mass", "g", "Ixx", "Iyy", "Izz", "Ixz", "l1", "xh", "R", "cbar", "r1", "r2",
  "Phi", "n", "Psi_a", "rho"}
local function ins_row(ins)
  local p = ins -- the documented fields (SI)
  local r = {}
  for i, k in ipairs(INS_COLS) do r[i] = p[k] end
  return r
end
-- random insects around the paper's (morphology and stroke), each trimmed
-- (the frequency at which the stroke-averaged lift equals the weight)
local function random_insects(path, N, seed)
  local u = lcg(seed)
  local base = flapdyn.insect("paper")
  local rows = {}
  for i = 1, N do
    local sR = 0.8 + 0.4 * u()
    local sm = sR ^ 3 * (0.85 + 0.3 * u())
    local ins = base:with {R = 2.5e-3 * sR, cbar = 0.8e-3 * sR * (0.9 + 0.2 * u()), mass = 0.96e-6 * sm,
      Ixx = 0.3058e-12 * sm * sR * sR, Iyy = 0.5060e-12 * sm * sR * sR, Izz = 0.3058e-12 * sm * sR * sR,
      Ixz = 0.1913e-12 * sm * sR * sR, l1 = 0.3e-3 * sR, Phi = math.rad(120 + 20 * u()),
      Psi_a = math.rad(55 + 10 * u())}
    rows[i] = ins_row(ins:trim())
  end
  write_csv(path, INS_COLS, rows)
end

do
  local beats = opt.quick and 20 or 100
  local S = opt.quick and 5 or 10
  W[#W + 1] = {
    id = "W6", title = ("wingbeat-resolved 6-DOF flight: %d wingbeats of the trimmed paper insect, closed loop k = -1, from its periodic orbit + (p, q) = 1 rad/s, rtol 1e-9"):format(beats),
    unit = "wingbeat", tol = 1e-6,
    inputs = function(dir)
      local ins = flapdyn.insect("paper"):trim()
      local fl = flapdyn.floquet_wingbeat(ins)
      local r = ins_row(ins)
      for i = 1, 12 do r[#r + 1] = fl.orbit[i] + ((i == 7 or i == 8) and 1 or 0) end
      local k6 = flapdyn.paper_gains {k2 = -1, k4 = -1, k6 = -1}
      for i = 1, 3 do for j = 1, 12 do r[#r + 1] = j > 6 and k6[i][j - 6] or 0 end end
      local cols = {table.unpack(INS_COLS)}
      for i = #cols + 1, #r do cols[i] = "c" .. i end
      write_csv(dir .. "/w6_insect.csv", cols, {r})
    end,
    -- per evaluation: 16 strips x (~40 flop + sqrt, asin, sin, cos counted 20
    -- each) + the body (~150) + the DOP853 stage sums (~12 x 13): ~2300 flop
    flops_per_eval = 2300,
    flops_note = "2300 flop per right-hand side (16 strips x 120 incl. 4 transcendentals at 20 + body + stage sums) x evaluations per wingbeat",
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w6_bem.lua") .. " sim " .. q(tmp .. "/w6_insect.csv") .. " " .. beats .. " " .. S},
      {name = "scipy solve_ivp DOP853, vectorised strips", peer = "py", target = 100, max_reps = 2, subset = S,
       cmd = PYC(1) .. " " .. B("w6_bem.py") .. " sim " .. q(tmp .. "/w6_insect.csv") .. " " .. S},
    },
  }
end

do
  local N = opt.quick and 8 or 100
  local S = 1
  W[#W + 1] = {
    id = "W7", title = ("Floquet analysis of %d random trimmed insects (morphology, stroke; periodic orbit, monodromy, multipliers)"):format(N),
    unit = "insect", tol = 1e-4,
    inputs = function(dir) random_insects(dir .. "/w7_insects.csv", N, 15) end,
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w6_bem.lua") .. " floquet " .. q(tmp .. "/w7_insects.csv") .. " " .. S},
      {name = "flapdyn, 1 thread", fd = true, cmd = FD .. " " .. B("w6_bem.lua") .. " floquet " .. q(tmp .. "/w7_insects.csv") .. " " .. S .. " 1"},
      {name = "scipy DOP853 Newton shooting", peer = "py", target = 100, max_reps = 1, subset = S,
       cmd = PYC(1) .. " " .. B("w6_bem.py") .. " floquet " .. q(tmp .. "/w7_insects.csv") .. " " .. S},
    },
  }
end

do
  local N = opt.quick and 20 or 100
  local S = opt.quick and 5 or 10
  W[#W + 1] = {
    id = "W8", title = ("%d hover Jacobians of the stroke-averaged blade-element loads (6 x 9, gsl_deriv_central), random trimmed insects"):format(N),
    unit = "Jacobian", tol = 1e-7,
    inputs = function(dir) random_insects(dir .. "/w8_insects.csv", N, 16) end,
    impls = {
      {name = "flapdyn", cmd = FD .. " " .. B("w6_bem.lua") .. " jac " .. q(tmp .. "/w8_insects.csv") .. " " .. S},
      {name = "numpy (vectorised strips x nodes, GSL's central rule)", peer = "py", max_reps = 2, subset = S,
       cmd = PYC(1) .. " " .. B("w6_bem.py") .. " jac " .. q(tmp .. "/w8_insects.csv") .. " " .. S},
    },
  }
end

---------------------------------------------------------------- W4
local A_CL = nil -- closed-loop attitude matrix, k2 = k4 = k6 = -1e-4 (spec section 6)
do
  local Ixx, Iyy, Izz, Ixz = 0.3058e-12, 0.5060e-12, 0.3058e-12, 0.1913e-12
  local Lp, Mq, Nr, LdP, MbP, NdT = -7.55e-12, -3.77e-12, -26.55e-12, 1.22e-8, 1.63e-8, 1.63e-8
  local det = Ixx * Izz - Ixz ^ 2
  local C1, C2, C3, C4 = Ixz / det, Ixx / det, 1 / Iyy, Izz / det
  local k = -1e-4
  A_CL = {{C4 * Lp, 0, C1 * Nr, C4 * LdP * k, 0, C1 * NdT * k},
          {0, C3 * Mq, 0, 0, C3 * MbP * k, 0},
          {C1 * Lp, 0, C2 * Nr, C1 * LdP * k, 0, C2 * NdT * k},
          {1, 0, 0, 0, 0, 0}, {0, 1, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 0}}
end

local function rows_str(A, rowsep, open, close, colsep)
  local r = {}
  for i = 1, #A do
    local c = {}
    for j = 1, #A[i] do c[j] = ("%.17g"):format(A[i][j]) end
    r[i] = open .. table.concat(c, colsep) .. close
  end
  return r
end

local function run_startup(w)
  both(("## %s %s"):format(w.id, w.title))
  both("")
  local lua_user
  -- the user's way when the insect and control modules provide it
  local probe = capture(FD .. " -e " .. q("print(flapdyn.insect and flapdyn.Insect and flapdyn.Insect.attitude_model and 'yes' or 'no')"))
  if probe:match("yes") then
    lua_user = "local s = flapdyn.insect('paper'):attitude_model():feedback{k2 = -1e-4, k4 = -1e-4, k6 = -1e-4} " ..
      "local a = -math.huge for _, z in ipairs(s:eig(true)) do a = math.max(a, z.re) end " ..
      "print(('RESULT n=1 t=0 sum=%.17g'):format(a))"
  else
    lua_user = "local A = flapdyn.matrix{" .. table.concat(rows_str(A_CL, ",", "{", "}", ","), ",") .. "} " ..
      "local a = -math.huge for _, z in ipairs(flapdyn.eig(A, true)) do a = math.max(a, z.re) end " ..
      "print(('RESULT n=1 t=0 sum=%.17g'):format(a))"
  end
  local npA = "[" .. table.concat(rows_str(A_CL, ",", "[", "]", ","), ",") .. "]"
  local octA = "[" .. table.concat(rows_str(A_CL, ";", "", "", " "), "; ") .. "]"
  local cmds = {
    {name = "flapdyn -e", argv = {FLAPDYN, "-e", lua_user}},
    {name = "flapdyn -e '' (start-up alone, no work)", info = true, argv = {FLAPDYN, "-e", "print('RESULT n=1 t=0 sum=0')"}},
    {name = "lua5.4 -e '' (the bare interpreter)", info = true, probe = "lua5.4",
     argv = {"lua5.4", "-e", "print('RESULT n=1 t=0 sum=0')"}},
    {name = "empty C program linked with LAPACKE, LAPACK, GSL", info = true, probe = TOOLS .. "/empty_linked",
     argv = {TOOLS .. "/empty_linked"}, nocheck = true},
    {name = "flapdyn -e '' with OPENBLAS_NUM_THREADS=1", info = true,
     env = {"env", "OPENBLAS_NUM_THREADS=1"}, argv = {FLAPDYN, "-e", "print('RESULT n=1 t=0 sum=0')"}},
    {name = "flapdyn -e '' with Debian's reference BLAS/LAPACK", info = true, probe = REFBLAS .. "/blas/libblas.so.3",
     env = {"env", "LD_LIBRARY_PATH=" .. REFBLAS .. "/blas:" .. REFBLAS .. "/lapack"},
     argv = {FLAPDYN, "-e", "print('RESULT n=1 t=0 sum=0')"}},
    {name = "python3 + numpy + scipy.linalg", peer = "py", target = 10, env = {"env", "-u", "OPENBLAS_CORETYPE", "-u", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS=1"},
     argv = {PY, "-c", "import numpy, scipy.linalg; w = scipy.linalg.eigvals(numpy.array(" .. npA ..
       ")); print('RESULT n=1 t=0 sum=%.17g' % w.real.max())"}},
    {name = "octave-cli --eval", peer = "oct",
     argv = {OCTAVE, "--norc", "--quiet", "--no-window-system", "--eval",
       "w = eig(" .. octA .. "); printf('RESULT n=1 t=0 sum=%.17g\\n', max(real(w)));"}},
  }
  local list = {}
  for _, c in ipairs(cmds) do
    local ok, why = available(c)
    if c.probe and not sh_ok("command -v " .. q(c.probe) .. " || test -e " .. q(c.probe)) then
      ok, why = false, c.probe .. " not found"
    end
    if ok then list[#list + 1] = c else both(("- %s: skipped, %s"):format(c.name, why)); list.skipped = true end
  end
  if list.skipped then both("") end
  for _, c in ipairs(list) do
    local words = {}
    for _, a in ipairs(c.env or {}) do words[#words + 1] = q(a) end
    for _, a in ipairs(c.argv) do words[#words + 1] = q(a) end
    c.cmd = table.concat(words, " ")
    local text = capture(c.cmd)
    c.res = parse_result(text) or (c.nocheck and {n = 1, t = 0, sum = 0})
    if not c.res then c.err = text:sub(-300) end
    c.times = {}
  end
  local runs = opt.quick and 5 or 20
  local method
  if have_hf then
    method = ("hyperfine -N --warmup 2 --runs %d per round (times from --export-json)"):format(runs)
    for _ = 1, REPS do
      for _, c in ipairs(list) do
        if not c.err then
          local js = tmp .. "/hf.json"
          capture(("hyperfine -N --style none --warmup 2 --runs %d --export-json %s %s"):format(runs, q(js), q(c.cmd)))
          local f = io.open(js)
          local s = f and f:read("a") or ""
          if f then f:close() end
          local arr = s:match('"times"%s*:%s*%[([^%]]*)%]')
          for v in (arr or ""):gmatch("[%d.eE+-]+") do c.times[#c.times + 1] = tonumber(v) end
        end
      end
    end
  else
    method = ("os.execute wall clock, %d runs per round, minus the cost of os.execute('true')"):format(runs)
    local base = {}
    for _ = 1, runs do local t0 = now(); os.execute("true"); base[#base + 1] = now() - t0 end
    local b = median(base)
    for _ = 1, REPS do
      for _, c in ipairs(list) do
        if not c.err then
          for _ = 1, runs do
            local t0 = now(); os.execute(c.cmd .. " >/dev/null 2>&1"); c.times[#c.times + 1] = now() - t0 - b
          end
        end
      end
    end
  end
  local ref = list[1]
  local tref = ref and not ref.err and median(ref.times)
  both("| implementation | launches | median wall time | peer/flapdyn | target | abscissa | agrees |")
  both("|---|---|---|---|---|---|---|")
  for _, c in ipairs(list) do
    if c.err then both(("| %s | - | failed | - | - | - | - |"):format(c.name))
    else
      local t = median(c.times)
      local ratio, verdict = "-", "-"
      if c ~= ref and tref then
        local x = t / tref
        ratio = ("%.3gx"):format(x)
        if c.target then
          verdict = (x >= c.target and "met" or "MISSED") .. (" (>= %gx)"):format(c.target)
          summary[#summary + 1] = ("W4 vs %s: %.3gx, target %gx: %s"):format(c.name, x, c.target, x >= c.target and "met" or "MISSED")
        end
      elseif c == ref then
        verdict = (t < 0.020 and "met" or "MISSED") .. " (< 20 ms)"
        summary[#summary + 1] = ("W4 flapdyn start-up %s, target < 20 ms: %s"):format(fmt_time(t), t < 0.020 and "met" or "MISSED")
      end
      if c.info then ratio, verdict = ("%.3gx"):format(t / tref), "(for reference)" end
      local ag = c == ref and "ref" or c.info and "-" or (ref.res and verdict_of(c.res.sum, ref.res.sum, w.tol) or "-")
      both(("| %s | %d | %s | %s | %s | %.12g | %s |"):format(c.name, #c.times, fmt_time(t), ratio, verdict, c.res.sum, ag))
    end
  end
  both("")
  for _, c in ipairs(list) do
    if c.err then both(("- %s failed: `%s`"):format(c.name, (c.err:gsub("\n", " | ")))) end
  end
  both("- timing: " .. method)
  do -- how much of the start-up is compiling the embedded Lua library
    local o = capture(FD .. " -e " .. q("package.cpath = os.getenv('BENCH_TOOLS') .. '/?.so;' .. package.cpath") ..
      " " .. B("w4_parse.lua"))
    local line = o:match("compile [^\n]*")
    if line then both("- start-up share (bench/w4_parse.lua, in flapdyn): " .. line) end
  end
  both("- fraction of peak: not meaningful (one 6x6 eigen-analysis, ~2 kflop, is ~20 ns of a process start)")
  both("- commands:")
  for _, c in ipairs(list) do both(("  - %s: `%s`"):format(c.name, c.cmd)) end
  both("")
end

local t_start = now()
for _, w in ipairs(W) do
  if not opt.only or opt.only[w.id:upper()] or opt.only[w.id:upper():sub(1, 2)] then
    if w.startup then run_startup(w) else run_workload(w) end
  end
end

both("## Targets")
both("")
for _, s in ipairs(summary) do both("- " .. s) end
both("")
both(("Total bench time: %.0f s."):format(now() - t_start))

if opt.md then
  local f = assert(io.open(opt.md .. ".tmp", "w"))
  f:write(table.concat(md, "\n"), "\n")
  f:close()
  assert(os.rename(opt.md .. ".tmp", opt.md))
  out("bench: report written to " .. opt.md)
end
if not opt.keep then os.execute("rm -rf " .. q(tmp)) end
