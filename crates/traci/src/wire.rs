//! The TraCI wire format: typed values, command framing and message framing.
//!
//! Everything is big-endian. A *message* is a 4-byte length (counting itself) followed by
//! commands. A *command* is a 1-byte length (counting the length byte and the 1-byte
//! identifier) followed by the identifier and the content; a command longer than 255 bytes
//! instead starts with a 0 byte and a 4-byte length (counting the 0 byte, the 4 length bytes
//! and the identifier). Values carry a 1-byte type tag when they are *typed* (variable values,
//! compound members); the few untyped fields (the object id of a get or set command, the
//! target time of a simulation step) are written bare.
//!
//! Source: the TraCI protocol pages of the SUMO documentation ("Protocol", "SUMO ID Commands
//! Structure", "Control-related commands", "Object Variable Subscription").

use crate::error::WireError;

/// Type tags of typed values.
pub(crate) mod tag {
    pub const POSITION_LON_LAT: u8 = 0x00;
    pub const POSITION_2D: u8 = 0x01;
    pub const POSITION_LON_LAT_ALT: u8 = 0x02;
    pub const POSITION_3D: u8 = 0x03;
    pub const POSITION_ROADMAP: u8 = 0x04;
    pub const POLYGON: u8 = 0x06;
    pub const UBYTE: u8 = 0x07;
    pub const BYTE: u8 = 0x08;
    pub const INTEGER: u8 = 0x09;
    pub const DOUBLE: u8 = 0x0B;
    pub const STRING: u8 = 0x0C;
    pub const STRINGLIST: u8 = 0x0E;
    pub const COMPOUND: u8 = 0x0F;
    pub const DOUBLELIST: u8 = 0x10;
    pub const COLOR: u8 = 0x11;
}

/// SUMO's marker for "no value" in double fields (`INVALID_DOUBLE_VALUE`), e.g. an unset
/// subscription interval or a `moveToXY` angle to be taken from the lane.
pub const INVALID_DOUBLE: f64 = -1073741824.0;

/// A typed TraCI value, as SUMO returns it for a variable and as a set command sends it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Unsigned byte (tag 0x07).
    Ubyte(u8),
    /// Signed byte (tag 0x08).
    Byte(i8),
    /// 32-bit integer (tag 0x09), also used for bitsets.
    Int(i32),
    /// 64-bit IEEE 754 double (tag 0x0B).
    Double(f64),
    /// String (tag 0x0C): 32-bit byte count, then the bytes (SUMO sends ASCII or UTF-8).
    String(String),
    /// List of strings (tag 0x0E): 32-bit count, then the strings.
    StringList(Vec<String>),
    /// List of doubles (tag 0x10): 32-bit count, then the doubles.
    DoubleList(Vec<f64>),
    /// Compound (tag 0x0F): 32-bit member count, then the typed members.
    Compound(Vec<Value>),
    /// Cartesian position in network coordinates, m (tag 0x01).
    Position2D {
        /// x in m.
        x: f64,
        /// y in m.
        y: f64,
    },
    /// Cartesian position with height, m (tag 0x03).
    Position3D {
        /// x in m.
        x: f64,
        /// y in m.
        y: f64,
        /// z in m.
        z: f64,
    },
    /// Geographic position (tag 0x00): longitude and latitude in degrees.
    LonLat {
        /// Longitude in degrees.
        lon: f64,
        /// Latitude in degrees.
        lat: f64,
    },
    /// Geographic position with altitude (tag 0x02).
    LonLatAlt {
        /// Longitude in degrees.
        lon: f64,
        /// Latitude in degrees.
        lat: f64,
        /// Altitude in m.
        alt: f64,
    },
    /// Position on the road network (tag 0x04): edge id, position along it, lane index.
    RoadMap {
        /// Edge id.
        edge: String,
        /// Position along the edge in m.
        pos: f64,
        /// Lane index, 0 the rightmost.
        lane: u8,
    },
    /// Polygon (tag 0x06): points in network coordinates.
    Polygon(Vec<(f64, f64)>),
    /// Colour (tag 0x11): red, green, blue, alpha.
    Color([u8; 4]),
}

