//! Procedural furniture with known generative parameters: chairs and tables built from separate
//! boxes and cylinders (one closed part per leg, seat, slat...), symmetric in X, Z up, front
//! towards -Y, in cm. Kinds: `chair`, `table` (four or six legs at dining height) and
//! `table-varied` (pedestal, trestle and panel-end bases, tripods, stretchers and shelves, from
//! coffee to bar height; a separate kind so that `table` datasets stay as they were made).
//! Shape i of seed s is the same whatever the count (its own ChaCha stream), so datasets of
//! different sizes share their first shapes.

mod builder;
pub mod chair;
pub mod table;
pub mod table_varied;

pub use builder::MeshBuilder;

use crate::data::manifest::{Manifest, Source};
use crate::data::objfile::Part;
use crate::data::writer::DatasetWriter;
use crate::mesh::RawMesh;
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::Path;

/// A draw from [lo, hi).
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    use rand::RngExt;
    lo + (hi - lo) * rng.random::<f64>()
}

/// True with probability p (one draw, as `uniform`).
fn chance(rng: &mut ChaCha8Rng, p: f64) -> bool {
    use rand::RngExt;
    rng.random::<f64>() < p
}

/// Generative parameters by name: lengths in cm, angles in degrees, flags and counts as numbers.
pub type Params = BTreeMap<String, f64>;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Chair,
    Table,
    TableVaried,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Chair => "chair",
            Kind::Table => "table",
            Kind::TableVaried => "table-varied",
        }
    }

    /// The dataset category its shapes belong to.
    pub fn category(self) -> &'static str {
        match self {
            Kind::Chair => "chair",
            Kind::Table | Kind::TableVaried => "table",
        }
    }

    pub fn parse(text: &str) -> Option<Kind> {
        [Kind::Chair, Kind::Table, Kind::TableVaried].into_iter().find(|k| k.name() == text)
    }
}

pub struct SynthShape {
    pub mesh: RawMesh,
    /// Named runs of polygons, one per part.
    pub parts: Vec<Part>,
    pub params: Params,
}

/// Shape `index` of `seed`.
pub fn generate(kind: Kind, seed: u64, index: u64) -> SynthShape {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let params = match kind {
        Kind::Chair => chair::sample(&mut rng),
        Kind::Table => table::sample(&mut rng),
        Kind::TableVaried => table_varied::sample(&mut rng),
    };
    build(kind, params)
}

/// The shape of given parameters (all of `sample`'s keys must be present).
pub fn build(kind: Kind, params: Params) -> SynthShape {
    let mut b = MeshBuilder::default();
    match kind {
        Kind::Chair => chair::build(&params, &mut b),
        Kind::Table => table::build(&params, &mut b),
        Kind::TableVaried => table_varied::build(&params, &mut b),
    }
    SynthShape { mesh: b.mesh, parts: b.parts, params }
}

pub fn shape_name(kind: Kind, seed: u64, index: u64) -> String {
    format!("synth-{}-s{seed}-{index:05}", kind.name())
}

/// Writes `count` shapes into `out` (meshes/*.obj with one `o` per part, parameters in the
/// manifest), pending preprocessing.
pub fn import(kind: Kind, count: usize, seed: u64, out: &Path, command: &str) -> Result<Manifest> {
    if count == 0 {
        return Err(Error::InvalidArgument("--count must be at least 1".into()));
    }
    let source = Source {
        kind: "synth".into(),
        description: format!("{count} procedural shapes of kind {}, seed {seed}", kind.name()),
        command: command.into(),
    };
    let mut writer = DatasetWriter::create(out, kind.category(), source)?;
    for index in 0..count as u64 {
        let shape = generate(kind, seed, index);
        let name = shape_name(kind, seed, index);
        let params = serde_json::to_string(&shape.params).unwrap_or_default();
        let comment =
            format!("metahandles procedural {} {index} of seed {seed}, cm, Z up, front -Y.\n{params}", kind.name());
        let origin = format!("synth {} seed {seed} index {index}", kind.name());
        let entry = writer.add(name, &shape.mesh, &shape.parts, &comment, origin)?;
        entry.creator = Some("metahandles synth".into());
        entry.license = Some("CC0".into());
        let bounds = crate::geometry::bounding_box(&shape.mesh.positions);
        entry.size = bounds.map(|(lo, hi)| std::array::from_fn(|k| hi[k] - lo[k]));
        entry.params = shape.params;
    }
    writer.finish()
}
