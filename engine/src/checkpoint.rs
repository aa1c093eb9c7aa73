//! Checkpoints: the whole state needed to continue a run bit for bit, as a little-endian binary
//! blob with a magic, a format version and a length check. The engine does no IO; the caller
//! writes the bytes where it likes.

use crate::config::EngineConfig;
use crate::domain::PeriodicBox;
use crate::driving::{Driving, DrivingKind, DrivingState, StepClock};
use crate::error::{EngineError, Result};
use crate::integrator::Simulation;
use crate::particles::Particles;

const MAGIC: &[u8; 8] = b"RYNDSCK\0";
/// 2: adds the driving state after the particle arrays; 3: adds the once-per-step clock.
const FORMAT: u32 = 3;

/// Apply `$m!(field)` to every array a checkpoint carries: everything but the transient
/// predicted values, which each step recomputes before use.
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
        $m!(curlx);
        $m!(curly);
        $m!(curlz);
        $m!(alpha);
        $m!(u);
        $m!(dudt);
    };
}

impl Simulation {
    /// Encode the state. The configuration is not included: the caller owns it (and a cache key
    /// already names it); [`Simulation::resume`] takes it back.
    pub fn checkpoint(&self) -> Vec<u8> {
        let p = &self.particles;
        let n = p.len();
        let mut out = Vec::with_capacity(64 + n * (4 + 8 * 20));
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT.to_le_bytes());
        out.extend_from_slice(&(n as u64).to_le_bytes());
        out.extend_from_slice(&self.step.to_le_bytes());
        for v in [self.time, self.dt, self.dt_initial]
            .iter()
            .chain(self.domain.size.iter())
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for id in &p.id {
            out.extend_from_slice(&id.to_le_bytes());
        }
        macro_rules! put {
            ($f:ident) => {
                for v in &p.$f {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            };
        }
        for_each_saved_field!(put);
        match &self.driving {
            None => out.push(0),
            Some(d) => {
                out.push(1);
                let state = d.save();
                out.extend_from_slice(&(state.phases.len() as u64).to_le_bytes());
                for v in &state.phases {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                out.extend_from_slice(&state.word_pos.to_le_bytes());
                out.extend_from_slice(&state.updates.to_le_bytes());
                // The clock's last decision as interval + 1 (0: none yet), then the pending flag.
                let last = state.clock.last.map_or(0, |k| k + 1);
                out.extend_from_slice(&last.to_le_bytes());
                out.push(u8::from(state.clock.pending));
                out.extend_from_slice(&self.driving_work.to_le_bytes());
                out.extend_from_slice(&self.driving_power.to_le_bytes());
            }
        }
        out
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
        let expected = 8 + 4 + 8 + 8 + 6 * 8 + n * (4 + 8 * 20) + 1;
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
