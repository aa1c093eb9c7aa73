//! Shell-averaged power spectra of gridded fields (docs/physics.md 8.2):
//!
//!   v^(n) = N^-3 sum_g v(x_g) e^{-i k.x_g},   k = n dk, dk = 2 pi / L
//!   E(k_s) = (1/dk) (1/2) sum_{round(|n|) = s} |v^(n)|^2,   s = 1 .. round(sqrt(3) N/2)
//!
//! so `sum_s E(k_s) dk = (1/2)(<|v|^2> - |<v>|^2)` exactly (Parseval): the n = 0 mode, the bulk
//! motion, is left out. Real fields are transformed two at a time (one as the imaginary part),
//! which halves the FFT work; binning is split by z-plane and combined in plane order.

use super::grid::{GridFields, GridSpec};
use super::{check_finite, check_positive, AnalysisError, Fft3, Result};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A shell-averaged spectrum on integer shells s = 1, 2, ...: wavenumber k_s = s 2 pi / L.
/// Serialised as `{"k": [..], "e": [..], "modes": [..]}`: the field names and their order are a
/// file format (the pipeline's spectrum.json), so they must not change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// Shell wavenumbers k_s in radians per unit length.
    pub k: Vec<f64>,
    /// E(k_s), normalised so that sum E dk is half the mean square of the field.
    pub e: Vec<f64>,
    /// Number of grid wavevectors in each shell.
    pub modes: Vec<u64>,
}

impl Spectrum {
    /// Shell width dk = k_1 (zero for an empty spectrum).
    pub fn dk(&self) -> f64 {
        self.k.first().copied().unwrap_or(0.0)
    }

    /// sum_s E(k_s) dk: the energy per unit mass the spectrum holds.
    pub fn total(&self) -> f64 {
        self.e.iter().sum::<f64>() * self.dk()
    }

    /// Number of shells.
    pub fn len(&self) -> usize {
        self.k.len()
    }

    /// Whether there are no shells.
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
}

/// Total, solenoidal (k . v^ = 0) and compressive (v^ parallel to k) spectra; per shell,
/// solenoidal + compressive = total.
#[derive(Clone, Debug, PartialEq)]
pub struct HelmholtzSpectra {
    /// Spectrum of the whole field.
    pub total: Spectrum,
    /// Spectrum of the divergence-free part.
    pub solenoidal: Spectrum,
    /// Spectrum of the curl-free part.
    pub compressive: Spectrum,
}

/// Spectrum of a field with any number of components (e.g. 3 for a velocity), given on `grid`.
pub fn power_spectrum(components: &[&[f64]], grid: GridSpec, fft: &Fft3) -> Result<Spectrum> {
    Ok(binned(components, grid, fft, false)?.total)
}

/// Velocity spectrum of interpolated grids whose first three fields are vx, vy, vz.
pub fn velocity_spectrum(g: &GridFields, fft: &Fft3) -> Result<Spectrum> {
    let v = first_three(g)?;
    power_spectrum(&v, g.grid, fft)
}

/// Density-weighted spectrum of w = rho^(1/3) v (Kritsuk et al. 2007), with rho the interpolated
/// density and v the first three fields.
pub fn rho13_spectrum(g: &GridFields, fft: &Fft3) -> Result<Spectrum> {
    let v = first_three(g)?;
    let w = rho13_weighted(&g.density, v)?;
    power_spectrum(&[&w[0], &w[1], &w[2]], g.grid, fft)
}

/// w = rho^(1/3) v, cell by cell.
pub fn rho13_weighted(density: &[f64], v: [&[f64]; 3]) -> Result<[Vec<f64>; 3]> {
    let n = density.len();
    check_finite("density", density, n)?;
    if let Some(index) = density.iter().position(|&r| r < 0.0) {
        return Err(AnalysisError::Value {
            what: "density",
            index,
            value: density[index],
            why: "must not be negative",
        });
    }
    for c in v {
        check_finite("velocity", c, n)?;
    }
    Ok(v.map(|c| c.iter().zip(density).map(|(&u, &r)| r.cbrt() * u).collect()))
}

/// Helmholtz decomposition of a 3-component field into solenoidal and compressive spectra.
pub fn helmholtz_spectra(v: [&[f64]; 3], grid: GridSpec, fft: &Fft3) -> Result<HelmholtzSpectra> {
    let b = binned(&v, grid, fft, true)?;
    let compressive = b.compressive.expect("requested");
    let solenoidal = Spectrum {
        e: b.total
            .e
            .iter()
            .zip(&compressive.e)
            .map(|(t, c)| (t - c).max(0.0))
            .collect(),
        ..b.total.clone()
    };
    Ok(HelmholtzSpectra {
        total: b.total,
        solenoidal,
        compressive,
    })
}

fn first_three(g: &GridFields) -> Result<[&[f64]; 3]> {
    if g.fields.len() < 3 {
        return Err(AnalysisError::Parameter(format!(
            "a velocity spectrum needs 3 interpolated fields, got {}",
            g.fields.len()
        )));
    }
    Ok([&g.fields[0], &g.fields[1], &g.fields[2]])
}

struct Binned {
    total: Spectrum,
    compressive: Option<Spectrum>,
}

