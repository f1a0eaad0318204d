//! ROS 2 recordings: the touches of a touch program recorded as a rosbag2 bag (MCAP or
//! sqlite3), read without a ROS installation.
//!
//! The bag is streamed once ([`container`]): joint states (`sensor_msgs/msg/JointState`, merged
//! by joint name: each model joint keeps its own series, so publishers may send subsets) and the
//! touch source's messages ([`sources`]) are decoded as they come ([`cdr`]). Each touch event
//! waits until the joints have been recorded for a while after it, then gets its reading
//! ([`reading`]): the median over the settle window, or an interpolation with its timing bound,
//! refused above the tolerance. The touches then get their planes (from the event's text, a
//! plane topic, or pauses between touches) and become a [`TouchLog`] in the model's joint
//! order, which the `--joints` conventions and the CSV path's assembly turn into the
//! [`LoadedData`] a touch log gives. [`touches_csv`] writes the same touches as a touch log, in
//! rad and m at full precision, so the log reads back to the same data bit for bit.
//!
//! Times: a joint state's `header.stamp`, or the bag's log time where the stamp is zero; an
//! event's stamp where its type has one, else its log time.

pub mod cdr;
pub mod container;
pub mod reading;
pub mod sources;

use std::collections::{HashMap, VecDeque};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use container::{Bag, RawMessage, Storage, TopicInfo};
pub use reading::{Method, Reading};
pub use sources::{Event, ForceComponent, PlaneSource, TouchSource};

use super::conventions::Conventions;
use super::logs::{AngleUnit, LengthUnit, LoadedData, LogUnits, TouchLog, TouchRecord, assemble};
use super::planes::PlanesFile;
use crate::error::{Error, Result};
use crate::model::{JointType, Model};
use reading::{NoReading, Series, Settle};
use sources::{Decode, Detector};

/// The joint-state type a `--joint-states` topic must carry.
pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";

/// How to extract touches from a bag (the CLI's options; SI units, times in s).
#[derive(Clone, Debug)]
pub struct BagOptions {
    /// The joint-state topic.
    pub joint_states: String,
    /// The messages that mark a touch.
    pub touch: TouchSource,
    /// Where the plane of each touch comes from.
    pub plane: PlaneSource,
    /// A joint is still below this speed (rad/s for revolute joints, m/s for prismatic ones).
    pub still_speed: f64,
    /// Largest timing error bound of an interpolated revolute joint (rad): a touch above it
    /// is refused.
    pub max_bound_angle: f64,
    /// Largest timing error bound of an interpolated prismatic joint (m).
    pub max_bound_length: f64,
    /// Longest time (s) between a touch and the nearest joint state on either side.
    pub max_gap: f64,
    /// Largest clock skew (s) between the joint-state stamps and the touch source's clock.
    pub max_skew: f64,
    /// Wrench sources: how far (N) the force must fall back below the threshold to re-arm.
    pub hysteresis: f64,
    /// Wrench sources: shortest time (s) between two contacts.
    pub debounce: f64,
}

impl BagOptions {
    /// The defaults for a joint-state topic and a touch source.
    pub fn new(joint_states: impl Into<String>, touch: TouchSource) -> Self {
        BagOptions {
            joint_states: joint_states.into(),
            touch,
            plane: PlaneSource::Event,
            still_speed: DEFAULT_STILL_SPEED,
            max_bound_angle: DEFAULT_MAX_BOUND_ANGLE,
            max_bound_length: DEFAULT_MAX_BOUND_LENGTH,
            max_gap: DEFAULT_MAX_GAP,
            max_skew: DEFAULT_MAX_SKEW,
            hysteresis: DEFAULT_HYSTERESIS,
            debounce: DEFAULT_DEBOUNCE,
        }
    }
}

