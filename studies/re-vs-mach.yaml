# The main job: effective Reynolds number of driven SPH turbulence against Mach number, constant
# alpha = 1 against the Morris & Monaghan switch (after Price 2012). The driving's energy is
# calibrated per point, so every point reaches its Mach number over the spectra's window
# (t = 5-10; compare mach and mach_rms in summary.csv, every trial in calibration.csv; see
# docs/driving-calibration.md). Sized for this project's 2-core machines (README.md has the
# measured time): Mach 3 at 32^3 is left out, as one trial of it alone costs about 1 CPU-hour
# (dt shrinks with the flow speed); remove the exclude and raise resolution and time.end on
# bigger machines.
name: re-vs-mach
description: Effective Reynolds number of driven SPH turbulence versus Mach number (after Price 2012)
base:
  kernel: cubic
  viscosity: { switch: morris-monaghan, alpha_max: 1.0 }
  driving: { kind: ornstein-uhlenbeck, decay: 1.0, spectrum: kolmogorov, solenoidal_weight: 1.0, seed: 1 }
  time: { end: 10.0 }
segments: 1.0
grid:
  resolution: [16, 24, 32]
  viscosity.alpha_min: [0.05, 1.0]    # alpha_min = alpha_max = 1 is constant alpha = 1
  mach: [0.1, 0.2, 0.3, 0.5, 1.0, 3.0]
exclude:
  - { resolution: 32, mach: 3.0 }
analysis:
  spectra: { from: 5.0, to: 10.0, every: 0.5, grid: resolution, fields: [velocity, rho13] }
report: [summary, spectra, re-vs-mach, slices]
