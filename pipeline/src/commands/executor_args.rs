//! `reynolds run`'s choice of executor and the Slurm executor's options, and the one call that
//! runs a graph on whichever was chosen.

use std::path::Path;
use std::time::Duration;

use clap::Args;
use reynolds_cache::Store;

use super::session::Prepared;
use super::CliError;
use crate::calibration;
use crate::executor::{self, Options, Outcome};
use crate::slurm::{self, cluster::Slurm, SlurmOptions};

/// Where tasks run, and how on a cluster.
#[derive(Debug, Args)]
pub struct ExecutorArgs {
    /// Where tasks run: local (this machine) or slurm (as batch jobs; the cache must be on a file
    /// system the compute nodes share).
    #[arg(long, default_value = "local", value_parser = ["local", "slurm"])]
    pub executor: String,
    /// Slurm partition of every job.
    #[arg(long, value_name = "NAME")]
    pub partition: Option<String>,
    /// Slurm account of every job.
    #[arg(long, value_name = "NAME")]
    pub account: Option<String>,
    /// Slurm time limit: `TIME` for every task, `KIND=TIME` for one kind (e.g.
    /// `simulate=4:00:00`); repeatable.
    #[arg(long, value_name = "[KIND=]TIME")]
    pub time_limit: Vec<String>,
    /// A further sbatch argument (e.g. `--sbatch-arg=--qos=long`); repeatable.
    #[arg(long, value_name = "ARG", allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// Submit a task again this many times when its job vanished without its cache entry
    /// (killed, a node lost); a task that failed with an error is not retried.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub retries: u32,
    /// Cores of each simulation job [default: a whole node, `--exclusive`].
    #[arg(long, value_name = "N")]
    pub cpus_per_simulation: Option<usize>,
    /// Seconds between queue queries at the least; while nothing changes they back off to a
    /// quarter of the time waited, at most a minute.
    #[arg(long, value_name = "SECONDS", default_value_t = slurm::POLL_MIN.as_secs_f64())]
    pub poll_interval: f64,
}

/// The executor a run uses.
#[derive(Debug)]
pub enum Backend {
    /// Worker threads in this process.
    Local,
    /// Batch jobs on a Slurm cluster.
    Slurm(Box<SlurmOptions>),
}

impl ExecutorArgs {
    /// The backend these arguments choose for the study at `study` (bad values: exit 2).
    pub fn backend(&self, study: &Path) -> Result<Backend, CliError> {
        if self.executor == "local" {
            let slurm_only = [
                ("--partition", self.partition.is_some()),
                ("--account", self.account.is_some()),
                ("--time-limit", !self.time_limit.is_empty()),
                ("--sbatch-arg", !self.sbatch_arg.is_empty()),
                ("--retries", self.retries != 0),
                ("--cpus-per-simulation", self.cpus_per_simulation.is_some()),
            ];
            if let Some((flag, _)) = slurm_only.iter().find(|(_, given)| *given) {
                return Err(CliError::Input(format!(
                    "{flag} is an option of the Slurm executor: add --executor slurm"
                )));
            }
            return Ok(Backend::Local);
        }
        let (time_limit, time_limits) = slurm::time_limits(&self.time_limit)
            .map_err(|e| CliError::Input(format!("--time-limit: {e}")))?;
        if self.cpus_per_simulation == Some(0) {
            return Err(CliError::Input(
                "--cpus-per-simulation must be at least 1".into(),
            ));
        }
        if !(self.poll_interval.is_finite() && (0.1..=600.0).contains(&self.poll_interval)) {
            return Err(CliError::Input(format!(
                "--poll-interval {}: between 0.1 and 600 seconds",
                self.poll_interval
            )));
        }
        let exe = std::env::current_exe()
            .map_err(|e| CliError::Failed(format!("the path of the reynolds binary: {e}")))?;
        Ok(Backend::Slurm(Box::new(SlurmOptions {
            partition: self.partition.clone(),
            account: self.account.clone(),
            time_limit,
            time_limits,
            sbatch_args: self.sbatch_arg.clone(),
            retries: self.retries,
            cpus_per_simulation: self.cpus_per_simulation,
            poll: Duration::from_secs_f64(self.poll_interval),
            run_id: slurm::run_id(study),
            exe,
        })))
    }
}

impl Backend {
    /// Run what the prepared graph still needs.
    pub fn execute(
        &self,
        prepared: &Prepared,
        store: &Store,
        opts: &Options,
    ) -> Result<Outcome, CliError> {
        match self {
            Backend::Local => Ok(executor::run(&prepared.graph, store, opts)?),
            Backend::Slurm(slurm) => {
                let points = calibration::points(&prepared.calibrated);
                slurm::head::run(&Slurm, &prepared.graph, &points, store, opts, slurm)
                    .map_err(|e| CliError::Failed(e.to_string()))
            }
        }
    }
}
