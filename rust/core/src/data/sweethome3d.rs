//! Importer for Sweet Home 3D furniture catalogs (Debian `sweethome3d-furniture`: .sh3f zip
//! files, each with a `PluginFurnitureCatalog.properties` and OBJ models).
//!
//! Sweet Home 3D shows a model rotated by its `modelRotation` (a row-major 3x3 matrix applied to
//! column vectors) and stretched so that its bounding box is `width` x `height` x `depth` cm
//! (X, Y up, Z towards the front). We do the same, put the floor at 0 and centre X and Z, then
//! turn it Z up with the front towards -Y (data/frame.rs). Catalog categories are rooms
//! ("Living room"), so the furniture kinds are chosen by catalog name (see `Category`).

use super::frame::Frame;
use super::manifest::{Manifest, Source};
use super::properties;
use super::writer::DatasetWriter;
use crate::geometry::bounding_box;
use crate::mesh::{read_bytes, Format, RawMesh};
use crate::{Error, Result};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

pub const DEFAULT_FURNITURE_DIR: &str = "/usr/share/sweethome3d/furniture";
const CATALOG_FILE: &str = "PluginFurnitureCatalog.properties";

/// One piece of furniture of a catalog.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogModel {
    /// The .sh3f file's stem ("Scopia").
    pub catalog: String,
    /// N in `name#N`.
    pub index: usize,
    pub id: String,
    pub name: String,
    /// The catalog's category: a room ("Living room", "Office", "Vehicles", ...).
    pub category: String,
    /// Path of the OBJ inside the zip, without the leading '/'.
    pub model: String,
    pub creator: String,
    /// The model's own license, else the catalog's.
    pub license: String,
    /// cm: width (X), depth (Z), height (Y) in Sweet Home 3D's frame.
    pub width: f64,
    pub depth: f64,
    pub height: f64,
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// Furniture kinds, chosen by whole words of the catalog name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Category {
    /// Chairs, armchairs, stools; not deck, beach, relax or high chairs, nor ottomans (a
    /// chair with a footstool), which have other proportions. ("Class seat", a school chair,
    /// is left out too: its writing tablet on one side breaks the X symmetry.)
    Chair,
    /// Tables and desks; not bedside/changing/dressing tables (cabinets), game tables, or
    /// desk lamps and table fans.
    Table,
    /// Sofas and couches; not corner sofas (not symmetric in X) or opened sofa beds.
    Sofa,
    /// Passenger cars among the "Vehicles": not trucks, buses, vans, two-wheelers, strollers.
    Car,
}

impl Category {
    pub const ALL: [Category; 4] = [Category::Chair, Category::Table, Category::Sofa, Category::Car];

    pub fn name(self) -> &'static str {
        match self {
            Category::Chair => "chair",
            Category::Table => "table",
            Category::Sofa => "sofa",
            Category::Car => "car",
        }
    }

    pub fn parse(text: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == text)
    }

    pub fn matches(self, model: &CatalogModel) -> bool {
        let name = model.name.to_lowercase();
        let words: Vec<&str> = name.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).collect();
        let has = |w: &str| words.contains(&w);
        let any = |ws: &[&str]| ws.iter().any(|w| has(w));
        match self {
            Category::Chair => {
                any(&["chair", "armchair", "stool"]) && !any(&["deck", "beach", "relax", "high", "ottoman"])
            }
            Category::Table => {
                any(&["table", "desk"])
                    && !any(&["bedside", "changing", "dressing", "lamp", "fan", "tennis", "football", "pool"])
            }
            Category::Sofa => any(&["sofa", "couch"]) && !any(&["corner", "opened"]),
            Category::Car => {
                model.category == "Vehicles"
                    && !any(&[
                        "truck",
                        "bus",
                        "van",
                        "bike",
                        "bicycle",
                        "scooter",
                        "stroller",
                        "tricycle",
                        "skateboard",
                        "lift",
                        "yamaha",
                    ])
            }
        }
    }
}

/// Which models to import.
#[derive(Debug, Clone, PartialEq)]
pub enum Selection {
    Category(Category),
    /// Catalog names containing any of these (case-insensitive).
    Names(Vec<String>),
}

