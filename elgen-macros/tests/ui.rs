//! Compile-fail tests pinning the wording of the derive macro's errors (trybuild).
//! Regenerate the expected output after a deliberate change with
//! `TRYBUILD=overwrite cargo test -p elgen-macros --test ui`.
#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
