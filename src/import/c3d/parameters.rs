//! The parameter section (FORMATS.md §1.3): groups and typed parameters, walked by their
//! `offsetToNext` fields with every read bounds-checked. Broken records end the walk with a
//! warning instead of failing the file, because real files carry broken sections (sample18,
//! badParameterOffset, mocap36).

use super::processor::Processor;

/// A parameter's values, as stored.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// Type −1: characters (strings are `dims[0]` bytes wide).
    Char(Vec<u8>),
    /// Type 1: unsigned bytes.
    Byte(Vec<u8>),
    /// Type 2: 16-bit integers (signedness is not stated by the file; see the accessors).
    Int(Vec<i16>),
    /// Type 4: 32-bit floats.
    Float(Vec<f32>),
}

/// One parameter record.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    /// Dimensions, first index fastest (column-major); empty for a scalar.
    pub dims: Vec<u8>,
    pub value: ParamValue,
    pub description: String,
    pub locked: bool,
}

/// One group with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Positive group id.
    pub id: u8,
    pub name: String,
    pub description: String,
    pub parameters: Vec<Parameter>,
}

/// All groups of a file. Parameters whose group record is missing are kept in a group named
/// `UNKNOWN<id>`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Parameters {
    pub groups: Vec<Group>,
}

/// Decodes fixed-width C3D text: UTF-8 when valid, else Latin-1; trailing spaces and NULs
/// trimmed (labels are space- or NUL-padded).
pub fn decode_text(bytes: &[u8]) -> String {
    let end = bytes.iter().rposition(|&b| b != b' ' && b != 0).map_or(0, |i| i + 1);
    let bytes = &bytes[..end];
    let s = match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| b as char).collect(),
    };
    // A NUL inside the string ends it (C writers).
    match s.find('\0') {
        Some(i) => s[..i].trim_end().to_string(),
        None => s,
    }
}

