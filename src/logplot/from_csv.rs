//! The per-step CSV of `--log` (columns of [`crate::steplog`], the paper's frames) as
//! [`FlightData`].

use super::flight::{break_wraps, Axes3, FlightData, Series, PAPER_FRAMES};
use anyhow::{bail, Context, Result};
use std::collections::HashMap;

/// Columns by name, as parsed numbers.
struct Columns {
    t: Vec<f64>,
    by_name: HashMap<String, Vec<f64>>,
}

impl Columns {
    fn series(&self, name: &str) -> Option<Series> {
        let v = self.by_name.get(name)?;
        Some(self.t.iter().copied().zip(v.iter().copied()).collect())
    }

    fn triple(&self, names: [&str; 3]) -> Option<Axes3> {
        Some([self.series(names[0])?, self.series(names[1])?, self.series(names[2])?])
    }
}

fn parse(text: &str) -> Result<Columns> {
    let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().context("reading the CSV header")?.iter().map(str::to_string).collect();
    if header.first().map(String::as_str) != Some("t") {
        bail!("the first column is not `t` (a step-log CSV starts `{}`)", crate::steplog::HEADER);
    }
    let records: Vec<_> = reader.records().collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for (row, record) in records.iter().enumerate() {
        // Line 1 is the header.
        let line = row + 2;
        let parsed = record.as_ref().map_err(|e| anyhow::anyhow!("{e}")).and_then(|record| {
            (0..header.len())
                .map(|i| {
                    let field = record.get(i).unwrap_or("").trim();
                    field.parse::<f64>().with_context(|| format!("line {line}, column {}: '{field}'", header[i]))
                })
                .collect::<Result<Vec<f64>>>()
        });
        match parsed {
            Ok(values) => cols.iter_mut().zip(values).for_each(|(c, v)| c.push(v)),
            // A last line cut short (the flight ended in a crash) is left out.
            Err(_) if row + 1 == records.len() => break,
            Err(e) => return Err(e),
        }
    }
    if cols[0].is_empty() {
        bail!("the CSV has a header but no rows");
    }
    let t = cols.remove(0);
    let by_name = header.into_iter().skip(1).zip(cols).collect();
    Ok(Columns { t, by_name })
}

/// The figures' data from step-log CSV `text` named `source`.
pub fn flight_data(text: &str, source: &str) -> Result<FlightData> {
    let c = parse(text)?;
    let mut d = FlightData::new(source, PAPER_FRAMES);
    d.attitude = c.triple(["phi", "theta", "psi"]).map(|[r, p, y]| [r, p, break_wraps(y)]);
    d.rates = c.triple(["p", "q", "r"]);
    d.rates_sp = c.triple(["p_d", "q_d", "r_d"]);
    d.torque = c.triple(["tau_p", "tau_q", "tau_r"]);
    d.thrust = c.series("thrust");
    d.position = c.triple(["x", "y", "z"]);
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_by_name_and_clear_errors() {
        let text = format!("{}\n0,1,2,3,0,0,0,0.1,0.2,0.3,1,2,3,23.5,0,0,0,1,2,3\n", crate::steplog::HEADER);
        let d = flight_data(&text, "x.csv").unwrap();
        assert_eq!(d.position.as_ref().unwrap()[1], vec![(0.0, 2.0)]);
        assert_eq!(d.thrust, Some(vec![(0.0, 23.5)]));
        assert!(d.attitude_sp.is_none() && d.estimates.is_none());
        let err = flight_data("t,x\n0,abc\n1,2\n", "x.csv").unwrap_err();
        assert!(format!("{err:#}").contains("line 2, column x"), "{err:#}");
        assert!(flight_data("t,x\n", "x.csv").is_err());
        // A cut last line is left out.
        let d = flight_data("t,x,y,z\n0,1,2,3\n1,1,2\n", "x.csv").unwrap();
        assert_eq!(d.position.unwrap()[0], vec![(0.0, 1.0)]);
        assert!(flight_data("x,t\n1,2\n", "x.csv").is_err());
    }
}
