//! `spectrum.json` (a spectrum entry: one snapshot's shell-averaged power spectrum) and
//! `average.json` (a time-average entry: mean and 1-sigma over snapshots): the engine's own
//! result types, serialised as they are.

use reynolds_cache::{Entry, Writer};
use reynolds_engine::analysis::{AveragedSpectrum, Spectrum};

use super::{read_json, write_json, EntryError};

/// A spectrum entry's file.
pub const SPECTRUM_FILE: &str = "spectrum.json";
/// A time-average entry's file.
pub const AVERAGE_FILE: &str = "average.json";

/// Write a spectrum entry.
pub fn write_spectrum(w: &mut Writer, s: &Spectrum) -> Result<(), EntryError> {
    write_json(w, SPECTRUM_FILE, s)
}

/// Read a spectrum entry.
pub fn read_spectrum(e: &Entry) -> Result<Spectrum, EntryError> {
    read_json(e, SPECTRUM_FILE)
}

/// Write a time-average entry.
pub fn write_average(w: &mut Writer, a: &AveragedSpectrum) -> Result<(), EntryError> {
    write_json(w, AVERAGE_FILE, a)
}

/// Read a time-average entry.
pub fn read_average(e: &Entry) -> Result<AveragedSpectrum, EntryError> {
    read_json(e, AVERAGE_FILE)
}
