//! Procedural chairs (cm, floor at z = 0, seat centred on the Z axis, front towards -Y). Every
//! parameter is recorded, and the geometry is built so that each one can be measured back from
//! the parts (see the tests):
//! - legs: `leg_count` (3: two front, one rear centre; 4: corners), `leg_length` (along the
//!   leg), `leg_thickness`, `leg_splay` (degrees from vertical, outwards), `leg_round`;
//! - seat: `seat_width` (X), `seat_depth` (Y), `seat_thickness`; its top is at
//!   `seat_height` = leg_length cos(splay) + seat_thickness;
//! - back (none when `back_height` = 0: a stool): `back_height` and `back_thickness` of its
//!   panel or posts, `back_tilt` (degrees, leaning rearwards about the seat's rear top edge),
//!   `back_slats` (0: a solid panel; else posts, a top rail and that many vertical slats);
//! - arms: `arms` (0/1), `arm_height` (armrest top above the seat top), `arm_thickness`.

use super::builder::MeshBuilder;
use super::{chance, uniform, Params};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

pub fn sample(rng: &mut ChaCha8Rng) -> Params {
    let mut p = Params::new();
    let mut set = |k: &str, v: f64| {
        p.insert(k.to_string(), v);
    };
    set("seat_width", uniform(rng, 38.0, 56.0));
    set("seat_depth", uniform(rng, 36.0, 52.0));
    set("seat_thickness", uniform(rng, 2.0, 8.0));
    set("leg_count", if chance(rng, 0.8) { 4.0 } else { 3.0 });
    set("leg_length", uniform(rng, 35.0, 50.0));
    set("leg_thickness", uniform(rng, 2.5, 6.0));
    set("leg_splay", if chance(rng, 0.4) { 0.0 } else { uniform(rng, 0.0, 12.0) });
    set("leg_round", if chance(rng, 0.5) { 1.0 } else { 0.0 });
    let stool = chance(rng, 0.15);
    set("back_height", if stool { 0.0 } else { uniform(rng, 20.0, 55.0) });
    set("back_tilt", if stool { 0.0 } else { uniform(rng, 0.0, 20.0) });
    set("back_thickness", uniform(rng, 2.0, 5.0));
    set(
        "back_slats",
        if stool || chance(rng, 0.4) { 0.0 } else { (2 + (rng.random::<f64>() * 5.0) as usize).min(6) as f64 },
    );
    let arms = !stool && chance(rng, 0.3);
    set("arms", if arms { 1.0 } else { 0.0 });
    set("arm_height", if arms { uniform(rng, 16.0, 28.0) } else { 0.0 });
    set("arm_thickness", if arms { uniform(rng, 3.0, 6.0) } else { 0.0 });
    let seat_height = p["leg_length"] * p["leg_splay"].to_radians().cos() + p["seat_thickness"];
    p.insert("seat_height".into(), seat_height);
    p
}

/// Inset of the legs from the seat's edges (cm).
const LEG_INSET: f64 = 1.5;
/// Width of the back's posts and slats, height of its top rail (cm).
const POST_WIDTH: f64 = 3.0;
const RAIL_HEIGHT: f64 = 6.0;

pub fn build(p: &Params, b: &mut MeshBuilder) {
    let (w, d, t) = (p["seat_width"], p["seat_depth"], p["seat_thickness"]);
    let splay = p["leg_splay"].to_radians();
    let (length, lt) = (p["leg_length"], p["leg_thickness"]);
    let bottom = length * splay.cos();
    let top = bottom + t;
    b.aligned_box("seat", [-w / 2.0, -d / 2.0, bottom], [w / 2.0, d / 2.0, top]);

    let (x, y) = (w / 2.0 - LEG_INSET - lt / 2.0, d / 2.0 - LEG_INSET - lt / 2.0);
    let attach: Vec<[f64; 2]> = if p["leg_count"] == 3.0 {
        vec![[x, -y], [-x, -y], [0.0, y]]
    } else {
        vec![[x, -y], [-x, -y], [x, y], [-x, y]]
    };
    b.splayed_legs(&attach, bottom, length, splay, lt, p["leg_round"] == 1.0);

    let height = p["back_height"];
    if height > 0.0 {
        back(p, b, top);
    }
    if p["arms"] == 1.0 {
        let (ah, at) = (p["arm_height"], p["arm_thickness"]);
        for (side, s) in [("right", 1.0), ("left", -1.0)] {
            let xc = s * (w / 2.0 - at / 2.0);
            b.aligned_box(
                &format!("armrest_{side}"),
                [xc - at / 2.0, -d / 2.0 + 2.0, top + ah - at],
                [xc + at / 2.0, d / 2.0, top + ah],
            );
            let yf = -d / 2.0 + 2.0;
            b.aligned_box(
                &format!("arm_post_{side}"),
                [xc - at / 2.0, yf, top],
                [xc + at / 2.0, yf + at, top + ah - at],
            );
        }
    }
}

/// The back in its tilted frame: origin at the seat's rear top edge, `up` along its height,
/// `inward` towards the front, each piece a box given by (x range, height range) and the full
/// back thickness.
fn back(p: &Params, b: &mut MeshBuilder, seat_top: f64) {
    let (w, d, h, bt) = (p["seat_width"], p["seat_depth"], p["back_height"], p["back_thickness"]);
    let tilt = p["back_tilt"].to_radians();
    let up = [0.0, tilt.sin(), tilt.cos()];
    let inward = [0.0, -tilt.cos(), tilt.sin()];
    let origin = [0.0, d / 2.0, seat_top];
    let mut piece = |name: &str, x: [f64; 2], v: [f64; 2]| {
        let at = |k: usize, vv: f64, uu: f64| origin[k] + up[k] * vv + inward[k] * uu;
        let center = [(x[0] + x[1]) / 2.0, at(1, (v[0] + v[1]) / 2.0, bt / 2.0), at(2, (v[0] + v[1]) / 2.0, bt / 2.0)];
        let hv = (v[1] - v[0]) / 2.0;
        b.cuboid(
            name,
            center,
            [(x[1] - x[0]) / 2.0, 0.0, 0.0],
            [up[0] * hv, up[1] * hv, up[2] * hv],
            [inward[0] * bt / 2.0, inward[1] * bt / 2.0, inward[2] * bt / 2.0],
        );
    };
    let slats = p["back_slats"] as usize;
    if slats == 0 {
        piece("back_panel", [-w / 2.0, w / 2.0], [0.0, h]);
        return;
    }
    let xp = w / 2.0 - POST_WIDTH;
    piece("back_post_right", [xp, w / 2.0], [0.0, h]);
    piece("back_post_left", [-w / 2.0, -xp], [0.0, h]);
    piece("back_rail", [-xp, xp], [h - RAIL_HEIGHT, h]);
    // Slats evenly spaced between the posts (symmetric in X by construction).
    let gap = (2.0 * xp - slats as f64 * POST_WIDTH) / (slats as f64 + 1.0);
    for k in 0..slats {
        let x0 = -xp + gap + k as f64 * (gap + POST_WIDTH);
        piece(&format!("back_slat{k}"), [x0, x0 + POST_WIDTH], [0.0, h - RAIL_HEIGHT]);
    }
}
