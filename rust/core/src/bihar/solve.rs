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
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Mat, MatMut, Par, Side};
use ndarray::Array2;
use rayon::prelude::*;

const NOT_UNKNOWN: usize = usize::MAX;
/// Partition-of-unity error above which the solution is refined, ten times below what the
/// weights must keep (1e-9). Under it the error is the conditioning floor of the system, which
/// refinement in working precision does not lower: on the 15k-vertex benchmark mesh one step
/// took the surface rows' distance to libigl from 3.8e-11 to 3.1e-11 at the cost of a second
/// solve (libigl's own partition-of-unity error there is 5e-11).
const REFINE_ABOVE: f64 = 1e-10;
/// Columns of A assembled per parallel work item.
const COLUMN_CHUNK: usize = 512;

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
    let a = Symmetric::assemble(op, &incidence, &unknowns, &unknown_index);

    // A_ub: the handle columns of A on the unknown rows.
    let handle_columns: Vec<Vec<(usize, f64)>> = handles
        .par_iter()
        .map_init(
            || Accumulator::new(nu),
            |acc, &h| {
                incidence.column(op, h, acc, |u| (unknown_index[u] != NOT_UNKNOWN).then(|| unknown_index[u]));
                acc.take()
            },
        )
        .collect();
    let mut rhs = negated(nu, &handle_columns);
    if nu > 0 {
        let positions: Vec<Vec3> = unknowns.iter().map(|&v| vertices[v]).collect();
        factor_and_solve(&a, &positions, &mut rhs, || negated(nu, &handle_columns))?;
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

/// The lower triangle of A_uu in compressed columns.
struct Symmetric {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

impl Symmetric {
    /// Column by column from the operator, in parallel chunks of columns written to flat buffers.
    fn assemble(op: &CrOperator, incidence: &Incidence, unknowns: &[usize], unknown_index: &[usize]) -> Symmetric {
        let n = unknowns.len();
        type Chunk = (Vec<usize>, Vec<usize>, Vec<f64>);
        let chunks: Vec<Chunk> = unknowns
            .par_chunks(COLUMN_CHUNK)
            .enumerate()
            .map_init(
                || Accumulator::new(n),
                |acc, (k, chunk)| {
                    let (mut ends, mut rows, mut vals) = (Vec::new(), Vec::new(), Vec::new());
                    for (offset, &v) in chunk.iter().enumerate() {
                        let col = k * COLUMN_CHUNK + offset;
                        incidence.column(op, v, acc, |u| {
                            let r = unknown_index[u];
                            (r != NOT_UNKNOWN && r >= col).then_some(r)
                        });
                        acc.drain_sorted(|r, a| {
                            rows.push(r);
                            vals.push(a);
                        });
                        ends.push(rows.len());
                    }
                    (ends, rows, vals)
                },
            )
            .collect();
        let nnz: usize = chunks.iter().map(|c| c.1.len()).sum();
        let mut a = Symmetric {
            n,
            col_ptr: Vec::with_capacity(n + 1),
            row_idx: Vec::with_capacity(nnz),
            values: Vec::with_capacity(nnz),
        };
        a.col_ptr.push(0);
        for (ends, rows, vals) in &chunks {
            let offset = a.row_idx.len();
            a.col_ptr.extend(ends.iter().map(|&e| offset + e));
            a.row_idx.extend_from_slice(rows);
            a.values.extend_from_slice(vals);
        }
        a
    }

    fn lower(&self) -> SparseColMatRef<'_, usize, f64> {
        let symbolic = SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx);
        SparseColMatRef::new(symbolic, &self.values)
    }

    /// r -= A x, the columns of x split across the threads. Each block is copied row-major, so
    /// that every entry of A updates a contiguous run of values.
    fn subtract_product(&self, r: &mut Mat<f64>, x: &Mat<f64>) {
        let width = x.ncols().div_ceil(rayon::current_num_threads().max(1)).max(1);
        let blocks: Vec<(usize, usize)> =
            (0..x.ncols()).step_by(width).map(|j| (j, width.min(x.ncols() - j))).collect();
        let products: Vec<Vec<f64>> = blocks
            .par_iter()
            .map(|&(first, k)| {
                let mut xt = vec![0.0; self.n * k];
                for c in 0..k {
                    for (i, &v) in x.col(first + c).iter().enumerate() {
                        xt[i * k + c] = v;
                    }
                }
                let mut ax = vec![0.0; self.n * k];
                for j in 0..self.n {
                    for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                        let (i, a) = (self.row_idx[p], self.values[p]);
                        for c in 0..k {
                            ax[i * k + c] += a * xt[j * k + c];
                        }
                        if i != j {
                            for c in 0..k {
                                ax[j * k + c] += a * xt[i * k + c];
                            }
                        }
                    }
                }
                ax
            })
            .collect();
        for (&(first, k), ax) in blocks.iter().zip(&products) {
            for c in 0..k {
                for (i, v) in r.col_mut(first + c).iter_mut().enumerate() {
                    *v -= ax[i * k + c];
                }
            }
        }
    }
}

/// -B as a dense matrix, from B's sparse columns.
fn negated(rows: usize, columns: &[Vec<(usize, f64)>]) -> Mat<f64> {
    let mut m = Mat::<f64>::zeros(rows, columns.len());
    for (j, column) in columns.iter().enumerate() {
        for &(r, a) in column {
            m[(r, j)] = -a;
        }
    }
    m
}

