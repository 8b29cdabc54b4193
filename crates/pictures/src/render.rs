//! Perspective pictures of labelled points and models: a pinhole [`Camera`] (Z up), a
//! [`Canvas`] with a z-buffer onto which points are splatted as small squares and triangles are
//! filled, and eye-dome lighting (Boucheny 2009: a pixel is darkened by how far its neighbours
//! lie in front of it in log depth) to show shape without normals.

use crate::{Picture, Rgb};
use geom::{Aabb, DVec3};

/// Nothing nearer than this to the eye is drawn (m).
const NEAR: f64 = 0.01;

/// A pinhole camera looking from `eye` at `target`, Z up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (world).
    pub eye: DVec3,
    /// The point looked at (world).
    pub target: DVec3,
    /// Vertical field of view (degrees).
    pub fov_deg: f64,
    /// Picture width (px).
    pub width: u32,
    /// Picture height (px).
    pub height: u32,
}

/// Where a point lands: pixel coordinates (x right, y down, pixel centres at +0.5) and depth
/// along the view axis (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Column coordinate.
    pub x: f64,
    /// Row coordinate.
    pub y: f64,
    /// Depth (m, > 0 in front of the camera).
    pub depth: f64,
}

impl Camera {
    /// The automatic view of `bounds`: a bird's-eye three-quarter view from the south-west,
    /// far enough for the whole box to fit.
    pub fn auto(bounds: Aabb, width: u32, height: u32) -> Camera {
        let c = bounds.center();
        let diag = bounds.extent().length().max(1.0);
        let dir = DVec3::new(-0.55, -0.75, 0.6).normalize();
        let fov_deg: f64 = 40.0;
        // The bounding sphere fits the narrower field of view.
        let half = (fov_deg.to_radians() / 2.0).tan() * (width.min(height) as f64 / height as f64);
        let dist = 0.5 * diag / half.atan().sin();
        Camera {
            eye: c + dir * dist,
            target: c,
            fov_deg,
            width,
            height,
        }
    }

    /// The camera's right, up and forward unit vectors.
    fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.target - self.eye).normalize();
        let r = f.cross(DVec3::Z).try_normalize().unwrap_or(DVec3::X);
        (r, r.cross(f), f)
    }

    /// Where `p` lands, or None behind the camera (closer than 1 cm).
    pub fn project(&self, p: DVec3) -> Option<Projected> {
        let (r, u, f) = self.basis();
        let d = p - self.eye;
        let depth = d.dot(f);
        if depth < NEAR * (1.0 - 1e-9) {
            return None;
        }
        let t = (self.fov_deg.to_radians() / 2.0).tan();
        let (w, h) = (self.width as f64, self.height as f64);
        let ndc_x = d.dot(r) / (depth * t * w / h);
        let ndc_y = d.dot(u) / (depth * t);
        Some(Projected {
            x: (ndc_x * 0.5 + 0.5) * w,
            y: (0.5 - ndc_y * 0.5) * h,
            depth,
        })
    }
}

/// A z-buffer and its colours.
pub struct Canvas {
    camera: Camera,
    depth: Vec<f32>,
    colour: Vec<Rgb>,
}

impl Canvas {
    /// An empty canvas for `camera`.
    pub fn new(camera: Camera) -> Canvas {
        let n = camera.width as usize * camera.height as usize;
        Canvas {
            camera,
            depth: vec![f32::INFINITY; n],
            colour: vec![[0, 0, 0]; n],
        }
    }

    /// Writes a fragment where it is nearer than what is there.
    #[inline]
    fn fragment(&mut self, x: i64, y: i64, depth: f32, c: Rgb) {
        let (w, h) = (self.camera.width as i64, self.camera.height as i64);
        if x < 0 || y < 0 || x >= w || y >= h {
            return;
        }
        let i = (y * w + x) as usize;
        if depth < self.depth[i] {
            self.depth[i] = depth;
            self.colour[i] = c;
        }
    }

