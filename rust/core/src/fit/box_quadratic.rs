//! The bounded least-squares solve that fit and pull share: the minimum over a box of a convex
//! quadratic, optionally plus a penalty for leaving a softer range inside the box.
//!
//! Minimizes x^T G x + 2 h^T x + sum_j rho_j dist(x_j, [s_lo_j, s_hi_j])^2 with lo_j <= x_j <=
//! hi_j, by cyclic coordinate descent. The penalty is convex and continuously differentiable,
//! and each coordinate's minimum has a closed form (the quadratic's minimum pulled towards the
//! nearest soft bound), so the descent converges to the minimum as it does for the quadratic
//! alone.

/// A penalty rho_j dist(x_j, range_j)^2 for leaving a range (the sliders' plausible ones).
pub struct SoftRanges<'a> {
    pub ranges: &'a [(f64, f64)],
    pub weights: &'a [f64],
}

/// Sweeps at most; each one moves every free coordinate to its exact minimum given the others.
const MAX_SWEEPS: usize = 1000;
/// A sweep whose largest move is below this fraction of the coordinate's box ends the descent.
const TOLERANCE: f64 = 1e-10;

/// argmin over the box `limits` of x^T G x + 2 h^T x (+ the soft-range penalty), G (k x k,
/// row-major) symmetric positive semidefinite, from `start`; coordinates whose entry in `free`
/// is false stay where they start.
pub fn minimize(
    g: &[f64],
    h: &[f64],
    start: &[f64],
    limits: &[(f64, f64)],
    free: &[bool],
    soft: Option<&SoftRanges<'_>>,
) -> Vec<f64> {
    let k = h.len();
    let mut x = start.to_vec();
    // gradient / 2 of the quadratic part: G x + h
    let mut grad: Vec<f64> = (0..k).map(|r| h[r] + (0..k).map(|c| g[r * k + c] * x[c]).sum::<f64>()).collect();
    let scale = (0..k).map(|j| g[j * k + j]).fold(0.0, f64::max);
    for _ in 0..MAX_SWEEPS {
        let mut largest = 0.0f64;
        for j in 0..k {
            let gjj = g[j * k + j];
            if !free[j] || gjj <= 1e-14 * scale {
                continue;
            }
            let quadratic = x[j] - grad[j] / gjj;
            let (lo, hi) = limits[j];
            let new = match soft {
                Some(s) => pulled_into_range(quadratic, gjj, s.ranges[j], s.weights[j]),
                None => quadratic,
            }
            .clamp(lo, hi);
            let delta = new - x[j];
            if delta != 0.0 {
                x[j] = new;
                for (r, gr) in grad.iter_mut().enumerate() {
                    *gr += g[r * k + j] * delta;
                }
                largest = largest.max(delta.abs() / (hi - lo).max(1e-12));
            }
        }
        if largest < TOLERANCE {
            break;
        }
    }
    x
}

/// The minimum of gjj (t - u)^2 + rho dist(t, range)^2: u itself inside the range, otherwise
/// the weighted mean of u and the bound it passed (which lies on the same side of the range).
fn pulled_into_range(u: f64, gjj: f64, (lo, hi): (f64, f64), rho: f64) -> f64 {
    if u > hi {
        (gjj * u + rho * hi) / (gjj + rho)
    } else if u < lo {
        (gjj * u + rho * lo) / (gjj + rho)
    } else {
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // (x0 - 1)^2 + 2 (x1 + 0.5)^2 + x0 x1: G = [[1, .5], [.5, 2]], h = [-1, 2]
    const G: [f64; 4] = [1.0, 0.5, 0.5, 2.0];
    const H: [f64; 2] = [-1.0, 2.0];

    #[test]
    fn matches_the_unconstrained_minimum_inside_and_clamps_outside() {
        let x = minimize(&G, &H, &[0.0, 0.0], &[(-10.0, 10.0); 2], &[true, true], None);
        // G x = -h
        let det = 2.0 - 0.25;
        let exact = [(2.0 * 1.0 - 0.5 * -2.0) / det, (1.0 * -2.0 - 0.5 * 1.0) / det];
        assert!((x[0] - exact[0]).abs() < 1e-8 && (x[1] - exact[1]).abs() < 1e-8, "{x:?} vs {exact:?}");
        let x = minimize(&G, &H, &[0.0, 0.0], &[(-10.0, 1.0), (-0.5, 10.0)], &[true, true], None);
        assert_eq!(x[1], -0.5);
        assert!(x[0] <= 1.0);
        let held = minimize(&G, &H, &[0.3, 0.0], &[(-10.0, 10.0); 2], &[false, true], None);
        assert_eq!(held[0], 0.3);
    }

    #[test]
    fn the_soft_penalty_pulls_towards_the_range_and_vanishes_inside_it() {
        // one coordinate: (x - 2)^2 with a soft range [-1, 1] of weight 3: minimum at
        // (2 + 3 * 1) / (1 + 3) = 1.25, past the range but pulled towards it
        let ranges = [(-1.0, 1.0)];
        let soft = SoftRanges { ranges: &ranges, weights: &[3.0] };
        let x = minimize(&[1.0], &[-2.0], &[0.0], &[(-5.0, 5.0)], &[true], Some(&soft));
        assert!((x[0] - 1.25).abs() < 1e-12, "{x:?}");
        // a minimum inside the soft range is untouched
        let x = minimize(&[1.0], &[-0.5], &[0.0], &[(-5.0, 5.0)], &[true], Some(&soft));
        assert!((x[0] - 0.5).abs() < 1e-12, "{x:?}");
        // coupled coordinates: the result minimizes the penalized objective (no better point
        // nearby), and the hard limits still hold
        let ranges = [(-0.2, 0.2), (-0.2, 0.2)];
        let weights = [0.5, 2.0];
        let soft = SoftRanges { ranges: &ranges, weights: &weights };
        let limits = [(-0.6, 0.6), (-0.6, 0.6)];
        let x = minimize(&G, &H, &[0.0, 0.0], &limits, &[true, true], Some(&soft));
        let f = |x: [f64; 2]| {
            let q = x[0] * (G[0] * x[0] + G[1] * x[1])
                + x[1] * (G[2] * x[0] + G[3] * x[1])
                + 2.0 * (H[0] * x[0] + H[1] * x[1]);
            q + (0..2).map(|j| weights[j] * (x[j].abs() - 0.2).max(0.0).powi(2)).sum::<f64>()
        };
        let best = f([x[0], x[1]]);
        for (dx, dy) in [(1e-4, 0.0), (-1e-4, 0.0), (0.0, 1e-4), (0.0, -1e-4)] {
            let p = [x[0] + dx, x[1] + dy];
            if p.iter().all(|v| (-0.6..=0.6).contains(v)) {
                assert!(f(p) >= best - 1e-15, "{p:?} beats {x:?}");
            }
        }
        assert!(x[0] > 0.2 && x[1] < -0.2, "both pass their soft range: {x:?}");
    }
}
