//! The figures, as PNG through plotters' bitmap backend. Text is drawn with ab_glyph from an
//! embedded DejaVu Sans, so plotting needs no system font, fontconfig or freetype.
//!
//! - table3: Figure 3 (eval reward over steps, mean ± std over seeds, PPO vs CP-PPO) and
//!   Figure 7 (q-hat and the three coverages over training).
//! - table4: the five variants' learning curves (Figure 4's story as curves).
//! - alpha: Figure 5 (coverage vs target, reward vs alpha).
//! - ncal: Figure 6 (reward and coverage vs N_cal).
//! - calibration: every method's online coverage against its target, and the spread (median
//!   and interquartile range) of its per-rollout coverage.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::aggregate::{Stats, band, stats};
use super::records::{CurvePoint, RunRecord};
use super::{Experiment, ExperimentError, Results};
use crate::agent::conformal::{CalibrationSet, OnlineRecord};

/// The family every text style below names.
const FONT: &str = "sans-serif";

/// Line colours in series order (colour-blind safe, Okabe-Ito).
const COLORS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];
const GREY: RGBColor = RGBColor(90, 90, 90);
const PANEL_SIZE: (u32, u32) = (620, 420);

/// How a series is drawn.
#[derive(Clone, Copy, PartialEq)]
enum Look {
    /// A curve over training: line and ± std band.
    Curve,
    /// A sweep over a parameter: line, band and a marker at each value.
    Sweep,
    /// A target to compare with: dashed, no band.
    Reference,
}

struct Series {
    label: String,
    color: RGBColor,
    look: Look,
    points: Vec<Point>,
}

/// A value with the band drawn around it (± std, or quartiles).
struct Point {
    x: f64,
    y: f64,
    band: Option<(f64, f64)>,
}

impl Point {
    /// The mean, banded by ± std.
    fn mean_std(x: f64, st: Stats) -> Point {
        Point {
            x,
            y: st.mean,
            band: st.std.map(|d| (st.mean - d, st.mean + d)),
        }
    }
}

struct Panel {
    title: String,
    x_label: &'static str,
    y_label: &'static str,
    /// Coverage is a fraction: its axis stays [0, 1] even where mean ± std spills over.
    fraction: bool,
    series: Vec<Series>,
}

/// Draws the experiment's figures into its folder; returns their paths.
pub fn draw(results: &Results) -> Result<Vec<PathBuf>, ExperimentError> {
    let figures: Vec<(&str, usize, Vec<Panel>)> = match results.experiment {
        Experiment::Table3 => {
            let envs = available_envs(results);
            vec![
                (
                    "learning_curves.png",
                    envs.len(),
                    learning_panels(results, &envs)?,
                ),
                (
                    "calibration_dynamics.png",
                    2,
                    calibration_panels(results, &envs)?,
                ),
            ]
        }
        Experiment::Table4 => vec![(
            "learning_curves.png",
            1,
            learning_panels(results, &["Pendulum-v1"])?,
        )],
        Experiment::Alpha => vec![("coverage_vs_alpha.png", 2, alpha_panels(results))],
        Experiment::Ncal => vec![("ncal_sensitivity.png", 2, ncal_panels(results))],
        Experiment::Overhead | Experiment::CalibrationTuning => Vec::new(),
        Experiment::Calibration => {
            let envs = available_envs(results);
            vec![
                (
                    "online_coverage.png",
                    envs.len().min(3),
                    method_panels(results, &envs, MethodView::Coverage),
                ),
                (
                    "rollout_coverage.png",
                    envs.len().min(3),
                    method_panels(results, &envs, MethodView::Rollouts),
                ),
            ]
        }
        Experiment::Certified => {
            let envs = available_envs(results);
            vec![(
                "certified_coverage.png",
                3,
                certified_panels(results, &envs),
            )]
        }
    };
    figures
        .into_iter()
        .filter(|(_, _, panels)| !panels.is_empty())
        .map(|(name, cols, panels)| {
            let path = results.dir.join(name);
            draw_figure(&path, cols.max(1), &panels).map_err(|message| ExperimentError::Plot {
                path: path.clone(),
                message,
            })?;
            Ok(path)
        })
        .collect()
}

/// The plan's environments that have finished runs, in table order.
fn available_envs(results: &Results) -> Vec<&str> {
    let mut envs: Vec<&str> = Vec::new();
    for g in &results.groups {
        if !g.records.is_empty() && !envs.contains(&g.env.as_str()) {
            envs.push(&g.env);
        }
    }
    envs
}

