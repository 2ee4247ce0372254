//! Evaluation of a trained model on held-out shapes, with the paper's protocol (section 5 and
//! Table S1): target-driven Chamfer distance (x100) and cotangent-Laplacian distortion (x10)
//! against the undeformed source; coverage and minimum matching distance (x100) of sampled
//! variants against held-out shapes; the four disentanglement terms; and, for procedural shapes,
//! how well single meta-handles follow single generative parameters.

pub mod disentanglement;
pub mod distance;
pub mod floor_contact;
pub mod handle_quality;
pub mod handle_sheets;
pub mod motion;
pub mod report;
pub mod slider_rule;

use crate::data::Shape;
use crate::geometry::Vec3;
use crate::nets::infer::{control_offsets, deform};
use crate::nets::{Model, ShapeInput};
use crate::train::losses;
use crate::{limits, Error, Result};
use candle_core::{Device, Tensor};
use distance::{chamfer, coverage, Cloud, Coverage};
use ndarray::{Array1, Array3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Held-out (source, target) pairs for the target-driven metrics.
    pub pairs: usize,
    /// Sources (from the training split) whose variants make the generated set.
    pub generation_sources: usize,
    /// Random variants per source (the paper: 20).
    pub variants: usize,
    /// Independent draws of the variants; COV and MMD are their means. One draw's MMD moves by
    /// a few hundredths from draw to draw, more than the differences between close models.
    pub draws: usize,
    /// Points per cloud for coverage and MMD (subsampled; Chamfer cost grows with it).
    pub generation_points: usize,
    /// Held-out shapes (spread over the split) whose handle motions are averaged.
    pub motion_shapes: usize,
    pub seed: u64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            pairs: 100,
            generation_sources: 50,
            variants: 20,
            draws: 3,
            generation_points: 1024,
            motion_shapes: 16,
            seed: 0,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct TargetDriven {
    pub pairs: usize,
    /// Chamfer distance x100, deformed source to target, and the undeformed source to target.
    pub cd_x100: f64,
    pub cd_undeformed_x100: f64,
    /// Cotangent-Laplacian distortion of the deformed mesh x10 (0 for the undeformed source).
    pub cotlap_x10: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Generation {
    pub sources: usize,
    pub variants: usize,
    pub draws: usize,
    pub references: usize,
    /// In percent; the mean over the draws.
    pub cov: f64,
    pub mmd_x100: f64,
    /// The lowest and highest MMD x100 of one draw.
    pub mmd_x100_spread: (f64, f64),
    /// The same with the undeformed sources as the generated set.
    pub cov_undeformed: f64,
    pub mmd_undeformed_x100: f64,
    /// The same variants with the handles named "unused" held at 0, as Randomize makes them in
    /// Blender (only sliders move); None when every handle has a slider.
    pub sliders: Option<SliderGeneration>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SliderGeneration {
    pub sliders: usize,
    pub cov: f64,
    pub mmd_x100: f64,
}

/// Table S1's terms on the held-out pairs (the covariance over all pairs' coefficients).
#[derive(Debug, Clone, Serialize)]
pub struct Disentanglement {
    pub sparsity: f64,
    pub covariance: f64,
    pub orthogonality: f64,
    pub svd: f64,
    /// Not in the paper: the mean |Pearson r| between two handles' coefficients over the pairs.
    /// Near 1 when the fits move all handles together, as one.
    pub coefficient_correlation: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub model: String,
    /// (iterations trained, planned) when the model file says: fewer trained than planned is
    /// a snapshot of a run still going.
    pub trained: Option<(usize, usize)>,
    pub test_shapes: usize,
    pub target_driven: TargetDriven,
    pub generation: Generation,
    pub disentanglement: Disentanglement,
    /// Per generative parameter (procedural shapes only), the handle that follows it best.
    pub parameters: Vec<disentanglement::ParamMatch>,
    /// Mean predicted range width R - L per handle (0 width: an unused handle).
    pub range_widths: Vec<f64>,
    /// What each handle does, averaged over held-out shapes.
    pub motions: Vec<motion::HandleMotion>,
    /// The same protocol and the sliders' measures (handle_quality.rs) on real (Sweet Home 3D,
    /// no generative parameters) and procedural held-out shapes apart.
    pub groups: Vec<GroupReport>,
    /// Which handles the naming rule gives a slider (slider_rule.rs); empty without real shapes.
    pub slider_rule: Vec<slider_rule::SliderVerdict>,
}

/// One group of held-out shapes: pairs within the group, variants of the group's training
/// sources against the group's held-out shapes, the sliders' measures on its held-out shapes.
#[derive(Debug, Clone, Serialize)]
pub struct GroupReport {
    pub group: String,
    pub target_driven: Option<TargetDriven>,
    pub generation: Option<Generation>,
    pub handles: handle_quality::HandleQuality,
    /// Whether slider ends and random variants keep the floor contacts on the floor.
    pub floor: floor_contact::FloorContact,
    /// Per handle, the direction most of the group's held-out shapes show at its R end, and on
    /// how many (the check of each handle name's direction).
    pub directions: Vec<motion::DirectionAgreement>,
}

/// Real shapes carry no generative parameters; procedural ones do.
pub fn group_of(shape: &Shape) -> &'static str {
    if shape.params.is_empty() {
        "real"
    } else {
        "procedural"
    }
}

/// One shape through the model: its meta-handles, ranges and input.
struct Source<'a> {
    shape: &'a Shape,
    handles: Array3<f64>,
    ranges: ndarray::Array2<f64>,
}

/// A dataset shape as the networks take it, with its floor contacts.
fn input(s: &Shape) -> ShapeInput<'_> {
    ShapeInput {
        points: &s.points,
        point_weights: s.point_weights.view(),
        control_positions: &s.control_positions,
        floor_weights: Some(s.floor_weights.view()),
    }
}

