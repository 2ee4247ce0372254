//! The authors' generator module: one PointNet encoder (run on the source and, separately, on
//! the target), MetaHandleNet and DeformNet, with the deformation they drive.

use super::deform_net::DeformNet;
use super::handle_layout::floor_operator;
use super::layers::Mode;
use super::metahandle_net::{combine, MetaHandleNet, MetaHandles};
use super::param_store::ParamStore;
use super::pointnet::PointNet;
use crate::{Error, Result};
use candle_core::{Device, Tensor};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GeneratorConfig {
    /// Control points c the model is trained with (the layers themselves take any count).
    pub control_points: usize,
    /// Meta-handles m.
    pub handles: usize,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        GeneratorConfig { control_points: crate::weights::DEFAULT_CONTROL_POINTS, handles: 15 }
    }
}

pub struct Generator {
    pub config: GeneratorConfig,
    pub store: ParamStore,
    pub encoder: PointNet,
    pub meta: MetaHandleNet,
    pub deform: DeformNet,
}

pub struct GeneratorOutput {
    pub meta: MetaHandles,
    /// Where each coefficient sits in its range, a = r L + (1 - r) R (B, m).
    pub ratios: Tensor,
    /// (B, m).
    pub coefficients: Tensor,
    /// C0 + sum_j a_j M_j (B, K, 3).
    pub deformed_controls: Tensor,
    /// W_pc C_def (B, N, 3), absolute positions as the authors (exact where W C0 = P).
    pub deformed_points: Tensor,
}

impl Generator {
    /// Fresh weights with PyTorch's default initialisation, seeded.
    pub fn new(config: GeneratorConfig, seed: u64, device: &Device) -> Result<Generator> {
        if config.handles == 0 || config.control_points == 0 {
            return Err(Error::InvalidArgument("a model needs at least one handle and one control point".into()));
        }
        crate::limits::check_count("handles", config.handles, crate::limits::MAX_HANDLES)?;
        crate::limits::check_count("control points", config.control_points, crate::limits::MAX_CONTROL_POINTS)?;
        let mut store = ParamStore::new(seed, device);
        let encoder = PointNet::new(&mut store)?;
        let meta = MetaHandleNet::new(&mut store, config.handles)?;
        let deform = DeformNet::new(&mut store)?;
        Ok(Generator { config, store, encoder, meta, deform })
    }

    /// BatchNorm momentum of every layer (the authors' schedule halves it every 5 epochs).
    pub fn set_momentum(&self, m: f64) {
        self.encoder.set_momentum(m);
        self.meta.set_momentum(m);
        self.deform.set_momentum(m);
    }

    /// Meta-handles and ranges of shapes: points (B, N, 3), w (B, N, K), control points (B, K, 3).
    pub fn meta_handles(&self, points: &Tensor, w: &Tensor, key: &Tensor, mode: Mode) -> Result<(MetaHandles, Tensor)> {
        check_inputs(points, w, key)?;
        let feats = self.encoder.forward(points, &self.meta.last_layer_columns()?, mode)?;
        let layout = self.meta.layout();
        let floor = layout.floor.then(|| floor_operator(points, w, key, layout.mirror)).transpose()?;
        let mh = self.meta.forward(&feats, w, key, floor.as_ref(), mode)?;
        Ok((mh, feats.global))
    }

    /// The whole generator: the source's meta-handles and the coefficients fitting it to the target.
    pub fn forward(
        &self,
        source: &Tensor,
        target: &Tensor,
        key: &Tensor,
        w: &Tensor,
        mode: Mode,
    ) -> Result<GeneratorOutput> {
        let (meta, global_src) = self.meta_handles(source, w, key, mode)?;
        let (b, _, _) = source.dims3()?;
        if target.dims3()?.0 != b || target.dim(2)? != 3 {
            return Err(Error::InvalidArgument(format!(
                "target points {:?} do not match the source's batch {b}",
                target.dims()
            )));
        }
        let global_tar = self.encoder.global(target, mode)?;
        let (ratios, coefficients) = self.deform.forward(&meta, &global_src, &global_tar, key, mode)?;
        let deformed_controls = (key + combine(&coefficients, &meta.handles)?)?;
        let deformed_points = w.matmul(&deformed_controls)?;
        Ok(GeneratorOutput { meta, ratios, coefficients, deformed_controls, deformed_points })
    }
}

fn check_inputs(points: &Tensor, w: &Tensor, key: &Tensor) -> Result<()> {
    let bad = || {
        Error::InvalidArgument(format!(
            "points {:?}, point weights {:?} and control points {:?} must be (B, N, 3), (B, N, K), (B, K, 3)",
            points.dims(),
            w.dims(),
            key.dims()
        ))
    };
    let (b, n, three) = points.dims3().map_err(|_| bad())?;
    let (wb, wn, k) = w.dims3().map_err(|_| bad())?;
    let (kb, kk, kthree) = key.dims3().map_err(|_| bad())?;
    if three != 3 || kthree != 3 || wb != b || kb != b || wn != n || kk != k || n == 0 || k == 0 || b == 0 {
        return Err(bad());
    }
    Ok(())
}