impl Value {
    /// Name of the value's type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Ubyte(_) => "ubyte",
            Value::Byte(_) => "byte",
            Value::Int(_) => "integer",
            Value::Double(_) => "double",
            Value::String(_) => "string",
            Value::StringList(_) => "string list",
            Value::DoubleList(_) => "double list",
            Value::Compound(_) => "compound",
            Value::Position2D { .. } => "2D position",
            Value::Position3D { .. } => "3D position",
            Value::LonLat { .. } => "lon-lat position",
            Value::LonLatAlt { .. } => "lon-lat-alt position",
            Value::RoadMap { .. } => "road map position",
            Value::Polygon(_) => "polygon",
            Value::Color(_) => "color",
        }
    }

    /// Appends the value with its type tag.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Value::Ubyte(v) => {
                out.push(tag::UBYTE);
                out.push(*v);
            }
            Value::Byte(v) => {
                out.push(tag::BYTE);
                out.extend_from_slice(&v.to_be_bytes());
            }
            Value::Int(v) => {
                out.push(tag::INTEGER);
                put_i32(out, *v);
            }
            Value::Double(v) => {
                out.push(tag::DOUBLE);
                put_f64(out, *v);
            }
            Value::String(s) => {
                out.push(tag::STRING);
                put_string(out, s);
            }
            Value::StringList(list) => {
                out.push(tag::STRINGLIST);
                put_len(out, list.len());
                for s in list {
                    put_string(out, s);
                }
            }
            Value::DoubleList(list) => {
                out.push(tag::DOUBLELIST);
                put_len(out, list.len());
                for v in list {
                    put_f64(out, *v);
                }
            }
            Value::Compound(members) => {
                out.push(tag::COMPOUND);
                put_len(out, members.len());
                for m in members {
                    m.encode(out);
                }
            }
            Value::Position2D { x, y } => {
                out.push(tag::POSITION_2D);
                put_f64(out, *x);
                put_f64(out, *y);
            }
            Value::Position3D { x, y, z } => {
                out.push(tag::POSITION_3D);
                put_f64(out, *x);
                put_f64(out, *y);
                put_f64(out, *z);
            }
            Value::LonLat { lon, lat } => {
                out.push(tag::POSITION_LON_LAT);
                put_f64(out, *lon);
                put_f64(out, *lat);
            }
            Value::LonLatAlt { lon, lat, alt } => {
                out.push(tag::POSITION_LON_LAT_ALT);
                put_f64(out, *lon);
                put_f64(out, *lat);
                put_f64(out, *alt);
            }
            Value::RoadMap { edge, pos, lane } => {
                out.push(tag::POSITION_ROADMAP);
                put_string(out, edge);
                put_f64(out, *pos);
                out.push(*lane);
            }
            Value::Polygon(points) => {
                out.push(tag::POLYGON);
                // The point count is one byte; longer polygons use 0 and a 32-bit count.
                if points.len() <= 255 {
                    out.push(points.len() as u8);
                } else {
                    out.push(0);
                    put_len(out, points.len());
                }
                for (x, y) in points {
                    put_f64(out, *x);
                    put_f64(out, *y);
                }
            }
            Value::Color(rgba) => {
                out.push(tag::COLOR);
                out.extend_from_slice(rgba);
            }
        }
    }

    /// Reads one typed value (tag first).
    pub fn decode(r: &mut Reader<'_>) -> Result<Value, WireError> {
        let tag = r.u8()?;
        Ok(match tag {
            tag::UBYTE => Value::Ubyte(r.u8()?),
            tag::BYTE => Value::Byte(r.u8()? as i8),
            tag::INTEGER => Value::Int(r.i32()?),
            tag::DOUBLE => Value::Double(r.f64()?),
            tag::STRING => Value::String(r.string()?),
            tag::STRINGLIST => Value::StringList(r.string_list()?),
            tag::DOUBLELIST => {
                let n = r.count()?;
                let mut list = Vec::with_capacity(n.min(r.remaining() / 8));
                for _ in 0..n {
                    list.push(r.f64()?);
                }
                Value::DoubleList(list)
            }
            tag::COMPOUND => {
                let n = r.count()?;
                // Each member takes at least two bytes: a cap that a corrupt count cannot blow.
                let mut members = Vec::with_capacity(n.min(r.remaining() / 2));
                for _ in 0..n {
                    members.push(Value::decode(r)?);
                }
                Value::Compound(members)
            }
            tag::POSITION_2D => Value::Position2D {
                x: r.f64()?,
                y: r.f64()?,
            },
            tag::POSITION_3D => Value::Position3D {
                x: r.f64()?,
                y: r.f64()?,
                z: r.f64()?,
            },
            tag::POSITION_LON_LAT => Value::LonLat {
                lon: r.f64()?,
                lat: r.f64()?,
            },
            tag::POSITION_LON_LAT_ALT => Value::LonLatAlt {
                lon: r.f64()?,
                lat: r.f64()?,
                alt: r.f64()?,
            },
            tag::POSITION_ROADMAP => Value::RoadMap {
                edge: r.string()?,
                pos: r.f64()?,
                lane: r.u8()?,
            },
            tag::POLYGON => {
                let short = r.u8()?;
                let n = if short == 0 {
                    r.count()?
                } else {
                    usize::from(short)
                };
                let mut points = Vec::with_capacity(n.min(r.remaining() / 16));
                for _ in 0..n {
                    points.push((r.f64()?, r.f64()?));
                }
                Value::Polygon(points)
            }
            tag::COLOR => {
                let b = r.bytes(4)?;
                Value::Color([b[0], b[1], b[2], b[3]])
            }
            other => return Err(WireError::UnknownType(other)),
        })
    }

    /// The value as a double, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(v) => Some(*v),
            _ => None,
        }
    }

    /// The value as an integer, if it is one.
    pub fn as_i32(&self) -> Option<i32> {
        match self {
            Value::Int(v) => Some(*v),
            _ => None,
        }
    }

    /// The value as a string, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }
}

