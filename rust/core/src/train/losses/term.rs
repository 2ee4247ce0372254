//! The terms of the generator's loss as one type: each has a name (the log's key, the CLI's
//! `--weight NAME=VALUE`) and a weight in `LossWeights`, whose lookup matches every term, so a
//! term without a weight does not compile.

use crate::{Error, Result};

/// A term of the generator's loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Term {
    /// Chamfer distance of the deformed source to the target.
    Fit,
    /// Chamfer distance of a shape sampled within the ranges to its mirror image in X.
    Symmetry,
    /// Norm of the source's cotangent Laplacian of the offsets: smooth deformations.
    Laplacian,
    /// 1 - cos between each face's normal on the deformed and the source mesh, area weighted.
    Normal,
    /// The discriminator's verdict on renders of sampled shapes.
    Adversarial,
    /// Smallest eigenvalue of each handle's Gram matrix: handles that move points in a plane.
    Svd,
    /// L1 norms of the handles and of the coefficients.
    Sparsity,
    /// Off-diagonal Gram entries of the handles' absolute values: handles on distinct points.
    Orthogonality,
    /// Absolute covariance of the coefficients over the batch.
    Covariance,
    /// Ours: mean squared correlation of the ratios r of distinct handles.
    Decorrelation,
    /// Ours: cos^2 between two handles' displacement fields on the surface samples.
    Distinctness,
    /// Ours: how far each handle's farther end falls short of moving some point by
    /// `travel_target` of the diagonal.
    Travel,
}

impl Term {
    pub const ALL: [Term; 12] = [
        Term::Fit,
        Term::Symmetry,
        Term::Laplacian,
        Term::Normal,
        Term::Adversarial,
        Term::Svd,
        Term::Sparsity,
        Term::Orthogonality,
        Term::Covariance,
        Term::Decorrelation,
        Term::Distinctness,
        Term::Travel,
    ];

    /// The key of the term in logs, configs and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Term::Fit => "fit",
            Term::Symmetry => "symmetry",
            Term::Laplacian => "laplacian",
            Term::Normal => "normal",
            Term::Adversarial => "adversarial",
            Term::Svd => "svd",
            Term::Sparsity => "sparsity",
            Term::Orthogonality => "orthogonality",
            Term::Covariance => "covariance",
            Term::Decorrelation => "decorrelation",
            Term::Distinctness => "distinctness",
            Term::Travel => "travel",
        }
    }
}

impl std::str::FromStr for Term {
    type Err = Error;

    fn from_str(s: &str) -> Result<Term> {
        Term::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
            Error::InvalidArgument(format!("unknown loss term {s:?} (one of {})", names.join(", ")))
        })
    }
}

/// Weights of the terms of the generator's loss (saved with training configs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossWeights {
    pub fit: f64,
    pub symmetry: f64,
    pub laplacian: f64,
    pub normal: f64,
    pub adversarial: f64,
    pub svd: f64,
    pub sparsity: f64,
    pub orthogonality: f64,
    pub covariance: f64,
    /// Ours, not the authors' (0 by default; configs saved before it read as 0).
    #[serde(default)]
    pub decorrelation: f64,
    /// Ours (0 by default; configs saved before it read as 0).
    #[serde(default)]
    pub distinctness: f64,
    /// Ours (0 by default; configs saved before it read as 0).
    #[serde(default)]
    pub travel: f64,
    /// Not a term's weight: the share of the bounding-box diagonal the travel term asks each
    /// handle's farther end to move some point by.
    #[serde(default = "default_travel_target")]
    pub travel_target: f64,
    /// Not a term's weight: the share of the diagonal past which the travel term costs again
    /// (none by default; left out of saved configs when none, so theirs read as before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_cap: Option<f64>,
}

fn default_travel_target() -> f64 {
    0.1
}

impl Default for LossWeights {
    /// The authors' train.py (the paper says 0.3 for SVD; their code uses 0.4).
    fn default() -> Self {
        LossWeights {
            fit: 1.0,
            symmetry: 1.0,
            laplacian: 3.0,
            normal: 0.1,
            adversarial: 0.006,
            svd: 0.4,
            sparsity: 0.001,
            orthogonality: 0.001,
            covariance: 0.001,
            decorrelation: 0.0,
            distinctness: 0.0,
            travel: 0.0,
            travel_target: default_travel_target(),
            travel_cap: None,
        }
    }
}

impl LossWeights {
    /// The weight of `term`.
    pub fn of(&self, term: Term) -> f64 {
        // through a copy, so that one match maps the terms to their fields
        let mut copy = *self;
        *copy.field_mut(term)
    }

    pub fn set(&mut self, term: Term, weight: f64) {
        *self.field_mut(term) = weight;
    }

    fn field_mut(&mut self, term: Term) -> &mut f64 {
        match term {
            Term::Fit => &mut self.fit,
            Term::Symmetry => &mut self.symmetry,
            Term::Laplacian => &mut self.laplacian,
            Term::Normal => &mut self.normal,
            Term::Adversarial => &mut self.adversarial,
            Term::Svd => &mut self.svd,
            Term::Sparsity => &mut self.sparsity,
            Term::Orthogonality => &mut self.orthogonality,
            Term::Covariance => &mut self.covariance,
            Term::Decorrelation => &mut self.decorrelation,
            Term::Distinctness => &mut self.distinctness,
            Term::Travel => &mut self.travel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_weights_are_the_authors_code() {
        let w = LossWeights::default();
        assert_eq!((w.fit, w.symmetry, w.laplacian, w.normal, w.adversarial), (1.0, 1.0, 3.0, 0.1, 0.006));
        assert_eq!((w.svd, w.sparsity, w.orthogonality, w.covariance), (0.4, 0.001, 0.001, 0.001));
        assert_eq!((w.decorrelation, w.distinctness, w.travel), (0.0, 0.0, 0.0));
    }

    #[test]
    fn every_term_has_its_own_name_and_weight_field() {
        let mut w = LossWeights::default();
        for (i, t) in Term::ALL.into_iter().enumerate() {
            assert_eq!(t.name().parse::<Term>().unwrap(), t);
            w.set(t, i as f64 + 10.0);
        }
        let json = serde_json::to_value(w).unwrap();
        for (i, t) in Term::ALL.into_iter().enumerate() {
            assert_eq!(w.of(t), i as f64 + 10.0);
            assert_eq!(json[t.name()], i as f64 + 10.0, "{} is not the field of its name", t.name());
        }
        assert!("fitting".parse::<Term>().unwrap_err().to_string().contains("fit, symmetry"));
    }
}
