//! The report's pictures of the scans: each scan's panoramas (made by `scan --pictures`, found
//! beside the cloud) and a perspective render of all clouds beside the model's, in the
//! taxonomy's L2 colours with a legend.

use crate::{ClassInfo, Cloud, EvalRequest};
use geom::{Aabb, DVec3};
use pictures::render::{Camera, Canvas};
use pictures::{Picture, Rgb};
use std::collections::BTreeMap;
use std::str::FromStr;

/// A viewpoint: `--view ex,ey,ez,tx,ty,tz` (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye.
    pub eye: DVec3,
    /// The point looked at.
    pub target: DVec3,
}

impl FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<View, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("view '{s}': give six numbers EX,EY,EZ,TX,TY,TZ (metres)"))?;
        match v[..] {
            [ex, ey, ez, tx, ty, tz] if v.iter().all(|x| x.is_finite()) => {
                let (eye, target) = (DVec3::new(ex, ey, ez), DVec3::new(tx, ty, tz));
                if eye.distance(target) < 1e-6 {
                    return Err(format!("view '{s}': the eye is the target"));
                }
                Ok(View { eye, target })
            }
            _ => Err(format!(
                "view '{s}': give six numbers EX,EY,EZ,TX,TY,TZ (metres)"
            )),
        }
    }
}

/// Copies the panoramas beside each cloud into the report (with the class legends once).
pub(crate) fn panoramas(
    req: &EvalRequest,
    clouds: &[Cloud],
    info: &ClassInfo,
    images: &mut Vec<(String, String)>,
) {
    let captions = [
        ("l1", "L1 class"),
        ("l2", "L2 class"),
        ("intensity", "intensity"),
        ("range", "range (blue near, red far)"),
    ];
    let mut any = false;
    for (ci, cloud) in req.clouds.iter().enumerate() {
        for (kind, what) in captions {
            let src = pictures::panorama::picture_path(cloud, kind);
            let name = format!("cloud{ci}_panorama_{kind}.png");
            if std::fs::copy(&src, req.out.join(&name)).is_ok() {
                any = true;
                images.push((
                    name,
                    format!(
                        "{}: panorama by {what} (one pixel per pulse of the grid; black: no return)",
                        cloud.display()
                    ),
                ));
            }
        }
    }
    if any {
        for level in [1u8, 2] {
            let name = format!("legend_l{level}.png");
            let entries = info.entries(level, clouds);
            if pictures::chart::legend(&req.out.join(&name), &entries).is_ok()
                && !entries.is_empty()
            {
                images.push((name, format!("L{level} classes of the panoramas")));
            }
        }
    }
}

/// Colours of the L2 classes (parsed once).
struct Palette<'a> {
    info: &'a ClassInfo,
    cache: BTreeMap<u16, Rgb>,
}

impl Palette<'_> {
    fn l2(&mut self, id: u16) -> Rgb {
        let info = self.info;
        *self
            .cache
            .entry(id)
            .or_insert_with(|| pictures::parse_hex(&info.color(2, id)))
    }
}

/// The perspective render: all clouds (left) and the model (right, when given) from the same
/// camera (`req.view`, else the automatic three-quarter view of the model's or the clouds'
/// box), points splatted with a z-buffer, eye-dome lighting, L2 class colours and a legend.
pub(crate) fn perspective(
    req: &EvalRequest,
    clouds: &[Cloud],
    info: &ClassInfo,
    images: &mut Vec<(String, String)>,
) {
    const W: u32 = 800;
    const H: u32 = 600;
    let bounds = match &req.model {
        Some(m) => m.bounds(),
        None => cloud_bounds(clouds),
    };
    let camera = match req.view {
        Some(v) => Camera {
            eye: v.eye,
            target: v.target,
            fov_deg: 40.0,
            width: W,
            height: H,
        },
        None => Camera::auto(bounds, W, H),
    };
    let mut palette = Palette {
        info,
        cache: BTreeMap::new(),
    };
    let mut canvas = Canvas::new(camera);
    let mut present: BTreeMap<u16, u64> = BTreeMap::new();
    for c in clouds {
        for i in 0..c.len() {
            let class = c.classes[i][1];
            *present.entry(class).or_insert(0) += 1;
            canvas.splat(c.world(i), palette.l2(class), 1);
        }
    }
    let mut panels = vec![canvas.picture([255, 255, 255], 12.0)];
    if let Some(m) = &req.model {
        let mut canvas = Canvas::new(camera);
        for (e, el) in m.elements.iter().enumerate() {
            let class = info
                .instance_classes
                .get(&(e as u32 + 1))
                .map_or(0, |c| c[1]);
            let colour = palette.l2(class);
            for t in &el.mesh.indices {
                canvas.triangle(t.map(|k| el.mesh.positions[k as usize]), colour);
            }
        }
        panels.push(canvas.picture([255, 255, 255], 12.0));
    }
    let entries: Vec<(String, String)> = present
        .keys()
        .map(|&c| (info.name(2, c), info.color(2, c)))
        .collect();
    let name = "perspective.png";
    if write_panels(&req.out.join(name), &panels, &entries).is_ok() {
        let what = match panels.len() {
            1 => "the clouds",
            _ => "the clouds (left) and the model (right)",
        };
        images.push((
            name.into(),
            format!(
                "{what} from eye ({:.1}, {:.1}, {:.1}) towards ({:.1}, {:.1}, {:.1}), L2 classes, EDL shading",
                camera.eye.x, camera.eye.y, camera.eye.z, camera.target.x, camera.target.y, camera.target.z
            ),
        ));
    }
}

/// The bounds of every cloud's points.
fn cloud_bounds(clouds: &[Cloud]) -> Aabb {
    let mut b = Aabb::empty();
    for c in clouds {
        for i in 0..c.len() {
            b.grow(c.world(i));
        }
    }
    b
}

/// The panels side by side with the legend in a strip on the right, as one PNG.
fn write_panels(
    path: &std::path::Path,
    panels: &[Picture],
    legend: &[(String, String)],
) -> Result<(), String> {
    const STRIP: u32 = 200;
    let h = panels.iter().map(|p| p.height).max().unwrap_or(1);
    let w = panels.iter().map(|p| p.width).sum::<u32>() + STRIP;
    let mut all = Picture::new(w, h, [255, 255, 255]);
    let mut x0 = 0;
    for p in panels {
        for y in 0..p.height {
            for x in 0..p.width {
                all.pixels[(y * w + x0 + x) as usize] = p.at(x, y);
            }
        }
        x0 += p.width;
    }
    pictures::chart::legend_on(&mut all, x0 + 10, legend)?;
    all.write_png(path).map_err(|e| e.to_string())
}
