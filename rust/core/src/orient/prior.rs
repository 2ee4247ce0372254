//! A model's own notion of upright: the descriptors of its training shapes, each in the models'
//! frame; and of shapes of other categories (counter-examples), so that "does this look like a
//! chair" is asked against "or like a table": the category score is the distance to the nearest
//! own shape over the distance to the nearest counter-example, each in its best frame, and a
//! score above the calibrated threshold gets a warning. A model file carries it (`nets::Model`'s
//! `prior`, stored by `nets::io::prior_tensors`); models without one still work, and detection
//! then falls back to heuristics.

use super::descriptor::{self, LENGTH, VERSION};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// How the category threshold was set, kept for `metahandles model` and reports.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Held-out shapes of the model's category, and how many of them the threshold flags.
    pub in_category: usize,
    pub false_alarms: usize,
    /// Held-out shapes of other categories, and how many of them it lets pass.
    pub other: usize,
    pub misses: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorInfo {
    pub descriptor: String,
    /// Category score above which a shape is not taken for the model's category.
    pub threshold: Option<f64>,
    pub calibration: Option<Calibration>,
    /// Where the descriptors came from (dataset folders, shape counts).
    pub source: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ShapePrior {
    pub descriptors: Vec<Vec<f32>>,
    /// Counter-examples: shapes of other categories (may be empty).
    pub others: Vec<Vec<f32>>,
    pub info: PriorInfo,
}

fn nearest(set: &[Vec<f32>], d: &[f32]) -> f64 {
    set.iter().map(|r| descriptor::distance(d, r)).fold(f64::INFINITY, f64::min)
}

fn check(descriptors: &[Vec<f32>]) -> bool {
    descriptors.iter().all(|d| d.len() == LENGTH && d.iter().all(|x| x.is_finite()))
}

impl ShapePrior {
    pub fn new(descriptors: Vec<Vec<f32>>, others: Vec<Vec<f32>>, source: String) -> Result<ShapePrior> {
        if descriptors.is_empty() || !check(&descriptors) || !check(&others) {
            return Err(Error::InvalidArgument(format!(
                "a shape prior needs at least one finite descriptor of length {LENGTH}"
            )));
        }
        let info = PriorInfo { descriptor: VERSION.into(), threshold: None, calibration: None, source };
        Ok(ShapePrior { descriptors, others, info })
    }

    /// A prior read back with its recorded info; the same checks as `new`.
    pub fn with_info(descriptors: Vec<Vec<f32>>, others: Vec<Vec<f32>>, info: PriorInfo) -> Result<ShapePrior> {
        let fresh = ShapePrior::new(descriptors, others, info.source.clone())?;
        Ok(ShapePrior { info, ..fresh })
    }

    /// The distance of a descriptor to the nearest one of the prior.
    pub fn distance(&self, d: &[f32]) -> f64 {
        nearest(&self.descriptors, d)
    }

    /// The distance to the nearest counter-example (infinite without any).
    pub fn other_distance(&self, d: &[f32]) -> f64 {
        nearest(&self.others, d)
    }

    /// Category score from the two best distances: own over other's, or own alone without
    /// counter-examples. Small for the model's category.
    pub fn score(&self, own: f64, other: f64) -> f64 {
        if self.others.is_empty() {
            own
        } else {
            own / other.max(1e-12)
        }
    }
}
