//! Tables of the bases and heights that `table` lacks (cm, floor at z = 0, centred on the Z axis,
//! long side along X): coffee, side, dining and bar heights, with `height` the top's top. The top
//! is `table`'s (`top_width`, `top_depth`, `top_thickness`, `top_round`). Bases (`base`):
//! - 0, legs: `table`'s legs and apron, plus a tripod (`leg_count` 3 on round tops, one leg at
//!   the rear) and `stretcher` 1: bars between the legs (an H on rectangular tops, a cross or a
//!   star on round ones) or 2: a shelf (rectangular tops), its top at `stretcher_height`;
//! - 1, pedestal: one column `leg0` (round, diameter `leg_thickness`, length `leg_length`) on a
//!   foot `foot_thickness` high: `foot` 1, a disk of radius `foot_radius`, or 2, four square
//!   feet along the diagonals, their axes ending `foot_radius` from the column's;
//! - 2, trestle: two uprights `leg0`, `leg1` (`leg_thickness` along X, `leg_width` along Y,
//!   `leg_inset` in from the top's ends), each on a foot bar along Y (`foot` 3, `foot_radius` half
//!   its length, `foot_thickness` its height), joined by a stretcher along X at
//!   `stretcher_height`;
//! - 3, panel ends: two slabs `panel_*` (`leg_thickness` thick, `leg_inset` in from the top's
//!   edges) from the floor to the top, and with `modesty` 1 a rear panel `modesty_height` tall.
//!
//! Every key is present for every shape (0 where it does not apply), so that `build` reads them
//! all.

use super::builder::MeshBuilder;
use super::table;
use super::{chance, uniform, Params};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Thickness of a shelf, and of a rear modesty panel (cm).
const SHELF_THICKNESS: f64 = 2.0;
const MODESTY_THICKNESS: f64 = 1.8;

pub const LEGS: f64 = 0.0;
pub const PEDESTAL: f64 = 1.0;
pub const TRESTLE: f64 = 2.0;
pub const PANELS: f64 = 3.0;

/// Stretcher bars' section: a share of the legs' thickness, at least 2 cm.
pub fn stretcher_thickness(leg_thickness: f64) -> f64 {
    (0.6 * leg_thickness).max(2.0)
}

