//! What a training run is: batch, points, iterations, the learning-rate and BatchNorm-momentum
//! schedule, loss weights, checkpoint cadence, seed. Saved in every checkpoint as JSON, so a
//! resumed run is the same run.

use super::losses::{LossWeights, Term};
use crate::nets::HandleLayout;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The preset this config started from ("cpu", "paper"), for the record.
    pub preset: String,
    pub batch: usize,
    /// Points per cloud the networks see (p), drawn afresh each iteration from each shape's
    /// cached samples; their weight rows come with them.
    pub points: usize,
    pub iterations: usize,
    /// Iterations per "epoch" of the schedule: the authors halve the learning rate and the
    /// BatchNorm momentum every `decay_every` epochs.
    pub epoch_iterations: usize,
    pub decay_every: usize,
    pub lr: f64,
    pub min_lr: f64,
    pub momentum: f64,
    pub min_momentum: f64,
    pub handles: usize,
    pub control_points: usize,
    /// Scale of the range head's output: the authors' 0.01 needs their ~3e4 iterations for the
    /// ranges to open up; a larger scale lets a short run move shapes visibly.
    #[serde(default = "authors_range_scale")]
    pub range_scale: f64,
    pub weights: LossWeights,
    /// Mirror-symmetric handles and balanced ranges (nets/model/handle_layout.rs); configs saved
    /// before it read as the authors' layout.
    #[serde(default)]
    pub layout: HandleLayout,
    /// Share of the sampled shapes (those the symmetry, smoothness and adversarial terms see)
    /// that put every handle at the same end of its range, all L or all R: the corners an
    /// artist reaches by pushing all sliders together, which uniform samples almost never are.
    /// Configs saved before it read as 0.
    #[serde(default)]
    pub joint_extremes: f64,
    /// Iterations between checkpoints (and the last one always).
    pub checkpoint_every: usize,
    pub seed: u64,
}

fn authors_range_scale() -> f64 {
    crate::nets::model::metahandle_net::RANGE_SCALE
}

impl TrainConfig {
    /// The authors' schedule (train.py, paper): batch 39, p 4096, 2.8e4 iterations, 30 epochs,
    /// halving every 5. An epoch is 20 passes over the training shapes, as their dataset.
    pub fn paper(train_shapes: usize) -> TrainConfig {
        let batch = 39;
        TrainConfig {
            preset: "paper".into(),
            batch,
            points: 4096,
            iterations: 28_000,
            epoch_iterations: (20 * train_shapes / batch).max(1),
            decay_every: 5,
            lr: 1e-4,
            min_lr: 1e-7,
            momentum: 0.1,
            min_momentum: 0.01,
            handles: 15,
            control_points: crate::weights::DEFAULT_CONTROL_POINTS,
            range_scale: authors_range_scale(),
            weights: LossWeights::default(),
            layout: HandleLayout::default(),
            joint_extremes: 0.0,
            checkpoint_every: 500,
            seed: 0,
        }
    }

    /// Sized by measurement to give a good model within 90 minutes on a 2-core CPU (see the
    /// README, "Training"): fewer points and a smaller batch; the schedule keeps the authors'
    /// shape (30 epochs, halving every 5) over the shorter run. It adds our decorrelation term:
    /// without it DeformNet moves all handles as one (mean |r| 0.99 between two handles'
    /// coefficients on held-out chairs), with 0.02 they part (0.32) and the fits get closer.
    /// And what an artist needs of the handles: mirror-symmetric handles and balanced ranges
    /// (the data's control points in mirror pairs: `dataset preprocess --mirror-pairs`),
    /// distinct fields (0.05) and travel to 10 % of the diagonal (0.03). Handles that keep the
    /// floor (`--keep-floor true`) are not the default yet: on a 60-iteration two-chair run they
    /// lowered the fitting error by 3 % where the layout without them lowers it by 64 %.
    pub fn cpu() -> TrainConfig {
        let iterations = 2_400;
        TrainConfig {
            preset: "cpu".into(),
            batch: 8,
            points: 512,
            iterations,
            epoch_iterations: iterations / 30,
            lr: 1e-3,
            range_scale: 0.1,
            weights: LossWeights { decorrelation: 0.02, distinctness: 0.05, travel: 0.03, ..LossWeights::default() },
            layout: HandleLayout::symmetric_balanced(),
            checkpoint_every: 100,
            ..TrainConfig::paper(0)
        }
    }

