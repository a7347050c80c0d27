//! SUMO route files: vehicle types (car-following model and its parameters, lane-change
//! model attributes such as `lcCooperative`, `sigma`, `speedFactor`) and routes, written as
//! XML. Attributes are passed by SUMO's own names, so every model SUMO knows can be set.
//!
//! ```
//! use traci::routes::{Route, VehicleType, routes_xml};
//!
//! let idm = VehicleType::new("idm")
//!     .attr("carFollowModel", "IDM")
//!     .attr("accel", 1.5)
//!     .attr("lcCooperative", 1.0);
//! let xml = routes_xml(&[idm], &[Route::new("main", &["in", "out"])]);
//! assert!(xml.contains(r#"<vType id="idm" carFollowModel="IDM" accel="1.5" lcCooperative="1"/>"#));
//! assert!(xml.contains(r#"<route id="main" edges="in out"/>"#));
//! ```

use std::fmt::{Display, Write as _};
use std::path::Path;

use crate::error::{Error, Result};

/// A `<vType>`: an id and SUMO attributes in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleType {
    /// The type id.
    pub id: String,
    /// `(name, value)` pairs, e.g. `("tau", "1.5")`.
    pub attrs: Vec<(String, String)>,
}

impl VehicleType {
    /// A type with no attributes (SUMO's defaults: Krauss, 5 m long, sigma 0.5).
    pub fn new(id: &str) -> Self {
        Self {
            id: id.into(),
            attrs: Vec::new(),
        }
    }

    /// Adds (or replaces) attribute `name`; numbers print in Rust's shortest round-trip form,
    /// so SUMO reads back exactly the `f64` given.
    pub fn attr(mut self, name: &str, value: impl Display) -> Self {
        let value = value.to_string();
        match self.attrs.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => self.attrs.push((name.into(), value)),
        }
        self
    }

    fn write_xml(&self, out: &mut String) {
        let _ = write!(out, "    <vType id=\"{}\"", escape(&self.id));
        for (n, v) in &self.attrs {
            let _ = write!(out, " {}=\"{}\"", n, escape(v));
        }
        out.push_str("/>\n");
    }
}

/// A `<route>`: edges in driving order.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The route id.
    pub id: String,
    /// Edge ids.
    pub edges: Vec<String>,
}

impl Route {
    /// A route through `edges`.
    pub fn new(id: &str, edges: &[&str]) -> Self {
        Self {
            id: id.into(),
            edges: edges.iter().map(|e| e.to_string()).collect(),
        }
    }
}

/// XML attribute escaping.
fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}

/// A route file holding `types` and `routes` (no vehicles: those come over TraCI).
pub fn routes_xml(types: &[VehicleType], routes: &[Route]) -> String {
    let mut out = String::from("<routes>\n");
    for t in types {
        t.write_xml(&mut out);
    }
    for r in routes {
        let edges: Vec<String> = r.edges.iter().map(|e| escape(e)).collect();
        let _ = writeln!(
            out,
            "    <route id=\"{}\" edges=\"{}\"/>",
            escape(&r.id),
            edges.join(" ")
        );
    }
    out.push_str("</routes>\n");
    out
}

/// Writes [`routes_xml`] to `path`.
pub fn write_routes(path: &Path, types: &[VehicleType], routes: &[Route]) -> Result<()> {
    std::fs::write(path, routes_xml(types, routes)).map_err(|source| Error::File {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_escape_and_replace() {
        let t = VehicleType::new("a\"b")
            .attr("sigma", 0.5)
            .attr("sigma", 0.0)
            .attr("x", "<&>");
        let xml = routes_xml(&[t], &[]);
        assert_eq!(
            xml,
            "<routes>\n    <vType id=\"a&quot;b\" sigma=\"0\" x=\"&lt;&amp;&gt;\"/>\n</routes>\n"
        );
    }

    #[test]
    fn numbers_round_trip() {
        let v: f64 = 0.1 + 0.2;
        let t = VehicleType::new("t").attr("tau", v);
        let printed: f64 = t.attrs[0].1.parse().unwrap();
        assert_eq!(printed.to_bits(), v.to_bits());
    }
}
