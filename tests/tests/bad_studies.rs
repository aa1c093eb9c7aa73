//! The corpus of broken study files (robustness against hostile input): every one makes
//! `reynolds plan` exit 2 within 2 s with a first stderr line `error: FILE[:LINE:COLUMN]: ...`
//! that names the field, and never panics or prints a backtrace.
//!
//! Each case is a row of [`corpus`]: its name, its input (text generated here, written into a
//! temporary directory), where the error must point and what its line must say.

mod common;
mod seeds;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{path_str, reynolds_bin};
use seeds::{FULL, GOOD};

/// `study` with its first `from` replaced by `to` (which must be there).
fn edit(study: &str, from: &str, to: &str) -> String {
    assert!(study.contains(from), "{from:?} is not in the study");
    study.replacen(from, to, 1)
}

fn good(from: &str, to: &str) -> String {
    edit(GOOD, from, to)
}

fn full(from: &str, to: &str) -> String {
    edit(FULL, from, to)
}

/// What `reynolds plan` is given.
enum Input {
    /// A file with this text.
    Text(String),
    /// A file with these bytes.
    Bytes(Vec<u8>),
    /// A file of this text padded with zero bytes to this size (sparse: nothing is written).
    Padded(String, u64),
    /// No file at all.
    Missing,
    /// A directory.
    Directory,
    /// An existing path outside the temporary directory (device files).
    Existing(&'static str),
}

/// One broken study.
struct Case {
    name: &'static str,
    input: Input,
    /// `LINE:COLUMN` after the file name; "" where the error has no location, "?" where any
    /// location will do (random bytes).
    at: &'static str,
    /// What the rest of the first stderr line holds: the field and the complaint.
    needles: &'static [&'static str],
}

fn case(
    name: &'static str,
    input: Input,
    at: &'static str,
    needles: &'static [&'static str],
) -> Case {
    Case {
        name,
        input,
        at,
        needles,
    }
}

fn text(t: impl Into<String>) -> Input {
    Input::Text(t.into())
}

/// Reproducible bytes of a xorshift generator.
fn garbage(len: usize, mut state: u64) -> Vec<u8> {
    (0..len)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 32) as u8
        })
        .collect()
}

/// A billion laughs: ten anchors, each a sequence of ten aliases of the one before.
fn alias_bomb() -> String {
    let mut s = GOOD.replace("  mach: [0.3, 0.5]\n", "  mach: &a0 [0.3, 0.5]\n");
    for i in 1..10 {
        let aliases = vec![format!("*a{}", i - 1); 10].join(", ");
        s.push_str(&format!("x{i}: &a{i} [{aliases}]\n"));
    }
    s
}

