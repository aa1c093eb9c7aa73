//! Issue 4, item 6: median cost of looking up a present key among 10^4 entries (aim < 100 us) and
//! of hashing a typical task description (aim < 10 us).
//!
//! The store is built on /dev/shm when there is one (10^4 fsynced commits on a real disk take
//! minutes); lookups read through the page cache either way. `REYNOLDS_BENCH_DIR` picks another
//! place, e.g. a real disk.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use reynolds_cache::{Key, Lookup, Store, Task};
use serde::Serialize;

#[derive(Serialize)]
struct Eos {
    kind: &'static str,
    cs: f64,
    gamma: f64,
}

#[derive(Serialize)]
struct Viscosity {
    switch: &'static str,
    alpha_min: f64,
    alpha_max: f64,
    beta: f64,
    balsara: bool,
    decay: f64,
}

#[derive(Serialize)]
struct Driving {
    kind: &'static str,
    decay: f64,
    kmin: f64,
    kmax: f64,
    update: f64,
    spectrum: &'static str,
    solenoidal_weight: f64,
    seed: u64,
    energy: f64,
}

/// About what a resolved simulation segment looks like: ~30 parameters, nested.
#[derive(Serialize)]
struct Params {
    kernel: &'static str,
    eta: f64,
    nx: u32,
    lattice: &'static str,
    mach: f64,
    eos: Eos,
    viscosity: Viscosity,
    driving: Driving,
    courant: f64,
    force_factor: f64,
    t_start: f64,
    t_end: f64,
    snapshots: Vec<f64>,
}

fn params(n: u32) -> Params {
    Params {
        kernel: "cubic",
        eta: 1.2,
        nx: 24 + n % 3 * 8,
        lattice: "cubic",
        mach: [0.1, 0.3, 1.0, 3.0][n as usize % 4],
        eos: Eos {
            kind: "isothermal",
            cs: 1.0,
            gamma: 1.0,
        },
        viscosity: Viscosity {
            switch: "morris-monaghan",
            alpha_min: 0.05,
            alpha_max: 1.0,
            beta: 2.0,
            balsara: false,
            decay: 0.1,
        },
        driving: Driving {
            kind: "ornstein-uhlenbeck",
            decay: 1.0,
            kmin: std::f64::consts::TAU,
            kmax: 3.0 * std::f64::consts::TAU,
            update: 0.005,
            spectrum: "kolmogorov",
            solenoidal_weight: 1.0,
            seed: 1,
            energy: 0.5,
        },
        courant: 0.3,
        force_factor: 0.25,
        t_start: f64::from(n),
        t_end: f64::from(n) + 1.0,
        snapshots: vec![f64::from(n) + 0.5, f64::from(n) + 1.0],
    }
}

fn task(n: u32, input: Key) -> Task {
    match Task::new("simulate", "engine-model 1", &params(n)) {
        Ok(t) => t
            .with_input("checkpoint", input)
            .with_input("initial-conditions", input),
        Err(e) => panic!("{e}"),
    }
}

fn bench(c: &mut Criterion) {
    const ENTRIES: u32 = 10_000;
    let base = std::env::var_os("REYNOLDS_BENCH_DIR").map(std::path::PathBuf::from);
    let base = base.unwrap_or_else(|| {
        let shm = std::path::Path::new("/dev/shm");
        if shm.is_dir() {
            shm.to_owned()
        } else {
            std::env::temp_dir()
        }
    });
    let dir = tempfile::tempdir_in(base).unwrap_or_else(|e| panic!("{e}"));
    let store = Store::open(dir.path()).unwrap_or_else(|e| panic!("{e}"));
    let input = Key::of(&"input").unwrap_or_else(|e| panic!("{e}"));
    let mut keys = Vec::with_capacity(ENTRIES as usize);
    for n in 0..ENTRIES {
        let t = task(n, input);
        if let Ok(Lookup::Miss(w)) = store.get_or_lock(&t) {
            let ok = w
                .write("data.bin", &[n as u8; 256])
                .and_then(|()| w.commit());
            keys.push(ok.unwrap_or_else(|e| panic!("{e}")).key());
        }
    }
    assert_eq!(keys.len(), ENTRIES as usize);

    let mut i = 0;
    c.bench_function("lookup present key (10^4 entries)", |b| {
        b.iter(|| {
            i = (i + 7919) % keys.len();
            let hit = store.get(black_box(&keys[i]));
            assert!(matches!(hit, Ok(Some(_))));
        });
    });
    let missing = task(ENTRIES + 1, input).key();
    c.bench_function("lookup missing key (10^4 entries)", |b| {
        b.iter(|| assert!(matches!(store.get(black_box(&missing)), Ok(None))));
    });
    let p = params(7);
    let built = task(7, input);
    c.bench_function("key of a built task (render + blake3)", |b| {
        b.iter(|| black_box(&built).key());
    });
    c.bench_function("hash typical task description", |b| {
        b.iter(|| {
            let t = Task::new("simulate", "engine-model 1", black_box(&p));
            t.map(|t| t.with_input("checkpoint", input).key())
                .unwrap_or(input)
        });
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
