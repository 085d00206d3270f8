//! `cp-ppo reproduce` end to end, as CI's smoke run: Table 4's six variants, one seed, two
//! rollouts each (the first is the calibration's burn-in), into a temporary folder; then again, which must train nothing.
//! Run with `--release` (a few seconds).

use std::path::Path;
use std::process::Command;

fn reproduce(out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args([
            "reproduce",
            "table4",
            "--seeds",
            "1",
            "--total-steps",
            "8192",
            "--jobs",
            "2",
        ])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn table4_smoke_run_writes_runs_summary_and_plots_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let first = reproduce(tmp.path());
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert!(first.status.success(), "{stderr}");
    let dir = tmp.path().join("table4");

    let runs = std::fs::read_to_string(dir.join("runs.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = runs
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6, "six variants x one seed");
    for line in &lines {
        assert_eq!(line["env"], "Pendulum-v1");
        assert!(line["final_reward"].as_f64().unwrap().is_finite(), "{line}");
        assert!(line["wall_seconds"].as_f64().unwrap() > 0.0);
        assert_eq!(line["config"]["total_steps"], 8192);
        let curve = dir
            .join("curves")
            .join(format!("{}.jsonl", line["id"].as_str().unwrap()));
        let curve = std::fs::read_to_string(curve).unwrap();
        let first_point: serde_json::Value =
            serde_json::from_str(curve.lines().next().unwrap()).unwrap();
        assert!(first_point["step"].as_u64().unwrap() > 0);
    }
    // Vanilla PPO has no intervals; full CP-PPO reports all three coverages.
    let full = lines.iter().find(|l| l["variant"] == "v5-full").unwrap();
    for field in [
        "coverage_online",
        "coverage_window",
        "coverage_eval",
        "q_hat",
    ] {
        assert!(full[field].is_number(), "{field}: {full}");
    }
    assert!(lines[0]["coverage_online"].is_null());

    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("| Variant |"), "{summary}");
    assert!(summary.contains("| --- |"), "{summary}");
    assert!(summary.contains("(5) CP-PPO full"), "{summary}");

    let png = std::fs::read(dir.join("learning_curves.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert!(png.len() > 10_000, "a real picture, {} bytes", png.len());

    let second = reproduce(tmp.path());
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(second.status.success(), "{stderr}");
    assert!(
        stderr.contains("0 run(s) trained, 6 already finished"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("runs.jsonl")).unwrap(),
        runs
    );
}

#[test]
fn an_unknown_experiment_is_a_message_and_a_failure() {
    let out = Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args(["reproduce", "table9"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("table3") && stderr.contains("overhead"),
        "{stderr}"
    );
}
