//! Compiles `schemas/**/*.proto` with protox (no `protoc` needed): Rust types through prost-build,
//! and the FileDescriptorSet that the MCAP writer embeds in schema records.

use std::path::{Path, PathBuf};

fn protos(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let p = e.path();
        if p.is_dir() {
            protos(&p, out)?;
        } else if p.extension().is_some_and(|x| x == "proto") {
            out.push(p.strip_prefix("schemas").map(Path::to_path_buf).unwrap_or(p));
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=schemas");
    let mut files = Vec::new();
    protos(Path::new("schemas"), &mut files)?;
    let fds = protox::compile(&files, ["schemas"])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("biomcap_descriptor.bin"), prost::Message::encode_to_vec(&fds))?;
    // Map fields as BTreeMap: encoded in key order, so the same session gives the same bytes
    // (a HashMap encodes in a per-process random order).
    prost_build::Config::new().btree_map(["."]).compile_fds(fds)?;
    Ok(())
}
