//! Our own chunk compression (issue #19) changes how messages are chunked and compressed, never a
//! message: on real recordings, raw (`import`) and derived (`process`) files written by the new
//! writer and by the old one (the mcap crate's writer, `mcap_io::crate_writer`) hold the same
//! schemas, channels, metadata, attachments, statistics and messages (channel, sequence, log and
//! publish time, bytes) in the same order, and decode to the same session; the files themselves
//! differ (chunks). The new writer's bytes do not depend on its thread count.

use std::collections::BTreeMap;
use std::path::Path;

use biomcap::mcap_io::crate_writer::with_old_writer;
use biomcap::process::process_bytes;

use super::common;

/// Every message in file order: channel id, sequence, log time, publish time, bytes.
type Message = (u16, u32, u64, u64, Vec<u8>);

/// Statistics other than the chunk count: messages, schemas, channels, attachments, metadata
/// records, first and last log time, messages per channel.
type Statistics = (u64, u16, u32, u32, u32, u64, u64, BTreeMap<u16, u64>);

/// What a file holds besides its chunking: schemas, channels, metadata records, attachments,
/// statistics, messages.
#[derive(Debug, PartialEq)]
struct Contents {
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, (String, u16, String, BTreeMap<String, String>)>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    attachments: Vec<(String, String, u64, u64, Vec<u8>)>,
    statistics: Option<Statistics>,
    messages: Vec<Message>,
}

fn contents(bytes: &[u8]) -> (Contents, usize) {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let schemas =
        summary.schemas.iter().map(|(id, s)| (*id, (s.name.clone(), s.encoding.clone(), s.data.to_vec()))).collect();
    let channels = summary
        .channels
        .iter()
        .map(|(id, c)| {
            let schema = c.schema.as_ref().map_or(0, |s| s.id);
            (*id, (c.topic.clone(), schema, c.message_encoding.clone(), c.metadata.clone()))
        })
        .collect();
    let metadata = summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(bytes, i).unwrap();
            (m.name, m.metadata)
        })
        .collect();
    let attachments = summary
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(bytes, i).unwrap();
            (a.name, a.media_type, a.log_time, a.create_time, a.data.to_vec())
        })
        .collect();
    let statistics = summary.stats.as_ref().map(|s| {
        let counts = (s.message_count, s.schema_count, s.channel_count, s.attachment_count, s.metadata_count);
        (
            counts.0,
            counts.1,
            counts.2,
            counts.3,
            counts.4,
            s.message_start_time,
            s.message_end_time,
            s.channel_message_counts.clone(),
        )
    });
    let messages = mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.id, m.sequence, m.log_time, m.publish_time, m.data.to_vec())
        })
        .collect();
    (Contents { schemas, channels, metadata, attachments, statistics, messages }, summary.chunk_indexes.len())
}

/// Checks that `new` and `old` hold the same contents, in different chunks; returns the number
/// of messages and chunks (new, old).
fn same_but_chunks(what: &str, new: &[u8], old: &[u8]) -> (usize, usize, usize) {
    let ((a, chunks_new), (b, chunks_old)) = (contents(new), contents(old));
    assert!(a.messages.len() > 100, "{what}: {} messages", a.messages.len());
    assert_eq!(a.schemas, b.schemas, "{what}: schemas");
    assert_eq!(a.channels, b.channels, "{what}: channels");
    assert_eq!(a.metadata, b.metadata, "{what}: metadata");
    assert!(a.attachments == b.attachments, "{what}: attachments");
    assert!(a.statistics.is_some(), "{what}: no statistics");
    assert_eq!(a.statistics, b.statistics, "{what}: statistics");
    assert_eq!(a.messages.len(), b.messages.len(), "{what}: message count");
    for (i, (p, q)) in a.messages.iter().zip(&b.messages).enumerate() {
        assert!(p == q, "{what}: message {i} differs");
    }
    assert!(new != old, "{what}: the files should differ in their chunks");
    (a.messages.len(), chunks_new, chunks_old)
}

