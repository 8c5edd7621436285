//! CSV inputs of the regime map: observed points and the stagnant cone band.

use std::fmt;

use granbub_model::{ConeBand, Regime};

/// Where a regime-map point comes from (drawn differently, as in Fig. 4 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    /// An Euler-Lagrange / DEM simulation: symbol filled in its region's colour, black edge.
    Sim,
    /// An experiment: black filled symbol.
    Exp,
}

impl Source {
    /// The CSV name (`sim`, `exp`).
    pub fn name(self) -> &'static str {
        match self {
            Source::Sim => "sim",
            Source::Exp => "exp",
        }
    }
}

/// One observed cluster on the regime map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// d* = d_c / d_b.
    pub d_star: f64,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub delta_rho: f64,
    /// The regime observed.
    pub regime: Regime,
    /// Simulation or experiment.
    pub source: Source,
}

/// A CSV error with its 1-based line number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvError {
    /// 1-based line number in the file.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for CsvError {}

fn err(line: usize, message: impl Into<String>) -> CsvError {
    CsvError {
        line,
        message: message.into(),
    }
}

/// Splits a CSV text into (line number, fields) of non-empty, non-comment (`#`) lines, checking
/// that the first such line is exactly `header`.
fn rows<'a>(text: &'a str, header: &[&str]) -> Result<Vec<(usize, Vec<&'a str>)>, CsvError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let expected = header.join(",");
    match lines.next() {
        None => {
            return Err(err(
                1,
                format!("empty file: expected the header '{expected}'"),
            ))
        }
        Some((n, l)) => {
            let got: Vec<&str> = l.split(',').map(str::trim).collect();
            if got != header {
                return Err(err(n, format!("header is '{l}', expected '{expected}'")));
            }
        }
    }
    let mut out = Vec::new();
    for (n, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != header.len() {
            return Err(err(
                n,
                format!(
                    "expected {} fields ({expected}), found {}",
                    header.len(),
                    fields.len()
                ),
            ));
        }
        out.push((n, fields));
    }
    Ok(out)
}

fn number(line: usize, name: &str, s: &str, min_exclusive: Option<f64>) -> Result<f64, CsvError> {
    let v: f64 = s
        .parse()
        .map_err(|_| err(line, format!("{name} '{s}' is not a number")))?;
    if !v.is_finite() {
        return Err(err(line, format!("{name} = {s} is not a finite number")));
    }
    match min_exclusive {
        Some(m) if v <= m => Err(err(line, format!("{name} = {s} must be > {m}"))),
        None if v < 0.0 => Err(err(line, format!("{name} = {s} must be >= 0"))),
        _ => Ok(v),
    }
}

/// Parses regime-map points: header `d_star,drho,regime,source`, with d* > 0, Δρ* ≥ 0,
/// `regime` one of the five snake_case names and `source` `sim` or `exp`.
/// Blank lines and lines starting with `#` are skipped.
pub fn parse_points_csv(text: &str) -> Result<Vec<MapPoint>, CsvError> {
    rows(text, &["d_star", "drho", "regime", "source"])?
        .into_iter()
        .map(|(n, f)| {
            let d_star = number(n, "d_star", f[0], Some(0.0))?;
            let delta_rho = number(n, "drho", f[1], None)?;
            let regime = f[2].parse::<Regime>().map_err(|e| err(n, e.to_string()))?;
            let source = match f[3] {
                "sim" => Source::Sim,
                "exp" => Source::Exp,
                other => {
                    return Err(err(
                        n,
                        format!("source '{other}' is not allowed: use 'sim' or 'exp'"),
                    ))
                }
            };
            Ok(MapPoint {
                d_star,
                delta_rho,
                regime,
                source,
            })
        })
        .collect()
}

/// Parses a stagnant cone band: header `d_star,drho_upper`, rows with strictly increasing d* > 0
/// and Δρ*_upper ≥ 1, at least two rows (see [`ConeBand`]).
pub fn parse_cone_csv(text: &str) -> Result<ConeBand, CsvError> {
    let rows = rows(text, &["d_star", "drho_upper"])?;
    let mut points = Vec::with_capacity(rows.len());
    let mut last_line = 1;
    for (n, f) in rows {
        let d = number(n, "d_star", f[0], Some(0.0))?;
        let up = number(n, "drho_upper", f[1], None)?;
        if up < 1.0 {
            return Err(err(
                n,
                format!("drho_upper = {up} must be >= 1 (the cone starts at Δρ* = 1)"),
            ));
        }
        if let Some(&(prev, _)) = points.last() {
            if d <= prev {
                return Err(err(
                    n,
                    format!("d_star = {d} must be larger than the previous row's {prev}"),
                ));
            }
        }
        points.push((d, up));
        last_line = n;
    }
    ConeBand::new(points).map_err(|e| err(last_line, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_parse_and_report_line_numbers() {
        let ok = "# Fig. 5\nd_star,drho,regime,source\n1.75,0.5,rising_bubble,sim\n\n2, 0.9 ,rising_finger,exp\n";
        let pts = parse_points_csv(ok).unwrap();
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[1].regime, Regime::RisingFinger);
        assert_eq!(pts[1].source, Source::Exp);

        let bad =
            "d_star,drho,regime,source\n1.75,0.5,rising_bubble,sim\n1,abc,rising_bubble,sim\n";
        let e = parse_points_csv(bad).unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.to_string().contains("drho 'abc'"), "{e}");
        assert_eq!(parse_points_csv("d,drho\n").unwrap_err().line, 1);
        let e = parse_points_csv("d_star,drho,regime,source\n1,1,boiling,sim\n").unwrap_err();
        assert!(e.line == 2 && e.message.contains("boiling"), "{e}");
        let e =
            parse_points_csv("d_star,drho,regime,source\n-1,1,rising_bubble,sim\n").unwrap_err();
        assert!(e.message.contains("> 0"), "{e}");
        let e =
            parse_points_csv("d_star,drho,regime,source\n1,NaN,rising_bubble,sim\n").unwrap_err();
        assert!(e.message.contains("finite"), "{e}");
        let e = parse_points_csv("d_star,drho,regime,source\n1,1,rising_bubble\n").unwrap_err();
        assert!(e.message.contains("expected 4 fields"), "{e}");
        let e = parse_points_csv("d_star,drho,regime,source\n1,1,rising_bubble,lab\n").unwrap_err();
        assert!(e.message.contains("'sim' or 'exp'"), "{e}");
    }

    #[test]
    fn cone_parses_and_validates() {
        let band = parse_cone_csv("d_star,drho_upper\n1.1,1.05\n2,1.4\n3,1.6\n").unwrap();
        assert_eq!(band.points().len(), 3);
        let e = parse_cone_csv("d_star,drho_upper\n1.1,1.05\n1.0,1.4\n").unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_cone_csv("d_star,drho_upper\n1.1,0.5\n2,1.4\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(parse_cone_csv("d_star,drho_upper\n1.1,1.2\n").is_err());
    }
}
