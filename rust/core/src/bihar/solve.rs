//! The reduced system: W_b = I on handle rows, A_uu W_u = -A_ub on the others, all c right-hand
//! sides through one sparse Cholesky factorization (faer, supernodal where it pays), in nested
//! dissection (see `ordering`) or minimum degree order, whichever fills less.

use super::operator::CrOperator;
use super::ordering::{nested_dissection, Adjacency};
use crate::geometry::Vec3;
use crate::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::Perm;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Mat, Side};
use ndarray::Array2;
use rayon::prelude::*;

const NOT_UNKNOWN: usize = usize::MAX;
/// Partition-of-unity error above which the solution is refined.
const REFINE_ABOVE: f64 = 1e-11;

pub fn solve(op: &CrOperator, vertices: &[Vec3], handles: &[usize]) -> Result<Array2<f64>> {
    let n = vertices.len();
    let incidence = Incidence::new(op, n);
    let mut unknown_index = vec![0usize; n];
    for &h in handles {
        unknown_index[h] = NOT_UNKNOWN;
    }
    let mut unknowns = Vec::with_capacity(n - handles.len());
    for (v, slot) in unknown_index.iter_mut().enumerate() {
        if *slot != NOT_UNKNOWN {
            *slot = unknowns.len();
            unknowns.push(v);
        }
    }
    let nu = unknowns.len();
    let c = handles.len();

    // Lower triangle of A_uu, column by column.
    let columns: Vec<Vec<(usize, f64)>> = unknowns
        .par_iter()
        .enumerate()
        .map_init(
            || Accumulator::new(nu),
            |acc, (col, &v)| {
                incidence.column(op, v, acc, |u| {
                    let r = unknown_index[u];
                    (r != NOT_UNKNOWN && r >= col).then_some(r)
                })
            },
        )
        .collect();
    let mut col_ptr = Vec::with_capacity(nu + 1);
    col_ptr.push(0usize);
    let nnz: usize = columns.iter().map(Vec::len).sum();
    let mut row_idx = Vec::with_capacity(nnz);
    let mut values = Vec::with_capacity(nnz);
    for column in &columns {
        row_idx.extend(column.iter().map(|e| e.0));
        values.extend(column.iter().map(|e| e.1));
        col_ptr.push(row_idx.len());
    }
    drop(columns);

    // -A_ub: the handle columns of A on the unknown rows.
    let mut rhs = Mat::<f64>::zeros(nu, c);
    let handle_columns: Vec<Vec<(usize, f64)>> = handles
        .par_iter()
        .map_init(
            || Accumulator::new(nu),
            |acc, &h| incidence.column(op, h, acc, |u| (unknown_index[u] != NOT_UNKNOWN).then(|| unknown_index[u])),
        )
        .collect();
    for (j, column) in handle_columns.iter().enumerate() {
        for &(r, a) in column {
            rhs[(r, j)] = -a;
        }
    }

    if nu > 0 {
        let positions: Vec<Vec3> = unknowns.iter().map(|&v| vertices[v]).collect();
        factor_and_solve(nu, &col_ptr, &row_idx, &values, &positions, &mut rhs)?;
    }

    let mut w = Array2::<f64>::zeros((n, c));
    for (j, &h) in handles.iter().enumerate() {
        w[(h, j)] = 1.0;
    }
    for j in 0..c {
        let column = rhs.col(j);
        for (r, &v) in unknowns.iter().enumerate() {
            w[(v, j)] = column[r];
        }
    }
    check_solution(&w)?;
    Ok(w)
}

/// Solves A_uu X = rhs in place; A_uu is given by its lower triangle.
fn factor_and_solve(n: usize, col_ptr: &[usize], row_idx: &[usize], values: &[f64], positions: &[Vec3], rhs: &mut Mat<f64>) -> Result<()> {
    let not_positive = |detail: String| {
        Error::Solve(format!(
            "the system is not positive definite ({detail}); the mesh or its control points leave \
             some weights undetermined"
        ))
    };
    let symbolic = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
    let a = SparseColMatRef::new(symbolic, values);
    let order = nested_dissection(positions, &Adjacency::from_lower(n, col_ptr, row_idx));
    let mut inverse = vec![0usize; n];
    for (k, &v) in order.iter().enumerate() {
        inverse[v] = k;
    }
    let perm = Perm::new_checked(order.into_boxed_slice(), inverse.into_boxed_slice(), n);
    // Nested dissection wins on lattices, minimum degree on unstructured tet meshes (half the
    // fill on fTetWild/TetGen output): the symbolic step is cheap, so try both and keep the
    // sparser factor.
    let symbolic_with = |ordering| {
        factorize_symbolic_cholesky(symbolic, Side::Lower, ordering, Default::default()).map_err(|e| not_positive(format!("{e:?}")))
    };
    let nested = symbolic_with(SymmetricOrdering::Custom(perm.as_ref()))?;
    let minimum_degree = symbolic_with(SymmetricOrdering::Amd)?;
    let factor = if minimum_degree.len_val() < nested.len_val() { minimum_degree } else { nested };
    let par = faer::get_global_parallelism();
    let mut l_values = vec![0.0; factor.len_val()];
    let mut mem = MemBuffer::new(
        factor
            .factorize_numeric_llt_scratch::<f64>(par, Default::default())
            .or(factor.solve_in_place_scratch::<f64>(rhs.ncols(), par)),
    );
    let llt = factor
        .factorize_numeric_llt(&mut l_values, a, Side::Lower, LltRegularization::default(), par, MemStack::new(&mut mem), Default::default())
        .map_err(|e| not_positive(format!("{e:?}")))?;
    let b = rhs.clone();
    llt.solve_in_place_with_conj(Conj::No, rhs.as_mut(), par, MemStack::new(&mut mem));
    // With few or far-apart handles A_uu is ill-conditioned. Rows of the exact solution sum to
    // 1 (A's rows sum to 0), so that sum is a free accuracy check: when it is off, one step of
    // iterative refinement brings it back to rounding level.
    let worst_row = (0..rhs.nrows()).map(|i| (rhs.row(i).sum() - 1.0).abs()).fold(0.0, f64::max);
    if worst_row > REFINE_ABOVE {
        let mut residual = b;
        subtract_symmetric_product(&mut residual, col_ptr, row_idx, values, rhs);
        llt.solve_in_place_with_conj(Conj::No, residual.as_mut(), par, MemStack::new(&mut mem));
        *rhs += &residual;
    }
    Ok(())
}

