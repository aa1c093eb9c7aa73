//! Expansion of a study into fully resolved points: the cartesian product of the grid axes (zip
//! groups advance together), exclude filters applied, defaults resolved, every invariant checked.
//! The order is deterministic: axes sorted by path, the first axis varying slowest.

use reynolds_engine::config::Viscosity as EngineViscosity;
use reynolds_engine::{DrivingConfig, DrivingKind, EngineConfig, EngineError, Eos};

use super::yaml::suggest;
use super::{
    Analysis, Base, Driving, Field, GridSize, Loaded, MachCalibration, StudyError, Switch, Value,
    VelocityField,
};

/// One point of a study, every value concrete. Serialised (JSON) for the Slurm executor's jobs,
/// which rebuild the head's graph from it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Point {
    /// Short name from the axis values, e.g. `mach0.3_resolution8_viscosity.alpha0.5`
    /// (`base` for a study without a grid); file names under results/ use it.
    pub id: String,
    /// The base settings with this point's axis values applied.
    pub base: Base,
    /// What the engine runs.
    pub engine: EngineConfig,
    /// The viscosity switch.
    pub switch: Switch,
    /// The floor of alpha (for the constant switch, alpha itself).
    pub alpha_min: f64,
    /// Ends of the simulation segments (the last is time.end); the first starts at 0.
    pub segments: Vec<f64>,
    /// Times of the analysed snapshots.
    pub snapshots: Vec<f64>,
    /// Grid cells per side of the spectra.
    pub grid: usize,
    /// Fields whose spectra are taken.
    pub fields: Vec<Field>,
    /// Range of the power-law fit, if any.
    pub fit: Option<[f64; 2]>,
    /// Whether Re is estimated.
    pub reynolds: bool,
    /// Calibration of the driving energy to `base.mach` (driven points without an explicit
    /// energy); `engine.driving.energy` is then the first trial's, the guess.
    pub calibration: Option<MachCalibration>,
}

impl Point {
    /// This point driven at `energy` instead (a calibration trial).
    pub fn with_driving_energy(&self, energy: f64) -> Point {
        let mut p = self.clone();
        p.engine.driving.energy = energy;
        p
    }
}

/// Largest number of segments or snapshots of one point (a typo guard: `every: 1e-9`).
const MAX_TIMES: usize = 100_000;

/// Most points of a study (studies/README.md): 10^4 expand and plan in about half a second.
const MAX_POINTS: usize = 10_000;

