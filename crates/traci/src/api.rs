//! Typed commands by domain: [`Vehicles`], [`VehicleTypes`], [`Simulation`], [`Lanes`],
//! [`Routes`], borrowed from a [`Sumo`] (`sumo.vehicle().speed("ego")`).
//!
//! Getters read the state of the *last completed* step; setters take effect in the next
//! [`Sumo::step`].

use crate::error::WireError;
use crate::error::{Error, Result};
use crate::process::Sumo;
use crate::wire::{Reader, SubscriptionResult, Value, tag};

/// Command identifiers per domain (get; set = get + 0x20; subscribe = get + 0x30).
mod domain {
    pub const LANE: u8 = 0xa3;
    pub const VEHICLE: u8 = 0xa4;
    pub const VEHICLE_TYPE: u8 = 0xa5;
    pub const ROUTE: u8 = 0xa6;
    pub const SIMULATION: u8 = 0xab;
    pub const fn set(get: u8) -> u8 {
        get + 0x20
    }
    pub const fn subscribe(get: u8) -> u8 {
        get + 0x30
    }
}

/// Variable identifiers, as in SUMO's `TraCIConstants.h`; public for
/// [`Vehicles::subscribe`] and the untyped [`Sumo::get`] / [`Sumo::set`].
pub mod var {
    /// List of all object ids (string list).
    pub const ID_LIST: u8 = 0x00;
    /// Number of objects (integer).
    pub const ID_COUNT: u8 = 0x01;
    /// Speed in m/s (double); set: speed to hold, -1 gives control back.
    pub const SPEED: u8 = 0x40;
    /// Maximum speed in m/s (double).
    pub const MAX_SPEED: u8 = 0x41;
    /// Position of the front bumper's centre in network coordinates (2D position).
    pub const POSITION: u8 = 0x42;
    /// Heading in navigational degrees: 0 north (+y), 90 east (+x), clockwise (double).
    pub const ANGLE: u8 = 0x43;
    /// Length in m (double).
    pub const LENGTH: u8 = 0x44;
    /// Wished maximum acceleration in m/s^2 (`accel`, double).
    pub const ACCEL: u8 = 0x46;
    /// Wished maximum (comfortable) deceleration in m/s^2 (`decel`, double).
    pub const DECEL: u8 = 0x47;
    /// Desired time headway in s (`tau`, double).
    pub const TAU: u8 = 0x48;
    /// Minimum gap to the leader at standstill in m (`minGap`, double).
    pub const MIN_GAP: u8 = 0x4c;
    /// Width in m (double); lanes: lane width.
    pub const WIDTH: u8 = 0x4d;
    /// Lane shape (polygon).
    pub const SHAPE: u8 = 0x4e;
    /// Vehicle type id (string).
    pub const TYPE: u8 = 0x4f;
    /// Id of the edge the vehicle is on (string).
    pub const ROAD_ID: u8 = 0x50;
    /// Id of the lane the vehicle is on (string).
    pub const LANE_ID: u8 = 0x51;
    /// Index of the lane the vehicle is on, 0 the rightmost (integer).
    pub const LANE_INDEX: u8 = 0x52;
    /// Route id (string).
    pub const ROUTE_ID: u8 = 0x53;
    /// Position of the front bumper along the lane in m (double).
    pub const LANE_POSITION: u8 = 0x56;
    /// Driver imperfection `sigma` in [0, 1] (double).
    pub const IMPERFECTION: u8 = 0x5d;
    /// Speed factor: multiplier on the lane's speed limit (double).
    pub const SPEED_FACTOR: u8 = 0x5e;
    /// Simulation time in s (double).
    pub const TIME: u8 = 0x66;
    /// Leader and distance (compound; takes a look-ahead distance).
    pub const LEADER: u8 = 0x68;
    /// Acceleration in m/s^2 of the last step (double); set: acceleration for a duration.
    pub const ACCELERATION: u8 = 0x72;
    /// Simulation: ids of the vehicles that departed in the last step (string list).
    pub const DEPARTED_IDS: u8 = 0x74;
    /// Simulation: ids of the vehicles that arrived in the last step (string list).
    pub const ARRIVED_IDS: u8 = 0x7a;
    /// Emergency deceleration in m/s^2 (double).
    pub const EMERGENCY_DECEL: u8 = 0x7b;
    /// Simulation: step length in s (double; the same id as [`EMERGENCY_DECEL`] in another
    /// domain).
    pub const DELTA_T: u8 = 0x7b;
    /// Apparent deceleration in m/s^2, what followers assume (double).
    pub const APPARENT_DECEL: u8 = 0x7c;
    /// Simulation: vehicles still loaded or running (integer).
    pub const MIN_EXPECTED: u8 = 0x7d;
    /// Generic string parameter (get: string key; set: compound of key and value).
    pub const PARAMETER: u8 = 0x7e;
    /// Simulation: number of vehicles in collisions in the last step (integer).
    pub const COLLIDING_NUMBER: u8 = 0x80;
    /// Simulation: ids of the vehicles in collisions in the last step (string list).
    pub const COLLIDING_IDS: u8 = 0x81;
    /// Simulation: collisions of the last step with their details (compound).
    pub const COLLISIONS: u8 = 0x23;
    /// Speed mode bitset (integer); see [`SpeedMode`](crate::SpeedMode).
    pub const SPEED_MODE: u8 = 0xb3;
    /// Lateral offset from the lane's centre line in m, positive to the left (double).
    pub const LANE_POSITION_LAT: u8 = 0xb8;
    /// Lane change mode bitset (integer); see [`LaneChangeMode`](crate::LaneChangeMode).
    pub const LANE_CHANGE_MODE: u8 = 0xb6;
    pub(crate) const CHANGE_LANE: u8 = 0x13;
    pub(crate) const SLOW_DOWN: u8 = 0x14;
    pub(crate) const MOVE_TO: u8 = 0x5c;
    pub(crate) const MOVE_TO_XY: u8 = 0xb4;
    pub(crate) const ADD_ROUTE: u8 = 0x80;
    pub(crate) const REMOVE: u8 = 0x81;
    pub(crate) const ADD_FULL: u8 = 0x85;
}

