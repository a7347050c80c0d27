//! One TraCI connection over TCP: request/reply with read and write timeouts, status checks
//! and the generic get, set, step, subscribe, load and close commands.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use crate::error::{Error, Result, WireError};
use crate::wire::{
    self, INVALID_DOUBLE, Reader, StatusCode, SubscriptionResult, Value, put_command, put_f64,
    put_string,
};

/// Command identifiers of the control commands.
pub(crate) mod cmd {
    pub const GET_VERSION: u8 = 0x00;
    pub const LOAD: u8 = 0x01;
    pub const SIM_STEP: u8 = 0x02;
    pub const CLOSE: u8 = 0x7F;
}

/// Name of a get/set/subscribe command's domain, for error messages.
fn domain_name(command: u8) -> &'static str {
    match command & 0x0f {
        0x03 => "lane",
        0x04 => "vehicle",
        0x05 => "vehicle type",
        0x06 => "route",
        0x0a => "edge",
        0x0b => "simulation",
        _ => "object",
    }
}

fn verb(command: u8) -> &'static str {
    match command & 0xf0 {
        0xa0 => "get",
        0xc0 => "set",
        0xd0 => "subscribe",
        _ => "command",
    }
}

/// The name of variable `var` in the domain of `command`, for the variables this client
/// uses (the codes of `api::var`, which this module sits below), so that a failure reads
/// "set vehicle variable 0x40 (speed)" rather than a bare number.
fn variable_name(command: u8, var: u8) -> Option<&'static str> {
    let domain = command & 0x0f;
    let set = command & 0xf0 == 0xc0;
    Some(match (domain, var) {
        // Simulation.
        (0x0b, 0x23) => "collisions",
        (0x0b, 0x66) => "time",
        (0x0b, 0x74) => "departed ids",
        (0x0b, 0x7a) => "arrived ids",
        (0x0b, 0x7b) => "step length",
        (0x0b, 0x7d) => "min expected vehicles",
        (0x0b, 0x80) => "colliding number",
        (0x0b, 0x81) => "colliding ids",
        (0x0b, _) => return None,
        // Vehicle-only state changes.
        (0x04, 0x13) if set => "change lane",
        (0x04, 0x14) if set => "slow down",
        (0x04, 0x5c) if set => "move to",
        (0x04, 0xb4) if set => "move to xy",
        (0x04, 0x81) if set => "remove",
        (0x04, 0x85) if set => "add",
        (0x06, 0x80) if set => "add route",
        // Vehicles, vehicle types and lanes share these codes.
        (_, 0x00) => "id list",
        (_, 0x01) => "id count",
        (_, 0x40) => "speed",
        (_, 0x41) => "max speed",
        (_, 0x42) => "position",
        (_, 0x43) => "angle",
        (_, 0x44) => "length",
        (_, 0x46) => "accel",
        (_, 0x47) => "decel",
        (_, 0x48) => "tau",
        (_, 0x4c) => "min gap",
        (_, 0x4d) => "width",
        (_, 0x4e) => "shape",
        (_, 0x4f) => "type",
        (_, 0x50) => "road id",
        (_, 0x51) => "lane id",
        (_, 0x52) => "lane index",
        (_, 0x53) => "route id",
        (_, 0x56) => "lane position",
        (_, 0x5d) => "imperfection (sigma)",
        (_, 0x5e) => "speed factor",
        (_, 0x68) => "leader",
        (_, 0x72) => "acceleration",
        (_, 0x7b) => "emergency decel",
        (_, 0x7c) => "apparent decel",
        (_, 0x7e) => "parameter",
        (_, 0xb3) => "speed mode",
        (_, 0xb6) => "lane change mode",
        (_, 0xb8) => "lateral lane position",
        _ => return None,
    })
}

fn describe(command: u8, var: u8, object: &str) -> String {
    let name = variable_name(command, var).map_or(String::new(), |n| format!(" ({n})"));
    format!(
        "{} {} variable {var:#04x}{name} of {object:?}",
        verb(command),
        domain_name(command)
    )
}

/// A TraCI connection. Every request waits at most the I/O timeout for its reply.
#[derive(Debug)]
pub(crate) struct Connection {
    stream: TcpStream,
    timeout: Duration,
    /// Scratch space for a command's content, then for the framed message.
    content: Vec<u8>,
    out: Vec<u8>,
    reply: Vec<u8>,
}

