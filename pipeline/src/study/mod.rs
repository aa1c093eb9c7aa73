//! Study files: the schema (raw serde types, unknown fields rejected), loading with located
//! errors, and expansion into fully resolved [`Point`]s (`expand.rs`). Format: studies/README.md.
//!
//! Two stages, as ripgrep does with its flags: serde types mirror the file (every setting with a
//! default), then [`expand`] checks every invariant once and produces concrete values only:
//! a contradictory or out-of-range setting is refused there with its file, line and field.

mod expand;
mod set;
pub mod yaml;

use std::collections::BTreeMap;
use std::path::Path;

use reynolds_engine::config::Timestep;
use reynolds_engine::{DrivingSchedule, Eos, ForcingSpectrum, KernelKind};

pub use crate::initial::Lattice;
use serde::{Deserialize, Serialize};

pub use expand::{expand, Point};
pub use set::{apply, Override};
pub use yaml::{StudyError, Value};

/// A study file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Names `results/<name>/`; not part of any task key.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Settings shared by every point (each with a default).
    #[serde(default)]
    pub base: Base,
    /// Axes: dotted parameter path -> values; points are their cartesian product. Sorted by path
    /// so that reordering axes in the file changes nothing. A path names a `base` setting
    /// (`viscosity.alpha`) or, from the top, an analysis one (`analysis.spectra`).
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Groups of axes that advance together (equal lengths) instead of multiplying.
    #[serde(default)]
    pub zip: Vec<Vec<String>>,
    /// Points to drop: each filter drops the points matching all of its path = value pairs.
    #[serde(default)]
    pub exclude: Vec<BTreeMap<String, Value>>,
    /// What to measure.
    pub analysis: Analysis,
    /// Checkpoint interval in simulated time (default: one segment up to time.end): the most an
    /// interruption can cost, and the prefix a longer study reuses.
    #[serde(default)]
    pub segments: Option<f64>,
    /// What to write under `results/<name>/`.
    #[serde(default = "default_report")]
    pub report: Vec<Report>,
}

/// Physics and run settings of one point. Grid axes override these by dotted path.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Base {
    /// Particles per side (nx^3 on a cubic lattice).
    pub resolution: usize,
    /// Initial particle arrangement: cubic, close-packed or glass.
    pub lattice: Lattice,
    /// Smoothing kernel: cubic, quintic or wendland-c4.
    pub kernel: KernelKind,
    /// h = eta (m / rho)^(1/3); default: the kernel's (1.2 for cubic).
    pub eta: Option<f64>,
    /// Equation of state: `{ kind: isothermal, cs: 1.0 }` or `{ kind: adiabatic, gamma: 1.6667 }`.
    #[serde(deserialize_with = "eos")]
    pub eos: Eos,
    /// Artificial viscosity.
    pub viscosity: Viscosity,
    /// Turbulence driving (none: decaying turbulence from the initial velocity field).
    pub driving: Driving,
    /// The point's Mach number: the driving's aim (without an explicit energy) and, unless
    /// `initial.mach` says otherwise, the rms Mach number of the initial velocity field.
    pub mach: f64,
    /// Seed of the initial velocity field.
    pub seed: u64,
    /// Simulated time.
    pub time: Time,
    /// Timestep control (Courant and force factors, collapse threshold).
    pub timestep: Timestep,
    /// Initial velocity field.
    pub initial: Initial,
    /// A name for the settings a zip group varies together (`case: [sound-wave, driven]`
    /// zipped with `initial`, `time.end`, ...): such a group names the point by this alone.
    /// No physics: it enters no task key.
    pub case: String,
}

impl Default for Base {
    fn default() -> Self {
        Base {
            resolution: 16,
            lattice: Lattice::Cubic,
            kernel: KernelKind::Cubic,
            eta: None,
            eos: Eos::default(),
            viscosity: Viscosity::default(),
            driving: Driving::None,
            mach: 0.3,
            seed: 1,
            time: Time::default(),
            timestep: Timestep::default(),
            initial: Initial::default(),
            case: String::new(),
        }
    }
}

