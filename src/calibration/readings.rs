//! The readings file of a calibration campaign (`docs/calibration.md`): one CSV row per ray
//! reading, a header naming the columns (in any order), `#` comment lines, `.` as the decimal
//! point. This module reads and writes it, whichever program wrote it.
//!
//! Columns: `pose` (integer >= 0), `q1`..`q6` (mm, the controller's joints at that pose, the same
//! on every row of a pose), `ax_rad`, `az_rad` (the commanded steering angles), `x_mm`, `z_mm`
//! (what the PSD read) and, optionally, `sigma_mm` (each coordinate's standard deviation).

use std::fmt::Write as _;

/// The columns every file has, in the order [`write()`] puts them.
pub const REQUIRED_COLUMNS: [&str; 11] = [
    "pose", "q1", "q2", "q3", "q4", "q5", "q6", "ax_rad", "az_rad", "x_mm", "z_mm",
];

/// The optional column.
pub const SIGMA_COLUMN: &str = "sigma_mm";

/// One ray reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayReading {
    /// The measurement pose it belongs to.
    pub pose: u64,
    /// The controller's joint values at that pose (mm).
    pub q_mm: [f64; 6],
    /// The commanded steering angles `[ax, az]` (rad).
    pub steering_rad: [f64; 2],
    /// What the PSD read `[x, z]` (mm).
    pub xz_mm: [f64; 2],
    /// The standard deviation of each coordinate (mm), where the file gives it.
    pub sigma_mm: Option<f64>,
}

/// Why a readings file cannot be read. Lines count from 1, the header's included.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReadingsError {
    /// No header row (the file is empty or only comments).
    #[error("no header row (expected the columns {})", REQUIRED_COLUMNS.join(","))]
    NoHeader,
    /// A required column is absent from the header.
    #[error("line {line}: the header has no column `{column}`")]
    MissingColumn {
        /// The header's line.
        line: usize,
        /// The column.
        column: &'static str,
    },
    /// A column the format does not know.
    #[error("line {line}: unknown column `{column}` (known: {}, {SIGMA_COLUMN})", REQUIRED_COLUMNS.join(", "))]
    UnknownColumn {
        /// The header's line.
        line: usize,
        /// The column.
        column: String,
    },
    /// A column named twice.
    #[error("line {line}: column `{column}` appears twice")]
    DuplicateColumn {
        /// The header's line.
        line: usize,
        /// The column.
        column: String,
    },
    /// A row with another number of fields than the header.
    #[error("line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        /// The row's line.
        line: usize,
        /// The header's field count.
        expected: usize,
        /// The row's.
        found: usize,
    },
    /// A field that is not a finite number (NaN, infinite, or not a number at all).
    #[error("line {line}, column `{column}`: `{text}` is not a finite number")]
    NotFinite {
        /// The row's line.
        line: usize,
        /// The column.
        column: &'static str,
        /// The field.
        text: String,
    },
    /// A `pose` that is not an integer >= 0.
    #[error("line {line}, column `pose`: `{text}` is not an integer >= 0")]
    BadPose {
        /// The row's line.
        line: usize,
        /// The field.
        text: String,
    },
    /// A `sigma_mm` that is not positive.
    #[error("line {line}, column `sigma_mm`: {value} is not > 0")]
    BadSigma {
        /// The row's line.
        line: usize,
        /// The value.
        value: f64,
    },
    /// A row whose joints differ from those of its pose's first row.
    #[error(
        "line {line}, column `{column}`: pose {pose} has {value} here but {first} on line {first_line} \
         (the rows of a pose share its joints)"
    )]
    PoseJointsDisagree {
        /// The row's line.
        line: usize,
        /// The joint's column.
        column: &'static str,
        /// The pose.
        pose: u64,
        /// This row's value.
        value: f64,
        /// The pose's first row's value.
        first: f64,
        /// The pose's first row's line.
        first_line: usize,
    },
    /// A header and no reading.
    #[error("no readings (only a header)")]
    Empty,
}

/// Where each known column sits in a row.
struct Layout {
    required: [usize; 11],
    sigma: Option<usize>,
    fields: usize,
}

fn layout(header: &str, line: usize) -> Result<Layout, ReadingsError> {
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut required = [usize::MAX; 11];
    let mut sigma = None;
    for (at, name) in names.iter().enumerate() {
        let slot = match REQUIRED_COLUMNS.iter().position(|c| c == name) {
            Some(k) => &mut required[k],
            None if *name == SIGMA_COLUMN => sigma.get_or_insert(usize::MAX),
            None => {
                return Err(ReadingsError::UnknownColumn {
                    line,
                    column: (*name).to_string(),
                })
            }
        };
        if *slot != usize::MAX {
            return Err(ReadingsError::DuplicateColumn {
                line,
                column: (*name).to_string(),
            });
        }
        *slot = at;
    }
    if let Some(k) = required.iter().position(|&a| a == usize::MAX) {
        return Err(ReadingsError::MissingColumn {
            line,
            column: REQUIRED_COLUMNS[k],
        });
    }
    Ok(Layout {
        required,
        sigma,
        fields: names.len(),
    })
}