impl Sumo {
    /// Untyped value retrieval: `get` is the domain's get command (0xa0..0xaf), `var` a
    /// variable of [`var`], `param` the typed parameter the variable takes, if any.
    pub fn get(&mut self, get: u8, var: u8, object: &str, param: Option<&Value>) -> Result<Value> {
        self.checked(|s| s.conn.get(get, var, object, param))
    }

    /// Untyped state change: `set` is the domain's set command (0xc0..0xcf).
    pub fn set(&mut self, set: u8, var: u8, object: &str, value: &Value) -> Result<()> {
        self.checked(|s| s.conn.set(set, var, object, value))
    }

    /// Vehicle commands.
    pub fn vehicle(&mut self) -> Vehicles<'_> {
        Vehicles(self)
    }

    /// Vehicle type commands.
    pub fn vehicle_type(&mut self) -> VehicleTypes<'_> {
        VehicleTypes(self)
    }

    /// Simulation-wide values (time, collisions, departures).
    pub fn simulation(&mut self) -> Simulation<'_> {
        Simulation(self)
    }

    /// Lane geometry.
    pub fn lane(&mut self) -> Lanes<'_> {
        Lanes(self)
    }

    /// Route commands.
    pub fn route(&mut self) -> Routes<'_> {
        Routes(self)
    }

    fn get_typed<T>(
        &mut self,
        get: u8,
        var: u8,
        object: &str,
        param: Option<&Value>,
        pick: impl FnOnce(Value) -> std::result::Result<T, Value>,
        want: &'static str,
    ) -> Result<T> {
        let v = self.get(get, var, object, param)?;
        pick(v).map_err(|v| Error::Protocol {
            what: format!("get variable {var:#04x} of {object:?}"),
            detail: format!("expected a {want}, got a {}", v.type_name()),
        })
    }

    fn get_f64(&mut self, get: u8, var: u8, object: &str) -> Result<f64> {
        self.get_typed(
            get,
            var,
            object,
            None,
            |v| match v {
                Value::Double(x) => Ok(x),
                other => Err(other),
            },
            "double",
        )
    }

    fn get_i32(&mut self, get: u8, var: u8, object: &str) -> Result<i32> {
        self.get_typed(
            get,
            var,
            object,
            None,
            |v| match v {
                Value::Int(x) => Ok(x),
                other => Err(other),
            },
            "integer",
        )
    }

    fn get_string(&mut self, get: u8, var: u8, object: &str) -> Result<String> {
        self.get_typed(
            get,
            var,
            object,
            None,
            |v| match v {
                Value::String(x) => Ok(x),
                other => Err(other),
            },
            "string",
        )
    }

    fn get_strings(&mut self, get: u8, var: u8, object: &str) -> Result<Vec<String>> {
        self.get_typed(
            get,
            var,
            object,
            None,
            |v| match v {
                Value::StringList(x) => Ok(x),
                other => Err(other),
            },
            "string list",
        )
    }

    fn get_parameter(&mut self, get: u8, object: &str, key: &str) -> Result<String> {
        self.get_typed(
            get,
            var::PARAMETER,
            object,
            Some(&Value::String(key.to_string())),
            |v| match v {
                Value::String(x) => Ok(x),
                other => Err(other),
            },
            "string",
        )
    }

    fn set_parameter(&mut self, get: u8, object: &str, key: &str, value: &str) -> Result<()> {
        let v = Value::Compound(vec![
            Value::String(key.to_string()),
            Value::String(value.to_string()),
        ]);
        self.set(domain::set(get), var::PARAMETER, object, &v)
    }
}