/// Most target-driven pairs, variants per source, draws and sources of one evaluation: each
/// pair is a fit and each variant a point cloud, so larger counts run for days.
pub const MAX_PAIRS: usize = 10_000;
pub const MAX_VARIANTS: usize = 1_000;
pub const MAX_DRAWS: usize = 100;
pub const MAX_SOURCES: usize = 10_000;

/// Bytes one generated cloud of `points` points holds (its points and its k-d tree).
const CLOUD_BYTES_PER_POINT: u64 = 64;

/// The counts within their limits (0 is none: "0 pairs" cannot be evaluated), and the variants
/// of one draw (twice when some handles are unused) within free memory.
fn check_options(opts: &EvalOptions, train_shapes: usize) -> Result<()> {
    limits::check_count("pairs", opts.pairs, MAX_PAIRS)?;
    limits::check_count("variants", opts.variants, MAX_VARIANTS)?;
    limits::check_count("draws", opts.draws, MAX_DRAWS)?;
    limits::check_count("sources", opts.generation_sources, MAX_SOURCES)?;
    limits::check_count("generation points", opts.generation_points, limits::MAX_POINTS)?;
    limits::check_count("motion shapes", opts.motion_shapes, MAX_SOURCES)?;
    let clouds = 2 * opts.generation_sources.min(train_shapes) as u64 * opts.variants as u64;
    let needed = clouds * opts.generation_points as u64 * CLOUD_BYTES_PER_POINT;
    limits::check_free_memory(
        &format!("{} variants of {} sources", opts.variants, opts.generation_sources.min(train_shapes)),
        needed,
        "ask for fewer variants or sources",
    )
}

