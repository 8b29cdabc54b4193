//! What a file says about itself beside its points: the coordinate reference system, the
//! creation date, stable identifiers, scan names and the sensor. Writers take it from
//! [`crate::SinkHeader::meta`]; every value is deterministic (same survey, same bytes).

use sha2::{Digest, Sha256};

/// The coordinate reference system of the written coordinates.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub enum Crs {
    /// The model's own Cartesian frame (metres, Z up): a local engineering CRS.
    #[default]
    Local,
    /// An EPSG code with its OGC WKT (version 1) definition.
    Epsg {
        /// The code.
        code: u32,
        /// Its WKT.
        wkt: String,
    },
    /// A WKT definition given by the user.
    Wkt(String),
}

/// Why a CRS could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CrsError {
    /// An EPSG code bim2scan has no definition for.
    #[error(
        "EPSG:{0} is not among the CRSs bim2scan defines itself (WGS 84 / UTM 32601–32660 and \
         32701–32760, ETRS89 / UTM 25828–25838, WGS 84 4326); pass its WKT (OGC WKT 1) instead, as a string or @FILE"
    )]
    UnknownEpsg(u32),
    /// Not `EPSG:n`, `@file` or WKT.
    #[error("'{0}' is not a CRS: give EPSG:<code>, a WKT string or @<file with WKT>")]
    Syntax(String),
    /// A WKT file that cannot be read.
    #[error("cannot read the CRS file {path}: {source}")]
    File {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

impl Crs {
    /// Parses `EPSG:<code>`, `@<file>` (WKT in a file) or a WKT string.
    pub fn parse(s: &str) -> Result<Crs, CrsError> {
        let t = s.trim();
        if let Some(code) = t.strip_prefix("EPSG:").or_else(|| t.strip_prefix("epsg:")) {
            let code: u32 = code
                .trim()
                .parse()
                .map_err(|_| CrsError::Syntax(s.into()))?;
            let wkt = epsg_wkt(code).ok_or(CrsError::UnknownEpsg(code))?;
            return Ok(Crs::Epsg { code, wkt });
        }
        if let Some(path) = t.strip_prefix('@') {
            let text = std::fs::read_to_string(path).map_err(|source| CrsError::File {
                path: path.into(),
                source,
            })?;
            return Crs::wkt_checked(text.trim(), s);
        }
        let head = t.split('[').next().unwrap_or("");
        if !head.is_empty()
            && head
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
        {
            return Crs::wkt_checked(t, s);
        }
        Err(CrsError::Syntax(s.into()))
    }

    /// WKT text that a LAS VLR can hold (balanced brackets, under 64 KiB).
    fn wkt_checked(t: &str, given: &str) -> Result<Crs, CrsError> {
        let balanced = t.ends_with(']') && t.matches('[').count() == t.matches(']').count();
        if !balanced || t.len() >= 65_000 {
            return Err(CrsError::Syntax(given.chars().take(80).collect()));
        }
        Ok(Crs::Wkt(t.to_string()))
    }

    /// The OGC WKT text.
    pub fn wkt(&self) -> String {
        match self {
            Crs::Local => LOCAL_WKT.to_string(),
            Crs::Epsg { wkt, .. } => wkt.clone(),
            Crs::Wkt(w) => w.clone(),
        }
    }

    /// Short description for reports (`EPSG:25832`, `local engineering`, `WKT`).
    pub fn label(&self) -> String {
        match self {
            Crs::Local => "local engineering (model frame, metres)".into(),
            Crs::Epsg { code, .. } => format!("EPSG:{code}"),
            Crs::Wkt(w) => w.split('"').nth(1).unwrap_or("WKT").to_string(),
        }
    }
}

/// The model's frame: a local engineering CRS in metres, X east, Y north, Z up.
pub const LOCAL_WKT: &str = "LOCAL_CS[\"bim2scan model frame\",LOCAL_DATUM[\"model origin\",0],UNIT[\"metre\",1],AXIS[\"X\",EAST],AXIS[\"Y\",NORTH],AXIS[\"Z\",UP]]";

/// WKT 1 of the EPSG codes bim2scan defines itself: the UTM zones of WGS 84 and ETRS89, and
/// WGS 84 geographic.
pub fn epsg_wkt(code: u32) -> Option<String> {
    let wgs84 = r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4326"]]"#;
    let etrs89 = r#"GEOGCS["ETRS89",DATUM["European_Terrestrial_Reference_System_1989",SPHEROID["GRS 1980",6378137,298.257222101,AUTHORITY["EPSG","7019"]],AUTHORITY["EPSG","6258"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4258"]]"#;
    let (geog, datum, zone, south) = match code {
        4326 => return Some(wgs84.to_string()),
        32601..=32660 => (wgs84, "WGS 84", code - 32600, false),
        32701..=32760 => (wgs84, "WGS 84", code - 32700, true),
        25828..=25838 => (etrs89, "ETRS89", code - 25800, false),
        _ => return None,
    };
    let meridian = -183 + 6 * zone as i32;
    Some(format!(
        r#"PROJCS["{datum} / UTM zone {zone}{hemi}",{geog},PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",0],PARAMETER["central_meridian",{meridian}],PARAMETER["scale_factor",0.9996],PARAMETER["false_easting",500000],PARAMETER["false_northing",{fnorth}],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","{code}"]]"#,
        hemi = if south { "S" } else { "N" },
        fnorth = if south { 10_000_000 } else { 0 },
    ))
}

/// A file's creation date (UTC).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct CreationDate {
    /// Year.
    pub year: u16,
    /// Day of the year, 1 = 1 January.
    pub day_of_year: u16,
}

