#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Test 6: random truncations and byte mutations of real C3D files never panic.

use std::path::Path;
use std::sync::OnceLock;

use biomcap::import::ImportOptions;
use biomcap::import::c3d::import_bytes;
use proptest::prelude::*;

const FILES: [&str; 3] = [
    "../shared/data/c3d/c3d-org/sample01/Eb015pi.c3d",
    "../shared/data/c3d/c3d-org/sample10/TYPE-4.C3D",
    "../shared/data/c3d/vicon-pig/PiG_Calibration3_FF.c3d",
];

fn corpus() -> &'static Vec<Vec<u8>> {
    static C: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    C.get_or_init(|| FILES.iter().map(|f| std::fs::read(f).unwrap()).collect())
}

/// Mutations biased toward the header and parameter section, where counts and offsets live.
fn mutate(bytes: &[u8], cut: Option<usize>, edits: &[(usize, u8, bool)]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for &(pos, val, near_start) in edits {
        let len = if near_start { b.len().min(8192) } else { b.len() };
        if len > 0 {
            b[pos % len] = val;
        }
    }
    if let Some(c) = cut {
        b.truncate(c % (bytes.len() + 1));
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_do_not_panic(
        which in 0usize..3,
        cut in proptest::option::weighted(0.3, any::<usize>()),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), proptest::bool::weighted(0.8)), 0..12),
    ) {
        let bytes = mutate(&corpus()[which], cut, &edits);
        let path = Path::new(FILES[which]);
        match import_bytes(&bytes, path, &ImportOptions::default()) {
            Ok(s) => {
                // Whatever was imported fits the file.
                let samples: usize = s.points.iter().map(|p| p.values.len()).sum();
                prop_assert!(samples <= bytes.len());
            }
            Err(e) => prop_assert!(e.to_string().contains("c3d") || e.to_string().contains("C3D")),
        }
    }
}

#[test]
fn every_truncation_of_a_small_file_is_handled() {
    // Every 797th prefix of Eb015pi plus the boundary lengths around the header and parameters.
    let b = &corpus()[0];
    let mut cuts: Vec<usize> = (0..b.len()).step_by(797).collect();
    cuts.extend([0, 1, 2, 511, 512, 513, 515, 516, 1023, 1024, 1025, 5119, 5120, 5121]);
    for c in cuts {
        let r = import_bytes(&b[..c.min(b.len())], Path::new("cut.c3d"), &ImportOptions::default());
        if let Err(e) = r {
            assert!(e.to_string().starts_with("cut.c3d"), "{e}");
        }
    }
}