impl Selection {
    pub fn matches(&self, model: &CatalogModel) -> bool {
        match self {
            Selection::Category(c) => c.matches(model),
            Selection::Names(names) => {
                let name = model.name.to_lowercase();
                names.iter().any(|n| name.contains(&n.to_lowercase()))
            }
        }
    }

    fn label(&self) -> String {
        match self {
            Selection::Category(c) => c.name().to_string(),
            Selection::Names(n) => n.join("+").to_lowercase(),
        }
    }
}

/// The .sh3f files of a folder, sorted.
pub fn catalog_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("sh3f")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{} holds no .sh3f furniture catalog (install them with `apt-get install sweethome3d-furniture`)",
            dir.display()
        )));
    }
    Ok(files)
}

fn open_zip(path: &Path) -> Result<zip::ZipArchive<std::fs::File>> {
    let (file, _) = crate::files::open(path)?;
    zip::ZipArchive::new(file).map_err(|e| Error::parse(path, format!("not a zip archive ({e})")))
}

fn read_entry(archive: &mut zip::ZipArchive<std::fs::File>, zip_path: &Path, name: &str) -> Result<Vec<u8>> {
    let mut entry = archive.by_name(name).map_err(|e| Error::parse(zip_path, format!("{name}: {e}")))?;
    // The declared size bounds the read (a damaged or hostile archive may inflate without end).
    let size = entry.size();
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0).min(1 << 28));
    entry.by_ref().take(size).read_to_end(&mut bytes).map_err(|e| Error::parse(zip_path, format!("{name}: {e}")))?;
    Ok(bytes)
}

/// Every model of one catalog file, in catalog order.
pub fn read_catalog(path: &Path) -> Result<Vec<CatalogModel>> {
    let mut archive = open_zip(path)?;
    let map = properties::parse(&read_entry(&mut archive, path, CATALOG_FILE)?);
    parse_catalog(&map, &catalog_stem(path)).map_err(|m| Error::parse(path, m))
}

fn catalog_stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

fn parse_catalog(map: &HashMap<String, String>, catalog: &str) -> std::result::Result<Vec<CatalogModel>, String> {
    let mut indices: Vec<usize> =
        map.keys().filter_map(|k| k.strip_prefix("name#")).filter_map(|n| n.parse().ok()).collect();
    indices.sort_unstable();
    let catalog_license = map.get("license").cloned().unwrap_or_default();
    indices
        .into_iter()
        .map(|i| {
            let text = |key: &str| map.get(&format!("{key}#{i}")).cloned();
            let required = |key: &str| text(key).ok_or_else(|| format!("model {i} has no {key}#{i}"));
            let size = |key: &str| -> std::result::Result<f64, String> {
                let v = required(key)?;
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| format!("{key}#{i} = {v:?} is not a size"))
            };
            let rotation = match text("modelRotation") {
                None => None,
                Some(r) => {
                    let v: Vec<f64> = r.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                    if v.len() != 9 {
                        return Err(format!("modelRotation#{i} = {r:?} is not 9 numbers"));
                    }
                    Some([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]])
                }
            };
            Ok(CatalogModel {
                catalog: catalog.to_string(),
                index: i,
                id: text("id").unwrap_or_default(),
                name: required("name")?,
                category: text("category").unwrap_or_default(),
                model: required("model")?.trim_start_matches('/').to_string(),
                creator: text("creator").unwrap_or_default(),
                license: text("license").unwrap_or_else(|| catalog_license.clone()),
                width: size("width")?,
                depth: size("depth")?,
                height: size("height")?,
                rotation,
            })
        })
        .collect()
}

/// Sweet Home 3D's placement of the model, then Z up: cm, floor at z = 0, centred in X and Y,
/// front towards -Y.
pub fn to_dataset_frame(raw: &mut RawMesh, model: &CatalogModel) {
    if let Some(r) = model.rotation {
        for p in &mut raw.positions {
            *p = std::array::from_fn(|row| r[row][0] * p[0] + r[row][1] * p[1] + r[row][2] * p[2]);
        }
    }
    let Some((lo, hi)) = bounding_box(&raw.positions) else { return };
    let target = [model.width, model.height, model.depth];
    // A model flat along an axis keeps that axis as it is.
    let scale: [f64; 3] = std::array::from_fn(|k| if hi[k] > lo[k] { target[k] / (hi[k] - lo[k]) } else { 1.0 });
    let origin = [(lo[0] + hi[0]) / 2.0, lo[1], (lo[2] + hi[2]) / 2.0];
    for p in &mut raw.positions {
        let placed: [f64; 3] = std::array::from_fn(|k| (p[k] - origin[k]) * scale[k]);
        *p = Frame::YUp.to_z_up(placed);
    }
}