impl Connection {
    /// Wraps a connected stream: no Nagle delay (every request waits for its reply, so
    /// batching small writes would only add latency), read and write timeouts.
    pub fn new(stream: TcpStream, timeout: Duration) -> io::Result<Self> {
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(timeout))?;
        stream.set_write_timeout(Some(timeout))?;
        Ok(Self {
            stream,
            timeout,
            content: Vec::with_capacity(256),
            out: Vec::with_capacity(256),
            reply: Vec::with_capacity(4096),
        })
    }

    /// The I/O timeout of every request.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    fn io_error(&self, e: io::Error, what: &dyn Fn() -> String) -> Error {
        match e.kind() {
            io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => Error::Timeout {
                what: what(),
                timeout: self.timeout,
            },
            _ => Error::Connection {
                what: what(),
                source: e,
            },
        }
    }

    /// Sends `self.content` as command `id`, reads the whole reply and checks its status.
    /// Returns the offset in `self.reply` just after the status response.
    fn exchange(&mut self, id: u8, what: &dyn Fn() -> String) -> Result<usize> {
        self.out.clear();
        self.out.extend_from_slice(&[0; 4]);
        put_command(&mut self.out, id, &self.content);
        let total = i32::try_from(self.out.len()).map_err(|_| Error::Invalid {
            what: "request",
            reason: format!("{} bytes do not fit a TraCI message", self.out.len()),
        })?;
        self.out[..4].copy_from_slice(&total.to_be_bytes());
        if let Err(e) = self.stream.write_all(&self.out) {
            return Err(self.io_error(e, what));
        }
        let mut header = [0u8; 4];
        if let Err(e) = self.stream.read_exact(&mut header) {
            return Err(self.io_error(e, what));
        }
        let len = u32::from_be_bytes(header) as usize;
        if len < 4 {
            return Err(Error::Protocol {
                what: what(),
                detail: format!("message length {len} is shorter than its header"),
            });
        }
        self.reply.resize(len - 4, 0);
        let mut reply = std::mem::take(&mut self.reply);
        let read = self.stream.read_exact(&mut reply);
        self.reply = reply;
        if let Err(e) = read {
            return Err(self.io_error(e, what));
        }
        let mut r = Reader::new(&self.reply);
        let status = wire::read_status(&mut r).map_err(|source| Error::Wire {
            what: what(),
            source,
        })?;
        if status.command != id {
            return Err(Error::Protocol {
                what: what(),
                detail: format!("status for command {:#04x}", status.command),
            });
        }
        match status.code {
            StatusCode::Ok => {}
            StatusCode::Err => {
                return Err(Error::Refused {
                    what: what(),
                    message: status.description,
                });
            }
            StatusCode::NotImplemented => {
                return Err(Error::NotImplemented {
                    what: what(),
                    message: status.description,
                });
            }
            StatusCode::Other(b) => {
                return Err(Error::Protocol {
                    what: what(),
                    detail: format!("status code {b:#04x}: {}", status.description),
                });
            }
        }
        Ok(self.reply.len() - r.remaining())
    }

    /// `getVersion`: the TraCI API version and SUMO's identifier string.
    pub fn version(&mut self) -> Result<(i32, String)> {
        let what = || "getVersion".to_string();
        self.content.clear();
        let at = self.exchange(cmd::GET_VERSION, &what)?;
        let mut r = Reader::new(&self.reply[at..]);
        let parsed = (|| {
            let (id, mut c) = r.command()?;
            if id != cmd::GET_VERSION {
                return Err(WireError::UnexpectedCommand {
                    expected: cmd::GET_VERSION,
                    found: id,
                });
            }
            Ok((c.i32()?, c.string()?))
        })();
        parsed.map_err(|source| Error::Wire {
            what: what(),
            source,
        })
    }

    /// Value retrieval: command `get` (0xa0..0xaf), variable `var` of `object`, with the
    /// optional typed parameter some variables take.
    pub fn get(&mut self, get: u8, var: u8, object: &str, param: Option<&Value>) -> Result<Value> {
        self.get_with(get, var, object, param, Value::decode)
    }

    /// Value retrieval with a parser of its own for the typed value, for the variables whose
    /// layout the generic [`Value::decode`] cannot read.
    pub fn get_with<T>(
        &mut self,
        get: u8,
        var: u8,
        object: &str,
        param: Option<&Value>,
        parse: impl FnOnce(&mut Reader<'_>) -> std::result::Result<T, WireError>,
    ) -> Result<T> {
        let what = || describe(get, var, object);
        self.content.clear();
        self.content.push(var);
        put_string(&mut self.content, object);
        if let Some(p) = param {
            p.encode(&mut self.content);
        }
        let at = self.exchange(get, &what)?;
        let mut r = Reader::new(&self.reply[at..]);
        let parsed = (|| {
            let (id, mut c) = r.command()?;
            if id != get + 0x10 {
                return Err(WireError::UnexpectedCommand {
                    expected: get + 0x10,
                    found: id,
                });
            }
            let v = c.u8()?;
            let o = c.string()?;
            Ok((v, o, parse(&mut c)?))
        })();
        let (v, o, value) = parsed.map_err(|source| Error::Wire {
            what: what(),
            source,
        })?;
        if v != var || o != object {
            return Err(Error::Protocol {
                what: what(),
                detail: format!("answer for variable {v:#04x} of {o:?}"),
            });
        }
        Ok(value)
    }

    /// State change: command `set` (0xc0..0xcf), variable `var` of `object` to `value`.
    pub fn set(&mut self, set: u8, var: u8, object: &str, value: &Value) -> Result<()> {
        let what = || describe(set, var, object);
        self.content.clear();
        self.content.push(var);
        put_string(&mut self.content, object);
        value.encode(&mut self.content);
        self.exchange(set, &what).map(|_| ())
    }

    /// Variable subscription (command 0xd0..0xdf) of `vars` of `object` for the whole run;
    /// returns the values SUMO sends with its acknowledgement.
    pub fn subscribe(&mut self, sub: u8, object: &str, vars: &[u8]) -> Result<SubscriptionResult> {
        let what = || format!("subscribe {} {object:?}", domain_name(sub));
        let n = u8::try_from(vars.len()).map_err(|_| Error::Invalid {
            what: "subscription",
            reason: format!("{} variables, at most 255", vars.len()),
        })?;
        self.content.clear();
        // Begin and end time: SUMO's "invalid double" for both means no limit.
        put_f64(&mut self.content, INVALID_DOUBLE);
        put_f64(&mut self.content, INVALID_DOUBLE);
        put_string(&mut self.content, object);
        self.content.push(n);
        self.content.extend_from_slice(vars);
        let at = self.exchange(sub, &what)?;
        let mut r = Reader::new(&self.reply[at..]);
        let s = wire::read_subscription(&mut r).map_err(|source| Error::Wire {
            what: what(),
            source,
        })?;
        if s.response != sub + 0x10 || s.object != object {
            return Err(Error::Protocol {
                what: what(),
                detail: format!("answer {:#04x} for {:?}", s.response, s.object),
            });
        }
        Ok(s)
    }

    /// `simulationStep` to `target` s (0: exactly one step); returns the subscription results.
    pub fn step(&mut self, target: f64) -> Result<Vec<SubscriptionResult>> {
        let what = || format!("simulationStep({target})");
        self.content.clear();
        put_f64(&mut self.content, target);
        let at = self.exchange(cmd::SIM_STEP, &what)?;
        let mut r = Reader::new(&self.reply[at..]);
        let parsed = (|| {
            let n = r.count()?;
            let mut out = Vec::with_capacity(n.min(r.remaining() / 8));
            for _ in 0..n {
                out.push(wire::read_subscription(&mut r)?);
            }
            Ok(out)
        })();
        parsed.map_err(|source| Error::Wire {
            what: what(),
            source,
        })
    }

    /// `load`: SUMO restarts the simulation with these command-line options.
    pub fn load(&mut self, args: &[String]) -> Result<()> {
        let what = || "load".to_string();
        self.content.clear();
        Value::StringList(args.to_vec()).encode(&mut self.content);
        self.exchange(cmd::LOAD, &what).map(|_| ())
    }

    /// `close`: SUMO ends the simulation and exits.
    pub fn close(&mut self) -> Result<()> {
        let what = || "close".to_string();
        self.content.clear();
        self.exchange(cmd::CLOSE, &what).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::describe;

    #[test]
    fn a_request_names_its_variable_in_its_domain() {
        assert_eq!(
            describe(0xc4, 0x40, "ego"),
            "set vehicle variable 0x40 (speed) of \"ego\""
        );
        // The same code means different things in different domains.
        assert_eq!(
            describe(0xab, 0x7b, ""),
            "get simulation variable 0x7b (step length) of \"\""
        );
        assert_eq!(
            describe(0xa4, 0x7b, "t"),
            "get vehicle variable 0x7b (emergency decel) of \"t\""
        );
        assert_eq!(
            describe(0xc4, 0x85, "t"),
            "set vehicle variable 0x85 (add) of \"t\""
        );
        assert_eq!(
            describe(0xa4, 0x85, "t"),
            "get vehicle variable 0x85 of \"t\""
        );
    }
}
