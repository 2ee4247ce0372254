//! The generator's shapes have the parameters they claim: each one is measured back from the
//! parts' vertices.

use metahandles::geometry::{norm, sub};
use metahandles::synth::*;

fn part_vertices(shape: &SynthShape, prefix: &str) -> Vec<Vec<[f64; 3]>> {
    shape
        .parts
        .iter()
        .filter(|p| p.name.starts_with(prefix))
        .map(|p| {
            let mut ids: Vec<usize> = shape.mesh.polygons[p.polygons.clone()].iter().flatten().copied().collect();
            ids.sort_unstable();
            ids.dedup();
            ids.into_iter().map(|i| shape.mesh.positions[i]).collect()
        })
        .collect()
}

fn extent(points: &[[f64; 3]], k: usize) -> (f64, f64) {
    points.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(p[k]), hi.max(p[k])))
}

fn centroid(points: &[[f64; 3]]) -> [f64; 3] {
    let n = points.len() as f64;
    std::array::from_fn(|k| points.iter().map(|p| p[k]).sum::<f64>() / n)
}

/// A leg's length and splay (degrees): its axis is the principal direction of its vertices
/// (exact for a symmetric bar or cylinder), its length their extent along it.
fn leg_axis(points: &[[f64; 3]]) -> (f64, f64) {
    let c = centroid(points);
    let d: Vec<[f64; 3]> = points.iter().map(|p| sub(*p, c)).collect();
    let cov: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| d.iter().map(|p| p[i] * p[j]).sum()));
    let mut axis = [0.0, 0.0, 1.0];
    for _ in 0..500 {
        let next: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| cov[i][j] * axis[j]).sum());
        axis = std::array::from_fn(|k| next[k] / norm(next));
    }
    let along: Vec<f64> = d.iter().map(|p| p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2]).collect();
    let length = along.iter().copied().fold(f64::MIN, f64::max) - along.iter().copied().fold(f64::MAX, f64::min);
    (length, axis[2].abs().min(1.0).acos().to_degrees())
}

fn assert_close(measured: f64, claimed: f64, what: &str) {
    assert!((measured - claimed).abs() < 1e-9, "{what}: measured {measured}, claimed {claimed}");
}

fn assert_mirror_symmetric(shape: &SynthShape) {
    let v = &shape.mesh.positions;
    for p in v {
        let best =
            v.iter().map(|q| (q[0] + p[0]).abs() + (q[1] - p[1]).abs() + (q[2] - p[2]).abs()).fold(f64::MAX, f64::min);
        assert!(best < 1e-9, "the mirror image of {p:?} is not a vertex");
    }
}

fn check_legs(shape: &SynthShape, p: &Params) {
    let legs = part_vertices(shape, "leg");
    assert_eq!(legs.len() as f64, p["leg_count"]);
    for leg in &legs {
        let (length, splay) = leg_axis(leg);
        assert_close(length, p["leg_length"], "leg length");
        assert!((splay - p["leg_splay"]).abs() < 1e-6, "splay {splay} vs {}", p["leg_splay"]);
        if p["leg_round"] == 1.0 {
            // Rings of 12 vertices.
            assert_eq!(leg.len() % 12, 0);
        }
    }
}

#[test]
fn chairs_have_the_parameters_they_claim() {
    let (mut stools, mut slatted, mut armed, mut three_legged) = (0, 0, 0, 0);
    for index in 0..60 {
        let shape = generate(Kind::Chair, 3, index);
        let p = shape.params.clone();
        check_legs(&shape, &p);
        let seat = &part_vertices(&shape, "seat")[0];
        assert_close(extent(seat, 0).1 - extent(seat, 0).0, p["seat_width"], "seat width");
        assert_close(extent(seat, 1).1 - extent(seat, 1).0, p["seat_depth"], "seat depth");
        assert_close(extent(seat, 2).1 - extent(seat, 2).0, p["seat_thickness"], "seat thickness");
        let top = extent(seat, 2).1;
        assert_close(top, p["seat_height"], "seat height");
        let back: Vec<[f64; 3]> = part_vertices(&shape, "back").concat();
        if p["back_height"] == 0.0 {
            assert!(back.is_empty());
            stools += 1;
        } else {
            // The rear top edge of the back: H sin(tilt) behind the seat, H cos(tilt) (plus the
            // thickness' share) above it.
            let dy = extent(&back, 1).1 - p["seat_depth"] / 2.0;
            let dz = extent(&back, 2).1 - top - p["back_thickness"] * p["back_tilt"].to_radians().sin();
            assert_close(dy.hypot(dz), p["back_height"], "back height");
            assert!((dy.atan2(dz).to_degrees() - p["back_tilt"]).abs() < 1e-6, "back tilt");
            let slats = part_vertices(&shape, "back_slat").len();
            assert_eq!(slats as f64, p["back_slats"]);
            slatted += usize::from(slats > 0);
        }
        let arms = part_vertices(&shape, "armrest");
        if p["arms"] == 1.0 {
            assert_eq!(arms.len(), 2);
            assert_close(extent(&arms[0], 2).1 - top, p["arm_height"], "arm height");
            armed += 1;
        } else {
            assert!(arms.is_empty());
        }
        three_legged += usize::from(p["leg_count"] == 3.0);
        assert_mirror_symmetric(&shape);
        assert!(extent(&shape.mesh.positions, 2).0 > -p["leg_thickness"], "stands on the floor");
    }
    // The sample covers every variant.
    assert!(stools > 0 && slatted > 0 && armed > 0 && three_legged > 0, "{stools} {slatted} {armed} {three_legged}");
}

