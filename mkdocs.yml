# The handsmc documentation site: `mkdocs build --strict` (tests/test_docs.py runs it).
# MkDocs + mkdocstrings (griffe reads the packages statically, nothing heavy is imported);
# docs/_ext holds the build's hooks and griffe extension (not pages).
site_name: handsmc
site_description: >-
  Sequential Monte Carlo tracking of articulated objects: capturing natural hand articulation
  (Wu, Lin & Huang, ICCV 2001).
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _ext/
  make_hand_images.py
  __pycache__/
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: teal

hooks:
  - docs/_ext/hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            extensions:
              - docs/_ext/griffe_handsmc.py:HandsmcDocs
            filters: public
            members_order: source
            merge_init_into_class: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            heading_level: 2
            show_if_no_docstring: true
            docstring_options:
              # pydantic models document their fields as parameters, which griffe cannot
              # see in a signature; a missing docstring is caught by tests/test_docs.py
              warn_unknown_params: false
              warn_missing_types: false

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Architecture: architecture.md
  - The hand model: hand_model.md
  - The configuration space: configuration_space.md
  - Tracking that holds: robust_tracking.md
  - Tutorials:
      - 1. Swap the proposal: tutorial_swap_proposal.md
      - 2. Another articulated object: tutorial_other_object.md
      - 3. Your own glove data: tutorial_glove_csv.md
      - 4. Your own plug-in: tutorial_plugin.md
      - 5. Your own video frames: tutorial_video_frames.md
      - 6. A sweep on Dask: tutorial_dask_sweep.md
      - 7. Track your own video: tutorial_real_video.md
  - Running experiments: running_experiments.md
  - Results:
      - The paper's comparison: results.md
      - Natural motion on real data: natural_motion.md
  - API reference:
      - api/index.md
      - smc: api/smc.md
      - hand: api/hand.md
      - experiments: api/experiments.md
