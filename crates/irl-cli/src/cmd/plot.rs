//! `irl plot reward|occupancy|curve`: pictures of a learned reward beside the true one, of a
//! state-visitation measure, and of a training curve.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Subcommand;
use irl::io::{NpzIn, read_vector};
use ndarray::{Ix1, Ix2};

use crate::plot::{Heatmap, Series, curves, heatmaps};
use crate::ui::{Ui, bad_input};

/// `irl plot`'s flags: the picture and its inputs.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand)]
enum What {
    /// A reward heatmap: the learned reward, beside the MDP's true reward when `--mdp` has one.
    Reward {
        /// Learned reward: `.npy` (S,) or `.npz` with key `reward`.
        #[arg(long)]
        reward: PathBuf,
        /// The MDP file; its `reward_matrix` is drawn beside the learned reward.
        #[arg(long)]
        mdp: Option<PathBuf>,
        /// Grid width in cells (default: √S when S is a square).
        #[arg(long)]
        width: Option<usize>,
        #[arg(long)]
        out: PathBuf,
    },
    /// A state-visitation heatmap from `irl plan`'s output (key `Dcum`, or `--key`).
    Occupancy {
        /// Output of `irl plan` (or any `.npz` with an (S,) array).
        #[arg(long)]
        plan: PathBuf,
        #[arg(long, default_value = "Dcum")]
        key: String,
        #[arg(long)]
        width: Option<usize>,
        #[arg(long)]
        out: PathBuf,
    },
    /// A training curve: an (n,) array (y against index) or an (n, 2) array (x, y) of an
    /// `.npz`, or a column of a `--log` CSV against its first column (env steps, epoch, round).
    Curve {
        /// An `.npz` file written by `irl learn`, or a `.csv` written by `--log`.
        #[arg(long)]
        input: PathBuf,
        /// The array (npz) or column (csv; default `mean_return`, else the second column).
        #[arg(long, default_value = "curve")]
        key: String,
        /// Label of the y axis (default: the key).
        #[arg(long)]
        ylabel: Option<String>,
        #[arg(long)]
        out: PathBuf,
    },
}

/// `irl plot`: draw the picture and write the PNG to `--out`.
pub fn run(args: Args, _ui: &Ui) -> Result<()> {
    match args.what {
        What::Reward {
            reward,
            mdp,
            width,
            out,
        } => {
            let learned = read_vector(&reward, "reward")?;
            let truth = match &mdp {
                Some(m) => {
                    let mut f = NpzIn::open(m)?;
                    if f.has("reward_matrix") {
                        Some(f.f64_array::<Ix1>("reward_matrix")?)
                    } else {
                        None
                    }
                }
                None => None,
            };
            if let Some(t) = truth.as_ref().filter(|t| t.len() != learned.len()) {
                return Err(bad_input(format!(
                    "{}: reward has {} states but the MDP's reward_matrix has {}",
                    reward.display(),
                    learned.len(),
                    t.len()
                )));
            }
            let width = grid_width(width, learned.len(), &reward)?;
            let learned_s = learned.as_slice().unwrap_or_default();
            let mut panels = vec![Heatmap {
                title: "learned reward".into(),
                values: learned_s,
                width,
            }];
            if let Some(t) = &truth {
                panels.push(Heatmap {
                    title: "true reward".into(),
                    values: t.as_slice().unwrap_or_default(),
                    width,
                });
            }
            heatmaps(&panels, &out)
        }
        What::Occupancy {
            plan,
            key,
            width,
            out,
        } => {
            let d = read_vector(&plan, &key)?;
            let width = grid_width(width, d.len(), &plan)?;
            let panel = Heatmap {
                title: format!("state visitation ({key})"),
                values: d.as_slice().unwrap_or_default(),
                width,
            };
            heatmaps(&[panel], &out)
        }
        What::Curve {
            input,
            key,
            ylabel,
            out,
        } => {
            if input.extension().is_some_and(|e| e == "csv") {
                let (xname, key, points) = csv_curve(&input, &key)?;
                let y = ylabel.unwrap_or_else(|| key.clone());
                let s = Series {
                    name: String::new(),
                    points,
                };
                return curves(
                    &format!("{}: {key}", display_name(&input)),
                    &xname,
                    &y,
                    &[s],
                    &out,
                );
            }
            let mut f = NpzIn::open(&input)?;
            let points: Vec<(f64, f64)> = if let Ok(y) = f.f64_array::<Ix1>(&key) {
                y.iter().enumerate().map(|(i, &v)| (i as f64, v)).collect()
            } else {
                let xy = f.f64_array::<Ix2>(&key)?;
                if xy.ncols() != 2 {
                    return Err(f
                        .err(
                            &key,
                            format!("expected shape (n,) or (n, 2), found {:?}", xy.shape()),
                        )
                        .into());
                }
                xy.rows().into_iter().map(|r| (r[0], r[1])).collect()
            };
            let y = ylabel.unwrap_or_else(|| key.clone());
            let s = Series {
                name: String::new(),
                points,
            };
            curves(
                &format!("{}: {key}", display_name(&input)),
                "iteration",
                &y,
                &[s],
                &out,
            )
        }
    }
}

/// Column `key` of a `--log` CSV against its first column, rows with an empty field skipped;
/// `curve` (the default key) means `mean_return` when there is one, else the second column.
/// A curve read from a CSV: the x column's name, the y column's name, the points.
type CsvCurve = (String, String, Vec<(f64, f64)>);

fn csv_curve(path: &Path, key: &str) -> Result<CsvCurve> {
    let text = std::fs::read_to_string(path).map_err(|e| irl::Error::io(path, e))?;
    let mut lines = text.lines();
    let p = path.display();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| bad_input(format!("{p}: empty file, expected a CSV header")))?
        .split(',')
        .collect();
    let want = if key == "curve" {
        if header.contains(&"mean_return") {
            "mean_return"
        } else {
            header.get(1).copied().unwrap_or("")
        }
    } else {
        key
    };
    let col = header.iter().position(|h| *h == want).filter(|&c| c > 0);
    let col = col.ok_or_else(|| {
        bad_input(format!(
            "{p}: no column `{want}` to plot against `{}` (columns: {})",
            header[0],
            header.join(", ")
        ))
    })?;
    let mut points = Vec::new();
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        match (f.first().and_then(|s| num(s)), f.get(col)) {
            (Some(_), Some(y)) if y.trim().is_empty() => {}
            (Some(x), Some(y)) => {
                let y = num(y).ok_or_else(|| {
                    bad_input(format!(
                        "{p}: line {}: column `{want}` is `{y}`, expected a number",
                        i + 2
                    ))
                })?;
                points.push((x, y));
            }
            _ => {
                return Err(bad_input(format!(
                    "{p}: line {}: expected {} comma-separated fields, the first a number",
                    i + 2,
                    header.len()
                )));
            }
        }
    }
    if points.is_empty() {
        return Err(bad_input(format!(
            "{p}: column `{want}` has no numbers to plot"
        )));
    }
    Ok((header[0].to_string(), want.to_string(), points))
}

fn grid_width(width: Option<usize>, n: usize, path: &Path) -> Result<usize> {
    match width {
        Some(0) => Err(bad_input("--width must be at least 1")),
        Some(w) => Ok(w),
        None => {
            let w = (n as f64).sqrt().round() as usize;
            if w * w == n && n > 0 {
                Ok(w)
            } else {
                Err(bad_input(format!(
                    "{}: {n} states is not a square grid; give --width",
                    path.display()
                )))
            }
        }
    }
}

fn display_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
