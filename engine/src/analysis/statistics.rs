//! Statistics over spectra (docs/physics.md 8.3): time averages with 1-sigma bands,
//! compensated spectra, power-law fits with standard errors, and the dissipation wavenumber.

use super::{AnalysisError, Result, Spectrum};
use serde::{Deserialize, Serialize};

/// Running mean and sample variance of spectra on the same shells (Welford's update, so that N
/// identical spectra give exactly that spectrum and exactly zero spread).
#[derive(Clone, Debug, Default)]
pub struct TimeAverage {
    k: Vec<f64>,
    modes: Vec<u64>,
    count: usize,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

/// A time-averaged spectrum with its 1-sigma band. Serialised as `{"k", "mean", "sigma",
/// "modes", "count"}` in that order: a file format (the pipeline's average.json), so the field
/// names and their order must not change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AveragedSpectrum {
    /// Shell wavenumbers.
    pub k: Vec<f64>,
    /// Mean E(k) over the snapshots.
    pub mean: Vec<f64>,
    /// Sample standard deviation across snapshots (what Price 2012 plots as 1 sigma); zero for a
    /// single snapshot.
    pub sigma: Vec<f64>,
    /// Modes per shell.
    pub modes: Vec<u64>,
    /// Number of snapshots averaged.
    pub count: usize,
}

impl TimeAverage {
    /// An empty average.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add one snapshot's spectrum; it must have the same shells as the first one.
    pub fn add(&mut self, s: &Spectrum) -> Result<()> {
        if self.count == 0 {
            self.k = s.k.clone();
            self.modes = s.modes.clone();
            self.mean = vec![0.0; s.len()];
            self.m2 = vec![0.0; s.len()];
        } else if s.k != self.k {
            return Err(AnalysisError::Parameter(format!(
                "spectrum {} has {} shells up to k = {:?}, the first had {} up to {:?}",
                self.count + 1,
                s.len(),
                s.k.last(),
                self.k.len(),
                self.k.last()
            )));
        }
        self.count += 1;
        let n = self.count as f64;
        for (i, &e) in s.e.iter().enumerate() {
            let d = e - self.mean[i];
            self.mean[i] += d / n;
            self.m2[i] += d * (e - self.mean[i]);
        }
        Ok(())
    }

    /// Snapshots added so far.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Mean and 1-sigma band of what was added.
    pub fn result(&self) -> Result<AveragedSpectrum> {
        if self.count == 0 {
            return Err(AnalysisError::Parameter(
                "no spectra to average".to_string(),
            ));
        }
        let denom = (self.count.max(2) - 1) as f64;
        Ok(AveragedSpectrum {
            k: self.k.clone(),
            mean: self.mean.clone(),
            sigma: self
                .m2
                .iter()
                .map(|&m| (m.max(0.0) / denom).sqrt())
                .collect(),
            modes: self.modes.clone(),
            count: self.count,
        })
    }

    /// Average of a whole series at once.
    pub fn of(spectra: &[Spectrum]) -> Result<AveragedSpectrum> {
        let mut t = Self::new();
        for s in spectra {
            t.add(s)?;
        }
        t.result()
    }
}

/// Compensated spectrum k^p E(k) (p = 5/3 makes a Kolmogorov range flat).
pub fn compensated(k: &[f64], e: &[f64], p: f64) -> Vec<f64> {
    k.iter().zip(e).map(|(&k, &e)| k.powf(p) * e).collect()
}

/// A straight-line fit of log E against log k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLawFit {
    /// Slope d log E / d log k.
    pub slope: f64,
    /// Standard error of the slope.
    pub slope_error: f64,
    /// E(k) ~ amplitude k^slope.
    pub amplitude: f64,
    /// Points used.
    pub points: usize,
}

