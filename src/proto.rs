//! Generated protobuf types (package `biomcap.v1`) and the descriptor pool of our schemas.

#![allow(clippy::all, missing_docs)]

pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/biomcap.v1.rs"));
}

/// The encoded FileDescriptorSet of every `.proto` under `schemas/`.
pub const DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/biomcap_descriptor.bin"));