/// Appends a big-endian 32-bit integer.
pub fn put_i32(out: &mut Vec<u8>, v: i32) {
    out.extend_from_slice(&v.to_be_bytes());
}

/// Appends a big-endian IEEE 754 double.
pub fn put_f64(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&v.to_be_bytes());
}

/// Appends an untyped string: 32-bit byte count, then the bytes.
pub fn put_string(out: &mut Vec<u8>, s: &str) {
    put_len(out, s.len());
    out.extend_from_slice(s.as_bytes());
}

fn put_len(out: &mut Vec<u8>, n: usize) {
    // No TraCI object comes near 2^31 elements; saturating keeps the encoder total.
    put_i32(out, i32::try_from(n).unwrap_or(i32::MAX));
}

/// Appends one command: its length header (short or extended), identifier and content.
pub fn put_command(out: &mut Vec<u8>, id: u8, content: &[u8]) {
    let short = content.len() + 2;
    if short <= 255 {
        out.push(short as u8);
    } else {
        out.push(0);
        put_len(out, content.len() + 6);
    }
    out.push(id);
    out.extend_from_slice(content);
}

/// Wraps commands (each already framed by [`put_command`]) into a message with its 4-byte
/// length header.
pub fn message(commands: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(commands.len() + 4);
    put_len(&mut out, commands.len() + 4);
    out.extend_from_slice(commands);
    out
}

/// Content of a value-retrieval command: variable id, object id (untyped) and, for the
/// variables that take one, a typed parameter.
pub fn get_content(var: u8, object: &str, param: Option<&Value>) -> Vec<u8> {
    let mut out = Vec::with_capacity(5 + object.len());
    out.push(var);
    put_string(&mut out, object);
    if let Some(p) = param {
        p.encode(&mut out);
    }
    out
}

/// Content of a state-change command: variable id, object id (untyped), typed new value.
pub fn set_content(var: u8, object: &str, value: &Value) -> Vec<u8> {
    let mut out = get_content(var, object, None);
    value.encode(&mut out);
    out
}

