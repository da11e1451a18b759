//! Criterion benches of the Model issue: FK + CoM and IK of both legs. The same workloads run in
//! `aaubot bench` (native/src/bench.rs).

use aaubot_native::bench::{FkCom, IkLegs, TrajectoryEval};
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

criterion_group!(benches, fk_com, ik_legs, trajectory_eval);
criterion_main!(benches);