/// Reads one model in the dataset frame.
pub fn load_model(
    archive: &mut zip::ZipArchive<std::fs::File>,
    zip_path: &Path,
    model: &CatalogModel,
) -> Result<RawMesh> {
    let bytes = without_line_faces(&read_entry(archive, zip_path, &model.model)?);
    let mut raw =
        read_bytes(&bytes, Format::Obj).map_err(|e| Error::parse(zip_path, format!("{}: {e}", model.model)))?;
    to_dataset_frame(&mut raw, model);
    Ok(raw)
}

/// Some catalog OBJs write edges as 2-vertex `f` lines (lines, not faces, which the OBJ
/// reader refuses): they are dropped before reading, everything else is left to the reader.
fn without_line_faces(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len());
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        let mut tokens = line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty());
        let is_face = tokens.next() == Some(b"f".as_slice());
        if !(is_face && tokens.count() < 3) {
            out.extend_from_slice(line);
        }
    }
    out
}

/// Shape name: "sh3d-<catalog>-<model folder or file stem>", lowercase.
fn shape_name(model: &CatalogModel) -> String {
    let stem = Path::new(&model.model).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let clean = |s: &str| -> String {
        s.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect()
    };
    format!("sh3d-{}-{}", clean(&model.catalog), clean(&stem))
}