    /// Splats a point as a square of (2 `radius` + 1)² pixels.
    pub fn splat(&mut self, p: DVec3, c: Rgb, radius: i64) {
        let Some(q) = self.camera.project(p) else {
            return;
        };
        let (x, y) = (q.x.floor() as i64, q.y.floor() as i64);
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                self.fragment(x + dx, y + dy, q.depth as f32, c);
            }
        }
    }

    /// Fills a triangle (depth interpolated as 1/z, which is linear on the screen), clipped
    /// by the near plane (1 cm in front of the eye).
    pub fn triangle(&mut self, t: [DVec3; 3], c: Rgb) {
        let (_, _, f) = self.camera.basis();
        let depth = |p: DVec3| (p - self.camera.eye).dot(f) - NEAR;
        if t.iter().all(|&p| depth(p) >= 0.0) {
            return self.projected_triangle(t, c);
        }
        // Sutherland–Hodgman against the near plane, then a fan.
        let mut poly: Vec<DVec3> = Vec::with_capacity(4);
        for k in 0..3 {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            let (dp, dq) = (depth(p), depth(q));
            if dp >= 0.0 {
                poly.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                poly.push(p + (q - p) * (dp / (dp - dq)));
            }
        }
        for k in 1..poly.len().saturating_sub(1) {
            self.projected_triangle([poly[0], poly[k], poly[k + 1]], c);
        }
    }

    /// Fills a triangle wholly in front of the near plane.
    fn projected_triangle(&mut self, t: [DVec3; 3], c: Rgb) {
        let Some(q) = t
            .iter()
            .map(|&p| self.camera.project(p))
            .collect::<Option<Vec<Projected>>>()
        else {
            return;
        };
        let (a, b, d) = (q[0], q[1], q[2]);
        let area = (b.x - a.x) * (d.y - a.y) - (d.x - a.x) * (b.y - a.y);
        if area.abs() < 1e-12 {
            return;
        }
        let (w, h) = (self.camera.width as f64, self.camera.height as f64);
        let x0 = a.x.min(b.x).min(d.x).floor().max(0.0) as i64;
        let x1 = a.x.max(b.x).max(d.x).ceil().min(w) as i64;
        let y0 = a.y.min(b.y).min(d.y).floor().max(0.0) as i64;
        let y1 = a.y.max(b.y).max(d.y).ceil().min(h) as i64;
        for y in y0..y1 {
            for x in x0..x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let wa = ((b.x - px) * (d.y - py) - (d.x - px) * (b.y - py)) / area;
                let wb = ((d.x - px) * (a.y - py) - (a.x - px) * (d.y - py)) / area;
                let wd = 1.0 - wa - wb;
                if wa < 0.0 || wb < 0.0 || wd < 0.0 {
                    continue;
                }
                let inv = wa / a.depth + wb / b.depth + wd / d.depth;
                self.fragment(x, y, (1.0 / inv) as f32, c);
            }
        }
    }

    /// The picture: drawn pixels shaded by eye-dome lighting of `strength` (0: flat colours),
    /// the rest `background`.
    pub fn picture(&self, background: Rgb, strength: f64) -> Picture {
        let (w, h) = (self.camera.width as i64, self.camera.height as i64);
        let ln: Vec<f32> = self.depth.iter().map(|d| d.ln()).collect();
        let mut pixels = vec![background; self.depth.len()];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if !self.depth[i].is_finite() {
                    continue;
                }
                let mut obscurance = 0.0f32;
                for (dx, dy) in [
                    (-1, 0),
                    (1, 0),
                    (0, -1),
                    (0, 1),
                    (-1, -1),
                    (1, 1),
                    (-1, 1),
                    (1, -1),
                ] {
                    let (nx, ny) = ((x + 2 * dx).clamp(0, w - 1), (y + 2 * dy).clamp(0, h - 1));
                    let n = ln[(ny * w + nx) as usize];
                    if n.is_finite() {
                        obscurance += (ln[i] - n).max(0.0);
                    }
                }
                let shade = (-(strength as f32) * obscurance).exp();
                pixels[i] = self.colour[i].map(|v| (v as f32 * shade).round() as u8);
            }
        }
        Picture {
            width: self.camera.width,
            height: self.camera.height,
            pixels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical cylinder (axis x = cx, y = cy, radius r, z 0..h) as triangles.
    fn cylinder(cx: f64, cy: f64, r: f64, h: f64) -> Vec<[DVec3; 3]> {
        let n = 48;
        let at = |k: usize, z: f64| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            DVec3::new(cx + r * a.cos(), cy + r * a.sin(), z)
        };
        (0..n)
            .flat_map(|k| {
                [
                    [at(k, 0.0), at(k + 1, 0.0), at(k + 1, h)],
                    [at(k, 0.0), at(k + 1, h), at(k, h)],
                ]
            })
            .collect()
    }

    /// A room [0, 10] × [0, 8] × [0, 3] (floor and walls) with a column at (6, 4), r = 0.3 m,
    /// seen from a corner: the column's colour is where an independent pinhole projection of
    /// its axis says, the floor's below it, and the background above the walls is untouched.
    #[test]
    fn the_column_of_a_room_is_where_the_projection_says() {
        let (floor, wall, column) = ([200, 200, 120], [150, 150, 150], [200, 30, 30]);
        let cam = Camera {
            eye: DVec3::new(1.0, 1.0, 2.5),
            target: DVec3::new(6.0, 4.0, 1.0),
            fov_deg: 60.0,
            width: 320,
            height: 240,
        };
        let mut canvas = Canvas::new(cam);
        let q = |x, y, z| DVec3::new(x, y, z);
        for t in [
            [q(0., 0., 0.), q(10., 0., 0.), q(10., 8., 0.)],
            [q(0., 0., 0.), q(10., 8., 0.), q(0., 8., 0.)],
        ] {
            canvas.triangle(t, floor);
        }
        for t in [
            [q(10., 0., 0.), q(10., 8., 0.), q(10., 8., 3.)],
            [q(10., 0., 0.), q(10., 8., 3.), q(10., 0., 3.)],
            [q(0., 8., 0.), q(10., 8., 0.), q(10., 8., 3.)],
            [q(0., 8., 0.), q(10., 8., 3.), q(0., 8., 3.)],
        ] {
            canvas.triangle(t, wall);
        }
        for t in cylinder(6.0, 4.0, 0.3, 3.0) {
            canvas.triangle(t, column);
        }
        let pic = canvas.picture([255, 255, 255], 0.0);
        // The independent projection: look-at basis and the pinhole formula by hand.
        let project = |p: DVec3| -> (u32, u32) {
            let f = (cam.target - cam.eye).normalize();
            let r = f.cross(DVec3::Z).normalize();
            let u = r.cross(f);
            let d = p - cam.eye;
            let focal = 120.0 / (30f64.to_radians().tan());
            let x = 160.0 + focal * d.dot(r) / d.dot(f);
            let y = 120.0 - focal * d.dot(u) / d.dot(f);
            (x as u32, y as u32)
        };
        for z in [0.5, 1.0, 1.5] {
            let (x, y) = project(DVec3::new(6.0, 4.0, z));
            assert_eq!(pic.at(x, y), column, "axis at z = {z} → ({x}, {y})");
        }
        let (x, y) = project(DVec3::new(4.0, 3.0, 0.0));
        assert_eq!(pic.at(x, y), floor);
        let (x, y) = project(DVec3::new(10.0, 4.0, 2.0));
        assert_eq!(pic.at(x, y), wall);
        assert_eq!(pic.at(160, 0), [255, 255, 255], "nothing above the walls");
        // Eye-dome lighting darkens the column's outline against the wall behind it, and
        // keeps the hue.
        let lit = canvas.picture([255, 255, 255], 30.0);
        let (x, y) = project(DVec3::new(6.0, 4.0, 1.0));
        let edge = (x..pic.width).find(|&x| pic.at(x, y) != column).unwrap();
        let behind = lit.at(edge + 1, y);
        assert!(
            behind[0] < wall[0],
            "the wall beside the column is shaded: {behind:?}"
        );
        let inside = lit.at(x, y);
        assert!(inside[0] > inside[1] && inside[0] > 150, "{inside:?}");
    }

    #[test]
    fn points_splat_with_the_nearest_in_front() {
        let cam = Camera::auto(
            Aabb {
                min: DVec3::ZERO,
                max: DVec3::splat(2.0),
            },
            100,
            80,
        );
        let mut canvas = Canvas::new(cam);
        let c = DVec3::new(1.23, 0.71, 1.09);
        let toward = (cam.eye - c).normalize() * 0.5;
        canvas.splat(c, [10, 20, 30], 1);
        canvas.splat(c + toward, [200, 0, 0], 0);
        canvas.splat(c - toward, [0, 200, 0], 2);
        let pic = canvas.picture([255, 255, 255], 0.0);
        let q = cam.project(c).unwrap();
        assert_eq!(pic.at(q.x as u32, q.y as u32), [200, 0, 0]);
        assert_eq!(pic.at(q.x as u32 + 1, q.y as u32), [10, 20, 30]);
        assert_eq!(pic.at(q.x as u32 + 2, q.y as u32), [0, 200, 0]);
        assert_eq!(pic.at(0, 0), [255, 255, 255]);
    }
}
