//! Control-loop benchmarks on the two-link arm, with ratios against a baseline measured
//! in the same run (one `terms()` evaluation of the model plus the Cholesky factorization
//! of its mass matrix).
//!
//! `cargo bench -p elgen-runtime --bench control`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use elgen_runtime::reference::two_link::TwoLink;
use elgen_runtime::scenarios::{self, ControllerKind, RunOptions};
use elgen_runtime::*;

struct Setup {
    model: TwoLink,
    ctrl: Nftsm<TwoLink, 2>,
    q: Vector<2>,
    qd: Vector<2>,
    r: ReferenceSample<2>,
}

fn setup() -> Setup {
    let model = TwoLink::paper_nominal();
    Setup {
        model,
        ctrl: Nftsm::new(model, NftsmGains::paper()).unwrap(),
        // Near the joint box boundary, moving outward, reference outside: the filter is active.
        q: Vector::<2>::new(0.95, 0.5),
        qd: Vector::<2>::new(1.5, -0.3),
        r: ReferenceSample {
            q: Vector::<2>::new(1.4, 0.6),
            qd: Vector::<2>::new(1.0, 0.0),
            qdd: Vector::<2>::new(0.0, 0.0),
        },
    }
}

fn filter(backend: Backend) -> SafetyFilter<2> {
    SafetyFilter::new(FilterSettings {
        backend,
        ..Default::default()
    })
    .unwrap()
    .with_barrier(scenarios::paper_joint_box(), EcbfGains::paper())
    .unwrap()
}

fn filtered_step(s: &Setup, f: &mut SafetyFilter<2>) -> Vector<2> {
    let n = s.ctrl.nominal(&s.q, &s.qd).unwrap();
    let c = s.ctrl.control(&n, &s.q, &s.qd, &s.r);
    f.filter(&n, &s.q, &s.qd, &c.tau, c.rho).tau
}

fn baseline(s: &Setup) -> f64 {
    let t = s.model.terms(black_box(&s.q), black_box(&s.qd));
    t.mass_matrix.cholesky().unwrap().l()[(1, 1)] + t.gravity[0]
}

fn benches(c: &mut Criterion) {
    let s = setup();
    let mut cf = filter(Backend::Auto);
    let mut qp = filter(Backend::Clarabel);
    assert_eq!(
        filtered_step(&s, &mut cf).map(|x| (x * 1e6).round()),
        filtered_step(&s, &mut qp).map(|x| (x * 1e6).round())
    );
    c.bench_function("baseline: terms() + Cholesky", |b| {
        b.iter(|| black_box(baseline(&s)))
    });
    c.bench_function("NFTSM step", |b| {
        b.iter(|| {
            black_box(
                s.ctrl
                    .step(black_box(&s.q), black_box(&s.qd), black_box(&s.r))
                    .unwrap(),
            )
        })
    });
    c.bench_function("NFTSM + closed-form ECBF filter (active)", |b| {
        b.iter(|| black_box(filtered_step(&s, &mut cf)))
    });
    c.bench_function("NFTSM + clarabel ECBF-QP (same problem)", |b| {
        b.iter(|| black_box(filtered_step(&s, &mut qp)))
    });
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    let (plant, nominal) = (TwoLink::paper_true(), TwoLink::paper_nominal());
    g.bench_function("4.1 tracking, 10 s, 100 000 RK4 steps", |b| {
        b.iter(|| {
            black_box(
                scenarios::tracking(
                    &plant,
                    &nominal,
                    ControllerKind::Nftsm,
                    &RunOptions::default(),
                )
                .unwrap()
                .len(),
            )
        })
    });
    g.finish();
}

/// Median time per call over batches, for the ratio table.
fn per_call(mut f: impl FnMut(), target: Duration) -> f64 {
    let mut n = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        if t.elapsed() > target / 20 {
            break;
        }
        n *= 2;
    }
    let mut v: Vec<f64> = (0..21)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                f();
            }
            t.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[10]
}

fn ratios() {
    let s = setup();
    let mut cf = filter(Backend::Auto);
    let mut qp = filter(Backend::Clarabel);
    let (plant, nominal) = (TwoLink::paper_true(), TwoLink::paper_nominal());
    let base = per_call(
        || {
            black_box(baseline(&s));
        },
        Duration::from_millis(400),
    );
    let rows = [
        (
            "NFTSM step",
            per_call(
                || {
                    let _ = black_box(
                        s.ctrl
                            .step(black_box(&s.q), black_box(&s.qd), black_box(&s.r))
                            .unwrap(),
                    );
                },
                Duration::from_millis(400),
            ),
        ),
        (
            "NFTSM + closed-form filter",
            per_call(
                || {
                    black_box(filtered_step(&s, &mut cf));
                },
                Duration::from_millis(400),
            ),
        ),
        (
            "NFTSM + clarabel QP",
            per_call(
                || {
                    black_box(filtered_step(&s, &mut qp));
                },
                Duration::from_millis(600),
            ),
        ),
        (
            "10 s scenario (100k RK4 steps)",
            per_call(
                || {
                    black_box(
                        scenarios::tracking(
                            &plant,
                            &nominal,
                            ControllerKind::Nftsm,
                            &RunOptions::default(),
                        )
                        .unwrap()
                        .len(),
                    );
                },
                Duration::from_secs(3),
            ),
        ),
    ];
    println!(
        "\nratios against the baseline measured in this run (terms() + Cholesky = {:.1} ns):",
        base * 1e9
    );
    println!("| benchmark | time | × baseline |\n|---|---|---|");
    println!(
        "| baseline: terms() + Cholesky | {:.1} ns | 1 |",
        base * 1e9
    );
    for (name, t) in rows {
        let shown = if t > 1e-3 {
            format!("{:.1} ms", t * 1e3)
        } else if t > 1e-6 {
            format!("{:.2} µs", t * 1e6)
        } else {
            format!("{:.1} ns", t * 1e9)
        };
        println!("| {name} | {shown} | {:.1} |", t / base);
    }
    let cft = per_call(
        || {
            black_box(filtered_step(&s, &mut cf));
        },
        Duration::from_millis(300),
    );
    let qpt = per_call(
        || {
            black_box(filtered_step(&s, &mut qp));
        },
        Duration::from_millis(300),
    );
    println!(
        "clarabel / closed form on the same problem: {:.0}×",
        qpt / cft
    );
}

criterion_group!(group, benches);

fn main() {
    group();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    ratios();
}
