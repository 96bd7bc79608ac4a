//! Soak: a long capture keeps its process memory flat after warm-up (and ends with no GPU
//! allocation left, which `capture` checks itself). The long runs are in docs/RELIABILITY.md.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_long_capture_keeps_memory_flat() {
    let frames: usize = std::env::var("MARROW_SOAK_FRAMES")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(1500);
    let dir = std::env::temp_dir().join(format!("marrow-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args([
            "capture",
            "--frames",
            &frames.to_string(),
            "--size",
            "64x48",
            "--out",
            dir.to_str().unwrap(),
        ])
        .env("MARROW_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let count = || std::fs::read_dir(&dir).map_or(0, |d| d.count());
    let start = Instant::now();
    let mut samples = Vec::new();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let out = child.wait_with_output().unwrap();
            assert!(status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            break;
        }
        let done = count();
        if let Some(rss) = rss_kib(child.id()) {
            samples.push((done, rss));
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "soak did not finish"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(count(), frames);
    // After the first fifth (pipelines compiled, buffers made), resident memory may wobble
    // but must not climb with the frame count.
    let warm: Vec<u64> = samples
        .iter()
        .filter(|(d, _)| *d >= frames / 5)
        .map(|(_, r)| *r)
        .collect();
    assert!(warm.len() >= 4, "too few samples: {samples:?}");
    let first = warm[..warm.len() / 4].iter().max().copied().unwrap();
    let last = warm[warm.len() * 3 / 4..].iter().max().copied().unwrap();
    println!(
        "resident memory after warm-up {first} KiB, at the end {last} KiB, over {frames} frames"
    );
    assert!(
        last <= first + 4096,
        "memory grew from {first} KiB to {last} KiB"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
