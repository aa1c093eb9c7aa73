# The shear-wave calibration of the artificial viscosity (issue 15, item 1; docs/physics.md 9.2):
# v_y = A sin(2 pi x) decays as exp(-nu k^2 t), so the fitted rate measures nu, and
# nu / (alpha cs h) is the coefficient Price (2012) Eq. 3 takes as 1/10. 60 points, a few
# CPU-minutes (studies/README.md has the measured table).
#
# Two arrangements: the simple cubic lattice, quiet where it is stable (the quintic), and a glass,
# for where it is not: the cubic kernel at eta 1.2 is unstable to the plane sliding a shear wave
# seeds (docs/physics.md 1), and Wendland C4's lattice lets the wave grow at alpha 0. Each
# kernel and resolution has one glass (relaxed with that kernel), shared by its five viscosity
# cases. The glass is not quiet: released, its particles gain random velocities of 2-5 times
# the wave's (studies/README.md), which carry momentum across the wave and damp it too.
#
# The viscosity cases (zipped): alpha 0, 0.25, 0.5, 1 with beta 2 (PHANTOM's signal velocity),
# and the explicit Navier-Stokes check nu = 2e-3 at alpha 0. The alpha 0 run is each case's
# baseline: what the wave loses without the viscosity under study (the glass's noise, the beta
# term) is subtracted (results/viscosity.rs).
name: viscosity-calibration
description: >
  Shear-wave measurement of the artificial viscosity's nu / (alpha cs h) per kernel, resolution
  and alpha on glass initial conditions, against the approaching-pairs prediction 0.05 av_factor
  and the paper's 1/10; and of an explicit nu = 2e-3 against the value set.
base:
  lattice: glass
  initial: { field: shear-wave, amplitude: 0.01 }
  viscosity: { switch: constant, beta: 2.0 }
  time: { end: 1.5 }
grid:
  lattice: [cubic, glass]
  kernel: [cubic, quintic, wendland-c4]
  resolution: [16, 24]
  viscosity.alpha: [0, 0.25, 0.5, 1, 0]
  viscosity.nu:    [0, 0,    0,   0, 0.002]
zip:
  - [viscosity.alpha, viscosity.nu]
analysis:
  # The measurement is the per-step log; one snapshot at the end gives the summary's values.
  spectra: { from: 1.5, to: 1.5, every: 1.0 }
  reynolds: false
report: [summary]
