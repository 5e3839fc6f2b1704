//! The default NFTSM gains ([`elgen::gains`]) track on every 6- and 7-joint robot of the
//! corpus: the closed loop of the generated crate's example ([`ExampleRun`]: its
//! reference, period, RK4 plant, initial offset) with the numeric reference as plant, and
//! a nominal model whose link masses are 20 % lower (the example's mismatch, made here on
//! every robot by keeping the masses symbolic), must end within 1e-2 rad of the reference
//! on every joint (the criterion). The numeric reference agrees with the
//! generated code to ~1e-12 (`pinocchio_corpus`, `generated_code`), so the generated crate
//! runs the same loop.

use std::path::{Path, PathBuf};

use elgen::derive::numeric::Numeric;
use elgen::emit::controller_crate::ExampleRun;
use elgen::model::options::ModelOptions;
use elgen::model::Model;
use elgen_runtime::{
    simulate, Dynamics, Filtered, Integrator, Matrix, Nftsm, NftsmGains, ReferenceSample,
    SimConfig, Vector,
};

#[path = "../../robots/examples/common/motion.rs"]
mod motion;

/// A model evaluated by the numeric reference, as a runtime [`Dynamics`].
struct Plant<'a, const N: usize> {
    num: Numeric<'a>,
    names: &'static [&'static str],
}

impl<const N: usize> Dynamics<N> for Plant<'_, N> {
    fn coordinate_names(&self) -> &'static [&'static str] {
        self.names
    }
    fn mass_matrix(&self, q: &Vector<N>) -> Matrix<N> {
        let m = self.num.mass_matrix(q.as_slice());
        Matrix::from_fn(|i, j| *m.get(i, j))
    }
    fn coriolis_matrix(&self, q: &Vector<N>, qd: &Vector<N>) -> Matrix<N> {
        let c = self
            .num
            .coriolis_matrix_recursive(q.as_slice(), qd.as_slice());
        Matrix::from_fn(|i, j| *c.get(i, j))
    }
    fn coriolis_times_qd(&self, q: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        Vector::from_vec(self.num.coriolis_times_qd(q.as_slice(), qd.as_slice()))
    }
    fn gravity(&self, q: &Vector<N>) -> Vector<N> {
        Vector::from_vec(self.num.gravity(q.as_slice()))
    }
    fn potential_energy(&self, q: &Vector<N>) -> f64 {
        self.num.potential_energy(q.as_slice())
    }
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/corpus/urdf")
}

/// The final per-joint tracking error of the example's closed loop under the default
/// gains.
fn final_error<const N: usize>(model: &Model) -> Vec<f64> {
    let settings = elgen::gains::nftsm_settings(model, None).expect("default gains");
    let gains: NftsmGains<N> = motion::nftsm_gains(&settings);
    let names: Vec<&'static str> = model
        .coordinates
        .iter()
        .map(|c| &*Box::leak(c.name.clone().into_boxed_str()))
        .collect();
    let names: &'static [&'static str] = Box::leak(names.into_boxed_slice());
    let run = ExampleRun::of(model);
    let plant = Plant::<N> {
        num: Numeric::new(model),
        names,
    };
    let nominal_params = model
        .default_parameters()
        .iter()
        .map(|p| p * run.nominal_scale)
        .collect();
    let nominal = Plant::<N> {
        num: Numeric::with_parameters(model, nominal_params),
        names,
    };
    let reference = |t: f64| {
        let mut r = ReferenceSample::at_rest(Vector::<N>::zeros());
        for i in 0..N {
            (r.q[i], r.qd[i], r.qdd[i]) = run.reference(i, t);
        }
        r
    };
    let mut control = Filtered::unfiltered(Nftsm::new(nominal, gains).expect("valid gains"));
    let config = SimConfig {
        duration: run.duration,
        control_period: run.period,
        integrator: Integrator::Rk4 { dt: run.period },
        q0: reference(0.0).q.map(|x| x + run.offset),
        qd0: Vector::zeros(),
    };
    let log = simulate(
        &plant,
        &reference,
        &mut control,
        |_, _, _| Vector::zeros(),
        &config,
    )
    .unwrap_or_else(|e| panic!("{}: {e}", model.name));
    let last = log.error().last().copied().expect("a logged tick");
    last.iter().map(|e| e.abs()).collect()
}

#[test]
fn default_gains_track_every_six_and_seven_joint_robot_of_the_corpus() {
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    for path in files {
        let (plain, _) = elgen::load_model(&path, &ModelOptions::new()).unwrap();
        if !matches!(plain.dof(), 6 | 7) {
            continue;
        }
        let options = ModelOptions::new().with_symbolic("*.mass");
        let (model, _) = elgen::load_model(&path, &options).unwrap();
        let err = match model.dof() {
            6 => final_error::<6>(&model),
            7 => final_error::<7>(&model),
            _ => continue,
        };
        let worst = err.iter().copied().fold(0.0, f64::max);
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        rows.push(format!("{name}: {worst:.2e}"));
        if worst.is_nan() || worst > 1e-2 {
            failures.push(format!("{name}: final errors {err:?}"));
        }
    }
    eprintln!("final tracking error (worst joint): {}", rows.join(", "));
    assert!(rows.len() >= 10, "too few 6-7 joint robots: {rows:?}");
    assert!(failures.is_empty(), "{failures:#?}");
}