/// Round a time to 1e-9 so that `0.1 * 3` names the same snapshot as `0.3` in keys and files.
fn tidy(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// Where a study path lives in the tree of a point's settings (`{ base, analysis }`): an
/// analysis setting from the top (`analysis.spectra.from`), anything else in `base`.
fn in_tree(path: &str) -> String {
    if path.starts_with("analysis.") {
        path.to_owned()
    } else {
        format!("base.{path}")
    }
}

/// The tree of a point's settings: `{ base, analysis }`.
fn settings_tree(l: &Loaded) -> Result<Value, StudyError> {
    let s = &l.study;
    let base = serde_json::to_value(&s.base).map_err(|e| l.error("base", e))?;
    let analysis = serde_json::to_value(&s.analysis).map_err(|e| l.error("analysis", e))?;
    Ok(serde_json::json!({ "base": base, "analysis": analysis }))
}

fn get<'a>(root: &'a Value, path: &str) -> Result<&'a Value, String> {
    let mut v = root;
    for seg in path.split('.') {
        let Value::Object(map) = v else {
            return Err(format!("`{seg}` is below a setting that has no fields"));
        };
        match map.get(seg) {
            Some(next) => v = next,
            None => {
                let keys: Vec<&str> = map.keys().map(String::as_str).collect();
                let hint =
                    suggest(seg, &keys).map_or(String::new(), |s| format!("; did you mean `{s}`?"));
                return Err(format!(
                    "unknown parameter `{seg}`, expected one of {}{hint}",
                    keys.iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
    }
    Ok(v)
}

fn set(root: &mut Value, path: &str, value: Value) {
    let mut v = root;
    for seg in path.split('.') {
        match v {
            Value::Object(map) => v = map.entry(seg.to_owned()).or_insert(Value::Null),
            _ => return,
        }
    }
    *v = value;
}

/// Equal as study values: numbers by value (3 == 3.0), the rest structurally.
fn same(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

fn render(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Every axis names a base or analysis setting and has distinct values (a zipped axis may
/// repeat values: its group's cases must differ, which [`units`] checks).
fn check_axes(l: &Loaded, tree: &Value) -> Result<(), StudyError> {
    let s = &l.study;
    for (path, values) in &s.grid {
        let at = format!("grid.{path}");
        if path == "analysis" {
            return Err(l.error(
                &at,
                "an analysis axis names a setting inside it, e.g. `analysis.spectra`",
            ));
        }
        get(tree, &in_tree(path)).map_err(|e| l.error(&at, e))?;
        if values.is_empty() {
            return Err(l.error(&at, "an axis needs at least one value"));
        }
        if s.zip.iter().flatten().any(|a| a == path) {
            continue;
        }
        for (i, v) in values.iter().enumerate() {
            if values[..i].iter().any(|w| same(v, w)) {
                return Err(l.error(&at, format!("value {} appears twice", render(v))));
            }
        }
    }
    Ok(())
}

/// Units of the product, sorted: each zip group (checked), then every axis not in a group.
fn units(l: &Loaded) -> Result<Vec<Vec<&str>>, StudyError> {
    let s = &l.study;
    let mut units: Vec<Vec<&str>> = Vec::new();
    for (g, group) in s.zip.iter().enumerate() {
        let at = format!("zip.{g}");
        let mut len = None;
        for axis in group {
            let Some(values) = s.grid.get(axis) else {
                return Err(l.error(&at, format!("`{axis}` is not a grid axis")));
            };
            if units.iter().flatten().any(|a| a == axis) {
                return Err(l.error(&at, format!("`{axis}` is in two zip groups")));
            }
            if *len.get_or_insert(values.len()) != values.len() {
                return Err(l.error(&at, "zipped axes need the same number of values"));
            }
        }
        distinct_cases(l, &at, group)?;
        distinct_names(l, group)?;
        units.push(group.iter().map(String::as_str).collect());
    }
    for axis in s.grid.keys() {
        if !units.iter().flatten().any(|a| a == axis) {
            units.push(vec![axis]);
        }
    }
    units.sort();
    Ok(units)
}

/// The cases of a zip group (its axes' i-th values together) are all different.
fn distinct_cases(l: &Loaded, at: &str, group: &[String]) -> Result<(), StudyError> {
    let s = &l.study;
    let Some(n) = group.first().and_then(|a| s.grid.get(a)).map(Vec::len) else {
        return Ok(());
    };
    // Numbers by value, as `same` compares them (3 and 3.0 are one case).
    let word = |v: &Value| {
        v.as_f64()
            .map_or_else(|| v.to_string(), |x| format!("{x:e}"))
    };
    let mut seen = std::collections::HashMap::new();
    for i in 0..n {
        let case: Vec<String> = group.iter().map(|a| word(&s.grid[a][i])).collect();
        if let Some(j) = seen.insert(case, i) {
            return Err(l.error(at, format!("cases {j} and {i} are the same")));
        }
    }
    Ok(())
}

/// A group named by its `case` axis has a different name at each case (they name the points).
fn distinct_names(l: &Loaded, group: &[String]) -> Result<(), StudyError> {
    let Some(names) = group
        .iter()
        .find(|a| *a == "case")
        .map(|a| &l.study.grid[a])
    else {
        return Ok(());
    };
    for (i, v) in names.iter().enumerate() {
        if names[..i].iter().any(|w| same(v, w)) {
            return Err(l.error(
                "grid.case",
                format!("case {} appears twice: it names the points", render(v)),
            ));
        }
    }
    Ok(())
}

/// Expand a loaded study into its points.
pub fn expand(l: &Loaded) -> Result<Vec<Point>, StudyError> {
    let s = &l.study;
    plain_name(&s.name).map_err(|e| l.error("name", e))?;
    let tree = settings_tree(l)?;
    check_axes(l, &tree)?;
    let units = units(l)?;
    for (f, filter) in s.exclude.iter().enumerate() {
        for path in filter.keys() {
            get(&tree, &in_tree(path)).map_err(|e| l.error(&format!("exclude.{f}"), e))?;
        }
    }

    let lens: Vec<usize> = units.iter().map(|u| s.grid[u[0]].len()).collect();
    // Bounded before anything is allocated: the product of a few long axes overflows usize
    // (wrapping in release) or asks for terabytes (an abort, no error).
    let total = lens
        .iter()
        .try_fold(1usize, |t, &n| t.checked_mul(n))
        .filter(|&t| t <= MAX_POINTS)
        .ok_or_else(|| {
            l.error(
                "grid",
                format!("more than {MAX_POINTS} points: use fewer or shorter axes, or zip"),
            )
        })?;
    let mut points = Vec::with_capacity(total);
    let mut index = vec![0usize; units.len()];
    let mut matched = vec![false; s.exclude.len()];
    for _ in 0..total {
        let mut axes: Vec<(String, Value)> = units
            .iter()
            .zip(&index)
            .flat_map(|(u, &i)| {
                u.iter()
                    .map(move |a| (a.to_string(), s.grid[*a][i].clone()))
            })
            .collect();
        axes.sort_by(|a, b| a.0.cmp(&b.0));
        // Odometer: the last unit varies fastest.
        for d in (0..index.len()).rev() {
            index[d] += 1;
            if index[d] < lens[d] {
                break;
            }
            index[d] = 0;
        }
        let mut v = tree.clone();
        for (path, value) in &axes {
            set(&mut v, &in_tree(path), value.clone());
        }
        let mut excluded = false;
        for (f, filter) in s.exclude.iter().enumerate() {
            if filter
                .iter()
                .all(|(p, want)| get(&v, &in_tree(p)).is_ok_and(|got| same(got, want)))
            {
                (excluded, matched[f]) = (true, true);
            }
        }
        if excluded {
            continue;
        }
        let (b, analysis) = typed(l, &tree, &axes, v)?;
        points.push(resolve(l, b, &analysis, &axes)?);
    }
    // A filter that drops nothing is a typo (a value not on its axis, zipped values that never
    // meet) that would otherwise run the points it was meant to drop.
    if let Some(f) = matched.iter().position(|m| !m) {
        return Err(l.error(
            &format!("exclude.{f}"),
            "matches no point: each of its values must be one its parameter takes",
        ));
    }
    Ok(points)
}

/// Longest study or point name: file names under results/ are made from them (most file
/// systems allow 255 bytes; spectra add a field and a suffix).
const MAX_NAME: usize = 200;

/// A study's or point's name is a plain file name under results/: letters, digits, `.`, `_`,
/// `-`, not starting with `.` (so neither `..` nor a hidden file), at most [`MAX_NAME`] bytes.
/// A name is never a path: `../x` or `/abs` would write outside the results folder.
fn plain_name(name: &str) -> Result<(), String> {
    let bad = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "._-".contains(*c)));
    if let Some(c) = bad {
        return Err(format!(
            "`{}`: {c:?} is not allowed; a name is a plain file name (letters, digits, `.`, \
             `_`, `-`), not a path",
            name.escape_default()
        ));
    }
    if name.is_empty() || name.starts_with('.') || name.len() > MAX_NAME {
        return Err(format!(
            "`{name}`: a name is 1 to {MAX_NAME} characters and does not start with `.`"
        ));
    }
    Ok(())
}

/// A point's settings tree `v` read as its base settings and analysis; an error names the axis
/// whose value does not fit.
fn typed(
    l: &Loaded,
    tree: &Value,
    axes: &[(String, Value)],
    v: Value,
) -> Result<(Base, Analysis), StudyError> {
    let Value::Object(mut m) = v else {
        return Err(l.error("grid", "settings are not a mapping"));
    };
    let base = serde_json::from_value(m.remove("base").unwrap_or_default());
    let analysis = serde_json::from_value(m.remove("analysis").unwrap_or_default());
    match (base, analysis) {
        (Ok(b), Ok(a)) => Ok((b, a)),
        (Err(e), _) | (_, Err(e)) => Err(axis_type_error(l, tree, axes, e)),
    }
}

/// Name the axis whose value does not fit its parameter (checked one at a time, only on error).
fn axis_type_error(
    l: &Loaded,
    tree: &Value,
    axes: &[(String, Value)],
    e: serde_json::Error,
) -> StudyError {
    for (path, value) in axes {
        let mut v = tree.clone();
        set(&mut v, &in_tree(path), value.clone());
        let fits = if path.starts_with("analysis.") {
            serde_json::from_value::<Analysis>(v["analysis"].take()).err()
        } else {
            serde_json::from_value::<Base>(v["base"].take()).err()
        };
        if let Some(e) = fits {
            return l.error(
                &format!("grid.{path}"),
                format!("value {}: {e}", render(value)),
            );
        }
    }
    l.error("grid", e)
}

/// Check one point's settings and make them concrete. Errors name the grid axis when the value
/// came from one, else the base setting.
/// Where a resolved setting came from: a grid axis if one set it, else the study's field.
struct Locate<'a> {
    l: &'a Loaded,
}

impl Locate<'_> {
    fn err(&self, field: &str, msg: String) -> StudyError {
        let grid = &self.l.study.grid;
        let axis = field
            .strip_prefix("base.")
            .filter(|f| grid.contains_key(*f))
            .map(str::to_owned)
            .or_else(|| {
                // An analysis setting an axis sets, wholly (`analysis.spectra` for the field
                // `analysis.spectra.every`) or in part (`analysis.spectra.from` for the window).
                let under = |a: &String| {
                    field == a
                        || field.starts_with(&format!("{a}."))
                        || a.starts_with(&format!("{field}."))
                };
                field
                    .starts_with("analysis.")
                    .then(|| grid.keys().find(|a| under(a)).cloned())?
            });
        match axis {
            Some(a) => self.l.error(&format!("grid.{a}"), msg),
            None => self.l.error(field, msg),
        }
    }
}

/// One point from the base settings with its axis values applied: every default resolved and
/// every invariant checked.
fn resolve(
    l: &Loaded,
    b: Base,
    analysis: &Analysis,
    axes: &[(String, Value)],
) -> Result<Point, StudyError> {
    let at = Locate { l };
    check_base(&b, &at)?;
    let (engine, alpha_min) = engine(&b, &at)?;
    let segments = segments(&b, l.study.segments, &at)?;
    let sp = &analysis.spectra;
    let (snapshots, grid) = snapshots(&b, sp, &at)?;
    let calibration = calibration(&b.driving).map_err(|(f, m)| at.err(f, m))?;
    let mut fields = sp.fields.clone();
    fields.sort();
    fields.dedup();
    Ok(Point {
        id: point_id(l, axes)?,
        switch: b.viscosity.switch,
        alpha_min,
        engine,
        segments,
        snapshots,
        grid,
        fields,
        fit: sp.fit,
        reynolds: analysis.reynolds,
        calibration,
        base: b,
    })
}

/// The ranges of the resolution, the Mach numbers and the initial field's modes.
fn check_base(b: &Base, at: &Locate<'_>) -> Result<(), StudyError> {
    if !(4..=1024).contains(&b.resolution) {
        return Err(at.err(
            "base.resolution",
            format!("{} particles per side: allowed 4 to 1024", b.resolution),
        ));
    }
    if !(b.mach.is_finite() && b.mach > 0.0) {
        return Err(at.err("base.mach", format!("{}: must be positive", b.mach)));
    }
    if let Some(m) = b.initial.mach {
        if !(m.is_finite() && m >= 0.0) {
            return Err(at.err(
                "base.initial.mach",
                format!("{m}: must be 0 (at rest) or positive"),
            ));
        }
    }
    if !(1..=64).contains(&b.initial.kmax) {
        return Err(at.err(
            "base.initial.kmax",
            format!("{}: allowed 1 to 64", b.initial.kmax),
        ));
    }
    if b.initial.field == VelocityField::SodTube && !matches!(b.eos, Eos::Isothermal { .. }) {
        return Err(at.err(
            "base.eos",
            "the Sod tube's exact solution is the isothermal one: use { kind: isothermal }".into(),
        ));
    }
    check_field(&b.initial, at)
}

/// The settings of the initial velocity field are those of its kind.
fn check_field(i: &super::Initial, at: &Locate<'_>) -> Result<(), StudyError> {
    let tube = i.field == VelocityField::SodTube;
    match i.density_ratio {
        Some(_) if !tube => {
            return Err(at.err(
                "base.initial.density_ratio",
                "only the Sod tube has a density ratio (initial.field: sod-tube)".into(),
            ))
        }
        Some(r) if !(r > 0.0 && r < 1.0) => {
            return Err(at.err(
                "base.initial.density_ratio",
                format!("{r}: allowed above 0 and below 1 (rho_R / rho_L)"),
            ))
        }
        _ => {}
    }
    match (i.field, i.mach, i.amplitude) {
        (VelocityField::Random | VelocityField::SodTube, _, Some(_)) => Err(at.err(
            "base.initial.amplitude",
            "only a wave has an amplitude (initial.field: shear-wave or sound-wave)".into(),
        )),
        (f, Some(_), _) if f.is_problem() => Err(at.err(
            "base.initial.mach",
            "only the random field has a Mach number (a wave's is its amplitude, the tube \
             starts at rest)"
                .into(),
        )),
        (VelocityField::ShearWave, _, Some(a)) if !(a > 0.0 && a <= 1.0) => Err(at.err(
            "base.initial.amplitude",
            format!("{a}: allowed above 0 and at most 1 (in units of the sound speed)"),
        )),
        (VelocityField::SoundWave, _, Some(a)) if !(a > 0.0 && a <= 0.1) => Err(at.err(
            "base.initial.amplitude",
            format!("{a}: allowed above 0 and at most 0.1 (delta rho / rho of a linear wave)"),
        )),
        _ => Ok(()),
    }
}

/// The switch's alpha at start, floor, ceiling and decay, with its defaults.
fn switch_settings(b: &Base, at: &Locate<'_>) -> Result<(f64, f64, f64, f64), StudyError> {
    let v = &b.viscosity;
    let defaults = EngineViscosity::default();
    match v.switch {
        Switch::Constant => {
            for (name, given) in [
                ("alpha_min", v.alpha_min),
                ("alpha_max", v.alpha_max),
                ("decay", v.decay),
            ] {
                if given.is_some() {
                    return Err(at.err(
                        &format!("base.viscosity.{name}"),
                        "only a viscosity switch uses it (switch: morris-monaghan); with switch \
                         constant set viscosity.alpha"
                            .into(),
                    ));
                }
            }
            // What the constant switch ignores is pinned by `EngineConfig::normalised`
            // (alpha_min = alpha_max = alpha: the summary's alpha_min is alpha itself).
            let a = v.alpha.unwrap_or(1.0);
            Ok((a, defaults.alpha_min, defaults.alpha_max, defaults.decay))
        }
        Switch::MorrisMonaghan | Switch::CullenDehnen => {
            // Morris & Monaghan starts at alpha_max above the paper's floor 0.05; Cullen & Dehnen
            // takes Phantom's defaults, floor 0 and start at the floor (the first derivative
            // evaluation raises alpha to alpha_loc where the flow compresses).
            let cd = v.switch == Switch::CullenDehnen;
            let lo = v
                .alpha_min
                .unwrap_or(if cd { 0.0 } else { defaults.alpha_min });
            let hi = v.alpha_max.unwrap_or(defaults.alpha_max);
            let start = v.alpha.unwrap_or(if cd { lo } else { hi });
            Ok((start, lo, hi, v.decay.unwrap_or(defaults.decay)))
        }
    }
}

/// The engine configuration of a point, normalised (settings without effect cannot split
/// identical runs' keys, nor show in results) and validated, and its alpha floor.
fn engine(b: &Base, at: &Locate<'_>) -> Result<(EngineConfig, f64), StudyError> {
    let (alpha, alpha_min, alpha_max, decay) = switch_settings(b, at)?;
    // Field by field onto the defaults: settings the study format does not expose keep the
    // engine's defaults (and still enter every key through the serialised configuration).
    let mut engine = EngineConfig {
        kernel: b.kernel,
        eta: b.eta.unwrap_or(b.kernel.default_eta()),
        eos: b.eos,
        timestep: b.timestep,
        driving: driving(&b.driving, b.mach),
        ..EngineConfig::default()
    };
    let (v, ev) = (&b.viscosity, &mut engine.viscosity);
    ev.switch = v.switch;
    (ev.alpha, ev.alpha_min, ev.alpha_max, ev.decay) = (alpha, alpha_min, alpha_max, decay);
    (ev.balsara, ev.beta, ev.nu, ev.bulk) = (v.balsara, v.beta, v.nu, v.bulk);
    let engine = engine.normalised();
    if let Err(EngineError::Config {
        field,
        value,
        reason,
    }) = engine.validate()
    {
        return Err(at.err(&format!("base.{field}"), format!("{value}: {reason}")));
    }
    Ok((engine, engine.viscosity.alpha_min))
}

/// Ends of the simulation segments, every `every` (default: one segment) up to time.end.
fn segments(b: &Base, every: Option<f64>, at: &Locate<'_>) -> Result<Vec<f64>, StudyError> {
    let end = b.time.end;
    if !(end.is_finite() && end > 0.0) {
        return Err(at.err("base.time.end", format!("{end}: must be positive")));
    }
    let every_seg = every.unwrap_or(end);
    let n_seg = (end / every_seg - 1e-9).ceil();
    if !(every_seg > 0.0 && n_seg >= 1.0 && n_seg <= MAX_TIMES as f64) {
        return Err(at.err(
            "segments",
            format!(
                "{every_seg}: must be positive with at most {MAX_TIMES} segments up to time.end"
            ),
        ));
    }
    Ok((1..=n_seg as usize)
        .map(|k| tidy((k as f64 * every_seg).min(end)))
        .collect())
}

/// The analysed snapshot times and the spectra's grid, with the analysis settings checked.
fn snapshots(
    b: &Base,
    sp: &super::Spectra,
    at: &Locate<'_>,
) -> Result<(Vec<f64>, usize), StudyError> {
    let end = b.time.end;
    if !(sp.from >= 0.0 && sp.from <= sp.to && sp.to <= end + 1e-9) {
        return Err(at.err(
            "analysis.spectra",
            format!(
                "window from {} to {}: needs 0 <= from <= to <= time.end ({end})",
                sp.from, sp.to
            ),
        ));
    }
    let count = ((sp.to - sp.from) / sp.every + 1e-9).floor() + 1.0;
    if !(sp.every > 0.0 && count <= MAX_TIMES as f64) {
        return Err(at.err(
            "analysis.spectra.every",
            format!(
                "{}: must be positive with at most {MAX_TIMES} snapshots",
                sp.every
            ),
        ));
    }
    // Clamped to time.end: `to` may exceed it by the rounding allowance.
    let mut snapshots: Vec<f64> = (0..count as usize)
        .map(|i| tidy(sp.from + i as f64 * sp.every).min(tidy(end)))
        .collect();
    snapshots.dedup();
    let grid = match sp.grid {
        GridSize::Resolution => b.resolution,
        GridSize::Cells(n) => n,
    };
    if !(2..=1024).contains(&grid) {
        return Err(at.err(
            "analysis.spectra.grid",
            format!("{grid}: allowed 2 to 1024"),
        ));
    }
    if sp.fields.is_empty() {
        return Err(at.err(
            "analysis.spectra.fields",
            "give at least one of velocity, rho13".into(),
        ));
    }
    if let Some([lo, hi]) = sp.fit {
        if !(lo > 0.0 && lo < hi && hi.is_finite()) {
            return Err(at.err(
                "analysis.spectra.fit",
                format!("[{lo}, {hi}]: needs 0 < kmin < kmax"),
            ));
        }
    }
    Ok((snapshots, grid))
}

/// An axis value as a point name writes it: a mapping as its keys and values, a sequence as its
/// items (`{ kind: isothermal, cs: 1 }` -> `cs1-kindisothermal`), not as JSON, whose quotes
/// and braces would each become a `-`.
fn name_part(v: &Value) -> String {
    match v {
        Value::Object(m) => m
            .iter()
            .map(|(k, v)| format!("{k}{}", name_part(v)))
            .collect::<Vec<_>>()
            .join("-"),
        Value::Array(items) => items.iter().map(name_part).collect::<Vec<_>>().join("-"),
        other => render(other),
    }
}

/// A point's name from its axis values, e.g. `mach0.3_resolution8` (`base` without a grid).
fn point_id(l: &Loaded, axes: &[(String, Value)]) -> Result<String, StudyError> {
    if axes.is_empty() {
        return Ok("base".to_owned());
    }
    // A zip group with a `case` axis is named by that alone (`sound-wave`), not by every setting
    // it varies.
    let named = |p: &str| {
        l.study
            .zip
            .iter()
            .find(|g| g.iter().any(|a| a == p))
            .is_none_or(|g| p == "case" || !g.iter().any(|a| a == "case"))
    };
    let id: String = axes
        .iter()
        .filter(|(p, _)| named(p))
        .map(|(p, v)| match p.as_str() {
            "case" => name_part(v),
            _ => format!("{p}{}", name_part(v)),
        })
        .collect::<Vec<_>>()
        .join("_")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect();
    if id.len() > MAX_NAME {
        return Err(l.error(
            "grid",
            format!(
                "point name `{}...` is {} characters, more than {MAX_NAME}: use fewer or \
                 shorter axes",
                &id[..40],
                id.len()
            ),
        ));
    }
    Ok(id)
}

/// The calibration a point's driving gets: none without driving, with an explicit energy or
/// with a single trial.
fn calibration(d: &Driving) -> Result<Option<MachCalibration>, (&'static str, String)> {
    let Driving::OrnsteinUhlenbeck(o) = d else {
        return Ok(None);
    };
    let Some(c) = o.calibration else {
        return Ok(o.energy.is_none().then(MachCalibration::default));
    };
    if o.energy.is_some() {
        return Err((
            "base.driving.calibration",
            "an explicit driving.energy is used as given: remove one of the two".into(),
        ));
    }
    if !(c.tolerance > 0.0 && c.tolerance < 1.0) {
        return Err((
            "base.driving.calibration.tolerance",
            format!("{}: allowed between 0 and 1 (relative)", c.tolerance),
        ));
    }
    if !(1..=20).contains(&c.max_trials) {
        return Err((
            "base.driving.calibration.max_trials",
            format!("{}: allowed 1 to 20", c.max_trials),
        ));
    }
    Ok((c.max_trials > 1).then_some(c))
}

/// The engine's driving for a study's settings; without driving every parameter is pinned to
/// its default, so unused values cannot split identical runs' keys. Without an explicit energy
/// it starts at the guess for the point's Mach number, the first trial of its calibration
/// (`crate::calibration`).
fn driving(d: &Driving, mach: f64) -> DrivingConfig {
    let def = DrivingConfig::default();
    match d {
        Driving::None => def,
        Driving::OrnsteinUhlenbeck(o) => DrivingConfig {
            kind: DrivingKind::OrnsteinUhlenbeck,
            energy: o
                .energy
                .unwrap_or(reynolds_engine::mach_calibration::energy_guess(mach)),
            decay: o.decay.unwrap_or(def.decay),
            kmin: o.kmin.unwrap_or(def.kmin),
            kmax: o.kmax.unwrap_or(def.kmax),
            update: o.update.unwrap_or(def.update),
            spectrum: o.spectrum.unwrap_or(def.spectrum),
            solenoidal_weight: o.solenoidal_weight.unwrap_or(def.solenoidal_weight),
            amplitude: o.amplitude.unwrap_or(def.amplitude),
            seed: o.seed.unwrap_or(def.seed),
            schedule: o.schedule.unwrap_or(def.schedule),
        },
    }
}
