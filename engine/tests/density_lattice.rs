//! Grad-h density of uniform lattices (docs/physics.md 9.1). The solver's density must equal the
//! SPH sum at its h (checked against an independent brute-force lattice sum), h and rho must
//! satisfy h = eta (m/rho)^(1/3), and on a cubic lattice h = eta dx to 3e-4 (Phantom's
//! test_derivs check).

use reynolds_engine::kernel::{CubicSpline, Kernel, QuinticSpline, WendlandC4};
use reynolds_engine::{initial, EngineConfig, KernelKind, Lattice, PeriodicBox, Simulation};

/// Direct sum over every periodic image of every particle (no neighbour search involved).
fn brute_density<K: Kernel>(p: &reynolds_engine::Particles, a: usize, h: f64) -> f64 {
    let mut rho = 0.0;
    for b in 0..p.len() {
        for (ix, iy, iz) in
            (-1..=1).flat_map(|i| (-1..=1).flat_map(move |j| (-1..=1).map(move |k| (i, j, k))))
        {
            let dx = p.x[a] - p.x[b] + f64::from(ix);
            let dy = p.y[a] - p.y[b] + f64::from(iy);
            let dz = p.z[a] - p.z[b] + f64::from(iz);
            let q = (dx * dx + dy * dy + dz * dz).sqrt() / h;
            rho += p.m[b] * K::NORM_3D * K::w(q) / (h * h * h);
        }
    }
    rho
}

fn check(kernel: KernelKind, lattice: Lattice, nx: usize) -> f64 {
    let config = EngineConfig {
        kernel,
        eta: kernel.default_eta(),
        ..EngineConfig::default()
    };
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, lattice, nx, 1.0, config.eta);
    // Start 10% off so the Newton-Raphson iteration has to work.
    for h in &mut p.h {
        *h *= 1.1;
    }
    let sim = Simulation::new(config, domain, p).unwrap();
    let p = &sim.particles;
    let dx = 1.0 / (p.len() as f64).cbrt();
    let mut worst_h: f64 = 0.0;
    for a in [0, p.len() / 3, p.len() - 1] {
        let (h, rho) = (p.h[a], p.rho[a]);
        let sum = match kernel {
            KernelKind::Cubic => brute_density::<CubicSpline>(p, a, h),
            KernelKind::Quintic => brute_density::<QuinticSpline>(p, a, h),
            KernelKind::WendlandC4 => brute_density::<WendlandC4>(p, a, h),
        };
        // The accepted rho comes from the constraint after a Newton step whose correction was
        // below tolerance 1e-4, so it matches the sum to second order: 1e-6 leaves margin.
        assert!(
            (rho / sum - 1.0).abs() < 1e-6,
            "{kernel:?} {lattice:?}: rho {rho} vs sum {sum}"
        );
        let h_of_rho = config.eta * (p.m[a] / rho).cbrt();
        assert!(
            (h / h_of_rho - 1.0).abs() < 1e-12,
            "{kernel:?}: h and rho inconsistent"
        );
        assert!(p.omega[a] > 0.0);
    }
    for a in 0..p.len() {
        worst_h = worst_h.max((p.h[a] / (config.eta * dx) - 1.0).abs());
    }
    worst_h
}

#[test]
fn cubic_lattice_density_for_every_kernel() {
    // Phantom's bound for the cubic spline: the lattice sum itself differs from rho_0 by 8.1e-4
    // (an exact property of the kernel at eta 1.2 on this lattice), so h = eta dx holds to 1/3 of
    // that, 2.7e-4 < 3e-4. The other kernels' lattice sums differ more (Wendland C4 at 1.5: 2.9e-3
    // in rho), so for them the exact brute-force comparison inside `check` is the test.
    let err = check(KernelKind::Cubic, Lattice::Cubic, 16);
    assert!(err < 3e-4, "cubic: h off eta dx by {err:e}");
    for k in [KernelKind::Quintic, KernelKind::WendlandC4] {
        let err = check(k, Lattice::Cubic, 16);
        assert!(err < 1.5e-3, "{k:?}: h off eta dx by {err:e}");
    }
}

#[test]
fn close_packed_lattice_density_for_every_kernel() {
    for k in [
        KernelKind::Cubic,
        KernelKind::Quintic,
        KernelKind::WendlandC4,
    ] {
        // The fcc lattice sum differs from rho_0 by up to 2e-3 for these eta; h follows it.
        let err = check(k, Lattice::ClosePacked, 16);
        assert!(err < 1e-3, "{k:?}: h off the lattice spacing by {err:e}");
    }
}
