site_name: formation-env
site_description: Robust multi-robot formations - monitoring multi-graphs, cost-optimal control graphs, dynamic switching, and a PettingZoo world to test them in.
docs_dir: docs
site_dir: site
strict: true
# docs/hooks.py builds the generated tables and docs/docstrings.py adapts the
# docstrings to Markdown; they are code, not pages.
exclude_docs: |
  hooks.py
  docstrings.py
hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/docstrings.py:MarkdownDocstrings
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario files: scenario-format.md
  - The environment: environment.md
  - Many teams at once: vector.md
  - Scripted baseline: baseline.md
  - Evaluation: evaluation.md
  - Learned reassignment: learning.md
  - Calibration: calibration.md
  - Command line: cli.md
  - Speed: speed.md
  - Development: development.md
  - API reference:
      - api/index.md
      - formation_env: api/formation_env.md
      - Scenarios: api/scenario.md
      - Graphs: api/graphs.md
      - Environment: api/envs.md
      - Vector envs and core: api/vector.md
      - Scripted baseline: api/baselines.md
      - Evaluation: api/evaluation.md
      - Wrappers: api/wrappers.md
      - Learning: api/learning.md
      - Calibration: api/calibration.md
      - World: api/world.md
