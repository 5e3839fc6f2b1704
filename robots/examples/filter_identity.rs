//! A bit-for-bit record of the controller + safety filter, for comparing two versions of
//! the runtime (issue 17's speed work claims the same bits): closed-loop runs of the
//! `barrier_table` cases (two-link box + printed wall, Panda7 with 16 and 48 rows; paper
//! and robust variants, both backends, both metrics), their replays through
//! `NominalState::evaluate`/`evaluate_warm` + NFTSM + filter, and random filter problems
//! around them (large torques: corrected and infeasible ticks; non-finite inputs: the
//! fallback). Every value written is an `f64`'s bits in hex, so two versions agree iff the
//! files are equal.
//!
//! ```text
//! cargo run --release -p elgen-robots --example filter_identity -- OUT.txt
//! ```

#[path = "../benches/common/safety.rs"]
#[allow(unused_imports)]
mod safety;

#[path = "../benches/common/many_rows.rs"]
mod many_rows;

use std::fmt::Write as _;

use elgen_robots::panda7::Panda7Barriers;
use elgen_robots::{JointBoxBarrier, Panda7, PrintedWallBarrier};
use elgen_runtime::control::MinEigenWarmStart;
use elgen_runtime::sim::{simulate, Filtered, Integrator, SimConfig, Trajectory};
use elgen_runtime::{
    Backend, Dynamics, FilterSettings, Metric, Nftsm, NftsmGains, NominalState, SafetyFilter,
    TorqueLimits, TrackingController, Vector,
};
use safety::{Step, Tick};

fn bits(out: &mut String, xs: &[f64]) {
    for x in xs {
        let _ = write!(out, " {:016x}", x.to_bits());
    }
}

/// Output, status, QP status, active count, max slack and the whole report.
fn filter_record<const N: usize>(
    out: &mut String,
    f: &SafetyFilter<N>,
    o: &elgen_runtime::FilterOutput<N>,
) {
    let _ = write!(
        out,
        " s{} q{:?} a{} m{:016x} |",
        o.status.code(),
        o.qp,
        o.active,
        o.max_slack.to_bits()
    );
    bits(out, o.tau.as_slice());
    for r in f.report() {
        let _ = write!(out, " [{}", u8::from(r.active));
        bits(out, &[r.h, r.lf_h, r.nominal_margin, r.slack]);
        out.push(']');
    }
    out.push('\n');
}

/// xorshift64* in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (r >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[allow(clippy::too_many_arguments)]
fn case<D, P, T, F, const N: usize>(
    out: &mut String,
    name: &str,
    plant: &P,
    nominal: D,
    gains: NftsmGains<N>,
    make: &dyn Fn() -> SafetyFilter<N>,
    trajectory: &T,
    disturbance: F,
    q0: Vector<N>,
    duration: f64,
    period: f64,
) where
    D: Dynamics<N> + Clone,
    P: Dynamics<N>,
    T: Trajectory<N>,
    F: Fn(f64, &Vector<N>, &Vector<N>) -> Vector<N>,
{
    // 1. the closed loop
    let ctrl = Nftsm::new(nominal.clone(), gains).expect("valid NFTSM gains");
    let mut l = Filtered::with_filter(ctrl, make());
    let cfg = SimConfig {
        duration,
        control_period: period,
        integrator: Integrator::Rk4 { dt: period },
        q0,
        qd0: Vector::zeros(),
    };
    let log = simulate(plant, trajectory, &mut l, disturbance, &cfg).expect("closed loop runs");
    let mut counts = [0usize; 4];
    for k in 0..log.len() {
        let _ = write!(out, "{name} sim {k} s{}", log.status[k]);
        counts[log.status[k] as usize] += 1;
        bits(out, log.q[k].as_slice());
        bits(out, log.qd[k].as_slice());
        bits(out, log.tau[k].as_slice());
        bits(out, log.s[k].as_slice());
        bits(out, &[log.rho[k], log.slack[k]]);
        for h in &log.h {
            bits(out, &[h[k]]);
        }
        out.push('\n');
    }
    eprintln!("{name}: {} ticks, status counts {counts:?}", log.len());
    let ticks: Vec<Tick<N>> = (0..log.len())
        .map(|k| Tick {
            q: log.q[k],
            qd: log.qd[k],
            r: trajectory.sample(log.t[k]),
        })
        .collect();
    // 2. replays: cold and warm λ_min
    let mut cold = Step::new(nominal.clone(), gains, make());
    let mut warm = Step::new(nominal.clone(), gains, make());
    for (k, t) in ticks.iter().enumerate() {
        let (tau, st) = cold.run(t);
        let _ = write!(out, "{name} run {k} s{}", st.code());
        bits(out, tau.as_slice());
        let (tau, st) = warm.run_warm(t);
        let _ = write!(out, " warm s{}", st.code());
        bits(out, tau.as_slice());
        out.push('\n');
    }
    // 3. the nominal state and the controller output at every tick
    let ctrl = Nftsm::new(nominal.clone(), gains).expect("valid NFTSM gains");
    let mut eig = MinEigenWarmStart::default();
    for (k, t) in ticks.iter().enumerate() {
        let ns = NominalState::evaluate(&nominal, &t.q, &t.qd).expect("evaluates");
        let nw = NominalState::evaluate_warm(&nominal, &t.q, &t.qd, &mut eig).expect("evaluates");
        let c = ctrl.control(&ns, &t.q, &t.qd, &t.r);
        let _ = write!(out, "{name} nominal {k}");
        bits(out, ns.drift.as_slice());
        bits(out, &[ns.inv_mass_norm, nw.inv_mass_norm]);
        bits(out, ns.cholesky.l_dirty().as_slice());
        bits(out, ns.solve(&c.tau).as_slice());
        bits(out, c.tau.as_slice());
        bits(out, c.s.as_slice());
        bits(out, &[c.rho]);
        out.push('\n');
    }
    // 4. random problems around the run: scaled and perturbed torques (corrected and
    //    infeasible ticks), random ρ, non-finite inputs (fallback)
    let mut f = make();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ name.len() as u64);
    let stride = (ticks.len() / 400).max(1);
    for (k, t) in ticks.iter().enumerate().step_by(stride) {
        let mut q = t.q;
        let mut qd = t.qd;
        for i in 0..N {
            q[i] += 0.05 * rng.next();
            qd[i] += 0.5 * rng.next();
        }
        let Ok(ns) = NominalState::evaluate(&nominal, &q, &qd) else {
            let _ = writeln!(out, "{name} rand {k} not evaluated");
            continue;
        };
        let c = ctrl.control(&ns, &q, &qd, &t.r);
        for (j, scale) in [1.0, 5.0, 50.0, 1e3].into_iter().enumerate() {
            let mut tau = c.tau * scale;
            for i in 0..N {
                tau[i] += scale * 10.0 * rng.next();
            }
            let rho = if j % 2 == 0 {
                c.rho
            } else {
                30.0 * rng.next().abs()
            };
            let o = f.filter(&ns, &q, &qd, &tau, rho);
            let _ = write!(out, "{name} rand {k} {j}");
            filter_record(out, &f, &o);
        }
        if k % (8 * stride) == 0 {
            let mut tau = c.tau;
            tau[k % N] = f64::NAN;
            let o = f.filter(&ns, &q, &qd, &tau, c.rho);
            let _ = write!(out, "{name} nan-tau {k}");
            filter_record(out, &f, &o);
            let o = f.filter(&ns, &q, &qd, &c.tau, f64::INFINITY);
            let _ = write!(out, "{name} inf-rho {k}");
            filter_record(out, &f, &o);
            let mut qd2 = qd;
            qd2[0] = f64::NAN;
            let o = f.filter(&ns, &q, &qd2, &c.tau, c.rho);
            let _ = write!(out, "{name} nan-qd {k}");
            filter_record(out, &f, &o);
        }
    }
}