    pub fn preset(name: &str, train_shapes: usize) -> Result<TrainConfig> {
        match name {
            "cpu" => Ok(TrainConfig::cpu()),
            "paper" => Ok(TrainConfig::paper(train_shapes)),
            other => Err(Error::InvalidArgument(format!("unknown training preset {other:?} (cpu, paper)"))),
        }
    }

    pub fn epoch(&self, iteration: usize) -> usize {
        iteration / self.epoch_iterations.max(1)
    }

    /// lr = max(lr0 0.5^floor(epoch / decay_every), min_lr), as train.py.
    pub fn learning_rate(&self, iteration: usize) -> f64 {
        (self.lr * self.halvings(iteration)).max(self.min_lr)
    }

    /// The BatchNorm momentum on the same schedule, floor min_momentum.
    pub fn bn_momentum(&self, iteration: usize) -> f64 {
        (self.momentum * self.halvings(iteration)).max(self.min_momentum)
    }

    fn halvings(&self, iteration: usize) -> f64 {
        0.5f64.powi((self.epoch(iteration) / self.decay_every.max(1)) as i32)
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str| Err(Error::InvalidArgument(format!("training config: {what}")));
        if self.batch < 2 {
            return bad("the batch needs at least 2 shapes (the covariance loss divides by B - 1)");
        }
        if self.points == 0
            || self.iterations == 0
            || self.epoch_iterations == 0
            || self.handles == 0
            || self.control_points == 0
        {
            return bad("points, iterations, epoch iterations, handles and control points must be positive");
        }
        use crate::limits::{check_count, MAX_BATCH, MAX_CONTROL_POINTS, MAX_HANDLES, MAX_POINTS};
        check_count("the batch", self.batch, MAX_BATCH)?;
        check_count("points", self.points, MAX_POINTS)?;
        check_count("handles", self.handles, MAX_HANDLES)?;
        check_count("control points", self.control_points, MAX_CONTROL_POINTS)?;
        if !(self.range_scale > 0.0 && self.range_scale.is_finite()) {
            return bad("the range scale must be positive");
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad("the learning rate must be positive");
        }
        if !(0.0..=1.0).contains(&self.joint_extremes) {
            return bad("the joint-extremes share must be between 0 and 1");
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every must be positive");
        }
        let w = &self.weights;
        if !(w.travel_target > 0.0 && w.travel_target.is_finite()) {
            return bad("the travel target must be a positive share of the diagonal");
        }
        if w.travel_cap.is_some_and(|cap| !(cap > w.travel_target && cap.is_finite())) {
            return bad("the travel cap must lie above the travel target");
        }
        Ok(())
    }

    /// Whether a checkpoint written under `saved` can be continued under `self`: everything
    /// but the number of iterations (a run may be extended) and the checkpoint cadence.
    pub fn resumable_from(&self, saved: &TrainConfig) -> bool {
        let strip = |c: &TrainConfig| TrainConfig { iterations: 0, checkpoint_every: 0, ..c.clone() };
        strip(self) == strip(saved)
    }
}