/// Least-squares fit of log E = a + b log k over shells with kmin <= k <= kmax and E > 0.
///
/// With `sigma` (e.g. the time-average band) each point has weight (E / sigma)^2, the inverse
/// variance of log E, and the slope's error is scaled by the reduced chi-square, so that it
/// reflects the actual scatter; without it, points count equally and the error comes from the
/// residuals. Needs at least three points.
pub fn fit_power_law(
    k: &[f64],
    e: &[f64],
    sigma: Option<&[f64]>,
    kmin: f64,
    kmax: f64,
) -> Result<PowerLawFit> {
    if k.len() != e.len() || sigma.is_some_and(|s| s.len() != k.len()) {
        return Err(AnalysisError::Parameter(
            "k, E and sigma must have the same length".into(),
        ));
    }
    let mut pts = Vec::new();
    for i in 0..k.len() {
        if k[i] >= kmin && k[i] <= kmax && e[i] > 0.0 && e[i].is_finite() {
            let w = match sigma {
                Some(s) if s[i] > 0.0 => (e[i] / s[i]).powi(2),
                _ => 1.0,
            };
            pts.push((k[i].ln(), e[i].ln(), w));
        }
    }
    if pts.len() < 3 {
        return Err(AnalysisError::Parameter(format!(
            "only {} positive points in k = [{kmin}, {kmax}]; a slope and its error need 3",
            pts.len()
        )));
    }
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let xm = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let ym = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - xm).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - xm) * (p.1 - ym)).sum();
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let chi2: f64 = pts
        .iter()
        .map(|p| p.2 * (p.1 - intercept - slope * p.0).powi(2))
        .sum();
    let dof = (pts.len() - 2) as f64;
    Ok(PowerLawFit {
        slope,
        slope_error: (chi2 / dof / sxx).sqrt(),
        amplitude: intercept.exp(),
        points: pts.len(),
    })
}

