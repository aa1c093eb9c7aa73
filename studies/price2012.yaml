# Price (2012), Figs. 1-2: driven subsonic turbulence with the Morris & Monaghan switch
# (alpha_min 0.05) against constant alpha = 1, at 64^3, 128^3 and 256^3 particles. The paper's
# setup (its section 3 and footnote 1): periodic unit box, isothermal cs = 1, PHANTOM's driving
# with stdecay 1.0, ststirmin 6.28, ststirmax 18.85, stdtfreq 0.005 and a k^-5/3 amplitude
# spectrum in the stirring range (stspectform = 2), updated once per step as PHANTOM does;
# time-averaged spectra from 191 snapshots every 0.1 over t = 6-25.
#
# The energy is not the footnote's stenergy = 0.002: that was the 2012 code's normalisation. The
# paper's flow has "mean motions around 1/3 of the sound speed"; today's PHANTOM (and this
# engine, which follows it) reaches rms Mach 0.31 (Morris & Monaghan) and 0.27 (alpha = 1) with
# 1.2e-4 on this box (docs/phantom-comparison.md). With 0.002 this engine measured rms Mach 0.71
# and 0.67 at 32^3 over t = 6-25: a transonic flow, not the paper's.
#
# Sized for a cluster: `reynolds plan studies/price2012.yaml` gives its cost (the 256^3 boxes
# dominate). Run it small with overrides, e.g.
#   reynolds run studies/price2012.yaml --set grid.resolution=[32]
name: price2012
description: >-
  Price (2012) Fig. 2: time-averaged compensated velocity spectra of driven subsonic SPH
  turbulence, Morris & Monaghan (alpha_min 0.05) against constant alpha = 1, 64^3 to 256^3.
base:
  kernel: cubic
  eta: 1.2
  eos: { kind: isothermal, cs: 1.0 }
  driving:
    kind: ornstein-uhlenbeck
    energy: 1.2e-4          # rms Mach about 0.3 (see above)
    decay: 1.0
    kmin: 6.28
    kmax: 18.85
    update: 0.005
    spectrum: kolmogorov
    solenoidal_weight: 1.0
    schedule: once-per-step
  mach: 0.3                 # names the aim only: the driving's energy is given
  initial: { mach: 0 }      # from rest
  time: { end: 25.0 }
  timestep: { courant: 0.3, force: 0.25 }
segments: 1.0
grid:
  resolution: [64, 128, 256]
  viscosity.switch: [morris-monaghan, constant]   # MM: alpha_min 0.05, alpha_max 1; constant: alpha 1
analysis:
  spectra: { from: 6.0, to: 25.0, every: 0.1, grid: resolution, fields: [velocity], fit: [18.85, 62.8] }
  reynolds: true
report: [summary, spectra, re-vs-mach, slices]
