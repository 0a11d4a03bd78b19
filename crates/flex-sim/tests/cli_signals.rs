//! The `flex-sim` binary as a running process: SIGINT and SIGTERM stop a run and leave a
//! finished MCAP file (exit status 130 for both: one `ctrlc` handler catches them and cannot
//! tell them apart); a write that fails (a file-size limit, like a full disk) ends the run with
//! an I/O error and leaves a file the lenient reader reads.
//!
//! Unix only: the signals are sent with the `kill` command and the size limit is set with
//! bash's `ulimit -f`.
#![cfg(unix)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use flex_sim::{Channel, read_mcap, read_mcap_lenient};

const BIN: &str = env!("CARGO_BIN_EXE_flex-sim");

/// A fresh path in the system temporary directory.
fn temp_path(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!(
        "flex-sim-cli-signals-{}-{name}.mcap",
        std::process::id()
    ));
    let _ = std::fs::remove_file(&path);
    path
}

/// Waits for `child` to exit, at most `limit`; kills it (and fails) otherwise.
fn wait_exit(child: &mut Child, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("flex-sim did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until the file at `path` holds more than `bytes` bytes (the run is under way).
fn wait_for_data(child: &mut Child, path: &Path, bytes: u64) {
    let start = Instant::now();
    loop {
        let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        if len > bytes {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("flex-sim exited early ({status}) with {len} bytes written");
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("no data in {} after 30 s ({len} bytes)", path.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts a long run, waits for data, sends `signal` and checks the exit and the file.
fn signal_finishes_file(signal: &str, name: &str) {
    let path = temp_path(name);
    let mut child = Command::new(BIN)
        .args(["run", "panda-elastic-fl", "--duration", "200", "--out"])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Past the header and the first flushed chunk.
    wait_for_data(&mut child, &path, 16 * 1024);
    let kill = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success(), "kill {signal} failed: {kill}");
    let status = wait_exit(&mut child, Duration::from_secs(20));
    let stderr = std::io::read_to_string(child.stderr.take().unwrap()).unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "{signal}: {status}, stderr: {stderr}"
    );
    assert!(stderr.contains("interrupted"), "stderr: {stderr}");
    let log = read_mcap(&path).unwrap_or_else(|e| panic!("{signal}: strict read failed: {e}"));
    assert!(log.truncated.is_none());
    let robot = log.channel(Channel::Robot).len();
    assert!(robot > 0, "{signal}: no /robot records");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn sigint_finishes_the_file() {
    signal_finishes_file("-INT", "sigint");
}

#[test]
fn sigterm_finishes_the_file() {
    signal_finishes_file("-TERM", "sigterm");
}

/// Under a 64 KiB file-size limit with SIGXFSZ ignored, writes fail with EFBIG ("File too
/// large"), as on a full disk.
#[test]
fn failed_write_is_an_io_error_and_the_file_reads_leniently() {
    let path = temp_path("xfsz");
    // bash's `ulimit -f` counts 1024-byte blocks (512 only in POSIX mode): 64 KiB.
    let out = Command::new("bash")
        .args([
            "-c",
            "trap '' XFSZ; ulimit -f 64; exec \"$0\" run panda-elastic-fl --duration 20 --out \"$1\"",
            BIN,
        ])
        .arg(&path)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}, stderr: {stderr}",
        out.status
    );
    assert!(
        stderr.contains("I/O error") && stderr.contains("File too large"),
        "stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    let len = std::fs::metadata(&path).unwrap().len();
    assert!(len <= 64 * 1024, "{len} bytes, over the limit");
    assert!(
        read_mcap(&path).is_err(),
        "the strict reader accepted a cut file"
    );
    let log = read_mcap_lenient(&path).unwrap();
    assert!(!log.channel(Channel::Robot).is_empty(), "no /robot records");
    assert!(
        log.truncated.is_some(),
        "the cut file was not reported truncated"
    );
    let _ = std::fs::remove_file(&path);
}
