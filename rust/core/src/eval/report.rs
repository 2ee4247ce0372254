//! The evaluation as a markdown table, beside the undeformed baseline and the paper's chair
//! numbers (Tables 1-3 and S1 of DeepMetaHandles).

use super::EvalReport;
use std::fmt::Write;

/// The paper's chair results: CD x100, CotLap x10, COV %, MMD x100; Table S1 sp, cov, ortho, SVD.
// 6.28 is the paper's CD, not 2 pi
#[allow(clippy::approx_constant)]
pub const PAPER_CHAIR: [(&str, f64); 8] = [
    ("cd_x100", 6.28),
    ("cotlap_x10", 5.75),
    ("cov", 64.6),
    ("mmd_x100", 4.28),
    ("sparsity", 7.75),
    ("covariance", 1.32),
    ("orthogonality", 4.28),
    ("svd", 0.0002),
];

fn paper(key: &str) -> String {
    PAPER_CHAIR.iter().find(|(k, _)| *k == key).map_or("".into(), |(_, v)| format!("{v}"))
}

fn draws(n: usize) -> String {
    if n == 1 {
        "one draw".into()
    } else {
        format!("mean of {n} draws")
    }
}

pub fn markdown(r: &EvalReport) -> String {
    let t = &r.target_driven;
    let g = &r.generation;
    let d = &r.disentanglement;
    let mut s = String::new();
    let _ = writeln!(s, "### {} ({} held-out shapes)\n", r.model, r.test_shapes);
    if let Some((done, planned)) = r.trained {
        let snapshot = if done < planned { ": a snapshot of a run still training" } else { "" };
        let _ = writeln!(s, "Trained {done} of {planned} iterations{snapshot}.\n");
    }
    let _ = writeln!(s, "| metric | model | undeformed | paper (chair) |");
    let _ = writeln!(s, "|---|---|---|---|");
    let _ = writeln!(
        s,
        "| target-driven CD x100 ({} pairs) | {:.3} | {:.3} | {} |",
        t.pairs,
        t.cd_x100,
        t.cd_undeformed_x100,
        paper("cd_x100")
    );
    let _ = writeln!(s, "| CD ratio model / undeformed | {:.3} | 1 | |", t.cd_x100 / t.cd_undeformed_x100.max(1e-300));
    let _ = writeln!(s, "| CotLap x10 | {:.3} | 0 | {} |", t.cotlap_x10, paper("cotlap_x10"));
    let _ = writeln!(
        s,
        "| COV % ({} sources x {} variants vs {} shapes, {}) | {:.1} | {:.1} | {} |",
        g.sources,
        g.variants,
        g.references,
        draws(g.draws),
        g.cov,
        g.cov_undeformed,
        paper("cov")
    );
    let _ = writeln!(
        s,
        "| MMD x100 (one draw: {:.3} to {:.3}) | {:.3} | {:.3} | {} |",
        g.mmd_x100_spread.0,
        g.mmd_x100_spread.1,
        g.mmd_x100,
        g.mmd_undeformed_x100,
        paper("mmd_x100")
    );
    if let Some(x) = &g.sliders {
        let _ = writeln!(s, "| COV % (the {} sliders alone) | {:.1} | {:.1} | |", x.sliders, x.cov, g.cov_undeformed);
        let _ = writeln!(
            s,
            "| MMD x100 (the {} sliders alone) | {:.3} | {:.3} | |",
            x.sliders, x.mmd_x100, g.mmd_undeformed_x100
        );
    }
    let _ = writeln!(s, "| sparsity (S1) | {:.3} | | {} |", d.sparsity, paper("sparsity"));
    let _ = writeln!(s, "| covariance (S1) | {:.3} | | {} |", d.covariance, paper("covariance"));
    let _ = writeln!(s, "| orthogonality (S1) | {:.3} | | {} |", d.orthogonality, paper("orthogonality"));
    let _ = writeln!(s, "| SVD (S1) | {:.5} | | {} |", d.svd, paper("svd"));
    let _ = writeln!(s, "| mean abs(r) between handles' coefficients | {:.2} | | |", d.coefficient_correlation);
    groups(&mut s, r);
    slider_rule(&mut s, r);
    if !r.parameters.is_empty() {
        let _ = writeln!(s, "\n| generative parameter | best handle | correlation | runner-up abs(r) | pairs |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        for p in &r.parameters {
            let _ = writeln!(
                s,
                "| {} | {} | {:.2} | {:.2} | {} |",
                p.parameter, p.handle, p.correlation, p.second, p.pairs
            );
        }
    }
    let _ = writeln!(
        s,
        "\nWhat each handle does at the R end of its range, over held-out shapes (x across, y front to back, z up):\n"
    );
    let _ = writeln!(s, "| handle | range width | reads as | centroid x, y, z | spread | share x / y / z | shift | stretch | moved % | max move |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for (m, w) in r.motions.iter().zip(&r.range_widths) {
        let [x, y, z] = m.centroid;
        let [sx, sy, sz] = m.axis_share;
        let _ = writeln!(
            s,
            "| {} | {w:.3} | {} | {x:.2}, {y:.2}, {z:.2} | {:.2} | {sx:.2} / {sy:.2} / {sz:.2} | {:.2} | {:.2} | {:.0} | {:.3} |",
            m.handle,
            m.reads_as(),
            m.centroid_spread,
            m.shift,
            m.stretch,
            100.0 * m.moved_fraction,
            m.max_move
        );
    }
    s
}

