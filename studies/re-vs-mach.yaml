# The main job: effective Reynolds number of driven SPH turbulence against Mach number, constant
# alpha = 1 against the Morris & Monaghan switch (after Price 2012). Sized for this project's
# 2-core machines to about 35 minutes (`reynolds plan` estimates it; README.md has the measured
# time); raise resolution and time.end on bigger ones. Three resolutions show Re's growth with
# nx; spectra are averaged over t = 5 to 10 sound-crossing times (the low-Mach boxes are still
# spinning up there: compare mach_rms with mach in summary.csv).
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
analysis:
  spectra: { from: 5.0, to: 10.0, every: 0.5, grid: resolution, fields: [velocity, rho13] }
report: [summary, spectra, re-vs-mach]