impl Default for CreationDate {
    /// 1 January 2000: fixed, so runs are reproducible (override with `SOURCE_DATE_EPOCH` or
    /// `--creation-date`).
    fn default() -> Self {
        CreationDate {
            year: 2000,
            day_of_year: 1,
        }
    }
}

impl CreationDate {
    /// From seconds since 1970-01-01 UTC (`SOURCE_DATE_EPOCH`).
    pub fn from_unix(secs: i64) -> CreationDate {
        let days = secs.div_euclid(86_400);
        let (y, m, d) = civil_from_days(days);
        CreationDate::from_ymd(y as u16, m, d).unwrap_or_default()
    }

    /// From a calendar date; `None` when it does not exist.
    pub fn from_ymd(year: u16, month: u32, day: u32) -> Option<CreationDate> {
        let lengths = month_lengths(year);
        if !(1..=12).contains(&month) || day == 0 || day > lengths[month as usize - 1] {
            return None;
        }
        let before: u32 = lengths[..month as usize - 1].iter().sum();
        Some(CreationDate {
            year,
            day_of_year: (before + day) as u16,
        })
    }

    /// Parses `YYYY-MM-DD`.
    pub fn parse(s: &str) -> Option<CreationDate> {
        let mut it = s.trim().split('-');
        let (y, m, d) = (
            it.next()?.parse().ok()?,
            it.next()?.parse().ok()?,
            it.next()?.parse().ok()?,
        );
        if it.next().is_some() {
            return None;
        }
        CreationDate::from_ymd(y, m, d)
    }

    /// Calendar month and day.
    pub fn month_day(&self) -> (u32, u32) {
        let lengths = month_lengths(self.year);
        let mut d = self.day_of_year as u32;
        for (m, len) in lengths.iter().enumerate() {
            if d <= *len {
                return (m as u32 + 1, d);
            }
            d -= len;
        }
        (12, 31)
    }

    /// Seconds since 1970-01-01 UTC at midnight of the date.
    pub fn unix_seconds(&self) -> i64 {
        let (m, d) = self.month_day();
        days_from_civil(self.year as i64, m, d) * 86_400
    }
}

/// Days of each month of `year` (Gregorian).
// `%` rather than `is_multiple_of`, which is newer than the declared rust-version.
#[allow(clippy::manual_is_multiple_of)]
fn month_lengths(year: u16) -> [u32; 12] {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ]
}

