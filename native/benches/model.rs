//! Criterion benches of the Model issue: FK + CoM and IK of both legs. The same workloads run in
//! `aaubot bench` (native/src/bench.rs).

use aaubot_native::bench::{
    CanDecode, Dynamics, FkCom, IkLegs, SosmDecode, TrajectoryEval, XsensDecode,
};
use criterion::Throughput;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn fk_com(c: &mut Criterion) {
    let mut w = FkCom::new();
    let mut i = 0;
    c.bench_function("fk_com", |b| {
        b.iter(|| {
            i += 1;
            black_box(w.run(i))
        })
    });
}

fn ik_legs(c: &mut Criterion) {
    let mut w = IkLegs::new();
    let mut i = 0;
    c.bench_function("ik_legs", |b| {
        b.iter(|| {
            i += 1;
            black_box(w.run(i))
        })
    });
}

fn trajectory_eval(c: &mut Criterion) {
    let mut w = TrajectoryEval::new();
    c.bench_function("trajectory_eval_100hz_cycle", |b| {
        b.iter(|| black_box(w.run()))
    });
}

fn codecs(c: &mut Criterion) {
    let mut g = c.benchmark_group("codecs");
    let sosm = SosmDecode::new();
    g.throughput(Throughput::Bytes(sosm.bytes.len() as u64));
    g.bench_function("sosm_decode", |b| b.iter(|| black_box(sosm.run())));
    let xs = XsensDecode::new();
    g.throughput(Throughput::Bytes(xs.bytes.len() as u64));
    g.bench_function("xsens_decode", |b| b.iter(|| black_box(xs.run())));
    let can = CanDecode::new();
    g.throughput(Throughput::Elements(can.frames.len() as u64));
    g.bench_function("can_decode", |b| b.iter(|| black_box(can.run())));
    g.finish();
}

fn dynamics(c: &mut Criterion) {
    for (name, kind) in [
        ("crba_rnea_ssp", aaubot_core::dynamics::DynKind::RightFoot),
        ("floating_m_bias", aaubot_core::dynamics::DynKind::Floating),
    ] {
        let mut w = Dynamics::new(kind);
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                i += 1;
                black_box(w.run(i))
            })
        });
    }
}

fn control(c: &mut Criterion) {
    let mut cs = aaubot_native::bench::ControlStep::new();
    c.bench_function("ukf_step_68_states", |b| b.iter(|| black_box(cs.ukf())));
    c.bench_function("controller_step", |b| b.iter(|| black_box(cs.controller())));
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10);
    g.bench_function("ideal_30s", |b| {
        b.iter(|| black_box(aaubot_native::bench::scenario_ideal_s()))
    });
    g.bench_function("ideal_30s_through_frames", |b| {
        b.iter(|| black_box(aaubot_native::bench::scenario_frames_s()))
    });
    g.finish();
    let mut bc = aaubot_native::bench::BusCycle::new();
    c.bench_function("bus_cycle_250hz", |b| b.iter(|| black_box(bc.run())));
}

criterion_group!(
    benches,
    fk_com,
    ik_legs,
    trajectory_eval,
    codecs,
    dynamics,
    control
);
criterion_main!(benches);
