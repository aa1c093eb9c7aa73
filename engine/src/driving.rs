//! Ornstein-Uhlenbeck turbulence driving in Fourier space (Eswaran & Pope 1988; Federrath et al.
//! 2010), the algorithm of Phantom's `forcing.f90` and GADGET3/GIZMO's `turb_driving.c`
//! (docs/physics.md 6): a fixed set of wavevectors, 6 OU phases per mode updated every `update`
//! of simulated time, Helmholtz-projected with the solenoidal weight and summed at particle
//! positions.
//!
//! Two update schedules ([`DrivingSchedule`]): by default the phases advance by the number of
//! update intervals simulated time crossed (the exact OU process, whatever the timestep);
//! `once-per-step` is Phantom's rule (at most one update per derivative evaluation, applied after
//! the acceleration is evaluated), whose forcing decorrelates more slowly than its decay time says
//! wherever the timestep exceeds the update interval (docs/phantom-comparison.md).
//! The random stream is ChaCha8 from the seed, and its position is part of the checkpoint.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use crate::pairs::simd::{self, Isa};

/// Amplitude a(k) of the driven modes (Phantom `st_spectform`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForcingSpectrum {
    /// a = 1 in the band.
    Band,
    /// a = 1 - 4 (k - k_c)^2 / (k_max - k_min)^2 (Phantom's default).
    Parabola,
    /// a = (k_min / k)^(5/3), the "k^-5/3" amplitude of Bauer & Springel and Price 2012 (default).
    #[default]
    Kolmogorov,
}

/// Whether and how the box is driven.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrivingKind {
    /// No driving (default: only enabled physics runs).
    #[default]
    Off,
    /// Ornstein-Uhlenbeck forcing.
    OrnsteinUhlenbeck,
}

/// When the OU phases are advanced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrivingSchedule {
    /// One update per update interval that simulated time crossed: the exact OU process with
    /// the configured decay time, independent of the timestep (default).
    #[default]
    PerInterval,
    /// Phantom's rule (`forcing.f90`): an evaluation at time t uses the current phases and, when
    /// t passed the last update's interval start by more than one interval, then applies one
    /// update (however many intervals passed). Where dt exceeds the interval the forcing
    /// decorrelates dt / interval times more slowly than the decay time.
    OncePerStep,
}

/// Driving parameters; the defaults are the paper's (docs/physics.md 6, Price 2012).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DrivingConfig {
    /// Off or Ornstein-Uhlenbeck.
    pub kind: DrivingKind,
    /// OU variance parameter E (`st_energy`): sigma = sqrt(E / T).
    pub energy: f64,
    /// Autocorrelation time T (`st_decay`).
    pub decay: f64,
    /// Smallest driven |k| (radians per unit length).
    pub kmin: f64,
    /// Largest driven |k|.
    pub kmax: f64,
    /// Interval between OU updates (`st_dtfreq`).
    pub update: f64,
    /// Amplitude of the modes.
    pub spectrum: ForcingSpectrum,
    /// 1 = solenoidal, 0 = compressive.
    pub solenoidal_weight: f64,
    /// Overall amplitude factor (`st_amplfac`).
    pub amplitude: f64,
    /// Seed of the random stream.
    pub seed: u64,
    /// When the phases are advanced.
    pub schedule: DrivingSchedule,
}

impl Default for DrivingConfig {
    fn default() -> Self {
        DrivingConfig {
            kind: DrivingKind::Off,
            energy: 0.002,
            decay: 1.0,
            kmin: TAU,
            kmax: 3.0 * TAU,
            update: 0.005,
            spectrum: ForcingSpectrum::Kolmogorov,
            solenoidal_weight: 1.0,
            amplitude: 1.0,
            seed: 1,
            schedule: DrivingSchedule::PerInterval,
        }
    }
}

/// One driven wavevector and its amplitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Integer wavevector n (k = 2 pi n / L).
    pub n: [i32; 3],
    /// Wavevector k.
    pub k: [f64; 3],
    /// Spectral amplitude a(k).
    pub amplitude: f64,
}

