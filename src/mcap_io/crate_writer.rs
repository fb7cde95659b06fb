//! The writer before issue #19's own chunk compression, kept for tests only: the mcap crate's
//! writer, 4 MiB chunks, zstd level 1 in zstd's multithreaded mode. The comparison test
//! (`tests/internal/chunked_writer.rs`) writes real sessions both ways and checks that only the
//! chunking and compression differ, never a message.

use std::borrow::Cow;
use std::cell::Cell;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::io::{Seek, Write};

use super::McapIoError;
use super::schema::SchemaRegistry;
use super::writer::{ChannelSource, FileContents, WriteSummary};

thread_local! {
    /// Set by a test: files written on this thread go through [`write_to`] (the old writer).
    pub(crate) static OLD_WRITER: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with every file written on this thread by the old writer.
pub(crate) fn with_old_writer<R>(f: impl FnOnce() -> R) -> R {
    OLD_WRITER.set(true);
    let r = f();
    OLD_WRITER.set(false);
    r
}

/// The old `write_to`, as it was.
pub(crate) fn write_to<W: Write + Seek>(
    sink: W,
    channels: &[&dyn ChannelSource],
    contents: &FileContents,
) -> Result<WriteSummary, McapIoError> {
    let registry = SchemaRegistry::biomcap()?;
    let options = mcap::WriteOptions::new()
        .profile("")
        .library(crate::library_id())
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(4 * 1024 * 1024))
        .compression_level(1)
        .compression_threads(2);
    let mut writer = options.create(sink)?;
    let mut schema_ids: BTreeMap<String, u16> = BTreeMap::new();
    let mut channel_ids = Vec::with_capacity(channels.len());
    for ch in channels {
        let name = ch.schema_name().to_string();
        let schema_id = match schema_ids.get(&name) {
            Some(id) => *id,
            None => {
                let data = match ch.schema_data() {
                    Some(d) => d.into_owned(),
                    None => registry.file_descriptor_set(&name)?,
                };
                let id = writer.add_schema(&name, "protobuf", &data)?;
                schema_ids.insert(name, id);
                id
            }
        };
        channel_ids.push(writer.add_channel(schema_id, &ch.topic(), "protobuf", &ch.metadata())?);
    }
    for (name, map) in &contents.metadata {
        writer.write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: map.clone() })?;
    }
    let mut heap = BinaryHeap::new();
    for (c, ch) in channels.iter().enumerate() {
        if !ch.is_empty() {
            heap.push(Reverse((ch.log_time_ns(contents.start_time_ns, 0), c, 0usize)));
        }
    }
    let mut sequences = vec![0u32; channels.len()];
    let mut buf = Vec::new();
    let mut messages = 0u64;
    while let Some(Reverse((t, c, i))) = heap.pop() {
        let ch = channels[c];
        buf.clear();
        ch.encode(i, &mut buf);
        let header = mcap::records::MessageHeader {
            channel_id: channel_ids[c],
            sequence: sequences[c],
            log_time: t,
            publish_time: t,
        };
        writer.write_to_known_channel(&header, &buf)?;
        sequences[c] = sequences[c].wrapping_add(1);
        messages += 1;
        if i + 1 < ch.len() {
            let next = ch.log_time_ns(contents.start_time_ns, i + 1).max(t);
            heap.push(Reverse((next, c, i + 1)));
        }
    }
    for a in &contents.attachments {
        writer.attach(&mcap::Attachment {
            log_time: contents.start_time_ns,
            create_time: contents.start_time_ns,
            name: a.name.clone(),
            media_type: a.media_type.clone(),
            data: Cow::Borrowed(&a.data),
        })?;
    }
    writer.finish()?;
    let mut sink = writer.into_inner();
    let bytes = sink.stream_position().unwrap_or(0);
    Ok(WriteSummary { messages, channels: channels.len(), bytes })
}