#[test]
fn tables_have_the_parameters_they_claim() {
    let (mut round, mut aprons, mut six) = (0, 0, 0);
    for index in 0..60 {
        let shape = generate(Kind::Table, 5, index);
        let p = shape.params.clone();
        check_legs(&shape, &p);
        let top = &part_vertices(&shape, "top")[0];
        let (x0, x1) = extent(top, 0);
        let (y0, y1) = extent(top, 1);
        if p["top_round"] == 1.0 {
            // The polygon's vertices include the ellipse's ends on both axes.
            round += 1;
        }
        assert_close(x1 - x0, p["top_width"], "top width");
        assert_close(y1 - y0, p["top_depth"], "top depth");
        assert_close(extent(top, 2).1, p["height"], "height");
        assert_close(extent(top, 2).1 - extent(top, 2).0, p["top_thickness"], "top thickness");
        let apron = part_vertices(&shape, "apron");
        if p["apron"] == 1.0 {
            assert_eq!(apron.len(), 4);
            let a = apron.concat();
            assert_close(extent(&a, 2).1 - extent(&a, 2).0, p["apron_height"], "apron height");
            aprons += 1;
        } else {
            assert!(apron.is_empty());
        }
        six += usize::from(p["leg_count"] == 6.0);
        assert_mirror_symmetric(&shape);
    }
    assert!(round > 0 && aprons > 0 && six > 0, "{round} {aprons} {six}");
}

#[test]
fn shapes_are_deterministic_and_independent_of_the_count() {
    let a = generate(Kind::Chair, 9, 17);
    let b = generate(Kind::Chair, 9, 17);
    assert_eq!(a.mesh, b.mesh);
    assert_eq!(a.params, b.params);
    assert_ne!(generate(Kind::Chair, 9, 18).params, a.params);
    assert_ne!(generate(Kind::Chair, 10, 17).params, a.params);
    // Rebuilding from the recorded parameters gives the same mesh.
    assert_eq!(build(Kind::Chair, a.params.clone()).mesh, a.mesh);
}

/// Upright slabs (trestle uprights, panel ends): their size along X and Y, their top at `top`.
fn check_slabs(slabs: &[Vec<[f64; 3]>], what: &str, size_xy: [f64; 2], top: f64) {
    for slab in slabs {
        let (x, y, z) = (extent(slab, 0), extent(slab, 1), extent(slab, 2));
        assert_close(x.1 - x.0, size_xy[0], &format!("{what} thickness"));
        assert_close(y.1 - y.0, size_xy[1], &format!("{what} depth"));
        assert_close(z.1, top, &format!("{what} under the top"));
    }
}