/// Default still speed (rad/s, or m/s): 0.6 °/s, far below any approach speed, far above what
/// encoder noise reads as over [`SPEED_SPAN`].
pub const DEFAULT_STILL_SPEED: f64 = 0.01;
/// Default largest interpolation bound of a revolute joint (rad): 0.01°, the order of a good
/// encoder's repeatability, so a refused touch is one whose timing would dominate its error.
pub const DEFAULT_MAX_BOUND_ANGLE: f64 = 0.01 * std::f64::consts::PI / 180.0;
/// Default largest interpolation bound of a prismatic joint (m): 0.01 mm, likewise.
pub const DEFAULT_MAX_BOUND_LENGTH: f64 = 1e-5;
/// Default longest gap (s) to the nearest joint state: 25 samples of a 500 Hz controller, 5 of
/// a 100 Hz one.
pub const DEFAULT_MAX_GAP: f64 = 0.05;
/// Default largest clock skew (s): well above transport latency, well below a touch's dwell.
pub const DEFAULT_MAX_SKEW: f64 = 0.25;
/// Default hysteresis of a wrench threshold (N): above a force sensor's noise.
pub const DEFAULT_HYSTERESIS: f64 = 2.0;
/// Default debounce of a wrench source (s): contact chatter lasts milliseconds, a touch cycle
/// (retract, move, approach) far longer.
pub const DEFAULT_DEBOUNCE: f64 = 0.2;

/// Time over which a joint's speed is measured (ns): 10 samples at 500 Hz.
const SPEED_SPAN: i64 = 20_000_000;
/// How far (ns) from a touch its settle window may reach: a dwell on contact lasts seconds at
/// most; a longer still stretch adds nothing to a median.
const SETTLE_REACH: i64 = 2_000_000_000;
/// The settle window may begin this long (ns) after the contact signal: the signal fires while
/// the robot decelerates.
const SETTLE_LAG: i64 = 100_000_000;
/// Fewest samples per joint for a median (fewer: interpolate instead).
const MIN_SETTLE_SAMPLES: usize = 5;
/// Before this long (ns) of joint states has passed without a model joint, it is missing.
const MISSING_JOINT_AFTER: i64 = 5_000_000_000;

/// Most joint names not in the model that are listed (a note; memory bounded by it).
const MAX_EXTRA_NAMES: usize = 16;

/// One touch read from the bag.
#[derive(Clone, Debug, PartialEq)]
pub struct BagTouch {
    /// 1-based number of its event in the bag.
    pub event: usize,
    /// Touch time (ns since the epoch).
    pub time: i64,
    /// Index of its plane in the planes file.
    pub plane: usize,
    /// The reading (as recorded: before the `--joints` conventions).
    pub reading: Reading,
}

impl BagTouch {
    /// The largest bound over the joints (rad or m).
    pub fn bound(&self) -> f64 {
        self.reading.bound.iter().copied().fold(0.0, f64::max)
    }
}

/// A touch event that gave no touch.
#[derive(Clone, Debug, PartialEq)]
pub struct RefusedTouch {
    /// 1-based number of its event.
    pub event: usize,
    /// Event time (ns since the epoch).
    pub time: i64,
    /// Why.
    pub reason: String,
}

/// What the extraction found: the report shown to the user.
#[derive(Clone, Debug, PartialEq)]
pub struct Extraction {
    /// The bag.
    pub bag: PathBuf,
    /// Its storage.
    pub storage: Storage,
    /// Joint-state topic.
    pub joint_states: String,
    /// The touch source, as spelled.
    pub touch_source: String,
    /// The plane source, as spelled.
    pub plane_source: String,
    /// Joint-state messages read.
    pub joint_messages: usize,
    /// Touch events found.
    pub events: usize,
    /// Touches kept, in time order.
    pub touches: Vec<BagTouch>,
    /// Events refused, with the reason.
    pub refused: Vec<RefusedTouch>,
    /// Remarks (extra joints on the topic, …).
    pub notes: Vec<String>,
}

impl Extraction {
    /// A one-paragraph summary for the terminal.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{}: {}, {} joint states on {}, {} touch events from {} (planes: {}); {} touches kept, {} refused",
            self.bag.display(),
            self.storage.name(),
            self.joint_messages,
            self.joint_states,
            self.events,
            self.touch_source,
            self.plane_source,
            self.touches.len(),
            self.refused.len()
        );
        let settled = self.touches.iter().filter(|t| matches!(t.reading.method, Method::Settled { .. })).count();
        let _ = write!(s, " ({settled} from a settle window, {} interpolated)", self.touches.len() - settled);
        for r in &self.refused {
            let _ = write!(s, "\n  refused: event {} at {}: {}", r.event, seconds(r.time), r.reason);
        }
        for n in &self.notes {
            let _ = write!(s, "\n  note: {n}");
        }
        s
    }
}

