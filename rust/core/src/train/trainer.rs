//! The training loop, in the authors' order (train.py): the generator's forward pass, a random
//! sample within the predicted ranges, renders of real and fake shapes, one discriminator step,
//! then the generator's loss (with the updated discriminator) and its step.
//!
//! Every iteration draws its randomness from its own ChaCha stream (seed, iteration), so a run
//! resumed from a checkpoint continues exactly as if it had not stopped.
//!
//! The real shapes' renders need nothing from the generator, so they run beside its forward
//! pass, on the cores its serial stretches leave idle. Their views are drawn before, in the
//! stream's order as the loop above uses it (sample ratios, fake views, real views), so the
//! overlap changes no bit.

use super::batch::{Batch, TrainShape};
use super::checkpoint::{self, TrainState};
use super::config::TrainConfig;
use super::log::{self, IterationLog, TrainLog};
use super::losses::{self, LossWeights, Term};
use super::optimizer::{Adam, AdamConfig};
use crate::data::Shape;
use crate::nets::model::discriminator::discriminator_images;
use crate::nets::model::discriminator::Discriminator;
use crate::nets::model::handle_layout::MIRROR_TOLERANCE;
use crate::nets::model::metahandle_net::combine;
use crate::nets::{GeneratorOutput, Mode, Model, ModelMetadata};
use crate::render::{Camera, SoftRasterizer};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The generator's loss terms, unweighted.
type Terms = Vec<(Term, Tensor)>;

/// Files of a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.safetensors";
pub const LOG_FILE: &str = "log.jsonl";
pub const MODEL_FILE: &str = "model.safetensors";
pub const PLOT_FILE: &str = "losses.png";

/// The discriminator's seed is derived from the run's, apart from the generator's.
const DISCRIMINATOR_SEED: u64 = 0x0D15_C0DE;

pub struct Trainer {
    pub config: TrainConfig,
    pub model: Model,
    discriminator: Discriminator,
    g_adam: Adam,
    d_adam: Adam,
    shapes: Vec<TrainShape>,
    rasterizer: SoftRasterizer,
    /// Iterations done.
    pub iteration: usize,
    dir: PathBuf,
    log: TrainLog,
    device: Device,
}

