//! Reynolds numbers two ways (docs/physics.md 3.3 and 8.3):
//!
//! * the estimate of Price 2012, Eq. 3: the artificial viscosity acts like nu = alpha c_s h / 10,
//!   so Re = V L / nu = (10 / alpha) M L / h, with h = eta L / n_x on a lattice;
//! * a measurement from the flow: in a steady state the dissipation rate epsilon equals the
//!   driving power less the change of kinetic energy, and for homogeneous turbulence
//!   epsilon = nu_eff <|curl v|^2>, so nu_eff = epsilon / <|curl v|^2> and Re = V L / nu_eff.
//!
//! The Kolmogorov wavenumber (epsilon / nu^3)^(1/4) from the measured nu_eff can be set against
//! the spectrum's dissipation peak as a check.

use super::{check_finite, check_positive, AnalysisError, Result, Spectrum};
use crate::kernel::KernelKind;

/// eta such that a uniform distribution has `neighbours` inside the support,
/// N = (4 pi / 3) (R eta)^3 (Price 2012 Eq. 5; R = 2 for the cubic spline).
pub fn eta_from_neighbours(kernel: KernelKind, neighbours: f64) -> f64 {
    (3.0 * neighbours / (4.0 * std::f64::consts::PI)).cbrt() / kernel.radius()
}

/// Price 2012 Eq. 3: Re = (10 / alpha) M L / h.
pub fn re_estimate(alpha: f64, mach: f64, side: f64, h: f64) -> f64 {
    10.0 / alpha * mach * side / h
}

/// Eq. 3 on a lattice of `nx` particles per side, h = eta L / nx: Re = (10 / alpha) M nx / eta.
pub fn re_estimate_lattice(nx: f64, mach: f64, alpha: f64, eta: f64) -> f64 {
    re_estimate(alpha, mach, 1.0, eta / nx)
}

/// Price 2012 Eq. 4 as printed, Re = 2.4 nx (M / 0.3) (alpha / 1)^-1 (N_ngb / 64)^-1/3. Its 2.4 is
/// Eq. 3's 10 x 0.3 / eta(64) = 2.418 rounded, so it gives the paper's 154, 307, 614 where Eq. 3
/// gives 154.7, 309.5, 619.0.
pub fn re_price2012_eq4(nx: f64, mach: f64, alpha: f64, neighbours: f64) -> f64 {
    2.4 * nx * (mach / 0.3) / alpha * (neighbours / 64.0).powf(-1.0 / 3.0)
}

/// Dissipation rate per unit mass from an energy budget: the least-squares slope of
/// (injected - kinetic) against time, i.e. `epsilon = <dE_inj/dt> - <dE_kin/dt>`. `kinetic` and
/// `injected` are energies per unit mass at times `t` (injected = cumulative driving work).
pub fn epsilon_from_budget(t: &[f64], kinetic: &[f64], injected: &[f64]) -> Result<f64> {
    let n = t.len();
    check_finite("t", t, n)?;
    check_finite("kinetic", kinetic, n)?;
    check_finite("injected", injected, n)?;
    if n < 2 {
        return Err(AnalysisError::Parameter(
            "an energy budget needs at least two times".into(),
        ));
    }
    let tm = t.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = injected.iter().zip(kinetic).map(|(i, k)| i - k).collect();
    let dm = d.iter().sum::<f64>() / n as f64;
    let stt: f64 = t.iter().map(|&t| (t - tm).powi(2)).sum();
    if stt <= 0.0 {
        return Err(AnalysisError::Parameter(
            "the budget's times are all equal".into(),
        ));
    }
    let std: f64 = t.iter().zip(&d).map(|(&t, &d)| (t - tm) * (d - dm)).sum();
    Ok(std / stt)
}

/// Mean squared vorticity from a velocity spectrum, <|curl v|^2> = 2 sum k^2 E(k) dk (exact for
/// the solenoidal part; use the solenoidal spectrum of a compressible flow).
pub fn enstrophy_from_spectrum(s: &Spectrum) -> f64 {
    2.0 * s.k.iter().zip(&s.e).map(|(k, e)| k * k * e).sum::<f64>() * s.dk()
}

/// Mass-weighted mean squared vorticity of particles, sum m |curl v|^2 / sum m.
pub fn enstrophy_from_particles(
    m: &[f64],
    curlx: &[f64],
    curly: &[f64],
    curlz: &[f64],
) -> Result<f64> {
    let n = m.len();
    check_positive("m", m, n)?;
    check_finite("curlx", curlx, n)?;
    check_finite("curly", curly, n)?;
    check_finite("curlz", curlz, n)?;
    if n == 0 {
        return Err(AnalysisError::Parameter("no particles".into()));
    }
    let [mw, mm] = crate::reduce::sum(n, |i| {
        let w2 = curlx[i] * curlx[i] + curly[i] * curly[i] + curlz[i] * curlz[i];
        [m[i] * w2, m[i]]
    });
    Ok(mw / mm)
}

/// Kolmogorov wavenumber 1/eta_K = (epsilon / nu^3)^(1/4).
pub fn kolmogorov_wavenumber(epsilon: f64, nu: f64) -> f64 {
    (epsilon / nu.powi(3)).powf(0.25)
}

/// The Reynolds number measured from a flow's dissipation rate and enstrophy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredReynolds {
    /// Effective kinematic viscosity epsilon / <|curl v|^2>.
    pub nu_eff: f64,
    /// V L / nu_eff.
    pub re: f64,
    /// Kolmogorov wavenumber (epsilon / nu_eff^3)^(1/4), to compare with the spectrum.
    pub k_kolmogorov: f64,
}