/// `ns` since the epoch as seconds, for messages.
pub fn seconds(ns: i64) -> String {
    format!("{}.{:09} s", ns.div_euclid(1_000_000_000), ns.rem_euclid(1_000_000_000))
}

/// An error about a bag: the file, the topic and the time (either may be absent).
pub(crate) fn bag_err(path: &Path, topic: &str, time: Option<i64>, message: impl Into<String>) -> Error {
    let field = match (topic.is_empty(), time) {
        (true, None) => "bag".to_string(),
        (true, Some(t)) => format!("at {}", seconds(t)),
        (false, None) => format!("topic `{topic}`"),
        (false, Some(t)) => format!("topic `{topic}` at {}", seconds(t)),
    };
    Error::Input { path: path.to_path_buf(), line: 0, field, message: message.into() }
}

/// The clock offset of a topic: the least (log time − stamp) over its stamped messages, and when.
#[derive(Default)]
struct Clock {
    offset: Option<(i64, i64)>,
}

impl Clock {
    fn see(&mut self, log_time: i64, stamp: Option<i64>) {
        if let Some(s) = stamp {
            let d = log_time - s;
            if self.offset.is_none_or(|(o, _)| d < o) {
                self.offset = Some((d, log_time));
            }
        }
    }
}

/// Extracts the touches of a bag (see the [module docs](self)).
pub fn extract(bag_path: &Path, model: &Model, planes: &PlanesFile, options: &BagOptions) -> Result<Extraction> {
    let bag = Bag::open(bag_path)?;
    let path = bag.path.clone();
    let js = options.joint_states.as_str();
    let touch_topic = options.touch.topic().to_string();
    let plane_topic = match &options.plane {
        PlaneSource::Topic(t) => Some(t.clone()),
        _ => None,
    };
    let mut topics: Vec<&str> = vec![js, &touch_topic];
    if let Some(t) = &plane_topic {
        topics.push(t);
    }
    let index: HashMap<&str, usize> =
        model.joints().iter().enumerate().map(|(j, joint)| (joint.name.as_str(), j)).collect();
    let n = model.n_joints();
    let settle = Settle {
        speed: options.still_speed,
        span: SPEED_SPAN,
        reach: SETTLE_REACH,
        lag: SETTLE_LAG,
        min_samples: MIN_SETTLE_SAMPLES,
        max_gap: (options.max_gap * 1e9) as i64,
    };
    let horizon = settle.reach + settle.span;

    let mut series: Vec<Series> = vec![VecDeque::new(); n];
    let mut extra: Vec<String> = vec![];
    let mut msg = cdr::JointState::default();
    let mut detector = Detector::new(options.touch.clone(), options.hysteresis, options.debounce);
    let (mut js_clock, mut ev_clock) = (Clock::default(), Clock::default());
    let mut first_js: Option<i64> = None;
    let mut pending: VecDeque<(usize, Event)> = VecDeque::new();
    let mut resolved: Vec<(usize, Event, std::result::Result<Reading, NoReading>)> = vec![];
    let mut plane_now: Option<String> = None;
    let mut joint_messages = 0usize;
    let mut events = 0usize;
    let mut last_event_time: Option<i64> = None;
    let mut seen = [false; 3];

    let resolve = |series: &[Series], pending: &mut VecDeque<(usize, Event)>, resolved: &mut Vec<_>, all: bool| {
        while let Some((_, e)) = pending.front() {
            let newest = series.iter().map(|s| s.back().map_or(i64::MIN, |&(t, _)| t));
            let ready = all
                || newest.clone().all(|t| t >= e.time + horizon)
                || newest.clone().any(|t| t >= e.time + 2 * horizon);
            if !ready {
                break;
            }
            let (k, e) = pending.pop_front().expect("front");
            let r = if series.iter().any(VecDeque::is_empty) {
                Err(NoReading::NoSample(0))
            } else {
                reading::read_at(series, e.time, &settle)
            };
            resolved.push((k, e, r));
        }
    };

    bag.for_each(Some(&topics), |m| {
        let bad = |e: Decode| bag_err(&path, m.topic, Some(m.log_time), format!("{e}"));
        if m.topic == js {
            seen[0] = true;
            if m.type_name != JOINT_STATE_TYPE {
                return Err(bad(Decode::Type(format!("type `{}`: joint states are {JOINT_STATE_TYPE}", m.type_name))));
            }
            msg.decode(m.data).map_err(|e| bad(e.into()))?;
            joint_messages += 1;
            js_clock.see(m.log_time, msg.stamp);
            let t = msg.stamp.unwrap_or(m.log_time);
            for (i, &value) in msg.position.iter().enumerate() {
                let name = msg.name(m.data, i);
                let Some(&j) = index.get(name) else {
                    if !extra.iter().any(|x| x == name) && extra.len() < MAX_EXTRA_NAMES {
                        extra.push(name.to_string());
                    }
                    continue;
                };
                if !value.is_finite() {
                    return Err(bag_err(
                        &path,
                        m.topic,
                        Some(t),
                        format!("joint `{name}`: position {value} is not finite"),
                    ));
                }
                let s = &mut series[j];
                if let Some(&(last, _)) = s.back() {
                    if t < last {
                        return Err(bag_err(
                            &path,
                            m.topic,
                            Some(t),
                            format!("time goes backwards: joint `{name}` was last recorded at {}", seconds(last)),
                        ));
                    }
                    if t == last {
                        continue;
                    }
                }
                s.push_back((t, value));
            }
            let first = *first_js.get_or_insert(t);
            if t - first > MISSING_JOINT_AFTER
                && let Some(j) = series.iter().position(VecDeque::is_empty)
            {
                return Err(missing_joint(&path, js, model, j, &extra));
            }
            resolve(&series, &mut pending, &mut resolved, false);
            let keep_from = pending.front().map_or(t, |(_, e)| e.time.min(t)) - horizon;
            for s in &mut series {
                while s.len() > 2 && s[1].0 < keep_from {
                    s.pop_front();
                }
            }
        }
        if m.topic == touch_topic {
            seen[1] = true;
            let log_time = m.log_time;
            let d = detector.feed(m.type_name, m.data, |stamp| stamp.unwrap_or(log_time)).map_err(bad)?;
            ev_clock.see(m.log_time, d.stamp);
            let t = d.stamp.unwrap_or(m.log_time);
            if let Some(last) = last_event_time.filter(|&last| t < last) {
                return Err(bag_err(
                    &path,
                    m.topic,
                    Some(t),
                    format!("time goes backwards: the previous message was at {}", seconds(last)),
                ));
            }
            last_event_time = Some(t);
            if let Some(text) = d.event {
                events += 1;
                let plane = match options.plane {
                    PlaneSource::Event => text,
                    PlaneSource::Topic(_) => plane_now.clone(),
                    PlaneSource::Gap(_) => None,
                };
                pending.push_back((events, Event { time: t, plane }));
            }
        }
        if plane_topic.as_deref() == Some(m.topic) {
            seen[2] = true;
            if m.type_name != "std_msgs/msg/String" {
                return Err(bad(Decode::Type(format!(
                    "type `{}`: a plane topic carries std_msgs/msg/String",
                    m.type_name
                ))));
            }
            plane_now = Some(cdr::string_msg(m.data).map_err(|e| bad(e.into()))?.to_string());
        }
        Ok(())
    })?;
    for (k, topic) in topics.iter().enumerate() {
        if !seen[k] {
            let known = bag.topics()?;
            let list: Vec<String> = known.iter().map(|t| format!("{} ({})", t.name, t.type_name)).collect();
            return Err(bag_err(
                &path,
                topic,
                None,
                format!("the bag has no messages on this topic; its topics: {}", list.join(", ")),
            ));
        }
    }
    if let Some(j) = series.iter().position(VecDeque::is_empty) {
        return Err(missing_joint(&path, js, model, j, &extra));
    }
    resolve(&series, &mut pending, &mut resolved, true);
    if events == 0 {
        return Err(bag_err(&path, &touch_topic, None, format!("no touch events from `{}`", options.touch)));
    }
    if let (Some((dj, tj)), ev) = (js_clock.offset, ev_clock.offset.map_or(0, |(d, _)| d))
        && ((dj - ev) as f64 * 1e-9).abs() > options.max_skew
    {
        return Err(bag_err(
            &path,
            js,
            Some(tj),
            format!(
                "clock skew of {:.3} s between the joint-state stamps and `{touch_topic}` (tolerance {} s): the robot's clock and the recorder's differ",
                (dj - ev) as f64 * 1e-9,
                options.max_skew
            ),
        ));
    }

    let names = assign_planes(&path, &touch_topic, planes, &options.plane, &resolved)?;
    let mut out = Extraction {
        bag: path.clone(),
        storage: bag.storage,
        joint_states: js.to_string(),
        touch_source: options.touch.to_string(),
        plane_source: options.plane.to_string(),
        joint_messages,
        events,
        touches: vec![],
        refused: vec![],
        notes: vec![],
    };
    if !extra.is_empty() {
        out.notes.push(format!("joint(s) on {js} that the model does not have, ignored: {}", extra.join(", ")));
    }
    for ((k, e, r), plane) in resolved.into_iter().zip(names) {
        match r {
            Err(NoReading::NoSample(j)) => out.refused.push(RefusedTouch {
                event: k,
                time: e.time,
                reason: format!(
                    "no joint state of `{}` within {} s of the touch on {js}",
                    model.joints()[j].name,
                    options.max_gap
                ),
            }),
            Ok(reading) => {
                let over = model.joints().iter().zip(&reading.bound).find(|(joint, b)| {
                    **b > if joint.kind == JointType::Prismatic {
                        options.max_bound_length
                    } else {
                        options.max_bound_angle
                    }
                });
                match (reading.method, over) {
                    (Method::Interpolated { gap }, Some((joint, b))) => out.refused.push(RefusedTouch {
                        event: k,
                        time: e.time,
                        reason: format!(
                            "the robot was moving: joint `{}` moved {} between the samples {:.1} ms apart around the touch, above the tolerance",
                            joint.name,
                            if joint.kind == JointType::Prismatic { format!("{:.4} mm", b * 1e3) } else { format!("{:.4}°", b.to_degrees()) },
                            gap * 1e3
                        ),
                    }),
                    _ => out.touches.push(BagTouch { event: k, time: e.time, plane, reading }),
                }
            }
        }
    }
    if out.touches.is_empty() {
        return Err(bag_err(
            &path,
            &touch_topic,
            None,
            format!("none of the {events} touch events gave a touch:\n{}", out.summary()),
        ));
    }
    Ok(out)
}

