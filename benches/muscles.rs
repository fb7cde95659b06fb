//! Stage `muscles` throughput on PiG FlatFoot-Full (thigh and lower-leg models, both sides):
//! the coordination-control (hexagon) model and static optimisation (p = 2) by the active-set
//! solver and by clarabel alone, in frames per second of limb-model work (one frame = one limb
//! model on one side at one sample with both joint moments), and their ratios, all measured in the
//! same run. Run: `cargo bench --features bench --bench muscles` (the kernels it times are internal;
//! the `bench` feature makes them reachable through `biomcap::bench_support`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

use biomcap::bench_support::{
    Jacobian, LimbCounts, LimbPairs, MuscleTable, SoSolver, StaticOptimiser, coordination_forces, limb_frames,
    limb_pairs, optimised_forces, so_muscles,
};
use biomcap::import::{ImportOptions, import_path};
use biomcap::pipeline::products::{LimbModel, Side};
use biomcap::pipeline::{Config, run};

type Frames = Vec<Option<([f64; 2], Jacobian)>>;

fn workload() -> Vec<(LimbModel, Frames)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d");
    let s = import_path(&path, &ImportOptions::default()).unwrap();
    let config = Config {
        stages: Some(vec![biomcap::pipeline::StageName::Kinematics, biomcap::pipeline::StageName::Kinetics]),
        ..Config::default()
    };
    let d = run(&s, &config, &biomcap::stages::registry()).unwrap().derived;
    let loads = d.joint_loads.unwrap();
    let segs = d.segments.unwrap();
    let up = s.meta.lab.vertical.unit();
    let mut out = Vec::new();
    for (limb, a, b, p, q) in
        [(LimbModel::Thigh, "thigh", "shank", "hip", "knee"), (LimbModel::LowerLeg, "shank", "foot", "knee", "ankle")]
    {
        for side in Side::BOTH {
            let sx = if side == Side::Left { "l" } else { "r" };
            let seg = |n: &str| segs.iter().find(|x| x.name == format!("{n}_{sx}")).unwrap();
            let joint = |n: &str| loads.names.iter().position(|x| *x == format!("{n}_{sx}")).unwrap();
            out.push((limb, limb_frames(seg(a), seg(b), &loads, [joint(p), joint(q)], up)));
        }
    }
    out
}

fn cc(work: &[(LimbModel, Frames)], pairs: &[LimbPairs]) -> usize {
    let mut counts = LimbCounts::default();
    for (limb, frames) in work {
        let p = pairs.iter().find(|p| p.limb == *limb).unwrap();
        black_box(coordination_forces(frames, None, p, 0.05, frames.len(), &mut counts));
    }
    counts.cc_valid
}

fn so(work: &[(LimbModel, Frames)], opt: &mut [(LimbModel, StaticOptimiser)]) -> usize {
    let mut counts = LimbCounts::default();
    for (limb, frames) in work {
        let o = &mut opt.iter_mut().find(|(l, _)| l == limb).unwrap().1;
        black_box(optimised_forces(frames, None, o, frames.len(), &mut counts));
    }
    counts.so_valid
}

type Arms = Vec<Option<[[f64; 2]; 6]>>;

/// Per-frame moment arms that change every frame (the table's, scaled by 1 ± 10 % along the
/// trial), as the model paths give them: the sharing cost with posture-dependent arms.
fn varying_arms(table: &MuscleTable, work: &[(LimbModel, Frames)]) -> Vec<Arms> {
    work.iter()
        .map(|(limb, frames)| {
            let base = so_muscles(table, *limb).unwrap();
            (0..frames.len())
                .map(|f| {
                    let k = 1.0 + 0.1 * (f as f64 * 0.05).sin();
                    Some(std::array::from_fn(|i| [base[i].arms[0] * k, base[i].arms[1] * (2.0 - k)]))
                })
                .collect()
        })
        .collect()
}

fn cc_arms(work: &[(LimbModel, Frames)], arms: &[Arms], pairs: &[LimbPairs]) -> usize {
    let mut counts = LimbCounts::default();
    for ((limb, frames), a) in work.iter().zip(arms) {
        let p = pairs.iter().find(|p| p.limb == *limb).unwrap();
        black_box(coordination_forces(frames, Some(a), p, 0.05, frames.len(), &mut counts));
    }
    counts.cc_valid
}

