//! The SUMO road of a configuration and the map from SUMO's lane positions to the project's
//! path coordinates.
//!
//! **The road** is `traci::onramp`'s on-ramp, from the `[scenario]` numbers where they apply:
//! the ramp is the merge lane's circular arc (`scenario.road.merge_length`,
//! `start_heading_deg`), ending tangent to the main road at `x = 0` on the acceleration
//! lane's centre line; the acceleration lane (`sumo.accel_lane`) runs beside the main lane from
//! `x = 0`; the main road's lengths before and after are made long enough for every start the
//! scenario's jitter allows and for `world.max_time` of driving ([`OnRampNumbers`]).
//! `netconvert` turns it into a network at run time, once per set of numbers: the network is
//! cached in the work directory under a name made from the numbers ([`Network::build`]).
//!
//! **Path coordinates.** The merge point `s = 0` is where the ramp's lane meets the main road,
//! `x = 0`: the start of the acceleration lane, the tangent point of the arc, the planner's
//! merge point. The project's `s` is a vehicle's *centre*, SUMO reports its *front bumper*,
//! so `s = s_front - length / 2`. The front's path coordinate on a lane is
//! `s_front = x_end(lane) - (length(lane) - p)` for lane position `p`, with `x_end` the x of
//! the lane's last shape point ([`LaneMap`]): every lane but the ramp's is straight along +x
//! (its lane position *is* `x - x_start`), and the ramp's lane ends where netconvert cuts it,
//! 1.5 m before `x = 0` on the default road, where the arc is straight to 1e-6 m
//! (`R asin(d / R) - d = d^3 / (6 R^2)` for the last `d` m). Along the ramp the lane position
//! advances exactly as the arc length (SUMO draws the arc with straight pieces whose total
//! length is the arc's to 3e-4 m). On the main road and the acceleration lane `s = x -
//! length / 2`; on the ramp `s = -(arc length still to go to x = 0) - length / 2`.
//!
//! Lateral position is not a path coordinate: the ego is on [`Lane::Merge`] while it drives
//! the ramp and the acceleration lane, on [`Lane::Main`] from its lane change on.
//!
//! **Drawing the road.** [`lane_shapes`] gives the lanes of the network from the same
//! numbers without SUMO (a replay draws them): the main lane, the ramp where the poses put
//! the ego, and the acceleration lane up to where netconvert ends it ([`LANE_DROP_CUT`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use traci::Sumo;
use traci::onramp::OnRamp;
use traffic::config::ScenarioConfig;
use traffic::road::{Lane, Pose, Road};

use crate::config::SumoSection;
use crate::error::Error;

/// The main road's lane ids a vehicle can be on, and the acceleration lane's.
pub mod lanes {
    /// The acceleration lane (lane 0 of `main_acc`).
    pub const ACCEL: &str = "main_acc_0";
    /// The main lane beside the acceleration lane.
    pub const MAIN_BESIDE: &str = "main_acc_1";
    /// The ramp's lane.
    pub const RAMP: &str = "ramp_0";

    /// Whether a vehicle on `lane` is on the project's merge lane ([`Lane::Merge`]): the
    /// ramp, the junction lane that joins it to the acceleration lane, and the acceleration
    /// lane. Every other lane of the network is the main road.
    ///
    /// [`Lane::Merge`]: traffic::road::Lane::Merge
    ///
    /// ```
    /// use sumo_world::network::lanes;
    /// assert!(lanes::is_merge_lane(lanes::ACCEL));
    /// assert!(!lanes::is_merge_lane(lanes::MAIN_BESIDE));
    /// ```
    pub fn is_merge_lane(lane: &str) -> bool {
        lane == RAMP || lane == ACCEL || lane.starts_with(":join_0")
    }
}

/// The numbers of the on-ramp for a configuration ([`OnRamp`] with the main road's lengths
/// derived from the scenario).
#[derive(Debug, Clone, PartialEq)]
pub struct OnRampNumbers(pub OnRamp);

