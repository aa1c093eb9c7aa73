//! Analysis benchmarks (issue 3): interpolation + FFT + binning of 64^3 particles onto a 128^3
//! grid, its parts, and one 3D FFT of 128^3 alone, to set against `numpy.fft.fftn` on the same
//! grid size (`numpy_fft.py` beside this file). Run: `cargo bench -p reynolds-engine --bench
//! analysis`; criterion reports the median under "median" in its estimates, and the mean/interval
//! on the terminal.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use reynolds_engine::analysis::{interpolate, velocity_spectrum, Fft3, GridSpec, SphParticles};
use reynolds_engine::{initial, KernelKind, PeriodicBox};
use rustfft::num_complex::Complex64;

fn analysis(c: &mut Criterion) {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, initial::Lattice::Cubic, 64, 1.0, 1.2);
    initial::random_velocity(&mut p, &domain, 0.3, 1.0, 1, 3);
    let grid = GridSpec::new(128, 1.0).unwrap();
    let fft = Fft3::new(grid.n);
    let sph = SphParticles::from_particles(&p);
    let v: [&[f64]; 3] = [&p.vx, &p.vy, &p.vz];

    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    g.bench_function("interpolate+fft+bin 64^3 -> 128^3", |b| {
        b.iter(|| {
            let grids = interpolate(KernelKind::Cubic, &sph, &v, grid).unwrap();
            velocity_spectrum(&grids, &fft).unwrap()
        });
    });
    g.bench_function("interpolate 64^3 -> 128^3", |b| {
        b.iter(|| interpolate(KernelKind::Cubic, &sph, &v, grid).unwrap());
    });
    let grids = interpolate(KernelKind::Cubic, &sph, &v, grid).unwrap();
    g.bench_function("spectrum (2 FFTs + binning) 128^3", |b| {
        b.iter(|| velocity_spectrum(&grids, &fft).unwrap());
    });
    let data: Vec<Complex64> = grids.fields[0]
        .iter()
        .map(|&x| Complex64::new(x, 0.0))
        .collect();
    g.bench_function("fft 128^3 complex", |b| {
        b.iter_batched_ref(|| data.clone(), |d| fft.forward(d), BatchSize::LargeInput);
    });
    g.finish();
}

criterion_group!(benches, analysis);
criterion_main!(benches);
