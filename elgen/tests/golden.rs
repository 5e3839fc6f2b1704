//! Golden files: what each face of the generator writes for a few models, compared byte
//! for byte with `tests/golden/`. A change to the generated code shows up here first;
//! when it is intended, rewrite the files with
//!
//! ```text
//! ELGEN_BLESS=1 cargo test -p elgen --test golden
//! ```
//!
//! and review the diff like any other change.

use std::path::{Path, PathBuf};

use elgen::emit::controller_crate::{controller_crate_files, CrateSpec};
use elgen::macro_support::{expand, Field, StructSpec, System};
use elgen::model::options::{MimicMode, ModelOptions};

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Compare `actual` with the golden file `name`, or rewrite it under `ELGEN_BLESS=1`.
fn check(name: &str, actual: &str) {
    let path = golden_dir().join(name);
    if std::env::var_os("ELGEN_BLESS").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (create it with ELGEN_BLESS=1 cargo test -p elgen --test golden)",
            path.display()
        )
    });
    if expected != actual {
        let line = expected
            .lines()
            .zip(actual.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| expected.lines().count().min(actual.lines().count()));
        panic!(
            "{name} differs from the golden file at line {}:\n  golden: {:?}\n  now:    {:?}\n\
             (if intended: ELGEN_BLESS=1 cargo test -p elgen --test golden)",
            line + 1,
            expected.lines().nth(line).unwrap_or("<end>"),
            actual.lines().nth(line).unwrap_or("<end>"),
        );
    }
}

fn config_code(model: &str, type_name: &str, options: ModelOptions) -> elgen::Generated {
    elgen::Config::new()
        .model_as(robots().join(model), type_name)
        .options(options)
        .generate_sources()
        .unwrap()
        .remove(0)
}

#[test]
fn two_link_with_barriers() {
    let g = config_code("two_link.urdf", "TwoLink", ModelOptions::new());
    check("two_link.rs.golden", &g.code());
}

/// `batch` and `batch_f32` each emit their own kind only.
#[test]
fn batch_kinds_are_independent() {
    let code = |f64x4: bool, f32x8: bool| {
        elgen::Config::new()
            .model_as(robots().join("two_link.urdf"), "TwoLink")
            .batch(f64x4)
            .batch_f32(f32x8)
            .generate_sources()
            .unwrap()
            .remove(0)
            .code()
    };
    for (f64x4, f32x8) in [(true, false), (false, true), (false, false)] {
        let c = code(f64x4, f32x8);
        assert_eq!(c.contains("fn mass_matrix_batch_with"), f64x4);
        assert_eq!(c.contains("fn mass_matrix_batch_f32_with"), f32x8);
        assert_eq!(c.contains("const SIMD: bool = true"), f64x4);
        assert_eq!(c.contains("const SIMD_F32: bool = true"), f32x8);
        assert!(c.contains("DynamicsBatch<2> for TwoLink"));
    }
}

/// The SIMD batched functions (`Config::batch`, `Config::batch_f32`) of the same arm.
#[test]
fn two_link_batched() {
    let g = elgen::Config::new()
        .model_as(robots().join("two_link.urdf"), "TwoLink")
        .batch(true)
        .batch_f32(true)
        .generate_sources()
        .unwrap()
        .remove(0);
    check("two_link_batch.rs.golden", &g.code());
}

#[test]
fn ur5() {
    let g = config_code("ur5_robot.urdf", "Ur5", ModelOptions::new());
    check("ur5.rs.golden", &g.code());
}

#[test]
fn panda9() {
    let g = config_code(
        "panda.urdf",
        "Panda9",
        ModelOptions::new().with_mimic(MimicMode::Independent),
    );
    check("panda9.rs.golden", &g.code());
}

#[test]
fn lagrangian_description() {
    let g = config_code("cart_pole.elgen.toml", "CartPole", ModelOptions::new());
    check("cart_pole.rs.golden", &g.code());
}

#[test]
fn controller_crate_of_the_two_link_arm() {
    let g = elgen::pipeline::run(&elgen::pipeline::Request::file(
        robots().join("two_link.urdf"),
    ))
    .unwrap();
    let d = g.description.as_ref().unwrap();
    let code = g.code();
    let nftsm = elgen::gains::nftsm_settings(&g.model, Some(d)).unwrap();
    let spec = CrateSpec {
        model: &g.model,
        type_name: &g.type_name,
        dynamics: &code,
        emit_options: &g.emit_options,
        barriers: g.barriers.iter().map(|b| b.name.clone()).collect(),
        robust: d.controller.robust,
        torque_limits: d.torque_limits(&g.model).unwrap(),
        nftsm: &nftsm,
        crate_name: "two_link_controller".into(),
        runtime_path: "../runtime".into(),
    };
    for (path, content) in controller_crate_files(&spec) {
        let name = format!(
            "controller_crate/{}.golden",
            path.display().to_string().replace('/', "__")
        );
        if std::env::var_os("ELGEN_BLESS").is_some() {
            std::fs::create_dir_all(golden_dir().join("controller_crate")).unwrap();
        }
        check(&name, &content);
    }
}

fn unparse(tokens: proc_macro2::TokenStream) -> String {
    prettyplease::unparse(&syn::parse2(tokens).expect("the expansion is a Rust file"))
}

#[test]
fn derive_macro_on_a_lagrangian_struct() {
    let d = elgen::description::Description::from_str(
        "coordinates = [\"theta\"]\n\
         [lagrangian]\nT = \"0.5*m*l^2*theta_dot^2\"\nV = \"-m*9.81*l*cos(theta)\"\n\
         [[barrier]]\nname = \"swing\"\nh = \"1 - theta^2\"\n",
        Path::new("<attribute>"),
    )
    .unwrap();
    let spec = StructSpec {
        type_name: "Pendulum".into(),
        fields: vec![Field::new("m", Some(1.0)), Field::new("l", Some(0.5))],
        system: System::Description(Box::new(d)),
        manifest_dir: ".".into(),
        define_default: true,
        runtime_path: "::elgen_runtime".into(),
        strict: false,
        batch: true,
        batch_f32: true,
    };
    check(
        "macro_pendulum.rs.golden",
        &unparse(expand(&spec).unwrap().tokens),
    );
}

#[test]
fn derive_macro_on_a_urdf_struct() {
    let spec = StructSpec {
        type_name: "Arm".into(),
        fields: vec![
            Field::new("link1_mass", None),
            Field::new("link2_mass", None),
        ],
        system: System::Urdf {
            path: "two_link.urdf".into(),
            barriers: Vec::new(),
            options: Box::new(ModelOptions::new()),
        },
        manifest_dir: robots(),
        define_default: true,
        runtime_path: "::elgen_runtime".into(),
        strict: false,
        batch: false,
        batch_f32: false,
    };
    check(
        "macro_two_link.rs.golden",
        &unparse(expand(&spec).unwrap().tokens),
    );
}
