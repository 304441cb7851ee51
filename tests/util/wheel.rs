//! Public models from a wheel on PyPI: downloaded once into a test's target folder and unpacked
//! there (the root crate's `tests/public_arms.rs` and `crates/sim/tests/mjcf.rs` share it).

use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

/// Held while a wheel is downloaded and unpacked: a test binary's tests run on threads, and two
/// unpacking into one folder at once race in zipfile's makedirs (one fails with
/// `FileExistsError`).
static UNPACKING: Mutex<()> = Mutex::new(());

/// Downloads `requirement`'s wheel (e.g. `"gymnasium==1.4.0"`) into `root/wheel` and unpacks into
/// `root` its files whose names start with one of `prefixes` and end with `suffix`. `holds` says
/// what the test needs from it, for the message that fails the test when the download does.
///
/// Safe to call from every test that needs the files, on any thread: the work is done once, under
/// a lock, and a marker file written after the last file is unpacked (naming what was asked for)
/// makes every later call, in this test binary or the next run, return at once.
pub fn unpack_wheel(root: &Path, requirement: &str, holds: &str, prefixes: &[&str], suffix: &str) {
    // A test that failed while holding the lock left no marker: the next one simply retries.
    let _held = UNPACKING.lock().unwrap_or_else(|e| e.into_inner());
    let marker = root.join(".unpacked");
    let asked = format!("{requirement}\n{suffix}\n{}\n", prefixes.join("\n"));
    if std::fs::read_to_string(&marker).is_ok_and(|done| done == asked) {
        return;
    }
    let wheels = root.join("wheel");
    let out = Command::new("python3")
        .args([
            "-m",
            "pip",
            "download",
            "--quiet",
            "--no-deps",
            "--only-binary=:all:",
            "-d",
        ])
        .arg(&wheels)
        .arg(requirement)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "cannot download the {requirement} wheel ({holds}): {}\n\
         fix it with: python3 -m pip download --no-deps --only-binary=:all: -d {} {requirement}",
        String::from_utf8_lossy(&out.stderr),
        wheels.display()
    );
    let name = requirement.split("==").next().unwrap_or(requirement);
    let script = r#"
import glob, sys, zipfile
z = zipfile.ZipFile(glob.glob(sys.argv[1] + "/" + sys.argv[3] + "-*.whl")[0])
keep = tuple(sys.argv[5:])
for n in z.namelist():
    if n.startswith(keep) and n.endswith(sys.argv[4]):
        z.extract(n, sys.argv[2])
"#;
    let out = Command::new("python3")
        .args(["-c", script])
        .arg(&wheels)
        .arg(root)
        .arg(name)
        .arg(suffix)
        .args(prefixes)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "cannot unpack the {requirement} wheel: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&marker, asked)
        .unwrap_or_else(|e| panic!("cannot write {}: {e}", marker.display()));
}
