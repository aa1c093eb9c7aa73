//! Tests of interpolation and spectra together (docs/physics.md 9.10).

use super::*;
use crate::domain::PeriodicBox;
use crate::initial;
use crate::kernel::{CubicSpline, Kernel, KernelKind};
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

/// xorshift64*: reproducible uniform numbers in [0, 1) without a dependency on rand's streams.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| lo + (hi - lo) * self.next()).collect()
    }
}

struct Owned {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    m: Vec<f64>,
    h: Vec<f64>,
    rho: Vec<f64>,
}
impl Owned {
    fn view(&self) -> SphParticles<'_> {
        SphParticles {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            m: &self.m,
            h: &self.h,
            rho: &self.rho,
        }
    }
}

fn random_particles(rng: &mut Rng, n: usize, side: f64, h: (f64, f64)) -> Owned {
    Owned {
        // Some positions outside [0, L) on purpose: they must be wrapped.
        x: rng.vec(n, -0.3 * side, 1.2 * side),
        y: rng.vec(n, 0.0, side),
        z: rng.vec(n, 0.0, side),
        m: rng.vec(n, 0.5, 1.5),
        h: rng.vec(n, h.0, h.1),
        rho: rng.vec(n, 0.8, 1.2),
    }
}

/// The definition itself: every cell against every particle and every periodic image.
fn direct_sum(p: &Owned, fields: &[&[f64]], g: GridSpec) -> GridFields {
    let (n, dx, l) = (g.n, g.cell(), g.side);
    let mut out = GridFields {
        grid: g,
        fields: vec![vec![0.0; g.len()]; fields.len()],
        density: vec![0.0; g.len()],
        norm: vec![0.0; g.len()],
    };
    for b in 0..p.x.len() {
        let h = p.h[b].max(0.5 * dx);
        let images = (CubicSpline::RADIUS * h / l).ceil() as i64 + 1;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = [g.centre(i), g.centre(j), g.centre(k)];
                    let d0 = [c[0] - p.x[b], c[1] - p.y[b], c[2] - p.z[b]];
                    for sx in -images - 1..=images + 1 {
                        for sy in -images..=images {
                            for sz in -images..=images {
                                let rx = d0[0] + sx as f64 * l;
                                let ry = d0[1] + sy as f64 * l;
                                let rz = d0[2] + sz as f64 * l;
                                let q = (rx * rx + ry * ry + rz * rz).sqrt() / h;
                                let w = CubicSpline::NORM_3D / h.powi(3) * CubicSpline::w(q);
                                let idx = g.index(i, j, k);
                                out.density[idx] += p.m[b] * w;
                                out.norm[idx] += p.m[b] / p.rho[b] * w;
                                for (f, a) in fields.iter().enumerate() {
                                    out.fields[f][idx] += p.m[b] / p.rho[b] * a[b] * w;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

fn assert_close(what: &str, a: &[f64], b: &[f64], rel: f64) {
    let scale = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= rel * scale, "{what}[{i}]: {x} vs {y}");
    }
}

// The fast path and the definition add the same terms in a different order, so they agree to
// round-off, ~1e-15 of the largest value; 1e-12 (the issue's bound) leaves a wide margin. The set
// includes h below half a cell (floored), h large enough to reach several periodic images, an
// odd grid and a non-unit box.
#[test]
fn interpolation_matches_direct_sum_to_1e12() {
    let mut rng = Rng(7);
    let g = GridSpec::new(9, 2.0).unwrap();
    let mut p = random_particles(&mut rng, 200, g.side, (0.1 * g.cell(), 2.0 * g.cell()));
    p.h[0] = 0.7 * g.side; // support 1.4 L: reaches cells through several images
    p.h[1] = 1e-3 * g.cell(); // floored to dx / 2
    let a = rng.vec(200, -1.0, 1.0);
    let b = rng.vec(200, 0.0, 3.0);
    let fast = interpolate(KernelKind::Cubic, &p.view(), &[&a, &b], g).unwrap();
    let slow = direct_sum(&p, &[&a, &b], g);
    assert_close("density", &fast.density, &slow.density, 1e-12);
    assert_close("norm", &fast.norm, &slow.norm, 1e-12);
    assert_close("field a", &fast.fields[0], &slow.fields[0], 1e-12);
    assert_close("field b", &fast.fields[1], &slow.fields[1], 1e-12);
}

// Point sampling of the kernel: sum_g W(x_g - x) dx^3 differs from 1 by an aliasing term, the
// kernel's Fourier transform at the grid's reciprocal lattice 2 pi / dx, which depends on where
// the particle sits in its cell. Measured worst cases for one particle: 1.6e-3 at h = dx, up to
// 6e-3 at h = 1.1..1.3 dx, 1e-4 at h >= 2 dx. So the 1e-3 of the issue holds per particle from
// h = 2 dx, and for the total of many particles at h >= dx, whose offsets average the term out
// (random positions, or a lattice at the default eta = 1.2: 8e-4, see the lattice test).
#[test]
fn mass_is_conserved_to_1e3_when_h_is_at_least_a_cell() {
    let g = GridSpec::new(16, 1.0).unwrap();
    let dx = g.cell();
    for hf in [2.0, 2.4, 3.0] {
        for off in [0.0, 0.13, 0.25, 0.5] {
            let p = Owned {
                x: vec![0.3 + off * dx],
                y: vec![0.6 + 0.7 * off * dx],
                z: vec![0.1 + 0.3 * off * dx],
                m: vec![2.0],
                h: vec![hf * dx],
                rho: vec![1.0],
            };
            let m = interpolate(KernelKind::Cubic, &p.view(), &[], g)
                .unwrap()
                .total_mass();
            assert!(
                (m / 2.0 - 1.0).abs() < 1e-3,
                "h = {hf} dx, offset {off}: {m}"
            );
        }
    }
    let mut rng = Rng(3);
    for (lo, hi) in [(1.0, 1.5), (1.0, 1.0001), (1.2, 1.2001)] {
        let p = random_particles(&mut rng, 5000, 1.0, (lo * dx, hi * dx));
        let total: f64 = p.m.iter().sum();
        let m = interpolate(KernelKind::Cubic, &p.view(), &[], g)
            .unwrap()
            .total_mass();
        assert!(
            (m / total - 1.0).abs() < 1e-3,
            "h in [{lo}, {hi}] dx: {m} vs {total}"
        );
    }
}

fn spectrum_of(v: [&[f64]; 3], g: GridSpec) -> Spectrum {
    power_spectrum(&v, g, &Fft3::new(g.n)).unwrap()
}

fn mean_square(v: &[&[f64]]) -> (f64, f64) {
    let n = v[0].len() as f64;
    let ms: f64 = v
        .iter()
        .map(|c| c.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / n;
    let mean2: f64 = v.iter().map(|c| (c.iter().sum::<f64>() / n).powi(2)).sum();
    (ms, mean2)
}

// A single Fourier mode is exactly representable: all power lands in its shell, and the sum
// rule holds to round-off (1e-12 relative, the issue's bound).
#[test]
fn single_mode_puts_all_power_in_its_shell() {
    for (side, m) in [(1.0, [3i64, 0, 0]), (2.5, [2, 1, 2]), (1.0, [0, 7, 0])] {
        let g = GridSpec::new(16, side).unwrap();
        let amp = 0.7;
        let mut vy = vec![0.0; g.len()];
        for k in 0..g.n {
            for j in 0..g.n {
                for i in 0..g.n {
                    let ph = 2.0 * PI / side
                        * (m[0] as f64 * g.centre(i)
                            + m[1] as f64 * g.centre(j)
                            + m[2] as f64 * g.centre(k));
                    vy[g.index(i, j, k)] = amp * ph.sin();
                }
            }
        }
        let zero = vec![0.0; g.len()];
        let s = spectrum_of([&zero, &vy, &zero], g);
        let shell = ((m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) as f64)
            .sqrt()
            .round() as usize;
        assert!((s.k[shell - 1] - shell as f64 * 2.0 * PI / side).abs() < 1e-12);
        let expect = amp * amp / 4.0;
        assert!((s.e[shell - 1] * s.dk() / expect - 1.0).abs() < 1e-12);
        for (i, e) in s.e.iter().enumerate() {
            if i != shell - 1 {
                assert!(e.abs() * s.dk() < 1e-12 * expect, "shell {}: {e}", i + 1);
            }
        }
        assert!((s.total() / expect - 1.0).abs() < 1e-12);
    }
}

// Parseval on arbitrary data, odd and even grids, with a mean flow (which the spectrum leaves
// out) and without.
#[test]
fn random_field_obeys_the_sum_rule_to_1e12() {
    let mut rng = Rng(11);
    for n in [12, 15] {
        let g = GridSpec::new(n, 1.3).unwrap();
        let mut v: Vec<Vec<f64>> = (0..3).map(|_| rng.vec(g.len(), -1.0, 1.5)).collect();
        let s = spectrum_of([&v[0], &v[1], &v[2]], g);
        let (ms, mean2) = mean_square(&[&v[0], &v[1], &v[2]]);
        assert!((s.total() / (0.5 * (ms - mean2)) - 1.0).abs() < 1e-12);
        assert_eq!(s.modes.iter().sum::<u64>(), (g.len() - 1) as u64);
        for c in &mut v {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            c.iter_mut().for_each(|x| *x -= mean);
        }
        let s = spectrum_of([&v[0], &v[1], &v[2]], g);
        let (ms, _) = mean_square(&[&v[0], &v[1], &v[2]]);
        assert!((s.total() / (0.5 * ms) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn helmholtz_split_separates_and_adds_up() {
    let g = GridSpec::new(12, 1.0).unwrap();
    let fft = Fft3::new(g.n);
    let mut along = vec![0.0; g.len()];
    let mut across = vec![0.0; g.len()];
    for k in 0..g.n {
        for j in 0..g.n {
            for i in 0..g.n {
                along[g.index(i, j, k)] = (2.0 * PI * 2.0 * g.centre(i)).sin();
                across[g.index(i, j, k)] = (2.0 * PI * 3.0 * g.centre(j)).cos();
            }
        }
    }
    let zero = vec![0.0; g.len()];
    // vx(x): compressive only; vx(y): solenoidal only.
    let c = helmholtz_spectra([&along, &zero, &zero], g, &fft).unwrap();
    assert!(c.solenoidal.total() < 1e-14 && (c.compressive.total() - 0.25).abs() < 1e-13);
    let s = helmholtz_spectra([&across, &zero, &zero], g, &fft).unwrap();
    assert!(s.compressive.total() < 1e-14 && (s.solenoidal.total() - 0.25).abs() < 1e-13);
    let mut rng = Rng(5);
    let v: Vec<Vec<f64>> = (0..3).map(|_| rng.vec(g.len(), -1.0, 1.0)).collect();
    let r = helmholtz_spectra([&v[0], &v[1], &v[2]], g, &fft).unwrap();
    for i in 0..r.total.len() {
        let sum = r.solenoidal.e[i] + r.compressive.e[i];
        assert!((sum - r.total.e[i]).abs() <= 1e-12 * r.total.e[i]);
    }
    // A random isotropic field is 2/3 solenoidal (two of three directions per mode), roughly.
    let frac = r.solenoidal.total() / r.total.total();
    assert!((frac - 2.0 / 3.0).abs() < 0.02, "{frac}");
}

/// A real field whose Fourier amplitudes are |n|^-11/6 with random phases, so that the shell sum
/// is ~ 4 pi k^2 k^-11/3 = k^-5/3; Hermitian symmetry makes the inverse transform real.
fn kolmogorov_field(g: GridSpec, seed: u64) -> Vec<f64> {
    let n = g.n;
    let mut rng = Rng(seed);
    let signed = |i: usize| {
        if i <= n / 2 {
            i as i64
        } else {
            i as i64 - n as i64
        }
    };
    let mut hat = vec![Complex64::new(0.0, 0.0); g.len()];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let idx = g.index(i, j, k);
                let nidx = g.index((n - i) % n, (n - j) % n, (n - k) % n);
                let n2 = signed(i).pow(2) + signed(j).pow(2) + signed(k).pow(2);
                if n2 == 0 || nidx < idx {
                    continue;
                }
                let a = (n2 as f64).powf(-11.0 / 12.0);
                if nidx == idx {
                    hat[idx] = Complex64::new(a, 0.0);
                } else {
                    let ph = 2.0 * PI * rng.next();
                    hat[idx] = Complex64::from_polar(a, ph);
                    hat[nidx] = Complex64::from_polar(a, -ph);
                }
            }
        }
    }
    Fft3::new(n).inverse(&mut hat);
    assert!(hat.iter().all(|z| z.im.abs() < 1e-12));
    hat.iter().map(|z| z.re).collect()
}

// The shells' mode counts scatter about 4 pi s^2 by a few per cent at s ~ 4..24, which moves the
// fitted slope by ~0.005; the issue allows 0.02.
#[test]
fn synthetic_kolmogorov_field_has_slope_minus_five_thirds() {
    let g = GridSpec::new(64, 1.0).unwrap();
    let v = kolmogorov_field(g, 2012);
    let zero = vec![0.0; g.len()];
    let s = spectrum_of([&v, &zero, &zero], g);
    let fit = fit_power_law(&s.k, &s.e, None, 4.0 * g.dk(), 24.0 * g.dk()).unwrap();
    assert!((fit.slope + 5.0 / 3.0).abs() < 0.02, "{fit:?}");
    assert!(fit.slope_error < 0.02, "{fit:?}");
    let flat = compensated(&s.k, &s.e, 5.0 / 3.0);
    assert!((flat[23] / flat[3] - 1.0).abs() < 0.1);
}

/// The lattice's response to e^{ikx} at a lattice point, S = sum_b dx^3 W(x_b) cos(k x_b), by
/// direct summation over the lattice (no grid, no FFT).
fn lattice_response(k: f64, dx: f64, h: f64) -> f64 {
    let reach = (CubicSpline::RADIUS * h / dx).ceil() as i32;
    let mut s = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            for l in -reach..=reach {
                let r = f64::from(i * i + j * j + l * l).sqrt() * dx;
                let w = CubicSpline::NORM_3D / h.powi(3) * CubicSpline::w(r / h);
                s += dx.powi(3) * w * (k * f64::from(i) * dx).cos();
            }
        }
    }
    s
}

// docs/physics.md 9.10: a 64^3 lattice with v = A sin(2 pi x), interpolated to 64^3 and 128^3.
// The grid field is A sin(2 pi x) times the lattice's response S to e^{ikx}. In the continuum S is
// the kernel's Fourier transform W~(kh) = 1 - <r^2> k^2 / 6 + ... = 1 - 0.15 (kh)^2 (<r^2> =
// 0.9 h^2 for the M4 cubic), and power goes as S^2, so the spectrum holds (1 - 0.3 (kh)^2) A^2/4:
// a 0.42 % loss at kh = 2 pi x 1.2 / 64 = 0.118. On the lattice S also has an aliasing term (the
// point-sampling error of the mass test, +8e-4 at h = 1.2 dx), so the measured ratio is 0.99747.
// Checks: within the issue's 1 % of A^2/4; within 2e-3 of the smoothing prediction (the aliasing
// term's size); and, on the 64^3 grid where cells sit on particles, equal to S^2 from a direct
// lattice sum to 1e-9, which fails for any error of width, normalisation or FFT scaling.
#[test]
fn lattice_sine_wave_recovers_peak_and_energy() {
    let nx = 64;
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, initial::Lattice::Cubic, nx, 1.0, 1.2);
    let amp = 0.2;
    let vx: Vec<f64> = p.x.iter().map(|&x| amp * (2.0 * PI * x).sin()).collect();
    let zero = vec![0.0; p.len()];
    let kh = 2.0 * PI * p.h[0];
    let smoothing = 1.0 - 0.3 * kh * kh;
    let exact = lattice_response(2.0 * PI, 1.0 / nx as f64, p.h[0]).powi(2);
    for n in [64, 128] {
        let g = GridSpec::new(n, 1.0).unwrap();
        let grids = interpolate(
            KernelKind::Cubic,
            &SphParticles::from_particles(&p),
            &[&vx, &zero, &zero],
            g,
        )
        .unwrap();
        let s = velocity_spectrum(&grids, &Fft3::new(n)).unwrap();
        let peak = (0..s.len())
            .max_by(|&a, &b| s.e[a].total_cmp(&s.e[b]))
            .unwrap();
        assert!(
            (s.k[peak] - 2.0 * PI).abs() < 1e-12,
            "grid {n}: peak at {}",
            s.k[peak]
        );
        let ratio = s.total() / (amp * amp / 4.0);
        assert!((ratio - 1.0).abs() < 0.01, "grid {n}: {ratio}");
        assert!(
            (ratio - smoothing).abs() < 2e-3,
            "grid {n}: {ratio} vs {smoothing}"
        );
        if n == nx {
            assert!((ratio - exact).abs() < 1e-9, "{ratio} vs {exact}");
        }
        assert!(
            s.e[peak] * s.dk() > 0.999 * s.total(),
            "grid {n}: power leaked"
        );
        assert!((grids.total_mass() - 1.0).abs() < 1e-3);
    }
}

#[test]
fn interpolation_and_spectrum_have_the_same_bits_on_any_thread_count() {
    let mut rng = Rng(9);
    let g = GridSpec::new(20, 1.0).unwrap();
    let p = random_particles(&mut rng, 3000, 1.0, (0.5 * g.cell(), 2.5 * g.cell()));
    let v: Vec<Vec<f64>> = (0..3).map(|_| rng.vec(3000, -1.0, 1.0)).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let grids =
                interpolate(KernelKind::Cubic, &p.view(), &[&v[0], &v[1], &v[2]], g).unwrap();
            let fft = Fft3::new(g.n);
            let s = velocity_spectrum(&grids, &fft).unwrap();
            let r = rho13_spectrum(&grids, &fft).unwrap();
            let rho =
                particle_density(KernelKind::Cubic, &p.x, &p.y, &p.z, &p.m, &p.h, 1.0).unwrap();
            (grids, s, r, rho)
        })
    };
    assert_eq!(run(1), run(4));
}

