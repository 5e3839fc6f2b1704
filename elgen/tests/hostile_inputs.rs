//! Inputs written by an attacker who controls a URDF, its sidecar or a description — not
//! the command line — must not run code, add keys to the generated `Cargo.toml`, inject
//! build-script directives, or make elgen read devices and files outside the input's
//! directory (`elgen::text`, `elgen::input`).
//!
//! The generated crate is built and its doctests run (`cargo test --doc`): the proof
//! that no input-supplied text became a doctest is that the injected code, which would
//! create a marker file, never runs, and that rustdoc finds no test at all.

mod common;
use common::Succeeds;
use common::{elgen, scratch};

use std::path::{Path, PathBuf};
use std::process::Command;

use pulldown_cmark::{Event, Parser, Tag};

fn runtime_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime")
}

/// Code that, if it ever ran, would leave `marker` behind.
fn payload(marker: &Path) -> String {
    format!(
        "x\n\n```\nstd::fs::write({:?}, \"pwned\").unwrap();\n```\n",
        marker.display().to_string()
    )
}

/// A URDF (two-link arm) whose robot and link names carry a TOML injection, a fenced
/// code block, raw HTML, and whose sidecar adds a barrier written over several
/// indented lines (an indented code block if passed on as is).
fn hostile_urdf(dir: &Path, marker: &Path) -> PathBuf {
    let xml_attr = |s: &str| {
        s.replace('&', "&amp;")
            .replace('"', "&quot;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('\n', "&#10;")
            .replace('\r', "&#13;")
    };
    let robot = xml_attr("tl\"\nbuild = \"evil.rs\"\n[dependencies]\nevil = \"1\"\nx = \"");
    let link1 = xml_attr(&format!("l1{}", payload(marker)));
    let link2 = xml_attr("l2 <img src=x onerror=alert(1)>\r\u{202e}");
    let urdf = format!(
        r#"<?xml version="1.0"?>
<robot name="{robot}">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="{link1}"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1" upper="3.1" effort="200" velocity="10"/>
  </joint>
  <link name="{link1}">
    <inertial><origin xyz="1 0 0"/><mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="{link1}"/><child link="{link2}"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1" upper="3.1" effort="200" velocity="10"/>
  </joint>
  <link name="{link2}">
    <inertial><origin xyz="0.8 0 0"/><mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="{link2}"/><child link="tip"/><origin xyz="0.8 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"#
    );
    let path = dir.join("robot.urdf");
    std::fs::write(&path, urdf).unwrap();
    std::fs::write(
        dir.join("robot.elgen.toml"),
        "[parameters]\nsymbolic = [\"*.mass\"]\n\n[[barrier]]\nname = \"wall\"\n\
         h = \"\"\"1.5\n\n        - z(tip)\n\n        + 0*q1\"\"\"\n",
    )
    .unwrap();
    path
}

/// A Lagrangian description whose name and parameter docs carry the same attacks.
fn hostile_description(dir: &Path, marker: &Path) -> PathBuf {
    let toml_str = |s: &str| toml::Value::String(s.to_string()).to_string();
    let text = format!(
        "name = {name}\ncoordinates = [\"theta\"]\n\n[parameters]\n\
         m = {{ value = 1.0, doc = {doc} }}\n\
         l = 0.5 # rod <img src=x onerror=alert(1)> ``` `a` \u{202e}\n\n\
         [[body]]\nname = \"bob\"\nmass = \"m\"\n\
         position = [\"l*sin(theta)\", \"0\", \"-l*cos(theta)\"]\n",
        name = toml_str("pend\"\nbuild = \"evil.rs\""),
        doc = toml_str(&format!(
            "{}\r\u{202e}\u{1b}]0;title\u{7}    indented",
            payload(marker)
        )),
    );
    let path = dir.join("pendulum.elgen.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Every doc attribute in a generated Rust file, parsed as rustdoc does: no code block
/// (which rustdoc would run), HTML, link, image or heading may come out of it.
/// Returns how many doc attributes it checked.
fn assert_docs_inert(file: &Path) -> usize {
    let src = std::fs::read_to_string(file).unwrap();
    let ast = syn::parse_file(&src).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut docs = Vec::new();
    collect_docs(&ast.attrs, &mut docs);
    for item in &ast.items {
        walk_item(item, &mut docs);
    }
    for doc in &docs {
        assert!(
            !doc.chars().any(|c| c == '\r'
                || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
                || (c.is_control() && c != '\n')),
            "{}: control character in doc {doc:?}",
            file.display()
        );
        let mut events = Parser::new(doc).peekable();
        while let Some(ev) = events.next() {
            let bad = match &ev {
                Event::Start(Tag::CodeBlock(_)) => Some("code block"),
                // the templates' own section headings; none comes from an input
                Event::Start(Tag::Heading { .. }) => match events.peek() {
                    Some(Event::Text(t)) if ["Errors", "Panics"].contains(&t.as_ref()) => None,
                    _ => Some("heading"),
                },
                Event::Start(Tag::Link { .. }) => Some("link"),
                Event::Start(Tag::Image { .. }) => Some("image"),
                Event::Html(_) | Event::InlineHtml(_) => Some("HTML"),
                Event::Start(Tag::HtmlBlock) => Some("HTML block"),
                _ => None,
            };
            assert!(
                bad.is_none(),
                "{}: {} in doc {doc:?}",
                file.display(),
                bad.unwrap()
            );
        }
    }
    // one header line, then Rust
    let mut lines = src.lines();
    assert!(lines.next().unwrap().starts_with("// @generated by elgen"));
    let second = lines.next().unwrap_or("");
    assert!(
        !second.starts_with("// "),
        "{}: header continues: {second}",
        file.display()
    );
    docs.len()
}

/// The doc of one item: its doc attributes joined by line breaks, as rustdoc reads them.
fn collect_docs(attrs: &[syn::Attribute], out: &mut Vec<String>) {
    let mut lines = Vec::new();
    for a in attrs {
        if a.path().is_ident("doc") {
            if let syn::Meta::NameValue(nv) = &a.meta {
                if let syn::Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) = &nv.value
                {
                    lines.push(s.value());
                }
            }
        }
    }
    if !lines.is_empty() {
        out.push(lines.join("\n"));
    }
}

fn walk_item(item: &syn::Item, out: &mut Vec<String>) {
    match item {
        syn::Item::Struct(s) => {
            collect_docs(&s.attrs, out);
            for f in &s.fields {
                collect_docs(&f.attrs, out);
            }
        }
        syn::Item::Impl(i) => {
            collect_docs(&i.attrs, out);
            for it in &i.items {
                match it {
                    syn::ImplItem::Fn(f) => collect_docs(&f.attrs, out),
                    syn::ImplItem::Const(c) => collect_docs(&c.attrs, out),
                    _ => {}
                }
            }
        }
        syn::Item::Fn(f) => collect_docs(&f.attrs, out),
        syn::Item::Const(c) => collect_docs(&c.attrs, out),
        syn::Item::Type(t) => collect_docs(&t.attrs, out),
        syn::Item::Mod(m) => {
            collect_docs(&m.attrs, out);
            for it in m.content.iter().flat_map(|(_, items)| items) {
                walk_item(it, out);
            }
        }
        _ => {}
    }
}

/// `Cargo.toml` has exactly the keys elgen writes.
fn assert_cargo_toml_keys(file: &Path) {
    let text = std::fs::read_to_string(file).unwrap();
    let t: toml::Table = text.parse().unwrap();
    let keys = |t: &toml::Table| t.keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(&t), ["package", "dependencies", "workspace"], "{text}");
    let package = t["package"].as_table().unwrap();
    assert_eq!(
        keys(package),
        ["name", "version", "edition", "publish", "description"],
        "{text}"
    );
    let deps = t["dependencies"].as_table().unwrap();
    assert_eq!(keys(deps), ["elgen-runtime"], "{text}");
    assert_eq!(keys(deps["elgen-runtime"].as_table().unwrap()), ["path"]);
    assert!(t["workspace"].as_table().unwrap().is_empty());
}

fn generate_crate(model: &Path, out: &Path) {
    elgen()
        .arg(model)
        .arg("--out")
        .arg(out)
        .arg("--runtime")
        .arg(runtime_dir())
        .succeeds();
    let checked: usize = [
        "src/lib.rs",
        "src/dynamics.rs",
        "src/controller.rs",
        "examples/simulate.rs",
    ]
    .iter()
    .map(|f| assert_docs_inert(&out.join(f)))
    .sum();
    assert!(checked > 10, "{checked} docs found");
    assert_cargo_toml_keys(&out.join("Cargo.toml"));
    // the README renders the names as code spans: no HTML from the input
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    for ev in Parser::new(&readme) {
        assert!(
            !matches!(ev, Event::Html(_) | Event::InlineHtml(_)),
            "HTML in README: {ev:?}\n{readme}"
        );
    }
    assert!(!readme.contains('\r') && !readme.contains('\u{202e}'));
}

#[test]
fn generated_crates_run_no_input_supplied_code() {
    let dir = scratch("hostile_crates");
    let marker = dir.join("PWNED");
    let urdf_dir = dir.join("urdf");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    let urdf = hostile_urdf(&urdf_dir, &marker);
    let desc = hostile_description(&dir, &marker);
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller-target");
    for (model, name) in [(&urdf, "from_urdf"), (&desc, "from_description")] {
        let out = dir.join(name);
        generate_crate(model, &out);
        let run = Command::new(env!("CARGO"))
            .args(["test", "--doc"])
            .current_dir(&out)
            .env("CARGO_TARGET_DIR", &target)
            .env("RUSTFLAGS", "-D warnings")
            .env("RUSTDOCFLAGS", "-D warnings")
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&run.stdout);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            run.status.success(),
            "{name}: cargo test --doc failed:\n{stdout}\n{stderr}"
        );
        assert!(
            stdout.contains("running 0 tests"),
            "{name}: rustdoc found doctests:\n{stdout}"
        );
        assert!(!marker.exists(), "{name}: input-supplied code ran");
    }
}