fn two_link_filter(robust: bool, backend: Backend, metric: Metric) -> SafetyFilter<2> {
    let (_, nominal) = safety::two_link_models();
    safety::filter_with(
        FilterSettings {
            robust,
            backend,
            metric,
            ..Default::default()
        },
        vec![
            safety::barrier(JointBoxBarrier::new(nominal)),
            safety::barrier(PrintedWallBarrier::new(nominal)),
        ],
    )
}

fn panda_filter(robust: bool, backend: Backend, metric: Metric, many: bool) -> SafetyFilter<7> {
    let model = Panda7::default();
    let f = SafetyFilter::new(FilterSettings {
        robust,
        backend,
        metric,
        torque_limits: Some(TorqueLimits::symmetric(Vector::<7>::from_column_slice(
            &safety::PANDA_EFFORT,
        ))),
        ..Default::default()
    })
    .expect("settings")
    .with_barrier_group(
        Panda7Barriers::new(model),
        &Panda7Barriers::gains().expect("gains"),
    )
    .expect("rows");
    if many {
        many_rows::add_many_rows(f)
    } else {
        f
    }
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: filter_identity OUT.txt");
    let mut out = String::new();
    let (plant, nominal) = safety::two_link_models();
    for (robust, backend, metric, name) in [
        (false, Backend::Auto, Metric::Torque, "two_link"),
        (true, Backend::Auto, Metric::Torque, "two_link_robust"),
        (false, Backend::Auto, Metric::Acceleration, "two_link_accel"),
        (
            false,
            Backend::Clarabel,
            Metric::Torque,
            "two_link_clarabel",
        ),
    ] {
        let duration = if backend == Backend::Clarabel {
            2.0
        } else {
            10.0
        };
        case(
            &mut out,
            name,
            &plant,
            nominal,
            NftsmGains::paper(),
            &|| two_link_filter(robust, backend, metric),
            &elgen_runtime::scenarios::sinusoid_reference,
            |t, _: &Vector<2>, _: &Vector<2>| elgen_runtime::scenarios::paper_disturbance(t),
            Vector::<2>::new(1.0, 0.0),
            duration,
            1e-4,
        );
    }
    for (robust, backend, metric, many, name) in [
        (false, Backend::Auto, Metric::Torque, false, "panda16"),
        (false, Backend::Auto, Metric::Torque, true, "panda48"),
        (true, Backend::Auto, Metric::Torque, true, "panda48_robust"),
        (
            false,
            Backend::Auto,
            Metric::Acceleration,
            true,
            "panda48_accel",
        ),
        (
            false,
            Backend::Clarabel,
            Metric::Torque,
            false,
            "panda16_clarabel",
        ),
    ] {
        let duration = if backend == Backend::Clarabel {
            3.0
        } else {
            10.0
        };
        let gains = if robust {
            NftsmGains::paper()
        } else {
            safety::panda_gains()
        };
        case(
            &mut out,
            name,
            &Panda7::default(),
            Panda7::default(),
            gains,
            &|| panda_filter(robust, backend, metric, many),
            &safety::panda_reference,
            |_, _: &Vector<7>, _: &Vector<7>| Vector::<7>::zeros(),
            Vector::<7>::from_column_slice(&safety::PANDA_HOME),
            duration,
            1e-3,
        );
    }
    std::fs::write(&path, out).expect("write the record");
}