impl OnRampNumbers {
    /// The road for `scenario`, `sumo` and a trial length `max_time` (s).
    ///
    /// The main road before `x = 0` holds the farthest start of T (and L ahead of it) the
    /// jitter allows plus 50 m; after the acceleration lane it holds the lead's drive of
    /// `max_time` at its fastest; both at least 300 m, rounded up to 50 m.
    pub fn new(scenario: &ScenarioConfig, sumo: &SumoSection, max_time: f64) -> Self {
        let j = &scenario.jitter;
        let e = &scenario.ego;
        let t = &scenario.trailing;
        let ttm_e_max = (e.distance_to_merge + j.ego_position) / (e.speed - j.ego_speed).max(0.1);
        let v_t_max = t.speed + j.trailing_speed;
        let t_far = v_t_max * (ttm_e_max + t.ttm_offset_max.max(0.0)) + j.trailing_position;
        let round = |x: f64| (x / 50.0).ceil() * 50.0;
        let upstream = round((t_far + scenario.vehicle.length + 50.0).max(300.0));
        let v_l_max = scenario.lead.speed.unwrap_or(v_t_max).max(v_t_max);
        let downstream = round((v_l_max * max_time - sumo.accel_lane + 100.0).max(300.0));
        let length = scenario.road.merge_length;
        OnRampNumbers(OnRamp {
            upstream,
            accel_lane: sumo.accel_lane,
            downstream,
            ramp_length: length,
            ramp_angle_deg: scenario.road.start_heading_deg,
            lane_width: sumo.lane_width,
            main_speed: sumo.speed_limit,
            ramp_speed: sumo.speed_limit,
            // Pieces of about 5 m: the polyline's length is the arc's to R d^2 / 24 per piece.
            arc_segments: ((length / 5.0).ceil() as usize).max(8),
        })
    }

    /// A name for these numbers (FNV-1a of their bits), the network's cache key.
    pub fn key(&self) -> String {
        let r = &self.0;
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for x in [
            r.upstream,
            r.accel_lane,
            r.downstream,
            r.ramp_length,
            r.ramp_angle_deg,
            r.lane_width,
            r.main_speed,
            r.ramp_speed,
        ] {
            eat(x.to_bits());
        }
        eat(r.arc_segments as u64);
        format!("{h:016x}")
    }
}

/// A built network: its `.net.xml` and the numbers it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// The network file SUMO reads.
    pub net_file: PathBuf,
    /// Its numbers.
    pub numbers: OnRampNumbers,
}

impl Network {
    /// The network for `numbers` in `work_dir/net-<key>/`, made by `netconvert` if it is not
    /// there yet. Concurrent builders (threads, processes) each build in a directory of their
    /// own and rename it into place; the first rename wins and the others use its result.
    /// `netconvert` (absent: found through `SUMO_HOME` or `PATH`) is only needed to build.
    pub fn build(
        numbers: &OnRampNumbers,
        work_dir: &Path,
        netconvert: Option<&Path>,
    ) -> Result<Self, Error> {
        let dir = work_dir.join(format!("net-{}", numbers.key()));
        let net_file = dir.join("onramp.net.xml");
        if !net_file.is_file() {
            let netconvert = match netconvert {
                Some(p) if p.is_file() => p.to_path_buf(),
                Some(p) => {
                    return Err(Error::Setup(format!(
                        "sumo.netconvert = {} does not exist; {}",
                        p.display(),
                        traci::INSTALL_HINT
                    )));
                }
                None => {
                    traci::find_program("netconvert").map_err(Error::sumo("finding netconvert"))?
                }
            };
            std::fs::create_dir_all(work_dir).map_err(|e| Error::file(work_dir, e))?;
            let tmp = work_dir.join(format!(
                "building-{}-{:?}-{}",
                std::process::id(),
                std::thread::current().id(),
                numbers.key()
            ));
            let _ = std::fs::remove_dir_all(&tmp);
            std::fs::create_dir_all(&tmp).map_err(|e| Error::file(&tmp, e))?;
            numbers
                .0
                .build(&tmp, "onramp", &netconvert)
                .map_err(|source| Error::Sumo {
                    what: "building the network with netconvert".into(),
                    source,
                })?;
            if std::fs::rename(&tmp, &dir).is_err() {
                // Someone else's build is in place (or the rename is not possible): use it if
                // it is complete, else report ours.
                let _ = std::fs::remove_dir_all(&tmp);
                if !net_file.is_file() {
                    return Err(Error::Setup(format!(
                        "cannot place the network in {}",
                        dir.display()
                    )));
                }
            }
        }
        Ok(Network {
            net_file,
            numbers: numbers.clone(),
        })
    }
}