/// Solves A X = rhs in place; `original_rhs` gives rhs again should the solution need refining.
fn factor_and_solve(
    a: &Symmetric,
    positions: &[Vec3],
    rhs: &mut Mat<f64>,
    original_rhs: impl Fn() -> Mat<f64>,
) -> Result<()> {
    let n = a.n;
    let not_positive = |detail: String| {
        Error::Solve(format!(
            "the system is not positive definite ({detail}); the mesh or its control points leave \
             some weights undetermined"
        ))
    };
    let lower = a.lower();
    // Nested dissection wins on lattices, minimum degree on unstructured tet meshes (half the
    // fill on fTetWild/TetGen output): the symbolic step is cheap, so try both (one per thread)
    // and keep the sparser factor.
    let symbolic_with = |ordering: SymmetricOrdering<'_, usize>| {
        factorize_symbolic_cholesky(lower.symbolic(), Side::Lower, ordering, Default::default())
            .map_err(|e| not_positive(format!("{e:?}")))
    };
    let (nested, minimum_degree) = rayon::join(
        || {
            let order = nested_dissection(positions, &Adjacency::from_lower(n, &a.col_ptr, &a.row_idx));
            let mut inverse = vec![0usize; n];
            for (k, &v) in order.iter().enumerate() {
                inverse[v] = k;
            }
            let perm = Perm::new_checked(order.into_boxed_slice(), inverse.into_boxed_slice(), n);
            symbolic_with(SymmetricOrdering::Custom(perm.as_ref()))
        },
        || symbolic_with(SymmetricOrdering::Amd),
    );
    let (nested, minimum_degree) = (nested?, minimum_degree?);
    let factor = if minimum_degree.len_val() < nested.len_val() { minimum_degree } else { nested };
    let par = faer::get_global_parallelism();
    // The factor is the largest allocation of the pipeline, and its exact size is known here.
    let scratch = factor.factorize_numeric_llt_scratch::<f64>(par, Default::default());
    let factor_bytes = (factor.len_val() as u64).saturating_mul(8).saturating_add(scratch.size_bytes() as u64);
    crate::limits::check_free_memory(
        &format!("the weights system's Cholesky factor ({} nonzeros)", factor.len_val()),
        factor_bytes,
        "use a lower lattice resolution or a coarser tet mesh",
    )?;
    let mut l_values = crate::limits::zeroed::<f64>("the weights system's Cholesky factor", factor.len_val())?;
    let mut mem = MemBuffer::try_new(scratch).map_err(|_| {
        Error::OutOfMemory(format!(
            "the Cholesky factorization needs {} of scratch memory, which this machine cannot allocate",
            crate::limits::human(scratch.size_bytes() as u64)
        ))
    })?;
    let llt = factor
        .factorize_numeric_llt(
            &mut l_values,
            lower,
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| not_positive(format!("{e:?}")))?;
    drop(mem);
    solve_split(&factor, llt, rhs.as_mut());
    // Rows of the exact solution sum to 1 (A's rows sum to 0), so that sum is a free accuracy
    // check. When it is off, the factorization has lost accuracy (few or far-apart handles make
    // A_uu ill-conditioned) and one step of iterative refinement corrects it.
    let worst_row = (0..rhs.nrows()).map(|i| (rhs.row(i).sum() - 1.0).abs()).fold(0.0, f64::max);
    if worst_row > REFINE_ABOVE {
        let mut residual = original_rhs();
        a.subtract_product(&mut residual, rhs);
        solve_split(&factor, llt, residual.as_mut());
        *rhs += &residual;
    }
    Ok(())
}

/// The triangular solves, the right-hand sides split across the threads: each half runs the
/// whole supernodal sweep on its own, which keeps both cores busy without synchronizing at
/// every (small) supernode.
fn solve_split(factor: &SymbolicCholesky<usize>, llt: LltRef<'_, usize, f64>, rhs: MatMut<'_, f64>) {
    let threads = rayon::current_num_threads().max(1);
    let width = rhs.ncols().div_ceil(threads).max(1);
    let mut parts = Vec::new();
    let mut rest = rhs;
    while rest.ncols() > width {
        let (part, tail) = rest.split_at_col_mut(width);
        parts.push(part);
        rest = tail;
    }
    parts.push(rest);
    parts.into_par_iter().for_each(|part| {
        let mut mem = MemBuffer::new(factor.solve_in_place_scratch::<f64>(part.ncols(), Par::Seq));
        llt.solve_in_place_with_conj(Conj::No, part, Par::Seq, MemStack::new(&mut mem));
    });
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

    /// Adds column v of A = Σ_e k_e (1/M_e) k_eᵀ to `acc`, on the rows `keep` maps (to their
    /// new index).
    fn column(&self, op: &CrOperator, v: usize, acc: &mut Accumulator, keep: impl Fn(usize) -> Option<usize>) {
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

    /// Hands out the column so far in increasing row order; leaves the accumulator empty.
    fn drain_sorted(&mut self, mut f: impl FnMut(usize, f64)) {
        self.touched.sort_unstable();
        for &r in &self.touched {
            f(r, self.value[r]);
            self.value[r] = 0.0;
            self.seen[r] = false;
        }
        self.touched.clear();
    }

    /// The column so far, sorted by row; leaves the accumulator empty.
    fn take(&mut self) -> Vec<(usize, f64)> {
        let mut out = Vec::with_capacity(self.touched.len());
        self.drain_sorted(|r, a| out.push((r, a)));
        out
    }
}
