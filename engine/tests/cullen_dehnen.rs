//! The Cullen & Dehnen switch (docs/physics.md 4.2): its matrix-corrected gradients are exact
//! for linear fields and second order on smooth ones, and alpha_loc matches the analytic value.

use reynolds_engine::viscosity::{cullen_dehnen_local, FlowRates};
use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation, Switch};
use std::f64::consts::TAU;

fn cd_config() -> EngineConfig {
    let mut c = EngineConfig::default();
    c.viscosity.switch = Switch::CullenDehnen;
    c.viscosity.alpha_min = 0.0;
    c.viscosity.alpha = 0.0;
    c
}

/// A lattice with small deterministic displacements (so R is a genuine matrix), the velocity
/// and acceleration set to the linear fields G (x - c) and H (x - c) after set-up.
fn linear_fields(g: [[f64; 3]; 3], h: [[f64; 3]; 3]) -> (Simulation, Vec<usize>) {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 12, 1.0, 1.2);
    for a in 0..p.len() {
        let s = (a as f64 * 0.618_033_988_75).fract() - 0.5;
        p.x[a] += 0.02 * s;
        p.y[a] += 0.015 * (3.0 * s).sin();
        p.z[a] -= 0.01 * (5.0 * s).cos();
    }
    let mut sim = Simulation::new(cd_config(), domain, p).unwrap();
    let p = &mut sim.particles;
    let mut inner = Vec::new();
    for a in 0..p.len() {
        let x = [p.x[a] - 0.5, p.y[a] - 0.5, p.z[a] - 0.5];
        let v: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| g[i][j] * x[j]).sum())
            .collect();
        let acc: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| h[i][j] * x[j]).sum())
            .collect();
        (p.vx[a], p.vy[a], p.vz[a]) = (v[0], v[1], v[2]);
        (p.ax[a], p.ay[a], p.az[a]) = (acc[0], acc[1], acc[2]);
        // Far from the periodic seam at 0 / 1, where the linear field jumps.
        if x.iter().all(|c| c.abs() < 0.5 - 2.5 * p.h[a]) {
            inner.push(a);
        }
    }
    (sim, inner)
}

#[test]
fn matrix_corrected_gradients_are_exact_for_linear_fields() {
    let g = [[0.3, -0.2, 0.1], [0.05, -0.4, 0.25], [-0.15, 0.2, 0.1]];
    let h = [[-1.0, 0.3, 0.0], [0.2, 0.5, -0.1], [0.0, 0.4, 0.2]];
    let (sim, inner) = linear_fields(g, h);
    let grads = sim.gradients();
    assert!(!inner.is_empty());
    for &a in &inner {
        for i in 0..3 {
            for j in 0..3 {
                // Exact up to round-off of ~60-term sums and a 3x3 inverse.
                assert!((grads[a].grad_v[i][j] - g[i][j]).abs() < 1e-12, "dv {i}{j}");
                assert!((grads[a].grad_a[i][j] - h[i][j]).abs() < 1e-12, "da {i}{j}");
            }
        }
    }
}

