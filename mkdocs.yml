# The documentation site: `make docs` builds it into site/ (offline, warnings are errors).
# The reference pages are generated from the code at build time (docs/gen_reference.py).
site_name: ctgplan
site_description: Batch mission planner and analysis tool for autonomous helicopters (Toupet 2006)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false              # no web fonts: the site works offline
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
plugins:
  - search
  - gen-files:
      scripts: [docs/gen_reference.py]
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
exclude_docs: |
  gen_reference.py
validation:
  links: {not_found: warn, anchors: warn, absolute_links: warn, unrecognized_links: warn}
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Your first mission: tutorials/first-mission.md
      - A real city from OpenStreetMap: tutorials/osm-city.md
      - A terrain mission on a DEM: tutorials/terrain.md
      - Batches and gates in CI: tutorials/ci.md
      - A log in Foxglove: tutorials/foxglove.md
      - Fitting a vehicle with sysid: tutorials/sysid.md
  - User guide:
      - Mission files: guide/mission-files.md
      - Flying a mission: guide/flying.md
      - Physics, clearance and the lower bound: guide/physics.md
      - Outputs and the tools that open them: guide/outputs.md
      - Files you hand it, files it writes: guide/files.md
      - The thesis's alternatives: guide/planners.md
      - Partially known cities (sensor): guide/sensor.md
  - Reference:
      - Mission file: reference/mission.md
      - Parameters: reference/parameters.md
      - Command line: reference/cli.md
      - Exit codes: reference/exit-codes.md
      - Log topics: reference/log-topics.md
  - Design:
      - Architecture: design.md
      - Thesis equations in the code: equations.md
      - Deviations from the thesis: deviations.md
      - Benchmarks: benchmarks.md