/// Imports the selected models of every catalog in `furniture_dir` into `out`: meshes/*.obj
/// and a manifest with every shape pending (run `preprocess` next).
pub fn import(furniture_dir: &Path, selection: &Selection, out: &Path, command: &str) -> Result<Manifest> {
    let source = Source {
        kind: "sweethome3d".into(),
        description: format!("{} ({})", furniture_dir.display(), selection.label()),
        command: command.into(),
    };
    let mut writer = DatasetWriter::create(out, &selection.label(), source)?;
    let mut used: BTreeMap<String, usize> = BTreeMap::new();
    for zip_path in catalog_files(furniture_dir)? {
        let models: Vec<CatalogModel> = read_catalog(&zip_path)?.into_iter().filter(|m| selection.matches(m)).collect();
        if models.is_empty() {
            continue;
        }
        let mut archive = open_zip(&zip_path)?;
        let file_name = zip_path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        for model in models {
            let mut name = shape_name(&model);
            let count = used.entry(name.clone()).or_insert(0);
            *count += 1;
            if *count > 1 {
                name = format!("{name}-{count}");
            }
            let origin = format!("{file_name}:/{}", model.model);
            // A model that cannot be read is listed as failed, with why; the others go on.
            let raw = match load_model(&mut archive, &zip_path, &model) {
                Ok(raw) => raw,
                Err(e) => {
                    let entry = writer.add_failed(name, origin, e.to_string());
                    entry.catalog_name = Some(model.name.clone());
                    entry.creator = Some(model.creator.clone());
                    entry.license = Some(model.license.clone());
                    continue;
                }
            };
            let comment = format!(
                "{} ({}), by {}. License: {}.\nFrom {file_name}:/{}, Z up, cm, front towards -Y.",
                model.name, model.id, model.creator, model.license, model.model
            );
            let entry = writer.add(name, &raw, &[], &comment, origin)?;
            entry.catalog_name = Some(model.name.clone());
            entry.creator = Some(model.creator.clone());
            entry.license = Some(model.license.clone());
            entry.size = Some([model.width, model.depth, model.height]);
        }
    }
    if writer.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "no model of {} matches {}",
            furniture_dir.display(),
            selection.label()
        )));
    }
    writer.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(name: &str, category: &str) -> CatalogModel {
        CatalogModel {
            catalog: "Test".into(),
            index: 1,
            id: "t#1".into(),
            name: name.into(),
            category: category.into(),
            model: "m/m.obj".into(),
            creator: "someone".into(),
            license: "CC0".into(),
            width: 40.0,
            depth: 50.0,
            height: 90.0,
            rotation: None,
        }
    }

    #[test]
    fn categories_by_catalog_name() {
        let chair = |n: &str| Category::Chair.matches(&model(n, "Living room"));
        assert!(chair("Chair") && chair("Armchair") && chair("Bar stool") && chair("Chair with cushion"));
        assert!(!chair("Class seat") && chair("Rattan armchair"));
        assert!(
            !chair("Deck chair") && !chair("Wheelchair") && !chair("Armchair ottoman") && !chair("Baby high chair")
        );
        assert!(!chair("Seat Leon") && !chair("Bench"));
        let table = |n: &str| Category::Table.matches(&model(n, "Living room"));
        assert!(table("Table") && table("Coffee table") && table("Desk") && table("Wooden desk"));
        assert!(!table("Desk lamp") && !table("Table fan") && !table("Bedside table") && !table("Table tennis bat"));
        let sofa = |n: &str| Category::Sofa.matches(&model(n, "Living room"));
        assert!(sofa("Sofa 3 seats") && sofa("Couch") && !sofa("Corner sofa"));
        assert!(Category::Car.matches(&model("Seat Leon", "Vehicles")));
        assert!(
            !Category::Car.matches(&model("City bus", "Vehicles")) && !Category::Car.matches(&model("Car", "Toys"))
        );
        assert!(Selection::Names(vec!["osaka".into()]).matches(&model("Osaka chair", "Living room")));
    }

    #[test]
    fn two_vertex_faces_are_dropped_and_nothing_else() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 2 3\nf  2 3 \r\nvn 0 0 1\nf 1/1 2/2 3/3";
        assert_eq!(without_line_faces(obj), b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nvn 0 0 1\nf 1/1 2/2 3/3".to_vec());
    }

    #[test]
    fn catalog_entries_with_rotation_and_license_fallback() {
        let text = b"license=Public domain\nname#1=Chair\nmodel#1=/a/chair.obj\ncreator#1=Me\nwidth#1=40\ndepth#1=50\n\
                     height#1=90\nmodelRotation#1=0 0 -1 0 1 0 1 0 0\nname#2=Table\nmodel#2=/b/t.obj\nwidth#2=1\n\
                     depth#2=2\nheight#2=3\nlicense#2=CC-BY\n";
        let models = parse_catalog(&properties::parse(text), "Cat").unwrap();
        assert_eq!(models.len(), 2);
        assert_eq!(models[0].license, "Public domain");
        assert_eq!(models[1].license, "CC-BY");
        assert_eq!(models[0].model, "a/chair.obj");
        assert_eq!(models[0].rotation, Some([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]));
        assert_eq!(shape_name(&models[0]), "sh3d-cat-chair");
        let bad = parse_catalog(&properties::parse(b"name#1=X\nmodel#1=m.obj\nwidth#1=abc\n"), "C");
        assert!(bad.unwrap_err().contains("width#1"));
    }

    #[test]
    fn placement_matches_catalog_size_rotation_and_frame() {
        // A box 2 x 1 x 4 (x, y, z) in model units, rotated by x' = -z, z' = x: 4 wide, 1 high,
        // 2 deep; stretched to 40 x 90 x 50 cm; then Z up with the front at -Y.
        let mut raw = RawMesh {
            positions: (0..8)
                .map(|i| [2.0 * (i & 1) as f64, ((i >> 1) & 1) as f64, 4.0 * (i >> 2) as f64 + 10.0])
                .collect(),
            polygons: vec![],
        };
        let mut m = model("Chair", "x");
        m.rotation = Some([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]);
        to_dataset_frame(&mut raw, &m);
        let (lo, hi) = bounding_box(&raw.positions).unwrap();
        assert_eq!(lo, [-20.0, -25.0, 0.0]);
        assert_eq!(hi, [20.0, 25.0, 90.0]);
        // x' = -z: the corners at the smaller z end at +X; z' = x: those at x = 2 are at the
        // front (+Z in Sweet Home 3D), so at -Y here.
        for (i, p) in raw.positions.iter().enumerate() {
            assert_eq!(p[0] > 0.0, i >> 2 == 0, "corner {i} at {p:?}");
            assert_eq!(p[1] < 0.0, i & 1 == 1, "corner {i} at {p:?}");
        }
    }
}
