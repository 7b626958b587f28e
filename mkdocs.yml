# The docs site: `make docs` builds it into site/ with no network (no web fonts, no plugin that
# downloads); CI builds it with --strict, so a broken link or API path fails the run.
site_name: town-gym
site_description: CARLA-town-like Gymnasium driving environments and DreamerV3-style agents for zero-shot cross-town transfer
docs_dir: docs
site_dir: site
exclude_docs: /hooks/
hooks:
  - docs/hooks/rst_roles.py
theme:
  name: material
  font: false  # the system fonts: Material would otherwise link Google Fonts
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]  # read from the source (static analysis): building the API pages imports nothing
          options:
            docstring_style: google
            members_order: source
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  links:
    anchors: warn  # a link to a missing section fails --strict too
nav:
  - Home: index.md
  - Gymnasium and SB3 quickstart: quickstart.md
  - The environment:
      - Architecture and contracts: architecture.md
      - Routes: routes.md
      - Vehicle dynamics: dynamics.md
      - Metrics: metrics.md
      - Traffic and pedestrians: traffic.md
      - Weather: weather.md
      - The real CARLA towns: opendrive.md
  - The agents and the protocol:
      - The town-gym command: cli.md
      - Trained agents (the model zoo): zoo.md
      - DreamerV3 learner: dreamer.md
      - The paper's auxiliaries: auxiliaries.md
      - Benchmarks: benchmarks.md
  - API reference:
      - town_gym: api/town_gym.md
      - dreamer_plugin: api/dreamer_plugin.md
      - cli registry: api/cli.md
