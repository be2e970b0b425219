site_name: Stiffness-controlled teleoperation
site_description: >-
  Bilateral stiffness control of teleoperators with dissimilar kinematics (Jansen, Kress,
  Babcock and Hamel, ORNL 1990): a browser demo, a headless library and its studies.
docs_dir: docs
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Scripting: scripting.md
  - Design: design.md
  - Architecture: architecture.md
  - The arm library: arms.md
  - Time delay and passivity: channel.md
  - Record, replay and export: recording.md
  - Studies: studies.md
  - Safety: safety.md
  - Performance: performance.md
  - Limitations: limitations.md
  - Command line: cli.md
  - API reference: api.md
  - Adding a channel scheme: adding-a-scheme.md
  - viser 1.1.1 for a hostile client: upstream-viser.md

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            members_order: source
            show_root_heading: true

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