/// Wavenumber where the dissipation spectrum k^2 E(k) peaks, refined by a parabola through the
/// peak and its neighbours in log k (for a spectrum ~ k^-5/3 exp(-c k / k_d) this scales with the
/// dissipation cutoff). Returns None if the peak lies at either end of the shells.
pub fn dissipation_peak_wavenumber(k: &[f64], e: &[f64]) -> Option<f64> {
    let d: Vec<f64> = k.iter().zip(e).map(|(&k, &e)| k * k * e).collect();
    let (i, _) = d
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if i == 0 || i + 1 >= d.len() || d[i - 1] <= 0.0 || d[i + 1] <= 0.0 {
        return None;
    }
    // Vertex of the parabola through (log k, log D) at i-1, i, i+1.
    let (x0, x1, x2) = (k[i - 1].ln(), k[i].ln(), k[i + 1].ln());
    let (y0, y1, y2) = (d[i - 1].ln(), d[i].ln(), d[i + 1].ln());
    let num = (x1 - x0).powi(2) * (y1 - y2) - (x1 - x2).powi(2) * (y1 - y0);
    let den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0);
    if den == 0.0 {
        return Some(k[i]);
    }
    Some((x1 - 0.5 * num / den).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spectrum(e: Vec<f64>) -> Spectrum {
        let k = (1..=e.len()).map(|s| s as f64).collect();
        Spectrum {
            k,
            modes: vec![1; e.len()],
            e,
        }
    }

    // docs/physics.md 9.10: 191 identical spectra average to themselves with sigma exactly 0.
    #[test]
    fn identical_spectra_have_exactly_zero_sigma() {
        let s = spectrum(vec![0.1, 1.0 / 3.0, 2.0e-7, 0.7]);
        let avg = TimeAverage::of(&vec![s.clone(); 191]).unwrap();
        assert_eq!(avg.mean, s.e);
        assert!(avg.sigma.iter().all(|&x| x == 0.0));
        assert_eq!(avg.count, 191);
    }

    #[test]
    fn mean_and_sample_sigma_of_two_values() {
        let avg = TimeAverage::of(&[spectrum(vec![1.0, 2.0]), spectrum(vec![3.0, 2.0])]).unwrap();
        assert_eq!(avg.mean, vec![2.0, 2.0]);
        // Sample (n - 1) standard deviation of {1, 3} is sqrt(2).
        assert!((avg.sigma[0] - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(avg.sigma[1], 0.0);
    }

    #[test]
    fn mismatched_shells_are_refused() {
        let mut t = TimeAverage::new();
        t.add(&spectrum(vec![1.0, 2.0])).unwrap();
        assert!(t.add(&spectrum(vec![1.0, 2.0, 3.0])).is_err());
        assert!(TimeAverage::new().result().is_err());
    }

    #[test]
    fn compensated_kolmogorov_is_flat() {
        let k: Vec<f64> = (1..20)
            .map(|s| f64::from(s) * std::f64::consts::TAU)
            .collect();
        let e: Vec<f64> = k.iter().map(|k| 3.0 * k.powf(-5.0 / 3.0)).collect();
        for c in compensated(&k, &e, 5.0 / 3.0) {
            assert!((c - 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn fit_recovers_exact_power_law_with_zero_error() {
        let k: Vec<f64> = (1..40).map(f64::from).collect();
        let e: Vec<f64> = k.iter().map(|k| 2.0 * k.powf(-5.0 / 3.0)).collect();
        let f = fit_power_law(&k, &e, None, 4.0, 20.0).unwrap();
        assert_eq!(f.points, 17);
        assert!((f.slope + 5.0 / 3.0).abs() < 1e-12);
        assert!(f.slope_error < 1e-10);
        assert!((f.amplitude - 2.0).abs() < 1e-10);
    }

    // The standard error must match the textbook formula on a hand-checkable case: points
    // (x, y) = (0,0), (1,1), (2,3) in log space give slope 1.5, residuals (1/6, -1/3, 1/6),
    // s^2 = (1/6)/1, Sxx = 2, so se = sqrt(1/12).
    #[test]
    fn slope_error_matches_hand_computation() {
        let k = [1.0, 1f64.exp(), 2f64.exp()];
        let e = [1.0, 1f64.exp(), 3f64.exp()];
        let f = fit_power_law(&k, &e, None, 0.5, 10.0).unwrap();
        assert!((f.slope - 1.5).abs() < 1e-12);
        assert!((f.slope_error - (1.0f64 / 12.0).sqrt()).abs() < 1e-12);
        // Uniform sigma proportional to E gives equal weights: the same answer.
        let sigma: Vec<f64> = e.iter().map(|e| 0.1 * e).collect();
        let g = fit_power_law(&k, &e, Some(&sigma), 0.5, 10.0).unwrap();
        assert!((g.slope_error - f.slope_error).abs() < 1e-12);
        assert!(fit_power_law(&k, &e, None, 2.0, 10.0).is_err());
    }

    #[test]
    fn dissipation_peak_of_exponential_cutoff() {
        // E = k^-5/3 exp(-k/kd): k^2 E peaks where d/dk[(1/3) ln k - k/kd] = 0, k = kd/3.
        let kd = 30.0;
        let k: Vec<f64> = (1..200).map(|s| f64::from(s) * 0.5).collect();
        let e: Vec<f64> = k
            .iter()
            .map(|&k: &f64| k.powf(-5.0 / 3.0) * (-k / kd).exp())
            .collect();
        let kp = dissipation_peak_wavenumber(&k, &e).unwrap();
        // Shells 0.5 apart around k = 10; the log-parabola vertex is good to ~1e-3 relative.
        assert!((kp - kd / 3.0).abs() < 0.01 * kd / 3.0, "{kp}");
        // A monotonic dissipation spectrum has no interior peak.
        let rising: Vec<f64> = k.iter().map(|k| k.powi(-1)).collect();
        assert!(dissipation_peak_wavenumber(&k, &rising).is_none());
    }
}
