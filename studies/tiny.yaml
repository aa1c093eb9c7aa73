# The CI study: 2 x 2 x 2 points at nx <= 12, a few seconds on 2 cores in release.
name: tiny
description: Smoke test of the whole pipeline (decaying turbulence, Morris & Monaghan switch)
base:
  kernel: cubic
  viscosity: { switch: morris-monaghan, alpha_max: 1.0 }
  time: { end: 1.0 }
segments: 0.25
grid:
  resolution: [8, 12]
  viscosity.alpha_min: [0.1, 1.0]    # alpha_min = alpha_max = 1 is constant alpha = 1
  mach: [0.3, 1.0]
analysis:
  spectra: { from: 0.5, to: 1.0, every: 0.1, grid: resolution, fields: [velocity, rho13] }
report: [summary, spectra, re-vs-mach, slices]
