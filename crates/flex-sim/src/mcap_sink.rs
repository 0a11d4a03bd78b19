//! MCAP logging (DESIGN §6): [`McapSink`] writes a run to an MCAP file that Foxglove and the
//! `mcap` tools open directly; [`read_mcap`] / [`read_mcap_lenient`] read one back.
//!
//! # File layout
//!
//! Every message is JSON (message encoding `"json"`) with a `"jsonschema"` schema.
//! log_time = publish_time = simulated time in nanoseconds (`round(t·1e9)`, u64).
//!
//! | topic | schema name | fields |
//! | --- | --- | --- |
//! | `/robot` | `flexjoint.Sample` | `t` (number, s), `q`, `dq`, `theta`, `dtheta`, `tau`, `stiffness` (arrays of numbers; all required) |
//! | `/twin` | `flexjoint.Sample` | the same, for the gravity-free twin |
//! | `/reference` | `flexjoint.Reference` | `t` and those of the six arrays that apply (empty ones are omitted) |
//! | `/joint_states` | `foxglove.JointStates` | `timestamp` {`sec`, `nsec`}, `joints`: [{`name`, `position`, `velocity`}], from `/robot`'s `q`, `dq` |
//!
//! `foxglove.JointStates` follows the schema Foxglove publishes for it (foxglove-sdk
//! `schemas/jsonschema/JointStates.json`): `timestamp` (`time`: `sec`, `nsec` integers) and
//! `joints`, an array of `foxglove.JointState` objects with required `name` and optional numbers
//! `position`, `velocity`, `acceleration`, `effort`. We publish `name`, `position` = q (link
//! side) and `velocity` = q̇ (omitted if `dq` does not match `q` in size); we do not publish
//! `effort`, because the motor torque τ is not the link-side joint torque τ_e(φ). The 3D panel
//! poses a URDF from these joint names and positions; the plot panel can plot e.g.
//! `/joint_states.joints[0].position` or `/robot.q[0]`.
//!
//! Run metadata ([`Meta`]) is stored in every channel's metadata: `scenario`, `joint_names`
//! (a JSON array of strings) and the `extra` pairs, plus `library`.
//!
//! # Crash safety
//!
//! MCAP data lives in chunks whose header is completed only when the chunk is closed, so a
//! process killed with an open chunk leaves a file whose last chunk cannot be read (and no
//! summary or footer). [`McapSink`] therefore closes chunks often: chunks are small
//! ([`McapOptions::chunk_size`], 32 KiB by default) and the sink calls the writer's `flush()` —
//! which closes the open chunk and flushes the OS file buffer — every
//! [`McapOptions::flush_interval`] of wall time (100 ms by default) and/or every
//! [`McapOptions::flush_every`] records. After a SIGKILL every message up to the last flush
//! is in the file and [`read_mcap_lenient`] (the mcap crate's streaming reader with
//! `skip_end_magic`, stopping at the first unreadable record) returns them; `mcap recover`
//! does the same. On normal completion call [`Sink::finish`]: it writes the summary and
//! footer, flushes and `fsync`s the file, and returns any error. Dropping an unfinished sink
//! lets the mcap writer finish the file but discards its errors — do not rely on it.
//!
//! # Cost and allocation
//!
//! The sink writes on the caller's thread. The runners of [`crate::rk4`] call it between
//! steps (every `log_every` steps), never inside [`crate::rk4::Rk4::step`], so logging is off
//! the integration/control path. Each message is serialized by `serde_json` into one reused
//! buffer from borrowed slices: no per-record heap allocation by the sink itself; the mcap
//! writer's message index grows amortized and allocates a little when it closes a chunk.
//!
//! # Non-finite values
//!
//! JSON has no NaN/inf and `serde_json` would write them as `null`. [`McapSink`] never does:
//! a record with a NaN/inf time or value is rejected with [`SimError::NonFinite`] (naming the
//! field) and nothing of it is written. (The integrator already stops on a non-finite state.)

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::ser::{SerializeSeq, SerializeStruct};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::{Result, SimError, check_len};
use crate::sink::{Channel, ChannelLog, Meta, Record, Sink};