/// A cursor over received bytes.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Takes the next `n` bytes.
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        if self.remaining() < n {
            return Err(WireError::Truncated {
                needed: n,
                left: self.remaining(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// Reads an unsigned byte.
    pub fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.bytes(1)?[0])
    }

    /// Reads a big-endian 32-bit integer.
    pub fn i32(&mut self) -> Result<i32, WireError> {
        let b = self.bytes(4)?;
        Ok(i32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Reads a big-endian double.
    pub fn f64(&mut self) -> Result<f64, WireError> {
        let b = self.bytes(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_be_bytes(a))
    }

    /// Reads a 32-bit element count, which must not be negative.
    pub fn count(&mut self) -> Result<usize, WireError> {
        let n = self.i32()?;
        usize::try_from(n).map_err(|_| WireError::NegativeLength(n))
    }

    /// Reads an untyped string.
    pub fn string(&mut self) -> Result<String, WireError> {
        let n = self.count()?;
        let b = self.bytes(n)?;
        // SUMO ids are ASCII; anything else is kept, with invalid bytes replaced, rather than
        // failing a whole step over a display name.
        Ok(String::from_utf8_lossy(b).into_owned())
    }

    /// Reads an untyped string list.
    pub fn string_list(&mut self) -> Result<Vec<String>, WireError> {
        let n = self.count()?;
        // Each string takes at least its 4-byte length.
        let mut list = Vec::with_capacity(n.min(self.remaining() / 4));
        for _ in 0..n {
            list.push(self.string()?);
        }
        Ok(list)
    }

    /// Reads one framed command: returns its identifier and a reader over its content.
    pub fn command(&mut self) -> Result<(u8, Reader<'a>), WireError> {
        let short = self.u8()?;
        let content_len = if short == 0 {
            let total = self.count()?;
            total
                .checked_sub(6)
                .ok_or(WireError::BadCommandLength(total))?
        } else {
            usize::from(short)
                .checked_sub(2)
                .ok_or(WireError::BadCommandLength(usize::from(short)))?
        };
        let id = self.u8()?;
        Ok((id, Reader::new(self.bytes(content_len)?)))
    }
}

/// The result field of a status response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusCode {
    /// 0x00: the command succeeded.
    Ok,
    /// 0x01: the command is not implemented by this server.
    NotImplemented,
    /// 0xFF: the command failed.
    Err,
    /// Any other byte (not defined by the protocol).
    Other(u8),
}

impl From<u8> for StatusCode {
    fn from(b: u8) -> Self {
        match b {
            0x00 => StatusCode::Ok,
            0x01 => StatusCode::NotImplemented,
            0xFF => StatusCode::Err,
            other => StatusCode::Other(other),
        }
    }
}

/// A status response: which command it acknowledges, the result and the description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    /// Identifier of the acknowledged command.
    pub command: u8,
    /// Result code.
    pub code: StatusCode,
    /// SUMO's description (the error message when the command failed).
    pub description: String,
}

/// Reads a status response (a framed command whose content is a result byte and a string).
pub fn read_status(r: &mut Reader<'_>) -> Result<Status, WireError> {
    let (command, mut c) = r.command()?;
    let code = StatusCode::from(c.u8()?);
    let description = c.string()?;
    Ok(Status {
        command,
        code,
        description,
    })
}

/// One object's values from a variable subscription response.
#[derive(Debug, Clone, PartialEq)]
pub struct SubscriptionResult {
    /// Response identifier (the subscribe command's identifier + 0x10).
    pub response: u8,
    /// The object's id.
    pub object: String,
    /// Each subscribed variable with its value, or SUMO's error message for it.
    pub values: Vec<(u8, Result<Value, String>)>,
}

/// Reads one variable subscription response (framed command).
pub fn read_subscription(r: &mut Reader<'_>) -> Result<SubscriptionResult, WireError> {
    let (response, mut c) = r.command()?;
    if !(0xe0..=0xef).contains(&response) {
        // Context subscriptions (0x9X) carry a different layout; this client sends none.
        return Err(WireError::UnexpectedCommand {
            expected: 0xe0,
            found: response,
        });
    }
    let object = c.string()?;
    let n = c.u8()?;
    let mut values = Vec::with_capacity(usize::from(n));
    for _ in 0..n {
        let var = c.u8()?;
        let status = c.u8()?;
        let value = Value::decode(&mut c)?;
        if status == 0 {
            values.push((var, Ok(value)));
        } else {
            let msg = match value {
                Value::String(s) => s,
                other => format!("error status {status:#04x} with a {}", other.type_name()),
            };
            values.push((var, Err(msg)));
        }
    }
    Ok(SubscriptionResult {
        response,
        object,
        values,
    })
}

#[cfg(test)]
mod tests {
    //! Byte strings written by hand from the protocol tables of the SUMO documentation.

    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).unwrap())
            .collect()
    }

    #[test]
    fn get_version_request() {
        // Message length 6 (4 + command), command length 2 (length byte + id), id 0x00.
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0x00, &[]);
        assert_eq!(message(&cmd), hex("00 00 00 06 02 00"));
    }

    #[test]
    fn simulation_step_request() {
        // Command 0x02 with an untyped double target time 1.5 s = 0x3FF8000000000000.
        let mut content = Vec::new();
        put_f64(&mut content, 1.5);
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0x02, &content);
        assert_eq!(
            message(&cmd),
            hex("00 00 00 0e 0a 02 3f f8 00 00 00 00 00 00")
        );
    }

    #[test]
    fn get_vehicle_speed_request() {
        // 0xa4 get vehicle variable: var 0x40 (speed), object id "veh0" as 4-byte length + ASCII.
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0xa4, &get_content(0x40, "veh0", None));
        assert_eq!(
            message(&cmd),
            hex("00 00 00 0f 0b a4 40 00 00 00 04 76 65 68 30")
        );
    }

    #[test]
    fn set_vehicle_speed_request() {
        // 0xc4 set vehicle variable: var 0x40, "ego", typed double 10.0 = 0x4024000000000000.
        let mut cmd = Vec::new();
        put_command(
            &mut cmd,
            0xc4,
            &set_content(0x40, "ego", &Value::Double(10.0)),
        );
        assert_eq!(
            cmd,
            hex("13 c4 40 00 00 00 03 65 67 6f 0b 40 24 00 00 00 00 00 00")
        );
    }

    #[test]
    fn set_acceleration_compound() {
        // Compound of 2 doubles (acceleration -2.0, duration 0.1), as "set acceleration (0x72)".
        let v = Value::Compound(vec![Value::Double(-2.0), Value::Double(0.1)]);
        let mut out = Vec::new();
        v.encode(&mut out);
        assert_eq!(
            out,
            hex("0f 00 00 00 02 0b c0 00 00 00 00 00 00 00 0b 3f b9 99 99 99 99 99 9a")
        );
        assert_eq!(Value::decode(&mut Reader::new(&out)).unwrap(), v);
    }

    #[test]
    fn extended_command_length() {
        // 300 bytes of content do not fit the 1-byte length: 0, then 4-byte length
        // 300 + 1 (zero byte) + 4 (length) + 1 (id) = 306 = 0x132.
        let content = vec![0xab; 300];
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0xc4, &content);
        assert_eq!(&cmd[..6], &hex("00 00 00 01 32 c4")[..]);
        assert_eq!(cmd.len(), 306);
        let mut r = Reader::new(&cmd);
        let (id, c) = r.command().unwrap();
        assert_eq!(id, 0xc4);
        assert_eq!(c.remaining(), 300);
        assert_eq!(r.remaining(), 0);
        // The largest short command: content 253 bytes, length byte 255.
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0x01, &[0; 253]);
        assert_eq!(cmd[0], 255);
        assert_eq!(cmd.len(), 255);
    }

    #[test]
    fn status_ok_and_error() {
        // Status for command 0xc4: length 7 (1 + 1 + 1 + 4-byte empty string), result 0x00.
        let ok = hex("07 c4 00 00 00 00 00");
        let s = read_status(&mut Reader::new(&ok)).unwrap();
        assert_eq!(s.command, 0xc4);
        assert_eq!(s.code, StatusCode::Ok);
        assert!(s.description.is_empty());
        // Failure 0xff with description "no" (2 bytes): length 9.
        let err = hex("09 a4 ff 00 00 00 02 6e 6f");
        let s = read_status(&mut Reader::new(&err)).unwrap();
        assert_eq!(s.code, StatusCode::Err);
        assert_eq!(s.description, "no");
        assert_eq!(StatusCode::from(0x01), StatusCode::NotImplemented);
    }

    #[test]
    fn version_response() {
        // Status for 0x00, then command 0x00 with int 22 and string "SUMO 1.28.0" (11 bytes):
        // length 1 + 1 + 4 + 4 + 11 = 21 = 0x15.
        let bytes = hex("07 00 00 00 00 00 00 \
             15 00 00 00 00 16 00 00 00 0b 53 55 4d 4f 20 31 2e 32 38 2e 30");
        let mut r = Reader::new(&bytes);
        assert_eq!(read_status(&mut r).unwrap().code, StatusCode::Ok);
        let (id, mut c) = r.command().unwrap();
        assert_eq!(id, 0x00);
        assert_eq!(c.i32().unwrap(), 22);
        assert_eq!(c.string().unwrap(), "SUMO 1.28.0");
    }

    #[test]
    fn get_position_response() {
        // Response 0xb4: var 0x42, id "a", typed 2D position (1.0, -2.5).
        // Length 1 + 1 + 1 + 5 + 1 + 16 = 25 = 0x19.
        let bytes =
            hex("19 b4 42 00 00 00 01 61 01 3f f0 00 00 00 00 00 00 c0 04 00 00 00 00 00 00");
        let (id, mut c) = Reader::new(&bytes).command().unwrap();
        assert_eq!(id, 0xb4);
        assert_eq!(c.u8().unwrap(), 0x42);
        assert_eq!(c.string().unwrap(), "a");
        assert_eq!(
            Value::decode(&mut c).unwrap(),
            Value::Position2D { x: 1.0, y: -2.5 }
        );
    }

    #[test]
    fn string_list_and_compound_round_trip() {
        let v = Value::Compound(vec![
            Value::String("r".into()),
            Value::StringList(vec!["a".into(), "bc".into()]),
            Value::Int(-3),
            Value::Byte(-1),
            Value::Ubyte(200),
            Value::DoubleList(vec![0.5]),
            Value::RoadMap {
                edge: "e".into(),
                pos: 2.0,
                lane: 1,
            },
            Value::Color([1, 2, 3, 4]),
            Value::Polygon(vec![(0.0, 1.0)]),
            Value::Position3D {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        ]);
        let mut out = Vec::new();
        v.encode(&mut out);
        // The string list by hand: tag 0e, count 2, "a", "bc".
        let list = hex("0e 00 00 00 02 00 00 00 01 61 00 00 00 02 62 63");
        assert!(out.windows(list.len()).any(|w| w == list));
        let mut r = Reader::new(&out);
        assert_eq!(Value::decode(&mut r).unwrap(), v);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn subscription_response() {
        // 0xe4 for "v": 2 variables, speed (0x40) ok = 3.0, lane id (0x51) error "x".
        let content = hex("00 00 00 01 76 02 \
             40 00 0b 40 08 00 00 00 00 00 00 \
             51 ff 0c 00 00 00 01 78");
        let mut cmd = Vec::new();
        put_command(&mut cmd, 0xe4, &content);
        let s = read_subscription(&mut Reader::new(&cmd)).unwrap();
        assert_eq!(s.object, "v");
        assert_eq!(s.values[0], (0x40, Ok(Value::Double(3.0))));
        assert_eq!(s.values[1], (0x51, Err("x".to_string())));
    }

    #[test]
    fn truncated_and_corrupt_input_is_an_error() {
        assert!(matches!(
            Reader::new(&hex("00 00 00")).i32(),
            Err(WireError::Truncated { needed: 4, left: 3 })
        ));
        assert!(matches!(
            Value::decode(&mut Reader::new(&hex("0c ff ff ff ff"))),
            Err(WireError::NegativeLength(-1))
        ));
        assert!(matches!(
            Value::decode(&mut Reader::new(&hex("42"))),
            Err(WireError::UnknownType(0x42))
        ));
        assert!(matches!(
            Reader::new(&hex("01 00")).command(),
            Err(WireError::BadCommandLength(1))
        ));
        // A compound claiming 2^31 - 1 members in 5 bytes fails without allocating them.
        assert!(Value::decode(&mut Reader::new(&hex("0f 7f ff ff ff"))).is_err());
    }
}
