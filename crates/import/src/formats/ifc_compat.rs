//! Exporter compatibility patches applied to a copy of the IFC text before the kernel reads it.
//!
//! Each patch fixes a known way an authoring tool departs from the schema, in a form the
//! kernel then reads correctly. Patches that only rewrite bytes inside one entity keep its
//! length (padding with spaces, which STEP allows between tokens), so entity offsets stay valid.
//! Each applied patch adds one warning naming the file and what was reinterpreted.

use std::borrow::Cow;
use std::path::Path;

/// Applies every patch that concerns `bytes`; borrows them unchanged when none does.
pub(crate) fn apply<'a>(bytes: &'a [u8], path: &Path, warnings: &mut Vec<String>) -> Cow<'a, [u8]> {
    let mut text = Cow::Borrowed(bytes);
    // IFC2x3 files whose products reference the supertype IfcProductRepresentation (same
    // attributes as IfcProductDefinitionShape), as AutoCAD Architecture 2010 writes them.
    if memfind(&text, b"IFCPRODUCTREPRESENTATION(").is_some() {
        text = Cow::Owned(replace_all(
            &text,
            b"IFCPRODUCTREPRESENTATION(",
            b"IFCPRODUCTDEFINITIONSHAPE(",
        ));
        warnings.push(format!(
            "{}: IfcProductRepresentation read as IfcProductDefinitionShape",
            path.display()
        ));
    }
    // Revit writes IfcSweptDiskSolid.StartParam/EndParam (mandatory in IFC2x3) with values that
    // do not follow the directrix's parametrisation (a 14.6 m bar bent along a 23-segment
    // composite curve carries 0 .. 201). Honouring them cuts bars short; IfcOpenShell ignores
    // them, and the authored bar length (IfcReinforcingBar.BarLength) is the whole directrix.
    // In Revit files the sweep therefore runs over the whole directrix.
    if memfind(&text, b"IFCSWEPTDISKSOLID(").is_some() && authored_by_revit(&text) {
        let mut owned = text.into_owned();
        let n = blank_arguments(&mut owned, b"IFCSWEPTDISKSOLID(", &[3, 4]);
        if n > 0 {
            warnings.push(format!(
                "{}: Revit export: StartParam/EndParam of {n} IfcSweptDiskSolid ignored (the \
                 sweep follows the whole directrix)",
                path.display()
            ));
        }
        text = Cow::Owned(owned);
    }
    text
}

/// True when the file comes from IfcOpenShell's writers (IfcOpenShell, BlenderBIM, Bonsai,
/// per the header's FILE_NAME), which write StartParam 0 / EndParam 1 on directrix sweeps to
/// mean the whole directrix (IfcOpenShell itself ignores both when reading).
pub(crate) fn params_zero_one_mean_whole(text: &[u8]) -> bool {
    let head = &text[..text.len().min(8192)];
    let end = memfind(head, b"ENDSEC").unwrap_or(head.len());
    let header = String::from_utf8_lossy(&head[..end]).to_ascii_lowercase();
    ["ifcopenshell", "blenderbim", "bonsai"]
        .iter()
        .any(|w| header.contains(w))
}

/// True when an `IFCAPPLICATION` entity names Revit (as its identifier or full name).
fn authored_by_revit(text: &[u8]) -> bool {
    let mut from = 0;
    while let Some(at) = memfind(&text[from..], b"IFCAPPLICATION(") {
        let start = from + at;
        let end = text[start..]
            .iter()
            .position(|&c| c == b';')
            .map_or(text.len(), |e| start + e);
        let entity = String::from_utf8_lossy(&text[start..end]).to_ascii_lowercase();
        if entity.contains("revit") {
            return true;
        }
        from = end;
    }
    false
}

