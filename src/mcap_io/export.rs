//! One topic of an MCAP file as CSV, for spreadsheets, MATLAB and tests.
//!
//! Works on any protobuf channel, decoding with the schema stored in the file. The first column is
//! `time_s`, seconds from the session start (from the `/session` record, else the topic's first
//! message). Then one column per scalar field, named by its dotted path. Repeated messages are keyed by their unique
//! `key` (`left/thigh/GMAX.value`), else their `name` (`LASI.x`, `LASI.valid`, …), else their
//! `model`, other repeated items by index; a label met twice in one message gets `#2`, … so no
//! value is lost to another's column. Packed blocks (a message with a `sample_rate` and repeated numeric fields, such as
//! `/forceplate/<n>` and `/analog/<name>`) are unpacked into one row per sample. Invalid values
//! (NaN) are empty cells; booleans are 1/0.

use std::collections::HashMap;
use std::io::Write;

use prost_reflect::{DescriptorPool, DynamicMessage, Kind, MessageDescriptor, ReflectMessage, Value};

use super::McapIoError;

/// How many rows and columns were written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExportSummary {
    pub rows: usize,
    pub columns: usize,
}

#[derive(Default)]
struct Table {
    columns: Vec<String>,
    index: HashMap<String, usize>,
    rows: Vec<(f64, Vec<(usize, String)>)>,
}

impl Table {
    fn column(&mut self, name: &str) -> usize {
        if let Some(&i) = self.index.get(name) {
            return i;
        }
        self.columns.push(name.to_string());
        self.index.insert(name.to_string(), self.columns.len() - 1);
        self.columns.len() - 1
    }
}

fn cell(v: &Value) -> Option<String> {
    Some(match v {
        Value::Bool(b) => if *b { "1" } else { "0" }.to_string(),
        Value::I32(x) => x.to_string(),
        Value::I64(x) => x.to_string(),
        Value::U32(x) => x.to_string(),
        Value::U64(x) => x.to_string(),
        Value::F32(x) if x.is_nan() => String::new(),
        Value::F32(x) => x.to_string(),
        Value::F64(x) if x.is_nan() => String::new(),
        Value::F64(x) => x.to_string(),
        Value::String(s) => s.clone(),
        Value::EnumNumber(n) => n.to_string(),
        Value::Bytes(b) => format!("<{} bytes>", b.len()),
        Value::Message(_) | Value::List(_) | Value::Map(_) => return None,
    })
}

fn is_scalar_kind(k: &Kind) -> bool {
    !matches!(k, Kind::Message(_))
}

/// Fields that name a repeated message item, by priority: the unique key of a muscle
/// (`left/thigh/GMAX`), then a name (`LASI`), then a model (`coordination_control`).
const ITEM_KEY_FIELDS: [&str; 3] = ["key", "name", "model"];

/// The label of a repeated item and the field it came from: its first non-empty
/// [`ITEM_KEY_FIELDS`] field, if any.
fn item_label(m: &DynamicMessage) -> Option<(String, &'static str)> {
    ITEM_KEY_FIELDS.iter().find_map(|f| match m.get_field_by_name(f).as_deref() {
        Some(Value::String(n)) if !n.is_empty() => Some((n.clone(), *f)),
        _ => None,
    })
}