/// The driving's evolving state: OU phases, the random stream and the updates done.
#[derive(Clone, Debug)]
pub struct Driving {
    config: DrivingConfig,
    modes: Vec<Mode>,
    /// 6 phases per mode: (Re, Im) x 3 components, Phantom's layout 6m + 2j (+1).
    phases: Vec<f64>,
    /// Projected phases (aka, akb) per mode, recomputed after each update.
    projected: Vec<[[f64; 3]; 2]>,
    /// The projected phases times 2 A N_zeta a_m: what the per-particle mode sum multiplies.
    weights: Vec<[[f64; 3]; 2]>,
    /// The distinct (n_x, n_y) of the modes, and per mode its entry there and n_z + NMAX: the
    /// tables of [`accelerations`](Self::accelerations).
    pairs: Vec<[i32; 2]>,
    mode_index: Vec<(usize, usize)>,
    /// The largest |n| of any mode on any axis: how far the per-axis power tables go.
    reach: usize,
    rng: ChaCha8Rng,
    /// OU updates applied so far (per interval: the phases hold for t in [updates, updates + 1)
    /// times the interval).
    updates: u64,
    /// Once per step only: the schedule's clock.
    clock: StepClock,
}

/// Phantom's schedule state: the interval start of the last update decision (`tprev`, in
/// intervals; `None` before the first evaluation) and whether an update decided at the last
/// evaluation is still to be applied before the next one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepClock {
    /// floor(t / interval) at the last update decision.
    pub last: Option<u64>,
    /// An update is due before the next evaluation.
    pub pending: bool,
}

/// Everything a checkpoint needs to continue the driving bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct DrivingState {
    /// The OU phases (6 per mode).
    pub phases: Vec<f64>,
    /// Position of the random stream.
    pub word_pos: u128,
    /// OU updates applied so far.
    pub updates: u64,
    /// The once-per-step schedule's clock (default under the per-interval schedule).
    pub clock: StepClock,
}

/// Largest |n| per axis of a driven mode that [`Driving::accelerations`] evaluates.
const NMAX: usize = 8;
/// Particles evaluated together by [`Driving::accelerations`].
pub const LANES: usize = 8;
/// Distinct (n_x >= 0, n_y) a mode set can have.
const MAX_PAIRS: usize = (NMAX + 1) * (2 * NMAX + 1);

/// The distinct (n_x, n_y) of `modes`, and per mode (its entry there, n_z + NMAX).
fn mode_tables(modes: &[Mode]) -> (Vec<[i32; 2]>, Vec<(usize, usize)>) {
    let mut pairs: Vec<[i32; 2]> = Vec::new();
    let index = modes
        .iter()
        .map(|m| {
            let xy = [m.n[0], m.n[1]];
            let i = pairs.iter().position(|&q| q == xy).unwrap_or_else(|| {
                pairs.push(xy);
                pairs.len() - 1
            });
            (i, (m.n[2] + NMAX as i32) as usize)
        })
        .collect();
    (pairs, index)
}

/// The wavevectors with n_x >= 0, (n_x, +-n_y, +-n_z), kmin <= |k| <= kmax in a box of side
/// `size`: all four sign combinations are kept even where n_y or n_z is 0, as Phantom and GIZMO do
/// (112 entries for the default band in a unit box).
pub fn modes(config: &DrivingConfig, size: [f64; 3]) -> Vec<Mode> {
    let nmax = |l: f64| (config.kmax * l / TAU).floor() as i32;
    let mut out = Vec::new();
    let kc = 0.5 * (config.kmin + config.kmax);
    for nx in 0..=nmax(size[0]) {
        for ny in 0..=nmax(size[1]) {
            for nz in 0..=nmax(size[2]) {
                for (sy, sz) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
                    let n = [nx, sy * ny, sz * nz];
                    let k = [
                        TAU * f64::from(n[0]) / size[0],
                        TAU * f64::from(n[1]) / size[1],
                        TAU * f64::from(n[2]) / size[2],
                    ];
                    let kk = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
                    if kk < config.kmin || kk > config.kmax {
                        continue;
                    }
                    let amplitude = match config.spectrum {
                        ForcingSpectrum::Band => 1.0,
                        ForcingSpectrum::Parabola => {
                            let w = config.kmax - config.kmin;
                            1.0 - 4.0 * (kk - kc) * (kk - kc) / (w * w)
                        }
                        ForcingSpectrum::Kolmogorov => (config.kmin / kk).powf(5.0 / 3.0),
                    };
                    out.push(Mode { n, k, amplitude });
                }
            }
        }
    }
    out
}

