//! What an experiment leaves on disk: `runs.jsonl` (one line per finished run) and
//! `curves/<run-id>.jsonl` (one line per update). A line is appended only after its curve file is
//! complete, so a run with a line is finished and has its curve; anything else is redone.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ExperimentError;
use crate::agent::certify::{Certification, CertifiedLevel};
use crate::agent::config::TrainConfig;
use crate::agent::trainer::{MetricPoint, TrainResult};

/// One finished run: the line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub id: String,
    pub variant: String,
    /// Final reward, the three coverages, q-hat, width, wall time, steps/s (flattened).
    #[serde(flatten)]
    pub result: TrainResult,
    pub config: TrainConfig,
    /// The certified calibration of the final checkpoint (the `certified` experiment).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certification: Option<CertifiedRun>,
    /// The greedy policy's, for a run whose config asks for it (`certify_greedy`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certification_greedy: Option<CertifiedRun>,
}

/// A run's certification read at the experiment's alphas.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CertifiedRun {
    /// Env steps the certification played (continuations included) and its wall time.
    pub env_steps: u64,
    pub seconds: f64,
    /// Of `seconds`, the time inside the env's resets and steps (thread-seconds).
    #[serde(default)]
    pub env_seconds: f64,
    /// At each of [`super::plan::CERTIFIED_ALPHAS`], with sigma(s) (1 for PPO).
    pub levels: Vec<CertifiedLevel>,
    /// The same episodes scored with sigma = 1: the constant-width interval of the same
    /// checkpoint (runs with an uncertainty head only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant_width: Option<Vec<CertifiedLevel>>,
}

impl CertifiedRun {
    pub fn new(certification: &Certification, alphas: &[f64]) -> CertifiedRun {
        let levels = |c: &Certification| {
            let quantiles = c.quantiles();
            alphas.iter().map(|&a| quantiles.level(a)).collect()
        };
        CertifiedRun {
            env_steps: certification.env_steps,
            seconds: certification.seconds,
            env_seconds: certification.env_seconds,
            levels: levels(certification),
            constant_width: certification
                .uncertainty_head
                .then(|| levels(&certification.constant_width())),
        }
    }
}

/// One update of a run, reduced to what the figures need. f32 and absent fields keep the
/// committed curve files small.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub step: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_reward_mean: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_reward_std: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub train_reward: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_hat: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_online: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_online_cumulative: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_window: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_eval: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_width: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_width_median: Option<f32>,
    /// Written only when some interval of the rollout was infinite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_infinite_share: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_mean: Option<f32>,
}

impl From<&MetricPoint> for CurvePoint {
    fn from(p: &MetricPoint) -> CurvePoint {
        let f = |x: Option<f64>| x.map(|v| v as f32);
        CurvePoint {
            step: p.step,
            eval_reward_mean: f(p.eval_reward_mean),
            eval_reward_std: f(p.eval_reward_std),
            train_reward: f(p.train_reward),
            q_hat: f(p.q_hat),
            coverage_online: f(p.coverage_online),
            coverage_online_cumulative: f(p.coverage_online_cumulative),
            coverage_window: f(p.coverage_window),
            coverage_eval: f(p.coverage_eval),
            interval_width: f(p.interval_width),
            interval_width_median: f(p.interval_width_median),
            interval_infinite_share: f(p.interval_infinite_share.filter(|s| *s > 0.0)),
            beta_mean: f(p.beta_mean),
        }
    }
}

pub fn runs_path(dir: &Path) -> PathBuf {
    dir.join("runs.jsonl")
}

pub fn curve_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("curves").join(format!("{id}.jsonl"))
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The finished runs in `runs.jsonl` (none if it does not exist). A torn last line is cut off
/// so that the next append starts a clean line; a malformed line anywhere else is an error,
/// since it means the file was edited by hand.
pub fn load_records(dir: &Path) -> Result<Vec<RunRecord>, ExperimentError> {
    let path = runs_path(dir);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_error(&path)(e)),
    };
    let mut records = Vec::new();
    let mut complete_len = 0;
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str::<RunRecord>(line) {
            Ok(record) => {
                records.push(record);
                complete_len += line.len();
            }
            // Torn by a kill in the middle of an append: that run is redone.
            Err(_) if i + 1 == lines.len() => break,
            Err(e) => {
                return Err(ExperimentError::Parse {
                    path,
                    line: i + 1,
                    message: e.to_string(),
                });
            }
        }
    }
    if complete_len < text.len() || (!text.is_empty() && !text.ends_with('\n')) {
        let mut file = OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(io_error(&path))?;
        file.set_len(complete_len as u64).map_err(io_error(&path))?;
        // A record whose newline was cut keeps its line; the next append starts a new one.
        if complete_len > 0 && !text[..complete_len].ends_with('\n') {
            use std::io::Seek;
            file.seek(std::io::SeekFrom::End(0))
                .and_then(|_| file.write_all(b"\n"))
                .map_err(io_error(&path))?;
        }
    }
    Ok(records)
}

/// Appends one record and syncs it, so a finished run survives a crash right after.
pub fn append_record(
    file: &mut File,
    path: &Path,
    record: &RunRecord,
) -> Result<(), ExperimentError> {
    let mut line = serde_json::to_string(record).map_err(|e| ExperimentError::Parse {
        path: path.to_path_buf(),
        line: 0,
        message: e.to_string(),
    })?;
    line.push('\n');
    file.write_all(line.as_bytes())
        .and_then(|()| file.sync_data())
        .map_err(io_error(path))
}

pub fn open_runs_for_append(dir: &Path) -> Result<File, ExperimentError> {
    let path = runs_path(dir);
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(io_error(&path))
}

/// Writes a run's curve through a temporary file and a rename: a curve file is whole or absent.
pub fn write_curve(dir: &Path, id: &str, points: &[CurvePoint]) -> Result<(), ExperimentError> {
    let path = curve_path(dir, id);
    let tmp = path.with_extension("jsonl.tmp");
    let mut text = String::new();
    for p in points {
        // A struct of numbers always serialises.
        text.push_str(&serde_json::to_string(p).unwrap_or_default());
        text.push('\n');
    }
    std::fs::write(&tmp, text).map_err(io_error(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_error(&path))
}

pub fn read_curve(dir: &Path, id: &str) -> Result<Vec<CurvePoint>, ExperimentError> {
    let path = curve_path(dir, id);
    let text = std::fs::read_to_string(&path).map_err(io_error(&path))?;
    text.lines()
        .enumerate()
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|e| ExperimentError::Parse {
                path: path.clone(),
                line: i + 1,
                message: e.to_string(),
            })
        })
        .collect()
}
