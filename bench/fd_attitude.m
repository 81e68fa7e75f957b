function [A, B] = fd_attitude()
  % FD_ATTITUDE  The paper's attitude model (spec section 6) for the Octave
  % benchmark peers: x = (p, q, r, phi, theta, psi), c = (dPhi, dTheta, barPhi),
  % dx/dt = A x + B c, control law c = K x.  Same numbers as bench/peers.py.
  Ixx = 0.3058e-12; Iyy = 0.5060e-12; Izz = 0.3058e-12; Ixz = 0.1913e-12;
  Lp = -7.55e-12; Mq = -3.77e-12; Nr = -26.55e-12;
  LdPhi = 1.22e-8; MbarPhi = 1.63e-8; NdTheta = 1.63e-8;
  det = Ixx * Izz - Ixz^2;
  C1 = Ixz / det; C2 = Ixx / det; C3 = 1 / Iyy; C4 = Izz / det;
  A = zeros(6);
  A(1, 1) = C4 * Lp; A(1, 3) = C1 * Nr;
  A(2, 2) = C3 * Mq;
  A(3, 1) = C1 * Lp; A(3, 3) = C2 * Nr;
  A(4, 1) = 1; A(5, 2) = 1; A(6, 3) = 1;
  B = zeros(6, 3);
  B(1, 1) = C4 * LdPhi; B(3, 1) = C1 * LdPhi;
  B(1, 2) = C1 * NdTheta; B(3, 2) = C2 * NdTheta;
  B(2, 3) = C3 * MbarPhi;
end
