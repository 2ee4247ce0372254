//! The CR operator: unique facets, their masses, and the rows k_e of K = L P on interior facets.
//!
//! A = Kᵀ diag(M⁻¹) K with M⁻¹ = 0 on boundary facets, so only interior facets matter, and the
//! row k_e of an interior facet lives on the vertices of the elements sharing it (at most 5 for
//! a manifold tet mesh). Storing those rows is all the solver needs.

use super::simplices::{simplex_geometry, Elements, SimplexGeometry};
use crate::{Error, Result};
use rayon::prelude::*;

/// Interior facets per parallel work item when the rows are built.
const ROW_CHUNK: usize = 4096;

pub struct CrOperator {
    /// Interior facet e has row k_e = (k_vertex[r], k_value[r]) for r in k_ptr[e]..k_ptr[e + 1]:
    /// the facet's vertices in increasing order, then the opposite vertex of each element on it.
    /// A vertex can repeat (the same tet given twice); rows are only used through k_e k_eᵀ, where
    /// repeated entries add up as if merged.
    pub k_ptr: Vec<usize>,
    pub k_vertex: Vec<usize>,
    pub k_value: Vec<f64>,
    /// 1 / M_e for interior facets, M normalized by its largest entry as libigl does.
    pub inv_mass: Vec<f64>,
    /// The elements sharing interior facet e: elements[element_ptr[e]..element_ptr[e + 1]].
    pub element_ptr: Vec<usize>,
    pub elements: Vec<usize>,
}

impl CrOperator {
    pub fn new(vertices: &[[f64; 3]], elements: Elements<'_>) -> Result<Self> {
        let s = elements.arity();
        if vertices.len() >= u32::MAX as usize || elements.len() * s >= u32::MAX as usize {
            return Err(Error::InvalidMesh(format!(
                "the mesh is too large ({} vertices, {} elements) for 32-bit facet indices",
                vertices.len(),
                elements.len()
            )));
        }
        // Elements are visited in the order of their smallest vertex: facets come out sorted by
        // vertex, so each facet then finds its elements' geometry nearby in memory.
        let order = by_smallest_vertex(vertices.len(), elements);
        let element_geometry = |t| simplex_geometry(vertices, elements.element(t), t);
        // (an indexed collect writes in place; zero measure marks a degenerate element)
        let geometry: Vec<SimplexGeometry> =
            order.par_iter().map(|&t| element_geometry(t).unwrap_or(SimplexGeometry::DEGENERATE)).collect();
        if geometry.iter().any(|g| g.measure == 0.0) {
            // report the first degenerate element by index, whichever thread met one
            (0..elements.len()).try_for_each(|t| element_geometry(t).map(drop))?;
        }

        let slots = facet_slots(vertices.len(), elements, &order);
        // Runs of equal keys are the unique facets, in the order of their sorted vertices.
        let mut groups: Vec<(usize, usize)> = Vec::new();
        let mut start = 0;
        for i in 1..=slots.len() {
            if i == slots.len() || slots[i][..3] != slots[start][..3] {
                groups.push((start, i));
                start = i;
            }
        }
        let element_of = |slot: &[u32; 4]| slot[3] as usize / s;
        let mass = |g: &(usize, usize)| -> f64 {
            slots[g.0..g.1].iter().map(|x| geometry[element_of(x)].measure).sum::<f64>() / s as f64
        };
        let max_mass = groups.par_iter().map(mass).reduce(|| 0.0, f64::max);
        let interior: Vec<(usize, usize)> = groups.into_iter().filter(|g| g.1 - g.0 >= 2).collect();

        // Row e holds the facet's s - 1 vertices, then the opposite vertex of each element on
        // it, so its length is known before it is built: rows are written in place, in chunks.
        let scale = elements.k_scale();
        let mut k_ptr = Vec::with_capacity(interior.len() + 1);
        k_ptr.push(0);
        for &(a, b) in &interior {
            k_ptr.push(k_ptr[k_ptr.len() - 1] + s - 1 + (b - a));
        }
        let total = k_ptr[interior.len()];
        let mut k_vertex = vec![0usize; total];
        let mut k_value = vec![0.0; total];
        let mut pieces = Vec::with_capacity(interior.len().div_ceil(ROW_CHUNK));
        let (mut verts_left, mut vals_left) = (&mut k_vertex[..], &mut k_value[..]);
        for (c, facets) in interior.chunks(ROW_CHUNK).enumerate() {
            let first = c * ROW_CHUNK;
            let len = k_ptr[first + facets.len()] - k_ptr[first];
            let (verts, rest) = std::mem::take(&mut verts_left).split_at_mut(len);
            let (vals, rest_vals) = std::mem::take(&mut vals_left).split_at_mut(len);
            (verts_left, vals_left) = (rest, rest_vals);
            pieces.push((facets, verts, vals));
        }
        pieces.into_par_iter().for_each(|(facets, verts, vals)| {
            let mut at = 0;
            for &(a, b) in facets {
                let base = at;
                for (slot, &v) in verts[base..].iter_mut().zip(&slots[a][..s - 1]) {
                    *slot = v as usize;
                }
                let mut opposite = base + s - 1;
                for slot in &slots[a..b] {
                    let (k, i) = (slot[3] as usize / s, slot[3] as usize % s);
                    let (g, el) = (&geometry[k], elements.element(order[k]));
                    let w = scale * g.measure;
                    for (j, &v) in el.iter().enumerate() {
                        let to = if j == i {
                            verts[opposite] = v;
                            opposite += 1;
                            opposite - 1
                        } else {
                            // its place in the sorted facet: how many of the others are smaller
                            base + (0..s).filter(|&m| m != i && m != j && el[m] < v).count()
                        };
                        vals[to] += w * g.gram[i][j];
                    }
                }
                at = opposite;
            }
        });

        let mut op = CrOperator {
            k_ptr,
            k_vertex,
            k_value,
            inv_mass: interior.iter().map(|g| max_mass / mass(g)).collect(),
            element_ptr: Vec::with_capacity(interior.len() + 1),
            elements: Vec::with_capacity(2 * interior.len()),
        };
        op.element_ptr.push(0);
        for &(a, b) in &interior {
            op.elements.extend(slots[a..b].iter().map(|x| order[element_of(x)]));
            op.element_ptr.push(op.elements.len());
        }
        Ok(op)
    }

