//! Axis-aligned frames of a mesh file: which of the file's signed axes points up and which
//! towards the front, and the proper rotation that takes the file's coordinates into the
//! models' frame (Z up, mirror-symmetric in X, front towards -Y). There are 24 such frames: 6
//! up axes times the 4 axes across each.
//!
//! Rows of the rotation, `model = R file`: model Z is the file's up, model -Y its front, and
//! model X = Y x Z keeps the rotation proper. Sweet Home 3D and ShapeNet files are up `y`, front
//! `z`: R turns (x, y, z) into (x, -z, y).

use crate::geometry::{cross, Vec3};
use crate::{Error, Result};
use std::fmt;

/// One of the six signed coordinate axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Axis {
    /// 0, 1, 2 for x, y, z.
    pub index: usize,
    pub negative: bool,
}

impl Axis {
    pub const X: Axis = Axis { index: 0, negative: false };
    pub const NEG_X: Axis = Axis { index: 0, negative: true };
    pub const Y: Axis = Axis { index: 1, negative: false };
    pub const NEG_Y: Axis = Axis { index: 1, negative: true };
    pub const Z: Axis = Axis { index: 2, negative: false };
    pub const NEG_Z: Axis = Axis { index: 2, negative: true };
    pub const ALL: [Axis; 6] = [Axis::X, Axis::NEG_X, Axis::Y, Axis::NEG_Y, Axis::Z, Axis::NEG_Z];

    pub fn vector(self) -> Vec3 {
        let mut v = [0.0; 3];
        v[self.index] = if self.negative { -1.0 } else { 1.0 };
        v
    }

    pub fn opposite(self) -> Axis {
        Axis { negative: !self.negative, ..self }
    }

    /// `x`, `-x`, `y`, `-y`, `z`, `-z` (also `+x`, and upper case).
    pub fn parse(text: &str) -> Result<Axis> {
        let t = text.trim().to_ascii_lowercase();
        let (negative, name) = match t.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, t.strip_prefix('+').unwrap_or(&t)),
        };
        let index = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return Err(Error::InvalidArgument(format!(
                    "{text:?} is not an axis: use x, -x, y, -y, z or -z (or auto)"
                )))
            }
        };
        Ok(Axis { index, negative })
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", if self.negative { "-" } else { "" }, ["x", "y", "z"][self.index])
    }
}

/// A file's frame: its up and front axes (perpendicular to each other).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Frame {
    pub up: Axis,
    pub front: Axis,
}

impl Frame {
    /// The models' own frame: Z up, front towards -Y.
    pub const MODEL: Frame = Frame { up: Axis::Z, front: Axis::NEG_Y };
    /// Sweet Home 3D and ShapeNet: Y up, front towards +Z.
    pub const Y_UP: Frame = Frame { up: Axis::Y, front: Axis::Z };

    pub fn new(up: Axis, front: Axis) -> Result<Frame> {
        if up.index == front.index {
            return Err(Error::InvalidArgument(format!(
                "up {up} and front {front} lie on one axis: the front must be across the up axis"
            )));
        }
        Ok(Frame { up, front })
    }

    /// All 24 frames, in a fixed order (up x, -x, y, -y, z, -z; fronts in the same order).
    pub fn all() -> Vec<Frame> {
        Axis::ALL
            .iter()
            .flat_map(|&up| {
                Axis::ALL.iter().filter(move |f| f.index != up.index).map(move |&front| Frame { up, front })
            })
            .collect()
    }

    /// R with model = R file (rows: model X, Y, Z in file coordinates).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let z = self.up.vector();
        let y = self.front.opposite().vector();
        [cross(y, z), y, z]
    }

    pub fn to_model(&self, p: Vec3) -> Vec3 {
        let r = self.rotation();
        std::array::from_fn(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
    }

    /// The inverse rotation (R is orthogonal: its transpose), for positions and directions.
    pub fn to_file(&self, p: Vec3) -> Vec3 {
        let r = self.rotation();
        std::array::from_fn(|j| r[0][j] * p[0] + r[1][j] * p[1] + r[2][j] * p[2])
    }

    /// The file axis that becomes the models' mirror axis, model X.
    pub fn mirror_axis(&self) -> Axis {
        let x = self.rotation()[0];
        let index = (0..3).find(|&k| x[k] != 0.0).unwrap_or(0);
        Axis { index, negative: x[index] < 0.0 }
    }
}

