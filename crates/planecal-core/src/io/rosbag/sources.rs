//! Where the touches come from: the touch source (an event topic, a digital input's rising
//! edge, a force threshold) and the plane source (the event's text, a plane topic, or pauses
//! between touches), as spelled on the command line, and the detectors that turn their messages
//! into touch events.

use std::fmt;

use super::cdr::{self, CdrError};

/// The messages that mark a touch.
#[derive(Clone, Debug, PartialEq)]
pub enum TouchSource {
    /// `topic:NAME`: every `std_msgs/msg/String` (naming the plane) or `std_msgs/msg/Empty`
    /// message is a touch, and every rising edge of a `std_msgs/msg/Bool`.
    Topic(String),
    /// `io:NAME:pin=N`: the rising edge of digital input `N` of `ur_msgs/msg/IOStates`.
    Io {
        /// Topic.
        topic: String,
        /// Digital input pin.
        pin: u8,
    },
    /// `wrench:NAME:C>F`: `geometry_msgs/msg/WrenchStamped` whose force component `C` (`fx`,
    /// `fy`, `fz`, or `norm` of the force) exceeds `F` newtons (or, with `<`, falls below it).
    Wrench {
        /// Topic.
        topic: String,
        /// The signal compared.
        component: ForceComponent,
        /// Threshold (N): `above` it (or below it) is contact.
        threshold: f64,
        /// Whether contact is the signal exceeding the threshold (`>`) rather than below (`<`).
        above: bool,
    },
}

/// The force signal a wrench source compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceComponent {
    /// A force component, 0 = x, 1 = y, 2 = z.
    Axis(usize),
    /// The norm of the force.
    Norm,
}

/// Where the plane of each touch comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum PlaneSource {
    /// The text of the touch event (`std_msgs/msg/String`).
    Event,
    /// `topic:NAME`: the last `std_msgs/msg/String` on that topic at or before the touch.
    Topic(String),
    /// `gap:SECONDS`: a pause longer than this between touches starts the next plane, in the
    /// planes file's order.
    Gap(f64),
}

impl TouchSource {
    /// Parses `topic:/t`, `io:/t:pin=4` or `wrench:/t:fz>15`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let help = "a touch source is `topic:/planecal/touch`, `io:/io_states:pin=4` or `wrench:/ft_sensor/wrench:fz>15` (fx, fy, fz or norm, in N)";
        let (kind, rest) = s.split_once(':').ok_or_else(|| format!("`{s}`: {help}"))?;
        match kind {
            "topic" if !rest.is_empty() => Ok(TouchSource::Topic(rest.into())),
            "io" => {
                let (topic, pin) = rest.rsplit_once(':').ok_or_else(|| format!("`{s}`: no `:pin=N`; {help}"))?;
                let pin = pin
                    .strip_prefix("pin=")
                    .and_then(|p| p.parse::<u8>().ok())
                    .ok_or_else(|| format!("`{s}`: `{pin}` is not `pin=N` with N a digital input number"))?;
                Ok(TouchSource::Io { topic: topic.into(), pin })
            }
            "wrench" => {
                let (topic, cond) = rest.rsplit_once(':').ok_or_else(|| format!("`{s}`: no `:fz>N`; {help}"))?;
                let (name, value, above) = if let Some((n, v)) = cond.split_once('>') {
                    (n, v, true)
                } else if let Some((n, v)) = cond.split_once('<') {
                    (n, v, false)
                } else {
                    return Err(format!("`{s}`: `{cond}` is not `COMPONENT>NEWTONS`; {help}"));
                };
                let component = match name.trim() {
                    "fx" => ForceComponent::Axis(0),
                    "fy" => ForceComponent::Axis(1),
                    "fz" => ForceComponent::Axis(2),
                    "norm" => ForceComponent::Norm,
                    other => return Err(format!("`{s}`: unknown force component `{other}` (fx, fy, fz or norm)")),
                };
                let threshold = value
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("`{s}`: `{value}` is not a force in N"))?;
                if component == ForceComponent::Norm && (threshold <= 0.0 || !above) {
                    return Err(format!("`{s}`: the norm is compared as `norm>N` with N > 0"));
                }
                Ok(TouchSource::Wrench { topic: topic.into(), component, threshold, above })
            }
            _ => Err(format!("`{s}`: {help}")),
        }
    }

    /// The topic it reads.
    pub fn topic(&self) -> &str {
        match self {
            TouchSource::Topic(t) | TouchSource::Io { topic: t, .. } | TouchSource::Wrench { topic: t, .. } => t,
        }
    }
}