/// Changes to a preset: each field, when given, replaces the preset's value (`train`'s options).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TrainOverrides {
    /// Iterations of the run.
    #[cfg_attr(feature = "cli", arg(long))]
    pub iterations: Option<usize>,
    /// Iterations per epoch of the schedule, which halves the learning rate and the BatchNorm
    /// momentum every 5 epochs (cpu: 80, a 30th of its 2400 iterations). A longer run from the
    /// start sets it to stretch the schedule (4800 iterations: 160); extending a finished run
    /// by resuming keeps the epoch it was trained with.
    #[cfg_attr(feature = "cli", arg(long))]
    pub epoch_iterations: Option<usize>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub batch: Option<usize>,
    /// Meta-handles the model learns (15, the authors' count). Fewer is fine for a category
    /// whose artists need only a handful of distinct sliders.
    #[cfg_attr(feature = "cli", arg(long))]
    pub handles: Option<usize>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub points: Option<usize>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub lr: Option<f64>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub checkpoint_every: Option<usize>,
    /// Scale of the range head's output (the authors': 0.01).
    #[cfg_attr(feature = "cli", arg(long))]
    pub range_scale: Option<f64>,
    /// Weight of our decorrelation loss on the ratios r of distinct handles (cpu preset 0.02, paper 0).
    #[cfg_attr(feature = "cli", arg(long))]
    pub decorrelation: Option<f64>,
    #[cfg_attr(feature = "cli", arg(long = "weight", value_name = "TERM=VALUE", value_parser = parse_weight, help = weight_help()))]
    pub weights: Vec<(Term, f64)>,
    /// The share of the bounding-box diagonal the travel term asks each handle to move some
    /// point by (0.1).
    #[cfg_attr(feature = "cli", arg(long))]
    pub travel_target: Option<f64>,
    /// The share of the diagonal past which the travel term costs again, keeping each handle's
    /// farther end between the target and this cap (none).
    #[cfg_attr(feature = "cli", arg(long))]
    pub travel_cap: Option<f64>,
    /// Share of the shapes sampled for the plausibility terms that put every handle at one end
    /// of its range, all L or all R (0).
    #[cfg_attr(feature = "cli", arg(long))]
    pub joint_extremes: Option<f64>,
    /// Mirror-symmetric handles (cpu true, paper false): needs data preprocessed with --mirror-pairs.
    #[cfg_attr(feature = "cli", arg(long))]
    pub mirror_handles: Option<bool>,
    /// Balanced ranges, the shorter end at least half the longer (cpu true, paper false).
    #[cfg_attr(feature = "cli", arg(long))]
    pub balanced_ranges: Option<bool>,
    /// Handles that keep the floor contacts on the floor (false in both presets; the shipped
    /// models were trained without it and had it switched on after, `model --keep-floor`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub keep_floor: Option<bool>,
}

impl TrainConfig {
    /// The preset with `o`'s values where it gives them.
    pub fn apply(&mut self, o: &TrainOverrides) {
        let set = |field: &mut usize, v: Option<usize>| *field = v.unwrap_or(*field);
        set(&mut self.iterations, o.iterations);
        set(&mut self.epoch_iterations, o.epoch_iterations);
        set(&mut self.batch, o.batch);
        set(&mut self.handles, o.handles);
        set(&mut self.points, o.points);
        set(&mut self.checkpoint_every, o.checkpoint_every);
        self.lr = o.lr.unwrap_or(self.lr);
        self.range_scale = o.range_scale.unwrap_or(self.range_scale);
        if let Some(v) = o.decorrelation {
            self.weights.set(Term::Decorrelation, v);
        }
        for &(term, v) in &o.weights {
            self.weights.set(term, v);
        }
        self.weights.travel_target = o.travel_target.unwrap_or(self.weights.travel_target);
        self.weights.travel_cap = o.travel_cap.or(self.weights.travel_cap);
        self.joint_extremes = o.joint_extremes.unwrap_or(self.joint_extremes);
        self.layout.mirror = o.mirror_handles.unwrap_or(self.layout.mirror);
        self.layout.balanced_ranges = o.balanced_ranges.unwrap_or(self.layout.balanced_ranges);
        self.layout.floor = o.keep_floor.unwrap_or(self.layout.floor);
    }
}

/// The help of --weight, listing the terms.
#[cfg(feature = "cli")]
fn weight_help() -> String {
    let names: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
    format!("The weight of any loss term, as TERM=VALUE (repeatable): {}", names.join(", "))
}