/// Re = V L / nu_eff with nu_eff = epsilon / enstrophy; `v` is the rms velocity (M c_s).
pub fn measured_reynolds(
    epsilon: f64,
    enstrophy: f64,
    v: f64,
    side: f64,
) -> Result<MeasuredReynolds> {
    for (what, x) in [
        ("epsilon", epsilon),
        ("enstrophy", enstrophy),
        ("v", v),
        ("side", side),
    ] {
        if !(x.is_finite() && x > 0.0) {
            return Err(AnalysisError::Parameter(format!(
                "{what} = {x}: a measured Reynolds number needs it finite and positive"
            )));
        }
    }
    let nu_eff = epsilon / enstrophy;
    Ok(MeasuredReynolds {
        nu_eff,
        re: v * side / nu_eff,
        k_kolmogorov: kolmogorov_wavenumber(epsilon, nu_eff),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixty_four_neighbours_is_eta_1_2407() {
        // docs/physics.md 1: N_ngb = 64 => hfact = (3 x 64 / (32 pi))^(1/3) = 1.2407.
        let eta = eta_from_neighbours(KernelKind::Cubic, 64.0);
        assert!((eta - 1.2407).abs() < 5e-5, "{eta}");
        // Round trip through the kernel's own neighbour count.
        assert!((KernelKind::Cubic.neighbours(eta) - 64.0).abs() < 1e-12);
        let q = eta_from_neighbours(KernelKind::Quintic, 113.0);
        assert!((KernelKind::Quintic.neighbours(q) - 113.0).abs() < 1e-12);
    }

    // Price 2012: Re = 154, 307, 614 for nx = 64, 128, 256 (M = 0.3, alpha = 1, 64 neighbours).
    // Eq. 4's rounded 2.4 reproduces them exactly; Eq. 3 is 0.8 % higher (2.418 / 2.4).
    #[test]
    fn paper_reynolds_numbers() {
        let eta = eta_from_neighbours(KernelKind::Cubic, 64.0);
        for (nx, paper) in [(64.0, 154.0), (128.0, 307.0), (256.0, 614.0)] {
            assert_eq!(re_price2012_eq4(nx, 0.3, 1.0, 64.0).round(), paper);
            let eq3 = re_estimate_lattice(nx, 0.3, 1.0, eta);
            assert!((eq3 / paper - 1.0).abs() < 0.01, "{nx}: {eq3}");
            assert!((eq3 - 2.418 * nx).abs() < 1e-3 * nx);
        }
        // The paper's own eta = 1.2: Re = 10 x 0.3 x 64 / 1.2 = 160; alpha = 0.1 is ten times more.
        assert!((re_estimate_lattice(64.0, 0.3, 1.0, 1.2) - 160.0).abs() < 1e-12);
        assert!((re_estimate_lattice(64.0, 0.3, 0.1, 1.2) - 1600.0).abs() < 1e-9);
        assert!((re_estimate(1.0, 0.3, 2.0, 0.01) - 600.0).abs() < 1e-9);
    }

    #[test]
    fn budget_gives_injection_minus_drift() {
        // Driving injects 0.02 per unit time while kinetic energy drifts up at 0.005 with an
        // oscillation symmetric about the window's centre: epsilon = 0.015.
        let t: Vec<f64> = (0..=100).map(|i| 5.0 + 0.1 * f64::from(i)).collect();
        let kin: Vec<f64> = t
            .iter()
            .map(|&t| 0.045 + 0.005 * t + 1e-4 * (2.0 * std::f64::consts::PI * (t - 10.0)).cos())
            .collect();
        let inj: Vec<f64> = t.iter().map(|&t| 0.02 * t).collect();
        let eps = epsilon_from_budget(&t, &kin, &inj).unwrap();
        assert!((eps - 0.015).abs() < 1e-12, "{eps}");
        assert!(epsilon_from_budget(&t[..1], &kin[..1], &inj[..1]).is_err());
    }

    #[test]
    fn measured_reynolds_of_a_decaying_shear_wave() {
        // v_x = A sin(k y) decaying under viscosity nu: E = A^2/4, dE/dt = -2 nu k^2 E, and
        // <|curl v|^2> = A^2 k^2 / 2, so epsilon / enstrophy is nu itself.
        let (a, k, nu) = (0.3, 2.0 * std::f64::consts::PI, 1e-3);
        let enstrophy = a * a * k * k / 2.0;
        let epsilon = 2.0 * nu * k * k * a * a / 4.0;
        let v_rms = a / 2f64.sqrt();
        let m = measured_reynolds(epsilon, enstrophy, v_rms, 1.0).unwrap();
        assert!((m.nu_eff - nu).abs() < 1e-15);
        assert!((m.re - v_rms / nu).abs() < 1e-9);
        assert!((m.k_kolmogorov - (epsilon / nu.powi(3)).powf(0.25)).abs() < 1e-9);
        assert!(measured_reynolds(0.0, enstrophy, v_rms, 1.0).is_err());
    }

    #[test]
    fn particle_enstrophy_is_mass_weighted() {
        let m = [1.0, 3.0];
        let e = enstrophy_from_particles(&m, &[1.0, 0.0], &[0.0, 2.0], &[0.0, 0.0]).unwrap();
        assert!((e - (1.0 + 3.0 * 4.0) / 4.0).abs() < 1e-15);
        assert!(enstrophy_from_particles(&[1.0], &[f64::NAN], &[0.0], &[0.0]).is_err());
    }
}
