//! Property tests: both controllers and the filter return finite outputs for random finite
//! states, valid gains and references, including exact zeros of the errors.

use elgen_runtime::reference::two_link::{PrintedWall, TwoLink};
use elgen_runtime::*;
use proptest::prelude::*;

fn v2(r: f64) -> impl Strategy<Value = Vector<2>> {
    // Mix exact zeros in so ε1 = 0 and ε2 = 0 are hit.
    let c = prop_oneof![1 => Just(0.0), 4 => -r..r];
    (c.clone(), c).prop_map(|(a, b)| Vector::<2>::new(a, b))
}

fn nftsm_gains() -> impl Strategy<Value = NftsmGains<2>> {
    (
        (0.01f64..10.0, 0.01f64..10.0),
        (1.01f64..1.99, 0.01f64..2.0),
        (0.01f64..10.0, 0.01f64..10.0),
        (1e-6f64..1.0, 0.0f64..20.0, 0.0f64..5.0, 0.0f64..5.0),
    )
        .prop_map(|((l1, l2), (g2, dg), (m1, m2), (delta, b0, b1, b2))| {
            NftsmGains::uniform(l1, l2, g2 + dg, g2, m1, m2, delta, [b0, b1, b2])
        })
}

fn masses() -> impl Strategy<Value = TwoLink> {
    (0.05f64..5.0, 0.05f64..5.0).prop_map(|(m1, m2)| TwoLink {
        m1,
        m2,
        ..TwoLink::paper_true()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn nftsm_is_finite(model in masses(), g in nftsm_gains(), q in v2(10.0), qd in v2(20.0),
                       rq in v2(10.0), rqd in v2(20.0), rqdd in v2(50.0), same in 0u8..4) {
        let c = Nftsm::new(model, g).unwrap();
        // Sometimes the reference equals the state exactly (ε1 and/or ε2 = 0).
        let r = ReferenceSample {
            q: if same & 1 == 1 { q } else { rq },
            qd: if same & 2 == 2 { qd } else { rqd },
            qdd: rqdd,
        };
        let o = c.step(&q, &qd, &r).unwrap();
        prop_assert!(o.tau.iter().chain(o.s.iter()).all(|x| x.is_finite()));
        prop_assert!(o.rho.is_finite() && o.rho >= 0.0);
    }

    #[test]
    fn ntsm_is_finite(model in masses(), ca in (0.01f64..5.0, 0.01f64..5.0), ratio in 1.01f64..1.99,
                      k in 0.01f64..10.0, delta in 1e-6f64..1.0, q in v2(10.0), qd in v2(20.0),
                      rq in v2(10.0), rqd in v2(20.0), rqdd in v2(50.0), same in 0u8..4) {
        let g = NtsmGains { c_a: Vector::<2>::new(ca.0, ca.1), alpha: ratio * 3.0, beta: 3.0,
                            k: Vector::<2>::repeat(k), delta: Vector::<2>::repeat(delta), a: [12.0, 2.2, 2.8] };
        let c = Ntsm::new(model, g).unwrap();
        let r = ReferenceSample {
            q: if same & 1 == 1 { q } else { rq },
            qd: if same & 2 == 2 { qd } else { rqd },
            qdd: rqdd,
        };
        let o = c.step(&q, &qd, &r).unwrap();
        prop_assert!(o.tau.iter().chain(o.s.iter()).all(|x| x.is_finite()));
    }

    #[test]
    fn filter_is_finite(model in masses(), q in v2(4.0), qd in v2(20.0), tau in v2(1e4),
                        k1 in 1.0f64..100.0, frac in 0.01f64..1.0, rho in 0.0f64..100.0,
                        robust: bool, limits in prop::option::of(0.1f64..500.0), two: bool) {
        let k0 = frac * k1 * k1 / 4.0;
        let gains = EcbfGains::second_order(k0, k1).unwrap();
        let settings = FilterSettings {
            robust,
            torque_limits: limits.map(|l| TorqueLimits::symmetric(Vector::<2>::repeat(l))),
            ..Default::default()
        };
        let mut f = SafetyFilter::new(settings).unwrap()
            .with_barrier(scenarios::paper_joint_box(), gains).unwrap();
        if two {
            f = f.with_barrier(PrintedWall::paper(), gains).unwrap();
        }
        let n = NominalState::evaluate(&model, &q, &qd).unwrap();
        let o = f.filter(&n, &q, &qd, &tau, rho);
        prop_assert!(o.tau.iter().all(|x| x.is_finite()), "{:?}", o);
        prop_assert!(o.max_slack.is_finite());
        if let Some(l) = limits {
            prop_assert!(o.tau.amax() <= l * (1.0 + 1e-9));
        }
        if o.status == FilterStatus::Projected {
            // Every condition holds up to solver tolerance.
            for r in f.report() {
                prop_assert!(r.slack <= 1e-6 * (1.0 + r.nominal_margin.abs()), "{:?}", f.report());
            }
        }
    }
}
