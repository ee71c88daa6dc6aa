# The documentation site: `make docs` builds it in strict mode into site/, `make docs-serve` serves it.
site_name: spap
site_description: Safety-Assured Speculative Planning with Adaptive Prediction, reproduced in SUMO
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    scheme: default
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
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
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Reproducing the paper: results/paper.md
  - What reproduces, and why: reproduction.md
  - Our experiments: results/ours.md
  - Stress tests: stress.md
  - Traffic: traffic.md
  - Sweeps, ablations and multiruns: ablations.md
  - Replay and the episode finder: replay.md
  - Tracking: tracking.md
  - Extending: extending.md
  - Running at scale: scale.md
  - The scenario: scenario.md
  - Parameters: parameters.md
  - Failures and exit codes: failures.md
  - Benchmarks:
      - Results: benchmarks.md
      - Targets: targets.md
  - Testing:
      - Tiers and mutation testing: testing.md
      - Mutation scores: mutation.md
  - Code layout and contributing: contributing.md
  - API reference: api.md