/// Standard normal deviate by Box-Muller, portable and reproducible from the stream.
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>(); // in (0, 1], so ln is finite
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

impl Driving {
    /// Start the driving: phases drawn from N(0, sigma^2), sigma = sqrt(E / T).
    pub fn new(config: DrivingConfig, size: [f64; 3]) -> Driving {
        let modes = modes(&config, size);
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let sigma = (config.energy / config.decay).sqrt();
        let phases = (0..6 * modes.len())
            .map(|_| sigma * gaussian(&mut rng))
            .collect();
        let (pairs, mode_index) = mode_tables(&modes);
        let reach = modes
            .iter()
            .flat_map(|m| m.n)
            .map(|n| n.unsigned_abs() as usize)
            .max()
            .unwrap_or(0);
        let mut d = Driving {
            config,
            pairs,
            mode_index,
            reach,
            projected: vec![[[0.0; 3]; 2]; modes.len()],
            weights: vec![[[0.0; 3]; 2]; modes.len()],
            modes,
            phases,
            rng,
            updates: 0,
            clock: StepClock::default(),
        };
        d.project();
        d
    }

    /// The driven modes.
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }

    /// OU updates applied so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The OU phases (6 per mode).
    pub fn phases(&self) -> &[f64] {
        &self.phases
    }

    /// Projected (real, imaginary) amplitude vectors of each mode.
    pub fn projected(&self) -> &[[[f64; 3]; 2]] {
        &self.projected
    }

    /// Make the phases those of a derivative evaluation at time `t`; call it before each
    /// evaluation, in order. Per interval: one update per interval crossed since the last call.
    /// Once per step: the update decided at the previous evaluation is applied, and one is
    /// decided for after this one if `t` is more than an interval past the last decision's
    /// interval start (Phantom's `t > tprev + st_dtfreq`, `tprev` = the interval start of t).
    pub fn advance_to(&mut self, t: f64) {
        match self.config.schedule {
            DrivingSchedule::PerInterval => {
                let target = (t / self.config.update).floor().max(0.0) as u64;
                if target > self.updates {
                    let n = target - self.updates;
                    self.ou_updates(n);
                }
            }
            DrivingSchedule::OncePerStep => {
                if self.clock.pending {
                    self.ou_updates(1);
                    self.clock.pending = false;
                }
                let interval = self.config.update;
                let due = match self.clock.last {
                    None => true,
                    Some(k) => t > (k + 1) as f64 * interval,
                };
                if due {
                    self.clock.last = Some((t / interval).floor().max(0.0) as u64);
                    self.clock.pending = true;
                }
            }
        }
    }

    /// Apply `n` OU steps of one update interval each, then re-project.
    fn ou_updates(&mut self, n: u64) {
        let f = (-self.config.update / self.config.decay).exp();
        let sigma = (self.config.energy / self.config.decay).sqrt();
        let kick = sigma * (1.0 - f * f).sqrt();
        for _ in 0..n {
            for x in &mut self.phases {
                *x = f * *x + kick * gaussian(&mut self.rng);
            }
            self.updates += 1;
        }
        self.project();
    }

    fn project(&mut self) {
        let zeta = self.config.solenoidal_weight;
        let norm = 2.0 * self.config.amplitude * 3f64.sqrt()
            / (1.0 - 2.0 * zeta + 3.0 * zeta * zeta).sqrt();
        for (m, mode) in self.modes.iter().enumerate() {
            let k = mode.k;
            let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
            for part in 0..2 {
                let b = [
                    self.phases[6 * m + part],
                    self.phases[6 * m + 2 + part],
                    self.phases[6 * m + 4 + part],
                ];
                let kb = (k[0] * b[0] + k[1] * b[1] + k[2] * b[2]) / k2;
                for j in 0..3 {
                    let par = k[j] * kb;
                    let v = zeta * (b[j] - par) + (1.0 - zeta) * par;
                    self.projected[m][part][j] = v;
                    self.weights[m][part][j] = norm * mode.amplitude * v;
                }
            }
        }
    }

    /// Driving acceleration at position `x`:
    /// f = 2 A N_zeta sum_m a_m [aka_m cos(k_m.x) - akb_m sin(k_m.x)],
    /// N_zeta = sqrt(3) / sqrt(1 - 2 zeta + 3 zeta^2) (keeps the rms force independent of zeta).
    pub fn acceleration(&self, x: [f64; 3], size: [f64; 3]) -> [f64; 3] {
        let mut f = [[0.0; 3]];
        self.accelerations(&[x[0]], &[x[1]], &[x[2]], size, &mut f);
        f[0]
    }

    /// [`acceleration`](Self::acceleration) of many particles, `out[i]` at `(x[i], y[i], z[i])`,
    /// on the widest vector path the CPU has (each lane does the same IEEE operations on every
    /// path, so the bits are the same).
    pub fn accelerations(
        &self,
        x: &[f64],
        y: &[f64],
        z: &[f64],
        size: [f64; 3],
        out: &mut [[f64; 3]],
    ) {
        mode_sums_of(self, [x, y, z], size, out);
    }

    /// Largest |n| component the fast evaluation supports.
    pub(crate) fn supported(config: &DrivingConfig, size: [f64; 3]) -> bool {
        size.iter().all(|&l| config.kmax * l / TAU <= NMAX as f64)
    }

    /// State to checkpoint: phases, stream position, updates done and the schedule's clock.
    pub fn save(&self) -> DrivingState {
        DrivingState {
            phases: self.phases.clone(),
            word_pos: self.rng.get_word_pos(),
            updates: self.updates,
            clock: self.clock,
        }
    }

    /// Rebuild from [`save`](Self::save)d state; `None` if it does not fit the configuration.
    pub fn restore(config: DrivingConfig, size: [f64; 3], state: DrivingState) -> Option<Driving> {
        let mut d = Driving::new(config, size);
        if state.phases.len() != d.phases.len() {
            return None;
        }
        d.phases = state.phases;
        d.rng.set_word_pos(state.word_pos);
        d.updates = state.updates;
        d.clock = state.clock;
        d.project();
        Some(d)
    }

    /// Replace the OU phases (6 per mode, Phantom's layout), e.g. with another code's, and
    /// re-project them; `false` if the count does not fit the modes. For comparisons only: the
    /// random stream is left where it is.
    pub fn set_phases(&mut self, phases: &[f64]) -> bool {
        if phases.len() != self.phases.len() {
            return false;
        }
        self.phases.copy_from_slice(phases);
        self.project();
        true
    }
}