fn import(rel: &str, out: &Path, attach: bool) -> biomcap::session::Session {
    let input = common::data(rel);
    let session = biomcap::import::import_path(&input, &biomcap::import::ImportOptions::default()).unwrap();
    let attachments = if attach {
        vec![biomcap::mcap_io::Attachment {
            name: "source.c3d".into(),
            media_type: "application/x-c3d".into(),
            data: std::fs::read(&input).unwrap(),
        }]
    } else {
        Vec::new()
    };
    biomcap::mcap_io::write_session(&session, out, attachments).unwrap();
    session
}

#[test]
fn new_and_old_writer_hold_the_same_messages_on_real_files() {
    let dir = tempfile::tempdir().unwrap();
    let config = biomcap::pipeline::Config::default();
    let registry = biomcap::stages::registry();
    let files = [
        "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d",
        "gait/biomechzoo/HC030A/Turn/HC030A22.c3d",
        "gait/biomechzoo/HC036A/Straight/HC036A10.c3d",
        "gait/opensim-core/walking5.c3d",
        "gait/schreiber-moissenet-2019/2014001/2014001_C4_05.c3d",
    ];
    for (k, rel) in files.iter().enumerate() {
        let (raw_new, raw_old) = (dir.path().join("new.mcap"), dir.path().join("old.mcap"));
        let attach = k == 0;
        import(rel, &raw_new, attach);
        with_old_writer(|| import(rel, &raw_old, attach));
        let (x, y) = (std::fs::read(&raw_new).unwrap(), std::fs::read(&raw_old).unwrap());
        let (n, cn, co) = same_but_chunks(&format!("{rel} (import)"), &x, &y);
        // Decoded: the same session from both.
        let (sx, sy) = (biomcap::load_bytes(&x).unwrap().session, biomcap::load_bytes(&y).unwrap().session);
        assert!(format!("{sx:?}") == format!("{sy:?}"), "{rel}: decoded sessions differ");
        println!("{rel} import: {n} messages; {} / {} bytes, {cn} / {co} chunks (new / old)", x.len(), y.len());

        // Derived from the same raw file, written both ways.
        let (der_new, der_old) = (dir.path().join("new.derived.mcap"), dir.path().join("old.derived.mcap"));
        process_bytes(&x, &raw_new, &der_new, &config, &registry).unwrap();
        with_old_writer(|| process_bytes(&x, &raw_new, &der_old, &config, &registry)).unwrap();
        let (x, y) = (std::fs::read(&der_new).unwrap(), std::fs::read(&der_old).unwrap());
        let (n, cn, co) = same_but_chunks(&format!("{rel} (process)"), &x, &y);
        println!("{rel} process: {n} messages; {} / {} bytes, {cn} / {co} chunks (new / old)", x.len(), y.len());
    }
}

/// The largest gait recording written with 1, 2, 3 and 4 compressing threads: the same bytes,
/// in many chunks.
#[test]
fn same_bytes_with_any_thread_count_on_a_real_file() {
    use biomcap::mcap_io::writer::{CHUNK_OPTIONS, FileContents, write_to_with};
    let input = common::data("gait/biomechzoo/HC030A/Turn/HC030A22.c3d");
    let session = biomcap::import::import_path(&input, &biomcap::import::ImportOptions::default()).unwrap();
    let raw = biomcap::mcap_io::RawChannels::new(&session);
    let contents = FileContents { start_time_ns: session.meta.start_time_ns, ..FileContents::default() };
    let write = |threads| {
        let mut out = std::io::Cursor::new(Vec::new());
        write_to_with(&mut out, &raw.sources(), &contents, threads, CHUNK_OPTIONS).unwrap();
        out.into_inner()
    };
    let one = write(1);
    let chunks = mcap::Summary::read(&one).unwrap().unwrap().chunk_indexes.len();
    assert!(chunks >= 4, "{chunks} chunks");
    for threads in [2, 3, 4] {
        assert!(write(threads) == one, "{threads} threads");
    }
    println!("HC030A22: {} bytes in {chunks} chunks, identical with 1–4 threads", one.len());
}