fn number(text: &str, line: usize, column: &'static str) -> Result<f64, ReadingsError> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ReadingsError::NotFinite {
            line,
            column,
            text: text.to_string(),
        }),
    }
}

fn row(text: &str, line: usize, l: &Layout) -> Result<RayReading, ReadingsError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != l.fields {
        return Err(ReadingsError::FieldCount {
            line,
            expected: l.fields,
            found: fields.len(),
        });
    }
    let pose_text = fields[l.required[0]];
    let pose = pose_text
        .parse::<u64>()
        .map_err(|_| ReadingsError::BadPose {
            line,
            text: pose_text.to_string(),
        })?;
    let mut v = [0.0; 10];
    for (k, slot) in v.iter_mut().enumerate() {
        *slot = number(fields[l.required[k + 1]], line, REQUIRED_COLUMNS[k + 1])?;
    }
    let sigma_mm = match l.sigma {
        None => None,
        Some(at) => {
            let s = number(fields[at], line, SIGMA_COLUMN)?;
            if !(s > 0.0) {
                return Err(ReadingsError::BadSigma { line, value: s });
            }
            Some(s)
        }
    };
    Ok(RayReading {
        pose,
        q_mm: std::array::from_fn(|i| v[i]),
        steering_rad: [v[6], v[7]],
        xz_mm: [v[8], v[9]],
        sigma_mm,
    })
}

/// Every row of a pose has the joints of its first row. `rows` carry their lines (or, for rows
/// that come from no file, whatever numbers their caller names them by).
///
/// # Errors
/// [`ReadingsError::PoseJointsDisagree`] for the first row that differs.
pub fn check_poses(rows: &[(usize, RayReading)]) -> Result<(), ReadingsError> {
    let mut first: std::collections::BTreeMap<u64, (usize, [f64; 6])> = Default::default();
    for (line, r) in rows {
        let (first_line, q) = *first.entry(r.pose).or_insert((*line, r.q_mm));
        if let Some(i) = (0..6).find(|&i| q[i].to_bits() != r.q_mm[i].to_bits()) {
            return Err(ReadingsError::PoseJointsDisagree {
                line: *line,
                column: REQUIRED_COLUMNS[i + 1],
                pose: r.pose,
                value: r.q_mm[i],
                first: q[i],
                first_line,
            });
        }
    }
    Ok(())
}

/// The readings of a file's text, in file order, with each one's line.
///
/// # Errors
/// The first problem found, naming its line and column.
pub fn parse_with_lines(text: &str) -> Result<Vec<(usize, RayReading)>, ReadingsError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or(ReadingsError::NoHeader)?;
    let l = layout(header, header_line)?;
    let rows = lines
        .map(|(line, t)| row(t, line, &l).map(|r| (line, r)))
        .collect::<Result<Vec<_>, _>>()?;
    if rows.is_empty() {
        return Err(ReadingsError::Empty);
    }
    check_poses(&rows)?;
    Ok(rows)
}

