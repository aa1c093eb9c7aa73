//! `reynolds spectrum FILE --box L`: the shell-averaged power spectrum of particle data from any
//! code (formats in `particle_file`), by kernel interpolation to an N^3 grid and a 3D FFT.
//! Writes CSV `k,E,modes` (k in radians per unit length, multiples of 2 pi / L).
//!
//! Bad data exits 2 with `<file>: <problem>`: the reader's rules and the box rules (positions
//! within one side of the box, h at most L) of `particle_file`, then two that only the
//! arithmetic finds: an SPH density from m and h that is not a positive float64 (h = 1e-120),
//! and a spectrum that overflows (|v| = 1e300), rather than writing E = inf.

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
    /// Side L of the periodic box [0, L)^3 the particles live in (positions in [-L, 2L) are
    /// wrapped into it, further out are refused; h must be at most L).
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
    // Every problem with the data is reported as `<file>: <problem>`, like the reader's own.
    let fail = |problem: String| {
        let e = particle_file::FileError {
            path: args.file.clone(),
            problem,
        };
        CliError::Input(e.to_string())
    };
    let data = particle_file::read(&args.file).map_err(|e| CliError::Input(e.to_string()))?;
    data.check_box(args.side).map_err(fail)?;
    let n = args
        .grid
        .unwrap_or_else(|| ((data.len() as f64).cbrt().round() as usize).max(1));
    let grid = GridSpec::new(n, args.side).map_err(|e| CliError::Input(format!("--grid: {e}")))?;
    let bad = |e: reynolds_engine::analysis::AnalysisError| fail(e.to_string());
    let col = |c: &str| data.column(c);
    let rho = match &data.rho {
        Some(r) => r.clone(),
        None => {
            let rho = particle_density(
                args.kernel,
                col("x"),
                col("y"),
                col("z"),
                col("m"),
                col("h"),
                args.side,
            )
            .map_err(bad)?;
            // Finite m and h can still give no usable density (h = 1e-120: h^-3 overflows to
            // inf): name the particle, not an index into the computed column.
            if let Some(i) = rho.iter().position(|&r| !(r.is_finite() && r > 0.0)) {
                return Err(fail(format!(
                    "{}: its SPH density from m and h is {} (are m and h in sane units?)",
                    data.locate(i),
                    num(rho[i])
                )));
            }
            rho
        }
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
    // Finite but huge velocities (1e300) overflow the squared amplitudes: refuse to write E =
    // inf, and name the fastest particle.
    if spectrum.e.iter().any(|e| !e.is_finite()) {
        let speed = |i: usize| col("vx")[i].hypot(col("vy")[i]).hypot(col("vz")[i]);
        let fastest = (0..data.len())
            .max_by(|&a, &b| speed(a).total_cmp(&speed(b)))
            .expect("at least one particle");
        return Err(fail(format!(
            "the spectrum overflows float64; the fastest particle, at {}, has |v| = {} \
             (are the velocities in sane units?)",
            data.locate(fastest),
            num(speed(fastest))
        )));
    }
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
