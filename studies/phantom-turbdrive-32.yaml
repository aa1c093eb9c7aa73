# The driven box of the PHANTOM comparison (docs/phantom-comparison.md): 32^3 particles on a
# cubic lattice, at rest, isothermal cs = 1, M4 cubic kernel, hfact 1.2, Courant 0.3 / force 0.25,
# beta 2, PHANTOM's `turbdrive` forcing (energy 1.2e-4, kmin 2 pi, kmax 6 pi, decay 1, update
# 0.005, solenoidal, k^-5/3 amplitudes) updated on PHANTOM's once-per-step schedule, to t = 8;
# analysed over t = 4-8. Three viscosity switches with PHANTOM's floors (Morris & Monaghan
# 0.05-1, Cullen & Dehnen 0-1, constant alpha = 1), each for forcing seeds 1-3: the two codes'
# random streams differ, so it is the ensembles that compare. 11 CPU-minutes in all (measured).
# reference/phantom/ has PHANTOM's own figures for it.
name: phantom-turbdrive-32
description: PHANTOM's driven 32^3 box, three viscosity switches
base:
  resolution: 32
  kernel: cubic
  eta: 1.2
  eos: { kind: isothermal, cs: 1.0 }
  viscosity: { beta: 2.0 }
  driving:
    kind: ornstein-uhlenbeck
    energy: 1.2e-4
    decay: 1.0
    kmin: 6.283185307179586
    kmax: 18.84955592153876
    update: 0.005
    spectrum: kolmogorov
    solenoidal_weight: 1.0
    schedule: once-per-step
  mach: 0.3                 # not used for the forcing (its energy is given); names the aim
  initial: { mach: 0 }      # from rest, as PHANTOM starts
  time: { end: 8.0 }
  timestep: { courant: 0.3, force: 0.25 }
segments: 1.0
grid:                       # switches start at their floor (PHANTOM's MM starts at 0, below it)
  viscosity.switch: [morris-monaghan, cullen-dehnen, constant]
  viscosity.alpha: [0.05, 0.0, 1.0]
  driving.seed: [1, 2, 3]
zip:
  - [viscosity.switch, viscosity.alpha]
analysis:
  spectra: { from: 4.0, to: 8.0, every: 0.25, grid: 32, fields: [velocity] }
  reynolds: true
report: [summary, spectra]
