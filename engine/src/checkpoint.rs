//! Checkpoints: the whole state needed to continue a run bit for bit, as a little-endian binary
//! blob with a magic, a format version and a length check. The engine does no IO; the caller
//! writes the bytes where it likes.

use crate::config::EngineConfig;
use crate::domain::PeriodicBox;
use crate::driving::{Driving, DrivingKind, DrivingState, StepClock};
use crate::error::{EngineError, Result};
use crate::integrator::Simulation;
use crate::particles::Particles;
use std::io::{self, Write};

const MAGIC: &[u8; 8] = b"RYNDSCK\0";
/// 2: adds the driving state after the particle arrays; 3: adds the once-per-step clock; 4: adds
/// the rate of div v (the h predictor's); 5: drops curl v (each density solve writes it before any
/// use, and only runs that read it hold it).
const FORMAT: u32 = 5;

/// Apply `$m!(field)` to every array a checkpoint carries: everything but the transient
/// predicted values and curl v, which each step recomputes before use.
macro_rules! for_each_saved_field {
    ($m:ident) => {
        $m!(m);
        $m!(x);
        $m!(y);
        $m!(z);
        $m!(vx);
        $m!(vy);
        $m!(vz);
        $m!(ax);
        $m!(ay);
        $m!(az);
        $m!(h);
        $m!(rho);
        $m!(omega);
        $m!(divv);
        $m!(divv_rate);
        $m!(alpha);
        $m!(u);
        $m!(dudt);
    };
}

/// Arrays a checkpoint carries per particle besides the ids, counted from the list above.
const SAVED_FIELDS: usize = {
    let mut n = 0;
    macro_rules! count {
        ($f:ident) => {
            n += 1;
        };
    }
    for_each_saved_field!(count);
    n
};

/// Values converted a block at a time, so that a stream gets few, large writes.
const BLOCK: usize = 512;

/// Write `values` little-endian (values of at most 8 bytes).
fn put<T: Copy, const B: usize>(
    out: &mut impl Write,
    values: &[T],
    bytes: impl Fn(T) -> [u8; B],
) -> io::Result<()> {
    const { assert!(B <= 8) };
    let mut buf = [0u8; 8 * BLOCK];
    for block in values.chunks(BLOCK) {
        for (to, &v) in buf.chunks_exact_mut(B).zip(block) {
            to.copy_from_slice(&bytes(v));
        }
        out.write_all(&buf[..B * block.len()])?;
    }
    Ok(())
}

/// Write `value` `n` times, as [`put`] would write an array of it.
fn put_constant(out: &mut impl Write, value: f64, n: usize) -> io::Result<()> {
    let block = [value; BLOCK];
    for start in (0..n).step_by(BLOCK) {
        put(out, &block[..BLOCK.min(n - start)], f64::to_le_bytes)?;
    }
    Ok(())
}