/// One curve field across a group's seeds (`curves`, one per seed, read once by the caller).
fn curve_series(
    curves: &[Vec<CurvePoint>],
    label: &str,
    color: RGBColor,
    field: fn(&CurvePoint) -> Option<f32>,
) -> Series {
    let points = band(
        curves.iter().map(Vec::as_slice),
        |p| p.step,
        |p| field(p).map(f64::from),
    );
    Series {
        label: label.to_string(),
        color,
        look: Look::Curve,
        points: points
            .into_iter()
            .map(|(s, st)| Point::mean_std(s as f64, st))
            .collect(),
    }
}

/// A horizontal or diagonal target line through `points` (exact values, no spread).
fn reference(label: &str, points: impl IntoIterator<Item = (f64, f64)>) -> Series {
    Series {
        label: label.to_string(),
        color: GREY,
        look: Look::Reference,
        points: points
            .into_iter()
            .map(|(x, y)| Point { x, y, band: None })
            .collect(),
    }
}

/// Figure 3: evaluation reward over env steps, one line per variant, per environment.
fn learning_panels(results: &Results, envs: &[&str]) -> Result<Vec<Panel>, ExperimentError> {
    envs.iter()
        .map(|env| {
            let groups = results.groups.iter().filter(|g| g.env == *env);
            let series = groups
                .enumerate()
                .map(|(i, g)| {
                    Ok(curve_series(
                        &results.curves(g)?,
                        &g.variant.label,
                        COLORS[i % COLORS.len()],
                        |p| p.eval_reward_mean,
                    ))
                })
                .collect::<Result<Vec<_>, ExperimentError>>()?;
            Ok(Panel {
                title: format!("{env}: evaluation reward"),
                x_label: "env steps",
                y_label: "reward (mean ± std over seeds)",
                fraction: false,
                series,
            })
        })
        .collect()
}

/// Figure 7: CP-PPO's q-hat, and its coverages against the target, over training.
fn calibration_panels(results: &Results, envs: &[&str]) -> Result<Vec<Panel>, ExperimentError> {
    let mut panels = Vec::new();
    for env in envs {
        let Some(group) = results
            .group(env, "cp-ppo")
            .filter(|g| !g.records.is_empty())
        else {
            continue;
        };
        let target = 1.0 - group.records[0].config.alpha;
        let curves = results.curves(group)?;
        let q = curve_series(&curves, "q-hat", COLORS[0], |p| p.q_hat);
        let span = step_span(&q.points);
        let coverage = vec![
            curve_series(&curves, "online (rollout)", COLORS[0], |p| {
                p.coverage_online
            }),
            curve_series(&curves, "window", COLORS[1], |p| p.coverage_window),
            curve_series(&curves, "eval (Monte-Carlo)", COLORS[2], |p| {
                p.coverage_eval
            }),
            reference(
                &format!("target {target:.2}"),
                span.map(|(a, b)| vec![(a, target), (b, target)])
                    .unwrap_or_default(),
            ),
        ];
        panels.push(Panel {
            title: format!("{env}: CP-PPO q-hat"),
            x_label: "env steps",
            y_label: "q-hat (mean ± std over seeds)",
            fraction: false,
            series: vec![q],
        });
        panels.push(Panel {
            title: format!("{env}: CP-PPO coverage"),
            x_label: "env steps",
            y_label: "coverage",
            fraction: true,
            series: coverage,
        });
    }
    Ok(panels)
}

/// What a calibration-method panel shows against the target 1 - alpha.
#[derive(Clone, Copy, PartialEq)]
enum MethodView {
    /// Deployable online coverage over the run (q fixed within a rollout), mean ± std over
    /// seeds: the per-tuple methods' sequential coverage meets the target by construction.
    Coverage,
    /// Per-rollout coverage: the mean over seeds of each run's median, banded by the means of
    /// its quartiles.
    Rollouts,
}

