//! The MCAP writer: channels, schema records, metadata and attachments, following the contract
//! in DESIGN.md (zstd chunks with message indexes, statistics, CRCs; one time base; messages in
//! log-time order across channels; protobuf schemas with every transitive import).
//!
//! Output goes to a temporary file beside the destination, renamed into place only once complete,
//! so a failed or killed run never leaves a partial file under the final name.

use std::borrow::Cow;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use super::McapIoError;
use super::chunk_compress::with_pool;
use super::record_writer::{ChunkOptions, RecordWriter};
use super::schema::SchemaRegistry;
use crate::units::Seconds;

/// One channel's messages, produced lazily so that writing needs no copy of the whole session.
pub trait ChannelSource {
    /// Topic name, e.g. `/markers`.
    fn topic(&self) -> Cow<'_, str>;
    /// Fully qualified protobuf message name, e.g. `biomcap.v1.PointFrame`.
    fn schema_name(&self) -> &str;
    /// The schema's FileDescriptorSet when it is not one of ours (e.g. Foxglove's messages).
    fn schema_data(&self) -> Option<Cow<'_, [u8]>> {
        None
    }
    /// Channel metadata (rate, unit, …) shown by `mcap info`-style tools.
    fn metadata(&self) -> BTreeMap<String, String> {
        BTreeMap::new()
    }
    /// Number of messages.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Time of message `i` from the session start; non-decreasing in `i`.
    fn time(&self, i: usize) -> Seconds;
    /// Absolute log time of message `i` (ns): the session start plus [`ChannelSource::time`],
    /// unless the channel keeps stored log times (a copied channel, `mcap_io::copy`).
    fn log_time_ns(&self, start_time_ns: u64, i: usize) -> u64 {
        log_time(start_time_ns, self.time(i))
    }
    /// Appends the protobuf encoding of message `i` to `buf`.
    fn encode(&self, i: usize, buf: &mut Vec<u8>);
}