/// A lane's id, shape (points x, y) and length, as SUMO reports them.
type LaneGeometry = (String, Vec<(f64, f64)>, f64);

/// Path coordinate of a lane position: `s_front = offset + p` for every lane SUMO has, with
/// `offset = x_end - length` (see the module documentation).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LaneMap {
    /// Per lane: the front's path coordinate at lane position 0 and at the lane's end.
    offsets: HashMap<String, (f64, f64)>,
}

impl LaneMap {
    /// Reads every lane's shape and length from a running SUMO and checks that each lane
    /// but the ramp's runs straight along +x (what the map assumes).
    pub fn read(sumo: &mut Sumo) -> Result<Self, Error> {
        let sumo_err = |what: &str| {
            let what = what.to_string();
            move |source| Error::Sumo { what, source }
        };
        let ids = sumo.lane().ids().map_err(sumo_err("reading the lanes"))?;
        let mut lanes = Vec::with_capacity(ids.len());
        for id in ids {
            let shape = sumo
                .lane()
                .shape(&id)
                .map_err(sumo_err("reading a lane shape"))?;
            let length = sumo
                .lane()
                .length(&id)
                .map_err(sumo_err("reading a lane length"))?;
            lanes.push((id, shape, length));
        }
        Self::from_lanes(lanes)
    }

    /// The map of the network file at `path`, as [`LaneMap::read`] would read it from a SUMO
    /// that loaded it: for checking a network without running SUMO.
    pub fn from_net_file(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        Self::from_net_xml(&text).map_err(|e| Error::Setup(format!("{}: {e}", path.display())))
    }