/// Per environment, every calibration method on the spread set (the one the runs train with;
/// twelve lines would not read, the FIFO set's are in `summary.md`) against its target (the
/// diagonal), read from the runs' side-by-side `calibrations`.
fn method_panels(results: &Results, envs: &[&str], view: MethodView) -> Vec<Panel> {
    let alphas = super::plan::CALIBRATION_ALPHAS;
    let (lo, hi) = (1.0 - alphas.iter().cloned().fold(0.0, f64::max), 1.0);
    envs.iter()
        .map(|env| {
            let groups: Vec<_> = results.groups.iter().filter(|g| g.env == *env).collect();
            let mut series: Vec<Series> = super::summary::calibration::methods()
                .into_iter()
                .filter(|(_, set)| *set == CalibrationSet::Spread)
                .enumerate()
                .map(|(i, method)| Series {
                    label: super::summary::calibration::method_name(method),
                    color: COLORS[i % COLORS.len()],
                    look: Look::Sweep,
                    points: groups
                        .iter()
                        .filter_map(|g| {
                            let target = 1.0 - g.records.first()?.config.alpha;
                            let reports =
                                super::summary::calibration::method_reports(&g.records, method);
                            let mean = |f: fn(&OnlineRecord) -> Option<f64>| {
                                stats(reports.iter().filter_map(|r| f(&r.online)))
                            };
                            match view {
                                MethodView::Coverage => {
                                    Some(Point::mean_std(target, mean(|o| o.coverage_delayed)?))
                                }
                                MethodView::Rollouts => Some(Point {
                                    x: target,
                                    y: mean(|o| o.coverage_median)?.mean,
                                    band: mean(|o| o.coverage_q25)
                                        .zip(mean(|o| o.coverage_q75))
                                        .map(|(a, b)| (a.mean, b.mean)),
                                }),
                            }
                        })
                        .collect(),
                })
                .collect();
            series.push(reference("coverage = target", [(lo, lo), (hi, hi)]));
            let (title, y_label) = match view {
                MethodView::Coverage => (
                    "deployable online coverage, spread set",
                    "coverage (mean ± std over seeds)",
                ),
                MethodView::Rollouts => (
                    "per-rollout coverage (sequential), spread set",
                    "median, interquartile band (mean over seeds)",
                ),
            };
            Panel {
                title: format!("{env}: {title}"),
                x_label: "target coverage 1 - alpha",
                y_label,
                fraction: view == MethodView::Rollouts,
                series,
            }
        })
        .collect()
}

fn step_span(points: &[Point]) -> Option<(f64, f64)> {
    Some((points.first()?.x, points.last()?.x))
}

/// The final-result field of every group at the group's parameter value.
fn sweep_series(
    results: &Results,
    label: &str,
    color: RGBColor,
    x: fn(&RunRecord) -> f64,
    field: fn(&RunRecord) -> Option<f64>,
) -> Series {
    let points = results
        .groups
        .iter()
        .filter_map(|g| {
            let first = g.records.first()?;
            let st = stats(g.records.iter().filter_map(field))?;
            Some(Point::mean_std(x(first), st))
        })
        .collect();
    Series {
        label: label.to_string(),
        color,
        look: Look::Sweep,
        points,
    }
}

/// The three coverages of a sweep, over `x`.
fn coverage_sweep(results: &Results, x: fn(&RunRecord) -> f64) -> Vec<Series> {
    vec![
        sweep_series(results, "online (out of sample)", COLORS[0], x, |r| {
            r.result.coverage_online
        }),
        sweep_series(results, "window (in sample)", COLORS[1], x, |r| {
            r.result.coverage_window
        }),
        sweep_series(results, "eval (Monte-Carlo)", COLORS[2], x, |r| {
            r.result.coverage_eval
        }),
    ]
}

fn reward_sweep(results: &Results, x: fn(&RunRecord) -> f64) -> Series {
    sweep_series(results, "CP-PPO final reward", COLORS[0], x, |r| {
        Some(r.result.final_reward)
    })
}

/// Figure 5: coverage against its target 1 - alpha (the diagonal), and reward against alpha.
fn alpha_panels(results: &Results) -> Vec<Panel> {
    let target = |r: &RunRecord| 1.0 - r.config.alpha;
    let mut coverage = coverage_sweep(results, target);
    let targets: Vec<f64> = super::plan::ALPHAS.iter().map(|a| 1.0 - a).collect();
    let (lo, hi) = (targets.iter().cloned().fold(1.0, f64::min), 1.0);
    coverage.push(reference("coverage = target", [(lo, lo), (hi, hi)]));
    vec![
        Panel {
            title: "Coverage vs target (Pendulum-v1)".into(),
            x_label: "target coverage 1 - alpha",
            y_label: "coverage (mean ± std over seeds)",
            fraction: true,
            series: coverage,
        },
        Panel {
            title: "Reward vs alpha (Pendulum-v1)".into(),
            x_label: "alpha",
            y_label: "final reward (mean ± std)",
            fraction: false,
            series: vec![reward_sweep(results, |r| r.config.alpha)],
        },
    ]
}

/// Per env: the certified test coverage of each algorithm against its target (the diagonal),
/// mean ± std over seeds.
fn certified_panels(results: &Results, envs: &[&str]) -> Vec<Panel> {
    let alphas = super::plan::CERTIFIED_ALPHAS;
    let (lo, hi) = (1.0 - alphas.iter().cloned().fold(0.0, f64::max), 1.0);
    envs.iter()
        .map(|env| {
            let mut series: Vec<Series> = results
                .groups
                .iter()
                .filter(|g| g.env == *env)
                .enumerate()
                .map(|(i, g)| Series {
                    label: g.variant.label.clone(),
                    color: COLORS[i % COLORS.len()],
                    look: Look::Sweep,
                    points: alphas
                        .iter()
                        .enumerate()
                        .filter_map(|(k, &alpha)| {
                            let coverage = g.records.iter().filter_map(|r| {
                                r.certification.as_ref()?.levels.get(k)?.test_coverage
                            });
                            Some(Point::mean_std(1.0 - alpha, stats(coverage)?))
                        })
                        .collect(),
                })
                .collect();
            series.push(reference("coverage = target", [(lo, lo), (hi, hi)]));
            Panel {
                title: format!("Certified test coverage ({env})"),
                x_label: "target coverage 1 - alpha",
                y_label: "test coverage (mean ± std over seeds)",
                // Around the diagonal, where the differences are: [0, 1] would flatten them.
                fraction: false,
                series,
            }
        })
        .collect()
}

