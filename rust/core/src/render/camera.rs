//! The authors' cameras (pytorch3d 0.4.0 `FoVPerspectiveCameras` with its defaults, placed by
//! `look_at_view_transform`), in the networks' frame (Z up, front towards -Y).
//!
//! pytorch3d's world is Y up. We take our point p = (x, y, z) to pytorch3d's (x, z, -y), so a
//! camera at elevation 0, azimuth 0 looks at the front of a shape (from -Y, as Blender's front
//! view), elevation lifts it towards +Z and +X stays on the image's right. znear and zfar only
//! set the NDC depth, which the rasterizer replaces by the view depth, so they do not appear.

use crate::geometry::{cross, dot, norm, sub, Vec3};
use rand::RngExt;

/// pytorch3d's default field of view.
pub const FOV_DEG: f64 = 60.0;
/// Distance of the authors' random views (render.py).
pub const VIEW_DISTANCE: f64 = 2.0;
/// Half-ranges of the authors' random views, in degrees: elev ~ U[-15, 15], azim ~ U[-180, 180].
pub const ELEVATION_RANGE_DEG: f64 = 15.0;
pub const AZIMUTH_RANGE_DEG: f64 = 180.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Camera centre in the networks' frame.
    pub eye: Vec3,
    /// Rows: the view axes x, y, z in the networks' frame; view = axes * (p - eye).
    /// View +x is the image's left and +y its top, as in pytorch3d's NDC.
    pub axes: [Vec3; 3],
    /// 1 / tan(fov / 2): NDC x = focal * x_view / z_view.
    pub focal: f64,
}

/// A point seen by a camera: NDC x (+ left), NDC y (+ up), view depth z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Camera {
    /// `look_at_view_transform(dist, elev, azim)` towards the origin, pytorch3d's up (our +Z).
    pub fn look_at(dist: f64, elev_deg: f64, azim_deg: f64) -> Camera {
        let (e, a) = (elev_deg.to_radians(), azim_deg.to_radians());
        // pytorch3d's camera_position_from_spherical_angles (x, y, z) = d (cos e sin a, sin e,
        // cos e cos a), mapped to our frame as (x, -z, y)
        let eye = [dist * e.cos() * a.sin(), -dist * e.cos() * a.cos(), dist * e.sin()];
        let forward = normalized([-eye[0], -eye[1], -eye[2]]);
        // normalize(cross(up, forward)) in closed form: it does not depend on the elevation, so
        // it stays defined straight above or below, where pytorch3d's cross product vanishes
        let x = [-a.cos(), -a.sin(), 0.0];
        let y = cross(forward, x);
        Camera { eye, axes: [x, y, forward], focal: 1.0 / (FOV_DEG.to_radians() / 2.0).tan() }
    }

    /// A random view of the authors' training: distance 2, elevation ~ U[-15, 15] degrees,
    /// azimuth ~ U[-180, 180] degrees.
    pub fn random(rng: &mut impl rand::Rng) -> Camera {
        let elev = ELEVATION_RANGE_DEG * (2.0 * rng.random::<f64>() - 1.0);
        let azim = AZIMUTH_RANGE_DEG * (2.0 * rng.random::<f64>() - 1.0);
        Camera::look_at(VIEW_DISTANCE, elev, azim)
    }

    /// View coordinates of a point.
    pub fn view(&self, p: Vec3) -> Vec3 {
        let d = sub(p, self.eye);
        [dot(self.axes[0], d), dot(self.axes[1], d), dot(self.axes[2], d)]
    }

    /// NDC position and view depth; a point at or behind the camera plane gives z <= 0 and
    /// meaningless x, y, which callers drop.
    pub fn project(&self, p: Vec3) -> Projected {
        let [x, y, z] = self.view(p);
        Projected { x: self.focal * x / z, y: self.focal * y / z, z }
    }

    /// Gradient with respect to p, given the gradient (gx, gy) with respect to NDC x, y.
    pub fn pull_back(&self, q: Projected, gx: f64, gy: f64) -> Vec3 {
        // d(f x / z) = f/z dx - (f x / z) / z dz
        let gv = [gx * self.focal / q.z, gy * self.focal / q.z, -(gx * q.x + gy * q.y) / q.z];
        std::array::from_fn(|k| gv[0] * self.axes[0][k] + gv[1] * self.axes[1][k] + gv[2] * self.axes[2][k])
    }
}