impl fmt::Display for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "up {}, front {}", self.up, self.front)
    }
}

/// What the user asked for: each of up and front given, or left to detection (`auto`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameRequest {
    pub up: Option<Axis>,
    pub front: Option<Axis>,
}

impl FrameRequest {
    pub const AUTO: FrameRequest = FrameRequest { up: None, front: None };

    /// From two option values, each an axis or `auto`.
    pub fn parse(up: &str, front: &str) -> Result<FrameRequest> {
        let one = |t: &str| if t.trim().eq_ignore_ascii_case("auto") { Ok(None) } else { Axis::parse(t).map(Some) };
        let request = FrameRequest { up: one(up)?, front: one(front)? };
        if let (Some(u), Some(f)) = (request.up, request.front) {
            Frame::new(u, f)?;
        }
        Ok(request)
    }

    /// The given frame when both axes are given.
    pub fn fixed(&self) -> Option<Frame> {
        Some(Frame { up: self.up?, front: self.front? })
    }

    /// The frames that agree with what was given.
    pub fn candidates(&self) -> Vec<Frame> {
        Frame::all()
            .into_iter()
            .filter(|f| self.up.is_none_or(|u| u == f.up) && self.front.is_none_or(|x| x == f.front))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(r: [[f64; 3]; 3]) -> f64 {
        let c = cross(r[1], r[2]);
        r[0][0] * c[0] + r[0][1] * c[1] + r[0][2] * c[2]
    }

    #[test]
    fn the_model_frame_is_the_identity_and_y_up_is_the_datasets_turn() {
        assert_eq!(Frame::MODEL.rotation(), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        // Sweet Home 3D: (x, y, z) -> (x, -z, y), as the dataset importer turns it.
        assert_eq!(Frame::Y_UP.to_model([1.0, 2.0, 3.0]), [1.0, -3.0, 2.0]);
        assert_eq!(Frame::Y_UP.to_model([1.0, 2.0, 3.0]), crate::data::frame::Frame::YUp.to_z_up([1.0, 2.0, 3.0]));
    }

    #[test]
    fn twenty_four_distinct_proper_rotations_that_put_up_and_front_in_place() {
        let all = Frame::all();
        assert_eq!(all.len(), 24);
        let rotations: std::collections::HashSet<String> = all.iter().map(|f| format!("{:?}", f.rotation())).collect();
        assert_eq!(rotations.len(), 24);
        for f in all {
            assert_eq!(det(f.rotation()), 1.0, "{f}");
            assert_eq!(f.to_model(f.up.vector()), [0.0, 0.0, 1.0], "{f}");
            assert_eq!(f.to_model(f.front.vector()), [0.0, -1.0, 0.0], "{f}");
            let p = [0.3, -1.7, 2.5];
            assert_eq!(f.to_file(f.to_model(p)), p, "{f}");
            assert_eq!(f.to_model(f.mirror_axis().vector()), [1.0, 0.0, 0.0], "{f}");
        }
    }

    #[test]
    fn parsing_axes_frames_and_auto() {
        assert_eq!(Axis::parse("-y").unwrap(), Axis::NEG_Y);
        assert_eq!(Axis::parse("+X").unwrap(), Axis::X);
        assert_eq!(Axis::parse("z").unwrap().to_string(), "z");
        assert!(Axis::parse("w").unwrap_err().to_string().contains("not an axis"));
        assert_eq!(FrameRequest::parse("auto", "AUTO").unwrap(), FrameRequest::AUTO);
        let r = FrameRequest::parse("y", "z").unwrap();
        assert_eq!(r.fixed(), Some(Frame::Y_UP));
        assert_eq!(r.candidates(), vec![Frame::Y_UP]);
        assert_eq!(FrameRequest::parse("-z", "auto").unwrap().candidates().len(), 4);
        assert_eq!(FrameRequest::parse("auto", "x").unwrap().candidates().len(), 4);
        assert_eq!(FrameRequest::AUTO.candidates().len(), 24);
        assert!(FrameRequest::parse("y", "-y").unwrap_err().to_string().contains("one axis"));
        assert_eq!(Frame::Y_UP.to_string(), "up y, front z");
    }
}