/// Figure 6: reward and coverage against the window size N_cal.
fn ncal_panels(results: &Results) -> Vec<Panel> {
    let n_cal = |r: &RunRecord| r.config.n_cal as f64;
    let mut coverage = coverage_sweep(results, n_cal);
    let ns = super::plan::N_CALS;
    let (lo, hi) = (ns[0] as f64, ns[ns.len() - 1] as f64);
    coverage.push(reference("target 0.90", [(lo, 0.9), (hi, 0.9)]));
    vec![
        Panel {
            title: "Reward vs N_cal (Pendulum-v1)".into(),
            x_label: "N_cal",
            y_label: "final reward (mean ± std)",
            fraction: false,
            series: vec![reward_sweep(results, n_cal)],
        },
        Panel {
            title: "Coverage vs N_cal (Pendulum-v1)".into(),
            x_label: "N_cal",
            y_label: "coverage (mean ± std over seeds)",
            fraction: true,
            series: coverage,
        },
    ]
}

/// Registers the embedded font once per process; plotters looks fonts up by family name.
fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "the embedded DejaVu Sans does not parse".to_string())
        })
        .clone()
}

/// The data range of a panel, padded by 5%, never empty.
fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let points = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in points {
        let (lo, hi) = p.band.unwrap_or((p.y, p.y));
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(lo.min(p.y));
        y1 = y1.max(hi.max(p.y));
    }
    let pad = |lo: f64, hi: f64| {
        if lo > hi {
            (0.0, 1.0)
        } else if lo == hi {
            (lo - 1.0, hi + 1.0)
        } else {
            let p = 0.05 * (hi - lo);
            (lo - p, hi + p)
        }
    };
    let y = if panel.fraction {
        (0.0, 1.02)
    } else {
        pad(y0, y1)
    };
    (pad(x0, x1), y)
}

fn draw_figure(path: &Path, cols: usize, panels: &[Panel]) -> Result<(), String> {
    register_font()?;
    let rows = panels.len().div_ceil(cols);
    let size = (PANEL_SIZE.0 * cols as u32, PANEL_SIZE.1 * rows as u32);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    for (area, panel) in root.split_evenly((rows, cols)).iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult<'a> =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

fn draw_panel<'a>(area: &Area<'a>, panel: &Panel) -> DrawResult<'a> {
    let ((x0, x1), (y0, y1)) = ranges(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label)
        .y_desc(panel.y_label)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(205, 205, 205))
        .x_labels(6)
        .x_label_formatter(&|x| compact(*x))
        .y_label_formatter(&|y| compact(*y))
        .draw()?;
    for s in &panel.series {
        let color = s.color;
        let (upper, lower): (Vec<_>, Vec<_>) = s
            .points
            .iter()
            .filter_map(|p| p.band.map(|(lo, hi)| ((p.x, hi), (p.x, lo))))
            .unzip();
        if s.look != Look::Reference && upper.len() > 1 {
            let outline: Vec<_> = upper.into_iter().chain(lower.into_iter().rev()).collect();
            chart.draw_series(std::iter::once(Polygon::new(
                outline,
                color.mix(0.18).filled(),
            )))?;
        }
        let line: Vec<(f64, f64)> = s.points.iter().map(|p| (p.x, p.y)).collect();
        // A sweep marks its values; a curve of one point (a one-update smoke run) would
        // otherwise be invisible.
        if s.look == Look::Sweep || (s.look == Look::Curve && line.len() == 1) {
            chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
        }
        let style = color.stroke_width(2);
        let legend = move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 20, y)], style);
        if s.look == Look::Reference {
            chart
                .draw_series(DashedLineSeries::new(line, 8, 5, style))?
                .label(&s.label)
                .legend(legend);
        } else {
            chart
                .draw_series(LineSeries::new(line, style))?
                .label(&s.label)
                .legend(legend);
        }
    }
    if panel.series.iter().any(|s| !s.points.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(GREY)
            .draw()?;
    }
    Ok(())
}

/// Axis numbers as people write them: 200k rather than 200000, 0.2 rather than 0.20.
fn compact(x: f64) -> String {
    if x.abs() >= 10_000.0 {
        format!("{}k", (x / 1000.0).round())
    } else if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else {
        let s = format!("{x:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0".into() } else { s.into() }
    }
}