/// Artificial viscosity settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Viscosity {
    /// constant, morris-monaghan or cullen-dehnen.
    pub switch: Switch,
    /// The constant alpha (switch constant; default 1), or a switch's starting alpha
    /// (default alpha_max).
    pub alpha: Option<f64>,
    /// Floor of alpha (switches only; default 0.05).
    pub alpha_min: Option<f64>,
    /// Ceiling of alpha (switches only; default 1).
    pub alpha_max: Option<f64>,
    /// sigma of a switch's decay time tau = h / (sigma cs) (switches only; default 0.1).
    pub decay: Option<f64>,
    /// Multiply alpha by the Balsara (1995) shear limiter.
    pub balsara: bool,
    /// beta of the signal velocity (Phantom: 2).
    pub beta: f64,
    /// Explicit Navier-Stokes shear viscosity, kinematic nu (0 = off).
    pub nu: f64,
    /// Explicit bulk viscosity, kinematic zeta (0 = off).
    pub bulk: f64,
}

impl Default for Viscosity {
    fn default() -> Self {
        Viscosity {
            switch: Switch::Constant,
            alpha: None,
            alpha_min: None,
            alpha_max: None,
            decay: None,
            balsara: false,
            beta: 2.0,
            nu: 0.0,
            bulk: 0.0,
        }
    }
}

/// Viscosity switch: the engine's own type, so the two cannot drift apart.
pub use reynolds_engine::Switch;

/// Turbulence driving.
#[derive(Debug, Clone, Default, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Driving {
    /// No driving: the initial field decays.
    #[default]
    None,
    /// Ornstein-Uhlenbeck forcing in Fourier space (Price 2012; Phantom's algorithm).
    OrnsteinUhlenbeck(OuDriving),
}

impl<'de> Deserialize<'de> for Driving {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(rename_all = "kebab-case")]
        enum Kind {
            None,
            OrnsteinUhlenbeck,
        }
        tagged(d, |kind, ou: OuDriving| match kind {
            Kind::OrnsteinUhlenbeck => Ok(Driving::OrnsteinUhlenbeck(ou)),
            Kind::None if ou == OuDriving::default() => Ok(Driving::None),
            Kind::None => {
                Err("kind none has no other fields (they are ornstein-uhlenbeck's)".into())
            }
        })
    }
}

/// An [`Eos`] as [`tagged`] reads it (the engine's derived one buffers).
fn eos<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Eos, D::Error> {
    #[derive(Deserialize)]
    #[serde(rename_all = "kebab-case")]
    enum Kind {
        Isothermal,
        Adiabatic,
    }
    #[derive(Default, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct Fields {
        cs: Option<f64>,
        gamma: Option<f64>,
    }
    tagged(d, |kind, f: Fields| match (kind, f.cs, f.gamma) {
        (Kind::Isothermal, Some(cs), None) => Ok(Eos::Isothermal { cs }),
        (Kind::Adiabatic, None, Some(gamma)) => Ok(Eos::Adiabatic { gamma }),
        (Kind::Isothermal, _, _) => Err("kind isothermal takes `cs` (and no `gamma`)".into()),
        (Kind::Adiabatic, _, _) => Err("kind adiabatic takes `gamma` (and no `cs`)".into()),
    })
}

