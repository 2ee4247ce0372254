//! The datasets' frame: Z up, symmetric in X, **front towards -Y** (Blender's: its Front view
//! looks along +Y at an object's front), real units where the source has them (cm), before the
//! core normalizes into the unit sphere.
//!
//! Sweet Home 3D and ShapeNet models are Y up and face +Z. A rotation of +90 degrees about X,
//! (x, y, z) -> (x, -z, y), takes Y up to Z up and the +Z front to -Y, and keeps X (the mirror
//! axis) as it is.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Frame {
    /// Already Z up, front -Y: kept as is.
    ZUp,
    /// Y up, front +Z (Sweet Home 3D, ShapeNet).
    YUp,
}

impl Frame {
    pub fn to_z_up(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            Frame::ZUp => p,
            Frame::YUp => [p[0], -p[2], p[1]],
        }
    }

    pub fn parse(text: &str) -> Option<Frame> {
        match text {
            "z-up" => Some(Frame::ZUp),
            "y-up" => Some(Frame::YUp),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_up_becomes_z_up_with_the_front_at_minus_y() {
        // Up (+Y) goes to +Z, the front (+Z) to -Y, X stays: a proper rotation (det +1).
        assert_eq!(Frame::YUp.to_z_up([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(Frame::YUp.to_z_up([0.0, 0.0, 1.0]), [0.0, -1.0, 0.0]);
        assert_eq!(Frame::YUp.to_z_up([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0]);
        assert_eq!(Frame::ZUp.to_z_up([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
        assert_eq!(Frame::parse("y-up"), Some(Frame::YUp));
        assert_eq!(Frame::parse("x-up"), None);
    }
}