/// Days since 1970-01-01 → (year, month, day) (H. Hinnant's civil calendar algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = if m > 2 { m - 3 } else { m + 9 } as i64;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The scanner that "took" the scan (E57 sensor fields).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sensor {
    /// Manufacturer.
    pub vendor: String,
    /// Model.
    pub model: String,
    /// Serial number (the simulated instrument's: the preset id).
    pub serial: String,
}

/// File-level metadata shared by every file of a survey.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FileMeta {
    /// Coordinate reference system.
    pub crs: Crs,
    /// Creation date.
    pub created: CreationDate,
    /// What identifies the survey (e.g. a digest of its manifest's inputs and settings): the
    /// source of every GUID written. Empty: identifiers derive from the file name only.
    pub identity: String,
    /// Scan position names by scan index.
    pub scan_names: Vec<String>,
    /// Sensor.
    pub sensor: Sensor,
}

impl FileMeta {
    /// A name-based UUID (RFC 9562 version 8, SHA-256 of the survey identity and `name`):
    /// unique per survey and object, the same on every run.
    pub fn uuid(&self, name: &str) -> String {
        let mut h = Sha256::new();
        h.update(b"bim2scan uuid\0");
        h.update(self.identity.as_bytes());
        h.update([0]);
        h.update(name.as_bytes());
        let mut b: [u8; 16] = h.finalize()[..16].try_into().expect("16 bytes");
        b[6] = (b[6] & 0x0F) | 0x80; // version 8
        b[8] = (b[8] & 0x3F) | 0x80; // RFC variant
        let x: String = b.iter().map(|v| format!("{v:02x}")).collect();
        format!(
            "{}-{}-{}-{}-{}",
            &x[..8],
            &x[8..12],
            &x[12..16],
            &x[16..20],
            &x[20..]
        )
    }

    /// The name of scan `index` (its position's name, or `scan_NNN`).
    pub fn scan_name(&self, index: usize) -> String {
        self.scan_names
            .get(index)
            .cloned()
            .unwrap_or_else(|| format!("scan_{index:03}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crs_parsing() {
        let c = Crs::parse("EPSG:25832").unwrap();
        let w = c.wkt();
        assert!(w.starts_with("PROJCS[\"ETRS89 / UTM zone 32N\""), "{w}");
        assert!(w.contains("central_meridian\",9]"));
        assert!(Crs::parse("EPSG:32733")
            .unwrap()
            .wkt()
            .contains("false_northing\",10000000]"));
        assert!(matches!(
            Crs::parse("EPSG:2056"),
            Err(CrsError::UnknownEpsg(2056))
        ));
        assert!(matches!(Crs::parse("PROJCS[\"x\"]"), Ok(Crs::Wkt(_))));
        assert!(Crs::parse("utm32").is_err());
        // Balanced brackets in every WKT we write.
        for w in [
            LOCAL_WKT.to_string(),
            epsg_wkt(4326).unwrap(),
            epsg_wkt(32632).unwrap(),
        ] {
            let open = w.matches('[').count();
            assert_eq!(open, w.matches(']').count(), "{w}");
        }
    }

    #[test]
    fn dates() {
        let d = CreationDate::parse("2024-03-01").unwrap();
        assert_eq!((d.year, d.day_of_year), (2024, 61));
        assert_eq!(d.month_day(), (3, 1));
        assert_eq!(CreationDate::from_unix(d.unix_seconds()), d);
        // 2000-01-01T00:00:00Z.
        assert_eq!(
            CreationDate::from_unix(946_684_800),
            CreationDate::default()
        );
        assert!(CreationDate::parse("2023-02-29").is_none());
        assert_eq!(CreationDate::from_unix(1_700_000_000).day_of_year, 318); // 2023-11-14
    }

    #[test]
    fn uuids_are_stable_and_distinct() {
        let m = FileMeta {
            identity: "survey A".into(),
            ..Default::default()
        };
        let a = m.uuid("file");
        assert_eq!(a, m.uuid("file"));
        assert_ne!(a, m.uuid("scan 0"));
        let other = FileMeta {
            identity: "survey B".into(),
            ..Default::default()
        };
        assert_ne!(a, other.uuid("file"));
        assert_eq!(a.len(), 36);
        assert_eq!(&a[14..15], "8");
    }
}
