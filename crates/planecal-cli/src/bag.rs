//! `planecal bag`: ROS 2 recordings. `inspect` lists what a bag holds; `extract` writes its
//! touches as a touch log; [`BagArgs`] gives `observe` and `calibrate` the same `--bag`.
//! Everything is read by `planecal_core::io::rosbag`; this file only spells the options.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};
use planecal_core::io::conventions::Conventions;
use planecal_core::io::rosbag::{self, Bag, BagOptions, PlaneSource, TouchSource};
use planecal_core::io::{LoadedData, load_planes_file};
use planecal_core::{Error, Model, Result};

use crate::model_args::ModelArgs;
use crate::output::Outputs;

/// `planecal bag …`.
#[derive(Args, Debug)]
pub struct BagCmd {
    #[command(subcommand)]
    pub command: BagCommand,
}

/// The bag subcommands.
#[derive(Subcommand, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum BagCommand {
    /// Topics, types, message counts, rates, gaps and time range; which topics look like joint
    /// states or contact signals; whether /robot_description is there (and matches --urdf).
    Inspect(InspectArgs),
    /// Write the touches of a bag as a touch log (CSV with `plane`, `pose`, `time` and one
    /// column per joint, in rad and m), readable by every command.
    Extract(ExtractArgs),
}

/// Arguments of `planecal bag inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The bag: a rosbag2 folder (metadata.yaml + files), or one .mcap or .db3 file.
    pub bag: PathBuf,
    /// A URDF to compare with the bag's /robot_description.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
}

/// Arguments of `planecal bag extract`.
#[derive(Args, Debug)]
pub struct ExtractArgs {
    /// The bag: a rosbag2 folder (metadata.yaml + files), or one .mcap or .db3 file.
    pub bag: PathBuf,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Planes file (TOML): the planes the touches name.
    #[arg(long, value_name = "FILE")]
    pub planes: PathBuf,
    #[command(flatten)]
    pub source: SourceArgs,
    /// The touch log to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// How touches are found in a bag (shared by `bag extract`, `observe --bag`, `calibrate --bag`).
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct SourceArgs {
    /// Joint-state topic (sensor_msgs/msg/JointState).
    #[arg(
        long = "joint-states",
        value_name = "TOPIC",
        default_value = "/joint_states",
        help_heading = "ROS 2 recording"
    )]
    pub joint_states: String,
    /// The touch events: `topic:/planecal/touch` (String naming the plane, Empty, or Bool's
    /// rising edge), `io:/io_states:pin=4` (ur_msgs IOStates digital input rising edge), or
    /// `wrench:/ft_sensor/wrench:fz>15` (WrenchStamped force component or `norm`, N).
    #[arg(long, value_name = "SRC", help_heading = "ROS 2 recording")]
    pub touch: Option<String>,
    /// The plane of each touch: `topic:/planecal/plane` (the last String before the touch) or
    /// `gap:SECONDS` (a longer pause starts the next plane of the planes file). Default: the
    /// touch event's text.
    #[arg(long, value_name = "SRC", help_heading = "ROS 2 recording")]
    pub plane: Option<String>,
    /// Largest timing error of an interpolated touch, deg (revolute joints); above it the touch
    /// is refused.
    #[arg(long = "max-timing-error", value_name = "DEG", help_heading = "ROS 2 recording")]
    pub max_timing_error: Option<f64>,
    /// Largest timing error of an interpolated touch, mm (prismatic joints).
    #[arg(long = "max-timing-error-mm", value_name = "MM", help_heading = "ROS 2 recording")]
    pub max_timing_error_mm: Option<f64>,
    /// Longest time between a touch and the nearest joint state, s.
    #[arg(long = "max-gap", value_name = "S", help_heading = "ROS 2 recording")]
    pub max_gap: Option<f64>,
    /// Largest clock skew between joint-state stamps and the touch source, s.
    #[arg(long = "max-skew", value_name = "S", help_heading = "ROS 2 recording")]
    pub max_skew: Option<f64>,
}

impl SourceArgs {
    /// The core's options (SI).
    pub fn options(&self) -> Result<BagOptions> {
        let touch = self.touch.as_deref().ok_or_else(|| {
            Error::Data("a bag needs --touch SRC (e.g. `topic:/planecal/touch`, `io:/io_states:pin=4`, `wrench:/ft_sensor/wrench:fz>15`)".into())
        })?;
        let mut o = BagOptions::new(
            &self.joint_states,
            TouchSource::parse(touch).map_err(|e| Error::Data(format!("--touch {e}")))?,
        );
        if let Some(p) = &self.plane {
            o.plane = PlaneSource::parse(p).map_err(|e| Error::Data(format!("--plane {e}")))?;
        }
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(Error::Data(format!("{name} must be a positive number, not {v}")))
            }
        };
        if let Some(v) = self.max_timing_error {
            o.max_bound_angle = positive("--max-timing-error", v)?.to_radians();
        }
        if let Some(v) = self.max_timing_error_mm {
            o.max_bound_length = positive("--max-timing-error-mm", v)? * 1e-3;
        }
        if let Some(v) = self.max_gap {
            o.max_gap = positive("--max-gap", v)?;
        }
        if let Some(v) = self.max_skew {
            o.max_skew = positive("--max-skew", v)?;
        }
        Ok(o)
    }
}