/// MCAP topic of the Foxglove joint states.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";
/// Schema name of `/robot` and `/twin`.
pub const SAMPLE_SCHEMA: &str = "flexjoint.Sample";
/// Schema name of `/reference`.
pub const REFERENCE_SCHEMA: &str = "flexjoint.Reference";
/// Schema name of `/joint_states` (Foxglove's well-known schema).
pub const JOINT_STATES_SCHEMA: &str = "foxglove.JointStates";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum McapCompression {
    /// Uncompressed chunks.
    None,
    /// Zstandard, single-threaded (the MCAP default codec).
    #[default]
    Zstd,
    /// LZ4.
    Lz4,
}

/// Options of [`McapSink`].
#[derive(Debug, Clone, PartialEq)]
pub struct McapOptions {
    /// Target uncompressed chunk size in bytes (default 32 KiB). Smaller chunks lose less on a
    /// crash; a chunk is also closed at every flush.
    pub chunk_size: u64,
    /// Flush (close the chunk, flush the file) when this much wall time passed since the last
    /// flush (checked at each record; default 100 ms). `None`: no time-based flush.
    pub flush_interval: Option<Duration>,
    /// Flush after this many records (default `None`). Both criteria may be set.
    pub flush_every: Option<u64>,
    /// Chunk compression (default zstd).
    pub compression: McapCompression,
    /// Publish `/joint_states` with every `/robot` record (default true).
    pub joint_states: bool,
    /// `fsync` the file in `finish` (default true).
    pub sync_on_finish: bool,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            chunk_size: 32 * 1024,
            flush_interval: Some(Duration::from_millis(100)),
            flush_every: None,
            compression: McapCompression::Zstd,
            joint_states: true,
            sync_on_finish: true,
        }
    }
}

/// Slot of each topic in the sink's id/sequence tables.
const SLOT_JOINT_STATES: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Created,
    Begun,
    Finished,
}

/// A [`Sink`] writing the MCAP layout of DESIGN §6 (see the module docs for the schemas,
/// crash safety and cost).
pub struct McapSink {
    path: PathBuf,
    options: McapOptions,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    phase: Phase,
    /// Channel ids of /robot, /twin, /reference, /joint_states (registered on first use).
    ids: [Option<u16>; 4],
    sequences: [u32; 4],
    channel_metadata: BTreeMap<String, String>,
    joint_names: Vec<String>,
    buf: Vec<u8>,
    last_flush: Instant,
    since_flush: u64,
    written: u64,
    flushed: u64,
    flushes: u64,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("path", &self.path)
            .field("options", &self.options)
            .field("phase", &self.phase)
            .field("messages_written", &self.written)
            .field("messages_flushed", &self.flushed)
            .finish_non_exhaustive()
    }
}