impl Parameter {
    /// Number of elements (product of dims; 1 for a scalar).
    pub fn len(&self) -> usize {
        match &self.value {
            ParamValue::Char(v) | ParamValue::Byte(v) => v.len(),
            ParamValue::Int(v) => v.len(),
            ParamValue::Float(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as strings: one per column of a 2-D char array, one for a 1-D array, none
    /// for a non-char parameter.
    pub fn strings(&self) -> Vec<String> {
        let ParamValue::Char(bytes) = &self.value else {
            return Vec::new();
        };
        match self.dims.first() {
            Some(&w) if self.dims.len() >= 2 && w > 0 => bytes.chunks(usize::from(w)).map(decode_text).collect(),
            Some(0) if self.dims.len() >= 2 => Vec::new(),
            _ => vec![decode_text(bytes)],
        }
    }

    /// First string (empty when none).
    pub fn string(&self) -> String {
        self.strings().into_iter().next().unwrap_or_default()
    }

    /// The values as f64 (int16 read signed, bytes unsigned); empty for char parameters.
    pub fn f64s(&self) -> Vec<f64> {
        match &self.value {
            ParamValue::Char(_) => Vec::new(),
            ParamValue::Byte(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ParamValue::Int(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ParamValue::Float(v) => v.iter().map(|&x| f64::from(x)).collect(),
        }
    }

    /// The values as counts: int16 read as u16 (FORMATS.md §1.3), floats rounded and clamped,
    /// negative or non-finite floats as 0.
    pub fn u16s(&self) -> Vec<u16> {
        match &self.value {
            ParamValue::Char(_) => Vec::new(),
            ParamValue::Byte(v) => v.iter().map(|&x| u16::from(x)).collect(),
            ParamValue::Int(v) => v.iter().map(|&x| x as u16).collect(),
            ParamValue::Float(v) => {
                v.iter().map(|&x| if x.is_finite() && x > 0.0 { x.round().min(65535.0) as u16 } else { 0 }).collect()
            }
        }
    }

    pub fn first_f64(&self) -> Option<f64> {
        self.f64s().first().copied()
    }

    pub fn first_u16(&self) -> Option<u16> {
        self.u16s().first().copied()
    }
}

impl Parameters {
    /// The group named `group` (case-insensitive).
    pub fn group(&self, group: &str) -> Option<&Group> {
        self.groups.iter().find(|g| g.name.eq_ignore_ascii_case(group))
    }

    /// Parameter `group:name` (case-insensitive).
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.group(group)?.parameters.iter().find(|p| p.name.eq_ignore_ascii_case(name))
    }

    /// Strings of `group:name`, then `name2`, `name3`, … concatenated (LABELS, LABELS2, …).
    pub fn strings_concat(&self, group: &str, name: &str) -> Vec<String> {
        let mut out = Vec::new();
        for p in self.series(group, name) {
            out.extend(p.strings());
        }
        out
    }

    /// Numbers of `group:name`, `name2`, … concatenated (SCALE, SCALE2, …).
    pub fn f64s_concat(&self, group: &str, name: &str) -> Vec<f64> {
        let mut out = Vec::new();
        for p in self.series(group, name) {
            out.extend(p.f64s());
        }
        out
    }

    /// `name`, `name2`, `name3`, … while present.
    pub fn series<'a>(&'a self, group: &str, name: &str) -> Vec<&'a Parameter> {
        let mut out = Vec::new();
        if let Some(p) = self.get(group, name) {
            out.push(p);
        }
        for k in 2..=64 {
            match self.get(group, &format!("{name}{k}")) {
                Some(p) => out.push(p),
                None => break,
            }
        }
        out
    }

    /// Walks the parameter section starting at byte `start` (the parameter header) with records
    /// allowed up to byte `end`. `declared_end` is where the declared parameter blocks end; records
    /// past it are read (parameterOverflow.c3d) with a warning.
    pub fn parse(
        bytes: &[u8],
        start: usize,
        end: usize,
        declared_end: usize,
        p: Processor,
        warnings: &mut Vec<String>,
    ) -> Parameters {
        let end = end.min(bytes.len());
        let mut groups: Vec<Group> = Vec::new();
        let mut orphans: Vec<(u8, Parameter)> = Vec::new();
        let mut pos = start + 4;
        let mut warned_overflow = false;
        while let Some(&[len_byte, id_byte]) = bytes.get(pos..pos + 2).filter(|_| pos + 2 <= end) {
            let name_len_raw = len_byte as i8;
            if name_len_raw == 0 {
                break;
            }
            let name_len = usize::from(name_len_raw.unsigned_abs());
            let id = id_byte as i8;
            let Some(name_bytes) = bytes.get(pos + 2..pos + 2 + name_len) else {
                warnings.push(format!("parameter section: record at byte {pos} runs past the file"));
                break;
            };
            let name = decode_text(name_bytes);
            if name.trim().is_empty() || !name_bytes.iter().all(|&b| (0x20..0x7F).contains(&b)) {
                warnings.push(format!(
                    "parameter section: record at byte {pos} has an invalid name; parameters after it are ignored"
                ));
                break;
            }
            let off_pos = pos + 2 + name_len;
            let Some(offset) = p.u16_at(bytes, off_pos) else {
                warnings.push(format!("parameter section: record {name} truncated"));
                break;
            };
            let body = off_pos + 2;
            let next = if offset == 0 { None } else { Some(off_pos + usize::from(offset)) };
            let record_end = next.filter(|&n| n <= end).unwrap_or(end);
            if !warned_overflow && pos >= declared_end {
                warnings.push(format!("parameter section: record {name} lies past the declared parameter blocks"));
                warned_overflow = true;
            }
            let natural_end;
            if id < 0 {
                let gid = id.unsigned_abs();
                let (description, nat) = read_description(bytes, body, record_end);
                natural_end = nat;
                if let Some(g) = groups.iter_mut().find(|g| g.id == gid) {
                    g.name = name.clone();
                    g.description = description;
                } else {
                    groups.push(Group { id: gid, name: name.clone(), description, parameters: Vec::new() });
                }
            } else if id > 0 {
                match read_parameter(bytes, body, record_end, p) {
                    Some((dims, value, description, nat)) => {
                        natural_end = nat;
                        let param =
                            Parameter { name: name.clone(), dims, value, description, locked: name_len_raw < 0 };
                        orphans.push((id as u8, param));
                    }
                    None => {
                        warnings.push(format!(
                            "parameter section: parameter {name} (group id {id}) is truncated or has an unknown type; skipped"
                        ));
                        natural_end = None;
                    }
                }
            } else {
                warnings.push(format!("parameter section: record {name} has group id 0; skipped"));
                natural_end = None;
            }
            match next {
                None => break,
                Some(n) if n > pos && n + 2 <= end => pos = n,
                Some(n) => {
                    // Bad offset: continue after the record's own contents if they look sane.
                    match natural_end.filter(|&e| e > pos && e + 2 <= end && Some(e) != Some(n)) {
                        Some(e) => {
                            warnings.push(format!(
                                "parameter section: record {name} has a bad offset (next record at byte {n}); continuing after its contents"
                            ));
                            pos = e;
                        }
                        None => {
                            if n + 2 > end && n > pos {
                                // The last record often points just past the section.
                                break;
                            }
                            warnings.push(format!(
                                "parameter section: record {name} has a bad offset; parameters after it are ignored"
                            ));
                            break;
                        }
                    }
                }
            }
        }
        for (gid, param) in orphans {
            match groups.iter_mut().find(|g| g.id == gid) {
                Some(g) => g.parameters.push(param),
                None => {
                    warnings.push(format!(
                        "parameter {} belongs to group id {gid}, which has no group record; kept under UNKNOWN{gid}",
                        param.name
                    ));
                    groups.push(Group {
                        id: gid,
                        name: format!("UNKNOWN{gid}"),
                        description: String::new(),
                        parameters: vec![param],
                    });
                }
            }
        }
        Parameters { groups }
    }
}

/// Reads `u8 len, text[len]` at `at`, bounded by `end`. Returns the text and the position after it.
fn read_description(bytes: &[u8], at: usize, end: usize) -> (String, Option<usize>) {
    let Some(&len) = bytes.get(at).filter(|_| at < end) else {
        return (String::new(), None);
    };
    let stop = at + 1 + usize::from(len);
    if stop > end {
        // mocap36: the length byte is missing; what follows is the next record.
        return (String::new(), None);
    }
    (bytes.get(at + 1..stop).map(decode_text).unwrap_or_default(), Some(stop))
}

type ParsedParameter = (Vec<u8>, ParamValue, String, Option<usize>);

fn read_parameter(bytes: &[u8], body: usize, end: usize, p: Processor) -> Option<ParsedParameter> {
    let type_code = *bytes.get(body)? as i8;
    let ndims = usize::from(*bytes.get(body + 1)?);
    let dims: Vec<u8> = bytes.get(body + 2..body + 2 + ndims)?.to_vec();
    // Checked: a corrupt record may claim up to 255 dimensions of 255.
    let count = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(usize::from(d)))?;
    let data_at = body + 2 + ndims;
    let elem = usize::from(type_code.unsigned_abs());
    let data_len = count.checked_mul(elem)?;
    let data_end = data_at.checked_add(data_len)?;
    if data_end > end.max(data_at) && data_end > bytes.len() {
        return None;
    }
    let data = bytes.get(data_at..data_end)?;
    let value = match type_code {
        -1 => ParamValue::Char(data.to_vec()),
        1 => ParamValue::Byte(data.to_vec()),
        2 => ParamValue::Int(data.chunks_exact(2).map(|c| p.i16([c[0], c[1]])).collect()),
        4 => ParamValue::Float(data.chunks_exact(4).map(|c| p.f32([c[0], c[1], c[2], c[3]])).collect()),
        _ => return None,
    };
    let (description, nat) = read_description(bytes, data_end, end.max(data_end));
    Some((dims, value, description, nat.or(Some(data_end))))
}