simd::dispatch! {
    /// [`Driving::accelerations`] on the path detection proves.
    fn mode_sums_of<;>(
        driving: &Driving,
        pos: [&[f64]; 3],
        size: [f64; 3],
        out: &mut [[f64; 3]],
    ) => mode_sums
}

/// The mode sum of [`Driving::acceleration`] for particles taken [`LANES`] at a time with the
/// mode loop outside, so the per-mode work runs on contiguous lanes (vectorised, as wide as `I`
/// allows) instead of one particle's dependent chain. Each lane is computed alone, so a
/// particle's value depends neither on its batch nor on the vector width.
#[inline(always)]
fn mode_sums<I: Isa>(_: I, d: &Driving, pos: [&[f64]; 3], size: [f64; 3], out: &mut [[f64; 3]]) {
    const W: usize = 2 * NMAX + 1;
    // e^{i 2 pi n x / L} per axis, n = -NMAX..=NMAX, and lane; only |n| <= reach is written
    // (after n = 0, once), and only that is read.
    let mut re = [[[1.0f64; LANES]; W]; 3];
    let mut im = [[[0.0f64; LANES]; W]; 3];
    // e^{i 2 pi (n_x x + n_y y) / L} is shared by the modes with the same (n_x, n_y): it is
    // tabulated per batch, and each mode then costs one complex product.
    let mut xy_re = [[0.0f64; LANES]; MAX_PAIRS];
    let mut xy_im = [[0.0f64; LANES]; MAX_PAIRS];
    // cos and sin of each mode's phase per lane.
    let mut phase = vec![[[0.0f64; LANES]; 2]; d.mode_index.len()];
    let mut start = 0;
    while start < out.len() {
        let len = LANES.min(out.len() - start);
        for axis in 0..3 {
            axis_powers(
                &pos[axis][start..start + len],
                size[axis],
                d.reach,
                &mut re[axis],
                &mut im[axis],
            );
        }
        for (k, &[nx, ny]) in d.pairs.iter().enumerate() {
            let (rx, ix) = (&re[0][nx as usize + NMAX], &im[0][nx as usize + NMAX]);
            let iy = (ny + NMAX as i32) as usize;
            let (ry, iy) = (&re[1][iy], &im[1][iy]);
            for l in 0..LANES {
                xy_re[k][l] = rx[l] * ry[l] - ix[l] * iy[l];
                xy_im[k][l] = rx[l] * iy[l] + ix[l] * ry[l];
            }
        }
        // cos and sin of every mode's phase first, then the sum one component at a time:
        // with the three components in one mode loop the compiler vectorised across them
        // instead of across the eight lanes (~12 instructions per mode and particle).
        for (&(k, nz), row) in d.mode_index.iter().zip(&mut phase) {
            let (rxy, ixy) = (&xy_re[k], &xy_im[k]);
            let (rz, iz) = (&re[2][nz], &im[2][nz]);
            let mut cos = [0.0f64; LANES];
            let mut sin = [0.0f64; LANES];
            for l in 0..LANES {
                cos[l] = rxy[l] * rz[l] - ixy[l] * iz[l];
                sin[l] = rxy[l] * iz[l] + ixy[l] * rz[l];
            }
            *row = [cos, sin];
        }
        let mut f = [[0.0f64; LANES]; 3];
        for (j, fj) in f.iter_mut().enumerate() {
            for ([cos, sin], [wc, ws]) in phase.iter().zip(&d.weights) {
                let (c, s) = (wc[j], ws[j]);
                for l in 0..LANES {
                    fj[l] += c * cos[l] - s * sin[l];
                }
            }
        }
        for (l, o) in out[start..start + len].iter_mut().enumerate() {
            *o = [f[0][l], f[1][l], f[2][l]];
        }
        start += len;
    }
}

