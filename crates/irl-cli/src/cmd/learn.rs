//! `irl learn ALGO`: tabular IRL (a reward from an MDP and demonstrations) or imitation on a
//! simulator (a policy from demonstrations). Each family lives in its own file.

use clap::Subcommand;

use crate::ui::Ui;

use super::{learn_imitation, learn_tabular};

/// `irl learn`'s flags: the learner and its own flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    algo: Algo,
}

#[derive(Subcommand)]
enum Algo {
    /// MaxEnt IRL (Ziebart 2008): the lecture's backward recursion for Z, local policy, forward visitation.
    Maxent(learn_tabular::Args),
    /// Maximum causal entropy IRL (Ziebart 2010).
    Mce(learn_tabular::Args),
    /// Apprenticeship learning by the projection method (Abbeel & Ng 2004).
    Projection(learn_tabular::Args),
    /// Apprenticeship learning by max-margin (Abbeel & Ng 2004): a second-order-cone program per round, a QP at the end.
    MaxMargin(learn_tabular::Args),
    /// Deep MaxEnt IRL: a neural reward over state features (Wulfmeier et al. 2015).
    DeepMaxent(learn_tabular::Args),
    /// The lecture's IL = RL∘IRL family, solved exactly: max over r of E_T r − max_π (E_π r + H(π)) − ψ(r).
    Psi(learn_tabular::PsiArgs),
    /// GAIL (Ho & Ermon 2016): discriminator, reward −log D, TRPO generator, absorbing states.
    Gail(learn_imitation::GailArgs),
    /// AIRL (Fu et al. 2018): a reward-shaped discriminator, absorbing states.
    Airl(learn_imitation::AirlArgs),
    /// Behaviour cloning: maximum likelihood of the demonstrated actions.
    Bc(learn_imitation::BcArgs),
    /// DAgger (Ross et al. 2011): BC on the learner's own states, labelled by an expert policy.
    Dagger(learn_imitation::DaggerArgs),
    /// SQIL (Reddy et al. 2020): SAC or soft Q-learning on demonstrations rewarded 1 and its own transitions rewarded 0.
    Sqil(learn_imitation::SqilArgs),
}

/// `irl learn ALGO`: run the chosen learner.
pub fn run(args: Args, ui: &Ui) -> anyhow::Result<()> {
    use learn_tabular::Algo as T;
    match args.algo {
        Algo::Maxent(a) => learn_tabular::run(T::Maxent, a, ui),
        Algo::Mce(a) => learn_tabular::run(T::Mce, a, ui),
        Algo::Projection(a) => learn_tabular::run(T::Projection, a, ui),
        Algo::MaxMargin(a) => learn_tabular::run(T::MaxMargin, a, ui),
        Algo::DeepMaxent(a) => learn_tabular::run(T::DeepMaxent, a, ui),
        Algo::Psi(a) => learn_tabular::run_psi(a, ui),
        Algo::Gail(a) => learn_imitation::run_gail(a, ui),
        Algo::Airl(a) => learn_imitation::run_airl(a, ui),
        Algo::Bc(a) => learn_imitation::run_bc(a, ui),
        Algo::Dagger(a) => learn_imitation::run_dagger(a, ui),
        Algo::Sqil(a) => learn_imitation::run_sqil(a, ui),
    }
}