/// Flattens `msg` into `(column path, cell)` pairs.
///
/// A repeated message item is keyed by its [`item_label`] (its `key`, else `name`, else
/// `model`), else by its index. Labels are made unique within the message: a label met again
/// (two markers of one name, or the same name in two lists) gets `#2`, `#3`, … so that no value
/// overwrites another's column.
fn flatten(msg: &DynamicMessage, prefix: &str, top: bool, out: &mut Vec<(String, String)>) {
    let mut seen: HashMap<String, usize> = HashMap::new();
    for fd in msg.descriptor().fields() {
        let name = fd.name();
        if top && name == "time_s" {
            continue;
        }
        let path = format!("{prefix}{name}");
        let value = msg.get_field(&fd);
        if fd.is_map() {
            if let Value::Map(map) = value.as_ref() {
                let mut entries: Vec<_> = map.iter().collect();
                entries.sort_by(|a, b| a.0.cmp(b.0));
                for (k, v) in entries {
                    let key = format!("{path}.{}", map_key(k));
                    match v {
                        Value::Message(m) => flatten(m, &format!("{key}."), false, out),
                        other => {
                            if let Some(c) = cell(other) {
                                out.push((key, c));
                            }
                        }
                    }
                }
            }
        } else if fd.is_list() {
            if let Value::List(items) = value.as_ref() {
                for (i, item) in items.iter().enumerate() {
                    match item {
                        Value::Message(m) => {
                            let (label, skip) = match item_label(m) {
                                Some((n, field)) => (format!("{prefix}{n}"), Some(field)),
                                None => (format!("{path}.{i}"), None),
                            };
                            let count = seen.entry(label.clone()).or_insert(0);
                            *count += 1;
                            let key = if *count == 1 { format!("{label}.") } else { format!("{label}#{count}.") };
                            flatten_item(m, &key, skip, out);
                        }
                        other => {
                            if let Some(c) = cell(other) {
                                out.push((format!("{path}.{i}"), c));
                            }
                        }
                    }
                }
            }
        } else if let Value::Message(m) = value.as_ref() {
            if msg.has_field(&fd) {
                flatten(m, &format!("{path}."), false, out);
            }
        } else if let Some(c) = cell(value.as_ref()) {
            out.push((path, c));
        }
    }
}

/// Like [`flatten`], skipping the field used as the item's label.
fn flatten_item(msg: &DynamicMessage, prefix: &str, skip: Option<&str>, out: &mut Vec<(String, String)>) {
    let start = out.len();
    flatten(msg, prefix, false, out);
    let Some(skip) = skip else { return };
    let name_col = format!("{prefix}{skip}");
    let mut k = start;
    while k < out.len() {
        if out[k].0 == name_col {
            out.remove(k);
        } else {
            k += 1;
        }
    }
}

fn map_key(k: &prost_reflect::MapKey) -> String {
    use prost_reflect::MapKey;
    match k {
        MapKey::Bool(b) => b.to_string(),
        MapKey::I32(x) => x.to_string(),
        MapKey::I64(x) => x.to_string(),
        MapKey::U32(x) => x.to_string(),
        MapKey::U64(x) => x.to_string(),
        MapKey::String(s) => s.clone(),
    }
}

/// A block message: a numeric `sample_rate` field and at least one repeated scalar field.
fn block_fields(desc: &MessageDescriptor) -> Option<Vec<prost_reflect::FieldDescriptor>> {
    let rate = desc.get_field_by_name("sample_rate")?;
    if !matches!(rate.kind(), Kind::Double | Kind::Float) || rate.is_list() {
        return None;
    }
    let fields: Vec<_> = desc.fields().filter(|f| f.is_list() && !f.is_map() && is_scalar_kind(&f.kind())).collect();
    (!fields.is_empty()).then_some(fields)
}

/// The session start (ns) from the `session` metadata record, if the file has one.
pub fn session_start(bytes: &[u8], summary: &mcap::Summary) -> Option<u64> {
    let index = summary.metadata_indexes.iter().find(|m| m.name == "session")?;
    let record = super::read::metadata(bytes, index).ok()?;
    record.metadata.get("start_time_ns")?.parse().ok()
}

