//! `reynolds spectrum FILE --box L`: the shell-averaged power spectrum of particle data from any
//! code (formats in `particle_file`), by kernel interpolation to an N^3 grid and a 3D FFT.
//! Writes CSV `k,E,modes` (k in radians per unit length, multiples of 2 pi / L).

use super::CliError;
use crate::particle_file;
use clap::{Args, ValueEnum};
use reynolds_engine::analysis::{
    interpolate, particle_density, rho13_spectrum, velocity_spectrum, Fft3, GridSpec, Spectrum,
    SphParticles,
};
use reynolds_engine::KernelKind;
use std::io::Write;
use std::path::PathBuf;

/// Which field's spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Field {
    /// The velocity v: sum E dk = <v^2>/2.
    Velocity,
    /// The density-weighted velocity rho^(1/3) v (Kritsuk et al. 2007).
    Rho13,
}

/// Arguments of `reynolds spectrum`.
#[derive(Debug, Args)]
pub struct SpectrumArgs {
    /// Particle file: CSV with a header naming x,y,z,vx,vy,vz,m,h (optional rho), or .npy/.npz.
    pub file: PathBuf,
    /// Side L of the periodic box [0, L)^3 the particles live in.
    #[arg(long = "box", value_name = "L")]
    pub side: f64,
    /// Grid cells per side (default: the cube root of the particle number, rounded).
    #[arg(long, value_name = "N")]
    pub grid: Option<usize>,
    /// Field to analyse.
    #[arg(long, value_enum, default_value_t = Field::Velocity)]
    pub field: Field,
    /// Smoothing kernel the code used (sets the support of h).
    #[arg(long, default_value = "cubic")]
    pub kernel: KernelKind,
    /// Write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(args: &SpectrumArgs) -> Result<(), CliError> {
    if !(args.side.is_finite() && args.side > 0.0) {
        return Err(CliError::Input(format!(
            "--box {} must be a positive length",
            args.side
        )));
    }
    let data = particle_file::read(&args.file).map_err(|e| CliError::Input(e.to_string()))?;
    let n = args
        .grid
        .unwrap_or_else(|| ((data.len() as f64).cbrt().round() as usize).max(1));
    let grid = GridSpec::new(n, args.side).map_err(|e| CliError::Input(format!("--grid: {e}")))?;
    let bad = |e: reynolds_engine::analysis::AnalysisError| {
        CliError::Input(format!("particle file '{}': {e}", args.file.display()))
    };
    let col = |c: &str| data.column(c);
    let rho = match &data.rho {
        Some(r) => r.clone(),
        None => particle_density(
            args.kernel,
            col("x"),
            col("y"),
            col("z"),
            col("m"),
            col("h"),
            args.side,
        )
        .map_err(bad)?,
    };
    let particles = SphParticles {
        x: col("x"),
        y: col("y"),
        z: col("z"),
        m: col("m"),
        h: col("h"),
        rho: &rho,
    };
    let grids = interpolate(
        args.kernel,
        &particles,
        &[col("vx"), col("vy"), col("vz")],
        grid,
    )
    .map_err(bad)?;
    let fft = Fft3::new(n);
    let spectrum = match args.field {
        Field::Velocity => velocity_spectrum(&grids, &fft),
        Field::Rho13 => rho13_spectrum(&grids, &fft),
    }
    .map_err(bad)?;
    write_csv(&spectrum, args.out.as_ref())
}

/// Shortest round-trip decimal, in exponent form outside [1e-4, 1e15) (Rust's plain `{}` would
/// write 1e-36 with 36 zeros).
fn num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn write_csv(s: &Spectrum, out: Option<&PathBuf>) -> Result<(), CliError> {
    let mut text = String::from("k,E,modes\n");
    for i in 0..s.len() {
        text.push_str(&format!("{},{},{}\n", num(s.k[i]), num(s.e[i]), s.modes[i]));
    }
    match out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| CliError::Input(format!("cannot write '{}': {e}", path.display()))),
        None => {
            let mut stdout = std::io::stdout().lock();
            match stdout
                .write_all(text.as_bytes())
                .and_then(|()| stdout.flush())
            {
                // A closed pipe (`| head`) is the reader's choice, not a failure.
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    Err(CliError::Input(format!("cannot write the spectrum: {e}")))
                }
                _ => Ok(()),
            }
        }
    }
}
