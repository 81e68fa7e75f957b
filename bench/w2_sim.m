% W2 Octave peer: nonlinear 3-DOF closed-loop attitude runs by ode45, one run
% at a time (Octave's ode45 is Dormand-Prince 5(4)).  The equations, inputs,
% tolerances and checksum are those written out in bench/w2_sim.py.
% usage: octave-cli --norc --quiet w2_sim.m X0.csv S [stacked]
%   per run (default): ode45 on the first S runs, one at a time (timed);
%   stacked: one ode45 on all runs as one vectorised 6N-state system.
args = argv();
X0 = dlmread(args{1}, ',', 1, 0);
S = min(str2double(args{2}), rows(X0));
stacked = numel(args) > 2 && strcmp(args{3}, 'stacked');
Ixx = 0.3058e-12; Iyy = 0.5060e-12; Izz = 0.3058e-12; Ixz = 0.1913e-12;
Lp = -7.55e-12; Mq = -3.77e-12; Nr = -26.55e-12;
k = -1e-4; GL = 1.22e-8 * k; GM = 1.63e-8 * k; GN = 1.63e-8 * k;
det = Ixx * Izz - Ixz^2;
C1 = Ixz / det; C2 = Ixx / det; C3 = 1 / Iyy; C4 = Izz / det;
function dx = rhs(t, x, I, D, G, C)
  p = x(1); q = x(2); r = x(3); phi = x(4); th = x(5); psi = x(6);
  hx = I(1) * p - I(4) * r; hy = I(2) * q; hz = I(3) * r - I(4) * p;
  L = D(1) * p - (q * hz - r * hy) + G(1) * phi;
  M = D(2) * q - (r * hx - p * hz) + G(2) * th;
  N = D(3) * r - (p * hy - q * hx) + G(3) * psi;
  sf = sin(phi); cf = cos(phi); u = q * sf + r * cf;
  dx = [C(4) * L + C(1) * N; C(3) * M; C(1) * L + C(2) * N;
        p + u * tan(th); q * cf - r * sf; u / cos(th)];
end
function dy = rhs_stacked(t, y, I, D, G, C)
  x = reshape(y, [], 6);  % one run per row
  p = x(:, 1); q = x(:, 2); r = x(:, 3); phi = x(:, 4); th = x(:, 5); psi = x(:, 6);
  hx = I(1) * p - I(4) * r; hy = I(2) * q; hz = I(3) * r - I(4) * p;
  L = D(1) * p - (q .* hz - r .* hy) + G(1) * phi;
  M = D(2) * q - (r .* hx - p .* hz) + G(2) * th;
  N = D(3) * r - (p .* hy - q .* hx) + G(3) * psi;
  sf = sin(phi); cf = cos(phi); u = q .* sf + r .* cf;
  dy = [C(4) * L + C(1) * N; C(3) * M; C(1) * L + C(2) * N;
        p + u .* tan(th); q .* cf - r .* sf; u ./ cos(th)];
end
I = [Ixx Iyy Izz Ixz]; D = [Lp Mq Nr]; G = [GL GM GN]; C = [C1 C2 C3 C4];
f = @(t, x) rhs(t, x, I, D, G, C);
opts = odeset('RelTol', 1e-9, 'AbsTol', 1e-12);
f(0, X0(1, :)');
if stacked
  fs = @(t, y) rhs_stacked(t, y, I, D, G, C);
  n = rows(X0);
  tic;
  [t, y] = ode45(fs, [0 0.5 1], X0(:), odeset(opts, 'Refine', 1));
  el = toc;
  xf = reshape(y(end, :), n, 6);
  per = sum(abs(xf), 2);
  printf('RESULT n=%d t=%.9g sum=%.17g sub%d=%.17g\n', n, el, sum(per), S, sum(per(1:S)));
  exit(0);
end
total = 0; nfev = 0;
tic;
for i = 1:S
  [t, x] = ode45(f, [0 0.5 1], X0(i, :)', odeset(opts, 'Refine', 1));
  total += sum(abs(x(end, :)));
end
el = toc;
printf('RESULT n=%d t=%.9g sum=%.17g\n', S, el, total);