pub fn sample(rng: &mut ChaCha8Rng) -> Params {
    let mut p = Params::new();
    // Heights by use: coffee, side, dining, bar.
    let use_draw = rng.random::<f64>();
    let (h_lo, h_hi, w_lo, w_hi) = match use_draw {
        u if u < 0.3 => (38.0, 50.0, 60.0, 150.0),
        u if u < 0.45 => (50.0, 66.0, 40.0, 75.0),
        u if u < 0.8 => (70.0, 78.0, 70.0, 200.0),
        _ => (92.0, 108.0, 50.0, 140.0),
    };
    let base = match rng.random::<f64>() {
        b if b < 0.4 => LEGS,
        b if b < 0.65 => PEDESTAL,
        b if b < 0.8 => TRESTLE,
        _ => PANELS,
    };
    let round = if base == LEGS { chance(rng, 0.35) } else { base == PEDESTAL && chance(rng, 0.7) };
    // A pedestal carries a small top; trestles carry long ones.
    let width = match base {
        b if b == PEDESTAL => uniform(rng, 45.0, if h_lo > 90.0 { 80.0 } else { 110.0 }),
        b if b == TRESTLE => uniform(rng, 110.0, 240.0),
        _ => uniform(rng, w_lo, w_hi),
    };
    let depth = if round && chance(rng, 0.5) {
        width
    } else if base == PEDESTAL || width < 75.0 {
        uniform(rng, 0.7 * width, width)
    } else {
        uniform(rng, (0.4 * width).max(35.0), width.min(110.0))
    };
    let thickness = uniform(rng, 1.5, 7.0);
    let height = uniform(rng, h_lo, h_hi);
    let under = height - thickness;
    let short_side = width.min(depth);

    let mut set = |k: &str, v: f64| {
        p.insert(k.to_string(), v);
    };
    set("base", base);
    set("top_round", if round { 1.0 } else { 0.0 });
    set("top_width", width);
    set("top_depth", depth);
    set("top_thickness", thickness);
    set("height", height);
    // Every base sets the length and thickness of its supports.
    let (length, lt): (f64, f64);
    let (mut legs, mut lw, mut splay, mut inset, mut leg_round) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut stretcher, mut stretcher_height) = (0.0, 0.0);
    let (mut foot, mut foot_radius, mut foot_thickness) = (0.0, 0.0, 0.0);
    let (mut apron, mut apron_height, mut modesty, mut modesty_height) = (0.0, 0.0, 0.0, 0.0);
    match base {
        b if b == LEGS => {
            legs = if round && chance(rng, 0.3) {
                3.0
            } else if !round && width > 150.0 && chance(rng, 0.5) {
                6.0
            } else {
                4.0
            };
            lt = uniform(rng, 2.5, if h_lo > 90.0 { 6.0 } else { 10.0 });
            splay = if chance(rng, 0.5) { 0.0 } else { uniform(rng, 0.0, 12.0) };
            length = under / splay.to_radians().cos();
            inset = uniform(rng, 1.0, (0.15 * short_side).clamp(2.0, 12.0));
            leg_round = if chance(rng, 0.5) { 1.0 } else { 0.0 };
            stretcher = match rng.random::<f64>() {
                s if s < 0.45 => 0.0,
                s if s < 0.8 || round => 1.0,
                _ => 2.0,
            };
            if stretcher > 0.0 {
                stretcher_height = uniform(rng, 6.0, 0.45 * under);
            }
            if !round && chance(rng, 0.4) {
                apron = 1.0;
                apron_height = uniform(rng, 5.0, 12.0);
            }
        }
        b if b == PEDESTAL => {
            legs = 1.0;
            lt = uniform(rng, 5.0, 16.0);
            leg_round = 1.0;
            foot = if chance(rng, 0.5) { 1.0 } else { 2.0 };
            foot_thickness = if foot == 1.0 { uniform(rng, 1.5, 5.0) } else { uniform(rng, 3.0, 7.0) };
            foot_radius = uniform(rng, 0.3, 0.48) * short_side;
            // Taller tables stand on wider feet.
            foot_radius = foot_radius.max(lt / 2.0 + 8.0).max(0.22 * height);
            length = under - foot_thickness;
        }
        b if b == TRESTLE => {
            legs = 2.0;
            lt = uniform(rng, 4.0, 10.0);
            lw = uniform(rng, 8.0, 20.0);
            inset = uniform(rng, 5.0, 25.0);
            foot = 3.0;
            foot_thickness = uniform(rng, 4.0, 9.0);
            foot_radius = uniform(rng, 0.35, 0.48) * depth;
            length = under - foot_thickness;
            stretcher = 1.0;
            stretcher_height = uniform(rng, foot_thickness + 8.0, 0.6 * under);
        }
        _ => {
            lt = uniform(rng, 1.8, 5.0);
            length = under;
            inset = uniform(rng, 0.0, 6.0);
            if chance(rng, 0.5) {
                modesty = 1.0;
                modesty_height = uniform(rng, 12.0, 0.6 * under);
            }
        }
    }
    for (k, v) in [
        ("leg_count", legs),
        ("leg_length", length),
        ("leg_thickness", lt),
        ("leg_width", lw),
        ("leg_splay", splay),
        ("leg_inset", inset),
        ("leg_round", leg_round),
        ("stretcher", stretcher),
        ("stretcher_height", stretcher_height),
        ("foot", foot),
        ("foot_radius", foot_radius),
        ("foot_thickness", foot_thickness),
        ("apron", apron),
        ("apron_height", apron_height),
        ("modesty", modesty),
        ("modesty_height", modesty_height),
    ] {
        set(k, v);
    }
    p
}

pub fn build(p: &Params, b: &mut MeshBuilder) {
    let bottom = p["height"] - p["top_thickness"];
    table::top(p, b, bottom);
    match p["base"] {
        base if base == LEGS => legs(p, b, bottom),
        base if base == PEDESTAL => pedestal(p, b, bottom),
        base if base == TRESTLE => trestle(p, b, bottom),
        _ => panels(p, b, bottom),
    }
}