/// A vehicle type parameter that TraCI reads and writes on a vehicle type, or on one vehicle
/// (which then gets its own copy of its type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TypeParam {
    /// Wished maximum acceleration in m/s^2 (`accel`; IDM's a).
    Accel,
    /// Wished maximum deceleration in m/s^2 (`decel`; IDM's comfortable b).
    Decel,
    /// Physically possible deceleration in m/s^2 (`emergencyDecel`).
    EmergencyDecel,
    /// Deceleration other drivers assume for this one in m/s^2 (`apparentDecel`).
    ApparentDecel,
    /// Desired time headway in s (`tau`; IDM's T).
    Tau,
    /// Gap at standstill in m (`minGap`; IDM's s0).
    MinGap,
    /// Maximum speed in m/s (`maxSpeed`).
    MaxSpeed,
    /// Driver imperfection `sigma` in [0, 1].
    Imperfection,
    /// Multiplier on the lane speed limit (`speedFactor`).
    SpeedFactor,
    /// Length in m.
    Length,
    /// Width in m.
    Width,
}

impl TypeParam {
    /// The TraCI variable id.
    pub fn var(self) -> u8 {
        match self {
            TypeParam::Accel => var::ACCEL,
            TypeParam::Decel => var::DECEL,
            TypeParam::EmergencyDecel => var::EMERGENCY_DECEL,
            TypeParam::ApparentDecel => var::APPARENT_DECEL,
            TypeParam::Tau => var::TAU,
            TypeParam::MinGap => var::MIN_GAP,
            TypeParam::MaxSpeed => var::MAX_SPEED,
            TypeParam::Imperfection => var::IMPERFECTION,
            TypeParam::SpeedFactor => var::SPEED_FACTOR,
            TypeParam::Length => var::LENGTH,
            TypeParam::Width => var::WIDTH,
        }
    }
}

/// Bits of the speed mode (`setSpeedMode`): which of SUMO's checks apply to speeds and
/// accelerations set over TraCI. A set bit enables the check, except
/// [`DISREGARD_RIGHT_OF_WAY_IN_JUNCTION`](Self::DISREGARD_RIGHT_OF_WAY_IN_JUNCTION).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpeedMode(pub i32);

impl SpeedMode {
    /// Bit 0: keep the car-following model's safe speed.
    pub const SAFE_SPEED: i32 = 1;
    /// Bit 1: keep the type's maximum acceleration.
    pub const MAX_ACCEL: i32 = 2;
    /// Bit 2: keep the type's maximum deceleration.
    pub const MAX_DECEL: i32 = 4;
    /// Bit 3: right of way at intersections.
    pub const RIGHT_OF_WAY: i32 = 8;
    /// Bit 4: brake hard for a red light.
    pub const RED_LIGHT: i32 = 16;
    /// Bit 5 (inverted): ignore right of way inside intersections.
    pub const DISREGARD_RIGHT_OF_WAY_IN_JUNCTION: i32 = 32;
    /// SUMO's default: every check on (31).
    pub const DEFAULT: SpeedMode = SpeedMode(31);
    /// Every check off (32): the commanded speed or acceleration is applied as given.
    pub const UNCHECKED: SpeedMode = SpeedMode(32);
}

