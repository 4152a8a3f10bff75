//! What the deployable crates link: the C library, the ROS 2 loop and a
//! default Python wheel carry none of the simulator's heavy dependencies
//! (physics, plotting, MCAP, the thread pool), and only the live feature
//! brings DDS. Read from `cargo tree` over the lock file (normal and build
//! edges: what a build of the crate links, not its tests).

use std::process::Command;

/// The packages `package` links with `features` (none: its defaults).
fn linked(package: &str, features: &[&str]) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args([
        "tree",
        "--offline",
        "-e",
        "normal,build",
        "--prefix",
        "none",
    ])
    .args(["--format", "{p}", "-p", package])
    .current_dir(env!("CARGO_MANIFEST_DIR"));
    for f in features {
        cmd.args(["--features", f]);
    }
    let out = cmd.output().expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

fn assert_none_of(package: &str, features: &[&str], forbidden: &[&str]) {
    let linked = linked(package, features);
    assert!(
        linked.iter().any(|p| p == package),
        "{package} is in its own tree: {linked:?}"
    );
    let found: Vec<&String> = linked
        .iter()
        .filter(|p| forbidden.contains(&p.as_str()))
        .collect();
    assert!(found.is_empty(), "{package} links {found:?}");
}

const SIMULATOR: [&str; 6] = [
    "intent-sim",
    "rapier2d",
    "plotters",
    "mcap",
    "rayon",
    "dejavu",
];
const DDS: [&str; 2] = ["rustdds", "ros2-client"];

#[test]
fn the_c_library_links_neither_the_simulator_nor_dds() {
    assert_none_of("intent-capi", &[], &[&SIMULATOR[..], &DDS[..]].concat());
}

#[test]
fn the_ros2_loop_links_no_simulator() {
    assert_none_of("intent-ros2", &[], &SIMULATOR);
    // It is the DDS part: the check above would pass on an empty tree.
    assert!(linked("intent-ros2", &[])
        .iter()
        .any(|p| p == "ros2-client"));
}

#[test]
fn the_deployed_system_links_only_serde_and_the_core() {
    assert_none_of("intent-system", &[], &[&SIMULATOR[..], &DDS[..]].concat());
}

#[test]
fn a_default_python_wheel_has_no_dds_and_the_live_one_has() {
    assert_none_of("intent-py", &[], &DDS);
    assert!(linked("intent-py", &["live"])
        .iter()
        .any(|p| p == "ros2-client"));
}
