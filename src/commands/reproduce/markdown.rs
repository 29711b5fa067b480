//! Small Markdown helpers for the report: tables and number formats (fixed formats only, so the
//! report's bytes depend on the numbers alone).

use losloc::report::reproduce::paper;

/// A Markdown table.
pub(crate) struct Table {
    header: Vec<String>,
    right: Vec<bool>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these columns; a column whose name starts with `>` is right-aligned (the `>` is
    /// dropped).
    pub fn new(columns: &[&str]) -> Table {
        Table {
            header: columns
                .iter()
                .map(|c| c.trim_start_matches('>').to_string())
                .collect(),
            right: columns.iter().map(|c| c.starts_with('>')).collect(),
            rows: Vec::new(),
        }
    }

    /// Adds a row (missing cells are empty).
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// The table's text, ending with a newline.
    pub fn render(&self) -> String {
        let line = |cells: &[String]| {
            let mut s = String::from("|");
            for i in 0..self.header.len() {
                s.push(' ');
                s.push_str(cells.get(i).map_or("", |c| c.as_str()));
                s.push_str(" |");
            }
            s.push('\n');
            s
        };
        let mut out = line(&self.header);
        out.push('|');
        for r in &self.right {
            out.push_str(if *r { " ---: |" } else { " --- |" });
        }
        out.push('\n');
        for row in &self.rows {
            out.push_str(&line(row));
        }
        out
    }
}

/// A share as a percentage with one decimal: `44.1%`.
pub(crate) fn pct(count: u64, total: u64) -> String {
    if total == 0 {
        return "n/a".into();
    }
    format!("{:.1}%", 100.0 * count as f64 / total as f64)
}

/// A fraction in `[0, 1]` as a percentage with one decimal.
pub(crate) fn pct_f(share: f64) -> String {
    format!("{:.1}%", 100.0 * share)
}

/// Six decimals, as the paper prints offsets; `-0.000000` is printed `0.000000`.
pub(crate) fn f6(v: f64) -> String {
    paper::printed(v)
}

/// An optional value with six decimals, `-` for none.
pub(crate) fn f6o(v: Option<f64>) -> String {
    v.map_or("-".into(), f6)
}

/// A small magnitude in scientific notation with two significant digits: `6.1e-7`.
pub(crate) fn sci(v: f64) -> String {
    format!("{v:.1e}")
}

/// An integer with thousands separators: `20,000` (indicatif's grouping, as the progress line
/// prints counts).
pub(crate) fn int(n: u64) -> String {
    indicatif::HumanCount(n).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(pct(441, 1000), "44.1%");
        assert_eq!(pct(1, 0), "n/a");
        assert_eq!(f6(-1e-9), "0.000000");
        assert_eq!(f6(0.1867856), "0.186786");
        assert_eq!(sci(6.13e-7), "6.1e-7");
        assert_eq!(int(20000), "20,000");
        assert_eq!(int(999), "999");
        assert_eq!(int(1000000), "1,000,000");
    }

    #[test]
    fn table_renders_alignment() {
        let mut t = Table::new(&["a", ">b"]);
        t.row(vec!["x".into(), "1".into()]);
        assert_eq!(t.render(), "| a | b |\n| --- | ---: |\n| x | 1 |\n");
    }
}
