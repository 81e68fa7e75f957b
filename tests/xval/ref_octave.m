% Cross-validation reference: GNU Octave with the control package, one
% process over a whole corpus (octave-cli start-up is slow).
%   octave-cli --no-gui -q tests/xval/ref_octave.m CORPUS.json OUT.json [EVERY]
% Runs every EVERY-th case (default 1): eig (values), expm, lyap (SLICOT via
% control's lyap), lqr (control's lqr: u = -K x, so flapdyn's K is -K;
% with the cross weight N where the task has one), dlqr with N,
% initial (expm of A t) and lsim with a linearly interpolated input
% (control 3.4's lsim discretises with foh).
% A failing call is recorded as {"error": message}.
1;
function s = ml(M)
  s = M;
end
function out = try_call(f)
  try
    out = f();
  catch err
    out = struct('error', err.message);
  end
end
function r = do_lqr(A, B, t)
  if isfield(t, 'N')   % the cross weight (issue 14): lqr(A, B, Q, R, N)
    [K, P] = lqr(A, B, diag(t.Q(:)), diag(t.R(:)), reshape(t.N, rows(A), columns(B)));
  else
    [K, P] = lqr(A, B, diag(t.Q(:)), diag(t.R(:)));
  end
  r = struct('K', {-K}, 'P', {P});
end
% dlqr with the cross weight N (issue 14) on Octave's own zoh model (Q = R =
% I); the comparer refines its P on flapdyn's Ad, Bd (the same equation)
function r = do_dlqr(A, B, t)
  n = rows(A); m = columns(B);
  sd = c2d(ss(A, B, eye(n), zeros(n, m)), t.dt);
  [K, P] = dlqr(sd.a, sd.b, eye(n), eye(m), reshape(t.N, n, m));
  r = struct('K', {-K}, 'P', {P});
end
function r = do_resp(A, B, t)
  n = rows(A); m = columns(B);
  T = linspace(0, t.T, t.nt)';
  x0 = t.x0(:);
  X = zeros(numel(T), n);
  for k = 1:numel(T)
    X(k, :) = (expm(A * T(k)) * x0)';
  end
  U = reshape(t.U, numel(T), m);
  sys = ss(A, B, eye(n), zeros(n, m));
  Y = lsim(sys, U, T, x0);
  r = struct('initial', {X}, 'lsim', {Y});
end

% issue 14: zeros (SLICOT AB08ND through control's zero), margin (tau = 0),
% minreal order (tol = sqrt(eps)) of (A, B, C, D) from the freq task,
% pair (1, 1); control 3.4 has no stepinfo and no tzero (zero is its tzero)
function r = do_lti(A, B, t)
  f = t.freq;
  n = rows(A); m = columns(B);
  C = reshape(f.C, [], n); D = reshape(f.D, rows(C), m);
  r = struct();
  z = try_call(@() zero(ss(A, B(:, 1), C(1, :), D(1, 1))));
  if isnumeric(z), r.zeros_siso = [real(z(:)), imag(z(:))]; else r.zeros_siso = z; end
  % every system (p, m any), and the task's non-square one: zeros and normal rank
  z = try_call(@() do_zero(A, B, C, D));
  if isfield(z, 'z'), r.zeros_mimo = z.z; r.zeros_mimo_rank = z.rank; else r.zeros_mimo = z; end
  if isfield(t.zeros, 'ns')
    ns = t.zeros.ns;
    Bn = reshape(ns.B, n, []); Cn = reshape(ns.C, [], n); Dn = reshape(ns.D, rows(Cn), columns(Bn));
    z = try_call(@() do_zero(A, Bn, Cn, Dn));
    if isfield(z, 'z'), r.zeros_ns = z.z; r.zeros_ns_rank = z.rank; else r.zeros_ns = z; end
  end
  if isfield(t, 'margin') && t.margin.tau == 0
    r.margin = try_call(@() do_margin(ss(A, B(:, 1), C(1, :), D(1, 1))));
  end
  r.minreal = try_call(@() struct('order', rows(minreal(ss(A, B, C, D), sqrt(eps)).a)));
end
function r = do_zero(A, B, C, D)
  [z, ~, info] = zero(ss(A, B, C, D));
  r = struct('z', [real(z(:)), imag(z(:))], 'rank', info.rank);
end
function r = do_margin(sys)
  [g, p, wg, wp] = margin(sys);
  r = struct('gm', g, 'pm', p, 'wpc', wg, 'wgc', wp);
end

args = argv();
pkg load control
txt = fileread(args{1});
corpus = jsondecode(txt);
every = 1;
if numel(args) >= 3
  every = str2double(args{3});
end
cases = corpus.cases;
if isstruct(cases)
  cases = num2cell(cases);
end
res = struct();
for q = 1:numel(cases)
  cs = cases{q};
  if mod(cs.id, every) ~= 0 || ~isfield(cs, 'B')
    continue
  end
  % jsondecode turns a list of equal rows into a matrix (rows as rows)
  A = reshape(cs.A, cs.n, cs.n);
  B = reshape(cs.B, cs.n, cs.m);
  t = cs.tasks;
  r = struct();
  w = try_call(@() eig(A));
  if isnumeric(w)
    r.eig = [real(w), imag(w)];
  else
    r.eig = w;
  end
  if isfield(t, 'expm')
    r.expm = try_call(@() expm(A * t.expm.h));
  end
  if isfield(t, 'lyap')
    C = reshape(t.lyap.C, cs.n, cs.n);
    r.lyap = try_call(@() lyap(A', C));
  end
  if isfield(t, 'lqr')
    r.lqr = try_call(@() do_lqr(A, B, t.lqr));
  end
  if isfield(t, 'dlqr') && isfield(t.dlqr, 'N')
    r.dlqr = try_call(@() do_dlqr(A, B, t.dlqr));
  end
  if isfield(t, 'resp')
    r.resp = try_call(@() do_resp(A, B, t.resp));
  end
  if isfield(t, 'zeros')
    r.lti = try_call(@() do_lti(A, B, t));
  end
  res.(sprintf('c%d', cs.id)) = r;
end
fid = fopen([args{2} '.tmp'], 'w');
fputs(fid, jsonencode(struct('results', res)));
fclose(fid);
rename([args{2} '.tmp'], args{2});