impl Simulation {
    /// Encode the state. The configuration is not included: the caller owns it (and a cache key
    /// already names it); [`Simulation::resume`] takes it back.
    pub fn checkpoint(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + self.particles.len() * (4 + 8 * SAVED_FIELDS));
        self.write_checkpoint(&mut out)
            .expect("writing into memory does not fail");
        out
    }

    /// Stream the bytes of [`Simulation::checkpoint`] into `out` (a file, say: the state is
    /// then never held twice in memory, ~330 bytes a particle).
    pub fn write_checkpoint(&self, out: &mut impl Write) -> io::Result<()> {
        let p = &self.particles;
        let n = p.len();
        out.write_all(MAGIC)?;
        out.write_all(&FORMAT.to_le_bytes())?;
        out.write_all(&(n as u64).to_le_bytes())?;
        out.write_all(&self.step.to_le_bytes())?;
        let head = [self.time, self.dt, self.dt_initial];
        put(out, &head, f64::to_le_bytes)?;
        put(out, &self.domain.size, f64::to_le_bytes)?;
        put(out, &p.id, u32::to_le_bytes)?;
        let alpha = self.config.viscosity.alpha;
        macro_rules! put_field {
            ($f:ident) => {
                if p.$f.is_empty() {
                    // Only two arrays stand for one number: the constant switch's alpha
                    // (`Particles::alpha`) and an isothermal gas's du/dt, zero.
                    let constant = match stringify!($f) {
                        "alpha" => alpha,
                        "dudt" => 0.0,
                        f => unreachable!("a checkpoint field {f} held empty"),
                    };
                    put_constant(out, constant, n)?;
                } else {
                    put(out, &p.$f, f64::to_le_bytes)?;
                }
            };
        }
        for_each_saved_field!(put_field);
        match &self.driving {
            None => out.write_all(&[0])?,
            Some(d) => {
                out.write_all(&[1])?;
                let state = d.save();
                out.write_all(&(state.phases.len() as u64).to_le_bytes())?;
                put(out, &state.phases, f64::to_le_bytes)?;
                out.write_all(&state.word_pos.to_le_bytes())?;
                out.write_all(&state.updates.to_le_bytes())?;
                // The clock's last decision as interval + 1 (0: none yet), then the pending flag.
                let last = state.clock.last.map_or(0, |k| k + 1);
                out.write_all(&last.to_le_bytes())?;
                out.write_all(&[u8::from(state.clock.pending)])?;
                out.write_all(&self.driving_work.to_le_bytes())?;
                out.write_all(&self.driving_power.to_le_bytes())?;
            }
        }
        Ok(())
    }

    /// Continue a run from [`Simulation::checkpoint`] bytes with its configuration.
    pub fn resume(config: EngineConfig, bytes: &[u8]) -> Result<Simulation> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err(EngineError::Checkpoint("not a reynolds checkpoint".into()));
        }
        let format = u32::from_le_bytes(r.take(4)?.try_into().unwrap_or_default());
        if format != FORMAT {
            return Err(EngineError::Checkpoint(format!(
                "format {format}, this engine reads format {FORMAT}"
            )));
        }
        let n = r.u64()? as usize;
        let expected = 8 + 4 + 8 + 8 + 6 * 8 + n * (4 + 8 * SAVED_FIELDS) + 1;
        if bytes.len() < expected {
            return Err(EngineError::Checkpoint(format!(
                "{} bytes for {n} particles, expected at least {expected} (truncated or corrupt)",
                bytes.len()
            )));
        }
        let step = r.u64()?;
        let time = r.f64()?;
        let dt = r.f64()?;
        let dt_initial = r.f64()?;
        let domain = PeriodicBox {
            size: [r.f64()?, r.f64()?, r.f64()?],
        };
        let mut p = Particles::zeros(n);
        for id in &mut p.id {
            *id = u32::from_le_bytes(r.take(4)?.try_into().unwrap_or_default());
        }
        macro_rules! get {
            ($f:ident) => {
                for v in p.$f.iter_mut() {
                    *v = r.f64()?;
                }
            };
        }
        for_each_saved_field!(get);
        let driving = match r.take(1)?[0] {
            0 => None,
            1 => {
                let k = r.u64()? as usize;
                if k > bytes.len() / 8 {
                    return Err(EngineError::Checkpoint("corrupt driving state".into()));
                }
                let mut phases = Vec::with_capacity(k);
                for _ in 0..k {
                    phases.push(r.f64()?);
                }
                let word_pos = u128::from_le_bytes(r.take(16)?.try_into().unwrap_or_default());
                let updates = r.u64()?;
                let last = r.u64()?;
                let pending = match r.take(1)?[0] {
                    0 => false,
                    1 => true,
                    _ => return Err(EngineError::Checkpoint("corrupt driving clock".into())),
                };
                let clock = StepClock {
                    last: last.checked_sub(1),
                    pending,
                };
                let (work, power) = (r.f64()?, r.f64()?);
                let state = DrivingState {
                    phases,
                    word_pos,
                    updates,
                    clock,
                };
                let d = Driving::restore(config.driving, domain.size, state).ok_or_else(|| {
                    EngineError::Checkpoint(
                        "driving state does not match the configuration's modes".into(),
                    )
                })?;
                Some((d, work, power))
            }
            _ => return Err(EngineError::Checkpoint("corrupt driving flag".into())),
        };
        if r.at != bytes.len() {
            return Err(EngineError::Checkpoint("trailing bytes (corrupt)".into()));
        }
        if driving.is_some() != (config.driving.kind != DrivingKind::Off) {
            return Err(EngineError::Checkpoint(
                "driving on in one of the checkpoint and the configuration only".into(),
            ));
        }
        Simulation::from_parts(config, domain, p, time, step, dt, dt_initial, driving)
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, k: usize) -> Result<&[u8]> {
        let s = self
            .bytes
            .get(self.at..self.at + k)
            .ok_or_else(|| EngineError::Checkpoint("truncated".into()))?;
        self.at += k;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
}
