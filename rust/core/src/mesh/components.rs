//! Edge-connected components of a triangle mesh, for the parts that rigid parts keep affine and
//! that control point sampling spreads over.

/// The component of each of `vertex_count` vertices (two vertices are in one component when a
/// chain of faces joins them; a vertex no face uses is a component of its own), numbered in the
/// order of each component's lowest vertex, and the number of components.
pub fn edge_components(vertex_count: usize, faces: &[[usize; 3]]) -> (Vec<usize>, usize) {
    // union-find with path halving; the lower root wins, which gives the numbering above
    let mut parent: Vec<usize> = (0..vertex_count).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for f in faces {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, f[0]), find(&mut parent, f[k]));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut label = vec![usize::MAX; vertex_count];
    let mut of_vertex = vec![0; vertex_count];
    let mut count = 0;
    for v in 0..vertex_count {
        let r = find(&mut parent, v);
        if label[r] == usize::MAX {
            label[r] = count;
            count += 1;
        }
        of_vertex[v] = label[r];
    }
    (of_vertex, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_and_a_loose_vertex() {
        let (of_vertex, count) = edge_components(8, &[[5, 6, 7], [0, 2, 1], [4, 6, 5]]);
        // vertex 3 is loose: a component of its own, numbered by its place
        assert_eq!((of_vertex, count), (vec![0, 0, 0, 1, 2, 2, 2, 2], 3));
    }
}
