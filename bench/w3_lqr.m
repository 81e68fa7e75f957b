% W3 Octave peer: LQR gains of the attitude model (fd_attitude.m) for the
% random diagonal weights of the CSV, by the control package's lqr (SLICOT);
% Octave's u = -K x, so flapdyn's K is -K.  Checksum as bench/w3_lqr.py.
% usage: octave-cli --norc --quiet w3_lqr.m WEIGHTS.csv S   (first S, timed)
pkg load control
args = argv();
W = dlmread(args{1}, ',', 1, 0);
S = min(str2double(args{2}), rows(W));
addpath(fileparts(mfilename('fullpath')));
[A, B] = fd_attitude();
lqr(A, B, eye(6), eye(3));
total = 0;
tic;
for i = 1:S
  K = lqr(A, B, diag(W(i, 1:6)), diag(W(i, 7:9)));
  total += sum(abs(K(:)));
end
el = toc;
printf('RESULT n=%d t=%.9g sum=%.17g\n', S, el, total);
