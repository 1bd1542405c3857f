//! `irl env`: write a benchmark MDP file (interfaces §1) — gridworld, objectworld or a random
//! MDP — built by `irl::worlds`. Same flags and seed, same bytes.

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use irl::mdp::MdpForm;
use irl::worlds::{
    FeatureDist, GridFeatures, GridReward, GridworldConfig, Initial, ObjectFeatures,
    ObjectworldConfig, RandomFeatures, RandomMdpConfig, RandomReward,
};
use irl::{Features, Mdp, Progress};

use super::settings;
use crate::ui::{Ui, bad_input};

/// `irl env`'s flags: the world and its settings.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    world: World,
}

#[derive(Subcommand)]
enum World {
    /// N×N gridworld with slippery compass moves.
    ///
    /// States s = y·N + x (y the row from the top); actions 0 right, 1 down, 2 left, 3 up,
    /// 4 stay. With probability 1 − slip the intended move happens, otherwise a uniformly
    /// random action (the intended one included); moves off the grid stay in place.
    Gridworld(GridArgs),
    /// Objectworld of Levine, Popović & Koltun (2011).
    ///
    /// As their MATLAB toolkit builds it: an n×n grid, objects with C outer and C inner
    /// colours, 5 actions, reward ±1 near outer colours 0 and 1 (Euclidean distance < 3 to
    /// outer 0; +1 if also < 2 to outer 1, else −1; 0 elsewhere).
    Objectworld(ObjectArgs),
    /// Random ("Garnet") MDP with b successors per state-action pair.
    ///
    /// Each (s, a) has exactly b distinct random successors with Dirichlet(α) probabilities;
    /// random features and reward.
    Random(RandomArgs),
}