/// The lane change mode bitset (`setLaneChangeMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LaneChangeMode(pub i32);

impl LaneChangeMode {
    /// SUMO's default (1621): all of the model's own changes unless they conflict with a
    /// TraCI request; TraCI requests respect others' safe gaps.
    pub const DEFAULT: LaneChangeMode = LaneChangeMode(1621);
    /// No changes of its own; TraCI requests respect others' speed and brake gaps (512).
    pub const ONLY_TRACI_SAFE: LaneChangeMode = LaneChangeMode(512);
    /// No changes of its own; TraCI requests only avoid immediate collisions (256).
    pub const ONLY_TRACI_AVOID_COLLISION: LaneChangeMode = LaneChangeMode(256);
    /// No changes of its own; TraCI requests are executed whatever the others do (0).
    pub const ONLY_TRACI_UNCHECKED: LaneChangeMode = LaneChangeMode(0);
}

/// A vehicle to insert ([`Vehicles::add`]). The departure fields take SUMO's own syntax
/// (numbers or keywords), as in a route file.
#[derive(Debug, Clone, PartialEq)]
pub struct NewVehicle {
    /// The new vehicle's id.
    pub id: String,
    /// An existing route id.
    pub route: String,
    /// An existing vehicle type id (`DEFAULT_VEHTYPE` is always there).
    pub vtype: String,
    /// Departure time: seconds, or `now`.
    pub depart: String,
    /// Departure lane: index, or `first`, `free`, `best`, ...
    pub depart_lane: String,
    /// Departure position of the front bumper along the lane in m, or `base`, `free`, ...
    pub depart_pos: String,
    /// Departure speed in m/s, or `max`, `desired`, ...
    pub depart_speed: String,
}

impl NewVehicle {
    /// A vehicle on `route` of type `vtype`, departing now on the first lane at the start
    /// (`base`: the whole vehicle on the lane), at speed 0.
    pub fn new(id: &str, route: &str, vtype: &str) -> Self {
        Self {
            id: id.into(),
            route: route.into(),
            vtype: vtype.into(),
            depart: "now".into(),
            depart_lane: "first".into(),
            depart_pos: "base".into(),
            depart_speed: "0".into(),
        }
    }

    /// Sets the departure lane index.
    pub fn lane(mut self, index: u32) -> Self {
        self.depart_lane = index.to_string();
        self
    }

    /// Sets the departure position of the front bumper in m along the lane.
    pub fn pos(mut self, pos: f64) -> Self {
        self.depart_pos = format!("{pos}");
        self
    }

    /// Sets the departure speed in m/s.
    pub fn speed(mut self, speed: f64) -> Self {
        self.depart_speed = format!("{speed}");
        self
    }
}

/// One collision of the last step (`simulation.getCollisions`).
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// The vehicle that drove into the other.
    pub collider: String,
    /// The vehicle it hit.
    pub victim: String,
    /// The collider's type.
    pub collider_type: String,
    /// The victim's type.
    pub victim_type: String,
    /// The collider's speed in m/s.
    pub collider_speed: f64,
    /// The victim's speed in m/s.
    pub victim_speed: f64,
    /// SUMO's kind of collision (`collision`, `frontal`, `junction`, ...).
    pub kind: String,
    /// The lane it happened on.
    pub lane: String,
    /// Position along that lane in m.
    pub pos: f64,
}

/// The leader of a vehicle ([`Vehicles::leader`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Leader {
    /// The leader's id.
    pub id: String,
    /// Gap in m from this vehicle's front plus its minGap to the leader's back.
    pub gap: f64,
}

/// Vehicle commands ([`Sumo::vehicle`]).
#[derive(Debug)]
pub struct Vehicles<'a>(&'a mut Sumo);

