//! Criterion benches of the Model issue: FK + CoM and IK of both legs. The same workloads run in
//! `aaubot bench` (native/src/bench.rs).

use aaubot_native::bench::{FkCom, IkLegs};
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

criterion_group!(benches, fk_com, ik_legs);
criterion_main!(benches);
