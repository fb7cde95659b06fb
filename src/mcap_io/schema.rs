//! Schema records: for a protobuf message, the FileDescriptorSet holding its file and every
//! transitive import, dependencies first, without source info (what `protoc --include_imports`
//! writes), so any MCAP reader can decode the message from the file alone.

use std::collections::HashSet;

use prost::Message as _;
use prost_reflect::{DescriptorPool, FileDescriptor};

use super::McapIoError;

/// Our message descriptors, from the FileDescriptorSet compiled by `build.rs`.
#[derive(Debug, Clone)]
pub struct SchemaRegistry {
    pool: DescriptorPool,
}

impl SchemaRegistry {
    /// The registry of every `biomcap.v1` message.
    pub fn biomcap() -> Result<Self, McapIoError> {
        let pool = DescriptorPool::decode(crate::proto::DESCRIPTOR_SET)
            .map_err(|e| McapIoError::Schema(format!("embedded descriptor set: {e}")))?;
        Ok(Self { pool })
    }

    /// Encoded FileDescriptorSet for the fully qualified message `name`.
    pub fn file_descriptor_set(&self, name: &str) -> Result<Vec<u8>, McapIoError> {
        let msg = self
            .pool
            .get_message_by_name(name)
            .ok_or_else(|| McapIoError::Schema(format!("unknown message type {name}")))?;
        let mut seen = HashSet::new();
        let mut files = Vec::new();
        collect(&msg.parent_file(), &mut seen, &mut files);
        Ok(prost_types::FileDescriptorSet { file: files }.encode_to_vec())
    }
}

/// Post-order walk: dependencies before the files that import them.
fn collect(file: &FileDescriptor, seen: &mut HashSet<String>, out: &mut Vec<prost_types::FileDescriptorProto>) {
    if !seen.insert(file.name().to_string()) {
        return;
    }
    for dep in file.dependencies() {
        collect(&dep, seen, out);
    }
    let mut proto = file.file_descriptor_proto().clone();
    proto.source_code_info = None;
    out.push(proto);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptor_set_has_imports_first() {
        let reg = SchemaRegistry::biomcap().unwrap();
        let bytes = reg.file_descriptor_set("biomcap.v1.ForcePlateFrame").unwrap();
        let fds = prost_types::FileDescriptorSet::decode(bytes.as_slice()).unwrap();
        let names: Vec<_> = fds.file.iter().map(|f| f.name().to_string()).collect();
        assert_eq!(names, ["biomcap/v1/common.proto", "biomcap/v1/forceplate.proto"]);
        assert!(fds.file.iter().all(|f| f.source_code_info.is_none()));
        // Decodable on its own.
        DescriptorPool::decode(bytes.as_slice()).unwrap();
    }
}
