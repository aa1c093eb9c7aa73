//! `reynolds`: declarative parameter studies of SPH turbulence. A study (YAML) expands into grid
//! points ([`study`]), each point into a DAG of content-keyed tasks ([`graph`]); the executor
//! runs what the cache lacks on the embedded engine ([`executor`], [`tasks`]), and the results
//! are assembled from the cache alone ([`results`]). The binary (`main.rs`) only parses the
//! command line ([`cli`]) and maps errors to exit codes.
//!
//! Data flows one way: study -> graph -> plan/executor -> tasks -> cache entries ([`entries`])
//! -> results. docs/design.md has the contracts; ARCHITECTURE.md the map.

pub mod calibration;
pub mod cli;
pub mod commands;
pub mod cost;
pub mod cpu;
pub mod entries;
pub mod estimate;
pub mod executor;
pub mod graph;
pub mod initial;
pub mod interrupt;
pub mod mcap_log;
pub mod particle_file;
pub mod plan;
pub mod progress;
pub mod results;
pub mod shear_wave;
pub mod slurm;
pub mod sod_tube;
pub mod sound_wave;
pub mod study;
pub mod tasks;
