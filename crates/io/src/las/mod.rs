//! LAS 1.4 as bim2scan writes it, both directions side by side (after las-rs's `raw`): the
//! record layout and Extra Bytes VLR here, [`writer`] and [`reader`] on top of them.
//!
//! Records are point data format 6 (30 bytes) followed by the extra bytes of
//! [`extra_fields`]; the Extra Bytes VLR declares them, and [`declared_fields`] reads any
//! file's declaration back (ours or another writer's).

use crate::SinkHeader;

pub mod reader;
pub mod writer;

/// LAS data type codes of the Extra Bytes VLR (LAS 1.4 R15, table 24).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExtraType {
    /// u8 (code 1).
    U8,
    /// u16 (code 3).
    U16,
    /// u32 (code 5).
    U32,
}

impl ExtraType {
    /// Code in the VLR.
    pub fn code(self) -> u8 {
        match self {
            ExtraType::U8 => 1,
            ExtraType::U16 => 3,
            ExtraType::U32 => 5,
        }
    }
    /// Size in bytes.
    pub fn size(self) -> usize {
        match self {
            ExtraType::U8 => 1,
            ExtraType::U16 => 2,
            ExtraType::U32 => 4,
        }
    }
}

/// One extra-bytes field: name, type, scale (readers apply `value · scale`; `None`: the raw
/// integer) and description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtraField {
    /// Field name in the VLR.
    pub name: &'static str,
    /// Stored type.
    pub ty: ExtraType,
    /// Scale of a quantised physical value.
    pub scale: Option<f64>,
    /// Description in the VLR.
    pub description: &'static str,
}

const fn field(
    name: &'static str,
    ty: ExtraType,
    scale: Option<f64>,
    description: &'static str,
) -> ExtraField {
    ExtraField {
        name,
        ty,
        scale,
        description,
    }
}

/// Range step of the `range` field (m).
pub const RANGE_STEP: f64 = 1e-4;
/// Angle step of the `incidence_angle` field (degrees).
pub const INCIDENCE_STEP: f64 = 0.01;

/// The record layout of one file, chosen from its [`SinkHeader`]: the smallest integer types
/// that hold every value (LAZ compresses each extra byte separately: fewer bytes, less time).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// `line` and `sample` as u32 (else u16: `index_limit` ≤ 65536).
    pub wide_indices: bool,
    /// `class_l1..3`, each as u8 (that level's `class_limit` ≤ 256) or u16.
    pub small_classes: [bool; 3],
}

impl Layout {
    /// The layout for a header's index and class limits.
    pub fn for_header(h: &SinkHeader) -> Self {
        Layout {
            wide_indices: h.index_limit > 1 << 16,
            small_classes: h.class_limit.map(|c| c <= 1 << 8),
        }
    }
}

/// The extra bytes of every point, in record order. Physical values are scaled integers (a
/// reader applies the VLR's scale): they compress far better and faster in LAZ than floats.
pub fn extra_fields(l: Layout) -> [ExtraField; 8] {
    let idx = if l.wide_indices {
        ExtraType::U32
    } else {
        ExtraType::U16
    };
    let cls = l
        .small_classes
        .map(|s| if s { ExtraType::U8 } else { ExtraType::U16 });
    [
        field(
            "instance",
            ExtraType::U32,
            None,
            "instance id, see labels.json",
        ),
        field("class_l1", cls[0], None, "class id, taxonomy level 1"),
        field("class_l2", cls[1], None, "class id, taxonomy level 2"),
        field("class_l3", cls[2], None, "class id, taxonomy level 3"),
        field(
            "range",
            ExtraType::U32,
            Some(RANGE_STEP),
            "measured range [m]",
        ),
        field(
            "incidence_angle",
            ExtraType::U16,
            Some(INCIDENCE_STEP),
            "incidence angle [deg]",
        ),
        field("line", idx, None, "mirror line (scan column) index"),
        field("sample", idx, None, "sample (scan row) index in line"),
    ]
}

/// Bytes of the point data format 6 part of a record.
pub(crate) const BASE_RECORD: usize = 30;

/// Bytes of one point record.
pub fn record_length(l: Layout) -> usize {
    BASE_RECORD + extra_fields(l).iter().map(|e| e.ty.size()).sum::<usize>()
}