impl fmt::Display for TouchSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TouchSource::Topic(t) => write!(f, "topic:{t}"),
            TouchSource::Io { topic, pin } => write!(f, "io:{topic}:pin={pin}"),
            TouchSource::Wrench { topic, component, threshold, above } => {
                let c = match component {
                    ForceComponent::Axis(k) => ["fx", "fy", "fz"][*k],
                    ForceComponent::Norm => "norm",
                };
                write!(f, "wrench:{topic}:{c}{}{threshold}", if *above { '>' } else { '<' })
            }
        }
    }
}

impl PlaneSource {
    /// Parses `topic:/t` or `gap:SECONDS`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let help = "a plane source is `topic:/planecal/plane` or `gap:SECONDS`";
        match s.split_once(':') {
            Some(("topic", t)) if !t.is_empty() => Ok(PlaneSource::Topic(t.into())),
            Some(("gap", v)) => v
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|g| g.is_finite() && *g > 0.0)
                .map(PlaneSource::Gap)
                .ok_or_else(|| format!("`{s}`: `{v}` is not a pause in seconds (> 0)")),
            _ => Err(format!("`{s}`: {help}")),
        }
    }
}

impl fmt::Display for PlaneSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlaneSource::Event => write!(f, "the event's text"),
            PlaneSource::Topic(t) => write!(f, "topic:{t}"),
            PlaneSource::Gap(g) => write!(f, "gap:{g}"),
        }
    }
}

/// A touch event: its time (ns since the epoch) and the plane its message named, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Time of contact (ns).
    pub time: i64,
    /// The plane the event message named.
    pub plane: Option<String>,
}

/// The state a touch source keeps between messages (the last level, for edges; the arming,
/// for thresholds).
pub struct Detector {
    source: TouchSource,
    /// Wrench: the hysteresis band (N) the signal must fall back through to re-arm.
    hysteresis: f64,
    /// Wrench: shortest time (ns) between two contacts.
    debounce: i64,
    level: bool,
    last_event: Option<i64>,
}

/// A decoded touch-source message: its own stamp (if it has one) and whether it marks a touch.
pub struct Detection {
    /// The message's `header.stamp`, when it has a non-zero one.
    pub stamp: Option<i64>,
    /// Whether this message starts a touch, and the plane it named.
    pub event: Option<Option<String>>,
}

impl Detector {
    /// A detector for `source`; `hysteresis` (N) and `debounce` (s) apply to wrench sources.
    pub fn new(source: TouchSource, hysteresis: f64, debounce: f64) -> Self {
        Detector { source, hysteresis, debounce: (debounce * 1e9) as i64, level: false, last_event: None }
    }