fn io_err(path: &Path, e: &std::io::Error) -> SimError {
    SimError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn mcap_err(path: &Path, e: mcap::McapError) -> SimError {
    match e {
        mcap::McapError::Io(io) => io_err(path, &io),
        other => SimError::Mcap {
            reason: other.to_string(),
        },
    }
}

fn json_err(e: &serde_json::Error) -> SimError {
    SimError::Mcap {
        reason: format!("JSON: {e}"),
    }
}

/// Simulated time \[s\] → MCAP nanoseconds, `round(t·1e9)`.
pub fn time_to_ns(t: f64) -> Result<u64> {
    let ns = (t * 1e9).round();
    if !ns.is_finite() {
        return Err(SimError::NonFinite { what: "t", t });
    }
    // 2^64 as f64; `as` saturates, but an out-of-range time is a caller error worth reporting.
    if !(0.0..18_446_744_073_709_551_616.0).contains(&ns) {
        return Err(SimError::invalid_option(
            "t",
            format!("simulated time {t} s does not fit an MCAP log_time (u64 ns >= 0)"),
        ));
    }
    Ok(ns as u64)
}

impl McapSink {
    /// Creates (truncates) the file at `path` and writes the MCAP header. Errors: `Io` if the
    /// file cannot be created (the error names the path).
    pub fn create(path: impl AsRef<Path>, options: McapOptions) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| io_err(&path, &e))?;
        let compression = match options.compression {
            McapCompression::None => None,
            McapCompression::Zstd => Some(mcap::Compression::Zstd),
            McapCompression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let write_options = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size.max(1)))
            .profile("")
            .library(concat!("flexjoint-flex-sim/", env!("CARGO_PKG_VERSION")));
        let writer = mcap::Writer::with_options(BufWriter::new(file), write_options)
            .map_err(|e| mcap_err(&path, e))?;
        Ok(McapSink {
            path,
            options,
            writer: Some(writer),
            phase: Phase::Created,
            ids: [None; 4],
            sequences: [0; 4],
            channel_metadata: BTreeMap::new(),
            joint_names: Vec::new(),
            buf: Vec::with_capacity(4096),
            last_flush: Instant::now(),
            since_flush: 0,
            written: 0,
            flushed: 0,
            flushes: 0,
        })
    }

    /// [`McapSink::create`] with [`McapOptions::default`].
    pub fn create_default(path: impl AsRef<Path>) -> Result<Self> {
        McapSink::create(path, McapOptions::default())
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far (all topics, including `/joint_states`).
    pub fn messages_written(&self) -> u64 {
        self.written
    }

    /// Messages that were in the file at the last flush (they survive a crash).
    pub fn messages_flushed(&self) -> u64 {
        self.flushed
    }

    /// Number of flushes so far.
    pub fn flush_count(&self) -> u64 {
        self.flushes
    }

    /// Closes the open chunk and flushes the file, so that every message written so far is
    /// readable even if the process dies next. A no-op after `finish`.
    pub fn flush(&mut self) -> Result<()> {
        if self.phase == Phase::Finished {
            return Ok(());
        }
        let writer = self.writer_mut()?;
        writer.flush().map_err(|e| mcap_err(&self.path, e))?;
        self.flushed = self.written;
        self.flushes += 1;
        self.since_flush = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    fn writer_mut(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        self.writer.as_mut().ok_or_else(|| SimError::Mcap {
            reason: "the MCAP writer is closed".into(),
        })
    }

    /// Registers the schema and channel of a slot on first use; returns the channel id.
    fn channel_id(&mut self, slot: usize) -> Result<u16> {
        if let Some(Some(id)) = self.ids.get(slot) {
            return Ok(*id);
        }
        let (topic, schema_name, schema) = match slot {
            0 => (Channel::Robot.topic(), SAMPLE_SCHEMA, sample_schema(true)),
            1 => (Channel::Twin.topic(), SAMPLE_SCHEMA, sample_schema(true)),
            2 => (
                Channel::Reference.topic(),
                REFERENCE_SCHEMA,
                sample_schema(false),
            ),
            _ => (
                JOINT_STATES_TOPIC,
                JOINT_STATES_SCHEMA,
                joint_states_schema(),
            ),
        };
        let schema_bytes = serde_json::to_vec(&schema).map_err(|e| json_err(&e))?;
        let path = self.path.clone();
        let metadata = self.channel_metadata.clone();
        let writer = self.writer_mut()?;
        let schema_id = writer
            .add_schema(schema_name, SCHEMA_ENCODING, &schema_bytes)
            .map_err(|e| mcap_err(&path, e))?;
        let id = writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata)
            .map_err(|e| mcap_err(&path, e))?;
        if let Some(s) = self.ids.get_mut(slot) {
            *s = Some(id);
        }
        Ok(id)
    }

    /// Writes the contents of `self.buf` as one message on `slot`.
    fn write_buf(&mut self, slot: usize, ns: u64) -> Result<()> {
        let channel_id = self.channel_id(slot)?;
        let sequence = match self.sequences.get_mut(slot) {
            Some(s) => {
                let v = *s;
                *s = s.wrapping_add(1);
                v
            }
            None => 0,
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: ns,
            publish_time: ns,
        };
        let McapSink {
            writer, buf, path, ..
        } = self;
        let writer = writer.as_mut().ok_or_else(|| SimError::Mcap {
            reason: "the MCAP writer is closed".into(),
        })?;
        writer
            .write_to_known_channel(&header, buf)
            .map_err(|e| mcap_err(path, e))?;
        self.written += 1;
        Ok(())
    }

    fn maybe_flush(&mut self) -> Result<()> {
        self.since_flush += 1;
        let by_count = self
            .options
            .flush_every
            .is_some_and(|n| self.since_flush >= n);
        let by_time = self
            .options
            .flush_interval
            .is_some_and(|d| self.last_flush.elapsed() >= d);
        if by_count || by_time {
            self.flush()?;
        }
        Ok(())
    }
}