fn legs(p: &Params, b: &mut MeshBuilder, bottom: f64) {
    let (w, d) = (p["top_width"], p["top_depth"]);
    let splay = p["leg_splay"].to_radians();
    let (lt, inset) = (p["leg_thickness"], p["leg_inset"]);
    let round = p["top_round"] == 1.0;
    let attach = if p["leg_count"] == 3.0 {
        // On the ellipse at 90, 210 and 330 degrees, inside it by the leg's size.
        let (a, c) = (w / 2.0 - inset - lt, d / 2.0 - inset - lt);
        let s = 3f64.sqrt() / 2.0;
        vec![[s * a, -c / 2.0], [-s * a, -c / 2.0], [0.0, c]]
    } else {
        table::leg_attachments(p)
    };
    b.splayed_legs(&attach, bottom, p["leg_length"], splay, lt, p["leg_round"] == 1.0);
    if p["apron"] == 1.0 {
        table::apron(p, b, bottom, attach[0]);
    }
    let z = p["stretcher_height"];
    // Where a leg's axis passes height z: it leans outwards from its attachment point.
    let at = |a: [f64; 2]| {
        let r = a[0].hypot(a[1]);
        let out = (bottom - z) * splay.tan() / r;
        [a[0] * (1.0 + out), a[1] * (1.0 + out), z]
    };
    let st = stretcher_thickness(lt);
    if p["stretcher"] == 1.0 {
        let bar_z = z - st / 2.0;
        let mut bar =
            |name: &str, a: [f64; 3], c: [f64; 3]| b.square_bar(name, [a[0], a[1], bar_z], [c[0], c[1], bar_z], st);
        if p["leg_count"] == 3.0 {
            for (i, a) in attach.iter().enumerate() {
                bar(&format!("stretcher{i}"), at(*a), [0.0, 0.0, z]);
            }
        } else if round {
            bar("stretcher0", at(attach[0]), at(attach[3]));
            bar("stretcher1", at(attach[1]), at(attach[2]));
        } else {
            let (right, left) = ((at(attach[0]), at(attach[2])), (at(attach[1]), at(attach[3])));
            bar("stretcher_right", right.0, right.1);
            bar("stretcher_left", left.0, left.1);
            bar("stretcher_middle", [right.0[0], 0.0, z], [left.0[0], 0.0, z]);
        }
    } else if p["stretcher"] == 2.0 {
        let corner = at(attach[0]);
        b.aligned_box("shelf", [-corner[0], -corner[1].abs(), z - SHELF_THICKNESS], [corner[0], corner[1].abs(), z]);
    }
}

fn pedestal(p: &Params, b: &mut MeshBuilder, bottom: f64) {
    let (r, ft) = (p["foot_radius"], p["foot_thickness"]);
    b.cylinder("leg0", [0.0, 0.0, ft], [0.0, 0.0, bottom], p["leg_thickness"] / 2.0);
    if p["foot"] == 1.0 {
        b.cylinder("foot", [0.0, 0.0, 0.0], [0.0, 0.0, ft], r);
        return;
    }
    // Square bars ft thick: their sides stay vertical and horizontal (the ring frame of an axis in
    // the floor's plane has Z as its second vector).
    let c = std::f64::consts::FRAC_1_SQRT_2;
    for (i, (sx, sy)) in [(1.0, -1.0), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].into_iter().enumerate() {
        let end = [sx * c * r, sy * c * r, ft / 2.0];
        b.square_bar(&format!("foot{i}"), [0.0, 0.0, ft / 2.0], end, ft);
    }
}

fn trestle(p: &Params, b: &mut MeshBuilder, bottom: f64) {
    let (w, lt, lw) = (p["top_width"], p["leg_thickness"], p["leg_width"]);
    let (r, ft) = (p["foot_radius"], p["foot_thickness"]);
    let x = w / 2.0 - p["leg_inset"] - lt / 2.0;
    for (i, s) in [1.0, -1.0].into_iter().enumerate() {
        let xc = s * x;
        b.aligned_box(&format!("leg{i}"), [xc - lt / 2.0, -lw / 2.0, ft], [xc + lt / 2.0, lw / 2.0, bottom]);
        b.aligned_box(&format!("foot{i}"), [xc - lt / 2.0, -r, 0.0], [xc + lt / 2.0, r, ft]);
    }
    let st = stretcher_thickness(lt);
    let z = p["stretcher_height"] - st / 2.0;
    b.square_bar("stretcher", [x, 0.0, z], [-x, 0.0, z], st);
}

fn panels(p: &Params, b: &mut MeshBuilder, bottom: f64) {
    let (w, d, lt, inset) = (p["top_width"], p["top_depth"], p["leg_thickness"], p["leg_inset"]);
    let (x, y) = (w / 2.0 - inset - lt / 2.0, d / 2.0 - inset);
    b.aligned_box("panel_right", [x - lt / 2.0, -y, 0.0], [x + lt / 2.0, y, bottom]);
    b.aligned_box("panel_left", [-x - lt / 2.0, -y, 0.0], [-x + lt / 2.0, y, bottom]);
    if p["modesty"] == 1.0 {
        let (xi, h) = (x - lt / 2.0, p["modesty_height"]);
        b.aligned_box("modesty", [-xi, y - MODESTY_THICKNESS, bottom - h], [xi, y, bottom]);
    }
}
