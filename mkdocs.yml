site_name: rsea-design
site_description: From logged bench data of a rotary series elastic actuator to tuned, verified controller gains in its firmware
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _partials/
  findings.json
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
hooks:
  - docs/hooks/reference.py
  - docs/hooks/log_figures.py
  - docs/hooks/tutorial.py
extra_css:
  - stylesheets/extra.css
markdown_extensions:
  - admonition
  - tables
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            extensions:               # :func: and the other Sphinx roles as cross-references
              - docs/hooks/roles.py:RstRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Install: install.md
  - Tutorial: tutorial.md
  - What it reproduces: findings.md
  - Commands:
      - guide/index.md
      - guide/your-actuator.md
      - guide/validate.md
      - guide/import.md
      - guide/bench.md
      - guide/identify.md
      - guide/uncertainty.md
      - guide/synthesize.md
      - guide/smc.md
      - guide/studies.md
      - guide/export.md
  - Reference:
      - Command line: reference/cli.md
      - Study YAML: reference/study-yaml.md
      - Result JSON: reference/results.md
      - Python API: reference/api.md
      - File formats: formats.md
  - Data and licences: data.md
  - For developers: developers.md
  - References: references.md