    /// The map of a `.net.xml` text: every `<lane>` element's `id`, `length` and `shape`
    /// (`"x,y x,y ..."`), the numbers SUMO reports for the lane over TraCI.
    ///
    /// ```
    /// use sumo_world::network::LaneMap;
    /// let net = r#"<net><edge id="e"><lane id="e_0" index="0" length="100.00"
    ///     shape="-50.00,0.00 50.00,0.00"/></edge></net>"#;
    /// let map = LaneMap::from_net_xml(net).unwrap();
    /// assert_eq!(map.front_s("e_0", 0.0).unwrap(), -50.0);
    /// assert_eq!(map.end_s("e_0").unwrap(), 50.0);
    /// ```
    pub fn from_net_xml(text: &str) -> Result<Self, String> {
        let mut lanes = Vec::new();
        for element in text.split("<lane ").skip(1) {
            let end = element
                .find('>')
                .ok_or("a <lane> element without its closing '>'")?;
            let element = &element[..end];
            let id = xml_attr(element, "id").ok_or("a <lane> element without an id")?;
            let length = xml_attr(element, "length")
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| format!("lane {id}: no numeric length"))?;
            let shape = xml_attr(element, "shape")
                .ok_or_else(|| format!("lane {id}: no shape"))?
                .split_whitespace()
                .map(|pt| {
                    let (x, y) = pt.split_once(',')?;
                    Some((x.parse::<f64>().ok()?, y.parse::<f64>().ok()?))
                })
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| format!("lane {id}: a shape point that is not \"x,y\""))?;
            lanes.push((id.to_string(), shape, length));
        }
        if lanes.is_empty() {
            return Err("no <lane> elements".into());
        }
        Self::from_lanes(lanes).map_err(|e| e.to_string())
    }

    /// The map of lanes given as `(id, shape, length)`, with the check of [`LaneMap::read`].
    fn from_lanes(lanes: Vec<LaneGeometry>) -> Result<Self, Error> {
        let mut offsets = HashMap::with_capacity(lanes.len());
        for (id, shape, length) in lanes {
            let (Some(&(x0, y0)), Some(&(x1, y1))) = (shape.first(), shape.last()) else {
                return Err(Error::Setup(format!("lane {id} has no shape")));
            };
            // The ramp is the arc; junction lanes are short and may bend (without an
            // acceleration lane the ramp's joins the main lane): their offset keeps s
            // continuous at their end, where the next lane starts.
            let bends = id == lanes::RAMP || id.starts_with(':');
            let straight = (y1 - y0).abs() < 1e-3 && ((x1 - x0) - length).abs() < 1e-3;
            if !bends && !straight {
                return Err(Error::Setup(format!(
                    "lane {id} is not straight along +x ({x0}, {y0}) -> ({x1}, {y1}), length \
                     {length}: the path coordinate map does not hold"
                )));
            }
            offsets.insert(id, (x1 - length, x1));
        }
        Ok(LaneMap { offsets })
    }

    /// The front bumper's path coordinate at lane position `p` of `lane`.
    pub fn front_s(&self, lane: &str, p: f64) -> Result<f64, Error> {
        self.offsets
            .get(lane)
            .map(|(o, _)| o + p)
            .ok_or_else(|| Error::Setup(format!("unknown lane {lane}")))
    }

    /// The front bumper's path coordinate at the end of `lane`.
    pub fn end_s(&self, lane: &str) -> Result<f64, Error> {
        self.offsets
            .get(lane)
            .map(|(_, e)| *e)
            .ok_or_else(|| Error::Setup(format!("unknown lane {lane}")))
    }

    /// The lane position of path coordinate `s_front` on `lane` (for inserting vehicles).
    pub fn lane_pos(&self, lane: &str, s_front: f64) -> Result<f64, Error> {
        self.front_s(lane, 0.0).map(|o| s_front - o)
    }

    /// The lane ids of the map, sorted.
    pub fn lane_ids(&self) -> Vec<&str> {
        let mut ids: Vec<&str> = self.offsets.keys().map(String::as_str).collect();
        ids.sort_unstable();
        ids
    }
}

/// The value of attribute `name` in the attribute text of one XML element (`a="1" b="2"`).
fn xml_attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = element;
    loop {
        let at = rest.find(name)?;
        let before = rest[..at].chars().next_back();
        let after = &rest[at + name.len()..];
        if before.is_none_or(char::is_whitespace)
            && let Some(value) = after.strip_prefix("=\"")
        {
            return value.find('"').map(|end| &value[..end]);
        }
        rest = after;
    }
}

/// Poses on the SUMO road by path coordinate (of the centre): what the sensor reports as
/// `(x, y, heading)` of an observed vehicle. The main lane is `y = 0`; the merge lane is the
/// built-in road's arc shifted by one lane width to the acceleration lane's centre line
/// (`y = -lane_width`) and then the acceleration lane itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SumoRoad {
    road: Road,
    merge_y: f64,
}

impl SumoRoad {
    /// The road of `scenario` with the acceleration lane's offset of `sumo`.
    pub fn new(scenario: &ScenarioConfig, sumo: &SumoSection) -> Result<Self, Error> {
        let road = Road::new(&scenario.road).map_err(|e| Error::Setup(e.to_string()))?;
        let merge_y = if sumo.accel_lane > 0.0 {
            -sumo.lane_width
        } else {
            0.0
        };
        Ok(SumoRoad { road, merge_y })
    }

