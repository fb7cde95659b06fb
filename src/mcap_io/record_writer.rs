//! MCAP records written by us, following the MCAP specification: header, schemas, channels and
//! metadata, then the messages in zstd chunks each followed by its message indexes, then
//! attachments, the data-end record, the summary section (schemas, channels, statistics, chunk,
//! attachment and metadata indexes, summary offsets) and the footer, with every CRC.
//!
//! The mcap crate's writer compresses each chunk as it is filled, on the writing thread (or with
//! zstd's own worker threads); it has no way to take chunks compressed elsewhere. Here a chunk
//! is sealed when full and compressed by [`super::chunk_compress`] while the next one fills, then
//! written in order: the bytes do not depend on the thread count.
//!
//! Layout differences from the crate's writer, all within the specification: schema and
//! channel records sit in the data section before the first chunk instead of inside it.

use std::collections::{BTreeMap, VecDeque};
use std::io::{self, Write};

use super::chunk_compress::{Compressed, Pool};

/// Record opcodes (MCAP specification).
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian field encoders over a byte buffer (the record bodies).
trait Put {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    /// A string: u32 byte length, then UTF-8 bytes.
    fn str(&mut self, s: &str);
    /// A map of strings: u32 byte length of the entries, then key, value pairs in key order.
    fn str_map(&mut self, m: &BTreeMap<String, String>);
    /// A map u16 → u64: u32 byte length, then the pairs in key order.
    fn int_map(&mut self, m: &BTreeMap<u16, u64>);
}

impl Put for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    fn str_map(&mut self, m: &BTreeMap<String, String>) {
        let len: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len as u32);
        for (k, v) in m {
            self.str(k);
            self.str(v);
        }
    }
    fn int_map(&mut self, m: &BTreeMap<u16, u64>) {
        self.u32((m.len() * 10) as u32);
        for (k, v) in m {
            self.u16(*k);
            self.u64(*v);
        }
    }
}

/// One record: opcode, u64 body length, body.
fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(9 + body.len());
    r.u8(op);
    r.u64(body.len() as u64);
    r.extend_from_slice(body);
    r
}

/// How chunks are made.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChunkOptions {
    /// A chunk is sealed once its uncompressed records reach this many bytes.
    pub chunk_size: usize,
    /// zstd level of every chunk.
    pub level: i32,
}

/// What a sealed chunk needs once its compressed bytes come back.
struct SealedChunk {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    /// Per channel, (log time, offset of the message record in the uncompressed records).
    indexes: BTreeMap<u16, Vec<(u64, u64)>>,
}

/// The chunk being filled.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    bounds: Option<(u64, u64)>,
    indexes: BTreeMap<u16, Vec<(u64, u64)>>,
}

/// A byte sink that counts what was written and the CRC of the data section.
struct Counted<W: Write> {
    out: W,
    pos: u64,
    /// CRC-32 of everything from the magic to the data-end record; `None` once that is written.
    data_crc: Option<crc32fast::Hasher>,
}

impl<W: Write> Counted<W> {
    fn put(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.pos += bytes.len() as u64;
        if let Some(h) = &mut self.data_crc {
            h.update(bytes);
        }
        Ok(())
    }
}

/// Writes one MCAP file record by record; chunks are compressed by `pool`.
pub(crate) struct RecordWriter<'p, 's, W: Write> {
    out: Counted<W>,
    pool: &'p mut Pool<'s>,
    options: ChunkOptions,
    /// Schema and channel records, in id order, repeated in the summary.
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    chunk_indexes: Vec<u8>,
    attachment_indexes: Vec<u8>,
    metadata_indexes: Vec<u8>,
    chunk_count: u32,
    attachment_count: u32,
    metadata_count: u32,
    /// Messages per channel id.
    channel_counts: BTreeMap<u16, u64>,
    bounds: Option<(u64, u64)>,
    open: OpenChunk,
    /// Chunks handed to the pool and not yet written, oldest first.
    sealed: VecDeque<SealedChunk>,
    /// Uncompressed buffers handed back by the pool, for the next chunks.
    spare: Vec<Vec<u8>>,
}

impl<'p, 's, W: Write> RecordWriter<'p, 's, W> {
    /// Starts the file: magic and header record (`profile`, `library`).
    pub fn new(
        out: W,
        pool: &'p mut Pool<'s>,
        options: ChunkOptions,
        profile: &str,
        library: &str,
    ) -> io::Result<Self> {
        let mut w = RecordWriter {
            out: Counted { out, pos: 0, data_crc: Some(crc32fast::Hasher::new()) },
            pool,
            options,
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            chunk_count: 0,
            attachment_count: 0,
            metadata_count: 0,
            channel_counts: BTreeMap::new(),
            bounds: None,
            open: OpenChunk::default(),
            sealed: VecDeque::new(),
            spare: Vec::new(),
        };
        w.out.put(mcap::MAGIC)?;
        let mut body = Vec::new();
        body.str(profile);
        body.str(library);
        w.out.put(&record(op::HEADER, &body))?;
        Ok(w)
    }

