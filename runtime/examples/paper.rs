use elgen_runtime::metrics::*;
use elgen_runtime::reference::two_link::*;
use elgen_runtime::scenarios::*;
fn main() {
    let plant = TwoLink::paper_true();
    let nom = TwoLink::paper_nominal();
    let o = RunOptions::default();
    let t0 = std::time::Instant::now();
    for kind in [ControllerKind::Nftsm, ControllerKind::Ntsm] {
        let l = tracking(&plant, &nom, kind, &o).unwrap();
        println!(
            "{kind:?} reach {:?} settle {:?} maxerr {:e} nan {}",
            surface_reaching_time(&l, 0.05),
            tracking_settle_time(&l, 0.01),
            max_abs_error(&l, 5.0, 10.0),
            has_non_finite(&l)
        );
    }
    println!("{:?}", t0.elapsed());
    for m in [FilterMode::Off, FilterMode::Paper, FilterMode::Robust] {
        let l = joint_box(&plant, &nom, m, &o).unwrap();
        println!("box {m:?} minh {:e}", min_h(&l, 0));
    }
    let l = joint_box(
        &plant,
        &plant,
        FilterMode::Paper,
        &RunOptions {
            disturbance: false,
            ..o
        },
    )
    .unwrap();
    println!("box exact minh {:e}", min_h(&l, 0));
    let mut v: Vec<(f64, f64, u8)> = (0..l.len())
        .map(|i| (l.h[0][i], l.t[i], l.status[i]))
        .collect();
    v.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    println!("{:?}", &v[..10]);
    for dt in [1e-4, 5e-5, 2e-5] {
        let l = joint_box(
            &plant,
            &plant,
            FilterMode::Paper,
            &RunOptions {
                disturbance: false,
                control_period: dt,
                integrator: elgen_runtime::Integrator::Rk4 { dt },
                duration: 3.0,
            },
        )
        .unwrap();
        println!("dt {dt} minh {:e}", min_h(&l, 0));
    }
    for m in [FilterMode::Off, FilterMode::Paper, FilterMode::Robust] {
        let l = wall(&plant, &nom, PrintedWall::paper(), TipWall::paper(), m, &o).unwrap();
        println!(
            "wall {m:?} minh {:e} tip {:e} settle {:?}",
            min_h(&l, 0),
            min_h(&l, 1),
            tracking_settle_time(&l, 0.01)
        );
        let l = wall(&plant, &nom, TipWall::paper(), PrintedWall::paper(), m, &o).unwrap();
        println!(
            "tipwall {m:?} minh {:e} printed {:e} settle {:?}",
            min_h(&l, 0),
            min_h(&l, 1),
            tracking_settle_time(&l, 0.01)
        );
    }
}