/// Writes `topic` of the MCAP file in `bytes` as CSV to `out`.
pub fn export_topic<W: Write>(bytes: &[u8], topic: &str, out: W) -> Result<ExportSummary, McapIoError> {
    let summary = super::read::summary(bytes)?.ok_or_else(|| McapIoError::Invalid {
        path: None,
        what: "no summary section (file not finished, or written without indexes)".to_string(),
    })?;
    let channel = summary.channels.values().find(|c| c.topic == topic).ok_or_else(|| {
        let mut topics: Vec<_> = summary.channels.values().map(|c| c.topic.clone()).collect();
        topics.sort();
        McapIoError::Invalid { path: None, what: format!("no topic {topic}; topics: {}", topics.join(", ")) }
    })?;
    let schema = channel
        .schema
        .as_ref()
        .ok_or_else(|| McapIoError::Invalid { path: None, what: format!("topic {topic} has no schema") })?;
    if schema.encoding != "protobuf" {
        return Err(McapIoError::Invalid {
            path: None,
            what: format!("topic {topic}: schema encoding {} is not protobuf", schema.encoding),
        });
    }
    let pool =
        DescriptorPool::decode(schema.data.as_ref()).map_err(|e| McapIoError::Schema(format!("topic {topic}: {e}")))?;
    let desc = pool
        .get_message_by_name(&schema.name)
        .ok_or_else(|| McapIoError::Schema(format!("topic {topic}: {} not in its schema", schema.name)))?;
    let block = block_fields(&desc);

    let start = session_start(bytes, &summary);
    let mut table = Table::default();
    let mut first_time = None;
    let mut index = 0u64;
    for msg in super::read::messages(bytes) {
        let msg = msg?;
        if msg.channel.id != channel.id {
            continue;
        }
        let decoded = DynamicMessage::decode(desc.clone(), msg.data.as_ref()).map_err(|e| McapIoError::Decode {
            path: None,
            topic: topic.to_string(),
            index,
            what: e.to_string(),
        })?;
        index += 1;
        let t0 = *first_time.get_or_insert(msg.log_time);
        let base = start.unwrap_or(t0);
        // Times in integer nanoseconds first, so that printed times are the exact decimals.
        let t_ns = msg.log_time as i128 - base as i128;
        let t = t_ns as f64 / 1e9;
        match &block {
            Some(fields) => {
                let rate = match decoded.get_field_by_name("sample_rate").as_deref() {
                    Some(Value::F64(r)) => *r,
                    Some(Value::F32(r)) => f64::from(*r),
                    _ => 0.0,
                };
                let lists: Vec<(usize, Vec<Value>)> = fields
                    .iter()
                    .map(|f| {
                        let col = table.column(f.name());
                        let items = match decoded.get_field(f).as_ref() {
                            Value::List(v) => v.clone(),
                            _ => Vec::new(),
                        };
                        (col, items)
                    })
                    .collect();
                let n = lists.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
                for k in 0..n {
                    let offset = if rate > 0.0 { (k as f64 * 1e9 / rate).round() as i128 } else { 0 };
                    let time = (t_ns + offset) as f64 / 1e9;
                    let cells = lists.iter().filter_map(|(c, v)| v.get(k).and_then(cell).map(|s| (*c, s))).collect();
                    table.rows.push((time, cells));
                }
            }
            None => {
                let mut pairs = Vec::new();
                flatten(&decoded, "", true, &mut pairs);
                let cells = pairs.into_iter().map(|(k, v)| (table.column(&k), v)).collect();
                table.rows.push((t, cells));
            }
        }
    }

    let io = |e: std::io::Error| McapIoError::Invalid { path: None, what: format!("writing CSV: {e}") };
    let mut w = csv::Writer::from_writer(out);
    let mut header = vec!["time_s".to_string()];
    header.extend(table.columns.iter().cloned());
    w.write_record(&header).map_err(|e| io(e.into()))?;
    let mut row = vec![String::new(); header.len()];
    for (time, cells) in &table.rows {
        row.iter_mut().for_each(String::clear);
        row[0] = format!("{time}");
        for (c, v) in cells {
            row[c + 1].clone_from(v);
        }
        w.write_record(&row).map_err(|e| io(e.into()))?;
    }
    w.flush().map_err(io)?;
    Ok(ExportSummary { rows: table.rows.len(), columns: header.len() })
}
