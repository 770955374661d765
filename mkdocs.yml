# The documentation site: pip install -e '.[docs]' && mkdocs build --strict (into site/).
# The topic pages are docs/*.md; the API reference (docs/reference/) is generated from the
# numpy-style docstrings by mkdocstrings; the gallery (examples/*.py, jupytext percent scripts,
# docs/examples links to them) is executed by mkdocs-jupyter at every build (PHS_DOCS_EXECUTE=false: not).
site_name: phs_blocks
site_description: Port-Hamiltonian models of soft actuators built from blocks with power ports
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: true

theme:
  name: material
  font: false          # no web fonts: the site works offline (system fonts)
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: light mode}

exclude_docs: |
  figures/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocs-jupyter:
      include: ["examples/*.py"]
      # executed at every build; CI sets PHS_DOCS_EXECUTE=false because its test suite has just
      # executed every notebook (tests/test_examples.py), and checks the site's build alone
      execute: !ENV [PHS_DOCS_EXECUTE, true]
      allow_errors: false
      include_source: true
      ignore_h1_titles: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - tools/griffe_roles.py:SphinxRoles
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - Getting started:
      - The command line, in order: getting-started.md
      - Python: python.md
  - The model:
      - Equations and parameters: model.md
      - Scenario reference: scenario-reference.md
      - Writing blocks: blocks.md
      - Integrators and the energy audit: integrators.md
  - Studies:
      - Tip control: control.md
      - Inverse design: design.md
      - Sweeps and Monte Carlo: sweep.md
      - Identification: identification.md
      - FMUs: fmu.md
  - Inside:
      - The engine: engine.md
      - Performance: performance.md
      - Layout and the developers' loop: layout.md
  - Gallery:
      - examples/index.md
      - The paper's Fig. 7, 8 and 9: examples/paper_figures.py
      - Curling (animation): examples/curling_animation.py
      - Several actuators on one strip: examples/multi_actuator.py
      - A sweep and a Monte Carlo study: examples/sweep_monte_carlo.py
      - A fit with uncertainties: examples/fit_uncertainties.py
      - Tip control and its energy audit: examples/tip_control.py
      - An FMU in fmpy: examples/fmu_fmpy.py
      - A block of your own: examples/own_block.py
  - API reference:
      - reference/index.md
      - Scenarios: reference/scenarios.md
      - Simulation and results: reference/simulation.md
      - Blocks: reference/blocks.md
      - Interconnections: reference/interconnection.md
      - Sweeps: reference/sweeps.md
      - Identification: reference/identification.md
      - Inverse design: reference/design.md
      - FMUs: reference/fmu.md
      - Errors: reference/errors.md
