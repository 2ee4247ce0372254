//! The rule that decides which handles of a freshly trained model get a slider (the rest are
//! named "unused"), applied to the eval's own measures so that every model is judged the same way:
//!
//! - its direction at the R end holds on at least 5 of 6 real held-out shapes;
//! - it has no twin (|cos| > 0.8 between the two vertex fields) on half the real shapes or more,
//!   unless it is the one of the pair whose direction holds better: on more real shapes, then on
//!   more procedural shapes, then the lower index.
//!
//! Apply it to a model not yet named: a named model's twins are counted among its sliders only.

use super::motion::DirectionAgreement;
use serde::Serialize;

/// The share of shapes (%) from which two handles count as twins, here and in the report.
pub const TWIN_SHARE: f64 = 50.0;

/// One handle's verdict and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SliderVerdict {
    pub handle: usize,
    pub slider: bool,
    pub reason: String,
}

/// Whether a direction agreeing on `agree` of `of` shapes holds on at least 5 of 6.
fn holds(agree: usize, of: usize) -> bool {
    of > 0 && 6 * agree >= 5 * of
}

/// Verdicts for every handle in `real` (the real group's directions), with `procedural` (may be
/// empty) breaking ties and `twin_pairs` the real group's (i, j, % of shapes) pairs.
pub fn verdicts(
    real: &[DirectionAgreement],
    procedural: &[DirectionAgreement],
    twin_pairs: &[(usize, usize, f64)],
) -> Vec<SliderVerdict> {
    let agree = |ds: &[DirectionAgreement], h: usize| ds.iter().find(|d| d.handle == h).map_or(0, |d| d.agree);
    let mut out: Vec<SliderVerdict> = real
        .iter()
        .map(|d| {
            let slider = holds(d.agree, d.of);
            let verdict = if slider { "holds" } else { "does not hold" };
            SliderVerdict {
                handle: d.handle,
                slider,
                reason: format!("{} on {} of {} real shapes: {verdict}", d.direction, d.agree, d.of),
            }
        })
        .collect();
    // strongest twins first, so that a handle dropped for one pair does not also cost another
    let mut pairs: Vec<&(usize, usize, f64)> = twin_pairs.iter().filter(|p| p.2 >= TWIN_SHARE).collect();
    pairs.sort_by(|a, b| b.2.total_cmp(&a.2).then((a.0, a.1).cmp(&(b.0, b.1))));
    let kept = |out: &[SliderVerdict], h: usize| out.iter().any(|v| v.handle == h && v.slider);
    let key = |h: usize| (agree(real, h), agree(procedural, h), std::cmp::Reverse(h));
    let counts = |h: usize| format!("{} real, {} procedural", agree(real, h), agree(procedural, h));
    for &&(i, j, share) in &pairs {
        if !kept(&out, i) || !kept(&out, j) {
            continue;
        }
        let (winner, loser) = if key(i) >= key(j) { (i, j) } else { (j, i) };
        if let Some(v) = out.iter_mut().find(|v| v.handle == loser) {
            v.slider = false;
            v.reason = format!(
                "twin of {winner} on {share:.0} % of the real shapes; {winner} holds on {} shapes, {loser} on {}",
                counts(winner),
                counts(loser)
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(handle: usize, agree: usize, of: usize) -> DirectionAgreement {
        DirectionAgreement { handle, direction: "shifts +z".into(), agree, of }
    }

    #[test]
    fn five_of_six_is_the_bar() {
        let v = verdicts(&[d(0, 12, 14), d(1, 11, 14), d(2, 6, 7), d(3, 5, 7), d(4, 0, 0)], &[], &[]);
        assert_eq!(v.iter().map(|v| v.slider).collect::<Vec<_>>(), [true, false, true, false, false]);
        assert!(v[1].reason.contains("11 of 14") && v[1].reason.contains("does not hold"));
    }

    #[test]
    fn of_two_twins_the_one_that_holds_better_stays() {
        let real = [d(0, 13, 14), d(1, 14, 14), d(2, 14, 14), d(3, 12, 14)];
        let procedural = [d(0, 40, 49), d(1, 41, 49), d(2, 49, 49), d(3, 49, 49)];
        // 0-3: 0 holds on more real shapes; 1-2: tied on real, 2 holds on more procedural ones;
        // a pair under half the shapes drops nothing
        let v = verdicts(&real, &procedural, &[(0, 3, 64.0), (1, 2, 100.0), (0, 1, 49.0)]);
        assert_eq!(v.iter().map(|v| v.slider).collect::<Vec<_>>(), [true, false, true, false]);
        assert!(v[1].reason.starts_with("twin of 2 on 100 %"), "{}", v[1].reason);
        assert!(v[3].reason.starts_with("twin of 0 on 64 %"), "{}", v[3].reason);
    }

    #[test]
    fn a_handle_already_dropped_costs_its_twin_nothing() {
        // 1 fails its direction, so its twin 0 keeps the slider; 2 loses to 3, so its weaker
        // pair with 0 costs 0 nothing
        let real = [d(0, 12, 14), d(1, 3, 14), d(2, 12, 14), d(3, 14, 14)];
        let v = verdicts(&real, &[], &[(0, 1, 90.0), (2, 3, 80.0), (2, 0, 60.0)]);
        assert_eq!(v.iter().map(|v| v.slider).collect::<Vec<_>>(), [true, false, false, true]);
    }

    #[test]
    fn full_ties_keep_the_lower_index() {
        let v = verdicts(&[d(0, 7, 7), d(1, 7, 7)], &[], &[(0, 1, 100.0)]);
        assert_eq!(v.iter().map(|v| v.slider).collect::<Vec<_>>(), [true, false]);
    }
}
