site_name: semmap
site_description: Incremental semantic mapping with unsupervised on-line learning (SEMMAP + OLARFDSSOM)
repo_name: semmap
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _hooks/
  tutorials/*.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/_hooks/cli_reference.py
  - docs/_hooks/architecture.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            show_signature_annotations: false
            merge_init_into_class: true
            filters: ["!^_"]

validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

# One line per page: add a page by adding its line.
nav:
  - Home: index.md
  - Install: install.md
  - The data: data.md
  - Quickstart: quickstart.md
  - Method: method.md
  - Fidelity: fidelity.md
  - Names and questions: naming.md
  - The map in a web page: serve.md
  - Foxglove and RViz: viewers.md
  - Recognizing images: recognition.md
  - Baselines: baselines.md
  - Categorizer with map context: categorizer.md
  - Architecture: architecture.md
  - Tutorials:
      - tutorials/index.md
      - Reproduce the paper: tutorials/reproduce.md
      - Map your own robot's bag: tutorials/bag.md
      - Name places and ask for paths: tutorials/names.md
      - Parameter search on a Dask cluster: tutorials/dask_search.md
      - OLARFDSSOM on your own stream: tutorials/own_stream.md
  - Reference:
      - Python API: reference/api.md
      - Models and kernels: reference/models.md
      - Data, sources and recognition: reference/data.md
      - Experiments and metrics: reference/experiments.md
      - Figures, colours and live outputs: reference/figures.md
      - Names and place queries: reference/naming.md
      - Web page, viewers, runtimes: reference/outputs.md
      - Baselines and estimators: reference/baselines.md
      - Simulator: reference/sim.md
      - Command line: reference/cli.md
      - File formats: reference/formats.md
      - Limits: reference/limits.md
      - Performance: performance.md
      - Reliability: reliability.md
      - Mutation testing: testing.md