/// A file to store as an MCAP attachment (the source export, with `--attach-source`).
#[derive(Debug, Clone)]
pub struct Attachment {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// Everything that goes into one MCAP file besides the channels.
#[derive(Debug, Clone, Default)]
pub struct FileContents {
    /// Absolute time of the session start (ns since the Unix epoch).
    pub start_time_ns: u64,
    /// Metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: Vec<Attachment>,
}

/// What was written.
#[derive(Debug, Clone, Default)]
pub struct WriteSummary {
    pub messages: u64,
    pub channels: usize,
    pub bytes: u64,
}

/// How the messages are chunked and compressed (chosen by measurement on the 27 gait C3D files of
/// the shared data, raw and derived files; issue #19): see [`CHUNK_SIZE`] and [`ZSTD_LEVEL`].
pub(crate) const CHUNK_OPTIONS: ChunkOptions = ChunkOptions { chunk_size: CHUNK_SIZE, level: ZSTD_LEVEL };

/// Uncompressed chunk size: 1 MiB. Measured with single-threaded zstd at level 1 over the 27
/// gait C3D files of the shared data (85.6 MB of raw message records after import, 402 MB after
/// `process`): 256 KiB / 512 KiB / 1 MiB / 2 MiB / 4 MiB chunks give raw files of 35.30 / 35.06
/// / 34.93 / 34.88 / 34.85 MB and derived files of 104.3 / 99.9 / 98.3 / 97.5 / 97.1 MB, at about
/// the same zstd CPU time (0.17–0.20 s raw, 0.54–0.68 s derived). 1 MiB is within 0.3 % (raw)
/// and 1.3 % (derived) of 4 MiB while a file of a few MB is still several chunks to compress in
/// parallel, and the writer's memory (a few chunks in flight) and a reader's (one chunk
/// decompressed at a time) stay a few MiB.
const CHUNK_SIZE: usize = 1024 * 1024;

/// zstd level 1. Measured as above with 1 MiB chunks: levels 1 / 2 / 3 give raw files of 34.93 /
/// 31.57 / 29.95 MB for 0.17 / 0.25 / 0.35 s of zstd CPU (derived: 98.3 / 95.5 / 91.9 MB for
/// 0.57 / 0.75 / 1.03 s). Compression is the largest single cost of `import` (about 40 % of its
/// CPU), so the fastest standard level wins over files 10–15 % smaller. zstd's fast (negative)
/// levels -1 / -3 / -5 save a little more time (raw: 0.16 / 0.13 / 0.11 s) for much larger files
/// (raw 35.9 / 39.6 / 41.3 MB, derived 106 / 119 / 129 MB).
const ZSTD_LEVEL: i32 = 1;

/// Compressing threads for one file (the writing thread and workers): the cores available, at
/// least 1 and at most 4, unless [`with_compression_threads`] set another number for this
/// thread. The bytes do not depend on it (`chunk_compress`).
fn compression_threads() -> usize {
    THREADS.with(std::cell::Cell::get).unwrap_or_else(|| available_cores().min(4))
}

/// The cores this process may run on (at least 1).
pub(crate) fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

thread_local! {
    /// Compressing threads of the files written on this thread; `None`: [`compression_threads`]'s
    /// default.
    static THREADS: std::cell::Cell<Option<usize>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with every file written on this thread compressed on `threads` threads (at least 1;
/// the bytes do not change). `batch` gives each of its parallel sessions its share of the cores
/// instead of each session's writer starting a worker per core: with `-j 2` on 2 cores, one
/// compressing thread per session (the writing thread itself), no oversubscription.
pub(crate) fn with_compression_threads<R>(threads: usize, f: impl FnOnce() -> R) -> R {
    let before = THREADS.with(|t| t.replace(Some(threads.max(1))));
    let r = f();
    THREADS.with(|t| t.set(before));
    r
}

/// Log time of a message: session start plus its time, in ns, clamped to the u64 range.
pub fn log_time(start_time_ns: u64, t: Seconds) -> u64 {
    // Saturating: a huge or non-finite time must not overflow (a panic in debug builds).
    let ns = (start_time_ns as i128).saturating_add((t.0 * 1e9).round() as i128);
    ns.clamp(0, u64::MAX as i128) as u64
}

/// Writes `channels` and `contents` to `path` atomically (temporary file + rename).
pub fn write_file(
    path: &Path,
    channels: &[&dyn ChannelSource],
    contents: &FileContents,
) -> Result<WriteSummary, McapIoError> {
    let io_err = |source| McapIoError::Io { path: path.to_path_buf(), source };
    let tmp = temp_beside(path).map_err(io_err)?;
    let mut out = BufWriter::new(tmp.as_file());
    let summary = write_to(&mut out, channels, contents).map_err(|e| e.with_path(path))?;
    out.flush().map_err(io_err)?;
    drop(out);
    tmp.as_file().sync_all().map_err(io_err)?;
    persist(tmp, path).map_err(io_err)?;
    Ok(summary)
}

/// A temporary file in the destination's folder (so the final rename is atomic), named
/// `.biomcap-*.partial` so a killed run's leftovers are recognisable.
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    tempfile::Builder::new().prefix(".biomcap-").suffix(".partial").tempfile_in(dir)
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, renamed when complete.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = temp_beside(path)?;
    tmp.write_all(bytes)?;
    tmp.flush()?;
    persist(tmp, path)
}

/// Renames a finished temporary file into place, readable by others like any file the user
/// creates (temporary files start private).
pub fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644))?;
    }
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Writes an MCAP file to any seekable sink (used by [`write_file`] and in-memory tests).
pub fn write_to<W: Write + Seek>(
    sink: W,
    channels: &[&dyn ChannelSource],
    contents: &FileContents,
) -> Result<WriteSummary, McapIoError> {
    #[cfg(test)]
    if super::crate_writer::OLD_WRITER.get() {
        return super::crate_writer::write_to(sink, channels, contents);
    }
    write_to_with(sink, channels, contents, compression_threads(), CHUNK_OPTIONS)
}