fn missing_joint(path: &Path, topic: &str, model: &Model, j: usize, extra: &[String]) -> Error {
    bag_err(
        path,
        topic,
        None,
        format!(
            "no position of model joint `{}` (model `{}`: {}); the topic's other joints: {}",
            model.joints()[j].name,
            model.name(),
            model.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", "),
            if extra.is_empty() { "none".to_string() } else { extra.join(", ") }
        ),
    )
}

/// The plane index of each resolved event.
fn assign_planes<R>(
    path: &Path,
    topic: &str,
    planes: &PlanesFile,
    source: &PlaneSource,
    events: &[(usize, Event, R)],
) -> Result<Vec<usize>> {
    let known = || planes.planes.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ");
    match source {
        PlaneSource::Gap(gap) => {
            let mut plane = 0usize;
            let mut out = Vec::with_capacity(events.len());
            for (i, (_, e, _)) in events.iter().enumerate() {
                if i > 0 && (e.time - events[i - 1].1.time) as f64 * 1e-9 > *gap {
                    plane += 1;
                }
                if plane >= planes.planes.len() {
                    return Err(bag_err(
                        path,
                        topic,
                        Some(e.time),
                        format!(
                            "pause {} of more than {gap} s starts plane {}, but {} defines {} ({})",
                            plane,
                            plane + 1,
                            planes.path.display(),
                            planes.planes.len(),
                            known()
                        ),
                    ));
                }
                out.push(plane);
            }
            Ok(out)
        }
        _ => events
            .iter()
            .map(|(_, e, _)| {
                let name = e.plane.as_deref().ok_or_else(|| {
                    bag_err(
                        path,
                        topic,
                        Some(e.time),
                        match source {
                            PlaneSource::Topic(t) => format!("no message on the plane topic `{t}` before this touch"),
                            _ => "the touch event names no plane (give `--plane topic:TOPIC` or `--plane gap:SECONDS`)"
                                .to_string(),
                        },
                    )
                })?;
                planes.index(name.trim()).ok_or_else(|| {
                    bag_err(
                        path,
                        topic,
                        Some(e.time),
                        format!(
                            "unknown plane `{}`; {} defines: {}",
                            super::echo(name),
                            planes.path.display(),
                            known()
                        ),
                    )
                })
            })
            .collect(),
    }
}