impl Sink for McapSink {
    /// Stores the metadata (put on every channel) and the joint names for `/joint_states`.
    /// Channels are registered when their first message is written, so only the topics a run
    /// uses appear in the file. Errors: `InvalidOption` if called twice or after `finish`.
    fn begin(&mut self, meta: &Meta) -> Result<()> {
        if self.phase != Phase::Created {
            return Err(SimError::invalid_option(
                "McapSink",
                "begin() may be called only once, before any record",
            ));
        }
        let mut md = meta.extra.clone();
        md.insert("scenario".into(), meta.scenario.clone());
        md.insert(
            "joint_names".into(),
            serde_json::to_string(&meta.joint_names).map_err(|e| json_err(&e))?,
        );
        md.insert(
            "library".into(),
            concat!("flexjoint ", env!("CARGO_PKG_VERSION")).into(),
        );
        self.channel_metadata = md;
        self.joint_names = meta.joint_names.clone();
        self.phase = Phase::Begun;
        Ok(())
    }

    /// Writes one message on the record's topic (and `/joint_states` for a `/robot` record).
    /// Errors: `InvalidOption` before `begin` / after `finish`; `NonFinite` for NaN/inf values
    /// (nothing written); `DimensionMismatch` if `q` and the joint names differ in size (for
    /// `/joint_states`); `Io`/`Mcap` on write failure.
    fn record(&mut self, record: &Record<'_>) -> Result<()> {
        match self.phase {
            Phase::Begun => {}
            Phase::Created => {
                return Err(SimError::invalid_option(
                    "McapSink",
                    "record() called before begin()",
                ));
            }
            Phase::Finished => {
                return Err(SimError::invalid_option(
                    "McapSink",
                    "record() called after finish()",
                ));
            }
        }
        record.check_finite()?;
        let ns = time_to_ns(record.t)?;
        let joint_states = self.options.joint_states && record.channel == Channel::Robot;
        if joint_states {
            check_len(
                "joint names (for /joint_states)",
                record.q.len(),
                self.joint_names.len(),
            )?;
        }

        self.buf.clear();
        let ser = match record.channel {
            Channel::Reference => serde_json::to_writer(&mut self.buf, &ReferenceOut(record)),
            _ => serde_json::to_writer(&mut self.buf, &SampleOut(record)),
        };
        ser.map_err(|e| json_err(&e))?;
        self.write_buf(record.channel.index(), ns)?;

        if joint_states {
            self.buf.clear();
            let msg = JointStatesOut {
                ns,
                names: &self.joint_names,
                q: record.q,
                dq: (record.dq.len() == record.q.len()).then_some(record.dq),
            };
            serde_json::to_writer(&mut self.buf, &msg).map_err(|e| json_err(&e))?;
            self.write_buf(SLOT_JOINT_STATES, ns)?;
        }
        self.maybe_flush()
    }

    /// Writes the summary and footer, flushes and (by default) `fsync`s the file. Idempotent;
    /// every write, flush or sync error is returned (as `Io` naming the file, or `Mcap`).
    fn finish(&mut self) -> Result<()> {
        if self.phase == Phase::Finished {
            return Ok(());
        }
        self.phase = Phase::Finished;
        let Some(mut writer) = self.writer.take() else {
            return Ok(());
        };
        writer.finish().map_err(|e| mcap_err(&self.path, e))?;
        let buffered = writer.into_inner();
        let file = buffered
            .into_inner()
            .map_err(|e| io_err(&self.path, e.error()))?;
        if self.options.sync_on_finish {
            file.sync_all().map_err(|e| io_err(&self.path, &e))?;
        }
        self.flushed = self.written;
        Ok(())
    }
}

/// Serializes a record as a `flexjoint.Sample` message, all seven fields.
struct SampleOut<'a, 'b>(&'a Record<'b>);

impl Serialize for SampleOut<'_, '_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let r = self.0;
        let mut st = s.serialize_struct("Sample", 7)?;
        st.serialize_field("t", &r.t)?;
        st.serialize_field("q", r.q)?;
        st.serialize_field("dq", r.dq)?;
        st.serialize_field("theta", r.theta)?;
        st.serialize_field("dtheta", r.dtheta)?;
        st.serialize_field("tau", r.tau)?;
        st.serialize_field("stiffness", r.stiffness)?;
        st.end()
    }
}