#[test]
fn rho13_of_uniform_density_scales_the_velocity_spectrum() {
    let mut rng = Rng(1);
    let g = GridSpec::new(10, 1.0).unwrap();
    let fields: Vec<Vec<f64>> = (0..3).map(|_| rng.vec(g.len(), -1.0, 1.0)).collect();
    let grids = GridFields {
        grid: g,
        fields,
        density: vec![8.0; g.len()],
        norm: vec![1.0; g.len()],
    };
    let fft = Fft3::new(g.n);
    let v = velocity_spectrum(&grids, &fft).unwrap();
    let w = rho13_spectrum(&grids, &fft).unwrap();
    for (a, b) in v.e.iter().zip(&w.e) {
        assert!((4.0 * a - b).abs() <= 1e-12 * b.abs());
    }
}

#[test]
fn particle_density_matches_brute_force() {
    let mut rng = Rng(21);
    for (n, hmax) in [(400, 0.08), (60, 0.4)] {
        let p = random_particles(&mut rng, n, 1.0, (0.02, hmax));
        let rho = particle_density(KernelKind::Cubic, &p.x, &p.y, &p.z, &p.m, &p.h, 1.0).unwrap();
        // Positions were drawn partly outside [0, 1): wrap them for the reference sum.
        let wrapped = |c: &[f64]| c.iter().map(|x| x.rem_euclid(1.0)).collect::<Vec<f64>>();
        let (x, y, z) = (wrapped(&p.x), wrapped(&p.y), wrapped(&p.z));
        let brute: Vec<f64> = (0..n)
            .map(|a| {
                let mut s = 0.0;
                for b in 0..n {
                    for sx in -1..=1 {
                        for sy in -1..=1 {
                            for sz in -1..=1 {
                                let d = [
                                    x[a] - x[b] + f64::from(sx),
                                    y[a] - y[b] + f64::from(sy),
                                    z[a] - z[b] + f64::from(sz),
                                ];
                                let q = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / p.h[a];
                                s += p.m[b] * CubicSpline::NORM_3D / p.h[a].powi(3)
                                    * CubicSpline::w(q);
                            }
                        }
                    }
                }
                s
            })
            .collect();
        assert_close("rho", &rho, &brute, 1e-12);
    }
}