const V: u8 = domain::VEHICLE;

impl Vehicles<'_> {
    /// Ids of the vehicles in the network (inserted, not yet arrived).
    pub fn ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(V, var::ID_LIST, "")
    }

    /// Inserts a vehicle. It enters the network in the next step, if its departure place is
    /// free (else SUMO keeps trying in the following steps).
    pub fn add(&mut self, v: &NewVehicle) -> Result<()> {
        let s = |x: &str| Value::String(x.to_string());
        // The 14 fields of `add` (0x85); the arrival, district, line and person fields keep
        // SUMO's defaults.
        let value = Value::Compound(vec![
            s(&v.route),
            s(&v.vtype),
            s(&v.depart),
            s(&v.depart_lane),
            s(&v.depart_pos),
            s(&v.depart_speed),
            s("current"),
            s("max"),
            s("current"),
            s(""),
            s(""),
            s(""),
            Value::Int(0),
            Value::Int(0),
        ]);
        self.0.set(domain::set(V), var::ADD_FULL, &v.id, &value)
    }

    /// Removes a vehicle (reason: vaporized).
    pub fn remove(&mut self, id: &str) -> Result<()> {
        self.0.set(domain::set(V), var::REMOVE, id, &Value::Byte(3))
    }

    /// Position (x, y) of the front bumper's centre in network coordinates, m.
    pub fn position(&mut self, id: &str) -> Result<(f64, f64)> {
        self.0.get_typed(
            V,
            var::POSITION,
            id,
            None,
            |v| match v {
                Value::Position2D { x, y } => Ok((x, y)),
                other => Err(other),
            },
            "2D position",
        )
    }

    /// Heading in navigational degrees (0 = +y, 90 = +x, clockwise).
    pub fn angle(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::ANGLE, id)
    }

    /// Speed in m/s.
    pub fn speed(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::SPEED, id)
    }

    /// Acceleration of the last step in m/s^2.
    pub fn acceleration(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::ACCELERATION, id)
    }

    /// Id of the lane the vehicle is on.
    pub fn lane_id(&mut self, id: &str) -> Result<String> {
        self.0.get_string(V, var::LANE_ID, id)
    }

    /// Index of the lane the vehicle is on, 0 the rightmost.
    pub fn lane_index(&mut self, id: &str) -> Result<i32> {
        self.0.get_i32(V, var::LANE_INDEX, id)
    }

    /// Position of the front bumper along its lane in m.
    pub fn lane_position(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::LANE_POSITION, id)
    }

    /// Lateral offset from the lane's centre line in m (positive: left).
    pub fn lateral_lane_position(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::LANE_POSITION_LAT, id)
    }

    /// Id of the edge the vehicle is on (an internal junction edge starts with `:`).
    pub fn road_id(&mut self, id: &str) -> Result<String> {
        self.0.get_string(V, var::ROAD_ID, id)
    }

    /// Vehicle type id (`typeid@vehid` once a type parameter was set on this vehicle).
    pub fn type_id(&mut self, id: &str) -> Result<String> {
        self.0.get_string(V, var::TYPE, id)
    }

    /// Length in m.
    pub fn length(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::LENGTH, id)
    }

    /// Width in m.
    pub fn width(&mut self, id: &str) -> Result<f64> {
        self.0.get_f64(V, var::WIDTH, id)
    }

    /// The nearest leader on the vehicle's lanes within at least `look_ahead` m, if any.
    pub fn leader(&mut self, id: &str, look_ahead: f64) -> Result<Option<Leader>> {
        let v = self.0.get_typed(
            V,
            var::LEADER,
            id,
            Some(&Value::Double(look_ahead)),
            |v| match v {
                Value::Compound(m) if m.len() == 2 => match (&m[0], &m[1]) {
                    (Value::String(l), Value::Double(g)) => Ok((l.clone(), *g)),
                    _ => Err(Value::Compound(m)),
                },
                other => Err(other),
            },
            "compound (string, double)",
        )?;
        Ok((!v.0.is_empty()).then_some(Leader { id: v.0, gap: v.1 }))
    }

    /// A type parameter of this vehicle.
    pub fn type_param(&mut self, id: &str, p: TypeParam) -> Result<f64> {
        self.0.get_f64(V, p.var(), id)
    }

    /// Sets a type parameter for this vehicle alone.
    pub fn set_type_param(&mut self, id: &str, p: TypeParam, value: f64) -> Result<()> {
        self.0
            .set(domain::set(V), p.var(), id, &Value::Double(value))
    }

    /// Holds `speed` m/s from the next step on (within the speed mode's checks); a negative
    /// speed gives control back to the car-following model.
    pub fn set_speed(&mut self, id: &str, speed: f64) -> Result<()> {
        self.0
            .set(domain::set(V), var::SPEED, id, &Value::Double(speed))
    }

    /// Changes the speed linearly to `speed` over `duration` s.
    pub fn slow_down(&mut self, id: &str, speed: f64, duration: f64) -> Result<()> {
        let v = Value::Compound(vec![Value::Double(speed), Value::Double(duration)]);
        self.0.set(domain::set(V), var::SLOW_DOWN, id, &v)
    }

    /// Drives with acceleration `accel` m/s^2 for `duration` s (within the speed mode's
    /// checks).
    pub fn set_acceleration(&mut self, id: &str, accel: f64, duration: f64) -> Result<()> {
        let v = Value::Compound(vec![Value::Double(accel), Value::Double(duration)]);
        self.0.set(domain::set(V), var::ACCELERATION, id, &v)
    }

    /// Sets the speed mode: which safety checks apply to commanded speeds.
    pub fn set_speed_mode(&mut self, id: &str, mode: SpeedMode) -> Result<()> {
        self.0
            .set(domain::set(V), var::SPEED_MODE, id, &Value::Int(mode.0))
    }

    /// The speed mode.
    pub fn speed_mode(&mut self, id: &str) -> Result<SpeedMode> {
        self.0.get_i32(V, var::SPEED_MODE, id).map(SpeedMode)
    }

    /// Sets the lane change mode.
    pub fn set_lane_change_mode(&mut self, id: &str, mode: LaneChangeMode) -> Result<()> {
        self.0.set(
            domain::set(V),
            var::LANE_CHANGE_MODE,
            id,
            &Value::Int(mode.0),
        )
    }

    /// Asks for a change to lane `index` of the current edge, kept for `duration` s.
    pub fn change_lane(&mut self, id: &str, index: u8, duration: f64) -> Result<()> {
        let index = i8::try_from(index).map_err(|_| Error::Invalid {
            what: "lane index",
            reason: format!("{index} is above 127"),
        })?;
        let v = Value::Compound(vec![Value::Byte(index), Value::Double(duration)]);
        self.0.set(domain::set(V), var::CHANGE_LANE, id, &v)
    }

    /// Moves the vehicle to `pos` m along `lane` (a lane on its route), keeping its speed;
    /// no collision checks.
    pub fn move_to(&mut self, id: &str, lane: &str, pos: f64) -> Result<()> {
        let v = Value::Compound(vec![Value::String(lane.to_string()), Value::Double(pos)]);
        self.0.set(domain::set(V), var::MOVE_TO, id, &v)
    }

    /// Places the front bumper at network position (x, y) with heading `angle` (navigational
    /// degrees); `edge` and `lane` (or `""` and -1) resolve ambiguities; `keep_route` is
    /// SUMO's bitset (1: stay on the route, 2: exact position, 4: ignore permissions).
    #[allow(clippy::too_many_arguments)]
    pub fn move_to_xy(
        &mut self,
        id: &str,
        edge: &str,
        lane: i32,
        x: f64,
        y: f64,
        angle: f64,
        keep_route: u8,
    ) -> Result<()> {
        let v = Value::Compound(vec![
            Value::String(edge.to_string()),
            Value::Int(lane),
            Value::Double(x),
            Value::Double(y),
            Value::Double(angle),
            Value::Byte(keep_route as i8),
        ]);
        self.0.set(domain::set(V), var::MOVE_TO_XY, id, &v)
    }

    /// A generic parameter, e.g. `laneChangeModel.lcCooperative`.
    pub fn parameter(&mut self, id: &str, key: &str) -> Result<String> {
        self.0.get_parameter(V, id, key)
    }

    /// Sets a generic parameter; `laneChangeModel.<attr>` sets a lane-change model attribute
    /// (`lcCooperative`, `lcSpeedGain`, ...) of this vehicle.
    pub fn set_parameter(&mut self, id: &str, key: &str, value: &str) -> Result<()> {
        self.0.set_parameter(V, id, key, value)
    }

    /// Subscribes to variables of [`var`] of a vehicle: from the next step on,
    /// [`Sumo::step`] returns their values; the first values come back at once.
    pub fn subscribe(&mut self, id: &str, vars: &[u8]) -> Result<SubscriptionResult> {
        self.0
            .checked(|s| s.conn.subscribe(domain::subscribe(V), id, vars))
    }
}

