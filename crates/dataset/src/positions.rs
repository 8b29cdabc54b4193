//! Automatic scan positions for a model that comes without a survey.

use geom::{Aabb, DVec3};

/// Instrument height above the ground the survey snaps each automatic position to (m).
pub const INSTRUMENT_HEIGHT_M: f64 = 1.5;

/// `n` positions spread over the model's plan: the centres of a grid of about `n` cells
/// shaped like the plan, each moved (within its cell) out of the footprint of tall elements
/// (equipment, columns, walls: anything taller than 1 m and smaller than half the plan) so the
/// scanner does not stand inside one. z is the model's bottom plus [`INSTRUMENT_HEIGHT_M`];
/// the survey snaps it to the ground below. Returns `X,Y,Z` strings in grid order.
pub fn automatic_positions(model: &geom::Model, n: u32) -> Vec<String> {
    let b = model.bounds();
    if b.is_empty() || n == 0 {
        return vec![];
    }
    let e = b.extent();
    let plan_area = (e.x * e.y).max(1e-9);
    let obstacles: Vec<Aabb> = model
        .elements
        .iter()
        .map(|el| el.mesh.bounds())
        .filter(|a| {
            let x = a.extent();
            !a.is_empty() && x.z > 1.0 && x.x * x.y < 0.5 * plan_area
        })
        .collect();
    let (cols, rows) = grid_shape(n, e.x.max(1e-6), e.y.max(1e-6));
    let (cw, rh) = (e.x / cols as f64, e.y / rows as f64);
    let z = b.min.z + INSTRUMENT_HEIGHT_M;
    let mut out = Vec::with_capacity(n as usize);
    'cells: for r in 0..rows {
        for c in 0..cols {
            if out.len() == n as usize {
                break 'cells;
            }
            let centre = DVec3::new(
                b.min.x + (c as f64 + 0.5) * cw,
                b.min.y + (r as f64 + 0.5) * rh,
                z,
            );
            let p = free_spot(centre, cw, rh, &obstacles).unwrap_or(centre);
            out.push(format!("{:.3},{:.3},{:.3}", p.x, p.y, p.z));
        }
    }
    out
}

/// Columns × rows ≥ n with the cells as square as the plan allows.
fn grid_shape(n: u32, w: f64, h: f64) -> (u32, u32) {
    let cols = ((n as f64 * w / h).sqrt().round() as u32).clamp(1, n);
    let rows = n.div_ceil(cols);
    (cols, rows)
}

/// The point of a 7 × 7 lattice over the cell nearest its centre that lies outside every
/// obstacle's footprint (grown by 0.3 m).
fn free_spot(centre: DVec3, cw: f64, rh: f64, obstacles: &[Aabb]) -> Option<DVec3> {
    let blocked = |p: DVec3| {
        obstacles.iter().any(|a| {
            p.x > a.min.x - 0.3 && p.x < a.max.x + 0.3 && p.y > a.min.y - 0.3 && p.y < a.max.y + 0.3
        })
    };
    let mut candidates: Vec<DVec3> = (-3..=3)
        .flat_map(|i| (-3..=3).map(move |j| (i, j)))
        .map(|(i, j)| centre + DVec3::new(i as f64 * cw / 7.0, j as f64 * rh / 7.0, 0.0))
        .collect();
    candidates.sort_by(|a, b| {
        (*a - centre)
            .length_squared()
            .total_cmp(&(*b - centre).length_squared())
            .then(a.x.total_cmp(&b.x))
            .then(a.y.total_cmp(&b.y))
    });
    candidates.into_iter().find(|&p| !blocked(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn element(min: DVec3, max: DVec3) -> geom::Element {
        let mut mesh = geom::Mesh::default();
        mesh.push_box(min, max);
        geom::Element {
            mesh,
            ..Default::default()
        }
    }

    #[test]
    fn positions_cover_the_plan_and_avoid_tall_elements() {
        let model = geom::Model {
            elements: vec![
                element(DVec3::new(0.0, 0.0, -0.2), DVec3::new(40.0, 20.0, 0.0)),
                // A tank right where the first cell's centre would be.
                element(DVec3::new(8.0, 8.0, 0.0), DVec3::new(12.0, 12.0, 5.0)),
            ],
            ..Default::default()
        };
        let p = automatic_positions(&model, 2);
        assert_eq!(p.len(), 2);
        let xyz: Vec<Vec<f64>> = p
            .iter()
            .map(|s| s.split(',').map(|t| t.parse().unwrap()).collect())
            .collect();
        // Two cells side by side along x (the plan is 2:1).
        assert!(xyz[0][0] < 20.0 && xyz[1][0] > 20.0, "{p:?}");
        // The first is outside the tank's footprint (grown by 0.3 m), the second at its centre.
        let inside = |v: &Vec<f64>| v[0] > 7.7 && v[0] < 12.3 && v[1] > 7.7 && v[1] < 12.3;
        assert!(!inside(&xyz[0]), "{p:?}");
        assert_eq!(xyz[1], vec![30.0, 10.0, 1.3]);
    }
}
