//! The camera mount: optical-frame points to body points.

use rt_config::CameraMount;

/// The camera mount as rotation and translation: optical-frame points to
/// body points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraProjection {
    /// Optical frame to head frame (mount rotation times the fixed axis
    /// change), row-major.
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn mat_vec(a: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn rot_z(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn rot_y(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_x(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

impl CameraProjection {
    /// The projection of a mount from `[intake.camera]`.
    pub fn new(mount: &CameraMount) -> Self {
        // optical (x right, y down, z forward) -> camera link (x forward,
        // y left, z up)
        let optical = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
        let r_mount = mat_mul(
            &mat_mul(&rot_z(mount.yaw), &rot_y(mount.pitch)),
            &rot_x(mount.roll),
        );
        Self {
            r: mat_mul(&r_mount, &optical),
            t: mount.translation,
        }
    }

    /// The body-frame point of `p` (camera optical frame, m) with the head
    /// turned by `head_yaw` and `head_pitch` (rad): `Rz(yaw) Ry(pitch)
    /// (t + R p)`. Its ground-plane position is `[0]`, `[1]`.
    pub fn to_body(&self, p: [f64; 3], head_yaw: f64, head_pitch: f64) -> [f64; 3] {
        let h = mat_vec(&self.r, p);
        let head = [0, 1, 2].map(|i| h[i] + self.t[i]);
        mat_vec(&mat_mul(&rot_z(head_yaw), &rot_y(head_pitch)), head)
    }
}
