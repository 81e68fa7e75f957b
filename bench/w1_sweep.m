% W1 Octave peer: spectral abscissa of the closed-loop attitude model over a
% (k2, k4, k6) grid by a loop of eig() (Octave has no batched eig).
% usage: octave-cli --norc --quiet w1_sweep.m N_PER_GAIN
% Timed: building each closed loop + eig + abscissa.  Checksum: sum of abscissae.
args = argv();
n = str2double(args{1});
addpath(fileparts(mfilename('fullpath')));
[A, B] = fd_attitude();
k = -10 .^ linspace(-5, 0, n);
eig(A);  % warm-up
N = n^3; s = 0;
tic;
for i2 = 1:n
  for i4 = 1:n
    for i6 = 1:n
      Acl = A;
      Acl(:, 4) += B(:, 1) * k(i2);
      Acl(:, 6) += B(:, 2) * k(i6);
      Acl(:, 5) += B(:, 3) * k(i4);
      s += max(real(eig(Acl)));
    end
  end
end
t = toc;
printf('RESULT n=%d t=%.9g sum=%.17g octave=%s\n', N, t, s, version());
