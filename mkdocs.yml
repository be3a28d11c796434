site_name: wrist-gym
site_description: MuJoCo models and Gymnasium environments for wrist tremor-suppression exoskeleton research
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Getting started: index.md
  - Model and validation: model.md
  - Validation against human data: validation.md
  - Tasks and environments: tasks.md
  - Controllers: controllers.md
  - Benchmark and metrics: benchmark.md
  - Results:
      - results/index.md
      - The suppress suite: results/suppress.md
      - The default suite: results/default.md
      - The assist suite on a realistic device: results/assist-realistic.md
      - Budgets: results/tuning.md
  - Reinforcement learning: rl.md
  - Examples: examples.md
  - Replays: replays.md
  - Viewer and MJCF export: viewer.md
  - Performance: performance.md
  - API reference: api.md
  - References: references.md
  - About these docs: about.md
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
