//! Runs the pytest suite of the Python package (`crates/granbub-py/tests/python`: the model
//! against the CLI to 1e-12, errors, a tiny run's `state_hash` against the CLI's, Ctrl-C with a
//! checkpoint that `granbub resume` continues, the example notebook) with the interpreter of
//! `<repo>/.venv`, where `.ci/setup-python.sh` installs the freshly built `granbub` wheel.
//!
//! The CLI it compares with is the `granbub` binary of this build (`target/<profile>/granbub`,
//! built by `cargo test --workspace`). With `CI=true` a missing venv, wheel or binary is a
//! failure; elsewhere the test prints a warning and returns.

use std::path::{Path, PathBuf};
use std::process::Command;

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Fails under CI, warns elsewhere; returns whether the test should go on.
fn require(ok: bool, what: &str) -> bool {
    if ok {
        return true;
    }
    assert!(
        !in_ci(),
        "{what} (CI=true: the Python tests must run; see .ci/setup-python.sh)"
    );
    eprintln!("warning: Python package tests not run: {what}");
    false
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("crates/granbub-py lies two folders below the repository")
        .to_path_buf()
}

/// `target/<profile>/granbub` beside this test's `deps/` folder.
fn cli_binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let bin = exe.parent()?.parent()?.join("granbub");
    bin.is_file().then_some(bin)
}

#[test]
fn pytest_suite_of_the_python_package_passes() {
    let repo = repo();
    let python = repo.join(".venv/bin/python");
    if !require(
        python.is_file(),
        &format!("no {} (run .ci/setup-python.sh)", python.display()),
    ) {
        return;
    }
    let probe = Command::new(&python)
        .args([
            "-c",
            "import granbub, pytest, nbclient, numpy; print(granbub.__file__)",
        ])
        .current_dir(&repo)
        .output()
        .expect("run the venv's python");
    if !require(
        probe.status.success(),
        &format!(
            "the granbub wheel or pytest/nbclient is not installed in .venv: {}",
            String::from_utf8_lossy(&probe.stderr).trim()
        ),
    ) {
        return;
    }
    let Some(cli) = cli_binary() else {
        require(
            false,
            "the granbub binary of this build is missing (run `cargo test --workspace` or `cargo build -p granbub-cli`)",
        );
        return;
    };
    let out = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "crates/granbub-py/tests/python",
            "-q",
            "-p",
            "no:cacheprovider",
        ])
        .env("GRANBUB_BIN", &cli)
        .current_dir(&repo)
        .output()
        .expect("run pytest");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "pytest failed ({})", out.status);
    assert!(
        stdout.contains(" passed") && !stdout.contains(" skipped"),
        "pytest ran no test or skipped some: {stdout}"
    );
}
