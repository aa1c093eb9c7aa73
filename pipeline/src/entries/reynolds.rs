//! `reynolds.json` of a reynolds entry: a point's summary values, what summary.csv and the
//! driving calibration read.

use reynolds_cache::{Entry, Writer};
use serde::{Deserialize, Serialize};

use super::{read_json, write_json, EntryError};

/// The file.
pub const FILE: &str = "reynolds.json";

/// A point's summary values.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReynoldsOut {
    /// Mean rms Mach number over the analysed snapshots.
    pub mach_rms: f64,
    /// Mean alpha over them.
    pub alpha_mean: f64,
    /// Mean h over them.
    pub h_mean: f64,
    /// Price 2012 Eq. 3 from those means.
    pub re_estimate: Option<f64>,
    /// V L / nu_eff, nu_eff = epsilon / <|curl v|^2>: epsilon from the energy budget over the
    /// snapshots, the enstrophy from the mean velocity spectrum.
    pub re_measured: Option<f64>,
    /// Slope of the mean velocity spectrum over the fit range.
    pub slope: Option<f64>,
    /// Its standard error.
    pub slope_error: Option<f64>,
}

impl ReynoldsOut {
    /// Write a reynolds entry.
    pub fn write(&self, w: &mut Writer) -> Result<(), EntryError> {
        write_json(w, FILE, self)
    }

    /// Read a reynolds entry.
    pub fn read(e: &Entry) -> Result<ReynoldsOut, EntryError> {
        read_json(e, FILE)
    }
}