#[test]
fn varied_tables_have_the_parameters_they_claim() {
    use metahandles::synth::table_varied::{stretcher_thickness, LEGS, PANELS, PEDESTAL, TRESTLE};
    let mut seen = std::collections::BTreeSet::new();
    for index in 0..160 {
        let shape = generate(Kind::TableVaried, 7, index);
        let p = shape.params.clone();
        let (base, lt, h) = (p["base"], p["leg_thickness"], p["height"]);
        let top = &part_vertices(&shape, "top")[0];
        assert_close(extent(top, 0).1 - extent(top, 0).0, p["top_width"], "top width");
        assert_close(extent(top, 1).1 - extent(top, 1).0, p["top_depth"], "top depth");
        assert_close(extent(top, 2).1, h, "height");
        assert_close(extent(top, 2).1 - extent(top, 2).0, p["top_thickness"], "top thickness");
        let under = h - p["top_thickness"];
        let lowest = extent(&shape.mesh.positions, 2).0;
        let use_ = match h {
            h if h < 50.0 => "coffee",
            h if h < 66.0 => "side",
            h if h < 90.0 => "dining",
            _ => "bar",
        };
        let mut variant = format!("{use_} base {base}");
        if base == LEGS {
            check_legs(&shape, &p);
            assert!(lowest <= 0.0 && lowest > -lt, "stands on the floor: {lowest}");
            let st = stretcher_thickness(lt);
            let z = p["stretcher_height"];
            if p["stretcher"] == 1.0 {
                let bars = part_vertices(&shape, "stretcher");
                let expected = if p["leg_count"] == 3.0 {
                    3
                } else if p["top_round"] == 1.0 {
                    2
                } else {
                    3
                };
                assert_eq!(bars.len(), expected);
                for bar in &bars {
                    // Horizontal bars whose top is at the stretcher height.
                    assert_close(extent(bar, 2).1, z, "stretcher height");
                    assert_close(extent(bar, 2).1 - extent(bar, 2).0, st, "stretcher thickness");
                }
            } else if p["stretcher"] == 2.0 {
                let shelf = &part_vertices(&shape, "shelf")[0];
                assert_close(extent(shelf, 2).1, z, "shelf height");
                // It reaches the legs' axes at its height, inside the legs' footprint.
                let legs = part_vertices(&shape, "leg").concat();
                assert!(extent(shelf, 0).1 < extent(&legs, 0).1 && extent(shelf, 0).1 > 0.0);
            } else {
                assert!(part_vertices(&shape, "stretcher").is_empty() && part_vertices(&shape, "shelf").is_empty());
            }
            variant += &format!(" legs {} stretcher {}", p["leg_count"], p["stretcher"]);
        } else {
            assert_close(lowest, 0.0, "stands on the floor");
        }
        if base == PEDESTAL {
            let column = &part_vertices(&shape, "leg")[0];
            assert_close(extent(column, 2).1 - extent(column, 2).0, p["leg_length"], "column length");
            assert_close(extent(column, 0).1 - extent(column, 0).0, lt, "column diameter");
            assert_close(extent(column, 2).1, under, "column under the top");
            let feet = part_vertices(&shape, "foot").concat();
            assert_close(extent(&feet, 2).1, p["foot_thickness"], "foot thickness");
            // A disk reaches its radius on X; diagonal feet reach it on the diagonal.
            let reach = feet.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
            if p["foot"] == 1.0 {
                assert_close(extent(&feet, 0).1, p["foot_radius"], "disk radius");
            } else {
                assert_eq!(part_vertices(&shape, "foot").len(), 4);
                // The end faces' outer corners: half the foot's width beside its axis' end.
                assert_close(reach, p["foot_radius"].hypot(p["foot_thickness"] / 2.0), "feet's reach");
            }
            variant += &format!(" foot {}", p["foot"]);
        }
        if base == TRESTLE {
            let uprights = part_vertices(&shape, "leg");
            assert_eq!(uprights.len(), 2);
            check_slabs(&uprights, "upright", [lt, p["leg_width"]], under);
            for u in &uprights {
                let z = extent(u, 2);
                assert_close(z.1 - z.0, p["leg_length"], "upright length");
            }
            assert_close(extent(&uprights.concat(), 0).1, p["top_width"] / 2.0 - p["leg_inset"], "upright inset");
            let feet = part_vertices(&shape, "foot").concat();
            assert_close(extent(&feet, 1).1, p["foot_radius"], "foot half length");
            assert_close(extent(&feet, 2).1, p["foot_thickness"], "foot height");
            let bar = &part_vertices(&shape, "stretcher")[0];
            assert_close(extent(bar, 2).1, p["stretcher_height"], "stretcher height");
        }
        if base == PANELS {
            let panels = part_vertices(&shape, "panel");
            assert_eq!(panels.len(), 2);
            check_slabs(&panels, "panel", [lt, p["top_depth"] - 2.0 * p["leg_inset"]], under);
            let modesty = part_vertices(&shape, "modesty");
            assert_eq!(modesty.len() as f64, p["modesty"]);
            if let Some(m) = modesty.first() {
                assert_close(extent(m, 2).1 - extent(m, 2).0, p["modesty_height"], "modesty height");
            }
            variant += &format!(" modesty {}", p["modesty"]);
        }
        assert_mirror_symmetric(&shape);
        // Rebuilding from the recorded parameters gives the same mesh.
        assert_eq!(build(Kind::TableVaried, p).mesh, shape.mesh);
        seen.insert(variant);
    }
    // The sample covers every use, base and variant.
    for want in [
        "coffee base 0",
        "side base 0",
        "dining base 0",
        "bar base 0",
        "base 0 legs 3 stretcher 1",
        "base 0 legs 4 stretcher 2",
        "base 0 legs 4 stretcher 0",
        "base 1 foot 1",
        "base 1 foot 2",
        "base 2",
        "base 3 modesty 1",
        "base 3 modesty 0",
    ] {
        assert!(seen.iter().any(|v| v.contains(want)), "no {want:?} among {seen:?}");
    }
}

#[test]
fn varied_tables_are_a_table_category_of_their_own_names() {
    assert_eq!(Kind::parse("table-varied"), Some(Kind::TableVaried));
    assert_eq!(Kind::TableVaried.category(), "table");
    assert_eq!(shape_name(Kind::TableVaried, 0, 3), "synth-table-varied-s0-00003");
}