    /// Adds schema `id` (ids from 1, each once).
    pub fn schema(&mut self, id: u16, name: &str, encoding: &str, data: &[u8]) -> io::Result<()> {
        let mut body = Vec::with_capacity(16 + name.len() + data.len());
        body.u16(id);
        body.str(name);
        body.str(encoding);
        body.u32(data.len() as u32);
        body.extend_from_slice(data);
        let r = record(op::SCHEMA, &body);
        self.out.put(&r)?;
        self.schemas.push(r);
        Ok(())
    }

    /// Adds channel `id` on schema `schema_id`.
    pub fn channel(
        &mut self,
        id: u16,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        let mut body = Vec::new();
        body.u16(id);
        body.u16(schema_id);
        body.str(topic);
        body.str(message_encoding);
        body.str_map(metadata);
        let r = record(op::CHANNEL, &body);
        self.out.put(&r)?;
        self.channels.push(r);
        Ok(())
    }

    /// Writes a metadata record (before any message: between chunks is allowed, but ours are
    /// written first) and indexes it.
    pub fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> io::Result<()> {
        let mut body = Vec::new();
        body.str(name);
        body.str_map(map);
        let r = record(op::METADATA, &body);
        let offset = self.out.pos;
        self.out.put(&r)?;
        let mut index = Vec::new();
        index.u64(offset);
        index.u64(r.len() as u64);
        index.str(name);
        self.metadata_indexes.extend_from_slice(&record(op::METADATA_INDEX, &index));
        self.metadata_count += 1;
        Ok(())
    }

