//! Bounded reading of MCAP bytes: every length the file states is held against what the file
//! can hold before anything is allocated for it.
//!
//! The mcap crate's [`mcap::MessageStream`] reads records inside chunks with no record-length
//! limit, so one flipped byte in a record length made it allocate (and zero) gigabytes, or abort
//! with "memory allocation of N bytes failed", or index past a buffer. Its own sans-io reader
//! takes a limit ([`LinearReaderOptions::with_record_length_limit`]); this module drives it over
//! the file's bytes with the limit set from the file's size, and checks index records before
//! slicing with them. Everything in `mcap_io` that reads messages goes through [`messages`].

use mcap::McapError;
use mcap::records::MetadataIndex;
use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};

/// The largest record (or message inside a chunk) we accept from a file of `file_len` bytes.
///
/// A record outside a chunk cannot be longer than the file. A message inside a compressed chunk
/// can in principle be longer than its compressed bytes, but biomcap writes its samples in
/// blocks (a few kB each), so no message of ours comes near the file's own size; the 1 MiB floor
/// keeps tiny files readable. Memory is then bounded by a small multiple of the file size
/// whatever the lengths in it say.
pub fn record_length_limit(file_len: usize) -> usize {
    file_len.max(1 << 20)
}

/// Messages of an MCAP file in file order, each linked to its channel, read with a record-length
/// limit ([`record_length_limit`]). Ends after the first error.
pub struct Messages<'a> {
    rest: &'a [u8],
    reader: MessageReader,
}

/// Iterates over the messages of `bytes` (see [`Messages`]).
pub fn messages(bytes: &[u8]) -> Messages<'_> {
    let options = LinearReaderOptions::default().with_record_length_limit(record_length_limit(bytes.len()));
    Messages { rest: bytes, reader: MessageReader::new_with_options(options) }
}

impl Iterator for Messages<'_> {
    type Item = Result<mcap::Message<'static>, McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.reader.next_event()? {
                Ok(MessageReadEvent::ReadRequest(need)) => {
                    // Never more than the file still holds: the request is sized by a length
                    // from the file, and the buffer is allocated for what we hand over.
                    let n = need.min(self.rest.len());
                    let (now, later) = self.rest.split_at(n);
                    self.reader.insert(n).copy_from_slice(now);
                    self.reader.notify_read(n);
                    self.rest = later;
                }
                Ok(MessageReadEvent::Message(m)) => return Some(Ok(m)),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// The summary section of `bytes`, if it has one (lengths bounded by the file size).
pub fn summary(bytes: &[u8]) -> Result<Option<mcap::Summary>, McapError> {
    mcap::Summary::read(bytes)
}

/// The metadata record a metadata index points at, with the index checked against the file
/// first (the crate's own [`mcap::read::metadata`] adds offset and length unchecked, and
/// slices with a wrapped sum).
pub fn metadata(bytes: &[u8], index: &MetadataIndex) -> Result<mcap::records::Metadata, McapError> {
    let end = index.offset.checked_add(index.length).ok_or(McapError::BadIndex)?;
    if index.offset > end || end > bytes.len() as u64 {
        return Err(McapError::BadIndex);
    }
    mcap::read::metadata(bytes, index)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small valid file: one channel, `n` messages of `size` bytes, zstd chunks.
    fn file(n: usize, size: usize) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w =
                mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).create(&mut out).expect("writer");
            let ch = w.add_channel(0, "/t", "raw", &Default::default()).expect("channel");
            for i in 0..n {
                let data = vec![(i % 251) as u8; size];
                w.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: ch,
                        sequence: i as u32,
                        log_time: i as u64,
                        publish_time: 0,
                    },
                    &data,
                )
                .expect("message");
            }
            w.finish().expect("finish");
        }
        out.into_inner()
    }

    #[test]
    fn reads_every_message_of_a_valid_file() {
        let bytes = file(50, 300);
        let got: Vec<_> = messages(&bytes).collect::<Result<_, _>>().expect("valid file");
        assert_eq!(got.len(), 50);
        assert!(got.iter().enumerate().all(|(i, m)| m.data.len() == 300 && m.data[0] == (i % 251) as u8));
    }

    #[test]
    fn a_huge_length_inside_a_chunk_is_an_error_not_an_allocation() {
        // An uncompressed chunk, so the message record's length field sits in the file as is.
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new().compression(None).create(&mut out).expect("writer");
            let ch = w.add_channel(0, "/t", "raw", &Default::default()).expect("channel");
            w.write_to_known_channel(
                &mcap::records::MessageHeader { channel_id: ch, sequence: 0, log_time: 0, publish_time: 0 },
                b"0123456789abcdef",
            )
            .expect("message");
            w.finish().expect("finish");
        }
        let mut bytes = out.into_inner();
        // The message record: opcode 0x05, then its u64 length (2+4+8+8 header + 16 data = 38).
        let at = bytes.windows(9).position(|w| w[0] == 0x05 && w[1..] == 38u64.to_le_bytes()).expect("message record");
        for huge in [u64::MAX, 1 << 40, 0x7fff_ffff] {
            let mut b = bytes.clone();
            b[at + 1..at + 9].copy_from_slice(&huge.to_le_bytes());
            let r: Result<Vec<_>, _> = messages(&b).collect();
            assert!(r.is_err(), "length {huge:#x} accepted");
        }
        bytes.truncate(at + 20);
        assert!(messages(&bytes).collect::<Result<Vec<_>, _>>().is_err());
    }

    #[test]
    fn a_metadata_index_past_the_file_is_an_error() {
        let bytes = file(1, 10);
        let index = MetadataIndex { offset: u64::MAX - 2, length: 10, name: "session".to_string() };
        assert!(matches!(metadata(&bytes, &index), Err(McapError::BadIndex)));
        let index = MetadataIndex { offset: 8, length: bytes.len() as u64, name: "session".to_string() };
        assert!(matches!(metadata(&bytes, &index), Err(McapError::BadIndex)));
    }
}