/// The inputs of [`binned`]: an FFT of the grid's size, finite components, three of them for a
/// Helmholtz split, a positive box side.
fn check_inputs(components: &[&[f64]], grid: GridSpec, fft: &Fft3, split: bool) -> Result<()> {
    let n = grid.n;
    if fft.n() != n {
        return Err(AnalysisError::Parameter(format!(
            "FFT planned for {}^3 but the grid is {n}^3",
            fft.n()
        )));
    }
    if components.is_empty() {
        return Err(AnalysisError::Parameter("no field components".into()));
    }
    if split && components.len() != 3 {
        return Err(AnalysisError::Parameter(
            "a Helmholtz split needs exactly 3 components".into(),
        ));
    }
    for c in components {
        check_finite("field", c, grid.len())?;
    }
    check_positive("box side", &[grid.side], 1)
}

/// Forward transforms of the components, packed in pairs as a + i b (the last one alone if the
/// count is odd), scaled by 1 / N^3.
fn packed_transforms(components: &[&[f64]], grid: GridSpec, fft: &Fft3) -> Vec<Vec<Complex64>> {
    let scale = 1.0 / grid.len() as f64;
    components
        .chunks(2)
        .map(|pair| {
            let mut z: Vec<Complex64> = (0..grid.len())
                .into_par_iter()
                .with_min_len(super::BLOCK)
                .map(|g| {
                    let b = pair.get(1).map_or(0.0, |b| b[g]);
                    Complex64::new(pair[0][g] * scale, b * scale)
                })
                .collect();
            fft.forward(&mut z);
            z
        })
        .collect()
}

fn binned(components: &[&[f64]], grid: GridSpec, fft: &Fft3, split: bool) -> Result<Binned> {
    check_inputs(components, grid, fft, split)?;
    let n = grid.n;
    let packed = packed_transforms(components, grid, fft);

    let half = n / 2;
    let shells = (3.0f64.sqrt() * half as f64).round() as usize;
    // Shell of each |n|^2 (at most 3 (n/2)^2): round(|n|), never at a half-integer since |n|^2
    // is an integer.
    let shell_of: Vec<usize> = (0..=3 * half * half)
        .map(|n2| (n2 as f64).sqrt().round() as usize)
        .collect();
    let signed = |i: usize| {
        if i <= half {
            i as i64
        } else {
            i as i64 - n as i64
        }
    };
    let neg = |i: usize| (n - i) % n;
    let ncomp = components.len();

    // Per plane: [power per shell (shells + 1), compressive power per shell, mode counts].
    let planes: Vec<(Vec<f64>, Vec<f64>, Vec<u64>)> = (0..n)
        .into_par_iter()
        .map(|kz| {
            let mut power = vec![0.0; shells + 1];
            let mut comp = vec![0.0; if split { shells + 1 } else { 0 }];
            let mut modes = vec![0u64; shells + 1];
            let fz = signed(kz);
            for ky in 0..n {
                let fy = signed(ky);
                let base = (fy * fy + fz * fz) as usize;
                let row = grid.index(0, ky, kz);
                for kx in 0..n {
                    let fx = signed(kx);
                    let n2 = base + (fx * fx) as usize;
                    if n2 == 0 {
                        continue;
                    }
                    let s = shell_of[n2];
                    modes[s] += 1;
                    if !split {
                        // Shells are symmetric under n -> -n, so over a shell the packed pair's
                        // power |A|^2 + |B|^2 = (|Z(n)|^2 + |Z(-n)|^2)/2 sums to sum |Z(n)|^2.
                        for z in &packed {
                            power[s] += z[row + kx].norm_sqr();
                        }
                        continue;
                    }
                    let idx = row + kx;
                    let nidx = grid.index(neg(kx), neg(ky), neg(kz));
                    let mut hat = [Complex64::new(0.0, 0.0); 3];
                    for (c, z) in packed.iter().enumerate() {
                        let (a, b) = (z[idx], z[nidx].conj());
                        // a + i b packing: A = (Z(n) + Z*(-n))/2, B = (Z(n) - Z*(-n))/(2i).
                        hat[2 * c] = 0.5 * (a + b);
                        if 2 * c + 1 < ncomp {
                            hat[2 * c + 1] = Complex64::new(0.0, -0.5) * (a - b);
                        }
                    }
                    power[s] += hat
                        .iter()
                        .map(rustfft::num_complex::Complex::norm_sqr)
                        .sum::<f64>();
                    let kv = hat[0] * fx as f64 + hat[1] * fy as f64 + hat[2] * fz as f64;
                    comp[s] += kv.norm_sqr() / n2 as f64;
                }
            }
            (power, comp, modes)
        })
        .collect();

    let mut power = vec![0.0; shells + 1];
    let mut comp = vec![0.0; shells + 1];
    let mut modes = vec![0u64; shells + 1];
    for (p, c, m) in &planes {
        for s in 0..=shells {
            power[s] += p[s];
            modes[s] += m[s];
            if split {
                comp[s] += c[s];
            }
        }
    }
    let dk = grid.dk();
    let k: Vec<f64> = (1..=shells).map(|s| s as f64 * dk).collect();
    let to_e = |v: &[f64]| v[1..].iter().map(|p| 0.5 * p / dk).collect::<Vec<f64>>();
    let total = Spectrum {
        k: k.clone(),
        e: to_e(&power),
        modes: modes[1..].to_vec(),
    };
    let compressive = split.then(|| Spectrum {
        k,
        e: to_e(&comp),
        modes: modes[1..].to_vec(),
    });
    Ok(Binned { total, compressive })
}
