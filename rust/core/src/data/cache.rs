//! One preprocessed shape on disk: a safetensors file of f64 arrays (indices as i64) with string
//! metadata (the settings key it was computed with, the mesh's hash, counts, weight range,
//! generative parameters as JSON).

use super::Shape;
use crate::{Error, Result};
use ndarray::Array2;
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::Path;

/// What preprocessing needs to know about a cached file without reading its arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct CacheInfo {
    /// `Settings::cache_key()` of the run that wrote it.
    pub key: String,
    /// `split::stable_hash` of the mesh file's bytes, hex.
    pub mesh_hash: String,
    pub vertices: usize,
    pub faces: usize,
    pub weight_min: f64,
    pub weight_max: f64,
    pub normalization_center: [f64; 3],
    pub normalization_scale: f64,
    /// `symmetry::asymmetry` of the surface samples.
    pub asymmetry: f64,
    /// Times the mesh was split to carry the control points (data/refine.rs).
    pub subdivisions: usize,
}

pub fn write(path: &Path, shape: &Shape, info: &CacheInfo) -> Result<()> {
    let f64s = |v: &[[f64; 3]]| -> Vec<u8> { v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect() };
    let i64s = |v: &mut dyn Iterator<Item = usize>| -> Vec<u8> { v.flat_map(|x| (x as i64).to_le_bytes()).collect() };
    let matrix = |a: &Array2<f64>| -> Vec<u8> { a.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let (n, c, p, f) = (shape.vertices.len(), shape.control_points.len(), shape.points.len(), shape.faces.len());
    let arrays: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
        ("vertices", Dtype::F64, vec![n, 3], f64s(&shape.vertices)),
        ("faces", Dtype::I64, vec![f, 3], i64s(&mut shape.faces.iter().flatten().copied())),
        ("control_points", Dtype::I64, vec![c], i64s(&mut shape.control_points.iter().copied())),
        ("control_positions", Dtype::F64, vec![c, 3], f64s(&shape.control_positions)),
        ("weights", Dtype::F64, vec![n, c], matrix(&shape.weights)),
        ("points", Dtype::F64, vec![p, 3], f64s(&shape.points)),
        ("point_weights", Dtype::F64, vec![p, c], matrix(&shape.point_weights)),
    ];
    let views = arrays
        .iter()
        .map(|(name, dtype, dims, bytes)| TensorView::new(*dtype, dims.clone(), bytes).map(|v| (name.to_string(), v)))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| Error::InvalidArgument(format!("cannot encode shape {}: {e}", shape.name)))?;
    let params = serde_json::to_string(&shape.params).unwrap_or_else(|_| "{}".into());
    let center = info.normalization_center;
    let metadata: HashMap<String, String> = [
        ("format", "metahandles-shape 1".to_string()),
        ("name", shape.name.clone()),
        ("key", info.key.clone()),
        ("mesh_hash", info.mesh_hash.clone()),
        ("vertices", info.vertices.to_string()),
        ("faces", info.faces.to_string()),
        ("weight_min", info.weight_min.to_string()),
        ("weight_max", info.weight_max.to_string()),
        ("normalization_center", format!("{} {} {}", center[0], center[1], center[2])),
        ("normalization_scale", info.normalization_scale.to_string()),
        ("asymmetry", info.asymmetry.to_string()),
        ("subdivisions", info.subdivisions.to_string()),
        ("params", params),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let bytes = safetensors::serialize(views, Some(metadata))
        .map_err(|e| Error::InvalidArgument(format!("cannot encode shape {}: {e}", shape.name)))?;
    crate::files::write(path, &bytes)
}

