//! A motorway on-ramp as SUMO plain XML (nodes, edges, connections), written from lengths
//! and an angle, and turned into a `.net.xml` by `netconvert`.
//!
//! Layout, in network coordinates (m; traffic drives towards +x):
//!
//! ```text
//!   main_up                 main_acc (2 lanes)            main_down
//!  ----------------------+==============================+--------------------  y = 0
//!             ramp   __/ |  acceleration lane (lane 0)  |                      y = -lane_width
//!              _____/   join (x = 0)                 acc_end (x = accel_lane)
//! ```
//!
//! - The main lane's centre line is `y = 0` along the whole road: `main_up` from
//!   `x = -upstream` to the node `join` at `x = 0`, then lane 1 of `main_acc` up to the node
//!   `acc_end` at `x = accel_lane`, then `main_down` for `downstream` m.
//! - The ramp is one lane whose centre line is a circular arc of `ramp_length` m, starting
//!   `ramp_angle_deg` off the main road's heading and ending tangent to it at `x = 0` on the
//!   acceleration lane's centre line (`y = -lane_width`). It feeds lane 0 of `main_acc`.
//! - The acceleration lane (lane 0 of `main_acc`) has no successor: a car on it must change
//!   to lane 1 before it ends, so the merge happens by a lane change on `main_acc`.
//! - With `accel_lane = 0` there is no `main_acc`: the ramp's arc ends on the main lane's
//!   centre line at `x = 0` and the ramp joins `main_down` at a priority junction where the
//!   main road has the right of way (a merge into the lane itself, no lane change).
//!
//! `netconvert` cuts every edge where its junction's shape begins and adds short internal
//! lanes across the junctions, so SUMO's lane positions are not the nominal lengths above;
//! on the straight main road the network `x` of a vehicle is the reliable coordinate. The
//! network keeps these coordinates (`--offset.disable-normalization`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};

/// Edge and node ids of the network.
pub mod ids {
    /// Main road before the ramp joins.
    pub const MAIN_UP: &str = "main_up";
    /// Main road beside the acceleration lane (2 lanes: 0 the acceleration lane, 1 the main
    /// lane); absent when the acceleration lane has length 0.
    pub const MAIN_ACC: &str = "main_acc";
    /// Main road after the acceleration lane.
    pub const MAIN_DOWN: &str = "main_down";
    /// The on-ramp.
    pub const RAMP: &str = "ramp";
    /// Node where the ramp's lane meets the main road (`x = 0`).
    pub const NODE_JOIN: &str = "join";
    /// Node where the acceleration lane ends (`x = accel_lane`).
    pub const NODE_ACC_END: &str = "acc_end";
}

/// The numbers that define the on-ramp network.
#[derive(Debug, Clone, PartialEq)]
pub struct OnRamp {
    /// Length of the main road before `x = 0`, m.
    pub upstream: f64,
    /// Length of the acceleration lane from `x = 0`, m (0: no acceleration lane).
    pub accel_lane: f64,
    /// Length of the main road after the acceleration lane, m.
    pub downstream: f64,
    /// Arc length of the ramp's centre line, m.
    pub ramp_length: f64,
    /// Angle between the ramp's start heading and the main road, degrees.
    pub ramp_angle_deg: f64,
    /// Lane width, m.
    pub lane_width: f64,
    /// Speed limit on the main road, m/s.
    pub main_speed: f64,
    /// Speed limit on the ramp, m/s.
    pub ramp_speed: f64,
    /// Straight segments the ramp's arc is drawn with.
    pub arc_segments: usize,
}

impl Default for OnRamp {
    /// The project's merge geometry (a 200 m arc starting 12 degrees off the main road) with
    /// a 200 m acceleration lane, 300 m of main road before and after, SUMO's lane width.
    fn default() -> Self {
        Self {
            upstream: 300.0,
            accel_lane: 200.0,
            downstream: 300.0,
            ramp_length: 200.0,
            ramp_angle_deg: 12.0,
            lane_width: 3.2,
            main_speed: 30.0,
            ramp_speed: 30.0,
            arc_segments: 40,
        }
    }
}

