# The speed/accuracy trade (issue 15, item 2; studies/README.md has the measured table): resolution
# x kernel x eta x Courant factor on four problems, each point's error against an exact answer
# where there is one and against the best-resolved point otherwise, its cost the CPU seconds the
# cache records. report.md gives the Pareto front per problem and the cheapest setting for each
# accuracy level; speed-accuracy.png plots error against CPU seconds.
#
# The problems (a zip group named by `case`):
# - sound-wave: delta rho / rho = 1e-3 sin(2 pi x) travelling one period; the measured speed
#   against cs = 1 (dispersion and the lattice's error). No viscosity (alpha 0, beta 0).
# - shear-wave: v_y = 1e-3 sin(2 pi x) decaying under an explicit nu = 2e-3 with no artificial
#   viscosity; the measured nu against the nu set, less what the same wave loses with no
#   viscosity at all (shear-baseline, results/viscosity.rs). That baseline is not small: the
#   lattice resists shear like a soft solid, so the wave oscillates (amplitude ~ cos(w t), w
#   about 0.3 at every resolution with the quintic; the cubic kernel's lattice lets it grow
#   instead), which a fit of ln A over t = 0-1 reads as nu ~ 1.2e-3 (studies/README.md).
# - sod: the isothermal shock tube at rest, density 1 for x < 1/2 and 0.5 beyond (two mirror
#   tubes in the periodic box), constant alpha = 1, to t = 0.2 (before their waves meet); the
#   plateau's mean density (2h clear of the rarefaction's tail and the shock) against the exact
#   0.70650.
# - driven: the paper's driving from rest (energy 1.2e-4, rms Mach about 0.25 here), Morris &
#   Monaghan switch, velocity spectra t = 2-4 on one 32^3 grid; the driving range's spectrum
#   against the point with the most particles and the smallest Courant factor (of those, the
#   quintic).
# Every problem starts on the simple cubic lattice (the engine's default and the paper's).
name: speed-accuracy
description: >-
  Error against cost over resolution, kernel, eta and Courant factor: the sound speed, an
  explicit shear viscosity and the Sod plateau against their exact values, and the
  driving-range spectrum of driven turbulence against the best-resolved point.
base:
  eos: { kind: isothermal, cs: 1.0 }
grid:
  case: [sound-wave, shear-wave, shear-baseline, sod, driven]
  initial:
    - { field: sound-wave, amplitude: 1.0e-3 }
    - { field: shear-wave, amplitude: 1.0e-3 }
    - { field: shear-wave, amplitude: 1.0e-3 }
    - { field: sod-tube, density_ratio: 0.5 }
    - { mach: 0 }
  viscosity:
    - { switch: constant, alpha: 0, beta: 0 }
    - { switch: constant, alpha: 0, beta: 0, nu: 2.0e-3 }
    - { switch: constant, alpha: 0, beta: 0 }
    - { switch: constant, alpha: 1, beta: 2 }
    - { switch: morris-monaghan, alpha_min: 0.05 }
  driving:
    - { kind: none }
    - { kind: none }
    - { kind: none }
    - { kind: none }
    - { kind: ornstein-uhlenbeck, energy: 1.2e-4, kmin: 6.28, kmax: 18.85, spectrum: kolmogorov }
  time.end: [1.0, 1.0, 1.0, 0.2, 4.0]
  analysis.spectra:
    - { from: 1.0, to: 1.0, every: 1.0, grid: 32 }
    - { from: 1.0, to: 1.0, every: 1.0, grid: 32 }
    - { from: 1.0, to: 1.0, every: 1.0, grid: 32 }
    - { from: 0.2, to: 0.2, every: 1.0, grid: 32 }
    - { from: 2.0, to: 4.0, every: 0.25, grid: 32 }
  resolution: [16, 24, 32]
  kernel: [cubic, cubic, quintic, quintic, wendland-c4, wendland-c4]
  eta:    [1.0,   1.2,   1.0,     1.2,     1.3,         1.5]
  timestep.courant: [0.3, 0.6]
zip:
  - [case, initial, viscosity, driving, time.end, analysis.spectra]
  - [kernel, eta]
analysis:
  spectra: { from: 1.0, to: 1.0, every: 1.0, grid: 32 }
  reynolds: false
report: [summary]
