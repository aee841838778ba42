//! Records the git revision the extension is built from, for
//! `sphere.__version__` (`0.1.0+g<hash>`, `+unknown` outside a checkout).

use std::process::Command;

fn main() {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let revision = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(hash) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            format!("g{hash}{}", if dirty { ".dirty" } else { "" })
        }
        None => "unknown".to_string(),
    };
    println!("cargo:rustc-env=SPHERE_REVISION={revision}");
    // Every commit and checkout appends to logs/HEAD; edits change the index.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        for file in ["HEAD", "logs/HEAD", "index"] {
            println!("cargo:rerun-if-changed={dir}/{file}");
        }
    }
    // An edit of the sources makes the build dirty (cargo rebuilds then anyway).
    println!("cargo:rerun-if-changed=../../src");
    println!("cargo:rerun-if-changed=src");
}