    /// Feeds one message of the source's topic, of type `type_name`, at time `time` (ns: its
    /// stamp, else its log time, as the caller decides after [`Detection::stamp`]).
    pub fn feed(
        &mut self,
        type_name: &str,
        data: &[u8],
        time: impl Fn(Option<i64>) -> i64,
    ) -> Result<Detection, Decode> {
        match &self.source {
            TouchSource::Topic(_) => match type_name {
                "std_msgs/msg/String" => {
                    let s = cdr::string_msg(data)?;
                    Ok(Detection { stamp: None, event: Some(Some(s.to_string())) })
                }
                "std_msgs/msg/Empty" => {
                    cdr::empty_msg(data)?;
                    Ok(Detection { stamp: None, event: Some(None) })
                }
                "std_msgs/msg/Bool" => {
                    let b = cdr::bool_msg(data)?;
                    let rising = b && !self.level;
                    self.level = b;
                    Ok(Detection { stamp: None, event: rising.then_some(None) })
                }
                other => Err(Decode::Type(format!(
                    "type `{other}`: an event topic carries std_msgs/msg/String, Empty or Bool"
                ))),
            },
            TouchSource::Io { pin, .. } => {
                if type_name != "ur_msgs/msg/IOStates" {
                    return Err(Decode::Type(format!("type `{type_name}`: an io source reads ur_msgs/msg/IOStates")));
                }
                let pin = *pin;
                let Some(state) = cdr::io_states_input(data, pin)? else {
                    return Err(Decode::Type(format!("the message lists no digital input {pin}")));
                };
                let rising = state && !self.level;
                self.level = state;
                Ok(Detection { stamp: None, event: rising.then_some(None) })
            }
            TouchSource::Wrench { component, threshold, above, .. } => {
                if type_name != "geometry_msgs/msg/WrenchStamped" {
                    return Err(Decode::Type(format!(
                        "type `{type_name}`: a wrench source reads geometry_msgs/msg/WrenchStamped"
                    )));
                }
                let (stamp, w) = cdr::wrench_stamped(data)?;
                let value = match component {
                    ForceComponent::Axis(k) => w[*k],
                    ForceComponent::Norm => (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt(),
                };
                // Signed so that contact is always "above": `fz<-15` is `-fz > 15`.
                let (v, thr) = if *above { (value, *threshold) } else { (-value, -*threshold) };
                let t = time(stamp);
                let mut event = None;
                if !self.level && v > thr && self.last_event.is_none_or(|last| t - last >= self.debounce) {
                    self.level = true;
                    self.last_event = Some(t);
                    event = Some(None);
                } else if self.level && v < thr - self.hysteresis {
                    self.level = false;
                }
                Ok(Detection { stamp, event })
            }
        }
    }
}

/// Why a message could not be read.
#[derive(Debug)]
pub enum Decode {
    /// Its bytes are not a message of its declared type.
    Bytes(CdrError),
    /// Its type (or content) is not what the source reads.
    Type(String),
}

impl From<CdrError> for Decode {
    fn from(e: CdrError) -> Self {
        Decode::Bytes(e)
    }
}

impl fmt::Display for Decode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Decode::Bytes(e) => write!(f, "the bytes do not match the declared type: {} (byte {})", e.what, e.offset),
            Decode::Type(s) => f.write_str(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse_and_print_back() {
        for s in
            ["topic:/planecal/touch", "io:/io_states:pin=4", "wrench:/ft_sensor/wrench:fz>15", "wrench:/ft:norm>20"]
        {
            assert_eq!(TouchSource::parse(s).unwrap().to_string(), s);
        }
        assert_eq!(
            TouchSource::parse("wrench:/ft:fz<-15").unwrap(),
            TouchSource::Wrench {
                topic: "/ft".into(),
                component: ForceComponent::Axis(2),
                threshold: -15.0,
                above: false
            }
        );
        for bad in
            ["", "topic:", "io:/x", "io:/x:pin=a", "wrench:/x:tz>3", "wrench:/x:fz=3", "wrench:/x:norm<3", "bus:/x"]
        {
            assert!(TouchSource::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(PlaneSource::parse("gap:2.5").unwrap(), PlaneSource::Gap(2.5));
        assert_eq!(PlaneSource::parse("topic:/p").unwrap(), PlaneSource::Topic("/p".into()));
        for bad in ["gap:0", "gap:x", "gap:-1", "plane:/p"] {
            assert!(PlaneSource::parse(bad).is_err(), "{bad}");
        }
    }
}