    /// The pose at path coordinate `s` of `lane`.
    pub fn pose(&self, lane: Lane, s: f64) -> Pose {
        let p = self.road.pose(lane, s);
        match lane {
            Lane::Main => p,
            Lane::Merge => Pose {
                y: p.y + self.merge_y,
                ..p
            },
        }
    }
}

/// How far before the lane-drop node at `x = accel_lane` netconvert ends the acceleration
/// lane, m: its default junction radius (4 m), by which it cuts the edges on both sides of
/// the node; the junction's internal lane carries only the main lane across. The lane's end
/// is where the SUMO world puts the wall ([`LaneMap::end_s`] of [`lanes::ACCEL`]), so a road
/// drawn without SUMO ([`lane_shapes`]) ends the lane there too. Checked against netconvert's
/// networks for several lane widths and lengths by the SUMO test
/// `lane_shapes_are_the_lanes_of_the_network_netconvert_builds`.
pub const LANE_DROP_CUT: f64 = 4.0;

/// One lane of the SUMO road, for drawing it: its centre line and width in network
/// coordinates (those of the vehicles' poses).
#[derive(Debug, Clone, PartialEq)]
pub struct LaneShape {
    /// What it is: `main`, `ramp` or `acceleration lane`.
    pub name: String,
    /// Centre line points `(x, y)`, m, in driving order, at most 1 m apart.
    pub centre: Vec<(f64, f64)>,
    /// Width, m.
    pub width: f64,
}

/// The lanes of the road the SUMO world drives for `scenario`, `sumo` and `world.max_time`
/// (`max_time`, s), without SUMO: the main lane (`y = 0`, the whole road: `x` from
/// `-upstream` to `accel_lane + downstream`, [`OnRampNumbers`]), the ramp (the merge lane's
/// arc where the sensor's poses put a car on it, [`SumoRoad::pose`]) and, with an
/// acceleration lane, that lane (`y = -lane_width` from the merge point to its end,
/// [`LANE_DROP_CUT`] before the lane drop). Every lane is `sumo.lane_width` wide, sampled
/// every metre.
///
/// ```
/// use sumo_world::SumoSection;
/// use sumo_world::network::lane_shapes;
/// use traffic::config::ScenarioConfig;
/// let lanes = lane_shapes(&ScenarioConfig::default(), &SumoSection::default(), 20.0).unwrap();
/// let names: Vec<&str> = lanes.iter().map(|l| l.name.as_str()).collect();
/// assert_eq!(names, ["main", "ramp", "acceleration lane"]);
/// let acc = &lanes[2];
/// assert_eq!((acc.centre[0], *acc.centre.last().unwrap()), ((0.0, -3.2), (196.0, -3.2)));
/// ```
pub fn lane_shapes(
    scenario: &ScenarioConfig,
    sumo: &SumoSection,
    max_time: f64,
) -> Result<Vec<LaneShape>, Error> {
    let numbers = OnRampNumbers::new(scenario, sumo, max_time);
    let road = SumoRoad::new(scenario, sumo)?;
    let r = &numbers.0;
    let width = r.lane_width;
    // Every metre from `from` to `to`, both ends included.
    let samples = |from: f64, to: f64| {
        let n = ((to - from).ceil() as usize).max(1);
        (0..=n).map(move |i| from + (to - from) * i as f64 / n as f64)
    };
    let mut out = vec![
        LaneShape {
            name: "main".into(),
            centre: samples(-r.upstream, r.accel_lane + r.downstream)
                .map(|x| (x, 0.0))
                .collect(),
            width,
        },
        LaneShape {
            name: "ramp".into(),
            centre: samples(-scenario.road.merge_length, 0.0)
                .map(|s| {
                    let p = road.pose(Lane::Merge, s);
                    (p.x, p.y)
                })
                .collect(),
            width,
        },
    ];
    if let Some(end) = accel_lane_end(&numbers) {
        out.push(LaneShape {
            name: "acceleration lane".into(),
            centre: samples(0.0, end).map(|x| (x, -width)).collect(),
            width,
        });
    }
    Ok(out)
}

