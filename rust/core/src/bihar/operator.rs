//! The CR operator: unique facets, their masses, and the rows k_e of K = L P on interior facets.
//!
//! A = Kᵀ diag(M⁻¹) K with M⁻¹ = 0 on boundary facets, so only interior facets matter, and the
//! row k_e of an interior facet lives on the vertices of the elements sharing it (at most 5 for
//! a manifold tet mesh). Storing those rows is all the solver needs.

use super::simplices::{simplex_geometry, Elements, SimplexGeometry};
use crate::Result;
use rayon::prelude::*;

pub struct CrOperator {
    /// Interior facet e has row k_e = (k_vertex[r], k_value[r]) for r in k_ptr[e]..k_ptr[e + 1],
    /// sorted by vertex.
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
        let geometry: Vec<Result<SimplexGeometry>> = (0..elements.len())
            .into_par_iter()
            .map(|t| simplex_geometry(vertices, elements.element(t), t))
            .collect();
        let geometry: Vec<SimplexGeometry> = geometry.into_iter().collect::<Result<_>>()?;

        // One slot per (element, local vertex): the facet opposite that vertex, keyed by its
        // sorted vertex indices. Equal keys are the same facet.
        let mut slots: Vec<([usize; 3], u32, u8)> = (0..elements.len())
            .into_par_iter()
            .flat_map_iter(|t| {
                let el = elements.element(t);
                (0..s).map(move |i| (facet_key(el, i), t as u32, i as u8))
            })
            .collect();
        slots.par_sort_unstable();

        let mut groups: Vec<(usize, usize)> = Vec::new(); // slot ranges, every facet
        let mut start = 0;
        for i in 1..=slots.len() {
            if i == slots.len() || slots[i].0 != slots[start].0 {
                groups.push((start, i));
                start = i;
            }
        }
        let mass = |g: &(usize, usize)| -> f64 {
            slots[g.0..g.1].iter().map(|&(_, t, _)| geometry[t as usize].measure).sum::<f64>() / s as f64
        };
        let max_mass = groups.par_iter().map(mass).reduce(|| 0.0, f64::max);
        let interior: Vec<(usize, usize)> = groups.into_iter().filter(|g| g.1 - g.0 >= 2).collect();

        let scale = elements.k_scale();
        let rows: Vec<Vec<(usize, f64)>> = interior
            .par_iter()
            .map(|&(a, b)| {
                let mut row: Vec<(usize, f64)> = Vec::with_capacity((b - a) * s);
                for &(_, t, i) in &slots[a..b] {
                    let (t, i) = (t as usize, i as usize);
                    let g = &geometry[t];
                    for (j, &v) in elements.element(t).iter().enumerate() {
                        row.push((v, scale * g.measure * g.gram[i][j]));
                    }
                }
                sum_duplicates(&mut row);
                row
            })
            .collect();

        let mut op = CrOperator {
            k_ptr: Vec::with_capacity(rows.len() + 1),
            k_vertex: Vec::new(),
            k_value: Vec::new(),
            inv_mass: interior.iter().map(|g| max_mass / mass(g)).collect(),
            element_ptr: Vec::with_capacity(rows.len() + 1),
            elements: Vec::new(),
        };
        op.k_ptr.push(0);
        op.element_ptr.push(0);
        for (row, &(a, b)) in rows.iter().zip(&interior) {
            op.k_vertex.extend(row.iter().map(|e| e.0));
            op.k_value.extend(row.iter().map(|e| e.1));
            op.k_ptr.push(op.k_vertex.len());
            op.elements.extend(slots[a..b].iter().map(|e| e.1 as usize));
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

/// Sorts sparse entries by index and merges equal indices by summing their values.
fn sum_duplicates(entries: &mut Vec<(usize, f64)>) {
    entries.sort_unstable_by_key(|e| e.0);
    entries.dedup_by(|next, kept| {
        let same = next.0 == kept.0;
        if same {
            kept.1 += next.1;
        }
        same
    });
}

/// Sorted vertex indices of the facet opposite local vertex `i` (triangles: an edge, padded).
fn facet_key(element: &[usize], i: usize) -> [usize; 3] {
    let mut key = [usize::MAX; 3];
    let mut n = 0;
    for (j, &v) in element.iter().enumerate() {
        if j != i {
            key[n] = v;
            n += 1;
        }
    }
    key[..n].sort_unstable();
    key
}