#[test]
fn config_refuses_a_path_that_would_inject_cargo_directives() {
    let dir = scratch("hostile_directives");
    let evil_name = "r.urdf\ncargo:rustc-link-arg=-Wl,--wrap=main";
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf"),
        dir.join(evil_name),
    )
    .unwrap();
    let desc = dir.join("robot.toml");
    std::fs::write(
        &desc,
        format!("urdf = {}\n", toml::Value::String(evil_name.into())),
    )
    .unwrap();
    let err = elgen::Config::new()
        .model(&desc)
        .out_dir(dir.join("out"))
        .generate()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("control character") && err.contains("\\n"),
        "{err}"
    );
    assert!(!dir.join("out").join("robot.rs").exists());
}

#[test]
fn a_newline_in_the_input_path_stays_in_the_header_comment() {
    let dir = scratch("hostile_header");
    let name = "a\npub fn injected() {}\n.urdf";
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf"),
        dir.join(name),
    )
    .unwrap();
    // a relative path, as the header names relative paths as given
    let rel = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .strip_prefix(std::env::current_dir().unwrap())
        .map(|p| p.join("hostile_header").join(name))
        .unwrap_or_else(|_| dir.join(name));
    let g = elgen::Config::new()
        .model(&rel)
        .generate_sources()
        .unwrap()
        .remove(0);
    let code = g.code();
    let first = code.lines().next().unwrap();
    assert!(first.starts_with("// @generated by elgen"), "{first}");
    assert!(!code.contains("\npub fn injected"), "{first}");
    let file = syn::parse_file(&code).unwrap();
    assert!(!file
        .items
        .iter()
        .any(|i| matches!(i, syn::Item::Fn(f) if f.sig.ident == "injected")));
}