    pub fn interior_facets(&self) -> usize {
        self.inv_mass.len()
    }

    pub fn row(&self, e: usize) -> (&[usize], &[f64]) {
        let r = self.k_ptr[e]..self.k_ptr[e + 1];
        (&self.k_vertex[r.clone()], &self.k_value[r])
    }

    pub fn facet_elements(&self, e: usize) -> &[usize] {
        &self.elements[self.element_ptr[e]..self.element_ptr[e + 1]]
    }
}

/// The elements sorted by their smallest vertex (a counting sort, ties in index order).
fn by_smallest_vertex(n: usize, elements: Elements<'_>) -> Vec<usize> {
    let smallest = |t: usize| elements.element(t).iter().copied().min().unwrap_or(0);
    let mut start = vec![0usize; n + 1];
    for t in 0..elements.len() {
        start[smallest(t) + 1] += 1;
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut order = vec![0usize; elements.len()];
    for t in 0..elements.len() {
        let at = &mut start[smallest(t)];
        order[*at] = t;
        *at += 1;
    }
    order
}

/// One entry per (element, local vertex): the facet opposite that vertex as its sorted vertex
/// indices (triangles: an edge, padded with u32::MAX) and the slot `k * arity + local` of the
/// k-th element in `order`, sorted. Equal keys are the same facet. A counting sort on the
/// smallest vertex followed by small sorts within each vertex's bucket gives the fully sorted
/// order in linear time.
fn facet_slots(n: usize, elements: Elements<'_>, order: &[usize]) -> Vec<[u32; 4]> {
    let s = elements.arity();
    let key = |slot: usize| -> [u32; 4] {
        let (k, i) = (slot / s, slot % s);
        let mut key = [u32::MAX, u32::MAX, u32::MAX, slot as u32];
        let mut m = 0;
        for (j, &v) in elements.element(order[k]).iter().enumerate() {
            if j != i {
                key[m] = v as u32;
                m += 1;
            }
        }
        key[..m].sort_unstable();
        key
    };
    let count = elements.len() * s;
    let keys: Vec<[u32; 4]> = (0..count).into_par_iter().map(key).collect();
    let mut start = vec![0usize; n + 1];
    for k in &keys {
        start[k[0] as usize + 1] += 1;
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut sorted = vec![[0u32; 4]; count];
    for k in keys {
        let at = &mut start[k[0] as usize];
        sorted[*at] = k;
        *at += 1;
    }
    sorted.par_chunk_by_mut(|x, y| x[0] == y[0]).for_each(|bucket| bucket.sort_unstable());
    sorted
}
