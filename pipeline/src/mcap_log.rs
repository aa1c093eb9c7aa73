//! MCAP time series (docs/design.md MCAP): JSON messages on channels with jsonschema
//! schemas, zstd chunks. A file without its footer reads as empty, so each file is written under
//! a temporary name and renamed after `finish()`: no truncated file is ever left as final.
//!
//! `simulation.mcap` (one per point) is assembled from cache entries: `/diagnostics` from every
//! step the simulation segments logged (log_time = simulated time t x 1e9 ns) and `/spectrum`
//! per analysed snapshot and field. `events.mcap` records what the executor did (wall clock).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

/// Why an MCAP file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The file system refused.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("cannot write {}: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
}

/// One message to write: channel index (from [`McapFile::channel`]), log time in ns, JSON.
pub type Message = (u16, u64, Vec<u8>);

/// An MCAP file being written under a temporary name.
pub struct McapFile {
    writer: mcap::Writer<BufWriter<File>>,
    tmp: PathBuf,
    path: PathBuf,
    sequence: u32,
}

impl McapFile {
    /// Start `path` (written under a temporary name of this process's own until
    /// [`McapFile::finish`]: two runs of one study writing the same file must not rename each
    /// other's half-written file away).
    pub fn create(path: &Path) -> Result<McapFile, McapError> {
        static SEQUENCE: AtomicU32 = AtomicU32::new(0);
        let n = SEQUENCE.fetch_add(1, Ordering::Relaxed);
        let tmp = path.with_extension(format!("mcap.tmp.{}.{n}", std::process::id()));
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| McapError::Io {
                path: dir.to_owned(),
                source,
            })?;
        }
        let file = File::create(&tmp).map_err(|source| McapError::Io {
            path: tmp.clone(),
            source,
        })?;
        let writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .library(concat!("reynolds ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|source| McapError::Mcap {
                path: tmp.clone(),
                source,
            })?;
        Ok(McapFile {
            writer,
            tmp,
            path: path.to_owned(),
            sequence: 0,
        })
    }

    fn mcap_err(&self) -> impl Fn(mcap::McapError) -> McapError + '_ {
        |source| McapError::Mcap {
            path: self.tmp.clone(),
            source,
        }
    }

    /// Add a JSON channel `topic` whose messages follow the JSON schema `schema`.
    pub fn channel(&mut self, topic: &str, name: &str, schema: &str) -> Result<u16, McapError> {
        let id = self
            .writer
            .add_schema(name, "jsonschema", schema.as_bytes())
            .map_err(|source| McapError::Mcap {
                path: self.tmp.clone(),
                source,
            })?;
        let ch = self.writer.add_channel(id, topic, "json", &BTreeMap::new());
        ch.map_err(self.mcap_err())
    }

    /// Write messages, sorted by log time (stable: equal times keep their order).
    pub fn write_all(&mut self, mut messages: Vec<Message>) -> Result<(), McapError> {
        messages.sort_by_key(|m| m.1);
        for (channel_id, log_time, data) in messages {
            let header = MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time,
                publish_time: log_time,
            };
            self.sequence = self.sequence.wrapping_add(1);
            let r = self.writer.write_to_known_channel(&header, &data);
            r.map_err(self.mcap_err())?;
        }
        Ok(())
    }

    /// Write the summary and footer, flush and sync, and rename into place.
    pub fn finish(mut self) -> Result<(), McapError> {
        let r = self.writer.finish();
        r.map_err(self.mcap_err())?;
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| McapError::Io { path, source }
        };
        let buf = self.writer.into_inner();
        let file = buf
            .into_inner()
            .map_err(|e| io(&self.tmp)(e.into_error()))?;
        file.sync_all().map_err(io(&self.tmp))?;
        std::fs::rename(&self.tmp, &self.path).map_err(io(&self.path))
    }
}

/// JSON schema of `/diagnostics` messages.
pub const DIAGNOSTICS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"reynolds.Diagnostics","type":"object","properties":{"t":{"type":"number","description":"simulated time"},"dt":{"type":"number"},"step":{"type":"integer"},"kinetic_energy":{"type":"number"},"internal_energy":{"type":"number"},"mach_rms":{"type":"number"},"alpha_mean":{"type":"number"},"alpha_max":{"type":"number"},"momentum":{"type":"array","items":{"type":"number"},"minItems":3,"maxItems":3},"h_mean":{"type":"number"},"energy_injected":{"type":"number","description":"cumulative work of the driving (0 without driving)"},"energy_dissipated":{"type":"number","description":"total energy at t = 0 plus injected less total energy now"},"shear_amplitude":{"type":"number","description":"shear-wave runs only: the amplitude of v_y = A sin(2 pi x)"},"sound_phase":{"type":"number","description":"sound-wave runs only: the phase of sum m v_x exp(-2 pi i x), in radians"}},"required":["t","dt","step","kinetic_energy","mach_rms","alpha_mean","alpha_max","momentum","h_mean"]}"#;

/// JSON schema of `/spectrum` messages.
pub const SPECTRUM_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"reynolds.Spectrum","type":"object","properties":{"t":{"type":"number"},"field":{"type":"string","enum":["velocity","rho13"]},"k":{"type":"array","items":{"type":"number"}},"E":{"type":"array","items":{"type":"number"}},"modes":{"type":"array","items":{"type":"integer"}}},"required":["t","field","k","E"]}"#;

/// JSON schema of `/events` messages.
pub const EVENTS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"reynolds.TaskEvent","type":"object","properties":{"event":{"type":"string","enum":["started","finished","cached","failed","interrupted"]},"kind":{"type":"string"},"task":{"type":"string"},"key":{"type":"string"},"seconds":{"type":"number"},"error":{"type":"string"}},"required":["event","kind","task","key"]}"#;

/// Log time of simulated time `t`: t read as seconds, in nanoseconds.
pub fn sim_time_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}
