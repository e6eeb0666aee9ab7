//! Stamps the commit into `aerofit --version` (`AEROFIT_COMMIT`): the short hash of `HEAD`, or
//! `unknown commit` when the source is not a git checkout (a tarball, a vendored copy) or git
//! is not installed. Uncommitted changes are not marked: the script reruns when `HEAD` moves,
//! not on every edit, so such a mark would go stale.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(hash) if !hash.is_empty() => format!("commit {hash}"),
        _ => "unknown commit".to_owned(),
    };
    println!("cargo:rustc-env=AEROFIT_COMMIT={commit}");
    // Rerun when HEAD moves (a checkout, or a commit on the current branch). Only existing
    // paths are named: cargo reruns a build script on every build when a named path is missing.
    if let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        let git_dir = Path::new(&git_dir);
        let mut watched = vec![git_dir.join("HEAD")];
        if let Ok(head) = std::fs::read_to_string(git_dir.join("HEAD"))
            && let Some(reference) = head.trim().strip_prefix("ref: ")
        {
            watched.push(git_dir.join(reference));
            watched.push(git_dir.join("packed-refs"));
        }
        for path in watched.iter().filter(|p| p.exists()) {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