/// [`write_to`] with `threads` compressing threads (≥ 1; the bytes do not depend on it) and
/// the given chunking.
pub(crate) fn write_to_with<W: Write + Seek>(
    sink: W,
    channels: &[&dyn ChannelSource],
    contents: &FileContents,
    threads: usize,
    options: ChunkOptions,
) -> Result<WriteSummary, McapIoError> {
    let registry = SchemaRegistry::biomcap()?;
    // Schema ids from 1 in order of first use, channel ids from 1 in the given order.
    let mut schema_ids: BTreeMap<String, u16> = BTreeMap::new();
    let mut schemas: Vec<(u16, String, Vec<u8>)> = Vec::new();
    let mut channel_schemas = Vec::with_capacity(channels.len());
    for ch in channels {
        let name = ch.schema_name().to_string();
        let id = match schema_ids.get(&name) {
            Some(id) => *id,
            None => {
                let data = match ch.schema_data() {
                    Some(d) => d.into_owned(),
                    None => registry.file_descriptor_set(&name)?,
                };
                let id = id_from(schemas.len() + 1, "schemas")?;
                schemas.push((id, name.clone(), data));
                schema_ids.insert(name, id);
                id
            }
        };
        channel_schemas.push(id);
    }
    let channel_ids: Vec<u16> = (1..=channels.len()).map(|k| id_from(k, "channels")).collect::<Result<_, _>>()?;

    with_pool(threads, options.level, |pool| {
        let mut w = RecordWriter::new(sink, pool, options, "", &crate::library_id())?;
        for (id, name, data) in &schemas {
            w.schema(*id, name, "protobuf", data)?;
        }
        for (k, ch) in channels.iter().enumerate() {
            w.channel(channel_ids[k], channel_schemas[k], &ch.topic(), "protobuf", &ch.metadata())?;
        }
        for (name, map) in &contents.metadata {
            w.metadata(name, map)?;
        }

        // k-way merge of the channels by log time; ties keep channel order, then message order.
        let mut heap = BinaryHeap::new();
        for (c, ch) in channels.iter().enumerate() {
            if !ch.is_empty() {
                heap.push(Reverse((ch.log_time_ns(contents.start_time_ns, 0), c, 0usize)));
            }
        }
        let mut sequences = vec![0u32; channels.len()];
        let mut messages = 0u64;
        while let Some(Reverse((t, c, i))) = heap.pop() {
            let ch = channels[c];
            w.message(channel_ids[c], sequences[c], t, t, |buf| ch.encode(i, buf))?;
            sequences[c] = sequences[c].wrapping_add(1);
            messages += 1;
            if i + 1 < ch.len() {
                // Never go back in time, even if a source's times are not monotonic.
                let next = ch.log_time_ns(contents.start_time_ns, i + 1).max(t);
                heap.push(Reverse((next, c, i + 1)));
            }
        }

        for a in &contents.attachments {
            w.attachment(contents.start_time_ns, contents.start_time_ns, &a.name, &a.media_type, &a.data)?;
        }
        let (_, bytes) = w.finish()?;
        Ok(WriteSummary { messages, channels: channels.len(), bytes })
    })
    .map_err(|source: std::io::Error| McapIoError::Write { path: None, source })
}

/// A schema or channel id (MCAP ids are u16).
fn id_from(k: usize, what: &str) -> Result<u16, McapIoError> {
    u16::try_from(k).map_err(|_| McapIoError::Invalid { path: None, what: format!("more than {} {what}", u16::MAX) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{AnalogChannel, Session, TimeBase};
    use crate::units::Hz;

    /// The same bytes with 1, 2, 3 or 4 compressing threads, on a file of many chunks (16 analog
    /// channels of 100 k noisy samples, ≈ 13 MB before compression).
    #[test]
    fn same_bytes_whatever_the_number_of_compressing_threads() {
        let mut session = Session::default();
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for c in 0..16 {
            let samples = (0..100_000)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x % 10_000) as f64 * 1e-4
                })
                .collect();
            session.analogs.push(AnalogChannel {
                name: format!("ch{c}"),
                description: String::new(),
                unit: "V".into(),
                time: TimeBase::new(Hz(1000.0), Seconds(0.0), 100_000),
                samples,
            });
        }
        let raw = super::super::channels::RawChannels::new(&session);
        let write = |threads| {
            let mut out = std::io::Cursor::new(Vec::new());
            write_to_with(&mut out, &raw.sources(), &FileContents::default(), threads, CHUNK_OPTIONS).unwrap();
            out.into_inner()
        };
        let one = write(1);
        let summary = mcap::Summary::read(&one).unwrap().unwrap();
        assert!(summary.chunk_indexes.len() >= 3, "{} chunks", summary.chunk_indexes.len());
        for threads in [2, 3, 4] {
            assert!(write(threads) == one, "{threads} threads");
        }
        // `batch`'s per-session share of the cores goes through `write_to` too.
        for threads in [1, 3] {
            let mut out = std::io::Cursor::new(Vec::new());
            with_compression_threads(threads, || write_to(&mut out, &raw.sources(), &FileContents::default())).unwrap();
            assert!(out.into_inner() == one, "with_compression_threads({threads})");
        }
        assert_eq!(THREADS.with(std::cell::Cell::get), None, "the setting ends with the closure");
        // And it reads back.
        let loaded = super::super::load_bytes(&one).unwrap();
        assert_eq!(loaded.session.analogs.len(), 16);
        assert_eq!(loaded.session.analogs[3].samples, session.analogs[3].samples);
    }
}