/// The naming rule's verdict per handle (slider_rule.rs).
fn slider_rule(s: &mut String, r: &EvalReport) {
    if r.slider_rule.is_empty() {
        return;
    }
    let sliders: Vec<String> = r.slider_rule.iter().filter(|v| v.slider).map(|v| v.handle.to_string()).collect();
    let _ = writeln!(
        s,
        "\nNaming rule: a slider for each handle whose direction holds on at least 5 of 6 real shapes, unless \
         a twin of it on half of them or more holds better. {} sliders ({}); name the others \"unused\" (apply it \
         before naming: a named model's twins are counted among its sliders).\n",
        sliders.len(),
        sliders.join(", ")
    );
    let _ = writeln!(s, "| handle | slider | why |");
    let _ = writeln!(s, "|---|---|---|");
    for v in &r.slider_rule {
        let _ = writeln!(s, "| {} | {} | {} |", v.handle, if v.slider { "yes" } else { "unused" }, v.reason);
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("".into(), |x| format!("{x:.digits$}"))
}

/// Real and procedural held-out shapes apart: the paper's metrics and the sliders' measures.
fn groups(s: &mut String, r: &EvalReport) {
    if r.groups.is_empty() {
        return;
    }
    let names: Vec<String> = r.groups.iter().map(|g| format!("{} ({} shapes)", g.group, g.handles.shapes)).collect();
    let _ = writeln!(s, "\n| by group | {} |", names.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(r.groups.len()));
    let row = |s: &mut String, label: &str, f: &dyn Fn(&super::GroupReport) -> String| {
        let cells: Vec<String> = r.groups.iter().map(f).collect();
        let _ = writeln!(s, "| {label} | {} |", cells.join(" | "));
    };
    row(s, "target-driven CD x100 (undeformed)", &|g| {
        g.target_driven.as_ref().map_or("".into(), |t| format!("{:.3} ({:.3})", t.cd_x100, t.cd_undeformed_x100))
    });
    row(s, "CD ratio", &|g| {
        g.target_driven.as_ref().map_or("".into(), |t| format!("{:.3}", t.cd_x100 / t.cd_undeformed_x100.max(1e-300)))
    });
    row(s, "CotLap x10", &|g| g.target_driven.as_ref().map_or("".into(), |t| format!("{:.3}", t.cotlap_x10)));
    row(s, "COV % (undeformed)", &|g| {
        g.generation.as_ref().map_or("".into(), |x| format!("{:.1} ({:.1})", x.cov, x.cov_undeformed))
    });
    row(s, "MMD x100 (undeformed)", &|g| {
        g.generation.as_ref().map_or("".into(), |x| format!("{:.3} ({:.3})", x.mmd_x100, x.mmd_undeformed_x100))
    });
    row(s, "COV %, MMD x100 (sliders alone)", &|g| {
        let x = g.generation.as_ref().and_then(|x| x.sliders.as_ref());
        x.map_or("".into(), |x| format!("{:.1}, {:.3}", x.cov, x.mmd_x100))
    });
    row(s, "sliders", &|g| g.handles.handles.to_string());
    row(s, "travel, median % of the diagonal", &|g| format!("{:.2}", g.handles.travel_median));
    row(s, "balance, median", &|g| format!("{:.2}", g.handles.balance_median));
    row(s, "asymmetry, mean (symmetric shapes)", &|g| {
        format!("{} ({})", opt(g.handles.asymmetry_mean, 3), g.handles.symmetric_shapes)
    });
    row(s, "twins per shape (abs cos > 0.8)", &|g| format!("{:.2}", g.handles.twins_per_shape));
    row(s, "floor kept, % of slider ends / of random variants", &|g| {
        format!("{:.1} / {:.1}", g.floor.ends_kept, g.floor.variants_kept)
    });
    row(s, "floor drift at slider ends, median / max % of the height", &|g| {
        format!("{:.3} / {:.3}", g.floor.drift_median, g.floor.drift_max)
    });
    let _ = writeln!(
        s,
        "\nPer handle, mean over each group's shapes: travel % / balance / asymmetry; then the direction most of \
         the group's shapes show at the R end (on how many):\n"
    );
    let _ = writeln!(s, "| handle | {} |", r.groups.iter().map(|g| g.group.clone()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(r.groups.len()));
    let m = r.groups[0].handles.handle_travel.len();
    for j in 0..m {
        let cells: Vec<String> = r
            .groups
            .iter()
            .map(|g| {
                let h = &g.handles;
                let dir =
                    g.directions.get(j).map_or(String::new(), |d| format!("; {} ({}/{})", d.direction, d.agree, d.of));
                format!(
                    "{} / {} / {}{dir}",
                    opt(h.handle_travel[j], 2),
                    opt(h.handle_balance[j], 2),
                    opt(h.handle_asymmetry[j], 2)
                )
            })
            .collect();
        let _ = writeln!(s, "| {j} | {} |", cells.join(" | "));
    }
    for g in &r.groups {
        let pairs: Vec<String> = g
            .handles
            .twin_pairs
            .iter()
            .filter(|p| p.2 >= super::slider_rule::TWIN_SHARE)
            .map(|(i, j, share)| format!("{i}-{j} ({share:.0} %)"))
            .collect();
        if !pairs.is_empty() {
            let _ = writeln!(s, "\nTwins on at least half the {} shapes: {}", g.group, pairs.join(", "));
        }
    }
}