/// The extraction as a touch log (records as recorded, rad and m), named after the bag.
pub fn touch_log(extraction: &Extraction) -> TouchLog {
    TouchLog {
        path: extraction.bag.clone(),
        touches: extraction
            .touches
            .iter()
            .map(|t| TouchRecord {
                plane: t.plane,
                q: t.reading.q.clone(),
                line: t.event,
                pose: Some(t.event.to_string()),
            })
            .collect(),
        notes: vec![],
        units: LogUnits { angle: Some(AngleUnit::Rad), length: Some(LengthUnit::M), line: 0 },
    }
}

/// Reads a bag into the data set a touch log gives: [`extract`], the `conventions`, the planes
/// file's assembly. Returns the extraction report beside it.
pub fn read_bag(
    bag: &Path,
    model: &Model,
    planes: &Path,
    options: &BagOptions,
    conventions: Option<&Conventions>,
) -> Result<(LoadedData, Extraction)> {
    let planes = super::load_planes_file(planes)?;
    let extraction = extract(bag, model, &planes, options)?;
    let mut log = touch_log(&extraction);
    if let Some(c) = conventions {
        c.apply_to_logs(model, std::slice::from_mut(&mut log), &mut []);
    }
    let mut loaded = assemble(model, Some(&planes), &[log], &[])?;
    loaded.notes.extend(extraction.notes.iter().cloned());
    Ok((loaded, extraction))
}