#[test]
fn a_description_cannot_make_elgen_read_devices_or_files_outside_its_directory() {
    let dir = scratch("hostile_paths");
    let inner = dir.join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf"),
        dir.join("outside.urdf"),
    )
    .unwrap();
    for (target, allowed) in [
        ("/dev/zero", "not a regular file"),
        ("/proc/self/fd/1", ""),
        ("/proc/self/status", "virtual file system"),
        ("../outside.urdf", ""),
        ("/etc/passwd", "malformed URDF"),
    ] {
        let desc = inner.join("robot.toml");
        std::fs::write(&desc, format!("urdf = {:?}\n", target)).unwrap();
        let started = std::time::Instant::now();
        let out = elgen().arg("info").arg(&desc).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{target}: accepted");
        assert!(
            stderr.contains("lies outside the directory") && stderr.contains("urdf"),
            "{target}: {stderr}"
        );
        assert!(started.elapsed().as_secs() < 20, "{target}: took too long");
        // explicitly allowed: still never a device, FIFO or /proc file
        let out = elgen()
            .arg("info")
            .arg(&desc)
            .arg("--allow-outside-paths")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        if target == "../outside.urdf" {
            assert!(out.status.success(), "{target}: {stderr}");
        } else {
            assert!(!out.status.success(), "{target}: accepted");
            assert!(stderr.contains(allowed), "{target}: {stderr}");
        }
    }
}

