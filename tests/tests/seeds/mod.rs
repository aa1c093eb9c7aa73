//! Valid studies that the broken ones (bad_studies) and the fuzzed ones (fuzz_studies) start
//! from.

// Each test binary that includes this module uses only some of it.
#![allow(dead_code)]

/// A small valid study; most broken ones change one thing in it.
pub(crate) const GOOD: &str = "\
name: t
base:
  viscosity: { switch: constant, alpha: 1.0 }
  time: { end: 0.2 }
grid:
  mach: [0.3, 0.5]
analysis:
  spectra: { from: 0.1, to: 0.2, every: 0.1 }
";

/// A valid study with every level the format has: base with driving and its calibration,
/// dotted axes, zip and exclude.
pub(crate) const FULL: &str = "\
name: full
base:
  resolution: 8
  viscosity: { switch: morris-monaghan, alpha_max: 1.0 }
  driving:
    kind: ornstein-uhlenbeck
    calibration: { tolerance: 0.1, max_trials: 2 }
  initial: { kmax: 2, mach: 0 }
  time: { end: 0.2 }
segments: 0.1
grid:
  resolution: [8, 12]
  mach: [0.3, 1.0]
  viscosity.alpha_min: [0.1, 0.5]
zip:
  - [resolution, mach]
exclude:
  - { resolution: 12, viscosity.alpha_min: 0.1 }
analysis:
  spectra: { from: 0.1, to: 0.2, every: 0.1, fields: [velocity] }
report: [summary]
";

/// The shipped studies.
pub(crate) const SHIPPED: [(&str, &str); 3] = [
    ("tiny", include_str!("../../../studies/tiny.yaml")),
    (
        "re-vs-mach",
        include_str!("../../../studies/re-vs-mach.yaml"),
    ),
    (
        "phantom-turbdrive-32",
        include_str!("../../../studies/phantom-turbdrive-32.yaml"),
    ),
];