/// A `--weight TERM=VALUE` option.
#[cfg(feature = "cli")]
fn parse_weight(s: &str) -> std::result::Result<(Term, f64), String> {
    let (term, value) = s.split_once('=').ok_or_else(|| format!("{s:?} is not TERM=VALUE"))?;
    let term: Term = term.parse().map_err(|e: crate::Error| e.to_string())?;
    let value: f64 = value.parse().map_err(|_| format!("{value:?} is not a number"))?;
    if !(value >= 0.0 && value.is_finite()) {
        return Err(format!("the weight of {} must be a finite number >= 0", term.name()));
    }
    Ok((term, value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_halves_every_five_epochs_with_floors() {
        let c = TrainConfig { epoch_iterations: 10, ..TrainConfig::paper(0) };
        assert_eq!(c.learning_rate(0), 1e-4);
        assert_eq!(c.learning_rate(49), 1e-4);
        assert_eq!(c.learning_rate(50), 5e-5);
        assert_eq!(c.learning_rate(100), 2.5e-5);
        assert_eq!(c.learning_rate(10_000), 1e-7);
        assert_eq!(c.bn_momentum(0), 0.1);
        assert_eq!(c.bn_momentum(50), 0.05);
        assert_eq!(c.bn_momentum(200), 0.01);
    }

    #[test]
    fn extending_a_run_is_a_resume_changing_the_batch_is_not() {
        let c = TrainConfig::cpu();
        assert!(TrainConfig { iterations: 10_000, ..c.clone() }.resumable_from(&c));
        assert!(!TrainConfig { batch: 4, ..c.clone() }.resumable_from(&c));
    }

    #[test]
    fn only_the_cpu_preset_adds_our_terms_and_layout() {
        assert_eq!(TrainConfig::paper(10).weights, LossWeights::default());
        assert_eq!(TrainConfig::paper(10).layout, HandleLayout::default());
        assert_eq!(
            TrainConfig::cpu().weights,
            LossWeights { decorrelation: 0.02, distinctness: 0.05, travel: 0.03, ..LossWeights::default() }
        );
        assert_eq!(TrainConfig::cpu().layout, HandleLayout::symmetric_balanced());
    }

    #[test]
    fn overrides_replace_only_what_they_give() {
        let mut config = TrainConfig::cpu();
        config.apply(&TrainOverrides::default());
        assert_eq!(config, TrainConfig::cpu());
        let o = TrainOverrides {
            iterations: Some(10),
            keep_floor: Some(true),
            travel_cap: Some(0.2),
            weights: vec![(Term::Svd, 0.5)],
            ..TrainOverrides::default()
        };
        config.apply(&o);
        assert_eq!((config.iterations, config.batch), (10, TrainConfig::cpu().batch));
        assert_eq!(config.layout, HandleLayout { floor: true, ..HandleLayout::symmetric_balanced() });
        assert_eq!(config.weights.travel_cap, Some(0.2));
        assert_eq!(config.weights.of(Term::Svd), 0.5);
    }

    #[test]
    fn a_config_saved_before_the_layout_and_field_terms_reads_as_without_them() {
        let mut json: serde_json::Value = serde_json::to_value(TrainConfig::cpu()).unwrap();
        json.as_object_mut().unwrap().remove("layout");
        json.as_object_mut().unwrap().remove("joint_extremes");
        for key in ["distinctness", "travel", "travel_target"] {
            json["weights"].as_object_mut().unwrap().remove(key);
        }
        let back: TrainConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back.layout, HandleLayout::default());
        assert_eq!(back.joint_extremes, 0.0);
        assert_eq!((back.weights.distinctness, back.weights.travel, back.weights.travel_target), (0.0, 0.0, 0.1));
    }

    #[test]
    fn a_config_saved_before_decorrelation_reads_as_without_it() {
        let mut json: serde_json::Value = serde_json::to_value(TrainConfig::paper(10)).unwrap();
        json["weights"].as_object_mut().unwrap().remove("decorrelation");
        let back: TrainConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back.weights.decorrelation, 0.0);
    }

    #[test]
    fn the_joint_extremes_share_is_a_share() {
        let with = |share: f64| TrainConfig { joint_extremes: share, ..TrainConfig::cpu() }.validate();
        for share in [0.0, 0.25, 1.0] {
            assert!(with(share).is_ok(), "{share}");
        }
        for share in [-0.1, 1.5, f64::NAN] {
            let e = with(share).unwrap_err().to_string();
            assert_eq!(e, "invalid argument: training config: the joint-extremes share must be between 0 and 1");
        }
    }

    #[test]
    fn a_travel_cap_lies_above_the_target_and_is_left_out_of_configs_without_one() {
        let with = |cap| {
            let mut c = TrainConfig::cpu();
            c.weights.travel_cap = cap;
            c
        };
        assert!(with(Some(0.15)).validate().is_ok());
        for cap in [0.1, 0.05, f64::NAN, f64::INFINITY] {
            let e = with(Some(cap)).validate().unwrap_err().to_string();
            assert_eq!(e, "invalid argument: training config: the travel cap must lie above the travel target");
        }
        let json = serde_json::to_value(with(None)).unwrap();
        assert!(json["weights"].get("travel_cap").is_none(), "a run without a cap saves the config it always did");
        let capped: TrainConfig = serde_json::from_value(serde_json::to_value(with(Some(0.15))).unwrap()).unwrap();
        assert_eq!(capped.weights.travel_cap, Some(0.15));
        assert!(!capped.resumable_from(&with(None)), "a cap is another run");
    }

    #[test]
    fn config_round_trips_through_json() {
        let c = TrainConfig::cpu();
        let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }
}