/// `--bag` on `observe` and `calibrate`.
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct BagArgs {
    /// Read the touches from a ROS 2 recording (rosbag2 folder, .mcap or .db3) instead of a
    /// touch log; needs --planes and --touch.
    #[arg(long, value_name = "BAG", conflicts_with_all = ["touches", "points"], help_heading = "ROS 2 recording")]
    pub bag: Option<PathBuf>,
    #[command(flatten)]
    pub source: SourceArgs,
}

impl BagArgs {
    /// The data set of the bag, with the conventions applied; the extraction's summary goes to
    /// stderr.
    pub fn load(
        &self,
        model: &Model,
        planes: Option<&std::path::Path>,
        conventions: Option<&Conventions>,
    ) -> Result<Option<LoadedData>> {
        let Some(bag) = &self.bag else { return Ok(None) };
        let planes =
            planes.ok_or_else(|| Error::Data("--bag needs --planes FILE (the planes the touches name)".into()))?;
        let (loaded, extraction) = rosbag::read_bag(bag, model, planes, &self.source.options()?, conventions)?;
        eprintln!("{}", extraction.summary());
        Ok(Some(loaded))
    }
}

pub fn run(a: BagCmd) -> Result<ExitCode> {
    match a.command {
        BagCommand::Inspect(a) => inspect(a),
        BagCommand::Extract(a) => extract(a),
    }
}

fn extract(a: ExtractArgs) -> Result<ExitCode> {
    let mut inputs = a.model.inputs();
    inputs.push(("--planes", &a.planes));
    inputs.push(("BAG", &a.bag));
    let mut outputs = Outputs::plan(&inputs, &[("--out", &a.out)])?;
    let (model, _) = a.model.load()?;
    let planes = load_planes_file(&a.planes)?;
    let extraction = rosbag::extract(&a.bag, &model, &planes, &a.source.options()?)?;
    eprintln!("{}", extraction.summary());
    outputs.add(a.out.clone(), rosbag::touches_csv(&model, &planes, &extraction));
    outputs.write()?;
    println!("wrote {} touches to {}", extraction.touches.len(), a.out.display());
    Ok(ExitCode::SUCCESS)
}

/// What `inspect` gathers per topic.
#[derive(Default)]
struct TopicStats {
    type_name: String,
    count: usize,
    first: i64,
    last: i64,
    max_gap: i64,
}

/// Message types whose topics can carry touch events.
const CONTACT_TYPES: [&str; 5] = [
    "std_msgs/msg/String",
    "std_msgs/msg/Empty",
    "std_msgs/msg/Bool",
    "ur_msgs/msg/IOStates",
    "geometry_msgs/msg/WrenchStamped",
];

fn inspect(a: InspectArgs) -> Result<ExitCode> {
    let bag = Bag::open(&a.bag)?;
    let mut topics: BTreeMap<String, TopicStats> = BTreeMap::new();
    let mut description: Option<String> = None;
    bag.for_each(None, |m| {
        let s = topics.entry(m.topic.to_string()).or_insert_with(|| TopicStats {
            type_name: m.type_name.to_string(),
            first: m.log_time,
            last: m.log_time,
            ..Default::default()
        });
        if s.count > 0 {
            s.max_gap = s.max_gap.max(m.log_time - s.last);
        }
        s.count += 1;
        s.first = s.first.min(m.log_time);
        s.last = s.last.max(m.log_time);
        if m.topic == "/robot_description" && description.is_none() {
            description = rosbag::cdr::string_msg(m.data).ok().map(str::to_string);
        }
        Ok(())
    })?;
    println!("{} ({}, {} file(s))", a.bag.display(), bag.storage.name(), bag.files.len());
    if let (Some(first), Some(last)) = (topics.values().map(|s| s.first).min(), topics.values().map(|s| s.last).max()) {
        println!(
            "time range: {} .. {} ({:.3} s)",
            rosbag::seconds(first),
            rosbag::seconds(last),
            (last - first) as f64 * 1e-9
        );
    }
    println!("{:<32} {:<36} {:>9} {:>10} {:>10}", "topic", "type", "messages", "rate (Hz)", "max gap (s)");
    for (name, s) in &topics {
        let span = (s.last - s.first) as f64 * 1e-9;
        let rate = if s.count > 1 && span > 0.0 { format!("{:.1}", (s.count - 1) as f64 / span) } else { "-".into() };
        let role = if s.type_name == rosbag::JOINT_STATE_TYPE {
            "  <- joint states (--joint-states)"
        } else if CONTACT_TYPES.contains(&s.type_name.as_str()) && name != "/robot_description" {
            "  <- possible contact signal (--touch) or plane topic (--plane)"
        } else {
            ""
        };
        println!(
            "{:<32} {:<36} {:>9} {:>10} {:>10.3}{role}",
            name,
            s.type_name,
            s.count,
            rate,
            s.max_gap as f64 * 1e-9
        );
    }
    match (&description, &a.urdf) {
        (None, _) => println!("/robot_description: absent"),
        (Some(d), None) => println!("/robot_description: present ({} bytes)", d.len()),
        (Some(d), Some(urdf)) => {
            let text = std::fs::read_to_string(urdf).map_err(|source| Error::Io { path: urdf.clone(), source })?;
            let same = d.split_whitespace().eq(text.split_whitespace());
            println!(
                "/robot_description: present ({} bytes); {} {}",
                d.len(),
                if same { "matches" } else { "differs from" },
                urdf.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