/// An internally tagged enum (`{ kind: K, ...fields }`) read as its mapping goes by: `kind` is
/// taken out wherever it is and the other entries are handed to `F` directly, then `build` makes
/// the value. serde's own tagged enums buffer the mapping first, and an error inside it lost
/// serde_yaml's line, column and field: `driving: { kind: ornstein-uhlenbeck, decay: "x" }` was
/// `base: invalid type: string "x", expected f64` at the first key of `base`.
fn tagged<'de, D, K, F, T>(
    d: D,
    build: impl FnOnce(K, F) -> Result<T, String>,
) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    K: Deserialize<'de>,
    F: Deserialize<'de>,
{
    use serde::de::{self, value::MapAccessDeserializer, IntoDeserializer, MapAccess};
    use std::marker::PhantomData;

    /// The entries of a mapping but `kind`, which goes to `kind`.
    struct WithoutKind<'k, A, K> {
        map: A,
        kind: &'k mut Option<K>,
    }
    impl<'de, A: MapAccess<'de>, K: Deserialize<'de>> MapAccess<'de> for WithoutKind<'_, A, K> {
        type Error = A::Error;
        fn next_key_seed<S: de::DeserializeSeed<'de>>(
            &mut self,
            seed: S,
        ) -> Result<Option<S::Value>, A::Error> {
            while let Some(key) = self.map.next_key::<String>()? {
                if key != "kind" {
                    return seed.deserialize(key.into_deserializer()).map(Some);
                }
                *self.kind = Some(self.map.next_value()?);
            }
            Ok(None)
        }
        fn next_value_seed<S: de::DeserializeSeed<'de>>(
            &mut self,
            seed: S,
        ) -> Result<S::Value, A::Error> {
            self.map.next_value_seed(seed)
        }
    }

    struct Tagged<B, K, F>(B, PhantomData<(K, F)>);
    impl<'de, B, K, F, T> de::Visitor<'de> for Tagged<B, K, F>
    where
        B: FnOnce(K, F) -> Result<T, String>,
        K: Deserialize<'de>,
        F: Deserialize<'de>,
    {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a mapping with a `kind`")
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            let mut kind = None;
            let fields = F::deserialize(MapAccessDeserializer::new(WithoutKind {
                map,
                kind: &mut kind,
            }))?;
            let kind = kind.ok_or_else(|| de::Error::missing_field("kind"))?;
            (self.0)(kind, fields).map_err(de::Error::custom)
        }
    }
    d.deserialize_map(Tagged(build, PhantomData))
}

/// Parameters of Ornstein-Uhlenbeck driving; unset ones take the engine's (the paper's) values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OuDriving {
    /// OU variance parameter E (Phantom `st_energy`; default 0.002).
    pub energy: Option<f64>,
    /// Autocorrelation time (default 1).
    pub decay: Option<f64>,
    /// Smallest driven wavenumber, rad per unit length (default 2 pi).
    pub kmin: Option<f64>,
    /// Largest driven wavenumber (default 6 pi).
    pub kmax: Option<f64>,
    /// Interval between updates of the forcing (default 0.005).
    pub update: Option<f64>,
    /// Shape of the forcing amplitudes: band, parabola or kolmogorov (default).
    pub spectrum: Option<ForcingSpectrum>,
    /// 1 purely solenoidal (default), 0 purely compressive.
    pub solenoidal_weight: Option<f64>,
    /// Overall amplitude factor (default 1).
    pub amplitude: Option<f64>,
    /// Seed of the forcing (default 1).
    pub seed: Option<u64>,
    /// When the forcing is updated: per-interval (default, the exact OU process) or
    /// once-per-step (PHANTOM's rule, to reproduce a PHANTOM run).
    pub schedule: Option<DrivingSchedule>,
    /// How the energy is calibrated to the point's Mach number (without an explicit energy).
    pub calibration: Option<MachCalibration>,
}

/// Calibration of the driving energy to a point's Mach number: trial runs of the point itself,
/// the energy corrected after each from the rms Mach number it achieved over the analysis
/// window, until that is within `tolerance` of `mach` (docs/driving-calibration.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MachCalibration {
    /// Relative tolerance of the achieved rms Mach number (default 0.05).
    pub tolerance: f64,
    /// Most runs of a point, the accepted one included (default 5; 1 runs the first guess
    /// only, uncalibrated).
    pub max_trials: u32,
}

impl Default for MachCalibration {
    fn default() -> Self {
        MachCalibration {
            tolerance: 0.05,
            max_trials: 5,
        }
    }
}

/// Simulated time.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Time {
    /// End time (in sound-crossing times of the unit box, cs = 1).
    pub end: f64,
}