/// Serializes a record as a `flexjoint.Reference` message: `t` and the non-empty fields.
struct ReferenceOut<'a, 'b>(&'a Record<'b>);

impl Serialize for ReferenceOut<'_, '_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let r = self.0;
        let mut st = s.serialize_struct("Reference", 7)?;
        st.serialize_field("t", &r.t)?;
        for f in crate::sink::Field::ALL {
            let v = r.field(f);
            if v.is_empty() {
                st.skip_field(f.name())?;
            } else {
                st.serialize_field(f.name(), v)?;
            }
        }
        st.end()
    }
}

/// Serializes a `foxglove.JointStates` message without building intermediate vectors.
struct JointStatesOut<'a> {
    ns: u64,
    names: &'a [String],
    q: &'a [f64],
    dq: Option<&'a [f64]>,
}

struct Stamp {
    sec: u64,
    nsec: u64,
}

impl Serialize for Stamp {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("time", 2)?;
        st.serialize_field("sec", &self.sec)?;
        st.serialize_field("nsec", &self.nsec)?;
        st.end()
    }
}

struct JointsOut<'a>(&'a JointStatesOut<'a>);

struct JointOut<'a> {
    name: &'a str,
    position: f64,
    velocity: Option<f64>,
}

impl Serialize for JointOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("foxglove.JointState", 3)?;
        st.serialize_field("name", self.name)?;
        st.serialize_field("position", &self.position)?;
        match self.velocity {
            Some(v) => st.serialize_field("velocity", &v)?,
            None => st.skip_field("velocity")?,
        }
        st.end()
    }
}

impl Serialize for JointsOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let m = self.0;
        let mut seq = s.serialize_seq(Some(m.q.len()))?;
        for (i, (name, q)) in m.names.iter().zip(m.q.iter()).enumerate() {
            seq.serialize_element(&JointOut {
                name,
                position: *q,
                velocity: m.dq.and_then(|d| d.get(i).copied()),
            })?;
        }
        seq.end()
    }
}

impl Serialize for JointStatesOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("foxglove.JointStates", 2)?;
        st.serialize_field(
            "timestamp",
            &Stamp {
                sec: self.ns / 1_000_000_000,
                nsec: self.ns % 1_000_000_000,
            },
        )?;
        st.serialize_field("joints", &JointsOut(self))?;
        st.end()
    }
}

/// The jsonschema of `flexjoint.Sample` (`required_all`) or `flexjoint.Reference`.
fn sample_schema(required_all: bool) -> serde_json::Value {
    use serde_json::json;
    let arr = |d: &str| json!({"type": "array", "items": {"type": "number"}, "description": d});
    let (title, description, required) = if required_all {
        (
            SAMPLE_SCHEMA,
            "State of a simulated robot with elastic / variable-stiffness joints at one \
             simulated time (flexjoint, DESIGN §6). Antagonistic joints list motor-side arrays \
             as all first motors, then all second motors.",
            json!(["t", "q", "dq", "theta", "dtheta", "tau", "stiffness"]),
        )
    } else {
        (
            REFERENCE_SCHEMA,
            "Reference trajectory at one simulated time (flexjoint, DESIGN §6); only the \
             arrays that apply are present.",
            json!(["t"]),
        )
    };
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "Simulated time [s]"},
            "q": arr("Link positions q [rad or m]"),
            "dq": arr("Link velocities dq/dt"),
            "theta": arr("Motor positions theta"),
            "dtheta": arr("Motor velocities dtheta/dt"),
            "tau": arr("Motor torques tau (plant input)"),
            "stiffness": arr("Transmission stiffness sigma = d tau_e / d phi"),
        },
        "required": required,
    })
}

/// The jsonschema of `foxglove.JointStates` (fields as in Foxglove's published schema).
fn joint_states_schema() -> serde_json::Value {
    use serde_json::json;
    let num = |d: &str| json!({"type": "number", "description": d});
    json!({
        "title": JOINT_STATES_SCHEMA,
        "description": "The state of a set of joints at a given time.",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "title": "time",
                "description": "Timestamp of the joint states",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
                },
            },
            "joints": {
                "type": "array",
                "description": "Joint states",
                "items": {
                    "title": "foxglove.JointState",
                    "description": "The state of a single joint (revolute or prismatic).",
                    "type": "object",
                    "properties": {
                        "name": {"type": "string", "description": "Joint name"},
                        "position": num("Joint position [rad or m]"),
                        "velocity": num("Joint velocity [rad/s or m/s]"),
                        "acceleration": num("Joint acceleration [rad/s^2 or m/s^2]"),
                        "effort": num("Joint effort [N m or N]"),
                    },
                    "required": ["name"],
                },
            },
        },
        "required": ["timestamp", "joints"],
    })
}