/// Where the acceleration lane of the road of `numbers` ends (`x`, which is the path
/// coordinate there), as netconvert builds it: [`LANE_DROP_CUT`] before the lane-drop node;
/// `None` without one.
pub fn accel_lane_end(numbers: &OnRampNumbers) -> Option<f64> {
    (numbers.0.accel_lane > 0.0).then(|| (numbers.0.accel_lane - LANE_DROP_CUT).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::{LaneMap, lane_shapes, lanes, xml_attr};
    use crate::config::SumoSection;
    use traffic::config::TrafficConfig;

    /// The default configuration's network as netconvert 1.28 builds it (committed; checked
    /// against today's netconvert by a SUMO test).
    const FIXTURE: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/onramp-default.net.xml"
    );

    /// The shape points of lane `id` in a `.net.xml` text.
    fn shape(text: &str, id: &str) -> Vec<(f64, f64)> {
        let at = text.find(&format!("<lane id=\"{id}\"")).unwrap();
        let element = &text[at..at + text[at..].find('>').unwrap()];
        xml_attr(element, "shape")
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    /// Distance from `p` to the polyline `line`.
    fn distance(line: &[(f64, f64)], p: (f64, f64)) -> f64 {
        line.windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let t =
                    (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn lane_shapes_of_the_default_road_are_the_lanes_of_its_network() {
        let text = std::fs::read_to_string(FIXTURE).unwrap();
        let map = LaneMap::from_net_xml(&text).unwrap();
        let tc = TrafficConfig::default();
        let sumo = SumoSection::default();
        let shapes = lane_shapes(&tc.scenario, &sumo, tc.world.max_time).unwrap();
        let by_name = |n: &str| shapes.iter().find(|l| l.name == n).unwrap();
        for l in &shapes {
            assert_eq!(l.width, sumo.lane_width, "{}", l.name);
            assert!(
                l.centre
                    .windows(2)
                    .all(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) <= 1.0 + 1e-9),
                "{}: points more than 1 m apart",
                l.name
            );
        }
        // The main lane: from the first main lane's start to the last one's end, at y = 0.
        let main = by_name("main");
        let (up, down) = (shape(&text, "main_up_0"), shape(&text, "main_down_0"));
        assert_eq!(main.centre[0], (up[0].0, 0.0));
        assert_eq!(*main.centre.last().unwrap(), (down.last().unwrap().0, 0.0));
        // The acceleration lane ends where SUMO's does (the world's wall), beside the main lane.
        let acc = by_name("acceleration lane");
        let end = map.end_s(lanes::ACCEL).unwrap();
        assert_eq!(acc.centre.last().unwrap().0, end);
        for p in shape(&text, lanes::ACCEL) {
            assert!(distance(&acc.centre, p) < 1e-9, "{p:?}");
        }
        // The ramp: SUMO's polyline of 5 m chords lies within 2 cm of the arc drawn, which
        // starts where SUMO's ramp does (to the 1 cm the file rounds to).
        let ramp = by_name("ramp");
        for p in shape(&text, lanes::RAMP) {
            assert!(distance(&ramp.centre, p) < 0.02, "{p:?}");
        }
        let (first, sumo_first) = (ramp.centre[0], shape(&text, lanes::RAMP)[0]);
        assert!(
            (first.0 - sumo_first.0).hypot(first.1 - sumo_first.1) < 0.02,
            "{first:?} vs {sumo_first:?}"
        );
        // Without an acceleration lane the ramp ends on the main lane's centre line.
        let none = SumoSection {
            accel_lane: 0.0,
            ..sumo.clone()
        };
        let shapes = lane_shapes(&tc.scenario, &none, tc.world.max_time).unwrap();
        assert_eq!(shapes.len(), 2);
        let end = *shapes[1].centre.last().unwrap();
        assert!(end.0.abs() < 1e-9 && end.1.abs() < 1e-9, "{end:?}");
    }
}
