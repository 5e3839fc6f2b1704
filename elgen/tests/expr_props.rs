//! Property tests of the expression language: no input panics the parser, the builder
//! or the barrier derivation; printing a random tree and parsing it back gives the same
//! tree, and graphs that evaluate bit-for-bit equal.

use std::path::Path;

use elgen::barrier::{derive_barriers, BarrierSpec};
use elgen::expr::{parse, BinOp, Expr, Scope};
use elgen::model::options::ModelOptions;
use elgen::model::Model;
use elgen::sym::Env;
use proptest::prelude::*;

fn two_link() -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf");
    elgen::load_model(&path, &ModelOptions::default())
        .unwrap()
        .0
}

const FRAGMENTS: &[&str] = &[
    "q1",
    "q2",
    "q3",
    "q0",
    "qd1",
    "qdot2",
    "qdd1",
    "joint1",
    "link2_mass",
    "pi",
    "tip",
    "base_link",
    "nope",
    "sin",
    "cos",
    "tan",
    "exp",
    "ln",
    "sqrt",
    "x",
    "y",
    "z",
    "dist",
    "(",
    ")",
    ",",
    "+",
    "-",
    "\u{2212}",
    "*",
    "/",
    "^",
    "1",
    "0",
    "2.5",
    "1e-3",
    "1e400",
    ".",
    "e",
    "1.2.3",
    "$",
    "é",
    "\t",
    " ",
    "x(tip)",
    "dist(tip, link1)",
    "1/0",
    "ln(0)",
    "sqrt(-1)",
];

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(FRAGMENTS), 0..24).prop_map(|v| v.concat())
}

fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        (0u32..10).prop_map(f64::from),
        prop::sample::select(vec![0.5, 1.5, 1e-3, 0.85, 2.25, 1e-7, 123.456]),
        0.0f64..10.0,
    ]
}

fn leaf() -> impl Strategy<Value = Expr> {
    prop_oneof![
        num().prop_map(|value| Expr::Num { value, column: 0 }),
        prop::sample::select(vec![
            "q1",
            "q2",
            "qd1",
            "qdot2",
            "joint1",
            "link1_mass",
            "pi"
        ])
        .prop_map(|n| Expr::Name {
            name: n.into(),
            column: 0
        }),
        (
            prop::sample::select(vec!["x", "y", "z"]),
            prop::sample::select(vec!["tip", "link1"])
        )
            .prop_map(|(f, fr)| Expr::Call {
                name: f.into(),
                args: vec![Expr::Name {
                    name: fr.into(),
                    column: 0
                }],
                column: 0
            }),
        Just(Expr::Call {
            name: "dist".into(),
            args: vec![
                Expr::Name {
                    name: "tip".into(),
                    column: 0
                },
                Expr::Name {
                    name: "base_link".into(),
                    column: 0
                }
            ],
            column: 0
        }),
    ]
}

fn expr() -> impl Strategy<Value = Expr> {
    leaf().prop_recursive(5, 40, 2, |inner| {
        prop_oneof![
            inner.clone().prop_map(|e| Expr::Neg {
                operand: Box::new(e),
                column: 0
            }),
            (
                prop::sample::select(vec![
                    BinOp::Add,
                    BinOp::Sub,
                    BinOp::Mul,
                    BinOp::Div,
                    BinOp::Pow
                ]),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(op, l, r)| Expr::Binary {
                    op,
                    lhs: Box::new(l),
                    rhs: Box::new(r),
                    column: 0
                }),
            (
                prop::sample::select(vec!["sin", "cos", "tan", "exp", "ln", "sqrt"]),
                inner
            )
                .prop_map(|(f, a)| Expr::Call {
                    name: f.into(),
                    args: vec![a],
                    column: 0
                }),
        ]
    })
}

/// The tree with every column set to 0 (the generated trees have no columns).
fn strip(e: &Expr) -> Expr {
    match e {
        Expr::Num { value, .. } => Expr::Num {
            value: *value,
            column: 0,
        },
        Expr::Name { name, .. } => Expr::Name {
            name: name.clone(),
            column: 0,
        },
        Expr::Neg { operand, .. } => Expr::Neg {
            operand: Box::new(strip(operand)),
            column: 0,
        },
        Expr::Binary { op, lhs, rhs, .. } => Expr::Binary {
            op: *op,
            lhs: Box::new(strip(lhs)),
            rhs: Box::new(strip(rhs)),
            column: 0,
        },
        Expr::Call { name, args, .. } => Expr::Call {
            name: name.clone(),
            args: args.iter().map(strip).collect(),
            column: 0,
        },
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

proptest! {
    #[test]
    fn token_soup_never_panics(src in token_soup()) {
        let model = two_link();
        let scope = Scope::new(&model);
        if let Err(e) = scope.parse(&src) {
            // the rendering helper works for every error
            let _ = e.render(&src).to_string();
            prop_assert!(e.column >= 1 && e.column <= src.chars().count() + 1);
        }
        let _ = derive_barriers(&model, &[BarrierSpec::new("b", src.clone())]);
    }

    #[test]
    fn arbitrary_text_never_panics(src in "\\PC{0,60}") {
        let model = two_link();
        let _ = Scope::new(&model).parse(&src);
        let _ = derive_barriers(&model, &[BarrierSpec::new("b", src)]);
    }

    #[test]
    fn printed_expressions_reparse_to_equal_graphs(
        e in expr(),
        q in prop::array::uniform2(-3.0f64..3.0),
        qd in prop::array::uniform2(-3.0f64..3.0),
    ) {
        let printed = e.to_string();
        let back = parse(&printed).map_err(|err| {
            TestCaseError::fail(format!("{printed}: {}", err.render(&printed)))
        })?;
        // the same tree, up to columns
        prop_assert_eq!(strip(&back), e.clone(), "{}", printed);

        let model = two_link();
        let (s1, s2) = (Scope::new(&model), Scope::new(&model));
        let p = model.default_parameters();
        let env = Env { q: &q, qd: &qd, params: &p, ..Env::default() };
        match (s1.build(&e), s2.build(&back)) {
            (Ok(a), Ok(b)) => {
                let va = s1.context().eval(&[a.value], &env)[0];
                let vb = s2.context().eval(&[b.value], &env)[0];
                prop_assert!(same(va, vb), "{}: {} vs {}", printed, va, vb);
                prop_assert_eq!(a.warnings.len(), b.warnings.len());
            }
            (Err(a), Err(b)) => prop_assert_eq!(a.kind.to_string(), b.kind.to_string()),
            (a, b) => prop_assert!(false, "{}: {:?} vs {:?}", printed, a.is_ok(), b.is_ok()),
        }
    }
}