/// The touches as a touch log (CSV, see [`super::logs`]): `plane`, `pose` (the event number),
/// `time` (s since the epoch) and one column per joint, in rad and m, each value printed
/// exactly (shortest round-trip form), so reading it back gives the same numbers bit for bit.
pub fn touches_csv(model: &Model, planes: &PlanesFile, extraction: &Extraction) -> String {
    let mut s = String::from("# units: angle=rad, length=m\n");
    let _ = writeln!(
        s,
        "# extracted from {} (joint states {}, touches {}, planes {})",
        extraction.bag.display(),
        extraction.joint_states,
        extraction.touch_source,
        extraction.plane_source
    );
    let mut w = csv::WriterBuilder::new().from_writer(vec![]);
    let mut header = vec!["plane".to_string(), "pose".into(), "time".into()];
    header.extend(model.joints().iter().map(|j| j.name.clone()));
    w.write_record(&header).expect("writing to memory");
    for t in &extraction.touches {
        let mut row = vec![planes.planes[t.plane].name.clone(), t.event.to_string(), seconds(t.time).replace(" s", "")];
        row.extend(t.reading.q.iter().map(|v| format!("{v:?}")));
        w.write_record(&row).expect("writing to memory");
    }
    s.push_str(&String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 fields"));
    s
}

/// Writes [`touches_csv`] all-or-nothing.
pub fn write_touches_csv(path: &Path, model: &Model, planes: &PlanesFile, extraction: &Extraction) -> Result<()> {
    super::write_atomic(path, touches_csv(model, planes, extraction))
}