/// The readings of a file's text, in file order.
///
/// # Errors
/// See [`parse_with_lines`].
pub fn parse(text: &str) -> Result<Vec<RayReading>, ReadingsError> {
    Ok(parse_with_lines(text)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// The file of `rows`: the `comments` (each on a `# ` line), the header, one row per reading.
/// Numbers are written in the shortest form that reads back to the same bits; `sigma_mm` is
/// written when every row has one.
pub fn write(rows: &[RayReading], comments: &[String]) -> String {
    let mut out = String::new();
    for c in comments {
        let _ = writeln!(out, "# {c}");
    }
    let sigma = !rows.is_empty() && rows.iter().all(|r| r.sigma_mm.is_some());
    out.push_str(&REQUIRED_COLUMNS.join(","));
    if sigma {
        let _ = write!(out, ",{SIGMA_COLUMN}");
    }
    out.push('\n');
    for r in rows {
        let _ = write!(out, "{}", r.pose);
        for v in r.q_mm.iter().chain(&r.steering_rad).chain(&r.xz_mm) {
            let _ = write!(out, ",{v:?}");
        }
        if let (true, Some(s)) = (sigma, r.sigma_mm) {
            let _ = write!(out, ",{s:?}");
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<RayReading> {
        (0..6)
            .map(|k| RayReading {
                pose: k / 3,
                q_mm: [0.1 * (k / 3) as f64, -2.5, 3.0, 1e-7, 0.0, -0.333],
                steering_rad: [0.01 * k as f64, -0.0133],
                xz_mm: [4.000000001 - k as f64, -3.9999],
                sigma_mm: Some(1e-4),
            })
            .collect()
    }

    #[test]
    fn what_is_written_reads_back_bit_for_bit() {
        let rows = sample();
        let text = write(&rows, &["a campaign".into()]);
        assert!(text.starts_with("# a campaign\npose,q1,"));
        assert_eq!(parse(&text).unwrap(), rows);
        let none: Vec<_> = rows
            .iter()
            .map(|r| RayReading {
                sigma_mm: None,
                ..*r
            })
            .collect();
        let text = write(&none, &[]);
        assert!(!text.contains("sigma_mm"));
        assert_eq!(parse(&text).unwrap(), none);
    }

    #[test]
    fn permuted_columns_and_comments_read_the_same() {
        let rows = sample();
        let mine = write(&rows, &[]);
        // Another program's file: the columns reversed, spaces, comments, blank lines, CRLF.
        let mut other = String::from("# written elsewhere\r\n\n");
        for line in mine.lines() {
            let mut f: Vec<&str> = line.split(',').collect();
            f.reverse();
            other.push_str(&f.join(" , "));
            other.push_str("\r\n# between rows\r\n");
        }
        assert_eq!(parse(&other).unwrap(), rows);
    }

    fn err(text: &str) -> ReadingsError {
        parse(text).unwrap_err()
    }

    const HEAD: &str = "pose,q1,q2,q3,q4,q5,q6,ax_rad,az_rad,x_mm,z_mm";

    #[test]
    fn bad_input_names_its_line_and_column() {
        assert_eq!(err("# only\n"), ReadingsError::NoHeader);
        assert_eq!(err(&format!("{HEAD}\n")), ReadingsError::Empty);
        let e = err("pose,q1,q2,q3,q4,q5,q6,ax_rad,az_rad,x_mm\n");
        assert_eq!(
            e,
            ReadingsError::MissingColumn {
                line: 1,
                column: "z_mm"
            }
        );
        assert!(e.to_string().contains("line 1") && e.to_string().contains("z_mm"));
        let e = err(&format!("#c\n{HEAD},q7\n"));
        assert_eq!(
            e,
            ReadingsError::UnknownColumn {
                line: 2,
                column: "q7".into()
            }
        );
        let e = err(&format!("{HEAD},x_mm\n"));
        assert!(matches!(e, ReadingsError::DuplicateColumn { line: 1, .. }));
        let e = err(&format!("{HEAD}\n0,0,0,0,0,0,0,0,0,1,NaN\n"));
        assert_eq!(
            e,
            ReadingsError::NotFinite {
                line: 2,
                column: "z_mm",
                text: "NaN".into()
            }
        );
        assert!(e.to_string().contains("line 2, column `z_mm`"));
        let e = err(&format!("{HEAD}\n0,0,0,inf,0,0,0,0,0,1,1\n"));
        assert!(matches!(e, ReadingsError::NotFinite { column: "q3", .. }));
        let e = err(&format!("{HEAD}\n1.5,0,0,0,0,0,0,0,0,1,1\n"));
        assert!(matches!(e, ReadingsError::BadPose { line: 2, .. }));
        let e = err(&format!("{HEAD}\n-1,0,0,0,0,0,0,0,0,1,1\n"));
        assert!(matches!(e, ReadingsError::BadPose { line: 2, .. }));
        let e = err(&format!("{HEAD}\n0,0,0,0,0,0,0,0,0,1\n"));
        assert!(matches!(
            e,
            ReadingsError::FieldCount {
                line: 2,
                expected: 11,
                found: 10
            }
        ));
        let e = err(&format!(
            "{HEAD}\n0,0,0,0,0,0,0,0,0,1,1\n1,5,0,0,0,0,0,0,0,1,1\n#\n0,0,0,0,0,0.5,0,0,0,2,2\n"
        ));
        assert!(matches!(
            e,
            ReadingsError::PoseJointsDisagree {
                line: 5,
                column: "q5",
                pose: 0,
                first_line: 2,
                ..
            }
        ));
        let e = err(&format!("{HEAD},sigma_mm\n0,0,0,0,0,0,0,0,0,1,1,0\n"));
        assert!(matches!(e, ReadingsError::BadSigma { line: 2, .. }));
    }
}
