# The documentation site: `bash tools/docs.sh` builds it into target/site/ (MkDocs, strict:
# a warning, a broken link or a page outside the nav fails the build).
site_name: irl
site_description: Inverse reinforcement learning and imitation learning, exact and fast
repo_url: https://github.com/irl-rs/irl
docs_dir: docs
site_dir: target/site
strict: true
hooks:
  - tools/mkdocs_hooks.py
theme:
  name: material
  font: false          # no web fonts fetched: the site reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
not_in_nav: |
  /generated/
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - MDPs and soft planning: concepts/mdps-soft-planning.md
      - MaxEnt and maximum causal entropy IRL: concepts/maxent-mce.md
      - "IL = RL∘IRL: the ψ family": concepts/psi.md
      - Adversarial imitation (GAIL, AIRL): concepts/adversarial.md
      - Absorbing states: concepts/absorbing.md
  - Guides:
      - Tabular problems (irl env): guides/env.md
      - Soft planning (irl plan): guides/plan.md
      - Demonstrations (irl demos, irl rollout): guides/demos.md
      - Scoring rewards (irl eval): guides/eval.md
      - Simulators (irl simulate): guides/simulate.md
      - Reinforcement learning (irl train, irl evaluate): guides/train.md
      - MuJoCo tasks: guides/mujoco.md
      - Pictures (irl plot) and the tour: guides/plot-tour.md
      - Checkpoints and resume: guides/checkpoints.md
      - Python: guides/python.md
  - Learners:
      - MaxEnt IRL: learners/maxent.md
      - Maximum causal entropy IRL: learners/mce.md
      - Projection and max-margin: learners/apprenticeship.md
      - Deep MaxEnt IRL: learners/deep-maxent.md
      - The ψ family: learners/psi.md
      - Behaviour cloning: learners/bc.md
      - DAgger: learners/dagger.md
      - GAIL: learners/gail.md
      - AIRL: learners/airl.md
      - SQIL: learners/sqil.md
      - PPO: learners/ppo.md
      - TRPO: learners/trpo.md
      - SAC: learners/sac.md
      - TD3: learners/td3.md
      - DQN and soft Q-learning: learners/dqn.md
  - Benchmarks: benchmarks/index.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/python.md
      - Rust API: reference/rust.md
      - File formats and verbs: interfaces.md
  - Design notes:
      - Absorbing states: design/absorbing.md
      - Tabular defaults: design/tabular.md
      - Imitation on simulators: design/imitation.md
      - Where the defaults came from: design/defaults.md
  - Changelog: changelog.md