#[test]
fn alpha_loc_matches_the_analytic_value() {
    // Pure compression (no curl, xi = 1): D(div v)/Dt = tr H - g^2 = -1 - 0.25.
    let g = [[-0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let hm = [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let (sim, inner) = linear_fields(g, hm);
    let grads = sim.gradients();
    for &a in &inner {
        let h = sim.particles.h[a];
        let exact = 10.0 * h * h * 1.25;
        let got = cullen_dehnen_local(&FlowRates::from(&grads[a]), h, 1.0, &cd_config().viscosity);
        assert!(
            (got / exact - 1.0).abs() < 1e-3,
            "alpha_loc {got} vs {exact}"
        );
    }
    // A shear flow of the same strength is switched off by xi.
    let shear = [[0.0, -0.5, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let (sim, inner) = linear_fields(shear, hm);
    let grads = sim.gradients();
    for &a in &inner {
        // xi = (div v)^2 / |curl v|^2 with div v at round-off (~1e-16): alpha_loc ~ 1e-32.
        let got = cullen_dehnen_local(
            &FlowRates::from(&grads[a]),
            sim.particles.h[a],
            1.0,
            &cd_config().viscosity,
        );
        assert!(got < 1e-20, "alpha_loc in shear {got}");
    }
}

/// Largest error of d_y v_x for v_x = A sin(2 pi y) on an nx^3 lattice.
fn sine_error(nx: usize) -> f64 {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, 1.2);
    for a in 0..p.len() {
        p.vx[a] = 0.01 * (TAU * p.y[a]).sin();
    }
    let sim = Simulation::new(cd_config(), domain, p).unwrap();
    let grads = sim.gradients();
    let p = &sim.particles;
    (0..p.len())
        .map(|a| (grads[a].grad_v[0][1] - 0.01 * TAU * (TAU * p.y[a]).cos()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn gradients_converge_at_second_order_on_a_sine_field() {
    let (e16, e32) = (sine_error(16), sine_error(32));
    // Second order: halving h divides the error by ~4 (3 allows for the O(h^4) terms).
    assert!(e16 / e32 > 3.0, "errors {e16:e} (16) and {e32:e} (32)");
}

/// Amplitude ratio |v_k(t)| / |v_k(0)| of a travelling sound wave (amplitude 1e-4, 32 particles
/// per wavelength) after `periods` periods. The quintic kernel, and at most 10 periods: the simple
/// cubic lattice is an unstable equilibrium (the cubic spline's at ~0.5 cs/h; the quintic's
/// slower, measured e-folding 0.35 time units here), and by t ~ 12 its transverse noise (Mach
/// 5e-3 from round-off) swamps a 1e-4 wave, so longer runs measure the lattice, not the wave.
fn sound_wave_amplitude(config: EngineConfig, periods: f64) -> f64 {
    let domain = PeriodicBox {
        size: [1.0, 0.25, 0.25],
    };
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 32, 1.0, config.eta);
    let (amp, k) = (1e-4, TAU);
    for a in 0..p.len() {
        let x0 = p.x[a];
        p.x[a] = x0 + amp / k * (k * x0).cos();
        p.vx[a] = amp * (k * x0).sin();
    }
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let modulus = |sim: &Simulation| {
        let p = &sim.particles;
        let (mut re, mut im) = (0.0, 0.0);
        for a in 0..p.len() {
            let (s, c) = (k * p.x[a]).sin_cos();
            re += p.m[a] * p.vx[a] * c;
            im += p.m[a] * p.vx[a] * s;
        }
        re.hypot(im)
    };
    let m0 = modulus(&sim);
    while sim.time < periods {
        sim.step().unwrap();
    }
    modulus(&sim) / m0
}

#[test]
fn sound_waves_survive_cullen_dehnen_and_decay_under_constant_alpha() {
    let quintic = |switch: Switch, alpha: f64, alpha_min: f64| {
        let mut c = EngineConfig {
            kernel: reynolds_engine::KernelKind::Quintic,
            eta: 1.0,
            ..EngineConfig::default()
        };
        c.viscosity.switch = switch;
        c.viscosity.alpha = alpha;
        c.viscosity.alpha_min = alpha_min;
        c
    };
    let cd = sound_wave_amplitude(quintic(Switch::CullenDehnen, 0.0, 0.0), 10.0);
    let mm = sound_wave_amplitude(quintic(Switch::MorrisMonaghan, 0.1, 0.1), 5.0);
    let constant = sound_wave_amplitude(quintic(Switch::Constant, 1.0, 0.05), 5.0);
    let rate = |ratio: f64, periods: f64| -ratio.ln() / periods;
    let (r_cd, r_mm, r_c) = (rate(cd, 10.0), rate(mm, 5.0), rate(constant, 5.0));
    let msg = format!("amplitude: CD {cd} (10 periods), MM {mm}, constant {constant} (5 periods)");
    // Cullen & Dehnen (alpha_loc ~ 10 (kh)^2 dv/cs ~ 2e-5 here, docs/physics.md 9.3) loses less
    // than 1% in 10 periods, so at that rate it keeps >= 95% over 50 (measured: 1.0009, i.e. no
    // measurable loss); and it must not gain either, which would mean the lattice noise leaks in.
    assert!(cd.powi(5) >= 0.95 && cd < 1.01, "{msg}");
    // Morris & Monaghan with alpha_min = 0.1 in between (docs/physics.md 9.3: rate 0.0136 per
    // period; measured 0.0137); constant alpha = 1 (predicted 0.136, measured 0.119) at least 10x
    // faster than Cullen & Dehnen and, alpha being 10x larger, more than 5x faster than MM.
    assert!(r_c >= 10.0 * r_cd.max(0.0) && r_c >= 5.0 * r_mm, "{msg}");
    assert!(r_cd < r_mm && r_mm < r_c, "{msg}");
}

/// div v and curl v of the density loop (standard estimator) and of the Cullen & Dehnen path
/// (from the matrix-corrected grad v) for v = G (x - c) set before the first density solve.
fn div_and_curl(config: EngineConfig, displaced: bool, g: [[f64; 3]; 3]) -> Vec<(f64, [f64; 3])> {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 12, 1.0, 1.2);
    let h = p.h[0];
    let mut out = Vec::new();
    for a in 0..p.len() {
        if displaced {
            let s = (a as f64 * 0.618_033_988_75).fract() - 0.5;
            p.x[a] += 0.02 * s;
            p.y[a] += 0.015 * (3.0 * s).sin();
        }
        let x = [p.x[a] - 0.5, p.y[a] - 0.5, p.z[a] - 0.5];
        let v: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| g[i][j] * x[j]).sum())
            .collect();
        (p.vx[a], p.vy[a], p.vz[a]) = (v[0], v[1], v[2]);
    }
    let sim = Simulation::new(config, domain, p).unwrap();
    let p = &sim.particles;
    for a in 0..p.len() {
        let x = [p.x[a] - 0.5, p.y[a] - 0.5, p.z[a] - 0.5];
        if x.iter().all(|c| c.abs() < 0.5 - 2.5 * h) {
            out.push((p.divv[a], [p.curlx[a], p.curly[a], p.curlz[a]]));
        }
    }
    out
}

#[test]
fn divergence_and_curl_have_the_right_sign_and_size_on_both_paths() {
    // tr G = 0.2, curl G = (g32 - g23, g13 - g31, g21 - g12) = (0.1, 0.3, 0.15).
    let g = [[0.3, -0.1, 0.2], [0.05, 0.1, 0.05], [-0.1, 0.15, -0.2]];
    let (div, curl) = (0.2, [0.1, 0.3, 0.15]);
    // The Balsara limiter reads curl v, so the density loop sums it (a run that reads neither it
    // nor the Cullen & Dehnen switch holds none).
    let mut standard = EngineConfig::default();
    standard.viscosity.balsara = true;
    // The standard estimator on an undisplaced cubic lattice is exact up to the lattice's
    // normalisation error of sum m x_ab d_j W (~1e-3 at eta 1.2, the lattice-sum offset of the
    // density test) times |G| ~ 0.4: 2e-3 absolute is well above that and far below a sign error.
    for (d, c) in div_and_curl(standard, false, g) {
        assert!((d - div).abs() < 2e-3, "div {d}");
        for k in 0..3 {
            assert!((c[k] - curl[k]).abs() < 2e-3, "curl {k}: {c:?}");
        }
    }
    // The matrix-corrected grad v is exact to round-off even on a displaced lattice.
    for (d, c) in div_and_curl(cd_config(), true, g) {
        assert!((d - div).abs() < 1e-12, "div {d}");
        for k in 0..3 {
            assert!((c[k] - curl[k]).abs() < 1e-12, "curl {k}: {c:?}");
        }
    }
}