    /// Appends a message record to the open chunk, its data appended by `data` (encoded in
    /// place: no copy of the message), and seals the chunk once it is full.
    pub fn message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: impl FnOnce(&mut Vec<u8>),
    ) -> io::Result<()> {
        let c = &mut self.open;
        if c.records.capacity() == 0 {
            c.records = self.spare.pop().unwrap_or_default();
            c.records.reserve(self.options.chunk_size + self.options.chunk_size / 8);
        }
        let at = c.records.len();
        c.indexes.entry(channel_id).or_default().push((log_time, at as u64));
        c.records.u8(op::MESSAGE);
        c.records.u64(0);
        c.records.u16(channel_id);
        c.records.u32(sequence);
        c.records.u64(log_time);
        c.records.u64(publish_time);
        data(&mut c.records);
        let len = (c.records.len() - at - 9) as u64;
        c.records[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
        c.bounds = Some(c.bounds.map_or((log_time, log_time), |(s, e)| (s.min(log_time), e.max(log_time))));
        self.bounds = Some(self.bounds.map_or((log_time, log_time), |(s, e)| (s.min(log_time), e.max(log_time))));
        *self.channel_counts.entry(channel_id).or_insert(0) += 1;
        if c.records.len() >= self.options.chunk_size {
            self.seal()?;
        }
        Ok(())
    }

    /// Hands the open chunk to the pool; writes the oldest one if the pool gives it back.
    fn seal(&mut self) -> io::Result<()> {
        let c = std::mem::take(&mut self.open);
        if c.records.is_empty() {
            if c.records.capacity() > 0 {
                self.spare.push(c.records);
            }
            return Ok(());
        }
        let (start, end) = c.bounds.unwrap_or((0, 0));
        self.sealed.push_back(SealedChunk {
            start,
            end,
            uncompressed_size: c.records.len() as u64,
            indexes: c.indexes,
        });
        match self.pool.submit(c.records) {
            Some(done) => self.write_chunk(done?),
            None => Ok(()),
        }
    }

    /// Writes the oldest sealed chunk (compressed: `done`), its message indexes, and indexes it.
    fn write_chunk(&mut self, done: Compressed) -> io::Result<()> {
        let Some(chunk) = self.sealed.pop_front() else {
            return Err(io::Error::other("a compressed chunk came back that was never sealed"));
        };
        let Compressed { data, uncompressed_crc, mut input } = done;
        input.clear();
        self.spare.push(input);

        let chunk_start = self.out.pos;
        let mut head = Vec::with_capacity(64);
        head.u64(chunk.start);
        head.u64(chunk.end);
        head.u64(chunk.uncompressed_size);
        head.u32(uncompressed_crc);
        head.str("zstd");
        head.u64(data.len() as u64);
        let mut prefix = Vec::with_capacity(9 + head.len());
        prefix.u8(op::CHUNK);
        prefix.u64((head.len() + data.len()) as u64);
        prefix.extend_from_slice(&head);
        self.out.put(&prefix)?;
        self.out.put(&data)?;
        let chunk_length = self.out.pos - chunk_start;

        let index_start = self.out.pos;
        let mut offsets = BTreeMap::new();
        let mut indexes = Vec::new();
        for (id, entries) in &chunk.indexes {
            offsets.insert(*id, index_start + indexes.len() as u64);
            let mut body = Vec::with_capacity(6 + 16 * entries.len());
            body.u16(*id);
            body.u32((entries.len() * 16) as u32);
            for (t, at) in entries {
                body.u64(*t);
                body.u64(*at);
            }
            indexes.extend_from_slice(&record(op::MESSAGE_INDEX, &body));
        }
        self.out.put(&indexes)?;

        let mut body = Vec::new();
        body.u64(chunk.start);
        body.u64(chunk.end);
        body.u64(chunk_start);
        body.u64(chunk_length);
        body.int_map(&offsets);
        body.u64(indexes.len() as u64);
        body.str("zstd");
        body.u64(data.len() as u64);
        body.u64(chunk.uncompressed_size);
        self.chunk_indexes.extend_from_slice(&record(op::CHUNK_INDEX, &body));
        self.chunk_count += 1;
        Ok(())
    }

    /// Seals the open chunk and writes every chunk still with the pool.
    fn flush_chunks(&mut self) -> io::Result<()> {
        self.seal()?;
        while let Some(done) = self.pool.next() {
            self.write_chunk(done?)?;
        }
        Ok(())
    }

    /// Writes an attachment (after every message) and indexes it.
    pub fn attachment(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> io::Result<()> {
        self.flush_chunks()?;
        let mut body = Vec::with_capacity(40 + name.len() + media_type.len() + data.len());
        body.u64(log_time);
        body.u64(create_time);
        body.str(name);
        body.str(media_type);
        body.u64(data.len() as u64);
        body.extend_from_slice(data);
        let crc = crc32fast::hash(&body);
        body.u32(crc);
        let r = record(op::ATTACHMENT, &body);
        let offset = self.out.pos;
        self.out.put(&r)?;
        let mut index = Vec::new();
        index.u64(offset);
        index.u64(r.len() as u64);
        index.u64(log_time);
        index.u64(create_time);
        index.u64(data.len() as u64);
        index.str(name);
        index.str(media_type);
        self.attachment_indexes.extend_from_slice(&record(op::ATTACHMENT_INDEX, &index));
        self.attachment_count += 1;
        Ok(())
    }

    /// Ends the data section and writes the summary section, footer and closing magic. Returns
    /// the sink and the number of bytes written.
    pub fn finish(mut self) -> io::Result<(W, u64)> {
        self.flush_chunks()?;
        let data_crc = self.out.data_crc.take().map_or(0, |h| h.finalize());
        let mut body = Vec::new();
        body.u32(data_crc);
        self.out.put(&record(op::DATA_END, &body))?;

        let summary_start = self.out.pos;
        let mut summary = Vec::new();
        let mut offsets = Vec::new();
        let mut group = |summary: &mut Vec<u8>, opcode: u8, bytes: &[u8]| {
            if !bytes.is_empty() {
                let mut o = Vec::new();
                o.u8(opcode);
                o.u64(summary_start + summary.len() as u64);
                o.u64(bytes.len() as u64);
                offsets.extend_from_slice(&record(op::SUMMARY_OFFSET, &o));
                summary.extend_from_slice(bytes);
            }
        };
        group(&mut summary, op::SCHEMA, &self.schemas.concat());
        group(&mut summary, op::CHANNEL, &self.channels.concat());
        let mut stats = Vec::new();
        let (start, end) = self.bounds.unwrap_or((0, 0));
        stats.u64(self.channel_counts.values().sum());
        stats.u16(self.schemas.len() as u16);
        stats.u32(self.channels.len() as u32);
        stats.u32(self.attachment_count);
        stats.u32(self.metadata_count);
        stats.u32(self.chunk_count);
        stats.u64(start);
        stats.u64(end);
        stats.int_map(&self.channel_counts);
        group(&mut summary, op::STATISTICS, &record(op::STATISTICS, &stats));
        group(&mut summary, op::CHUNK_INDEX, &self.chunk_indexes);
        group(&mut summary, op::ATTACHMENT_INDEX, &self.attachment_indexes);
        group(&mut summary, op::METADATA_INDEX, &self.metadata_indexes);
        let summary_offset_start = summary_start + summary.len() as u64;
        summary.extend_from_slice(&offsets);
        // The footer; the summary CRC covers the summary section and the footer up to the CRC.
        summary.u8(op::FOOTER);
        summary.u64(20);
        summary.u64(summary_start);
        summary.u64(summary_offset_start);
        let crc = crc32fast::hash(&summary);
        summary.u32(crc);
        summary.extend_from_slice(mcap::MAGIC);
        self.out.put(&summary)?;
        Ok((self.out.out, self.out.pos))
    }
}
