//! The bag container: a rosbag2 folder (`metadata.yaml` beside its storage files) or a single
//! storage file, MCAP (`.mcap`, read with the `mcap` crate, chunk by chunk) or sqlite3 (`.db3`,
//! read with `rusqlite`, row by row). Either way the messages reach the caller one at a time in
//! recording order, so memory is bounded by a chunk, not by the bag.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::bag_err;
use crate::error::{Error, Result};

/// How the messages of a storage file are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    /// MCAP, the ROS 2 default.
    Mcap,
    /// sqlite3 (`.db3`), the former default.
    Sqlite3,
}

impl Storage {
    /// The name rosbag2 gives it in `metadata.yaml`.
    pub fn name(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite3 => "sqlite3",
        }
    }
}

/// One message as stored: its topic and type, the time the recorder logged it (ns since the
/// epoch) and its serialized bytes (CDR).
pub struct RawMessage<'a> {
    /// Topic name, e.g. `/joint_states`.
    pub topic: &'a str,
    /// Message type, e.g. `sensor_msgs/msg/JointState`.
    pub type_name: &'a str,
    /// Recorder's receive time (ns since the epoch).
    pub log_time: i64,
    /// The serialized message.
    pub data: &'a [u8],
}

/// A topic of the bag and its type.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// Message type.
    pub type_name: String,
}

/// An opened bag: its storage files in order.
#[derive(Clone, Debug)]
pub struct Bag {
    /// What the user named (folder or file).
    pub path: PathBuf,
    /// The storage of its files.
    pub storage: Storage,
    /// Its storage files, in recording order.
    pub files: Vec<PathBuf>,
}

/// The keys of `metadata.yaml` this reader needs.
#[derive(Deserialize)]
struct Metadata {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Deserialize)]
struct BagInfo {
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
}

impl Bag {
    /// Opens a rosbag2 folder or a single `.mcap` / `.db3` file.
    pub fn open(path: &Path) -> Result<Bag> {
        if path.is_dir() {
            return Self::open_folder(path);
        }
        let storage = storage_of_file(path)?;
        Ok(Bag { path: path.to_path_buf(), storage, files: vec![path.to_path_buf()] })
    }

    fn open_folder(dir: &Path) -> Result<Bag> {
        let meta_path = dir.join("metadata.yaml");
        let text = super::super::read_text(&meta_path)?;
        let meta: Metadata = serde_yaml_ng::from_str(&text).map_err(|e| {
            let line = e.location().map_or(0, |l| l.line());
            super::super::input_err(&meta_path, line, "rosbag2_bagfile_information", e.to_string())
        })?;
        let info = meta.rosbag2_bagfile_information;
        let storage = match info.storage_identifier.as_str() {
            "mcap" => Storage::Mcap,
            "sqlite3" => Storage::Sqlite3,
            other => {
                return Err(super::super::input_err(
                    &meta_path,
                    0,
                    "storage_identifier",
                    format!("unknown storage `{}`: planecal reads `mcap` and `sqlite3`", super::super::echo(other)),
                ));
            }
        };
        if !info.compression_format.is_empty() || !info.compression_mode.is_empty() {
            // rosbag2's file or message compression wraps the storage itself (`.mcap.zstd`);
            // MCAP's own chunk compression, which `ros2 bag record` uses by default, needs none.
            if !(info.compression_format.is_empty() && info.compression_mode.eq_ignore_ascii_case("none")) {
                return Err(super::super::input_err(
                    &meta_path,
                    0,
                    "compression_format",
                    format!(
                        "rosbag2 compression `{}` (mode `{}`) is not read; decompress the bag first (`ros2 bag convert`), or record MCAP with chunk compression",
                        super::super::echo(&info.compression_format),
                        super::super::echo(&info.compression_mode)
                    ),
                ));
            }
        }
        if info.relative_file_paths.is_empty() {
            return Err(super::super::input_err(
                &meta_path,
                0,
                "relative_file_paths",
                "the bag lists no storage files",
            ));
        }
        let files = info.relative_file_paths.iter().map(|f| dir.join(f)).collect();
        Ok(Bag { path: dir.to_path_buf(), storage, files })
    }

    /// The topics of the bag and their types, in name order.
    pub fn topics(&self) -> Result<Vec<TopicInfo>> {
        let mut topics = BTreeMap::new();
        self.for_each(None, |m| {
            topics.entry(m.topic.to_string()).or_insert_with(|| m.type_name.to_string());
            Ok(())
        })?;
        Ok(topics.into_iter().map(|(name, type_name)| TopicInfo { name, type_name }).collect())
    }