// ----------------------------------------------------------------------------------------------
// Reading back
// ----------------------------------------------------------------------------------------------

/// What a topic of a read-back file looks like.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TopicInfo {
    /// Schema name (e.g. `"foxglove.JointStates"`).
    pub schema_name: String,
    /// Schema encoding (`"jsonschema"`).
    pub schema_encoding: String,
    /// The schema itself (the JSON text).
    pub schema: String,
    /// Message encoding (`"json"`).
    pub message_encoding: String,
    /// The channel's metadata.
    pub metadata: BTreeMap<String, String>,
    /// log_time of every message, in file order \[ns\].
    pub log_times: Vec<u64>,
    /// publish_time of every message \[ns\].
    pub publish_times: Vec<u64>,
    /// Sequence number of every message.
    pub sequences: Vec<u32>,
}

impl TopicInfo {
    /// Number of messages on the topic.
    pub fn message_count(&self) -> usize {
        self.log_times.len()
    }
}

/// One joint of a read-back `foxglove.JointStates` message.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct JointStateIn {
    /// Joint name.
    pub name: String,
    /// Position, if present.
    #[serde(default)]
    pub position: Option<f64>,
    /// Velocity, if present.
    #[serde(default)]
    pub velocity: Option<f64>,
    /// Acceleration, if present.
    #[serde(default)]
    pub acceleration: Option<f64>,
    /// Effort, if present.
    #[serde(default)]
    pub effort: Option<f64>,
}

/// The `timestamp` of a `foxglove.JointStates` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct StampIn {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds (0 ..= 999 999 999).
    pub nsec: u32,
}

/// A read-back `foxglove.JointStates` message.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct JointStatesIn {
    /// Timestamp.
    pub timestamp: StampIn,
    /// The joints.
    pub joints: Vec<JointStateIn>,
}

#[derive(Deserialize)]
struct SampleIn {
    t: f64,
    #[serde(default)]
    q: Vec<f64>,
    #[serde(default)]
    dq: Vec<f64>,
    #[serde(default)]
    theta: Vec<f64>,
    #[serde(default)]
    dtheta: Vec<f64>,
    #[serde(default)]
    tau: Vec<f64>,
    #[serde(default)]
    stiffness: Vec<f64>,
}

/// An MCAP file read back into per-channel records.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct McapLog {
    /// Run metadata recovered from the channel metadata (`None` if no channel carries it).
    pub meta: Option<Meta>,
    /// Every topic seen, with its schema and per-message times.
    pub topics: BTreeMap<String, TopicInfo>,
    /// `/robot`, `/twin` and `/reference` records, in the order of [`Channel::ALL`].
    pub channels: [ChannelLog; 3],
    /// `/joint_states` messages.
    pub joint_states: Vec<JointStatesIn>,
    /// Set by [`read_mcap_lenient`] when the file ended early or a record could not be read
    /// (typically a crashed writer): why reading stopped. Everything before it was returned.
    pub truncated: Option<String>,
}

impl McapLog {
    /// The records of one channel.
    pub fn channel(&self, channel: Channel) -> &ChannelLog {
        static EMPTY: ChannelLog = ChannelLog::EMPTY;
        self.channels.get(channel.index()).unwrap_or(&EMPTY)
    }

    /// Total number of messages read.
    pub fn message_count(&self) -> usize {
        self.topics.values().map(TopicInfo::message_count).sum()
    }
}

/// Reads a complete MCAP file written by [`McapSink`] (any other JSON topics are listed in
/// `topics` but not decoded). Chunk and data-section CRCs are checked. A truncated or damaged
/// file is an error (`Mcap`); use [`read_mcap_lenient`] for the output of a crashed run.
pub fn read_mcap(path: impl AsRef<Path>) -> Result<McapLog> {
    read_impl(path.as_ref(), false)
}