fn so_arms(work: &[(LimbModel, Frames)], arms: &[Arms], opt: &mut [(LimbModel, StaticOptimiser)]) -> usize {
    let mut counts = LimbCounts::default();
    for ((limb, frames), a) in work.iter().zip(arms) {
        let o = &mut opt.iter_mut().find(|(l, _)| l == limb).unwrap().1;
        black_box(optimised_forces(frames, Some(a), o, frames.len(), &mut counts));
    }
    counts.so_valid
}

fn bench(c: &mut Criterion) {
    let work = workload();
    let table = MuscleTable::default();
    let pairs: Vec<LimbPairs> =
        [LimbModel::Thigh, LimbModel::LowerLeg].iter().map(|l| limb_pairs(&table, *l).unwrap()).collect();
    let optimisers = |solver| -> Vec<(LimbModel, StaticOptimiser)> {
        [LimbModel::Thigh, LimbModel::LowerLeg]
            .iter()
            .map(|l| (*l, StaticOptimiser::with_solver(&so_muscles(&table, *l).unwrap(), 2, solver).unwrap()))
            .collect()
    };
    let mut opt = optimisers(SoSolver::Clarabel);
    let mut fast = optimisers(SoSolver::ActiveSet);
    // Frames with a limb plane and both joint moments (the bottom-up moments exist only while the
    // foot is on a plate); the others cost nothing in either model.
    let frames: usize = work.iter().map(|(_, f)| f.iter().filter(|x| x.is_some()).count()).sum();
    let all: usize = work.iter().map(|(_, f)| f.len()).sum();

    // One direct measurement of both, for the ratio.
    let reps = 20;
    let t = Instant::now();
    for _ in 0..reps {
        black_box(cc(&work, &pairs));
    }
    let cc_rate = (reps * frames) as f64 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    for _ in 0..reps / 4 {
        black_box(so(&work, &mut opt));
    }
    let so_rate = (reps / 4 * frames) as f64 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    for _ in 0..reps * 5 {
        black_box(so(&work, &mut fast));
    }
    let fast_rate = (reps * 5 * frames) as f64 / t.elapsed().as_secs_f64();
    let fallbacks: usize = fast.iter().map(|(_, o)| o.stats().fallbacks).sum();
    println!(
        "muscles on FlatFoot-Full ({frames} limb frames with moments of {all}): coordination control {cc_rate:.0} frames/s; static optimisation: clarabel {so_rate:.0} frames/s, active set {fast_rate:.0} frames/s ({fallbacks} clarabel fallbacks), active set / clarabel {:.1}, coordination control / active set {:.1}",
        fast_rate / so_rate,
        cc_rate / fast_rate
    );

    // The same with moment arms that change every frame (stage `muscles` with the model paths).
    let arms = varying_arms(&table, &work);
    let t = Instant::now();
    for _ in 0..reps {
        black_box(cc_arms(&work, &arms, &pairs));
    }
    let cc_arms_rate = (reps * frames) as f64 / t.elapsed().as_secs_f64();
    let mut varying = optimisers(SoSolver::ActiveSet);
    let t = Instant::now();
    for _ in 0..reps * 5 {
        black_box(so_arms(&work, &arms, &mut varying));
    }
    let so_arms_rate = (reps * 5 * frames) as f64 / t.elapsed().as_secs_f64();
    let fallbacks: usize = varying.iter().map(|(_, o)| o.stats().fallbacks).sum();
    println!(
        "with per-frame moment arms: coordination control {cc_arms_rate:.0} frames/s, static optimisation (active set) {so_arms_rate:.0} frames/s ({fallbacks} clarabel fallbacks)"
    );

    let mut g = c.benchmark_group("muscles/FlatFoot-Full");
    g.throughput(Throughput::Elements(frames as u64));
    g.sample_size(10);
    g.bench_function("coordination control (hexagon)", |b| b.iter(|| black_box(cc(&work, &pairs))));
    g.bench_function("static optimisation (clarabel, p = 2)", |b| b.iter(|| black_box(so(&work, &mut opt))));
    g.bench_function("static optimisation (active set, p = 2)", |b| b.iter(|| black_box(so(&work, &mut fast))));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
