//! Connected pieces of the element mesh and the check that the handles pin each one down.
//!
//! With the CR operator, elements couple only through shared facets, so a piece is a set of
//! elements joined facet to facet (two tets touching at an edge or a corner are separate
//! pieces). On each piece A is blind to affine functions (tets) or at least to constants
//! (triangles), so a piece without enough handles makes A_uu singular.

use super::operator::CrOperator;
use super::simplices::Elements;
use crate::geometry::affine_rank;
use crate::{Error, Result};

/// Face-connected pieces: `element[t]` is the piece of element t, `count` how many there are.
pub struct Components {
    pub element: Vec<usize>,
    pub count: usize,
}

pub fn face_connected_components(elements: Elements<'_>, op: &CrOperator) -> Components {
    let mut parent: Vec<usize> = (0..elements.len()).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for e in 0..op.interior_facets() {
        let els = op.facet_elements(e);
        for &t in &els[1..] {
            let (a, b) = (find(&mut parent, els[0]), find(&mut parent, t));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut label = vec![usize::MAX; elements.len()];
    let mut element = vec![0; elements.len()];
    let mut count = 0;
    for t in 0..elements.len() {
        let r = find(&mut parent, t);
        if label[r] == usize::MAX {
            label[r] = count;
            count += 1;
        }
        element[t] = label[r];
    }
    Components { element, count }
}

pub fn check(vertices: &[[f64; 3]], elements: Elements<'_>, op: &CrOperator, handles: &[usize]) -> Result<()> {
    let comps = face_connected_components(elements, op);
    let mut is_handle = vec![false; vertices.len()];
    for &v in handles {
        is_handle[v] = true;
    }
    // a handle shared by two pieces counts for both
    let mut pairs: Vec<(usize, usize)> = (0..elements.len())
        .flat_map(|t| elements.element(t).iter().filter(|&&v| is_handle[v]).map(move |&v| (t, v)))
        .map(|(t, v)| (comps.element[t], v))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut piece_handles: Vec<Vec<[f64; 3]>> = vec![Vec::new(); comps.count];
    for (c, v) in pairs {
        piece_handles[c].push(vertices[v]);
    }
    // triangles: constants always, and the plane's linear functions when the piece is flat
    let flat_rank: Option<Vec<usize>> = matches!(elements, Elements::Triangles(_)).then(|| {
        vertices_by_piece(elements, &comps)
            .iter()
            .map(|vs| affine_rank(&vs.iter().map(|&v| vertices[v]).collect::<Vec<_>>()))
            .map(|r| if r <= 2 { r } else { 0 })
            .collect()
    });
    for (c, pts) in piece_handles.iter().enumerate() {
        let needed = flat_rank.as_ref().map_or(3, |r| r[c]);
        if pts.is_empty() || affine_rank(pts) < needed {
            return Err(underdetermined(vertices, elements, &comps, c, pts, needed));
        }
    }
    Ok(())
}

/// The vertices of each piece (a vertex shared by two pieces belongs to both).
fn vertices_by_piece(elements: Elements<'_>, comps: &Components) -> Vec<Vec<usize>> {
    let mut pairs: Vec<(usize, usize)> =
        (0..elements.len()).flat_map(|t| elements.element(t).iter().map(move |&v| (comps.element[t], v))).collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut out = vec![Vec::new(); comps.count];
    for (c, v) in pairs {
        out[c].push(v);
    }
    out
}

fn underdetermined(
    vertices: &[[f64; 3]],
    elements: Elements<'_>,
    comps: &Components,
    c: usize,
    pts: &[[f64; 3]],
    needed: usize,
) -> Error {
    let verts = &vertices_by_piece(elements, comps)[c];
    let centre = centroid(verts.iter().map(|&v| vertices[v]));
    Error::Solve(format!(
        "piece {c} of the mesh ({} vertices around ({:.3}, {:.3}, {:.3})) holds {} control \
         point(s) {}; it needs {} so its weights are determined. Add control points on \
         that piece, or join it to the rest of the mesh",
        verts.len(),
        centre[0],
        centre[1],
        centre[2],
        pts.len(),
        match affine_rank(pts) {
            _ if pts.len() <= 1 => "",
            0 => "at one spot",
            1 => "on one line",
            _ => "on one plane",
        },
        match needed {
            0 => "at least one".to_string(),
            d => format!("at least {} not on one {}", d + 1, if d == 3 { "plane" } else { "line" }),
        }
    ))
}

fn centroid(points: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
    let (mut s, mut n) = ([0.0; 3], 0.0f64);
    for p in points {
        for k in 0..3 {
            s[k] += p[k];
        }
        n += 1.0;
    }
    s.map(|x| x / n.max(1.0))
}