/// The corpus: data, one case per entry, grouped by what is wrong.
#[allow(clippy::too_many_lines)] // a table, not logic
fn corpus() -> Vec<Case> {
    use Input::*;
    vec![
        // Syntax.
        case(
            "unclosed-flow",
            text(good("[0.3, 0.5]", "[0.3, 0.5")),
            "?",
            &["did not find expected"],
        ),
        case(
            "bad-indentation",
            text(good("  time:", " time:")),
            "?",
            &["did not find expected key"],
        ),
        case(
            "tab-indentation",
            text(good("  time:", "\ttime:")),
            "?",
            &["cannot start any token"],
        ),
        case(
            "unterminated-quote",
            text(good("name: t", "name: \"t")),
            "?",
            &["quoted scalar"],
        ),
        case(
            "two-documents",
            text(format!("{GOOD}---\nname: u\n")),
            "",
            &["more than one document"],
        ),
        case("empty-file", text(""), "?", &["missing field `name`"]),
        case(
            "not-a-mapping",
            text("- name: t\n"),
            "?",
            &["expected struct Study"],
        ),
        case(
            "tag",
            text(good("[0.3, 0.5]", "!axis [0.3, 0.5]")),
            "6:9",
            &["grid.mach", "YAML tags"],
        ),
        // Unknown and misspelt keys at every level.
        case(
            "top-key",
            text(good("analysis:", "analysys:")),
            "7:1",
            &["unknown field `analysys`", "did you mean `analysis`?"],
        ),
        case(
            "base-key",
            text(good("  time:", "  resolutoin: 8\n  time:")),
            "4:3",
            &["base", "did you mean `resolution`?"],
        ),
        case(
            "viscosity-key",
            text(good("alpha: 1.0", "alpah: 1.0")),
            "3:34",
            &["base.viscosity", "did you mean `alpha`?"],
        ),
        case(
            "time-key",
            text(good("end: 0.2", "ned: 0.2")),
            "4:11",
            &["base.time", "did you mean `end`?"],
        ),
        case(
            "driving-key",
            text(full(
                "    kind: ornstein-uhlenbeck",
                "    kind: ornstein-uhlenbeck\n    enrgy: 0.1",
            )),
            "7:5",
            &["base.driving", "did you mean `energy`?"],
        ),
        case(
            "calibration-key",
            text(full("tolerance: 0.1", "tolerence: 0.1")),
            "7:20",
            &["base.driving.calibration", "did you mean `tolerance`?"],
        ),
        case(
            "initial-key",
            text(full("kmax: 2", "kmx: 2")),
            "8:14",
            &["base.initial", "did you mean `kmax`?"],
        ),
        case(
            "eos-key",
            text(good(
                "  time:",
                "  eos: { kind: isothermal, cz: 1.0 }\n  time:",
            )),
            "4:28",
            &["base.eos", "unknown field `cz`"],
        ),
        case(
            "analysis-key",
            text(good("  spectra:", "  reynold: true\n  spectra:")),
            "8:3",
            &["analysis", "did you mean `reynolds`?"],
        ),
        case(
            "spectra-key",
            text(good("every: 0.1", "evry: 0.1")),
            "8:34",
            &["analysis.spectra", "did you mean `every`?"],
        ),
        case(
            "unknown-variant",
            text(good("switch: constant", "switch: morris-monaghn")),
            "3:24",
            &["base.viscosity.switch", "did you mean `morris-monaghan`?"],
        ),
        case(
            "report-variant",
            text(format!("{GOOD}report: [summry]\n")),
            "9:10",
            &["report[0]", "did you mean `summary`?"],
        ),
        case(
            "axis-key",
            text(good("  mach:", "  sed:")),
            "6:3",
            &[
                "grid.sed",
                "unknown parameter `sed`",
                "did you mean `seed`?",
            ],
        ),
        case(
            "axis-path-key",
            text(full("viscosity.alpha_min:", "viscosity.alpah_min:")),
            "14:3",
            &["grid.viscosity.alpah_min", "did you mean `alpha_min`?"],
        ),
        case(
            "axis-below-a-value",
            text(good("  mach:", "  mach.x:")),
            "6:3",
            &["grid.mach.x", "has no fields"],
        ),
        case(
            "exclude-key",
            text(full(
                "viscosity.alpha_min: 0.1 }",
                "viscosity.alpha_mn: 0.1 }",
            )),
            "18:5",
            &["exclude.0", "did you mean `alpha_min`?"],
        ),
        case(
            "zip-key",
            text(full("[resolution, mach]", "[resolution, mahc]")),
            "16:5",
            &["zip.0", "`mahc` is not a grid axis"],
        ),
        // Wrong types.
        case(
            "name-type",
            text(good("name: t", "name: [t]")),
            "1:7",
            &["name", "expected a string"],
        ),
        case(
            "resolution-type",
            text(good("  time:", "  resolution: eight\n  time:")),
            "4:15",
            &["base.resolution", "expected usize"],
        ),
        case(
            "grid-type",
            text(good("  mach: [0.3, 0.5]", "  - 0.3")),
            "6:3",
            &["grid", "expected a map"],
        ),
        case(
            "axis-scalar",
            text(good("[0.3, 0.5]", "0.3")),
            "6:9",
            &["grid.mach", "expected a sequence"],
        ),
        case(
            "axis-value-type",
            text(full("[8, 12]", "[8, 12.5]")),
            "12:3",
            &["grid.resolution", "value 12.5", "expected usize"],
        ),
        case(
            "report-type",
            text(full("report: [summary]", "report: summary")),
            "21:9",
            &["report", "expected a sequence"],
        ),
        case(
            "zip-type",
            text(full("  - [resolution, mach]", "  - resolution")),
            "16:5",
            &["zip[0]", "expected a sequence"],
        ),
        case(
            "exclude-type",
            text(full(
                "  - { resolution: 12, viscosity.alpha_min: 0.1 }",
                "  resolution: 12",
            )),
            "18:3",
            &["exclude", "expected a sequence"],
        ),
        case(
            "bool-type",
            text(good("alpha: 1.0", "alpha: 1.0, balsara: maybe")),
            "3:55",
            &["base.viscosity.balsara", "expected a boolean"],
        ),
        case(
            "seed-negative",
            text(good("  mach: [0.3, 0.5]", "  seed: [1, -2]")),
            "6:3",
            &["grid.seed", "value -2"],
        ),
        case(
            "number-overflow",
            text(good("[0.3, 0.5]", "[0.3, 1e999]")),
            "6:3",
            &["grid.mach", "1e999"],
        ),
        // Out of range, non-finite and contradictory values in base.
        case(
            "base-resolution-range",
            text(good("  time:", "  resolution: 2\n  time:")),
            "4:3",
            &["base.resolution", "allowed 4 to 1024"],
        ),
        case(
            "base-mach-zero",
            text(
                good("  mach: [0.3, 0.5]", "  seed: [1, 2]")
                    .replace("  time:", "  mach: 0\n  time:"),
            ),
            "4:3",
            &["base.mach", "must be positive"],
        ),
        case(
            "base-nan",
            text(good("alpha: 1.0", "alpha: .nan")),
            "3:41",
            &["base.viscosity.alpha", "not a finite number"],
        ),
        case(
            "base-inf",
            text(good("end: 0.2", "end: .inf")),
            "4:16",
            &["base.time.end", "not a finite number"],
        ),
        case(
            "base-negative-inf",
            text(full("tolerance: 0.1", "tolerance: -.inf")),
            "7:31",
            &["base.driving.calibration.tolerance", "not a finite number"],
        ),
        case(
            "base-float-tag-nan",
            text(good("alpha: 1.0", "alpha: !!float .NaN")),
            "3:41",
            &["base.viscosity.alpha", "not a finite number"],
        ),
        case(
            "base-time-negative",
            text(good("end: 0.2", "end: -1")),
            "4:11",
            &["base.time.end", "must be positive"],
        ),
        case(
            "base-alpha-order",
            text(good(
                "switch: constant, alpha: 1.0",
                "switch: cullen-dehnen, alpha_min: 0.5, alpha_max: 0.2",
            )),
            "3:55",
            &["base.viscosity.alpha_max", "at least viscosity.alpha_min"],
        ),
        case(
            "base-switch-contradiction",
            text(good("alpha: 1.0", "alpha_min: 0.1")),
            "3:34",
            &[
                "base.viscosity.alpha_min",
                "only a viscosity switch uses it",
            ],
        ),
        case(
            "base-energy-and-calibration",
            text(full(
                "    kind: ornstein-uhlenbeck",
                "    kind: ornstein-uhlenbeck\n    energy: 0.01",
            )),
            "8:5",
            &["base.driving.calibration", "remove one of the two"],
        ),
        case(
            "base-initial-mach",
            text(full("mach: 0 }", "mach: -0.1 }")),
            "8:23",
            &["base.initial.mach", "must be 0 (at rest) or positive"],
        ),
        case(
            "base-amplitude-without-shear-wave",
            text(good("  time:", "  initial: { amplitude: 0.01 }\n  time:")),
            "4:14",
            &["base.initial.amplitude", "only a wave has an amplitude"],
        ),
        case(
            "base-shear-wave-mach",
            text(good(
                "  time:",
                "  initial: { field: shear-wave, mach: 0.1 }\n  time:",
            )),
            "4:33",
            &["base.initial.mach", "a wave's is its amplitude"],
        ),
        case(
            "base-shear-wave-amplitude",
            text(good(
                "  time:",
                "  initial: { field: shear-wave, amplitude: 2 }\n  time:",
            )),
            "4:33",
            &["base.initial.amplitude", "2: allowed above 0 and at most 1"],
        ),
        case(
            "base-sound-wave-amplitude",
            text(good(
                "  time:",
                "  initial: { field: sound-wave, amplitude: 0.5 }\n  time:",
            )),
            "4:33",
            &[
                "base.initial.amplitude",
                "0.5: allowed above 0 and at most 0.1",
            ],
        ),
        case(
            "base-sod-density-ratio",
            text(good(
                "  time:",
                "  initial: { field: sod-tube, density_ratio: 1.5 }\n  time:",
            )),
            "4:31",
            &[
                "base.initial.density_ratio",
                "1.5: allowed above 0 and below 1",
            ],
        ),
        case(
            "base-density-ratio-without-sod",
            text(good(
                "  time:",
                "  initial: { density_ratio: 0.5 }\n  time:",
            )),
            "4:14",
            &[
                "base.initial.density_ratio",
                "only the Sod tube has a density ratio",
            ],
        ),
        case(
            "base-sod-adiabatic",
            text(good(
                "  time:",
                "  eos: { kind: adiabatic, gamma: 1.4 }\n  initial: { field: sod-tube }\n  time:",
            )),
            "4:3",
            &["base.eos", "the isothermal one"],
        ),
        case(
            "base-initial-field",
            text(good("  time:", "  initial: { field: shear }\n  time:")),
            "4:21",
            &["base.initial.field", "unknown variant `shear`"],
        ),
        case(
            "base-lattice",
            text(good("  time:", "  lattice: glas\n  time:")),
            "4:12",
            &["base.lattice", "unknown variant `glas`"],
        ),
        case(
            "base-gamma",
            text(good(
                "  time:",
                "  eos: { kind: adiabatic, gamma: 1.0 }\n  time:",
            )),
            "4:27",
            &["base.eos.gamma", "greater than 1"],
        ),
        case(
            "driving-type",
            text(full(
                "    kind: ornstein-uhlenbeck",
                "    kind: ornstein-uhlenbeck\n    decay: \"x\"",
            )),
            "7:12",
            &["base.driving.decay", "expected f64"],
        ),
        case(
            "calibration-type",
            text(full("max_trials: 2", "max_trials: -2")),
            "7:48",
            &["base.driving.calibration.max_trials", "expected u32"],
        ),
        case(
            "driving-none-with-fields",
            text(good(
                "  time:",
                "  driving: { kind: none, energy: 1.0 }\n  time:",
            )),
            "4:12",
            &["base.driving", "kind none has no other fields"],
        ),
        case(
            "eos-missing-field",
            text(good("  time:", "  eos: { kind: adiabatic }\n  time:")),
            "4:8",
            &["base.eos", "takes `gamma`"],
        ),
        case(
            "segments-zero",
            text(format!("{GOOD}segments: 0\n")),
            "9:1",
            &["segments", "must be positive"],
        ),
        case(
            "segments-too-many",
            text(format!("{GOOD}segments: 1.0e-9\n")),
            "9:1",
            &["segments", "at most 100000 segments"],
        ),
        // Out of range, non-finite and contradictory values in every axis.
        case(
            "axis-resolution",
            text(full("[8, 12]", "[8, 2000]")),
            "12:3",
            &["grid.resolution", "allowed 4 to 1024"],
        ),
        case(
            "axis-mach",
            text(good("[0.3, 0.5]", "[0.3, -1]")),
            "6:3",
            &["grid.mach", "must be positive"],
        ),
        case(
            "axis-nan",
            text(full("[0.1, 0.5]", "[0.05, .nan]")),
            "14:31",
            &["grid.viscosity.alpha_min[1]", "not a finite number"],
        ),
        case(
            "axis-inf",
            text(good("  mach: [0.3, 0.5]", "  viscosity.alpha: [1.0, .inf]")),
            "6:26",
            &["grid.viscosity.alpha[1]", "not a finite number"],
        ),
        case(
            "axis-alpha-order",
            text(full("[0.1, 0.5]", "[0.1, 2.0]")),
            "4:41",
            &["base.viscosity.alpha_max", "at least viscosity.alpha_min"],
        ),
        case(
            "axis-switch-contradiction",
            text(good("  mach: [0.3, 0.5]", "  viscosity.alpha_min: [0.1]")),
            "6:3",
            &[
                "grid.viscosity.alpha_min",
                "only a viscosity switch uses it",
            ],
        ),
        case(
            "axis-eta",
            text(good("  mach: [0.3, 0.5]", "  eta: [1.2, 0.1]")),
            "6:3",
            &["grid.eta", "must lie in (0.8, 2.5]"],
        ),
        case(
            "axis-kernel",
            text(good("  mach: [0.3, 0.5]", "  kernel: [cubic, cubc]")),
            "6:3",
            &["grid.kernel", "value cubc", "unknown variant"],
        ),
        case(
            "axis-driving-decay",
            text(full(
                "  mach: [0.3, 1.0]",
                "  mach: [0.3, 1.0]\n  driving.decay: [1.0, -1.0]",
            )),
            "14:3",
            &["grid.driving.decay", "must be positive"],
        ),
        case(
            "axis-calibration",
            text(full(
                "  mach: [0.3, 1.0]",
                "  mach: [0.3, 1.0]\n  driving.calibration.max_trials: [2, 50]",
            )),
            "14:3",
            &["grid.driving.calibration.max_trials", "allowed 1 to 20"],
        ),
        case(
            "axis-initial-kmax",
            text(full(
                "  mach: [0.3, 1.0]",
                "  mach: [0.3, 1.0]\n  initial.kmax: [3, 0]",
            )),
            "14:3",
            &["grid.initial.kmax", "allowed 1 to 64"],
        ),
        case(
            "axis-time-end",
            text(good("  mach: [0.3, 0.5]", "  time.end: [0.2, -1.0]")),
            "6:3",
            &["grid.time.end", "must be positive"],
        ),
        case(
            "axis-courant",
            text(good("  mach: [0.3, 0.5]", "  timestep.courant: [0.3, 0.0]")),
            "6:3",
            &["grid.timestep.courant"],
        ),
        case(
            "axis-seed-overflow",
            text(good(
                "  mach: [0.3, 0.5]",
                "  seed: [1, 18446744073709551616]",
            )),
            "6:13",
            &["grid.seed[1]", "out of range"],
        ),
        // Empty and duplicate axes, zip and exclude.
        case(
            "empty-axis",
            text(good("[0.3, 0.5]", "[]")),
            "6:3",
            &["grid.mach", "at least one value"],
        ),
        case(
            "duplicate-value",
            text(good("[0.3, 0.5]", "[0.3, 0.30]")),
            "6:3",
            &["grid.mach", "appears twice"],
        ),
        case(
            "duplicate-axis",
            text(good(
                "  mach: [0.3, 0.5]",
                "  mach: [0.3, 0.5]\n  mach: [0.7]",
            )),
            "7:3",
            &["grid", "duplicate key `mach`"],
        ),
        case(
            "zip-unequal",
            text(full("  mach: [0.3, 1.0]", "  mach: [0.3, 1.0, 2.0]")),
            "16:5",
            &["zip.0", "same number of values"],
        ),
        case(
            "zip-twice",
            text(full(
                "  - [resolution, mach]",
                "  - [resolution, mach]\n  - [mach, viscosity.alpha_min]",
            )),
            "17:5",
            &["zip.1", "in two zip groups"],
        ),
        case(
            "exclude-matches-nothing",
            text(full(
                "{ resolution: 12, viscosity.alpha_min: 0.1 }",
                "{ resolution: 16 }",
            )),
            "18:5",
            &["exclude.0", "matches no point"],
        ),
        case(
            "exclude-zipped-never-meet",
            text(full(
                "{ resolution: 12, viscosity.alpha_min: 0.1 }",
                "{ resolution: 12, mach: 0.3 }",
            )),
            "18:5",
            &["exclude.0", "matches no point"],
        ),
        case(
            "exclude-base-value",
            text(good(
                "  mach: [0.3, 0.5]\n",
                "  mach: [0.3, 0.5]\nexclude:\n  - { seed: 7 }\n",
            )),
            "8:5",
            &["exclude.0", "matches no point"],
        ),
        case(
            "too-many-points",
            text(good(
                "  mach: [0.3, 0.5]",
                &format!(
                    "  seed: [{}]\n  initial.kmax: [{}]\n  resolution: [{}]",
                    (1..=1000)
                        .map(|i| i.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    (1..=64)
                        .map(|i| i.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    (4..=100)
                        .map(|i| i.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                ),
            )),
            "5:1",
            &["grid", "more than 10000 points"],
        ),
        // The analysis window and its spectra.
        case(
            "window-after-end",
            text(good("to: 0.2", "to: 0.5")),
            "8:3",
            &["analysis.spectra", "to <= time.end"],
        ),
        case(
            "window-reversed",
            text(good("from: 0.1, to: 0.2", "from: 0.2, to: 0.1")),
            "8:3",
            &["analysis.spectra", "from <= to"],
        ),
        case(
            "window-negative",
            text(good("from: 0.1", "from: -0.1")),
            "8:3",
            &["analysis.spectra", "0 <= from"],
        ),
        case(
            "window-axis-end",
            text(good("  mach: [0.3, 0.5]", "  time.end: [0.2, 0.15]")),
            "8:3",
            &["analysis.spectra", "time.end (0.15)"],
        ),
        case(
            "every-zero",
            text(good("every: 0.1", "every: 0")),
            "8:34",
            &["analysis.spectra.every", "must be positive"],
        ),
        case(
            "fit-reversed",
            text(good("every: 0.1", "every: 0.1, fit: [10, 5]")),
            "8:46",
            &["analysis.spectra.fit", "0 < kmin < kmax"],
        ),
        case(
            "spectra-grid",
            text(good("every: 0.1", "every: 0.1, grid: 1")),
            "8:46",
            &["analysis.spectra.grid", "allowed 2 to 1024"],
        ),
        case(
            "no-fields",
            text(good("every: 0.1", "every: 0.1, fields: []")),
            "8:46",
            &["analysis.spectra.fields", "at least one"],
        ),
        // Hostile files.
        // Small bombs pass serde_yaml's repetition limit first (no location), wide ones ours.
        case("alias-bomb", text(alias_bomb()), "", &["YAML aliases"]),
        case(
            "alias-wide",
            text(good(
                "  mach: [0.3, 0.5]",
                &format!(
                    "  mach: &wide [{}]\n  seed: [{}]",
                    vec!["0.3"; 2000].join(", "),
                    vec!["*wide"; 60].join(", ")
                ),
            )),
            "?",
            &[
                "grid.seed",
                "more than 100000 values with YAML aliases expanded",
            ],
        ),
        case(
            "flow-nesting-1e5",
            text(good(
                "[0.3, 0.5]",
                &format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)),
            )),
            "?",
            &["a study nests at most 32 levels"],
        ),
        case(
            "block-nesting-1e5",
            text(good(
                "  mach: [0.3, 0.5]",
                &format!("  mach:\n    {}0.3", "- ".repeat(100_000)),
            )),
            "?",
            &["grid.mach", "nested more than 32 levels deep"],
        ),
        case(
            "nesting-33",
            text(good(
                "[0.3, 0.5]",
                &format!("{}0.3{}", "[".repeat(33), "]".repeat(33)),
            )),
            "6:39",
            &["grid.mach", "nested more than 32 levels deep"],
        ),
        case(
            "huge-file",
            Padded(GOOD.to_owned(), 100 << 20),
            "",
            &["104857600 bytes", "at most 1048576 bytes"],
        ),
        case("binary-garbage", Bytes(garbage(4096, 0x5eed)), "?", &[]),
        case(
            "invalid-utf8",
            Bytes([GOOD.as_bytes(), b"description: caf\xe9\n"].concat()),
            "9:17",
            &["byte 0xe9 is not UTF-8"],
        ),
        case(
            "nul-bytes",
            Bytes(good("name: t", "name: t\0\0").into_bytes()),
            "?",
            &["control characters"],
        ),
        case("missing-file", Missing, "", &["No such file"]),
        case("directory", Directory, "", &["directory"]),
        case(
            "dev-zero",
            Existing("/dev/zero"),
            "",
            &["at most 1048576 bytes"],
        ),
    ]
}

/// The bound on each run. A broken study is refused in under 10 ms here (release, 2 shared
/// cores), the slowest, 10^5-deep block nesting, in about 40 ms: 2 s leaves a margin of about 50
/// for a loaded machine. This is the behaviour the issue asks for, not a benchmark.
const BOUND: Duration = Duration::from_secs(2);

/// Write `input` under `dir` as `name.yaml` (or not, for the paths that are not files).
fn materialise(dir: &Path, name: &str, input: &Input) -> PathBuf {
    let path = dir.join(format!("{name}.yaml"));
    match input {
        Input::Text(t) => fs::write(&path, t).expect("write study"),
        Input::Bytes(b) => fs::write(&path, b).expect("write study"),
        Input::Padded(t, size) => {
            fs::write(&path, t).expect("write study");
            let f = fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .expect("open");
            f.set_len(*size).expect("pad study");
        }
        Input::Missing => {}
        Input::Directory => fs::create_dir(&path).expect("make directory"),
        Input::Existing(p) => return PathBuf::from(p),
    }
    path
}

/// What is wrong with the outcome of `case` (empty: nothing).
fn check(case: &Case, path: &Path, code: Option<i32>, stderr: &str, took: Duration) -> Vec<String> {
    let mut wrong = Vec::new();
    let first = stderr.lines().next().unwrap_or("");
    if code != Some(2) {
        wrong.push(format!("exit code {code:?}, not 2"));
    }
    if took > BOUND {
        wrong.push(format!("took {took:?}, more than {BOUND:?}"));
    }
    for bad in ["panicked", "RUST_BACKTRACE", "stack backtrace"] {
        if stderr.contains(bad) {
            wrong.push(format!("stderr has {bad:?}"));
        }
    }
    let file = path_str(path);
    let rest = match case.at {
        "" => first
            .strip_prefix("error: ")
            .filter(|r| r.contains(file))
            .map(|r| r.split_once(file).map_or(r, |(_, after)| after)),
        at => first
            .strip_prefix("error: ")
            .and_then(|r| r.strip_prefix(file))
            .and_then(|r| r.strip_prefix(':'))
            .and_then(|r| {
                let (loc, msg) = r.split_once(": ")?;
                let mut parts = loc.split(':');
                let (l, c) = (parts.next()?, parts.next()?);
                let numbers = [l, c]
                    .iter()
                    .all(|p| p.parse::<usize>().is_ok_and(|n| n > 0));
                let located = numbers && (at == "?" || at == loc);
                located.then_some(msg)
            }),
    };
    match rest {
        None if case.at.is_empty() => wrong.push(format!(
            "first line does not start with `error: ` and name {file}"
        )),
        None => wrong.push(format!(
            "first line does not start with `error: {file}:{}: `",
            case.at
        )),
        Some(msg) => {
            for n in case.needles {
                if !msg.contains(n) {
                    wrong.push(format!("first line lacks {n:?}"));
                }
            }
        }
    }
    wrong
}

#[test]
fn every_broken_study_exits_2_quickly_with_a_located_first_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = dir.path().join("cache");
    let cases = corpus();
    assert!(cases.len() >= 40, "the corpus has {} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let path = materialise(dir.path(), case.name, &case.input);
        let start = Instant::now();
        let out = Command::new(reynolds_bin())
            .args([
                "plan",
                path_str(&path),
                "--no-estimate",
                "--cache",
                path_str(&cache),
            ])
            .env("RUST_BACKTRACE", "1")
            .output()
            .expect("reynolds runs");
        let took = start.elapsed();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let first = stderr.lines().next().unwrap_or("");
        println!(
            "{:<28} {:>5.0} ms  {first}",
            case.name,
            took.as_secs_f64() * 1e3
        );
        let wrong = check(case, &path, out.status.code(), &stderr, took);
        if !wrong.is_empty() {
            failures.push(format!(
                "{}: {}\n  stderr: {stderr}",
                case.name,
                wrong.join("; ")
            ));
        }
    }
    assert!(!cache.exists(), "planning a broken study created a cache");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The two valid studies the cases start from, and the shipped ones, plan: the cases fail for
/// the one thing each changes.
#[test]
fn the_studies_the_cases_start_from_are_valid() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = dir.path().join("cache");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies");
    let mut paths = vec![
        materialise(dir.path(), "good", &Input::Text(GOOD.to_owned())),
        materialise(dir.path(), "full", &Input::Text(FULL.to_owned())),
    ];
    paths.extend(
        ["tiny", "re-vs-mach", "phantom-turbdrive-32"].map(|s| shipped.join(format!("{s}.yaml"))),
    );
    for path in paths {
        let out = Command::new(reynolds_bin())
            .args([
                "plan",
                path_str(&path),
                "--no-estimate",
                "--cache",
                path_str(&cache),
            ])
            .output()
            .expect("reynolds runs");
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