/// Reads a possibly unfinished MCAP file (e.g. of a run killed with SIGKILL): streams it with
/// the mcap crate's linear reader without requiring the summary, footer or end magic, and
/// stops at the first record that cannot be read (an open chunk, a cut record), reporting it in
/// [`McapLog::truncated`]. Chunk CRCs are checked. Malformed JSON is still an error.
pub fn read_mcap_lenient(path: impl AsRef<Path>) -> Result<McapLog> {
    read_impl(path.as_ref(), true)
}

fn read_impl(path: &Path, lenient: bool) -> Result<McapLog> {
    let file = File::open(path).map_err(|e| io_err(path, &e))?;
    let options = mcap::sans_io::LinearReaderOptions::default()
        .with_skip_end_magic(lenient)
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(1 << 30);
    let reader = mcap::io::MessageReader::new_with_options(BufReader::new(file), options);
    let mut log = McapLog::default();
    for item in reader {
        let msg = match item {
            Ok(m) => m,
            Err(e) if lenient => {
                log.truncated = Some(e.to_string());
                break;
            }
            Err(e) => return Err(mcap_err(path, e)),
        };
        let ch = &msg.channel;
        let info = log.topics.entry(ch.topic.clone()).or_insert_with(|| {
            let (schema_name, schema_encoding, schema) = match &ch.schema {
                Some(s) => (
                    s.name.clone(),
                    s.encoding.clone(),
                    String::from_utf8_lossy(&s.data).into_owned(),
                ),
                None => (String::new(), String::new(), String::new()),
            };
            TopicInfo {
                schema_name,
                schema_encoding,
                schema,
                message_encoding: ch.message_encoding.clone(),
                metadata: ch.metadata.clone(),
                ..TopicInfo::default()
            }
        });
        info.log_times.push(msg.log_time);
        info.publish_times.push(msg.publish_time);
        info.sequences.push(msg.sequence);
        if log.meta.is_none() {
            log.meta = meta_from(&ch.metadata);
        }
        if ch.topic == JOINT_STATES_TOPIC {
            let js: JointStatesIn = serde_json::from_slice(&msg.data).map_err(|e| json_err(&e))?;
            log.joint_states.push(js);
        } else if let Some(channel) = Channel::from_topic(&ch.topic) {
            let s: SampleIn = serde_json::from_slice(&msg.data).map_err(|e| json_err(&e))?;
            let rec = Record {
                channel,
                t: s.t,
                q: &s.q,
                dq: &s.dq,
                theta: &s.theta,
                dtheta: &s.dtheta,
                tau: &s.tau,
                stiffness: &s.stiffness,
            };
            if let Some(c) = log.channels.get_mut(channel.index()) {
                c.push(&rec)?;
            }
        }
    }
    Ok(log)
}

fn meta_from(md: &BTreeMap<String, String>) -> Option<Meta> {
    let scenario = md.get("scenario")?.clone();
    let joint_names: Vec<String> = md
        .get("joint_names")
        .and_then(|s| serde_json::from_str(s).ok())
        .unwrap_or_default();
    let extra = md
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "scenario" | "joint_names" | "library"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    Some(Meta {
        scenario,
        joint_names,
        extra,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ns_conversion() {
        assert_eq!(time_to_ns(0.0).ok(), Some(0));
        assert_eq!(time_to_ns(1.5).ok(), Some(1_500_000_000));
        assert_eq!(time_to_ns(1e-4 * 3.0).ok(), Some(300_000));
        assert!(time_to_ns(-1.0).is_err());
        assert!(time_to_ns(f64::NAN).is_err());
        assert!(time_to_ns(1e30).is_err());
    }

    #[test]
    fn joint_states_json() {
        let names = vec!["a".to_string(), "b".to_string()];
        let m = JointStatesOut {
            ns: 2_000_000_001,
            names: &names,
            q: &[0.5, -1.0],
            dq: Some(&[1.0, 2.0]),
        };
        let s = serde_json::to_string(&m).unwrap_or_default();
        assert_eq!(
            s,
            r#"{"timestamp":{"sec":2,"nsec":1},"joints":[{"name":"a","position":0.5,"velocity":1.0},{"name":"b","position":-1.0,"velocity":2.0}]}"#
        );
    }
}
