//! Pointcept: `<split>/<scene>/{coord,strength,color,segment,segment_l1,segment_l2,segment_l3,instance}.npy`
//! — what `DefaultDataset.get_data` loads (`coord` float32 N×3, `color` uint8 N×3, `strength`
//! float32 N×1, `segment`/`instance` int32 N×1 with −1 for none). Split folders hold scene
//! folders only.

use super::{place_scene_dir, Writer, Written};
use crate::error::os;
use crate::npy;
use crate::scene::grey;
use crate::{Result, SceneData, Split};

/// Writes one scene folder and renames it into `<split>/`.
pub(super) fn write(w: &Writer, s: &SceneData, split: Split) -> Result<Written> {
    let dir = w.work_dir(&s.name)?;
    let put = |name: &str| dir.join(format!("{name}.npy"));
    let coord: Vec<f32> = s.xyz.iter().map(|&v| v as f32).collect();
    npy::write(&put("coord"), &coord, 3).map_err(os(&put("coord")))?;
    let strength: Vec<f32> = s.intensity.iter().map(|&i| i as f32 / 65535.0).collect();
    npy::write(&put("strength"), &strength, 1).map_err(os(&put("strength")))?;
    let color: Vec<u8> = s.intensity.iter().flat_map(|&i| [grey(i); 3]).collect();
    npy::write(&put("color"), &color, 3).map_err(os(&put("color")))?;
    let chosen = &s.segment[w.level as usize - 1];
    npy::write(&put("segment"), chosen, 1).map_err(os(&put("segment")))?;
    for l in 0..3 {
        let name = format!("segment_l{}", l + 1);
        npy::write(&put(&name), &s.segment[l], 1).map_err(os(&put(&name)))?;
    }
    npy::write(&put("instance"), &s.instance, 1).map_err(os(&put("instance")))?;
    place_scene_dir(w, &dir, format!("{}/{}", split.name(), s.name))
}