/// The 54-byte header of a VLR whose payload has `len` bytes.
pub(crate) fn vlr_header(
    v: &mut Vec<u8>,
    user_id: &[u8],
    record_id: u16,
    len: usize,
    description: &[u8],
) {
    v.extend_from_slice(&0u16.to_le_bytes()); // reserved
    let mut uid = [0u8; 16];
    uid[..user_id.len()].copy_from_slice(user_id);
    v.extend_from_slice(&uid);
    v.extend_from_slice(&record_id.to_le_bytes());
    v.extend_from_slice(&(len as u16).to_le_bytes());
    let mut desc = [0u8; 32];
    desc[..description.len()].copy_from_slice(description);
    v.extend_from_slice(&desc);
}

/// The OGC coordinate system WKT VLR (`LASF_Projection`, record 2112): the text, NUL
/// terminated.
pub(crate) fn wkt_vlr(wkt: &str) -> Vec<u8> {
    let mut v = Vec::new();
    let mut payload = wkt.as_bytes().to_vec();
    payload.push(0);
    vlr_header(
        &mut v,
        b"LASF_Projection",
        2112,
        payload.len(),
        b"OGC WKT CRS",
    );
    v.extend_from_slice(&payload);
    v
}

/// The Extra Bytes VLR (header and one 192-byte record per field) of a layout.
pub(crate) fn extra_bytes_vlr(l: Layout) -> Vec<u8> {
    let fields = extra_fields(l);
    let mut v = Vec::new();
    vlr_header(&mut v, b"LASF_Spec", 4, fields.len() * 192, b"Extra Bytes");
    for f in fields {
        let mut rec = [0u8; 192];
        rec[2] = f.ty.code();
        rec[4..4 + f.name.len()].copy_from_slice(f.name.as_bytes());
        if let Some(scale) = f.scale {
            rec[3] = 1 << 3; // options: scale present (no no_data/min/max/offset)
            rec[112..120].copy_from_slice(&scale.to_le_bytes());
        }
        let d = &f.description.as_bytes()[..f.description.len().min(31)];
        rec[160..160 + d.len()].copy_from_slice(d);
        v.extend_from_slice(&rec);
    }
    v
}

/// An extra-bytes field as a file's Extra Bytes VLR declares it.
#[derive(Clone, Debug, PartialEq)]
pub struct DeclaredField {
    /// Field name.
    pub name: String,
    /// Offset of the field within the extra bytes of a record.
    pub offset: usize,
    /// Width in bytes if the field is an integer (LAS data types 1–8), else 0.
    pub int_width: usize,
    /// Scale the VLR gives (options bit 3), if any.
    pub scale: Option<f64>,
}

/// The fields an Extra Bytes VLR payload declares, in record order.
pub fn declared_fields(vlr: &[u8]) -> Vec<DeclaredField> {
    let mut offset = 0usize;
    vlr.chunks_exact(192)
        .map(|rec| {
            let ty = rec[2];
            let size = match ty {
                1 | 2 => 1,
                3 | 4 => 2,
                5 | 6 | 9 => 4,
                7 | 8 | 10 => 8,
                0 => rec[3] as usize,
                _ => 0,
            };
            let name = String::from_utf8_lossy(&rec[4..36])
                .trim_end_matches('\0')
                .to_string();
            let scale = (ty != 0 && rec[3] & (1 << 3) != 0)
                .then(|| f64::from_le_bytes(rec[112..120].try_into().expect("8 bytes")));
            let f = DeclaredField {
                name,
                offset,
                int_width: if (1..=8).contains(&ty) { size } else { 0 },
                scale,
            };
            offset += size;
            f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vlr_we_write_declares_the_fields_we_write() {
        for wide_indices in [false, true] {
            for small in [[true; 3], [false, true, false]] {
                let l = Layout {
                    wide_indices,
                    small_classes: small,
                };
                let vlr = extra_bytes_vlr(l);
                let declared = declared_fields(&vlr[54..]);
                let fields = extra_fields(l);
                assert_eq!(declared.len(), fields.len());
                let mut offset = 0;
                for (d, f) in declared.iter().zip(&fields) {
                    assert_eq!(d.name, f.name);
                    assert_eq!(d.offset, offset);
                    assert_eq!(d.int_width, f.ty.size());
                    assert_eq!(d.scale, f.scale);
                    offset += f.ty.size();
                }
                assert_eq!(BASE_RECORD + offset, record_length(l));
            }
        }
    }
}