/// r -= A x for symmetric A given by its lower triangle, column by column over the right-hand
/// sides in parallel.
fn subtract_symmetric_product(r: &mut Mat<f64>, col_ptr: &[usize], row_idx: &[usize], values: &[f64], x: &Mat<f64>) {
    let n = r.nrows();
    let columns: Vec<Vec<f64>> = (0..x.ncols())
        .into_par_iter()
        .map(|k| {
            let xk = x.col(k);
            let mut ax = vec![0.0; n];
            for j in 0..n {
                for p in col_ptr[j]..col_ptr[j + 1] {
                    let (i, a) = (row_idx[p], values[p]);
                    ax[i] += a * xk[j];
                    if i != j {
                        ax[j] += a * xk[i];
                    }
                }
            }
            ax
        })
        .collect();
    for (k, ax) in columns.iter().enumerate() {
        for (i, v) in ax.iter().enumerate() {
            r[(i, k)] -= v;
        }
    }
}

/// A near-singular system can factor and still give garbage: refuse weights that are not finite
/// or absurdly large (biharmonic coordinates of a sane mesh stay within a few units).
fn check_solution(w: &Array2<f64>) -> Result<()> {
    const LIMIT: f64 = 1e4;
    let worst = w.iter().fold(0.0f64, |m, &x| if x.is_finite() { m.max(x.abs()) } else { f64::INFINITY });
    if worst > LIMIT {
        return Err(Error::Solve(format!(
            "the weights came out {} (largest magnitude {worst:.3e}): the system is numerically \
             singular; some part of the mesh has too few control points",
            if worst.is_finite() { "huge" } else { "non-finite" }
        )));
    }
    Ok(())
}

/// For each vertex, the interior facets whose row k_e touches it, with k_e[v].
struct Incidence {
    ptr: Vec<usize>,
    facet: Vec<usize>,
    value: Vec<f64>,
}

impl Incidence {
    fn new(op: &CrOperator, n: usize) -> Self {
        let mut ptr = vec![0usize; n + 1];
        for &v in &op.k_vertex {
            ptr[v + 1] += 1;
        }
        for v in 0..n {
            ptr[v + 1] += ptr[v];
        }
        let mut next = ptr.clone();
        let mut facet = vec![0usize; op.k_vertex.len()];
        let mut value = vec![0.0; op.k_vertex.len()];
        for e in 0..op.interior_facets() {
            let (verts, vals) = op.row(e);
            for (&v, &k) in verts.iter().zip(vals) {
                facet[next[v]] = e;
                value[next[v]] = k;
                next[v] += 1;
            }
        }
        Incidence { ptr, facet, value }
    }

    /// Column v of A = Σ_e k_e (1/M_e) k_eᵀ, on the rows `keep` maps (to their new index).
    fn column(&self, op: &CrOperator, v: usize, acc: &mut Accumulator, keep: impl Fn(usize) -> Option<usize>) -> Vec<(usize, f64)> {
        for r in self.ptr[v]..self.ptr[v + 1] {
            let e = self.facet[r];
            let scale = op.inv_mass[e] * self.value[r];
            let (verts, vals) = op.row(e);
            for (&u, &k) in verts.iter().zip(vals) {
                if let Some(row) = keep(u) {
                    acc.add(row, scale * k);
                }
            }
        }
        acc.take()
    }
}

/// A dense accumulator for one sparse column at a time (one per worker thread): adding is
/// O(1), taking sorts only the distinct rows.
struct Accumulator {
    value: Vec<f64>,
    touched: Vec<usize>,
    seen: Vec<bool>,
}

impl Accumulator {
    fn new(n: usize) -> Self {
        Accumulator { value: vec![0.0; n], touched: Vec::new(), seen: vec![false; n] }
    }

    fn add(&mut self, row: usize, x: f64) {
        if !self.seen[row] {
            self.seen[row] = true;
            self.touched.push(row);
        }
        self.value[row] += x;
    }

    /// The column so far, sorted by row; leaves the accumulator empty.
    fn take(&mut self) -> Vec<(usize, f64)> {
        self.touched.sort_unstable();
        let out = self.touched.iter().map(|&r| (r, self.value[r])).collect();
        for &r in &self.touched {
            self.value[r] = 0.0;
            self.seen[r] = false;
        }
        self.touched.clear();
        out
    }
}