impl Default for Time {
    fn default() -> Self {
        Time { end: 1.0 }
    }
}

/// Initial velocity field.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Initial {
    /// random (default), shear-wave, sound-wave or sod-tube.
    pub field: VelocityField,
    /// Random field: largest wavenumber of its Fourier modes, in units of 2 pi / L.
    pub kmax: u32,
    /// Random field: its rms Mach number (default: the point's `mach`); 0 starts at rest, as
    /// PHANTOM's driven boxes do, while `mach` stays the driving's aim.
    pub mach: Option<f64>,
    /// Shear wave: A of v_y = A cs sin(2 pi x / L) (default 0.01). Sound wave: A of
    /// delta rho / rho = A sin(2 pi x / L) (default 1e-3).
    pub amplitude: Option<f64>,
    /// Sod tube: rho_R / rho_L (default 0.5).
    pub density_ratio: Option<f64>,
}

impl Default for Initial {
    fn default() -> Self {
        Initial {
            field: VelocityField::Random,
            kmax: 3,
            mach: None,
            amplitude: None,
            density_ratio: None,
        }
    }
}

/// The kind of initial velocity field.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VelocityField {
    /// Seeded random Fourier modes up to `kmax` (or at rest with `mach: 0`).
    #[default]
    Random,
    /// v_y = A cs sin(2 pi x / L): its decay measures the viscosity (`crate::shear_wave`;
    /// summary.csv's nu_measured).
    ShearWave,
    /// delta rho / rho = A sin(2 pi x / L), v_x = A cs sin(2 pi x / L): a wave travelling at
    /// the sound speed, whose measured speed is summary.csv's sound_speed
    /// (`crate::sound_wave`).
    SoundWave,
    /// At rest, density 1 for x < L/2 and `density_ratio` beyond: two isothermal shock tubes
    /// whose plateau density is measured against the exact one (`crate::sod_tube`).
    SodTube,
}

impl VelocityField {
    /// Whether the initial state is a test problem with an exact answer (a wave, the tube),
    /// not the random field.
    pub fn is_problem(self) -> bool {
        self != VelocityField::Random
    }
}

/// What to measure.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Analysis {
    /// Power spectra of snapshots over a time window.
    pub spectra: Spectra,
    /// Estimate Re (Price 2012 Eq. 3) from the measured mean alpha, rms Mach and mean h.
    #[serde(default = "yes")]
    pub reynolds: bool,
}

/// Spectra over a time window.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spectra {
    /// First snapshot time.
    pub from: f64,
    /// Last snapshot time (at most time.end).
    pub to: f64,
    /// Interval between snapshots.
    pub every: f64,
    /// Grid cells per side: a number, or `resolution` (the point's nx).
    #[serde(default)]
    pub grid: GridSize,
    /// velocity and/or rho13.
    #[serde(default = "default_fields")]
    pub fields: Vec<Field>,
    /// [kmin, kmax] (radians per unit length) of the power-law fit of the mean velocity
    /// spectrum; without it the slope column stays empty.
    #[serde(default)]
    pub fit: Option<[f64; 2]>,
}

/// Grid size of spectra.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum GridSize {
    /// The point's resolution.
    #[default]
    Resolution,
    /// A fixed number of cells per side.
    Cells(usize),
}

impl Serialize for GridSize {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            GridSize::Resolution => s.serialize_str("resolution"),
            GridSize::Cells(n) => s.serialize_u64(n as u64),
        }
    }
}