impl Trainer {
    /// A run in `dir`: continued from its checkpoint when there is one (the config must match
    /// but for the iteration count), else started fresh.
    pub fn open(config: TrainConfig, shapes: &[Shape], metadata: ModelMetadata, dir: &Path) -> Result<Trainer> {
        config.validate()?;
        // The encoder's 1024-channel layer alone holds batch x points x 1024 floats for each of
        // the source, target and real shapes: a floor under the run's memory.
        let floor = (config.batch as u64) * (config.points as u64) * 1024 * 4 * 3;
        crate::limits::check_free_memory(
            &format!("training with batch {} and {} points", config.batch, config.points),
            floor,
            "use a smaller batch or fewer points",
        )?;
        if shapes.len() < 2 {
            return Err(Error::InvalidArgument(format!(
                "training needs at least 2 shapes, the data has {}",
                shapes.len()
            )));
        }
        if config.layout.mirror {
            check_mirror_pairs(shapes)?;
        }
        let device = Device::Cpu;
        let shapes = shapes.iter().map(|s| TrainShape::new(s, &device)).collect::<Result<Vec<_>>>()?;
        for s in &shapes {
            if s.control_count() != config.control_points {
                return Err(Error::InvalidArgument(format!(
                    "shape {} has {} control points; the run uses {} (preprocess the data with that count)",
                    s.name,
                    s.control_count(),
                    config.control_points
                )));
            }
            if s.sample_count() < config.points {
                return Err(Error::InvalidArgument(format!(
                    "shape {} has {} cached surface samples; the run draws {} per iteration",
                    s.name,
                    s.sample_count(),
                    config.points
                )));
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let gconfig = crate::nets::GeneratorConfig { control_points: config.control_points, handles: config.handles };
        let mut metadata = ModelMetadata { points: config.points, range_scale: config.range_scale, ..metadata };
        metadata.set_layout(config.layout);
        let model = Model::init(gconfig, config.seed, metadata)?;
        let discriminator = Discriminator::new(config.seed ^ DISCRIMINATOR_SEED, &device)?;
        let g_adam =
            Adam::new(model.generator.store.parameters(), AdamConfig { lr: config.lr, ..AdamConfig::generator() })?;
        let d_adam =
            Adam::new(discriminator.store.parameters(), AdamConfig { lr: config.lr, ..AdamConfig::discriminator() })?;
        let mut trainer = Trainer {
            log: TrainLog { path: dir.join(LOG_FILE) },
            config,
            model,
            discriminator,
            g_adam,
            d_adam,
            shapes,
            rasterizer: SoftRasterizer::default(),
            iteration: 0,
            dir: dir.to_path_buf(),
            device,
        };
        let ckpt = dir.join(CHECKPOINT_FILE);
        if ckpt.exists() {
            let saved = checkpoint::read_config(&ckpt)?;
            if !trainer.config.resumable_from(&saved) {
                return Err(Error::InvalidArgument(format!(
                    "{} holds a run with another config; use another folder, or the same settings to resume \
                     (only --iterations may change)",
                    ckpt.display()
                )));
            }
            let device = trainer.device.clone();
            let mut state = trainer.state();
            trainer.iteration = checkpoint::load(&ckpt, &mut state, &device)?;
        }
        trainer.log = TrainLog::open(&dir.join(LOG_FILE), trainer.iteration)?;
        Ok(trainer)
    }

    fn state(&mut self) -> TrainState<'_> {
        TrainState {
            generator: &self.model.generator.store,
            discriminator: &self.discriminator.store,
            g_adam: &mut self.g_adam,
            d_adam: &mut self.d_adam,
        }
    }

    pub fn done(&self) -> bool {
        self.iteration >= self.config.iterations
    }

    /// Runs to the configured iteration count, checkpointing on the way; `progress` sees each
    /// iteration's record.
    pub fn run(&mut self, progress: &mut dyn FnMut(&IterationLog)) -> Result<()> {
        while !self.done() {
            let record = self.step()?;
            self.log.append(&record)?;
            progress(&record);
            if self.iteration.is_multiple_of(self.config.checkpoint_every) || self.done() {
                self.checkpoint()?;
            }
        }
        Ok(())
    }

    /// Saves the checkpoint and the generator as a model file, and redraws the loss plot.
    pub fn checkpoint(&mut self) -> Result<()> {
        let (dir, iteration, config) = (self.dir.clone(), self.iteration, self.config.clone());
        checkpoint::save(&dir.join(CHECKPOINT_FILE), &self.state(), iteration, &config)?;
        let mut extra = self.model.metadata.extra.clone();
        extra.insert("training_iterations".into(), iteration.to_string());
        extra.insert(
            "training_config".into(),
            serde_json::to_string(&config).map_err(|e| Error::Network(e.to_string()))?,
        );
        self.model.metadata.extra = extra;
        self.model.save(&dir.join(MODEL_FILE))?;
        let records = log::read(&dir.join(LOG_FILE))?;
        crate::render::plot_losses(&dir.join(PLOT_FILE), &log::series(&records))
    }

    /// One iteration; returns its record (not yet logged).
    pub fn step(&mut self) -> Result<IterationLog> {
        let start = Instant::now();
        let c = self.config.clone();
        let it = self.iteration;
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        rng.set_stream(it as u64);
        let (lr, momentum) = (c.learning_rate(it), c.bn_momentum(it));
        self.g_adam.set_learning_rate(lr);
        self.d_adam.set_learning_rate(lr);
        self.model.generator.set_momentum(momentum);
        self.discriminator.set_momentum(momentum);

        let mut stages = Stages::start();
        let batch = Batch::draw(&self.shapes, c.batch, c.points, &mut rng, &self.device)?;
        let rho = sample_ratios(c.batch, c.handles, c.joint_extremes, &mut rng);
        let views = (c.weights.of(Term::Adversarial) > 0.0).then(|| Views::draw(c.batch, &mut rng));
        let g = &self.model.generator;
        let (generator, reals) = rayon::join(
            || -> Result<_> {
                let out =
                    g.forward(&batch.points, &batch.target_points, &batch.controls, &batch.point_weights, Mode::Train)?;
                let mut logged: BTreeMap<String, f64> = BTreeMap::new();
                let (terms, deformed) = self.generator_terms(&batch, &out, rho, &mut logged)?;
                Ok((terms, deformed, logged))
            },
            || views.as_ref().map(|v| self.render_reals(&batch, &v.real)).transpose(),
        );
        let ((mut terms, deformed, mut logged), reals) = (generator?, reals?);
        stages.lap("forward");
        if let (Some(views), Some(real)) = (&views, reals) {
            let adversarial =
                self.discriminator_step(&batch, &deformed, &views.fake, real, &mut rng, &mut logged, &mut stages)?;
            terms.push((Term::Adversarial, adversarial));
            stages.lap("discriminator");
        }
        let total = weighted_total(&terms, &c.weights, &mut logged)?;
        let total_value = scalar(&total)?;
        if !total_value.is_finite() {
            return Err(Error::Network(format!(
                "the loss became {total_value} at iteration {}; the terms were {logged:?} (try a lower learning rate)",
                it + 1
            )));
        }
        logged.insert(log::TOTAL.into(), total_value);
        let grads = total.backward()?;
        stages.lap("backward");
        self.g_adam.step(&grads)?;
        stages.lap("adam");
        self.iteration += 1;
        Ok(IterationLog {
            iteration: self.iteration,
            epoch: c.epoch(it),
            lr,
            bn_momentum: momentum,
            seconds: start.elapsed().as_secs_f64(),
            losses: logged,
            stages: stages.seconds,
        })
    }

    /// Every term of the generator's loss but the adversarial one, and the sources' meshes
    /// deformed to a shape sampled within the predicted ranges (what the discriminator sees).
    fn generator_terms(
        &self,
        batch: &Batch,
        out: &GeneratorOutput,
        rho: Vec<f32>,
        logged: &mut BTreeMap<String, f64>,
    ) -> Result<(Terms, Vec<Tensor>)> {
        let mut terms = vec![(Term::Fit, losses::fitting(&out.deformed_points, &batch.target_points)?)];

        // a random shape within the predicted ranges: a = rho L + (1 - rho) R
        let (b, m) = (self.config.batch, self.config.handles);
        let rho = Tensor::from_vec(rho, (b, m), &self.device)?;
        let lo = out.meta.ranges.narrow(2, 0, 1)?.squeeze(2)?;
        let hi = out.meta.ranges.narrow(2, 1, 1)?.squeeze(2)?;
        let sampled_coefficients = ((&rho * &lo)? + ((1.0 - &rho)? * &hi)?)?;
        let sampled_controls = (&batch.controls + combine(&sampled_coefficients, &out.meta.handles)?)?;
        let sampled_points = batch.point_weights.matmul(&sampled_controls)?;
        terms.push((Term::Symmetry, losses::symmetry(&sampled_points)?));

        let sources: Vec<&TrainShape> = batch.sources.iter().map(|&i| &self.shapes[i]).collect();
        let deformed: Vec<Tensor> = sources
            .iter()
            .enumerate()
            .map(|(j, s)| Ok(s.mesh_weights.matmul(&sampled_controls.get(j)?)?))
            .collect::<Result<_>>()?;
        let mesh_terms: Vec<_> = sources.iter().map(|s| &s.terms).collect();
        terms.push((Term::Laplacian, losses::laplacian(&deformed, &mesh_terms)?));
        terms.push((Term::Normal, losses::normal(&deformed, &mesh_terms)?));
        terms.push((Term::Sparsity, losses::sparsity(&out.meta.handles, &out.coefficients)?));
        terms.push((Term::Covariance, losses::covariance(&out.coefficients)?));
        terms.push((Term::Decorrelation, losses::decorrelation(&out.ratios)?));
        terms.push((Term::Orthogonality, losses::orthogonality(&out.meta.handles)?));
        terms.push((Term::Svd, losses::svd(&out.meta.handles)?));
        terms.push((Term::Distinctness, losses::distinctness(&out.meta.handles, &batch.point_weights)?));
        let w = &self.config.weights;
        let (handles, ranges) = (&out.meta.handles, &out.meta.ranges);
        let travel =
            losses::travel(handles, ranges, &batch.point_weights, &batch.points, w.travel_target, w.travel_cap)?;
        terms.push((Term::Travel, travel));

        // how far the predicted ranges let shapes move: they start near 0 and must grow
        logged.insert("range_width".into(), scalar(&(&hi - &lo)?.mean_all()?)?);
        Ok((terms, deformed))
    }

    /// Renders the deformed sources, takes one discriminator step on them and the real shapes'
    /// renders (detached), and returns the adversarial term: the updated discriminator's verdict
    /// on the fakes, which the generator wants to be "real".
    #[allow(clippy::too_many_arguments)] // the iteration's pieces, each used once
    fn discriminator_step(
        &mut self,
        batch: &Batch,
        deformed: &[Tensor],
        fake_views: &[Camera],
        real: Tensor,
        rng: &mut ChaCha8Rng,
        logged: &mut BTreeMap<String, f64>,
        stages: &mut Stages,
    ) -> Result<Tensor> {
        let b = self.config.batch;
        let sources: Vec<&TrainShape> = batch.sources.iter().map(|&i| &self.shapes[i]).collect();
        let fake = self.render(deformed, &sources, fake_views)?;
        stages.lap("render");
        // discriminator step on detached renders, soft labels U[0.9, 1] and U[0, 0.1]
        let real_labels: Vec<f32> = (0..b).map(|_| 0.9 + 0.1 * rng.random::<f32>()).collect();
        let fake_labels: Vec<f32> = (0..b).map(|_| 0.1 * rng.random::<f32>()).collect();
        let real_logits = self.discriminator.logits(&real.detach(), Mode::Train)?;
        let fake_logits = self.discriminator.logits(&fake.detach(), Mode::Train)?;
        let d_real = losses::bce_with_logits(&real_logits, &Tensor::from_vec(real_labels, (b, 1), &self.device)?)?;
        let d_fake = losses::bce_with_logits(&fake_logits, &Tensor::from_vec(fake_labels, (b, 1), &self.device)?)?;
        let d_total = (&d_real + &d_fake)?;
        self.d_adam.step(&d_total.backward()?)?;
        let accuracy = accuracy(&real_logits, &fake_logits)?;
        logged.insert("d_loss".into(), scalar(&d_total)? / 2.0);
        logged.insert("d_real".into(), scalar(&d_real)?);
        logged.insert("d_fake".into(), scalar(&d_fake)?);
        logged.insert("d_accuracy".into(), accuracy);
        // the generator is judged by the updated discriminator
        let logits = self.discriminator.judge(&fake)?;
        losses::bce_with_logits(&logits, &Tensor::ones((b, 1), candle_core::DType::F32, &self.device)?)
    }

    /// The batch's real shapes, rendered from `views`.
    fn render_reals(&self, batch: &Batch, views: &[Camera]) -> Result<Tensor> {
        let reals: Vec<&TrainShape> = batch.reals.iter().map(|&i| &self.shapes[i]).collect();
        let vertices: Vec<Tensor> = reals.iter().map(|s| s.vertices.clone()).collect();
        self.render(&vertices, &reals, views)
    }

    /// Soft silhouettes from the given views, as the discriminator takes them.
    fn render(&self, vertices: &[Tensor], shapes: &[&TrainShape], views: &[Camera]) -> Result<Tensor> {
        let images = vertices
            .iter()
            .zip(shapes)
            .zip(views)
            .map(|((v, s), camera)| self.rasterizer.silhouette(v, &s.faces, camera))
            .collect::<Result<Vec<_>>>()?;
        discriminator_images(&images)
    }
}

/// The random views of one iteration's renders: the deformed sources', then the real shapes'.
struct Views {
    fake: Vec<Camera>,
    real: Vec<Camera>,
}

impl Views {
    fn draw(b: usize, rng: &mut ChaCha8Rng) -> Views {
        let fake = (0..b).map(|_| Camera::random(rng)).collect();
        Views { fake, real: (0..b).map(|_| Camera::random(rng)).collect() }
    }
}

/// Sum of the weighted terms (those of weight 0 left out); every term's value is logged. The
/// terms are summed in the order of their names, as every run so far: float addition is not
/// associative, and a resumed or repeated run must give the same bits.
fn weighted_total(
    terms: &[(Term, Tensor)],
    weights: &LossWeights,
    logged: &mut BTreeMap<String, f64>,
) -> Result<Tensor> {
    let mut by_name: Vec<&(Term, Tensor)> = terms.iter().collect();
    by_name.sort_by_key(|(term, _)| term.name());
    let mut total: Option<Tensor> = None;
    for (term, t) in by_name {
        logged.insert(term.name().to_string(), scalar(t)?);
        let wt = weights.of(*term);
        if wt != 0.0 {
            let weighted = (t * wt)?;
            total = Some(match total {
                None => weighted,
                Some(acc) => (acc + weighted)?,
            });
        }
    }
    total.ok_or_else(|| Error::InvalidArgument("every loss weight is 0".into()))
}

/// Where each handle of each sampled shape sits in its range, rho (b x m, rows by shape): uniform
/// in [0, 1], except that a share `joint_extremes` of the shapes has every handle at one end,
/// all 1 (all L) or all 0 (all R). With a share of 0 the draws are exactly the uniform ones,
/// so runs from before the option continue bit for bit.
fn sample_ratios(b: usize, m: usize, joint_extremes: f64, rng: &mut ChaCha8Rng) -> Vec<f32> {
    if joint_extremes <= 0.0 {
        return (0..b * m).map(|_| rng.random::<f32>()).collect();
    }
    let mut rho = Vec::with_capacity(b * m);
    for _ in 0..b {
        let corner = rng.random::<f64>() < joint_extremes;
        let end = if rng.random::<bool>() { 1.0 } else { 0.0 };
        rho.extend((0..m).map(|_| if corner { end } else { rng.random::<f32>() }));
    }
    rho
}

/// Seconds per stage of an iteration, each stage timed from the end of the one before.
struct Stages {
    seconds: BTreeMap<String, f64>,
    clock: Instant,
}

impl Stages {
    fn start() -> Stages {
        Stages { seconds: BTreeMap::new(), clock: Instant::now() }
    }

