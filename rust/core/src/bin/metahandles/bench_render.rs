//! `metahandles bench-render`: time of the soft silhouette (forward, and forward + backward
//! through candle's autograd) on real meshes from the authors' random views, at their settings.

use candle_core::{Device, Tensor, Var};
use clap::Args as ClapArgs;
use metahandles::render::{Camera, SoftRasterizer};
use metahandles::Result;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(ClapArgs)]
pub struct Args {
    /// Meshes to render (normalized into the unit sphere as for training).
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Split every face into 4 this many times first (to reach larger face counts).
    #[arg(long, default_value_t = 0)]
    subdivide: usize,
    /// Timed views per mesh (after 2 warm-up views).
    #[arg(long, default_value_t = 20)]
    runs: usize,
    #[arg(long, default_value_t = 128)]
    size: usize,
}

pub fn run(args: Args) -> Result<()> {
    let r = SoftRasterizer { size: args.size, ..SoftRasterizer::default() };
    println!(
        "threads={} size={} sigma={} faces_per_pixel={}",
        rayon::current_num_threads(),
        r.size,
        r.sigma,
        r.faces_per_pixel
    );
    println!("{:<28} {:>8} {:>8} {:>12} {:>12} {:>18}", "mesh", "verts", "faces", "fwd ms", "fwd+bwd ms", "digest");
    for path in &args.meshes {
        let m = metahandles::mesh::load(path)?.mesh;
        let (mut v, mut f) = (m.vertices, m.faces);
        for _ in 0..args.subdivide {
            (v, f) = subdivide(&v, &f);
        }
        let faces: Arc<Vec<[u32; 3]>> = Arc::new(f.iter().map(|t| t.map(|i| i as u32)).collect());
        let flat: Vec<f32> = v.iter().flat_map(|p| p.map(|x| x as f32)).collect();
        let var = Var::from_tensor(&Tensor::from_vec(flat, (v.len(), 3), &Device::Cpu)?)?;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (mut fwd, mut both) = (Vec::new(), Vec::new());
        let mut digest = Digest::default();
        for i in 0..args.runs + 2 {
            let cam = Camera::random(&mut rng);
            let t0 = Instant::now();
            let alpha = r.silhouette(var.as_tensor(), &faces, &cam)?;
            let t1 = Instant::now();
            // a loss that weighs every pixel, so every fragment's gradient is computed
            let grads = (alpha.sqr()?.sum_all()?).backward()?;
            let t2 = Instant::now();
            let grad = grads.get(var.as_tensor()).expect("the vertices are a leaf of the graph");
            digest.add(&alpha.flatten_all()?.to_vec1::<f32>()?);
            digest.add(&grad.flatten_all()?.to_vec1::<f32>()?);
            if i >= 2 {
                fwd.push((t1 - t0).as_secs_f64() * 1e3);
                both.push((t2 - t0).as_secs_f64() * 1e3);
            }
        }
        let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let name = if args.subdivide > 0 { format!("{name} (x4^{})", args.subdivide) } else { name };
        println!(
            "{:<28} {:>8} {:>8} {:>12.2} {:>12.2} {:>18}",
            name,
            v.len(),
            f.len(),
            median(&mut fwd),
            median(&mut both),
            format!("{:016x}", digest.0)
        );
    }
    println!("(median over {} random views; the sqr-sum loss and candle's graph are in fwd+bwd)", args.runs);
    println!("(digest: FNV-1a of every view's silhouette and vertex gradient bits; equal across builds = same output)");
    Ok(())
}

/// FNV-1a over f32 bit patterns: a cheap fingerprint to compare builds' outputs exactly.
struct Digest(u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn add(&mut self, values: &[f32]) {
        for b in values.iter().flat_map(|x| x.to_bits().to_le_bytes()) {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    x.get(x.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Each triangle into four through its edge midpoints (shared midpoints made once).
fn subdivide(v: &[[f64; 3]], f: &[[usize; 3]]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut v = v.to_vec();
    let mut mid = std::collections::HashMap::new();
    let mut out = Vec::with_capacity(f.len() * 4);
    for t in f {
        let m: [usize; 3] = std::array::from_fn(|e| {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(std::array::from_fn(|k| (v[a][k] + v[b][k]) / 2.0));
                v.len() - 1
            })
        });
        out.extend([[t[0], m[0], m[2]], [m[0], t[1], m[1]], [m[2], m[1], t[2]], [m[0], m[1], m[2]]]);
    }
    (v, out)
}