/// Vehicle type commands ([`Sumo::vehicle_type`]). A change applies to the vehicles of the
/// type that have no copy of their own; lane-change model attributes are copied into each
/// vehicle when it is created, so set those in the route file or per vehicle.
#[derive(Debug)]
pub struct VehicleTypes<'a>(&'a mut Sumo);

const VT: u8 = domain::VEHICLE_TYPE;

impl VehicleTypes<'_> {
    /// Ids of all vehicle types.
    pub fn ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(VT, var::ID_LIST, "")
    }

    /// A parameter of a type.
    pub fn param(&mut self, type_id: &str, p: TypeParam) -> Result<f64> {
        self.0.get_f64(VT, p.var(), type_id)
    }

    /// Sets a parameter of a type.
    pub fn set_param(&mut self, type_id: &str, p: TypeParam, value: f64) -> Result<()> {
        self.0
            .set(domain::set(VT), p.var(), type_id, &Value::Double(value))
    }

    /// A generic parameter of a type.
    pub fn parameter(&mut self, type_id: &str, key: &str) -> Result<String> {
        self.0.get_parameter(VT, type_id, key)
    }

    /// Sets a generic parameter of a type.
    pub fn set_parameter(&mut self, type_id: &str, key: &str, value: &str) -> Result<()> {
        self.0.set_parameter(VT, type_id, key, value)
    }
}

