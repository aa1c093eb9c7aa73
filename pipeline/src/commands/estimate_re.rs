//! `reynolds estimate-re`: the Reynolds number an SPH run's artificial viscosity allows, Price 2012
//! Eq. 3, Re = (10 / alpha) M L / h with h = eta L / nx; eta given or from the neighbour number,
//! N = (4/3) pi (R eta)^3 (R = 2 for the cubic spline).

use super::CliError;
use clap::Args;
use reynolds_engine::analysis::{eta_from_neighbours, re_estimate_lattice};
use reynolds_engine::KernelKind;

/// Arguments of `reynolds estimate-re`.
#[derive(Debug, Args)]
pub struct EstimateReArgs {
    /// Particles per side of the box.
    #[arg(long)]
    pub nx: f64,
    /// rms Mach number of the flow.
    #[arg(long)]
    pub mach: f64,
    /// Mean artificial-viscosity alpha.
    #[arg(long)]
    pub alpha: f64,
    /// Smoothing length in units of the particle spacing (default: the kernel's, 1.2 for cubic).
    #[arg(long, conflicts_with = "neighbours")]
    pub eta: Option<f64>,
    /// Neighbour number instead of eta (GADGET's N_ngb; 64 gives eta = 1.2407 for the cubic).
    #[arg(long)]
    pub neighbours: Option<f64>,
    /// Smoothing kernel: its support radius turns a neighbour number into eta.
    #[arg(long, default_value = "cubic")]
    pub kernel: KernelKind,
}

pub fn run(args: &EstimateReArgs) -> Result<(), CliError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(CliError::Input(format!(
                "--{name} {v} must be a positive number"
            )))
        }
    };
    let nx = positive("nx", args.nx)?;
    let mach = positive("mach", args.mach)?;
    let alpha = positive("alpha", args.alpha)?;
    let eta = match (args.eta, args.neighbours) {
        (Some(e), _) => positive("eta", e)?,
        (None, Some(n)) => eta_from_neighbours(args.kernel, positive("neighbours", n)?),
        (None, None) => args.kernel.default_eta(),
    };
    let re = re_estimate_lattice(nx, mach, alpha, eta);
    println!("Re = {}", format_re(re));
    Ok(())
}

/// Four significant figures (at least one decimal): enough to compare with the paper's
/// integers, and stable across platforms.
fn format_re(re: f64) -> String {
    let digits = (3 - re.abs().log10().floor() as i32).max(1) as usize;
    format!("{re:.digits$}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn four_significant_figures() {
        assert_eq!(super::format_re(154.748), "154.7");
        assert_eq!(super::format_re(619.0), "619.0");
        assert_eq!(super::format_re(1547.48), "1547.5");
        assert_eq!(super::format_re(2.4183), "2.418");
    }
}