/// Replaces the top-level arguments `which` (0-based) of every entity instance starting with
/// `head` (type name and opening parenthesis) by `$`, padded with spaces to the same length.
/// Returns how many instances were changed.
fn blank_arguments(text: &mut [u8], head: &[u8], which: &[usize]) -> usize {
    let mut changed = 0;
    let mut from = 0;
    while let Some(at) = memfind(&text[from..], head) {
        let open = from + at + head.len() - 1;
        from = open + 1;
        // Preceded by '=' (and spaces): an instance, not a longer type name ending in `head`.
        let before = text[..from - head.len()]
            .iter()
            .rev()
            .find(|c| !c.is_ascii_whitespace());
        if before != Some(&b'=') {
            continue;
        }
        let Some(args) = top_level_arguments(text, open) else {
            continue;
        };
        let mut any = false;
        for &k in which {
            let Some(&(s, e)) = args.get(k) else {
                continue;
            };
            let arg = &text[s..e];
            if arg.iter().all(|c| c.is_ascii_whitespace()) || arg.trim_ascii() == b"$" {
                continue;
            }
            text[s] = b'$';
            text[s + 1..e].fill(b' ');
            any = true;
        }
        changed += usize::from(any);
    }
    changed
}

/// Byte ranges of the top-level arguments of the parenthesised list opening at `open`, or
/// `None` if the list does not close (truncated text).
fn top_level_arguments(text: &[u8], open: usize) -> Option<Vec<(usize, usize)>> {
    let mut args = vec![];
    let mut depth = 0usize;
    let mut start = open + 1;
    let mut i = open;
    let mut in_string = false;
    while i < text.len() {
        let c = text[i];
        if in_string {
            if c == b'\'' {
                if text.get(i + 1) == Some(&b'\'') {
                    i += 1;
                } else {
                    in_string = false;
                }
            }
        } else {
            match c {
                b'\'' => in_string = true,
                b'(' => depth += 1,
                b')' => {
                    depth -= 1;
                    if depth == 0 {
                        args.push((start, i));
                        return Some(args);
                    }
                }
                b',' if depth == 1 => {
                    args.push((start, i));
                    start = i + 1;
                }
                b';' => return None,
                _ => {}
            }
        }
        i += 1;
    }
    None
}

pub(crate) fn memfind(h: &[u8], n: &[u8]) -> Option<usize> {
    memchr::memmem::find(h, n)
}

fn replace_all(h: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(h.len() + h.len() / 100);
    let mut i = 0;
    while i < h.len() {
        if h[i..].starts_with(from) {
            out.extend_from_slice(to);
            i += from.len();
        } else {
            out.push(h[i]);
            i += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blanks_only_the_named_arguments_and_keeps_offsets() {
        let src = b"#28 = IFCSWEPTDISKSOLID(#29, 4., $, 0., 201.000000000003);\n\
                    #30 = IFCSWEPTDISKSOLIDPOLYGONAL(#29, 4., $, 0., 1., 2.);\n\
                    #31 = IFCLABEL('IFCSWEPTDISKSOLID(a, b, c, d, e)');\n";
        let mut t = src.to_vec();
        assert_eq!(blank_arguments(&mut t, b"IFCSWEPTDISKSOLID(", &[3, 4]), 1);
        assert_eq!(t.len(), src.len());
        let s = String::from_utf8(t).unwrap();
        let first = s.lines().next().unwrap();
        assert_eq!(
            first.replace(' ', ""),
            "#28=IFCSWEPTDISKSOLID(#29,4.,$,$,$);"
        );
        // The polygonal variant and text inside strings are untouched.
        let src_s = std::str::from_utf8(src).unwrap();
        assert_eq!(s.lines().nth(1), src_s.lines().nth(1));
        assert!(s.contains("'IFCSWEPTDISKSOLID(a, b, c, d, e)'"));
    }

    #[test]
    fn arguments_with_nested_lists_and_quotes() {
        let t = b"X((1,2),'a,''b',$,F(3,4))";
        let a = top_level_arguments(t, 1).unwrap();
        let parts: Vec<&[u8]> = a.iter().map(|&(s, e)| &t[s..e]).collect();
        assert_eq!(parts, [&b"(1,2)"[..], b"'a,''b'", b"$", b"F(3,4)"]);
        assert!(top_level_arguments(b"X(1,2", 1).is_none());
    }

    #[test]
    fn revit_detection() {
        assert!(authored_by_revit(
            b"#12 = IFCAPPLICATION(#13, '2019', 'Autodesk Revit 2019 (ENU)', 'Revit');"
        ));
        assert!(!authored_by_revit(
            b"#6 = IFCAPPLICATION(#5, '300', 'ACCA - usBIM', 'ACCA - usBIM');"
        ));
    }
}