/// Flags every world takes.
#[derive(clap::Args)]
struct Common {
    /// Seed of every random draw: the same flags and seed give the same file, byte for byte.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Initial state distribution: uniform, start (all mass on state 0, the top-left corner of
    /// a grid) or random (a Dirichlet(1) draw over all states).
    #[arg(long, value_enum, default_value_t = InitArg::Uniform)]
    init: InitArg,
    /// Finite horizon H (number of actions taken) to store in the file.
    #[arg(long)]
    horizon: Option<usize>,
    /// Discount γ in (0, 1] to store in the file (default 1).
    #[arg(long, allow_negative_numbers = true)]
    discount: Option<f64>,
    /// Transition storage: auto (dense `transition_matrix` when S·S·A ≤ 4e6, sparse COO
    /// otherwise), dense or sparse.
    #[arg(long, value_enum, default_value_t = FormArg::Auto)]
    form: FormArg,
    /// Output MDP file (.npz).
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct GridArgs {
    /// Grid side N (S = N² states; up to 16384).
    #[arg(long, default_value_t = 8)]
    size: usize,
    /// 4 (compass moves) or 5 (plus stay).
    #[arg(long, default_value_t = 4)]
    actions: usize,
    /// Probability in [0, 1] that a uniformly random action replaces the intended one.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    slip: f64,
    /// Reward: goal (1 in the bottom-right corner), corners (1 bottom-right, 0.5 top-right and
    /// bottom-left) or random (linear in the features, θ ~ N(0, I); per-state N(0, 1) with
    /// one-hot features).
    #[arg(long, value_enum, default_value_t = GridRewardArg::Goal)]
    reward: GridRewardArg,
    /// Features: onehot (tabular; no observation_matrix), coords ((x, y)/(N − 1)) or random.
    #[arg(long, value_enum, default_value_t = GridFeaturesArg::Onehot)]
    features: GridFeaturesArg,
    /// Dimension d of random features (default 8).
    #[arg(long)]
    n_features: Option<usize>,
    /// Distribution of random features: gaussian (N(0, 1)) or uniform ([0, 1)).
    #[arg(long, value_enum, default_value_t = DistArg::Gaussian)]
    feature_dist: DistArg,
    #[command(flatten)]
    common: Common,
}

#[derive(clap::Args)]
struct ObjectArgs {
    /// Grid side n (S = n² states).
    #[arg(long, default_value_t = 32)]
    size: usize,
    /// Number C of outer and of inner colours (at least 2).
    #[arg(long, default_value_t = 2)]
    colours: usize,
    /// Probability of an object in each cell.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    placement_prob: f64,
    /// Probability that the intended action happens; otherwise each of the other four
    /// actions with (1 − determinism)/4.
    #[arg(long, default_value_t = 0.7, allow_negative_numbers = true)]
    determinism: f64,
    /// Features: discrete (2C(n − 1) indicators "distance < d", d = 1 … n − 1) or continuous
    /// (2C Euclidean distances to the nearest object of each outer, then each inner colour).
    #[arg(long, value_enum, default_value_t = ObjectFeaturesArg::Discrete)]
    features: ObjectFeaturesArg,
    #[command(flatten)]
    common: Common,
}

#[derive(clap::Args)]
struct RandomArgs {
    /// Number of states S.
    #[arg(long, default_value_t = 100)]
    size: usize,
    /// Number of actions A.
    #[arg(long, default_value_t = 4)]
    actions: usize,
    /// Distinct successors b of every (s, a), 1 ≤ b ≤ S.
    #[arg(long, default_value_t = 5)]
    branching: usize,
    /// Dirichlet concentration α > 0 of each row's probabilities (small: nearly
    /// deterministic; large: nearly uniform over the b successors).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    alpha: f64,
    /// Features: random (d values per state) or onehot (tabular).
    #[arg(long, value_enum, default_value_t = RandomFeaturesArg::Random)]
    features: RandomFeaturesArg,
    /// Dimension d of random features.
    #[arg(long, default_value_t = 8)]
    n_features: usize,
    /// Distribution of random features: gaussian (N(0, 1)) or uniform ([0, 1)).
    #[arg(long, value_enum, default_value_t = DistArg::Gaussian)]
    feature_dist: DistArg,
    /// Reward: linear (F θ, θ ~ N(0, I)) or state (independent N(0, 1) per state).
    #[arg(long, value_enum, default_value_t = RandomRewardArg::Linear)]
    reward: RandomRewardArg,
    #[command(flatten)]
    common: Common,
}

#[derive(Clone, Copy, ValueEnum)]
enum InitArg {
    Uniform,
    #[value(alias = "corner", alias = "first")]
    Start,
    Random,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormArg {
    Auto,
    Dense,
    Sparse,
}

#[derive(Clone, Copy, ValueEnum)]
enum GridRewardArg {
    Goal,
    Corners,
    Random,
}

#[derive(Clone, Copy, ValueEnum)]
enum GridFeaturesArg {
    Onehot,
    Coords,
    Random,
}

#[derive(Clone, Copy, ValueEnum)]
enum ObjectFeaturesArg {
    Discrete,
    Continuous,
}

#[derive(Clone, Copy, ValueEnum)]
enum RandomFeaturesArg {
    Random,
    Onehot,
}

#[derive(Clone, Copy, ValueEnum)]
enum RandomRewardArg {
    Linear,
    State,
}

#[derive(Clone, Copy, ValueEnum)]
enum DistArg {
    Gaussian,
    Uniform,
}

impl From<InitArg> for Initial {
    fn from(v: InitArg) -> Self {
        match v {
            InitArg::Uniform => Initial::Uniform,
            InitArg::Start => Initial::Start,
            InitArg::Random => Initial::Random,
        }
    }
}

impl From<DistArg> for FeatureDist {
    fn from(v: DistArg) -> Self {
        match v {
            DistArg::Gaussian => FeatureDist::Gaussian,
            DistArg::Uniform => FeatureDist::Uniform,
        }
    }
}

impl From<FormArg> for MdpForm {
    fn from(v: FormArg) -> Self {
        match v {
            FormArg::Auto => MdpForm::Auto,
            FormArg::Dense => MdpForm::Dense,
            FormArg::Sparse => MdpForm::Sparse,
        }
    }
}

/// Dense `transition_matrix` beyond this many entries (2 GiB of f64) is refused.
const DENSE_LIMIT: usize = 1 << 28;

/// The world of `irl env WORLD FLAGS..` (without `--out`), built in memory: Python's
/// `irl.worlds`, with the command line's flags, defaults and checks.
pub fn world_from_args(argv: &[String]) -> anyhow::Result<Mdp> {
    #[derive(clap::Parser)]
    #[command(name = "irl env", no_binary_name = true)]
    struct Cli {
        #[command(subcommand)]
        world: World,
    }
    let mut argv = argv.to_vec();
    argv.extend(["--out".to_string(), "-".to_string()]);
    let cli = <Cli as clap::Parser>::try_parse_from(&argv)
        .map_err(|e| bad_input(settings::one_line(&e.to_string())))?;
    Ok(build(cli.world)?.0)
}

fn build(world: World) -> anyhow::Result<(Mdp, Common, String)> {
    Ok(match world {
        World::Gridworld(g) => {
            let features = match g.features {
                GridFeaturesArg::Onehot | GridFeaturesArg::Coords if g.n_features.is_some() => {
                    return Err(bad_input("--n-features applies to --features random only"));
                }
                GridFeaturesArg::Onehot => GridFeatures::OneHot,
                GridFeaturesArg::Coords => GridFeatures::Coords,
                GridFeaturesArg::Random => GridFeatures::Random {
                    dim: g.n_features.unwrap_or(8),
                    dist: g.feature_dist.into(),
                },
            };
            let c = &g.common;
            let cfg = GridworldConfig {
                size: g.size,
                n_actions: g.actions,
                slip: g.slip,
                reward: match g.reward {
                    GridRewardArg::Goal => GridReward::Goal,
                    GridRewardArg::Corners => GridReward::Corners,
                    GridRewardArg::Random => GridReward::Random,
                },
                features,
                initial: c.init.into(),
                horizon: c.horizon,
                discount: c.discount.unwrap_or(1.0),
                seed: c.seed,
            };
            let what = format!("{0}×{0} gridworld", g.size);
            (irl::worlds::gridworld(&cfg)?, g.common, what)
        }
        World::Objectworld(o) => {
            let c = &o.common;
            let cfg = ObjectworldConfig {
                size: o.size,
                n_colours: o.colours,
                placement_prob: o.placement_prob,
                determinism: o.determinism,
                features: match o.features {
                    ObjectFeaturesArg::Discrete => ObjectFeatures::Discrete,
                    ObjectFeaturesArg::Continuous => ObjectFeatures::Continuous,
                },
                initial: c.init.into(),
                horizon: c.horizon,
                discount: c.discount.unwrap_or(1.0),
                seed: c.seed,
            };
            let w = irl::worlds::objectworld(&cfg)?;
            let what = format!(
                "{0}×{0} objectworld with {1} objects",
                o.size,
                w.objects.len()
            );
            (w.mdp, o.common, what)
        }
        World::Random(r) => {
            let c = &r.common;
            let cfg = RandomMdpConfig {
                n_states: r.size,
                n_actions: r.actions,
                branching: r.branching,
                alpha: r.alpha,
                features: match r.features {
                    RandomFeaturesArg::Onehot => RandomFeatures::OneHot,
                    RandomFeaturesArg::Random => RandomFeatures::Random {
                        dim: r.n_features,
                        dist: r.feature_dist.into(),
                    },
                },
                reward: match r.reward {
                    RandomRewardArg::Linear => RandomReward::Linear,
                    RandomRewardArg::State => RandomReward::State,
                },
                initial: c.init.into(),
                horizon: c.horizon,
                discount: c.discount.unwrap_or(1.0),
                seed: c.seed,
            };
            let what = format!("random MDP (b = {}, α = {})", r.branching, r.alpha);
            (irl::worlds::random_mdp(&cfg)?, r.common, what)
        }
    })
}

/// `irl env`: build the MDP and write it to `--out`.
pub fn run(args: Args, ui: &Ui) -> anyhow::Result<()> {
    let bar = ui.bar(2, "env");
    let (mdp, common, what) = build(args.world)?;
    bar.inc(1);
    let form = MdpForm::from(common.form);
    let (s, a) = (mdp.n_states(), mdp.n_actions());
    if form == MdpForm::Dense && s.saturating_mul(s).saturating_mul(a) > DENSE_LIMIT {
        return Err(bad_input(format!(
            "--form dense: S·S·A = {s}·{s}·{a} entries exceed {DENSE_LIMIT}; use --form sparse or auto"
        )));
    }
    mdp.write_npz_as(&common.out, form)?;
    bar.inc(1);
    bar.finish();
    if !ui.quiet {
        eprintln!(
            "irl: wrote {}: {}",
            common.out.display(),
            summary(&mdp, &what, form)
        );
    }
    Ok(())
}

fn summary(mdp: &Mdp, what: &str, form: MdpForm) -> String {
    let (s, a) = (mdp.n_states(), mdp.n_actions());
    let dense = match form {
        MdpForm::Dense => true,
        MdpForm::Sparse => false,
        MdpForm::Auto => s.saturating_mul(s).saturating_mul(a) <= irl::mdp::DENSE_MAX,
    };
    let features = match &mdp.features {
        Features::OneHot(_) => "one-hot features".to_string(),
        Features::Dense(f) => format!("{} features", f.ncols()),
    };
    format!(
        "{what}, {s} states, {a} actions, {} transitions ({}), {features}",
        mdp.transitions.nnz(),
        if dense { "dense" } else { "sparse" }
    )
}