/// Evaluates `model` with `train` shapes as sources of variants and `test` shapes held out.
pub fn evaluate(
    model: &Model,
    name: &str,
    train: &[Shape],
    test: &[Shape],
    opts: &EvalOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<EvalReport> {
    check_options(opts, train.len())?;
    if test.len() < 2 || train.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "evaluation needs at least 2 held-out shapes and 1 training shape (got {} and {})",
            test.len(),
            train.len()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let pairs: Vec<(usize, usize)> = (0..opts.pairs)
        .map(|_| {
            let s = rng.random_range(0..test.len());
            let t = (s + 1 + rng.random_range(0..test.len() - 1)) % test.len();
            (s, t)
        })
        .collect();

    let device = Device::Cpu;
    let (mut cd, mut cd0, mut lap) = (0.0, 0.0, 0.0);
    let mut coefficients: Vec<Array1<f64>> = Vec::new();
    let mut handles_of_pairs: Vec<Array3<f64>> = Vec::new();
    let mut fits: Vec<(usize, usize, Array1<f64>)> = Vec::new();
    let mut widths = vec![0.0; model.metadata.handles];
    for (i, &(s, t)) in pairs.iter().enumerate() {
        progress("target-driven pairs", i, pairs.len());
        let (src, tar) = (&test[s], &test[t]);
        let fit = model.predict_fit(input(src), &tar.points)?;
        let target = Cloud::new(&tar.points)?;
        cd += chamfer(&Cloud::new(&fit.deformed_points)?, &target);
        cd0 += chamfer(&Cloud::new(&src.points)?, &target);
        let offsets = control_offsets(&fit.handles, &fit.coefficients)?;
        let deformed = deform(&src.vertices, src.weights.view(), &offsets)?;
        lap += cot_laplacian_distortion(src, &deformed, &device)?;
        for (w, r) in widths.iter_mut().zip(fit.ranges.rows()) {
            *w += (r[1] - r[0]) / pairs.len() as f64;
        }
        coefficients.push(fit.coefficients.clone());
        handles_of_pairs.push(fit.handles.clone());
        fits.push((s, t, fit.coefficients));
    }
    let n = pairs.len() as f64;
    let target_driven = TargetDriven {
        pairs: pairs.len(),
        cd_x100: 100.0 * cd / n,
        cd_undeformed_x100: 100.0 * cd0 / n,
        cotlap_x10: 10.0 * lap / n,
    };
    let disentanglement = disentanglement(&handles_of_pairs, &coefficients, &device)?;
    let parameters = disentanglement::match_parameters(test, &fits);

    let sources: Vec<Source<'_>> = train
        .iter()
        .take(opts.generation_sources)
        .enumerate()
        .map(|(i, shape)| {
            progress("meta-handles of sources", i, opts.generation_sources.min(train.len()));
            let h = model.predict_handles(input(shape))?;
            Ok(Source { shape, handles: h.handles, ranges: h.ranges })
        })
        .collect::<Result<_>>()?;
    let sliders = model.metadata.sliders();
    let generation = generation(&sources, &sliders, test, opts, &mut rng, progress)?;
    let count = opts.motion_shapes.clamp(1, test.len());
    let spread: Vec<&Shape> = (0..count).map(|i| &test[i * test.len() / count]).collect();
    progress("handle motions", 0, 1);
    let motions = motion::handle_motions(model, &spread)?;
    let mut groups = Vec::new();
    for group in ["real", "procedural"] {
        let test_g: Vec<Shape> = test.iter().filter(|s| group_of(s) == group).cloned().collect();
        if test_g.is_empty() {
            continue;
        }
        let train_g: Vec<&Shape> = train.iter().filter(|s| group_of(s) == group).collect();
        groups.push(group_report(model, group, &train_g, &test_g, opts, progress)?);
    }
    let slider_rule = match groups.iter().find(|g| g.group == "real") {
        Some(real) => {
            let procedural = groups.iter().find(|g| g.group == "procedural").map_or(&[][..], |g| &g.directions);
            slider_rule::verdicts(&real.directions, procedural, &real.handles.twin_pairs)
        }
        None => Vec::new(),
    };
    Ok(EvalReport {
        model: name.to_string(),
        trained: model.metadata.training_progress(),
        test_shapes: test.len(),
        target_driven,
        generation,
        disentanglement,
        parameters,
        range_widths: widths,
        motions,
        groups,
        slider_rule,
    })
}

fn group_report(
    model: &Model,
    group: &str,
    train: &[&Shape],
    test: &[Shape],
    opts: &EvalOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<GroupReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x6_2077);
    let device = Device::Cpu;
    let target_driven = if test.len() >= 2 {
        let n = opts.pairs;
        let (mut cd, mut cd0, mut lap) = (0.0, 0.0, 0.0);
        for i in 0..n {
            progress(&format!("{group} pairs"), i, n);
            let s = rng.random_range(0..test.len());
            let t = (s + 1 + rng.random_range(0..test.len() - 1)) % test.len();
            let (src, tar) = (&test[s], &test[t]);
            let fit = model.fit(input(src), &tar.points)?;
            let target = Cloud::new(&tar.points)?;
            cd += chamfer(&Cloud::new(&fit.deformed_points)?, &target);
            cd0 += chamfer(&Cloud::new(&src.points)?, &target);
            let deformed =
                deform(&src.vertices, src.weights.view(), &control_offsets(&fit.handles, &fit.coefficients)?)?;
            lap += cot_laplacian_distortion(src, &deformed, &device)?;
        }
        let k = n as f64;
        Some(TargetDriven {
            pairs: n,
            cd_x100: 100.0 * cd / k,
            cd_undeformed_x100: 100.0 * cd0 / k,
            cotlap_x10: 10.0 * lap / k,
        })
    } else {
        None
    };
    let generation = if train.is_empty() {
        None
    } else {
        let sources: Vec<Source<'_>> = train
            .iter()
            .take(opts.generation_sources)
            .map(|shape| {
                let h = model.predict_handles(input(shape))?;
                Ok(Source { shape, handles: h.handles, ranges: h.ranges })
            })
            .collect::<Result<_>>()?;
        Some(generation(&sources, &model.metadata.sliders(), test, opts, &mut rng, progress)?)
    };
    let (mut measured, mut floors) = (Vec::with_capacity(test.len()), Vec::with_capacity(test.len()));
    for (i, shape) in test.iter().enumerate() {
        progress(&format!("{group} sliders"), i, test.len());
        let h = model.predict_handles(input(shape))?;
        measured.push(handle_quality::measure(model, shape, &h)?);
        floors.push(floor_contact::measure(model, shape, &h, opts.variants, &mut rng));
    }
    let handles = handle_quality::summarize(group, &measured, model.metadata.handles);
    let floor = floor_contact::summarize(&floors);
    let directions = motion::direction_agreement(model, &test.iter().collect::<Vec<_>>())?;
    Ok(GroupReport { group: group.to_string(), target_driven, generation, handles, floor, directions })
}

