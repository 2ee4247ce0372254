//! Procedural tables (cm, floor at z = 0, centred on the Z axis, long side along X). Parameters:
//! - top: `top_width` (X), `top_depth` (Y), `top_thickness`, `top_round` (0: rectangle,
//!   1: ellipse of those diameters); its top is at `height` = leg_length cos(splay) + top_thickness;
//! - legs: `leg_count` (4 at the corners, 6 with two more at x = 0 on long rectangular tables),
//!   `leg_length` (along the leg), `leg_thickness`, `leg_splay` (degrees, outwards), `leg_inset`
//!   (from the top's edge, for rectangles; round tops set the legs at 45 degrees), `leg_round`;
//! - `apron` (0/1): rails of height `apron_height` under a rectangular top, between the legs.

use super::builder::MeshBuilder;
use super::{chance, uniform, Params};
use rand_chacha::ChaCha8Rng;

/// Thickness of the apron's rails (cm).
const APRON_THICKNESS: f64 = 2.0;

pub fn sample(rng: &mut ChaCha8Rng) -> Params {
    let mut p = Params::new();
    let round = chance(rng, 0.25);
    let width = uniform(rng, 70.0, 200.0);
    let depth = if round && chance(rng, 0.5) { width } else { uniform(rng, 50.0, width.min(110.0)) };
    let mut set = |k: &str, v: f64| {
        p.insert(k.to_string(), v);
    };
    set("top_round", if round { 1.0 } else { 0.0 });
    set("top_width", width);
    set("top_depth", depth);
    set("top_thickness", uniform(rng, 2.0, 7.0));
    set("leg_count", if !round && width > 150.0 && chance(rng, 0.5) { 6.0 } else { 4.0 });
    set("leg_length", uniform(rng, 60.0, 76.0));
    set("leg_thickness", uniform(rng, 3.0, 10.0));
    set("leg_splay", if chance(rng, 0.5) { 0.0 } else { uniform(rng, 0.0, 10.0) });
    set("leg_inset", uniform(rng, 2.0, 12.0));
    set("leg_round", if chance(rng, 0.5) { 1.0 } else { 0.0 });
    let apron = !round && chance(rng, 0.5);
    set("apron", if apron { 1.0 } else { 0.0 });
    set("apron_height", if apron { uniform(rng, 5.0, 12.0) } else { 0.0 });
    let height = p["leg_length"] * p["leg_splay"].to_radians().cos() + p["top_thickness"];
    p.insert("height".into(), height);
    p
}

pub fn build(p: &Params, b: &mut MeshBuilder) {
    let splay = p["leg_splay"].to_radians();
    let bottom = p["leg_length"] * splay.cos();
    top(p, b, bottom);
    let attach = leg_attachments(p);
    b.splayed_legs(&attach, bottom, p["leg_length"], splay, p["leg_thickness"], p["leg_round"] == 1.0);
    if p["apron"] == 1.0 && p["top_round"] != 1.0 {
        apron(p, b, bottom, attach[0]);
    }
}

/// The top, its underside at `bottom`: a box, or an elliptic slab when `top_round` is 1.
pub fn top(p: &Params, b: &mut MeshBuilder, bottom: f64) {
    let (w, d, t) = (p["top_width"], p["top_depth"], p["top_thickness"]);
    if p["top_round"] == 1.0 {
        b.elliptic_cylinder(
            "top",
            [0.0, 0.0, bottom],
            [0.0, 0.0, bottom + t],
            [w / 2.0, 0.0, 0.0],
            [0.0, d / 2.0, 0.0],
        );
    } else {
        b.aligned_box("top", [-w / 2.0, -d / 2.0, bottom], [w / 2.0, d / 2.0, bottom + t]);
    }
}

/// Where the legs meet the top's underside: its corners less `leg_inset` and the leg's size
/// (on the diagonals for round tops), in the order front right, front left, rear right, rear
/// left, then the middles of the long sides when `leg_count` is 6.
pub fn leg_attachments(p: &Params) -> Vec<[f64; 2]> {
    let (w, d, lt, inset) = (p["top_width"], p["top_depth"], p["leg_thickness"], p["leg_inset"]);
    let (x, y) = if p["top_round"] == 1.0 {
        // On the diagonals, inside the ellipse by the leg's size.
        let c = std::f64::consts::FRAC_1_SQRT_2;
        (c * (w / 2.0 - inset - lt), c * (d / 2.0 - inset - lt))
    } else {
        (w / 2.0 - inset - lt / 2.0, d / 2.0 - inset - lt / 2.0)
    };
    let mut attach = vec![[x, -y], [-x, -y], [x, y], [-x, y]];
    if p["leg_count"] == 6.0 {
        attach.extend([[0.0, -y], [0.0, y]]);
    }
    attach
}

/// Rails `apron_height` tall under a rectangular top, between the legs; `front_right` is the
/// first of `leg_attachments`.
pub fn apron(p: &Params, b: &mut MeshBuilder, bottom: f64, front_right: [f64; 2]) {
    let lt = p["leg_thickness"];
    let [x, y] = [front_right[0], -front_right[1]];
    let (ah, at) = (p["apron_height"], APRON_THICKNESS);
    let (xi, yi) = (x - lt / 2.0, y - lt / 2.0);
    let (z0, z1) = (bottom - ah, bottom);
    b.aligned_box("apron_front", [-xi, -y - at / 2.0, z0], [xi, -y + at / 2.0, z1]);
    b.aligned_box("apron_back", [-xi, y - at / 2.0, z0], [xi, y + at / 2.0, z1]);
    b.aligned_box("apron_right", [x - at / 2.0, -yi, z0], [x + at / 2.0, yi, z1]);
    b.aligned_box("apron_left", [-x - at / 2.0, -yi, z0], [-x + at / 2.0, yi, z1]);
}
