# Numerical stability at the extremes: one setting pushed to an end of its range at a time
# (a zip group of cases), under both switches and both equations of state. Decaying
# turbulence; in the adiabatic gas the energy budget closes (kinetic + internal energy is
# conserved), so summary.csv's energy_error measures the integrator; momentum_error measures the
# pair forces' antisymmetry everywhere.
# Every point either finishes or fails with the engine's diagnosis (report.md, "Failed").
name: extremes
description: >-
  Stability at the extremes: alpha_min 0 and 0.01, Mach 0.01 and 10, nx 8 and 64, Courant 0.9,
  eta at both ends of (0.8, 2.5], each against the reference case (nx 16, Mach 0.3, alpha_min
  0.05, Courant 0.3, eta 1.2), with the Morris & Monaghan and the Cullen & Dehnen switch.
base:
  resolution: 16
  kernel: cubic
  viscosity: { switch: morris-monaghan, alpha_min: 0.05 }
  mach: 0.3
  time: { end: 0.2 }
grid:
  viscosity.switch: [morris-monaghan, cullen-dehnen]
  # Isothermal shocks stay strong; the adiabatic gas heats and closes the energy budget.
  eos: [{ kind: adiabatic, gamma: 1.6667 }, { kind: isothermal, cs: 1.0 }]
  # The cases: column i of these five axes is case i.
  resolution:          [16,   16,   16,   16,   16,   8,    64,   16,   16,   16,   16,   16]
  mach:                [0.3,  0.3,  0.3,  0.01, 10,   0.3,  0.3,  0.3,  0.3,  0.3,  10,   0.01]
  viscosity.alpha_min: [0.05, 0,    0.01, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0,    0]
  timestep.courant:    [0.3,  0.3,  0.3,  0.3,  0.3,  0.3,  0.3,  0.9,  0.3,  0.3,  0.9,  0.9]
  eta:                 [1.2,  1.2,  1.2,  1.2,  1.2,  1.2,  1.2,  1.2,  0.81, 2.5,  1.2,  1.2]
zip:
  - [eta, mach, resolution, timestep.courant, viscosity.alpha_min]
analysis:
  spectra: { from: 0.1, to: 0.2, every: 0.1, fields: [velocity] }
report: [summary]
