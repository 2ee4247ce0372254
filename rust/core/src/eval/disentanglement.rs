//! Disentanglement against known generative parameters (procedural shapes): over held-out
//! pairs, the correlation between each handle's target-driven coefficient and the change of
//! each parameter from source to target. A handle that "is" one parameter correlates strongly
//! with it; the report keeps, per parameter, the handle that follows it best.

use crate::data::Shape;
use ndarray::Array1;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct ParamMatch {
    pub parameter: String,
    /// Best handle (0-based) and its Pearson correlation (signed) with the parameter's change.
    pub handle: usize,
    pub correlation: f64,
    /// The runner-up's |correlation|: a clear match stands well above it.
    pub second: f64,
    pub pairs: usize,
}

/// `fits`: (source index, target index, coefficients) into `shapes`.
pub fn match_parameters(shapes: &[Shape], fits: &[(usize, usize, Array1<f64>)]) -> Vec<ParamMatch> {
    let Some((_, _, first)) = fits.first() else { return Vec::new() };
    let m = first.len();
    let names: Vec<String> = shapes
        .iter()
        .flat_map(|s| s.params.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut out = Vec::new();
    for name in names {
        let rows: Vec<(f64, &Array1<f64>)> = fits
            .iter()
            .filter_map(|(s, t, a)| Some((shapes[*t].params.get(&name)? - shapes[*s].params.get(&name)?, a)))
            .collect();
        if rows.len() < 3 {
            continue;
        }
        let delta: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let mut scored: Vec<(usize, f64)> = (0..m)
            .filter_map(|j| {
                let a: Vec<f64> = rows.iter().map(|r| r.1[j]).collect();
                pearson(&a, &delta).map(|r| (j, r))
            })
            .collect();
        scored.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
        if let Some(&(handle, correlation)) = scored.first() {
            out.push(ParamMatch {
                parameter: name,
                handle,
                correlation,
                second: scored.get(1).map_or(0.0, |s| s.1.abs()),
                pairs: rows.len(),
            });
        }
    }
    out
}

/// Pearson correlation; None when either side does not vary.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    let denom = (sxx * syy).sqrt();
    (denom > 1e-300).then(|| sxy / denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_known_series() {
        assert!((pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
    }
}
