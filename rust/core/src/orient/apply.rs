//! A mesh into the models' frame and results back into the file's: the rotation is applied to
//! the prepared (normalized) vertices, which stay normalized (an axis-aligned turn keeps the
//! bounding box's centre and the farthest vertex). Weights need no change (they are per vertex
//! and per control point); positions and handle directions turn back.

use super::frame::Frame;
use crate::mesh::Mesh;
use crate::weights::Weights;
use ndarray::Array3;

pub fn mesh_to_model(mesh: &mut Mesh, frame: Frame) {
    for v in &mut mesh.vertices {
        *v = frame.to_model(*v);
    }
}

pub fn mesh_to_file(mesh: &mut Mesh, frame: Frame) {
    for v in &mut mesh.vertices {
        *v = frame.to_file(*v);
    }
}

/// Control positions and surface samples back into the file's frame.
pub fn weights_to_file(w: &mut Weights, frame: Frame) {
    for p in w.control_positions.iter_mut().chain(w.points.iter_mut()) {
        *p = frame.to_file(*p);
    }
}

/// Handles (m x c x 3, directions in the models' frame) back into the file's frame.
pub fn handles_to_file(handles: &mut Array3<f64>, frame: Frame) {
    let (m, c, _) = handles.dim();
    for i in 0..m {
        for j in 0..c {
            let v = frame.to_file([handles[[i, j, 0]], handles[[i, j, 1]], handles[[i, j, 2]]]);
            for k in 0..3 {
                handles[[i, j, k]] = v[k];
            }
        }
    }
}