/// The authors' cot-Laplacian term between a source mesh and its deformation.
fn cot_laplacian_distortion(src: &Shape, deformed: &[Vec3], device: &Device) -> Result<f64> {
    let terms = losses::MeshTerms::new(&src.vertices, &src.faces, device)?;
    let v: Vec<f32> = deformed.iter().flatten().map(|&x| x as f32).collect();
    let v = Tensor::from_vec(v, (deformed.len(), 3), device)?;
    Ok(losses::laplacian(&[v], &[&terms])?.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?)
}

fn disentanglement(handles: &[Array3<f64>], coefficients: &[Array1<f64>], device: &Device) -> Result<Disentanglement> {
    let (m, k, _) = handles[0].dim();
    let b = handles.len();
    let h: Vec<f32> = handles.iter().flat_map(|a| a.iter().map(|&x| x as f32)).collect();
    let h = Tensor::from_vec(h, (b, m, k, 3), device)?;
    let a: Vec<f32> = coefficients.iter().flat_map(|a| a.iter().map(|&x| x as f32)).collect();
    let a = Tensor::from_vec(a, (b, m), device)?;
    let value = |t: Tensor| -> Result<f64> { Ok(t.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?) };
    Ok(Disentanglement {
        sparsity: value(losses::sparsity(&h, &a)?)?,
        covariance: if b > 1 { value(losses::covariance(&a)?)? } else { 0.0 },
        orthogonality: value(losses::orthogonality(&h)?)?,
        svd: value(losses::svd(&h)?)?,
        coefficient_correlation: mean_cross_correlation(coefficients),
    })
}

fn mean_cross_correlation(coefficients: &[Array1<f64>]) -> f64 {
    let m = coefficients.first().map_or(0, |a| a.len());
    let series: Vec<Vec<f64>> = (0..m).map(|j| coefficients.iter().map(|a| a[j]).collect()).collect();
    let pairs = (0..m).flat_map(|i| (i + 1..m).map(move |j| (i, j)));
    let rs: Vec<f64> =
        pairs.filter_map(|(i, j)| disentanglement::pearson(&series[i], &series[j])).map(f64::abs).collect();
    if rs.is_empty() {
        0.0
    } else {
        rs.iter().sum::<f64>() / rs.len() as f64
    }
}