#[test]
fn enstrophy_of_a_shear_mode_from_its_spectrum() {
    // vx = A sin(k y): <|curl v|^2> = A^2 k^2 / 2, all in one shell, so exact to round-off.
    let g = GridSpec::new(16, 1.0).unwrap();
    let (amp, m) = (0.4, 3.0);
    let mut vx = vec![0.0; g.len()];
    for k in 0..g.n {
        for j in 0..g.n {
            for i in 0..g.n {
                vx[g.index(i, j, k)] = amp * (2.0 * PI * m * g.centre(j)).sin();
            }
        }
    }
    let zero = vec![0.0; g.len()];
    let s = spectrum_of([&vx, &zero, &zero], g);
    let kk = 2.0 * PI * m;
    assert!((enstrophy_from_spectrum(&s) / (amp * amp * kk * kk / 2.0) - 1.0).abs() < 1e-12);
}

#[test]
fn bad_input_is_reported_not_panicked_on() {
    let g = GridSpec::new(4, 1.0).unwrap();
    let mut p = Owned {
        x: vec![0.1, 0.2],
        y: vec![0.1, 0.2],
        z: vec![0.1, f64::NAN],
        m: vec![1.0, 1.0],
        h: vec![0.3, 0.3],
        rho: vec![1.0, 1.0],
    };
    let err = interpolate(KernelKind::Cubic, &p.view(), &[], g).unwrap_err();
    assert!(err.to_string().contains("z[1]"), "{err}");
    p.z[1] = 0.5;
    p.h[0] = -1.0;
    assert!(interpolate(KernelKind::Cubic, &p.view(), &[], g).is_err());
    p.h[0] = 0.3;
    assert!(interpolate(KernelKind::Cubic, &p.view(), &[&[1.0]], g).is_err());
    let zero = vec![0.0; g.len()];
    assert!(power_spectrum(&[&zero], g, &Fft3::new(5)).is_err());
    assert!(power_spectrum(&[&zero[1..]], g, &Fft3::new(4)).is_err());
    assert!(GridSpec::new(0, 1.0).is_err() && GridSpec::new(4, -1.0).is_err());
}

// The pipeline writes spectrum.json and average.json by serialising these types: the literal
// strings pin the field names and their order, which are that file format.
#[test]
fn spectra_serialise_with_the_file_formats_field_names_in_order() {
    let s = Spectrum {
        k: vec![6.25, 12.5],
        e: vec![0.5, 0.125],
        modes: vec![6, 18],
    };
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(json, r#"{"k":[6.25,12.5],"e":[0.5,0.125],"modes":[6,18]}"#);
    assert_eq!(serde_json::from_str::<Spectrum>(&json).unwrap(), s);
    let a = AveragedSpectrum {
        k: vec![6.25],
        mean: vec![0.5],
        sigma: vec![0.0],
        modes: vec![6],
        count: 3,
    };
    let json = serde_json::to_string(&a).unwrap();
    assert_eq!(
        json,
        r#"{"k":[6.25],"mean":[0.5],"sigma":[0.0],"modes":[6],"count":3}"#
    );
    assert_eq!(serde_json::from_str::<AveragedSpectrum>(&json).unwrap(), a);
}