/// The three plain-XML files `netconvert` reads.
#[derive(Debug, Clone, PartialEq)]
pub struct PlainFiles {
    /// Nodes (`.nod.xml`).
    pub nodes: PathBuf,
    /// Edges (`.edg.xml`).
    pub edges: PathBuf,
    /// Connections (`.con.xml`), if any.
    pub connections: Option<PathBuf>,
}

fn num(x: f64) -> String {
    // Millimetres are far below anything SUMO resolves; "-0.000" would read oddly.
    let s = format!("{x:.3}");
    if s == "-0.000" { "0.000".into() } else { s }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| Error::File {
        path: path.to_path_buf(),
        source,
    })
}

impl OnRamp {
    /// Checks that every length is positive (the acceleration lane may be 0), the angle in
    /// (0, 60] degrees, and the arc drawable.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("upstream", self.upstream),
            ("downstream", self.downstream),
            ("ramp_length", self.ramp_length),
            ("lane_width", self.lane_width),
            ("main_speed", self.main_speed),
            ("ramp_speed", self.ramp_speed),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Invalid {
                    what: "on-ramp geometry",
                    reason: format!("{what} = {v}; must be positive"),
                });
            }
        }
        if !(self.accel_lane.is_finite() && self.accel_lane >= 0.0) {
            return Err(Error::Invalid {
                what: "on-ramp geometry",
                reason: format!("accel_lane = {}; must be 0 or positive", self.accel_lane),
            });
        }
        if !(self.ramp_angle_deg > 0.0 && self.ramp_angle_deg <= 60.0) {
            return Err(Error::Invalid {
                what: "on-ramp geometry",
                reason: format!(
                    "ramp_angle_deg = {}; must be in (0, 60]",
                    self.ramp_angle_deg
                ),
            });
        }
        if self.arc_segments == 0 {
            return Err(Error::Invalid {
                what: "on-ramp geometry",
                reason: "arc_segments = 0; must be at least 1".into(),
            });
        }
        Ok(())
    }

    fn has_accel_lane(&self) -> bool {
        self.accel_lane > 0.0
    }

    /// `y` of the ramp lane's centre where it meets the main road.
    fn ramp_end_y(&self) -> f64 {
        if self.has_accel_lane() {
            -self.lane_width
        } else {
            0.0
        }
    }

    /// Points of the ramp lane's centre line, from its start to `x = 0`: a circular arc of
    /// radius `R = ramp_length / theta0`, heading `theta0 (1 - sigma / ramp_length)` at arc
    /// length `sigma`, so `x = -R sin(theta)`, `y = y_end - R (1 - cos(theta))`.
    pub fn ramp_centre_line(&self) -> Vec<(f64, f64)> {
        let theta0 = self.ramp_angle_deg.to_radians();
        let r = self.ramp_length / theta0;
        let y_end = self.ramp_end_y();
        (0..=self.arc_segments)
            .map(|i| {
                let theta = theta0 * (1.0 - i as f64 / self.arc_segments as f64);
                (-r * theta.sin(), y_end - r * (1.0 - theta.cos()))
            })
            .collect()
    }

    /// Edges a car on the main road drives, in order.
    pub fn main_route(&self) -> Vec<&'static str> {
        if self.has_accel_lane() {
            vec![ids::MAIN_UP, ids::MAIN_ACC, ids::MAIN_DOWN]
        } else {
            vec![ids::MAIN_UP, ids::MAIN_DOWN]
        }
    }

    /// Edges a car from the ramp drives, in order.
    pub fn ramp_route(&self) -> Vec<&'static str> {
        if self.has_accel_lane() {
            vec![ids::RAMP, ids::MAIN_ACC, ids::MAIN_DOWN]
        } else {
            vec![ids::RAMP, ids::MAIN_DOWN]
        }
    }

    /// The nodes file.
    pub fn nodes_xml(&self) -> String {
        // Main edges spread their lanes to the right of the edge line, so the nodes sit half a
        // lane to the left of the main lane's centre line.
        let y = num(self.lane_width / 2.0);
        let start = self.ramp_centre_line()[0];
        let mut o = String::from("<nodes>\n");
        let mut node = |id: &str, x: f64, y: &str, kind: &str| {
            let _ = writeln!(
                o,
                "    <node id=\"{id}\" x=\"{}\" y=\"{y}\" type=\"{kind}\"/>",
                num(x)
            );
        };
        node("up", -self.upstream, &y, "dead_end");
        node(ids::NODE_JOIN, 0.0, &y, "priority");
        if self.has_accel_lane() {
            node(ids::NODE_ACC_END, self.accel_lane, &y, "priority");
        }
        node("down", self.accel_lane + self.downstream, &y, "dead_end");
        node("ramp_start", start.0, &num(start.1), "dead_end");
        o.push_str("</nodes>\n");
        o
    }

    /// The edges file.
    pub fn edges_xml(&self) -> String {
        let w = num(self.lane_width);
        let main = num(self.main_speed);
        let mut o = String::from("<edges>\n");
        let mut edge = |id: &str, from: &str, to: &str, lanes: u32, prio: u32, extra: &str| {
            let _ = writeln!(
                o,
                "    <edge id=\"{id}\" from=\"{from}\" to=\"{to}\" numLanes=\"{lanes}\" \
                 priority=\"{prio}\" speed=\"{main}\" width=\"{w}\"{extra}/>"
            );
        };
        edge(ids::MAIN_UP, "up", ids::NODE_JOIN, 1, 2, "");
        if self.has_accel_lane() {
            edge(ids::MAIN_ACC, ids::NODE_JOIN, ids::NODE_ACC_END, 2, 2, "");
            edge(ids::MAIN_DOWN, ids::NODE_ACC_END, "down", 1, 2, "");
        } else {
            edge(ids::MAIN_DOWN, ids::NODE_JOIN, "down", 1, 2, "");
        }
        let shape: Vec<String> = self
            .ramp_centre_line()
            .iter()
            .map(|(x, y)| format!("{},{}", num(*x), num(*y)))
            .collect();
        // The ramp's shape is its lane's centre line (spreadType center), ending where the
        // lane meets the main road rather than at the join node.
        let _ = writeln!(
            o,
            "    <edge id=\"{}\" from=\"ramp_start\" to=\"{}\" numLanes=\"1\" priority=\"1\" \
             speed=\"{}\" width=\"{w}\" spreadType=\"center\" shape=\"{}\"/>",
            ids::RAMP,
            ids::NODE_JOIN,
            num(self.ramp_speed),
            shape.join(" ")
        );
        o.push_str("</edges>\n");
        o
    }

    /// The connections file: every lane-to-lane link there is. Lane 0 of `main_acc` (the
    /// acceleration lane) has none, so cars must leave it before it ends.
    pub fn connections_xml(&self) -> String {
        let mut o = String::from("<connections>\n");
        let mut con = |from: &str, to: &str, fl: u32, tl: u32| {
            let _ = writeln!(
                o,
                "    <connection from=\"{from}\" to=\"{to}\" fromLane=\"{fl}\" toLane=\"{tl}\"/>"
            );
        };
        if self.has_accel_lane() {
            con(ids::MAIN_UP, ids::MAIN_ACC, 0, 1);
            con(ids::RAMP, ids::MAIN_ACC, 0, 0);
            con(ids::MAIN_ACC, ids::MAIN_DOWN, 1, 0);
        } else {
            con(ids::MAIN_UP, ids::MAIN_DOWN, 0, 0);
            con(ids::RAMP, ids::MAIN_DOWN, 0, 0);
        }
        o.push_str("</connections>\n");
        o
    }

    /// Writes `<stem>.nod.xml`, `<stem>.edg.xml` and `<stem>.con.xml` into `dir`.
    pub fn write_plain(&self, dir: &Path, stem: &str) -> Result<PlainFiles> {
        self.validate()?;
        std::fs::create_dir_all(dir).map_err(|source| Error::File {
            path: dir.to_path_buf(),
            source,
        })?;
        let files = PlainFiles {
            nodes: dir.join(format!("{stem}.nod.xml")),
            edges: dir.join(format!("{stem}.edg.xml")),
            connections: Some(dir.join(format!("{stem}.con.xml"))),
        };
        write_file(&files.nodes, &self.nodes_xml())?;
        write_file(&files.edges, &self.edges_xml())?;
        if let Some(c) = &files.connections {
            write_file(c, &self.connections_xml())?;
        }
        Ok(files)
    }

    /// Writes the plain files into `dir` and builds `<dir>/<stem>.net.xml` with `netconvert`.
    pub fn build(&self, dir: &Path, stem: &str, netconvert_bin: &Path) -> Result<PathBuf> {
        let files = self.write_plain(dir, stem)?;
        let net = dir.join(format!("{stem}.net.xml"));
        netconvert(netconvert_bin, &files, &net)?;
        Ok(net)
    }
}