/// The metadata alone (the header is read, not the arrays); None when the file is missing or
/// shorter than its header says.
pub fn read_info(path: &Path) -> Result<Option<CacheInfo>> {
    let mut file = match crate::files::open(path) {
        Ok((f, _)) => f,
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    let mut len = [0u8; 8];
    file.read_exact(&mut len).map_err(|e| Error::io(path, e))?;
    let len = u64::from_le_bytes(len);
    if len > 100_000_000 {
        return Err(Error::parse(path, "not a safetensors file (header length out of range)"));
    }
    let mut header = vec![0u8; len as usize];
    file.read_exact(&mut header).map_err(|e| Error::io(path, e))?;
    let json: serde_json::Value =
        serde_json::from_slice(&header).map_err(|e| Error::parse(path, format!("not a safetensors header ({e})")))?;
    // A file cut short (a crash while copying, a full disk) has a whole header but not its
    // arrays: count it as missing.
    let data_end = json
        .as_object()
        .map(|o| o.values().filter_map(|t| t.get("data_offsets")?.get(1)?.as_u64()).max().unwrap_or(0))
        .unwrap_or(0);
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if file_len != 8 + len + data_end {
        return Ok(None);
    }
    let meta: HashMap<String, String> = json
        .get("__metadata__")
        .and_then(|m| serde_json::from_value(m.clone()).ok())
        .ok_or_else(|| Error::parse(path, "a safetensors file without metadata"))?;
    info_from(&meta).map(Some).map_err(|m| Error::parse(path, m))
}

fn info_from(meta: &HashMap<String, String>) -> std::result::Result<CacheInfo, String> {
    let text = |k: &str| meta.get(k).cloned().ok_or_else(|| format!("metadata {k:?} is missing"));
    let number = |k: &str| -> std::result::Result<f64, String> {
        text(k)?.parse::<f64>().map_err(|_| format!("metadata {k:?} is not a number"))
    };
    let count = |k: &str| -> std::result::Result<usize, String> {
        text(k)?.parse::<usize>().map_err(|_| format!("metadata {k:?} is not a count"))
    };
    if meta.get("format").map(String::as_str) != Some("metahandles-shape 1") {
        return Err("not a metahandles shape file".into());
    }
    let center: Vec<f64> = text("normalization_center")?.split(' ').filter_map(|x| x.parse().ok()).collect();
    let normalization_center: [f64; 3] =
        center.try_into().map_err(|_| "metadata \"normalization_center\" is not 3 numbers".to_string())?;
    Ok(CacheInfo {
        key: text("key")?,
        mesh_hash: text("mesh_hash")?,
        vertices: count("vertices")?,
        faces: count("faces")?,
        weight_min: number("weight_min")?,
        weight_max: number("weight_max")?,
        normalization_center,
        normalization_scale: number("normalization_scale")?,
        asymmetry: number("asymmetry")?,
        subdivisions: count("subdivisions")?,
    })
}

pub fn read(path: &Path) -> Result<(Shape, CacheInfo)> {
    let bytes = crate::files::read(path)?;
    let bad = |m: String| Error::parse(path, m);
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let info = info_from(&meta).map_err(bad)?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| bad(format!("damaged or truncated ({e})")))?;
    let tensor = |name: &str, dtype: Dtype, cols: Option<usize>| -> Result<(Vec<u8>, usize)> {
        let view = st.tensor(name).map_err(|_| bad(format!("array {name} is missing")))?;
        let shape = view.shape();
        let ok_shape = match cols {
            Some(c) => shape.len() == 2 && shape[1] == c,
            None => shape.len() == 1,
        };
        if view.dtype() != dtype || !ok_shape {
            return Err(bad(format!(
                "array {name} is {:?} {:?}, expected {dtype:?} with {cols:?} columns",
                view.dtype(),
                shape
            )));
        }
        Ok((view.data().to_vec(), shape[0]))
    };
    let f64_values = |b: &[u8]| -> Vec<f64> {
        b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()
    };
    let i64_values = |b: &[u8]| -> Vec<i64> {
        b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()
    };
    let points3 = |name: &str| -> Result<Vec<[f64; 3]>> {
        let (b, _) = tensor(name, Dtype::F64, Some(3))?;
        Ok(f64_values(&b).chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    };
    let vertices = points3("vertices")?;
    let n = vertices.len();
    let index = |x: i64, limit: usize, what: &str| -> Result<usize> {
        usize::try_from(x)
            .ok()
            .filter(|&i| i < limit)
            .ok_or_else(|| bad(format!("{what} index {x} out of range ({limit})")))
    };
    let (fb, _) = tensor("faces", Dtype::I64, Some(3))?;
    let faces = i64_values(&fb)
        .chunks_exact(3)
        .map(|t| Ok([index(t[0], n, "face")?, index(t[1], n, "face")?, index(t[2], n, "face")?]))
        .collect::<Result<Vec<_>>>()?;
    let (cb, _) = tensor("control_points", Dtype::I64, None)?;
    let control_points =
        i64_values(&cb).into_iter().map(|x| index(x, n, "control point")).collect::<Result<Vec<_>>>()?;
    let c = control_points.len();
    let control_positions = points3("control_positions")?;
    let points = points3("points")?;
    let matrix = |name: &str, rows: usize| -> Result<Array2<f64>> {
        let (b, r) = tensor(name, Dtype::F64, Some(c))?;
        if r != rows {
            return Err(bad(format!("array {name} has {r} rows, expected {rows}")));
        }
        Array2::from_shape_vec((rows, c), f64_values(&b)).map_err(|e| bad(format!("array {name}: {e}")))
    };
    let weights = matrix("weights", n)?;
    let point_weights = matrix("point_weights", points.len())?;
    if control_positions.len() != c {
        return Err(bad(format!("{} control positions for {c} control points", control_positions.len())));
    }
    let params: BTreeMap<String, f64> = meta
        .get("params")
        .map(|p| {
            serde_json::from_str(p)
                .map_err(|e| bad(format!("metadata \"params\" is not a JSON object of numbers ({e})")))
        })
        .transpose()?
        .unwrap_or_default();
    let arrays = [("vertices", &vertices), ("control_positions", &control_positions), ("points", &points)];
    if let Some((name, _)) = arrays.iter().find(|(_, a)| !a.iter().flatten().all(|x| x.is_finite())) {
        return Err(bad(format!("array {name} holds NaN or infinite values")));
    }
    for (name, a) in [("weights", &weights), ("point_weights", &point_weights)] {
        if !a.iter().all(|x| x.is_finite()) {
            return Err(bad(format!("array {name} holds NaN or infinite values")));
        }
    }
    if info.vertices != n || info.faces != faces.len() {
        return Err(bad(format!(
            "metadata says {} vertices and {} faces, the arrays hold {n} and {}",
            info.vertices,
            info.faces,
            faces.len()
        )));
    }
    let name = meta.get("name").cloned().unwrap_or_default();
    let floor_weights = Shape::floor_weights_of(&vertices, &weights);
    let shape = Shape {
        name,
        vertices,
        faces,
        control_points,
        control_positions,
        weights,
        points,
        point_weights,
        params,
        floor_weights,
    };
    Ok((shape, info))
}
