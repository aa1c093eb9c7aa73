//! `particles.bin` (initial conditions) and `snapshot.bin` (a snapshot's particles): an 8-byte
//! magic, the particle count as u64, then nine f64 arrays, all little-endian. Raw arrays rather
//! than a serialisation crate: the files are large, read whole, and must be byte-stable.

use reynolds_cache::{Entry, Writer};
use reynolds_engine::analysis::SphParticles;
use reynolds_engine::{Particles, Simulation};
use std::io::{self, Write};

use super::EntryError;

/// File of an initial-conditions entry.
pub const INITIAL_FILE: &str = "particles.bin";
/// File of a snapshot entry (besides its diagnostics).
pub const SNAPSHOT_FILE: &str = "snapshot.bin";

const IC_MAGIC: &[u8; 8] = b"RYNDIC1\0";
const SNAP_MAGIC: &[u8; 8] = b"RYNDSN1\0";

/// Write initial conditions: positions, velocities, masses, h and u.
pub fn write_initial(w: &mut Writer, p: &Particles) -> Result<(), EntryError> {
    let arrays = [&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.m, &p.h, &p.u];
    Ok(w.write_with(INITIAL_FILE, |f| {
        encode(f, IC_MAGIC, &arrays.map(|a| &a[..]))
    })?)
}

/// Read initial conditions into fresh particles (rho and Omega 1, alpha 0: the caller sets
/// what its engine configuration starts from).
pub fn read_initial(e: &Entry) -> Result<Particles, EntryError> {
    let a = decode(IC_MAGIC, e, INITIAL_FILE)?;
    let mut p = Particles::zeros(a[0].len());
    let fields = [
        &mut p.x, &mut p.y, &mut p.z, &mut p.vx, &mut p.vy, &mut p.vz, &mut p.m, &mut p.h, &mut p.u,
    ];
    for (dst, src) in fields.into_iter().zip(a) {
        *dst = src;
    }
    p.rho.fill(1.0);
    p.omega.fill(1.0);
    Ok(p)
}

/// A snapshot's particles: what the spectra interpolate.
pub struct Snapshot {
    /// x, y, z, vx, vy, vz, m, h, rho.
    pub arrays: Vec<Vec<f64>>,
}

impl Snapshot {
    /// Write the particles of `sim`: positions, velocities, masses, h and density.
    pub fn write(w: &mut Writer, sim: &Simulation) -> Result<(), EntryError> {
        let q = &sim.particles;
        let arrays = [&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz, &q.m, &q.h, &q.rho];
        Ok(w.write_with(SNAPSHOT_FILE, |f| {
            encode(f, SNAP_MAGIC, &arrays.map(|a| &a[..]))
        })?)
    }

    /// Read a snapshot entry's particles.
    pub fn read(e: &Entry) -> Result<Snapshot, EntryError> {
        Ok(Snapshot {
            arrays: decode(SNAP_MAGIC, e, SNAPSHOT_FILE)?,
        })
    }

    /// What the interpolation to a grid reads: positions, masses, h and density.
    pub fn sph(&self) -> SphParticles<'_> {
        let a = &self.arrays;
        SphParticles {
            x: &a[0],
            y: &a[1],
            z: &a[2],
            m: &a[6],
            h: &a[7],
            rho: &a[8],
        }
    }

    /// vx, vy, vz.
    pub fn velocities(&self) -> [&[f64]; 3] {
        let a = &self.arrays;
        [&a[3], &a[4], &a[5]]
    }
}

/// Stream the magic, the count and the arrays into `out` (a file: a simulation's snapshot is
/// never held twice in memory), a block of values at a time.
fn encode(out: &mut impl Write, magic: &[u8; 8], arrays: &[&[f64]]) -> io::Result<()> {
    const BLOCK: usize = 512;
    let n = arrays.first().map_or(0, |a| a.len());
    out.write_all(magic)?;
    out.write_all(&(n as u64).to_le_bytes())?;
    let mut buf = [0u8; 8 * BLOCK];
    for block in arrays.iter().flat_map(|a| a.chunks(BLOCK)) {
        for (to, v) in buf.chunks_exact_mut(8).zip(block) {
            to.copy_from_slice(&v.to_le_bytes());
        }
        out.write_all(&buf[..8 * block.len()])?;
    }
    Ok(())
}

/// The nine arrays of `file` in `e`, checked against `magic` and the length the count implies.
fn decode(magic: &[u8; 8], e: &Entry, file: &'static str) -> Result<Vec<Vec<f64>>, EntryError> {
    const ARRAYS: usize = 9;
    let bytes = e.read(file)?;
    if bytes.len() < 16 || &bytes[..8] != magic {
        return Err(EntryError::malformed(file, e, &"not a file of this format"));
    }
    let mut n8 = [0u8; 8];
    n8.copy_from_slice(&bytes[8..16]);
    let n = u64::from_le_bytes(n8) as usize;
    let expected = n.checked_mul(8 * ARRAYS).and_then(|b| b.checked_add(16));
    if expected != Some(bytes.len()) {
        let why = format!("{} bytes for {n} particles", bytes.len());
        return Err(EntryError::malformed(file, e, &why));
    }
    let mut it = bytes[16..].chunks_exact(8).map(|c| {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        f64::from_le_bytes(b)
    });
    Ok((0..ARRAYS).map(|_| it.by_ref().take(n).collect()).collect())
}