    fn lap(&mut self, name: &str) {
        self.seconds.insert(name.to_string(), self.clock.elapsed().as_secs_f64());
        self.clock = Instant::now();
    }
}

/// Mirror-symmetric handles are exact only where control points come in mirror pairs: refuse
/// data where most do not (preprocessed without `--mirror-pairs`).
fn check_mirror_pairs(shapes: &[Shape]) -> Result<()> {
    let (mut paired, mut total) = (0, 0);
    for s in shapes {
        let partners = crate::sampling::mirror_partners(&s.control_positions, MIRROR_TOLERANCE);
        paired += partners.iter().filter(|p| p.is_some()).count();
        total += partners.len();
    }
    if 2 * paired < total {
        return Err(Error::InvalidArgument(format!(
            "mirror-symmetric handles need control points in mirror pairs, but only {paired} of {total} have a \
             partner: preprocess the data with --mirror-pairs, or train with --mirror-handles false"
        )));
    }
    Ok(())
}

fn scalar(t: &Tensor) -> Result<f64> {
    Ok(t.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?)
}

/// Share of real renders the discriminator calls real and fake ones it calls fake.
fn accuracy(real_logits: &Tensor, fake_logits: &Tensor) -> Result<f64> {
    let r = real_logits.flatten_all()?.to_vec1::<f32>()?;
    let f = fake_logits.flatten_all()?.to_vec1::<f32>()?;
    let correct = r.iter().filter(|&&x| x > 0.0).count() + f.iter().filter(|&&x| x < 0.0).count();
    Ok(correct as f64 / (r.len() + f.len()).max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_extremes_put_whole_shapes_at_one_end() {
        let uniform = |share: f64| sample_ratios(64, 5, share, &mut ChaCha8Rng::seed_from_u64(7));
        let plain: Vec<f32> = {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            (0..64 * 5).map(|_| rng.random::<f32>()).collect()
        };
        assert_eq!(uniform(0.0), plain);
        let rows = |rho: Vec<f32>| -> Vec<Vec<f32>> { rho.chunks(5).map(<[f32]>::to_vec).collect() };
        let corner = |r: &Vec<f32>| r.iter().all(|&x| x == 1.0) || r.iter().all(|&x| x == 0.0);
        let all = rows(uniform(1.0));
        assert!(all.iter().all(corner));
        assert!(all.iter().any(|r| r[0] == 1.0) && all.iter().any(|r| r[0] == 0.0), "both ends occur");
        let half = rows(uniform(0.5));
        let corners = half.iter().filter(|r| corner(r)).count();
        assert!((16..=48).contains(&corners), "{corners} of 64 shapes at a corner");
        assert!(half.iter().flatten().all(|x| (0.0..=1.0).contains(x)));
    }
}