/// e^{i 2 pi n x / L} for n = -reach..=reach of the lanes `x` (at most [`LANES`]; the lanes
/// past them take x = 0) by repeated multiplication: one sincos per particle and axis instead
/// of one per mode.
#[inline(always)]
fn axis_powers(
    x: &[f64],
    size: f64,
    reach: usize,
    re: &mut [[f64; LANES]; 2 * NMAX + 1],
    im: &mut [[f64; LANES]; 2 * NMAX + 1],
) {
    let (mut s, mut c) = ([0.0; LANES], [1.0; LANES]);
    for (l, &x) in x.iter().enumerate() {
        (s[l], c[l]) = (TAU * x / size).sin_cos();
    }
    for n in 1..=reach {
        for l in 0..LANES {
            let (r0, i0) = (re[NMAX + n - 1][l], im[NMAX + n - 1][l]);
            let (r, i) = (r0 * c[l] - i0 * s[l], r0 * s[l] + i0 * c[l]);
            re[NMAX + n][l] = r;
            im[NMAX + n][l] = i;
            re[NMAX - n][l] = r;
            im[NMAX - n][l] = -i;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(spectrum: ForcingSpectrum) -> DrivingConfig {
        DrivingConfig {
            kind: DrivingKind::OrnsteinUhlenbeck,
            spectrum,
            ..DrivingConfig::default()
        }
    }

    #[test]
    fn mode_set_matches_phantom() {
        // docs/physics.md 6.1: 112 entries for [2 pi, 6 pi], sum a^2 = 112, 50.9, 20.8 (three
        // figures; the parabola's 50.9 comes from Phantom's rounded band edges 6.28 and 18.86,
        // exact 2 pi and 6 pi give 50.85).
        for (s, sum) in [
            (ForcingSpectrum::Band, 112.0),
            (ForcingSpectrum::Parabola, 50.9),
            (ForcingSpectrum::Kolmogorov, 20.8),
        ] {
            let m = modes(&cfg(s), [1.0; 3]);
            assert_eq!(m.len(), 112);
            let a2: f64 = m.iter().map(|m| m.amplitude * m.amplitude).sum();
            assert!((a2 - sum).abs() < 0.06, "{s:?}: {a2}");
            for mode in &m {
                let k = (mode.k.iter().map(|k| k * k).sum::<f64>()).sqrt();
                assert!((TAU - 1e-12..=3.0 * TAU + 1e-12).contains(&k));
            }
        }
    }

    #[test]
    fn solenoidal_forcing_is_divergence_free_and_compressive_curl_free() {
        for zeta in [1.0, 0.0] {
            let mut c = cfg(ForcingSpectrum::Kolmogorov);
            c.solenoidal_weight = zeta;
            let mut d = Driving::new(c, [1.0; 3]);
            d.advance_to(0.1);
            for (mode, p) in d.modes().iter().zip(d.projected()) {
                let k = mode.k;
                let kk = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
                for v in p {
                    let vv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    let dot = (k[0] * v[0] + k[1] * v[1] + k[2] * v[2]) / (kk * vv);
                    let cross = [
                        k[1] * v[2] - k[2] * v[1],
                        k[2] * v[0] - k[0] * v[2],
                        k[0] * v[1] - k[1] * v[0],
                    ];
                    let cr = (cross.iter().map(|c| c * c).sum::<f64>()).sqrt() / (kk * vv);
                    // Each mode's amplitude is perpendicular (zeta = 1) or parallel (zeta = 0) to
                    // k to round-off, so div f (resp. curl f) vanishes term by term.
                    if zeta == 1.0 {
                        assert!(dot.abs() < 1e-14, "k.a = {dot}");
                    } else {
                        assert!(cr < 1e-14, "k x a = {cr}");
                    }
                }
            }
            // And the evaluated field agrees: a central-difference divergence (or curl) is zero
            // to the truncation error of the difference, (k eps)^2 ~ 4e-9 of |k f|.
            let eps = 1e-5;
            let x0 = [0.31, 0.77, 0.12];
            let at = |dx: usize, s: f64| {
                let mut x = x0;
                x[dx] += s * eps;
                d.acceleration(x, [1.0; 3])
            };
            let dd = |i: usize, j: usize| (at(j, 1.0)[i] - at(j, -1.0)[i]) / (2.0 * eps);
            let scale = 3.0
                * TAU
                * d.acceleration(x0, [1.0; 3])
                    .iter()
                    .map(|f| f.abs())
                    .sum::<f64>();
            if zeta == 1.0 {
                let div = dd(0, 0) + dd(1, 1) + dd(2, 2);
                assert!(div.abs() < 1e-6 * scale, "div f = {div}");
            } else {
                let curl = [
                    dd(2, 1) - dd(1, 2),
                    dd(0, 2) - dd(2, 0),
                    dd(1, 0) - dd(0, 1),
                ];
                for c in curl {
                    assert!(c.abs() < 1e-6 * scale, "curl f = {c}");
                }
            }
        }
    }

    #[test]
    fn ou_autocorrelation_time_matches_the_decay_time() {
        let c = cfg(ForcingSpectrum::Band);
        let mut d = Driving::new(c, [1.0; 3]);
        let lag = (c.decay / c.update).round() as usize; // one decay time in updates
        let steps = 40 * lag;
        let mut series: Vec<Vec<f64>> = Vec::with_capacity(steps);
        for s in 1..=steps {
            d.advance_to(s as f64 * c.update + 1e-12);
            series.push(d.phases().to_vec());
        }
        // Correlation at one decay time, over all 672 phases and 39 decay times of origins:
        // e^-1 for an OU process; sampling error ~ 1/sqrt(672 * 39) relative.
        let (mut num, mut den) = (0.0, 0.0);
        for t in 0..steps - lag {
            for (a, b) in series[t].iter().zip(&series[t + lag]) {
                num += a * b;
                den += a * a;
            }
        }
        let rho = num / den;
        let tau = -(lag as f64 * c.update) / rho.ln();
        assert!(
            (tau / c.decay - 1.0).abs() < 0.1,
            "measured decay time {tau}"
        );
    }

    #[test]
    fn phases_advance_by_the_intervals_crossed() {
        let c = cfg(ForcingSpectrum::Kolmogorov);
        let mut d = Driving::new(c, [1.0; 3]);
        d.advance_to(3.5 * c.update);
        assert_eq!(d.updates(), 3);
        d.advance_to(3.9 * c.update);
        assert_eq!(d.updates(), 3);
        // Two runs with the same seed give the same stream; restoring mid-way continues it.
        let mut e = Driving::restore(c, [1.0; 3], d.save()).unwrap();
        d.advance_to(10.0 * c.update);
        e.advance_to(10.0 * c.update);
        assert_eq!(d.phases(), e.phases());
    }

    #[test]
    fn once_per_step_is_phantoms_rule() {
        let mut c = cfg(ForcingSpectrum::Kolmogorov);
        c.schedule = DrivingSchedule::OncePerStep;
        let u = c.update;
        let mut d = Driving::new(c, [1.0; 3]);
        let start = d.phases().to_vec();
        // t = 0: evaluated with the initial phases; an update is decided (Phantom's tprev = -1).
        d.advance_to(0.0);
        assert_eq!((d.updates(), d.phases()), (0, &start[..]));
        // Steps of 2.2 intervals: one update per step, applied before the next evaluation, not
        // the two or three intervals crossed.
        for (i, t) in [2.2, 4.4, 6.6].iter().enumerate() {
            d.advance_to(t * u);
            assert_eq!(d.updates(), i as u64 + 1, "t = {t} intervals");
        }
        // Steps of 0.3 intervals after the decision at 6.6 (interval start 6): its update is
        // applied at 6.9; the next decision is the first evaluation past 7 intervals (7.2),
        // applied at the one after (7.5); 8.1 decides again.
        let mut seen = Vec::new();
        for t in [6.9, 7.2, 7.5, 7.8, 8.1] {
            d.advance_to(t * u);
            seen.push(d.updates());
        }
        assert_eq!(seen, [4, 4, 5, 5, 5]);
        // A restored clock continues the same sequence.
        let mut e = Driving::restore(c, [1.0; 3], d.save()).unwrap();
        for t in [9.1, 9.3, 10.5, 13.0] {
            d.advance_to(t * u);
            e.advance_to(t * u);
            assert_eq!(d.phases(), e.phases());
        }
        // Per interval, the same calls apply every interval crossed.
        let mut p = Driving::new(cfg(ForcingSpectrum::Kolmogorov), [1.0; 3]);
        p.advance_to(0.0);
        p.advance_to(6.6 * u);
        assert_eq!(p.updates(), 6);
    }
}
