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

/// Time per call: the fastest of many short batches (about 100 µs each, or one call when
/// a call is longer). On a loaded machine a batch that ran without being descheduled is the
/// best estimate of the cost itself; medians are printed beside it.
fn per_call(mut f: impl FnMut(), total: Duration) -> (f64, f64) {
    let mut n = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        if t.elapsed() > Duration::from_micros(100) {
            break;
        }
        n *= 2;
    }
    let start = Instant::now();
    let mut v = Vec::new();
    while start.elapsed() < total || v.len() < 5 {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        v.push(t.elapsed().as_secs_f64() / n as f64);
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (v[0], v[v.len() / 2])
}

fn ratios() {
    let s = setup();
    let mut cf = filter(Backend::Auto);
    let mut qp = filter(Backend::Clarabel);
    let (plant, nominal) = (TwoLink::paper_true(), TwoLink::paper_nominal());
    let d = Duration::from_millis(800);
    let base = per_call(
        || {
            black_box(baseline(&s));
        },
        d,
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
                d,
            ),
        ),
        (
            "NFTSM + closed-form filter (active)",
            per_call(
                || {
                    black_box(filtered_step(&s, &mut cf));
                },
                d,
            ),
        ),
        (
            "NFTSM + clarabel QP (same problem)",
            per_call(
                || {
                    black_box(filtered_step(&s, &mut qp));
                },
                d,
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
                Duration::from_secs(4),
            ),
        ),
    ];
    let fmt = |t: f64| {
        if t > 1e-3 {
            format!("{:.1} ms", t * 1e3)
        } else if t > 1e-6 {
            format!("{:.2} µs", t * 1e6)
        } else {
            format!("{:.1} ns", t * 1e9)
        }
    };
    println!("\nratios against the baseline measured in this run (one terms() + Cholesky of M):");
    println!(
        "| benchmark | fastest batch | median batch | × baseline (fastest) |\n|---|---|---|---|"
    );
    println!(
        "| baseline: terms() + Cholesky | {} | {} | 1 |",
        fmt(base.0),
        fmt(base.1)
    );
    for (name, t) in &rows {
        println!(
            "| {name} | {} | {} | {:.1} |",
            fmt(t.0),
            fmt(t.1),
            t.0 / base.0
        );
    }
    println!(
        "clarabel / closed form on the same problem: {:.0}× (fastest), {:.0}× (median)",
        rows[2].1 .0 / rows[1].1 .0,
        rows[2].1 .1 / rows[1].1 .1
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