/// Simulation-wide values ([`Sumo::simulation`]).
#[derive(Debug)]
pub struct Simulation<'a>(&'a mut Sumo);

const SIM: u8 = domain::SIMULATION;

impl Simulation<'_> {
    /// Simulation time in s.
    pub fn time(&mut self) -> Result<f64> {
        self.0.get_f64(SIM, var::TIME, "")
    }

    /// Step length in s.
    pub fn delta_t(&mut self) -> Result<f64> {
        self.0.get_f64(SIM, var::DELTA_T, "")
    }

    /// Vehicles loaded or in the network that have not arrived yet.
    pub fn min_expected_number(&mut self) -> Result<i32> {
        self.0.get_i32(SIM, var::MIN_EXPECTED, "")
    }

    /// Ids of the vehicles that entered the network in the last step.
    pub fn departed_ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(SIM, var::DEPARTED_IDS, "")
    }

    /// Ids of the vehicles that left the network in the last step.
    pub fn arrived_ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(SIM, var::ARRIVED_IDS, "")
    }

    /// Ids of the vehicles involved in a collision in the last step.
    pub fn colliding_ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(SIM, var::COLLIDING_IDS, "")
    }

    /// The collisions of the last step.
    pub fn collisions(&mut self) -> Result<Vec<Collision>> {
        self.0.checked(|s| {
            s.conn
                .get_with(SIM, var::COLLISIONS, "", None, read_collisions)
        })
    }
}