impl<'de> Deserialize<'de> for GridSize {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = GridSize;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number of cells per side or `resolution`")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<GridSize, E> {
                Ok(GridSize::Cells(v as usize))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<GridSize, E> {
                match v {
                    "resolution" => Ok(GridSize::Resolution),
                    _ => Err(E::custom(format!(
                        "grid `{v}`: expected a number of cells per side or `resolution`"
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Field of a spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Field {
    /// The velocity: sum E dk = <v^2> / 2.
    Velocity,
    /// rho^(1/3) v (Kritsuk et al. 2007).
    Rho13,
}

impl Field {
    /// Name in files and keys.
    pub fn name(self) -> &'static str {
        match self {
            Field::Velocity => "velocity",
            Field::Rho13 => "rho13",
        }
    }
}

/// Outputs under `results/<study>/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Report {
    /// summary.csv (and its table in report.md).
    Summary,
    /// spectra/*.csv and the compensated-spectra plot.
    Spectra,
    /// The Reynolds-number-against-Mach-number plot.
    ReVsMach,
    /// Midplane slices of |v|, density and |curl v|^2 at each point's last snapshot (slices.png).
    Slices,
}

fn default_report() -> Vec<Report> {
    vec![Report::Summary, Report::Spectra, Report::ReVsMach]
}

fn default_fields() -> Vec<Field> {
    vec![Field::Velocity]
}

fn yes() -> bool {
    true
}

/// A study read from a file, with its text kept for locating errors found after parsing.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The parsed study.
    pub study: Study,
    /// Where it came from.
    pub path: std::path::PathBuf,
    /// Its text.
    pub text: String,
    /// The `--set` overrides applied to it (none: the file as it is).
    pub overrides: Vec<Override>,
}

impl Loaded {
    /// An error about `field` (dotted path from the top of the file), located where possible.
    /// A field an override set (or a part of it, or a mapping around it) is the override's:
    /// the error names the `--set` argument; anything else is located in the file, and names
    /// the overrides it was found with.
    pub fn error(&self, field: &str, message: impl std::fmt::Display) -> StudyError {
        let message = format!("{field}: {message}");
        let ours = self
            .overrides
            .iter()
            .filter(|o| o.covers(field))
            .max_by_key(|o| o.path.len());
        if let Some(o) = ours {
            return o.error(message);
        }
        let (line, column) = yaml::locate(&self.text, field);
        let with = match self.overrides.as_slice() {
            [] => String::new(),
            all => format!(" (with {})", set::describe(all)),
        };
        StudyError::Invalid {
            path: self.path.clone(),
            line,
            column,
            message: format!("{message}{with}"),
        }
    }
}

/// Read and parse a study file (no expansion yet).
pub fn load(path: &Path) -> Result<Loaded, StudyError> {
    let text = read(path)?;
    let study: Study = yaml::parse(path, &text)?;
    Ok(Loaded {
        study,
        path: path.to_owned(),
        text,
        overrides: Vec::new(),
    })
}

/// [`load`], then the `--set PATH=VALUE` overrides `sets` applied ([`apply`]).
pub fn load_with(path: &Path, sets: &[String]) -> Result<Loaded, StudyError> {
    apply(load(path)?, sets)
}

/// The text of a study file: at most [`yaml::MAX_BYTES`], refused by its size before it is read
/// (and read no further than that, for files whose size says nothing: /dev/zero, a pipe), and
/// UTF-8, a bad byte located by line and column.
fn read(path: &Path) -> Result<String, StudyError> {
    use std::io::Read;
    let io = |source| StudyError::Io {
        path: path.to_owned(),
        source,
    };
    let too_big = |size: String| StudyError::Invalid {
        path: path.to_owned(),
        line: 0,
        column: 0,
        message: format!(
            "{size} bytes: a study file is at most {} bytes (1 MiB)",
            yaml::MAX_BYTES
        ),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    if size > yaml::MAX_BYTES {
        return Err(too_big(size.to_string()));
    }
    let mut bytes = Vec::new();
    file.take(yaml::MAX_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > yaml::MAX_BYTES {
        return Err(too_big(format!("more than {}", yaml::MAX_BYTES)));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let (line, column) = yaml::line_column(e.as_bytes(), at);
        StudyError::Invalid {
            path: path.to_owned(),
            line,
            column,
            message: format!(
                "byte 0x{:02x} is not UTF-8: a study is a YAML text file",
                e.as_bytes()[at]
            ),
        }
    })
}

#[cfg(test)]
pub(crate) mod tests;
