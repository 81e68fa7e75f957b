-- scripts/paper/attitude_typed.lua: the paper's attitude model (Eqs. 5, 7, 8)
-- built from the numbers printed in the paper (Eq. 1, Tables 3-4), typed in
-- here on purpose: Tables 5-6 are reproduced from the printed numbers alone,
-- independently of flapdyn's insect model.  Used by table5.lua and table6.lua.
return function(flapdyn)
  -- Eq. 1: inertia in the body frame, kg m^2
  local Ixx, Iyy, Izz, Ixz = 0.3058e-12, 0.5060e-12, 0.3058e-12, 0.1913e-12
  -- Table 3 (N m s) and Table 4 (N m per rad)
  local Lp, Mq, Nr = -7.55e-12, -3.77e-12, -26.55e-12
  local L_dPhi, M_barPhi, N_dTheta = 1.22e-8, 1.63e-8, 1.63e-8
  -- Eq. 5
  local den = Ixx * Izz - Ixz ^ 2
  local C1, C2, C3, C4 = Ixz / den, Ixx / den, 1 / Iyy, Izz / den
  local A = flapdyn.matrix {  -- Eq. 7, states (p, q, r, phi, theta, psi)
    {C4 * Lp, 0,       C1 * Nr, 0, 0, 0},
    {0,       C3 * Mq, 0,       0, 0, 0},
    {C1 * Lp, 0,       C2 * Nr, 0, 0, 0},
    {1, 0, 0, 0, 0, 0},
    {0, 1, 0, 0, 0, 0},
    {0, 0, 1, 0, 0, 0},
  }
  local B = flapdyn.matrix {  -- Eq. 8, inputs (dPhi, dTheta, barPhi)
    {C4 * L_dPhi, C1 * N_dTheta, 0},
    {0,           0,             C3 * M_barPhi},
    {C1 * L_dPhi, C2 * N_dTheta, 0},
    {0, 0, 0}, {0, 0, 0}, {0, 0, 0},
  }
  return flapdyn.ss {
    A = A, B = B, name = "attitude model (paper, typed)",
    states = {"p", "q", "r", "phi", "theta", "psi"},
    state_units = {"rad/s", "rad/s", "rad/s", "rad", "rad", "rad"},
    inputs = {"dPhi", "dTheta", "barPhi"}, input_units = {"rad", "rad", "rad"},
  }
end
