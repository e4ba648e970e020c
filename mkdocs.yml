# The documentation site: `pip install ".[docs]" && mkdocs build --strict` (run by .ci/run).
# Every page of docs/ is in the navigation (an omitted page, a broken link or an unresolved
# reference is a warning, and --strict makes a warning fail the build).
site_name: tdsmc
site_description: >-
  Time-delay-estimation nonsingular fast terminal sliding mode control for robot manipulators
  with input saturation: controllers, a compiled simulator, the paper reproduced.
docs_dir: docs
strict: true
use_directory_urls: false
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
  palette:
    primary: blue grey
  font: false  # the system's fonts: the site loads nothing from another host
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            show_submodules: false
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            heading_level: 2
            extensions:
              - scripts/griffe_sphinx_roles.py:SphinxRoles
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - The paper and its reproduction:
      - The FARA AT2 model and the plant: model.md
      - Paper-to-code map: paper_to_code.md
      - Where the paper is ambiguous: ambiguities.md
      - RK4 substeps: substeps.md
      - RK4 substeps, the full table: substeps_table.md
  - Robots: robots.md
  - Controllers:
      - The controllers: controllers.md
      - Adaptive J_bar, adaptive gain, prescribed performance: adaptive.md
  - Scenarios: scenarios.md
  - Studies and tuning:
      - Studies: studies.md
      - Tuning and the fair comparison: tuning.md
  - Sensors and actuators: sensors.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Extending: extending.md
  - Architecture: architecture.md
  - Deployment: deployment.md
  - API reference:
      - tdsmc: api/tdsmc.md
      - tdsmc.robots: api/robots.md
      - tdsmc.controllers: api/controllers.md
      - tdsmc.studies: api/studies.md
      - tdsmc.report: api/report.md
