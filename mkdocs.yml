# The documentation site: `bash scripts/docs.sh` installs the docs group and builds it, strictly, into site/.
site_name: hdsumo
site_description: highD drone recordings as SUMO scenarios, an ego Gymnasium environment, imitation-learning drivers
docs_dir: docs
site_dir: site
strict: true  # a broken link or reference fails the build
theme:
  name: readthedocs  # built into mkdocs: nothing more to install
# griffe reads the sources without importing them (nothing starts SUMO or needs a display); this hook lays
# agents/ and converters/ into one hdsumo tree for it, as pyproject's package-dir does for Python.
hooks:
  - scripts/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [build/docs-src]
          options:
            docstring_style: google
            # the docstrings are prose-first: "a, b: ..." lines and untyped Args are fine
            docstring_options: {warn_unknown_params: false, warn_missing_types: false}
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
nav:
  - Home: index.md
  - Guides:
      - Converting highD: guides/converting.md
      - The environments: guides/environments.md
      - Training a driver: guides/training.md
      - Your own driver (plugins): drivers.md
      - Evaluating: guides/evaluating.md
      - A study from a protocol: guides/studies.md
      - Files that travel: guides/files.md
  - Reference:
      - The highD files: highd_format.md
      - Results: results.md
  - API:
      - hdsumo.env: api/env.md
      - hdsumo.env.config: api/env.config.md
      - hdsumo.env.trace: api/env.trace.md
      - hdsumo.datatypes.scenario: api/datatypes.scenario.md
      - hdsumo.datatypes.road_log: api/datatypes.road_log.md
      - hdsumo.sim.simulation: api/simulation.md
      - hdsumo.common.defaults: api/common.defaults.md
      - hdsumo.datatypes.dynamics: api/dynamics.md
      - hdsumo.eval.metrics: api/metrics.md
      - hdsumo.eval.episodes: api/eval.episodes.md
      - hdsumo.eval.evaluate: api/evaluate.md
      - hdsumo.eval.plan: api/plan.md
      - hdsumo.eval.results: api/results.md
      - hdsumo.study.report: api/report.md
      - hdsumo.study.report_figures: api/report_figures.md
      - hdsumo.study.experiment: api/experiment.md
      - hdsumo.study.protocol: api/protocol.md
      - hdsumo.study.protocol_checks: api/protocol_checks.md
      - hdsumo.converters.highd: api/converters.highd.md
      - hdsumo.converters.highd_format: api/converters.highd_format.md
      - hdsumo.converters.highd_checks: api/converters.highd_checks.md
      - hdsumo.converters.scenario: api/converters.scenario.md
      - hdsumo.agents.common: api/agents.common.md
      - hdsumo.agents.nets: api/agents.nets.md
      - hdsumo.agents.train: api/agents.train.md
      - hdsumo.agents.registry: api/agents.registry.md