/// The collision list. SUMO 1.28 sends a compound tag and a member count that does not count
/// the members (5 for one collision of 10 fields), so the count is skipped: then a typed
/// integer n and n collisions of 9 typed fields each.
fn read_collisions(r: &mut Reader<'_>) -> std::result::Result<Vec<Collision>, WireError> {
    fn string(r: &mut Reader<'_>) -> std::result::Result<String, WireError> {
        match Value::decode(r)? {
            Value::String(s) => Ok(s),
            _ => Err(WireError::UnexpectedType { expected: "string" }),
        }
    }
    fn double(r: &mut Reader<'_>) -> std::result::Result<f64, WireError> {
        match Value::decode(r)? {
            Value::Double(d) => Ok(d),
            _ => Err(WireError::UnexpectedType { expected: "double" }),
        }
    }
    if r.u8()? != tag::COMPOUND {
        return Err(WireError::UnexpectedType {
            expected: "compound",
        });
    }
    let _unreliable_count = r.i32()?;
    let n = match Value::decode(r)? {
        Value::Int(n) => usize::try_from(n).map_err(|_| WireError::NegativeLength(n))?,
        _ => {
            return Err(WireError::UnexpectedType {
                expected: "integer",
            });
        }
    };
    // Each collision takes well over 9 bytes: a cap that a corrupt count cannot blow.
    let mut out = Vec::with_capacity(n.min(r.remaining() / 9));
    for _ in 0..n {
        out.push(Collision {
            collider: string(r)?,
            victim: string(r)?,
            collider_type: string(r)?,
            victim_type: string(r)?,
            collider_speed: double(r)?,
            victim_speed: double(r)?,
            kind: string(r)?,
            lane: string(r)?,
            pos: double(r)?,
        });
    }
    Ok(out)
}

/// Lane geometry ([`Sumo::lane`]).
#[derive(Debug)]
pub struct Lanes<'a>(&'a mut Sumo);

const L: u8 = domain::LANE;

impl Lanes<'_> {
    /// Ids of all lanes (internal junction lanes start with `:`).
    pub fn ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(L, var::ID_LIST, "")
    }

    /// Length in m: the distance a vehicle drives along it.
    pub fn length(&mut self, lane: &str) -> Result<f64> {
        self.0.get_f64(L, var::LENGTH, lane)
    }

    /// Width in m.
    pub fn width(&mut self, lane: &str) -> Result<f64> {
        self.0.get_f64(L, var::WIDTH, lane)
    }

    /// Centre line as network points.
    pub fn shape(&mut self, lane: &str) -> Result<Vec<(f64, f64)>> {
        self.0.get_typed(
            L,
            var::SHAPE,
            lane,
            None,
            |v| match v {
                Value::Polygon(p) => Ok(p),
                other => Err(other),
            },
            "polygon",
        )
    }
}

/// Route commands ([`Sumo::route`]).
#[derive(Debug)]
pub struct Routes<'a>(&'a mut Sumo);

impl Routes<'_> {
    /// Ids of all routes.
    pub fn ids(&mut self) -> Result<Vec<String>> {
        self.0.get_strings(domain::ROUTE, var::ID_LIST, "")
    }

    /// Adds a route through `edges`, in driving order.
    pub fn add(&mut self, id: &str, edges: &[&str]) -> Result<()> {
        let v = Value::StringList(edges.iter().map(|e| e.to_string()).collect());
        self.0
            .set(domain::set(domain::ROUTE), var::ADD_ROUTE, id, &v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collisions_decode() {
        // As SUMO 1.28 sends one collision: compound tag 0f, a count of 5 (sic), typed int 1,
        // then the 9 typed fields.
        let mut bytes = vec![0x0f, 0, 0, 0, 5];
        Value::Int(1).encode(&mut bytes);
        for s in ["b", "a", "car", "car"] {
            Value::String(s.into()).encode(&mut bytes);
        }
        Value::Double(15.0).encode(&mut bytes);
        Value::Double(0.0).encode(&mut bytes);
        Value::String("collision".into()).encode(&mut bytes);
        Value::String("e_0".into()).encode(&mut bytes);
        Value::Double(42.5).encode(&mut bytes);
        let mut r = Reader::new(&bytes);
        let c = read_collisions(&mut r).unwrap();
        assert_eq!(r.remaining(), 0);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].collider, "b");
        assert_eq!(c[0].victim, "a");
        assert_eq!(c[0].collider_speed, 15.0);
        assert_eq!(c[0].kind, "collision");
        assert_eq!(c[0].pos, 42.5);
        // Cut short: an error, not a panic.
        assert!(read_collisions(&mut Reader::new(&bytes[..bytes.len() - 3])).is_err());
        let none = [0x0f, 0, 0, 0, 1, 0x09, 0, 0, 0, 0];
        assert!(read_collisions(&mut Reader::new(&none)).unwrap().is_empty());
    }
}
