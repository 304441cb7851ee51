//! Compiles the project's `assets/envs/*.toml` and `assets/urdf/*.urdf` into the crate, so the
//! built-in env spec files work wherever the binary runs and adding one needs no code.

use std::path::Path;

fn main() {
    // Read at run time: a build script compiled for another checkout (a target directory shared
    // between clones) would otherwise look in that one's folders.
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest).join("../..");
    let mut out =
        String::from("/// `(path relative to the project, text)` of every compiled-in asset.\n");
    out.push_str("pub const ASSETS: &[(&str, &str)] = &[\n");
    for (dir, ext) in [("assets/envs", "toml"), ("assets/urdf", "urdf")] {
        let full = root.join(dir);
        println!("cargo:rerun-if-changed={}", full.display());
        // A missing folder is a broken checkout: fail the build rather than ship no envs.
        let entries = std::fs::read_dir(&full)
            .unwrap_or_else(|e| panic!("{}: {e} (the built-in env assets)", full.display()));
        let mut files: Vec<_> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            let abs = f.canonicalize().unwrap_or(f.clone());
            out.push_str(&format!(
                "    ({:?}, include_str!({:?})),\n",
                format!("{dir}/{name}"),
                abs.display().to_string()
            ));
        }
    }
    out.push_str("];\n");
    let dest = Path::new(&std::env::var("OUT_DIR").unwrap()).join("embedded_assets.rs");
    std::fs::write(dest, out).unwrap();
}