/// Runs `netconvert` on plain files, keeping their coordinates (no offset normalisation)
/// and adding no turnarounds at the dead ends.
pub fn netconvert(binary: &Path, files: &PlainFiles, out: &Path) -> Result<()> {
    let mut cmd = Command::new(binary);
    cmd.arg("--node-files")
        .arg(&files.nodes)
        .arg("--edge-files")
        .arg(&files.edges);
    if let Some(c) = &files.connections {
        cmd.arg("--connection-files").arg(c);
    }
    cmd.arg("--output-file").arg(out).args([
        "--offset.disable-normalization",
        "true",
        "--no-turnarounds",
        "true",
    ]);
    let output = cmd.output().map_err(|source| Error::Spawn {
        binary: binary.to_path_buf(),
        source,
    })?;
    if !output.status.success() {
        return Err(Error::Tool {
            program: "netconvert",
            status: output.status.to_string(),
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_ends_tangent_at_the_join_and_has_the_arc_length() {
        let r = OnRamp::default();
        let p = r.ramp_centre_line();
        let (x_end, y_end) = *p.last().unwrap();
        assert_eq!((x_end, y_end), (-0.0, -r.lane_width));
        // The chord of the last segment points along +x up to O(segment angle).
        let (x1, y1) = p[p.len() - 2];
        assert!(((y_end - y1) / (x_end - x1)).atan().abs() < 0.2_f64.to_radians() + 1e-12);
        // Start heading: the first chord is theta0 - half a segment's angle off +x.
        let seg = 12.0_f64.to_radians() / r.arc_segments as f64;
        let first = ((p[1].1 - p[0].1) / (p[1].0 - p[0].0)).atan();
        assert!((first - (12.0_f64.to_radians() - seg / 2.0)).abs() < 1e-9);
        // Polyline length of an arc: n chords of 2 R sin(seg / 2).
        let len: f64 = p
            .windows(2)
            .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
            .sum();
        let radius = r.ramp_length / 12.0_f64.to_radians();
        let chords = r.arc_segments as f64 * 2.0 * radius * (seg / 2.0).sin();
        assert!((len - chords).abs() < 1e-9);
        assert!((len - r.ramp_length).abs() < 0.01);
    }

    #[test]
    fn without_an_acceleration_lane_the_ramp_joins_the_main_lane() {
        let r = OnRamp {
            accel_lane: 0.0,
            ..OnRamp::default()
        };
        assert_eq!(r.ramp_centre_line().last().unwrap().1, 0.0);
        assert_eq!(r.ramp_route(), vec![ids::RAMP, ids::MAIN_DOWN]);
        assert!(!r.edges_xml().contains(ids::MAIN_ACC));
        assert!(!r.nodes_xml().contains(ids::NODE_ACC_END));
    }

    #[test]
    fn invalid_numbers_are_refused() {
        for bad in [
            OnRamp {
                upstream: 0.0,
                ..OnRamp::default()
            },
            OnRamp {
                accel_lane: -1.0,
                ..OnRamp::default()
            },
            OnRamp {
                ramp_angle_deg: 90.0,
                ..OnRamp::default()
            },
            OnRamp {
                ramp_length: f64::NAN,
                ..OnRamp::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