/// Coefficients of a random variant within the ranges: a = rho L + (1 - rho) R.
fn variant_coefficients(ranges: &ndarray::Array2<f64>, rng: &mut ChaCha8Rng) -> Array1<f64> {
    ranges
        .rows()
        .into_iter()
        .map(|r| {
            let rho: f64 = rng.random();
            rho * r[0] + (1.0 - rho) * r[1]
        })
        .collect()
}

/// Points P + W_pc sum_j a_j M_j.
fn variant_points(shape: &Shape, handles: &Array3<f64>, a: &Array1<f64>) -> Result<Vec<Vec3>> {
    deform(&shape.points, shape.point_weights.view(), &control_offsets(handles, a)?)
}

fn subsample(points: &[Vec3], count: usize) -> Vec<Vec3> {
    let step = (points.len() / count.max(1)).max(1);
    points.iter().step_by(step).take(count.max(1)).copied().collect()
}

/// COV and MMD of random variants of `sources` against `test`; `sliders` marks the handles
/// that get a slider.
fn generation(
    sources: &[Source<'_>],
    sliders: &[bool],
    test: &[Shape],
    opts: &EvalOptions,
    rng: &mut ChaCha8Rng,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Generation> {
    let p = opts.generation_points;
    let reference = test.iter().map(|s| Cloud::new(&subsample(&s.points, p))).collect::<Result<Vec<_>>>()?;
    let slider_count = sliders.iter().filter(|&&s| s).count();
    let some_unused = slider_count < sliders.len();
    let draws = opts.draws;
    let (mut with, mut alone) = (Vec::with_capacity(draws), Vec::with_capacity(draws));
    for draw in 0..draws {
        let (mut generated, mut slider_variants) = (Vec::new(), Vec::new());
        for (i, s) in sources.iter().enumerate() {
            progress(&format!("variants, draw {} of {draws}", draw + 1), i, sources.len());
            for _ in 0..opts.variants {
                let mut a = variant_coefficients(&s.ranges, rng);
                generated.push(Cloud::new(&subsample(&variant_points(s.shape, &s.handles, &a)?, p))?);
                if some_unused {
                    a.iter_mut().zip(sliders).filter(|(_, &slider)| !slider).for_each(|(x, _)| *x = 0.0);
                    slider_variants.push(Cloud::new(&subsample(&variant_points(s.shape, &s.handles, &a)?, p))?);
                }
            }
        }
        progress("coverage", draw, draws);
        with.push(coverage(&generated, &reference)?);
        if some_unused {
            alone.push(coverage(&slider_variants, &reference)?);
        }
    }
    let undeformed = sources.iter().map(|s| Cloud::new(&subsample(&s.shape.points, p))).collect::<Result<Vec<_>>>()?;
    let without = coverage(&undeformed, &reference)?;
    let mean = |cs: &[Coverage], f: fn(&Coverage) -> f64| 100.0 * cs.iter().map(f).sum::<f64>() / cs.len() as f64;
    let mmds = with.iter().map(|c| 100.0 * c.mmd);
    let sliders_alone = some_unused.then(|| SliderGeneration {
        sliders: slider_count,
        cov: mean(&alone, |c| c.coverage),
        mmd_x100: mean(&alone, |c| c.mmd),
    });
    Ok(Generation {
        sources: sources.len(),
        variants: opts.variants,
        draws,
        references: reference.len(),
        cov: mean(&with, |c| c.coverage),
        mmd_x100: mean(&with, |c| c.mmd),
        mmd_x100_spread: (mmds.clone().fold(f64::INFINITY, f64::min), mmds.fold(f64::NEG_INFINITY, f64::max)),
        cov_undeformed: 100.0 * without.coverage,
        mmd_undeformed_x100: 100.0 * without.mmd,
        sliders: sliders_alone,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube of 8 points moved by one control point (weights 1), with handle 0 along x and
    /// handle 1 along z; the held-out shapes are the cube raised and lowered by 0.5.
    fn cube(dz: f64) -> Shape {
        let points: Vec<Vec3> =
            (0..8).map(|i| [0.1 * (i & 1) as f64, 0.1 * ((i >> 1) & 1) as f64, 0.1 * (i >> 2) as f64 + dz]).collect();
        Shape {
            floor_weights: Shape::floor_weights_of(&points, &ndarray::Array2::ones((8, 1))),
            name: format!("cube {dz}"),
            vertices: points.clone(),
            faces: vec![[0, 1, 2]],
            control_points: vec![0],
            control_positions: vec![points[0]],
            weights: ndarray::Array2::ones((8, 1)),
            points,
            point_weights: ndarray::Array2::ones((8, 1)),
            params: Default::default(),
        }
    }

    #[test]
    fn slider_variants_leave_the_unused_handles_at_rest() {
        let shape = cube(0.0);
        let handles = ndarray::arr3(&[[[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]]]);
        let ranges = ndarray::arr2(&[[-1.0, 1.0], [-1.0, 1.0]]);
        let sources = [Source { shape: &shape, handles, ranges }];
        let test = [cube(0.5), cube(-0.5)];
        let opts = EvalOptions { variants: 40, generation_points: 8, ..Default::default() };
        let run = |sliders: &[bool]| {
            generation(&sources, sliders, &test, &opts, &mut ChaCha8Rng::seed_from_u64(1), &mut |_, _, _| {}).unwrap()
        };
        let all = run(&[true, true]);
        assert!(all.sliders.is_none());
        let named = run(&[true, false]);
        // the paper's measure is the same draw; only z moves reach the raised and lowered cubes
        assert_eq!((named.cov, named.mmd_x100), (all.cov, all.mmd_x100));
        let sliders = named.sliders.unwrap();
        assert_eq!(sliders.sliders, 1);
        assert!(sliders.mmd_x100 > 2.0 * all.mmd_x100, "{} vs {}", sliders.mmd_x100, all.mmd_x100);
        assert!(sliders.mmd_x100 >= named.mmd_undeformed_x100 - 1e-12, "x moves only take the cube away");
    }

    #[test]
    fn draws_average_one_draw_after_another() {
        let shape = cube(0.0);
        let handles = ndarray::arr3(&[[[0.0, 0.0, 1.0]]]);
        let ranges = ndarray::arr2(&[[-1.0, 1.0]]);
        let sources = [Source { shape: &shape, handles, ranges }];
        let test = [cube(0.5), cube(-0.5), cube(0.2)];
        let one = EvalOptions { variants: 3, draws: 1, generation_points: 8, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let singles: Vec<Generation> =
            (0..3).map(|_| generation(&sources, &[true], &test, &one, &mut rng, &mut |_, _, _| {}).unwrap()).collect();
        let three = EvalOptions { draws: 3, ..one };
        let mean =
            generation(&sources, &[true], &test, &three, &mut ChaCha8Rng::seed_from_u64(5), &mut |_, _, _| {}).unwrap();
        let mmds: Vec<f64> = singles.iter().map(|g| g.mmd_x100).collect();
        assert!(mmds.windows(2).any(|w| w[0] != w[1]), "the draws differ: {mmds:?}");
        assert!((mean.mmd_x100 - mmds.iter().sum::<f64>() / 3.0).abs() < 1e-12);
        let cov = singles.iter().map(|g| g.cov).sum::<f64>() / 3.0;
        assert!((mean.cov - cov).abs() < 1e-9);
        let (lo, hi) = mean.mmd_x100_spread;
        assert_eq!(
            (lo, hi),
            (mmds.iter().copied().fold(f64::INFINITY, f64::min), mmds.iter().copied().fold(0.0, f64::max))
        );
        assert_eq!((mean.draws, singles[0].draws), (3, 1));
    }

    #[test]
    fn coefficients_that_move_together_correlate_fully() {
        let together: Vec<Array1<f64>> = (0..5).map(|i| Array1::from(vec![i as f64, -2.0 * i as f64])).collect();
        assert!((mean_cross_correlation(&together) - 1.0).abs() < 1e-12);
        // (1, 0), (-1, 0), (0, 1), (0, -1): uncorrelated; a third, constant handle has no r
        let rows = [[1.0, 0.0, 3.0], [-1.0, 0.0, 3.0], [0.0, 1.0, 3.0], [0.0, -1.0, 3.0]];
        let apart: Vec<Array1<f64>> = rows.iter().map(|a| Array1::from(a.to_vec())).collect();
        assert!(mean_cross_correlation(&apart).abs() < 1e-12);
    }
}