fn normalized(v: Vec3) -> Vec3 {
    let n = norm(v);
    [v[0] / n, v[1] / n, v[2] / n]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn close(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    #[test]
    fn front_view_looks_along_plus_y_with_z_up() {
        let c = Camera::look_at(2.0, 0.0, 0.0);
        assert!(close(c.eye, [0.0, -2.0, 0.0]));
        assert!(close(c.axes[2], [0.0, 1.0, 0.0]));
        assert!(close(c.axes[1], [0.0, 0.0, 1.0]));
        // +X of the world is NDC -x: the image's right
        assert!(c.project([0.5, 0.0, 0.0]).x < 0.0);
        assert!(c.project([0.0, 0.0, 0.5]).y > 0.0);
        let q = c.project([0.0, 0.0, 0.0]);
        assert!((q.z - 2.0).abs() < 1e-12 && q.x.abs() < 1e-12 && q.y.abs() < 1e-12);
    }

    #[test]
    fn axes_are_orthonormal_and_right_handed_for_any_view() {
        for (e, a) in [(0.0, 0.0), (15.0, 37.0), (-15.0, -170.0), (90.0, 10.0), (-90.0, 200.0)] {
            let c = Camera::look_at(2.0, e, a);
            for i in 0..3 {
                for j in 0..3 {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((dot(c.axes[i], c.axes[j]) - want).abs() < 1e-12, "elev {e} azim {a}");
                }
            }
            // a rotation (right-handed): pytorch3d's R is orthogonal with determinant 1
            assert!(close(cross(c.axes[0], c.axes[1]), c.axes[2]), "elev {e} azim {a}");
            assert!((norm(c.eye) - 2.0).abs() < 1e-12);
            // the origin is on the optical axis at the camera distance
            let o = c.project([0.0; 3]);
            assert!(o.x.abs() < 1e-12 && o.y.abs() < 1e-12 && (o.z - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn unit_sphere_just_fits_the_authors_view() {
        // at distance 2 with a 60 degree field of view the unit sphere's silhouette touches NDC 1
        let c = Camera::look_at(2.0, 0.0, 0.0);
        let tangent = [0.0, -0.5, 0.75f64.sqrt()];
        assert!((c.project(tangent).y - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pull_back_is_the_gradient_of_the_projection() {
        let c = Camera::look_at(2.0, 11.0, -63.0);
        let p = [0.3, -0.2, 0.4];
        let (gx, gy) = (0.7, -1.3);
        let f = |p: Vec3| {
            let q = c.project(p);
            gx * q.x + gy * q.y
        };
        let g = c.pull_back(c.project(p), gx, gy);
        for k in 0..3 {
            let h = 1e-6;
            let (mut a, mut b) = (p, p);
            a[k] += h;
            b[k] -= h;
            assert!(((f(a) - f(b)) / (2.0 * h) - g[k]).abs() < 1e-8);
        }
    }

    #[test]
    fn random_views_follow_the_authors_distribution_and_the_seed() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let views: Vec<Camera> = (0..2000).map(|_| Camera::random(&mut rng)).collect();
        let mut again = ChaCha8Rng::seed_from_u64(3);
        assert!(views.iter().all(|v| *v == Camera::random(&mut again)));
        let elev: Vec<f64> = views.iter().map(|v| (v.eye[2] / 2.0).asin().to_degrees()).collect();
        let azim: Vec<f64> = views.iter().map(|v| v.eye[0].atan2(-v.eye[1]).to_degrees()).collect();
        assert!(elev.iter().all(|e| e.abs() <= 15.0) && azim.iter().all(|a| a.abs() <= 180.0));
        // both ranges are covered out to their ends
        assert!(elev.iter().cloned().fold(f64::MIN, f64::max) > 14.0);
        assert!(elev.iter().cloned().fold(f64::MAX, f64::min) < -14.0);
        assert!(azim.iter().cloned().fold(f64::MIN, f64::max) > 175.0);
        assert!(azim.iter().cloned().fold(f64::MAX, f64::min) < -175.0);
    }
}