    /// Calls `f` with every message (of the `topics` named, or all), in recording order.
    pub fn for_each(&self, topics: Option<&[&str]>, mut f: impl FnMut(&RawMessage) -> Result<()>) -> Result<()> {
        for file in &self.files {
            match self.storage {
                Storage::Mcap => read_mcap(file, topics, &mut f)?,
                Storage::Sqlite3 => read_sqlite(file, topics, &mut f)?,
            }
        }
        Ok(())
    }
}

/// The storage of a single file, from its first bytes (the extension only names it in errors).
fn storage_of_file(path: &Path) -> Result<Storage> {
    use std::io::Read;
    let mut head = [0u8; 16];
    let mut file = File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let n = file.read(&mut head).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    if head[..n].starts_with(mcap::MAGIC) {
        Ok(Storage::Mcap)
    } else if head[..n].starts_with(b"SQLite format 3\0") {
        Ok(Storage::Sqlite3)
    } else {
        Err(bag_err(
            path,
            "",
            None,
            "neither an MCAP nor a sqlite3 file (a rosbag2 bag is a folder with metadata.yaml, or one .mcap or .db3 file)",
        ))
    }
}

fn wanted(topics: Option<&[&str]>, topic: &str) -> bool {
    topics.is_none_or(|t| t.contains(&topic))
}

/// Read buffer for MCAP files: a few reads per chunk.
const MCAP_BUFFER: usize = 1 << 20;

fn read_mcap(path: &Path, topics: Option<&[&str]>, f: &mut impl FnMut(&RawMessage) -> Result<()>) -> Result<()> {
    let file = File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let mut last_time = None;
    for message in mcap::io::MessageReader::new(BufReader::with_capacity(MCAP_BUFFER, file)) {
        let message = message.map_err(|e| {
            bag_err(path, "", last_time, format!("the MCAP file is truncated or corrupt after this time: {e}"))
        })?;
        let channel = &message.channel;
        if !wanted(topics, &channel.topic) {
            continue;
        }
        let log_time = i64::try_from(message.log_time).unwrap_or(i64::MAX);
        last_time = Some(log_time);
        if channel.message_encoding != "cdr" {
            return Err(bag_err(
                path,
                &channel.topic,
                Some(log_time),
                format!("message encoding `{}`; planecal reads ROS 2 CDR messages", channel.message_encoding),
            ));
        }
        let type_name = channel.schema.as_ref().map_or("", |s| s.name.as_str());
        f(&RawMessage { topic: &channel.topic, type_name, log_time, data: &message.data })?;
    }
    Ok(())
}

fn read_sqlite(path: &Path, topics: Option<&[&str]>, f: &mut impl FnMut(&RawMessage) -> Result<()>) -> Result<()> {
    use rusqlite::{Connection, OpenFlags};
    let sql = |e: rusqlite::Error| bag_err(path, "", None, format!("the sqlite3 storage cannot be read: {e}"));
    // Read-only: the user's recording is never written to.
    let db = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
        .map_err(sql)?;
    let mut names = BTreeMap::new();
    {
        let mut stmt = db.prepare("SELECT id, name, type, serialization_format FROM topics").map_err(sql)?;
        let mut rows = stmt.query([]).map_err(sql)?;
        while let Some(row) = rows.next().map_err(sql)? {
            let id: i64 = row.get(0).map_err(sql)?;
            let name: String = row.get(1).map_err(sql)?;
            let type_name: String = row.get(2).map_err(sql)?;
            let format: String = row.get(3).map_err(sql)?;
            if wanted(topics, &name) && format != "cdr" {
                return Err(bag_err(
                    path,
                    &name,
                    None,
                    format!("serialization format `{format}`; planecal reads ROS 2 CDR messages"),
                ));
            }
            names.insert(id, (name, type_name));
        }
    }
    let mut stmt = db.prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY id").map_err(sql)?;
    let mut rows = stmt.query([]).map_err(sql)?;
    while let Some(row) = rows.next().map_err(sql)? {
        let id: i64 = row.get(0).map_err(sql)?;
        let log_time: i64 = row.get(1).map_err(sql)?;
        let Some((topic, type_name)) = names.get(&id) else {
            return Err(bag_err(
                path,
                "",
                Some(log_time),
                format!("a message of topic id {id}, which the bag does not list"),
            ));
        };
        if !wanted(topics, topic) {
            continue;
        }
        let data = row.get_ref(2).map_err(sql)?.as_blob().map_err(|e| sql(e.into()))?;
        f(&RawMessage { topic, type_name, log_time, data })?;
    }
    Ok(())
}