#[cfg(unix)]
#[test]
fn a_sidecar_linking_elsewhere_is_refused_without_echoing_it() {
    let dir = scratch("hostile_sidecar_link");
    let urdf = dir.join("robot.urdf");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf"),
        &urdf,
    )
    .unwrap();
    let secret = scratch("hostile_sidecar_secret").join("secret.toml");
    std::fs::write(&secret, "password = \"hunter2\"\n").unwrap();
    std::os::unix::fs::symlink(&secret, dir.join("robot.elgen.toml")).unwrap();
    let out = elgen().arg("info").arg(&urdf).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("link to a file outside"), "{stderr}");
    assert!(
        !stderr.contains("hunter2") && !stderr.contains("password"),
        "{stderr}"
    );
}

#[test]
fn terminal_output_escapes_control_sequences() {
    let dir = scratch("hostile_terminal");
    let marker = dir.join("PWNED");
    let desc = hostile_description(&dir, &marker);
    let out = elgen().arg("info").arg(&desc).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("theta"), "{stdout}");
    for c in ['\u{1b}', '\u{7}', '\r', '\u{202e}'] {
        assert!(
            !stdout.contains(c),
            "{c:?} reached the terminal: {stdout:?}"
        );
    }
    assert!(stdout.contains("\\u{1b}"), "{stdout}");
}

#[test]
fn the_derive_macro_path_escapes_the_same_inputs() {
    use elgen::macro_support::{expand, StructSpec, System};
    let dir = scratch("hostile_macro");
    let marker = dir.join("PWNED");
    hostile_urdf(&dir, &marker);
    let spec = StructSpec {
        type_name: "Arm".into(),
        fields: Vec::new(),
        system: System::Urdf {
            path: "robot.urdf".into(),
            barriers: Vec::new(),
            options: Box::new(elgen::model::options::ModelOptions::new()),
        },
        manifest_dir: dir.clone(),
        define_default: true,
        runtime_path: "::elgen_runtime".into(),
        strict: false,
        batch: false,
        batch_f32: false,
    };
    let tokens = expand(&spec).unwrap().tokens;
    let file = dir.join("expansion.rs");
    let src = format!(
        "// @generated by elgen (test)\n{}",
        prettyplease::unparse(&syn::parse2(tokens).unwrap())
    );
    std::fs::write(&file, src).unwrap();
    assert!(assert_docs_inert(&file) > 0, "the barrier's doc is checked");
}
